"""Calibration targets: checkerboard and ChArUco specs, corner detection, printable boards.

Board coordinates are millimetres on the board plane (z = 0); image corners are pixels.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from stereorig.core.atomic import atomic_write_bytes, atomic_write_text
from stereorig.core.calibrate.cornerfit import fit_corner_model
from stereorig.core.colour import to_gray
from stereorig.core.errors import BoardError

ARUCO_DICTS = {
    name: getattr(cv2.aruco, name)
    for name in dir(cv2.aruco)
    if name.startswith("DICT_") and isinstance(getattr(cv2.aruco, name), int)
}

BOARD_SPEC_HELP = (
    "checkerboard:COLSxROWS:SQUARE_MM, counting inner corners (where four squares meet), e.g. "
    "checkerboard:9x6:25; or charuco:SQUARESXxSQUARESY:SQUARE_MM:MARKER_MM:DICT, e.g. "
    "charuco:5x7:40:30:DICT_5X5_100"
)
_SPEC_HELP = "use " + BOARD_SPEC_HELP


@dataclass(frozen=True)
class BoardSpec:
    """A calibration target. For a checkerboard cols x rows counts inner corners; for ChArUco it
    counts squares (OpenCV's convention for each)."""

    kind: str
    cols: int
    rows: int
    square_mm: float
    marker_mm: float = 0.0
    dictionary: str = ""

    def __post_init__(self):
        if self.kind not in ("checkerboard", "charuco"):
            raise BoardError(f"unknown board kind '{self.kind}': {_SPEC_HELP}")
        if not (self.square_mm > 0 and np.isfinite(self.square_mm)):
            raise BoardError("the square size must be a positive number of millimetres")
        if self.kind == "checkerboard":
            if self.cols < 2 or self.rows < 2:
                raise BoardError("a checkerboard needs at least 2x2 inner corners")
            if self.cols == self.rows:
                raise BoardError(
                    "a square checkerboard (same number of inner corners both ways) cannot be "
                    "oriented reliably; use one with different counts, e.g. 9x6"
                )
        else:
            if self.cols < 3 or self.rows < 3:
                raise BoardError("a ChArUco board needs at least 3x3 squares")
            if not (0 < self.marker_mm < self.square_mm):
                raise BoardError("the ChArUco marker must be smaller than its square")
            if self.dictionary not in ARUCO_DICTS:
                raise BoardError(f"unknown ArUco dictionary '{self.dictionary}'")

    # -- geometry ---------------------------------------------------------------------------
    @property
    def squares(self) -> tuple[int, int]:
        """Number of squares across and down."""
        if self.kind == "checkerboard":
            return self.cols + 1, self.rows + 1
        return self.cols, self.rows

    @property
    def inner_corners(self) -> tuple[int, int]:
        sx, sy = self.squares
        return sx - 1, sy - 1

    @property
    def corner_count(self) -> int:
        cx, cy = self.inner_corners
        return cx * cy

    @property
    def size_mm(self) -> tuple[float, float]:
        sx, sy = self.squares
        return sx * self.square_mm, sy * self.square_mm

    def object_points(self) -> np.ndarray:
        """All inner corners as (N, 3) float32 mm, in the order detection reports them, with the
        board's top-left outer corner at the origin."""
        if self.kind == "charuco":
            pts = np.asarray(self.charuco_board().getChessboardCorners(), np.float32)
            return pts.reshape(-1, 3)
        cx, cy = self.inner_corners
        grid = np.zeros((cy, cx, 3), np.float32)
        grid[..., 0] = (np.arange(cx)[None, :] + 1) * self.square_mm
        grid[..., 1] = (np.arange(cy)[:, None] + 1) * self.square_mm
        return grid.reshape(-1, 3)

    def charuco_board(self):
        d = cv2.aruco.getPredefinedDictionary(ARUCO_DICTS[self.dictionary])
        return cv2.aruco.CharucoBoard((self.cols, self.rows), float(self.square_mm), float(self.marker_mm), d)

    def to_spec(self) -> str:
        if self.kind == "checkerboard":
            return f"checkerboard:{self.cols}x{self.rows}:{self.square_mm:g}"
        return f"charuco:{self.cols}x{self.rows}:{self.square_mm:g}:{self.marker_mm:g}:{self.dictionary}"

    def describe(self) -> str:
        if self.kind == "checkerboard":
            return f"checkerboard, {self.cols}x{self.rows} inner corners, {self.square_mm:g} mm squares"
        return (
            f"ChArUco, {self.cols}x{self.rows} squares, {self.square_mm:g} mm squares, "
            f"{self.marker_mm:g} mm markers, {self.dictionary}"
        )

    # -- images -----------------------------------------------------------------------------
    def image(self, px_per_square: int, margin_squares: float = 0.5) -> np.ndarray:
        """The board as an 8-bit grey image with a white margin; the top-left outer corner of
        the pattern is at pixel coordinate ``margin`` (pixel centres at integers)."""
        sx, sy = self.squares
        m = int(round(margin_squares * px_per_square))
        w, h = sx * px_per_square, sy * px_per_square
        if self.kind == "charuco":
            pattern = self.charuco_board().generateImage((w, h), marginSize=0, borderBits=1)
        else:
            yy, xx = np.mgrid[0:sy, 0:sx]
            cells = (((xx + yy) % 2) * 255).astype(np.uint8)  # top-left square black
            pattern = cv2.resize(cells, (w, h), interpolation=cv2.INTER_NEAREST)
        out = np.full((h + 2 * m, w + 2 * m), 255, np.uint8)
        out[m : m + h, m : m + w] = pattern
        return out


def parse_board_spec(text: str) -> BoardSpec:
    """Parse ``checkerboard:9x6:25`` or ``charuco:5x7:40:30:DICT_5X5_100``."""
    parts = [p.strip() for p in str(text).split(":")]
    kind = parts[0].lower()
    try:
        m = re.fullmatch(r"(\d+)[xX](\d+)", parts[1]) if len(parts) > 1 else None
        if kind == "checkerboard" and m and len(parts) == 3:
            return BoardSpec("checkerboard", int(m[1]), int(m[2]), float(parts[2]))
        if kind == "charuco" and m and len(parts) == 5:
            return BoardSpec(
                "charuco", int(m[1]), int(m[2]), float(parts[2]), float(parts[3]), parts[4].upper()
            )
    except ValueError:
        pass
    raise BoardError(f"cannot read the board '{text}': {_SPEC_HELP}")


# -- detection ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Detection:
    """Corners found in one image: ``corners`` (N, 2) float32 pixels and ``ids`` (N,) indices
    into ``BoardSpec.object_points()``; ``found`` False with a ``reason`` otherwise."""

    found: bool
    corners: np.ndarray | None = None
    ids: np.ndarray | None = None
    reason: str = ""

    def __len__(self) -> int:
        return 0 if self.corners is None else len(self.corners)


def _touches_border(corners: np.ndarray, shape, cols: int) -> bool:
    """A board cut by the image edge can be found shifted by a whole square (the edge looks like
    a row of corners): require the outer corners to lie at least half a square inside."""
    h, w = shape[:2]
    grid = corners.reshape(-1, cols, 2)
    spacing = float(np.median(np.linalg.norm(np.diff(grid, axis=1), axis=2))) if cols > 1 else 10.0
    m = max(3.0, 0.5 * spacing)
    x, y = corners[:, 0], corners[:, 1]
    return bool(x.min() < m or y.min() < m or x.max() > w - 1 - m or y.max() > h - 1 - m)


def _saddle_scores(gray: np.ndarray, corners: np.ndarray, pattern) -> np.ndarray:
    """How much each corner looks like an inner chessboard corner: the four diagonal neighbours
    (at 0.3 square) alternate dark and light. About 1 for a real corner, about 0.5 where a black
    square meets the white margin (a board half out of view is found shifted by one square)."""
    cols, rows = pattern
    g = corners.reshape(rows, cols, 2).astype(np.float32)
    du = np.gradient(g, axis=1)  # one square along a row
    dv = np.gradient(g, axis=0)  # one square down a column
    offs = [(0.3, 0.3), (0.3, -0.3), (-0.3, -0.3), (-0.3, 0.3)]
    pts = np.stack([g + a * du + b * dv for a, b in offs], 0).reshape(4, -1, 2)
    f = gray.astype(np.float32)
    vals = cv2.remap(
        f,
        pts[..., 0].reshape(4, -1),
        pts[..., 1].reshape(4, -1),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    q1, q2, q3, q4 = vals
    contrast = np.maximum(vals.max(0) - vals.min(0), 1.0)
    return np.abs((q1 + q3) - (q2 + q4)) / (2 * contrast)


GRID_CONTINUES_SCORE = 0.75  # saddle score beyond a side that means more corners lie there


def _grid_continues(gray: np.ndarray, corners: np.ndarray, pattern) -> str:
    """The side ("top", "bottom", "left", "right") beyond which the grid of corners goes on,
    or "": findChessboardCorners finds an 8x6 grid inside a 9x6 board, and the calibration from
    such pairs is quietly wrong (12 of OpenCV's 13 pairs used, epipolar error up to 3 px). One
    square beyond the outer corners lies the board's margin, where the saddle score is about
    0.5 (0.49–0.61 over the real sets and the synthetic rigs, measured); on a board with more
    corners, another corner, 0.83–1.0 (the real sets given one column too few; one of 13 pairs of
    the 752x480 rig read 0.64)."""
    cols, rows = pattern
    if cols < 2 or rows < 2:
        return ""
    g = corners.reshape(rows, cols, 2).astype(np.float64)
    e = np.zeros((rows + 2, cols + 2, 2))
    e[1:-1, 1:-1] = g
    e[1:-1, 0], e[1:-1, -1] = 2 * g[:, 0] - g[:, 1], 2 * g[:, -1] - g[:, -2]
    e[0], e[-1] = 2 * e[1] - e[2], 2 * e[-2] - e[-3]
    sc = _saddle_scores(gray, e.reshape(-1, 2).astype(np.float32), (cols + 2, rows + 2))
    sc = sc.reshape(rows + 2, cols + 2)
    h, w = gray.shape[:2]
    m = 0.5 * float(np.median(np.linalg.norm(np.diff(g, axis=1), axis=2)))
    inside = (e[..., 0] >= m) & (e[..., 1] >= m) & (e[..., 0] <= w - 1 - m) & (e[..., 1] <= h - 1 - m)
    sides = (("top", 0, slice(1, -1)), ("bottom", -1, slice(1, -1)))
    sides += (("left", slice(1, -1), 0), ("right", slice(1, -1), -1))
    for name, a, b in sides:
        v, ok = sc[a, b], inside[a, b]
        if ok.sum() >= 3 and float(np.median(v[ok])) > GRID_CONTINUES_SCORE:
            return f"{name} side"
    return ""


def _local_spacing(corners: np.ndarray, cols: int) -> np.ndarray:
    """Per corner: the distance to its nearest neighbour along the board's rows and columns (px)."""
    g = corners.reshape(-1, cols, 2).astype(np.float64)
    rows = g.shape[0]
    sp = np.full(g.shape[:2], np.inf)
    for dy, dx in ((0, 1), (1, 0)):
        if rows - dy <= 0 or cols - dx <= 0:
            continue
        d = np.linalg.norm(g[dy:, dx:] - g[: rows - dy, : cols - dx], axis=2)
        sp[dy:, dx:] = np.minimum(sp[dy:, dx:], d)
        sp[: rows - dy, : cols - dx] = np.minimum(sp[: rows - dy, : cols - dx], d)
    sp[~np.isfinite(sp)] = 20.0
    return sp.ravel()


_SUBPIX = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-5)
SUBPIX_BLUR_SIGMA = 1.0
SUBPIX_BLUR_MIN_SPACING = 10.0  # px; squares smaller than this are refined on the raw image
SUBPIX_WINDOW_FRACTION = 0.45  # of the distance to the nearest corner
SUBPIX_MAX_HALF_WINDOW = 7  # 15x15: larger windows see the lens's curvature on real images


def refine_corners(gray: np.ndarray, corners: np.ndarray, cols: int) -> np.ndarray:
    """Sub-pixel corners by cv2.cornerSubPix, each with a window of 0.45 x its distance to the
    nearest corner (so that it never reaches a neighbour; at most 15x15), on the image smoothed
    by a Gaussian of σ 1 px where the squares are 10 px or larger: the smoothing keeps the
    gradients of aliased, noisy and compressed edges from pulling the solution, but on smaller
    squares it merges neighbouring corners. Against an 11x11 window on the raw image (measured,
    seed 0): RMS error against the true corners 0.046 → 0.029 px on the webcam-grade rig and
    0.065 → 0.039 px on the 130° fisheye rig (squares down to 6 px); stereo RMS on the real sets
    0.215 → 0.194 px (OpenCV's 13 pairs) and 0.082 → 0.069 px (752x480 rig).

    Those corners are then the start of a model of each corner fitted to the raw pixels
    (cornerfit.fit_corner_model): 0.026 → 0.011 px on the webcam-grade rig, stereo RMS 0.194 →
    0.172 px and 0.069 → 0.027 px on the real sets."""
    c = np.ascontiguousarray(corners, np.float32).reshape(-1, 2)
    spacing = _local_spacing(c, cols)
    wins = np.clip(np.floor(SUBPIX_WINDOW_FRACTION * spacing), 2, SUBPIX_MAX_HALF_WINDOW).astype(int)
    blurred = None
    out = c.copy()
    for smooth in (True, False):
        sel = spacing >= SUBPIX_BLUR_MIN_SPACING if smooth else spacing < SUBPIX_BLUR_MIN_SPACING
        if not sel.any():
            continue
        if smooth:
            blurred = cv2.GaussianBlur(gray.astype(np.float32), (0, 0), SUBPIX_BLUR_SIGMA)
        img = blurred if smooth else gray
        for w in np.unique(wins[sel]):
            m = sel & (wins == w)
            sub = np.ascontiguousarray(c[m]).reshape(-1, 1, 2)
            out[m] = cv2.cornerSubPix(img, sub, (int(w), int(w)), (-1, -1), _SUBPIX).reshape(-1, 2)
    out = fit_corner_model(gray, out, cols).astype(np.float32)
    return out.reshape(-1, 1, 2)


def detect(image: np.ndarray, spec: BoardSpec, fast: bool = False) -> Detection:
    """Find the board's inner corners with sub-pixel accuracy.

    ``fast`` is for live feedback: it searches a copy downscaled to at most 480 px wide with
    OpenCV's fast check (returns quickly when no board is in view) and refines only lightly.
    """
    gray = to_gray(image)
    if spec.kind == "charuco":
        return _detect_charuco(gray, spec, fast)
    pattern = spec.inner_corners
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    if fast:
        scale = min(1.0, 480.0 / gray.shape[1])
        small = cv2.resize(gray, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        ok, corners = cv2.findChessboardCorners(small, pattern, flags | cv2.CALIB_CB_FAST_CHECK)
        if not ok:
            return Detection(False, reason="board not in view")
        corners = (corners.reshape(-1, 2) + 0.5) / scale - 0.5
        corners = corners.astype(np.float32).reshape(-1, 1, 2)
        cv2.cornerSubPix(gray, corners, (3, 3), (-1, -1), (cv2.TERM_CRITERIA_MAX_ITER, 5, 0.01))
    else:
        ok, corners = cv2.findChessboardCorners(gray, pattern, flags)
        if ok:
            corners = refine_corners(gray, corners, pattern[0])
        else:
            ok, corners = cv2.findChessboardCornersSB(
                gray, pattern, cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_ACCURACY
            )
            if not ok:
                return Detection(False, reason="board not found")
    c = corners.reshape(-1, 2).astype(np.float32)
    if _touches_border(c, gray.shape, pattern[0]):
        return Detection(False, reason="board touches the image edge")
    if _saddle_scores(gray, c, pattern).min() < 0.5:
        return Detection(False, reason="board partly out of view (a corner is not a chessboard corner)")
    side = _grid_continues(gray, c, pattern)
    if side:
        cols, rows = pattern
        return Detection(
            False,
            reason=f"the board has more inner corners than {cols}x{rows}: another row of them lies "
            f"beyond the {side} of the corners found (check the board spec: count the inner "
            "corners, where four squares meet, along each side)",
        )
    return Detection(True, c, np.arange(len(c), dtype=np.int32))


def _detect_charuco(gray: np.ndarray, spec: BoardSpec, fast: bool) -> Detection:
    det = cv2.aruco.CharucoDetector(spec.charuco_board())
    scale = min(1.0, 480.0 / gray.shape[1]) if fast else 1.0
    img = gray if scale == 1.0 else cv2.resize(gray, None, fx=scale, fy=scale)
    corners, ids, _, _ = det.detectBoard(img)
    if ids is None or len(ids) < 6:
        return Detection(False, reason="board not found (fewer than 6 ChArUco corners)")
    c = corners.reshape(-1, 2).astype(np.float32)
    if scale != 1.0:
        c = ((c + 0.5) / scale - 0.5).astype(np.float32)
    return Detection(True, c, ids.reshape(-1).astype(np.int32))


def orient_pair(spec: BoardSpec, left: Detection, right: Detection) -> Detection:
    """A symmetric checkerboard can be reported rotated by 180 degrees in one view; return the
    right detection flipped to match the left one's order when that happened."""
    if spec.kind != "checkerboard" or not (left.found and right.found):
        return right
    vl = left.corners[-1] - left.corners[0]
    vr = right.corners[-1] - right.corners[0]
    if float(np.dot(vl, vr)) < 0:
        return Detection(True, right.corners[::-1].copy(), right.ids, right.reason)
    return right


# -- printable boards -------------------------------------------------------------------------
PAPER_MM = {"a4": (210.0, 297.0), "letter": (215.9, 279.4), "a3": (297.0, 420.0)}


def _layout(spec: BoardSpec, paper: str) -> tuple[float, float, float, float, bool]:
    """Paper size (mm) and the board's offset on it; landscape if the board fits only so."""
    if paper not in PAPER_MM:
        raise BoardError(f"unknown paper '{paper}' (use {', '.join(PAPER_MM)})")
    pw, ph = PAPER_MM[paper]
    bw, bh = spec.size_mm
    margin = 8.0  # inside most printers' unprintable border
    text_h = 14.0
    for landscape in (False, True):
        w, h = (ph, pw) if landscape else (pw, ph)
        if bw + 2 * margin <= w and bh + 2 * margin + text_h <= h:
            return w, h, (w - bw) / 2, margin, landscape
    raise BoardError(
        f"the board ({bw:g} x {bh:g} mm) does not fit on {paper} paper; use smaller squares or a larger paper"
    )


def _caption(spec: BoardSpec) -> list[str]:
    return [
        f"stereorig board  {spec.to_spec()}",
        f"{spec.describe()}; pattern {spec.size_mm[0]:g} x {spec.size_mm[1]:g} mm.",
        "Print at 100 % (no 'fit to page'); check that the bar below measures 100 mm.",
    ]


def render_board(spec: BoardSpec, path: str | Path, dpi: int = 300, paper: str = "a4") -> Path:
    """Write a printable board at exact physical scale as PNG (at *dpi*), PDF or SVG."""
    path = Path(path)
    ext = path.suffix.lower()
    w, h, ox, oy, _ = _layout(spec, paper)
    if ext == ".png":
        return _render_png(spec, path, dpi, w, h, ox, oy)
    if ext == ".pdf":
        return _render_pdf(spec, path, w, h, ox, oy)
    if ext == ".svg":
        return _render_svg(spec, path, w, h, ox, oy)
    raise BoardError(f"cannot write a board as '{ext}': use .png, .pdf or .svg")


def _cells(spec: BoardSpec) -> list[tuple[float, float, float, float]]:
    """Black rectangles of the pattern as (x, y, w, h) in mm from the pattern's top-left."""
    sq = spec.square_mm
    sx, sy = spec.squares
    rects = []
    for j in range(sy):
        for i in range(sx):
            if (i + j) % 2 == 0:
                rects.append((i * sq, j * sq, sq, sq))
    if spec.kind == "charuco":
        # OpenCV's ChArUco: markers sit in the white squares; draw their modules exactly.
        rects = []
        board = spec.charuco_board()
        dic = board.getDictionary()
        n = dic.markerSize + 2  # with a one-module black border
        ids = board.getIds().ravel()
        mod = spec.marker_mm / n
        k = 0
        for j in range(sy):
            for i in range(sx):
                black_square = (i + j) % 2 == 0
                if black_square:
                    rects.append((i * sq, j * sq, sq, sq))
                else:
                    bits = cv2.aruco.generateImageMarker(dic, int(ids[k]), n, borderBits=1)
                    k += 1
                    x0 = i * sq + (sq - spec.marker_mm) / 2
                    y0 = j * sq + (sq - spec.marker_mm) / 2
                    for r in range(n):
                        for c in range(n):
                            if bits[r, c] < 128:
                                rects.append((x0 + c * mod, y0 + r * mod, mod, mod))
    return rects


def _render_png(spec, path, dpi, w, h, ox, oy) -> Path:
    import io

    from PIL import Image, ImageDraw, ImageFont

    if not (50 <= dpi <= 2400):
        raise BoardError("the DPI must be between 50 and 2400")
    px = dpi / 25.4
    img = Image.new("L", (int(round(w * px)), int(round(h * px))), 255)
    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.load_default(size=max(8, int(3 * px)))
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    for x, y, rw, rh in _cells(spec):
        x0, y0 = (ox + x) * px, (oy + y) * px
        draw.rectangle([round(x0), round(y0), round(x0 + rw * px) - 1, round(y0 + rh * px) - 1], fill=0)
    ty = (oy + spec.size_mm[1] + 4) * px
    for i, line in enumerate(_caption(spec)):
        draw.text((ox * px, ty + i * 4.5 * px), line, fill=0, font=font)
    by = ty + 14 * px
    draw.rectangle([round(ox * px), round(by), round((ox + 100) * px) - 1, round(by + 1.5 * px)], 0)
    buf = io.BytesIO()
    img.save(buf, format="PNG", dpi=(dpi, dpi))
    return atomic_write_bytes(path, buf.getvalue())


def _render_pdf(spec, path, w, h, ox, oy) -> Path:
    import io

    from reportlab.lib.units import mm
    from reportlab.pdfgen import canvas

    buf = io.BytesIO()
    c = canvas.Canvas(buf, pagesize=(w * mm, h * mm))
    c.setTitle(f"stereorig board {spec.to_spec()}")
    c.setFillColorRGB(0, 0, 0)
    for x, y, rw, rh in _cells(spec):  # PDF y axis points up
        c.rect((ox + x) * mm, (h - oy - y - rh) * mm, rw * mm, rh * mm, stroke=0, fill=1)
    ty = h - (oy + spec.size_mm[1] + 5)
    c.setFont("Helvetica", 8)
    for i, line in enumerate(_caption(spec)):
        c.drawString(ox * mm, (ty - i * 4) * mm, line)
    c.rect(ox * mm, (ty - 14) * mm, 100 * mm, 1.5 * mm, stroke=0, fill=1)
    c.showPage()
    c.save()
    return atomic_write_bytes(path, buf.getvalue())


def _render_svg(spec, path, w, h, ox, oy) -> Path:
    from xml.sax.saxutils import escape

    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:g}mm" height="{h:g}mm" '
        f'viewBox="0 0 {w:g} {h:g}">',
        f"<title>stereorig board {escape(spec.to_spec())}</title>",
        f'<rect x="0" y="0" width="{w:g}" height="{h:g}" fill="white"/>',
        '<g fill="black" shape-rendering="crispEdges">',
    ]
    for x, y, rw, rh in _cells(spec):
        out.append(f'<rect x="{ox + x:.4f}" y="{oy + y:.4f}" width="{rw:.4f}" height="{rh:.4f}"/>')
    out.append("</g>")
    ty = oy + spec.size_mm[1] + 6
    for i, line in enumerate(_caption(spec)):
        out.append(
            f'<text x="{ox:g}" y="{ty + i * 4:g}" font-family="sans-serif" font-size="3">'
            f"{escape(line)}</text>"
        )
    out.append(f'<rect x="{ox:g}" y="{ty + 10:g}" width="100" height="1.5" fill="black"/>')
    out.append("</svg>")
    return atomic_write_text(path, "\n".join(out) + "\n")
