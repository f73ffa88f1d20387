"""Whether a parametric task's repair samples are fine enough for its fixed coordinates.

The repaired path runs through its samples (:class:`rss_plan.paths.WaypointPath`): between them it leaves
the task's coordinates that are not free as the path through the task's own samples does. Too coarse a
sampling is refused (:attr:`rss_plan.planning.repair.RepairReason.TOO_COARSE`), not reported as a repair.
"""

from __future__ import annotations

import math

import numpy as np

from .spec import POSE_COORDINATES

__all__ = ["SAMPLING_TOLERANCE", "sampling_gap"]


#: The path through a parametric task's samples may leave a fixed coordinate of the task between samples by at
#: most this share of the samples' step in it (positions: the largest step of the position; angles: of the
#: orientation, or 1e-6 rad where the orientation does not change).
SAMPLING_TOLERANCE = 0.01


def sampling_gap(path, s: np.ndarray, sample, free) -> str | None:
    """Where the path through the task's samples (:class:`rss_plan.paths.WaypointPath`, as the repaired path
    is) leaves a coordinate that is not ``free`` between samples by more than :data:`SAMPLING_TOLERANCE`
    of a step; None when it does not."""
    from ...paths import WaypointPath

    fixed = [k for k, name in enumerate(POSE_COORDINATES) if name not in free]
    if not fixed or len(s) < 2:
        return None
    through = WaypointPath(sample.position, sample.orientation)
    u = (np.arange(len(s) - 1)[:, None] + np.arange(1, 8)[None, :] / 8.0).ravel()  # between the samples
    pos, rpy = through.poses(u)
    task_pos, task_rpy = path.poses(np.interp(u, np.arange(len(s)), s))
    turn = np.remainder(rpy - task_rpy + math.pi, 2 * math.pi) - math.pi  # angles: the same pose a turn apart
    gap = np.abs(np.concatenate([pos - task_pos, turn], axis=1))
    steps = np.concatenate([sample.position, sample.orientation], axis=1)
    step = np.abs(np.diff(steps, axis=0))
    pos_step = float(step[:, :3].max())
    ang_step = max(float(step[:, 3:].max()), 1e-4)
    for k in fixed:
        allowed = SAMPLING_TOLERANCE * (pos_step if k < 3 else ang_step)
        worst = float(gap[:, k].max())
        if worst > allowed:
            unit = "mm" if k < 3 else "rad"
            return (
                f"between its {len(s)} samples the path through them leaves the task's fixed"
                f" {POSE_COORDINATES[k]} by {worst:.4g} {unit} (at most {allowed:.3g} {unit},"
                f" {SAMPLING_TOLERANCE:.0%} of the step)"
            )
    return None
