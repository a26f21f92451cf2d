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

The package: ``config`` (RigConfig, the lenses, rotations), ``raytrace`` (planes, textures,
the cameras' rays and buffers), ``scene`` (the planes in view and the board's poses) and
``rig`` (SyntheticRig, the frame source); their public names are re-exported here.
"""

from stereorig.core.acquire.synthetic.config import (
    FISHEYE_DIST_LEFT,
    FISHEYE_DIST_RIGHT,
    LENSES,
    RigConfig,
    rot_x,
    rot_y,
    rot_z,
)
from stereorig.core.acquire.synthetic.raytrace import Plane, noise_texture
from stereorig.core.acquire.synthetic.rig import SyntheticRig
from stereorig.core.acquire.synthetic.scene import board_plane, nth_board_pose, static_planes, target_plane

__all__ = [
    "FISHEYE_DIST_LEFT",
    "FISHEYE_DIST_RIGHT",
    "LENSES",
    "Plane",
    "RigConfig",
    "SyntheticRig",
    "board_plane",
    "noise_texture",
    "nth_board_pose",
    "rot_x",
    "rot_y",
    "rot_z",
    "static_planes",
    "target_plane",
]
