"""The singularity guard: [limits] min_platform_margin and min_crank_rod_deg in check, plan, workspace and
stream."""

import math

import numpy as np
import pytest

from rss_plan import Platform, ik
from rss_plan.analysis.feasibility import Condition, check_path
from rss_plan.analysis.workspace import operating_zone
from rss_plan.errors import ProblemFileError
from rss_plan.kinematics.core import crank_rod_margin, crank_tips, platform_joints_world
from rss_plan.kinematics.singularity import GUARD_OFF, SingularityGuard, platform_margin, zone_guard
from rss_plan.planning.streaming import Streamer, check_configurations
from rss_plan.planning.timing.optimal import InfeasibleReason, TrajectoryStatus
from rss_plan.problem import check_problem, load_problem, plan_problem, problem_from_dict

from _repo import DATA_DIR, PROBLEMS_DIR

PROBLEMS = PROBLEMS_DIR
NEAR = DATA_DIR / "near_singular_line.toml"
SHIPPED_PATHS = sorted(
    p
    for p in PROBLEMS.glob("*.toml")
    if "[path]" in p.read_text() and "[design]" not in p.read_text() and "singular" not in p.stem
)


def hadamard_reference(platform, pos, rpy, theta):
    """|det W| / prod |W_i| of the unit rod directions and their moments / mean |B~|, with numpy only."""
    joints = platform_joints_world(platform, pos, rpy)
    rods = joints - crank_tips(platform, theta)
    unit = rods / np.linalg.norm(rods, axis=-1, keepdims=True)
    arm = joints - np.asarray(pos)[..., None, :]
    length = np.mean(np.linalg.norm(platform.platform_joints, axis=1))
    w = np.concatenate([unit, np.cross(arm, unit) / length], axis=-1)
    return np.abs(np.linalg.det(w)) / np.prod(np.linalg.norm(w, axis=-1), axis=-1)


def near_problem(tmp_path, **limits):
    """The near-singular line with a [limits] table of ``limits``."""
    path = tmp_path / "near.toml"
    path.write_text(NEAR.read_text() + "\n[limits]\n" + "".join(f"{k} = {v}\n" for k, v in limits.items()))
    return load_problem(path)


def line_problem(tmp_path, text: str):
    path = tmp_path / "line.toml"
    path.write_text(text)
    return load_problem(path)


def test_platform_margin_is_the_streamers_and_the_hadamard_ratio():
    rng = np.random.default_rng(3)
    p = Platform.paper()
    pos = np.column_stack([rng.uniform(-40, 40, 200), rng.uniform(-40, 40, 200), rng.uniform(225, 270, 200)])
    rpy = rng.uniform(-0.15, 0.15, (200, 3))
    theta = ik(p, pos, rpy).theta
    ok = np.isfinite(theta).all(axis=1)
    assert ok.sum() > 150
    ours = platform_margin(p, pos, rpy)
    assert np.allclose(ours[ok], hadamard_reference(p, pos[ok], rpy[ok], theta[ok]), rtol=1e-9, atol=1e-12)
    assert np.isnan(ours[~ok]).all()
    for k in np.flatnonzero(ok)[:20]:  # the streamer's guard reports the same number for the same pose
        check = check_configurations(p, theta[k : k + 1], np.concatenate([pos[k], rpy[k]]))
        assert check.margins[0, 1] == pytest.approx(ours[k], rel=1e-9)


def test_the_near_singular_line_really_is_near_singular():
    problem = load_problem(NEAR)
    s = np.linspace(0.0, 1.0, 3001)
    smp = problem.path.evaluate(s)
    result = ik(problem.platform, smp.position, smp.orientation)
    assert result.feasible.all()  # every leg closes within range: only the guard can refuse it
    m = platform_margin(problem.platform, smp.position, smp.orientation)
    assert m[0] > 0.01 and m.min() < 1.6e-5


def test_check_refuses_the_near_singular_line_with_the_guards_reason():
    problem = load_problem(NEAR)
    result = check_problem(problem)
    assert not result.feasible
    (stretch,) = [v for v in result.violations if v.condition is Condition.PLATFORM]
    assert [v.condition for v in result.violations] == [Condition.PLATFORM] and stretch.leg == 0
    guard = problem.guard.min_platform_margin
    smp = problem.path.evaluate(
        np.array([stretch.s_start - 2 * result.tolerance, stretch.s_start + 2 * result.tolerance])
    )
    before, after = platform_margin(problem.platform, smp.position, smp.orientation)
    assert before >= guard > after  # the bisected crossing
    pose = problem.path.evaluate(np.array([stretch.worst_s]))
    assert np.allclose(stretch.worst_pose[:3], pose.position[0])
    assert stretch.worst == pytest.approx(
        -result.platform.value
    )  # one stretch: its worst is the path's smallest margin
    assert result.platform.value < 0 and "platform singularity margin below the guard" in stretch.describe()
    assert "pose x, y, z" in stretch.describe()


def test_plan_refuses_the_near_singular_line_and_names_s_and_pose():
    problem = load_problem(NEAR)
    result = plan_problem(problem)
    assert result.status is TrajectoryStatus.INFEASIBLE
    point = result.infeasible
    assert point.reason is InfeasibleReason.PLATFORM_SINGULARITY and point.leg == 0
    check = check_problem(problem)
    assert point.s == pytest.approx(check.violations[0].s_start)
    assert np.allclose(point.position, problem.path.evaluate(np.array([point.s])).position[0])
    assert (
        "platform singularity margin below the guard" in result.message
        and f"s = {point.s:.6g}" in result.message
    )
    summary = result.summary()
    assert summary["condition"] == "platform_singularity" and summary["leg"] == 0


def test_with_the_guard_off_the_same_line_checks_and_plans(tmp_path):
    problem = near_problem(tmp_path, min_platform_margin=0)
    assert problem.guard.min_platform_margin == 0.0
    assert check_problem(problem).feasible
    result = plan_problem(problem)
    assert result.feasible and result.duration > 0


def test_crank_rod_guard_refuses_what_the_drive_range_allows(tmp_path):
    text = '[limits]\nmin_crank_rod_deg = 20\n[path]\nkind = "line"\nstart = [0, 0, 260]\nend = [0, 0, 286]\n'
    problem = line_problem(tmp_path, text)
    check = check_problem(problem)
    hits = [v for v in check.violations if v.condition is Condition.SINGULARITY]
    assert hits and all(1 <= v.leg <= 6 for v in hits)
    smp = problem.path.evaluate(np.array([hits[0].s_start + 1e-6, hits[0].s_start - 1e-3]))
    crank = crank_rod_margin(
        problem.platform, smp.position, smp.orientation, ik(problem.platform, smp.position).theta
    )
    assert crank[0].min() < math.radians(20) <= crank[1].min()
    point = plan_problem(problem).infeasible
    assert point.reason is InfeasibleReason.CRANK_ROD_SINGULARITY and 1 <= point.leg <= 6
    off = line_problem(tmp_path, text.replace("= 20", "= 0"))
    assert check_problem(off).feasible


@pytest.mark.parametrize("path", SHIPPED_PATHS, ids=lambda p: p.stem)
def test_shipped_problems_are_not_refused_by_the_default_guard(path):
    problem = load_problem(path)
    assert problem.guard == SingularityGuard()  # no shipped file changes the defaults
    guarded = check_problem(problem)
    off = check_path(
        problem.platform,
        problem.path,
        margin=problem.repair.margin,
        singularity_margin=problem.repair.singularity_margin,
        resolution=problem.repair.resolution,
    )
    assert guarded.feasible == off.feasible
    assert not [v for v in guarded.violations if v.condition is Condition.PLATFORM]
    if off.feasible:  # the default crank-rod guard only matters near C1, where infeasible repair tasks go
        assert not [v for v in guarded.violations if v.condition is Condition.SINGULARITY]


def _brute_force(platform, xs, ys, zs, guard):
    gx, gy, gz = np.meshgrid(xs, ys, zs, indexing="ij")
    pos = np.stack([gx, gy, gz], axis=-1).reshape(-1, 3)
    rpy = np.zeros_like(pos)
    result = ik(platform, pos, rpy)
    feasible = result.feasible
    theta = result.theta[feasible]
    crank = crank_rod_margin(platform, pos[feasible], rpy[feasible], theta).min(axis=1)
    plat = hadamard_reference(platform, pos[feasible], rpy[feasible], theta)
    keep = (crank >= guard.min_crank_rod_margin) & (plat >= guard.min_platform_margin)
    low_crank, low_plat = crank < guard.min_crank_rod_margin, plat < guard.min_platform_margin
    return int(feasible.sum()), int(keep.sum()), int(low_crank.sum()), int(low_plat.sum())


@pytest.mark.parametrize("guard", [SingularityGuard(), SingularityGuard(0.55, math.radians(25.0)), GUARD_OFF])
def test_zone_guard_count_equals_a_brute_force_count(guard):
    p = Platform.paper()
    zone = operating_zone(p, x=(-100, 100), y=(-100, 100), z=(200, 295), step=5.0)
    g = zone_guard(p, zone, guard)
    feasible, kept, below_crank, below_plat = _brute_force(p, *zone.axes, guard)
    assert g.feasible == zone.count == feasible
    assert (g.guarded, g.below_crank_rod, g.below_platform) == (kept, below_crank, below_plat)
    if guard is not GUARD_OFF and guard.min_platform_margin > 0.1:
        assert 0 < g.guarded < g.feasible  # the case cuts the zone: the count is not trivially all or nothing


def test_zone_guard_on_a_sub_grid_counts_that_sub_grid():
    p = Platform.paper()
    guard = SingularityGuard(0.55, math.radians(25.0))
    zone = operating_zone(p, x=(-100, 100), y=(-100, 100), z=(200, 295), step=5.0)
    g = zone_guard(p, zone, guard, stride=3)
    evaluated, kept, below_crank, below_plat = _brute_force(p, zone.x[::3], zone.y[::3], zone.z, guard)
    assert not g.exact and g.evaluated == evaluated == int(zone.mask[::3, ::3].sum())
    assert (g.below_either, g.below_crank_rod, g.below_platform) == (
        evaluated - kept,
        below_crank,
        below_plat,
    )
    assert g.guarded == round(zone.count * kept / evaluated)


def test_zone_guard_refuses_a_bad_stride():
    zone = operating_zone(Platform.paper(), x=(0, 0), y=(0, 0), z=(250, 251), step=1.0)
    with pytest.raises(ValueError, match="stride"):
        zone_guard(Platform.paper(), zone, stride=0)


def test_limits_keys_are_read_and_checked():
    problem = problem_from_dict({"limits": {"min_platform_margin": 0.02, "min_crank_rod_deg": 2.5}})
    assert problem.guard.min_platform_margin == 0.02 and problem.guard.min_crank_rod_margin == pytest.approx(
        math.radians(2.5)
    )
    for key, value, fragment in (
        ("min_platform_margin", 0.7, "at most 0.5"),
        ("min_platform_margin", -0.1, ">= 0"),
        ("min_crank_rod_deg", 50, "at most 45"),
        ("min_crank_rod_deg", "x", "min_crank_rod_deg"),
    ):
        with pytest.raises(ProblemFileError, match=fragment):
            problem_from_dict({"limits": {key: value}}, "p.toml")


def test_the_streamer_takes_the_limits_guard_unless_stream_gives_one():
    problem = problem_from_dict({"limits": {"min_platform_margin": 0.05, "min_crank_rod_deg": 3.0}})
    s = Streamer.from_problem(problem)
    assert s.min_platform_margin == 0.05 and s.min_crank_rod_margin == pytest.approx(math.radians(3.0))
    both = problem_from_dict({"limits": {"min_platform_margin": 0.05}, "stream": {"platform_margin": 0.2}})
    assert Streamer.from_problem(both).min_platform_margin == 0.2
    default = Streamer.from_problem(problem_from_dict({}))
    assert default.min_platform_margin == SingularityGuard().min_platform_margin


def test_the_streamer_refuses_a_near_singular_target_by_the_limits_guard(tmp_path):
    on = Streamer.from_problem(load_problem(NEAR), target_timeout=math.inf)
    verdict = on.submit_pose([0.0, 0.0, 263.0])  # platform margin 2.5e-7 there
    assert verdict.status.name == "REJECTED" and "platform singularity" in verdict.reason
    off = Streamer.from_problem(near_problem(tmp_path, min_platform_margin=0), target_timeout=math.inf)
    assert off.submit_pose([0.0, 0.0, 263.0]).status.name == "ACCEPTED"


def test_a_limits_theta_override_says_so_and_per_leg_ranges_stay_without_one():
    legs = [
        {
            "base_joint": list(a),
            "platform_joint": list(b),
            "crank_direction": list(u),
            "theta_limits_deg": [-80 + i, 85 - i],
        }
        for i, (a, b, u) in enumerate(
            zip(
                Platform.paper().base_joints,
                Platform.paper().platform_joints,
                Platform.paper().crank_directions,
            )
        )
    ]
    table = {"l1": 68.0, "l2": 168.0, "legs": legs}
    kept = problem_from_dict({"platform": table}, "p.toml")
    assert (
        np.allclose(np.degrees(kept.platform.drive_limits), [[-80 + i, 85 - i] for i in range(6)])
        and kept.notes == ()
    )
    over = problem_from_dict({"platform": table, "limits": {"theta_deg": [-60, 60]}}, "p.toml")
    assert np.allclose(np.degrees(over.platform.drive_limits), [-60, 60])
    (note,) = over.notes
    assert (
        "[limits] theta_deg = [-60, 60] deg replaces the drive range of legs 1-6" in note
        and "leg 1 [-80, 85] deg" in note
    )
    same = problem_from_dict({"limits": {"theta_deg": [-90, 90]}})
    assert same.notes == ()


def test_the_shipped_near_singular_circle_is_refused_by_the_default_guard():
    """problems/stewartjs_singular_circle.toml: the Stewart.js rig's 15 mm circle of issue 10."""
    problem = load_problem(PROBLEMS / "stewartjs_singular_circle.toml")
    hits = [v for v in check_problem(problem).violations if v.condition is Condition.PLATFORM]
    assert hits and min(v.worst for v in hits) < problem.guard.min_platform_margin
    point = plan_problem(problem).infeasible
    assert (
        point is not None and "platform singularity margin below the guard" in plan_problem(problem).message
    )
