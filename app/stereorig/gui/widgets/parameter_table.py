"""ParameterTable: the calibrated parameters with their standard deviations and the field of
view of each camera."""

from __future__ import annotations

import numpy as np
from PySide6 import QtWidgets


def parameter_rows(calib) -> list[tuple[str, str, str]]:
    std = calib.std or {}

    def s(key, fmt="{:.3f}"):
        return fmt.format(std[key]) if key in std else ""

    rows = []
    for side, cam in (("left", calib.left), ("right", calib.right)):
        fovh, fovv = cam.fov_deg()
        rows += [
            (f"{side} fx (px)", f"{cam.fx:.3f}", s(f"{side}.fx")),
            (f"{side} fy (px)", f"{cam.fy:.3f}", s(f"{side}.fy")),
            (f"{side} cx (px)", f"{cam.cx:.3f}", s(f"{side}.cx")),
            (f"{side} cy (px)", f"{cam.cy:.3f}", s(f"{side}.cy")),
        ]
        names = ["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"]
        for n, v in zip(names, np.asarray(cam.D).ravel()):
            rows.append((f"{side} {n}", f"{v:.6f}", s(f"{side}.{n}", "{:.6f}")))
        rows.append((f"{side} field of view (°)", f"{fovh:.2f} x {fovv:.2f}", ""))
    rx, ry, rz = calib.rotation_angles_deg()
    rows += [
        ("R about x (°)", f"{rx:.4f}", s("R.x_deg", "{:.4f}")),
        ("R about y (°)", f"{ry:.4f}", s("R.y_deg", "{:.4f}")),
        ("R about z (°)", f"{rz:.4f}", s("R.z_deg", "{:.4f}")),
    ]
    for a, v in zip("xyz", np.asarray(calib.T).ravel()):
        rows.append((f"T{a} (mm)", f"{v:.3f}", s(f"T.{a}_mm")))
    rows.append(("baseline (mm)", f"{calib.baseline_mm:.3f}", s("baseline_mm")))
    return rows


class ParameterTable(QtWidgets.QTableWidget):
    def __init__(self, parent=None):
        super().__init__(0, 3, parent)
        self.setHorizontalHeaderLabels(["parameter", "value", "std. dev."])
        self.horizontalHeader().setStretchLastSection(True)
        self.verticalHeader().setVisible(False)
        self.setEditTriggers(QtWidgets.QAbstractItemView.NoEditTriggers)

    def set_calibration(self, calib):
        rows = parameter_rows(calib)
        self.setRowCount(len(rows))
        for r, row in enumerate(rows):
            for c, text in enumerate(row):
                self.setItem(r, c, QtWidgets.QTableWidgetItem(text))
        self.resizeColumnsToContents()

    def value(self, name: str) -> str:
        for r in range(self.rowCount()):
            if self.item(r, 0).text() == name:
                return self.item(r, 1).text()
        raise KeyError(name)
