"""The repair from the nearest samples on a window of the path
(rss_plan.planning.repair.solve._Repair._window_repair)."""

from __future__ import annotations

import numpy as np
import pytest

from rss_plan import Platform
from rss_plan.analysis.feasibility import check_path
from rss_plan.paths import WaypointPath
from rss_plan.planning.repair import repair_poses, rounds, solve
from rss_plan.problem import RepairSpec

PAPER = Platform.paper()
SPEC = RepairSpec(free=("x", "y", "z"), smoothness=1.0, fixed_endpoints=False, resolution=1e-2)


def _helix(n: int) -> np.ndarray:
    s = np.linspace(0.0, 20.0, n)
    return np.column_stack([30 * np.sin(0.4 * s), 30 * np.cos(0.4 * s), 240 + 2.5 * s])


@pytest.fixture(scope="module")
def repaired():
    task = _helix(300)
    return task, repair_poses(PAPER, task, spec=SPEC), repair_poses(PAPER, task, spec=SPEC, interpolate=False)


def test_the_window_repair_passes_the_check_of_the_whole_path(repaired):
    task, result, _ = repaired
    assert result.repaired and result.check.feasible
    again = check_path(PAPER, WaypointPath(result.positions, result.orientation), resolution=SPEC.resolution)
    assert again.feasible


def test_waypoints_outside_the_window_stay_at_the_nearest_samples(repaired):
    task, result, nearest = repaired
    check = check_path(
        PAPER, WaypointPath(nearest.positions, nearest.orientation), resolution=SPEC.resolution
    )
    assert not check.feasible  # the nearest samples alone leave the zone between waypoints: step 2 runs
    moved = np.flatnonzero(np.abs(result.positions - nearest.positions).max(axis=1) > 0)
    bad = sorted({j for v in check.violations for j in range(v.waypoints[0], v.waypoints[1])})
    reach = (
        solve._WINDOW + rounds._GROW
    )  # the NLP's intervals: the violated ones and _GROW more each side; then the window
    assert moved.size and moved.min() >= bad[0] - reach and moved.max() <= bad[-1] + 1 + reach
    assert moved.max() - moved.min() + 1 < len(task) // 2  # a window, not the whole path


def test_the_window_repair_is_the_whole_paths_nlp_solution(repaired, monkeypatch):
    """The whole path's NLP (the window switched off) as the reference: the same path to solver tolerance."""
    task, result, _ = repaired
    monkeypatch.setattr(solve._Repair, "_window_repair", lambda self: None)
    whole = repair_poses(PAPER, task, spec=SPEC)
    assert whole.repaired and whole.check.feasible
    np.testing.assert_allclose(result.positions, whole.positions, atol=1e-4)
