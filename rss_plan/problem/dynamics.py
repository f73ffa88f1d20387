"""The ``[dynamics]`` table and the torque keys of ``[limits]`` in a problem file.

Units are those of ``CONVENTIONS.md`` ("Dynamics"): kg, mm, kg·m², N·m
(``torque_kgcm`` in kg·cm), m/s². The schema, all keys optional::

    [limits]
    torque = 0.8                 # N·m, one or six; or torque_kgcm = 8.0

    [dynamics]
    gravity = [0, 0, -9.80665]   # m/s², base frame

    [dynamics.payload]           # the platform with its payload
    mass = 1.5                   # kg
    com = [0, 0, 30]             # mm, platform frame
    inertia = [0.006, 0.006, 0.01]   # kg·m² about the com: 3 (diagonal) or 6 (xx, yy, zz, xy, xz, yz)

    [dynamics.crank]             # one number or six, per leg
    mass = 0.03                  # kg
    com_distance = 30.0          # mm from the drive centre along the crank
    inertia = 4e-5               # kg·m² about the shaft
    rotor_inertia = 0.0          # kg·m²
    gear_ratio = 1.0

    [dynamics.rod]               # mass, com_fraction, inertia; or the point masses:
    mass = 0.012                 # kg
    com_fraction = 0.5           # 0 at the crank tip, 1 at the platform joint
    inertia = 3e-5               # kg·m² across the rod about its com
    # crank_end_mass = 0.006     # kg at C_i  } instead of the three above
    # platform_end_mass = 0.006  # kg at B_i  }

Every unknown key raises :class:`ProblemFileError` naming the key and the file.
"""

from __future__ import annotations

import numpy as np

from ..dynamics import KGCM, STANDARD_GRAVITY, CrankBody, DynamicsModel, PayloadBody, RodBody
from ..errors import ProblemFileError
from ..platform.geometry import N_LEGS
from .tables import TableReader

__all__ = ["dynamics_from_table", "torque_limit_from_limits", "no_load_speed_from_limits"]

_PARTS = ("payload", "crank", "rod")

#: Documented ranges of the numbers (``problems/README.md``, "Number ranges").
MASS_KG = (0.0, 1.0e3)
LENGTH_MM = 1.0e5  # |com|, |com_distance|
INERTIA_KGM2 = 1.0e4  # moments (and |products|) of inertia
GEAR_RATIO = (1.0e-3, 1.0e6)
GRAVITY_M_S2 = 1.0e3  # |each component|
TORQUE_NM = (1.0e-9, 1.0e6)
TORQUE_KGCM = (1.0e-8, 1.0e7)
NO_LOAD_SPEED = (1.0e-6, 1.0e4)  # rad/s
_MASS = {"lo": MASS_KG[0], "hi": MASS_KG[1], "unit": " kg"}
_INERTIA = {"lo": 0.0, "hi": INERTIA_KGM2, "unit": " kg·m²"}
_LENGTH = {"lo": -LENGTH_MM, "hi": LENGTH_MM, "unit": " mm"}


def _body(reader: TableReader, build):
    try:
        return build()
    except ValueError as exc:
        raise ProblemFileError(f"{reader.source}: [{reader.name}] {exc}") from None


def _payload(t: TableReader) -> PayloadBody:
    mass = t.number("mass", 0.0, nonnegative=True, **_MASS)
    com = t.numbers("com", 3, [0.0, 0.0, 0.0], **_LENGTH)
    inertia = t.numbers("inertia", (3, 6), [0.0, 0.0, 0.0], lo=-INERTIA_KGM2, hi=INERTIA_KGM2, unit=" kg·m²")
    if (inertia[:3] < 0).any():
        raise t.error("inertia", f"the moments (the first three) must be >= 0, got {inertia.tolist()}")
    if len(inertia) == 6:
        xx, yy, zz, xy, xz, yz = inertia
        inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    t.finish()
    return _body(t, lambda: PayloadBody(mass, com, inertia))


def _per_leg(t: TableReader, key: str, default: float, bounds: dict) -> np.ndarray:
    return t.numbers(key, (1, N_LEGS), [default], **bounds)


def _crank(t: TableReader) -> CrankBody:
    gear = {"lo": GEAR_RATIO[0], "hi": GEAR_RATIO[1]}
    values = {
        key: _per_leg(t, key, default, bounds)
        for key, default, bounds in (
            ("mass", 0.0, _MASS),
            ("com_distance", 0.0, _LENGTH),
            ("inertia", 0.0, _INERTIA),
            ("rotor_inertia", 0.0, _INERTIA),
            ("gear_ratio", 1.0, gear),
        )
    }
    t.finish()
    return _body(t, lambda: CrankBody(**{k: v if len(v) == N_LEGS else v[0] for k, v in values.items()}))


def _rod(t: TableReader) -> RodBody:
    ends = t.has("crank_end_mass") or t.has("platform_end_mass")
    if ends:
        for key in ("mass", "com_fraction", "inertia"):
            if t.has(key):
                raise t.error(
                    key,
                    "give either mass, com_fraction and inertia or crank_end_mass and platform_end_mass, not"
                    " both",
                )
        crank_end = _per_leg(t, "crank_end_mass", 0.0, _MASS)
        platform_end = _per_leg(t, "platform_end_mass", 0.0, _MASS)
        t.finish()
        return _body(
            t,
            lambda: RodBody.split(
                crank_end if len(crank_end) > 1 else crank_end[0],
                platform_end if len(platform_end) > 1 else platform_end[0],
            ),
        )
    mass = _per_leg(t, "mass", 0.0, _MASS)
    fraction = _per_leg(t, "com_fraction", 0.5, {"lo": 0.0, "hi": 1.0})
    inertia = _per_leg(t, "inertia", 0.0, _INERTIA) if t.has("inertia") else None
    t.finish()
    one = lambda v: v if v is None or len(v) > 1 else v[0]  # noqa: E731
    return _body(t, lambda: RodBody(one(mass), one(fraction), one(inertia)))


def dynamics_from_table(data, source: str) -> DynamicsModel:
    """The :class:`DynamicsModel` of a ``[dynamics]`` table.

    Parameters
    ----------
    data : mapping
        The parsed table.
    source : str
        The file, for messages.

    Returns
    -------
    DynamicsModel

    Raises
    ------
    ProblemFileError
        Unknown keys or sub-tables, wrong types, or values the model refuses
        (negative masses, impossible inertias); the message names the key and file.

    Examples
    --------
    >>> m = dynamics_from_table({"payload": {"mass": 2.0, "com": [0, 0, 25]}, "rod": {"crank_end_mass": 0.005,
    ...                          "platform_end_mass": 0.005}}, "p.toml")
    >>> m.payload.mass, float(m.rods.mass[0])
    (2.0, 0.01)
    """
    t = TableReader(data, "dynamics", source)
    gravity = t.numbers(
        "gravity", 3, [0.0, 0.0, -STANDARD_GRAVITY], lo=-GRAVITY_M_S2, hi=GRAVITY_M_S2, unit=" m/s²"
    )
    parts = {}
    for part, read in zip(_PARTS, (_payload, _crank, _rod)):
        table = t.raw(part, {})
        parts[part] = read(TableReader(table, f"dynamics.{part}", source))
    t.finish()
    return _body(t, lambda: DynamicsModel(parts["payload"], parts["crank"], parts["rod"], gravity))


def torque_limit_from_limits(t: TableReader) -> np.ndarray | None:
    """Read ``torque`` [N·m] or ``torque_kgcm`` [kg·cm] from a ``[limits]`` reader; None when neither is
    given.

    Parameters
    ----------
    t : TableReader
        The ``[limits]`` table (its keys are marked as used).

    Returns
    -------
    ndarray, shape (6,), or None
        Positive limits [N·m], read-only.

    Raises
    ------
    ProblemFileError
        Both keys, or a limit that is not positive.

    Examples
    --------
    >>> torque_limit_from_limits(TableReader({"torque_kgcm": 10}, "limits", "p.toml")).round(6).tolist()[0]
    0.980665
    """
    if t.has("torque") and t.has("torque_kgcm"):
        raise t.error("torque", "give torque [N·m] or torque_kgcm [kg·cm], not both")
    t.raw("torque")  # both named among the allowed keys of an unknown-key message
    t.raw("torque_kgcm")
    if not (t.has("torque") or t.has("torque_kgcm")):
        return None
    key, scale, (lo, hi), unit = (
        ("torque", 1.0, TORQUE_NM, " N·m")
        if t.has("torque")
        else ("torque_kgcm", KGCM, TORQUE_KGCM, " kg·cm")
    )
    values = t.numbers(key, (1, N_LEGS))
    if not (np.isfinite(values).all() and (values > 0).all()):
        raise t.error(key, f"must be positive and finite, got {values.tolist()}")
    values = t.numbers(key, (1, N_LEGS), lo=lo, hi=hi, unit=unit)
    limit = np.broadcast_to(values * scale, (N_LEGS,)).copy()
    limit.setflags(write=False)
    return limit


def no_load_speed_from_limits(t: TableReader) -> np.ndarray | None:
    """Read ``no_load_speed`` [rad/s] from a ``[limits]`` reader: the speed-torque line, with ``torque`` as
    the stall torque.

    Parameters
    ----------
    t : TableReader
        The ``[limits]`` table (the key is marked as used).

    Returns
    -------
    ndarray, shape (6,), or None
        Read-only, None when the key is absent.

    Raises
    ------
    ProblemFileError
        A value outside :data:`NO_LOAD_SPEED` (that it needs a torque limit is
        :class:`rss_plan.dynamics.TorqueLimits`' rule, checked with the others).

    Examples
    --------
    >>> t = TableReader({"torque": 0.4, "no_load_speed": 6.0}, "limits", "p.toml")
    >>> no_load_speed_from_limits(t).tolist()[0]
    6.0
    """
    if not t.has("no_load_speed"):
        t.raw("no_load_speed")
        return None
    values = t.numbers("no_load_speed", (1, N_LEGS), lo=NO_LOAD_SPEED[0], hi=NO_LOAD_SPEED[1], unit=" rad/s")
    speed = np.broadcast_to(values, (N_LEGS,)).copy()
    speed.setflags(write=False)
    return speed
