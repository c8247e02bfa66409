"""Memory that solves keep for the next solve: a pool for the result arrays of dropped Solutions.

A :class:`~lineanalog.frequency.solution.Solution` of a fine tree holds two (frequencies × nodes) complex arrays, 34 MB
for the 55-artery tree at 1086 nodes and F = 1000.  On the virtual machines the project runs on, the first touch of a
fresh page is slow: glibc hands such arrays back to the kernel when they are freed, and the next solve faults
every page in again (in the benchmark, 8–11 ms a solve of that tree against 3.7–4.2 ms on arrays reused).  A study
that solves thousands of trees, or a sweep that solves one tree again and again, drops each result before the next
solve; the pool hands that memory to the next solve instead.

An array is handed out again only when nothing refers to it any more: every view of it (``sol.pressure[:, 3]``,
``np.asarray(...)``, a memoryview) holds a reference to it, which :func:`sys.getrefcount` counts; and only for a
result of at least half its size, so that a small result never holds on to a large block.  The memory of a
dropped result stays with the pool until a later solve takes it or :func:`release` gives it back; the pool keeps
at most :data:`MAX_KEPT_BYTES` in all (the least recently handed out are forgotten first, the free ones before
those in use).  :func:`pooling` turns it off for a block of code in the calling thread.
"""

from __future__ import annotations

import contextlib
import sys
import threading

import numpy as np

MIN_BYTES = 1 << 20  # smaller arrays come from malloc's own free lists, whose pages stay mapped
MAX_KEPT_BYTES = 512 << 20  # the most the pool keeps, in use or free


def _references(owners: list, i: int) -> int:
    return sys.getrefcount(owners[i])


# what _references counts for an array that only the pool's list holds: measured, not assumed, because how many
# references the interpreter's own stack adds has changed between CPython versions
_FREE = _references([np.empty(1)], 0)


class ResultPool:
    """Complex arrays for results, reusing the memory of those no longer referenced anywhere else.

    Parameters
    ----------
    min_bytes, max_kept_bytes : int
        Arrays smaller than ``min_bytes`` or larger than ``max_kept_bytes`` are plain :func:`numpy.empty` ones;
        the pool keeps at most ``max_kept_bytes`` of memory.
    """

    def __init__(self, min_bytes: int = MIN_BYTES, max_kept_bytes: int = MAX_KEPT_BYTES):
        self.min_bytes = min_bytes
        self.max_kept_bytes = max_kept_bytes
        self.enabled = True
        self._owners: list[np.ndarray] = []  # flat complex arrays, the most recently handed out last
        self._lock = threading.Lock()  # solves in several threads at once must never take the same array
        self._thread = threading.local()  # a `pooling` setting of the calling thread, over `enabled`

    def empty(self, shape) -> tuple[np.ndarray, bool]:
        """An uninitialised C-contiguous complex array of ``shape`` and whether its pages have been touched
        before (memory reused from the pool)."""
        size = int(np.prod(shape))
        enabled = getattr(self._thread, "enabled", self.enabled)
        if not enabled or size == 0 or not self.min_bytes <= 16 * size <= self.max_kept_bytes:
            return np.empty(shape, dtype=complex), False
        with self._lock:
            owners = self._owners
            free = [i for i in range(len(owners))
                    if size <= owners[i].size <= 2 * size and _references(owners, i) == _FREE]
            if free:  # the smallest that fits, so that a large one stays for a large result
                owner = owners.pop(min(free, key=lambda i: owners[i].size))
                reused = True
            else:
                owner = np.empty(size, dtype=complex)
                reused = False
            owners.append(owner)
            array = owner[:size].reshape(shape)  # a view: it holds the owner, which is in use until it goes
            self._forget_beyond(self.max_kept_bytes)
        return array, reused

    def _forget_beyond(self, limit: int) -> None:
        """Forget owners, oldest first and free ones before those in use, until at most ``limit`` bytes are kept.
        An owner in use that is forgotten stays valid: its results simply free it when they go."""
        owners = self._owners
        kept = sum(owner.nbytes for owner in owners)
        for want_free in (True, False):
            i = 0
            while kept > limit and i < len(owners):
                if (_references(owners, i) == _FREE) == want_free:
                    kept -= owners.pop(i).nbytes
                else:
                    i += 1

    @property
    def kept_bytes(self) -> int:
        """Bytes of memory the pool holds (free and in use)."""
        with self._lock:
            return sum(owner.nbytes for owner in self._owners)

    def release(self) -> None:
        """Forget every array; the free ones go back to the system."""
        with self._lock:
            self._owners.clear()


RESULTS = ResultPool()
_releasers = []  # other kept scratch (the calling thread's), registered by the modules that keep it


def register_release(function) -> None:
    """Have :func:`release` also call ``function()`` (for scratch that a module keeps for its next call)."""
    _releasers.append(function)


def release() -> None:
    """Give back the memory kept for the next solve: the result pool's, and the calling thread's scratch."""
    RESULTS.release()
    for function in _releasers:
        function()


@contextlib.contextmanager
def pooling(enabled: bool):
    """Turn the result pool on or off for the solves of the calling thread inside a ``with`` block (the
    benchmark's cold runs turn it off); other threads keep :attr:`ResultPool.enabled`."""
    pool = RESULTS
    local = pool._thread
    before = getattr(local, "enabled", None)
    local.enabled = enabled
    try:
        yield pool
    finally:
        if before is None:
            del local.enabled
        else:
            local.enabled = before
