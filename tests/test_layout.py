"""Identical or swapped left and right, and rigs that cannot be measured with: one clear line,
exit 2 on the command line, nothing written (issue 12, part 3)."""

import json
from dataclasses import replace

import numpy as np
import pytest

from stereorig.cli import main
from stereorig.core.calibrate.calibration import calibrate
from stereorig.core.depth.live import DepthJob
from stereorig.core.depth.matching import preset
from stereorig.core.depth.pipeline import PipelineOptions
from stereorig.core.errors import RigLayoutError, SourceError, StereorigError
from stereorig.core.io import save_calibration
from stereorig.core.io.images import image_pairs
from stereorig.core.jobs import run_job
from stereorig.core.rectification import stereo_rectify


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_one_folder_or_glob_for_both_sides_is_refused(shared):
    d = shared / "opencv-stereo-calib"
    for a, b in ((d, d), (f"{d}/left*.jpg", f"{d}/left*.jpg"), (f"{d}/*.jpg", f"{d}/left*.jpg")):
        with pytest.raises(SourceError, match="left and right are the same images"):
            image_pairs(a, b)
    assert len(image_pairs(f"{d}/left*.jpg", f"{d}/right*.jpg")) == 13


def test_calibrate_on_the_same_images_exits_2_and_writes_nothing(capsys, shared, tmp_path):
    d = shared / "opencv-stereo-calib"
    out = tmp_path / "c.yaml"
    rc, _, err = run(
        capsys, "calibrate", "--left", f"{d}/left*.jpg", "--right", f"{d}/left*.jpg",
        "--board", "checkerboard:9x6:25", "-o", out,
    )  # fmt: skip
    assert rc == 2 and "same images" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_identical_views_are_refused_by_the_solve(synthetic_calibration):
    _, obs, _ = synthetic_calibration
    same = replace(obs, pairs=tuple(replace(p, right=p.left.copy()) for p in obs.pairs))
    with pytest.raises(RigLayoutError, match="same images"):
        run_job(calibrate(same))


def test_swapped_cameras_are_detected_and_swap_fixes_them(capsys, shared, tmp_path):
    d = shared / "opencv-stereo-calib"
    out = tmp_path / "c.yaml"
    args = ["calibrate", "--left", f"{d}/right*.jpg", "--right", f"{d}/left*.jpg"]
    args += ["--board", "checkerboard:9x6:25", "-o", out]
    rc, _, err = run(capsys, *args)
    assert rc == 2 and "swapped" in err and "--swap" in err and not out.exists()
    report = tmp_path / "report.pdf"
    mat = tmp_path / "c.mat"
    rc, _, err = run(capsys, *args, "--swap", "--export", tmp_path / "c.ply")
    assert rc == 2 and "'.ply'" in err and not out.exists()  # said before the solve
    args += ["--export", mat]
    rc, stdout, err = run(capsys, *args, "--swap", "--json", "--no-cross-validation", "--report", report)
    assert rc == 0, err
    j = json.loads(stdout)
    assert j["baseline_mm"] > 1
    from stereorig.core.io import load_calibration

    calib, _ = load_calibration(out)
    assert float(calib.T.ravel()[0]) < 0 and calib.layout_problem() == ""
    # bug: 'calibrate --swap' wrote the same file with no trace of the swap
    assert calib.options["swapped"] is True and j["reading"]["swapped"] is True
    assert j["reading"]["left_images"] == str(d) and j["files"]["1"][0].endswith("left01.jpg")
    rc, info, _ = run(capsys, "info", out)
    assert rc == 0 and "pairs_read: left and right exchanged" in info
    # the report the window's Save report writes, from the command line
    assert j["report"] == str(report) and report.read_bytes().startswith(b"%PDF")
    assert mat.read_bytes()[:6] == b"MATLAB"  # --export, in the format its suffix names


def test_swapped_observations_calibrate_to_a_swapped_rig_and_back(synthetic_calibration):
    _, obs, res = synthetic_calibration
    with pytest.raises(RigLayoutError) as e:
        run_job(calibrate(obs.swapped()))
    assert e.value.swapped and "80." in str(e.value)  # the right camera 80 mm to the left
    back = run_job(calibrate(obs.swapped().swapped()))
    assert back.calibration.baseline_mm == pytest.approx(res.calibration.baseline_mm, rel=1e-9)


def _with_T(calib, T):
    return replace(calib, T=np.asarray(T, float).reshape(3, 1), E=None, F=None)


def test_layout_problems_name_the_reason(synthetic_calibration):
    rig, _, _ = synthetic_calibration
    c = rig.true_calibration()
    assert c.layout_problem() == ""
    assert "swapped" in _with_T(c, [80, 0, 0]).layout_problem()
    assert "vertical rig" in _with_T(c, [-5, 80, 0]).layout_problem()
    assert "0.400 mm" in _with_T(c, [-0.4, 0, 0]).layout_problem()


def test_measure_and_live_depth_refuse_a_swapped_calibration(capsys, synthetic_calibration, tmp_path):
    rig, _, _ = synthetic_calibration
    bad = _with_T(rig.true_calibration(), [80, 0, 0])
    save_calibration(tmp_path / "swapped.yaml", bad, stereo_rectify(bad))
    f = rig.read()
    import cv2

    cv2.imwrite(str(tmp_path / "l.png"), f.left)
    cv2.imwrite(str(tmp_path / "r.png"), f.right)
    rc, _, err = run(
        capsys, "measure", "--calib", tmp_path / "swapped.yaml", tmp_path / "l.png", tmp_path / "r.png",
        "--roi", "300,200,40,40",
    )  # fmt: skip
    assert rc == 2 and "swapped" in err
    job = DepthJob(preset("fast"), PipelineOptions(make_cloud=False))
    job.set_calibration(bad)
    with pytest.raises(StereorigError, match="cannot measure: left and right are swapped"):
        job(f)
