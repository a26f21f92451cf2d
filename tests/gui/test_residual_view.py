"""The Calibrate step's error vectors: drawn at a magnification that makes them visible."""

import numpy as np

from stereorig.gui.widgets.residual_view import ARROW_PX, ResidualView, vector_gain


def test_the_magnification_follows_the_residuals(qtbot):
    rng = np.random.default_rng(0)
    real = rng.normal(0, 0.15, (54, 2))  # a real rig's 0.2 px
    fine = rng.normal(0, 0.007, (54, 2))  # the corner model fit on the synthetic rig
    assert vector_gain(real) == 20
    assert vector_gain(fine) == 500
    for res in (real, fine):  # the typical arrow is drawn 0.4-1 x ARROW_PX long
        p90 = np.percentile(np.hypot(*res.T), 90) * vector_gain(res)
        assert 0.4 * ARROW_PX <= p90 <= ARROW_PX
    assert vector_gain(np.zeros((4, 2))) == 10  # an exact fit: no division by zero
    view = ResidualView()
    qtbot.addWidget(view)
    img = np.zeros((100, 100, 3), np.uint8)
    view.show_pair("pair 1, left", img, rng.uniform(10, 90, (54, 2)), fine)
    assert "x500" in view.image.label.toPlainText()
