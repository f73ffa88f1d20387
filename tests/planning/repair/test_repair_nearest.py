"""Repair with the continuous path in the NLP (issue 14): the spline map, and repairs that are really the
nearest."""

import numpy as np
import pytest

from rss_plan import Platform, ik
from rss_plan.analysis.feasibility import check_path
from rss_plan.paths import WaypointPath
from rss_plan.planning.repair import RepairSpec, RepairStatus, repair_nlp, repair_poses
from rss_plan.planning.repair.assess import interval_drop, projection_z, upper_bound_z
from rss_plan.planning.repair.between import (
    between_count,
    between_s,
    linear_rows,
    nlp_layout,
    orientation_offsets,
    spline_moments,
    spline_rows,
)

PAPER = Platform.paper()


def helix_above(m=150, radius=32.0, z0=262.0, z1=290.0, turns=1.5):
    """Our own case: by default 1.5 turns of 32 mm radius rising from z = 262 to 290 mm, above the zone's top
    (about 279-283 mm here)."""
    u = np.linspace(0.0, 1.0, m)
    angle = 2.0 * np.pi * turns * u
    return np.column_stack([radius * np.cos(angle), radius * np.sin(angle), z0 + (z1 - z0) * u])


def intervals_away(bad, m):
    """For each waypoint, the intervals between it and the nearest of the intervals ``bad`` (0: it ends
    one)."""
    return np.array([min(min(abs(k - j), abs(k - j - 1)) for j in bad) for k in range(m)])


def violated_intervals(check):
    return sorted({j for v in check.violations for j in range(v.waypoints[0], v.waypoints[1])})


@pytest.mark.parametrize("m, q", [(2, 3), (3, 1), (7, 2), (40, 3)])
def test_the_spline_map_is_the_waypoint_paths_spline(m, q):
    """The NLP's linear rows, solved for the intermediate values, give WaypointPath's positions (to 1e-9
    mm)."""
    rng = np.random.default_rng(m * 10 + q)
    positions = np.column_stack([rng.uniform(-60, 60, m), rng.uniform(-60, 60, m), rng.uniform(220, 290, m)])
    rows = spline_rows(m, q)
    moments = spline_moments(positions)
    values = np.concatenate([positions, moments, np.zeros(((m - 1) * q, 3))])
    intermediate = -(rows.positions @ values)  # each row: X_j - (its P and M terms) = 0
    reference = WaypointPath(positions).poses(between_s(m, q))[0]
    assert np.abs(intermediate - reference).max() < 1e-9
    if m > 2:  # the moments are the spline's own second derivatives, and satisfy the rows
        assert np.abs(rows.moments @ np.concatenate([positions, moments, reference])).max() < 1e-9
        np.testing.assert_allclose(
            moments, WaypointPath(positions)._spline(np.arange(1, m - 1), 2), atol=1e-9
        )


def test_the_nlps_linear_rows_hold_at_the_waypoint_paths_poses():
    """At variables taken from WaypointPath (positions, moments, rotation spline), every linear row of the NLP
    holds."""
    m, q, idx, intervals = 9, 3, (0, 2, 5), (1, 2, 6)  # x, z, yaw free; intermediates in three intervals
    rng = np.random.default_rng(3)
    pos = np.column_stack([rng.uniform(-40, 40, m), rng.uniform(-40, 40, m), rng.uniform(230, 280, m)])
    rpy = rng.uniform(-0.2, 0.2, (m, 3))
    lay = nlp_layout(m, q, idx, intervals)
    path = WaypointPath(pos, rpy)
    inner_pos, inner_rpy = path.poses(between_s(m, q, intervals))
    x = np.zeros(lay.variables)
    wp = np.column_stack([pos, rpy])
    x[: m * lay.waypoint_vars] = np.column_stack([wp[:, idx], np.zeros((m, 6))]).ravel()
    inner = np.column_stack([inner_pos, inner_rpy])[:, lay.between_idx]
    x[m * lay.waypoint_vars : lay.moment_offset] = np.column_stack(
        [inner, np.zeros((lay.between, 6))]
    ).ravel()
    x[lay.moment_offset :] = spline_moments(pos[:, list(lay.position)]).T.ravel()
    g = linear_rows(lay) @ x
    rhs = orientation_offsets(rpy, inner_rpy, q, intervals)
    fixed = [c - 3 for c in range(3, 6) if c not in lay.orientation]
    rhs[:, fixed] += (inner_rpy - rhs)[:, fixed]
    assert np.abs(g[: len(g) - lay.orientation_rows]).max() < 1e-9  # positions and moments: the same spline
    assert (
        np.abs(g[len(g) - lay.orientation_rows :] - rhs.ravel()).max() < 1e-12
    )  # orientation: exact at the linearisation point


def test_intermediate_samples_per_interval_follow_the_resolution():
    assert [between_count(r) for r in (1.0, 0.5, 0.34, 0.25, 1e-2, 1e-3)] == [0, 1, 2, 3, 3, 3]
    with pytest.raises(ValueError, match="resolution"):
        between_count(0.0)


def test_the_nlp_with_intermediate_samples_is_built_once_per_shape():
    a = repair_nlp(20, ("z",), False, False, 3, (4, 5))
    assert a is repair_nlp(20, ("z",), False, False, 3, (4, 5))
    assert a is not repair_nlp(20, ("z",), False, False, 3, (4, 6))
    assert a.layout.between == 6 and a.intervals == (4, 5)
    with pytest.raises(ValueError, match="intervals must be among 0 .. 18"):
        repair_nlp(20, ("z",), False, False, 3, (19,))
    with pytest.raises(ValueError, match="between must be an integer >= 0"):
        repair_nlp(20, ("z",), False, False, -1)


def test_upper_bound_is_the_last_feasible_z():
    rng = np.random.default_rng(11)
    xy = np.column_stack([rng.uniform(-40, 40, 20), rng.uniform(-40, 40, 20), np.zeros(20)])
    rpy = rng.uniform(-0.05, 0.05, (20, 3))
    bound = upper_bound_z(PAPER, xy, rpy, tolerance=1e-6)
    assert ik(PAPER, np.column_stack([xy[:, :2], bound]), rpy).feasible.all()
    assert not ik(PAPER, np.column_stack([xy[:, :2], bound + 2e-6]), rpy).feasible.any()


@pytest.mark.parametrize(
    "helix", [{}, {"m": 240, "radius": 20.0, "z0": 258.0, "z1": 293.0, "turns": 2.0}], ids=["150", "240"]
)
def test_z_only_repair_of_a_helix_above_the_zone_is_the_nearest(helix):
    """The repaired waypoints sit below their exact projection only by what the spline between them needs.

    The projection of waypoint k is the largest feasible z at its x, y and orientation
    (bisection on ik feasibility to 1e-6 mm), or its own z where it is below that.
    The waypoint path through the projected waypoints leaves the zone between some of
    them; what interval [j, j+1] *requires* is the z drop that, applied to both of its
    end waypoints together (all others kept), makes that interval pass the continuous
    check at resolution 1e-3 (bisection to 1e-6 mm), R the largest over the intervals.

    - The largest distance of a repaired waypoint below its projection is at most 1.5 R
      (the margin rounds this replaces put every violating waypoint about 0.36 mm below
      it, 11 R, on the 150-waypoint case; the NLP with the path between samples 1.12 R).
    - No repaired waypoint is above its projection by more than 0.1 R; waypoints whose
      neighbouring intervals are feasible under the projection (one or more intervals
      away from a violating one) stay on it within 1e-3 mm: their deviation weighs 100
      times more (``solve.deviation_factors``); with equal weights the least-squares
      nearest path spread a correction of about 1.6e-3 mm to the next waypoints through
      the spline's coupling.
    """
    task = helix_above(**helix)
    m = len(task)
    proj = projection_z(PAPER, task)
    above = task[:, 2] > proj
    assert 40 < above.sum() < m - 40
    projected = task.copy()
    projected[:, 2] = proj
    check = check_path(PAPER, WaypointPath(projected), resolution=1e-3)
    assert not check.feasible
    bad = violated_intervals(check)
    assert 5 < len(bad) < m - 1  # only some intervals
    drops = np.array([interval_drop(PAPER, projected, None, j, resolution=1e-3, tolerance=1e-6) for j in bad])
    assert np.isfinite(drops).all() and (drops > 0).all()
    worst = float(drops.max())
    assert 0.005 < worst < 0.2

    result = repair_poses(PAPER, task, spec=RepairSpec(free=("z",), fixed_endpoints=False, resolution=1e-3))
    assert result.status is RepairStatus.REPAIRED, result.message
    np.testing.assert_array_equal(result.positions[:, :2], task[:, :2])
    assert check_path(PAPER, WaypointPath(result.positions), resolution=1e-3).feasible
    below = proj - result.positions[:, 2]
    assert below.max() <= 1.5 * worst
    assert below.min() >= -0.1 * worst
    clean = intervals_away(bad, m) >= 1  # both neighbouring intervals feasible under the projection
    assert np.abs(below[clean]).max() <= 1e-3
    assert below[~clean].max() > 0.5 * worst  # the ends of the violating intervals carry the correction


def test_an_xyz_repair_keeps_waypoints_of_clean_intervals_at_the_nearest_samples():
    """x, y and z free: the nearest samples (the NLP at the samples alone) are the reference; the
    waypoints whose neighbouring intervals pass the check under them stay there within 1e-3 mm,
    the repaired path passes the check, and the ends of the violating intervals are what moves."""
    task = helix_above(200, radius=24.0, z0=258.0, z1=292.0)
    m = len(task)
    spec = RepairSpec(free=("x", "y", "z"), fixed_endpoints=False, resolution=1e-3)
    nearest = repair_poses(PAPER, task, spec=spec, interpolate=False)
    assert nearest.repaired
    bad = violated_intervals(check_path(PAPER, WaypointPath(nearest.positions), resolution=1e-3))
    assert 5 < len(bad) < m // 2
    result = repair_poses(PAPER, task, spec=spec)
    assert result.status is RepairStatus.REPAIRED, result.message
    assert check_path(PAPER, WaypointPath(result.positions), resolution=1e-3).feasible
    moved = np.linalg.norm(result.positions - nearest.positions, axis=1)
    clean = intervals_away(bad, m) >= 1
    assert moved[clean].max() <= 1e-3
    assert moved[~clean].max() > 10 * moved[clean].max()
