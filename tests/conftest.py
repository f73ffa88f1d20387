"""Shared test fixtures: the paper's platform, the problems folder, a free local UDP port, and a wait until a
stream has bound it."""

from __future__ import annotations

import hashlib
import os
import socket
import tempfile
import time
from collections.abc import Callable

import pytest

from rss_plan import Platform

from _repo import PROBLEMS_DIR


def _one_compile_at_a_time_across_workers() -> None:
    """Make a pytest-xdist worker wait while another compiles the same numba kernel, then load its cache.

    With an empty kernel cache (a fresh checkout, CI) the workers start on
    tests that use the same kernels, and each compiled them: in
    ``tests/analysis`` and ``tests/kinematics`` on two workers a third of the
    compile time was the second worker compiling what the first was
    compiling. numba's ``Dispatcher.compile`` looks in the disk cache before
    it compiles, so holding a file lock per cached function (per cache
    folder, so other checkouts are not held up) around it is enough. The
    lock is taken inside numba's own compiler lock (every thread of a
    process takes the two in one order); across processes a kernel's lock
    is only ever waited for by a caller's, and calls do not go round in a
    circle.
    """
    import fcntl

    from numba.core import caching, dispatcher
    from numba.core.compiler_lock import global_compiler_lock

    compile_ = dispatcher.Dispatcher.compile
    folder = os.path.join(tempfile.gettempdir(), f"rss_plan-test-compile-locks-{os.getuid()}")
    os.makedirs(folder, exist_ok=True)

    def compile(self, sig):
        if isinstance(self._cache, caching.NullCache):
            return compile_(self, sig)
        name = f"{self._cache.cache_path}:{self.py_func.__module__}.{self.py_func.__qualname__}"
        with (
            global_compiler_lock,
            open(os.path.join(folder, hashlib.sha1(name.encode()).hexdigest()), "w") as f,
        ):
            fcntl.flock(f, fcntl.LOCK_EX)  # released when f closes
            return compile_(self, sig)

    dispatcher.Dispatcher.compile = compile


if os.environ.get("PYTEST_XDIST_WORKER") and hasattr(os, "getuid"):
    _one_compile_at_a_time_across_workers()


@pytest.fixture(scope="session")
def paper_platform() -> Platform:
    """The paper's Table I platform (frozen, so one for the whole session)."""
    return Platform.paper()


@pytest.fixture(scope="session")
def problems_dir():
    """The folder of the shipped problem files."""
    return PROBLEMS_DIR


@pytest.fixture
def udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture
def wait_until_bound() -> Callable[[int, float], None]:
    """A function ``wait(port, seconds)``: return once something has bound ``port`` (or after ``seconds``)."""

    def wait(port: int, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
                try:
                    probe.bind(("127.0.0.1", port))
                except OSError:
                    return
            time.sleep(0.05)

    return wait
