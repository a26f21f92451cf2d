"""MainWindow: the workflow steps in a side bar, one page per step, menus, a status bar with
source, resolution, capture and processing rates. Pages repaint on a timer from the latest
results; nothing heavy runs on the GUI thread."""

from __future__ import annotations

import base64
import html
import logging

from PySide6 import QtCore, QtGui, QtWidgets

from stereorig import __version__
from stereorig.core.errors import StereorigError
from stereorig.core.rig import Rig
from stereorig.core.settings import load_settings, save_settings
from stereorig.gui.bridge import RigBridge
from stereorig.gui.export import export_said, export_with_dialog
from stereorig.gui.pages.page import Page
from stereorig.gui.steps import STEPS
from stereorig.gui.widgets.gl_view import dispose_gl_views
from stereorig.gui.widgets.status_bar import ElidedLabel, StatusBar
from stereorig.gui.widgets.step_stack import StepStack

log = logging.getLogger("stereorig.gui")


class MainWindow(QtWidgets.QMainWindow):
    REPAINT_MS = 33
    STATUS_MS = 500

    # Live consumers run below the GUI thread's priority: they have a frame of slack, the event
    # loop and the X server/software GL do not. Depth step with the 3D view, longest event-loop
    # gap in 3 s: 25-28 ms at equal priority with outliers of 66-77 ms in the full suite, 20-26 ms
    # with the workers at nice +5; frames shown and latency unchanged within run-to-run noise
    # (scripts/gui_bench.py --nice 0 / 5).
    NICE = 5

    def __init__(
        self,
        settings: dict | None = None,
        warnings: list[str] | None = None,
        autostart: bool = True,
        rig: Rig | None = None,
    ):
        super().__init__()
        self.setWindowTitle("stereorig")
        self.resize(*self._fitting_size(1400, 860))
        if settings is None:
            settings, warnings = load_settings()
        self.settings_data = settings
        self.rig = rig if rig is not None else Rig(nice=self.NICE)
        self.bridge = RigBridge(self.rig, self)
        self.pages: dict[str, Page] = {}
        self.steps = QtWidgets.QListWidget()
        self.steps.setFixedWidth(150)
        self.steps.setStyleSheet("QListWidget{font-size:15px;} QListWidget::item{padding:10px 8px;}")
        self.stack = StepStack()
        for i, step in enumerate(STEPS):
            page = step.factory(rig=self.rig, bridge=self.bridge)
            self.pages[step.key] = page
            self.stack.addWidget(page)
            self.steps.addItem(f"{i + 1}  {step.title}")
        central = QtWidgets.QWidget()
        lay = QtWidgets.QHBoxLayout(central)
        lay.setContentsMargins(4, 4, 4, 4)
        column = QtWidgets.QVBoxLayout()
        column.setContentsMargins(0, 0, 0, 0)
        column.addWidget(self.steps, 1)
        self.guide_button = QtWidgets.QPushButton("Guide to this step")
        self.guide_button.setFixedWidth(150)
        self.guide_button.setToolTip(
            "What to do on this step, what good looks like, and what to do when it is not (F1)"
        )
        self.guide_button.clicked.connect(lambda: self.show_guide())
        column.addWidget(self.guide_button)
        lay.addLayout(column)
        lay.addWidget(self.stack, 1)
        self.setCentralWidget(central)
        self._current = None
        self.steps.currentRowChanged.connect(self._step_changed)
        self._build_menus()
        self._build_status()
        self.bridge.connect("sourceChanged", lambda name: self.status_source.setText(name or "no source"))
        self.bridge.connect("sourceFailed", self._source_failed)
        self.bridge.connect("sourceRecovered", self._source_recovered)
        self.bridge.connect("calibrationChanged", self._calibration_changed)
        self.bridge.connect("sessionChanged", self._session_changed)
        self._repaint = QtCore.QTimer(self, interval=self.REPAINT_MS)
        self._repaint.timeout.connect(self._refresh)
        self._repaint.start()
        self.bridge.connect("resultReady", self._result_ready)
        self._status_timer = QtCore.QTimer(self, interval=self.STATUS_MS)
        self._status_timer.timeout.connect(self._update_status)
        self._status_timer.start()
        self._restore(settings)
        warnings = list(warnings or []) + self._reload_calibration(settings.get("recent_calibration"))
        for w in warnings:
            self.statusBar().showMessage(f"Warning: {w}", 10000)
        if self.steps.currentRow() < 0:
            self.steps.setCurrentRow(0)
        if autostart:
            QtCore.QTimer.singleShot(0, self.pages["rig"].apply)

    # -- structure --------------------------------------------------------------------------
    def _build_menus(self):
        mb = self.menuBar()
        f = mb.addMenu("&File")
        f.addAction("Open session…", lambda: self.open_session(), QtGui.QKeySequence.Open)
        f.addAction("Load calibration…", lambda: self.load_calibration(), "Ctrl+L")
        self.export_action = f.addAction("Export calibration…", lambda: self.export_calibration(), "Ctrl+E")
        f.addSeparator()
        f.addAction("Quit", self.close, QtGui.QKeySequence.Quit)
        v = mb.addMenu("&View")
        for i, step in enumerate(STEPS):
            act = v.addAction(step.title, lambda i=i: self.steps.setCurrentRow(i), step.shortcut)
            act.setObjectName(f"step_{step.key}")
        v.addSeparator()
        v.addAction(
            "Full screen", lambda: self.showNormal() if self.isFullScreen() else self.showFullScreen(), "F11"
        )
        h = mb.addMenu("&Help")
        h.addAction("User guide (this step)", lambda: self.show_guide(), "F1")
        h.addAction("Keyboard shortcuts", self.show_shortcuts, "Ctrl+F1")
        h.addAction("About stereorig", self.show_about)
        # Application-wide: a native child window (the 3D views) with the keyboard focus is not
        # this window to Qt's shortcut map, and window shortcuts would stop working there.
        for menu in (f, v, h):
            for act in menu.actions():
                act.setShortcutContext(QtCore.Qt.ApplicationShortcut)

    def _build_status(self):
        # the message elides on the left, the texts on the right have a maximum width: at 1366
        # the message ran into them ("board checkerb…"; gui/widgets/status_bar.py)
        sb = StatusBar()
        self.setStatusBar(sb)
        self.status_source = ElidedLabel("no source", max_width=200)
        self.status_size = QtWidgets.QLabel("–")
        self.status_capture = QtWidgets.QLabel("capture – fps")
        self.status_process = QtWidgets.QLabel("processing – fps")
        self.status_calib = ElidedLabel("no calibration", max_width=330)
        for w in (
            self.status_source,
            self.status_size,
            self.status_capture,
            self.status_process,
            self.status_calib,
        ):
            sb.addPermanentWidget(w)

    def _fitting_size(self, w: int, h: int) -> tuple[int, int]:
        """(w, h) or less: the first window fits the screen's available area (a laptop's)."""
        screen = self.screen() or QtGui.QGuiApplication.primaryScreen()
        if screen is None:
            return w, h
        avail = screen.availableGeometry()
        return min(w, avail.width()), min(h, avail.height())

    def page(self, key: str):
        return self.pages[key]

    # -- behaviour --------------------------------------------------------------------------
    def _step_changed(self, row: int):
        if self._current is not None:
            self._current.deactivate()
        self.stack.setCurrentIndex(row)
        self._current = self.stack.currentWidget()
        self._current.activate()

    def current_page(self) -> Page:
        return self.stack.currentWidget()

    def _refresh(self):
        self.current_page().refresh_view()

    def _result_ready(self, key: str):
        page = self.current_page()
        if page.KEY and page.KEY == key:
            page.refresh_view()

    def _update_status(self):
        f = self.rig.latest()
        if f is not None:
            self.status_size.setText(f"{f.left.shape[1]}x{f.left.shape[0]}")
        self.status_capture.setText(f"capture {self.rig.capture_fps():.1f} fps")
        busy = bool(self.current_page().KEY) and self.rig.consumer(self.current_page().KEY) is not None
        self.status_process.setText(
            f"processing {self.rig.processing_fps(self.current_page().KEY):.1f} fps"
            if busy
            else "processing —"
        )

    def _source_failed(self, msg: str):
        self.statusBar().showMessage(f"Source stopped: {msg}", 8000)

    def _source_recovered(self):
        # the stall is over: its message does not stay beside "capture 30 fps"
        if self.statusBar().currentMessage().startswith("Source stopped: no frame from"):
            self.statusBar().clearMessage()

    def _calibration_changed(self, c):
        if c is None:
            self.status_calib.setText("no calibration")
            return
        self.status_calib.setText(
            f"calibration: {self.rig.calibration_origin}, baseline {c.baseline_mm:.1f} mm"
        )
        self.status_calib.setToolTip(str(self.rig.calibration_path or self.rig.calibration_origin))

    def _session_changed(self, s):
        if s is not None:
            n = len(s.pairs)
            self.statusBar().showMessage(  # what the session held when opened (not a live count)
                f"Session opened: {s.folder} ({n} pair{'' if n == 1 else 's'}, board {s.board.to_spec()})",
                8000,
            )

    def _reload_calibration(self, path) -> list[str]:
        """The calibration used last time, loaded again at start (its file named in the status
        bar); a file that has gone or is damaged is only a warning."""
        if not isinstance(path, str) or not path:
            return []
        try:
            self.rig.load_calibration(path)
        except (StereorigError, OSError) as e:
            return [f"the last calibration was not loaded: {e}"]
        return []

    def open_session(self, folder: str | None = None) -> bool:
        """File > Open session: the session becomes the rig's, so Capture and Calibrate show it."""
        if not folder:
            folder = QtWidgets.QFileDialog.getExistingDirectory(self, "Open capture session")
        if not folder:
            return False
        try:
            self.rig.open_session(folder)
        except StereorigError as e:
            QtWidgets.QMessageBox.warning(self, "Cannot open the session", str(e))
            return False
        return True

    def load_calibration(self, path: str | None = None):
        if not path:
            path, _ = QtWidgets.QFileDialog.getOpenFileName(
                self, "Load calibration", "", "Calibration (*.yaml *.yml *.xml *.mat)"
            )
        if not path:
            return False
        try:
            self.rig.load_calibration(path)
        except StereorigError as e:
            QtWidgets.QMessageBox.warning(self, "Cannot load the calibration", str(e))
            return False
        self.settings_data["recent_calibration"] = str(path)
        self.statusBar().showMessage(f"Loaded {path}", 5000)
        return True

    def export_calibration(self, path: str | None = None):
        c = self.rig.calibration
        if c is None:
            QtWidgets.QMessageBox.information(
                self, "Export calibration", "There is no calibration to export yet."
            )
            return False
        try:
            path = export_with_dialog(self, c, self.rig.geometry, path)
        except (StereorigError, OSError) as e:
            QtWidgets.QMessageBox.warning(self, "Cannot export the calibration", str(e))
            return False
        if path:
            self.rig.note_calibration_saved(path)  # it is the calibration's file now
            self.statusBar().showMessage(f"Written {path} ({export_said(path)})", 8000)
        return bool(path)

    def show_guide(self):
        """Help > User guide, at the step shown now."""
        from stereorig.gui.widgets.guide_dialog import GuideDialog

        if getattr(self, "_guide", None) is None:
            self._guide = GuideDialog(STEPS, self)
        self._guide.show()
        self._guide.raise_()
        self._guide.show_step(STEPS[max(0, self.steps.currentRow())].key)
        return self._guide

    PAGE_SHORTCUTS = (("Space", "Capture: take a pair now; Depth: freeze / go live"),)

    def shortcuts(self) -> list[tuple[str, str]]:
        """(keys, what) for every menu action that has a shortcut, and the steps' own keys: read
        from the menus, so the list cannot leave one out (it had missed Ctrl+O, Space, Ctrl+F1)."""
        out = []
        for menu_action in self.menuBar().actions():
            for act in menu_action.menu().actions():
                keys = act.shortcut().toString(QtGui.QKeySequence.NativeText)
                if keys:
                    out.append((keys, act.text().replace("&", "").rstrip("…")))
        return out + list(self.PAGE_SHORTCUTS)

    def show_shortcuts(self):
        rows = "".join(f"<tr><td><b>{k}</b></td><td>{html.escape(t)}</td></tr>" for k, t in self.shortcuts())
        QtWidgets.QMessageBox.information(self, "Keyboard shortcuts", f"<table cellpadding=4>{rows}</table>")

    def show_about(self):
        QtWidgets.QMessageBox.about(
            self,
            "About stereorig",
            f"<b>stereorig {__version__}</b><p>Two USB webcams on a bar as a calibrated, live depth "
            "camera.</p>",
        )

    # -- persistence ------------------------------------------------------------------------
    def _restore(self, s: dict):
        try:
            geom = s.get("window", {}).get("geometry")
            if geom:
                self.restoreGeometry(QtCore.QByteArray(base64.b64decode(geom)))
                fw, fh = self._fitting_size(self.width(), self.height())  # saved on a larger screen
                if (fw, fh) != (self.width(), self.height()):
                    self.resize(fw, fh)
            row = s.get("window", {}).get("step", 0)
            if isinstance(row, int) and 0 <= row < len(STEPS):
                self.steps.setCurrentRow(row)
            if isinstance(s.get("last_source"), dict):
                self.pages["rig"].restore(s["last_source"])
            for key, page in self.pages.items():
                if key != "rig":
                    page.restore(s.get("pages", {}).get(key, {}))
            # the rig's own settings (files written before they had a key: from the pages)
            pages = s.get("pages", {}) if isinstance(s.get("pages"), dict) else {}
            old = {
                "matcher": (pages.get("depth") or {}).get("matcher"),
                "working_distance_m": (pages.get("calibrate") or {}).get("working_distance_m"),
            }
            for problem in self.rig.restore_settings(s.get("rig") if isinstance(s.get("rig"), dict) else old):
                log.warning("%s", problem)
        except (ValueError, TypeError, AttributeError) as e:  # a bad value in the file: ignore it
            log.warning("settings ignored: %s", e)

    def collect_settings(self) -> dict:
        out = dict(self.settings_data)
        out["window"] = {
            "geometry": base64.b64encode(bytes(self.saveGeometry())).decode("ascii"),
            "step": self.steps.currentRow(),
        }
        out["last_source"] = self.pages["rig"].settings()
        out["pages"] = {k: p.settings() for k, p in self.pages.items() if k != "rig"}
        out["rig"] = self.rig.settings()
        return out

    def closeEvent(self, event):
        try:
            save_settings(self.collect_settings())
        except OSError as e:
            log.warning("could not save settings: %s", e)
        self._repaint.stop()
        self._status_timer.stop()
        if self._current is not None:
            self._current.deactivate()
        self.bridge.stop()
        self.rig.shutdown(2.0)
        for page in self.pages.values():
            page.shutdown()
        dispose_gl_views(self)
        super().closeEvent(event)
