"""The rig's calibration: the current one, the file it came from, the outcome of the last
calibration run, whether it belongs to the rig running, its health history and its versions
(part of :class:`stereorig.core.rig.Rig`)."""

from __future__ import annotations

from pathlib import Path

from stereorig.core.model import same_calibration
from stereorig.core.rectification import rectification_of


class CalibrationState:
    """The calibration half of the Rig (a mixin: the Rig's own state)."""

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
        elif geometry is not None:
            self.geometry = geometry  # the solve's or the file's: the calibration carries it too
        else:
            self.geometry = rectification_of(calib)  # computed once, carried with it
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
        calibrationChanged, and never puts its calibration back over a version derived since
        (a re-estimated rotation, a range correction) or the outcome's own export read back."""
        prev, self.outcome = self.outcome, outcome
        rejudged = prev is not None and outcome.result is prev.result
        if not rejudged and not same_calibration(outcome.calibration, self.calibration):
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
