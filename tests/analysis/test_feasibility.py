"""Continuous feasibility check of task paths: stretches between samples, their ends, margins."""

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from rss_plan import LegStatus, Platform, ik, jacobian
from rss_plan.analysis.feasibility import CheckStatus, Condition, check_path
from rss_plan.cli import main
from rss_plan.paths import HelixPath, WaypointPath
from rss_plan.problem import check_problem, load_problem

from _repo import PROBLEMS_DIR

PAPER = Platform.paper()
PROBLEMS = PROBLEMS_DIR
REPAIR_PROBLEMS = sorted(PROBLEMS.glob("repair_*.toml"))


class Bulge:
    """On the base axis, z = 280 + 15 sin(pi s) for s in [0, 2]: waypoints at s = 0, 1, 2 (all at z = 280)."""

    s_start, s_end = 0.0, 2.0
    waypoint_s = np.array([0.0, 1.0, 2.0])

    def evaluate(self, s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        pos = np.stack([0 * s, 0 * s, 280.0 + 15.0 * np.sin(np.pi * s)], axis=1)
        return SimpleNamespace(position=pos, orientation=np.zeros_like(pos))


def axis_z_max() -> float:
    """Upper bound of the zone on the base axis, zero orientation, by bisection on z with ik [mm]."""
    lo, hi = 250.0, 320.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if bool(ik(PAPER, [0.0, 0.0, mid]).feasible) else (lo, mid)
    return lo


def violated(platform, pos, rpy, condition, leg, margin=0.0, singularity_margin=0.0):
    """Independent per-leg test of one condition at poses (n,)."""
    r = ik(platform, pos, rpy)
    closes = (r.status != LegStatus.ROD_TOO_SHORT) & (r.status != LegStatus.ROD_TOO_LONG)
    if condition is Condition.CLOSURE:
        return ~closes[:, leg]
    with np.errstate(invalid="ignore"):
        if condition is Condition.LOWER_LIMIT:
            return closes[:, leg] & (r.lower_margin[:, leg] < margin)
        if condition is Condition.UPPER_LIMIT:
            return closes[:, leg] & (r.upper_margin[:, leg] < margin)
        return closes[:, leg] & (jacobian(platform, pos, rpy).crank_rod_margin[:, leg] < singularity_margin)


def test_violation_strictly_between_feasible_waypoints_is_found():
    path = Bulge()
    waypoints = path.evaluate(path.waypoint_s)
    assert ik(PAPER, waypoints.position).feasible.all()  # every waypoint is fine
    result = check_path(PAPER, path, resolution=1e-3)
    assert not result.feasible and result.status is CheckStatus.INFEASIBLE
    z_max = axis_z_max()
    s_in = math.asin((z_max - 280.0) / 15.0) / math.pi  # where the bulge crosses the bound
    assert result.violations
    for v in result.violations:
        assert v.condition is Condition.CLOSURE
        assert v.waypoints == (0, 1)
        assert 0.0 < v.s_start < v.s_end < 1.0
        assert v.s_start == pytest.approx(s_in, abs=2 * result.tolerance)
        assert v.s_end == pytest.approx(1.0 - s_in, abs=2 * result.tolerance)
        assert v.worst_s == pytest.approx(0.5, abs=result.resolution)
        assert v.worst > 0
    assert result.closure.value < 0 and result.smallest is result.closure


def test_violation_between_waypoints_of_a_spline_path():
    waypoints = np.array([[-10, 0, 270], [0, 0, 287.5], [10, 0, 280], [20, 0, 260]], dtype=float)
    assert ik(PAPER, waypoints).feasible.all()
    result = check_path(PAPER, WaypointPath(waypoints), resolution=1e-3)
    assert not result.feasible
    for v in result.violations:
        assert 1.0 < v.s_start < v.s_end < 2.0 and v.waypoints == (1, 2)


@pytest.mark.parametrize("margin_deg, singularity_deg", [(0.0, 0.0), (3.0, 0.0), (0.0, 30.0)])
def test_stretch_ends_are_located_to_the_tolerance(margin_deg, singularity_deg):
    path = HelixPath(30.0, 0.4, 2.5, 235.0, 0.0, 20.0)
    margin, sing = math.radians(margin_deg), math.radians(singularity_deg)
    result = check_path(PAPER, path, margin=margin, singularity_margin=sing, resolution=1e-2)
    assert result.violations
    tol = result.tolerance
    for v in result.violations:
        leg = v.leg - 1
        probe = np.array([v.s_start, v.s_end, v.worst_s])
        sample = path.evaluate(probe)
        assert violated(PAPER, sample.position, sample.orientation, v.condition, leg, margin, sing).all()
        outside = np.array(
            [s for s in (v.s_start - 2 * tol, v.s_end + 2 * tol) if path.s_start <= s <= path.s_end]
        )
        if outside.size:
            sample = path.evaluate(outside)
            assert not violated(
                PAPER, sample.position, sample.orientation, v.condition, leg, margin, sing
            ).any()


def test_feasible_path_and_its_smallest_margin_against_dense_ik():
    path = HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0)  # the paper's spiral
    result = check_path(PAPER, path, resolution=1e-3)
    assert result.feasible and result.violations == ()
    s = np.linspace(1.0, 20.0, 40001)
    r = ik(PAPER, path.evaluate(s).position)
    assert r.feasible.all()
    assert result.limit.value == pytest.approx(np.nanmin(r.limit_margin), abs=1e-5)
    assert result.closure.value == pytest.approx(np.nanmin(r.closure_margin), abs=1e-3)
    k = np.unravel_index(np.nanargmin(r.limit_margin), r.limit_margin.shape)
    assert result.limit.s == pytest.approx(s[k[0]], abs=2e-3) and result.limit.leg == k[1] + 1
    assert result.smallest is result.limit and result.singularity is None


def test_drive_margin_turns_a_feasible_path_infeasible_by_the_right_amount():
    path = HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0)
    m0 = check_path(PAPER, path, resolution=1e-2).limit.value
    assert check_path(PAPER, path, margin=m0 - 1e-3, resolution=1e-2).feasible
    tight = check_path(PAPER, path, margin=m0 + 1e-2, resolution=1e-2)
    assert not tight.feasible
    assert {v.condition for v in tight.violations} <= {Condition.LOWER_LIMIT, Condition.UPPER_LIMIT}
    assert max(v.worst for v in tight.violations) == pytest.approx(1e-2, abs=1e-4)


def test_singularity_margin_uses_the_crank_rod_margin():
    path = HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0)
    s = np.linspace(1.0, 20.0, 19001)
    crank = jacobian(PAPER, path.evaluate(s).position).crank_rod_margin
    smallest = float(crank.min())
    result = check_path(PAPER, path, singularity_margin=smallest + 0.01, resolution=1e-3)
    assert not result.feasible
    assert all(v.condition is Condition.SINGULARITY for v in result.violations)
    assert result.singularity.value == pytest.approx(-0.01, abs=1e-4)
    assert check_path(PAPER, path, singularity_margin=smallest - 0.01, resolution=1e-3).feasible


@pytest.mark.parametrize("problem", REPAIR_PROBLEMS, ids=lambda p: p.stem)
def test_shipped_repair_problems_are_infeasible(problem):
    result = check_problem(load_problem(problem))
    assert not result.feasible and result.resolution == load_problem(problem).repair.resolution


def test_errors_name_what_is_wrong():
    path = HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0)
    with pytest.raises(ValueError, match="margin must be >= 0"):
        check_path(PAPER, path, margin=-0.1)
    with pytest.raises(ValueError, match="resolution must be > 0"):
        check_path(PAPER, path, resolution=0.0)
    with pytest.raises(ValueError, match="singularity_margin must be a number"):
        check_path(PAPER, path, singularity_margin="x")

    class Broken(Bulge):
        def evaluate(self, s):
            out = super().evaluate(s)
            out.position[np.atleast_1d(s) > 1.5] = np.nan
            return out

    # a path that is undefined somewhere is infeasible there (every leg, C1), not an error
    undefined = [v for v in check_path(PAPER, Broken(), resolution=0.01).violations if v.s_end == 2.0]
    assert sorted(v.leg for v in undefined) == [1, 2, 3, 4, 5, 6]
    assert all(
        v.condition is Condition.CLOSURE and 1.5 <= v.s_start <= 1.5 + 1e-4 and v.worst == np.inf
        for v in undefined
    )

    class Backwards(Bulge):
        s_start, s_end = 2.0, 0.0

    with pytest.raises(ValueError, match="s_end > s_start"):
        check_path(PAPER, Backwards())


def test_cli_check_exit_codes_and_json(capsys):
    assert main(["check", str(PROBLEMS / "paper_spiral.toml")]) == 0
    assert "feasible" in capsys.readouterr().out
    assert main(["check", str(PROBLEMS / "repair_tilted_circle.toml"), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] is False and out["violations"]
    assert {v["condition"] for v in out["violations"]} == {"C2-lower"}
    assert {v["leg"] for v in out["violations"]} == {1, 6}
    assert out["smallest"]["value"] < 0 and out["seconds"] > 0
    assert main(["check", str(PROBLEMS / "no_such_file.toml")]) == 2


@pytest.mark.parametrize("chunk", [7, 50, 1000])
def test_chunked_streaming_gives_the_same_answer(monkeypatch, chunk):
    import rss_plan.analysis.feasibility as feasibility

    path = HelixPath(30.0, 0.4, 2.5, 235.0, 0.0, 20.0)
    whole = check_path(PAPER, path, margin=math.radians(3.0), resolution=2e-2)
    monkeypatch.setattr(feasibility, "_CHUNK", chunk)
    pieces = check_path(PAPER, path, margin=math.radians(3.0), resolution=2e-2)
    assert len(pieces.violations) == len(whole.violations) > 0
    for a, b in zip(pieces.violations, whole.violations):
        assert (a.leg, a.condition, a.waypoints) == (b.leg, b.condition, b.waypoints)
        assert a.s_start == b.s_start and a.s_end == b.s_end and a.worst == b.worst and a.worst_s == b.worst_s
    assert pieces.limit.value == whole.limit.value and pieces.closure.s == whole.closure.s


def test_too_fine_a_resolution_is_refused():
    with pytest.raises(ValueError, match="needs .* samples"):
        check_path(PAPER, HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0), resolution=1e-7)


def test_crank_rod_margin_equals_the_jacobians():
    from rss_plan.analysis.feasibility import crank_rod_margin

    rng = np.random.default_rng(7)
    pos = np.column_stack(
        [rng.uniform(-60, 60, (400, 2)), rng.uniform(200, 320, 400)]
    )  # some legs do not close
    rpy = rng.uniform(-0.3, 0.3, (400, 3))
    theta = ik(PAPER, pos, rpy).theta
    expected = jacobian(PAPER, pos, rpy).crank_rod_margin
    got = crank_rod_margin(PAPER, pos, rpy, theta)
    assert np.isnan(expected).any() and np.isfinite(expected).any()
    np.testing.assert_array_equal(np.isnan(got), np.isnan(expected))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


def test_merge_of_waypoints_into_the_grid_is_the_union():
    from rss_plan.analysis.feasibility import _merge

    rng = np.random.default_rng(3)
    grid = np.linspace(0.0, 1.0, 101)
    extra = np.concatenate([grid[[0, 5, 100]], rng.uniform(0, 1, 20), [0.5, 0.5 + 1e-15]])
    np.testing.assert_array_equal(_merge(grid, extra), np.union1d(grid, extra))
    assert _merge(grid, np.empty(0)) is grid


def test_paths_with_poses_and_with_evaluate_only_check_alike():
    """The check uses ``poses(s)`` where a path has it, ``evaluate(s)`` otherwise: the same verdicts."""
    waypoints = np.array([[-10, 0, 270], [0, 0, 287.5], [10, 0, 280], [20, 5, 260]], dtype=float)
    rpy = np.array([[0, 0, 0], [0.05, 0, 0], [0, 0.1, 0], [0, 0, 0.2]])
    path = WaypointPath(waypoints, rpy)
    plain = SimpleNamespace(
        s_start=path.s_start, s_end=path.s_end, waypoint_s=path.waypoint_s, evaluate=path.evaluate
    )
    a = check_path(PAPER, path, resolution=1e-2)
    b = check_path(PAPER, plain, resolution=1e-2)
    assert not a.feasible and len(a.violations) == len(b.violations)
    for u, v in zip(a.violations, b.violations):
        assert (u.leg, u.condition, u.waypoints) == (v.leg, v.condition, v.waypoints)
        assert (
            abs(u.s_start - v.s_start) < 1e-12
            and abs(u.s_end - v.s_end) < 1e-12
            and abs(u.worst - v.worst) < 1e-9
        )


def test_a_path_leaving_for_1e200_is_infeasible_c1():
    """Poses whose |d|^2 overflows are NON_FINITE in ik: the check counts them as not closing."""

    class Away:
        s_start, s_end, waypoint_s = 0.0, 1.0, None

        def evaluate(self, s):
            s = np.atleast_1d(s)
            pos = np.stack([1e200 * s, 0 * s, 250 + 0 * s], axis=1)
            return SimpleNamespace(position=pos, orientation=np.zeros_like(pos))

    r = check_path(PAPER, Away(), resolution=0.01)
    assert not r.feasible
    c1 = [v for v in r.violations if v.condition is Condition.CLOSURE]
    assert c1 and all(v.s_end == 1.0 for v in c1)
    assert (
        max(v.s_start for v in c1) <= r.tolerance
    )  # it leaves at once: 1e200 * s is far out for any s > 1e-197


@pytest.mark.parametrize("resolution", [1e-300, 5e-324])
def test_a_resolution_too_fine_for_a_float_count_is_refused(resolution):
    with pytest.raises(ValueError, match="needs .* samples"):
        check_path(PAPER, HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0), resolution=resolution)


def test_check_problem_names_the_file_for_its_resolution(tmp_path):
    import dataclasses

    from rss_plan import ProblemFileError, RepairSpec
    from rss_plan.problem import load_problem as load

    path = tmp_path / "fine.toml"
    path.write_text(
        '[path]\nkind = "line"\nstart = [0, 0, 250]\nend = [0, 0, 260]\n[repair]\nresolution = 1e-300\n'
    )
    with pytest.raises(ProblemFileError, match=r"fine\.toml: \[repair\] resolution: must be from"):
        load(path)  # the file's reader refuses it first
    path.write_text('[path]\nkind = "line"\nstart = [0, 0, 250]\nend = [0, 0, 260]\n')
    problem = dataclasses.replace(load(path), repair=RepairSpec(resolution=1e-300))  # built in code
    with pytest.raises(ProblemFileError, match=r"fine\.toml: \[repair\] / \[path\]: resolution 1e-300 needs"):
        check_problem(problem)
