"""Figures of the operating area zone: the paper's Figs. 4-6 and a z-slice view.

All lengths on the axes are millimetres. The figures take a
:class:`rss_plan.analysis.workspace.ZoneResult`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._figure import plt, save

__all__ = [
    "workspace_figures",
    "zone_figure",
    "bound_contour_figure",
    "slice_figure",
    "draw_workspace_bounds",
]

_CMAP = "viridis"


def _stride(result, most: int = 130) -> int:
    nx, ny, _ = result.shape
    return max(1, -(-max(nx, ny) // most))


def _bounds(result, refined: bool):
    if refined and result.refined:
        return result.z_min, result.z_max
    return result.z_min_grid, result.z_max_grid


def draw_workspace_bounds(
    ax,
    result,
    *,
    refined: bool = True,
    stride: int | None = None,
    alpha: float = 0.35,
    cmap: str = _CMAP,
    color: str | None = None,
    norm=None,
):
    """Draw the zone's upper and lower bound surfaces into a 3D axes.

    Useful under other plots, e.g. a path drawn inside the zone.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
        Target axes (``fig.add_subplot(projection="3d")``).
    result : ZoneResult
    refined : bool
        Draw the refined bounds (when computed) instead of the grid bounds.
    stride : int, optional
        Draw every ``stride``-th column (default: about 130 per axis).
    alpha : float
        Opacity of the surfaces.
    cmap : str
        Colour map over the height [mm], unless ``color`` is given.
    color : str, optional
        One colour for both surfaces.
    norm : matplotlib.colors.Normalize, optional
        Height range of the colours (default: the grid's z range).

    Returns
    -------
    list
        The two surface artists (none where the zone is empty).

    Examples
    --------
    >>> from rss_plan import Platform
    >>> from rss_plan.analysis.workspace import operating_zone
    >>> r = operating_zone(Platform.paper(), x=(-20, 20), y=(-20, 20), z=(240, 260), step=5.0)
    >>> fig = plt.figure(); ax = fig.add_subplot(projection="3d")
    >>> len(draw_workspace_bounds(ax, r)); plt.close(fig)
    2
    """
    from matplotlib.colors import Normalize

    stride = stride or _stride(result)
    norm = norm or Normalize(float(result.z[0]), float(result.z[-1]))
    z_min, z_max = _bounds(result, refined)
    X, Y = np.meshgrid(result.x[::stride], result.y[::stride], indexing="ij")
    artists = []
    for surface in (z_max, z_min):
        Z = np.ma.masked_invalid(surface[::stride, ::stride])
        if Z.mask.all():
            continue
        kw = {"color": color} if color else {"cmap": cmap, "norm": norm}
        artists.append(
            ax.plot_surface(X, Y, Z, rstride=1, cstride=1, linewidth=0, antialiased=False, alpha=alpha, **kw)
        )
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    return artists


def _title(result) -> str:
    return (
        f"{result.count:,} of {result.total_points:,} grid points ({100 * result.fraction:.1f} %), "
        f"step {result.step:g} mm, V = {result.volume / 1e3:,.0f} cm$^3$"
    )


def zone_figure(result, path: str | Path, *, refined: bool = True) -> Path:
    """Paper Fig. 4: the operating area zone in 3D, coloured by height.

    Parameters
    ----------
    result : ZoneResult
    path : str or Path
        PNG to write.
    refined : bool
        Use the refined bound surfaces (when computed).

    Returns
    -------
    Path
    """
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    fig = plt.figure(figsize=(8.5, 7))
    ax = fig.add_subplot(projection="3d")
    z_min, z_max = _bounds(result, refined)
    lo = float(np.nanmin(z_min)) if np.isfinite(z_min).any() else float(result.z[0])
    hi = float(np.nanmax(z_max)) if np.isfinite(z_max).any() else float(result.z[-1])
    norm = Normalize(lo, hi)
    draw_workspace_bounds(ax, result, refined=refined, alpha=0.9, norm=norm)
    ax.set_xlim(result.x[0], result.x[-1])
    ax.set_ylim(result.y[0], result.y[-1])
    ax.set_zlim(result.z[0], result.z[-1])
    ax.set_box_aspect(
        (np.ptp(result.x) or 1, np.ptp(result.y) or 1, max(np.ptp(result.z), 0.4 * np.ptp(result.x)) or 1)
    )
    ax.view_init(elev=18, azim=-60)
    fig.colorbar(ScalarMappable(norm=norm, cmap=_CMAP), ax=ax, shrink=0.6, pad=0.12, label="height z [mm]")
    ax.set_title(f"Operating area zone\n{_title(result)}", fontsize=10)
    return save(fig, path)


def bound_contour_figure(
    result, path: str | Path, which: str = "upper", *, refined: bool = False, levels: int = 16
) -> Path:
    """Paper Figs. 5 and 6: contour curves of the upper or lower bound, with a height legend.

    Parameters
    ----------
    result : ZoneResult
    path : str or Path
        PNG to write.
    which : {"upper", "lower"}
        ``z_max(x, y)`` or ``z_min(x, y)``.
    refined : bool
        Contour the refined bounds instead of the grid bounds (the paper's).
    levels : int
        Number of filled contour levels.

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        ``which`` is neither "upper" nor "lower".
    """
    if which not in ("upper", "lower"):
        raise ValueError(f"which must be 'upper' or 'lower', got {which!r}")
    z_min, z_max = _bounds(result, refined)
    surface = z_max if which == "upper" else z_min
    fig, ax = plt.subplots(figsize=(7.2, 6))
    if np.isfinite(surface).any():
        data = np.ma.masked_invalid(surface.T)
        filled = ax.contourf(result.x, result.y, data, levels=levels, cmap=_CMAP)
        lines = ax.contour(result.x, result.y, data, levels=filled.levels[::2], colors="k", linewidths=0.5)
        ax.clabel(lines, fmt="%.0f", fontsize=7)
        fig.colorbar(filled, ax=ax, label=f"{which} bound z [mm]")
    else:
        ax.text(0.5, 0.5, "no feasible point", transform=ax.transAxes, ha="center")
    ax.set_xlim(result.x[0], result.x[-1])
    ax.set_ylim(result.y[0], result.y[-1])
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    kind = "refined" if refined and result.refined else "on the grid"
    ax.set_title(f"Contour curves of the {which} bound of the operating area zone ({kind})", fontsize=10)
    return save(fig, path)


def slice_figure(result, path: str | Path, heights=None) -> Path:
    """The zone cut at several heights: feasible (x, y) at each z.

    Parameters
    ----------
    result : ZoneResult
    path : str or Path
        PNG to write.
    heights : sequence of float, optional
        Heights [mm]; the nearest grid heights are shown. Default: six,
        evenly from the lowest to the highest feasible grid height (the whole
        z range when the zone is empty).

    Returns
    -------
    Path
    """
    if heights is None:
        if result.count:
            heights = np.linspace(np.nanmin(result.z_min_grid), np.nanmax(result.z_max_grid), 6)
        else:
            heights = np.linspace(result.z[0], result.z[-1], 6)
    index = [result.z_index(h) for h in heights]
    cols = min(3, len(index))
    rows = -(-len(index) // cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.6 * cols, 3.5 * rows), squeeze=False, sharex=True, sharey=True
    )
    extent = (
        result.x[0] - result.step / 2,
        result.x[-1] + result.step / 2,
        result.y[0] - result.step / 2,
        result.y[-1] + result.step / 2,
    )
    for ax, k in zip(axes.flat, index, strict=False):
        cut = result.mask[:, :, k]
        ax.imshow(
            cut.T, origin="lower", extent=extent, cmap="Blues", vmin=0, vmax=1.4, interpolation="nearest"
        )
        ax.set_title(f"z = {result.z[k]:g} mm: {int(cut.sum()):,} points", fontsize=9)
        ax.set_aspect("equal")
    for ax in axes.flat[len(index) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("x [mm]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [mm]")
    fig.suptitle(f"Operating area zone, cut at fixed heights\n{_title(result)}", fontsize=10)
    return save(fig, path)


def workspace_figures(result, out_dir: str | Path) -> list[Path]:
    """Write the zone's figures: 3D zone (Fig. 4), upper and lower bound contours (Figs. 5, 6), z slices.

    Parameters
    ----------
    result : ZoneResult
    out_dir : str or Path
        Folder for the PNGs (created).

    Returns
    -------
    list of Path
        ``workspace_zone.png``, ``workspace_upper_bound.png``,
        ``workspace_lower_bound.png``, ``workspace_slices.png``.
    """
    out_dir = Path(out_dir)
    return [
        zone_figure(result, out_dir / "workspace_zone.png"),
        bound_contour_figure(result, out_dir / "workspace_upper_bound.png", "upper"),
        bound_contour_figure(result, out_dir / "workspace_lower_bound.png", "lower"),
        slice_figure(result, out_dir / "workspace_slices.png"),
    ]
