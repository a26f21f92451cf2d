"""CalibrationDiffView: what changed between two calibrations (core/calibrate/diff.py) — the
verdict in words, the rotation and baseline changes against their σ, the depth difference at
1-4 m and the working distance, and its map over the view. ``prepare`` runs in a worker."""

from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtWidgets

from stereorig.gui.jobs import start_job
from stereorig.gui.widgets.image_pane import ImagePane

LABEL_EVERY = 2  # one number per 2x2 cells, twice as large: 12x8 numbers shown small overlapped


def prepare(current, path, working_distance_m=None, width: int = 560):
    """(diff, image of its depth difference at the working distance) of the calibration file at
    *path* (the earlier one) against *current* (a StereoCalibration): for a worker."""
    from pathlib import Path

    from stereorig.core.calibrate.depth_sigma_map import grid_image
    from stereorig.core.calibrate.diff import diff_calibrations
    from stereorig.core.io import load_calibration

    old, _ = load_calibration(path)
    d = diff_calibrations(
        old,
        current,
        a_name=Path(path).name,
        b_name="the current calibration",
        working_distance_m=working_distance_m,
    )
    dd = d.depth_at(working_distance_m) if working_distance_m else None
    dd = dd or d.depth_at(2.0) or d.depth[0]
    top = dd.max_pct if np.isfinite(dd.max_pct) and dd.max_pct > 0 else 1.0
    img = grid_image(dd.pct, current.image_size, width, -top, top, diverging=True, label_every=LABEL_EVERY)
    return d, dd, img


class CalibrationDiffView(QtWidgets.QWidget):
    """``compare(current, path, working_distance_m)`` compares in a worker and draws it;
    ``set_diff(diff, depth, image)`` draws a prepared comparison; ``show_message(text)`` none."""

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(4, 4, 4, 4)
        self.verdict = QtWidgets.QLabel("")
        self.verdict.setWordWrap(True)
        self.verdict.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
        lay.addWidget(self.verdict)
        self.table = QtWidgets.QTableWidget(0, 3)
        self.table.setHorizontalHeaderLabels(["", "change", "σ (both files)"])
        self.table.verticalHeader().setVisible(False)
        self.table.verticalHeader().setDefaultSectionSize(22)
        self.table.horizontalHeader().setSectionResizeMode(QtWidgets.QHeaderView.ResizeToContents)
        self.table.horizontalHeader().setStretchLastSection(True)
        self.table.setEditTriggers(QtWidgets.QAbstractItemView.NoEditTriggers)
        lay.addWidget(self.table, 0)
        self.map_title = QtWidgets.QLabel("")
        self.map_title.setWordWrap(True)
        lay.addWidget(self.map_title)
        self.pane = ImagePane("")  # the title is the label above it: nothing over the first row
        self.pane.setMinimumHeight(160)
        self.pane.label.setVisible(False)
        lay.addWidget(self.pane, 1)
        self.diff = None
        self.worker = None
        self.show_message("Compare with… another calibration of this rig: what changed, against its σ.")

    def compare(self, current, path, working_distance_m=None):
        """Compare *current* (a StereoCalibration) with the calibration file at *path* in a
        worker. Returns the worker."""
        self.show_message(f"Comparing with {path}…")

        def finished():
            if self.worker is worker:
                self.worker = None

        worker = start_job(
            lambda: prepare(current, path, working_distance_m), owner=self, finished=finished,
            done=lambda out: self.set_diff(*out) if self.worker is worker else None,
            failed=lambda msg: self.show_message(f"Not compared: {msg}"),
        )  # fmt: skip
        self.worker = worker
        return worker

    def show_message(self, text: str):
        self.diff = None
        self.table.setRowCount(0)
        self.pane.clear_image()
        self.map_title.setText("")
        self.verdict.setText(text)

    def set_diff(self, d, depth, image):
        self.diff = d
        self.verdict.setText(f"<b>{d.b_name} against {d.a_name}:</b> {d.verdict}")
        rows = [(f"{c.name} (°)", f"{_z(c.value, 5e-5):+.4f}", _sigma(c, "{:.3g}")) for c in d.rotation]
        rows.append(
            (
                "baseline (mm)",
                f"{_z(d.baseline.value, 5e-4):+.3f} ({_z(d.baseline_pct, 5e-3):+.2f} %)",
                _sigma(d.baseline, "{:.3g}"),
            )
        )
        rows += [
            (f"{c.name} (px)", f"{c.value:+.3f}", _sigma(c, "{:.3g}")) for c in d.intrinsics if c.value != 0
        ]
        for x in d.depth:
            tag = " ★" if x is depth else ""
            rows.append(
                (
                    f"depth at {x.distance_m:g} m{tag}",
                    f"{x.typical_pct:.3g} % median, {x.max_pct:.3g} % max"
                    if np.isfinite(x.rms_pct)
                    else "not seen",
                    f"{x.sigma_pct:.2g} %" if np.isfinite(x.sigma_pct) else "—",
                )
            )
        self.table.setRowCount(len(rows))
        for i, r in enumerate(rows):
            for j, text in enumerate(r):
                self.table.setItem(i, j, QtWidgets.QTableWidgetItem(text))
        # every row shown, none of the height beyond them taken from the map
        h = self.table.horizontalHeader().height() + self.table.verticalHeader().length()
        h += 2 * self.table.frameWidth() + 4
        self.table.setFixedHeight(h)
        top = depth.max_pct if np.isfinite(depth.max_pct) and depth.max_pct > 0 else 1.0
        self.map_title.setText(
            f"★ depth at {depth.distance_m:g} m through the current calibration minus through "
            f"{d.a_name}, in % of the depth (red: farther, blue: nearer; the colours end at ±{top:.2g} %)"
        )
        self.pane.set_image(image)


def _z(v: float, half_step: float) -> float:
    """*v*, or 0 when it would print as "-0.000" (a difference of 1e-17)."""
    return 0.0 if abs(v) < half_step else v


def _sigma(c, fmt: str) -> str:
    if not np.isfinite(c.sigma):
        return "—"
    return f"{fmt.format(c.sigma)} ({c.ratio:.1f} σ)"
