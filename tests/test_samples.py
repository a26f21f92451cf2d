"""'Enough samples' from the depth error at the working distance (issue 14.2)."""

from dataclasses import replace

import cv2
import numpy as np
import pytest

from stereorig.core.calibrate.calibration import calibrate
from stereorig.core.calibrate.covariance import (
    calibration_covariance,
    covariance_from,
    depth_sigma_pct,
    rig_information,
    with_poses,
)
from stereorig.core.calibrate.samples import assess_samples, candidate_poses
from stereorig.core.errors import CalibrationError
from stereorig.core.jobs import run_job


@pytest.mark.slow
def test_the_predicted_sigma_falls_as_pairs_come(synthetic_calibration):
    _, obs, _ = synthetic_calibration
    sig = []
    for n in (4, 8, 16, len(obs.pairs)):
        a = run_job(assess_samples(replace(obs, pairs=obs.pairs[:n]), 2.0, 0.5))
        assert a.pairs == n and a.gains
        sig.append(a.sigma_pct)
    # measured (seed 3, 4/8/16/all pairs): 0.187, 0.067, 0.050, 0.026 % at 2 m
    assert all(b < a for a, b in zip(sig, sig[1:]))
    assert sig[0] > 4 * sig[-1] and sig[-1] < 0.05


def test_one_more_pose_is_predicted_before_it_is_taken(synthetic_calibration):
    """The σ that with_poses predicts for a pose not taken yet is what calibrating with that
    pose then gives (within 25 %; measured -4.3 to +3.7 % apart after 4-20 pairs)."""
    _, obs, full = synthetic_calibration
    for k in (6, 10):
        res = run_job(calibrate(replace(obs, pairs=obs.pairs[:k])))
        nxt = obs.pairs[k].index
        j = list(full.calibration.pairs_used).index(nxt)
        pose = (full.rvecs[j], full.tvecs[j])  # where the next board was (the full solution's pose)
        predicted = depth_sigma_pct(
            covariance_from(res, with_poses(res, rig_information(res), [pose])), res.calibration, 2.0
        )
        after = run_job(calibrate(replace(obs, pairs=obs.pairs[: k + 1])))
        actual = depth_sigma_pct(calibration_covariance(after), after.calibration, 2.0)
        before = depth_sigma_pct(calibration_covariance(res), res.calibration, 2.0)
        assert predicted < before
        assert predicted == pytest.approx(actual, rel=0.25), (k, before, predicted, actual)


def test_the_schur_complement_gives_the_dense_covariance(synthetic_calibration):
    """Eliminating the board poses pose by pose gives the same rig covariance as the whole
    Jacobian at once (a plain dense solve, computed here)."""
    from stereorig.core.calibrate.board_warp import pose_blocks, warp_basis
    from stereorig.core.calibrate.covariance import N_INTR, _free_mask, _pose_rows

    _, _, res = synthetic_calibration
    c = res.calibration
    obj = res.object_points()  # on the bowed board the solve found (board_warp, on by default)
    ni = N_INTR + c.left.D.size
    n_rig = 2 * ni + 6
    pairs = res.used_pairs()
    nw = 0 if res.board_warp is None else 2  # the bow's two columns last
    cols = n_rig + 6 * len(pairs) + nw
    rows = []
    for k, (p, rv, tv) in enumerate(zip(pairs, res.rvecs, res.tvecs)):
        r = _pose_rows(c, obj[p.ids], rv, tv, k, ni, n_rig, cols)[0]
        if nw:
            r[:, -2:] = pose_blocks(c, obj[p.ids], warp_basis(res.observations.board)[p.ids], rv, tv, ni)[1]
        rows.append(r)
    J = np.vstack(rows)
    free = np.concatenate([_free_mask(c.left.D.size, c.options), np.ones(6 * len(pairs) + nw, bool)])
    Jf = J[:, free]
    s = np.linalg.norm(Jf, axis=0)
    dense = np.linalg.inv((Jf / s).T @ (Jf / s)) / np.outer(s, s)
    cov = calibration_covariance(res)
    k = int(free[:n_rig].sum())
    ours = cov.cov[np.ix_(free[:n_rig], free[:n_rig])] / cov.sigma_px**2
    d = dense[:k, :k]
    sd = np.sqrt(np.diag(d))
    # the same to 1e-6 in units of the parameters' σ (correlation-scaled)
    assert np.abs((ours - d) / np.outer(sd, sd)).max() < 1e-6


def test_candidate_poses_are_seen_by_both_cameras(synthetic_calibration):
    from stereorig.core.calibrate.covariance import visible_corners

    _, _, res = synthetic_calibration
    obj = res.observations.board.object_points().astype(np.float64)
    kinds = candidate_poses(res)
    assert set(kinds) == {"closer", "tilted", "towards a corner"}
    for poses in kinds.values():
        assert any(visible_corners(res.calibration, obj, rv, tv).mean() > 0.5 for rv, tv in poses)
    tilted = kinds["tilted"][0][0]
    assert np.degrees(np.linalg.norm(tilted)) == pytest.approx(35, abs=0.1)
    assert np.isfinite(cv2.Rodrigues(tilted)[0]).all()


def test_enough_when_the_target_and_the_coverage_are_met(synthetic_calibration):
    _, obs, _ = synthetic_calibration
    good = {"x": 0.8, "y": 0.7, "size": 0.65, "skew": 0.9}
    a = run_job(assess_samples(obs, 2.0, 0.5, good))
    assert a.enough and a.advice.startswith("enough: depth σ")
    a = run_job(assess_samples(obs, 2.0, 0.001, good))  # a target no capture of this rig reaches
    assert not a.enough and "above the target 0.001 %" in a.advice and "would help most" in a.advice
    a = run_job(assess_samples(obs, 2.0, 0.5, {**good, "skew": 0.2}))
    assert not a.enough and "coverage of skew is 20 %" in a.advice and "tilt the board" in a.advice
    with pytest.raises(CalibrationError, match="first estimate comes at 3"):
        run_job(assess_samples(replace(obs, pairs=obs.pairs[:2]), 2.0, 0.5))
