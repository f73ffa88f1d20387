"""Batched forward kinematics: Newton on the six rod closures, one pose per batch row."""

from __future__ import annotations

import math

import numba
import numpy as np

from . import leg as _k


def fk_loop(theta, legs, tol, max_it, pos, rot, rpy, residual, iterations, status):
    n = theta.shape[0]
    for j in numba.prange(n):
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
        tips = np.empty((6, 3))
        for i in range(6):
            # Crank tip without u_z (|u_z| <= 1e-9 by Platform), as ik's a = d . u;
            # the streamer's tips keep u_z, so this stays here.
            st, ct, l1 = math.sin(theta[j, i]), math.cos(theta[j, i]), legs[i, 10]
            tips[i, 0] = legs[i, 0] + l1 * st * legs[i, 6]
            tips[i, 1] = legs[i, 1] + l1 * st * legs[i, 7]
            tips[i, 2] = legs[i, 2] + l1 * ct
        jac = np.empty((6, 6))
        rhs = np.empty(6)
        step = np.empty(6)
        m = rot[j]
        res = np.inf
        it = 0
        while True:
            res = 0.0
            for i in range(6):
                f, _, _, _ = _k.rod_row(legs, i, m, pos[j, 0], pos[j, 1], pos[j, 2], tips[i, 0], tips[i, 1], tips[i, 2], jac)
                if not abs(f) <= res:  # also takes a NaN, which max() would drop
                    res = abs(f)
                rhs[i] = -f
            if not res > tol or it >= max_it or _k.solve6(jac, rhs, step, 1e-12) == 0.0:
                break
            scale, _, dw = _k.step_scale(step)
            for q in range(3):
                pos[j, q] += scale * step[q]
            angle = scale * dw
            if angle > 0.0:
                _k.rotate_by(m, step[3] / dw, step[4] / dw, step[5] / dw, angle)
            it += 1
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
            k = _k.closure_k(dx * dx + dy * dy + dz * dz, legs[i, 10], legs[i, 11])
            a = dx * legs[i, 6] + dy * legs[i, 7]
            y, x = _k.branch_yx(a, dz, k, legs[i, 9], math.sqrt(max(a * a + dz * dz - k * k, 0.0)))
            gap = (math.atan2(y, x) - theta[j, i] + math.pi) % (2.0 * math.pi) - math.pi
            if not abs(gap) < 1e-6:
                status[j] = 2
        if status[j] != 0:
            pos[j, :] = np.nan
            rot[j, :] = np.nan
            continue
        rpy[j, 0], rpy[j, 1], rpy[j, 2] = _k.matrix_rpy(m)


fk_serial = numba.njit(cache=True)(fk_loop)


fk_parallel = numba.njit(cache=True, parallel=True)(fk_loop)
