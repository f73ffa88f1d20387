"""The result of a repair: a status, a reason when there is no repair, the repaired poses and the evidence."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from ...analysis.feasibility import FeasibilityResult

__all__ = ["RepairStatus", "RepairReason", "RepairResult"]


class RepairStatus(enum.Enum):
    """Outcome of a repair."""

    ALREADY_FEASIBLE = "already_feasible"  # the task passes the check: returned unchanged
    REPAIRED = "repaired"  # a repaired path that passes the check
    NO_REPAIR = "no_repair"  # none within the bounds, or none IPOPT could find; see the message


class RepairReason(enum.Enum):
    """Why there is no repair (``NO_REPAIR``); the result's message adds the sample, leg and amounts."""

    NOTHING_FREE = "nothing_free"
    FIXED_ENDPOINT = "fixed_endpoint"
    SOLVER_FAILED = "solver_failed"
    IK_DISAGREES = "ik_disagrees"
    BRANCH_DISAGREES = "branch_disagrees"
    NOT_A_WAYPOINT_PATH = "not_a_waypoint_path"
    STILL_VIOLATED = "still_violated"
    NO_DRIVE_RANGE_LEFT = "no_drive_range_left"
    TOO_COARSE = "too_coarse"

    @property
    def text(self) -> str:
        """The reason for people, without the particulars."""
        return _REASON_TEXT[self]


_REASON_TEXT = {
    RepairReason.NOTHING_FREE: "the task is infeasible and [repair] free names no pose coordinate",
    RepairReason.FIXED_ENDPOINT: "a fixed endpoint is infeasible",
    RepairReason.SOLVER_FAILED: "IPOPT found no solution",
    RepairReason.IK_DISAGREES: "the IK of the solver's poses fails",
    RepairReason.BRANCH_DISAGREES: (
        "the solution's drive angles are not the IK of its poses (assembly branch)"
    ),
    RepairReason.NOT_A_WAYPOINT_PATH: "the repaired samples are no waypoint path",
    RepairReason.STILL_VIOLATED: "the path through the repaired samples still leaves the feasible set",
    RepairReason.NO_DRIVE_RANGE_LEFT: "the margins needed between samples leave no drive range",
    RepairReason.TOO_COARSE: "the samples are too coarse to represent the task",
}


@dataclass(frozen=True, eq=False)
class RepairResult:
    """Result of :func:`~rss_plan.planning.repair.repair_poses` /
    :func:`~rss_plan.planning.repair.repair_path`.

    Attributes
    ----------
    status : RepairStatus
    message : str
        Why, for people; names the binding constraint when there is no repair.
    s : ndarray, shape (m,)
        Path parameter of each sample of the task.
    task_positions, task_orientation : ndarray, shape (m, 3)
        The task at the samples [mm], [rad].
    positions, orientation : ndarray, shape (m, 3)
        The repaired poses [mm], [rad]; NaN unless :attr:`repaired`.
    theta : ndarray, shape (m, 6)
        Drive angles of the repaired poses (their IK) [rad]; NaN unless repaired.
    last_positions, last_orientation : ndarray, shape (m, 3)
        IPOPT's last iterate (equal to the repaired poses when repaired), for
        figures and diagnosis.
    deviation_mm : ndarray, shape (m,)
        Position deviation of each sample from the task [mm] (of the last iterate).
    orientation_deviation : ndarray, shape (m,)
        Rotation angle between repaired and task orientation [rad].
    solver_status : str
        IPOPT's return status of the last solve ("" when IPOPT was not run).
    iterations : int
        IPOPT iterations over all rounds.
    rounds : int
        NLP solves.
    seconds : float
        Wall time of the repair, check included [s].
    check : FeasibilityResult or None
        The continuous check of the returned path (the task when
        ``ALREADY_FEASIBLE``); None when no path was checked.
    binding : tuple of str
        The constraints that bind (or fail) at the solution or last iterate.
    reason : RepairReason or None
        Why there is no repair (``NO_REPAIR``); None otherwise.
    """

    status: RepairStatus
    message: str
    s: np.ndarray
    task_positions: np.ndarray
    task_orientation: np.ndarray
    positions: np.ndarray
    orientation: np.ndarray
    theta: np.ndarray
    last_positions: np.ndarray
    last_orientation: np.ndarray
    deviation_mm: np.ndarray
    orientation_deviation: np.ndarray
    solver_status: str
    iterations: int
    rounds: int
    seconds: float
    check: FeasibilityResult | None
    binding: tuple[str, ...]
    reason: RepairReason | None = None

    @property
    def repaired(self) -> bool:
        """A feasible path is returned (repaired or already feasible)."""
        return self.status is not RepairStatus.NO_REPAIR

    @property
    def max_deviation_mm(self) -> float:
        """Largest position deviation [mm]."""
        return float(np.max(self.deviation_mm)) if self.deviation_mm.size else 0.0

    @property
    def mean_deviation_mm(self) -> float:
        """Mean position deviation [mm]."""
        return float(np.mean(self.deviation_mm)) if self.deviation_mm.size else 0.0
