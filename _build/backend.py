"""rss_plan's build backend: setuptools', and a wheel that carries its compiled kernels.

``build_wheel`` builds setuptools' wheel, then runs ``python -m
rss_plan._kernels.warm`` on this source tree with numba's cache in a new,
empty folder (``NUMBA_CACHE_DIR``), and adds what that compiled to the wheel
as ``rss_plan/_kernels/_compiled`` (its ``RECORD`` rewritten), which
importing the package copies into numba's cache (``rss_plan._kernels``): a
fresh install's first batch call then loads its kernels instead of
compiling them.
Only those files go in, whatever caches the source tree holds (a kernel
cached there may be stale: numba keys a kernel by its own file's content,
not by the files it inlines). numba keys them by the source's content,
numba's version and the CPU, so a wheel built on the machine it is
installed on, as ``pip install .`` does, is the case this serves; elsewhere
the kernels compile on first use as before. Editable installs and sdists are
setuptools' own.

``RSS_PLAN_PRECOMPILE``: unset or ``1`` compiles every part, ``0`` none, a
comma-separated list those parts (``rss_plan._kernels.warm.PARTS``; another
name is an error). When compiling fails (no numba, say), the wheel is built
without the kernels and says so.
"""

from __future__ import annotations

import ast
import base64
import csv
import glob
import hashlib
import io
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F403 (every hook setuptools has, the two below replaced)

#: What compiling the kernels imports (of pyproject's [project] dependencies, with their lower bounds).
KERNEL_REQUIRES = ["numpy>=1.24", "scipy>=1.10", "numba>=0.58", "ruckig>=0.9", "tqdm>=4.60"]
_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_KERNELS = os.path.join(_ROOT, "rss_plan", "_kernels")
_IN_WHEEL = "rss_plan/_kernels/_compiled/"  # rss_plan._kernels.SHIPPED; copied to numba's cache on import


def _known_parts() -> list[str]:
    """``PARTS`` of ``rss_plan/_kernels/warm.py``, read from its source (nothing of rss_plan is imported)."""
    with open(os.path.join(_KERNELS, "warm.py"), encoding="utf-8") as f:
        tree = ast.parse(f.read())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "PARTS" for t in node.targets):
            return list(ast.literal_eval(node.value))
    raise RuntimeError("rss_plan/_kernels/warm.py has no PARTS")


def _parts() -> list[str] | None:
    """The parts to compile: None for none, [] for every part; a ValueError for an unknown name."""
    value = os.environ.get("RSS_PLAN_PRECOMPILE", "1").strip()
    if value in ("0", ""):
        return None
    if value == "1":
        return []
    parts = [p.strip() for p in value.split(",") if p.strip()]
    known = _known_parts()
    unknown = [p for p in parts if p not in known]
    if unknown:
        raise ValueError(
            f"RSS_PLAN_PRECOMPILE={value!r}: unknown parts {unknown}; give 1 (every part), 0 (none) or a"
            f" comma-separated list of {', '.join(known)}"
        )
    return parts


def get_requires_for_build_wheel(config_settings=None):
    extra = KERNEL_REQUIRES if _parts() is not None else []
    return _setuptools.get_requires_for_build_wheel(config_settings) + extra


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    parts = _parts()
    name = _setuptools.build_wheel(wheel_directory, config_settings, metadata_directory)
    if parts is not None:
        with tempfile.TemporaryDirectory() as cache:
            files = _compile_kernels(parts, cache)
            if files:
                _add_to_wheel(os.path.join(wheel_directory, name), files)
    return name


def _compile_kernels(parts: list[str], cache: str) -> list[str]:
    """The cache files ``warm`` writes into the empty folder ``cache`` for this tree's kernels ([] when it
    fails)."""
    env = dict(os.environ, MPLBACKEND="Agg", NUMBA_CACHE_DIR=cache)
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
        return []
    # the kernels' folder numba made in the empty cache (named by the package folder and its path's hash)
    return sorted(glob.glob(os.path.join(cache, "_kernels_*", "*.nb[ic]")))


def _record_hash(data: bytes) -> str:
    return "sha256=" + base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()


def _add_to_wheel(path: str, files: list[str]) -> None:
    """Add ``files`` to the wheel at ``path`` as ``rss_plan/_kernels/_compiled/<name>``, with the ``ID`` of
    the set (the SHA-256 of their names and contents) and the wheel's RECORD."""
    out = path + ".part"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        record_name = next(n for n in src.namelist() if n.endswith(".dist-info/RECORD"))
        rows = list(csv.reader(io.StringIO(src.read(record_name).decode())))
        rows = [r for r in rows if r and r[0] != record_name and not r[0].startswith(_IN_WHEEL)]
        for item in src.infolist():
            if item.filename != record_name and not item.filename.startswith(_IN_WHEEL):
                dst.writestr(item, src.read(item.filename))
        ident = hashlib.sha256()
        for file in files:
            with open(file, "rb") as f:
                data = f.read()
            arcname = _IN_WHEEL + os.path.basename(file)
            dst.writestr(arcname, data)
            rows.append([arcname, _record_hash(data), str(len(data))])
            ident.update(os.path.basename(file).encode() + b"\0" + hashlib.sha256(data).digest())
        data = (ident.hexdigest() + "\n").encode()
        dst.writestr(_IN_WHEEL + "ID", data)
        rows.append([_IN_WHEEL + "ID", _record_hash(data), str(len(data))])
        rows.append([record_name, "", ""])
        text = io.StringIO()
        csv.writer(text, lineterminator="\n").writerows(rows)
        dst.writestr(record_name, text.getvalue())
    shutil.move(out, path)
