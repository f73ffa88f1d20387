"""Figures of a design study: the Pareto front and a parallel-coordinates view.

The figures draw what they are given: arrays of the designs that worked,
which of them are on the front, and which one to mark (the paper's
geometry). :func:`design_figures` picks those from a study table.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ._figure import plt, save

__all__ = ["Labelled", "pareto_figure", "parallel_figure", "design_figures"]

# display scale and unit of the study's columns (the table keeps mm^3 and rad)
_DISPLAY = {
    "volume": (1e-3, "cm^3"),
    "phi": (180.0 / np.pi, "deg"),
    "crank_rod_margin_min": (180.0 / np.pi, "deg"),
    "path_limit_margin": (180.0 / np.pi, "deg"),
    "path_closure_margin": (1.0, "mm"),
    "holding_torque": (1.0, "N·m"),
}
_LENGTHS = ("R", "r", "h_b", "h_mp", "l1", "l2")


def _display(name: str) -> tuple[float, str]:
    if name in _LENGTHS:
        return 1.0, "mm"
    for prefix, scale in _DISPLAY.items():
        if name.startswith(prefix):
            return scale
    return 1.0, ""


def _label(name: str) -> str:
    unit = _display(name)[1]
    return f"{name} [{unit}]" if unit else name


class Labelled(NamedTuple):
    """One value of each design, with the label of its axis.

    Attributes
    ----------
    values : array_like, shape (n,)
        In display units.
    label : str
        Axis or colour-bar label, with the unit.
    """

    values: np.ndarray
    label: str


def pareto_figure(
    x: Labelled,
    y: Labelled,
    front,
    *,
    colour: Labelled | None = None,
    highlight=None,
    highlight_label: str = "paper (Table I)",
    title: str = "",
):
    """Designs in the plane of two objectives, with the Pareto front drawn through its points.

    Parameters
    ----------
    x, y : Labelled
        The two objectives of each design, shape (n,), in display units, with their axis labels.
    front : array_like of bool, shape (n,)
        Designs on the Pareto front.
    colour : Labelled, optional
        A third value to colour the designs by, with the colour bar's label.
    highlight : int, optional
        Index of a design to mark.
    highlight_label : str
    title : str

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> a, b = Labelled([1, 2, 3], "a"), Labelled([3, 1, 2], "b")
    >>> fig = pareto_figure(a, b, [True, True, False], highlight=0)
    >>> fig.axes[0].get_xlabel(), len(fig.axes[0].lines); plt.close(fig)
    ('a', 2)
    """
    (x, xlabel), (y, ylabel) = x, y
    x, y, front = np.asarray(x, float), np.asarray(y, float), np.asarray(front, bool)
    fig, ax = plt.subplots(figsize=(7.0, 5.0))
    if colour is not None:
        sc = ax.scatter(
            x, y, c=np.asarray(colour.values, float), cmap="viridis", s=18, alpha=0.7, label="designs"
        )
        fig.colorbar(sc, ax=ax, label=colour.label)
    else:
        ax.scatter(x, y, s=18, color="0.6", alpha=0.7, label="designs")
    order = np.argsort(x[front])
    ax.plot(
        x[front][order],
        y[front][order],
        "-o",
        color="tab:red",
        ms=5,
        lw=1.5,
        label=f"Pareto front ({front.sum()})",
    )
    if highlight is not None:
        ax.plot(x[highlight], y[highlight], "*", color="black", ms=16, label=highlight_label, zorder=5)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return fig


def parallel_figure(data: Mapping[str, np.ndarray], front, *, highlight=None, title: str = ""):
    """Parallel coordinates: one vertical axis per column, each design a line.

    Every axis is scaled to the range of its column, labelled at both ends.

    Parameters
    ----------
    data : mapping of str to array_like, shape (n,)
        The columns to show, in display units, by label.
    front : array_like of bool, shape (n,)
        Designs on the Pareto front (drawn in colour, the others in grey).
    highlight : int, optional
        Index of a design to draw in black.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = list(data)
    values = np.array([np.asarray(data[n], float) for n in names])  # (k, n)
    front = np.asarray(front, bool)
    lo, hi = np.nanmin(values, axis=1), np.nanmax(values, axis=1)
    span = np.where(hi > lo, hi - lo, 1.0)
    u = (values - lo[:, None]) / span[:, None]
    axes = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(max(7.0, 1.3 * len(names)), 5.0))
    for j in np.flatnonzero(~front):
        ax.plot(axes, u[:, j], color="0.75", lw=0.6, alpha=0.6)
    cmap = plt.get_cmap("plasma")
    fj = np.flatnonzero(front)
    for rank, j in enumerate(fj[np.argsort(u[0, fj])]):
        ax.plot(axes, u[:, j], color=cmap(rank / max(1, len(fj) - 1) * 0.85), lw=1.6)
    if highlight is not None:
        ax.plot(axes, u[:, highlight], color="black", lw=2.5, ls="--", label="paper (Table I)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    for a in axes:
        ax.axvline(a, color="black", lw=0.8)
        ax.text(a, -0.06, f"{lo[a]:.4g}", ha="center", va="top", fontsize=7)
        ax.text(a, 1.04, f"{hi[a]:.4g}", ha="center", va="bottom", fontsize=7)
    ax.set_xticks(axes, names, rotation=30, ha="right", fontsize=8)
    ax.set_yticks([])
    ax.set_ylim(-0.12, 1.12)
    ax.set_title(title + f"\n(front in colour, {len(fj)} of {values.shape[1]} designs)")
    return fig


def design_figures(study, frame, front_ids, out_dir: str | Path) -> list[Path]:
    """Write the Pareto-front and parallel-coordinates figures of a study table.

    Parameters
    ----------
    study : Study
    frame : pandas.DataFrame
        The study table (:func:`rss_plan.design.table.study_frame`).
    front_ids : array_like of int
        Design ids on the front.
    out_dir : str or Path

    Returns
    -------
    list of Path
        ``{name}_pareto.png`` and ``{name}_parallel.png``; none when no
        design has status ok.
    """
    out_dir = Path(out_dir)
    ok = frame[frame["status"] == "ok"].reset_index(drop=True)
    objectives = [o.metric for o in study.objectives]
    ok = ok.dropna(subset=objectives).reset_index(drop=True)
    if ok.empty:
        return []  # no design works: nothing to draw
    ids = ok["design_id"].to_numpy()
    front = np.isin(ids, np.asarray(front_ids))
    highlight = int(np.flatnonzero(ids == 0)[0]) if study.baseline and (ids == 0).any() else None

    def shown(name):
        scale, _ = _display(name)
        return ok[name].to_numpy(dtype=float) * scale

    senses = {o.metric: o.sense for o in study.objectives}
    x, y = objectives[0], objectives[1]
    third = objectives[2] if len(objectives) > 2 else None
    fig = pareto_figure(
        Labelled(shown(x), f"{_label(x)} ({senses[x]})"),
        Labelled(shown(y), f"{_label(y)} ({senses[y]})"),
        front,
        colour=Labelled(shown(third), _label(third)) if third else None,
        highlight=highlight,
        title=f"{study.name}: {len(ok)} designs that work, {study.method}",
    )
    files = [save(fig, out_dir / f"{study.name}_pareto.png")]
    columns = [*study.space.free_names, *[m for m in objectives]]
    fig = parallel_figure(
        {_label(c): shown(c) for c in columns},
        front,
        highlight=highlight,
        title=f"{study.name}: free parameters and objectives",
    )
    files.append(save(fig, out_dir / f"{study.name}_parallel.png"))
    return files
