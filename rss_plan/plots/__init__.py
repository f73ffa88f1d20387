"""Figures (matplotlib PNGs) and the 3D viewer (one plotly HTML file). The only part of rss_plan that
imports matplotlib (:mod:`._figure`) or plotly (:mod:`.view`).

Each submodule draws the results it is given (it computes nothing) and saves
them with :func:`save`. Importing this package loads neither library: the
names below load matplotlib on first use.
"""

from __future__ import annotations

from .._lazy import lazy_names

__all__ = ["save", "plt", "use_file_backend"]

__getattr__, __dir__ = lazy_names(
    __name__, {"save": "._figure", "plt": "._figure", "use_file_backend": "._figure"}
)
