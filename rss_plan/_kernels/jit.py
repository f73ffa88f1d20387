"""How the kernels' helpers are compiled: once each, and inlined by LLVM into every kernel that calls them.

Private. The helpers (:mod:`.leg`, the ``*_inline`` twins of :mod:`.trig`,
the small pieces of the other kernel modules) are compiled with
:data:`inlined`: numba types and lowers each one once per argument types,
and marks it ``alwaysinline`` for LLVM (numba's ``forceinline``), which
inlines it into each caller before the loop vectoriser and the other
optimisations run there, as if it were written in place. numba's own
inlining (``inline="always"``) gave the same results at the same speed but
re-typed the helper's code at every call site: most of a kernel's
compilation with an empty cache (the demo's 25 s of kernel compilation
became 20 s).

The flags, and why:

- ``forceinline``: LLVM's ``alwaysinline``; the arithmetic is the one
  written, operation for operation, wherever it is used (no fast-math), so
  the operating zone stays bit-identical to :func:`rss_plan.ik`;
- ``error_model="numpy"``: one compiled helper for every caller, and a
  division by zero gives inf or NaN as in numpy (under numba's default a
  helper checks each divisor and raises, which keeps its loop from
  vectorising);
- no CPython or C wrapper and no disk cache: a helper is only ever called
  from compiled code; it compiles when a kernel that calls it compiles, and
  a kernel loaded from the cache carries its helpers' code with it.

:data:`inlined_without_nrt` is the same for helpers of the per-column zone
kernels, compiled without numba's reference counting as they are
(:data:`rss_plan._kernels.zone.per_column`).

:func:`compiled_only` is for a larger kernel that only other kernels call
and that stays a call (the FK Newton iteration, the per-column zone
kernels, the streamer's chain pieces): no wrappers and no disk cache of its
own either. Each wrapper and each cached function costs a tenth of a second
or so of compilation; only the kernels that Python calls need them.

Neither can be called from Python: numba gives them no entry point, and
the interpreter crashes on such a call. Python code, tests included, goes
through a kernel compiled with ``numba.njit(cache=True)``
(:func:`rss_plan._kernels.zone.classify_one` and ``column_table`` for the
zone's pieces).
"""

from __future__ import annotations

import numba

_FLAGS = {"forceinline": True, "error_model": "numpy", "no_cpython_wrapper": True, "no_cfunc_wrapper": True}

#: The decorator of a kernel helper (see the module's docstring).
inlined = numba.njit(**_FLAGS)

#: :data:`inlined` without numba's reference counting (a helper that allocates no array).
inlined_without_nrt = numba.njit(_nrt=False, **_FLAGS)


def compiled_only(**flags):
    """``numba.njit(**flags)`` for a kernel that only other kernels call, compiled as a call, not inlined:
    without the wrappers for a call from Python and without a disk cache of its own (see the module's
    docstring)."""
    return numba.njit(no_cpython_wrapper=True, no_cfunc_wrapper=True, **flags)
