"""Compiled kernels (numba) for the tree elimination of :mod:`lineanalog.frequency.solver`.

Importing this module imports numba; :mod:`lineanalog.frequency.solver` imports it only for a compiled solve and falls
back to its numpy path when numba is missing or disabled (``LINEANALOG_NO_NUMBA=1``).

The kernels carry out the projective elimination of :func:`lineanalog.frequency.tree.solve_tree` (Kirchhoff's current
law at the nodes and the branch law P_from − P_to = z Q, eliminated from the terminations towards the source, then
substituted back from the source outwards).  Per node n, Q_in = (b_n / a_n) P_n for its subtree:

    through its parent branch z:   a' = a + z b
    into the parent p:             a_p ← a_p a',  b_p ← b_p a' + a_p b   (the admittances b/a add)
    back from the source:          Q_n = P_p w,  w = b / a',   P_n = P_p a / a' = P_p (1 + τ),  τ = −z w

What makes them fast:

- element values are formed inside the loop, z = R + jωL per branch and y = jωC per node, plus tabulated
  corrections only where a value is not affine in jω (terminations, frequency-dependent losses, exact cells), so
  no (frequencies × cells) array of element values is made;
- frequencies go in blocks of :data:`LANES`; the recurrence along a chain (each node waits for the one below it)
  then runs on sixteen frequencies at once;
- a *run* of single children (the cells of a vessel: consecutive positions in the depth-first order) is swept by
  the run functions (:func:`_make_chain_run`) with its state in rows of a small flat array instead of a parent
  row per node: a fresh parent has a = 1, b = y, so the step is a' = a + z b, b_p = y a' + b, written as a loop
  over the lanes that LLVM's loop vectoriser turns into SIMD code.  States of their own (4 LANES values) are
  kept only for the positions outside the runs and their parents
  (:func:`lineanalog.frequency.compiled_tree.state_rows`).  These loops index the arrays directly: a row view inside the
  loop costs a reference-counting call per step, which had made the loop several times slower;
- with every node asked for, a run keeps nothing per position: the sweep leaves a *mark* (its state) every
  :data:`SEGMENT` positions, and the back substitution (:func:`_back_full`) sweeps each segment again from its
  mark into a buffer that stays in L1 and takes P = λ a, Q = λ b from those states (λ = P / a, carried from
  cell to cell by the rescales, which are powers of two).  Against keeping w = b / a' at every position this
  removes the scratch traffic (26 MB written and read again at N = 1e5, F = 10) and the division per position;
  chosen sites are gathered the same way as the back substitution meets them; outside the runs w = b / a' is
  kept and P_k = P_p (1 + τ), Q_k = P_p w; with only the input impedance asked for, nothing per node is stored
  at all;
- the back substitution carries the parent's pressure along a chain and writes a row back only where a
  junction needs it (``stash``);
- indices that LLVM must see through are unsigned where they are computed at run time (``np.uint64``): for a
  signed index numba adds a select for negative values, after which LLVM can no longer tell that two stores do
  not overlap and leaves the lane loop unvectorised (the kept states: 5.9 → 1.6 ms at 1e5 positions);
- the products and sums of a step are fused multiply-adds (:func:`_fma`), which halve its instructions and the
  latency of the chain from one position to the next (input impedance only, N = 1e5, F = 10: 1.27 → 0.65 ms);
- the rescaling that keeps a and b finite multiplies by an exact power of two (built from the exponent bits of the
  largest part), so it adds no rounding and needs no division;
- each core takes blocks one at a time from a shared atomic counter (:func:`_take_block`), with its own
  scratch, on a Python thread (the kernels release the GIL); a single block over many positions has its back
  substitution split over two threads (:func:`_split_back`).

Nodes are addressed by their *position* in the depth-first (pre-)order from the source: position 0 is the source
node, and every node's parent has a smaller position.  A kernel sets ``status[f] = 1`` where it meets a case it does not
treat (all of a, b zero or not finite at the source, a short to an open end, no admittance at the source: the ω = 0
degeneracies); the caller solves those frequencies again with the numpy path, which treats them or names them.
"""

from __future__ import annotations

import threading

import numba as nb
import numpy as np
from llvmlite import ir
from numba.core import cgutils, config, types
from numba.extending import intrinsic

from lineanalog.compiled import thread_pool
from lineanalog.frequency import memory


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

__all__ = ["LANES", "tree_solve", "flow_samples", "block_layout"]

LANES = 16  # frequencies per block: enough independent chains to hide the latency of one elimination step
_W = LANES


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
    F = 10 from 2.65 to 10.7 ms (found in review).  Defined here, not in a module of its own: numba's cache
    checks only the file that defines a kernel, so a change to a helper elsewhere would leave stale kernels."""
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


# Rows of ``ew``, the scratch of one elimination outside the runs (in :func:`_forward`): the branch's z and a',
# then the child's state (a, b: four rows), the parent's, and the parent's new state (see _eliminate)
_EZ, _ET, _EC, _EP, _EN = 0, 2, 4, 8, 12
ELIMINATE_ROWS = 16


# Rows of the chain state ``st`` (one array, so that the loop vectoriser needs no run-time alias checks between
# the state and what it reads: with ω and z, y in arrays of their own a step took 1.5× as long)
_A_RE, _A_IM, _B_RE, _B_IM, _OMEGA, _Z_RE, _Z_IM, _Y_RE, _Y_IM, _ACC, _LOG2 = range(11)
# the tabulated z corrections of the second to fourth step of a group (_chain_affine_group), the first's in _Z_RE
_Z1_RE, _Z1_IM, _Z2_RE, _Z2_IM, _Z3_RE, _Z3_IM = range(11, 17)
STATE_ROWS = 17


# what a sweep along a run keeps per position (a constant of each run function)
# KEEP_SCALES: nothing per position, but the sum of log2 of the rescales in row _LOG2 (for _split_back)
KEEP_NOTHING, KEEP_SCALES, KEEP_STATES = 0, 1, 2
STATES_WIDTH = 5 * _W  # a row of KEEP_STATES: a, b (real and imaginary parts) and the rescale, per lane


@nb.njit(inline="always")
def _keep_state(kept, row, i, ar, ai, br, bi, inv):
    """KEEP_STATES: the state (a, b) a step starts from and the factor its result is rescaled by, in row ``row``
    of the flat ``kept`` (rows of :data:`STATES_WIDTH`: a, b and the rescale, each for all lanes)."""
    # unsigned: numba then adds no wraparound for negative indices, whose select LLVM cannot see through
    base = np.uint64(row) * np.uint64(STATES_WIDTH) + np.uint64(i)
    kept[base] = ar
    kept[base + np.uint64(_W)] = ai
    kept[base + np.uint64(2 * _W)] = br
    kept[base + np.uint64(3 * _W)] = bi
    kept[base + np.uint64(4 * _W)] = inv


@nb.njit(inline="always")
def _log2_of(power):
    """log2 of a power of two (of :func:`_inverse_power_of_two`), exactly, from its exponent bits."""
    return float(((_bits(power) >> 52) & 0x7FF) - 1023)


@nb.njit(inline="always")
def _chain_lanes(st, ratio, k, off, r, lk, c, keep):
    """The lanes of one step of a run of a chain: the state (a, b) of position k, in rows ``_A_RE`` … ``_B_IM``
    of ``st`` (real and imaginary parts), seen through its branch z into its parent, whose only child it is: the
    parent's own a = 1 and b = y, so the elimination of :func:`_forward` reduces to a' = a + z b,
    b_p = y a' + b, with
    z = r + jω lk + the tabulated correction in rows ``_Z_RE``, ``_Z_IM`` and y = jω c + the one in rows
    ``_Y_RE``, ``_Y_IM``.  With ``keep`` = KEEP_STATES, the state and the rescale go to row k − off of
    ``ratio`` (:func:`_keep_state`) and the smallest |a'|² to row ``_ACC``.  The lanes are independent, so
    LLVM's vectorisers turn this loop into SIMD instructions (about three times as fast as a lane-by-lane
    form).

    The affine parts come in as scalars and only ``st`` is read in the loop: with R[k], L[k], C[k − 1] read
    from their arrays here (or the corrections gathered from the tables), LLVM cannot tell that the stores
    into ``st`` leave them unchanged, and the loop ran one lane at a time (a Womersley cell, 57 → 32 ns)."""
    for i in range(_W):
        ar = st[_A_RE * _W + i]
        ai = st[_A_IM * _W + i]
        br = st[_B_RE * _W + i]
        bi = st[_B_IM * _W + i]
        om = st[_OMEGA * _W + i]
        zr = r + st[_Z_RE * _W + i]
        zi = om * lk + st[_Z_IM * _W + i]
        yr = st[_Y_RE * _W + i]
        yi = om * c + st[_Y_IM * _W + i]
        thr = _fma(zr, br, _fma(-zi, bi, ar))  # a' = a + z b
        thi = _fma(zr, bi, _fma(zi, br, ai))
        nbr = _fma(yr, thr, _fma(-yi, thi, br))  # b_p = y a' + b
        nbi = _fma(yr, thi, _fma(yi, thr, bi))
        inv = _inverse_power_of_two(max(max(abs(thr), abs(thi)), max(abs(nbr), abs(nbi))))
        st[_A_RE * _W + i] = thr * inv
        st[_A_IM * _W + i] = thi * inv
        st[_B_RE * _W + i] = nbr * inv
        st[_B_IM * _W + i] = nbi * inv
        if keep == KEEP_STATES:
            # |a'|² is 0 only for a short to an open end (ω = 0), which the numpy path treats: flagged by _ACC
            st[_ACC * _W + i] = min(st[_ACC * _W + i], thr * thr + thi * thi)
            _keep_state(ratio, k - off, i, ar, ai, br, bi, inv)
        elif keep == KEEP_SCALES:
            st[_LOG2 * _W + i] += _log2_of(inv)


@nb.njit(inline="always")
def _affine_step(ar, ai, br, bi, zr, zi, yi):
    """(a', b_p) of one unscaled step of a run through z = zr + j zi into a parent of y = j yi, fused
    (:func:`_fma`)."""
    thr = _fma(zr, br, _fma(-zi, bi, ar))
    thi = _fma(zr, bi, _fma(zi, br, ai))
    return thr, thi, _fma(-yi, thi, br), _fma(yi, thr, bi)


@nb.njit(inline="always")
def _chain_affine_group(st, ratio, k, off, R, L, C, keep, tabulated):
    """Four steps of :func:`_chain_affine` in one loop over the lanes, positions k … k − 3, rescaled only after
    the last; with ``tabulated`` (a constant at each call) z has a tabulated part too, in rows ``_Z_RE``,
    ``_Z_IM``, ``_Z1_RE`` … ``_Z3_IM`` (Womersley's R φ: :func:`_tabulated_run_ahead`), added as
    :func:`_chain_lanes` adds it, so the bits are those of four of its steps but for the sign of an exact zero
    (its y = 0 + jωc enters as 0·a' + …, which can turn −0 into +0; found in review at ω = 0) (a Womersley cell,
    input impedance of the 55-artery tree at 1e5 cells, one block: 32 → 21 ns; an affine cell takes 6.5).

    Rescaling multiplies by a power of two, which is exact, and the values of a step are homogeneous in (a, b):
    a' and b_p of degree one, |a'|² of degree two.  So, as long as nothing under- or overflows, the result is
    bit for bit that of four single steps, with about a third fewer operations per step (input
    impedance only, N = 1e4, F = 100: 0.91 → 0.64 ms; every node, N = 1e5, F = 100: 57 → 51 ms).  That holds
    here: the state enters normalised (its largest part in [1, 2), as every step, elimination and initial state
    leaves it), and one step changes its size by a factor between 1/g and g, g = 1 + |z| + |y| + |z y| (the step
    has determinant 1), so four steps stay far inside the exponent range for any physical element values (SI
    |z| below about 1e12).  A state entered with parts near 1e-150 could make |a'|² underflow in one path and not
    the other (found in review with random states).  With KEEP_STATES the first three results are kept unscaled
    with the factor 1 and the last rescale with the fourth, so P = λ a and Q = λ b rebuilt from them
    (:func:`_back_state_lanes`) are bit for bit those of four single steps.  The helpers take and return scalars:
    an inlined helper that takes an array makes numba count references to it at every step (1.5× slower)."""
    # the four steps are written out: as a `for j in range(4)` loop inside the lane loop the lanes were no
    # longer vectorised (input only, N = 1e4, F = 100: 0.8 -> 2.0 ms, measured)
    r0 = R[k]
    l0 = L[k]
    c0 = C[k - 1]
    r1 = R[k - 1]
    l1 = L[k - 1]
    c1 = C[k - 2]
    r2 = R[k - 2]
    l2 = L[k - 2]
    c2 = C[k - 3]
    r3 = R[k - 3]
    l3 = L[k - 3]
    c3 = C[k - 4]
    for i in range(_W):
        om = st[_OMEGA * _W + i]
        ar = st[_A_RE * _W + i]
        ai = st[_A_IM * _W + i]
        br = st[_B_RE * _W + i]
        bi = st[_B_IM * _W + i]
        acc = st[_ACC * _W + i]
        z0r, z0i, z1r, z1i, z2r, z2i, z3r, z3i = r0, om * l0, r1, om * l1, r2, om * l2, r3, om * l3
        if tabulated:
            z0r += st[_Z_RE * _W + i]
            z0i += st[_Z_IM * _W + i]
            z1r += st[_Z1_RE * _W + i]
            z1i += st[_Z1_IM * _W + i]
            z2r += st[_Z2_RE * _W + i]
            z2i += st[_Z2_IM * _W + i]
            z3r += st[_Z3_RE * _W + i]
            z3i += st[_Z3_IM * _W + i]
        thr, thi, nbr, nbi = _affine_step(ar, ai, br, bi, z0r, z0i, om * c0)
        t2r, t2i, n2r, n2i = _affine_step(thr, thi, nbr, nbi, z1r, z1i, om * c1)
        t3r, t3i, n3r, n3i = _affine_step(t2r, t2i, n2r, n2i, z2r, z2i, om * c2)
        t4r, t4i, n4r, n4i = _affine_step(t3r, t3i, n3r, n3i, z3r, z3i, om * c3)
        inv = _inverse_power_of_two(max(max(abs(t4r), abs(t4i)), max(abs(n4r), abs(n4i))))
        if keep == KEEP_STATES:  # the first three results are kept as they are, unscaled
            acc = min(min(acc, thr * thr + thi * thi), min(t2r * t2r + t2i * t2i, min(t3r * t3r + t3i * t3i,
                                                                                       t4r * t4r + t4i * t4i)))
            _keep_state(ratio, k - off, i, ar, ai, br, bi, 1.0)
            _keep_state(ratio, k - 1 - off, i, thr, thi, nbr, nbi, 1.0)
            _keep_state(ratio, k - 2 - off, i, t2r, t2i, n2r, n2i, 1.0)
            _keep_state(ratio, k - 3 - off, i, t3r, t3i, n3r, n3i, inv)
        elif keep == KEEP_SCALES:
            st[_LOG2 * _W + i] += _log2_of(inv)
        st[_A_RE * _W + i] = t4r * inv
        st[_A_IM * _W + i] = t4i * inv
        st[_B_RE * _W + i] = n4r * inv
        st[_B_IM * _W + i] = n4i * inv
        st[_ACC * _W + i] = acc


@nb.njit(inline="always")
def _affine_run_ahead(k, chain, zcol, ycol):
    """Positions k … k − 3 are affine steps of one run, a group for :func:`_chain_affine_group`."""
    if k < 4:
        return False
    for j in range(4):
        if not chain[k - j] or zcol[k - j] >= 0 or ycol[k - j - 1] >= 0:
            return False
    return True


@nb.njit(inline="always")
def _tabulated_run_ahead(k, chain, zcol, ycol):
    """Positions k … k − 3 are steps of one run with a tabulated z and an affine y (Womersley cells), a group
    for :func:`_chain_affine_group` with ``tabulated``."""
    if k < 4:
        return False
    for j in range(4):
        if not chain[k - j] or zcol[k - j] < 0 or ycol[k - j - 1] >= 0:
            return False
    return True


@nb.njit(inline="always")
def _chain_affine(st, ratio, k, off, r, lk, c, keep):
    """As :func:`_chain_lanes` for an affine branch and shunt: z = r + jω lk, y = jω c, formed in the loop from
    row ``_OMEGA`` (one step of :func:`_chain_affine_group`).  The rescale and what is kept are written out here
    and in :func:`_chain_lanes` alike: as one shared inlined helper they left both lane loops unvectorised (the
    compiled runs had 44 packed multiplications instead of 148)."""
    for i in range(_W):
        om = st[_OMEGA * _W + i]
        br = st[_B_RE * _W + i]
        bi = st[_B_IM * _W + i]
        ar = st[_A_RE * _W + i]
        ai = st[_A_IM * _W + i]
        thr, thi, nbr, nbi = _affine_step(ar, ai, br, bi, r, om * lk, om * c)
        inv = _inverse_power_of_two(max(max(abs(thr), abs(thi)), max(abs(nbr), abs(nbi))))
        st[_A_RE * _W + i] = thr * inv
        st[_A_IM * _W + i] = thi * inv
        st[_B_RE * _W + i] = nbr * inv
        st[_B_IM * _W + i] = nbi * inv
        if keep == KEEP_STATES:
            st[_ACC * _W + i] = min(st[_ACC * _W + i], thr * thr + thi * thi)
            _keep_state(ratio, k - off, i, ar, ai, br, bi, inv)
        elif keep == KEEP_SCALES:
            st[_LOG2 * _W + i] += _log2_of(inv)


def _make_chain_run(keep, inline=False):
    """The run function for ``keep`` (a constant to numba, so each has straight loops)."""

    @(nb.njit(inline="always") if inline else nb.njit(**_KERNEL))
    def run(k, stop, st, ratio, off, fi, R, L, zcol, xz, C, ycol, xy, chain):
        # no array views in the loop: each would cost reference counting (calls) at every step
        while k > stop and chain[k]:
            zc = zcol[k]
            yc = ycol[k - 1]
            if _affine_run_ahead(k, chain, zcol, ycol):
                _chain_affine_group(st, ratio, k, off, R, L, C, keep, False)
                k -= 3
            elif _tabulated_run_ahead(k, chain, zcol, ycol):
                for j in range(4):  # rows _Z_RE, _Z_IM, then _Z1_RE … _Z3_IM
                    row = _Z_RE if j == 0 else _Z1_RE + 2 * (j - 1)
                    col = zcol[k - j]
                    for i in range(_W):
                        z = xz[fi[i], col]
                        st[row * _W + i] = z.real
                        st[(row + 1) * _W + i] = z.imag
                _chain_affine_group(st, ratio, k, off, R, L, C, keep, True)
                k -= 3
            elif zc < 0 and yc < 0:
                _chain_affine(st, ratio, k, off, R[k], L[k], C[k - 1], keep)
            else:  # the tabulated corrections (or 0) into rows _Z_RE … _Y_IM, then the step
                if zc >= 0:
                    for i in range(_W):
                        z = xz[fi[i], zc]
                        st[_Z_RE * _W + i] = z.real
                        st[_Z_IM * _W + i] = z.imag
                else:
                    for i in range(_W):
                        st[_Z_RE * _W + i] = 0.0
                        st[_Z_IM * _W + i] = 0.0
                if yc >= 0:
                    for i in range(_W):
                        y = xy[fi[i], yc]
                        st[_Y_RE * _W + i] = y.real
                        st[_Y_IM * _W + i] = y.imag
                else:
                    for i in range(_W):
                        st[_Y_RE * _W + i] = 0.0
                        st[_Y_IM * _W + i] = 0.0
                _chain_lanes(st, ratio, k, off, R[k], L[k], C[k - 1], keep)
            k -= 1
        return k

    return run


_chain_run_input = _make_chain_run(KEEP_NOTHING, inline=True)
_chain_run_scales = _make_chain_run(KEEP_SCALES)
_chain_run_states = _make_chain_run(KEEP_STATES)

SEGMENT = 32  # positions of a run between two marks (_chain_run_marked): their states, 32 × 640 B, fit in L1


@nb.njit(**_KERNEL)
def _chain_run_marked(k, st, mark_state, mark_first, mark_end, mark_log2, m, fi, R, L, zcol, xz, C, ycol, xy,
                      chain):
    """A run of a chain swept with nothing kept per position, in segments of :data:`SEGMENT` positions or a few
    more: before each, its state (a, b) goes to ``mark_state[m]`` and its first position to ``mark_first[m]``;
    after it, the position where it stopped goes to ``mark_end[m]`` and the sum of log2 of its rescales to
    ``mark_log2[m]``.  From a mark, :func:`_back_full` sweeps the segment again and gets the same numbers: where
    a step starts and whether four go together depend only on the position and the plan.  Returns (k, the next
    free mark)."""
    while k > 0 and chain[k]:
        for j in range(4):
            for i in range(_W):
                mark_state[m, j, i] = st[j * _W + i]
        for i in range(_W):
            st[_LOG2 * _W + i] = 0.0
        mark_first[m] = k
        k = _chain_run_scales(k, k - SEGMENT, st, st, 0, fi, R, L, zcol, xz, C, ycol, xy, chain)
        mark_end[m] = k
        for i in range(_W):
            mark_log2[m, i] = st[_LOG2 * _W + i]
        m += 1
    return k, m


# Rows of the back substitution's carried state ``bs``: the parent's pressure, ω and the branch's z (one array,
# for the same reason as ``st``)
_P_RE, _P_IM, _BOMEGA, _BZ_RE, _BZ_IM, _Q_RE, _Q_IM, _LAM_RE, _LAM_IM = range(9)
BACK_ROWS = 9


@nb.njit(inline="always")
def _back_lanes(bs, ratio, row, tile_p, tile_q, t, sg):
    """One step of the back substitution, from the parent's pressure P_p (rows ``_P_RE``, ``_P_IM``, replaced by
    P_k), the branch's z (rows ``_BZ_RE``, ``_BZ_IM``) and w = b / a' (row ``row`` of ``ratio``):
    τ = a/a' − 1 = −z w, P_k = P_p + P_p τ and Q_k = P_p w (also left, unsigned, in rows ``_Q_RE``, ``_Q_IM``),
    into column ``t`` of the tiles (Q times ``sg``).

    Only w is kept from the forward sweep and τ is formed here again: that halves the scratch the sweep writes
    and this pass reads (N = 1e5, F = 100: 80 → 57 ms).  τ does not depend on P, so the chain from one P to the
    next is still one complex product and a sum.

    P_k as an increment of P_p rather than the product P_p (a/a'): along a fine uniform chain a/a' is the same
    number at every cell, so its rounding would repeat coherently and grow like N ε; τ ~ ωh/c is small, so its
    rounding is negligible and what is left, the rounding of the sum, varies with P and grows like √N ε."""
    for i in range(_W):
        zr = bs[_BZ_RE, i]
        zi = bs[_BZ_IM, i]
        wr = ratio[row, i]
        wi = ratio[row, _W + i]
        tr = -_fma(zr, wr, -(zi * wi))  # τ = −z w, off the chain of P
        ti = -_fma(zr, wi, zi * wr)
        pr = bs[_P_RE, i]
        pi = bs[_P_IM, i]
        nr = pr + _fma(pr, tr, -(pi * ti))
        ni = pi + _fma(pr, ti, pi * tr)
        qr = _fma(pr, wr, -(pi * wi))
        qi = _fma(pr, wi, pi * wr)
        bs[_P_RE, i] = nr
        bs[_P_IM, i] = ni
        bs[_Q_RE, i] = qr
        bs[_Q_IM, i] = qi
        tile_p[t, i] = complex(nr, ni)
        tile_q[t, i] = complex(sg * qr, sg * qi)


@nb.njit(inline="always")
def _back_step(bs, ratio, row, k, fi, R, L, zcol, xz, tile_p, tile_q, t, sg):
    """:func:`_back_lanes` for position k (its w in row ``row`` of ``ratio``), its z = R + jω L (plus the
    tabulated part) formed first in rows ``_BZ_RE``, ``_BZ_IM``.  Always through those rows: choosing between two
    inlined lane loops by ``zcol[k]`` made numba count references to the arrays at every step (1.5–2× slower)."""
    col = zcol[k]
    r = R[k]
    lk = L[k]
    for i in range(_W):
        bs[_BZ_RE, i] = r
        bs[_BZ_IM, i] = bs[_BOMEGA, i] * lk
    if col >= 0:
        for i in range(_W):
            z = xz[fi[i], col]
            bs[_BZ_RE, i] += z.real
            bs[_BZ_IM, i] += z.imag
    _back_lanes(bs, ratio, row, tile_p, tile_q, t, sg)


@nb.njit(inline="always")
def _back_start(bs, ratio, om):
    """The carried state at the source: P_0 (row 0 of ``ratio`` once the source is solved) and ω."""
    for i in range(_W):
        bs[_P_RE, i] = ratio[0, i]
        bs[_P_IM, i] = ratio[0, _W + i]
        bs[_BOMEGA, i] = om[i]


@nb.njit(inline="always")
def _carry_from(bs, ratio, p):
    """Start from the pressure kept in row p (a junction's, see ``stash``)."""
    for i in range(_W):
        bs[_P_RE, i] = ratio[p, i]
        bs[_P_IM, i] = ratio[p, _W + i]


@nb.njit(inline="always")
def _keep_pressure(bs, ratio, k):
    for i in range(_W):
        ratio[k, i] = bs[_P_RE, i]
        ratio[k, _W + i] = bs[_P_IM, i]


STREAM_BYTES = 64 * 2**20  # outputs (P and Q) above this are written with non-temporal stores
TILE = 32  # nodes per tile of the outputs in _back_full: 2 × 16 lanes × 32 × 16 B = 16 KiB, inside L1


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


@nb.njit(inline="always")
def _flush_tile(tile_p, tile_q, count, node0, branch0, out_p, out_q, f0, fb, stream):
    """Write ``count`` consecutive nodes (from ``node0``) and branches (from ``branch0``) of the tile to the
    outputs, one contiguous run per frequency row; with ``stream``, by non-temporal stores."""
    for i in range(fb):
        if stream:
            for t in range(count):
                v = tile_p[t, i]
                _stream_store(out_p, f0 + i, node0 + t, v.real, v.imag)
            for t in range(count):
                v = tile_q[t, i]
                _stream_store(out_q, f0 + i, branch0 + t, v.real, v.imag)
        else:  # unsigned indices: see _keep_state
            row = np.uint64(f0 + i)
            lane = np.uint64(i)
            first_node = np.uint64(node0)
            first_branch = np.uint64(branch0)
            for t in range(count):
                column = np.uint64(t)
                out_p[row, first_node + column] = tile_p[column, lane]
                out_q[row, first_branch + column] = tile_q[column, lane]


@nb.njit(**_KERNEL)
def _lambda_at_exit(bs, state, row, lam0, at_source):
    """λ = P / a of the position a run is left by (its state in ``state[row]``), into rows ``_LAM_RE``,
    ``_LAM_IM``: at the source the value the source's solve left in ``lam0``; elsewhere from the P and Q that
    :func:`_back_lanes` left in ``bs``, as the least-squares λ (P ā + Q b̄) / (|a|² + |b|²) of P = λ a, Q = λ b,
    which does not fail where a is small (a subtree of large admittance): the state is normalised, so the
    denominator is at least 1."""
    if at_source:
        for i in range(_W):
            bs[_LAM_RE, i] = lam0[i]
            bs[_LAM_IM, i] = lam0[_W + i]
        return
    for i in range(_W):
        ar = state[row, i]
        ai = state[row, _W + i]
        br = state[row, 2 * _W + i]
        bi = state[row, 3 * _W + i]
        pr = bs[_P_RE, i]
        pi = bs[_P_IM, i]
        qr = bs[_Q_RE, i]
        qi = bs[_Q_IM, i]
        d = (ar * ar + ai * ai) + (br * br + bi * bi)
        bs[_LAM_RE, i] = ((pr * ar + pi * ai) + (qr * br + qi * bi)) / d
        bs[_LAM_IM, i] = ((pi * ar - pr * ai) + (qi * br - qr * bi)) / d


@nb.njit(inline="always")
def _back_state_lanes(bs, states, row, tile_p, tile_q, t, sg):
    """One step of the back substitution inside a run, from the state (a, b) the forward sweep started the
    step of this position from and the factor s it rescaled the result by (row ``row`` of the flat ``states``, see
    :func:`_keep_state`): λ ← λ s, P = λ a, Q = λ b, into column ``t`` of the tiles (Q times ``sg``).

    Why: the parent's own a = 1, so the parent's state after the step is (a', b_p) = (P_p, Q_p) / λ of this
    position, λ = P / a, and it is kept as (a', b_p) s; so λ of the parent is λ / s.  Along a run P and Q are
    then λ times the states of the forward sweep, with no division per step (w = b / a' had cost one), and s is
    a power of two, so carrying λ adds no rounding."""
    base = np.uint64(row) * np.uint64(STATES_WIDTH)  # unsigned indices: see _keep_state
    column = np.uint64(t)
    for i in range(_W):
        lane = np.uint64(i)
        s = states[base + np.uint64(4 * _W) + lane]
        lr = bs[_LAM_RE, i] * s
        li = bs[_LAM_IM, i] * s
        ar = states[base + lane]
        ai = states[base + np.uint64(_W) + lane]
        br = states[base + np.uint64(2 * _W) + lane]
        bi = states[base + np.uint64(3 * _W) + lane]
        pr = _fma(lr, ar, -(li * ai))
        pi = _fma(lr, ai, li * ar)
        bs[_LAM_RE, i] = lr
        bs[_LAM_IM, i] = li
        bs[_P_RE, i] = pr
        bs[_P_IM, i] = pi
        tile_p[column, lane] = complex(pr, pi)
        tile_q[column, lane] = complex(sg * _fma(lr, br, -(li * bi)), sg * _fma(lr, bi, li * br))


# _lambda_at_exit and _sweep_segment are called once per segment or run: as inlined helpers their array arguments
# cost 15 atomic reference counts a run (gdb), most of the time of a tree of short vessels; compiled apart
# without reference counting they cost a call.  (The back substitutions themselves keep numba's reference
# counting: their scratch allocated inside lets LLVM vectorise the step loops better; passed in, a long run
# took 5–15 % longer.)
@nb.njit(**_KERNEL)
def _sweep_segment(st, sbuf, mark_state, m, first, top, acc, fi, R, L, zcol, xz, C, ycol, xy, chain):
    """Sweep the segment of mark m again, from its first position ``first`` down to ``top``, with the arithmetic
    of the forward sweep, keeping its states in the rows of ``sbuf`` from ``top`` on; the smallest |a'|² goes
    into ``acc``."""
    for j in range(4):
        for i in range(_W):
            st[j * _W + i] = mark_state[m, j, i]
    for i in range(_W):
        st[_ACC * _W + i] = acc[i]
    _chain_run_states(first, first - SEGMENT, st, sbuf, top, fi, R, L, zcol, xz, C, ycol, xy, chain)
    for i in range(_W):
        acc[i] = st[_ACC * _W + i]


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _back_full(ratio, state, srow, lam0, ppos, stash, order, branch, sign, om, fi, R, L, C, zcol, xz, ycol, xy,
               chain, marks, sbuf, acc, out_p, out_q, f0, fb, stream, span):
    """The back substitution when every node goes to the outputs: the pressure of the previous position is
    carried along (in a chain it is the parent's), and a row gets its P back only where ``stash`` says another
    child further on needs it.  P_k goes to ``out_p[:, order[k]]`` and, times ``sign[k]``, Q_k to
    ``out_q[:, branch[k]]``.

    Outside the runs this uses the w that the forward sweep kept in ``ratio``.  Inside them nothing per position
    was kept: the sweep left the state at the start of each segment of about :data:`SEGMENT` positions
    (``marks``, see :func:`_chain_run_marked`).  Segments are met here in the reverse of the order in which the
    sweep left them; each is swept again from its mark, with the same arithmetic as the first time, keeping its
    states in ``sbuf`` (a few KiB, so it stays in L1), and P and Q are λ times those states
    (:func:`_back_state_lanes`, λ from :func:`_lambda_at_exit` at the top of each run).  That costs a second
    sweep of the runs and no scratch traffic or division per position: at N = 1e5, F = 10 the sweep had written
    26 MB of w, this pass read them back, and the division for w had taken as long as the sweep.  The smallest
    |a'|² of the runs goes into ``acc``.

    The outputs are frequency-first, (frequencies, nodes), while a step here makes one node for all the lanes:
    written directly, every step would touch LANES rows far apart (at 1e5 nodes each row is 1.6 MB), which ran at
    about 1e8 values/s.  Nodes are therefore gathered in a small tile while their node and branch numbers run on
    consecutively (as they do along a vessel) and written to each frequency row as one contiguous run.

    ``span`` = (first position, end position, first mark, λ there or an empty array) substitutes back only those
    positions (:func:`_split_back`); (1, n, n_marks − 1, empty) is the whole tree."""
    mark_state, mark_first, mark_end, _, n_marks = marks
    k, n, m, lam_start = span
    bs = np.empty((BACK_ROWS, _W))
    st = np.empty(STATE_ROWS * _W)
    tile_p = np.empty((TILE, _W), dtype=np.complex128)
    tile_q = np.empty((TILE, _W), dtype=np.complex128)
    for i in range(_W):
        st[_OMEGA * _W + i] = om[i]
    count = 0
    node0 = 0
    branch0 = 0
    _back_start(bs, ratio, om)
    chained = lam_start.size > 0  # the previous positions were a segment of the same run: λ goes on from there
    if chained:
        for i in range(_W):
            bs[_LAM_RE, i] = lam_start[i]
            bs[_LAM_IM, i] = lam_start[_W + i]
    elif k > 1:  # a span below a junction (_split_back): from the pressure kept at the first position's parent
        _carry_from(bs, ratio, ppos[k])
    while k < n:
        if m >= 0 and k == mark_end[m] + 1:  # the top of a segment, positions k … last of a run
            last = mark_first[m]
            _sweep_segment(st, sbuf, mark_state, m, last, k, acc, fi, R, L, zcol, xz, C, ycol, xy, chain)
            m -= 1
            if not chained:  # the run's first segment: λ = P / a at the position it leaves the run by
                _lambda_at_exit(bs, state, srow[k - 1], lam0, k == 1)
            for j in range(k, last + 1):
                node = order[j]
                b = branch[j]
                if count > 0 and (count == TILE or node != node0 + count or b != branch0 + count):
                    _flush_tile(tile_p, tile_q, count, node0, branch0, out_p, out_q, f0, fb, stream)
                    count = 0
                if count == 0:
                    node0 = node
                    branch0 = b
                _back_state_lanes(bs, sbuf, j - k, tile_p, tile_q, count, sign[j])
                count += 1
                if stash[j]:
                    _keep_pressure(bs, ratio, j)
            chained = True
        else:
            p = ppos[k]
            if p != k - 1:
                _carry_from(bs, ratio, p)
            node = order[k]
            b = branch[k]
            if count > 0 and (count == TILE or node != node0 + count or b != branch0 + count):
                _flush_tile(tile_p, tile_q, count, node0, branch0, out_p, out_q, f0, fb, stream)
                count = 0
            if count == 0:
                node0 = node
                branch0 = b
            _back_step(bs, ratio, k, k, fi, R, L, zcol, xz, tile_p, tile_q, count, sign[k])
            count += 1
            if stash[k]:
                _keep_pressure(bs, ratio, k)
            last = k
            chained = False
        k = last + 1
    if count > 0:
        _flush_tile(tile_p, tile_q, count, node0, branch0, out_p, out_q, f0, fb, stream)
    if stream:
        _store_fence()


@nb.njit(inline="always")
def _gather_sites(bs, tile_q, k, p_sel, p_col, q_sel, q_col, q_sign, cursor, out_p, out_q, f0, fb):
    """The sites at position k, whose P is in ``bs`` and Q in ``tile_q[0]``: ``p_sel`` and ``q_sel`` are sorted,
    ``cursor`` holds the next of each."""
    j = cursor[0]
    while j < p_sel.size and p_sel[j] == k:
        c = p_col[j]
        for i in range(fb):
            out_p[f0 + i, c] = complex(bs[_P_RE, i], bs[_P_IM, i])
        j += 1
    cursor[0] = j
    j = cursor[1]
    while j < q_sel.size and q_sel[j] == k:
        c = q_col[j]
        sg = q_sign[j]
        for i in range(fb):
            out_q[f0 + i, c] = sg * tile_q[0, i]
        j += 1
    cursor[1] = j


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _back_sites(ratio, state, srow, lam0, ppos, stash, om, fi, R, L, C, zcol, xz, ycol, xy, chain, marks, sbuf,
                acc, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, f0, fb):
    """The back substitution for chosen sites: as :func:`_back_full`, through every position (the smallest
    |a'|² of every run is needed to flag the ω = 0 degeneracies as the numpy path does), but the pressures at the
    positions ``p_sel`` (sorted) go to columns ``p_col`` of ``out_p`` and the flows into the positions
    ``q_sel`` (sorted), times ``q_sign``, to columns ``q_col`` of ``out_q``; nothing per node is written."""
    mark_state, mark_first, mark_end, _, n_marks = marks
    bs = np.empty((BACK_ROWS, _W))
    st = np.empty(STATE_ROWS * _W)
    tile_p = np.empty((1, _W), dtype=np.complex128)  # one step's outputs: Q read from here
    tile_q = np.empty((1, _W), dtype=np.complex128)
    cursor = np.zeros(2, dtype=np.int64)
    for i in range(_W):
        st[_OMEGA * _W + i] = om[i]
    _back_start(bs, ratio, om)
    _gather_sites(bs, tile_q, 0, p_sel, p_col, q_sel, q_col, q_sign, cursor, out_p, out_q, f0, fb)
    chained = False
    m = n_marks - 1
    k = 1
    n = ppos.size
    while k < n:
        if m >= 0 and k == mark_end[m] + 1:
            last = mark_first[m]
            _sweep_segment(st, sbuf, mark_state, m, last, k, acc, fi, R, L, zcol, xz, C, ycol, xy, chain)
            m -= 1
            if not chained:
                _lambda_at_exit(bs, state, srow[k - 1], lam0, k == 1)
            for j in range(k, last + 1):
                _back_state_lanes(bs, sbuf, j - k, tile_p, tile_q, 0, 1.0)
                if stash[j]:
                    _keep_pressure(bs, ratio, j)
                _gather_sites(bs, tile_q, j, p_sel, p_col, q_sel, q_col, q_sign, cursor, out_p, out_q, f0, fb)
            chained = True
        else:
            p = ppos[k]
            if p != k - 1:
                _carry_from(bs, ratio, p)
            _back_step(bs, ratio, k, k, fi, R, L, zcol, xz, tile_p, tile_q, 0, 1.0)
            if stash[k]:
                _keep_pressure(bs, ratio, k)
            _gather_sites(bs, tile_q, k, p_sel, p_col, q_sel, q_col, q_sign, cursor, out_p, out_q, f0, fb)
            last = k
            chained = False
        k = last + 1


@nb.njit(inline="always")
def _lanes(f0, omega, fi, om):
    """The frequency index ``fi`` and ω ``om`` of each lane of the block from f0 (past the end, the last frequency
    again)."""
    nf = omega.size
    for i in range(_W):
        fi[i] = min(f0 + i, nf - 1)
        om[i] = omega[fi[i]]


@nb.njit(inline="always")
def _eliminate(k, keep, R, L, ppos, srow, zcol, xz, ratio, state, acc, fi, om, ew):
    """Position k (outside a run, its state in its row) added into its parent's row; with ``keep`` also w and
    |a'|² (see :func:`_sweep`)."""
    sk = srow[k]
    p = ppos[k]
    sp = srow[p]
    r = R[k]
    lk = L[k]
    for i in range(_W):
        ew[_EZ * _W + i] = r
        ew[(_EZ + 1) * _W + i] = om[i] * lk
    col = zcol[k]
    if col >= 0:
        for i in range(_W):
            z = xz[fi[i], col]
            ew[_EZ * _W + i] += z.real
            ew[(_EZ + 1) * _W + i] += z.imag
    # The subtree of row sk seen through its branch (z in ew), added into its parent's row sp:
    # a' = a + z b, then (a_p, b_p) <- (a_p a', b_p a' + a_p b), rescaled by a power of two (exact); with
    # ``keep`` also w = b / a' (Q_k = P_p w and P_k = P_p + P_p τ, τ = −z w, see _back_lanes) and |a'|²
    # (0 only for a short to an open end, ω = 0).  Both states are copied into ``ew`` first and the parent's
    # new state back from it, so that the lane loop reads and writes one array at offsets LLVM can tell apart
    # and becomes SIMD code: rows sk and sp of ``state`` it cannot, and read and written there directly the
    # loop was preceded by a run-time overlap check of some 150 instructions (with the copies, 55-artery tree,
    # 1086 nodes, input impedance on one thread: 15.5 → 14.9 ns per node and block).  The rows are indexed
    # unsigned (see _keep_state), else the copies ran one scalar at a time and the vector loads after them
    # waited on store forwarding.  As sixteen scalar calls per lane a position had taken about 180 ns; the
    # arithmetic is the same, so the results are bit for bit those of that form.
    usk = np.uint64(sk)
    usp = np.uint64(sp)
    for j in range(4 * _W):
        ew[_EC * _W + j] = state[usk, j]
    for j in range(4 * _W):
        ew[_EP * _W + j] = state[usp, j]
    for i in range(_W):
        zr = ew[_EZ * _W + i]
        zi = ew[(_EZ + 1) * _W + i]
        ar = ew[_EC * _W + i]
        ai = ew[(_EC + 1) * _W + i]
        br = ew[(_EC + 2) * _W + i]
        bi = ew[(_EC + 3) * _W + i]
        thr = ar + (zr * br - zi * bi)
        thi = ai + (zr * bi + zi * br)
        apr = ew[_EP * _W + i]
        api = ew[(_EP + 1) * _W + i]
        bpr = ew[(_EP + 2) * _W + i]
        bpi = ew[(_EP + 3) * _W + i]
        nar = apr * thr - api * thi
        nai = apr * thi + api * thr
        nbr = (bpr * thr - bpi * thi) + (apr * br - api * bi)
        nbi = (bpr * thi + bpi * thr) + (apr * bi + api * br)
        inv = _inverse_power_of_two(max(max(abs(nar), abs(nai)), max(abs(nbr), abs(nbi))))
        ew[_EN * _W + i] = nar * inv
        ew[(_EN + 1) * _W + i] = nai * inv
        ew[(_EN + 2) * _W + i] = nbr * inv
        ew[(_EN + 3) * _W + i] = nbi * inv
        ew[_ET * _W + i] = thr
        ew[(_ET + 1) * _W + i] = thi
    for j in range(4 * _W):
        state[usp, j] = ew[_EN * _W + j]
    if keep:  # a loop of its own: a branch inside the one above had kept it from being vectorised
        uk = np.uint64(k)
        for i in range(_W):
            thr = ew[_ET * _W + i]
            thi = ew[(_ET + 1) * _W + i]
            br = ew[(_EC + 2) * _W + i]
            bi = ew[(_EC + 3) * _W + i]
            d = thr * thr + thi * thi
            inv_d = 1.0 / d
            ratio[uk, i] = (br * thr + bi * thi) * inv_d
            ratio[uk, _W + i] = (bi * thr - br * thi) * inv_d
            acc[i] = min(acc[i], d)


@nb.njit(**_KERNEL)
def _init_rows(state, rows_at, is_open, C, ycol, xy, fi, om):
    """The state rows of a block before its forward sweep (``rows_at[s]``: the position of row s)."""
    # Every state row starts as its node's own state: a = 1, b = its shunt admittance (jω C plus a tabulated
    # part), an open end a = 0, b = 1; leaves keep it, parents add their children into it.  Written here once,
    # in place: as an inlined helper called at each leaf and each parent, its six array arguments cost twelve
    # atomic reference counts a call (found with perf and gdb), about 150 ns, most of the time of a position
    # outside a run (with the other changes of that commit, a tree of 55 vessels at 184 nodes, F = 1000, one
    # thread: input only 0.98 → 0.65 ms, every node 3.90 → 2.42 ms).
    for s in range(rows_at.size):
        node = rows_at[s]
        if is_open[node]:
            for i in range(_W):
                state[s, i] = 0.0
                state[s, _W + i] = 0.0
                state[s, 2 * _W + i] = 1.0
                state[s, 3 * _W + i] = 0.0
            continue
        c = C[node]
        for i in range(_W):
            state[s, i] = 1.0
            state[s, _W + i] = 0.0
            state[s, 2 * _W + i] = 0.0
            state[s, 3 * _W + i] = om[i] * c
        col = ycol[node]
        if col >= 0:
            for i in range(_W):
                y = xy[fi[i], col]
                state[s, 2 * _W + i] += y.real
                state[s, 3 * _W + i] += y.imag


@nb.njit(**_KERNEL)
def _sweep(k, stop, skip, deferred, keep, R, L, C, ppos, srow, zcol, xz, ycol, xy, chain, ratio, state, mark_state,
           mark_first, mark_end, mark_log2, n_marks, acc, fi, om, ew, st):
    """The forward sweep of positions k, k − 1, … stop + 1, each added into its parent's row, except those whose
    parent is ``skip`` (≥ 0: left for a later call, with the positions of ``deferred``, which are added first,
    in their order).  A run never ends below ``stop``: stop is 0 or a position before a non-chain one.  Returns
    the number of marks.  With skip = −1 and no deferred positions, one call from n − 1 to 0 is the whole sweep;
    :func:`_split_forward` splits it over two threads and gets the same bits."""
    for d in range(deferred.size):
        _eliminate(deferred[d], keep, R, L, ppos, srow, zcol, xz, ratio, state, acc, fi, om, ew)
    for i in range(_W):
        st[_OMEGA * _W + i] = om[i]
    while k > stop:
        sk = srow[k]  # every position reached here (not inside a run) has a state row
        if chain[k]:  # a run of single children: k, k − 1, ... carried in st, no parent rows
            for j in range(4):
                for i in range(_W):
                    st[j * _W + i] = state[sk, j * _W + i]
            for i in range(_W):
                st[_ACC * _W + i] = acc[i]
            if keep:  # the states come again from marks in the back substitution
                k, n_marks = _chain_run_marked(k, st, mark_state, mark_first, mark_end, mark_log2, n_marks, fi, R, L,
                                               zcol, xz, C, ycol, xy, chain)
            else:
                k = _chain_run_input(k, 0, st, ratio, 0, fi, R, L, zcol, xz, C, ycol, xy, chain)
            for i in range(_W):
                acc[i] = st[_ACC * _W + i]
            sk = srow[k]
            for j in range(4):
                for i in range(_W):
                    state[sk, j * _W + i] = st[j * _W + i]
            if k <= stop:
                break
        if ppos[k] == skip:
            k -= 1
            continue
        _eliminate(k, keep, R, L, ppos, srow, zcol, xz, ratio, state, acc, fi, om, ew)
        k -= 1
    return n_marks


@nb.njit(**_KERNEL)
def _source(f0, omega, srow, root_mode, root_a, root_b, full, order, out_p, out_zin, status, ratio, state, lam0, acc):
    """The source node of the block f0 … f0 + LANES − 1 once every other position is swept into it: the input
    impedance, the source's pressure (row 0 of ``ratio``) and λ (``lam0``)."""
    nf = omega.size
    fb = min(_W, nf - f0)
    s0 = srow[0]
    # --- the source node: the network's admittance there is b / a
    for i in range(fb):
        f = f0 + i
        ar = state[s0, i]
        ai = state[s0, _W + i]
        br = state[s0, 2 * _W + i]
        bi = state[s0, 3 * _W + i]
        if not acc[i] > 0.0 or not (ar != 0.0 or ai != 0.0 or br != 0.0 or bi != 0.0):
            status[f] = 1  # a zero or NaN on the way (ω = 0 degeneracies): the numpy path redoes f
        if not (np.isfinite(ar) and np.isfinite(ai) and np.isfinite(br) and np.isfinite(bi)):
            status[f] = 1
        d = br * br + bi * bi
        if d == 0.0:
            out_zin[f] = complex(np.inf, 0.0)
        else:
            out_zin[f] = complex((ar * br + ai * bi) / d, (ai * br - ar * bi) / d)
        if root_mode == 1:  # an imposed pressure root_a[f]
            if ar == 0.0 and ai == 0.0:
                status[f] = 1
            pr = root_a[f].real
            pi = root_a[f].imag
        else:  # a flow J = root_a[f] injected behind the source admittance Ys = root_b[f]: P = J a / (b + Ys a)
            ys = root_b[f]
            dr = br + (ys.real * ar - ys.imag * ai)
            di = bi + (ys.real * ai + ys.imag * ar)
            d = dr * dr + di * di
            if d == 0.0:
                status[f] = 1
                d = 1.0
            jr = root_a[f].real
            ji = root_a[f].imag
            nr = jr * ar - ji * ai
            ni = jr * ai + ji * ar
            pr = (nr * dr + ni * di) / d
            pi = (ni * dr - nr * di) / d
        ratio[0, i] = pr
        ratio[0, _W + i] = pi
        # λ = P / a of the source, for the runs that start there (_lambda_at_exit); J / (b + Ys a) needs no a ≠ 0
        if root_mode == 1:
            d = ar * ar + ai * ai
            if d == 0.0:
                d = 1.0
            lam0[i] = (pr * ar + pi * ai) / d
            lam0[_W + i] = (pi * ar - pr * ai) / d
        else:
            lam0[i] = (jr * dr + ji * di) / d
            lam0[_W + i] = (ji * dr - jr * di) / d
        if full:
            out_p[f, order[0]] = complex(pr, pi)
    for i in range(fb, _W):  # the lanes past the end repeat the last frequency: any finite value will do
        ratio[0, i] = 0.0
        ratio[0, _W + i] = 0.0
        lam0[i] = 0.0
        lam0[_W + i] = 0.0


@nb.njit(**_KERNEL)
def _forward(f0, omega, R, L, C, ppos, srow, zcol, xz, ycol, xy, is_open, chain, root_mode, root_a, root_b, full,
             keep, order, out_p, out_zin, status, ratio, state, rows_at, mark_state, mark_first, mark_end,
             mark_log2, lam0, acc, fi, om, ew, st):
    """The forward sweep and the source of the block of frequencies f0 … f0 + LANES − 1: the input impedance,
    the source's pressure (row 0 of ``ratio``) and λ (``lam0``); with ``keep`` also what the back substitution
    needs.  Returns the number of marks.

    ``state[srow[k]]`` holds the (a, b) of the positions that need a row of their own (the source, leaves,
    positions outside a run and their parents: :func:`lineanalog.frequency.compiled_tree.state_rows`); inside a run of a
    chain the state is carried in ``st``.  ``ratio[k]`` receives w = b / a' of the positions outside the runs, for the
    back substitution; runs leave marks (``mark_*``, :func:`_chain_run_marked`).  ``rows_at[s]`` is the
    position of state row s (``srow[rows_at[s]] == s``).  ``acc`` receives the smallest |a'|² met outside the
    runs.  ``fi``, ``om`` are the block's lanes (:func:`_lanes`); ``ew`` and ``st`` scratch.

    Compiled without numba's reference counting (``_nrt=False``), as are the run functions it calls; its scratch
    comes from :func:`_group` (or :func:`_split_back`).  With it, an inlined helper that takes arrays and a call
    counted references to each array argument with atomic operations (found with perf and gdb): 12 for each
    node's initialisation and 14 for each run, most of the time of a tree of 55 short vessels (184 nodes).
    """
    for i in range(_W):
        acc[i] = np.inf
    _init_rows(state, rows_at, is_open, C, ycol, xy, fi, om)
    n_marks = _sweep(ppos.size - 1, 0, -1, rows_at[:0], keep, R, L, C, ppos, srow, zcol, xz, ycol, xy, chain, ratio,
                     state, mark_state, mark_first, mark_end, mark_log2, 0, acc, fi, om, ew, st)
    _source(f0, omega, srow, root_mode, root_a, root_b, full, order, out_p, out_zin, status, ratio, state, lam0, acc)
    return n_marks


@nb.njit(cache=True)
def _workspace():
    """The small scratch of the forward sweep of one block (:func:`_block`): its lanes (fi, om), the elimination's
    ``ew``, the run state ``st``, λ at the source and the smallest |a'|²."""
    return (np.empty(_W, dtype=np.int64), np.empty(_W), np.empty(ELIMINATE_ROWS * _W), np.empty(STATE_ROWS * _W),
            np.empty(2 * _W), np.empty(_W))


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _block(f0, omega, R, L, C, ppos, srow, zcol, xz, ycol, xy, is_open, chain, stash, root_mode, root_a, root_b,
           full, stream, order, branch, sign, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, out_zin, status,
           ratio, state, rows_at, mark_state, mark_first, mark_end, mark_log2, sbuf, work):
    """One block of frequencies f0 … f0 + LANES − 1 (the last one repeated past the end): forward sweep and
    source (:func:`_forward`), back substitution (:func:`_back_full` or :func:`_back_sites`), outputs.
    ``work``: the scratch of :func:`_workspace`."""
    fi, om, ew, st, lam0, acc = work
    fb = min(_W, omega.size - f0)
    # the back substitution (and what the forward sweep keeps for it) only when a site other than the source is
    # asked for: the source's own pressure is in row 0 once the source is solved
    keep = full or q_sel.size > 0
    for j in range(p_sel.size):
        keep = keep or p_sel[j] != 0
    _lanes(f0, omega, fi, om)
    n_marks = _forward(f0, omega, R, L, C, ppos, srow, zcol, xz, ycol, xy, is_open, chain, root_mode, root_a,
                       root_b, full, keep, order, out_p, out_zin, status, ratio, state, rows_at, mark_state,
                       mark_first, mark_end, mark_log2, lam0, acc, fi, om, ew, st)
    if not keep:  # only the source's pressure, if anything, is asked for
        for j in range(p_sel.size):
            for i in range(fb):
                out_p[f0 + i, p_col[j]] = complex(ratio[0, i], ratio[0, _W + i])
        return
    # --- back substitution from the source outwards
    marks = (mark_state, mark_first, mark_end, mark_log2, n_marks)
    if full:
        _back_full(ratio, state, srow, lam0, ppos, stash, order, branch, sign, om, fi, R, L, C, zcol, xz, ycol, xy,
                   chain, marks, sbuf, acc, out_p, out_q, f0, fb, stream, (1, ppos.size, n_marks - 1, lam0[:0]))
    else:
        _back_sites(ratio, state, srow, lam0, ppos, stash, om, fi, R, L, C, zcol, xz, ycol, xy, chain, marks, sbuf,
                    acc, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, f0, fb)
    for i in range(fb):
        if not acc[i] > 0.0:  # a short to an open end inside a run (ω = 0), met in the second sweep
            status[f0 + i] = 1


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


@nb.njit(cache=True, nogil=True)
def _group(g, omega, R, L, C, ppos, srow, zcol, xz, ycol, xy, is_open, chain, stash, root_mode, root_a,
           root_b, full, stream, order, branch, sign, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, out_zin,
           status, ratio, state, rows_at, mark_state, mark_first, mark_end, mark_log2, sbuf, counter):
    """The blocks that thread group ``g`` takes from ``counter`` (:func:`_take_block`), with one scratch for all.

    Taken one at a time rather than as a fixed share: a worker starts 20–50 µs after the calling thread (its
    wake-up), and either vCPU of these machines can lose tens of µs to the host at any time; a fixed half had
    left the first thread waiting for the other (55-artery LC tree, 1086 nodes, F = 1000, input only: the
    worker ending 54 µs after it).  Each block's numbers are the same whichever thread solves it."""
    n_blocks = -(-omega.size // _W)
    work = _workspace()
    while True:
        blk = _take_block(counter)
        if blk >= n_blocks:
            break
        _block(blk * _W, omega, R, L, C, ppos, srow, zcol, xz, ycol, xy, is_open, chain, stash, root_mode, root_a,
               root_b, full, stream, order, branch, sign, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, out_zin,
               status, ratio[g], state[g], rows_at, mark_state[g], mark_first[g], mark_end[g],
               mark_log2[g], sbuf[g], work)


def block_layout(nf: int, threads: int) -> int:
    """Thread groups for ``nf`` frequencies: no more than there are blocks of :data:`LANES`."""
    return max(1, min(threads, -(-nf // _W)))


_SLP_LOCK = threading.Lock()
_slp_users = [0, None]  # kernels running under _call, and the setting found before the first of them


def _call(kernel, *args):
    """Run a kernel with LLVM's SLP vectoriser on (numba leaves it off by default) should it compile now; a
    kernel loaded from the on-disk cache is unaffected.  The setting is global, and kernels run on several
    threads at once: it is switched on by the first of them and restored by the last (a plain save and restore
    per call had left it on after about half of the two-thread solves, found in review)."""
    with _SLP_LOCK:
        if _slp_users[0] == 0:
            _slp_users[1] = config.SLP_VECTORIZE
            config.SLP_VECTORIZE = 1
        _slp_users[0] += 1
    try:
        return kernel(*args)
    finally:
        with _SLP_LOCK:
            _slp_users[0] -= 1
            if _slp_users[0] == 0:
                config.SLP_VECTORIZE = _slp_users[1]


def _first_block_workspace(omega):
    """A :func:`_workspace` whose lanes are those of the block from frequency 0, for the splits started from
    Python (as _lanes(0, …), an inlined kernel, would set them: called from here it compiled uncached)."""
    work = _workspace()
    work[0][:] = np.minimum(np.arange(_W), omega.size - 1)
    work[1][:] = omega[work[0]]
    return work


def _on_two_threads(first, second):
    """``first()`` on this thread and ``second()`` on a worker, or on this thread too, after ``first``, when no
    worker has started it by then; the two must be free to run at the same time or one after the other.

    A worker can take milliseconds to wake on these machines: with both halves of a split handed to the pool, one
    worker had run them one after the other (ladder of 1e5 cells, F = 10, every node: 8.4 ms, against 6.7–7.0).
    Whatever happens, the call returns only once nothing runs any more."""
    claim = threading.Lock()

    def claimed():
        if claim.acquire(blocking=False):
            second()

    future = thread_pool().submit(claimed)
    try:
        first()
        claimed()
    finally:  # keep the worker from starting it now (after an error), and wait for it should it have started
        claim.acquire(blocking=False)
        future.result()


SPLIT_POSITIONS = 20_000  # one block of frequencies over more positions than this: its back substitution on two threads
# the forward sweep of one block (input only) goes to two threads where that saves this many affine positions
# (TreePlan.forward_split) of one thread's sweep, some 200 µs: going to two threads and back costs about 150–200
# µs on these VMs (the worker's wake-up, the join, and this thread's Python run again with caches the sweep has
# emptied).  55-artery LC tree, F = 10, one thread against two (medians of 21, alternating, five rounds): 1e5
# cells (47,000 positions saved) 0.82–0.90 → 0.70–0.73 ms; 7e4 (33,000) 0.61–0.64 → 0.56–0.58; 5e4 (23,500)
# 0.47–0.50 → 0.45–0.55; 3e4 (14,000) 0.30–0.35 → 0.35–0.44
FORWARD_SPLIT_WORK = 30_000


def _split_back(plan, args, status):
    """One block of frequencies, every node asked for: the forward sweep on one thread, then the back
    substitution on two, split at a mark of the first run (the run that leaves the source).

    Along that run λ = P / a is λ at the source times the rescales of the forward sweep, which are powers of two
    whose log2 the marks keep (``mark_log2``): so λ at any of its marks is known once the forward sweep is done,
    and the positions from there on need nothing from the positions before.  ``np.ldexp`` applies them exactly,
    so the solution is bit for bit that of one thread while λ stays a normal number (where it is subnormal, P is
    below 1e-300 of the largest value and may differ in its last bits: found in review at 3 kHz on a 10 m
    Womersley line).  The first thread takes the run up to
    the split, the second the rest of the tree; the split is near the middle of the positions or at the end of
    the first run, whichever comes first (a ladder: two halves; three equal vessels: a third and two thirds).

    Without a mark of the first run past 1/8 of the positions (a tree whose root vessel is short, as the
    ascending aorta of the 55-artery tree), the split is at a junction J of the path from the source instead
    (:attr:`lineanalog.frequency.compiled_tree.TreePlan.junction_split`): the path is substituted first, on this thread,
    then J's first subtrees and the rest of the tree on two (55-artery LC tree at 1e5 cells, F = 10, every node: 6.5 →
    5.2 ms).  Without either, the block runs on one thread as usual."""
    (omega, R, L, C, ppos, srow, zcol, xz, ycol, xy, is_open, chain, stash, root_mode, root_a, root_b, full,
     stream, order, branch, sign, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, out_zin, status, ratio, state,
     rows_at, mark_state, mark_first, mark_end, mark_log2, sbuf) = args
    n = ppos.size
    fi, om, ew, st, lam0, acc = _first_block_workspace(omega)
    n_marks = _call(_forward, 0, omega, R, L, C, ppos, srow, zcol, xz, ycol, xy, is_open, chain, root_mode, root_a,
                    root_b, True, True, order, out_p, out_zin, status, ratio[0], state[0], rows_at,
                    mark_state[0], mark_first[0], mark_end[0], mark_log2[0], lam0, acc, fi, om, ew, st)
    first_run = plan.first_run
    tops = mark_end[0, :n_marks] + 1
    # marks of the first run: the last ones the forward sweep left, their tops rising from position 1
    candidates = np.flatnonzero((mark_first[0, :n_marks] <= first_run) & (tops > n // 8))
    fb = min(_W, omega.size)
    marks = (mark_state[0], mark_first[0], mark_end[0], mark_log2[0], n_marks)
    whole = (1, n, n_marks - 1, lam0[:0])
    junction = plan.junction_split if candidates.size == 0 else None

    def back(buffer, lane_acc, span):  # the back substitution of the positions of span (see _back_full)
        _call(_back_full, ratio[0], state[0], srow, lam0, ppos, stash, order, branch, sign, om, fi, R, L, C, zcol,
              xz, ycol, xy, chain, marks, buffer, lane_acc, out_p, out_q, 0, fb, stream, span)

    def on_two_threads(first_span, second_span):
        acc_second = acc.copy()
        _on_two_threads(lambda: back(sbuf[0], acc, first_span), lambda: back(sbuf[-1], acc_second, second_span))
        return np.minimum(acc, acc_second)

    if candidates.size == 0 and junction is None:
        back(sbuf[0], acc, whole)
    elif candidates.size == 0:
        # At a junction J of the path from the source: this thread substitutes the path (positions 1 … J, a few
        # vessels), which leaves P at its junctions in their rows; then one thread takes J's first subtrees
        # (J + 1 … c − 1) and the other the rest (c … n − 1), each starting from the pressure kept at its
        # parent.  The two read and write only rows of their own positions, and the path's rows (read by both)
        # are no longer written: run at the same time as the path, a thread had overwritten with P a row whose w
        # the other still had to read (caught by the test of a path through a one-cell vessel).
        c, j = junction
        back(sbuf[0], acc, (1, j + 1, n_marks - 1, lam0[:0]))
        acc = on_two_threads((j + 1, c, int(np.count_nonzero(tops >= j + 1)) - 1, lam0[:0]),
                             (c, n, int(np.count_nonzero(tops >= c)) - 1, lam0[:0]))
    else:
        split = int(candidates[np.argmin(np.abs(tops[candidates] - min(n // 2, first_run)))])
        top = int(tops[split])
        # λ at the position before the split: λ at the source times the rescales of the marks between
        exponent = mark_log2[0, split + 1:n_marks].sum(axis=0)
        lam_start = np.concatenate([np.ldexp(lam0[:_W], exponent.astype(np.int64)),
                                    np.ldexp(lam0[_W:], exponent.astype(np.int64))])
        acc = on_two_threads((1, top, n_marks - 1, lam0[:0]), (top, n, split, lam_start))
    status[:fb][~(acc[:fb] > 0.0)] = 1  # a short to an open end inside a run (ω = 0): the numpy path redoes


def _split_forward(plan, args):
    """One block of frequencies, only the input impedance (and the source's pressure) asked for: the forward
    sweep on two threads, split at a junction (:attr:`lineanalog.frequency.compiled_tree.TreePlan.forward_split`), bit
    for bit that of one thread.  Used where it saves at least :data:`FORWARD_SPLIT_WORK` affine positions of one
    thread's sweep."""
    (omega, R, L, C, ppos, srow, zcol, xz, ycol, xy, is_open, chain, stash, root_mode, root_a, root_b, full,
     stream, order, branch, sign, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, out_zin, status, ratio, state,
     rows_at, mark_state, mark_first, mark_end, mark_log2, sbuf) = args
    c, j, deferred, _ = plan.forward_split
    n = ppos.size
    fi, om, ew, st, lam0, acc = _first_block_workspace(omega)
    _, _, ew_other, st_other, _, acc_other = _workspace()
    acc[:] = np.inf
    acc_other[:] = np.inf
    _call(_init_rows, state[0], rows_at, is_open, C, ycol, xy, fi, om)
    nothing = np.zeros(0, dtype=np.int64)

    def sweep(k, stop, skip, first, lane_acc, scratch, run_state):
        _call(_sweep, k, stop, skip, first, False, R, L, C, ppos, srow, zcol, xz, ycol, xy, chain, ratio[0],
              state[0], mark_state[0], mark_first[0], mark_end[0], mark_log2[0], 0, lane_acc, fi, om, scratch,
              run_state)

    _on_two_threads(lambda: sweep(c - 1, j, j, nothing, acc, ew, st),
                    lambda: sweep(n - 1, c - 1, -1, nothing, acc_other, ew_other, st_other))
    np.minimum(acc, acc_other, out=acc)
    sweep(j, 0, -1, deferred, acc, ew, st)
    _call(_source, 0, omega, srow, root_mode, root_a, root_b, False, order, out_p, out_zin, status, ratio[0],
          state[0], lam0, acc)
    fb = min(_W, omega.size)
    for column in p_col:  # the source's pressure, where asked for (_block's "not keep" case)
        out_p[:fb, column].real = ratio[0, 0, :fb]
        out_p[:fb, column].imag = ratio[0, 0, _W:_W + fb]


def tree_solve(plan, omega, xz, xy, root_mode, root_a, root_b, out_p, out_q, out_zin, *, full, p_sel=None,
               q_sel=None, q_sign=None, threads=2):
    """Run the elimination for all of ``omega``; returns the status array (1 where the numpy path must redo).

    ``plan`` is a :class:`lineanalog.frequency.compiled_tree.TreePlan`.  With ``full`` the pressures of all nodes go to
    ``out_p[f, node]`` and the branch flows to ``out_q[f, branch]``; otherwise the rows at positions ``p_sel`` and
    ``q_sel`` (flows times ``q_sign``) are gathered into the columns of ``out_p`` and ``out_q``, which may have no
    columns: only the input impedance ``out_zin`` is then computed, by the forward sweep alone.  Small problems
    run on one thread (starting the other costs more than it saves).
    """
    nf = omega.size
    n = plan.ppos.size
    groups = block_layout(nf, threads if nf * n >= 50_000 else 1)
    # outputs far larger than the caches go by non-temporal stores (N = 1e4, F = 1000: 52 → 44 ms; smaller ones
    # stay cached for what reads them next, e.g. the flow samples)
    stream = bool(full) and out_p.nbytes + out_q.nbytes > STREAM_BYTES
    ratio, state, mark_state, mark_first, mark_end, mark_log2, sbuf = _scratch(groups, n, plan.n_state,
                                                                               plan.n_runs)
    status = np.zeros(nf, dtype=np.int8)
    # the sites in the order of their positions, which the back substitution meets in increasing order
    p_sel = np.zeros(0, dtype=np.int64) if p_sel is None else np.asarray(p_sel, dtype=np.int64)
    q_sel = np.zeros(0, dtype=np.int64) if q_sel is None else np.asarray(q_sel, dtype=np.int64)
    q_sign = np.zeros(0) if q_sign is None else np.asarray(q_sign, dtype=float)
    p_col = np.argsort(p_sel, kind="stable")
    q_col = np.argsort(q_sel, kind="stable")
    args = (omega, plan.R, plan.L, plan.C, plan.ppos, plan.srow, plan.zcol, xz, plan.ycol, xy, plan.is_open,
            plan.chain, plan.stash, root_mode, root_a, root_b, full, stream, plan.order, plan.branch, plan.sign,
            p_sel[p_col], p_col, q_sel[q_col], q_col, q_sign[q_col], out_p, out_q, out_zin, status, ratio, state,
            plan.state_position, mark_state, mark_first, mark_end, mark_log2, sbuf)
    keep = full or q_sel.size > 0 or bool(np.any(p_sel != 0))  # as in _block: a back substitution is needed
    if full and nf <= _W and threads > 1 and n >= SPLIT_POSITIONS:
        _split_back(plan, args, status)
    elif (not keep and nf <= _W and threads > 1 and plan.forward_split is not None
          and plan.forward_split[3] >= FORWARD_SPLIT_WORK):
        _split_forward(plan, args)
    elif groups == 1:
        _call(_group, 0, *args, np.zeros(1, dtype=np.int64))
    else:  # the kernels release the GIL: one Python thread per group (numba's own thread pool wakes up slowly),
        # the first on this thread (a worker's wake-up and hand-back cost about 40 µs)
        group_args = args + (np.zeros(1, dtype=np.int64),)  # the blocks' counter, shared
        futures = [thread_pool().submit(_call, _group, g, *group_args) for g in range(1, groups)]
        try:
            _call(_group, 0, *group_args)
        finally:  # the workers still write into the outputs: wait for them whatever happened here
            for future in futures:
                future.result()
    return status


_kept = threading.local()  # one kept scratch per calling thread: solves in several threads never share one


def _scratch(groups, n, n_state, n_runs):
    """Scratch for each thread group: ``ratio`` (groups, n, 2 LANES), one row per position, and ``state``
    (groups, n_state, 4 LANES), the marks of :func:`_chain_run_marked` for ``n_runs`` runs and the states of one
    segment (one buffer per group and one for the second thread of :func:`_split_back`), kept for the calling
    thread's next call of the same shape (a fresh large allocation is slow: every
    page faults on first touch).  Only the last shape is kept, and only up to 512 MiB.  Kept per calling thread:
    two solves running at once in different threads (the kernels release the GIL) had shared it and overwritten
    each other's eliminations."""
    key = (groups, n, n_state, n_runs)
    kept = getattr(_kept, "scratch", None)
    if kept is not None and kept[0] == key:
        return kept[1]
    # a run of m positions is cut into at most m // SEGMENT + 1 segments
    marks = n // SEGMENT + n_runs + 1
    # the last is for the second thread of _split_back
    arrays = (np.empty((groups, n, 2 * _W)), np.empty((groups, n_state, 4 * _W)),
              np.empty((groups, marks, 4, _W)), np.empty((groups, marks), dtype=np.int64),
              np.empty((groups, marks), dtype=np.int64), np.empty((groups, marks, _W)),
              np.empty((groups + 1, (SEGMENT + 4) * STATES_WIDTH)))
    _kept.scratch = (key, arrays) if sum(a.nbytes for a in arrays) <= 512 * 2**20 else None
    return arrays


memory.register_release(lambda: setattr(_kept, "scratch", None))


@nb.njit(cache=True, nogil=True, error_model="numpy")  # R1 = R2 = 0 gives inf/NaN for the caller to name
def windkessel_admittance(omega, total, tau1, tau2, r2_squared_c, out, columns):
    """``out[f, columns[k]]`` = (R + ω²τ1τ2 + jωR2²C) / (R² + ω²τ1²) of Windkessel k (R = R1 + R2, τ1 = R1R2C,
    τ2 = R2C, R2²C given), the arithmetic of :func:`lineanalog.frequency.assembly._boundary`'s numpy form, bit for bit.

    Per frequency the real and imaginary parts go to two short contiguous rows first, a loop LLVM turns into
    SIMD code, and then into ``out``: stored straight into the complex columns, the loop had run one value at a
    time (28 Windkessels, F = 1000: 63 → 32 µs, about 1.1 ns a value, bound by the two divisions; numpy's
    temporaries of (frequencies × 28) had taken 16 ns a value)."""
    n = columns.size
    real = np.empty(n)
    imag = np.empty(n)
    for f in range(omega.size):
        w = omega[f]
        w2 = w * w
        for k in range(n):
            denominator = total[k] * total[k] + w2 * (tau1[k] * tau1[k])
            real[k] = (total[k] + w2 * (tau1[k] * tau2[k])) / denominator
            imag[k] = w * r2_squared_c[k] / denominator
        for k in range(n):
            out[f, columns[k]] = complex(real[k], imag[k])


@nb.njit(cache=True, nogil=True)
def _samples(omega, pressure, branch_flow, sample_branch, sample_node, sample_weight, sample_c, sample_col, xs, out):
    for f in range(omega.size):
        w = omega[f]
        for j in range(sample_branch.size):
            q = branch_flow[f, sample_branch[j]]
            node = sample_node[j]
            if node >= 0:
                col = sample_col[j]
                y = complex(0.0, w * sample_c[j])
                if col >= 0:
                    y += xs[f, col]
                q += sample_weight[j] * y * pressure[f, node]
            out[f, j] = q


def flow_samples(omega, pressure, branch_flow, sample_branch, sample_node, sample_weight, sample_c, sample_col,
                 xs, out):
    """Flow at the sample positions: the branch flow plus the boundary's share of the cell's shunt current
    (jω C of the cell, plus a tabulated ``xs[:, sample_col]`` where the cell is not affine)."""
    _samples(omega, pressure, branch_flow, sample_branch, sample_node, sample_weight, sample_c, sample_col, xs, out)
    return out
