"""AlignmentGauges: vertical offset, roll, scale, per-camera sharpness and brightness, and the
sentence telling the technician what to adjust, coloured by tolerance; what the reading rests
on (the board's corners or feature matches, over how many of the replay's pairs). Below the
minimum of consistent matches the gauges show no number, and the sentence says why."""

from __future__ import annotations

import math

from PySide6 import QtWidgets

from stereorig.core.calibrate.alignment import BOARD
from stereorig.core.text import signed
from stereorig.gui.widgets.gauge import Gauge


class AlignmentGauges(QtWidgets.QGroupBox):
    def __init__(self, parent=None):
        super().__init__("Alignment", parent)
        lay = QtWidgets.QVBoxLayout(self)
        self.basis = QtWidgets.QLabel("")
        self.basis.setWordWrap(True)
        self.basis.setStyleSheet("color:#5f6368;")
        lay.addWidget(self.basis)
        grid = QtWidgets.QGridLayout()
        self.vertical = Gauge("Vertical offset", "px")
        self.roll = Gauge("Roll", "°")
        self.scale = Gauge("Scale (right/left)", "%", "{:+.2f}")
        self.matches = Gauge("Consistent matches", "", "{:.0f}")
        for i, g in enumerate((self.vertical, self.roll, self.scale, self.matches)):
            grid.addWidget(g, i // 2, i % 2)
        lay.addLayout(grid)
        self.sharp_l, self.sharp_r = QtWidgets.QProgressBar(), QtWidgets.QProgressBar()
        self.bright_l, self.bright_r = QtWidgets.QProgressBar(), QtWidgets.QProgressBar()
        form = QtWidgets.QFormLayout()
        for bar in (self.sharp_l, self.sharp_r):
            bar.setRange(0, 100)
            bar.setFormat("%v")
        for bar in (self.bright_l, self.bright_r):
            bar.setRange(0, 255)
            bar.setFormat("%v")
        form.addRow("Focus left (Sobel energy)", self.sharp_l)
        form.addRow("Focus right", self.sharp_r)
        form.addRow("Brightness left", self.bright_l)
        form.addRow("Brightness right", self.bright_r)
        lay.addLayout(form)
        self.advice = QtWidgets.QLabel("Waiting for frames…")
        self.advice.setWordWrap(True)
        self.advice.setStyleSheet("font-size:14px; padding:6px;")
        lay.addWidget(self.advice)
        self.notes = QtWidgets.QLabel("")  # information, not advice: in grey
        self.notes.setWordWrap(True)
        self.notes.setStyleSheet("color:#5f6368; padding:0 6px;")
        self.notes.hide()
        lay.addWidget(self.notes)
        self.texture = QtWidgets.QLabel("")
        self.texture.setWordWrap(True)
        lay.addWidget(self.texture)
        self.health = QtWidgets.QLabel("")
        self.health.setWordWrap(True)
        self.health.setToolTip(
            "Rig health: the vertical mismatch of natural features between the views rectified with "
            "the current calibration (checked every second). A rig that was knocked or a camera that "
            "sagged shows here before it shows in the depth."
        )
        lay.addWidget(self.health)
        lay.addStretch(1)

    @staticmethod
    def _focus_score(energy: float) -> int:
        # log scale: 100 (blank) -> 0, 30000 (very sharp) -> 100
        return int(max(0, min(100, 100 * math.log10(max(energy, 1) / 100) / math.log10(300))))

    def show_report(
        self,
        r,
        poor_texture: tuple[float, float] | None = None,
        stills: int = 0,
        seen: int = 0,
        on_board: int = 0,
    ):
        """*stills* > 0: offset, roll and scale are the median over that many replayed pairs
        measured, of the *seen* pairs shown (*on_board* of them read from the board's corners)."""
        self.basis.setText(self.basis_text(r, stills, seen, on_board))
        self.basis.setVisible(bool(self.basis.text()))
        ok = r.valid
        judged = ok and not r.swapped  # swapped: "right camera" would name the left one, no colour
        nan = float("nan")  # too few consistent matches: no number
        self.vertical.set_value(r.vertical_offset_px if ok else nan, r.ok_vertical if judged else None)
        self.roll.set_value(r.roll_deg if ok else nan, r.ok_roll if judged else None)
        self.scale.set_value(
            100 * (r.scale - 1) if ok and math.isfinite(r.scale) else nan, r.ok_scale if judged else None
        )
        self.matches.set_value(r.matches, r.valid)
        self.sharp_l.setValue(self._focus_score(r.sharpness_left))
        self.sharp_r.setValue(self._focus_score(r.sharpness_right))
        self.sharp_l.setFormat(f"{r.sharpness_left:.0f}")
        self.sharp_r.setFormat(f"{r.sharpness_right:.0f}")
        self.bright_l.setValue(int(r.brightness_left))
        self.bright_r.setValue(int(r.brightness_right))
        good = ok and r.aligned and r.ok_focus and r.ok_brightness and not r.swapped
        colour = "#188038" if good else "#c5221f"
        self.advice.setText(
            "The cameras look swapped (see above the views): swap left and right first; until then "
            "the gauges read the pair as it comes."
            if r.swapped and ok
            else "\n".join(r.advice)
        )
        self.notes.setText("\n".join(r.notes))
        self.notes.setVisible(bool(r.notes))
        self.advice.setStyleSheet(f"font-size:14px; padding:6px; color:{colour};")
        if poor_texture is not None:
            a, b = poor_texture
            self.texture.setText(
                f"Low-texture area: {100 * a:.0f} % of the left view, {100 * b:.0f} % of the right "
                "(stereo matching needs texture; see the edge view)."
            )

    @staticmethod
    def basis_text(r, stills: int = 0, seen: int = 0, on_board: int = 0) -> str:
        """What the offset, roll and scale rest on, in words."""
        if stills:
            text = (
                f"Offset, roll and scale: median over {stills} of the {max(seen, stills)} still pair(s) "
                "of the replay seen so far, each counted once"
            )
            if seen > stills:
                text += f" ({seen - stills} with too few consistent matches to measure)"
            if on_board:
                text += f"; {on_board} read from the board's corners"
            return text + "."
        if seen:
            return f"None of the {seen} still pair(s) seen so far has enough consistent matches to measure."
        if not r.valid:
            return ""
        if r.basis == BOARD:
            return f"Read from the board's corners ({r.matches} in both views)."
        return f"Read from {r.matches} consistent feature matches (no board in view)."

    def show_health(self, reading):
        """The rig health check: a HealthReport, the sentence why there is none, or None (no
        calibration for this source)."""
        if reading is None:
            self.health.setText("Rig health: needs a calibration of this image size.")
            self.health.setStyleSheet("color:#5f6368;")
            return
        if isinstance(reading, str):
            self.health.setText(f"Rig health: {reading}")
            self.health.setStyleSheet("color:#5f6368;")
            return
        v = abs(reading.vertical_error_px)
        colour = "#188038" if v <= 0.5 else "#b06000" if v <= 1.0 else "#c5221f"
        self.health.setText(
            f"Rig health: {reading.verdict} (roll {signed(reading.roll_deg, 2)}°, pitch "
            f"{signed(reading.pitch_deg, 2)}° implied, {reading.matches} matches)"
        )
        self.health.setStyleSheet(f"font-size:14px; font-weight:600; color:{colour};")
