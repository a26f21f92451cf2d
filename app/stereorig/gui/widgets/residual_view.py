"""ResidualView: one pair's image with its detected corners and the reprojection error vectors
(magnified), beside a scatter of every residual."""

from __future__ import annotations

import cv2
import numpy as np
import pyqtgraph as pg
from PySide6 import QtWidgets

from stereorig.gui.widgets.image_pane import ImagePane


def draw_residuals(
    image: np.ndarray, corners: np.ndarray, residuals: np.ndarray, gain: float = 50.0
) -> np.ndarray:
    out = image.copy() if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    for (x, y), (dx, dy) in zip(corners, residuals):
        p0 = (int(round(x)), int(round(y)))
        p1 = (int(round(x - gain * dx)), int(round(y - gain * dy)))  # from detected towards reprojected
        cv2.circle(out, p0, 3, (0, 200, 0), 1, cv2.LINE_AA)
        cv2.line(out, p0, p1, (0, 0, 255), 1, cv2.LINE_AA)
    return out


class ResidualView(QtWidgets.QWidget):
    GAIN = 50.0

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        self.image = ImagePane("select a pair in the error chart")
        self.scatter = pg.PlotWidget(background="w")
        self.scatter.setAspectLocked(True)
        self.scatter.setLabel("bottom", "x residual (px)")
        self.scatter.setLabel("left", "y residual (px)")
        for side in ("left", "bottom"):
            self.scatter.getAxis(side).enableAutoSIPrefix(False)
        self.scatter.addLegend()
        self.scatter.showGrid(x=True, y=True, alpha=0.3)
        lay.addWidget(self.image, 3)
        lay.addWidget(self.scatter, 2)

    def show_all(self, residuals):
        self.scatter.clear()
        if not residuals:
            return
        left = np.concatenate([r[0] for r in residuals])
        right = np.concatenate([r[1] for r in residuals])
        for pts, col, name in ((left, "#4285f4", "left"), (right, "#fb8c00", "right")):
            self.scatter.plot(
                pts[:, 0],
                pts[:, 1],
                pen=None,
                symbol="s",
                symbolSize=3,
                symbolPen=None,
                symbolBrush=col,
                name=name,
                pxMode=True,
            )

    def show_pair(self, title: str, image: np.ndarray, corners: np.ndarray, residuals: np.ndarray):
        self.image.set_title(f"{title}: error vectors x{self.GAIN:.0f}")
        self.image.set_image(draw_residuals(image, corners, residuals, self.GAIN))
