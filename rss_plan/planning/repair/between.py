"""The path between waypoints in the repair NLP: the waypoint spline as a sparse linear map of the variables.

:class:`rss_plan.paths.WaypointPath` puts waypoint ``j`` at ``s = j`` and runs
a natural cubic spline through the positions. On ``[i, i + 1]``, at
``t = s - i``, with the spline's second derivatives (moments) ``M_i``,

    ``p(s) = (1 - t) P_i + t P_i+1 + ((1 - t)^3 - (1 - t)) M_i / 6 + (t^3 - t) M_i+1 / 6``,

and the moments solve ``M_i-1 + 4 M_i + M_i+1 = 6 (P_i-1 - 2 P_i + P_i+1)``
with ``M_0 = M_m-1 = 0`` (natural ends). Both are linear, and both are local:
the repair NLP takes the moments of the interior waypoints as variables, so
the position at an intermediate sample is a sparse linear map of the waypoint
and moment variables (each row has at most four terms), with no truncation of
the spline's global basis. The orientation (scipy's ``RotationSpline``) is not
linear in the waypoints; the NLP takes it linearised about the current
waypoints, ``rpy(s) ~ rpy_cur(s) + (1 - t) (o_i - o_i,cur) + t (o_i+1 - o_i+1,cur)``,
exact at the current iterate and re-linearised every round.

Everything here is numpy and scipy; :mod:`.nlp` turns
:func:`spline_rows` into the NLP's linear constraints.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

__all__ = [
    "MAX_BETWEEN",
    "between_count",
    "between_s",
    "SplineRows",
    "spline_rows",
    "spline_moments",
    "orientation_offsets",
    "NLPLayout",
    "nlp_layout",
    "linear_rows",
]

#: Most intermediate samples per waypoint interval in the NLP (what is left between them goes to the rounds).
MAX_BETWEEN = 3


def between_count(resolution: float) -> int:
    """Intermediate NLP samples per waypoint interval for a check at ``resolution`` (in s; an interval is 1).

    The NLP holds the constraints at ``q + 1`` evenly spaced points of each
    interval. Where the check's own grid is that coarse (``resolution >=
    1 / (q + 1)``) those are as many points as the check takes, ``ceil(1 /
    resolution) - 1`` between waypoints; finer checks get
    :data:`MAX_BETWEEN`. Between points ``h = 1 / (q + 1)`` apart a constraint
    that binds at both can be exceeded by at most ``h^2 / 8`` times its
    second derivative along s, 1/16 of what the spline through the samples
    alone allows at ``q = 3``; the rounds of the repair take that rest.

    Parameters
    ----------
    resolution : float
        The check's largest step of s, > 0.

    Returns
    -------
    int
        ``q`` in ``0 .. MAX_BETWEEN``.

    Examples
    --------
    >>> between_count(1e-3), between_count(0.5), between_count(1.0)
    (3, 1, 0)
    """
    if not (math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"resolution must be finite and > 0, got {resolution}")
    return int(min(max(math.ceil(1.0 / resolution - 1e-9) - 1, 0), MAX_BETWEEN))


def between_s(waypoints: int, q: int, intervals: tuple[int, ...] | None = None) -> np.ndarray:
    """Path parameter of the intermediate samples, interval after interval, shape (len(intervals) q,).

    ``intervals``: the waypoint intervals ``[i, i + 1]`` that have them (default all, ``0 .. waypoints - 2``).

    Examples
    --------
    >>> between_s(3, 1).tolist(), between_s(4, 1, (2,)).tolist()
    ([0.5, 1.5], [2.5])
    """
    chosen = np.arange(waypoints - 1) if intervals is None else np.asarray(intervals, dtype=int)
    t = np.arange(1, q + 1) / (q + 1)
    return (chosen[:, None] + t[None, :]).ravel()


class SplineRows(NamedTuple):
    """The waypoint spline as sparse rows over ``[P (m), M (m - 2), X (n)]`` of one coordinate.

    ``moments @ v = 0`` is the moment system of the interior waypoints;
    ``positions @ v = 0`` says that the intermediate value ``X_j`` is the
    spline at ``between_s(m, q, intervals)[j]``. Columns: waypoints ``P``
    (m), interior moments ``M`` (m - 2), intermediate values ``X`` (n).
    """

    moments: sp.csr_matrix
    positions: sp.csr_matrix


def spline_rows(waypoints: int, q: int, intervals: tuple[int, ...] | None = None) -> SplineRows:
    """The sparse moment system and intermediate-value rows of the natural spline (unit knots).

    Parameters
    ----------
    waypoints : int
        m >= 2.
    q : int
        Intermediate samples per interval, >= 0.
    intervals : tuple of int, optional
        The intervals with intermediate samples (default all).

    Returns
    -------
    SplineRows

    Examples
    --------
    >>> rows = spline_rows(3, 1)  # columns P0, P1, P2, M1, X0, X1
    >>> rows.moments.toarray().tolist()
    [[-6.0, 12.0, -6.0, 4.0, 0.0, 0.0]]
    >>> rows.positions.toarray()[0].tolist()  # X0 = (P0 + P1) / 2 - M1 / 16
    [-0.5, -0.5, 0.0, 0.0625, 1.0, 0.0]
    """
    m = waypoints
    chosen = tuple(range(m - 1)) if intervals is None else tuple(intervals)
    n = len(chosen) * q
    cols = m + (m - 2) + n
    mcol = lambda k: m + k - 1  # noqa: E731 - column of the moment of interior waypoint k (1 .. m-2)
    r, c, v = [], [], []
    for k in range(1, m - 1):
        row = k - 1
        for kk, w in ((k - 1, 1.0), (k, 4.0), (k + 1, 1.0)):
            if 0 < kk < m - 1:
                r.append(row), c.append(mcol(kk)), v.append(w)
        for kk, w in ((k - 1, -6.0), (k, 12.0), (k + 1, -6.0)):
            r.append(row), c.append(kk), v.append(w)
    moments = sp.csr_matrix((v, (r, c)), shape=(max(m - 2, 0), cols))
    t = np.arange(1, q + 1) / (q + 1)
    r, c, v = [], [], []
    for slot, i in enumerate(chosen):
        for j, tj in enumerate(t):
            row = slot * q + j
            r.append(row), c.append(2 * m - 2 + row), v.append(1.0)
            r.append(row), c.append(i), v.append(-(1.0 - tj))
            r.append(row), c.append(i + 1), v.append(-tj)
            for kk, w in ((i, ((1.0 - tj) ** 3 - (1.0 - tj)) / 6.0), (i + 1, (tj**3 - tj) / 6.0)):
                if 0 < kk < m - 1:
                    r.append(row), c.append(mcol(kk)), v.append(-w)
    positions = sp.csr_matrix((v, (r, c)), shape=(n, cols))
    return SplineRows(moments, positions)


def spline_moments(values: np.ndarray) -> np.ndarray:
    """Second derivatives of the natural spline (unit knots) at the interior waypoints, shape (m - 2, ...).

    Examples
    --------
    >>> spline_moments(np.array([0.0, 1.0, 0.0])).tolist()  # 4 M = 6 (0 - 2 + 0)
    [-3.0]
    """
    values = np.asarray(values, dtype=float)
    m = len(values)
    if m < 3:
        return np.zeros((0,) + values.shape[1:])
    rows = spline_rows(m, 0).moments
    lhs = rows[:, m : 2 * m - 2].tocsc()
    rhs = -(rows[:, :m] @ values.reshape(m, -1))
    return np.asarray(sp.linalg.spsolve(lhs, rhs)).reshape((m - 2,) + values.shape[1:])


def orientation_offsets(
    rpy: np.ndarray, spline_rpy: np.ndarray, q: int, intervals: tuple[int, ...] | None = None
) -> np.ndarray:
    """Offsets of the linearised orientation: the spline's roll, pitch, yaw less the linear blend of the
    waypoints.

    Parameters
    ----------
    rpy : ndarray, shape (m, 3)
        Waypoint orientations [rad].
    spline_rpy : ndarray, shape (n, 3)
        The rotation spline through them at :func:`between_s` [rad].
    q : int
    intervals : tuple of int, optional
        As :func:`between_s`.

    Returns
    -------
    ndarray, shape (n, 3)
        ``spline_rpy - ((1 - t) rpy_i + t rpy_i+1)``, each wrapped to
        ``(-pi, pi]`` (roll, pitch, yaw that differ by whole turns are one
        orientation) [rad].

    Examples
    --------
    >>> orientation_offsets(np.zeros((2, 3)), np.zeros((1, 3)), 1).tolist()
    [[0.0, 0.0, 0.0]]
    """
    chosen = np.arange(len(rpy) - 1) if intervals is None else np.asarray(intervals, dtype=int)
    t = np.tile(np.arange(1, q + 1) / (q + 1), len(chosen))[:, None]
    i = np.repeat(chosen, q)
    blend = (1.0 - t) * rpy[i] + t * rpy[i + 1]
    return np.remainder(spline_rpy - blend + math.pi, 2.0 * math.pi) - math.pi


class NLPLayout(NamedTuple):
    """Where the variables and the linear constraints of a repair NLP with intermediate samples are.

    Variables ``x``: ``m`` waypoint blocks (the free coordinates ``idx``, then
    theta_1..6), ``n = len(intervals) q`` intermediate blocks (the free position
    coordinates, then roll, pitch, yaw when any orientation is free, then
    theta_1..6), then the interior moments of each free position coordinate
    (coordinate after coordinate, ``m - 2`` each; none without intermediate samples). Linear rows: the moment
    systems, then the intermediate positions (coordinate after coordinate),
    then the intermediate orientations (sample after sample, roll, pitch, yaw),
    all ``= 0`` except the orientation rows, whose right side is the
    linearisation's offset (:func:`orientation_offsets` plus the fixed
    orientation coordinates' blend).
    """

    waypoints: int
    q: int
    idx: tuple[int, ...]  # free pose coordinates of a waypoint (0..5)
    between_idx: tuple[int, ...]  # free pose coordinates of an intermediate sample
    position: tuple[int, ...]  # free position coordinates
    orientation: tuple[int, ...]  # free orientation coordinates
    intervals: tuple[int, ...]  # waypoint intervals [i, i + 1] with intermediate samples

    @property
    def between(self) -> int:
        """Intermediate samples ``n``."""
        return len(self.intervals) * self.q

    @property
    def waypoint_vars(self) -> int:
        return len(self.idx) + 6

    @property
    def between_vars(self) -> int:
        return len(self.between_idx) + 6

    @property
    def moment_offset(self) -> int:
        return self.waypoints * self.waypoint_vars + self.between * self.between_vars

    @property
    def variables(self) -> int:
        return self.moment_offset + (len(self.position) * max(self.waypoints - 2, 0) if self.between else 0)

    @property
    def orientation_rows(self) -> int:
        """Linear rows with a right side (the last ones): 3 per intermediate sample when any orientation is
        free."""
        return 3 * self.between if self.orientation else 0


def nlp_layout(
    waypoints: int, q: int, idx: tuple[int, ...], intervals: tuple[int, ...] | None = None
) -> NLPLayout:
    """The layout of a repair NLP with ``q`` intermediate samples in each of ``intervals`` (default all), free
    coordinates ``idx``.

    Examples
    --------
    >>> lay = nlp_layout(4, 3, (2, 5))  # z and yaw free
    >>> lay.between_idx, lay.variables  # intermediates carry z and roll, pitch, yaw
    ((2, 3, 4, 5), 124)
    >>> nlp_layout(4, 3, (2, 5), (1,)).variables  # intermediates in interval [1, 2] only
    64
    """
    position = tuple(c for c in idx if c < 3)
    orientation = tuple(c for c in idx if c >= 3)
    between_idx = position + ((3, 4, 5) if orientation else ())
    chosen = tuple(range(waypoints - 1)) if intervals is None else tuple(sorted({int(i) for i in intervals}))
    if any(not 0 <= i < waypoints - 1 for i in chosen):
        raise ValueError(f"intervals must be among 0 .. {waypoints - 2}, got {list(chosen)}")
    return NLPLayout(waypoints, q, tuple(idx), between_idx, position, orientation, chosen if q else ())


def linear_rows(layout: NLPLayout) -> sp.csr_matrix:
    """The linear constraints of the intermediate samples over the NLP's variables (see :class:`NLPLayout`).

    Examples
    --------
    >>> a = linear_rows(nlp_layout(3, 1, (2,)))  # z free: 1 moment row, 2 position rows
    >>> a.shape
    (3, 36)
    """
    m, n = layout.waypoints, layout.between
    nx, nxi, off_i, off_m = (
        layout.waypoint_vars,
        layout.between_vars,
        m * layout.waypoint_vars,
        layout.moment_offset,
    )
    rows = spline_rows(m, layout.q, layout.intervals)
    blocks = []
    for r, c in enumerate(layout.position):
        cols = np.concatenate([
            np.arange(m) * nx + layout.idx.index(c),
            off_m + r * (m - 2) + np.arange(m - 2),
            off_i + np.arange(n) * nxi + r,
        ])  # fmt: skip
        for part in rows:
            part = part.tocoo()
            blocks.append(
                sp.csr_matrix(
                    (part.data, (part.row, cols[part.col])), shape=(part.shape[0], layout.variables)
                )
            )
    if layout.orientation:
        t = np.tile(np.arange(1, layout.q + 1) / (layout.q + 1), len(layout.intervals))
        i = np.repeat(np.array(layout.intervals, dtype=int), layout.q)
        r, cc, v = [], [], []
        for c in range(3, 6):
            row = np.arange(n) * 3 + (c - 3)
            (
                r.append(row),
                cc.append(off_i + np.arange(n) * nxi + len(layout.position) + (c - 3)),
                v.append(np.ones(n)),
            )
            if c in layout.orientation:
                k = layout.idx.index(c)
                r += [row, row]
                cc += [i * nx + k, (i + 1) * nx + k]
                v += [-(1.0 - t), -t]
        data = (np.concatenate(v), (np.concatenate(r), np.concatenate(cc)))
        blocks.append(sp.csr_matrix(data, shape=(3 * n, layout.variables)))
    if not blocks:
        return sp.csr_matrix((0, layout.variables))
    return sp.vstack(blocks).tocsr()
