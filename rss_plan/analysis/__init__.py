"""What a platform can do, without timing: the operating area zone (:mod:`.workspace`) and the
continuous feasibility check of task paths (:mod:`.feasibility`, its grids in :mod:`._check_grid`).
"""

from __future__ import annotations

from .._lazy import lazy_names

__all__ = ["operating_zone", "ZoneResult", "ZoneOptions", "check_path", "FeasibilityResult"]

__getattr__, __dir__ = lazy_names(
    __name__,
    {
        "operating_zone": ".workspace",
        "ZoneResult": ".workspace",
        "ZoneOptions": ".workspace",
        "check_path": ".feasibility",
        "FeasibilityResult": ".feasibility",
    },
)
