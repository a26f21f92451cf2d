"""Board specs: :class:`BoardSpec` (checkerboard or ChArUco, its geometry, object points and
image), :func:`parse_board_spec` and the spec syntax (:data:`BOARD_SPEC_HELP`).

Board coordinates are millimetres on the board plane (z = 0).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import cv2
import numpy as np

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
AUTO_SPEC_HELP = (
    "; where a board's images are given, checkerboard:auto:SQUARE_MM finds the corner count from "
    "them (checkerboard:auto: lengths in squares)"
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
