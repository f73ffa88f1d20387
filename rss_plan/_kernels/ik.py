"""Batched inverse kinematics: the one-leg formula of :mod:`.leg` over a pose batch.

Angles come out on each drive range's arc (:func:`.leg.on_arc`), for any
shaft axis (:func:`.leg.crank_plane`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import leg as _k
from . import parallel_twin


@numba.njit(cache=True)
def matrices(kind, o, n):
    """Row-major rotation matrices (n, 9); NaN rows for invalid orientations."""
    out = np.empty((n, 9))
    for j in range(n):
        if not _k.pose_matrix(kind, o, j, out[j]):
            out[j, :] = np.nan
    return out


def ik_loop(pos, kind, o, legs, planar, theta, status, margin):
    n = pos.shape[0]
    for j in numba.prange(n):
        m = np.empty(9)
        ok = _k.pose_matrix(kind, o, j, m)
        px, py, pz = pos[j, 0], pos[j, 1], pos[j, 2]
        finite = ok and math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)
        for q in range(9):
            finite = finite and math.isfinite(m[q])
        if not finite:
            for i in range(6):
                theta[j, i] = np.nan
                margin[j, i] = np.nan
                status[j, i] = _k.NON_FINITE
            continue
        for i in range(6):
            dx, dy, dz = _k.leg_vector(m, legs, i, px, py, pz)
            theta[j, i], status[j, i], margin[j, i] = _k.leg_ik(legs, i, dx, dy, dz, planar)


ik_serial = numba.njit(cache=True)(ik_loop)


@numba.njit(cache=True)
def ik_one(px, py, pz, kind, roll, pitch, yaw, legs, planar, theta, status, margin):
    """:func:`ik_loop` of one pose given as numbers (``kind`` 0: no rotation, 1: roll, pitch, yaw), into (6,)
    rows.

    The same formulas in the same order, for the single-pose path of
    :func:`rss_plan.ik`: no pose batch to build, six scalars to pass.
    """
    m = np.empty(9)
    if kind == 0:
        m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8] = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    else:
        _k.rpy_matrix(roll, pitch, yaw, m)
    finite = math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)
    for q in range(9):
        finite = finite and math.isfinite(m[q])
    if not finite:
        for i in range(6):
            theta[i] = np.nan
            margin[i] = np.nan
            status[i] = _k.NON_FINITE
        return
    for i in range(6):
        dx, dy, dz = _k.leg_vector(m, legs, i, px, py, pz)
        theta[i], status[i], margin[i] = _k.leg_ik(legs, i, dx, dy, dz, planar)


ik_parallel = numba.njit(cache=True, parallel=True)(parallel_twin(ik_loop))  # its own cache entry


@numba.njit(cache=True)
def crank_rod_angles(pos, kind, o, legs, out):
    """out (n, 6) <- each leg's crank-rod angle min(psi, pi - psi) [rad] (:func:`.leg.crank_rod`).

    0 where the leg does not close (|k| > rho); NaN for an invalid pose.
    """
    m = np.empty(9)
    for j in range(pos.shape[0]):
        ok = _k.pose_matrix(kind, o, j, m)
        for i in range(6):
            if not ok:
                out[j, i] = np.nan
                continue
            dx, dy, dz = _k.leg_vector(m, legs, i, pos[j, 0], pos[j, 1], pos[j, 2])
            _, _, ratio = _k.crank_rod(legs, i, dx, dy, dz)
            out[j, i] = math.acos(min(1.0, ratio))
