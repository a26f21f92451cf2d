"""What a cheap webcam does to the light that reaches it, for the synthetic rig: defocus,
vignetting, gain and white balance, signal-dependent sensor noise, a tone curve, 8-bit
quantisation and MJPEG compression, each camera with its own settings.

Two profiles: ``ideal`` (constant noise of ``noise_sigma`` grey levels and nothing else: the rig
the project was first tuned on) and ``webcam`` (the default: two cheap USB webcams on a bar).
The chain runs on the rendered, noise-free image of each camera; ``clean`` skips the random
parts (noise and compression) so tests can compare against the image before the sensor.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

PROFILES = ("webcam", "ideal")


@dataclass(frozen=True)
class CameraLook:
    """One camera's imaging chain. Noise is σ² = read_noise² + shot_gain · signal (grey
    levels, signal 0..255 after gain), the usual Poisson-plus-read model of a CMOS sensor.
    ``vignette`` is the relative loss of light at the image corner (0.3 = 30 % darker), about
    a centre offset by ``vignette_centre`` (fractions of the width and height)."""

    gain: float = 1.0
    white_balance: tuple[float, float, float] = (1.0, 1.0, 1.0)  # B, G, R multipliers
    gamma: float = 1.0  # out = 255 (in / 255) ** gamma
    vignette: float = 0.0
    vignette_centre: tuple[float, float] = (0.0, 0.0)
    defocus_sigma: float = 0.0  # px, Gaussian
    read_noise: float = 1.0
    shot_gain: float = 0.0
    jpeg_quality: int | None = None  # None = no compression

    def noise_sigma(self, signal: float | np.ndarray) -> np.ndarray:
        """Noise σ (grey levels) at a signal level."""
        s = np.maximum(np.asarray(signal, np.float32), 0)
        return np.sqrt(self.read_noise**2 + self.shot_gain * s)


# Two cheap webcams of one model, as they come: the right one a little darker, warmer, with
# a softer lens and more fall-off; MJPEG at the quality such cameras use (75-85), and noise of
# σ ≈ 2.3 in the shadows to 3.6 at white.
WEBCAM_LOOKS = (
    CameraLook(
        gain=1.0,
        white_balance=(1.0, 1.0, 1.0),
        gamma=1.0,
        vignette=0.28,
        vignette_centre=(0.01, -0.01),
        defocus_sigma=0.55,
        read_noise=1.8,
        shot_gain=0.045,
        jpeg_quality=82,
    ),
    CameraLook(
        gain=0.9,
        white_balance=(1.06, 1.0, 0.93),
        gamma=0.92,
        vignette=0.36,
        vignette_centre=(-0.02, 0.015),
        defocus_sigma=0.75,
        read_noise=2.0,
        shot_gain=0.05,
        jpeg_quality=77,
    ),
)


def ideal_looks(noise_sigma: float, exposure_ratio: float = 1.0) -> tuple[CameraLook, CameraLook]:
    """The ideal rig: constant noise, the right camera's brightness scaled by exposure_ratio."""
    return (
        CameraLook(read_noise=noise_sigma),
        CameraLook(gain=exposure_ratio, read_noise=noise_sigma),
    )


_VIGNETTE: dict = {}


def _vignette_map(look: CameraLook, shape) -> np.ndarray:
    key = (look.vignette, look.vignette_centre, shape)
    m = _VIGNETTE.get(key)
    if m is None:
        h, w = shape
        cx = w * (0.5 + look.vignette_centre[0])
        cy = h * (0.5 + look.vignette_centre[1])
        ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
        r2 = ((xs - cx) ** 2 + (ys - cy) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
        # cos^4-like fall-off scaled so the corner loses `vignette` of its light
        m = (1.0 - look.vignette * np.minimum(r2, 1.5) ** 1.0).astype(np.float32)
        if len(_VIGNETTE) > 8:
            _VIGNETTE.clear()
        _VIGNETTE[key] = m
    return m


def expose(look: CameraLook, image: np.ndarray) -> np.ndarray:
    """The deterministic part of the chain (before the sensor's noise): defocus, vignetting,
    gain and white balance. Float32 BGR, grey levels."""
    img = image.astype(np.float32)
    if look.defocus_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), look.defocus_sigma)
    scale = np.float32(look.gain)
    if look.vignette > 0:
        img *= (_vignette_map(look, img.shape[:2]) * scale)[..., None]
    elif scale != 1:
        img *= scale
    wb = np.asarray(look.white_balance, np.float32)
    if img.ndim == 3 and not np.all(wb == 1):
        img *= wb
    return img


_TONE: dict = {}


def _tone_lut(gamma: float) -> np.ndarray:
    lut = _TONE.get(gamma)
    if lut is None:
        lut = _TONE[gamma] = np.clip(255.0 * (np.arange(256) / 255.0) ** gamma + 0.5, 0, 255).astype(np.uint8)
    return lut


def develop(look: CameraLook, exposed: np.ndarray, unit_noise: np.ndarray | None) -> np.ndarray:
    """The sensor and the camera's processing on an exposed image: signal-dependent noise
    (from *unit_noise*, standard normal of the same shape; None = no noise), quantisation to
    8 bits, the tone curve and JPEG compression."""
    img = exposed
    if unit_noise is not None:
        sigma = look.noise_sigma(img)
        img = img + unit_noise * sigma
    out = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    if look.gamma != 1.0:
        out = cv2.LUT(out, _tone_lut(look.gamma))
    if look.jpeg_quality is not None and unit_noise is not None:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(look.jpeg_quality)])
        if ok:
            out = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    return out


def apply_look(look: CameraLook, image: np.ndarray, unit_noise: np.ndarray | None) -> np.ndarray:
    """The whole chain: what the camera delivers for a noise-free rendered *image*."""
    return develop(look, expose(look, image), unit_noise)
