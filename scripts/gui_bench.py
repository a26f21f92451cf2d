"""GUI benchmark (not a test): what the Depth step shows per second on the synthetic rig (a paced
30 fps source), with and without the 3D view, the latency from grab to screen, and where the
CPU goes (per thread, plus the X server). Runs the real event loop. Under Xvfb:
    xvfb-run -a -s "-screen 0 1920x1080x24" .venv/bin/python scripts/gui_bench.py [--size 640x360]"""

import argparse
import json
import os
import tempfile
import threading
import time

import numpy as np

os.environ.setdefault("STEREORIG_CONFIG_DIR", tempfile.mkdtemp())


def _periodic(job) -> dict:
    """Counts of the job's periodic work (older trees: none)."""
    out = {f"{k}_runs": v for k, v in getattr(job, "runs", {}).items()}
    out.update({f"{k}_gave_way": v for k, v in getattr(job, "given_way", {}).items()})
    return out


def _thread_cpu() -> dict:
    """CPU seconds per thread name (OpenCV's and Mesa's unnamed workers under their comm)."""
    import psutil

    names = {t.native_id: t.name for t in threading.enumerate()}
    out: dict = {}
    for t in psutil.Process().threads():
        name = names.get(t.id)
        if name is None:
            try:
                with open(f"/proc/self/task/{t.id}/comm") as f:
                    name = f.read().strip()
            except OSError:
                name = "?"
            name = {"python": "opencv workers", "python3": "opencv workers"}.get(name, name)
            name = "mesa llvmpipe" if name.startswith("llvmpipe") else name
        out[name] = out.get(name, 0.0) + t.user_time + t.system_time
    return out


def _xserver_cpu() -> float:
    import psutil

    total = 0.0
    for p in psutil.process_iter(["name"]):
        if p.info["name"] in ("Xvfb", "Xorg"):
            try:
                c = p.cpu_times()
                total += c.user + c.system
            except psutil.Error:
                pass
    return total


class _Timers:
    """Per-call wall and GUI-thread CPU milliseconds of the GUI thread's stages (--profile): the
    Depth step's drawing calls and the paint events of its views, wrapped before the window is
    made (PySide looks the overrides up on the class)."""

    def __init__(self):
        self.on = False
        self.acc: dict = {}

    def wrap(self, cls, name: str, label: str):
        orig = getattr(cls, name, None)
        if orig is None:  # an older version of the window (A/B runs)
            return
        timers = self

        def timed(*a, **k):
            if not timers.on:
                return orig(*a, **k)
            t, c = time.perf_counter(), time.thread_time()
            try:
                return orig(*a, **k)
            finally:
                n, w, cpu = timers.acc.get(label, (0, 0.0, 0.0))
                timers.acc[label] = (n + 1, w + time.perf_counter() - t, cpu + time.thread_time() - c)

        setattr(cls, name, timed)

    def summary(self, dt: float) -> dict:
        return {
            k: {"per_s": round(n / dt, 1), "wall_ms": round(1e3 * w / n, 2), "cpu_ms": round(1e3 * c / n, 2)}
            for k, (n, w, c) in sorted(self.acc.items(), key=lambda kv: -kv[1][2])
        }


def _instrument() -> _Timers:
    from stereorig.gui.pages.depth_page import DepthPage
    from stereorig.gui.widgets import cloud_view, disparity_view, gl_view, health_panel, image_pane
    from stereorig.gui.widgets.colour_options import ColourOptions
    from stereorig.gui.widgets.depth_readout import DepthReadout

    t = _Timers()
    for cls, name, label in (
        (DepthPage, "refresh_view", "refresh_view (all of it)"),
        (image_pane.ImagePane, "set_image", "left image set"),
        (disparity_view.DisparityView, "set_disparity", "disparity set"),
        (disparity_view.DisparityView, "show_measurements", "measurement labels"),
        (cloud_view.CloudView, "set_cloud", "cloud set (upload queued)"),
        (cloud_view.CloudView, "set_points", "cloud points set (upload queued)"),
        (DepthReadout, "show_frame", "read-outs"),
        (DepthReadout, "show_hud", "HUD"),
        (health_panel.HealthPanel, "show_reading", "health reading shown"),
        (image_pane.ImagePane, "paintEvent", "left image paint"),
        (disparity_view.DisparityView, "paintEvent", "disparity paint"),
        (gl_view.GLViewWindow, "paintGL", "3D paint (GL calls)"),
        (gl_view.GLViewWindow, "paintEvent", "3D paint event (GL + upload)"),
        (ColourOptions, "colours", "colours for the range"),
    ):
        t.wrap(cls, name, label)
    return t


def _drawn_sizes(page) -> dict:
    """The sizes the left view and the disparity colours were last drawn at, and the views'."""
    out = {}
    for name, pane in (("left", page.left_view), ("disparity", page.disparity)):
        img = pane.image.image
        vb = pane.view.sceneBoundingRect()
        out[name] = {
            "image": f"{img.shape[1]}x{img.shape[0]}" if img is not None else None,
            "view": f"{round(vb.width())}x{round(vb.height())}",
        }
    return out


def _calls(win) -> int:
    """Frames the Depth step's workers have taken so far."""
    return win.page("depth").job.calls


def _lost(rec: dict, win, dt: float, idx) -> dict:
    from stereorig.gui.pages.depth_page import DepthPage

    started = _calls(win) - rec["calls"]
    stale = win.rig.consumer(DepthPage.KEY).stale - rec["stale"]
    source = int(idx[-1] - idx[0] + 1) if len(idx) else 0
    return {
        "not_taken": round(max(0, source - started) / dt, 1),
        "stale": round(stale / dt, 1),
        "not_drawn": round(max(0, started - stale - len(set(idx.tolist()))) / dt, 1),
    }


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--preset", default="fast")
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--disparities", type=int, default=64)
    ap.add_argument("--cloud-hz", type=int, default=10, help="the Depth step's 3D refresh rate")
    ap.add_argument("--scale", type=float, default=1.0, help="match at this fraction of the resolution")
    ap.add_argument("--nice", type=int, default=None, help="the workers' nice increment (default: the app's)")
    ap.add_argument("--workers", type=int, default=None, help="frame-parallel workers (default: the app's)")
    ap.add_argument(
        "--fixed-range",
        action="store_true",
        help="search --disparities as given (Auto range off): what the range that follows the scene buys",
    )
    ap.add_argument(
        "--colour-range",
        choices=("matcher", "auto", "fixed"),
        default="matcher",
        help="the Depth step's colour range (Range: matcher's, automatic, 0-64 px)",
    )
    ap.add_argument("--profile", action="store_true", help="per-stage GUI thread timings")
    ap.add_argument("--cprofile", default=None, help="write the GUI thread's cProfile stats here")
    ap.add_argument(
        "--headless",
        type=int,
        default=0,
        help="also time the headless loop (stereorig bench's) on this many frames before and after "
        "the window's runs, in the same process",
    )
    args = ap.parse_args()
    w_, h_ = (int(v) for v in args.size.split("x"))
    auto = {} if not args.fixed_range else {"auto_range": False}

    from PySide6 import QtCore

    from stereorig.core.acquire.synthetic import SyntheticRig
    from stereorig.core.depth.matching import preset
    from stereorig.gui.app import make_app
    from stereorig.gui.window import MainWindow

    if args.nice is not None:
        MainWindow.NICE = args.nice
    from stereorig.gui.pages.depth_page import DepthPage

    if args.workers is not None:
        DepthPage.WORKERS = args.workers
    timers = _instrument() if args.profile else None
    headless: list = []

    def time_headless():
        """The live loop without the window (core.bench.run_bench, as `stereorig bench`)."""
        if args.headless <= 0:
            return
        import cv2

        from stereorig.core.bench import run_bench
        from stereorig.core.depth.display import DRAW_POINTS
        from stereorig.core.depth.pipeline import PipelineOptions

        src = SyntheticRig(width=w_, height=h_)
        params = preset(args.preset, num_disparities=args.disparities, scale=args.scale, **auto)
        # (an older tree, in A/B runs, has no such option)
        budget = {"cloud_max_points": DRAW_POINTS} if hasattr(PipelineOptions(), "cloud_max_points") else {}
        threads = cv2.getNumThreads()
        r = run_bench(
            src,
            src.true_calibration(),
            params,
            frames=args.headless,
            workers=DepthPage.WORKERS,
            follow_scene=not args.fixed_range,  # the range the window searches
            options=PipelineOptions(**budget),  # the cloud the window builds
        )
        cv2.setNumThreads(threads)
        headless.append({"fps": round(r["fps"], 2), "matcher_only_fps": round(r["matcher_only_fps"], 2)})

    time_headless()
    app = make_app()
    win = MainWindow(settings={}, warnings=[], autostart=False)
    win.resize(1400, 860)
    win.show()
    rig = SyntheticRig(width=w_, height=h_, fps=args.fps, paced=True)
    win.rig.set_source(rig, {})
    page = win.page("depth")
    page.matcher.set_params(
        preset(args.preset, num_disparities=args.disparities, scale=args.scale, **auto), emit=True
    )
    page.cloud_rate.setValue(args.cloud_hz)
    page.range_mode.setCurrentIndex(("matcher", "auto", "fixed").index(args.colour_range))
    win.steps.setCurrentRow(4)
    out: dict = {
        "size": args.size,
        "preset": args.preset,
        "disparities": args.disparities,
        "scale": args.scale,
        "cloud_hz": args.cloud_hz,
        "source_fps": args.fps,
        "workers_nice": MainWindow.NICE,
        "workers": DepthPage.WORKERS,
        "auto_range": not args.fixed_range,
        "colour_range": args.colour_range,
    }
    rec: dict = {}

    def shown(item):
        if rec.get("on"):
            rec["n"] += 1
            rec["lat"].append(time.monotonic() - item.t_capture)
            rec["idx"].append(item.result.index)
            proc = win.rig.consumer("depth")
            rec["busy"].append(proc.busy_ms if proc else 0.0)

    page.on_shown = shown
    plan = [True, False]

    def begin():
        with_3d = plan[0]
        page.show_cloud.setChecked(with_3d)
        QtCore.QTimer.singleShot(2000, measure)

    ticker = QtCore.QTimer(interval=5)  # event-loop responsiveness: gaps between 5 ms ticks

    def tick():
        now = time.perf_counter()
        if rec.get("on") and rec.get("tick") is not None:
            rec["gaps"].append(now - rec["tick"])
        rec["tick"] = now

    ticker.timeout.connect(tick)
    ticker.start()

    def measure():
        rec.update(
            on=True,
            n=0,
            lat=[],
            idx=[],
            busy=[],
            gaps=[],
            tick=None,
            t=time.monotonic(),
            cpu=_thread_cpu(),
            stale=win.rig.consumer(DepthPage.KEY).stale,
            calls=_calls(win),
            x=_xserver_cpu(),
            periodic=_periodic(page.job),
        )
        if timers is not None:
            timers.acc.clear()
            timers.on = True
        QtCore.QTimer.singleShot(int(args.seconds * 1000), finish)

    def finish():
        import numpy as np

        dt = time.monotonic() - rec["t"]
        rec["on"] = False
        cpu = _thread_cpu()
        key = "with_3d" if plan[0] else "without_3d"
        lat = np.array(rec["lat"]) * 1e3
        idx = np.array(rec["idx"])
        out[key] = {
            "shown_fps": round(rec["n"] / dt, 1),
            "processing_fps": round(win.rig.processing_fps(DepthPage.KEY), 1),
            "capture_fps": round(win.rig.capture_fps(), 1),
            "source_frames_skipped_pct": round(100 * (1 - len(idx) / max(1, idx[-1] - idx[0] + 1)), 1)
            if len(idx)
            else None,
            "latency_ms_median": round(float(np.median(lat)), 1) if len(lat) else None,
            "latency_ms_p95": round(float(np.percentile(lat, 95)), 1) if len(lat) else None,
            # results thrown away because a later frame's was out first (two workers), and
            # frames the workers started: CPU spent on frames never shown
            "stale_results_per_s": round((win.rig.consumer(DepthPage.KEY).stale - rec["stale"]) / dt, 1),
            "frames_started_per_s": round((_calls(win) - rec["calls"]) / dt, 1),
            # where the source frames not shown went: never taken (both workers busy when the
            # next one came), finished after a later one (stale), or made but not drawn (two
            # results between repaints: the GUI draws the newest)
            "frames_lost_per_s": _lost(rec, win, dt, idx),
            "processing_ms_median": round(float(np.median(rec["busy"])), 1) if rec["busy"] else None,
            "processing_ms_p95": round(float(np.percentile(rec["busy"], 95)), 1) if rec["busy"] else None,
            "stages_ms": {k: round(v, 1) for k, v in page.last.result.stages_ms.items()},
            "cpu_pct": {
                k: round(100 * (v - rec["cpu"].get(k, 0.0)) / dt, 1)
                for k, v in sorted(cpu.items(), key=lambda kv: -(kv[1] - rec["cpu"].get(kv[0], 0.0)))
                if v - rec["cpu"].get(k, 0.0) > 0.01 * dt
            },
            "x_server_cpu_pct": round(100 * (_xserver_cpu() - rec["x"]) / dt, 1),
            "cloud_points": page.cloud.points,  # drawn (within the 3D view's budget)
            "cloud_points_built": getattr(page.cloud, "cloud_points", page.cloud.points),
            "drawn_sizes": _drawn_sizes(page),
            # the workers' time making what is drawn (images at view size, the 3D view's points)
            "drawing_ms": round(page.last.drawn.ms, 2) if getattr(page.last, "drawn", None) else None,
            # the latest CPU ms of the box's periodic measurement and of the range's probe, made
            # after their frames are out, each within its share of a core
            "periodic_ms": {k: round(v, 1) for k, v in getattr(page.job, "costs_ms", {}).items()},
            # how often each ran, and gave way to a frame waiting for a worker
            "periodic_per_s": {
                k: round((v - rec["periodic"].get(k, 0)) / dt, 1) for k, v in _periodic(page.job).items()
            },
            "searched_disparities": page.job.searched_params.num_disparities,
            "event_loop_gap_ms_max": round(1e3 * max(rec["gaps"]), 1) if rec["gaps"] else None,
            "event_loop_gap_ms_p99": round(1e3 * float(np.percentile(rec["gaps"], 99)), 1)
            if rec["gaps"]
            else None,
        }
        if timers is not None:
            timers.on = False
            out[key]["gui_thread_ms"] = timers.summary(dt)
        plan.pop(0)
        if plan:
            begin()
        else:
            app.quit()

    QtCore.QTimer.singleShot(500, begin)
    if args.cprofile:
        import cProfile

        prof = cProfile.Profile()
        prof.runcall(app.exec)
        prof.dump_stats(args.cprofile)
    else:
        app.exec()
    win.close()
    time_headless()
    if headless:
        fps = float(np.mean([h["fps"] for h in headless]))
        out["headless"] = {"runs": headless, "fps": round(fps, 2), "ms_per_frame": round(1e3 / fps, 1)}
        for key in ("with_3d", "without_3d"):
            out[key]["shown_over_headless"] = round(out[key]["shown_fps"] / fps, 2)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
