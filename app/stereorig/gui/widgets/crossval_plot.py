"""CrossValidationPlot: how far apart two halves of the capture put the same depth (% of the
distance) against the σ their covariances predict, at 1-4 m and the working distance."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg

from stereorig.core.calibrate.crossval import FAR_RATIO


class CrossValidationPlot(pg.PlotWidget):
    def __init__(self, parent=None):
        super().__init__(parent=parent, background="w")
        self.setLabel("bottom", "distance", units="m")
        self.setLabel("left", "depth difference between the halves (% of distance)")
        # percentages as they are: pyqtgraph would otherwise scale 0.03 % to "30 (x0.001)"
        self.getAxis("left").enableAutoSIPrefix(False)
        self.showGrid(x=True, y=True, alpha=0.3)
        self.addLegend(offset=(10, 10))
        self.cross_validation = None
        self.show_message("Cross-validation runs after a calibration of 10 pairs or more.")

    def show_message(self, text: str):
        self.clear()
        self.cross_validation = None
        self.setTitle(text, color="#555", size="10pt")

    def set_cross_validation(self, cv):
        self.clear()
        self.cross_validation = cv
        z = np.asarray(cv.distances_m, float)
        ok = np.isfinite(np.asarray(cv.predicted_sigma_pct, float))
        z = z[ok]
        pred = np.asarray(cv.predicted_sigma_pct, float)[ok]
        inter = np.asarray(cv.depth_difference_pct, float)[ok]
        chrono = np.asarray(cv.chronological_pct, float)[ok]
        self.plot(z, pred, pen=pg.mkPen("#34a853", width=2), name="predicted σ of the difference")
        if len(cv.chronological_sigma_pct) == len(ok):
            # each split has its own prediction (a camera that moved widens the interleaved one)
            pred_chrono = np.asarray(cv.chronological_sigma_pct, float)[ok]
            self.plot(
                z,
                pred_chrono,
                pen=pg.mkPen("#34a853", width=1, style=pg.QtCore.Qt.DotLine),
                name="predicted σ, first against second half",
            )
        self.plot(
            z,
            FAR_RATIO * pred,
            pen=pg.mkPen("#c5221f", width=1, style=pg.QtCore.Qt.DashLine),
            name=f"{FAR_RATIO:g} × predicted: beyond it the halves disagree",
        )
        self.plot(
            z,
            inter,
            pen=pg.mkPen("#4285f4", width=2),
            symbol="o",
            symbolBrush="#4285f4",
            name=f"interleaved halves ({cv.halves[0]} + {cv.halves[1]} pairs)",
        )
        self.plot(
            z,
            chrono,
            pen=pg.mkPen("#b06000", width=2, style=pg.QtCore.Qt.DotLine),
            symbol="t",
            symbolBrush="#b06000",
            name="first half against second half",
        )
        if cv.working_distance_m is not None:
            self.addItem(
                pg.InfiniteLine(cv.working_distance_m, pen=pg.mkPen("#888", style=pg.QtCore.Qt.DashLine))
            )
        top = float(np.nanmax(np.concatenate([inter, chrono, FAR_RATIO * pred]))) if len(z) else 1.0
        self.setYRange(0, 1.5 * top)  # room for the legend above the curves
        colour = "#188038" if cv.consistent else "#c5221f"
        # the measurement, never cut off: the cause and what to do are in the verdict beside
        head = cv.verdict.split(" — ")[0]
        if len(head) > 95:
            head = head.split(": ")[0] + " (the verdict says why)"
        self.setTitle(head, color=colour, size="10pt")
