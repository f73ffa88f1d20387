"""The ``[repair]`` table: settings of the feasibility check and repair (:class:`RepairSpec`)."""

from __future__ import annotations

import math

from ..planning.repair.spec import POSE_COORDINATES, RepairSpec
from .tables import TableReader

__all__ = ["read_repair"]


def read_repair(t: TableReader) -> RepairSpec:
    """Read the ``[repair]`` table.

    Parameters
    ----------
    t : TableReader
        The table, named ``repair``.

    Returns
    -------
    RepairSpec

    Raises
    ------
    ProblemFileError
        Naming the file, the section and the key.

    Examples
    --------
    >>> read_repair(TableReader({"free": ["z"]}, "repair", "p.toml")).free
    ('z',)
    """
    free = t.raw("free", list(POSE_COORDINATES))
    if not isinstance(free, list) or not all(isinstance(f, str) for f in free):
        raise t.error("free", f"must be a list of names, got {free!r}")
    for f in free:
        if f not in POSE_COORDINATES:
            raise t.error("free", f"unknown coordinate {f!r}; allowed: {list(POSE_COORDINATES)}")
    samples = t.raw("samples", 200)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        raise t.error("samples", f"must be an integer >= 2, got {samples!r}")
    spec = RepairSpec(
        free=tuple(f for f in POSE_COORDINATES if f in free),
        margin=math.radians(t.number("margin_deg", 0.0, nonnegative=True)),
        smoothness=t.number("smoothness", 0.0, nonnegative=True),
        max_deviation_mm=t.number("max_deviation_mm", math.inf, positive=True, allow_inf=True),
        fixed_endpoints=t.boolean("fixed_endpoints", True),
        position_weight=t.number("position_weight", 1.0, positive=True),
        orientation_weight=t.number("orientation_weight", 1.0e4, positive=True),
        samples=samples,
        resolution=t.number("resolution", 1.0e-3, positive=True),
        singularity_margin=math.radians(t.number("singularity_margin_deg", 0.0, nonnegative=True)),
    )
    t.finish()
    return spec
