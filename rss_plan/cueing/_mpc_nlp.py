"""The MPC's CasADi pieces: the exact IK and felt motion of one node, and the QP solver. The cueing package's only casadi importer.

One node of the horizon is the platform's pose deviation ``q`` from the
neutral pose (x, y, z [m], roll, pitch, yaw [rad]), its rate ``qd`` and the
input ``u`` (its second derivative). :func:`node_function` gives, in CasADi
SX and for every leg i (CONVENTIONS "Inverse kinematics", any crank plane):

- ``theta_i = atan2(a, b) - sigma_i acos(k / rho)`` [rad] (the raw angle;
  the caller puts it on the drive range's arc, a multiple of 2 pi that does
  not change a derivative),
- ``k / rho`` (its magnitude at most cos(crank-rod margin) keeps the leg
  closed and away from the crank-rod singularity),
- ``theta_dot = d theta / d q . qd`` and ``theta_ddot`` (exact, by forward
  derivatives of the IK),
- the felt specific force ``R^T (a_O - g)`` [m/s^2] and the body angular
  velocity from the roll-pitch-yaw rates [rad/s] (CONVENTIONS "Motion cueing"),

stacked as 36 outputs, and their Jacobian with respect to ``(q, qd, u)``
(36 x 18); the function is mapped over the horizon's nodes. The QP is
qpOASES through ``casadi.conic`` on dense matrices (its hot start reuses the
previous working set when called again with the same structure).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = [
    "OUT_THETA",
    "OUT_RATIO",
    "OUT_FELT",
    "N_OUT",
    "node_function",
    "qp_builder",
    "qp_solver",
    "qp_solve",
]

GRAVITY = 9.80665

OUT_THETA, OUT_RATIO, OUT_FELT = slice(0, 6), slice(6, 12), slice(12, 18)
N_OUT = 18
_RATIO_CLAMP = 0.9999


def _rotation(r, p, y):
    cr, sr, cp, sp, cy, sy = ca.cos(r), ca.sin(r), ca.cos(p), ca.sin(p), ca.cos(y), ca.sin(y)
    return ca.vertcat(
        ca.horzcat(cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        ca.horzcat(sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        ca.horzcat(-sp, cp * sr, cp * cr),
    )


def node_function(legs: np.ndarray, neutral: np.ndarray) -> ca.Function:
    """The node function ``(q, qd, u) -> (y (18,), J (18 x 18))`` (module docstring), CasADi SX.

    Parameters
    ----------
    legs : ndarray, shape (6, 18)
        :attr:`rss_plan.Platform.legs` (columns ``rss_plan._kernels.leg.LEG_*``).
    neutral : ndarray, shape (6,)
        The neutral pose (x, y, z [mm], roll, pitch, yaw [rad]) the deviations are about.

    Returns
    -------
    casadi.Function
        ``y`` the outputs (``OUT_*`` rows), ``J`` their Jacobian with respect to ``(q, qd, u)``.
    """
    q = ca.SX.sym("q", 6)
    qd = ca.SX.sym("qd", 6)
    u = ca.SX.sym("u", 6)
    pos = ca.DM(neutral[:3]) + 1000.0 * q[:3]  # mm
    roll, pitch, yaw = neutral[3] + q[3], neutral[4] + q[4], neutral[5] + q[5]
    R = _rotation(roll, pitch, yaw)
    theta, ratio = [], []
    for i in range(6):
        A = ca.DM(legs[i, 0:3])
        Bt = ca.DM(legs[i, 3:6])
        uvec, wvec = legs[i, 6:9], legs[i, 9:12]
        sigma, l1, l2 = float(legs[i, 12]), float(legs[i, 13]), float(legs[i, 14])
        d = R @ Bt + pos - A
        dd = ca.dot(d, d)
        k = (dd + l1 * l1 - l2 * l2) / (2.0 * l1)
        a = ca.dot(d, ca.DM(uvec))
        b = ca.dot(d, ca.DM(wvec))
        rho = ca.sqrt(a * a + b * b)
        # acos clamped: a nominal node past closure still linearises (its ratio row pulls it back)
        theta.append(ca.atan2(a, b) - sigma * ca.acos(ca.fmin(ca.fmax(k / rho, -_RATIO_CLAMP), _RATIO_CLAMP)))
        ratio.append(k / rho)
    force = R.T @ (u[:3] + ca.DM([0.0, 0.0, GRAVITY]))
    rr, pr, yr = qd[3], qd[4], qd[5]
    angular = ca.vertcat(
        rr - ca.sin(pitch) * yr,
        ca.cos(roll) * pr + ca.sin(roll) * ca.cos(pitch) * yr,
        -ca.sin(roll) * pr + ca.cos(roll) * ca.cos(pitch) * yr,
    )
    y = ca.vertcat(*theta, *ratio, force, angular)
    jac = ca.jacobian(y, ca.vertcat(q, qd, u))
    return ca.Function("mpc_node", [q, qd, u], [y, jac])


def _dm(a) -> ca.DM:
    """A constant as a DM without its structural zeros (the products skip them)."""
    return ca.sparsify(ca.DM(np.asarray(a, dtype=float)))


def qp_builder(node: ca.Function, c: dict) -> ca.Function:
    """The condensed QP of one real-time iteration as a CasADi function of the cycle's data.

    Parameters
    ----------
    node : casadi.Function
        :func:`node_function`.
    c : dict
        The constants of :class:`rss_plan.cueing.mpc.MPCCueing` (names there):
        the maps from the block inputs to the points' q, qd, u (``mq``, ``mv``, ``mu``,
        each (6 P, 6 M), and their affine parts ``aq``, ``av`` (6 P, 12) from
        (q0, qd0) and ``bq``, ``bv`` (6 P, 6 N) from the nominal inputs), the point indices of the
        felt errors and of the drive angles, the vestibular Toeplitz map and weights, the constant
        Hessian and gradient maps, bounds and the finite-difference stencils.

    Returns
    -------
    casadi.Function
        ``build(p) -> (H, g, A, lba, uba, lbx, ubx)``, ``p`` as ``c["layout"]``.
    """
    n, nz, m = c["N"], c["nz"], c["M"]
    p = ca.MX.sym("p", c["n_param"])
    off = 0

    def take(size):
        nonlocal off
        piece = p[off : off + size]
        off += size
        return piece

    q0, qd0, u_last, z0 = take(6), take(6), take(6), take(nz)
    theta_now, theta_prev = take(6), take(6)
    vehicle, ubar = take(6 * n), take(6 * n)
    x0 = ca.vertcat(q0, qd0)
    qs = _dm(c["aq"]) @ x0 + _dm(c["bq"]) @ ubar  # (6 P)
    vs = _dm(c["av"]) @ x0 + _dm(c["bv"]) @ ubar
    us = _dm(c["bu"]) @ ubar
    points = c["P"]
    Q = ca.reshape(qs, 6, points)
    V = ca.reshape(vs, 6, points)
    U = ca.reshape(us, 6, points)
    mapped = node.map(points, "serial")
    Y, J = mapped(Q, V, U)
    # per-point Jacobians times the constant maps of the block inputs
    jblocks = ca.horzsplit(J, 18)
    jbd = ca.diagcat(*jblocks)  # (18 P, 18 P)
    G = jbd @ _dm(c["mall"])  # (18 P, 6 M): row 18 i + o is output o at point i
    y = ca.vec(Y)
    rows_f = c["rows_felt"]  # indices into 18 P, the felt errors at nodes 0..N-1, in node-major order
    e_bar = y[rows_f] - (vehicle + _dm(c["gravity_rows"]))
    Ge = G[rows_f, :]
    T = _dm(c["T"])
    sv, sr = _dm(c["sqrt_w_ves"]), _dm(c["sqrt_w_raw"])
    r_ves = sv * (T @ e_bar + _dm(c["psi"]) @ z0)
    g_ves = ca.repmat(sv, 1, 6 * m) * (T @ Ge)
    r_raw = sr * e_bar
    g_raw = ca.repmat(sr, 1, 6 * m) * Ge
    H = g_ves.T @ g_ves + g_raw.T @ g_raw + _dm(c["h_const"])
    grad = g_ves.T @ r_ves + g_raw.T @ r_raw
    grad += _dm(c["g_u"]) @ ubar + _dm(c["g_ulast"]) @ u_last + _dm(c["g_x0"]) @ x0
    # drive angles on their arcs, at the points after now
    rows_t = c["rows_theta"]
    mid = _dm(c["mid_rows"])
    theta = mid + ca.atan2(ca.sin(y[rows_t] - mid), ca.cos(y[rows_t] - mid))
    Gt = G[rows_t, :]
    ratio = y[c["rows_ratio"]]
    Gr = G[c["rows_ratio"], :]
    # finite differences: history (theta_prev, theta_now) then the points (t + dt, t + h, ..., t + N h)
    hist = ca.vertcat(theta_prev, theta_now, theta)
    D1, D2 = _dm(c["fd_rate"]), _dm(c["fd_accel"])  # over hist
    zeros_hist = ca.DM.zeros(12, 6 * m)
    Gh = ca.vertcat(zeros_hist, Gt)
    A = ca.vertcat(Gt, Gr, D1 @ Gh, D2 @ Gh, _dm(c["term_v"]))
    term = _dm(c["term_v_x0"]) @ x0 + _dm(c["term_v_u"]) @ ubar
    lo = ca.vertcat(
        _dm(c["theta_lo_rows"]) - theta,
        -c["ratio_max"] - ratio,
        -_dm(c["vmax_rows"]) - D1 @ hist,
        -_dm(c["amax_rows"]) - D2 @ hist,
        -term,
    )
    hi = ca.vertcat(
        _dm(c["theta_hi_rows"]) - theta,
        c["ratio_max"] - ratio,
        _dm(c["vmax_rows"]) - D1 @ hist,
        _dm(c["amax_rows"]) - D2 @ hist,
        -term,
    )
    ub = _dm(c["u_bound"])
    ublock = _dm(c["block_mean"]) @ ubar  # the nominal's mean per block, for the input bounds
    # elastic mode: two slacks s+, s- >= 0 widen every inequality row to [lo - s-, hi + s+] at an exact
    # (linear) penalty, so a QP whose linearisation cannot be met still gives the least-violating plan
    rows = A.size1()
    soft = ca.DM.ones(rows - 6, 1)
    A = ca.horzcat(A, ca.vertcat(soft, ca.DM.zeros(6, 1)), ca.vertcat(-soft, ca.DM.zeros(6, 1)))
    H = ca.diagcat(H, c["slack_quadratic"] * ca.DM.eye(2))
    grad = ca.vertcat(grad, c["slack_linear"] * ca.DM.ones(2, 1))
    lbx = ca.vertcat(-ub - ublock, ca.DM.zeros(2, 1))
    ubx = ca.vertcat(ub - ublock, ca.DM.inf(2, 1))
    return ca.Function("mpc_qp_data", [p], [ca.densify(H), ca.densify(grad), ca.densify(A), lo, hi, lbx, ubx])


def qp_solver(variables: int, constraints: int, options: dict) -> ca.Function:
    """A dense qpOASES QP ``min 1/2 x'Hx + g'x, lba <= Ax <= uba, lbx <= x <= ubx``.

    Parameters
    ----------
    variables, constraints : int
        Sizes of x and of A's rows.
    options : dict
        qpOASES options (``nWSR``, ``CPUtime``, ...), passed through.

    Returns
    -------
    casadi.Function
    """
    h = ca.Sparsity.dense(variables, variables)
    a = ca.Sparsity.dense(constraints, variables)
    opts = {
        "printLevel": "none",
        "hessian_type": "posdef",
        "error_on_fail": False,
        "sparse": False,
        "enableRegularisation": False,
        **options,
    }
    return ca.conic("mpc_qp", "qpoases", {"h": h, "a": a}, opts)


def qp_solve(solver: ca.Function, H, g, A, lba, uba, lbx, ubx, x0) -> tuple[np.ndarray | None, str]:
    """Solve one QP; (x, "ok") or (None, the solver's return status)."""
    if not all(m.is_regular() for m in (H, g, A, lba, uba)):
        return None, "non-finite linearisation"
    try:
        out = solver(h=H, g=g, a=A, lba=lba, uba=uba, lbx=lbx, ubx=ubx, x0=x0)
    except RuntimeError as exc:  # an evaluation error casadi could not turn into a status
        return None, str(exc).splitlines()[0][:120]
    stats = solver.stats()
    if not stats.get("success", False):
        return None, str(stats.get("return_status", "failed"))
    x = np.asarray(out["x"]).ravel()
    if not np.isfinite(x).all():
        return None, "non-finite solution"
    return x, "ok"
