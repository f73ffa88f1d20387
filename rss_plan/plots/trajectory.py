"""Figures of an offline trajectory: the task path in the workspace (paper Fig. 7),
drive angles along the path (Fig. 8) and the drive profiles against time.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from ._figure import _axes_3d, _finish_3d, _save_or_return, plt

__all__ = [
    "DriveProfiles",
    "plot_path_in_workspace",
    "plot_angles_along_path",
    "plot_drive_profiles",
    "trajectory_figures",
]

_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


class DriveProfiles(NamedTuple):
    """Drive angles, rates and accelerations against time, as the profile figures draw them.

    A :class:`rss_plan.planning.timing.result.TrajectoryResult` has the same
    four attributes and is drawn as it is.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times [s].
    theta, omega, alpha : ndarray, shape (n, 6)
        Drive angles [rad], rates [rad/s], accelerations [rad/s^2].

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> sp = SimpleNamespace(t=0.0, theta=np.zeros(6), omega=np.zeros(6), alpha=np.zeros(6))
    >>> DriveProfiles.from_setpoints([sp, sp]).theta.shape
    (2, 6)
    """

    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray

    @classmethod
    def from_setpoints(cls, setpoints) -> DriveProfiles:
        """The profiles of streamed setpoints (each with ``t``, ``theta``, ``omega``, ``alpha``)."""
        setpoints = list(setpoints)
        return cls(
            *(
                np.array([getattr(sp, name) for sp in setpoints], dtype=float).reshape(len(setpoints), *shape)
                for name, shape in (("t", ()), ("theta", (6,)), ("omega", (6,)), ("alpha", (6,)))
            )
        )


def _arrays(profiles) -> DriveProfiles:
    """The four arrays of anything with ``t``, ``theta``, ``omega``, ``alpha``, as floats, shapes checked."""
    t = np.asarray(profiles.t, dtype=float)
    rest = [np.asarray(getattr(profiles, name), dtype=float) for name in ("theta", "omega", "alpha")]
    if t.ndim != 1 or any(a.shape != (len(t), 6) for a in rest):
        raise ValueError(
            f"expected t of shape (n,) and theta, omega, alpha of shape (n, 6), got {t.shape} and "
            f"{[a.shape for a in rest]}"
        )
    return DriveProfiles(t, *rest)


def _thin(n: int, most: int) -> slice:
    return slice(None, None, max(1, int(np.ceil(n / most))))


def plot_path_in_workspace(
    positions,
    zone=None,
    path: str | Path | None = None,
    *,
    title: str = "Task path in the operating area zone",
):
    """The task path in 3D inside the operating area zone (paper Fig. 7).

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Platform-centre positions along the path [mm].
    zone : ZoneResult, optional
        Anything with ``x`` (nx,), ``y`` (ny,) [mm] and ``z_min``, ``z_max``
        (nx, ny) [mm, NaN outside] (:func:`rss_plan.analysis.workspace.operating_zone`):
        its lower and upper bound surfaces are drawn, see-through.
    path : str or Path, optional
        Where to save the PNG; the figure is returned open when None.
    title : str

    Returns
    -------
    Path or matplotlib Figure

    Examples
    --------
    >>> import tempfile
    >>> s = np.linspace(1, 20, 50)
    >>> spiral = np.column_stack([30 * np.sin(0.4 * s), 30 * np.cos(0.4 * s), 1.5 * s + 225])
    >>> plot_path_in_workspace(spiral, path=Path(tempfile.mkdtemp()) / "p.png").suffix
    '.png'
    """
    positions = np.asarray(positions, dtype=float)
    fig, ax = _axes_3d((8, 6.5))
    if zone is not None:
        ix, iy = _thin(len(zone.x), 70), _thin(len(zone.y), 70)
        gx, gy = np.meshgrid(np.asarray(zone.x)[ix], np.asarray(zone.y)[iy], indexing="ij")
        for surface, color, label in (
            (zone.z_max, "tab:blue", "upper bound"),
            (zone.z_min, "tab:green", "lower bound"),
        ):
            z = np.asarray(surface, dtype=float)[ix, iy]
            ax.plot_surface(
                gx,
                gy,
                np.ma.masked_invalid(z),
                color=color,
                alpha=0.12,
                linewidth=0,
                antialiased=False,
                label=label,
            )
            ax.plot_wireframe(
                gx, gy, np.ma.masked_invalid(z), color=color, alpha=0.25, linewidth=0.3, rstride=6, cstride=6
            )
    ax.plot(
        positions[:, 0], positions[:, 1], positions[:, 2], color="tab:red", linewidth=2.5, label="task path"
    )
    ax.scatter(*positions[0], color="black", s=30, label="start")
    ax.scatter(*positions[-1], color="tab:red", marker="s", s=30, label="end")
    _finish_3d(ax, title)
    return _save_or_return(fig, path)


def plot_angles_along_path(
    s, theta, path: str | Path | None = None, *, drive_limits=None, title: str = "Drive angles along the path"
):
    """Drive angles against the path parameter (paper Fig. 8).

    Parameters
    ----------
    s : array_like, shape (n,)
        Path parameter.
    theta : array_like, shape (n, 6)
        Drive angles [rad] (drawn in degrees).
    path : str or Path, optional
        Where to save the PNG; the figure is returned open when None.
    drive_limits : array_like, shape (6, 2), optional
        Drive range [rad], drawn dashed where it lies near the curves.
    title : str

    Returns
    -------
    Path or matplotlib Figure

    Examples
    --------
    >>> fig = plot_angles_along_path(np.linspace(0, 1, 5), np.zeros((5, 6)))
    >>> len(fig.axes[0].lines); plt.close(fig)
    6
    """
    s, theta = np.asarray(s, dtype=float), np.degrees(np.asarray(theta, dtype=float))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i in range(theta.shape[1]):
        ax.plot(s, theta[:, i], color=_COLORS[i], label=f"theta_{i + 1}")
    if drive_limits is not None:
        _limit_lines(ax, np.degrees(np.asarray(drive_limits, dtype=float)), theta)
    ax.set_xlabel("path parameter s")
    ax.set_ylabel("drive angle [deg]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(ncol=6, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.15))
    return _save_or_return(fig, path)


def _limit_lines(ax, limits: np.ndarray, values: np.ndarray) -> None:
    """Dashed lines at the distinct lower and upper limits (only those near the data, for angles)."""
    span = np.ptp(values) if values.size else 1.0
    lo, hi = values.min(), values.max()
    for v in np.unique(np.round(limits.ravel(), 9)):
        if lo - 1.5 * span <= v <= hi + 1.5 * span:
            ax.axhline(v, color="black", linestyle="--", linewidth=1.0, alpha=0.7)


def plot_drive_profiles(
    profiles,
    limits,
    path: str | Path | None = None,
    *,
    drive_limits=None,
    jerk: bool = False,
    title: str = "Drive profiles",
):
    """Angle, velocity and acceleration (and jerk) of each drive against time, limits dashed.

    Parameters
    ----------
    profiles : DriveProfiles or TrajectoryResult
        Anything with ``t`` (n,) [s] and ``theta``, ``omega``, ``alpha``
        (n, 6) [rad], [rad/s], [rad/s^2].
    limits : MotionLimits
        Velocity, acceleration and jerk limits, drawn at +-limit.
    path : str or Path, optional
        Where to save the PNG; the figure is returned open when None.
    drive_limits : array_like, shape (6, 2), optional
        Drive range [rad], drawn on the angle panel when near the curves.
    jerk : bool
        Add a panel with the jerk from the sample differences [rad/s^3].
    title : str

    Returns
    -------
    Path or matplotlib Figure

    Raises
    ------
    ValueError
        Profiles of mismatched shapes.

    Examples
    --------
    >>> from rss_plan import MotionLimits
    >>> t, z = np.linspace(0, 1, 11), np.zeros((11, 6))
    >>> fig = plot_drive_profiles(DriveProfiles(t, z, z, z), MotionLimits(2.0, 20.0, 400.0), jerk=True)
    >>> len(fig.axes); plt.close(fig)
    4
    """
    t, theta, omega, alpha = _arrays(profiles)
    rows = [
        ("angle [rad]", theta, None),
        ("velocity [rad/s]", omega, np.asarray(limits.velocity)),
        ("acceleration [rad/s$^2$]", alpha, np.asarray(limits.acceleration)),
    ]
    if jerk:
        dt = np.diff(t)
        rows.append(("jerk [rad/s$^3$]", np.diff(rows[2][1], axis=0) / dt[:, None], np.asarray(limits.jerk)))
    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 2.4 * len(rows) + 0.6), sharex=True)
    for ax, (label, values, limit) in zip(axes, rows):
        time = t if len(values) == len(t) else 0.5 * (t[1:] + t[:-1])
        for i in range(values.shape[1]):
            ax.plot(time, values[:, i], color=_COLORS[i], linewidth=1.0, label=f"drive {i + 1}")
        if limit is not None:
            for v in np.unique(limit[np.isfinite(limit)]):
                ax.axhline(v, color="black", linestyle="--", linewidth=1.0)
                ax.axhline(-v, color="black", linestyle="--", linewidth=1.0)
        elif drive_limits is not None:
            _limit_lines(ax, np.asarray(drive_limits, dtype=float), values)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(ncol=6, fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.12))
    fig.tight_layout()
    return _save_or_return(fig, path)


def trajectory_figures(
    result, platform, out_dir: str | Path, *, zone=None, name: str = "trajectory"
) -> list[Path]:
    """The three figures of a :class:`rss_plan.planning.timing.optimal.TrajectoryResult`, as PNG files.

    Parameters
    ----------
    result : TrajectoryResult
    platform : Platform
        For the drive range.
    out_dir : str or Path
        Folder for ``NAME_path.png``, ``NAME_angles.png``, ``NAME_profiles.png``.
    zone : ZoneResult, optional
        Drawn around the path (see :func:`plot_path_in_workspace`).
    name : str
        File name prefix.

    Returns
    -------
    list of Path

    Examples
    --------
    >>> import tempfile
    >>> from rss_plan import MotionLimits, Platform
    >>> from rss_plan.paths import LinePath
    >>> from rss_plan.planning.timing.optimal import plan_trajectory
    >>> r = plan_trajectory(Platform.paper(), LinePath([0, 0, 240], [20, 0, 245]),
    ...                     MotionLimits(2.0, 20.0, 400.0))
    >>> [p.name for p in trajectory_figures(r, Platform.paper(), tempfile.mkdtemp(), name="line")]
    ['line_path.png', 'line_angles.png', 'line_profiles.png']
    """
    out_dir = Path(out_dir)
    jerk = result.status.value == "jerk-limited"
    return [
        plot_path_in_workspace(
            result.position,
            zone,
            out_dir / f"{name}_path.png",
            title=f"{name}: task path in the operating area zone",
        ),
        plot_angles_along_path(
            result.s,
            result.theta,
            out_dir / f"{name}_angles.png",
            drive_limits=platform.drive_limits,
            title=f"{name}: drive angles along the path",
        ),
        plot_drive_profiles(
            result,
            result.limits,
            out_dir / f"{name}_profiles.png",
            drive_limits=platform.drive_limits,
            jerk=jerk,
            title=f"{name}: {result.status.value}, {result.duration:.3f} s",
        ),
    ]
