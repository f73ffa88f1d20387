"""Design studies: geometry evaluations per second in-process and on a 2-worker Dask LocalCluster.

The work is a Sobol sweep (128 designs) of the shipped study's family (six free Table I
parameters, the paper's zone box at 4 mm, five orientations, the paper's
spiral). The baseline of the scaling row is the same sweep in this process
on one compiled-kernel thread (one core); the LocalCluster has two worker
processes with one thread each, so a scaling efficiency of 1 is twice the
baseline's rate. The overhead row runs cheap designs (a 3-point grid, one
orientation, no path) in-process and on a one-worker LocalCluster: the
difference per design is what the Dask path costs on top of the evaluation.
The machine's two cores are shared with other work, so the figures move
from run to run. Two rows tell the machine's share from Dask's: the ceiling
is the same sweep split in two halves over two plain processes (no Dask: one
call per process), and the CPU row adds up the processor time of every
process of the LocalCluster (workers, and this process with the scheduler,
the nannies and the client) per design, against the evaluation's own
processor time in this process: that figure does not depend on what else the
machine is running.
"""

from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor

import numba
import psutil
from _bench import Row

from rss_plan.design import DaskExecutor, run_study, study_designs, study_from_dict
from rss_plan.design._dask import _evaluate_chunk
from rss_plan.design.evaluate import evaluate_design, warm_up

FAMILY = {
    "R": [150.0, 190.0],
    "r": [140.0, 180.0],
    "phi_b_deg": [20.0, 40.0],
    "phi_mp_deg": [6.0, 14.0],
    "l1": [58.0, 78.0],
    "l2": [150.0, 186.0],
}
SPIRAL = {"kind": "helix", "radius": 30.0, "omega": 0.4, "pitch": 1.5, "z0": 225.0, "s": [1.0, 20.0]}


def _study(samples: int, seed: int, cheap: bool = False):
    design = {"method": "sobol", "samples": samples, "seed": seed, "baseline": False, "parameters": FAMILY}
    if cheap:
        return study_from_dict(
            {
                "design": {**design, "dexterity_points": 2},
                "workspace": {"x": [0, 0], "y": [0, 0], "z": [240, 250], "step": 5.0},
            }
        )
    return study_from_dict(
        {
            "design": {
                **design,
                "dexterity_points": 150,
                "orientations_deg": [[0, 0, 0], [5, 0, 0], [-5, 0, 0], [0, 5, 0], [0, -5, 0]],
            },
            "workspace": {"step": 4.0},
            "path": SPIRAL,
        }
    )


def _rate(study, executor=None) -> tuple[float, float]:
    """Designs per second of wall time, and the mean evaluation time of a design [s] (from its row)."""
    t0 = time.perf_counter()
    result = run_study(study, executor=executor)
    wall = time.perf_counter() - t0
    return len(result.rows) / wall, sum(r["seconds"] for r in result.rows) / len(result.rows)


def _one_thread_rate(study) -> float:
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return _rate(study)[0]
    finally:
        numba.set_num_threads(threads)


def _ceiling_rate(pool, study) -> float:
    """Designs per second of two plain processes that evaluate every other design of the sweep each (no
    Dask)."""
    designs = study_designs(study)
    t0 = time.perf_counter()
    for future in [pool.submit(_evaluate_chunk, study, designs[part::2]) for part in (0, 1)]:
        future.result()
    return len(designs) / (time.perf_counter() - t0)


def _cpu_seconds() -> float:
    """Processor time of this process and of every process it started [s]."""
    me = psutil.Process()
    total = sum(me.cpu_times()[:2])
    for child in me.children(recursive=True):
        try:
            total += sum(child.cpu_times()[:2])
        except psutil.Error:  # a process that ended meanwhile
            pass
    return total


def _cluster_run(study, cluster) -> tuple[float, float]:
    """Designs per second of wall time on the cluster, and processor seconds per design of all its
    processes."""
    cpu0, t0 = _cpu_seconds(), time.perf_counter()
    result = run_study(study, executor=cluster)
    wall, cpu = time.perf_counter() - t0, _cpu_seconds() - cpu0
    return len(result.rows) / wall, cpu / len(result.rows)


def _evaluation_cpu(study) -> float:
    """Processor seconds per design of the evaluation itself, in this thread on one kernel thread."""
    designs = study_designs(study)
    threads = numba.get_num_threads()
    t0 = time.thread_time()
    try:
        for design in designs:
            evaluate_design(study, design, single_thread=True)
    finally:
        numba.set_num_threads(threads)
    return (time.thread_time() - t0) / len(designs)


def run(quick: bool = False) -> list[Row]:
    n, rounds, cheap_n = (16, 1, 64) if quick else (128, 3, 256)
    work, cheap = _study(n, 1), _study(cheap_n, 2, cheap=True)
    run_study(_study(2, 0))  # compile / load the kernels here
    # The rounds interleave the baseline, the ceiling and the cluster, and each keeps its
    # best: the load of other work on the shared cores changes over minutes.
    one_core, in_process, ceiling, two_workers, cluster_cpu, own_cpu = [], [], [], [], [], []
    spawn = multiprocessing.get_context("spawn")
    with (
        ProcessPoolExecutor(2, mp_context=spawn, initializer=warm_up) as pool,
        DaskExecutor(local_cluster=2) as cluster,
    ):
        _ceiling_rate(pool, _study(4, 0))
        run_study(_study(4, 0), executor=cluster)
        for _ in range(rounds):
            one_core.append(_one_thread_rate(work))
            in_process.append(_rate(work)[0])
            ceiling.append(_ceiling_rate(pool, work))
            rate, cpu = _cluster_run(work, cluster)
            two_workers.append(rate)
            cluster_cpu.append(cpu)
            own_cpu.append(_evaluation_cpu(work))
    one_core, in_process, ceiling, two_workers = (
        max(one_core),
        max(in_process),
        max(ceiling),
        max(two_workers),
    )
    cluster_cpu, own_cpu = min(cluster_cpu), min(own_cpu)
    with DaskExecutor(local_cluster=1) as single:
        run_study(_study(4, 3, cheap=True), executor=single)
        local = max(_one_thread_rate(cheap) for _ in range(rounds))
        dask_rate, dask_eval = max(_rate(cheap, single) for _ in range(rounds))
    overhead_ms = 1e3 * (1 / dask_rate - dask_eval)
    efficiency = two_workers / (2 * one_core)
    return [
        Row(
            "design: evaluations/s in-process, all threads",
            in_process,
            one_core,
            "eval/s",
            f"vs in-process 1 thread ({numba.get_num_threads()} numba threads)",
            higher_is_better=True,
        ),
        Row(
            "design: evaluations/s 2 plain processes (ceiling)",
            ceiling,
            one_core,
            "eval/s",
            f"vs in-process 1 thread; efficiency {ceiling / (2 * one_core):.2f}: what the machine gives",
            higher_is_better=True,
        ),
        Row(
            "design: evaluations/s 2-worker LocalCluster",
            two_workers,
            one_core,
            "eval/s",
            f"vs in-process 1 thread; efficiency {efficiency:.2f} (target >= 0.8),"
            f" {two_workers / ceiling:.2f} of the ceiling",
            higher_is_better=True,
        ),
        Row(
            "design: CPU per design, LocalCluster (all processes)",
            1e3 * cluster_cpu,
            1e3 * own_cpu,
            "ms CPU",
            f"evaluation's own CPU in-process; Dask's cost {1e3 * (cluster_cpu - own_cpu):.1f} ms CPU per"
            f" design (CPU efficiency {own_cpu / cluster_cpu:.2f})",
        ),
        Row(
            "design: Dask wall time per cheap design [ms]",
            1e3 / dask_rate,
            1e3 / local,
            "ms",
            f"in-process 1 thread; Dask overhead {overhead_ms:.2f} ms per design (wall less evaluation)",
        ),
    ]
