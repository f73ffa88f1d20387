"""Geometry families of a design space: paper Table I, and the paired hobby layout of
:mod:`rss_plan.rigs.layouts`.

A family names its parameters (the columns of a study's table, in order),
which of them are angles (``_deg`` keys in a study file), the values of the
parameters a study does not vary (its baseline design), and how one design's
values become a :class:`~rss_plan.platform.geometry.Platform`.

- ``table1`` (the default): the eight parameters of paper Table I through
  :meth:`Platform.from_parameters`; the drive range is the study's
  ``[limits] theta_deg``; the baseline is the paper's geometry.
- ``paired``: :func:`rss_plan.rigs.layouts.paired_layout`, the servos in three
  pairs with their horns horizontal at servo zero. Its nine numeric
  arguments are the parameters; the horn side, the shaft mode and the servo
  range are fixed for a study (:class:`PairedOptions`); the drive range is
  the servo range, as the layout derives it. The baseline is Stewart.js's
  default ``initHexagonal()`` rig (preset ``stewartjs-hexagonal``) as a
  paired layout.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..platform.geometry import PAPER_PARAMETERS, Platform

__all__ = ["Family", "PairedOptions", "FAMILIES", "TABLE_I", "PAIRED"]


@dataclass(frozen=True)
class PairedOptions:
    """The settings of a paired layout that a study keeps fixed.

    Attributes
    ----------
    horns : {"outward", "inward"}
        Horns away from or toward the pair partner at servo zero.
    shafts : {"pair", "joint"}
        One shaft direction per pair, or radial at each pivot.
    servo_range : tuple of float
        Valid servo readings (lo, hi) [rad], servo zero with the horn horizontal.
    """

    horns: str = "outward"
    shafts: str = "pair"
    servo_range: tuple[float, float] = (-math.pi / 2, math.pi / 2)

    def __post_init__(self) -> None:
        if self.horns not in ("outward", "inward"):
            raise ValueError(f"horns must be 'outward' or 'inward', got {self.horns!r}")
        if self.shafts not in ("pair", "joint"):
            raise ValueError(f"shafts must be 'pair' or 'joint', got {self.shafts!r}")
        lo, hi = (float(v) for v in self.servo_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi <= lo + 2 * math.pi):
            raise ValueError(f"servo_range must be finite with lo < hi <= lo + 2 pi, got {[lo, hi]}")
        object.__setattr__(self, "servo_range", (lo, hi))

    def describe(self) -> dict:
        """The options as plain values (for fingerprints and messages)."""
        return {"horns": self.horns, "shafts": self.shafts, "servo_range": list(self.servo_range)}


@dataclass(frozen=True, eq=False)
class Family:
    """A geometry family: its parameters, their baseline values and the platform of one design.

    Attributes
    ----------
    name : str
    parameters : tuple of str
        In the order of a design's values and of the table's columns.
    angles : tuple of str
        The parameters that are angles [rad] (given in degrees in study files).
    baseline : mapping of str to float
        The value of every parameter in the family's reference design [mm, rad].
    reference : str
        What the baseline is, in words.
    """

    name: str
    parameters: tuple[str, ...]
    angles: tuple[str, ...]
    baseline: Mapping[str, float]
    reference: str
    _build: Callable[..., Platform]

    def __reduce__(self):
        return _family, (self.name,)  # by name: a worker uses its own copy of the family

    def unit(self, parameter: str) -> str:
        """``"rad"`` for an angle, ``"mm"`` otherwise."""
        return "rad" if parameter in self.angles else "mm"

    def baseline_design(self) -> np.ndarray:
        """The baseline values in parameter order, shape (n_parameters,) [mm, rad]."""
        return np.array([self.baseline[p] for p in self.parameters], dtype=float)

    def build(self, values, *, drive_limits, options, name: str) -> Platform:
        """The platform of one design.

        Parameters
        ----------
        values : sequence of float
            One value per parameter, in order [mm, rad].
        drive_limits : ndarray, shape (6, 2)
            The study's ``[limits]`` drive range [rad] (``table1`` only).
        options : PairedOptions or None
            The fixed settings (``paired`` only).
        name : str

        Returns
        -------
        Platform

        Raises
        ------
        GeometryError
            Values that build no platform (the reason names what is wrong).

        Examples
        --------
        >>> p = PAIRED.build(PAIRED.baseline_design(), drive_limits=None, options=PairedOptions(), name="rig")
        >>> p.name, round(float(p.rod_lengths[0]), 1)
        ('rig', 130.0)
        """
        params = dict(zip(self.parameters, (float(v) for v in values)))
        return self._build(params, drive_limits, options, name)


def _table1(params, drive_limits, options, name) -> Platform:
    return Platform.from_parameters(**params, drive_limits=drive_limits, name=name)


def _paired(params, drive_limits, options, name) -> Platform:
    from ..rigs.layouts import paired_layout  # the layout generators load only for a paired study

    options = options or PairedOptions()
    args = [
        params.pop(k) for k in ("base_radius", "base_half_angle", "platform_radius", "platform_half_angle")
    ]
    return paired_layout(
        *args,
        **params,
        horns=options.horns,
        shafts=options.shafts,
        servo_range=options.servo_range,
        name=name,
    )


TABLE_I = Family(
    "table1",
    tuple(PAPER_PARAMETERS),
    ("phi_b", "phi_mp"),
    MappingProxyType(dict(PAPER_PARAMETERS)),
    "paper Table I",
    _table1,
)

# Stewart.js initHexagonal() defaults (rss_plan.rigs.layouts.stewartjs_hexagonal): shafts 20 mm either side of
# the midpoints of hexagon sides 80 mm from the centre, anchors 20 mm either side of the platform sides'
# midpoints 50 mm from the centre (the platform turned), horns 50 mm, rods 130 mm, first pair at 60 deg.
PAIRED = Family(
    "paired",
    (
        "base_radius",
        "base_half_angle",
        "platform_radius",
        "platform_half_angle",
        "crank_length",
        "rod_length",
        "rotation",
        "base_height",
        "platform_height",
    ),
    ("base_half_angle", "platform_half_angle", "rotation"),
    MappingProxyType(
        {
            "base_radius": math.hypot(80.0, 20.0),
            "base_half_angle": math.atan2(20.0, 80.0),
            "platform_radius": math.hypot(50.0, 20.0),
            "platform_half_angle": math.pi / 3 - math.atan2(20.0, 50.0),
            "crank_length": 50.0,
            "rod_length": 130.0,
            "rotation": math.pi / 3,
            "base_height": 0.0,
            "platform_height": 0.0,
        }
    ),
    "the default rig of Stewart.js initHexagonal() as a paired layout",
    _paired,
)

#: The families by name (``[design] layout``).
FAMILIES: Mapping[str, Family] = MappingProxyType({f.name: f for f in (TABLE_I, PAIRED)})


def _family(name: str) -> Family:
    return FAMILIES[name]
