"""3D viewer: the rig, its path and its operating zone in one offline HTML file.

The only module of rss_plan that imports plotly (the ``view`` extra:
``pip install "rss_plan[view]"``); ``import rss_plan`` does not load it.

:func:`figure` draws, from rss_plan's own kinematics (:mod:`rss_plan.rigs.scene`):
the base disc, the six drives with their shaft axes, cranks A_i C_i, rods
C_i B_i and the platform B_1..B_6, legs numbered at their drives and coloured
from green (far from every limit) to red (at the drive range or the closure
limit C1, :func:`rss_plan.rigs.scene.leg_closeness`). Optional layers: a task path
with its violated stretches marked, a repaired path, and the operating zone at
one orientation as two translucent surfaces (its lowest and highest bounds,
:func:`zone_surfaces`) that one legend entry shows and hides.

Given a trajectory, the figure is an animation: at most
:data:`rss_plan.rigs.scene.MAX_FRAMES` (300) frames and at most
:data:`rss_plan.rigs.scene.MAX_FPS` (30) per second of trajectory time, evenly spaced
(:func:`rss_plan.rigs.scene.decimate`); play at real time (each frame lasts the real
time between its samples) or at a quarter of it, pause, and a time slider.
The title shows the current t and drive angles. A 10 s trajectory writes a
file of about 6 MB, most of it plotly.js itself.

:func:`write_html` writes one self-contained file, plotly.js embedded: it
opens without a network.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import plotly.graph_objects as go

from ..kinematics.core import ik, platform_joints_world
from ..platform.geometry import Platform
from ..rigs.scene import (
    MAX_FPS,
    MAX_FRAMES,
    check_trajectory,
    closeness_colours,
    decimate,
    leg_closeness,
    rig_geometry,
)

__all__ = [
    "ZoneSurfaces",
    "PathOverlay",
    "FrameCaps",
    "reach_box",
    "zone_surfaces",
    "figure",
    "write_html",
    "LEG_TRACE_NAMES",
    "DYNAMIC_TRACE_NAMES",
]

#: Names of the six leg traces, each the polyline A_i, C_i, B_i.
LEG_TRACE_NAMES: tuple[str, ...] = tuple(f"leg {i}" for i in range(1, 7))
#: Names of the traces an animation frame updates, in frame order.
DYNAMIC_TRACE_NAMES: tuple[str, ...] = (*LEG_TRACE_NAMES, "platform", "platform plate", "platform centre O")

_LEG_KEY = (
    "leg colour: green = at least 15 deg from the drive range<br>and 10 % of l1 + l2 from the closure limit"
    " (C1); red = at a limit"
)


class ZoneSurfaces(NamedTuple):
    """The operating area zone's bounds at one orientation, for drawing.

    Attributes
    ----------
    x, y : ndarray, shape (nx,), (ny,)
        Grid axes [mm].
    z_min, z_max : ndarray, shape (nx, ny)
        Lowest and highest feasible height of each column [mm]; NaN where the
        column holds no feasible point.
    orientation : ndarray, shape (3,)
        Roll, pitch, yaw of the zone [rad].
    """

    x: np.ndarray
    y: np.ndarray
    z_min: np.ndarray
    z_max: np.ndarray
    orientation: np.ndarray


@dataclass(frozen=True)
class FrameCaps:
    """Caps on an animation's frames (checked by :func:`rss_plan.rigs.scene.decimate`).

    Parameters
    ----------
    max_frames : int
        Most animation frames, at least 2.
    max_fps : float
        Most frames per second of trajectory time, > 0.
    """

    max_frames: int = MAX_FRAMES
    max_fps: float = MAX_FPS


class PathOverlay(NamedTuple):
    """A task path to draw, with the samples where it is infeasible.

    Attributes
    ----------
    positions : ndarray, shape (n, 3)
        Points of the path [mm], in order.
    violated : ndarray of bool, shape (n,) or None
        Points inside a violated stretch (drawn red); None for none.
    note : str
        Legend text of the violated stretches (which legs and conditions).
    """

    positions: np.ndarray
    violated: np.ndarray | None = None
    note: str = "violated stretches"


def _orientation3(orientation) -> np.ndarray:
    rpy = np.zeros(3) if orientation is None else np.asarray(orientation, dtype=float)
    if rpy.shape != (3,) or not np.isfinite(rpy).all():
        raise ValueError(f"expected a finite roll, pitch, yaw of shape (3,) [rad], got {rpy!r}")
    return rpy


def reach_box(platform: Platform, orientation=None) -> np.ndarray:
    """A box that holds every centre O the rig can reach at one orientation, above its drives.

    The intersection of the bounding boxes of the six balls
    ``|O + R B~_i - A_i| <= l1 + l2``, with its floor where the lowest
    platform joint is level with the highest drive axis (IK alone would also
    accept poses with the platform hanging below the drives).

    Parameters
    ----------
    platform : Platform
    orientation : array_like, shape (3,), optional
        Roll, pitch, yaw [rad]; default zero.

    Returns
    -------
    ndarray, shape (3, 2)
        ``[[x_lo, x_hi], [y_lo, y_hi], [z_lo, z_hi]]`` [mm].

    Examples
    --------
    >>> reach_box(Platform.paper())[2].round(1).tolist()
    [60.0, 296.0]
    """
    rpy = _orientation3(orientation)
    arms = platform_joints_world(platform, np.zeros(3), rpy)
    centres = np.asarray(platform.base_joints) - arms
    reach = float(np.max(platform.crank_lengths + platform.rod_lengths))
    lo, hi = centres.max(axis=0) - reach, centres.min(axis=0) + reach
    lo[2] = max(lo[2], float(np.max(platform.base_joints[:, 2]) - np.min(arms[:, 2])))
    return np.stack([lo, hi], axis=1)


def zone_surfaces(platform: Platform, orientation=None, *, box=None, points: int = 60) -> ZoneSurfaces:
    """The operating zone at a fixed orientation on a coarse grid, for :func:`figure`.

    Computed by rss_plan's workspace on a grid that covers ``box`` (from its
    lower corner; the longest side has ``points`` points); its bounds are
    refined to the zone's boundary.

    Parameters
    ----------
    platform : Platform
    orientation : array_like, shape (3,), optional
        Roll, pitch, yaw [rad]; default zero.
    box : array_like, shape (3, 2), optional
        x, y and z ranges of the grid [mm]; default :func:`reach_box`.
    points : int
        Grid points along the longest side of the box (at least 8).

    Returns
    -------
    ZoneSurfaces

    Raises
    ------
    ValueError
        A bad orientation or box, or fewer than 8 points.

    Examples
    --------
    >>> z = zone_surfaces(Platform.paper(), points=20)
    >>> bool(np.nanmax(z.z_max) > 250.0 > np.nanmin(z.z_min))
    True
    """
    from ..analysis.workspace import operating_zone as _zone_on_grid

    rpy = _orientation3(orientation)
    box = reach_box(platform, rpy) if box is None else np.asarray(box, dtype=float)
    if box.shape != (3, 2) or not np.isfinite(box).all() or not (box[:, 1] > box[:, 0]).all():
        raise ValueError(
            f"expected a box [[x_lo, x_hi], [y_lo, y_hi], [z_lo, z_hi]] with lo < hi [mm], got {box.tolist()}"
        )
    if int(points) < 8:
        raise ValueError(f"expected at least 8 grid points, got {points}")
    step = float(np.max(box[:, 1] - box[:, 0])) / (int(points) - 1)
    top = (
        box[:, 0] + np.ceil((box[:, 1] - box[:, 0]) / step - 1e-9) * step
    )  # the grid covers the box up to its roof
    zone = _zone_on_grid(platform, (box[0, 0], top[0]), (box[1, 0], top[1]), (box[2, 0], top[2]), step, rpy)
    return ZoneSurfaces(
        np.asarray(zone.x), np.asarray(zone.y), np.asarray(zone.z_min), np.asarray(zone.z_max), rpy
    )


def _xyz(points: np.ndarray) -> dict:
    return {"x": points[:, 0], "y": points[:, 1], "z": points[:, 2]}


def _segments(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Separate line segments for one trace: start, end, NaN (a gap) per segment."""
    gap = np.full_like(starts, np.nan)
    return np.stack([starts, ends, gap], axis=1).reshape(-1, 3)


def _static_traces(geometry, zone: ZoneSurfaces | None, path: PathOverlay | None, repair) -> list:
    base = geometry.base_joints
    traces = []
    if zone is not None:
        rpy = ", ".join(f"{v:.3g}" for v in np.degrees(zone.orientation))
        group = f"operating zone at roll, pitch, yaw = ({rpy}) deg<br>(click below to show / hide)"
        for k, (bound, name) in enumerate(((zone.z_max, "upper and lower"), (zone.z_min, "lower"))):
            traces.append(
                go.Surface(
                    x=zone.x,
                    y=zone.y,
                    z=np.asarray(bound).T,
                    name=f"operating zone: {name} bound",
                    legendgroup="zone",
                    showlegend=k == 0,
                    opacity=0.28,
                    showscale=False,
                    colorscale=[[0, "#7fa7d9"], [1, "#7fa7d9"]],
                    hoverinfo="skip",
                    legendgrouptitle_text=group if k == 0 else None,
                )
            )
    if path is not None:
        traces.append(
            go.Scatter3d(
                **_xyz(path.positions), mode="lines", name="task path", line={"color": "#333333", "width": 3}
            )
        )
        if path.violated is not None and np.any(path.violated):
            marked = np.where(np.asarray(path.violated)[:, None], path.positions, np.nan)
            traces.append(
                go.Scatter3d(
                    **_xyz(marked), mode="lines", name=path.note, line={"color": "#d62728", "width": 9}
                )
            )
    if repair is not None:
        traces.append(
            go.Scatter3d(
                **_xyz(repair), mode="lines", name="repaired path", line={"color": "#1f77b4", "width": 5}
            )
        )
    traces += [
        go.Scatter3d(
            **_xyz(geometry.base_outline),
            mode="lines",
            name="base",
            line={"color": "#555555", "width": 4},
            hoverinfo="skip",
        ),
        go.Scatter3d(
            **_xyz(_segments(base * [1, 1, 0], base)),
            mode="lines",
            name="drive supports",
            showlegend=False,
            line={"color": "#888888", "width": 5},
            hoverinfo="skip",
        ),
        go.Scatter3d(
            **_xyz(_segments(geometry.shaft_ends[:, 0], geometry.shaft_ends[:, 1])),
            mode="lines",
            name="drive shaft axes",
            line={"color": "#222222", "width": 12},
        ),
        go.Scatter3d(
            **_xyz(geometry.label_points),
            mode="text",
            text=[str(i) for i in range(1, 7)],
            name="leg numbers",
            showlegend=False,
            textfont={"size": 16, "color": "#000000"},
            hoverinfo="skip",
        ),
    ]
    return traces


def _dynamic_traces(geometry, colours: np.ndarray, k: int) -> list:
    """The legs, platform polygon, plate and centre of pose ``k``, in :data:`DYNAMIC_TRACE_NAMES` order."""
    tips, joints = geometry.crank_tips[k], geometry.platform_joints[k]
    traces = []
    for i in range(6):
        leg = np.stack([geometry.base_joints[i], tips[i], joints[i]])
        traces.append(
            go.Scatter3d(
                **_xyz(leg),
                mode="lines+markers",
                name=LEG_TRACE_NAMES[i],
                showlegend=False,
                line={"color": colours[k, i], "width": 8},
                marker={"size": [0, 4, 4], "color": colours[k, i]},
            )
        )
    ring = np.vstack([joints, joints[:1]])
    plate = np.vstack([joints.mean(axis=0), joints])
    fan = np.arange(1, 7)
    traces += [
        go.Scatter3d(**_xyz(ring), mode="lines", name="platform", line={"color": "#1a3d6d", "width": 6}),
        go.Mesh3d(
            **_xyz(plate),
            i=np.zeros(6, dtype=int),
            j=fan,
            k=np.roll(fan, -1),
            name="platform plate",
            color="#4a78b5",
            opacity=0.45,
            hoverinfo="skip",
            flatshading=True,
        ),
        go.Scatter3d(
            **_xyz(geometry.centre[k : k + 1]),
            mode="markers",
            name="platform centre O",
            marker={"size": 4, "color": "#1a3d6d"},
        ),
    ]
    return traces


def _angles(theta: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.1f}" for v in np.degrees(theta)) + ") deg"


def _pose_title(name: str, position, rpy, theta) -> str:
    return (
        f"{name}: O = ("
        + ", ".join(f"{v:.1f}" for v in position)
        + ") mm, roll-pitch-yaw = ("
        + ", ".join(f"{v:.1f}" for v in np.degrees(rpy))
        + f") deg<br>drive angles theta = {_angles(theta)}"
    )


def _animation_controls(times: np.ndarray, names: list[str], frame_seconds: float) -> dict:
    def play(speed: float) -> dict:
        return {
            "frame": {"duration": 1000.0 * frame_seconds / speed, "redraw": True},
            "transition": {"duration": 0},
            "fromcurrent": True,
            "mode": "immediate",
        }

    buttons = [
        {"label": "Play (real time)", "method": "animate", "args": [None, play(1.0)]},
        {"label": "Play 1/4 speed", "method": "animate", "args": [None, play(0.25)]},
        {
            "label": "Pause",
            "method": "animate",
            "args": [
                [None],
                {
                    "frame": {"duration": 0, "redraw": False},
                    "transition": {"duration": 0},
                    "mode": "immediate",
                },
            ],
        },
    ]
    steps = [
        {
            "method": "animate",
            "label": f"{t:.3f}",
            "args": [
                [name],
                {
                    "frame": {"duration": 0, "redraw": True},
                    "transition": {"duration": 0},
                    "mode": "immediate",
                },
            ],
        }
        for t, name in zip(times, names)
    ]
    return {
        "updatemenus": [
            {
                "type": "buttons",
                "direction": "left",
                "x": 0.0,
                "xanchor": "left",
                "y": 0.0,
                "yanchor": "top",
                "pad": {"t": 10, "r": 10},
                "showactive": False,
                "buttons": buttons,
            }
        ],
        "sliders": [
            {
                "steps": steps,
                "active": 0,
                "x": 0.33,
                "len": 0.65,
                "y": 0.0,
                "yanchor": "top",
                "pad": {"t": 10},
                "currentvalue": {"prefix": "t [s] = ", "font": {"size": 14}},
                "font": {"color": "rgba(0,0,0,0)"},
                "ticklen": 0,
                "minorticklen": 0,
                "transition": {"duration": 0},
            }
        ],
    }


def figure(
    platform: Platform,
    trajectory=None,
    *,
    pose=None,
    path=None,
    zone: ZoneSurfaces | None = None,
    repair=None,
    frames: FrameCaps = FrameCaps(),
    title: str | None = None,
) -> go.Figure:
    """The rig in 3D, at a pose or animated along a trajectory, as a plotly figure.

    Parameters
    ----------
    platform : Platform
    trajectory : object, optional
        With ``t`` (n,) [s], ``position`` (n, 3) [mm], ``orientation`` (n, 3)
        [rad] and ``theta`` (n, 6) [rad], such as
        :func:`rss_plan.io.read_trajectory_csv`'s table or a planned
        trajectory; checked by :func:`rss_plan.rigs.scene.check_trajectory`. Gives an
        animation of its decimated samples (:func:`rss_plan.rigs.scene.decimate`).
    pose : array_like, shape (3,) or (6,), optional
        Without a trajectory: the pose to draw, position [mm] and optionally
        roll, pitch, yaw [rad]. Default the platform's home position at zero
        orientation.
    path : PathOverlay or array_like of shape (n, 3), optional
        A task path to draw [mm], with its violated stretches.
    zone : ZoneSurfaces, optional
        The operating zone to draw (:func:`zone_surfaces`).
    repair : array_like, shape (m, 3), optional
        A repaired path to draw beside the task path [mm].
    frames : FrameCaps
        Most animation frames, and most frames per second of trajectory time.
    title : str, optional
        Name in the title; default the platform's name.

    Returns
    -------
    plotly.graph_objects.Figure
        Traces named :data:`DYNAMIC_TRACE_NAMES` draw the moving rig; an
        animation has one frame per decimated sample, named by its sample
        index, updating those traces.

    Raises
    ------
    ProblemFileError
        A trajectory with bad columns, non-finite values, time not increasing,
        or drive angles that do not close the rods for its poses.
    ValueError
        Both a trajectory and a pose, a pose of the wrong shape or that the
        rig cannot reach, or a path of the wrong shape.

    Examples
    --------
    >>> fig = figure(Platform.paper(), pose=[0, 0, 250])
    >>> [t.name for t in fig.data][-3:], len(fig.frames)
    (['platform', 'platform plate', 'platform centre O'], 0)
    """
    if trajectory is not None and pose is not None:
        raise ValueError("give a trajectory or a pose, not both")
    name = title or platform.name
    if path is not None and not isinstance(path, PathOverlay):
        path = PathOverlay(np.asarray(path, dtype=float))
    if path is not None and (path.positions.ndim != 2 or path.positions.shape[1] != 3):
        raise ValueError(f"expected path positions of shape (n, 3), got {path.positions.shape}")
    if repair is not None:
        repair = np.asarray(repair, dtype=float)
        if repair.ndim != 2 or repair.shape[1] != 3:
            raise ValueError(f"expected repaired positions of shape (n, 3), got {repair.shape}")

    if trajectory is not None:
        poses = check_trajectory(platform, trajectory)
        chosen = decimate(poses.t, frames.max_frames, frames.max_fps)
        k = chosen.index
        times, position, rpy, theta = poses.t[k], poses.position[k], poses.orientation[k], poses.theta[k]
    else:
        pose = np.asarray(platform.home_position if pose is None else pose, dtype=float)
        if pose.shape not in ((3,), (6,)) or not np.isfinite(pose).all():
            raise ValueError(f"expected a finite pose of shape (3,) or (6,), got {pose!r}")
        position, rpy = pose[None, :3], (pose[None, 3:] if pose.shape == (6,) else np.zeros((1, 3)))
        solved = ik(platform, position, rpy)
        if not solved.feasible[0]:
            legs = [f"leg {i + 1}: {r}" for i, r in enumerate(solved.reasons()[0]) if solved.status[0, i]]
            raise ValueError(f"the pose {pose.tolist()} is outside the operating zone ({'; '.join(legs)})")
        theta, times = solved.theta, None

    geometry = rig_geometry(platform, theta, position, rpy)
    colours = closeness_colours(leg_closeness(platform, theta, position, rpy))
    fig = go.Figure(
        data=[*_static_traces(geometry, zone, path, repair), *_dynamic_traces(geometry, colours, 0)]
    )
    dynamic = list(range(len(fig.data) - len(DYNAMIC_TRACE_NAMES), len(fig.data)))
    layout = {
        "scene": {
            "aspectmode": "data",
            "domain": {"x": [0.12, 1.0], "y": [0.0, 1.0]},
            "xaxis_title": "x [mm]",
            "yaxis_title": "y [mm]",
            "zaxis_title": "z [mm]",
            "camera": {"eye": {"x": 1.2, "y": -1.1, "z": 0.62}},
        },
        "legend": {"x": 0.0, "y": 1.0, "bgcolor": "rgba(255,255,255,0)"},
        "margin": {"l": 0, "r": 0, "t": 70, "b": 90},
        "annotations": [
            {
                "text": _LEG_KEY,
                "showarrow": False,
                "xref": "paper",
                "yref": "paper",
                "x": 1.0,
                "y": 1.0,
                "xanchor": "right",
                "yanchor": "bottom",
                "align": "right",
                "font": {"size": 11},
            }
        ],
        "uirevision": "rig",
    }
    if times is None:
        fig.update_layout(title={"text": _pose_title(name, position[0], rpy[0], theta[0])}, **layout)
        return fig
    names = [str(int(i)) for i in chosen.index]
    fig.frames = [
        go.Frame(
            name=names[f],
            traces=dynamic,
            data=_dynamic_traces(geometry, colours, f),
            layout={
                "title": {
                    "text": (
                        f"{name}: t = {times[f]:.3f} s of {poses.t[-1]:.3f} s<br>drive angles theta ="
                        f" {_angles(theta[f])}"
                    )
                }
            },
        )
        for f in range(len(times))
    ]
    fig.update_layout(
        title=fig.frames[0].layout.title, **layout, **_animation_controls(times, names, chosen.frame_seconds)
    )
    return fig


def write_html(fig: go.Figure, path: str | Path) -> Path:
    """Write a figure as one self-contained HTML file (plotly.js embedded, no network needed).

    Parameters
    ----------
    fig : plotly.graph_objects.Figure
        From :func:`figure`.
    path : str or Path
        The file to write; its folder is created.

    Returns
    -------
    Path

    Raises
    ------
    TypeError
        ``fig`` is not a plotly figure.

    Examples
    --------
    >>> import tempfile
    >>> out = write_html(figure(Platform.paper()), Path(tempfile.mkdtemp()) / "rig.html")
    >>> out.stat().st_size > 1_000_000, "cdn.plot.ly/plotly" in out.read_text()
    (True, False)
    """
    if not isinstance(fig, go.Figure):
        raise TypeError(f"expected a plotly Figure, got {type(fig).__name__}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.write_html(
        path,
        include_plotlyjs=True,
        full_html=True,
        auto_play=False,
        include_mathjax=False,
        config={"displaylogo": False, "responsive": True},
    )
    return path
