"""Checks spread over the control cycles: the streamer's real-time mode (``Streamer(samples_per_cycle=n)``).

In the default mode a target is planned and checked in the cycle of its
submission, and its verdict is returned: such a cycle costs what the
target's plans cost, up to a millisecond and more with the torque guard.
Here the submission only checks the target where it is (range, assembly,
margins, velocity: refused at once, as before) and answers ``CHECKING``;
:meth:`DeferredMotion.step` makes and checks its plans, one piece of work a
control cycle:

1. the reach from the state the running motion will be in at a switch cycle
   some cycles ahead (ruckig), the packing of its profiles (half the drives a
   cycle, the range check with the second half), the start of its assembly
   and torque check, then that check, ``samples_per_cycle`` samples a
   cycle. The candidates are the default mode's: synchronised, then, for a
   target at rest, not;
2. for a moving target, the brake past it, in the same pieces; when that
   brake is not safe, the target becomes the same pose at rest ("stopping on
   the target instead", an ``ADJUSTED`` event) and its reach is planned again;
3. at the switch cycle the motion goes on with the verified reach and brake
   (an ``ACTIVATED`` event). When the checks are not done by then, the reach
   is planned again from a later switch cycle: at once when the check's
   size (``rss_plan._kernels.plan.check_size``) shows it cannot be done in
   time (or, when the switch would come so late that a new plan is ready
   sooner, earlier), else when the switch cycle comes (its lead doubles). A
   new target's lead is the least of what the last five reaches took from
   their planning to their check's end (as its size bounds it), with (for a
   moving target) the median of what the last five brakes took, and one
   cycle more, each stretched by the cycles the job rested of late; the
   target timeout does not run while a target is being checked, and runs
   again from its switch.

The running motion is verified to its end (reach and brake), so the motion
never runs on anything unchecked while a target waits. One target is worked
on at a time; a newer target replaces one waiting behind it (``SUPERSEDED``)
but not the one being worked on, so that a stream faster than its checks
still moves. A target whose plans are all refused is retried every
``retry_cycles`` while the motion moves, and dropped (``REJECTED`` with the
reason) once it is at rest or a newer target waits, as a deferred target is
in the default mode. A stop drops both (``REJECTED``, ``DROPPED_BY_STOP``).

The bound on a cycle's cost, whatever the target: one piece of work, which
is one ruckig calculation, the packing of three drives' profiles (with the
range check after the last three), a check's start, or at most
``samples_per_cycle`` samples of a check (chain rows and torque samples,
plus the torque samples of one row: at most one per phase switch). A cycle in which targets were submitted has
done their checks where they are instead (but the job never rests two
cycles running). The cost of a refusal is the pieces up to its first
failing sample; the price of the bound is latency: the motion switches onto
a target some cycles after its submission (about 30 at 1 kHz with the
torque guard and ``samples_per_cycle = 6``).
"""

from __future__ import annotations

import collections
import logging
import math

import numpy as np

from ..._kernels import plan as _kp
from ...platform.geometry import N_LEGS
from .events import EventKind, Refusal, RejectReason, StreamStatus, TargetStatus, Verdict
from .guard import Plan, PlanWalk, Target, unsafe_brake
from .motion import Motion, _Segment

__all__ = ["DeferredMotion"]

log = logging.getLogger(__name__)

FIRST_REACH_CYCLES = 6
FIRST_BRAKE_CYCLES = 6
_KEPT = 5
_KEPT_CYCLES = 50
_MAX_LEAD = 1 << 20

# What a job does next: plan the reach, pack half the drives' profiles, pack the other half with the range
# check, start the check, the check; the same for the brake past a moving target; wait for the switch cycle;
# wait to retry.
_REACH, _REACH_PACK, _REACH_PACK2, _REACH_START, _REACH_CHECK = range(5)
_BRAKE, _BRAKE_PACK, _BRAKE_PACK2, _BRAKE_START, _BRAKE_CHECK = range(5, 10)
_READY, _WAIT = 10, 11


class _Job:
    """A target being planned and checked."""

    __slots__ = (
        "submitted",
        "target",
        "tag",
        "adjusted",
        "stage",
        "trajectory",
        "prof",
        "walk",
        "reach",
        "brake",
        "brake_end",
        "candidates",
        "refusal",
        "switch",
        "start",
        "planned_at",
        "planned",
        "lead",
        "sized",
        "brake_began",
        "retry_at",
    )

    def __init__(self, target: Target):
        self.submitted = target
        self.target = target  # what is planned: the submitted target, or it at rest
        self.tag = target.tag
        self.adjusted = ""  # why it is planned at rest, when it is
        self.stage = _REACH
        self.trajectory = None  # the plan being packed and checked, and its profiles
        self.prof: np.ndarray | None = None
        self.walk: PlanWalk | None = None
        self.reach: Plan | None = None  # the verified reach (from `start` at cycle `switch`)
        self.brake: Plan | None = None  # the verified brake past the target
        self.brake_end: np.ndarray | None = None  # the drive angles it ends at
        self.candidates = self._candidates()
        self.refusal: Refusal | None = None
        self.switch = 0  # the cycle the reach starts at
        self.start = None  # the predicted state there: (p, v, a) arrays, pose, sign
        self.planned_at = 0
        self.planned = False  # a reach is planned for `switch` (being packed or checked, or verified)
        self.lead = 0  # cycles from the reach's planning to its switch (set by the motion)
        self.sized = False  # its check's size was compared with the cycles left (_fits)
        self.brake_began = 0
        self.retry_at = 0

    def _candidates(self) -> list[bool]:
        """The reach's synchronisations still to try (as :meth:`Guard.reach`)."""
        return [True] if self.target.moving else [True, False]

    @property
    def needs_brake(self) -> bool:
        return self.target.moving and self.brake is None


class DeferredMotion(Motion):
    """:class:`Motion` with a target's plans made and checked over the cycles after its submission.

    Parameters
    ----------
    samples_per_cycle : int
        Samples of a plan's check done in one cycle (each a chain row or a
        torque sample).
    *args
        As for :class:`Motion`.
    """

    def __init__(self, *args, samples_per_cycle: int):
        super().__init__(*args)
        self.samples_per_cycle = samples_per_cycle
        # what the last targets' reaches (from planning to the end of their check, as its size bounds it)
        # and brakes (to verified) took: a new target's lead is the least reach's and the median brake's
        # (for a moving target only) and one more cycle; one that needs more or much less is planned again
        # once its check's size is known (_fits), a few cycles later
        self._reach_cycles = collections.deque([FIRST_REACH_CYCLES], maxlen=_KEPT)
        self._worked: collections.deque[bool] = collections.deque(maxlen=_KEPT_CYCLES)  # worked, or rested
        self._brake_cycles = collections.deque([FIRST_BRAKE_CYCLES], maxlen=_KEPT)
        self._job: _Job | None = None
        self._waiting: Target | None = None
        self._offered = False  # a target was submitted in this cycle
        self._rested = False  # the job did no work in the last cycle

    @property
    def waiting(self) -> bool:
        """A target is being checked or waits for it."""
        return self._job is not None or self._waiting is not None

    # ----------------------------------------------------------------- targets
    def offer(self, target: Target | None, refusal: Refusal | None, tag) -> Verdict:
        """``CHECKING`` for a target checked where it is (its outcome an event later), else its refusal."""
        self._offered = True
        if target is None:
            return Verdict.refused(TargetStatus.REJECTED, refusal, tag)
        self._last_valid = self.time
        if self._job is None or self._job.stage == _WAIT:
            if self._job is not None:
                self._event(EventKind.SUPERSEDED, self._job.tag, "a newer target came")
            self._job = self._new_job(target)
        else:
            if self._waiting is not None:
                self._event(EventKind.SUPERSEDED, self._waiting.tag, "a newer target came")
            self._waiting = target
        return Verdict(TargetStatus.CHECKING, tag=tag, theta=target.theta)

    def _next_job(self) -> None:
        self._job, self._waiting = (None if self._waiting is None else self._new_job(self._waiting)), None

    def _new_job(self, target: Target) -> _Job:
        job = _Job(target)
        job.lead = min(self._reach_cycles) + (self._stretched(self.brake_cycles) if target.moving else 0) + 1
        return job

    @property
    def brake_cycles(self) -> int:
        """What the brake past a moving target takes (the median of the last ones), in cycles."""
        return self._median(self._brake_cycles)

    def _stretched(self, pieces: int) -> int:
        """The cycles ``pieces`` pieces of work take, as the job has rested for submissions of late (it works
        at least every other cycle)."""
        share = max(0.5, sum(self._worked) / len(self._worked)) if self._worked else 1.0
        return math.ceil(pieces / share)

    @staticmethod
    def _median(values) -> int:
        return sorted(values)[(len(values) - 1) // 2]  # (the lower of two middle ones)

    def brake(self, why) -> bool:
        """As :meth:`Motion.brake`; the targets being checked or waiting are dropped."""
        refusal = Refusal(RejectReason.DROPPED_BY_STOP, why.value)
        for target in (self._job, self._waiting):
            if target is not None:
                self._event(EventKind.REJECTED, target.tag, refusal.text, refusal.cause)
        self._job = self._waiting = None
        return super().brake(why)

    # ------------------------------------------------------------------ cycles
    def step(self):
        """One piece of the job's work, its switch when this is its cycle, then :meth:`Motion.step`.

        A cycle in which a target was submitted has done its piece of work
        (the target's check where it is): the job rests then, but never two
        cycles running.
        """
        job = self._job
        if job is not None:
            if self._offered and not self._rested:
                self._rested = True
            else:
                self._rested = False
                self._work(job)
            self._worked.append(not self._rested)
            if job.stage == _READY and self.k == job.switch:
                self._switch(job)
            elif job.planned and self.k >= job.switch:
                self._late(job)
            if self._job is not None and self._job.stage != _WAIT:
                self._last_valid = self.time  # no target timeout while a target is being checked
        self._offered = False
        return super().step()

    def _work(self, job: _Job) -> None:
        """One piece of the job's work (see the module's docstring)."""
        guard = self.guard
        stage = job.stage
        if stage == _WAIT:
            if self.k >= job.retry_at or self._at_rest():
                job.candidates = job._candidates()
                job.refusal = None
                job.stage = _REACH
            return
        if stage == _REACH:
            self._plan_reach(job)
        elif stage == _BRAKE:
            job.brake_began = self.k
            brake = guard.brake_trajectory(job.target)
            if isinstance(brake, Refusal):
                self._at_rest_instead(job, brake.text)
            else:
                job.trajectory, job.stage = brake, _BRAKE_PACK
        elif stage in (_REACH_PACK, _BRAKE_PACK):
            job.prof = np.empty((N_LEGS, _kp.PW))
            guard.backend.pack_rows(job.trajectory, job.prof, 0, N_LEGS // 2)
            job.stage += 1
        elif stage in (_REACH_PACK2, _BRAKE_PACK2):
            guard.backend.pack_rows(job.trajectory, job.prof, N_LEGS // 2, N_LEGS)
            out = guard.range_violation(Plan(job.trajectory, job.prof))
            if out is None:
                job.stage += 1
            elif stage == _REACH_PACK2:
                self._candidate_refused(job, Refusal(RejectReason.PLAN_LEAVES_RANGE, out))
            else:
                self._at_rest_instead(job, unsafe_brake(out))
        elif stage in (_REACH_START, _BRAKE_START):
            plan = Plan(job.trajectory, job.prof)
            if stage == _REACH_START:  # from the predicted state at the switch
                (theta, _, _), pose, sign = job.start
            else:  # from the target
                theta, pose, sign = job.target.theta, job.target.pose, job.target.sign
            job.walk = guard.start_check(plan, pose, sign, theta, torque=True)
            job.stage += 1
            if stage == _REACH_START:
                self._fits(job)
        elif stage in (_REACH_CHECK, _BRAKE_CHECK):
            check = guard.check_steps(job.walk, self.samples_per_cycle)
            if check is not None:
                (self._reach_checked if stage == _REACH_CHECK else self._brake_checked)(job, check)

    def _reach_checked(self, job: _Job, check) -> None:
        if check.refusal is None:
            job.reach = job.walk.plan
            job.stage = _BRAKE if job.needs_brake else _READY
            return
        if check.refusal.cause is RejectReason.PLAN_LOSES_ASSEMBLY:
            job.candidates = []  # another synchronisation takes much the same path
        self._candidate_refused(job, check.refusal)

    def _brake_checked(self, job: _Job, check) -> None:
        if check.refusal is not None:
            self._at_rest_instead(job, unsafe_brake(check.refusal))
            return
        job.brake = job.walk.plan
        job.brake_end = self.guard.backend.end(job.brake.trajectory)
        self._brake_cycles.append(self.k - job.brake_began + 1)
        job.stage = _READY if job.reach is not None else _REACH

    def _fits(self, job: _Job) -> None:
        """Plan the reach again now, further ahead, when its check (and the brake past a moving target, as
        long as the last one took) cannot be done by its switch cycle: once a target, from the check's
        size."""
        if job.sized:
            return
        job.sized = True
        # the reach's cycles from its planning to its check's end, as the check's size bounds them
        reach = self.k - job.planned_at + self._stretched(-(-job.walk.size // self.samples_per_cycle))
        self._reach_cycles.append(reach)
        need = reach + (self._stretched(self.brake_cycles) if job.needs_brake else 0)
        # plan again when the switch comes too early, or so late that a new plan (its pieces about those
        # done so far) would be ready before it
        if need > job.lead or need + (self.k - job.planned_at) + 2 < job.lead:
            job.lead = min(need + 1, _MAX_LEAD)
            job.planned, job.reach, job.stage = False, None, _REACH

    def _late(self, job: _Job) -> None:
        """The switch cycle came before the checks were done: plan the reach again, further ahead (the brake
        past the target, verified or being checked, stays)."""
        job.lead = min(2 * job.lead, _MAX_LEAD)
        job.planned, job.reach = False, None
        if job.stage < _BRAKE or job.stage == _READY:
            job.stage = _REACH

    def _at_rest_instead(self, job: _Job, why: str) -> None:
        job.adjusted = (
            f"the brake past the target velocity is not safe ({why}): stopping on the target instead"
        )
        job.target = job.submitted.at_rest()
        job.candidates = job._candidates()
        job.planned, job.reach, job.stage = False, None, _REACH

    def _plan_reach(self, job: _Job) -> None:
        if not job.candidates:
            self._refused(job)
            return
        switch = self.k + job.lead
        start = self._state_at(switch)
        if start is None:  # the running motion fails its check there: no switch onto it
            self._candidate_refused(
                job, Refusal(RejectReason.PLAN_LOSES_ASSEMBLY, "the running motion does not assemble")
            )
            return
        (p, v, a), _, _ = start
        target = job.target
        trajectory = self.guard.backend.reach(
            p.tolist(),
            v.tolist(),
            a.tolist(),
            target.theta_list,
            target.omega_list,
            synchronized=job.candidates[0],
            min_duration=target.min_duration,
        )
        if isinstance(trajectory, Refusal):
            self._candidate_refused(job, trajectory)
            return
        if trajectory.duration > self.guard.max_move:
            job.refusal = Refusal(
                RejectReason.PLAN_TOO_LONG, f"{trajectory.duration:.6g} s > {self.guard.max_move:g} s"
            )
            job.candidates = []
            self._refused(job)
            return
        job.trajectory, job.start, job.switch, job.planned_at = trajectory, start, switch, self.k
        job.planned, job.stage = True, _REACH_PACK

    def _candidate_refused(self, job: _Job, refusal: Refusal) -> None:
        if job.refusal is None or job.refusal.cause is not RejectReason.TORQUE_LIMIT:
            job.refusal = refusal
        self._next_candidate(job)

    def _next_candidate(self, job: _Job) -> None:
        job.planned, job.reach = False, None
        job.candidates = job.candidates[1:]
        if job.candidates:
            job.stage = _REACH
        else:
            self._refused(job)

    def _refused(self, job: _Job) -> None:
        """Every candidate refused: dropped (REJECTED with the reason) at rest or when a newer target waits,
        else retried later."""
        refusal = job.refusal or Refusal(RejectReason.NO_PLAN, "no candidate")
        if self._waiting is not None or self._at_rest():
            self._event(EventKind.REJECTED, job.tag, refusal.text, refusal.cause)
            self._next_job()
        else:
            job.stage, job.retry_at = _WAIT, self.k + self.retry_cycles

    def _state_at(self, k: int):
        """The drive state (p, v, a) of the running motion at cycle ``k``, the pose there and its sign: what
        :meth:`Motion._advance` will compute then (None if that fails its check)."""
        if not self._segments:
            return (self._p, self._v, self._a), self._pose, self._sign
        t = k * self.period
        out = np.empty((4, N_LEGS))
        code, sign, _ = self._cycle_at(self._segments[self._segment_at(t)], t, out)
        if code != 0:
            return None
        return (out[0], out[1], out[2]), out[3], sign

    def _switch(self, job: _Job) -> None:
        """Go on with the job's verified reach (and the brake past it) from this cycle."""
        (p, v, a), _, _ = job.start
        if (p.tolist(), v.tolist(), a.tolist()) != (self._p.tolist(), self._v.tolist(), self._a.tolist()):
            log.warning("the state at the switch is not the one planned from; planning again")
            job.planned, job.reach, job.stage = False, None, _REACH
            return
        reach = job.reach
        target = job.target
        self._segments = [_Segment(reach, self.time, reach.duration, target.theta)]
        if job.brake is not None:
            end = self.time + reach.duration
            self._segments.append(_Segment(job.brake, end, job.brake.duration, job.brake_end))
        self.target = target
        self._brake_todo = None
        self._braking = False
        self.status = StreamStatus.MOVING
        self._last_valid = self.time  # the target timeout runs from here (its checks took time)
        if job.adjusted:
            self._event(EventKind.ADJUSTED, job.tag, job.adjusted)
        self._event(EventKind.ACTIVATED, job.tag)
        self._next_job()
