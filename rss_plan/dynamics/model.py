"""The rigid-body model of a rig: payload, cranks, rods and gravity, and torque limits in N·m or kg·cm."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..platform.geometry import N_LEGS

KGCM = 0.0980665
#: Standard gravity [m/s²].
STANDARD_GRAVITY = 9.80665
_MM = 1e-3
_EZ = np.array([0.0, 0.0, 1.0])
_EZ.setflags(write=False)


# ---------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------
def _array(values, shape, name: str, *, nonnegative: bool = False, positive: bool = False) -> np.ndarray:
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"expected {name} as numbers, got {values!r}") from exc
    if shape == (N_LEGS,) and arr.ndim == 0:
        arr = np.full(N_LEGS, float(arr))
    if arr.shape != shape:
        raise ValueError(
            f"expected {name} of shape {shape}"
            + (" or one number" if shape == (N_LEGS,) else "")
            + f", got {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if nonnegative and (arr < 0).any():
        raise ValueError(f"{name} must be >= 0, got {arr.tolist()}")
    if positive and (arr <= 0).any():
        raise ValueError(f"{name} must be > 0, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def _put(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)


# ---------------------------------------------------------------------------
# the model
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PayloadBody:
    """The moving platform together with its payload, as one rigid body.

    Parameters
    ----------
    mass : float
        [kg], >= 0.
    com : array_like, shape (3,)
        Centre of mass in the platform frame [mm] (O is the origin).
    inertia : array_like, shape (3, 3) or (3,)
        Inertia tensor about the centre of mass in platform axes [kg·m²];
        three numbers are its diagonal. Symmetric and positive semi-definite.

    Raises
    ------
    ValueError
        Negative mass, non-finite values, wrong shapes, or an inertia tensor
        that is not symmetric positive semi-definite or breaks the triangle
        inequality of principal moments.

    Examples
    --------
    >>> PayloadBody(1.5, [0, 0, 20], [0.004, 0.004, 0.007]).inertia.diagonal().tolist()
    [0.004, 0.004, 0.007]
    """

    mass: float = 0.0
    com: np.ndarray = field(default=(0.0, 0.0, 0.0))
    inertia: np.ndarray = field(default=(0.0, 0.0, 0.0))

    def __post_init__(self) -> None:
        _put(self, "mass", float(_array(self.mass, (), "payload mass", nonnegative=True)))
        _put(self, "com", _array(self.com, (3,), "payload com"))
        inertia = np.array(self.inertia, dtype=float)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        inertia = _array(inertia, (3, 3), "payload inertia")
        if not np.allclose(inertia, inertia.T, rtol=0, atol=1e-12 * max(1.0, np.abs(inertia).max())):
            raise ValueError(f"payload inertia must be symmetric, got {inertia.tolist()}")
        principal = np.linalg.eigvalsh(inertia)
        tol = 1e-12 * max(1.0, principal.max())
        if principal.min() < -tol or principal[0] + principal[1] < principal[2] - tol:
            raise ValueError(
                f"payload inertia is not that of a rigid body (principal moments {principal.tolist()} kg·m²)"
            )
        _put(self, "inertia", inertia)


@dataclass(frozen=True, eq=False)
class CrankBody:
    """The six cranks (with the drives' rotors), each turning about its drive axis.

    Every field is one number for all legs or six, one per leg.

    Parameters
    ----------
    mass : array_like, shape (6,) or scalar
        [kg], >= 0.
    com_distance : array_like, shape (6,) or scalar
        Distance of the centre of mass from the drive centre A_i along the
        crank toward C_i [mm].
    inertia : array_like, shape (6,) or scalar
        Moment of inertia about the shaft axis [kg·m²], the parallel-axis part
        included: at least ``mass * (com_distance / 1000)**2``.
    rotor_inertia : array_like, shape (6,) or scalar
        Inertia of the drive's rotor about its own axis [kg·m²] (default 0).
    gear_ratio : array_like, shape (6,) or scalar
        Rotor turns per crank turn (default 1); the rotor adds
        ``rotor_inertia * gear_ratio**2`` about the shaft.

    Raises
    ------
    ValueError
        Negative or non-finite values, a gear ratio that is not positive, or
        an inertia below the point-mass bound ``mass * com_distance²``.

    Examples
    --------
    >>> c = CrankBody(0.02, 34.0, 3.1e-5, rotor_inertia=1e-7, gear_ratio=200)
    >>> round(float(c.shaft_inertia[0]), 7)
    0.004031
    """

    mass: np.ndarray = field(default=0.0)
    com_distance: np.ndarray = field(default=0.0)
    inertia: np.ndarray = field(default=0.0)
    rotor_inertia: np.ndarray = field(default=0.0)
    gear_ratio: np.ndarray = field(default=1.0)

    def __post_init__(self) -> None:
        _put(self, "mass", _array(self.mass, (N_LEGS,), "crank mass", nonnegative=True))
        _put(self, "com_distance", _array(self.com_distance, (N_LEGS,), "crank com_distance"))
        _put(self, "inertia", _array(self.inertia, (N_LEGS,), "crank inertia", nonnegative=True))
        _put(
            self,
            "rotor_inertia",
            _array(self.rotor_inertia, (N_LEGS,), "crank rotor_inertia", nonnegative=True),
        )
        _put(self, "gear_ratio", _array(self.gear_ratio, (N_LEGS,), "crank gear_ratio", positive=True))
        bound = self.mass * (self.com_distance * _MM) ** 2
        low = self.inertia < bound * (1 - 1e-9)
        if low.any():
            i = int(np.argmax(low))
            raise ValueError(
                f"crank inertia of leg {i + 1} about its shaft ({self.inertia[i]:.6g} kg·m²) is below mass *"
                f" com_distance² = {bound[i]:.6g} kg·m²; give the inertia about the shaft, not about the"
                " centre of mass"
            )
        shaft = self.inertia + self.rotor_inertia * self.gear_ratio**2
        shaft.setflags(write=False)
        _put(self, "_shaft", shaft)

    @property
    def shaft_inertia(self) -> np.ndarray:
        """Inertia about each shaft with the rotor reflected, shape (6,) [kg·m²]."""
        return self._shaft


@dataclass(frozen=True, eq=False)
class RodBody:
    """The six rods, each a rigid axially symmetric body between C_i and B_i.

    Every field is one number for all legs or six.

    Parameters
    ----------
    mass : array_like, shape (6,) or scalar
        [kg], >= 0.
    com_fraction : array_like, shape (6,) or scalar
        Where the centre of mass lies on the rod, from 0 at the crank tip C_i
        to 1 at the platform joint B_i (default 0.5).
    inertia : array_like, shape (6,) or scalar, or None
        Moment of inertia about the centre of mass, across the rod [kg·m²]
        (a uniform slender rod: ``mass * l2**2 / 12``). None (default): that of
        the two point masses ``(1 - f) m`` at C_i and ``f m`` at B_i, i.e.
        ``f (1 - f) m l2²``; see :meth:`split`.

    Raises
    ------
    ValueError
        Negative or non-finite values, or ``com_fraction`` outside [0, 1].

    Examples
    --------
    >>> r = RodBody.split(0.004, 0.006)
    >>> float(r.mass[0]), float(r.com_fraction[0]), r.inertia is None
    (0.01, 0.6, True)
    """

    mass: np.ndarray = field(default=0.0)
    com_fraction: np.ndarray = field(default=0.5)
    inertia: np.ndarray | None = None

    def __post_init__(self) -> None:
        _put(self, "mass", _array(self.mass, (N_LEGS,), "rod mass", nonnegative=True))
        _put(self, "com_fraction", _array(self.com_fraction, (N_LEGS,), "rod com_fraction"))
        if ((self.com_fraction < 0) | (self.com_fraction > 1)).any():
            raise ValueError(f"rod com_fraction must lie within [0, 1], got {self.com_fraction.tolist()}")
        if self.inertia is not None:
            _put(self, "inertia", _array(self.inertia, (N_LEGS,), "rod inertia", nonnegative=True))

    @classmethod
    def split(cls, crank_end, platform_end) -> RodBody:
        """The point-mass rod: ``crank_end`` kg at C_i and ``platform_end`` kg at B_i.

        Parameters
        ----------
        crank_end, platform_end : array_like, shape (6,) or scalar
            Masses [kg], >= 0.

        Returns
        -------
        RodBody
            With ``inertia=None`` (the point masses' own). See the module
            docstring for what this neglects.

        Examples
        --------
        >>> float(RodBody.split(0.01, 0.01).com_fraction[0])
        0.5
        """
        m_c = _array(crank_end, (N_LEGS,), "rod crank_end mass", nonnegative=True)
        m_b = _array(platform_end, (N_LEGS,), "rod platform_end mass", nonnegative=True)
        total = m_c + m_b
        fraction = np.divide(m_b, total, out=np.full(N_LEGS, 0.5), where=total > 0)
        return cls(total, fraction, None)

    def transverse_inertia(self, rod_lengths) -> np.ndarray:
        """Inertia across each rod about its centre of mass, shape (6,) [kg·m²].

        Parameters
        ----------
        rod_lengths : array_like, shape (6,)
            l2 [mm] (``Platform.rod_lengths``), used when ``inertia`` is None.

        Examples
        --------
        >>> round(float(RodBody.split(0.01, 0.01).transverse_inertia(np.full(6, 168.0))[0]), 9)
        0.00014112
        """
        if self.inertia is not None:
            return np.asarray(self.inertia)
        f = self.com_fraction
        return f * (1 - f) * self.mass * (np.asarray(rod_lengths, dtype=float) * _MM) ** 2


@dataclass(frozen=True, eq=False)
class DynamicsModel:
    """Masses and inertias of a rig, and gravity.

    Parameters
    ----------
    payload : PayloadBody
        The platform with its payload.
    cranks : CrankBody
        Default: massless.
    rods : RodBody
        Default: massless.
    gravity : array_like, shape (3,)
        In the base frame [m/s²]; default (0, 0, -9.80665).

    Raises
    ------
    TypeError
        A body of the wrong type.
    ValueError
        A non-finite gravity vector.

    Examples
    --------
    >>> m = DynamicsModel(PayloadBody(1.0, [0, 0, 30]))
    >>> m.gravity.tolist()
    [0.0, 0.0, -9.80665]
    """

    payload: PayloadBody = field(default_factory=PayloadBody)
    cranks: CrankBody = field(default_factory=CrankBody)
    rods: RodBody = field(default_factory=RodBody)
    gravity: np.ndarray = field(default=(0.0, 0.0, -STANDARD_GRAVITY))

    def __post_init__(self) -> None:
        for name, kind in (("payload", PayloadBody), ("cranks", CrankBody), ("rods", RodBody)):
            if not isinstance(getattr(self, name), kind):
                raise TypeError(
                    f"expected {name} as a {kind.__name__}, got {type(getattr(self, name)).__name__}"
                )
        _put(self, "gravity", _array(self.gravity, (3,), "gravity"))


def torque_limits(value=None, *, kgcm=None) -> np.ndarray:
    """Per-drive torque limits in N·m, from N·m or from a servo rating in kg·cm.

    Parameters
    ----------
    value : array_like, shape (6,) or scalar, optional
        Limits [N·m].
    kgcm : array_like, shape (6,) or scalar, optional
        Limits [kg·cm] (1 kg·cm = 0.0980665 N·m); give exactly one of the two.

    Returns
    -------
    ndarray, shape (6,)
        Positive limits [N·m], read-only.

    Raises
    ------
    ValueError
        Neither or both given, or a limit that is not a positive finite number.

    Examples
    --------
    >>> torque_limits(kgcm=20).round(6).tolist()[:2]
    [1.96133, 1.96133]
    """
    if (value is None) == (kgcm is None):
        raise ValueError("give the torque limit either in N·m or in kg·cm (kgcm=...), exactly one of them")
    if value is None:
        limits = _array(kgcm, (N_LEGS,), "torque limit [kg·cm]", positive=True) * KGCM
        limits.setflags(write=False)
        return limits
    return _array(value, (N_LEGS,), "torque limit [N·m]", positive=True)


def no_load_speeds(value) -> np.ndarray:
    """Per-drive no-load speeds [rad/s] of the speed-torque line, one or six positive finite numbers.

    Parameters
    ----------
    value : array_like, shape (6,) or scalar
        The speed at which each drive's torque falls to zero [rad/s].

    Returns
    -------
    ndarray, shape (6,)
        Read-only.

    Raises
    ------
    ValueError
        A value that is not a positive finite number, or a wrong length.

    Examples
    --------
    >>> no_load_speeds(6.0).tolist()[:2]
    [6.0, 6.0]
    """
    return _array(value, (N_LEGS,), "no-load speed [rad/s]", positive=True)


def torque_capacity(limit, no_load_speed, omega) -> np.ndarray:
    """The torque each drive can give at its speed: ``limit * max(0, 1 - |omega| / no_load_speed)`` [N·m].

    The speed-torque line of a DC drive: the stall torque ``limit`` at rest,
    falling linearly to zero at the no-load speed. Without a no-load speed
    (None) the capacity is the flat ``limit`` at every speed.

    Parameters
    ----------
    limit : array_like, shape (6,)
        Stall torques [N·m] (:func:`torque_limits`).
    no_load_speed : array_like, shape (6,), or None
        No-load speeds [rad/s] (:func:`no_load_speeds`).
    omega : array_like, shape (..., 6)
        Drive rates [rad/s].

    Returns
    -------
    ndarray, shape (..., 6)
        [N·m], >= 0.

    Examples
    --------
    >>> torque_capacity(np.full(6, 0.4), np.full(6, 8.0), [[2.0] * 6]).round(6).tolist()[0][:2]
    [0.3, 0.3]
    """
    limit = np.asarray(limit, dtype=float)
    omega = np.asarray(omega, dtype=float)
    if no_load_speed is None:
        return np.broadcast_to(limit, omega.shape).copy()
    return limit * np.maximum(0.0, 1.0 - np.abs(omega) / np.asarray(no_load_speed, dtype=float))
