"""Wide-angle webcams: the fisheye (Kannala–Brandt) model through cv2.fisheye, on a 130° synthetic
rig rendered like two cheap webcams (issue 13, part 7)."""

import math

import cv2
import numpy as np
import pytest
import yaml

from stereorig.core import lens
from stereorig.core.acquire.factory import source_from_spec
from stereorig.core.acquire.synthetic import RigConfig, SyntheticRig
from stereorig.core.calibrate.boards import parse_board_spec
from stereorig.core.calibrate.calibration import CalibOptions, calibrate, detect_pairs, verdict
from stereorig.core.calibrate.covariance import calibration_covariance
from stereorig.core.depth.matching import preset
from stereorig.core.depth.rangecheck import small_box_px, summarise, synthetic_range_check
from stereorig.core.errors import CalibrationError, FormatError
from stereorig.core.io import load_calibration, load_ros, save_calibration, save_ros
from stereorig.core.io.matlab import save_matlab
from stereorig.core.jobs import run_job
from stereorig.core.model import CameraIntrinsics
from stereorig.core.rectification import epipolar_errors, stereo_rectify

BOARD = "checkerboard:9x6:30"


@pytest.fixture(scope="module")
def wide_frames():
    """24 board pairs of the 130° webcam-profile rig."""
    rig = SyntheticRig(board=BOARD, board_period=1, seed=0, lens="fisheye")
    return rig, [rig.read() for _ in range(24)]


@pytest.fixture(scope="module")
def wide(wide_frames):
    """The wide rig's board pairs, calibrated with the fisheye model."""
    rig, frames = wide_frames
    obs = run_job(
        detect_pairs(
            [(i, f"pair {i}", f.left, f.right) for i, f in enumerate(frames)], parse_board_spec(BOARD)
        )
    )
    return rig, obs, run_job(calibrate(obs, CalibOptions(model="fisheye")))


def test_the_wide_rig_sees_130_degrees_through_a_fisheye_lens():
    rig = SyntheticRig(lens="fisheye")
    cam = rig.left_intr
    assert cam.fisheye and np.asarray(cam.D).size == 4
    # the ray through the image corner (from the principal point's far side) is at 65°
    w, h = cam.size
    corner = np.array([[cam.cx + w / 2, cam.cy + h / 2]])
    x, y = lens.normalize(cam, corner)[0]
    assert math.degrees(math.atan(math.hypot(x, y))) == pytest.approx(65.0, abs=0.01)
    # the field of view the Parameters tab shows is the edges' ray angles (104.8° across)
    edges = lens.normalize(cam, [(0, cam.cy), (w, cam.cy), (cam.cx, 0), (cam.cx, h)])
    ang = np.degrees(np.arctan(np.hypot(*edges.T)))
    assert cam.fov_deg() == pytest.approx((ang[0] + ang[1], ang[2] + ang[3]), abs=1e-6)
    # a pinhole lens this wide would need a focal length 2.1x shorter to see the same corner
    assert cam.fx < 0.6 * RigConfig().focal_scale * w
    with pytest.raises(ValueError, match="lens"):
        RigConfig(lens="spherical")
    assert source_from_spec("synthetic:lens=fisheye,fov=120").config.fov_deg == 120


@pytest.mark.slow
def test_lens_projection_round_trips_and_its_jacobian_is_the_derivative():
    rig = SyntheticRig(lens="fisheye")
    cam = rig.left_intr
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-1500, 1500, (40, 2)), rng.uniform(600, 2000, 40)])
    rv, tv = np.array([0.05, -0.1, 0.02]), np.array([20.0, -10.0, 30.0])
    px, jac = lens.project(cam, pts, rv, tv, jacobian=True)
    R, _ = cv2.Rodrigues(rv)
    cam_pts = pts @ R.T + tv
    back = lens.normalize(cam, px)
    np.testing.assert_allclose(back, cam_pts[:, :2] / cam_pts[:, 2:], atol=1e-9)
    # every column, in cv2.projectPoints' order (rvec tvec fx fy cx cy k1..k4), against central
    # differences
    assert jac.shape == (2 * len(pts), 14)
    theta = np.concatenate([rv, tv, [cam.fx, cam.fy, cam.cx, cam.cy], np.asarray(cam.D, float).ravel()])

    def at(th):
        K = np.array([[th[6], 0, th[8]], [0, th[7], th[9]], [0, 0, 1]])
        return lens.project(
            CameraIntrinsics(K, th[10:].reshape(1, 4), cam.size, "fisheye"), pts, th[:3], th[3:6]
        )

    for col in range(14):
        h = 1e-6 * max(1.0, abs(theta[col]))
        up, down = theta.copy(), theta.copy()
        up[col] += h
        down[col] -= h
        numeric = (at(up) - at(down)).reshape(-1) / (2 * h)
        np.testing.assert_allclose(numeric, jac[:, col], rtol=1e-4, atol=1e-4 * np.abs(jac[:, col]).max())
    # the pinhole path is OpenCV's projectPoints itself
    pin = SyntheticRig().left_intr
    ref, _ = cv2.projectPoints(pts, rv, tv, pin.K, pin.D)
    np.testing.assert_allclose(lens.project(pin, pts, rv, tv), ref.reshape(-1, 2))


@pytest.mark.slow
def test_fisheye_calibration_of_the_wide_rig_is_within_0_05_percent(wide):
    rig, obs, result = wide
    c, t = result.calibration, rig.true_calibration()
    assert c.fisheye and c.options["model"] == "fisheye" and np.asarray(c.left.D).size == 4
    assert len(c.pairs_used) >= 20
    # measured (seeds 0-5): focal lengths within 0.022 %, baseline within 0.009 %
    for a, b in ((c.left, t.left), (c.right, t.right)):
        assert a.fx == pytest.approx(b.fx, rel=5e-4)
        assert a.fy == pytest.approx(b.fy, rel=5e-4)
        assert a.cx == pytest.approx(b.cx, abs=0.5) and a.cy == pytest.approx(b.cy, abs=0.5)
    assert c.baseline_mm == pytest.approx(t.baseline_mm, rel=5e-4)
    # measured (seeds 0-5): 0.009-0.020 px, with the corner model fit (cornerfit.py)
    assert 0.005 < c.rms < 0.3 and result.epipolar_rms_px < 0.2
    # cv2.fisheye reports no standard deviations: they come from the covariance, and cover
    # the focal lengths' real error (measured 0.5 and 0.7 σ)
    for side, a, b in (("left", c.left, t.left), ("right", c.right, t.right)):
        s = c.std[f"{side}.fx"]
        assert 0.005 < s < 1.0
        assert abs(a.fx - b.fx) < 3 * s
    assert set(c.std) >= {"left.k1", "left.k4", "right.cy", "baseline_mm"}
    cov = calibration_covariance(result)
    assert np.all(np.isfinite(cov.cov))
    assert per_view_shape(c) == (len(c.pairs_used), 2)


def per_view_shape(c):
    return np.asarray(c.per_view_errors).shape


def ray_angle_error_deg(cam, truth, px):
    a, b = lens.normalize(cam, px), lens.normalize(truth, px)
    return np.degrees(np.abs(np.arctan(np.hypot(*a.T)) - np.arctan(np.hypot(*b.T))))


@pytest.mark.slow
def test_pinhole_models_fit_the_boards_but_not_the_wide_lens_beyond_them(wide):
    rig, obs, fe = wide
    t = rig.true_calibration()
    us, vs = np.meshgrid(np.linspace(10, 630, 32), np.linspace(10, 470, 24))
    px = np.column_stack([us.ravel(), vs.ravel()])
    edge = np.hypot(px[:, 0] - 320, px[:, 1] - 240) > 300  # beyond where the boards' corners reached
    centre = np.hypot(px[:, 0] - 320, px[:, 1] - 240) < 100
    err = ray_angle_error_deg(fe.calibration.left, t.left, px)
    pin_notes = {}
    # measured: 0.002° at the centre, 0.062° at the edge (0.006° and 0.036° with cornerSubPix alone)
    assert err[centre].max() < 0.05 and err[edge].max() < 0.2
    for model in ("rational", "radial3"):
        res = run_job(calibrate(obs, CalibOptions(model=model)))
        pin, pin_notes[model] = res.calibration, res.notes
        # the corners are fitted as well as by the fisheye model (rational: RMS 0.0195 px against
        # 0.0196) or twice as badly (radial3: 0.041 px, a misfit cornerSubPix's corners hid: 0.052
        # against 0.039), but the rays at the image's edge are off by 0.6° (rational) and 15°
        # (radial3), 10-250 times the fisheye model's error there (0.062°)
        assert pin.rms < (1.5 if model == "rational" else 3.0) * fe.calibration.rms
        e = ray_angle_error_deg(pin.left, t.left, px)
        assert e[centre].max() < 0.1
        assert e[edge].max() > max(0.5, 5 * err[edge].max())
        # and the calibration says so: the model folds back at 74-83 % of the way to the corner,
        # and the fisheye model fits the same corners without folding
        assert any("calibrate with the fisheye model" in n for n in pin_notes[model])
        # and the verdict, which the window and the report show, carries it
        v = verdict(res)
        assert v.grade != "good" and any("calibrate with the fisheye model" in r for r in v.reasons)
    assert min(lens.reach(fe.calibration.left), lens.reach(fe.calibration.right)) > 1
    assert not [n for n in fe.notes if "folds back" in n]
    # the fisheye model maps rays one-to-one up to 90° for lenses up to 170°
    for fov in (150, 170):
        assert lens.reach(SyntheticRig(lens="fisheye", fov_deg=fov).left_intr) > 1


def test_fisheye_rectification_aligns_rows_and_keeps_most_of_the_view(wide):
    rig, obs, result = wide
    t = rig.true_calibration()
    g = stereo_rectify(t)
    errs = np.concatenate(epipolar_errors(t, g, [(p.left, p.right) for p in obs.pairs]))
    # with the true lenses only the corner noise is left (measured RMS 0.048 px)
    assert np.sqrt(np.mean(errs**2)) < 0.1
    x, y, w, h = g.valid_roi
    assert w * h > 0.8 * 640 * 480
    # alpha 0 keeps the lenses' resolution at the centre (OpenCV's balance 0 alone: 15 % less)
    assert g.focal_px == pytest.approx(t.left.fx, rel=0.01)
    # alpha 1 shows the whole view at a shorter focal length, with black corners
    g1 = stereo_rectify(t, 1.0)
    assert g1.focal_px < 0.8 * g.focal_px and g1.valid_roi[2] * g1.valid_roi[3] < w * h


@pytest.mark.slow
def test_range_with_the_fisheye_calibration_is_within_1_percent(wide):
    rig, _, result = wide
    rig.set_board(None)
    rows = run_job(synthetic_range_check(rig, result.calibration, preset("fast"), box_px=small_box_px))
    s = summarise(rows)
    assert s["rows"] == 16
    # measured: max 0.55 %, median 0.064 % (true calibration: max 0.58 %, median 0.11 %)
    assert s["max_rel_error_pct"] <= 1.0
    assert s["within_3_sigma_pct"] == 100


def test_fisheye_files_round_trip_opencv_yaml_and_ros_equidistant(tmp_path, wide):
    _, _, result = wide
    c = result.calibration
    p = save_calibration(tmp_path / "calib.yaml", c)
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    assert fs.getNode("lens_model").string() == "fisheye" and fs.getNode("D1").mat().size == 4
    assert fs.getNode("format_version").real() == 2  # version 1 readers would take k1..k4 for k1 k2 p1 p2
    fs.release()
    c2, g2 = load_calibration(p)
    assert c2.fisheye and c2.right.fisheye
    np.testing.assert_allclose(c2.left.D, c.left.D)
    np.testing.assert_allclose(g2.P1, result.rectification.P1, atol=1e-6)
    lp, rp = save_ros(tmp_path / "ros", c, result.rectification)
    info = yaml.safe_load(lp.read_text())
    assert info["distortion_model"] == "equidistant" and len(info["distortion_coefficients"]["data"]) == 4
    c3, _ = load_ros(lp, rp)
    assert c3.fisheye
    assert c3.baseline_mm == pytest.approx(c.baseline_mm, rel=1e-6)
    np.testing.assert_allclose(c3.right.D.ravel(), c.right.D.ravel())
    with pytest.raises(FormatError, match="fisheye"):
        save_matlab(tmp_path / "calib.mat", c)


def test_broken_fisheye_files_get_one_clear_message(tmp_path, wide):
    _, _, result = wide
    text = save_calibration(tmp_path / "calib.yaml", result.calibration).read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("lens_model: fisheye", "lens_model: spherical"))
    with pytest.raises(FormatError, match="unknown lens_model"):
        load_calibration(bad)
    # a pinhole file says so, or says nothing (files written before the key existed)
    pin = SyntheticRig().true_calibration()
    p = save_calibration(tmp_path / "pin.yaml", pin)
    assert "lens_model: pinhole" in p.read_text()
    p.write_text(p.read_text().replace("lens_model: pinhole\n", ""))
    assert not load_calibration(p)[0].fisheye
    five = p.read_text().replace("image_height: 480\n", "image_height: 480\nlens_model: fisheye\n")
    p.write_text(five)
    with pytest.raises(FormatError, match="4 distortion coefficients"):
        load_calibration(p)
    newer = tmp_path / "newer.yaml"
    newer.write_text(text.replace("format_version: 2", "format_version: 3"))
    with pytest.raises(FormatError, match="newer stereorig"):
        load_calibration(newer)
    with pytest.raises(CalibrationError, match="aspect ratio"):
        CalibOptions(model="fisheye", fix_aspect_ratio=True)
    # cv2.fisheye.stereoCalibrate would move a fixed principal point: the per-camera one is kept
    assert not CalibOptions(model="fisheye", fix_principal_point=True).joint


@pytest.mark.slow
def test_calibrate_fisheye_from_the_command_line(capsys, tmp_path, wide_frames):
    import json

    from stereorig.cli import main

    rig, frames = wide_frames
    for side in ("L", "R"):
        (tmp_path / side).mkdir()
    for i, f in enumerate(frames[:16]):
        cv2.imwrite(str(tmp_path / "L" / f"l{i:02d}.png"), f.left)
        cv2.imwrite(str(tmp_path / "R" / f"r{i:02d}.png"), f.right)
    out = tmp_path / "wide.yaml"
    args = ["calibrate", "--left", str(tmp_path / "L"), "--right", str(tmp_path / "R"), "--board", BOARD]
    assert main([*args, "--model", "fisheye", "-o", str(out), "--json", "-q", "--no-cross-validation"]) == 0
    j = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert j["lens_model"] == "fisheye"
    assert j["left"]["fx"] == pytest.approx(rig.left_intr.fx, rel=1e-3)
    assert load_calibration(out)[0].fisheye
    assert main(["info", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["lens_model"] == "fisheye"
    with pytest.raises(SystemExit):
        main([*args, "--model", "spherical", "-o", str(out)])
    # the range check's synthetic rig takes the calibration's lenses, and refuses other ones
    capsys.readouterr()
    assert main(["rangecheck", "--calib", str(out), "--lens", "pinhole"]) == 2
    assert "fisheye calibration" in capsys.readouterr().err


@pytest.mark.slow
def test_a_calibration_for_other_lenses_is_said_to_be_for_other_cameras():
    from stereorig.core.camera_settings import compare_settings

    wide, normal = SyntheticRig(lens="fisheye"), SyntheticRig()
    said = compare_settings(wide.camera_settings(), normal.camera_settings())
    assert said and "fisheye lens" in said[0]
    assert compare_settings(normal.camera_settings(), SyntheticRig().camera_settings()) == []


@pytest.mark.slow
def test_health_check_and_rotation_re_estimate_on_the_wide_rig():
    from stereorig.core.calibrate.health import check_health
    from stereorig.core.calibrate.reestimate import reestimate_rotation

    rig = SyntheticRig(seed=0, lens="fisheye")
    calib = rig.true_calibration()
    f = rig.read()
    r = check_health(calib, f.left, f.right)
    # measured: -0.008 px over 1375 matches
    assert abs(r.vertical_error_px) < 0.3 and r.matches > 300 and "still fits" in r.verdict
    rig.set_misalignment(pitch_deg=0.3)
    f = rig.read()
    r = check_health(calib, f.left, f.right)
    # f·tan(pitch) at the rectified focal length (the lenses' own, 343 px): 1.79 px; measured 1.90
    assert r.vertical_error_px == pytest.approx(calib.left.fx * math.tan(math.radians(0.3)), rel=0.12)
    est = run_job(reestimate_rotation(calib, [(f.left, f.right)]))
    assert abs(est.after_px) < 0.3  # measured 0.18 px
    turned = est.calibration
    assert turned.fisheye
    t = rig.true_calibration()
    rel = cv2.Rodrigues(np.asarray(turned.R) @ np.asarray(t.R).T)[0]
    assert np.degrees(np.linalg.norm(rel)) < 0.03  # measured 0.006°


def test_cross_validation_of_a_fisheye_calibration(wide):

    from stereorig.core.calibrate.crossval import calibrate_halves, compare_halves

    _, _, result = wide
    # the halves are solved with the calibration's own lens model unless told otherwise (they
    # were solved with radial3 by default, and disagreed 1.5-10x for that reason alone)
    halves = run_job(calibrate_halves(result))
    assert all(h.calibration.fisheye for h in halves)
    cv = compare_halves(result, halves, 2.0)
    # measured (seeds 0-2, 16 and 24 pairs): the halves agree in 11 of 12, within 0.35-2.1x σ
    assert cv.consistent, cv.verdict
    assert all(np.isfinite(cv.predicted_sigma_pct[:2]))


@pytest.mark.slow
def test_cross_validation_says_when_the_poses_do_not_determine_the_lens_model(wide):
    from stereorig.core.calibrate.crossval import cross_validate

    _, obs, _ = wide
    # the rational model's 8 coefficients on the wide rig's corners: its σ is unknown, which is
    # said as such (it was reported as "beyond this rig's range", a wrong square size)
    rational = run_job(calibrate(obs, CalibOptions(model="rational")))
    with pytest.raises(CalibrationError, match="do not determine its rational model"):
        run_job(cross_validate(rational, working_distance_m=2.0))
