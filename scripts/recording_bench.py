"""Recording formats compared (not a test): each format's size in MB/s at the source's rate and
its depth error on replay against the PNG recording (lossless), on the synthetic rig.

    .venv/bin/python scripts/recording_bench.py [--size 640x480] [--frames 60] [--fps 30]

Every format records the same frames (read once from the synthetic rig); each recording is then
replayed and matched with the same matcher; the disparity maps are compared pixel by pixel with
those of the PNG replay (pixels valid in both), and the valid fractions are compared."""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--fps", type=float, default=30.0, help="the rate MB/s is given at")
    ap.add_argument("--preset", default="quality")
    ap.add_argument("--jpeg-quality", type=int, nargs="*", default=[95, 90])
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))

    from stereorig.core.acquire.recording import Recorder
    from stereorig.core.acquire.replay import open_recording
    from stereorig.core.acquire.synthetic import SyntheticRig
    from stereorig.core.depth.matching import preset
    from stereorig.core.depth.pipeline import DepthPipeline, PipelineOptions

    rig = SyntheticRig(width=w, height=h).open()
    frames = [rig.read() for _ in range(args.frames)]
    calib = rig.true_calibration()
    rig.close()
    pipe = DepthPipeline(
        calib, preset(args.preset, num_disparities=64 if w > 320 else 32), PipelineOptions(make_cloud=False)
    )
    root = Path(tempfile.mkdtemp(prefix="recbench-"))
    kinds = [("png", "png", {}), ("ffv1", "ffv1", {})]
    kinds += [(f"jpeg{q}", "jpeg", {"jpeg_quality": q}) for q in args.jpeg_quality]
    out: dict = {"size": args.size, "frames": args.frames, "preset": args.preset, "at_fps": args.fps}
    disp: dict = {}
    for name, fmt, kw in kinds:
        rec = Recorder(root / name, fmt, nominal_fps=args.fps, max_queue=10**6, **kw)
        t0 = time.perf_counter()
        for f in frames:
            rec.add_frame(f)
        s = rec.close(timeout=600)
        cpu_s = time.perf_counter() - t0
        src = open_recording(root / name, fps=0).open()
        disp[name] = [pipe.process(*(lambda fr: (fr.left, fr.right))(src.read())).disparity for _ in frames]
        src.close()
        out[name] = {
            "mb_per_pair": round(s.bytes / 2**20 / s.written, 3),
            "mb_per_s": round(s.bytes / 2**20 / s.written * args.fps, 1),
            "write_ms_per_pair": round(1e3 * cpu_s / s.written, 1),  # encode + write, one thread
            "dropped": s.dropped,
        }
    ref = disp["png"]
    for name in disp:
        errs, valid = [], []
        for a, b in zip(ref, disp[name]):
            both = np.isfinite(a) & np.isfinite(b)
            errs.append(np.abs(a[both] - b[both]))
            valid.append(np.isfinite(b).mean() - np.isfinite(a).mean())
        e = np.concatenate(errs)
        out[name].update(
            disparity_err_px_median=round(float(np.median(e)), 4),
            disparity_err_px_p95=round(float(np.percentile(e, 95)), 3),
            disparity_err_px_mean=round(float(e.mean()), 4),
            pixels_off_by_over_1px_pct=round(100 * float((e > 1).mean()), 3),
            valid_fraction_change_pct=round(100 * float(np.mean(valid)), 3),
        )
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
