"""The streamer's ruckig backend: the only module of rss_plan that imports ruckig.

It plans the six drive angles directly with the drives' own velocity,
acceleration and jerk limits (time-optimal reaches and brakes to rest), and
gives what the guard needs to verify a plan: its profiles, packed for the
plan kernels (which find its exact position extrema and its samples for the
assembly check). Plans go out as ruckig ``Trajectory`` objects, used
elsewhere only through ``duration``, ``at_time`` and those profiles.
"""

from __future__ import annotations

import math
from array import array

import numpy as np
import ruckig

from ..._kernels import plan as _kp
from ...platform.geometry import N_LEGS, MotionLimits
from .events import Refusal, RejectReason

__all__ = ["Backend"]

_NO_BRAKE = [0.0] * (_kp.PW - _kp.PR_BJ - 1)


class Backend:
    """ruckig for the six drives at one control period.

    Parameters
    ----------
    period : float
        Control period [s].
    limits : MotionLimits
        Drive velocity, acceleration and jerk limits.
    check_step : float
        Largest drive travel between two samples of a plan [rad].
    """

    def __init__(self, period: float, limits: MotionLimits, check_step: float):
        self.period = period
        self.check_step = check_step
        self._amax = float(np.max(limits.acceleration))
        self._coarse_cycles = max(1, int(math.sqrt(2.0 * check_step / self._amax) / period))
        self.coarse_step = (
            self._coarse_cycles * period
        )  # H of samples() [s] before it divides the plan evenly
        self.bow = 0.25 * self._amax * self.coarse_step * self.coarse_step  # A H^2 / 4 [rad]
        self._otg = ruckig.Ruckig(N_LEGS, period)
        self._inp = ruckig.InputParameter(N_LEGS)
        self._inp.max_velocity = limits.velocity.tolist()
        self._inp.max_acceleration = limits.acceleration.tolist()
        self._inp.max_jerk = limits.jerk.tolist()
        self._inp.target_acceleration = [0.0] * N_LEGS
        self._control = self._inp.control_interface
        self._sync = self._inp.synchronization
        self._zeros = [0.0] * N_LEGS

    def _calculate(self, p, v, a, control, target_p, target_v, sync, min_duration=None):
        inp = self._inp
        inp.minimum_duration = min_duration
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
        except (ruckig.RuckigError, RuntimeError) as exc:  # invalid input, e.g. numbers ruckig cannot handle
            return Refusal(RejectReason.NO_PLAN, (str(exc).strip().splitlines() or [type(exc).__name__])[0])
        except (
            ValueError
        ) as exc:  # a result code the binding's Result enum lacks ("-101 is not a valid Result")
            return Refusal(RejectReason.NO_PLAN, f"no valid result: {exc}")
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            return Refusal(RejectReason.NO_PLAN, result.name)
        return trajectory

    def reach(self, p, v, a, target_p, target_v, *, synchronized: bool, min_duration: float | None = None):
        """Time-optimal trajectory from state (p, v, a) to ``target_p`` at ``target_v`` (lists, rad and s).

        Without synchronisation every drive ends its own profile and then keeps
        its target velocity. ``min_duration`` [s]: take at least this long
        (ruckig's minimum duration). Returns the trajectory, or a :class:`Refusal`.
        """
        sync = ruckig.Synchronization.Time if synchronized else ruckig.Synchronization.No
        return self._calculate(
            p, v, a, ruckig.ControlInterface.Position, target_p, target_v, sync, min_duration
        )

    def brake(self, p, v, a, *, synchronized: bool):
        """Jerk-limited brake from state (p, v, a) to zero velocity (time-optimal per drive unless
        synchronised)."""
        sync = ruckig.Synchronization.Time if synchronized else ruckig.Synchronization.No
        return self._calculate(p, v, a, ruckig.ControlInterface.Velocity, None, self._zeros, sync)

    @staticmethod
    def packed(trajectory) -> np.ndarray:
        """The six drives' profiles of ``trajectory`` as :mod:`rss_plan._kernels.plan` reads them, shape (6,
        PW) (:meth:`pack_rows` of every drive)."""
        out = np.empty((N_LEGS, _kp.PW))
        Backend.pack_rows(trajectory, out, 0, N_LEGS)
        return out

    @staticmethod
    def pack_rows(trajectory, out: np.ndarray, first: int, stop: int) -> None:
        """The profiles of drives ``first`` to ``stop - 1`` of ``trajectory`` into those rows of ``out`` (6,
        PW).

        The brake pre-profile's jerks, accelerations, velocities and positions
        are read only where it has a duration (they are not used otherwise).
        The numbers go through one ``array('d')`` (about half the cost of
        ``np.array`` on a list of Python floats).
        """
        flat = []
        # one section: the streamer plans no intermediate waypoints
        for q in trajectory.profiles[0][first:stop]:
            flat += q.t
            flat += q.j
            flat += q.a
            flat += q.v
            flat += q.p
            brake = q.brake
            duration = brake.duration
            flat += brake.t
            if duration > 0.0:
                flat += brake.j
                flat += brake.a
                flat += brake.v
                flat += brake.p
            else:
                flat += _NO_BRAKE
            flat.append(duration)
        out[first:stop] = np.frombuffer(array("d", flat)).reshape(stop - first, _kp.PW)

    @staticmethod
    def end(trajectory) -> np.ndarray:
        """Drive angles at the end of ``trajectory`` [rad], shape (6,)."""
        return np.asarray(trajectory.at_time(trajectory.duration)[0])

    def samples(self, trajectory, start) -> tuple[list[float], np.ndarray]:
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
