"""The paper's operating area zone (43.7M grid points) against a chunked numpy sweep.

The baseline evaluates the IK kernel's formulas (CONVENTIONS "Inverse
kinematics") at every grid point with numpy, a few x slices at a time. The
fast path's mask is also checked point for point against the plain per-point
``ik`` of the kinematics core over the whole grid.
"""

from __future__ import annotations

import resource
import sys
import time
import tracemalloc

import numpy as np
from _bench import Row, best_time

from rss_plan import Platform, ik
from rss_plan.analysis.workspace import ZoneOptions, operating_zone

PAPER = {"x": (-130.0, 130.0), "y": (-130.0, 130.0), "z": (210.0, 290.0)}


def numpy_sweep(platform: Platform, xs, ys, zs, slices: int = 4) -> np.ndarray:
    """Feasible mask (nx, ny, nz) at zero orientation, straightforwardly vectorised (the baseline)."""
    A, Bt, u = platform.base_joints, platform.platform_joints, platform.crank_directions
    l1, l2, sigma = platform.crank_lengths, platform.rod_lengths, platform.branches
    lo, hi = platform.drive_limits[:, 0], platform.drive_limits[:, 1]
    mask = np.empty((len(xs), len(ys), len(zs)), dtype=bool)
    Y, Z = np.meshgrid(ys, zs, indexing="ij")
    for i0 in range(0, len(xs), slices):
        # d = B~ + O - A per leg (last axis), shapes (s, 1, 1, 6) and (1, ny, nz, 6)
        dx = Bt[:, 0] + xs[i0 : i0 + slices, None, None, None] - A[:, 0]
        dy = Bt[:, 1] + Y[None, :, :, None] - A[:, 1]
        dz = Bt[:, 2] + Z[None, :, :, None] - A[:, 2]
        dd = dx * dx + dy * dy + dz * dz
        k = (dd + l1 * l1 - l2 * l2) / (2.0 * l1)
        a = dx * u[:, 0] + dy * u[:, 1]
        q2 = a * a + dz * dz - k * k
        qq = np.sqrt(np.maximum(q2, 0.0))
        t = np.arctan2(a * k - sigma * dz * qq, dz * k + sigma * a * qq)
        mask[i0 : i0 + slices] = np.all((q2 >= 0.0) & (t >= lo) & (t <= hi), axis=-1)
    return mask


def ik_sweep(platform: Platform, xs, ys, zs, slices: int = 8) -> np.ndarray:
    """Feasible mask from the kinematics core's per-point ``ik``, a few x slices at a time."""
    mask = np.empty((len(xs), len(ys), len(zs)), dtype=bool)
    for i0 in range(0, len(xs), slices):
        X, Y, Z = np.meshgrid(xs[i0 : i0 + slices], ys, zs, indexing="ij")
        mask[i0 : i0 + slices] = ik(platform, np.stack([X, Y, Z], axis=-1)).feasible
    return mask


def run(quick: bool = False) -> list[Row]:
    platform = Platform.paper()
    step = 2.0 if quick else 0.5
    operating_zone(platform, x=(-5, 5), y=(-5, 5), z=(240, 260), step=5.0)  # compile
    operating_zone(
        platform, x=(-5, 5), y=(-5, 5), z=(240, 260), step=5.0, options=ZoneOptions(method="sweep")
    )

    # best of 9: the machine is shared, and a 50 ms figure moves with its neighbours
    fast = best_time(lambda: operating_zone(platform, **PAPER, step=step, refine=False), repeat=9)
    refined = best_time(lambda: operating_zone(platform, **PAPER, step=step), repeat=5)
    tracemalloc.start()
    result = operating_zone(platform, **PAPER, step=step)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    xs, ys, zs = result.x, result.y, result.z

    t0 = time.perf_counter()
    base_mask = numpy_sweep(platform, xs, ys, zs)
    base = time.perf_counter() - t0
    sweep = best_time(
        lambda: operating_zone(
            platform, **PAPER, step=step, refine=False, options=ZoneOptions(method="sweep")
        ),
        repeat=1,
    )
    t0 = time.perf_counter()
    ik_mask = ik_sweep(platform, xs, ys, zs)
    ik_time = time.perf_counter() - t0

    mismatch_ik = int(np.count_nonzero(result.mask != ik_mask))
    mismatch_np = int(np.count_nonzero(result.mask != base_mask))
    print(
        f"workspace: {result.message}; {result.total_points:,} points; mismatches against per-point ik:"
        f" {mismatch_ik}, against the numpy sweep: {mismatch_np}; {result.evaluations:,} leg evaluations"
        f" ({result.evaluations / (6 * result.total_points):.2%} of 6 per point), {result.fallback_runs}"
        f" fallback runs, {result.multi_interval_columns} multi-interval columns; traced peak"
        f" {peak / 2**20:.1f} MiB, max RSS {rss:.0f} MiB (process, after the fast runs)",
        file=sys.stderr,
    )
    assert mismatch_ik == 0, "the fast workspace disagrees with per-point ik"
    return [
        Row(
            f"workspace {result.total_points:,} pts, fast (mask + grid bounds)",
            fast,
            base,
            "s",
            "<= 0.05 s, >= 50x vs numpy",
        ),
        Row("workspace, fast with refined bounds + bindings", refined, base, "s", ">= 50x vs numpy"),
        Row("workspace, numba per-point sweep", sweep, base, "s"),
        Row("workspace, per-point ik (core) sweep", ik_time, base, "s"),
        Row("workspace peak traced memory (fast, refined)", peak / 2**20, 1024.0, "MiB", "< 1024 MiB"),
        Row("workspace process max RSS after fast runs", rss, 1024.0, "MiB", "< 1024 MiB"),
    ]
