"""Malformed and hostile inputs through the command line (the same readers the GUI uses): each
ends in one clear line on stderr and exit status 2 — no traceback, no hang, nothing written
outside the chosen folder. Plus property-based tests of the calibration and PFM readers."""

import signal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stereorig.cli import main
from stereorig.core.errors import StereorigError
from stereorig.core.io import load_calibration, parse_pfm

CORPUS = Path(__file__).parent / "corpus" / "files"
C, R, I, S, P = (CORPUS / d for d in ("calib", "ros", "images", "sessions", "clouds"))
GOOD_L = I / "unequal" / "left" / "0.png"
GOOD_R = I / "unequal" / "right" / "0.png"

CALIB_CASES = {
    "truncated.yaml": "not a readable|damaged|no '",
    "empty.yaml": "not a readable|no '",
    "garbage.yaml": "binary|not UTF-8|not a readable",
    "missing-T.yaml": "no 'T' entry",
    "wrong-shape.yaml": "should be 3x3|not a matrix",
    "zero-focal.yaml": "zero or negative focal length",
    "negative-focal.yaml": "zero or negative focal length",
    "principal-point-outside.yaml": "principal point",
    "not-a-rotation.yaml": "not a rotation",
    "wrong-distortion-count.yaml": "distortion coefficients",
    "absurd-distortion.yaml": "non-finite",
    "nan.yaml": "NaN",
    "inf-baseline.yaml": "NaN|infinite|not a readable|damaged",
    "alias-bomb.yaml": "aliases are not allowed",
    "truncated.xml": "not a readable|damaged|no '",
}


class Timeout(Exception):
    pass


@pytest.fixture(autouse=True)
def _no_hang():
    def boom(*_):
        raise Timeout("took more than 20 s")

    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def fails_cleanly(capsys, argv, words, tmp_path):
    before = set(CORPUS.rglob("*")) | set(Path.cwd().iterdir())
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert rc == 2, (argv, rc, out, err)
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("stereorig: error: "), err
    assert "Traceback" not in err
    import re

    assert re.search(words, lines[0]), lines[0]
    assert set(CORPUS.rglob("*")) | set(Path.cwd().iterdir()) == before  # nothing written elsewhere
    return lines[0]


@pytest.mark.parametrize("name", sorted(CALIB_CASES))
def test_broken_calibrations(capsys, tmp_path, name):
    path = C / name
    fails_cleanly(capsys, ["info", path], CALIB_CASES[name], tmp_path)
    fails_cleanly(
        capsys,
        ["measure", "--calib", path, GOOD_L, GOOD_R, "--roi", "10,10,20,20"],
        CALIB_CASES[name],
        tmp_path,
    )
    fails_cleanly(
        capsys,
        ["rectify", "--calib", path, GOOD_L, GOOD_R, "-o", tmp_path / "out"],
        CALIB_CASES[name],
        tmp_path,
    )


def test_a_50_mb_calibration_is_refused_without_reading_it(capsys, tmp_path):
    big = tmp_path / "big.yaml"
    with open(big, "wb") as f:
        f.truncate(50 * 2**20)
    fails_cleanly(capsys, ["info", big], "too large", tmp_path)


def test_image_size_not_matching_the_calibration(capsys, tmp_path):
    import cv2

    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((100, 120, 3), np.uint8))
    fails_cleanly(
        capsys,
        ["measure", "--calib", C / "good.yaml", tmp_path / "a.png", tmp_path / "a.png", "--roi", "1,1,5,5"],
        "120x100 but the calibration is for 320x240",
        tmp_path,
    )


@pytest.mark.parametrize(
    "case, words",
    [
        ("missing-projection", "no 'projection_matrix'"),
        ("mismatched-size", "same image size"),
        ("not-yaml", "not valid YAML"),
        ("alias-bomb", "aliases are not allowed"),
    ],
)
def test_broken_ros_camera_info(capsys, tmp_path, case, words):
    fails_cleanly(
        capsys,
        ["import-ros", R / case / "left.yaml", R / case / "right.yaml", "-o", tmp_path / "c.yaml"],
        words,
        tmp_path,
    )
    assert not (tmp_path / "c.yaml").exists()


def test_positive_tx_is_accepted_with_a_note(capsys, tmp_path):
    rc = main(
        [
            "import-ros",
            str(R / "positive-tx" / "left.yaml"),
            str(R / "positive-tx" / "right.yaml"),
            "-o",
            str(tmp_path / "c.yaml"),
        ]
    )
    _, err = capsys.readouterr()
    assert rc == 0 and "positive Tx" in err and (tmp_path / "c.yaml").exists()


@pytest.mark.parametrize(
    "name, words",
    [
        ("zero-bytes.png", "not a readable image"),
        ("truncated.png", "not a readable image"),
        ("truncated.jpg", "not a readable image"),
        ("text-as-image.png", "not a readable image"),
    ],
)
def test_broken_images(capsys, tmp_path, name, words):
    fails_cleanly(capsys, ["info", I / name], words, tmp_path)
    fails_cleanly(
        capsys, ["disparity", "--rectified", I / name, GOOD_R, "-o", tmp_path / "d.pfm"], words, tmp_path
    )
    assert not (tmp_path / "d.pfm").exists()


def test_16_bit_and_rgba_images_are_read(capsys, tmp_path):
    for name in ("sixteen-bit.png", "rgba.png"):
        assert (
            main(
                [
                    "disparity",
                    "--rectified",
                    str(I / name),
                    str(GOOD_R),
                    "-o",
                    str(tmp_path / f"{name}.pfm"),
                    "-q",
                ]
            )
            == 0
        )
    capsys.readouterr()


def test_image_folders_that_do_not_pair(capsys, tmp_path):
    fails_cleanly(
        capsys,
        [
            "calibrate",
            "--left",
            I / "unequal" / "left",
            "--right",
            I / "unequal" / "right",
            "--board",
            "checkerboard:9x6:30",
            "-o",
            tmp_path / "c.yaml",
        ],
        "3 left images but 2 right",
        tmp_path,
    )
    fails_cleanly(
        capsys,
        [
            "calibrate",
            "--left",
            I / "sizes" / "left",
            "--right",
            I / "sizes" / "right",
            "--board",
            "checkerboard:9x6:30",
            "-o",
            tmp_path / "c.yaml",
            "-q",
        ],
        "too few pairs.*differ in size",
        tmp_path,
    )


@pytest.mark.parametrize(
    "case, words",
    [
        ("truncated", "damaged"),
        ("outside-folder", "outside the session folder"),
        ("absolute-path", "outside the session folder"),
        ("duplicate-entries", "twice"),
        ("unknown-version", "unknown version"),
        ("corners-not-board", "do not match the board"),
        ("not-an-object", "not a session manifest"),
    ],
)
def test_broken_session_manifests(capsys, tmp_path, case, words):
    fails_cleanly(capsys, ["info", S / case], words, tmp_path)
    fails_cleanly(capsys, ["calibrate", "--session", S / case, "-o", tmp_path / "c.yaml"], words, tmp_path)


@pytest.mark.parametrize(
    "name, words",
    [
        ("ply-wrong-count.ply", "not a readable PLY"),
        ("ply-negative-count.ply", "not a readable PLY"),
        ("ply-garbage-header.ply", "not a readable PLY"),
        ("pfm-negative-size.pfm", "bad header|implausible"),
        ("pfm-short.pfm", "short"),
        ("pfm-zero-scale.pfm", "implausible"),
        ("pfm-huge.pfm", "short|implausible"),
        ("pcd-short.pcd", "short"),
        ("pcd-no-data.pcd", "no DATA"),
    ],
)
def test_broken_clouds_and_pfm(capsys, tmp_path, name, words):
    fails_cleanly(capsys, ["info", P / name], words, tmp_path)


def test_corpus_size():
    files = [p for p in CORPUS.rglob("*") if p.is_file()]
    assert len(files) >= 55  # docs/robustness.md states the corpus size


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=2048))
def test_pfm_reader_never_fails_unexpectedly(data):
    try:
        a = parse_pfm(data)
    except StereorigError:
        return
    assert a.dtype == np.float32 and a.ndim in (2, 3)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_calibration_reader_never_fails_unexpectedly(tmp_path_factory, data):
    good = (C / "good.yaml").read_bytes()
    kind = data.draw(st.sampled_from(["mutate", "truncate", "random"]))
    if kind == "random":
        blob = data.draw(st.binary(max_size=4096))
    elif kind == "truncate":
        blob = good[: data.draw(st.integers(0, len(good)))]
    else:
        blob = bytearray(good)
        for _ in range(data.draw(st.integers(1, 8))):
            i = data.draw(st.integers(0, len(blob) - 1))
            blob[i] = data.draw(st.sampled_from(list(b"0123456789.-eE[],: \nxN")))
        blob = bytes(blob)
    d = tmp_path_factory.mktemp("h")
    p = d / "c.yaml"
    p.write_bytes(blob)
    try:
        calib, geom = load_calibration(p)
    except StereorigError:
        return
    assert np.all(np.isfinite(calib.left.K)) and calib.left.fx > 0 and np.all(np.isfinite(geom.Q))


@pytest.mark.slow
def test_soak_scaled_down():
    """The live pipeline with the cloud for 1,200 frames (the full 20,000: `stereorig soak`)."""
    from stereorig.core.soak import run_soak

    signal.alarm(120)
    r = run_soak(frames=1200, sample_every=200, width=320, height=240)
    # issue 7: memory growth <= 5 % after warm-up (measured +0.1 % over 3,000 frames)
    assert r["memory_growth_pct"] <= 5.0, r["samples"]
    assert r["fps_min"] > 0.3 * r["fps_median"]
    assert len(r["samples"]) == 6
