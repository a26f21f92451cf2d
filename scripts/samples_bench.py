"""Benchmark: how long "enough samples?" takes after a pair is kept (issue 14.2's goal: under a
second for 50 pairs on this machine): the solve of the pairs so far, the covariance, the depth
σ at the working distance and the three kinds of hypothetical next pose.

    .venv/bin/python scripts/samples_bench.py [--pairs 50] [--repeat 5]
"""

import argparse
import statistics
import time
from dataclasses import replace

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.boards import parse_board_spec
from stereorig.core.calibrate.calibration import detect_pairs
from stereorig.core.calibrate.samples import assess_samples
from stereorig.core.jobs import run_job


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=50)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    spec = parse_board_spec("checkerboard:9x6:30")
    rig = SyntheticRig(board="checkerboard:9x6:30", board_period=1, seed=3)
    obs = None
    frames = []
    while obs is None or len(obs.pairs) < a.pairs:
        frames += [rig.read() for _ in range(10)]
        obs = run_job(detect_pairs([(i, f"pair {i}", f.left, f.right) for i, f in enumerate(frames)], spec))
    obs = replace(obs, pairs=obs.pairs[: a.pairs])
    times = []
    for _ in range(a.repeat):
        t = time.perf_counter()
        out = run_job(assess_samples(obs, 2.0, 0.5))
        times.append(time.perf_counter() - t)
    print(
        f"{len(obs.pairs)} pairs: median {statistics.median(times):.3f} s, min {min(times):.3f} s "
        f"over {a.repeat} runs; depth σ at 2 m {out.sigma_pct:.3f} %"
    )


if __name__ == "__main__":
    main()
