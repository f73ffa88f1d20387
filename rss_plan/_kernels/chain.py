"""The streaming guard's kernels: warm-started FK along drive configurations, one-pose IK and drive rates."""

from __future__ import annotations

import math

import numba
import numpy as np

from . import fk as _kf
from . import leg as _k
from . import singular as _ks
from .jit import compiled_only, inlined
from .leg import LEG_AX, LEG_AY, LEG_AZ, LEG_L1, LEG_SIGMA, LEG_UX, LEG_UY, LEG_UZ, LEG_WX, LEG_WY, LEG_WZ

# Parameters of chain, packed in one array (a numba call costs per argument).
P_LENGTH, P_TOL, P_SAMPLE_TOL, P_MAX_ITER, P_COS_CRANK, P_PLATFORM, P_SIGN, P_ALL_POSES = range(8)
# Items of the chain's state (chain_start): the position, the last two good positions, the rotation (row-major
# (9,)), the margins of the last good row, then scratch.
POS, POS1, POS2, ROT, MARGINS = range(5)


@numba.njit(cache=True, error_model="numpy")
def chain(legs, thetas, pose0, params, out_pose, out_margins):
    """Warm-started forward kinematics along drive configurations ``thetas`` (n, 6).

    ``params`` holds (see ``P_*``): the characteristic length [mm], the
    closure tolerance of the last configuration and of the others [mm] (the
    others only need to show that they assemble: the margins keep Newton
    well conditioned), the Newton iterations per configuration, the cosine
    of the smallest crank-rod margin, the smallest platform margin, the
    determinant sign to keep (0 for any) and whether every pose is wanted.

    Returns ``(first_bad, status, sign)``: the index of the first configuration
    that fails (-1 when none does), its ConfigStatus code, and the sign of the
    rod wrench determinant at the last good one. ``out_pose[s]`` gets x, y, z,
    roll, pitch, yaw (every good row when asked, else the last row only) and
    ``out_margins[s]`` the crank-rod and platform margins of each good row.

    Each configuration is one :func:`chain_row`; it stays a kernel of its own
    so that a cycle costs one numba call, not a Python-level fk call per
    configuration.
    """
    n = thetas.shape[0]
    tol, sample_tol = params[P_TOL], params[P_SAMPLE_TOL]
    all_poses = params[P_ALL_POSES] != 0.0
    sign = params[P_SIGN]
    state = chain_start(pose0)
    for s in range(n):
        code, sign = chain_row(legs, thetas[s], s, tol if s == n - 1 else sample_tol, params, sign, state)
        if code != 0:
            return s, code, sign
        if all_poses or s == n - 1:
            chain_pose(state, out_pose[s])
        out_margins[s, 0], out_margins[s, 1] = state[MARGINS][0], state[MARGINS][1]
    return -1, 0, sign


@compiled_only()
def chain_start(pose0):
    """The state of a chain that starts at ``pose0`` (6,) (x, y, z, roll, pitch, yaw)."""
    p = pose0[:3].copy()
    rot = np.empty(9)
    _k.rpy_matrix(pose0[3], pose0[4], pose0[5], rot)
    return (
        p,
        p.copy(),
        p.copy(),
        rot,
        np.empty(2),
        np.empty((6, 3)),
        np.empty((6, 3)),
        np.empty((6, 6)),
        np.empty((6, 6)),
        np.empty(6),
        np.empty(6),
        np.empty(6),
        np.empty(6),
    )


@inlined
def chain_pose(state, out):
    """The pose of the chain's last good row into ``out`` (6,): x, y, z, roll, pitch, yaw."""
    p = state[POS]
    out[0], out[1], out[2] = p[0], p[1], p[2]
    out[3], out[4], out[5] = _k.matrix_rpy(state[ROT])


@compiled_only(error_model="numpy")
def chain_row(legs, theta, s, tol_s, params, sign, state):
    """Row ``s`` (counted from the chain's start) of the chain: configuration ``theta`` (6,) to ``tol_s`` [mm].

    Newton (:func:`rss_plan._kernels.fk.newton`, also behind
    :func:`rss_plan.kinematics.core.fk`) from a start predicted from the two
    good poses before, then the branch, the margins and the determinant sign
    (``sign`` to keep, 0 for any). Returns ``(code, sign)``: the ConfigStatus
    code (0 when the row is good; the state then holds its pose and margins)
    and the sign at the last good row.
    """
    length, max_iter = params[P_LENGTH], int(params[P_MAX_ITER])
    cos_crank, min_platform = params[P_COS_CRANK], params[P_PLATFORM]
    p, p1, p2, rot, margins, tips, arm, jac, work, f, step, sn, cs = state
    if s >= 2:
        for q in range(3):
            p[q] = 2.0 * p1[q] - p2[q]
    for i in range(6):
        th = theta[i]
        if not math.isfinite(th):
            return 6, sign
        st, ct = math.sin(th), math.cos(th)
        sn[i], cs[i] = st, ct
        tips[i, 0], tips[i, 1], tips[i, 2] = _k.crank_tip(legs, i, st, ct)
    res, _ = _kf.newton(legs, tips, p, rot, tol_s, max_iter, 0.0, jac, work, f, step, arm)
    if not res <= tol_s:
        return 1, sign
    # Branch and crank-rod margin, without trigonometry: with phi the angle
    # of B - A in the crank plane, theta = phi - sigma psi and psi in (0, pi),
    # so sigma (a cos(theta) - b sin(theta)) = rho sin(psi) > 0 on the branch;
    # psi's margin min(psi, pi - psi) >= m  <=>  |k| / rho <= cos(m).
    worst = 0.0
    for i in range(6):
        a, b, ratio = _k.crank_rod(
            legs,
            i,
            arm[i, 0] + p[0] - legs[i, LEG_AX],
            arm[i, 1] + p[1] - legs[i, LEG_AY],
            arm[i, 2] + p[2] - legs[i, LEG_AZ],
        )
        if legs[i, LEG_SIGMA] * (a * cs[i] - b * sn[i]) <= 0.0:
            return 2, sign
        worst = max(worst, ratio)
    # Platform margin: Hadamard ratio of the rod wrench matrix (moments / length).
    ratio, det = _ks.wrench_ratio(jac, length, work, f, step)
    if worst > cos_crank:
        return 3, sign
    if ratio < min_platform:
        return 4, sign
    sg = 1.0 if det > 0.0 else -1.0
    if sign != 0.0 and sg != sign:
        return 5, sign
    # Re-orthonormalise (Gram-Schmidt on the columns) against rounding drift.
    n0 = math.sqrt(rot[0] ** 2 + rot[3] ** 2 + rot[6] ** 2)
    for c in range(3):
        rot[3 * c] /= n0
    d01 = rot[0] * rot[1] + rot[3] * rot[4] + rot[6] * rot[7]
    for c in range(3):
        rot[3 * c + 1] -= d01 * rot[3 * c]
    n1 = math.sqrt(rot[1] ** 2 + rot[4] ** 2 + rot[7] ** 2)
    for c in range(3):
        rot[3 * c + 1] /= n1
    rot[2] = rot[3] * rot[7] - rot[6] * rot[4]
    rot[5] = rot[6] * rot[1] - rot[0] * rot[7]
    rot[8] = rot[0] * rot[4] - rot[3] * rot[1]
    margins[0] = math.acos(min(1.0, worst))
    margins[1] = ratio
    for q in range(3):
        p2[q] = p1[q]
        p1[q] = p[q]
    return 0, sg


@numba.njit(cache=True, error_model="numpy")
def pose_ik(legs, pose, theta, status):
    """Inverse kinematics of one finite pose, exactly as :func:`rss_plan.ik` (its LegStatus codes).

    Returns True when every leg is OK. (The core function validates and
    broadcasts batches; this is its kernel's formula (``_kernels.leg_ik``)
    for the one pose a target is, about ten times cheaper per call. Tests
    hold the two equal.)
    """
    m = np.empty(9)
    _k.rpy_matrix(pose[3], pose[4], pose[5], m)
    ok = True
    for i in range(6):
        dx, dy, dz = _k.leg_vector(m, legs, i, pose[0], pose[1], pose[2])
        t, code, _ = _k.leg_ik(legs, i, dx, dy, dz, False)
        theta[i] = t
        status[i] = code
        ok = ok and code == _k.OK
    return ok


@compiled_only(error_model="numpy")
def drive_rates(legs, theta, pose, twist, out):
    """omega = J @ [v; w] at a pose whose drive angles are theta (paper branch)."""
    m = np.empty(9)
    _k.rpy_matrix(pose[3], pose[4], pose[5], m)
    for i in range(6):
        ax, ay, az = _k.joint_arm(m, legs, i)
        st, ct = math.sin(theta[i]), math.cos(theta[i])
        cx, cy, cz = _k.crank_tip(legs, i, st, ct)
        l1 = legs[i, LEG_L1]
        nx, ny, nz = ax + pose[0] - cx, ay + pose[1] - cy, az + pose[2] - cz
        # dC/dtheta = l1 (cos theta u - sin theta w)
        tx = l1 * ct * legs[i, LEG_UX] - l1 * st * legs[i, LEG_WX]
        ty = l1 * ct * legs[i, LEG_UY] - l1 * st * legs[i, LEG_WY]
        tz = l1 * (ct * legs[i, LEG_UZ] - st * legs[i, LEG_WZ])
        gain = nx * tx + ny * ty + nz * tz
        mx, my, mz = ay * nz - az * ny, az * nx - ax * nz, ax * ny - ay * nx
        out[i] = (
            nx * twist[0] + ny * twist[1] + nz * twist[2] + mx * twist[3] + my * twist[4] + mz * twist[5]
        ) / gain


@numba.njit(cache=True, error_model="numpy")
def target(legs, pose, twist, params, theta, status, omega, out_pose, out_margins):
    """A pose target in one call: IK, the assembly check at it and its drive rates.

    Returns ``(ik_ok, first_bad, code, sign)`` as :func:`pose_ik` and :func:`chain`.
    """
    if not pose_ik(legs, pose, theta, status):
        return False, -1, 0, 0.0
    bad, code, sign = chain(legs, theta.reshape(1, 6), pose, params, out_pose, out_margins)
    if bad >= 0:
        return True, bad, code, sign
    drive_rates(legs, theta, pose, twist, omega)
    return True, -1, 0, sign
