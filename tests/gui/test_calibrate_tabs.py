"""The Calibrate step's tabs at 1366x768: eight tabs did not fit ("Depth σ m…" was cut and
"Compare" hid behind the scroll arrows)."""

import os


def test_every_calibrate_tab_is_visible_at_1366x768(stepped_window, qtbot):
    w = stepped_window
    w.resize(1366, 768)
    w.steps.setCurrentRow(3)
    cal = w.page("calibrate")
    qtbot.waitUntil(lambda: cal.tabs.isVisible() and cal.tabs.width() > 0, timeout=5000)
    qtbot.wait(50)
    bar = cal.tabs.tabBar()
    names = [bar.tabText(i) for i in range(bar.count())]
    assert len(names) == 8, names
    # every tab lies inside the tab widget's width, its whole text shown (no eliding, no arrows)
    width = cal.tabs.width()
    for i, name in enumerate(names):
        r = bar.tabRect(i)
        left, right = bar.mapTo(cal.tabs, r.topLeft()).x(), bar.mapTo(cal.tabs, r.topRight()).x()
        assert left >= 0 and right <= width - 1 and right <= bar.width() - 1, (name, r, bar.width(), width)
        assert r.width() >= bar.fontMetrics().horizontalAdvance(name), (name, r.width())
    end = bar.mapTo(cal.tabs, bar.tabRect(len(names) - 1).topRight()).x()
    print("last tab ends at", end, "of", width)
    assert end < width - 40  # measured: 696 of 764 px (before: "Depth σ map" ran to 764, "Compare" hidden)


def test_the_compare_map_numbers_are_legible_at_1366x768(stepped_window, qtbot, tmp_path):
    """The depth-difference map had a number in each of its 12x8 cells, drawn at 560 px and
    shown smaller: tiny, overlapping, and no unit in the caption."""
    from dataclasses import replace

    import cv2
    import numpy as np

    from stereorig.core.calibrate.depth_sigma_map import label_scale
    from stereorig.core.io import save_calibration
    from stereorig.gui.widgets.calibration_diff import LABEL_EVERY, prepare

    w = stepped_window
    w.resize(1366, 768)
    w.steps.setCurrentRow(3)
    cal = w.page("calibrate")
    current = w.rig.source.true_calibration()
    C, _ = cv2.Rodrigues(np.radians([[0.0], [0.2], [0.0]]))
    older = replace(current, R=C @ current.R, T=C @ current.T, E=None, F=None).with_essential()
    # another calibration of the rig: every lens parameter moved a little (a row each in the table)
    lenses = {}
    for side in ("left", "right"):
        cam = getattr(older, side)
        lenses[side] = replace(cam, K=cam.K + np.array([[3.0, 0, 1.5], [0, 3.0, -1.0], [0, 0, 0]]))
    older = replace(older, **lenses)
    path = save_calibration(tmp_path / "older.yaml", older)
    d, dd, image = prepare(current, path, 2.0)
    cal.tabs.setCurrentWidget(cal.compare)
    cal.compare.set_diff(d, dd, image)
    qtbot.wait(100)
    if os.environ.get("STEREORIG_SHOTS"):
        w.grab().save(os.path.join(os.environ["STEREORIG_SHOTS"], "calibrate-compare-lenses.png"))
    caption = cal.compare.map_title.text()
    assert "in % of the depth" in caption and "±" in caption
    shown = cal.compare.pane.image.mapRectToScene(cal.compare.pane.image.boundingRect()).width()
    scale = label_scale(dd.pct.shape, current.image_size, image.shape[1], LABEL_EVERY)
    (tw, th), _ = cv2.getTextSize("-8.8", cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    zoom = shown / image.shape[1]
    # measured at 1366x768 with these 16 table rows: the map shown 244 px wide of 560 (zoom 0.44),
    # its numbers 12 px tall and 25 px wide, one per 2x2 cells (before: one per cell, 6 px tall)
    print("map shown", shown, "px; numbers", th * zoom, "px tall,", tw * zoom, "wide")
    assert th * zoom >= 11
    # no two numbers overlap: one per 2x2 block, its width within the block
    assert tw < LABEL_EVERY * image.shape[1] / dd.pct.shape[1]
