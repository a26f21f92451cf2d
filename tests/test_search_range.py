"""A disparity search range nobody has to set (issue 25 §2): the batch commands pick it from a
coarse pass over the pair, the live loop from its last frames (core/depth/search_range.py)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from stereorig.cli import main
from stereorig.core.depth.search_range import SHRINK_AFTER, LiveRange, needed_num


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def opencv_calib(shared, tmp_path_factory):
    """OpenCV's sample pairs calibrated (their squares are not recorded: 25 mm assumed)."""
    d = shared / "opencv-stereo-calib"
    out = tmp_path_factory.mktemp("ocv") / "ocv.yaml"
    rc = main(
        ["calibrate", "--left", str(d / "left*.jpg"), "--right", str(d / "right*.jpg")]
        + ["--board", "checkerboard:9x6:25", "-o", str(out), "-q"]
    )
    assert rc == 0
    return d, out


def board_box_and_distance(calib_path, left_path):
    """The inner half of the board's bounding box in the left image, and the distance from the
    left camera to the board plane along the box's centre ray (solvePnP on the corners)."""
    from stereorig.core.io import load_calibration

    calib, _ = load_calibration(calib_path)
    img = cv2.imread(str(left_path), cv2.IMREAD_GRAYSCALE)
    ok, c = cv2.findChessboardCorners(img, (9, 6))
    assert ok
    c = cv2.cornerSubPix(
        img, c, (11, 11), (-1, -1), (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 0.01)
    )
    x, y, w, h = cv2.boundingRect(c.reshape(-1, 2))
    roi = (x + w // 4, y + h // 4, w // 2, h // 2)
    obj = np.zeros((54, 3))
    obj[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2) * 25.0
    K, D = np.asarray(calib.left.K, float), np.asarray(calib.left.D, float)
    _, rv, tv = cv2.solvePnP(obj, c, K, D)
    n, p0 = cv2.Rodrigues(rv)[0][:, 2], tv.ravel()
    bx, by, bw, bh = roi
    u = cv2.undistortPoints(np.array([[[bx + (bw - 1) / 2, by + (bh - 1) / 2]]], float), K, D).ravel()
    ray = np.array([u[0], u[1], 1.0])
    return roi, float(np.linalg.norm(ray * (n @ p0) / (n @ ray))) / 1000.0


@pytest.mark.slow
@pytest.mark.parametrize("pair", ["01", "07"])
def test_measure_and_quality_on_opencv_pairs_need_no_disparity_option(capsys, opencv_calib, pair):
    d, calib = opencv_calib
    roi, truth = board_box_and_distance(calib, d / f"left{pair}.jpg")
    imgs = (d / f"left{pair}.jpg", d / f"right{pair}.jpg")
    box = ",".join(str(v) for v in roi)
    rc, out, err = run(capsys, "measure", "--calib", calib, *imgs, "--roi", box, "--json")
    # before: pair 01 measured 0.9033 m with exit 0 (true 0.3837 m), pair 07 was refused ("best
    # match at 107 px, beyond the matcher's search range (0-64 px)"); now 0.3837 and 0.4054 m
    # against the board's 0.3837 and 0.4050 m (0.01 % and 0.1 %)
    assert rc == 0, err
    m = json.loads(out)
    assert abs(m["distance_m"] - truth) < 0.01 * truth, (m["distance_m"], truth)
    assert m["search_range_auto"] and m["search_range"][1] > m["disparity_px"]
    rc, out, err = run(capsys, "quality", "--calib", calib, *imgs, "--roi", box, "--json")
    assert rc == 0, err
    q = json.loads(out)
    # the plane through the box: within 1 % of the board too (before: 0.90 m for pair 01, a
    # refusal for 07; over the scene's range alone 0-160 px, aliases of the checkerboard gave a
    # plane 17 % too far; around the box's own match, measured 0.05 % and 0.15 %)
    assert abs(q["distance_m"] - truth) < 0.01 * truth, (q["distance_m"], truth)
    # an explicit range is searched as given: pair 01's 0.90 m (exit 0) and pair 07's refusal, as before
    rc, out, err = run(
        capsys, "measure", "--calib", calib, *imgs, "--roi", box, "--num-disparities", "64", "--json"
    )
    assert rc == 2 or abs(json.loads(out)["distance_m"] - truth) > 0.1, err


@pytest.mark.slow
def test_disparity_says_how_many_pixels_lie_beyond_a_forced_narrow_range(capsys, opencv_calib, tmp_path):
    d, calib = opencv_calib
    imgs = (d / "left01.jpg", d / "right01.jpg")
    out_pfm = tmp_path / "d.pfm"
    rc, out, err = run(
        capsys, "disparity", "--calib", calib, *imgs, "-o", out_pfm, "--num-disparities", "64", "--json"
    )
    # before: exit 0, no warning, a map wrong on the whole board. Measured: 126928 pixels
    # (41 % of 640x480) beyond 0-64 px
    j = json.loads(out)
    assert rc == 0 and j["search_range"] == [0, 64] and not j["search_range_auto"]
    assert j["beyond_range_fraction"] > 0.25 and j["beyond_range_pixels"] > 0.25 * 640 * 480, j
    assert "beyond the range searched (0-64 px)" in err and err.count("\n") == 1, err
    rc, out, err = run(capsys, "disparity", "--calib", calib, *imgs, "-o", out_pfm, "--json")
    # left to itself: 0-160 px (the board at 0.38 m matches at ~112 px), nothing beyond
    j = json.loads(out)
    assert rc == 0 and j["search_range_auto"] and 128 <= j["search_range"][1] <= 256, j
    assert j["beyond_range_fraction"] < 0.005 and "beyond" not in err, (j, err)


def test_the_live_range_grows_at_once_and_shrinks_slowly():
    r = LiveRange(0, 64)
    assert r.update(30.0) == 64  # needs 48: not shrunk on one frame
    assert r.update(120.0, may_shrink=False) == needed_num(120.0, 0) == 144  # grows at once
    for _ in range(SHRINK_AFTER - 1):
        assert r.update(20.0) == 144
    assert r.update(35.0) == needed_num(35.0, 0) == 48  # after the streak: the most it needed
    # hysteresis: a scene whose need alternates across a step does not make it flip
    for k in range(3 * SHRINK_AFTER):
        assert r.update(35.0 if k % 2 else 33.0) == 48
    # the frames' own disparities never shrink it; the user's min disparity stays the bottom
    r2 = LiveRange(16, 64)
    assert r2.update(10.0, may_shrink=False) == 64 and r2.max_disparity == 80


@pytest.mark.slow
def test_the_live_range_follows_a_synthetic_target_that_comes_closer():
    from stereorig.core.acquire.synthetic import SyntheticRig
    from stereorig.core.depth.live import DepthJob
    from stereorig.core.depth.matching import preset
    from stereorig.core.depth.pipeline import PipelineOptions

    rig = SyntheticRig(width=320, height=240, fps=30, paced=False, seed=2)
    rig.open()
    job = DepthJob(preset("fast"), PipelineOptions(make_cloud=False))
    job.set_calibration(rig.true_calibration())
    job.shares["probe"] = float("inf")  # every 4th frame as PROBE_EVERY says, whatever it costs

    def frames(z_mm, n):
        rig.set_target(z_mm)
        return [job.run(rig.read()) for _ in range(n)]

    far = frames(2000, 3)
    g = job.geometry
    fb = g.focal_px * g.baseline_mm
    assert far[-1].result.search_range == (0, 64)  # 12.5 px at 2 m: the preset's 64 holds
    near = frames(400, 4)
    d_near = fb / 400.0  # 62.5 px at 320x240: the target's disparity
    # before: 0-64 px for ever. Now: the first near frame's probe grows it (measured 0-80 px
    # from the second frame on) and the box there is measured
    assert near[0].result.beyond_range_px is not None
    assert all(f.result.search_range[1] > d_near + 5 for f in near[1:]), [f.result.search_range for f in near]
    assert near[-1].result.beyond_range_px == 0
    rig.set_target(None)
    later = frames(3000, 4 * SHRINK_AFTER + 8)
    tops = [f.result.search_range[1] for f in later]
    # shrinks slowly: not in the first ~1 s, then within SHRINK_AFTER probes (measured 28 frames)
    assert tops[SHRINK_AFTER] == tops[0] and tops[-1] < tops[0], tops


def test_the_keep_up_hint_names_the_disparities_searched_now():
    """With the range following the scene the hint said "128 now" while 96 were searched: it
    names the number searched; a fixed range, the number set."""
    from stereorig.core.depth.live import keep_up_message, speed_advice
    from stereorig.core.depth.matching import preset

    auto = preset("fast", num_disparities=128)
    assert auto.auto_range
    assert "fewer disparities (96 searched now)" in keep_up_message(auto, 20.0, searched=96)
    assert not any("disparities" in t for t in speed_advice(auto, searched=48))
    fixed = preset("fast", num_disparities=128, auto_range=False)
    assert "fewer disparities (128 searched now)" in keep_up_message(fixed, 20.0, searched=96)
    # the range grew past the one set for something near: fewer would not see it
    near = keep_up_message(preset("fast", num_disparities=64), 20.0, searched=160)
    assert "fewer disparities" not in near and "farther away (160 disparities searched now" in near
