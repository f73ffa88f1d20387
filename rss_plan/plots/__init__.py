"""Figures (matplotlib, PNG). The only part of rss_plan that imports matplotlib.

Each submodule draws the figures of one part of the pipeline and saves them
with :func:`save`; the Agg backend is used so no screen is needed.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["save", "plt"]


def save(fig, path: str | Path, dpi: int = 120) -> Path:
    """Save a figure as PNG, creating its folder, close it, and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path
