"""The streamer's state machine: the motion state, the queue of verified plan segments, and what runs next.

It decides between the active target, a deferred one, the brake past a
target's velocity and a stop, advances one control cycle at a time, and
queues the events the caller reports. :class:`~.streamer.Streamer` is its
public front end; the checks are the guard's and the trajectories the
backend's.
"""

from __future__ import annotations

import logging
from typing import NamedTuple

import numpy as np

from ..._kernels import plan as _kp
from ...platform.geometry import N_LEGS
from .events import (
    ConfigStatus,
    EventKind,
    Refusal,
    RejectReason,
    Setpoint,
    StopReason,
    StreamEvent,
    StreamStatus,
    TargetStatus,
    Verdict,
)
from .guard import Guard, Plan, Target

__all__ = ["Motion"]

log = logging.getLogger(__name__)


class _Segment(NamedTuple):
    plan: Plan  # a checked plan (its trajectory and packed profiles)
    start: float  # absolute time [s]
    duration: float
    end_theta: np.ndarray


class Motion:
    """The running motion of a streamer, at rest on ``start`` at t = 0.

    Parameters
    ----------
    guard : Guard
        Checks targets and plans; its backend plans them.
    period : float
        Control period [s].
    start : Target
        The initial rest state.
    target_timeout : float
        Brake when no valid target came for this long [s].
    retry_cycles : int
        Retry a deferred target every this many cycles (and at rest).
    """

    def __init__(self, guard: Guard, period: float, start: Target, target_timeout: float, retry_cycles: int):
        self.guard = guard
        self.period = period
        self.target_timeout = target_timeout
        self.retry_cycles = retry_cycles
        self.k = 0
        self._set_rest(start.theta.copy())
        self._pose = start.pose.copy()
        self._sign = start.sign
        self._segments: list[_Segment] = []
        self.target = start  # the last accepted target
        self.pending: Target | None = None  # a deferred target
        self._pending_since = 0
        self._brake_todo: Target | None = None  # an accepted moving target whose brake is not yet planned
        self._brake_at = 0
        self.stop_requested = False
        self._braking = False
        self.status = StreamStatus.IDLE
        self._last_valid = 0.0
        self.events: list[StreamEvent] = []
        self.setpoint = self._make_setpoint(True)

    @property
    def time(self) -> float:
        """Time of the current setpoint [s]."""
        return self.k * self.period

    @property
    def pose(self) -> np.ndarray:
        """Pose of the current setpoint (6,)."""
        return self._pose

    def _event(self, kind: EventKind, tag=None, reason: str = "", cause=None) -> None:
        self.events.append(StreamEvent(self.time, kind, tag, reason, cause))

    def _at_rest(self) -> bool:
        return not self._segments

    def _state(self):
        return self._p.tolist(), self._v.tolist(), self._a.tolist()

    def _set_rest(self, theta: np.ndarray) -> None:
        self._p, self._v, self._a = theta, np.zeros(N_LEGS), np.zeros(N_LEGS)

    # ----------------------------------------------------------------- targets
    def offer(self, target: Target | None, refusal: Refusal | None, tag) -> Verdict:
        """The verdict on a checked target (``target`` None: refused with ``refusal``)."""
        if target is None:
            return Verdict.refused(TargetStatus.REJECTED, refusal, tag)
        self._last_valid = self.time
        if self.pending is not None:
            self._event(EventKind.SUPERSEDED, self.pending.tag, "a newer target came")
            self.pending = None
        refusal = self._activate(target)
        if refusal is None:
            return Verdict(TargetStatus.ACCEPTED, tag=tag, theta=target.theta)
        if self._at_rest():  # waiting would not help: from rest is the best start there is
            return Verdict.refused(TargetStatus.REJECTED, refusal, tag, target.theta)
        self.pending = target
        self._pending_since = self.k
        return Verdict.refused(TargetStatus.DEFERRED, refusal, tag, target.theta)

    def _activate(self, target: Target) -> Refusal | None:
        plan, refusal = self.guard.reach(self._state(), self._pose, self._sign, target)
        if plan is None:
            return refusal
        self._segments = [_Segment(plan, self.time, plan.duration, target.theta)]
        self.target = target
        self._brake_todo = target if target.moving else None
        # The brake past a moving target is planned and checked in the next cycle's step() (so its
        # cost falls in another cycle than the submission's), or in this cycle's if the reach is
        # too short for that.
        self._brake_at = self.k + 1 if plan.duration > 2.5 * self.period else self.k
        self._braking = False
        self.status = StreamStatus.MOVING
        return None

    def _retry_pending(self) -> None:
        target = self.pending
        refusal = self._activate(target)
        if refusal is None:
            self.pending = None
            self._event(EventKind.ACTIVATED, target.tag)
        elif self._at_rest():
            self.pending = None
            self._event(EventKind.REJECTED, target.tag, refusal.text, refusal.cause)

    # ------------------------------------------------------------------ brakes
    def _attach_brake(self) -> None:
        """Plan and check the brake past the active target's velocity.

        It runs in the control cycle after the one that accepted the target
        (the second ``step()`` after the submission), long before the reach
        ends. If the brake is not safe, the motion is re-planned to stop on
        the target instead, or (if even that fails) brakes now.
        """
        target, self._brake_todo = self._brake_todo, None
        brake, reason = self.guard.brake_past(target)
        reach = self._segments[0]

        def attach():
            self._segments.append(
                _Segment(
                    brake,
                    reach.start + reach.duration,
                    brake.duration,
                    self.guard.backend.end(brake.trajectory),
                )
            )

        if reason is None:
            attach()
            return
        at_rest = target.at_rest()
        plan, refusal = self.guard.reach(self._state(), self._pose, self._sign, at_rest)
        message = f"the brake past the target velocity is not safe ({reason}): "
        if plan is not None:
            self._segments = [_Segment(plan, self.time, plan.duration, at_rest.theta)]
            self.target = at_rest
            self._event(EventKind.ADJUSTED, target.tag, message + "stopping on the target instead")
            return
        self._event(
            EventKind.ADJUSTED,
            target.tag,
            message + f"nor can it stop on the target ({refusal.text}): braking now",
        )
        if not self.brake(StopReason.UNSAFE_VELOCITY) and brake is not None:
            # Nothing verified is left: keep the motion continuous and within the drive
            # limits with the brake past the target; the per-cycle check reports faults.
            log.error(
                "no safe way to stop past target %r: braking past it unverified (%s)", target.tag, reason
            )
            attach()

    def brake(self, why: StopReason) -> bool:
        """Begin a verified jerk-limited stop; False when none was found (the running plan goes on)."""
        if self.pending is not None:
            refusal = Refusal(RejectReason.DROPPED_BY_STOP, why.value)
            self._event(EventKind.REJECTED, self.pending.tag, refusal.text, refusal.cause)
            self.pending = None
        if self._at_rest():
            self._braking = False
            return True
        self._event(EventKind.STOPPING, None, why.value, why)
        self._braking = True
        self.status = StreamStatus.STOPPING
        plan = self.guard.brake_now(self._state(), self._pose, self._sign)
        if plan is None:
            # The running plan is verified and ends at rest (or gets its brake past its target soon).
            log.warning("no verified brake from the current state; the running plan goes on")
            return False
        self._segments = [_Segment(plan, self.time, plan.duration, self.guard.backend.end(plan.trajectory))]
        self._brake_todo = None
        return True

    def request_stop(self) -> None:
        """A stop request: brake now; refuse targets until :meth:`resume`."""
        self.stop_requested = True
        self.brake(StopReason.REQUEST)
        if not self._braking:
            self.status = StreamStatus.STOPPED

    def resume(self) -> None:
        """End a stop request (and restart the target timeout)."""
        if self.stop_requested:
            self.stop_requested = False
            self._event(EventKind.RESUMED)
        self._last_valid = self.time

    # ------------------------------------------------------------------ cycles
    def step(self) -> Setpoint:
        """Advance one control period; its setpoint."""
        if self.pending is not None and (
            self._at_rest() or self.k - self._pending_since >= self.retry_cycles
        ):
            self._pending_since = self.k
            self._retry_pending()
        if self._brake_todo is not None and self.k >= self._brake_at:  # before the reach can end
            self._attach_brake()
        if not self._braking and not self._at_rest() and self.time - self._last_valid >= self.target_timeout:
            self.brake(StopReason.TIMEOUT)
        self.k += 1
        assembled = True
        if self._segments:
            assembled = self._advance()
            if not self._segments:
                if self._braking:
                    self._braking = False
                    self.status = StreamStatus.STOPPED
                    self._event(EventKind.STOPPED)
                else:
                    self.status = StreamStatus.IDLE
                    self._event(EventKind.SETTLED, self.target.tag)
        self.setpoint = self._make_setpoint(assembled)
        return self.setpoint

    def _advance(self) -> bool:
        """The drive state at the current time, from the segment it falls in (at rest after the last), and
        the per-cycle assembly check of it, warm-started from the last pose: False (and a FAULT event) if it
        fails."""
        t = self.time
        del self._segments[: self._segment_at(t)]
        out = np.empty((4, N_LEGS))
        code, sign, ended = self._cycle_at(self._segments[0], t, out)
        if ended:  # at rest on the last segment's end
            self._segments = []
        self._p, self._v, self._a, pose = out
        if code == 0:
            self._pose = pose
            self._sign = sign
            return True
        code = ConfigStatus(int(code))
        self._event(EventKind.FAULT, None, code.reason, code)
        log.error("setpoint at t = %.6f s failed the assembly check: %s", self.time, code.reason)
        return False

    def _segment_at(self, t: float) -> int:
        """The index of the segment that time ``t`` [s] falls in (the last one after them all)."""
        segments = self._segments
        i = 0
        while t - segments[i].start >= segments[i].duration and i < len(segments) - 1:
            i += 1
        return i

    def _cycle_at(self, seg: _Segment, t: float, out: np.ndarray):
        """The cycle kernel at time ``t`` [s] of ``seg`` into ``out`` (4, 6), from the current pose and sign:
        ``(code, sign, ended)``, ``ended`` when ``t`` is past the segment (the state its end at rest)."""
        at = t - seg.start
        ended = at >= seg.duration
        if ended:
            out[0] = seg.end_theta
            at = -1.0
        guard = self.guard
        code, sign = _kp.cycle(
            guard.platform.legs,
            seg.plan.prof,
            seg.duration,
            at,
            guard.lo,
            guard.hi,
            self._pose,
            guard.cycle_params,
            self._sign,
            out,
        )
        return code, sign, ended

    def _make_setpoint(self, assembled: bool) -> Setpoint:
        # The state arrays are replaced, never written, after this: views are safe.
        for arr in (self._p, self._v, self._a, self._pose):
            arr.setflags(write=False)
        return Setpoint(
            self.time, self._p, self._v, self._a, self._pose[:3], self._pose[3:], self.status, assembled
        )
