"""IntegerAxis: an axis that counts things (pairs, checks): ticks on whole numbers only (an empty
chart read "pair 0.1 … 0.9")."""

from __future__ import annotations

import pyqtgraph as pg


class IntegerAxis(pg.AxisItem):
    def tickSpacing(self, minVal, maxVal, size):
        levels = [(s, o) for s, o in super().tickSpacing(minVal, maxVal, size) if s >= 1]
        return levels or [(1.0, 0.0)]
