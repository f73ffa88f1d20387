"""Task paths: platform poses along a path parameter s, with exact s-derivatives.

A task path maps s in ``[s_start, s_end]`` to a platform pose (position of O
[mm], roll-pitch-yaw [rad], CONVENTIONS "Frames and the pose") and gives the
first and second derivatives of the position and the angular velocity (and
its derivative) per unit of s, in the base frame. The kinds:

- :class:`HelixPath`, the paper's eq. (9): ``x = cx + radius sin(omega s)``,
  ``y = cy + radius cos(omega s)``, ``z = z0 + pitch s``;
- :class:`LinePath`: a straight segment, orientation slerped;
- :class:`CirclePath`: a circle about a centre in the plane normal to ``normal``;
- :class:`ExpressionPath`: x, y, z, roll, pitch, yaw as expressions in s,
  read by a small parser that knows numbers, ``s``, ``+ - * / **``, unary
  minus, parentheses, ``pi``, ``e`` and a list of smooth functions, and
  nothing else (no Python is evaluated); derivatives are taken symbolically;
- :class:`WaypointPath`: waypoint j at s = j, a natural cubic spline in
  position (C2) and a :class:`scipy.spatial.transform.RotationSpline` in
  orientation (two waypoints: the straight segment with slerp).

The ``[path]`` table of a problem file is read by :mod:`rss_plan.problem.path`.
"""

from __future__ import annotations

import ast
import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, RotationSpline

from .._kernels import spline as _ks

__all__ = [
    "PathSample",
    "TaskPath",
    "HelixPath",
    "LinePath",
    "CirclePath",
    "ExpressionPath",
    "Expression",
    "WaypointPath",
    "PATH_KINDS",
]

PATH_KINDS = ("helix", "line", "circle", "waypoints", "expression")


def _readonly(arr) -> np.ndarray:
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class PathSample:
    """Poses of a task path at parameters s, with their s-derivatives.

    Attributes
    ----------
    s : ndarray, shape (n,)
        Path parameter.
    position : ndarray, shape (n, 3)
        Platform centre O in the base frame [mm].
    orientation : ndarray, shape (n, 3)
        Roll, pitch, yaw [rad].
    d_position, dd_position : ndarray, shape (n, 3)
        dO/ds [mm] and d2O/ds2 [mm], per unit of s.
    omega, d_omega : ndarray, shape (n, 3)
        Angular velocity per unit of s and its s-derivative, base frame [rad].
    """

    s: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    d_position: np.ndarray
    dd_position: np.ndarray
    omega: np.ndarray
    d_omega: np.ndarray

    def __post_init__(self) -> None:
        for name in ("s", "position", "orientation", "d_position", "dd_position", "omega", "d_omega"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))


class TaskPath:
    """Base of the task paths: a pose for each s in ``[s_start, s_end]``.

    Attributes
    ----------
    s_start, s_end : float
        The parameter range, ``s_start < s_end``.
    waypoint_s : ndarray, shape (m,) or None
        Parameters of the waypoints; None for parametric paths.
    max_speed : float
        Speed limit of the platform centre along this path [mm/s]; ``inf``
        for none (problem key ``max_speed_mm_s``).
    kind : str
        One of :data:`PATH_KINDS`.
    """

    kind = "path"

    def __init__(self, s_start: float, s_end: float, waypoint_s=None, max_speed: float = math.inf):
        s_start, s_end = float(s_start), float(s_end)
        if not (math.isfinite(s_start) and math.isfinite(s_end) and s_start < s_end):
            raise ValueError(f"expected finite s_start < s_end, got [{s_start}, {s_end}]")
        max_speed = float(max_speed)
        if not max_speed > 0:
            raise ValueError(f"max_speed must be positive [mm/s], got {max_speed}")
        self.s_start = s_start
        self.s_end = s_end
        self.waypoint_s = None if waypoint_s is None else _readonly(waypoint_s)
        self.max_speed = max_speed

    def __repr__(self) -> str:
        return f"{type(self).__name__}(s=[{self.s_start:g}, {self.s_end:g}])"

    def evaluate(self, s) -> PathSample:
        """Poses and their s-derivatives at parameters s.

        Parameters
        ----------
        s : array_like, shape (n,)
            Path parameters in ``[s_start, s_end]`` (a scalar is read as n = 1).

        Returns
        -------
        PathSample

        Raises
        ------
        ValueError
            s not one-dimensional, not finite or outside the range (beyond a
            relative 1e-9).

        Examples
        --------
        >>> path = HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0)
        >>> path.evaluate([0.0 + 1.0]).position.round(3).tolist()
        [[11.683, 27.632, 226.5]]
        """
        s = self._parameters(s)
        return PathSample(s, *self._evaluate(s))

    def poses(self, s) -> tuple[np.ndarray, np.ndarray]:
        """Poses at parameters s, without derivatives (what a feasibility check needs).

        Equal to ``evaluate(s).position`` and ``evaluate(s).orientation``;
        cheaper where the derivatives cost (waypoint paths).

        Parameters
        ----------
        s : array_like, shape (n,)
            As for :meth:`evaluate`.

        Returns
        -------
        position : ndarray, shape (n, 3)
            [mm].
        orientation : ndarray, shape (n, 3)
            Roll, pitch, yaw [rad].

        Raises
        ------
        ValueError
            As for :meth:`evaluate`.

        Examples
        --------
        >>> pos, rpy = LinePath([0, 0, 240], [10, 0, 240]).poses([0.5])
        >>> pos.tolist(), rpy.tolist()
        ([[5.0, 0.0, 240.0]], [[0.0, 0.0, 0.0]])
        """
        return self._poses(self._parameters(s))

    def _parameters(self, s) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if s.ndim != 1:
            raise ValueError(f"expected path parameters of shape (n,), got {s.shape}")
        if not np.isfinite(s).all():
            raise ValueError("path parameters must be finite")
        slack = 1e-9 * max(1.0, abs(self.s_start), abs(self.s_end))
        if s.size and (s.min() < self.s_start - slack or s.max() > self.s_end + slack):
            raise ValueError(f"path parameters must lie in [{self.s_start:g}, {self.s_end:g}], got [{s.min():g}, {s.max():g}]")
        return np.clip(s, self.s_start, self.s_end)

    def _poses(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pos, rpy = self._evaluate(s)[:2]
        return np.asarray(pos, dtype=float), np.asarray(rpy, dtype=float)

    def sample(self, n: int) -> PathSample:
        """``n`` evenly spaced parameters from ``s_start`` to ``s_end``, ends included.

        Examples
        --------
        >>> LinePath([0, 0, 240], [10, 0, 240]).sample(3).position[:, 0].tolist()
        [0.0, 5.0, 10.0]
        """
        if not isinstance(n, (int, np.integer)) or n < 2:
            raise ValueError(f"expected an integer n >= 2, got {n!r}")
        return self.evaluate(np.linspace(self.s_start, self.s_end, int(n)))

    def _evaluate(self, s: np.ndarray):
        raise NotImplementedError


def _fixed_orientation(rpy, n: int):
    rpy = np.broadcast_to(np.asarray(rpy, dtype=float), (n, 3))
    zero = np.zeros((n, 3))
    return rpy, zero, zero


def _vector(value, name: str, length: int = 3) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (length,):
        raise ValueError(f"expected {name} of shape ({length},), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


class HelixPath(TaskPath):
    """The paper's spiral (eq. 9) and its kin, with a fixed orientation.

    ``x = cx + radius sin(omega s)``, ``y = cy + radius cos(omega s)``,
    ``z = z0 + pitch s``.

    Parameters
    ----------
    radius : float
        [mm].
    omega : float
        [rad per unit of s].
    pitch : float
        Rise per unit of s [mm].
    z0 : float
        Height at s = 0 [mm].
    s_start, s_end : float
        Parameter range.
    orientation : array_like, shape (3,)
        Fixed roll, pitch, yaw [rad]; default zero.
    center : array_like, shape (2,)
        (cx, cy) [mm]; default (0, 0).
    max_speed : float
        See :class:`TaskPath`.

    Examples
    --------
    >>> p = HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0).evaluate([1.0])
    >>> p.d_position.round(4).tolist()
    [[11.0527, -4.673, 1.5]]
    """

    kind = "helix"

    def __init__(self, radius, omega, pitch, z0, s_start, s_end, orientation=(0.0, 0.0, 0.0), center=(0.0, 0.0), max_speed=math.inf):
        super().__init__(s_start, s_end, None, max_speed)
        self.radius, self.omega, self.pitch, self.z0 = (float(v) for v in (radius, omega, pitch, z0))
        if not all(math.isfinite(v) for v in (self.radius, self.omega, self.pitch, self.z0)):
            raise ValueError("helix radius, omega, pitch and z0 must be finite")
        if self.radius < 0:
            raise ValueError(f"helix radius must be >= 0 [mm], got {self.radius}")
        if self.radius * self.omega == 0 and self.pitch == 0:
            raise ValueError("helix does not move: radius * omega and pitch are both zero")
        self.orientation = _readonly(_vector(orientation, "orientation"))
        self.center = _readonly(_vector(center, "center", 2))

    def _evaluate(self, s):
        r, w = self.radius, self.omega
        sin, cos = np.sin(w * s), np.cos(w * s)
        one, zero = np.ones_like(s), np.zeros_like(s)
        pos = np.column_stack([self.center[0] + r * sin, self.center[1] + r * cos, self.z0 + self.pitch * s])
        dpos = np.column_stack([r * w * cos, -r * w * sin, self.pitch * one])
        ddpos = np.column_stack([-r * w * w * sin, -r * w * w * cos, zero])
        rpy, omega, d_omega = _fixed_orientation(self.orientation, len(s))
        return pos, rpy, dpos, ddpos, omega, d_omega


class LinePath(TaskPath):
    """A straight segment from ``start`` to ``end``, orientation slerped.

    Parameters
    ----------
    start, end : array_like, shape (3,)
        End positions [mm].
    orientation, end_orientation : array_like, shape (3,)
        Roll, pitch, yaw at the ends [rad]; default zero and ``orientation``.
        Between them the rotation turns about one fixed axis at a constant rate.
    s_start, s_end : float
        Parameter range, default [0, 1].
    max_speed : float
        See :class:`TaskPath`.

    Examples
    --------
    >>> LinePath([0, 0, 240], [0, 0, 250], s_end=2.0).evaluate([1.0]).position.tolist()
    [[0.0, 0.0, 245.0]]
    """

    kind = "line"

    def __init__(self, start, end, orientation=(0.0, 0.0, 0.0), end_orientation=None, s_start=0.0, s_end=1.0, max_speed=math.inf):
        super().__init__(s_start, s_end, None, max_speed)
        self.start = _readonly(_vector(start, "start"))
        self.end = _readonly(_vector(end, "end"))
        self.orientation = _readonly(_vector(orientation, "orientation"))
        self.end_orientation = _readonly(self.orientation if end_orientation is None else _vector(end_orientation, "end_orientation"))
        r0 = Rotation.from_euler("xyz", self.orientation)
        self._r0 = r0
        self._rotvec = (Rotation.from_euler("xyz", self.end_orientation) * r0.inv()).as_rotvec()
        if np.array_equal(self.start, self.end) and not np.any(self._rotvec):
            raise ValueError("line does not move: start equals end and the orientation does not change")

    def _evaluate(self, s):
        length = self.s_end - self.s_start
        lam = (s - self.s_start) / length
        pos = self.start + lam[:, None] * (self.end - self.start)
        dpos = np.broadcast_to((self.end - self.start) / length, pos.shape)
        zero = np.zeros_like(pos)
        rot = Rotation.from_rotvec(lam[:, None] * self._rotvec) * self._r0
        omega = np.broadcast_to(self._rotvec / length, pos.shape)
        return pos, rot.as_euler("xyz"), dpos, zero, omega, zero


class CirclePath(TaskPath):
    """A circle at a fixed orientation: ``O = c + radius (cos a e1 + sin a e2)``.

    ``a = phase + omega s``; e1 is the base x axis projected on the circle's
    plane (the y axis where the normal is along x), ``e2 = normal x e1``.

    Parameters
    ----------
    center : array_like, shape (3,)
        [mm].
    radius : float
        [mm], positive.
    s_start, s_end : float
        Parameter range, default one turn ``[0, 2 pi]``.
    normal : array_like, shape (3,)
        Normal of the circle's plane; default the base z axis.
    omega : float
        [rad per unit of s], nonzero; default 1.
    phase : float
        Angle at s = 0 [rad].
    orientation : array_like, shape (3,)
        Fixed roll, pitch, yaw [rad].
    max_speed : float
        See :class:`TaskPath`.

    Examples
    --------
    >>> CirclePath([0, 0, 240], 20.0).evaluate([0.0, np.pi / 2]).position.round(9).tolist()
    [[20.0, 0.0, 240.0], [0.0, 20.0, 240.0]]
    """

    kind = "circle"

    def __init__(
        self,
        center,
        radius,
        s_start=0.0,
        s_end=2 * math.pi,
        normal=(0.0, 0.0, 1.0),
        omega=1.0,
        phase=0.0,
        orientation=(0.0, 0.0, 0.0),
        max_speed=math.inf,
    ):
        super().__init__(s_start, s_end, None, max_speed)
        self.center = _readonly(_vector(center, "center"))
        self.radius, self.omega, self.phase = float(radius), float(omega), float(phase)
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"circle radius must be positive [mm], got {radius}")
        if not (math.isfinite(self.omega) and self.omega != 0):
            raise ValueError(f"circle omega must be finite and nonzero, got {omega}")
        if not math.isfinite(self.phase):
            raise ValueError(f"circle phase must be finite, got {phase}")
        n = _vector(normal, "normal")
        if not np.linalg.norm(n) > 0:
            raise ValueError("circle normal must not be zero")
        n = n / np.linalg.norm(n)
        ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = ref - n * (ref @ n)
        e1 /= np.linalg.norm(e1)
        self.normal = _readonly(n)
        self._e1, self._e2 = e1, np.cross(n, e1)
        self.orientation = _readonly(_vector(orientation, "orientation"))

    def _evaluate(self, s):
        a = self.phase + self.omega * s
        c, sn = np.cos(a)[:, None], np.sin(a)[:, None]
        r, w = self.radius, self.omega
        pos = self.center + r * (c * self._e1 + sn * self._e2)
        dpos = r * w * (-sn * self._e1 + c * self._e2)
        ddpos = -r * w * w * (c * self._e1 + sn * self._e2)
        rpy, omega, domega = _fixed_orientation(self.orientation, len(s))
        return pos, rpy, dpos, ddpos, omega, domega


# ---------------------------------------------------------------------------
# safe expressions in s, with symbolic derivatives
# ---------------------------------------------------------------------------
_FUNCTIONS = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "exp": np.exp,
    "log": np.log,
    "sqrt": np.sqrt,
    "asin": np.arcsin,
    "acos": np.arccos,
    "atan": np.arctan,
    "sinh": np.sinh,
    "cosh": np.cosh,
    "tanh": np.tanh,
}
_CONSTANTS = {"pi": math.pi, "e": math.e}
_MAX_EXPRESSION = 2000


# Expression trees are tuples: ("const", v), ("s",), (op, a, b) for op in add sub
# mul div pow, ("neg", a) and ("call", name, a).
def _const(v: float):
    return ("const", float(v))


def _is(node, value: float) -> bool:
    return node[0] == "const" and node[1] == value


def _fold(op, *args):
    """Build a node, folding constants and trivial identities."""
    if all(a[0] == "const" for a in args if isinstance(a, tuple)) and op != "call":
        vals = [a[1] for a in args]
        with np.errstate(all="ignore"):
            v = float(_apply(op, *[np.float64(x) for x in vals]))
        if not math.isfinite(v):
            raise ValueError(f"the constant part {op}{tuple(vals)} is not finite")
        return _const(v)
    if op == "add":
        a, b = args
        if _is(a, 0.0):
            return b
        if _is(b, 0.0):
            return a
    elif op == "sub":
        a, b = args
        if _is(b, 0.0):
            return a
        if _is(a, 0.0):
            return _fold("neg", b)
    elif op == "mul":
        a, b = args
        if _is(a, 0.0) or _is(b, 0.0):
            return _const(0.0)
        if _is(a, 1.0):
            return b
        if _is(b, 1.0):
            return a
    elif op == "div":
        a, b = args
        if _is(a, 0.0):
            return _const(0.0)
        if _is(b, 1.0):
            return a
    elif op == "pow":
        a, b = args
        if _is(b, 1.0):
            return a
        if _is(b, 0.0):
            return _const(1.0)
    elif op == "neg":
        (a,) = args
        if a[0] == "neg":
            return a[1]
    return (op, *args)


def _apply(op, *v):
    if op == "add":
        return v[0] + v[1]
    if op == "sub":
        return v[0] - v[1]
    if op == "mul":
        return v[0] * v[1]
    if op == "div":
        return v[0] / v[1]
    if op == "pow":
        return np.power(v[0], v[1])
    if op == "neg":
        return -v[0]
    raise AssertionError(op)


def _call(name, a):
    if a[0] == "const":
        with np.errstate(all="ignore"):
            v = float(_FUNCTIONS[name](np.float64(a[1])))
        if not math.isfinite(v):
            raise ValueError(f"{name}({a[1]:g}) is not finite")
        return _const(v)
    return ("call", name, a)


def _parse(node):
    if isinstance(node, ast.Expression):
        return _parse(node.body)
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise ValueError(f"only real numbers are allowed, got {node.value!r}")
        return _const(node.value)
    if isinstance(node, ast.Name):
        if node.id == "s":
            return ("s",)
        if node.id in _CONSTANTS:
            return _const(_CONSTANTS[node.id])
        raise ValueError(f"unknown name {node.id!r}; allowed: s, {', '.join(_CONSTANTS)} and the functions {', '.join(_FUNCTIONS)}")
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        inner = _parse(node.operand)
        return _fold("neg", inner) if isinstance(node.op, ast.USub) else inner
    if isinstance(node, ast.BinOp):
        ops = {ast.Add: "add", ast.Sub: "sub", ast.Mult: "mul", ast.Div: "div", ast.Pow: "pow"}
        op = ops.get(type(node.op))
        if op is None:
            raise ValueError(f"operator {type(node.op).__name__} is not allowed; use + - * / **")
        return _fold(op, _parse(node.left), _parse(node.right))
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            raise ValueError(f"only the functions {', '.join(_FUNCTIONS)} may be called, by name")
        if node.func.id not in _FUNCTIONS:
            raise ValueError(f"unknown function {node.func.id!r}; allowed: {', '.join(_FUNCTIONS)}")
        if node.keywords or len(node.args) != 1:
            raise ValueError(f"{node.func.id}() takes exactly one argument")
        return _call(node.func.id, _parse(node.args[0]))
    raise ValueError(f"{type(node).__name__} is not allowed in an expression")


def _derive(n):
    kind = n[0]
    if kind == "const":
        return _const(0.0)
    if kind == "s":
        return _const(1.0)
    if kind in ("add", "sub"):
        return _fold(kind, _derive(n[1]), _derive(n[2]))
    if kind == "neg":
        return _fold("neg", _derive(n[1]))
    if kind == "mul":
        a, b = n[1], n[2]
        return _fold("add", _fold("mul", _derive(a), b), _fold("mul", a, _derive(b)))
    if kind == "div":
        a, b = n[1], n[2]
        return _fold("sub", _fold("div", _derive(a), b), _fold("div", _fold("mul", a, _derive(b)), _fold("pow", b, _const(2.0))))
    if kind == "pow":
        a, b = n[1], n[2]
        da = _derive(a)
        if b[0] == "const":
            return _fold("mul", _fold("mul", b, _fold("pow", a, _const(b[1] - 1.0))), da)
        # a**b = exp(b log a): d = a**b (b' log a + b a' / a)
        return _fold("mul", n, _fold("add", _fold("mul", _derive(b), _call("log", a)), _fold("div", _fold("mul", b, da), a)))
    if kind == "call":
        name, a = n[1], n[2]
        da = _derive(a)
        if _is(da, 0.0):
            return _const(0.0)
        one = _const(1.0)
        outer = {
            "sin": lambda: _call("cos", a),
            "cos": lambda: _fold("neg", _call("sin", a)),
            "tan": lambda: _fold("div", one, _fold("pow", _call("cos", a), _const(2.0))),
            "exp": lambda: n,
            "log": lambda: _fold("div", one, a),
            "sqrt": lambda: _fold("div", _const(0.5), n),
            "asin": lambda: _fold("div", one, _call("sqrt", _fold("sub", one, _fold("pow", a, _const(2.0))))),
            "acos": lambda: _fold("neg", _fold("div", one, _call("sqrt", _fold("sub", one, _fold("pow", a, _const(2.0)))))),
            "atan": lambda: _fold("div", one, _fold("add", one, _fold("pow", a, _const(2.0)))),
            "sinh": lambda: _call("cosh", a),
            "cosh": lambda: _call("sinh", a),
            "tanh": lambda: _fold("sub", one, _fold("pow", n, _const(2.0))),
        }[name]()
        return _fold("mul", outer, da)
    raise AssertionError(kind)


def _evaluate_node(n, s: np.ndarray) -> np.ndarray:
    kind = n[0]
    if kind == "const":
        return np.full_like(s, n[1])
    if kind == "s":
        return s
    if kind == "call":
        return _FUNCTIONS[n[1]](_evaluate_node(n[2], s))
    if kind == "neg":
        return -_evaluate_node(n[1], s)
    return _apply(kind, _evaluate_node(n[1], s), _evaluate_node(n[2], s))


def _show(n) -> str:
    kind = n[0]
    if kind == "const":
        return repr(n[1])
    if kind == "s":
        return "s"
    if kind == "call":
        return f"{n[1]}({_show(n[2])})"
    if kind == "neg":
        return f"(-{_show(n[1])})"
    sym = {"add": "+", "sub": "-", "mul": "*", "div": "/", "pow": "**"}[kind]
    return f"({_show(n[1])} {sym} {_show(n[2])})"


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

    def __init__(self, text):
        if isinstance(text, bool):
            raise ValueError(f"expected an expression or a number, got {text!r}")
        if isinstance(text, (int, float)):
            self._tree = _const(text)
            self.text = repr(float(text))
            if not math.isfinite(float(text)):
                raise ValueError(f"number must be finite, got {text!r}")
            return
        if isinstance(text, tuple):  # an already parsed tree (from derivative())
            self._tree = text
            self.text = _show(text)
            return
        if not isinstance(text, str):
            raise ValueError(f"expected an expression or a number, got {text!r}")
        if len(text) > _MAX_EXPRESSION:
            raise ValueError(f"expression longer than {_MAX_EXPRESSION} characters")
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except SyntaxError as exc:
            raise ValueError(f"not a valid expression: {exc.msg}") from None
        try:
            self._tree = _parse(tree)
        except RecursionError:
            raise ValueError("expression nested too deeply") from None
        self.text = text

    def __repr__(self) -> str:
        return f"Expression({self.text!r})"

    @property
    def is_constant(self) -> bool:
        """The expression does not depend on s."""
        return self._tree[0] == "const"

    def derivative(self) -> Expression:
        """d/ds of the expression (symbolic)."""
        return Expression(_derive(self._tree))

    def __call__(self, s: np.ndarray) -> np.ndarray:
        """Values at s, shape of s; NaN or inf where the expression is undefined."""
        s = np.asarray(s, dtype=float)
        with np.errstate(all="ignore"):
            return np.broadcast_to(_evaluate_node(self._tree, s), s.shape).astype(float)


def _rpy_motion(rpy, d_rpy, dd_rpy):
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


class ExpressionPath(TaskPath):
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
        See :class:`TaskPath`.

    Raises
    ------
    ValueError
        An expression that does not parse, or that (or whose first two
        derivatives) is not finite somewhere on a check grid of the range;
        the message names the coordinate.

    Examples
    --------
    >>> path = ExpressionPath("20 * sin(s)", "10 * sin(2 * s)", 240, s_start=0, s_end=2 * np.pi)
    >>> path.evaluate([0.0]).d_position.tolist()
    [[20.0, 20.0, 0.0]]
    """

    kind = "expression"
    _CHECK_POINTS = 513

    def __init__(self, x, y, z, roll=0.0, pitch=0.0, yaw=0.0, *, s_start, s_end, max_speed=math.inf):
        super().__init__(s_start, s_end, None, max_speed)
        self.expressions = {}
        derivatives = {}
        for name, text in zip(("x", "y", "z", "roll", "pitch", "yaw"), (x, y, z, roll, pitch, yaw)):
            try:
                f = Expression(text)
                d = f.derivative()
                derivatives[name] = (f, d, d.derivative())
            except ValueError as exc:
                raise ValueError(f"{name}: {exc}") from None
            self.expressions[name] = f
        self._funcs = derivatives
        s = np.linspace(self.s_start, self.s_end, self._CHECK_POINTS)
        for name, fs in derivatives.items():
            for order, f in enumerate(fs):
                bad = ~np.isfinite(f(s))
                if bad.any():
                    what = ("", "the first derivative of ", "the second derivative of ")[order]
                    raise ValueError(f"{name}: {what}{self.expressions[name].text!r} is not finite at s = {s[np.argmax(bad)]:g}")
        if all(derivatives[n][0].is_constant for n in derivatives):
            raise ValueError("expression path does not move: every coordinate is constant")

    def _evaluate(self, s):
        def stack(names, order):
            return np.column_stack([self._funcs[n][order](s) for n in names])

        pos, dpos, ddpos = (stack("xyz", k) for k in range(3))
        rpy, drpy, ddrpy = (stack(("roll", "pitch", "yaw"), k) for k in range(3))
        omega, d_omega = _rpy_motion(rpy, drpy, ddrpy)
        return pos, rpy, dpos, ddpos, omega, d_omega


class WaypointPath(TaskPath):
    """A path through waypoints: waypoint j at s = j.

    Position: a cubic spline with natural ends (C2; zero second derivative at
    the first and last waypoint). Orientation: :class:`RotationSpline` (C2 on
    SO(3)). Two waypoints give the straight segment with slerp.

    Parameters
    ----------
    positions : array_like, shape (m, 3)
        Waypoint positions [mm], m >= 2.
    orientation : array_like, shape (m, 3), optional
        Roll, pitch, yaw per waypoint [rad]; default zero.
    max_speed : float
        See :class:`TaskPath`.

    Raises
    ------
    ValueError
        Wrong shapes, non-finite values, fewer than 2 waypoints, or two
        consecutive waypoints that are the same pose (the path would stop
        there), naming the waypoint.

    Examples
    --------
    >>> w = WaypointPath([[0, 0, 240], [10, 0, 240], [10, 10, 250]])
    >>> w.s_end, w.evaluate([1.0]).position.round(9).tolist()
    (2.0, [[10.0, 0.0, 240.0]])
    """

    kind = "waypoints"

    def __init__(self, positions, orientation=None, max_speed=math.inf):
        positions = np.asarray(positions, dtype=float)
        if positions.ndim != 2 or positions.shape[1] != 3:
            raise ValueError(f"expected waypoint positions of shape (m, 3), got {positions.shape}")
        m = len(positions)
        if m < 2:
            raise ValueError(f"a waypoint path needs at least 2 waypoints, got {m}")
        orientation = np.zeros((m, 3)) if orientation is None else np.asarray(orientation, dtype=float)
        if orientation.shape != (m, 3):
            raise ValueError(f"expected waypoint orientation of shape ({m}, 3), got {orientation.shape}")
        for name, arr in (("position", positions), ("orientation", orientation)):
            bad = ~np.isfinite(arr).all(axis=1)
            if bad.any():
                raise ValueError(f"waypoint {int(np.argmax(bad))}: {name} must be finite, got {arr[np.argmax(bad)].tolist()}")
        super().__init__(0.0, float(m - 1), np.arange(m, dtype=float), max_speed)
        self.positions = _readonly(positions)
        self.orientations = _readonly(orientation)
        # A constant orientation (every row the same) is exact without the rotation spline:
        # the spline through identical rotations is that rotation, at rest.
        self._constant = bool(np.all(orientation == orientation[0]))
        rotations = Rotation.from_euler("xyz", orientation)
        turn = np.zeros(m - 1) if self._constant else (rotations[1:] * rotations[:-1].inv()).magnitude()
        same = np.all(positions[1:] == positions[:-1], axis=1) & (turn == 0)
        if same.any():
            j = int(np.argmax(same))
            raise ValueError(f"waypoints {j} and {j + 1} are the same pose; drop one")
        s = self.waypoint_s
        if m == 2:
            self._segment = LinePath(positions[0], positions[1], orientation[0], orientation[1], 0.0, 1.0)
            return
        self._segment = None
        self._spline = CubicSpline(s, positions, bc_type="natural")
        if self._constant:
            self._rotations = None
            return
        self._rotations = RotationSpline(s, rotations)
        # R(s) = R_j exp(r_j(s - s_j)) on [s_j, s_j+1], r_j a cubic (RotationSpline's PPoly):
        # evaluated per interval here, with the polynomial in Horner form.
        self._rot_knots = self._rotations.interpolator.x
        self._rot_coeff = np.ascontiguousarray(np.moveaxis(self._rotations.interpolator.c, 0, -1))  # (m-1, 3, 4)
        self._rot_matrices = rotations.as_matrix()

    def _orientation(self, s: np.ndarray):
        """Roll, pitch, yaw (n, 3) and the rotation matrices (None when constant)."""
        if self._constant:
            return np.broadcast_to(self.orientations[0], (len(s), 3)), None
        rpy, mat = np.empty((len(s), 3)), np.empty((len(s), 3, 3))
        _ks.rotation_spline(s, self._rot_knots, self._rot_coeff, self._rot_matrices, rpy, mat)
        return rpy, mat

    def _poses(self, s):
        if self._segment is not None:
            return super()._poses(s)
        return self._spline(s), self._orientation(s)[0]

    def _evaluate(self, s):
        if self._segment is not None:
            return self._segment._evaluate(s)
        pos, dpos, ddpos = (self._spline(s, k) for k in range(3))
        rpy, mat = self._orientation(s)
        if mat is None:
            zero = np.zeros((len(s), 3))
            return pos, rpy, dpos, ddpos, zero, zero.copy()
        # RotationSpline's rates are in the body frame (R = R_j exp(r)); turn them to the base frame.
        omega = np.einsum("nab,nb->na", mat, self._rotations(s, 1))
        d_omega = np.einsum("nab,nb->na", mat, self._rotations(s, 2))
        return pos, rpy, dpos, ddpos, omega, d_omega


