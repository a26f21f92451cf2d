"""Exporting a calibration from the window (File menu) and from the Calibrate step."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.core.io import export_calibration, save_matlab


def export_with_dialog(parent, calib, geometry, path: str | None = None) -> str:
    """Ask for a path unless given; write the YAML and ROS left/right.yaml beside it (or, for a
    .mat path, MATLAB's stereoParameters struct). Returns the
    path, or "" if the user cancelled; StereorigError / OSError when writing fails."""
    if not path:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            parent,
            "Export calibration",
            "calib.yaml",
            "OpenCV YAML (*.yaml);;MATLAB stereoParameters (*.mat)",
        )
    if path and str(path).lower().endswith(".mat"):
        save_matlab(path, calib)
    elif path:
        export_calibration(path, calib, geometry)
    return path or ""
