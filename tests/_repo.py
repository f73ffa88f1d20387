"""Where the repository's folders are, for tests at any depth of ``tests/`` (read through pytest's
``pythonpath``)."""

from __future__ import annotations

from pathlib import Path

#: The repository's root.
ROOT = Path(__file__).resolve().parent.parent
#: The shipped problem files.
PROBLEMS_DIR = ROOT / "problems"
#: The tests' own data files.
DATA_DIR = ROOT / "tests" / "data"
