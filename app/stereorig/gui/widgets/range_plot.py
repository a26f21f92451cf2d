"""RangePlot: measured against real distance with the ideal line, and the relative error."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg


class RangePlot(pg.GraphicsLayoutWidget):
    def __init__(self, parent=None):
        super().__init__(parent=parent)
        self.setBackground("w")
        self.measured = self.addPlot(title="measured vs real")
        self.measured.setLabel("bottom", "real", units="m")
        self.measured.setLabel("left", "measured", units="m")
        self.measured.showGrid(x=True, y=True, alpha=0.3)
        self.nextRow()
        self.error = self.addPlot(title="relative error")
        self.error.setLabel("bottom", "real", units="m")
        self.error.setLabel("left", "error (%)")
        self.error.getAxis("left").enableAutoSIPrefix(False)
        self.error.showGrid(x=True, y=True, alpha=0.3)

    def set_rows(self, rows):
        self.measured.clear()
        self.error.clear()
        if not rows:
            return
        real = np.array([r.real_m for r in rows])
        meas = np.array([r.measured_m for r in rows])
        lim = (0, max(real.max(), meas.max()) * 1.05)
        self.measured.plot(lim, lim, pen=pg.mkPen("#9aa0a6", style=pg.QtCore.Qt.DashLine))
        self.measured.plot(real, meas, pen=None, symbol="o", symbolBrush="#1a73e8", symbolSize=7)
        err = 100 * (meas - real) / real
        self.error.addItem(pg.InfiniteLine(pos=0, angle=0, pen=pg.mkPen("#9aa0a6")))
        self.error.plot(real, err, pen=pg.mkPen("#d93025"), symbol="o", symbolBrush="#d93025", symbolSize=6)
