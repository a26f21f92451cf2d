"""Numbers a first-time technician could not read: the σ map's "up to 6.2e+03 %" and the board
bow's "kx -0.04 mm, ky +0.17 mm (σ 0.036 / 0.027 mm)" with nothing saying whether it is fine."""

import numpy as np

from stereorig.core.calibrate.board_warp import advice
from stereorig.core.calibrate.depth_sigma_map import DepthSigmaMap


def _map(sigma):
    s = np.asarray(sigma, float)
    return DepthSigmaMap(0.61, np.arange(s.shape[1]) * 60.0, np.arange(s.shape[0]) * 60.0, s, (752, 480))


def test_a_sigma_beyond_100_percent_is_said_in_words():
    s = np.full((5, 7), 0.05)
    s[0, 0], s[-1, -1] = 6.2e3, 1.9e3  # the rig-752 set's corners: "up to 6.2e+03 %"
    d = _map(s).describe()
    assert "e+" not in d and d.endswith("above 100 % at the corners of the view (the lens model folds there)")
    s[2, 0] = 300.0  # a left edge cell too
    assert _map(s).describe().endswith("above 100 % at the edges of the view (the lens model folds there)")
    s[2, 3] = 150.0  # the middle of the view: not the lens model's fold
    assert _map(s).describe().endswith("above 100 % in 4 of 35 cells (depth there is not to trust)")
    s = np.full((5, 7), 0.05)
    s[0, 0] = 7.7
    assert _map(s).describe().endswith("0.05 % median over the view, up to 7.7 %")  # as before


def test_the_board_bow_says_whether_it_is_fine():
    # the opencv-stereo-calib set's bow: kx -0.041, ky +0.173 mm, σ 0.036 / 0.027 mm
    t = advice((-0.041, 0.173), (0.036, 0.027))
    assert t == (
        "board bow 0.17 mm (how far the board's middle stands out of the plane of its edges, ± 0.027 mm): "
        "flat enough, below 0.3 mm"
    )
    t = advice((0.8, -0.4), (0.003, 0.002))
    assert t.startswith("board bow 0.80 mm (") and "± 0.003 mm): not flat (fine below 0.3 mm)" in t
    assert t.endswith("glue the print to glass or aluminium")
    assert "± " not in advice((0.1, 0.05), (float("nan"), float("nan")))  # no σ: none said
