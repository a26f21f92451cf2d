"""``stereorig diff A.yaml B.yaml``: what changed between two calibrations of one rig (the depth
over the view at 1-4 m and the working distance, the right camera's turn, the baseline), each
against the calibrations' own σ (core/calibrate/diff.py)."""

from __future__ import annotations

from stereorig.cli.common import _emit, add_command
from stereorig.core.errors import StereorigError


def cmd_diff(args):
    from stereorig.core.calibrate.diff import diff_files, summary_lines
    from stereorig.core.rig import WORKING_DISTANCE_RANGE_M

    lo, hi = WORKING_DISTANCE_RANGE_M
    if args.working_distance is not None and not (lo <= args.working_distance <= hi):
        raise StereorigError(f"--working-distance must be a distance in metres, {lo:g}-{hi:g}")
    d = diff_files(args.a, args.b, args.working_distance)
    _emit(args, d.as_dict(), "\n".join(summary_lines(d)))


def register(sub):
    """Add this module's commands to the subparsers *sub*."""
    p = add_command(
        sub, "diff", cmd_diff, "what changed between two calibrations of one rig (depth, rotation, baseline)"
    )
    p.add_argument("a", help="the earlier calibration (YAML or XML)")
    p.add_argument("b", help="the later calibration, compared against the first")
    p.add_argument(
        "--working-distance", type=float, metavar="M", help="also compare the depth at this distance (m)"
    )
