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


GAINS = (10, 20, 50, 100, 200, 500, 1000, 2000, 5000)
ARROW_PX = 12.0  # the typical error vector's drawn length


def vector_gain(residuals: np.ndarray) -> float:
    """The magnification that draws the pair's 90th-percentile error as ~ARROW_PX: the
    nearest of GAINS below it (a real rig's 0.2 px RMS at x20, the synthetic rig's 0.01 px at
    x500, instead of one fixed x50 that drew those as 0.5 px arrows)."""
    r = np.hypot(*np.asarray(residuals, float).reshape(-1, 2).T)
    r = r[np.isfinite(r)]
    p90 = float(np.percentile(r, 90)) if len(r) else 0.0
    if p90 <= 0:
        return float(GAINS[0])
    return float(max([g for g in GAINS if g <= ARROW_PX / p90], default=GAINS[0]))


class ResidualView(QtWidgets.QWidget):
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

    def clear(self):
        """No result: no residuals and no image."""
        self.scatter.clear()
        self.image.clear_image()
        self.image.set_title("select a pair in the error chart")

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
        gain = vector_gain(residuals)
        self.image.set_title(f"{title}: error vectors x{gain:.0f}")
        self.image.set_image(draw_residuals(image, corners, residuals, gain))
