"""The safe expression language of expression paths: parser, constant folding, symbolic d/ds.

An expression in s knows numbers, ``s``, ``pi``, ``e``, ``+ - * / **``, unary
minus and a fixed list of smooth one-argument functions; anything else is
refused with the reason, and nothing is evaluated as Python.

Expressions live in a :class:`Graph`: a DAG whose equal subterms are one node
(hash-consing), so a derivative, memoised per node, adds a bounded number of
nodes per node and the second derivative of an n-factor product stays O(n).
Parsing, differentiation and evaluation are loops over that DAG in
topological order, never Python recursion on the nesting depth, so their cost
is linear in the size and a deep expression cannot exhaust the stack. The
limits below bound that size; :mod:`rss_plan.paths.expression` holds the
user-facing :class:`~rss_plan.paths.Expression`.
"""

from __future__ import annotations

import ast
import math
import re
from typing import NamedTuple

import numpy as np

__all__ = ["FUNCTIONS", "CONSTANTS", "MAX_CHARACTERS", "MAX_DEPTH", "MAX_NODES", "Graph", "Program", "parse"]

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
MAX_CHARACTERS = 10_000
"""Longest expression text."""
MAX_DEPTH = 100
"""Deepest nesting of parentheses and function calls."""
MAX_NODES = 200_000
"""Most nodes of one graph: the expressions of a path with their first and second derivatives."""

_CHUNK = 4096  # parameters evaluated at once: bounds the memory of the live intermediate values
_BINARY = {"+": "add", "-": "sub", "*": "mul", "/": "div", "**": "pow"}
_PRECEDENCE = {"add": 1, "sub": 1, "mul": 2, "div": 2, "neg": 3, "pos": 3, "pow": 4}
_TOKEN = re.compile(
    r"\s*(?:(?P<num>(?:\d+(?:_\d+)*(?:\.(?:\d+(?:_\d+)*)?)?|\.\d+(?:_\d+)*)(?:[eE][+-]?\d+(?:_\d+)*)?)"
    r"|(?P<name>[A-Za-z_][A-Za-z0-9_]*)|(?P<op>\*\*|[-+*/()]))"
)


class Node(NamedTuple):
    """One node of a :class:`Graph`: children are indices of earlier nodes."""

    op: str  # const, s, add, sub, mul, div, pow, neg, call
    a: int = -1
    b: int = -1
    value: float = 0.0  # const
    name: str = ""  # call: the function


class _Unsupported(Exception):
    """Syntax the linear parser does not read; the :mod:`ast` reader gives the reason."""


class Graph:
    """Expressions in s as one DAG: equal subterms are one node, derivatives memoised per node.

    Nodes are only appended and refer to earlier ones, so index order is a
    topological order. Building a node folds constants and the identities
    ``x + 0, x - 0, 0 - x, x * 0, x * 1, 0 / x, x / 1, x ** 1, x ** 0, --x``.

    Raises
    ------
    ValueError
        More than :data:`MAX_NODES` nodes, or a constant part that is not finite.
    """

    def __init__(self):
        self.nodes: list[Node] = []
        self._ids: dict[Node, int] = {}
        self._derivative: dict[int, int] = {}
        self.s = self._add(Node("s"))

    def __len__(self) -> int:
        return len(self.nodes)

    def _add(self, node: Node) -> int:
        i = self._ids.get(node)
        if i is None:
            if len(self.nodes) >= MAX_NODES:
                raise ValueError(
                    f"expression too large: it and its first two derivatives need more than {MAX_NODES} nodes"
                )
            i = len(self.nodes)
            self.nodes.append(node)
            self._ids[node] = i
        return i

    def const(self, v: float) -> int:
        return self._add(Node("const", value=float(v)))

    def is_const(self, i: int, value: float | None = None) -> bool:
        n = self.nodes[i]
        return n.op == "const" and (value is None or n.value == value)

    def op(self, op: str, a: int, b: int = -1) -> int:
        """The node ``op(a, b)`` (``neg`` takes only ``a``), folded."""
        nodes, is_ = self.nodes, self.is_const
        if nodes[a].op == "const" and (b < 0 or nodes[b].op == "const"):
            vals = (nodes[a].value,) if b < 0 else (nodes[a].value, nodes[b].value)
            with np.errstate(all="ignore"):
                v = float(_apply(op, *(np.float64(x) for x in vals)))
            if not math.isfinite(v):
                raise ValueError(f"the constant part {op}{vals} is not finite")
            return self.const(v)
        if op == "add":
            if is_(a, 0.0):
                return b
            if is_(b, 0.0):
                return a
        elif op == "sub":
            if is_(b, 0.0):
                return a
            if is_(a, 0.0):
                return self.op("neg", b)
        elif op == "mul":
            if is_(a, 0.0) or is_(b, 0.0):
                return self.const(0.0)
            if is_(a, 1.0):
                return b
            if is_(b, 1.0):
                return a
        elif op == "div":
            if is_(a, 0.0):
                return self.const(0.0)
            if is_(b, 1.0):
                return a
        elif op == "pow":
            if is_(b, 1.0):
                return a
            if is_(b, 0.0):
                return self.const(1.0)
        elif op == "neg" and nodes[a].op == "neg":
            return nodes[a].a
        return self._add(Node(op, a, b))

    def call(self, name: str, a: int) -> int:
        n = self.nodes[a]
        if n.op == "const":
            with np.errstate(all="ignore"):
                v = float(FUNCTIONS[name](np.float64(n.value)))
            if not math.isfinite(v):
                raise ValueError(f"{name}({n.value:g}) is not finite")
            return self.const(v)
        return self._add(Node("call", a, name=name))

    # -- derivatives ----------------------------------------------------------

    def _reachable(self, roots) -> list[int]:
        """Indices of the nodes the roots depend on, in topological (index) order."""
        seen = set()
        stack = list(roots)
        while stack:
            i = stack.pop()
            if i in seen:
                continue
            seen.add(i)
            n = self.nodes[i]
            if n.a >= 0:
                stack.append(n.a)
            if n.b >= 0:
                stack.append(n.b)
        return sorted(seen)

    def derive(self, root: int) -> int:
        """The node of d/ds of ``root``: each node differentiated once (memoised), children first."""
        memo = self._derivative
        for i in self._reachable([root]):
            if i not in memo:
                memo[i] = self._derive_node(i)
        return memo[root]

    def _derive_node(self, i: int) -> int:
        n, d, op, call, const = self.nodes[i], self._derivative, self.op, self.call, self.const
        if n.op == "const":
            return const(0.0)
        if n.op == "s":
            return const(1.0)
        a, b = n.a, n.b
        if n.op in ("add", "sub"):
            return op(n.op, d[a], d[b])
        if n.op == "neg":
            return op("neg", d[a])
        if n.op == "mul":
            return op("add", op("mul", d[a], b), op("mul", a, d[b]))
        if n.op == "div":
            return op("sub", op("div", d[a], b), op("div", op("mul", a, d[b]), op("pow", b, const(2.0))))
        if n.op == "pow":
            if self.is_const(b):
                return op("mul", op("mul", b, op("pow", a, const(self.nodes[b].value - 1.0))), d[a])
            # a**b = exp(b log a): d = a**b (b' log a + b a' / a)
            return op("mul", i, op("add", op("mul", d[b], call("log", a)), op("div", op("mul", b, d[a]), a)))
        da = d[a]
        if self.is_const(da, 0.0):
            return const(0.0)
        one = const(1.0)
        name = n.name
        if name == "sin":
            outer = call("cos", a)
        elif name == "cos":
            outer = op("neg", call("sin", a))
        elif name == "tan":
            outer = op("div", one, op("pow", call("cos", a), const(2.0)))
        elif name == "exp":
            outer = i
        elif name == "log":
            outer = op("div", one, a)
        elif name == "sqrt":
            outer = op("div", const(0.5), i)
        elif name in ("asin", "acos"):
            outer = op("div", one, call("sqrt", op("sub", one, op("pow", a, const(2.0)))))
            outer = outer if name == "asin" else op("neg", outer)
        elif name == "atan":
            outer = op("div", one, op("add", one, op("pow", a, const(2.0))))
        elif name == "sinh":
            outer = call("cosh", a)
        elif name == "cosh":
            outer = call("sinh", a)
        else:  # tanh
            outer = op("sub", one, op("pow", i, const(2.0)))
        return op("mul", outer, da)

    # -- evaluation and display ------------------------------------------------

    def program(self, roots) -> Program:
        """The evaluation of ``roots`` (node indices): each needed node once, in index order."""
        order = self._reachable(roots)
        uses = dict.fromkeys(order, 0)
        for r in roots:
            uses[r] += 1
        steps = []
        for i in order:
            n = self.nodes[i]
            children = tuple(c for c in (n.a, n.b) if c >= 0)
            for c in children:
                uses[c] += 1
            steps.append((i, n, children))
        return Program(steps, roots, uses)

    def show(self, root: int, most: int = 2000) -> str | None:
        """The text of ``root`` (fully parenthesised), or None when it would be longer than ``most``."""
        order = self._reachable([root])
        size: dict[int, int] = {}
        for i in order:  # expanded length first: a DAG's text can be exponentially longer than the DAG
            n = self.nodes[i]
            size[i] = 24 + size.get(n.a, 0) + size.get(n.b, 0)
            if size[i] > most * 4:
                return None
        text: dict[int, str] = {}
        sym = {"add": "+", "sub": "-", "mul": "*", "div": "/", "pow": "**"}
        for i in order:
            n = self.nodes[i]
            if n.op == "const":
                text[i] = repr(n.value)
            elif n.op == "s":
                text[i] = "s"
            elif n.op == "call":
                text[i] = f"{n.name}({text[n.a]})"
            elif n.op == "neg":
                text[i] = f"(-{text[n.a]})"
            else:
                text[i] = f"({text[n.a]} {sym[n.op]} {text[n.b]})"
        return text[root] if len(text[root]) <= most else None


def parse(graph: Graph, text: str) -> int:
    """The node of an expression text in ``graph``.

    Raises
    ------
    ValueError
        Text longer than :data:`MAX_CHARACTERS`, nested deeper than
        :data:`MAX_DEPTH`, syntax errors and anything outside the
        language, with the reason.
    """
    if len(text) > MAX_CHARACTERS:
        raise ValueError(f"expression longer than {MAX_CHARACTERS} characters")
    try:
        return _parse_linear(graph, text.strip())
    except _Unsupported as exc:
        reason = str(exc)
    except IndexError:  # an operator without its operands that the checks above missed
        reason = "not a valid expression"
    # Python syntax the linear parser does not read: ast names what is not allowed
    # (or reads what is, such as 0x10); its own recursion is bounded by MAX_DEPTH above.
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"not a valid expression: {exc.msg}") from None
    except (RecursionError, MemoryError):
        raise ValueError(reason) from None
    try:
        return _from_ast(graph, tree)
    except (RecursionError, MemoryError):
        raise ValueError(reason) from None


def _number(graph: Graph, text: str, m, tok: str, pos: int, expect_operand: bool) -> int:
    """The constant node of the number token ``tok`` (match ``m``, ending at ``pos``), checked."""
    kind = "num"
    if not expect_operand or (pos < len(text) and (text[pos].isalnum() or text[pos] in "._")):
        raise _Unsupported(f"not a valid expression: unexpected number at character {m.start(kind)}")
    if len(tok) > 1 and tok[0] == "0" and tok.replace("_", "").isdigit() and tok.strip("0_"):
        raise _Unsupported("not a valid expression: leading zeros")
    v = float(tok.replace("_", ""))
    if not math.isfinite(v):
        raise ValueError(f"number {tok if len(tok) <= 24 else tok[:20] + '...'} is too large for a float")
    return graph.const(v)


def _check_depth(depth: int) -> None:
    """Refuse nesting deeper than ``MAX_DEPTH``."""
    if depth > MAX_DEPTH:
        raise ValueError(
            f"expression nested too deeply: more than {MAX_DEPTH} levels of parentheses and calls"
        )


def _name_value(graph: Graph, tok: str) -> int:
    """The node of the name ``tok`` that is not a call: ``s`` or a constant."""
    if tok == "s":
        return graph.s
    if tok in CONSTANTS:
        return graph.const(CONSTANTS[tok])
    raise _Unsupported(
        f"unknown name {tok!r}; allowed: s, {', '.join(CONSTANTS)} and the functions {', '.join(FUNCTIONS)}"
    )


def _parse_linear(graph: Graph, text: str) -> int:
    """Shunting-yard over the tokens: operands and operators on explicit stacks."""
    values: list[int] = []
    ops: list[str] = []  # binary op names, "neg", "pos", "(" and "call:<name>"
    depth, pos, expect_operand = 0, 0, True

    def reduce(op: str) -> None:
        if op in ("neg", "pos"):
            a = values.pop()
            values.append(graph.op("neg", a) if op == "neg" else a)
        else:
            b, a = values.pop(), values.pop()
            values.append(graph.op(op, a, b))

    while True:
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            if text[pos:].strip():
                raise _Unsupported(
                    f"not a valid expression: unexpected {text[pos : pos + 10]!r} at character {pos}"
                )
            break
        if "\n" in text[pos : m.start(m.lastgroup)] and depth == 0:
            raise _Unsupported(f"not a valid expression: a line break outside parentheses at character {pos}")
        pos = m.end()
        kind, tok = m.lastgroup, m.group(m.lastgroup)
        if kind == "num":
            values.append(_number(graph, text, m, tok, pos, expect_operand))
            expect_operand = False
        elif kind == "name":
            if not expect_operand:
                raise _Unsupported(
                    f"not a valid expression: unexpected name {tok!r} at character {m.start(kind)}"
                )
            nxt = _TOKEN.match(text, pos)
            if nxt is not None and nxt.group("op") == "(":
                if tok not in FUNCTIONS:
                    raise _Unsupported(f"unknown function {tok!r}; allowed: {', '.join(FUNCTIONS)}")
                depth += 1
                _check_depth(depth)
                ops.append("call:" + tok)
                pos = nxt.end()
                continue
            values.append(_name_value(graph, tok))
            expect_operand = False
        elif tok == "(":
            if not expect_operand:
                raise _Unsupported(
                    "not a valid expression: a call of something that is not a function, at character"
                    f" {m.start(kind)}"
                )
            depth += 1
            _check_depth(depth)
            ops.append("(")
        elif tok == ")":
            if expect_operand:
                raise _Unsupported(
                    f"not a valid expression: missing operand before ')' at character {m.start(kind)}"
                )
            while ops and ops[-1] != "(" and not ops[-1].startswith("call:"):
                reduce(ops.pop())
            if not ops:
                raise _Unsupported(f"not a valid expression: unmatched ')' at character {m.start(kind)}")
            top = ops.pop()
            depth -= 1
            if top != "(":
                values.append(graph.call(top[5:], values.pop()))
        elif expect_operand:
            if tok not in "+-":
                raise _Unsupported(
                    f"not a valid expression: missing operand before {tok!r} at character {m.start(kind)}"
                )
            ops.append("neg" if tok == "-" else "pos")
        else:
            op = _BINARY[tok]
            right = op == "pow"
            while ops and ops[-1] in _PRECEDENCE:
                top = _PRECEDENCE[ops[-1]]
                if top > _PRECEDENCE[op] or (top == _PRECEDENCE[op] and not right):
                    reduce(ops.pop())
                else:
                    break
            ops.append(op)
            expect_operand = True
    if expect_operand:
        raise _Unsupported("not a valid expression: the expression ends where an operand is expected")
    while ops:
        op = ops.pop()
        if op not in _PRECEDENCE:
            raise _Unsupported("not a valid expression: a '(' is never closed")
        reduce(op)
    return values.pop()


def _from_ast(graph: Graph, node) -> int:
    """The node of a Python :mod:`ast` (depth bounded by the caller); ValueError naming what is not
    allowed."""
    if isinstance(node, ast.Expression):
        return _from_ast(graph, node.body)
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise ValueError(f"only real numbers are allowed, got {node.value!r}")
        try:
            v = float(node.value)
        except OverflowError:
            v = math.inf
        if not math.isfinite(v):
            raise ValueError("a number is too large for a float")
        return graph.const(v)
    if isinstance(node, ast.Name):
        if node.id == "s":
            return graph.s
        if node.id in CONSTANTS:
            return graph.const(CONSTANTS[node.id])
        raise ValueError(
            f"unknown name {node.id!r}; allowed: s, {', '.join(CONSTANTS)} and the functions"
            f" {', '.join(FUNCTIONS)}"
        )
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        inner = _from_ast(graph, node.operand)
        return graph.op("neg", inner) if isinstance(node.op, ast.USub) else inner
    if isinstance(node, ast.BinOp):
        ops = {ast.Add: "add", ast.Sub: "sub", ast.Mult: "mul", ast.Div: "div", ast.Pow: "pow"}
        op = ops.get(type(node.op))
        if op is None:
            raise ValueError(f"operator {type(node.op).__name__} is not allowed; use + - * / **")
        a = _from_ast(graph, node.left)
        return graph.op(op, a, _from_ast(graph, node.right))
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            raise ValueError(f"only the functions {', '.join(FUNCTIONS)} may be called, by name")
        if node.func.id not in FUNCTIONS:
            raise ValueError(f"unknown function {node.func.id!r}; allowed: {', '.join(FUNCTIONS)}")
        if node.keywords or len(node.args) != 1:
            raise ValueError(f"{node.func.id}() takes exactly one argument")
        return graph.call(node.func.id, _from_ast(graph, node.args[0]))
    raise ValueError(f"{type(node).__name__} is not allowed in an expression")


class Program:
    """The evaluation of some nodes of a :class:`Graph` (:meth:`Graph.program`)."""

    __slots__ = ("_steps", "roots", "_uses")

    def __init__(self, steps: list, roots, uses: dict[int, int]):
        self._steps = tuple(steps)  # (index, node, children)
        self.roots = tuple(roots)
        self._uses = uses  # node -> consumers among the steps, plus one per root

    def __len__(self) -> int:
        return len(self._steps)

    def __call__(self, s: np.ndarray) -> list[np.ndarray]:
        """Values of the roots at s (n,), each shape (n,); NaN or inf where undefined (never raises for
        them)."""
        s = np.asarray(s, dtype=float)
        if len(s) <= _CHUNK:
            return self._run(s)
        parts = [self._run(s[k : k + _CHUNK]) for k in range(0, len(s), _CHUNK)]
        return [np.concatenate([p[j] for p in parts]) for j in range(len(self.roots))]

    def _run(self, s: np.ndarray) -> list[np.ndarray]:
        values: dict[int, np.ndarray | np.float64] = {}
        left = dict(self._uses)
        with np.errstate(all="ignore"):
            for i, n, children in self._steps:
                op = n.op
                if op == "const":
                    v = np.float64(n.value)
                elif op == "s":
                    v = s
                elif op == "call":
                    v = FUNCTIONS[n.name](values[n.a])
                elif op == "neg":
                    v = -values[n.a]
                else:
                    v = _apply(op, values[n.a], values[n.b])
                values[i] = v
                for c in children:  # release what no later step needs: bounds the live memory
                    left[c] -= 1
                    if not left[c]:
                        del values[c]
        return [np.broadcast_to(values[r], s.shape).astype(float) for r in self.roots]


def _apply(op: str, a, b=None):
    if op == "add":
        return a + b
    if op == "sub":
        return a - b
    if op == "mul":
        return a * b
    if op == "div":
        return a / b
    if op == "pow":
        return np.power(a, b)
    if op == "neg":
        return -a
    raise AssertionError(op)
