"""Blocks of frequencies: one block solved (:func:`_block`), the blocks a thread group takes one at a time
(:func:`_group`), and the scratch they work in.

- a block's lanes and small scratch (:func:`_lanes`, :func:`_workspace`, :func:`_first_block_workspace`);
- :func:`_block`: forward sweep, source and back substitution of LANES frequencies;
- :func:`_group`: blocks taken from a shared atomic counter until none is left;
- :func:`block_layout` (thread groups for a number of frequencies) and :func:`_scratch`, the large scratch of
  each group, kept per calling thread for its next solve of the same shape.
"""

from __future__ import annotations

import threading

import numba as nb
import numpy as np

from lineanalog.frequency import memory
from lineanalog.frequency.kernels.back_substitution import _back_full, _back_sites
from lineanalog.frequency.kernels.chain_runs import SEGMENT, STATE_ROWS, STATES_WIDTH
from lineanalog.frequency.kernels.compilation import _W
from lineanalog.frequency.kernels.forward_sweep import ELIMINATE_ROWS, _forward
from lineanalog.frequency.kernels.intrinsics import _take_block


@nb.njit(inline="always")
def _lanes(f0, omega, fi, om):
    """The frequency index ``fi`` and ω ``om`` of each lane of the block from f0 (past the end, the last frequency
    again)."""
    nf = omega.size
    for i in range(_W):
        fi[i] = min(f0 + i, nf - 1)
        om[i] = omega[fi[i]]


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


def _first_block_workspace(omega):
    """A :func:`_workspace` whose lanes are those of the block from frequency 0, for the splits started from
    Python (as _lanes(0, …), an inlined kernel, would set them: called from here it compiled uncached)."""
    work = _workspace()
    work[0][:] = np.minimum(np.arange(_W), omega.size - 1)
    work[1][:] = omega[work[0]]
    return work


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
