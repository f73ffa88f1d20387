"""Helpers shared by the subcommands: JSON output and number formatting."""

from __future__ import annotations

import json
import math

import numpy as np

__all__ = ["to_jsonable", "dump_json"]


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
