"""The streamer's optional torque guard: a candidate plan whose drive torques would exceed the limit is refused.

Off by default (``Streamer(..., torque=TorqueLimits(model, limit))`` or
``[stream] torque_guard = true`` turns it on). For every candidate plan that
has passed the range and assembly checks, the drive trajectory (θ, ω, α) is
taken from ruckig at the assembly check's samples and at every phase switch
of every drive's profile (where the jerk changes: the accelerations, and with
them the inertial torques, peak there; a drive's velocity peaks where its
acceleration crosses zero, at a switch too), and :mod:`rss_plan.dynamics`
gives the drive torques by inverse dynamics, each sample's pose from forward
kinematics warm-started at the nearest assembly-checked pose. A plan with
some ``|τ_i|`` above the drive's capacity (its limit, or with a no-load speed
the speed-torque line ``limit (1 - |ω_i| / no_load_speed_i)``) is refused
with :attr:`~.events.RejectReason.TORQUE_LIMIT`, naming the drive, the torque
and the capacity. Between those samples the torque is not bounded exactly:
the accelerations are linear there and the configuration moves at most
``check_step / 2``, so the excess is small, not zero.

Stops (on request, on a timeout or after an unsafe target velocity) are never
refused for torque: the only other choice is to keep moving.
"""

from __future__ import annotations

import numpy as np

from ...dynamics import DynamicsModel, drive_torques_from_drives, no_load_speeds, torque_capacity, torque_limits, torque_ratios
from ...platform.geometry import N_LEGS, Platform
from .events import Refusal, RejectReason

__all__ = ["TorqueGuard"]


class TorqueGuard:
    """Drive torques of candidate plans against torque limits.

    Parameters
    ----------
    platform : Platform
    model : DynamicsModel
    limit : array_like, shape (6,) or scalar
        Torque limits (stall torques, with ``no_load_speed``) [N·m].
    no_load_speed : array_like, shape (6,) or scalar, optional
        No-load speeds of the speed-torque line [rad/s].

    Raises
    ------
    TypeError
        ``model`` is not a :class:`DynamicsModel`.
    ValueError
        A limit or speed that is not positive and finite.

    Examples
    --------
    >>> from rss_plan.dynamics import PayloadBody
    >>> g = TorqueGuard(Platform.paper(), DynamicsModel(PayloadBody(1.0)), 0.5)
    >>> g.limit.tolist()[0], g.no_load_speed is None
    (0.5, True)
    """

    def __init__(self, platform: Platform, model: DynamicsModel, limit, no_load_speed=None):
        if not isinstance(model, DynamicsModel):
            raise TypeError(f"the torque guard needs a DynamicsModel, got {type(model).__name__}")
        self.platform = platform
        self.model = model
        self.limit = torque_limits(limit)
        self.no_load_speed = None if no_load_speed is None else no_load_speeds(no_load_speed)

    def check(self, trajectory, times, poses) -> Refusal | None:
        """The refusal of ``trajectory`` (a ruckig plan) for torque, or None.

        Parameters
        ----------
        trajectory
            The candidate (``at_time``, ``profiles``, ``duration``).
        times : sequence of float, length n
            The assembly check's sample times [s], increasing.
        poses : ndarray, shape (n, 6)
            The poses found there (x, y, z [mm], roll, pitch, yaw [rad]).
        """
        t = sorted({*times, *_switch_times(trajectory)})
        at = trajectory.at_time
        theta, omega, alpha = (np.array(x) for x in zip(*[at(x) for x in t]))
        guess = poses[np.minimum(np.searchsorted(times, t), len(poses) - 1)]
        try:
            tau = drive_torques_from_drives(self.platform, self.model, theta, omega, alpha, guess=(guess[:, :3], guess[:, 3:]))
        except ValueError as exc:  # a sample between the checked ones that forward kinematics cannot place
            return Refusal(RejectReason.TORQUE_LIMIT, f"its drive torques cannot be computed ({exc})")
        ratio = np.abs(tau) / self.limit if self.no_load_speed is None else torque_ratios(tau, omega, self.limit, self.no_load_speed)
        worst = int(ratio.argmax())
        k, i = divmod(worst, N_LEGS)
        if ratio[k, i] <= 1.0:
            return None
        capacity = float(torque_capacity(self.limit, self.no_load_speed, omega[k])[i])
        where = f"at +{t[k]:.3f} s of the move"
        line = "" if self.no_load_speed is None else f" at |omega| = {abs(omega[k, i]):.4g} rad/s on its speed-torque line"
        return Refusal(RejectReason.TORQUE_LIMIT, f"drive {i + 1} needs {abs(tau[k, i]):.4g} N·m {where}, over its limit "
                                                   f"{capacity:.4g} N·m{line}")


def _switch_times(trajectory) -> list[float]:
    """Times of every phase switch of every drive's ruckig profile (brake pre-phases included), within the plan."""
    out = []
    duration = trajectory.duration
    for profile in trajectory.profiles[0][:N_LEGS]:  # one section: the streamer plans no intermediate waypoints
        t = 0.0
        for dt in (*profile.brake.t, *profile.t):
            t += dt
            if 0.0 < t < duration:
                out.append(t)
    return out
