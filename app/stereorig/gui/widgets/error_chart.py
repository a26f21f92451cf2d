"""ErrorChart: per-pair reprojection error, left and right bars per pair and the mean line;
clicking a bar toggles the pair's selection."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore

from stereorig.gui.widgets.integer_axis import IntegerAxis

LEFT, RIGHT, SEL = "#4285f4", "#fb8c00", "#d93025"
HEADROOM = 1.6  # the y range's top, as a multiple of the tallest bar


class ErrorChart(pg.PlotWidget):
    selectionChanged = QtCore.Signal(list)  # pair indices
    pairClicked = QtCore.Signal(int)

    def __init__(self, parent=None):
        super().__init__(parent=parent, background="w", axisItems={"bottom": IntegerAxis("bottom")})
        self.setLabel("left", "RMS reprojection error (px)")
        self.getAxis("left").enableAutoSIPrefix(False)  # px, not "(x0.001)"
        self.setLabel("bottom", "pair")
        self.showGrid(y=True, alpha=0.3)
        self.setMouseEnabled(x=False, y=False)
        self.addLegend(offset=(-10, 10))
        self.indices: list[int] = []
        self.errors = np.zeros((0, 2))
        self.selected: set[int] = set()
        self._items = []
        self.scene().sigMouseClicked.connect(self._clicked)

    def set_errors(self, indices, errors, mean: float | None = None):
        self.indices = [int(i) for i in indices]
        self.errors = np.asarray(errors, float).reshape(-1, 2)
        self.selected &= set(self.indices)
        self._mean = mean
        self._draw()

    def _draw(self):
        for it in self._items:
            self.removeItem(it)
        self._items = []
        n = len(self.indices)
        if n == 0:
            return
        x = np.arange(n)
        sel = np.array([i in self.selected for i in self.indices])
        bl = pg.BarGraphItem(
            x=x - 0.2,
            height=self.errors[:, 0],
            width=0.38,
            brush=LEFT,
            brushes=[SEL if s else LEFT for s in sel],
            name="left",
        )
        br = pg.BarGraphItem(
            x=x + 0.2,
            height=self.errors[:, 1],
            width=0.38,
            brush=RIGHT,
            brushes=[SEL if s else RIGHT for s in sel],
            name="right (selected: red)",
        )
        self._items += [bl, br]
        mean = self._mean if self._mean is not None else float(np.sqrt(np.mean(self.errors**2)))
        # the overall value is named in the legend, not on the line, where it covered a bar
        line = pg.PlotDataItem(
            [-0.8, n - 0.2],
            [mean, mean],
            pen=pg.mkPen("#202124", width=1.5, style=QtCore.Qt.DashLine),
            name=f"overall {mean:.3f} px",
        )
        self._items.append(line)
        for it in self._items:
            self.addItem(it)
        ax = self.getAxis("bottom")
        step = max(1, n // 25)
        ax.setTicks([[(k, str(self.indices[k])) for k in range(0, n, step)]])
        self.setXRange(-0.8, n - 0.2, padding=0)
        # headroom above the tallest bar for the legend (three rows in the top right corner)
        top = max(float(self.errors.max()), mean)
        self.setYRange(0, max(1e-3, top * HEADROOM), padding=0)

    def legend_clear_of_bars(self) -> bool:
        """The legend's box lies above every bar (in the scene's pixels)."""
        legend = self.plotItem.legend
        if legend is None or not len(self.indices):
            return True
        vb = self.plotItem.vb
        bottom_of_legend = legend.mapRectToScene(legend.boundingRect()).bottom()
        top_of_bars = vb.mapViewToScene(QtCore.QPointF(0, float(self.errors.max()))).y()
        return bottom_of_legend <= top_of_bars

    def _clicked(self, ev):
        pos = self.plotItem.vb.mapSceneToView(ev.scenePos())
        k = int(round(pos.x()))
        if 0 <= k < len(self.indices) and 0 <= pos.y() <= self.errors[k].max() * 1.1 + 1e-6:
            self.toggle(self.indices[k])
            self.pairClicked.emit(self.indices[k])

    def toggle(self, index: int):
        if index in self.selected:
            self.selected.discard(index)
        else:
            self.selected.add(index)
        self._draw()
        self.selectionChanged.emit(sorted(self.selected))

    def select(self, indices):
        self.selected = set(indices) & set(self.indices)
        self._draw()
        self.selectionChanged.emit(sorted(self.selected))
