"""Where the compiled kernels are cached when the package's own folder cannot be written.

numba caches beside the source (``rss_plan/_kernels/__pycache__``); in a
read-only installation ``rss_plan._kernels`` points ``NUMBA_CACHE_DIR`` at the
user's cache folder, or at the temporary directory when that cannot be
written either, so that a second process loads what the first compiled.
"""

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from _kernel_probe import COUNT_COMPILES

import rss_plan
from rss_plan import _kernels

# Counts the rss_plan kernels numba compiles (a cache load is no compilation) while one pose's IK runs.
PROBE = (
    """
import sys
if sys.argv[2] == "numba-first":
    import numba
import rss_plan
assert rss_plan.__file__.startswith(sys.argv[1]), rss_plan.__file__
"""
    + COUNT_COMPILES
    + """from rss_plan import Platform, ik

assert ik(Platform.paper(), [0.0, 0.0, 250.0]).feasible.all()
print(len(compiled))
"""
)


def _blocked(path: Path) -> Path:
    """A folder below a file: it cannot be created, whoever runs (root ignores a folder's write bit)."""
    path.write_text("a file where a folder would go\n")
    return path / "folder"


def test_a_read_only_installation_caches_in_the_temporary_directory(tmp_path):
    package = tmp_path / "site" / "rss_plan"
    shutil.copytree(Path(rss_plan.__file__).parent, package, ignore=shutil.ignore_patterns("__pycache__"))
    (package / "_kernels" / "__pycache__").write_text("numba cannot make its cache folder here\n")
    env = {
        k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "PYTHONPATH")
    }
    env.update(
        PYTHONPATH=str(tmp_path / "site"),
        PYTHONDONTWRITEBYTECODE="1",
        HOME=str(_blocked(tmp_path / "home")),
        TMPDIR=str(tmp_path / "tmp"),
    )
    (tmp_path / "tmp").mkdir()

    def run(order):
        out = subprocess.run(
            [sys.executable, "-c", PROBE, str(tmp_path / "site"), order],
            env=env,
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert out.returncode == 0, out.stderr
        return int(out.stdout.split()[-1])

    assert run("rss_plan-first") >= 1  # compiled, and cached
    assert run("numba-first") == 0  # loaded from that cache, numba imported before rss_plan or not
    assert list((tmp_path / "tmp").glob("rss_plan-numba-*/*/*.nbi"))


def test_the_cache_folder_is_numbas_choice_where_that_can_be_written(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    user = str(tmp_path / "user")
    assert _kernels._cache_dir(str(tmp_path / "pkg" / "__pycache__"), user) is None
    assert _kernels._cache_dir(str(_blocked(tmp_path / "pkg-file")), user) == user
    fallback = _kernels._cache_dir(str(_blocked(tmp_path / "a")), str(_blocked(tmp_path / "b")))
    assert Path(fallback).parent == Path(tempfile.gettempdir()) and Path(fallback).name.startswith(
        "rss_plan-numba-"
    )


def test_a_cache_folder_the_user_set_is_kept(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert _kernels._cache_dir(str(_blocked(tmp_path / "a")), str(_blocked(tmp_path / "b"))) is None


@pytest.mark.parametrize("name", ["__pycache__", "deep/er/folder"])
def test_writable_looks_up_the_nearest_existing_folder(tmp_path, name):
    assert _kernels._writable(str(tmp_path / name))
    assert not _kernels._writable(str(_blocked(tmp_path / "x") / name))
