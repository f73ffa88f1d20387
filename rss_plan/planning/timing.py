"""Offline trajectories: task path -> exact joint path -> time-optimal timing (toppra).

The pipeline:

1. the task path p(s) (:mod:`rss_plan.paths`) gives poses and their exact
   s-derivatives;
2. the joint path q(s) = IK(p(s)) with its exact first and second
   s-derivatives (:func:`rss_plan.kinematics.drive_derivatives`) is handed to
   toppra as a geometric path of its own (:class:`JointPath`), so the timed
   trajectory stays on the Cartesian path: there is no spline through a few
   IK samples in between;
3. toppra (TOPP-RA) finds the fastest path velocity s'(s) under the drive
   velocity and acceleration limits (and optionally a speed limit of the
   platform centre), on a grid fine enough that the duration is within 0.3 %
   of the optimum. The grid is graded (:func:`default_gridpoints`): a step h
   keeps every drive's turn |q'| h within 1e-3 rad and its bend |q''| h^2
   within 1e-6 rad, from the exact derivatives, so it is dense where the
   drive angles change fast (a path repaired onto the workspace boundary)
   and even in drive turn elsewhere (0.01 % to 0.04 % over the optimum on
   the shipped problems, 0.03 % on a repaired 100-point helix and 0.2 % on
   a repaired 1000-point one that a uniform grid of 20001 points left 2 %
   over). The timing between grid points is the constant path
   acceleration of toppra's ``ParametrizeConstAccel``. The waypoints of a
   waypoint path are grid points, exactly, and no interval is shorter than
   half the step there; toppra works in a parameter scaled so that the
   busiest drive turns about one radian per unit (:class:`_ScaledJointPath`):
   both keep its LP solver well conditioned (tiny intervals, or s in
   waypoint counts, made it fail with FailUncontrollable);
4. the timing is sampled at the problem's rate. Time is stretched uniformly,
   by the least factor that makes the duration a whole number of sample
   periods and keeps every sample within the limits (this removes the small
   excess toppra's discretisation allows between grid points).

Jerk: toppra's path acceleration jumps at grid points. With
``jerk_limited=True`` the timing s(t) is smoothed by a moving average over a
window of ``2 a_max / j_max`` (its path acceleration then changes at a
bounded rate) and stretched uniformly until the drive jerk, taken from the
differences of the sampled accelerations, is within the limit too. The
trajectory stays on the task path; the result reports the extra duration
and the largest deviation from the path.

This is the only module of rss_plan that imports toppra.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
from toppra.interpolator import AbstractGeometricPath

from ..errors import RSSPlanError, SolverError
from ..geometry import N_LEGS, MotionLimits, Platform
from ..kinematics import LegStatus, drive_derivatives, fk, ik
from ..paths import PathSample, TaskPath

__all__ = [
    "JointPath",
    "TrajectoryStatus",
    "TrajectoryResult",
    "InfeasiblePathError",
    "plan_trajectory",
    "plan_problem",
    "default_gridpoints",
]

logger = logging.getLogger(__name__)

#: Largest change of a drive angle between toppra grid points [rad]; sets the grid.
GRID_STEP_RAD = 1.0e-3
#: Largest bend |q''| h^2 of a drive angle over a grid step h [rad]; refines the grid where drive rates change fast.
GRID_BEND_RAD = 1.0e-6
MIN_GRIDPOINTS = 200
MAX_GRIDPOINTS = 20000
#: A uniform grid point closer than this many steps to a waypoint is replaced by the waypoint.
WAYPOINT_MERGE = 0.5
_RATIO_SLACK = 1e-9  # relative slack of the final check against the limits


class InfeasiblePathError(RSSPlanError, ValueError):
    """A point of the task path that the platform cannot reach within its drive range.

    Attributes
    ----------
    s : float
        Path parameter of the first such point.
    position : ndarray, shape (3,)
        [mm].
    orientation : ndarray, shape (3,)
        Roll, pitch, yaw [rad].
    leg : int
        The first leg at fault, 1..6.
    reason : str
        Why (a :class:`rss_plan.kinematics.LegStatus` reason).
    """

    def __init__(self, s: float, position, orientation, leg: int, reason: str):
        self.s = float(s)
        self.position = np.array(position, dtype=float)
        self.orientation = np.array(orientation, dtype=float)
        self.leg = int(leg)
        self.reason = reason
        pose = ", ".join(f"{v:.4f}" for v in self.position)
        rpy = ", ".join(f"{math.degrees(v):.3f}" for v in self.orientation)
        super().__init__(
            f"path infeasible at s = {self.s:.6g}: pose x, y, z = ({pose}) mm, roll, pitch, yaw = ({rpy}) deg: leg {self.leg}: {reason}"
        )


class JointPath(AbstractGeometricPath):
    """The drive angles along a task path, q(s) = IK(p(s)), for toppra.

    ``path(s, order)`` is the drive angles (order 0) or their exact first or
    second s-derivative (orders 1, 2), from the closure equations through
    :func:`rss_plan.kinematics.drive_derivatives`.

    Parameters
    ----------
    platform : Platform
    path : TaskPath

    Examples
    --------
    >>> from rss_plan.paths import HelixPath
    >>> q = JointPath(Platform.paper(), HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0))
    >>> q(np.array([1.0, 2.0]), 1).shape, q.dof
    ((2, 6), 6)
    """

    def __init__(self, platform: Platform, path: TaskPath):
        self.platform = platform
        self.task_path = path
        self._key = None
        self._cache = None

    def evaluate(self, s) -> tuple[PathSample, np.ndarray, np.ndarray, np.ndarray]:
        """Task-path sample and drive angles with their s-derivatives at s.

        Parameters
        ----------
        s : array_like, shape (n,)

        Returns
        -------
        sample : PathSample
        theta, dtheta, ddtheta : ndarray, shape (n, 6)
            [rad], [rad per unit s], [rad per unit s^2]; NaN where a leg does not close.
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        key = s.tobytes()
        if key != self._key:
            sample = self.task_path.evaluate(s)
            with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # non-finite values are checked by the planner
                theta, dtheta, ddtheta = drive_derivatives(
                    self.platform, sample.position, sample.orientation, sample.d_position, sample.omega, sample.dd_position, sample.d_omega
                )
            self._cache = (sample, theta, dtheta, ddtheta)
            self._key = key
        return self._cache

    def __call__(self, path_positions, order: int = 0) -> np.ndarray:
        if order not in (0, 1, 2):
            raise ValueError(f"JointPath has derivatives of order 0, 1 and 2, got {order}")
        scalar = np.ndim(path_positions) == 0
        out = self.evaluate(path_positions)[1 + order]
        return out[0] if scalar else out

    @property
    def dof(self) -> int:
        return N_LEGS

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([self.task_path.s_start, self.task_path.s_end])

    @property
    def waypoints(self):
        s = self.task_path.waypoint_s
        return None if s is None else (s, self(s))


class _ScaledJointPath(AbstractGeometricPath):
    """The joint path in the parameter toppra works in: ``sigma = (s - s_start) / scale``.

    ``scale`` is chosen (:func:`_toppra_scale`) so that the busiest drive
    turns about one radian per unit of sigma: toppra's squared path velocity
    x = sigma'^2 is then of the order of the squared drive velocity limits
    wherever the path moves, whatever the units of s. With s in raw units
    (a waypoint path's s counts waypoints) x reaches 1e4 and more, and
    toppra's LP solver (seidel, absolute tolerances) loses the controllable
    sets on some grids (FailUncontrollable).
    """

    def __init__(self, joint_path: JointPath, scale: float):
        self.joint_path = joint_path
        self.s_start = float(joint_path.path_interval[0])
        self.scale = float(scale)

    def s(self, sigma) -> np.ndarray:
        """The path parameter s at toppra's sigma."""
        return self.s_start + np.asarray(sigma, dtype=float) * self.scale

    def __call__(self, path_positions, order: int = 0) -> np.ndarray:
        return self.joint_path(self.s(path_positions), order) * self.scale**order

    @property
    def dof(self) -> int:
        return N_LEGS

    @property
    def path_interval(self) -> np.ndarray:
        return (self.joint_path.path_interval - self.s_start) / self.scale

    @property
    def waypoints(self):
        return None


def _toppra_scale(joint_path: JointPath, grid: np.ndarray) -> float:
    """ds per unit of toppra's sigma: the range of s over the busiest drive's total turn [rad] (trapezoid rule on the grid)."""
    dtheta = joint_path.evaluate(grid)[2]
    turn = float((0.5 * (np.abs(dtheta[1:]) + np.abs(dtheta[:-1])) * np.diff(grid)[:, None]).sum(axis=0).max())
    span = float(grid[-1] - grid[0])
    return span / turn if math.isfinite(turn) and turn > 1e-9 * span else 1.0


class _CentreSpeedConstraint(toppra.constraint.LinearConstraint):
    """|dO/dt| = |dO/ds| s' <= v_max: a bound on x = sigma'^2 at each grid point (s = s_start + scale sigma)."""

    def __init__(self, max_speed: float):
        super().__init__()
        self.max_speed = max_speed
        self.dof = N_LEGS
        self._format_string = f"    Platform centre speed limit: {max_speed} mm/s\n"

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        speed = np.linalg.norm(path.joint_path.evaluate(path.s(gridpoints))[0].d_position, axis=1) * path.scale  # per unit sigma
        upper = np.full_like(speed, np.inf)  # no bound where the centre stands still (pure rotation)
        moving = speed > 1e-12
        upper[moving] = (self.max_speed / speed[moving]) ** 2
        xbound = np.column_stack([np.zeros_like(upper), upper])
        return None, None, None, None, None, None, xbound


class TrajectoryStatus(enum.Enum):
    """How a trajectory was timed."""

    TIME_OPTIMAL = "time-optimal"  # toppra's timing: velocity and acceleration limits
    JERK_LIMITED = "jerk-limited"  # smoothed toppra timing: velocity, acceleration and jerk limits


@dataclass(frozen=True, eq=False)
class TrajectoryResult:
    """A timed trajectory along a task path, sampled at a fixed rate.

    Attributes
    ----------
    status : TrajectoryStatus
    message : str
        One line on what was done.
    t : ndarray, shape (n,)
        Sample times [s], from 0 at the rate; the last is the end time.
    s, s_dot : ndarray, shape (n,)
        Path parameter and its rate [1/s].
    position : ndarray, shape (n, 3)
        Platform centre on the task path [mm].
    orientation : ndarray, shape (n, 3)
        Roll, pitch, yaw [rad].
    theta, omega, alpha : ndarray, shape (n, 6)
        Drive angles [rad], rates [rad/s] and accelerations [rad/s^2] (exact,
        from the joint path's s-derivatives and the timing).
    limits : MotionLimits
        The limits planned for.
    speed : ndarray, shape (n,)
        Platform-centre speed [mm/s] (exact path tangent times s_dot).
    max_speed : float
        Platform-centre speed limit [mm/s] (``inf`` for none).
    rate_hz : float
        Sample rate [Hz].
    optimal_duration : float
        toppra's time-optimal duration for the velocity and acceleration
        limits, before any stretch [s].
    time_scale : float
        Uniform stretch applied to the timing (>= 1).
    max_path_deviation_mm : float
        Largest distance between the pose the drive angles give (forward
        kinematics) and the task-path point of the same sample [mm].
    gridpoints : int
        toppra grid points.
    """

    status: TrajectoryStatus
    message: str
    t: np.ndarray
    s: np.ndarray
    s_dot: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    speed: np.ndarray
    limits: MotionLimits
    max_speed: float
    rate_hz: float
    optimal_duration: float
    time_scale: float
    max_path_deviation_mm: float
    gridpoints: int

    def __post_init__(self) -> None:
        for name in ("t", "s", "s_dot", "position", "orientation", "theta", "omega", "alpha", "speed"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def duration(self) -> float:
        """End time [s]."""
        return float(self.t[-1])

    @property
    def extra_duration(self) -> float:
        """``duration - optimal_duration`` [s]: the cost of sampling, the jerk limit and the stretch."""
        return self.duration - self.optimal_duration

    @property
    def samples(self) -> int:
        return len(self.t)

    @property
    def jerk(self) -> np.ndarray:
        """Drive jerk from the differences of the sampled accelerations [rad/s^3], shape (n - 1, 6)."""
        return np.diff(self.alpha, axis=0) * self.rate_hz

    @property
    def max_velocity_ratio(self) -> float:
        """Largest |omega| / limit over the samples."""
        return float(np.max(np.abs(self.omega) / self.limits.velocity))

    @property
    def max_acceleration_ratio(self) -> float:
        """Largest |alpha| / limit over the samples."""
        return float(np.max(np.abs(self.alpha) / self.limits.acceleration))

    @property
    def max_jerk_ratio(self) -> float:
        """Largest |jerk| / limit over the sample differences (0 where the jerk limit is inf)."""
        if len(self.t) < 2:
            return 0.0
        return float(np.max(np.abs(self.jerk) / self.limits.jerk))


    @property
    def feasible(self) -> bool:
        """Every sample within the velocity and acceleration limits (and jerk, when jerk-limited)."""
        ok = self.max_velocity_ratio <= 1 + 1e-6 and self.max_acceleration_ratio <= 1 + 1e-6
        if self.status is TrajectoryStatus.JERK_LIMITED:
            ok = ok and self.max_jerk_ratio <= 1 + 1e-6
        return bool(ok)

    def summary(self) -> dict:
        """The figures of a trajectory as plain values (the ``--json`` of ``rss-plan plan``)."""
        out = {
            "status": self.status.value,
            "feasible": self.feasible,
            "duration_s": self.duration,
            "optimal_duration_s": self.optimal_duration,
            "extra_duration_s": self.extra_duration,
            "samples": self.samples,
            "rate_hz": self.rate_hz,
            "max_velocity_ratio": self.max_velocity_ratio,
            "max_acceleration_ratio": self.max_acceleration_ratio,
            "max_jerk_ratio": self.max_jerk_ratio,
            "max_path_deviation_mm": self.max_path_deviation_mm,
            "peak_speed_mm_s": float(self.speed.max()),
            "time_scale": self.time_scale,
            "gridpoints": self.gridpoints,
            "message": self.message,
        }
        if math.isfinite(self.max_speed):
            out["max_speed_mm_s"] = self.max_speed
        return out


# ---------------------------------------------------------------------------
# timing: piecewise-constant path acceleration (toppra's ParametrizeConstAccel)
# ---------------------------------------------------------------------------
class _ConstAccelTiming:
    """s(t) with constant path acceleration between grid points (toppra's ParametrizeConstAccel)."""

    def __init__(self, grid: np.ndarray, sd: np.ndarray):
        self.grid = grid
        self.sd = sd
        ds = np.diff(grid)
        dt = 2 * ds / (sd[:-1] + sd[1:])
        self.knots = np.concatenate([[0.0], np.cumsum(dt)])
        self.u = (sd[1:] ** 2 - sd[:-1] ** 2) / (2 * ds)
        # running integral of s(t) at the knots, for the moving average
        seg = grid[:-1] * dt + sd[:-1] * dt**2 / 2 + self.u * dt**3 / 6
        self.integral = np.concatenate([[0.0], np.cumsum(seg)])

    @property
    def duration(self) -> float:
        return float(self.knots[-1])

    def __call__(self, t: np.ndarray):
        """s, s', s'' at times t (held at the ends outside [0, T])."""
        k = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, len(self.u) - 1)
        d = np.clip(t, 0.0, self.duration) - self.knots[k]
        u = self.u[k]
        end = t >= self.duration  # exactly at the end of the path, at rest
        s = np.where(end, self.grid[-1], self.grid[k] + self.sd[k] * d + u * d * d / 2)
        sd = np.where(end, self.sd[-1], self.sd[k] + u * d)
        inside = (t >= 0) & (t <= self.duration)
        return np.clip(s, self.grid[0], self.grid[-1]), np.where(inside, sd, 0.0), np.where(inside, u, 0.0)

    def integral_at(self, t: np.ndarray) -> np.ndarray:
        """Integral of s from 0 to t, s held at its end values outside [0, T]."""
        k = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, len(self.u) - 1)
        d = np.clip(t, 0.0, self.duration) - self.knots[k]
        inner = self.integral[k] + self.grid[k] * d + self.sd[k] * d**2 / 2 + self.u[k] * d**3 / 6
        before = self.grid[0] * np.minimum(t, 0.0)
        after = self.grid[-1] * np.maximum(t - self.duration, 0.0)
        return inner + before + after


class _SmoothedTiming:
    """Moving average of a timing over a window w: its path acceleration changes at a bounded rate."""

    def __init__(self, base: _ConstAccelTiming, window: float):
        self.base = base
        self.window = window

    @property
    def duration(self) -> float:
        return self.base.duration + self.window

    def __call__(self, t: np.ndarray):
        w = self.window
        hi, lo = t, t - w  # window [t - w, t] of the base timing; the average starts at rest at t = 0
        s = (self.base.integral_at(hi) - self.base.integral_at(lo)) / w
        s_hi, sd_hi, _ = self.base(hi)
        s_lo, sd_lo, _ = self.base(lo)
        return np.clip(s, self.base.grid[0], self.base.grid[-1]), (s_hi - s_lo) / w, (sd_hi - sd_lo) / w


# ---------------------------------------------------------------------------
# the planner
# ---------------------------------------------------------------------------
def _check_feasible(platform: Platform, sample: PathSample, theta: np.ndarray) -> None:
    lo, hi = platform.drive_limits[:, 0], platform.drive_limits[:, 1]
    bad = ~np.isfinite(theta).all(axis=1) | (theta < lo).any(axis=1) | (theta > hi).any(axis=1)
    if not bad.any():
        return
    j = int(np.argmax(bad))
    result = ik(platform, sample.position[j], sample.orientation[j])
    legs = np.flatnonzero(result.status != LegStatus.OK)
    leg = int(legs[0]) if legs.size else int(np.argmax(~np.isfinite(theta[j])))
    raise InfeasiblePathError(sample.s[j], sample.position[j], sample.orientation[j], leg + 1, LegStatus(int(result.status[leg])).reason)


def _grid_density(dtheta: np.ndarray, ddtheta: np.ndarray) -> np.ndarray:
    """Grid points per unit s wanted at each point: ``max_j max(|q_j'| / GRID_STEP_RAD, sqrt(|q_j''| / GRID_BEND_RAD))``.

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
    """Grid points at equal steps of the integral of the density over the probe points (its trapezoid rule)."""
    span = float(probe[-1] - probe[0])
    mean = float((0.5 * (density[1:] + density[:-1]) * np.diff(probe)).sum()) / span
    # a floor of a tenth of the mean: no interval more than about ten times the average
    density = density + 0.1 * mean if math.isfinite(mean) and mean > 0 else np.ones_like(density)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(probe))])
    n = int(np.clip(math.ceil(cum[-1] - 1e-9), MIN_GRIDPOINTS, MAX_GRIDPOINTS))
    grid = np.interp(np.linspace(0.0, cum[-1], n + 1), cum, probe)
    grid[0], grid[-1] = probe[0], probe[-1]
    return grid


def default_gridpoints(joint_path: JointPath) -> np.ndarray:
    """toppra grid, adapted to the path: per step, no drive turns more than GRID_STEP_RAD and no drive rate bends more than GRID_BEND_RAD.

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
    InfeasiblePathError
        A probe point of the path is infeasible.

    Examples
    --------
    >>> from rss_plan.paths import HelixPath
    >>> grid = default_gridpoints(JointPath(Platform.paper(), HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0)))
    >>> bool(grid[0] == 1.0 and grid[-1] == 20.0 and len(grid) >= 200 and (np.diff(grid) > 0).all())
    True
    """
    path = joint_path.task_path
    waypoints = 0 if path.waypoint_s is None else len(path.waypoint_s)
    probe = np.linspace(path.s_start, path.s_end, max(1025, 4 * waypoints + 1))
    sample, theta, dtheta, ddtheta = joint_path.evaluate(probe)
    _check_feasible(joint_path.platform, sample, theta)
    density = _grid_density(dtheta, ddtheta)
    for attempt in range(3):
        grid = _place(probe, density)
        if attempt == 2 or len(grid) >= MAX_GRIDPOINTS + 1:
            break
        sample, theta, dtheta, ddtheta = joint_path.evaluate(grid)
        _check_feasible(joint_path.platform, sample, theta)
        on_grid = _grid_density(dtheta, ddtheta)
        if float(np.max(0.5 * (on_grid[1:] + on_grid[:-1]) * np.diff(grid))) <= 2.0 or not np.isfinite(on_grid).all():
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
    step = np.diff(grid)[np.clip(np.searchsorted(grid, w, side="right") - 1, 0, len(grid) - 2)]  # interval holding each waypoint
    at = np.searchsorted(w, grid)
    below, above = np.maximum(at - 1, 0), np.minimum(at, len(w) - 1)
    keep = (np.abs(grid - w[below]) >= WAYPOINT_MERGE * step[below]) & (np.abs(w[above] - grid) >= WAYPOINT_MERGE * step[above])
    keep[[0, -1]] = True
    return np.union1d(grid[keep], w)


_RETURN_CODES = {
    "FailUncontrollable": "no velocity profile satisfies the limits along the path (toppra: not controllable); "
    "the path may pass too near a singularity, or a limit is too tight",
    "ErrShortPath": "the path is too short for toppra",
    "ErrForwardPassFail": "toppra's forward pass failed (numerical error)",
    "ErrUnknown": "toppra failed for an unknown reason",
}


def _toppra_velocities(joint_path: JointPath, grid: np.ndarray, limits: MotionLimits, max_speed: float) -> np.ndarray:
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.column_stack([-limits.velocity, limits.velocity])),
        toppra.constraint.JointAccelerationConstraint(
            np.column_stack([-limits.acceleration, limits.acceleration]),
            discretization_scheme=toppra.constraint.DiscretizationType.Interpolation,
        ),
    ]
    if math.isfinite(max_speed):
        constraints.append(_CentreSpeedConstraint(max_speed))
    scale = _toppra_scale(joint_path, grid)
    scaled = _ScaledJointPath(joint_path, scale)
    try:
        sigma = (grid - grid[0]) / scale
        algorithm = toppra.algorithm.TOPPRA(constraints, scaled, gridpoints=sigma, parametrizer="ParametrizeConstAccel")
        algorithm.compute_parameterization(0.0, 0.0)
        sd = algorithm.problem_data.sd_vec
    except (ValueError, RuntimeError, ArithmeticError) as exc:
        raise SolverError(f"toppra failed on {len(grid)} grid points: {type(exc).__name__}: {exc}") from exc
    code = algorithm.problem_data.return_code
    if code.name != "Ok" or sd is None or not np.isfinite(sd).all():
        reason = _RETURN_CODES.get(code.name, f"toppra returned {code.name}")
        raise SolverError(f"time parameterisation failed ({code.name}): {reason}")
    sd = np.maximum(np.asarray(sd, dtype=float), 0.0) * scale  # ds/dt = scale dsigma/dt
    sd[0] = sd[-1] = 0.0  # at rest at both ends, as asked of toppra
    if not (sd[1:-1] > 0).all():
        k = int(np.argmax(sd[1:-1] <= 0)) + 1
        raise SolverError(f"time parameterisation failed: the path velocity is zero at s = {grid[k]:.6g} (a singularity?)")
    return sd


def _sample(joint_path: JointPath, timing, scale: float, rate_hz: float):
    """Sample the stretched timing t -> timing(t / scale) at the rate, with the last sample at the end."""
    n = max(1, math.ceil(timing.duration * scale * rate_hz - 1e-9))
    end = n / rate_hz
    scale = end / timing.duration
    t = np.arange(n + 1) / rate_hz
    t[-1] = end
    tau = t / scale
    tau[-1] = timing.duration
    s, sd, sdd = timing(tau)
    sd, sdd = sd / scale, sdd / scale**2
    s[0], s[-1] = joint_path.task_path.s_start, joint_path.task_path.s_end
    sample, theta, dtheta, ddtheta = joint_path.evaluate(s)
    omega = dtheta * sd[:, None]
    alpha = ddtheta * sd[:, None] ** 2 + dtheta * sdd[:, None]
    return scale, t, s, sd, sample, theta, omega, alpha


def _ratios(limits: MotionLimits, omega, alpha, rate_hz: float, with_jerk: bool) -> float:
    """The stretch that would bring the worst sample to its limit (v ~ 1/k, a ~ 1/k^2, j ~ 1/k^3)."""
    rv = np.max(np.abs(omega) / limits.velocity)
    ra = np.max(np.abs(alpha) / limits.acceleration)
    need = max(rv, math.sqrt(ra))
    if with_jerk and len(alpha) > 1:
        rj = np.max(np.abs(np.diff(alpha, axis=0)) * rate_hz / limits.jerk)
        need = max(need, rj ** (1 / 3))
    return float(need)


def _fit(joint_path: JointPath, timing, limits: MotionLimits, rate_hz: float, with_jerk: bool, max_speed: float):
    """Sample the timing, stretched by the least factor that holds every limit at every sample."""
    scale = 1.0
    for _ in range(12):
        fit = _sample(joint_path, timing, scale, rate_hz)
        scale, sample, s_dot, omega, alpha = fit[0], fit[4], fit[3], fit[6], fit[7]
        _check_feasible(joint_path.platform, sample, fit[5])
        need = _ratios(limits, omega, alpha, rate_hz, with_jerk)
        if math.isfinite(max_speed):
            # toppra holds the speed limit at the grid points; this catches any excess between them
            need = max(need, float(np.max(np.linalg.norm(sample.d_position, axis=1) * s_dot)) / max_speed)
        if need <= 1 + _RATIO_SLACK:
            return fit
        scale *= need * (1 + 1e-7)
    raise SolverError(f"could not stretch the timing to hold the limits at every sample (last stretch {scale:.6g})")


def plan_trajectory(
    platform: Platform,
    path: TaskPath,
    limits: MotionLimits,
    *,
    rate_hz: float = 1000.0,
    max_speed: float | None = None,
    jerk_limited: bool = False,
    gridpoints: int | None = None,
) -> TrajectoryResult:
    """Time a task path: fastest within the drive limits, sampled at ``rate_hz``.

    Parameters
    ----------
    platform : Platform
    path : TaskPath
    limits : MotionLimits
        Drive velocity and acceleration limits (and jerk, for ``jerk_limited``).
    rate_hz : float
        Sample rate [Hz].
    max_speed : float, optional
        Speed limit of the platform centre [mm/s]; default ``path.max_speed``
        (``inf``: none).
    jerk_limited : bool
        Also hold the jerk limit (see the module notes); the result reports
        the extra duration and the largest path deviation.
    gridpoints : int, optional
        toppra grid points, uniform in s; default the graded grid of
        :func:`default_gridpoints`.

    Returns
    -------
    TrajectoryResult
        Starting and ending at rest.

    Raises
    ------
    InfeasiblePathError
        A point of the path (grid point or sample) where a leg cannot close or
        leaves its drive range; the message names s, the pose, the leg and the reason.
    SolverError
        toppra failed (its return code, explained).
    ValueError
        A non-positive rate, speed limit or grid size, or ``jerk_limited``
        with an infinite jerk limit.

    Examples
    --------
    >>> from rss_plan.paths import HelixPath
    >>> spiral = HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0)
    >>> result = plan_trajectory(Platform.paper(), spiral, MotionLimits(2.0, 20.0, 400.0))
    >>> round(result.duration, 2), result.max_velocity_ratio <= 1.0, result.max_acceleration_ratio <= 1.0
    (1.25, True, True)
    """
    rate_hz = float(rate_hz)
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be positive and finite, got {rate_hz}")
    max_speed = path.max_speed if max_speed is None else float(max_speed)
    if not max_speed > 0:
        raise ValueError(f"max_speed must be positive [mm/s], got {max_speed}")
    if jerk_limited and not np.isfinite(limits.jerk).all():
        raise ValueError("jerk_limited needs a finite jerk limit for every drive, got jerk = " + str(limits.jerk.tolist()))
    joint_path = JointPath(platform, path)
    if gridpoints is None:
        grid = default_gridpoints(joint_path)
    else:
        if isinstance(gridpoints, bool) or not isinstance(gridpoints, (int, np.integer)) or gridpoints < 2:
            raise ValueError(f"gridpoints must be an integer >= 2, got {gridpoints!r}")
        grid = np.linspace(path.s_start, path.s_end, int(gridpoints))
    sample, theta, dtheta, ddtheta = joint_path.evaluate(grid)
    _check_feasible(platform, sample, theta)
    bad = ~(np.isfinite(dtheta) & np.isfinite(ddtheta))
    if bad.any():
        j, leg = np.argwhere(bad)[0]
        raise InfeasiblePathError(
            sample.s[j], sample.position[j], sample.orientation[j], leg + 1,
            "drive rate unbounded along the path (a singular pose, or a path derivative that is not finite)",
        )
    sd = _toppra_velocities(joint_path, grid, limits, max_speed)
    base = _ConstAccelTiming(grid, sd)
    optimal = base.duration
    if jerk_limited:
        # The window trades smoothing (jerk) against lag (velocity): try a few, keep the fastest.
        widest = float(np.min(2 * limits.acceleration / limits.jerk))
        fits = [_fit(joint_path, _SmoothedTiming(base, widest * 0.85**k), limits, rate_hz, True, max_speed) for k in range(7)]
        fit = min(fits, key=lambda f: f[1][-1])
    else:
        fit = _fit(joint_path, base, limits, rate_hz, False, max_speed)
    scale, t, s, s_dot, sample, theta, omega, alpha = fit
    speed = np.linalg.norm(sample.d_position, axis=1) * s_dot
    # Forward kinematics from a guess 1 mm and 0.01 rad off the path point, so the check is not trivial.
    back = fk(platform, theta, guess=(sample.position + 1.0, sample.orientation + 0.01))
    deviation = float(np.max(np.linalg.norm(back.position - sample.position, axis=1))) if back.converged.all() else math.inf
    status = TrajectoryStatus.JERK_LIMITED if jerk_limited else TrajectoryStatus.TIME_OPTIMAL
    message = (
        f"{status.value} trajectory of {t[-1]:.4f} s ({len(t)} samples at {rate_hz:g} Hz); "
        f"toppra optimum {optimal:.4f} s on {len(grid)} grid points, {t[-1] - optimal:.4f} s more (stretch {scale:.6f}); "
        f"largest path deviation {deviation:.2g} mm"
    )
    logger.info(message)
    result = TrajectoryResult(
        status=status,
        message=message,
        t=t,
        s=s,
        s_dot=s_dot,
        position=sample.position,
        orientation=sample.orientation,
        theta=theta,
        omega=omega,
        alpha=alpha,
        speed=speed,
        limits=limits,
        max_speed=max_speed,
        rate_hz=rate_hz,
        optimal_duration=optimal,
        time_scale=scale,
        max_path_deviation_mm=deviation,
        gridpoints=len(grid),
    )
    return result


def plan_problem(problem, *, jerk_limited: bool = False, max_speed: float | None = None, gridpoints: int | None = None) -> TrajectoryResult:
    """Plan the ``[path]`` of a problem with its platform, limits and rate.

    Parameters
    ----------
    problem : Problem
    jerk_limited, max_speed, gridpoints
        As for :func:`plan_trajectory` (``max_speed`` defaults to the path's
        ``max_speed_mm_s``).

    Returns
    -------
    TrajectoryResult

    Raises
    ------
    ProblemFileError
        No ``[path]``.
    InfeasiblePathError, SolverError, ValueError
        As for :func:`plan_trajectory`.

    Examples
    --------
    >>> from rss_plan.problem import problem_from_dict
    >>> prob = problem_from_dict({"path": {"kind": "line", "start": [0, 0, 240], "end": [20, 0, 250]}})
    >>> plan_problem(prob).t[0]
    np.float64(0.0)
    """
    return plan_trajectory(
        problem.platform,
        problem.require_path(),
        problem.limits,
        rate_hz=problem.output.rate_hz,
        max_speed=max_speed,
        jerk_limited=jerk_limited,
        gridpoints=gridpoints,
    )
