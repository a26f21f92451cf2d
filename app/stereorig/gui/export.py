"""Exporting a calibration from the window (File menu) and from the Calibrate step."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.core.io import export_calibration


def export_with_dialog(parent, calib, geometry, path: str | None = None) -> str:
    """Ask for a path unless given; write the YAML and ROS left/right.yaml beside it. Returns the
    path, or "" if the user cancelled; StereorigError / OSError when writing fails."""
    if not path:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            parent, "Export calibration", "calib.yaml", "OpenCV YAML (*.yaml)"
        )
    if path:
        export_calibration(path, calib, geometry)
    return path or ""
