"""Saving what the Depth step shows: one scene (rectified pair, disparity, depth, cloud), all its
files or none. The recording of the stream is core.acquire.recording."""

from __future__ import annotations

from pathlib import Path

from stereorig.core.atomic import atomic_write_image, staged_folder
from stereorig.core.colour import colourise
from stereorig.core.depth.pointcloud import depth_from_disparity, make_cloud
from stereorig.core.errors import WriteError
from stereorig.core.io import write_depth_png, write_pcd, write_pfm, write_ply


def save_scene(
    folder,
    result,
    geometry,
    cloud_format: str = "ply",
    ascii: bool = False,
    disparity_range=None,
    max_depth_m: float = 5.0,
    colour_map: str = "turbo",
) -> list[Path]:
    """Write rect_left.png, rect_right.png (both in colour), disparity.pfm (Middlebury
    conventions), disparity.png (colour), depth.png (16-bit mm) and cloud.ply (binary unless
    *ascii*) or cloud.pcd into *folder*: all of them or none (a full or read-only disk raises
    WriteError naming the folder, and nothing of this scene is left in it)."""
    folder = Path(folder)
    try:
        with staged_folder(folder) as stage:
            names = _write_scene(
                stage, result, geometry, cloud_format, ascii, disparity_range, max_depth_m, colour_map
            )
    except WriteError as e:
        raise e.with_kept("no file of this scene was written") from e
    return [folder / n for n in names]


def rect_right_colour(result):
    """The rectified right view in colour: the live loop rectifies the right one in grey only (it
    is only matched), so it is made again from the raw pair when that is at hand."""
    v = getattr(result, "views", None)
    if v is not None and v.right is not None and v.right.ndim == 3:
        return v.maps.rectify(v.left, v.right)[1]
    return result.rect_right


def _write_scene(folder, result, geometry, cloud_format, ascii, disparity_range, max_depth_m, colour_map):
    out = [
        atomic_write_image(folder / "rect_left.png", result.rect_left),
        atomic_write_image(folder / "rect_right.png", rect_right_colour(result)),
        write_pfm(folder / "disparity.pfm", result.disparity),
    ]
    lo, hi = disparity_range or (None, None)
    out.append(atomic_write_image(folder / "disparity.png", colourise(result.disparity, lo, hi, colour_map)))
    out.append(write_depth_png(folder / "depth.png", depth_from_disparity(result.disparity, geometry)))
    cloud = make_cloud(result.disparity, geometry, result.rect_left, max_depth_m, step=1)
    if cloud_format == "pcd":
        out.append(write_pcd(folder / "cloud.pcd", cloud.xyz, cloud.rgb, binary=not ascii))
    else:
        out.append(write_ply(folder / "cloud.ply", cloud.xyz, cloud.rgb, binary=not ascii))
    return [Path(p).name for p in out]


_PROCESS = None


def process_stats() -> dict:
    """CPU % (100 = one core busy, since the previous call) and resident memory (MB)."""
    global _PROCESS
    import psutil

    if _PROCESS is None:
        _PROCESS = psutil.Process()
        _PROCESS.cpu_percent(interval=None)
    return {"cpu_percent": _PROCESS.cpu_percent(interval=None), "rss_mb": _PROCESS.memory_info().rss / 2**20}
