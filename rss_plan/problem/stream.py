"""The ``[stream]`` table and its ``[stream.drive_map]``: guards of the online streamer, drive units."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._validation import readonly, shown
from ..drive_map import N_DRIVES, DriveMap
from ..errors import ProblemFileError
from .tables import TableReader

__all__ = ["StreamSpec", "read_stream", "drive_map_from_table"]

#: Documented ranges (``problems/README.md``).
TIMEOUT_S = (1.0e-3, 1.0e6)
CHECK_STEP_DEG = (0.01, 10.0)
MARGIN_DEG = 45.0
POSITION_MM = 1.0e5
SCALE_MAX = 1.0e9  # command units per rad
COMMAND_MAX = 1.0e15  # |offset| and |range ends| [command units]


@dataclass(frozen=True, eq=False)
class StreamSpec:
    """``[stream]``: guards of the online streamer (:mod:`rss_plan.planning.streaming`).

    Attributes
    ----------
    target_timeout_s : float
        Stop (jerk-limited) when no target came for this long [s]; ``inf`` for never.
    initial_pose : ndarray, shape (6,), or None
        Pose at rest at t = 0: x, y, z [mm], roll, pitch, yaw [rad] (file key
        ``initial_pose``, or ``initial_pose_deg`` with the angles in degrees);
        None for the platform's home pose.
    check_step : float
        Largest drive travel between assembly-checked samples of a plan [rad]
        (file key ``check_step_deg``).
    min_crank_rod_margin : float or None
        Smallest crank-rod margin a target or plan may reach [rad] (file key
        ``crank_rod_margin_deg``); None: ``[limits] min_crank_rod_deg``.
    min_platform_margin : float or None
        Smallest platform-singularity margin (Hadamard ratio, 0..1) a target or
        plan may reach (file key ``platform_margin``); None: ``[limits] min_platform_margin``.
    drive_map : DriveMap or None
        ``[stream.drive_map]``: setpoints in drive units (see :mod:`rss_plan.drive_map`).
    """

    target_timeout_s: float = 0.5
    initial_pose: np.ndarray | None = None
    check_step: float = math.radians(1.0)
    min_crank_rod_margin: float | None = None
    min_platform_margin: float | None = None
    drive_map: DriveMap | None = None


def read_stream(t: TableReader) -> StreamSpec:
    """Read the ``[stream]`` table.

    Parameters
    ----------
    t : TableReader
        The table, named ``stream``.

    Returns
    -------
    StreamSpec

    Raises
    ------
    ProblemFileError
        Naming the file, the section and the key.

    Examples
    --------
    >>> read_stream(TableReader({"target_timeout_s": 2.0}, "stream", "p.toml")).target_timeout_s
    2.0
    """
    initial = None
    if t.has("initial_pose") and t.has("initial_pose_deg"):
        raise t.error("initial_pose", "give initial_pose or initial_pose_deg, not both")
    for key, scale in (("initial_pose", 1.0), ("initial_pose_deg", math.pi / 180.0)):
        if t.has(key):
            pose = t.numbers(key, 6)
            if not np.isfinite(pose).all():
                raise t.error(key, f"must be finite, got {pose.tolist()}")
            limit = 360.0 if scale != 1.0 else 2 * math.pi
            if np.abs(pose[:3]).max() > POSITION_MM or np.abs(pose[3:]).max() > limit:
                unit = "deg" if scale != 1.0 else "rad"
                raise t.error(key, f"x, y, z must be within +-{POSITION_MM:g} mm and roll, pitch, yaw within "
                                   f"+-{limit:g} {unit}, got {pose.tolist()}")
            pose[3:] *= scale
            initial = readonly(pose)
    t.raw("initial_pose")
    t.raw("initial_pose_deg")
    drive_map = None
    t.raw("drive_map")
    if t.has("drive_map"):
        drive_map = drive_map_from_table(t.raw("drive_map"), f"{t.source}: [stream.drive_map]")
    spec = StreamSpec(
        target_timeout_s=t.number("target_timeout_s", 0.5, positive=True, allow_inf=True, lo=TIMEOUT_S[0], hi=TIMEOUT_S[1],
                                  unit=" s (or inf)"),
        initial_pose=initial,
        check_step=math.radians(t.number("check_step_deg", 1.0, positive=True, lo=CHECK_STEP_DEG[0], hi=CHECK_STEP_DEG[1],
                                         unit=" deg")),
        min_crank_rod_margin=(math.radians(t.number("crank_rod_margin_deg", nonnegative=True, hi=MARGIN_DEG, unit=" deg"))
                              if t.has("crank_rod_margin_deg") else None),
        min_platform_margin=t.number("platform_margin", nonnegative=True) if t.has("platform_margin") else None,
        drive_map=drive_map,
    )
    if spec.min_platform_margin is not None and spec.min_platform_margin >= 1.0:
        raise t.error("platform_margin", f"must be below 1, got {spec.min_platform_margin}")
    t.finish()
    return spec


def drive_map_from_table(table: Mapping, where: str = "[stream.drive_map]") -> DriveMap:
    """Build a drive map from the ``[stream.drive_map]`` table of a problem file.

    Keys: ``unit`` (label, default ``"rad"``), ``scale`` (units per rad,
    one or six), ``offset`` (one or six, default 0), ``sign`` (one or six,
    default 1), ``range`` (``[lower, upper]`` or six such pairs, default
    none), ``integer`` (default false). Or ``preset = "degrees" |
    "servo_us"`` and any of those keys to override.

    Parameters
    ----------
    table : mapping
        The parsed table.
    where : str
        File and section, the prefix of every message.

    Returns
    -------
    DriveMap

    Raises
    ------
    ProblemFileError
        Unknown keys (named) or invalid values, with ``where`` in the message.

    Examples
    --------
    >>> drive_map_from_table({"preset": "servo_us", "sign": [1, -1, 1, -1, 1, -1]}).sign.tolist()
    [1.0, -1.0, 1.0, -1.0, 1.0, -1.0]
    """
    if not isinstance(table, Mapping):
        raise ProblemFileError(f"{where} must be a table, got {table!r}")
    allowed = {"preset", "unit", "scale", "offset", "sign", "range", "integer"}
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ProblemFileError(f"{where}: unknown key {unknown[0]!r}; allowed: {sorted(allowed)}")
    preset = table.get("preset")
    if preset is None:
        base = {"unit": "rad", "scale": 1.0, "offset": 0.0, "sign": 1.0, "range": None, "integer": False}
        if "scale" not in table:
            raise ProblemFileError(f"{where}: scale (command units per rad) is required without a preset")
    elif preset == "degrees":
        base = {"unit": "deg", "scale": 180.0 / math.pi, "offset": 0.0, "sign": 1.0, "range": None, "integer": False}
    elif preset == "servo_us":
        base = {"unit": "us", "scale": 1000.0 / math.pi, "offset": 1500.0, "sign": 1.0, "range": [1000.0, 2000.0], "integer": False}
    else:
        raise ProblemFileError(f"{where}: unknown preset {preset!r}; known: 'degrees', 'servo_us'")
    spec = {**base, **{k: v for k, v in table.items() if k != "preset"}}
    for key in ("scale", "offset", "sign"):
        value = spec[key]
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        ok = ok or (isinstance(value, list) and len(value) == N_DRIVES and _numeric_nested(value))
        if not ok:
            raise ProblemFileError(f"{where}: {key} must be one number or a list of six, got {shown(value)}")
        spec[key] = _values(value, where, key)
    if np.abs(spec["scale"]).max() > SCALE_MAX or np.abs(spec["offset"]).max() > COMMAND_MAX:
        key, bound = ("scale", SCALE_MAX) if np.abs(spec["scale"]).max() > SCALE_MAX else ("offset", COMMAND_MAX)
        raise ProblemFileError(f"{where}: {key} must be at most {bound:g} in size, got {spec[key].tolist()}")
    lower, upper = -math.inf, math.inf
    rng = spec["range"]
    if rng is not None:
        arr = _values(rng, where, "range") if _numeric_nested(rng) else None
        if arr is None or arr.shape not in ((2,), (N_DRIVES, 2)):
            raise ProblemFileError(f"{where}: range must be [lower, upper] or six such pairs, got {shown(rng)}")
        if (np.abs(arr[np.isfinite(arr)]) > COMMAND_MAX).any():
            raise ProblemFileError(f"{where}: range ends must be at most {COMMAND_MAX:g} in size (or +-inf), got {arr.tolist()}")
        lower, upper = (arr[0], arr[1]) if arr.shape == (2,) else (arr[:, 0], arr[:, 1])
    if not isinstance(spec["integer"], bool):
        raise ProblemFileError(f"{where}: integer must be true or false, got {spec['integer']!r}")
    if not isinstance(spec["unit"], str):
        raise ProblemFileError(f"{where}: unit must be a string, got {spec['unit']!r}")
    try:
        return DriveMap(spec["scale"], spec["offset"], spec["sign"], lower, upper, spec["unit"], spec["integer"])
    except ValueError as exc:
        raise ProblemFileError(f"{where}: {exc}") from None


def _values(value: object, where: str, key: str) -> np.ndarray:
    """Numbers (nested lists) as a float array; a TOML integer too large for a float is refused."""
    try:
        return np.array(value, dtype=float)
    except OverflowError:
        raise ProblemFileError(f"{where}: {key} must hold numbers a float can hold, got {shown(value)}") from None
    except ValueError:  # ragged lists
        raise ProblemFileError(f"{where}: {key} must be one number, a list of six or [lower, upper] pairs, got {shown(value)}") from None


def _numeric_nested(value: object) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float)):
        return True
    return isinstance(value, (list, tuple)) and all(_numeric_nested(v) for v in value)
