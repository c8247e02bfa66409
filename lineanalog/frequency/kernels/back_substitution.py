"""The back substitution, from the source outwards: P and Q at every node (:func:`_back_full`) or at chosen
sites only (:func:`_back_sites`).

- the rows of its carried state ``bs`` (``_P_RE`` … ``_LAM_IM``, :data:`BACK_ROWS`);
- outside the runs, one step from the w = b / a' the forward sweep kept (:func:`_back_step`,
  :func:`_back_lanes`); inside them, each segment swept again from its mark (:func:`_sweep_segment`) and
  P = λ a, Q = λ b taken from its states (:func:`_back_state_lanes`, λ from :func:`_lambda_at_exit`);
- the outputs gathered in tiles of :data:`TILE` nodes and written one contiguous run per frequency row
  (:func:`_flush_tile`), by non-temporal stores when they are large.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from lineanalog.frequency.kernels.chain_runs import _ACC, _OMEGA, SEGMENT, STATE_ROWS, STATES_WIDTH, _chain_run_states
from lineanalog.frequency.kernels.compilation import _HELPER, _INTERNAL, _W
from lineanalog.frequency.kernels.corrections import _add_table_z
from lineanalog.frequency.kernels.intrinsics import _fma, _store_fence, _stream_store

# Rows of the back substitution's carried state ``bs``: the parent's pressure, ω and the branch's z (one array,
# for the same reason as ``st``)
_P_RE, _P_IM, _BOMEGA, _BZ_RE, _BZ_IM, _Q_RE, _Q_IM, _LAM_RE, _LAM_IM = range(9)
BACK_ROWS = 9


@nb.njit(**_HELPER)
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
        _add_table_z(xz, fi, col, bs, _BZ_RE)
    _back_lanes(bs, ratio, row, tile_p, tile_q, t, sg)


@nb.njit(**_HELPER)
def _back_start(bs, ratio, om):
    """The carried state at the source: P_0 (row 0 of ``ratio`` once the source is solved) and ω."""
    for i in range(_W):
        bs[_P_RE, i] = ratio[0, i]
        bs[_P_IM, i] = ratio[0, _W + i]
        bs[_BOMEGA, i] = om[i]


@nb.njit(**_HELPER)
def _carry_from(bs, ratio, p):
    """Start from the pressure kept in row p (a junction's, see ``stash``)."""
    for i in range(_W):
        bs[_P_RE, i] = ratio[p, i]
        bs[_P_IM, i] = ratio[p, _W + i]


@nb.njit(**_HELPER)
def _keep_pressure(bs, ratio, k):
    for i in range(_W):
        ratio[k, i] = bs[_P_RE, i]
        ratio[k, _W + i] = bs[_P_IM, i]


TILE = 32  # nodes per tile of the outputs in _back_full: 2 × 16 lanes × 32 × 16 B = 16 KiB, inside L1


@nb.njit(**_HELPER)
def _flush_tile(tile_p, tile_q, count, node0, branch0, out_p, out_q, f0, fb, stream):
    """Write ``count`` consecutive nodes (from ``node0``) and branches (from ``branch0``) of the tile to the
    outputs, one contiguous run per frequency row; with ``stream``, by non-temporal stores.

    A helper compiled once (LLVM inlines it at each of :func:`_back_full`'s three calls: no call is left in its
    machine code), not an ``inline="always"`` one: so inlined, numba typed and lowered it, both forms of its
    stores, at every call, 1–1.7 s of the first every-node solve's compile (benchmarks/README.md, issue 24).
    The stores are the same, and so are the outputs, bit for bit."""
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


@nb.njit(**_INTERNAL)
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
@nb.njit(**_INTERNAL)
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


@nb.njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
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
    # int64 from the start, not literals: typed while ``count`` is still the literal 0, the calls below had
    # compiled a second, unused specialisation of each helper that takes it (_back_step, _flush_tile …)
    count = np.int64(0)
    node0 = np.int64(0)
    branch0 = np.int64(0)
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
                    count = np.int64(0)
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
                count = np.int64(0)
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


# _back_full as the every-node thread group (blocks._group_full) calls it: inlined there by numba, so that its
# code is optimised and turned into machine code once, in the group's library.  Called as a kernel of its own,
# numba had optimised _back_full (and everything it calls) in its own library, built its CPython wrapper, and then
# linked and optimised it all again, and generated its machine code again, in the group's: about 1 s of the
# ladder's first every-node solve (1e3 cells, 100 f; benchmarks/README.md, issue 24).  The kernel itself is still
# the one Python calls for a block split over two threads (_split_back), compiled only there.  It keeps numba's
# reference counting and has no division, so the group's options do not change a statement of it; the numbers
# are the same, bit for bit.
_back_full_inlined = nb.njit(inline="always")(_back_full.py_func)


@nb.njit(**_HELPER)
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


@nb.njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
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
    # the tile's column: int64, not the literal 0, so that the helpers share _back_full's specialisations
    zero = np.int64(0)
    cursor = np.zeros(2, dtype=np.int64)
    for i in range(_W):
        st[_OMEGA * _W + i] = om[i]
    _back_start(bs, ratio, om)
    _gather_sites(bs, tile_q, zero, p_sel, p_col, q_sel, q_col, q_sign, cursor, out_p, out_q, f0, fb)
    chained = False
    m = n_marks - 1
    k = np.int64(1)  # int64 from the start, not a literal: one specialisation of _sweep_segment for all callers
    n = ppos.size
    while k < n:
        if m >= 0 and k == mark_end[m] + 1:
            last = mark_first[m]
            _sweep_segment(st, sbuf, mark_state, m, last, k, acc, fi, R, L, zcol, xz, C, ycol, xy, chain)
            m -= 1
            if not chained:
                _lambda_at_exit(bs, state, srow[k - 1], lam0, k == 1)
            for j in range(k, last + 1):
                _back_state_lanes(bs, sbuf, j - k, tile_p, tile_q, zero, 1.0)
                if stash[j]:
                    _keep_pressure(bs, ratio, j)
                _gather_sites(bs, tile_q, j, p_sel, p_col, q_sel, q_col, q_sign, cursor, out_p, out_q, f0, fb)
            chained = True
        else:
            p = ppos[k]
            if p != k - 1:
                _carry_from(bs, ratio, p)
            _back_step(bs, ratio, k, k, fi, R, L, zcol, xz, tile_p, tile_q, zero, 1.0)
            if stash[k]:
                _keep_pressure(bs, ratio, k)
            _gather_sites(bs, tile_q, k, p_sel, p_col, q_sel, q_col, q_sign, cursor, out_p, out_q, f0, fb)
            last = k
            chained = False
        k = last + 1
