"""A fused multiply-add for the compiled kernels: ``fma(a, b, c)`` is a b + c rounded once.

numba compiles without fast-math, where LLVM may not contract ``a * b + c`` into one instruction, so each product
and each sum is rounded and waits for the one before.  The recurrences of the kernels (the elimination along a
run in :mod:`lineanalog.kernels`, Miller's recurrence in :mod:`lineanalog.bessel_ratio`) are chains of such
products and sums; fused, a step has about half the instructions and half the latency.  ``llvm.fma`` rather than
``llvm.fmuladd``: its rounding is fixed (once), whatever the machine and whatever the code around it, so two loops
that do the same step give the same numbers, which the kernels rely on (the sweep again from a mark repeats the
forward sweep bit for bit).  It is one instruction on any x86-64 CPU with FMA (2013 on); elsewhere LLVM calls
the C library's ``fma``, which is exact and slow.
"""

from __future__ import annotations

from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

__all__ = ["fma"]


@intrinsic
def fma(typingctx, a, b, c):
    """a b + c with one rounding (float64); usable inside numba-compiled code only."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fused = builder.module.declare_intrinsic("llvm.fma", [double], ir.FunctionType(double, [double] * 3))
        return builder.call(fused, args)

    return sig, codegen
