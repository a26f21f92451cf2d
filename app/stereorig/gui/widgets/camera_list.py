"""CameraList: the cameras the OS reports, each with a live thumbnail grabbed in the background,
so the technician can tell which device is which."""

from __future__ import annotations

import cv2
import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from stereorig.core.acquire.cameras import CameraInfo, CameraSettings, list_cameras, open_capture
from stereorig.gui.jobs import start_job


def probe_thumbnail(index: int, backend: str, size=(160, 120)) -> np.ndarray | None:
    """One frame from camera *index*, scaled to a thumbnail; None if it gives nothing."""
    try:
        cap = open_capture(CameraSettings(index, backend, (640, 480), 30.0))
    except Exception:
        return None
    try:
        for _ in range(3):
            ok, frame = cap.read()
            if ok and frame is not None:
                return cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
    finally:
        cap.release()
    return None


def to_qimage(bgr: np.ndarray) -> QtGui.QImage:
    rgb = np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    h, w = rgb.shape[:2]
    return QtGui.QImage(rgb.data, w, h, 3 * w, QtGui.QImage.Format_RGB888).copy()


class CameraList(QtWidgets.QListWidget):
    """Emits ``camerasFound(list[CameraInfo])`` after each refresh."""

    camerasFound = QtCore.Signal(list)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setViewMode(QtWidgets.QListView.IconMode)
        self.setIconSize(QtCore.QSize(160, 120))
        self.setResizeMode(QtWidgets.QListView.Adjust)
        self.setMinimumHeight(170)
        self.cameras: list[CameraInfo] = []
        self.backend = "any"

    def refresh(self, backend: str = "any", thumbnails: bool = True):
        self.backend = backend
        self.clear()
        self.addItem("looking for cameras…")
        start_job(lambda: self._scan(backend, thumbnails), done=self._show, failed=self._failed, owner=self)

    @staticmethod
    def _scan(backend, thumbnails):
        cams = list_cameras(backend)
        return [(c, probe_thumbnail(c.index, backend) if thumbnails else None) for c in cams]

    def _show(self, found):
        self.clear()
        self.cameras = [c for c, _ in found]
        if not found:
            self.addItem("No camera found. Plug one in and press Refresh, or use the synthetic rig.")
        for cam, thumb in found:
            item = QtWidgets.QListWidgetItem(f"{cam.index}: {cam.name}")
            if thumb is not None:
                item.setIcon(QtGui.QIcon(QtGui.QPixmap.fromImage(to_qimage(thumb))))
            else:
                item.setToolTip("no picture: the camera may be in use by another program")
            item.setData(QtCore.Qt.UserRole, cam.index)
            self.addItem(item)
        self.camerasFound.emit(self.cameras)

    def _failed(self, msg):
        self.clear()
        self.addItem(f"Could not list cameras: {msg}")
        self.camerasFound.emit([])
