"""``stereorig bench``: the live loop (grab -> rectify -> match -> filter -> reconstruct ->
colourise) on a source, frames per second and per-stage milliseconds, and in the same run the
matcher alone on the same rectified frames, sequentially or frame-parallel as the Depth step."""

from __future__ import annotations

import os
import platform
import threading
import time

import numpy as np

from stereorig.core.acquire.frames import FrameSource
from stereorig.core.depth.matching import Matcher, MatcherParams
from stereorig.core.depth.pipeline import STAGES, DepthPipeline, PipelineOptions


def run_bench(
    source: FrameSource,
    calib,
    params: MatcherParams,
    frames: int = 200,
    warmup: int = 10,
    options: PipelineOptions | None = None,
    progress=None,
    workers: int = 1,
    blocks: int = 10,
    cloud_every: int = 3,
    follow_scene: bool = False,
) -> dict:
    """The live loop on *frames* frames. workers == 1: one frame after the other, OpenCV using
    its own threads. workers > 1: the Depth step's design, consecutive frames in parallel
    threads with single-threaded OpenCV (the grab stays in order, under a lock). The matcher
    alone is measured the same way on the same rectified frames, in *blocks* turns with the
    loop (loop, matcher, loop, matcher, ...): another program's load then weighs on both alike
    (measured one after the other, the ratio swung from 0.43 to 1.16 with a test suite running
    beside it). The cloud is built for every *cloud_every*-th frame (3: what the Depth step's 3D
    view takes at 10 Hz from a 30 fps source; 1: every frame). *follow_scene*: the range the
    first frame's coarse pass picks (search_range.scene_range, as the Depth step settles on for
    a still scene) is timed instead of *params*' num_disparities, and the coarse probe's cost
    (``probe_ms``; the live loop probes every PROBE_EVERY-th frame) is measured too."""
    import cv2

    workers = max(1, int(workers))
    blocks = max(1, min(int(blocks), frames))
    pipe = DepthPipeline(calib, params, options)
    cloud_every = max(1, int(cloud_every))
    clouds = pipe.options.make_cloud
    threads_before = cv2.getNumThreads()
    if workers > 1:
        cv2.setNumThreads(1)
    stages = {k: [] for k in STAGES}
    kept: list = []
    last_cloud: list = [0]  # points in the latest cloud built
    lock = threading.Lock()
    errors: list = []
    total = matcher_total = 0.0
    matchers = [Matcher(params) for _ in range(workers)]  # one per thread, as in the pipeline
    source.open()
    try:
        probe_ms = None
        if follow_scene:
            params, probe_ms = _scene_params(pipe, source.read(), params)
            pipe.set_params(params)
            matchers = [Matcher(params) for _ in range(workers)]
        for _ in range(max(1, warmup)):  # at least one frame: the matchers warm up on it
            f = source.read()
            r = pipe.process(f.left, f.right)
        size = tuple(pipe.geometry.size)

        def match(m, pair):  # as the loop matches: the pair it matched, at the size it matched
            gl = pair[0]
            m.compute(*pair, full_size=None if (gl.shape[1], gl.shape[0]) == size else size)

        for m in matchers:
            match(m, r.matched)
        done_frames = 0
        for b in range(blocks):
            n = frames * (b + 1) // blocks - frames * b // blocks
            taken = _Counter(n, lock, offset=done_frames)

            def loop(taken=taken):
                try:
                    while True:
                        with lock:
                            i = taken.claim()
                            if i is None:
                                return
                            t0 = time.perf_counter()
                            f = source.read()
                            grab = (time.perf_counter() - t0) * 1e3
                        r = pipe.process(f.left, f.right, i, grab, cloud=clouds and i % cloud_every == 0)
                        with lock:
                            for k in STAGES:
                                stages[k].append(r.stages_ms.get(k, 0.0))
                            if len(kept) < 32:
                                kept.append(r.matched)
                            if r.cloud is not None:
                                last_cloud[0] = len(r.cloud)
                        if progress and i % 20 == 0:
                            progress(i / frames)
                except BaseException as e:  # surfaced below, in the caller's thread
                    errors.append(e)
                    with lock:
                        taken.n = taken.limit  # the other workers stop too

            t_start = time.perf_counter()
            _in_threads(loop, workers)
            total += time.perf_counter() - t_start
            if errors:
                raise errors[0]
            # the matcher alone, on the same rectified frames, same parameters, same threading
            done = _Counter(n, lock, offset=done_frames)

            def match_loop(k, done=done):
                m = matchers[k]
                while (j := done.locked_claim()) is not None:
                    match(m, kept[j % len(kept)])

            t0 = time.perf_counter()
            _in_threads(match_loop, workers, indexed=True)
            matcher_total += time.perf_counter() - t0
            done_frames += n
    finally:
        source.close()
        cv2.setNumThreads(threads_before)
    fps = frames / total
    mfps = frames / matcher_total
    w, h = source.size
    return {
        "fps": fps,
        "matcher_only_fps": mfps,
        "ratio": fps / mfps,
        "workers": workers,
        "blocks": blocks,
        "cloud_every": cloud_every,
        "stages_ms": {k: float(np.mean(v)) for k, v in stages.items()},
        "stages_ms_p95": {k: float(np.percentile(v, 95)) for k, v in stages.items()},
        "size": f"{w}x{h}",
        "num_disparities": params.num_disparities,
        "search_range_auto": bool(follow_scene),
        "probe_ms": probe_ms,
        "frames": frames,
        "matcher": params.to_dict(),
        "cloud_points_last": int(last_cloud[0]),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "cpu": platform.processor()},
    }


def _scene_params(pipe: DepthPipeline, frame, params: MatcherParams) -> tuple[MatcherParams, float]:
    """The range the scene of *frame* needs (from *params*' min disparity), and the median time
    of the live loop's coarse probe on the pair as the loop matches it (ms)."""
    from dataclasses import replace

    from stereorig.core.depth.search_range import live_probe, scene_range

    rl, rr = pipe.maps.rectify(frame.left, frame.right)
    picked, _ = scene_range(rl, rr, replace(params, auto_range=True))
    gl, gr = pipe.process(frame.left, frame.right).matched
    times = []
    for _ in range(5):
        t = time.perf_counter()
        live_probe(gl, gr, picked, pipe.geometry.size[0])
        times.append((time.perf_counter() - t) * 1e3)
    return picked, float(np.median(times))


class _Counter:
    """Hands out frame numbers offset..offset+limit-1, each once, to the bench's threads."""

    def __init__(self, limit: int, lock: threading.Lock, offset: int = 0):
        self.n, self.limit, self.lock, self.offset = 0, limit, lock, offset

    def claim(self) -> int | None:
        """The next number (plus *offset*), or None when all are taken; call with *lock* held."""
        if self.n >= self.limit:
            return None
        self.n += 1
        return self.offset + self.n - 1

    def locked_claim(self) -> int | None:
        with self.lock:
            return self.claim()


def _in_threads(fn, n: int, indexed: bool = False):
    """fn() in n threads (fn(i) with *indexed*), or in this one for n == 1."""
    if n == 1:
        fn(0) if indexed else fn()
        return
    ts = [
        threading.Thread(target=fn, args=(i,) if indexed else (), name=f"stereorig-bench-{i}", daemon=True)
        for i in range(n)
    ]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
