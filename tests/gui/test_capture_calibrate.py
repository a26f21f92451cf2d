"""Capture and Calibrate steps on the synthetic rig and the OpenCV sample pairs."""

import html
import json
import time

import cv2
import numpy as np
import pytest
import yaml
from PySide6 import QtCore, QtGui

from stereorig.cli import main as cli_main
from stereorig.core.calibrate.session import Session
from stereorig.core.io import load_calibration


def _capture(window, qtbot, folder, count=6, interval=0.4):
    window.steps.setCurrentRow(2)
    page = window.page("capture")
    page.folder.setText(str(folder))
    page.board.set_spec("checkerboard:9x6:30")
    qtbot.waitUntil(lambda: window.rig.source.config.board == "checkerboard:9x6:30", timeout=5000)
    page.count.setValue(count)
    page.interval.setValue(interval)
    page.start()
    qtbot.waitUntil(lambda: not page.running, timeout=60000)
    return page


@pytest.mark.slow
def test_timed_capture_writes_pairs_and_manifest(window, qtbot, tmp_path):
    page = _capture(window, qtbot, tmp_path / "s", count=6)
    assert page.kept_in_run == 6
    assert sorted(p.name for p in (tmp_path / "s" / "left").glob("*.png")) == [
        f"{i:02d}.png" for i in range(1, 7)
    ]
    m = json.loads((tmp_path / "s" / "session.json").read_text())
    assert len(m["pairs"]) == 6 and m["board"] == "checkerboard:9x6:30"
    assert page.strip.indices() == [1, 2, 3, 4, 5, 6]
    assert page.coverage.values()["x"] > 0.2
    assert page.heat_left.image.image is not None
    rejected = [r for ok, r in page.log if not ok]
    assert all(
        ("too close" in r)
        or ("moved" in r)
        or ("not found" in r)
        or ("neither view" in r)
        or ("blurred" in r)
        for r in rejected
    )
    assert len(Session.open(tmp_path / "s").pairs) == 6
    # enough samples? the calibration so far is solved after each pair, its depth σ plotted
    sp = page.samples
    qtbot.waitUntil(lambda: sp.assessment is not None and sp.assessment.pairs == 6, timeout=30000)
    assert sorted(sp.history) == [3, 4, 5, 6] and sp.history[6] < sp.history[3]
    assert sp.advice.text() and not sp.assessment.enough  # 6 pairs do not cover the view
    window.rig.set_accuracy_target(0.01)  # the rig's one value: the panel follows and re-assesses
    assert sp.target.value() == 0.01
    qtbot.waitUntil(lambda: "above the target 0.01 %" in sp.advice.text(), timeout=30000)
    page.delete_pair(3)
    assert page.strip.indices() == [1, 2, 4, 5, 6]
    assert [p.index for p in Session.open(tmp_path / "s").pairs] == [1, 2, 4, 5, 6]


def test_capture_now_and_live_corners(window, qtbot, tmp_path):
    window.steps.setCurrentRow(2)
    page = window.page("capture")
    page.folder.setText(str(tmp_path / "s"))
    page.board.set_spec("checkerboard:9x6:30")
    qtbot.waitUntil(lambda: window.rig.source.config.board == "checkerboard:9x6:30", timeout=5000)
    qtbot.waitUntil(
        lambda: page._last_preview is not None and page._last_preview.left is not None, timeout=5000
    )
    assert len(page._last_preview.left) == 54
    page.capture_now()
    qtbot.waitUntil(lambda: len(page.log) == 1, timeout=5000)


@pytest.mark.slow
def test_live_corners_are_drawn_where_the_board_is_in_the_frame_shown(window, qtbot):
    """A board jumping to a new pose every 4 frames: the corners drawn are those of the image
    shown (they trailed beside a moving board when drawn over a newer frame)."""
    from stereorig.core.calibrate.boards import detect, parse_board_spec

    window.steps.setCurrentRow(2)
    page = window.page("capture")
    page.board.set_spec("checkerboard:9x6:30")
    qtbot.waitUntil(lambda: window.rig.source.config.board == "checkerboard:9x6:30", timeout=5000)
    window.rig.show_synthetic_board("checkerboard:9x6:30", hold_s=4 / 30)
    spec = parse_board_spec("checkerboard:9x6:30")
    checked = 0
    for _ in range(60):
        qtbot.wait(60)
        xs, ys = page.left_view.markers.getData()
        if page.markers_index is None or xs is None or len(xs) != 54:
            continue
        shown = page.left_view.image.image  # the RGB image on screen
        det = detect(shown[..., ::-1].copy(), spec)
        if det.found:
            d = np.linalg.norm(det.corners - np.stack([xs, ys], 1), axis=1)
            assert (
                min(d.mean(), np.linalg.norm(det.corners[::-1] - np.stack([xs, ys], 1), axis=1).mean()) < 2.0
            )
            checked += 1
    assert checked >= 3


def test_the_capture_panel_keeps_its_width(window, qtbot, tmp_path):
    window.steps.setCurrentRow(2)
    page = window.page("capture")
    qtbot.wait(100)
    w0, views0 = page.side.width(), page.left_view.width()
    deep = tmp_path / ("a-long-folder-name-" * 4) / "session-with-a-long-name"
    page.choose_folder(str(deep))
    page.last.setText("rejected: board moved during the shot (237.4 px) — hold the board still " * 2)
    qtbot.wait(200)
    assert page.side.width() == w0 and page.left_view.width() == views0
    assert page.session_label.toolTip() == str(deep)


def test_calibrate_in_a_worker_while_the_window_ticks(window, qtbot, tmp_path, capsys):
    _capture(window, qtbot, tmp_path / "s", count=8, interval=0.3)
    window.steps.setCurrentRow(3)
    cal = window.page("calibrate")
    ticks = []
    t = QtCore.QTimer(interval=10)
    t.timeout.connect(lambda: ticks.append(time.perf_counter()))
    t.start()
    t_start = time.perf_counter()
    w = cal.start()
    assert w is not None and cal.cancel_button.isEnabled()
    returned = []
    w.returned.connect(lambda _: returned.append(time.perf_counter()))
    qtbot.waitUntil(lambda: cal.worker is None, timeout=30000)
    qtbot.wait(300)
    t.stop()
    during = np.array([x for x in ticks if x <= returned[0]])
    gaps = np.diff(np.concatenate([[t_start], during])) * 1e3
    print(
        f"event loop during the solve: {len(during)} ticks in {1e3 * (returned[0] - t_start):.0f} ms, "
        f"longest gap {gaps.max():.0f} ms"
    )
    # the window kept running during the solve (measured: longest gap 20-40 ms; a solve on the
    # GUI thread would block it for its whole 1-3 s); speed belongs to the benchmarks
    assert len(during) >= 3 and gaps.max() < 1000
    c = cal.result.calibration
    assert len(c.pairs_used) == 8 and c.rms < 0.2
    assert c.baseline_mm == pytest.approx(80, rel=2e-3)
    assert window.rig.calibration is c
    assert cal.chart.indices == list(c.pairs_used)
    assert cal.params.value("baseline (mm)") == f"{c.baseline_mm:.3f}"
    assert "Verdict" in cal.verdict.text()
    v = cal.current_verdict
    assert (v.grade == "good") == (v.deciding == ())
    assert all(f"<b>{html.escape(r)}</b>" in cal.verdict.text() for r in v.deciding)
    assert cal.chart.getAxis("left").autoSIPrefix is False  # the axis reads px, not "(x0.001)"
    # 8 pairs are too few to cross-validate: the verdict says what is missing
    qtbot.waitUntil(lambda: "cross-validation needs at least 10 pairs" in cal.verdict.text(), timeout=30000)
    # the overall value is in the legend, which sits above every bar
    names = [label.text for _, label in cal.chart.plotItem.legend.items]
    assert any(n.startswith("overall ") and n.endswith(" px") for n in names)
    qtbot.waitUntil(cal.chart.legend_clear_of_bars, timeout=3000)
    # the 3D extrinsics view draws the cameras, boards and the baseline label with real GL
    cal.tabs.setCurrentIndex(1)
    ext = cal.extrinsics
    qtbot.waitUntil(lambda: ext.view is not None and ext.view.isExposed(), timeout=5000)
    qtbot.wait(300)
    img = ext.host.grab_image().convertToFormat(QtGui.QImage.Format_RGB888)
    rgb = np.frombuffer(img.constBits(), np.uint8).reshape(img.height(), img.bytesPerLine())
    rgb = rgb[:, : 3 * img.width()].reshape(img.height(), img.width(), 3).astype(int)
    assert (np.abs(rgb - 0x1E).sum(-1) > 30).mean() > 0.01  # lines drawn on the #1e1e1e background
    assert "Error while drawing item" not in capsys.readouterr().err  # pyqtgraph prints, not raises
    cal.tabs.setCurrentIndex(0)
    # exclude one pair: the chart and the RMS follow, without re-detection
    rms0 = c.rms
    cal.chart.toggle(c.pairs_used[0])
    cal.exclude_selected()
    qtbot.waitUntil(lambda: cal.worker is None and cal.result.calibration.rms != rms0, timeout=30000)
    assert c.pairs_used[0] not in cal.chart.indices and len(cal.chart.indices) == 7
    assert f"{cal.result.calibration.rms:.4f}" in cal.status.text()
    cal.restore_excluded()
    qtbot.waitUntil(lambda: cal.worker is None and len(cal.chart.indices) == 8, timeout=30000)
    # export and re-import
    assert cal.export(str(tmp_path / "calib.yaml"))
    fs = cv2.FileStorage(str(tmp_path / "calib.yaml"), cv2.FILE_STORAGE_READ)
    assert fs.getNode("M1").mat().shape == (3, 3)
    fs.release()
    ros = yaml.safe_load((tmp_path / "right.yaml").read_text())
    assert ros["projection_matrix"]["rows"] == 3
    back, _ = load_calibration(tmp_path / "calib.yaml")
    assert back.rms == pytest.approx(cal.result.calibration.rms)
    assert window.load_calibration(str(tmp_path / "calib.yaml"))
    assert cal.save_report(str(tmp_path / "report.pdf"))
    pdf = (tmp_path / "report.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and b"stereorig calibration report" in pdf
    assert (tmp_path / "report.pdf").stat().st_mode & 0o777 == 0o666 & ~_umask()  # honours the umask
    assert not (tmp_path / "report.png").exists() and not (tmp_path / "report.txt").exists()


def _umask() -> int:
    import os

    m = os.umask(0)
    os.umask(m)
    return m


@pytest.mark.slow
def test_cancel_calibration(window, qtbot, tmp_path):
    _capture(window, qtbot, tmp_path / "s", count=4, interval=0.3)
    cal = window.page("calibrate")
    cal.start()
    cal.cancel()
    qtbot.waitUntil(lambda: cal.worker is None, timeout=30000)
    assert cal.result is None and "cancelled" in cal.status.text()


@pytest.mark.slow
def test_gui_calibration_of_the_opencv_pairs_matches_the_cli(window, qtbot, tmp_path, shared, capsys):
    d = shared / "opencv-stereo-calib"
    for side in ("left", "right"):
        (tmp_path / side).mkdir()
        for p in d.glob(f"{side}*.jpg"):
            (tmp_path / side / p.name).symlink_to(p)
    window.steps.setCurrentRow(2)
    page = window.page("capture")
    page.folder.setText(str(tmp_path / "session"))
    page.board.set_spec("checkerboard:9x6:25")
    done = []
    page.import_pairs(tmp_path / "left", tmp_path / "right", done=done.append)
    qtbot.waitUntil(lambda: bool(done), timeout=30000)
    assert len(window.rig.session.pairs) == 13
    window.steps.setCurrentRow(3)
    cal = window.page("calibrate")
    cal.start()
    qtbot.waitUntil(lambda: cal.worker is None and cal.result is not None, timeout=30000)
    assert (
        cli_main(
            [
                "calibrate",
                "--left",
                str(tmp_path / "left"),
                "--right",
                str(tmp_path / "right"),
                "--board",
                "checkerboard:9x6:25",
                "-o",
                str(tmp_path / "cli.yaml"),
                "--json",
                "-q",
            ]
        )
        == 0
    )
    cli = json.loads(capsys.readouterr().out)
    g = cal.result.calibration
    assert g.rms == pytest.approx(cli["rms"], abs=1e-9)
    assert g.left.fx == pytest.approx(cli["left"]["fx"], abs=1e-6)
    assert g.baseline_mm == pytest.approx(cli["baseline_mm"], abs=1e-6)


def test_board_editor_explains_bad_boards(window):
    page = window.page("capture")
    page.board.cols.setValue(6)
    page.board.rows.setValue(6)
    assert "square checkerboard" in page.board.error.text()
    page.board.rows.setValue(5)
    assert page.board.error.text() == ""


@pytest.mark.slow
def test_import_one_folder_holding_both_cameras_says_how_it_paired(window, qtbot, tmp_path, shared):
    window.steps.setCurrentRow(2)
    page = window.page("capture")
    page.folder.setText(str(tmp_path / "session"))
    page.board.set_spec("checkerboard:9x6:25")
    done = []
    page.import_pairs(shared / "opencv-stereo-calib", done=done.append)  # one folder, no right one
    qtbot.waitUntil(lambda: bool(done), timeout=30000)
    assert len(window.rig.session.pairs) == 13
    msg = page.banner.message
    assert "imported 13 of 13 pairs" in msg and "left*/right*" in msg and "left01.jpg + right01.jpg" in msg
    # the wrong board: none imported, said as an error, each reason once with its count (it read
    # "imported 0 of 20" in blue, the same reason four times)
    page.folder.setText(str(tmp_path / "session2"))
    page.board.set_spec("checkerboard:7x5:25")
    done.clear()
    page.import_pairs(shared / "opencv-stereo-calib", done=done.append)
    qtbot.waitUntil(lambda: bool(done), timeout=30000)
    msg = page.banner.message
    assert (
        "imported 0 of 13 pairs" in msg and "#fce8e6" in page.banner.styleSheet()  # the error style
    )
    reasons = msg.split("skipped: ", 1)[1].split("; ")
    assert len(reasons) == len(set(r.split(" (")[0] for r in reasons)) and "pairs, e.g." in msg, msg


def test_cross_validation_tab_and_verdict_line(window, qtbot, board_rig_frames):
    from stereorig.core.calibrate.boards import parse_board_spec
    from stereorig.core.calibrate.calibration import detect_pairs
    from stereorig.core.jobs import run_job

    _, frames = board_rig_frames
    items = [(i, f"pair {i}", f.left, f.right) for i, f in enumerate(frames[:20])]
    obs = run_job(detect_pairs(items, parse_board_spec("checkerboard:9x6:30")))
    window.steps.setCurrentRow(3)
    cal = window.page("calibrate")
    assert cal.start(obs) is not None
    qtbot.waitUntil(lambda: cal.crossval.cross_validation is not None, timeout=60000)
    cv = cal.crossval.cross_validation
    assert cv.consistent and sum(cv.halves) == len(cal.result.calibration.pairs_used)
    assert "cross-validation: the halves agree" in cal.verdict.text()
    curves = [c for c in cal.crossval.plotItem.listDataItems() if c.name()]
    # each split's predicted σ, the disagreement line, the two splits' differences
    assert len(curves) == 5 and all(np.isfinite(c.yData).all() for c in curves)
    # the working distance lives in the rig model: changing it re-runs the cross-validation there
    cal.working.setValue(1.5)
    assert window.rig.working_distance_m == 1.5
    qtbot.waitUntil(
        lambda: (
            cal.crossval.cross_validation is not None and 1.5 in cal.crossval.cross_validation.distances_m
        ),
        timeout=60000,
    )
    window.rig.set_working_distance(2.5)  # a change made elsewhere shows here (and on Capture)
    assert cal.working.value() == 2.5 and window.page("capture").samples.working.value() == 2.5
    cal.tabs.setCurrentWidget(cal.crossval)
    qtbot.waitUntil(
        lambda: (
            cal.crossval.cross_validation is not None and 2.5 in cal.crossval.cross_validation.distances_m
        ),
        timeout=60000,
    )


def test_delete_pair_is_enabled_only_with_a_pair_selected(qtbot):
    import numpy as np

    from stereorig.gui.widgets.thumbnail_strip import ThumbnailStrip

    strip = ThumbnailStrip()
    qtbot.addWidget(strip)
    assert not strip.delete_button.isEnabled()  # no pairs: nothing to delete
    strip.add(3, np.zeros((48, 64, 3), np.uint8))
    strip.list.setCurrentRow(0)
    assert strip.delete_button.isEnabled()
    with qtbot.waitSignal(strip.deleteRequested) as sig:
        strip.delete_button.click()
    assert sig.args == [3]
    strip.clear()
    assert not strip.delete_button.isEnabled()


def test_charts_that_count_pairs_tick_whole_numbers_only(qtbot):
    from stereorig.gui.widgets.error_chart import ErrorChart

    chart = ErrorChart()
    qtbot.addWidget(chart)
    chart.resize(400, 200)
    axis = chart.getAxis("bottom")
    for lo, hi in ((0.0, 1.0), (0.0, 3.0), (0.0, 60.0)):  # empty, 3 pairs, 60 pairs
        spacings = [s for s, _ in axis.tickSpacing(lo, hi, 400)]
        assert spacings and all(s >= 1 and float(s).is_integer() for s in spacings), (lo, hi, spacings)
