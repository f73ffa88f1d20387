"""IPOPT through CasADi, shared by the NLPs of the planners: the only module of rss_plan that imports casadi.

The jerk-limited timing NLP (:mod:`rss_plan.planning.timing.jerk_nlp`) and the repair NLP
(:mod:`rss_plan.planning.repair.nlp`) take ``ca`` from here, build their derivatives by hand as block
diagonals (:func:`block_diagonal`), and solve with a single BLAS thread (:func:`one_blas_thread`).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
from pathlib import Path

import casadi as ca

__all__ = ["ca", "block_diagonal", "one_blas_thread"]


def block_diagonal(block: ca.Sparsity, blocks: ca.MX, count: int) -> ca.MX:
    """The block-diagonal matrix of ``count`` blocks of sparsity ``block``, side by side (a map's output).

    The nonzeros of the blocks side by side, column by column, are those of the
    block diagonal in its own (column-major) order.
    """
    sparsity = ca.diagcat(*([ca.DM(block, 1.0)] * count)).sparsity()
    return ca.MX(sparsity, blocks.nz[:])


@functools.lru_cache(maxsize=1)
def _casadi_openblas():
    """casadi's own OpenBLAS (the file MUMPS links to: the wheel holds three copies, not links), or None where
    this build has none."""
    try:
        lib = ctypes.CDLL(str(Path(ca.__file__).parent / "libcasadi-tp-openblas.so.0"))
        lib.openblas_get_num_threads.restype = ctypes.c_int
        lib.openblas_set_num_threads.argtypes = [ctypes.c_int]
        return lib
    except (OSError, AttributeError):
        return None


@contextlib.contextmanager
def one_blas_thread():
    """MUMPS with a single BLAS thread: its fronts on these banded KKT systems are small, and
    OpenBLAS's threads only spin (about twice the CPU time, and more wall time on a loaded machine)."""
    lib = _casadi_openblas()
    before = lib.openblas_get_num_threads() if lib is not None else 1
    if lib is not None and before != 1:
        lib.openblas_set_num_threads(1)
    try:
        yield
    finally:
        if lib is not None and before != 1:
            lib.openblas_set_num_threads(before)
