"""WheelGuard: in a panel that scrolls, the mouse wheel scrolls the panel. A spin box or combo
box under the pointer takes the wheel only once it has the keyboard focus (clicked or tabbed
into): scrolling the Capture panel over the Interval box changed it from 1.0 s to 13.0 s, and
it was saved. Installed once on the application (make_app)."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets


class WheelGuard(QtCore.QObject):
    def eventFilter(self, obj, event):  # noqa: N802 (Qt's name)
        if event.type() != QtCore.QEvent.Wheel or not isinstance(
            obj, (QtWidgets.QAbstractSpinBox, QtWidgets.QComboBox)
        ):
            return False
        if obj.hasFocus():
            return False
        area = obj.parentWidget()
        while area is not None and not isinstance(area, QtWidgets.QAbstractScrollArea):
            area = area.parentWidget()
        if area is None:
            return False  # not in a scrolling panel: the wheel works as Qt has it
        if obj.focusPolicy() == QtCore.Qt.WheelFocus:
            obj.setFocusPolicy(QtCore.Qt.StrongFocus)  # the wheel does not give it the focus either
        QtCore.QCoreApplication.sendEvent(area.viewport(), event)  # the panel scrolls instead
        return True


def install_wheel_guard(app) -> WheelGuard:
    guard = getattr(app, "_stereorig_wheel_guard", None)
    if guard is None:
        guard = app._stereorig_wheel_guard = WheelGuard(app)
        app.installEventFilter(guard)
    return guard
