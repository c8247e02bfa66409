"""The forward sweep, from the terminations towards the source, of one block of frequencies (:func:`_forward`).

- the state rows set to each node's own state (:func:`_init_rows`);
- a position outside the runs added into its parent's row, the junction elimination (:func:`_eliminate`, its
  scratch ``ew`` in rows ``_EZ`` … of :data:`ELIMINATE_ROWS`);
- the sweep over the positions, runs handed to :mod:`~lineanalog.frequency.kernels.chain_runs`
  (:func:`_sweep`, also a share of the two-thread split);
- the source: the input impedance, its pressure and λ there (:func:`_source`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from lineanalog.frequency.kernels.chain_runs import _ACC, _LOG2, _OMEGA, _chain_run_marked, _chain_run_scales
from lineanalog.frequency.kernels.compilation import _KERNEL, _W
from lineanalog.frequency.kernels.corrections import _add_z
from lineanalog.frequency.kernels.intrinsics import _inverse_power_of_two

# Rows of ``ew``, the scratch of one elimination outside the runs (in :func:`_forward`): the branch's z and a',
# then the child's state (a, b: four rows), the parent's, and the parent's new state (see _eliminate)
_EZ, _ET, _EC, _EP, _EN = 0, 2, 4, 8, 12
ELIMINATE_ROWS = 16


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
    if col >= 0:  # rows _ET are free until the loop below writes a' there
        _add_z(xz, fi, col, ew, _EZ, _ET)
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
            # 1 + τ = a / a'.  Where |a| < 1e-3 |a'| (a cell far past its cut-off, a near-short to ground: the
            # subtree draws far more than the branch passes on), P_p + P_p τ cancels to rounding of P_p, while
            # the pressure is a / a' of it; the numpy path, which then takes the product, redoes the frequency
            # (acc = 0 asks for that).  An open end (a = 0) is a fixed pressure, not a cancellation.
            ar = ew[_EC * _W + i]
            ai = ew[(_EC + 1) * _W + i]
            a2 = ar * ar + ai * ai
            acc[i] = min(acc[i], d if not (0.0 < a2 < 1e-6 * d) else 0.0)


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
def _eliminate_each(positions, keep, R, L, ppos, srow, zcol, xz, ratio, state, acc, fi, om, ew):
    """:func:`_eliminate` of each position of ``positions`` (outside the runs, their states in their rows), in
    their order: the additions :func:`_split_forward` defers into the junction where the two threads meet.  A
    kernel of its own rather than a loop at the start of :func:`_sweep`, which would inline the elimination a
    second time into the largest function of the forward sweep for a case only that split meets."""
    for d in range(positions.size):
        _eliminate(positions[d], keep, R, L, ppos, srow, zcol, xz, ratio, state, acc, fi, om, ew)


@nb.njit(**_KERNEL)
def _sweep(k, stop, skip, keep, R, L, C, ppos, srow, zcol, xz, ycol, xy, chain, ratio, state, mark_state,
           mark_first, mark_end, mark_log2, n_marks, acc, fi, om, ew, st):
    """The forward sweep of positions k, k − 1, … stop + 1, each added into its parent's row, except those whose
    parent is ``skip`` (≥ 0: left for a later call, after :func:`_eliminate_each` of the deferred ones).  A run
    never ends below ``stop``: stop is 0 or a position before a non-chain one.  Returns the number of marks.
    With skip = −1, one call from n − 1 to 0 is the whole sweep; :func:`_split_forward` splits it over two
    threads and gets the same bits.  Every call passes int64 positions and counts (never literals), so numba
    compiles one specialisation of this, the largest kernel of the forward sweep, for every caller."""
    for i in range(_W):
        st[_OMEGA * _W + i] = om[i]
        st[_LOG2 * _W + i] = 0.0  # summed, unread, by the input-only runs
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
                # the arguments typed as _chain_run_marked passes them (its ``st`` the unused ``ratio``): one
                # specialisation of the run function for both
                k = _chain_run_scales(k, np.int64(0), st, st, np.int64(0), fi, R, L, zcol, xz, C, ycol, xy, chain)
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


def _forward(f0, omega, R, L, C, ppos, srow, zcol, xz, ycol, xy, is_open, chain, root_mode, root_a, root_b, full,
             keep, order, out_p, out_zin, status, ratio, state, rows_at, mark_state, mark_first, mark_end,
             mark_log2, lam0, acc, fi, om, ew, st):
    """The forward sweep and the source of the block of frequencies f0 … f0 + LANES − 1: the input impedance,
    the source's pressure (row 0 of ``ratio``) and λ (``lam0``); with ``keep`` also what the back substitution
    needs.  Returns the number of marks.  Run from Python (:func:`~lineanalog.frequency.kernels._split_back`);
    the kernels that sweep blocks (the thread groups of :mod:`~lineanalog.frequency.kernels.blocks`, the fused
    Womersley group, the batch's blocks) make the same three calls themselves, in the same order.

    ``state[srow[k]]`` holds the (a, b) of the positions that need a row of their own (the source, leaves,
    positions outside a run and their parents: :func:`lineanalog.frequency.compiled_tree.state_rows`); inside a run of a
    chain the state is carried in ``st``.  ``ratio[k]`` receives w = b / a' of the positions outside the runs, for the
    back substitution; runs leave marks (``mark_*``, :func:`_chain_run_marked`).  ``rows_at[s]`` is the
    position of state row s (``srow[rows_at[s]] == s``).  ``acc`` receives the smallest |a'|² met outside the
    runs.  ``fi``, ``om`` are the block's lanes (:func:`_lanes`); ``ew`` and ``st`` scratch.

    Not a kernel of its own: as one (it was, until issue 24), numba compiled it and then linked, optimised and
    generated the machine code of everything it calls once more in its own library, and again in each caller's
    (about 1.7 s of a cold compile for three calls).  Its three kernels are compiled without numba's reference
    counting (``_nrt=False``), as are the run functions they call, their scratch from the caller: an inlined
    helper that takes arrays and a call had counted references to each array argument with atomic operations
    (found with perf and gdb), 12 for each node's initialisation and 14 for each run, most of the time of a tree
    of 55 short vessels (184 nodes).
    """
    acc[:] = np.inf
    _init_rows(state, rows_at, is_open, C, ycol, xy, fi, om)
    # int64, not literal, positions and counts: see _sweep
    n_marks = _sweep(ppos.size - 1, np.int64(0), np.int64(-1), keep, R, L, C, ppos, srow, zcol, xz, ycol, xy, chain,
                     ratio, state, mark_state, mark_first, mark_end, mark_log2, np.int64(0), acc, fi, om, ew, st)
    _source(f0, omega, srow, root_mode, root_a, root_b, full, order, out_p, out_zin, status, ratio, state, lam0, acc)
    return n_marks
