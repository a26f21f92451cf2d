import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


def shared_data_dir() -> Path | None:
    env = os.environ.get("STEREORIG_SHARED_DATA")
    for cand in ([Path(env)] if env else []) + [ROOT.parent / "shared" / "data"]:
        if cand.is_dir():
            return cand
    return None


@pytest.fixture(scope="session")
def shared():
    d = shared_data_dir()
    if d is None:
        if os.environ.get("CI"):
            pytest.fail("../shared/data is missing on CI")
        pytest.skip("../shared/data is not present (set STEREORIG_SHARED_DATA)")
    return d


@pytest.fixture(scope="session")
def board_rig_frames():
    """30 synthetic board poses (left, right) with the rig that made them."""
    from stereorig.core.acquire.synthetic import SyntheticRig

    rig = SyntheticRig(board="checkerboard:9x6:30", board_period=1, seed=3)
    frames = [rig.read() for _ in range(30)]
    return rig, frames


@pytest.fixture(scope="session")
def synthetic_calibration(board_rig_frames):
    from stereorig.core.calibrate.boards import parse_board_spec
    from stereorig.core.calibrate.calibration import calibrate, detect_pairs
    from stereorig.core.jobs import run_job

    rig, frames = board_rig_frames
    spec = parse_board_spec("checkerboard:9x6:30")
    items = [(i, f"pair {i}", f.left, f.right) for i, f in enumerate(frames)]
    obs = run_job(detect_pairs(items, spec))
    return rig, obs, run_job(calibrate(obs))


@pytest.fixture(autouse=True)
def _seed():
    np.random.seed(0)
