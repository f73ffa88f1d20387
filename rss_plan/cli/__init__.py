"""The ``rss-plan`` command line.

Each subcommand lives in a module of this package with a ``register(sub)``
function; exit codes are 0 for success or a feasible answer, 1 for an
infeasible one, 2 for usage and input errors.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..errors import RSSPlanError

__all__ = ["main", "build_parser"]

# Modules that add subcommands, in the order ``--help`` lists them.
_COMMAND_MODULES = ("kinematics",)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="rss-plan",
        description="Motion planning for 6-DOF rotary (RSS) parallel manipulators. "
        "Units: mm, rad (deg with --deg), s.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _COMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``rss-plan`` with ``argv``; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except RSSPlanError as exc:
        print(f"rss-plan {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
