"""The Rig itself: the state every front end shares (see the package docstring); its
source and live loop, and its calibration, are the mixins beside it."""

from __future__ import annotations

from pathlib import Path

from stereorig.core.acquire.frames import FrameSource
from stereorig.core.acquire.live import Processor, SourceReader
from stereorig.core.calibrate.boards import BoardSpec
from stereorig.core.calibrate.session import AddResult, Session
from stereorig.core.depth.matching import MatcherParams, preset
from stereorig.core.depth.rangecheck import RangeRow
from stereorig.core.errors import SessionError, StereorigError
from stereorig.core.rig.calibration import CalibrationState
from stereorig.core.rig.events import (
    ACCURACY_TARGET_RANGE_PCT,
    DEFAULT_ACCURACY_TARGET_PCT,
    DEFAULT_WORKING_DISTANCE_M,
    MISALIGNMENT_KEYS,
    SAME_DISTANCE_M,
    WORKING_DISTANCE_RANGE_M,
    RigEvents,
)
from stereorig.core.rig.source import SourceLoop


class Rig(SourceLoop, CalibrationState):
    """The workflow's state and its one live loop. ``sync=True``: no threads, see :meth:`step`.
    ``nice`` > 0 runs the consumers' workers below the caller's priority (Linux)."""

    def __init__(self, *, sync: bool = False, nice: int = 0):
        self.events = RigEvents()
        self.sync = sync
        self.nice = nice
        self.source: FrameSource | None = None
        self.source_spec: dict = {}
        self.reader: SourceReader | None = None
        self._consumers: dict[str, Processor] = {}
        self._reported_error = ""
        self.calibration = None  # StereoCalibration
        self.geometry = None  # RectifyGeometry of the current calibration
        self.calibration_path: Path | None = None
        self.calibration_origin = ""  # in words: a file name, "solved in this session", ...
        self.outcome = None  # CalibrationOutcome of the last calibration run (workflow.py)
        self.session: Session | None = None
        self.matcher: MatcherParams = preset("fast")
        self.misalignment: dict = dict.fromkeys(MISALIGNMENT_KEYS, 0.0)
        self.range_rows: tuple[RangeRow, ...] = ()
        self.range_rows_calibration = None  # the calibration the newest rows were measured with
        self.working_distance_m = DEFAULT_WORKING_DISTANCE_M  # where the technician will measure
        self.accuracy_target_pct = DEFAULT_ACCURACY_TARGET_PCT  # depth σ the capture aims at there

    # -- session ---------------------------------------------------------------------------
    def set_session(self, session: Session | None):
        self.session = session
        o = self.outcome
        if (
            o is not None
            and o.session_folder
            and (session is None or not _same_folder(Path(o.session_folder), session.folder))
        ):
            self._clear_outcome()  # its pairs are another session's: its verdict is not this one's
        self.events.sessionChanged.emit(session)

    def open_session(self, folder: str | Path) -> Session:
        """Open the session in *folder* (SessionError if it holds none) and make it current."""
        s = Session.open(folder)
        self.set_session(s)
        return s

    def use_session_folder(self, folder: str | Path, board: BoardSpec) -> Session:
        """The session in *folder*: opened if the folder holds one, else a new empty one for
        *board* (written when its first pair is kept). It becomes current at once."""
        folder = Path(folder).expanduser()
        s = self.session
        if s is not None and _same_folder(s.folder, folder):
            if s.board != board:
                if s.pairs:
                    raise SessionError(
                        f"{folder} already holds a session with the board {s.board.to_spec()}; choose "
                        "another folder or the same board"
                    )
                s.board = board
                self.events.sessionChanged.emit(s)
            return s
        if (folder / "session.json").exists():
            return self.open_session(folder)
        s = Session(folder, board, source=self.source.name if self.source is not None else "")
        self.set_session(s)
        return s

    def _require_session(self) -> Session:
        if self.session is None:
            raise SessionError("there is no session: choose a session folder on the Capture step")
        return self.session

    def add_pair(self, left, right, **kw) -> AddResult:
        """Judge a shot for the current session and keep it if good (see Session.add_pair).
        Safe in a worker thread; pairsChanged follows a kept pair."""
        s = self._require_session()
        if s.camera_settings is None and not s.pairs and self.source is not None:
            s.camera_settings = self.source.camera_settings()  # they travel to the calibration
        res = s.add_pair(left, right, **kw)
        if res.accepted:
            self.events.pairsChanged.emit(s)
        return res

    def delete_pair(self, index: int):
        s = self._require_session()
        s.delete_pair(index)
        self.events.pairsChanged.emit(s)

    def import_pairs(self, pairs):
        """Job: copy image pairs (paths) into the current session; pairsChanged at the end."""
        s = self._require_session()
        results = yield from s.import_pairs(pairs)
        self.events.pairsChanged.emit(s)
        return results

    @property
    def excluded(self) -> frozenset:
        return frozenset(self.session.excluded) if self.session is not None else frozenset()

    def exclude_pairs(self, indices):
        """Leave these pairs of the current session out of the calibration (remembered in its
        manifest, so they belong to that session and to no other)."""
        s = self._require_session()
        s.set_excluded(set(s.excluded) | set(indices))
        self.events.pairsChanged.emit(s)

    def bring_back_excluded(self):
        s = self._require_session()
        s.set_excluded(set())
        self.events.pairsChanged.emit(s)

    # -- matcher, synthetic rig ------------------------------------------------------------
    def set_matcher(self, params: MatcherParams):
        if params != self.matcher:
            self.matcher = params
            self.events.matcherChanged.emit(params)

    def _store_misalignment(self, values: dict) -> bool:
        new = dict(self.misalignment)
        new.update({k: float(v) for k, v in values.items() if k in MISALIGNMENT_KEYS})
        changed = new != self.misalignment
        self.misalignment = new
        return changed

    def set_misalignment(self, **values):
        """The synthetic rig's right-camera misalignment (roll_deg, pitch_deg, toe_in_deg,
        vertical_offset_mm); applied to the running synthetic rig before its next frame."""
        unknown = set(values) - set(MISALIGNMENT_KEYS)
        if unknown:
            raise ValueError(f"unknown misalignment keys {sorted(unknown)}")
        if not self._store_misalignment(values):
            return
        if self.synthetic is not None:
            self.synthetic.request(**self.misalignment)
            self.source_spec["misalignment"] = dict(self.misalignment)
        self.events.syntheticChanged.emit(dict(self.misalignment))

    def show_synthetic_board(self, spec: str | None, hold_s: float = 1.0):
        """On the synthetic rig, move a board (or none) through the scene, a pose per *hold_s*."""
        rig = self.synthetic
        if rig is None:
            return
        if spec is None and not rig.config.board:
            return
        rig.request(board=spec, board_period=max(1, int(round(rig.fps * hold_s))))

    def set_working_distance(self, metres: float):
        """The distance the rig will measure at (m): what cross-validation and the capture's
        "enough samples" judge the calibration at."""
        metres = float(metres)
        lo, hi = WORKING_DISTANCE_RANGE_M
        if not lo <= metres <= hi:
            raise ValueError(f"a working distance of {metres:g} m is outside {lo:g}-{hi:g} m")
        if metres != self.working_distance_m:
            self.working_distance_m = metres
            self.events.workingDistanceChanged.emit(metres)

    def set_accuracy_target(self, percent: float):
        """The depth σ (% of the distance) the capture aims at, at the working distance."""
        percent = float(percent)
        lo, hi = ACCURACY_TARGET_RANGE_PCT
        if not lo <= percent <= hi:
            raise ValueError(f"a depth accuracy target of {percent:g} % is outside {lo:g}-{hi:g} %")
        if percent != self.accuracy_target_pct:
            self.accuracy_target_pct = percent
            self.events.accuracyTargetChanged.emit(percent)

    # -- settings the rig owns ---------------------------------------------------------------
    def settings(self) -> dict:
        """The rig's own settings as JSON values (the window's settings file keeps them): the
        matcher, the working distance and the accuracy target."""
        return {
            "matcher": self.matcher.to_dict(),
            "working_distance_m": self.working_distance_m,
            "accuracy_target_pct": self.accuracy_target_pct,
        }

    def restore_settings(self, s: dict) -> list[str]:
        """Apply saved settings; a value that is missing keeps the current one, a bad one is
        skipped with a sentence (returned), never an exception."""
        problems = []
        if not isinstance(s, dict):
            return problems
        if isinstance(s.get("matcher"), dict):
            try:
                self.set_matcher(MatcherParams.from_dict(s["matcher"]))
            except (StereorigError, ValueError, TypeError, KeyError) as e:
                problems.append(f"saved matcher settings ignored: {e}")
        for key, setter in (
            ("working_distance_m", self.set_working_distance),
            ("accuracy_target_pct", self.set_accuracy_target),
        ):
            v = s.get(key)
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                try:
                    setter(v)
                except ValueError as e:
                    problems.append(f"saved setting ignored: {e}")
        return problems

    # -- range check -----------------------------------------------------------------------
    def add_range_rows(self, rows) -> tuple[int, int]:
        """Add rows; a row at a distance already in the table replaces that row (a second run
        measures the same distances again, it does not add copies). Returns (added, replaced)."""
        table = list(self.range_rows)
        self.range_rows_calibration = self.calibration
        added = replaced = 0
        for r in rows:
            same = [i for i, old in enumerate(table) if abs(old.real_m - r.real_m) < SAME_DISTANCE_M]
            for i in reversed(same):
                del table[i]
            replaced += bool(same)
            added += not same
            table.append(r)
        self._set_rows(table)
        return added, replaced

    def delete_range_rows(self, indices):
        drop = set(indices)
        self._set_rows([r for i, r in enumerate(self.range_rows) if i not in drop])

    def clear_range_rows(self):
        self._set_rows([])

    def _set_rows(self, rows):
        self.range_rows = tuple(sorted(rows, key=lambda r: r.real_m))
        self.events.rangeRowsChanged.emit(self.range_rows)

    # -- end -------------------------------------------------------------------------------
    def shutdown(self, timeout: float = 2.0) -> bool:
        """Stop every thread and release the source (within *timeout*)."""
        ok = self.stop_source(timeout)
        for key in list(self._consumers):
            self.stop_consumer(key)
        return ok


def _same_folder(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve()
    except OSError:
        return str(a) == str(b)
