"""Sample grids of the continuous feasibility check (:func:`rss_plan.analysis.feasibility.check_path`), and
its runs.

The dense grid is ``s_i = s0 + (s1 - s0) i / (n - 1)``, ``i = 0 .. n - 1``
(its last point exactly ``s1``), merged with the waypoints strictly inside
``(s0, s1)``. The adaptive check samples a coarse subset of it first (every
``COARSE_STEPS``-th dense point, and the waypoints), bounds each margin
between neighbouring coarse samples, and samples the dense grid only on the
coarse intervals whose bound does not keep it clear (:func:`interval_bounds`,
:func:`refined_segments`), and where the pose is not finite at some
dense point (for paths not finite by construction, their poses are scanned
on the whole dense grid, without IK).

The bound on a coarse interval ``[s_k, s_k+1]`` of length ``h`` and one margin
column ``f``: a function whose second derivative is at most ``M`` in size on
the interval stays above its chord less ``M h^2 / 8``, so above
``min(f_k, f_k+1) - M h^2 / 8``. ``M`` is estimated by the largest second
divided difference ``2 f[s_j-1, s_j, s_j+1]`` of the coarse samples at
``j = k-1 .. k+2`` (the interval's ends and one sample beyond each, across
waypoints too; at the path's first and last sample, which have none, the
linear extrapolation ``2 D_1 - D_2`` of the two nearest: the slope term),
taken ``SAFETY`` times. The estimate holds where the
margin's second derivative changes by less than a factor ``SAFETY`` within two
coarse steps, i.e. for paths whose features are wider than a few coarse
steps; the waypoints are coarse samples, and every piece between two of them
has at least ``MIN_PER_PIECE`` coarse intervals (a spline's pieces bend on
their own, so the second differences must see each from inside).

:class:`RunTracker` follows the runs of violated samples of each margin
column through the samples, fed in increasing chunks (the coarse intervals
left out lie between samples that hold every margin).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

#: Dense steps per coarse step of the adaptive check (H = COARSE_STEPS * resolution).
COARSE_STEPS = 32
#: Factor on the estimated second derivative in the bound between coarse samples (at least 4).
SAFETY = 8.0
#: Coarse samples per margin evaluation (bounded memory: the margins of a chunk are (chunk, 6, 5) floats).
COARSE_CHUNK = 50_000
#: The reported smallest margins are those of the dense grid to this much (absolute, in each margin's unit):
#: a flat stretch at the smallest margin is not sampled densely for a difference in the last bits.
MIN_TOLERANCE = 1e-10
#: Coarse intervals of each waypoint piece at least (its dense points where it has fewer).
MIN_PER_PIECE = 4
#: Fewer coarse intervals than this: the check samples the dense grid everywhere.
MIN_INTERVALS = 4


class DenseGrid:
    """The dense sample grid of a check: ``n`` points on ``[s0, s1]`` and the waypoints inside.

    Parameters
    ----------
    s0, s1 : float
        The path parameter range, ``s1 > s0``.
    n : int
        Dense grid points, >= 2.
    inner : ndarray, shape (w,)
        Sorted waypoint parameters strictly inside ``(s0, s1)``.
    """

    def __init__(self, s0: float, s1: float, n: int, inner: np.ndarray):
        self.s0, self.s1, self.n, self.inner = s0, s1, n, inner

    def values(self, i0: int, i1: int) -> np.ndarray:
        """Grid points ``i0 .. i1 - 1`` (the last one exactly ``s1``)."""
        grid = self.s0 + (self.s1 - self.s0) * np.arange(i0, i1) / (self.n - 1)
        if i1 == self.n and i1 > i0:
            grid[-1] = self.s1
        return grid

    def chunks(self, a: float, b: float, chunk: int) -> Iterator[np.ndarray]:
        """The samples in ``[a, b]`` (grid points and waypoints, increasing, each once), in chunks of about
        ``chunk``."""
        scale = (self.n - 1) / (self.s1 - self.s0)
        i_lo = max(0, int(math.floor((a - self.s0) * scale)) - 1)
        i_hi = min(self.n, int(math.ceil((b - self.s0) * scale)) + 2)
        for i in range(i_lo, i_hi, chunk):
            last = i + chunk >= i_hi
            grid = self.values(i, min(i + chunk, i_hi))
            lo_s = a if i == i_lo else grid[0]
            hi_s = b if last else float(self.values(i + chunk, i + chunk + 1)[0])
            grid = grid[(grid >= a) & (grid <= b)]
            wp = self.inner[(self.inner >= lo_s) & ((self.inner <= hi_s) if last else (self.inner < hi_s))]
            samples = merge(grid, wp)
            if samples.size:
                yield samples

    def batches(self, segments: list[tuple[float, float]], chunk: int) -> Iterator[np.ndarray]:
        """The samples of increasing disjoint ``segments`` (:meth:`chunks`), joined into batches of about
        ``chunk``
        (one margin evaluation each: a batch may span the gaps between segments)."""
        parts: list[np.ndarray] = []
        size = 0
        for a, b in segments:
            for part in self.chunks(a, b, chunk):
                parts.append(part)
                size += len(part)
                if size >= chunk:
                    yield np.concatenate(parts)
                    parts, size = [], 0
        if parts:
            yield np.concatenate(parts)

    def coarse(self, step: int) -> np.ndarray:
        """Every ``step``-th grid point and the last, without those nearer than half a coarse step
        to a waypoint, merged with the waypoints: increasing, first ``s0``, last ``s1``."""
        idx = np.arange(0, self.n, step)
        if idx[-1] != self.n - 1:
            idx = np.append(idx, self.n - 1)
        grid = self.s0 + (self.s1 - self.s0) * idx / (self.n - 1)
        grid[-1] = self.s1
        if self.inner.size:
            half = 0.5 * step * (self.s1 - self.s0) / (self.n - 1)
            at = np.searchsorted(self.inner, grid)
            below, above = self.inner[np.maximum(at - 1, 0)], self.inner[np.minimum(at, len(self.inner) - 1)]
            gap = np.minimum(np.abs(grid - below), np.abs(above - grid))
            keep = gap >= half
            keep[0] = keep[-1] = True
            grid = grid[keep]
        return merge(merge(grid, self._per_piece(grid)), self.inner)

    def _per_piece(self, grid: np.ndarray) -> np.ndarray:
        """Dense grid points that give every waypoint piece at least ``MIN_PER_PIECE`` coarse intervals (about
        evenly spaced; all its dense points where it has fewer): a spline's pieces bend on their own, and the
        bound's second differences must see each piece from inside, not only at its waypoints."""
        if self.inner.size == 0:
            return np.empty(0)
        ends = np.concatenate([[self.s0], self.inner, [self.s1]])
        inside = np.searchsorted(grid, ends[1:], side="left") - np.searchsorted(grid, ends[:-1], side="right")
        short = np.flatnonzero(inside < MIN_PER_PIECE - 1)
        if short.size == 0:
            return np.empty(0)
        scale = (self.n - 1) / (self.s1 - self.s0)
        a, b = (
            (ends[short] - self.s0) * scale,
            (ends[short + 1] - self.s0) * scale,
        )  # the pieces in dense index units
        k = np.arange(1, MIN_PER_PIECE) / MIN_PER_PIECE
        idx = np.rint(a[:, None] + (b - a)[:, None] * k[None, :]).astype(np.int64).ravel()
        idx = np.unique(idx[(idx > 0) & (idx < self.n - 1)])
        s = self.s0 + (self.s1 - self.s0) * idx / (self.n - 1)
        return s[~np.isin(s, self.inner)]


# : A coarse interval does not resolve the pose where the trapezoid rule on the path's own derivatives misses
# the
#: chord (of the position, or the rotation angle) by more than this fraction of the largest step they give.
UNRESOLVED = 0.25


def unresolved_intervals(s: np.ndarray, position, d_position, rotation, omega) -> np.ndarray:
    """Coarse intervals on which the samples do not resolve the pose: bool, shape (len(s) - 1,).

    The margins are smooth functions of the pose, and the bound of
    :func:`interval_bounds` reads their second differences at the coarse
    samples; it cannot see a pose that turns on the scale of one coarse step
    (a circle whose period is near the step comes back to the same phase at
    every sample). The path's derivatives show it: where the position moves
    smoothly, ``p_k+1 - p_k`` is ``h (p'_k + p'_k+1) / 2`` to within
    ``h^3 |p'''| / 12``, and likewise the angle of ``R_k^T R_k+1`` and
    ``h (|w_k| + |w_k+1|) / 2``. An interval is unresolved where either misses
    by more than ``UNRESOLVED`` of ``h`` times the larger rate (a circle: a
    step of about 1.7 rad of its phase), or where a value is not finite.

    Parameters
    ----------
    s : ndarray, shape (n,)
        Increasing coarse samples.
    position, d_position : ndarray, shape (n, 3)
        Position [mm] and its s-derivative [mm per unit].
    rotation : ndarray, shape (n, 3, 3)
        Orientation matrices.
    omega : ndarray, shape (n, 3)
        Angular velocity per unit of s [rad per unit].

    Returns
    -------
    ndarray of bool, shape (n - 1,)

    Examples
    --------
    >>> s = np.linspace(0.0, 1.0, 5)
    >>> ph = 2 * np.pi * 4 * s  # a circle turning once per step: every sample at the same phase
    >>> pos = np.stack([np.cos(ph), np.sin(ph), 0 * s], axis=1)
    >>> d = 8 * np.pi * np.stack([-np.sin(ph), np.cos(ph), 0 * s], axis=1)
    >>> unresolved_intervals(s, pos, d, np.broadcast_to(np.eye(3), (5, 3, 3)), np.zeros((5, 3))).tolist()
    [True, True, True, True]
    """
    h = np.diff(s)[:, None]
    dp = np.diff(position, axis=0)
    mean = 0.5 * (d_position[1:] + d_position[:-1]) * h
    rate = (
        np.maximum(np.linalg.norm(d_position[1:], axis=1), np.linalg.norm(d_position[:-1], axis=1)) * h[:, 0]
    )
    bad_p = np.linalg.norm(dp - mean, axis=1) > UNRESOLVED * rate + 1e-12 * (
        1.0 + np.abs(position[1:]).max(axis=1)
    )
    rel = np.einsum("nji,njk->nik", rotation[:-1], rotation[1:])
    angle = np.arccos(np.clip(0.5 * (np.trace(rel, axis1=1, axis2=2) - 1.0), -1.0, 1.0))
    w = np.linalg.norm(omega, axis=1)
    turn = 0.5 * (w[1:] + w[:-1]) * h[:, 0]
    bad_r = np.abs(angle - turn) > UNRESOLVED * np.maximum(w[1:], w[:-1]) * h[:, 0] + 1e-9
    values = (position, d_position, omega)
    finite = np.logical_and.reduce([np.isfinite(v).all(axis=1) for v in values]) & np.isfinite(rotation).all(
        axis=(1, 2)
    )
    return bad_p | bad_r | ~(finite[1:] & finite[:-1])


def merge(grid: np.ndarray, extra: np.ndarray) -> np.ndarray:
    """``np.union1d(grid, extra)`` for an increasing ``grid``, without sorting the grid again."""
    extra = np.unique(extra)
    if extra.size == 0:
        return grid
    if grid.size == 0:
        return extra
    at = np.searchsorted(grid, extra)
    new = (at == len(grid)) | (grid[np.minimum(at, len(grid) - 1)] != extra)
    return np.insert(grid, at[new], extra[new])


def interval_bounds(
    s: np.ndarray, m: np.ndarray, status: np.ndarray, first: bool, last: bool, safety: float = SAFETY
):
    """Lower bounds of each margin column between neighbouring coarse samples, and the intervals to sample
    densely.

    Parameters
    ----------
    s : ndarray, shape (c,)
        Coarse samples, increasing; the intervals bounded are those between
        ``s[2] .. s[c-3]`` (two samples of context each side), or from
        ``s[0]`` where ``first`` (the path's start), to ``s[c-1]`` where
        ``last``.
    m : ndarray, shape (c, 6, 5)
        The check's signed margins at ``s`` (>= 0 holds; +inf where a
        column is not checked or does not apply).
    status : ndarray, shape (c, 6)
        The legs' IK status (:class:`rss_plan.LegStatus`) at ``s``.
    first, last : bool
        ``s[0]`` is the path's start, ``s[c-1]`` its end.
    safety : float
        Factor on the estimated second derivative.

    Returns
    -------
    lower : ndarray, shape (q, 6, 5)
        Lower bound of each column on each interval (+inf where both ends
        are +inf, -inf where no bound holds).
    hard : ndarray of bool, shape (q,)
        Intervals sampled densely whatever the bound: a leg does not close
        (or its margin is not finite) at an end or at the neighbouring
        samples, a leg's IK status differs between the ends, or a column is
        finite at one end only.
    """
    c = len(s)
    lo_k = 0 if first else 2
    hi_k = c - 1 if last else c - 3  # intervals lo_k .. hi_k - 1
    k = np.arange(lo_k, hi_k)
    opens = ~(m[:, :, 0] >= 0)  # a leg that does not close (or whose closure margin is NaN)
    near = np.stack([opens[np.clip(k + d, 0, c - 1)] for d in (-1, 0, 1, 2)]).any(axis=(0, 2))
    flat = m.reshape(c, -1)
    active = ~np.isposinf(flat).all(axis=0)  # columns not checked (+inf everywhere) are bounded by +inf
    lower = np.full((len(k), flat.shape[1]), np.inf)
    lower[:, active], hard = _bounds(s, flat[:, active], k, first, last, safety)
    changes = (status[k] != status[k + 1]).any(axis=1)
    return lower.reshape(len(k), *m.shape[1:]), hard | near | changes


def _bounds(s: np.ndarray, f: np.ndarray, k: np.ndarray, first: bool, last: bool, safety: float):
    """:func:`interval_bounds` of the columns of ``f`` (c, p) on the intervals ``k``, and those finite at one
    end only."""
    c = len(s)
    h = np.diff(s)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        slope = np.diff(f, axis=0) / h[:, None]
        d2 = np.full_like(f, np.nan)
        d2[1:-1] = 2.0 * (slope[1:] - slope[:-1]) / (h[1:] + h[:-1])[:, None]
        if first and c >= 4:
            d2[0] = 2.0 * d2[1] - d2[2]
        if last and c >= 4:
            d2[-1] = 2.0 * d2[-2] - d2[-3]
        a = np.abs(d2)
    curv = a[np.clip(k - 1, 0, c - 1)]
    for d in (
        0,
        1,
        2,
    ):  # the largest of the 4 second differences around the interval (NaN propagates: no bound)
        curv = np.maximum(curv, a[np.clip(k + d, 0, c - 1)])
    fa, fb = f[k], f[k + 1]
    both_inf = np.isposinf(fa) & np.isposinf(fb)
    with np.errstate(invalid="ignore", over="ignore"):
        lower = np.minimum(fa, fb) - safety * curv * (h[k] ** 2)[:, None] / 8.0
    lower = np.where(both_inf, np.inf, np.where(np.isfinite(lower), lower, -np.inf))
    one_end = (np.isfinite(fa) | np.isfinite(fb)) & ~(np.isfinite(fa) & np.isfinite(fb))
    return lower, one_end.any(axis=1)


#: Margin columns of each reported minimum, in the order of the check's ``best`` table:
#: closure, drive limit (lower and upper), crank-rod singularity, platform.
GROUPS = {"closure": (0,), "limit": (1, 2), "singularity": (3,), "platform": (4,)}


def refined_segments(
    grid: DenseGrid,
    margins_at,
    best: dict,
    finite_at=None,
    step: int = COARSE_STEPS,
    safety: float = SAFETY,
    chunk: int = COARSE_CHUNK,
    unresolved_at=None,
) -> list[tuple[float, float]]:
    """The stretches of s ``[a, b]`` (coarse samples) the adaptive check samples densely.

    A coarse interval is sampled densely where a column's lower bound
    (:func:`interval_bounds`) is <= 0 (it may be violated between the samples;
    a violated or non-finite sample at an end always is), where a leg does
    not close near it, and where the bound of a condition's columns lies
    below the smallest coarse margin of that condition (less
    :data:`MIN_TOLERANCE`) or the interval touches the sample of that
    smallest margin (the reported minima are then those of the dense grid).

    Parameters
    ----------
    grid : DenseGrid
    margins_at : callable
        ``margins_at(s)`` returns the check's margins (fields ``m``, shape
        (len(s), 6, 5), and ``status``, (len(s), 6)) and records the smallest
        ones in ``best``.
    best : dict
        ``{name: (value, s, leg)}`` for the names of :data:`GROUPS`, updated
        by ``margins_at``.
    finite_at : callable, optional
        ``finite_at(s)``: bool (len(s),), the path's pose at s is finite.
        Given, it is asked on the whole dense grid (in chunks), and every
        coarse interval with a non-finite pose is sampled densely (a hole of
        the path at one grid point, which no margin's neighbours show).
    step : int
        Dense steps per coarse step.
    safety : float
        Factor on the estimated second derivative (>= 4).
    chunk : int
        Coarse intervals per margin evaluation (about; the last chunk takes
        a remainder of one).
    unresolved_at : callable, optional
        ``unresolved_at(cs)``: bool (len(cs) - 1,), the pose is not resolved
        by the coarse samples ``cs`` on that interval
        (:func:`unresolved_intervals`); those are sampled densely.

    Returns
    -------
    list of (float, float)
        Increasing, disjoint stretches, each from one coarse sample to a later one.
    """
    cs = grid.coarse(step)
    q = len(cs) - 1
    if q < MIN_INTERVALS or len(cs) > (grid.n + grid.inner.size) / 4:  # the coarse grid would save little
        return [(grid.s0, grid.s1)]
    lower = np.empty((q, len(GROUPS)))
    hard = np.empty(q, dtype=bool)
    a = 0
    while a < q:
        b = min(a + chunk, q)
        if (
            q - b < 2
        ):  # a chunk ending one interval short of the last has no second sample of context after it
            b = q
        j0, j1 = max(0, a - 2), min(len(cs), b + 3)
        margins = margins_at(cs[j0:j1])
        bound, hard[a:b] = interval_bounds(cs[j0:j1], margins.m, margins.status, a == 0, b == q, safety)
        for g, cols in enumerate(GROUPS.values()):
            lower[a:b, g] = bound[:, :, list(cols)].min(axis=(1, 2))
        a = b
    if unresolved_at is not None:
        hard |= unresolved_at(cs)
    if finite_at is not None:
        for chunk in grid.chunks(grid.s0, grid.s1, COARSE_CHUNK * step):
            holes = chunk[~finite_at(chunk)]
            hard[np.clip(np.searchsorted(cs, holes, side="right") - 1, 0, q - 1)] = True
    smallest = np.array([best[name][0] for name in GROUPS])
    smallest = np.where(np.isfinite(smallest), smallest - MIN_TOLERANCE, -np.inf)
    refine = hard | (lower <= 0).any(axis=1) | (lower < smallest).any(axis=1)
    for name in GROUPS:
        value, s_best = best[name][0], best[name][1]
        if math.isfinite(value):
            k = int(np.searchsorted(cs, s_best))
            refine[max(k - 1, 0) : k + 1] = True
    cuts = np.flatnonzero(np.diff(np.concatenate([[False], refine, [False]]).astype(np.int8)))
    return [(float(cs[a]), float(cs[b])) for a, b in zip(cuts[::2], cuts[1::2])]


@dataclass(eq=False)
class Run:
    """A run of violated samples of one (leg, condition) column, grown while sampling."""

    column: int  # 5 * leg + condition index (the margin's column in m.reshape(n, 30))
    start: tuple[float, float] | None  # (last good s, first violated s); None: from s_start
    end: tuple[float, float] | None  # (last violated s, first good s); None: to s_end
    worst: float  # smallest (most negative) margin
    worst_s: float


class RunTracker:
    """The runs of violated samples per column, fed with increasing chunks of samples."""

    def __init__(self):
        self.runs: list[Run] = []
        self.open: dict[int, Run] = {}
        self.prev_s: float | None = None
        self.prev_v: np.ndarray | None = None

    def feed(self, sc: np.ndarray, m: np.ndarray, v: np.ndarray) -> None:
        """The next samples ``sc`` (after every one fed so far), their margins and violated masks (n, 6,
        5)."""
        mf, vf = m.reshape(len(sc), -1), v.reshape(len(sc), -1)
        prev_s, prev_v = self.prev_s, self.prev_v
        offset = 0 if prev_v is None else 1
        ext_s = sc if prev_v is None else np.concatenate([[prev_s], sc])
        ext_v = vf if prev_v is None else np.vstack([prev_v[None, :], vf])
        for col in np.flatnonzero(ext_v.any(axis=0)):
            col_v = ext_v[:, col]
            cuts = np.flatnonzero(col_v[1:] != col_v[:-1]) + 1
            for a, e in zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [len(col_v)]])):
                if not col_v[a]:
                    continue
                first = max(int(a), offset) - offset
                seg = mf[first : e - offset, col]
                if a == 0 and col in self.open:
                    run = self.open.pop(col)
                else:
                    run = Run(
                        int(col),
                        None if a == 0 else (float(ext_s[a - 1]), float(ext_s[a])),
                        None,
                        math.inf,
                        float(ext_s[a]),
                    )
                if seg.size:
                    j = int(np.argmin(seg))
                    if seg[j] < run.worst:
                        run.worst, run.worst_s = float(seg[j]), float(sc[first + j])
                if e == len(col_v):
                    self.open[int(col)] = run
                else:
                    run.end = (float(ext_s[e - 1]), float(ext_s[e]))
                    self.runs.append(run)
        self.prev_s, self.prev_v = float(sc[-1]), vf[-1].copy()

    def finish(self) -> list[Run]:
        """Every run, those still open at the end last."""
        return self.runs + list(self.open.values())
