"""Online jerk-limited streaming of drive setpoints (ruckig).

A :class:`Streamer` takes targets at any time (a platform pose, optionally
with a twist, or six drive angles, optionally with drive rates) and gives one
setpoint per control cycle: time, drive angles, rates and accelerations, the
platform pose those angles assemble, and a :class:`StreamStatus`.

Design, and why
---------------
*Drive space, not Cartesian space.* ruckig plans the six drive angles with
the drives' own velocity, acceleration and jerk limits: its guarantees are
then exactly the ones wanted, and the mechanism is the guard's business
(planning the pose would need pose-space limits that bound the drives' jerk
over the whole workspace).

*Every plan is verified before a single setpoint of it is sent* (``guard``):
its exact position extrema (the setpoints' own, from the profiles) lie inside the drive range (an overshooting
candidate is retried with per-drive time-optimal profiles, else *deferred*),
and drive configurations sampled along it, about ``check_step / 2`` apart at
most, assemble on the platform's branches by warm-started forward kinematics,
within the crank-rod and platform-singularity margins and without crossing a
platform singularity. A deferred target is retried every ``retry_cycles``
cycles and at rest, and rejected with its reason if even a rest-to-rest move
fails; a newer target supersedes it.

*A target with a velocity* is followed by a jerk-limited brake to rest,
planned and checked in the cycle after the one that accepted the target (so
that its cost does not add to the submission's cycle); if it is not safe the
motion is re-planned to stop on the target (an ``ADJUSTED`` event), or brakes
now. The running plan is always verified and ends at rest.

*Every sent setpoint is checked once more* by the same kernel, warm-started
from the previous cycle's pose; a failure is a ``FAULT`` event and the
setpoint's ``assembled`` flag. *Stops* (on request, or after
``target_timeout`` without a valid target) are per-drive time-optimal brakes,
checked like any plan.

*Optionally, torque* (``torque_guard``, off by default): with
``Streamer(..., torque=TorqueLimits(model, limit))`` every candidate plan also
gets its drive torques by inverse dynamics and is refused
(``RejectReason.TORQUE_LIMIT``) over the limit or the speed-torque line.

A streamer is built from the platform, its :class:`~rss_plan.MotionLimits`
and a few objects: ``Streamer(platform, limits, period, start=StartState(...)
or a pose, guard=StreamGuard(...), torque=TorqueLimits(...))``.

Modules: ``streamer`` (the front end), ``options`` (what it is built from),
``guard`` (range and assembly checks), ``torque_guard`` (the optional torque check), ``backend`` (the only
importer of ruckig), ``events`` (enums and records). Units: rad, rad/s,
rad/s^2, mm, s; poses as in ``CONVENTIONS.md``.
"""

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
from .guard import ConfigCheck, check_configurations
from .options import StartState, StreamGuard
from .streamer import CHECK_STEP_RANGE, PERIOD_RANGE, Streamer

__all__ = [
    "StreamStatus",
    "TargetStatus",
    "ConfigStatus",
    "RejectReason",
    "StopReason",
    "EventKind",
    "Refusal",
    "Setpoint",
    "Verdict",
    "StreamEvent",
    "Streamer",
    "StreamGuard",
    "StartState",
    "PERIOD_RANGE",
    "CHECK_STEP_RANGE",
    "ConfigCheck",
    "check_configurations",
]
