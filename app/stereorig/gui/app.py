"""Starts the desktop application."""

from __future__ import annotations

import os
import sys


def share_gl_contexts():
    """The extrinsics and cloud views each have an OpenGL context; pyqtgraph caches its shader
    programs, so the contexts must share resources (set before the QApplication exists)."""
    from PySide6 import QtCore

    if QtCore.QCoreApplication.instance() is None:
        QtCore.QCoreApplication.setAttribute(QtCore.Qt.AA_ShareOpenGLContexts)


def single_threaded_opencv():
    """The window parallelises across threads (capture, each page's processor, the Depth step's
    frame-parallel workers, background jobs), so OpenCV's own thread pool is turned off: its
    stripes waited on each other whenever the GUI thread took a core, and the Depth step dropped
    1-10 % of a 30 fps stream at 640x360 that frame-parallel workers keep whole (docs/performance.md)."""
    import cv2

    cv2.setNumThreads(1)


def make_app(argv=None):
    import pyqtgraph as pg
    from PySide6 import QtWidgets

    share_gl_contexts()
    single_threaded_opencv()
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(list(argv or sys.argv[:1]))
    app.setApplicationName("stereorig")
    app.setOrganizationName("stereorig")
    pg.setConfigOptions(imageAxisOrder="row-major", antialias=False)
    if not hasattr(app, "_stereorig_gc"):
        # Python's cyclic garbage collector runs in whichever thread allocates when its
        # threshold is crossed; a Qt widget in a collected cycle would then be destroyed in a
        # worker thread, which deadlocks (seen: a worker importing pairs stuck in ~QObject
        # waiting for the GIL). pyqtgraph's collector disables automatic collection and
        # collects on a GUI-thread timer instead.
        from pyqtgraph.util.garbage_collector import GarbageCollector

        app._stereorig_gc = GarbageCollector(interval=1.0)
    from stereorig.gui.wheel_guard import install_wheel_guard

    install_wheel_guard(app)  # the wheel scrolls panels, not the spin box under the pointer
    return app


def pump(ms: float):
    """Let the event loop run for *ms* milliseconds (scripts and checks without pytest-qt)."""
    import time

    from PySide6 import QtWidgets

    app = QtWidgets.QApplication.instance()
    end = time.monotonic() + ms / 1000
    while time.monotonic() < end:
        app.processEvents()
        time.sleep(0.01)


def quit_on_signals(window, signals=None) -> list:
    """SIGTERM (logout, a service manager, ``kill``) and SIGINT (Ctrl+C in the terminal) take
    File > Quit's path: the window closes (workers stopped, cameras released, recordings closed,
    settings saved) and the event loop ends with exit code 0. Python runs signal handlers only
    between its own bytecodes, so a short timer gives it the chance while Qt waits for events.
    Returns the signals handled."""
    import signal

    from PySide6 import QtCore, QtWidgets

    wanted = signals or [s for s in ("SIGTERM", "SIGINT", "SIGHUP") if hasattr(signal, s)]
    handled = []

    def handler(signum, _frame):
        # queued: the handler may run inside any Python call made by the event loop
        QtCore.QTimer.singleShot(0, lambda: (window.close(), QtWidgets.QApplication.quit()))

    for name in wanted:
        signal.signal(getattr(signal, name), handler)
        handled.append(name)
    tick = QtCore.QTimer(window, interval=100)
    tick.timeout.connect(lambda: None)
    tick.start()
    window._signal_tick = tick
    return handled


def run(args=None) -> int:
    app = make_app()
    from stereorig.gui.window import MainWindow

    w = MainWindow()
    w.show()
    quit_on_signals(w)
    if os.environ.get("STEREORIG_ANNOUNCE"):  # for scripts and tests that wait for the window
        print(f"stereorig: window open, pid {os.getpid()}", file=sys.stderr, flush=True)
    quit_after = getattr(args, "quit_after", None)
    if quit_after:
        from PySide6 import QtCore

        def report_and_quit():
            f = w.rig.latest()
            size = f"{f.left.shape[1]}x{f.left.shape[0]}" if f is not None else "no frames"
            name = w.rig.source.name if w.rig.source else "-"
            print(f"stereorig: main window shown, {w.steps.count()} steps, source {name}, {size}", flush=True)
            w.close()

        QtCore.QTimer.singleShot(int(quit_after * 1000), report_and_quit)
    return app.exec()
