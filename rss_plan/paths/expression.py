"""Expression paths: x, y, z, roll, pitch, yaw given as expressions in s.

:class:`Expression` is one real expression in s in the safe language of
:mod:`rss_plan.paths.symbolic` (no Python is evaluated), with symbolic
derivatives; :class:`ExpressionPath` puts six of them together into a task
path whose first and second derivatives are exact. Errors name the
coordinate as data (:class:`ExpressionError`), so a problem-file reader can
name the key without parsing the message.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..errors import RSSPlanError
from . import symbolic
from .base import BasePath, PathKind

__all__ = ["Expression", "ExpressionPath", "ExpressionError", "COORDINATES"]

COORDINATES = ("x", "y", "z", "roll", "pitch", "yaw")


class ExpressionError(RSSPlanError, ValueError):
    """An expression of an :class:`ExpressionPath` that cannot be used, naming its coordinate.

    Attributes
    ----------
    key : str
        The coordinate, one of :data:`COORDINATES`.
    reason : str
        What is wrong, without the coordinate.
    """

    def __init__(self, key: str, reason: str):
        super().__init__(f"{key}: {reason}")
        self.key = key
        self.reason = reason


class Expression:
    """A real expression in the path parameter s, read without evaluating Python.

    Allowed: numbers, ``s``, ``pi``, ``e``, ``+ - * / **``, unary minus,
    parentheses and the one-argument functions ``sin cos tan exp log sqrt asin
    acos atan sinh cosh tanh``. Anything else (names, attributes, calls,
    subscripts, comparisons, lambdas ...) is rejected when parsed.

    Parameters
    ----------
    text : str or float
        The expression, or a number.

    Raises
    ------
    ValueError
        Syntax errors and anything outside the allowed forms, with the reason.

    Examples
    --------
    >>> f = Expression("30 * sin(0.4 * s)")
    >>> float(f(np.array([0.0]))[0]), float(f.derivative()(np.array([0.0]))[0])
    (0.0, 12.0)
    >>> Expression("__import__('os')")
    Traceback (most recent call last):
    ...
    ValueError: unknown function '__import__'; allowed: sin, cos, tan, exp, log, sqrt, asin, acos, atan, sinh, cosh, tanh
    """

    def __init__(self, text: str | float):
        if isinstance(text, bool):
            raise ValueError(f"expected an expression or a number, got {text!r}")
        if isinstance(text, (int, float)):
            if not math.isfinite(float(text)):
                raise ValueError(f"number must be finite, got {text!r}")
            self._tree = symbolic.const(text)
            self.text = repr(float(text))
            return
        if not isinstance(text, str):
            raise ValueError(f"expected an expression or a number, got {text!r}")
        self._tree = symbolic.parse(text)
        self.text = text

    @classmethod
    def _from_tree(cls, tree) -> Expression:
        f = cls.__new__(cls)
        f._tree = tree
        f.text = symbolic.show(tree)
        return f

    def __repr__(self) -> str:
        return f"Expression({self.text!r})"

    @property
    def is_constant(self) -> bool:
        """The expression does not depend on s."""
        return self._tree[0] == "const"

    def derivative(self) -> Expression:
        """d/ds of the expression (symbolic)."""
        return Expression._from_tree(symbolic.derive(self._tree))

    def __call__(self, s: ArrayLike) -> np.ndarray:
        """Values at s, shape of s; NaN or inf where the expression is undefined (never raises for them)."""
        s = np.asarray(s, dtype=float)
        with np.errstate(all="ignore"):
            return np.broadcast_to(symbolic.evaluate(self._tree, s), s.shape).astype(float)


def _rpy_motion(rpy: np.ndarray, d_rpy: np.ndarray, dd_rpy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angular velocity per unit s and its s-derivative (base frame) of a roll-pitch-yaw curve.

    R = Rz(yaw) Ry(pitch) Rx(roll): omega = roll' Rz Ry e_x + pitch' Rz e_y + yaw' e_z.
    """
    _, p, y = rpy.T
    dr, dp, dy = d_rpy.T
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    zero, one = np.zeros_like(p), np.ones_like(p)
    a1 = np.column_stack([cy * cp, sy * cp, -sp])
    a2 = np.column_stack([-sy, cy, zero])
    a3 = np.column_stack([zero, zero, one])
    omega = dr[:, None] * a1 + dp[:, None] * a2 + dy[:, None] * a3
    da1 = dp[:, None] * np.column_stack([-cy * sp, -sy * sp, -cp]) + dy[:, None] * np.column_stack([-sy * cp, cy * cp, zero])
    da2 = dy[:, None] * np.column_stack([-cy, -sy, zero])
    d_omega = dd_rpy[:, 0:1] * a1 + dd_rpy[:, 1:2] * a2 + dd_rpy[:, 2:3] * a3 + dr[:, None] * da1 + dp[:, None] * da2
    return omega, d_omega


class ExpressionPath(BasePath):
    """A pose curve given by expressions in s (see :class:`Expression`).

    Parameters
    ----------
    x, y, z : str or float
        Position expressions [mm].
    roll, pitch, yaw : str or float
        Orientation expressions [rad]; default 0.
    s_start, s_end : float
        Parameter range.
    max_speed : float
        See :class:`~rss_plan.paths.TaskPath`.

    Raises
    ------
    ExpressionError
        An expression that does not parse, or that (or whose first two
        derivatives) is not finite somewhere on a check grid of the range;
        ``key`` names the coordinate.
    ValueError
        A bad range or speed limit, or a path that does not move.

    Examples
    --------
    >>> path = ExpressionPath("20 * sin(s)", "10 * sin(2 * s)", 240, s_start=0, s_end=2 * np.pi)
    >>> path.evaluate([0.0]).d_position.tolist()
    [[20.0, 20.0, 0.0]]
    """

    kind = PathKind.EXPRESSION
    _CHECK_POINTS = 513

    def __init__(
        self,
        x: str | float,
        y: str | float,
        z: str | float,
        roll: str | float = 0.0,
        pitch: str | float = 0.0,
        yaw: str | float = 0.0,
        *,
        s_start: float,
        s_end: float,
        max_speed: float = math.inf,
    ):
        super().__init__(s_start, s_end, None, max_speed)
        self.expressions: dict[str, Expression] = {}
        derivatives = {}
        for name, text in zip(COORDINATES, (x, y, z, roll, pitch, yaw)):
            try:
                f = Expression(text)
                d = f.derivative()
                derivatives[name] = (f, d, d.derivative())
            except ValueError as exc:
                raise ExpressionError(name, str(exc)) from None
            self.expressions[name] = f
        self._funcs = derivatives
        s = np.linspace(self.s_start, self.s_end, self._CHECK_POINTS)
        for name, fs in derivatives.items():
            for order, f in enumerate(fs):
                bad = ~np.isfinite(f(s))
                if bad.any():
                    what = ("", "the first derivative of ", "the second derivative of ")[order]
                    raise ExpressionError(name, f"{what}{self.expressions[name].text!r} is not finite at s = {s[np.argmax(bad)]:g}")
        if all(derivatives[n][0].is_constant for n in derivatives):
            raise ValueError("expression path does not move: every coordinate is constant")

    def _evaluate(self, s: np.ndarray) -> tuple[np.ndarray, ...]:
        def stack(names, order):
            return np.column_stack([self._funcs[n][order](s) for n in names])

        pos, dpos, ddpos = (stack("xyz", k) for k in range(3))
        rpy, drpy, ddrpy = (stack(("roll", "pitch", "yaw"), k) for k in range(3))
        omega, d_omega = _rpy_motion(rpy, drpy, ddrpy)
        return pos, rpy, dpos, ddpos, omega, d_omega
