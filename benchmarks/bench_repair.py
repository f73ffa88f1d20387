"""Repairing a 1000-point path: the CasADi NLP with IPOPT against scipy.optimize on the same NLP.

The task: a helix of 30 mm radius rising from z = 240 to 290 mm (above the
zone near z = 278 mm), 1000 waypoints, x, y and z free, smoothness 1, the
end allowed to move. Both solvers get the same NLP (variables, constraints,
objective, bounds, warm start and exact derivatives: the casadi functions
IPOPT uses) through :func:`rss_plan.planning.repair.repair_poses`'s ``solver``
argument, so the result of each is verified the same way. The baseline is
scipy's ``trust-constr`` (sparse Jacobian and Hessian; SLSQP is dense in the
9000 variables and does not finish); it gets a time budget, and its figure
is the time it took (or the budget, when it stopped there).

The nearest repair (issue 14): a z-only repair of a 150-waypoint helix that
rises above the zone, against the exact projection of its waypoints onto the
zone's upper bound (:mod:`rss_plan.planning.repair.assess`): the largest drop
of a repaired waypoint below its projection against 1.5 times the worst drop
that one interval of the projection's path needs (its two end waypoints
lowered together), and the largest move of a waypoint one, and two or more,
intervals from every violating interval (whose own intervals pass under the
projection) against 1e-3 mm; each with the figure of equal deviation weights
(before clean waypoints weighed 100 times more) measured in the same run.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from _bench import Row
from scipy.optimize import Bounds, NonlinearConstraint, minimize

from rss_plan import Platform
from rss_plan.analysis.feasibility import check_path
from rss_plan.paths import WaypointPath
from rss_plan.planning.repair import repair_nlp, repair_poses, solve
from rss_plan.planning.repair.assess import interval_drop, projection_z
from rss_plan.problem import RepairSpec


def helix(n: int) -> np.ndarray:
    s = np.linspace(0.0, 20.0, n)
    return np.column_stack([30 * np.sin(0.4 * s), 30 * np.cos(0.4 * s), 240 + 2.5 * s])


def scipy_solver(budget_s: float):
    """A ``solver`` for repair_poses: scipy trust-constr on the RepairNLP, exact sparse derivatives."""

    def solve(nlp, x0, p, lbx, ubx, lbg, ubg):
        grad_f = nlp.solver.get_function("nlp_grad_f")
        jac_g = nlp.solver.get_function("nlp_jac_g")
        hess_l = nlp.solver.get_function("nlp_hess_l")
        ng = len(lbg)

        def csc(m):
            m = m.tocsc() if hasattr(m, "tocsc") else m
            return sp.csc_matrix(m)

        def full(triu):
            h = csc(triu.sparse())
            return h + h.T - sp.diags(h.diagonal())

        fun = lambda x: float(grad_f(x, p)[0])  # noqa: E731
        jac = lambda x: np.array(grad_f(x, p)[1]).ravel()  # noqa: E731
        hess = lambda x: full(hess_l(x, p, 1.0, np.zeros(ng)))  # noqa: E731
        g_fun = lambda x: np.array(jac_g(x, p)[0]).ravel()  # noqa: E731
        g_jac = lambda x: csc(jac_g(x, p)[1].sparse())  # noqa: E731
        g_hess = lambda x, v: full(hess_l(x, p, 0.0, v))  # noqa: E731
        t0 = time.perf_counter()
        stopped = {"budget": False}

        def callback(xk, state):
            if time.perf_counter() - t0 > budget_s:
                stopped["budget"] = True
                return True
            return False

        res = minimize(
            fun, x0, jac=jac, hess=hess, method="trust-constr",
            bounds=Bounds(lbx, ubx, keep_feasible=False),
            constraints=[NonlinearConstraint(g_fun, lbg, ubg, jac=g_jac, hess=g_hess)],
            options={"maxiter": 100000, "gtol": 1e-8, "xtol": 1e-12, "verbose": 0},
            callback=callback,
        )  # fmt: skip
        ok = res.status in (1, 2) and res.constr_violation < 1e-6
        status = "budget" if stopped["budget"] else res.message
        return res.x, {"return_status": status, "iter_count": res.nit, "success": ok, "objective": res.fun}

    return solve


def nearest_rows(platform: Platform, m: int = 150) -> list[Row]:
    """The z-only helix above the zone: how far below the exact projection the repair puts its waypoints.

    The repair as shipped, and the same with equal deviation weights (``solve._CLEAN_WEIGHT = 1``, the
    objective before waypoints of clean intervals weighed more), both in this run.
    """
    u = np.linspace(0.0, 1.0, m)
    task = np.column_stack([32 * np.cos(3 * np.pi * u), 32 * np.sin(3 * np.pi * u), 262 + 28 * u])
    proj = projection_z(platform, task)
    projected = task.copy()
    projected[:, 2] = proj
    check = check_path(platform, WaypointPath(projected), resolution=1e-3)
    bad = sorted({j for v in check.violations for j in range(v.waypoints[0], v.waypoints[1])})
    need = max(interval_drop(platform, projected, None, j) for j in bad)
    distance = np.array([min(min(abs(k - j), abs(k - j - 1)) for j in bad) for k in range(m)])
    spec = RepairSpec(free=("z",), fixed_endpoints=False, resolution=1e-3)

    def figures():
        t0 = time.perf_counter()
        result = repair_poses(platform, task, spec=spec)
        seconds = time.perf_counter() - t0
        assert result.repaired and result.check.feasible, result.message
        below = proj - result.positions[:, 2]
        return (
            below.max(),
            np.abs(below[distance == 1]).max(),
            np.abs(below[distance >= 2]).max(),
            result.rounds,
            seconds,
        )

    drop, near, far, rounds, seconds = figures()
    clean_weight = solve._CLEAN_WEIGHT
    try:
        solve._CLEAN_WEIGHT = 1.0
        drop_eq, near_eq, far_eq, _, _ = figures()
    finally:
        solve._CLEAN_WEIGHT = clean_weight
    note = (
        f"{len(bad)} of {m - 1} intervals leave the zone; worst need {need:.4f} mm; {rounds} rounds,"
        f" {seconds:.2f} s"
    )
    return [
        Row(f"z-only helix ({m} wp): largest drop below projection [mm]", float(drop), 1.5 * need, "mm",
            f"ratio >= 1 ({drop / need:.3g} R; equal weights {drop_eq / need:.3g} R); " + note),
        Row("z-only helix: largest move, 1 interval from a violation [mm]",
            float(max(near, 1e-12)), 1e-3, "mm", f"ratio >= 1; equal weights {near_eq:.2g} mm"),
        Row("z-only helix: largest move, 2+ intervals from a violation [mm]",
            float(max(far, 1e-12)), 1e-3, "mm", f"ratio >= 1; equal weights {far_eq:.2g} mm"),
    ]  # fmt: skip


def run(quick: bool = False) -> list[Row]:
    platform = Platform.paper()
    n = 200 if quick else 1000
    budget = 60.0 if quick else 300.0
    positions = helix(n)
    spec = RepairSpec(free=("x", "y", "z"), smoothness=1.0, fixed_endpoints=False, resolution=1e-2)
    t0 = time.perf_counter()
    nlp = repair_nlp(n, spec.free, False, False)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    nlp.warm_solver()  # the warm-started IPOPT of the rounds after the first (built once per shape too)
    build_warm = time.perf_counter() - t0
    repair_poses(platform, positions, spec=spec, interpolate=False)  # warm: numba, casadi
    t0 = time.perf_counter()
    fast = repair_poses(platform, positions, spec=spec, interpolate=False)
    t_fast = time.perf_counter() - t0
    assert fast.repaired, fast.message
    t0, c0 = time.perf_counter(), time.process_time()
    full = repair_poses(platform, positions, spec=spec)
    t_full, c_full = time.perf_counter() - t0, time.process_time() - c0
    assert full.repaired and full.check.feasible, full.message
    fine_spec = RepairSpec(
        free=spec.free, smoothness=spec.smoothness, fixed_endpoints=False
    )  # resolution 1e-3
    t0 = time.perf_counter()
    fine = repair_poses(platform, positions, spec=fine_spec)
    t_fine = time.perf_counter() - t0
    assert fine.repaired and fine.check.feasible, fine.message
    t0 = time.perf_counter()
    base = repair_poses(platform, positions, spec=spec, interpolate=False, solver=scipy_solver(budget))
    t_base = time.perf_counter() - t0
    gap = float(np.abs(base.last_positions - fast.positions).max())
    note = (
        f"scipy {base.solver_status!s:.40}, {base.iterations} it; IPOPT {fast.iterations} it; gap"
        f" {gap:.2g} mm"
    )
    return [
        Row(
            f"repair NLP, {n} points (x, y, z free), IPOPT vs trust-constr",
            t_fast,
            t_base,
            "s",
            "<= 2 s, >= 10x; " + note,
        ),
        Row(
            f"repair + re-check (resolution 0.01), {n} points",
            t_full,
            t_base,
            "s",
            f"<= 2 s; {full.rounds} rounds, {c_full:.2f} s CPU",
        ),
        Row(
            f"repair + re-check (resolution 0.001), {n} points", t_fine, t_base, "s", f"{fine.rounds} rounds"
        ),
        Row(
            f"NLP build (once per shape), {n} points",
            build,
            t_base,
            "s",
            f"+ {build_warm:.2f} s for the warm-start solver",
        ),
        *nearest_rows(platform),
    ]
