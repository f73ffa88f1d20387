"""Figure of a cueing run: what the vehicle did against what the platform gave, per axis."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import plt, save

__all__ = ["cueing_figure"]


def cueing_figure(result, felt, path: str | Path, title: str = "motion cueing") -> Path:
    """Vehicle against platform: specific force x, y, z and angular velocity x, y, z, and the limiter's scale.

    Parameters
    ----------
    result : rss_plan.cueing.CueResult
    felt : rss_plan.cueing.FeltMotion
    path : str or Path
        The PNG written.
    title : str

    Returns
    -------
    Path
    """
    t = result.t
    fig, axes = plt.subplots(7, 1, figsize=(10, 14), sharex=True)
    names = ("f_x", "f_y", "f_z")
    for i in range(3):
        ax = axes[i]
        ax.plot(t, felt.vehicle_force[:, i], color="0.4", lw=1.0, label="vehicle")
        ax.plot(t, felt.platform_force[:, i], color="tab:blue", lw=1.0, label="platform")
        ax.set_ylabel(f"{names[i]} [m/s²]")
        ax.text(0.01, 0.85, f"RMSE {felt.force_rmse[i]:.3g} m/s²", transform=ax.transAxes, fontsize=8)
    for i in range(3):
        ax = axes[3 + i]
        ax.plot(t, np.degrees(felt.vehicle_rate[:, i]), color="0.4", lw=1.0, label="vehicle")
        ax.plot(t, np.degrees(felt.platform_rate[:, i]), color="tab:orange", lw=1.0, label="platform")
        ax.set_ylabel(f"ω_{'xyz'[i]} [deg/s]")
        ax.text(
            0.01, 0.85, f"RMSE {np.degrees(felt.rate_rmse[i]):.3g} deg/s", transform=ax.transAxes, fontsize=8
        )
    axes[0].legend(loc="upper right", fontsize=8)
    axes[3].legend(loc="upper right", fontsize=8)
    axes[6].plot(t, result.scale, color="tab:red", lw=1.0)
    axes[6].set_ylim(-0.05, 1.05)
    axes[6].set_ylabel("limiter scale")
    axes[6].set_xlabel("telemetry time [s]")
    axes[6].text(
        0.01,
        0.1,
        f"limited {100 * felt.limited_fraction:.1f} % of samples; peak tilt rate "
        f"{np.degrees(felt.peak_tilt_rate):.3g} deg/s",
        transform=axes[6].transAxes,
        fontsize=8,
    )
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return save(fig, path)
