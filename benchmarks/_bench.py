"""Shared pieces of the benchmarks: timing and the result table."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


@dataclass
class Row:
    """One benchmark figure against its baseline (ratio = baseline / value for times)."""

    name: str
    value: float
    baseline: float
    unit: str
    target: str = ""
    higher_is_better: bool = False

    @property
    def ratio(self) -> float:
        if self.higher_is_better:
            return self.value / self.baseline
        return self.baseline / self.value


def best_time(fn, repeat: int = 3) -> float:
    """Smallest wall time of ``repeat`` calls [s]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def latencies_us(fn, n: int) -> np.ndarray:
    """Wall time of each of ``n`` calls [us]."""
    out = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t0
    return out * 1e6


def cpu_per_call_us(fn, n: int, block: int = 100) -> np.ndarray:
    """CPU time of this thread per call [us], for each of ``n // block`` blocks of ``block`` calls.

    ``time.thread_time_ns`` is a system call of about a microsecond: read
    around each call, it would be most of a few-microsecond figure. Read
    around a block, it is a hundredth of a call's figure.
    """
    out = np.empty(max(1, n // block))
    clock = time.thread_time_ns
    for i in range(out.size):
        t0 = clock()
        for _ in range(block):
            fn()
        out[i] = clock() - t0
    return out / (1e3 * block)


def child_cpu_seconds(argv: list[str], env=None) -> float:
    """User + system CPU time [s] of running ``argv`` to its end (a fresh interpreter, for import and
    cold-start figures)."""
    import resource
    import subprocess

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(argv, check=True, env=env, stdout=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def markdown_table(rows: list[Row]) -> str:
    """The rows as the README's performance table (GitHub markdown)."""
    lines = [
        "| benchmark | value | baseline (same run) | ratio | target |",
        "| --- | ---: | ---: | ---: | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r.name} | {r.value:.4g} {r.unit} | {r.baseline:.4g} {r.unit} | {r.ratio:.2f}x | {r.target} |"
        )
    return "\n".join(lines)


def print_table(rows: list[Row]) -> None:
    print(f"{'benchmark':<52} {'value':>14} {'baseline':>14} {'unit':<8} {'ratio':>9}  target")
    for r in rows:
        print(f"{r.name:<52} {r.value:>14.4g} {r.baseline:>14.4g} {r.unit:<8} {r.ratio:>8.2f}x  {r.target}")
