"""Every step fits a 1366x768 laptop screen: the first window is sized to the screen, and no
page (nor the window on that page) needs more than the screen has (issue 12, part 1)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run for a 1366x768 screen")
def test_every_step_fits_a_1366x768_screen(tmp_path):
    env = dict(os.environ, STEREORIG_CONFIG_DIR=str(tmp_path / "cfg"), QT_QPA_PLATFORM="xcb")
    env.pop("DISPLAY", None)
    r = subprocess.run(
        ["xvfb-run", "-a", "-s", "-screen 0 1366x768x24 +extension GLX", sys.executable,
         str(Path(__file__).with_name("fit_check.py"))],
        capture_output=True, text=True, env=env, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    sw, sh = out["screen"]
    assert (sw, sh) == (1366, 768)
    for s in out["steps"]:
        x, y, w, h = s["frame"]
        assert x >= 0 and y >= 0 and x + w <= sw and y + h <= sh, s
        assert s["window_min"][0] <= sw and s["window_min"][1] <= sh, s
        assert s["page_min"][0] <= sw - 160 and s["page_min"][1] <= sh - 60, s  # side bar, menu, status
        assert not s["too_wide"], s  # the matcher panel scrolled sideways at 1366 (298 in 284 px)
    assert len(out["steps"]) == 6
