"""The singularity guard of the planner: the first stretch of a task path below the ``[limits]`` guard.

:func:`rss_plan.planning.timing.optimal.plan_trajectory` refuses such a path as it
refuses a point that leaves the drive range: an ``INFEASIBLE`` result whose
:class:`~rss_plan.planning.timing.result.InfeasiblePoint` names s, the
pose, the condition and the margins. The path is checked continuously by
:func:`rss_plan.analysis.feasibility.check_path` (sampled, every crossing bisected;
adaptively: the full resolution only where a margin nears its bound, so a
dense waypoint path costs a few per cent of the dense grid's samples).
"""

from __future__ import annotations

import math

import numpy as np

from ...analysis.feasibility import Condition, check_path
from ...kinematics.singularity import SingularityGuard
from ...platform.geometry import Platform
from .result import InfeasiblePoint, InfeasibleReason

__all__ = ["first_guard_violation", "guard_resolution"]

#: Most samples of the guard's check (the bisection adds few).
_MAX_GUARD_SAMPLES = 2_000_000


def guard_resolution(s_start: float, s_end: float, resolution: float | None = None) -> float:
    """The check's step of s: ``resolution`` (default 1e-3, as ``[repair] resolution``), at most 2e6 samples.

    Examples
    --------
    >>> guard_resolution(1.0, 20.0), guard_resolution(0.0, 1e4)
    (0.001, 0.005)
    """
    step = 1e-3 if resolution is None else float(resolution)
    return max(step, (s_end - s_start) / _MAX_GUARD_SAMPLES)


def first_guard_violation(
    platform: Platform, path, guard: SingularityGuard, resolution: float | None = None
) -> InfeasiblePoint | None:
    """Where the task path first falls below the singularity guard, or None.

    A path that leaves the drive range or cannot close (C1, C2) before it
    reaches the guard gives None: the planner reports that point itself.

    Parameters
    ----------
    platform : Platform
    path : TaskPath
    guard : SingularityGuard
    resolution : float, optional
        Largest sample step of s (:func:`guard_resolution`).

    Returns
    -------
    InfeasiblePoint or None
        At the first s below the guard (within the bisection tolerance), with
        ``leg`` 0 for the platform margin, the crank-rod leg otherwise, and the
        worst margin in ``detail``.

    Examples
    --------
    >>> from rss_plan.paths import LinePath
    >>> line = LinePath([0, 0, 240], [10, 0, 250])
    >>> first_guard_violation(Platform.paper(), line, SingularityGuard()) is None
    True
    """
    if not guard.active:
        return None
    s0, s1 = float(path.s_start), float(path.s_end)
    check = check_path(
        platform,
        path,
        singularity_margin=guard.min_crank_rod_margin,
        platform_margin=guard.min_platform_margin,
        resolution=guard_resolution(s0, s1, resolution),
    )
    guarded = (Condition.PLATFORM, Condition.SINGULARITY)
    hits = [v for v in check.violations if v.condition in guarded]
    if not hits:
        return None
    first = min(hits, key=lambda v: v.s_start)
    if any(v.s_start < first.s_start for v in check.violations if v.condition not in guarded):
        return None
    pos, rpy = _pose(path, first.s_start)
    if first.condition is Condition.PLATFORM:
        worst = guard.min_platform_margin - first.worst
        detail = (
            f"margin below {guard.min_platform_margin:.3g} on s in [{first.s_start:.6g}, {first.s_end:.6g}], "
            f"smallest {worst:.3g} at s = {first.worst_s:.6g}"
        )
        return InfeasiblePoint(first.s_start, pos, rpy, 0, InfeasibleReason.PLATFORM_SINGULARITY, detail)
    worst = math.degrees(guard.min_crank_rod_margin - first.worst)
    detail = (
        f"margin below {math.degrees(guard.min_crank_rod_margin):.3g} deg on s in [{first.s_start:.6g},"
        f" {first.s_end:.6g}], smallest {worst:.3g} deg at s = {first.worst_s:.6g}"
    )
    return InfeasiblePoint(first.s_start, pos, rpy, first.leg, InfeasibleReason.CRANK_ROD_SINGULARITY, detail)


def _pose(path, s: float) -> tuple[np.ndarray, np.ndarray]:
    sample = path.evaluate(np.array([s]))
    return np.array(sample.position[0], dtype=float), np.array(sample.orientation[0], dtype=float)
