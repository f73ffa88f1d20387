"""No Python code calls a kernel that has no entry point from Python.

The helpers and the kernels only other kernels call are compiled without
numba's CPython wrapper (``rss_plan._kernels.jit``): a call from Python has
nothing to enter and the interpreter crashes. This reads every module of the
package and of the tests and finds each reference to one of them from code
that Python runs (outside a compiled function).
"""

import ast
import importlib
import pkgutil
from pathlib import Path

import numba
import pytest

import rss_plan
import rss_plan._kernels as kernels

PACKAGE = Path(rss_plan.__file__).resolve().parent
TESTS = Path(__file__).resolve().parent
# The decorators that compile the function under them (numba.njit(...) itself is recognised by its name).
COMPILING = {"inlined", "inlined_without_nrt", "compiled_only", "per_column", "_called"}


def _without_entry() -> dict[str, set[str]]:
    """Kernel module name -> the names of its dispatchers compiled without a CPython wrapper."""
    found: dict[str, set[str]] = {}
    for info in pkgutil.iter_modules(kernels.__path__):
        module = importlib.import_module(f"{kernels.__name__}.{info.name}")
        for name, obj in vars(module).items():
            dispatcher = isinstance(obj, numba.core.registry.CPUDispatcher)
            if dispatcher and obj.targetoptions.get("no_cpython_wrapper"):
                found.setdefault(info.name, set()).add(name)
    return found


def _compiles(function: ast.FunctionDef) -> bool:
    for decorator in function.decorator_list:
        target = decorator.func if isinstance(decorator, ast.Call) else decorator
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name == "njit" or name in COMPILING:
            return True
    return False


def _kernel_module(node: ast.ImportFrom, path: Path, alias: ast.alias) -> tuple[str | None, str | None]:
    """(kernel module, function name) that one imported name stands for: a module, a function, or neither."""
    if node.level:  # relative to the module's package: rss_plan/a/b.py, level 1 -> rss_plan.a
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts[: -node.level]
        base = ".".join(parts) + (f".{node.module}" if node.module else "")
    else:
        base = node.module or ""
    if base == kernels.__name__:
        return alias.name, None
    if base.startswith(kernels.__name__ + "."):
        return base.split(".")[2], alias.name
    return None, None


def _python_references(path: Path, without: dict[str, set[str]]) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    modules: dict[str, str] = {}  # local name -> kernel module
    functions: dict[str, str] = {}  # local name -> "module.function" without an entry point
    in_kernels = path.parent == PACKAGE / "_kernels"
    if in_kernels:
        functions.update({name: f"{path.stem}.{name}" for name in without.get(path.stem, ())})
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            for alias in node.names:
                module, function = _kernel_module(node, path, alias)
                local = alias.asname or alias.name
                if module is not None and function is None:
                    modules[local] = module
                elif function in without.get(module, ()):
                    functions[local] = f"{module}.{function}"
    found = []

    def visit(node, compiled):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                visit(child, compiled or _compiles(child))
                continue
            if not compiled:
                if isinstance(child, ast.Attribute) and isinstance(child.value, ast.Name):
                    module = modules.get(child.value.id)
                    if module is not None and child.attr in without.get(module, ()):
                        found.append(f"{path.name}:{child.lineno}: {module}.{child.attr}")
                elif isinstance(child, ast.Call) and getattr(child.func, "id", None) in functions:
                    found.append(f"{path.name}:{child.lineno}: {functions[child.func.id]}")
            visit(child, compiled)

    visit(tree, False)
    return found


def test_the_helpers_are_compiled_without_an_entry_point():
    without = _without_entry()
    assert {"classify_column", "leg_status", "breakpoints", "refine_column"} <= without["zone"]
    assert {"leg_ik", "rpy_matrix", "solve6_call"} <= without["leg"]
    assert "newton" in without["fk"]


@pytest.mark.parametrize("folder", [PACKAGE, TESTS], ids=["rss_plan", "tests"])
def test_no_python_code_calls_a_kernel_without_an_entry_point(folder):
    without = _without_entry()
    found = [ref for path in sorted(folder.rglob("*.py")) for ref in _python_references(path, without)]
    assert not found, "called from Python, but compiled without an entry point:\n" + "\n".join(found)
