"""The design space: the parameters of a geometry family, each fixed, a range or a list.

A design is one value per parameter of the space's family
(:mod:`rss_plan.design.families`): by default the eight of paper Table I in
the order of :meth:`rss_plan.Platform.from_parameters`, ``R, r, phi_b,
phi_mp, h_b, h_mp, l1, l2`` (mm and rad, ``CONVENTIONS.md``), or the nine
of the paired hobby layout. Samplers draw points of the unit
cube over the free parameters (those with a range or a list) and
:meth:`DesignSpace.decode` maps them to designs, so grids, Latin hypercubes,
Sobol sequences and the optimiser share one mapping.

The derived constraints (:class:`Constraints`) are checked on the built
platform: a design that breaks one is a row of the study with the reason, not
an error.
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scipy.stats import qmc

from .families import FAMILIES, TABLE_I, Family, PairedOptions

__all__ = [
    "PARAMETERS",
    "ANGLE_PARAMETERS",
    "ParameterKind",
    "Parameter",
    "Constraints",
    "Violation",
    "DesignSpace",
    "SAMPLERS",
]

#: The eight Table I parameters, in the order of ``Platform.from_parameters`` (the default family).
PARAMETERS = TABLE_I.parameters
#: The angles among them [rad] (``_deg`` keys in study and problem files).
ANGLE_PARAMETERS = TABLE_I.angles
#: Sampling methods of a sweep.
SAMPLERS = ("grid", "lhs", "sobol")


class ParameterKind(enum.Enum):
    """How a parameter varies over the space."""

    FIXED = "fixed"
    RANGE = "range"  # every value in [lo, hi]
    CHOICE = "list"  # one of the listed values


@dataclass(frozen=True)
class Parameter:
    """One Table I parameter of the space.

    Attributes
    ----------
    name : str
        A parameter of the space's family (:data:`PARAMETERS` for Table I).
    kind : ParameterKind
    values : tuple of float
        ``(value,)`` when fixed, ``(lo, hi)`` for a range, the listed values
        for a list [mm or rad; deg when ``degrees``].
    degrees : bool
        The values of an angle are in degrees: designs are drawn in degrees
        and converted with ``math.radians``, as a problem file's ``_deg`` key
        is, so a design written back as a problem file is the same platform
        to the last bit.
    """

    name: str
    kind: ParameterKind
    values: tuple[float, ...]
    degrees: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"a design parameter needs a name, got {self.name!r}")
        values = tuple(float(v) for v in self.values)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"{self.name}: values must be finite, got {list(values)}")
        expected = {ParameterKind.FIXED: "one value", ParameterKind.RANGE: "two values lo < hi"}
        if (self.kind is ParameterKind.FIXED and len(values) != 1) or (
            self.kind is ParameterKind.RANGE and (len(values) != 2 or not values[0] < values[1])
        ):
            raise ValueError(
                f"{self.name}: a {self.kind.value} parameter takes {expected[self.kind]}, got {list(values)}"
            )
        if self.kind is ParameterKind.CHOICE and not values:
            raise ValueError(f"{self.name}: a list parameter needs at least one value")
        object.__setattr__(self, "values", values)

    def _radians(self, values: np.ndarray) -> np.ndarray:
        return np.radians(values) if self.degrees else values

    @property
    def free(self) -> bool:
        """Whether the parameter varies (a range or a list)."""
        return self.kind is not ParameterKind.FIXED

    def decode(self, u: np.ndarray) -> np.ndarray:
        """Values for unit-interval coordinates.

        Parameters
        ----------
        u : ndarray, shape (n,)
            Coordinates in [0, 1].

        Returns
        -------
        ndarray, shape (n,)
            A range maps u linearly onto [lo, hi]; a list takes value
            ``floor(u * len)`` (the last one at u = 1); a fixed parameter
            ignores u [mm or rad].
        """
        u = np.asarray(u, dtype=float)
        if self.kind is ParameterKind.FIXED:
            return self._radians(np.full(u.shape, self.values[0]))
        if self.kind is ParameterKind.RANGE:
            lo, hi = self.values
            return self._radians(lo + np.clip(u, 0.0, 1.0) * (hi - lo))
        index = np.minimum((np.clip(u, 0.0, 1.0) * len(self.values)).astype(int), len(self.values) - 1)
        return self._radians(np.asarray(self.values)[index])

    def levels(self, n: int) -> np.ndarray:
        """Grid levels [mm or rad]: n evenly spaced values of a range (ends included), a list's values, or the
        fixed value."""
        if self.kind is ParameterKind.RANGE:
            return self._radians(np.linspace(self.values[0], self.values[1], n))
        return self._radians(np.asarray(self.values))


class Violation(NamedTuple):
    """A derived constraint that a design breaks."""

    constraint: str
    message: str


@dataclass(frozen=True)
class Constraints:
    """Derived constraints of a design, checked on the built platform.

    Attributes
    ----------
    rod_longer_than_crank : bool
        Require ``l2 > l1`` (a rod shorter than its crank folds through the
        drive axis).
    min_base_joint_gap : float
        Smallest distance between any two drive centres A_i [mm] (the
        drives and their housings must fit).
    min_platform_joint_gap : float
        Smallest distance between any two platform joints B~_i [mm] (the
        spherical joints must not collide).
    """

    rod_longer_than_crank: bool = True
    min_base_joint_gap: float = 10.0
    min_platform_joint_gap: float = 10.0

    def __post_init__(self) -> None:
        for name in ("min_base_joint_gap", "min_platform_joint_gap"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite distance >= 0 mm, got {value}")

    def describe(self) -> list[str]:
        """The constraints in words, one line each."""
        lines = ["rod longer than crank (l2 > l1)"] if self.rod_longer_than_crank else []
        lines.append(f"drive centres at least {self.min_base_joint_gap:g} mm apart")
        lines.append(f"platform joints at least {self.min_platform_joint_gap:g} mm apart")
        return lines

    def check(self, platform) -> list[Violation]:
        """The constraints a platform breaks (empty when it keeps them all).

        Parameters
        ----------
        platform : Platform

        Returns
        -------
        list of Violation

        Examples
        --------
        >>> from rss_plan import Platform
        >>> Constraints(min_platform_joint_gap=60.0).check(Platform.paper())[0].constraint
        'min_platform_joint_gap'
        """
        out = []
        l1, l2 = float(np.min(platform.crank_lengths)), float(np.min(platform.rod_lengths))
        if self.rod_longer_than_crank and not l2 > float(np.max(platform.crank_lengths)):
            out.append(
                Violation(
                    "rod_longer_than_crank", f"rod l2 = {l2:g} mm is not longer than crank l1 = {l1:g} mm"
                )
            )
        for name, points, what in (
            ("min_base_joint_gap", platform.base_joints, "drive centres"),
            ("min_platform_joint_gap", platform.platform_joints, "platform joints"),
        ):
            gap, i, j = _closest_pair(points)
            if gap < getattr(self, name):
                out.append(
                    Violation(
                        name,
                        f"{what} of legs {i + 1} and {j + 1} are {gap:.4g} mm apart "
                        f"(at least {getattr(self, name):g} mm required)",
                    )
                )
        return out


def _closest_pair(points: np.ndarray) -> tuple[float, int, int]:
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
    d[np.diag_indices(len(points))] = np.inf
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    return float(d[i, j]), int(min(i, j)), int(max(i, j))


@dataclass(frozen=True)
class DesignSpace:
    """The parameters of a geometry family (each fixed, a range or a list) and the derived constraints.

    Parameters not given are fixed at the family's baseline value (paper
    Table I for ``table1``).

    Parameters
    ----------
    parameters : mapping of str to Parameter, or tuple of Parameter
        Any parameters of the family (:data:`PARAMETERS` for Table I).
    constraints : Constraints
    family : Family or str
        ``"table1"`` (default) or ``"paired"`` (:mod:`rss_plan.design.families`).
    options : PairedOptions, optional
        The fixed settings of a paired layout (default :class:`PairedOptions`).

    Raises
    ------
    ValueError
        An unknown or repeated parameter name, degrees for a length, an
        unknown family, or options for a family that has none.

    Examples
    --------
    >>> space = DesignSpace({"l2": Parameter("l2", ParameterKind.RANGE, (150.0, 190.0))})
    >>> space.free_names, space.decode([[0.5]])[0].tolist()[-1]
    (('l2',), 170.0)
    >>> DesignSpace((Parameter("rod_length", ParameterKind.RANGE, (100.0, 160.0)),), family="paired").names[5]
    'rod_length'
    """

    parameters: tuple[Parameter, ...]
    constraints: Constraints = field(default_factory=Constraints)
    family: Family = TABLE_I
    options: PairedOptions | None = None

    def __post_init__(self) -> None:
        family = self.family
        if isinstance(family, str):
            if family not in FAMILIES:
                raise ValueError(f"unknown geometry family {family!r}; expected one of {list(FAMILIES)}")
            family = FAMILIES[family]
        if not isinstance(family, Family):
            raise TypeError(f"expected a Family or its name, got {type(family).__name__}")
        options = self.options
        if family.name == "paired":
            options = options if options is not None else PairedOptions()
        elif options is not None:
            raise ValueError(f"the {family.name} family has no layout options")
        given = (
            list(self.parameters.values()) if isinstance(self.parameters, Mapping) else list(self.parameters)
        )
        by_name: dict[str, Parameter] = {}
        for p in given:
            if not isinstance(p, Parameter):
                raise TypeError(f"expected Parameter objects, got {type(p).__name__}")
            if p.name not in family.parameters:
                raise ValueError(
                    f"unknown design parameter {p.name!r} of the {family.name} family; "
                    f"expected one of {list(family.parameters)}"
                )
            if p.degrees and p.name not in family.angles:
                raise ValueError(f"{p.name} is a length: it has no degrees")
            if p.name in by_name:
                raise ValueError(f"design parameter {p.name!r} given twice")
            by_name[p.name] = p
        full = tuple(
            by_name.get(n, Parameter(n, ParameterKind.FIXED, (family.baseline[n],)))
            for n in family.parameters
        )
        object.__setattr__(self, "parameters", full)
        object.__setattr__(self, "family", family)
        object.__setattr__(self, "options", options)

    @property
    def names(self) -> tuple[str, ...]:
        """Every parameter of the family, in the order of a design's values."""
        return self.family.parameters

    def build(self, values, drive_limits, name: str):
        """The platform of one design (:meth:`Family.build` with the space's options); raises
        GeometryError."""
        return self.family.build(values, drive_limits=drive_limits, options=self.options, name=name)

    @property
    def free(self) -> tuple[Parameter, ...]:
        """The parameters that vary, in the family's order."""
        return tuple(p for p in self.parameters if p.free)

    @property
    def free_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.free)

    @property
    def dimension(self) -> int:
        """Number of free parameters (the dimension of the unit cube)."""
        return len(self.free)

    def decode(self, u) -> np.ndarray:
        """Designs for points of the unit cube over the free parameters.

        Parameters
        ----------
        u : array_like, shape (n, dimension)
            Coordinates in [0, 1].

        Returns
        -------
        ndarray, shape (n, len(names))
            Parameter values in the family's order [mm, rad].

        Raises
        ------
        ValueError
            ``u`` of the wrong shape.
        """
        u = np.asarray(u, dtype=float)
        if u.ndim != 2 or u.shape[1] != self.dimension:
            raise ValueError(f"expected unit-cube points of shape (n, {self.dimension}), got {u.shape}")
        out = np.empty((len(u), len(self.names)))
        k = 0
        for j, p in enumerate(self.parameters):
            out[:, j] = p.decode(u[:, k] if p.free else np.zeros(len(u)))
            k += p.free
        return out

    def sample(self, method: str, n: int, seed: int, levels: int = 3) -> np.ndarray:
        """The designs of a sweep.

        Parameters
        ----------
        method : {"grid", "lhs", "sobol"}
            ``grid``: every combination of ``levels`` values per range and
            every value of each list (``n`` is ignored); ``lhs``: a Latin
            hypercube of n points; ``sobol``: n scrambled Sobol points (n a
            power of 2). Both from :mod:`scipy.stats.qmc`, seeded.
        n : int
            Number of designs (lhs, sobol).
        seed : int
            Seed of the sampler.
        levels : int
            Values per range of the grid (ends included), at least 2.

        Returns
        -------
        ndarray, shape (m, len(names))
            Parameter values [mm, rad].

        Raises
        ------
        ValueError
            An unknown method, n < 1, a Sobol n that is not a power of 2,
            levels < 2.

        Examples
        --------
        >>> space = DesignSpace({"l1": Parameter("l1", ParameterKind.CHOICE, (60.0, 68.0))})
        >>> space.sample("grid", 0, seed=0)[:, 6].tolist()
        [60.0, 68.0]
        """
        if method not in SAMPLERS:
            raise ValueError(f"unknown sampling method {method!r}; expected one of {list(SAMPLERS)}")
        if method == "grid":
            if levels < 2:
                raise ValueError(f"a grid needs at least 2 levels per range, got {levels}")
            axes = [p.levels(levels) for p in self.parameters]
            return np.array(list(itertools.product(*axes)), dtype=float).reshape(-1, len(self.names))
        if n < 1:
            raise ValueError(f"a sweep needs at least one design, got {n}")
        if self.dimension == 0:
            return self.decode(np.zeros((n, 0)))
        rng = np.random.default_rng(seed)
        if method == "lhs":
            u = qmc.LatinHypercube(self.dimension, seed=rng).random(n)
        else:
            m = int(round(math.log2(n)))
            if 2**m != n:
                raise ValueError(
                    f"a Sobol sweep needs a power of 2 designs (its balance properties), got {n}"
                )
            u = qmc.Sobol(self.dimension, seed=rng).random_base2(m)
        return self.decode(u)


def paper_design() -> np.ndarray:
    """The paper's Table I as a design, shape (8,) [mm, rad]."""
    return TABLE_I.baseline_design()
