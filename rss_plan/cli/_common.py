"""Helpers shared by the subcommands: JSON output, number formatting and output files."""

from __future__ import annotations

import contextlib
import json
import math
import sys

import numpy as np

from ..errors import RSSPlanError

__all__ = ["to_jsonable", "dump_json", "writing", "print_notes"]


def to_jsonable(value):
    """Plain Python values for ``json``: arrays to lists, NaN and inf to None."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    return value


def dump_json(obj) -> str:
    """One line of strict JSON (no NaN)."""
    return json.dumps(to_jsonable(obj), allow_nan=False)


def print_notes(command: str, problem) -> list[str]:
    """Print a problem's notes (:attr:`rss_plan.problem.Problem.notes`) on stderr; returns them for the
    JSON."""
    notes = list(problem.notes)
    for note in notes:
        print(f"rss-plan {command}: note: {note}", file=sys.stderr)
    return notes


@contextlib.contextmanager
def writing(option: str, target):
    """Turn an OSError while writing an output into one error naming the option and the path.

    Examples
    --------
    >>> with writing("--out", "/no/such/dir/t.csv"):  # doctest: +ELLIPSIS
    ...     raise FileNotFoundError(2, "No such file or directory", "/no/such/dir")
    Traceback (most recent call last):
    ...
    rss_plan.errors.RSSPlanError: cannot write --out /no/such/dir/t.csv: /no/such/dir: No such file...
    """
    try:
        yield
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename is not None and str(exc.filename) != str(target) else ""
        raise RSSPlanError(f"cannot write {option} {target}: {where}{exc.strerror or exc}") from None
