"""How the kernels are compiled, and how many frequencies a block holds.

- :data:`LANES` (``_W`` inside the kernels): the frequencies of one block, the width of every lane loop;
- ``_KERNEL``: the decorator options of the kernels that run without numba's reference counting, with
  ``noalias`` (:func:`_noalias_option`).

The lowest module of the package: imports numba only.
"""

from __future__ import annotations


def _noalias_option() -> dict:
    """``{"noalias": True}`` for the kernels' decorators where this numba can take it, else ``{}``.

    numba's compiler has a flag that marks every pointer argument of a function ``noalias`` (its parfors compile
    their gufuncs so), but its decorators have no option for it: one is mapped here onto that flag.  It tells LLVM
    that no two arrays a kernel is handed overlap where it reads or writes them, which they never do: no call
    passes one array twice, nor two views of one buffer, but :func:`_chain_run_marked`, whose ``st`` is also the
    ``ratio`` of a KEEP_SCALES run, which never touches it.  Without the flag LLVM must allow for overlaps, and
    either checks every lane loop that reads one array and writes another at run time (about 150 instructions
    in each elimination outside the runs) or leaves it, and the row copies, one scalar at a time.  55-artery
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
_KERNEL = dict(cache=True, nogil=True, error_model="numpy", _nrt=False, **_noalias_option())


LANES = 16  # frequencies per block: enough independent chains to hide the latency of one elimination step
_W = LANES

