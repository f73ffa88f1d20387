"""The repair NLP (:mod:`rss_plan.planning.repair`) in CasADi, built once per shape, and its IPOPT solve.

For samples k = 0 .. m-1 with task poses ``(p0_k, o0_k)``:

- variables: the free pose coordinates of each sample and its six drive angles;
- closure of every chain, ``(|C_i(theta_ki) - B_i(pose_k)|^2 - l2^2) / (2 l2) = 0``;
- the assembly branch: ``sigma_i (B_i - A_i) . dc_i/dtheta`` (``rho sin(psi)``,
  or ``sin(psi)`` with a singularity margin) bounded below, so a solution's
  drive angle is the :func:`rss_plan.ik` angle of its pose;
- the drive range (less margins) as bounds on theta; optionally
  ``|p_k - p0_k|^2 <= max_deviation_mm^2``;
- objective: weighted squared deviations (from reference poses: the task, or
  the repaired samples the path is repaired from), each sample's times its
  own factor ``c_k`` (a parameter), plus ``smoothness`` times those of their
  second differences in k;
- with ``between = q > 0``, the same closure, branch and drive range at q
  intermediate samples of each waypoint interval of the path through the
  samples (:class:`rss_plan.paths.WaypointPath`), each with its own drive
  angles, whose poses are sparse linear maps of the waypoint variables (the
  spline's moments are variables; :mod:`rss_plan.planning.repair.between`).

The geometry, task, weights and bounds are parameters. IPOPT gets hand-built
block-diagonal derivatives (maps of per-sample SX derivatives, the same
values and sparsity as casadi's own; the intermediate samples' linear rows a
constant sparse matrix), which build much faster than derivatives of the
whole expanded graph. casadi comes from :mod:`rss_plan.planning._ipopt`.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass, field

import numpy as np

from ...errors import SolverError
from ...platform.geometry import N_LEGS, Platform
from .._ipopt import block_diagonal, ca, one_blas_thread
from .between import NLPLayout, linear_rows, nlp_layout
from .spec import POSE_COORDINATES

__all__ = ["RepairNLP", "repair_nlp", "geometry_vector", "ipopt_solve"]

log = logging.getLogger(__name__)


def _rotation(rpy):
    r, p, y = rpy[0], rpy[1], rpy[2]
    cr, sr, cp, sp, cy, sy = ca.cos(r), ca.sin(r), ca.cos(p), ca.sin(p), ca.cos(y), ca.sin(y)
    return ca.vertcat(
        ca.horzcat(cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        ca.horzcat(sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        ca.horzcat(-sp, cp * sr, cp * cr),
    )


_NGEO = 15 * N_LEGS  # A (18), B~ (18), u (18), w (18), sigma, l1, l2


def geometry_vector(platform: Platform) -> np.ndarray:
    """The platform as the NLP's geometry parameters (90): A, B~, u, w (18 each), sigma, l1, l2 (6 each)."""
    return np.concatenate(
        [
            platform.base_joints.ravel(),
            platform.platform_joints.ravel(),
            platform.crank_directions.ravel(),
            platform.crank_zero_directions.ravel(),
            platform.branches,
            platform.crank_lengths,
            platform.rod_lengths,
        ]
    )


def _sample_function(free: tuple[int, ...], bounded: bool, singular: bool) -> ca.Function:
    """Constraints of one sample: closure (6), branch (6) and, when bounded, the squared deviation (1).

    The branch constraint is ``sigma_i (B_i - A_i) . dc_i/dtheta``, which is
    ``rho sin(psi)`` [mm] at closure; divided by ``rho`` (so ``sin(psi)``)
    when a singularity margin is asked.
    """
    nf = len(free)
    x = ca.SX.sym("x", nf + N_LEGS)
    task = ca.SX.sym("task", 6)
    geo = ca.SX.sym("geo", _NGEO)
    pose = [task[j] for j in range(6)]
    for j, c in enumerate(free):
        pose[c] = x[j]
    pos = ca.vertcat(*pose[:3])
    rot = _rotation(pose[3:])
    theta = x[nf:]
    a_, bt, u, w = (ca.reshape(geo[18 * q : 18 * (q + 1)], 3, 6) for q in range(4))
    sigma, l1, l2 = geo[72:78], geo[78:84], geo[84:90]
    closure, branch = [], []
    for i in range(N_LEGS):
        d = rot @ bt[:, i] + pos - a_[:, i]  # B_i - A_i
        st, ct = ca.sin(theta[i]), ca.cos(theta[i])
        a, b = ca.dot(d, u[:, i]), ca.dot(d, w[:, i])  # d . u_i, d . w_i
        r = d - l1[i] * (st * u[:, i] + ct * w[:, i])  # B_i - C_i
        closure.append((ca.dot(r, r) - l2[i] ** 2) / (2 * l2[i]))
        lever = sigma[i] * (a * ct - b * st)  # sigma (B_i - A_i) . dc/dtheta
        branch.append(lever / ca.sqrt(a * a + b * b) if singular else lever)
    g = [*closure, *branch]
    if bounded:
        dev = pos - task[:3]
        g.append(ca.dot(dev, dev))
    return ca.Function("sample", [x, task, geo], [ca.vertcat(*g)])


@dataclass(frozen=True, eq=False)
class RepairNLP:
    """The repair NLP of one shape, built by :func:`repair_nlp`.

    Variables ``x``: per sample (column-major, sample after sample) the free
    pose coordinates then theta_1..6. Parameters ``p``: the task poses (6 per
    sample: x, y, z, roll, pitch, yaw), the geometry (90), then ``w_p, w_o,
    smoothness``, the reference poses of the objective (6 per sample; the
    task, or the poses a path is repaired from), then each sample's factor
    ``c_k`` of its deviation term (1 per sample). Constraints ``g``: per sample the six closures [mm], six
    branch values and, when ``bounded``, the squared position deviation [mm^2].
    With intermediate samples (``between > 0``) the variables, task poses and
    constraints of the intermediate samples follow those of the waypoints,
    then the spline's moments and the linear rows, as :attr:`layout` says.

    Attributes
    ----------
    samples : int
    free : tuple of str
    bounded, singular : bool
        With a deviation constraint; branch values as ``sin(psi)`` (True) or
        ``rho sin(psi)`` [mm] (False).
    solver : casadi.Function
        IPOPT (``nlpsol``), exact Hessian, MUMPS.
    evaluate : casadi.Function
        ``(x, p) -> (f, g)``.
    options : dict
        IPOPT's options of ``solver``.
    between : int
        Intermediate samples per waypoint interval (0: the samples alone).
    intervals : tuple of int
        The waypoint intervals with intermediate samples.
    """

    samples: int
    free: tuple[str, ...]
    bounded: bool
    singular: bool
    solver: ca.Function
    evaluate: ca.Function
    options: dict = field(default_factory=dict, repr=False)
    _cache: dict = field(default_factory=dict, repr=False)
    between: int = 0
    intervals: tuple[int, ...] = ()

    @property
    def layout(self) -> NLPLayout:
        """Where the variables and linear rows are (:class:`~rss_plan.planning.repair.between.NLPLayout`)."""
        return nlp_layout(
            self.samples, self.between, tuple(POSE_COORDINATES.index(c) for c in self.free), self.intervals
        )

    @property
    def per_sample(self) -> tuple[int, int]:
        """Variables and constraints per sample."""
        return len(self.free) + N_LEGS, 2 * N_LEGS + int(self.bounded)

    def warm_solver(self) -> ca.Function:
        """IPOPT on the same NLP, warm-started from given multipliers (``lam_x0``, ``lam_g0``).

        For a re-solve after a small change of the bounds (the rounds of
        :func:`~rss_plan.planning.repair.repair_poses`): it starts at a small barrier parameter from the
        previous primal-dual solution, and takes a few iterations where a cold
        start takes about twenty. Built on first use from the derivative
        functions of ``solver`` (no new derivatives), then cached.

        Examples
        --------
        >>> repair_nlp(3, ("z",)).warm_solver().name()
        'repair_warm'
        """
        if "warm" not in self._cache:
            opts = {
                "print_time": False,
                **self._cache["derivatives"],
                "ipopt": dict(self.options, **_WARM_START),
            }
            self._cache["warm"] = ca.nlpsol("repair_warm", "ipopt", self._cache["nlp"], opts)
        return self._cache["warm"]


#: IPOPT options of a warm start from a previous primal-dual solution.
_WARM_START = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-6,
    "warm_start_bound_push": 1e-9,
    "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_slack_bound_frac": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
}


def _check_shape(samples: int, free: tuple[str, ...], between: int) -> None:
    """Validate the number of samples, the free coordinates and the intermediate samples."""
    if samples < 2:
        raise ValueError(f"the repair needs at least 2 samples, got {samples}")
    unknown = [c for c in free if c not in POSE_COORDINATES]
    if unknown:
        raise ValueError(f"unknown pose coordinate {unknown[0]!r}; allowed: {list(POSE_COORDINATES)}")
    if isinstance(between, bool) or not isinstance(between, (int, np.integer)) or between < 0:
        raise ValueError(f"between must be an integer >= 0, got {between!r}")


def _ipopt_solver(nlp: dict, derivatives: dict):
    """The IPOPT solver of ``nlp`` with the derivatives built here, and its options."""
    opts = {
        "print_time": False,
        **derivatives,
        "ipopt": {
            "print_level": 0,
            "sb": "yes",
            "linear_solver": "mumps",
            "hessian_approximation": "exact",
            "tol": 1e-10,
            "constr_viol_tol": 1e-10,
            "max_iter": 500,
            "mu_strategy": "adaptive",
        },
    }
    solver = ca.nlpsol("repair", "ipopt", nlp, opts)
    return solver, opts


@functools.lru_cache(maxsize=16)
def repair_nlp(
    samples: int, free: tuple[str, ...], bounded: bool = False, singular: bool = False, between: int = 0,
    intervals: tuple[int, ...] | None = None,
) -> RepairNLP:  # fmt: skip
    """The repair NLP for one shape, built once and cached.

    Parameters
    ----------
    samples : int
        Number of samples (waypoints) m (>= 2).
    free : tuple of str
        Free pose coordinates, in the order of ``POSE_COORDINATES``.
    bounded : bool
        Include the per-sample deviation constraint.
    singular : bool
        Branch values as ``sin(psi)`` (for a singularity margin).
    between : int
        Intermediate samples per waypoint interval (``q``, >= 0): with ``q >
        0`` the NLP holds closure, branch and drive range also at ``q`` evenly
        spaced points of the waypoint path between each pair of waypoints,
        whose poses are linear maps of the variables
        (:mod:`rss_plan.planning.repair.between`, layout
        :class:`~rss_plan.planning.repair.between.NLPLayout`).
    intervals : tuple of int, optional
        The waypoint intervals ``[i, i + 1]`` that get the intermediate
        samples (sorted, distinct); default all. Part of the shape.

    Returns
    -------
    RepairNLP

    Examples
    --------
    >>> nlp = repair_nlp(3, ("z",))
    >>> nlp.per_sample, nlp.evaluate.size1_in(0)  # one free coordinate and six drive angles per sample
    ((7, 12), 21)
    >>> repair_nlp(3, ("z",), between=1).evaluate.size1_in(0)  # + 2 intermediates (z, 6 angles) + 1 moment
    36
    """
    _check_shape(samples, free, between)
    idx = tuple(POSE_COORDINATES.index(c) for c in free)
    layout = nlp_layout(samples, int(between), idx, intervals)
    nx, n_between = layout.waypoint_vars, layout.between
    # The derivatives IPOPT needs are built here, not by nlpsol (whose SX Jacobian and Hessian
    # of the whole expanded graph took seconds): the nonlinear constraints are maps of per-sample
    # SX functions, so their Jacobian and the constraint part of the Lagrangian's Hessian are block
    # diagonal, maps of per-sample SX derivatives; the linear rows of the intermediate samples are
    # a constant sparse matrix; the objective is a small quadratic SX graph.
    # Same values and sparsity as nlpsol's own (tested), built in a fraction of the time.
    waypoint = _SampleDerivatives.of(idx, bounded, singular)
    w0 = (
        6 * (samples + n_between) + _NGEO
    )  # task poses (waypoints, intermediates), geometry; then the weights, the reference
    w1 = w0 + 3 + 6 * samples  # then the per-sample factors
    np_ = w1 + samples
    x_sx, p_sx = ca.SX.sym("x", nx * samples), ca.SX.sym("p", np_)
    ref_sx = ca.reshape(p_sx[w0 + 3 : w1], 6, samples)
    f_sx = _objective(ca.reshape(x_sx, nx, samples), ref_sx, p_sx[w0 : w0 + 3], idx, p_sx[w1:].T)
    objective = ca.Function("objective", [x_sx, p_sx], [f_sx, ca.gradient(f_sx, x_sx)])
    objective_hess = ca.Function("objective_hess", [x_sx, p_sx], [ca.triu(ca.hessian(f_sx, x_sx)[0])])

    x = ca.MX.sym("x", layout.variables)
    p = ca.MX.sym("p", np_)
    geo = p[6 * (samples + n_between) : 6 * (samples + n_between) + _NGEO]
    groups = [(waypoint, samples, x[: nx * samples], p[: 6 * samples])]
    if n_between:
        inner = _SampleDerivatives.of(layout.between_idx, False, singular)
        groups.append(
            (
                inner,
                n_between,
                x[nx * samples : layout.moment_offset],
                p[6 * samples : 6 * (samples + n_between)],
            )
        )
    lam_f, lam_g = (
        ca.MX.sym("lam_f"),
        ca.MX.sym("lam_g", sum(d.constraints * k for d, k, _, _ in groups) + _rows(layout)),
    )
    g, g_again, jac, hess, row = [], [], [], [], 0
    for d, count, xv, tv in groups:
        xm, tm = ca.reshape(xv, d.variables, count), ca.reshape(tv, 6, count)
        g.append(ca.vec(d.sample.map(count)(xm, tm, geo)))
        values, blocks = d.jacobian.map(count)(xm, tm, geo)
        g_again.append(ca.vec(values))
        jac.append(block_diagonal(d.jacobian.sparsity_out(1), blocks, count))
        lam = ca.reshape(lam_g[row : row + d.constraints * count], d.constraints, count)
        hess.append(block_diagonal(d.hessian.sparsity_out(0), d.hessian.map(count)(xm, tm, geo, lam), count))
        row += d.constraints * count
    f, grad = objective(x[: nx * samples], p)
    hess[0] = lam_f * objective_hess(x[: nx * samples], p) + hess[0]
    n_moments = layout.variables - layout.moment_offset
    if n_between:
        linear = _constant(linear_rows(layout))
        g.append(ca.mtimes(linear, x))
        g_again.append(g[-1])
        jac = [ca.vertcat(ca.horzcat(ca.diagcat(*jac), ca.MX(row, n_moments)), linear)]
        hess = [ca.diagcat(*hess, ca.MX(n_moments, n_moments))]
        grad = ca.vertcat(grad, ca.MX.zeros(layout.variables - nx * samples, 1))  # dense, as casadi's own
    g, g_again = ca.vertcat(*g), ca.vertcat(*g_again)
    derivatives = {
        "grad_f": ca.Function("nlp_grad_f", [x, p], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("nlp_jac_g", [x, p], [g_again, ca.diagcat(*jac)], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function(
            "nlp_hess_l",
            [x, p, lam_f, lam_g],
            [ca.diagcat(*hess)],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        ),
    }
    nlp = {"x": x, "p": p, "f": f, "g": g}
    solver, opts = _ipopt_solver(nlp, derivatives)
    evaluate = ca.Function("repair_nlp", [x, p], [f, g])
    cache = {"nlp": nlp, "derivatives": derivatives}
    return RepairNLP(
        samples,
        tuple(free),
        bounded,
        singular,
        solver,
        evaluate,
        dict(opts["ipopt"]),
        cache,
        int(between),
        layout.intervals,
    )


@dataclass(frozen=True)
class _SampleDerivatives:
    """One sample's constraints and their derivatives (SX), for maps over the samples of a kind."""

    sample: ca.Function
    jacobian: ca.Function  # (x, task, geo) -> (g, dg/dx)
    hessian: ca.Function  # (x, task, geo, lam) -> triu of d2(lam . g)/dx2
    variables: int
    constraints: int

    @staticmethod
    @functools.lru_cache(maxsize=32)
    def of(idx: tuple[int, ...], bounded: bool, singular: bool) -> _SampleDerivatives:
        """Built once per kind of sample (the NLPs of every shape share it)."""
        f_sample = _sample_function(idx, bounded, singular)
        nx, ng = f_sample.size1_in(0), f_sample.size1_out(0)
        xs, ts, gs, ls = (
            ca.SX.sym("x", nx),
            ca.SX.sym("task", 6),
            ca.SX.sym("geo", _NGEO),
            ca.SX.sym("lam", ng),
        )
        gk = f_sample(xs, ts, gs)
        jac = ca.Function(
            "jac_sample", [xs, ts, gs], [gk, ca.jacobian(gk, xs)]
        )  # g and its Jacobian in one pass
        hess = ca.Function("hess_sample", [xs, ts, gs, ls], [ca.triu(ca.hessian(ca.dot(ls, gk), xs)[0])])
        return _SampleDerivatives(f_sample, jac, hess, nx, ng)


def _rows(layout) -> int:
    """Linear rows of the intermediate samples (0 without any)."""
    if not layout.between:
        return 0
    return len(layout.position) * (max(layout.waypoints - 2, 0) + layout.between) + layout.orientation_rows


def _constant(matrix) -> ca.DM:
    """A scipy sparse matrix as a casadi DM of the same sparsity."""
    csc = matrix.tocsc()
    csc.sort_indices()
    sparsity = ca.Sparsity(csc.shape[0], csc.shape[1], csc.indptr.tolist(), csc.indices.tolist())
    return ca.DM(sparsity, csc.data.tolist())


def _objective(xm, tm, weights, idx: tuple[int, ...], factors):
    """``sum_k c_k w |d_k|^2 + smoothness sum_k w |d_k+1 - 2 d_k + d_k-1|^2`` of the deviations d_k of the
    free coordinates (SX).

    ``factors``: the per-sample ``c_k``, a row (1, samples).
    """
    nf, samples = len(idx), xm.shape[1]
    if nf == 0:
        return ca.SX(0)
    w = ca.DM([1.0 if c < 3 else 0.0 for c in idx])
    dev = xm[:nf, :] - ca.vertcat(*[tm[c, :] for c in idx])
    wvec = ca.repmat(w * weights[0] + (1 - w) * weights[1], 1, samples)
    f = ca.sum2(factors * ca.sum1(wvec * dev**2))
    if samples >= 3:
        dd = dev[:, 2:] - 2 * dev[:, 1:-1] + dev[:, :-2]
        f += weights[2] * ca.sum2(ca.sum1(wvec[:, 2:] * dd**2))
    return f


def ipopt_solve(nlp: RepairNLP, x0, p, lbx, ubx, lbg, ubg, duals=None) -> tuple[np.ndarray, dict]:
    """Solve with the NLP's IPOPT; returns the solution and IPOPT's stats.

    ``duals``: ``(lam_x, lam_g)`` of a previous solve, for a warm start
    (:meth:`RepairNLP.warm_solver`); where that does not succeed, the cold
    start is solved. The stats hold the multipliers (``lam_x``, ``lam_g``)
    and the iterations of both (``iter_count``).
    """
    with one_blas_thread():
        return _ipopt_solve(nlp, x0, p, lbx, ubx, lbg, ubg, duals)


def _ipopt_solve(nlp: RepairNLP, x0, p, lbx, ubx, lbg, ubg, duals):
    iterations = 0
    try:
        if duals is not None:
            warm = nlp.warm_solver()
            sol = warm(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, lam_x0=duals[0], lam_g0=duals[1])
            stats = dict(warm.stats())
            if stats.get("success", False):
                return np.array(sol["x"]).ravel(), dict(
                    stats, lam_x=np.array(sol["lam_x"]).ravel(), lam_g=np.array(sol["lam_g"]).ravel()
                )
            log.debug(
                "repair: warm start ended with %s; solving from a cold start", stats.get("return_status")
            )
            iterations = int(stats.get("iter_count", 0))
        sol = nlp.solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    except RuntimeError as exc:  # casadi raises on evaluation errors it cannot recover from
        raise SolverError(f"IPOPT could not be run on the repair NLP: {exc}") from None
    stats = dict(nlp.solver.stats())
    stats["iter_count"] = int(stats.get("iter_count", 0)) + iterations
    return np.array(sol["x"]).ravel(), dict(
        stats, lam_x=np.array(sol["lam_x"]).ravel(), lam_g=np.array(sol["lam_g"]).ravel()
    )
