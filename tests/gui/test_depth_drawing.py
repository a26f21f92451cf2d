"""The Depth step draws what its workers made for drawing (issue 27): the images at the views'
on-screen size, the 3D view's points within a budget, a frozen frame at full size; the health
check runs in its own worker, not on the GUI thread."""

import threading

import numpy as np
from PySide6 import QtGui, QtWidgets
from tests.gui.conftest import pull

from stereorig.core.depth.display import drawn_size


def _rgb(img: QtGui.QImage) -> np.ndarray:
    img = img.convertToFormat(QtGui.QImage.Format_RGB888)
    a = np.frombuffer(img.constBits(), np.uint8).reshape(img.height(), img.bytesPerLine())
    return a[:, : img.width() * 3].reshape(img.height(), img.width(), 3).copy()


def _depth(window):
    window.resize(1366, 768)
    window.steps.setCurrentRow(4)
    page = window.page("depth")
    for _ in range(2):  # the first frame is drawn at full size and tells the workers the views' sizes
        pull(window)
        QtWidgets.QApplication.processEvents()  # laid out
    return page


def test_the_depth_views_draw_at_their_on_screen_size(stepped_window, qtbot):
    page = _depth(stepped_window)
    qtbot.wait(50)
    pull(stepped_window)
    item = page.last
    r, d = item.result, item.drawn
    assert d is not None
    full = r.disparity.shape[::-1]
    for pane, img, f in ((page.left_view, d.left, d.factors[0]), (page.disparity, d.colour, d.factors[1])):
        assert f > 1.2  # 640x480 in views of ~380 and ~290 px wide at 1366x768
        assert (img.shape[1], img.shape[0]) == drawn_size(r.view.shape, f * r.view.shape[1] / full[0])
        px = pane.image.sceneBoundingRect().width() * pane.devicePixelRatioF()  # on screen
        assert 0.9 * px <= img.shape[1] <= 1.1 * px  # as many pixels as the screen shows (the
        # layout may move a little between frames: the colour bar's labels)
        assert np.shares_memory(pane.image.image, img)  # as the worker made it: no copy here
        # over the full-size pixel grid: boxes, points and the mouse stay in full-size pixels
        rect = pane.image.mapRectToParent(pane.image.boundingRect())
        assert (round(rect.width()), round(rect.height())) == full
    # what the screen shows is the full image downscaled: the views drawn from the full-size
    # images (the frozen path) and from the drawn ones look the same
    shots = [_rgb(w.grab().toImage()).astype(int) for w in (page.left_view, page.disparity)]
    page._show(item, full=True)
    assert page.left_view.image.image.shape[:2] == r.view.shape[:2]
    again = [_rgb(w.grab().toImage()).astype(int) for w in (page.left_view, page.disparity)]
    for a, b in zip(shots, again):
        assert a.shape == b.shape
        # measured: 2.06 of 255 in the mean (left view, a textured scene: area-averaged pixels vs
        # the ones Qt's unsmoothed scaling picks) and 0.73 (colours, nearest both ways)
        assert np.abs(a - b).mean() < 3.0


def test_a_frozen_frame_is_drawn_at_full_size(stepped_window, qtbot):
    page = _depth(stepped_window)
    qtbot.wait(50)
    pull(stepped_window)
    assert page.left_view.image.image.shape[1] < page.last.result.view.shape[1]
    page.freeze_button.setChecked(True)  # to be zoomed into: every pixel
    assert page.left_view.image.image.shape[:2] == page.last.result.view.shape[:2]
    assert page.disparity.image.image.shape[:2] == page.last.result.colour.shape[:2]


def test_the_3d_view_draws_at_most_its_budget_of_the_clouds_points(stepped_window, qtbot):
    page = _depth(stepped_window)
    qtbot.waitUntil(lambda: page.cloud.view is not None, timeout=10000)
    page.drawing.budget = 1000
    qtbot.wait(150)  # the next cloud is due (10 Hz)
    pull(stepped_window)
    cloud = page.last.result.cloud
    assert cloud is not None and len(cloud) > 5000
    assert 500 < page.cloud.points <= 1000
    assert page.cloud.cloud_points == len(cloud)
    # the points drawn are the cloud's own (x, y, z) -> (x, z, -y)
    pos = page.cloud.scatter.pos
    k = len(cloud) // len(pos) + (len(cloud) % len(pos) > 0)
    np.testing.assert_array_equal(pos[:, 0], cloud.xyz[::k, 0][: len(pos)])
    np.testing.assert_array_equal(pos[:, 2], -cloud.xyz[::k, 1][: len(pos)])


def test_the_health_check_runs_in_its_worker_not_on_the_gui_thread(window, qtbot, monkeypatch):
    from stereorig.core.calibrate import health

    threads = []
    check = health.check_health

    def recorded(*a, **k):
        threads.append(threading.current_thread())
        return check(*a, **k)

    monkeypatch.setattr(health, "check_health", recorded)
    window.steps.setCurrentRow(4)
    page = window.page("depth")
    qtbot.waitUntil(lambda: page.health.reading is not None, timeout=20000)
    assert threads
    assert all(t is not threading.main_thread() for t in threads)
    assert {t.name for t in threads} == {"stereorig-" + page.HEALTH}
