"""Online streaming: a 50 Hz teleoperation-like target stream to 1 kHz jerk-limited drive setpoints.

The targets follow a Lissajous figure with some noise, with a velocity
(so the motion flows through them), plus a sudden 12 mm drop, a lift out of
the workspace (refused: the platform brakes to rest where it was and picks
up again), a burst, a few bad targets (NaN, out of reach) and, at the end, a
jerk-limited stop. Every setpoint stays within the drive limits and
assembles; the figure shows the response and its limits.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from rss_plan import MotionLimits, Platform
from rss_plan.planning.streaming import Streamer, StreamStatus, TargetStatus
from rss_plan.plots.stream import plot_stream
from rss_plan.plots.trajectory import DriveProfiles


def lissajous(t: float):
    """Pose [mm, rad] and twist [mm/s, rad/s] of the operator's hand at time t [s]."""
    x, y, z = 35 * np.sin(1.2 * t), 25 * np.sin(2.4 * t), 250 + 8 * np.sin(0.8 * t)
    v = np.array([42 * np.cos(1.2 * t), 60 * np.cos(2.4 * t), 6.4 * np.cos(0.8 * t)])
    yaw, yaw_rate = 0.1 * np.sin(1.2 * t), 0.12 * np.cos(1.2 * t)
    return np.array([x, y, z]), np.array([0.0, 0.0, yaw]), v, np.array([0.0, 0.0, yaw_rate])


def main(out: str | Path = "out/04_streaming.png") -> None:
    platform = Platform.paper()
    limits = MotionLimits(velocity=2.0, acceleration=20.0, jerk=400.0)
    streamer = Streamer(platform, limits, period=1e-3, start=[0, 0, 250, 0, 0, 0], target_timeout=0.5)
    rng = np.random.default_rng(7)
    sps = [streamer.setpoint]
    targets_t, targets_theta, rejected_t, stops_t = [], [], [], []
    verdicts = []
    cost = []
    for k in range(1, 4001):  # 4 s at 1 kHz
        t = k * 1e-3
        if k % 20 == 0 and k < 3600:  # 50 Hz targets
            pos, rpy, v, w = lissajous(t)
            pos = pos + rng.normal(0, 0.3, 3)  # hand tremor
            if 1200 <= k < 1400:
                pos = pos - [0, 0, 12]  # the operator drops the hand suddenly
            if 1600 <= k < 1700:
                pos = pos + [0, 0, 20]  # ... and lifts it out of the workspace
            v_ = streamer.submit_pose(pos, rpy, velocity=v, angular_velocity=w, tag=k)
            verdicts.append(v_)
            if k in (1000, 2400):  # bad targets on the wire
                verdicts.append(streamer.submit_pose([np.nan, 0, 250]))
                verdicts.append(streamer.submit_pose([200.0, 0, 250]))
            if k == 2000:  # a burst: three targets in one cycle
                for dz in (2.0, 4.0, 6.0):
                    verdicts.append(streamer.submit_pose(pos + [0, 0, dz], rpy))
        if k == 3700:
            streamer.stop()
            stops_t.append(t)
        for v_ in verdicts:
            if v_.status == TargetStatus.ACCEPTED:
                targets_t.append(streamer.time)
                targets_theta.append(v_.theta)
            elif v_.status == TargetStatus.REJECTED:
                rejected_t.append(streamer.time)
        verdicts.clear()
        t0 = time.perf_counter()
        sps.append(streamer.step())
        cost.append(time.perf_counter() - t0)
    theta = np.array([sp.theta for sp in sps])
    omega = np.array([sp.omega for sp in sps])
    alpha = np.array([sp.alpha for sp in sps])
    jerk = np.abs(np.diff(alpha, axis=0)).max() / 1e-3
    print(f"{len(sps)} setpoints at 1 kHz, {len(targets_t)} targets accepted, {len(rejected_t)} rejected")
    print(
        f"peak |omega| {np.abs(omega).max():.3f} rad/s (limit 2), |alpha| {np.abs(alpha).max():.2f} rad/s^2"
        " (limit 20)"
    )
    print(f"peak jerk from consecutive accelerations {jerk:.1f} rad/s^3 (limit 400)")
    lo, hi = np.degrees(theta.min()), np.degrees(theta.max())
    print(
        f"drive angles within [{lo:.2f}, {hi:.2f}] deg (range +-90); all assembled:"
        f" {all(sp.assembled for sp in sps)}"
    )
    print(f"final status: {streamer.status.name.lower()} (stopped on request at t = {stops_t[0]:.2f} s)")
    print(
        f"step cost (wall clock, this machine): median {np.median(cost) * 1e6:.1f} us, p99"
        f" {np.percentile(cost, 99) * 1e6:.1f} us"
    )
    assert streamer.status in (StreamStatus.STOPPED, StreamStatus.STOPPING)
    path = plot_stream(
        DriveProfiles.from_setpoints(sps),
        limits=limits,
        drive_limits=platform.drive_limits,
        targets=(targets_t, np.array(targets_theta)),
        rejected=rejected_t,
        stops=stops_t,
        title=(
            "50 Hz targets with velocity, a drop, a lift out of reach, a burst, bad targets and a stop -> 1"
            " kHz setpoints"
        ),
        path=out,
    )
    print(f"figure: {path}")


if __name__ == "__main__":
    main()
