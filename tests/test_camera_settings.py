"""Camera settings travel with the calibration (issue 14.5)."""

from dataclasses import replace

import cv2
import numpy as np
import pytest

from stereorig.core.acquire import cameras
from stereorig.core.acquire.cameras import CameraInfo, CameraSettings, UsbStereoSource
from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.camera_settings import clean, compare_settings, describe, from_capture
from stereorig.core.io import load_calibration, save_calibration


class ReportingCapture:
    """A camera driver that reports some properties and not others (-1), as V4L2 does."""

    def __init__(self, index, backend=None, focus=35.0, autofocus=0.0):
        self.index = index
        self.props = {
            cv2.CAP_PROP_FRAME_WIDTH: 64,
            cv2.CAP_PROP_FRAME_HEIGHT: 48,
            cv2.CAP_PROP_FPS: 30.0,
            cv2.CAP_PROP_EXPOSURE: 156.0,
            cv2.CAP_PROP_GAIN: -1,  # not reported
            cv2.CAP_PROP_FOCUS: focus,
            cv2.CAP_PROP_AUTOFOCUS: autofocus,
            cv2.CAP_PROP_WB_TEMPERATURE: 4600.0,
            cv2.CAP_PROP_AUTO_WB: -1,
        }

    def isOpened(self):
        return True

    def set(self, prop, value):
        return True  # a driver that ignores what it is told, as many do

    def get(self, prop):
        return self.props.get(prop, -1)

    def release(self):
        pass


def test_what_a_driver_reports_and_what_it_does_not():
    s = from_capture(ReportingCapture(0), "HD Webcam C270")
    assert s["name"] == "HD Webcam C270" and s["resolution"] == [64, 48]
    assert s["fps"] == 30.0 and s["exposure"] == 156.0 and s["focus"] == 35.0
    assert s["autofocus"] is False and s["white_balance"] == 4600.0
    assert s["gain"] is None and s["auto_white_balance"] is None  # never a number that looks valid


def test_usb_cameras_report_their_names_and_settings(monkeypatch):
    monkeypatch.setattr(
        cameras,
        "list_cameras",
        lambda backend="any": [CameraInfo(2, "Left cam", "v4l2"), CameraInfo(5, "Right cam", "v4l2")],
    )
    src = UsbStereoSource(CameraSettings(2), CameraSettings(5), capture_factory=ReportingCapture).open()
    s = src.camera_settings()
    assert s["left"]["name"] == "Left cam" and s["right"]["name"] == "Right cam"
    assert s["right"]["focus"] == 35.0


def test_settings_go_from_the_capture_into_the_calibration_file(tmp_path, board_rig_frames):
    from stereorig.core.calibrate.boards import parse_board_spec
    from stereorig.core.calibrate.calibration import calibrate
    from stereorig.core.calibrate.session import Session
    from stereorig.core.jobs import run_job
    from stereorig.core.rig import Rig

    rig = Rig(sync=True)
    src, frames = board_rig_frames
    rig.set_source(SyntheticRig(board="checkerboard:9x6:30", board_period=1, seed=3))
    rig.use_session_folder(tmp_path / "s", parse_board_spec("checkerboard:9x6:30"))
    for f in frames[:6]:
        rig.add_pair(f.left, f.right, check_quality=False)
    reopened = Session.open(tmp_path / "s")
    assert reopened.camera_settings["left"]["name"] == "synthetic webcam camera (left)"
    res = run_job(calibrate(reopened.observations()))
    assert res.calibration.camera_settings == reopened.camera_settings
    path = save_calibration(tmp_path / "calib.yaml", res.calibration)
    back, _ = load_calibration(path)
    assert back.camera_settings == res.calibration.camera_settings
    assert back.camera_settings["right"]["gain"] == pytest.approx(0.9)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)  # still readable by OpenCV
    assert fs.getNode("M1").mat().shape == (3, 3)
    assert "not recorded" in describe(None) and "gain not reported" not in describe(back.camera_settings)


@pytest.mark.slow
def test_differences_are_said_in_sentences_geometry_first():
    webcam = SyntheticRig(seed=0).camera_settings()
    assert compare_settings(webcam, webcam) == []
    assert compare_settings(None, webcam) == []  # calibrated from image files: nothing to compare
    ideal = SyntheticRig(seed=0, profile="ideal").camera_settings()
    msgs = compare_settings(webcam, ideal)
    assert msgs[0].startswith("left camera is 'synthetic ideal camera (left)'")
    now = {side: dict(webcam[side]) for side in ("left", "right")}
    now["left"].update(autofocus=True, focus=None, resolution=[1280, 720], exposure=33.0)
    msgs = compare_settings(webcam, now)
    assert "left resolution is 1280x720, calibrated with 640x480" in msgs
    assert any("autofocus is on" in m and "turn autofocus off" in m for m in msgs)
    assert any("does not report its focus now" in m for m in msgs)
    assert msgs.index("left exposure is 33, calibrated with 20") > 2  # the look after the geometry


def test_a_damaged_settings_block_is_ignored_not_trusted():
    assert clean("nonsense") is None
    s = clean({"name": 7, "resolution": [1, 2, 3], "focus": float("nan"), "gain": "high"})
    assert s["name"] is None and s["resolution"] is None and s["focus"] is None and s["gain"] is None


@pytest.mark.slow
def test_the_rig_says_when_the_cameras_differ(tmp_path):
    from stereorig.core.rig import Rig

    rig = Rig(sync=True)
    webcam = SyntheticRig(seed=0)
    rig.set_source(webcam)
    rig.set_calibration(replace(webcam.true_calibration(), camera_settings=webcam.camera_settings()))
    assert rig.settings_mismatch() == []
    rig.set_source(SyntheticRig(seed=0, profile="ideal"))
    msgs = rig.settings_mismatch()
    assert len(msgs) == 3 and msgs[-1] == "right gain is 1, calibrated with 0.9"  # other cameras, other gain
    rig.set_calibration(webcam.true_calibration())  # no settings recorded: nothing to say
    assert rig.settings_mismatch() == []
    assert np.isfinite(rig.calibration.baseline_mm)
