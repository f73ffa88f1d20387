"""rss_plan: motion planning for 6-DOF rotary (RSS) parallel manipulators.

Conventions (frames, units, signs, branch, file columns) are fixed in
CONVENTIONS.md; the API is millimetres, radians and seconds throughout.
"""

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
]

__version__ = "0.1.0"
