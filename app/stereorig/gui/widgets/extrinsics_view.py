"""ExtrinsicsView: the two cameras and every board pose in 3D (camera-centric, or
pattern-centric), with the baseline drawn and labelled in mm."""

from __future__ import annotations

import numpy as np
import pyqtgraph.opengl as gl
from PySide6 import QtWidgets

from stereorig.gui.widgets.gl_view import GLView


def frustum(R_wc: np.ndarray, centre: np.ndarray, size: float) -> np.ndarray:
    """Line segments (N, 3) of a small camera pyramid, world frame."""
    s = size
    tip = np.zeros(3)
    base = np.array(
        [[-s, -0.75 * s, 1.5 * s], [s, -0.75 * s, 1.5 * s], [s, 0.75 * s, 1.5 * s], [-s, 0.75 * s, 1.5 * s]]
    )
    segs = []
    for i in range(4):
        segs += [tip, base[i], base[i], base[(i + 1) % 4]]
    pts = np.array(segs) @ R_wc.T + centre
    return pts


def _to_gl(p: np.ndarray) -> np.ndarray:
    """OpenCV (x right, y down, z forward) to a y-up view: (x, z, -y)."""
    p = np.asarray(p, float)
    return np.stack([p[..., 0], p[..., 2], -p[..., 1]], -1)


class ExtrinsicsView(QtWidgets.QWidget):
    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        bar = QtWidgets.QHBoxLayout()
        self.mode = QtWidgets.QComboBox()
        self.mode.addItems(["Camera-centric", "Pattern-centric"])
        self.mode.currentIndexChanged.connect(self._draw)
        self.label = QtWidgets.QLabel("")
        bar.addWidget(self.mode)
        bar.addWidget(self.label, 1)
        lay.addLayout(bar)
        self._layout = lay
        self.host = None  # GLView, created on first show
        self._items = []
        self._data = None

    @property
    def view(self):
        """The GLViewWindow, or None before the first show and after the window closed."""
        return self.host.view if self.host is not None else None

    def showEvent(self, ev):
        super().showEvent(ev)
        if self.view is None:
            if self.host is not None:  # disposed when the window closed, and shown again
                self.host.deleteLater()
            self.host = GLView()
            self._items = []
            self.view.setBackgroundColor("#1e1e1e")
            self._layout.addWidget(self.host, 1)
            self._draw()

    def clear_result(self):
        """No calibration: no cameras, no boards."""
        self._data = None
        self.label.setText("")
        self._draw()

    def set_result(self, calib, boards: list[np.ndarray], rvecs, tvecs):
        self._data = (calib, boards, rvecs, tvecs)
        self.label.setText(f"{len(boards)} board poses; baseline {np.linalg.norm(calib.T):.2f} mm")
        self._draw()

    def _add(self, item):
        self.view.addItem(item)
        self._items.append(item)

    def _draw(self, *_):
        import cv2

        if self.view is None:
            return
        for it in self._items:
            self.view.removeItem(it)
        self._items = []
        if self._data is None:
            return
        calib, boards, rvecs, tvecs = self._data
        R, T = np.asarray(calib.R), np.asarray(calib.T).reshape(3)
        c_right = -R.T @ T
        base = float(np.linalg.norm(T))
        size = max(20.0, base * 0.6)
        colours = [(0.26, 0.52, 0.96, 1), (0.98, 0.55, 0.0, 1)]
        if self.mode.currentIndex() == 0:
            cams = [(np.eye(3), np.zeros(3)), (R.T, c_right)]
            for (rwc, c), col in zip(cams, colours):
                self._add(
                    gl.GLLinePlotItem(pos=_to_gl(frustum(rwc, c, size)), color=col, width=2, mode="lines")
                )
            self._add(
                gl.GLLinePlotItem(pos=_to_gl(np.array([np.zeros(3), c_right])), color=(1, 1, 0, 1), width=3)
            )
            self._add(
                gl.GLTextItem(
                    pos=_to_gl(c_right / 2 + np.array([0, -size, 0])),
                    text=f"baseline {base:.1f} mm",
                    color=(255, 255, 0, 255),
                )
            )
            for k, quad in enumerate(boards):
                q = _to_gl(np.vstack([quad, quad[:1]]))
                hue = 0.3 + 0.7 * k / max(1, len(boards) - 1)
                self._add(gl.GLLinePlotItem(pos=q, color=(0.2, hue, 0.4, 1), width=1.5))
        else:
            w = max(float(np.max(boards[0][:, 0] - boards[0][:, 0].min())), 1.0) if boards else 200
            for rv, tv in zip(rvecs, tvecs):
                Rb, _ = cv2.Rodrigues(np.asarray(rv))
                tb = np.asarray(tv).reshape(3)
                # camera centre and axes in the board frame
                r_wc_left = Rb.T
                c_left = -Rb.T @ tb
                r_wc_right = Rb.T @ R.T
                c_r = Rb.T @ (c_right - tb)
                self._add(
                    gl.GLLinePlotItem(
                        pos=_to_gl(frustum(r_wc_left, c_left, size)),
                        color=colours[0],
                        width=1.5,
                        mode="lines",
                    )
                )
                self._add(
                    gl.GLLinePlotItem(
                        pos=_to_gl(frustum(r_wc_right, c_r, size)), color=colours[1], width=1.5, mode="lines"
                    )
                )
            bw, bh = (np.ptp(boards[0][:, 0]), np.ptp(boards[0][:, 1])) if boards else (w, w)
            quad = np.array([[0, 0, 0], [bw, 0, 0], [bw, bh, 0], [0, bh, 0], [0, 0, 0]], float)
            self._add(gl.GLLinePlotItem(pos=_to_gl(quad), color=(0.2, 1, 0.4, 1), width=3))
        pts = np.concatenate([np.asarray(it.pos) for it in self._items if isinstance(it, gl.GLLinePlotItem)])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre, extent = (lo + hi) / 2, float(np.max(hi - lo))
        g = gl.GLGridItem()
        step = 10 ** np.floor(np.log10(max(extent / 5, 1.0)))
        g.setSize(extent * 1.6, extent * 1.6)
        g.setSpacing(step, step)
        g.translate(centre[0], centre[1], lo[2])
        self._add(g)
        from pyqtgraph import Vector

        self.view.setCameraPosition(pos=Vector(*centre), distance=extent * 1.8, elevation=25, azimuth=-70)
        self.label.setText(f"{len(boards)} board poses; baseline {base:.2f} mm")
