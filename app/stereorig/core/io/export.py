"""Export a calibration: the registry of the formats a calibration is written to. The window's
Export dialog (its file filter and what it says it wrote) and ``stereorig calibrate --export``
read this one list, so adding a format is its writer's module and one entry here."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from stereorig.core.atomic import staged_folder
from stereorig.core.errors import FormatError, WriteError
from stereorig.core.io.calibration_file import save_calibration
from stereorig.core.io.ros import save_ros
from stereorig.core.model import StereoCalibration
from stereorig.core.rectification import RectifyGeometry


@dataclass(frozen=True)
class Exporter:
    name: str  # in the dialog's filter
    suffixes: tuple[str, ...]  # the first is the dialog's default
    write: Callable  # (path, calib, geom) -> [paths written]
    said: str  # what was written, in words, after the path

    def dialog_filter(self) -> str:
        return f"{self.name} ({' '.join('*' + s for s in self.suffixes)})"


def export_calibration(path: str | Path, calib: StereoCalibration, geom: RectifyGeometry) -> list[Path]:
    """The calibration YAML at *path* and ROS left.yaml / right.yaml beside it: all three or
    none (a full or read-only disk raises WriteError naming the folder)."""
    path = Path(path)
    try:
        with staged_folder(path.parent) as stage:
            names = [save_calibration(stage / path.name, calib, geom).name]
            names += [Path(p).name for p in save_ros(stage, calib, geom)]
    except WriteError as e:
        raise e.with_kept("no file of the export was written") from e
    return [path.parent / n for n in names]


def _matlab(path, calib, geom) -> list[Path]:
    from stereorig.core.io.matlab import save_matlab

    return [save_matlab(path, calib)]


EXPORTERS: tuple[Exporter, ...] = (
    Exporter("OpenCV YAML", (".yaml", ".yml", ".xml"), export_calibration, "ROS left/right.yaml beside it"),
    Exporter("MATLAB stereoParameters", (".mat",), _matlab, "MATLAB stereoParameters"),
)


def exporter_for(path: str | Path) -> Exporter:
    """The format a path's suffix names (FormatError listing those known)."""
    suffix = Path(path).suffix.lower()
    for e in EXPORTERS:
        if suffix in e.suffixes:
            return e
    known = ", ".join(s for e in EXPORTERS for s in e.suffixes)
    raise FormatError(f"{path}: cannot export a calibration as '{suffix or 'no suffix'}' (use {known})")


def export(path: str | Path, calib: StereoCalibration, geom: RectifyGeometry) -> tuple[Exporter, list[Path]]:
    """Write *calib* in the format *path*'s suffix names; (the format, the files written)."""
    e = exporter_for(path)
    return e, e.write(path, calib, geom)


def dialog_filters() -> str:
    return ";;".join(e.dialog_filter() for e in EXPORTERS)
