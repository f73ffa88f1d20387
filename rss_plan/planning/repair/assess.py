"""How near a z-only repair is to the exact answer: the projection onto the zone's upper bound, and what its
spline needs.

A waypoint above the zone, repaired by moving z only, cannot stay above the
largest feasible z at its x, y and orientation (its projection onto the
zone's upper bound). The waypoint path through the projected waypoints may
still leave the zone between them; :func:`interval_drop` measures, for one
interval, the z drop of its two end waypoints that makes that interval
feasible. A repair is near the exact answer when no waypoint sits much
further below its projection than the worst such drop.
"""

from __future__ import annotations

import numpy as np

from ...analysis.feasibility import check_path
from ...kinematics.core import ik
from ...platform.geometry import Platform

__all__ = ["upper_bound_z", "projection_z", "interval_drop"]


def upper_bound_z(
    platform: Platform, positions, orientation=None, *, tolerance: float = 1e-6, reach: float = 400.0
) -> np.ndarray:
    """The largest feasible z above each (x, y) at its orientation [mm], by bisection on :func:`rss_plan.ik`
    feasibility.

    Parameters
    ----------
    platform : Platform
    positions : array_like, shape (m, 3)
        Only x and y are used [mm].
    orientation : array_like, shape (m, 3), optional
        Roll, pitch, yaw [rad]; default zero.
    tolerance : float
        Bisection to this width [mm].
    reach : float
        Upper end of the bracket [mm] (infeasible for every rotary platform of sane size).

    Returns
    -------
    ndarray, shape (m,)
        The feasible end of the final bracket (feasible, within ``tolerance``
        of the bound) [mm]; NaN where the lower end (the middle of the feasible
        z range above the base centre, clipped) is already infeasible.

    Examples
    --------
    >>> round(float(upper_bound_z(Platform.paper(), [[0.0, 0.0, 0.0]])[0]), 3)  # on the axis
    288.383
    """
    pos = np.atleast_2d(np.asarray(positions, dtype=float))
    rpy = np.zeros_like(pos) if orientation is None else np.atleast_2d(np.asarray(orientation, dtype=float))
    z = np.linspace(0.0, reach, 4001)
    axis = ik(platform, np.column_stack([0 * z, 0 * z, z])).feasible
    middle = 0.5 * (z[axis].min() + z[axis].max()) if axis.any() else platform.home_position[2]
    lo, hi = np.full(len(pos), middle), np.full(len(pos), reach)
    start = ik(platform, np.column_stack([pos[:, :2], lo]), rpy).feasible
    while np.any(hi - lo > tolerance):
        mid = 0.5 * (lo + hi)
        ok = ik(platform, np.column_stack([pos[:, :2], mid]), rpy).feasible
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    return np.where(start, lo, np.nan)


def projection_z(platform: Platform, positions, orientation=None, *, tolerance: float = 1e-6) -> np.ndarray:
    """Each waypoint's z, or its :func:`upper_bound_z` where it is above it [mm], shape (m,).

    Examples
    --------
    >>> projection_z(Platform.paper(), [[0.0, 0.0, 250.0], [0.0, 0.0, 300.0]]).round(3).tolist()
    [250.0, 288.383]
    """
    pos = np.atleast_2d(np.asarray(positions, dtype=float))
    return np.minimum(pos[:, 2], upper_bound_z(platform, pos, orientation, tolerance=tolerance))


class _Interval:
    """One interval [j, j + 1] of a waypoint path, as a task path for
    :func:`rss_plan.analysis.feasibility.check_path`."""

    finite_poses = True  # a waypoint path's piece

    def __init__(self, path, j: int):
        self.path, self.s_start, self.s_end, self.waypoint_s = path, float(j), float(j + 1), None

    def poses(self, s):
        return self.path.poses(s)

    def evaluate(self, s):
        return self.path.evaluate(s)


def interval_drop(platform: Platform, positions, orientation, j: int, *, resolution: float = 1e-3,
                  tolerance: float = 1e-6, most: float = 10.0) -> float:  # fmt: skip
    """The z drop of waypoints j and j + 1 (together, the rest kept) that makes interval [j, j + 1] feasible
    [mm].

    The interval of the waypoint path (:class:`rss_plan.paths.WaypointPath`)
    is checked with :func:`rss_plan.analysis.feasibility.check_path` at
    ``resolution``; the drop is found by bisection to ``tolerance``.

    Parameters
    ----------
    platform : Platform
    positions : array_like, shape (m, 3)
        Waypoints [mm].
    orientation : array_like, shape (m, 3) or None
        Roll, pitch, yaw [rad].
    j : int
        First waypoint of the interval, 0 <= j < m - 1.
    resolution, tolerance, most : float
        Check resolution (in s), bisection width [mm] and the largest drop tried [mm].

    Returns
    -------
    float
        0 when the interval is feasible as it is; inf when a drop of ``most`` does not do.

    Examples
    --------
    >>> z = [270.0, 288.0, 288.3, 280.0]
    >>> pos = np.column_stack([0 * np.array(z), 0 * np.array(z), z])
    >>> round(interval_drop(Platform.paper(), pos, None, 1), 3)
    1.52
    """
    from ...paths import WaypointPath

    pos = np.array(positions, dtype=float)
    rpy = None if orientation is None else np.asarray(orientation, dtype=float)
    if not 0 <= j < len(pos) - 1:
        raise ValueError(f"interval {j} is not one of the path's 0 .. {len(pos) - 2}")

    def feasible(drop: float) -> bool:
        moved = pos.copy()
        moved[[j, j + 1], 2] -= drop
        return check_path(platform, _Interval(WaypointPath(moved, rpy), j), resolution=resolution).feasible

    if feasible(0.0):
        return 0.0
    if not feasible(most):
        return float("inf")
    lo, hi = 0.0, most
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi
