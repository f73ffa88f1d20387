"""Repair of task paths: the nearest feasible path, by a CasADi NLP solved with IPOPT.

The only module of rss_plan that imports casadi.

The NLP, for samples k = 0 .. m-1 of a task path (its waypoints, or
``[repair] samples`` points of a parametric path) with task poses
``(p0_k, o0_k)`` (position [mm], roll-pitch-yaw [rad]):

- variables: the free pose coordinates of each sample (``[repair] free``;
  the others stay at the task's values) and the six drive angles theta_k;
- closure of every chain (exact, ``CONVENTIONS.md``):
  ``(|C_i(theta_ki) - B_i(pose_k)|^2 - l2^2) / (2 l2) = 0``;
- the assembly branch: closure alone admits both branches of each leg, so
  ``sigma_i (B_i - A_i) . dc_i/dtheta / rho_i >= sin(mu)``, which is
  ``sin(psi) >= sin(mu)`` with ``psi = acos(k / rho)`` of the IK: the drive
  angle of the solution is the :func:`rss_plan.ik` angle of its pose, with a
  crank-rod angle of at least mu (the singularity margin);
- the drive range less the margin, as bounds on theta;
- the first and last pose fixed unless ``fixed_endpoints = false``;
- ``|p_k - p0_k|^2 <= max_deviation_mm^2`` when a bound is given;
- objective: ``sum_k w_p |p_k - p0_k|^2 + w_o |o_k - o0_k|^2`` plus
  ``smoothness`` times the same weighted sum over the second differences
  (in k) of the deviations, so a correction is spread smoothly and a feasible
  task is never moved.

The NLP is built once per shape (number of samples, free coordinates) and
cached; the geometry, task, weights and bounds are its parameters. IPOPT
uses the exact Hessian and MUMPS on the sparse KKT system; the constraint
Jacobian and Hessian are block diagonal, built as maps of the per-sample SX
derivatives (0.3 s for 1000 samples, where casadi's derivatives of the
whole expanded graph took 3.3 s). It is warm-started from the task and its IK.

Every solution is verified: by :func:`rss_plan.ik` at the samples, and by the
continuous check (:func:`rss_plan.feasibility.check_path`) of the repaired
path interpolated through its samples as the planner reads it
(:class:`rss_plan.paths.WaypointPath`). Where that path leaves the feasible
set between samples, the margins of the neighbouring samples are raised and
the NLP solved again (a few rounds at most; each round after the first
starts IPOPT from the previous primal-dual solution at a small barrier
parameter, :meth:`RepairNLP.warm_solver`, and from a cold start where that
fails). A path that still fails is never returned as repaired.
"""

from __future__ import annotations

import enum
import functools
import logging
import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ...errors import SolverError
from ...feasibility import Condition, FeasibilityResult, check_path, crank_rod_margin
from ...geometry import N_LEGS, Platform
from ...kinematics import LegStatus, ik, platform_joints_world
from .spec import POSE_COORDINATES, RepairSpec

__all__ = [
    "RepairStatus",
    "RepairResult",
    "repair_poses",
    "repair_path",
    "repair_problem",
    "repair_nlp",
    "RepairNLP",
    "write_repair_csv",
    "REPAIR_COLUMNS",
]

#: Columns of a repaired-path CSV: a waypoint file (CONVENTIONS) with the drive angles.
REPAIR_COLUMNS: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw", *(f"theta_{i}" for i in range(1, 7)))

log = logging.getLogger(__name__)

#: Kept inside every bound so the IK of the solution is inside too, not on it by a rounding error.
_SAFETY_RAD = 1e-7
#: Smallest rho sin(psi) of a solution when no singularity margin is asked [mm]:
#: its closure margin rho - |k| is then at least about 1e-6 mm.
_LEVER_MIN_MM = 0.02
_ROUNDS = 8
#: The re-check of a round runs first at this many times the resolution; the returned path passes the full one.
_COARSE = 20
#: Smallest step of a raised drive margin [rad] (doubled each round).
_MARGIN_STEP_RAD = 2e-6
#: A typical rho (distance of a platform joint from its drive in the crank plane) [mm], for margin steps.
_RHO_MM = 200.0


class RepairStatus(enum.Enum):
    """Outcome of a repair."""

    ALREADY_FEASIBLE = "already_feasible"  # the task passes the check: returned unchanged
    REPAIRED = "repaired"  # a repaired path that passes the check
    NO_REPAIR = "no_repair"  # none within the bounds, or none IPOPT could find; see the message


@dataclass(frozen=True, eq=False)
class RepairResult:
    """Result of :func:`repair_poses` / :func:`repair_path`.

    Attributes
    ----------
    status : RepairStatus
    message : str
        Why, for people; names the binding constraint when there is no repair.
    s : ndarray, shape (m,)
        Path parameter of each sample of the task.
    task_positions, task_orientation : ndarray, shape (m, 3)
        The task at the samples [mm], [rad].
    positions, orientation : ndarray, shape (m, 3)
        The repaired poses [mm], [rad]; NaN unless :attr:`repaired`.
    theta : ndarray, shape (m, 6)
        Drive angles of the repaired poses (their IK) [rad]; NaN unless repaired.
    last_positions, last_orientation : ndarray, shape (m, 3)
        IPOPT's last iterate (equal to the repaired poses when repaired), for
        figures and diagnosis.
    deviation_mm : ndarray, shape (m,)
        Position deviation of each sample from the task [mm] (of the last iterate).
    orientation_deviation : ndarray, shape (m,)
        Rotation angle between repaired and task orientation [rad].
    solver_status : str
        IPOPT's return status of the last solve ("" when IPOPT was not run).
    iterations : int
        IPOPT iterations over all rounds.
    rounds : int
        NLP solves.
    seconds : float
        Wall time of the repair, check included [s].
    check : FeasibilityResult or None
        The continuous check of the returned path (the task when
        ``ALREADY_FEASIBLE``); None when no path was checked.
    binding : tuple of str
        The constraints that bind (or fail) at the solution or last iterate.
    """

    status: RepairStatus
    message: str
    s: np.ndarray
    task_positions: np.ndarray
    task_orientation: np.ndarray
    positions: np.ndarray
    orientation: np.ndarray
    theta: np.ndarray
    last_positions: np.ndarray
    last_orientation: np.ndarray
    deviation_mm: np.ndarray
    orientation_deviation: np.ndarray
    solver_status: str
    iterations: int
    rounds: int
    seconds: float
    check: FeasibilityResult | None
    binding: tuple[str, ...]

    @property
    def repaired(self) -> bool:
        """A feasible path is returned (repaired or already feasible)."""
        return self.status is not RepairStatus.NO_REPAIR

    @property
    def max_deviation_mm(self) -> float:
        """Largest position deviation [mm]."""
        return float(np.max(self.deviation_mm)) if self.deviation_mm.size else 0.0

    @property
    def mean_deviation_mm(self) -> float:
        """Mean position deviation [mm]."""
        return float(np.mean(self.deviation_mm)) if self.deviation_mm.size else 0.0


# ---------------------------------------------------------------------------
# the NLP (casadi), built once per shape
# ---------------------------------------------------------------------------
def _rotation(rpy):
    r, p, y = rpy[0], rpy[1], rpy[2]
    cr, sr, cp, sp, cy, sy = ca.cos(r), ca.sin(r), ca.cos(p), ca.sin(p), ca.cos(y), ca.sin(y)
    return ca.vertcat(
        ca.horzcat(cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        ca.horzcat(sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        ca.horzcat(-sp, cp * sr, cp * cr),
    )


_NGEO = 12 * N_LEGS  # A (18), B~ (18), u (18), sigma, l1, l2


def _geometry_vector(platform: Platform) -> np.ndarray:
    return np.concatenate(
        [
            platform.base_joints.ravel(),
            platform.platform_joints.ravel(),
            platform.crank_directions.ravel(),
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
    a_, bt, u = (ca.reshape(geo[18 * q : 18 * (q + 1)], 3, 6) for q in range(3))
    sigma, l1, l2 = geo[54:60], geo[60:66], geo[66:72]
    closure, branch = [], []
    for i in range(N_LEGS):
        d = rot @ bt[:, i] + pos - a_[:, i]  # B_i - A_i
        st, ct = ca.sin(theta[i]), ca.cos(theta[i])
        a = d[0] * u[0, i] + d[1] * u[1, i]  # d . u_i (u_i is horizontal)
        rx, ry, rz = d[0] - l1[i] * st * u[0, i], d[1] - l1[i] * st * u[1, i], d[2] - l1[i] * ct  # B_i - C_i
        closure.append((rx * rx + ry * ry + rz * rz - l2[i] ** 2) / (2 * l2[i]))
        lever = sigma[i] * (a * ct - d[2] * st)  # sigma (B_i - A_i) . dc/dtheta
        branch.append(lever / ca.sqrt(a * a + d[2] * d[2]) if singular else lever)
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
    sample: x, y, z, roll, pitch, yaw), the geometry (72), then ``w_p, w_o,
    smoothness``. Constraints ``g``: per sample the six closures [mm], six
    branch values and, when ``bounded``, the squared position deviation [mm^2].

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
    """

    samples: int
    free: tuple[str, ...]
    bounded: bool
    singular: bool
    solver: ca.Function
    evaluate: ca.Function
    options: dict = field(default_factory=dict, repr=False)
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def per_sample(self) -> tuple[int, int]:
        """Variables and constraints per sample."""
        return len(self.free) + N_LEGS, 2 * N_LEGS + int(self.bounded)

    def warm_solver(self) -> ca.Function:
        """IPOPT on the same NLP, warm-started from given multipliers (``lam_x0``, ``lam_g0``).

        For a re-solve after a small change of the bounds (the rounds of
        :func:`repair_poses`): it starts at a small barrier parameter from the
        previous primal-dual solution, and takes a few iterations where a cold
        start takes about twenty. Built on first use from the derivative
        functions of ``solver`` (no new derivatives), then cached.

        Examples
        --------
        >>> repair_nlp(3, ("z",)).warm_solver().name()
        'repair_warm'
        """
        if "warm" not in self._cache:
            opts = {"print_time": False, **self._cache["derivatives"], "ipopt": dict(self.options, **_WARM_START)}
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


@functools.lru_cache(maxsize=16)
def repair_nlp(samples: int, free: tuple[str, ...], bounded: bool = False, singular: bool = False) -> RepairNLP:
    """The repair NLP for one shape, built once and cached.

    Parameters
    ----------
    samples : int
        Number of samples m (>= 2).
    free : tuple of str
        Free pose coordinates, in the order of ``POSE_COORDINATES``.
    bounded : bool
        Include the per-sample deviation constraint.
    singular : bool
        Branch values as ``sin(psi)`` (for a singularity margin).

    Returns
    -------
    RepairNLP

    Examples
    --------
    >>> nlp = repair_nlp(3, ("z",))
    >>> nlp.per_sample, nlp.evaluate.size1_in(0)  # one free coordinate and six drive angles per sample
    ((7, 12), 21)
    """
    if samples < 2:
        raise ValueError(f"the repair needs at least 2 samples, got {samples}")
    unknown = [c for c in free if c not in POSE_COORDINATES]
    if unknown:
        raise ValueError(f"unknown pose coordinate {unknown[0]!r}; allowed: {list(POSE_COORDINATES)}")
    idx = tuple(POSE_COORDINATES.index(c) for c in free)
    nf = len(idx)
    nx = nf + N_LEGS
    f_sample = _sample_function(idx, bounded, singular)
    ng = f_sample.size1_out(0)
    # The derivatives IPOPT needs are built here, not by nlpsol (whose SX Jacobian and Hessian
    # of the whole expanded graph took seconds): the constraints are a map of the per-sample SX
    # function, so their Jacobian and the constraint part of the Lagrangian's Hessian are block
    # diagonal, maps of per-sample SX derivatives; the objective is a small quadratic SX graph.
    # Same values and sparsity as nlpsol's own (tested), built in a fraction of the time.
    xs, ts, gs, ls = ca.SX.sym("x", nx), ca.SX.sym("task", 6), ca.SX.sym("geo", _NGEO), ca.SX.sym("lam", ng)
    gk = f_sample(xs, ts, gs)
    jac_sample = ca.Function("jac_sample", [xs, ts, gs], [gk, ca.jacobian(gk, xs)])  # g and its Jacobian in one pass
    hess_sample = ca.Function("hess_sample", [xs, ts, gs, ls], [ca.triu(ca.hessian(ca.dot(ls, gk), xs)[0])])
    np_ = 6 * samples + _NGEO + 3  # task poses, geometry, w_p, w_o, smoothness
    x_sx, p_sx = ca.SX.sym("x", nx * samples), ca.SX.sym("p", np_)
    f_sx = _objective(ca.reshape(x_sx, nx, samples), ca.reshape(p_sx[: 6 * samples], 6, samples), p_sx[np_ - 3 :], idx)
    objective = ca.Function("objective", [x_sx, p_sx], [f_sx, ca.gradient(f_sx, x_sx)])
    objective_hess = ca.Function("objective_hess", [x_sx, p_sx], [ca.triu(ca.hessian(f_sx, x_sx)[0])])

    x = ca.MX.sym("x", nx * samples)
    p = ca.MX.sym("p", np_)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng * samples)
    xm = ca.reshape(x, nx, samples)
    tm = ca.reshape(p[: 6 * samples], 6, samples)
    geo = p[6 * samples : 6 * samples + _NGEO]
    g = ca.vec(f_sample.map(samples)(xm, tm, geo))
    f, grad = objective(x, p)
    g_again, jac_blocks = jac_sample.map(samples)(xm, tm, geo)
    jac = _block_diagonal(jac_sample.sparsity_out(1), jac_blocks, samples)
    hess = lam_f * objective_hess(x, p) + _block_diagonal(
        hess_sample.sparsity_out(0), hess_sample.map(samples)(xm, tm, geo, ca.reshape(lam_g, ng, samples)), samples
    )
    derivatives = {
        "grad_f": ca.Function("nlp_grad_f", [x, p], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("nlp_jac_g", [x, p], [ca.vec(g_again), jac], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
    }
    nlp = {"x": x, "p": p, "f": f, "g": g}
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
    evaluate = ca.Function("repair_nlp", [x, p], [f, g])
    cache = {"nlp": nlp, "derivatives": derivatives}
    return RepairNLP(samples, tuple(free), bounded, singular, solver, evaluate, dict(opts["ipopt"]), cache)


def _objective(xm, tm, weights, idx: tuple[int, ...]):
    """``sum_k w |d_k|^2 + smoothness sum_k w |d_k+1 - 2 d_k + d_k-1|^2`` of the deviations d_k of the free coordinates (SX)."""
    nf, samples = len(idx), xm.shape[1]
    if nf == 0:
        return ca.SX(0)
    w = ca.DM([1.0 if c < 3 else 0.0 for c in idx])
    dev = xm[:nf, :] - ca.vertcat(*[tm[c, :] for c in idx])
    wvec = ca.repmat(w * weights[0] + (1 - w) * weights[1], 1, samples)
    f = ca.sum2(ca.sum1(wvec * dev**2))
    if samples >= 3:
        dd = dev[:, 2:] - 2 * dev[:, 1:-1] + dev[:, :-2]
        f += weights[2] * ca.sum2(ca.sum1(wvec[:, 2:] * dd**2))
    return f


def _block_diagonal(block: ca.Sparsity, blocks: ca.MX, count: int) -> ca.MX:
    """The block-diagonal matrix of ``count`` blocks of sparsity ``block``, given side by side (a map's output).

    The nonzeros of the blocks side by side, column by column, are those of the
    block diagonal in its own (column-major) order.
    """
    sparsity = ca.diagcat(*([ca.DM(block, 1.0)] * count)).sparsity()
    return ca.MX(sparsity, blocks.nz[:])


def _ipopt(nlp: RepairNLP, x0, p, lbx, ubx, lbg, ubg, duals=None):
    """Solve with the NLP's IPOPT; returns the solution and IPOPT's stats.

    ``duals``: ``(lam_x, lam_g)`` of a previous solve, for a warm start
    (:meth:`RepairNLP.warm_solver`); where that does not succeed, the cold
    start is solved. The stats hold the multipliers (``lam_x``, ``lam_g``)
    and the iterations of both (``iter_count``).
    """
    iterations = 0
    try:
        if duals is not None:
            warm = nlp.warm_solver()
            sol = warm(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, lam_x0=duals[0], lam_g0=duals[1])
            stats = dict(warm.stats())
            if stats.get("success", False):
                return np.array(sol["x"]).ravel(), dict(stats, lam_x=np.array(sol["lam_x"]).ravel(), lam_g=np.array(sol["lam_g"]).ravel())
            log.debug("repair: warm start ended with %s; solving from a cold start", stats.get("return_status"))
            iterations = int(stats.get("iter_count", 0))
        sol = nlp.solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    except RuntimeError as exc:  # casadi raises on evaluation errors it cannot recover from
        raise SolverError(f"IPOPT could not be run on the repair NLP: {exc}") from None
    stats = dict(nlp.solver.stats())
    stats["iter_count"] = int(stats.get("iter_count", 0)) + iterations
    return np.array(sol["x"]).ravel(), dict(stats, lam_x=np.array(sol["lam_x"]).ravel(), lam_g=np.array(sol["lam_g"]).ravel())


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------
def _branch_guess(platform: Platform, pos: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    """IK angles, with the nearest angle (psi clipped) where a leg does not close."""
    result = ik(platform, pos, rpy)
    theta = result.theta.copy()
    missing = np.isnan(theta)
    if missing.any():
        d = platform_joints_world(platform, pos, rpy) - platform.base_joints
        a = np.einsum("nia,ia->ni", d, platform.crank_directions)
        b = d[..., 2]
        rho = np.hypot(a, b)
        k = (np.sum(d**2, axis=-1) + platform.crank_lengths**2 - platform.rod_lengths**2) / (2 * platform.crank_lengths)
        guess = np.arctan2(a, b) - platform.branches * np.arccos(np.clip(k / rho, -1.0, 1.0))
        guess = np.remainder(guess + np.pi, 2 * np.pi) - np.pi
        theta[missing] = guess[missing]
    return np.clip(theta, platform.drive_limits[:, 0], platform.drive_limits[:, 1])


def _feasible_start(platform: Platform, pose0: np.ndarray, idx: list[int], pinned: np.ndarray, drive_margin: float, psi_min: float):
    """A warm start: each infeasible sample moved along its free coordinates toward a feasible anchor.

    The anchor of a sample is the task pose with its free coordinates set to
    those of a central pose (the middle of the feasible z range above the
    base centre, zero orientation), or the nearest feasible sample, or the
    home pose, the first that is feasible; the start is found by bisection on
    the segment, a little inside the first feasible point. Samples with no
    feasible anchor, and pinned ones, stay at the task. Returns poses (m, 6).
    """
    pose = pose0.copy()
    ok = ~_violated(platform, pose0, drive_margin, psi_min)
    todo = np.flatnonzero(~ok & ~pinned)
    if todo.size == 0 or not idx:
        return pose
    candidates = [np.concatenate([_central_position(platform), np.zeros(3)])]
    feasible_rows = np.flatnonzero(ok)
    if feasible_rows.size:
        nearest = feasible_rows[np.abs(feasible_rows[None, :] - todo[:, None]).argmin(axis=1)]
        candidates.append(pose0[nearest])
    candidates.append(np.concatenate([platform.home_position, np.zeros(3)]))
    anchors = pose0[todo].copy()
    good = np.zeros(len(todo), dtype=bool)
    for cand in candidates:
        rows = np.flatnonzero(~good)
        if rows.size == 0:
            break
        trial = anchors[rows].copy()
        trial[:, idx] = np.broadcast_to(cand, (len(todo), 6))[rows][:, idx]
        fine = ~_violated(platform, trial, drive_margin, psi_min)
        anchors[rows[fine]] = trial[fine]
        good[rows[fine]] = True
    todo, anchors = todo[good], anchors[good]
    lo, hi = np.zeros(len(todo)), np.ones(len(todo))  # lo infeasible, hi feasible
    start = pose0[todo]
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        viol = _violated(platform, start + mid[:, None] * (anchors - start), drive_margin, psi_min)
        lo = np.where(viol, mid, lo)
        hi = np.where(viol, hi, mid)
    t = np.minimum(hi + 0.02 * (1 - hi), 1.0)
    pose[todo] = start + t[:, None] * (anchors - start)
    return pose


def _central_position(platform: Platform) -> np.ndarray:
    """Middle of the feasible z range above the base centre at zero orientation [mm], shape (3,)."""
    reach = float(np.max(platform.crank_lengths + platform.rod_lengths) + np.abs(platform.base_joints[:, 2]).max())
    z = np.linspace(0.0, 2.0 * reach, 2001)
    pos = np.stack([np.zeros_like(z), np.zeros_like(z), z], axis=1)
    feasible = ik(platform, pos).feasible
    if not feasible.any():
        return platform.home_position.copy()
    return np.array([0.0, 0.0, 0.5 * (z[feasible].min() + z[feasible].max())])


def _violated(platform: Platform, pose: np.ndarray, drive_margin: float, psi_min: float) -> np.ndarray:
    """Samples (m,) that fail C1, C2 less the margin, or the crank-rod margin."""
    result = ik(platform, pose[:, :3], pose[:, 3:])
    with np.errstate(invalid="ignore"):
        bad = ~(result.limit_margin >= drive_margin).all(axis=1)
        if psi_min > 0:
            bad |= ~(crank_rod_margin(platform, pose[:, :3], pose[:, 3:], result.theta) >= psi_min).all(axis=1)
    return bad


def _rotation_angle(rpy_a: np.ndarray, rpy_b: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    ra, rb = Rotation.from_euler("xyz", rpy_a), Rotation.from_euler("xyz", rpy_b)
    return (ra.inv() * rb).magnitude()


def _pose_violations(platform: Platform, pos, rpy, drive_margin, psi_min) -> list[tuple[int, int, str]]:
    """(sample, leg, reason) for each leg that fails C1, C2 less the margin, or the crank-rod margin."""
    result = ik(platform, pos, rpy)
    out = []
    closes = (result.status != LegStatus.ROD_TOO_SHORT) & (result.status != LegStatus.ROD_TOO_LONG)
    with np.errstate(invalid="ignore"):
        lower = result.lower_margin - drive_margin
        upper = result.upper_margin - drive_margin
        crank = crank_rod_margin(platform, pos, rpy, result.theta) - psi_min
    bad = ~closes | (lower < 0) | (upper < 0) | (crank < 0)
    for k, leg in zip(*np.nonzero(bad)):
        if not closes[k, leg]:
            why = LegStatus(int(result.status[k, leg])).reason
        elif lower[k, leg] < 0 or upper[k, leg] < 0:
            why = f"theta {math.degrees(result.theta[k, leg]):.4f} deg beyond the drive range less the margin"
        else:
            why = "crank-rod angle below the singularity margin"
        out.append((int(k), int(leg), why))
    return out


def _validate_poses(positions, orientation) -> tuple[np.ndarray, np.ndarray]:
    pos = np.array(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] < 2:
        raise ValueError(f"expected positions of shape (m, 3) with m >= 2, got {pos.shape}")
    rpy = np.zeros_like(pos) if orientation is None else np.array(orientation, dtype=float)
    if rpy.shape != pos.shape:
        raise ValueError(f"expected orientation (roll, pitch, yaw) of shape {pos.shape}, got {rpy.shape}")
    for name, arr in (("positions", pos), ("orientation", rpy)):
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            raise ValueError(f"{name} of sample {int(np.argmax(bad))} is not finite: {arr[np.argmax(bad)].tolist()}")
    return pos, rpy


def _validate_spec(spec: RepairSpec) -> None:
    """A RepairSpec built in code gets the checks a problem file gets."""
    unknown = [c for c in spec.free if c not in POSE_COORDINATES]
    if unknown:
        raise ValueError(f"RepairSpec.free: unknown coordinate {unknown[0]!r}; allowed: {list(POSE_COORDINATES)}")
    for name in ("margin", "smoothness", "singularity_margin"):
        value = getattr(spec, name)
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"RepairSpec.{name} must be finite and >= 0, got {value}")
    for name in ("position_weight", "orientation_weight", "resolution"):
        value = getattr(spec, name)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"RepairSpec.{name} must be finite and > 0, got {value}")
    if not spec.max_deviation_mm > 0:
        raise ValueError(f"RepairSpec.max_deviation_mm must be > 0 (inf for none), got {spec.max_deviation_mm}")
    if isinstance(spec.samples, bool) or not isinstance(spec.samples, (int, np.integer)) or spec.samples < 2:
        raise ValueError(f"RepairSpec.samples must be an integer >= 2, got {spec.samples!r}")


def _readonly(*arrays):
    for a in arrays:
        a.setflags(write=False)
    return arrays


# ---------------------------------------------------------------------------
# the repair
# ---------------------------------------------------------------------------
def repair_poses(
    platform: Platform,
    positions,
    orientation=None,
    spec: RepairSpec | None = None,
    *,
    s=None,
    interpolate: bool = True,
    max_rounds: int = _ROUNDS,
    solver=None,
) -> RepairResult:
    """The nearest feasible poses to a sampled task path (the NLP of the module docstring).

    Parameters
    ----------
    platform : Platform
        With its drive range.
    positions : array_like, shape (m, 3)
        Task positions [mm], m >= 2.
    orientation : array_like, shape (m, 3), optional
        Task roll, pitch, yaw [rad]; default zero.
    spec : RepairSpec, optional
        What may move and the weights (default :class:`RepairSpec`).
    s : array_like, shape (m,), optional
        Path parameter of each sample, for the result (default 0 .. m-1).
    interpolate : bool
        Check (and fix) the repaired path between samples, as the waypoint
        path through the samples (:class:`rss_plan.paths.WaypointPath`). With
        False only the samples are checked.
    max_rounds : int
        NLP solves at most (a round raises the margins of samples next to a
        violation between samples).
    solver : callable, optional
        ``solver(nlp, x0, p, lbx, ubx, lbg, ubg) -> (x, stats)`` solving the
        :class:`RepairNLP` (stats: ``return_status``, ``iter_count``,
        ``success``); default IPOPT. For comparisons on the same NLP.

    Returns
    -------
    RepairResult
        ``ALREADY_FEASIBLE`` (unchanged), ``REPAIRED`` or ``NO_REPAIR`` (with
        IPOPT's status and the binding constraint in the message).

    Raises
    ------
    ValueError
        Shapes, non-finite poses, ``max_rounds < 1``.
    SolverError
        IPOPT could not be run at all.

    Examples
    --------
    >>> z = np.linspace(270.0, 295.0, 6)  # on the axis: rises above z_max = 288.3 mm
    >>> spec = RepairSpec(free=("z",), fixed_endpoints=False)
    >>> r = repair_poses(Platform.paper(), np.stack([0 * z, 0 * z, z], axis=1), spec=spec, interpolate=False)
    >>> r.status.value, np.round(r.positions[:, 2], 2).tolist()
    ('repaired', [270.0, 275.0, 280.0, 285.0, 288.38, 288.38])
    """
    t_start = time.perf_counter()
    spec = RepairSpec() if spec is None else spec
    _validate_spec(spec)
    pos0, rpy0 = _validate_poses(positions, orientation)
    m = len(pos0)
    s = np.arange(m, dtype=float) if s is None else np.array(s, dtype=float)
    if s.shape != (m,):
        raise ValueError(f"expected s of shape ({m},), got {s.shape}")
    if max_rounds < 1:
        raise ValueError(f"max_rounds must be >= 1, got {max_rounds}")
    free = tuple(c for c in POSE_COORDINATES if c in spec.free)
    idx = [POSE_COORDINATES.index(c) for c in free]
    nf = len(idx)
    lo = platform.drive_limits[:, 0] + spec.margin + _SAFETY_RAD
    hi = platform.drive_limits[:, 1] - spec.margin - _SAFETY_RAD
    if np.any(lo > hi):
        raise ValueError(f"margin {math.degrees(spec.margin):.4g} deg leaves no drive range")
    if spec.singularity_margin >= math.pi / 2:
        raise ValueError(f"singularity margin must be below 90 deg, got {math.degrees(spec.singularity_margin):.4g} deg")
    singular = spec.singularity_margin > 0
    bounded = math.isfinite(spec.max_deviation_mm)
    # the smallest crank-rod angle a solution keeps, and that as a bound on the branch value
    psi_min = spec.singularity_margin if singular else 2.0 * _LEVER_MIN_MM / 150.0
    lever0 = math.sin(spec.singularity_margin) + 1e-9 if singular else _LEVER_MIN_MM

    def finish(status, message, pos, rpy, *, solver_status="", iterations=0, rounds=0, check=None, binding=()):
        ok = status is not RepairStatus.NO_REPAIR
        dev = np.linalg.norm(pos - pos0, axis=1)
        odev = _rotation_angle(rpy0, rpy)
        out_pos = pos.copy() if ok else np.full_like(pos, np.nan)
        out_rpy = rpy.copy() if ok else np.full_like(rpy, np.nan)
        theta = ik(platform, pos, rpy).theta if ok else np.full((m, N_LEGS), np.nan)
        arrays = _readonly(s.copy(), pos0.copy(), rpy0.copy(), out_pos, out_rpy, theta, pos.copy(), rpy.copy(), dev, odev)
        seconds = time.perf_counter() - t_start
        log.info("repair: %s (%s, %d iterations, %.3f s)", message, solver_status, iterations, seconds)
        return RepairResult(status, message, *arrays, solver_status, iterations, rounds, seconds, check, tuple(binding))

    def continuous(pos, rpy):
        """The check of the path through the samples; a coarse check first, which finds most violations cheaply."""
        if not interpolate:
            return None
        from ...paths import WaypointPath

        path = WaypointPath(pos, rpy)
        for resolution in (_COARSE * spec.resolution, spec.resolution):
            check = check_path(platform, path, margin=spec.margin, singularity_margin=spec.singularity_margin, resolution=resolution)
            if not check.feasible:
                break
        return check

    extra = np.zeros((m, N_LEGS))  # drive margin added per sample and leg [rad]
    lever = np.full((m, N_LEGS), lever0)  # lower bound of the branch values

    def raise_margins(check, rounds, active_drive=None, active_branch=None):
        """Raise the margins of the samples around each violated stretch of the interpolated path.

        By twice the stretch's worst amount, at least a floor that doubles
        each round, on the samples at the ends of the stretch and on the whole
        run of samples next to them where the same constraint is active (the
        path between two samples on a curved bound leaves it on every interval).
        """
        grow = 2.0 ** max(rounds - 1, 0)
        for v in check.violations:
            leg = v.leg - 1
            lo_k, hi_k = max(int(math.floor(v.s_start)), 0), min(int(math.ceil(v.s_end)), m - 1)
            active = active_drive if v.condition in (Condition.LOWER_LIMIT, Condition.UPPER_LIMIT) else active_branch
            if active is not None:
                while lo_k > 0 and active[lo_k - 1, leg]:
                    lo_k -= 1
                while hi_k < m - 1 and active[hi_k + 1, leg]:
                    hi_k += 1
            ks = np.arange(lo_k, hi_k + 1)
            if v.condition is Condition.CLOSURE:  # rho - |k| ~ (rho sin psi)^2 / (2 rho)
                step = math.sqrt(2.0 * max(2.0 * v.worst, 1e-6 * grow) * _RHO_MM)
                lever[ks, leg] += step / _RHO_MM if singular else step
            else:
                amount = max(2.0 * v.worst, _MARGIN_STEP_RAD * grow)
                if v.condition is Condition.SINGULARITY:
                    lever[ks, leg] += amount
                else:
                    extra[ks, leg] += amount

    # already feasible: nothing to do
    samples_ok = not _pose_violations(platform, pos0, rpy0, spec.margin, spec.singularity_margin)
    if samples_ok:
        check = continuous(pos0, rpy0)
        if check is None or check.feasible:
            return finish(RepairStatus.ALREADY_FEASIBLE, "the task is feasible; nothing to repair", pos0, rpy0, check=check)
        raise_margins(check, 0)  # violations between feasible samples only

    # fixed coordinates of an infeasible sample: no repair can exist
    if nf == 0:
        return finish(RepairStatus.NO_REPAIR, "no repair: the task is infeasible and [repair] free names no pose coordinate", pos0, rpy0)
    pinned = np.zeros(m, dtype=bool)
    if spec.fixed_endpoints:
        pinned[[0, -1]] = True
    for k in np.flatnonzero(pinned):
        bad = _pose_violations(platform, pos0[k : k + 1], rpy0[k : k + 1], spec.margin, spec.singularity_margin)
        if bad:
            _, leg, reason = bad[0]
            why = f"fixed endpoint {k} (s={s[k]:.6g}) is infeasible: leg {leg + 1} {reason}"
            message = f"no repair: {why}; set fixed_endpoints = false to let it move"
            return finish(RepairStatus.NO_REPAIR, message, pos0, rpy0, binding=(why,))

    nlp = repair_nlp(m, free, bounded, singular)
    ng = nlp.per_sample[1]
    task_vec = np.concatenate([pos0, rpy0], axis=1).ravel()
    p_vec = np.concatenate([task_vec, _geometry_vector(platform), [spec.position_weight, spec.orientation_weight, spec.smoothness]])
    pose0 = np.concatenate([pos0, rpy0], axis=1)
    start = _feasible_start(platform, pose0, idx, pinned, spec.margin + 2 * _SAFETY_RAD, 1.5 * psi_min)
    x_guess = np.concatenate([start[:, idx], _branch_guess(platform, start[:, :3], start[:, 3:])], axis=1)
    lbx = np.concatenate([np.full((m, nf), -np.inf), np.broadcast_to(lo, (m, N_LEGS))], axis=1)
    ubx = np.concatenate([np.full((m, nf), np.inf), np.broadcast_to(hi, (m, N_LEGS))], axis=1)
    lbx[pinned, :nf] = ubx[pinned, :nf] = pose0[pinned][:, idx]
    iterations = 0
    duals = None
    for rounds in range(1, max_rounds + 1):
        lbg = [np.zeros((m, N_LEGS)), lever]
        ubg = [np.zeros((m, N_LEGS)), np.full((m, N_LEGS), np.inf)]
        if bounded:
            lbg.append(np.full((m, 1), -np.inf))
            ubg.append(np.full((m, 1), spec.max_deviation_mm**2))
        lbg, ubg = np.concatenate(lbg, axis=1), np.concatenate(ubg, axis=1)
        lbx_r, ubx_r = lbx.copy(), ubx.copy()
        lbx_r[:, nf:] += extra
        ubx_r[:, nf:] -= extra
        if np.any(lbx_r[:, nf:] > ubx_r[:, nf:]):
            break
        x_start = np.clip(x_guess, lbx_r, ubx_r)
        bounds = (lbx_r.ravel(), ubx_r.ravel(), lbg.ravel(), ubg.ravel())
        if solver is None:  # rounds after the first start from the last primal-dual solution
            x_vec, stats = _ipopt(nlp, x_start.ravel(), p_vec, *bounds, duals=duals)
            duals = (stats["lam_x"], stats["lam_g"]) if stats.get("success", False) else None
        else:
            x_vec, stats = solver(nlp, x_start.ravel(), p_vec, *bounds)
        solver_status = str(stats.get("return_status", ""))
        iterations += int(stats.get("iter_count", 0))
        x_sol = np.asarray(x_vec, dtype=float).reshape(m, nf + N_LEGS)
        sol = {"x": x_sol.ravel()}
        pose = pose0.copy()
        pose[:, idx] = x_sol[:, :nf]
        pos, rpy = pose[:, :3], pose[:, 3:]
        done = dict(solver_status=solver_status, iterations=iterations, rounds=rounds)
        if not stats.get("success", False):
            g = np.array(nlp.evaluate(sol["x"], p_vec)[1]).reshape(m, ng)
            binding = _binding(g, x_sol, lbx_r, ubx_r, lbg, ubg, nf, pinned, spec, s, bounded)
            message = f"no repair: IPOPT {solver_status}" + (f"; binding: {binding[0]}" if binding else "")
            return finish(RepairStatus.NO_REPAIR, message, pos, rpy, binding=binding, **done)
        # samples the solver left at the task (to its tolerance) are the task exactly
        near = (np.abs(pose - pose0)[:, :3].max(axis=1) < 1e-6) & (np.abs(pose - pose0)[:, 3:].max(axis=1) < 1e-9)
        near &= ~_violated(platform, pose0, spec.margin, psi_min)
        pose[near] = pose0[near]
        pos, rpy = pose[:, :3], pose[:, 3:]
        bad = _pose_violations(platform, pos, rpy, spec.margin, spec.singularity_margin)
        if bad:
            why = tuple(f"sample {k} (s={s[k]:.6g}) leg {leg + 1}: {reason}" for k, leg, reason in bad)
            message = f"no repair: IPOPT reported {solver_status}, but the IK of its poses fails: {why[0]}"
            return finish(RepairStatus.NO_REPAIR, message, pos, rpy, binding=why, **done)
        branch_gap = float(np.abs(ik(platform, pos, rpy).theta - x_sol[:, nf:]).max())
        if branch_gap > 1e-6:
            message = f"no repair: the solution's drive angles differ from its IK by {branch_gap:.3g} rad (assembly branch)"
            return finish(RepairStatus.NO_REPAIR, message, pos, rpy, **done)
        try:
            check = continuous(pos, rpy)
        except ValueError as exc:  # the waypoint path refuses the samples (two that coincide)
            return finish(RepairStatus.NO_REPAIR, f"no repair: the repaired samples are no waypoint path: {exc}", pos, rpy, **done)
        if check is None or check.feasible:
            message = f"repaired: largest deviation {np.linalg.norm(pos - pos0, axis=1).max():.4g} mm ({rounds} round(s))"
            return finish(RepairStatus.REPAIRED, message, pos, rpy, check=check, binding=_active(x_sol, lbx_r, ubx_r, nf, s), **done)
        theta = x_sol[:, nf:]
        active_drive = (theta - lbx_r[:, nf:] < 1e-6) | (ubx_r[:, nf:] - theta < 1e-6)
        g = np.array(nlp.evaluate(sol["x"], p_vec)[1]).reshape(m, ng)
        active_branch = g[:, N_LEGS : 2 * N_LEGS] - lever < 1e-6 * (1.0 if singular else _RHO_MM)
        raise_margins(check, rounds, active_drive, active_branch)
        x_guess = x_sol
        log.debug("repair round %d: %d violated stretch(es) between samples; margins raised", rounds, len(check.violations))
    return finish(
        RepairStatus.NO_REPAIR,
        f"no repair: after {rounds} round(s) the path through the repaired samples still violates: {check.violations[0].describe()}",
        pos, rpy, check=check, binding=tuple(v.describe() for v in check.violations), **done,
    )  # fmt: skip


def _active(x, lbx, ubx, nf, s, tol=1e-6) -> tuple[str, ...]:
    """Drive bounds that are active at a solution."""
    theta = x[:, nf:]
    out = []
    for k, leg in zip(*np.nonzero(theta - lbx[:, nf:] < tol)):
        out.append(f"sample {k} (s={s[k]:.6g}) leg {leg + 1}: lower drive limit")
    for k, leg in zip(*np.nonzero(ubx[:, nf:] - theta < tol)):
        out.append(f"sample {k} (s={s[k]:.6g}) leg {leg + 1}: upper drive limit")
    return tuple(out)


def _binding(g, x, lbx, ubx, lbg, ubg, nf, pinned, spec, s, bounded) -> tuple[str, ...]:
    """The most violated constraints at IPOPT's last iterate, worst first, with the bounds active there."""
    close = np.abs(g[:, :N_LEGS])
    branch = lbg[:, N_LEGS : 2 * N_LEGS] - g[:, N_LEGS : 2 * N_LEGS]
    dev = g[:, -1] - ubg[:, -1] if bounded else np.zeros(len(g))
    items = []
    unit = "" if spec.singularity_margin > 0 else " mm"
    for k, leg in zip(*np.nonzero(close > 1e-6)):
        items.append((close[k, leg], k, f"closure of leg {leg + 1} violated by {close[k, leg]:.3g} mm"))
    for k, leg in zip(*np.nonzero(branch > 1e-6)):
        items.append((branch[k, leg], k, f"branch / crank-rod margin of leg {leg + 1} violated by {branch[k, leg]:.3g}{unit}"))
    for k in np.flatnonzero(dev > 1e-6):
        over = math.sqrt(g[k, -1]) - spec.max_deviation_mm
        items.append((over, k, f"deviation bound exceeded by {over:.3g} mm"))
    items.sort(key=lambda t: -t[0])
    out = []
    for _, k, what in items[:10]:
        active = []
        if pinned[k]:
            active.append("fixed endpoint")
        if bounded and g[k, -1] >= spec.max_deviation_mm**2 * (1 - 1e-6):
            active.append(f"max_deviation_mm = {spec.max_deviation_mm:g}")
        theta = x[k, nf:]
        limit = np.flatnonzero((theta - lbx[k, nf:] < 1e-6) | (ubx[k, nf:] - theta < 1e-6)) + 1
        if limit.size:
            active.append(f"drive limit of legs {limit.tolist()}")
        tail = f" with {', '.join(active)} active" if active else ""
        out.append(f"sample {k} (s={s[k]:.6g}): {what}{tail}")
    return tuple(out)


def repair_path(platform: Platform, path, spec: RepairSpec | None = None, **kwargs) -> RepairResult:
    """Repair a task path: its waypoints, or ``spec.samples`` samples of a parametric path.

    Parameters
    ----------
    platform : Platform
    path : TaskPath
        ``waypoint_s`` not None: the waypoints are the samples; otherwise
        ``spec.samples`` points evenly spaced in s.
    spec : RepairSpec, optional
    **kwargs
        Passed to :func:`repair_poses`.

    Returns
    -------
    RepairResult

    Raises
    ------
    ValueError
        An invalid spec, or a path that evaluates to non-finite poses.

    Examples
    --------
    >>> from rss_plan.paths import LinePath
    >>> line = LinePath([0.0, 0.0, 270.0], [0.0, 0.0, 295.0])  # leaves the zone at z = 288.38 mm
    >>> r = repair_path(Platform.paper(), line, RepairSpec(free=("z",), fixed_endpoints=False, samples=6), interpolate=False)
    >>> r.status.value, round(float(r.positions[-1, 2]), 2)
    ('repaired', 288.38)
    """
    spec = RepairSpec() if spec is None else spec
    _validate_spec(spec)
    if path.waypoint_s is not None:
        s = np.asarray(path.waypoint_s, dtype=float)
    else:
        s = np.linspace(float(path.s_start), float(path.s_end), spec.samples)
    sample = path.evaluate(s)
    return repair_poses(platform, sample.position, sample.orientation, spec, s=s, **kwargs)


def repair_problem(problem, path=None, **kwargs) -> RepairResult:
    """Repair a problem's task path with its ``[repair]`` table.

    Parameters
    ----------
    problem : Problem
    path : TaskPath, optional
        Default: the problem's ``[path]``.
    **kwargs
        Passed to :func:`repair_poses`.

    Returns
    -------
    RepairResult

    Raises
    ------
    ProblemFileError
        No ``[path]``, or an invalid one.

    Examples
    --------
    >>> from rss_plan.problem import problem_from_dict
    >>> problem = problem_from_dict({"path": {"kind": "line", "start": [0, 0, 250], "end": [0, 0, 260]}})
    >>> repair_problem(problem).status.value
    'already_feasible'
    """
    if path is None:
        path = problem.require_path()
    return repair_path(problem.platform, path, problem.repair, **kwargs)




def write_repair_csv(path, result: RepairResult):
    """Write a repaired path: one row per sample, columns :data:`REPAIR_COLUMNS`.

    The file is a waypoint file of ``CONVENTIONS.md`` (``[path] kind =
    "waypoints"``, ``file = ...``), so ``rss-plan plan`` reads it directly;
    the drive angles are the IK of each pose.

    Parameters
    ----------
    path : str or Path
        The CSV file; its folder is created.
    result : RepairResult
        A repaired (or already feasible) result.

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        The result holds no repaired path (``NO_REPAIR``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> z = np.array([250.0, 260.0, 270.0])
    >>> r = repair_poses(Platform.paper(), np.stack([0 * z, 0 * z, z], axis=1), interpolate=False)
    >>> f = write_repair_csv(pathlib.Path(tempfile.mkdtemp()) / "r.csv", r)
    >>> f.read_text().splitlines()[0]
    'x,y,z,roll,pitch,yaw,theta_1,theta_2,theta_3,theta_4,theta_5,theta_6'
    """
    from pathlib import Path

    if not result.repaired:
        raise ValueError(f"no repaired path to write: {result.message}")
    data = np.column_stack([result.positions, result.orientation, result.theta]) + 0.0  # no "-0"
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, data, fmt="%.17g", delimiter=",", header=",".join(REPAIR_COLUMNS), comments="")
    return path
