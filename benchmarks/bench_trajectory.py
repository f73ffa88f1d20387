"""Planning the paper's spiral: rss_plan's exact joint path against the usual hand approach.

Baseline: IK at 100 samples of s, toppra on a ``SplineInterpolator`` through
them (its own grid), ``ParametrizeConstAccel``, sampled at 1 kHz. The drives
then follow the spline, not the spiral: its path deviation is measured by
forward kinematics of the sampled angles and the distance to the spiral.
"""

from __future__ import annotations

import logging

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
from _bench import Row, best_time
from scipy.spatial import cKDTree

from rss_plan import MotionLimits, Platform, fk, ik
from rss_plan.paths import HelixPath
from rss_plan.planning.timing import JerkOptions
from rss_plan.planning.timing.optimal import plan_trajectory

RATE = 1000.0


def hand_approach(platform: Platform, path: HelixPath, limits: MotionLimits, n: int = 100):
    """IK at n samples, a toppra spline through them, toppra timing; returns (t, theta (m, 6), omega,
    alpha)."""
    s = np.linspace(path.s_start, path.s_end, n)
    p = path.evaluate(s)
    theta = ik(platform, p.position, p.orientation).theta
    spline = toppra.SplineInterpolator(s, theta)
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.column_stack([-limits.velocity, limits.velocity])),
        toppra.constraint.JointAccelerationConstraint(
            np.column_stack([-limits.acceleration, limits.acceleration])
        ),
    ]
    trajectory = toppra.algorithm.TOPPRA(
        constraints, spline, parametrizer="ParametrizeConstAccel"
    ).compute_trajectory(0, 0)
    t = np.arange(int(np.floor(trajectory.duration * RATE)) + 1) / RATE
    t = np.append(t, trajectory.duration) if t[-1] < trajectory.duration else t
    return t, trajectory(t), trajectory(t, 1), trajectory(t, 2)


def distance_to_path(path: HelixPath, points: np.ndarray) -> np.ndarray:
    """Distance of points (m, 3) from the path [mm]: nearest of a dense sample, refined by Newton in s."""
    dense = np.linspace(path.s_start, path.s_end, 200_001)
    _, idx = cKDTree(path.evaluate(dense).position).query(points)
    s = dense[idx]
    for _ in range(4):
        smp = path.evaluate(s)
        r = smp.position - points
        g = np.einsum("ij,ij->i", r, smp.d_position)
        h = np.einsum("ij,ij->i", smp.d_position, smp.d_position) + np.einsum("ij,ij->i", r, smp.dd_position)
        s = np.clip(s - g / h, path.s_start, path.s_end)
    return np.linalg.norm(path.evaluate(s).position - points, axis=1)


def run(quick: bool = False) -> list[Row]:
    logging.getLogger("toppra").setLevel(logging.ERROR)
    platform = Platform.paper()
    spiral = HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0)
    limits = MotionLimits(2.0, 20.0, 400.0)
    repeat = 2 if quick else 5

    plan_trajectory(platform, spiral, limits)  # compile and warm up
    ours_time = best_time(lambda: plan_trajectory(platform, spiral, limits, rate_hz=RATE), repeat)
    hand_time = best_time(lambda: hand_approach(platform, spiral, limits), repeat)
    ours = plan_trajectory(platform, spiral, limits, rate_hz=RATE)
    jerk = plan_trajectory(platform, spiral, limits, rate_hz=RATE, jerk=JerkOptions())
    fine = plan_trajectory(platform, spiral, limits, gridpoints=5001 if quick else 40001)

    t, theta, omega, alpha = hand_approach(platform, spiral, limits)
    back = fk(platform, theta)
    hand_dev = float(distance_to_path(spiral, back.position).max()) if back.converged.all() else float("inf")
    ours_dev = float(distance_to_path(spiral, fk(platform, ours.theta).position).max())
    # the hand trajectory's true drive speeds are its spline's; it holds the limits on the spline, not on the
    # spiral
    hand_vel = float(np.max(np.abs(omega) / limits.velocity))

    return [
        Row("spiral planning time (IK + toppra + 1 kHz samples)", ours_time, hand_time, "s", "< 1 s"),
        Row("spiral duration vs hand approach", ours.duration, t[-1], "s", "on the path"),
        Row(
            "spiral duration vs toppra optimum (fine grid)",
            ours.duration,
            fine.optimal_duration,
            "s",
            ">= 0.997x (0.3 %)",
        ),
        Row("spiral largest path deviation (FK, mm)", max(ours_dev, 1e-12), hand_dev, "mm", "<= 1e-3 mm"),
        Row(
            "spiral largest |omega|/limit (hand: on its spline)",
            ours.max_velocity_ratio,
            hand_vel,
            "ratio",
            "<= 1.001",
        ),
        Row("spiral jerk-limited duration vs time-optimal", jerk.duration, ours.duration, "s", "jerk <= 400"),
    ]
