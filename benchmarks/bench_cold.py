"""Cold start: a fresh install's first batch calls and demo, the same with an empty kernel cache, the import.

Each figure comes from a fresh interpreter (a child process). Times are the
child's CPU time over all its threads (``time.process_time``), not wall
time: on a shared machine that is the work done, not the load.

- *Fresh install*: a wheel built from this source (``_build/backend.py``,
  which compiles the kernels into it: the build's own time is printed as a
  row too) installed into a folder of its own, run with no
  ``NUMBA_CACHE_DIR``, as after ``pip install .``. Batch IK of 1e6 poses
  with orientation and the paper's operating zone (521 x 521 x 161 grid,
  refined): the first call against the same call made again in that process
  (warm); target: within 1.5 s of it. ``rss-plan demo`` against its second
  run; target: <= 20 s.
- *Empty cache*: the same with numba's cache folder (``NUMBA_CACHE_DIR``) a
  new empty directory: the first call compiles the kernels it uses (what a
  wheel without them, or built for another CPU or numba, costs). The demo's
  baseline is its run with the cache that run filled; target: <= 20 s.
- ``import rss_plan`` against ``import numpy`` (child CPU, median of 3);
  target: <= 0.5 s.

``--quick`` uses 1e5 poses and a 2 mm zone grid and leaves out the demo and
the fresh install.
"""

from __future__ import annotations

import json
import os
import shutil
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


ROOT = Path(rss_plan.__file__).resolve().parents[1]


def _env(cache: str | None, site: Path = ROOT) -> dict:
    """A child's environment: ``site``'s rss_plan first on the path, ``cache`` as numba's cache folder (None:
    numba's own choice, beside the kernels)."""
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("NUMBA_CACHE_DIR", None)
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = cache
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(site), os.environ.get("PYTHONPATH")) if p)
    return env


def _first_call(what: str, size: float, env: dict) -> tuple[float, float]:
    """(first, warm) CPU seconds of one batch call in a fresh interpreter."""
    out = subprocess.run(
        [sys.executable, "-c", FIRST_CALL, what, str(size)],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    times = json.loads(out.stdout.splitlines()[-1])
    return times["first"], times["warm"]


def _demo(env: dict) -> tuple[float, float]:
    """(first, second run) child CPU seconds of ``rss-plan demo``."""
    with tempfile.TemporaryDirectory() as out:
        argv = [sys.executable, "-m", "rss_plan", "demo", "--out", out]
        return child_cpu_seconds(argv, env=env), child_cpu_seconds(argv, env=env)


def _fresh_install(tmp: Path) -> tuple[Path, float]:
    """This source as a wheel with its compiled kernels (no isolation: this environment's numba), installed
    into ``tmp/site``; and the build's CPU seconds."""
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    for name in ("_build", "rss_plan"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    pip = [sys.executable, "-m", "pip", "-q"]
    env = _env(None, src)
    build = child_cpu_seconds(
        [*pip, "wheel", "--no-build-isolation", "--no-deps", "-w", str(tmp), str(src)], env
    )
    (wheel,) = tmp.glob("rss_plan-*.whl")
    subprocess.run([*pip, "install", "--no-deps", "--target", str(tmp / "site"), str(wheel)], check=True)
    return tmp / "site", build


def run(quick: bool = False) -> list[Row]:
    n = 10**5 if quick else 10**6
    step = 2.0 if quick else 0.5
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        if not quick:
            site, build = _fresh_install(Path(tmp))
            fresh = _env(None, site)
            ik_first, ik_warm = _first_call("ik", n, fresh)
            zone_first, zone_warm = _first_call("zone", step, fresh)
            demo_first, demo_again = _demo(fresh)
            rows += [
                Row(
                    f"first batch IK of {n:,} poses, fresh install, CPU (baseline: warm)",
                    ik_first,
                    ik_warm,
                    "s",
                    "within 1.5 s of warm",
                ),
                Row(
                    f"first operating zone ({step} mm grid), fresh install, CPU (baseline: warm)",
                    zone_first,
                    zone_warm,
                    "s",
                    "within 1.5 s of warm",
                ),
                Row(
                    "rss-plan demo, fresh install, CPU (baseline: its second run)",
                    demo_first,
                    demo_again,
                    "s",
                    "<= 20 s",
                ),
                Row(
                    "building the wheel with its kernels, CPU (baseline: the fresh demo)",
                    build,
                    demo_first,
                    "s",
                ),
            ]
        with tempfile.TemporaryDirectory() as cache:
            ik_first, ik_warm = _first_call("ik", n, _env(cache))
        with tempfile.TemporaryDirectory() as cache:
            zone_first, zone_warm = _first_call("zone", step, _env(cache))
        rows += [
            Row(f"first batch IK of {n:,} poses, empty cache, CPU (baseline: warm)", ik_first, ik_warm, "s"),
            Row(
                f"first operating zone ({step} mm grid), empty cache, CPU (baseline: warm)",
                zone_first,
                zone_warm,
                "s",
            ),
        ]
        if not quick:
            with tempfile.TemporaryDirectory() as cache:
                cold, warm = _demo(_env(cache))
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
