"""MATLAB's stereoParameters, both ways (issue 12, part 9): a struct laid out as MATLAB's
toStruct(stereoParams) documents it, transposed and 1-based, read into OpenCV's conventions."""

import json

import numpy as np
import pytest

pytest.importorskip("scipy")
import scipy.io  # noqa: E402

from stereorig.cli import main  # noqa: E402
from stereorig.core.errors import FormatError  # noqa: E402
from stereorig.core.io import load_calibration, load_matlab, save_matlab  # noqa: E402
from stereorig.core.rectification import stereo_rectify  # noqa: E402


def _matlab_struct():
    """As MATLAB writes it: IntrinsicMatrix = K' with a 1-based principal point, ImageSize
    [rows cols], RotationOfCamera2 = R', TranslationOfCamera2 a row, in mm."""
    K1 = np.array([[600.0, 0, 321.0], [0, 602.0, 241.5], [0, 0, 1]])  # MATLAB's cx, cy (1-based)
    K2 = np.array([[598.0, 0, 318.0], [0, 601.0, 245.0], [0, 0, 1]])
    a = np.radians(1.0)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])  # OpenCV's R
    cam = lambda K, k: {  # noqa: E731
        "IntrinsicMatrix": K.T,
        "RadialDistortion": np.array(k),
        "TangentialDistortion": np.array([0.001, -0.002]),
        "ImageSize": np.array([480.0, 640.0]),
        "WorldUnits": "mm",
    }
    s = {
        "CameraParameters1": cam(K1, [-0.1, 0.05]),
        "CameraParameters2": cam(K2, [-0.11, 0.04, 0.01]),
        "RotationOfCamera2": R.T,
        "TranslationOfCamera2": np.array([[-79.5, 0.4, 1.2]]),
        "WorldUnits": "mm",
    }
    return s, R


def test_a_matlab_struct_reads_into_opencv_conventions(tmp_path):
    s, R = _matlab_struct()
    scipy.io.savemat(tmp_path / "stereo.mat", {"s": s})
    c = load_matlab(tmp_path / "stereo.mat")
    assert c.image_size == (640, 480)
    assert (c.left.fx, c.left.fy, c.left.cx, c.left.cy) == pytest.approx((600, 602, 320, 240.5))
    assert c.right.cx == pytest.approx(317) and c.right.cy == pytest.approx(244)
    assert np.allclose(c.left.D.ravel(), [-0.1, 0.05, 0.001, -0.002, 0.0])
    assert np.allclose(c.right.D.ravel(), [-0.11, 0.04, 0.001, -0.002, 0.01])
    assert np.allclose(c.R, R) and np.allclose(c.T.ravel(), [-79.5, 0.4, 1.2])
    assert c.layout_problem() == "" and c.baseline_mm == pytest.approx(79.51, abs=0.01)


def test_round_trip_through_matlab_keeps_the_calibration(tmp_path, synthetic_calibration, capsys):
    _, _, res = synthetic_calibration
    c = res.calibration
    save_matlab(tmp_path / "out.mat", c)
    raw = scipy.io.loadmat(tmp_path / "out.mat", simplify_cells=True)["stereoParams"]
    assert np.allclose(
        raw["CameraParameters1"]["IntrinsicMatrix"], (c.left.K + [[0, 0, 1], [0, 0, 1], [0, 0, 0]]).T
    )
    assert np.allclose(raw["RotationOfCamera2"], np.asarray(c.R).T)
    back = load_matlab(tmp_path / "out.mat")
    for a, b in ((back.left, c.left), (back.right, c.right)):
        assert np.allclose(a.K, b.K) and np.allclose(a.D.ravel()[:5], b.D.ravel()[:5]) and a.size == b.size
    assert np.allclose(back.R, c.R) and np.allclose(back.T, c.T)
    # MATLAB's fundamental matrix relates its 1-based pixels as OpenCV's relates 0-based ones
    pl, pr = res.used_pairs()[0].left[:5], res.used_pairs()[0].right[:5]
    F, Fcv = raw["FundamentalMatrix"], c.with_essential().F
    err_m = [np.r_[q + 1, 1] @ F @ np.r_[p + 1, 1] for p, q in zip(pl, pr)]
    err_cv = [np.r_[q, 1] @ Fcv @ np.r_[p, 1] for p, q in zip(pl, pr)]
    assert np.allclose(err_m, err_cv, rtol=1e-9, atol=1e-12)
    # the command line, both ways
    assert main(["import-matlab", str(tmp_path / "out.mat"), "-o", str(tmp_path / "c.yaml"), "--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["baseline_mm"] == pytest.approx(c.baseline_mm) and j["size"] == list(c.image_size)
    loaded, _ = load_calibration(tmp_path / "c.yaml")
    assert np.allclose(loaded.left.K, c.left.K)


@pytest.mark.parametrize(
    "content, words",
    [(b"not a mat file", "not a readable MATLAB"), (None, "neither a stereoParameters struct")],
)
def test_damaged_or_foreign_mat_files_say_so(tmp_path, content, words, capsys):
    p = tmp_path / "x.mat"
    if content is None:
        scipy.io.savemat(p, {"a": np.eye(3)})
    else:
        p.write_bytes(content)
    with pytest.raises(FormatError, match=words):
        load_matlab(p)
    assert main(["import-matlab", str(p), "-o", str(tmp_path / "c.yaml")]) == 2
    assert not (tmp_path / "c.yaml").exists()


def test_rational_models_are_refused_for_matlab(tmp_path, synthetic_calibration):
    from dataclasses import replace

    _, _, res = synthetic_calibration
    c = res.calibration
    rational = replace(c, left=replace(c.left, D=np.array([[0.1, 0.01, 0, 0, 0, 0.2, 0, 0]])))
    with pytest.raises(FormatError, match="no rational distortion"):
        save_matlab(tmp_path / "r.mat", rational)
    assert stereo_rectify(c) is not None


# -- the fields written out by hand (issue 25 §3) ----------------------------------------------
def _hand_fields(raw: dict, transpose_r: bool = False, with_e: bool = True, with_f: bool = True) -> dict:
    """What a MATLAB script saves field by field from a stereoParameters (the layout of public
    stereoParams.mat files): the camera matrices as MATLAB's IntrinsicMatrix (Kᵀ, 1-based),
    RadialDistortion1/2, TangentialDistortion1/2, R = RotationOfCamera2 (or its transpose when
    the script transposed it), T = TranslationOfCamera2, E, F."""
    c1, c2 = raw["CameraParameters1"], raw["CameraParameters2"]
    d = {
        "cameraMatrix1": c1["IntrinsicMatrix"],
        "cameraMatrix2": c2["IntrinsicMatrix"],
        "RadialDistortion1": c1["RadialDistortion"],
        "RadialDistortion2": c2["RadialDistortion"],
        "TangentialDistortion1": c1["TangentialDistortion"],
        "TangentialDistortion2": c2["TangentialDistortion"],
        "R": raw["RotationOfCamera2"].T if transpose_r else raw["RotationOfCamera2"],
        "T": raw["TranslationOfCamera2"],
        "ImageSize": c1["ImageSize"],
    }
    if with_e:
        d["E"] = raw["EssentialMatrix"]
    if with_f:
        d["F"] = raw["FundamentalMatrix"]
    return d


def _known():
    """A calibration whose R is far from its transpose (2° toe-in, 1° roll, 0.5° pitch), so the
    two ways of reading R differ by ~4.6° and E must tell them apart."""
    import cv2

    from stereorig.core.model import CameraIntrinsics, StereoCalibration

    K1 = np.array([[612.0, 0, 318.4], [0, 611.0, 243.7], [0, 0, 1]])
    K2 = np.array([[605.0, 0, 325.1], [0, 606.5, 236.2], [0, 0, 1]])
    R, _ = cv2.Rodrigues(np.radians([0.5, 2.0, 1.0]).reshape(3, 1))
    left = CameraIntrinsics(K1, np.array([[-0.12, 0.05, 0.001, -0.0015, 0.01]]), (640, 480))
    right = CameraIntrinsics(K2, np.array([[-0.1, 0.03, -0.002, 0.001, 0.0]]), (640, 480))
    return StereoCalibration(left, right, R, np.array([[-79.5], [0.4], [1.2]]), board="test")


def _same(a, b):
    for x, y in ((a.left, b.left), (a.right, b.right)):
        assert np.allclose(x.K, y.K, atol=1e-9) and np.allclose(x.D.ravel()[:5], y.D.ravel()[:5])
        assert x.size == y.size
    assert np.allclose(a.R, b.R, atol=1e-12) and np.allclose(a.T, b.T, atol=1e-9)


@pytest.mark.parametrize(
    "transpose_r, with_e, with_f, read_as",
    [
        (False, True, True, "RotationOfCamera2"),  # as MATLAB holds it: E decides
        (True, True, True, "OpenCV's R"),  # a script that transposed R: E still decides
        (True, False, True, "OpenCV's R"),  # only F: F decides (in MATLAB's 1-based pixels)
        (False, False, False, "no E or F"),  # neither: R follows the camera matrices (Kᵀ, Rᵀ)
    ],
)
def test_hand_written_matlab_fields_read_with_matlabs_conventions(
    tmp_path, transpose_r, with_e, with_f, read_as, capsys
):
    c = _known()
    assert not np.allclose(c.R, np.asarray(c.R).T, atol=1e-2)
    save_matlab(tmp_path / "ours.mat", c)  # our writer pins MATLAB's conventions (tested above)
    raw = scipy.io.loadmat(tmp_path / "ours.mat", simplify_cells=True)["stereoParams"]
    p = tmp_path / "stereoParams.mat"
    scipy.io.savemat(p, _hand_fields(raw, transpose_r, with_e, with_f))
    _same(load_matlab(p), c)
    assert main(["import-matlab", str(p), "-o", str(tmp_path / "c.yaml"), "--json"]) == 0
    cap = capsys.readouterr()
    j = json.loads(cap.out)
    assert j["layout"].startswith("MATLAB fields written out") and any(read_as in n for n in j["notes"])
    assert "note: camera matrices read as MATLAB's IntrinsicMatrix" in cap.err
    loaded, _ = load_calibration(tmp_path / "c.yaml")
    _same(loaded, c)


def test_hand_fields_in_a_struct_without_image_size_need_size(tmp_path, capsys):
    c = _known()
    save_matlab(tmp_path / "ours.mat", c)
    raw = scipy.io.loadmat(tmp_path / "ours.mat", simplify_cells=True)["stereoParams"]
    fields = _hand_fields(raw)
    del fields["ImageSize"]
    p = tmp_path / "s.mat"
    scipy.io.savemat(p, {"stereo_params": fields})  # the fields of one struct, not variables
    with pytest.raises(FormatError, match="no ImageSize.*--size"):
        load_matlab(p)
    assert main(["import-matlab", str(p), "-o", str(tmp_path / "c.yaml")]) == 2
    assert "--size WIDTHxHEIGHT" in capsys.readouterr().err and not (tmp_path / "c.yaml").exists()
    w, h = c.image_size
    assert main(["import-matlab", str(p), "-o", str(tmp_path / "c.yaml"), "--size", f"{w}x{h}"]) == 0
    _same(load_calibration(tmp_path / "c.yaml")[0], c)


def test_hand_fields_that_mix_conventions_are_refused(tmp_path):
    save_matlab(tmp_path / "ours.mat", _known())
    raw = scipy.io.loadmat(tmp_path / "ours.mat", simplify_cells=True)["stereoParams"]
    fields = _hand_fields(raw)
    fields["T"] = np.array([[0.4, -79.5, 1.2]])  # not the translation E was made with
    scipy.io.savemat(tmp_path / "bad.mat", fields)
    with pytest.raises(FormatError, match="do not agree with E"):
        load_matlab(tmp_path / "bad.mat")
    k = dict(fields, T=raw["TranslationOfCamera2"], cameraMatrix2=raw["CameraParameters2"]["K"])
    scipy.io.savemat(tmp_path / "mixed.mat", k)
    with pytest.raises(FormatError, match="one camera matrix is transposed"):
        load_matlab(tmp_path / "mixed.mat")


def test_info_says_what_a_mat_holds(tmp_path, capsys):
    c = _known()
    save_matlab(tmp_path / "ours.mat", c)
    raw = scipy.io.loadmat(tmp_path / "ours.mat", simplify_cells=True)["stereoParams"]
    scipy.io.savemat(tmp_path / "hand.mat", _hand_fields(raw))
    scipy.io.savemat(tmp_path / "other.mat", {"a": np.eye(3), "names": "x"})
    assert main(["info", str(tmp_path / "hand.mat"), "--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["type"] == "MATLAB .mat" and j["variables"]["cameraMatrix1"] == "3x3 float64"
    assert j["layout"].startswith("MATLAB fields written out")
    assert j["baseline_mm"] == pytest.approx(c.baseline_mm)
    assert main(["info", str(tmp_path / "ours.mat"), "--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["layout"] == "stereoParameters struct 'stereoParams'"
    assert j["variables"]["stereoParams"].startswith("struct (CameraParameters1, CameraParameters2")
    assert main(["info", str(tmp_path / "other.mat")]) == 0
    out = capsys.readouterr().out
    assert "a: 3x3 float64" in out.replace("{", "").replace("}", "") or "a: 3x3" in out
    assert "neither a stereoParameters struct" in out
