"""A bowed board solved with the rig (core/calibrate/board_warp.py): the bow and the focal
lengths recovered, its σ, the file, the summary, the renderer's bowed surface, the real sets."""

import glob
from dataclasses import replace

import cv2
import numpy as np
import pytest
from tests.projected_observations import projected_observations

from stereorig.core import lens
from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.acquire.synthetic.raytrace import _Camera, _Layer
from stereorig.core.acquire.synthetic.scene import board_plane
from stereorig.core.calibrate.board_warp import LARGE_MM, advice, pose_blocks, warp_basis, warped_points
from stereorig.core.calibrate.boards import parse_board_spec
from stereorig.core.calibrate.calibration import CalibOptions, calibrate, detect_pairs
from stereorig.core.jobs import run_job
from stereorig.core.model import CameraIntrinsics

BOW = (0.8, -0.4)  # the issue's: mm on a 9x6 board of 30 mm squares (240 x 150 mm of corners)
BOARD = "checkerboard:9x6:30"


def bowed_observations(rig, bow, n=20, noise_px=0.02, seed=0):
    """The rig's board poses, the corners on the bowed board projected through its truth."""
    obj = warped_points(rig._board_spec, bow)
    return projected_observations(rig, n=n, noise_px=noise_px, seed=seed, object_points=obj)


def focal_errors_pct(c, truth):
    return [100 * abs(a.fx / b.fx - 1) for a, b in ((c.left, truth.left), (c.right, truth.right))] + [
        100 * abs(a.fy / b.fy - 1) for a, b in ((c.left, truth.left), (c.right, truth.right))
    ]


@pytest.fixture(scope="module")
def rig():
    return SyntheticRig(board=BOARD, board_period=1, seed=3)


@pytest.fixture(scope="module")
def bowed(rig):
    obs = bowed_observations(rig, BOW)
    return obs, run_job(calibrate(obs)), run_job(calibrate(obs, CalibOptions(board_warp=False)))


def test_warp_basis_spans_the_inner_corners():
    board = parse_board_spec(BOARD)
    b = warp_basis(board)
    # 0 at the outer rows/columns of corners, 1 along the middle
    assert b[:, 0].min() == pytest.approx(0.0) and b[:, 0].max() == pytest.approx(1.0)
    assert b[:, 1].min() == pytest.approx(0.0) and b[:, 1].max() == pytest.approx(1.0, abs=0.05)
    z = warped_points(board, (1.0, 0.0))[:, 2]
    assert z.min() == pytest.approx(-1.0)  # the middle stands 1 mm towards the cameras (−z)


def test_bow_jacobian_matches_finite_differences(rig):
    truth = rig.true_calibration()
    board = rig._board_spec
    r, t = rig.board_pose(2)
    rv = cv2.Rodrigues(r)[0].ravel()
    ni = 4 + np.asarray(truth.left.D).size
    basis = warp_basis(board)
    _, jw, _, _, _ = pose_blocks(truth, warped_points(board, BOW), basis, rv, t, ni)
    for j in range(2):
        h = np.zeros(2)
        h[j] = 1e-3
        out = []
        for s in (1, -1):
            _, _, _, pl, pr = pose_blocks(truth, warped_points(board, np.add(BOW, s * h)), basis, rv, t, ni)
            out.append(np.concatenate([pl.ravel(), pr.ravel()]))
        fd = (out[0] - out[1]) / 2e-3
        assert np.max(np.abs(jw[:, j] - fd)) < 1e-5 * np.max(np.abs(fd)) + 1e-7


def test_bow_recovered_and_focal_lengths_back(rig, bowed):
    obs, res, flat = bowed
    truth = rig.true_calibration()
    kx, ky = res.calibration.board_warp_mm
    # measured (20 projected pairs, 0.02 px noise, about our renders'): 0.805 / -0.401 mm
    assert abs(kx - BOW[0]) < 0.02 and abs(ky - BOW[1]) < 0.02
    sk, sy = res.calibration.std["board.kx_mm"], res.calibration.std["board.ky_mm"]
    assert 0 < sk < 0.01 and 0 < sy < 0.01  # measured σ 0.0028 / 0.0024 mm
    assert abs(kx - BOW[0]) < 4 * sk and abs(ky - BOW[1]) < 4 * sy
    # measured: focal lengths within 0.014-0.018 % with the bow (a flat board's: 0.016-0.020 %,
    # the noise's); 0.84-0.98 % off held flat
    assert max(focal_errors_pct(res.calibration, truth)) < 0.025
    assert min(focal_errors_pct(flat.calibration, truth)) > 0.5
    assert flat.calibration.board_warp_mm is None
    # the flat solve shows the bow only as a larger RMS (0.162 against 0.028 px here)
    assert res.calibration.rms < 0.5 * flat.calibration.rms
    # and the note says what to do
    assert any("glue the print to glass or aluminium" in n for n in res.notes)
    assert not any("glue" in n for n in flat.notes)


def test_flat_board_finds_no_bow(rig):
    obs = bowed_observations(rig, (0.0, 0.0), seed=1)
    res = run_job(calibrate(obs))
    kx, ky = res.calibration.board_warp_mm
    assert abs(kx) < 0.02 and abs(ky) < 0.02  # measured -0.0023 / +0.0007 mm (σ 0.0026 / 0.0022)
    # measured 0.014-0.017 % (held flat: 0.016-0.020 %): solving the bow costs nothing
    assert max(focal_errors_pct(res.calibration, rig.true_calibration())) < 0.025
    assert not any("glue" in n for n in res.notes)
    # the σ of the same names as OpenCV's (k1 k2 p1 p2 k3), from the joint covariance: measured
    # 0.63-0.95 of OpenCV's per-camera ones (both views inform each board pose)
    flat = run_job(calibrate(obs, CalibOptions(board_warp=False)))
    a, b = res.calibration.std, flat.calibration.std
    assert set(a) - set(b) == {"board.kx_mm", "board.ky_mm"} and set(b) <= set(a)
    for k in b:
        assert 0.5 < a[k] / b[k] < 1.2, (k, a[k], b[k])


def test_the_parameters_tab_says_the_bow():
    from stereorig.core.model import StereoCalibration
    from stereorig.gui.widgets.calibration_results import bow_text

    c = StereoCalibration(None, None, np.eye(3), np.zeros((3, 1)))  # the text reads the bow only
    assert "taken as flat" in bow_text(c)
    c = replace(c, board_warp_mm=(0.8, -0.4), std={"board.kx_mm": 0.003, "board.ky_mm": 0.002})
    t = bow_text(c)
    assert "0.3\u00a0mm" in t  # a number and its unit are not wrapped apart
    t = t.replace("\u00a0", " ")
    assert t.startswith("Board bow 0.80 mm (how far the board's middle stands out of the plane of its edges")
    assert "± 0.003 mm): not flat (fine below 0.3 mm)" in t
    assert t.endswith("glue the print to glass or aluminium.")


def test_residuals_and_covariance_use_the_bowed_board(bowed):
    from stereorig.core.calibrate.covariance import calibration_covariance, rig_information

    obs, res, flat = bowed
    rms = np.sqrt(np.mean([np.sum(e**2, 1).mean() for pair in res.residuals() for e in pair]))
    assert rms == pytest.approx(res.calibration.rms, rel=0.02)
    info = rig_information(res)
    assert info.augmented is not None and info.augmented.shape == (info.info.shape[0] + 2,) * 2
    assert rig_information(flat).augmented is None
    # the residual σ is the noise put in (0.02 px; measured 0.0200), not the bow's misfit
    # (held flat: 0.117 px)
    assert calibration_covariance(res).sigma_px == pytest.approx(0.02, rel=0.05)
    assert calibration_covariance(flat).sigma_px > 0.05


def test_fixed_options_stay_fixed(bowed):
    obs, _, _ = bowed
    res = run_job(calibrate(obs, CalibOptions(fix_principal_point=True, tangential=False)))
    c = res.calibration
    assert c.left.cx == obs.image_size[0] / 2 - 0.5 or abs(c.left.cx - (obs.image_size[0] - 1) / 2) < 1e-6
    assert np.allclose(np.asarray(c.left.D).ravel()[2:4], 0.0)
    assert c.board_warp_mm is not None
    res = run_job(calibrate(obs, CalibOptions(fix_aspect_ratio=True)))
    c = res.calibration
    # OpenCV keeps fy/fx as the initial guess (1.0): the refinement keeps it
    assert c.left.fy / c.left.fx == pytest.approx(1.0, abs=1e-9)


def test_summary_file_and_old_files(bowed, tmp_path):
    from stereorig.core.calibrate.workflow import run_calibration
    from stereorig.core.errors import FormatError
    from stereorig.core.io.calibration_file import load_calibration, save_calibration

    obs, res, flat = bowed
    out = run_job(run_calibration(obs, cross_validate=False))
    s = out.summary()
    assert s["board_warp_mm"] == pytest.approx(list(res.calibration.board_warp_mm))
    assert len(s["board_warp_std_mm"]) == 2 and all(v > 0 for v in s["board_warp_std_mm"])
    flat_s = run_job(run_calibration(obs, CalibOptions(board_warp=False), cross_validate=False)).summary()
    assert flat_s["board_warp_mm"] is None and flat_s["board_warp_std_mm"] is None
    path = save_calibration(tmp_path / "c.yaml", res.calibration)
    back, _ = load_calibration(path)
    assert back.board_warp_mm == pytest.approx(res.calibration.board_warp_mm)
    assert back.std["board.kx_mm"] == pytest.approx(res.calibration.std["board.kx_mm"])
    assert CalibOptions.of(back).board_warp is True
    # a file written before the bow existed: no key, it loads as flat
    text = path.read_text()
    old = "\n".join(line for line in text.splitlines() if "board_warp" not in line and "board_k" not in line)
    (tmp_path / "old.yaml").write_text(old + "\n")
    back, _ = load_calibration(tmp_path / "old.yaml")
    assert back.board_warp_mm is None
    assert CalibOptions.of(back).board_warp is True  # the default, for a new solve
    # a damaged one: one clear sentence
    (tmp_path / "bad.yaml").write_text(
        old + "\nboard_warp: !!opencv-matrix\n   rows: 1\n   cols: 3\n   dt: d\n   data: [ 1., 2., 3. ]\n"
    )
    with pytest.raises(FormatError, match="board_warp must be two finite numbers"):
        load_calibration(tmp_path / "bad.yaml")


def test_advice_only_when_large():
    assert advice(None) == ""
    assert "glue" not in advice((0.13, 0.14))  # mrcal's honeycomb board
    assert "glue the print to glass or aluminium" in advice((1.0, 0.5))  # its foam board
    assert LARGE_MM < 0.5


def test_renderer_ray_meets_the_bowed_surface():
    """A board square-on at 500 mm: the depth at its middle is 500 − (kx + ky) (the middle stands
    towards the camera); a plain plane with displaced corners would not do this."""
    spec = parse_board_spec(BOARD)
    K = np.array([[400.0, 0, 160], [0, 400.0, 120], [0, 0, 1]])
    cam = _Camera(CameraIntrinsics(K, np.zeros((1, 5)), (320, 240)), 1)
    obj = spec.object_points()
    centre = (obj.min(axis=0) + obj.max(axis=0)) / 2
    r, t = np.eye(3), np.array([0.0, 0.0, 500.0]) - centre
    for bow, expect in (((0.0, 0.0), 500.0), ((0.8, -0.4), 500.0 - 0.4), ((2.0, 1.0), 497.0)):
        layer = _Layer(cam.shape)
        layer.draw(cam, board_plane(spec, r, t, bow))
        # the pixel whose ray passes through the middle of the inner corners: (cx, cy) - 0.5
        assert layer.depth[119:121, 159:161].mean() == pytest.approx(expect, abs=0.01)
        # at the first inner corner (x = y = −1) the board stays in its plane
        u, v = K[:2, :2] @ ((obj[0, :2] - centre[:2]) / 500.0) + K[:2, 2]
        assert layer.depth[int(round(v)), int(round(u))] == pytest.approx(500.0, abs=0.02)


def test_rendered_bowed_board_matches_the_model():
    """The corners found in a render of a bowed board are where the bow model projects them
    (not where a flat board's would be)."""
    rig = SyntheticRig(board=BOARD, board_period=1, seed=3, board_bow_mm=(3.0, -2.0), profile="ideal")
    spec = rig._board_spec
    f = rig.read()
    obs = run_job(detect_pairs([(0, "pair 0", f.left, f.right)], spec))
    p = obs.pairs[0]
    r, t = rig.board_pose(0)
    rv = cv2.Rodrigues(r)[0]
    bowed = lens.project(rig.left_intr, warped_points(spec, (3.0, -2.0))[p.ids], rv, t)
    flat = lens.project(rig.left_intr, warped_points(spec, None)[p.ids], rv, t)
    e_bowed = np.sqrt(np.mean(np.sum((p.left - bowed) ** 2, 1)))
    e_flat = np.sqrt(np.mean(np.sum((p.left - flat) ** 2, 1)))
    # measured 0.023 px against 1.16 px (the same pose of a flat board's render: 0.0095 px)
    assert e_bowed < 0.05 and e_flat > 0.5, (e_bowed, e_flat)


@pytest.mark.slow
def test_rendered_bowed_board_calibrates_back():
    """The issue's case on our own renders: 20 webcam-grade pairs of a 9x6 board of 30 mm
    squares bowed by 0.8 / −0.4 mm."""
    rig = SyntheticRig(board=BOARD, board_period=1, seed=3, board_bow_mm=BOW)
    frames = [rig.read() for _ in range(20)]
    spec = parse_board_spec(BOARD)
    obs = run_job(detect_pairs([(i, f"pair {i}", f.left, f.right) for i, f in enumerate(frames)], spec))
    truth = rig.true_calibration()
    res = run_job(calibrate(obs))
    flat = run_job(calibrate(obs, CalibOptions(board_warp=False)))
    kx, ky = res.calibration.board_warp_mm
    # measured (20 pairs): bow 0.7997 / -0.4003 mm, focal lengths within 0.0002-0.0046 %; held
    # flat 0.84-0.99 % off
    assert abs(kx - BOW[0]) < 0.1 and abs(ky - BOW[1]) < 0.1
    assert max(focal_errors_pct(res.calibration, truth)) < 0.02
    assert min(focal_errors_pct(flat.calibration, truth)) > 0.5
    base = abs(res.calibration.baseline_mm / truth.baseline_mm - 1) * 100
    assert base < 0.02  # measured 0.0012 % (held flat: 0.065 %)


@pytest.mark.slow
def test_fisheye_takes_the_bow_alike():
    rig = SyntheticRig(board=BOARD, board_period=1, seed=3, lens="fisheye")
    obs = bowed_observations(rig, BOW)
    res = run_job(calibrate(obs, CalibOptions(model="fisheye")))
    flat = run_job(calibrate(obs, CalibOptions(model="fisheye", board_warp=False)))
    kx, ky = res.calibration.board_warp_mm
    # measured (130° lens, 20 projected pairs, 0.02 px): 0.803 / -0.401 mm (σ 0.003), focal
    # lengths within 0.012-0.014 %; held flat 0.47-0.54 % off
    assert abs(kx - BOW[0]) < 0.02 and abs(ky - BOW[1]) < 0.02
    assert max(focal_errors_pct(res.calibration, rig.true_calibration())) < 0.025
    assert min(focal_errors_pct(flat.calibration, rig.true_calibration())) > 0.3
    assert "board.kx_mm" in res.calibration.std and "left.k4" in res.calibration.std


REAL = {
    # name: (folder, board spec)
    "opencv": ("opencv-stereo-calib", "checkerboard:9x6:1"),
    "rig752": ("rig-752x480-11x8", "checkerboard:11x8:3"),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(REAL))
def test_real_sets_find_a_small_bow(shared, name):
    from stereorig.core.calibrate.calibration import calibrate_images

    folder, board = REAL[name]
    d = shared / folder
    pairs = list(zip(sorted(glob.glob(str(d / "left*.jpg"))), sorted(glob.glob(str(d / "right*.jpg")))))
    spec = parse_board_spec(board)
    res = run_job(calibrate_images(pairs, spec))
    c = res.calibration
    flat = run_job(calibrate(res.observations, CalibOptions(board_warp=False)))
    kx, ky = c.board_warp_mm
    sk, sy = c.std["board.kx_mm"], c.std["board.ky_mm"]
    # measured, in the sets' units (squares of 1 and 3): opencv -0.0016 ± 0.0014 / +0.0069 ±
    # 0.0011; rig752 +0.0088 ± 0.0013 / +0.0063 ± 0.0011: a bow of 0.2-0.7 % of a square
    assert max(abs(kx), abs(ky)) < 0.01 * spec.square_mm
    assert max(abs(kx) / sk, abs(ky) / sy) > 4  # found at 6.3 and 6.7 σ
    # RMS measured 0.172 -> 0.162 px (opencv), 0.0265 -> 0.0243 px (rig752)
    assert c.rms < 0.97 * flat.calibration.rms
