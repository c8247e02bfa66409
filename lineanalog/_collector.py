"""A pause of Python's cyclic garbage collector, for work that makes many objects and frees none of them.

The collector's passes walk every object alive (tens of thousands after numba, scipy and a network are loaded), and
a job that allocates many container objects triggers them over and over while finding nothing to free: reading a
netlist (20–30 % of reading 10,000–40,000 vessels), building its circuit (half of building 40,000 vessels) and
drawing a figure (matplotlib's artists and transforms: 0.1–0.2 s of a ``lineanalog run``'s figures) all did so.
Reference counting frees objects as usual meanwhile; cycles made during the pause are collected by the first
pass after it.

One module at the bottom of the layers (beside :mod:`lineanalog.errors`), so that the readers (:mod:`lineanalog.io`),
the circuit builder (:mod:`lineanalog.circuit`) and the figures (:mod:`lineanalog.plotting`) share it.
"""

from __future__ import annotations

import contextlib
import gc

__all__ = ["paused"]


@contextlib.contextmanager
def paused():
    """Within this block (or the function it decorates) the cyclic garbage collector does not run; after it the
    collector is as it was before: on again if it was on, still off if it was off (a pause inside another pause,
    or a caller that turned it off, keeps it off), also when the block raises.

    The collector's switch is the process's: a pause in one thread pauses it for all of them.

    Examples
    --------
    >>> import gc
    >>> with paused():
    ...     gc.isenabled()
    False
    >>> gc.isenabled()
    True
    """
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()
