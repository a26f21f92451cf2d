"""Exchanging a source's left and right camera (cameras plugged the other way round): the Rig
step's settings with their left and right fields exchanged where the source has them (two USB
cameras, two image folders, two videos), and :class:`SwappedSource`, which exchanges each
frame's images, for any other source (one folder, a side-by-side camera or video, a source
built in a script)."""

from __future__ import annotations

from dataclasses import replace

from stereorig.core.acquire.frames import FrameSource, StereoFrame
from stereorig.core.acquire.replay import ImageFolderSource

# settings fields that name one camera each, by source kind
SIDE_FIELDS = {
    "usb": ("left", "right"),
    "folders": ("left_folder", "right_folder"),
    "videos": ("left_video", "right_video"),
}


def swapped_spec(spec: dict | None) -> dict | None:
    """The settings with the two cameras exchanged, or None when they name no camera per side
    (one folder holding both, a side-by-side camera, the synthetic rig, no settings)."""
    if not spec or spec.get("kind") not in SIDE_FIELDS:
        return None
    a, b = SIDE_FIELDS[spec["kind"]]
    if spec.get(a) in (None, "") or spec.get(b) in (None, ""):
        return None
    out = dict(spec)
    out[a], out[b] = spec[b], spec[a]
    return out


class SwappedSource(FrameSource):
    """*inner* with left and right exchanged in every frame (timestamps too). Replay controls
    and other attributes are the inner source's."""

    def __init__(self, inner: FrameSource):
        self.inner = inner

    kind = property(lambda self: self.inner.kind)

    def open(self):
        self.inner.open()
        return self

    def read(self) -> StereoFrame:
        f = self.inner.read()
        return replace(f, left=f.right, right=f.left, t_left=f.t_right, t_right=f.t_left)

    def close(self):
        self.inner.close()

    @property
    def size(self):
        return self.inner.size

    @property
    def fps(self):
        return self.inner.fps

    @property
    def is_open(self):
        return self.inner.is_open

    @property
    def name(self):
        return f"{self.inner.name} (left and right exchanged)"

    def __len__(self):
        return len(self.inner)

    def __getattr__(self, item):  # pause, step, position, loop... of a replay
        if item == "inner":
            raise AttributeError(item)
        return getattr(self.inner, item)


def swap_source(source: FrameSource, spec: dict | None) -> tuple[FrameSource, dict]:
    """The source (not opened) and settings with the two cameras exchanged: from the settings
    when they name a camera per side, undoing an earlier exchange, or exchanging the frames."""
    from stereorig.core.acquire.factory import source_from_dict

    spec = dict(spec or {})
    other = swapped_spec(spec) if "width" in spec else None  # the Rig step's full settings
    if other is not None:
        return source_from_dict(other), other
    spec["swapped"] = not spec.get("swapped", False)
    if isinstance(source, SwappedSource):
        return source.inner, spec
    if isinstance(source, ImageFolderSource) and source.right:
        return ImageFolderSource(source.right, source.left, loop=source.loop, fps=source._fps), spec
    return SwappedSource(source), spec
