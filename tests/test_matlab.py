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
    [(b"not a mat file", "not a readable MATLAB"), (None, "no stereoParameters struct")],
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
