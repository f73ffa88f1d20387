"""Pareto fronts of a study's rows, and the designs picked from them."""

from __future__ import annotations

import numpy as np

from .evaluate import DesignStatus

__all__ = ["objective_matrix", "pareto_front", "pick_spread"]


def objective_matrix(rows, objectives) -> tuple[np.ndarray, np.ndarray]:
    """The objectives of rows as values to minimise.

    Parameters
    ----------
    rows : sequence of dict
        Study rows.
    objectives : sequence of Objective

    Returns
    -------
    F : ndarray, shape (n, m)
        ``sign * value`` per row and objective (maximised metrics negated).
    valid : ndarray of bool, shape (n,)
        Rows with status ok and every objective finite.

    Examples
    --------
    >>> from rss_plan.design.study import Objective
    >>> rows = [{"status": "ok", "a": 1.0, "b": 2.0}, {"status": "constraint", "a": float("nan"), "b": 1.0}]
    >>> F, valid = objective_matrix(rows, [Objective("a", "max"), Objective("b", "min")])
    >>> F[0].tolist(), valid.tolist()
    ([-1.0, 2.0], [True, False])
    """
    F = np.array(
        [
            [o.sign * float(np.nan if r.get(o.metric) is None else r[o.metric]) for o in objectives]
            for r in rows
        ],
        dtype=float,
    ).reshape(len(rows), len(objectives))
    ok = np.array([r["status"] == DesignStatus.OK.value for r in rows], dtype=bool)
    return F, ok & np.isfinite(F).all(axis=1)


def pareto_front(F) -> np.ndarray:
    """Which points no other point dominates (all objectives minimised).

    A point dominates another when it is no worse in every objective and
    better in one; of several equal points the first is kept.

    Parameters
    ----------
    F : array_like, shape (n, m)
        Finite objective values.

    Returns
    -------
    ndarray of bool, shape (n,)

    Raises
    ------
    ValueError
        ``F`` not two-dimensional or not finite.

    Examples
    --------
    >>> pareto_front([[1, 3], [2, 2], [3, 1], [2, 3], [1, 3]]).tolist()
    [True, True, True, False, False]
    """
    F = np.asarray(F, dtype=float)
    if F.ndim != 2:
        raise ValueError(f"expected objective values of shape (n, m), got {F.shape}")
    if not np.isfinite(F).all():
        raise ValueError("objective values must be finite")
    # in lexicographic order a point can only be dominated by one before it
    order = np.lexsort(F.T[::-1])
    front: list[int] = []
    for i in order:
        if front and np.any(np.all(F[front] <= F[i], axis=1)):
            continue
        front.append(int(i))
    mask = np.zeros(len(F), dtype=bool)
    mask[front] = True
    return mask


def pick_spread(values, n: int) -> np.ndarray:
    """Indices of n points spread along a front, by the rank of one objective.

    Parameters
    ----------
    values : array_like, shape (k,)
        One objective of the front's points (to minimise).
    n : int
        How many to pick (all when k <= n).

    Returns
    -------
    ndarray of int, shape (min(n, k),)
        Indices into ``values``, best first; the two extremes are included.

    Examples
    --------
    >>> pick_spread([5.0, 1.0, 3.0, 2.0, 4.0], 3).tolist()
    [1, 2, 0]
    """
    values = np.asarray(values, dtype=float)
    order = np.argsort(values, kind="stable")
    if n >= len(order):
        return order
    if n <= 0:
        return order[:0]
    return order[np.unique(np.round(np.linspace(0, len(order) - 1, n)).astype(int))]
