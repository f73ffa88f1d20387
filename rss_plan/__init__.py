"""rss_plan: motion planning for 6-DOF rotary (RSS) parallel manipulators.

The public API reads as the pipeline: geometry -> kinematics -> operating zone
and task paths -> feasibility -> planners (toppra timing, ruckig streaming,
CasADi repair) -> problem files. Conventions (frames, units, signs, branch,
file columns) are fixed in CONVENTIONS.md; the API is millimetres, radians and
seconds throughout.

The kinematics are imported with the package; everything that pulls in a
planning library (toppra, ruckig, casadi) or scipy's splines is imported on
first use of its name, so ``import rss_plan`` stays light.
"""

from __future__ import annotations

import importlib

from .errors import GeometryError, ProblemFileError, RSSPlanError, SolverError
from .geometry import MotionLimits, Platform
from .kinematics import (
    FKResult,
    FKStatus,
    IKResult,
    JacobianResult,
    LegStatus,
    closure_residual,
    crank_tips,
    drive_derivatives,
    fk,
    ik,
    jacobian,
    platform_joints_world,
)

# name -> module that defines it, imported on first access
_LAZY = {
    "operating_zone": ".workspace",
    "ZoneResult": ".workspace",
    "TaskPath": ".paths",
    "HelixPath": ".paths",
    "LinePath": ".paths",
    "CirclePath": ".paths",
    "WaypointPath": ".paths",
    "ExpressionPath": ".paths",
    "check_path": ".feasibility",
    "FeasibilityResult": ".feasibility",
    "plan_trajectory": ".planning.timing",
    "TrajectoryResult": ".planning.timing",
    "TrajectoryStatus": ".planning.timing",
    "repair_path": ".planning.repair",
    "repair_poses": ".planning.repair",
    "RepairSpec": ".planning.repair",
    "RepairResult": ".planning.repair",
    "RepairStatus": ".planning.repair",
    "Streamer": ".planning.streaming",
    "load_problem": ".problem",
    "Problem": ".problem",
    "paired_layout": ".layouts",
    "stewartjs_hexagonal": ".layouts",
    "stewartjs_circular": ".layouts",
    "nichub_config_1": ".layouts",
    "stewart_py": ".layouts",
    "stewart_py_readme": ".layouts",
    "PRESETS": ".layouts",
}

__all__ = [
    "RSSPlanError",
    "GeometryError",
    "ProblemFileError",
    "SolverError",
    "Platform",
    "MotionLimits",
    "ik",
    "IKResult",
    "LegStatus",
    "fk",
    "FKResult",
    "FKStatus",
    "jacobian",
    "JacobianResult",
    "crank_tips",
    "platform_joints_world",
    "closure_residual",
    "drive_derivatives",
    *_LAZY,
]

__version__ = "0.1.0"


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'rss_plan' has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
