"""What the commands share: the parser class, the argument groups several commands take, the
argument types, progress on stderr and the one-line-or-one-JSON-object output."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

EXIT_USER = 2
CALIB_HELP = "the calibration file (YAML or XML, as stereorig calibrate writes it)"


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


def _check_size(calib, img, path):
    from stereorig.core.depth.boxmeasure import check_size

    check_size(calib, img, path)


# -- parser ----------------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    """A mistyped option gets one line that names the command's --help, not the whole usage
    block above the error."""

    def error(self, message):
        self.exit(EXIT_USER, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def add_command(sub, name, fn, help_):
    """Add the subcommand *name* running *fn*, described by its one-line *help_*, with --json and -q."""
    p = sub.add_parser(name, help=help_, description=help_)
    p.set_defaults(func=fn)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    return p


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
