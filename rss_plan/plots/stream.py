"""Figures of a streamed response: drive angles, rates, accelerations and jerk against their limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._figure import _save_or_return, plt
from .trajectory import _arrays

__all__ = ["plot_stream"]


def plot_stream(
    profiles,
    *,
    limits,
    drive_limits,
    targets=None,
    rejected=None,
    stops=None,
    title: str = "streamed response",
    path: str | Path | None = None,
):
    """Four panels over time: theta (with targets), omega, alpha and jerk, each with its limits.

    Parameters
    ----------
    profiles : DriveProfiles
        The setpoints' times ``t`` (n,) [s] and drive angles ``theta`` [rad],
        rates ``omega`` [rad/s], accelerations ``alpha`` [rad/s^2], each (n, 6)
        (:meth:`rss_plan.plots.trajectory.DriveProfiles.from_setpoints`).
    limits : MotionLimits
        Drawn as dashed bands.
    drive_limits : array_like, shape (6, 2)
        Drive range [rad], drawn on the theta panel.
    targets : tuple (times (m,), thetas (m, 6)), optional
        Accepted targets, drawn as markers at the time they were accepted.
    rejected : array_like, shape (k,), optional
        Times [s] of rejected targets, drawn as red ticks.
    stops : array_like, shape (q,), optional
        Times [s] at which a stop began.
    title : str
    path : str or Path, optional
        Save the PNG there.

    Returns
    -------
    Figure or Path
        The saved path when ``path`` is given, else the figure.

    Raises
    ------
    ValueError
        Profiles of mismatched shapes.

    Examples
    --------
    >>> from rss_plan import MotionLimits
    >>> from rss_plan.plots.trajectory import DriveProfiles
    >>> t = np.arange(5) * 1e-3
    >>> z = np.zeros((5, 6))
    >>> fig = plot_stream(DriveProfiles(t, z, z, z), limits=MotionLimits(2, 20, 400),
    ...                   drive_limits=np.tile([-1.6, 1.6], (6, 1)))
    >>> len(fig.axes)
    4
    """
    t, theta, omega, alpha = _arrays(profiles)
    drive_limits = np.asarray(drive_limits, dtype=float)
    jerk_t = 0.5 * (t[1:] + t[:-1]) if len(t) > 1 else t[:0]
    jerk = np.diff(alpha, axis=0) / np.diff(t)[:, None] if len(t) > 1 else np.zeros((0, 6))
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    panels = (
        (axes[0], t, np.degrees(theta), "theta [deg]", None),
        (axes[1], t, omega, "omega [rad/s]", limits.velocity),
        (axes[2], t, alpha, "alpha [rad/s$^2$]", limits.acceleration),
        (
            axes[3],
            jerk_t,
            np.abs(jerk).max(axis=1, initial=0.0)[:, None],
            "max |jerk| [rad/s$^3$]",
            limits.jerk,
        ),
    )
    for ax, x, y, label, limit in panels:
        for i in range(y.shape[1]):
            ax.plot(x, y[:, i], color=colours[i % len(colours)], lw=1.2, label=f"drive {i + 1}")
        if limit is not None and np.isfinite(limit).all():
            top = float(np.max(limit))
            ax.axhline(top, color="k", ls="--", lw=0.8)
            if ax is not axes[3]:  # the jerk panel shows the largest magnitude only
                ax.axhline(-top, color="k", ls="--", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    ax = axes[0]
    lo, hi = np.degrees(drive_limits[:, 0].min()), np.degrees(drive_limits[:, 1].max())
    span = np.degrees(theta).max() - np.degrees(theta).min() if len(theta) else 1.0
    for value in (lo, hi):
        if np.degrees(theta).min() - span <= value <= np.degrees(theta).max() + span:
            ax.axhline(value, color="k", ls="--", lw=0.8)
    if targets is not None:
        tt, th = (np.asarray(a, dtype=float) for a in targets)
        for i in range(6):
            ax.plot(
                tt,
                np.degrees(th[:, i]),
                ls="none",
                marker="o",
                ms=3,
                color=colours[i % len(colours)],
                alpha=0.6,
            )
    for times, colour, name in ((rejected, "tab:red", "rejected target"), (stops, "0.3", "stop")):
        if times is not None and len(times):
            for k, x in enumerate(times):
                for a in axes:
                    a.axvline(
                        x, color=colour, lw=0.8, alpha=0.6, label=name if (k == 0 and a is axes[0]) else None
                    )
    axes[0].legend(loc="upper right", fontsize=7, ncol=4)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(title)
    fig.tight_layout()
    return _save_or_return(fig, path)
