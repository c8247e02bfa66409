"""One freshness stamp for the on-disk numba cache of functions that compile in code of other modules.

numba stamps the cache entry of a ``cache=True`` function with the modification time and size of the one file
that defines it.  A function that inlines a function, or freezes a constant, of another module is then loaded
stale from the cache after an edit of that module, with no error.  :func:`stamp_caches` gives the functions of
chosen files a stamp of their own, the sha256 of those files and of every module compiled into them
(:func:`files_stamp`): an edit of any of them recompiles the functions, as an edit of the defining file did.

numba's decorators have no option for this.  A cache locator put first in numba's list takes the functions of
the registered files, finds their cache folder as numba's own locators would (``NUMBA_CACHE_DIR``,
``__pycache__`` …) and stamps them.  Where numba lacks the classes this relies on, or where
``NUMBA_CACHE_LOCATOR_CLASSES`` names the locators, numba's per-file stamps hold.  Used by
:mod:`lineanalog.physics.bessel_ratio` and, for every module of its package, by
:mod:`lineanalog.frequency.kernels.compilation`.

The lowest layer: the standard library, and numba inside :func:`stamp_caches` (called by modules that import
numba themselves).
"""

from __future__ import annotations

import functools
import hashlib
import os

_LINEANALOG = os.path.dirname(os.path.abspath(__file__))

_STAMPED: dict[str, tuple[str, ...]] = {}
"""A registered defining file (:func:`_key`) → the files its functions' stamp hashes, in order."""


def _key(path: str) -> str:
    return os.path.normcase(os.path.abspath(path))


def package_file(relative: str) -> str:
    """The path of the module ``relative`` to ``lineanalog/`` (``"physics/losses.py"``)."""
    return os.path.join(_LINEANALOG, *relative.split("/"))


@functools.cache
def files_stamp(files: tuple[str, ...]) -> str | None:
    """The sha256 of ``files`` (names and contents, in order), once per process; None where one cannot be read
    as a file (a zip import)."""
    digest = hashlib.sha256()
    try:
        for path in files:
            with open(path, "rb") as source:
                digest.update(os.path.basename(path).encode() + b"\0" + source.read() + b"\0")
    except OSError:
        return None
    return digest.hexdigest()


def stamp_of(py_file: str) -> str | None:
    """The stamp the cached functions defined in ``py_file`` get: None where the file is not registered by
    :func:`stamp_caches` (numba's own stamp then holds) or a stamped file cannot be read."""
    files = _STAMPED.get(_key(py_file))
    return None if files is None else files_stamp(files)


def stamp_caches(defined_in, compiled_in) -> bool:
    """Stamp the on-disk cache of every ``cache=True`` function defined in the files ``defined_in`` with the
    contents of those files and of ``compiled_in`` (the modules whose functions or constants they compile in),
    so that an edit of any of them recompiles the functions rather than leaving them stale.  Returns whether the
    stamp is in place.

    To be called before the defining module's first ``cache=True`` decorator: numba picks a function's locator
    when the decorator runs."""
    if not _install():
        return False
    files = tuple(_key(path) for path in (*defined_in, *compiled_in))
    for path in defined_in:
        _STAMPED[_key(path)] = files
    return True


@functools.cache
def _install() -> bool:
    """Put the stamping locator first in numba's list of cache locators (once); False where numba lacks the
    classes it relies on."""
    try:
        from numba.core import caching

        locators = caching.CacheImpl._locator_classes
        base = caching._CacheLocator
    except (ImportError, AttributeError):
        return False
    # this module executed again (importlib.reload): the earlier locator reads the earlier registry
    locators[:] = [cls for cls in locators if not getattr(cls, "lineanalog_stamp", False)]

    class StampLocator(base):
        """numba's own locator for the function, with :func:`stamp_of` as its source stamp."""

        lineanalog_stamp = True

        def __init__(self, inner, py_file, stamp):
            self._inner = inner
            self._py_file = py_file  # read by numba's warning that a function cannot be cached
            self._stamp = stamp

        def ensure_cache_path(self):
            self._inner.ensure_cache_path()

        def get_cache_path(self):
            return self._inner.get_cache_path()

        def get_source_stamp(self):
            return self._stamp

        def get_disambiguator(self):
            return self._inner.get_disambiguator()

        @classmethod
        def from_function(cls, py_func, py_file):
            stamp = stamp_of(py_file)
            if stamp is None:
                return None
            for other in locators:  # the others, in numba's order (another stamping locator declines this file)
                if other is not cls:
                    inner = other.from_function(py_func, py_file)
                    if inner is not None:
                        return cls(inner, py_file, stamp)
            return None

    locators.insert(0, StampLocator)
    return True
