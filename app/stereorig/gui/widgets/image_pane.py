"""ImagePane: one camera image in a pyqtgraph view, with optional centre cross, horizontal
guide lines and grid overlays, and corner markers."""

from __future__ import annotations

import cv2
import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui


class ImagePane(pg.GraphicsLayoutWidget):
    def __init__(self, title: str = "", parent=None):
        super().__init__(parent=parent)
        self.setBackground("#202124")
        self._title = title
        self.view = self.addViewBox(lockAspect=True, invertY=True, enableMouse=True)
        self.view.setMenuEnabled(False)
        self.image = pg.ImageItem(axisOrder="row-major")
        self.view.addItem(self.image)
        self.label = pg.TextItem(title, color="#e8eaed", anchor=(0, 0), fill=pg.mkBrush(0, 0, 0, 140))
        self.label.setZValue(20)
        self.view.addItem(self.label)
        self._size = None
        self._overlays: list = []
        self._want = {"centre": False, "lines": False, "grid": False}
        self.markers = pg.ScatterPlotItem(size=7, pen=pg.mkPen("#00e5ff", width=1.5), brush=None, symbol="o")
        self.markers.setZValue(15)
        self.markers.setVisible(False)  # until there are markers
        self.view.addItem(self.markers)

    def clear_image(self):
        """Show no image (a source that failed: its last frame is not the scene any more); the
        next set_image shows one again."""
        self.image.setVisible(False)

    def set_image(self, bgr: np.ndarray | None, size: tuple[int, int] | None = None, rgb: bool = False):
        """Show *bgr*; *size* (width, height): the pixel grid it stands for when it is smaller
        (the live Depth view matched below scale 1, or drawn at its on-screen size), so that
        overlays, boxes and the mouse stay in full-size pixels. *rgb*: the image is RGB already
        (made so in a worker)."""
        if bgr is None:
            return
        # cvtColor: 0.03 ms at 640x480 where numpy's reversed-stride copy took 1.9 ms; uint8 RGB
        # is drawn as a QImage without rescaling or another copy
        if rgb:
            drawn = bgr
        else:
            drawn = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB) if bgr.ndim == 3 else np.ascontiguousarray(bgr)
        self.image.setImage(drawn, autoLevels=False, levels=None)
        self.image.setVisible(True)
        shape = (bgr.shape[1], bgr.shape[0])
        size = tuple(size) if size is not None else shape
        if (size, shape) != (self._size, getattr(self, "_shape", None)):
            self.image.setRect(QtCore.QRectF(0, 0, *size))
            self._shape = shape
        if size != self._size:
            self._size = size
            self.view.setRange(QtCore.QRectF(0, 0, *size), padding=0.0)
            self._rebuild()

    def set_title(self, text: str):
        self.label.setText(text)

    def set_overlays(self, centre: bool, lines: bool, grid: bool):
        want = {"centre": centre, "lines": lines, "grid": grid}
        if want != self._want:
            self._want = want
            self._rebuild()

    def set_markers(self, pts: np.ndarray | None):
        if pts is None or len(pts) == 0:
            self.markers.setData([], [])
        else:
            self.markers.setData(pts[:, 0], pts[:, 1])
        # an empty scatter still cost ~1 ms of the GUI thread per repaint (the live Depth view)
        self.markers.setVisible(pts is not None and len(pts) > 0)

    def _rebuild(self):
        for it in self._overlays:
            self.view.removeItem(it)
        self._overlays = []
        if self._size is None:
            return
        w, h = self._size
        if self._want["grid"]:
            pen = pg.mkPen(255, 255, 255, 70, width=1)
            for x in np.arange(w / 8, w, w / 8):
                self._add(pg.InfiniteLine(pos=x, angle=90, pen=pen))
            for y in np.arange(h / 6, h, h / 6):
                self._add(pg.InfiniteLine(pos=y, angle=0, pen=pen))
        if self._want["lines"]:
            pen = pg.mkPen(0, 255, 120, 170, width=1)
            for y in np.arange(h / 16, h, h / 16):
                self._add(pg.InfiniteLine(pos=y, angle=0, pen=pen))
        if self._want["centre"]:
            pen = pg.mkPen("#ff3030", width=1.5)
            self._add(pg.InfiniteLine(pos=w / 2, angle=90, pen=pen))
            self._add(pg.InfiniteLine(pos=h / 2, angle=0, pen=pen))

    def _add(self, item):
        item.setZValue(10)
        self.view.addItem(item)
        self._overlays.append(item)

    def grab_png(self, path: str):
        self.grab().save(path)


def qcolour(ok: bool | None) -> QtGui.QColor:
    if ok is None:
        return QtGui.QColor("#9aa0a6")
    return QtGui.QColor("#34a853") if ok else QtGui.QColor("#ea4335")
