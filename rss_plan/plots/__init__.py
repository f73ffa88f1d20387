"""Figures (matplotlib, PNG). The only part of rss_plan that imports matplotlib.

Each submodule draws the results it is given (it computes nothing) and saves
them with :func:`save`. Importing it leaves the application's matplotlib
backend alone; a program that only writes files, like the CLI, calls
:func:`use_file_backend` first.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt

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
    """Save a figure as PNG, creating its folder, close it, and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path
