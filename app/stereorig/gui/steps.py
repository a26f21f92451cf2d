"""The workflow steps, declared once: the side bar, the View menu, shortcuts and persistence
are built from this list."""

from __future__ import annotations

from dataclasses import dataclass

from stereorig.gui.pages.align_page import AlignPage
from stereorig.gui.pages.calibrate_page import CalibratePage
from stereorig.gui.pages.capture_page import CapturePage
from stereorig.gui.pages.depth_page import DepthPage
from stereorig.gui.pages.range_page import RangePage
from stereorig.gui.pages.rig_page import RigPage


@dataclass(frozen=True)
class Step:
    key: str
    title: str
    factory: object  # callable(rig=..., bridge=...) -> Page
    shortcut: str


STEPS: tuple[Step, ...] = (
    Step("rig", "Rig", RigPage, "Ctrl+1"),
    Step("align", "Align", AlignPage, "Ctrl+2"),
    Step("capture", "Capture", CapturePage, "Ctrl+3"),
    Step("calibrate", "Calibrate", CalibratePage, "Ctrl+4"),
    Step("depth", "Depth", DepthPage, "Ctrl+5"),
    Step("range", "Range check", RangePage, "Ctrl+6"),
)
