"""The feasibility check's per-sample margin kernel."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def margin_kernel(
    theta, closure, status, too_short, too_long, limits, margin, m, v
):  # pragma: no cover - compiled
    """Columns of ``m`` (n, 6, 4): closure margin, lower and upper drive margin less ``margin``
    (inf where the leg does not close; NaN where theta is NaN otherwise), inf (no singularity
    margin); ``v = m < 0``. A NaN closure margin (a pose IK could not compute) is -inf: it
    never closes."""
    inf = np.inf
    for j in range(theta.shape[0]):
        for i in range(6):
            c = closure[j, i]
            if c != c:
                c = -inf
            opens = status[j, i] == too_short or status[j, i] == too_long or c == -inf
            lower = inf if opens else theta[j, i] - limits[i, 0] - margin
            upper = inf if opens else limits[i, 1] - theta[j, i] - margin
            m[j, i, 0] = c
            m[j, i, 1] = lower
            m[j, i, 2] = upper
            m[j, i, 3] = inf
            v[j, i, 0] = c < 0
            v[j, i, 1] = lower < 0
            v[j, i, 2] = upper < 0
            v[j, i, 3] = False
