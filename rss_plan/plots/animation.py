"""An animated GIF of the rig along a trajectory (matplotlib animation, Pillow writer).

For places an HTML file does not go (a README, a chat, a slide). The rig is
the one of :mod:`rss_plan.rigs.scene` (and of the 3D viewer :mod:`rss_plan.plots.view`):
drives, cranks and rods coloured by their closeness to a limit, the platform,
and the task path. A trajectory longer than :attr:`GifOptions.max_seconds`
plays faster than real time; the title says how much.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.animation import PillowWriter
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from ..rigs.scene import check_trajectory, closeness_colours, decimate, leg_closeness, rig_geometry
from ._figure import plt

__all__ = ["GifOptions", "rig_animation"]


@dataclass(frozen=True)
class GifOptions:
    """How an animated GIF is drawn: its frame rate, longest playing time and picture size.

    Parameters
    ----------
    fps : float
        Frames per second of the GIF, > 0.
    max_seconds : float
        Longest playing time [s], > 0; a longer trajectory is sped up to fit.
    size : (float, float)
        Figure size [inch], both > 0.
    dpi : int
        Dots per inch, > 0 (400 x 336 pixels at the defaults).

    Raises
    ------
    ValueError
        A value that is not finite and positive.

    Examples
    --------
    >>> GifOptions(fps=10).max_seconds
    6.0
    """

    fps: float = 15.0
    max_seconds: float = 6.0
    size: tuple[float, float] = (5.0, 4.2)
    dpi: int = 80

    def __post_init__(self):
        fps, seconds, dpi = float(self.fps), float(self.max_seconds), self.dpi
        if not (np.isfinite(fps) and fps > 0 and np.isfinite(seconds) and seconds > 0):
            raise ValueError(f"expected fps > 0 and max_seconds > 0, got {self.fps} and {self.max_seconds}")
        size = np.asarray(self.size, dtype=float)
        if size.shape != (2,) or not (np.isfinite(size).all() and (size > 0).all()):
            raise ValueError(f"expected a figure size (width, height) > 0 [inch], got {self.size!r}")
        if isinstance(dpi, bool) or not isinstance(dpi, (int, np.integer)) or dpi <= 0:
            raise ValueError(f"expected a whole number of dots per inch > 0, got {dpi!r}")
        object.__setattr__(self, "fps", fps)
        object.__setattr__(self, "max_seconds", seconds)
        object.__setattr__(self, "size", (float(size[0]), float(size[1])))
        object.__setattr__(self, "dpi", int(dpi))


def rig_animation(
    platform,
    trajectory,
    out: str | Path,
    *,
    path=None,
    gif: GifOptions = GifOptions(),
    title: str | None = None,
) -> Path:
    """Write an animated GIF of the rig moving along a trajectory.

    Parameters
    ----------
    platform : Platform
    trajectory : object
        With ``t`` (n,) [s], ``position`` (n, 3) [mm], ``orientation`` (n, 3)
        [rad] and ``theta`` (n, 6) [rad]; checked by
        :func:`rss_plan.rigs.scene.check_trajectory`.
    out : str or Path
        The GIF file; its folder is created.
    path : array_like, shape (m, 3), optional
        A task path to draw [mm].
    gif : GifOptions
        Frame rate, longest playing time and picture size.
    title : str, optional
        Name in the title; default the platform's name.

    Returns
    -------
    Path

    Raises
    ------
    ProblemFileError
        A trajectory that :func:`rss_plan.rigs.scene.check_trajectory` refuses.

    Examples
    --------
    >>> import tempfile
    >>> from types import SimpleNamespace
    >>> from rss_plan import Platform, ik
    >>> p = Platform.paper()
    >>> z = np.linspace(240.0, 260.0, 11)[:, None]
    >>> pos = np.hstack([0 * z, 0 * z, z])
    >>> tr = SimpleNamespace(t=np.linspace(0.0, 0.2, 11), position=pos, orientation=0 * pos,
    ...                      theta=ik(p, pos).theta)
    >>> rig_animation(p, tr, Path(tempfile.mkdtemp()) / "rig.gif", gif=GifOptions(fps=10)).suffix
    '.gif'
    """
    fps, max_seconds = gif.fps, gif.max_seconds
    poses = check_trajectory(platform, trajectory)
    duration = float(poses.t[-1] - poses.t[0])
    chosen = decimate(poses.t, max(2, int(fps * max_seconds) + 1), fps)
    k = chosen.index
    theta, position, rpy = poses.theta[k], poses.position[k], poses.orientation[k]
    rig = rig_geometry(platform, theta, position, rpy)
    colours = closeness_colours(leg_closeness(platform, theta, position, rpy))
    if duration <= max_seconds:  # each frame shows for the real time between its samples
        rate, pace = 1.0 / chosen.frame_seconds, "real time"
    else:
        rate, pace = fps, f"{chosen.frame_seconds * fps:.2g} x real time"
    name = title or platform.name

    fig = plt.figure(figsize=gif.size)
    ax = fig.add_subplot(projection="3d")
    base = rig.base_joints
    ax.plot(*rig.base_outline.T, color="0.35", lw=1.2)
    for i in range(6):
        ax.plot([base[i, 0]] * 2, [base[i, 1]] * 2, [0.0, base[i, 2]], color="0.55", lw=1.2)
        ax.plot(*rig.shaft_ends[i].T, color="0.1", lw=3.0)
        ax.text(*rig.label_points[i], str(i + 1), fontsize=8)
    if path is not None:
        ax.plot(*np.asarray(path, dtype=float).T, color="0.2", lw=1.0)
    legs = [ax.plot([], [], [], lw=2.5, marker="o", markersize=2.5)[0] for _ in range(6)]
    plate = Poly3DCollection([rig.platform_joints[0]], facecolor="#4a78b5", edgecolor="#1a3d6d", alpha=0.5)
    ax.add_collection3d(plate)
    every = np.concatenate(
        [rig.base_outline, rig.crank_tips.reshape(-1, 3), rig.platform_joints.reshape(-1, 3)]
    )
    lo, hi = every.min(axis=0), every.max(axis=0)
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(0.0, hi[2]))
    ax.set_box_aspect(hi - [lo[0], lo[1], 0.0])
    ax.view_init(elev=22, azim=-50)
    ax.set_axis_off()  # the base disc gives the scale; axis ticks would triple the drawing time
    fig.subplots_adjust(0, 0, 1, 0.9)
    heading = fig.suptitle("", fontsize=8)

    def draw(f):
        for i, line in enumerate(legs):
            pts = np.stack([base[i], rig.crank_tips[f, i], rig.platform_joints[f, i]])
            line.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
            line.set_color(colours[f, i])
        plate.set_verts([rig.platform_joints[f]])
        heading.set_text(
            f"{name}: t = {poses.t[k[f]] - poses.t[0]:.2f} of {duration:.2f} s ({pace})\ntheta = ("
            + ", ".join(f"{v:.0f}" for v in np.degrees(theta[f]))
            + ") deg"
        )

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = PillowWriter(fps=rate)
    with writer.saving(fig, out, gif.dpi):  # one draw per frame (FuncAnimation.save draws each frame twice)
        for f in range(len(k)):
            draw(f)
            writer.grab_frame()
    plt.close(fig)
    return out
