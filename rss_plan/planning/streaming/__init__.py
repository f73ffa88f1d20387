"""Online jerk-limited streaming of drive setpoints (ruckig).

A :class:`Streamer` takes targets at any time (a platform pose, optionally
with a twist, or six drive angles, optionally with drive rates) and gives one
setpoint per control cycle: time, drive angles, rates and accelerations,
the platform pose those angles assemble, and a :class:`StreamStatus`.
This is the only module of rss_plan that imports ruckig.

Design, and why
---------------
*Drive space, not Cartesian space.* ruckig plans the six drive angles
directly, with the drives' own velocity, acceleration and jerk limits. The
limits the issue asks for are drive limits; planning the pose with ruckig and
mapping it through inverse kinematics would need pose-space limits that bound
the drives' jerk over the whole workspace (third derivatives of IK), which
are either unsafe or very conservative. In drive space ruckig's guarantees
are exactly the ones wanted, and the mechanism is handled by the guards below.

*Every plan is verified before a single setpoint of it is sent.* A new
target gives a candidate trajectory from the current state (position,
velocity, acceleration: continuous, so jerk stays bounded). It is accepted
only if

1. its position extrema (``Trajectory.position_extrema``: ruckig gives the
   exact per-drive minimum and maximum) lie inside the drive range; free
   ruckig has no position limits, so a candidate that overshoots is retried
   with per-drive time-optimal profiles (no synchronisation) and otherwise
   *deferred*;
2. the platform assembles along it: drive configurations sampled along the
   trajectory (dense enough that every configuration of the plan lies within
   about ``check_step / 2`` per drive of a sample, from a bound on the drive
   travel and the acceleration limit; the end included) are solved by forward
   kinematics, each warm-started from the previous sample (a compiled
   Newton kernel, about a microsecond per sample), and each must close all
   six rods on the platform's assembly branches, keep a crank-rod margin of
   ``min_crank_rod_margin`` and a platform-singularity margin (Hadamard
   ratio of the rod wrench matrix) of ``min_platform_margin``, and keep the
   sign of that matrix's determinant (a sign change is a crossed platform
   singularity, i.e. a change of assembly mode).

A deferred target waits while the current (verified) plan goes on; it is
retried every ``retry_cycles`` cycles and once the motion is at rest, when a
rest-to-rest move has no overshoot. If even that fails it is rejected with
its reason (at once, if the motion is at rest already); a newer target
supersedes it.

A target with a velocity is passed with that velocity and followed, if no
newer target comes, by a jerk-limited brake to rest. That brake is planned
and checked (range and assembly) two cycles after the target was accepted,
long before the reach ends (a reach shorter than that gets it at once), so
that its cost does not add to the submission's cycle. If it is not safe --
say the target lies at the workspace edge with an outward velocity -- the
motion is re-planned to stop on the target instead (an ``"adjusted"``
event), or brakes now if even that is not safe. Because the running plan is
always a verified one and ends at rest, motion always goes on toward the
last accepted target, with no jump.

*Every sent setpoint is checked once more* by the same forward-kinematics
kernel, warm-started from the previous cycle's pose (one or two Newton
steps). That gives each setpoint's pose and is an exact check of every
setpoint, not only of the samples; a failure there (which the plan check
makes very unlikely) is reported as a ``"fault"`` event and the setpoint's
``assembled`` flag.

*Stops* (on request, and when no valid target came for ``target_timeout``)
are ruckig velocity-interface brakes to zero velocity, per drive
time-optimal: that is the shortest stopping distance, so it cannot leave the
drive range if the running plan did not; it is checked for assembly like any
plan (falling back to a synchronised brake, and last to the running plan,
which ends at rest).

Cost (``benchmarks/bench_streaming.py``, a 100 Hz stream of poses with
velocities at 1 kHz, on the project's shared 2-core machine): a cycle without
a new target is a ruckig ``at_time`` plus one forward-kinematics step, about
8 us; a cycle with a new target about 50 us (ruckig's time-synchronised
calculation alone is 10 - 25 us of it, the sampled check most of the rest);
p99 over the stream about 65 us.

Units: rad, rad/s, rad/s^2, mm, s; poses as in ``CONVENTIONS.md``.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass

import numpy as np
import ruckig
from scipy.spatial.transform import Rotation

from ..._kernels import chain as _kc
from ...geometry import N_LEGS, MotionLimits, Platform
from ...kinematics import LegStatus, _characteristic_length  # mean |B~_i|, the Jacobian's length scale

__all__ = [
    "StreamStatus",
    "TargetStatus",
    "ConfigStatus",
    "Setpoint",
    "Verdict",
    "StreamEvent",
    "Streamer",
    "check_configurations",
]

log = logging.getLogger(__name__)

_RANGE_TOL = 1e-9  # rad: ruckig lands on an in-range target to rounding, no more
_SAMPLE_TOL = 1e-4  # mm: closure tolerance of intermediate plan samples (the margins keep Newton well conditioned)


class StreamStatus(enum.IntEnum):
    """What the streamer is doing at a setpoint."""

    IDLE = 0  # at rest on the last accepted target (past it, where the brake ended, if it had a velocity)
    MOVING = 1  # on the way to a target
    STOPPING = 2  # braking after a stop request or a target timeout
    STOPPED = 3  # at rest after a stop; a stop request needs resume()


class TargetStatus(enum.IntEnum):
    """The answer to a submitted target."""

    ACCEPTED = 0  # the motion now goes toward it
    DEFERRED = 1  # valid, but it cannot be approached safely yet; retried
    REJECTED = 2  # refused, with its reason; motion goes on as before


class ConfigStatus(enum.IntEnum):
    """Outcome of the assembly check of one drive configuration."""

    OK = 0
    NO_ASSEMBLY = 1
    OTHER_BRANCH = 2
    CRANK_ROD_SINGULAR = 3
    PLATFORM_SINGULAR = 4
    SINGULARITY_CROSSED = 5
    NON_FINITE = 6

    @property
    def reason(self) -> str:
        """A short human-readable reason."""
        return {
            0: "assembles",
            1: "no platform pose closes all six rods",
            2: "the rods close only with some leg on the other assembly branch",
            3: "too near a crank-rod singularity",
            4: "too near a platform singularity",
            5: "crosses a platform singularity (change of assembly mode)",
            6: "non-finite drive angles",
        }[int(self)]


# ---------------------------------------------------------------------------
# compiled kernels: forward kinematics chains and drive rates
# ---------------------------------------------------------------------------


def _chain_params(length, tol, sample_tol, max_iter, min_crank, min_platform, sign, all_poses) -> np.ndarray:
    cos_crank = math.cos(min(float(min_crank), math.pi / 2))
    return np.array([length, tol, sample_tol, max_iter, cos_crank, min_platform, sign, 1.0 if all_poses else 0.0])


def check_configurations(platform: Platform, theta, guess, *, min_crank_rod_margin: float = 0.0, min_platform_margin: float = 0.0):
    """Assembly check along a sequence of drive configurations (the streamer's guard).

    Forward kinematics of each row of ``theta``, warm-started from the pose
    found for the row before (the first from ``guess``), stopping at the
    first row that does not assemble on the platform's branches, comes
    nearer a singularity than the margins allow, or crosses a platform
    singularity.

    Parameters
    ----------
    platform : Platform
    theta : array_like, shape (n, 6)
        Drive configurations [rad], in the order the mechanism would pass them.
    guess : array_like, shape (6,)
        Pose near the first configuration: x, y, z [mm], roll, pitch, yaw [rad].
    min_crank_rod_margin : float
        Smallest allowed ``min(psi, pi - psi)`` of every leg [rad].
    min_platform_margin : float
        Smallest allowed Hadamard ratio ``|det W| / prod |W_i|`` of the rod
        wrench matrix W (rows: rod direction, moment / mean platform radius),
        in [0, 1]; zero at a platform singularity.

    Returns
    -------
    first_bad : int
        Index of the first configuration that fails, -1 if none does.
    status : ConfigStatus
        Why it fails (``OK`` if none does).
    poses : ndarray, shape (n, 6)
        Poses of the configurations before ``first_bad`` (NaN after).
    margins : ndarray, shape (n, 2)
        Crank-rod margin [rad] and platform margin of those configurations.

    Raises
    ------
    ValueError
        Wrong shapes or a non-finite guess.

    Examples
    --------
    >>> from rss_plan import ik
    >>> p = Platform.paper()
    >>> path = ik(p, [[0, 0, 250.0], [5.0, 0, 252.0]]).theta
    >>> bad, status, poses, _ = check_configurations(p, path, [0, 0, 250, 0, 0, 0])
    >>> bad, status.name, np.round(poses[-1, :3], 6).tolist()
    (-1, 'OK', [5.0, 0.0, 252.0])
    """
    theta = np.ascontiguousarray(theta, dtype=float)
    if theta.ndim != 2 or theta.shape[1] != N_LEGS:
        raise ValueError(f"expected drive configurations of shape (n, 6), got {theta.shape}")
    guess = np.asarray(guess, dtype=float)
    if guess.shape != (6,) or not np.isfinite(guess).all():
        raise ValueError(f"expected a finite guess pose of shape (6,), got {guess!r}")
    poses = np.full((len(theta), 6), np.nan)
    margins = np.full((len(theta), 2), np.nan)
    params = _chain_params(_characteristic_length(platform), 1e-10, 1e-10, 60, min_crank_rod_margin, min_platform_margin, 0.0, True)
    bad, code, _ = _kc.chain(platform.legs, theta, guess, params, poses, margins)
    if bad >= 0:
        poses[bad:] = np.nan
        margins[bad:] = np.nan
    return int(bad), ConfigStatus(int(code)), poses, margins


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------
def _ro(values) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Setpoint:
    """One control cycle's drive command.

    Attributes
    ----------
    t : float
        Time [s] on the streamer's clock (cycle index times the period).
    theta, omega, alpha : ndarray, shape (6,)
        Drive angles [rad], rates [rad/s] and accelerations [rad/s^2].
    position : ndarray, shape (3,)
        Platform centre O these angles assemble [mm] (forward kinematics).
    orientation : ndarray, shape (3,)
        Roll, pitch, yaw of that pose [rad].
    status : StreamStatus
    assembled : bool
        The per-cycle forward-kinematics check passed.
    """

    t: float
    theta: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    status: StreamStatus
    assembled: bool = True


@dataclass(frozen=True, eq=False)
class Verdict:
    """The answer to :meth:`Streamer.submit_pose`, :meth:`Streamer.submit_theta` or :meth:`Streamer.stop`.

    Attributes
    ----------
    status : TargetStatus
    reason : str
        Why it was deferred or rejected (``""`` when accepted).
    tag : object
        The tag given with the target (for example an input line number).
    theta : ndarray or None, shape (6,)
        The target's drive angles [rad], when they could be computed.
    """

    status: TargetStatus
    reason: str = ""
    tag: object = None
    theta: np.ndarray | None = None

    @property
    def accepted(self) -> bool:
        """The target is the one the motion now goes to."""
        return self.status == TargetStatus.ACCEPTED


@dataclass(frozen=True, eq=False)
class StreamEvent:
    """Something that happened between submissions, for the caller to report.

    ``kind`` is one of ``"activated"`` (a deferred target became the active
    one), ``"rejected"`` (a deferred target was dropped), ``"superseded"`` (a
    deferred target was replaced by a newer one), ``"stopping"`` (a brake
    began: reason ``"request"`` or ``"timeout"``), ``"stopped"`` (at rest after
    it), ``"resumed"``, ``"settled"`` (at rest on the target), ``"adjusted"``
    (the brake past a target's velocity is not safe: it is approached to rest
    instead) and ``"fault"``
    (a sent setpoint failed the per-cycle assembly check).
    """

    t: float
    kind: str
    tag: object = None
    reason: str = ""


@dataclass(frozen=True, eq=False)
class _Target:
    theta: np.ndarray
    omega: np.ndarray
    pose: np.ndarray  # x, y, z, roll, pitch, yaw of the target
    sign: float
    tag: object
    moving: bool  # has a velocity: a brake past it follows (planned and checked one cycle later)
    theta_list: list
    omega_list: list


@dataclass(eq=False)
class _Segment:
    trajectory: object  # ruckig.Trajectory
    start: float  # absolute time [s]
    duration: float
    end_theta: np.ndarray


# ---------------------------------------------------------------------------
# the streamer
# ---------------------------------------------------------------------------
class Streamer:
    """Jerk-limited online motion of the six drives toward streamed targets.

    Parameters
    ----------
    platform : Platform
        Its ``drive_limits`` are the drive range no setpoint leaves.
    limits : MotionLimits
        Drive velocity, acceleration and jerk limits.
    period : float
        Control period [s] (default 1 ms).
    initial_theta : array_like, shape (6,), optional
        Drive angles at rest at t = 0 [rad].
    initial_pose : array_like, shape (6,), optional
        Or the pose at rest at t = 0: x, y, z [mm], roll, pitch, yaw [rad].
        Default: the platform's home pose (:attr:`Platform.home_position`).
    target_timeout : float
        Brake to rest when no valid target came for this long [s]; ``inf``
        for never.
    check_step : float
        Largest drive travel between two assembly-checked samples of a plan [rad].
    min_crank_rod_margin : float
        Smallest crank-rod margin a target or plan may reach [rad].
    min_platform_margin : float
        Smallest platform-singularity margin (Hadamard ratio, see
        :func:`check_configurations`) a target or plan may reach.
    retry_cycles : int
        A deferred target is retried every this many cycles (and at rest).

    Raises
    ------
    ValueError
        A non-positive period, check_step or retry_cycles, negative margins,
        or an initial state that is out of range, does not assemble or is
        given twice.

    Examples
    --------
    >>> from rss_plan import MotionLimits, Platform
    >>> s = Streamer(Platform.paper(), MotionLimits(2.0, 20.0, 400.0))
    >>> s.submit_pose([0.0, 0.0, 250.0]).status.name
    'ACCEPTED'
    >>> while s.step().status != StreamStatus.IDLE:
    ...     pass
    >>> round(float(np.degrees(s.setpoint.theta[0])), 3)
    -37.735
    """

    def __init__(
        self,
        platform: Platform,
        limits: MotionLimits,
        period: float = 1e-3,
        *,
        initial_theta=None,
        initial_pose=None,
        target_timeout: float = math.inf,
        check_step: float = math.radians(1.0),
        min_crank_rod_margin: float = math.radians(0.1),
        min_platform_margin: float = 1e-3,
        retry_cycles: int = 10,
    ):
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
            raise ValueError(f"period must be a positive number of seconds, got {period!r}")
        if not check_step > 0 or not math.isfinite(check_step):
            raise ValueError(f"check_step must be a positive angle [rad], got {check_step!r}")
        if not (min_crank_rod_margin >= 0 and min_platform_margin >= 0):
            raise ValueError(f"singularity margins must be >= 0, got {min_crank_rod_margin!r} and {min_platform_margin!r}")
        if not (isinstance(retry_cycles, int) and retry_cycles >= 1):
            raise ValueError(f"retry_cycles must be an integer >= 1, got {retry_cycles!r}")
        if math.isnan(target_timeout) or target_timeout <= 0:
            raise ValueError(f"target_timeout must be positive (inf for never), got {target_timeout!r}")
        self.platform = platform
        self.limits = limits
        self.period = float(period)
        self.target_timeout = float(target_timeout)
        self.check_step = float(check_step)
        self.min_crank_rod_margin = float(min_crank_rod_margin)
        self.min_platform_margin = float(min_platform_margin)
        self.retry_cycles = retry_cycles
        self._lo = platform.drive_limits[:, 0].copy()
        self._hi = platform.drive_limits[:, 1].copy()
        self._vmax_list = (limits.velocity * (1 + 1e-12)).tolist()
        self._lo_list = (self._lo - _RANGE_TOL).tolist()
        self._range_min, self._range_max = float(self._lo.max()), float(self._hi.min())
        self._hi_list = (self._hi + _RANGE_TOL).tolist()
        self._legs = platform.legs
        self._length = _characteristic_length(platform)
        self._amax = float(np.max(limits.acceleration))
        self._coarse_cycles = max(1, int(math.sqrt(2.0 * self.check_step / self._amax) / self.period))
        self._otg = ruckig.Ruckig(N_LEGS, self.period)
        self._inp = ruckig.InputParameter(N_LEGS)
        self._inp.max_velocity = limits.velocity.tolist()
        self._inp.max_acceleration = limits.acceleration.tolist()
        self._inp.max_jerk = limits.jerk.tolist()
        self._inp.target_acceleration = [0.0] * N_LEGS
        self._control = self._inp.control_interface
        self._sync = self._inp.synchronization
        self._zeros = [0.0] * N_LEGS
        self._params = _chain_params(self._length, 1e-10, _SAMPLE_TOL, 60, self.min_crank_rod_margin, self.min_platform_margin, 0.0, False)
        self._one_theta = np.empty((1, N_LEGS))
        self._leg_status = np.empty(N_LEGS, dtype=np.int8)
        self._zero_twist = np.zeros(6)
        self._one_pose = np.empty((1, 6))
        self._one_margin = np.empty((1, 2))

        target = self._initial(initial_theta, initial_pose)
        self._k = 0
        self._p = target.theta.copy()
        self._v = np.zeros(N_LEGS)
        self._a = np.zeros(N_LEGS)
        self._pl, self._vl, self._al = self._p.tolist(), self._zeros, self._zeros
        self._pose = target.pose.copy()
        self._sign = target.sign
        self._segments: list[_Segment] = []
        self._target = target  # the last accepted target
        self._pending: _Target | None = None
        self._brake_todo: _Target | None = None
        self._brake_at = 0
        self._pending_since = 0
        self._stop_requested = False
        self._braking = False
        self._status = StreamStatus.IDLE
        self._last_valid = 0.0
        self._events: list[StreamEvent] = []
        self._setpoint = self._make_setpoint(True)

    # ------------------------------------------------------------ construction
    @classmethod
    def from_problem(cls, problem, **overrides) -> Streamer:
        """A streamer for a :class:`rss_plan.problem.Problem`.

        The period is ``1 / [output] rate_hz``; timeout, initial pose and
        check settings come from ``[stream]``; ``overrides`` win.

        Examples
        --------
        >>> from rss_plan.problem import problem_from_dict
        >>> Streamer.from_problem(problem_from_dict({"output": {"rate_hz": 500}})).period
        0.002
        """
        spec = problem.stream
        kwargs = {
            "period": 1.0 / problem.output.rate_hz,
            "target_timeout": spec.target_timeout_s,
        }
        for name in ("initial_pose", "check_step", "min_crank_rod_margin", "min_platform_margin"):
            value = getattr(spec, name, None)
            if value is not None:
                kwargs[name] = value
        kwargs.update(overrides)
        return cls(problem.platform, problem.limits, **kwargs)

    def _initial(self, theta, pose) -> _Target:
        if theta is not None and pose is not None:
            raise ValueError("give initial_theta or initial_pose, not both")
        if theta is None:
            pose = np.array([*self.platform.home_position, 0, 0, 0]) if pose is None else pose
            target, reason = self._pose_target(pose, None, None)
            if target is None:
                raise ValueError(f"initial pose {np.asarray(pose).tolist()} cannot be the start: {reason}")
            return target
        guess = np.array([*self.platform.home_position, 0.0, 0.0, 0.0])
        target, reason = self._theta_target(theta, None, None, guess)
        if target is None:
            raise ValueError(f"initial drive angles {np.asarray(theta).tolist()} cannot be the start: {reason}")
        return target

    # -------------------------------------------------------------- properties
    @property
    def time(self) -> float:
        """Time of the current setpoint [s]."""
        return self._k * self.period

    @property
    def setpoint(self) -> Setpoint:
        """The current (last sent) setpoint; at t = 0 the initial rest state."""
        return self._setpoint

    @property
    def status(self) -> StreamStatus:
        return self._status

    @property
    def target_theta(self) -> np.ndarray:
        """Drive angles of the last accepted target [rad], shape (6,)."""
        return self._target.theta.copy()

    @property
    def pending(self) -> bool:
        """A deferred target waits."""
        return self._pending is not None

    @property
    def drive_range(self) -> np.ndarray:
        """Lower and upper drive angle [rad], shape (6, 2)."""
        return self.platform.drive_limits

    def pop_events(self) -> list[StreamEvent]:
        """The events since the last call, oldest first."""
        events, self._events = self._events, []
        return events

    # ----------------------------------------------------------------- targets
    def _config_check(self, theta, guess, sign, max_iter=60):
        self._one_theta[0] = theta
        params = self._params
        params[_kc.P_SIGN] = sign
        params[_kc.P_MAX_ITER] = max_iter
        params[_kc.P_SAMPLE_TOL] = 1e-10
        return _kc.chain(self._legs, self._one_theta, guess, params, self._one_pose, self._one_margin)

    def _velocity_check(self, omega_list):
        for i, (w, vmax) in enumerate(zip(omega_list, self._vmax_list)):
            if abs(w) > vmax:
                return (
                    f"target velocity exceeds the drive velocity limit: drive {i + 1} "
                    f"|omega| = {abs(w):.6g} > {self.limits.velocity[i]:.6g} rad/s"
                )
        return None

    def _finish_target(self, theta, omega, pose, sign, tag):
        omega_list = omega.tolist()
        reason = self._velocity_check(omega_list)
        if reason:
            return None, reason
        theta_list = theta.tolist()
        for arr in (theta, omega, pose):
            arr.setflags(write=False)
        return _Target(theta, omega, pose, sign, tag, any(omega_list), theta_list, omega_list), None

    def _brake_past(self, target: _Target):
        """The brake from a target's state (theta, omega, 0) to rest, and why it is not safe (None if it is)."""
        brake = self._brake_trajectory(target.theta_list, target.omega_list, self._zeros, ruckig.Synchronization.No)
        if isinstance(brake, str):
            return None, brake
        reason, _ = self._range_reason(brake.position_extrema)
        if reason:
            return brake, f"it would leave the drive range: {reason}"
        bad, reason, _, _ = self._check_trajectory(brake, target.pose, target.sign, target.theta)
        if bad:
            return brake, reason
        return brake, None

    def _pose_target(self, pose, twist, tag):
        pose = np.asarray(pose, dtype=float)
        if not math.isfinite(sum(pose.tolist())):  # NaN or inf somewhere (a sum of finite poses is finite)
            return None, "non-finite value in the pose"
        if twist is None:
            twist = self._zero_twist
        else:
            twist = np.asarray(twist, dtype=float)
            if not math.isfinite(sum(twist.tolist())):
                return None, "non-finite value in the velocity"
        theta = np.empty(N_LEGS)
        omega = np.zeros(N_LEGS)
        params = self._params
        params[_kc.P_SIGN] = 0.0
        params[_kc.P_MAX_ITER] = 60
        params[_kc.P_SAMPLE_TOL] = 1e-10
        ik_ok, bad, code, sign = _kc.target(
            self._legs, pose, twist, params, theta, self._leg_status, omega, self._one_pose, self._one_margin
        )
        if not ik_ok:
            status = self._leg_status
            i = int(np.argmax(status != LegStatus.OK))
            code = LegStatus(int(status[i]))
            kind = "out of drive range" if code in (LegStatus.BELOW_LIMIT, LegStatus.ABOVE_LIMIT) else "unreachable"
            extra = ""
            if kind == "out of drive range":
                extra = f" (theta = {theta[i]:.6g} rad, range [{self._lo[i]:.6g}, {self._hi[i]:.6g}])"
            return None, f"{kind}: leg {i + 1} {code.reason}{extra}"
        if bad >= 0:
            return None, self._margin_reason(code)
        return self._finish_target(theta, omega, self._one_pose[0].copy(), sign, tag)

    def _margin_reason(self, code) -> str:
        code = ConfigStatus(int(code))
        if code == ConfigStatus.CRANK_ROD_SINGULAR:
            crank = float(np.degrees(self.min_crank_rod_margin))
            return f"{code.reason}: crank-rod margin below {crank:.3g} deg"
        if code == ConfigStatus.PLATFORM_SINGULAR:
            return f"{code.reason}: platform margin below {self.min_platform_margin:.3g}"
        return f"unreachable: {code.reason}"

    def _theta_target(self, theta, omega, tag, guess):
        theta = np.array(theta, dtype=float)  # a copy: it is made read-only below
        if not np.isfinite(theta).all():
            return None, "non-finite value in theta"
        low, high = theta < self._lo, theta > self._hi
        if low.any() or high.any():
            i = int(np.argmax(low | high))
            side = "below the lower" if low[i] else "above the upper"
            return None, (
                f"out of drive range: drive {i + 1} theta = {theta[i]:.6g} rad is {side} drive limit "
                f"[{self._lo[i]:.6g}, {self._hi[i]:.6g}]"
            )
        bad, code, sign = self._config_check(theta, guess, 0.0)
        if bad >= 0:
            return None, self._margin_reason(code)
        pose = self._one_pose[0].copy()
        if omega is None:
            omega = np.zeros(N_LEGS)
        omega = np.array(omega, dtype=float)
        if not np.isfinite(omega).all():
            return None, "non-finite value in omega"
        return self._finish_target(theta, omega, pose, sign, tag)

    def submit_pose(self, position, orientation=None, *, velocity=None, angular_velocity=None, tag=None) -> Verdict:
        """Stream toward a platform pose.

        Parameters
        ----------
        position : array_like, shape (3,)
            Platform centre O [mm].
        orientation : array_like or Rotation, optional
            Roll, pitch, yaw (3,) [rad], a quaternion (4,) (x, y, z, w), a
            rotation matrix (3, 3) or a scipy ``Rotation``; default zero.
        velocity : array_like, shape (3,), optional
            Velocity of O at the target [mm/s]; default zero (stop there).
        angular_velocity : array_like, shape (3,), optional
            Angular velocity at the target, base frame [rad/s].
        tag : object
            Returned in the verdict and in later events (e.g. a line number).

        Returns
        -------
        Verdict
            ACCEPTED, DEFERRED or REJECTED with the reason. A rejected target
            changes nothing.

        Raises
        ------
        ValueError
            Arrays of the wrong length.

        Examples
        --------
        >>> from rss_plan import MotionLimits, Platform
        >>> s = Streamer(Platform.paper(), MotionLimits(2.0, 20.0, 400.0))
        >>> s.submit_pose([500.0, 0.0, 250.0]).reason
        'unreachable: leg 1 rod too short to close (C1)'
        """
        position = _vector(position, 3, "position")
        orientation, reason = _rpy(orientation)
        if reason:
            return Verdict(TargetStatus.REJECTED, reason, tag)
        twist = None
        if velocity is not None or angular_velocity is not None:
            v = np.zeros(3) if velocity is None else _vector(velocity, 3, "velocity")
            w = np.zeros(3) if angular_velocity is None else _vector(angular_velocity, 3, "angular_velocity")
            twist = np.concatenate([v, w])
        if self._stop_requested:
            return Verdict(TargetStatus.REJECTED, "stopped on request; resume() first", tag)
        target, reason = self._pose_target(np.concatenate([position, orientation]), twist, tag)
        return self._offer(target, reason, tag)

    def submit_theta(self, theta, *, omega=None, tag=None) -> Verdict:
        """Stream toward drive angles.

        Parameters
        ----------
        theta : array_like, shape (6,)
            Drive angles [rad].
        omega : array_like, shape (6,), optional
            Drive rates at the target [rad/s]; default zero.
        tag : object
            As for :meth:`submit_pose`.

        Returns
        -------
        Verdict

        Raises
        ------
        ValueError
            Arrays of the wrong length.

        Examples
        --------
        >>> from rss_plan import MotionLimits, Platform
        >>> s = Streamer(Platform.paper(), MotionLimits(2.0, 20.0, 400.0))
        >>> s.submit_theta([2.0] * 6).reason.split(":")[0]
        'out of drive range'
        """
        theta = _vector(theta, N_LEGS, "theta")
        omega = None if omega is None else _vector(omega, N_LEGS, "omega")
        if self._stop_requested:
            return Verdict(TargetStatus.REJECTED, "stopped on request; resume() first", tag)
        target, reason = self._theta_target(theta, omega, tag, self._pose)
        return self._offer(target, reason, tag)

    def _offer(self, target, reason, tag) -> Verdict:
        if target is None:
            return Verdict(TargetStatus.REJECTED, reason, tag)
        self._last_valid = self.time
        if self._pending is not None:
            self._events.append(StreamEvent(self.time, "superseded", self._pending.tag, "a newer target came"))
            self._pending = None
        reason = self._activate(target)
        if reason is None:
            return Verdict(TargetStatus.ACCEPTED, "", tag, target.theta)
        if self._at_rest():  # waiting would not help: from rest is the best start there is
            return Verdict(TargetStatus.REJECTED, reason, tag, target.theta)
        self._pending = target
        self._pending_since = self._k
        return Verdict(TargetStatus.DEFERRED, reason, tag, target.theta)

    # ------------------------------------------------------------------ plans
    def _range_reason(self, extrema):
        for i, (ext, lo, hi) in enumerate(zip(extrema, self._lo_list, self._hi_list)):
            low, high = ext.min, ext.max
            if low < lo:
                return f"drive {i + 1} would reach {low:.6g} rad < {self._lo[i]:.6g}", ext.t_min
            if high > hi:
                return f"drive {i + 1} would reach {high:.6g} rad > {self._hi[i]:.6g}", ext.t_max
        return None, None

    def _calculate(self, p, v, a, control, target_p, target_v, sync):
        """A ruckig trajectory from state (p, v, a) (lists or arrays), or the reason it failed."""
        inp = self._inp
        inp.current_position = p
        inp.current_velocity = v
        inp.current_acceleration = a
        if self._control != control:
            inp.control_interface = self._control = control
        if self._sync != sync:
            inp.synchronization = self._sync = sync
        if target_p is not None:
            inp.target_position = target_p
        inp.target_velocity = target_v
        trajectory = ruckig.Trajectory(N_LEGS)
        try:
            result = self._otg.calculate(inp, trajectory)
        except RuntimeError as exc:  # ruckig raises on invalid input in some builds
            return f"ruckig: {exc}"
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            return f"ruckig could not plan it ({result.name})"
        return trajectory

    def _brake_trajectory(self, p, v, a, sync):
        return self._calculate(p, v, a, ruckig.ControlInterface.Velocity, None, self._zeros, sync)

    def _samples(self, trajectory, start):
        """Times and drive angles of a plan to check, in time order, the end included.

        A coarse grid of step H (``A H^2 / 4 <= check_step / 2`` with A the
        largest acceleration limit), each interval split into n pieces so
        that ``(|dp| + A H^2 / 4) / n <= check_step`` with dp the largest
        drive change over it: a drive's deviation from the chord of an
        interval is at most ``A H^2 / 8``, so every configuration of the plan
        lies within about ``check_step / 2`` per drive of a checked one.
        """
        duration = trajectory.duration
        at = trajectory.at_time
        step = self.check_step
        big_h = self._coarse_cycles * self.period
        bow = 0.25 * self._amax * big_h * big_h
        n_coarse = max(1, math.ceil(duration / big_h - 1e-9))
        big_h = duration / n_coarse
        times, thetas = [], []
        t_prev, p_prev = 0.0, start
        for j in range(1, n_coarse + 1):
            t = duration if j == n_coarse else j * big_h
            p = at(t)[0]
            travel = max([abs(x - y) for x, y in zip(p, p_prev)])
            pieces = math.ceil((travel + bow) / step)
            for i in range(1, pieces):
                ti = t_prev + (t - t_prev) * i / pieces
                times.append(ti)
                thetas.append(at(ti)[0])
            times.append(t)
            thetas.append(p)
            t_prev, p_prev = t, p
        return times, np.array(thetas)

    def _check_trajectory(self, trajectory, pose, sign, start):
        """Assembly along a trajectory; returns (failed, reason, end pose, end sign)."""
        times, thetas = self._samples(trajectory, start)
        poses = np.empty((len(times), 6))
        margins = np.empty((len(times), 2))
        params = self._params
        params[_kc.P_SIGN] = sign
        params[_kc.P_MAX_ITER] = 30
        params[_kc.P_SAMPLE_TOL] = _SAMPLE_TOL
        bad, code, sign = _kc.chain(self._legs, thetas, pose, params, poses, margins)
        if bad >= 0:
            return True, f"at +{times[bad]:.3f} s of the move: {ConfigStatus(int(code)).reason}", pose, sign
        return False, "", poses[-1].copy(), sign

    def _plan_to(self, target: _Target):
        """Verified segments from the current state to the target, or a reason."""
        reason = "no plan"
        # Without synchronisation every drive ends its own profile and then keeps
        # its target velocity: fine for a target at rest, not for one with a velocity.
        syncs = (ruckig.Synchronization.Time,) if target.moving else (ruckig.Synchronization.Time, ruckig.Synchronization.No)
        for sync in syncs:
            trajectory = self._calculate(
                self._pl, self._vl, self._al, ruckig.ControlInterface.Position, target.theta_list, target.omega_list, sync
            )
            if isinstance(trajectory, str):
                reason = trajectory
                continue
            extrema = trajectory.position_extrema
            out, _ = self._range_reason(extrema)
            if out:
                reason = f"moving there from the current motion would leave the drive range: {out}"
                continue
            failed, why, _, _ = self._check_trajectory(trajectory, self._pose, self._sign, self._p)
            if failed:
                reason = f"moving there from the current motion would not keep the platform assembled: {why}"
                break  # another synchronisation takes much the same path
            return [_Segment(trajectory, self.time, trajectory.duration, target.theta)], None
        return None, reason

    def _activate(self, target: _Target):
        segments, reason = self._plan_to(target)
        if segments is None:
            return reason
        self._segments = segments
        self._target = target
        self._brake_todo = target if target.moving else None
        # Check the brake one cycle later (its cost then falls in another cycle than the
        # submission's), unless the reach is too short for that.
        self._brake_at = self._k + 1 if segments[0].duration > 2.5 * self.period else self._k
        self._braking = False
        self._status = StreamStatus.MOVING
        return None

    def _attach_brake(self) -> None:
        """Plan and check the brake past the active target's velocity (two cycles after it was accepted).

        Until the reach ends the brake is not needed, so its cost does not fall
        in the cycle of the submission. If it is not safe, the motion is
        re-planned to stop on the target instead, or (if even that fails)
        brakes now.
        """
        target, self._brake_todo = self._brake_todo, None
        brake, reason = self._brake_past(target)
        reach = self._segments[0]

        def attach():
            end = np.asarray(brake.at_time(brake.duration)[0])
            self._segments.append(_Segment(brake, reach.start + reach.duration, brake.duration, end))

        if reason is None:
            attach()
            return
        at_rest = _Target(target.theta, np.zeros(N_LEGS), target.pose, target.sign, target.tag, False, target.theta_list, self._zeros)
        segments, why = self._plan_to(at_rest)
        message = f"the brake past the target velocity is not safe ({reason}): "
        if segments is not None:
            self._segments = segments
            self._target = at_rest
            self._events.append(StreamEvent(self.time, "adjusted", target.tag, message + "stopping on the target instead"))
            return
        self._events.append(StreamEvent(self.time, "adjusted", target.tag, message + f"nor can it stop on the target ({why}): braking now"))
        if not self._brake("unsafe target velocity") and brake is not None:
            # Nothing verified is left: keep the motion continuous and within the drive
            # limits with the brake past the target; the per-cycle check reports faults.
            log.error("no safe way to stop past target %r: braking past it unverified (%s)", target.tag, reason)
            attach()

    def _brake(self, why: str) -> bool:
        """Begin a verified jerk-limited stop; False when none was found (the running plan goes on)."""
        if self._pending is not None:
            self._events.append(StreamEvent(self.time, "rejected", self._pending.tag, f"dropped by a stop ({why})"))
            self._pending = None
        if self._at_rest():
            self._braking = False
            return True
        self._events.append(StreamEvent(self.time, "stopping", None, why))
        self._braking = True
        self._status = StreamStatus.STOPPING
        for sync in (ruckig.Synchronization.No, ruckig.Synchronization.Time):
            trajectory = self._brake_trajectory(self._pl, self._vl, self._al, sync)
            if isinstance(trajectory, str):
                continue
            extrema = trajectory.position_extrema
            out, _ = self._range_reason(extrema)
            failed, reason, _, _ = self._check_trajectory(trajectory, self._pose, self._sign, self._p)
            if out is None and not failed:
                end = np.asarray(trajectory.at_time(trajectory.duration)[0])
                self._segments = [_Segment(trajectory, self.time, trajectory.duration, end)]
                self._brake_todo = None
                return True
            log.warning("brake with %s synchronisation rejected: %s", sync.name, out or reason)
        # The running plan is verified and ends at rest (or gets its brake past its target soon).
        log.warning("no verified brake from the current state; the running plan goes on")
        return False

    def stop(self, tag=None) -> Verdict:
        """Jerk-limited stop now; targets are refused until :meth:`resume`.

        Returns
        -------
        Verdict
            ACCEPTED (the brake began, or the motion was at rest already).

        Examples
        --------
        >>> from rss_plan import MotionLimits, Platform
        >>> s = Streamer(Platform.paper(), MotionLimits(2.0, 20.0, 400.0))
        >>> _ = s.submit_pose([0.0, 0.0, 250.0]); _ = [s.step() for _ in range(50)]
        >>> s.stop().accepted, s.step().status.name
        (True, 'STOPPING')
        """
        self._stop_requested = True
        self._brake("request")
        if not self._braking:
            self._status = StreamStatus.STOPPED
        return Verdict(TargetStatus.ACCEPTED, "", tag)

    def resume(self) -> None:
        """Accept targets again after :meth:`stop`.

        Examples
        --------
        >>> from rss_plan import MotionLimits, Platform
        >>> s = Streamer(Platform.paper(), MotionLimits(2.0, 20.0, 400.0))
        >>> _ = s.stop(); s.submit_pose([0, 0, 250.0]).status.name
        'REJECTED'
        >>> s.resume(); s.submit_pose([0, 0, 250.0]).status.name
        'ACCEPTED'
        """
        if self._stop_requested:
            self._stop_requested = False
            self._events.append(StreamEvent(self.time, "resumed"))
        self._last_valid = self.time

    # ------------------------------------------------------------------ cycles
    def _at_rest(self) -> bool:
        return not self._segments

    def step(self) -> Setpoint:
        """Advance one control period and return its setpoint.

        Returns
        -------
        Setpoint

        Examples
        --------
        >>> from rss_plan import MotionLimits, Platform
        >>> s = Streamer(Platform.paper(), MotionLimits(2.0, 20.0, 400.0))
        >>> s.step().t
        0.001
        """
        if self._pending is not None and (self._at_rest() or self._k - self._pending_since >= self.retry_cycles):
            self._pending_since = self._k
            self._retry_pending()
        if self._brake_todo is not None and self._k >= self._brake_at:  # before the reach can end
            self._attach_brake()
        if not self._braking and not self._at_rest() and self.time - self._last_valid >= self.target_timeout:
            self._brake("timeout")
        self._k += 1
        t = self.time
        assembled = True
        if self._segments:
            seg = self._segments[0]
            while t - seg.start >= seg.duration and len(self._segments) > 1:
                self._segments.pop(0)
                seg = self._segments[0]
            if t - seg.start >= seg.duration:
                self._p = seg.end_theta.copy()
                self._v = np.zeros(N_LEGS)
                self._a = np.zeros(N_LEGS)
                self._pl, self._vl, self._al = self._p.tolist(), self._zeros, self._zeros
                self._segments = []
            else:
                p, v, a = seg.trajectory.at_time(t - seg.start)
                if min(p) < self._range_min or max(p) > self._range_max:
                    # ruckig's rounding (1e-15) must not step outside an end of the range
                    p = np.minimum(np.maximum(p, self._lo), self._hi).tolist()
                self._pl, self._vl, self._al = p, v, a
                self._p = np.array(p)
                self._v = np.array(v)
                self._a = np.array(a)
            bad, code, sign = self._config_check(self._p, self._pose, self._sign, max_iter=30)
            if bad < 0:
                self._pose = self._one_pose[0].copy()
                self._sign = sign
            else:
                assembled = False
                reason = ConfigStatus(int(code)).reason
                self._events.append(StreamEvent(t, "fault", None, reason))
                log.error("setpoint at t = %.6f s failed the assembly check: %s", t, reason)
            if not self._segments:
                if self._braking:
                    self._braking = False
                    self._status = StreamStatus.STOPPED
                    self._events.append(StreamEvent(t, "stopped"))
                else:
                    self._status = StreamStatus.IDLE
                    self._events.append(StreamEvent(t, "settled", self._target.tag))
        self._setpoint = self._make_setpoint(assembled)
        return self._setpoint

    def _retry_pending(self) -> None:
        target = self._pending
        reason = self._activate(target)
        if reason is None:
            self._pending = None
            self._events.append(StreamEvent(self.time, "activated", target.tag))
        elif self._at_rest():
            self._pending = None
            self._events.append(StreamEvent(self.time, "rejected", target.tag, reason))

    def _make_setpoint(self, assembled: bool) -> Setpoint:
        # The state arrays are replaced, never written, after this: views are safe.
        for arr in (self._p, self._v, self._a, self._pose):
            arr.setflags(write=False)
        return Setpoint(self.time, self._p, self._v, self._a, self._pose[:3], self._pose[3:], self._status, assembled)


def _rpy(orientation):
    """Roll, pitch, yaw (3,) of any orientation CONVENTIONS accepts, or the reason it is invalid."""
    if orientation is None:
        return np.zeros(3), None
    if isinstance(orientation, Rotation):
        if not orientation.single:
            raise ValueError("expected a single Rotation as the orientation, got a stack")
        return orientation.as_euler("xyz"), None
    try:
        arr = np.asarray(orientation, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"expected the orientation as numbers, got {orientation!r}") from None
    if arr.shape == (3,):
        return arr, None
    if arr.shape not in ((4,), (3, 3)):
        raise ValueError(f"expected an orientation of shape (3,) (rpy), (4,) (quaternion) or (3, 3) (matrix), got {arr.shape}")
    if not np.isfinite(arr).all():
        return None, "non-finite value in the orientation"
    try:
        rot = Rotation.from_quat(arr) if arr.shape == (4,) else Rotation.from_matrix(arr)
    except ValueError as exc:
        return None, f"invalid orientation: {exc}"
    return rot.as_euler("xyz"), None


def _vector(values, length: int, name: str) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"expected {name} as {length} numbers, got {values!r}") from None
    if arr.shape != (length,):
        raise ValueError(f"expected {name} of shape ({length},), got {arr.shape}")
    return arr
