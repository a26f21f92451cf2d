"""Middlebury 2014 calib.txt."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereorig.core.errors import FormatError
from stereorig.core.io.calibration_file import read_text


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
