"""The ``stereorig`` command line: the same core as the GUI, headless.

Errors a user can cause print one line on stderr and exit with status 2; ``--json`` prints
exactly one JSON object on stdout."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from stereorig import __version__
from stereorig.core.errors import CalibrationError, Cancelled, StereorigError

EXIT_USER = 2


def _progress(args):
    if getattr(args, "quiet", False):
        return None
    last = [""]

    def show(p):
        msg = f"[{100 * p.fraction:5.1f}%] {p.message}"
        if msg != last[0]:
            print(msg, file=sys.stderr)
            last[0] = msg

    return show


def _emit(args, data: dict, text: str):
    if getattr(args, "json", False):
        print(json.dumps(_jsonable(data)))
    else:
        print(text)


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
        if w < 16 or h < 16:
            raise ValueError
        return w, h
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a size like 640x360") from None


def _roi(text: str) -> tuple[int, int, int, int]:
    try:
        x, y, w, h = (int(round(float(v))) for v in text.split(","))
        if w <= 0 or h <= 0:
            raise ValueError
        return x, y, w, h
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a region X,Y,W,H with W, H > 0") from None


def _matcher_params(args, num_disparities=None):
    from stereorig.core.depth.matching import MatcherParams, preset

    over = {}
    if getattr(args, "num_disparities", None) is not None:
        over["num_disparities"] = args.num_disparities
    elif num_disparities is not None:
        over["num_disparities"] = num_disparities
    if getattr(args, "min_disparity", None) is not None:
        over["min_disparity"] = args.min_disparity
    if getattr(args, "block_size", None) is not None:
        over["block_size"] = args.block_size
    if getattr(args, "scale", None) is not None:
        over["scale"] = args.scale
    if getattr(args, "matcher_file", None):
        base = MatcherParams.load(args.matcher_file).to_dict()
        base.update(over)
        return MatcherParams.from_dict(base)
    return preset(args.preset, **over)


# -- commands ---------------------------------------------------------------------------------
def cmd_calibrate(args):
    from stereorig.core.calibrate.boards import parse_board_spec
    from stereorig.core.calibrate.calibration import CalibOptions, calibrate, detect_pairs
    from stereorig.core.io import save_calibration, save_ros
    from stereorig.core.io.images import image_pairs, pair_folder
    from stereorig.core.jobs import run_job

    if args.working_distance is not None and not (0 < args.working_distance < 1000):
        raise StereorigError("--working-distance must be a distance in metres above 0")
    prog = _progress(args)
    if args.session:
        from stereorig.core.calibrate.session import Session

        session = Session.open(args.session)
        obs = session.observations()  # the stored corners: no re-detection
        pairs = [(session.path(p.left), session.path(p.right)) for p in session.pairs]
        if args.swap:
            obs, pairs = obs.swapped(), [(rp, lp) for lp, rp in pairs]
    else:
        if not ((args.left and args.right) or args.pairs) or not args.board:
            raise StereorigError("give --left and --right (or --pairs DIR) and --board, or --session DIR")
        spec = parse_board_spec(args.board)
        if args.pairs:  # one folder holding both cameras' images
            found = pair_folder(args.pairs)
            if not args.quiet:
                print(f"stereorig: {args.pairs}: {found.describe()}", file=sys.stderr)
            pairs = found.pairs
        else:
            pairs = image_pairs(args.left, args.right)
        if args.swap:  # the cameras were plugged the other way round: exchange the sides
            pairs = [(rp, lp) for lp, rp in pairs]
        items = [(i, f"pair {i} ({lp.name}, {rp.name})", lp, rp) for i, (lp, rp) in enumerate(pairs)]
        obs = run_job(detect_pairs(items, spec), prog)
    opts = CalibOptions(
        model=args.model,
        tangential=not args.no_tangential,
        fix_principal_point=args.fix_principal_point,
        fix_aspect_ratio=args.fix_aspect_ratio,
        alpha=args.alpha,
        exclude=frozenset(args.exclude or ()),
    )
    res = run_job(calibrate(obs, opts), prog)
    save_calibration(args.output, res.calibration, res.rectification)
    if args.ros_dir:
        save_ros(args.ros_dir, res.calibration, res.rectification)
    if args.matlab:
        from stereorig.core.io import save_matlab

        save_matlab(args.matlab, res.calibration)
    s = res.summary()
    s["output"] = str(args.output)
    s["files"] = {str(i): (str(lp), str(rp)) for i, (lp, rp) in enumerate(pairs)}
    if getattr(args, "pairs", None):
        s["pairing"] = found.describe()
    c = res.calibration
    from stereorig.core.calibrate.calibration import verdict
    from stereorig.core.calibrate.quality import coverage, sample_params

    cv_lines, cv = [], None
    if not args.no_cross_validation:
        from stereorig.core.calibrate.crossval import board_distance_m, cross_validate

        zw = args.working_distance or board_distance_m(res)
        try:
            cv = run_job(cross_validate(res, opts, zw), prog)
        except CalibrationError as e:  # too few pairs, a half that fails: say so, keep the calibration
            s["cross_validation"] = {"problem": str(e)}
            cv_lines = [str(e)]
        else:
            s["cross_validation"] = cv.as_dict()
            s["cross_validation"]["working_distance_source"] = (
                "--working-distance" if args.working_distance else "median board distance of the pairs"
            )
            cv_lines = [f"cross-validation ({cv.halves[0]} + {cv.halves[1]} pairs): {cv.verdict}"] + [
                f"  at {z:.3g} m: halves {d:.3f} % apart (predicted σ {p:.3f} %), first/second half "
                f"{h:.3f} % (σ {q:.3f} %)"
                for z, d, p, h, q in zip(
                    cv.distances_m,
                    cv.depth_difference_pct,
                    cv.predicted_sigma_pct,
                    cv.chronological_pct,
                    cv.chronological_sigma_pct,
                )
                if np.isfinite(p)
            ]
    # as the Calibrate step grades it, with the coverage of the pairs used (from their corners)
    used = [p for p in obs.pairs if p.index not in opts.exclude]
    v = verdict(res, coverage([sample_params(p.left, obs.board, obs.image_size) for p in used]), None, cv)
    s["verdict"] = {"grade": v.grade, "reasons": list(v.reasons)}
    # the notes and the cross-validation are printed above it
    deciding = [r for r in v.deciding if r not in res.notes and not r.startswith("cross-validation: ")]
    why = "; ".join(deciding) if deciding else ("see above" if v.deciding else "")
    verdict_line = f"verdict: {v.grade}" + (f" ({why})" if why else "")
    text = "\n".join(
        [
            f"calibrated from {len(c.pairs_used)} of {len(pairs)} pairs; stereo RMS {c.rms:.4f} px"
            + (" (fisheye lens model)" if c.fisheye else ""),
            f"baseline {c.baseline_mm:.3f} (units of the square size, mm)",
            f"epipolar error {res.epipolar_rms_px:.3f} px RMS, {res.epipolar_max_px:.3f} px max",
            f"left  fx {c.left.fx:.2f} fy {c.left.fy:.2f} cx {c.left.cx:.2f} cy {c.left.cy:.2f}",
            f"right fx {c.right.fx:.2f} fy {c.right.fy:.2f} cx {c.right.cx:.2f} cy {c.right.cy:.2f}",
            *[f"rejected {r.name}: {r.reason}" for r in obs.rejected],
            *res.notes,
            *cv_lines,
            verdict_line,
            f"written {args.output}",
        ]
    )
    _emit(args, s, text)


def _pairs_or_files(left: str, right: str | None):
    """Two files, two folders or globs, or (no *right*) one folder holding both cameras."""
    from stereorig.core.io.images import image_pairs, pair_folder, refuse_same_images

    if right is None:
        return pair_folder(left).pairs
    lp, rp = Path(left), Path(right)
    if lp.is_file() and rp.is_file():
        refuse_same_images([lp], [rp])
        return [(lp, rp)]
    return image_pairs(left, right)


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


def _check_size(calib, img, path):
    from stereorig.core.errors import FormatError

    if (img.shape[1], img.shape[0]) != tuple(calib.image_size):
        w, h = calib.image_size
        raise FormatError(
            f"{path} is {img.shape[1]}x{img.shape[0]} but the calibration is for {w}x{h} images"
        )


def cmd_disparity(args):
    from stereorig.core.colour import colourise
    from stereorig.core.depth.matching import Matcher, round_disparities
    from stereorig.core.depth.reconstruction import depth_from_disparity, make_cloud
    from stereorig.core.errors import FormatError
    from stereorig.core.io import (
        load_calibration,
        read_middlebury_calib,
        write_depth_png,
        write_pcd,
        write_pfm,
        write_ply,
    )
    from stereorig.core.io.images import read_image
    from stereorig.core.rectification import RectifyGeometry, RectifyMaps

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
            f, cx, cy = mc["cam0"][0, 0], mc["cam0"][0, 2], mc["cam0"][1, 2]
            b, doffs = mc["baseline"], mc["doffs"]
            # Q such that Z = f*B/(d + doffs), X = (x - cx) Z / f
            Q = np.array([[1, 0, 0, -cx], [0, 1, 0, -cy], [0, 0, 0, f], [0, 0, 1 / b, doffs / b]], float)
            P1 = np.array([[f, 0, cx, 0], [0, f, cy, 0], [0, 0, 1, 0]], float)
            P2 = P1.copy()
            P2[0, 3] = -f * b
            size = (li.shape[1], li.shape[0])
            geom = RectifyGeometry(np.eye(3), np.eye(3), P1, P2, Q, (0, 0, *size), (0, 0, *size), 0.0, size)
            if "ndisp" in mc:
                nd = round_disparities(mc["ndisp"])
    else:
        if not args.calib:
            raise FormatError("give --calib CALIB.yaml, or --rectified for an already rectified pair")
        calib, geom = load_calibration(args.calib)
        _check_size(calib, li, args.left)
        rl, rr = RectifyMaps(calib, geom).rectify(li, ri)
    params = _matcher_params(args, nd)
    disp = Matcher(params).compute(rl, rr)
    write_pfm(args.output, disp)
    out = {
        "output": str(args.output),
        "size": [disp.shape[1], disp.shape[0]],
        "valid_fraction": float(np.isfinite(disp).mean()),
        "matcher": params.to_dict(),
    }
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
    _emit(args, out, "\n".join(f"{k}: {v}" for k, v in out.items() if k != "matcher"))


def _match_box(args):
    """Load the calibration and the pair, check the box, rectify and match: what measure and
    quality share. Returns (calib, geom, maps, raw images, rectified images, disparity, box in
    the rectified view)."""
    from stereorig.core.depth.matching import Matcher
    from stereorig.core.depth.reconstruction import roi_to_rectified
    from stereorig.core.io import load_calibration
    from stereorig.core.io.images import SAME_IMAGES, read_image
    from stereorig.core.rectification import RectifyMaps

    calib, geom = load_calibration(args.calib)
    if calib.layout_problem():  # swapped cameras measure 2-8 m for a board at 0.5 m
        raise StereorigError(f"{args.calib}: {calib.layout_problem()}")
    li, ri = read_image(args.left), read_image(args.right)
    _check_size(calib, li, args.left)
    if li.shape == ri.shape and np.array_equal(li, ri):
        raise StereorigError(f"{SAME_IMAGES}: {args.left} and {args.right} hold the same picture")
    x, y, w, h = args.roi
    W, H = calib.image_size
    if x < 0 or y < 0 or x + w > W or y + h > H:
        raise StereorigError(f"the region {x},{y},{w},{h} is not inside the {W}x{H} image")
    maps = RectifyMaps(calib, geom)
    rl, rr = maps.rectify(li, ri)
    disp = Matcher(_matcher_params(args)).compute(rl, rr)
    return calib, geom, maps, (li, ri), (rl, rr), disp, roi_to_rectified(calib, geom, args.roi)


def _checked_box(args, calib, geom, maps, raw, rect, disp, roi_r, refusal: str):
    """The box measured as the Depth step measures it (refined, with its checks: the search
    range's edge, the valid share, a direct match along the row); StereorigError with the reason
    when the matcher cannot measure it."""
    from stereorig.core.depth.reconstruction import RawViews, calibration_depth_sigma, measure_box

    params = _matcher_params(args)
    m, why = measure_box(
        geom,
        disp,
        roi_r,
        rect[0],
        rect[1],
        refine=not getattr(args, "no_refine", False),
        views=RawViews(maps, raw[0], raw[1]),
        calib_sigma=calibration_depth_sigma(calib),
        search_range=(params.min_disparity, params.max_disparity),
    )
    if m is None:
        raise StereorigError(f"{refusal}: {why}")
    return m


def cmd_measure(args):
    calib, geom, maps, (li, ri), (rl, rr), disp, roi_r = _match_box(args)
    m = _checked_box(args, calib, geom, maps, (li, ri), (rl, rr), disp, roi_r, "no distance for that box")
    d = m.as_dict()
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

    calib, geom, maps, raw, rect, disp, roi_r = _match_box(args)
    m = flat_wall_metrics(geom, disp, roi_r, args.distance)
    # a box the matcher cannot measure (beyond its search range, views that do not match there)
    # gets the reason, not figures, as on the Depth step; a poor fill is a figure here, though
    # (what the fill rate is for), so a box under the Depth step's valid share is not refused
    low_fill = m.fill_rate_pct < 100 * MIN_VALID_SHARE
    if not low_fill:
        _checked_box(args, calib, geom, maps, raw, rect, disp, roi_r, "no depth quality for that box")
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
    _emit(args, m.as_dict(), "\n".join(lines))


def cmd_tune(args):
    from stereorig.core.depth.tune import DEFAULT_BUDGET_MS, tune_matcher
    from stereorig.core.jobs import run_job

    if args.budget_ms is None:
        args.budget_ms = DEFAULT_BUDGET_MS
    if not args.budget_ms > 0:
        raise StereorigError(
            "--budget-ms is the longest match of one frame in milliseconds: give a positive number"
        )
    calib, geom, maps, raw, (rl, rr), disp, roi_r = _match_box(args)
    res = run_job(tune_matcher(_matcher_params(args), rl, rr, geom, roi_r, args.budget_ms), _progress(args))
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


def cmd_reestimate(args):
    from dataclasses import replace

    from stereorig.core.calibrate.reestimate import reestimate_rotation
    from stereorig.core.io import load_calibration, save_calibration
    from stereorig.core.io.calibration_file import next_version_path
    from stereorig.core.io.images import read_image
    from stereorig.core.jobs import run_job

    calib, _ = load_calibration(args.calib)
    pairs = [(read_image(lp), read_image(rp)) for lp, rp in _pairs_or_files(args.left, args.right)]
    est = run_job(reestimate_rotation(calib, pairs), _progress(args))
    out = Path(args.output) if args.output else next_version_path(args.calib)
    if out.resolve() == Path(args.calib).resolve():
        raise StereorigError(f"{out} is the calibration read: give another --output (the old one is kept)")
    new = replace(est.calibration, options={**est.calibration.options, "derived_from": Path(args.calib).name})
    save_calibration(out, new)
    d = est.as_dict()
    d["output"] = str(out)
    _emit(
        args,
        d,
        f"rotation change found: pitch {est.pitch_deg:+.3f}°, roll {est.roll_deg:+.3f}° "
        f"(yaw is not seen by matches: correct it with range-check rows)\n"
        f"vertical mismatch over {est.matches} matches: {est.before_px:.3f} px before, "
        f"{est.after_px:.3f} px after (median |dy|)\nwritten {out} ({args.calib} is kept)",
    )


def cmd_correct(args):
    from stereorig.core.depth.correction import corrected_calibration, fit_correction
    from stereorig.core.depth.rangecheck import rows_from_csv
    from stereorig.core.io import load_calibration, save_calibration
    from stereorig.core.io.calibration_file import read_text

    calib, geom = load_calibration(args.calib)
    rows = rows_from_csv(read_text(args.rows, "range-check CSV"))
    corr = fit_correction(rows, geom.focal_px, geom.baseline_mm)
    d = corr.as_dict()
    lines = [
        f"baseline x{corr.baseline_scale:.5f}, yaw {corr.yaw_deg:+.4f}° "
        f"(disparity offset {corr.disparity_offset_px:+.3f} px)",
        *(
            f"  {z:.2f} m: {b:+.3f} % before, {a:+.3f} % after, {h:+.3f} % held back"
            for z, b, a, h in zip(corr.real_m, corr.before_pct, corr.after_pct, corr.held_out_pct)
        ),
        corr.verdict,
    ]
    if args.output and not corr.worth_saving and not args.force:
        raise StereorigError(f"not written: {corr.verdict} (give --force to write it anyway)")
    if args.output:
        from dataclasses import replace

        out = Path(args.output)
        if out.resolve() == Path(args.calib).resolve():
            raise StereorigError(
                f"{out} is the calibration read: give another --output (the old one is kept)"
            )
        new = corrected_calibration(calib, corr)
        save_calibration(out, replace(new, options={**new.options, "derived_from": Path(args.calib).name}))
        d["output"] = str(out)
        lines.append(f"written {out} ({args.calib} is kept)")
    else:
        lines.append("(give -o OUT.yaml to write the corrected calibration)")
    _emit(args, d, "\n".join(lines))


def cmd_health(args):
    from stereorig.core.calibrate.health import append_history, check_health
    from stereorig.core.io import load_calibration
    from stereorig.core.io.images import read_image, refuse_same_images

    calib, _ = load_calibration(args.calib)
    refuse_same_images([args.left], [args.right])
    li, ri = read_image(args.left), read_image(args.right)
    r = check_health(calib, li, ri)
    out = r.as_dict()
    if not args.no_history:
        out["history"] = len(append_history(args.calib, r))
    _emit(
        args,
        out,
        f"{r.verdict}\nvertical error {r.vertical_error_px:+.3f} px over {r.matches} feature matches; "
        f"implied change: roll {r.roll_deg:+.3f}°, pitch {r.pitch_deg:+.3f}° (yaw needs a known distance)",
    )


def cmd_board(args):
    from stereorig.core.calibrate.boards import parse_board_spec, render_board

    spec = parse_board_spec(args.spec)
    p = render_board(spec, args.output, dpi=args.dpi, paper=args.paper)
    _emit(
        args,
        {"output": str(p), "board": spec.to_spec(), "size_mm": list(spec.size_mm)},
        f"written {p} ({spec.describe()}, print at 100 %)",
    )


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
    try:
        rig.set_source(source)
        job = timed_capture(rig, session, args.count, args.interval, check_quality=not args.no_quality)
        try:
            while True:
                ev = next(job)
                if ev.kind == "kept" and not args.quiet:
                    print(f"kept pair {ev.result.record.index:02d} ({ev.kept}/{ev.wanted})", file=sys.stderr)
                elif ev.kind == "rejected":
                    rejected.append(ev.result.reason)
                    if not args.quiet:
                        print(f"shot {ev.shot} rejected: {ev.result.reason}", file=sys.stderr)
        except StopIteration as stop:
            kept = stop.value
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


def cmd_info(args):
    """Read any file stereorig reads and say what it is (the same readers the GUI uses)."""
    from stereorig.core.describe import describe_file

    info = describe_file(args.path)
    _emit(args, info, "\n".join(f"{k}: {_readable(v)}" for k, v in info.items()))


def _readable(v):
    """A value for a person to read: floats to 6 significant digits (the JSON keeps them all;
    "rms: 0.06862943520991034" said more than anyone measured)."""
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(str(_readable(x)) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_readable(x)}" for k, x in v.items()) + "}"
    return v


def cmd_import_ros(args):
    from stereorig.core.io import load_ros, save_calibration

    calib, notes = load_ros(args.left, args.right)
    save_calibration(args.output, calib)
    for n in notes:
        print(f"stereorig: note: {n}", file=sys.stderr)
    _emit(
        args,
        {"output": str(args.output), "baseline_mm": calib.baseline_mm, "notes": notes},
        f"written {args.output} (baseline {calib.baseline_mm:.2f} mm)",
    )


def cmd_import_matlab(args):
    from stereorig.core.io import load_matlab, save_calibration

    calib = load_matlab(args.mat)
    save_calibration(args.output, calib)
    _emit(
        args,
        {"output": str(args.output), "baseline_mm": calib.baseline_mm, "size": list(calib.image_size)},
        f"written {args.output} (baseline {calib.baseline_mm:.2f} mm, %dx%d)" % calib.image_size,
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
class _Parser(argparse.ArgumentParser):
    """A mistyped option gets one line that names the command's --help, not the whole usage
    block above the error."""

    def error(self, message):
        self.exit(EXIT_USER, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


CALIB_HELP = "the calibration file (YAML or XML, as stereorig calibrate writes it)"


def _add_box_args(p):
    """A calibration, a raw pair and a box on it: what measure, quality and tune take."""
    p.add_argument("--calib", required=True, help=CALIB_HELP)
    p.add_argument("left", help="raw left image")
    p.add_argument("right", help="raw right image")
    p.add_argument("--roi", required=True, type=_roi, help="X,Y,W,H in raw left-image pixels")


def _add_matcher_args(p, default="balanced"):
    g = p.add_argument_group("matcher")
    g.add_argument(
        "--preset", default=default, choices=["fast", "balanced", "quality"], help=f"(default {default})"
    )
    g.add_argument("--num-disparities", type=int, help="multiple of 16")
    g.add_argument("--min-disparity", type=int, help="smallest disparity searched (px)")
    g.add_argument("--block-size", type=int, help="odd")
    g.add_argument("--scale", type=float, help="match at this fraction of the resolution (0.5 = half)")
    g.add_argument("--matcher-file", help="matcher settings JSON saved by the GUI")


def build_parser() -> argparse.ArgumentParser:
    from stereorig.core.acquire.factory import SOURCE_SPEC_HELP
    from stereorig.core.acquire.sources import BACKENDS
    from stereorig.core.calibrate.boards import BOARD_SPEC_HELP
    from stereorig.core.colour import COLOUR_MAPS

    ap = _Parser(prog="stereorig", description="Two USB webcams as a calibrated depth camera.")
    ap.add_argument("--version", action="version", version=f"stereorig {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    def add(name, fn, help_):
        p = sub.add_parser(name, help=help_, description=help_)
        p.set_defaults(func=fn)
        p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
        p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
        return p

    p = add("calibrate", cmd_calibrate, "calibrate a stereo rig from checkerboard image pairs")
    p.add_argument("--left", help="folder or glob of left images")
    p.add_argument("--right", help="folder or glob of right images (paired in sorted order)")
    p.add_argument("--board", help=BOARD_SPEC_HELP)
    p.add_argument("--session", help="a capture session folder (uses its stored corners)")
    p.add_argument(
        "--model",
        default="radial3",
        choices=["radial2", "radial3", "rational", "fisheye"],
        help="lens model: radial2/radial3/rational (OpenCV's pinhole distortion) or fisheye "
        "(Kannala–Brandt, for 100-180 degree lenses)",
    )
    p.add_argument("--no-tangential", action="store_true", help="no tangential distortion (p1 = p2 = 0)")
    p.add_argument(
        "--fix-principal-point", action="store_true", help="keep the principal point at the image centre"
    )
    p.add_argument("--fix-aspect-ratio", action="store_true", help="fx = fy")
    p.add_argument(
        "--alpha", type=float, default=0.0, help="rectification: 0 valid pixels only .. 1 all pixels"
    )
    p.add_argument("--exclude", type=int, nargs="*", help="pair numbers (0-based, sorted order) to leave out")
    p.add_argument(
        "--swap", action="store_true", help="exchange left and right (cameras plugged the other way round)"
    )
    p.add_argument(
        "--pairs",
        metavar="DIR",
        help="one folder holding both cameras (left*/right*, *_L/*_R, im0/im1, left/+right/)",
    )
    p.add_argument("--ros-dir", help="also write ROS left.yaml/right.yaml here")
    p.add_argument("--matlab", metavar="OUT.mat", help="also write MATLAB's stereoParameters struct")
    p.add_argument(
        "--working-distance",
        type=float,
        metavar="M",
        help="distance (m) you will measure at, for the cross-validation (default: the boards' median)",
    )
    p.add_argument(
        "--no-cross-validation", action="store_true", help="skip calibrating two halves to cross-check"
    )
    p.add_argument("-o", "--output", required=True, help="the calibration file to write (.yaml or .xml)")

    p = add("rectify", cmd_rectify, "rectify image pairs with a calibration")
    p.add_argument("--calib", required=True, help=CALIB_HELP)
    p.add_argument("left", help="left image, folder or glob; alone: one folder holding both cameras")
    p.add_argument("right", nargs="?", help="right image, folder or glob")
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.add_argument("--lines", action="store_true", help="draw horizontal guide lines")
    p.add_argument("--side-by-side", action="store_true", help="also write both views side by side")

    p = add("disparity", cmd_disparity, "compute a disparity map (PFM) and optional colour/depth/cloud")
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

    p = add("measure", cmd_measure, "distance to a region of the left image")
    _add_box_args(p)
    p.add_argument("--no-refine", action="store_true", help="median disparity only")
    _add_matcher_args(p)

    p = add(
        "quality",
        cmd_quality,
        "depth quality over a box on a flat target, as RealSense's Depth Quality Tool measures it",
    )
    _add_box_args(p)
    p.add_argument("--distance", type=float, help="the true distance in metres (for Z accuracy)")
    _add_matcher_args(p)

    p = add(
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

    p = add("health", cmd_health, "does the calibration still fit the rig? (vertical mismatch of features)")
    p.add_argument("--calib", required=True, help=CALIB_HELP)
    p.add_argument("left", help="raw left image of a textured scene")
    p.add_argument("right", help="raw right image")
    p.add_argument(
        "--no-history", action="store_true", help="do not add the check to CALIB.health.json beside it"
    )

    p = add(
        "reestimate",
        cmd_reestimate,
        "re-estimate the cameras' relative rotation (pitch, roll) from a textured scene, no board",
    )
    p.add_argument("--calib", required=True, help=CALIB_HELP)
    p.add_argument("left", help="left image, folder or glob; alone: one folder holding both cameras")
    p.add_argument("right", nargs="?", help="right image, folder or glob")
    p.add_argument(
        "-o", "--output", help="the new calibration (default: CALIB.v2.yaml beside it; the old one is kept)"
    )

    p = add(
        "correct",
        cmd_correct,
        "fit a baseline scale and a yaw to tape-measured range-check rows, checked on rows held back",
    )
    p.add_argument("--calib", required=True, help=CALIB_HELP)
    p.add_argument("--rows", required=True, help="range-check CSV (real_m, measured_m, uncertainty_m)")
    p.add_argument("-o", "--output", help="write the corrected calibration here (the old one is kept)")
    p.add_argument(
        "--force", action="store_true", help="write it even when the rows held back say it does not hold"
    )

    p = add("board", cmd_board, "write a printable calibration board at exact scale")
    p.add_argument("spec", help=BOARD_SPEC_HELP)
    p.add_argument("-o", "--output", required=True, help=".pdf, .png or .svg")
    p.add_argument("--dpi", type=int, default=300, help="for .png (default 300)")
    p.add_argument("--paper", default="a4", choices=["a4", "letter", "a3"], help="for .pdf (default a4)")

    p = add("capture", cmd_capture, "timed checkerboard capture into DIR/left and DIR/right")
    p.add_argument("--source", default="synthetic:board=checkerboard;9x6;25,paced=1", help=SOURCE_SPEC_HELP)
    p.add_argument("--board", help="board spec (default: the synthetic rig's, else checkerboard:9x6:25)")
    p.add_argument("--count", type=int, default=50, help="pairs to keep (default 50)")
    p.add_argument("--interval", type=float, default=2.0, help="seconds between shots")
    p.add_argument("--no-quality", action="store_true", help="keep every pair where the board is found")
    p.add_argument("-o", "--output", required=True, help="the session folder to write")

    p = add("bench", cmd_bench, "benchmark the live depth loop")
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

    p = add("rangecheck", cmd_rangecheck, "range check on the synthetic rig (targets 1.0-4.0 m)")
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

    p = add("info", cmd_info, "say what a calibration, camera_info, session, PFM, PLY, PCD or image holds")
    p.add_argument("path", help="the file (or session folder)")

    p = add("import-ros", cmd_import_ros, "convert ROS left.yaml/right.yaml into a stereorig calibration")
    p.add_argument("left", help="the left camera's camera_info YAML")
    p.add_argument("right", help="the right camera's camera_info YAML")
    p.add_argument("-o", "--output", required=True, help="the calibration file to write")

    p = add("import-matlab", cmd_import_matlab, "convert MATLAB's toStruct(stereoParameters) .mat")
    p.add_argument("mat", help="the .mat file")
    p.add_argument("-o", "--output", required=True, help="the calibration file to write")

    p = add("soak", cmd_soak, "run the live pipeline for many frames, sampling memory and fps")
    p.add_argument("--frames", type=int, default=20000, help="frames to run (default 20000)")
    p.add_argument("--sample-every", type=int, default=1000, help="frames between samples (default 1000)")
    p.add_argument(
        "--size", type=_size, default=(320, 240), help="WxH of the synthetic source (default 320x240)"
    )

    p = add("cameras", cmd_cameras, "list the cameras the system reports")
    p.add_argument("--backend", default="any", help=f"OpenCV capture backend: {', '.join(BACKENDS)}")

    desc = "open the desktop window (the default)"
    p = sub.add_parser("gui", help=desc, description=desc)
    p.add_argument("--quit-after", type=float, help="close after this many seconds (smoke tests)")
    p.set_defaults(func=cmd_gui)
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        args.func = cmd_gui
    try:
        rc = args.func(args)
        return int(rc or 0)
    except Cancelled:
        print("stereorig: cancelled", file=sys.stderr)
        return 130
    except StereorigError as e:
        print(f"stereorig: error: {e}", file=sys.stderr)
        return EXIT_USER
    except KeyboardInterrupt:
        print("stereorig: interrupted", file=sys.stderr)
        return 130
    except OSError as e:
        print(
            f"stereorig: error: {e.strerror or e}{f': {e.filename}' if e.filename else ''}", file=sys.stderr
        )
        return EXIT_USER


if __name__ == "__main__":
    raise SystemExit(main())
