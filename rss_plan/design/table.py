"""The study table: the only module of rss_plan that imports pandas (and, through it, pyarrow).

One row per design, sorted by design id, the columns of
:func:`rss_plan.design.evaluate.columns` with nullable integer and boolean
types (a metric that was not computed is missing, not zero).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from .evaluate import columns

__all__ = ["study_frame", "write_table", "read_table"]

_DTYPES = {"int": "Int64", "float": "float64", "bool": "boolean", "str": "string"}


def study_frame(study, rows) -> pd.DataFrame:
    """The rows of a study as a DataFrame with one typed column per :class:`~rss_plan.design.evaluate.Column`.

    Parameters
    ----------
    study : Study
    rows : sequence of dict

    Returns
    -------
    pandas.DataFrame

    Examples
    --------
    >>> from rss_plan.design.study import study_from_dict
    >>> s = study_from_dict({"design": {}})
    >>> study_frame(s, []).dtypes["count_all"]
    Int64Dtype()
    """
    cols = columns(study)
    data = {c.name: pd.array([r.get(c.name) for r in rows], dtype=_DTYPES[c.kind]) for c in cols}
    frame = pd.DataFrame(data)
    return frame.sort_values("design_id", kind="stable").reset_index(drop=True)


def write_table(frame: pd.DataFrame, path: str | Path) -> list[Path]:
    """Write the table as Parquet at ``path`` and as CSV beside it (same stem).

    Parameters
    ----------
    frame : pandas.DataFrame
    path : str or Path
        The Parquet file (``.parquet``); the CSV gets the suffix ``.csv``.

    Returns
    -------
    list of Path
        The Parquet and the CSV file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    csv = path.with_suffix(".csv")
    frame.to_parquet(path, engine="pyarrow", index=False)
    frame.to_csv(csv, index=False, float_format="%.17g")
    return [path, csv]


def read_table(path: str | Path) -> pd.DataFrame:
    """Read a study table written by :func:`write_table` (Parquet or CSV, by suffix)."""
    path = Path(path)
    if path.suffix == ".csv":
        return pd.read_csv(path)
    return pd.read_parquet(path, engine="pyarrow")
