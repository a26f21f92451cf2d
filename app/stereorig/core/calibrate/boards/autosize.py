"""A checkerboard that names its own size: ``checkerboard:auto:25`` (or ``checkerboard:auto``)
leaves the inner-corner count out, and :func:`find_board_size` reads it from the images.

How: OpenCV's sector-based detector, asked for a 3x3 board that may be larger
(cv2.findChessboardCornersSBWithMeta with CALIB_CB_LARGER), reports the grid it grew to in
each view — often the whole board, sometimes a part of it (on the 752x480 rig, 9 of its 20
left views gave the full 11x8). Those sizes are the candidates, the largest seen in at least
10 % of the views first; each is tried with the classic detector and the checks of
``detection`` (not cut by the image edge, no more corners beyond the grid's sides, every corner
a chessboard corner) on the images, and the one found in the most views wins (ties: the larger
board). A sub-grid of the board fails the "more corners beyond a side" check, so it cannot win.

Sizes are canonical: the larger count first (9x6, never 6x9). OpenCV finds a 9x6 board held
upright (portrait) with the pattern (9, 6) too, with 9 corners per row along the board's long
side, so every view, landscape or portrait, gets the same corner numbering (up to the 180°
turn that ``orient_pair`` resolves) and the calibration is one board's.

The square size cannot be seen: it stays the user's; without it, lengths are in squares.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass

import cv2
import numpy as np

from stereorig.core.calibrate.boards.detection import _grid_continues, _saddle_scores, _touches_border
from stereorig.core.calibrate.boards.spec import BoardSpec
from stereorig.core.colour import to_gray
from stereorig.core.errors import BoardError
from stereorig.core.jobs import Progress

AUTO_MAX_WIDTH = 800  # px; wider views are searched shrunk to this width
MAX_CANDIDATES = 4  # board sizes tried with the classic detector
MAX_VOTE_VIEWS = 16  # views the sector-based detector proposes a size from
MAX_TRIAL_VIEWS = 8  # views each candidate is tried on (then the winner on every pair)
MIN_VOTE_FRACTION = 0.1  # of those views: a grid seen less often is not taken for the board
MAX_CORNERS_PER_SIDE = 40


@dataclass(frozen=True)
class AutoBoard:
    """A checkerboard of unknown inner-corner count; *square_mm* None: lengths in squares."""

    square_mm: float | None = None

    def to_spec(self) -> str:
        return "checkerboard:auto" + (f":{self.square_mm:g}" if self.square_mm else "")

    def board(self, cols: int, rows: int) -> BoardSpec:
        return BoardSpec("checkerboard", cols, rows, self.square_mm or 1.0)


def parse_auto(text: str) -> AutoBoard | None:
    """``checkerboard:auto[:SQUARE_MM]`` as an AutoBoard; None for any other text."""
    m = re.fullmatch(r"\s*checkerboard\s*:\s*auto\s*(?::\s*([^:]*?)\s*)?", str(text), re.IGNORECASE)
    if not m:
        return None
    if m[1] is None or m[1] == "":
        return AutoBoard(None)
    try:
        sq = float(m[1])
    except ValueError:
        sq = float("nan")
    if not (sq > 0 and np.isfinite(sq)):
        raise BoardError(
            f"cannot read the square size in '{text}': use checkerboard:auto:SQUARE_MM, "
            "e.g. checkerboard:auto:25"
        )
    return AutoBoard(sq)


@dataclass(frozen=True)
class SizeFound:
    """What find_board_size found: the board (inner corners, larger count first), in how many
    of the pairs it was found in both views, and the spec to calibrate with."""

    cols: int
    rows: int
    pairs_found: int
    pairs: int
    spec: BoardSpec
    square_given: bool

    def describe(self) -> str:
        s = (
            f"found a {self.cols}x{self.rows} board (inner corners) in {self.pairs_found} of "
            f"{self.pairs} pairs"
        )
        if self.square_given:
            return s + f"; {self.spec.square_mm:g} mm squares"
        return s + "; no square size given: lengths (the baseline, distances) are in squares"


def _shrunk(gray: np.ndarray) -> tuple[np.ndarray, float]:
    scale = min(1.0, AUTO_MAX_WIDTH / gray.shape[1])
    if scale == 1.0:
        return gray, 1.0
    return cv2.resize(gray, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA), scale


def grid_size(gray: np.ndarray) -> tuple[int, int] | None:
    """The grid (canonical: larger count first) OpenCV's sector-based detector grows from a 3x3
    seed in this view, or None. (Its exhaustive search, CALIB_CB_EXHAUSTIVE, found the whole
    board no more often on the real sets and took 3x as long.)"""
    ok, _, meta = cv2.findChessboardCornersSBWithMeta(gray, (3, 3), cv2.CALIB_CB_LARGER)
    if ok and meta is not None and meta.ndim == 2:
        r, c = meta.shape
        return (max(r, c), min(r, c))
    return None


def board_in_view(gray: np.ndarray, pattern: tuple[int, int]) -> bool:
    """Whether exactly this board (inner corners, either way round) is in the view: the classic
    detector finds it, and it passes detection's checks (not cut by the image edge, every corner
    a chessboard corner, no further corners beyond any side)."""
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
    ok, corners = cv2.findChessboardCorners(gray, pattern, flags)
    if not ok:
        return False
    c = corners.reshape(-1, 2).astype(np.float32)
    if _touches_border(c, gray.shape, pattern[0]):
        return False
    if _saddle_scores(gray, c, pattern).min() < 0.5:
        return False
    return not _grid_continues(gray, c, pattern)


def _load_gray(item) -> np.ndarray:
    if isinstance(item, np.ndarray):
        return to_gray(item)
    from stereorig.core.io.images import read_image

    return read_image(item, cv2.IMREAD_GRAYSCALE)


def candidates(votes: Counter, views: int) -> list[tuple[int, int]]:
    """The sizes worth trying, most seen first: the grids not contained in a larger one seen
    as often as MIN_VOTES (OpenCV's grid grows to part of the board as often as to all of it,
    never past it; a grid seen once may be a stray), then the others."""
    need = max(2, int(np.ceil(MIN_VOTE_FRACTION * views)))
    common = [s for s, n in votes.items() if n >= need] or list(votes)

    def contained(s):
        return any(t != s and t[0] >= s[0] and t[1] >= s[1] for t in common)

    order = sorted(votes, key=lambda s: (votes[s], s[0] * s[1]), reverse=True)
    top = [s for s in order if s in common and not contained(s)]
    return (top + [s for s in order if s not in top])[:MAX_CANDIDATES]


def find_board_size(pairs, board: AutoBoard | None = None):
    """Job: the checkerboard's inner-corner count from image *pairs* ((left, right) images or
    paths). Returns a SizeFound; raises BoardError when no board is found in any of them."""
    board = board or AutoBoard()
    pairs = list(pairs)
    views: list[tuple[np.ndarray | None, np.ndarray | None]] = []
    for k, (left, right) in enumerate(pairs):
        yield Progress("board size", 0.2 * k / max(1, len(pairs)), f"reading pair {k + 1}")
        pair = []
        for item in (left, right):
            try:
                g, _ = _shrunk(_load_gray(item))
            except Exception:  # an unreadable image: detect_pairs says so, pair by pair
                g = None
            pair.append(g)
        views.append((pair[0], pair[1]))
    grays = [g for pair in views for g in pair if g is not None]
    sample = _spread(grays, MAX_VOTE_VIEWS)
    votes: Counter = Counter()
    for k, g in enumerate(sample):
        yield Progress("board size", 0.2 + 0.4 * k / max(1, len(sample)), "looking for the board's grid")
        s = grid_size(g)
        if s is not None and s[0] != s[1] and s[0] <= MAX_CORNERS_PER_SIDE:
            votes[s] += 1
    if not votes:
        raise BoardError(
            "no checkerboard found in the images, so its size could not be found (give it: "
            "checkerboard:COLSxROWS:SQUARE_MM, counting inner corners)"
        )
    trial = _spread(grays, MAX_TRIAL_VIEWS)
    best, best_score = None, 0
    for n, size in enumerate(candidates(votes, len(sample))):
        yield Progress("board size", 0.6 + 0.2 * n / MAX_CANDIDATES, f"trying a {size[0]}x{size[1]} board")
        score = sum(board_in_view(g, size) for g in trial)
        if score > best_score or (
            score == best_score and best and score and size[0] * size[1] > best[0] * best[1]
        ):
            best, best_score = size, score
        if best_score >= 0.5 * len(trial):  # found in half the views: the candidates after it are smaller
            break
    if best is None:
        raise BoardError(
            "no whole checkerboard found in the images (boards cut by the image edge do not "
            "tell their size); give its size: checkerboard:COLSxROWS:SQUARE_MM, counting inner corners"
        )
    found = 0
    for k, (gl, gr) in enumerate(views):
        yield Progress("board size", 0.8 + 0.2 * k / max(1, len(views)), f"checking pair {k + 1}")
        found += gl is not None and gr is not None and board_in_view(gl, best) and board_in_view(gr, best)
    cols, rows = best
    yield Progress("board size", 1.0, f"found a {cols}x{rows} board")
    return SizeFound(cols, rows, int(found), len(pairs), board.board(cols, rows), board.square_mm is not None)


def _spread(items: list, n: int) -> list:
    if len(items) <= n:
        return list(items)
    return [items[i] for i in np.linspace(0, len(items) - 1, n).round().astype(int)]


def parse_board_request(text: str) -> BoardSpec | AutoBoard:
    """A board spec, or ``checkerboard:auto[:SQUARE_MM]`` (the count to be found)."""
    from stereorig.core.calibrate.boards.spec import parse_board_spec

    auto = parse_auto(text)
    return auto if auto is not None else parse_board_spec(text)
