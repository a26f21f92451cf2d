"""Screenshots of every page, for the README and for a person to look at."""

from __future__ import annotations

from pathlib import Path

from stereorig.gui.steps import STEPS
from stereorig.gui.widgets.gl_view import grab_with_gl


def save_page_screenshots(window, folder, wait) -> list[Path]:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for i, step in enumerate(STEPS):
        window.steps.setCurrentRow(i)
        wait(1500 if step.key == "align" else 600)
        p = folder / f"{i + 1}-{step.key}.png"
        grab_with_gl(window).save(str(p))
        out.append(p)
    # the alignment step with a misaligned synthetic rig, in anaglyph
    window.steps.setCurrentRow(1)
    page = window.page("align")
    if page.misalignment.isVisible():
        page.misalignment.set_values({"roll_deg": 1.5, "pitch_deg": 0.4})
        page.mode.setCurrentText("Anaglyph (red-cyan)")
        wait(3500)
    p = folder / "2-align-anaglyph.png"
    grab_with_gl(window).save(str(p))
    out.append(p)
    page.mode.setCurrentIndex(0)
    return out


def save_workflow_screenshots(window, folder, wait, session_folder) -> list[Path]:
    """Capture 15 pairs on the synthetic rig, calibrate them, and photograph both steps."""
    folder = Path(folder)
    out = []
    window.steps.setCurrentRow(2)
    cap = window.page("capture")
    cap.folder.setText(str(session_folder))
    cap.board.set_spec("checkerboard:9x6:30")
    cap.count.setValue(15)
    cap.interval.setValue(0.5)
    wait(1000)
    cap.start()
    for _ in range(600):
        if not cap.running:
            break
        wait(100)
    wait(800)
    out.append(folder / "3-capture.png")
    grab_with_gl(window).save(str(out[-1]))
    # the side panel scrolled to "Enough samples?" (the assessment of the 15 pairs)
    for _ in range(100):
        if cap.samples.worker is None and cap.samples.assessment is not None:
            break
        wait(100)
    cap.side.ensureWidgetVisible(cap.samples)
    wait(500)
    out.append(folder / "3-capture-samples.png")
    grab_with_gl(window).save(str(out[-1]))
    cap.side.verticalScrollBar().setValue(0)
    window.steps.setCurrentRow(3)
    cal = window.page("calibrate")
    cal.measured.setValue(80.0)
    cal.start()
    for _ in range(600):
        if cal.worker is None and cal.result is not None and cal.cv_worker is None:
            break
        wait(100)
    wait(1000)
    cal.chart.toggle(cal.result.calibration.pairs_used[2])
    wait(300)
    for k, name in (
        (0, "4-calibrate.png"),
        (1, "4-calibrate-extrinsics.png"),
        (2, "4-calibrate-parameters.png"),
        (3, "4-calibrate-rectification.png"),
        (4, "4-calibrate-depth-resolution.png"),
        (5, "4-calibrate-cross-validation.png"),
    ):
        cal.tabs.setCurrentIndex(k)
        wait(800)
        out.append(folder / name)
        grab_with_gl(window).save(str(out[-1]))
    cal.tabs.setCurrentIndex(0)
    # the Depth step with a target at 2 m and a box on it
    from stereorig.core.depth.reconstruction import roi_to_rectified

    src = window.rig.source
    if hasattr(src, "set_target"):
        src.set_target(2000.0)
    window.steps.setCurrentRow(4)
    depth = window.page("depth")
    wait(1500)
    if hasattr(src, "target_roi"):
        depth.disparity.set_roi(
            roi_to_rectified(window.rig.calibration, window.rig.geometry, src.target_roi())
        )
    wait(3000)
    out.append(folder / "5-depth.png")
    grab_with_gl(window).save(str(out[-1]))
    if hasattr(src, "set_target"):
        src.set_target(None)
    window.steps.setCurrentRow(5)
    rng = window.page("range")
    wait(800)
    if rng.auto() is not None:
        for _ in range(1200):
            if rng.worker is None:
                break
            wait(100)
    wait(1000)
    out.append(folder / "6-range.png")
    grab_with_gl(window).save(str(out[-1]))
    return out
