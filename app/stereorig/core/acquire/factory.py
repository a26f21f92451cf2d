"""One factory for every frame source: from a command-line spec string or from the Rig step's
settings dict. The sources themselves do not import each other or this module."""

from __future__ import annotations

import re

from stereorig.core.acquire.cameras import (
    BACKENDS,
    CameraSettings,
    SideBySideSource,
    UsbStereoSource,
    default_backend,
)
from stereorig.core.acquire.frames import FrameSource
from stereorig.core.acquire.replay import ImageFolderSource, VideoPairSource
from stereorig.core.acquire.synthetic import RigConfig, SyntheticRig
from stereorig.core.errors import SourceError

SOURCE_SPEC_HELP = (
    "synthetic[:key=value,...] (keys: width, height, fps, seed, board, baseline, roll, pitch, "
    "toe_in, voffset, profile = webcam or ideal, noise (ideal profile), paced, "
    "lens = pinhole or fisheye (wide angle), fov = the fisheye's diagonal degrees, "
    "period = frames a board pose is held, move = frames the board moves into each pose, "
    "exposure = ms, skew = ms the right camera lags); "
    "usb:LEFT,RIGHT[:WxH[@FPS]][:backend]; sbs:DEVICE[:WxH[@FPS]] "
    "(WxH is the whole side-by-side frame); sbsvideo:FILE; folders:LEFT_DIR,RIGHT_DIR or "
    "folders:DIR (one folder holding both: left*/right*, *_L/*_R, im0/im1, left/ + right/); "
    "videos:LEFT_FILE,RIGHT_FILE"
)


def _parse_mode(text: str) -> tuple[tuple[int, int], float | None]:
    m = re.fullmatch(r"(\d+)x(\d+)(?:@(\d+(?:\.\d+)?))?", text)
    if not m:
        raise SourceError(f"cannot read the mode '{text}': use WIDTHxHEIGHT or WIDTHxHEIGHT@FPS")
    return (int(m[1]), int(m[2])), (float(m[3]) if m[3] else None)


def source_from_spec(spec: str) -> FrameSource:
    """Build (not open) a source from a command-line spec; see SOURCE_SPEC_HELP."""
    kind, _, rest = spec.partition(":")
    kind = kind.strip().lower()
    try:
        if kind == "synthetic":
            keys = {
                "width": ("width", int),
                "height": ("height", int),
                "fps": ("fps", float),
                "seed": ("seed", int),
                "board": ("board", str),
                "baseline": ("baseline_mm", float),
                "roll": ("roll_deg", float),
                "pitch": ("pitch_deg", float),
                "toe_in": ("toe_in_deg", float),
                "voffset": ("vertical_offset_mm", float),
                "noise": ("noise_sigma", float),
                "profile": ("profile", str),
                "lens": ("lens", str),
                "fov": ("fov_deg", float),
                "period": ("board_period", int),
                "move": ("board_move_frames", int),
                "exposure": ("exposure_ms", float),
                "skew": ("capture_skew_ms", float),
                "paced": ("paced", lambda v: v.lower() in ("1", "true", "yes")),
            }
            kw = {}
            for item in filter(None, rest.split(",")) if rest else []:
                k, _, v = item.partition("=")
                if k not in keys:
                    raise SourceError(f"unknown synthetic rig option '{k}'; {SOURCE_SPEC_HELP}")
                name, conv = keys[k]
                kw[name] = conv(v.replace(";", ":")) if name == "board" else conv(v)
            return SyntheticRig(RigConfig(**kw))
        if kind == "usb":
            parts = rest.split(":")
            ids = [int(x) for x in parts[0].split(",")]
            if len(ids) != 2:
                raise SourceError("usb: give two device numbers, e.g. usb:0,1")
            size, fps, backend = (640, 480), 30.0, default_backend()
            for p in parts[1:]:
                if p in BACKENDS:
                    backend = p
                else:
                    size, f = _parse_mode(p)
                    fps = f or fps
            mk = lambda i: CameraSettings(i, backend, size, fps)  # noqa: E731
            return UsbStereoSource(mk(ids[0]), mk(ids[1]))
        if kind == "sbs":
            parts = rest.split(":")
            size, fps = ((1280, 480), 30.0)
            if len(parts) > 1:
                size, f = _parse_mode(parts[1])
                fps = f or fps
            dev = int(parts[0])
            return SideBySideSource(dev, CameraSettings(dev, default_backend(), size, fps))
        if kind == "sbsvideo":
            return SideBySideSource(rest)
        if kind in ("folders", "videos"):
            a, sep, b = rest.partition(",")
            if kind == "folders" and not sep:
                return ImageFolderSource(a, None)  # one folder holding both cameras' images
            if not sep:
                raise SourceError(f"{kind}: give two paths separated by a comma")
            return ImageFolderSource(a, b) if kind == "folders" else VideoPairSource(a, b)
    except ValueError as e:
        raise SourceError(f"cannot read the source '{spec}' ({e}); {SOURCE_SPEC_HELP}") from None
    raise SourceError(f"unknown source '{spec}'; {SOURCE_SPEC_HELP}")


def source_from_dict(spec: dict) -> FrameSource:
    """Build (not open) a source from the Rig step's settings (the dict saved as 'last_source')."""
    kind = spec["kind"]
    size = (int(spec["width"]), int(spec["height"]))
    if kind == "synthetic":
        return SyntheticRig(
            width=size[0],
            height=size[1],
            fps=float(spec["fps"]),
            seed=int(spec["seed"]),
            baseline_mm=float(spec["baseline_mm"]),
            profile=str(spec.get("profile", "webcam")),
            lens=str(spec.get("lens", "pinhole")),
            paced=True,
            **{k: float(v) for k, v in spec.get("misalignment", {}).items()},
        )
    if kind == "usb":

        def cam(i):
            return CameraSettings(
                int(i),
                spec["backend"],
                size,
                float(spec["fps"]),
                "MJPG" if spec["mjpg"] else "",
                not spec["autofocus_lock"],
                None if spec["exposure"] == -20 else spec["exposure"],
                None if spec["gain"] < 0 else spec["gain"],
            )

        return UsbStereoSource(cam(spec["left"]), cam(spec["right"]))
    if kind == "sbs":
        d = int(spec["sbs_device"])
        return SideBySideSource(d, CameraSettings(d, spec["backend"], size, float(spec["fps"])))
    if kind == "folders":
        return ImageFolderSource(
            spec["left_folder"],
            spec.get("right_folder") or None,
            loop=bool(spec.get("loop", True)),
            fps=float(spec["fps"]),
        )
    # replays at the Rig step's frame rate, looping as its Loop box says (as image folders do)
    if kind == "videos":
        return VideoPairSource(
            spec["left_video"],
            spec["right_video"],
            fps=float(spec.get("fps", 0.0)),
            loop=bool(spec.get("loop", True)),
        )
    if kind == "sbsvideo":
        return SideBySideSource(
            spec["sbs_video"], fps=float(spec.get("fps", 0.0)), loop=bool(spec.get("loop", True))
        )
    raise SourceError(f"unknown source type {kind}")


def open_source(spec: str | dict) -> FrameSource:
    """Build (not open) a source from a spec string (see SOURCE_SPEC_HELP) or a settings dict."""
    return source_from_dict(spec) if isinstance(spec, dict) else source_from_spec(spec)
