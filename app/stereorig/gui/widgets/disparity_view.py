"""DisparityView: the colour disparity map with a colour bar in pixels and metres, the value
under the cursor, a box for distance and two points for object size."""

from __future__ import annotations

import cv2
import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore

from stereorig.core.colour import colour_lut


class _DisparityAxis(pg.AxisItem):
    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.depth_of = None

    def tickStrings(self, values, scale, spacing):
        out = []
        for v in values:
            z = self.depth_of(v) if self.depth_of else None
            out.append(f"{v:.0f} px" + (f"  {z:.2f} m" if z and np.isfinite(z) and z > 0 else ""))
        return out


def screen_factor(widget, view: pg.ViewBox) -> float:
    """Image pixels (of the view's coordinates) per device pixel of the screen, at least 1: how
    much smaller than full size an image in *view* may be drawn without losing a pixel shown
    (zoomed in, 1)."""
    try:
        sx, sy = view.viewPixelSize()
    except Exception:  # not laid out yet
        return 1.0
    dpr = widget.devicePixelRatioF() or 1.0
    f = min(abs(sx), abs(sy)) / dpr
    return f if np.isfinite(f) and f > 1.0 else 1.0


class DisparityView(pg.GraphicsLayoutWidget):
    roiChanged = QtCore.Signal(tuple)  # (x, y, w, h) rectified pixels
    pointsChanged = QtCore.Signal(list)  # [(x, y), ...] up to two

    def __init__(self, parent=None):
        super().__init__(parent=parent)
        self.setBackground("#202124")
        self.view = _BoxDrawingViewBox(self, lockAspect=True, invertY=True)
        self.addItem(self.view)
        self.view.setMenuEnabled(False)
        self.image = pg.ImageItem(axisOrder="row-major")
        self.view.addItem(self.image)
        self.bar_plot = self.addPlot(axisItems={"right": _DisparityAxis(orientation="right")})
        self.bar_plot.hideAxis("left")
        self.bar_plot.hideAxis("bottom")
        self.bar_plot.showAxis("right")
        self.bar_plot.setMouseEnabled(False, False)
        self.bar_plot.setMaximumWidth(110)
        self.bar = pg.ImageItem(axisOrder="row-major")
        self.bar_plot.addItem(self.bar)
        self.ci.layout.setColumnStretchFactor(0, 10)
        self.readout = pg.TextItem("", color="#ffffff", anchor=(0, 0), fill=pg.mkBrush(0, 0, 0, 160))
        self.readout.setZValue(30)
        self.view.addItem(self.readout)
        self.roi = pg.RectROI([100, 100], [80, 60], pen=pg.mkPen("#00e5ff", width=2))
        self.roi.setZValue(20)
        self.view.addItem(self.roi)
        # a dark outline under the cyan one: the box stays visible on every colour map
        self.roi_shadow = pg.PlotCurveItem(pen=pg.mkPen("#000000", width=5))
        self.roi_shadow.setZValue(19)
        self.view.addItem(self.roi_shadow)
        self.roi.sigRegionChanged.connect(lambda *_: self._draw_shadow())
        self.roi.sigRegionChangeFinished.connect(self._roi_moved)
        # the value label follows the box at once (while dragging too); its value comes with the
        # next frame
        self.roi.sigRegionChanged.connect(lambda *_: self._place_box_label())
        self.roi_placed = False  # True once the user (or a caller) put the box somewhere
        self.points: list[tuple[float, float]] = []
        self.point_items = pg.ScatterPlotItem(size=10, pen=pg.mkPen("#ffeb3b", width=2), brush=None)
        self.line = pg.PlotCurveItem(pen=pg.mkPen("#ffeb3b", width=2))
        for it in (self.point_items, self.line):
            it.setZValue(25)
            self.view.addItem(it)
        # the measured values drawn in the view, beside what they measure
        self.box_label = pg.TextItem("", color="#00e5ff", anchor=(0, 1), fill=pg.mkBrush(0, 0, 0, 170))
        self.size_label = pg.TextItem("", color="#ffeb3b", anchor=(0.5, 1), fill=pg.mkBrush(0, 0, 0, 170))
        for it in (self.box_label, self.size_label):
            it.setZValue(31)
            it.setVisible(False)
            self.view.addItem(it)
        self.mode = "box"
        for it in (self.point_items, self.line):  # points mode only (an empty scatter cost ~1 ms a repaint)
            it.setVisible(False)
        self.disp = None
        self.geometry = None
        self._range = (0.0, 64.0)
        self._cmap = "turbo"
        self._size = None
        self.scene().sigMouseMoved.connect(self._hover)
        self.scene().sigMouseClicked.connect(self._click)

    def _draw_shadow(self):
        x, y, w, h = self.roi_rect()
        self.roi_shadow.setData([x, x + w, x + w, x, x], [y, y, y + h, y + h, y])

    def draw_box(self, p0, p1, finish: bool):
        """A box from corner *p0* to *p1* (view coordinates), as a drag on the view draws it."""
        x0, x1 = sorted((float(p0[0]), float(p1[0])))
        y0, y1 = sorted((float(p0[1]), float(p1[1])))
        self.roi.setPos([x0, y0], finish=False)
        self.roi.setSize([max(2.0, x1 - x0), max(2.0, y1 - y0)], finish=False)
        if finish:
            self._roi_moved()

    def set_mode(self, mode: str):
        self.mode = mode
        self.roi.setVisible(mode == "box")
        self.roi_shadow.setVisible(mode == "box")
        self.point_items.setVisible(mode == "points")
        self.line.setVisible(mode == "points")
        if mode == "box":
            self.size_label.setVisible(False)
        else:
            self.box_label.setVisible(False)

    def show_measurements(self, box_text: str | None, size_text: str | None):
        """Values drawn next to the box (above its top-left corner) and the two-point line
        (above its middle); None hides a label."""
        if box_text and self.mode == "box":
            if box_text != self.box_label.textItem.toPlainText():  # setText re-lays out: 0.8 ms
                self.box_label.setText(box_text)
            self._place_box_label()
            self.box_label.setVisible(True)
        else:
            self.box_label.setVisible(False)
        if size_text and self.mode == "points" and len(self.points) == 2:
            (x0, y0), (x1, y1) = self.points
            if size_text != self.size_label.textItem.toPlainText():
                self.size_label.setText(size_text)
            self.size_label.setPos((x0 + x1) / 2, min(y0, y1) - 4)
            self.size_label.setVisible(True)
        else:
            self.size_label.setVisible(False)

    def set_disparity(
        self,
        disp: np.ndarray,
        colour_bgr: np.ndarray,
        geometry,
        drange,
        cmap: str = "turbo",
        rgb: np.ndarray | None = None,
    ):
        """*rgb*: *colour_bgr* as drawn, RGB and at most the view's on-screen size (made in the
        live loop's worker, core.depth.display.FrameDrawing); without it *colour_bgr* is drawn."""
        if geometry is not self.geometry:
            self.bar_plot.getAxis("right").depth_of = None  # relabel for the new calibration
        self.disp, self.geometry = disp, geometry
        if rgb is None:  # cvtColor is 60x faster than a numpy flip
            rgb = cv2.cvtColor(colour_bgr, cv2.COLOR_BGR2RGB)
        self.image.setImage(rgb, autoLevels=False, levels=None)  # uint8 RGB: no rescaling, no copy
        size = (disp.shape[1], disp.shape[0])
        shape = rgb.shape[1::-1]  # smaller than the disparity when matched below scale 1 or drawn smaller
        if (size, shape) != (self._size, getattr(self, "_shape", None)):
            self.image.setRect(QtCore.QRectF(0, 0, *size))  # colours over the full-size grid
            self._shape = shape
        if size != self._size:
            self._size = size
            self.view.setRange(QtCore.QRectF(0, 0, *size), padding=0)
            if not self.roi_placed:
                self._centre_roi(size)
        axis = self.bar_plot.getAxis("right")
        if (
            tuple(drange) != self._range
            or cmap != self._cmap
            or self.bar.image is None
            or axis.depth_of is None
        ):
            self._range, self._cmap = tuple(drange), cmap
            lut = colour_lut(cmap)[1:, 0, ::-1]  # RGB
            self.bar.setImage(
                np.ascontiguousarray(lut[:, None, :].repeat(8, axis=1)), autoLevels=False, levels=(0, 255)
            )
            lo, hi = self._range
            self.bar.setRect(QtCore.QRectF(0, lo, 1, hi - lo))
            self.bar_plot.setYRange(lo, hi, padding=0)
            self.bar_plot.setXRange(0, 1, padding=0)
            axis.depth_of = self._depth_of  # the labels only change with the range or calibration
            axis.picture = None
            axis.update()

    def _depth_of(self, d: float) -> float | None:
        if self.geometry is None or d <= 0:
            return None
        Q = self.geometry.Q
        w = d * Q[3, 2] + Q[3, 3]
        return float(Q[2, 3] / w / 1000.0) if w else None

    def _hover(self, pos):
        if self.disp is None or not self.view.sceneBoundingRect().contains(pos):
            return
        p = self.view.mapSceneToView(pos)
        x, y = int(p.x()), int(p.y())
        h, w = self.disp.shape
        if 0 <= x < w and 0 <= y < h:
            d = float(self.disp[y, x])
            z = self._depth_of(d) if np.isfinite(d) else None
            text = (
                f"({x}, {y})  d = {d:.2f} px" + (f"  Z = {z:.3f} m" if z else "")
                if np.isfinite(d)
                else f"({x}, {y})  no disparity"
            )
            self.readout.setText(text)
            self.readout.setPos(self.view.viewRect().left(), self.view.viewRect().top())
            self.hover_text = text

    def _click(self, ev):
        if self.mode != "points" or self.disp is None:
            return
        p = self.view.mapSceneToView(ev.scenePos())
        self.add_point(p.x(), p.y())

    def add_point(self, x: float, y: float):
        if len(self.points) >= 2:
            self.points = []
        self.points.append((float(x), float(y)))
        pts = np.array(self.points)
        self.point_items.setData(pts[:, 0], pts[:, 1])
        self.line.setData(pts[:, 0], pts[:, 1])
        self.pointsChanged.emit(list(self.points))

    def roi_rect(self) -> tuple[int, int, int, int]:
        pos, size = self.roi.pos(), self.roi.size()
        return round(pos.x()), round(pos.y()), max(2, round(size.x())), max(2, round(size.y()))

    def _place_box_label(self):
        x, y, _, _ = self.roi_rect()
        self.box_label.setPos(x, y)

    def _roi_moved(self, *_):
        self.roi_placed = True
        self.roiChanged.emit(self.roi_rect())

    def _centre_roi(self, size):
        """Until the box is placed, it sits in the middle of the image (where a target usually is)."""
        w, h = size
        bw, bh = max(8, w // 6), max(8, h // 6)
        self.roi.setPos([(w - bw) // 2, (h - bh) // 2], finish=False)
        self.roi.setSize([bw, bh], finish=False)
        self.roiChanged.emit(self.roi_rect())

    def set_roi(self, rect):
        self.roi_placed = True
        x, y, w, h = rect
        self.roi.setPos([x, y], finish=False)
        self.roi.setSize([w, h], finish=False)
        self.roiChanged.emit(self.roi_rect())


class _BoxDrawingViewBox(pg.ViewBox):
    """In box mode a left-button drag on the image draws the box (dragging the box itself moves
    it); Shift-drag or the middle button pans, the wheel zooms."""

    def __init__(self, owner, **kw):
        super().__init__(**kw)
        self._owner = owner

    def mouseDragEvent(self, ev, axis=None):
        o = self._owner
        plain = not (ev.modifiers() & (QtCore.Qt.ShiftModifier | QtCore.Qt.ControlModifier))
        if o.mode != "box" or ev.button() != QtCore.Qt.LeftButton or not plain:
            return super().mouseDragEvent(ev, axis)
        ev.accept()
        p0, p1 = self.mapSceneToView(ev.buttonDownScenePos()), self.mapSceneToView(ev.scenePos())
        o.draw_box((p0.x(), p0.y()), (p1.x(), p1.y()), ev.isFinish())
