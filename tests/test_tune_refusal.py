"""Tune refuses a box that is no flat wall, with the Depth step read-out's sentence (issue 25 §4)."""

import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.depth.matching import preset
from stereorig.core.depth.measure import roi_to_rectified
from stereorig.core.depth.quality import flat_wall_metrics
from stereorig.core.depth.tune import TuneError, flatness_problem, not_flat_sentence, tune_matcher
from stereorig.core.jobs import run_job
from stereorig.core.rectification import RectifyMaps


def _edge_box():
    """The webcam-profile rig's target at 1.5 m, rectified, and a box across the target's left
    edge: half card, half background wall 4.5 m behind."""
    rig = SyntheticRig(seed=1)
    rig.set_target(1500.0)
    f = rig.read()
    calib = rig.true_calibration()
    maps = RectifyMaps.from_calibration(calib)
    rl, rr = maps.rectify(f.left, f.right)
    x, y, w, h = rig.target_roi()
    return maps.geometry, rl, rr, roi_to_rectified(calib, maps.geometry, (x - w // 2, y, w, h))


def test_tune_refuses_a_box_across_an_edge_with_the_readouts_sentence():
    from stereorig.core.depth.matching import Matcher

    geom, rl, rr, roi = _edge_box()
    params = preset("fast")
    rms = flat_wall_metrics(geom, Matcher(params).compute(rl, rr), roi).subpixel_rms_px
    assert rms > 1.0  # measured: 7.51 px, the figures of an edge (a flat wall: 0.04-0.2 px)
    with pytest.raises(TuneError) as e:
        run_job(tune_matcher(params, rl, rr, geom, roi, budget_ms=1e6))
    assert str(e.value).startswith(f"the box is {not_flat_sentence(rms)}")


def test_the_flatness_judgement_is_the_read_outs():
    assert flatness_problem(None) is None and flatness_problem(0.2) is None and flatness_problem(1.0) is None
    assert flatness_problem(5.8).startswith("the box is not one flat surface (subpixel RMS 5.80 px): an edge")
