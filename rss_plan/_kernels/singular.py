"""The platform singularity margin: the Hadamard ratio of the rod wrench matrix, one formula.

:func:`wrench_ratio` is the margin the streaming guard
(:func:`rss_plan._kernels.chain.chain`) checks along every plan; the batch
kernels here evaluate the same function at given poses
(:func:`pose_margins`, behind :func:`rss_plan.kinematics.singularity.platform_margin`)
and over the feasible points of an operating area zone
(:func:`zone_margins`, behind :func:`rss_plan.kinematics.singularity.zone_guard`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import leg as _k
from .jit import compiled_only


@compiled_only(error_model="numpy")
def wrench_ratio(jac, length, work, rhs, x):
    """``(|det W| / prod_i |W_i|, det W)`` of the rod wrench matrix W.

    ``jac`` (6, 6) holds the rows (u_i, R B~_i x u_i) of
    :func:`rss_plan._kernels.leg.rod_row`; W is ``jac`` with its moment
    columns divided by ``length`` (the mean platform radius [mm]). The ratio
    lies in [0, 1] (Hadamard's inequality) and is zero at a platform
    singularity. ``work`` (6, 6), ``rhs`` and ``x`` (6,) are scratch; ``jac``
    is not changed.
    """
    prod = 1.0
    for i in range(6):
        nn = 0.0
        for q in range(6):
            v = jac[i, q] if q < 3 else jac[i, q] / length
            work[i, q] = v
            nn += v * v
        prod *= math.sqrt(nn)
        rhs[i] = 0.0
    det = _k.solve6_call(work, rhs, x, 0.0)
    return abs(det) / prod, det


@compiled_only(error_model="numpy")
def _pose_ratio(legs, m, px, py, pz, theta_row, length, jac, work, rhs, x):
    """The platform margin at the pose (p, m) with drive angles ``theta_row``; NaN for a non-finite angle."""
    for i in range(6):
        th = theta_row[i]
        if not math.isfinite(th):
            return math.nan
        tx, ty, tz = _k.crank_tip(legs, i, math.sin(th), math.cos(th))
        _k.rod_row(legs, i, m, px, py, pz, tx, ty, tz, jac)
    ratio, _ = wrench_ratio(jac, length, work, rhs, x)
    return ratio


@numba.njit(cache=True, nogil=True, error_model="numpy")
def pose_margins(pos, kind, o, legs, theta, length, out):
    """out (n,) <- the platform margin of each pose with its drive angles ``theta`` (n, 6) [rad].

    NaN where a drive angle is not finite (a leg that does not close) or the
    orientation is invalid.
    """
    # scratch for all rows (a parallel=True loop hoisted these allocations itself)
    m, jac, work, rhs, x = np.empty(9), np.empty((6, 6)), np.empty((6, 6)), np.empty(6), np.empty(6)
    for j in range(pos.shape[0]):
        if not _k.pose_matrix(kind, o, j, m):
            out[j] = math.nan
            continue
        out[j] = _pose_ratio(legs, m, pos[j, 0], pos[j, 1], pos[j, 2], theta[j], length, jac, work, rhs, x)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def zone_margins(xs, ys, zs, m, legs, mask, stride, length, cos_crank, min_platform, below, smallest):
    """Singularity margins over the feasible points of a zone mask (nx, ny, nz), x-slice by x-slice.

    Every ``stride``-th x-slice and y-column (from the first), every height.
    For each point with ``mask`` set: the drive angles (the one-leg IK of
    :func:`rss_plan._kernels.leg.leg_ik`), the largest ``|k| / rho`` of the six
    legs (the cosine of the crank-rod margin) and the platform margin.
    ``below`` (ceil(nx / stride), 4) <- per x-slice the points evaluated, those
    whose crank-rod margin is below the guard (``|k| / rho > cos_crank``), whose
    platform margin is below ``min_platform``, and either; ``smallest`` (same
    rows, 2) <- the smallest crank-rod margin [rad] and platform margin (inf
    for none).
    """
    for q in range(below.shape[0]):
        ix = q * stride
        jac = np.empty((6, 6))
        work = np.empty((6, 6))
        rhs = np.empty(6)
        x = np.empty(6)
        theta = np.empty(6)
        n_points = 0
        n_crank = 0
        n_platform = 0
        n_either = 0
        worst_crank = -1.0
        worst_platform = np.inf
        for iy in range(0, ys.shape[0], stride):
            for iz in range(zs.shape[0]):
                if not mask[ix, iy, iz]:
                    continue
                px, py, pz = xs[ix], ys[iy], zs[iz]
                ratio_max = 0.0
                for i in range(6):
                    dx, dy, dz = _k.leg_vector(m, legs, i, px, py, pz)
                    theta[i], _, _ = _k.leg_ik(legs, i, dx, dy, dz, False)
                    _, _, ratio = _k.crank_rod(legs, i, dx, dy, dz)
                    ratio_max = max(ratio_max, ratio)
                plat = _pose_ratio(legs, m, px, py, pz, theta, length, jac, work, rhs, x)
                crank_low = ratio_max > cos_crank
                plat_low = not plat >= min_platform
                n_points += 1
                n_crank += crank_low
                n_platform += plat_low
                n_either += crank_low or plat_low
                worst_crank = max(worst_crank, ratio_max)
                if plat < worst_platform:
                    worst_platform = plat
        below[q, 0], below[q, 1], below[q, 2], below[q, 3] = n_points, n_crank, n_platform, n_either
        smallest[q, 0] = math.acos(min(1.0, worst_crank)) if worst_crank >= 0.0 else np.inf
        smallest[q, 1] = worst_platform
