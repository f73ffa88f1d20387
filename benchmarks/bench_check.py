"""The continuous feasibility check on a dense waypoint path: adaptive sampling against the dense grid.

The path: the 1000-point repaired helix (what ``rss-plan repair
problems/repair_helix_above.toml`` writes with ``samples = 1000``, as
benchmarks/bench_jerk.py builds it; 200 points with ``--quick``), s the
waypoint index, checked at the default resolution 1e-3 (a dense grid of
1e6 samples). Baselines measured in the same run: ``check_path(...,
adaptive=False)``, and the plan (no jerk limit) and the repair with every
check in them made dense (their modules' ``check_path`` swapped for the
dense one while the baseline runs). CPU times (``time.process_time``, best
of three): the machine is shared.
"""

from __future__ import annotations

import contextlib
import functools
import tempfile
import time
from pathlib import Path

from _bench import Row
from bench_jerk import PROBLEMS, _repaired_helix

from rss_plan.analysis.feasibility import check_path
from rss_plan.planning import guard_check
from rss_plan.planning.repair import assess, solve
from rss_plan.problem import load_problem, plan_problem, repair_problem


def _cpu(fn, repeat: int = 3):
    """The result of the last call and the smallest CPU time of ``repeat`` calls [s]."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return out, best


@contextlib.contextmanager
def _dense(*modules):
    """Every ``check_path`` these modules call is the dense check while inside."""
    saved = [m.check_path for m in modules]
    for m in modules:
        m.check_path = functools.partial(check_path, adaptive=False)
    try:
        yield
    finally:
        for m, f in zip(modules, saved):
            m.check_path = f


def run(quick: bool = False) -> list[Row]:
    points = 200 if quick else 1000
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        plan = _repaired_helix(tmp, points)
        helix = load_problem(plan)
        path, platform, guard = helix.require_path(), helix.platform, helix.guard
        guarded = {
            "singularity_margin": guard.min_crank_rod_margin,
            "platform_margin": guard.min_platform_margin,
        }
        for what, kw in (("the plan's guard", guarded), ("C1, C2 only", {})):
            fast, t_fast = _cpu(lambda kw=kw: check_path(platform, path, **kw))
            dense, t_dense = _cpu(lambda kw=kw: check_path(platform, path, adaptive=False, **kw))
            same = fast.feasible == dense.feasible and len(fast.violations) == len(dense.violations)
            same = same and abs(fast.smallest.value - dense.smallest.value) <= 1e-9
            rows.append(
                Row(
                    f"check_path repaired helix ({points} points), {what}: adaptive vs dense (CPU s)",
                    t_fast,
                    t_dense,
                    "s",
                    f"samples {fast.samples} vs {dense.samples};"
                    f" {'same answer' if same else 'ANSWERS DIFFER'}",
                )
            )
        plan_problem(helix)
        adaptive, t_plan = _cpu(lambda: plan_problem(helix))
        with _dense(guard_check):
            dense, t_plan_dense = _cpu(lambda: plan_problem(helix))
        rows.append(
            Row(
                f"plan repaired helix ({points} points, no jerk): adaptive vs dense check (CPU s)",
                t_plan,
                t_plan_dense,
                "s",
                f"duration {adaptive.duration:.4f} vs {dense.duration:.4f} s",
            )
        )
        text = (
            (PROBLEMS / "repair_helix_above.toml").read_text().replace("samples = 120", f"samples = {points}")
        )
        (tmp / "repair.toml").write_text(text)
        problem = load_problem(tmp / "repair.toml")
        fixed, t_rep = _cpu(lambda: repair_problem(problem), repeat=1)
        with _dense(solve, assess):
            fixed_dense, t_rep_dense = _cpu(lambda: repair_problem(problem), repeat=1)
        rows.append(
            Row(
                f"repair helix ({points} samples) with re-check: adaptive vs dense check (CPU s)",
                t_rep,
                t_rep_dense,
                "s",
                f"<= 2 s; {fixed.status.value} vs {fixed_dense.status.value}",
            )
        )
    return rows
