import time

import cv2
import numpy as np
import pytest

from stereorig.core.acquire.cameras import CameraSettings, SideBySideSource, UsbStereoSource, list_cameras
from stereorig.core.acquire.factory import open_source
from stereorig.core.acquire.frames import EndOfStream
from stereorig.core.acquire.replay import ImageFolderSource, VideoPairSource
from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.errors import SourceError
from stereorig.core.io.images import image_pairs


class FakeCapture:
    """Stands in for cv2.VideoCapture; can be told to fail."""

    registry: dict = {}

    def __init__(self, index, backend=None, *, opens=True, frames=1000, size=(64, 48)):
        self.index, self.opened, self.left, self.size, self.props = index, opens, frames, size, {}
        FakeCapture.registry[index] = self

    def isOpened(self):
        return self.opened

    def set(self, prop, value):
        self.props[prop] = value
        return True

    def get(self, prop):
        if prop == cv2.CAP_PROP_FRAME_WIDTH:
            return self.size[0]
        if prop == cv2.CAP_PROP_FRAME_HEIGHT:
            return self.size[1]
        return self.props.get(prop, 0)

    def grab(self):
        if self.left <= 0:
            return False
        self.left -= 1
        return True

    def retrieve(self):
        w, h = self.size
        return True, np.full((h, w, 3), self.index * 10, np.uint8)

    def read(self):
        return (self.grab() and self.retrieve()) or (False, None)

    def release(self):
        self.opened = False


def factory(**per_index):
    def make(index, backend=None):
        return FakeCapture(index, backend, **per_index.get(index, {}))

    return make


def test_usb_pair_grabs_both_then_retrieves_and_reports_skew():
    src = UsbStereoSource(CameraSettings(1), CameraSettings(3), capture_factory=factory())
    with src:
        f = src.read()
        assert f.left[0, 0, 0] == 10 and f.right[0, 0, 0] == 30
        assert 0 <= f.skew_s < 0.1 and f.t_right >= f.t_left
        cap = FakeCapture.registry[1]
        assert cap.props[cv2.CAP_PROP_FOURCC] == cv2.VideoWriter_fourcc(*"MJPG")
        assert cap.props[cv2.CAP_PROP_AUTOFOCUS] == 0 and cap.props[cv2.CAP_PROP_BUFFERSIZE] == 1
    assert not FakeCapture.registry[1].opened and not FakeCapture.registry[3].opened


def test_camera_that_cannot_open():
    src = UsbStereoSource(
        CameraSettings(0),
        CameraSettings(1),
        capture_factory=lambda i, b=None: FakeCapture(i, b, opens=i == 0),
    )
    with pytest.raises(SourceError, match="camera 1 could not be opened"):
        src.open()
    assert not FakeCapture.registry[0].opened  # the one that opened was released


def test_camera_disappearing_mid_stream_and_reconnect():
    frames = {0: 1000, 1: 2}
    src = UsbStereoSource(
        CameraSettings(0),
        CameraSettings(1),
        capture_factory=lambda i, b=None: FakeCapture(i, b, frames=frames[i]),
    )
    src.open()
    src.read()
    src.read()
    with pytest.raises(SourceError, match="right camera \\(device 1\\) stopped delivering"):
        src.read()
    frames[1] = 1000
    src.open()  # reconnect without restarting anything
    assert src.read().right[0, 0, 0] == 10


def test_mismatched_camera_sizes():
    sizes = {0: (64, 48), 1: (32, 24)}
    src = UsbStereoSource(
        CameraSettings(0),
        CameraSettings(1),
        capture_factory=lambda i, b=None: FakeCapture(i, b, size=sizes[i]),
    )
    src.open()
    with pytest.raises(SourceError, match="64x48 but the right one is 32x24"):
        src.read()


def test_same_device_twice_refused():
    with pytest.raises(SourceError, match="same device"):
        UsbStereoSource(CameraSettings(2), CameraSettings(2))


def test_side_by_side_split(tmp_path):
    rig = SyntheticRig(width=160, height=120)
    f = rig.read()
    path = str(tmp_path / "sbs.avi")
    w = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 10, (320, 120))
    if not w.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG AVI")
    for _ in range(3):
        w.write(np.hstack([f.left, f.right]))
    w.release()
    src = SideBySideSource(path)
    with src:
        g = src.read()
        assert g.left.shape == (120, 160, 3) and src.size == (160, 120)
        assert (
            np.abs(g.left.astype(int) - f.left).mean() < 12
            and np.abs(g.right.astype(int) - f.right).mean() < 12
        )
        src.read()
        src.read()
        with pytest.raises(EndOfStream):
            src.read()


def test_image_folders(tmp_path):
    (tmp_path / "L").mkdir()
    (tmp_path / "R").mkdir()
    rig = SyntheticRig(width=160, height=120)
    for i in (1, 2, 10):
        f = rig.read()
        cv2.imwrite(str(tmp_path / "L" / f"left{i}.png"), f.left)
        cv2.imwrite(str(tmp_path / "R" / f"right{i}.png"), f.right)
    pairs = image_pairs(tmp_path / "L", tmp_path / "R")
    assert [p[0].name for p in pairs] == ["left1.png", "left2.png", "left10.png"]  # natural order
    src = open_source(f"folders:{tmp_path / 'L'},{tmp_path / 'R'}")
    with src:
        assert len(list(src)) == 3
    (tmp_path / "R" / "right10.png").unlink()
    with pytest.raises(SourceError, match="3 left images but 2 right images"):
        ImageFolderSource(tmp_path / "L", tmp_path / "R").open()
    (tmp_path / "R" / "right10.png").write_bytes(b"")
    src = ImageFolderSource(tmp_path / "L", tmp_path / "R").open()
    src.read()
    src.read()
    with pytest.raises(SourceError, match="right10.png is not a readable image"):
        src.read()


def _video(path, frames, size):
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 5, size)
    if not w.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG AVI")
    for f in frames:
        w.write(f)
    w.release()


def test_video_replays_are_paced_and_loop(tmp_path):
    """A replayed video read all its 39 frames in 0.2 s and ended in an error banner; it now
    comes at the Rig step's frame rate and starts again at its end (Loop)."""
    import time

    rig = SyntheticRig(width=160, height=120)
    frames = [rig.read() for _ in range(3)]
    _video(tmp_path / "l.avi", [f.left for f in frames], (160, 120))
    _video(tmp_path / "r.avi", [f.right for f in frames], (160, 120))
    _video(tmp_path / "sbs.avi", [np.hstack([f.left, f.right]) for f in frames], (320, 120))
    spec = {"kind": "videos", "left_video": str(tmp_path / "l.avi"), "right_video": str(tmp_path / "r.avi")}
    spec.update(width=160, height=120)
    for src in (
        open_source({**spec, "fps": 20.0, "loop": True}),
        open_source(
            {**spec, "kind": "sbsvideo", "sbs_video": str(tmp_path / "sbs.avi"), "fps": 20.0, "loop": True}
        ),
    ):
        with src:
            t = time.monotonic()
            got = [src.read() for _ in range(7)]  # 3 frames, twice over, and one more
            assert time.monotonic() - t >= 6 / 20 - 0.01  # at 20 a second, not as fast as read
            assert src.fps == 20.0 and [g.index for g in got] == list(range(7))
            assert np.abs(got[3].left.astype(int) - got[0].left).mean() < 1  # the first frame again
    with open_source({**spec, "fps": 0.0, "loop": False}) as src:  # the command line's: as read, once
        for _ in range(3):
            src.read()
        with pytest.raises(EndOfStream):
            src.read()


def test_video_pair_missing_file(tmp_path):
    with pytest.raises(SourceError, match="no video file"):
        VideoPairSource(tmp_path / "a.avi", tmp_path / "b.avi").open()


def test_source_specs():
    s = open_source("synthetic:width=320,height=240,seed=4,board=checkerboard;9x6;25,roll=1.5")
    assert s.size == (320, 240) and s.config.board == "checkerboard:9x6:25" and s.config.roll_deg == 1.5
    u = open_source("usb:0,2:1280x720@15:v4l2")
    assert u.settings[1].index == 2 and u.settings[0].size == (1280, 720) and u.settings[0].fps == 15
    for bad in ("nothing", "usb:0", "synthetic:warp=3", "usb:a,b"):
        with pytest.raises(SourceError):
            open_source(bad)


def test_list_cameras_returns_a_list():
    cams = list_cameras()
    assert isinstance(cams, list)  # no camera on CI machines; must not raise


def test_one_camera_slower_than_the_other_shows_as_skew():
    class Slow(FakeCapture):
        def grab(self):
            if self.index == 1:
                time.sleep(0.03)  # the right camera takes 30 ms to deliver
            return super().grab()

    src = UsbStereoSource(CameraSettings(0), CameraSettings(1), capture_factory=lambda i, b=None: Slow(i, b))
    with src:
        skews = [src.read().skew_s for _ in range(3)]
    assert min(skews) >= 0.025  # reported, so the Rig step can show it


def test_the_sources_module_still_offers_every_source():
    """acquire.sources re-exports the frames, cameras and replay modules (issue 24)."""
    from stereorig.core.acquire import cameras, frames, replay, sources

    for name in set(sources.__all__) - {"SourceError"}:
        home = next(m for m in (frames, cameras, replay) if name in vars(m))
        assert getattr(sources, name) is getattr(home, name), name
