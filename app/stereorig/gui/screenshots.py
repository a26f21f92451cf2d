"""Screenshots of every page, for the README and for a person to look at."""

from __future__ import annotations

from pathlib import Path

from stereorig.gui.steps import STEPS


def save_page_screenshots(window, folder, wait) -> list[Path]:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for i, step in enumerate(STEPS):
        window.steps.setCurrentRow(i)
        wait(1500 if step.key == "align" else 600)
        p = folder / f"{i + 1}-{step.key}.png"
        window.grab().save(str(p))
        out.append(p)
    # the alignment step with a misaligned synthetic rig, in anaglyph
    window.steps.setCurrentRow(1)
    page = window.page("align")
    if page.misalignment.isVisible():
        page.misalignment.set_values({"roll_deg": 1.5, "pitch_deg": 0.4}, emit=True)
        page.mode.setCurrentText("Anaglyph (red-cyan)")
        wait(3500)
    p = folder / "2-align-anaglyph.png"
    window.grab().save(str(p))
    out.append(p)
    page.mode.setCurrentIndex(0)
    return out
