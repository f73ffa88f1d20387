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

from ._lazy import install_moved_modules, lazy_names
from .errors import GeometryError, ProblemFileError, RSSPlanError, SolverError
from .kinematics.core import (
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
from .platform.geometry import MotionLimits, Platform

# name -> module that defines it, imported on first access
_LAZY = {
    "operating_zone": ".analysis.workspace",
    "ZoneResult": ".analysis.workspace",
    "ZoneOptions": ".analysis.workspace",
    "TaskPath": ".paths",
    "HelixPath": ".paths",
    "LinePath": ".paths",
    "CirclePath": ".paths",
    "WaypointPath": ".paths",
    "ExpressionPath": ".paths",
    "check_path": ".analysis.feasibility",
    "FeasibilityResult": ".analysis.feasibility",
    "plan_trajectory": ".planning.timing",
    "TrajectoryResult": ".planning.timing",
    "TrajectoryStatus": ".planning.timing",
    "JerkOptions": ".planning.timing",
    "repair_path": ".planning.repair",
    "repair_poses": ".planning.repair",
    "RepairSpec": ".planning.repair",
    "RepairResult": ".planning.repair",
    "RepairStatus": ".planning.repair",
    "Streamer": ".planning.streaming",
    "StreamGuard": ".planning.streaming",
    "StartState": ".planning.streaming",
    "TorqueLimits": ".dynamics",
    "load_problem": ".problem",
    "Problem": ".problem",
    "paired_layout": ".rigs.layouts",
    "stewartjs_hexagonal": ".rigs.layouts",
    "stewartjs_circular": ".rigs.layouts",
    "nichub_config_1": ".rigs.layouts",
    "stewart_py": ".rigs.layouts",
    "StewartJsHexagonal": ".rigs.layouts",
    "StewartJsCircular": ".rigs.layouts",
    "StewartPy": ".rigs.layouts",
    "stewart_py_readme": ".rigs.layouts",
    "PRESETS": ".rigs.layouts",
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


__getattr__, __dir__ = lazy_names(__name__, _LAZY)
install_moved_modules()
