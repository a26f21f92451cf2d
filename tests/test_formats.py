import cv2
import numpy as np
import pytest
import yaml
from plyfile import PlyData

from stereorig.core.errors import FormatError
from stereorig.core.io import (
    load_calibration,
    load_ros,
    parse_pfm,
    read_depth_png,
    read_middlebury_calib,
    read_pcd,
    read_pfm,
    read_ply,
    read_ros_camera_info,
    save_calibration,
    save_ros,
    write_depth_png,
    write_pcd,
    write_pfm,
    write_ply,
)
from stereorig.core.rectification import stereo_rectify

KEYS = "M1 D1 M2 D2 R T E F R1 R2 P1 P2 Q".split()


@pytest.fixture(scope="module")
def calib_result(synthetic_calibration):
    return synthetic_calibration[2]


def test_calibration_yaml_is_read_by_opencv(tmp_path, calib_result):
    c, g = calib_result.calibration, calib_result.rectification
    p = save_calibration(tmp_path / "calib.yaml", c, g)
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    assert fs.isOpened()
    for k in KEYS:
        assert fs.getNode(k).mat() is not None, k
    np.testing.assert_allclose(fs.getNode("M1").mat(), c.left.K)
    np.testing.assert_allclose(fs.getNode("T").mat().ravel(), np.ravel(c.T))
    np.testing.assert_allclose(fs.getNode("Q").mat(), g.Q)
    assert fs.getNode("image_width").real() == 640 and fs.getNode("image_height").real() == 480
    assert fs.getNode("units").string() == "mm"
    assert fs.getNode("per_view_errors").mat().shape == (len(c.pairs_used), 2)
    assert fs.getNode("square_size").real() == 30
    assert fs.getNode("board").string() == "checkerboard:9x6:30"
    assert fs.getNode("format_version").real() == 1  # 2 for a fisheye calibration
    fs.release()
    c2, g2 = load_calibration(p)
    np.testing.assert_allclose(c2.right.D, c.right.D)
    np.testing.assert_allclose(c2.R, c.R)
    np.testing.assert_allclose(g2.P2, g.P2, atol=1e-9)
    assert c2.rms == pytest.approx(c.rms) and c2.pairs_used == c.pairs_used
    assert c2.options["model"] == "radial3" and c2.std["left.fx"] == pytest.approx(c.std["left.fx"])
    # every σ comes back under its own name (baseline_mm came back as "baseline.mm")
    assert c2.std.keys() == c.std.keys() and "baseline_mm" in c2.std
    assert not list(tmp_path.glob(".*tmp"))  # no temporary files left behind


def test_xml_calibration_too(tmp_path, calib_result):
    p = save_calibration(tmp_path / "calib.xml", calib_result.calibration)
    assert p.read_text().startswith("<?xml")
    assert load_calibration(p)[0].baseline_mm == pytest.approx(calib_result.calibration.baseline_mm)


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda t: t[: len(t) // 2], "no '|not a readable"),
        (lambda t: t.replace("M1:", "M9:"), "no 'M1'"),
        (lambda t: t.replace("image_width: 640", "image_width: 0"), "implausible image size"),
        (
            lambda t: t.replace("format_version", "x_version").replace("image_height:", "no_height:"),
            "image_height",
        ),
    ],
)
def test_damaged_calibration_files(tmp_path, calib_result, edit, words):
    p = save_calibration(tmp_path / "c.yaml", calib_result.calibration)
    p.write_text(edit(p.read_text()))
    with pytest.raises(FormatError, match=words):
        load_calibration(p)


def test_calibration_values_are_checked(tmp_path, calib_result):
    from dataclasses import replace

    c = calib_result.calibration
    bad_k = c.left.K.copy()
    bad_k[0, 0] = -5
    p = save_calibration(
        tmp_path / "neg.yaml", replace(c, left=replace(c.left, K=bad_k)), calib_result.rectification
    )
    with pytest.raises(FormatError, match="negative focal length"):
        load_calibration(p)
    skewed = c.R.copy()
    skewed[0, 0] = 2.5
    p = save_calibration(tmp_path / "rot.yaml", replace(c, R=skewed), calib_result.rectification)
    with pytest.raises(FormatError, match="R is not a rotation"):
        load_calibration(p)
    t = save_calibration(tmp_path / "nan.yaml", c, calib_result.rectification).read_text()
    fs = cv2.FileStorage(t, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    first = fs.getNode("D1").mat().ravel()[0]
    fs.release()
    (tmp_path / "nan.yaml").write_text(t.replace(repr(float(first))[:10], ".Nan", 1))
    with pytest.raises(FormatError, match="NaN"):
        load_calibration(tmp_path / "nan.yaml")
    (tmp_path / "bin.yaml").write_bytes(b"\x00\xff\x13" * 100)
    with pytest.raises(FormatError, match="binary"):
        load_calibration(tmp_path / "bin.yaml")
    with pytest.raises(FormatError, match="no calibration file"):
        load_calibration(tmp_path / "missing.yaml")


def test_opencv_sample_intrinsics_file_is_refused_clearly(shared):
    # OpenCV's intrinsics.yml has M1 D1 M2 D2 only: a message that says so ("no 'R' entry" before)
    with pytest.raises(FormatError, match="intrinsics only.*extrinsics"):
        load_calibration(shared / "opencv-stereo-calib" / "intrinsics.yml")


def test_ros_round_trip(tmp_path, calib_result):
    c, g = calib_result.calibration, calib_result.rectification
    lp, rp = save_ros(tmp_path, c, g)
    d = yaml.safe_load(rp.read_text())
    assert d["distortion_model"] == "plumb_bob" and d["projection_matrix"]["rows"] == 3
    assert d["projection_matrix"]["data"][3] == pytest.approx(-g.P2[0, 0] * c.baseline_mm / 1000, rel=1e-6)
    c2, notes = load_ros(lp, rp)
    assert notes == []
    np.testing.assert_allclose(c2.left.K, c.left.K)
    np.testing.assert_allclose(c2.R, c.R, atol=1e-9)
    np.testing.assert_allclose(np.ravel(c2.T), np.ravel(c.T), rtol=1e-6, atol=1e-6)
    g2 = stereo_rectify(c2)
    np.testing.assert_allclose(g2.P2, g.P2, rtol=1e-6, atol=1e-4)


def test_real_ros_files(shared):
    d = shared / "ros-camera-info"
    ca, notes = load_ros(d / "a" / "left.yaml", d / "a" / "right.yaml")
    assert ca.image_size == (640, 480) and notes == []
    info = read_ros_camera_info(d / "a" / "right.yaml")
    assert ca.baseline_mm == pytest.approx(-info["P"][0, 3] / info["P"][0, 0] * 1000, rel=1e-6)
    cb, notes = load_ros(d / "b" / "left.yaml", d / "b" / "right.yaml")
    assert cb.image_size == (1300, 1024)
    assert len(notes) == 1 and "positive Tx" in notes[0]
    assert float(np.ravel(cb.T)[0]) > 0


def test_ros_importer_errors(tmp_path, shared):
    d = shared / "ros-camera-info" / "a"
    text = (d / "left.yaml").read_text()
    (tmp_path / "l.yaml").write_text(text.replace("camera_matrix", "camera_matrx"))
    with pytest.raises(FormatError, match="no 'camera_matrix'"):
        read_ros_camera_info(tmp_path / "l.yaml")
    (tmp_path / "bomb.yaml").write_text("a: &a [1, 2]\nb: [*a, *a]\n")
    with pytest.raises(FormatError, match="aliases"):
        read_ros_camera_info(tmp_path / "bomb.yaml")
    other = shared / "ros-camera-info" / "b" / "right.yaml"
    with pytest.raises(FormatError, match="same image size"):
        load_ros(d / "left.yaml", other)


def test_pfm_round_trip_and_middlebury_conventions(tmp_path, shared):
    a = np.random.rand(5, 7).astype(np.float32) * 50
    a[1, 2] = np.nan
    p = write_pfm(tmp_path / "d.pfm", a)
    raw = p.read_bytes()
    assert raw.startswith(b"Pf\n7 5\n-1\n")
    # first stored row is the bottom row
    first = np.frombuffer(raw[len(b"Pf\n7 5\n-1\n") :][: 7 * 4], "<f4")
    np.testing.assert_array_equal(first, a[-1])
    b = read_pfm(p)
    assert np.isinf(b[1, 2])
    b[1, 2] = np.nan
    np.testing.assert_array_equal(b, a)
    gt = read_pfm(shared / "middlebury2014-quarter" / "Piano" / "disp0GT.pfm")
    calib = read_middlebury_calib(shared / "middlebury2014-quarter" / "Piano" / "calib.txt")
    assert gt.shape == (calib["height"], calib["width"])
    fin = gt[np.isfinite(gt)]
    assert calib["vmin"] - 1 <= fin.min() and fin.max() <= calib["vmax"] + 1
    with pytest.raises(FormatError, match="short"):
        parse_pfm(b"Pf\n7 5\n-1\n" + b"\x00" * 20)
    with pytest.raises(FormatError, match="bad header"):
        parse_pfm(b"P6\n7 5\n255\n")


def test_middlebury_calib_with_and_without_spaces(tmp_path):
    (tmp_path / "a.txt").write_text(
        "cam0=[100 0 50; 0 100 40; 0 0 1]\ncam1=[100 0 60; 0 100 40; 0 0 1]\n"
        "doffs=10.5\nbaseline=170\nwidth=200\nheight=100\nndisp=64\n"
    )
    (tmp_path / "b.txt").write_text(
        "cam0 = [100 0 50; 0 100 40; 0 0 1]\ncam1= [100 0 60; 0 100 40; 0 0 1]\n"
        " doffs= 10.5\nbaseline = 170\nwidth= 200\nheight =100\nndisp= 64\n"
    )
    a, b = read_middlebury_calib(tmp_path / "a.txt"), read_middlebury_calib(tmp_path / "b.txt")
    for k in ("doffs", "baseline", "width", "height", "ndisp"):
        assert a[k] == b[k]
    np.testing.assert_array_equal(a["cam1"], b["cam1"])


def test_depth_png_millimetres(tmp_path):
    z = np.array([[1234.4, np.nan], [70000, 500.6]], np.float32)
    p = write_depth_png(tmp_path / "z.png", z)
    raw = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.tolist() == [[1234, 0], [0, 501]]
    back = read_depth_png(p)
    assert back[0, 0] == 1234 and np.isnan(back[0, 1])


@pytest.mark.parametrize("binary", [True, False])
def test_ply_readable_by_plyfile(tmp_path, binary):
    xyz = np.random.rand(100, 3).astype(np.float32)
    rgb = (np.random.rand(100, 3) * 255).astype(np.uint8)
    p = write_ply(tmp_path / "c.ply", xyz, rgb, binary=binary)
    ply = PlyData.read(str(p))
    assert ply.text == (not binary)
    v = ply["vertex"]
    assert v.count == 100 and {"x", "y", "z", "red", "green", "blue"} <= set(v.data.dtype.names)
    x2, c2 = read_ply(p)
    np.testing.assert_allclose(x2, xyz, atol=1e-6 if not binary else 0)
    np.testing.assert_array_equal(c2, rgb)


@pytest.mark.parametrize("binary", [True, False])
def test_pcd_round_trip(tmp_path, binary):
    xyz = np.random.rand(50, 3).astype(np.float32)
    rgb = (np.random.rand(50, 3) * 255).astype(np.uint8)
    p = write_pcd(tmp_path / "c.pcd", xyz, rgb, binary=binary)
    head = p.read_bytes()[:300].decode("ascii", "replace")
    assert "FIELDS x y z rgb" in head and "POINTS 50" in head
    x2, c2 = read_pcd(p)
    np.testing.assert_allclose(x2, xyz, atol=1e-6)
    np.testing.assert_array_equal(c2, rgb)


def test_damaged_ply(tmp_path):
    (tmp_path / "bad.ply").write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\nend_header\n\x00\x00"
    )
    with pytest.raises(FormatError):
        read_ply(tmp_path / "bad.ply")


def test_colour_maps_keep_invalid_black_and_are_monotonic_in_grey():
    from stereorig.core.colour import COLOUR_MAPS, colour_lut, colourise
    from stereorig.core.errors import StereorigError

    disp = np.tile(np.linspace(0, 64, 65, dtype=np.float32), (4, 1))
    disp[0, 10] = np.nan
    for name in COLOUR_MAPS:
        c = colourise(disp, 0.0, 64.0, name)
        assert c.shape == (4, 65, 3) and c.dtype == np.uint8
        assert np.all(c[0, 10] == 0), name  # invalid: black
        assert c[1, 0].sum() > 0, name  # the lowest valid value is not black
    g = colourise(disp, 0.0, 64.0, "grey")[1, :, 0].astype(int)
    assert np.all(np.diff(g) >= 0) and g[-1] == 255 and g[0] >= 40
    assert not np.array_equal(colour_lut("jet"), colour_lut("turbo"))
    with pytest.raises(StereorigError, match="unknown colour map"):
        colour_lut("rainbow")


def test_an_imported_calibration_has_no_rms_not_minus_one(tmp_path):
    from stereorig.core.acquire.synthetic import SyntheticRig
    from stereorig.core.describe import describe_file

    t = SyntheticRig().true_calibration()
    lp, rp = save_ros(tmp_path, t, stereo_rectify(t))
    imported, _ = load_ros(lp, rp)
    p = save_calibration(tmp_path / "imported.yaml", imported)  # stored as -1: not known
    assert np.isnan(load_calibration(p)[0].rms)
    assert describe_file(p)["rms"] is None


def test_a_ros_camera_info_file_says_what_it_is(shared):
    """Load calibration read stereorig's own ROS export as "the calibration has no 'M1' entry"."""
    from stereorig.core.errors import FormatError
    from stereorig.core.io import load_calibration

    with pytest.raises(FormatError, match="ROS camera_info file.*import-ros"):
        load_calibration(shared / "ros-camera-info" / "a" / "left.yaml")


def test_the_export_registry_writes_each_format_by_its_suffix(tmp_path, synthetic_calibration):
    """Adding an export format is its writer and one registry entry: the window's dialog and
    'calibrate --export' both read the registry."""
    from stereorig.core.errors import FormatError
    from stereorig.core.io.export import EXPORTERS, dialog_filters, export, exporter_for

    _, _, res = synthetic_calibration
    fmt, paths = export(tmp_path / "c.yaml", res.calibration, res.rectification)
    assert fmt is EXPORTERS[0] and {p.name for p in paths} == {"c.yaml", "left.yaml", "right.yaml"}
    fmt, paths = export(tmp_path / "c.mat", res.calibration, res.rectification)
    assert fmt.suffixes == (".mat",) and paths[0].read_bytes()[:6] == b"MATLAB"
    assert all(e.dialog_filter() in dialog_filters() for e in EXPORTERS)
    with pytest.raises(FormatError, match=r"\.ply.*\.yaml"):
        exporter_for(tmp_path / "c.ply")
