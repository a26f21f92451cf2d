"""The synthetic rig: a virtual stereo pair with known intrinsics, distortion, baseline and an
adjustable misalignment, ray-traced through the true lens model.

World frame = the left camera's frame (x right, y down, z forward), millimetres. Each output
pixel is supersampled (default 2x2); its rays come from inverting the exact OpenCV distortion,
so the images carry the distortion the calibration must recover. The scene is a set of textured
planes (walls, floor, cards at known distances) plus, on request, a checkerboard that jumps
through varied poses (optionally moving into each, with motion blur and a left/right capture
skew), or a range-check target at a chosen distance. Each camera's image then goes through its
imaging chain (``imaging.py``): by default two cheap webcams (defocus, vignetting, gain, white
balance and tone differences, signal-dependent noise, MJPEG); ``profile="ideal"`` gives the
clean rig with constant noise. Deterministic given a seed.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from stereorig.core import lens as _lens
from stereorig.core.acquire.imaging import PROFILES, WEBCAM_LOOKS, CameraLook, develop, expose, ideal_looks
from stereorig.core.acquire.sources import FrameSource, StereoFrame
from stereorig.core.calibrate.boards import BoardSpec, parse_board_spec
from stereorig.core.model import CameraIntrinsics, StereoCalibration

_UNDISTORT_CRIT = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 60, 1e-12)
LENSES = ("pinhole", "fisheye")
# Kannala–Brandt k1..k4 of the two wide-angle lenses (``lens="fisheye"``), of the size real
# 120-150 degree webcam lenses calibrate to
FISHEYE_DIST_LEFT = (0.032, -0.011, 0.0035, -0.0006)
FISHEYE_DIST_RIGHT = (0.026, -0.008, 0.0022, -0.0003)


def rot_x(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass(frozen=True)
class RigConfig:
    """Everything that defines the virtual rig. Misalignment is of the right camera relative to
    the left: roll (about z), pitch (about x), toe-in (turned towards the left camera, about y),
    and a vertical offset of its centre in mm (positive = lower)."""

    width: int = 640
    height: int = 480
    fps: float = 30.0
    baseline_mm: float = 80.0
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    toe_in_deg: float = 0.0
    vertical_offset_mm: float = 0.0
    focal_scale: float = 0.97  # fx = focal_scale * width
    dist_left: tuple = (-0.11, 0.08, 0.0006, -0.0004, 0.0)
    dist_right: tuple = (-0.095, 0.06, -0.0003, 0.0005, 0.0)
    profile: str = "webcam"  # the imaging chain: "webcam" (two cheap webcams) or "ideal"
    noise_sigma: float = 1.0  # grey levels, the ideal profile's constant noise
    exposure_ratio: float = 1.0  # right brightness / left brightness (ideal profile)
    supersample: int = 2
    seed: int = 0
    board: str | None = None  # board spec; when set, a board moves through varied poses
    board_period: int = 30  # frames a board pose is held
    paced: bool = False  # sleep so frames arrive at fps, like a camera
    board_move_frames: int = 0  # frames at the start of each pose in which the board moves in
    exposure_ms: float = 20.0  # exposure time: a moving board is blurred over it
    capture_skew_ms: float = 0.0  # the right camera's frame is taken this much after the left
    lens: str = "pinhole"  # "pinhole" (dist_left/right) or "fisheye" (Kannala–Brandt, wide angle)
    fov_deg: float = 130.0  # the fisheye lens's diagonal field of view

    def __post_init__(self):
        if self.profile not in PROFILES:
            raise ValueError(f"unknown synthetic rig profile '{self.profile}' (use {', '.join(PROFILES)})")
        if self.lens not in LENSES:
            raise ValueError(f"unknown synthetic rig lens '{self.lens}' (use {', '.join(LENSES)})")
        if not 60 <= self.fov_deg <= 170:
            raise ValueError("the fisheye field of view must be between 60 and 170 degrees")

    def looks(self) -> tuple[CameraLook, CameraLook]:
        """The two cameras' imaging chains."""
        if self.profile == "ideal":
            return ideal_looks(self.noise_sigma, self.exposure_ratio)
        return WEBCAM_LOOKS

    def intrinsics(self) -> tuple[CameraIntrinsics, CameraIntrinsics]:
        w, h = self.width, self.height
        f = self.focal_scale * w
        dl, dr = self.dist_left, self.dist_right
        if self.lens == "fisheye":
            # the image's corner sees the ray at half the diagonal field of view
            dl, dr = FISHEYE_DIST_LEFT, FISHEYE_DIST_RIGHT
            t = math.radians(self.fov_deg / 2)
            f = math.hypot(w, h) / 2 / (t * (1 + sum(k * t ** (2 * i + 2) for i, k in enumerate(dl))))
        s = w / 640.0
        kl = np.array([[f, 0, w / 2 + 3.2 * s], [0, f, h / 2 - 2.4 * s], [0, 0, 1]])
        kr = np.array([[f * 1.004, 0, w / 2 - 2.1 * s], [0, f * 1.004, h / 2 + 1.7 * s], [0, 0, 1]])
        dl = np.array(dl, float).reshape(1, -1)
        dr = np.array(dr, float).reshape(1, -1)
        return CameraIntrinsics(kl, dl, (w, h), self.lens), CameraIntrinsics(kr, dr, (w, h), self.lens)

    def right_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Right camera-to-world rotation and centre (mm)."""
        r_wc = rot_y(-self.toe_in_deg) @ rot_x(self.pitch_deg) @ rot_z(self.roll_deg)
        c = np.array([self.baseline_mm, self.vertical_offset_mm, 0.0])
        return r_wc, c


@dataclass
class Plane:
    """A textured rectangle: ``origin`` is the texture's top-left corner, ``u``/``v`` unit axes
    along texture x/y, ``texel_mm`` the size of one texel."""

    name: str
    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    texture: np.ndarray  # H x W x 3 uint8
    texel_mm: float
    size_mm: tuple[float, float] = field(init=False)

    def __post_init__(self):
        self.origin = np.asarray(self.origin, float)
        self.u = np.asarray(self.u, float) / np.linalg.norm(self.u)
        self.v = np.asarray(self.v, float) / np.linalg.norm(self.v)
        h, w = self.texture.shape[:2]
        self.size_mm = (w * self.texel_mm, h * self.texel_mm)

    @property
    def normal(self) -> np.ndarray:
        return np.cross(self.u, self.v)

    def corners(self) -> np.ndarray:
        w, h = self.size_mm
        o, u, v = self.origin, self.u, self.v
        return np.array([o, o + w * u, o + w * u + h * v, o + h * v])


def noise_texture(rng: np.random.Generator, w: int, h: int, tint=(1.0, 1.0, 1.0)) -> np.ndarray:
    """Multi-scale colour noise: texture at every scale from 3 to 48 texels, so stereo matching
    finds detail near and far."""
    acc = np.zeros((h, w), np.float32)
    for scale, weight in ((3, 0.6), (6, 0.8), (12, 1.0), (24, 0.8), (48, 0.6)):
        small = rng.standard_normal((max(2, h // scale), max(2, w // scale))).astype(np.float32)
        acc += weight * cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    acc = (acc - acc.mean()) / (acc.std() + 1e-6)
    grey = 128 + 38 * acc
    chroma = rng.standard_normal(3) * 10
    img = np.stack([grey * tint[i] + chroma[i] for i in range(3)], axis=-1)
    return np.clip(img, 10, 245).astype(np.uint8)


class _Camera:
    """Ray directions (world frame, z-component scaled so camera z = 1) for every supersample."""

    def __init__(self, intr: CameraIntrinsics, ss: int):
        w, h = intr.size
        xs = (np.arange(w * ss, dtype=np.float64) + 0.5) / ss - 0.5
        ys = (np.arange(h * ss, dtype=np.float64) + 0.5) / ss - 0.5
        gx, gy = np.meshgrid(xs, ys)
        pts = np.stack([gx, gy], -1).reshape(-1, 1, 2)
        und = _lens.normalize(intr, pts, criteria=_UNDISTORT_CRIT).reshape(h * ss, w * ss, 2)
        self.nx = und[..., 0].astype(np.float32)
        self.ny = und[..., 1].astype(np.float32)
        self.shape = (h * ss, w * ss)
        self.set_pose(np.eye(3), np.zeros(3))

    def set_pose(self, r_wc: np.ndarray, centre: np.ndarray):
        self.r_wc = np.asarray(r_wc, float)
        self.centre = np.asarray(centre, float)

    def _dirs_dot(self, vec: np.ndarray, ys: slice, xs: slice, step: int = 1):
        """(R_wc [nx, ny, 1]) . vec over a window, as float32."""
        a = self.r_wc.T @ vec  # dot(R d, vec) = dot(d, R^T vec)
        nx = self.nx[ys, xs][::step, ::step]
        ny = self.ny[ys, xs][::step, ::step]
        return nx * np.float32(a[0]) + ny * np.float32(a[1]) + np.float32(a[2])

    def trace(self, plane: Plane, ys: slice, xs: slice, step: int = 1):
        """Camera-frame depth t and texture coordinates of the plane over a window."""
        n = plane.normal
        denom = self._dirs_dot(n, ys, xs, step)
        num = float(np.dot(plane.origin - self.centre, n))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.float32(num) / denom
        cu = float(np.dot(self.centre - plane.origin, plane.u))
        cv_ = float(np.dot(self.centre - plane.origin, plane.v))
        s = np.float32(cu) + t * self._dirs_dot(plane.u, ys, xs, step)
        q = np.float32(cv_) + t * self._dirs_dot(plane.v, ys, xs, step)
        w, h = plane.size_mm
        hit = (t > 1.0) & (s >= 0) & (s < w) & (q >= 0) & (q < h)
        return t, s, q, hit

    def window(self, plane: Plane, step: int = 8):
        """The window of supersamples the plane can cover, from a coarse trace."""
        full = (slice(0, self.shape[0]), slice(0, self.shape[1]))
        _, _, _, hit = self.trace(plane, *full, step=step)
        if not hit.any():
            return None
        rows = np.flatnonzero(hit.any(axis=1))
        cols = np.flatnonzero(hit.any(axis=0))
        y0 = max(0, (rows[0] - 1) * step)
        y1 = min(self.shape[0], (rows[-1] + 2) * step)
        x0 = max(0, (cols[0] - 1) * step)
        x1 = min(self.shape[1], (cols[-1] + 2) * step)
        return slice(y0, y1), slice(x0, x1)


class _Layer:
    """Supersampled colour and depth for one camera."""

    def __init__(self, shape):
        self.colour = np.zeros(shape + (3,), np.uint8)
        self.depth = np.full(shape, np.inf, np.float32)

    def copy(self):
        out = _Layer.__new__(_Layer)
        out.colour = self.colour.copy()
        out.depth = self.depth.copy()
        return out

    def draw(self, cam: _Camera, plane: Plane, region=None):
        region = region or cam.window(plane)
        if region is None:
            return
        ys, xs = region
        t, s, q, hit = cam.trace(plane, ys, xs)
        zb = self.depth[ys, xs]
        m = hit & (t < zb)
        if not m.any():
            return
        mapx = (s / np.float32(plane.texel_mm) - 0.5).astype(np.float32)
        mapy = (q / np.float32(plane.texel_mm) - 0.5).astype(np.float32)
        col = cv2.remap(plane.texture, mapx, mapy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        self.colour[ys, xs][m] = col[m]
        zb[m] = t[m]


class SyntheticRig(FrameSource):
    """A deterministic virtual stereo rig; see the module docstring."""

    kind = "synthetic"

    def __init__(self, config: RigConfig | None = None, **overrides):
        self.config = replace(config or RigConfig(), **overrides)
        self._opened = False
        self._index = 0
        self._t0 = 0.0
        self._target_mm: float | None = None
        self._lock = threading.RLock()  # read() on a capture thread, settings from the GUI
        self._pending: list[dict] = []
        self._pending_lock = threading.Lock()
        self._board_spec: BoardSpec | None = (
            parse_board_spec(self.config.board) if self.config.board else None
        )
        self._build()

    # -- construction -------------------------------------------------------------------------
    def _build(self):
        cfg = self.config
        self.left_intr, self.right_intr = cfg.intrinsics()
        ss = cfg.supersample
        self._cams = (_Camera(self.left_intr, ss), _Camera(self.right_intr, ss))
        self._cams[1].set_pose(*cfg.right_pose())
        self.static_planes = self._scene()
        self._render_static()
        self._noise = self._noise_bank()
        self._noisy: dict = {}  # noisy frames of the current render, by noise-bank slot
        self._dynamic_key = None
        self._board_pose = None

    def _scene(self) -> list[Plane]:
        rng = np.random.default_rng([self.config.seed, 7])
        ex, ey, ez = np.eye(3)
        # a wide-angle lens sees past the pinhole rig's wall and floor: twice their size for it
        g = 2.0 if self.config.lens == "fisheye" else 1.0
        planes = [
            Plane(
                "back wall",
                (-6000 * g, -4000 * g, 6000),
                ex,
                ey,
                noise_texture(rng, 1500, 650, (1, 0.95, 0.9)),
                8.0 * g,
            ),
            Plane(
                "floor",
                (-6000 * g, 1200, 400),
                ex,
                ez,
                noise_texture(rng, 1500, 700, (0.9, 1.0, 1.05)),
                8.0 * g,
            ),
            Plane("box", (-950, -250, 1500), ex, ey, noise_texture(rng, 300, 500, (1.1, 0.9, 0.8)), 1.6),
            Plane(
                "card 400 mm", (250, -300, 2500), ex, ey, noise_texture(rng, 200, 300, (0.8, 1.0, 1.2)), 2.0
            ),
            Plane(
                "slanted panel",
                (-300, -900, 3300),
                rot_y(35) @ ex,
                ey,
                noise_texture(rng, 320, 240, (1.0, 1.1, 0.9)),
                3.0,
            ),
        ]
        return planes

    def objects(self) -> dict[str, np.ndarray]:
        """The scene's planes and their four corners (mm, left camera frame)."""
        return {p.name: p.corners() for p in self.static_planes}

    def _render_static(self):
        self._generation = getattr(self, "_generation", 0) + 1
        if hasattr(self, "_noisy"):
            self._noisy.clear()
        self._static = []
        for cam in self._cams:
            layer = _Layer(cam.shape)
            for plane in self.static_planes:
                layer.draw(cam, plane)
            self._static.append(layer)
        self._static_small = [self._downsample(layer) for layer in self._static]

    def _downsample(self, layer: _Layer):
        ss = self.config.supersample
        w, h = self.config.width, self.config.height
        col = (
            cv2.resize(layer.colour, (w, h), interpolation=cv2.INTER_AREA) if ss > 1 else layer.colour.copy()
        )
        depth = layer.depth[ss // 2 :: ss, ss // 2 :: ss].copy()
        return col, depth

    def _noise_bank(self, n: int = 4):
        """Standard-normal fields, two per slot; each look scales them by its own σ(signal)."""
        looks = self.config.looks()
        if all(lk.read_noise <= 0 and lk.shot_gain <= 0 for lk in looks):
            return None
        rng = np.random.default_rng([self.config.seed, 11])
        shape = (self.config.height, self.config.width, 3)
        return [[rng.standard_normal(shape, dtype=np.float32) for _ in range(2)] for _ in range(n)]

    # -- misalignment and scene control -------------------------------------------------------
    def set_misalignment(self, roll_deg=None, pitch_deg=None, toe_in_deg=None, vertical_offset_mm=None):
        """Move the right camera; re-renders the scene (a few hundred ms at 640x480)."""
        changes = {
            k: float(v)
            for k, v in dict(
                roll_deg=roll_deg,
                pitch_deg=pitch_deg,
                toe_in_deg=toe_in_deg,
                vertical_offset_mm=vertical_offset_mm,
            ).items()
            if v is not None
        }
        with self._lock:
            self.config = replace(self.config, **changes)
            self._cams[1].set_pose(*self.config.right_pose())
            self._render_static()
            self._dynamic_key = None

    def request(self, **changes):
        """Ask for a change (board=..., board_period=..., or misalignment keys) from another
        thread without waiting: it is applied, in order, before the next frame is rendered."""
        with self._pending_lock:
            self._pending.append(changes)

    def _apply_pending(self):
        with self._pending_lock:
            todo, self._pending = self._pending, []
        for ch in todo:
            ch = dict(ch)
            if "board" in ch:
                self.set_board(ch.pop("board"), ch.pop("board_period", None))
            if ch:
                self.set_misalignment(**ch)

    def set_board(self, spec: str | None, period: int | None = None):
        """Show (or, with None, hide) a board that jumps to a new pose every *period* frames."""
        with self._lock:
            self._board_spec = parse_board_spec(spec) if spec else None
            self.config = replace(
                self.config, board=spec or None, board_period=int(period or self.config.board_period)
            )
            self._dynamic_key = None

    def set_target(self, distance_mm: float | None):
        """Place (or remove, with None) the range-check target: a 600 x 450 mm textured card,
        fronto-parallel to the left camera, centred on its optical axis at this depth."""
        with self._lock:
            self._target_mm = None if distance_mm is None else float(distance_mm)
            self._dynamic_key = None

    def _target_plane(self) -> Plane | None:
        if self._target_mm is None:
            return None
        rng = np.random.default_rng([self.config.seed, 23])
        tex = noise_texture(rng, 400, 300, (1.0, 1.0, 1.0))
        z = self._target_mm
        return Plane("target", (-300 + 20, -225, z), (1, 0, 0), (0, 1, 0), tex, 1.5)

    def target_roi(self, shrink: float = 0.25, box_px: int | None = None) -> tuple[int, int, int, int]:
        """The target's inner region (x, y, w, h) in raw left-image pixels; with *box_px*, a
        square of that side centred on the target instead."""
        plane = self._target_plane()
        if plane is None:
            raise ValueError("no target placed")
        if box_px is not None:
            cx, cy = _lens.project(self.left_intr, plane.corners().mean(axis=0)).reshape(2)
            b = int(box_px)
            return int(round(cx - b / 2)), int(round(cy - b / 2)), b, b
        c = plane.corners()
        centre = c.mean(axis=0)
        c = centre + (c - centre) * (1 - shrink)
        pts = _lens.project(self.left_intr, c)
        x0, y0 = np.ceil(pts.min(axis=0)).astype(int)
        x1, y1 = np.floor(pts.max(axis=0)).astype(int)
        return int(x0), int(y0), int(x1 - x0), int(y1 - y0)

    def board_pose(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The k-th board pose: rotation and translation (board mm -> left camera mm)."""
        spec = self._board_spec
        cfg = self.config
        rng = np.random.default_rng([cfg.seed, 1000 + k])
        bw, bh = spec.size_mm
        frac = rng.uniform(0.3, 0.6)  # of the image width the board spans
        fx = self.left_intr.fx
        z = fx * bw / (frac * cfg.width)
        r = rot_z(rng.uniform(-20, 20)) @ rot_y(rng.uniform(-38, 38)) @ rot_x(rng.uniform(-38, 38))
        # a wide-angle lens shrinks a board off-axis: it can be taken farther out (towards the
        # corners, where its distortion is largest) and still be seen whole
        reach = 0.4 if self.left_intr.fisheye else 0.5
        half = 0.5 - frac * reach - 0.04
        u = cfg.width * (0.5 + rng.uniform(-half, half))
        hfrac = frac * bh / bw * cfg.width / cfg.height
        vhalf = max(0.0, 0.5 - hfrac * reach - 0.04)
        v = cfg.height * (0.5 + rng.uniform(-vhalf, vhalf))
        if self.left_intr.fisheye:  # the ray through (u, v) itself: its pinhole ray is far off
            ray = np.append(_lens.normalize(self.left_intr, [(u, v)]).reshape(2), 1.0)
        else:
            ray = np.linalg.inv(self.left_intr.K) @ np.array([u, v, 1.0])
        centre = ray * z + np.array([cfg.baseline_mm / 2 * 0.5, 0, 0])
        t = centre - r @ np.array([bw / 2, bh / 2, 0.0])
        return r, t

    def board_pose_at(self, k: int, s: float) -> tuple[np.ndarray, np.ndarray]:
        """The board moving from pose k-1 (s = 0) to pose k (s = 1), eased in and out."""
        if s >= 1 or k <= 0:
            return self.board_pose(k)
        s = max(0.0, float(s))
        s = s * s * (3 - 2 * s)
        r0, t0 = self.board_pose(k - 1)
        r1, t1 = self.board_pose(k)
        rv, _ = cv2.Rodrigues(r1 @ r0.T)
        r, _ = cv2.Rodrigues(rv * s)
        return r @ r0, t0 + s * (t1 - t0)

    def _board_plane(self, k: int, pose=None) -> Plane:
        spec = self._board_spec
        r, t = pose if pose is not None else self.board_pose(k)
        px = 24
        margin = 0.5
        img = spec.image(px, margin)
        texel = spec.square_mm / px
        m = int(round(margin * px)) * texel
        origin = t + r @ np.array([-m, -m, 0.0])
        tex = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        tex = cv2.convertScaleAbs(tex, alpha=0.8, beta=25)  # paper white and toner black
        return Plane("board", origin, r[:, 0], r[:, 1], tex, texel)

    # -- FrameSource ---------------------------------------------------------------------------
    @property
    def size(self) -> tuple[int, int]:
        return self.config.width, self.config.height

    @property
    def fps(self) -> float:
        return self.config.fps

    @property
    def name(self) -> str:
        b = f", board {self._board_spec.to_spec()}" if self._board_spec else ""
        return f"synthetic rig {self.config.width}x{self.config.height}{b} (seed {self.config.seed})"

    def camera_settings(self) -> dict:
        """The synthetic cameras' settings: fixed focus, the profile's gain and white balance."""
        from stereorig.core.camera_settings import empty

        cfg = self.config
        out = {}
        for side, look in zip(("left", "right"), cfg.looks()):
            lens = ", fisheye lens" if cfg.lens == "fisheye" else ""  # other lenses are other cameras
            s = empty(self.size, f"synthetic {cfg.profile} camera{lens} ({side})")
            s.update(
                fps=float(cfg.fps),
                exposure=float(cfg.exposure_ms),
                gain=float(look.gain),
                focus=0.0,  # fixed focus
                autofocus=False,
                auto_white_balance=False,
            )
            out[side] = s
        return out

    def open(self):
        self._opened = True
        self._index = 0
        self._t0 = time.monotonic()
        return self

    def close(self):
        self._opened = False

    def seek(self, index: int):
        """The next read() returns frame *index* (board pose index // board_period)."""
        if not self._opened:
            self.open()
        self._index = int(index)

    @property
    def is_open(self) -> bool:
        return self._opened

    def true_calibration(self) -> StereoCalibration:
        """The rig's exact calibration (what a perfect calibration would find)."""
        r_wc, c = self.config.right_pose()
        R = r_wc.T
        T = (-R @ c).reshape(3, 1)
        return StereoCalibration(
            self.left_intr,
            self.right_intr,
            R,
            T,
            rms=0.0,
            board=self.config.board or "",
            created="synthetic truth",
        ).with_essential()

    def _moving(self, index: int) -> tuple[int, int] | None:
        """(pose k, frame j within the move) while the board moves into pose k, else None."""
        cfg = self.config
        if self._board_spec is None or cfg.board_move_frames <= 0:
            return None
        period = max(1, cfg.board_period)
        k, j = divmod(index, period)
        if k == 0 or j >= min(cfg.board_move_frames, period - 1):
            return None
        return k, j

    def _board_samples(self, k: int, j: int, camera: int) -> list:
        """Board poses over one camera's exposure of frame j of the move into pose k."""
        cfg = self.config
        frame_ms = 1000.0 / cfg.fps
        move_ms = cfg.board_move_frames * frame_ms
        t0 = j * frame_ms + (cfg.capture_skew_ms if camera == 1 else 0.0)
        n = 5
        ts = t0 + cfg.exposure_ms * (np.arange(n) + 0.5) / n
        return [self.board_pose_at(k, t / move_ms) for t in ts]

    def render(self, index: int):
        """Colour images and camera-frame depth (mm) for frame *index*, before the cameras'
        imaging chains. A board moving into its pose is the mean of its images over the
        exposure (motion blur); its depth is the one at mid-exposure."""
        planes, key = [], None
        moving = self._moving(index)
        if self._board_spec is not None:
            k = index // max(1, self.config.board_period)
            key = ("board", k) if moving is None else ("board", k, "move", moving[1])
            if moving is None:
                planes.append(self._board_plane(k))
                self._board_pose = self.board_pose(k)
            else:
                samples = self._board_samples(*moving, camera=0)
                self._board_pose = samples[len(samples) // 2]
        target = self._target_plane()
        if target is not None:
            key = (key, "target", self._target_mm)
            planes.append(target)
        if key is None:
            self._render_key = ("static", self._generation)
            return self._static_small
        self._render_key = (key, self._generation)
        if key == self._dynamic_key:
            return self._dynamic
        out = []
        for i, cam in enumerate(self._cams):
            base = self._static[i].copy()
            for plane in planes:
                base.draw(cam, plane)
            if moving is None:
                out.append(self._downsample(base))
                continue
            cols, depth = [], None
            samples = self._board_samples(*moving, camera=i)
            for n, pose in enumerate(samples):
                layer = base.copy()
                layer.draw(cam, self._board_plane(moving[0], pose))
                col, d = self._downsample(layer)
                cols.append(col.astype(np.float32))
                if n == len(samples) // 2:
                    depth = d
            out.append((np.clip(np.mean(cols, axis=0) + 0.5, 0, 255).astype(np.uint8), depth))
        self._dynamic_key, self._dynamic = key, out
        self._noisy.clear()  # noisy copies of the previous render are stale now
        return out

    @property
    def current_board_pose(self):
        return self._board_pose

    def read(self) -> StereoFrame:
        if not self._opened:
            self.open()
        i = self._index
        self._index += 1
        t = i / self.config.fps
        if self.config.paced:
            delay = self._t0 + t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        # Frames carry their schedule time (deterministic); a paced rig stands for a camera, so
        # one that cannot render at its frame rate (1280x720 with a board here) stamps when the
        # frame is grabbed: schedule stamps drifted into the past (0.7 s behind after 2.7 s),
        # which the HUD's latency and the Range check's "frames after Record" read as real time.
        t_grab = self._t0 + t
        if self.config.paced:
            t_grab = max(t_grab, time.monotonic())
        with self._lock:
            if self._pending:
                self._apply_pending()
            return self._frame(i, t_grab)

    def clean_images(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """Frame *index* as the cameras would deliver it without noise or compression (their
        defocus, vignetting, gain and tone applied): the reference for noise-limited bounds."""
        with self._lock:
            (lc, _), (rc, _) = self.render(index)
            looks = self.config.looks()
            return develop(looks[0], expose(looks[0], lc), None), develop(
                looks[1], expose(looks[1], rc), None
            )

    def _frame(self, i: int, t_grab: float) -> StereoFrame:
        (lc, ld), (rc, rd) = self.render(i)
        k = i % len(self._noise) if self._noise is not None else 0
        key = (self._render_key, k)
        cached = self._noisy.get(key)
        if cached is None:
            looks = self.config.looks()
            exposed = self._noisy.get(self._render_key)
            if exposed is None:
                exposed = self._noisy[self._render_key] = (expose(looks[0], lc), expose(looks[1], rc))
            noise = self._noise[k] if self._noise is not None else (None, None)
            cached = tuple(develop(looks[c], exposed[c], noise[c]) for c in range(2))
            if len(self._noisy) >= 3 * (len(self._noise or ()) + 1):
                self._noisy.clear()
            self._noisy[key] = cached
        lc, rc = cached
        lc, rc = lc.copy(), rc.copy()
        return StereoFrame(lc, rc, t_grab, t_grab, i, truth_depth=(ld, rd))
