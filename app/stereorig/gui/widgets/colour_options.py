"""ColourOptions: the Depth step's row of colour choices for the disparity: the colour map and
the disparity range the colours span (the matcher's, automatic, or fixed 0-64 px). The live
loop's depth job colours with the map and the range chosen; ``colours`` gives what to draw for
a frame (recoloured here only for a frame made before the choice changed, or a frozen one)."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.core.colour import COLOUR_MAPS, RANGE_MODES
from stereorig.core.depth.display import shown_colours, shown_range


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
        self.range_mode.currentIndexChanged.connect(lambda _i: job.set_options(colour_range_mode=self.mode))
        for w in (QtWidgets.QLabel("Colours"), self.colour_map, self.range_mode):
            row.addWidget(w)
        row.addStretch(1)
        job.set_options(colour_map=self.colour_map.currentText(), colour_range_mode=self.mode)

    @property
    def mode(self) -> str:
        return RANGE_MODES[self.range_mode.currentIndex()]

    @property
    def cmap(self) -> str:
        return self.colour_map.currentText()

    def disparity_range(self, result, params) -> tuple[float, float]:
        """The disparity range (px) the colours of *result* span as chosen now (the matcher's:
        the range it was matched over)."""
        return shown_range(result, self.mode, self.cmap, params)

    def colours(self, result, params):
        """(colours to draw, their disparity range) for a DepthResult."""
        return shown_colours(result, self.mode, self.cmap, params)

    def settings(self) -> dict:
        return {"colour_map": self.cmap, "range_mode": self.range_mode.currentIndex()}

    def restore(self, s: dict):
        if s.get("colour_map") in COLOUR_MAPS:
            self.colour_map.setCurrentText(s["colour_map"])
        if isinstance(s.get("range_mode"), int) and 0 <= s["range_mode"] < self.range_mode.count():
            self.range_mode.setCurrentIndex(s["range_mode"])
