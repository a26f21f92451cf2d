"""Soak run: the rig's live loop (reader thread -> one-slot buffer -> processing with the cloud)
on the synthetic rig for many frames, sampling memory and throughput."""

from __future__ import annotations

import time

import numpy as np

from stereorig.core.depth.matching import preset
from stereorig.core.depth.pipeline import DepthPipeline, PipelineOptions
from stereorig.core.rig import Rig


def run_soak(
    frames: int = 20000, sample_every: int = 1000, width: int = 320, height: int = 240, progress=None
) -> dict:
    """Process *frames* frames; sample resident memory and fps every *sample_every* frames.
    Growth is measured from the second sample (after warm-up) to the last."""
    import psutil

    from stereorig.core.acquire.synthetic import SyntheticRig

    rig = SyntheticRig(width=width, height=height)
    pipe = DepthPipeline(
        rig.true_calibration(),
        preset("fast", num_disparities=32 if width <= 320 else 64),
        PipelineOptions(make_cloud=True, cloud_step=2),
    )
    live = Rig()
    live.set_source(rig)
    proc = live.start_consumer("soak", lambda f: pipe.process(f.left, f.right, f.index))
    reader = live.reader
    me = psutil.Process()
    samples = []
    done, t_last, seq = 0, time.perf_counter(), -1
    try:
        while done < frames:
            seq, res = proc.outbox.take(timeout=5.0, after_seq=seq)
            if res is None:
                raise RuntimeError(proc.error or reader.state.error or "the pipeline stopped")
            done += 1
            if done % sample_every == 0:
                now = time.perf_counter()
                samples.append(
                    {
                        "frames": done,
                        "rss_mb": me.memory_info().rss / 2**20,
                        "fps": sample_every / (now - t_last),
                        "dropped_by_processor": reader.slot.dropped,
                    }
                )
                t_last = now
                if progress:
                    progress(done / frames)
    finally:
        live.shutdown()
    rss = np.array([s["rss_mb"] for s in samples])
    fps = np.array([s["fps"] for s in samples])
    ref = rss[1] if len(rss) > 2 else rss[0]
    return {
        "frames": frames,
        "size": f"{width}x{height}",
        "samples": samples,
        "memory_growth_pct": float(100 * (rss[-1] - ref) / ref),
        "fps_median": float(np.median(fps)),
        "fps_min": float(fps.min()),
        "fps_max": float(fps.max()),
        "queues": "one-slot buffers: nothing queues; frames the processor could not take were dropped",
    }
