"""Design studies: geometry evaluations per second in-process and on a 2-worker Dask LocalCluster.

The work is a Sobol sweep of the shipped study's family (six free Table I
parameters, the paper's zone box at 4 mm, five orientations, the paper's
spiral). The baseline of the scaling row is the same sweep in this process
on one compiled-kernel thread (one core); the LocalCluster has two worker
processes with one thread each, so a scaling efficiency of 1 is twice the
baseline's rate. The overhead row runs cheap designs (a 3-point grid, one
orientation, no path) in-process and on a one-worker LocalCluster: the
difference per design is what the Dask path costs on top of the evaluation.
The machine's two cores are shared with other work, so the figures move
from run to run.
"""

from __future__ import annotations

import time

import numba
from _bench import Row

from rss_plan.design import DaskExecutor, run_study, study_from_dict

FAMILY = {
    "R": [150.0, 190.0], "r": [140.0, 180.0], "phi_b_deg": [20.0, 40.0], "phi_mp_deg": [6.0, 14.0],
    "l1": [58.0, 78.0], "l2": [150.0, 186.0],
}
SPIRAL = {"kind": "helix", "radius": 30.0, "omega": 0.4, "pitch": 1.5, "z0": 225.0, "s": [1.0, 20.0]}


def _study(samples: int, seed: int, cheap: bool = False):
    design = {"method": "sobol", "samples": samples, "seed": seed, "baseline": False, "parameters": FAMILY}
    if cheap:
        return study_from_dict({"design": {**design, "dexterity_points": 2},
                                "workspace": {"x": [0, 0], "y": [0, 0], "z": [240, 250], "step": 5.0}})
    return study_from_dict({
        "design": {**design, "dexterity_points": 150,
                   "orientations_deg": [[0, 0, 0], [5, 0, 0], [-5, 0, 0], [0, 5, 0], [0, -5, 0]]},
        "workspace": {"step": 4.0}, "path": SPIRAL,
    })


def _rate(study, executor=None) -> float:
    t0 = time.perf_counter()
    result = run_study(study, executor=executor)
    return len(result.rows) / (time.perf_counter() - t0)


def run(quick: bool = False) -> list[Row]:
    n = 16 if quick else 64
    warm = _study(2, 0)
    run_study(warm)  # compile / load the kernels here
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    one_core = _rate(_study(n, 1))
    numba.set_num_threads(threads)
    in_process = _rate(_study(n, 1))
    with DaskExecutor(local_cluster=2) as cluster:
        run_study(warm, executor=cluster)
        two_workers = _rate(_study(n, 1), cluster)
    cheap_n = 64 if quick else 256
    numba.set_num_threads(1)
    cheap_local = _rate(_study(cheap_n, 2, cheap=True))
    numba.set_num_threads(threads)
    with DaskExecutor(local_cluster=1) as single:
        run_study(_study(4, 3, cheap=True), executor=single)
        cheap_dask = _rate(_study(cheap_n, 2, cheap=True), single)
    overhead_ms = 1e3 * (1 / cheap_dask - 1 / cheap_local)
    efficiency = two_workers / (2 * one_core)
    return [
        Row("design: evaluations/s in-process, all threads", in_process, one_core, "eval/s",
            f"vs 1 thread ({threads} numba threads)", higher_is_better=True),
        Row("design: evaluations/s 2-worker LocalCluster", two_workers, one_core, "eval/s",
            f"vs in-process 1 thread; efficiency {efficiency:.2f} (target >= 0.8)", higher_is_better=True),
        Row("design: Dask time per cheap design [ms]", 1e3 / cheap_dask, 1e3 / cheap_local, "ms",
            f"in-process baseline; overhead {overhead_ms:.2f} ms per design"),
    ]
