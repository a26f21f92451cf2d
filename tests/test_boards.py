import xml.etree.ElementTree as ET

import cv2
import numpy as np
import pytest
from PIL import Image

from stereorig.core.calibrate.boards import BoardSpec, detect, orient_pair, parse_board_spec, render_board
from stereorig.core.errors import BoardError


def test_parse_specs():
    b = parse_board_spec("checkerboard:9x6:25")
    assert (b.kind, b.cols, b.rows, b.square_mm) == ("checkerboard", 9, 6, 25.0)
    assert b.inner_corners == (9, 6) and b.squares == (10, 7) and b.corner_count == 54
    c = parse_board_spec("charuco:5x7:40:30:DICT_5X5_100")
    assert (c.cols, c.rows, c.marker_mm, c.dictionary) == (5, 7, 30.0, "DICT_5X5_100")
    assert c.inner_corners == (4, 6)
    assert parse_board_spec(b.to_spec()) == b and parse_board_spec(c.to_spec()) == c


@pytest.mark.parametrize(
    "text, words",
    [
        ("checkerboard:9x6", "cannot read the board"),
        ("checkerboard:9x6:-3", "positive"),
        ("checkerboard:6x6:25", "square checkerboard"),
        ("charuco:5x7:40:45:DICT_5X5_100", "smaller than its square"),
        ("charuco:5x7:40:30:DICT_NOPE", "dictionary"),
        ("hexagon:3x3:1", "cannot read"),
        ("checkerboard:axb:25", "cannot read"),
    ],
)
def test_bad_specs_have_clear_messages(text, words):
    with pytest.raises(BoardError, match=words):
        parse_board_spec(text)


def test_object_points_checkerboard_order():
    b = BoardSpec("checkerboard", 4, 3, 10.0)
    p = b.object_points()
    assert p.shape == (12, 3)
    np.testing.assert_allclose(p[0], [10, 10, 0])
    np.testing.assert_allclose(p[1], [20, 10, 0])
    np.testing.assert_allclose(p[4], [10, 20, 0])


def test_detect_synthetic_board_subpixel(board_rig_frames):
    rig, frames = board_rig_frames
    spec = parse_board_spec("checkerboard:9x6:30")
    errs = []
    for k, f in enumerate(frames[:8]):
        d = detect(f.left, spec)
        if not d.found:
            continue
        r, t = rig.board_pose(k)
        obj = spec.object_points().astype(np.float64)
        proj, _ = cv2.projectPoints(obj, cv2.Rodrigues(r)[0], t, rig.left_intr.K, rig.left_intr.D)
        proj = proj.reshape(-1, 2)
        e = np.linalg.norm(d.corners - proj, axis=1)
        e2 = np.linalg.norm(d.corners[::-1] - proj, axis=1)
        errs.append(min(e.mean(), e2.mean()))
    assert len(errs) >= 6
    # measured: mean corner error 0.02-0.05 px on the rendered boards
    assert max(errs) < 0.1


@pytest.mark.slow
def test_corner_refinement_beats_opencvs_sample_recipe(board_rig_frames):
    """Against the true corners of the webcam-grade rig: refine_corners (cornerSubPix on the
    image smoothed by σ 1 px, window 0.45 x the spacing, then the corner model fitted to the
    raw pixels) against cornerSubPix with an 11x11 window on the raw image (OpenCV's sample
    recipe) on the same initial corners."""
    from stereorig.core.colour import to_gray

    rig, frames = board_rig_frames
    spec = parse_board_spec("checkerboard:9x6:30")
    pattern = spec.inner_corners
    obj = spec.object_points().astype(np.float64)
    ours, sample = [], []
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.001)
    for k, f in enumerate(frames):
        gray = to_gray(f.left)
        ok, c0 = cv2.findChessboardCorners(
            gray, pattern, cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        )
        d = detect(f.left, spec)
        if not ok or not d.found:
            continue
        r, t = rig.board_pose(k)
        proj, _ = cv2.projectPoints(obj, cv2.Rodrigues(r)[0], t, rig.left_intr.K, rig.left_intr.D)
        proj = proj.reshape(-1, 2)
        if (
            np.linalg.norm(d.corners - proj, axis=1).mean()
            > np.linalg.norm(d.corners[::-1] - proj, axis=1).mean()
        ):
            proj = proj[::-1]  # the symmetric board reported from its other end
        ref = cv2.cornerSubPix(gray, c0.copy(), (5, 5), (-1, -1), crit).reshape(-1, 2)
        if np.linalg.norm(ref - proj, axis=1).mean() > 1.0:
            continue  # the sample's initial corners in the other order
        ours.append(d.corners - proj)
        sample.append(ref - proj)
    assert len(ours) >= 20

    def rms(e):
        return float(np.sqrt(np.mean(np.sum(np.concatenate(e) ** 2, axis=1))))

    # measured: 0.011 px against 0.045 px (29 boards); 0.026 px with cornerSubPix alone (σ 1 px
    # smoothing, 0.45 x spacing), before the corner model fit (cornerfit.py)
    assert rms(ours) < 0.016
    assert rms(ours) < 0.4 * rms(sample)


def test_fast_detection_finds_board_and_reports_absence(board_rig_frames):
    _, frames = board_rig_frames
    spec = parse_board_spec("checkerboard:9x6:30")
    full = detect(frames[0].left, spec)
    fast = detect(frames[0].left, spec, fast=True)
    assert full.found and fast.found
    fix = orient_pair(spec, full, fast)
    assert np.abs(fix.corners - full.corners).max() < 0.5
    blank = np.full((480, 640), 128, np.uint8)
    none = detect(blank, spec, fast=True)
    assert not none.found and none.reason


def test_orient_pair_flips_reversed_detection(board_rig_frames):
    _, frames = board_rig_frames
    spec = parse_board_spec("checkerboard:9x6:30")
    a = detect(frames[0].left, spec)
    rev = type(a)(True, a.corners[::-1].copy(), a.ids)
    np.testing.assert_allclose(orient_pair(spec, a, rev).corners, a.corners)


def test_png_board_exact_scale_and_detectable(tmp_path):
    spec = parse_board_spec("checkerboard:9x6:20")
    p = render_board(spec, tmp_path / "b.png", dpi=200)
    img = Image.open(p)
    assert img.info["dpi"][0] == pytest.approx(200, abs=0.5)
    g = np.array(img)
    d = detect(g, spec)
    assert d.found
    spacing = np.linalg.norm(np.diff(d.corners.reshape(6, 9, 2), axis=1), axis=2).mean()
    assert spacing == pytest.approx(20 / 25.4 * 200, abs=0.3)  # 157.5 px per 20 mm square


def test_charuco_png_is_detected_fully(tmp_path):
    spec = parse_board_spec("charuco:5x7:30:22:DICT_5X5_100")
    p = render_board(spec, tmp_path / "c.png", dpi=150)
    g = np.array(Image.open(p))
    d = detect(g, spec)
    assert d.found and len(d) == spec.corner_count == 24


def test_pdf_and_svg_boards(tmp_path):
    spec = parse_board_spec("checkerboard:9x6:20")
    pdf = render_board(spec, tmp_path / "b.pdf").read_bytes()
    assert pdf.startswith(b"%PDF")
    # reportlab writes the MediaBox in points: A4 portrait or landscape
    assert b"595.2756" in pdf and b"841.8898" in pdf
    svg = render_board(spec, tmp_path / "b.svg")
    root = ET.parse(svg).getroot()
    assert root.get("width").endswith("mm")
    rects = [e for e in root.iter() if e.tag.endswith("rect")]
    assert len(rects) == 1 + 35 + 1  # page, black squares of 10x7, the 100 mm bar
    texts = "".join(e.text or "" for e in root.iter() if e.tag.endswith("text"))
    assert "checkerboard:9x6:20" in texts and "100 mm" in texts


def test_board_too_large_for_paper(tmp_path):
    with pytest.raises(BoardError, match="does not fit"):
        render_board(parse_board_spec("checkerboard:9x6:60"), tmp_path / "b.pdf")
    with pytest.raises(BoardError, match="png, .pdf or .svg"):
        render_board(parse_board_spec("checkerboard:9x6:10"), tmp_path / "b.gif")
    assert not list(tmp_path.iterdir())


def test_a_board_cut_by_the_image_edge_is_never_found_shifted():
    """A board half out of view can be 'found' one square off (the pattern's edge against the
    white margin looks like a row of corners). Seen in a GUI capture: this pose's right view was
    reported 31 px off. Such detections must be refused."""
    from stereorig.core.acquire.synthetic import SyntheticRig

    spec = parse_board_spec("checkerboard:9x6:30")
    rig = SyntheticRig(roll_deg=1.5, pitch_deg=0.4, board=spec.to_spec(), board_period=1)
    rig.seek(23)
    f = rig.read()
    r, t = rig.board_pose(23)
    calib = rig.true_calibration()
    obj = spec.object_points().astype(np.float64)
    rr = cv2.Rodrigues(calib.R @ r)[0]
    tr = calib.R @ t + np.ravel(calib.T)
    proj, _ = cv2.projectPoints(obj, rr, tr, calib.right.K, calib.right.D)
    proj = proj.reshape(-1, 2)
    assert proj[:, 0].min() < 45  # the first column of squares is cut by the image edge
    d = detect(f.right, spec)
    if d.found:
        err = min(np.abs(d.corners - proj).max(), np.abs(d.corners[::-1] - proj).max())
        assert err < 1.0
    else:
        assert "out of view" in d.reason or "edge" in d.reason or "not found" in d.reason


def _found_and_refused(files, spec_text):
    spec = parse_board_spec(spec_text)
    found = refused = 0
    for f in files:
        d = detect(cv2.imread(str(f)), spec)
        found += d.found
        refused += "more inner corners" in d.reason
    return found, refused


@pytest.mark.slow
def test_a_board_spec_with_too_few_corners_is_refused_with_the_reason(shared):
    """findChessboardCorners finds an 8x6 grid inside a 9x6 board; calibrating from it gave
    12 of OpenCV's 13 pairs, a 3 px epipolar error and exit 0. The right spec is never refused."""
    ocv = sorted((shared / "opencv-stereo-calib").glob("*.jpg"))
    rig = sorted((shared / "rig-752x480-11x8").glob("*.jpg"))
    assert len(ocv) == 26 and len(rig) == 40
    # measured: 26 and 40 found, none refused
    assert _found_and_refused(ocv, "checkerboard:9x6:25") == (26, 0)
    assert _found_and_refused(rig, "checkerboard:11x8:30") == (40, 0)
    # one column too few: 25 of OpenCV's 26 images were found before, now 25 are refused with
    # the reason (and 1 not found); of the rig's 40, 9 refused, 4 partly out of view, 27 not found
    found, refused = _found_and_refused(ocv, "checkerboard:8x6:25")
    assert found == 0 and refused >= 24, (found, refused)
    found, refused = _found_and_refused(rig, "checkerboard:10x8:30")
    assert found == 0 and refused >= 8, (found, refused)


@pytest.mark.slow
def test_the_synthetic_boards_are_not_taken_for_larger_ones():
    from stereorig.core.acquire.synthetic import SyntheticRig

    spec = parse_board_spec("checkerboard:9x6:30")
    for lens in ("pinhole", "fisheye"):
        rig = SyntheticRig(board=spec.to_spec(), board_period=1, seed=0, lens=lens)
        reasons = [detect(rig.read().left, spec).reason for _ in range(24)]
        assert not [r for r in reasons if "more inner corners" in r], (lens, reasons)


def test_the_readme_charuco_board_prints_on_a4_with_smaller_squares(tmp_path, capsys):
    """charuco:5x7:40:30 (200 x 280 mm) did not fit on A4 ("does not fit on a4 paper"):
    `stereorig board` prints it with the largest squares that fit, says so, and writes the size
    printed on the sheet; the print is detected at that scale."""
    from stereorig.cli import main
    from stereorig.core.calibrate.boards.printing import fit_to_paper

    spec = parse_board_spec("charuco:5x7:40:30:DICT_5X5_100")
    fitted, said = fit_to_paper(spec, "a4")
    assert (fitted.square_mm, fitted.marker_mm) == (38.0, 28.5)  # 190 x 266 mm on 210 x 297
    assert "printed with 38 mm squares and 28.5 mm markers" in said
    assert fit_to_paper(parse_board_spec("checkerboard:9x6:20"), "a4") == (
        parse_board_spec("checkerboard:9x6:20"),
        "",
    )
    out = tmp_path / "b.svg"
    assert main(["board", "charuco:5x7:40:30:DICT_5X5_100", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "printed with 38 mm squares" in text and "charuco:5x7:38:28.5:DICT_5X5_100" in text
    assert "charuco:5x7:38:28.5:DICT_5X5_100" in out.read_text()  # on the sheet
    png = render_board(spec, tmp_path / "b.png", dpi=100, fit=True)
    d = detect(np.array(Image.open(png)), fitted)
    assert d.found and len(d) == 24
    grid = d.corners.reshape(6, 4, 2)
    spacing = np.linalg.norm(np.diff(grid, axis=1), axis=2).mean()
    assert spacing == pytest.approx(38 / 25.4 * 100, abs=0.3)  # 149.6 px per 38 mm square
