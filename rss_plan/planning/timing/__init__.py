"""Offline timing of a task path: time-optimal with toppra (:mod:`.optimal`), jerk-limited by an NLP
(:mod:`.jerk`), on a graded grid (:mod:`.grid`), with drive torques (:mod:`.torque`) and the
singularity guard (:mod:`.guard_check`); the result type in :mod:`.result` (no toppra needed to read it).

The names load on first use, so that reading a result imports no planning library.
"""

from __future__ import annotations

from ..._lazy import lazy_names

_NAMES = {
    "plan_trajectory": ".optimal",
    "JointPath": ".optimal",
    "JointSample": ".optimal",
    "default_gridpoints": ".optimal",
    "MAX_POINTS": ".optimal",
    "RATE_RANGE_HZ": ".optimal",
    "TrajectoryStatus": ".result",
    "TrajectoryResult": ".result",
    "InfeasiblePoint": ".result",
    "InfeasibleReason": ".result",
    "JerkOptions": ".jerk",
}

__all__ = list(_NAMES)

__getattr__, __dir__ = lazy_names(__name__, _NAMES)
