"""The window over the rig's stepping mode: frames are pulled on demand and every consumer runs
on each one before the next, so these tests are exact and never wait on the clock."""

import threading

import pytest
from tests.gui.conftest import pull

from stereorig.core.depth.measure import roi_to_rectified


@pytest.mark.slow
def test_no_live_threads_run_in_stepping_mode(stepped_window):
    w = stepped_window
    assert not [t for t in threading.enumerate() if t.name.startswith("stereorig") and t.is_alive()]
    pull(w, 3)
    assert w.rig.latest().index == 2
    assert w.page("rig").left_view.image.image is not None


@pytest.mark.slow
@pytest.mark.parametrize("roll", [2.0, -1.0])
def test_the_roll_gauge_reads_the_misalignment_set_on_the_rig_page(stepped_window, roll):
    w = stepped_window
    w.page("rig").misalignment.set_values({"roll_deg": roll})
    w.steps.setCurrentRow(1)
    page = w.page("align")
    assert page.misalignment.boxes["roll_deg"].value() == roll
    pull(w)  # the change is applied before this frame; the gauges and the views run on it
    assert w.rig.source.config.roll_deg == roll
    assert page.gauges.roll.value == pytest.approx(roll, abs=0.3)  # measured 1.99 and -1.00
    assert page.gauges.roll.ok is False and "Roll the right camera" in page.gauges.advice.text()
    assert page.left_view.image.image.shape[:2] == (480, 640)


@pytest.mark.slow
def test_each_align_mode_is_drawn_from_the_frame_it_was_made_for(stepped_window):
    w = stepped_window
    w.steps.setCurrentRow(1)
    page = w.page("align")
    for i in range(page.mode.count()):
        page.mode.setCurrentIndex(i)
        pull(w)
        f = page._shown
        assert f is not None and f.mode == page.mode.currentText() and f.index == w.rig.latest().index
        assert (f.right is None) == (f.mode in ("Anaglyph (red-cyan)", "Blend"))


def test_the_box_on_the_target_reads_its_distance_frame_by_frame(stepped_window):
    w = stepped_window
    src = w.rig.source
    src.set_target(2000.0)
    w.steps.setCurrentRow(4)
    page = w.page("depth")
    page.disparity.set_roi(roi_to_rectified(w.rig.calibration, w.rig.geometry, src.target_roi()))
    pull(w)
    assert page.last.result.index == w.rig.latest().index  # the frame just pulled, no other
    assert page.last.box.distance_m == pytest.approx(2.0, rel=0.01)
    assert "2.0" in page.readout.text()


@pytest.mark.slow
def test_an_ideal_mount_reads_green_once_the_lenses_offset_is_known(stepped_window):
    """The synthetic rig's lenses put their principal points 4 px apart vertically: with its
    calibration known the gauge leaves that out and an unmisaligned rig reads ~0 px, green."""
    w = stepped_window
    w.steps.setCurrentRow(1)
    page = w.page("align")
    pull(w)
    rep = page._last_result.report
    assert abs(rep.vertical_offset_px) < 0.5 and rep.ok_vertical  # measured -0.07 px (4.03 raw)
    assert rep.lens_offset_px == pytest.approx(4.0, abs=0.5)
    # said, in grey, apart from the advice (it read red beside green gauges)
    assert "the lenses make by themselves" in page.gauges.notes.text()
    assert "the lenses make by themselves" not in page.gauges.advice.text()
    # a calibration of another image size: the raw offset, and the page says why
    from dataclasses import replace

    c = w.rig.calibration
    other = replace(c, left=replace(c.left, size=(752, 480)), right=replace(c.right, size=(752, 480)))
    w.rig.set_calibration(other)
    pull(w)
    rep = page._last_result.report
    assert rep.vertical_offset_px > 3 and rep.lens_offset_px == 0.0
    assert "The calibration is for 752x480 images, these cameras deliver 640x480" in page.gauges.notes.text()
    w.rig.set_calibration(None)  # without a calibration: the raw offset
    pull(w)
    assert page._last_result.report.vertical_offset_px > 3 and not page.gauges.notes.isVisible()
