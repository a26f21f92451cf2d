"""Commands on live sources: capture, bench, soak, the camera list and the desktop window."""

from __future__ import annotations

import sys

from stereorig.cli.common import CALIB_HELP, _add_matcher_args, _emit, _matcher_params, _size, add_command
from stereorig.core.errors import StereorigError, WriteError

NO_BOARD_SHOTS = 5  # shots in a row without a board before capture says what to check, once


def cmd_capture(args):
    from stereorig.core.acquire.factory import open_source
    from stereorig.core.calibrate.boards import parse_board_spec
    from stereorig.core.calibrate.capture import timed_capture
    from stereorig.core.calibrate.session import Session
    from stereorig.core.rig import Rig

    source = open_source(args.source)
    board = args.board or getattr(getattr(source, "config", None), "board", None) or "checkerboard:9x6:25"
    spec = parse_board_spec(board)
    session = Session.create(args.output, spec, source=source.name)
    before = len(session.pairs)
    rejected = []
    kept = 0
    rig = Rig()  # the same model the window drives
    unseen = 0  # shots in a row with the board in neither view
    try:
        rig.set_source(source)
        if rig.synthetic is not None and not rig.synthetic.config.board:
            # the synthetic rig shows the board being captured, as on the Capture step: each pose
            # held for 3 intervals, so that a shot rarely falls on a jump (with a core busy too)
            rig.show_synthetic_board(spec.to_spec(), hold_s=max(1.5, 3 * args.interval))
        job = timed_capture(rig, session, args.count, args.interval, check_quality=not args.no_quality)
        try:
            while True:
                ev = next(job)
                if ev.kind == "kept" and not args.quiet:
                    print(f"kept pair {ev.result.record.index:02d} ({ev.kept}/{ev.wanted})", file=sys.stderr)
                elif ev.kind == "rejected":
                    rejected.append(ev.result.reason)
                    unseen = unseen + 1 if ev.result.reason.startswith("board found in neither view") else 0
                    if unseen == NO_BOARD_SHOTS and not args.quiet:
                        # said once, with what to check, instead of blaming the board's size per shot
                        print(
                            f"stereorig: no board seen in {unseen} shots in a row: is it in view of both "
                            f"cameras, lit evenly, and is it {spec.to_spec()} (inner corners for a "
                            "checkerboard)?",
                            file=sys.stderr,
                        )
                    elif not args.quiet and unseen < NO_BOARD_SHOTS:
                        print(f"shot {ev.shot} rejected: {ev.result.reason}", file=sys.stderr)
        except StopIteration as stop:
            kept = stop.value
    except WriteError:
        raise  # it already says the folder and the pairs kept
    except StereorigError as e:
        raise StereorigError(f"{e} ({len(session.pairs) - before} pair(s) kept in {args.output})") from None
    finally:
        rig.shutdown()
    data = {
        "output": str(args.output),
        "kept": kept,
        "total_pairs": len(session.pairs),
        "rejected": rejected,
        "coverage": session.coverage(),
        "board": spec.to_spec(),
    }
    _emit(args, data, f"kept {kept} pairs in {args.output} (left/, right/, session.json)")
    if kept < args.count:
        print(f"stereorig: only {kept} of {args.count} pairs were kept", file=sys.stderr)
        return 1
    return 0


def cmd_bench(args):
    if args.cloud_every < 1:
        raise StereorigError("--cloud-every must be 1 or more (1: a cloud for every frame)")
    from stereorig.core.acquire.factory import open_source
    from stereorig.core.bench import run_bench
    from stereorig.core.depth.pipeline import PipelineOptions
    from stereorig.core.io import load_calibration

    w, h = args.size
    spec = args.source
    if spec == "synthetic":
        spec = f"synthetic:width={w},height={h}"
    source = open_source(spec)
    if args.calib:
        calib, _ = load_calibration(args.calib)
    elif hasattr(source, "true_calibration"):
        calib = source.true_calibration()
    else:
        raise StereorigError("a camera or replay source needs --calib CALIB.yaml")
    params = _matcher_params(args)
    opts = PipelineOptions(make_cloud=not args.no_cloud, cloud_step=args.cloud_step)
    from stereorig.core.acquire.live import default_workers

    workers = default_workers() if args.workers is None else args.workers
    if workers < 1:
        raise StereorigError("--workers must be at least 1")
    r = run_bench(
        source, calib, params, frames=args.frames, options=opts, workers=workers, cloud_every=args.cloud_every
    )
    st = ", ".join(f"{k} {v:.2f}" for k, v in r["stages_ms"].items())
    _emit(
        args,
        r,
        f"{r['size']}, {r['num_disparities']} disparities, {args.preset}, {workers} worker(s): "
        f"{r['fps']:.1f} fps "
        f"(matcher alone {r['matcher_only_fps']:.1f} fps, ratio {r['ratio']:.2f})\nstages ms: {st}",
    )


def cmd_soak(args):
    from stereorig.core.soak import run_soak

    w, h = args.size
    r = run_soak(args.frames, args.sample_every, w, h, progress=_progress_fraction(args))
    _emit(
        args,
        r,
        f"{r['frames']} frames at {r['size']}: memory growth after warm-up {r['memory_growth_pct']:+.2f} %, "
        f"fps median {r['fps_median']:.1f} (min {r['fps_min']:.1f}, max {r['fps_max']:.1f})",
    )


def _progress_fraction(args):
    if getattr(args, "quiet", False):
        return None
    return lambda f: print(f"[{100 * f:5.1f}%]", file=sys.stderr)


def cmd_cameras(args):
    from stereorig.core.acquire.sources import list_cameras

    cams = list_cameras(args.backend)
    _emit(
        args,
        {"cameras": [c.__dict__ for c in cams]},
        "\n".join(f"{c.index}: {c.name} {c.path}" for c in cams)
        or "no cameras found (use the synthetic rig)",
    )


def cmd_gui(args):
    try:
        from stereorig.gui.app import run
    except ImportError as e:
        raise StereorigError(
            f"the desktop window is not available ({e}); install with the [gui] extra, or use the "
            "command line (stereorig --help)"
        ) from None
    return run(args)


# -- parser ----------------------------------------------------------------------------------
def register(sub):
    """Add this module's commands to the subparsers *sub*."""
    from stereorig.core.acquire.factory import SOURCE_SPEC_HELP
    from stereorig.core.acquire.sources import BACKENDS

    p = add_command(sub, "capture", cmd_capture, "timed checkerboard capture into DIR/left and DIR/right")
    p.add_argument("--source", default="synthetic:board=checkerboard;9x6;25,paced=1", help=SOURCE_SPEC_HELP)
    p.add_argument("--board", help="board spec (default: the synthetic rig's, else checkerboard:9x6:25)")
    p.add_argument("--count", type=int, default=50, help="pairs to keep (default 50)")
    p.add_argument("--interval", type=float, default=2.0, help="seconds between shots")
    p.add_argument("--no-quality", action="store_true", help="keep every pair where the board is found")
    p.add_argument("-o", "--output", required=True, help="the session folder to write")

    p = add_command(sub, "bench", cmd_bench, "benchmark the live depth loop")
    p.add_argument("--source", default="synthetic", help=SOURCE_SPEC_HELP)
    p.add_argument("--calib", help=CALIB_HELP + " (default: the synthetic rig's true one)")
    p.add_argument(
        "--size", type=_size, default=(640, 360), help="WxH of the synthetic source (default 640x360)"
    )
    p.add_argument("--frames", type=int, default=200, help="frames timed (default 200)")
    p.add_argument("--no-cloud", action="store_true", help="build no point cloud")
    p.add_argument("--cloud-step", type=int, default=2, help="cloud decimation (default 2)")
    p.add_argument(
        "--cloud-every",
        type=int,
        default=3,
        help="build the cloud for every Nth frame (3: the Depth step's 3D view, 10 Hz of 30 fps; 1: all)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="frames processed in parallel, single-threaded OpenCV each, as in the Depth step "
        "(default: one per core, 2-4); 1: one frame at a time with OpenCV's own threads",
    )
    _add_matcher_args(p, default="fast")
    p.set_defaults(num_disparities=64)

    p = add_command(sub, "soak", cmd_soak, "run the live pipeline for many frames, sampling memory and fps")
    p.add_argument("--frames", type=int, default=20000, help="frames to run (default 20000)")
    p.add_argument("--sample-every", type=int, default=1000, help="frames between samples (default 1000)")
    p.add_argument(
        "--size", type=_size, default=(320, 240), help="WxH of the synthetic source (default 320x240)"
    )

    p = add_command(sub, "cameras", cmd_cameras, "list the cameras the system reports")
    p.add_argument("--backend", default="any", help=f"OpenCV capture backend: {', '.join(BACKENDS)}")

    desc = "open the desktop window (the default)"
    p = sub.add_parser("gui", help=desc, description=desc)
    p.add_argument("--quit-after", type=float, help="close after this many seconds (smoke tests)")
    p.set_defaults(func=cmd_gui)
