"""The figure machinery every plot module shares: matplotlib, saving, the file backend, 3D axes.

Importing it leaves the application's matplotlib backend alone; a program that
only writes files, like the CLI, calls :func:`use_file_backend` first.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt

from .._validation import require_file_name

__all__ = ["save", "plt", "use_file_backend"]


def use_file_backend() -> None:
    """Switch matplotlib to its Agg backend: figures go to files, no screen is needed.

    Examples
    --------
    >>> use_file_backend()
    >>> matplotlib.get_backend().lower()
    'agg'
    """
    matplotlib.use("Agg")


def save(fig, path: str | Path, dpi: int = 120) -> Path:
    """Save a figure as PNG, creating its folder, close it, and return the path.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure; closed once saved.
    path : str or Path
        The image file, ending ``.png`` (matplotlib takes the format from the suffix, so ``.svg`` or
        ``.pdf`` also work; without a suffix ``.png`` is added); a file there is replaced.
    dpi : int
        Resolution [dots per inch]; the bounding box is tight around the drawing.

    Returns
    -------
    Path
        The file written: ``path`` as a :class:`~pathlib.Path`, with ``.png`` added where it had no
        suffix.
    """
    try:
        require_file_name(path, " (.png)")
    except ValueError:
        plt.close(fig)
        raise
    path = Path(path)
    if not path.suffix:
        path = path.with_name(path.name + ".png")  # what matplotlib writes: the returned path is the file
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


def _save_or_return(fig, path: str | Path | None):
    """Save ``fig`` with :func:`save` when ``path`` is given (returning the path), else return it open."""
    return save(fig, path) if path is not None else fig


def _axes_3d(figsize: tuple[float, float]):
    """A new figure of ``figsize`` [in] with one 3D axes; returns ``(fig, ax)``."""
    fig = plt.figure(figsize=figsize)
    return fig, fig.add_subplot(projection="3d")


def _finish_3d(ax, title: str, **title_kw) -> None:
    """Label a path figure's 3D axes in mm, title it, put the legend upper left and set the shared view."""
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_title(title, **title_kw)
    ax.legend(loc="upper left", fontsize=8)
    ax.view_init(elev=22, azim=-60)
