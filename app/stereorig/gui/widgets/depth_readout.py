"""DepthReadout: the Depth step's read-outs under the views: the box's distance (and its flat
wall) and the two points' size, the performance HUD, and the hint shown when the matcher cannot
keep up with the source. Each keeps its lines, so that the images above do not jump."""

from __future__ import annotations

from PySide6 import QtGui, QtWidgets

from stereorig.core.depth.display import distance_sigma_m
from stereorig.core.depth.live import keep_up_message
from stereorig.core.depth.scene import process_stats
from stereorig.core.depth.tune import not_flat_sentence

VERDICT_COLOURS = {"redo": "#c5221f", "usable": "#b06000"}


class DepthReadout(QtWidgets.QWidget):
    SKIP_HINT_ON, SKIP_HINT_OFF = 10.0, 3.0  # % of source frames skipped (hysteresis)

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.readout = QtWidgets.QLabel("")
        self.readout.setStyleSheet("font-size:15px; font-weight:600;")
        self.readout.setWordWrap(True)
        # two lines kept for it (and for the HUD below), so that the images above do not jump
        # each time a read-out takes another line
        self.readout.setMinimumHeight(2 * line_px(15, bold=True))
        self.readout.setToolTip(
            "distance: straight from the left camera's centre to the box's 3D point; depth: the same "
            "point along the left camera's optical axis (z, rectified frame); ±: one standard deviation"
        )
        # the calibration's verdict, beside the numbers it colours (a "redo" one measured
        # "6.124 ± 3.123 m" here with no word of it); hidden for a good one and for a file
        # that carries none
        self.verdict = QtWidgets.QLabel("")
        self.verdict.setWordWrap(True)
        self.verdict.hide()
        self.verdict_grade = ""  # "redo" or "usable" while the line shows
        lay.addWidget(self.verdict)
        lay.addWidget(self.readout)
        self.shown = None  # the DepthFrame whose measurement the read-out (and box label) show
        self.hud = QtWidgets.QLabel("")
        self.hud.setStyleSheet("font-family:monospace; color:#5f6368;")
        self.hud.setWordWrap(True)  # a long read-out wraps on a narrow screen instead of widening it
        self.hud.setMinimumHeight(2 * line_px(None, monospace=True))
        self.hud.setToolTip(
            "skipped: source frames of the last 2 s that were never shown (the matcher was busy; "
            "frames are dropped, never queued). latency: median time from the grab to the screen."
        )
        lay.addWidget(self.hud)
        self.keep_up_hint = QtWidgets.QLabel("")
        self.keep_up_hint.setWordWrap(True)
        self.keep_up_hint.setStyleSheet("color:#b06000;")
        self.keep_up_hint.hide()
        lay.addWidget(self.keep_up_hint)

    def show_frame(self, item, box_mode: bool) -> tuple[str | None, str | None]:
        """Show a DepthFrame's measurements; returns the labels for the view (box, points)."""
        text = []
        b = item.box
        if b is not None:
            text.append(
                f"box: distance {b.distance_m:.3f} ± {distance_sigma_m(b):.3f} m from the left camera "
                f"(depth {b.depth_m:.3f} m), {100 * b.valid_fraction:.0f} % valid"
                + (f"; ± from {SIGMA_BY[b.sigma_decided_by]}" if b.sigma_decided_by in SIGMA_BY else "")
            )
            # the whole sentence (what would shrink the ±) where the pointer asks for it
            self.readout.setToolTip(b.sigma_reason if b.sigma_decided_by in SIGMA_BY else "")
            wall = item.wall
            if wall is not None and wall.flat:
                text.append(
                    f"flat wall: fill {wall.fill_rate_pct:.0f} %, "
                    f"plane-fit RMS {wall.plane_fit_rms_mm:.1f} mm ({wall.plane_fit_rms_pct:.2f} %), "
                    f"subpixel RMS {wall.subpixel_rms_px:.3f} px"
                )
            elif wall is not None:  # a plane's figures would describe the edge, not a wall
                text.append(not_flat_sentence(wall.subpixel_rms_px))  # Tune refuses it in these words
        elif box_mode:
            text.append(f"box: no distance — {item.box_problem or 'no valid disparity in the box'}")
        if item.size_m is not None:
            text.append(f"two points: {item.size_m * 1000:.1f} mm apart")
        self.readout.setText("\n".join(text))  # one line each: the box, the wall, the points
        self.shown = item
        return (
            f"{b.distance_m:.3f} m ± {distance_sigma_m(b) * 1000:.0f} mm" if b is not None else None,
            f"{item.size_m * 1000:.1f} mm" if item.size_m is not None else None,
        )

    def line(self) -> str:
        """The read-out on one line (for the measurements list), "" when there is none; with
        the calibration's verdict when it is not good (the list is copied out without it)."""
        text = self.readout.text().replace("\n", "   |   ")
        if text and self.verdict_grade:
            text += f"   |   calibration judged {self.verdict_grade}"
        return text

    def show_verdict(self, outcome):
        """Say the calibration's verdict where the numbers are: *outcome* is the rig's
        CalibrationOutcome of the current calibration, or None (a file read without its run's
        outcome carries no verdict: nothing is said). A good one needs no word."""
        v = getattr(outcome, "verdict", None)
        grade = v.grade if v is not None else ""
        self.verdict_grade = grade if grade in VERDICT_COLOURS else ""
        if not self.verdict_grade:
            self.verdict.hide()
            self.verdict.setText("")
            return
        why = "; ".join(v.deciding) or "; ".join(v.reasons)
        advice = (
            "these distances may be far off; capture and calibrate again"
            if grade == "redo"
            else "the distances carry its error"
        )
        self.verdict.setText(f"Calibration judged {grade.upper()} — {why}: {advice}.")
        self.verdict.setStyleSheet(f"color:{VERDICT_COLOURS[grade]}; font-weight:600;")
        self.verdict.show()

    def show_hud(self, capture_fps: float, processing_fps: float, shown: dict, stages_ms: dict, recorder):
        """The performance line: rates, skipped frames, latency and how often the read-out is
        new (*shown*, ShownStats' summary; left out when None), the stages' milliseconds, CPU,
        memory, the recording."""
        st = process_stats()
        stages = "  ".join(f"{k} {v:.1f}" for k, v in stages_ms.items() if k != "grab")
        fields = [f"capture {capture_fps:5.1f} fps", f"processing {processing_fps:5.1f} fps"]
        if shown is not None and shown["skipped_pct"] is not None:
            skipped, latency = shown["skipped_pct"], shown["latency_ms_median"]
            fields += [f"skipped {skipped:4.1f} %", f"latency {latency:3.0f} ms"]
            if shown.get("measured_per_s") is not None:  # under load, less often than the picture
                fields.append(f"read-out {shown['measured_per_s']:.1f}/s")
        fields += [f"[ms] {stages}", f"CPU {st['cpu_percent']:.0f} %", f"memory {st['rss_mb']:.0f} MB"]
        if recorder:
            fields.append(f"recording: {recorder.written} written, {recorder.dropped} dropped")
        # a field never breaks inside ("CPU" and its value were wrapped onto two lines at 1366)
        self.hud.setText("  ".join(f.replace(" ", "\u00a0") for f in fields))

    def update_keep_up_hint(self, skipped_pct: float | None, params, searched: int | None = None):
        """Say so when the matcher cannot keep up with the source, and what to change (shown
        above SKIP_HINT_ON % of the frames skipped, hidden again below SKIP_HINT_OFF %).
        *searched*: the disparities searched now (the range that follows the scene)."""
        hint = self.keep_up_hint
        if skipped_pct is None:
            hint.hide()
        elif skipped_pct >= self.SKIP_HINT_ON or (hint.isVisible() and skipped_pct > self.SKIP_HINT_OFF):
            hint.setText(keep_up_message(params, skipped_pct, searched))
            hint.show()
        else:
            hint.hide()


# what sets a box's ±, short enough that the read-out keeps its two lines at 1366 (the whole
# sentence is the read-out's tooltip)
SIGMA_BY = {"noise": "noise", "texture": "match", "calibration": "calibration"}


def line_px(pixel_size: int | None, bold: bool = False, monospace: bool = False) -> int:
    """The height of one line of a label's text in pixels (for the space kept for it)."""
    f = QtGui.QFontDatabase.systemFont(QtGui.QFontDatabase.FixedFont) if monospace else QtGui.QFont()
    if pixel_size:
        f.setPixelSize(pixel_size)
    f.setBold(bold)
    return QtGui.QFontMetrics(f).lineSpacing()
