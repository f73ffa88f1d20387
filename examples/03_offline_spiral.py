"""Offline trajectory along the paper's spiral (eq. 9).

Builds the spiral as a task path, times it with toppra within 2 rad/s and
20 rad/s^2 per drive (the exact joint path IK(p(s)) is handed to toppra, so
the drives follow the spiral itself), then again with the 400 rad/s^3 jerk
limit, and writes the 1 kHz trajectory CSV into the current folder.
"""

import numpy as np

from rss_plan import HelixPath, JerkOptions, MotionLimits, Platform, fk, plan_trajectory
from rss_plan.io import read_trajectory_csv, write_trajectory_csv


def main() -> None:
    platform = Platform.paper()
    spiral = HelixPath(radius=30.0, omega=0.4, pitch=1.5, z0=225.0, s_start=1.0, s_end=20.0)
    limits = MotionLimits(velocity=2.0, acceleration=20.0, jerk=400.0)

    fast = plan_trajectory(platform, spiral, limits, rate_hz=1000.0)
    print(
        f"time-optimal: {fast.duration:.4f} s, {fast.samples} samples at 1000 Hz "
        f"(toppra optimum {fast.optimal_duration:.4f} s on {fast.gridpoints} grid points)"
    )
    print(
        f"  largest |omega| / limit = {fast.max_velocity_ratio:.4f}, |alpha| / limit ="
        f" {fast.max_acceleration_ratio:.4f}, |jerk| / limit = {fast.max_jerk_ratio:.1f} (toppra does not"
        " limit jerk)"
    )

    smooth = plan_trajectory(platform, spiral, limits, rate_hz=1000.0, jerk=JerkOptions())
    print(
        f"jerk-limited: {smooth.duration:.4f} s (+{smooth.extra_duration:.4f} s), |jerk| / limit ="
        f" {smooth.max_jerk_ratio:.4f}, largest path deviation {smooth.max_path_deviation_mm:.1e} mm"
    )

    # The drives' angles put the platform on the spiral: forward kinematics of the theta columns.
    back = fk(platform, smooth.theta)  # Newton from the home pose, not from the answer
    s = (back.position[:, 2] - 225.0) / 1.5
    off = np.hypot(back.position[:, 0] - 30 * np.sin(0.4 * s), back.position[:, 1] - 30 * np.cos(0.4 * s))
    print(
        "forward kinematics of the jerk-limited drive angles: largest distance from eq. (9)"
        f" {off.max():.1e} mm"
    )

    out = write_trajectory_csv("spiral_trajectory.csv", smooth)
    table = read_trajectory_csv(out)
    print(f"wrote {out} ({len(table.t)} rows, t from {table.t[0]:.3f} to {table.t[-1]:.3f} s)")


if __name__ == "__main__":
    main()
