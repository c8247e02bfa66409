"""The input impedance of a Womersley tree with Womersley's viscous corrections formed block by block inside the
compiled call, so that no (frequencies × branches) table of them is made before the solve.

The tree path (:func:`lineanalog.frequency.compiled_tree._plan_tables`) tabulates xz[f, column] = Σ R_k φ(α_k)
for every frequency of a chunk (:func:`lineanalog.physics.bessel_ratio.add_viscous_corrections`), then the
elimination reads it back one block of :data:`LANES` frequencies at a time, a row of 1085 complex values per
frequency on the 55-artery tree at 1000 cells (16 MiB a chunk, written and read again from memory).  Here each
thread group, for each block it takes, writes that block's rows only, into a table of LANES rows that stays in
the cache, by the same compiled routine (:func:`lineanalog.physics.bessel_ratio._viscous_rows`), and sweeps the
block with the same forward sweep (:func:`lineanalog.frequency.kernels.forward_sweep._forward`), its lanes
pointing into the block's rows instead of the chunk's.

Every value is made by the same operations in the same order as on the tabulated path (φ value by value, the
sums Σ R_k φ in the map's order, the sweep unchanged), so the input impedance is bit for bit the same; the
tests compare the two on every bundled Womersley network.  Used for input-only solves of trees whose only
tabulated series parts are Womersley's (:func:`lineanalog.frequency.compiled_tree.fused_kernel`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from lineanalog.compiled import thread_pool
from lineanalog.frequency.kernels.blocks import _scratch, _workspace, block_layout
from lineanalog.frequency.kernels.compilation import _W
from lineanalog.frequency.kernels.forward_sweep import _forward
from lineanalog.frequency.kernels.intrinsics import _take_block
from lineanalog.physics.bessel_ratio import _viscous_rows

__all__ = ["womersley_input_solve"]


@nb.njit(cache=True, nogil=True)
def _group_input_womersley(g, omega, R, L, C, ppos, srow, zcol, ycol, xy, is_open, chain, root_mode, root_a, root_b,
                           order, p_sel, p_col, out_p, out_zin, status, ratio, state, rows_at, mark_state,
                           mark_first, mark_end, mark_log2, viscous, xz_block, xy_block, speed_block, sign_block,
                           counter):
    """The blocks of frequencies thread group ``g`` takes from ``counter``, as the input-only group of
    :mod:`lineanalog.frequency.kernels.blocks` solves them, but for the tables: first the block's rows of the
    Womersley corrections into ``xz_block[g]`` (LANES rows, every row of the map written) and of the node
    corrections into ``xy_block[g]`` (copied), then the forward sweep with lane i reading row min(i, fb − 1),
    fb the frequencies of the block (past the end the last one again, as :func:`blocks._lanes` repeats it).

    ``viscous`` = (radius, blood, indptr, indices, data, coefficients, real, imaginary, speed, sign, assign): the
    arguments of :func:`_viscous_rows` (``speed`` (nf, bloods) and ``sign`` (nf,) of all frequencies, from which
    the block's rows are copied into ``speed_block[g]``, ``sign_block[g]``)."""
    radius, blood, indptr, indices, data, coefficients, real, imaginary, speed, sign, assign = viscous
    nf = omega.size
    n_blocks = -(-nf // _W)
    fi, om, ew, st, lam0, acc = _workspace()
    ratio_g = ratio[g]
    state_g = state[g]
    xz_g = xz_block[g]
    xy_g = xy_block[g]
    speed_g = speed_block[g]
    sign_g = sign_block[g]
    keep = p_sel.size < 0  # False, typed as the groups of blocks.py type theirs (not a literal)
    full = keep
    zero = np.int64(0)
    while True:
        blk = _take_block(counter)
        if blk >= n_blocks:
            break
        f0 = blk * _W
        fb = min(_W, nf - f0)
        for i in range(_W):
            f = f0 + min(i, fb - 1)
            fi[i] = min(i, fb - 1)
            om[i] = omega[f]
            sign_g[i] = sign[f]
            for b in range(speed.shape[1]):
                speed_g[i, b] = speed[f, b]
            for col in range(xy.shape[1]):
                xy_g[i, col] = xy[f, col]
        _viscous_rows(zero, np.int64(fb), speed_g, sign_g, radius, blood, indptr, indices, data, coefficients, real,
                      imaginary, xz_g, assign)
        _forward(f0, omega, R, L, C, ppos, srow, zcol, xz_g, ycol, xy_g, is_open, chain, root_mode, root_a, root_b,
                 full, keep, order, out_p, out_zin, status, ratio_g, state_g, rows_at, mark_state[g], mark_first[g],
                 mark_end[g], mark_log2[g], lam0, acc, fi, om, ew, st)
        for j in range(p_sel.size):
            for i in range(fb):
                out_p[f0 + i, p_col[j]] = complex(ratio_g[0, i], ratio_g[0, _W + i])


def womersley_input_solve(plan, omega, viscous, xy, root_mode, root_a, root_b, out_p, out_zin, p_sel=None,
                          threads=2):
    """The input impedance (and the source's pressure where ``p_sel`` holds position 0) of a tree whose series
    corrections are Womersley's only, their rows formed per block (see the module docstring); returns the
    status array (1 where the numpy path must redo a frequency), as
    :func:`lineanalog.frequency.kernels.tree_solve` does with ``full=False`` and no sites but the source.

    ``viscous`` = (radius, blood, indptr, indices, data, coefficients, real, imaginary, speed, sign): as
    :func:`lineanalog.physics.bessel_ratio.add_viscous_corrections` prepares them
    (:func:`lineanalog.physics.bessel_ratio.viscous_arguments`); each thread group's block tables are made here
    (a few hundred kB)."""
    from lineanalog.frequency.kernels import _call

    nf = omega.size
    n = plan.ppos.size
    groups = block_layout(nf, threads if nf * n >= 50_000 else 1)
    ratio, state, mark_state, mark_first, mark_end, mark_log2, _ = _scratch(groups, n, plan.n_state, plan.n_runs)
    status = np.zeros(nf, dtype=np.int8)
    p_sel = np.zeros(0, dtype=np.int64) if p_sel is None else np.asarray(p_sel, dtype=np.int64)
    if np.any(p_sel != 0):
        raise AssertionError("only the source's pressure comes from the forward sweep")
    p_col = np.argsort(p_sel, kind="stable")
    kz = viscous[2].size - 1  # the rows of the Womersley map: the columns of the branches' corrections
    xz_block = np.empty((groups, _W, kz), dtype=complex)
    xy_block = np.empty((groups, _W, xy.shape[1]), dtype=complex)
    speed_block = np.empty((groups, _W, viscous[8].shape[1]))
    sign_block = np.empty((groups, _W))
    args = (omega, plan.R, plan.L, plan.C, plan.ppos, plan.srow, plan.zcol, plan.ycol, np.ascontiguousarray(xy),
            plan.is_open, plan.chain, root_mode, root_a, root_b, plan.order, p_sel[p_col], p_col, out_p, out_zin,
            status, ratio, state, plan.state_position, mark_state, mark_first, mark_end, mark_log2,
            tuple(viscous) + (True,), xz_block, xy_block, speed_block, sign_block)
    counter = np.zeros(1, dtype=np.int64)
    if groups == 1:
        _call(_group_input_womersley, 0, *args, counter)
    else:
        futures = [thread_pool().submit(_call, _group_input_womersley, g, *args, counter) for g in range(1, groups)]
        try:
            _call(_group_input_womersley, 0, *args, counter)
        finally:  # the workers still write into the outputs: wait for them whatever happened here
            for future in futures:
                future.result()
    return status
