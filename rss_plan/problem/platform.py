"""The ``[platform]`` table of a problem file: reads it into a :class:`~rss_plan.geometry.Platform`.

Two forms (``problems/README.md``): the paper's eight Table I parameters
(optionally from ``preset = "paper"``, angles also as ``*_deg``), or six
per-leg tables under ``legs``. Degrees are converted here, at the edge.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .._validation import shown
from ..errors import GeometryError
from ..geometry import N_LEGS, PAPER_PARAMETERS, Platform
from .tables import TableReader

__all__ = ["platform_from_table"]

_ANGLE_KEYS = ("phi_b", "phi_mp")
_LENGTH_KEYS = ("l1", "l2")
_POSITIVE_KEYS = ("R", "r")
_PRESETS = {"paper": PAPER_PARAMETERS}
#: Documented ranges (``problems/README.md``): lengths and coordinates [mm], angles.
LENGTH_MM = 1.0e5
PHI_DEG = 360.0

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
        Naming the file, the section (``[platform]`` or ``[platform.legs]``
        with the leg) and the key: unknown keys, a mix of ``legs`` and Table I
        keys, a key given both in rad and in degrees, invalid values, or a
        geometry no mechanism can have.

    Examples
    --------
    >>> float(platform_from_table({"preset": "paper", "l2": 170.0}).rod_lengths[0])
    170.0
    >>> platform_from_table({"preset": "paper", "l1": -5}, "p.toml")
    Traceback (most recent call last):
    ...
    rss_plan.errors.ProblemFileError: p.toml: [platform] l1: crank length must be positive, got -5.0
    """
    if table is None:
        return Platform.paper()
    t = TableReader(table, "platform", source)
    name = t.raw("name")
    if name is not None and not isinstance(name, str):
        raise t.error("name", f"must be a string, got {shown(name)}")
    branches = _branches(t, "branch", 1.0)
    try:
        if t.has("legs"):
            return _from_leg_tables(t, branches, name or "custom")
        return _from_parameters(t, branches, name)
    except GeometryError as exc:
        raise t.section_error(str(exc)) from None


def _branches(t: TableReader, key: str, default: float | np.ndarray, lengths: tuple[int, ...] = (1, N_LEGS)) -> np.ndarray:
    """One (or six, where ``lengths`` allows) assembly branches, each +1 or -1."""
    if not t.has(key):
        t.raw(key)
        return np.broadcast_to(np.asarray(default, dtype=float), (N_LEGS,))
    values = t.numbers(key, lengths)
    if not np.isin(values, (1.0, -1.0)).all():
        raise t.error(key, f"must be +1 or -1, got {shown(t.raw(key))}")
    return np.broadcast_to(values, (N_LEGS,))


def _length(t: TableReader, key: str, default: float | None = None) -> float:
    what = {"l1": "crank length", "l2": "rod length"}[key]
    value = t.raw(key, default)
    if value is None:
        raise t.error(key, f"{what} is required (give it per leg or in [platform])")
    if isinstance(value, float) and not math.isfinite(value):
        raise t.error(key, f"{what} must be finite, got {value}")
    value = t.number(key, default, hi=LENGTH_MM, unit=" mm")
    if not value > 0:
        raise t.error(key, f"{what} must be positive, got {value}")
    return value


def _from_parameters(t: TableReader, branches: np.ndarray, name: str | None) -> Platform:
    preset = t.raw("preset")
    if preset is not None and (not isinstance(preset, str) or preset not in _PRESETS):
        raise t.error("preset", f"unknown platform preset {shown(preset)}; known: {sorted(_PRESETS)}")
    params = dict(_PRESETS[preset]) if preset is not None else {}
    for key in _ANGLE_KEYS:
        if t.has(key) and t.has(key + "_deg"):
            raise t.error(key, f"give {key} or {key}_deg, not both")
        if t.has(key + "_deg"):
            params[key] = math.radians(t.number(key + "_deg", lo=-PHI_DEG, hi=PHI_DEG, unit=" deg"))
        elif t.has(key):
            limit = math.radians(PHI_DEG)
            params[key] = t.number(key, lo=-limit, hi=limit, unit=" rad")
        t.raw(key + "_deg")
    for key in PAPER_PARAMETERS:
        if t.has(key) and key not in _ANGLE_KEYS:
            params[key] = _length(t, key) if key in _LENGTH_KEYS else t.number(
                key, positive=key in _POSITIVE_KEYS, lo=-LENGTH_MM, hi=LENGTH_MM, unit=" mm")
        t.raw(key)
    t.raw("legs")
    t.finish()
    missing = [k for k in PAPER_PARAMETERS if k not in params]
    if missing:
        raise t.section_error(f'is missing {missing} (or give preset = "paper")')
    try:
        return Platform.from_parameters(**params, branches=branches, name=name or (preset or "custom"))
    except GeometryError as exc:  # a design the given keys make impossible: name them
        given = ", ".join(f"{k} = {t.data[k]!r}" for k in sorted(t.data) if k not in ("preset", "name", "legs"))
        raise t.section_error(f"{given or 'preset = ' + repr(preset)}: {exc}") from None


def _from_leg_tables(t: TableReader, branches: np.ndarray, name: str) -> Platform:
    legs = t.raw("legs")
    for key in sorted(t.data):
        if key not in ("legs", "l1", "l2", "branch", "name"):
            raise t.error(key, "cannot be combined with legs (give it per leg, or use the Table I form)")
    if not isinstance(legs, list) or len(legs) != N_LEGS:
        raise t.error("legs", f"must be a list of 6 tables, got {shown(legs)}")
    shared = {key: _length(t, key) if t.has(key) else None for key in _LENGTH_KEYS}
    columns: dict[str, list] = {k: [] for k in ("base_joint", "platform_joint", "crank_direction", "l1", "l2", "branch", "limits")}
    for i, leg in enumerate(legs):
        lt = TableReader(leg, "platform.legs", t.source, item=f"leg {i + 1}")
        for key in ("base_joint", "platform_joint", "crank_direction"):
            columns[key].append(_point(lt, key))
        for key in _LENGTH_KEYS:
            columns[key].append(_length(lt, key, shared[key]))
        columns["branch"].append(_branches(lt, "branch", branches[i], (1,))[0])
        if lt.has("theta_limits") and lt.has("theta_limits_deg"):
            raise lt.error("theta_limits", "give theta_limits or theta_limits_deg, not both")
        if lt.has("theta_limits_deg"):
            columns["limits"].append(np.radians(lt.interval("theta_limits_deg", lo=-360.0, hi=360.0, unit=" deg")))
        else:
            columns["limits"].append(lt.interval("theta_limits", [-math.pi / 2, math.pi / 2], lo=-2 * math.pi, hi=2 * math.pi, unit=" rad"))
        lt.raw("theta_limits")
        lt.raw("theta_limits_deg")
        lt.finish()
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


def _point(t: TableReader, key: str) -> np.ndarray:
    if not t.has(key):
        raise t.error(key, "is required")
    value = t.numbers(key, 3, lo=-LENGTH_MM, hi=LENGTH_MM, unit=" mm")
    if not np.isfinite(value).all():
        raise t.error(key, f"must be finite, got {value.tolist()}")
    return value
