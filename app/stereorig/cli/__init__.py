"""The ``stereorig`` command line: the same core as the GUI, headless.

Errors a user can cause print one line on stderr and exit with status 2; ``--json`` prints
exactly one JSON object on stdout.

Each module registers its own commands (``register(subparsers)``, beside their ``cmd_``
functions): calibration, depth and live; common holds what they share. The core is imported
inside the commands, so ``stereorig --help`` stays quick."""

from __future__ import annotations

import argparse
import sys

from stereorig import __version__
from stereorig.cli import calibration, compare, depth, live
from stereorig.cli.common import EXIT_USER, _Parser
from stereorig.core.errors import Cancelled, StereorigError

__all__ = ["EXIT_USER", "build_parser", "main"]

# the order `stereorig --help` lists the commands in (the modules register theirs in groups)
COMMANDS = (
    "calibrate", "rectify", "disparity", "measure", "quality", "tune", "health", "reestimate",
    "correct", "diff", "board", "capture", "bench", "rangecheck", "info", "import-ros", "import-matlab",
    "soak", "cameras", "gui",
)  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="stereorig", description="Two USB webcams as a calibrated depth camera.")
    ap.add_argument("--version", action="version", version=f"stereorig {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    for module in (calibration, compare, depth, live):
        module.register(sub)
    _in_order(sub, COMMANDS)
    return ap


def _in_order(sub, names):
    """List the subcommands in *names*' order, in --help and in the invalid-choice error (one not
    named keeps its place after them)."""
    rank = {n: i for i, n in enumerate(names)}
    sub._choices_actions.sort(key=lambda a: rank.get(a.dest, len(rank)))
    parsers = sorted(sub.choices.items(), key=lambda item: rank.get(item[0], len(rank)))
    sub.choices.clear()  # the same dict as the one parse_args looks the command up in
    sub.choices.update(parsers)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        args.func = live.cmd_gui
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
