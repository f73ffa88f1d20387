"""The ``[platform]`` table of a problem file: reads it into a :class:`~rss_plan.geometry.Platform`.

Two forms (``problems/README.md``): the paper's eight Table I parameters
(optionally from ``preset = "paper"``, angles also as ``*_deg``), or six
per-leg tables under ``legs``. Degrees are converted here, at the edge.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..errors import GeometryError, ProblemFileError
from ..geometry import N_LEGS, PAPER_PARAMETERS, Platform

__all__ = ["platform_from_table"]

_PARAMETER_KEYS = tuple(PAPER_PARAMETERS)
_ANGLE_KEYS = ("phi_b", "phi_mp")
_LEG_KEYS = (
    "base_joint",
    "platform_joint",
    "crank_direction",
    "branch",
    "l1",
    "l2",
    "theta_limits",
    "theta_limits_deg",
)


def platform_from_table(table: Mapping | None, source: str = "<problem>") -> Platform:
    """Build a platform from the ``[platform]`` table of a problem file.

    Either ``preset = "paper"`` and/or Table I keys (``R, r, phi_b, phi_mp,
    h_b, h_mp, l1, l2``; ``phi_b_deg, phi_mp_deg`` in degrees), or
    ``legs``: six tables with ``base_joint``, ``platform_joint``,
    ``crank_direction`` and optionally ``branch``, ``l1``, ``l2``,
    ``theta_limits`` (rad) or ``theta_limits_deg``; ``l1``/``l2`` at the
    top level apply to every leg. ``branch`` (one or six) and ``name``
    are allowed in both forms. Without ``legs`` and with no preset, every
    Table I key must be given. No table (None) is the paper's platform.

    Parameters
    ----------
    table : mapping or None
        The parsed table.
    source : str
        The problem file's name, for messages.

    Returns
    -------
    Platform

    Raises
    ------
    ProblemFileError
        Unknown keys (named), a mix of ``legs`` and Table I keys, a key
        given both in rad and in degrees, or any construction error.

    Examples
    --------
    >>> float(platform_from_table({"preset": "paper", "l2": 170.0}).rod_lengths[0])
    170.0
    """
    if table is None:
        return Platform.paper()
    try:
        return _from_table(table)
    except GeometryError as exc:
        raise ProblemFileError(f"{source}: [platform] {exc}") from None


def _from_table(table: Mapping) -> Platform:
    if not isinstance(table, Mapping):
        raise GeometryError(f"[platform] must be a table, got {type(table).__name__}")
    table = dict(table)
    name = table.pop("name", None)
    branches = table.pop("branch", 1)
    if "legs" in table:
        return _from_leg_tables(table, branches, name or "custom")
    allowed = {"preset", *_PARAMETER_KEYS, *(k + "_deg" for k in _ANGLE_KEYS)}
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise GeometryError(f"unknown key {unknown[0]!r} in [platform]; allowed: {sorted(allowed | {'legs', 'branch', 'name'})}")
    preset = table.pop("preset", None)
    if preset is None:
        params = {}
    elif preset == "paper":
        params = dict(PAPER_PARAMETERS)
    else:
        raise GeometryError(f"unknown platform preset {preset!r}; known: 'paper'")
    for key in _ANGLE_KEYS:
        if key in table and key + "_deg" in table:
            raise GeometryError(f"give {key} or {key}_deg, not both")
        if key + "_deg" in table:
            table[key] = math.radians(_number(table.pop(key + "_deg"), key + "_deg"))
    for key, value in table.items():
        params[key] = _number(value, key)
    missing = [k for k in _PARAMETER_KEYS if k not in params]
    if missing:
        raise GeometryError(f'[platform] is missing {missing} (or give preset = "paper")')
    return Platform.from_parameters(**params, branches=branches, name=name or (preset or "custom"))


def _from_leg_tables(table: dict, branches, name: str) -> Platform:
    legs = table.pop("legs")
    l1 = table.pop("l1", None)
    l2 = table.pop("l2", None)
    if table:
        raise GeometryError(f"key {sorted(table)[0]!r} in [platform] cannot be combined with 'legs'")
    if not isinstance(legs, list) or len(legs) != N_LEGS:
        raise GeometryError(f"[platform] legs must be a list of 6 tables, got {legs!r}")
    columns: dict[str, list] = {k: [] for k in ("base_joint", "platform_joint", "crank_direction", "l1", "l2", "branch", "limits")}
    for i, leg in enumerate(legs):
        if not isinstance(leg, Mapping):
            raise GeometryError(f"leg {i + 1} must be a table, got {leg!r}")
        unknown = sorted(set(leg) - set(_LEG_KEYS))
        if unknown:
            raise GeometryError(f"unknown key {unknown[0]!r} in leg {i + 1}; allowed: {list(_LEG_KEYS)}")
        for key in ("base_joint", "platform_joint", "crank_direction"):
            if key not in leg:
                raise GeometryError(f"leg {i + 1} is missing {key!r}")
            columns[key].append(leg[key])
        for key, default in (("l1", l1), ("l2", l2)):
            value = leg.get(key, default)
            if value is None:
                raise GeometryError(f"leg {i + 1} has no {key!r} (give it per leg or in [platform])")
            columns[key].append(_number(value, f"{key} of leg {i + 1}"))
        b = leg.get("branch", branches if np.ndim(branches) == 0 else branches[i])
        columns["branch"].append(b)
        if "theta_limits" in leg and "theta_limits_deg" in leg:
            raise GeometryError(f"leg {i + 1}: give theta_limits or theta_limits_deg, not both")
        if "theta_limits_deg" in leg:
            columns["limits"].append(np.radians(_pair(leg["theta_limits_deg"], f"theta_limits_deg of leg {i + 1}")))
        else:
            columns["limits"].append(_pair(leg.get("theta_limits", (-math.pi / 2, math.pi / 2)), f"theta_limits of leg {i + 1}"))
    return Platform(
        columns["base_joint"],
        columns["platform_joint"],
        columns["crank_direction"],
        columns["l1"],
        columns["l2"],
        columns["branch"],
        columns["limits"],
        name,
    )


def _number(value, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise GeometryError(f"{key} must be a number, got {value!r}")
    return float(value)


def _pair(value, key: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise GeometryError(f"{key} must be [lower, upper], got {value!r}")
    return _number(value[0], key), _number(value[1], key)
