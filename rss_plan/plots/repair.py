"""Figures of a path repair: task and repaired path in the zone, deviation per sample, drive angles.

They draw a :class:`~rss_plan.planning.repair.RepairResult` and the
:class:`~rss_plan.planning.repair.figure_data.RepairFigureData` computed for it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._figure import _axes_3d, _finish_3d, _save_or_return, plt

__all__ = ["plot_repair_paths", "plot_repair_deviation", "plot_repair_angles", "repair_figures"]


def plot_repair_paths(result, data, path: str | Path | None = None, *, title: str = "Task and repaired path"):
    """Task and repaired path in 3D with the zone's bound surfaces around them.

    Parameters
    ----------
    result : RepairResult
    data : RepairFigureData
        The zone and the feasible task samples
        (:func:`rss_plan.planning.repair.figure_data.repair_figure_data`).
    path : str or Path, optional
        Where to save the PNG; the figure is returned open when None.
    title : str

    Returns
    -------
    Path or matplotlib Figure

    Examples
    --------
    >>> import tempfile
    >>> from rss_plan import Platform
    >>> from rss_plan.planning.repair import RepairSpec
    >>> from rss_plan.planning.repair import repair_poses
    >>> from rss_plan.planning.repair.figure_data import repair_figure_data
    >>> z = np.linspace(270.0, 295.0, 6)
    >>> r = repair_poses(Platform.paper(), np.stack([z - 270, 0 * z, z], axis=1),
    ...                  spec=RepairSpec(free=("z",), fixed_endpoints=False), interpolate=False)
    >>> data = repair_figure_data(r, Platform.paper(), step=5.0)
    >>> plot_repair_paths(r, data, Path(tempfile.mkdtemp()) / "p.png").suffix
    '.png'
    """
    from .workspace import draw_workspace_bounds

    task = np.asarray(result.task_positions)
    done = np.asarray(result.last_positions)
    orientation = np.asarray(data.orientation)
    fig, ax = _axes_3d((8.5, 6.5))
    draw_workspace_bounds(ax, data.zone, refined=False, alpha=0.18, color="tab:gray")
    ax.plot(*task.T, color="tab:red", linestyle="--", linewidth=1.8, label="task")
    bad = ~np.asarray(data.task_feasible)
    if bad.any():
        ax.scatter(*task[bad].T, color="tab:red", marker="x", s=14, label="infeasible task samples")
    label = "repaired" if result.repaired else "last iterate (no repair)"
    ax.plot(*done.T, color="tab:blue", linewidth=2.2, label=label)
    rpy = np.degrees(orientation).round(1).tolist()
    _finish_3d(ax, f"{title}\n(zone bounds in grey, at roll/pitch/yaw {rpy} deg)", fontsize=10)
    return _save_or_return(fig, path)


def plot_repair_deviation(result, path: str | Path | None = None, *, title: str = "Deviation from the task"):
    """Position deviation [mm] (and orientation deviation [deg]) of each sample.

    Parameters
    ----------
    result : RepairResult
    path : str or Path, optional
        Where to save the PNG; the figure is returned open when None.
    title : str

    Returns
    -------
    Path or matplotlib Figure

    Examples
    --------
    >>> from rss_plan import Platform
    >>> from rss_plan.planning.repair import repair_poses
    >>> z = np.linspace(250.0, 290.0, 5)
    >>> r = repair_poses(Platform.paper(), np.stack([0 * z, 0 * z, z], axis=1), interpolate=False)
    >>> plot_repair_deviation(r).axes[0].get_ylabel()
    'position deviation [mm]'
    """
    k = np.arange(len(result.s))
    fig, ax = plt.subplots(figsize=(8, 3.8))
    ax.plot(
        k,
        result.deviation_mm,
        color="tab:blue",
        marker=".",
        markersize=3,
        linewidth=1.2,
        label="position [mm]",
    )
    ax.set_xlabel("sample (waypoint) index")
    ax.set_ylabel("position deviation [mm]")
    ax.grid(alpha=0.3)
    odev = np.degrees(np.asarray(result.orientation_deviation))
    handles, labels = ax.get_legend_handles_labels()
    if odev.max() > 1e-9:
        ax2 = ax.twinx()
        ax2.plot(k, odev, color="tab:orange", linewidth=1.0, label="orientation [deg]")
        ax2.set_ylabel("orientation deviation [deg]")
        h2, l2 = ax2.get_legend_handles_labels()
        handles, labels = handles + h2, labels + l2
    ax.legend(handles, labels, loc="upper left", fontsize=8)
    ax.set_title(
        f"{title}: max {result.max_deviation_mm:.3g} mm, mean {result.mean_deviation_mm:.3g} mm", fontsize=10
    )
    return _save_or_return(fig, path)


def plot_repair_angles(
    result, data, path: str | Path | None = None, *, margin: float = 0.0, title: str = "Drive angles"
):
    """Drive angles of the task (IK; gaps where a leg cannot close) and of the repaired path, with the range.

    Parameters
    ----------
    result : RepairResult
    data : RepairFigureData
        The IK of the task and of the last iterate, and the drive range.
    path : str or Path, optional
        Where to save the PNG; the figure is returned open when None.
    margin : float
        Drive margin [rad]: the range less it is drawn dotted.
    title : str

    Returns
    -------
    Path or matplotlib Figure

    Examples
    --------
    >>> from rss_plan import Platform
    >>> from rss_plan.planning.repair import repair_poses
    >>> z = np.linspace(250.0, 290.0, 5)
    >>> from rss_plan.planning.repair.figure_data import repair_figure_data
    >>> r = repair_poses(Platform.paper(), np.stack([0 * z, 0 * z, z], axis=1), interpolate=False)
    >>> len(plot_repair_angles(r, repair_figure_data(r, Platform.paper(), step=5.0)).axes)
    6
    """
    k = np.arange(len(result.s))
    task = np.degrees(data.task_theta)
    done = np.degrees(data.last_theta)
    limits = np.degrees(data.drive_limits)
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.8), sharex=True, sharey=True)
    for i, ax in enumerate(axes.ravel()):
        ax.plot(k, task[:, i], color="tab:red", linestyle="--", linewidth=1.2, label="task")
        ax.plot(
            k,
            done[:, i],
            color="tab:blue",
            linewidth=1.4,
            label="repaired" if result.repaired else "last iterate",
        )
        for j, v in enumerate(limits[i]):
            ax.axhline(v, color="black", linewidth=0.9, label="drive range" if j == 0 else None)
            if margin > 0:
                inner = v + (np.degrees(margin) if j == 0 else -np.degrees(margin))
                ax.axhline(
                    inner,
                    color="black",
                    linestyle=":",
                    linewidth=0.9,
                    label="range less margin" if j == 0 else None,
                )
        ax.set_title(f"drive {i + 1}", fontsize=9)
        ax.grid(alpha=0.3)
        if i % 3 == 0:
            ax.set_ylabel("theta [deg]")
        if i >= 3:
            ax.set_xlabel("sample index")
    axes[0, 0].legend(fontsize=7, loc="best")
    pad = 0.08 * (limits.max() - limits.min())
    axes[0, 0].set_ylim(limits.min() - pad, limits.max() + pad)
    fig.suptitle(title)
    fig.tight_layout()
    return _save_or_return(fig, path)


def repair_figures(
    result, data, out_dir: str | Path, *, name: str = "repair", margin: float = 0.0
) -> list[Path]:
    """Write the three figures of a repair into ``out_dir``; returns their paths.

    Parameters
    ----------
    result : RepairResult
    data : RepairFigureData
    out_dir : str or Path
    name : str
        File-name prefix.
    margin : float
        Drive margin [rad], drawn in the angle figure.

    Returns
    -------
    list of Path

    Examples
    --------
    >>> import tempfile
    >>> from rss_plan import Platform
    >>> from rss_plan.planning.repair import repair_poses
    >>> z = np.linspace(250.0, 290.0, 5)
    >>> from rss_plan.planning.repair.figure_data import repair_figure_data
    >>> r = repair_poses(Platform.paper(), np.stack([0 * z, 0 * z, z], axis=1), interpolate=False)
    >>> data = repair_figure_data(r, Platform.paper(), step=5.0)
    >>> [p.name for p in repair_figures(r, data, tempfile.mkdtemp(), name="axis")]
    ['axis_repair_paths.png', 'axis_repair_deviation.png', 'axis_repair_angles.png']
    """
    out = Path(out_dir)
    return [
        plot_repair_paths(
            result, data, out / f"{name}_repair_paths.png", title=f"{name}: task and repaired path"
        ),
        plot_repair_deviation(result, out / f"{name}_repair_deviation.png", title=f"{name}: deviation"),
        plot_repair_angles(
            result, data, out / f"{name}_repair_angles.png", margin=margin, title=f"{name}: drive angles"
        ),
    ]
