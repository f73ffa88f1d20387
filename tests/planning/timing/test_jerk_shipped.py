"""Every shipped problem with a path plans jerk-limited with the NLP: within every limit at the samples, on
the path.

The limits are checked here from the written columns themselves (the drive
rates against [limits], the jerk as the difference of the sampled
accelerations times the rate), the path by the rod lengths (the theta
columns close every rod for the pose columns) and by the task path at the
sampled s.
"""

from __future__ import annotations

import numpy as np
import pytest

from rss_plan.kinematics.core import crank_tips, platform_joints_world
from rss_plan.planning.timing import JerkOptions
from rss_plan.problem import load_problem, plan_problem

from _repo import PROBLEMS_DIR

PROBLEMS = PROBLEMS_DIR
#: Shipped problems whose path plans (the repair_* files describe paths that leave the zone on purpose, and
#: stewartjs_singular_circle one that the guard refuses).
PLANNED = [
    "figure_eight",
    "hobby_horns",
    "nichub_circle",
    "paper_spiral",
    "payload_spiral",
    "pick_and_place",
    "stewartjs_circle",
    "tilted_circle",
]
TOL = 1e-3  # 0.1 %


@pytest.mark.parametrize("name", PLANNED)
def test_shipped_problem_plans_jerk_limited_with_the_nlp(name):
    problem = load_problem(PROBLEMS / f"{name}.toml")
    limits = problem.limits
    assert np.isfinite(limits.jerk).all(), "every shipped problem with a path states a jerk limit"
    new = plan_problem(problem, jerk=JerkOptions())
    report = new.jerk_report
    assert report.method == "optimal" and not report.fallback, report.reason
    rate = 1.0 / float(new.t[1] - new.t[0])
    np.testing.assert_allclose(np.diff(new.t), 1.0 / rate, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(new.omega) / limits.velocity) <= 1 + TOL
    assert np.max(np.abs(new.alpha) / limits.acceleration) <= 1 + TOL
    assert np.max(np.abs(np.diff(new.alpha, axis=0)) * rate / limits.jerk) <= 1 + TOL
    # rest to rest
    assert np.abs(new.omega[[0, -1]]).max() <= 1e-9 and np.abs(new.alpha[[0, -1]]).max() <= 1e-6
    # on the path: the pose columns are the task path at the sampled s, and the theta columns close every rod
    task = problem.require_path().evaluate(np.asarray(new.s, dtype=float))
    assert np.abs(task.position - new.position).max() <= 1e-3
    platform = problem.platform
    gap = np.linalg.norm(
        platform_joints_world(platform, new.position, new.orientation) - crank_tips(platform, new.theta),
        axis=-1,
    )
    assert np.abs(gap - platform.rod_lengths).max() <= 1e-3
    # between the velocity/acceleration optimum and, within a few samples, the smoothing method
    va = plan_problem(problem)
    old = plan_problem(problem, jerk=JerkOptions(method="smoothing"))
    assert new.duration >= va.duration
    assert new.duration <= old.duration + 3.0 / rate
