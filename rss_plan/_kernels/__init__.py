"""The compiled kernels of rss_plan: the only package that imports numba.

Private. Public modules validate their input and call these pure array
functions; see each module's docstring:

- :mod:`.leg`: single-pose, single-leg pieces (rotations, the leg IK formula,
  rod rows, 6x6 elimination), inlined into every caller;
- :mod:`.trig`: atan2, sin and cos without branches (inlined; loops of them vectorise);
- :mod:`.ik`: batched inverse kinematics and crank-rod angles;
- :mod:`.fk`: the one FK Newton iteration and batched forward kinematics;
- :mod:`.zone`: the operating-zone column kernels;
- :mod:`.chain`: the streaming guard (FK along drive configurations);
- :mod:`.plan`: a streamed plan's samples, chain and torque check in one call
  (ruckig's profiles evaluated as its ``at_time``);
- :mod:`.check`: the feasibility check's margins;
- :mod:`.spline`: rotation-spline evaluation.

Packed arrays are read through named column constants (``leg.LEG_*`` for
:attr:`rss_plan.platform.geometry.Platform.legs`, ``zone.LC_*``), never bare numbers.

For whoever edits these files: numba caches each compiled function on disk
keyed by the timestamp of its own source file, and the kernels here inline
:mod:`.leg` and :mod:`.trig` and call :mod:`.fk`, reading their constants at
compile time. A cached caller therefore does not see an edit of ``leg.py``,
``trig.py`` or ``fk.py`` alone: delete the package's caches (``rss_plan/_kernels/__pycache__/*.nb[ci]``)
after such an edit.
"""

import importlib.util as _importlib_util
import sys as _sys
import types as _types


def lazy_kernels(name: str) -> _types.ModuleType:
    """The kernel module ``rss_plan._kernels.<name>``, executed (numba imported) on first attribute access.

    For the modules that ``import rss_plan`` loads: the package import then
    costs no numba import, and a program that never computes compiles and
    loads nothing.
    """
    full = f"{__name__}.{name}"
    if full in _sys.modules:
        return _sys.modules[full]
    spec = _importlib_util.find_spec(full)
    loader = _importlib_util.LazyLoader(spec.loader)
    spec.loader = loader
    module = _importlib_util.module_from_spec(spec)
    _sys.modules[full] = module
    loader.exec_module(module)
    return module


def parallel_twin(func):
    """A copy of ``func`` under its own name, for its ``parallel=True`` dispatcher.

    numba's disk cache names a compiled function by its qualified name and
    first line, not by its flags: a serial and a parallel dispatcher of the
    same function share one cache entry, and whichever was saved first is
    what both load (the serial kernel of a small batch then runs the
    parallel code, and waits for its threads on a loaded machine).
    """
    twin = _types.FunctionType(
        func.__code__, func.__globals__, func.__name__ + "_parallel", func.__defaults__, func.__closure__
    )
    twin.__qualname__ = func.__qualname__ + "_parallel"
    twin.__doc__ = func.__doc__
    return twin
