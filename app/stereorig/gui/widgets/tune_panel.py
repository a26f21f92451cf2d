"""TunePanel: "Tune on the box" on the Depth step: tunes the matcher on the box of the newest
frame in a worker, makes the result the rig's matcher (every view and the matcher panel follow)
and says what changed, before and after."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.gui.jobs import start_job


class TunePanel(QtWidgets.QWidget):
    """*latest*: a callable giving the newest DepthFrame (or None); *job*: the live loop's depth
    job (its geometry); *workers*: the frames the live loop matches in parallel."""

    def __init__(self, *, rig, job, latest, workers: int, parent=None):
        super().__init__(parent)
        self.rig, self.job, self.latest, self.workers = rig, job, latest, workers
        self.worker = None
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
        from stereorig.core.depth.tune import tune_matcher

        item, geom = self.latest(), self.job.geometry
        if self.worker is not None:
            return None
        if item is None or geom is None or item.roi is None:
            self.say("Tune needs a calibration, a live view and a box on a flat target.")
            return None
        src = self.rig.source
        fps = self.rig.capture_fps() or (src.fps if src is not None else 0.0) or 30.0
        # the match of one frame may take what the workers have per frame, less the other stages
        budget = 0.8 * self.workers * 1000.0 / max(1.0, fps or 30.0)
        result, roi, params = item.result, item.roi, self.rig.matcher
        self.button.setEnabled(False)
        self.say("Tuning the matcher on the box…")

        def job():
            # the full-size views: made here, in the worker, when the live loop matched smaller
            rl, rr = to_gray(result.rect_left), result.rect_right
            return (yield from tune_matcher(params, rl, rr, geom, roi, budget))

        def done(res):
            b, a = res.before, res.after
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

        self.worker = start_job(job, owner=self, done=done, failed=self.say, finished=finished)
        return self.worker

    def say(self, text: str):
        self.status.setText(text)
        self.status.setVisible(bool(text))
