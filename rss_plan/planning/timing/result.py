"""The result of :func:`rss_plan.planning.timing.optimal.plan_trajectory`: a status, and the timed trajectory
or the point that stops it.

Kept apart from the planner so that reading a result needs no toppra.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ...dynamics import torque_ratios
from ...kinematics.core import LegStatus
from ...platform.geometry import MotionLimits

__all__ = [
    "TrajectoryStatus",
    "InfeasibleReason",
    "InfeasiblePoint",
    "TorqueBinding",
    "JerkReport",
    "TrajectoryResult",
]


class TrajectoryStatus(enum.Enum):
    """How a trajectory was timed, or that it could not be."""

    TIME_OPTIMAL = "time-optimal"  # toppra's timing: velocity and acceleration limits
    JERK_LIMITED = (  # velocity, acceleration and jerk limits: see TrajectoryResult.jerk_report for how
        "jerk-limited"
    )
    INFEASIBLE = (  # a point of the path the platform cannot reach: see TrajectoryResult.infeasible
        "infeasible"
    )


class InfeasibleReason(enum.Enum):
    """Why a point of a task path cannot be planned (the leg statuses of :class:`rss_plan.LegStatus`, and one
    more)."""

    ROD_TOO_SHORT = "rod_too_short"
    ROD_TOO_LONG = "rod_too_long"
    BELOW_LIMIT = "below_limit"
    ABOVE_LIMIT = "above_limit"
    NON_FINITE = "non_finite"
    UNBOUNDED_RATE = "unbounded_rate"
    PLATFORM_SINGULARITY = (  # the [limits] singularity guard (rss_plan.kinematics.singularity)
        "platform_singularity"
    )
    CRANK_ROD_SINGULARITY = "crank_rod_singularity"
    HOLDING_TORQUE = "holding_torque"  # the static torque alone is over [limits] torque: no timing holds it

    @classmethod
    def from_leg_status(cls, status: LegStatus) -> InfeasibleReason:
        """The reason of a leg status that is not OK (an OK leg with a non-finite angle is NON_FINITE)."""
        return cls.NON_FINITE if status is LegStatus.OK else cls[status.name]

    @property
    def text(self) -> str:
        """The reason for people."""
        if self is InfeasibleReason.UNBOUNDED_RATE:
            return (
                "drive rate unbounded along the path (a singular pose, or a path derivative that is not"
                " finite)"
            )
        if self is InfeasibleReason.PLATFORM_SINGULARITY:
            return "platform singularity margin below the guard ([limits] min_platform_margin)"
        if self is InfeasibleReason.CRANK_ROD_SINGULARITY:
            return "crank-rod margin below the guard ([limits] min_crank_rod_deg)"
        if self is InfeasibleReason.HOLDING_TORQUE:
            return (
                "holding torque over the drive's torque limit ([limits] torque): no timing can hold the limit"
                " there"
            )
        return LegStatus[self.name].reason


class InfeasiblePoint(NamedTuple):
    """The first point of a task path the planner cannot time.

    Attributes
    ----------
    s : float
        Path parameter.
    position : ndarray, shape (3,)
        [mm].
    orientation : ndarray, shape (3,)
        Roll, pitch, yaw [rad].
    leg : int
        The first leg at fault, 1..6; 0 for the platform singularity guard (no one leg).
    reason : InfeasibleReason
    detail : str
        More on the reason (the guard's value and the worst margin), or "".
    """

    s: float
    position: np.ndarray
    orientation: np.ndarray
    leg: int
    reason: InfeasibleReason
    detail: str = ""

    def describe(self) -> str:
        """One line: s, the pose (angles in deg), the leg and the reason."""
        pose = ", ".join(f"{v:.4f}" for v in self.position)
        rpy = ", ".join(f"{math.degrees(v):.3f}" for v in self.orientation)
        where = f"pose x, y, z = ({pose}) mm, roll, pitch, yaw = ({rpy}) deg"
        who = f"leg {self.leg}" if self.leg else "platform"
        detail = f" ({self.detail})" if self.detail else ""
        return f"path infeasible at s = {self.s:.6g}: {where}: {who}: {self.reason.text}{detail}"


class TorqueBinding(NamedTuple):
    """The sample and drive with the largest |tau| / limit of a trajectory
    (:attr:`TrajectoryResult.torque_binding`).

    Attributes
    ----------
    drive : int
        1..6.
    t : float
        Sample time [s].
    s : float
        Path parameter there.
    ratio : float
        |tau| / limit.
    torque_nm : float
        The drive torque there [N·m].
    """

    drive: int
    t: float
    s: float
    ratio: float
    torque_nm: float


class JerkReport(NamedTuple):
    """How a jerk-limited trajectory was timed (:attr:`TrajectoryResult.jerk_report`).

    Attributes
    ----------
    method : str
        What timed the samples: ``"optimal"`` (the jerk-limited time-optimal
        NLP of :mod:`rss_plan.planning.timing.jerk`) or ``"smoothing"`` (toppra's
        timing smoothed and stretched).
    requested : str
        The method asked for.
    solver_status : str
        IPOPT's return status (``""`` when the smoothing was asked for, ``"not run"``
        when the NLP could not be set up).
    fallback : bool
        The NLP was asked for but the smoothing was returned.
    reason : str
        Why the fallback (``""`` without one).
    iterations, intervals : int
        IPOPT iterations and NLP intervals (0 when not run).
    nlp_duration : float
        The NLP's duration before sampling and stretching [s] (NaN when not run).
    stretch : float
        The final uniform stretch of the returned timing (>= 1).
    solve_seconds : float
        Wall time of the NLP route, fallback included [s].
    """

    method: str
    requested: str
    solver_status: str
    fallback: bool
    reason: str
    iterations: int
    intervals: int
    nlp_duration: float
    stretch: float
    solve_seconds: float


@dataclass(frozen=True, eq=False)
class TrajectoryResult:
    """A timed trajectory along a task path, sampled at a fixed rate, or why there is none.

    With status ``INFEASIBLE`` the arrays have no samples, :attr:`infeasible`
    names the point, and the figures that need samples are NaN.

    Attributes
    ----------
    status : TrajectoryStatus
    message : str
        One line on what was done (the infeasible point's description when INFEASIBLE).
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
    speed : ndarray, shape (n,)
        Platform-centre speed [mm/s] (exact path tangent times s_dot).
    limits : MotionLimits
        The limits planned for.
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
    infeasible : InfeasiblePoint or None
        The point that stops the planner (status ``INFEASIBLE``), else None.
    torque : ndarray, shape (n, 6), or None
        Drive torques [N·m] when planned with a dynamics model (the
        ``tau_1..tau_6`` columns of the CSV).
    torque_limit : ndarray, shape (6,), or None
        Torque limits planned for [N·m] (the stall torques, with ``no_load_speed``).
    no_load_speed : ndarray, shape (6,), or None
        No-load speeds of the speed-torque line planned for [rad/s].
    jerk_report : JerkReport or None
        How the jerk limit was held (status ``JERK_LIMITED``), else None.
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
    infeasible: InfeasiblePoint | None = None
    torque: np.ndarray | None = None
    torque_limit: np.ndarray | None = None
    no_load_speed: np.ndarray | None = None
    jerk_report: JerkReport | None = None

    def __post_init__(self) -> None:
        for name in (
            "t",
            "s",
            "s_dot",
            "position",
            "orientation",
            "theta",
            "omega",
            "alpha",
            "speed",
            "torque",
            "torque_limit",
            "no_load_speed",
        ):
            if getattr(self, name) is None:
                continue
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def of_infeasible(
        cls,
        point: InfeasiblePoint,
        limits: MotionLimits,
        *,
        max_speed: float,
        rate_hz: float,
        gridpoints: int = 0,
    ):
        """The result for a path that cannot be planned: no samples, the point, status INFEASIBLE."""
        nan = math.nan
        one, three, six = np.zeros(0), np.zeros((0, 3)), np.zeros((0, 6))
        return cls(
            status=TrajectoryStatus.INFEASIBLE,
            message=point.describe(),
            t=one,
            s=one,
            s_dot=one,
            position=three,
            orientation=three,
            theta=six,
            omega=six,
            alpha=six,
            speed=one,
            limits=limits,
            max_speed=max_speed,
            rate_hz=rate_hz,
            optimal_duration=nan,
            time_scale=nan,
            max_path_deviation_mm=nan,
            gridpoints=gridpoints,
            infeasible=point,
        )

    @property
    def duration(self) -> float:
        """End time [s] (NaN without samples)."""
        return float(self.t[-1]) if len(self.t) else math.nan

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

    def _ratio(self, values: np.ndarray, limit: np.ndarray) -> float:
        return float(np.max(np.abs(values) / limit)) if len(values) else math.nan

    @property
    def max_velocity_ratio(self) -> float:
        """Largest |omega| / limit over the samples."""
        return self._ratio(self.omega, self.limits.velocity)

    @property
    def max_acceleration_ratio(self) -> float:
        """Largest |alpha| / limit over the samples."""
        return self._ratio(self.alpha, self.limits.acceleration)

    @property
    def max_jerk_ratio(self) -> float:
        """Largest |jerk| / limit over the sample differences (0 where the jerk limit is inf)."""
        if len(self.t) < 2:
            return 0.0
        return self._ratio(self.jerk, self.limits.jerk)

    def _torque_ratios(self) -> np.ndarray:
        """|tau| / capacity per sample and drive: the limit, or the speed-torque line at the sample's
        omega."""
        return torque_ratios(self.torque, self.omega, self.torque_limit, self.no_load_speed)

    @property
    def max_torque_ratio(self) -> float:
        """Largest |tau_i| / limit_i over the samples, the limit on the speed-torque line at the sample's
        speed with ``no_load_speed`` (NaN without torques, limits or samples)."""
        if self.torque is None or self.torque_limit is None or not len(self.t):
            return math.nan
        return float(self._torque_ratios().max())

    @property
    def torque_binding(self) -> TorqueBinding | None:
        """The sample and drive with the largest |tau| / limit (on the speed-torque line with
        ``no_load_speed``;
        None without torques, limits or samples)."""
        if self.torque is None or self.torque_limit is None or not len(self.t):
            return None
        ratio = self._torque_ratios()
        k, i = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        return TorqueBinding(
            int(i) + 1, float(self.t[k]), float(self.s[k]), float(ratio[k, i]), float(self.torque[k, i])
        )

    @property
    def feasible(self) -> bool:
        """Planned, and every sample within the velocity and acceleration limits (and torque, and jerk, when
        planned for)."""
        if self.status is TrajectoryStatus.INFEASIBLE:
            return False
        ok = self.max_velocity_ratio <= 1 + 1e-6 and self.max_acceleration_ratio <= 1 + 1e-6
        if self.torque_limit is not None:
            ok = ok and self.max_torque_ratio <= 1 + 1e-6
        if self.status is TrajectoryStatus.JERK_LIMITED:
            ok = ok and self.max_jerk_ratio <= 1 + 1e-6
        return bool(ok)

    def summary(self) -> dict:
        """The figures of a trajectory as plain values (the ``--json`` of ``rss-plan plan``).

        For an infeasible path: ``feasible`` (False), ``reason`` (the
        message), ``s``, ``pose`` (x, y, z [mm], roll, pitch, yaw [rad]),
        ``leg`` and ``leg_reason``.
        """
        point = self.infeasible
        if point is not None:
            return {
                "feasible": False,
                "reason": self.message,
                "s": point.s,
                "pose": [*point.position.tolist(), *point.orientation.tolist()],
                "leg": point.leg,
                "leg_reason": point.reason.text,
                "condition": point.reason.value,
                "detail": point.detail,
            }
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
        if self.jerk_report is not None:
            out["jerk"] = dict(
                self.jerk_report._asdict(), gap_to_optimum=self.duration / self.optimal_duration - 1
            )
        if math.isfinite(self.max_speed):
            out["max_speed_mm_s"] = self.max_speed
        if self.torque is not None:
            out["peak_torque_nm"] = float(np.abs(self.torque).max())
        if self.torque_limit is not None:
            out["torque_limit_nm"] = self.torque_limit.tolist()
            if self.no_load_speed is not None:
                out["no_load_speed_rad_s"] = self.no_load_speed.tolist()
            out["max_torque_ratio"] = self.max_torque_ratio
            out["torque_binding"] = self.torque_binding._asdict()
        return out
