"""Batched inverse kinematics: the one-leg formula of :mod:`.leg` over a pose batch.

Angles come out on each drive range's arc (:func:`.leg.on_arc`), for any
shaft axis (:func:`.leg.crank_plane`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import leg as _k
from . import trig as _t
from .jit import inlined


@numba.njit(cache=True)
def matrices(kind, o, n):
    """Row-major rotation matrices (n, 9); NaN rows for invalid orientations."""
    out = np.empty((n, 9))
    for j in range(n):
        if not _k.pose_matrix(kind, o, j, out[j]):
            out[j, :] = np.nan
    return out


CHUNK = 128  # poses per pass: the pass buffers (about 40 kB) stay in the L1 and L2 caches


@numba.njit(cache=True, nogil=True, error_model="numpy")
def ik_loop(pos, kind, o, legs, planar, theta, status, margin):
    """theta, status, margin (n, 6) <- the IK of each pose row, chunk by chunk; serial, run on row ranges by
    :func:`rss_plan._kernels.in_threads`."""
    n = pos.shape[0]
    flat = o.reshape(o.size)
    for c in range((n + CHUNK - 1) // CHUNK):
        ik_chunk(pos, kind, o, flat, legs, planar, theta, status, margin, c * CHUNK, min(n, (c + 1) * CHUNK))


# Inlined into its one caller in numba's IR (under ik_loop's flags): compiled on its own, its code was optimised
# and compiled to machine code twice, once for itself and once inside ik_loop (a second of compilation).
@numba.njit(inline="always")
def ik_chunk(pos, kind, o, flat, legs, planar, theta, status, margin, j0, j1):
    """:func:`.leg.leg_ik` of poses j0 .. j1 - 1, in passes that vectorise (``flat`` is o raveled).

    The same arithmetic as :func:`.leg.leg_ik` on one pose, bit for bit, in
    passes over the chunk: the sines and cosines of roll-pitch-yaw (one loop
    of :func:`.trig.sincos`), the rotations (one row of ``rot`` per entry)
    and the positions as rows, each leg's atan2 arguments
    (:func:`leg_pass`, from the leg's columns read once) leg by leg, one
    loop of :func:`.trig.atan2` over them, then :func:`.leg.leg_finish`.
    """
    p = j1 - j0
    rot = np.empty((9, p))
    finite = np.empty(p, dtype=np.bool_)
    if kind == 1:
        sc = np.empty((2, 3 * p))
        base = 3 * j0
        for e in range(3 * p):
            sc[0, e], sc[1, e] = _t.sincos_inline(flat[base + e])
        for e in range(3 * p):
            sc[0, e], sc[1, e] = _t.sincos_fix_inline(flat[base + e], sc[0, e], sc[1, e])
        for q in range(p):
            e = 3 * q
            _k.rpy_rows(sc[0, e], sc[1, e], sc[0, e + 1], sc[1, e + 1], sc[0, e + 2], sc[1, e + 2], rot, q)
            finite[q] = True
    else:
        m = np.empty(9)
        for q in range(p):
            finite[q] = _k.pose_matrix(kind, o, j0 + q, m)
            for r in range(9):
                rot[r, q] = m[r]
    ps = np.empty((3, p))  # the positions as rows: loads of pos[j, 0] with stride 3 keep the leg pass scalar
    for q in range(p):
        j = j0 + q
        ps[0, q], ps[1, q], ps[2, q] = pos[j, 0], pos[j, 1], pos[j, 2]
        ok = finite[q] and math.isfinite(pos[j, 0]) and math.isfinite(pos[j, 1]) and math.isfinite(pos[j, 2])
        for r in range(9):
            ok = ok and math.isfinite(rot[r, q])
        finite[q] = ok
    ys = np.empty((6, p))
    xs = np.empty((6, p))
    codes = np.empty((6, p), dtype=np.int64)
    margins = np.empty((6, p))
    for i in range(6):
        r = _k.leg_record(legs, i)
        # two loops: the exact one, without the planar form's calls, vectorises (``planar`` is not a literal
        # argument, so that leg_pass compiles once; inlined, each branch knows its value)
        if planar:
            leg_pass(r, rot, ps, planar, ys[i], xs[i], codes[i], margins[i])
        else:
            leg_pass(r, rot, ps, planar, ys[i], xs[i], codes[i], margins[i])
    for i in range(6):
        for q in range(p):
            xs[i, q] = _t.atan2_inline(ys[i, q], xs[i, q])
    for q in range(p):
        j = j0 + q
        for i in range(6):
            if finite[q]:
                theta[j, i], status[j, i], margin[j, i] = _k.leg_finish(
                    legs, i, xs[i, q], codes[i, q], margins[i, q]
                )
            else:
                theta[j, i], status[j, i], margin[j, i] = math.nan, _k.NON_FINITE, math.nan


@inlined
def leg_pass(r, rot, ps, planar, ys, xs, codes, margins):
    """:func:`.leg.leg_angle_yx` of one leg (its columns ``r``) over a chunk's rotations ``rot`` (9, p) and
    positions ``ps`` (3, p), into the rows ys, xs, codes and margins (p,)."""
    for q in range(ps.shape[1]):
        mq = (
            rot[0, q],
            rot[1, q],
            rot[2, q],
            rot[3, q],
            rot[4, q],
            rot[5, q],
            rot[6, q],
            rot[7, q],
            rot[8, q],
        )
        dx, dy, dz = _k.leg_vector_r(mq, r, ps[0, q], ps[1, q], ps[2, q])
        ys[q], xs[q], codes[q], margins[q] = _k.leg_angle_yx_r(r, dx, dy, dz, planar)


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


@numba.njit(cache=True)
def ik_one_arrays(pos, rpy, legs, planar, theta, status, margin):
    """:func:`ik_one` of a position (3,) and a roll-pitch-yaw (3,) or no rotation (an empty array).

    The single-pose path of :func:`rss_plan.ik` for float arrays: no Python
    numbers to unpack (half its cost), the same kernel.
    """
    kind = rpy.shape[0] // 3  # 1 or 0 as an int64, not a literal: one compiled ik_one for both and ik
    roll, pitch, yaw = (rpy[0], rpy[1], rpy[2]) if kind else (0.0, 0.0, 0.0)
    ik_one(pos[0], pos[1], pos[2], kind, roll, pitch, yaw, legs, planar, theta, status, margin)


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
