"""VerdictView: the verdict of a calibration outcome in words, the reasons that decided it in
bold, and how the pairs were read when they were exchanged."""

from __future__ import annotations

import html

from PySide6 import QtCore, QtWidgets

VERDICT_COLOUR = {"good": "#188038", "usable": "#b06000", "redo": "#c5221f"}


class VerdictView(QtWidgets.QLabel):
    def __init__(self, parent=None):
        super().__init__("", parent)
        self.setWordWrap(True)
        self.setTextFormat(QtCore.Qt.RichText)

    def show_outcome(self, outcome):
        """Draw *outcome*'s verdict (workflow.CalibrationOutcome); None clears it."""
        if outcome is None:
            self.setText("")
            return
        v = outcome.verdict
        items = "".join(
            f"<li><b>{html.escape(r)}</b></li>" if r in v.deciding else f"<li>{html.escape(r)}</li>"
            for r in v.reasons
        )
        if outcome.reading.swapped:
            items += f"<li>pairs read with {html.escape(outcome.reading.describe())}</li>"
        self.setText(
            f"<b style='color:{VERDICT_COLOUR[v.grade]}; font-size:16px'>Verdict: {v.grade}</b>"
            f"<ul style='margin-left:-20px'>{items}</ul>"
        )
