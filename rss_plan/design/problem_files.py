"""The best designs of a study as problem files that every ``rss-plan`` subcommand reads.

A written file has ``[platform]`` with the eight Table I keys (``R, r,
phi_b_deg, phi_mp_deg, h_b, h_mp, l1, l2``), or for a paired layout the six
legs that the layout built (``[[platform.legs]]``: joints, crank direction,
lengths, branch and drive range, and the ``home`` pose; the layout's
parameters and its servo convention are in the comment at the top), and the
study's own ``[limits]``,
``[workspace]`` (at the study's first orientation), ``[path]``, ``[repair]``
and ``[dynamics]`` tables, as the study file gave them.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from .families import TABLE_I

__all__ = ["problem_text", "write_problem"]

_METRICS = (
    "volume_all",
    "condition_median",
    "condition_p95",
    "crank_rod_margin_min",
    "path_feasible",
    "holding_torque_max",
    "holding_torque_drive",
)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} {v!r} to TOML")


def _degrees(angle: float) -> float:
    """A degree value that the problem reader (``math.radians``) turns back into exactly ``angle`` [rad].

    The shortest such value, when one lies within 32 ulps of ``degrees(angle)``;
    every angle a study draws is ``radians`` of a degree value, so one does.
    Otherwise (an angle given in radians elsewhere) the nearest degree value.
    """
    d = math.degrees(angle)
    for digits in range(1, 18):
        if math.radians(round(d, digits)) == angle:
            return round(d, digits)
    for direction in (math.inf, -math.inf):
        candidate = d
        for _ in range(32):
            if math.radians(candidate) == angle:
                return candidate
            candidate = math.nextafter(candidate, direction)
    return d


def _key(k) -> str:
    k = str(k)
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def _table(name: str, table: dict) -> list[str]:
    return [f"[{name}]", *(f"{_key(k)} = {_value(v)}" for k, v in table.items()), ""]


def problem_text(study, row: dict) -> str:
    """The problem file of one study row, as TOML text.

    Parameters
    ----------
    study : Study
    row : dict
        A row of the study (its parameters and metrics).

    Returns
    -------
    str

    Examples
    --------
    >>> from rss_plan.design.study import study_from_dict
    >>> from rss_plan.design.space import paper_design, PARAMETERS
    >>> s = study_from_dict({"design": {}, "workspace": {"step": 2.0}})
    >>> text = problem_text(s, {"design_id": 0, "status": "ok", **dict(zip(PARAMETERS, paper_design()))})
    >>> "phi_b_deg = 30.0" in text.splitlines()
    True
    """
    family = study.space.family
    label = f"{study.name} design {row['design_id']}"
    platform: dict = {"name": label}
    legs: list[dict] = []
    if family is TABLE_I:
        for p in family.parameters:
            platform[p + "_deg" if p in family.angles else p] = (
                _degrees(float(row[p])) if p in family.angles else float(row[p])
            )
    else:
        built = study.space.build([row[p] for p in family.parameters], study.drive_limits, label)
        platform["home"] = [float(v) for v in built.home]
        legs = [
            {
                "base_joint": built.base_joints[i].tolist(),
                "platform_joint": built.platform_joints[i].tolist(),
                "crank_direction": built.crank_directions[i].tolist(),
                "l1": float(built.crank_lengths[i]),
                "l2": float(built.rod_lengths[i]),
                "branch": float(built.branches[i]),
                "theta_limits": built.drive_limits[i].tolist(),
            }
            for i in range(len(built.base_joints))
        ]
    sections = {k: dict(v) for k, v in study.sections.items()}
    workspace = sections.setdefault("workspace", {})
    workspace.pop("orientation", None)
    workspace["orientation_deg"] = [float(v) for v in np.degrees(study.orientations[0])]
    path = sections.get("path")
    if path is not None and isinstance(path.get("file"), str) and study.source is not None:
        path["file"] = str((study.source.parent / path["file"]).resolve())
    lines = [f"# design {row['design_id']} of the study {study.name!r} (fingerprint {study.fingerprint})"]
    if legs:
        lines.append(
            f"# a {family.name} layout ({study.space.options.describe()}): "
            + ", ".join(f"{p} = {row[p]!r}" for p in family.parameters)
        )
        lines.append(
            "# its servo convention (drive map) is not written: theta is the drive angle of CONVENTIONS.md"
        )
    for m in _METRICS:
        if m in row and row[m] is not None:
            lines.append(f"# {m} = {row[m]}")
    lines.append("")
    lines += _table("platform", platform)
    for leg in legs:
        lines += _table("[platform.legs]", leg)
    for name in ("limits", "workspace", "path", "repair", "dynamics"):
        if name in sections:
            lines += _table(name, sections[name])
    return "\n".join(lines)


def write_problem(study, row: dict, path: str | Path) -> Path:
    """Write one study row as a problem file; returns its path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(problem_text(study, row), encoding="utf-8")
    return path
