"""Rotation-spline evaluation for waypoint paths, compiled with numba.

A feasibility check asks a waypoint path for many orientations and no
derivatives; scipy's ``RotationSpline`` builds ``Rotation`` objects per call.
This kernel evaluates the same spline per interval from its coefficients
(:class:`rss_plan.paths.WaypointPath` validates the input and calls it).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def rotation_spline(
    s: np.ndarray,
    knots: np.ndarray,
    coeff: np.ndarray,
    matrices: np.ndarray,
    rpy: np.ndarray,
    mat: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Orientation of a rotation spline at s (n,): ``R = R_j exp(r_j(s - s_j))`` on ``[s_j, s_j+1]``.

    ``r_j`` is the cubic rotation vector of interval j, ``coeff[j]`` (3, 4) with
    the highest power first (scipy's ``RotationSpline.interpolator``), ``matrices``
    (m, 3, 3) the waypoint rotations. Writes roll, pitch, yaw (n, 3) [rad] into
    ``rpy`` (``R = Rz(yaw) Ry(pitch) Rx(roll)``, pitch in [-pi/2, pi/2], the
    angles of ``Rotation.as_euler("xyz")``) and R into ``mat`` (n, 3, 3).
    """
    last = len(knots) - 2
    e = np.empty((3, 3))
    for i in range(len(s)):
        j = min(max(np.searchsorted(knots, s[i], side="right") - 1, 0), last)
        t = s[i] - knots[j]
        c = coeff[j]
        x = ((c[0, 0] * t + c[0, 1]) * t + c[0, 2]) * t + c[0, 3]
        y = ((c[1, 0] * t + c[1, 1]) * t + c[1, 2]) * t + c[1, 3]
        z = ((c[2, 0] * t + c[2, 1]) * t + c[2, 2]) * t + c[2, 3]
        a2 = x * x + y * y + z * z
        if a2 < 1e-8:  # sin(a)/a and (1 - cos(a))/a^2 by their series (error below 1e-17)
            k1 = 1.0 - a2 / 6.0 + a2 * a2 / 120.0
            k2 = 0.5 - a2 / 24.0 + a2 * a2 / 720.0
        else:
            a = math.sqrt(a2)
            k1 = math.sin(a) / a
            k2 = (1.0 - math.cos(a)) / a2
        e[0, 0] = 1.0 - k2 * (y * y + z * z)
        e[1, 1] = 1.0 - k2 * (x * x + z * z)
        e[2, 2] = 1.0 - k2 * (x * x + y * y)
        e[0, 1] = k2 * x * y - k1 * z
        e[1, 0] = k2 * x * y + k1 * z
        e[0, 2] = k2 * x * z + k1 * y
        e[2, 0] = k2 * x * z - k1 * y
        e[1, 2] = k2 * y * z - k1 * x
        e[2, 1] = k2 * y * z + k1 * x
        r = matrices[j]
        for a_ in range(3):
            for b_ in range(3):
                mat[i, a_, b_] = r[a_, 0] * e[0, b_] + r[a_, 1] * e[1, b_] + r[a_, 2] * e[2, b_]
        m = mat[i]
        rpy[i, 0] = math.atan2(m[2, 1], m[2, 2])
        rpy[i, 1] = math.atan2(-m[2, 0], math.hypot(m[2, 1], m[2, 2]))
        rpy[i, 2] = math.atan2(m[1, 0], m[0, 0])
