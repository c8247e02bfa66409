"""Compiled kernels (numba) for the tree elimination of :mod:`lineanalog.frequency.compiled_tree`.

Importing this package imports numba; :mod:`lineanalog.frequency.solver` imports it only for a compiled solve and
falls back to its numpy path when numba is missing or disabled (``LINEANALOG_NO_NUMBA=1``).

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

The modules, each importing only those before it:

- :mod:`~lineanalog.frequency.kernels.compilation`: the decorator options (``_KERNEL``, noalias), :data:`LANES`,
  and one cache stamp for the whole package, so that an edit of a helper recompiles the kernels that inline it;
- :mod:`~lineanalog.frequency.kernels.intrinsics`: bit casts, the fused multiply-add, the exact power-of-two
  rescale, non-temporal stores and the atomic block counter;
- :mod:`~lineanalog.frequency.kernels.corrections`: where a branch's tabulated correction comes from, a table
  per frequency or (for :mod:`~lineanalog.frequency.kernels.womersley`) Σ R_k φ summed from the block's φ per
  area, chosen by numba from the type of ``xz``;
- :mod:`~lineanalog.frequency.kernels.chain_runs`: the state along a run of single children and the run functions,
  marks every :data:`SEGMENT` positions;
- :mod:`~lineanalog.frequency.kernels.forward_sweep`: the elimination at junctions, the sweep over the positions
  and the source;
- :mod:`~lineanalog.frequency.kernels.back_substitution`: P and Q from the source outwards, at every node or at
  chosen sites, through output tiles;
- :mod:`~lineanalog.frequency.kernels.blocks`: one block of frequencies, a thread group's share of the blocks, and
  their scratch;
- :mod:`~lineanalog.frequency.kernels.windkessel`, :mod:`~lineanalog.frequency.kernels.samples` and
  :mod:`~lineanalog.frequency.kernels.residual`: the Windkessel admittances of the assembly, the flows at the
  sample positions and the backward error of a solve (:mod:`lineanalog.frequency.residual`);
- :mod:`~lineanalog.frequency.kernels.loops`: the loop solver's kernel (:mod:`lineanalog.frequency.loops`), a
  spanning tree's elimination with the chords' Norton terms and their small dense system, per block of lanes;
- this module: :func:`tree_solve`, the Python side that hands the blocks to threads (:func:`_call`,
  :func:`_on_two_threads`) and splits one block over two (:func:`_split_back`, :func:`_split_forward`), with its
  tunables (:data:`STREAM_BYTES`, :data:`SPLIT_POSITIONS`, :data:`FORWARD_SPLIT_WORK`).  It lives here, not in a
  module below, so that setting ``kernels.SPLIT_POSITIONS``, ``kernels._call`` or ``kernels.thread_pool`` (as
  the tests do) reaches the code that reads them.  Every name of the kernels is imported here too: they were one
  module, ``kernels.X`` names them all.

May import :mod:`lineanalog.errors`, :mod:`lineanalog.compiled` and :mod:`lineanalog.frequency.memory`, numpy,
numba and llvmlite; nothing else of lineanalog.  One module beside them is not imported here:
:mod:`~lineanalog.frequency.kernels.womersley`, the solves of Womersley trees (input only, every node, chosen sites)
with the corrections formed per block, which calls :mod:`lineanalog.physics.bessel_ratio`'s compiled rows (loaded by
:func:`lineanalog.frequency.compiled_tree.fused_kernel` when a solve needs it).
"""

from __future__ import annotations

# first: the package's cache stamp goes in place before any kernel below is defined (see compilation)
from lineanalog.frequency.kernels.compilation import (  # noqa: F401  (every kernel's name is re-exported: see above)
    _KERNEL,
    _W,
    LANES,
    PACKAGE_STAMPED,
    _noalias_option,
)

# isort: split

import threading

import numpy as np
from numba.core import config

from lineanalog.compiled import thread_pool
from lineanalog.frequency.kernels.back_substitution import (  # noqa: F401
    _BOMEGA,
    _BZ_IM,
    _BZ_RE,
    _LAM_IM,
    _LAM_RE,
    _P_IM,
    _P_RE,
    _Q_IM,
    _Q_RE,
    BACK_ROWS,
    TILE,
    _back_full,
    _back_lanes,
    _back_sites,
    _back_start,
    _back_state_lanes,
    _back_step,
    _carry_from,
    _flush_tile,
    _gather_sites,
    _keep_pressure,
    _lambda_at_exit,
    _sweep_segment,
)
from lineanalog.frequency.kernels.blocks import (  # noqa: F401
    EVERY_NODE,
    GROUPS,
    INPUT_ONLY,
    SITES,
    _first_block_workspace,
    _group_full,
    _group_input,
    _group_sites,
    _kept,
    _lanes,
    _scratch,
    _workspace,
    block_layout,
)
from lineanalog.frequency.kernels.chain_runs import (  # noqa: F401
    _A_IM,
    _A_RE,
    _ACC,
    _B_IM,
    _B_RE,
    _LOG2,
    _OMEGA,
    _Y_IM,
    _Y_RE,
    _Z1_IM,
    _Z1_RE,
    _Z2_IM,
    _Z2_RE,
    _Z3_IM,
    _Z3_RE,
    _Z_IM,
    _Z_RE,
    KEEP_SCALES,
    KEEP_STATES,
    SEGMENT,
    STATE_ROWS,
    STATES_WIDTH,
    _affine_run_ahead,
    _affine_step,
    _chain_affine,
    _chain_affine_group,
    _chain_lanes,
    _chain_run_marked,
    _chain_run_scales,
    _chain_run_states,
    _keep_state,
    _make_chain_run,
    _tabulated_run_ahead,
)
from lineanalog.frequency.kernels.forward_sweep import (  # noqa: F401
    _EC,
    _EN,
    _EP,
    _ET,
    _EZ,
    ELIMINATE_ROWS,
    _eliminate,
    _eliminate_each,
    _forward,
    _init_rows,
    _source,
    _sweep,
)
from lineanalog.frequency.kernels.intrinsics import (  # noqa: F401
    FUSED,
    _bits,
    _fma,
    _from_bits,
    _inverse_power_of_two,
    _log2_of,
    _store_fence,
    _stream_store,
    _take_block,
    _target_has_fma,
)
from lineanalog.frequency.kernels.loops import loop_solve  # noqa: F401
from lineanalog.frequency.kernels.residual import (  # noqa: F401
    _backward_error,
    backward_error,
)
from lineanalog.frequency.kernels.samples import (  # noqa: F401
    _samples,
    flow_samples,
)
from lineanalog.frequency.kernels.windkessel import (  # noqa: F401
    windkessel_admittance,
)

__all__ = ["LANES", "tree_solve", "flow_samples", "block_layout", "backward_error", "loop_solve"]


STREAM_BYTES = 64 * 2**20  # outputs (P and Q) above this are written with non-temporal stores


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

    def sweep(k, stop, skip, lane_acc, scratch, run_state):
        _call(_sweep, k, stop, skip, False, R, L, C, ppos, srow, zcol, xz, ycol, xy, chain, ratio[0], state[0],
              mark_state[0], mark_first[0], mark_end[0], mark_log2[0], 0, lane_acc, fi, om, scratch, run_state)

    _on_two_threads(lambda: sweep(c - 1, j, j, acc, ew, st), lambda: sweep(n - 1, c - 1, -1, acc_other, ew_other,
                                                                          st_other))
    np.minimum(acc, acc_other, out=acc)
    # the first thread's additions into J, deferred, in its order; then the rest of the sweep from J
    _call(_eliminate_each, np.ascontiguousarray(deferred, dtype=np.int64), False, R, L, ppos, srow, zcol, xz, ratio[0],
          state[0], acc, fi, om, ew)
    sweep(j, 0, -1, acc, ew, st)
    _call(_source, 0, omega, srow, root_mode, root_a, root_b, False, order, out_p, out_zin, status, ratio[0],
          state[0], lam0, acc)
    fb = min(_W, omega.size)
    for column in p_col:  # the source's pressure, where asked for (the input-only group's case)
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
    groups, stream, scratch, status, sites = _group_setup(plan, nf, full, out_p, out_q, threads, p_sel, q_sel, q_sign)
    ratio, state, mark_state, mark_first, mark_end, mark_log2, sbuf = scratch
    p_sel, p_col, q_sel, q_col, q_sign = sites
    args = (omega, plan.R, plan.L, plan.C, plan.ppos, plan.srow, plan.zcol, xz, plan.ycol, xy, plan.is_open,
            plan.chain, plan.stash, root_mode, root_a, root_b, full, stream, plan.order, plan.branch, plan.sign,
            p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, out_zin, status, ratio, state,
            plan.state_position, mark_state, mark_first, mark_end, mark_log2, sbuf)
    keep = full or q_sel.size > 0 or bool(np.any(p_sel != 0))  # a back substitution is needed
    if full and nf <= _W and threads > 1 and n >= SPLIT_POSITIONS:
        _split_back(plan, args, status)
    elif (not keep and nf <= _W and threads > 1 and plan.forward_split is not None
          and plan.forward_split[3] >= FORWARD_SPLIT_WORK):
        _split_forward(plan, args)
    else:
        _run_groups(GROUPS[EVERY_NODE if full else SITES if keep else INPUT_ONLY], groups, args)
    return status


def _group_setup(plan, nf, full, out_p, out_q, threads, p_sel, q_sel, q_sign):
    """What every solve by thread groups sets up before its kernel (:func:`tree_solve` and the fused Womersley
    kernel's :func:`lineanalog.frequency.kernels.womersley.womersley_tree_solve`): the count of thread groups,
    whether the outputs go by non-temporal stores, the groups' scratch (:func:`_scratch`), a zeroed status, and
    the sites in the order of their positions with their columns, (p_sel, p_col, q_sel, q_col, q_sign), which
    the back substitution meets in increasing order.  Small problems run on one thread (starting the other costs
    more than it saves)."""
    n = plan.ppos.size
    groups = block_layout(nf, threads if nf * n >= 50_000 else 1)
    # outputs far larger than the caches go by non-temporal stores (N = 1e4, F = 1000: 52 → 44 ms; smaller ones
    # stay cached for what reads them next, e.g. the flow samples)
    stream = bool(full) and out_p.nbytes + out_q.nbytes > STREAM_BYTES
    scratch = _scratch(groups, n, plan.n_state, plan.n_runs)
    status = np.zeros(nf, dtype=np.int8)
    p_sel = np.zeros(0, dtype=np.int64) if p_sel is None else np.asarray(p_sel, dtype=np.int64)
    q_sel = np.zeros(0, dtype=np.int64) if q_sel is None else np.asarray(q_sel, dtype=np.int64)
    q_sign = np.zeros(0) if q_sign is None else np.asarray(q_sign, dtype=float)
    p_col = np.argsort(p_sel, kind="stable")
    q_col = np.argsort(q_sel, kind="stable")
    return groups, stream, scratch, status, (p_sel[p_col], p_col, q_sel[q_col], q_col, q_sign[q_col])


def _run_groups(group, groups, args):
    """``group`` (a kernel of :data:`GROUPS`) on ``groups`` thread groups, which take the blocks of frequencies
    from one shared counter."""
    if groups == 1:
        _call(group, 0, *args, np.zeros(1, dtype=np.int64))
    else:  # the kernels release the GIL: one Python thread per group (numba's own thread pool wakes up slowly),
        # the first on this thread (a worker's wake-up and hand-back cost about 40 µs)
        group_args = args + (np.zeros(1, dtype=np.int64),)  # the blocks' counter, shared
        futures = [thread_pool().submit(_call, group, g, *group_args) for g in range(1, groups)]
        try:
            _call(group, 0, *group_args)
        finally:  # the workers still write into the outputs: wait for them whatever happened here
            for future in futures:
                future.result()
