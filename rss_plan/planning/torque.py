"""Drive torques along a path for the timing: ``tau = a(s) s'' + b(s) s'^2 + c(s)``, and the torque stretch.

The dynamics (:mod:`rss_plan.dynamics`) are linear in the accelerations and
quadratic in the velocities, so three vectorised inverse-dynamics calls over
a grid give ``a``, ``b`` and ``c`` exactly; :mod:`.timing` hands them to toppra
as one linear constraint. No toppra here.

With a dynamics model and torque limits the drive torques along
the path are ``tau(s) = a(s) s'' + b(s) s'^2 + c(s)`` exactly (the inverse
dynamics of :mod:`rss_plan.dynamics` is linear in the accelerations and
quadratic in the velocities). ``a``, ``b`` and ``c`` come from three
vectorised inverse-dynamics calls over the whole grid (holding torque; unit
path acceleration; unit path velocity with the path's curvature terms) and
go to toppra as one linear constraint in (s'', s'^2), held at the grid
points. The sampled trajectory is then stretched, like the other limits,
until every sample's torque is within its limit: a stretch k scales the
dynamic part ``tau - c`` by 1/k^2, so k^2 >= |tau - c| / (limit - |c|) is
enough. The result names the drive whose torque binds, where and when.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..dynamics import DynamicsModel, drive_torques
from ..geometry import Platform
from ..paths import PathSample


class Torque(NamedTuple):
    """The dynamics model a trajectory is planned with, and its torque limits [N·m] (None: torques reported, not limited)."""

    model: DynamicsModel
    limit: np.ndarray | None


def torque_terms(platform: Platform, model: DynamicsModel, sample: PathSample):
    """``a, b, c`` (n, 6) of ``tau = a s'' + b s'^2 + c`` at path samples [N·m per unit s'', s'^2, 1]."""
    pose = (platform, model, sample.position, sample.orientation)
    zero = np.zeros((len(sample.position), 6))
    first = np.hstack([sample.d_position, sample.omega])
    second = np.hstack([sample.dd_position, sample.d_omega])
    c = drive_torques(*pose, zero, zero)
    return drive_torques(*pose, zero, first) - c, drive_torques(*pose, first, second) - c, c


def sample_torques(platform: Platform, model: DynamicsModel, sample: PathSample, s_dot, s_ddot):
    """Drive torques at trajectory samples [N·m], and their holding part ``c``."""
    d = np.hstack([sample.d_position, sample.omega])
    twist = d * s_dot[:, None]
    rate = np.hstack([sample.dd_position, sample.d_omega]) * s_dot[:, None] ** 2 + d * s_ddot[:, None]
    tau = drive_torques(platform, model, sample.position, sample.orientation, twist, rate)
    zero = np.zeros_like(twist)
    return tau, drive_torques(platform, model, sample.position, sample.orientation, zero, zero)


def check_holding(platform: Platform, torque: Torque, sample: PathSample) -> None:
    """Every grid point must be holdable: its static torque alone within the limit (a ValueError: the input asks the impossible)."""
    zero = np.zeros((len(sample.position), 6))
    hold = drive_torques(platform, torque.model, sample.position, sample.orientation, zero, zero)
    ratio = np.abs(hold) / torque.limit
    if (ratio >= 1).any():
        k, i = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        raise ValueError(f"the holding torque of drive {i + 1} at s = {sample.s[k]:.6g} is {hold[k, i]:.4g} N·m, "
                         f"{100 * ratio[k, i]:.1f} % of its limit {torque.limit[i]:.4g} N·m: no timing can hold the limit there")


def torque_need(tau: np.ndarray, hold: np.ndarray, limit: np.ndarray) -> float:
    """Stretch k that brings every torque within its limit: the dynamic part tau - c scales as 1/k^2."""
    over = np.abs(tau) > limit
    if not over.any():
        return 1.0
    return float(np.sqrt(np.max(np.abs(tau - hold)[over] / (limit - np.abs(hold))[over])))
