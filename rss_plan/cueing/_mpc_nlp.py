"""The MPC's QP solver: qpOASES on dense matrices through ``casadi.conic`` (cueing's only casadi importer).

The QP of one real-time iteration is small and dense (the block inputs and
two slacks as variables, the constraint rows of every node): qpOASES's
online active-set method with a hot start from the previous cycle's working
set solves it in a few iterations; ``nWSR`` and ``CPUtime`` bound its work.
"""

from __future__ import annotations

import contextlib
import io

import casadi as ca
import numpy as np

__all__ = ["qp_solver", "qp_solve", "DenseQP"]


def qp_solver(variables: int, constraints: int, options: dict) -> ca.Function:
    """A dense qpOASES QP ``min 1/2 x'Hx + g'x, lba <= Ax <= uba, lbx <= x <= ubx``.

    Parameters
    ----------
    variables, constraints : int
        Sizes of x and of A's rows.
    options : dict
        qpOASES options (``nWSR``, ``CPUtime``, ...), passed through.

    Returns
    -------
    casadi.Function
    """
    h = ca.Sparsity.dense(variables, variables)
    a = ca.Sparsity.dense(constraints, variables)
    opts = {
        "printLevel": "none",
        "hessian_type": "posdef",
        "error_on_fail": False,
        "sparse": False,
        "enableRegularisation": False,
        **options,
    }
    return ca.conic("mpc_qp", "qpoases", {"h": h, "a": a}, opts)


def qp_solve(solver: ca.Function, H, g, A, lba, uba, lbx, ubx) -> tuple[np.ndarray | None, str]:
    """Solve one QP (NumPy arrays); (x, "ok") or (None, the solver's return status)."""
    if not all(np.isfinite(m).all() for m in (H, g, A, lba, uba)):
        return None, "non-finite linearisation"
    try:
        out = solver(h=H, g=g, a=A, lba=lba, uba=uba, lbx=lbx, ubx=ubx)
    except RuntimeError as exc:  # an evaluation error casadi could not turn into a status
        return None, str(exc).splitlines()[0][:120]
    stats = solver.stats()
    if not stats.get("success", False):
        return None, str(stats.get("return_status", "failed"))
    x = np.asarray(out["x"]).ravel()
    if not np.isfinite(x).all():
        return None, "non-finite solution"
    return x, "ok"


class DenseQP:
    """One qpOASES QP of fixed size called through a CasADi function buffer (no copies into DM).

    Converting a (rows x variables) NumPy matrix to a ``casadi.DM`` costs about
    150 ns per entry, more than the hot-started solve itself; the buffer reads
    the arrays in place (column-major, as CasADi stores dense matrices).

    Parameters
    ----------
    variables, constraints : int
    options : dict
        qpOASES options, as :func:`qp_solver`.
    """

    def __init__(self, variables: int, constraints: int, options: dict):
        self.n, self.m = variables, constraints
        with contextlib.redirect_stdout(io.StringIO()):  # qpOASES's banner
            self.solver = qp_solver(variables, constraints, options)
            self._buf, self._eval = self.solver.buffer()
        names = self.solver.name_in()
        self._arg = {
            "h": np.zeros(variables * variables),
            "g": np.zeros(variables),
            "a": np.zeros(constraints * variables),
            "lba": np.zeros(constraints),
            "uba": np.zeros(constraints),
            "lbx": np.zeros(variables),
            "ubx": np.zeros(variables),
        }
        for key, arr in self._arg.items():
            self._buf.set_arg(names.index(key), memoryview(arr))
        self.x = np.zeros(variables)
        self._buf.set_res(self.solver.name_out().index("x"), memoryview(self.x))

    def solve(self, H, g, A, lba, uba, lbx, ubx) -> tuple[np.ndarray | None, str]:
        """Solve (NumPy arrays, H (n, n), A (m, n)); (x, "ok") or (None, the solver's status)."""
        arg = self._arg
        arg["h"][:] = H.ravel(order="F")
        arg["g"][:] = g
        arg["a"][:] = A.ravel(order="F")
        arg["lba"][:], arg["uba"][:], arg["lbx"][:], arg["ubx"][:] = lba, uba, lbx, ubx
        if (
            not all(np.isfinite(arg[k]).all() for k in ("h", "g", "a"))
            or np.isnan(lba).any()
            or np.isnan(uba).any()
        ):
            return None, "non-finite linearisation"
        sink = io.StringIO()  # qpOASES's banner and messages: the status says it all
        try:
            with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
                self._eval()
        except RuntimeError as exc:  # an evaluation error casadi could not turn into a status
            return None, str(exc).splitlines()[0][:120]
        stats = self._buf.stats()
        if not stats.get("success", False):
            return None, str(stats.get("return_status", "failed"))
        if not np.isfinite(self.x).all():
            return None, "non-finite solution"
        return self.x.copy(), "ok"
