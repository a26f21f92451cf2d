"""The rig model: one Qt-free object that owns the workflow's state.

A script, the command line, the benchmarks and the window all drive the same :class:`Rig`:
the frame source and its reader thread, the live loop (consumers with one-slot inboxes), the
current calibration and the file it came from, the current capture session with its excluded
pairs, the matcher parameters, the synthetic rig's misalignment and the range-check table.
Every change is announced on ``rig.events`` (psygnal signals, no Qt):

=====================  ==========================  =============================================
signal                 argument                    emitted when
=====================  ==========================  =============================================
``sourceChanged``      source name (str)           a source was started (or "" when stopped)
``sourceFailed``       message (str)               the source reported an error or stalled
``sourceRecovered``    –                           frames flow again after a stall
``calibrationChanged`` StereoCalibration or None   a calibration was solved, loaded or cleared
``outcomeChanged``     CalibrationOutcome or None  a calibration run's outcome became current, was
                                                   re-judged, or no longer belongs (another session,
                                                   a calibration loaded from a file)
``sessionChanged``     Session or None             another session was opened or started
``pairsChanged``       Session                     pairs were kept, deleted, imported or excluded
``matcherChanged``     MatcherParams               the matcher parameters changed
``syntheticChanged``   misalignment (dict)         the synthetic rig's misalignment changed
``rangeRowsChanged``   rows (tuple of RangeRow)    range-check rows were added, replaced, deleted
``workingDistanceChanged`` metres (float)          the distance the rig will measure at changed
``accuracyTargetChanged``  percent (float)         the depth accuracy the capture aims at changed
``healthRecorded``     history (list of dict)      a health check was stored beside the calibration
``resultReady``        consumer key (str)          a consumer published a result (worker thread)
=====================  ==========================  =============================================

Signals are emitted in the thread that made the change; ``resultReady`` and the ``pairsChanged``
of a shot come from worker threads. The GUI delivers them on its own thread (one adapter).

``Rig(sync=True)`` runs no threads: :meth:`Rig.step` reads one frame and runs every consumer
on it in the caller's thread, so tests are exact and need no waiting.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from psygnal import Signal, SignalGroup

from stereorig.core.acquire.live import Processor, SourceReader
from stereorig.core.acquire.sources import FrameSource, StereoFrame
from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.boards import BoardSpec
from stereorig.core.calibrate.session import AddResult, Session
from stereorig.core.depth.matching import MatcherParams, preset
from stereorig.core.depth.rangecheck import RangeRow
from stereorig.core.errors import SessionError
from stereorig.core.model import same_calibration

MISALIGNMENT_KEYS = ("roll_deg", "pitch_deg", "toe_in_deg", "vertical_offset_mm")
SAME_DISTANCE_M = 5e-4  # range rows closer than this are the same tape distance
TRUE_CALIBRATION = "true calibration of the synthetic rig"
# the settings the rig owns, with their valid ranges, declared once: the widgets' spin boxes,
# the command line and the settings file read them from here
DEFAULT_WORKING_DISTANCE_M = 2.0
WORKING_DISTANCE_RANGE_M = (0.05, 100.0)  # where the technician will measure
DEFAULT_ACCURACY_TARGET_PCT = 0.5
ACCURACY_TARGET_RANGE_PCT = (0.001, 50.0)  # the depth σ the capture aims at, % of the distance


class RigEvents(SignalGroup):
    """The rig's signals; see the module docstring for when each is emitted."""

    sourceChanged = Signal(str)
    sourceFailed = Signal(str)
    sourceRecovered = Signal()
    calibrationChanged = Signal(object)
    outcomeChanged = Signal(object)
    sessionChanged = Signal(object)
    pairsChanged = Signal(object)
    matcherChanged = Signal(object)
    syntheticChanged = Signal(dict)
    rangeRowsChanged = Signal(tuple)
    workingDistanceChanged = Signal(float)
    accuracyTargetChanged = Signal(float)
    healthRecorded = Signal(list)
    resultReady = Signal(str)


class Rig:
    """The workflow's state and its one live loop. ``sync=True``: no threads, see :meth:`step`.
    ``nice`` > 0 runs the consumers' workers below the caller's priority (Linux)."""

    STALL_S = 0.8  # a stalled source is reported within a second of its last frame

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

    # -- source ----------------------------------------------------------------------------
    @property
    def synthetic(self) -> SyntheticRig | None:
        """The current source if it is the synthetic rig, else None."""
        return self.source if isinstance(self.source, SyntheticRig) else None

    def open_source(self, spec: str | dict) -> FrameSource:
        """Build a source from a spec string or settings dict (the one factory) and start it."""
        from stereorig.core.acquire.factory import open_source

        src = open_source(spec)
        self.set_source(src, spec if isinstance(spec, dict) else {"spec": spec})
        return src

    def set_source(self, source: FrameSource, spec: dict | None = None):
        """Stop the current source (releasing its devices) and stream from *source*. The
        synthetic rig takes the rig's misalignment; with no calibration yet, its true one."""
        self.stop_source()
        self.source = source
        self.source_spec = dict(spec or {})
        self._reported_error = ""
        if isinstance(source, SyntheticRig):
            # the spec's misalignment if it gives one (the Rig step's), else the rig's own (a spec
            # string such as synthetic:roll=1.5)
            cfg = source.config
            current = {k: float(getattr(cfg, k)) for k in MISALIGNMENT_KEYS}
            want = dict(current)
            given = self.source_spec.get("misalignment")
            if isinstance(given, dict):
                want.update({k: float(v) for k, v in given.items() if k in MISALIGNMENT_KEYS})
            if want != current:
                source.request(**want)
            if self._store_misalignment(want):
                self.events.syntheticChanged.emit(dict(self.misalignment))
            self.source_spec["misalignment"] = dict(self.misalignment)
        if self.sync and isinstance(source, SyntheticRig) and source.config.paced:
            source.config = replace(source.config, paced=False)  # frames are pulled, not paced
        if isinstance(source, SyntheticRig) and self._truth_is_stale(source):
            # before the consumers start, so that no frame runs through the old rig's truth
            self.set_calibration(source.true_calibration(), origin=TRUE_CALIBRATION)
        self.reader = SourceReader(source)
        if not self.sync:
            self.reader.start()
        for key, proc in list(self._consumers.items()):
            proc.stop()
            self._consumers[key] = self._new_consumer(key, proc.fn, proc.workers)
        self.events.sourceChanged.emit(source.name)

    def _truth_is_stale(self, source) -> bool:
        """No calibration yet, or the previous synthetic rig's true one for other cameras (lenses,
        image size or baseline). A truth for the same cameras is kept, so that a misalignment set
        since (a knocked camera, simulated) still shows against it."""
        c = self.calibration
        if c is None:
            return True
        if self.calibration_origin != TRUE_CALIBRATION:
            return False  # solved, loaded or derived: the technician's, never replaced
        t = source.true_calibration()
        same = (
            c.image_size == t.image_size
            and c.left.model == t.left.model
            and all(
                np.allclose(a.K, b.K)
                and np.asarray(a.D).shape == np.asarray(b.D).shape
                and np.allclose(a.D, b.D)
                for a, b in ((c.left, t.left), (c.right, t.right))
            )
            # the baseline along x: a misalignment (vertical offset, roll) moves T off it only
            and abs(abs(float(np.ravel(c.T)[0])) - abs(float(np.ravel(t.T)[0]))) < 0.5
        )
        return not same

    def stop_source(self, timeout: float = 2.0) -> bool:
        """Stop reading (consumers stay registered and resume with the next source)."""
        ok = True
        for proc in self._consumers.values():
            ok &= proc.stop(timeout)
        if self.reader is not None:
            ok &= self.reader.stop(timeout)
            if self.sync:
                try:
                    self.reader.source.close()
                except Exception:
                    pass
        self.reader = None
        return ok

    def reconnect(self):
        if self.source is not None:
            self.set_source(self.source, self.source_spec)

    def step(self, n: int = 1) -> int:
        """Synchronous mode: read *n* frames, each delivered to every consumer and processed
        in this thread before the next is read. Returns the frames read."""
        if not self.sync:
            raise RuntimeError("step() is for a Rig made with sync=True")
        done = 0
        for _ in range(n):
            if self.reader is None or not self.reader.step():
                break
            done += 1
            for proc in list(self._consumers.values()):
                proc.run_once()
        self.poll()
        return done

    def latest(self) -> StereoFrame | None:
        return None if self.reader is None else self.reader.slot.peek()[1]

    def frame_since(self, seq: int):
        """(sequence, frame) of the newest frame if it is newer than *seq*, else (seq, None)."""
        if self.reader is None:
            return seq, None
        s, f = self.reader.slot.peek()
        return (s, f) if s != seq and f is not None else (seq, None)

    @property
    def error(self) -> str:
        return self.reader.state.error if self.reader is not None else ""

    def capture_fps(self) -> float:
        return self.reader.fps.rate() if self.reader is not None else 0.0

    def skew_ms(self) -> float:
        return 1e3 * self.reader.state.last_skew_s if self.reader is not None else 0.0

    def poll(self):
        """Check the source's health; emits sourceFailed once per new problem (an error, or no
        frame for longer than STALL_S or three frame periods) and sourceRecovered after a stall.
        The GUI calls it on a timer; a script may call it whenever it likes."""
        err = self.error
        if not err and self.reader is not None and not self.sync:
            fps = self.source.fps if self.source is not None else 0
            limit = max(self.STALL_S, 3.0 / fps) if fps else self.STALL_S * 3
            stalled = self.reader.stalled_for()
            if stalled > limit:
                err = f"no frame from {self.source.name} for {stalled:.1f} s: is the camera still connected?"
            elif self._reported_error.startswith("no frame from"):
                self._reported_error = ""
                self.events.sourceRecovered.emit()
        if err and err != self._reported_error:
            self._reported_error = err
            self.events.sourceFailed.emit(err)

    # -- the live loop ---------------------------------------------------------------------
    def _new_consumer(self, key: str, fn, workers: int = 1) -> Processor:
        inbox = self.reader.subscribe() if self.reader is not None else None
        proc = Processor(
            inbox, fn, name=f"stereorig-{key}", on_result=lambda: self.events.resultReady.emit(key),
            workers=workers, nice=self.nice,
        )  # fmt: skip
        if inbox is not None and not self.sync:
            proc.start()
        return proc

    def start_consumer(self, key: str, fn, workers: int = 1) -> Processor:
        """Run fn(frame) on the newest frames (one consumer per key; replaces an earlier one).
        Frames arriving while every worker is busy are dropped, never queued. With workers > 1,
        *fn* runs on consecutive frames in parallel and must be thread-safe."""
        self.stop_consumer(key)
        proc = self._new_consumer(key, fn, workers)
        self._consumers[key] = proc
        return proc

    def stop_consumer(self, key: str):
        proc = self._consumers.pop(key, None)
        if proc is not None:
            proc.stop()
            if self.reader is not None and proc.inbox is not None:
                self.reader.unsubscribe(proc.inbox)

    def consumer(self, key: str) -> Processor | None:
        return self._consumers.get(key)

    def processing_fps(self, key: str | None = None) -> float:
        """Results per second of the consumer *key* (0 when it is not running), or of the
        fastest consumer. The Depth step's health check answers most frames at once (it
        measures every few seconds), so the Depth step's own rate needs its key."""
        if key is not None:
            p = self._consumers.get(key)
            return p.fps.rate() if p is not None else 0.0
        rates = [p.fps.rate() for p in self._consumers.values()]
        return max(rates) if rates else 0.0

    # -- calibration -----------------------------------------------------------------------
    def set_calibration(
        self,
        calib,
        geometry=None,
        path: str | Path | None = None,
        origin: str = "",
        keep_outcome: bool = False,
    ):
        """Make *calib* (or None) the current calibration; the rectification is computed from
        its alpha when not given. *origin* says where it came from in words (the file's name
        when *path* is given). The current outcome stays only if it is *calib*'s own (its export
        read back included), or *keep_outcome* (a version derived from it)."""
        from stereorig.core.rectification import stereo_rectify

        if (
            self.outcome is not None
            and not keep_outcome
            and not same_calibration(calib, self.outcome.calibration)
        ):
            self._clear_outcome()
        self.calibration = calib
        self.calibration_path = Path(path) if path else None
        self.calibration_origin = (
            "" if calib is None else origin or (Path(path).name if path else "solved in this session")
        )
        if calib is None:
            self.geometry = None
        else:
            alpha = float(calib.options.get("alpha", 0.0) or 0.0)
            self.geometry = geometry or stereo_rectify(calib, alpha)
        self.events.calibrationChanged.emit(calib)

    def load_calibration(self, path: str | Path):
        """Read a calibration file (OpenCV YAML/XML, or MATLAB .mat) and make it current
        (FormatError with a sentence if not)."""
        from stereorig.core.io import load_calibration, load_matlab

        if str(path).lower().endswith(".mat"):  # MATLAB's stereoParameters
            calib, geom = load_matlab(path), None
        else:
            calib, geom = load_calibration(path)
        self.set_calibration(calib, geom, path)
        return calib

    def set_outcome(self, outcome):
        """Make a calibration run's outcome (workflow.CalibrationOutcome) current, and its
        calibration with the rectification it carries. An outcome of the current calibration
        (re-judged at another working distance, against a ruler) replaces it without a new
        calibrationChanged."""
        self.outcome = outcome
        if outcome.calibration is not self.calibration:
            self.set_calibration(outcome.calibration, outcome.rectification, origin="solved in this session")
            self.outcome = outcome
        self.events.outcomeChanged.emit(outcome)

    def _clear_outcome(self):
        if self.outcome is not None:
            self.outcome = None
            self.events.outcomeChanged.emit(None)

    def calibration_problem(self) -> str:
        """Why the current calibration does not belong to the rig running (one sentence), or ""
        when it fits or either is unknown: another image size, or other cameras by name."""
        c, src = self.calibration, self.source
        if c is None or src is None:
            return ""
        f = self.latest()
        try:
            size = (f.left.shape[1], f.left.shape[0]) if f is not None else tuple(src.size)
        except Exception:
            size = None
        if size and tuple(c.image_size) != tuple(size):
            w, h = c.image_size
            return (
                f"the calibration is of {w}x{h} images and the rig gives {size[0]}x{size[1]}: it belongs "
                "to another rig or resolution (calibrate this one, or load its calibration)"
            )
        names = [m for m in self.settings_mismatch() if m.startswith(("left camera is", "right camera is"))]
        if names:
            return f"the calibration was made with other cameras ({names[0]}): calibrate this rig"
        return ""

    def note_calibration_saved(self, path: str | Path):
        """The current calibration was written to *path* (an export): it is now its file, and
        health checks are stored beside it."""
        if self.calibration is None or Path(path).suffix.lower() not in (".yaml", ".yml", ".xml"):
            return
        self.calibration_path = Path(path)
        self.calibration_origin = Path(path).name
        self.events.calibrationChanged.emit(self.calibration)

    def settings_mismatch(self) -> list[str]:
        """How the current cameras differ from those the calibration was made with (sentences;
        [] when nothing known differs or either side is unknown)."""
        from stereorig.core.camera_settings import compare_settings

        if self.calibration is None or self.source is None:
            return []
        try:
            now = self.source.camera_settings()
        except Exception:  # a driver that fails to report: nothing to compare, not a crash
            return []
        return compare_settings(self.calibration.camera_settings, now)

    def record_health(self, report) -> list[dict] | None:
        """Store a health check (a HealthReport) beside the calibration's file and return the
        whole history; None when the calibration has no file yet (export it first)."""
        from stereorig.core.calibrate.health import HealthReport, append_history

        if self.calibration_path is None or not isinstance(report, HealthReport):
            return None
        made_with = getattr(report, "calibration", None)
        if made_with is not None and not same_calibration(made_with, self.calibration):
            return None  # checked against the calibration before this one: not this one's history
        if self.calibration_problem():
            return None  # a calibration of another rig: never recorded as a health check
        history = append_history(self.calibration_path, report)
        self.events.healthRecorded.emit(history)
        return history

    def health_history(self) -> list[dict]:
        from stereorig.core.calibrate.health import read_history

        return read_history(self.calibration_path) if self.calibration_path is not None else []

    def adopt_version(self, calib, what: str, saved_path=None, old_path=None) -> None:
        """Make *calib* — a new version of a calibration (*what* made it, in words: "rotation
        re-estimated", "range-check correction") — current. *saved_path*: where
        save_next_version wrote it (beside *old_path*); None: it is only in memory."""
        if saved_path is not None:
            origin = f"{Path(saved_path).name} ({what}" + (
                f" from {Path(old_path).name})" if old_path else ")"
            )
            self.set_calibration(calib, path=saved_path, origin=origin, keep_outcome=True)
        else:
            self.set_calibration(calib, origin=f"{what}, not saved yet: export it", keep_outcome=True)

    def save_version(self, calib, what: str) -> Path | None:
        """Save *calib* as the next version of the current calibration's file (when it has one;
        the old file is kept) and make it current, in the caller's thread. Returns the path."""
        from stereorig.core.io.calibration_file import save_next_version

        old = self.calibration_path
        out, calib = save_next_version(old, calib)
        self.adopt_version(calib, what, out, old)
        return out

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
            except (ValueError, TypeError, KeyError) as e:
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
