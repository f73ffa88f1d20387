"""The real ``rss-plan`` CLI in a subprocess, for the hostile-input tests: the command line and its memory
limit.

Each run gets at most ``MEMORY`` bytes of address space (``RLIMIT_AS``), so an input that would make the CLI
allocate without bound fails the run instead of the machine. The tests read this module from ``tests/``
(``pythonpath`` in pyproject's pytest options).
"""

from __future__ import annotations

import resource
import sys

#: Address space of each run [bytes].
MEMORY = 2 << 30


def limit_memory() -> None:
    """The ``preexec_fn`` of a run: at most ``MEMORY`` bytes of address space."""
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))


def rss_plan_command(*args) -> list[str]:
    """``python -m rss_plan ARGS`` with this interpreter (each argument as a string)."""
    return [sys.executable, "-m", "rss_plan", *map(str, args)]
