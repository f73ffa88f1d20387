"""The safe expression language of expression paths: parser, constant folding, symbolic d/ds.

An expression in s is parsed with :mod:`ast` into a small tree that knows
numbers, ``s``, ``pi``, ``e``, ``+ - * / **``, unary minus and a fixed list of
smooth one-argument functions; anything else is refused with the reason, and
nothing is evaluated as Python. Derivatives are taken on the tree, so an
expression path's derivatives are exact. :mod:`rss_plan.paths.expression`
holds the user-facing :class:`~rss_plan.paths.Expression`.
"""

from __future__ import annotations

import ast
import math

import numpy as np

__all__ = ["FUNCTIONS", "CONSTANTS", "MAX_CHARACTERS", "const", "parse", "derive", "evaluate", "show"]

FUNCTIONS = {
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
CONSTANTS = {"pi": math.pi, "e": math.e}
MAX_CHARACTERS = 2000



# Expression trees are tuples: ("const", v), ("s",), (op, a, b) for op in add sub
# mul div pow, ("neg", a) and ("call", name, a).
def const(v: float):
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
        return const(v)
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
            return const(0.0)
        if _is(a, 1.0):
            return b
        if _is(b, 1.0):
            return a
    elif op == "div":
        a, b = args
        if _is(a, 0.0):
            return const(0.0)
        if _is(b, 1.0):
            return a
    elif op == "pow":
        a, b = args
        if _is(b, 1.0):
            return a
        if _is(b, 0.0):
            return const(1.0)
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
            v = float(FUNCTIONS[name](np.float64(a[1])))
        if not math.isfinite(v):
            raise ValueError(f"{name}({a[1]:g}) is not finite")
        return const(v)
    return ("call", name, a)


def _parse(node):
    if isinstance(node, ast.Expression):
        return _parse(node.body)
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise ValueError(f"only real numbers are allowed, got {node.value!r}")
        return const(node.value)
    if isinstance(node, ast.Name):
        if node.id == "s":
            return ("s",)
        if node.id in CONSTANTS:
            return const(CONSTANTS[node.id])
        raise ValueError(f"unknown name {node.id!r}; allowed: s, {', '.join(CONSTANTS)} and the functions {', '.join(FUNCTIONS)}")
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
            raise ValueError(f"only the functions {', '.join(FUNCTIONS)} may be called, by name")
        if node.func.id not in FUNCTIONS:
            raise ValueError(f"unknown function {node.func.id!r}; allowed: {', '.join(FUNCTIONS)}")
        if node.keywords or len(node.args) != 1:
            raise ValueError(f"{node.func.id}() takes exactly one argument")
        return _call(node.func.id, _parse(node.args[0]))
    raise ValueError(f"{type(node).__name__} is not allowed in an expression")


def derive(n):
    kind = n[0]
    if kind == "const":
        return const(0.0)
    if kind == "s":
        return const(1.0)
    if kind in ("add", "sub"):
        return _fold(kind, derive(n[1]), derive(n[2]))
    if kind == "neg":
        return _fold("neg", derive(n[1]))
    if kind == "mul":
        a, b = n[1], n[2]
        return _fold("add", _fold("mul", derive(a), b), _fold("mul", a, derive(b)))
    if kind == "div":
        a, b = n[1], n[2]
        return _fold("sub", _fold("div", derive(a), b), _fold("div", _fold("mul", a, derive(b)), _fold("pow", b, const(2.0))))
    if kind == "pow":
        a, b = n[1], n[2]
        da = derive(a)
        if b[0] == "const":
            return _fold("mul", _fold("mul", b, _fold("pow", a, const(b[1] - 1.0))), da)
        # a**b = exp(b log a): d = a**b (b' log a + b a' / a)
        return _fold("mul", n, _fold("add", _fold("mul", derive(b), _call("log", a)), _fold("div", _fold("mul", b, da), a)))
    if kind == "call":
        name, a = n[1], n[2]
        da = derive(a)
        if _is(da, 0.0):
            return const(0.0)
        one = const(1.0)
        outer = {
            "sin": lambda: _call("cos", a),
            "cos": lambda: _fold("neg", _call("sin", a)),
            "tan": lambda: _fold("div", one, _fold("pow", _call("cos", a), const(2.0))),
            "exp": lambda: n,
            "log": lambda: _fold("div", one, a),
            "sqrt": lambda: _fold("div", const(0.5), n),
            "asin": lambda: _fold("div", one, _call("sqrt", _fold("sub", one, _fold("pow", a, const(2.0))))),
            "acos": lambda: _fold("neg", _fold("div", one, _call("sqrt", _fold("sub", one, _fold("pow", a, const(2.0)))))),
            "atan": lambda: _fold("div", one, _fold("add", one, _fold("pow", a, const(2.0)))),
            "sinh": lambda: _call("cosh", a),
            "cosh": lambda: _call("sinh", a),
            "tanh": lambda: _fold("sub", one, _fold("pow", n, const(2.0))),
        }[name]()
        return _fold("mul", outer, da)
    raise AssertionError(kind)


def evaluate(n, s: np.ndarray) -> np.ndarray:
    kind = n[0]
    if kind == "const":
        return np.full_like(s, n[1])
    if kind == "s":
        return s
    if kind == "call":
        return FUNCTIONS[n[1]](evaluate(n[2], s))
    if kind == "neg":
        return -evaluate(n[1], s)
    return _apply(kind, evaluate(n[1], s), evaluate(n[2], s))


def parse(text: str):
    """The tree of an expression text; ValueError with the reason when it is not allowed."""
    if len(text) > MAX_CHARACTERS:
        raise ValueError(f"expression longer than {MAX_CHARACTERS} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"not a valid expression: {exc.msg}") from None
    try:
        return _parse(tree)
    except RecursionError:
        raise ValueError("expression nested too deeply") from None


def show(n) -> str:
    kind = n[0]
    if kind == "const":
        return repr(n[1])
    if kind == "s":
        return "s"
    if kind == "call":
        return f"{n[1]}({show(n[2])})"
    if kind == "neg":
        return f"(-{show(n[1])})"
    sym = {"add": "+", "sub": "-", "mul": "*", "div": "/", "pow": "**"}[kind]
    return f"({show(n[1])} {sym} {show(n[2])})"
