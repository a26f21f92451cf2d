"""Issue 26 §2: the depth σ the covariance predicts, cell by cell over the view."""

import json

import numpy as np
import pytest
from tests.projected_observations import left_half, projected_observations

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.calibration import calibrate
from stereorig.core.calibrate.covariance import calibration_covariance, depth_sigma_pct
from stereorig.core.calibrate.crossval import board_distance_m
from stereorig.core.calibrate.depth_sigma_map import WEAK_RATIO, depth_sigma_map, short_value, sigma_map_image
from stereorig.core.jobs import run_job

RIG = dict(board="checkerboard:9x6:30", board_period=1)


def _solved(seed, where=None):
    rig = SyntheticRig(seed=seed, **RIG)
    return run_job(calibrate(projected_observations(rig, where, seed=seed)))


def _half_ratio(m):
    """Median σ of the right half of the view over the left half's."""
    right = m.us >= m.image_size[0] / 2
    return float(np.nanmedian(m.sigma_pct[:, right]) / np.nanmedian(m.sigma_pct[:, ~right]))


@pytest.mark.parametrize("seed", [3, 5])
def test_boards_only_in_the_left_half_leave_the_right_half_uncertain(seed):
    res = _solved(seed, left_half)
    z = board_distance_m(res)
    m = depth_sigma_map(res, z)
    # measured (seeds 3 / 5, 20 pairs, at the boards' 0.94 / 0.83 m): the right half's median σ
    # is 2.23 / 2.57 times the left half's; the right third's 2.82 / 3.38 times the left third's
    assert _half_ratio(m) > 1.8
    b = m.bands()
    assert b["right third"] > WEAK_RATIO * b["left third"]
    # top and bottom were covered alike (0.98 / 0.86): no advice about them
    assert 0.7 < b["bottom third"] / b["top third"] < 1.3
    assert m.weakest()[0] == "right third"
    assert "right third" in m.advice() and "add pairs" in m.advice()
    # depth_sigma_pct is the RMS over a coarser grid of the central 70 % of the view; the map
    # reaches the edges, where σ is largest, so its RMS reads higher (measured 2.0 / 2.0 times)
    rms = depth_sigma_pct(calibration_covariance(res), res.calibration, z)
    assert 1.2 * rms < m.rms_pct < 4 * rms
    # and the calibration's real depth error (against the rig's truth, at 2 m) is where the map
    # says: measured, the right half's median |error| 2.00 / 3.09 times the left half's (the
    # whole-view captures: 0.78 / 1.33), its RMS 0.96 / 0.66 times the map's RMS σ
    from stereorig.core.calibrate.diff import depth_difference

    truth = SyntheticRig(seed=seed, **RIG).true_calibration()
    err = depth_difference(truth, res.calibration, 2.0, nx=m.us.size, ny=m.vs.size)
    right = err.us >= m.image_size[0] / 2
    e = np.abs(err.pct)
    assert np.nanmedian(e[:, right]) > 1.5 * np.nanmedian(e[:, ~right])
    assert 0.5 < err.rms_pct / depth_sigma_map(res, 2.0).rms_pct < 1.5


@pytest.mark.parametrize("seed", [3, 5])
def test_boards_over_the_whole_view_give_no_advice(seed):
    res = _solved(seed)
    m = depth_sigma_map(res, board_distance_m(res))
    # measured (seeds 3 / 5): the right half's median σ 1.11 / 1.06 times the left half's, the
    # right third's 1.01 / 1.04 times the left third's
    assert _half_ratio(m) < 1.4
    b = m.bands()
    assert 0.6 < b["right third"] / b["left third"] < 1.6
    assert m.advice() == ""


def test_the_map_is_json_and_an_image():
    res = _solved(3)
    m = depth_sigma_map(res, 1.0, nx=8, ny=5)
    d = json.loads(json.dumps(m.as_dict()))
    assert len(d["sigma_pct"]) == 5 and len(d["sigma_pct"][0]) == 8
    assert d["distance_m"] == 1.0 and d["rms_pct"] > 0
    img = sigma_map_image(m, 400)
    w, h = res.calibration.image_size
    assert img.shape == (round(400 * h / w), 400, 3)
    # the colour follows σ: the cell with the largest σ is brighter than the one with the least
    s = m.sigma_pct
    hi, lo = np.unravel_index(np.nanargmax(s), s.shape), np.unravel_index(np.nanargmin(s), s.shape)
    cw, ch = 400 / 8, img.shape[0] / 5

    def px(rc):
        return img[int(rc[0] * ch + 2), int(rc[1] * cw + 2)].astype(int).sum()

    assert px(hi) > px(lo)


def test_the_report_draws_the_map_and_its_advice(tmp_path):
    from tests.test_report import pdf_text

    from stereorig.core.calibrate.calibration import verdict
    from stereorig.core.calibrate.report import write_report_pdf

    res = _solved(3, left_half)
    m = depth_sigma_map(res, board_distance_m(res))
    path = write_report_pdf(tmp_path / "r.pdf", res, verdict(res), "synthetic rig", sigma_map=m)
    text = pdf_text(path.read_bytes())
    assert "Where depth is least certain" in text
    assert "right third" in text and f"{m.median_pct:.2g} % median over the view" in text
    # every cell in both views is written in it
    s = m.sigma_pct
    assert sum(short_value(v) in text for v in s[np.isfinite(s)]) == np.isfinite(s).sum()


def test_a_map_without_a_covariance_says_so():
    from stereorig.core.calibrate.depth_sigma_map import DepthSigmaMap

    m = DepthSigmaMap(2.0, np.arange(4.0), np.arange(3.0), np.full((3, 4), np.nan), (640, 480))
    assert m.describe().startswith("predicted depth σ at 2 m: not known")
    assert m.advice() == "" and m.weakest() is None
    assert json.loads(json.dumps(m.as_dict()))["median_pct"] is None


@pytest.mark.slow
def test_calibrate_json_carries_the_grid(tmp_path, capsys):
    """calibrate --json: the grid at the working distance; the text: its line and the advice."""
    import cv2

    from stereorig.cli import main

    rig = SyntheticRig(**RIG, seed=3)
    for side in ("L", "R"):
        (tmp_path / side).mkdir()
    for i in range(12):
        f = rig.read()
        cv2.imwrite(str(tmp_path / "L" / f"{i:02d}.png"), f.left)
        cv2.imwrite(str(tmp_path / "R" / f"{i:02d}.png"), f.right)
    argv = ["calibrate", "--left", str(tmp_path / "L"), "--right", str(tmp_path / "R"), "--board"]
    argv += [
        RIG["board"],
        "-o",
        str(tmp_path / "c.yaml"),
        "-q",
        "--no-cross-validation",
        "--working-distance",
    ]
    assert main(argv + ["1.5", "--json"]) == 0
    j = json.loads(capsys.readouterr().out)["depth_sigma_map"]
    assert j["distance_m"] == 1.5 and len(j["sigma_pct"]) == 10 and len(j["sigma_pct"][0]) == 16
    assert 0 < j["median_pct"] <= j["max_pct"] and set(j["thirds_pct"]) >= {"left third", "right third"}
    assert main(argv + ["1.5"]) == 0
    assert "predicted depth σ at 1.5 m: " in capsys.readouterr().out


def test_the_verdict_points_to_the_uncovered_third_as_advice():
    """The outcome's verdict says where to add pairs (a reason that never decides the grade),
    and says nothing of the kind for boards over the whole view."""
    from stereorig.core.calibrate.workflow import run_calibration

    rig = SyntheticRig(seed=3, **RIG)
    out = run_job(run_calibration(projected_observations(rig, left_half, seed=3), cross_validate=False))
    weak = [r for r in out.verdict.reasons if r.startswith("depth is least certain")]
    assert len(weak) == 1 and "right third" in weak[0] and weak[0] not in out.verdict.deciding
    whole = run_job(run_calibration(projected_observations(rig, None, seed=3), cross_validate=False))
    assert not [r for r in whole.verdict.reasons if r.startswith("depth is least certain")]
