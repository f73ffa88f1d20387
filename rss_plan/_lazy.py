"""Names imported on first use, and the module paths of earlier releases.

A package that re-exports names from submodules that pull in heavy libraries
(toppra, ruckig, casadi, scipy's splines) lists them in a mapping
``name -> submodule`` and gets its module ``__getattr__`` and ``__dir__`` from
:func:`lazy_names`, so that importing the package stays light.

:data:`MOVED` lists the modules that moved into the stage folders (layout step
two). Importing an old path still works, gives the module at its new path and
warns with a :class:`DeprecationWarning` naming it.

:func:`deprecated_keywords` does the same for keywords that became an object: a
function decorated with it still takes the old keywords, warns, and gets the
object they make.
"""

from __future__ import annotations

import functools
import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from collections.abc import Callable, Mapping
from typing import NamedTuple

__all__ = ["lazy_names", "MOVED", "install_moved_modules", "KeywordAlias", "deprecated_keywords"]

#: Old module path -> its path since layout step two.
MOVED = {
    "rss_plan.geometry": "rss_plan.platform.geometry",
    "rss_plan.drive_map": "rss_plan.platform.drive_map",
    "rss_plan.poses": "rss_plan.kinematics.poses",
    "rss_plan.assemblies": "rss_plan.kinematics.assemblies",
    "rss_plan.singularity": "rss_plan.kinematics.singularity",
    "rss_plan.horns": "rss_plan.rigs.horns",
    "rss_plan.layouts": "rss_plan.rigs.layouts",
    "rss_plan.rig": "rss_plan.rigs.scene",
    "rss_plan.workspace": "rss_plan.analysis.workspace",
    "rss_plan.feasibility": "rss_plan.analysis.feasibility",
    "rss_plan.sim": "rss_plan.dynamics.sim",
    "rss_plan.view": "rss_plan.plots.view",
    "rss_plan.planning.jerk": "rss_plan.planning.timing.jerk",
    "rss_plan.planning.grid": "rss_plan.planning.timing.grid",
    "rss_plan.planning.torque": "rss_plan.planning.timing.torque",
    "rss_plan.planning.trajectory_result": "rss_plan.planning.timing.result",
    "rss_plan.planning.guard_check": "rss_plan.planning.timing.guard_check",
}


def lazy_names(
    package: str, names: Mapping[str, str]
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of a package whose ``names`` (name -> relative module) load on
    first use."""

    def __getattr__(name: str):
        module = names.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, package), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(names))

    return __getattr__, __dir__


class _MovedLoader(importlib.abc.Loader):
    def __init__(self, new: str):
        self.new = new

    def create_module(self, spec):
        return None

    def exec_module(self, module) -> None:
        warnings.warn(
            f"{module.__name__} moved to {self.new}; import it from there", DeprecationWarning, stacklevel=2
        )
        # the import system returns what sys.modules holds under the old name after this call
        sys.modules[module.__name__] = importlib.import_module(self.new)


class _MovedFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _MovedLoader(new))


def install_moved_modules() -> None:
    """Let the old module paths of :data:`MOVED` import (once per interpreter)."""
    if not any(isinstance(finder, _MovedFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, _MovedFinder())


class KeywordAlias(NamedTuple):
    """Old keywords of a function that became one new keyword.

    ``build(**given)`` makes the new keyword's value from the old keywords given (only those, by name);
    ``use`` says what to write instead, for the warning.
    """

    old: tuple[str, ...]
    new: str
    build: Callable[..., object]
    use: str


def deprecated_keywords(*aliases: KeywordAlias) -> Callable[[Callable], Callable]:
    """Decorator: the function still accepts the ``old`` keywords of each alias, with a
    :class:`DeprecationWarning`.

    The old keywords given are taken out of the call and passed to ``build``, whose value is passed as the
    alias's ``new`` keyword; giving an old keyword and its new one together is a :class:`TypeError`, unless
    the new name is among ``old`` (a keyword whose meaning changed): then it goes to ``build`` with them.

    Examples
    --------
    >>> alias = KeywordAlias(("n_max",), "limit", lambda n_max: {"most": n_max}, "limit={'most': n}")
    >>> @deprecated_keywords(alias)
    ... def f(*, limit=None):
    ...     return limit
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     f(n_max=3), caught[0].category.__name__
    ({'most': 3}, 'DeprecationWarning')
    """

    def decorate(function: Callable) -> Callable:
        @functools.wraps(function)
        def wrapper(*args, **kwargs):
            for alias in aliases:
                if not any(name in kwargs for name in alias.old if name != alias.new):
                    continue
                given = {name: kwargs.pop(name) for name in alias.old if name in kwargs}
                names = ", ".join(f"{name}=" for name in given if name != alias.new)
                if alias.new in kwargs:
                    raise TypeError(
                        f"{function.__qualname__}: give {alias.new}= or the deprecated {names}, not both"
                    )
                warnings.warn(
                    f"{function.__qualname__}({names}...) is deprecated; use {alias.use}",
                    DeprecationWarning,
                    stacklevel=2,
                )
                kwargs[alias.new] = alias.build(**given)
            return function(*args, **kwargs)

        return wrapper

    return decorate
