"""Pose checks of the repair (C1, C2 less the margin, crank-rod margin) and the warm start of its NLP."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ...analysis.feasibility import crank_rod_margin
from ...kinematics.core import LegStatus, ik, platform_joints_world
from ...platform.geometry import Platform

__all__ = ["PoseViolation", "branch_guess", "feasible_start", "violated", "pose_violations", "rotation_angle"]


class PoseViolation(NamedTuple):
    """A leg of a sample that fails C1, C2 less the margin, or the crank-rod margin."""

    sample: int
    leg: int  # 0..5
    reason: str


def branch_guess(platform: Platform, pos: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    """IK angles, with the nearest angle (psi clipped) where a leg does not close."""
    result = ik(platform, pos, rpy)
    theta = result.theta.copy()
    missing = np.isnan(theta)
    if missing.any():
        d = platform_joints_world(platform, pos, rpy) - platform.base_joints
        a = np.einsum("nia,ia->ni", d, platform.crank_directions)
        b = np.einsum("nia,ia->ni", d, platform.crank_zero_directions)
        rho = np.hypot(a, b)
        k = (np.sum(d**2, axis=-1) + platform.crank_lengths**2 - platform.rod_lengths**2) / (
            2 * platform.crank_lengths
        )
        guess = np.arctan2(a, b) - platform.branches * np.arccos(np.clip(k / rho, -1.0, 1.0))
        mid = platform.drive_limits.mean(axis=1)  # on the drive range's arc, as ik reports theta
        guess = mid + np.remainder(guess - mid + np.pi, 2 * np.pi) - np.pi
        theta[missing] = guess[missing]
    return np.clip(theta, platform.drive_limits[:, 0], platform.drive_limits[:, 1])


def feasible_start(
    platform: Platform,
    pose0: np.ndarray,
    idx: list[int],
    pinned: np.ndarray,
    drive_margin: float,
    psi_min: float,
):
    """A warm start: each infeasible sample moved along its free coordinates toward a feasible anchor.

    The anchor of a sample is the task pose with its free coordinates set to
    those of a central pose (the middle of the feasible z range above the
    base centre, zero orientation), or the nearest feasible sample, or the
    home pose, the first that is feasible; the start is found by bisection on
    the segment, a little inside the first feasible point. Samples with no
    feasible anchor, and pinned ones, stay at the task. Returns poses (m, 6).
    """
    pose = pose0.copy()
    ok = ~violated(platform, pose0, drive_margin, psi_min)
    todo = np.flatnonzero(~ok & ~pinned)
    if todo.size == 0 or not idx:
        return pose
    candidates = [np.concatenate([_central_position(platform), np.zeros(3)])]
    feasible_rows = np.flatnonzero(ok)
    if feasible_rows.size:
        nearest = _nearest(feasible_rows, todo)
        candidates.append(pose0[nearest])
    candidates.append(np.concatenate([platform.home_position, np.zeros(3)]))
    anchors = pose0[todo].copy()
    good = np.zeros(len(todo), dtype=bool)
    for cand in candidates:
        rows = np.flatnonzero(~good)
        if rows.size == 0:
            break
        trial = anchors[rows].copy()
        trial[:, idx] = np.broadcast_to(cand, (len(todo), 6))[rows][:, idx]
        fine = ~violated(platform, trial, drive_margin, psi_min)
        anchors[rows[fine]] = trial[fine]
        good[rows[fine]] = True
    todo, anchors = todo[good], anchors[good]
    lo, hi = np.zeros(len(todo)), np.ones(len(todo))  # lo infeasible, hi feasible
    start = pose0[todo]
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        viol = violated(platform, start + mid[:, None] * (anchors - start), drive_margin, psi_min)
        lo = np.where(viol, mid, lo)
        hi = np.where(viol, hi, mid)
    t = np.minimum(hi + 0.02 * (1 - hi), 1.0)
    pose[todo] = start + t[:, None] * (anchors - start)
    return pose


def _nearest(rows: np.ndarray, at: np.ndarray) -> np.ndarray:
    """For each of ``at``, the nearest of the sorted ``rows`` (the lower on a tie), in O(m log m), not an m x
    m table."""
    k = np.searchsorted(rows, at)
    below = rows[np.maximum(k - 1, 0)]
    above = rows[np.minimum(k, len(rows) - 1)]
    return np.where(np.abs(at - below) <= np.abs(above - at), below, above)


def _central_position(platform: Platform) -> np.ndarray:
    """Middle of the feasible z range above the base centre at zero orientation [mm], shape (3,)."""
    reach = float(
        np.max(platform.crank_lengths + platform.rod_lengths) + np.abs(platform.base_joints[:, 2]).max()
    )
    z = np.linspace(0.0, 2.0 * reach, 2001)
    pos = np.stack([np.zeros_like(z), np.zeros_like(z), z], axis=1)
    feasible = ik(platform, pos).feasible
    if not feasible.any():
        return platform.home_position.copy()
    return np.array([0.0, 0.0, 0.5 * (z[feasible].min() + z[feasible].max())])


def violated(platform: Platform, pose: np.ndarray, drive_margin: float, psi_min: float) -> np.ndarray:
    """Samples (m,) that fail C1, C2 less the margin, or the crank-rod margin."""
    result = ik(platform, pose[:, :3], pose[:, 3:])
    with np.errstate(invalid="ignore"):
        bad = ~(result.limit_margin >= drive_margin).all(axis=1)
        if psi_min > 0:
            bad |= ~(crank_rod_margin(platform, pose[:, :3], pose[:, 3:], result.theta) >= psi_min).all(
                axis=1
            )
    return bad


def rotation_angle(rpy_a: np.ndarray, rpy_b: np.ndarray) -> np.ndarray:
    """Rotation angle between two roll-pitch-yaw batches [rad], shape (m,)."""
    from scipy.spatial.transform import Rotation

    ra, rb = Rotation.from_euler("xyz", rpy_a), Rotation.from_euler("xyz", rpy_b)
    return (ra.inv() * rb).magnitude()


def pose_violations(platform: Platform, pos, rpy, drive_margin, psi_min) -> list[PoseViolation]:
    """A PoseViolation for each leg that fails C1, C2 less the margin, or the crank-rod margin."""
    result = ik(platform, pos, rpy)
    out = []
    closes = (result.status != LegStatus.ROD_TOO_SHORT) & (result.status != LegStatus.ROD_TOO_LONG)
    with np.errstate(invalid="ignore"):
        lower = result.lower_margin - drive_margin
        upper = result.upper_margin - drive_margin
        crank = crank_rod_margin(platform, pos, rpy, result.theta) - psi_min
    bad = ~closes | (lower < 0) | (upper < 0) | (crank < 0)
    for k, leg in zip(*np.nonzero(bad)):
        if not closes[k, leg]:
            why = LegStatus(int(result.status[k, leg])).reason
        elif lower[k, leg] < 0 or upper[k, leg] < 0:
            why = f"theta {math.degrees(result.theta[k, leg]):.4f} deg beyond the drive range less the margin"
        else:
            why = "crank-rod angle below the singularity margin"
        out.append(PoseViolation(int(k), int(leg), why))
    return out
