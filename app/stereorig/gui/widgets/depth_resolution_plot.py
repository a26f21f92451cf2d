"""DepthResolutionPlot: expected depth uncertainty against distance, sigma_Z = Z^2 sigma_d / (f B),
for the thesis' 0-5 m range."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg

from stereorig.core.depth.measure import depth_uncertainty


class DepthResolutionPlot(pg.PlotWidget):
    def __init__(self, parent=None):
        super().__init__(parent=parent, background="w")
        self.setLabel("bottom", "distance Z", units="m")
        self.setLabel("left", "depth uncertainty σZ", units="m")
        self.showGrid(x=True, y=True, alpha=0.3)
        self.addLegend(offset=(10, 10))

    def set_rig(self, focal_px: float, baseline_mm: float, sigmas=(0.1, 0.25, 0.5), max_m: float = 5.0):
        self.clear()
        z = np.linspace(0.1, max_m, 200)
        for s, col in zip(sigmas, ("#34a853", "#4285f4", "#ea4335")):
            self.plot(
                z,
                depth_uncertainty(z, focal_px, baseline_mm / 1000, s),
                pen=pg.mkPen(col, width=2),
                name=f"σd = {s} px",
            )
        self.setTitle(f"f = {focal_px:.1f} px, B = {baseline_mm:.1f} mm")
