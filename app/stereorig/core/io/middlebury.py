"""Middlebury 2014 calib.txt, and the rectified geometry it describes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereorig.core.errors import FormatError
from stereorig.core.io.calibration_file import read_text
from stereorig.core.rectification import RectifyGeometry


# -- Middlebury calib.txt ---------------------------------------------------------------------
def read_middlebury_calib(path: str | Path) -> dict:
    """Parse Middlebury 2014 calib.txt (accepts 'key=value' and 'key = value'). Returns cam0 and
    cam1 (3x3), doffs, baseline (mm), width, height, ndisp, vmin, vmax where present."""
    text = read_text(path, "Middlebury calib.txt")
    out: dict = {}
    for line in text.splitlines():
        if "=" not in line:
            continue
        key, _, val = (s.strip() for s in line.partition("="))
        if key in ("cam0", "cam1"):
            rows = [r.split() for r in val.strip("[] ").split(";")]
            try:
                m = np.array([[float(v) for v in r] for r in rows])
            except ValueError:
                raise FormatError(f"{path}: cannot read {key}") from None
            if m.shape != (3, 3):
                raise FormatError(f"{path}: {key} should be a 3x3 matrix")
            out[key] = m
        else:
            try:
                num = float(val)
            except ValueError:
                continue
            out[key] = int(num) if key in ("width", "height", "ndisp", "isint") else num
    for k in ("cam0", "cam1", "baseline", "doffs"):
        if k not in out:
            raise FormatError(f"{path}: calib.txt has no '{k}'")
    return out


def middlebury_geometry(calib: dict, size: tuple[int, int]) -> RectifyGeometry:
    """The rectified geometry of a Middlebury pair of *size* (width, height) from its calib.txt
    (as read_middlebury_calib returns it): the images are already rectified, so R1 = R2 = I and
    both views are whole. P1 is cam0's projection, P2 the same shifted by the baseline, and Q maps
    (x, y, d, 1) so that Z = f B / (d + doffs) and X = (x - cx) Z / f, in the baseline's units
    (mm). doffs is the x difference of the two principal points, which disparities exclude."""
    cam0 = calib["cam0"]
    f, cx, cy = cam0[0, 0], cam0[0, 2], cam0[1, 2]
    b, doffs = calib["baseline"], calib["doffs"]
    Q = np.array([[1, 0, 0, -cx], [0, 1, 0, -cy], [0, 0, 0, f], [0, 0, 1 / b, doffs / b]], float)
    P1 = np.array([[f, 0, cx, 0], [0, f, cy, 0], [0, 0, 1, 0]], float)
    P2 = P1.copy()
    P2[0, 3] = -f * b
    return RectifyGeometry(np.eye(3), np.eye(3), P1, P2, Q, (0, 0, *size), (0, 0, *size), 0.0, size)
