"""Rig step: choose the source (synthetic rig, two USB cameras, a side-by-side camera, or a
recording), its resolution and frame rate; shows the measured fps and left/right skew."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.core.acquire.factory import source_from_dict
from stereorig.core.acquire.sources import RESOLUTION_PRESETS, ImageFolderSource, default_backend
from stereorig.core.errors import StereorigError
from stereorig.gui.pages.page import Page
from stereorig.gui.widgets.banner import Banner
from stereorig.gui.widgets.camera_list import CameraList
from stereorig.gui.widgets.image_pane import ImagePane
from stereorig.gui.widgets.misalignment_panel import MisalignmentPanel
from stereorig.gui.widgets.side_panel import SidePanel

KINDS = [
    ("synthetic", "Synthetic rig (no camera needed)"),
    ("usb", "Two USB cameras"),
    ("sbs", "One side-by-side stereo camera"),
    ("folders", "Replay: two image folders"),
    ("videos", "Replay: two video files"),
    ("sbsvideo", "Replay: one side-by-side video"),
]


def _path_row(parent, label, folder: bool):
    row = QtWidgets.QHBoxLayout()
    edit = QtWidgets.QLineEdit()
    edit.setPlaceholderText(label)
    btn = QtWidgets.QPushButton("Browse…")

    def browse():
        if folder:
            p = QtWidgets.QFileDialog.getExistingDirectory(parent, label)
        else:
            p, _ = QtWidgets.QFileDialog.getOpenFileName(
                parent, label, "", "Videos (*.avi *.mp4 *.mkv *.mov);;All (*)"
            )
        if p:
            edit.setText(p)

    btn.clicked.connect(browse)
    row.addWidget(edit, 1)
    row.addWidget(btn)
    return row, edit


REPLAY_KINDS = ("folders", "videos", "sbsvideo")
VIDEO_NOTE = "Replayed at the frame rate above, and from the start again at its end."


class RigPage(Page):
    title = "Rig"

    def __init__(self, *, rig, bridge, parent=None):
        super().__init__(rig=rig, bridge=bridge, parent=parent)
        outer = QtWidgets.QHBoxLayout(self)
        self.side = SidePanel()
        left = self.side.column
        outer.addWidget(self.side, 0)
        self.banner = Banner()
        self.banner.actionClicked.connect(self.apply)

        box = QtWidgets.QGroupBox("Source")
        form = QtWidgets.QFormLayout(box)
        self.kind = QtWidgets.QComboBox()
        for key, text in KINDS:
            self.kind.addItem(text, key)
        form.addRow("Type", self.kind)
        self.resolution = QtWidgets.QComboBox()
        for name in RESOLUTION_PRESETS:
            self.resolution.addItem(name)
        self.resolution.setCurrentText("640x480")
        form.addRow("Resolution", self.resolution)
        self.fps = QtWidgets.QSpinBox(minimum=1, maximum=120, value=30, suffix=" fps")
        form.addRow("Frame rate", self.fps)
        left.addWidget(box)

        self.stack = QtWidgets.QStackedWidget()
        self.stack.setSizePolicy(QtWidgets.QSizePolicy.Preferred, QtWidgets.QSizePolicy.Maximum)
        left.addWidget(self.stack)
        # synthetic
        syn = QtWidgets.QWidget()
        sl = QtWidgets.QVBoxLayout(syn)
        sl.setContentsMargins(0, 0, 0, 0)
        self.seed = QtWidgets.QSpinBox(minimum=0, maximum=9999)
        sf = QtWidgets.QFormLayout()
        sf.addRow("Scene seed", self.seed)
        self.baseline = QtWidgets.QDoubleSpinBox(minimum=20, maximum=500, value=80, suffix=" mm")
        sf.addRow("Baseline", self.baseline)
        self.profile = QtWidgets.QComboBox()
        self.profile.addItem("Two cheap webcams", "webcam")
        self.profile.addItem("Ideal cameras", "ideal")
        self.profile.setToolTip(
            "Two cheap webcams: MJPEG, sensor noise, defocus, vignetting and gain, colour and tone "
            "that differ between the cameras (the default, what a real rig gives).\n"
            "Ideal cameras: clean images with a little noise, for comparison."
        )
        sf.addRow("Camera look", self.profile)
        self.lens = QtWidgets.QComboBox()
        self.lens.addItem("Normal (about 90°)", "pinhole")
        self.lens.addItem("Wide angle fisheye (130°)", "fisheye")
        self.lens.setToolTip(
            "Normal: lenses OpenCV's radial models fit. Wide angle: 130° fisheye lenses; calibrate "
            "them with the fisheye lens model."
        )
        sf.addRow("Lenses", self.lens)
        sl.addLayout(sf)
        self.misalignment = MisalignmentPanel(rig=rig, bridge=bridge)
        sl.addWidget(self.misalignment)
        sl.addStretch(1)
        self.stack.addWidget(syn)
        # usb
        usb = QtWidgets.QWidget()
        ul = QtWidgets.QFormLayout(usb)
        self.cameras = CameraList()
        self.cameras.camerasFound.connect(self._cameras_found)
        self.backend = QtWidgets.QComboBox()
        self.backend.addItems(["any", "v4l2", "dshow", "msmf"])
        self.backend.setCurrentText(default_backend())
        refresh = QtWidgets.QPushButton("Refresh")
        refresh.clicked.connect(lambda: self.cameras.refresh(self.backend.currentText()))
        ul.addRow(self.cameras)
        ul.addRow("Backend", self.backend)
        ul.addRow(refresh)
        self.left_cam = QtWidgets.QSpinBox(minimum=0, maximum=63, value=0)
        self.right_cam = QtWidgets.QSpinBox(minimum=0, maximum=63, value=1)
        swap = QtWidgets.QPushButton("Swap left/right")
        swap.clicked.connect(self.swap)
        ul.addRow("Left camera", self.left_cam)
        ul.addRow("Right camera", self.right_cam)
        ul.addRow(swap)
        self.mjpg = QtWidgets.QCheckBox("MJPG (needed for two cameras on one USB bus)", checked=True)
        self.af_lock = QtWidgets.QCheckBox("Lock autofocus (where the driver allows)", checked=True)
        self.exposure = QtWidgets.QDoubleSpinBox(minimum=-20, maximum=10000, value=0, specialValueText="auto")
        self.exposure.setMinimum(-20)
        self.gain = QtWidgets.QDoubleSpinBox(minimum=-1, maximum=1000, value=-1, specialValueText="auto")
        ul.addRow(self.mjpg)
        ul.addRow(self.af_lock)
        ul.addRow("Exposure", self.exposure)
        ul.addRow("Gain", self.gain)
        self.stack.addWidget(usb)
        # side by side camera
        sbs = QtWidgets.QWidget()
        bl = QtWidgets.QFormLayout(sbs)
        self.sbs_device = QtWidgets.QSpinBox(minimum=0, maximum=63)
        bl.addRow("Device", self.sbs_device)
        bl.addRow(QtWidgets.QLabel("The resolution is that of the whole side-by-side frame."))
        self.stack.addWidget(sbs)
        # folders
        fw = QtWidgets.QWidget()
        fl = QtWidgets.QVBoxLayout(fw)
        r1, self.left_folder = _path_row(self, "Left image folder", True)
        r2, self.right_folder = _path_row(self, "Right image folder (empty: the left one holds both)", True)
        fl.addLayout(r1)
        fl.addLayout(r2)
        fl.addWidget(
            QtWidgets.QLabel("The frame rate above is pairs per second (1 fps: a second per still).")
        )
        ctl = QtWidgets.QHBoxLayout()
        self.prev_button = QtWidgets.QPushButton("◀ Previous")
        self.pause_button = QtWidgets.QPushButton("Pause")
        self.next_button = QtWidgets.QPushButton("Next ▶")
        self.prev_button.clicked.connect(lambda: self._replay_step(-1))
        self.next_button.clicked.connect(lambda: self._replay_step(+1))
        self.pause_button.clicked.connect(self._replay_pause)
        for b in (self.prev_button, self.pause_button, self.next_button):
            ctl.addWidget(b)
        fl.addLayout(ctl)
        self.loop = QtWidgets.QCheckBox("Loop", checked=True)
        self.loop.toggled.connect(self._replay_loop)
        fl.addWidget(self.loop)
        fl.addStretch(1)
        self.stack.addWidget(fw)
        # videos
        vw = QtWidgets.QWidget()
        vl = QtWidgets.QVBoxLayout(vw)
        r1, self.left_video = _path_row(self, "Left video", False)
        r2, self.right_video = _path_row(self, "Right video", False)
        vl.addLayout(r1)
        vl.addLayout(r2)
        vl.addWidget(QtWidgets.QLabel(VIDEO_NOTE))
        vl.addStretch(1)
        self.stack.addWidget(vw)
        # sbs video
        sv = QtWidgets.QWidget()
        svl = QtWidgets.QVBoxLayout(sv)
        r1, self.sbs_video = _path_row(self, "Side-by-side video", False)
        svl.addLayout(r1)
        svl.addWidget(QtWidgets.QLabel(VIDEO_NOTE))
        svl.addStretch(1)
        self.stack.addWidget(sv)

        self.kind.currentIndexChanged.connect(self._kind_changed)
        buttons = QtWidgets.QHBoxLayout()
        self.start_button = QtWidgets.QPushButton("Start")
        self.start_button.setDefault(True)
        self.start_button.clicked.connect(self.apply)
        self.stop_button = QtWidgets.QPushButton("Stop")
        self.stop_button.clicked.connect(lambda: self.rig.stop_source())
        buttons.addWidget(self.start_button)
        buttons.addWidget(self.stop_button)
        left.addLayout(buttons)
        self.stats = QtWidgets.QLabel("not streaming")
        left.addWidget(self.stats)
        left.addStretch(1)

        right = QtWidgets.QVBoxLayout()
        outer.addLayout(right, 1)
        right.addWidget(self.banner)
        views = QtWidgets.QVBoxLayout()
        self.left_view, self.right_view = ImagePane("left"), ImagePane("right")
        views.addWidget(self.left_view)
        views.addWidget(self.right_view)
        right.addLayout(views, 1)
        bridge.connect("sourceFailed", self._failed, owner=self)
        bridge.connect("sourceChanged", lambda _: self._source_changed(), owner=self)
        bridge.connect("sourceRecovered", self.banner.hide, owner=self)
        self._shown_seq = -1
        self._swapped = None  # (kind, True): that kind's frames are exchanged (a swap made at Align)

    # -- actions ----------------------------------------------------------------------------
    def _kind_changed(self, i):
        self.stack.setCurrentIndex(i)
        kind = self.kind.currentData()
        if kind == "usb" and self.cameras.count() == 0:
            self.cameras.refresh(self.backend.currentText())
        # a recording's images have their own size: the box does not pretend to set it
        self.resolution.setEnabled(kind not in REPLAY_KINDS)
        self.resolution.setToolTip(
            "A recording is replayed at the size it was recorded at" if kind in REPLAY_KINDS else ""
        )
        running = self.rig.source_spec.get("kind") if self.rig.source is not None else None
        if running and running != kind:
            # choosing a type does not switch the source: say so where it was chosen (Capture
            # kept showing the old source, and nothing said why)
            self.banner.show_message(
                f"{self.kind.currentText()}: press Start to switch to it; "
                f"{dict(KINDS).get(running, running).lower()} still runs until then.",
                "info",
                "Start",
            )
        elif running == kind:
            self.banner.hide()

    def _source_changed(self):
        self.banner.hide()
        self._show_source_spec(self.rig.source_spec)
        # a new source starts unpaused: the button kept reading "Resume" after a switch back
        r = self._replay()
        self.pause_button.setText("Resume" if r is not None and r.paused else "Pause")

    def _cameras_found(self, cams):
        if len(cams) >= 2:
            self.left_cam.setValue(cams[0].index)
            self.right_cam.setValue(cams[1].index)

    def swap(self):
        """Exchange the two cameras: the running USB pair at once (Rig.swap_cameras), else the
        form's camera indices for the next Start."""
        if self.rig.source is not None and self.rig.source_spec.get("kind") == "usb":
            self.rig.swap_cameras()  # sourceChanged puts the exchanged indices in the form
            return
        a, b = self.left_cam.value(), self.right_cam.value()
        self.left_cam.setValue(b)
        self.right_cam.setValue(a)

    def _show_source_spec(self, spec: dict):
        """The form follows the source running (a swap made at Align exchanged the source's
        settings, and the next Start or restart put the old ones back)."""
        kind = spec.get("kind")
        if kind not in dict(KINDS):
            return
        self._swapped = (kind, True) if spec.get("swapped") else None
        for key, w in (("left", self.left_cam), ("right", self.right_cam)):
            if kind == "usb" and isinstance(spec.get(key), int):
                w.setValue(spec[key])
        for key, w in (
            ("left_folder", self.left_folder),
            ("right_folder", self.right_folder),
            ("left_video", self.left_video),
            ("right_video", self.right_video),
        ):
            if key.split("_")[1] in kind and isinstance(spec.get(key), str):
                w.setText(spec[key])

    def spec(self) -> dict:
        w, h = RESOLUTION_PRESETS[self.resolution.currentText()]
        return {
            "kind": self.kind.currentData(),
            "width": w,
            "height": h,
            "fps": self.fps.value(),
            "seed": self.seed.value(),
            "baseline_mm": self.baseline.value(),
            "profile": self.profile.currentData(),
            "lens": self.lens.currentData(),
            "misalignment": dict(self.rig.misalignment),  # the rig's one value
            "left": self.left_cam.value(),
            "right": self.right_cam.value(),
            "backend": self.backend.currentText(),
            "mjpg": self.mjpg.isChecked(),
            "autofocus_lock": self.af_lock.isChecked(),
            "exposure": self.exposure.value(),
            "gain": self.gain.value(),
            "sbs_device": self.sbs_device.value(),
            "left_folder": self.left_folder.text(),
            "right_folder": self.right_folder.text(),
            "loop": self.loop.isChecked(),
            "left_video": self.left_video.text(),
            "right_video": self.right_video.text(),
            "sbs_video": self.sbs_video.text(),
            # a source whose frames were exchanged at Align (one folder, side by side): kept
            "swapped": self._swapped == (self.kind.currentData(), True),
        }

    def apply(self):
        from stereorig.core.acquire.swap import SwappedSource

        spec = self.spec()
        try:
            src = source_from_dict(spec)
        except StereorigError as e:
            self._failed(str(e))
            return
        self.rig.set_source(SwappedSource(src) if spec["swapped"] else src, spec)

    def _failed(self, msg: str):
        self.banner.show_message(f"{msg}", "error", "Reconnect")
        self.left_view.clear_image()  # the old frame and its rate are not the scene any more
        self.right_view.clear_image()
        self.stats.setText("not streaming: the source stopped")

    # -- live -------------------------------------------------------------------------------
    def refresh_view(self):
        if self.rig.error:  # a failed source: its last frames are not the scene any more
            return
        self._shown_seq, f = self.rig.frame_since(self._shown_seq)
        if f is None:
            return
        self.left_view.set_image(f.left)
        self.right_view.set_image(f.right)
        w, h = f.left.shape[1], f.left.shape[0]
        replay = self._replay()
        if replay is not None and f.pose is not None:
            # stills: new pairs a second (the rate they were shown again at is no one's frame rate)
            rate = "paused" if replay.paused else f"{self.rig.capture_fps():.1f} pairs/s measured"
            text = f"{w}x{h} (as recorded), {rate}\npair {f.pose + 1} of {len(replay)}"
            text += " (paused)" if replay.paused else ""
        else:
            text = (
                f"{w}x{h}, {self.rig.capture_fps():.1f} fps measured, "
                f"left/right skew {self.rig.skew_ms():.1f} ms"
            )
        self.stats.setText(text)

    # -- replay of stills -------------------------------------------------------------------
    def _replay(self) -> ImageFolderSource | None:
        src = self.rig.source
        src = getattr(src, "inner", src)  # a replay whose frames are exchanged (swapped at Align)
        return src if isinstance(src, ImageFolderSource) else None

    def _replay_step(self, delta: int):
        if (r := self._replay()) is not None:
            r.step(delta)

    def _replay_pause(self):
        if (r := self._replay()) is None:
            return
        if r.paused:
            r.resume()
        else:
            r.pause()
        self.pause_button.setText("Resume" if r.paused else "Pause")

    def _replay_loop(self, on: bool):
        if (r := self._replay()) is not None:
            r.loop = on

    # -- settings ---------------------------------------------------------------------------
    def settings(self) -> dict:
        return self.spec()

    def restore(self, s: dict):
        if not isinstance(s, dict):
            return
        i = self.kind.findData(s.get("kind"))
        if i >= 0:
            self.kind.setCurrentIndex(i)
        res = f"{s.get('width')}x{s.get('height')}"
        if res in RESOLUTION_PRESETS:
            self.resolution.setCurrentText(res)
        for key, w in (
            ("fps", self.fps),
            ("seed", self.seed),
            ("left", self.left_cam),
            ("right", self.right_cam),
            ("sbs_device", self.sbs_device),
        ):
            if isinstance(s.get(key), (int, float)):
                w.setValue(int(s[key]))
        if isinstance(s.get("baseline_mm"), (int, float)):
            self.baseline.setValue(float(s["baseline_mm"]))
        for key, box in (("profile", self.profile), ("lens", self.lens)):
            i = box.findData(s.get(key))
            if i >= 0:
                box.setCurrentIndex(i)
        if s.get("swapped") and s.get("kind") in dict(KINDS):
            self._swapped = (s["kind"], True)
        mis = s.get("misalignment")
        if isinstance(mis, dict) and all(isinstance(v, (int, float)) for v in mis.values()):
            self.rig.set_misalignment(**{k: v for k, v in mis.items() if k in self.misalignment.boxes})
        for key, w in (
            ("left_folder", self.left_folder),
            ("right_folder", self.right_folder),
            ("left_video", self.left_video),
            ("right_video", self.right_video),
            ("sbs_video", self.sbs_video),
        ):
            if isinstance(s.get(key), str):
                w.setText(s[key])
