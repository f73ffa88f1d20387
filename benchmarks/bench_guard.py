"""The singularity guard over the paper's zone (11.1 M feasible points), against the zone itself and numpy.

Figures: the zone (``operating_zone``, the baseline the guard is added to),
the guard at stride 1 (every feasible point) and at the CLI's automatic
stride, and a numpy evaluation of the same two margins (IK, crank-rod angle,
Hadamard ratio through ``np.linalg.det``) over a sample of the feasible
points, scaled to all of them.
"""

from __future__ import annotations

import numpy as np
from _bench import Row, best_time

from rss_plan import Platform, ik
from rss_plan.analysis.workspace import operating_zone
from rss_plan.kinematics.core import crank_rod_margin, crank_tips, platform_joints_world
from rss_plan.kinematics.singularity import auto_stride, zone_guard

PAPER = {"x": (-130.0, 130.0), "y": (-130.0, 130.0), "z": (210.0, 290.0)}


def numpy_margins(platform: Platform, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Crank-rod margin (n,) and platform margin (n,) of zero-orientation poses, in numpy (the baseline)."""
    rpy = np.zeros_like(pos)
    theta = ik(platform, pos, rpy).theta
    crank = crank_rod_margin(platform, pos, rpy, theta).min(axis=1)
    joints = platform_joints_world(platform, pos, rpy)
    rods = joints - crank_tips(platform, theta)
    unit = rods / np.linalg.norm(rods, axis=-1, keepdims=True)
    length = np.mean(np.linalg.norm(platform.platform_joints, axis=1))
    w = np.concatenate([unit, np.cross(joints - pos[:, None, :], unit) / length], axis=-1)
    return crank, np.abs(np.linalg.det(w)) / np.prod(np.linalg.norm(w, axis=-1), axis=-1)


def run(quick: bool = False) -> list[Row]:
    platform = Platform.paper()
    step = 2.0 if quick else 0.5
    small = operating_zone(platform, x=(-5, 5), y=(-5, 5), z=(240, 260), step=5.0)
    zone_guard(platform, small)  # compile
    zone = operating_zone(platform, **PAPER, step=step)
    t_zone = best_time(lambda: operating_zone(platform, **PAPER, step=step), repeat=2)
    t_full = best_time(lambda: zone_guard(platform, zone, stride=1), repeat=1)
    stride = auto_stride(zone.count)
    t_auto = best_time(lambda: zone_guard(platform, zone, stride=stride), repeat=2)
    idx = np.argwhere(zone.mask)
    sample = idx[np.random.default_rng(0).choice(len(idx), size=min(len(idx), 200_000), replace=False)]
    pos = np.column_stack([zone.x[sample[:, 0]], zone.y[sample[:, 1]], zone.z[sample[:, 2]]])
    t_numpy = best_time(lambda: numpy_margins(platform, pos), repeat=1) * len(idx) / len(pos)
    name = f"paper zone at {step:g} mm, {zone.count:,} feasible points"
    return [
        Row(f"guard, every point ({name})", t_full, t_numpy, "s", "numpy baseline, scaled from 200k points"),
        Row(
            f"guard, every point, against the zone itself ({name})",
            t_full,
            t_zone,
            "s",
            "ratio < 1: slower than the zone",
        ),
        Row(
            f"guard at stride {stride} (CLI default), against the zone",
            t_auto,
            t_zone,
            "s",
            "about the zone's own time",
        ),
    ]
