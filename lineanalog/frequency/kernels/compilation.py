"""How the kernels are compiled and cached, and how many frequencies a block holds.

- :data:`LANES` (``_W`` inside the kernels): the frequencies of one block, the width of every lane loop;
- ``_KERNEL``: the decorator options of the kernels that run without numba's reference counting, with
  ``noalias`` (:func:`_noalias_option`); ``_HELPER`` those of the small helpers they call;
- one cache stamp for the whole package (:func:`package_stamp`): a kernel's cache entry is fresh only while
  every module of this package, and the physics modules compiled into it (:data:`COMPILED_IN`), is unchanged,
  not just the one that defines it.

The lowest module of the package: imports numba only, and is imported by the package before any kernel is
defined (every ``cache=True`` decorator must find the stamp in place).
"""

from __future__ import annotations

import os

from lineanalog.cache_stamp import files_stamp, stamp_caches


def _noalias_option() -> dict:
    """``{"noalias": True}`` for the kernels' decorators where this numba can take it, else ``{}``.

    numba's compiler has a flag that marks every pointer argument of a function ``noalias`` (its parfors compile
    their gufuncs so), but its decorators have no option for it: one is mapped here onto that flag.  It tells LLVM
    that no two arrays a kernel is handed overlap where it reads or writes them, which they never do: no call
    passes one array twice, nor two views of one buffer, but the KEEP_SCALES runs (from :func:`_chain_run_marked`
    and :func:`_sweep`), whose ``st`` is also their ``ratio``, which they never touch.  Without the flag LLVM
    must allow for overlaps, and either checks every lane loop that reads one array and writes another at run
    time (about 150 instructions in each elimination outside the runs) or leaves it, and the row copies, one
    scalar at a time.  55-artery
    tree, 1086 nodes, input impedance on one thread: 14.8 → 10.9 ns per node and block of frequencies (four
    rounds, alternating processes); a ladder, one long run, 7.3 either way.  The arithmetic is unchanged, and so
    are the results, bit for bit.  A numba without the flag compiles the kernels without it."""
    from numba.core import compiler, cpu, options

    if not isinstance(getattr(compiler.Flags, "noalias", None), property):
        return {}
    if not hasattr(cpu.CPUTargetOptions, "noalias"):
        cpu.CPUTargetOptions.noalias = options.TargetOptions.Mapping("noalias")
    return {"noalias": True}


# the kernels that run without reference counting (see _forward) and whose array arguments never overlap
_KERNEL = dict(cache=True, nogil=True, error_model="numpy", _nrt=False, no_cfunc_wrapper=True, **_noalias_option())
# The small helpers of the tree kernels (_keep_state, _affine_step, _back_lanes, _back_start, _carry_from,
# _keep_pressure, _gather_sites, _lanes, _flag_short_to_open, _flush_tile): each compiled once per signature and
# linked into its callers, where LLVM inlines it (checked in the compiled kernels' LLVM: no call to one is left
# inside a loop over positions, nor to _flush_tile in _back_full; _lanes and _flag_short_to_open stay calls, once
# a block), without reference counting and without the CPython and C wrappers numba would otherwise build for
# each: they are never called from Python, where calling one would crash (a kernel's ``py_func`` run in Python
# calls its helpers so: the loop and residual kernels' tests do, and their helpers keep inline="always").  As
# inline="always" each had been typed and lowered again at every call site (_flush_tile, three sites: 1–1.7 s of
# the first every-node solve).  The rest stay inline="always": compiled apart, the lane-loop steps (_chain_lanes,
# _chain_affine_group, _chain_affine, _eliminate, _back_step, _back_state_lanes) were left as calls in the runs
# and the back substitution by LLVM (every-node solves 1.25-1.5x slower), and with the run-ahead tests
# (_affine_run_ahead, _tabulated_run_ahead) and intrinsics' power-of-two helpers apart the 55-artery Womersley
# tree's sweep took 1.3x as long (benchmarks/README.md, issue 24).
_HELPER = dict(nogil=True, error_model="numpy", _nrt=False, no_cpython_wrapper=True, no_cfunc_wrapper=True,
               **_noalias_option())
# The kernels that only other kernels call (the run functions, _chain_run_marked, _sweep_segment,
# _lambda_at_exit): _KERNEL without the CPython and C wrappers numba would build and optimise for each (about
# 0.2 s of a cold compile apiece, benchmarks/README.md, issue 24); still cached, so that a caller compiled later
# (another kind of solve) loads them rather than compiling them again.  The machine code of the kernel itself is
# the same.  Called from Python, one would crash: nothing does (the Python side calls _forward, _sweep,
# _source, _init_rows, _eliminate_each, the back substitutions and the groups, which keep their wrappers).
_INTERNAL = dict(_KERNEL, no_cpython_wrapper=True)


LANES = 16  # frequencies per block: enough independent chains to hide the latency of one elimination step
_W = LANES


_PACKAGE = os.path.dirname(os.path.abspath(__file__))

COMPILED_IN = ("physics/bessel_ratio.py", "physics/losses.py", "physics/womersley_table.py")
"""Modules outside this package (relative to ``lineanalog/``) whose compiled functions or constants the kernels
take in (:mod:`~lineanalog.frequency.kernels.womersley` compiles φ's evaluation from
:mod:`lineanalog.physics.bessel_ratio`, which reads its table's constants from the other two): their contents are
part of the stamp, so that an edit of φ's table recompiles the kernels rather than leaving them stale.
``tests/frequency/test_kernel_stamp.py`` checks that every lineanalog module the kernels import is here."""


def stamped_files() -> list[str]:
    """The files :func:`package_stamp` hashes, in its order: this package's modules, then :data:`COMPILED_IN`."""
    root = os.path.dirname(os.path.dirname(_PACKAGE))
    return ([os.path.join(_PACKAGE, name) for name in sorted(os.listdir(_PACKAGE)) if name.endswith(".py")]
            + [os.path.join(root, *relative.split("/")) for relative in COMPILED_IN])


def package_stamp() -> str | None:
    """The sha256 of the files of :func:`stamped_files` (names and contents, in order), once per process; None
    where they cannot be read as files (a zip import)."""
    return files_stamp(tuple(os.path.normcase(path) for path in stamped_files()))


def _stamp_caches_by_package() -> bool:
    """Make :func:`package_stamp` the freshness stamp of the on-disk cache of every kernel defined in this package;
    returns whether it is in place.

    numba stamps a function's cache entry with the source of the one file that defines it, but the kernels
    inline helpers, intrinsics and constants of the other modules here (:func:`_fma`, the row numbers …): an
    edit of one of those would leave every kernel that uses it loaded stale from the cache, with no error (found
    in review when ``_fma`` first went into a module of its own: ``benchmarks/README.md``, fifth round).  Every
    module of the package is registered with :func:`lineanalog.cache_stamp.stamp_caches`, which stamps the
    functions they define with all of them and :data:`COMPILED_IN`: an edit anywhere in the package recompiles
    every kernel.  Where numba lacks the classes that relies on, or ``NUMBA_CACHE_LOCATOR_CLASSES`` names the
    locators, numba's per-file stamps hold."""
    files = stamped_files()
    own = [path for path in files if os.path.dirname(path) == _PACKAGE]
    return stamp_caches(own, [path for path in files if path not in own])


PACKAGE_STAMPED = _stamp_caches_by_package()
