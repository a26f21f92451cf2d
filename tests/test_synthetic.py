import numpy as np
import pytest

from stereorig.core.acquire.synthetic import SyntheticRig


def test_deterministic_given_seed():
    a = SyntheticRig(seed=5, width=320, height=240).read()
    b = SyntheticRig(seed=5, width=320, height=240).read()
    c = SyntheticRig(seed=6, width=320, height=240).read()
    assert np.array_equal(a.left, b.left) and np.array_equal(a.right, b.right)
    assert not np.array_equal(a.left, c.left)


def test_truth_depth_matches_scene_planes():
    rig = SyntheticRig(width=320, height=240, noise_sigma=0)
    f = rig.read()
    ld, rd = f.truth_depth
    # the back wall is at z = 6000 mm in the left frame; the centre of the image looks at it or a card
    finite = ld[np.isfinite(ld)]
    assert finite.max() == pytest.approx(6000, rel=1e-4)
    assert finite.min() >= 1400  # nothing nearer than the box at 1.5 m (the floor starts at 0.4 m below view)
    rig.set_target(2000.0)
    g = rig.read()
    x, y, w, h = rig.target_roi()
    assert np.nanmedian(g.truth_depth[0][y : y + h, x : x + w]) == pytest.approx(2000, rel=1e-5)


def test_misalignment_moves_the_true_calibration():
    rig = SyntheticRig(width=320, height=240)
    c0 = rig.true_calibration()
    assert c0.baseline_mm == pytest.approx(80.0)
    np.testing.assert_allclose(c0.R, np.eye(3), atol=1e-12)
    rig.set_misalignment(roll_deg=2.0)
    c1 = rig.true_calibration()
    rx, ry, rz = c1.rotation_angles_deg()
    assert abs(rz) == pytest.approx(2.0, abs=1e-9)
    assert not np.array_equal(rig.read().right, SyntheticRig(width=320, height=240).read().right)


def test_board_pose_held_for_period_then_changes():
    rig = SyntheticRig(
        width=320, height=240, board="checkerboard:9x6:30", board_period=3, profile="ideal", noise_sigma=0
    )
    frames = [rig.read() for _ in range(4)]
    assert np.array_equal(frames[0].left, frames[2].left)
    assert not np.array_equal(frames[2].left, frames[3].left)


def test_frame_timestamps_follow_fps():
    rig = SyntheticRig(width=160, height=120, fps=25)
    t = [rig.read().timestamp for _ in range(3)]
    assert np.diff(t) == pytest.approx([0.04, 0.04])


def test_changing_the_board_never_serves_stale_frames():
    from stereorig.core.calibrate.boards import detect, parse_board_spec

    rig = SyntheticRig(board="checkerboard:9x6:25", board_period=100, seed=2)
    rig.read()
    rig.request(board="checkerboard:7x5:30", board_period=100)
    f = rig.read()  # same pose index, new board: must be rendered anew
    assert rig.config.board == "checkerboard:7x5:30"
    assert detect(f.left, parse_board_spec("checkerboard:7x5:30")).found
    assert not detect(f.left, parse_board_spec("checkerboard:9x6:25")).found


def test_a_paced_rig_that_falls_behind_stamps_frames_when_grabbed():
    import time

    class Slow(SyntheticRig):
        def render(self, index):
            time.sleep(0.05)  # slower than its 30 fps
            return super().render(index)

    rig = Slow(width=160, height=120, fps=30, paced=True)
    for _ in range(10):
        f = rig.read()
        # stamped before the 50 ms render, never on the schedule that is now 0.15 s behind
        assert 0.0 <= time.monotonic() - f.timestamp < 0.2
    assert f.timestamp - (rig._t0 + 9 / 30) > 0.1
