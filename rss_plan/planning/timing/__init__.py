"""Offline timing of a task path: time-optimal with toppra (:mod:`.optimal`), jerk-limited by an NLP
(:mod:`.jerk`), on a graded grid (:mod:`.grid`), with drive torques (:mod:`.torque`) and the
singularity guard (:mod:`.guard_check`); the result type in :mod:`.result` (no toppra needed to read it).

The names load on first use, so that reading a result imports no planning library.
"""

from __future__ import annotations

from ..._lazy import KeywordAlias, lazy_names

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

__all__ = [*_NAMES, "JERK_KEYWORDS"]


def _jerk_from_keywords(jerk_limited=False, jerk="optimal"):
    """The ``jerk=`` of ``jerk_limited=`` and a method name (or options): None when not jerk-limited."""
    if not jerk_limited:
        return None
    from .jerk import JerkOptions

    return jerk if isinstance(jerk, JerkOptions) else JerkOptions(method=jerk)


# : ``jerk_limited=`` (with ``jerk=`` a method name) of earlier releases, for
# :func:`rss_plan._lazy.deprecated_keywords`.
JERK_KEYWORDS = KeywordAlias(
    ("jerk_limited", "jerk"),
    "jerk",
    _jerk_from_keywords,
    "jerk=JerkOptions() for a jerk limit (JerkOptions(method='smoothing'), ...), jerk=None for none",
)

__getattr__, __dir__ = lazy_names(__name__, _NAMES)
