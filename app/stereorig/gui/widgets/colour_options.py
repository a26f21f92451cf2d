"""ColourOptions: the Depth step's row of colour choices for the disparity: the colour map and
the disparity range the colours span (the matcher's, automatic, or fixed 0-64 px). The live
loop's depth job colours with the map chosen; ``colours`` gives what to draw for a frame."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.core.colour import COLOUR_MAPS
from stereorig.core.depth.display import RANGE_MODES, colour_range, shown_colours


class ColourOptions(QtWidgets.QWidget):
    def __init__(self, *, job, parent=None):
        super().__init__(parent)
        self.job = job
        row = QtWidgets.QHBoxLayout(self)
        row.setContentsMargins(0, 0, 0, 0)
        self.colour_map = QtWidgets.QComboBox()
        self.colour_map.addItems(list(COLOUR_MAPS))
        self.colour_map.setToolTip("Colour map of the disparity (grey: near is bright); invalid is black")
        self.colour_map.currentTextChanged.connect(lambda cmap: job.set_options(colour_map=cmap))
        self.range_mode = QtWidgets.QComboBox()
        self.range_mode.addItems(["Range: matcher's", "Range: automatic", "Range: 0-64 px"])  # RANGE_MODES
        self.range_mode.setToolTip(
            "Disparity range of the colours: the matcher's search range, the 1st-99th percentile of "
            "the current map, or fixed 0-64 px (the thesis' display)"
        )
        for w in (QtWidgets.QLabel("Colours"), self.colour_map, self.range_mode):
            row.addWidget(w)
        row.addStretch(1)
        job.set_options(colour_map=self.colour_map.currentText())

    @property
    def mode(self) -> str:
        return RANGE_MODES[self.range_mode.currentIndex()]

    @property
    def cmap(self) -> str:
        return self.colour_map.currentText()

    def disparity_range(self, result, params) -> tuple[float, float]:
        """The disparity range (px) the colours of *result* span."""
        return colour_range(self.mode, result.disparity, params)

    def colours(self, result, params):
        """(colours to draw, their disparity range) for a DepthResult."""
        drange = self.disparity_range(result, params)
        return shown_colours(result, self.mode, drange, self.cmap), drange

    def settings(self) -> dict:
        return {"colour_map": self.cmap, "range_mode": self.range_mode.currentIndex()}

    def restore(self, s: dict):
        if s.get("colour_map") in COLOUR_MAPS:
            self.colour_map.setCurrentText(s["colour_map"])
        if isinstance(s.get("range_mode"), int) and 0 <= s["range_mode"] < self.range_mode.count():
            self.range_mode.setCurrentIndex(s["range_mode"])
