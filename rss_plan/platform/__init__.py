"""What a platform is: its geometry, drive range and branches (:mod:`.geometry`), and the map from
drive angles to the units its drives take (:mod:`.drive_map`).

The bottom of the pipeline: nothing here imports another stage of rss_plan.
"""

from __future__ import annotations

from .._lazy import lazy_names
from .geometry import N_LEGS, PAPER_PARAMETERS, MotionLimits, Platform, joint_angle_pattern

__all__ = ["Platform", "MotionLimits", "joint_angle_pattern", "PAPER_PARAMETERS", "N_LEGS", "DriveMap"]

__getattr__, __dir__ = lazy_names(__name__, {"DriveMap": ".drive_map"})
