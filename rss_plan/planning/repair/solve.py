"""The repair: nearest feasible poses to a sampled task path (the NLP of :mod:`.nlp`), verified and re-solved in rounds.

Every solution is verified by :func:`rss_plan.ik` at the samples and by the
continuous check (:func:`rss_plan.feasibility.check_path`) of the path
through them as the planner reads it (:class:`rss_plan.paths.WaypointPath`).
Where that path leaves the feasible set between samples, the margins of the
neighbouring samples are raised and the NLP solved again, warm-started from
the previous primal-dual solution. A path that still fails is never returned
as repaired; a repair that cannot proceed is ``NO_REPAIR`` with a
:class:`RepairReason`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..._validation import readonly
from ...feasibility import Condition, check_path
from ...geometry import N_LEGS, Platform
from ...kinematics import ik
from ..nlp import geometry_vector, ipopt_solve, repair_nlp
from .result import RepairReason, RepairResult, RepairStatus
from .spec import POSE_COORDINATES, RepairSpec
from .start import branch_guess, feasible_start, pose_violations, rotation_angle, violated

__all__ = ["repair_poses", "repair_path", "repair_problem", "MAX_SAMPLES"]

if TYPE_CHECKING:
    from ...paths import TaskPath
    from ...problem import Problem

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
#: Memory the repair NLP may take [bytes], and what one sample takes (the NLP, its derivatives and IPOPT's KKT system, rounded up).
MEMORY_BUDGET_BYTES = 2 * 1024**3
_BYTES_PER_SAMPLE = 128 * 1024
#: Most samples (waypoints, or ``[repair] samples``) of one repair: refused before the NLP is built.
MAX_SAMPLES = MEMORY_BUDGET_BYTES // _BYTES_PER_SAMPLE


def _validate_poses(positions, orientation) -> tuple[np.ndarray, np.ndarray]:
    pos = np.array(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] < 2:
        raise ValueError(f"expected positions of shape (m, 3) with m >= 2, got {pos.shape}")
    if pos.shape[0] > MAX_SAMPLES:
        raise ValueError(f"a repair takes at most {MAX_SAMPLES} samples (a memory budget of {MEMORY_BUDGET_BYTES / 1024**3:g} GiB), "
                         f"got {pos.shape[0]}")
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
    if spec.samples > MAX_SAMPLES:
        raise ValueError(f"RepairSpec.samples ([repair] samples) must be at most {MAX_SAMPLES} "
                         f"(a memory budget of {MEMORY_BUDGET_BYTES / 1024**3:g} GiB), got {spec.samples}")


def repair_poses(
    platform: Platform,
    positions: npt.ArrayLike,
    orientation: npt.ArrayLike | None = None,
    spec: RepairSpec | None = None,
    *,
    s: npt.ArrayLike | None = None,
    interpolate: bool = True,
    max_rounds: int = _ROUNDS,
    solver: Callable | None = None,
) -> RepairResult:
    """The nearest feasible poses to a sampled task path (the NLP of :mod:`rss_plan.planning.repair.nlp`).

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
        :class:`~rss_plan.planning.repair.nlp.RepairNLP` (stats: ``return_status``, ``iter_count``,
        ``success``); default IPOPT. For comparisons on the same NLP.

    Returns
    -------
    RepairResult
        ``ALREADY_FEASIBLE`` (unchanged), ``REPAIRED`` or ``NO_REPAIR`` (with
        IPOPT's status and the binding constraint in the message).

    Raises
    ------
    ValueError
        Shapes, non-finite poses, more than :data:`MAX_SAMPLES` samples, a
        margin that leaves no drive range, ``max_rounds < 1``.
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
        leg = int(np.argmax(lo > hi))
        width = math.degrees(platform.drive_limits[leg, 1] - platform.drive_limits[leg, 0])
        raise ValueError(f"margin {math.degrees(spec.margin):.4g} deg leaves no drive range: leg {leg + 1}'s range is {width:.4g} deg, "
                         f"so [repair] margin_deg must be below {width / 2:.4g}")
    if spec.singularity_margin >= math.pi / 2:
        raise ValueError(f"singularity margin must be below 90 deg, got {math.degrees(spec.singularity_margin):.4g} deg")
    singular = spec.singularity_margin > 0
    bounded = math.isfinite(spec.max_deviation_mm)
    # the smallest crank-rod angle a solution keeps, and that as a bound on the branch value
    psi_min = spec.singularity_margin if singular else 2.0 * _LEVER_MIN_MM / 150.0
    lever0 = math.sin(spec.singularity_margin) + 1e-9 if singular else _LEVER_MIN_MM

    def finish(status, message, pos, rpy, *, reason=None, solver_status="", iterations=0, rounds=0, check=None, binding=()):
        ok = status is not RepairStatus.NO_REPAIR
        dev = np.linalg.norm(pos - pos0, axis=1)
        odev = rotation_angle(rpy0, rpy)
        out_pos = pos.copy() if ok else np.full_like(pos, np.nan)
        out_rpy = rpy.copy() if ok else np.full_like(rpy, np.nan)
        theta = ik(platform, pos, rpy).theta if ok else np.full((m, N_LEGS), np.nan)
        arrays = (readonly(a) for a in (s, pos0, rpy0, out_pos, out_rpy, theta, pos, rpy, dev, odev))
        seconds = time.perf_counter() - t_start
        log.info("repair: %s (%s, %d iterations, %.3f s)", message, solver_status, iterations, seconds)
        return RepairResult(status, message, *arrays, solver_status, iterations, rounds, seconds, check, tuple(binding), reason)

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

    check = None
    # already feasible: nothing to do
    samples_ok = not pose_violations(platform, pos0, rpy0, spec.margin, spec.singularity_margin)
    if samples_ok:
        check = continuous(pos0, rpy0)
        if check is None or check.feasible:
            return finish(RepairStatus.ALREADY_FEASIBLE, "the task is feasible; nothing to repair", pos0, rpy0, check=check)
        raise_margins(check, 0)  # violations between feasible samples only

    # fixed coordinates of an infeasible sample: no repair can exist
    if nf == 0:
        why = RepairReason.NOTHING_FREE
        return finish(RepairStatus.NO_REPAIR, f"no repair: {why.text}", pos0, rpy0, reason=why)
    pinned = np.zeros(m, dtype=bool)
    if spec.fixed_endpoints:
        pinned[[0, -1]] = True
    for k in np.flatnonzero(pinned):
        bad = pose_violations(platform, pos0[k : k + 1], rpy0[k : k + 1], spec.margin, spec.singularity_margin)
        if bad:
            _, leg, reason = bad[0]
            why = f"fixed endpoint {k} (s={s[k]:.6g}) is infeasible: leg {leg + 1} {reason}"
            message = f"no repair: {why}; set fixed_endpoints = false to let it move"
            return finish(RepairStatus.NO_REPAIR, message, pos0, rpy0, reason=RepairReason.FIXED_ENDPOINT, binding=(why,))

    nlp = repair_nlp(m, free, bounded, singular)
    ng = nlp.per_sample[1]
    task_vec = np.concatenate([pos0, rpy0], axis=1).ravel()
    p_vec = np.concatenate([task_vec, geometry_vector(platform), [spec.position_weight, spec.orientation_weight, spec.smoothness]])
    pose0 = np.concatenate([pos0, rpy0], axis=1)
    start = feasible_start(platform, pose0, idx, pinned, spec.margin + 2 * _SAFETY_RAD, 1.5 * psi_min)
    x_guess = np.concatenate([start[:, idx], branch_guess(platform, start[:, :3], start[:, 3:])], axis=1)
    lbx = np.concatenate([np.full((m, nf), -np.inf), np.broadcast_to(lo, (m, N_LEGS))], axis=1)
    ubx = np.concatenate([np.full((m, nf), np.inf), np.broadcast_to(hi, (m, N_LEGS))], axis=1)
    lbx[pinned, :nf] = ubx[pinned, :nf] = pose0[pinned][:, idx]
    iterations = 0
    duals = None
    pos, rpy = pos0, rpy0  # the last iterate (and its check) of the rounds, the task before the first
    done = dict(solver_status="", iterations=0, rounds=0)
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
        closed = lbx_r[:, nf:] > ubx_r[:, nf:]
        if closed.any():  # the raised margins leave a drive no range: no round can follow
            k, leg = (int(v) for v in np.argwhere(closed)[0])
            width = math.degrees(platform.drive_limits[leg, 1] - platform.drive_limits[leg, 0])
            raised = math.degrees(extra[k, leg])
            why = f"sample {k} (s={s[k]:.6g}) leg {leg + 1}: drive range {width:.4g} deg, margin raised by {raised:.3g} deg"
            reason = RepairReason.NO_DRIVE_RANGE_LEFT
            message = f"no repair: {reason.text}: {why}"
            return finish(RepairStatus.NO_REPAIR, message, pos, rpy, reason=reason, check=check, binding=(why,), **done)
        x_start = np.clip(x_guess, lbx_r, ubx_r)
        bounds = (lbx_r.ravel(), ubx_r.ravel(), lbg.ravel(), ubg.ravel())
        if solver is None:  # rounds after the first start from the last primal-dual solution
            x_vec, stats = ipopt_solve(nlp, x_start.ravel(), p_vec, *bounds, duals=duals)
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
            return finish(RepairStatus.NO_REPAIR, message, pos, rpy, reason=RepairReason.SOLVER_FAILED, binding=binding, **done)
        # samples the solver left at the task (to its tolerance) are the task exactly
        near = (np.abs(pose - pose0)[:, :3].max(axis=1) < 1e-6) & (np.abs(pose - pose0)[:, 3:].max(axis=1) < 1e-9)
        near &= ~violated(platform, pose0, spec.margin, psi_min)
        pose[near] = pose0[near]
        pos, rpy = pose[:, :3], pose[:, 3:]
        bad = pose_violations(platform, pos, rpy, spec.margin, spec.singularity_margin)
        if bad:
            why = tuple(f"sample {k} (s={s[k]:.6g}) leg {leg + 1}: {reason}" for k, leg, reason in bad)
            message = f"no repair: IPOPT reported {solver_status}, but the IK of its poses fails: {why[0]}"
            return finish(RepairStatus.NO_REPAIR, message, pos, rpy, reason=RepairReason.IK_DISAGREES, binding=why, **done)
        branch_gap = float(np.abs(ik(platform, pos, rpy).theta - x_sol[:, nf:]).max())
        if branch_gap > 1e-6:
            message = f"no repair: the solution's drive angles differ from its IK by {branch_gap:.3g} rad (assembly branch)"
            return finish(RepairStatus.NO_REPAIR, message, pos, rpy, reason=RepairReason.BRANCH_DISAGREES, **done)
        try:
            check = continuous(pos, rpy)
        except ValueError as exc:  # the waypoint path refuses the samples (two that coincide)
            message = f"no repair: the repaired samples are no waypoint path: {exc}"
            return finish(RepairStatus.NO_REPAIR, message, pos, rpy, reason=RepairReason.NOT_A_WAYPOINT_PATH, **done)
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
        pos, rpy, reason=RepairReason.STILL_VIOLATED, check=check, binding=tuple(v.describe() for v in check.violations), **done,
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


def repair_path(platform: Platform, path: TaskPath, spec: RepairSpec | None = None, **kwargs) -> RepairResult:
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
        As :func:`repair_poses`; and, when the path through the samples is
        checked (``interpolate``), ``NO_REPAIR`` with reason ``TOO_COARSE``
        where the samples pass but the task itself does not: the samples
        cannot represent the task (more ``spec.samples`` are needed).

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
    result = repair_poses(platform, sample.position, sample.orientation, spec, s=s, **kwargs)
    if result.status is not RepairStatus.ALREADY_FEASIBLE or not kwargs.get("interpolate", True):
        return result
    task = check_path(platform, path, margin=spec.margin, singularity_margin=spec.singularity_margin, resolution=spec.resolution)
    if task.feasible:
        return result
    # the samples (and the path through them) pass, the task does not: "nothing to repair" would be false
    reason = RepairReason.TOO_COARSE
    message = (f"no repair: {reason.text}: the task violates {task.violations[0].describe()}, but its {len(s)} samples and "
               f"the path through them do not; raise [repair] samples")
    nan = np.full_like(result.positions, np.nan)
    return dataclasses.replace(
        result, status=RepairStatus.NO_REPAIR, reason=reason, message=message, positions=readonly(nan), orientation=readonly(nan),
        theta=readonly(np.full_like(result.theta, np.nan)), check=task, binding=tuple(v.describe() for v in task.violations),
    )  # fmt: skip


def repair_problem(problem: Problem, path: TaskPath | None = None, **kwargs) -> RepairResult:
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
