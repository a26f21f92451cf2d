"""What the board pairs showed: the corners found in both views of each pair (PairObservation),
the pairs left out and why (Rejected), and the detection job that makes them (detect_pairs).
The solve (calibration.py) and cross-validation start from these stored observations."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace

import cv2
import numpy as np

from stereorig.core.calibrate.boards import BoardSpec, Detection, detect, orient_pair
from stereorig.core.calibrate.boards.autosize import AutoBoard, find_board_size
from stereorig.core.errors import CalibrationError, SourceError
from stereorig.core.jobs import Progress

MIN_COMMON_CORNERS = 6


@dataclass(frozen=True)
class PairObservation:
    """The board's corners seen in one pair: ``ids`` index ``BoardSpec.object_points()``;
    ``left``/``right`` are (N, 2) pixels of those same corners."""

    index: int
    name: str
    ids: np.ndarray
    left: np.ndarray
    right: np.ndarray


@dataclass(frozen=True)
class Rejected:
    index: int
    name: str
    reason: str


@dataclass(frozen=True)
class Observations:
    board: BoardSpec
    image_size: tuple[int, int]
    pairs: tuple[PairObservation, ...]
    rejected: tuple[Rejected, ...] = ()
    camera_settings: dict | None = None  # what the cameras reported at capture, if known
    board_found: str = ""  # for checkerboard:auto, what the images said the board is

    def swapped(self) -> Observations:
        """The same pairs with left and right exchanged (for a rig whose cameras were swapped)."""
        return replace(self, pairs=tuple(replace(p, left=p.right, right=p.left) for p in self.pairs))

    def without(self, indices: Iterable[int]) -> Observations:
        drop = set(indices)
        return replace(self, pairs=tuple(p for p in self.pairs if p.index not in drop))


# -- detection -----------------------------------------------------------------------------
def _load(item) -> np.ndarray:
    if isinstance(item, np.ndarray):
        return item
    from stereorig.core.io.images import read_image

    return read_image(item, cv2.IMREAD_GRAYSCALE)


def _specific(reason: str) -> bool:
    """A detection reason worth passing on word for word (not "board not found")."""
    return bool(reason) and not reason.startswith(("board not found", "board not in view"))


def observe_pair(index: int, name: str, left_img, right_img, spec: BoardSpec, fast: bool = False):
    """Detect the board in both views: a PairObservation, or a Rejected with the reason."""
    dl = detect(left_img, spec, fast)
    dr = detect(right_img, spec, fast)
    if not dl.found and not dr.found:
        if dl.reason == dr.reason and _specific(dl.reason):  # e.g. the spec is a column short
            return Rejected(index, name, f"in both views, {dl.reason}")
        hint = (
            f" (is it {spec.cols}x{spec.rows}? a checkerboard's COLSxROWS counts inner corners)"
            if spec.kind == "checkerboard"
            else ""
        )
        return Rejected(index, name, "board found in neither view" + hint)
    for d, side in ((dl, "left"), (dr, "right")):
        if not d.found:
            why = f": {d.reason}" if _specific(d.reason) else ""
            return Rejected(index, name, f"board not found in the {side} view{why}")
    dr = orient_pair(spec, dl, dr)
    return _common(index, name, dl, dr)


def _common(index: int, name: str, dl: Detection, dr: Detection):
    ids, il, ir = np.intersect1d(dl.ids, dr.ids, assume_unique=True, return_indices=True)
    if len(ids) < MIN_COMMON_CORNERS:
        return Rejected(index, name, f"only {len(ids)} board corners seen in both views")
    return PairObservation(index, name, ids.astype(np.int32), dl.corners[il], dr.corners[ir])


def detect_pairs(items, spec: BoardSpec | AutoBoard, fast: bool = False):
    """Job: *items* is a sequence of (index, name, left, right) with images or paths. Returns
    Observations (pairs where the board was found in both views, and the rejected ones). With
    an AutoBoard (``checkerboard:auto``) the board's size is found from the images first
    (boards.autosize) and said in ``board_found``."""
    items = list(items)
    found = ""
    if isinstance(spec, AutoBoard):
        size = yield from find_board_size([(left, right) for _, _, left, right in items], spec)
        spec, found = size.spec, size.describe()
    pairs, rejected = [], []
    size = None
    for k, (index, name, left, right) in enumerate(items):
        yield Progress("detect", k / max(1, len(items)), f"finding the board in {name}")
        try:
            li, ri = _load(left), _load(right)
        except SourceError as e:
            rejected.append(Rejected(index, name, str(e)))
            continue
        if li.shape[:2] != ri.shape[:2]:
            rejected.append(Rejected(index, name, "the left and right images differ in size"))
            continue
        s = (li.shape[1], li.shape[0])
        if size is None:
            size = s
        elif s != size:
            rejected.append(
                Rejected(index, name, f"image size {s[0]}x{s[1]} differs from {size[0]}x{size[1]}")
            )
            continue
        r = observe_pair(index, name, li, ri, spec, fast)
        (pairs if isinstance(r, PairObservation) else rejected).append(r)
    yield Progress("detect", 1.0, f"board found in {len(pairs)} of {len(items)} pairs")
    if size is None:
        why = "; ".join(f"{r.name}: {r.reason}" for r in rejected[:3])
        msg = f"too few pairs: no usable image pair ({why})" if why else "no image pairs given"
        raise CalibrationError(msg)
    return Observations(spec, size, tuple(pairs), tuple(rejected), board_found=found)
