"""TimedCapture: the Capture step's "Timed capture" box: pairs and interval, Start, Pause and
Stop, Capture now (Space), the countdown to the next shot and the pairs kept so far. It keeps the
schedule (core CaptureSchedule); the page takes the shots."""

from __future__ import annotations

from PySide6 import QtCore, QtGui, QtWidgets

from stereorig.core.calibrate.capture import CaptureSchedule


class TimedCapture(QtWidgets.QGroupBox):
    """*ensure*: a callable that makes sure a capture can start (the session is there, or says
    why not) and returns whether it can. ``shotDue`` asks for the schedule's next shot (again
    on each tick until a shot is taken); ``nowRequested`` is Capture now."""

    shotDue = QtCore.Signal()
    nowRequested = QtCore.Signal()
    TICK_MS = 100

    def __init__(self, *, ensure, parent=None):
        super().__init__("Timed capture", parent)
        self.ensure = ensure
        self.plan: CaptureSchedule | None = None
        tl = QtWidgets.QFormLayout(self)
        self.count = QtWidgets.QSpinBox(minimum=1, maximum=500, value=50)
        self.interval = QtWidgets.QDoubleSpinBox(minimum=0.2, maximum=60, value=2.0, decimals=1, suffix=" s")
        tl.addRow("Pairs", self.count)
        tl.addRow("Interval", self.interval)
        buttons = QtWidgets.QHBoxLayout()
        self.start_button = QtWidgets.QPushButton("Start")
        self.pause_button = QtWidgets.QPushButton("Pause")
        self.stop_button = QtWidgets.QPushButton("Stop")
        self.start_button.clicked.connect(self.start)
        self.pause_button.clicked.connect(self.toggle_pause)
        self.stop_button.clicked.connect(self.stop)
        for b in (self.start_button, self.pause_button, self.stop_button):
            buttons.addWidget(b)
        tl.addRow(buttons)
        self.now_button = QtWidgets.QPushButton("Capture now (Space)")
        self.now_button.clicked.connect(self.nowRequested)
        tl.addRow(self.now_button)
        # the countdown to the next shot: empty while idle (a lone "–" read as a stray mark), with
        # its line kept so that nothing below moves when a capture starts
        self.countdown = QtWidgets.QLabel("")
        self.countdown.setAlignment(QtCore.Qt.AlignCenter)
        self.countdown.setStyleSheet("font-size:28px; font-weight:700;")
        f = self.countdown.font()
        f.setPixelSize(28)
        f.setBold(True)
        self.countdown.setMinimumHeight(QtGui.QFontMetrics(f).lineSpacing())
        tl.addRow(self.countdown)
        self.progress = QtWidgets.QProgressBar()  # pairs kept of the pairs asked for, once started
        self.progress.setValue(0)
        self.progress.setFormat("no timed capture yet")  # not an empty box; shown from the start
        tl.addRow(self.progress)
        self._timer = QtCore.QTimer(self, interval=self.TICK_MS)
        self._timer.timeout.connect(self._tick)
        self._update_buttons()

    @property
    def running(self) -> bool:
        return self.plan is not None and self.plan.running

    @property
    def paused(self) -> bool:
        return self.plan is not None and self.plan.paused

    @property
    def kept(self) -> int:
        return self.plan.kept if self.plan is not None else 0

    def start(self):
        if not self.ensure():
            return
        self.plan = CaptureSchedule(self.count.value(), self.interval.value(), max_shots=10**6)
        self.plan.start()
        self.progress.setRange(0, self.count.value())
        self.progress.setValue(0)
        self.progress.setFormat("%v of %m pairs")
        self._timer.start()
        self._update_buttons()

    def toggle_pause(self):
        if not self.running:
            return
        if self.plan.paused:
            self.plan.resume()
        else:
            self.plan.pause()
        self._update_buttons()

    def stop(self):
        if self.plan is not None:
            self.plan.stop()
        self._timer.stop()
        self.countdown.setText("")
        self._update_buttons()

    def shot_taken(self, accepted: bool) -> bool:
        """A shot of the run was judged; True when it ended the run (enough pairs kept)."""
        self.plan.shot_taken(accepted)
        self.progress.setValue(self.plan.kept)
        if self.plan.running:
            return False
        self.stop()
        return True

    def _update_buttons(self):
        self.start_button.setEnabled(not self.running)
        self.pause_button.setEnabled(self.running)
        self.pause_button.setText("Resume" if self.paused else "Pause")
        self.stop_button.setEnabled(self.running)

    def _tick(self):
        if not self.running or self.paused:
            self.countdown.setText("paused" if self.paused else "")
            return
        self.countdown.setText(f"{self.plan.seconds_to_shot():.1f} s")
        if self.plan.due():
            self.shotDue.emit()
