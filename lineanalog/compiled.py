"""Where the compiled (numba) code is loaded from, and the threads it runs on.

The lowest layer of lineanalog beside :mod:`lineanalog.errors`: every layer that has a compiled form of a loop
(:mod:`lineanalog.physics.bessel_ratio`, :mod:`lineanalog.frequency.kernels`, :mod:`lineanalog.time.stepping`)
asks this module whether to use it, so none of them imports a higher layer to find out.  Imports nothing of
lineanalog and nothing compiled itself: numba is imported only by the compiled modules, on first use.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
import threading
import warnings

__all__ = ["numba_allowed", "compiled_module", "thread_pool", "announce_compilation", "START_SECONDS",
           "CompiledCodeWarning"]

START_SECONDS = 0.6
"""CPU seconds a process pays to start using the compiled kernels, numba's cache warm: importing numba and the
kernels' modules (~0.2–0.3 s), numba setting up its CPU target on the first kernel it loads (its
``BaseContext.refresh``: the implementation registries, and ``scipy.linalg`` for its BLAS, ~0.3 s) and loading the
few kernels of a solve from the cache (~0.01–0.05 s each).  Measured on the project's 2-core machine: 0.50–0.76 s
at load 5 for the first compiled solve of the bifurcation less its second (``benchmarks/startup_speed.py``'s
``numba`` and ``cached`` rows together), and ``lineanalog run --no-plots`` end to end with and without
``LINEANALOG_NO_NUMBA`` on the circle of Willis, fig5-tube and matthys2007-37 put it at 0.7–0.85 s there
(benchmarks/README.md, "numba's fixed start"); the cost models of the numpy paths are idle-machine figures, so
the idle figure, ~0.6 s, is what they are weighed against.  The first value written here, 0.3 s, counted the
import and the cached loads but not the target set-up, and sent jobs of 0.3–0.6 s to the compiled path, which then
cost them more than the numpy path would have."""


def numba_allowed() -> bool:
    """False when ``LINEANALOG_NO_NUMBA`` is set (to anything but 0, false, no): the numpy/SciPy paths are used."""
    return os.environ.get("LINEANALOG_NO_NUMBA", "").strip().lower() in ("", "0", "false", "no")


class CompiledCodeWarning(UserWarning):
    """A compiled module of lineanalog that numba is installed for but that could not be imported (numba and
    llvmlite of mismatched versions, a broken install, a bug in the module): the numpy/SciPy path is used instead."""


_BROKEN: set = set()
"""The compiled modules that failed to import with numba installed, warned about once: not tried again."""


def compiled_module(name: str, python_seconds: float):
    """The compiled module ``name`` (dotted, e.g. ``"lineanalog.physics.bessel_ratio"``) when numba may be used
    and it pays.

    It pays always once numba is loaded, otherwise when the Python path would take more than
    :data:`START_SECONDS` (numba's import, its target set-up and the cached kernels' loads), so that a small run
    never pays for it.
    None when it does not pay, when numba is not installed (nor llvmlite, which it needs) or when
    ``LINEANALOG_NO_NUMBA`` is set.  Any other failure to import it is not "no numba" (a numba and llvmlite of
    mismatched versions, a name renamed inside lineanalog): it warns once with a :class:`CompiledCodeWarning`
    naming the module and the cause, and gives None, so that the numpy/SciPy path, which computes the same, serves.
    A warning rather than an error: the results do not depend on it, only the speed does, and LINEANALOG_NO_NUMBA=1
    is the user's way to silence it; the test suite's ``error`` filter makes it an error there.
    """
    if not numba_allowed() or ("numba" not in sys.modules and python_seconds <= START_SECONDS):
        return None
    if name in _BROKEN or not _installed("numba"):
        return None
    try:
        if _ANNOUNCE["stream"] is not None:
            _listen_for_compilation()
        return importlib.import_module(name)
    except ImportError as error:
        if _numba_missing(error):
            return None
        cause = " ".join(f"{type(error).__name__}: {error}".split())
        warnings.warn(f"the compiled module {name} could not be imported although numba is installed "
                      f"({cause}); the numpy/SciPy path is used instead, with the same results more slowly.  numba "
                      "and llvmlite of mismatched versions are the usual cause (pip install --upgrade numba "
                      "installs a matching pair); LINEANALOG_NO_NUMBA=1 uses the numpy paths without trying numba",
                      CompiledCodeWarning, stacklevel=2)
        _BROKEN.add(name)  # after the warning: one the filters make an error is raised again at the next call
        return None


def _installed(package: str) -> bool:
    """Whether the top-level ``package`` can be found, without importing it."""
    try:
        return importlib.util.find_spec(package) is not None
    except (ImportError, ValueError):  # a module in sys.modules without a spec, or a broken finder
        return False


def _numba_missing(error: ImportError) -> bool:
    """Whether ``error`` says numba or llvmlite is not installed: a module of theirs not found, and their package
    not found either.  A module missing from an installed numba is a version mismatch, not "no numba"."""
    missing = getattr(error, "name", None) if isinstance(error, ModuleNotFoundError) else None
    package = (missing or "").partition(".")[0]
    return package in ("numba", "llvmlite") and not _installed(package)


_ANNOUNCE = {"stream": None, "listening": False, "started": None, "seconds": 0.0, "kernels": 0, "each": {}}
_ANNOUNCE_LOCK = threading.Lock()


def announce_compilation(stream=None) -> None:
    """Say on ``stream`` (default ``sys.stderr``) when numba starts compiling lineanalog's kernels, and at exit how
    long it took.

    That happens on a cache miss only — the first run after installing or upgrading lineanalog, or with a new
    ``NUMBA_CACHE_DIR`` — and takes tens of seconds, where a cached start takes a fraction of one: a command must
    not sit silent meanwhile.  Loading kernels from the cache says nothing.  The command line turns it on; the
    library is silent unless asked.  numba's own compile event (``numba:compile``, fired on cache misses only) is
    listened to from the first use of a compiled module on, so numba is still not imported here.
    """
    _ANNOUNCE["stream"] = stream if stream is not None else sys.stderr
    if "numba" in sys.modules:
        _listen_for_compilation()


def _listen_for_compilation() -> None:
    with _ANNOUNCE_LOCK:
        if _ANNOUNCE["listening"]:
            return
        _ANNOUNCE["listening"] = True
    import atexit
    import time

    from numba.core import event

    frames = threading.local()  # per thread: [name, start, seconds of the kernels compiled inside] of each kernel

    class _Announcer(event.Listener):
        """Times each of lineanalog's kernels on its own: numba compiles the kernels a kernel calls while it types
        it, inside its own compile event, so a kernel's time less the times of the kernels compiled inside it is
        its own (numba's own helpers compiled inside are counted in the kernel that needs them)."""

        def on_start(self, data):
            dispatcher = data.data.get("dispatcher") if isinstance(data.data, dict) else None
            function = getattr(dispatcher, "py_func", None)
            stack = frames.__dict__.setdefault("stack", [])
            if not (getattr(function, "__module__", "") or "").startswith("lineanalog"):
                stack.append(None)  # balanced by its end; its time stays with the kernel around it
                return
            now = time.perf_counter()
            stack.append([getattr(function, "__name__", "?"), now, 0.0])
            with _ANNOUNCE_LOCK:
                _ANNOUNCE["kernels"] += 1
                if _ANNOUNCE["started"] is None:
                    _ANNOUNCE["started"] = now
                    _say("lineanalog: compiling the numerical kernels for this machine, once after installing or "
                         "upgrading (about half a minute of CPU time, longer on a busy machine; numba caches them "
                         "for later runs) ...")

        def on_end(self, data):
            stack = frames.__dict__.setdefault("stack", [])
            frame = stack.pop() if stack else None
            if frame is None:
                return
            name, start, inside = frame
            seconds = time.perf_counter() - start
            outer = next((f for f in reversed(stack) if f is not None), None)
            with _ANNOUNCE_LOCK:
                if outer is None:
                    _ANNOUNCE["seconds"] += seconds
                else:
                    outer[2] += seconds
                each = _ANNOUNCE["each"]
                each[name] = each.get(name, 0.0) + seconds - inside

    event.register("numba:compile", _Announcer())
    atexit.register(_report_compilation)


def _say(text: str) -> None:
    stream = _ANNOUNCE["stream"]
    if stream is not None:
        try:
            print(text, file=stream, flush=True)
        except (OSError, ValueError):  # a closed or vanished stream: the note is not worth an error
            pass


def _report_compilation() -> None:
    if _ANNOUNCE["kernels"]:
        slowest = sorted(_ANNOUNCE["each"].items(), key=lambda item: -item[1])[:3]
        shares = ", ".join(f"{name} {seconds:.0f} s" for name, seconds in slowest)
        _say(f"lineanalog: {_ANNOUNCE['kernels']} kernels compiled in {_ANNOUNCE['seconds']:.0f} s ({shares}"
             f"{', …' if len(_ANNOUNCE['each']) > 3 else ''}: each kernel's own time, without the kernels it calls); "
             "later runs load them from the cache")


_POOL = None
_POOL_LOCK = threading.Lock()


def thread_pool():
    """The package's worker threads (one per core, at least two), for compiled loops that release the GIL."""
    global _POOL
    with _POOL_LOCK:  # two first calls at once must not make two pools
        if _POOL is None:
            from concurrent.futures import ThreadPoolExecutor

            _POOL = ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2), thread_name_prefix="lineanalog")
    return _POOL
