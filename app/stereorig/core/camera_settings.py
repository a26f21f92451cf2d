"""Camera settings that travel with a calibration (issue 14.5).

A webcam's focal length moves with its focus: autofocus, a different resolution or other
cameras make a calibration wrong without any error to see. The settings a source reports
(resolution, frame rate, exposure, gain, focus, autofocus, white balance, and the camera's name
as the OS gives it) are stored in the capture session, then in the calibration file (extra keys
OpenCV ignores); :func:`compare_settings` says, in sentences, what differs now.

Each camera's settings are a flat dict; a value the driver does not report is None, never a
number that looks valid.
"""

from __future__ import annotations

import math

import cv2

KEYS = (
    "name",
    "resolution",
    "fps",
    "exposure",
    "gain",
    "focus",
    "autofocus",
    "white_balance",
    "auto_white_balance",
)
_PROPS = {  # what cv2.VideoCapture reports for each key
    "fps": cv2.CAP_PROP_FPS,
    "exposure": cv2.CAP_PROP_EXPOSURE,
    "gain": cv2.CAP_PROP_GAIN,
    "focus": cv2.CAP_PROP_FOCUS,
    "autofocus": cv2.CAP_PROP_AUTOFOCUS,
    "white_balance": cv2.CAP_PROP_WB_TEMPERATURE,
    "auto_white_balance": cv2.CAP_PROP_AUTO_WB,
}
WORDS = {
    "name": "camera",
    "resolution": "resolution",
    "fps": "frame rate",
    "exposure": "exposure",
    "gain": "gain",
    "focus": "focus",
    "autofocus": "autofocus",
    "white_balance": "white balance",
    "auto_white_balance": "automatic white balance",
}
# differences that change the geometry (the focal length or the image) come first and are
# warnings; exposure, gain and white balance change the images' look, not the depth
GEOMETRY = ("name", "resolution", "focus", "autofocus")


def empty(resolution=None, name=None) -> dict:
    out = dict.fromkeys(KEYS)
    out["name"] = name
    out["resolution"] = list(resolution) if resolution else None
    return out


def from_capture(cap, name: str | None = None) -> dict:
    """What an open cv2.VideoCapture reports. Backends return -1 (or raise) for properties they
    do not have; those are None."""
    out = empty(name=name)
    try:
        w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        out["resolution"] = [w, h] if w > 0 and h > 0 else None
    except cv2.error:
        pass
    for key, prop in _PROPS.items():
        try:
            v = float(cap.get(prop))
        except (cv2.error, TypeError, ValueError):
            continue
        if not math.isfinite(v) or v == -1:
            continue
        if key in ("autofocus", "auto_white_balance"):
            out[key] = bool(v)
        elif key == "fps" and v <= 0:
            continue
        else:
            out[key] = v
    return out


def clean(d) -> dict | None:
    """A settings dict read from a file: only the known keys, with plain values (anything
    else is None), or None when it is not a dict."""
    if not isinstance(d, dict):
        return None
    out = empty()
    for k in KEYS:
        v = d.get(k)
        if k == "name":
            out[k] = str(v) if isinstance(v, str) and v else None
        elif k == "resolution":
            ok = isinstance(v, (list, tuple)) and len(v) == 2 and all(isinstance(x, (int, float)) for x in v)
            out[k] = [int(v[0]), int(v[1])] if ok else None
        elif k in ("autofocus", "auto_white_balance"):
            out[k] = bool(v) if isinstance(v, (bool, int, float)) else None
        else:
            out[k] = float(v) if isinstance(v, (int, float)) and math.isfinite(v) else None
    return out


def _same(key, a, b) -> bool:
    if key in ("fps",):
        return abs(a - b) <= 0.5
    if isinstance(a, float) or isinstance(b, float):
        return abs(float(a) - float(b)) <= 1e-6 * max(1.0, abs(float(a)))
    return a == b


def fmt(key, v) -> str:
    """A setting's value in words (resolution as WxH, booleans as on/off)."""
    if key == "resolution":
        return f"{v[0]}x{v[1]}"
    if isinstance(v, bool):
        return "on" if v else "off"
    if isinstance(v, float):
        return f"{v:g}"
    return f"'{v}'" if key == "name" else str(v)


def compare_settings(calibrated: dict | None, now: dict | None) -> list[str]:
    """Sentences saying how the cameras now differ from the ones the calibration was made with
    (both {"left": {...}, "right": {...}}); [] when nothing known differs. Geometry first."""
    out = []
    if not calibrated:
        return out
    now = now or {}
    for side in ("left", "right"):
        c, n = calibrated.get(side) or {}, now.get(side) or {}
        # a recording knows its resolution only: nothing else to say about what it does not report
        replay = all(n.get(k) is None for k in KEYS if k != "resolution")
        for key in sorted(KEYS, key=lambda k: (k not in GEOMETRY, KEYS.index(k))):
            a, b = c.get(key), n.get(key)
            if a is None:
                continue
            if b is None:
                if key in GEOMETRY and key != "name" and not replay:
                    out.append(
                        f"the {side} camera's driver does not report its {WORDS[key]} now (it was "
                        f"{fmt(key, a)} at calibration): check it by hand"
                    )
                continue
            if not _same(key, a, b):
                out.append(f"{side} {WORDS[key]} is {fmt(key, b)}, calibrated with {fmt(key, a)}")
        if n.get("autofocus") is True:
            out.append(
                f"the {side} camera's autofocus is on: focusing changes the focal length and the "
                "calibration with it — turn autofocus off"
                + (
                    " (it was on at calibration too: then recalibrate with it off)"
                    if c.get("autofocus")
                    else ""
                )
            )
    return list(dict.fromkeys(out))  # the autofocus sentence once, even if both paths add it


def describe(settings: dict | None) -> str:
    """One line per camera, for the Parameters tab and `describe`."""
    if not settings:
        return "camera settings: not recorded (calibrated from image files)"
    lines = []
    for side in ("left", "right"):
        s = settings.get(side) or {}
        parts = [
            f"{WORDS[k]} {fmt(k, s[k])}" if s.get(k) is not None else f"{WORDS[k]} not reported" for k in KEYS
        ]
        lines.append(f"{side}: " + ", ".join(parts))
    return "\n".join(lines)
