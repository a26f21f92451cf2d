"""CornerHeatmaps: where the board's corners have been seen in each camera's image over a
session's pairs, left and right side by side."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.core.calibrate.quality import corner_heatmap
from stereorig.gui.widgets.heatmap_view import HeatmapView


class CornerHeatmaps(QtWidgets.QWidget):
    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.left, self.right = HeatmapView("corners seen, left"), HeatmapView("corners seen, right")
        lay.addWidget(self.left)
        lay.addWidget(self.right)
        # it grows with the views above it, as the image views inside it do
        self.setSizePolicy(QtWidgets.QSizePolicy.Expanding, QtWidgets.QSizePolicy.Expanding)

    def set_session(self, s):
        size = s.image_size
        if size and s.pairs:
            self.left.set_counts(corner_heatmap([p.corners_left for p in s.pairs], size), size)
            self.right.set_counts(corner_heatmap([p.corners_right for p in s.pairs], size), size)
        else:
            # an empty session: nothing seen yet (it kept the previous session's maps)
            self.left.clear_image()
            self.right.clear_image()
