"""The mouse wheel over a spin box in a scrolling panel scrolls the panel; the box changes only
once it has the focus (issue 25: the Interval box went from 1.0 s to 13.0 s while scrolling)."""

from PySide6 import QtCore, QtGui, QtWidgets


def _wheel(widget, steps=-3):
    pos = QtCore.QPointF(widget.width() / 2, widget.height() / 2)
    ev = QtGui.QWheelEvent(
        pos, widget.mapToGlobal(pos), QtCore.QPoint(), QtCore.QPoint(0, 120 * steps),
        QtCore.Qt.NoButton, QtCore.Qt.NoModifier, QtCore.Qt.NoScrollPhase, False,
    )  # fmt: skip
    QtWidgets.QApplication.sendEvent(widget, ev)


def test_the_wheel_scrolls_the_panel_not_the_box_under_it(qtbot):
    from stereorig.gui.app import make_app

    make_app()
    area = QtWidgets.QScrollArea()
    inner = QtWidgets.QWidget()
    lay = QtWidgets.QVBoxLayout(inner)
    spin = QtWidgets.QDoubleSpinBox(value=1.0, maximum=100)
    combo = QtWidgets.QComboBox()
    combo.addItems(["a", "b", "c"])
    lay.addWidget(spin)
    lay.addWidget(combo)
    lay.addSpacing(2000)  # taller than the view: the panel scrolls
    area.setWidget(inner)
    area.resize(300, 200)
    qtbot.addWidget(area)
    area.show()
    qtbot.waitExposed(area)
    bar = area.verticalScrollBar()
    assert bar.value() == 0
    _wheel(spin)
    _wheel(combo)
    assert spin.value() == 1.0 and combo.currentIndex() == 0
    assert bar.value() > 0  # the panel scrolled instead
    area.activateWindow()
    qtbot.waitUntil(area.isActiveWindow, timeout=3000)
    spin.setFocus(QtCore.Qt.TabFocusReason)
    qtbot.waitUntil(spin.hasFocus, timeout=3000)
    _wheel(spin, steps=1)
    assert spin.value() == 2.0  # focused: the wheel is the box's
