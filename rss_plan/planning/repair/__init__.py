"""Repair of task paths: the nearest feasible path, by a CasADi NLP solved with IPOPT.

- :mod:`.spec`: :class:`RepairSpec`, what the repair may change (``[repair]``);
- :mod:`.nlp`: the NLP and its IPOPT solve (casadi from :mod:`rss_plan.planning._ipopt`, its only importer);
- :mod:`.solve`: :func:`repair_poses`, :func:`repair_path` and the rounds;
- :mod:`.start`: pose checks and the warm start; :mod:`.result`: :class:`RepairResult`.

The solver modules load on first use, so reading a ``[repair]`` table or a
result needs no casadi. The CSV of a repaired path is written by
:func:`rss_plan.io.write_repair_csv`.
"""

from __future__ import annotations

import importlib

from .result import RepairReason, RepairResult, RepairStatus
from .spec import POSE_COORDINATES, RepairSpec

__all__ = [
    "POSE_COORDINATES",
    "RepairSpec",
    "RepairStatus",
    "RepairReason",
    "RepairResult",
    "repair_poses",
    "repair_path",
    "repair_nlp",
    "RepairNLP",
]

_LAZY = {"repair_poses": ".solve", "repair_path": ".solve", "repair_nlp": ".nlp", "RepairNLP": ".nlp"}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
