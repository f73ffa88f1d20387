"""Forward kinematics: the one Newton iteration on the six rod closures, and its batched front end.

:func:`newton` is the iteration both :func:`rss_plan.kinematics.core.fk` (through
:func:`fk_loop`, one pose per batch row) and the streaming guard
(:func:`rss_plan._kernels.chain.chain`, warm-started along drive
configurations) run; they differ only in the tolerances and the pivot
threshold they pass.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import leg as _k
from .jit import compiled_only
from .leg import LEG_L1, LEG_L2, LEG_SIGMA

#: Pivot threshold of fk's elimination: a smaller pivot stops Newton (a singular rod Jacobian).
FK_PIVOT = 1e-12


@compiled_only(error_model="numpy")
def newton(legs, tips, p, m, tol, max_iter, pivot, jac, work, rhs, step, arm):
    """Newton on the six closures ``|B_i - C_i| = l2`` from the pose (p, m), in place.

    ``tips`` (6, 3) are the crank tips C_i [mm]; the position ``p`` (3,) [mm]
    and the rotation ``m`` (9,) are updated in place. Each step solves the rod
    Jacobian (:func:`~rss_plan._kernels.leg.rod_row`) for (dO, dw), capped by
    :func:`~rss_plan._kernels.leg.step_scale`, and turns ``m`` about dw. It stops
    when the largest |closure| is at most ``tol`` [mm], after ``max_iter`` steps,
    on a non-finite residual or at a pivot not larger than ``pivot``. On return
    ``jac`` (6, 6) holds the rod Jacobian at the final pose and ``arm`` (6, 3)
    its R B~_i; ``work``, ``rhs`` and ``step`` are scratch.

    Returns ``(residual [mm], steps taken)``; the residual is NaN when it
    stopped on a non-finite one.
    """
    it = 0
    while True:
        res = 0.0
        for i in range(6):
            f, arm[i, 0], arm[i, 1], arm[i, 2] = _k.rod_row(
                legs, i, m, p[0], p[1], p[2], tips[i, 0], tips[i, 1], tips[i, 2], jac
            )
            if not abs(f) <= res:  # also takes a NaN, which max() would drop
                res = abs(f)
            rhs[i] = -f
        if not res > tol or it >= max_iter:
            return res, it
        for i in range(6):
            for q in range(6):
                work[i, q] = jac[i, q]
        if _k.solve6(work, rhs, step, pivot) == 0.0:
            return res, it
        scale, _, dw = _k.step_scale(step)
        for q in range(3):
            p[q] += scale * step[q]
        angle = scale * dw
        if angle > 0.0:
            _k.rotate_by(m, step[3] / dw, step[4] / dw, step[5] / dw, angle)
        it += 1


@numba.njit(cache=True, nogil=True)
def fk_loop(theta, legs, tol, max_it, pos, rot, rpy, residual, iterations, status):
    """Forward kinematics of each row of theta (n, 6) from the guess (pos, rot) in place; serial, run on row
    ranges by :func:`rss_plan._kernels.in_threads`."""
    n = theta.shape[0]
    # scratch for all rows (a parallel=True loop hoisted these allocations itself)
    tips, jac, work, rhs, step, arm = (
        np.empty((6, 3)),
        np.empty((6, 6)),
        np.empty((6, 6)),
        np.empty(6),
        np.empty(6),
        np.empty((6, 3)),
    )
    for j in range(n):
        finite = True
        for i in range(6):
            finite = finite and math.isfinite(theta[j, i])
        for q in range(3):
            finite = finite and math.isfinite(pos[j, q])
        for q in range(9):
            finite = finite and math.isfinite(rot[j, q])
        status[j] = 3
        residual[j] = np.nan
        iterations[j] = 0
        rpy[j, :] = np.nan
        if not finite:
            pos[j, :] = np.nan
            rot[j, :] = np.nan
            continue
        for i in range(6):
            tips[i, 0], tips[i, 1], tips[i, 2] = _k.crank_tip(
                legs, i, math.sin(theta[j, i]), math.cos(theta[j, i])
            )
        m = rot[j]
        res, it = newton(
            legs,
            tips,
            pos[j],
            m,
            tol,
            max_it,
            FK_PIVOT,
            jac,
            work,
            rhs,
            step,
            arm,
        )
        residual[j] = res
        iterations[j] = it
        if not res <= tol:
            status[j] = 1
            pos[j, :] = np.nan
            rot[j, :] = np.nan
            continue
        status[j] = 0
        for i in range(6):  # the pose must give these angles back on the platform's branches
            dx, dy, dz = _k.leg_vector(m, legs, i, pos[j, 0], pos[j, 1], pos[j, 2])
            k = _k.closure_k(dx * dx + dy * dy + dz * dz, legs[i, LEG_L1], legs[i, LEG_L2])
            a, b = _k.crank_plane(legs, i, dx, dy, dz)
            y, x = _k.branch_yx(a, b, k, legs[i, LEG_SIGMA], math.sqrt(max(a * a + b * b - k * k, 0.0)))
            gap = (math.atan2(y, x) - theta[j, i] + math.pi) % (2.0 * math.pi) - math.pi
            if not abs(gap) < 1e-6:
                status[j] = 2
        if status[j] != 0:
            pos[j, :] = np.nan
            rot[j, :] = np.nan
            continue
        rpy[j, 0], rpy[j, 1], rpy[j, 2] = _k.matrix_rpy(m)
