"""Capture step (the thesis' Appendix B, done better): timed checkerboard capture with a
countdown, manual shots (Space), live corners in both views, coverage bars, corner heat maps,
rejection reasons, a thumbnail strip, import from two folders. Every kept pair is on disk in the
session folder before it is shown as kept."""

from __future__ import annotations

import datetime as dt
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from stereorig.core.boards import BoardSpec, detect, orient_pair
from stereorig.core.errors import StereorigError
from stereorig.core.quality import corner_heatmap
from stereorig.core.session import Session
from stereorig.gui.widgets.banner import Banner
from stereorig.gui.widgets.board_editor import BoardEditor
from stereorig.gui.widgets.coverage_bars import CoverageBars
from stereorig.gui.widgets.heatmap_view import HeatmapView
from stereorig.gui.widgets.image_pane import ImagePane
from stereorig.gui.widgets.thumbnail_strip import ThumbnailStrip


@dataclass
class Preview:
    index: int
    left: np.ndarray | None
    right: np.ndarray | None


def preview_job(spec: BoardSpec):
    """Processor function: fast board detection in both views (downscaled, quick when absent)."""

    def run(frame) -> Preview:
        dl = detect(frame.left, spec, fast=True)
        dr = detect(frame.right, spec, fast=True)
        if dl.found and dr.found:
            dr = orient_pair(spec, dl, dr)
        return Preview(frame.index, dl.corners if dl.found else None, dr.corners if dr.found else None)

    return run


def default_session_folder() -> Path:
    return Path.home() / "stereorig-sessions" / dt.datetime.now().strftime("%Y%m%d-%H%M%S")


class CapturePage(QtWidgets.QWidget):
    title = "Capture"
    KEY = "capture-preview"
    sessionChanged = QtCore.Signal()

    def __init__(self, *, controller, parent=None):
        super().__init__(parent)
        self.controller = controller
        outer = QtWidgets.QHBoxLayout(self)
        side = QtWidgets.QVBoxLayout()
        outer.addLayout(side, 0)
        # session
        sbox = QtWidgets.QGroupBox("Session folder")
        sl = QtWidgets.QVBoxLayout(sbox)
        self.folder = QtWidgets.QLineEdit(str(default_session_folder()))
        row = QtWidgets.QHBoxLayout()
        choose = QtWidgets.QPushButton("Choose…")
        choose.clicked.connect(self._choose_folder)
        imp = QtWidgets.QPushButton("Import pairs…")
        imp.clicked.connect(self._import_dialog)
        row.addWidget(choose)
        row.addWidget(imp)
        sl.addWidget(self.folder)
        sl.addLayout(row)
        self.session_label = QtWidgets.QLabel("no pairs yet")
        sl.addWidget(self.session_label)
        side.addWidget(sbox)
        self.board = BoardEditor()
        self.board.set_spec("checkerboard:9x6:25")
        self.board.changed.connect(self._board_changed)
        side.addWidget(self.board)
        print_btn = QtWidgets.QPushButton("Print board…")
        print_btn.clicked.connect(self._print_board)
        side.addWidget(print_btn)
        self.synthetic_board = QtWidgets.QCheckBox(
            "Synthetic rig: move a board through the scene", checked=True
        )
        self.synthetic_board.toggled.connect(lambda _: self._sync_synthetic_board())
        side.addWidget(self.synthetic_board)
        # timed capture
        tbox = QtWidgets.QGroupBox("Timed capture")
        tl = QtWidgets.QFormLayout(tbox)
        self.count = QtWidgets.QSpinBox(minimum=1, maximum=500, value=50)
        self.interval = QtWidgets.QDoubleSpinBox(minimum=0.2, maximum=60, value=2.0, decimals=1, suffix=" s")
        tl.addRow("Pairs", self.count)
        tl.addRow("Interval", self.interval)
        buttons = QtWidgets.QHBoxLayout()
        self.start_button = QtWidgets.QPushButton("Start")
        self.pause_button = QtWidgets.QPushButton("Pause")
        self.stop_button = QtWidgets.QPushButton("Stop")
        self.start_button.clicked.connect(self.start)
        self.pause_button.clicked.connect(self.toggle_pause)
        self.stop_button.clicked.connect(self.stop)
        for b in (self.start_button, self.pause_button, self.stop_button):
            buttons.addWidget(b)
        tl.addRow(buttons)
        self.now_button = QtWidgets.QPushButton("Capture now (Space)")
        self.now_button.clicked.connect(self.capture_now)
        tl.addRow(self.now_button)
        self.countdown = QtWidgets.QLabel("–")
        self.countdown.setAlignment(QtCore.Qt.AlignCenter)
        self.countdown.setStyleSheet("font-size:28px; font-weight:700;")
        tl.addRow(self.countdown)
        self.progress = QtWidgets.QProgressBar()
        tl.addRow(self.progress)
        side.addWidget(tbox)
        self.coverage = CoverageBars()
        side.addWidget(self.coverage)
        side.addStretch(1)
        # views
        main = QtWidgets.QVBoxLayout()
        outer.addLayout(main, 1)
        self.banner = Banner()
        main.addWidget(self.banner)
        self.last = QtWidgets.QLabel("")
        self.last.setStyleSheet("font-size:14px;")
        main.addWidget(self.last)
        views = QtWidgets.QHBoxLayout()
        self.left_view, self.right_view = ImagePane("left"), ImagePane("right")
        views.addWidget(self.left_view)
        views.addWidget(self.right_view)
        main.addLayout(views, 3)
        heat = QtWidgets.QHBoxLayout()
        self.heat_left, self.heat_right = (
            HeatmapView("corners seen, left"),
            HeatmapView("corners seen, right"),
        )
        heat.addWidget(self.heat_left)
        heat.addWidget(self.heat_right)
        main.addLayout(heat, 1)
        self.strip = ThumbnailStrip()
        self.strip.deleteRequested.connect(self.delete_pair)
        main.addWidget(self.strip)
        QtGui.QShortcut(
            QtGui.QKeySequence(QtCore.Qt.Key_Space),
            self,
            self.capture_now,
            context=QtCore.Qt.ApplicationShortcut,  # also with the focus in a 3D view (native window)
        )
        self._timer = QtCore.QTimer(self, interval=100)
        self._timer.timeout.connect(self._tick)
        self.running = False
        self.paused = False
        self.busy = False
        self.next_shot = 0.0
        self.kept_in_run = 0
        self.shots = 0
        self._shown_seq = -1
        self._last_preview = None
        self.log: list[tuple[bool, str]] = []
        controller.sourceChanged.connect(lambda _: self._sync_synthetic_board())
        self._update_buttons()

    # -- session ----------------------------------------------------------------------------
    @property
    def session(self) -> Session | None:
        return getattr(self.controller, "session", None)

    def ensure_session(self) -> Session:
        s = self.session
        folder = Path(self.folder.text()).expanduser()
        if s is None or s.folder.resolve() != folder.resolve() or s.board != self.board.spec():
            s = Session.create(
                folder, self.board.spec(), self.controller.source.name if self.controller.source else ""
            )
            self.set_session(s)
        return s

    def set_session(self, s: Session):
        self.controller.session = s
        self.folder.setText(str(s.folder))
        self.board.set_spec(s.board)
        self.strip.clear()
        from stereorig.core.sources import read_image

        for p in s.pairs:
            try:
                self.strip.add(p.index, read_image(s.path(p.left)))
            except StereorigError:
                pass
        self._refresh_stats()
        self.sessionChanged.emit()

    def open_session(self, folder):
        self.set_session(Session.open(folder))

    def _choose_folder(self):
        d = QtWidgets.QFileDialog.getExistingDirectory(self, "Session folder", self.folder.text())
        if not d:
            return
        if (Path(d) / "session.json").exists():
            try:
                self.open_session(d)
            except StereorigError as e:
                self.banner.show_message(str(e), "error")
        else:
            self.folder.setText(d)

    def _refresh_stats(self):
        s = self.session
        if s is None:
            return
        self.session_label.setText(f"{len(s.pairs)} pairs in {s.folder}")
        self.coverage.set_coverage(s.coverage())
        if s.image_size:
            self.heat_left.set_counts(
                corner_heatmap([p.corners_left for p in s.pairs], s.image_size), s.image_size
            )
            self.heat_right.set_counts(
                corner_heatmap([p.corners_right for p in s.pairs], s.image_size), s.image_size
            )

    def delete_pair(self, index: int):
        try:
            self.session.delete_pair(index)
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return
        self.strip.remove(index)
        self._refresh_stats()
        self.sessionChanged.emit()

    def import_pairs(self, left_dir, right_dir, done=None):
        from stereorig.core.jobs import run_job
        from stereorig.core.sources import image_pairs

        try:
            pairs = image_pairs(left_dir, right_dir)
            s = self.ensure_session()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return None

        def finished(results):
            bad = [f"{Path(p).name}: {r.reason}" for p, r in results if not r.accepted]
            self.set_session(s)
            msg = f"imported {len(results) - len(bad)} of {len(results)} pairs"
            self.banner.show_message(msg + (f"; skipped {'; '.join(bad[:4])}" if bad else ""), "info")
            if done:
                done(results)

        return self.controller.run_in_background(
            lambda: run_job(s.import_pairs(pairs)), finished, lambda m: self.banner.show_message(m, "error")
        )

    def _import_dialog(self):
        a = QtWidgets.QFileDialog.getExistingDirectory(self, "Folder of LEFT images")
        if not a:
            return
        b = QtWidgets.QFileDialog.getExistingDirectory(self, "Folder of RIGHT images")
        if b:
            self.import_pairs(a, b)

    def _print_board(self):
        from stereorig.core.boards import render_board

        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Print board", "board.pdf", "PDF (*.pdf);;PNG (*.png);;SVG (*.svg)"
        )
        if not path:
            return
        try:
            render_board(self.board.spec(), path)
            self.banner.show_message(f"Written {path}: print at 100 % and check the 100 mm bar.", "info")
        except StereorigError as e:
            self.banner.show_message(str(e), "error")

    # -- board / preview --------------------------------------------------------------------
    def _board_changed(self):
        try:
            spec = self.board.spec()
        except StereorigError:
            return
        if self.controller.processor(self.KEY) is not None:
            self.controller.start_processor(self.KEY, preview_job(spec))
        self._sync_synthetic_board()

    def _sync_synthetic_board(self):
        src = self.controller.source
        if src is None or getattr(src, "kind", "") != "synthetic" or not self.isVisible():
            return
        try:
            spec = self.board.spec().to_spec()
        except StereorigError:
            return
        want = spec if self.synthetic_board.isChecked() else None
        src.request(board=want, board_period=max(1, int(round(src.fps * 1.0))))

    def activate(self):
        try:
            self.controller.start_processor(self.KEY, preview_job(self.board.spec()))
        except StereorigError:
            pass
        self._sync_synthetic_board()

    def deactivate(self):
        if self.running and not self.paused:
            self.toggle_pause()
        self.controller.stop_processor(self.KEY)
        src = self.controller.source
        if src is not None and getattr(src, "kind", "") == "synthetic" and src.config.board:
            src.request(board=None)

    # -- timed capture ----------------------------------------------------------------------
    def start(self):
        try:
            self.ensure_session()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return
        self.running, self.paused = True, False
        self.kept_in_run = self.shots = 0
        self.progress.setRange(0, self.count.value())
        self.progress.setValue(0)
        self.next_shot = time.monotonic() + self.interval.value()
        self._timer.start()
        self._update_buttons()

    def toggle_pause(self):
        if not self.running:
            return
        self.paused = not self.paused
        if not self.paused:
            self.next_shot = time.monotonic() + self.interval.value()
        self._update_buttons()

    def stop(self):
        self.running = self.paused = False
        self._timer.stop()
        self.countdown.setText("–")
        self._update_buttons()

    def _update_buttons(self):
        self.start_button.setEnabled(not self.running)
        self.pause_button.setEnabled(self.running)
        self.pause_button.setText("Resume" if self.paused else "Pause")
        self.stop_button.setEnabled(self.running)

    def _tick(self):
        if not self.running or self.paused:
            self.countdown.setText("paused" if self.paused else "–")
            return
        left = self.next_shot - time.monotonic()
        self.countdown.setText(f"{max(0.0, left):.1f} s")
        if left <= 0 and not self.busy:
            self.shoot()
            self.next_shot = time.monotonic() + self.interval.value()

    def capture_now(self):
        try:
            self.ensure_session()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return
        if not self.busy:
            self.shoot()

    def shoot(self):
        frame = self.controller.latest()
        if frame is None:
            self.banner.show_message("No frames: start a source on the Rig step.", "warning")
            return
        s = self.ensure_session()
        prev = self._last_preview
        prev_corners = prev.left if prev is not None and prev.index < frame.index else None
        self.busy = True
        self.shots += 1
        self.countdown.setText("shot!")
        self.controller.run_in_background(
            lambda: (frame, s.add_pair(frame.left, frame.right, prev_left_corners=prev_corners)),
            self._shot_done,
            self._shot_failed,
        )

    def _shot_failed(self, msg):
        self.busy = False
        self.banner.show_message(f"Could not save the pair: {msg}", "error")
        self.stop()

    def _shot_done(self, out):
        self.busy = False
        frame, res = out
        self.log.append((res.accepted, res.reason))
        if res.accepted:
            self.kept_in_run += 1
            self.strip.add(res.record.index, frame.left)
            self.last.setText(f"<span style='color:#188038'>Kept pair {res.record.index:02d}</span>")
            self._refresh_stats()
            self.sessionChanged.emit()
        else:
            self.last.setText(f"<span style='color:#c5221f'>Rejected: {res.reason}</span>")
        if self.running:
            self.progress.setValue(self.kept_in_run)
            if self.kept_in_run >= self.count.value():
                self.stop()
                self.last.setText(self.last.text() + f" — done: {self.kept_in_run} pairs kept")

    # -- live -------------------------------------------------------------------------------
    def refresh_view(self):
        proc = self.controller.processor(self.KEY)
        if proc is not None:
            _, pv = proc.outbox.peek()
            if pv is not None and pv is not self._last_preview:
                self._last_preview = pv
                self.left_view.set_markers(pv.left)
                self.right_view.set_markers(pv.right)
        self._shown_seq, f = self.controller.frame_since(self._shown_seq)
        if f is None:
            return
        self.left_view.set_image(f.left)
        self.right_view.set_image(f.right)

    # -- settings ---------------------------------------------------------------------------
    def settings(self) -> dict:
        return {
            "board": self.board.spec().to_spec() if not self.board.error.text() else "",
            "count": self.count.value(),
            "interval": self.interval.value(),
            "synthetic_board": self.synthetic_board.isChecked(),
        }

    def restore(self, s: dict):
        if not isinstance(s, dict):
            return
        try:
            if s.get("board"):
                self.board.set_spec(s["board"])
        except StereorigError:
            pass
        if isinstance(s.get("count"), int):
            self.count.setValue(s["count"])
        if isinstance(s.get("interval"), (int, float)):
            self.interval.setValue(float(s["interval"]))
        if isinstance(s.get("synthetic_board"), bool):
            self.synthetic_board.setChecked(s["synthetic_board"])
