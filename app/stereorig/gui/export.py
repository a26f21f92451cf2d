"""Exporting a calibration from the window (File menu) and from the Calibrate step, in the
formats core/io/export.py lists."""

from __future__ import annotations

from pathlib import Path

from PySide6 import QtWidgets

from stereorig.core.io.export import EXPORTERS, dialog_filters, export


def export_with_dialog(parent, calib, geometry, path: str | None = None) -> str:
    """Ask for a path unless given and write the calibration in the format its suffix names
    (the YAML with ROS left/right.yaml beside it, MATLAB's stereoParameters struct, ...).
    Returns the path, or "" if the user cancelled; StereorigError / OSError when writing
    fails."""
    if not path:
        path, chosen = QtWidgets.QFileDialog.getSaveFileName(
            parent, "Export calibration", "calib" + EXPORTERS[0].suffixes[0], dialog_filters()
        )
        if path and not Path(path).suffix:  # a name typed without one: the chosen filter's
            fmt = next((e for e in EXPORTERS if e.dialog_filter() == chosen), EXPORTERS[0])
            path += fmt.suffixes[0]
    if path:
        export(path, calib, geometry)
    return path or ""


def export_said(path) -> str:
    """What an export to *path* wrote, in words (for the message after it)."""
    from stereorig.core.io.export import exporter_for

    return exporter_for(path).said
