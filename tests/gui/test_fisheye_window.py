"""The wide-angle rig in the window: the Rig step's fisheye lenses, the Calibrate step's fisheye
model, and depth through the fisheye rectification."""

import numpy as np
import pytest
from tests.gui.conftest import pull

from stereorig.core.calibrate.boards import parse_board_spec
from stereorig.core.calibrate.calibration import detect_pairs
from stereorig.core.depth.measure import roi_to_rectified
from stereorig.core.jobs import run_job


def test_the_wide_rig_measures_through_its_fisheye_calibration(stepped_window):
    w = stepped_window
    rig_page = w.page("rig")
    rig_page.lens.setCurrentIndex(rig_page.lens.findData("fisheye"))
    rig_page.apply()
    src = w.rig.source
    assert src.config.lens == "fisheye" and w.rig.calibration.fisheye
    src.set_target(2000.0)
    w.steps.setCurrentRow(4)
    page = w.page("depth")
    page.disparity.set_roi(roi_to_rectified(w.rig.calibration, w.rig.geometry, src.target_roi()))
    pull(w)
    assert page.last.result.index == w.rig.latest().index
    assert page.last.box.distance_m == pytest.approx(2.0, rel=0.01)
    # the rectified view keeps the lenses' resolution at the centre
    assert w.rig.geometry.focal_px == pytest.approx(w.rig.calibration.left.fx, rel=0.01)
    assert rig_page.spec()["lens"] == "fisheye"


@pytest.mark.slow
def test_calibrate_with_the_fisheye_model(window, qtbot):
    from stereorig.core.acquire.synthetic import SyntheticRig

    rig = SyntheticRig(board="checkerboard:9x6:30", board_period=1, seed=1, lens="fisheye")
    frames = [rig.read() for _ in range(16)]
    obs = run_job(
        detect_pairs(
            [(i, f"pair {i}", f.left, f.right) for i, f in enumerate(frames)],
            parse_board_spec("checkerboard:9x6:30"),
        )
    )
    window.steps.setCurrentRow(3)
    cal = window.page("calibrate")
    cal.model.setCurrentIndex(cal.model.findData("fisheye"))
    # the fisheye model has no tangential terms and estimates fx and fy apart
    assert not cal.tangential.isEnabled() and not cal.fix_aspect.isEnabled()
    cal.fix_aspect.setChecked(True)
    assert cal.options().model == "fisheye" and not cal.options().fix_aspect_ratio
    assert cal.start(obs) is not None
    qtbot.waitUntil(lambda: cal.result is not None and cal.worker is None, timeout=60000)
    c = cal.result.calibration
    assert c.fisheye and c.left.fx == pytest.approx(rig.left_intr.fx, rel=1e-3)
    table = cal.params

    def rows():
        return {
            table.item(r, 0).text(): table.item(r, 2).text()
            for r in range(table.rowCount())
            if table.item(r, 0) and table.item(r, 2)
        }

    qtbot.waitUntil(lambda: "left k4" in rows(), timeout=10000)
    assert "left p1" not in rows()
    assert float(rows()["left fx (px)"]) > 0  # from the covariance: cv2.fisheye reports none
    cal.model.setCurrentIndex(cal.model.findData("radial3"))
    assert cal.tangential.isEnabled() and cal.fix_aspect.isEnabled()
    assert np.isfinite(cal.result.epipolar_rms_px)
