"""CloudView: the point cloud in 3D (metres), coloured from the left image, with axes and a floor
grid. New frames replace the points only: the viewpoint the user chose stays put. At most
``budget`` points are drawn (every k-th of the cloud's; software OpenGL draws each one)."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
import pyqtgraph.opengl as gl
from PySide6 import QtWidgets

from stereorig.core.depth.display import DRAW_POINTS, drawn_cloud, to_gl
from stereorig.core.depth.pointcloud import PointCloud
from stereorig.gui.widgets.gl_view import GLView

__all__ = ["CloudView", "to_gl"]


class CloudView(QtWidgets.QWidget):
    def __init__(self, parent=None):
        super().__init__(parent)
        self._lay = QtWidgets.QVBoxLayout(self)
        self._lay.setContentsMargins(0, 0, 0, 0)
        self.setMinimumSize(320, 220)
        self.host = None  # GLView, created when first shown (GL start-up costs ~0.1 s)
        self.scatter = None
        self.point_size = 2.0
        self.points = 0  # points drawn
        self.cloud_points = 0  # points of the cloud they were taken from
        self.budget = DRAW_POINTS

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
            self.view.setBackgroundColor("#111111")
            self.view.setCameraPosition(distance=6.0, elevation=12, azimuth=-100)
            self.view.opts["center"] = pg.Vector(0, 2.5, 0)
            grid = gl.GLGridItem()
            grid.setSize(10, 10)
            grid.setSpacing(0.5, 0.5)
            grid.translate(0, 2.5, -1.2)
            self.view.addItem(grid)
            axes = gl.GLAxisItem()
            axes.setSize(0.5, 0.5, 0.5)
            self.view.addItem(axes)
            self.scatter = gl.GLScatterPlotItem(
                pos=np.zeros((1, 3)), size=self.point_size, pxMode=True, glOptions="opaque"
            )
            self.view.addItem(self.scatter)
            self._lay.addWidget(self.host)

    def set_cloud(self, xyz: np.ndarray, rgb: np.ndarray | None):
        """Draw a cloud (metres, OpenCV camera axes; RGB uint8 colours or None): at most
        ``budget`` of its points."""
        if self.scatter is None or self.view is None:
            return
        pos, rgba = drawn_cloud(PointCloud(np.asarray(xyz, np.float32), rgb), self.budget)
        self.set_points(pos, rgba, len(xyz))

    def set_points(self, pos: np.ndarray, rgba: np.ndarray, cloud_points: int | None = None):
        """Draw points already in the scene's axes with RGBA colours 0-1, both float32 (as
        core.depth.display.drawn_cloud makes them in the live loop's worker): no conversion here."""
        if self.scatter is None or self.view is None:
            return
        self.cloud_points = len(pos) if cloud_points is None else int(cloud_points)
        if len(pos) == 0:  # nothing left (a depth cut nearer than the scene): no stale points
            self.scatter.setVisible(False)
            self.points = 0
            return
        self.scatter.setVisible(True)
        self.scatter.setData(pos=pos, color=rgba, size=self.point_size)
        self.points = len(pos)

    def camera(self) -> dict:
        if self.view is None:
            return {}
        o = self.view.opts
        return {
            "distance": o["distance"],
            "elevation": o["elevation"],
            "azimuth": o["azimuth"],
            "center": tuple(o["center"]),
        }
