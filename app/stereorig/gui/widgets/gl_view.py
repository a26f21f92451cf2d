"""GLView: pyqtgraph's 3D view in a native child window (QOpenGLWindow in a window container)
instead of a QOpenGLWidget.

Why: a QOpenGLWidget anywhere in a window makes Qt composite the *whole* window through OpenGL
on every repaint. Under Mesa's software renderer (llvmpipe, what these machines and many lab
PCs without a GPU driver have) that cost 55 % of a core on the Depth step even with the 3D view
hidden, starving the matcher. A QOpenGLWindow renders into its own native window; the rest of the
window stays raster-painted. pyqtgraph documents GLViewMixin for exactly this use.
"""

from __future__ import annotations

import shiboken6
from pyqtgraph.opengl.GLViewWidget import GLViewMixin
from PySide6 import QtCore, QtGui, QtOpenGL, QtWidgets


class GLViewWindow(GLViewMixin, QtOpenGL.QOpenGLWindow):
    """pyqtgraph's camera, items and mouse control on a QOpenGLWindow."""

    def devicePixelRatioF(self) -> float:  # QWidget's name, used by the mixin
        return float(self.devicePixelRatio())

    def rect(self) -> QtCore.QRect:  # QWidget's, used by GLTextItem (the baseline label)
        return QtCore.QRect(0, 0, self.width(), self.height())


class GLView(QtWidgets.QWidget):
    """A widget hosting a GLViewWindow. ``view`` has the GLViewWidget API (addItem, opts,
    setCameraPosition, setBackgroundColor, grabFramebuffer)."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.view = GLViewWindow()
        self.container = QtWidgets.QWidget.createWindowContainer(self.view, self)
        self.container.setFocusPolicy(QtCore.Qt.ClickFocus)
        self.container.setMinimumSize(64, 64)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.container)

    def dispose(self):
        """Delete the container, and with it the GL window, now. Call when the top-level window
        closes: left to teardown order, Qt re-parents the GL window to the top-level's native
        window and, at QApplication exit, crashes in QWindowContainer::toplevelAboutToBeDestroyed
        (seen as a segfault after the last GUI test)."""
        if self.container is not None:
            shiboken6.delete(self.container)
            self.container = None
            self.view = None

    def grab_image(self) -> QtGui.QImage:
        """What the view shows now (rendered into an image, for screenshots and tests)."""
        return self.view.grabFramebuffer()


def grab_with_gl(widget: QtWidgets.QWidget) -> QtGui.QPixmap:
    """widget.grab() plus the contents of every visible GLView inside it: a native GL child
    window is not part of QWidget.grab()."""
    pix = widget.grab()
    painter = QtGui.QPainter(pix)
    try:
        for host in widget.findChildren(GLView):
            if host.view is None or not host.isVisible() or not host.view.isExposed():
                continue
            img = host.grab_image()
            if img.isNull():
                continue
            top_left = host.container.mapTo(widget, QtCore.QPoint(0, 0))
            target = QtCore.QRect(top_left, host.container.size())
            painter.drawImage(target, img)
    finally:
        painter.end()
    return pix


def dispose_gl_views(widget: QtWidgets.QWidget):
    for host in widget.findChildren(GLView):
        host.dispose()
