"""Blocks of frequencies: the blocks a thread group takes one at a time and solves (:func:`_make_group`), and
the scratch they work in.

- a block's lanes and small scratch (:func:`_lanes`, :func:`_workspace`, :func:`_first_block_workspace`);
- the kernel of a thread group (:func:`_make_group`, one per kind of output: :data:`GROUPS`): blocks taken from
  a shared atomic counter until none is left, each swept forward, its source solved and, where sites other
  than the source are asked for, substituted back;
- :func:`block_layout` (thread groups for a number of frequencies) and :func:`_scratch`, the large scratch of
  each group, kept per calling thread for its next solve of the same shape.
"""

from __future__ import annotations

import threading

import numba as nb
import numpy as np

from lineanalog.frequency import memory
from lineanalog.frequency.kernels.back_substitution import _back_full_inlined, _back_sites
from lineanalog.frequency.kernels.chain_runs import SEGMENT, STATE_ROWS, STATES_WIDTH
from lineanalog.frequency.kernels.compilation import _HELPER, _W
from lineanalog.frequency.kernels.forward_sweep import ELIMINATE_ROWS, _init_rows, _source, _sweep
from lineanalog.frequency.kernels.intrinsics import _take_block


@nb.njit(**_HELPER)
def _lanes(f0, omega, fi, om):
    """The frequency index ``fi`` and ω ``om`` of each lane of the block from f0 (past the end, the last frequency
    again)."""
    nf = omega.size
    for i in range(_W):
        fi[i] = min(f0 + i, nf - 1)
        om[i] = omega[fi[i]]


@nb.njit(cache=True, no_cfunc_wrapper=True)
def _workspace():
    """The small scratch of the forward sweep of one block (:func:`_make_group`): its lanes (fi, om), the elimination's
    ``ew``, the run state ``st``, λ at the source and the smallest |a'|²."""
    return (np.empty(_W, dtype=np.int64), np.empty(_W), np.empty(ELIMINATE_ROWS * _W), np.empty(STATE_ROWS * _W),
            np.empty(2 * _W), np.empty(_W))


# What a group's blocks need after the forward sweep: nothing more (only the input impedance and the source's
# pressure are asked for), the chosen sites (_back_sites) or every node (_back_full)
INPUT_ONLY, SITES, EVERY_NODE = 0, 1, 2


@nb.njit(**_HELPER)
def _flag_short_to_open(acc, status, f0, fb):
    """status 1 where the back substitution met a short to an open end inside a run (ω = 0, its |a'|² in
    ``acc`` is 0): the numpy path redoes those frequencies."""
    for i in range(fb):
        if not acc[i] > 0.0:
            status[f0 + i] = 1


def _make_group(back, name):
    """The kernel ``name`` of a thread group whose blocks end with ``back`` (:data:`INPUT_ONLY`, :data:`SITES`
    or :data:`EVERY_NODE`, a constant to numba).

    One kernel per kind rather than one that chooses at run time: numba types, compiles and optimises every
    function a kernel can call, so one kernel for all three had compiled both back substitutions and their run
    functions for any solve, an input impedance too.  Each block is solved by the same statements as before,
    so the numbers are unchanged, bit for bit.  Named before numba sees it: its cache files and the compile
    notice then name the kind."""

    def group(g, omega, R, L, C, ppos, srow, zcol, xz, ycol, xy, is_open, chain, stash, root_mode, root_a, root_b,
              full, stream, order, branch, sign, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, out_zin, status,
              ratio, state, rows_at, mark_state, mark_first, mark_end, mark_log2, sbuf, counter):
        """The blocks of frequencies f0 … f0 + LANES − 1 (the last one repeated past the end) that thread group
        ``g`` takes from ``counter`` (:func:`_take_block`), with one scratch for all: forward sweep and source
        (the three calls of :func:`~lineanalog.frequency.kernels.forward_sweep._forward`), then the back
        substitution (:func:`_back_full`, inlined here: see ``_back_full_inlined``, or :func:`_back_sites`) where a
        site other than the source is asked for (the source's own pressure is in row 0 once the source is solved).

        Blocks are taken one at a time rather than as a fixed share: a worker starts 20–50 µs after the calling
        thread (its wake-up), and either vCPU of these machines can lose tens of µs to the host at any time; a
        fixed half had left the first thread waiting for the other (55-artery LC tree, 1086 nodes, F = 1000,
        input only: the worker ending 54 µs after it).  Each block's numbers are the same whichever thread
        solves it."""
        n_blocks = -(-omega.size // _W)
        fi, om, ew, st, lam0, acc = _workspace()
        ratio_g = ratio[g]
        state_g = state[g]
        marks_g = (mark_state[g], mark_first[g], mark_end[g], mark_log2[g])
        sbuf_g = sbuf[g]
        keep = back != INPUT_ONLY
        while True:
            blk = _take_block(counter)
            if blk >= n_blocks:
                break
            f0 = blk * _W
            fb = min(_W, omega.size - f0)
            _lanes(f0, omega, fi, om)
            # the forward sweep and the source (forward_sweep._forward's three calls, made here: see there)
            for i in range(_W):
                acc[i] = np.inf
            _init_rows(state_g, rows_at, is_open, C, ycol, xy, fi, om)
            n_marks = _sweep(ppos.size - 1, np.int64(0), np.int64(-1), keep, R, L, C, ppos, srow, zcol, xz, ycol, xy,
                             chain, ratio_g, state_g, marks_g[0], marks_g[1], marks_g[2], marks_g[3], np.int64(0),
                             acc, fi, om, ew, st)
            _source(f0, omega, srow, root_mode, root_a, root_b, full, order, out_p, out_zin, status, ratio_g,
                    state_g, lam0, acc)
            if back == INPUT_ONLY:
                for j in range(p_sel.size):
                    for i in range(fb):
                        out_p[f0 + i, p_col[j]] = complex(ratio_g[0, i], ratio_g[0, _W + i])
            elif back == EVERY_NODE:  # --- back substitution from the source outwards
                _back_full_inlined(ratio_g, state_g, srow, lam0, ppos, stash, order, branch, sign, om, fi, R, L, C,
                                   zcol, xz, ycol, xy, chain, (marks_g[0], marks_g[1], marks_g[2], marks_g[3], n_marks),
                                   sbuf_g, acc, out_p, out_q, f0, fb, stream,
                                   (np.int64(1), ppos.size, n_marks - 1, lam0[:0]))
                _flag_short_to_open(acc, status, f0, fb)
            else:
                _back_sites(ratio_g, state_g, srow, lam0, ppos, stash, om, fi, R, L, C, zcol, xz, ycol, xy, chain,
                            (marks_g[0], marks_g[1], marks_g[2], marks_g[3], n_marks), sbuf_g, acc, p_sel, p_col,
                            q_sel, q_col, q_sign, out_p, out_q, f0, fb)
                _flag_short_to_open(acc, status, f0, fb)

    group.__name__ = group.__qualname__ = name
    return nb.njit(cache=True, nogil=True, no_cfunc_wrapper=True)(group)


_group_input = _make_group(INPUT_ONLY, "_group_input")
_group_sites = _make_group(SITES, "_group_sites")
_group_full = _make_group(EVERY_NODE, "_group_full")
GROUPS = {INPUT_ONLY: _group_input, SITES: _group_sites, EVERY_NODE: _group_full}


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
