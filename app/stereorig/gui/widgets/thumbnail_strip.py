"""ThumbnailStrip: the kept pairs as a row of thumbnails; Delete removes the selected one."""

from __future__ import annotations

import cv2
from PySide6 import QtCore, QtGui, QtWidgets

from stereorig.gui.widgets.camera_list import to_qimage


class ThumbnailStrip(QtWidgets.QWidget):
    deleteRequested = QtCore.Signal(int)  # pair index

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.list = QtWidgets.QListWidget()
        self.list.setViewMode(QtWidgets.QListView.IconMode)
        self.list.setFlow(QtWidgets.QListView.LeftToRight)
        self.list.setWrapping(False)
        self.list.setIconSize(QtCore.QSize(96, 72))
        self.list.setFixedHeight(112)
        self.delete_button = QtWidgets.QPushButton("Delete pair")
        self.delete_button.clicked.connect(self._delete)
        self.delete_button.setEnabled(False)  # until a pair is selected
        self.list.currentItemChanged.connect(
            lambda cur, _prev: self.delete_button.setEnabled(cur is not None)
        )
        lay.addWidget(self.list, 1)
        lay.addWidget(self.delete_button)

    def add(self, index: int, left_bgr):
        small = cv2.resize(left_bgr, (96, 72), interpolation=cv2.INTER_AREA)
        item = QtWidgets.QListWidgetItem(
            QtGui.QIcon(QtGui.QPixmap.fromImage(to_qimage(small))), f"{index:02d}"
        )
        item.setData(QtCore.Qt.UserRole, index)
        self.list.addItem(item)
        self.list.scrollToItem(item)

    def remove(self, index: int):
        for i in range(self.list.count()):
            if self.list.item(i).data(QtCore.Qt.UserRole) == index:
                self.list.takeItem(i)
                return

    def clear(self):
        self.list.clear()

    def indices(self) -> list[int]:
        return [self.list.item(i).data(QtCore.Qt.UserRole) for i in range(self.list.count())]

    def _delete(self):
        item = self.list.currentItem()
        if item is not None:
            self.deleteRequested.emit(int(item.data(QtCore.Qt.UserRole)))
