"""What the kernels need below numba's Python: numba intrinsics, which emit LLVM instructions directly, and the
exact power-of-two helpers built on them.

- ``_bits`` / ``_from_bits``: a float64 as its IEEE bits and back (bitcasts);
- :func:`_fma`: a b + c rounded once (``llvm.fma``) where numba targets a CPU with FMA (:data:`FUSED`);
- :func:`_inverse_power_of_two` and :func:`_log2_of`: the rescale of a state by an exact power of two, and its
  exponent;
- ``_stream_store`` / ``_store_fence``: non-temporal stores of the outputs, made visible before a kernel returns;
- :func:`_take_block`: an atomic counter's next value, the next block of frequencies for whichever thread asks.

Imports numba and llvmlite only.  Intrinsics and ``inline="always"`` functions are compiled into the kernels that
call them, in whichever module those live; the package's cache stamp
(:func:`lineanalog.frequency.kernels.compilation.package_stamp`) sees an edit here.
"""

from __future__ import annotations

import numba as nb
from llvmlite import ir
from numba.core import cgutils, config, types
from numba.extending import intrinsic


@intrinsic
def _bits(typingctx, x):
    """The IEEE bits of a float64 as an int64 (a bitcast)."""
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return sig, codegen


@intrinsic
def _from_bits(typingctx, x):
    """The float64 whose IEEE bits are the int64 ``x``."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


def _target_has_fma() -> bool:
    """Whether numba compiles for a CPU with fused multiply-add instructions (the host's unless NUMBA_CPU_NAME or
    NUMBA_CPU_FEATURES say otherwise, e.g. ``generic`` for a cache shared between machines)."""
    if config.CPU_FEATURES:
        return "+fma" in config.CPU_FEATURES.split(",")
    if config.CPU_NAME not in (None, "host"):
        return False
    import llvmlite.binding as llvm

    return bool(llvm.get_host_cpu_features().get("fma", False))


FUSED = _target_has_fma()  # whether _fma is one instruction here; else a product and a sum


@intrinsic
def _fma(typingctx, a, b, c):
    """a b + c: with one rounding (LLVM's ``llvm.fma``) when numba targets a CPU with FMA (:data:`FUSED`), else a
    product and a sum, each rounded.

    numba compiles without fast-math, where LLVM may not contract ``a * b + c`` into one instruction, and the
    steps along a run are chains of products and sums, each waiting for the one before; fused, a step is half the
    instructions and half the latency (input impedance only, N = 1e5, F = 10: 1.27 → 0.65 ms).  ``llvm.fma``
    rather than ``llvm.fmuladd`` fixes the rounding whatever the code around it, so the forward sweep and the
    sweep again from a mark (:func:`_back_full`) give the same numbers; a product and a sum without fast-math
    flags are as deterministic.  Without FMA, ``llvm.fma`` would be a call to the C library's ``fma`` in every
    lane, exact but unvectorised: with ``NUMBA_CPU_NAME=generic`` that took the input impedance at N = 1e5,
    F = 10 from 2.65 to 10.7 ms (found in review).  numba's cache checks only the file that defines a kernel, so
    an edit here would leave the kernels elsewhere stale but for the package's cache stamp
    (:func:`lineanalog.frequency.kernels.compilation.package_stamp`)."""
    if not all(isinstance(t, (types.Float, types.Integer)) for t in (a, b, c)):
        return None  # a typing error at the call, not a failure in code generation
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        x, y, z = (context.cast(builder, value, kind, types.float64)
                   for value, kind in zip(args, signature.args))
        if not FUSED:
            return builder.fadd(builder.fmul(x, y), z)
        fused = builder.module.declare_intrinsic("llvm.fma", [double], ir.FunctionType(double, [double] * 3))
        return builder.call(fused, [x, y, z])

    return sig, codegen


@nb.njit(inline="always")
def _inverse_power_of_two(s):
    """2^-e with 2^e <= s < 2^(e+1): exact, so the rescaling adds no rounding (s = 0 gives 2^1023, leaving 0)."""
    return _from_bits(0x7FE0000000000000 - (_bits(s) & 0x7FF0000000000000))


@nb.njit(inline="always")
def _log2_of(power):
    """log2 of a power of two (of :func:`_inverse_power_of_two`), exactly, from its exponent bits."""
    return float(((_bits(power) >> 52) & 0x7FF) - 1023)


@intrinsic
def _stream_store(typingctx, array, row, col, re, im):
    """``array[row, col] = complex(re, im)`` with non-temporal stores (LLVM ``!nontemporal``): the line goes to
    memory without being read first and without displacing the caches.  Unchecked, like numba's own indexing."""
    sig = types.void(array, row, col, re, im)

    def codegen(context, builder, signature, args):
        array_type = signature.args[0]
        data = context.make_array(array_type)(context, builder, value=args[0])
        item = cgutils.get_item_pointer(context, builder, array_type, data, [args[1], args[2]], wraparound=False)
        pointer = builder.bitcast(item, ir.DoubleType().as_pointer())
        hint = builder.module.add_metadata([ir.Constant(ir.IntType(32), 1)])
        builder.store(args[3], pointer).set_metadata("nontemporal", hint)
        second = builder.gep(pointer, [ir.Constant(ir.IntType(32), 1)])
        builder.store(args[4], second).set_metadata("nontemporal", hint)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _store_fence(typingctx):
    """A sequentially consistent fence: non-temporal stores are weakly ordered, so they are made visible before
    the kernel returns and another thread reads the outputs."""

    def codegen(context, builder, signature, args):
        builder.fence("seq_cst")
        return context.get_dummy_value()

    return types.void(), codegen


@intrinsic
def _take_block(typingctx, counter):
    """``counter[0] += 1`` as one atomic operation; returns the value before it: the next block of frequencies,
    handed to whichever thread asks first."""
    sig = types.int64(counter)

    def codegen(context, builder, signature, args):
        array_type = signature.args[0]
        data = context.make_array(array_type)(context, builder, value=args[0])
        zero = ir.Constant(ir.IntType(64), 0)
        item = cgutils.get_item_pointer(context, builder, array_type, data, [zero], wraparound=False)
        # monotonic: each value is taken once; what the blocks write is published by the threads' join
        return builder.atomic_rmw("add", item, ir.Constant(ir.IntType(64), 1), "monotonic")

    return sig, codegen
