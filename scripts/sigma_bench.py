"""Is the ± of a box honest? Webcam-grade range targets on the synthetic rig (1-4 m, boxes of
36 px down to 12 px placed at random on the card, one frame each, the true calibration):
coverage of the errors within 2 and 3 σ, the σ against each box's Cramér–Rao bound, and the
errors against the bound; by box size. Figures for docs/range-sigma.md.

    .venv/bin/python scripts/sigma_bench.py --seeds 0-7
    .venv/bin/python scripts/sigma_bench.py --seeds 0-7 --ratio 0 --sweep 1,1.2,1.4
      (--ratio 0: the ± before the bound was a floor; --sweep: coverage for other ratios)
    .venv/bin/python scripts/sigma_bench.py --seeds 0-3 --optics-first --supersample 4
      (the renderer check: the optics' blur before the pixels integrate, 4x4 rays a pixel)
"""

from __future__ import annotations

import argparse
import contextlib
import json
import time
from dataclasses import asdict, replace

import cv2
import numpy as np

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.acquire.synthetic import rig as rig_module
from stereorig.core.depth import noise
from stereorig.core.depth.sigmacheck import BoxTrial, box_trials, coverage


class OpticsFirstRig(SyntheticRig):
    """The renderer check: the synthetic rig with the optics' blur applied to the supersampled
    image, before the pixels integrate (INTER_AREA), instead of to the integrated pixels; the
    imaging chain then skips its own defocus. For the bench only (a still target)."""

    def render(self, index: int):
        ss, size = self.config.supersample, (self.config.width, self.config.height)
        keep = SyntheticRig._downsample
        SyntheticRig._downsample = lambda rig, layer: ("layer", layer)
        try:
            out = super().render(index)
        finally:
            SyntheticRig._downsample = keep
        res = []
        for look, item in zip(self.config.looks(), out):
            if isinstance(item[0], str):
                layer = item[1]
                col = cv2.GaussianBlur(layer.colour.astype(np.float32), (0, 0), look.defocus_sigma * ss)
                col = cv2.resize(col, size, interpolation=cv2.INTER_AREA)
                item = (
                    np.clip(col + 0.5, 0, 255).astype(np.uint8),
                    layer.depth[ss // 2 :: ss, ss // 2 :: ss],
                )
            res.append(item)
        if self._dynamic_key is not None:
            self._dynamic = res
        return res


@contextlib.contextmanager
def _optics_first():
    """The rig's imaging chain without its own defocus (OpticsFirstRig applied it)."""
    keep = rig_module.expose
    rig_module.expose = lambda look, img: keep(replace(look, defocus_sigma=0.0), img)
    try:
        yield
    finally:
        rig_module.expose = keep


def _seeds(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(v) for v in text.split(",")]


def _line(name: str, c: dict) -> str:
    return (
        f"{name:>10}: {c['boxes']:3d} boxes, within 2σ {c['within_2_sigma_pct']:5.1f} %, 3σ "
        f"{c['within_3_sigma_pct']:5.1f} %, worst {c['worst_error_over_sigma']:.1f}σ, error/bound RMS "
        f"{c['error_over_bound_rms']:.2f}, σ/bound min {c['sigma_over_bound_min']:.2f} median "
        f"{c['sigma_over_bound_median']:.2f}, below bound {c['below_bound']}, "
        f"median |z| {c['median_abs_z']:.2f}"
    )


def report(trials: list[BoxTrial]) -> None:
    print(_line("all", coverage(trials)))
    for lo, hi in ((12, 16), (17, 26), (27, 36)):
        part = [t for t in trials if lo <= t.box_px <= hi]
        if part:
            print(_line(f"{lo}-{hi} px", coverage(part)))
    meas = np.array([t.noise_measured / t.noise_true for t in trials])
    bnd = np.array([t.bound_px_measured / t.bound_px for t in trials])
    print(
        f"noise measured / true: min {meas.min():.2f} median {np.median(meas):.2f} max {meas.max():.2f}; "
        f"bound measured / true: min {bnd.min():.2f} median {np.median(bnd):.2f} max {bnd.max():.2f}"
    )
    terms = {k: sum(t.decided_by == k for t in trials) for k in noise.SIGMA_TERMS}
    print("σ decided by:", ", ".join(f"{k} {v}" for k, v in terms.items()))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-3")
    ap.add_argument("--distances", type=int, default=12, help="distances from 1 to 4 m per seed")
    ap.add_argument("--ratio", type=float, default=None, help="NOISE_OVER_BOUND (default: the code's)")
    ap.add_argument("--sweep", default="", help="with --ratio 0: coverage for these ratios")
    ap.add_argument("--json", default="", help="write the trials here")
    ap.add_argument("--supersample", type=int, default=2, help="rays per pixel side")
    ap.add_argument("--optics-first", action="store_true", help="blur before the pixels integrate")
    a = ap.parse_args(argv)
    if a.ratio is not None:
        noise.NOISE_OVER_BOUND = a.ratio
    print(f"NOISE_OVER_BOUND = {noise.NOISE_OVER_BOUND}")
    t0 = time.perf_counter()
    kind = OpticsFirstRig if a.optics_first else SyntheticRig
    order = "before" if a.optics_first else "after"
    print(f"renderer: {a.supersample}x{a.supersample} rays a pixel, blur {order} the pixels integrate")
    with _optics_first() if a.optics_first else contextlib.nullcontext():
        trials = list(
            box_trials(
                lambda seed: kind(seed=seed, supersample=a.supersample),
                _seeds(a.seeds),
                np.linspace(1.0, 4.0, a.distances),
            )
        )
    print(f"{len(trials)} boxes in {time.perf_counter() - t0:.0f} s")
    report(trials)
    for r in [float(v) for v in a.sweep.split(",") if v]:
        print(f"-- with NOISE_OVER_BOUND = {r}")
        report([replace(t, sigma_m=t.sigma_with(r)) for t in trials])
    if a.json:
        with open(a.json, "w") as fh:
            json.dump([asdict(t) for t in trials], fh)


if __name__ == "__main__":
    main()
