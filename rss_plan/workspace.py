"""The operating area zone (paper section III.B): where the platform centre can go.

A grid point O_k is in the zone when all six legs close (paper condition C1)
with their drive angles inside the drive limits (C2), at one fixed
orientation: the classification of :func:`rss_plan.kinematics.ik`, point for
point (``CONVENTIONS.md``, "Inverse kinematics").

Two methods give the same mask:

- ``"sweep"`` evaluates every leg at every grid point (stopping at the first
  leg that fails).
- ``"fast"`` (the default) works per (x, y) column. Along a column only
  ``b = d_z`` changes, so every height where a leg's status can change is a
  root of a quadratic known in closed form: ``|k| = rho`` (C1, a quadratic in
  ``b^2``), ``b = 0``, and ``|B - C(phi)| = l2`` for each drive limit ``phi``
  (C2: the crank tip at a limit is a fixed point, the rod end meets it on a
  sphere). Roots where clearly the other assembly branch is at the limit are
  dropped, and near-tangent cases add the quadratic's vertex. Grid points
  within a guard distance (5e-5 of the platform's size, 0.012 mm for the
  paper's) of such a breakpoint are evaluated one by one. Between two
  breakpoints the leg's status is constant and its margins are smallest at
  the ends of the run, so the run's first and last grid points are evaluated;
  when they agree the run is filled, when they do not (the structure does not
  hold) every point of the run is evaluated (counted in ``fallback_runs``).
  Legs are taken in turn, only where the legs before them are still feasible,
  those that cut the previous column first.

Each evaluation uses the IK kernel's own single-leg pieces (``_kernels``:
``closure_k``, ``branch_yx`` and the status codes, the same arithmetic
operation for operation), at grid points ``lo + i * step``, so it gives the
kernel's status bit for bit; where the drive range is exactly
[-pi/2, pi/2], the final ``atan2`` is skipped when the sign of its second
argument already decides the comparison (|t| at least 1e-9 rad from pi/2).
The tests compare both methods with :func:`ik` on whole grids, sub-blocks of
the paper's grid, points within 1e-10 mm of the boundary and several
orientations and platforms.

The refined bounds start from the breakpoints between the last feasible and
the first infeasible grid point, each verified by a feasible point 5e-7 mm
inside and an infeasible one 5e-7 mm outside, and bisect the bracket when
none verifies (counted in ``bisections``).
"""

from __future__ import annotations

import enum
import logging
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
from scipy.spatial.transform import Rotation

from . import _kernels as _k
from .geometry import Platform
from .poses import pose_batch

__all__ = [
    "Binding",
    "WorkspaceStatus",
    "WorkspaceResult",
    "workspace",
    "workspace_from_problem",
    "grid_axis",
]

log = logging.getLogger(__name__)

#: Width of the bracket the refined bounds are verified in [mm].
REFINE_TOLERANCE = 1e-6
#: Largest grid the mask may have [points] (one byte each).
MAX_POINTS = 4 * 10**9

_METHODS = ("fast", "sweep")


class Binding(enum.IntEnum):
    """What ends the zone at a bound point (codes 1-4 are those of :class:`~rss_plan.kinematics.LegStatus`)."""

    NONE = 0  # the column holds no feasible point
    ROD_TOO_SHORT = 1  # C1: the rod cannot reach the platform joint
    ROD_TOO_LONG = 2  # C1: the platform joint is too near the drive
    BELOW_LIMIT = 3  # C2: the drive would pass its lower limit
    ABOVE_LIMIT = 4  # C2: the drive would pass its upper limit
    GRID_EDGE = 5  # the zone reaches the end of the grid's z range

    @property
    def reason(self) -> str:
        """A short human-readable reason."""
        return _BINDING_REASONS[self]


_BINDING_REASONS = {
    Binding.NONE: "no feasible point in the column",
    Binding.ROD_TOO_SHORT: "rod too short to close (C1)",
    Binding.ROD_TOO_LONG: "rod too long to close (C1)",
    Binding.BELOW_LIMIT: "lower drive limit (C2)",
    Binding.ABOVE_LIMIT: "upper drive limit (C2)",
    Binding.GRID_EDGE: "end of the grid's z range",
}


class WorkspaceStatus(enum.Enum):
    """Whether the grid holds any feasible point."""

    FOUND = "found"
    EMPTY = "empty"


# ---------------------------------------------------------------------------
# kernels: the arithmetic of kinematics._ik_loop (the _kernels pieces), one leg at a time
# ---------------------------------------------------------------------------
# Per-column, per-leg constants (a row of `lc`): dx, dy, dx^2 + dy^2, a = d . u,
# the rotated joint's z (m6 bx + m7 by + m8 bz), A_z, sigma, l1, l2, theta_lo,
# theta_hi, ez (b = z + ez), u_x, u_y, sin and cos of theta_lo and theta_hi, and
# 1.0 where the drive range is exactly [-pi/2, pi/2]. Only columns 2-10 and 18
# enter the status.
_NC = 19
_HALF_PI = math.pi / 2


@numba.njit(cache=True)
def _rotation9(kind, o):
    """The rotation matrix of one pose, exactly as the IK kernel builds it."""
    m = np.empty(9)
    ok = _k.pose_matrix(kind, o, 0, m)
    return m, ok


@numba.njit(cache=True)
def _leg_constants(m, legs, lc):
    """The columns of lc that do not depend on the column."""
    for i in range(6):
        bx, by, bz = legs[i, 3], legs[i, 4], legs[i, 5]
        mbz = m[6] * bx + m[7] * by + m[8] * bz
        lc[i, 4] = mbz
        lc[i, 5] = legs[i, 2]
        lc[i, 6] = legs[i, 9]
        lc[i, 7] = legs[i, 10]
        lc[i, 8] = legs[i, 11]
        lc[i, 9] = legs[i, 12]
        lc[i, 10] = legs[i, 13]
        lc[i, 11] = mbz - legs[i, 2]
        lc[i, 12] = legs[i, 6]
        lc[i, 13] = legs[i, 7]
        lc[i, 14] = math.sin(legs[i, 12])
        lc[i, 15] = math.cos(legs[i, 12])
        lc[i, 16] = math.sin(legs[i, 13])
        lc[i, 17] = math.cos(legs[i, 13])
        lc[i, 18] = 1.0 if legs[i, 12] == -_HALF_PI and legs[i, 13] == _HALF_PI else 0.0


@numba.njit(cache=True)
def _column_constants(m, legs, px, py, lc):
    """The columns of lc that depend on the column (x, y) = (px, py)."""
    for i in range(6):
        # the kernel's d = R B~ + O - A (its z at pz = 0 is not used: see _leg_status)
        dx, dy, _ = _k.leg_vector(m, legs, i, px, py, 0.0)
        lc[i, 0] = dx
        lc[i, 1] = dy
        lc[i, 2] = dx * dx + dy * dy
        lc[i, 3] = dx * legs[i, 6] + dy * legs[i, 7]


@numba.njit(cache=True)
def _leg_status(lc, i, pz):
    """LegStatus code of leg i at height pz: bit for bit the IK kernel's."""
    dz = lc[i, 4] + pz - lc[i, 5]
    dd = lc[i, 2] + dz * dz  # the kernel's dx*dx + dy*dy + dz*dz, same order
    # Not _kernels.leg_ik: dx, dy and the column sums are cached per column, and
    # the atan2 below is skipped where the comparison is already known (speed).
    k = _k.closure_k(dd, lc[i, 7], lc[i, 8])
    a = lc[i, 3]
    b = dz
    rho2 = a * a + b * b
    q2 = rho2 - k * k
    if q2 < 0.0:
        return _k.open_status(k)
    y, x = _k.branch_yx(a, b, k, lc[i, 6], math.sqrt(q2))
    if lc[i, 18] != 0.0:
        # drive range exactly [-pi/2, pi/2] (as floats): where x is clearly nonzero the
        # kernel's t = atan2(y, x) is at least 1e-9 rad inside or outside it, so its
        # comparisons are known without computing t; near x = 0, compute it
        if x > 1e-9 * abs(y):
            return _k.OK
        if x < -1e-9 * abs(y) and y != 0.0:
            return _k.ABOVE_LIMIT if y > 0.0 else _k.BELOW_LIMIT
    return _k.limit_status(math.atan2(y, x), lc[i, 9], lc[i, 10])


@numba.njit(cache=True)
def _first_failing(lc, pz):
    """(leg, status) of the first leg that fails at height pz, or (-1, 0)."""
    for i in range(6):
        s = _leg_status(lc, i, pz)
        if s != 0:
            return i, s
    return -1, 0


@numba.njit(cache=True)
def _add(bp, n, z, lo, hi):
    if z >= lo and z <= hi:
        bp[n] = z
        return n + 1
    return n


@numba.njit(cache=True)
def _breakpoints(lc, i, zlo, zhi, tau, bp):
    """Heights in [zlo, zhi] where leg i's status can change, sorted into bp; returns their count."""
    n = 0
    dx, dy, hxy, a = lc[i, 0], lc[i, 1], lc[i, 2], lc[i, 3]
    sigma, l1, l2, ez, ux, uy = lc[i, 6], lc[i, 7], lc[i, 8], lc[i, 11], lc[i, 12], lc[i, 13]
    # C1: rho^2 - k^2 = a^2 + W - (W + s)^2 / L with W = b^2, L = 4 l1^2, s = dx^2 + dy^2 + l1^2 - l2^2
    big = 4.0 * l1 * l1
    s = hxy + l1 * l1 - l2 * l2
    disc = big * (big - 4.0 * s + 4.0 * a * a)
    if disc >= 0.0:
        sq = math.sqrt(disc)
        for w in (0.5 * ((big - 2.0 * s) - sq), 0.5 * ((big - 2.0 * s) + sq)):
            if w >= 0.0:
                r = math.sqrt(w)
                n = _add(bp, n, r - ez, zlo, zhi)
                n = _add(bp, n, -r - ez, zlo, zhi)
    elif disc > -4.0 * big * tau:
        # no root, but max(rho^2 - k^2) = disc / 4L is near zero: its vertex W = L/2 - s
        w = 0.5 * big - s
        if w >= 0.0:
            r = math.sqrt(w)
            n = _add(bp, n, r - ez, zlo, zhi)
            n = _add(bp, n, -r - ez, zlo, zhi)
    # b = 0, where W = b^2 turns back: the only other place rho^2 - k^2 can have an
    # interior minimum on a run (it is concave in W)
    n = _add(bp, n, -ez, zlo, zhi)
    # C2: at a limit angle phi the crank tip is a fixed point C(phi); the leg is at phi
    # where |B - C(phi)| = l2, a quadratic in b with its vertex at b = l1 cos(phi).
    # (theta's wrap at +-pi changes feasibility only when a limit is +-pi: that sphere.)
    for j in range(2):
        sp, cp = lc[i, 14 + 2 * j], lc[i, 15 + 2 * j]
        ex = dx - l1 * sp * ux
        ey = dy - l1 * sp * uy
        e2 = l2 * l2 - ex * ex - ey * ey
        centre = l1 * cp - ez
        if e2 >= 0.0:
            r = math.sqrt(e2)
            for zr in (centre - r, centre + r):
                # at a root one branch is at phi; skip it when that is clearly the other
                # branch: sigma sin(atan2(a, b) - phi) = -sin(psi) < -1e-3, so the leg's
                # own angle stays at least 2e-3 rad from phi near there
                b = zr + ez
                other = sigma * (a * cp - b * sp)
                if other < 0.0 and other * other > 1e-6 * (a * a + b * b):
                    continue
                n = _add(bp, n, zr, zlo, zhi)
        if abs(e2) < tau:  # nearly tangent: the distance to C(phi) has a small minimum
            n = _add(bp, n, centre, zlo, zhi)
    for p in range(1, n):  # insertion sort, at most 14 values
        v = bp[p]
        q = p - 1
        while q >= 0 and bp[q] > v:
            bp[q + 1] = bp[q]
            q -= 1
        bp[q + 1] = v
    return n


@numba.njit(cache=True)
def _classify_column(lc, zs, step, guard, tau, order, cut, bps, nbs, cs, ce, ns, ne, pieces, counts):
    """Feasible index intervals of one column, in cs/ce; returns their count.

    Legs are taken in ``order``; the legs that cut the column are moved to its
    front for the next column (neighbouring columns are cut by the same legs).
    The breakpoints of each leg looked at are left in bps (6, 16), their counts
    in nbs. counts: [0] leg evaluations, [1] runs whose ends disagreed (so
    evaluated point by point). pieces is scratch of shape (40, 3).
    """
    nz = zs.shape[0]
    z0 = zs[0]
    nc = 1
    cs[0] = 0
    ce[0] = nz - 1
    size = nz
    cut[:] = False
    for oi in range(6):
        i = order[oi]
        bp = bps[i]
        # only breakpoints near the points still feasible matter (and, for the
        # refinement, those up to the next grid point outside them)
        zlo = zs[max(cs[0] - 1, 0)] - guard
        zhi = zs[min(ce[nc - 1] + 1, nz - 1)] + guard
        nb = _breakpoints(lc, i, zlo, zhi, tau, bp)
        nbs[i] = nb
        # pieces of the column: runs between breakpoints (pieces[:, 2] = 1) and the
        # guards around them (grid points within `guard` of a breakpoint, = 0)
        npc = 0
        pos = 0
        for j in range(nb + 1):
            if j < nb:
                glo = max(int(math.ceil((bp[j] - guard - z0) / step)), 0)
                ghi = min(int(math.floor((bp[j] + guard - z0) / step)), nz - 1)
            else:
                glo = nz
                ghi = nz - 1
            if glo - 1 >= pos:
                pieces[npc, 0], pieces[npc, 1], pieces[npc, 2] = pos, glo - 1, 1
                npc += 1
            gs = max(pos, glo)
            if ghi >= gs:
                pieces[npc, 0], pieces[npc, 1], pieces[npc, 2] = gs, ghi, 0
                npc += 1
            pos = max(pos, ghi + 1)
        # classify each piece within the intervals still feasible
        nn = 0
        c0 = 0
        for pc in range(npc):
            p, q, run = pieces[pc, 0], pieces[pc, 1], pieces[pc, 2]
            while c0 < nc and ce[c0] < p:
                c0 += 1
            for c in range(c0, nc):
                if cs[c] > q:
                    break
                lo = max(p, cs[c])
                hi = min(q, ce[c])
                if run == 1:
                    ok_lo = _leg_status(lc, i, zs[lo]) == 0
                    ok_hi = ok_lo
                    counts[0] += 1
                    if hi > lo:
                        ok_hi = _leg_status(lc, i, zs[hi]) == 0
                        counts[0] += 1
                    if ok_lo == ok_hi:
                        if ok_lo:
                            if nn > 0 and ne[nn - 1] == lo - 1:
                                ne[nn - 1] = hi
                            else:
                                ns[nn], ne[nn] = lo, hi
                                nn += 1
                        continue
                    counts[1] += 1  # the ends disagree: the structure does not hold here
                for k in range(lo, hi + 1):
                    counts[0] += 1
                    if _leg_status(lc, i, zs[k]) == 0:
                        if nn > 0 and ne[nn - 1] == k - 1:
                            ne[nn - 1] = k
                        else:
                            ns[nn], ne[nn] = k, k
                            nn += 1
        new_size = 0
        for c in range(nn):
            cs[c] = ns[c]
            ce[c] = ne[c]
            new_size += ne[c] - ns[c] + 1
        nc = nn
        cut[oi] = new_size < size
        size = new_size
        if nc == 0:
            break
    # stable partition: the legs that cut first
    q = 0
    for oi in range(6):
        if cut[oi]:
            leg = order[oi]
            for r in range(oi, q, -1):
                order[r] = order[r - 1]
                cut[r] = cut[r - 1]
            order[q] = leg
            cut[q] = True
            q += 1
    return nc


@numba.njit(cache=True)
def _feasible(lc, z):
    leg, _ = _first_failing(lc, z)
    return leg < 0


@numba.njit(cache=True)
def _gather(bps, nbs, lo, hi, out, out_leg):
    """The breakpoints of all legs within [lo, hi], sorted into out (their legs in out_leg); returns their count."""
    n = 0
    for i in range(6):
        for j in range(nbs[i]):
            v = bps[i, j]
            if v >= lo and v <= hi:
                q = n - 1
                while q >= 0 and out[q] > v:
                    out[q + 1] = out[q]
                    out_leg[q + 1] = out_leg[q]
                    q -= 1
                out[q + 1] = v
                out_leg[q + 1] = i
                n += 1
    return n


@numba.njit(cache=True)
def _refine_one(lc, z_in, z_out, cand, cand_leg, nc, delta):
    """The zone's boundary between a feasible z_in and an infeasible z_out, to within delta.

    The breakpoints between them are tried first, the one nearest z_out first,
    each verified by a feasible point delta inside it and an infeasible one
    delta outside; when none verifies, the bracket is bisected to 2 delta.
    Returns (z, leg, status, bisected): the leg failing just outside (the
    breakpoint's own leg when it fails there, else the first that does).
    """
    up = 1.0 if z_out > z_in else -1.0
    lo_z, hi_z = min(z_in, z_out), max(z_in, z_out)
    for j in range(nc):
        jj = nc - 1 - j if up > 0 else j
        c = cand[jj]
        if c < lo_z or c > hi_z:
            continue
        if _feasible(lc, c - up * delta):
            st = _leg_status(lc, cand_leg[jj], c + up * delta)
            if st != 0:
                return c, cand_leg[jj], st, False
            leg, st = _first_failing(lc, c + up * delta)
            if leg >= 0:
                return c, leg, st, False
    inside, outside = z_in, z_out
    while abs(outside - inside) > 2.0 * delta:
        mid = 0.5 * (inside + outside)
        if _feasible(lc, mid):
            inside = mid
        else:
            outside = mid
    leg, st = _first_failing(lc, outside)
    return 0.5 * (inside + outside), leg, st, True


@numba.njit(cache=True)
def _refine_column(lc, zs, kb, kt, bps, nbs, delta, cand, cand_leg, zr, bind, ix, iy):
    """Refined bounds and bindings of one column; returns the number of bisections."""
    nz = zs.shape[0]
    bisections = 0
    if kt == nz - 1:
        zr[ix, iy, 1] = zs[kt]
        bind[ix, iy, 2] = 0
        bind[ix, iy, 3] = 5
    else:
        n = _gather(bps, nbs, zs[kt], zs[kt + 1], cand, cand_leg)
        z, leg, st, bis = _refine_one(lc, zs[kt], zs[kt + 1], cand, cand_leg, n, delta)
        zr[ix, iy, 1] = z
        bind[ix, iy, 2] = leg + 1
        bind[ix, iy, 3] = st
        bisections += bis
    if kb == 0:
        zr[ix, iy, 0] = zs[0]
        bind[ix, iy, 0] = 0
        bind[ix, iy, 1] = 5
    else:
        n = _gather(bps, nbs, zs[kb - 1], zs[kb], cand, cand_leg)
        z, leg, st, bis = _refine_one(lc, zs[kb], zs[kb - 1], cand, cand_leg, n, delta)
        zr[ix, iy, 0] = z
        bind[ix, iy, 0] = leg + 1
        bind[ix, iy, 1] = st
        bisections += bis
    return bisections


@numba.njit(cache=True, parallel=True)
def _zone_fast(xs, ys, zs, step, m, legs, guard, tau, delta, refine, ix0, ix1, mask, lowest, highest, zr, bind, stats):
    ny, nz = ys.shape[0], zs.shape[0]
    for ix in numba.prange(ix0, ix1):
        lc = np.empty((6, _NC))
        _leg_constants(m, legs, lc)
        bps = np.empty((6, 16))
        nbs = np.zeros(6, dtype=np.int64)
        cand = np.empty(96)
        cand_leg = np.empty(96, dtype=np.int64)
        bisections = 0
        cs = np.empty(nz + 1, dtype=np.int64)
        ce = np.empty(nz + 1, dtype=np.int64)
        ns = np.empty(nz + 1, dtype=np.int64)
        ne = np.empty(nz + 1, dtype=np.int64)
        counts = np.zeros(2, dtype=np.int64)
        order = np.arange(6)
        cut = np.zeros(6, dtype=np.bool_)
        pieces = np.empty((40, 3), dtype=np.int64)
        holes = 0
        for iy in range(ny):
            _column_constants(m, legs, xs[ix], ys[iy], lc)
            nbs[:] = 0
            nc = _classify_column(lc, zs, step, guard, tau, order, cut, bps, nbs, cs, ce, ns, ne, pieces, counts)
            if nc == 0:
                lowest[ix, iy] = -1
                highest[ix, iy] = -1
                continue
            for c in range(nc):
                for k in range(cs[c], ce[c] + 1):
                    mask[ix, iy, k] = True
            lowest[ix, iy] = cs[0]
            highest[ix, iy] = ce[nc - 1]
            if nc > 1:
                holes += 1
            if refine:
                bisections += _refine_column(lc, zs, cs[0], ce[nc - 1], bps, nbs, delta, cand, cand_leg, zr, bind, ix, iy)
        stats[ix, 0] = counts[0]
        stats[ix, 1] = counts[1]
        stats[ix, 2] = holes
        stats[ix, 3] = bisections


@numba.njit(cache=True, parallel=True)
def _zone_sweep(xs, ys, zs, m, legs, guard, tau, delta, refine, ix0, ix1, mask, lowest, highest, zr, bind, stats):
    ny, nz = ys.shape[0], zs.shape[0]
    for ix in numba.prange(ix0, ix1):
        lc = np.empty((6, _NC))
        _leg_constants(m, legs, lc)
        bps = np.empty((6, 16))
        nbs = np.zeros(6, dtype=np.int64)
        cand = np.empty(96)
        cand_leg = np.empty(96, dtype=np.int64)
        bisections = 0
        evaluations = 0
        holes = 0
        for iy in range(ny):
            _column_constants(m, legs, xs[ix], ys[iy], lc)
            lo, hi, runs, prev = -1, -1, 0, False
            for k in range(nz):
                ok = True
                for i in range(6):
                    evaluations += 1
                    if _leg_status(lc, i, zs[k]) != 0:
                        ok = False
                        break
                mask[ix, iy, k] = ok
                if ok:
                    if lo < 0:
                        lo = k
                    hi = k
                    if not prev:
                        runs += 1
                prev = ok
            lowest[ix, iy] = lo
            highest[ix, iy] = hi
            if runs > 1:
                holes += 1
            if refine and lo >= 0:
                for i in range(6):
                    nbs[i] = _breakpoints(lc, i, zs[0] - guard, zs[nz - 1] + guard, tau, bps[i])
                bisections += _refine_column(lc, zs, lo, hi, bps, nbs, delta, cand, cand_leg, zr, bind, ix, iy)
        stats[ix, 0] = evaluations
        stats[ix, 1] = 0
        stats[ix, 2] = holes
        stats[ix, 3] = bisections


# ---------------------------------------------------------------------------
# the result
# ---------------------------------------------------------------------------
def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class WorkspaceResult:
    """The operating area zone on a grid, with its bound surfaces.

    Attributes
    ----------
    x, y, z : ndarray, shape (nx,), (ny,), (nz,)
        Grid axes [mm]: ``lo + i * step``.
    step : float
        Grid step [mm].
    rotation : ndarray, shape (3, 3)
        The fixed orientation of the platform.
    mask : ndarray of bool, shape (nx, ny, nz)
        Feasible grid points, x-major: ``mask[i, j, k]`` is the point
        ``(x[i], y[j], z[k])``.
    count : int
        Number of feasible grid points.
    z_min_grid, z_max_grid : ndarray, shape (nx, ny)
        Lowest and highest feasible grid height per column [mm]; NaN where the
        column holds no feasible point.
    z_min, z_max : ndarray, shape (nx, ny)
        The same bounds refined to the zone's boundary within ``REFINE_TOLERANCE``
        (1e-6 mm) by bisection between the last feasible and the first
        infeasible grid point; the grid's end where the zone reaches it; NaN
        where the column is empty (everywhere when ``refined`` is False).
    lower_leg, upper_leg : ndarray of int8, shape (nx, ny)
        Leg (1-6) that ends the zone just below ``z_min`` / above ``z_max``
        (the first one, when several do); 0 where none does.
    lower_binding, upper_binding : ndarray of int8, shape (nx, ny)
        :class:`Binding` codes: which condition (C1 rod too short or too long,
        C2 lower or upper drive limit) ends the zone there, ``GRID_EDGE`` or
        ``NONE``.
    seconds : float
        Wall time of the computation [s].
    method : str
        ``"fast"`` or ``"sweep"``.
    refined : bool
        Whether ``z_min``, ``z_max`` and the bindings were computed.
    evaluations : int
        Single-leg IK evaluations of the classification (not counting the
        refinement's); 6 per grid point would be the full sweep.
    fallback_runs : int
        Runs between breakpoints whose ends disagreed and that were therefore
        evaluated point by point (0 for the sweep).
    multi_interval_columns : int
        Columns whose feasible heights are not one interval.
    bisections : int
        Refined bounds found by plain bisection because no breakpoint between
        the two grid points verified.
    platform_name : str
        The platform's name.
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    step: float
    rotation: np.ndarray
    mask: np.ndarray
    count: int
    z_min_grid: np.ndarray
    z_max_grid: np.ndarray
    z_min: np.ndarray
    z_max: np.ndarray
    lower_leg: np.ndarray
    upper_leg: np.ndarray
    lower_binding: np.ndarray
    upper_binding: np.ndarray
    seconds: float = 0.0
    method: str = "fast"
    refined: bool = True
    evaluations: int = 0
    fallback_runs: int = 0
    multi_interval_columns: int = 0
    bisections: int = 0
    platform_name: str = field(default="custom")

    def __post_init__(self) -> None:
        for name in ("x", "y", "z", "rotation", "mask", "z_min_grid", "z_max_grid", "z_min", "z_max",
                     "lower_leg", "upper_leg", "lower_binding", "upper_binding"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The grid axes ``(x, y, z)`` [mm]."""
        return self.x, self.y, self.z

    @property
    def shape(self) -> tuple[int, int, int]:
        """Grid shape (nx, ny, nz)."""
        return self.mask.shape

    @property
    def total_points(self) -> int:
        """Number of grid points."""
        return int(self.mask.size)

    @property
    def fraction(self) -> float:
        """Feasible share of the grid, in [0, 1]."""
        return self.count / self.total_points

    @property
    def volume(self) -> float:
        """``count * step^3`` [mm^3]: the paper's estimate of the zone's volume."""
        return self.count * self.step**3

    @property
    def status(self) -> WorkspaceStatus:
        """FOUND when any grid point is feasible."""
        return WorkspaceStatus.FOUND if self.count else WorkspaceStatus.EMPTY

    @property
    def message(self) -> str:
        """One line on what was found."""
        if not self.count:
            return f"no feasible point on the {self.total_points:,}-point grid"
        return (f"{self.count:,} of {self.total_points:,} grid points feasible ({100 * self.fraction:.2f} %), "
                f"volume {self.volume:.6g} mm^3")

    @property
    def orientation(self) -> np.ndarray:
        """The fixed orientation as roll, pitch, yaw [rad], shape (3,)."""
        return Rotation.from_matrix(self.rotation).as_euler("xyz")

    def z_index(self, z: float) -> int:
        """Index of the grid height nearest ``z`` [mm].

        Raises
        ------
        ValueError
            ``z`` outside the grid's z range by more than half a step.
        """
        z = float(z)
        if not (self.z[0] - 0.5 * self.step <= z <= self.z[-1] + 0.5 * self.step):
            raise ValueError(f"z = {z} mm is outside the grid's z range [{self.z[0]}, {self.z[-1]}] mm")
        return int(np.clip(np.rint((z - self.z[0]) / self.step), 0, len(self.z) - 1))

    def binding_counts(self) -> dict:
        """Columns per binding condition, for the upper and the lower bound.

        Returns
        -------
        dict
            ``{"upper": {name: count}, "lower": {name: count}}`` over the
            columns that hold a feasible point (names of :class:`Binding`, lower case).
        """
        found = np.isfinite(self.z_max_grid)
        out = {}
        for side, codes in (("upper", self.upper_binding), ("lower", self.lower_binding)):
            values, counts = np.unique(codes[found], return_counts=True)
            out[side] = {Binding(int(v)).name.lower(): int(c) for v, c in zip(values, counts, strict=True)}
        return out

    def summary(self) -> dict:
        """Plain numbers for JSON: counts, volume, ranges, timing."""
        def span(a):
            return [float(np.nanmin(a)), float(np.nanmax(a))] if np.isfinite(a).any() else [None, None]

        return {
            "status": self.status.value,
            "feasible_points": self.count,
            "total_points": self.total_points,
            "fraction": self.fraction,
            "volume_mm3": self.volume,
            "shape": list(self.shape),
            "step_mm": self.step,
            "x_mm": [float(self.x[0]), float(self.x[-1])],
            "y_mm": [float(self.y[0]), float(self.y[-1])],
            "z_mm": [float(self.z[0]), float(self.z[-1])],
            "orientation_rpy": self.orientation.tolist(),
            "z_max_grid_range_mm": span(self.z_max_grid),
            "z_min_grid_range_mm": span(self.z_min_grid),
            "z_max_range_mm": span(self.z_max),
            "z_min_range_mm": span(self.z_min),
            "method": self.method,
            "refined": self.refined,
            "evaluations": self.evaluations,
            "fallback_runs": self.fallback_runs,
            "multi_interval_columns": self.multi_interval_columns,
            "bisections": self.bisections,
            "binding_columns": self.binding_counts() if self.refined else None,
            "seconds": self.seconds,
        }

    _ARRAYS = ("x", "y", "z", "rotation", "mask", "z_min_grid", "z_max_grid", "z_min", "z_max",
               "lower_leg", "upper_leg", "lower_binding", "upper_binding")

    def save(self, path: str | Path) -> Path:
        """Write the result as ``.npz`` with named arrays.

        Arrays: ``x, y, z, rotation, mask, z_min_grid, z_max_grid, z_min, z_max,
        lower_leg, upper_leg, lower_binding, upper_binding`` as above, plus
        ``orientation_rpy`` [rad], ``step`` [mm], ``count``, ``volume_mm3``,
        ``seconds``, ``method``, ``refined``.

        Parameters
        ----------
        path : str or Path
            Target file (``.npz`` is added by numpy when missing).

        Returns
        -------
        Path
            The file written.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {name: getattr(self, name) for name in self._ARRAYS}
        np.savez_compressed(
            path,
            **arrays,
            orientation_rpy=self.orientation,
            step=np.float64(self.step),
            count=np.int64(self.count),
            volume_mm3=np.float64(self.volume),
            seconds=np.float64(self.seconds),
            method=np.str_(self.method),
            refined=np.bool_(self.refined),
            evaluations=np.int64(self.evaluations),
            fallback_runs=np.int64(self.fallback_runs),
            multi_interval_columns=np.int64(self.multi_interval_columns),
            bisections=np.int64(self.bisections),
            platform_name=np.str_(self.platform_name),
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> WorkspaceResult:
        """Read a result written by :meth:`save`.

        Raises
        ------
        ValueError
            A file without the arrays :meth:`save` writes.
        """
        with np.load(path, allow_pickle=False) as data:
            missing = [n for n in (*cls._ARRAYS, "step", "count") if n not in data]
            if missing:
                raise ValueError(f"{path}: not a workspace result, missing arrays {missing}")
            arrays = {name: data[name] for name in cls._ARRAYS}
            return cls(
                **arrays,
                step=float(data["step"]),
                count=int(data["count"]),
                seconds=float(data["seconds"]),
                method=str(data["method"]),
                refined=bool(data["refined"]),
                evaluations=int(data["evaluations"]),
                fallback_runs=int(data["fallback_runs"]),
                multi_interval_columns=int(data["multi_interval_columns"]),
                bisections=int(data["bisections"]),
                platform_name=str(data["platform_name"]),
            )


# ---------------------------------------------------------------------------
# the entry points
# ---------------------------------------------------------------------------
def grid_axis(lo: float, hi: float, step: float, name: str = "axis") -> np.ndarray:
    """Grid points ``lo + i * step`` from lo to hi, ends included.

    ``n = floor((hi - lo) / step) + 1`` points (with 1e-9 of slack, so
    ``hi`` is the last point whenever ``(hi - lo) / step`` is an integer up to
    rounding).

    Parameters
    ----------
    lo, hi : float
        Range [mm], ``lo <= hi``.
    step : float
        Positive step [mm].
    name : str
        Axis name for messages.

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    ValueError
        A non-finite bound or step, ``lo > hi``, or a step that is not positive.

    Examples
    --------
    >>> grid_axis(-130.0, 130.0, 0.5).shape
    (521,)
    """
    try:
        lo, hi, step = float(lo), float(hi), float(step)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected numbers for the range and step, got {lo!r}, {hi!r}, {step!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"{name} range must be finite, got [{lo}, {hi}]")
    if lo > hi:
        raise ValueError(f"{name} range: lower {lo} > upper {hi}")
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"grid step must be a positive number of mm, got {step}")
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    return lo + np.arange(n) * step


def _pair(value, name: str) -> tuple[float, float]:
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a range (lo, hi) in mm, got {value!r}") from None
    return lo, hi


def _orientation(orientation) -> tuple[np.ndarray, bool]:
    batch = pose_batch(np.zeros(3), orientation)
    if batch.shape != ():
        raise ValueError(f"expected one fixed orientation, got a batch of shape {batch.shape}")
    if not np.isfinite(batch.orientation).all():
        raise ValueError(f"orientation must be finite, got {np.asarray(batch.orientation).ravel().tolist()}")
    m, ok = _rotation9(batch.kind, batch.orientation)
    if not ok:
        raise ValueError("orientation: a zero quaternion is not a rotation")
    return m, bool(ok)


def _characteristic_length(platform: Platform) -> float:
    return float(max(
        np.max(platform.crank_lengths + platform.rod_lengths),
        np.max(np.linalg.norm(platform.base_joints, axis=1)),
        np.max(np.linalg.norm(platform.platform_joints, axis=1)),
    ))


def workspace(
    platform: Platform,
    x=(-130.0, 130.0),
    y=(-130.0, 130.0),
    z=(210.0, 290.0),
    step: float = 0.5,
    orientation=None,
    progress: bool = False,
    *,
    method: str = "fast",
    refine: bool = True,
) -> WorkspaceResult:
    """The operating area zone on a grid (paper section III.B), exactly as :func:`ik` classifies it.

    Parameters
    ----------
    platform : Platform
    x, y, z : (float, float)
        Ranges of the platform centre O [mm], ends included; the defaults
        are the paper's.
    step : float
        Grid step [mm] (paper: 0.5).
    orientation : None, array_like or Rotation
        One fixed orientation: roll-pitch-yaw (3,) [rad], quaternion (4,),
        matrix (3, 3) or a Rotation, as for :func:`ik`. Default zero.
    progress : bool
        Show a progress bar on stderr (it appears only after a second).
    method : {"fast", "sweep"}
        ``"fast"``: per-column breakpoints with exact evaluation where the
        status can change (see the module docstring); ``"sweep"``: every grid
        point. Both give the same mask.
    refine : bool
        Also compute the refined bounds ``z_min``, ``z_max`` and their binding
        legs and conditions.

    Returns
    -------
    WorkspaceResult

    Raises
    ------
    TypeError
        ``platform`` is not a :class:`Platform`.
    ValueError
        A range that is not (lo, hi) with finite lo <= hi, a step that is not
        positive, a grid above ``MAX_POINTS`` points, an orientation that is
        not one finite rotation, or an unknown method.

    Examples
    --------
    >>> r = workspace(Platform.paper(), x=(-10, 10), y=(-10, 10), z=(240, 260), step=5.0)
    >>> r.shape, r.count, r.volume
    ((5, 5, 5), 125, 15625.0)
    """
    if not isinstance(platform, Platform):
        raise TypeError(f"expected a Platform, got {type(platform).__name__}")
    if method not in _METHODS:
        raise ValueError(f"unknown workspace method {method!r}; expected one of {list(_METHODS)}")
    xs = grid_axis(*_pair(x, "x"), step, "x")
    ys = grid_axis(*_pair(y, "y"), step, "y")
    zs = grid_axis(*_pair(z, "z"), step, "z")
    nx, ny, nz = len(xs), len(ys), len(zs)
    total = nx * ny * nz
    if total > MAX_POINTS:
        raise ValueError(f"a grid of {total:,} points is too large (at most {MAX_POINTS:,}); use a larger step or smaller ranges")
    m, _ = _orientation(orientation)
    legs = np.ascontiguousarray(platform.legs)
    guard = 5e-5 * _characteristic_length(platform)
    tau = guard * guard
    delta = 0.5 * REFINE_TOLERANCE
    step = float(step)

    t0 = time.perf_counter()
    mask = np.zeros((nx, ny, nz), dtype=np.bool_)
    lowest = np.empty((nx, ny), dtype=np.int64)
    highest = np.empty((nx, ny), dtype=np.int64)
    zr = np.full((nx, ny, 2), np.nan)
    bind = np.zeros((nx, ny, 4), dtype=np.int8)
    stats = np.zeros((nx, 4), dtype=np.int64)
    chunk = nx if not progress else max(4 * numba.get_num_threads(), -(-nx // 40))
    from tqdm import tqdm

    with tqdm(total=nx, unit=" x-slices", desc="workspace", file=sys.stderr, delay=1.0, disable=not progress, leave=False) as bar:
        for ix0 in range(0, nx, chunk):
            ix1 = min(nx, ix0 + chunk)
            if method == "fast":
                _zone_fast(xs, ys, zs, step, m, legs, guard, tau, delta, refine, ix0, ix1, mask, lowest, highest, zr, bind, stats)
            else:
                _zone_sweep(xs, ys, zs, m, legs, guard, tau, delta, refine, ix0, ix1, mask, lowest, highest, zr, bind, stats)
            bar.update(ix1 - ix0)
    count = int(np.count_nonzero(mask))
    empty = lowest < 0
    z_min_grid = np.where(empty, np.nan, zs[np.maximum(lowest, 0)])
    z_max_grid = np.where(empty, np.nan, zs[np.maximum(highest, 0)])
    seconds = time.perf_counter() - t0
    totals = stats.sum(axis=0)
    result = WorkspaceResult(
        x=xs, y=ys, z=zs, step=step, rotation=m.reshape(3, 3), mask=mask, count=count,
        z_min_grid=z_min_grid, z_max_grid=z_max_grid, z_min=zr[:, :, 0], z_max=zr[:, :, 1],
        lower_leg=bind[:, :, 0], lower_binding=bind[:, :, 1], upper_leg=bind[:, :, 2], upper_binding=bind[:, :, 3],
        seconds=seconds, method=method, refined=bool(refine), evaluations=int(totals[0]),
        fallback_runs=int(totals[1]), multi_interval_columns=int(totals[2]), bisections=int(totals[3]), platform_name=platform.name,
    )
    log.info("workspace: %s in %.3f s (%s, %d fallback runs)", result.message, seconds, method, result.fallback_runs)
    return result


def workspace_from_problem(problem, *, progress: bool = False, method: str = "fast", refine: bool = True) -> WorkspaceResult:
    """The zone of a problem file's ``[workspace]`` grid, for its platform and drive range.

    Parameters
    ----------
    problem : Problem
        From :func:`rss_plan.problem.load_problem`.
    progress, method, refine
        As for :func:`workspace`.

    Returns
    -------
    WorkspaceResult

    Examples
    --------
    >>> from rss_plan.problem import problem_from_dict
    >>> p = problem_from_dict({"workspace": {"x": [0, 0], "y": [0, 0], "z": [250, 251], "step": 1.0}})
    >>> workspace_from_problem(p).count
    2
    """
    spec = problem.workspace
    return workspace(problem.platform, spec.x, spec.y, spec.z, spec.step, np.asarray(spec.orientation),
                     progress, method=method, refine=refine)
