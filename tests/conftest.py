"""Shared test fixtures: the paper's platform, the problems folder, a free local UDP port, and a wait until a
stream has bound it."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable

import pytest

from rss_plan import Platform

from _repo import PROBLEMS_DIR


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
