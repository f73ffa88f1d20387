"""Per-cycle cost of the online streamer against a bare 6-DOF ruckig update, same target stream.

The stream: 1 kHz control, 100 Hz pose targets with velocity along a
Lissajous figure (IK, drive rates, ruckig plan, range and assembly checks on
every target), a burst of three targets every second and a bad target
(NaN or out of reach) every 0.5 s. A cycle's cost is that of everything the
streamer does in it: the submissions that arrive plus ``step()``. The
baseline is ``Ruckig.update`` + ``pass_to_input`` on the same drive targets
and target drive rates (precomputed), which knows nothing of range,
assembly or bad input.
Wall-clock latencies (perf_counter) on a shared machine include preemption:
each figure is from the best (lowest p99) of three runs of the whole stream.

The torque guard's rows run the same stream twice more with the 2 kg payload of
``problems/payload_spiral.toml``, guard off (the baseline) and on with a
1 N·m limit per drive (every candidate plan gets its inverse-dynamics torques;
few are refused, so the figure is the check's cost, not that of retries).
These two rows count each cycle's thread CPU time (``time.thread_time``), not
wall time: with other jobs on the machine a cycle that takes a millisecond is
often preempted, and the p99 of wall time then measures the machine's load.
"""

from __future__ import annotations

import collections
import dataclasses
import time
from pathlib import Path

import numpy as np
import ruckig
from _bench import Row

from rss_plan import MotionLimits, Platform, TorqueLimits, ik, jacobian
from rss_plan.planning.streaming import EventKind, Streamer
from rss_plan.problem import load_problem

PAYLOAD = Path(__file__).resolve().parents[1] / "problems" / "payload_spiral.toml"


def _targets(cycles: int):
    """(cycle, position, rpy, velocity) of the stream, in order."""
    out = []
    for k in range(10, cycles, 10):
        t = k * 1e-3
        pos = np.array([35 * np.sin(1.2 * t), 25 * np.sin(2.4 * t), 250 + 8 * np.sin(0.8 * t)])
        vel = np.array([42 * np.cos(1.2 * t), 60 * np.cos(2.4 * t), 6.4 * np.cos(0.8 * t)])
        rpy = np.array([0.0, 0.0, 0.1 * np.sin(1.2 * t)])
        out.append((k, pos, rpy, vel))
        if k % 1000 == 0:
            for dz in (1.0, 2.0, 3.0):
                out.append((k, pos + [0, 0, dz], rpy, None))
        if k % 500 == 0:
            out.append(
                (k, np.array([np.nan, 0, 250.0]) if k % 1000 else np.array([200.0, 0, 250.0]), rpy, None)
            )
    return out


def _streamer_cycles(platform, limits, targets, cycles, clock, **torque):
    s = Streamer(platform, limits, start=[0, 0, 250, 0, 0, 0], **torque)
    cost = np.empty(cycles)
    j = 0
    for k in range(cycles):
        t0 = clock()
        while j < len(targets) and targets[j][0] == k:
            _, pos, rpy, vel = targets[j]
            s.submit_pose(pos, rpy, velocity=vel)
            j += 1
        s.step()
        cost[k] = clock() - t0
    return cost * 1e6


def _ruckig_cycles(platform, limits, targets, cycles, clock):
    thetas = {}
    for k, pos, rpy, vel in targets:
        r = ik(platform, pos, rpy)
        if r.feasible:
            twist = np.zeros(6) if vel is None else np.r_[vel, 0.0, 0.0, 0.0]
            omega = jacobian(platform, pos, rpy).matrix @ twist
            if np.all(np.abs(omega) <= limits.velocity):
                thetas[k] = (r.theta.tolist(), omega.tolist())
    otg = ruckig.Ruckig(6, 1e-3)
    inp, out = ruckig.InputParameter(6), ruckig.OutputParameter(6)
    inp.current_position = ik(platform, [0, 0, 250.0]).theta.tolist()
    inp.current_velocity = [0.0] * 6
    inp.current_acceleration = [0.0] * 6
    inp.target_position = inp.current_position
    inp.max_velocity = limits.velocity.tolist()
    inp.max_acceleration = limits.acceleration.tolist()
    inp.max_jerk = limits.jerk.tolist()
    cost = np.empty(cycles)
    for k in range(cycles):
        t0 = clock()
        if k in thetas:
            inp.target_position, inp.target_velocity = thetas[k]
        otg.update(inp, out)
        out.pass_to_input(inp)
        cost[k] = clock() - t0
    return cost * 1e6


def run(quick: bool = False) -> list[Row]:
    platform = Platform.paper()
    limits = MotionLimits(2.0, 20.0, 400.0)
    cycles = 3000 if quick else 20000
    targets = _targets(cycles)
    _streamer_cycles(platform, limits, targets[:50], 500, time.perf_counter)  # compile and warm up

    def best(fn, clock):
        # The machine is shared: of three runs keep the one with the lowest p99.
        runs = [fn(platform, limits, targets, cycles, clock) for _ in range(3)]
        return min(runs, key=lambda c: np.percentile(c, 99))

    wall = best(_streamer_cycles, time.perf_counter)
    base = best(_ruckig_cycles, time.perf_counter)
    with_target = np.zeros(cycles, dtype=bool)
    with_target[[k for k, *_ in targets if k < cycles]] = True
    rows = [
        Row("stream cycle, 100 Hz targets, median", float(np.median(wall)), float(np.median(base)), "us"),
        Row(
            "stream cycle, p99",
            float(np.percentile(wall, 99)),
            float(np.percentile(base, 99)),
            "us",
        ),
        Row("stream cycle, max", float(wall.max()), float(base.max()), "us"),
        Row(
            "stream cycle with a new target, median",
            float(np.median(wall[with_target])),
            float(np.median(base[with_target])),
            "us",
        ),
        Row(
            "stream cycle without one, median",
            float(np.median(wall[~with_target])),
            float(np.median(base[~with_target])),
            "us",
        ),
    ]
    rows += _torque_guard_rows(platform, limits, targets, cycles, with_target)
    rows += payload_stream_rows(6000 if not quick else 2000)
    return rows


#: The payload rows' real-time mode: samples of a plan's check a cycle (``Streamer(samples_per_cycle=)``).
SAMPLES_PER_CYCLE = 6
#: Runs of each payload stream; a figure is their median (the machine is shared: runs differ by a third).
RUNS = 5


def _payload_cycles(problem, targets, cycles, **overrides):
    """CPU time of each cycle [us] of ``Streamer.from_problem(problem)`` on the stream, whether it had a
    target, and the outcomes of the targets (refused at once or later, activated later, superseded)."""
    s = Streamer.from_problem(problem, start=[0, 0, 250, 0, 0, 0], **overrides)
    cost = np.empty(cycles)
    new = np.zeros(cycles, dtype=bool)
    outcomes = collections.Counter()
    j = 0
    clock = time.thread_time_ns
    for k in range(cycles):
        t0 = clock()
        while j < len(targets) and targets[j][0] == k:
            _, pos, rpy, vel = targets[j]
            outcomes[s.submit_pose(pos, rpy, velocity=vel).status.name.lower()] += 1
            new[k] = True
            j += 1
        s.step()
        cost[k] = clock() - t0
        for e in s.pop_events():  # (outside the cycle's time: the caller's reporting)
            if e.kind in (EventKind.ACTIVATED, EventKind.REJECTED, EventKind.SUPERSEDED):
                outcomes[e.kind.value] += 1
    return cost / 1e3, new, outcomes


def payload_stream_rows(cycles: int = 6000) -> list[Row]:
    """Issue 26's stream: ``problems/payload_spiral.toml`` with ``[stream] torque_guard = true`` (its 4.5
    kg·cm drives).

    100 Hz targets along the Lissajous figure with a burst each second, as
    above; every guard on (range, assembly, singularity margins, torque).
    The baseline is the same stream with the torque guard off, same run. In
    the real-time mode (``samples_per_cycle``) the plans of a target are
    checked in the cycles after its submission; in the default mode, in the
    cycle of its submission. CPU time per cycle (``time.thread_time_ns``);
    each figure is the median of :data:`RUNS` runs.
    """
    problem = load_problem(PAYLOAD)
    problem = dataclasses.replace(problem, stream=dataclasses.replace(problem.stream, torque_guard=True))
    targets = _targets(cycles)
    total = sum(1 for k, *_ in targets if k < cycles)
    p99 = lambda c, n: np.percentile(c, 99)
    p99_new = lambda c, n: np.percentile(c[n], 99)
    worst = lambda c, n: c.max()
    rows = []
    for mode, kwargs in (("real-time mode", {"samples_per_cycle": SAMPLES_PER_CYCLE}), ("default mode", {})):
        _payload_cycles(problem, targets[:60], 600, **kwargs)  # compile and warm up
        _payload_cycles(problem, targets[:60], 600, torque=None, **kwargs)
        on = [_payload_cycles(problem, targets, cycles, **kwargs) for _ in range(RUNS)]
        off = [_payload_cycles(problem, targets, cycles, torque=None, **kwargs) for _ in range(RUNS)]

        def fig(runs, f):
            return float(np.median([f(c, n) for c, n, _ in runs]))

        told = ", ".join(f"{v} {k}" for k, v in sorted(on[0][2].items()) if k != "checking")
        where = f"payload stream, torque guard on, {mode} ({total} targets: {told})"
        target = mode == "real-time mode"
        rows += [
            Row(
                f"{where}: cycle p99 (CPU)",
                fig(on, p99),
                fig(off, p99),
                "us",
                "<= 100 us; baseline: guard off" if target else "baseline: guard off",
            ),
            Row(
                f"{where}: new-target cycle p99 (CPU)",
                fig(on, p99_new),
                fig(off, p99_new),
                "us",
                "<= 300 us" * target,
            ),
            Row(
                f"{where}: worst cycle of {cycles} (CPU)",
                fig(on, worst),
                fig(off, worst),
                "us",
                "<= 500 us" * target,
            ),
        ]
    return rows


def _torque_guard_rows(platform, limits, targets, cycles, with_target) -> list[Row]:
    """p99 per cycle and per cycle with a new target, torque guard on against off, same stream, same run."""
    dynamics = load_problem(PAYLOAD).dynamics
    guard = {"torque": TorqueLimits(dynamics, 1.0)}
    _streamer_cycles(platform, limits, targets[:50], 500, time.perf_counter, **guard)  # warm up

    def best(**kwargs):
        runs = [
            _streamer_cycles(platform, limits, targets, cycles, time.thread_time, **kwargs) for _ in range(3)
        ]
        return min(runs, key=lambda c: np.percentile(c, 99))

    off, on = best(torque=TorqueLimits(dynamics)), best(**guard)
    return [
        Row(
            "stream cycle p99 (CPU), torque guard on (baseline: off)",
            float(np.percentile(on, 99)),
            float(np.percentile(off, 99)),
            "us",
            "cost of the guard",
        ),
        Row(
            "cycle with a new target p99 (CPU), guard on (baseline: off)",
            float(np.percentile(on[with_target], 99)),
            float(np.percentile(off[with_target], 99)),
            "us",
            "cost per target",
        ),
    ]
