"""Inverse dynamics of a drive trajectory, one sample at a time: the streamer's torque guard.

Private. The same model and formulas as :mod:`rss_plan.dynamics.inverse`
(virtual work through the exact Jacobian, SI units inside), written per
sample so that the few dozen samples of a streamed plan cost one numba call
instead of some hundred numpy calls. :func:`rss_plan.dynamics.inverse.drive_torques_at`
packs the model (:func:`pack_model`) and checks its input; the tests compare
both to rounding.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .jit import compiled_only, inlined
from .leg import (
    LEG_AX,
    LEG_AY,
    LEG_AZ,
    LEG_BX,
    LEG_BY,
    LEG_BZ,
    LEG_L1,
    LEG_UX,
    LEG_UY,
    LEG_UZ,
    LEG_WX,
    LEG_WY,
    LEG_WZ,
    copy_into,
)

# Columns of the per-leg model rows (pack_model): shaft inertia [kg m^2], crank mass times com distance [kg
# m],
# rod mass [kg], rod com fraction, rod transverse inertia over l2^2 [kg].
D_SHAFT, D_CRANK_MOMENT, D_ROD_MASS, D_ROD_FRACTION, D_ROD_PAIR = range(5)
# The body row: payload mass [kg], com in the platform frame [m] (3), inertia about it (9, row-major), gravity
# (3).
B_MASS, B_COM, B_INERTIA, B_GRAVITY = 0, 1, 4, 13
_MM = 1e-3


def pack_model(shaft, crank_moment, rod_mass, rod_fraction, rod_pair, mass, com_m, inertia, gravity):
    """The model as the kernel reads it: per-leg rows (6, 5) and the body row (16,)."""
    legs = np.column_stack([shaft, crank_moment, rod_mass, rod_fraction, rod_pair]).astype(float)
    body = np.concatenate([[mass], com_m, np.asarray(inertia, dtype=float).reshape(9), gravity]).astype(float)
    return np.ascontiguousarray(legs), body


@inlined
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@numba.njit(cache=True, error_model="numpy")
def drive_torques(legs, model, body, pos, rot, theta, omega, alpha, out):
    """Drive torques [N m] of samples (pos (n, 3) [mm], rot (n, 3, 3), theta, omega, alpha (n, 6)) into
    ``out`` (n, 6).

    Returns the index of the first sample whose Jacobian or rod matrix is
    singular (-1 when none is); its torques and those after it are not written.
    """
    return drive_torques_in(legs, model, body, pos, rot, theta, omega, alpha, out, scratch())


@compiled_only()
def scratch():
    """The work arrays of :func:`drive_torques_in`, for a caller that calls it often on few samples."""
    return (
        np.empty((6, 3)),
        np.empty((6, 3)),
        np.empty((6, 3)),
        np.empty((6, 3)),
        np.empty(6),
        np.empty((6, 6)),
        np.empty((6, 6)),
        np.empty(6),
        np.empty(6),
        np.empty(6),
        np.empty(6),
        np.empty(3),
        np.empty(3),
        np.empty(6, dtype=np.int64),
    )


@inlined
def _lu6(a, piv, tiny):
    """PA = LU of a (6, 6) in place by partial pivoting (the row swaps in ``piv``); False as soon as a pivot
    is not larger than ``tiny`` in magnitude (a singular matrix)."""
    for c in range(6):
        p = c
        for r in range(c + 1, 6):
            if abs(a[r, c]) > abs(a[p, c]):
                p = r
        if not abs(a[p, c]) > tiny:
            return False
        piv[c] = p
        if p != c:
            for q in range(6):
                a[c, q], a[p, q] = a[p, q], a[c, q]
        for r in range(c + 1, 6):
            a[r, c] /= a[c, c]
            f = a[r, c]
            for q in range(c + 1, 6):
                a[r, q] -= f * a[c, q]
    return True


@inlined
def _lu_solve(lu, piv, b, x):
    """x (6,) <- the solution of A x = b, with :func:`_lu6`'s factors of A."""
    for r in range(6):
        x[r] = b[r]
    for c in range(6):
        x[c], x[piv[c]] = x[piv[c]], x[c]
    for r in range(6):
        for q in range(r):
            x[r] -= lu[r, q] * x[q]
    for r in range(5, -1, -1):
        for q in range(r + 1, 6):
            x[r] -= lu[r, q] * x[q]
        x[r] /= lu[r, r]


@inlined
def _lu_solve_t(lu, piv, b, x):
    """x (6,) <- the solution of A^T x = b, with :func:`_lu6`'s factors of A (A^T = U^T L^T P)."""
    for r in range(6):
        x[r] = b[r]
        for q in range(r):
            x[r] -= lu[q, r] * x[q]
        x[r] /= lu[r, r]
    for r in range(5, -1, -1):
        for q in range(r + 1, 6):
            x[r] -= lu[q, r] * x[q]
    for c in range(5, -1, -1):
        x[c], x[piv[c]] = x[piv[c]], x[c]


@compiled_only(error_model="numpy")
def drive_torques_in(legs, model, body, pos, rot, theta, omega, alpha, out, work):
    """:func:`drive_torques` with its work arrays given (:func:`scratch`): no allocation."""
    arm, rad, tan, rod, gain, jac, a, rhs, xi, xid, f, iw, idw, piv = work
    gx, gy, gz = body[B_GRAVITY], body[B_GRAVITY + 1], body[B_GRAVITY + 2]
    for s in range(theta.shape[0]):
        px, py, pz = pos[s, 0] * _MM, pos[s, 1] * _MM, pos[s, 2] * _MM
        for i in range(6):
            bx, by, bz = legs[i, LEG_BX] * _MM, legs[i, LEG_BY] * _MM, legs[i, LEG_BZ] * _MM
            for r in range(3):
                arm[i, r] = rot[s, r, 0] * bx + rot[s, r, 1] * by + rot[s, r, 2] * bz
            st, ct = math.sin(theta[s, i]), math.cos(theta[s, i])
            ux, uy, uz = legs[i, LEG_UX], legs[i, LEG_UY], legs[i, LEG_UZ]
            wx0, wy0, wz0 = legs[i, LEG_WX], legs[i, LEG_WY], legs[i, LEG_WZ]  # the crank at theta = 0
            rad[i, 0], rad[i, 1], rad[i, 2] = st * ux + ct * wx0, st * uy + ct * wy0, st * uz + ct * wz0
            tan[i, 0], tan[i, 1], tan[i, 2] = ct * ux - st * wx0, ct * uy - st * wy0, ct * uz - st * wz0
            l1 = legs[i, LEG_L1] * _MM
            rod[i, 0] = px + arm[i, 0] - (legs[i, LEG_AX] * _MM + l1 * rad[i, 0])
            rod[i, 1] = py + arm[i, 1] - (legs[i, LEG_AY] * _MM + l1 * rad[i, 1])
            rod[i, 2] = pz + arm[i, 2] - (legs[i, LEG_AZ] * _MM + l1 * rad[i, 2])
            gain[i] = l1 * (rod[i, 0] * tan[i, 0] + rod[i, 1] * tan[i, 1] + rod[i, 2] * tan[i, 2])
        # omega = J xi, J_i = [n_i, a_i x n_i] / g_i (v in m/s)
        for i in range(6):
            mx, my, mz = _cross(arm[i, 0], arm[i, 1], arm[i, 2], rod[i, 0], rod[i, 1], rod[i, 2])
            jac[i, 0], jac[i, 1], jac[i, 2] = rod[i, 0] / gain[i], rod[i, 1] / gain[i], rod[i, 2] / gain[i]
            jac[i, 3], jac[i, 4], jac[i, 5] = mx / gain[i], my / gain[i], mz / gain[i]
            rhs[i] = omega[s, i]
        for i in range(6):  # one factorisation for the three solves with J and J^T
            copy_into(a[i], jac[i])
        if not _lu6(a, piv, 1e-300):
            return s
        _lu_solve(a, piv, rhs, xi)
        # alpha = J xi' + drift(xi): the drift is the drive acceleration with xi' = 0
        wx, wy, wz = xi[3], xi[4], xi[5]
        for i in range(6):
            cx, cy, cz = _cross(wx, wy, wz, arm[i, 0], arm[i, 1], arm[i, 2])
            jvx, jvy, jvz = xi[0] + cx, xi[1] + cy, xi[2] + cz
            jax, jay, jaz = _cross(wx, wy, wz, cx, cy, cz)
            l1 = legs[i, LEG_L1] * _MM
            om = (rod[i, 0] * jvx + rod[i, 1] * jvy + rod[i, 2] * jvz) / gain[i]
            rx, ry, rz = jvx - l1 * om * tan[i, 0], jvy - l1 * om * tan[i, 1], jvz - l1 * om * tan[i, 2]
            drift = (
                rod[i, 0] * jax
                + rod[i, 1] * jay
                + rod[i, 2] * jaz
                + rx * rx
                + ry * ry
                + rz * rz
                + l1 * om * om * (rod[i, 0] * rad[i, 0] + rod[i, 1] * rad[i, 1] + rod[i, 2] * rad[i, 2])
            ) / gain[i]
            rhs[i] = alpha[s, i] - drift
        _lu_solve(a, piv, rhs, xid)
        vx, vy, vz, wx, wy, wz = xi[0], xi[1], xi[2], xi[3], xi[4], xi[5]
        ax_, ay_, az_, dx, dy, dz = xid[0], xid[1], xid[2], xid[3], xid[4], xid[5]
        # the platform with its payload: the wrench about O that moves it
        m = body[B_MASS]
        cx = rot[s, 0, 0] * body[B_COM] + rot[s, 0, 1] * body[B_COM + 1] + rot[s, 0, 2] * body[B_COM + 2]
        cy = rot[s, 1, 0] * body[B_COM] + rot[s, 1, 1] * body[B_COM + 1] + rot[s, 1, 2] * body[B_COM + 2]
        cz = rot[s, 2, 0] * body[B_COM] + rot[s, 2, 1] * body[B_COM + 1] + rot[s, 2, 2] * body[B_COM + 2]
        t1 = _cross(dx, dy, dz, cx, cy, cz)
        wc = _cross(wx, wy, wz, cx, cy, cz)
        t2 = _cross(wx, wy, wz, wc[0], wc[1], wc[2])
        fx = m * (ax_ + t1[0] + t2[0] - gx)
        fy = m * (ay_ + t1[1] + t2[1] - gy)
        fz = m * (az_ + t1[2] + t2[2] - gz)
        # inertia in base axes: R I R^T
        for r in range(3):
            sw = 0.0
            sd = 0.0
            for c in range(3):
                irc = 0.0
                for p in range(3):
                    for q in range(3):
                        irc += rot[s, r, p] * body[B_INERTIA + 3 * p + q] * rot[s, c, q]
                sw += irc * (wx if c == 0 else wy if c == 1 else wz)
                sd += irc * (dx if c == 0 else dy if c == 1 else dz)
            iw[r] = sw
            idw[r] = sd
        gyro = _cross(wx, wy, wz, iw[0], iw[1], iw[2])
        cf = _cross(cx, cy, cz, fx, fy, fz)
        mx, my, mz = idw[0] + gyro[0] + cf[0], idw[1] + gyro[1] + cf[1], idw[2] + gyro[2] + cf[2]
        for i in range(6):
            l1 = legs[i, LEG_L1] * _MM
            cxa, cya, cza = _cross(wx, wy, wz, arm[i, 0], arm[i, 1], arm[i, 2])
            jvx, jvy, jvz = vx + cxa, vy + cya, vz + cza
            ddx, ddy, ddz = _cross(dx, dy, dz, arm[i, 0], arm[i, 1], arm[i, 2])
            wwx, wwy, wwz = _cross(wx, wy, wz, cxa, cya, cza)
            jax, jay, jaz = ax_ + ddx + wwx, ay_ + ddy + wwy, az_ + ddz + wwz
            om = (rod[i, 0] * jvx + rod[i, 1] * jvy + rod[i, 2] * jvz) / gain[i]
            rx, ry, rz = jvx - l1 * om * tan[i, 0], jvy - l1 * om * tan[i, 1], jvz - l1 * om * tan[i, 2]
            al = (
                rod[i, 0] * jax
                + rod[i, 1] * jay
                + rod[i, 2] * jaz
                + rx * rx
                + ry * ry
                + rz * rz
                + l1 * om * om * (rod[i, 0] * rad[i, 0] + rod[i, 1] * rad[i, 1] + rod[i, 2] * rad[i, 2])
            ) / gain[i]
            tax = l1 * (al * tan[i, 0] - om * om * rad[i, 0])
            tay = l1 * (al * tan[i, 1] - om * om * rad[i, 1])
            taz = l1 * (al * tan[i, 2] - om * om * rad[i, 2])
            lam = model[i, D_ROD_FRACTION]
            mr = model[i, D_ROD_MASS]
            pair = model[i, D_ROD_PAIR]
            rfx = mr * ((1 - lam) * tax + lam * jax - gx)
            rfy = mr * ((1 - lam) * tay + lam * jay - gy)
            rfz = mr * ((1 - lam) * taz + lam * jaz - gz)
            jx, jy, jz = (
                lam * rfx + pair * (jax - tax),
                lam * rfy + pair * (jay - tay),
                lam * rfz + pair * (jaz - taz),
            )
            tx, ty, tz = (
                (1 - lam) * rfx - pair * (jax - tax),
                (1 - lam) * rfy - pair * (jay - tay),
                (1 - lam) * rfz - pair * (jaz - taz),
            )
            fx += jx
            fy += jy
            fz += jz
            aj = _cross(arm[i, 0], arm[i, 1], arm[i, 2], jx, jy, jz)
            mx += aj[0]
            my += aj[1]
            mz += aj[2]
            f[i] = (
                model[i, D_SHAFT] * al
                - model[i, D_CRANK_MOMENT] * (tan[i, 0] * gx + tan[i, 1] * gy + tan[i, 2] * gz)
                + l1 * (tx * tan[i, 0] + ty * tan[i, 1] + tz * tan[i, 2])
            )
        # tau = own + g_i f_i with [n_i; a_i x n_i] f = W (columns): that matrix is J^T diag(g), so
        # g_i f_i = y_i with J^T y = W
        rhs[0], rhs[1], rhs[2], rhs[3], rhs[4], rhs[5] = fx, fy, fz, mx, my, mz
        _lu_solve_t(a, piv, rhs, xi)
        for i in range(6):
            out[s, i] = f[i] + xi[i]
    return -1
