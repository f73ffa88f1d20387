"""Single-pose, single-leg numba kernels shared by kinematics, workspace and streaming.

Private. Every function here but :func:`solve6_call` is compiled with
:data:`rss_plan._kernels.jit.inlined`: once, and inlined by LLVM into each
kernel that calls it, so that the arithmetic is the one written here,
operation for operation, wherever it is used. That is what keeps
:func:`rss_plan.analysis.workspace.zone` bit-identical to :func:`rss_plan.kinematics.core.ik`
and the streamer's one-pose IK equal to the core's.

Rotations are flat row-major ``(9,)`` arrays ``m`` (``m[3 r + c] = R[r, c]``).
Legs are rows of :attr:`rss_plan.platform.geometry.Platform.legs`, read through the
``LEG_*`` column constants below. Status codes are those of
:class:`rss_plan.kinematics.core.LegStatus`.

Where a module keeps its own variant of a formula here (the workspace's
cached per-column sums), a one-line comment there says why.

Examples
--------
The one-leg formula is the core's, bit for bit:

>>> import numba
>>> import numpy as np
>>> from rss_plan import Platform, ik
>>> @numba.njit  # the helpers are called from compiled code only
... def first_leg(legs, px, py, pz, roll, pitch, yaw):
...     m = np.empty(9)
...     rpy_matrix(roll, pitch, yaw, m)
...     return leg_ik(legs, 0, *leg_vector(m, legs, 0, px, py, pz), False)
>>> p = Platform.paper()
>>> t, code, margin = first_leg(p.legs, 1.0, 2.0, 250.0, 0.1, -0.05, 0.2)
>>> bool(t == ik(p, [1.0, 2.0, 250.0], [0.1, -0.05, 0.2]).theta[0]), code
(True, 0)
"""

from __future__ import annotations

import math

from . import trig as _t
from .jit import compiled_only, inlined

# LegStatus codes (kinematics.LegStatus; ints here, numba kernels cannot take the enum)
OK, ROD_TOO_SHORT, ROD_TOO_LONG, BELOW_LIMIT, ABOVE_LIMIT, NON_FINITE = range(6)

# Columns of Platform.legs (geometry.Platform packs them in this order): the base joint A,
# the platform joint B~ (platform frame), the crank direction u, the crank's zero direction w
# (e_z by default), the branch sigma, the crank and rod lengths l1, l2, the drive range
# [theta_lo, theta_hi] and its middle (theta is unwrapped about it). Numba reads module-level
# ints as compile-time constants.
(
    LEG_AX,
    LEG_AY,
    LEG_AZ,
    LEG_BX,
    LEG_BY,
    LEG_BZ,
    LEG_UX,
    LEG_UY,
    LEG_UZ,
    LEG_WX,
    LEG_WY,
    LEG_WZ,
    LEG_SIGMA,
    LEG_L1,
    LEG_L2,
    LEG_LO,
    LEG_HI,
    LEG_MID,
) = range(18)
LEG_COLUMNS = 18

TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------------------
# rotations
# ---------------------------------------------------------------------------
@inlined
def rpy_matrix(roll, pitch, yaw, m):
    """m (9,) <- Rz(yaw) Ry(pitch) Rx(roll) (CONVENTIONS), angles in rad."""
    sr, cr = _t.sin_cos(roll)
    sp, cp = _t.sin_cos(pitch)
    sy, cy = _t.sin_cos(yaw)
    rpy_fill(sr, cr, sp, cp, sy, cy, m)


@inlined
def rpy_fill(sr, cr, sp, cp, sy, cy, m):
    """m (9,) <- Rz(yaw) Ry(pitch) Rx(roll) from the sines and cosines of roll, pitch and yaw."""
    m[0] = cy * cp
    m[1] = cy * sp * sr - sy * cr
    m[2] = cy * sp * cr + sy * sr
    m[3] = sy * cp
    m[4] = sy * sp * sr + cy * cr
    m[5] = sy * sp * cr - cy * sr
    m[6] = -sp
    m[7] = cp * sr
    m[8] = cp * cr


@inlined
def rpy_rows(sr, cr, sp, cp, sy, cy, rot, q):
    """rot[:, q] <- :func:`rpy_fill`'s nine entries, the same arithmetic (rot (9, n): one row per entry)."""
    rot[0, q] = cy * cp
    rot[1, q] = cy * sp * sr - sy * cr
    rot[2, q] = cy * sp * cr + sy * sr
    rot[3, q] = sy * cp
    rot[4, q] = sy * sp * sr + cy * cr
    rot[5, q] = sy * sp * cr - cy * sr
    rot[6, q] = -sp
    rot[7, q] = cp * sr
    rot[8, q] = cp * cr


@inlined
def quat_matrix(x, y, z, w, m):
    """m (9,) <- rotation of the quaternion (x, y, z, w) (scipy order, any norm); False if zero or NaN."""
    nn = x * x + y * y + z * z + w * w
    if not nn > 0.0:
        return False
    s = 2.0 / nn
    m[0] = 1.0 - s * (y * y + z * z)
    m[1] = s * (x * y - z * w)
    m[2] = s * (x * z + y * w)
    m[3] = s * (x * y + z * w)
    m[4] = 1.0 - s * (x * x + z * z)
    m[5] = s * (y * z - x * w)
    m[6] = s * (x * z - y * w)
    m[7] = s * (y * z + x * w)
    m[8] = 1.0 - s * (x * x + y * y)
    return True


@inlined
def pose_matrix(kind, o, j, m):
    """m (9,) <- rotation of row j of a PoseBatch orientation array.

    ``kind`` as :attr:`rss_plan.kinematics.poses.PoseBatch.kind`: 0 none (identity),
    1 rpy (n, 3), 2 quaternion (n, 4), 3 matrix (n, 9). False if invalid.
    """
    if kind == 0:
        m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8] = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        return True
    if kind == 1:
        rpy_matrix(o[j, 0], o[j, 1], o[j, 2], m)
        return True
    if kind == 2:
        return quat_matrix(o[j, 0], o[j, 1], o[j, 2], o[j, 3], m)
    for q in range(9):
        m[q] = o[j, q]
    return True


@inlined
def matrix_rpy(m):
    """(roll, pitch, yaw) [rad] of a rotation m (9,), pitch clipped into [-pi/2, pi/2]."""
    return math.atan2(m[7], m[8]), math.asin(min(1.0, max(-1.0, -m[6]))), math.atan2(m[3], m[0])


@inlined
def rotate_by(m, kx, ky, kz, angle):
    """m (9,) <- Rot(k, angle) m: the rotation about the unit axis k (Rodrigues) applied on the left."""
    c, s, v = math.cos(angle), math.sin(angle), 1.0 - math.cos(angle)
    e0, e1, e2 = c + kx * kx * v, kx * ky * v - kz * s, kx * kz * v + ky * s
    e3, e4, e5 = ky * kx * v + kz * s, c + ky * ky * v, ky * kz * v - kx * s
    e6, e7, e8 = kz * kx * v - ky * s, kz * ky * v + kx * s, c + kz * kz * v
    m0, m1, m2, m3, m4, m5, m6, m7, m8 = m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]
    m[0] = e0 * m0 + e1 * m3 + e2 * m6
    m[1] = e0 * m1 + e1 * m4 + e2 * m7
    m[2] = e0 * m2 + e1 * m5 + e2 * m8
    m[3] = e3 * m0 + e4 * m3 + e5 * m6
    m[4] = e3 * m1 + e4 * m4 + e5 * m7
    m[5] = e3 * m2 + e4 * m5 + e5 * m8
    m[6] = e6 * m0 + e7 * m3 + e8 * m6
    m[7] = e6 * m1 + e7 * m4 + e8 * m7
    m[8] = e6 * m2 + e7 * m5 + e8 * m8


# ---------------------------------------------------------------------------
# one leg: inverse kinematics (CONVENTIONS "Inverse kinematics")
# ---------------------------------------------------------------------------
@inlined
def joint_arm(m, legs, i):
    """R B~_i [mm]: the platform joint of leg i relative to O, in the base frame."""
    bx, by, bz = legs[i, LEG_BX], legs[i, LEG_BY], legs[i, LEG_BZ]
    return (
        m[0] * bx + m[1] * by + m[2] * bz,
        m[3] * bx + m[4] * by + m[5] * bz,
        m[6] * bx + m[7] * by + m[8] * bz,
    )


@inlined
def leg_vector(m, legs, i, px, py, pz):
    """d = B_i - A_i = R B~_i + O - A_i [mm] at the pose (O, m)."""
    return leg_vector_r(m, legs[i], px, py, pz)


@inlined
def leg_record(legs, i):
    """Leg i's columns as a tuple of :data:`LEG_COLUMNS` numbers, for the ``*_r`` forms below.

    Read once before a loop over poses, they are constants of the loop. Read
    from ``legs`` inside it, they are loads the compiler cannot move out past
    the loop's stores, and the loop does not vectorise.
    """
    return (
        legs[i, 0],
        legs[i, 1],
        legs[i, 2],
        legs[i, 3],
        legs[i, 4],
        legs[i, 5],
        legs[i, 6],
        legs[i, 7],
        legs[i, 8],
        legs[i, 9],
        legs[i, 10],
        legs[i, 11],
        legs[i, 12],
        legs[i, 13],
        legs[i, 14],
        legs[i, 15],
        legs[i, 16],
        legs[i, 17],
    )


@inlined
def leg_vector_r(m, r, px, py, pz):
    """:func:`leg_vector` of one leg's columns ``r`` (a row of ``legs`` or its :func:`leg_record`)."""
    bx, by, bz = r[LEG_BX], r[LEG_BY], r[LEG_BZ]
    dx = m[0] * bx + m[1] * by + m[2] * bz + px - r[LEG_AX]
    dy = m[3] * bx + m[4] * by + m[5] * bz + py - r[LEG_AY]
    dz = m[6] * bx + m[7] * by + m[8] * bz + pz - r[LEG_AZ]
    return dx, dy, dz


@inlined
def closure_k(dd, l1, l2):
    """k = (|d|^2 + l1^2 - l2^2) / (2 l1) [mm], from dd = |d|^2."""
    return (dd + l1 * l1 - l2 * l2) / (2.0 * l1)


@inlined
def crank_plane(legs, i, dx, dy, dz):
    """(a, b) = (d . u_i, d . w_i) [mm]: d in leg i's crank plane.

    Written so that with the default w = e_z and a horizontal u it is the
    CONVENTIONS ``(dx ux + dy uy, dz)`` bit for bit (no terms in zeros added).
    """
    return crank_plane_r(legs[i], dx, dy, dz)


@inlined
def crank_plane_r(r, dx, dy, dz):
    """:func:`crank_plane` of one leg's columns ``r`` (see :func:`leg_vector_r`)."""
    a = dx * r[LEG_UX] + dy * r[LEG_UY]
    uz = r[LEG_UZ]
    if uz != 0.0:
        a += dz * uz
    b = dz * r[LEG_WZ]
    wx, wy = r[LEG_WX], r[LEG_WY]
    if wx != 0.0 or wy != 0.0:
        b += dx * wx + dy * wy
    return a, b


@inlined
def on_arc(t, mid):
    """The angle t [rad] (in (-pi, pi]) on the drive range's own unwrapping: ``mid + wrap(t - mid)``.

    ``mid`` is the middle of the range (``LEG_MID``); the result differs from
    t by a multiple of 2 pi and lies in (mid - pi, mid + pi]. t itself where
    mid is 0 (every range symmetric about 0); NaN stays NaN.
    """
    if mid != 0.0:  # t - mid lies in (-3 pi, 3 pi]: at most two turns
        if t - mid > math.pi:
            t -= TWO_PI
            if t - mid > math.pi:
                t -= TWO_PI
        elif t - mid <= -math.pi:
            t += TWO_PI
            if t - mid <= -math.pi:
                t += TWO_PI
    return t


@inlined
def branch_yx(a, b, k, sigma, q):
    """(y, x) with theta = atan2(y, x) = atan2(a, b) - sigma acos(k / rho), q = sqrt(rho^2 - k^2)."""
    return a * k - sigma * b * q, b * k + sigma * a * q


@inlined
def open_status(k):
    """Status of a leg that does not close (q^2 < 0): ROD_TOO_SHORT for k > 0, else ROD_TOO_LONG."""
    return ROD_TOO_SHORT if k > 0.0 else ROD_TOO_LONG


@inlined
def limit_status(t, lo, hi):
    """Status of a leg that closes at angle t [rad] against its drive range [lo, hi].

    NON_FINITE for a NaN t: a pose so far out (beyond about 1e154 mm) that
    |d|^2 overflows gives inf - inf on the way, never an angle within limits.
    """
    if t < lo:
        return BELOW_LIMIT
    if t > hi:
        return ABOVE_LIMIT
    return OK if t == t else NON_FINITE


@inlined
def leg_ik(legs, i, dx, dy, dz, planar):
    """(theta [rad], status, closure margin rho - |k| [mm]) of leg i with d = (dx, dy, dz).

    theta is on the drive range's unwrapping (:func:`on_arc`), NaN where the
    leg does not close. ``planar`` is the paper's
    form (rho = |d|, eqs. (7)-(8)) in place of the exact one. Non-finite
    intermediate results (|d|^2 overflowing) give NaN, NON_FINITE, NaN.
    It is :func:`leg_angle_yx`, then the atan2, then :func:`leg_finish`: the
    batch kernel runs the three as separate passes over a chunk of poses, so
    that its atan2 loop vectorises.
    """
    y, x, code, margin = leg_angle_yx(legs, i, dx, dy, dz, planar)
    return leg_finish(legs, i, _t.atan2(y, x), code, margin)


@inlined
def leg_angle_yx(legs, i, dx, dy, dz, planar):
    """(y, x, code, margin): theta = atan2(y, x) before its arc, and the leg's status if already known.

    ``code`` is -1 where the leg closes (its status then depends on theta:
    :func:`leg_finish`), else :func:`open_status` (y and x are then NaN).
    Without branches but the planar one, so that a loop of it vectorises.
    """
    return leg_angle_yx_r(legs[i], dx, dy, dz, planar)


@inlined
def leg_angle_yx_r(r, dx, dy, dz, planar):
    """:func:`leg_angle_yx` of one leg's columns ``r`` (see :func:`leg_vector_r`)."""
    sigma, l1, l2 = r[LEG_SIGMA], r[LEG_L1], r[LEG_L2]
    dd = dx * dx + dy * dy + dz * dz
    k = closure_k(dd, l1, l2)
    a, b = crank_plane_r(r, dx, dy, dz)
    rho2 = dd if planar else a * a + b * b
    q2 = rho2 - k * k
    margin = math.sqrt(rho2) - abs(k)
    code = open_status(k) if q2 < 0.0 else -1
    if planar:
        y, x = _t.sincos(_t.atan2(a, b) - sigma * math.acos(k / math.sqrt(rho2)))
        return y, x, code, margin
    y, x = branch_yx(a, b, k, sigma, math.sqrt(q2))  # NaN where q2 < 0
    return y, x, code, margin


@inlined
def leg_finish(legs, i, t, code, margin):
    """(theta, status, margin) of leg i from t = atan2(y, x) and :func:`leg_angle_yx`'s code and margin."""
    if code >= 0:
        return math.nan, code, margin
    t = on_arc(t, legs[i, LEG_MID])
    status = limit_status(t, legs[i, LEG_LO], legs[i, LEG_HI])
    if status == NON_FINITE:
        return math.nan, status, math.nan
    return t, status, margin


# ---------------------------------------------------------------------------
# forward kinematics pieces (Newton on the six rod closures)
# ---------------------------------------------------------------------------
@inlined
def rod_row(legs, i, m, px, py, pz, tx, ty, tz, jac):
    """Closure |B_i - C_i| - l2 [mm] of leg i, its Jacobian row into jac[i] and R B~_i.

    C_i = (tx, ty, tz) is the crank tip; the row is (u, R B~_i x u) with u the
    unit rod direction, so that d(closure) = jac[i] . (dO, dw).
    Returns (closure, ax, ay, az).
    """
    ax, ay, az = joint_arm(m, legs, i)
    rx, ry, rz = ax + px - tx, ay + py - ty, az + pz - tz
    length = math.sqrt(rx * rx + ry * ry + rz * rz)
    ux, uy, uz = rx / length, ry / length, rz / length
    jac[i, 0], jac[i, 1], jac[i, 2] = ux, uy, uz
    jac[i, 3], jac[i, 4], jac[i, 5] = ay * uz - az * uy, az * ux - ax * uz, ax * uy - ay * ux
    return length - legs[i, LEG_L2], ax, ay, az


@inlined
def step_scale(step):
    """(scale, |dp|, |dw|) of a Newton step (dp [mm], dw [rad]) capped at 20 mm and 0.3 rad.

    The cap keeps a far guess from flying off to another assembly mode.
    """
    dp = math.sqrt(step[0] ** 2 + step[1] ** 2 + step[2] ** 2)
    dw = math.sqrt(step[3] ** 2 + step[4] ** 2 + step[5] ** 2)
    return min(1.0, 20.0 / (dp + 1e-300), 0.3 / (dw + 1e-300)), dp, dw


@inlined
def copy_into(dst, src):
    """dst[:] = src, for 1-d arrays of one length, as a loop.

    numba's slice assignment of an array compiles its shape-mismatch error
    (a formatted message: about 4 s of compilation with an empty cache).
    """
    for q in range(dst.shape[0]):
        dst[q] = src[q]


@inlined
def solve6(a, rhs, x, tiny):
    """Solve a (6, 6) x = rhs by Gaussian elimination with partial pivoting; return det(a).

    a and rhs are overwritten. Returns 0.0 (x not written) as soon as a pivot
    is not larger than ``tiny`` in magnitude.
    """
    det = 1.0
    for c in range(6):
        p = c
        for r in range(c + 1, 6):  # (re-reading |a[p, c]| compiles faster than keeping it in a variable)
            if abs(a[r, c]) > abs(a[p, c]):
                p = r
        if not abs(a[p, c]) > tiny:
            return 0.0
        if p != c:
            det = -det
            for q in range(6):
                a[c, q], a[p, q] = a[p, q], a[c, q]
            rhs[c], rhs[p] = rhs[p], rhs[c]
        det *= a[c, c]
        for r in range(c + 1, 6):
            f = a[r, c] / a[c, c]
            for q in range(c, 6):
                a[r, q] -= f * a[c, q]
            rhs[r] -= f * rhs[c]
    for c in range(5, -1, -1):
        s = rhs[c]
        for q in range(c + 1, 6):
            s -= a[c, q] * x[q]
        x[c] = s / a[c, c]
    return det


@inlined
def crank_tip(legs, i, st, ct):
    """C_i = A_i + l1 (sin(theta) u_i + cos(theta) w_i) [mm], from st, ct = sin, cos of theta.

    (The x and y terms in w come last, so that with w = e_z they add exact zeros.)
    """
    l1 = legs[i, LEG_L1]
    return (
        legs[i, LEG_AX] + l1 * st * legs[i, LEG_UX] + l1 * ct * legs[i, LEG_WX],
        legs[i, LEG_AY] + l1 * st * legs[i, LEG_UY] + l1 * ct * legs[i, LEG_WY],
        legs[i, LEG_AZ] + l1 * (st * legs[i, LEG_UZ] + ct * legs[i, LEG_WZ]),
    )


@inlined
def crank_rod(legs, i, dx, dy, dz):
    """(a, b, |k| / rho) of leg i with d = (dx, dy, dz): the crank-rod angle's one formula.

    With psi = acos(k / rho) the angle between crank and rod seen from the
    crank plane, ``min(psi, pi - psi) = acos(|k| / rho)``: zero where crank and
    rod are aligned. ``|k| / rho > 1`` where the leg does not close.
    """
    k = closure_k(dx * dx + dy * dy + dz * dz, legs[i, LEG_L1], legs[i, LEG_L2])
    a, b = crank_plane(legs, i, dx, dy, dz)
    return a, b, abs(k) / math.sqrt(a * a + b * b)


@compiled_only(error_model="numpy")
def solve6_call(a, rhs, x, tiny):
    """:func:`solve6` as an ordinary call, not inlined: inlined twice into the
    streamer's FK chain loop it makes that loop about 25 % slower."""
    return solve6(a, rhs, x, tiny)
