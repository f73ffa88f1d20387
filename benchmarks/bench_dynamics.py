"""Inverse dynamics of many samples against a per-sample numpy version; torque-limited planning against
unlimited, and
under a speed-torque line against the flat limit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from _bench import Row, best_time
from scipy.spatial.transform import Rotation

from rss_plan import Platform, ik
from rss_plan.dynamics import CrankBody, DynamicsModel, PayloadBody, RodBody, TorqueLimits, drive_torques
from rss_plan.planning.timing.optimal import plan_trajectory
from rss_plan.problem import load_problem

PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "payload_spiral.toml"


def per_sample_torques(platform: Platform, model: DynamicsModel, pos, rpy, twist, rate) -> np.ndarray:
    """The same virtual-work model written one sample at a time, numpy over the six legs (the baseline)."""
    m = 1e-3
    g = model.gravity
    ez = np.array([0.0, 0.0, 1.0])
    u, l1, l2 = platform.crank_directions, platform.crank_lengths * m, platform.rod_lengths * m
    rods_inertia = model.rods.transverse_inertia(platform.rod_lengths)
    lam = model.rods.com_fraction[:, None]
    out = np.empty((len(pos), 6))
    for k in range(len(pos)):
        rot = Rotation.from_euler("xyz", rpy[k]).as_matrix()
        arm = platform.platform_joints @ rot.T * m
        joints = pos[k] * m + arm
        d = joints / m - platform.base_joints
        kk = (np.sum(d**2, axis=1) + platform.crank_lengths**2 - platform.rod_lengths**2) / (
            2 * platform.crank_lengths
        )
        a, b = np.sum(d * u, axis=1), d[:, 2]
        theta = np.arctan2(a, b) - platform.branches * np.arccos(kk / np.hypot(a, b))
        radial = np.sin(theta)[:, None] * u + np.cos(theta)[:, None] * ez
        tangent = np.cos(theta)[:, None] * u - np.sin(theta)[:, None] * ez
        rods = joints - (platform.base_joints * m + l1[:, None] * radial)
        gain = l1 * np.sum(rods * tangent, axis=1)
        v, w, acc, wd = twist[k, :3] * m, twist[k, 3:], rate[k, :3] * m, rate[k, 3:]
        jv = v + np.cross(w, arm)
        ja = acc + np.cross(wd, arm) + np.cross(w, np.cross(w, arm))
        omega = np.sum(rods * jv, axis=1) / gain
        rr = jv - l1[:, None] * omega[:, None] * tangent
        alpha = (
            np.sum(rods * ja, axis=1)
            + np.sum(rr * rr, axis=1)
            + l1 * omega**2 * np.sum(rods * radial, axis=1)
        ) / gain
        com = rot @ model.payload.com * m
        force = model.payload.mass * (acc + np.cross(wd, com) + np.cross(w, np.cross(w, com)) - g)
        inertia = rot @ model.payload.inertia @ rot.T
        moment = inertia @ wd + np.cross(w, inertia @ w) + np.cross(com, force)
        tip_acc = l1[:, None] * (alpha[:, None] * tangent - omega[:, None] ** 2 * radial)
        rod_force = model.rods.mass[:, None] * ((1 - lam) * tip_acc + lam * ja - g)
        pair = (rods_inertia / l2**2)[:, None] * (ja - tip_acc)
        at_joint, at_tip = lam * rod_force + pair, (1 - lam) * rod_force - pair
        force = force + at_joint.sum(axis=0)
        moment = moment + np.cross(arm, at_joint).sum(axis=0)
        own = (
            model.cranks.shaft_inertia * alpha
            - model.cranks.mass * model.cranks.com_distance * m * (tangent @ g)
            + l1 * np.sum(at_tip * tangent, axis=1)
        )
        lines = np.vstack([rods.T, np.cross(arm, rods).T])
        out[k] = own + gain * np.linalg.solve(lines, np.concatenate([force, moment]))
    return out


def run(quick: bool = False) -> list[Row]:
    platform = Platform.paper()
    payload = PayloadBody(2.0, [5.0, -3.0, 30.0], [0.01, 0.01, 0.018])
    model = DynamicsModel(payload, CrankBody(0.03, 30.0, 4e-5), RodBody(0.012, 0.5, 2.8e-5))
    rng = np.random.default_rng(3)
    n = 10**5 if quick else 10**6
    pos = rng.uniform([-40, -40, 230], [40, 40, 270], (2 * n, 3))
    rpy = rng.uniform(-0.1, 0.1, (2 * n, 3))
    keep = np.flatnonzero(ik(platform, pos, rpy).feasible)[:n]
    pos, rpy = pos[keep], rpy[keep]
    twist = rng.normal(0, [50, 50, 50, 0.5, 0.5, 0.5], (n, 6))
    rate = rng.normal(0, [500, 500, 500, 5, 5, 5], (n, 6))
    fast = best_time(lambda: drive_torques(platform, model, pos, rpy, twist, rate), repeat=2)
    few = 2000 if quick else 5000
    per_sample = (
        best_time(
            lambda: per_sample_torques(platform, model, pos[:few], rpy[:few], twist[:few], rate[:few]),
            repeat=1,
        )
        / few
    )
    ref = per_sample_torques(platform, model, pos[:few], rpy[:few], twist[:few], rate[:few])
    got = drive_torques(platform, model, pos[:few], rpy[:few], twist[:few], rate[:few])
    assert np.abs(got - ref).max() < 1e-9 * np.abs(ref).max(), (
        "vectorised and per-sample inverse dynamics disagree"
    )
    problem = load_problem(PROBLEM)
    args = (platform, problem.require_path(), problem.limits)
    plan_trajectory(*args)  # compile and warm caches
    unlimited = best_time(lambda: plan_trajectory(*args), repeat=2)
    limited = best_time(lambda: plan_trajectory(*args, torque=problem.torque), repeat=2)
    line = best_time(
        lambda: plan_trajectory(*args, torque=TorqueLimits(problem.dynamics, problem.torque_limit, 8.0)),
        repeat=2,
    )
    return [
        Row(
            f"inverse dynamics, {n:.0e} samples (baseline: per-sample x {n:.0e})",
            fast,
            per_sample * n,
            "s",
            ">= 10x",
        ),
        Row(
            "payload spiral: torque-limited plan (baseline: unlimited)",
            limited,
            unlimited,
            "s",
            "cost of the torque limit",
        ),
        Row(
            "payload spiral: speed-torque line, 8 rad/s (baseline: flat limit)",
            line,
            limited,
            "s",
            "cost of the tangent solves",
        ),
    ]
