"""SamplesPanel: "enough samples?" on the Capture step. The working distance and the depth
accuracy target are the rig model's; after each kept pair the calibration so far is solved in
a worker (the newest request wins, the previous one is cancelled) and its predicted depth σ at
the working distance is plotted against the pairs taken, with the verdict and what would help."""

from __future__ import annotations

import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from stereorig.core.calibrate.calibration import CalibOptions
from stereorig.core.calibrate.samples import assess_samples
from stereorig.core.errors import StereorigError
from stereorig.core.rig import ACCURACY_TARGET_RANGE_PCT, WORKING_DISTANCE_RANGE_M
from stereorig.gui.jobs import start_job
from stereorig.gui.widgets.integer_axis import IntegerAxis


class SamplesPanel(QtWidgets.QGroupBox):
    def __init__(self, *, rig, bridge, parent=None):
        super().__init__("Enough samples?", parent)
        self.rig = rig
        self.worker = None
        self.assessment = None
        self.history: dict[int, float] = {}  # pairs -> predicted σ %, for this session and distance
        self._for = None  # (session, working distance) the history belongs to
        lay = QtWidgets.QVBoxLayout(self)
        form = QtWidgets.QFormLayout()
        (wlo, whi), (tlo, thi) = WORKING_DISTANCE_RANGE_M, ACCURACY_TARGET_RANGE_PCT
        self.working = QtWidgets.QDoubleSpinBox(
            minimum=wlo, maximum=whi, value=rig.working_distance_m, decimals=2, singleStep=0.1, suffix=" m"
        )
        self.working.setToolTip("The distance you will measure at (the Calibrate step's too)")
        self.target = QtWidgets.QDoubleSpinBox(
            minimum=tlo, maximum=thi, value=rig.accuracy_target_pct, decimals=3, singleStep=0.05, suffix=" %"
        )
        self.target.setToolTip("The depth σ, in % of the distance, that the calibration should reach there")
        for box in (self.working, self.target):
            box.setKeyboardTracking(False)  # one change when the typing is done, not per key
        self.working.valueChanged.connect(lambda v: self._set(rig.set_working_distance, v))
        self.target.valueChanged.connect(lambda v: self._set(rig.set_accuracy_target, v))
        form.addRow("Working distance", self.working)
        form.addRow("Depth accuracy target", self.target)
        lay.addLayout(form)
        self.plot = pg.PlotWidget(background="w", axisItems={"bottom": IntegerAxis("bottom")})
        self.plot.setMinimumHeight(120)
        self.plot.setMaximumHeight(160)
        self.plot.setLabel("bottom", "pairs taken")
        self.plot.setLabel("left", "depth σ (%)")
        self.plot.getAxis("left").enableAutoSIPrefix(False)
        self.plot.showGrid(x=True, y=True, alpha=0.3)
        self.plot.setMouseEnabled(False, False)
        # a plot's own size hint is 640 px wide: the panel takes the width of its controls instead
        self.plot.setSizePolicy(QtWidgets.QSizePolicy.Ignored, QtWidgets.QSizePolicy.Preferred)
        lay.addWidget(self.plot)
        self.advice = QtWidgets.QLabel("The first estimate comes after 3 pairs.")
        self.advice.setWordWrap(True)
        lay.addWidget(self.advice)
        bridge.connect("pairsChanged", lambda s: self.update_assessment(), owner=self)
        bridge.connect("sessionChanged", lambda s: self.update_assessment(), owner=self)
        bridge.connect("workingDistanceChanged", self._working_changed, owner=self)
        bridge.connect("accuracyTargetChanged", self._target_changed, owner=self)

    def _set(self, setter, value):
        try:
            setter(value)
        except ValueError as e:
            self.advice.setText(str(e))

    def _working_changed(self, metres):
        if abs(self.working.value() - metres) > 1e-9:
            self.working.setValue(metres)
        self.update_assessment()

    def _target_changed(self, pct):
        if abs(self.target.value() - pct) > 1e-9:
            self.target.setValue(pct)
        self.update_assessment()

    def update_assessment(self):
        """Solve the session's pairs so far (without the excluded ones) in a worker and show the
        result; missing points of the plot (an opened session) are filled in the same job.
        Returns the worker, or None when there is nothing to assess."""
        s = self.rig.session
        if self.worker is not None:
            self.worker.quit()  # a newer request replaces it
            self.worker = None
        if s is None or s.image_size is None or not s.pairs:
            self.history, self._for, self.assessment = {}, None, None
            self._draw()
            self.advice.setText("The first estimate comes after 3 pairs.")
            return None
        wd, target = self.rig.working_distance_m, self.rig.accuracy_target_pct
        if self._for != (s, wd):
            self.history, self._for = {}, (s, wd)
        try:
            obs = s.observations().without(s.excluded)
        except StereorigError as e:
            self.advice.setText(str(e))
            return None
        cov = s.coverage()
        todo = [n for n in range(3, len(obs.pairs)) if n not in self.history][-12:]  # earlier points, a few
        todo.reverse()  # the newest first: a job replaced by the next pair has drawn the most useful

        opts = CalibOptions.of(self.rig.calibration)  # what a recalibration would use

        def job():
            from dataclasses import replace

            from stereorig.core.jobs import Progress

            for n in todo:  # each earlier point is published as soon as it is known (the solves'
                # own progress yields are cancellation points, ignored by point())
                a = yield from assess_samples(replace(obs, pairs=obs.pairs[:n]), wd, target, None, opts)
                yield Progress("samples-point", 0.0, str(n), a.sigma_pct)
            return (yield from assess_samples(obs, wd, target, cov, opts))

        def point(p):
            if p.stage == "samples-point" and self._for == (s, wd):
                self.history[int(p.message)] = float(p.value)
                self._draw()

        def done(a):
            if self._for != (s, wd):
                return
            self.history[a.pairs] = a.sigma_pct
            self.assessment = a
            self._draw()
            colour = "#188038" if a.enough else "#b06000"
            self.advice.setText(f"<span style='color:{colour}'>{a.advice[0].upper() + a.advice[1:]}.</span>")

        def finished():
            if self.worker is worker:
                self.worker = None

        worker = start_job(
            job,
            owner=self,
            done=done,
            progress=point,
            failed=lambda m: self.advice.setText(m),
            finished=finished,
        )
        self.worker = worker
        return worker

    def _draw(self):
        self.plot.clear()
        if not self.history:
            return
        ns = sorted(self.history)
        self.plot.plot(
            ns, [self.history[n] for n in ns], pen=pg.mkPen("#4285f4", width=2), symbol="o", symbolSize=5
        )
        target = self.rig.accuracy_target_pct
        self.plot.addItem(pg.InfiniteLine(target, angle=0, pen=pg.mkPen("#188038", style=QtCore.Qt.DashLine)))
        top = max(max(self.history.values()), target)
        self.plot.setYRange(0, 1.15 * top)
