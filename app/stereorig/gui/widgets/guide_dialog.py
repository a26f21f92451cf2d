"""GuideDialog: Help > User guide, a short guide per workflow step (what to do, what good looks
like, what to do when it is not), opened at the step the technician is on."""

from __future__ import annotations

import html

from PySide6 import QtWidgets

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
        lay.addWidget(self.browser)
        close = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.Close)
        close.rejected.connect(self.reject)
        lay.addWidget(close)

    def show_step(self, key: str):
        self.browser.scrollToAnchor(key)
