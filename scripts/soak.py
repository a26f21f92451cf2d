"""Soak benchmark (not a test): the window's Depth step on the synthetic rig (a paced 30 fps
source) with the 3D view, the health check and a recording on, for N minutes; resident memory,
Python's traced memory and the frame rates sampled every minute, and what grew between the
first and the last sample (tracemalloc snapshot diff, and the object counts by type that grew).
The recording is restarted every --rotate-s seconds into a fresh folder (the old one deleted) so
the disk does not fill and starting/stopping is soaked too. Under Xvfb:

    xvfb-run -a -s "-screen 0 1920x1080x24 +extension GLX" env QT_QPA_PLATFORM=xcb \\
        .venv/bin/python scripts/soak.py --minutes 10 --out /tmp/soak.json

(core/soak.py is the headless soak of the live loop alone; this one runs the window.)"""

import argparse
import collections
import gc
import json
import os
import shutil
import sys
import tempfile
import time
import tracemalloc

os.environ.setdefault("STEREORIG_CONFIG_DIR", tempfile.mkdtemp())


def _type_counts() -> collections.Counter:
    return collections.Counter(type(o).__name__ for o in gc.get_objects())


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--sample-s", type=float, default=60.0)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--record-format", default="jpeg", choices=("png", "jpeg", "ffv1", "none"))
    ap.add_argument("--rotate-s", type=float, default=60.0, help="restart the recording this often")
    ap.add_argument("--no-tracemalloc", action="store_true", help="RSS only (tracemalloc slows Python)")
    ap.add_argument("--frames", type=int, default=8, help="tracemalloc's frames per allocation")
    ap.add_argument("--trace-from", type=int, default=1, help="start tracemalloc after this many samples")
    ap.add_argument("--out", default="", help="also write the samples and the diff as JSON here")
    args = ap.parse_args()
    w_, h_ = (int(v) for v in args.size.split("x"))

    import psutil
    from PySide6 import QtCore

    from stereorig.core.acquire.synthetic import SyntheticRig
    from stereorig.gui.app import make_app
    from stereorig.gui.window import MainWindow

    app = make_app()
    win = MainWindow(settings={}, warnings=[], autostart=False)
    win.resize(1400, 860)
    win.show()
    win.rig.set_source(SyntheticRig(width=w_, height=h_, fps=args.fps, paced=True), {})
    page = win.page("depth")
    win.steps.setCurrentRow(4)
    page.show_cloud.setChecked(True)
    me = psutil.Process()
    rec_root = tempfile.mkdtemp(prefix="soak-rec-")
    state = {"t0": time.monotonic(), "shown": 0, "last_shown": 0, "t_last": time.monotonic(), "rec_n": 0}
    samples: list[dict] = []
    recordings: list[dict] = []
    snaps: dict = {}

    def shown(item):
        state["shown"] += 1

    page.on_shown = shown

    def start_recording():
        if args.record_format == "none":
            return
        state["rec_n"] += 1
        folder = os.path.join(rec_root, f"rec{state['rec_n']:03d}")
        page.record_button.set_format(args.record_format)
        page.start_recording(folder)
        state["rec_folder"] = folder

    def rotate():
        if args.record_format == "none" or page.recorder is None:
            return
        page.stop_recording()
        s = page.record_button.summary
        recordings.append({"written": s.written, "dropped": s.dropped, "mb_per_s": round(s.mb_per_s, 2),
                           "fps": round(s.fps, 2), "error": s.error})  # fmt: skip
        shutil.rmtree(state["rec_folder"], ignore_errors=True)
        start_recording()

    def sample():
        now = time.monotonic()
        gc.collect()
        d = {
            "minute": round((now - state["t0"]) / 60, 2),
            "rss_mb": round(me.memory_info().rss / 2**20, 1),
            "shown_fps": round((state["shown"] - state["last_shown"]) / (now - state["t_last"]), 1),
            "shown_total": state["shown"],
            "capture_fps": round(win.rig.capture_fps(), 1),
            "processing_fps": round(win.rig.processing_fps(page.KEY), 1),
            "cloud_points": page.cloud.points,
            "gc_objects": len(gc.get_objects()),
            "threads": len(me.threads()),
        }
        if tracemalloc.is_tracing():
            d["traced_mb"] = round(tracemalloc.get_traced_memory()[0] / 2**20, 1)
        state["last_shown"], state["t_last"] = state["shown"], now
        samples.append(d)
        print(json.dumps(d), flush=True)
        # tracing starts after the first sample (imports under tracemalloc take minutes); the
        # second sample is the reference the last one is compared with
        if len(samples) == args.trace_from and not args.no_tracemalloc:
            tracemalloc.start(args.frames)
        if len(samples) == args.trace_from + 1:
            snaps["types"] = _type_counts()
            if tracemalloc.is_tracing():
                snaps["first"] = tracemalloc.take_snapshot()
        if now - state["t0"] >= args.minutes * 60:
            app.quit()

    QtCore.QTimer.singleShot(3000, start_recording)
    rot = QtCore.QTimer(interval=int(args.rotate_s * 1000))
    rot.timeout.connect(rotate)
    rot.start()
    tick = QtCore.QTimer(interval=int(args.sample_s * 1000))
    tick.timeout.connect(sample)
    tick.start()
    app.exec()
    out: dict = {"args": vars(args), "samples": samples, "recordings": recordings}
    if len(samples) >= 2:
        a, b = samples[1 if len(samples) > 2 else 0], samples[-1]  # after a minute of warm-up
        minutes = max(1e-9, b["minute"] - a["minute"])
        out["rss_growth_mb_per_min"] = round((b["rss_mb"] - a["rss_mb"]) / minutes, 2)
        traced = [x for x in samples if "traced_mb" in x]
        if len(traced) >= 2:
            dm = max(1e-9, traced[-1]["minute"] - traced[0]["minute"])
            out["traced_growth_mb_per_min"] = round(
                (traced[-1]["traced_mb"] - traced[0]["traced_mb"]) / dm, 2
            )
    gc.collect()
    if "types" in snaps:
        grew = _type_counts() - snaps["types"]
        out["object_types_grown"] = dict(grew.most_common(15))
    if "first" in snaps:
        last = tracemalloc.take_snapshot()
        filt = [tracemalloc.Filter(False, tracemalloc.__file__)]
        a_, b_ = snaps["first"].filter_traces(filt), last.filter_traces(filt)
        by_file = sorted(b_.compare_to(a_, "filename"), key=lambda s: -s.size_diff)
        out["tracemalloc_growth_by_file_kb"] = {
            st.traceback[0].filename.split("site-packages/")[-1]: round(st.size_diff / 1024, 1)
            for st in by_file[:12]
        }
        diff = sorted(b_.compare_to(a_, "traceback"), key=lambda s: -s.size_diff)
        top = []
        for st in diff[:12]:
            top.append({"kb": round(st.size_diff / 1024, 1), "count": st.count_diff,
                        "where": [f"{f.filename.split('site-packages/')[-1]}:{f.lineno}"
                                  for f in st.traceback[-6:]]})  # fmt: skip
        out["tracemalloc_top_growth"] = top
    if page.recorder is not None:
        page.stop_recording()
    win.close()
    shutil.rmtree(rec_root, ignore_errors=True)
    text = json.dumps(out, indent=1)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
