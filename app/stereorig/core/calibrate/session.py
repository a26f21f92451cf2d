"""A capture session: a folder the technician owns, ``left/NN.png``, ``right/NN.png`` and a
manifest ``session.json`` with the board and every kept pair's corners. Images are written
before the manifest, each atomically, so a killed program loses no pair it reported as kept."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import cv2
import numpy as np

from stereorig.core.atomic import atomic_write_files, atomic_write_text, encode_image, write_error
from stereorig.core.calibrate.boards import BoardSpec, parse_board_spec
from stereorig.core.calibrate.observations import Observations, PairObservation, observe_pair
from stereorig.core.calibrate.quality import (
    QualityLimits,
    board_edge_sharpness,
    coverage,
    is_near_duplicate,
    motion_px,
    sample_params,
)
from stereorig.core.errors import SessionError, StereorigError, WriteError

MANIFEST = "session.json"
SESSION_VERSION = 1
MAX_MANIFEST_BYTES = 64 * 1024 * 1024


@dataclass(frozen=True)
class PairRecord:
    index: int
    left: str  # relative to the session folder, POSIX
    right: str
    timestamp: float
    ids: np.ndarray
    corners_left: np.ndarray
    corners_right: np.ndarray
    params: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def to_json(self) -> dict:
        return {
            "index": self.index,
            "left": self.left,
            "right": self.right,
            "timestamp": self.timestamp,
            "ids": self.ids.astype(int).tolist(),
            "corners_left": np.round(self.corners_left.astype(float), 4).tolist(),
            "corners_right": np.round(self.corners_right.astype(float), 4).tolist(),
            "params": [round(float(v), 5) for v in self.params],
        }


@dataclass(frozen=True)
class AddResult:
    """What add_pair decided about one shot (the Capture page draws it)."""

    accepted: bool
    reason: str
    record: PairRecord | None
    corners_left: np.ndarray | None
    corners_right: np.ndarray | None
    coverage: dict
    params: tuple | None = None


def _safe_rel(folder: Path, rel: str) -> Path:
    p = PurePosixPath(str(rel))
    if p.is_absolute() or ".." in p.parts or not p.parts or "\\" in str(rel):
        raise SessionError(f"the manifest points outside the session folder: '{rel}'")
    return folder / Path(*p.parts)


class Session:
    def __init__(self, folder: Path, board: BoardSpec, image_size=None, source: str = ""):
        self.folder = Path(folder)
        self.board = board
        self.image_size = tuple(image_size) if image_size else None
        self.source = source
        self.pairs: list[PairRecord] = []
        self.excluded: set[int] = set()  # pairs left out of the calibration (kept on disk)
        self.limits = QualityLimits()
        self._prev_corners = None
        self.camera_settings: dict | None = None  # what the cameras reported for the first pair kept

    # -- files --------------------------------------------------------------------------------
    @classmethod
    def create(cls, folder: str | Path, board: BoardSpec, source: str = "") -> Session:
        folder = Path(folder)
        if (folder / MANIFEST).exists():
            s = cls.open(folder)
            if s.board != board:
                raise SessionError(
                    f"{folder} already holds a session with the board {s.board.to_spec()}; choose "
                    "another folder or the same board"
                )
            return s
        s = cls(folder, board, source=source)
        try:
            (folder / "left").mkdir(parents=True, exist_ok=True)
            (folder / "right").mkdir(parents=True, exist_ok=True)
        except OSError as e:  # a read-only disk, a folder not ours: one sentence
            raise write_error(e, folder) or e from None
        s.save()
        return s

    @classmethod
    def open(cls, folder: str | Path) -> Session:
        folder = Path(folder)
        path = folder / MANIFEST
        try:
            if path.stat().st_size > MAX_MANIFEST_BYTES:
                raise SessionError(f"{path} is too large to be a session manifest")
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise SessionError(f"{folder} is not a stereorig session (no {MANIFEST})") from None
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise SessionError(f"{path} is damaged ({e}); the images in left/ and right/ are kept") from None
        if not isinstance(data, dict):
            raise SessionError(f"{path} is not a session manifest")
        if data.get("version") != SESSION_VERSION:
            raise SessionError(
                f"{path} has an unknown version {data.get('version')!r} "
                f"(this stereorig reads {SESSION_VERSION})"
            )
        try:
            board = parse_board_spec(data["board"])
            s = cls(folder, board, data.get("image_size"), str(data.get("source", "")))
            seen = set()
            for p in data.get("pairs", []):
                idx = int(p["index"])
                if idx in seen:
                    raise SessionError(f"{path} lists pair {idx} twice")
                seen.add(idx)
                _safe_rel(folder, p["left"])
                _safe_rel(folder, p["right"])
                ids = np.asarray(p["ids"], np.int32)
                cl = np.asarray(p["corners_left"], np.float32).reshape(-1, 2)
                cr = np.asarray(p["corners_right"], np.float32).reshape(-1, 2)
                if (
                    not (len(ids) == len(cl) == len(cr))
                    or np.any(ids < 0)
                    or np.any(ids >= board.corner_count)
                ):
                    raise SessionError(f"{path}: the corners of pair {idx} do not match the board")
                if not (np.all(np.isfinite(cl)) and np.all(np.isfinite(cr))):
                    raise SessionError(f"{path}: the corners of pair {idx} are not finite numbers")
                params = tuple(float(v) for v in p.get("params", (0, 0, 0, 0)))[:4]
                s.pairs.append(
                    PairRecord(idx, p["left"], p["right"], float(p.get("timestamp", 0)), ids, cl, cr, params)
                )
            excluded = data.get("excluded", [])
            if not isinstance(excluded, list):
                raise SessionError(f"{path}: 'excluded' should be a list of pair numbers")
            s.excluded = {int(i) for i in excluded} & seen
            cs = data.get("camera_settings")
            if isinstance(cs, dict):
                from stereorig.core.camera_settings import clean

                s.camera_settings = {side: clean(cs.get(side)) for side in ("left", "right")}
        except StereorigError:
            raise
        except (KeyError, TypeError, ValueError) as e:
            raise SessionError(f"{path} is damaged (bad entry: {e})") from None
        return s

    def to_json(self) -> dict:
        return {
            "version": SESSION_VERSION,
            "generator": "stereorig",
            "board": self.board.to_spec(),
            "image_size": list(self.image_size) if self.image_size else None,
            "source": self.source,
            "pairs": [p.to_json() for p in self.pairs],
            "excluded": sorted(self.excluded),
            **({"camera_settings": self.camera_settings} if self.camera_settings else {}),
        }

    def save(self):
        atomic_write_text(self.folder / MANIFEST, json.dumps(self.to_json(), indent=1))

    def path(self, rel: str) -> Path:
        return _safe_rel(self.folder, rel)

    # -- pairs --------------------------------------------------------------------------------
    def next_index(self) -> int:
        return max((p.index for p in self.pairs), default=0) + 1

    def coverage(self) -> dict:
        return coverage([p.params for p in self.pairs])

    def add_pair(
        self,
        left: np.ndarray,
        right: np.ndarray,
        timestamp: float | None = None,
        check_quality: bool = True,
        prev_left_corners: np.ndarray | None = None,
    ) -> AddResult:
        """Detect the board in both views and, if the pair is good, save it at once."""
        size = (left.shape[1], left.shape[0])
        if self.image_size is None:
            self.image_size = size
        elif tuple(self.image_size) != size:
            return self._reject(
                f"image size {size[0]}x{size[1]} differs from the session's "
                f"{self.image_size[0]}x{self.image_size[1]}"
            )
        idx = self.next_index()
        obs = observe_pair(idx, f"pair {idx}", left, right, self.board)
        if not isinstance(obs, PairObservation):
            return self._reject(obs.reason)
        params = sample_params(obs.left, self.board, size, obs.ids)
        if check_quality:
            gl = cv2.cvtColor(left, cv2.COLOR_BGR2GRAY) if left.ndim == 3 else left
            gr = cv2.cvtColor(right, cv2.COLOR_BGR2GRAY) if right.ndim == 3 else right
            sharp = min(board_edge_sharpness(gl, obs.left), board_edge_sharpness(gr, obs.right))
            if sharp < self.limits.min_edge_sharpness:
                return self._reject(
                    f"board blurred (edge sharpness {sharp:.2f} < {self.limits.min_edge_sharpness})", obs
                )
            if prev_left_corners is not None and len(obs.ids) == len(prev_left_corners):
                m = motion_px(obs.left, prev_left_corners)
                if m > self.limits.max_motion_px:
                    return self._reject(f"board moved during the shot ({m:.1f} px)", obs)
            if is_near_duplicate(params, [p.params for p in self.pairs], self.limits.duplicate_distance):
                return self._reject("too close to a pose already taken: move or tilt the board", obs)
        rel_l, rel_r = f"left/{idx:02d}.png", f"right/{idx:02d}.png"
        try:  # both images or neither (a full disk had left half of left/03.png behind)
            pair = ((rel_l, left), (rel_r, right))
            atomic_write_files({self.path(r): encode_image(r, im) for r, im in pair})
        except WriteError as e:
            raise e.with_kept(self._kept()) from e
        rec = PairRecord(
            idx,
            rel_l,
            rel_r,
            time.time() if timestamp is None else float(timestamp),
            obs.ids,
            obs.left,
            obs.right,
            params,
        )
        self.pairs.append(rec)
        try:
            self.save()
        except WriteError as e:  # the manifest could not list it: the pair goes, the old manifest stays
            self.pairs.remove(rec)
            for rel in (rel_l, rel_r):
                self.path(rel).unlink(missing_ok=True)
            raise e.with_kept(self._kept()) from e
        return AddResult(True, "kept", rec, obs.left, obs.right, self.coverage(), params)

    def _kept(self) -> str:
        """What a failed write leaves, for its sentence."""
        return (
            f"{len(self.pairs)} pairs kept in {self.folder} (its manifest lists them: capture into it again "
            "to go on)"
        )

    def _reject(self, reason: str, obs: PairObservation | None = None) -> AddResult:
        return AddResult(
            False,
            reason,
            None,
            None if obs is None else obs.left,
            None if obs is None else obs.right,
            self.coverage(),
        )

    def delete_pair(self, index: int):
        """Forget a pair; its images move to ``deleted/`` rather than being destroyed."""
        rec = next((p for p in self.pairs if p.index == index), None)
        if rec is None:
            raise SessionError(f"there is no pair {index} in this session")
        self.pairs.remove(rec)
        self.excluded.discard(index)
        self.save()
        trash = self.folder / "deleted"
        trash.mkdir(exist_ok=True)
        for rel in (rec.left, rec.right):
            src = self.path(rel)
            if src.exists():
                src.replace(trash / f"{Path(rel).parent.name}_{Path(rel).name}")

    def import_pairs(self, pairs):
        """Job: copy image pairs (paths) into the session, keeping those where the board is
        found in both views (no quality filtering: they are someone's chosen set)."""
        from stereorig.core.io.images import read_image
        from stereorig.core.jobs import Progress

        results = []
        had_pairs = bool(self.pairs)
        for k, (lp, rp) in enumerate(pairs):
            yield Progress("import", k / max(1, len(pairs)), f"importing {Path(lp).name}")
            try:
                li, ri = read_image(lp), read_image(rp)
            except StereorigError as e:
                results.append((lp, AddResult(False, str(e), None, None, None, self.coverage())))
                continue
            if li.shape[:2] != ri.shape[:2]:
                results.append((lp, self._reject("the left and right images differ in size")))
                continue
            results.append((lp, self.add_pair(li, ri, check_quality=False)))
        if any(r.accepted for _, r in results):
            # where the pairs came from, not the live source of the moment (the report said
            # "synthetic rig 640x480" for OpenCV's photos)
            came = f"imported from {Path(pairs[0][0]).parent}"
            if came not in self.source:
                self.source = f"{self.source}; {came}" if had_pairs and self.source else came
                self.save()
        yield Progress("import", 1.0, "done")
        return results

    def set_excluded(self, indices) -> None:
        """Leave these pairs out of the calibration (the manifest remembers it)."""
        known = {p.index for p in self.pairs}
        unknown = sorted(set(indices) - known)
        if unknown:
            raise SessionError(f"there is no pair {unknown[0]} in this session")
        self.excluded = set(indices)
        self.save()

    def observations(self) -> Observations:
        """The stored corners, ready for calibrate() — no re-detection."""
        if self.image_size is None:
            raise SessionError("the session has no pairs yet")
        pairs = tuple(
            PairObservation(p.index, f"pair {p.index}", p.ids, p.corners_left, p.corners_right)
            for p in self.pairs
        )
        return Observations(self.board, tuple(self.image_size), pairs, camera_settings=self.camera_settings)
