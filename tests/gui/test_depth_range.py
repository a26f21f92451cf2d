"""Depth and Range check steps on the synthetic rig."""

from dataclasses import replace

import numpy as np
import pytest
from plyfile import PlyData
from PySide6 import QtCore, QtWidgets

from stereorig.core.depth.measure import roi_to_rectified
from stereorig.core.depth.rangecheck import RangeRow
from stereorig.core.io import read_pfm
from stereorig.core.rectification import rectify_points


def _depth(window, qtbot):
    window.steps.setCurrentRow(4)
    page = window.page("depth")
    qtbot.waitUntil(lambda: page.last is not None, timeout=15000)
    return page


def test_box_distance_matches_the_target(window, qtbot):
    src = window.rig.source
    src.set_target(2000.0)
    page = _depth(window, qtbot)
    page.disparity.set_roi(roi_to_rectified(window.rig.calibration, window.rig.geometry, src.target_roi()))
    roi = page.disparity.roi_rect()
    assert page.disparity.box_label.pos().x() == roi[0]  # the label moves with the box at once
    # a frame measured on this box (the centred box before it reads about 2 m too)
    qtbot.waitUntil(lambda: page.last.box is not None and page.last.box.roi_rect == roi, timeout=10000)
    # measured: 2.001 m for the 2.000 m target
    assert page.last.box.depth_m == pytest.approx(2.0, rel=0.005)
    assert "box: distance" in page.readout.text()
    label = page.disparity.box_label  # the value is also drawn in the view, at the box
    assert label.isVisible() and label.textItem.toPlainText().startswith("2.0")
    # the distance goes with its own ±: the depth's, scaled by distance / depth along the ray (it
    # had the depth's ± beside the distance); the read-out says which figure is which
    from stereorig.core.depth.display import distance_sigma_m as _along_ray

    b = page.last.box
    assert _along_ray(b) == pytest.approx(b.uncertainty_m * b.distance_m / b.point_rect_m[2])
    assert _along_ray(b) >= b.uncertainty_m  # the distance is at least the depth
    assert label.textItem.toPlainText() == f"{b.distance_m:.3f} m ± {_along_ray(b) * 1000:.0f} mm"
    assert f"distance {b.distance_m:.3f} ± {_along_ray(b):.3f} m from the left camera" in page.readout.text()
    assert f"(depth {b.depth_m:.3f} m)" in page.readout.text()
    assert (label.pos().x(), label.pos().y()) == roi[:2]
    # the cloud is built for the frames the 3D view takes (10 a second), and shown
    qtbot.waitUntil(lambda: page.cloud.points > 1000, timeout=5000)


@pytest.mark.slow
def test_a_frozen_scene_is_measured_again_when_the_box_moves(window, qtbot):
    src = window.rig.source
    src.set_target(2500.0)
    page = _depth(window, qtbot)
    page.disparity.set_roi((520, 40, 40, 30))  # the background wall first
    qtbot.waitUntil(
        lambda: page.last.box is not None and page.last.box.roi_rect == (520, 40, 40, 30), timeout=10000
    )
    page.set_frozen(True)
    frozen = page.last.result
    page.disparity.set_roi(roi_to_rectified(window.rig.calibration, window.rig.geometry, src.target_roi()))
    roi = page.disparity.roi_rect()
    qtbot.waitUntil(lambda: page.last.box is not None and page.last.box.roi_rect == roi, timeout=5000)
    assert page.frozen and page.last.result is frozen  # the same frame, measured on the new box
    assert page.last.box.depth_m == pytest.approx(2.5, rel=0.005)
    assert page.disparity.box_label.textItem.toPlainText().startswith("2.5")
    page.set_frozen(False)


def test_two_point_size_matches_the_card(window, qtbot):
    import cv2

    page = _depth(window, qtbot)
    page.mode.setCurrentIndex(1)
    calib, geom = window.rig.calibration, window.rig.geometry
    card = window.rig.source.objects()["card 400 mm"]
    pts3 = np.array([card[0] + [40, 100, 0], card[1] + [-40, 100, 0]])
    px, _ = cv2.projectPoints(pts3, np.zeros(3), np.zeros(3), calib.left.K, calib.left.D)
    rect = rectify_points(calib, geom, px.reshape(-1, 2), "left")
    page.disparity.add_point(*rect[0])
    page.disparity.add_point(*rect[1])
    qtbot.waitUntil(lambda: page.last.size_m is not None, timeout=10000)
    assert page.last.size_m == pytest.approx(0.320, abs=0.003)
    assert "mm apart" in page.readout.text()
    qtbot.waitUntil(lambda: page.disparity.size_label.isVisible(), timeout=3000)
    assert page.disparity.size_label.textItem.toPlainText().startswith(("31", "32"))
    assert not page.disparity.box_label.isVisible()
    page.mode.setCurrentIndex(0)  # back to the box: its read-out has no "two points" any more
    qtbot.waitUntil(lambda: page.last.size_m is None and page.last.box is not None, timeout=10000)
    qtbot.waitUntil(lambda: "box: distance" in page.readout.text(), timeout=3000)
    assert "apart" not in page.readout.text() and not page.disparity.size_label.isVisible()


@pytest.mark.slow
def test_parameters_change_the_disparity_and_freeze_keeps_the_frame(window, qtbot):
    page = _depth(window, qtbot)
    before = page.last
    page.matcher.controls["num_disparities"].setValue(32)
    qtbot.waitUntil(lambda: page.params.num_disparities == 32, timeout=3000)
    qtbot.waitUntil(
        lambda: (
            page.last is not before
            and page.last.result.stages_ms
            and np.nanmax(page.last.result.disparity) <= 32
        ),
        timeout=10000,
    )
    page.freeze_button.toggle()
    frozen = page.last.result  # (its box is measured again if it carried an earlier frame's)
    qtbot.wait(800)
    assert page.last.result is frozen and page.frozen
    assert page.last.measured_index == frozen.index
    page.freeze_button.toggle()
    qtbot.waitUntil(lambda: page.last.result is not frozen, timeout=5000)


@pytest.mark.slow
def test_save_scene_and_record(window, qtbot, tmp_path):
    page = _depth(window, qtbot)
    done = []
    w = page.save_scene_dialog(str(tmp_path / "scene"))
    w.returned.connect(done.append)
    qtbot.waitUntil(lambda: bool(done), timeout=20000)
    names = sorted(p.name for p in (tmp_path / "scene").iterdir())
    assert names == [
        "cloud.ply",
        "depth.png",
        "disparity.pfm",
        "disparity.png",
        "rect_left.png",
        "rect_right.png",
    ]
    ply = PlyData.read(str(tmp_path / "scene" / "cloud.ply"))
    assert ply["vertex"].count > 10000 and not ply.text
    assert read_pfm(tmp_path / "scene" / "disparity.pfm").shape == (480, 640)
    page.start_recording(str(tmp_path / "rec"))
    qtbot.waitUntil(lambda: page.recorder.written >= 5, timeout=20000)
    n = page.stop_recording()
    from stereorig.core.acquire.replay import ImageFolderSource

    src = ImageFolderSource(tmp_path / "rec" / "left", tmp_path / "rec" / "right").open()
    assert len(src) == n >= 5


@pytest.mark.slow
def test_the_3d_view_keeps_its_viewpoint(window, qtbot):
    page = _depth(window, qtbot)
    qtbot.waitUntil(lambda: page.cloud.view is not None and page.cloud.points > 0, timeout=10000)
    page.cloud.view.setCameraPosition(distance=3.3, elevation=40, azimuth=15)
    cam = page.cloud.camera()
    seen = {id(page.last)}
    qtbot.waitUntil(lambda: (seen.add(id(page.last)) or len(seen)) >= 50, timeout=60000)
    assert page.cloud.camera() == cam


@pytest.mark.slow
def test_range_check_auto_mode(window, qtbot, tmp_path):
    window.steps.setCurrentRow(5)
    page = window.page("range")
    page.frames.setValue(3)
    live = window.rig.source
    shown = []
    real = live.set_target
    live.set_target = lambda mm: (shown.append(mm), real(mm))  # the live view follows the run
    w = page.auto()
    assert w is not None and page.progress.value() == 0
    qtbot.waitUntil(lambda: page.worker is None, timeout=120000)
    assert len(page.rows) == 16 and page.table.rowCount() == 16
    assert all(r.frames == 3 for r in page.rows)  # the frames the technician asked for
    assert [round(v) for v in shown[:3]] == [1000, 1200, 1400] and shown[-1] is None
    rel = [abs(r.rel_error) for r in page.rows]
    assert max(rel) <= 0.005  # issue 5: within 0.5 % (measured 0.12 %)
    assert page.export_csv(str(tmp_path / "r.csv"))
    lines = (tmp_path / "r.csv").read_text().splitlines()
    assert len(lines) == 17 and lines[0].startswith("real_m,measured_m")
    assert "16 rows written to" in page.banner.text.text()  # it said nothing before
    # a path that cannot be written (its folder is a file): one message, no exception, rows kept
    (tmp_path / "a-file").write_text("x")
    assert not page.export_csv(str(tmp_path / "a-file" / "r.csv"))
    assert "Could not write" in page.banner.text.text() and len(page.rows) == 16
    page.table.selectRow(0)
    page.delete_selected()
    assert len(page.rows) == 15
    # a second run asks: Cancel leaves the table, Replace empties it first
    window.rig.add_range_rows([RangeRow(9.0, 9.01, 1.0, 0.01, 3)])

    def answer(label):
        def click():
            box = QtWidgets.QApplication.activeModalWidget()
            assert isinstance(box, QtWidgets.QMessageBox) and "holds 16 row(s)" in box.text()
            if label == "Cancel":
                box.button(QtWidgets.QMessageBox.Cancel).click()
            else:
                next(b for b in box.buttons() if b.text() == label).click()

        QtCore.QTimer.singleShot(200, click)

    answer("Cancel")
    assert page.auto() is None and len(page.rows) == 16 and page.worker is None
    answer("Replace the table")
    assert page.auto() is not None and page.rows == ()  # emptied before the run
    qtbot.waitUntil(lambda: page.worker is None, timeout=120000)
    assert len(page.rows) == 16 and all(r.real_m <= 4.0 for r in page.rows)


def test_range_check_auto_says_what_it_needs(window, qtbot):
    window.steps.setCurrentRow(5)
    page = window.page("range")
    window.rig.set_calibration(None)
    assert page.auto() is None and "needs a calibration" in page.banner.message


def test_range_check_record_a_row(window, qtbot):
    src = window.rig.source
    calib, geom = window.rig.calibration, window.rig.geometry
    window.steps.setCurrentRow(5)
    page = window.page("range")
    page.frames.setValue(3)
    for real in (1.5, 2.5):
        # pressed at once after moving the target and the box: frames grabbed before Record, or
        # measured on the old box, must not be averaged into the row
        src.set_target(1000 * real)
        page.view.set_roi(roi_to_rectified(calib, geom, src.target_roi()))
        page.real.setValue(real)
        page.record()
        assert not page.record_button.isEnabled()
        qtbot.waitUntil(lambda: page.record_button.isEnabled(), timeout=20000)
    assert [r.real_m for r in page.rows] == [1.5, 2.5]
    for r in page.rows:
        assert r.measured_m == pytest.approx(r.real_m, rel=0.005) and r.frames == 3
    # the colour bar spans what the colours do: the range searched, which follows the scene
    # (it was labelled with the one set: here 16, where the scene needs more)
    before = window.rig.matcher
    window.rig.set_matcher(replace(before, num_disparities=16))
    since = page._shown.result.index
    qtbot.waitUntil(lambda: page._shown.result.index > since + 3, timeout=10000)  # made with 16
    shown = page._shown.result
    assert page.job.params.num_disparities == 16 and shown.search_range[1] > 16
    assert page.view._range == shown.colour_range == tuple(float(v) for v in shown.search_range)
    window.rig.set_matcher(before)


@pytest.mark.slow
def test_range_check_record_without_valid_disparity_says_so(window, qtbot):
    window.steps.setCurrentRow(5)
    page = window.page("range")
    page.view.set_roi((0, 100, 16, 16))  # left edge: no disparity can be matched there
    page.frames.setValue(3)
    qtbot.waitUntil(lambda: "no distance" in page.live.text(), timeout=20000)
    assert "% of the box has a disparity" in page.live.text()  # the reason, not a number
    page.record()
    qtbot.waitUntil(lambda: page.record_button.isEnabled(), timeout=20000)
    assert page.rows == () and "nothing recorded" in page.banner.message
    assert "% of the box has a disparity" in page.banner.message


def _qimage_rgb(img) -> np.ndarray:
    from PySide6 import QtGui

    img = img.convertToFormat(QtGui.QImage.Format_RGB888)
    a = np.frombuffer(img.constBits(), np.uint8, img.bytesPerLine() * img.height())
    return a.reshape(img.height(), img.bytesPerLine())[:, : 3 * img.width()].reshape(
        img.height(), img.width(), 3
    )


@pytest.mark.slow
def test_the_3d_view_draws_the_cloud_in_its_own_gl_window(window, qtbot):
    """The cloud is rendered by real (software) OpenGL, and no QOpenGLWidget is in the window:
    one would make Qt composite the whole window through GL (55 % of a core under llvmpipe)."""
    from PySide6 import QtOpenGLWidgets

    from stereorig.gui.widgets.gl_view import grab_with_gl

    page = _depth(window, qtbot)
    qtbot.waitUntil(lambda: page.cloud.view is not None and page.cloud.points > 1000, timeout=10000)
    background = np.array([0x11, 0x11, 0x11])

    def drawn_share():
        rgb = _qimage_rgb(page.cloud.host.grab_image()).astype(int)
        return rgb, np.abs(rgb - background).sum(-1) > 30

    def colours(rgb, drawn):
        return len(np.unique(rgb[drawn] // 32, axis=0))

    # points, grid and axes (measured ~12 % of the view), coloured from the left image; the first
    # paint may come a moment later, and under load a first one held the grid and few points
    # (9 colours once in a CI run with a core kept busy)
    qtbot.waitUntil(lambda: drawn_share()[1].mean() > 0.03 and colours(*drawn_share()) > 10, timeout=10000)
    rgb, drawn = drawn_share()
    assert drawn.mean() > 0.03 and colours(rgb, drawn) > 10
    assert window.findChildren(QtOpenGLWidgets.QOpenGLWidget) == []
    shot = _qimage_rgb(grab_with_gl(window).toImage()).astype(int)
    c = page.cloud.host.container
    tl = c.mapTo(window, c.rect().topLeft())
    part = shot[tl.y() : tl.y() + c.height(), tl.x() : tl.x() + c.width()]
    assert (np.abs(part - background).sum(-1) > 30).mean() > 0.03  # screenshots include the 3D view


@pytest.mark.slow
def test_space_freezes_while_the_3d_view_has_the_focus(window, qtbot):
    from PySide6 import QtCore

    page = _depth(window, qtbot)
    qtbot.waitUntil(lambda: page.cloud.view is not None and page.cloud.view.isExposed(), timeout=10000)
    page.cloud.view.requestActivate()
    qtbot.waitUntil(lambda: page.cloud.view.isActive(), timeout=3000)
    qtbot.keyClick(page.cloud.view, QtCore.Qt.Key_Space)
    qtbot.waitUntil(lambda: page.frozen, timeout=3000)
    qtbot.keyClick(page.cloud.view, QtCore.Qt.Key_6, QtCore.Qt.ControlModifier)  # a menu shortcut
    qtbot.waitUntil(lambda: window.steps.currentRow() == 5, timeout=3000)
    page.freeze_button.setChecked(False)


@pytest.mark.slow
def test_3d_views_are_safe_after_the_window_closed(window, qtbot):
    """Closing deletes the GL windows first (Qt crashed at exit otherwise); late calls, such as
    the Calibrate step's staged drawing or a last frame, then do nothing instead of raising."""
    page = _depth(window, qtbot)
    qtbot.waitUntil(lambda: page.cloud.view is not None, timeout=10000)
    ext = window.page("calibrate").extrinsics
    window.steps.setCurrentRow(3)
    window.page("calibrate").tabs.setCurrentIndex(1)
    qtbot.waitUntil(lambda: ext.view is not None, timeout=5000)
    window.close()
    assert page.cloud.view is None and ext.view is None
    page.cloud.set_cloud(np.zeros((10, 3)), None)
    calib = window.rig.calibration
    ext.set_result(calib, [np.zeros((4, 3))], [np.zeros(3)], [np.array([0.0, 0.0, 500.0])])
    assert page.cloud.camera() == {}


@pytest.mark.slow
def test_the_hud_reports_skipped_frames_and_latency(window, qtbot):
    page = _depth(window, qtbot)
    qtbot.waitUntil(lambda: "skipped" in page.hud.text(), timeout=5000)
    # with a core busy elsewhere the first HUD tick came after only 2 frames were shown
    qtbot.waitUntil(lambda: page.shown_stats.summary()["frames"] >= 3, timeout=10000)
    s = page.shown_stats.summary()
    # the window's default synthetic rig is paced at its own rate: frames are shown, with a
    # grab-to-screen latency of at least one matcher call and far below a second
    assert s["frames"] >= 3 and 0.0 <= s["skipped_pct"] < 100.0  # 10-40 % skipped here (a benchmark figure)
    assert 5.0 < s["latency_ms_median"] < 1000.0
    assert "latency" in page.hud.text()
    # how often the box's read-out is new (counted in test_live; here: it is given)
    assert s["measured_per_s"] is not None and s["measured_per_s"] >= 0.0
    qtbot.waitUntil(lambda: "read-out\u00a0" in page.hud.text(), timeout=5000)
    page.set_frozen(True)
    qtbot.wait(600)  # the HUD refreshes every 500 ms
    assert "skipped" not in page.hud.text()  # nothing is being shown: no stale figure


def test_the_colour_range_is_the_loops_live_and_recolours_a_frozen_frame(window, qtbot):
    """Live, the loop colours with the range chosen and the bar is labelled with the range the
    colours span (with the range following the scene, the one searched, not the one set); a
    frozen frame is recoloured when the range or map changes (it kept the old colours)."""
    from stereorig.core.colour import colourise

    page = _depth(window, qtbot)
    r = page.last.result
    assert r.colour_mode == "matcher" and page.disparity._range == tuple(float(v) for v in r.search_range)
    page.range_mode.setCurrentIndex(2)  # 0-64 px
    qtbot.waitUntil(lambda: page.last.result.colour_mode == "fixed", timeout=5000)
    assert page.disparity._range == (0.0, 64.0)
    page.set_frozen(True)
    frozen = page.last.result
    page.range_mode.setCurrentIndex(0)
    assert page.last.result is frozen
    assert page.disparity._range == tuple(float(v) for v in frozen.search_range)
    k = frozen.matched_step
    expect = colourise(frozen.disparity[::k, ::k], *frozen.search_range, page.colours.cmap)
    assert np.array_equal(page.disparity.image.image, expect[..., ::-1])  # drawn as RGB
    page.colour_map.setCurrentText("grey")
    img = page.disparity.image.image
    assert np.array_equal(img[..., 0], img[..., 2])
    page.colour_map.setCurrentText("turbo")
    page.set_frozen(False)


@pytest.mark.slow
def test_the_colour_map_choice_reaches_the_view_the_bar_and_the_saved_png(window, qtbot, tmp_path):
    import cv2

    page = _depth(window, qtbot)
    page.colour_map.setCurrentText("grey")
    qtbot.waitUntil(lambda: page.job.options.colour_map == "grey", timeout=3000)
    shown = page.last
    qtbot.waitUntil(lambda: page.last is not shown, timeout=5000)
    img = page.disparity.image.image
    assert (
        img.ndim == 3
        and np.array_equal(img[..., 0], img[..., 1])
        and np.array_equal(img[..., 1], img[..., 2])
    )
    bar = page.disparity.bar.image
    assert np.array_equal(bar[..., 0], bar[..., 2]) and bar[..., 0].max() == 255
    done = []
    page.save_scene_dialog(str(tmp_path)).returned.connect(done.append)
    qtbot.waitUntil(lambda: bool(done), timeout=20000)
    png = cv2.imread(str(tmp_path / "disparity.png")).astype(int)
    assert np.array_equal(png[..., 0], png[..., 2])
    assert page.settings()["colour_map"] == "grey"
    page.colour_map.setCurrentText("turbo")


@pytest.mark.slow
def test_a_matcher_that_cannot_keep_up_is_named_with_what_to_change(window, qtbot):
    from stereorig.core.depth.matching import preset

    page = _depth(window, qtbot)
    # 8-path SGBM with a left-right check at 640x480, 128 disparities (a fixed range: the one
    # that follows the scene searches 64 here): far slower than 30 fps here
    page.matcher.set_params(preset("quality", num_disparities=128, auto_range=False), emit=True)
    qtbot.waitUntil(lambda: page.keep_up_hint.isVisible(), timeout=15000)
    text = page.keep_up_hint.text()
    assert "cannot keep up" in text and "scale to 0.5" in text
    assert "fewer disparities (128 searched now)" in text
    # block matching at half resolution on a 6 fps source: it keeps up even with a core busy
    # elsewhere (at 30 fps with a busy core it skipped 5-30 % of the frames, before and after
    # the box refinement changed: a benchmark figure, not a test), and the hint goes away
    from stereorig.core.acquire.synthetic import SyntheticRig

    window.rig.set_source(SyntheticRig(fps=6.0, paced=True), {})
    page.matcher.set_params(preset("fast", algorithm="bm", block_size=15, scale=0.5), emit=True)
    qtbot.waitUntil(lambda: not page.keep_up_hint.isVisible(), timeout=20000)
    # hysteresis: shown above 10 % skipped, hidden again only below 3 %
    page._update_keep_up_hint({"skipped_pct": 12.0})
    assert page.keep_up_hint.isVisible()
    page._update_keep_up_hint({"skipped_pct": 5.0})
    assert page.keep_up_hint.isVisible()
    page._update_keep_up_hint({"skipped_pct": 2.0})
    assert not page.keep_up_hint.isVisible()


def test_the_box_starts_in_the_middle_and_stays_where_it_was_put(window, qtbot):
    page = _depth(window, qtbot)
    w, h = page.last.result.disparity.shape[1], page.last.result.disparity.shape[0]
    x, y, bw, bh = page.disparity.roi_rect()
    assert abs(x + bw / 2 - w / 2) <= 2 and abs(y + bh / 2 - h / 2) <= 2 and bw == w // 6
    assert page.job.roi == (x, y, bw, bh)  # the live loop's consumer measures that box
    page.disparity.set_roi((20, 30, 40, 50))
    assert page.disparity.roi_rect() == (20, 30, 40, 50)
    page.disparity._size = None  # a new image size must not move a placed box
    shown = page.last
    qtbot.waitUntil(lambda: page.last is not shown, timeout=5000)
    assert page.disparity.roi_rect() == (20, 30, 40, 50)


class _Drag:
    """A left-button drag across the view, as pyqtgraph delivers it to the view box."""

    def __init__(self, view, a, b, finish, modifiers=None):
        from PySide6 import QtCore

        self._a, self._b = view.mapViewToScene(QtCore.QPointF(*a)), view.mapViewToScene(QtCore.QPointF(*b))
        self._finish, self._mods = finish, modifiers or QtCore.Qt.NoModifier
        self.accepted = False

    def button(self):
        from PySide6 import QtCore

        return QtCore.Qt.LeftButton

    def modifiers(self):
        return self._mods

    def buttonDownScenePos(self, *_):
        return self._a

    def scenePos(self):
        return self._b

    def lastScenePos(self):
        return self._a

    def buttonDownPos(self, *_):
        import pyqtgraph as pg

        return pg.Point(self._a)

    def pos(self):
        import pyqtgraph as pg

        return pg.Point(self._b)

    def lastPos(self):
        import pyqtgraph as pg

        return pg.Point(self._a)

    def isStart(self):
        return False

    def isFinish(self):
        return self._finish

    def accept(self):
        self.accepted = True

    def ignore(self):
        self.accepted = False


def test_dragging_on_the_view_draws_the_box_and_shift_drag_pans(window, qtbot):
    page = _depth(window, qtbot)
    view = page.disparity.view
    got = []
    page.disparity.roiChanged.connect(got.append)
    view.mouseDragEvent(_Drag(view, (300, 200), (360, 250), finish=False))
    view.mouseDragEvent(_Drag(view, (300, 200), (380, 260), finish=True))
    assert page.disparity.roi_rect() == (300, 200, 80, 60) and got[-1] == (300, 200, 80, 60)
    assert page.job.roi == (300, 200, 80, 60)  # what the live loop measures
    xs, ys = page.disparity.roi_shadow.getData()
    assert (min(xs), max(xs), min(ys), max(ys)) == (300, 380, 200, 260)  # the dark outline follows
    before = view.viewRange()
    from PySide6 import QtCore

    view.mouseDragEvent(_Drag(view, (300, 200), (340, 220), finish=True, modifiers=QtCore.Qt.ShiftModifier))
    assert page.disparity.roi_rect() == (300, 200, 80, 60)  # Shift-drag pans, the box stays
    assert view.viewRange() != before


@pytest.mark.slow
def test_range_check_rows_correct_a_wrong_baseline_and_yaw(window, qtbot, tmp_path):
    """Rows measured with a calibration whose baseline is 1 % long and yaw 0.05° off: the
    correction holds on rows held back and is saved as calib.v2.yaml beside the old file."""
    import cv2

    from stereorig.core.calibrate.covariance import project_both, triangulate_depth
    from stereorig.core.calibrate.crossval import depth_difference_pct
    from stereorig.core.depth.rangecheck import RangeRow
    from stereorig.core.io import save_calibration

    rig = window.rig
    true = rig.source.true_calibration()
    C, _ = cv2.Rodrigues(np.array([[0.0], [np.radians(0.05)], [0.0]]))
    wrong = replace(true, R=C @ true.R, T=C @ (1.01 * true.T), E=None, F=None).with_essential()
    rig.load_calibration(save_calibration(tmp_path / "calib.yaml", wrong))
    rows = []
    for z in (1.0, 1.5, 2.0, 2.5, 3.0, 3.5):
        pl, pr, _ = project_both(true, np.array([[0.0, 0.0, 1000.0 * z]]))
        rows.append(RangeRow(z, float(triangulate_depth(wrong, pl, pr)[0]) / 1000, 1.0, 0.001 * z * z, 3))
    rig.add_range_rows(rows)
    window.steps.setCurrentRow(5)
    page = window.page("range")
    seen = []

    def answer():
        box = QtWidgets.QApplication.activeModalWidget()
        seen.append(box.text())
        save = next(b for b in box.buttons() if b.text() == "Save the corrected calibration")
        (save if save.isEnabled() else box.button(QtWidgets.QMessageBox.Cancel)).click()  # never hang

    QtCore.QTimer.singleShot(300, answer)
    corr = page.correct()
    assert corr is not None and corr.worth_saving and "holds on rows held back" in seen[0]
    qtbot.waitUntil(lambda: rig.calibration_path == tmp_path / "calib.v2.yaml", timeout=10000)
    assert "saved as calib.v2.yaml" in page.banner.message and (tmp_path / "calib.yaml").exists()
    assert depth_difference_pct(true, rig.calibration, 3.0) < 0.05
    # the rows were measured with the old calibration: a second correction is refused
    assert page.correct() is None and "measured with another calibration" in page.banner.message
    rig.clear_range_rows()
    assert page.correct() is None and "at least 3" in page.banner.message


@pytest.mark.slow
def test_depth_says_when_the_cameras_differ_from_the_calibrations(window, qtbot):
    """Calibrated with the webcam look, run with the ideal one: other cameras; the line names them."""
    rig = window.rig
    webcam = rig.synthetic
    rig.set_calibration(replace(webcam.true_calibration(), camera_settings=webcam.camera_settings()))
    window.steps.setCurrentRow(4)
    page = window.page("depth")
    assert not page.settings_warning.isVisible()
    rig.open_source("synthetic:profile=ideal")
    qtbot.waitUntil(lambda: page.settings_warning.isVisible(), timeout=5000)
    assert "synthetic ideal camera (left)" in page.settings_warning.text()
    rig.set_calibration(replace(rig.calibration, camera_settings=rig.source.camera_settings()))
    qtbot.waitUntil(lambda: not page.settings_warning.isVisible(), timeout=5000)


@pytest.mark.slow
def test_tune_on_the_box_applies_better_settings(window, qtbot):
    src = window.rig.source
    src.set_target(1500.0)
    page = _depth(window, qtbot)
    page.disparity.set_roi(roi_to_rectified(window.rig.calibration, window.rig.geometry, src.target_roi()))
    roi = page.disparity.roi_rect()
    qtbot.waitUntil(lambda: page.last.roi == roi, timeout=10000)
    before = window.rig.matcher
    assert page.tune() is not None and not page.tune_button.isEnabled()
    qtbot.waitUntil(lambda: page.tune_worker is None, timeout=120000)
    text = page.tune_status.text()
    assert text.startswith("Tuned (") and "subpixel RMS" in text, text
    # the result is the rig's matcher (every view and the matcher panel follow), unless the
    # starting settings were already the best this machine could afford
    assert window.rig.matcher != before or "nothing changed" in text
    assert page.matcher.params() == window.rig.matcher


@pytest.mark.slow
def test_matched_at_half_scale_the_views_cover_the_full_grid_and_nothing_full_size_is_made_live(
    window, qtbot, tmp_path
):
    """At scale 0.5 the live loop sends the left view and the disparity colours at the matched
    size: they are drawn over the full-size pixel grid (the box, points and mouse stay in
    full-size pixels), the GUI thread never makes the full-size views, and a saved scene still
    holds them at full size."""
    src = window.rig.source
    src.set_target(2000.0)
    page = _depth(window, qtbot)
    window.rig.set_matcher(replace(window.rig.matcher, scale=0.5))
    qtbot.waitUntil(lambda: page.last.result.view.shape[:2] == (240, 320), timeout=10000)
    page.disparity.set_roi(roi_to_rectified(window.rig.calibration, window.rig.geometry, src.target_roi()))
    roi = page.disparity.roi_rect()
    qtbot.waitUntil(lambda: page.last.box is not None and page.last.box.roi_rect == roi, timeout=10000)
    assert page.last.box.depth_m == pytest.approx(2.0, rel=0.005)
    r = page.last.result
    assert r.colour.shape[:2] == (240, 320) and r.disparity.shape == (480, 640)
    for item in (page.left_view.image, page.disparity.image):
        rect = item.mapRectToParent(item.boundingRect())  # in the view's (full-size pixel) coordinates
        assert (rect.x(), rect.y(), rect.width(), rect.height()) == (0, 0, 640, 480)
    page.range_mode.setCurrentIndex(2)  # a fixed range: the loop colours with it, still small
    qtbot.waitUntil(lambda: page.last.result.colour_mode == "fixed", timeout=5000)
    assert page.last.result.colour_range == (0.0, 64.0) and page.disparity._range == (0.0, 64.0)
    item = page.disparity.image
    h, w = item.image.shape[:2]
    assert h <= 240 and w <= 320  # at most the matched size (drawn at the view's size)
    rect = item.mapRectToParent(item.boundingRect())
    assert (rect.width(), rect.height()) == (640, 480)
    qtbot.wait(500)
    assert page.last.result.full_views is None  # drawing and measuring did not make them
    done = []
    w = page.save_scene_dialog(str(tmp_path / "scene"))
    w.returned.connect(done.append)
    qtbot.waitUntil(lambda: bool(done), timeout=20000)
    import cv2

    assert cv2.imread(str(tmp_path / "scene" / "rect_left.png")).shape == (480, 640, 3)
    # both views in colour (rect_right.png was grey beside a colour rect_left.png)
    assert cv2.imread(str(tmp_path / "scene" / "rect_right.png"), cv2.IMREAD_UNCHANGED).shape == (480, 640, 3)
    window.rig.set_matcher(replace(window.rig.matcher, scale=1.0))


def test_range_table_figures_say_which_error_is_which_and_have_no_negative_zero():
    from stereorig.core.text import signed as _signed
    from stereorig.gui.widgets.range_table import COLUMN_TIPS, COLUMNS

    # the box's refined error and the Depth Quality Tool's per-pixel one read as contradictory
    # ("error % -0.000" beside "Z acc. % -0.53") without saying which is which
    assert "box error %" in COLUMNS and "pixel Z acc. %" in COLUMNS
    assert "refine" in COLUMN_TIPS["box error %"] and "unrefined" in COLUMN_TIPS["pixel Z acc. %"]
    assert _signed(-0.0000004, 3) == "0.000" and _signed(-0.0004, 3) == "0.000"
    assert _signed(-0.0006, 3) == "-0.001" and _signed(0.25, 2) == "+0.25"


@pytest.mark.slow
def test_the_readout_and_hud_keep_their_lines_so_the_images_do_not_jump(window, qtbot):
    page = _depth(window, qtbot)
    window.resize(1366, 768)
    qtbot.waitUntil(
        lambda: "box: distance" in page.readout.text() and "CPU" in page.hud.text(), timeout=10000
    )
    page.set_frozen(True)  # no new read-out meanwhile
    qtbot.wait(200)
    top = page.disparity.mapTo(page, page.disparity.rect().topLeft()).y()
    height = page.disparity.height()
    page.readout.setText("one short line")  # a read-out of one line instead of two
    qtbot.wait(200)
    assert (
        page.disparity.height() == height
        and page.disparity.mapTo(page, page.disparity.rect().topLeft()).y() == top
    )
    # the HUD's fields never break inside: "CPU" stays with its figure
    assert "CPU\u00a0" in page.hud.text() and "capture\u00a0" in page.hud.text()
    page.set_frozen(False)


@pytest.mark.slow
def test_an_empty_cloud_clears_the_3d_view(window, qtbot):
    """A depth cut nearer than the whole scene leaves no points: the view showed the old 8606."""
    page = _depth(window, qtbot)
    qtbot.waitUntil(lambda: page.cloud.view is not None and page.cloud.points > 1000, timeout=10000)
    page.set_frozen(True)  # no new cloud meanwhile
    page.cloud.set_cloud(np.zeros((0, 3)), None)
    assert page.cloud.points == 0 and not page.cloud.scatter.visible()
    page.cloud.set_cloud(np.ones((5, 3)), None)
    assert page.cloud.points == 5 and page.cloud.scatter.visible()
    page.set_frozen(False)


@pytest.mark.slow
def test_a_range_row_whose_box_was_not_flat_is_marked(window, qtbot):
    from dataclasses import replace

    from stereorig.core.depth.rangecheck import RangeRow

    window.steps.setCurrentRow(5)
    page = window.page("range")
    assert page.progress.format() == "no automatic run yet"  # not an empty box
    good = RangeRow(2.0, 2.001, 0.8, 0.004, 3, subpixel_rms_px=0.05)
    bad = replace(good, real_m=2.5, measured_m=3.72, subpixel_rms_px=5.9)  # across an edge: +49 %
    page.add_rows([good, bad])
    rows = {round(r.real_m, 1): i for i, r in enumerate(page.rows)}
    marked = page.table.item(rows[2.5], 0)
    assert "not on one flat surface" in marked.toolTip() and marked.background().color().name() == "#fce8e6"
    assert page.table.item(rows[2.0], 0).toolTip() == ""
