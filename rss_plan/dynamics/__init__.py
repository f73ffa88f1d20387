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

Torque limits
-------------
:func:`torque_limits` gives per-drive limits in N·m (from N·m or kg·cm). A
drive may also have a speed-torque line: with no-load speeds
(:func:`no_load_speeds`) the limit is the stall torque and the drive gives
``limit (1 - |ω| / no_load_speed)`` at speed ω (:func:`torque_capacity`);
:func:`torque_ratios` and :func:`torque_check` hold samples to it exactly.
The planners take the model, the limits and the line as one :class:`TorqueLimits`
(``torque=``), which checks once that they go together.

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

from .inverse import (
    TorqueCheck,
    drive_torques,
    drive_torques_from_drives,
    holding_torques,
    torque_check,
    torque_ratios,
)
from .limits import TorqueLimits
from .model import (
    KGCM,
    STANDARD_GRAVITY,
    CrankBody,
    DynamicsModel,
    PayloadBody,
    RodBody,
    no_load_speeds,
    torque_capacity,
    torque_limits,
)
from .torque_map import TorqueMap, TorqueMapStatus, holding_torque_map

__all__ = [
    "KGCM",
    "STANDARD_GRAVITY",
    "PayloadBody",
    "CrankBody",
    "RodBody",
    "DynamicsModel",
    "TorqueLimits",
    "torque_limits",
    "no_load_speeds",
    "torque_capacity",
    "torque_ratios",
    "drive_torques",
    "drive_torques_from_drives",
    "holding_torques",
    "TorqueCheck",
    "torque_check",
    "TorqueMapStatus",
    "TorqueMap",
    "holding_torque_map",
]
