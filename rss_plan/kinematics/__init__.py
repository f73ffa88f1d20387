"""Kinematics of the RSS platform: exact IK, FK, Jacobians and margins (:mod:`.core`), pose batches
(:mod:`.poses`), FK that names its assembly (:mod:`.assemblies`) and the singularity guard
(:mod:`.singularity`).

The formulas are those of ``CONVENTIONS.md`` ("Inverse kinematics"); :mod:`.core` documents them.
"""

from __future__ import annotations

from .._lazy import lazy_names
from .core import (
    FKResult,
    FKStatus,
    IKResult,
    JacobianResult,
    LegStatus,
    closure_residual,
    crank_rod_margin,
    crank_tips,
    drive_derivatives,
    fk,
    ik,
    jacobian,
    platform_joints_world,
)

__all__ = [
    "LegStatus",
    "IKResult",
    "ik",
    "FKStatus",
    "FKResult",
    "fk",
    "JacobianResult",
    "jacobian",
    "crank_tips",
    "crank_rod_margin",
    "platform_joints_world",
    "closure_residual",
    "drive_derivatives",
    "fk_nearest",
    "FKNearest",
]

__getattr__, __dir__ = lazy_names(__name__, {"fk_nearest": ".assemblies", "FKNearest": ".assemblies"})
