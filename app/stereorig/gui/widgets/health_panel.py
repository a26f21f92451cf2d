"""HealthPanel: the rig health check's reading, its history beside the calibration file, and
"Re-estimate rotation" (pitch and roll from natural features, saved as the calibration's next
version). Bound to the rig model: the page feeds it readings from its live consumer; the
history and the calibration are the rig's."""

from __future__ import annotations

import datetime as _dt

import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from stereorig.core.calibrate.health import FITS_PX, MOVED_PX, HealthReport
from stereorig.core.calibrate.reestimate import reestimate_rotation
from stereorig.core.io.calibration_file import save_next_version
from stereorig.core.model import same_calibration
from stereorig.core.text import signed
from stereorig.gui.jobs import start_job

COLOURS = {"ok": "#188038", "loose": "#b06000", "moved": "#c5221f", "none": "#5f6368"}


class HealthPanel(QtWidgets.QGroupBox):
    """*show_reading*: also show the reading as a line (the Depth step; on the Align step the
    gauges show it). *history*: draw the stored checks as a plot."""

    def __init__(self, *, rig, bridge, show_reading: bool = True, history: bool = True, parent=None):
        super().__init__("Rig health", parent)
        self.rig = rig
        self.reading = None
        self.worker = None
        self._recorded_for = None  # the calibration the first reading of this visit was stored for
        self._problem = None  # why the calibration is not this rig's (asked once per calibration)
        self.compact = show_reading  # the Depth step: one line, the reading beside the button
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(6, 6, 6, 6)
        if self.compact:
            self.setTitle("")
            self.setFlat(True)
            lay.setContentsMargins(0, 2, 0, 2)
        self.line = QtWidgets.QLabel("")
        self.line.setWordWrap(True)
        self.line.setVisible(show_reading)
        row = QtWidgets.QHBoxLayout()
        self.reestimate_button = QtWidgets.QPushButton("Re-estimate rotation")
        self.reestimate_button.setToolTip(
            "Keep the lenses and the baseline; find the right camera's pitch and roll again from "
            "the scene's features (no board), and save it as the calibration's next version "
            "(the old file is kept). Point the rig at a textured scene first."
        )
        self.reestimate_button.clicked.connect(lambda: self.reestimate())
        if self.compact:
            row.addWidget(self.line, 1)
            row.addWidget(self.reestimate_button)
        else:
            row.addWidget(self.reestimate_button)
            row.addStretch(1)
        lay.addLayout(row)
        self.status = QtWidgets.QLabel("")
        self.status.setWordWrap(True)
        self.status.setStyleSheet("color:#5f6368;")
        lay.addWidget(self.status)
        self.status.setVisible(not self.compact)  # compact: shown once there is something to say
        self.plot = None
        if history:
            self.plot = pg.PlotWidget(background="w")
            self.plot.setMinimumHeight(110)
            self.plot.setMaximumHeight(150)
            self.plot.setLabel("left", "dy", units="px")
            self.plot.getAxis("left").enableAutoSIPrefix(False)
            self.plot.setLabel("bottom", "check (stored beside the calibration)")
            self.plot.showGrid(x=False, y=True, alpha=0.3)
            self.plot.setMouseEnabled(False, False)
            # a plot's own size hint is 640 px wide: the panel takes the width of its controls instead
            self.plot.setSizePolicy(QtWidgets.QSizePolicy.Ignored, QtWidgets.QSizePolicy.Preferred)
            lay.addWidget(self.plot)
        bridge.connect("calibrationChanged", lambda *_: self._calibration_changed(), owner=self)
        bridge.connect("healthRecorded", self.show_history, owner=self)
        bridge.connect("sourceChanged", lambda *_: setattr(self, "_problem", None), owner=self)
        self._calibration_changed()

    def _say(self, text: str):
        self.status.setText(text)
        if self.compact:
            self.status.setVisible(bool(text))

    # -- readings ---------------------------------------------------------------------------
    def visit(self):
        """The page became visible: its first reading is stored in the history."""
        self._recorded_for = None

    def _calibration_changed(self):
        self._problem = None
        self.reading = None
        self._recorded_for = None
        self.reestimate_button.setEnabled(self.rig.calibration is not None and self.worker is None)
        self.show_history(self.rig.health_history())
        self.show_reading(None)

    def show_reading(self, reading):
        """A HealthReport, the sentence why there is none, or None (no calibration of this size)."""
        self.reading = reading
        made_with = getattr(reading, "calibration", None)
        if made_with is not None and not same_calibration(made_with, self.rig.calibration):
            # a reading of another calibration (the one before a source change dropped it): no
            # green "still fits" beside "no calibration"
            reading = None
        if reading is None:  # the calibration is not this rig's: say why, in one sentence
            if self._problem is None:  # once per calibration: it asks the source's driver
                self._problem = self.rig.calibration_problem()
            text, key = self._problem or "needs a calibration of this image size", "none"
        elif isinstance(reading, str):
            text, key = reading, "none"
        else:
            v = abs(reading.vertical_error_px)
            key = "ok" if v <= FITS_PX else "loose" if v <= MOVED_PX else "moved"
            roll, pitch = signed(reading.roll_deg, 2), signed(reading.pitch_deg, 2)
            text = f"{reading.verdict} (roll {roll}°, pitch {pitch}°)"
        self.line.setText(f"Rig health: {text}")
        self.line.setStyleSheet(f"color:{COLOURS[key]};" + ("font-weight:600;" if key != "none" else ""))
        calib = self.rig.calibration
        if (
            isinstance(reading, HealthReport)
            and calib is not None
            and self._recorded_for is not calib
            # a reading of the calibration before this one is never this one's first check
            and same_calibration(reading.calibration, calib)
        ):
            self._recorded_for = calib
            if self.rig.calibration_path is None and not self.compact:
                self._say("Export the calibration to keep a history of its checks beside it.")
            else:
                rig = self.rig
                start_job(lambda: rig.record_health(reading), owner=self)

    def show_history(self, history):
        if self.plot is None:
            return
        self.plot.clear()
        ys = [h["vertical_error_px"] for h in history]
        if not ys:
            self.plot.setTitle("no stored checks yet", color="#5f6368", size="9pt")
            return
        for y in (-FITS_PX, FITS_PX):
            self.plot.addItem(pg.InfiniteLine(y, angle=0, pen=pg.mkPen("#34a853", style=QtCore.Qt.DashLine)))
        brushes = [
            COLOURS["ok" if abs(y) <= FITS_PX else "loose" if abs(y) <= MOVED_PX else "moved"] for y in ys
        ]
        self.plot.plot(list(range(1, len(ys) + 1)), ys, pen=pg.mkPen("#888"), symbol="o", symbolBrush=brushes)
        last = history[-1]
        when = _dt.datetime.fromtimestamp(float(last.get("time", 0))).strftime("%Y-%m-%d %H:%M")
        self.plot.setTitle(
            f"{len(ys)} checks; last {when}: {signed(ys[-1], 2)} px", color="#3c4043", size="9pt"
        )
        top = max(1.0, 1.2 * max(abs(y) for y in ys))
        self.plot.setYRange(-top, top)

    # -- re-estimate ------------------------------------------------------------------------
    def reestimate(self):
        """Re-estimate the rotation on the newest frame, in a worker; the new calibration is
        saved as the next version and made current. Returns the worker."""
        calib, frame = self.rig.calibration, self.rig.latest()
        if self.worker is not None or calib is None:
            return None
        if frame is None:
            self._say("No frame yet: start a source on the Rig step.")
            return None
        rig, pair, old_path = self.rig, (frame.left, frame.right), self.rig.calibration_path
        self.reestimate_button.setEnabled(False)
        self._say("Re-estimating the rotation from the scene's features…")

        def job():  # core work only: the rig is changed on the GUI thread, in done()
            est = yield from reestimate_rotation(calib, [pair])
            path, new = save_next_version(old_path, est.calibration)  # the old file is kept
            return est, path, new

        def done(out):
            est, path, new = out
            if rig.calibration is not calib:
                self._say("The calibration changed while the rotation was re-estimated; nothing applied.")
                return
            rig.adopt_version(new, "rotation re-estimated", path, old_path)
            where = f"saved as {path.name} (the old file is kept)" if path else "not saved yet: export it"
            self._say(
                f"Rotation re-estimated: pitch {est.pitch_deg:+.3f}°, roll {est.roll_deg:+.3f}°; vertical "
                f"mismatch {est.before_px:.2f} → {est.after_px:.2f} px over {est.matches} matches; {where}. "
                "Yaw is not seen by features: check the distance on the Range check step."
            )

        def finished():
            self.worker = None
            self.reestimate_button.setEnabled(self.rig.calibration is not None)

        self.worker = start_job(job, owner=self, done=done, failed=self._say, finished=finished)
        return self.worker
