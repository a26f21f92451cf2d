"""Frame sources behind one interface: two USB cameras, one side-by-side camera, replay of
folders or videos, and the synthetic rig (``stereorig.core.acquire.synthetic``).

``read()`` returns a :class:`StereoFrame` (BGR uint8 images, timestamps in seconds on the
monotonic clock) or raises :class:`SourceError` with a sentence for the technician.

The sources live in ``frames`` (StereoFrame, FrameSource, EndOfStream), ``cameras`` (USB and
side-by-side cameras, BACKENDS, RESOLUTION_PRESETS, list_cameras) and ``replay`` (image folders,
video pairs); this module re-exports them so ``from stereorig.core.acquire.sources import ...``
keeps working. Patch a name in its own module (e.g. ``cameras.list_cameras``), not here.
"""

from __future__ import annotations

from stereorig.core.acquire.cameras import (
    BACKENDS,
    RESOLUTION_PRESETS,
    CameraInfo,
    CameraSettings,
    SideBySideSource,
    UsbStereoSource,
    default_backend,
    list_cameras,
    open_capture,
)
from stereorig.core.acquire.frames import EndOfStream, FrameSource, StereoFrame
from stereorig.core.acquire.replay import ImageFolderSource, VideoPairSource
from stereorig.core.errors import SourceError

__all__ = [
    "BACKENDS",
    "RESOLUTION_PRESETS",
    "CameraInfo",
    "CameraSettings",
    "EndOfStream",
    "FrameSource",
    "ImageFolderSource",
    "SideBySideSource",
    "SourceError",
    "StereoFrame",
    "UsbStereoSource",
    "VideoPairSource",
    "default_backend",
    "list_cameras",
    "open_capture",
]
