"""Compiled step loop (numba) of the transient of :mod:`lineanalog.time.transient`.

Importing this module imports numba; :mod:`lineanalog.time.transient` uses it when numba is installed and
``LINEANALOG_NO_NUMBA`` is not set, and otherwise runs the same steps in Python with SuperLU's own solve.

The loop does exactly what :class:`lineanalog.time.transient._Integrator` does per step (the trapezoid, or the two
backward-Euler half steps at a breakpoint) with the factors SuperLU computed once, so the two agree to rounding.
What it saves is the cost around the arithmetic: SuperLU's solve is written for supernodes and spends most of its
time on bookkeeping when, as here, L and U have two or three entries per column (a tree of cells hardly fills in),
and every Python-level step costs a few sparse-matrix calls.  Here a step is one pass over the history matrix and
one over each factor, in the order they are stored.

SuperLU's factors satisfy Pr A Pc = L U, with ``perm_r`` and ``perm_c`` as returned by
:func:`scipy.sparse.linalg.splu` (``Pr[perm_r[i], i] = 1``, ``Pc[i, perm_c[i]] = 1``); L has a unit diagonal.
So A x = b is L U z = Pr b with x = Pc z, x[i] = z[perm_c[i]].

Subnormal numbers: ahead of a wave front the trapezoidal rule leaves values that decay geometrically towards zero
and pass through the subnormal range (below 2.2e-308), where each operation costs a hundred times more on x86
(a step response of a 1e4-cell ladder ran 2–3× slower because of them).  The loop therefore runs with the
processor's flush-to-zero and denormals-are-zero modes on (MXCSR bits 15 and 6, set for this thread on entry
and restored on exit): a subnormal becomes 0, a change below 2.2e-308 in absolute value, far beneath the
rounding of any pressure or flow that is not itself zero.  On other processors nothing is changed.
"""

from __future__ import annotations

import platform

import numba as nb
import numpy as np
import scipy.sparse as sp
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

__all__ = ["run_steps", "Factors"]

# step kinds, one per step n = 1 … n_steps
TRAPEZOID = 0  # x ← S(g b + D g a + H x), a = u at the start of the step, b = at its end
HALF_STEPS = 1  # two backward-Euler half steps: x ← S(g a + (2M/h) x), then x ← S(g b + (2M/h) x)
BACKWARD_EULER = 2  # x ← S(g b + (M/h) x)


_X86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686")
_FLUSH_BITS = 0x8040  # MXCSR: flush to zero (bit 15) and denormals are zero (bit 6)


def _mxcsr_call(builder, name, slot):
    pointer = ir.IntType(8).as_pointer()
    function = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [pointer]), name)
    builder.call(function, [builder.bitcast(slot, pointer)])


@intrinsic
def _flush_subnormals(typingctx):
    """Turn flush-to-zero and denormals-are-zero on for this thread; returns the previous MXCSR (x86 only)."""

    def codegen(context, builder, signature, args):
        i32 = ir.IntType(32)
        if not _X86:
            return ir.Constant(i32, 0)
        slot = cgutils.alloca_once(builder, i32)
        _mxcsr_call(builder, "llvm.x86.sse.stmxcsr", slot)
        previous = builder.load(slot)
        builder.store(builder.or_(previous, ir.Constant(i32, _FLUSH_BITS)), slot)
        _mxcsr_call(builder, "llvm.x86.sse.ldmxcsr", slot)
        return previous

    return types.int32(), codegen


@intrinsic
def _restore_mxcsr(typingctx, previous):
    """Put back the MXCSR that :func:`_flush_subnormals` returned."""

    def codegen(context, builder, signature, args):
        if not _X86:
            return context.get_dummy_value()
        slot = cgutils.alloca_once(builder, ir.IntType(32))
        builder.store(args[0], slot)
        _mxcsr_call(builder, "llvm.x86.sse.ldmxcsr", slot)
        return context.get_dummy_value()

    return types.void(types.int32), codegen


class Factors:
    """SuperLU's factors of the scaled step matrix, as the flat arrays the loop reads: L without its unit diagonal
    and U without its diagonal, both by columns, and the reciprocals of U's diagonal (a multiplication on the
    solve's critical path instead of a division)."""

    def __init__(self, lu, row, col):
        lower, upper = sp.tril(lu.L, k=-1).tocsc(), sp.triu(lu.U, k=1).tocsc()
        lower.sort_indices()
        upper.sort_indices()
        self.arrays = (np.ascontiguousarray(row, dtype=float), np.ascontiguousarray(col, dtype=float),
                       lu.perm_r.astype(np.int64), lu.perm_c.astype(np.int64),
                       lower.indptr.astype(np.int64), lower.indices.astype(np.int64), lower.data,
                       upper.indptr.astype(np.int64), upper.indices.astype(np.int64), upper.data,
                       1.0 / lu.U.diagonal())


@nb.njit(cache=True, nogil=True)
def _solve(b, x, work, row, col, perm_r, perm_c, l_ptr, l_idx, l_val, u_ptr, u_idx, u_val, u_inv):
    """x = A⁻¹ b for the scaled matrix diag(row) A diag(col) = Pr⁻¹ L U Pc⁻¹, through ``work``."""
    n = b.size
    for i in range(n):
        work[perm_r[i]] = row[i] * b[i]
    for j in range(n):  # L (its unit diagonal implied) by columns
        v = work[j]
        for e in range(l_ptr[j], l_ptr[j + 1]):
            work[l_idx[e]] -= l_val[e] * v
    for j in range(n - 1, -1, -1):  # U by columns
        v = work[j] * u_inv[j]
        work[j] = v
        for e in range(u_ptr[j], u_ptr[j + 1]):
            work[u_idx[e]] -= u_val[e] * v
    for i in range(n):
        x[i] = col[i] * work[perm_c[i]]


@nb.njit(cache=True, nogil=True)
def _loop(kinds, first, second, keep, x, g, dg, m_over_h, h_ptr, h_idx, h_val, row, col, perm_r, perm_c,
          l_ptr, l_idx, l_val, u_ptr, u_idx, u_val, u_inv, states, s_ptr, s_idx, s_val, site_out, flush):
    n = x.size
    rhs = np.empty(n)
    work = np.empty(n)
    kept = 0
    # from here to the restore nothing can raise (no allocation, division or bounds check), so the mode never
    # leaks out of the loop
    previous = _flush_subnormals() if flush else 0
    for step in range(kinds.size + 1):
        if step > 0:
            kind = kinds[step - 1]
            a = first[step - 1]
            b = second[step - 1]
            if kind == TRAPEZOID:
                for i in range(n):
                    s = g[i] * b + dg[i] * a
                    for e in range(h_ptr[i], h_ptr[i + 1]):
                        s += h_val[e] * x[h_idx[e]]
                    rhs[i] = s
                _solve(rhs, x, work, row, col, perm_r, perm_c, l_ptr, l_idx, l_val, u_ptr, u_idx, u_val, u_inv)
            else:
                if kind == HALF_STEPS:
                    for i in range(n):
                        rhs[i] = g[i] * a + m_over_h[i] * x[i]
                    _solve(rhs, x, work, row, col, perm_r, perm_c, l_ptr, l_idx, l_val, u_ptr, u_idx, u_val, u_inv)
                for i in range(n):
                    rhs[i] = g[i] * b + m_over_h[i] * x[i]
                _solve(rhs, x, work, row, col, perm_r, perm_c, l_ptr, l_idx, l_val, u_ptr, u_idx, u_val, u_inv)
        if keep[step]:
            if states.shape[0] > 0:
                for i in range(n):
                    states[kept, i] = x[i]
            for j in range(s_ptr.size - 1):
                s = 0.0
                for e in range(s_ptr[j], s_ptr[j + 1]):
                    s += s_val[e] * x[s_idx[e]]
                site_out[kept, j] = s
            kept += 1
    if flush:
        _restore_mxcsr(previous)


def run_steps(factors: Factors, kinds, first, second, keep, x, g, m_over_h, differential, history, states,
              site_map, site_out):
    """Run the steps; ``x`` (the initial state) ends as the final state, kept states go to ``states`` (which may
    have no rows) and ``site_map @ x`` (CSR) to ``site_out``, one row per kept step."""
    history = history.tocsr()
    history.sort_indices()
    _loop(np.ascontiguousarray(kinds, dtype=np.int8), np.ascontiguousarray(first, dtype=float),
          np.ascontiguousarray(second, dtype=float), np.ascontiguousarray(keep, dtype=np.bool_), x,
          np.ascontiguousarray(g, dtype=float), np.ascontiguousarray(differential * g, dtype=float),
          np.ascontiguousarray(m_over_h, dtype=float), history.indptr.astype(np.int64),
          history.indices.astype(np.int64), np.ascontiguousarray(history.data, dtype=float), *factors.arrays,
          states, site_map.indptr.astype(np.int64), site_map.indices.astype(np.int64),
          np.ascontiguousarray(site_map.data, dtype=float), site_out, _X86)
    return x
