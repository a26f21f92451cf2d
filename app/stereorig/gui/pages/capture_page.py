"""Capture step (the thesis' Appendix B, done better): timed checkerboard capture with a
countdown, manual shots (Space), live corners in both views, coverage bars, corner heat maps,
rejection reasons, a thumbnail strip, import from two folders. Every kept pair is on disk in the
session folder before it is shown as kept."""

from __future__ import annotations

from PySide6 import QtCore, QtGui, QtWidgets

from stereorig.core.calibrate.preview import preview_job
from stereorig.core.calibrate.session import Session
from stereorig.core.calibrate.thumbnails import session_thumbnails, thumbnail
from stereorig.core.errors import StereorigError
from stereorig.gui.jobs import start_job
from stereorig.gui.pages.page import Page
from stereorig.gui.widgets.banner import Banner
from stereorig.gui.widgets.board_editor import BoardEditor
from stereorig.gui.widgets.corner_heatmaps import CornerHeatmaps
from stereorig.gui.widgets.coverage_bars import CoverageBars
from stereorig.gui.widgets.image_pane import ImagePane
from stereorig.gui.widgets.print_board_button import PrintBoardButton
from stereorig.gui.widgets.samples_panel import SamplesPanel
from stereorig.gui.widgets.session_box import SessionBox
from stereorig.gui.widgets.side_panel import SidePanel
from stereorig.gui.widgets.thumbnail_strip import ThumbnailStrip
from stereorig.gui.widgets.timed_capture import TimedCapture


class CapturePage(Page):
    title = "Capture"
    KEY = "capture-preview"

    def __init__(self, *, rig, bridge, parent=None):
        super().__init__(rig=rig, bridge=bridge, parent=parent)
        outer = QtWidgets.QHBoxLayout(self)
        self.side = SidePanel()
        side = self.side.column
        outer.addWidget(self.side, 0)
        self.banner = Banner()
        self.board = BoardEditor()
        self.board.set_spec("checkerboard:9x6:25")
        self.board.changed.connect(self._board_changed)
        self.session_box = SessionBox(rig=rig, bridge=bridge, board=self.board, banner=self.banner)
        self.session_box.imported.connect(lambda _: self._show_session(self.session))
        self.folder, self.session_label = self.session_box.folder, self.session_box.session_label
        side.addWidget(self.session_box)
        side.addWidget(self.board)
        side.addWidget(PrintBoardButton(board=self.board, banner=self.banner))
        self.synthetic_board = QtWidgets.QCheckBox(
            "Synthetic rig: move a board through the scene", checked=True
        )
        self.synthetic_board.toggled.connect(lambda _: self._sync_synthetic_board())
        side.addWidget(self.synthetic_board)
        self.timed = t = TimedCapture(ensure=self.session_box.ensure)
        t.shotDue.connect(lambda: None if self.busy else self.shoot())
        t.nowRequested.connect(self.capture_now)
        self.count, self.interval = t.count, t.interval
        self.countdown, self.progress = t.countdown, t.progress
        self.start_button, self.pause_button, self.stop_button = t.start_button, t.pause_button, t.stop_button
        self.now_button = t.now_button
        side.addWidget(t)
        self.coverage = CoverageBars()
        side.addWidget(self.coverage)
        self.samples = SamplesPanel(rig=rig, bridge=bridge)
        side.addWidget(self.samples)
        side.addStretch(1)
        # views
        main = QtWidgets.QVBoxLayout()
        outer.addLayout(main, 1)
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
        self.heatmaps = CornerHeatmaps()
        self.heat_left, self.heat_right = self.heatmaps.left, self.heatmaps.right
        main.addWidget(self.heatmaps, 1)
        self.strip = ThumbnailStrip()
        self.strip.deleteRequested.connect(self.delete_pair)
        main.addWidget(self.strip)
        QtGui.QShortcut(
            QtGui.QKeySequence(QtCore.Qt.Key_Space),
            self,
            self.capture_now,
            context=QtCore.Qt.ApplicationShortcut,  # also with the focus in a 3D view (native window)
        )
        self.busy = False
        self._shown_session = None
        self._shown_seq = -1
        self._last_preview = None
        self.shown_index = None  # the frame shown now, and the frame its corners come from
        self.markers_index = None
        self._thumbs_for = None  # the session whose thumbnails are being loaded
        self.log: list[tuple[bool, str]] = []
        bridge.connect("sourceChanged", lambda _: self._sync_synthetic_board(), owner=self)
        bridge.connect("sessionChanged", self._show_session, owner=self)
        bridge.connect("pairsChanged", lambda s: self._refresh_stats(), owner=self)
        if rig.session is not None:
            self._show_session(rig.session)

    # -- session ----------------------------------------------------------------------------
    @property
    def session(self) -> Session | None:
        return self.rig.session

    @property
    def plan(self):
        return self.timed.plan

    @property
    def running(self) -> bool:
        return self.timed.running

    @property
    def paused(self) -> bool:
        return self.timed.paused

    @property
    def kept_in_run(self) -> int:
        return self.timed.kept

    def ensure_session(self) -> Session:
        """The rig's session for the folder and board shown (switching to it if need be)."""
        return self.session_box.ensure_session()

    def choose_folder(self, folder: str) -> bool:
        """Switch to the session in *folder* (SessionBox.choose_folder)."""
        return self.session_box.choose_folder(folder)

    def new_session(self) -> bool:
        return self.session_box.new_session()

    def open_session(self, folder):
        self.rig.open_session(folder)

    def import_pairs(self, left_dir, right_dir=None, done=None):
        """Import pairs from two folders, or from one holding both (SessionBox.import_pairs)."""
        return self.session_box.import_pairs(left_dir, right_dir, done)

    def _show_session(self, s: Session | None):
        if s is None:
            return
        if s is not self._shown_session:
            # another session: the previous one's last shot ("Kept pair 12 — done: 12 pairs
            # kept") and its banner do not belong beside "0 pairs"
            self._shown_session = s
            self.last.setText("")
            self.banner.hide()
        if s.pairs:
            self.board.set_spec(s.board)
        self.strip.clear()
        self._thumbs_for = s
        self._refresh_stats()
        pairs = list(s.pairs)
        if pairs:  # images are read in a worker; the strip fills when they are in
            start_job(
                lambda: session_thumbnails(s, pairs), done=lambda th: self._add_thumbnails(s, th), owner=self
            )

    def _add_thumbnails(self, s, thumbs):
        if s is not self.session or self._thumbs_for is not s:
            return
        have = set(self.strip.indices())
        for index, img in thumbs:
            if index not in have and any(p.index == index for p in s.pairs):
                self.strip.add(index, img)

    def _refresh_stats(self):
        s = self.session
        if s is None:
            return
        self.coverage.set_coverage(s.coverage())
        self.heatmaps.set_session(s)

    def delete_pair(self, index: int):
        try:
            self.rig.delete_pair(index)
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return
        self.strip.remove(index)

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
        self.timed.start()

    def toggle_pause(self):
        self.timed.toggle_pause()

    def stop(self):
        self.timed.stop()

    def capture_now(self):
        if self.session_box.ensure() and not self.busy:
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
        board = self.session.board if self.session is not None else None
        if prev_corners is not None and board is not None and board.kind != "checkerboard":
            # corners are compared by position in the list: a ChArUco view only when it is whole
            # (two partial views of the same length may hold other corners: a false "moved")
            if len(prev_corners) != board.corner_count:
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
        ended = self.timed.shot_taken(res.accepted) if self.running else False
        if res.accepted:
            self.strip.add(res.record.index, thumbnail(frame.left))
            self.last.setText(f"<span style='color:#188038'>Kept pair {res.record.index:02d}</span>")
        else:
            self.last.setText(f"<span style='color:#c5221f'>Rejected: {res.reason}</span>")
        if ended:
            self.last.setText(self.last.text() + f" — done: {self.timed.kept} pairs kept")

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
