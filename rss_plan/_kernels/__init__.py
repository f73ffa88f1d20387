"""The compiled kernels of rss_plan: the only package that imports numba.

Private. Public modules validate their input and call these pure array
functions; see each module's docstring:

- :mod:`.jit`: how the helpers below are compiled (once each, inlined by LLVM);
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

Compile cost. Every kernel is compiled on its first call (numba, about a
second to tens of seconds each with an empty cache) and once only: the batch
kernels are serial ``nogil`` functions of a row range that :func:`in_threads`
runs on several threads (no ``parallel=True`` twin to compile beside the
serial one), and their callers pass inputs through :func:`kernel_input`
(C-contiguous, read-only) so that a writable and a read-only array do not
make two specializations. For the same reason a kernel's callers pass it
one kind of array each (read-only or writable, never both), and an
argument that other callers pass as a variable is never a literal (a
literal compiles the callee once more: ``plan.FK_MAX_ITER``).

Where the compiled code is cached. numba writes it beside the source, into
``rss_plan/_kernels/__pycache__``; a wheel carries the kernels compiled
when it was built (``_build/backend.py``, :mod:`.warm`) in
``rss_plan/_kernels/_compiled``, which importing this package copies into
numba's cache folder (:func:`seed_cache`). Where that folder cannot be
written (a read-only site-packages, a system package) and ``NUMBA_CACHE_DIR`` is not set,
importing this package sets ``NUMBA_CACHE_DIR`` to :data:`USER_CACHE_DIR` (or,
when that cannot be written either, a folder in the temporary directory), so
that a second process loads what the first compiled. (numba's own fallback,
``~/.cache/numba``, covers the first case, but with no writable home folder it
refuses every ``cache=True`` function: the first computation raised
``RuntimeError: cannot cache function``.) The kernels the wheel carries are
copied there too, and into a ``NUMBA_CACHE_DIR`` the user set. The variable is numba's, so
numba-compiled code of other packages in the process, and of child
processes, is cached there too.

For whoever edits these files: numba caches each compiled function on disk
keyed by the content of its own source file, and the kernels here inline
:mod:`.leg` and :mod:`.trig` and call :mod:`.fk`, reading their constants at
compile time. A cached caller therefore does not see an edit of ``leg.py``,
``trig.py`` or ``fk.py`` alone: delete the package's caches (``rss_plan/_kernels/__pycache__/*.nb[ci]``)
after such an edit.
"""

import importlib.util as _importlib_util
import os as _os
import sys as _sys
import threading as _threading
import types as _types

#: The kernel cache's folder where the package's own ``__pycache__`` cannot be written: ``rss_plan/numba`` in
#: the user's cache folder (``$XDG_CACHE_HOME``, by default ``~/.cache``).
USER_CACHE_DIR = _os.path.join(
    _os.environ.get("XDG_CACHE_HOME") or _os.path.join(_os.path.expanduser("~"), ".cache"),
    "rss_plan",
    "numba",
)


def _writable(folder: str) -> bool:
    """Whether ``folder`` can be written, or created and then written (its nearest existing parent)."""
    while not _os.path.isdir(folder):
        parent = _os.path.dirname(folder)
        if parent == folder or _os.path.exists(folder):  # the root, or a file in the way
            return False
        folder = parent
    return _os.access(folder, _os.W_OK | _os.X_OK)


def _cache_dir(in_tree: str, user_dir: str) -> str | None:
    """The folder for ``NUMBA_CACHE_DIR``: None where the user set it or numba's own choice (``in_tree``) can be
    written, else ``user_dir`` or, where that cannot be written either, one in the temporary directory."""
    if _os.environ.get("NUMBA_CACHE_DIR") or _writable(in_tree):
        return None
    if _writable(user_dir):
        return user_dir
    import tempfile

    user = str(_os.getuid()) if hasattr(_os, "getuid") else _os.environ.get("USERNAME", "user")
    return _os.path.join(tempfile.gettempdir(), f"rss_plan-numba-{user}")


#: The folder of this package that holds the kernels a wheel was built with (``_build/backend.py``), with
#: their set's ``ID``; importing the package copies them into the folder numba reads its cache from.
SHIPPED = "_compiled"


def _use_cache_dir() -> None:
    here = _os.path.dirname(_os.path.abspath(__file__))
    user = _os.environ.get("NUMBA_CACHE_DIR")
    folder = _cache_dir(_os.path.join(here, "__pycache__"), USER_CACHE_DIR)
    if folder is not None:
        _os.environ["NUMBA_CACHE_DIR"] = folder
        config = _sys.modules.get("numba.core.config")
        if config is not None:  # numba imported already: it read the environment then
            config.CACHE_DIR = folder
    shipped = _os.path.join(here, SHIPPED)
    if _os.path.isdir(shipped):  # an installed wheel's (a source tree has none)
        cache = user or folder
        seed_cache(shipped, numba_cache_folder(here, cache) if cache else _os.path.join(here, "__pycache__"))


def numba_cache_folder(package_dir: str, cache_dir: str) -> str:
    """The folder numba caches the kernels of ``package_dir`` in under ``NUMBA_CACHE_DIR`` = ``cache_dir``:
    its ``_CacheLocator.get_suitable_cache_subpath`` (the folder's name and the SHA-1 of its path)."""
    import hashlib

    return _os.path.join(
        cache_dir, _os.path.basename(package_dir) + "_" + hashlib.sha1(package_dir.encode()).hexdigest()
    )


def _read(path: str) -> str | None:
    try:
        with open(path, encoding="utf-8") as f:
            return f.read()
    except (OSError, ValueError):
        return None


def seed_cache(shipped: str, target: str) -> int:
    """Copy the kernels a wheel carries (the folder ``shipped``, :data:`SHIPPED`) into numba's cache folder
    ``target``, unless that holds this very set already; returns how many files were copied.

    The set is known by its ``ID`` file, written last into ``target`` (as
    ``rss_plan-shipped-id``): an upgrade's kernels replace an older set's,
    and a copy that was interrupted is made again. Each file is written
    beside its place and renamed into it, so that numba never reads half a
    file. Nothing is raised: a cache that cannot be filled compiles on first
    use.
    """
    import shutil

    ident = _read(_os.path.join(shipped, "ID"))
    marker = _os.path.join(target, "rss_plan-shipped-id")
    if ident is None or _read(marker) == ident:
        return 0
    copied = 0
    try:
        names = [n for n in _os.listdir(shipped) if n.endswith((".nbi", ".nbc"))]
        _os.makedirs(target, exist_ok=True)
        for name in names:
            dest = _os.path.join(target, name)
            part = f"{dest}.{_os.getpid()}.part"
            shutil.copyfile(_os.path.join(shipped, name), part)
            _os.replace(part, dest)
            copied += 1
        part = f"{marker}.{_os.getpid()}.part"
        with open(part, "w", encoding="utf-8") as f:
            f.write(ident)
        _os.replace(part, marker)
    except OSError:
        pass
    return copied


_use_cache_dir()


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


def threads() -> int:
    """Threads a batch kernel call uses from this thread: numba's setting (per thread, ``NUMBA_NUM_THREADS``
    by default, :func:`numba.set_num_threads`)."""
    import numba

    return numba.get_num_threads()


_pool = None
_pool_lock = _threading.Lock()


def _forget_pool() -> None:
    """In a forked child: the parent's pool threads do not exist there (its executor would queue work that no
    thread takes, and the call would wait for it forever); the next call makes a new pool."""
    global _pool, _pool_lock
    _pool = None
    _pool_lock = _threading.Lock()


if hasattr(_os, "register_at_fork"):
    _os.register_at_fork(after_in_child=_forget_pool)


def _workers():
    global _pool
    with _pool_lock:
        if _pool is None:
            import concurrent.futures

            import numba

            _pool = concurrent.futures.ThreadPoolExecutor(
                max(1, numba.config.NUMBA_NUM_THREADS - 1), thread_name_prefix="rss_plan-kernel"
            )
        return _pool


#: Pieces per thread a batch is cut into: a piece taken late by a thread that was descheduled (a shared
#: machine) or rows of uneven cost (zone columns, FK iterations) then delay the call by less.
PIECES_PER_THREAD = 4


def in_threads(run, n: int, min_rows: int) -> None:
    """``run(start, stop)`` over the rows ``[0, n)``: in one call below ``2 min_rows`` rows or on one thread,
    else in consecutive pieces of at least ``min_rows`` rows on :func:`threads` threads.

    The batch kernels are serial ``nogil`` functions of a row range: one
    compiled function serves a small batch (called directly, no thread
    hand-off) and a large one (its pieces taken in turn by this thread and
    up to ``threads() - 1`` pool threads), where a ``parallel=True`` twin
    would cost a second, longer compilation. Returns when every piece is
    done; an exception of a piece is raised then.
    """
    if n < 2 * min_rows:  # before asking numba for its thread count (a few microseconds)
        run(0, n)
        return
    count = threads()
    pieces = min(PIECES_PER_THREAD * count, n // max(min_rows, 1))
    if count == 1 or pieces <= 1:
        run(0, n)
        return
    bounds = [n * k // pieces for k in range(pieces + 1)]
    queue = iter(range(pieces))
    lock = _threading.Lock()

    def take():
        while True:
            with lock:
                k = next(queue, None)
            if k is None:
                return
            run(bounds[k], bounds[k + 1])

    futures = [_workers().submit(take) for _ in range(count - 1)]
    try:
        take()
    finally:
        errors = [f.exception() for f in futures]
    for error in errors:
        if error is not None:
            raise error


def kernel_input(a):
    """The array ``a`` as the kernels take their inputs: C-contiguous and read-only (a view of ``a`` where it
    is contiguous already; ``a`` itself stays writable).

    numba compiles a kernel once per argument type, and a read-only array
    is another type than a writable one: passing every input this way
    compiles one specialization, whatever the caller's array was.
    """
    import numpy as np

    view = np.ascontiguousarray(a).view()
    view.flags.writeable = False
    return view


def compiled_entry(kernel, args):
    """``kernel(*args)`` through the compiled function for these arguments' exact numba types, and that
    function.

    Calling it skips the dispatcher's reading of each argument's type (about
    a third of a microsecond for seven arguments, a tenth of
    :func:`rss_plan.ik` of one pose). The caller must pass it arguments of
    the same numba types only (dtype, dimensions, layout, alignment): it
    converts them without checking. The function is the one for the exact
    types (compiled, or loaded from the cache, if need be), whatever other
    overloads the kernel has.
    """
    import numba

    entry = kernel.compile(tuple(numba.typeof(a) for a in args))
    entry(*args)
    return entry
