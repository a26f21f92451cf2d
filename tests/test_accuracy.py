"""Accuracy on the webcam-grade synthetic rig (the default profile): range against the
noise-limited bound, the honesty of the ±, and the app's own calibration. Figures measured on
this rig are in docs/accuracy.md; the limits here are the issue's goals."""

import numpy as np
import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.boards import parse_board_spec
from stereorig.core.calibrate.calibration import calibrate, detect_pairs
from stereorig.core.colour import to_gray
from stereorig.core.depth.matching import preset
from stereorig.core.depth.measure import measure_region, roi_to_rectified
from stereorig.core.depth.pipeline import DepthPipeline, PipelineOptions
from stereorig.core.depth.rangecheck import small_box_px, summarise, synthetic_range_check
from stereorig.core.jobs import run_job

SEEDS = (0, 1, 2, 3)


@pytest.fixture(scope="module")
def sweep_rows():
    """1.0-4.0 m every 0.2 m, small boxes (36 px at 1 m to 12 px at 4 m), 3 frames per row,
    the true calibration, the app's default (fast) matcher; four seeds of the webcam rig."""
    rows = []
    for seed in SEEDS:
        rig = SyntheticRig(seed=seed)
        assert rig.config.profile == "webcam"
        rows += run_job(
            synthetic_range_check(rig, None, preset("fast"), box_px=small_box_px, with_bound=True)
        )
    return rows


@pytest.mark.slow
def test_range_with_the_true_calibration_is_near_the_noise_bound(sweep_rows):
    s = summarise(sweep_rows)
    assert s["rows"] == 16 * len(SEEDS)
    # measured: max 0.29 %, median 0.037 %, error / bound RMS 1.44
    assert s["max_rel_error_pct"] <= 0.6
    assert s["median_rel_error_pct"] <= 0.2
    assert s["error_over_bound_rms"] <= 1.5


@pytest.mark.slow
def test_the_bound_is_what_the_noise_allows(sweep_rows):
    # the bound shrinks with texture contrast and box size: at 4 m (12 px) it is several times
    # larger than at 1 m (36 px); no estimator beats it, so no row can sit far below it on
    # average (a bound that is too large would hide a biased method)
    by_z = {}
    for r in sweep_rows:
        by_z.setdefault(r.real_m, []).append(r.bound_m / r.real_m)
    assert np.mean(by_z[4.0]) > 4 * np.mean(by_z[1.0])
    ratio = np.array([abs(r.abs_error_m) / r.bound_m for r in sweep_rows])
    assert 0.5 < np.sqrt(np.mean(ratio**2))


@pytest.mark.slow
def test_the_plus_minus_covers_the_error_of_averaged_rows(sweep_rows):
    s = summarise(sweep_rows)
    # measured: 100 % within 2 σ and within 3 σ
    assert s["within_2_sigma_pct"] >= 90
    assert s["within_3_sigma_pct"] == 100


@pytest.mark.slow
def test_the_plus_minus_of_single_frames_is_neither_too_small_nor_too_large():
    """One frame per measurement, the true disparity at the box centre from the target plane:
    the error / σ behaves like a standard normal (median |z| 0.674) within a tolerance."""
    z_scores = []
    for seed in (4, 5):
        rig = SyntheticRig(seed=seed)
        calib = rig.true_calibration()
        pipe = DepthPipeline(calib, preset("fast"), PipelineOptions(make_cloud=False))
        g = pipe.geometry
        for z in np.round(np.arange(1.0, 4.0001, 0.3), 3):
            rig.set_target(z * 1000)
            rr = roi_to_rectified(calib, g, rig.target_roi(box_px=small_box_px(z)))
            for _ in range(2):
                f = rig.read()
                r = pipe.process(f.left, f.right)
                m = measure_region(g, r.disparity, rr, r.rect_left, r.rect_right, views=r.views)
                assert m is not None and m.refined
                z_scores.append((m.depth_m - z) / m.uncertainty_m)
    a = np.abs(z_scores)
    assert np.mean(a <= 2) >= 0.9
    assert a.max() <= 3
    assert 0.3 < np.median(a) < 1.0  # σ not inflated into uselessness (measured 0.56)


@pytest.fixture(scope="module")
def own_calibration():
    """The app's calibration from 24 board pairs (9x6, 30 mm) rendered by the webcam rig."""
    rig = SyntheticRig(board="checkerboard:9x6:30", board_period=1, seed=0)
    frames = [rig.read() for _ in range(24)]
    spec = parse_board_spec("checkerboard:9x6:30")
    obs = run_job(detect_pairs([(i, f"pair {i}", f.left, f.right) for i, f in enumerate(frames)], spec))
    return rig, run_job(calibrate(obs)).calibration


@pytest.mark.slow
def test_webcam_board_calibration_is_close_to_the_truth(own_calibration):
    rig, c = own_calibration
    t = rig.true_calibration()
    # measured: focal lengths within 0.0023 % (0.005 % with cornerSubPix alone, 0.046 % before
    # refine_corners), baseline 0.002 %; stereo RMS 0.0095 px (0.028 px with cornerSubPix alone)
    for a, b in ((c.left, t.left), (c.right, t.right)):
        assert a.fx == pytest.approx(b.fx, rel=1e-4)
    assert c.baseline_mm == pytest.approx(t.baseline_mm, rel=1e-4)
    assert 0.005 < c.rms < 0.5


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_focal_lengths_and_baseline_within_0_01_percent_on_other_seeds(seed):
    """Issue 13's goal for the app's calibration from 24 webcam-grade board pairs (9x6, 30 mm):
    focal lengths and baseline within 0.01 % of the true rig. Measured over seeds 0-11: fx and fy
    within 0.0070 % (RMS 0.0037 %), baseline within 0.0079 % (RMS 0.0036 %); with cornerSubPix
    alone (seeds 0-5) fx within 0.020 % and baseline within 0.008 %."""
    rig = SyntheticRig(board="checkerboard:9x6:30", board_period=1, seed=seed)
    frames = [rig.read() for _ in range(24)]
    spec = parse_board_spec("checkerboard:9x6:30")
    obs = run_job(detect_pairs([(i, f"pair {i}", f.left, f.right) for i, f in enumerate(frames)], spec))
    c, t = run_job(calibrate(obs)).calibration, rig.true_calibration()
    assert len(c.pairs_used) >= 19
    for a, b in ((c.left, t.left), (c.right, t.right)):
        assert a.fx == pytest.approx(b.fx, rel=1e-4) and a.fy == pytest.approx(b.fy, rel=1e-4)
    assert c.baseline_mm == pytest.approx(t.baseline_mm, rel=1e-4)


@pytest.mark.slow
def test_range_with_the_apps_own_calibration(own_calibration):
    rig, calib = own_calibration
    rig.set_board(None)
    rows = run_job(synthetic_range_check(rig, calib, preset("fast"), box_px=small_box_px))
    s = summarise(rows)
    assert s["rows"] == 16
    # measured: max 0.28 %, median 0.063 % (0.30 % and 0.10 % with cornerSubPix alone, 0.44 % and
    # 0.21 % before refine_corners)
    assert s["max_rel_error_pct"] <= 0.4
    assert s["median_rel_error_pct"] <= 0.15
    assert s["within_3_sigma_pct"] == 100


@pytest.mark.slow
def test_webcam_profile_looks_like_two_cheap_webcams():
    rig = SyntheticRig(seed=1)
    f = rig.read()
    clean_l, clean_r = rig.clean_images(f.index)
    noise = [
        (img.astype(np.float32) - clean.astype(np.float32)).std()
        for img, clean in ((f.left, clean_l), (f.right, clean_r))
    ]
    assert all(2.0 <= s <= 4.0 for s in noise)  # measured 2.8 and 2.6 grey levels
    # the two cameras differ in brightness and colour balance
    ml, mr = clean_l.reshape(-1, 3).mean(0), clean_r.reshape(-1, 3).mean(0)
    assert abs(ml.mean() - mr.mean()) / ml.mean() > 0.04
    assert abs(ml[0] / ml[2] - mr[0] / mr[2]) > 0.05
    # vignetting: the corners are darker than the centre, more so in the right camera
    gl, gr = to_gray(clean_l).astype(float), to_gray(clean_r).astype(float)
    ideal = SyntheticRig(seed=1, profile="ideal", noise_sigma=0).read()
    gi_l = to_gray(ideal.left).astype(float)
    gi_r = to_gray(ideal.right).astype(float)

    def falloff(g, gi):
        c = g[200:280, 280:360].mean() / gi[200:280, 280:360].mean()
        k = g[:60, :80].mean() / gi[:60, :80].mean()
        return 1 - k / c

    assert 0.15 < falloff(gl, gi_l) < falloff(gr, gi_r) < 0.5
    # every frame is a JPEG: re-encoding at the camera's quality changes it little
    import cv2

    ok, buf = cv2.imencode(".jpg", f.left, [cv2.IMWRITE_JPEG_QUALITY, 82])
    again = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    assert np.abs(again.astype(int) - f.left).mean() < 1.0
    ok, buf = cv2.imencode(".jpg", ideal.left, [cv2.IMWRITE_JPEG_QUALITY, 82])


@pytest.mark.slow
def test_ideal_profile_is_the_clean_rig():
    rig = SyntheticRig(seed=1, profile="ideal")
    f = rig.read()
    cl, cr = rig.clean_images(f.index)
    assert (f.left.astype(np.float32) - cl).std() == pytest.approx(1.0, abs=0.1)
    assert np.array_equal(cl, SyntheticRig(seed=1, profile="ideal", noise_sigma=0).read().left)
    with pytest.raises(ValueError, match="profile"):
        SyntheticRig(profile="dslr")


@pytest.mark.slow
def test_a_moving_board_is_blurred_skewed_and_refused_by_capture(tmp_path):
    from stereorig.core.calibrate.boards import detect
    from stereorig.core.calibrate.quality import board_edge_sharpness
    from stereorig.core.calibrate.session import Session
    from stereorig.core.rectification import epipolar_errors, stereo_rectify

    spec = parse_board_spec("checkerboard:9x6:30")
    kw = dict(board=spec.to_spec(), board_period=10, board_move_frames=5, exposure_ms=25.0, seed=3)
    rig = SyntheticRig(capture_skew_ms=10.0, **kw)
    frames = [rig.read() for _ in range(20)]
    held, moving = frames[19], frames[12]  # pose 1 held; pose 1 moving in (frames 10-14)
    assert not np.array_equal(frames[11].left, frames[12].left)
    assert np.array_equal(frames[15].left, frames[19].left)  # held from frame 15
    calib = rig.true_calibration()
    geom = stereo_rectify(calib)

    def look(f):
        dl, dr = detect(f.left, spec), detect(f.right, spec)
        assert dl.found and dr.found
        sharp = board_edge_sharpness(to_gray(f.left), dl.corners)
        vert = np.abs(epipolar_errors(calib, geom, [(dl.corners, dr.corners)])[0]).max()
        return dl, sharp, vert

    d_held, sharp_held, vert_held = look(held)
    d_mov, sharp_mov, vert_mov = look(moving)
    assert sharp_mov < sharp_held  # motion blur
    assert vert_held < 0.3 < vert_mov  # the right camera saw the board later: off its row
    # without skew the moving pair is consistent again
    unskewed = SyntheticRig(**kw)
    f = [unskewed.read() for _ in range(13)][12]
    assert look(f)[2] < vert_mov / 3
    # capture refuses the moving pair (it moved since the previous frame) and keeps the held one
    session = Session(tmp_path / "s", spec)
    prev = detect(frames[11].left, spec).corners
    res = session.add_pair(moving.left, moving.right, prev_left_corners=prev)
    assert not res.accepted and ("moved" in res.reason or "blurred" in res.reason)
    res = session.add_pair(held.left, held.right, prev_left_corners=d_held.corners)
    assert res.accepted, res.reason


def test_a_box_that_cannot_be_measured_gets_a_reason_not_a_number():
    from stereorig.core.depth.measure import measure_box

    rig = SyntheticRig(seed=0)
    calib = rig.true_calibration()
    params = preset("fast")
    search = (params.min_disparity, params.max_disparity)
    pipe = DepthPipeline(calib, params, PipelineOptions(make_cloud=False))
    g = pipe.geometry

    def box_at(z, px=40):
        rig.set_target(z * 1000)
        f = rig.read()
        r = pipe.process(f.left, f.right)
        roi = roi_to_rectified(calib, g, rig.target_roi(box_px=px))
        return (
            r,
            roi,
            measure_box(g, r.disparity, roi, r.rect_left, r.rect_right, views=r.views, search_range=search),
        )

    # nearer than 64 disparities reach (0.78 m): SGBM's disparities there are wrong (it gave
    # 1.06 m at 0.5 m); the box says so instead of measuring
    for z in (0.5, 0.6, 0.7):
        _, _, (m, why) = box_at(z)
        assert m is None and ("search range" in why) and "num_disparities" in why, (z, why)
    r, roi, (m, why) = box_at(1.0)
    assert m is not None and why == "" and m.depth_m == pytest.approx(1.0, rel=0.003)
    # off the part both cameras see; on its left edge, which only the left camera sees
    m, why = measure_box(g, r.disparity, (632, 100, 20, 20), r.rect_left, r.rect_right, search_range=search)
    assert m is None and "off the part of the image" in why
    m, why = measure_box(g, r.disparity, (0, 100, 20, 20), r.rect_left, r.rect_right, search_range=search)
    assert m is None and "% of the box has a disparity" in why
    # too small a valid share
    holes = r.disparity.copy()
    x, y, w, h = roi
    holes[y : y + h, x : x + w][:, : int(w * 0.8)] = np.nan
    m, why = measure_box(g, holes, roi, r.rect_left, r.rect_right, search_range=search)
    assert m is None and "% of the box has a disparity" in why


@pytest.mark.slow
def test_range_rows_carry_the_depth_quality_metrics():
    from stereorig.core.depth.rangecheck import rows_to_csv

    rig = SyntheticRig(seed=1)
    rows = run_job(synthetic_range_check(rig, None, preset("fast"), [1.0, 3.0], 2, box_px=small_box_px))
    for r in rows:
        assert r.fill_rate_pct > 90 and 0 < r.subpixel_rms_px < 0.5 and r.plane_fit_rms_mm > 0
        assert abs(r.z_accuracy_pct) < 2.0
        d = r.as_dict()
        assert d["z_accuracy_pct"] == pytest.approx(r.z_accuracy_pct)
    lines = rows_to_csv(rows).splitlines()
    assert lines[0].endswith("fill_rate_pct,z_accuracy_pct,plane_fit_rms_mm,subpixel_rms_px")
    assert all(len(line.split(",")) == 11 and line.split(",")[-1] for line in lines[1:])
