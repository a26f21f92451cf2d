import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.boards import parse_board_spec
from stereorig.core.calibrate.calibration import calibrate
from stereorig.core.calibrate.capture import timed_capture
from stereorig.core.calibrate.quality import QualityLimits, board_edge_sharpness, coverage, sample_params
from stereorig.core.calibrate.session import Session
from stereorig.core.errors import SessionError
from stereorig.core.jobs import run_job
from stereorig.core.rig import Rig

SPEC = "checkerboard:9x6:30"


class FakeClock:
    """Advances 50 ms per call: capture timing without real waiting."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        self.t += 0.05
        return self.t


@pytest.mark.slow
def test_timed_capture_writes_pairs_and_manifest(tmp_path):
    rig = SyntheticRig(board=SPEC, board_period=10, seed=1)
    s = Session.create(tmp_path / "sess", parse_board_spec(SPEC), rig.name)
    events = []
    # The reader thread renders as fast as it can while the fake clock ticks per frame taken, so
    # which poses the shots land on depends on the machine's load: a shot just after the board
    # jumped is (rightly) rejected as moving. Measured 7-18 shots for 6 kept with the CPU loaded,
    # and a CI run hit the default limit (24) with 5 kept, so the limit here is generous.
    live = Rig()
    live.set_source(rig)
    job = timed_capture(live, s, count=6, interval_s=0.5, max_shots=200, clock=FakeClock())
    try:
        while True:
            events.append(next(job))
    except StopIteration as stop:
        kept = stop.value
    finally:
        live.shutdown()
    assert kept == 6
    assert any(e.kind == "countdown" for e in events)
    files_l = sorted(p.name for p in (tmp_path / "sess" / "left").iterdir())
    assert files_l == [f"{i:02d}.png" for i in range(1, 7)]
    manifest = json.loads((tmp_path / "sess" / "session.json").read_text())
    assert manifest["board"] == SPEC and len(manifest["pairs"]) == 6
    assert len(manifest["pairs"][0]["corners_left"]) == 54
    again = Session.open(tmp_path / "sess")
    assert [p.index for p in again.pairs] == [1, 2, 3, 4, 5, 6]
    cov = again.coverage()
    assert set(cov) == {"x", "y", "size", "skew"} and cov["x"] > 0.2
    # calibration straight from the stored corners
    res = run_job(calibrate(again.observations()))
    assert res.calibration.rms < 0.2


def test_near_duplicates_and_blur_are_rejected(tmp_path):
    rig = SyntheticRig(board=SPEC, board_period=100, seed=2, noise_sigma=0)
    s = Session.create(tmp_path / "s", parse_board_spec(SPEC))
    f = rig.read()
    assert s.add_pair(f.left, f.right).accepted
    r = s.add_pair(f.left, f.right)
    assert not r.accepted and "too close to a pose" in r.reason
    import cv2

    blurred = (cv2.GaussianBlur(f.left, (0, 0), 4), cv2.GaussianBlur(f.right, (0, 0), 4))
    s2 = Session.create(tmp_path / "s2", parse_board_spec(SPEC))
    r = s2.add_pair(*blurred)
    assert not r.accepted and ("blurred" in r.reason or "not found" in r.reason or "neither view" in r.reason)
    moved = s2.add_pair(
        f.left, f.right, prev_left_corners=r.corners_left if r.corners_left is not None else None
    )
    assert moved.accepted or "moved" in moved.reason


def test_sharpness_measure_orders_blur(board_rig_frames):
    import cv2

    _, frames = board_rig_frames
    from stereorig.core.calibrate.boards import detect

    spec = parse_board_spec(SPEC)
    g = cv2.cvtColor(frames[0].left, cv2.COLOR_BGR2GRAY)
    c = detect(g, spec).corners
    sharp = board_edge_sharpness(g, c)
    soft = board_edge_sharpness(cv2.GaussianBlur(g, (0, 0), 2.5), c)
    # measured: 0.41-0.50 rendered, 0.25-0.44 on the real sample boards, 0.15 at sigma 2.5
    limit = QualityLimits().min_edge_sharpness
    assert soft < limit < sharp


def test_sample_params_and_coverage(board_rig_frames):
    from stereorig.core.calibrate.boards import detect

    _, frames = board_rig_frames
    spec = parse_board_spec(SPEC)
    params = [
        sample_params(detect(f.left, spec).corners, spec, (640, 480))
        for f in frames[:10]
        if detect(f.left, spec).found
    ]
    assert all(0 <= v <= 1 for p in params for v in p)
    cov = coverage(params)
    assert cov["x"] > 0.5 and cov["size"] > 0.2


def test_manifest_defences(tmp_path):
    Session.create(tmp_path / "s", parse_board_spec(SPEC))
    path = tmp_path / "s" / "session.json"
    data = json.loads(path.read_text())
    pair = {
        "index": 1,
        "left": "../../etc/passwd",
        "right": "right/01.png",
        "ids": [0],
        "corners_left": [[1, 2]],
        "corners_right": [[1, 2]],
    }
    path.write_text(json.dumps({**data, "pairs": [pair]}))
    with pytest.raises(SessionError, match="outside the session folder"):
        Session.open(tmp_path / "s")
    ok = {**pair, "left": "left/01.png"}
    path.write_text(json.dumps({**data, "pairs": [ok, ok]}))
    with pytest.raises(SessionError, match="twice"):
        Session.open(tmp_path / "s")
    path.write_text(json.dumps({**data, "version": 99}))
    with pytest.raises(SessionError, match="unknown version"):
        Session.open(tmp_path / "s")
    path.write_text(path.read_text()[:20])
    with pytest.raises(SessionError, match="damaged"):
        Session.open(tmp_path / "s")
    with pytest.raises(SessionError, match="not a stereorig session"):
        Session.open(tmp_path / "nothing")


def test_delete_pair_keeps_images_aside(tmp_path):
    rig = SyntheticRig(board=SPEC, board_period=1, seed=4)
    s = Session.create(tmp_path / "s", parse_board_spec(SPEC))
    kept = [s.add_pair(*(lambda f: (f.left, f.right))(rig.read())).accepted for _ in range(3)]
    assert sum(kept) >= 2
    first = s.pairs[0].index
    s.delete_pair(first)
    assert first not in [p.index for p in Session.open(tmp_path / "s").pairs]
    assert (tmp_path / "s" / "deleted" / f"left_{first:02d}.png").exists()


def test_import_pairs_from_folders(tmp_path, shared):
    d = shared / "opencv-stereo-calib"
    pairs = [(d / f"left0{i}.jpg", d / f"right0{i}.jpg") for i in (1, 2, 3)]
    s = Session.create(
        tmp_path / "s", parse_board_spec("checkerboard:9x6:25"), source="synthetic rig 640x480"
    )
    results = run_job(s.import_pairs(pairs))
    assert [r.accepted for _, r in results] == [True, True, True]
    again = Session.open(tmp_path / "s")
    assert len(again.pairs) == 3
    # the source is where the pairs came from (it said "synthetic rig 640x480" in the report)
    assert again.source == f"imported from {d}"


@pytest.mark.slow
def test_killed_capture_loses_no_reported_pair(tmp_path):
    out = tmp_path / "kill"
    cmd = [
        sys.executable,
        "-m",
        "stereorig",
        "capture",
        "--source",
        "synthetic:board=checkerboard;9x6;30,period=6,paced=1,seed=5",
        "--count",
        "200",
        "--interval",
        "0.25",
        "-o",
        str(out),
    ]
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    reported = []
    deadline = time.monotonic() + 120
    while len(reported) < 4 and time.monotonic() < deadline:
        line = p.stderr.readline()
        if not line:
            break
        if line.startswith("kept pair"):
            reported.append(int(line.split()[2]))
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert len(reported) >= 4
    s = Session.open(out)
    stored = {q.index for q in s.pairs}
    assert set(reported) <= stored
    for q in s.pairs:
        assert s.path(q.left).stat().st_size > 0 and s.path(q.right).stat().st_size > 0
    assert np.all([len(q.ids) == 54 for q in s.pairs])


@pytest.mark.slow
def test_capture_from_a_camera_that_stops_delivering_keeps_what_it_saved(tmp_path):
    import threading

    from stereorig.core.acquire.frames import FrameSource
    from stereorig.core.errors import SourceError as SE

    rig = SyntheticRig(board=SPEC, board_period=1, seed=6)

    class Hangs(FrameSource):
        kind = "fake"
        name = "fake camera"

        def __init__(self):
            self.n, self.release = 0, threading.Event()

        def open(self):
            return self

        def read(self):
            self.n += 1
            if self.n > 40:
                self.release.wait(30)
                raise SE("released")
            time.sleep(0.01)
            return rig.read()

        def close(self):
            self.release.set()

        @property
        def size(self):
            return rig.size

    s = Session.create(tmp_path / "s", parse_board_spec(SPEC))
    live = Rig()
    live.set_source(Hangs())
    job = timed_capture(live, s, count=50, interval_s=0.05, read_timeout_s=0.5, check_quality=False)
    kept = 0
    with pytest.raises(SE, match="no frame from fake camera"):
        for ev in job:
            kept = ev.kept
    live.shutdown()
    assert kept >= 1
    again = Session.open(tmp_path / "s")
    assert len(again.pairs) == kept  # everything reported as kept is on disk
