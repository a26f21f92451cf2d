"""Calibration targets: checkerboard and ChArUco specs, corner detection, printable boards.

Board coordinates are millimetres on the board plane (z = 0); image corners are pixels.

The package: ``spec`` (BoardSpec, parse_board_spec, BOARD_SPEC_HELP, ARUCO_DICTS),
``detection`` (detect, Detection, orient_pair, refine_corners; ChArUco in ``charuco``),
``autosize`` (checkerboard:auto: AutoBoard, find_board_size, parse_board_request) and
``printing`` (render_board, PAPER_MM); their public names are re-exported here.
"""

from stereorig.core.calibrate.boards.autosize import (
    AutoBoard,
    SizeFound,
    find_board_size,
    parse_auto,
    parse_board_request,
)
from stereorig.core.calibrate.boards.detection import (
    GRID_CONTINUES_SCORE,
    SUBPIX_BLUR_MIN_SPACING,
    SUBPIX_BLUR_SIGMA,
    SUBPIX_MAX_HALF_WINDOW,
    SUBPIX_WINDOW_FRACTION,
    Detection,
    detect,
    orient_pair,
    refine_corners,
)
from stereorig.core.calibrate.boards.printing import PAPER_MM, render_board
from stereorig.core.calibrate.boards.spec import ARUCO_DICTS, BOARD_SPEC_HELP, BoardSpec, parse_board_spec

__all__ = [
    "ARUCO_DICTS",
    "AutoBoard",
    "SizeFound",
    "find_board_size",
    "parse_auto",
    "parse_board_request",
    "BOARD_SPEC_HELP",
    "GRID_CONTINUES_SCORE",
    "PAPER_MM",
    "SUBPIX_BLUR_MIN_SPACING",
    "SUBPIX_BLUR_SIGMA",
    "SUBPIX_MAX_HALF_WINDOW",
    "SUBPIX_WINDOW_FRACTION",
    "BoardSpec",
    "Detection",
    "detect",
    "orient_pair",
    "parse_board_spec",
    "refine_corners",
    "render_board",
]
