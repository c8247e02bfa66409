"""Where the compiled (numba) code is loaded from, and the threads it runs on.

The lowest layer of lineanalog beside :mod:`lineanalog.errors`: every layer that has a compiled form of a loop
(:mod:`lineanalog.physics.bessel_ratio`, :mod:`lineanalog.frequency.kernels`, :mod:`lineanalog.time.stepping`)
asks this module whether to use it, so none of them imports a higher layer to find out.  Imports nothing of
lineanalog and nothing compiled itself: numba is imported only by the compiled modules, on first use.
"""

from __future__ import annotations

import importlib
import os
import sys
import threading

__all__ = ["numba_allowed", "compiled_module", "thread_pool"]


def numba_allowed() -> bool:
    """False when ``LINEANALOG_NO_NUMBA`` is set (to anything but 0, false, no): the numpy/SciPy paths are used."""
    return os.environ.get("LINEANALOG_NO_NUMBA", "").strip().lower() in ("", "0", "false", "no")


def compiled_module(name: str, python_seconds: float):
    """The compiled module ``name`` (dotted, e.g. ``"lineanalog.physics.bessel_ratio"``) when numba may be used
    and it pays.

    It pays always once numba is loaded, otherwise when the Python path would take ``python_seconds`` or more,
    against the ~0.3 s of importing numba and loading cached kernels (so that a small run never pays for it).
    None when it does not pay, when numba is missing or when ``LINEANALOG_NO_NUMBA`` is set.
    """
    if not numba_allowed() or ("numba" not in sys.modules and python_seconds < 0.3):
        return None
    try:
        return importlib.import_module(name)
    except ImportError:
        return None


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
