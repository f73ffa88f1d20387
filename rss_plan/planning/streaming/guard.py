"""The streamer's guard: nothing is sent that leaves the drive range or the platform's assembly.

A target is checked where it is (range, assembly on the platform's branches,
singularity margins, velocity limit) and every candidate plan along the way
(the plan's exact position extrema against the range, from its profiles; forward kinematics of
samples along it, each warm-started from the one before, with the compiled
``_kernels.chain``, and with the torque guard the drive torques, all in one
walk of the plan in time order that stops at the first failing sample).
:func:`check_configurations` is the same assembly check for any sequence of
drive configurations.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..._kernels import chain as _kc
from ..._kernels import kernel_input
from ..._kernels import plan as _kp
from ...kinematics.core import LegStatus, _characteristic_length  # mean |B~_i|, the Jacobian's length scale
from ...platform.geometry import N_LEGS, MotionLimits, Platform
from .backend import Backend
from .events import ConfigStatus, Refusal, RejectReason

__all__ = ["ConfigCheck", "check_configurations", "Guard", "Target"]

log = logging.getLogger(__name__)

_RANGE_TOL = 1e-9  # rad: ruckig lands on an in-range target to rounding, no more
_SAMPLE_TOL = (
    1e-4  # mm: closure tolerance of intermediate plan samples (the margins keep Newton well conditioned)
)


def _chain_params(length, tol, sample_tol, max_iter, min_crank, min_platform, sign, all_poses) -> np.ndarray:
    params = np.empty(8)
    params[_kc.P_LENGTH], params[_kc.P_TOL], params[_kc.P_SAMPLE_TOL], params[_kc.P_MAX_ITER] = (
        length,
        tol,
        sample_tol,
        max_iter,
    )
    params[_kc.P_COS_CRANK] = math.cos(min(float(min_crank), math.pi / 2))
    params[_kc.P_PLATFORM], params[_kc.P_SIGN], params[_kc.P_ALL_POSES] = (
        min_platform,
        sign,
        1.0 if all_poses else 0.0,
    )
    return params


class ConfigCheck(NamedTuple):
    """The result of :func:`check_configurations`.

    Attributes
    ----------
    first_bad : int
        Index of the first configuration that fails, -1 if none does.
    status : ConfigStatus
        Why it fails (``OK`` if none does).
    poses : ndarray, shape (n, 6)
        The poses the configurations before ``first_bad`` assemble: x, y, z [mm], roll, pitch, yaw [rad]
        (NaN from ``first_bad`` on).
    margins : ndarray, shape (n, 2)
        Their crank-rod margin [rad] and platform margin (Hadamard ratio) [-] (NaN from ``first_bad`` on).
    """

    first_bad: int
    status: ConfigStatus
    poses: np.ndarray
    margins: np.ndarray


def check_configurations(
    platform: Platform, theta, guess, *, min_crank_rod_margin: float = 0.0, min_platform_margin: float = 0.0
) -> ConfigCheck:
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
    ConfigCheck
        The first configuration that fails and why, and the poses and margins of those before it.

    Raises
    ------
    ValueError
        Wrong shapes or a non-finite guess.

    Examples
    --------
    >>> from rss_plan import ik
    >>> p = Platform.paper()
    >>> path = ik(p, [[0, 0, 250.0], [5.0, 0, 252.0]]).theta
    >>> check = check_configurations(p, path, [0, 0, 250, 0, 0, 0])
    >>> check.first_bad, check.status.name, np.round(check.poses[-1, :3], 6).tolist()
    (-1, 'OK', [5.0, 0.0, 252.0])
    """
    theta = np.ascontiguousarray(theta, dtype=float)
    if theta.ndim != 2 or theta.shape[1] != N_LEGS:
        raise ValueError(f"expected drive configurations of shape (n, 6), got {theta.shape}")
    guess = np.array(guess, dtype=float)  # a writable copy: the one compiled chain
    if guess.shape != (6,) or not np.isfinite(guess).all():
        raise ValueError(f"expected a finite guess pose of shape (6,), got {guess!r}")
    poses = np.full((len(theta), 6), np.nan)
    margins = np.full((len(theta), 2), np.nan)
    params = _chain_params(
        _characteristic_length(platform),
        1e-10,
        1e-10,
        60,
        min_crank_rod_margin,
        min_platform_margin,
        0.0,
        True,
    )
    bad, code, _ = _kc.chain(platform.legs, theta, guess, params, poses, margins)
    if bad >= 0:
        poses[bad:] = np.nan
        margins[bad:] = np.nan
    return ConfigCheck(int(bad), ConfigStatus(int(code)), poses, margins)


@dataclass(frozen=True, eq=False)
class Target:
    """A checked target: where it is in drive space and pose space, and what to do past it."""

    theta: np.ndarray  # (6,) drive angles [rad]
    omega: np.ndarray  # (6,) drive rates at the target [rad/s]
    pose: np.ndarray  # (6,) x, y, z, roll, pitch, yaw of the target
    sign: float  # sign of the rod wrench determinant there (the assembly mode)
    tag: object
    moving: bool  # has a velocity: a brake past it follows
    theta_list: list
    omega_list: list
    min_duration: float | None = None  # the reach takes at least this long [s] (None: time-optimal)

    def at_rest(self) -> Target:
        """The same target with zero velocity."""
        zeros = [0.0] * N_LEGS
        return Target(
            self.theta,
            np.zeros(N_LEGS),
            self.pose,
            self.sign,
            self.tag,
            False,
            self.theta_list,
            zeros,
            self.min_duration,
        )


class Plan(NamedTuple):
    """A ruckig plan with its per-drive profiles packed for :mod:`rss_plan._kernels.plan` (Backend.packed)."""

    trajectory: object
    prof: np.ndarray  # (6, PW)

    @property
    def duration(self) -> float:
        return self.trajectory.duration


class PlanCheck(NamedTuple):
    """The outcome of :meth:`Guard.check_plan`."""

    refusal: (
        Refusal | None
    )  # PLAN_LOSES_ASSEMBLY or TORQUE_LIMIT at the first sample that fails (None: passes)
    end_pose: np.ndarray  # (6,) pose at the end of the plan (the start pose when it fails)
    end_sign: float


def unsafe_brake(why: str | Refusal) -> str:
    """Why a brake past a target is not safe, as the ADJUSTED event says it: a range violation (text), or
    the refusal of its check (the detail of a lost assembly, else the message)."""
    if isinstance(why, str):
        return f"it would leave the drive range: {why}"
    return why.detail if why.cause is RejectReason.PLAN_LOSES_ASSEMBLY else why.text


class PlanWalk:
    """A plan's check in progress (:meth:`Guard.start_check`): its kernel state, parameters and outputs."""

    __slots__ = ("guard", "torque_args", "params", "walk", "pose", "sign", "plan", "size", "end_pose", "out")

    def __init__(self, guard, torque_args, params, walk, pose, sign, plan, size):
        self.guard = guard  # the TorqueGuard, or None for the assembly check only
        self.torque_args = torque_args
        self.params = params
        self.walk = walk  # the kernel's state (rss_plan._kernels.plan.walk_start)
        self.pose = pose
        self.sign = sign
        self.plan = plan
        self.size = size  # at most how many samples the check walks (rss_plan._kernels.plan.check_size)
        self.end_pose = np.empty(6)
        self.out = np.empty(8)


class Guard:
    """Range and assembly checks of targets, plans and setpoints for one platform.

    Parameters
    ----------
    platform : Platform
    limits : MotionLimits
    backend : Backend
        Samples the plans to check.
    min_crank_rod_margin, min_platform_margin : float
        As for :func:`check_configurations`.
    max_move : float
        Longest plan accepted [s] (a bound on the output a target can cause).
    """

    def __init__(
        self,
        platform: Platform,
        limits: MotionLimits,
        backend: Backend,
        min_crank_rod_margin: float,
        min_platform_margin: float,
        max_move: float = 600.0,
    ):
        self.platform = platform
        self.max_move = max_move
        self.limits = limits
        self.backend = backend
        self.min_crank_rod_margin = min_crank_rod_margin
        self.min_platform_margin = min_platform_margin
        self.lo = platform.drive_limits[:, 0].copy()
        self.hi = platform.drive_limits[:, 1].copy()
        self.range_min, self.range_max = float(self.lo.max()), float(self.hi.min())
        self._vmax_list = (limits.velocity * (1 + 1e-12)).tolist()
        self._lo_list = (self.lo - _RANGE_TOL).tolist()
        self._hi_list = (self.hi + _RANGE_TOL).tolist()
        self._legs = platform.legs
        length = _characteristic_length(platform)
        self._params = _chain_params(
            length, 1e-10, _SAMPLE_TOL, 60, min_crank_rod_margin, min_platform_margin, 0.0, False
        )
        self._one_theta = np.empty((1, N_LEGS))
        self._leg_status = np.empty(N_LEGS, dtype=np.int8)
        self._zero_twist = np.zeros(6)
        self.one_pose = np.empty((1, 6))  # the pose found by the last config() or target check
        self._one_margin = np.empty((1, 2))
        self.torque = (
            None  # an optional TorqueGuard (.torque_guard): candidate plans are refused for torque too
        )
        self._no_torque = (
            np.zeros((N_LEGS, 5)),
            np.zeros(16),
            np.ones(N_LEGS),
            np.zeros(N_LEGS),
            np.empty(8),
        )
        for a in self._no_torque[2:4]:  # as a TorqueGuard's limit and speeds: one compiled verify, not two
            a.setflags(write=False)
        self._grid = np.array([backend.coarse_step, backend.bow, backend.check_step])
        self._end_pose = np.empty(6)
        self._extrema = np.empty((N_LEGS, 2))
        # the per-cycle check of a setpoint: one configuration, to fk's tolerance, from the last pose
        self.cycle_params = self._params.copy()
        self.cycle_params[_kc.P_MAX_ITER] = 30

    # ----------------------------------------------------------- one configuration
    def config(self, theta, guess, sign, max_iter=60):
        """Assembly of one configuration: (first_bad, code, sign), the pose in :attr:`one_pose`."""
        self._one_theta[0] = theta
        params = self._params
        params[_kc.P_SIGN] = sign
        params[_kc.P_MAX_ITER] = max_iter
        params[_kc.P_SAMPLE_TOL] = 1e-10
        # a writable copy, as pose_target's pose: one compiled chain for both
        guess = np.array(guess)
        return _kc.chain(self._legs, self._one_theta, guess, params, self.one_pose, self._one_margin)

    def _margin_refusal(self, code) -> Refusal:
        code = ConfigStatus(int(code))
        if code == ConfigStatus.CRANK_ROD_SINGULAR:
            crank = float(np.degrees(self.min_crank_rod_margin))
            return Refusal(
                RejectReason.NEAR_SINGULARITY,
                f"a crank-rod singularity: crank-rod margin below {crank:.3g} deg",
            )
        if code == ConfigStatus.PLATFORM_SINGULAR:
            return Refusal(
                RejectReason.NEAR_SINGULARITY,
                f"a platform singularity: platform margin below {self.min_platform_margin:.3g}",
            )
        return Refusal(RejectReason.UNREACHABLE, code.reason)

    # ------------------------------------------------------------------ targets
    def _finish(self, theta, omega, pose, sign, tag):
        omega_list = omega.tolist()
        for i, (w, vmax) in enumerate(zip(omega_list, self._vmax_list)):
            if abs(w) > vmax:
                detail = f"drive {i + 1} |omega| = {abs(w):.6g} > {self.limits.velocity[i]:.6g} rad/s"
                return None, Refusal(RejectReason.VELOCITY_LIMIT, detail)
        theta_list = theta.tolist()
        for arr in (theta, omega, pose):
            arr.setflags(write=False)
        return Target(theta, omega, pose, sign, tag, any(omega_list), theta_list, omega_list), None

    def pose_target(self, pose, twist, tag):
        """The target at ``pose`` (6,) moving with ``twist`` (6,) or None: (Target, None) or (None,
        Refusal)."""
        pose = np.array(pose, dtype=float)  # a writable copy, however it came: one compiled target kernel
        if not all(map(math.isfinite, pose.tolist())):  # NaN or inf (not their sum: 1e308 + 1e308 is inf)
            return None, Refusal(RejectReason.NON_FINITE, "the pose")
        if twist is None:
            twist = self._zero_twist
        else:
            twist = np.asarray(twist, dtype=float)
            if not all(map(math.isfinite, twist.tolist())):
                return None, Refusal(RejectReason.NON_FINITE, "the velocity")
        theta = np.empty(N_LEGS)
        omega = np.zeros(N_LEGS)
        params = self._params
        params[_kc.P_SIGN] = 0.0
        params[_kc.P_MAX_ITER] = 60
        params[_kc.P_SAMPLE_TOL] = 1e-10
        status = self._leg_status
        ik_ok, bad, code, sign = _kc.target(
            self._legs, pose, twist, params, theta, status, omega, self.one_pose, self._one_margin
        )
        if not ik_ok:
            i = int(np.argmax(status != LegStatus.OK))
            leg = LegStatus(int(status[i]))
            if leg in (LegStatus.BELOW_LIMIT, LegStatus.ABOVE_LIMIT):
                detail = (
                    f"leg {i + 1} {leg.reason} (theta = {theta[i]:.6g} rad, range [{self.lo[i]:.6g},"
                    f" {self.hi[i]:.6g}])"
                )
                return None, Refusal(RejectReason.OUT_OF_RANGE, detail)
            return None, Refusal(RejectReason.UNREACHABLE, f"leg {i + 1} {leg.reason}")
        if bad >= 0:
            return None, self._margin_refusal(code)
        return self._finish(theta, omega, self.one_pose[0].copy(), sign, tag)

    def theta_target(self, theta, omega, tag, guess):
        """The target at drive angles ``theta`` with rates ``omega`` (or None), its pose found from
        ``guess``."""
        theta = np.array(theta, dtype=float)  # a copy: it is made read-only
        if not np.isfinite(theta).all():
            return None, Refusal(RejectReason.NON_FINITE, "theta")
        low, high = theta < self.lo, theta > self.hi
        if low.any() or high.any():
            i = int(np.argmax(low | high))
            side = "below the lower" if low[i] else "above the upper"
            detail = (
                f"drive {i + 1} theta = {theta[i]:.6g} rad is {side} drive limit [{self.lo[i]:.6g},"
                f" {self.hi[i]:.6g}]"
            )
            return None, Refusal(RejectReason.OUT_OF_RANGE, detail)
        bad, code, sign = self.config(theta, guess, 0.0)
        if bad >= 0:
            return None, self._margin_refusal(code)
        pose = self.one_pose[0].copy()
        omega = np.zeros(N_LEGS) if omega is None else np.array(omega, dtype=float)
        if not np.isfinite(omega).all():
            return None, Refusal(RejectReason.NON_FINITE, "omega")
        return self._finish(theta, omega, pose, sign, tag)

    # -------------------------------------------------------------------- plans
    def range_violation(self, plan: Plan) -> str | None:
        """Where ``plan`` leaves the drive range (``None`` if it does not), from its exact extrema.

        The extrema are the setpoints' own (:func:`rss_plan._kernels.plan.extrema`
        on the packed profiles: at the phase switches and where a phase's
        velocity crosses zero), not ruckig's ``position_extrema``: ruckig
        0.19 reports some narrower than its own ``at_time`` (a velocity that
        crosses zero in a phase without jerk), and 0 within those of a brake.
        """
        _kp.extrema(plan.prof, plan.duration, self._extrema)
        for i, ((low, high), lo, hi) in enumerate(zip(self._extrema.tolist(), self._lo_list, self._hi_list)):
            if low < lo:
                return f"drive {i + 1} would reach {low:.6g} rad < {self.lo[i]:.6g}"
            if high > hi:
                return f"drive {i + 1} would reach {high:.6g} rad > {self.hi[i]:.6g}"
        return None

    def check_plan(self, plan: Plan, pose, sign, start, torque: bool = False) -> PlanCheck:
        """Assembly (and, with ``torque`` and a torque guard, drive torques) along ``plan`` from ``pose`` (6,)
        with determinant ``sign``, starting at drive angles ``start``.

        One compiled call (:func:`rss_plan._kernels.plan.verify`) walks the
        plan's samples (the rule of :meth:`Backend.samples`) in time order:
        the chain at each, and with the torque guard the drive torques at
        each and at every phase switch before it; the first sample that fails
        refuses the plan, so that a refusal costs no more than the plan up to
        it. (:meth:`start_check` is the same walk spread over several calls.)
        """
        params = self._plan_params(self._params, sign)
        guard = self.torque if torque else None
        model, body, limit, no_load, out = self._no_torque if guard is None else guard.kernel_args
        bad, code, t_bad, end_sign, tq_code, tq_k = _kp.verify(
            self._legs,
            plan.prof,
            plan.duration,
            np.array(start, dtype=float),  # a writable copy, however it came: one compiled verify
            self._grid,
            kernel_input(pose),  # read-only, as the running pose is
            params,
            guard is not None,
            model,
            body,
            limit,
            no_load,
            self._end_pose,
            out,
        )
        return self._outcome(
            guard, out, pose, sign, bad, code, t_bad, end_sign, tq_code, tq_k, self._end_pose
        )

    @staticmethod
    def _plan_params(params: np.ndarray, sign: float) -> np.ndarray:
        """``params`` (the chain's, ``P_*``) set for a plan's check from determinant ``sign``."""
        params[_kc.P_SIGN] = sign
        params[_kc.P_MAX_ITER] = 30
        params[_kc.P_SAMPLE_TOL] = _SAMPLE_TOL
        return params

    def _outcome(
        self, guard, out, pose, sign, bad, code, t_bad, end_sign, tq_code, tq_k, end_pose
    ) -> PlanCheck:
        if bad >= 0:
            detail = f"at +{t_bad:.3f} s of the move: {ConfigStatus(int(code)).reason}"
            return PlanCheck(Refusal(RejectReason.PLAN_LOSES_ASSEMBLY, detail), pose, sign)
        if guard is not None and tq_code != _kp.TQ_OK:
            return PlanCheck(guard.refusal(tq_code, tq_k, out), pose, sign)
        return PlanCheck(None, end_pose.copy(), end_sign)

    def start_check(self, plan: Plan, pose, sign, start, torque: bool = False) -> PlanWalk:
        """:meth:`check_plan`'s walk of ``plan``, to be done a few samples at a time by :meth:`check_steps`.

        The walk owns its parameters and outputs: other checks may run
        between its steps.
        """
        params = self._plan_params(self._params.copy(), sign)
        guard = self.torque if torque else None
        model, body, limit, no_load, _ = self._no_torque if guard is None else guard.kernel_args
        walk = np.empty(_kp.WALK_N)
        pose = kernel_input(pose)
        start = np.array(start, dtype=float)
        torque = guard is not None
        _kp.walk_start(plan.prof, plan.duration, start, pose, params, torque, walk)
        size = _kp.check_size(plan.prof, plan.duration, start, self._grid, torque)
        return PlanWalk(guard, (model, body, limit, no_load), params, walk, pose, sign, plan, size)

    def check_steps(self, walk: PlanWalk, budget: int) -> PlanCheck | None:
        """Go on with ``walk`` for about ``budget`` samples (:func:`rss_plan._kernels.plan.walk_steps`): its
        :class:`PlanCheck` once it is over, else None."""
        model, body, limit, no_load = walk.torque_args
        plan = walk.plan
        done, bad, code, t_bad, end_sign, tq_code, tq_k = _kp.walk_steps(
            self._legs,
            plan.prof,
            plan.duration,
            self._grid,
            walk.params,
            walk.guard is not None,
            model,
            body,
            limit,
            no_load,
            walk.walk,
            walk.end_pose,
            walk.out,
            budget,
        )
        if not done:
            return None
        return self._outcome(
            walk.guard,
            walk.out,
            walk.pose,
            walk.sign,
            bad,
            code,
            t_bad,
            end_sign,
            tq_code,
            tq_k,
            walk.end_pose,
        )

    # ---------------------------------------------------------- verified plans
    def plan(self, trajectory) -> Plan:
        """``trajectory`` with its profiles packed for the plan kernels."""
        return Plan(trajectory, self.backend.packed(trajectory))

    def reach(self, state, pose, sign, target: Target):
        """A verified plan from ``state`` (p, v, a: lists or arrays, at ``pose`` with ``sign``) to ``target``.

        Returns ``(plan, None)`` or ``(None, Refusal)``. A candidate that
        overshoots the drive range is retried without synchronisation (each
        drive time-optimal on its own), which suits only a target at rest: a
        drive that ends its profile early keeps its target velocity. With a
        torque guard (:attr:`torque`) a candidate over the torque limit is
        refused like one that leaves the range. At most two candidates, each
        checked up to its first failing sample (:meth:`check_plan`).
        """
        p, v, a = state
        refusal = None
        for synchronized in (True,) if target.moving else (True, False):
            trajectory = self.backend.reach(
                p,
                v,
                a,
                target.theta_list,
                target.omega_list,
                synchronized=synchronized,
                min_duration=target.min_duration,
            )
            if isinstance(trajectory, Refusal):
                refusal = trajectory
                continue
            if trajectory.duration > self.max_move:
                return None, Refusal(
                    RejectReason.PLAN_TOO_LONG, f"{trajectory.duration:.6g} s > {self.max_move:g} s"
                )
            plan = self.plan(trajectory)
            out = self.range_violation(plan)
            if out:
                refusal = Refusal(RejectReason.PLAN_LEAVES_RANGE, out)
                continue
            check = self.check_plan(plan, pose, sign, p, torque=True)
            if check.refusal is None:
                return plan, None
            if check.refusal.cause is RejectReason.PLAN_LOSES_ASSEMBLY:
                refusal = check.refusal
                break  # another synchronisation takes much the same path
            if (
                refusal is None or refusal.cause is not RejectReason.TORQUE_LIMIT
            ):  # name the first candidate's
                refusal = check.refusal
        return None, refusal

    def brake_past(self, target: Target):
        """The brake from a target's state (theta, omega, 0) to rest, and why it is not safe (``None`` if it
        is): ``(plan or None, reason)``."""
        brake = self.brake_trajectory(target)
        if isinstance(brake, Refusal):
            return None, brake.text
        plan = self.plan(brake)
        out = self.range_violation(plan)
        if out:
            return plan, unsafe_brake(out)
        refusal = self.check_plan(plan, target.pose, target.sign, target.theta, torque=True).refusal
        return plan, None if refusal is None else unsafe_brake(refusal)

    def brake_trajectory(self, target: Target):
        """The brake from a target's state (theta, omega, 0) to rest, each drive time-optimal: a ruckig
        trajectory or a :class:`Refusal`."""
        return self.backend.brake(target.theta_list, target.omega_list, [0.0] * N_LEGS, synchronized=False)

    def brake_now(self, state, pose, sign) -> Plan | None:
        """A verified jerk-limited brake to rest from ``state`` (per drive time-optimal, else synchronised),
        or None."""
        p, v, a = state
        for synchronized in (False, True):
            trajectory = self.backend.brake(p, v, a, synchronized=synchronized)
            if isinstance(trajectory, Refusal):
                continue
            plan = self.plan(trajectory)
            out = self.range_violation(plan)
            if out is None:
                refusal = self.check_plan(plan, pose, sign, p).refusal
                if refusal is None:
                    return plan
            log.warning(
                "brake with %s synchronisation rejected: %s",
                "Time" if synchronized else "No",
                out or refusal.detail,
            )
        return None
