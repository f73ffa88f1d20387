"""The ``[repair]`` table: settings of the feasibility check and repair (:class:`RepairSpec`)."""

from __future__ import annotations

import math

from .._validation import shown
from ..planning.repair import POSE_COORDINATES, RepairSpec
from .tables import TableReader

__all__ = ["read_repair", "MAX_SAMPLES", "MAX_CHECK_STEPS"]

#: Documented ranges (``problems/README.md``).
MAX_SAMPLES = 10_000  # the NLP holds a few samples x samples arrays
MARGIN_DEG = 45.0
RESOLUTION = (1.0e-6, 1.0e3)
MAX_CHECK_STEPS = 10**7  # (s_end - s_start) / resolution
WEIGHT = (1.0e-6, 1.0e12)
MAX_SMOOTHNESS = 1.0e9
MAX_DEVIATION_MM = 1.0e5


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
        raise t.error("free", f"must be a list of names, got {shown(free)}")
    for f in free:
        if f not in POSE_COORDINATES:
            raise t.error("free", f"unknown coordinate {f!r}; allowed: {list(POSE_COORDINATES)}")
    weight = {"positive": True, "lo": WEIGHT[0], "hi": WEIGHT[1]}
    spec = RepairSpec(
        free=tuple(f for f in POSE_COORDINATES if f in free),
        margin=math.radians(t.number("margin_deg", 0.0, nonnegative=True, hi=MARGIN_DEG, unit=" deg")),
        smoothness=t.number("smoothness", 0.0, nonnegative=True, hi=MAX_SMOOTHNESS),
        max_deviation_mm=t.number(
            "max_deviation_mm",
            math.inf,
            positive=True,
            allow_inf=True,
            hi=MAX_DEVIATION_MM,
            unit=" mm (or inf)",
        ),
        fixed_endpoints=t.boolean("fixed_endpoints", True),
        position_weight=t.number("position_weight", 1.0, unit=" per mm^2", **weight),
        orientation_weight=t.number("orientation_weight", 1.0e4, unit=" per rad^2", **weight),
        samples=t.count("samples", 200, lo=2, hi=MAX_SAMPLES),
        resolution=t.number("resolution", 1.0e-3, positive=True, lo=RESOLUTION[0], hi=RESOLUTION[1]),
        singularity_margin=math.radians(
            t.number("singularity_margin_deg", 0.0, nonnegative=True, hi=MARGIN_DEG, unit=" deg")
        ),
    )
    t.finish()
    return spec
