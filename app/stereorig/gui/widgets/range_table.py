"""RangeTable: the Range check's rows, one per tape-measured distance, with what each column
means in its header's tooltip; a row whose box was not on one flat surface is marked."""

from __future__ import annotations

from PySide6 import QtGui, QtWidgets

from stereorig.core.depth.quality import NOT_FLAT_SUBPIXEL_RMS_PX
from stereorig.core.text import signed

COLUMNS = [
    "real m",
    "measured m",
    "box error mm",
    "box error %",
    "valid",
    "σ mm",
    "frames",
    "fill %",
    "pixel Z acc. %",
    "plane RMS mm",
    "subpx RMS px",
]
COLUMN_TIPS = {
    "measured m": "the box's depth along the left camera's axis, refined (what a tape from the rig to "
    "a wall facing it measures; the Depth step also gives the distance along the ray)",
    "box error mm": "the box's refined depth (the Depth step's '(depth …)') minus the real distance",
    "box error %": "the box's refined depth minus the real distance, % of the real distance",
    "valid": "share of the box's pixels with a disparity",
    "σ mm": "the ± of the measured depth (one σ): from the fit's residuals, the resampling floor "
    "and the calibration's own uncertainty",
    "frames": "frames averaged into the row",
    "fill %": "Depth Quality Tool: share of the box's pixels with a disparity",
    "pixel Z acc. %": "Depth Quality Tool: median signed depth error of the box's pixels as the "
    "matcher gives them (unrefined, in 1/16 px steps), % of the real distance: larger than the box "
    "error, which the refinement removes",
    "plane RMS mm": "Depth Quality Tool: RMS distance of the box's points to their best plane "
    "(0.5 % dropped at each end)",
    "subpx RMS px": "Depth Quality Tool: the same residuals in disparity, f·B/Z − f·B/Z_plane",
}


class RangeTable(QtWidgets.QTableWidget):
    def __init__(self, parent=None):
        super().__init__(0, len(COLUMNS), parent)
        self.setHorizontalHeaderLabels(COLUMNS)
        for j, name in enumerate(COLUMNS):
            if name in COLUMN_TIPS:
                self.horizontalHeaderItem(j).setToolTip(COLUMN_TIPS[name])
        self.horizontalHeader().setSectionResizeMode(QtWidgets.QHeaderView.ResizeToContents)
        self.setSelectionBehavior(QtWidgets.QAbstractItemView.SelectRows)
        self.setEditTriggers(QtWidgets.QAbstractItemView.NoEditTriggers)

    def set_rows(self, rows):
        self.setRowCount(len(rows))
        for i, r in enumerate(rows):
            vals = [
                f"{r.real_m:.3f}",
                f"{r.measured_m:.4f}",
                signed(1000 * r.abs_error_m, 1),
                signed(100 * r.rel_error, 3),
                f"{r.valid_fraction:.2f}",
                f"{1000 * r.uncertainty_m:.2f}",
                str(r.frames),
                "" if r.fill_rate_pct is None else f"{r.fill_rate_pct:.0f}",
                "" if r.z_accuracy_pct is None else signed(r.z_accuracy_pct, 2),
                "" if r.plane_fit_rms_mm is None else f"{r.plane_fit_rms_mm:.1f}",
                "" if r.subpixel_rms_px is None else f"{r.subpixel_rms_px:.3f}",
            ]
            # a row whose box was not on one flat surface (an edge, two objects) is marked: its
            # distance is not the target's (a +49 % row went in unremarked)
            suspect = r.subpixel_rms_px is not None and r.subpixel_rms_px > NOT_FLAT_SUBPIXEL_RMS_PX
            for j, v in enumerate(vals):
                item = QtWidgets.QTableWidgetItem(v)
                if suspect:
                    item.setBackground(QtGui.QColor("#fce8e6"))
                    item.setToolTip(
                        f"subpixel RMS {r.subpixel_rms_px:.2f} px: the box was not on one flat surface "
                        "(an edge or two objects in it); measure this distance again on the target"
                    )
                self.setItem(i, j, item)

    def selected_rows(self) -> set[int]:
        return {i.row() for i in self.selectedIndexes()}
