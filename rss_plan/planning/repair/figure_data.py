"""What the figures of a repair draw, computed here so that :mod:`rss_plan.plots.repair` only draws.

The zone's bound surfaces around the task and the repaired path (at the
task's mean orientation), and the IK of both paths at the samples.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...analysis.workspace import operating_zone as _operating_zone
from ...kinematics.core import ik
from ...platform.geometry import Platform
from .result import RepairResult

__all__ = ["RepairFigureData", "repair_figure_data"]


class RepairFigureData(NamedTuple):
    """The data of the three repair figures.

    Attributes
    ----------
    zone : ZoneResult
        The zone around both paths, at ``orientation``, grid bounds only.
    orientation : ndarray, shape (3,)
        Roll, pitch, yaw of the zone [rad] (the task's mean).
    task_feasible : ndarray of bool, shape (m,)
        Task samples that pass C1 and C2.
    task_theta, last_theta : ndarray, shape (m, 6)
        IK of the task and of the last iterate [rad] (NaN where a leg does not close).
    drive_limits : ndarray, shape (6, 2)
        [rad].
    """

    zone: object
    orientation: np.ndarray
    task_feasible: np.ndarray
    task_theta: np.ndarray
    last_theta: np.ndarray
    drive_limits: np.ndarray


def repair_figure_data(result: RepairResult, platform: Platform, *, step: float = 2.0) -> RepairFigureData:
    """Compute what the repair figures draw.

    Parameters
    ----------
    result : RepairResult
    platform : Platform
    step : float
        Grid step of the zone [mm]; coarsened so that no axis has more than
        about 160 points.

    Returns
    -------
    RepairFigureData

    Examples
    --------
    >>> z = np.linspace(270.0, 295.0, 6)
    >>> from rss_plan.planning.repair import RepairSpec, repair_poses
    >>> r = repair_poses(Platform.paper(), np.stack([z - 270, 0 * z, z], axis=1),
    ...                  spec=RepairSpec(free=("z",), fixed_endpoints=False), interpolate=False)
    >>> data = repair_figure_data(r, Platform.paper(), step=5.0)
    >>> data.task_feasible.tolist(), data.last_theta.shape
    ([True, True, True, False, False, False], (6, 6))
    """
    task = np.asarray(result.task_positions)
    last = np.asarray(result.last_positions)
    orientation = np.asarray(result.task_orientation).mean(axis=0)
    both = np.concatenate([task, last])
    step = max(step, float(np.ptp(both, axis=0).max()) / 150.0)
    lo = np.floor(both.min(axis=0) / step) * step - 4 * step
    hi = np.ceil(both.max(axis=0) / step) * step + 4 * step
    lo[2], hi[2] = lo[2] - 30.0, hi[2] + 30.0
    zone = _operating_zone(
        platform, (lo[0], hi[0]), (lo[1], hi[1]), (lo[2], hi[2]), step, orientation, refine=False
    )
    at_task = ik(platform, task, result.task_orientation)
    at_last = ik(platform, last, result.last_orientation)
    return RepairFigureData(
        zone, orientation, at_task.feasible, at_task.theta, at_last.theta, np.array(platform.drive_limits)
    )
