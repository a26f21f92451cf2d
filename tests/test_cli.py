"""The command line: the contract of issue 2, through main() and through the installed entry point."""

import json
import shutil
import subprocess

import cv2
import numpy as np
import pytest

from stereorig.cli import main
from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.io import load_calibration, read_pfm


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def run_json(capsys, *argv):
    rc, out, err = run(capsys, *argv, "--json")
    assert rc == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 1, out  # exactly one JSON object on stdout
    return json.loads(lines[0])


@pytest.fixture(scope="module")
def synthetic_pairs(tmp_path_factory):
    """Board pairs from the synthetic rig on disk, and a scene pair with a target."""
    d = tmp_path_factory.mktemp("pairs")
    rig = SyntheticRig(board="checkerboard:9x6:30", board_period=1, seed=8)
    (d / "L").mkdir()
    (d / "R").mkdir()
    for i in range(24):
        f = rig.read()
        cv2.imwrite(str(d / "L" / f"l{i:02d}.png"), f.left)
        cv2.imwrite(str(d / "R" / f"r{i:02d}.png"), f.right)
    scene = SyntheticRig(seed=8)
    scene.set_target(2400.0)
    f = scene.read()
    cv2.imwrite(str(d / "sceneL.png"), f.left)
    cv2.imwrite(str(d / "sceneR.png"), f.right)
    return d, scene


@pytest.fixture(scope="module")
def calib_file(synthetic_pairs, tmp_path_factory):
    d, _ = synthetic_pairs
    out = tmp_path_factory.mktemp("cal") / "calib.yaml"
    assert (
        main(
            [
                "calibrate",
                "--left",
                str(d / "L"),
                "--right",
                str(d / "R"),
                "--board",
                "checkerboard:9x6:30",
                "-o",
                str(out),
                "-q",
                "--ros-dir",
                str(out.parent / "ros"),
            ]
        )
        == 0
    )
    return out


@pytest.mark.slow
def test_calibrate_json(capsys, synthetic_pairs, tmp_path):
    d, scene = synthetic_pairs
    j = run_json(
        capsys,
        "calibrate",
        "--left",
        f"{d / 'L'}/*.png",
        "--right",
        f"{d / 'R'}/*.png",
        "--board",
        "checkerboard:9x6:30",
        "-o",
        tmp_path / "c.yaml",
        "-q",
    )
    for k in ("rms", "pairs_used", "pairs_rejected", "baseline_mm", "epipolar_error_px", "left", "right"):
        assert k in j
    assert set(j["left"]) == {"fx", "fy", "cx", "cy"}
    assert j["baseline_mm"] == pytest.approx(80.0, rel=1e-3)
    assert j["left"]["fx"] == pytest.approx(scene.left_intr.fx, rel=5e-4)
    assert len(j["pairs_used"]) + len(j["pairs_rejected"]) == 24
    # the synthetic rig's 24 poses cover 48 % of the size range: "usable", as Capture would say
    assert j["verdict"]["grade"] == "usable" and any(
        "pairs used (good)" in r for r in j["verdict"]["reasons"]
    )
    assert any(r.startswith("coverage: least covered is size") for r in j["verdict"]["reasons"])
    # the board's bow is solved with the cameras (a flat render: within 0.01 mm), --flat-board holds it
    assert len(j["board_warp_mm"]) == 2 and max(map(abs, j["board_warp_mm"])) < 0.01
    assert len(j["board_warp_std_mm"]) == 2 and len(j["depth_sigma_map"]["sigma_pct"]) > 0
    flat = run_json(
        capsys, "calibrate", "--left", f"{d / 'L'}/*.png", "--right", f"{d / 'R'}/*.png", "--board",
        "checkerboard:9x6:30", "-o", tmp_path / "flat.yaml", "-q", "--flat-board", "--no-cross-validation",
    )  # fmt: skip
    assert flat["board_warp_mm"] is None and flat["board_warp_std_mm"] is None
    fs = cv2.FileStorage(str(tmp_path / "c.yaml"), cv2.FILE_STORAGE_READ)
    assert fs.getNode("Q").mat().shape == (4, 4)
    # the verdict the Calibrate step gives, in words: 4 pairs are too few ("redo"), and why
    few = tmp_path / "few"
    for side in ("L", "R"):
        (few / side).mkdir(parents=True)
        for f in sorted((d / side).glob("*.png"))[:4]:
            (few / side / f.name).write_bytes(f.read_bytes())
    rc, out, _ = run(
        capsys, "calibrate", "--left", few / "L", "--right", few / "R", "--board", "checkerboard:9x6:30",
        "-o", tmp_path / "few.yaml", "-q", "--no-cross-validation",
    )  # fmt: skip
    assert rc == 0 and "verdict: redo (4 pairs used (too few; good from 15)" in out, out


@pytest.mark.slow
def test_calibrate_user_errors(capsys, synthetic_pairs, tmp_path):
    d, _ = synthetic_pairs
    rc, out, err = run(
        capsys,
        "calibrate",
        "--left",
        d / "L",
        "--right",
        tmp_path,
        "--board",
        "checkerboard:9x6:30",
        "-o",
        tmp_path / "c.yaml",
    )
    assert rc == 2 and out == "" and err.count("\n") == 1 and "no images found" in err
    rc, _, err = run(
        capsys,
        "calibrate",
        "--left",
        d / "L",
        "--right",
        d / "R",
        "--board",
        "checkerboard:7x5:30",
        "-o",
        tmp_path / "c.yaml",
        "-q",
    )
    assert rc == 2 and "too few pairs" in err and "Traceback" not in err
    assert not (tmp_path / "c.yaml").exists()
    rc, _, err = run(
        capsys, "calibrate", "--left", d / "L", "--right", d / "R", "--board", "chess", "-o", "x.yaml"
    )
    assert rc == 2 and "cannot read the board" in err


@pytest.mark.slow
def test_rectify(capsys, synthetic_pairs, calib_file, tmp_path):
    d, _ = synthetic_pairs
    j = run_json(
        capsys,
        "rectify",
        "--calib",
        calib_file,
        d / "sceneL.png",
        d / "sceneR.png",
        "-o",
        tmp_path,
        "--lines",
        "--side-by-side",
    )
    assert len(j["written"]) == 3
    img = cv2.imread(j["written"][0])
    assert img.shape == (480, 640, 3)


def _disparity(capsys, synthetic_pairs, calib_file, tmp_path, *extra):
    """`stereorig disparity` on the synthetic scene pair, disparity to tmp_path/d.pfm."""
    d, _ = synthetic_pairs
    args = ("disparity", "--calib", calib_file, d / "sceneL.png", d / "sceneR.png", "-o", tmp_path / "d.pfm")
    return run_json(capsys, *args, *extra)


def test_disparity_with_calibration_and_outputs(capsys, synthetic_pairs, calib_file, tmp_path):
    j = _disparity(
        capsys,
        synthetic_pairs,
        calib_file,
        tmp_path,
        "--colour",
        tmp_path / "d.png",
        "--depth",
        tmp_path / "z.png",
        "--ply",
        tmp_path / "c.ply",
        "--pcd",
        tmp_path / "c.pcd",
        "--preset",
        "fast",
        "--num-disparities",
        "64",
    )
    disp = read_pfm(tmp_path / "d.pfm")
    assert disp.shape == (480, 640)  # rectified left frame, left image size
    assert j["points"] > 10000
    z = cv2.imread(str(tmp_path / "z.png"), cv2.IMREAD_UNCHANGED)
    assert z.dtype == np.uint16 and np.median(z[z > 0]) > 1000
    from plyfile import PlyData

    assert PlyData.read(str(tmp_path / "c.ply"))["vertex"].count == j["points"]
    colour = cv2.imread(str(tmp_path / "d.png"))
    assert colour.shape == (480, 640, 3) and np.ptp(colour[..., 0].astype(int) - colour[..., 2]) > 50


def test_disparity_grey_colour_map(capsys, synthetic_pairs, calib_file, tmp_path):
    _disparity(
        capsys,
        synthetic_pairs,
        calib_file,
        tmp_path,
        "--colour",
        tmp_path / "g.png",
        "--colour-map",
        "grey",
    )
    g = cv2.imread(str(tmp_path / "g.png")).astype(int)
    assert np.all(g[..., 0] == g[..., 1]) and np.all(g[..., 1] == g[..., 2])  # grey
    disp = read_pfm(tmp_path / "d.pfm")
    ok = np.isfinite(disp) & (disp > 0)
    assert np.all(g[..., 0][~np.isfinite(disp)] == 0)  # invalid is black
    # brightness grows with disparity (near is bright)
    assert np.corrcoef(disp[ok], g[..., 0][ok])[0, 1] > 0.95
    with pytest.raises(SystemExit) as e:  # argparse: unknown choice, exit status 2
        main(
            [
                "disparity",
                "--calib",
                str(calib_file),
                "a.png",
                "b.png",
                "-o",
                "x.pfm",
                "--colour-map",
                "rainbow",
            ]
        )
    assert e.value.code == 2
    assert "invalid choice: 'rainbow'" in capsys.readouterr().err


def test_disparity_on_middlebury_rectified(capsys, shared, tmp_path):
    d = shared / "middlebury2014-quarter" / "Adirondack"
    j = run_json(
        capsys,
        "disparity",
        "--rectified",
        "--middlebury",
        d / "calib.txt",
        d / "im0.png",
        d / "im1.png",
        "-o",
        tmp_path / "d.pfm",
        "--ply",
        tmp_path / "c.ply",
        "--max-depth",
        "10",
    )
    assert j["matcher"]["num_disparities"] == 80
    assert read_pfm(tmp_path / "d.pfm").shape == cv2.imread(str(d / "im0.png")).shape[:2]


def test_measure_roi_in_raw_pixels(capsys, synthetic_pairs, calib_file):
    d, scene = synthetic_pairs
    x, y, w, h = scene.target_roi()
    j = run_json(
        capsys,
        "measure",
        "--calib",
        calib_file,
        d / "sceneL.png",
        d / "sceneR.png",
        "--roi",
        f"{x},{y},{w},{h}",
    )
    assert set(j) >= {"distance_m", "depth_m", "valid_fraction", "uncertainty_m"}
    assert j["depth_m"] == pytest.approx(2.4, rel=0.005)
    assert j["distance_m"] > j["depth_m"] and j["valid_fraction"] > 0.8 and 0 < j["uncertainty_m"] < 0.02
    rc, _, err = run(
        capsys,
        "measure",
        "--calib",
        calib_file,
        d / "sceneL.png",
        d / "sceneR.png",
        "--roi",
        "600,400,100,100",
    )
    assert rc == 2 and "not inside" in err


def test_quality_of_the_target_box(capsys, synthetic_pairs, calib_file):
    d, scene = synthetic_pairs
    x, y, w, h = scene.target_roi()
    pair = (d / "sceneL.png", d / "sceneR.png")
    j = run_json(
        capsys, "quality", "--calib", calib_file, *pair, "--roi", f"{x},{y},{w},{h}", "--distance", "2.4"
    )
    assert set(j) >= {
        "fill_rate_pct",
        "z_accuracy_pct",
        "plane_fit_rms_mm",
        "plane_fit_rms_pct",
        "subpixel_rms_px",
    }
    assert j["fill_rate_pct"] > 90 and abs(j["z_accuracy_pct"]) < 2 and 0 < j["subpixel_rms_px"] < 0.5
    j = run_json(capsys, "quality", "--calib", calib_file, *pair, "--roi", f"{x},{y},{w},{h}")
    assert "z_accuracy_pct" not in j
    # a box on the black border of the rectified view has no disparity: one line, exit 2, no NaN
    rc, out, err = run(capsys, "quality", "--calib", calib_file, *pair, "--roi", "0,0,6,6")
    assert rc == 2 and "pixels in the box have a disparity" in err and not out
    rc, _, err = run(capsys, "quality", "--calib", calib_file, *pair, "--roi", "1,1,5,5", "--distance", "-1")
    assert rc == 2 and "--distance" in err
    # a box measure refuses gets the same reason here, not figures (exit 0 with a fill rate and a
    # Z accuracy of +32 % for a box beyond the search range, on a real pair, before)
    roi = f"{x},{y},{w},{h}"
    rc, out, err = run(
        capsys, "quality", "--calib", calib_file, *pair, "--roi", roi, "--num-disparities", "16"
    )
    assert rc == 2 and "no depth quality for that box" in err and "search range" in err and not out, err
    rc, _, err2 = run(
        capsys, "measure", "--calib", calib_file, *pair, "--roi", roi, "--num-disparities", "16"
    )
    assert rc == 2 and err2.split("box: ", 1)[1] == err.split("box: ", 1)[1]
    for cmd in ("quality", "measure"):  # the same image twice: said so, before any matching
        rc, out, err = run(capsys, cmd, "--calib", calib_file, pair[0], pair[0], "--roi", roi)
        assert rc == 2 and "same images" in err and not out, err


def test_calibrate_with_a_board_spec_one_column_short_says_so(capsys, shared, tmp_path):
    d = shared / "opencv-stereo-calib"
    rc, out, err = run(
        capsys,
        "calibrate",
        "--left",
        str(d / "left*.jpg"),
        "--right",
        str(d / "right*.jpg"),
        "--board",
        "checkerboard:8x6:25",
        "-o",
        tmp_path / "c.yaml",
        "-q",
    )
    # before: "calibrated from 12 of 13 pairs", an epipolar error of 3 px, exit 0
    assert rc == 2 and "more inner corners than 8x6" in err and not (tmp_path / "c.yaml").exists(), err


def test_a_mistyped_option_gets_one_line_and_every_option_says_what_it_is(capsys):
    from stereorig.cli import build_parser

    with pytest.raises(SystemExit) as e:
        main(["measure", "--calib", "c.yaml", "l.png", "r.png", "--roi", "1,2"])
    _, err = capsys.readouterr()
    # before: the whole usage block, then the error
    assert e.value.code == 2 and err.count("\n") == 1 and "X,Y,W,H" in err and "measure --help" in err
    ap = build_parser()
    sub = next(a for a in ap._actions if a.dest == "command")
    missing = [
        f"{name} {a.option_strings or a.dest}"
        for name, p in sub.choices.items()
        for a in p._actions
        if not a.help and a.dest != "help"
    ]
    assert missing == [] and all(p.description for p in sub.choices.values()), missing


def test_info_reads_as_figures_a_person_measured(capsys, calib_file):
    import re

    rc, out, _ = run(capsys, "info", calib_file)
    assert rc == 0 and "rms: " in out
    # 6 significant digits at most ("rms: 0.06862943520991034" before); the JSON keeps them all
    for num in re.findall(r"\d+\.\d+", out):
        assert len(num.replace(".", "").lstrip("0")) <= 6, (num, out)
    j = run_json(capsys, "info", calib_file)
    assert f"rms: {j['rms']:.6g}" in out


def test_measure_refuses_wrong_image_size(capsys, calib_file, tmp_path):
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((100, 100, 3), np.uint8))
    rc, _, err = run(
        capsys, "measure", "--calib", calib_file, tmp_path / "a.png", tmp_path / "a.png", "--roi", "1,1,5,5"
    )
    assert rc == 2 and "100x100 but the calibration is for 640x480" in err


def test_board(capsys, tmp_path):
    j = run_json(capsys, "board", "checkerboard:9x6:20", "-o", tmp_path / "b.svg")
    assert (tmp_path / "b.svg").exists() and j["size_mm"] == [200, 140]
    rc, _, err = run(capsys, "board", "checkerboard:9x6:20", "-o", tmp_path / "b.png", "--dpi", "5")
    assert rc == 2 and "DPI" in err


@pytest.mark.slow
def test_capture_then_calibrate_the_session(capsys, tmp_path):
    j = run_json(
        capsys,
        "capture",
        "--source",
        # a pose held 0.67 s, a shot every 0.4 s: with a pose every 0.2 s, a shot right after the
        # board jumped is (rightly) rejected as moving, and with the CPU loaded 4 of 6 runs kept
        # fewer than 8 in the 32 shots allowed; like this 3-7 of 32 were rejected
        "synthetic:board=checkerboard;9x6;30,period=20,paced=1,seed=9",
        "--count",
        "8",
        "--interval",
        "0.4",
        "-o",
        tmp_path / "s",
        "-q",
    )
    assert j["kept"] == 8 and set(j["coverage"]) == {"x", "y", "size", "skew"}
    assert len(list((tmp_path / "s" / "left").glob("*.png"))) == 8
    k = run_json(
        capsys,
        "calibrate",
        "--left",
        tmp_path / "s" / "left",
        "--right",
        tmp_path / "s" / "right",
        "--board",
        "checkerboard:9x6:30",
        "-o",
        tmp_path / "c.yaml",
        "-q",
    )
    assert k["rms"] < 0.2


def test_capture_bad_source(capsys, tmp_path):
    rc, _, err = run(capsys, "capture", "--source", "usb:7,8", "--count", "2", "-o", tmp_path / "s")
    assert rc == 2 and "could not be opened" in err and "0 pair(s) kept" in err


def test_bench_json(capsys):
    j = run_json(capsys, "bench", "--frames", "15", "--size", "320x240", "--num-disparities", "32")
    assert set(j) >= {"fps", "matcher_only_fps", "stages_ms", "size", "num_disparities", "frames"}
    assert j["size"] == "320x240" and j["num_disparities"] == 32 and j["frames"] == 15
    assert set(j["stages_ms"]) == {"grab", "rectify", "match", "filter", "reconstruct", "colourise"}
    assert j["fps"] > 0 and j["matcher_only_fps"] > 0
    assert j["workers"] >= 2  # the Depth step's frame-parallel design by default


@pytest.mark.parametrize("workers", [1, 3])
def test_bench_processes_every_frame_once_and_restores_opencv_threads(workers):
    from stereorig.core.bench import run_bench
    from stereorig.core.depth.matching import preset

    seen = []

    class Counting(SyntheticRig):
        def read(self):
            f = super().read()
            seen.append(f.index)
            return f

    rig = Counting(width=320, height=240, paced=False)
    before = cv2.getNumThreads()
    r = run_bench(
        rig, rig.true_calibration(), preset("fast", num_disparities=32), frames=12, warmup=2, workers=workers
    )
    assert r["workers"] == workers and r["frames"] == 12
    assert len(seen) == 14 and seen == sorted(seen)  # 2 warm-up + 12 measured, grabbed in order
    assert cv2.getNumThreads() == before
    assert r["fps"] > 0 and 0 < r["ratio"] < 2


def test_bench_builds_the_cloud_for_every_third_frame_as_the_depth_step(monkeypatch):
    from stereorig.core.bench import run_bench
    from stereorig.core.depth import pipeline
    from stereorig.core.depth.matching import preset

    built = []
    real = pipeline.make_cloud
    monkeypatch.setattr(pipeline, "make_cloud", lambda *a, **k: built.append(1) or real(*a, **k))
    rig = SyntheticRig(width=320, height=240, paced=False)
    params = preset("fast", num_disparities=32)
    r = run_bench(rig, rig.true_calibration(), params, frames=12, warmup=2, workers=2)
    assert r["cloud_every"] == 3 and len(built) == 2 + 4  # the warm-up frames, then frames 0, 3, 6, 9
    built.clear()
    run_bench(rig, rig.true_calibration(), params, frames=12, warmup=2, workers=1, cloud_every=1)
    assert len(built) == 14


def test_bench_refuses_zero_workers(capsys):
    assert main(["bench", "--workers", "0", "--frames", "2"]) == 2
    assert "at least 1" in capsys.readouterr().err


@pytest.mark.slow
def test_rangecheck_csv(capsys, tmp_path):
    j = run_json(capsys, "rangecheck", "--frames", "1", "--csv", tmp_path / "r.csv", "-q")
    assert j["rows"] and j["max_rel_error_pct"] <= 0.5
    lines = (tmp_path / "r.csv").read_text().splitlines()
    assert lines[0].startswith("real_m,measured_m") and len(lines) == 17


def test_loaded_calibration_round_trips(calib_file):
    c, g = load_calibration(calib_file)
    assert c.image_size == (640, 480) and g.baseline_mm == pytest.approx(80, rel=1e-3)


def test_entry_point_installed():
    exe = shutil.which("stereorig")
    if exe is None:
        pytest.skip("stereorig entry point not on PATH")
    r = subprocess.run([exe, "--help"], capture_output=True, text=True)
    assert r.returncode == 0
    for cmd in ("calibrate", "rectify", "disparity", "measure", "board", "capture", "bench"):
        assert cmd in r.stdout
    r = subprocess.run(
        [exe, "measure", "--calib", "nope.yaml", "a", "b", "--roi", "1,2,3,4"], capture_output=True, text=True
    )
    assert (
        r.returncode == 2
        and r.stdout == ""
        and r.stderr.strip() == "stereorig: error: no calibration file at nope.yaml"
    )


def test_capture_on_the_synthetic_rig_shows_the_board(capsys, tmp_path):
    """'stereorig capture --source synthetic' (the spec as README writes it) rendered no board:
    every shot was rejected "board found in neither view (is it 9x6?…)" until exit 1."""
    argv = ["capture", "--source", "synthetic", "--count", "2", "--interval", "0.4", "--json", "-q"]
    main(argv + ["-o", str(tmp_path / "s")])
    j = json.loads(capsys.readouterr().out)
    # the board is there: kept pairs, none rejected for a board in neither view (with a core
    # busy, a shot may still fall on the board's jump to its next pose and be refused as moving)
    assert j["kept"] >= 1 and not [r for r in j["rejected"] if "neither view" in r], j["rejected"]


def test_capture_that_never_sees_a_board_says_so_once(capsys, tmp_path, monkeypatch):
    """A capture that saw no board blamed the board's size on every shot for 3 minutes."""
    from stereorig.core.rig import Rig

    # a camera looking at a scene with no board in it: the synthetic rig, its board never shown
    monkeypatch.setattr(Rig, "show_synthetic_board", lambda self, *a, **k: None)
    argv = ["capture", "--source", "synthetic:width=320,height=240", "--count", "2", "--interval", "0.05"]
    rc = main(argv + ["-o", str(tmp_path / "s")])
    _, err = capsys.readouterr()
    assert rc != 0
    assert err.count("no board seen in 5 shots in a row") == 1 and "in view of both cameras" in err
    assert err.count("board found in neither view") <= 4  # the first shots, then the one sentence


# -- the first-time technician's review: one pair numbering, readable numbers -------------------
@pytest.fixture(scope="module")
def eight_pairs(synthetic_pairs, tmp_path_factory):
    """The first 8 synthetic board pairs: enough for a quick solve."""
    d, _ = synthetic_pairs
    few = tmp_path_factory.mktemp("eight")
    for side in ("L", "R"):
        (few / side).mkdir()
        for f in sorted((d / side).glob("*.png"))[:8]:
            (few / side / f.name).write_bytes(f.read_bytes())
    return few


def test_exclude_takes_the_pair_numbers_the_window_shows(capsys, eight_pairs, tmp_path):
    """The window numbers pairs from 1 (the chart, the thumbnails); --exclude took 0-based numbers,
    so "--exclude 8" (the worst bar in the chart) left out the wrong pair."""
    d = eight_pairs
    argv = ["calibrate", "--left", d / "L", "--right", d / "R", "--board", "checkerboard:9x6:30"]
    argv += ["--no-cross-validation", "-o", tmp_path / "c.yaml"]
    rc, out, err = run(capsys, *argv, "--exclude", "1", "8", "--json")
    assert rc == 0, err
    j = json.loads(out)
    # the first and the last file left out; pair 7 (l06.png) is rejected: the board touches the edge
    assert sorted(j["pairs_used"]) == [2, 3, 4, 5, 6]
    assert "pair 1 (l00.png, r00.png)" in err and "pair 8 (l07.png, r07.png)" in err
    assert "pair 0 " not in err
    # a number no pair has: one sentence, exit 2, nothing written (it was ignored: "13 pairs used")
    rc, out, err = run(capsys, *argv[:-1], tmp_path / "none.yaml", "--exclude", "9", "-q")
    assert rc == 2 and out == "" and not (tmp_path / "none.yaml").exists()
    assert err.strip() == "stereorig: error: --exclude 9: there is no such pair (the pairs are numbered 1-8)"
    rc, _, err = run(capsys, *argv, "--exclude", "0", "-q")
    assert rc == 2 and "--exclude 0: there is no such pair" in err


def test_calibrate_says_the_baseline_in_mm_only(capsys, eight_pairs, tmp_path):
    """ "baseline 83.148 (units of the square size, mm)" said two units at once."""
    d = eight_pairs
    argv = ["calibrate", "--left", d / "L", "--right", d / "R", "--board", "checkerboard:9x6:30"]
    rc, out, err = run(capsys, *argv, "--no-cross-validation", "-q", "-o", tmp_path / "c.yaml")
    assert rc == 0, err
    line = next(t for t in out.splitlines() if t.startswith("baseline"))
    # measured: "baseline 80.000 mm" (the synthetic rig's 80 mm)
    assert line.endswith(" mm") and "square" not in line
    assert float(line.split()[1]) == pytest.approx(80.0, rel=2e-3)


def test_diff_of_a_file_with_itself_says_only_that(capsys, calib_file):
    """It printed "depth at 1 m: 3.71e-11 % median …" (float noise) on four lines first."""
    rc, out, _ = run(capsys, "diff", calib_file, calib_file)
    assert rc == 0 and "e-1" not in out and "depth at" not in out
    assert out.strip().splitlines()[-1] == "verdict: the same calibration: no parameter differs"
    assert len(out.strip().splitlines()) == 2  # the heading and the verdict


def test_disparity_text_is_for_a_person(capsys, synthetic_pairs, calib_file, tmp_path):
    """ "valid_fraction: 0.3704557291666667", "search_range_auto: False": raw Python values."""
    d, _ = synthetic_pairs
    args = ("disparity", "--calib", calib_file, d / "sceneL.png", d / "sceneR.png", "-o", tmp_path / "d.pfm")
    rc, out, err = run(capsys, *args, "-q")
    assert rc == 0, err
    j = run_json(capsys, *args, "-q")
    lines = out.strip().splitlines()
    assert lines[0] == f"written {tmp_path / 'd.pfm'} (disparity, 640x480 px)"
    assert lines[1] == f"valid: {100 * j['valid_fraction']:.0f} % of pixels"  # the raw value stays in --json
    lo, hi = j["search_range"]
    assert lines[2] == f"search range {lo}–{hi} px (automatic)" and j["search_range_auto"] is True
    assert lines[3].startswith("beyond the range searched: ")
    assert "_" not in out.replace(str(tmp_path), "") and "True" not in out and "False" not in out


def test_info_says_what_identifies_a_calibration(capsys, calib_file):
    """info omitted the board, the pairs, when it was made and the bow."""
    rc, out, _ = run(capsys, "info", calib_file)
    assert rc == 0
    said = dict(line.split(": ", 1) for line in out.strip().splitlines())
    assert said["board"] == "checkerboard:9x6:30" and said["pairs"] == "20"  # measured: 20 of the 24 used
    assert said["created"].startswith("20") and said["board_bow"].endswith("flat enough, below 0.3 mm")
    # two folders (L/ and R/): each camera's said; one folder holding both: said once
    assert said["pairs_read"].startswith("left camera: ") and "; right camera: " in said["pairs_read"]
    from types import SimpleNamespace

    from stereorig.core.describe import _pairs_read

    one = SimpleNamespace(options={"left_images": "shots", "right_images": "shots", "swapped": False})
    assert _pairs_read(one, "left camera: shots; right camera: shots") == "one folder: shots (both cameras)"
