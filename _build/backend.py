"""rss_plan's build backend: setuptools', and a wheel that carries its compiled kernels.

``build_wheel`` first runs ``python -m rss_plan._kernels.warm`` on this
source tree, which compiles the kernels that first uses need into numba's
cache beside their source (``rss_plan/_kernels/__pycache__``), and the wheel
takes those files as package data: a fresh install's first batch call then
loads its kernels instead of compiling them (numba keys them by the source's
content, numba's version and the CPU, so a wheel built on the machine it is
installed on, as ``pip install .`` does, is the case this serves; elsewhere
the kernels compile on first use as before). Editable installs and sdists
are setuptools' own.

``RSS_PLAN_PRECOMPILE``: unset or ``1`` compiles every part, ``0`` none, a
comma-separated list those parts (``rss_plan._kernels.warm.PARTS``). When
compiling fails, the wheel is built without the kernels and says so.
"""

from __future__ import annotations

import os
import subprocess
import sys

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F403 (every hook setuptools has, the two below replaced)

#: What compiling the kernels imports (of pyproject's [project] dependencies, with their lower bounds).
KERNEL_REQUIRES = ["numpy>=1.24", "scipy>=1.10", "numba>=0.58", "ruckig>=0.9", "tqdm>=4.60"]
_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _parts() -> list[str] | None:
    """The parts to compile: None for none, [] for every part."""
    value = os.environ.get("RSS_PLAN_PRECOMPILE", "1").strip()
    if value in ("0", ""):
        return None
    if value == "1":
        return []
    return [p.strip() for p in value.split(",") if p.strip()]


def get_requires_for_build_wheel(config_settings=None):
    extra = KERNEL_REQUIRES if _parts() is not None else []
    return _setuptools.get_requires_for_build_wheel(config_settings) + extra


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    parts = _parts()
    if parts is not None:
        _compile_kernels(parts)
    return _setuptools.build_wheel(wheel_directory, config_settings, metadata_directory)


def _compile_kernels(parts: list[str]) -> None:
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("NUMBA_CACHE_DIR", None)  # beside the source, where the wheel takes them from
    env["PYTHONPATH"] = os.pathsep.join(p for p in (_ROOT, os.environ.get("PYTHONPATH")) if p)
    try:
        subprocess.run(
            [sys.executable, "-m", "rss_plan._kernels.warm", *parts],
            cwd=_ROOT,
            env=env,
            check=True,
            timeout=3600,
        )
    except (OSError, subprocess.SubprocessError) as exc:
        print(
            f"rss_plan: the wheel carries no compiled kernels ({exc}); they compile on first use",
            file=sys.stderr,
        )
