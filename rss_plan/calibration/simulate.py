"""Simulated rigs: the measurements a rig with given zero errors and wiring would give, with noise.

For tests, benchmarks and for trying a measurement plan before building: the
true drive angles of the commands (:func:`~rss_plan.calibration.model.true_theta`),
the pose by exact forward kinematics, and Gaussian noise on what is measured.
"""

from __future__ import annotations

import math

import numpy as np

from .. import Platform, fk
from .measurements import MeasurementNoise, Measurements
from .model import POSE_COORDINATES, DriveModel, Wiring, true_theta

__all__ = ["simulate_measurements", "RigDoesNotAssemble"]

N_LEGS = 6


class RigDoesNotAssemble(ValueError):
    """The simulated rig cannot reach a commanded pose (drive angles out of range, or no assembly)."""


def simulate_measurements(
    platform: Platform,
    commands,
    coordinates,
    *,
    rng: np.random.Generator,
    wiring: Wiring | None = None,
    offsets=None,
    noise: MeasurementNoise | None = None,
    model: DriveModel | None = None,
) -> Measurements:
    """Measurements of a simulated rig.

    Parameters
    ----------
    platform : Platform
        The rig as described.
    commands : array_like, shape (n, 6)
        Commands sent on channels 1..6 [command units].
    coordinates : sequence of str
        Measured coordinates, names from ``POSE_COORDINATES``.
    rng : numpy.random.Generator
    wiring : Wiring, optional
        The rig's true wiring; default as described.
    offsets : array_like, shape (6,), optional
        The rig's true zero errors [rad]; default zero.
    noise : MeasurementNoise, optional
        The Gaussian noise on positions [mm] and angles [deg]; default ``MeasurementNoise()``
        (0.1 mm, 0.1 deg).
    model : DriveModel, optional
        Default :meth:`DriveModel.from_platform`.

    Returns
    -------
    Measurements

    Raises
    ------
    RigDoesNotAssemble
        A true drive angle outside the drive range, or no assembly at some pose.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from rss_plan.platform.drive_map import DriveMap
    >>> from rss_plan.calibration import MeasurementNoise
    >>> p = replace(Platform.paper(), drives=DriveMap.servo_us())
    >>> rng = np.random.default_rng(0)
    >>> m = simulate_measurements(p, np.full((2, 6), 1500.0), ("z",), rng=rng, noise=MeasurementNoise(0.0))
    >>> bool(abs(m.values[0, 0] - p.home_pose[2]) < 1e-6)
    True
    """
    model = DriveModel.from_platform(platform) if model is None else model
    wiring = Wiring() if wiring is None else wiring
    noise = MeasurementNoise() if noise is None else noise
    commands = np.asarray(commands, dtype=float)
    offsets = np.zeros(N_LEGS) if offsets is None else np.asarray(offsets, dtype=float)
    theta = true_theta(model, commands, wiring, offsets)
    lo, hi = platform.drive_limits[:, 0], platform.drive_limits[:, 1]
    outside = (theta < lo) | (theta > hi)
    if outside.any():
        k, j = (int(v) for v in np.argwhere(outside)[0])
        raise RigDoesNotAssemble(
            f"pose {k + 1}: leg {j + 1} would turn to {math.degrees(theta[k, j]):.4g} deg, outside "
            "its drive range"
        )
    result = fk(platform, theta)
    if not result.converged.all():
        k = int(np.argmin(result.converged))
        raise RigDoesNotAssemble(f"pose {k + 1}: the rig does not assemble ({FK_REASON})")
    pose = np.concatenate([result.position, result.orientation], axis=1)
    idx = [POSE_COORDINATES.index(c) for c in coordinates]
    values = pose[:, idx] + rng.normal(size=(len(pose), len(idx))) * noise.sigmas(coordinates)
    return Measurements(commands, tuple(coordinates), values)


FK_REASON = "forward kinematics finds no pose on the platform's branches"
