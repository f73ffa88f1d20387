"""The operating zone of any platform: the IK kernel's own leg formula at every grid point.

For a platform without vertical cranks (where the column kernels of
:mod:`rss_plan._kernels.zone` do not hold), :func:`zone_general` evaluates
:func:`rss_plan._kernels.leg.leg_ik` at every grid point, in parallel over x
slices, and refines the bounds by bisection.
"""

from __future__ import annotations

import numba
import numpy as np

from . import leg as _k
from .jit import compiled_only
from .zone import GRID_EDGE, NO_INDEX, end_column, store_bound, track_run


@compiled_only()
def point_failing(m, legs, px, py, pz):
    """(leg, status) of the first leg that fails at the point (px, py, pz) [mm], or (-1, 0): the IK kernel's
    own formula."""
    for i in range(6):
        dx, dy, dz = _k.leg_vector(m, legs, i, px, py, pz)
        _, code, _ = _k.leg_ik(legs, i, dx, dy, dz, False)
        if code != 0:
            return i, code
    return -1, 0


@compiled_only()
def refine_general(m, legs, px, py, z_in, z_out, delta):
    """The zone's boundary between a feasible z_in and an infeasible z_out, by bisection to 2 delta: (z, leg,
    status)."""
    inside, outside = z_in, z_out
    while abs(outside - inside) > 2.0 * delta:
        mid = 0.5 * (inside + outside)
        if point_failing(m, legs, px, py, mid)[0] < 0:
            inside = mid
        else:
            outside = mid
    leg, st = point_failing(m, legs, px, py, outside)
    return 0.5 * (inside + outside), leg, st


@numba.njit(cache=True, nogil=True)
def zone_general(xs, ys, zs, m, legs, delta, refine, ix0, ix1, mask, zg, zr, bind, stats):
    """The zone of any platform: every grid point through the IK kernel's leg formula (first failing leg stops
    it).

    Same outputs as :func:`zone_fast`; the refined bounds are bisected
    (every one counts in ``stats[:, 3]``).
    """
    ny, nz = ys.shape[0], zs.shape[0]
    for ix in range(ix0, ix1):
        px = xs[ix]
        evaluations = 0
        holes = 0
        bisections = 0
        feasible = np.int64(0)
        for iy in range(ny):
            py = ys[iy]
            lo, hi, runs, prev = NO_INDEX, NO_INDEX, np.int64(0), np.bool_(False)
            for k in range(nz):
                leg, _ = point_failing(m, legs, px, py, zs[k])
                evaluations += 6 if leg < 0 else leg + 1
                ok = leg < 0
                mask[ix, iy, k] = ok
                lo, hi, runs, prev, feasible = track_run(ok, prev, k, lo, hi, runs, feasible)
            holes += end_column(zg, zs, ix, iy, lo, hi, runs)
            if not refine or lo < 0:
                continue
            if hi == nz - 1:
                store_bound(zr, bind, 1, ix, iy, zs[hi], 0, GRID_EDGE)
            else:
                z, leg, st = refine_general(m, legs, px, py, zs[hi], zs[hi + 1], delta)
                store_bound(zr, bind, 1, ix, iy, z, leg + 1, st)
                bisections += 1
            if lo == 0:
                store_bound(zr, bind, 0, ix, iy, zs[0], 0, GRID_EDGE)
            else:
                z, leg, st = refine_general(m, legs, px, py, zs[lo], zs[lo - 1], delta)
                store_bound(zr, bind, 0, ix, iy, z, leg + 1, st)
                bisections += 1
        stats[ix, 0] = evaluations
        stats[ix, 1] = 0
        stats[ix, 2] = holes
        stats[ix, 3] = bisections
        stats[ix, 4] = feasible
