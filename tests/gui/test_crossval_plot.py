"""The Cross-validation tab's title: the measurement, never cut off mid-word."""

from stereorig.core.calibrate.crossval import CrossValidation
from stereorig.gui.widgets.crossval_plot import CrossValidationPlot


def test_the_title_is_the_measurement_and_the_cause_stays_in_the_verdict(qtbot):
    plot = CrossValidationPlot()
    qtbot.addWidget(plot)
    verdict = (
        "the halves disagree (interleaved): their depths are 4.85 % apart at 0.466 m, 10 × the 0.46 % "
        "predicted — the board may have flexed or a camera moved during capture; check the board is "
        "rigid and the cameras are fixed, then capture again"
    )
    z = (1.0, 2.0, 3.0, 4.0)
    cv = CrossValidation((10, 10), z, (0.3, 0.5, 0.7, 0.9), (0.1, 0.2, 0.3, 0.4), (0.3, 0.5, 0.7, 0.9),
                         (0.1, 0.2, 0.3, 0.4), None, verdict, False)  # fmt: skip
    plot.set_cross_validation(cv)
    title = plot.plotItem.titleLabel.text
    assert "…" not in title and "flexed" not in title
    assert "the halves disagree (interleaved)" in title
    short = CrossValidation((10, 10), z, (0.3,) * 4, (0.5,) * 4, (0.3,) * 4, (0.5,) * 4, 2.0,
                            "the halves agree: 0.30 % apart at 2 m (predicted σ 0.50 %)", True)  # fmt: skip
    plot.set_cross_validation(short)
    assert "0.30 % apart at 2 m" in plot.plotItem.titleLabel.text


def test_small_percentages_are_not_rescaled(qtbot):
    plot = CrossValidationPlot()
    qtbot.addWidget(plot)
    z = (1.0, 2.0, 3.0, 4.0)
    cv = CrossValidation((10, 10), z, (0.03,) * 4, (0.1,) * 4, (0.04,) * 4, (0.1,) * 4, None,
                         "the halves agree: 0.03 % apart at 2 m (predicted σ 0.10 %)", True)  # fmt: skip
    plot.set_cross_validation(cv)
    # the axis reads 0.03, not "30 (x0.001)"
    assert plot.getAxis("left").autoSIPrefixScale == 1.0
