"""The toppra grid of a joint path: graded by the exact drive derivatives, waypoints on it.

A step h keeps every drive's turn |q'| h within GRID_STEP_RAD and its bend
|q''| h^2 within GRID_BEND_RAD, so the grid is dense where the drive angles
change fast (a path repaired onto the workspace boundary) and even in drive
turn elsewhere; the waypoints of a waypoint path are grid points, and no
interval is much shorter than the step there (toppra's LP solver fails on
tiny intervals). Also the feasibility test of sampled joint paths that the
planner and the grid share. No toppra here: the joint path is any object with
``platform``, ``task_path`` and ``evaluate(s)`` (:class:`rss_plan.planning.timing.optimal.JointPath`).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import RSSPlanError
from ...kinematics.core import LegStatus, ik
from ...paths import PathSample
from ...platform.geometry import Platform
from .result import InfeasiblePoint, InfeasibleReason

__all__ = [
    "GRID_STEP_RAD",
    "GRID_BEND_RAD",
    "MIN_GRIDPOINTS",
    "MAX_GRIDPOINTS",
    "WAYPOINT_MERGE",
    "InfeasibleJointPathError",
    "first_infeasible",
    "require_feasible",
    "default_gridpoints",
]

#: Largest change of a drive angle between toppra grid points [rad]; sets the grid.
GRID_STEP_RAD = 1.0e-3
# : Largest bend |q''| h^2 of a drive angle over a grid step h [rad]; refines the grid where drive rates
# change fast.
GRID_BEND_RAD = 1.0e-6
MIN_GRIDPOINTS = 200
MAX_GRIDPOINTS = 20000
#: A uniform grid point closer than this many steps to a waypoint is replaced by the waypoint.
WAYPOINT_MERGE = 0.5


class InfeasibleJointPathError(RSSPlanError, ValueError):
    """A joint path given to :func:`default_gridpoints` with a point the platform cannot reach.

    (:func:`rss_plan.planning.timing.optimal.plan_trajectory` returns such a path as
    an ``INFEASIBLE`` result instead.)

    Attributes
    ----------
    point : InfeasiblePoint
    """

    def __init__(self, point: InfeasiblePoint):
        self.point = point
        super().__init__(point.describe())


def first_infeasible(platform: Platform, sample: PathSample, theta: np.ndarray) -> InfeasiblePoint | None:
    """The first sample whose drive angles are not finite or leave the drive range, or None.

    Parameters
    ----------
    platform : Platform
    sample : PathSample
        The task path at n values of s.
    theta : ndarray, shape (n, 6)
        Drive angles there [rad] (NaN where a leg does not close).

    Returns
    -------
    InfeasiblePoint or None

    Examples
    --------
    >>> from rss_plan.paths import LinePath
    >>> line = LinePath([0, 0, 240], [0, 0, 300])
    >>> smp = line.evaluate(np.array([0.0, 1.0]))
    >>> first_infeasible(Platform.paper(), smp, ik(Platform.paper(), smp.position).theta).reason.value
    'rod_too_short'
    """
    lo, hi = platform.drive_limits[:, 0], platform.drive_limits[:, 1]
    bad = ~np.isfinite(theta).all(axis=1) | (theta < lo).any(axis=1) | (theta > hi).any(axis=1)
    if not bad.any():
        return None
    j = int(np.argmax(bad))
    result = ik(platform, sample.position[j], sample.orientation[j])
    legs = np.flatnonzero(result.status != LegStatus.OK)
    leg = int(legs[0]) if legs.size else int(np.argmax(~np.isfinite(theta[j])))
    reason = InfeasibleReason.from_leg_status(LegStatus(int(result.status[leg])))
    position, orientation = (
        np.array(sample.position[j], dtype=float),
        np.array(sample.orientation[j], dtype=float),
    )
    return InfeasiblePoint(float(sample.s[j]), position, orientation, leg + 1, reason)


def require_feasible(platform: Platform, sample: PathSample, theta: np.ndarray) -> None:
    """Raise :class:`InfeasibleJointPathError` at the :func:`first_infeasible` sample, if any."""
    point = first_infeasible(platform, sample, theta)
    if point is not None:
        raise InfeasibleJointPathError(point)


def _grid_density(dtheta: np.ndarray, ddtheta: np.ndarray) -> np.ndarray:
    """Grid points per unit s wanted at each point: ``max_j max(|q_j'| / GRID_STEP_RAD, sqrt(|q_j''| /
    GRID_BEND_RAD))``.

    Parameters
    ----------
    dtheta, ddtheta : ndarray, shape (n, 6)
        Drive rates [rad per unit s] and their s-derivatives [rad per unit s^2].

    Returns
    -------
    ndarray, shape (n,)
        [1 per unit s].
    """
    turn = np.abs(dtheta).max(axis=1) / GRID_STEP_RAD
    bend = np.sqrt(np.abs(ddtheta).max(axis=1) / GRID_BEND_RAD)
    return np.maximum(turn, bend)


def _place(probe: np.ndarray, density: np.ndarray) -> np.ndarray:
    """Grid points at equal steps of the integral of the density over the probe points (its trapezoid
    rule)."""
    span = float(probe[-1] - probe[0])
    mean = float((0.5 * (density[1:] + density[:-1]) * np.diff(probe)).sum()) / span
    # a floor of a tenth of the mean: no interval more than about ten times the average
    density = density + 0.1 * mean if math.isfinite(mean) and mean > 0 else np.ones_like(density)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(probe))])
    n = int(np.clip(math.ceil(cum[-1] - 1e-9), MIN_GRIDPOINTS, MAX_GRIDPOINTS))
    grid = np.interp(np.linspace(0.0, cum[-1], n + 1), cum, probe)
    grid[0], grid[-1] = probe[0], probe[-1]
    return grid


def default_gridpoints(joint_path) -> np.ndarray:
    """toppra grid, adapted to the path: per step, no drive turns more than GRID_STEP_RAD and no drive rate
    bends more than GRID_BEND_RAD.

    The points are spaced by the density :func:`_grid_density` of the exact
    drive derivatives: a step ``h`` keeps ``|q'| h <= GRID_STEP_RAD`` and
    ``|q''| h^2 <= GRID_BEND_RAD`` for every drive (plus a floor of a tenth
    of the mean density), so the grid is dense where the drive angles turn
    or their rates change fast (near the workspace boundary) and uniform in
    turn elsewhere. The density is taken on probe points (at least four per
    waypoint interval); where a step of the grid still spans more than about
    two units of the density, the probe is refined with the grid and the
    points placed again (twice at most). About MIN_GRIDPOINTS to
    MAX_GRIDPOINTS points, the waypoints included.

    Waypoint parameters (where the third s-derivative of a spline jumps) are
    always grid points, exactly; a point closer than ``WAYPOINT_MERGE`` (half
    the step there) to a waypoint is dropped for it, so no interval is
    shorter than half its neighbours' step (toppra fails on tiny intervals).

    Parameters
    ----------
    joint_path : JointPath

    Returns
    -------
    ndarray, shape (N + 1,)
        Increasing, from ``s_start`` to ``s_end``.

    Raises
    ------
    InfeasibleJointPathError
        A probe point of the path is infeasible (its :attr:`~InfeasibleJointPathError.point`
        names s, the pose, the leg and the reason).

    Examples
    --------
    >>> from rss_plan.paths import HelixPath
    >>> from rss_plan.planning.timing.optimal import JointPath
    >>> grid = default_gridpoints(JointPath(Platform.paper(), HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0)))
    >>> bool(grid[0] == 1.0 and grid[-1] == 20.0 and len(grid) >= 200 and (np.diff(grid) > 0).all())
    True
    """
    path = joint_path.task_path
    waypoints = 0 if path.waypoint_s is None else len(path.waypoint_s)
    probe = np.linspace(path.s_start, path.s_end, max(1025, 4 * waypoints + 1))
    sample, theta, dtheta, ddtheta = joint_path.evaluate(probe)
    require_feasible(joint_path.platform, sample, theta)
    density = _grid_density(dtheta, ddtheta)
    for attempt in range(3):
        grid = _place(probe, density)
        if attempt == 2 or len(grid) >= MAX_GRIDPOINTS + 1:
            break
        sample, theta, dtheta, ddtheta = joint_path.evaluate(grid)
        require_feasible(joint_path.platform, sample, theta)
        on_grid = _grid_density(dtheta, ddtheta)
        if (
            float(np.max(0.5 * (on_grid[1:] + on_grid[:-1]) * np.diff(grid))) <= 2.0
            or not np.isfinite(on_grid).all()
        ):
            break
        # a feature the probe missed: take the grid points into the probe and place again
        probe, at = np.unique(np.concatenate([probe, grid]), return_index=True)
        density = np.concatenate([density, on_grid])[at]
    if path.waypoint_s is not None:
        grid = _merge_waypoints(grid, np.asarray(path.waypoint_s, dtype=float))
    return grid


def _merge_waypoints(grid: np.ndarray, waypoint_s: np.ndarray) -> np.ndarray:
    """The grid with the waypoints in it, exactly, and no interval much shorter than the step there.

    A grid point closer to a waypoint than ``WAYPOINT_MERGE`` times the grid
    interval that holds the waypoint gives its place to the waypoint (tiny
    intervals make toppra's controllable sets fail, FailUncontrollable); the
    ends stay. Waypoints within 1e-9 of the range of an end or of each other
    count once.
    """
    s0, s1 = float(grid[0]), float(grid[-1])
    slack = 1e-9 * (s1 - s0)
    w = np.unique(waypoint_s[(waypoint_s > s0 + slack) & (waypoint_s < s1 - slack)])
    if w.size == 0:
        return grid
    w = w[np.concatenate([[True], np.diff(w) > slack])]
    step = np.diff(grid)[
        np.clip(np.searchsorted(grid, w, side="right") - 1, 0, len(grid) - 2)
    ]  # interval holding each waypoint
    at = np.searchsorted(w, grid)
    below, above = np.maximum(at - 1, 0), np.minimum(at, len(w) - 1)
    keep = (np.abs(grid - w[below]) >= WAYPOINT_MERGE * step[below]) & (
        np.abs(w[above] - grid) >= WAYPOINT_MERGE * step[above]
    )
    keep[[0, -1]] = True
    return np.union1d(grid[keep], w)
