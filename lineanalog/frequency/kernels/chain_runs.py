"""The runs: a run of single children (the cells of a vessel, consecutive positions) swept with its state in one
small flat array ``st`` instead of a parent row per node.

- the rows of ``st`` (``_A_RE`` … ``_Z3_IM``, :data:`STATE_ROWS`) and what a sweep keeps per position
  (:data:`KEEP_SCALES`, :data:`KEEP_STATES`, rows of :data:`STATES_WIDTH`);
- one step over the lanes (:func:`_chain_lanes`, :func:`_chain_affine`) and four affine or tabulated steps
  rescaled once (:func:`_chain_affine_group`);
- the run functions (:func:`_make_chain_run`: ``_chain_run_scales``, ``_chain_run_states``) and the sweep that
  leaves a mark every :data:`SEGMENT` positions (:func:`_chain_run_marked`), from which the back substitution
  sweeps each segment again.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numba.core import types
from numba.extending import overload

from lineanalog.frequency.kernels.compilation import _HELPER, _INTERNAL, _W
from lineanalog.frequency.kernels.corrections import _load_z
from lineanalog.frequency.kernels.intrinsics import _fma, _inverse_power_of_two, _log2_of

# the options of a run function's form (_make_chain_run), as _INTERNAL's but cached with the run function itself
_OPTIONS = {key: value for key, value in _INTERNAL.items() if key != "cache"}

# Rows of the chain state ``st`` (one array, so that the loop vectoriser needs no run-time alias checks between
# the state and what it reads: with ω and z, y in arrays of their own a step took 1.5× as long)
_A_RE, _A_IM, _B_RE, _B_IM, _OMEGA, _Z_RE, _Z_IM, _Y_RE, _Y_IM, _ACC, _LOG2 = range(11)
# the tabulated z corrections of the second to fourth step of a group (_chain_affine_group), the first's in _Z_RE
_Z1_RE, _Z1_IM, _Z2_RE, _Z2_IM, _Z3_RE, _Z3_IM = range(11, 17)
STATE_ROWS = 17


# what a sweep along a run keeps per position (a constant of each run function)
# KEEP_SCALES: nothing per position, but the sum of log2 of the rescales in row _LOG2 (for _split_back; the
# input-only sweep runs through it too and leaves the sum unread: one run function fewer to compile)
KEEP_SCALES, KEEP_STATES = 1, 2
STATES_WIDTH = 5 * _W  # a row of KEEP_STATES: a, b (real and imaginary parts) and the rescale, per lane


@nb.njit(**_HELPER)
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


@nb.njit(**_HELPER)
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


def _make_chain_run(keep, name, inline=False):
    """The run function ``name`` for ``keep`` (a constant to numba, so each has straight loops).  Named before numba
    sees it, as the thread-group kernels are: its cache files and the compile notice then name it (both had been
    ``run``).

    With ``xz`` None (an affine tree: no tabulated series part anywhere and no tabulated shunt part inside a run,
    :attr:`lineanalog.frequency.compiled_tree.TreePlan.affine`) numba compiles a specialisation of its own that
    holds only the affine steps (``affine``; the general form ``general`` otherwise, chosen by an overload on the
    type of ``xz``): the tabulated steps are never typed, and type inference is most of a cold compile (issue 24,
    the first run on a fresh install).  The steps taken are those the general form takes
    at the same positions (with no column, :func:`_tabulated_run_ahead` is false and every single step is
    :func:`_chain_affine`), so the results are the same, bit for bit."""

    def affine(k, stop, st, ratio, off, fi, R, L, zcol, xz, C, ycol, xy, chain):
        # no array views in the loop: each would cost reference counting (calls) at every step
        while k > stop and chain[k]:
            if _affine_run_ahead(k, chain, zcol, ycol):
                _chain_affine_group(st, ratio, k, off, R, L, C, keep, False)
                k -= 3
            else:
                _chain_affine(st, ratio, k, off, R[k], L[k], C[k - 1], keep)
            k -= 1
        return k

    def general(k, stop, st, ratio, off, fi, R, L, zcol, xz, C, ycol, xy, chain):
        while k > stop and chain[k]:
            zc = zcol[k]
            yc = ycol[k - 1]
            if _affine_run_ahead(k, chain, zcol, ycol):
                _chain_affine_group(st, ratio, k, off, R, L, C, keep, False)
                k -= 3
            elif _tabulated_run_ahead(k, chain, zcol, ycol):
                for j in range(4):  # rows _Z_RE, _Z_IM, then _Z1_RE … _Z3_IM
                    _load_z(xz, fi, zcol[k - j], st, _Z_RE if j == 0 else _Z1_RE + 2 * (j - 1))
                _chain_affine_group(st, ratio, k, off, R, L, C, keep, True)
                k -= 3
            elif zc < 0 and yc < 0:
                _chain_affine(st, ratio, k, off, R[k], L[k], C[k - 1], keep)
            else:  # the tabulated corrections (or 0) into rows _Z_RE … _Y_IM, then the step
                if zc >= 0:
                    _load_z(xz, fi, zc, st, _Z_RE)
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


    def steps(k, stop, st, ratio, off, fi, R, L, zcol, xz, C, ycol, xy, chain):
        raise NotImplementedError("compiled only")

    # The form chosen by the type of xz while numba types the run function, so that only that form is typed: a
    # branch on ``xz is None`` inside one body is pruned before typing only where xz is None (the table's form
    # had typed the affine loop too, +2.2 s of a Womersley tree's cold compile), and an inline="always" overload
    # is typed twice (once to find its type, once inlined: the affine tree's gain was gone).  Compiled apart
    # with the run function's own options, and called once a run.
    overload(steps, jit_options=_OPTIONS)(lambda k, stop, st, ratio, off, fi, R, L, zcol, xz, C, ycol, xy, chain:
                                          affine if isinstance(xz, types.NoneType) else general)

    def run(k, stop, st, ratio, off, fi, R, L, zcol, xz, C, ycol, xy, chain):
        return steps(k, stop, st, ratio, off, fi, R, L, zcol, xz, C, ycol, xy, chain)

    run.__name__ = run.__qualname__ = name
    return nb.njit(inline="always")(run) if inline else nb.njit(**_INTERNAL)(run)


# Two run functions, each a kernel of its own called once per run or segment.  The input-only sweep takes
# _chain_run_scales too, rather than a third run function that keeps nothing: that one had cost every solve about
# 3.4 s of a cold compile (_sweep calls either, whichever the solve asks for), and the sum of log2 it adds is one
# addition a lane per rescale, off the chain of the step.  Inlined into _sweep (numba's inline="always"), a run
# function had been typed and lowered there at about twice the cost of compiling it apart.
_chain_run_scales = _make_chain_run(KEEP_SCALES, "_chain_run_scales")
_chain_run_states = _make_chain_run(KEEP_STATES, "_chain_run_states")


SEGMENT = 32  # positions of a run between two marks (_chain_run_marked): their states, 32 × 640 B, fit in L1


@nb.njit(**_INTERNAL)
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
        k = _chain_run_scales(k, k - SEGMENT, st, st, np.int64(0), fi, R, L, zcol, xz, C, ycol, xy, chain)
        mark_end[m] = k
        for i in range(_W):
            mark_log2[m, i] = st[_LOG2 * _W + i]
        m += 1
    return k, m
