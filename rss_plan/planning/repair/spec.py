"""The ``[repair]`` settings: what the feasibility repair may change and what it keeps."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["POSE_COORDINATES", "RepairSpec"]

POSE_COORDINATES = ("x", "y", "z", "roll", "pitch", "yaw")


@dataclass(frozen=True, eq=False)
class RepairSpec:
    """``[repair]``: what the feasibility repair may change and what it keeps.

    Attributes
    ----------
    free : tuple of str
        Pose coordinates that may move, of ``x, y, z, roll, pitch, yaw``.
    margin : float
        Kept from each drive limit [rad] (file key ``margin_deg``).
    smoothness : float
        Weight of squared second differences.
    max_deviation_mm : float
        Largest position deviation per waypoint [mm]; ``inf`` for none.
    fixed_endpoints : bool
        Keep the first and last pose.
    position_weight : float
        Weight of squared position deviation [1/mm^2].
    orientation_weight : float
        Weight of squared orientation deviation [1/rad^2].
    samples : int
        Sample points of a parametric path in the repair NLP.
    resolution : float
        Largest step of the path parameter in the continuous check.
    singularity_margin : float
        Smallest crank-rod margin allowed by the check [rad] (file key
        ``singularity_margin_deg``); 0 for none.
    """

    free: tuple[str, ...] = POSE_COORDINATES
    margin: float = 0.0
    smoothness: float = 0.0
    max_deviation_mm: float = math.inf
    fixed_endpoints: bool = True
    position_weight: float = 1.0
    orientation_weight: float = 1.0e4
    samples: int = 200
    resolution: float = 1.0e-3
    singularity_margin: float = 0.0
