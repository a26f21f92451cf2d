"""Calibration commands: calibrate from board pairs, re-estimate or correct a calibration, check its
health, print a board, and read or import calibration files."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from stereorig.cli.common import CALIB_HELP, _emit, _pairs_or_files, _progress, add_command
from stereorig.core.errors import StereorigError


def cmd_calibrate(args):
    """The Calibrate step's workflow headless (core/calibrate/workflow.py): detect or read the
    corners, solve, cross-validate, judge; write the file, the exports and the report."""
    from stereorig.core.calibrate.boards import parse_board_request
    from stereorig.core.calibrate.calibration import CalibOptions
    from stereorig.core.calibrate.observations import detect_pairs
    from stereorig.core.calibrate.workflow import folder_reading, run_calibration, session_reading
    from stereorig.core.io import save_calibration, save_ros
    from stereorig.core.io.images import image_pairs, pair_folder
    from stereorig.core.jobs import run_job
    from stereorig.core.rig import WORKING_DISTANCE_RANGE_M

    lo, hi = WORKING_DISTANCE_RANGE_M
    if args.working_distance is not None and not (lo <= args.working_distance <= hi):
        raise StereorigError(f"--working-distance must be a distance in metres, {lo:g}-{hi:g}")
    from stereorig.core.io.export import exporter_for

    for target in args.export or ():
        exporter_for(target)  # a format it does not know: said before the solve, not after
    prog = _progress(args)
    exclude = frozenset(args.exclude or ())
    found, source, session_folder, in_squares = None, "", "", False
    if args.session:
        from stereorig.core.calibrate.session import Session

        session = Session.open(args.session)
        obs = session.observations()  # the stored corners: no re-detection
        if args.swap:
            obs = obs.swapped()
        _refuse_unknown_pairs(exclude, {p.index for p in session.pairs})
        reading = session_reading(session, args.swap, exclude)
        source, session_folder = session.source or str(session.folder), session.folder
    else:
        if not ((args.left and args.right) or args.pairs) or not args.board:
            raise StereorigError("give --left and --right (or --pairs DIR) and --board, or --session DIR")
        spec = parse_board_request(args.board)  # checkerboard:auto[:MM]: its size from the images
        in_squares = getattr(spec, "square_mm", 0) is None
        if args.pairs:  # one folder holding both cameras' images
            found = pair_folder(args.pairs)
            if not args.quiet:
                print(f"stereorig: {args.pairs}: {found.describe()}", file=sys.stderr)
            given = found.pairs
        else:
            given = image_pairs(args.left, args.right)
        # the pairs are numbered from 1, as the window numbers a session's pairs (the chart, the
        # thumbnails): the number a technician reads there is the one --exclude takes
        numbers = range(1, len(given) + 1)
        _refuse_unknown_pairs(exclude, set(numbers))
        # --swap: the cameras were plugged the other way round; the reading exchanges the sides
        reading = folder_reading(given, args.swap, exclude)
        reading = replace(reading, files={i + 1: p for i, p in reading.files.items()})
        items = [
            (i, f"pair {i} ({lp.name}, {rp.name})", lp, rp)
            for i in numbers
            for lp, rp in [reading.image_paths(i)]
        ]
        obs = run_job(detect_pairs(items, spec), prog)
        source = f"image pairs ({reading.describe()})"
    opts = CalibOptions(
        model=args.model,
        tangential=not args.no_tangential,
        fix_principal_point=args.fix_principal_point,
        fix_aspect_ratio=args.fix_aspect_ratio,
        alpha=args.alpha,
        exclude=exclude,
        board_warp=not args.flat_board,
    )
    out = run_job(
        run_calibration(
            obs, opts, reading=reading, source=source, session_folder=session_folder,
            working_distance_m=args.working_distance, cross_validate=not args.no_cross_validation,
        ),
        prog,
    )  # fmt: skip
    res, c = out.result, out.calibration
    save_calibration(args.output, c, out.rectification)
    if args.ros_dir:
        save_ros(args.ros_dir, c, out.rectification)
    if args.matlab:
        from stereorig.core.io import save_matlab

        save_matlab(args.matlab, c)
    exported, s_exported = [], []
    for target in args.export or ():  # any format the export registry knows, by its suffix
        from stereorig.core.io.export import export

        fmt, paths = export(target, c, out.rectification)
        exported.append(f"written {target} ({fmt.said})")
        s_exported.append(str(target))
    s = out.summary()
    s["output"] = str(args.output)
    if s_exported:
        s["exported"] = s_exported
    if found is not None:
        s["pairing"] = found.describe()
    if session_folder == "" and obs.board_found:
        s["board_found"] = obs.board_found
    if out.cross_validation is not None and args.working_distance:
        s["cross_validation"]["working_distance_source"] = "--working-distance"
    from stereorig.core.calibrate.depth_sigma_map import outcome_sigma_map

    sigma_map = outcome_sigma_map(out)  # where the calibration is weak (issue 26 §2)
    s["depth_sigma_map"] = sigma_map.as_dict()
    cv_lines = [out.cross_validation_problem] if out.cross_validation_problem else []
    cv = out.cross_validation
    if cv is not None:
        cv_lines = [f"cross-validation ({cv.halves[0]} + {cv.halves[1]} pairs): {cv.verdict}"] + [
            f"  at {z:.3g} m: halves {d:.3f} % apart (predicted σ {p:.3f} %), first/second half "
            + (f"{h:.3f} % (σ {q:.3f} %)" if np.isfinite(q) else "not compared (its σ is beyond range)")
            for z, d, p, h, q in zip(
                cv.distances_m,
                cv.depth_difference_pct,
                cv.predicted_sigma_pct,
                cv.chronological_pct,
                cv.chronological_sigma_pct,
            )
            if np.isfinite(p)
        ]
    v = out.verdict
    # the notes and the cross-validation are printed above it
    deciding = [
        r
        for r in v.deciding
        if r not in res.notes and not r.startswith("cross-validation") and r != out.cross_validation_problem
    ]
    why = "; ".join(deciding) if deciding else ("see above" if v.deciding else "")
    written = [f"written {args.output}", *exported]
    if args.report:
        from stereorig.core.calibrate.report import write_outcome_report

        report = Path(args.report)
        if report.suffix.lower() != ".pdf":
            report = report.with_suffix(".pdf")
        write_outcome_report(report, out)
        s["report"] = str(report)
        written.append(f"written {report} (the calibration report)")
    from stereorig.core.calibrate.report import bow_line

    bow = bow_line(c)  # the board's bow solved with the cameras (or that it was held flat)
    if any(n.startswith("board bow") for n in res.notes):
        bow = ""  # a large bow: the note below says it, with the advice
    text = "\n".join(
        [
            f"calibrated from {len(c.pairs_used)} of {len(obs.pairs) + len(obs.rejected)} pairs; "
            f"stereo RMS {c.rms:.4f} px" + (" (fisheye lens model)" if c.fisheye else ""),
            *([f"pairs read with {reading.describe()}"] if reading.swapped else []),
            *([obs.board_found] if obs.board_found else []),
            f"baseline {c.baseline_mm:.3f} squares (no square size was given)"
            if in_squares
            else f"baseline {c.baseline_mm:.3f} mm",
            f"epipolar error {res.epipolar_rms_px:.3f} px RMS, {res.epipolar_max_px:.3f} px max",
            f"left  fx {c.left.fx:.2f} fy {c.left.fy:.2f} cx {c.left.cx:.2f} cy {c.left.cy:.2f}",
            f"right fx {c.right.fx:.2f} fy {c.right.fy:.2f} cx {c.right.cx:.2f} cy {c.right.cy:.2f}",
            *([bow] if bow else []),
            *[f"rejected {r.name}: {r.reason}" for r in obs.rejected],
            *res.notes,
            *cv_lines,
            sigma_map.describe() + (f"; {sigma_map.advice()}" if sigma_map.advice() else ""),
            f"verdict: {v.grade}" + (f" ({why})" if why else ""),
            *written,
        ]
    )
    _emit(args, s, text)


def _refuse_unknown_pairs(exclude, known):
    """--exclude names pairs by the numbers the window and the progress lines show."""
    unknown = sorted(set(exclude) - set(known))
    if unknown:
        have = f"the pairs are numbered {min(known)}-{max(known)}" if known else "there are no pairs"
        raise StereorigError(f"--exclude {' '.join(map(str, unknown))}: there is no such pair ({have})")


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
    changed = _against_original(calib, new, args.calib, out)
    d["diff"] = changed.as_dict()
    _emit(
        args,
        d,
        f"rotation change found: pitch {est.pitch_deg:+.3f}°, roll {est.roll_deg:+.3f}° "
        f"(yaw is not seen by matches: correct it with range-check rows)\n"
        f"vertical mismatch over {est.matches} matches: {est.before_px:.3f} px before, "
        f"{est.after_px:.3f} px after (median |dy|)\nwritten {out} ({args.calib} is kept)\n"
        + _changed_lines(changed),
    )


def _against_original(old, new, old_path, new_path):
    """What a derived version changed against the calibration it came from (core/calibrate/diff.py),
    recorded at the start of the new version's health history."""
    from stereorig.core.calibrate.diff import diff_calibrations
    from stereorig.core.calibrate.health import append_version

    d = diff_calibrations(old, new, a_name=Path(old_path).name, b_name=Path(new_path).name)
    append_version(new_path, d)
    return d


def _changed_lines(d) -> str:
    from stereorig.core.calibrate.diff import summary_lines

    return "what changed against the original:\n" + "\n".join(f"  {line}" for line in summary_lines(d)[1:])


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
        changed = _against_original(calib, new, args.calib, out)
        d["diff"] = changed.as_dict()
        lines.append(_changed_lines(changed))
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
    from stereorig.core.calibrate.boards.printing import fit_to_paper

    asked = parse_board_spec(args.spec)
    spec, scaled = fit_to_paper(asked, args.paper)  # too large for the paper: smaller squares, said
    p = render_board(spec, args.output, dpi=args.dpi, paper=args.paper)
    s = {"output": str(p), "board": spec.to_spec(), "size_mm": list(spec.size_mm)}
    if scaled:
        s["asked"] = asked.to_spec()
    lines = [*([scaled] if scaled else []), f"written {p} ({spec.describe()}, print at 100 %)"]
    _emit(args, s, "\n".join(lines))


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
    from stereorig.core.errors import FormatError
    from stereorig.core.io import save_calibration
    from stereorig.core.io.matlab import read_matlab

    size = None
    if getattr(args, "size", None):
        try:
            size = tuple(int(v) for v in args.size.lower().split("x"))
            assert len(size) == 2 and min(size) > 0
        except (ValueError, AssertionError):
            raise FormatError(f"--size {args.size}: give the image size as WIDTHxHEIGHT (640x480)") from None
    calib, layout, notes = read_matlab(args.mat, size)
    save_calibration(args.output, calib)
    for n in notes:
        print(f"stereorig: note: {n}", file=sys.stderr)
    _emit(
        args,
        {
            "output": str(args.output),
            "layout": layout,
            "baseline_mm": calib.baseline_mm,
            "size": list(calib.image_size),
            "notes": notes,
        },
        f"written {args.output} from the {layout} (baseline {calib.baseline_mm:.2f} mm, "
        f"{calib.image_size[0]}x{calib.image_size[1]})",
    )


# -- parser ----------------------------------------------------------------------------------
def register(sub):
    """Add this module's commands to the subparsers *sub*."""
    from stereorig.core.calibrate.boards import BOARD_SPEC_HELP
    from stereorig.core.calibrate.boards.spec import AUTO_SPEC_HELP

    p = add_command(sub, "calibrate", cmd_calibrate, "calibrate a stereo rig from checkerboard image pairs")
    p.add_argument("--left", help="folder or glob of left images")
    p.add_argument("--right", help="folder or glob of right images (paired in sorted order)")
    p.add_argument("--board", help=BOARD_SPEC_HELP + AUTO_SPEC_HELP)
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
        "--flat-board",
        action="store_true",
        help="hold the board flat (OpenCV's model) instead of solving its bow with the cameras",
    )
    p.add_argument(
        "--alpha", type=float, default=0.0, help="rectification: 0 valid pixels only .. 1 all pixels"
    )
    p.add_argument(
        "--exclude",
        type=int,
        nargs="*",
        help="pair numbers to leave out, as the window and the progress lines show them (1 = the first pair)",
    )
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
    p.add_argument(
        "--export",
        metavar="PATH",
        action="append",
        help="also export the calibration in the format PATH's suffix names (.yaml with ROS files "
        "beside it, .mat); may be given more than once",
    )
    p.add_argument(
        "--report", metavar="REPORT.pdf", help="also write the calibration report (the window's Save report…)"
    )
    p.add_argument("-o", "--output", required=True, help="the calibration file to write (.yaml or .xml)")

    p = add_command(
        sub, "health", cmd_health, "does the calibration still fit the rig? (vertical mismatch of features)"
    )
    p.add_argument("--calib", required=True, help=CALIB_HELP)
    p.add_argument("left", help="raw left image of a textured scene")
    p.add_argument("right", help="raw right image")
    p.add_argument(
        "--no-history", action="store_true", help="do not add the check to CALIB.health.json beside it"
    )

    p = add_command(
        sub,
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

    p = add_command(
        sub,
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

    p = add_command(sub, "board", cmd_board, "write a printable calibration board at exact scale")
    p.add_argument("spec", help=BOARD_SPEC_HELP)
    p.add_argument("-o", "--output", required=True, help=".pdf, .png or .svg")
    p.add_argument("--dpi", type=int, default=300, help="for .png (default 300)")
    p.add_argument("--paper", default="a4", choices=["a4", "letter", "a3"], help="for .pdf (default a4)")

    p = add_command(
        sub, "info", cmd_info, "say what a calibration, camera_info, session, PFM, PLY, PCD or image holds"
    )
    p.add_argument("path", help="the file (or session folder)")

    p = add_command(
        sub, "import-ros", cmd_import_ros, "convert ROS left.yaml/right.yaml into a stereorig calibration"
    )
    p.add_argument("left", help="the left camera's camera_info YAML")
    p.add_argument("right", help="the right camera's camera_info YAML")
    p.add_argument("-o", "--output", required=True, help="the calibration file to write")

    p = add_command(
        sub,
        "import-matlab",
        cmd_import_matlab,
        "convert MATLAB's toStruct(stereoParameters) .mat, or its fields written out (cameraMatrix1/2, R, T)",
    )
    p.add_argument("mat", help="the .mat file")
    p.add_argument("--size", metavar="WxH", help="the image size, for a .mat that holds no ImageSize")
    p.add_argument("-o", "--output", required=True, help="the calibration file to write")
