"""The rounds of a repair with the path between samples: the NLP's intermediate samples, their bounds,
tightening, and names.

Used by :func:`rss_plan.planning.repair.repair_poses` (:mod:`.solve`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ...analysis.feasibility import Condition
from ...platform.geometry import N_LEGS, Platform
from .between import between_s, orientation_offsets, spline_moments
from .start import branch_guess, feasible_start

__all__ = [
    "Between",
    "touched_intervals",
    "constraint_bounds",
    "tighten",
    "active_drive_bounds",
    "DriveBounds",
    "binding_constraints",
]

#: Kept inside every bound so the IK of the solution is inside too, not on it by a rounding error.
_SAFETY_RAD = 1e-7
#: Smallest rho sin(psi) of a solution when no singularity margin is asked [mm]:
#: its closure margin rho - |k| is then at least about 1e-6 mm.
_LEVER_MIN_MM = 0.02
#: What a round adds next to a stretch left between the NLP's samples, in units of the stretch's worst amount.
_RAISE = 2.0
# : Intervals on each side of a violated one that get intermediate samples too (the repair moves its
# neighbours).
_GROW = 3
#: Smallest step of a raised drive margin [rad] (doubled each round).
_MARGIN_STEP_RAD = 2e-6
#: A typical rho (distance of a platform joint from its drive in the crank plane) [mm], for margin steps.
_RHO_MM = 200.0


def touched_intervals(violations, m: int, grow: int = _GROW) -> tuple[int, ...]:
    """The waypoint intervals [i, i + 1] that the stretches touch, ``grow`` intervals on each side, and the
    gaps
    of at most ``2 grow + 1`` intervals between them."""
    out = set()
    for v in violations:
        a = int(math.floor(v.s_start + 1e-12))
        b = max(int(math.ceil(v.s_end - 1e-12)) - 1, a)
        out.update(range(max(a - grow, 0), min(b + grow, m - 2) + 1))
    chosen = sorted(out)
    for a, b in zip(
        chosen[:-1], chosen[1:]
    ):  # close short gaps: the path between two repaired stretches moves too
        if 1 < b - a <= 2 * grow + 1:
            out.update(range(a + 1, b))
    return tuple(sorted(out))


class Between:
    """The intermediate samples of the NLP: their task poses, start values, orientation linearisation and
    names."""

    def __init__(self, layout, pose0: np.ndarray, s: np.ndarray):
        self.layout, self.s = layout, s
        self.s_between = between_s(layout.waypoints, layout.q, layout.intervals)
        self.task = self.spline_poses(pose0) if layout.between else np.zeros((0, 6))
        self.slot = {i: k for k, i in enumerate(layout.intervals)}

    def spline_poses(self, pose: np.ndarray) -> np.ndarray:
        """Poses (n, 6) of the waypoint path through ``pose`` (m, 6) at the intermediate samples."""
        from ...paths import WaypointPath

        return np.concatenate(WaypointPath(pose[:, :3], pose[:, 3:]).poses(self.s_between), axis=1)

    def guess(self, platform: Platform, pose: np.ndarray, waypoint_x: np.ndarray | None = None) -> np.ndarray:
        """A start for every variable: the waypoints ``pose`` (m, 6) (or their variables ``waypoint_x``), the
        path through
        them with its intermediate poses moved into the feasible set, its moments."""
        lay = self.layout
        if waypoint_x is None:
            waypoint_x = np.concatenate(
                [pose[:, lay.idx], branch_guess(platform, pose[:, :3], pose[:, 3:])], axis=1
            ).ravel()
        parts = [waypoint_x]
        if lay.between:
            try:
                inner = self.spline_poses(pose)
            except ValueError:  # the start's waypoints coincide: the task's path instead
                inner = self.task
            free = np.zeros(len(inner), dtype=bool)
            inner = feasible_start(
                platform, inner, list(lay.between_idx), free, 2 * _SAFETY_RAD, 2.0 * _LEVER_MIN_MM / 150.0
            )
            parts.append(
                np.concatenate(
                    [inner[:, lay.between_idx], branch_guess(platform, inner[:, :3], inner[:, 3:])], axis=1
                ).ravel()
            )
            parts.append(spline_moments(pose[:, lay.position]).T.ravel())
        return np.concatenate(parts)

    def orientation_rhs(self, pose: np.ndarray) -> np.ndarray:
        """Right sides (3n,) of the linearised orientation rows about the waypoints ``pose`` (m, 6)."""
        lay = self.layout
        if not lay.orientation_rows:
            return np.zeros(0)
        try:
            spline = self.spline_poses(pose)[:, 3:]
        except ValueError:
            spline = self.task[:, 3:]
        offsets = orientation_offsets(pose[:, 3:], spline, lay.q, lay.intervals)
        fixed = [c - 3 for c in range(3, 6) if c not in lay.orientation]
        offsets[:, fixed] += (spline - offsets)[:, fixed]  # a fixed coordinate's row has no waypoint terms
        return offsets.ravel()

    def grid(self, k: int) -> int | None:
        """Sample index (waypoints, then intermediates) of point k of the grid of s = k / (q + 1); None where
        the NLP has none."""
        q = self.layout.q
        i, j = divmod(k, q + 1)
        if j == 0:
            return i
        return self.layout.waypoints + self.slot[i] * q + j - 1 if i in self.slot else None

    def label(self, k: int) -> str:
        """A sample for people: a waypoint's index and s, or an intermediate's interval and s."""
        m, q = self.layout.waypoints, self.layout.q
        if k < m:
            return f"sample {k} (s={self.s[k]:.6g})"
        slot, j = divmod(k - m, q)
        i = self.layout.intervals[slot]
        t = (j + 1) / (q + 1)
        return f"between samples {i} and {i + 1} (s={self.s[i] + t * (self.s[i + 1] - self.s[i]):.6g})"

    def neighbours(self, k: int) -> tuple[int, ...]:
        """The waypoints whose pose decides sample k most: itself, or the ends of its interval."""
        m = self.layout.waypoints
        if k < m:
            return (k,)
        i = self.layout.intervals[(k - m) // self.layout.q]
        return (i, i + 1)


def constraint_bounds(m, n, lever, bounded, max_dev, total, rhs):
    """lbg, ubg: closures = 0, branch values >= lever, deviation <= max_dev^2, linear rows = 0 (orientation:
    rhs)."""
    zeros = np.zeros((m + n, N_LEGS))
    lbw, ubw = [zeros[:m], lever[:m]], [zeros[:m], np.full((m, N_LEGS), np.inf)]
    if bounded:
        lbw.append(np.full((m, 1), -np.inf))
        ubw.append(np.full((m, 1), max_dev**2))
    lbi, ubi = (
        np.concatenate([zeros[m:], lever[m:]], axis=1),
        np.concatenate([zeros[m:], np.full((n, N_LEGS), np.inf)], axis=1),
    )
    head_l = np.concatenate([np.concatenate(lbw, axis=1).ravel(), lbi.ravel()])
    head_u = np.concatenate([np.concatenate(ubw, axis=1).ravel(), ubi.ravel()])
    linear = np.zeros(total - len(head_l))
    if rhs.size:
        linear[-rhs.size :] = rhs
    return np.concatenate([head_l, linear]), np.concatenate([head_u, linear])


def tighten(violations, rounds, between: Between, extra, lever, branch, singular) -> None:
    """Tighten the samples next to each violated stretch left between the NLP's samples.

    The NLP's samples bracketing a stretch get its worst amount (times
    :data:`_RAISE`, at least a floor that doubles each round) as extra
    margin: the drive range, the crank-rod angle, or the closure margin
    ``rho - |k|``, which is about ``L^2 / (2 rho)`` for the branch value
    ``L = rho sin(psi)`` (``sin(psi)`` with a singularity margin), so ``L``
    is raised to ``sqrt(L^2 + 2 rho dw)`` from its value at the solution.
    """
    q1 = between.layout.q + 1
    last = (between.layout.waypoints - 1) * q1
    grow = 2.0 ** (rounds - 1)
    for v in violations:
        leg = v.leg - 1
        lo_k = min(max(int(math.floor(v.s_start * q1 + 1e-9)), 0), last)
        hi_k = min(max(int(math.ceil(v.s_end * q1 - 1e-9)), lo_k), last)
        ks = np.array([k for k in (between.grid(k) for k in range(lo_k, hi_k + 1)) if k is not None])
        if v.condition is Condition.CLOSURE:
            dw = max(_RAISE * v.worst, 1e-6 * grow)  # [mm]
            now = np.maximum(branch[ks, leg], lever[ks, leg])
            lever[ks, leg] = np.sqrt(now**2 + (2.0 * dw / _RHO_MM if singular else 2.0 * dw * _RHO_MM))
        else:
            amount = max(_RAISE * v.worst, _MARGIN_STEP_RAD * grow)
            if v.condition is Condition.SINGULARITY:
                lever[ks, leg] = np.maximum(branch[ks, leg], lever[ks, leg]) + amount
            else:
                extra[ks, leg] += amount


def active_drive_bounds(theta, lbt, ubt, s, tol=1e-6) -> tuple[str, ...]:
    """Drive bounds that are active at the waypoints of a solution."""
    out = []
    for k, leg in zip(*np.nonzero(theta - lbt < tol)):
        out.append(f"sample {k} (s={s[k]:.6g}) leg {leg + 1}: lower drive limit")
    for k, leg in zip(*np.nonzero(ubt - theta < tol)):
        out.append(f"sample {k} (s={s[k]:.6g}) leg {leg + 1}: upper drive limit")
    return tuple(out)


class DriveBounds(NamedTuple):
    """The drive angles of every sample of an NLP iterate and their bounds, each (m + n, 6) [rad]."""

    theta: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def binding_constraints(
    g_legs, dev2, drives: DriveBounds, lever, pinned, spec, between: Between
) -> tuple[str, ...]:
    """The most violated constraints at IPOPT's last iterate, worst first, with the bounds active there.

    Over every sample of the NLP (waypoints and intermediates); an
    intermediate sample lists what is active at the waypoints of its interval.
    """
    theta, lbt, ubt = drives
    m = len(pinned)
    close = np.abs(g_legs[:, :N_LEGS])
    branch = lever - g_legs[:, N_LEGS:]
    dev = dev2 - spec.max_deviation_mm**2 if dev2 is not None else np.zeros(m)
    items = []
    unit = "" if spec.singularity_margin > 0 else " mm"
    for k, leg in zip(*np.nonzero(close > 1e-6)):
        items.append((close[k, leg], k, f"closure of leg {leg + 1} violated by {close[k, leg]:.3g} mm"))
    for k, leg in zip(*np.nonzero(branch > 1e-6)):
        items.append(
            (
                branch[k, leg],
                k,
                f"branch / crank-rod margin of leg {leg + 1} violated by {branch[k, leg]:.3g}{unit}",
            )
        )
    for k in np.flatnonzero(dev > 1e-6):
        over = math.sqrt(dev2[k]) - spec.max_deviation_mm
        items.append((over, k, f"deviation bound exceeded by {over:.3g} mm"))
    items.sort(key=lambda t: -t[0])
    out = []
    for _, k, what in items[:10]:
        active = []
        ends = between.neighbours(k)
        if pinned[list(ends)].any():
            active.append("fixed endpoint")
        if dev2 is not None and any(dev2[j] >= spec.max_deviation_mm**2 * (1 - 1e-6) for j in ends):
            active.append(f"max_deviation_mm = {spec.max_deviation_mm:g}")
        limit = np.flatnonzero((theta[k] - lbt[k] < 1e-6) | (ubt[k] - theta[k] < 1e-6)) + 1
        if limit.size:
            active.append(f"drive limit of legs {limit.tolist()}")
        tail = f" with {', '.join(active)} active" if active else ""
        out.append(f"{between.label(k)}: {what}{tail}")
    return tuple(out)
