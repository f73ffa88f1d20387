"""The ``[limits]``, ``[output]`` and ``[workspace]`` tables: drive limits, sample rate, zone grid.

Three small sections that each become one value object; degrees
(``theta_deg``, ``orientation_deg``) are converted here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._validation import readonly
from ..errors import GeometryError
from ..geometry import N_LEGS, MotionLimits
from .tables import TableReader

__all__ = ["OutputSpec", "WorkspaceSpec", "LimitsSection", "read_limits", "read_output", "read_workspace"]


@dataclass(frozen=True, eq=False)
class OutputSpec:
    """``[output]``: sample rate of trajectory files and the streaming control rate.

    Attributes
    ----------
    rate_hz : float
        Samples per second [Hz].
    """

    rate_hz: float = 1000.0


@dataclass(frozen=True, eq=False)
class WorkspaceSpec:
    """``[workspace]``: the grid of the operating area zone.

    Attributes
    ----------
    x, y, z : tuple of float
        Ranges [mm], ends included.
    step : float
        Grid step [mm].
    orientation : ndarray, shape (3,)
        Fixed roll, pitch, yaw [rad].
    """

    x: tuple[float, float] = (-130.0, 130.0)
    y: tuple[float, float] = (-130.0, 130.0)
    z: tuple[float, float] = (210.0, 290.0)
    step: float = 0.5
    orientation: np.ndarray = field(default_factory=lambda: readonly(np.zeros(3)))


@dataclass(frozen=True, eq=False)
class LimitsSection:
    """``[limits]``: the motion limits and, when the file gives one, the drive range.

    Attributes
    ----------
    motion : MotionLimits
        Drive speed, acceleration and jerk.
    theta_range : ndarray, shape (2,), or None
        Lower and upper drive angle [rad] (``theta`` or ``theta_deg``), for every drive.
    """

    motion: MotionLimits
    theta_range: np.ndarray | None


def read_limits(t: TableReader) -> LimitsSection:
    """Read the ``[limits]`` table.

    Parameters
    ----------
    t : TableReader
        The table, named ``limits``.

    Returns
    -------
    LimitsSection

    Raises
    ------
    ProblemFileError
        Naming the file, the section and the key.

    Examples
    --------
    >>> float(read_limits(TableReader({"velocity": 3.0}, "limits", "p.toml")).motion.velocity[0])
    3.0
    """
    theta_range = None
    if t.has("theta") and t.has("theta_deg"):
        raise t.error("theta", "give theta or theta_deg, not both")
    if t.has("theta") or t.has("theta_deg"):
        key, unit, scale = ("theta_deg", "deg", math.pi / 180.0) if t.has("theta_deg") else ("theta", "rad", 1.0)
        lo, hi = t.interval(key)
        if lo * scale < -math.pi - 1e-12 or hi * scale > math.pi + 1e-12:
            raise t.error(key, f"must lie within [{-math.pi / scale:.6g}, {math.pi / scale:.6g}] {unit}, got {[lo, hi]}")
        theta_range = readonly([lo * scale, hi * scale])
    velocity = t.numbers("velocity", (1, N_LEGS), [2.0])
    acceleration = t.numbers("acceleration", (1, N_LEGS), [20.0])
    jerk = t.numbers("jerk", (1, N_LEGS), [400.0])
    t.raw("theta")
    t.raw("theta_deg")
    t.finish()
    try:
        return LimitsSection(MotionLimits(velocity, acceleration, jerk), theta_range)
    except GeometryError as exc:
        raise t.section_error(str(exc)) from None


def read_output(t: TableReader) -> OutputSpec:
    """Read the ``[output]`` table.

    Examples
    --------
    >>> read_output(TableReader({"rate_hz": 500}, "output", "p.toml")).rate_hz
    500.0
    """
    spec = OutputSpec(rate_hz=t.number("rate_hz", 1000.0, positive=True))
    t.finish()
    return spec


def read_workspace(t: TableReader) -> WorkspaceSpec:
    """Read the ``[workspace]`` table.

    Examples
    --------
    >>> read_workspace(TableReader({"step": 2.0}, "workspace", "p.toml")).step
    2.0
    """
    spec = WorkspaceSpec(
        x=t.interval("x", [-130.0, 130.0]),
        y=t.interval("y", [-130.0, 130.0]),
        z=t.interval("z", [210.0, 290.0]),
        step=t.number("step", 0.5, positive=True),
        orientation=readonly(t.angles("orientation", 3, [0.0, 0.0, 0.0])),
    )
    t.finish()
    return spec
