"""The synthetic rig as a frame source: :class:`SyntheticRig` renders its scene through the two
virtual cameras, moves the board, places the range-check target, adjusts the misalignment
from any thread and runs each camera's imaging chain; see the package docstring."""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import cv2
import numpy as np

from stereorig.core import lens as _lens
from stereorig.core.acquire.frames import FrameSource, StereoFrame
from stereorig.core.acquire.imaging import develop, expose
from stereorig.core.acquire.synthetic.config import RigConfig
from stereorig.core.acquire.synthetic.raytrace import Plane, _Camera, _Layer
from stereorig.core.acquire.synthetic.scene import board_plane, nth_board_pose, static_planes, target_plane
from stereorig.core.calibrate.boards import BoardSpec, parse_board_spec
from stereorig.core.model import StereoCalibration


class SyntheticRig(FrameSource):
    """A deterministic virtual stereo rig; see the package docstring (``acquire.synthetic``)."""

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
        return static_planes(self.config.seed, self.config.lens)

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
        return target_plane(self.config.seed, self._target_mm)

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
        return nth_board_pose(self.config, self._board_spec, self.left_intr, k)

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
        r, t = pose if pose is not None else self.board_pose(k)
        return board_plane(self._board_spec, r, t, self.config.board_bow_mm)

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
