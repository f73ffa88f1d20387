"""The ``rss-plan`` command line.

Each subcommand lives in a module of this package (not starting with ``_``)
that defines ``ORDER`` (its place in ``--help``) and ``register(sub)``; exit codes are 0 for success or a feasible answer, 1 for an
infeasible one, 2 for usage and input errors.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from ..errors import RSSPlanError

__all__ = ["main", "build_parser"]


def _command_modules():
    names = [m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_")]
    modules = [importlib.import_module(f"{__name__}.{name}") for name in names]
    return sorted(modules, key=lambda m: m.ORDER)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="rss-plan",
        description="Motion planning for 6-DOF rotary (RSS) parallel manipulators. "
        "Units: mm, rad (deg with --deg), s.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in _command_modules():
        module.register(sub)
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
