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
    >>> Expression("__import__('os')")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: unknown function '__import__'; allowed: sin, cos, tan, exp, log, sqrt, asin, acos, ...
    """

    def __init__(self, text: str | float):
        self._graph = symbolic.Graph()
        self._root = self._read(self._graph, text)
        self._text = text if isinstance(text, str) else repr(float(text))
        self._program = None

    @staticmethod
    def _read(graph: symbolic.Graph, text: str | float) -> int:
        """The node of ``text`` (an expression or a number) in ``graph``."""
        if isinstance(text, bool):
            raise ValueError(f"expected an expression or a number, got {text!r}")
        if isinstance(text, (int, float)):
            try:
                v = float(text)
            except OverflowError:
                raise ValueError(f"number {str(text)[:20]}... is too large for a float") from None
            if not math.isfinite(v):
                raise ValueError(f"number must be finite, got {text!r}")
            return graph.const(v)
        if not isinstance(text, str):
            raise ValueError(f"expected an expression or a number, got {text!r}")
        return symbolic.parse(graph, text)

    @classmethod
    def _node(cls, graph: symbolic.Graph, root: int, text: str | None = None) -> Expression:
        f = cls.__new__(cls)
        f._graph, f._root, f._text, f._program = graph, root, text, None
        return f

    @property
    def text(self) -> str:
        """The expression as given; for a derivative its symbolic form, or ``d/ds(...)`` when that is long."""
        if self._text is None:
            self._text = self._graph.show(self._root) or "d/ds(...)"
        return self._text

    def __repr__(self) -> str:
        return f"Expression({self.text!r})"

    @property
    def is_constant(self) -> bool:
        """The expression does not depend on s."""
        return self._graph.is_const(self._root)

    @property
    def node_count(self) -> int:
        """Nodes an evaluation computes: the size of the expression as a DAG (equal subterms counted once)."""
        return len(self._evaluation())

    def _evaluation(self) -> symbolic.Program:
        if self._program is None:
            self._program = self._graph.program([self._root])
        return self._program

    def derivative(self) -> Expression:
        """d/ds of the expression (symbolic; it shares the subterms of this one)."""
        return Expression._node(self._graph, self._graph.derive(self._root))

    def __call__(self, s: ArrayLike) -> np.ndarray:
        """Values at s, shape of s; NaN or inf where the expression is undefined (never raises for them)."""
        s = np.asarray(s, dtype=float)
        return self._evaluation()(s.reshape(-1))[0].reshape(s.shape)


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
    da1 = dp[:, None] * np.column_stack([-cy * sp, -sy * sp, -cp]) + dy[:, None] * np.column_stack(
        [-sy * cp, cy * cp, zero]
    )
    da2 = dy[:, None] * np.column_stack([-cy, -sy, zero])
    d_omega = (
        dd_rpy[:, 0:1] * a1
        + dd_rpy[:, 1:2] * a2
        + dd_rpy[:, 2:3] * a3
        + dr[:, None] * da1
        + dp[:, None] * da2
    )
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
    ):
        super().__init__(s_start, s_end)
        graph = symbolic.Graph()  # one DAG for all six coordinates: shared subterms are evaluated once
        self.expressions: dict[str, Expression] = {}
        roots = {}
        for name, text in zip(COORDINATES, (x, y, z, roll, pitch, yaw)):
            try:
                f = Expression._read(graph, text)
                d = graph.derive(f)
                roots[name] = (f, d, graph.derive(d))
            except ValueError as exc:
                raise ExpressionError(name, str(exc)) from None
            self.expressions[name] = Expression._node(
                graph, f, text if isinstance(text, str) else repr(float(text))
            )
        # evaluation order: position, velocity, acceleration of x y z, then of roll pitch yaw
        slots = [(n, k) for group in (COORDINATES[:3], COORDINATES[3:]) for k in range(3) for n in group]
        self._program = graph.program([roots[n][k] for n, k in slots])
        self._pose_program = graph.program([roots[n][0] for n in COORDINATES])  # poses need no derivatives
        s = np.linspace(self.s_start, self.s_end, self._CHECK_POINTS)
        values = dict(zip(slots, self._program(s)))
        for name in COORDINATES:
            for k in range(3):
                bad = ~np.isfinite(values[name, k])
                if bad.any():
                    what = ("", "the first derivative of ", "the second derivative of ")[k]
                    raise ExpressionError(
                        name,
                        f"{what}{self.expressions[name].text!r} is not finite at s = {s[np.argmax(bad)]:g}",
                    )
        if all(graph.is_const(roots[n][0]) for n in COORDINATES):
            raise ValueError("expression path does not move: every coordinate is constant")

    def _poses(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = self._pose_program(s)
        return np.column_stack(v[:3]), np.column_stack(v[3:])

    def _evaluate(self, s: np.ndarray) -> tuple[np.ndarray, ...]:
        v = self._program(s)
        pos, dpos, ddpos, rpy, drpy, ddrpy = (np.column_stack(v[k : k + 3]) for k in range(0, 18, 3))
        with np.errstate(all="ignore"):  # non-finite orientations stay non-finite, without warnings
            omega, d_omega = _rpy_motion(rpy, drpy, ddrpy)
        return pos, rpy, dpos, ddpos, omega, d_omega
