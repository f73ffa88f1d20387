"""Compile the kernels that first uses need, into numba's cache: ``python -m rss_plan._kernels.warm [PART ...]``.

A wheel built from this source runs it into an empty cache and carries what
it compiled (``_build/backend.py``; ``rss_plan/_kernels/_compiled``), which
importing :mod:`rss_plan._kernels` copies into the folder numba reads its
cache from, so that a fresh install's first batch call loads its kernels
instead of compiling them (seconds each). A user can run it too, to fill the
cache of an installation built without it. numba keys each cached kernel by
its source file's content, numba's version and the machine's CPU: a cache
built for another CPU or numba is not used, and the kernels compile on first
use as without it.

Each part calls the public functions the way users do (so that the kernels
compile for the argument types they get then):

- ``ik``: batch IK with each orientation kind, and one pose;
- ``fk``: forward kinematics and the Jacobian;
- ``zone``: the operating zone, fast (refined) and by the per-point sweep;
- ``check``: a task path's feasibility check (its margins);
- ``dynamics``: holding torques and the inverse dynamics;
- ``stream``: the streamer, with the torque guard and without (when ruckig is
  installed).
"""

from __future__ import annotations

import sys
import time

import numpy as np

PARTS = ("ik", "fk", "zone", "check", "dynamics", "stream")


def _ik(platform) -> None:
    from rss_plan import ik

    positions = np.array([[0.0, 0.0, 250.0], [5.0, -5.0, 245.0]])
    ik(platform, positions)
    ik(platform, positions, np.zeros((2, 3)))
    ik(platform, positions, np.tile([0.0, 0.0, 0.0, 1.0], (2, 1)))
    ik(platform, positions, np.tile(np.eye(3), (2, 1, 1)))
    ik(platform, positions[0], np.zeros(3))


def _fk(platform) -> None:
    from rss_plan import fk, ik, jacobian

    theta = ik(platform, [[0.0, 0.0, 250.0], [3.0, 0.0, 250.0]]).theta
    fk(platform, theta[0])
    fk(platform, theta)
    jacobian(platform, [0.0, 0.0, 250.0])


def _zone(platform) -> None:
    from rss_plan import ZoneOptions, operating_zone

    box = {"x": (-5.0, 5.0), "y": (-5.0, 5.0), "z": (240.0, 260.0), "step": 5.0}
    operating_zone(platform, **box)
    operating_zone(platform, **box, refine=False)
    operating_zone(platform, **box, options=ZoneOptions(method="sweep"))


def _check(platform) -> None:
    from rss_plan import HelixPath, check_path
    from rss_plan.kinematics.singularity import platform_margin

    check_path(platform, HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 5.0), singularity_margin=0.01)
    platform_margin(platform, [[0.0, 0.0, 250.0], [2.0, 0.0, 250.0]])


def _dynamics(platform) -> None:
    from rss_plan import ik
    from rss_plan.dynamics import DynamicsModel, PayloadBody, drive_torques_from_drives, holding_torques

    model = DynamicsModel(PayloadBody(1.0))
    holding_torques(platform, model, [0.0, 0.0, 250.0])
    theta = ik(platform, [[0.0, 0.0, 250.0], [2.0, 0.0, 250.0]]).theta
    drive_torques_from_drives(platform, model, theta, np.zeros_like(theta), np.zeros_like(theta))


def _stream(platform) -> None:
    try:
        import ruckig  # noqa: F401
    except ImportError:
        return
    from rss_plan import MotionLimits, Streamer, TorqueLimits
    from rss_plan.dynamics import DynamicsModel, PayloadBody

    limits = MotionLimits(2.0, 20.0, 400.0)
    torque = TorqueLimits(DynamicsModel(PayloadBody(0.5)), 2.0)
    for kwargs in ({}, {"torque": torque}, {"samples_per_cycle": 8}):
        s = Streamer(platform, limits, **kwargs)
        s.submit_pose([2.0, 0.0, 250.0], velocity=[5.0, 0.0, 0.0])
        for _ in range(30):
            s.step()


def warm(parts=PARTS, out=None) -> dict[str, float]:
    """Compile (or load) the kernels of ``parts`` (names from :data:`PARTS`); the CPU seconds of each."""
    from rss_plan import Platform

    unknown = sorted(set(parts) - set(PARTS))
    if unknown:
        raise ValueError(f"unknown parts {unknown}; the parts are {', '.join(PARTS)}")
    platform = Platform.paper()
    seconds = {}
    for part in parts:
        t0 = time.process_time()
        globals()[f"_{part}"](platform)
        seconds[part] = time.process_time() - t0
        if out is not None:
            print(f"rss_plan kernels: {part} in {seconds[part]:.1f} s", file=out, flush=True)
    return seconds


if __name__ == "__main__":
    warm(sys.argv[1:] or PARTS, out=sys.stderr)
