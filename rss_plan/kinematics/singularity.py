"""The singularity guard: smallest platform and crank-rod margins a planned motion may reach.

Two margins measure how near a pose is to a singularity (``problems/README.md``,
``[limits]``):

- the **platform margin**, the Hadamard ratio ``|det W| / prod_i |W_i|`` of the
  rod wrench matrix W (rows: unit rod direction and its moment about O divided
  by the mean platform radius), in [0, 1] and zero at a platform (parallel)
  singularity, where the platform gains a motion the locked drives cannot
  stop. It is the margin the streamer's guard checks
  (:func:`rss_plan.planning.streaming.check_configurations`), one compiled
  function (:func:`rss_plan._kernels.singular.wrench_ratio`);
- the **crank-rod margin** ``min(psi, pi - psi)`` of every leg [rad]
  (:func:`rss_plan.kinematics.core.crank_rod_margin`), zero where crank and rod are
  aligned and the drive loses control of its leg.

:class:`SingularityGuard` holds the smallest values allowed; its defaults are
on, and ``0`` turns either off. :func:`rss_plan.analysis.feasibility.check_path`,
:func:`rss_plan.planning.timing.optimal.plan_trajectory`, the streamer and
:func:`zone_guard` (the part of an operating area zone the guard keeps) apply it.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from .._kernels import in_threads, kernel_input
from .._kernels import singular as _ks
from .._validation import count, finite_number
from ..platform.geometry import N_LEGS, Platform
from .core import (
    _characteristic_length,
    ik,
)  # mean |B~_i|: the length W's moments are divided by (as the streamer)
from .poses import pose_batch

__all__ = [
    "SingularityGuard",
    "platform_margin",
    "ZoneGuard",
    "zone_guard",
    "auto_stride",
    "GUARD_POINTS",
    "PLATFORM_MARGIN_DEFAULT",
    "CRANK_ROD_DEFAULT",
    "GUARD_OFF",
]

#: Default smallest platform margin (Hadamard ratio); see problems/README.md for why.
PLATFORM_MARGIN_DEFAULT = 1e-5
#: Default smallest crank-rod margin [rad] (0.1 deg).
CRANK_ROD_DEFAULT = math.radians(0.1)
#: Feasible points :func:`auto_stride` aims to evaluate (about a second).
GUARD_POINTS = 500_000


@dataclass(frozen=True)
class SingularityGuard:
    """The smallest singularity margins a planned motion may reach (``[limits]``).

    Attributes
    ----------
    min_platform_margin : float
        Smallest platform margin (Hadamard ratio, in [0, 1)); 0 turns it off
        (file key ``min_platform_margin``).
    min_crank_rod_margin : float
        Smallest crank-rod margin of every leg [rad], in [0, pi/2); 0 turns
        it off (file key ``min_crank_rod_deg``, in degrees). Its old name
        ``min_crank_rod`` still reads, with a :class:`DeprecationWarning`.

    Raises
    ------
    ValueError
        A margin that is not finite or outside its range.

    Examples
    --------
    >>> g = SingularityGuard()
    >>> g.min_platform_margin, round(math.degrees(g.min_crank_rod_margin), 6), g.active
    (1e-05, 0.1, True)
    >>> SingularityGuard(0.0, 0.0).active
    False
    """

    min_platform_margin: float = PLATFORM_MARGIN_DEFAULT
    min_crank_rod_margin: float = CRANK_ROD_DEFAULT

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "min_platform_margin",
            finite_number(self.min_platform_margin, "min_platform_margin", lo=0.0, hi=1.0 - 1e-12),
        )
        object.__setattr__(
            self,
            "min_crank_rod_margin",
            finite_number(
                self.min_crank_rod_margin, "min_crank_rod_margin [rad]", lo=0.0, hi=math.pi / 2 - 1e-9
            ),
        )

    @property
    def min_crank_rod(self) -> float:
        """Deprecated name of :attr:`min_crank_rod_margin`."""
        warnings.warn(
            "SingularityGuard.min_crank_rod is deprecated; use min_crank_rod_margin",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.min_crank_rod_margin

    @property
    def active(self) -> bool:
        """Either margin is checked."""
        return self.min_platform_margin > 0 or self.min_crank_rod_margin > 0

    def describe(self) -> str:
        """One line for people."""
        plat = (
            f"platform margin >= {self.min_platform_margin:.3g}"
            if self.min_platform_margin > 0
            else "platform margin off"
        )
        crank = (
            f"crank-rod margin >= {math.degrees(self.min_crank_rod_margin):.3g} deg"
            if self.min_crank_rod_margin > 0
            else "crank-rod margin off"
        )
        return f"singularity guard: {plat}, {crank}"


#: The guard turned off.
GUARD_OFF = SingularityGuard(0.0, 0.0)


def platform_margin(platform: Platform, positions, orientation=None, theta=None) -> np.ndarray:
    """The platform singularity margin (Hadamard ratio of the rod wrench matrix) of a pose batch.

    Parameters
    ----------
    platform : Platform
    positions, orientation
        A pose batch, as for :func:`rss_plan.ik`.
    theta : array_like, shape (..., 6), optional
        The poses' drive angles [rad]; default those of :func:`rss_plan.ik`
        (on the platform's branches).

    Returns
    -------
    ndarray, shape (...)
        In [0, 1]; NaN where a leg does not close (or theta is not finite).

    Raises
    ------
    ValueError
        Shapes that do not fit.

    Examples
    --------
    >>> from rss_plan import ik
    >>> p = Platform.paper()
    >>> m = platform_margin(p, [[0, 0, 250.0], [0, 0, 400.0]])
    >>> bool(0 < m[0] < 1), bool(np.isnan(m[1]))
    (True, True)
    """
    batch = pose_batch(positions, orientation)
    n = batch.positions.shape[0]
    if theta is None:
        theta = ik(platform, positions, orientation).theta
    theta = np.asarray(theta, dtype=float)
    if theta.shape[-1:] != (N_LEGS,):
        raise ValueError(f"expected drive angles of shape (..., 6), got {theta.shape}")
    # a writable copy: the one-pose margin, shared with zone_margins, then sees one array type in both
    theta = np.array(np.broadcast_to(theta, (*batch.shape, N_LEGS)).reshape(n, N_LEGS))
    out = np.empty(n)
    pos, kind, o, length = (
        kernel_input(batch.positions),
        batch.kind,
        kernel_input(batch.orientation),
        _characteristic_length(platform),
    )

    def rows(a, b):
        _ks.pose_margins(pos[a:b], kind, o[a:b], platform.legs, theta[a:b], length, out[a:b])

    in_threads(rows, n, 256)
    return out.reshape(batch.shape)


@dataclass(frozen=True, eq=False)
class ZoneGuard:
    """The part of an operating area zone the singularity guard keeps (:func:`zone_guard`).

    Attributes
    ----------
    guard : SingularityGuard
    feasible : int
        Feasible points of the zone (its ``count``, unchanged by the guard).
    stride : int
        The margins were evaluated at every ``stride``-th x and y of the grid
        (every height); 1 is every feasible point.
    evaluated : int
        Feasible points evaluated (all of them for stride 1).
    below_crank_rod, below_platform, below_either : int
        Evaluated points below the crank-rod guard, below the platform guard,
        and below either.
    smallest_crank_rod : float
        Smallest crank-rod margin over the evaluated points [rad] (inf for none).
    smallest_platform : float
        Smallest platform margin over the evaluated points (inf for none).
    seconds : float
        Wall time [s].
    """

    guard: SingularityGuard
    feasible: int
    stride: int
    evaluated: int
    below_crank_rod: int
    below_platform: int
    below_either: int
    smallest_crank_rod: float
    smallest_platform: float
    seconds: float

    @property
    def exact(self) -> bool:
        """Every feasible point was evaluated (stride 1)."""
        return self.stride == 1

    @property
    def guarded_fraction(self) -> float:
        """Share of the feasible points within the guard (of the evaluated ones; 0 for an empty zone)."""
        return 1.0 - self.below_either / self.evaluated if self.evaluated else 0.0

    @property
    def guarded(self) -> int:
        """Feasible points within the guard: counted at stride 1, else ``feasible * guarded_fraction``
        rounded."""
        if self.exact:
            return self.feasible - self.below_either
        return round(self.feasible * self.guarded_fraction)

    def summary(self) -> dict:
        """Plain numbers for JSON."""
        return {
            "guarded_points": self.guarded,
            "guarded_fraction_of_feasible": self.guarded_fraction,
            "guard_exact": self.exact,
            "guard_stride": self.stride,
            "guard_evaluated_points": self.evaluated,
            "below_guard_points": self.below_either,
            "below_crank_rod_points": self.below_crank_rod,
            "below_platform_points": self.below_platform,
            "min_platform_margin": self.guard.min_platform_margin,
            "min_crank_rod_deg": math.degrees(self.guard.min_crank_rod_margin),
            "smallest_platform_margin": self.smallest_platform,
            "smallest_crank_rod_deg": math.degrees(self.smallest_crank_rod),
            "guard_seconds": self.seconds,
        }

    def describe(self) -> str:
        """One line for people."""
        where = (
            ""
            if self.exact
            else (
                f" (estimated at a stride of {self.stride} in x and y: "
                f"{self.evaluated:,} feasible points evaluated)"
            )
        )
        return (
            f"within the singularity guard: {self.guarded:,} points, {100 * self.guarded_fraction:.3f} % of"
            f" the feasible{where}; below it {self.below_either:,} evaluated (crank-rod"
            f" {self.below_crank_rod:,}, platform {self.below_platform:,}); smallest platform margin"
            f" {self.smallest_platform:.3g}, crank-rod margin {math.degrees(self.smallest_crank_rod):.3g} deg"
        )


def auto_stride(feasible: int, budget: int = GUARD_POINTS) -> int:
    """Smallest x-y stride that evaluates at most about ``budget`` of ``feasible`` points.

    Examples
    --------
    >>> auto_stride(11_115_277), auto_stride(5_000)
    (5, 1)
    """
    return max(1, math.ceil(math.sqrt(feasible / budget)))


def zone_guard(
    platform: Platform, zone, guard: SingularityGuard | None = None, *, stride: int = 1
) -> ZoneGuard:
    """Count the feasible points of an operating area zone that the singularity guard keeps.

    The feasible points of ``zone.mask`` (at every ``stride``-th x and y) are
    evaluated, compiled and in parallel over x-slices: their crank-rod
    margins and their platform margin. On the paper's 0.5 mm grid (11.1 M
    feasible points) stride 1 takes about 20 times as long as the zone
    itself (``benchmarks/bench_guard.py``); :func:`auto_stride` picks a stride
    for a budget of points.

    Parameters
    ----------
    platform : Platform
        The platform the zone was computed for.
    zone : ZoneResult
        From :func:`rss_plan.analysis.workspace.operating_zone`.
    guard : SingularityGuard, optional
        Default :class:`SingularityGuard` ().
    stride : int
        Evaluate every ``stride``-th x and y (1: every feasible point, an exact count).

    Returns
    -------
    ZoneGuard

    Raises
    ------
    ValueError
        A stride that is not a positive integer.

    Examples
    --------
    >>> from rss_plan.analysis.workspace import operating_zone
    >>> zone = operating_zone(Platform.paper(), x=(-10, 10), y=(-10, 10), z=(240, 260), step=5.0)
    >>> g = zone_guard(Platform.paper(), zone)
    >>> g.feasible, g.guarded, g.exact
    (125, 125, True)
    """
    guard = SingularityGuard() if guard is None else guard
    stride = count(stride, "stride", lo=1, hi=10**6)
    t0 = time.perf_counter()
    nx = zone.mask.shape[0]
    rows = -(-nx // stride)
    below = np.zeros((rows, 4), dtype=np.int64)
    smallest = np.full((rows, 2), np.inf)
    m = np.array(zone.rotation, dtype=float).reshape(9)  # writable, as pose_margins' own rotation
    xs, ys, zs, mask = (kernel_input(a) for a in (zone.x, zone.y, zone.z, zone.mask))
    length, cos_crank = _characteristic_length(platform), math.cos(guard.min_crank_rod_margin)

    def slices(a, b):  # rows a..b of `below`: the x-slices a * stride, (a + 1) * stride, ...
        _ks.zone_margins(
            xs[a * stride :],
            ys,
            zs,
            m,
            platform.legs,
            mask[a * stride :],
            stride,
            length,
            cos_crank,
            guard.min_platform_margin,
            below[a:b],
            smallest[a:b],
        )

    in_threads(slices, rows, 1)
    n = below.sum(axis=0)
    return ZoneGuard(
        guard,
        int(zone.count),
        stride,
        int(n[0]),
        int(n[1]),
        int(n[2]),
        int(n[3]),
        float(smallest[:, 0].min()),
        float(smallest[:, 1].min()),
        time.perf_counter() - t0,
    )
