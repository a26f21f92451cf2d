"""Depth commands on image pairs: rectify, disparity, measure, quality, tune, and the synthetic
rig's range check."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from stereorig.cli.common import (
    CALIB_HELP,
    _add_box_args,
    _add_matcher_args,
    _check_size,
    _emit,
    _matcher_params,
    _pairs_or_files,
    _progress,
    _size,
    add_command,
)
from stereorig.core.errors import StereorigError


def cmd_rectify(args):
    from stereorig.core.atomic import atomic_write_image
    from stereorig.core.io import load_calibration
    from stereorig.core.io.images import read_image
    from stereorig.core.rectification import RectifyMaps, draw_lines

    calib, geom = load_calibration(args.calib)
    maps = RectifyMaps(calib, geom)
    out = Path(args.output)
    written = []
    for lp, rp in _pairs_or_files(args.left, args.right):
        li, ri = read_image(lp), read_image(rp)
        _check_size(calib, li, lp)
        rl, rr = maps.rectify(li, ri)
        if args.lines:
            rl, rr = draw_lines(rl), draw_lines(rr)
        for img, src, tag in ((rl, lp, "left"), (rr, rp, "right")):
            p = out / f"{Path(src).stem}_rect.png"
            if p.exists() and tag == "right" and Path(lp).stem == Path(rp).stem:
                p = out / f"{Path(src).stem}_{tag}_rect.png"
            atomic_write_image(p, img)
            written.append(str(p))
        if args.side_by_side:
            sbs = np.hstack([rl, rr])
            p = out / f"{Path(lp).stem}_sbs.png"
            atomic_write_image(p, draw_lines(sbs) if not args.lines else sbs)
            written.append(str(p))
    _emit(
        args,
        {"written": written, "valid_roi": list(geom.valid_roi)},
        "\n".join(f"written {w}" for w in written),
    )


def cmd_disparity(args):
    from stereorig.core.colour import colourise
    from stereorig.core.depth.matching import Matcher, round_disparities
    from stereorig.core.depth.reconstruction import depth_from_disparity, make_cloud
    from stereorig.core.depth.search_range import scene_range
    from stereorig.core.errors import FormatError
    from stereorig.core.io import (
        load_calibration,
        write_depth_png,
        write_pcd,
        write_pfm,
        write_ply,
    )
    from stereorig.core.io.images import read_image
    from stereorig.core.io.middlebury import middlebury_geometry, read_middlebury_calib
    from stereorig.core.rectification import RectifyMaps

    (lp, rp), *more = _pairs_or_files(args.left, args.right)
    if more:
        raise StereorigError(f"{args.left} holds {len(more) + 1} pairs: give one pair's two images")
    args.left, args.right = str(lp), str(rp)
    li, ri = read_image(args.left), read_image(args.right)
    if li.shape[:2] != ri.shape[:2]:
        raise FormatError("the left and right images differ in size")
    geom = None
    nd = None
    if args.rectified:
        rl, rr = li, ri
        if args.middlebury:
            mc = read_middlebury_calib(args.middlebury)
            geom = middlebury_geometry(mc, (li.shape[1], li.shape[0]))
            if "ndisp" in mc:
                nd = round_disparities(mc["ndisp"])
    else:
        if not args.calib:
            raise FormatError("give --calib CALIB.yaml, or --rectified for an already rectified pair")
        calib, geom = load_calibration(args.calib)
        _check_size(calib, li, args.left)
        rl, rr = RectifyMaps(calib, geom).rectify(li, ri)
    params, scene = scene_range(rl, rr, _range_params(args, nd), cap=nd)  # a calib.txt's ndisp bounds it
    disp = Matcher(params).compute(rl, rr)
    write_pfm(args.output, disp)
    out = {
        "output": str(args.output),
        "size": [disp.shape[1], disp.shape[0]],
        "valid_fraction": float(np.isfinite(disp).mean()),
        "search_range": [params.min_disparity, params.max_disparity],
        "search_range_auto": params.auto_range,
        **scene.as_dict(),
        "matcher": params.to_dict(),
    }
    warning = scene.warning(params.min_disparity, params.auto_range)
    if warning:
        print(warning, file=sys.stderr)
    if args.colour:
        from stereorig.core.atomic import atomic_write_image

        atomic_write_image(
            args.colour, colourise(disp, params.min_disparity, params.max_disparity, args.colour_map)
        )
        out["colour"] = str(args.colour)
    if args.depth or args.ply or args.pcd:
        if geom is None:
            raise FormatError("depth and clouds need a calibration (--calib, or --middlebury calib.txt)")
        if args.depth:
            write_depth_png(args.depth, depth_from_disparity(disp, geom))
            out["depth"] = str(args.depth)
        if args.ply or args.pcd:
            cloud = make_cloud(disp, geom, rl, args.max_depth, step=args.step)
            if args.ply:
                write_ply(args.ply, cloud.xyz, cloud.rgb, binary=not args.ascii)
                out["ply"] = str(args.ply)
            if args.pcd:
                write_pcd(args.pcd, cloud.xyz, cloud.rgb, binary=not args.ascii)
                out["pcd"] = str(args.pcd)
            out["points"] = len(cloud)
    _emit(args, out, _disparity_text(out))


def _disparity_text(out: dict) -> str:
    """``disparity``'s result for a person ("valid_fraction: 0.3704557291666667" said more digits
    than anyone measured); --json keeps the raw values."""
    lo, hi = out["search_range"]
    beyond = out.get("beyond_range_pixels") or 0
    lines = [
        f"written {out['output']} (disparity, {out['size'][0]}x{out['size'][1]} px)",
        f"valid: {100 * out['valid_fraction']:.0f} % of pixels",
        f"search range {lo}–{hi} px ({'automatic' if out['search_range_auto'] else 'as given'})",
        f"beyond the range searched: {beyond} pixels ({100 * (out.get('beyond_range_fraction') or 0):.1f} %)"
        if beyond
        else "beyond the range searched: none",
    ]
    said = {"colour": "colour image", "depth": "depth PNG, mm", "ply": "point cloud", "pcd": "point cloud"}
    lines += [f"written {out[k]} ({what})" for k, what in said.items() if k in out]
    if "points" in out:
        lines.append(f"points: {out['points']}")
    return "\n".join(lines)


def _range_params(args, num_disparities=None):
    """The matcher settings of the command; the range follows the scene (auto_range) unless
    --num-disparities is given: then it is searched as given (--min-disparity stays the bottom
    of an automatic range)."""
    from dataclasses import replace

    params = _matcher_params(args, num_disparities)
    if getattr(args, "num_disparities", None) is not None:
        params = replace(params, auto_range=False)
    return params


def _range_fields(box) -> dict:
    """The range a box was matched with, for --json."""
    p = box.params
    return {"search_range": [p.min_disparity, p.max_disparity], "search_range_auto": p.auto_range}


def _match_box(args):
    """The calibration and the pair of the command, checked, rectified and matched
    (core/depth/boxmeasure.py: what the Depth step measures a box with)."""
    from stereorig.core.depth.boxmeasure import match_box
    from stereorig.core.io import load_calibration
    from stereorig.core.io.images import read_image

    calib, geom = load_calibration(args.calib)
    li, ri = read_image(args.left), read_image(args.right)
    try:
        return match_box(calib, geom, li, ri, args.roi, _range_params(args), (args.left, args.right))
    except StereorigError as e:
        if calib.layout_problem():
            raise StereorigError(f"{args.calib}: {e}") from None
        raise


def cmd_measure(args):
    box = _match_box(args)
    m = box.measured("no distance for that box", refine=not getattr(args, "no_refine", False))
    d = {**m.as_dict(), **_range_fields(box)}
    _emit(
        args,
        d,
        f"distance {m.distance_m:.4f} m (depth {m.depth_m:.4f} m, +/- {m.uncertainty_m:.4f} m), "
        f"{100 * m.valid_fraction:.0f}% valid pixels",
    )


def cmd_quality(args):
    from stereorig.core.depth.quality import flat_wall_metrics

    if args.distance is not None and not args.distance > 0:
        raise StereorigError(
            "--distance is the true distance to the target in metres: give a positive number"
        )
    from stereorig.core.depth.reconstruction import MIN_VALID_SHARE

    box = _match_box(args)
    m = flat_wall_metrics(box.geom, box.disparity, box.roi_rect, args.distance)
    # a box the matcher cannot measure (beyond its search range, views that do not match there)
    # gets the reason, not figures, as on the Depth step; a poor fill is a figure here, though
    # (what the fill rate is for), so a box under the Depth step's valid share is not refused
    low_fill = m.fill_rate_pct < 100 * MIN_VALID_SHARE
    if not low_fill:
        box.measured("no depth quality for that box", refine=not getattr(args, "no_refine", False))
    lines = [
        f"fill rate {m.fill_rate_pct:.1f} %",
        f"plane-fit RMS {m.plane_fit_rms_mm:.2f} mm ({m.plane_fit_rms_pct:.3f} % of {m.distance_m:.3f} m)",
        f"subpixel RMS {m.subpixel_rms_px:.3f} px",
    ]
    if not m.flat:
        lines.append("not one flat surface (subpixel RMS above 1 px): an edge or two objects in the box?")
    if low_fill:
        lines.append(
            f"only {m.fill_rate_pct:.0f} % of the box has a disparity: the figures describe that part, "
            "and the box is too sparse for the Depth step's distance"
        )
    if m.z_accuracy_pct is not None:
        lines.append(f"Z accuracy {m.z_accuracy_pct:+.3f} % (median depth error against {args.distance} m)")
    _emit(args, {**m.as_dict(), **_range_fields(box)}, "\n".join(lines))


def cmd_tune(args):
    from stereorig.core.depth.tune import DEFAULT_BUDGET_MS, tune_matcher
    from stereorig.core.jobs import run_job

    if args.budget_ms is None:
        args.budget_ms = DEFAULT_BUDGET_MS
    if not args.budget_ms > 0:
        raise StereorigError(
            "--budget-ms is the longest match of one frame in milliseconds: give a positive number"
        )
    box = _match_box(args)
    (rl, rr), geom = box.rect, box.geom
    # tuned over the range the whole view needs (the live loop's), not the box's narrowed one
    params = box.scene_params or box.params
    res = run_job(tune_matcher(params, rl, rr, geom, box.roi_rect, args.budget_ms), _progress(args))
    d = res.as_dict()
    if args.output:
        res.after.params.save(args.output)
        d["output"] = str(args.output)
    b, a = res.before, res.after
    changed = (
        ", ".join(f"{k} {v}" for k, v in d["changed"].items())
        or "nothing (the settings given are the best found)"
    )
    _emit(
        args,
        d,
        f"before: fill {b.fill_rate_pct:.1f} %, subpixel RMS {b.subpixel_rms_px:.3f} px, "
        f"match {b.ms:.0f} ms\n"
        f"after:  fill {a.fill_rate_pct:.1f} %, subpixel RMS {a.subpixel_rms_px:.3f} px, match {a.ms:.0f} ms "
        f"(budget {res.budget_ms:g} ms, {res.tried} settings tried)\nchanged: {changed}"
        + (f"\nwritten {args.output}" if args.output else ""),
    )


def cmd_rangecheck(args):
    from stereorig.core.acquire.factory import open_source
    from stereorig.core.depth.rangecheck import small_box_px, summarise, synthetic_range_check
    from stereorig.core.io import load_calibration
    from stereorig.core.jobs import run_job

    calib = load_calibration(args.calib)[0] if args.calib else None
    lens = args.lens or (calib.left.model if calib is not None else "pinhole")
    if calib is not None and calib.left.model != lens:
        raise StereorigError(
            f"{args.calib} is a {calib.left.model} calibration but the rig was asked for {lens} lenses: "
            "a calibration only measures with the lenses it was made for"
        )
    rig = open_source(
        f"synthetic:width={args.size[0]},height={args.size[1]},baseline={args.baseline},"
        f"profile={args.profile},seed={args.seed},lens={lens}"
    )
    job = synthetic_range_check(
        rig,
        calib,
        _matcher_params(args),
        frames_per_step=args.frames,
        box_px=small_box_px if args.box == "small" else None,
        with_bound=True,
    )
    rows = run_job(job, _progress(args))
    s = summarise(rows)
    lines = [f"{'real m':>7} {'measured m':>10} {'error %':>8} {'± %':>7} {'bound %':>8} {'valid':>6}"]
    lines += [
        f"{r.real_m:7.2f} {r.measured_m:10.4f} {100 * r.rel_error:8.3f} "
        f"{100 * r.uncertainty_m / r.real_m:7.3f} {100 * (r.bound_m or float('nan')) / r.real_m:8.3f} "
        f"{r.valid_fraction:6.2f}"
        for r in rows
    ]
    nan = float("nan")
    lines.append(
        f"max relative error {s.get('max_rel_error_pct', nan):.3f} %, "
        f"median {s.get('median_rel_error_pct', nan):.3f} %, "
        f"mean {s.get('mean_rel_error_pct', nan):.3f} %; "
        f"{s.get('within_2_sigma_pct', nan):.0f} % within 2 σ, "
        f"{s.get('within_3_sigma_pct', nan):.0f} % within 3 σ"
        + (
            f"; error / noise bound RMS {s['error_over_bound_rms']:.2f}"
            if "error_over_bound_rms" in s
            else ""
        )
    )
    if args.csv:
        from stereorig.core.atomic import atomic_write_text
        from stereorig.core.depth.rangecheck import rows_to_csv

        csv = rows_to_csv(rows)
        atomic_write_text(args.csv, csv)
    _emit(args, {"rows": [r.as_dict() for r in rows], **s}, "\n".join(lines))


# -- parser ----------------------------------------------------------------------------------
def register(sub):
    """Add this module's commands to the subparsers *sub*."""
    from stereorig.core.colour import COLOUR_MAPS

    p = add_command(sub, "rectify", cmd_rectify, "rectify image pairs with a calibration")
    p.add_argument("--calib", required=True, help=CALIB_HELP)
    p.add_argument("left", help="left image, folder or glob; alone: one folder holding both cameras")
    p.add_argument("right", nargs="?", help="right image, folder or glob")
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.add_argument("--lines", action="store_true", help="draw horizontal guide lines")
    p.add_argument("--side-by-side", action="store_true", help="also write both views side by side")

    p = add_command(
        sub, "disparity", cmd_disparity, "compute a disparity map (PFM) and optional colour/depth/cloud"
    )
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--calib", help=CALIB_HELP)
    g.add_argument("--rectified", action="store_true", help="the pair is already rectified")
    p.add_argument("--middlebury", help="with --rectified: a Middlebury calib.txt for depth and clouds")
    p.add_argument("left", help="left image; alone: a folder holding one pair (im0/im1, left/right, ...)")
    p.add_argument("right", nargs="?", help="right image")
    p.add_argument("-o", "--output", required=True, help="disparity .pfm")
    _add_matcher_args(p)
    p.add_argument("--colour", help="colour disparity PNG")
    p.add_argument(
        "--colour-map", choices=list(COLOUR_MAPS), default="turbo", help="for --colour (default turbo)"
    )
    p.add_argument("--depth", help="16-bit depth PNG in mm")
    p.add_argument("--ply", help="point cloud PLY (binary unless --ascii)")
    p.add_argument("--pcd", help="point cloud PCD")
    p.add_argument("--ascii", action="store_true", help="write the PLY as text")
    p.add_argument("--max-depth", type=float, default=5.0, help="metres (default 5)")
    p.add_argument("--step", type=int, default=1, help="cloud decimation")

    p = add_command(sub, "measure", cmd_measure, "distance to a region of the left image")
    _add_box_args(p)
    p.add_argument("--no-refine", action="store_true", help="median disparity only")
    _add_matcher_args(p)

    p = add_command(
        sub,
        "quality",
        cmd_quality,
        "depth quality over a box on a flat target, as RealSense's Depth Quality Tool measures it",
    )
    _add_box_args(p)
    p.add_argument("--distance", type=float, help="the true distance in metres (for Z accuracy)")
    _add_matcher_args(p)

    p = add_command(
        sub,
        "tune",
        cmd_tune,
        "tune the matcher on a box on a flat target: best fill rate and subpixel RMS within a time budget",
    )
    _add_box_args(p)
    p.add_argument(
        "--budget-ms",
        type=float,
        default=None,
        help="longest match of one frame allowed (ms, this machine; default 50)",
    )
    p.add_argument("-o", "--output", help="save the tuned matcher settings (JSON, as the Depth step's Save)")
    _add_matcher_args(p, default="fast")

    p = add_command(sub, "rangecheck", cmd_rangecheck, "range check on the synthetic rig (targets 1.0-4.0 m)")
    p.add_argument("--calib", help="calibration to measure with (default: the rig's true one)")
    p.add_argument(
        "--size", type=_size, default=(640, 480), help="WxH of the synthetic rig (default 640x480)"
    )
    p.add_argument("--baseline", type=float, default=80.0, help="mm")
    p.add_argument("--frames", type=int, default=3, help="frames averaged per distance")
    p.add_argument(
        "--profile",
        choices=("webcam", "ideal"),
        default="webcam",
        help="the synthetic cameras' look: two cheap webcams (default) or ideal cameras",
    )
    p.add_argument("--seed", type=int, default=0, help="scene and noise seed")
    p.add_argument(
        "--lens",
        choices=("pinhole", "fisheye"),
        default=None,
        help="the synthetic cameras' lenses: normal, or 130° fisheye (default: the --calib file's)",
    )
    p.add_argument(
        "--box",
        choices=("small", "large"),
        default="small",
        help="small: 36 px at 1 m down to 12 px at 4 m (default); large: the target's inner half",
    )
    p.add_argument("--csv", help="also write the rows as CSV here")
    _add_matcher_args(p)
