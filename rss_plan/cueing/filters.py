"""Linear filters of the washout, discretised by the bilinear (Tustin) transform sample by sample.

Each channel is a rational transfer function ``num(s) / den(s)``, realised in controllable
canonical form ``x' = A x + B u``, ``y = C x + D u``. One step of length ``h`` is the
trapezoidal rule on that state,

    (I - A h/2) x_k = (I + A h/2) x_{k-1} + B h/2 (u_{k-1} + u_k),

which is exactly the Tustin discretisation ``s = (2/h)(z - 1)/(z + 1)`` of the transfer
function at the interval ``h``. Because the state is the continuous one, a changing sample
interval is handled by re-discretising at each interval (the step matrices are cached for
the last ``h`` and rebuilt when it changes by more than :data:`H_TOLERANCE` relatively; those of
the last :data:`CACHE_SIZE` distinct intervals are kept).
At rest ``x = 0`` and the previous input is 0: with a first sample of zero (a vehicle at
rest) the output equals ``scipy.signal.lfilter`` of the bilinear ``(b, a)`` from zero state.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FilterBank", "realise", "H_TOLERANCE"]

#: Relative change of the sample interval that re-discretises the filters.
H_TOLERANCE = 1e-9
#: Step matrices kept for this many distinct intervals (a float32 game clock jitters among a few).
CACHE_SIZE = 64


def realise(num, den) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Controllable canonical state-space form of ``num(s) / den(s)`` (highest power first).

    Returns
    -------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n,)
    C : ndarray, shape (n,)
    D : float

    Examples
    --------
    >>> A, B, C, D = realise([1.0], [1.0, 2.0])
    >>> A.tolist(), B.tolist(), C.tolist(), D
    ([[-2.0]], [1.0], [1.0], 0.0)
    """
    den = np.asarray(den, dtype=float)
    num = np.asarray(num, dtype=float)
    den, num = den / den[0], num / den[0]
    n = den.size - 1
    num = np.concatenate([np.zeros(n + 1 - num.size), num])
    D = float(num[0])
    b = num[1:] - D * den[1:]  # strictly proper remainder
    A = np.zeros((n, n))
    A[0, :] = -den[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros(n)
    B[0] = 1.0
    return A, B, b.copy(), D


class FilterBank:
    """Independent SISO filters stepped together (one block-diagonal state).

    Parameters
    ----------
    channels : sequence of (num, den)
        One transfer function per input; input j drives output j only.
    """

    def __init__(self, channels):
        blocks = [realise(num, den) for num, den in channels]
        n = sum(b[0].shape[0] for b in blocks)
        m = len(blocks)
        self.A = np.zeros((n, n))
        self.B = np.zeros((n, m))
        self.C = np.zeros((m, n))
        self.D = np.zeros(m)
        i = 0
        for j, (A, B, C, D) in enumerate(blocks):
            k = A.shape[0]
            self.A[i : i + k, i : i + k] = A
            self.B[i : i + k, j] = B
            self.C[j, i : i + k] = C
            self.D[j] = D
            i += k
        self._h = None
        self._P = self._Q = None
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}  # interval -> step matrices
        self.reset()

    def reset(self) -> None:
        """Back to rest: zero state, zero previous input."""
        self.x = np.zeros(self.A.shape[0])
        self.u_prev = np.zeros(self.B.shape[1])

    def _matrices(self, h: float) -> None:
        if self._h is not None and abs(h - self._h) <= H_TOLERANCE * self._h:
            return
        cached = self._cache.get(h)
        if cached is None:
            eye = np.eye(self.A.shape[0])
            M = np.linalg.inv(eye - self.A * (h / 2))
            cached = (M @ (eye + self.A * (h / 2)), M @ self.B * (h / 2))
            if len(self._cache) >= CACHE_SIZE:
                self._cache.clear()
            self._cache[h] = cached
        self._P, self._Q = cached
        self._h = h

    def step(self, u: np.ndarray, h: float) -> np.ndarray:
        """Advance by ``h`` [s] to the input ``u`` (m,); returns the outputs (m,)."""
        self._matrices(h)
        self.x = self._P @ self.x + self._Q @ (self.u_prev + u)
        self.u_prev = u
        return self.C @ self.x + self.D * u

    def rates(self, u: np.ndarray) -> np.ndarray:
        """The outputs' time derivatives (m,) at the current state and the last input ``u`` held [1/s].

        ``C (A x + B u)``: exact for the strictly proper channels (``D = 0``, as every washout channel).
        """
        return self.C @ (self.A @ self.x + self.B @ u)

    def hold(self, u: np.ndarray) -> np.ndarray:
        """The outputs at the current state for input ``u`` without advancing time (the first sample)."""
        self.u_prev = u
        return self.C @ self.x + self.D * u
