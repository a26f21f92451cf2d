"""OutcomeExports: Export… and Save report… for the rig's current calibration outcome. The
export formats are core/io/export.py's; the report is core/calibrate/report.py's, the same one
``stereorig calibrate --report`` writes. *said* carries each message (text, kind) for a banner."""

from __future__ import annotations

from pathlib import Path

from PySide6 import QtCore, QtWidgets

from stereorig.core.errors import StereorigError
from stereorig.gui.export import export_said, export_with_dialog


class OutcomeExports(QtWidgets.QWidget):
    said = QtCore.Signal(str, str)

    def __init__(self, *, rig, parent=None):
        super().__init__(parent)
        self.rig = rig
        row = QtWidgets.QHBoxLayout(self)
        row.setContentsMargins(0, 0, 0, 0)
        self.export_button = QtWidgets.QPushButton("Export…", enabled=False)
        self.export_button.clicked.connect(lambda: self.export())
        self.report_button = QtWidgets.QPushButton("Save report…", enabled=False)
        self.report_button.clicked.connect(lambda: self.save_report())
        row.addWidget(self.export_button)
        row.addWidget(self.report_button)

    def set_enabled(self, on: bool):
        for b in (self.export_button, self.report_button):
            b.setEnabled(on)

    def export(self, path: str | None = None) -> bool:
        rig = self.rig
        if rig.outcome is None or rig.calibration is None:
            return False
        try:
            # the calibration in use: the outcome's, or a version derived from it since (a
            # re-estimated rotation, a range correction), which is what becomes the file's
            path = export_with_dialog(self, rig.calibration, rig.geometry, path)
        except (StereorigError, OSError) as e:
            self.said.emit(f"Cannot export: {e}", "error")
            return False
        if path:
            self.rig.note_calibration_saved(path)  # it is the calibration's file now
            self.said.emit(f"Written {path} ({export_said(path)}).", "info")
        return bool(path)

    def save_report(self, path: str | None = None) -> bool:
        """One PDF a technician can file or send: the rig and how its pairs were read, the
        board, pairs used and left out, the verdict, the figures, the parameters, the σZ curve
        and the range-check table."""
        o = self.rig.outcome
        if o is None:
            return False
        if not path:
            path, _ = QtWidgets.QFileDialog.getSaveFileName(
                self, "Save report", "calibration-report.pdf", "PDF (*.pdf)"
            )
        if not path:
            return False
        from stereorig.core.calibrate.report import write_outcome_report

        if Path(path).suffix.lower() != ".pdf":
            path = str(Path(path).with_suffix(".pdf"))
        try:
            write_outcome_report(path, o, self.rig.range_rows)
        except OSError as e:
            self.said.emit(f"Could not write {path}: {e.strerror or e}", "error")
            return False
        self.said.emit(f"Written {path} (the calibration report, 2 pages).", "info")
        return True
