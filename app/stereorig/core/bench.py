"""``stereorig bench``: the live loop (grab -> rectify -> match -> filter -> reconstruct ->
colourise) on a source, frames per second and per-stage milliseconds, and in the same run the
matcher alone on the same rectified frames."""

from __future__ import annotations

import os
import platform
import time

import numpy as np

from stereorig.core.matching import Matcher, MatcherParams
from stereorig.core.pipeline import STAGES, DepthPipeline, PipelineOptions
from stereorig.core.sources import FrameSource


def run_bench(
    source: FrameSource,
    calib,
    params: MatcherParams,
    frames: int = 200,
    warmup: int = 10,
    options: PipelineOptions | None = None,
    progress=None,
) -> dict:
    pipe = DepthPipeline(calib, params, options)
    source.open()
    try:
        for _ in range(warmup):
            f = source.read()
            pipe.process(f.left, f.right)
        stages = {k: [] for k in STAGES}
        kept = []
        t_start = time.perf_counter()
        for i in range(frames):
            t0 = time.perf_counter()
            f = source.read()
            grab = (time.perf_counter() - t0) * 1e3
            r = pipe.process(f.left, f.right, i, grab)
            for k in STAGES:
                stages[k].append(r.stages_ms.get(k, 0.0))
            if len(kept) < 32:
                kept.append((r.rect_left, r.rect_right))
            if progress and i % 20 == 0:
                progress(i / frames)
        total = time.perf_counter() - t_start
    finally:
        source.close()
    # the matcher alone, on the same rectified frames, same parameters
    m = Matcher(params)
    for rl, rr in kept[:3]:
        m.compute(rl, rr)
    t0 = time.perf_counter()
    n = 0
    while n < frames:
        rl, rr = kept[n % len(kept)]
        m.compute(rl, rr)
        n += 1
    matcher_total = time.perf_counter() - t0
    fps = frames / total
    mfps = n / matcher_total
    w, h = source.size
    return {
        "fps": fps,
        "matcher_only_fps": mfps,
        "ratio": fps / mfps,
        "stages_ms": {k: float(np.mean(v)) for k, v in stages.items()},
        "stages_ms_p95": {k: float(np.percentile(v, 95)) for k, v in stages.items()},
        "size": f"{w}x{h}",
        "num_disparities": params.num_disparities,
        "frames": frames,
        "matcher": params.to_dict(),
        "cloud_points_last": int(len(r.cloud)) if r.cloud is not None else 0,
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "cpu": platform.processor()},
    }
