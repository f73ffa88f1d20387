"""Forward kinematics that says which assembly it found: the nearest to a guess, and whether another is close.

Six drive angles fix the platform only up to its assembly modes: several
poses may close all six rods on the platform's branches. :func:`rss_plan.fk`
runs Newton from one guess; :func:`fk_nearest` runs it from the guess and
from :data:`GUESS_OFFSETS` around it (one batched call), keeps the distinct
assemblies found, returns the one nearest the guess, and reports

- the **platform margin** there (:func:`rss_plan.kinematics.singularity.platform_margin`)
  and whether it is below the singularity guard (near a platform
  singularity, where two assemblies meet);
- the **nearest other assembly** found and its distance, flagged when it is
  closer than :data:`CLOSE_ASSEMBLY_MM`: a mechanism there can snap from one
  to the other, and a small error in the guess gives the wrong one.

Distances between poses are ``|dO| + L * angle(R1^T R2)`` [mm], L the mean
platform joint radius (a rotation of 1 rad moves the joints about L mm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .._validation import finite_number, vector
from ..platform.geometry import N_LEGS, Platform
from .core import FKStatus, _characteristic_length, fk
from .singularity import SingularityGuard, platform_margin

__all__ = ["FKNearest", "fk_nearest", "CLOSE_ASSEMBLY_MM", "GUESS_OFFSETS", "pose_distance"]

#: Another assembly nearer than this [mm] (pose distance, see the module notes) is reported as close.
CLOSE_ASSEMBLY_MM = 25.0
#: Two solutions nearer than this [mm] are the same assembly.
_SAME_MM = 1e-4


def _offsets() -> np.ndarray:
    rows = [np.zeros(6)]
    for axis in range(3):
        for d in (10.0, 30.0, 60.0):
            for sign in (1.0, -1.0):
                row = np.zeros(6)
                row[axis] = sign * d
                rows.append(row)
    for axis in range(3, 6):
        for a in (0.15, 0.4):
            for sign in (1.0, -1.0):
                row = np.zeros(6)
                row[axis] = sign * a
                rows.append(row)
    out = np.array(rows)
    out.setflags(write=False)
    return out


#: Offsets (x, y, z [mm], roll, pitch, yaw [rad]) added to the guess, the first zero: 10, 30 and 60 mm
#: along each axis, 0.15 and 0.4 rad about each, both ways (31 starts).
GUESS_OFFSETS = _offsets()


def pose_distance(platform: Platform, a, b) -> np.ndarray:
    """Distance between poses ``|dO| + L * angle`` [mm], L the mean platform joint radius.

    Parameters
    ----------
    platform : Platform
    a, b : array_like, shape (..., 6)
        Poses: x, y, z [mm], roll, pitch, yaw [rad]; broadcast.

    Returns
    -------
    ndarray, shape (...)

    Examples
    --------
    >>> p = Platform.paper()
    >>> float(pose_distance(p, [0, 0, 250, 0, 0, 0], [3, 4, 250, 0, 0, 0]))
    5.0
    """
    a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    shape = a.shape[:-1]
    a, b = a.reshape(-1, 6), b.reshape(-1, 6)
    length = _characteristic_length(platform)
    turn = (Rotation.from_euler("xyz", a[:, 3:]).inv() * Rotation.from_euler("xyz", b[:, 3:])).magnitude()
    return (np.linalg.norm(a[:, :3] - b[:, :3], axis=1) + length * turn).reshape(shape)


@dataclass(frozen=True, eq=False)
class FKNearest:
    """The result of :func:`fk_nearest`.

    Attributes
    ----------
    status : FKStatus
        CONVERGED when some start found an assembly on the platform's branches.
    pose : ndarray, shape (6,)
        The assembly nearest the guess: x, y, z [mm], roll, pitch, yaw [rad]; NaN when none.
    residual_mm : float
        Largest closure error there [mm].
    guess : ndarray, shape (6,)
        The guess.
    guess_distance_mm : float
        Pose distance from the guess to ``pose`` [mm].
    platform_margin : float
        Platform singularity margin at ``pose`` (Hadamard ratio; NaN when none).
    near_singularity : bool
        ``platform_margin`` is below the guard's ``min_platform_margin``.
    other_pose : ndarray, shape (6,), or None
        The nearest other assembly found, None when every start found the same one.
    other_distance_mm : float
        Its pose distance from ``pose`` [mm] (inf when none).
    other_close : bool
        ``other_distance_mm < close_mm``.
    assemblies : int
        Distinct assemblies found from the starts.
    guard : SingularityGuard
    close_mm : float
        The distance below which another assembly counts as close [mm].
    """

    status: FKStatus
    pose: np.ndarray
    residual_mm: float
    guess: np.ndarray
    guess_distance_mm: float
    platform_margin: float
    near_singularity: bool
    other_pose: np.ndarray | None
    other_distance_mm: float
    other_close: bool
    assemblies: int
    guard: SingularityGuard
    close_mm: float = CLOSE_ASSEMBLY_MM

    @property
    def converged(self) -> bool:
        """An assembly was found."""
        return self.status is FKStatus.CONVERGED

    def warnings(self) -> list[str]:
        """Lines for people: a near singularity, a close other assembly (empty when neither)."""
        out = []
        if self.near_singularity:
            out.append(
                f"near a platform singularity: platform margin {self.platform_margin:.3g} is below the guard "
                f"{self.guard.min_platform_margin:.3g}; another assembly may be arbitrarily close"
            )
        if self.other_close:
            xyz = ", ".join(f"{v:.3f}" for v in self.other_pose[:3])
            rpy = ", ".join(f"{math.degrees(v):.3f}" for v in self.other_pose[3:])
            out.append(
                f"another assembly lies {self.other_distance_mm:.3g} mm away (below {self.close_mm:g} mm): "
                f"x, y, z = ({xyz}) mm, roll, pitch, yaw = ({rpy}) deg; check the guess (--guess)"
            )
        return out


def fk_nearest(
    platform: Platform,
    theta,
    guess=None,
    *,
    guard: SingularityGuard | None = None,
    close_mm: float = CLOSE_ASSEMBLY_MM,
) -> FKNearest:
    """The assembly for six drive angles nearest the guess, with its singularity margin and the nearest other
    one.

    Parameters
    ----------
    platform : Platform
    theta : array_like, shape (6,)
        Drive angles [rad].
    guess : array_like, shape (6,), optional
        x, y, z [mm], roll, pitch, yaw [rad]; default :attr:`Platform.home_pose`.
    guard : SingularityGuard, optional
        Its ``min_platform_margin`` sets ``near_singularity``; default on.
    close_mm : float
        Another assembly nearer than this [mm] sets ``other_close``.

    Returns
    -------
    FKNearest

    Raises
    ------
    ValueError
        Drive angles or a guess that are not six finite numbers, or a
        ``close_mm`` that is not positive.

    Examples
    --------
    >>> from rss_plan import ik
    >>> p = Platform.paper()
    >>> r = fk_nearest(p, ik(p, [10.0, -5.0, 240.0]).theta)
    >>> np.round(r.pose[:3], 6).tolist(), r.near_singularity, r.other_close
    ([10.0, -5.0, 240.0], False, False)
    """
    theta = vector(theta, N_LEGS, "theta")
    guess = np.array(platform.home_pose if guess is None else vector(guess, 6, "guess"), dtype=float)
    guard = SingularityGuard() if guard is None else guard
    close_mm = finite_number(close_mm, "close_mm [mm]", lo=0.0, lo_open=True)
    starts = guess + GUESS_OFFSETS
    result = fk(platform, theta, guess=(starts[:, :3], starts[:, 3:]))
    ok = np.flatnonzero(result.converged)
    nan6 = np.full(6, np.nan)
    if ok.size == 0:
        status = FKStatus(int(result.status[0]))
        return FKNearest(
            status,
            nan6,
            math.nan,
            guess,
            math.nan,
            math.nan,
            False,
            None,
            math.inf,
            False,
            0,
            guard,
            close_mm,
        )
    poses = np.concatenate([result.position[ok], result.orientation[ok]], axis=1)
    distinct: list[int] = []
    for k in range(len(poses)):
        if all(pose_distance(platform, poses[k], poses[j]) > _SAME_MM for j in distinct):
            distinct.append(k)
    found = poses[distinct]
    from_guess = pose_distance(platform, found, guess)
    best = int(np.argmin(from_guess))
    pose = found[best]
    margin = float(platform_margin(platform, pose[:3], pose[3:]))
    others = np.delete(found, best, axis=0)
    other, other_mm = None, math.inf
    if len(others):
        gaps = pose_distance(platform, others, pose)
        j = int(np.argmin(gaps))
        other, other_mm = others[j].copy(), float(gaps[j])
        other.setflags(write=False)
    pose = pose.copy()
    for arr in (pose, guess):
        arr.setflags(write=False)
    near = bool(guard.min_platform_margin > 0 and not margin >= guard.min_platform_margin)
    return FKNearest(
        FKStatus.CONVERGED,
        pose,
        float(result.residual_mm[ok[distinct[best]]]),
        guess,
        float(from_guess[best]),
        margin,
        near,
        other,
        other_mm,
        other_mm < close_mm,
        len(found),
        guard,
        close_mm,
    )
