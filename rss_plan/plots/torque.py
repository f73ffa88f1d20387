"""Figures of drive torques: the holding-torque map over the operating zone, and torques along a trajectory.

The figures draw what they are given: a :class:`rss_plan.dynamics.TorqueMap`,
or time series of torques. Torques are in N·m, lengths in mm.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.ticker import MaxNLocator

from ._figure import plt, save

__all__ = ["torque_map_figure", "torque_series_figure", "simulation_figures"]

_CMAP = "magma_r"


def torque_map_figure(tmap, path: str | Path, z: float | None = None, *, title: str | None = None) -> Path:
    """Holding torque over the zone, like the paper's Figs. 5-6: worst |τ|/limit per column and on one layer.

    Parameters
    ----------
    tmap : TorqueMap
    path : str or Path
        PNG to write.
    z : float, optional
        Height of the right panel's layer [mm] (default: the grid's middle).
    title : str, optional
        Figure title (default: the payload mass and the limit).

    Returns
    -------
    Path
    """
    zone = tmap.zone
    if z is None:
        z = float(zone.z[len(zone.z) // 2])
    k = zone.z_index(z)
    panels = (
        (tmap.column_ratio, "worst over each column's heights"),
        (tmap.slice_ratio(z), f"at z = {zone.z[k]:g} mm"),
    )
    finite = tmap.ratio[np.isfinite(tmap.ratio)]
    top = max(1.05, float(finite.max())) if finite.size else 1.05
    levels = MaxNLocator(20).tick_values(0.0, top)
    fig, axes = plt.subplots(1, 2, figsize=(11.5, 5.0), constrained_layout=True)
    filled = None
    for ax, (data, label) in zip(axes, panels):
        if np.isfinite(data).any():
            filled = ax.contourf(zone.x, zone.y, data.T, levels=levels, cmap=_CMAP)
            if np.nanmin(data) <= 1.0 <= np.nanmax(data):
                line = ax.contour(zone.x, zone.y, data.T, levels=[1.0], colors="tab:cyan", linewidths=1.6)
                ax.clabel(line, fmt="limit", fontsize=8)
        ax.set_xlim(zone.x[0], zone.x[-1])
        ax.set_ylim(zone.y[0], zone.y[-1])
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_title(f"worst holding torque / limit, {label}", fontsize=10)
    if filled is not None:
        fig.colorbar(filled, ax=list(axes), shrink=0.85, label="max_i |τ_i| / limit_i  (≤ 1: torque zone)")
    limit = tmap.limit
    limit_text = (
        f"{limit[0]:.3g} N·m"
        if np.ptp(limit) == 0
        else "per drive " + ", ".join(f"{v:.3g}" for v in limit) + " N·m"
    )
    fig.suptitle(
        title
        or (
            f"Holding torque over the operating zone: payload {tmap.payload_mass:g} kg, limit {limit_text}; "
            f"torque zone {100 * tmap.fraction_of_zone:.1f} % of the zone"
        ),
        fontsize=11,
    )
    return save(fig, path)


def torque_series_figure(
    t,
    torque,
    path: str | Path,
    *,
    reference=None,
    limit=None,
    labels=("planned", "reference"),
    title: str = "Drive torques",
) -> Path:
    """Drive torques over time, optionally against a reference (e.g. a simulation) and the limits.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s].
    torque : array_like, shape (n, 6)
        Torques [N·m].
    path : str or Path
        PNG to write.
    reference : array_like, shape (n, 6), optional
        Torques to draw beside them, dashed [N·m].
    limit : array_like, shape (6,), optional
        ± limits drawn as dotted lines [N·m].
    labels : (str, str)
        Legend names of ``torque`` and ``reference``.
    title : str

    Returns
    -------
    Path
    """
    t = np.asarray(t)
    torque = np.asarray(torque)
    fig, axes = plt.subplots(2, 3, figsize=(12, 6), sharex=True, constrained_layout=True)
    for i, ax in enumerate(axes.ravel()):
        ax.plot(t, torque[:, i], color="tab:blue", lw=1.2, label=labels[0])
        if reference is not None:
            ax.plot(t, np.asarray(reference)[:, i], color="tab:orange", lw=1.0, ls="--", label=labels[1])
        if limit is not None:
            for sign in (1, -1):
                ax.axhline(sign * limit[i], color="tab:red", ls=":", lw=1.0)
        ax.set_title(f"drive {i + 1}", fontsize=9)
        ax.grid(alpha=0.3)
        if i % 3 == 0:
            ax.set_ylabel("τ [N·m]")
        if i >= 3:
            ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title, fontsize=11)
    return save(fig, path)


def simulation_figures(result, out_dir: str | Path, *, name: str = "trajectory", limit=None) -> list[Path]:
    """Figures of a MuJoCo playback: drive torques (MuJoCo against rss_plan) and the platform tracking error.

    Parameters
    ----------
    result : SimulationResult
        From :func:`rss_plan.dynamics.sim.simulate`.
    out_dir : str or Path
    name : str
        Prefix of the file names and title.
    limit : array_like, shape (6,), optional
        Torque limits to draw [N·m].

    Returns
    -------
    list of Path
    """
    out_dir = Path(out_dir)
    summary = result.summary()
    torques = torque_series_figure(
        result.t,
        result.model_torque,
        out_dir / f"{name}_sim_torques.png",
        reference=result.torque,
        limit=limit,
        labels=("rss_plan inverse dynamics", "MuJoCo actuator force"),
        title=(
            f"{name}: drive torques, MuJoCo against rss_plan (largest difference"
            f" {100 * summary['torque_error_ratio']:.2f} % of the {summary['peak_torque_nm']:.3f} N·m peak)"
        ),
    )
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True, constrained_layout=True)
    top.plot(result.t, result.position_error * 1e3, color="tab:blue")
    top.set_ylabel("|O - O_plan| [µm]")
    bottom.plot(result.t, np.degrees(result.orientation_error) * 3600, color="tab:green")
    bottom.set_ylabel("orientation error [arcsec]")
    bottom.set_xlabel("t [s]")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.suptitle(f"{name}: platform pose in MuJoCo against the plan", fontsize=11)
    return [torques, save(fig, out_dir / f"{name}_sim_tracking.png")]
