"""GuideDialog: Help > User guide, a short guide per workflow step (what to do, what good looks
like, what to do when it is not), opened at the step the technician is on."""

from __future__ import annotations

import html

from PySide6 import QtCore, QtWidgets

from stereorig.core.resources import load_json_resource


def guide_html(steps) -> str:
    """The guide as HTML, one section per step (anchors are the step keys)."""
    text = load_json_resource("guide", "steps.json")["steps"]
    out = []
    for i, step in enumerate(steps):
        g = text.get(step.key)
        if g is None:
            continue
        out.append(
            f"<h3><a name='{step.key}'></a>{i + 1}. {html.escape(step.title)}</h3>"
            f"<p><b>What to do.</b> {html.escape(g['do'])}</p>"
            f"<p><b>What good looks like.</b> {html.escape(g['good'])}</p>"
            f"<p><b>When it is not.</b> {html.escape(g['else'])}</p>"
        )
    return "".join(out)


class GuideDialog(QtWidgets.QDialog):
    def __init__(self, steps, parent=None):
        super().__init__(parent)
        self.setWindowTitle("stereorig — user guide")
        self.resize(640, 560)
        lay = QtWidgets.QVBoxLayout(self)
        self.browser = QtWidgets.QTextBrowser()
        self.browser.setHtml(guide_html(steps))
        # room below the last section, so that every step's heading can be scrolled to the top
        # (the last two are shorter than the view: Depth opened below the end of Calibrate)
        root = self.browser.document().rootFrame()
        fmt = root.frameFormat()
        fmt.setBottomMargin(1200)
        root.setFrameFormat(fmt)
        lay.addWidget(self.browser)
        close = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.Close)
        close.rejected.connect(self.reject)
        lay.addWidget(close)

    def show_step(self, key: str):
        """Scroll to the step's heading (again once the dialog is laid out, as its text reflows)."""
        self.browser.scrollToAnchor(key)
        QtCore.QTimer.singleShot(0, lambda: self.browser.scrollToAnchor(key))

    def top_line(self) -> str:
        """The text of the block at the top of the view (what the reader sees first)."""
        return self.browser.cursorForPosition(QtCore.QPoint(4, 2)).block().text()
