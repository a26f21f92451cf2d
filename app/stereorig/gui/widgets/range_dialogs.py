"""The Range check's questions: save the correction fitted to the rows? and, before a second
automatic run, replace the table or add to it?"""

from __future__ import annotations

from PySide6 import QtWidgets


class CorrectionDialog(QtWidgets.QMessageBox):
    """A RangeCorrection's verdict, its baseline scale and yaw, and the errors before, after and
    on rows held back; ``ask()`` is True when "Save the corrected calibration" was clicked (it
    can be only when the correction is worth saving)."""

    def __init__(self, *, corr, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Correction from the range check")
        self.setIcon(QtWidgets.QMessageBox.Question if corr.worth_saving else QtWidgets.QMessageBox.Warning)
        self.setText(corr.verdict[0].upper() + corr.verdict[1:] + ".")
        lines = [
            f"Baseline ×{corr.baseline_scale:.5f}, yaw {corr.yaw_deg:+.4f}° "
            f"(every disparity {corr.disparity_offset_px:+.3f} px)."
        ] + [
            f"{z:.2f} m: {b:+.3f} % before, {a:+.3f} % after, {h:+.3f} % held back"
            for z, b, a, h in zip(corr.real_m, corr.before_pct, corr.after_pct, corr.held_out_pct)
        ]
        self.setInformativeText("\n".join(lines))
        self.save = self.addButton("Save the corrected calibration", QtWidgets.QMessageBox.AcceptRole)
        self.save.setEnabled(corr.worth_saving)
        self.addButton(QtWidgets.QMessageBox.Cancel)
        self.setDefaultButton(self.save if corr.worth_saving else self.button(QtWidgets.QMessageBox.Cancel))

    def ask(self) -> bool:
        self.exec()
        return self.clickedButton() is self.save


class ReplaceOrAddDialog(QtWidgets.QMessageBox):
    """A second run: ``ask()`` gives "replace" (the table), "add" (rows at distances measured
    again are replaced, the others kept), or None (cancelled)."""

    def __init__(self, *, rows: int, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Range check")
        self.setIcon(QtWidgets.QMessageBox.Question)
        self.setText(f"The table holds {rows} row(s). What should the new run do with them?")
        self.setInformativeText(
            "Add: rows at distances measured again are replaced by the new ones, the others are kept."
        )
        self.replace_button = self.addButton("Replace the table", QtWidgets.QMessageBox.DestructiveRole)
        self.add_button = self.addButton("Add to the table", QtWidgets.QMessageBox.AcceptRole)
        self.addButton(QtWidgets.QMessageBox.Cancel)
        self.setDefaultButton(self.add_button)

    def ask(self) -> str | None:
        self.exec()
        clicked = self.clickedButton()
        return "replace" if clicked is self.replace_button else "add" if clicked is self.add_button else None
