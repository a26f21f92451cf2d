"""Starts the desktop application."""

from __future__ import annotations

import sys


def make_app(argv=None):
    import pyqtgraph as pg
    from PySide6 import QtWidgets

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(list(argv or sys.argv[:1]))
    app.setApplicationName("stereorig")
    app.setOrganizationName("stereorig")
    pg.setConfigOptions(imageAxisOrder="row-major", antialias=False)
    return app


def run(args=None) -> int:
    app = make_app()
    from stereorig.gui.window import MainWindow

    w = MainWindow()
    w.show()
    return app.exec()
