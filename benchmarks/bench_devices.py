"""Frames on the wire from ``rss-plan stream``'s own run: spacing, drift, target-to-wire latency.

The stream is the CLI's (``open_drive`` + ``run_realtime``): the paper's platform at
1 kHz control, a 4 mm step target every 0.5 s from a feeder thread, a Maestro on a
pseudo-terminal whose other end a ``cat`` child process drains. A frame's time is when
its write returned (``perf_counter_ns``).

- spacing error: |gap between consecutive frames - 1 / rate_hz|, p99 [ms]; the
  baseline is a bare ``time.sleep(1 / rate_hz)`` loop on the same machine in the same
  run (what a hand-written writer does), target under 1 ms;
- drift: the frames' offset from their deadlines at the end minus at the start (the
  median of each second) [ms]; the baseline is the sleep loop's, which accumulates;
- latency: from a target put on the stream's queue to the first frame written from
  the plan toward it (read, checked, planned, then the next frame deadline), p50 and
  p99 [ms]; the baseline is one frame period (a target waits for the next frame at
  most, plus a control cycle). The drives' first visible step comes later: a jerk-limited
  start from rest moves by one quarter-microsecond only after about 18 ms at 400 rad/s^3.

``--quick``: 3 s per rate instead of 60 s.
"""

from __future__ import annotations

import json
import os
import queue
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
from _bench import Row

from rss_plan.cli._stream_device import open_drive
from rss_plan.cli._stream_run import run_realtime
from rss_plan.devices import DeviceKind, DeviceSpec
from rss_plan.problem import load_problem

PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "stream_paper.toml"
RATES = (50.0, 100.0, 333.0)
STEP_S = 0.5  # a step target every 0.5 s: the platform is at rest before each


def _sleep_loop(rate: float, seconds: float) -> np.ndarray:
    """Send times [ns] of a naive writer: sleep one period after each write."""
    period = 1.0 / rate
    out = []
    end = time.perf_counter_ns() + int(seconds * 1e9)
    while time.perf_counter_ns() < end:
        out.append(time.perf_counter_ns())
        time.sleep(period)
    return np.array(out)


def _stream(rate: float, seconds: float):
    master, slave = os.openpty()
    drain = subprocess.Popen(["cat"], stdin=master, stdout=subprocess.DEVNULL)
    problem = load_problem(PROBLEM)
    spec = DeviceSpec(
        DeviceKind.MAESTRO,
        os.ttyname(slave),
        115200,
        (0, 1, 2, 3, 4, 5),
        rate,
        timeout_s=0.5,
        options={"model": "micro"},
    )
    streamer, drive = open_drive(problem, spec, problem.platform.drives)
    drive.history = []
    q: queue.Queue = queue.Queue()
    puts = []

    def feed():
        for k in range(int(seconds / STEP_S)):
            time.sleep(STEP_S)
            z = 248.0 if k % 2 else 252.0
            puts.append(time.perf_counter_ns())
            q.put((k + 1, json.dumps({"pose": [0, 0, z, 0, 0, 0], "t": 0.0})))
        q.put((10**6, json.dumps({"command": "end"})))
        q.put(None)

    threading.Thread(target=feed, daemon=True).start()
    try:
        run_realtime(streamer, q, lambda text: None, drive_map=problem.platform.drives, drive=drive)
    finally:
        drive.link.close()
        drain.kill()
        os.close(master)
        os.close(slave)
    return drive, np.array(puts)


def _spacing_p99_ms(times_ns: np.ndarray, period_ns: float) -> float:
    return float(np.percentile(np.abs(np.diff(times_ns) - period_ns), 99) / 1e6)


def _drift_ms(offsets_ns: np.ndarray, times_ns: np.ndarray) -> float:
    second = (times_ns - times_ns[0]) < 1e9
    last = (times_ns[-1] - times_ns) < 1e9
    return float((np.median(offsets_ns[last]) - np.median(offsets_ns[second])) / 1e6)


def run(quick: bool = False) -> list[Row]:
    seconds = 3.0 if quick else 60.0
    rows = []
    for rate in RATES:
        period_ns = 1e9 / rate
        naive = _sleep_loop(rate, min(seconds, 10.0))
        naive_offsets = naive - (naive[0] + np.arange(len(naive)) * period_ns)
        drive, puts = _stream(rate, seconds)
        index = np.array([i for i, _, _ in drive.history])
        sent = np.array([f.sent_ns for _, f, _ in drive.history])
        target = np.array([theta for _, _, theta in drive.history])
        during = sent < puts[-1] + int(STEP_S * 1e9)  # the stream, not its park
        index, sent, target = index[during], sent[during], target[during]
        consecutive = np.diff(index) == 1
        gaps = np.diff(sent)[consecutive]
        offsets = sent - (drive.pacer.start_ns + index * period_ns)
        moved = np.r_[
            False, (target[1:] != target[:-1]).any(axis=1)
        ]  # the first frame of a plan to a new target
        latency = []
        for t in puts:
            first = np.nonzero((sent > t) & moved)[0]
            if len(first):
                latency.append((sent[first[0]] - t) / 1e6)
        latency = np.array(latency)
        name = f"{rate:g} Hz"
        rows += [
            Row(
                f"device frames {name}: spacing error p99",
                float(np.percentile(np.abs(gaps - period_ns), 99) / 1e6),
                _spacing_p99_ms(naive, period_ns),
                "ms",
                "< 1 ms",
            ),
            Row(
                f"device frames {name}: drift over {seconds:g} s",
                abs(_drift_ms(offsets, sent)) + 1e-6,
                abs(_drift_ms(naive_offsets, naive)) + 1e-6,
                "ms",
                "none",
            ),
            Row(
                f"device frames {name}: target to wire p50", float(np.median(latency)), period_ns / 1e6, "ms"
            ),
            Row(
                f"device frames {name}: target to wire p99",
                float(np.percentile(latency, 99)),
                period_ns / 1e6,
                "ms",
                "<= one frame + one cycle",
            ),
            Row(
                f"device frames {name}: frames sent (baseline: due)",
                float(drive.link.frames),
                float(drive.link.frames + drive.pacer.skipped),
                "count",
                f"all; {drive.pacer.slips} clock slips",
                higher_is_better=True,
            ),
        ]
    return rows
