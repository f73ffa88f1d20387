"""Batch and single-pose inverse kinematics against a plain numpy version."""

from __future__ import annotations

import numpy as np
from _bench import Row, best_time, cpu_per_call_us, latencies_us
from scipy.optimize import root
from scipy.spatial.transform import Rotation

from rss_plan import Platform, crank_tips, fk, ik


def numpy_ik(platform: Platform, positions: np.ndarray, rpy: np.ndarray):
    """The CONVENTIONS formulas, straightforwardly vectorised (the baseline)."""
    rot = Rotation.from_euler("xyz", rpy.reshape(-1, 3)).as_matrix().reshape(*rpy.shape[:-1], 3, 3)
    joints = np.einsum("...ab,ib->...ia", rot, platform.platform_joints) + positions[..., None, :]
    d = joints - platform.base_joints
    k = (np.sum(d**2, axis=-1) + platform.crank_lengths**2 - platform.rod_lengths**2) / (
        2 * platform.crank_lengths
    )
    a = np.sum(d * platform.crank_directions, axis=-1)
    b = d[..., 2]
    rho = np.hypot(a, b)
    with np.errstate(invalid="ignore"):
        theta = np.arctan2(a, b) - platform.branches * np.arccos(k / rho)
    theta = np.remainder(theta + np.pi, 2 * np.pi) - np.pi
    reachable = np.abs(k) <= rho
    ok = reachable & (theta >= platform.drive_limits[:, 0]) & (theta <= platform.drive_limits[:, 1])
    return np.where(reachable, theta, np.nan), ok.all(axis=-1)


def scipy_fk(platform: Platform, theta: np.ndarray, guess: np.ndarray) -> np.ndarray:
    """Forward kinematics with scipy.optimize.root on the six closures (the baseline)."""
    tips = crank_tips(platform, theta)
    joints = np.array(platform.platform_joints)

    def closure(x):
        rods = Rotation.from_rotvec(x[3:]).apply(joints) + x[:3] - tips
        return np.linalg.norm(rods, axis=1) - platform.rod_lengths

    return root(closure, guess, tol=1e-12).x


def run(quick: bool = False) -> list[Row]:
    platform = Platform.paper()
    rng = np.random.default_rng(1)
    n = 10**5 if quick else 10**6
    positions = rng.uniform([-60, -60, 210], [60, 60, 290], (n, 3))
    rpy = rng.uniform(-0.3, 0.3, (n, 3))
    ik(platform, positions[:4096], rpy[:4096])  # compile
    fast = best_time(lambda: ik(platform, positions, rpy), repeat=7)  # the best of 7: a shared machine
    base = best_time(lambda: numpy_ik(platform, positions, rpy))
    theta_ref, feasible_ref = numpy_ik(platform, positions, rpy)
    result = ik(platform, positions, rpy)
    assert np.array_equal(result.feasible, feasible_ref), "batch IK disagrees with the numpy baseline"
    assert np.nanmax(np.abs(result.theta - theta_ref)) < 1e-9
    x, o = np.array([10.0, -5.0, 250.0]), np.array([0.05, -0.02, 0.1])
    calls = 2000 if quick else 20000
    ik(platform, x, o)
    single = latencies_us(lambda: ik(platform, x, o), calls)
    single_base = latencies_us(lambda: numpy_ik(platform, x, o), calls)
    one_cpu = cpu_per_call_us(lambda: ik(platform, x, o), calls)
    xb, ob = x[None], o[None]  # a batch of one: the batch path, same kernel
    batch_cpu = cpu_per_call_us(lambda: ik(platform, xb, ob), calls)
    assert np.array_equal(ik(platform, x, o).theta, ik(platform, xb, ob).theta[0])
    theta = ik(platform, x, o).theta
    fk(platform, theta)
    fk_calls = 500 if quick else 5000
    fk_fast = latencies_us(lambda: fk(platform, theta), fk_calls)
    start = np.array([*platform.home_position, 0.0, 0.0, 0.0])
    fk_base = latencies_us(lambda: scipy_fk(platform, theta, start), fk_calls // 10)
    found = scipy_fk(platform, theta, start)
    assert np.abs(found[:3] - fk(platform, theta).position).max() < 1e-6
    return [
        Row(f"batch IK, {n:,} poses with orientation", fast, base, "s", "<= 0.1 s, >= 5x"),
        Row(
            "single-pose IK, median",
            float(np.median(single)),
            float(np.median(single_base)),
            "us",
            "<= 10 us",
        ),
        Row(
            "single-pose IK, p99",
            float(np.percentile(single, 99)),
            float(np.percentile(single_base, 99)),
            "us",
        ),
        Row(
            "single-pose IK, CPU per call, median of 100-call blocks (baseline: a batch of one)",
            float(np.median(one_cpu)),
            float(np.median(batch_cpu)),
            "us",
            "<= 3 us",
        ),
        Row(
            "single-pose FK from home (vs scipy root), median",
            float(np.median(fk_fast)),
            float(np.median(fk_base)),
            "us",
        ),
    ]
