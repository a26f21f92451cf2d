"""TunePanel: "Tune on the box" on the Depth step: tunes the matcher on the box of the newest
frame in a worker, makes the result the rig's matcher (every view and the matcher panel follow)
and says what changed, before and after."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from stereorig.gui.jobs import start_job


class TunePanel(QtWidgets.QWidget):
    """*latest*: a callable giving the newest DepthFrame (or None); *job*: the live loop's depth
    job (its geometry); *workers*: the frames the live loop matches in parallel."""

    def __init__(self, *, rig, job, latest, workers: int, parent=None):
        super().__init__(parent)
        self.rig, self.job, self.latest, self.workers = rig, job, latest, workers
        self.worker = None
        self.tuned = None  # the matcher the last Tune applied (its text stays while it is in use)
        self._focus_back = None  # the widget given the focus back when Tune ends
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.button = QtWidgets.QPushButton("Tune on the box")
        self.button.setToolTip(
            "Put the box on a flat, textured target: searches block size, P1/P2, uniqueness, speckle "
            "filter, prefilter and scale for the best fill rate and subpixel RMS that still keep up "
            "with the source, shows before and after, and applies the result (Save in the matcher "
            "panel keeps it)"
        )
        self.button.clicked.connect(lambda: self.tune())
        lay.addWidget(self.button)
        self.status = QtWidgets.QLabel("")
        self.status.setWordWrap(True)
        self.status.hide()
        lay.addWidget(self.status)

    def tune(self):
        """Tune the matcher on the box of the newest frame, in a worker; the result is applied
        (the rig's matcher) and before/after shown. Returns the worker."""
        from stereorig.core.colour import to_gray
        from stereorig.core.depth.tune import flatness_problem, tune_matcher

        item, geom = self.latest(), self.job.geometry
        if self.worker is not None:
            return None
        if item is None or geom is None or item.roi is None:
            self.say("Tune needs a calibration, a live view and a box on a flat target.")
            return None
        # the read-out's own judgement of the box, at once (the core refuses it too, after
        # matching it once at full size): no 30 s search for a "better" matcher on an edge
        problem = flatness_problem(item.wall.subpixel_rms_px if item.wall is not None else None)
        if problem:
            self.say(f"Not tuned: {problem}")
            return None
        src = self.rig.source
        fps = self.rig.capture_fps() or (src.fps if src is not None else 0.0) or 30.0
        # the match of one frame may take what the workers have per frame, less the other stages
        budget = 0.8 * self.workers * 1000.0 / max(1.0, fps or 30.0)
        result, roi, params = item.result, item.roi, self.rig.matcher
        self._hold_focus()
        self.button.setEnabled(False)
        self.say("Tuning the matcher on the box…")

        def job():
            # the full-size views: made here, in the worker, when the live loop matched smaller
            rl, rr = to_gray(result.rect_left), result.rect_right
            return (yield from tune_matcher(params, rl, rr, geom, roi, budget))

        def done(res):
            b, a = res.before, res.after
            self.tuned = a.params
            self.rig.set_matcher(a.params)
            changed = ", ".join(f"{k} {v}" for k, v in res.as_dict()["changed"].items()) or "nothing changed"
            self.say(
                f"Tuned ({res.tried} settings tried, match budget {budget:.0f} ms): fill "
                f"{b.fill_rate_pct:.1f} → {a.fill_rate_pct:.1f} %, subpixel RMS {b.subpixel_rms_px:.3f} → "
                f"{a.subpixel_rms_px:.3f} px, match {b.ms:.0f} → {a.ms:.0f} ms; {changed}. "
                "Save in the matcher panel keeps it."
            )

        def finished():
            self.worker = None
            self.button.setEnabled(True)
            self._give_focus_back()

        self.worker = start_job(
            job, owner=self, done=done, failed=lambda m: self.say(f"Not tuned: {m}"), finished=finished
        )
        return self.worker

    def matcher_changed(self, params):
        """Another matcher than Tune's (a preset, a setting): its "Tuned (…)" text is not about
        the settings in use any more."""
        if self.tuned is not None and params != self.tuned:
            self.tuned = None
            self.say("")

    def _hold_focus(self):
        """A disabled button hands the keyboard focus on to the next widget (it landed in
        *Depth cut*, where the arrow keys then changed the cloud): the panel holds it while
        Tune runs, and gives it back."""
        self._focus_back = None
        if self.button.hasFocus():
            self._focus_back = self.button
            self.setFocusPolicy(QtCore.Qt.ClickFocus)
            self.setFocus(QtCore.Qt.OtherFocusReason)

    def _give_focus_back(self):
        if self._focus_back is not None and self.hasFocus():
            self._focus_back.setFocus(QtCore.Qt.OtherFocusReason)
        self._focus_back = None
        self.setFocusPolicy(QtCore.Qt.NoFocus)

    def say(self, text: str):
        self.status.setText(text)
        self.status.setVisible(bool(text))
