"""Cold start: a fresh install's first batch calls and demo with an empty kernel cache, and the import.

Each figure comes from a fresh interpreter (a child process) whose numba
cache folder (``NUMBA_CACHE_DIR``) is a new empty directory, as after
``pip install``: its first call compiles the kernels it uses. The baseline
is the same call made again in that process (warm: compiled and loaded).
Times are the child's CPU time over all its threads (``time.process_time``),
not wall time: on a shared machine that is the work done, not the load.

- batch IK of 1e6 poses with orientation, and the paper's operating zone
  (521 x 521 x 161 grid, refined): first call against the warm call;
  target: within 1.5 s of it;
- ``rss-plan demo`` with an empty cache against the demo with the cache that
  run filled (the demo's own work: figures, plans, files); target: <= 20 s;
- ``import rss_plan`` against ``import numpy`` (child CPU, median of 3);
  target: <= 0.5 s.

``--quick`` uses 1e5 poses and a 2 mm zone grid and leaves the demo out.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from _bench import Row, child_cpu_seconds

import rss_plan

# Run in the child: the first and the second call of one batch function, CPU time over all threads.
FIRST_CALL = """
import json, sys, time
import numpy as np
from rss_plan import Platform, ik
from rss_plan.analysis.workspace import operating_zone

what, size = sys.argv[1], float(sys.argv[2])
p = Platform.paper()
if what == "ik":
    rng = np.random.default_rng(1)
    n = int(size)
    positions = rng.uniform([-60, -60, 210], [60, 60, 290], (n, 3))
    rpy = rng.uniform(-0.3, 0.3, (n, 3))
    call = lambda: ik(p, positions, rpy)
else:
    call = lambda: operating_zone(p, x=(-130.0, 130.0), y=(-130.0, 130.0), z=(210.0, 290.0), step=size)
times = []
for _ in range(3):
    c0 = time.process_time()
    call()
    times.append(time.process_time() - c0)
print(json.dumps({"first": times[0], "warm": min(times[1:])}))
"""


def _env(cache: str) -> dict:
    """A child's environment: this run's rss_plan first on the path, ``cache`` as numba's cache folder."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, MPLBACKEND="Agg")
    root = str(Path(rss_plan.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)
    return env


def _first_call(what: str, size: float) -> tuple[float, float]:
    """(first, warm) CPU seconds of one batch call in a fresh interpreter with an empty kernel cache."""
    with tempfile.TemporaryDirectory() as cache:
        out = subprocess.run(
            [sys.executable, "-c", FIRST_CALL, what, str(size)],
            env=_env(cache),
            check=True,
            capture_output=True,
            text=True,
        )
    times = json.loads(out.stdout.splitlines()[-1])
    return times["first"], times["warm"]


def _demo() -> tuple[float, float]:
    """(empty cache, filled cache) child CPU seconds of ``rss-plan demo``."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        argv = [sys.executable, "-m", "rss_plan", "demo", "--out", out]
        cold = child_cpu_seconds(argv, env=_env(cache))
        warm = child_cpu_seconds(argv, env=_env(cache))
    return cold, warm


def run(quick: bool = False) -> list[Row]:
    n = 10**5 if quick else 10**6
    step = 2.0 if quick else 0.5
    ik_first, ik_warm = _first_call("ik", n)
    zone_first, zone_warm = _first_call("zone", step)
    rows = [
        Row(
            f"first batch IK of {n:,} poses, empty cache, CPU (baseline: warm)",
            ik_first,
            ik_warm,
            "s",
            "within 1.5 s of warm",
        ),
        Row(
            f"first operating zone ({step} mm grid), empty cache, CPU (baseline: warm)",
            zone_first,
            zone_warm,
            "s",
            "within 1.5 s of warm",
        ),
    ]
    if not quick:
        cold, warm = _demo()
        rows.append(
            Row("rss-plan demo, empty cache, CPU (baseline: cache filled)", cold, warm, "s", "<= 20 s")
        )
    imports = [child_cpu_seconds([sys.executable, "-c", "import rss_plan"], env=_env("")) for _ in range(3)]
    numpy_imports = [child_cpu_seconds([sys.executable, "-c", "import numpy"]) for _ in range(3)]
    rows.append(
        Row(
            "import rss_plan, CPU of a fresh interpreter (baseline: import numpy)",
            float(np.median(imports)),
            float(np.median(numpy_imports)),
            "s",
            "<= 0.5 s",
        )
    )
    return rows
