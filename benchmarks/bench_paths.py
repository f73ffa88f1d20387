"""Task paths on the planning hot path: expression and waypoint evaluation, long expressions.

Baselines measured in the same run: the figure eight's six coordinates and
their first two derivatives written out in numpy by hand; the pick-and-place
orientation and position through scipy's ``RotationSpline`` and
``CubicSpline`` directly; a 300-factor product against a 3000-factor one
(linear cost means a ratio near 0.1).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from _bench import Row, best_time
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, RotationSpline

from rss_plan.paths import ExpressionPath
from rss_plan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def figure_eight_by_hand(s: np.ndarray) -> list[np.ndarray]:
    """The 18 values of problems/figure_eight.toml: x, y, z, roll, pitch, yaw and their s-derivatives."""
    w, zero = 2 * np.pi, np.zeros_like(s)
    s1, c1, s2, c2 = np.sin(w * s), np.cos(w * s), np.sin(2 * w * s), np.cos(2 * w * s)
    return [
        40 * s1, 40 * w * c1, -40 * w * w * s1,
        25 * s2, 50 * w * c2, -100 * w * w * s2,
        245 + 8 * s1, 8 * w * c1, -8 * w * w * s1,
        zero, zero, zero,
        0.05 * s2, 0.1 * w * c2, -0.2 * w * w * s2,
        0.15 * s1, 0.15 * w * c1, -0.15 * w * w * s1,
    ]  # fmt: skip


def product(n: int) -> float:
    """Wall time to build ``s * s * ... * s`` (n factors) as an x coordinate and evaluate it at 1001 points
    [s]."""

    def build_and_evaluate():
        path = ExpressionPath("*".join(["s"] * n), 0, 245, s_start=0.9, s_end=1.0)
        path.evaluate(np.linspace(0.9, 1.0, 1001))

    return best_time(build_and_evaluate, 2)


def run(quick: bool = False) -> list[Row]:
    repeat = 5 if quick else 30
    n = 2001 if quick else 20001
    eight = load_problem(PROBLEMS / "figure_eight.toml").require_path()
    s = np.linspace(eight.s_start, eight.s_end, n)
    eight_time = best_time(lambda: eight.evaluate(s), repeat)
    eight_poses = best_time(lambda: eight.poses(s), repeat)
    hand_time = best_time(lambda: figure_eight_by_hand(s), repeat)
    sample, hand = eight.evaluate(s), figure_eight_by_hand(s)
    np.testing.assert_allclose(
        sample.dd_position[:, 1], hand[5], rtol=1e-9, atol=1e-9
    )  # the benchmark compares like with like

    pick = load_problem(PROBLEMS / "pick_and_place.toml").require_path()
    s = np.linspace(pick.s_start, pick.s_end, n)
    spline = CubicSpline(pick.waypoint_s, pick.positions, bc_type="natural")
    rotations = RotationSpline(pick.waypoint_s, Rotation.from_euler("xyz", pick.orientations))
    pick.poses(s)  # compile
    pick_time = best_time(lambda: pick.poses(s), repeat)
    scipy_time = best_time(lambda: (spline(s), rotations(s).as_euler("xyz")), repeat)

    rows = [
        Row(
            f"figure-eight evaluate, {n} points (vs numpy by hand)",
            eight_time,
            hand_time,
            "s",
            "+ omega, copies",
        ),
        Row(f"figure-eight poses, {n} points (vs numpy by hand)", eight_poses, hand_time, "s", "same order"),
        Row(f"pick-and-place poses, {n} points (vs scipy splines)", pick_time, scipy_time, "s", ">= 1x"),
    ]
    try:
        long_time, short_time = product(3000), product(300)
    except (RecursionError, ValueError):  # a version without the linear-time expressions
        return rows
    rows.append(
        Row("3000-factor product: load + evaluate (vs 300)", long_time, short_time, "s", "~0.1x (linear)")
    )
    return rows
