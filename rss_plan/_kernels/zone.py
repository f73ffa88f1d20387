"""The operating-zone kernels: per-column breakpoints of each leg's status along z.

The column kernels (:func:`zone_fast`, :func:`zone_sweep`) hold only for
vertical cranks (every w_i = e_z and u_i horizontal,
:attr:`rss_plan.platform.geometry.Platform.vertical_cranks`): there ``b = d_z`` and
``a = d . u`` does not change along a column. Any other platform takes the
general path (:mod:`rss_plan._kernels.zone_general`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import leg as _k
from . import trig as _t
from .jit import compiled_only, inlined, inlined_without_nrt
from .leg import (
    LEG_AX,
    LEG_AY,
    LEG_AZ,
    LEG_BX,
    LEG_BY,
    LEG_BZ,
    LEG_HI,
    LEG_L1,
    LEG_L2,
    LEG_LO,
    LEG_MID,
    LEG_SIGMA,
    LEG_UX,
    LEG_UY,
)

# Columns of a leg's row of `lc`, the per-column, per-leg constants. Set per column
# (column_constants): d's x and y, dx^2 + dy^2 and a = d . u. Set once (leg_constants):
# the rotated platform joint's z (m6 bx + m7 by + m8 bz), A_z, sigma, l1, l2, the drive
# range, ez (b = d_z = z + ez), u_x, u_y, sin and cos of both drive limits, 1.0
# where the drive range is exactly [-pi/2, pi/2], and the middle of the range (theta's
# unwrapping), and the rotated platform joint's x and y (d's first terms). Only HXY, A, MBZ .. HI,
# HALF_PI_RANGE and MID enter the status; the others only the breakpoints and d.
(
    LC_DX,
    LC_DY,
    LC_HXY,
    LC_A,
    LC_MBZ,
    LC_AZ,
    LC_SIGMA,
    LC_L1,
    LC_L2,
    LC_LO,
    LC_HI,
    LC_EZ,
    LC_UX,
    LC_UY,
    LC_SIN_LO,
    LC_COS_LO,
    LC_SIN_HI,
    LC_COS_HI,
    LC_HALF_PI_RANGE,
    LC_MID,
    LC_MBX,
    LC_MBY,
) = range(22)
NC = 22


HALF_PI = math.pi / 2

# Loop-carried counters start as typed numbers, not literals: numba types a call inside the loop first with
# the literal start value and compiles the callee for it too (refine_column, track_run, end_column, add had
# two specializations each).
NO_INDEX = np.int64(-1)

# The per-column kernels take a column's arrays and allocate none: compiled without numba's reference counting
# (its NRT), which otherwise increments and decrements the count of every array argument (and of every
# inlined function's) on each call, an atomic operation each: about a fifth of the fast zone's time. Only the
# zone kernels call them (.jit.compiled_only).
per_column = compiled_only(_nrt=False)


@per_column
def leg_constants(m, legs, lc):
    """The columns of lc that do not depend on the column."""
    for i in range(6):
        bx, by, bz = legs[i, LEG_BX], legs[i, LEG_BY], legs[i, LEG_BZ]
        mbz = m[6] * bx + m[7] * by + m[8] * bz
        # R B~'s x and y, the first terms of the IK kernel's d (leg.leg_vector_r) in its order
        lc[i, LC_MBX] = m[0] * bx + m[1] * by + m[2] * bz
        lc[i, LC_MBY] = m[3] * bx + m[4] * by + m[5] * bz
        lo, hi = legs[i, LEG_LO], legs[i, LEG_HI]
        lc[i, LC_MBZ] = mbz
        lc[i, LC_AZ] = legs[i, LEG_AZ]
        lc[i, LC_SIGMA] = legs[i, LEG_SIGMA]
        lc[i, LC_L1] = legs[i, LEG_L1]
        lc[i, LC_L2] = legs[i, LEG_L2]
        lc[i, LC_LO] = lo
        lc[i, LC_HI] = hi
        lc[i, LC_EZ] = mbz - legs[i, LEG_AZ]
        lc[i, LC_UX] = legs[i, LEG_UX]
        lc[i, LC_UY] = legs[i, LEG_UY]
        lc[i, LC_SIN_LO] = math.sin(lo)
        lc[i, LC_COS_LO] = math.cos(lo)
        lc[i, LC_SIN_HI] = math.sin(hi)
        lc[i, LC_COS_HI] = math.cos(hi)
        lc[i, LC_HALF_PI_RANGE] = 1.0 if lo == -HALF_PI and hi == HALF_PI else 0.0
        lc[i, LC_MID] = legs[i, LEG_MID]


@per_column
def column_constants(m, legs, px, py, lc):
    """The columns of lc that depend on the column (x, y) = (px, py)."""
    for i in range(6):
        # the kernel's d = R B~ + O - A, its operations in its order (its z is not used: see leg_status)
        dx = lc[i, LC_MBX] + px - legs[i, LEG_AX]
        dy = lc[i, LC_MBY] + py - legs[i, LEG_AY]
        lc[i, LC_DX] = dx
        lc[i, LC_DY] = dy
        lc[i, LC_HXY] = dx * dx + dy * dy
        lc[i, LC_A] = dx * legs[i, LEG_UX] + dy * legs[i, LEG_UY]


@inlined
def leg_status(lc, i, pz):
    """LegStatus code of leg i at height pz: bit for bit the IK kernel's.

    Inlined into every caller: called, with its drive-range arc test, it
    made the per-point sweep about half again slower.
    """
    dz = lc[i, LC_MBZ] + pz - lc[i, LC_AZ]
    dd = lc[i, LC_HXY] + dz * dz  # the kernel's dx*dx + dy*dy + dz*dz, same order
    # Not _kernels.leg_ik: dx, dy and the column sums are cached per column, and
    # the atan2 below is skipped where the comparison is already known (speed).
    k = _k.closure_k(dd, lc[i, LC_L1], lc[i, LC_L2])
    a = lc[i, LC_A]
    b = dz
    rho2 = a * a + b * b
    q2 = rho2 - k * k
    if q2 < 0.0:
        return _k.open_status(k)
    y, x = _k.branch_yx(a, b, k, lc[i, LC_SIGMA], math.sqrt(q2))
    if lc[i, LC_HALF_PI_RANGE] != 0.0:
        # drive range exactly [-pi/2, pi/2] (as floats): where x is clearly nonzero the
        # kernel's t = atan2(y, x) is at least 1e-9 rad inside or outside it, so its
        # comparisons are known without computing t; near x = 0, compute it
        if x > 1e-9 * abs(y):
            return _k.OK
        if x < -1e-9 * abs(y) and y != 0.0:
            return _k.ABOVE_LIMIT if y > 0.0 else _k.BELOW_LIMIT
    return _k.limit_status(_k.on_arc(_t.atan2(y, x), lc[i, LC_MID]), lc[i, LC_LO], lc[i, LC_HI])


@per_column
def first_failing(lc, pz):
    """(leg, status) of the first leg that fails at height pz, or (-1, 0)."""
    for i in range(6):
        s = leg_status(lc, i, pz)
        if s != 0:
            return i, s
    return -1, 0


@per_column  # a plain call (LLVM inlines it where it pays)
def add(bps, i, n, z, lo, hi):
    if z >= lo and z <= hi:
        bps[i, n] = z
        return n + 1
    return n


@inlined
def root_squares(lo, hi, size):
    """(lo2, hi2): every r >= 0 with +r or -r in [lo, hi] has r^2 in [lo2, hi2].

    Wider by a slack of 1e-9 (size + 1), size the magnitude of the numbers
    the root is computed from: far above their rounding, so that the root
    and its window test, computed as before, decide; this only skips the
    roots that test would refuse.
    """
    slack = 1e-9 * (size + 1.0)
    rlo = max(lo - slack, -hi - slack, 0.0)
    rhi = max(hi, -lo) + slack
    return rlo * rlo, rhi * rhi


@inlined
def breakpoints(lc, i, zlo, zhi, tau, bps):
    """Heights in [zlo, zhi] where leg i's status can change, sorted into the row bps[i]; returns their count.

    Writing a row of bps, not a view of it: a view is reference counted.
    """
    n = np.int64(0)
    dx, dy, hxy, a = lc[i, LC_DX], lc[i, LC_DY], lc[i, LC_HXY], lc[i, LC_A]
    sigma, l1, l2, ez = lc[i, LC_SIGMA], lc[i, LC_L1], lc[i, LC_L2], lc[i, LC_EZ]
    ux, uy = lc[i, LC_UX], lc[i, LC_UY]
    # C1: rho^2 - k^2 = a^2 + W - (W + s)^2 / L with W = b^2, L = 4 l1^2, s = dx^2 + dy^2 + l1^2 - l2^2
    big = 4.0 * l1 * l1
    s = hxy + l1 * l1 - l2 * l2
    disc = big * (big - 4.0 * s + 4.0 * a * a)
    # a root +-r - ez lies in [zlo, zhi] only where w = r^2 lies in [wlo, whi], a range a little wider: the
    # root's own square root is taken only there (a breakpoint is a chain of two; most are outside)
    wlo, whi = root_squares(zlo + ez, zhi + ez, abs(zlo) + abs(zhi) + abs(ez))
    if disc >= 0.0:
        sq = math.sqrt(disc)
        for w in (0.5 * ((big - 2.0 * s) - sq), 0.5 * ((big - 2.0 * s) + sq)):
            if w >= 0.0 and w >= wlo and w <= whi:
                r = math.sqrt(w)
                n = add(bps, i, n, r - ez, zlo, zhi)
                n = add(bps, i, n, -r - ez, zlo, zhi)
    elif disc > -4.0 * big * tau:
        # no root, but max(rho^2 - k^2) = disc / 4L is near zero: its vertex W = L/2 - s
        w = 0.5 * big - s
        if w >= 0.0:
            r = math.sqrt(w)
            n = add(bps, i, n, r - ez, zlo, zhi)
            n = add(bps, i, n, -r - ez, zlo, zhi)
    # b = 0, where W = b^2 turns back: the only other place rho^2 - k^2 can have an
    # interior minimum on a run (it is concave in W)
    n = add(bps, i, n, -ez, zlo, zhi)
    # C2: at a limit angle phi the crank tip is a fixed point C(phi); the leg is at phi
    # where |B - C(phi)| = l2, a quadratic in b with its vertex at b = l1 cos(phi).
    # (theta's wrap, at mid +- pi on the arc's unwrapping, changes feasibility only when a
    # limit is there, a range of width 2 pi: that sphere.)
    for j in range(2):
        sp, cp = lc[i, LC_SIN_LO + 2 * j], lc[i, LC_COS_LO + 2 * j]
        ex = dx - l1 * sp * ux
        ey = dy - l1 * sp * uy
        e2 = l2 * l2 - ex * ex - ey * ey
        centre = l1 * cp - ez
        elo, ehi = root_squares(zlo - centre, zhi - centre, abs(zlo) + abs(zhi) + abs(centre))
        if e2 >= 0.0 and e2 >= elo and e2 <= ehi:  # a root centre +- r in [zlo, zhi] (as for C1)
            r = math.sqrt(e2)
            for zr in (centre - r, centre + r):
                # at a root one branch is at phi; skip it when that is clearly the other
                # branch: sigma sin(atan2(a, b) - phi) = -sin(psi) < -1e-3, so the leg's
                # own angle stays at least 2e-3 rad from phi near there
                b = zr + ez
                other = sigma * (a * cp - b * sp)
                if other < 0.0 and other * other > 1e-6 * (a * a + b * b):
                    continue
                n = add(bps, i, n, zr, zlo, zhi)
        if abs(e2) < tau:  # nearly tangent: the distance to C(phi) has a small minimum
            n = add(bps, i, n, centre, zlo, zhi)
    for p in range(1, n):  # insertion sort, at most 14 values
        v = bps[i, p]
        q = p - 1
        while q >= 0 and bps[i, q] > v:
            bps[i, q + 1] = bps[i, q]
            q -= 1
        bps[i, q + 1] = v
    return n


@inlined
def run_ends(lc, i, zs, lo, hi):
    """(feasible at lo, feasible at hi, evaluations): leg i at the ends of the run [lo, hi] of grid indices.

    One inlined leg_status for both ends: one copy of its code, not two.
    """
    ok_lo = False
    ok_hi = False
    n = 1 if hi == lo else 2
    for e in range(n):
        ok = leg_status(lc, i, zs[lo if e == 0 else hi]) == 0
        if e == 0:
            ok_lo = ok
        ok_hi = ok
    return ok_lo, ok_hi, n


@inlined_without_nrt
def classify_column(lc, zs, step, guard, tau, order, cut, bps, nbs, cs, ce, ns, ne, pieces, counts):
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
    for oi in range(6):
        cut[oi] = False
    for oi in range(6):
        i = order[oi]
        # only breakpoints near the points still feasible matter (and, for the
        # refinement, those up to the next grid point outside them)
        zlo = zs[max(cs[0] - 1, 0)] - guard
        zhi = zs[min(ce[nc - 1] + 1, nz - 1)] + guard
        nb = breakpoints(lc, i, zlo, zhi, tau, bps)
        nbs[i] = nb
        if nb == 0 and nc == 1:
            # the common case of the loop below, short: one run over the one interval still feasible
            ok_lo, ok_hi, n = run_ends(lc, i, zs, cs[0], ce[0])
            if ok_lo == ok_hi:
                counts[0] += n
                cut[oi] = not ok_lo
                if not ok_lo:
                    nc = 0
                    break
                continue
        # pieces of the column: runs between breakpoints (pieces[:, 2] = 1) and the
        # guards around them (grid points within `guard` of a breakpoint, = 0)
        npc = 0
        pos = 0
        for j in range(nb + 1):
            if j < nb:
                glo = max(int(math.ceil((bps[i, j] - guard - z0) / step)), 0)
                ghi = min(int(math.floor((bps[i, j] + guard - z0) / step)), nz - 1)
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
                    ok_lo, ok_hi, n = run_ends(lc, i, zs, lo, hi)
                    counts[0] += n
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
                    if leg_status(lc, i, zs[k]) == 0:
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


@per_column
def feasible(lc, z):
    leg, _ = first_failing(lc, z)
    return leg < 0


@per_column
def gather(bps, nbs, lo, hi, out, out_leg):
    """The breakpoints of all legs within [lo, hi], sorted into out (their legs in out_leg); returns their
    count."""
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


@per_column
def refine_one(lc, z_in, z_out, cand, cand_leg, nc, delta):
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
        if feasible(lc, c - up * delta):
            st = leg_status(lc, cand_leg[jj], c + up * delta)
            if st != 0:
                return c, cand_leg[jj], st, False
            leg, st = first_failing(lc, c + up * delta)
            if leg >= 0:
                return c, leg, st, False
    inside, outside = z_in, z_out
    while abs(outside - inside) > 2.0 * delta:
        mid = 0.5 * (inside + outside)
        if feasible(lc, mid):
            inside = mid
        else:
            outside = mid
    leg, st = first_failing(lc, outside)
    return 0.5 * (inside + outside), leg, st, True


# Binding.GRID_EDGE (rss_plan.analysis.workspace): the bound is the end of the grid's z range
GRID_EDGE = 5


@inlined_without_nrt
def store_bound(zr, bind, side, ix, iy, z, leg, status):
    """Column (ix, iy)'s refined bound on ``side`` (0 lower, 1 upper): its height, binding leg (1-6; 0 for
    none) and binding, into the planes of zr and bind."""
    zr[side, ix, iy] = z
    bind[2 * side, ix, iy] = leg
    bind[2 * side + 1, ix, iy] = status


@per_column
def refine_column(lc, zs, kb, kt, bps, nbs, delta, cand, cand_leg, zr, bind, ix, iy):
    """Refined bounds and bindings of one column; returns the number of bisections."""
    nz = zs.shape[0]
    bisections = 0
    if kt == nz - 1:
        store_bound(zr, bind, 1, ix, iy, zs[kt], 0, GRID_EDGE)
    else:
        n = gather(bps, nbs, zs[kt], zs[kt + 1], cand, cand_leg)
        z, leg, st, bis = refine_one(lc, zs[kt], zs[kt + 1], cand, cand_leg, n, delta)
        store_bound(zr, bind, 1, ix, iy, z, leg + 1, st)
        bisections += bis
    if kb == 0:
        store_bound(zr, bind, 0, ix, iy, zs[0], 0, GRID_EDGE)
    else:
        n = gather(bps, nbs, zs[kb - 1], zs[kb], cand, cand_leg)
        z, leg, st, bis = refine_one(lc, zs[kb], zs[kb - 1], cand, cand_leg, n, delta)
        store_bound(zr, bind, 0, ix, iy, z, leg + 1, st)
        bisections += bis
    return bisections


@numba.njit(cache=True, nogil=True)
def zone_fast(xs, ys, zs, step, m, legs, guard, tau, delta, refine, ix0, ix1, mask, zg, zr, bind, stats):
    """The zone on the x-slices [ix0, ix1): the scratch of one thread, then :func:`fast_slice` on each."""
    nz = zs.shape[0]
    lc = np.empty((6, NC))
    leg_constants(m, legs, lc)
    scratch = (
        np.empty((6, 16)),  # bps
        np.zeros(6, dtype=np.int64),  # nbs
        np.empty(96),  # cand
        np.empty(96, dtype=np.int64),  # cand_leg
        np.empty(nz + 1, dtype=np.int64),  # cs
        np.empty(nz + 1, dtype=np.int64),  # ce
        np.empty(nz + 1, dtype=np.int64),  # ns
        np.empty(nz + 1, dtype=np.int64),  # ne
        np.zeros(2, dtype=np.int64),  # counts
        np.empty(6, dtype=np.int64),  # order
        np.zeros(6, dtype=np.bool_),  # cut
        np.empty((40, 3), dtype=np.int64),  # pieces
    )
    for ix in range(ix0, ix1):
        fast_slice(
            xs, ys, zs, step, m, legs, guard, tau, delta, refine, ix, mask, zg, zr, bind, stats, lc, *scratch
        )


@per_column
def fast_slice(
    xs, ys, zs, step, m, legs, guard, tau, delta, refine, ix, mask, zg, zr, bind, stats,
    lc, bps, nbs, cand, cand_leg, cs, ce, ns, ne, counts, order, cut, pieces,
):  # fmt: skip
    """The zone's x-slice ix: its columns' classification (classify_column, inlined: one call a slice, not a
    column) and refinement."""
    ny = ys.shape[0]
    for i in range(6):
        order[i] = i
    counts[0] = 0
    counts[1] = 0
    bisections = 0
    holes = 0
    feasible = np.int64(0)
    for iy in range(ny):
        column_constants(m, legs, xs[ix], ys[iy], lc)
        for i in range(6):
            nbs[i] = 0
        nc = classify_column(lc, zs, step, guard, tau, order, cut, bps, nbs, cs, ce, ns, ne, pieces, counts)
        if nc == 0:
            zg[0, ix, iy] = np.nan
            zg[1, ix, iy] = np.nan
            continue
        for c in range(nc):
            mask[ix, iy, cs[c] : ce[c] + 1] = True  # (a loop over k, index by index, was not vectorised)
            feasible += ce[c] - cs[c] + 1
        zg[0, ix, iy] = zs[cs[0]]
        zg[1, ix, iy] = zs[ce[nc - 1]]
        if nc > 1:
            holes += 1
        if refine:
            bisections += refine_column(
                lc, zs, cs[0], ce[nc - 1], bps, nbs, delta, cand, cand_leg, zr, bind, ix, iy
            )
    stats[ix, 0] = counts[0]
    stats[ix, 1] = counts[1]
    stats[ix, 2] = holes
    stats[ix, 3] = bisections
    stats[ix, 4] = feasible


@compiled_only()
def track_run(ok, prev, k, lo, hi, runs, feasible):
    """A column swept upward: (lowest, highest feasible index, feasible runs, ok, feasible points) after grid
    point k."""
    if ok:
        if lo < 0:
            lo = k
        hi = k
        if not prev:
            runs += 1
        feasible += 1
    return lo, hi, runs, ok, feasible


@compiled_only()
def end_column(zg, zs, ix, iy, lo, hi, runs):
    """Store a swept column's lowest and highest feasible height (NaN for none); 1 when its feasible points are
    not one run."""
    zg[0, ix, iy] = zs[lo] if lo >= 0 else np.nan
    zg[1, ix, iy] = zs[hi] if hi >= 0 else np.nan
    return 1 if runs > 1 else 0


@numba.njit(cache=True, nogil=True)
def zone_sweep(xs, ys, zs, m, legs, guard, tau, delta, refine, ix0, ix1, mask, zg, zr, bind, stats):
    ny, nz = ys.shape[0], zs.shape[0]
    for ix in range(ix0, ix1):
        lc = np.empty((6, NC))
        leg_constants(m, legs, lc)
        bps = np.empty((6, 16))
        nbs = np.zeros(6, dtype=np.int64)
        cand = np.empty(96)
        cand_leg = np.empty(96, dtype=np.int64)
        bisections = 0
        evaluations = 0
        holes = 0
        feasible = np.int64(0)
        for iy in range(ny):
            column_constants(m, legs, xs[ix], ys[iy], lc)
            lo, hi, runs, prev = NO_INDEX, NO_INDEX, np.int64(0), np.bool_(False)
            for k in range(nz):
                ok = True
                for i in range(6):
                    evaluations += 1
                    if leg_status(lc, i, zs[k]) != 0:
                        ok = False
                        break
                mask[ix, iy, k] = ok
                lo, hi, runs, prev, feasible = track_run(ok, prev, k, lo, hi, runs, feasible)
            holes += end_column(zg, zs, ix, iy, lo, hi, runs)
            if refine and lo >= 0:
                for i in range(6):
                    nbs[i] = breakpoints(lc, i, zs[0] - guard, zs[nz - 1] + guard, tau, bps)
                bisections += refine_column(lc, zs, lo, hi, bps, nbs, delta, cand, cand_leg, zr, bind, ix, iy)
        stats[ix, 0] = evaluations
        stats[ix, 1] = 0
        stats[ix, 2] = holes
        stats[ix, 3] = bisections
        stats[ix, 4] = feasible


@numba.njit(cache=True)
def column_table(m, legs, px, py):
    """The per-leg constants ``lc`` (6, NC) of the column (px, py) [mm] at the rotation m (9,)."""
    lc = np.empty((6, NC))
    leg_constants(m, legs, lc)
    column_constants(m, legs, px, py, lc)
    return lc


@numba.njit(cache=True)
def classify_one(lc, zs, step, guard, tau):
    """One column through :func:`classify_column`: (feasible mask (nz,), runs evaluated point by point).

    The single-column entry point (zone_fast runs classify_column over many):
    lets a test give it a table whose breakpoints are off on purpose.
    """
    nz = zs.shape[0]
    cs = np.empty(nz + 1, dtype=np.int64)
    ce = np.empty(nz + 1, dtype=np.int64)
    ns = np.empty(nz + 1, dtype=np.int64)
    ne = np.empty(nz + 1, dtype=np.int64)
    counts = np.zeros(2, dtype=np.int64)
    nc = classify_column(
        lc,
        zs,
        step,
        guard,
        tau,
        np.arange(6),
        np.zeros(6, dtype=np.bool_),
        np.empty((6, 16)),
        np.zeros(6, dtype=np.int64),
        cs,
        ce,
        ns,
        ne,
        np.empty((40, 3), dtype=np.int64),
        counts,
    )
    feasible = np.zeros(nz, dtype=np.bool_)
    for c in range(nc):
        feasible[cs[c] : ce[c] + 1] = True
    return feasible, counts[1]


def num_threads() -> int:
    """Threads the parallel zone kernels use (numba's setting)."""
    return numba.get_num_threads()


def set_num_threads(n: int) -> None:
    """Threads the parallel kernels use when called from this thread (numba's setting is per thread)."""
    if numba.get_num_threads() != n:
        numba.set_num_threads(n)
