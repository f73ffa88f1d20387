"""Drive torques along a path for the timing: ``tau = a(s) s'' + b(s) s'^2 + c(s)``, and the torque stretch.

The dynamics (:mod:`rss_plan.dynamics`) are linear in the accelerations and
quadratic in the velocities, so three vectorised inverse-dynamics calls over
a grid give ``a``, ``b`` and ``c`` exactly; :mod:`.timing` hands them to toppra
as one linear constraint. No toppra here.

With a dynamics model and torque limits the drive torques along
the path are ``tau(s) = a(s) s'' + b(s) s'^2 + c(s)`` exactly (the inverse
dynamics of :mod:`rss_plan.dynamics` is linear in the accelerations and
quadratic in the velocities). ``a``, ``b`` and ``c`` come from three
vectorised inverse-dynamics calls over the whole grid (holding torque; unit
path acceleration; unit path velocity with the path's curvature terms) and
go to toppra as one linear constraint in (s'', s'^2), held at the grid
points. The sampled trajectory is then stretched, like the other limits,
until every sample's torque is within its limit: a stretch k scales the
dynamic part ``tau - c`` by 1/k^2, so k^2 >= |tau - c| / (limit - |c|) is
enough. The result names the drive whose torque binds, where and when.

The speed-torque line (optional, ``no_load_speed``)
---------------------------------------------------
``|tau_i| <= tau_stall_i (1 - |omega_i| / omega0_i)`` with ``omega_i =
q_i'(s) s'``. toppra's constraints are linear in (u = s'', x = s'^2), but
``|omega_i| = |q_i'| sqrt(x)`` is not linear in x, and the true set of
allowed (u, x) at a grid point is not convex. It is handled
**conservatively**: ``sqrt(x)`` is replaced by its tangent at a point x0,
``sqrt(x) <= sqrt(x0) / 2 + x / (2 sqrt(x0))`` (sqrt is concave, so the
tangent lies above it for every x and touches it at x0), which gives the
linear constraint ``±tau(u, x) + k_i (sqrt(x0) / 2 + x / (2 sqrt(x0))) <=
tau_stall_i`` with ``k_i = tau_stall_i |q_i'| / omega0_i``. Every (u, x) it
allows is within the line. x0 (per drive and grid point) is toppra's own
solution, first with the flat limit (the stall torque, which allows more
than the line), then each solution under the tangents in turn
(:data:`LINE_ITERATIONS` at most, until the duration changes by less than
0.1 %), but never above the speed at which the line leaves only the holding
torque: there rest (u = x = 0) stays inside the tangent bound, so toppra
always has a timing. Each bound touches the line where the last timing ran. The
samples are then stretched until each is within the line exactly, like the
flat limit: with a stretch k the dynamic part scales as 1/k^2 and the speed
as 1/k, so ``|tau - c| y^2 + (tau_stall |omega| / omega0) y <= tau_stall - |c|``
with y = 1/k is solved for y per sample.
"""

from __future__ import annotations

import numpy as np

from ...dynamics import DynamicsModel, TorqueLimits, drive_torques, torque_ratios
from ...paths import PathSample
from ...platform.geometry import N_LEGS, Platform
from .grid import InfeasibleJointPathError
from .result import InfeasiblePoint, InfeasibleReason

#: Most toppra solves under the tangents of the speed-torque line (after the one with the flat limit).
LINE_ITERATIONS = 3


def torque_terms(platform: Platform, model: DynamicsModel, sample: PathSample):
    """``a, b, c`` (n, 6) of ``tau = a s'' + b s'^2 + c`` at path samples [N·m per unit s'', s'^2, 1]."""
    pose = (platform, model, sample.position, sample.orientation)
    zero = np.zeros((len(sample.position), 6))
    first = np.hstack([sample.d_position, sample.omega])
    second = np.hstack([sample.dd_position, sample.d_omega])
    c = drive_torques(*pose, zero, zero)
    return drive_torques(*pose, zero, first) - c, drive_torques(*pose, first, second) - c, c


def sample_torques(platform: Platform, model: DynamicsModel, sample: PathSample, s_dot, s_ddot):
    """Drive torques at trajectory samples [N·m], and their holding part ``c``."""
    d = np.hstack([sample.d_position, sample.omega])
    twist = d * s_dot[:, None]
    rate = np.hstack([sample.dd_position, sample.d_omega]) * s_dot[:, None] ** 2 + d * s_ddot[:, None]
    tau = drive_torques(platform, model, sample.position, sample.orientation, twist, rate)
    zero = np.zeros_like(twist)
    return tau, drive_torques(platform, model, sample.position, sample.orientation, zero, zero)


def check_holding(platform: Platform, torque: TorqueLimits, sample: PathSample) -> None:
    """Every grid point must be holdable: its static torque alone within the limit (else
    InfeasibleJointPathError:
    the path is infeasible, whatever the timing)."""
    zero = np.zeros((len(sample.position), 6))
    hold = drive_torques(platform, torque.model, sample.position, sample.orientation, zero, zero)
    ratio = np.abs(hold) / torque.limit
    if (ratio >= 1).any():
        k, i = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        detail = (
            f"the holding torque of drive {i + 1} is {hold[k, i]:.4g} N·m, {100 * ratio[k, i]:.1f} % of its"
            f" limit {torque.limit[i]:.4g} N·m"
        )
        raise InfeasibleJointPathError(
            InfeasiblePoint(
                float(sample.s[k]),
                sample.position[k].copy(),
                sample.orientation[k].copy(),
                int(i) + 1,
                InfeasibleReason.HOLDING_TORQUE,
                detail,
            )
        )


def torque_need(tau: np.ndarray, hold: np.ndarray, torque: TorqueLimits, omega: np.ndarray) -> float:
    """Stretch k that brings every torque within its limit or line: tau - c scales as 1/k^2, omega as 1/k."""
    over = torque_ratios(tau, omega, torque.limit, torque.no_load_speed) > 1
    if not over.any():
        return 1.0
    a = np.abs(tau - hold)[over]
    b = 0.0 if torque.no_load_speed is None else (torque.limit * np.abs(omega) / torque.no_load_speed)[over]
    c = np.broadcast_to(torque.limit, tau.shape)[over] - np.abs(hold[over])
    y = 2 * c / (b + np.sqrt(b * b + 4 * a * c))  # the root of a y^2 + b y = c, y = 1/k
    return float(1.0 / y.min())


def constraint_params(
    platform: Platform, torque: TorqueLimits, sample: PathSample, dtheta: np.ndarray, scale: float, sd0=None
):
    """toppra's ``a, b, c, F, g`` of the torque limit at grid points, in sigma = (s - s_start) / scale.

    Rows ``F (a u + b x + c) <= g`` with F the identity: ``+tau`` and ``-tau`` per drive, each plus the
    tangent bound of the speed-torque line at ``x0 = (sd0 / scale)^2`` (see the module notes) when the
    torque has a no-load speed and ``sd0`` (ds/dt at the grid points, from an earlier solve) is given.
    """
    a, b, c = torque_terms(platform, torque.model, sample)
    a, b = a * scale, b * scale**2
    aa, bb, cc = np.hstack([a, -a]), np.hstack([b, -b]), np.hstack([c, -c])
    if torque.no_load_speed is not None and sd0 is not None:
        k = (
            torque.limit * np.abs(dtheta) * scale / torque.no_load_speed
        )  # (n, 6): |omega_i| = (k_i / limit_i) sqrt(x)
        moving = k > 0
        x0 = np.ones_like(k)  # where a drive does not move, the line does not enter (k = 0)
        # the tangent point: the last solution, but below the speed where the line leaves only the holding
        # torque
        room = np.clip(1 - np.abs(c) / torque.limit, 0.0, 1.0)
        cap = np.divide(room * torque.limit, k, out=np.zeros_like(k), where=moving) ** 2
        last = np.broadcast_to(((np.asarray(sd0, dtype=float) / scale) ** 2)[:, None], k.shape)
        x0[moving] = np.minimum(last, cap)[moving]
        x0 = np.maximum(
            x0, 1e-12 * max(float(x0.max()), 1e-300)
        )  # at rest (the ends) the tangent is vertical
        root = np.sqrt(x0)
        bb = bb + np.tile(k / (2 * root), 2)
        cc = cc + np.tile(k * root / 2, 2)
    return aa, bb, cc, np.eye(2 * N_LEGS), np.tile(torque.limit, 2)
