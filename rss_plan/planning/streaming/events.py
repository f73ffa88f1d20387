"""The streamer's vocabulary: status and reason enums, and the records it hands out.

Every outcome a caller may act on is an enum member (what the streamer is
doing, what became of a target, why a target or a plan was refused, what
happened between submissions); the prose shown to people is derived from the
member, so nothing downstream has to parse a message.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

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
]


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
    CHECKING = 3  # valid where it is; its plans are checked in the next cycles (samples_per_cycle), and an
    # ACTIVATED, REJECTED or SUPERSEDED event tells the outcome


class ConfigStatus(enum.IntEnum):
    """Outcome of the assembly check of one drive configuration (the codes of ``_kernels.chain``)."""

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
        return _CONFIG_PROSE[self]


_CONFIG_PROSE = {
    ConfigStatus.OK: "assembles",
    ConfigStatus.NO_ASSEMBLY: "no platform pose closes all six rods",
    ConfigStatus.OTHER_BRANCH: "the rods close only with some leg on the other assembly branch",
    ConfigStatus.CRANK_ROD_SINGULAR: "too near a crank-rod singularity",
    ConfigStatus.PLATFORM_SINGULAR: "too near a platform singularity",
    ConfigStatus.SINGULARITY_CROSSED: "crosses a platform singularity (change of assembly mode)",
    ConfigStatus.NON_FINITE: "non-finite drive angles",
}


class RejectReason(enum.Enum):
    """Why the streamer refused (or deferred) a target.

    :meth:`text` gives the message, :attr:`label` the short name a summary
    counts it under.
    """

    NON_FINITE = enum.auto()  # NaN or infinity in the target
    INVALID_ORIENTATION = enum.auto()  # not a rotation
    OUT_OF_RANGE = enum.auto()  # the target's drive angles leave the drive range
    UNREACHABLE = enum.auto()  # no assembly at the target
    NEAR_SINGULARITY = enum.auto()  # the target is within a singularity margin
    VELOCITY_LIMIT = enum.auto()  # the target's drive rates exceed the velocity limit
    PLAN_LEAVES_RANGE = enum.auto()  # every plan from the current state overshoots the drive range
    PLAN_LOSES_ASSEMBLY = enum.auto()  # the plan from the current state does not stay assembled
    NO_PLAN = enum.auto()  # ruckig found no trajectory
    PLAN_TOO_LONG = enum.auto()  # the move would take longer than the streamer's max_move
    TORQUE_LIMIT = (
        enum.auto()
    )  # the plan's drive torques would exceed the torque limit (the optional torque guard)
    STOPPED = enum.auto()  # a stop request is in force
    DROPPED_BY_STOP = enum.auto()  # a deferred target was dropped by a stop

    def text(self, detail: str = "") -> str:
        """The message for this reason with its ``detail``.

        Examples
        --------
        >>> RejectReason.OUT_OF_RANGE.text("drive 1 ...")
        'out of drive range: drive 1 ...'
        """
        return _REJECT_PROSE[self][0].format(detail)

    @property
    def label(self) -> str:
        """The short name of the reason, as a summary counts it."""
        return _REJECT_PROSE[self][1]


_REJECT_PROSE = {  # message template, summary label
    RejectReason.NON_FINITE: ("non-finite value in {}", "non-finite"),
    RejectReason.INVALID_ORIENTATION: ("invalid orientation: {}", "invalid orientation"),
    RejectReason.OUT_OF_RANGE: ("out of drive range: {}", "out of drive range"),
    RejectReason.UNREACHABLE: ("unreachable: {}", "unreachable"),
    RejectReason.NEAR_SINGULARITY: ("too near {}", "near a singularity"),
    RejectReason.VELOCITY_LIMIT: (
        "target velocity exceeds the drive velocity limit: {}",
        "velocity over the limit",
    ),
    RejectReason.PLAN_LEAVES_RANGE: (
        "moving there from the current motion would leave the drive range: {}",
        "no safe motion from the current state",
    ),
    RejectReason.PLAN_LOSES_ASSEMBLY: (
        "moving there from the current motion would not keep the platform assembled: {}",
        "no safe motion from the current state",
    ),
    RejectReason.NO_PLAN: ("ruckig could not plan it ({})", "no plan"),
    RejectReason.PLAN_TOO_LONG: ("the move would take too long: {}", "move too long"),
    RejectReason.TORQUE_LIMIT: (
        "moving there would need more drive torque than the limit: {}",
        "torque over the limit",
    ),
    RejectReason.STOPPED: ("stopped on request; resume() first", "stopped on request"),
    RejectReason.DROPPED_BY_STOP: ("dropped by a stop ({})", "dropped by a stop"),
}


class StopReason(str, enum.Enum):
    """Why a brake began (the value is the text the events carry)."""

    REQUEST = "request"
    TIMEOUT = "timeout"
    UNSAFE_VELOCITY = "unsafe target velocity"


class EventKind(str, enum.Enum):
    """What a :class:`StreamEvent` reports (the value is its name in the stream output)."""

    ACTIVATED = "activated"  # a deferred (or checked) target became the active one
    REJECTED = "rejected"  # a deferred (or checked) target was dropped
    SUPERSEDED = "superseded"  # a deferred (or waiting) target was replaced by a newer one
    STOPPING = "stopping"  # a brake began (reason: a StopReason)
    STOPPED = "stopped"  # at rest after it
    RESUMED = "resumed"
    SETTLED = "settled"  # at rest on the target
    ADJUSTED = "adjusted"  # the brake past a target's velocity is not safe: approached to rest instead
    FAULT = "fault"  # a sent setpoint failed the per-cycle assembly check


class Refusal(NamedTuple):
    """A reason with its detail; :attr:`text` is the message.

    Attributes
    ----------
    cause : RejectReason
        Why the target or plan was refused.
    detail : str
        What :meth:`RejectReason.text` puts in its message (for example which drive, by how much).
    """

    cause: RejectReason
    detail: str = ""

    @property
    def text(self) -> str:
        return self.cause.text(self.detail)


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
    """The answer to ``Streamer.submit_pose``, ``Streamer.submit_theta`` or ``Streamer.stop``.

    Attributes
    ----------
    status : TargetStatus
    cause : RejectReason or None
        Why it was deferred or rejected (None when accepted).
    reason : str
        The same as a message (``""`` when accepted).
    tag : object
        The tag given with the target (for example an input line number).
    theta : ndarray or None, shape (6,)
        The target's drive angles [rad], when they could be computed.
    """

    status: TargetStatus
    cause: RejectReason | None = None
    reason: str = ""
    tag: object = None
    theta: np.ndarray | None = None

    @classmethod
    def refused(
        cls, status: TargetStatus, refusal: Refusal, tag: object = None, theta: np.ndarray | None = None
    ) -> Verdict:
        """A deferred or rejected verdict for ``refusal``."""
        return cls(status, refusal.cause, refusal.text, tag, theta)

    @property
    def accepted(self) -> bool:
        """The target is the one the motion now goes to."""
        return self.status == TargetStatus.ACCEPTED


@dataclass(frozen=True, eq=False)
class StreamEvent:
    """Something that happened between submissions, for the caller to report.

    Attributes
    ----------
    t : float
        Streamer time [s] when it happened.
    kind : EventKind
    tag : object
        The tag of the target it concerns, if any.
    reason : str
        Why, as a message (``""`` when there is nothing to say).
    cause : RejectReason, StopReason, ConfigStatus or None
        Why, as an enum: a ``RejectReason`` for ``REJECTED``, a ``StopReason``
        for ``STOPPING``, a ``ConfigStatus`` for ``FAULT``.
    """

    t: float
    kind: EventKind
    tag: object = None
    reason: str = ""
    cause: RejectReason | StopReason | ConfigStatus | None = None
