"""Problem files (TOML): one schema for every subcommand.

The fixed keys are those of ``CONVENTIONS.md`` ("Problem files"); the
additions are documented in ``problems/README.md``. Degrees appear only in
keys ending in ``_deg`` and are converted here, at the edge. Every unknown key
or wrong type raises :class:`ProblemFileError` naming the key and the file.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import GeometryError, ProblemFileError
from ..geometry import N_LEGS, MotionLimits, Platform
from ..paths import TaskPath
from ..planning.repair.spec import POSE_COORDINATES, RepairSpec
from ._tables import TableReader as _Table
from .path import path_from_table

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

__all__ = [
    "Problem",
    "OutputSpec",
    "WorkspaceSpec",
    "RepairSpec",
    "StreamSpec",
    "load_problem",
    "problem_from_dict",
    "POSE_COORDINATES",
]



# ---------------------------------------------------------------------------
# the sections
# ---------------------------------------------------------------------------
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
    orientation: np.ndarray = field(default_factory=lambda: _readonly(np.zeros(3)))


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
    min_crank_rod_margin : float
        Smallest crank-rod margin a target or plan may reach [rad] (file key
        ``crank_rod_margin_deg``).
    min_platform_margin : float
        Smallest platform-singularity margin (Hadamard ratio, 0..1) a target or
        plan may reach (file key ``platform_margin``).
    drive_map : DriveMap or None
        ``[stream.drive_map]``: setpoints in drive units (see :mod:`rss_plan.drive_map`).
    """

    target_timeout_s: float = 0.5
    initial_pose: np.ndarray | None = None
    check_step: float = math.radians(1.0)
    min_crank_rod_margin: float = math.radians(0.1)
    min_platform_margin: float = 1e-3
    drive_map: object = None


@dataclass(frozen=True, eq=False)
class Problem:
    """A parsed problem file.

    Attributes
    ----------
    platform : Platform
        With the drive range of ``[limits] theta_deg`` applied.
    limits : MotionLimits
        Drive speed, acceleration and jerk.
    path : TaskPath or None
        The ``[path]`` table, parsed once (:mod:`rss_plan.problem.path`).
    path_table : Mapping or None
        The raw ``[path]`` table (read-only).
    output, workspace, repair, stream
        The other sections (defaults where the file has none).
    source : Path or None
        The file read; relative paths in it are relative to its folder.
    """

    platform: Platform
    limits: MotionLimits
    path: TaskPath | None
    path_table: Mapping | None
    output: OutputSpec
    workspace: WorkspaceSpec
    repair: RepairSpec
    stream: StreamSpec
    source: Path | None = None

    @property
    def name(self) -> str:
        """The file's stem, or ``"problem"``."""
        return self.source.stem if self.source is not None else "problem"

    @property
    def base_dir(self) -> Path:
        """Folder that relative file names in the problem are read from."""
        return self.source.parent if self.source is not None else Path.cwd()

    def require_path(self) -> TaskPath:
        """The task path; a :class:`ProblemFileError` when the file has no ``[path]``.

        Examples
        --------
        >>> problem_from_dict({"path": {"kind": "line", "start": [0, 0, 240], "end": [10, 0, 240]}}).require_path().kind
        'line'
        """
        if self.path is None:
            where = str(self.source) if self.source is not None else "<problem>"
            raise ProblemFileError(f"{where}: no [path] table; a trajectory needs one (see problems/README.md)")
        return self.path


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def _platform(data, source: str, theta_range) -> Platform:
    try:
        platform = Platform.from_table(data) if data is not None else Platform.paper()
        if theta_range is not None:
            platform = platform.with_drive_limits(theta_range)
    except GeometryError as exc:
        raise ProblemFileError(f"{source}: [platform] {exc}") from None
    return platform


def _limits(t: _Table) -> tuple[MotionLimits, np.ndarray | None]:
    theta_range = None
    if t.has("theta") or t.has("theta_deg"):
        lo, hi = (math.radians(v) for v in t.interval("theta_deg")) if t.has("theta_deg") else t.interval("theta")
        theta_range = np.array([lo, hi])
    velocity = t.numbers("velocity", (1, N_LEGS), [2.0])
    acceleration = t.numbers("acceleration", (1, N_LEGS), [20.0])
    jerk = t.numbers("jerk", (1, N_LEGS), [400.0])
    t.raw("theta")
    t.raw("theta_deg")
    t.finish()
    try:
        return MotionLimits(velocity, acceleration, jerk), theta_range
    except GeometryError as exc:
        raise ProblemFileError(f"{t.source}: [limits] {exc}") from None


def _output(t: _Table) -> OutputSpec:
    spec = OutputSpec(rate_hz=t.number("rate_hz", 1000.0, positive=True))
    t.finish()
    return spec


def _workspace(t: _Table) -> WorkspaceSpec:
    spec = WorkspaceSpec(
        x=t.interval("x", [-130.0, 130.0]),
        y=t.interval("y", [-130.0, 130.0]),
        z=t.interval("z", [210.0, 290.0]),
        step=t.number("step", 0.5, positive=True),
        orientation=_readonly(t.angles("orientation", 3, [0.0, 0.0, 0.0])),
    )
    t.finish()
    return spec


def _repair(t: _Table) -> RepairSpec:
    free = t.raw("free", list(POSE_COORDINATES))
    if not isinstance(free, list) or not all(isinstance(f, str) for f in free):
        raise t.error("free", f"must be a list of names, got {free!r}")
    for f in free:
        if f not in POSE_COORDINATES:
            raise t.error("free", f"unknown coordinate {f!r}; allowed: {list(POSE_COORDINATES)}")
    samples = t.raw("samples", 200)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        raise t.error("samples", f"must be an integer >= 2, got {samples!r}")
    spec = RepairSpec(
        free=tuple(f for f in POSE_COORDINATES if f in free),
        margin=math.radians(t.number("margin_deg", 0.0, nonnegative=True)),
        smoothness=t.number("smoothness", 0.0, nonnegative=True),
        max_deviation_mm=t.number("max_deviation_mm", math.inf, positive=True, allow_inf=True),
        fixed_endpoints=t.boolean("fixed_endpoints", True),
        position_weight=t.number("position_weight", 1.0, positive=True),
        orientation_weight=t.number("orientation_weight", 1.0e4, positive=True),
        samples=samples,
        resolution=t.number("resolution", 1.0e-3, positive=True),
        singularity_margin=math.radians(t.number("singularity_margin_deg", 0.0, nonnegative=True)),
    )
    t.finish()
    return spec


def _stream(t: _Table) -> StreamSpec:
    from ..drive_map import DriveMap  # a leaf module; imported here to keep this module's imports minimal

    initial = None
    if t.has("initial_pose") and t.has("initial_pose_deg"):
        raise t.error("initial_pose", "give initial_pose or initial_pose_deg, not both")
    for key, scale in (("initial_pose", 1.0), ("initial_pose_deg", math.pi / 180.0)):
        if t.has(key):
            pose = t.numbers(key, 6)
            if not np.isfinite(pose).all():
                raise t.error(key, f"must be finite, got {pose.tolist()}")
            pose[3:] *= scale
            initial = _readonly(pose)
    t.raw("initial_pose")
    t.raw("initial_pose_deg")
    drive_map = None
    t.raw("drive_map")
    if t.has("drive_map"):
        try:
            drive_map = DriveMap.from_table(t.raw("drive_map"), f"{t.source}: [stream.drive_map]")
        except ValueError as exc:
            raise ProblemFileError(str(exc)) from None
    spec = StreamSpec(
        target_timeout_s=t.number("target_timeout_s", 0.5, positive=True, allow_inf=True),
        initial_pose=initial,
        check_step=math.radians(t.number("check_step_deg", 1.0, positive=True)),
        min_crank_rod_margin=math.radians(t.number("crank_rod_margin_deg", 0.1, nonnegative=True)),
        min_platform_margin=t.number("platform_margin", 1e-3, nonnegative=True),
        drive_map=drive_map,
    )
    if spec.min_platform_margin >= 1.0:
        raise t.error("platform_margin", f"must be below 1, got {spec.min_platform_margin}")
    t.finish()
    return spec


_SECTIONS = ("platform", "limits", "path", "output", "workspace", "repair", "stream")


def problem_from_dict(data: Mapping, source: str | Path | None = None) -> Problem:
    """Build a :class:`Problem` from parsed TOML.

    Parameters
    ----------
    data : mapping
        The parsed document.
    source : str or Path, optional
        The file it came from, for messages and relative paths.

    Returns
    -------
    Problem

    Raises
    ------
    ProblemFileError
        Unknown sections or keys, wrong types, invalid values; the message
        names the key and the file.

    Examples
    --------
    >>> problem_from_dict({"output": {"rate_hz": 500}}).output.rate_hz
    500.0
    """
    where = str(source) if source is not None else "<problem>"
    unknown = sorted(set(data) - set(_SECTIONS))
    if unknown:
        raise ProblemFileError(f"{where}: unknown section [{unknown[0]}]; allowed: {list(_SECTIONS)}")
    limits, theta_range = _limits(_Table(data.get("limits", {}), "limits", where))
    platform = _platform(data.get("platform"), where, theta_range)
    path = path_table = None
    if data.get("path") is not None:
        table = _Table(data["path"], "path", where)
        base_dir = Path(source).parent if source is not None else Path.cwd()
        path = path_from_table(table.data, base_dir, where)
        path_table = MappingProxyType(table.data)
    return Problem(
        platform=platform,
        limits=limits,
        path=path,
        path_table=path_table,
        output=_output(_Table(data.get("output", {}), "output", where)),
        workspace=_workspace(_Table(data.get("workspace", {}), "workspace", where)),
        repair=_repair(_Table(data.get("repair", {}), "repair", where)),
        stream=_stream(_Table(data.get("stream", {}), "stream", where)),
        source=Path(source) if source is not None else None,
    )


def load_problem(path: str | Path) -> Problem:
    """Read a problem file.

    Parameters
    ----------
    path : str or Path
        A TOML file.

    Returns
    -------
    Problem

    Raises
    ------
    ProblemFileError
        A missing or unreadable file, TOML syntax errors, or any schema error.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "p.toml"
    >>> _ = f.write_text('[limits]\\nvelocity = 3.0\\n')
    >>> float(load_problem(f).limits.velocity[0])
    3.0
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ProblemFileError(f"{path}: cannot read problem file ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProblemFileError(f"{path}: not valid TOML: {exc}") from None
    return problem_from_dict(data, path)
