"""The path protocol every planner relies on, and the base class the shipped paths share.

A task path maps s in ``[s_start, s_end]`` to a platform pose (position of O
[mm], roll-pitch-yaw [rad], CONVENTIONS "Frames and the pose") with exact
s-derivatives. Planners (feasibility check, toppra timing, repair) accept any
object that has the attributes and methods of :class:`TaskPath`; the paths of
this package get parameter checking, :meth:`BasePath.poses` and
:meth:`BasePath.sample` from :class:`BasePath` and only implement
``_evaluate``.
"""

from __future__ import annotations

import copy
import enum
import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from .._validation import finite_number, readonly

__all__ = ["PathKind", "PATH_KINDS", "PathSample", "Poses", "TaskPath", "BasePath", "require_path"]


def require_path(path, needs=("s_start", "s_end", "evaluate", "poses"), any_of=()) -> None:
    """A TypeError naming what was passed where a task path (:class:`TaskPath`) belongs, and what it lacks:
    every attribute of ``needs`` and one of ``any_of``.

    Examples
    --------
    >>> try:
    ...     require_path([[0, 0, 250], [0, 0, 260]])
    ... except TypeError as exc:
    ...     str(exc).endswith("got list (no s_start, s_end, evaluate, poses)")
    True
    """
    missing = [name for name in needs if not hasattr(path, name)]
    if any_of and not any(hasattr(path, name) for name in any_of):
        missing.append(" or ".join(any_of))
    if missing:
        raise TypeError(
            "expected a task path (rss_plan.paths: WaypointPath, LinePath, HelixPath, ...), got"
            f" {type(path).__name__} (no {', '.join(missing)})"
        )


class PathKind(str, enum.Enum):
    """The kinds of task path, as named by ``[path] kind`` in a problem file.

    A ``str``: it equals, prints, formats and shows (``repr``) as its name in
    the file, as ``kind`` did when it was a plain string.

    Examples
    --------
    >>> PathKind("helix") == "helix", f"{PathKind.HELIX} path", PathKind.LINE
    (True, 'helix path', 'line')
    """

    HELIX = "helix"
    LINE = "line"
    CIRCLE = "circle"
    WAYPOINTS = "waypoints"
    EXPRESSION = "expression"

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)

    def __repr__(self) -> str:
        return repr(self.value)


PATH_KINDS = tuple(k.value for k in PathKind)


@dataclass(frozen=True, eq=False)
class PathSample:
    """Poses of a task path at parameters s, with their s-derivatives.

    Attributes
    ----------
    s : ndarray, shape (n,)
        Path parameter.
    position : ndarray, shape (n, 3)
        Platform centre O in the base frame [mm].
    orientation : ndarray, shape (n, 3)
        Roll, pitch, yaw [rad].
    d_position, dd_position : ndarray, shape (n, 3)
        dO/ds [mm] and d2O/ds2 [mm], per unit of s.
    omega, d_omega : ndarray, shape (n, 3)
        Angular velocity per unit of s and its s-derivative, base frame [rad].
    """

    s: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    d_position: np.ndarray
    dd_position: np.ndarray
    omega: np.ndarray
    d_omega: np.ndarray

    def __post_init__(self) -> None:
        for name in ("s", "position", "orientation", "d_position", "dd_position", "omega", "d_omega"):
            object.__setattr__(self, name, readonly(getattr(self, name)))


class Poses(NamedTuple):
    """Poses without derivatives (:meth:`TaskPath.poses`).

    Attributes
    ----------
    position : ndarray, shape (n, 3)
        Platform centre O in the base frame [mm].
    orientation : ndarray, shape (n, 3)
        Roll, pitch, yaw [rad].
    """

    position: np.ndarray
    orientation: np.ndarray


@runtime_checkable
class TaskPath(Protocol):
    """What a planner needs of a task path: a pose for each s in ``[s_start, s_end]``.

    Non-finite values: a path may be undefined at some s (an expression with
    a pole between the points where it was checked, ``1/(s - 0.3)``). Its
    :meth:`evaluate` and :meth:`poses` then return NaN or inf there instead
    of raising, and a planner must treat a non-finite pose or derivative as
    infeasible at that s (never as a pose to move to).

    Attributes
    ----------
    s_start, s_end : float
        The parameter range, ``s_start < s_end``.
    waypoint_s : ndarray, shape (m,) or None
        Parameters of the waypoints; None for parametric paths.
    max_speed : float
        Speed limit of the platform centre along this path [mm/s]; ``inf``
        for none (problem key ``max_speed_mm_s``).
    kind : str
        What the path is; the shipped paths use :class:`PathKind`.
    """

    s_start: float
    s_end: float
    waypoint_s: np.ndarray | None
    max_speed: float
    kind: str

    def evaluate(self, s: ArrayLike) -> PathSample:
        """Poses and their s-derivatives at parameters s (n,)."""

    def poses(self, s: ArrayLike) -> Poses:
        """Positions (n, 3) [mm] and roll-pitch-yaw (n, 3) [rad] at s (n,), without derivatives."""

    def sample(self, n: int) -> PathSample:
        """``n`` evenly spaced parameters from ``s_start`` to ``s_end``, ends included."""


class BasePath:
    """The shared implementation of the shipped task paths (:class:`TaskPath`).

    Subclasses set ``kind`` and implement ``_evaluate(s)`` for checked,
    clipped parameters s (n,), returning position, orientation, d_position,
    dd_position, omega and d_omega, each (n, 3); they may override ``_poses``
    where the poses cost less than the derivatives.

    A new path has no speed limit (``max_speed`` is ``inf``);
    :meth:`with_max_speed` gives the same path with one.

    Parameters
    ----------
    s_start, s_end : float
        The parameter range, finite, ``s_start < s_end``.
    waypoint_s : array_like, shape (m,), optional
        Parameters of the waypoints.

    Raises
    ------
    ValueError
        A range that is not finite or not increasing.
    """

    kind: str = "path"

    def __init__(self, s_start: float, s_end: float, waypoint_s: ArrayLike | None = None):
        s_start, s_end = (
            finite_number(v, k, allow_inf=True) for v, k in ((s_start, "s_start"), (s_end, "s_end"))
        )
        if not (math.isfinite(s_start) and math.isfinite(s_end) and s_start < s_end):
            raise ValueError(f"expected finite s_start < s_end, got [{s_start}, {s_end}]")
        self.s_start = s_start
        self.s_end = s_end
        self.waypoint_s = None if waypoint_s is None else readonly(waypoint_s)
        self.max_speed = math.inf

    def with_max_speed(self, max_speed: float) -> BasePath:
        """The same path with a speed limit of the platform centre.

        Parameters
        ----------
        max_speed : float
            Speed limit of the platform centre [mm/s], positive; ``inf`` for
            none (problem key ``max_speed_mm_s``).

        Returns
        -------
        BasePath
            A copy of this path; this one keeps its limit.

        Raises
        ------
        ValueError
            A speed limit that is not positive.

        Examples
        --------
        >>> from rss_plan.paths import LinePath
        >>> line = LinePath([0, 0, 240], [10, 0, 240])
        >>> line.with_max_speed(40.0).max_speed, line.max_speed
        (40.0, inf)
        """
        max_speed = finite_number(max_speed, "max_speed", allow_inf=True)
        if not max_speed > 0:
            raise ValueError(f"max_speed must be positive [mm/s], got {max_speed}")
        limited = copy.copy(self)
        limited.max_speed = max_speed
        return limited

    def __repr__(self) -> str:
        return f"{type(self).__name__}(s=[{self.s_start:g}, {self.s_end:g}])"

    def evaluate(self, s: ArrayLike) -> PathSample:
        """Poses and their s-derivatives at parameters s.

        Parameters
        ----------
        s : array_like, shape (n,)
            Path parameters in ``[s_start, s_end]`` (a scalar is read as n = 1).

        Returns
        -------
        PathSample

        Raises
        ------
        ValueError
            s not one-dimensional, not finite or outside the range (beyond a
            relative 1e-9).

        Examples
        --------
        >>> from rss_plan.paths import HelixPath
        >>> path = HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0)
        >>> path.evaluate([0.0 + 1.0]).position.round(3).tolist()
        [[11.683, 27.632, 226.5]]
        """
        s = self._parameters(s)
        return PathSample(s, *self._evaluate(s))

    def poses(self, s: ArrayLike) -> Poses:
        """Poses at parameters s, without derivatives (what a feasibility check needs).

        Equal to ``evaluate(s).position`` and ``evaluate(s).orientation``;
        cheaper where the derivatives cost (waypoint paths).

        Parameters
        ----------
        s : array_like, shape (n,)
            As for :meth:`evaluate`.

        Returns
        -------
        Poses
            ``position`` (n, 3) [mm] and ``orientation`` (n, 3), roll, pitch,
            yaw [rad]; unpacks as ``pos, rpy = path.poses(s)``.

        Raises
        ------
        ValueError
            As for :meth:`evaluate`.

        Examples
        --------
        >>> from rss_plan.paths import LinePath
        >>> pos, rpy = LinePath([0, 0, 240], [10, 0, 240]).poses([0.5])
        >>> pos.tolist(), rpy.tolist()
        ([[5.0, 0.0, 240.0]], [[0.0, 0.0, 0.0]])
        """
        return Poses(*self._poses(self._parameters(s)))

    def sample(self, n: int) -> PathSample:
        """``n`` evenly spaced parameters from ``s_start`` to ``s_end``, ends included.

        Parameters
        ----------
        n : int
            Number of samples, at least 2.

        Returns
        -------
        PathSample

        Raises
        ------
        ValueError
            ``n`` not an integer >= 2.

        Examples
        --------
        >>> from rss_plan.paths import LinePath
        >>> LinePath([0, 0, 240], [10, 0, 240]).sample(3).position[:, 0].tolist()
        [0.0, 5.0, 10.0]
        """
        if not isinstance(n, (int, np.integer)) or n < 2:
            raise ValueError(f"expected an integer n >= 2, got {n!r}")
        return self.evaluate(np.linspace(self.s_start, self.s_end, int(n)))

    def _parameters(self, s: ArrayLike) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if s.ndim != 1:
            raise ValueError(f"expected path parameters of shape (n,), got {s.shape}")
        if not np.isfinite(s).all():
            raise ValueError("path parameters must be finite")
        slack = 1e-9 * max(1.0, abs(self.s_start), abs(self.s_end))
        if s.size and (s.min() < self.s_start - slack or s.max() > self.s_end + slack):
            raise ValueError(
                f"path parameters must lie in [{self.s_start:g}, {self.s_end:g}], got [{s.min():g},"
                f" {s.max():g}]"
            )
        return np.clip(s, self.s_start, self.s_end)

    def _poses(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pos, rpy = self._evaluate(s)[:2]
        return np.asarray(pos, dtype=float), np.asarray(rpy, dtype=float)

    def _evaluate(self, s: np.ndarray) -> tuple[np.ndarray, ...]:
        raise NotImplementedError(f"{type(self).__name__} does not implement _evaluate")


def fixed_orientation(rpy: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll-pitch-yaw (n, 3) held at ``rpy``, with zero angular velocity and acceleration."""
    rpy = np.broadcast_to(np.asarray(rpy, dtype=float), (n, 3))
    zero = np.zeros((n, 3))
    return rpy, zero, zero
