"""Drive angles in the user's units on the command line: the platform's ``drives`` beside theta.

Shared by ``ik``, ``fk`` and ``check`` so each prints servo values the same way.
"""

from __future__ import annotations

import math

import numpy as np

from ..kinematics.core import ik
from ..platform.drive_map import DriveMap

__all__ = ["drive_label", "drive_values", "violation_values", "describe_violation_value"]


def drive_label(drives: DriveMap) -> str:
    """``servo [deg]`` or ``command [us]``: a column head for drive values.

    Examples
    --------
    >>> drive_label(DriveMap.servo_us())
    'command [us]'
    """
    return f"{drives.column_prefix} [{drives.unit}]"


def drive_values(drives: DriveMap, theta: np.ndarray) -> np.ndarray:
    """``drives`` values of drive angles, out-of-range ones included (NaN stays NaN), shape of ``theta``.

    Examples
    --------
    >>> drive_values(DriveMap.degrees(sign=-1), np.full(6, np.pi / 2)).tolist()[0]
    -90.0
    """
    return drives.to_command(theta, checked=False)


def violation_values(problem, result) -> list[dict]:
    """For each drive-limit stretch of a check, the leg's theta and drive value where it is worst.

    Parameters
    ----------
    problem : Problem
        With ``platform.drives`` (an empty list without).
    result : FeasibilityResult

    Returns
    -------
    list of dict
        ``leg``, ``s``, ``theta`` [rad], ``value`` and ``unit`` (the drive's),
        ``range`` (its command range), one per C2 stretch, in their order.
    """
    drives = problem.platform.drives
    if drives is None:
        return []
    out = []
    for v in result.violations:
        if not v.condition.value.startswith("C2"):
            continue
        sample = problem.path.evaluate(np.array([v.worst_s]))
        theta = ik(problem.platform, sample.position, sample.orientation).theta[0]
        i = v.leg - 1
        out.append(
            {
                "leg": v.leg,
                "s": v.worst_s,
                "theta": float(theta[i]),
                "value": float(drive_values(drives, theta)[i]),
                "unit": drives.unit,
                "range": [float(drives.lower[i]), float(drives.upper[i])],
            }
        )
    return out


def describe_violation_value(note: dict) -> str:
    """One line for people: the leg, s, theta and the drive value (with the command range) of a note.

    Examples
    --------
    >>> describe_violation_value(
    ...     {"leg": 2, "s": 1.5, "theta": 1.7, "value": 187.4, "unit": "deg", "range": [0, 180]}
    ... )
    '  leg 2 at s=1.5: theta = 97.4028 deg, drive 187.4 deg (range [0, 180] deg)'
    """
    lo, hi = note["range"]
    span = f" (range [{lo:.6g}, {hi:.6g}] {note['unit']})" if math.isfinite(lo) or math.isfinite(hi) else ""
    return (
        f"  leg {note['leg']} at s={note['s']:.6g}: theta = {math.degrees(note['theta']):.6g} deg, "
        f"drive {note['value']:.6g} {note['unit']}{span}"
    )
