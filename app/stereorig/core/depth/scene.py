"""Saving what the Depth step shows: one scene (rectified pair, disparity, depth, cloud) and a
recording of the stream into a folder the replay source reads."""

from __future__ import annotations

import queue
import threading
from pathlib import Path

from stereorig.core.atomic import atomic_write_image
from stereorig.core.colour import colourise
from stereorig.core.depth.pointcloud import depth_from_disparity, make_cloud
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
    """Write rect_left.png, rect_right.png, disparity.pfm (Middlebury conventions), disparity.png
    (colour), depth.png (16-bit mm) and cloud.ply (binary unless *ascii*) or cloud.pcd."""
    folder = Path(folder)
    out = [
        atomic_write_image(folder / "rect_left.png", result.rect_left),
        atomic_write_image(folder / "rect_right.png", result.rect_right),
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
    return out


class Recorder:
    """Writes raw pairs to ``folder/left/NNNNNN.png`` and ``folder/right/NNNNNN.png`` on its own
    thread (PNG encoding never runs in the live loop). If the disk cannot keep up, frames are
    dropped and counted, never queued without bound."""

    def __init__(self, folder, max_queue: int = 32):
        self.folder = Path(folder)
        (self.folder / "left").mkdir(parents=True, exist_ok=True)
        (self.folder / "right").mkdir(parents=True, exist_ok=True)
        self._q: queue.Queue = queue.Queue(maxsize=max_queue)
        self.written = 0
        self.dropped = 0
        self.error = ""
        self._thread = threading.Thread(target=self._run, name="stereorig-recorder", daemon=True)
        self._thread.start()

    def add(self, left, right) -> bool:
        try:
            self._q.put_nowait((left, right))
            return True
        except queue.Full:
            self.dropped += 1
            return False

    def _run(self):
        while True:
            item = self._q.get()
            if item is None:
                return
            n = self.written + 1
            try:
                atomic_write_image(self.folder / "left" / f"{n:06d}.png", item[0])
                atomic_write_image(self.folder / "right" / f"{n:06d}.png", item[1])
                self.written = n
            except OSError as e:
                self.error = f"recording stopped: {e.strerror or e}"
                return

    def close(self, timeout: float = 10.0) -> int:
        """Finish writing what is queued; returns the number of pairs written."""
        self._q.put(None)
        self._thread.join(timeout)
        return self.written


_PROCESS = None


def process_stats() -> dict:
    """CPU % (100 = one core busy, since the previous call) and resident memory (MB)."""
    global _PROCESS
    import psutil

    if _PROCESS is None:
        _PROCESS = psutil.Process()
        _PROCESS.cpu_percent(interval=None)
    return {"cpu_percent": _PROCESS.cpu_percent(interval=None), "rss_mb": _PROCESS.memory_info().rss / 2**20}
