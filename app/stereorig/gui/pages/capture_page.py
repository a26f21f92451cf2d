"""Capture step (the thesis' Appendix B, done better): timed checkerboard capture with a
countdown, manual shots (Space), live corners in both views, coverage bars, corner heat maps,
rejection reasons, a thumbnail strip, import from two folders. Every kept pair is on disk in the
session folder before it is shown as kept."""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from stereorig.core.calibrate.boards import BoardSpec, detect, orient_pair
from stereorig.core.calibrate.capture import CaptureSchedule
from stereorig.core.calibrate.quality import corner_heatmap
from stereorig.core.calibrate.session import Session
from stereorig.core.errors import StereorigError
from stereorig.gui.jobs import start_job
from stereorig.gui.pages.page import Page
from stereorig.gui.widgets.banner import Banner
from stereorig.gui.widgets.board_editor import BoardEditor
from stereorig.gui.widgets.coverage_bars import CoverageBars
from stereorig.gui.widgets.heatmap_view import HeatmapView
from stereorig.gui.widgets.image_pane import ImagePane
from stereorig.gui.widgets.samples_panel import SamplesPanel
from stereorig.gui.widgets.side_panel import SidePanel
from stereorig.gui.widgets.thumbnail_strip import ThumbnailStrip


@dataclass
class Preview:
    index: int
    left: np.ndarray | None
    right: np.ndarray | None
    frame: object = None  # the StereoFrame the corners were found in (drawn together)


def preview_job(spec: BoardSpec):
    """Processor function: fast board detection in both views (downscaled, quick when absent)."""

    def run(frame) -> Preview:
        dl = detect(frame.left, spec, fast=True)
        dr = detect(frame.right, spec, fast=True)
        if dl.found and dr.found:
            dr = orient_pair(spec, dl, dr)
        return Preview(frame.index, dl.corners if dl.found else None, dr.corners if dr.found else None, frame)

    return run


def default_session_folder() -> Path:
    return Path.home() / "stereorig-sessions" / dt.datetime.now().strftime("%Y%m%d-%H%M%S")


class CapturePage(Page):
    title = "Capture"
    KEY = "capture-preview"

    def __init__(self, *, rig, bridge, parent=None):
        super().__init__(rig=rig, bridge=bridge, parent=parent)
        outer = QtWidgets.QHBoxLayout(self)
        self.side = SidePanel()
        side = self.side.column
        outer.addWidget(self.side, 0)
        # session
        sbox = QtWidgets.QGroupBox("Session folder")
        sl = QtWidgets.QVBoxLayout(sbox)
        self.folder = QtWidgets.QLineEdit(str(default_session_folder()))
        self.folder.setToolTip("Press Enter (or leave the field) to switch to the session in this folder")
        self.folder.editingFinished.connect(lambda: self.choose_folder(self.folder.text()))
        row = QtWidgets.QHBoxLayout()
        choose = QtWidgets.QPushButton("Choose…")
        choose.clicked.connect(self._choose_folder_dialog)
        imp = QtWidgets.QPushButton("Import pairs…")
        imp.clicked.connect(self._import_dialog)
        new = QtWidgets.QPushButton("New session")
        new.setToolTip("Start an empty session in a new dated folder")
        new.clicked.connect(self.new_session)
        row.addWidget(new)
        row.addWidget(choose)
        row.addWidget(imp)
        sl.addWidget(self.folder)
        sl.addLayout(row)
        self.session_label = QtWidgets.QLabel("no pairs yet")
        self.session_label.setWordWrap(True)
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
        # the countdown to the next shot: empty while idle (a lone "–" read as a stray mark), with
        # its line kept so that nothing below moves when a capture starts
        self.countdown = QtWidgets.QLabel("")
        self.countdown.setAlignment(QtCore.Qt.AlignCenter)
        self.countdown.setStyleSheet("font-size:28px; font-weight:700;")
        f = self.countdown.font()
        f.setPixelSize(28)
        f.setBold(True)
        self.countdown.setMinimumHeight(QtGui.QFontMetrics(f).lineSpacing())
        tl.addRow(self.countdown)
        self.progress = QtWidgets.QProgressBar()  # pairs kept of the pairs asked for, once started
        self.progress.setValue(0)
        self.progress.setFormat("no timed capture yet")  # not an empty box; shown from the start
        tl.addRow(self.progress)
        side.addWidget(tbox)
        self.coverage = CoverageBars()
        side.addWidget(self.coverage)
        self.samples = SamplesPanel(rig=rig, bridge=bridge)
        side.addWidget(self.samples)
        side.addStretch(1)
        # views
        main = QtWidgets.QVBoxLayout()
        outer.addLayout(main, 1)
        self.banner = Banner()
        main.addWidget(self.banner)
        self.last = QtWidgets.QLabel("")
        self.last.setStyleSheet("font-size:14px;")
        self.last.setWordWrap(True)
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
        self.plan: CaptureSchedule | None = None
        self.busy = False
        self._shown_seq = -1
        self._last_preview = None
        self.shown_index = None  # the frame shown now, and the frame its corners come from
        self.markers_index = None
        self._thumbs_for = None  # the session whose thumbnails are being loaded
        self.log: list[tuple[bool, str]] = []
        bridge.connect("sourceChanged", lambda _: self._sync_synthetic_board(), owner=self)
        bridge.connect("sessionChanged", self._show_session, owner=self)
        bridge.connect("pairsChanged", lambda s: self._refresh_stats(), owner=self)
        self._update_buttons()
        if rig.session is not None:
            self._show_session(rig.session)

    # -- session ----------------------------------------------------------------------------
    @property
    def session(self) -> Session | None:
        return self.rig.session

    @property
    def running(self) -> bool:
        return self.plan is not None and self.plan.running

    @property
    def paused(self) -> bool:
        return self.plan is not None and self.plan.paused

    @property
    def kept_in_run(self) -> int:
        return self.plan.kept if self.plan is not None else 0

    def ensure_session(self) -> Session:
        """The rig's session for the folder and board shown (switching to it if need be)."""
        return self.rig.use_session_folder(self.folder.text(), self.board.spec())

    def choose_folder(self, folder: str) -> bool:
        """Switch to the session in *folder* at once: its pairs if it holds one, else a new,
        empty session (written when its first pair is kept)."""
        folder = folder.strip()
        if not folder:
            return False
        if self.session is not None and str(self.session.folder) == folder:
            return True
        try:
            board = self.board.spec()
        except StereorigError:
            board = self.session.board if self.session is not None else None
        try:
            if board is None:
                self.rig.open_session(folder)
            else:
                self.rig.use_session_folder(folder, board)
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return False
        return True

    def _show_session(self, s: Session | None):
        if s is None:
            return
        self.folder.blockSignals(True)
        self.folder.setText(str(s.folder))
        self.folder.blockSignals(False)
        if s.pairs:
            self.board.set_spec(s.board)
        self.strip.clear()
        self._thumbs_for = s
        self._refresh_stats()
        pairs = list(s.pairs)
        if pairs:  # images are read in a worker; the strip fills when they are in
            start_job(lambda: _thumbnails(s, pairs), done=lambda th: self._add_thumbnails(s, th), owner=self)

    def _add_thumbnails(self, s, thumbs):
        if s is not self.session or self._thumbs_for is not s:
            return
        have = set(self.strip.indices())
        for index, img in thumbs:
            if index not in have and any(p.index == index for p in s.pairs):
                self.strip.add(index, img)

    def new_session(self) -> bool:
        """An empty session in a new dated folder (written when its first pair is kept)."""
        return self.choose_folder(str(default_session_folder()))

    def open_session(self, folder):
        self.rig.open_session(folder)

    def _choose_folder_dialog(self):
        d = QtWidgets.QFileDialog.getExistingDirectory(self, "Session folder", self.folder.text())
        if d:
            self.choose_folder(d)

    def _refresh_stats(self):
        s = self.session
        if s is None:
            return
        # the folder's name (its full path in the tooltip and the field above): a long path
        # has no space to wrap at and would widen the panel
        n = len(s.pairs)
        self.session_label.setText(f"{n} pair{'' if n == 1 else 's'} in {s.folder.name}")
        self.session_label.setToolTip(str(s.folder))
        self.coverage.set_coverage(s.coverage())
        if s.image_size:
            self.heat_left.set_counts(
                corner_heatmap([p.corners_left for p in s.pairs], s.image_size), s.image_size
            )
            self.heat_right.set_counts(
                corner_heatmap([p.corners_right for p in s.pairs], s.image_size), s.image_size
            )
        else:
            self.heat_left.set_image(None)
            self.heat_right.set_image(None)

    def delete_pair(self, index: int):
        try:
            self.rig.delete_pair(index)
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return
        self.strip.remove(index)

    def import_pairs(self, left_dir, right_dir=None, done=None):
        """Import pairs from two folders (or globs), or from one folder holding both cameras'
        images (*right_dir* None): the pairing rule found is shown."""
        from stereorig.core.io.images import image_pairs, pair_folder

        try:
            if right_dir in (None, ""):
                found = pair_folder(left_dir)
                pairs, rule = found.pairs, found.describe()
            else:
                pairs, rule = image_pairs(left_dir, right_dir), ""
            self.ensure_session()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return None

        rig = self.rig

        def job():
            return (yield from rig.import_pairs(pairs))

        def finished(results):
            bad = [(Path(p).name, r.reason) for p, r in results if not r.accepted]
            self._show_session(self.session)
            kept = len(results) - len(bad)
            msg = f"imported {kept} of {len(results)} pairs" + (f" ({rule})" if rule else "")
            # one line per reason, with how many pairs it stopped (one reason was repeated 4 times)
            reasons: dict[str, list[str]] = {}
            for name, why in bad:
                reasons.setdefault(why, []).append(name)
            said = "; ".join(
                f"{why} ({len(names)} pair{'' if len(names) == 1 else 's'}, e.g. {names[0]})"
                for why, names in reasons.items()
            )
            kind = "error" if kept == 0 and results else "warning" if bad else "info"
            self.banner.show_message(msg + (f"; skipped: {said}" if bad else ""), kind)
            if done:
                done(results)

        return start_job(
            job, done=finished, failed=lambda m: self.banner.show_message(m, "error"), owner=self
        )

    def _import_dialog(self):
        from stereorig.core.io.images import pair_folder

        a = QtWidgets.QFileDialog.getExistingDirectory(
            self, "Folder of the pairs (both cameras), or of the LEFT images"
        )
        if not a:
            return
        try:
            pair_folder(a)  # one folder holding both: no second question
            self.import_pairs(a)
            return
        except StereorigError:
            pass
        b = QtWidgets.QFileDialog.getExistingDirectory(self, "Folder of the RIGHT images")
        if b:
            self.import_pairs(a, b)

    def _print_board(self):
        from stereorig.core.calibrate.boards import render_board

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
        if self.rig.consumer(self.KEY) is not None:
            self.rig.start_consumer(self.KEY, preview_job(spec))
        self._sync_synthetic_board()

    def _sync_synthetic_board(self):
        if self.rig.synthetic is None or not self.isVisible():
            return
        try:
            spec = self.board.spec().to_spec()
        except StereorigError:
            return
        self.rig.show_synthetic_board(spec if self.synthetic_board.isChecked() else None)

    def activate(self):
        try:
            self.rig.start_consumer(self.KEY, preview_job(self.board.spec()))
        except StereorigError:
            pass
        self._sync_synthetic_board()

    def deactivate(self):
        if self.running and not self.paused:
            self.toggle_pause()
        self.rig.stop_consumer(self.KEY)
        self.rig.show_synthetic_board(None)

    # -- timed capture ----------------------------------------------------------------------
    def start(self):
        try:
            self.ensure_session()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return
        self.plan = CaptureSchedule(self.count.value(), self.interval.value(), max_shots=10**6)
        self.plan.start()
        self.progress.setRange(0, self.count.value())
        self.progress.setValue(0)
        self.progress.setFormat("%v of %m pairs")
        self._timer.start()
        self._update_buttons()

    def toggle_pause(self):
        if not self.running:
            return
        if self.plan.paused:
            self.plan.resume()
        else:
            self.plan.pause()
        self._update_buttons()

    def stop(self):
        if self.plan is not None:
            self.plan.stop()
        self._timer.stop()
        self.countdown.setText("")
        self._update_buttons()

    def _update_buttons(self):
        self.start_button.setEnabled(not self.running)
        self.pause_button.setEnabled(self.running)
        self.pause_button.setText("Resume" if self.paused else "Pause")
        self.stop_button.setEnabled(self.running)

    def _tick(self):
        if not self.running or self.paused:
            self.countdown.setText("paused" if self.paused else "")
            return
        self.countdown.setText(f"{self.plan.seconds_to_shot():.1f} s")
        if self.plan.due() and not self.busy:
            self.shoot()

    def capture_now(self):
        try:
            self.ensure_session()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return
        if not self.busy:
            self.shoot()

    def shoot(self):
        frame = self.rig.latest()
        if frame is None:
            self.banner.show_message("No frames: start a source on the Rig step.", "warning")
            return
        self.ensure_session()
        prev = self._last_preview
        prev_corners = prev.left if prev is not None and prev.index < frame.index else None
        if frame.pose is not None:  # a replay of stills: each pair is one held pose, no motion
            prev_corners = None
        self.busy = True
        self.countdown.setText("shot!")
        rig = self.rig
        start_job(
            owner=self,
            job=lambda: (frame, rig.add_pair(frame.left, frame.right, prev_left_corners=prev_corners)),
            done=self._shot_done,
            failed=self._shot_failed,
        )

    def _shot_failed(self, msg):
        self.busy = False
        self.banner.show_message(f"Could not save the pair: {msg}", "error")
        self.stop()

    def _shot_done(self, out):
        self.busy = False
        frame, res = out
        self.log.append((res.accepted, res.reason))
        timed = self.running
        if timed:
            self.plan.shot_taken(res.accepted)
        if res.accepted:
            self.strip.add(res.record.index, _thumbnail(frame.left))
            self.last.setText(f"<span style='color:#188038'>Kept pair {res.record.index:02d}</span>")
        else:
            self.last.setText(f"<span style='color:#c5221f'>Rejected: {res.reason}</span>")
        if timed:
            self.progress.setValue(self.plan.kept)
            if not self.plan.running:
                self.stop()
                self.last.setText(self.last.text() + f" — done: {self.plan.kept} pairs kept")

    # -- live -------------------------------------------------------------------------------
    # corners are drawn only on the frame they were found in: drawn over a newer frame they
    # trailed beside a moving board. A preview this many frames behind the newest is too old to
    # show; the newest frame is shown without corners instead.
    PREVIEW_LAG_FRAMES = 4

    def refresh_view(self):
        proc = self.rig.consumer(self.KEY)
        pv = proc.outbox.peek()[1] if proc is not None else None
        if pv is not None and pv is not self._last_preview:
            self._last_preview = pv
        self._shown_seq, f = self.rig.frame_since(self._shown_seq)
        pv = self._last_preview
        newest = f.index if f is not None else None
        if (
            pv is not None
            and pv.frame is not None
            and (newest is None or newest - pv.index <= self.PREVIEW_LAG_FRAMES)
        ):
            if self.shown_index != pv.index:
                self._show(pv.frame, pv.left, pv.right)
        elif f is not None:
            self._show(f, None, None)

    def _show(self, frame, left_corners, right_corners):
        self.left_view.set_image(frame.left)
        self.right_view.set_image(frame.right)
        self.left_view.set_markers(left_corners)
        self.right_view.set_markers(right_corners)
        self.shown_index = frame.index
        self.markers_index = frame.index if left_corners is not None or right_corners is not None else None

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


THUMB_WIDTH = 160


def _thumbnail(img: np.ndarray) -> np.ndarray:
    import cv2

    h, w = img.shape[:2]
    return cv2.resize(img, (THUMB_WIDTH, max(1, round(h * THUMB_WIDTH / w))), interpolation=cv2.INTER_AREA)


def _thumbnails(s: Session, pairs) -> list[tuple[int, np.ndarray]]:
    """Small copies of the pairs' left images (worker thread); unreadable images are skipped."""
    from stereorig.core.io.images import read_image

    out = []
    for p in pairs:
        try:
            out.append((p.index, _thumbnail(read_image(s.path(p.left)))))
        except StereorigError:
            pass
    return out
