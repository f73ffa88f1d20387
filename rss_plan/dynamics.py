"""Drive torques of an RSS platform: rigid-body inverse dynamics and static holding torques.

Units follow ``CONVENTIONS.md`` ("Dynamics"): masses in kg, lengths in mm in
the API (centres of mass in mm in the body's own frame), inertia tensors in
kg·m² about the body's centre of mass, torques in N·m (1 kg·cm = 0.0980665 N·m,
see :func:`torque_limits`), gravity in m/s² in the base frame, default
(0, 0, -9.80665). A drive torque is the torque the drive applies to its crank
about its shaft, positive toward increasing θ.

The model
---------
Three kinds of rigid body, all in :class:`DynamicsModel`:

- the platform with its payload (:class:`PayloadBody`): one rigid body, mass,
  centre of mass ``com`` in the platform frame [mm] and inertia tensor about
  that centre in platform axes [kg·m²];
- each crank (:class:`CrankBody`): turns about its fixed drive axis; mass, the
  distance of its centre of mass from the drive centre A_i along the crank
  [mm] (the centre lies on the line A_i C_i), its moment of inertia about the
  shaft [kg·m²] (parallel-axis part included, so it is at least
  ``mass * com_distance²``), and optionally a rotor inertia and gear ratio: the
  rotor adds ``rotor_inertia * gear_ratio²`` about the shaft, so the torque
  reported is the output-shaft torque the drive must produce including the
  acceleration of its own rotor;
- each rod (:class:`RodBody`): a rigid, axially symmetric body between the
  crank tip C_i and the platform joint B_i; mass, centre of mass at the
  fraction ``com_fraction`` of the way from C_i to B_i, and transverse inertia
  about that centre [kg·m²]. :meth:`RodBody.split` gives the usual
  point-mass model instead: ``m_C`` at C_i and ``m_B`` at B_i.

The joints are ideal (no friction, no joint mass). The rods' spin about their
own axis is free in a ball-ball rod, carries no load and is taken as zero (its
axial inertia does not enter, exactly so for an axially symmetric rod that
does not spin).

The method
----------
Virtual work through the exact Jacobian. With the platform twist ξ = (v, w)
(v the velocity of O, w the angular velocity, base frame) as the independent
coordinates, θ̇ = J ξ with ``J_i = [n_i, a_i × n_i] / g_i`` (n_i = B_i - C_i,
a_i = B_i - O, g_i = n_i · ∂C_i/∂θ_i; the matrix of :func:`rss_plan.jacobian`).
d'Alembert's principle for every virtual motion δξ gives

    τ = Q + J⁻ᵀ W,

where W is the wrench (about O) that the rods must apply to the platform to
move it (its inertial force minus gravity, plus the share of the rods'
inertia and weight that acts at B_i), and Q_i the torque needed by crank i
itself and by the share of rod i that acts at C_i. A rod's own terms come from
its kinetic and potential energy: its centre moves with
``(1 - λ) C̈ + λ B̈``, and its turning inertia I_t adds the pair of end forces
``± (I_t / l2²) (B̈ - C̈)`` (exact for a rigid rod of fixed length with no spin).
J⁻ᵀ W is found as ``g_i f_i`` from the 6×6 system ``[n_i; a_i × n_i] f = W``;
f_i n_i would be the force in a massless rod. Everything is batched over
samples with numpy.

What a point-mass rod neglects
------------------------------
:meth:`RodBody.split` puts the rod's mass at its two ends. That keeps the mass
and the centre of mass, so holding torques are exact, but fixes the rod's
turning inertia about its centre at ``m_C m_B / (m_C + m_B) l2²``: for a
uniform rod (m/2 at each end) that is m l2²/4 where the rod has m l2²/12. The
rod's own inertia, and the coupling it makes between the accelerations of its
two ends (the ``± (I_t / l2²) (B̈ - C̈)`` pair), are replaced by those of the
two point masses. A :class:`RodBody` with an explicit ``inertia`` keeps them.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from .geometry import N_LEGS, Platform
from .kinematics import fk, ik
from .poses import pose_batch, rotation_matrices

__all__ = [
    "KGCM",
    "STANDARD_GRAVITY",
    "PayloadBody",
    "CrankBody",
    "RodBody",
    "DynamicsModel",
    "torque_limits",
    "drive_torques",
    "drive_torques_from_drives",
    "holding_torques",
    "TorqueCheck",
    "torque_check",
    "TorqueMapStatus",
    "TorqueMap",
    "holding_torque_map",
]

#: One kg·cm in N·m (a kilogram-force at one centimetre).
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
        raise ValueError(f"expected {name} of shape {shape}" + (" or one number" if shape == (N_LEGS,) else "") + f", got {arr.shape}")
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
            raise ValueError(f"payload inertia is not that of a rigid body (principal moments {principal.tolist()} kg·m²)")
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
        _put(self, "rotor_inertia", _array(self.rotor_inertia, (N_LEGS,), "crank rotor_inertia", nonnegative=True))
        _put(self, "gear_ratio", _array(self.gear_ratio, (N_LEGS,), "crank gear_ratio", positive=True))
        bound = self.mass * (self.com_distance * _MM) ** 2
        low = self.inertia < bound * (1 - 1e-9)
        if low.any():
            i = int(np.argmax(low))
            raise ValueError(f"crank inertia of leg {i + 1} about its shaft ({self.inertia[i]:.6g} kg·m²) is below "
                             f"mass * com_distance² = {bound[i]:.6g} kg·m²; give the inertia about the shaft, not about the centre of mass")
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
                raise TypeError(f"expected {name} as a {kind.__name__}, got {type(getattr(self, name)).__name__}")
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


# ---------------------------------------------------------------------------
# inverse dynamics
# ---------------------------------------------------------------------------
def _dot(x, y):
    return np.einsum("...a,...a->...", x, y)


def _kinetics(platform: Platform, model: DynamicsModel, pos, rot, theta, v, w, acc, wd, *, with_torque: bool = True):
    """Drive torques [N·m], rates and the leg kinematics of flat batches, SI inside.

    pos (n, 3) [mm], rot (n, 3, 3), theta (n, 6) [rad]; v, acc (n, 3) [mm/s, mm/s²];
    w, wd (n, 3) [rad/s, rad/s²]. Returns a dict of arrays.
    """
    m = _MM
    u = platform.crank_directions
    l1 = platform.crank_lengths * m
    l2 = platform.rod_lengths * m
    v, acc = v * m, acc * m
    arm = np.einsum("nab,ib->nia", rot, platform.platform_joints) * m  # B - O
    joints = pos[:, None, :] * m + arm
    s, c = np.sin(theta)[..., None], np.cos(theta)[..., None]
    radial = s * u + c * _EZ  # unit crank
    tangent = c * u - s * _EZ  # d(radial)/dtheta
    tips = platform.base_joints * m + l1[:, None] * radial
    rods = joints - tips
    gain = l1 * _dot(rods, tangent)  # n . dC/dtheta [m^2]
    wv, wdv = w[:, None, :], wd[:, None, :]
    jv = v[:, None, :] + np.cross(wv, arm)  # dB/dt
    ja = acc[:, None, :] + np.cross(wdv, arm) + np.cross(wv, np.cross(wv, arm))
    omega = _dot(rods, jv) / gain
    rod_rate = jv - l1[:, None] * omega[..., None] * tangent
    alpha = (_dot(rods, ja) + _dot(rod_rate, rod_rate) + l1 * omega**2 * _dot(rods, radial)) / gain
    out = {"theta": theta, "omega": omega, "alpha": alpha, "arm": arm, "joints": joints, "tips": tips, "rods": rods,
           "radial": radial, "tangent": tangent, "gain": gain, "joint_velocity": jv,
           "tip_velocity": l1[:, None] * omega[..., None] * tangent}
    if not with_torque:
        return out
    g = model.gravity
    # platform with payload: the wrench about O that moves it
    body = model.payload
    com = np.einsum("nab,b->na", rot, body.com * m)
    com_acc = acc + np.cross(wd, com) + np.cross(w, np.cross(w, com))
    inertia = np.einsum("nab,bc,ndc->nad", rot, body.inertia, rot)
    force = body.mass * (com_acc - g)
    iw = np.einsum("nab,nb->na", inertia, w)
    moment = np.einsum("nab,nb->na", inertia, wd) + np.cross(w, iw) + np.cross(com, force)
    # rods: their inertial force minus weight, shared between the ends
    rod = model.rods
    tip_acc = l1[:, None] * (alpha[..., None] * tangent - omega[..., None] ** 2 * radial)
    lam = rod.com_fraction[:, None]
    rod_force = rod.mass[:, None] * ((1 - lam) * tip_acc + lam * ja - g)
    pair = (rod.transverse_inertia(platform.rod_lengths) / l2**2)[:, None] * (ja - tip_acc)
    at_joint = lam * rod_force + pair
    at_tip = (1 - lam) * rod_force - pair
    force = force + at_joint.sum(axis=1)
    moment = moment + np.cross(arm, at_joint).sum(axis=1)
    crank = model.cranks
    own = (crank.shaft_inertia * alpha - crank.mass * crank.com_distance * m * _dot(tangent, g)
           + l1 * _dot(at_tip, tangent))
    lines = np.concatenate([rods, np.cross(arm, rods)], axis=-1).transpose(0, 2, 1)  # columns [n_i; a_i x n_i]
    wrench = np.concatenate([force, moment], axis=-1)
    scalars = np.linalg.solve(lines, wrench[..., None])[..., 0]
    out["torque"] = own + gain * scalars
    return out


_CHUNK = 4096  # samples per pass: the (chunk, 6, 3) temporaries stay in cache (4-5x faster than one pass)


def _torques_flat(platform, model, pos, rot, theta, v, w, acc, wd) -> np.ndarray:
    out = np.empty_like(theta)
    for k in range(0, len(theta), _CHUNK):
        part = slice(k, k + _CHUNK)
        out[part] = _kinetics(platform, model, pos[part], rot[part], theta[part], v[part], w[part], acc[part], wd[part])["torque"]
    return out


def _vectors(values, shape, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    try:
        arr = np.broadcast_to(arr, (*shape, 3))
    except ValueError:
        raise ValueError(f"expected {name} of shape (..., 3) matching the poses {shape}, got {arr.shape}") from None
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite")
    return arr.reshape(-1, 3)


def _check_model(platform, model) -> None:
    if not isinstance(platform, Platform):
        raise TypeError(f"expected a Platform, got {type(platform).__name__}")
    if not isinstance(model, DynamicsModel):
        raise TypeError(f"expected a DynamicsModel, got {type(model).__name__}")


def _unreachable(theta: np.ndarray, what: str) -> None:
    bad = ~np.isfinite(theta).all(axis=-1)
    if bad.any():
        k = int(np.argmax(bad))
        legs = [int(i) + 1 for i in np.flatnonzero(~np.isfinite(theta[k]))]
        raise ValueError(f"{what} {k}: legs {legs} do not close; torques exist only where the platform is assembled")


def drive_torques(platform: Platform, model: DynamicsModel, positions, orientation, twist, twist_rate) -> np.ndarray:
    """Drive torques along a pose trajectory [N·m].

    Parameters
    ----------
    platform : Platform
    model : DynamicsModel
    positions, orientation
        A pose batch, as for :func:`rss_plan.ik` (positions (..., 3) [mm]).
    twist : array_like, shape (..., 6)
        (v, w): velocity of O [mm/s] and angular velocity [rad/s], base frame.
    twist_rate : array_like, shape (..., 6)
        Its time derivative (dv/dt [mm/s²], dw/dt [rad/s²]).

    Returns
    -------
    ndarray, shape (..., 6)
        Torque each drive applies to its crank [N·m], positive toward
        increasing θ (CONVENTIONS).

    Raises
    ------
    ValueError
        Bad shapes, non-finite values, or a pose where a leg does not close.

    Examples
    --------
    >>> p, m = Platform.paper(), DynamicsModel(PayloadBody(1.0))
    >>> up = drive_torques(p, m, [0, 0, 250], None, np.zeros(6), [0, 0, 1000.0, 0, 0, 0])  # 1 m/s² up
    >>> still = holding_torques(p, m, [0, 0, 250])
    >>> np.round(up / still, 4).tolist() == [round(1 + 1 / 9.80665, 4)] * 6
    True
    """
    _check_model(platform, model)
    batch = pose_batch(positions, orientation)
    shape = batch.shape
    twist = np.asarray(twist, dtype=float)
    twist_rate = np.asarray(twist_rate, dtype=float)
    for name, arr in (("twist", twist), ("twist_rate", twist_rate)):
        if arr.ndim == 0 or arr.shape[-1] != 6:
            raise ValueError(f"expected {name} of shape (..., 6), got {arr.shape}")
    v = _vectors(twist[..., :3], shape, "twist (linear part)")
    w = _vectors(twist[..., 3:], shape, "twist (angular part)")
    acc = _vectors(twist_rate[..., :3], shape, "twist_rate (linear part)")
    wd = _vectors(twist_rate[..., 3:], shape, "twist_rate (angular part)")
    theta = ik(platform, positions, orientation).theta.reshape(-1, N_LEGS)
    _unreachable(theta, "pose")
    rot = rotation_matrices(batch)
    return _torques_flat(platform, model, batch.positions, rot, theta, v, w, acc, wd).reshape(*shape, N_LEGS)


def holding_torques(platform: Platform, model: DynamicsModel, positions, orientation=None) -> np.ndarray:
    """Static drive torques that hold the platform still at poses [N·m].

    Parameters
    ----------
    platform : Platform
    model : DynamicsModel
    positions, orientation
        A pose batch, as for :func:`rss_plan.ik`.

    Returns
    -------
    ndarray, shape (..., 6)
        [N·m], positive toward increasing θ.

    Raises
    ------
    ValueError
        Bad shapes or a pose where a leg does not close.

    Examples
    --------
    >>> p = Platform.paper()
    >>> tau = holding_torques(p, DynamicsModel(PayloadBody(2.0)), [0, 0, 250])
    >>> round(float(tau[0]), 4)   # the six drives share the weight alike
    0.2604
    """
    zero = np.zeros(6)
    return drive_torques(platform, model, positions, orientation, zero, zero)


def drive_torques_from_drives(platform: Platform, model: DynamicsModel, theta, omega, alpha, *, guess=None) -> np.ndarray:
    """Drive torques along a drive trajectory (θ, ω, α) [N·m].

    The pose comes from forward kinematics; the platform's twist from
    ``ω = J ξ`` and its rate from ``α = J ξ̇ + J̇ ξ`` (solved exactly with the
    closure's second derivatives).

    Parameters
    ----------
    platform : Platform
    model : DynamicsModel
    theta, omega, alpha : array_like, shape (..., 6)
        Drive angles [rad], rates [rad/s], accelerations [rad/s²].
    guess : tuple (positions, orientation), optional
        Start of forward kinematics, as for :func:`rss_plan.fk`.

    Returns
    -------
    ndarray, shape (..., 6)
        [N·m].

    Raises
    ------
    ValueError
        Bad shapes, non-finite values, or angles with no assembly on the
        platform's branches.

    Examples
    --------
    >>> p, m = Platform.paper(), DynamicsModel(PayloadBody(1.0))
    >>> theta = ik(p, [0, 0, 250]).theta
    >>> tau = drive_torques_from_drives(p, m, theta, np.zeros(6), np.zeros(6))
    >>> bool(np.allclose(tau, holding_torques(p, m, [0, 0, 250])))
    True
    """
    _check_model(platform, model)
    theta = np.asarray(theta, dtype=float)
    if theta.ndim == 0 or theta.shape[-1] != N_LEGS:
        raise ValueError(f"expected theta of shape (..., 6), got {theta.shape}")
    shape = theta.shape[:-1]
    rates = []
    for name, arr in (("omega", omega), ("alpha", alpha)):
        arr = np.asarray(arr, dtype=float)
        try:
            arr = np.broadcast_to(arr, theta.shape)
        except ValueError:
            raise ValueError(f"expected {name} of shape {theta.shape}, got {arr.shape}") from None
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} must be finite")
        rates.append(arr.reshape(-1, N_LEGS))
    pose = fk(platform, theta, guess)
    if not pose.converged.all():
        k = int(np.argmax(~pose.converged.reshape(-1)))
        raise ValueError(f"sample {k}: forward kinematics found no assembly ({pose.status.reshape(-1)[k]!r})")
    pos = pose.position.reshape(-1, 3)
    rot = pose.matrix.reshape(-1, 3, 3)
    flat = theta.reshape(-1, N_LEGS)
    out = np.empty_like(flat)
    for k in range(0, len(flat), _CHUNK):
        part = slice(k, k + _CHUNK)
        out[part] = _torques_of_drives(platform, model, pos[part], rot[part], flat[part], rates[0][part], rates[1][part])
    return out.reshape(*shape, N_LEGS)


def _torques_of_drives(platform, model, pos, rot, theta, omega, alpha) -> np.ndarray:
    zero = np.zeros((len(theta), 3))
    # omega = J xi; alpha = J xi' + (alpha with xi' = 0)
    legs = _kinetics(platform, model, pos, rot, theta, zero, zero, zero, zero, with_torque=False)
    lines = np.concatenate([legs["rods"], np.cross(legs["arm"], legs["rods"])], axis=-1)
    jac = lines / legs["gain"][..., None] * np.array([_MM] * 3 + [1.0] * 3)  # rad per (mm, rad)
    xi = np.linalg.solve(jac, omega[..., None])[..., 0]
    drift = _kinetics(platform, model, pos, rot, theta, xi[:, :3], xi[:, 3:], zero, zero, with_torque=False)["alpha"]
    xi_rate = np.linalg.solve(jac, (alpha - drift)[..., None])[..., 0]
    return _kinetics(platform, model, pos, rot, theta, xi[:, :3], xi[:, 3:], xi_rate[:, :3], xi_rate[:, 3:])["torque"]


@dataclass(frozen=True, eq=False)
class TorqueCheck:
    """Drive torques of a timed trajectory against torque limits.

    Attributes
    ----------
    torque : ndarray, shape (n, 6)
        Drive torques [N·m].
    limit : ndarray, shape (6,)
        Limits [N·m].
    ratio : ndarray, shape (n,)
        Worst |τ_i| / limit_i per sample.
    drive : ndarray of int, shape (n,)
        The drive (1-6) with that ratio.
    """

    torque: np.ndarray
    limit: np.ndarray
    ratio: np.ndarray
    drive: np.ndarray

    @property
    def violations(self) -> int:
        """Samples where some torque exceeds its limit."""
        return int(np.count_nonzero(self.ratio > 1.0))

    @property
    def within_limits(self) -> bool:
        """Every sample within every limit."""
        return self.violations == 0

    def summary(self, t=None) -> dict:
        """Worst sample, its drive and the count of violating samples (``t`` [s] names the time)."""
        k = int(np.argmax(self.ratio))
        out = {"within_limits": self.within_limits, "violations": self.violations, "samples": len(self.ratio),
               "max_ratio": float(self.ratio[k]), "worst_sample": k, "worst_drive": int(self.drive[k]),
               "worst_torque_nm": float(self.torque[k, self.drive[k] - 1]), "limit_nm": self.limit.tolist()}
        if t is not None:
            out["worst_t"] = float(np.asarray(t)[k])
        return out


def torque_check(platform: Platform, model: DynamicsModel, theta, omega, alpha, limit, *, guess=None) -> TorqueCheck:
    """Per-sample worst torque / limit of a drive trajectory.

    Parameters
    ----------
    platform : Platform
    model : DynamicsModel
    theta, omega, alpha : array_like, shape (n, 6)
        Drive angles [rad], rates [rad/s], accelerations [rad/s²].
    limit : array_like, shape (6,) or scalar
        Torque limits [N·m].
    guess : tuple (positions, orientation), optional
        As for :func:`drive_torques_from_drives`.

    Returns
    -------
    TorqueCheck

    Raises
    ------
    ValueError
        As for :func:`drive_torques_from_drives` and :func:`torque_limits`.

    Examples
    --------
    >>> p = Platform.paper()
    >>> th = ik(p, [[0, 0, 250]] * 3).theta
    >>> torque_check(p, DynamicsModel(PayloadBody(2.0)), th, 0 * th, 0 * th, 0.2).summary()["violations"]
    3
    """
    limit = torque_limits(limit)
    tau = drive_torques_from_drives(platform, model, theta, omega, alpha, guess=guess)
    tau = tau.reshape(-1, N_LEGS)
    ratios = np.abs(tau) / limit
    return TorqueCheck(tau, limit, ratios.max(axis=1), np.argmax(ratios, axis=1) + 1)


# ---------------------------------------------------------------------------
# static torque maps over the operating zone
# ---------------------------------------------------------------------------
class TorqueMapStatus(enum.Enum):
    """Outcome of a torque map."""

    FOUND = "found"  # some point of the zone holds within the limit
    NONE_WITHIN_LIMIT = "none within limit"  # the zone has points, none holds within the limit
    EMPTY_ZONE = "empty zone"  # the operating zone itself is empty


@dataclass(frozen=True, eq=False)
class TorqueMap:
    """Holding torques over the operating zone at one orientation, and the torque zone.

    Attributes
    ----------
    zone : ZoneResult
        The operating zone (:func:`rss_plan.workspace.operating_zone`).
    limit : ndarray, shape (6,)
        Torque limits [N·m].
    peak : ndarray, shape (nx, ny, nz)
        Largest |τ_i| over the drives at each grid point [N·m]; NaN outside the zone.
    ratio : ndarray, shape (nx, ny, nz)
        Largest |τ_i| / limit_i; NaN outside the zone.
    drive : ndarray of int8, shape (nx, ny, nz)
        The drive (1-6) with that ratio; 0 outside the zone.
    mask : ndarray of bool, shape (nx, ny, nz)
        The torque zone: in the operating zone with every ``|τ_i| <= limit_i``.
    payload_mass : float
        [kg], for labels.
    """

    zone: object
    limit: np.ndarray
    peak: np.ndarray
    ratio: np.ndarray
    drive: np.ndarray
    mask: np.ndarray
    payload_mass: float

    def __post_init__(self) -> None:
        for name in ("limit", "peak", "ratio", "drive", "mask"):
            getattr(self, name).setflags(write=False)

    @property
    def count(self) -> int:
        """Grid points in the torque zone."""
        return int(np.count_nonzero(self.mask))

    @property
    def fraction_of_zone(self) -> float:
        """Share of the operating zone's points that are in the torque zone."""
        return self.count / self.zone.count if self.zone.count else 0.0

    @property
    def status(self) -> TorqueMapStatus:
        """:class:`TorqueMapStatus` of the map."""
        if self.zone.count == 0:
            return TorqueMapStatus.EMPTY_ZONE
        return TorqueMapStatus.FOUND if self.count else TorqueMapStatus.NONE_WITHIN_LIMIT

    @property
    def column_ratio(self) -> np.ndarray:
        """Worst ratio over each column's zone points, shape (nx, ny); NaN for empty columns."""
        filled = np.where(self.zone.mask, self.ratio, -np.inf).max(axis=2)
        return np.where(np.isfinite(filled), filled, np.nan)

    def slice_ratio(self, z: float) -> np.ndarray:
        """The ratio on the grid layer nearest height ``z`` [mm], shape (nx, ny)."""
        return self.ratio[:, :, self.zone.z_index(z)]

    def summary(self) -> dict:
        """Counts, the largest torque and ratio, and the status, as plain values."""
        inside = self.zone.mask
        return {
            "status": self.status.value,
            "zone_points": self.zone.count,
            "torque_zone_points": self.count,
            "fraction_of_zone": self.fraction_of_zone,
            "limit_nm": self.limit.tolist(),
            "max_holding_torque_nm": float(self.peak[inside].max()) if inside.any() else math.nan,
            "max_ratio": float(self.ratio[inside].max()) if inside.any() else math.nan,
            "payload_mass_kg": self.payload_mass,
        }


def holding_torque_map(platform: Platform, model: DynamicsModel, limit, x=(-130.0, 130.0), y=(-130.0, 130.0), z=(210.0, 290.0),
                       step: float = 2.0, orientation=None, *, chunk: int = 200_000) -> TorqueMap:
    """Holding torques over the operating zone on a grid, and the torque zone within ``limit``.

    Parameters
    ----------
    platform : Platform
    model : DynamicsModel
    limit : array_like, shape (6,) or scalar
        Torque limits [N·m] (:func:`torque_limits` converts kg·cm).
    x, y, z : (float, float)
        Grid ranges [mm], ends included (default the paper's).
    step : float
        Grid step [mm] (default 2).
    orientation : None, array_like or Rotation
        One fixed orientation, as for :func:`rss_plan.workspace.operating_zone`.
    chunk : int
        Grid points per vectorised batch (bounds memory).

    Returns
    -------
    TorqueMap

    Raises
    ------
    ValueError
        Bad grid, orientation or limit.

    Examples
    --------
    >>> p, m = Platform.paper(), DynamicsModel(PayloadBody(2.0))
    >>> tm = holding_torque_map(p, m, 0.3, x=(-20, 20), y=(-20, 20), z=(230, 270), step=10)
    >>> tm.zone.count, tm.count <= tm.zone.count
    (125, True)
    """
    from .workspace import operating_zone

    _check_model(platform, model)
    limit = torque_limits(limit)
    if not (isinstance(chunk, int) and chunk > 0):
        raise ValueError(f"chunk must be a positive int, got {chunk!r}")
    zone = operating_zone(platform, x, y, z, step, orientation, refine=False)
    peak = np.full(zone.shape, np.nan)
    ratio = np.full(zone.shape, np.nan)
    drive = np.zeros(zone.shape, dtype=np.int8)
    index = np.flatnonzero(zone.mask)
    ix, iy, iz = np.unravel_index(index, zone.shape)
    points = np.stack([zone.x[ix], zone.y[iy], zone.z[iz]], axis=-1)
    rot = np.broadcast_to(zone.rotation, (len(points), 3, 3))
    for k in range(0, len(points), chunk):
        part = slice(k, k + chunk)
        tau = np.abs(holding_torques(platform, model, points[part], rot[part]))
        r = tau / limit
        flat = index[part]
        peak.flat[flat] = tau.max(axis=1)
        ratio.flat[flat] = r.max(axis=1)
        drive.flat[flat] = np.argmax(r, axis=1) + 1
    mask = zone.mask & (np.nan_to_num(ratio, nan=np.inf) <= 1.0)
    return TorqueMap(zone, limit, peak, ratio, drive, mask, model.payload.mass)
