"""The rider's vestibular system as linear transfer functions, for the MPC's cost.

Two organs per axis (CONVENTIONS "Motion cueing": the vestibular model shapes
the MPC's cost, not the reported felt-motion measure):

- **Otoliths** sense specific force ``f`` [m/s^2] (per axis x, y, z)::

      f_hat(s) / f(s) = K (tau_a s + 1) / ((tau_L s + 1) (tau_S s + 1))

  with ``K = 0.4``, ``tau_a = 13.2 s``, ``tau_L = 5.33 s``, ``tau_S = 0.66 s``:
  Young and Meiry's otolith model (L. R. Young, J. L. Meiry, "A revised
  dynamic otolith model", Aerospace Medicine 39, 1968), with the parameters as
  used for simulator cueing by L. D. Reid and M. A. Nahon, "Flight simulation
  motion-base drive algorithms, part 1", UTIAS Report 296 (1985), and by
  R. J. Telban and F. M. Cardullo, NASA CR-2005-213747 (2005).
- **Semicircular canals** sense angular velocity ``omega`` [rad/s] (per axis)::

      omega_hat(s) / omega(s) = K tau_a tau_L s^2 / ((tau_a s + 1) (tau_L s + 1) (tau_S s + 1))

  with ``K = 1``, ``tau_L = 5.73 s``, ``tau_S = 0.005 s``, ``tau_a = 80 s``
  (the torsion-pendulum model with adaptation, parameters of Reid and Nahon
  1985 after Zacharias 1978; Telban and Cardullo use tau_L = 5.9 s).

The same parameters serve every axis (the issue asks for the published
models; per-axis values are a constructor argument away). Responses are
computed from the transfer functions by an exact zero-order-hold
discretisation (the input held over each sample, as the MPC's nodes hold
theirs), so a held input gives the continuous response at the samples to
rounding.

Examples
--------
>>> m = VestibularModel()
>>> felt_f, felt_w = m.response(np.tile([1.0, 0.0, 0.0], (3000, 1)), np.zeros((3000, 3)), 0.02)
>>> round(float(felt_f[150, 0]), 3), round(float(felt_f[-1, 0]), 3)  # held 1 m/s^2: felt at 3 s and 60 s
(0.773, 0.4)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._validation import as_float_array, finite_number, readonly

__all__ = ["OtolithModel", "CanalModel", "VestibularModel", "DiscreteVestibular", "state_space"]


def _positive(value, name: str) -> float:
    return finite_number(value, name, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class OtolithModel:
    """Otolith transfer function ``K (tau_a s + 1) / ((tau_L s + 1)(tau_S s + 1))`` (module docstring).

    Parameters
    ----------
    gain : float
        K (felt per sensed specific force at steady state).
    tau_lead, tau_long, tau_short : float
        tau_a, tau_L, tau_S [s], all positive.
    """

    gain: float = 0.4
    tau_lead: float = 13.2
    tau_long: float = 5.33
    tau_short: float = 0.66

    def __post_init__(self) -> None:
        for name in ("gain", "tau_lead", "tau_long", "tau_short"):
            object.__setattr__(self, name, _positive(getattr(self, name), f"otolith {name}"))

    def transfer_function(self) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) polynomial coefficients in s, highest power first.

        Examples
        --------
        >>> num, den = OtolithModel().transfer_function()
        >>> num.tolist(), np.round(den, 4).tolist()
        ([5.28, 0.4], [3.5178, 5.99, 1.0])
        """
        num = self.gain * np.array([self.tau_lead, 1.0])
        den = np.polymul([self.tau_long, 1.0], [self.tau_short, 1.0])
        return num, den


@dataclass(frozen=True)
class CanalModel:
    """Semicircular canal transfer function ``K tau_a tau_L s^2 / ((tau_a s + 1)(tau_L s + 1)(tau_S s + 1))``.

    Parameters
    ----------
    gain : float
        K (felt per sensed angular velocity in the pass band).
    tau_adapt, tau_long, tau_short : float
        tau_a, tau_L, tau_S [s], all positive.
    """

    gain: float = 1.0
    tau_adapt: float = 80.0
    tau_long: float = 5.73
    tau_short: float = 0.005

    def __post_init__(self) -> None:
        for name in ("gain", "tau_adapt", "tau_long", "tau_short"):
            object.__setattr__(self, name, _positive(getattr(self, name), f"canal {name}"))

    def transfer_function(self) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) polynomial coefficients in s, highest power first.

        Examples
        --------
        >>> num, den = CanalModel().transfer_function()
        >>> np.round(num, 3).tolist(), len(den)
        ([458.4, 0.0, 0.0], 4)
        """
        num = np.array([self.gain * self.tau_adapt * self.tau_long, 0.0, 0.0])
        den = np.polymul(np.polymul([self.tau_adapt, 1.0], [self.tau_long, 1.0]), [self.tau_short, 1.0])
        return num, den


def state_space(num, den) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A proper single-input transfer function as (A, B, C, D) in controllable canonical form.

    Parameters
    ----------
    num, den : array_like, shape (m,), (n + 1,)
        Polynomial coefficients, highest power first, ``m <= n + 1``, ``den[0] != 0``.

    Returns
    -------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, 1)
    C : ndarray, shape (1, n)
    D : ndarray, shape (1, 1)

    Raises
    ------
    ValueError
        An improper transfer function or a zero leading denominator coefficient.

    Examples
    --------
    >>> A, B, C, D = state_space([1.0], [1.0, 2.0])
    >>> A.tolist(), B.tolist(), C.tolist(), D.tolist()
    ([[-2.0]], [[1.0]], [[1.0]], [[0.0]])
    """
    num = as_float_array(num, "numerator").ravel()
    den = as_float_array(den, "denominator").ravel()
    if den.size < 1 or den[0] == 0.0 or not np.isfinite(den).all() or not np.isfinite(num).all():
        raise ValueError(
            f"expected a finite denominator with a non-zero leading coefficient, got {den.tolist()}"
        )
    if num.size > den.size:
        raise ValueError(
            f"improper transfer function: numerator degree {num.size - 1} > denominator's {den.size - 1}"
        )
    n = den.size - 1
    a = den / den[0]
    b = np.concatenate([np.zeros(den.size - num.size), num]) / den[0]
    d = b[0]
    c = (b[1:] - d * a[1:])[::-1]  # coefficients of s^0 .. s^(n-1)
    A = np.zeros((n, n))
    if n:
        A[:-1, 1:] = np.eye(n - 1)
        A[-1, :] = -a[1:][::-1]
    B = np.zeros((n, 1))
    if n:
        B[-1, 0] = 1.0
    return A, B, c.reshape(1, n), np.array([[d]])


def _zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    from scipy.linalg import expm  # scipy only when a model is discretised

    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = A * dt
    block[:n, n:] = B * dt
    e = expm(block)
    return e[:n, :n], e[:n, n:]


class DiscreteVestibular(NamedTuple):
    """The six channels (otolith x, y, z, canal x, y, z) discretised at one step, block-diagonal.

    ``z[k+1] = A z[k] + B u[k]``, ``y[k] = C z[k] + D u[k]``; ``u`` is
    (f_x, f_y, f_z, omega_x, omega_y, omega_z), ``y`` the felt ones.

    Attributes
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, 6)
    C : ndarray, shape (6, n)
    D : ndarray, shape (6, 6)
    dt : float
        The step [s].
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float


@dataclass(frozen=True)
class VestibularModel:
    """Otoliths and semicircular canals on the three axes (module docstring for the models and sources).

    Parameters
    ----------
    otolith : OtolithModel
    canal : CanalModel

    Examples
    --------
    >>> VestibularModel().discrete(0.04).A.shape
    (15, 15)
    """

    otolith: OtolithModel = field(default_factory=OtolithModel)
    canal: CanalModel = field(default_factory=CanalModel)

    def __post_init__(self) -> None:
        if not isinstance(self.otolith, OtolithModel) or not isinstance(self.canal, CanalModel):
            raise ValueError("expected an OtolithModel and a CanalModel")

    def discrete(self, dt: float) -> DiscreteVestibular:
        """The six channels discretised by zero-order hold at step ``dt`` [s].

        Parameters
        ----------
        dt : float
            Sample step [s], positive.

        Returns
        -------
        DiscreteVestibular
            Read-only arrays.

        Raises
        ------
        ValueError
            A step that is not a positive finite number.
        """
        dt = finite_number(dt, "vestibular step dt", lo=0.0, lo_open=True)
        blocks = []
        for organ in (self.otolith,) * 3 + (self.canal,) * 3:
            A, B, C, D = state_space(*organ.transfer_function())
            Ad, Bd = _zoh(A, B, dt)
            blocks.append((Ad, Bd, C, D))
        n = sum(b[0].shape[0] for b in blocks)
        A = np.zeros((n, n))
        B = np.zeros((n, 6))
        C = np.zeros((6, n))
        D = np.zeros((6, 6))
        row = 0
        for j, (Ad, Bd, Cc, Dc) in enumerate(blocks):
            k = Ad.shape[0]
            A[row : row + k, row : row + k] = Ad
            B[row : row + k, j] = Bd[:, 0]
            C[j, row : row + k] = Cc[0]
            D[j, j] = Dc[0, 0]
            row += k
        return DiscreteVestibular(readonly(A), readonly(B), readonly(C), readonly(D), dt)

    def response(self, specific_force, angular_velocity, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Felt specific force and angular velocity of sampled inputs, from rest.

        Each input sample is held for ``dt`` (zero-order hold); the outputs are
        at the samples.

        Parameters
        ----------
        specific_force : array_like, shape (n, 3)
            Specific force [m/s^2] in the rider's frame.
        angular_velocity : array_like, shape (n, 3)
            Angular velocity [rad/s] in the rider's frame.
        dt : float
            Sample step [s].

        Returns
        -------
        felt_force : ndarray, shape (n, 3)
            Otolith outputs [m/s^2 equivalent].
        felt_angular_velocity : ndarray, shape (n, 3)
            Canal outputs [rad/s equivalent].

        Raises
        ------
        ValueError
            Shapes other than (n, 3) and (n, 3) with one n, or non-finite values.
        """
        f = as_float_array(specific_force, "specific_force")
        w = as_float_array(angular_velocity, "angular_velocity")
        if f.ndim != 2 or f.shape[1] != 3 or w.shape != f.shape:
            raise ValueError(
                f"expected specific_force and angular_velocity of one shape (n, 3), got {f.shape} "
                f"and {w.shape}"
            )
        if not (np.isfinite(f).all() and np.isfinite(w).all()):
            raise ValueError("specific_force and angular_velocity must be finite")
        sys = self.discrete(dt)
        u = np.concatenate([f, w], axis=1)
        z = np.zeros(sys.A.shape[0])
        out = np.empty_like(u)
        for k in range(u.shape[0]):
            out[k] = sys.C @ z + sys.D @ u[k]
            z = sys.A @ z + sys.B @ u[k]
        return out[:, :3], out[:, 3:]
