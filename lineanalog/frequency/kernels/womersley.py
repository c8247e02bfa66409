"""The solves of a Womersley tree (the input impedance, every node, chosen sites) with Womersley's viscous
corrections formed inside the compiled kernels, so that no table of them per frequency and branch is made.

The tree path (:func:`lineanalog.frequency.compiled_tree._plan_tables`) tabulates xz[f, column] = Σ R_k φ(α_k)
for every frequency of a chunk (:func:`lineanalog.physics.bessel_ratio.add_viscous_corrections`), then the
elimination reads it back one block of :data:`LANES` frequencies at a time, each lane from its own row: 1085
complex values per frequency on the 55-artery tree at 1000 cells, written to memory and gathered back.  Here
each thread group, for each block it takes, makes φ of every distinct area at the block's lanes only, (2,
areas × LANES) values that stay in the cache (:func:`_block_factors`: 100 kB for the 55-artery tree's 390 areas), and
sweeps the block with the same forward sweep (:func:`lineanalog.frequency.kernels.forward_sweep._forward`),
handed the tuple (φ, the Womersley map) instead of a table: each position's Σ R_k φ is summed from the block's
φ where the sweep reads the correction, for all lanes at once
(:mod:`lineanalog.frequency.kernels.corrections`).  The cells of a vessel of constant area share one φ (one
area, 16 values in each plane of the block's φ); a tapered vessel has one per cell.

Every value is made by the same operations in the same order as on the tabulated path (φ value by value, the
sums Σ R_k φ in the map's order from 0, the sweep unchanged), so the input impedance, the pressures and flows
and the backward error are bit for bit the same; the tests compare the two on every bundled Womersley network and
on frequencies that take every branch of :func:`_block_factors`.  Used for solves of more than one block of
frequencies of trees whose only tabulated series parts are Womersley's
(:func:`lineanalog.frequency.compiled_tree.fused_kernel`).

With a back substitution (every node, chosen sites: :func:`womersley_tree_solve`) the block's φ stays in place
while the block is substituted back: the segments of the runs are swept again from their marks and each step
outside them forms its z again, both summing from the same φ (:func:`_make_womersley_group`).  Every node asked
for, the backward error of the block's frequencies follows in the same kernel, from a small table of the block's
corrections (:func:`_block_table`), where the tabulated path runs it over the whole chunk after the solve.  The
55-artery tree at 1000 frequencies (bundled cells, one thread, CPU, load 3): the tabulated path's table 20 ms,
elimination 24 ms and backward error 35 ms, 79 in all, against 68 for this kernel.

What is left is φ itself: about 64 floating-point operations a value (the two series of degree 15 in powers of
x, :func:`lineanalog.physics.bessel_ratio._powers_sum`, without fused multiply-adds, which would change its
bits and, on this Zen 3 core, gained 5–25 % of the polynomial alone), about 2.35 ns a value of one thread in one
long vector loop and 4.2–4.3 ns in :func:`_block_factors`, which sums runs of about 60 (load 6–8), at every
distinct area and frequency.  On tapered trees the areas are 36–60 % of the nodes
(55-artery tree 390 of 1086, Matthys's 37 arteries 634 of 1058), so φ alone costs about as much as the whole
lossless sweep (about 1.1–1.3 ns a node and frequency), and at its arithmetic's own rate still 1.3–2.5 times
it: see ``benchmarks/README.md`` (Womersley).  A block whose lanes span a wide band of s_f (most blocks at 81
frequencies, :data:`WIDE_BLOCK`) is formed lane by lane, whose runs are longer there.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from lineanalog.compiled import thread_pool
from lineanalog.frequency.kernels.back_substitution import _back_full_inlined, _back_sites
from lineanalog.frequency.kernels.blocks import (
    EVERY_NODE,
    SITES,
    _flag_short_to_open,
    _lanes,
    _scratch,
    _workspace,
    block_layout,
)
from lineanalog.frequency.kernels.compilation import _KERNEL, _W
from lineanalog.frequency.kernels.forward_sweep import _init_rows, _source, _sweep
from lineanalog.frequency.kernels.intrinsics import _take_block
from lineanalog.frequency.kernels.residual import _backward_error
from lineanalog.physics.bessel_ratio import _band, _chebyshev_piece, _factor_row, _fitted, _piece_values

__all__ = ["womersley_input_solve", "womersley_tree_solve"]


@nb.njit(inline="always")
def _fitted_piece(a):
    """The Chebyshev piece of α (:func:`_chebyshev_piece`), or −1 where φ is not fitted there (NaN too)."""
    return _chebyshev_piece(a)[0] if _fitted(a) else -1


@nb.njit(inline="always")
def _close_run(runs, n_runs, start, stop, piece):
    """Row ``n_runs`` of ``runs`` := (start, stop, piece) where ``piece`` >= 0; returns the count of rows."""
    if piece < 0:
        return n_runs
    runs[n_runs, 0] = start
    runs[n_runs, 1] = stop
    runs[n_runs, 2] = piece
    return n_runs + 1


WIDE_BLOCK = 1.15
"""A block of lanes in order (in every blood) whose last lane's s_f exceeds its first's by more than this factor
in some blood (0 Hz in the first lane included) is formed lane by lane (:func:`_lane_runs`) rather than area by
area (:func:`_area_runs`): its areas' α span several Chebyshev pieces each (from α = 8 on the pieces are 6.7–25 %
of α wide, below it 14–100 %), so that area after area the runs would be a few values long, where along a lane
they are the areas of one piece (about 23 values on the 55-artery tree).  Measured per value of φ, one thread,
the same process (load 7–8): at 81 frequencies (blocks of s_f spanning ×1.1–×2, and 0 Hz) lane by lane 4.3–4.6 ns
against 6.6–8.0 area by area; at 1000 frequencies (most blocks within ×1.05) the thresholds 1.05–1.4 give 3.2–3.3
ns, every ordered block lane by lane 4.6–5.0.  1.15 rather than 1.05: within ×1.05 no area's lanes span three
pieces (the narrowest, 2 wide at α ≈ 30, are 6.7 % of α), and the tests reach every branch of the area-by-area
form."""


@nb.njit(inline="always")
def _lane_runs(speeds, radius, blood, coefficients, real, imaginary, alpha, lane_r, lane_i, runs):
    """The runs of φ of a block lane by lane: lane i's α = r_d s_f of every area in the areas' order into
    ``alpha[i A + d]`` (A areas), and the rows cut into runs of one Chebyshev piece, listed in ``runs`` as
    :func:`_area_runs` lists its own (offsets into ``alpha``, ``lane_r``, ``lane_i``); returns their count.

    The areas are sorted within each blood and s_f >= 0, so a row rises (a product with s >= 0, rounded, keeps the
    order): its values of each piece are one stretch, whose end is found by bisection (about 17 pieces a row on
    the 55-artery tree, against a comparison a value in :func:`_factor_row`).  The order is checked first (one
    comparison reduction, NaN failing it); a row out of order (areas of two bloods, say) goes to
    :func:`_factor_row` whole, and the values outside the fitted range (α <= 1 at 0 Hz, α >= 128) of a row in
    order, a stretch at either end, likewise, into ``lane_r``, ``lane_i`` directly.  Each value by the same
    arithmetic as in :func:`_area_runs`, so the same
    bits."""
    n = radius.size
    n_runs = 0
    for i in range(_W):
        o = i * n
        rising = True
        for d in range(n):
            alpha[o + d] = radius[d] * speeds[blood[d], i]
        for d in range(n - 1):  # NaN compares false
            rising = rising & (alpha[o + d] <= alpha[o + d + 1])
        if not rising:
            _factor_row(alpha[o:o + n], coefficients, real, imaginary, lane_r[o:o + n], lane_i[o:o + n])
            continue
        d = 0
        while d < n:
            if not _fitted(alpha[o + d]):  # a stretch outside the fitted range: value by value
                e = d + 1
                while e < n and not _fitted(alpha[o + e]):
                    e += 1
                _factor_row(alpha[o + d:o + e], coefficients, real, imaginary, lane_r[o + d:o + e],
                            lane_i[o + d:o + e])
                d = e
                continue
            piece = _chebyshev_piece(alpha[o + d])[0]
            low, width = _band(piece)
            high = low + width  # <= the fitted range's end, so every value below it from here on is fitted
            lo = d + 1
            hi = n
            while lo < hi:  # the first value not below ``high`` (or n)
                mid = (lo + hi) // 2
                if alpha[o + mid] < high:
                    lo = mid + 1
                else:
                    hi = mid
            n_runs = _close_run(runs, n_runs, o + d, o + lo, piece)
            d = lo
    return n_runs


@nb.njit(**_KERNEL)
def _block_factors(fi, speed, sign, radius, blood, coefficients, real, imaginary, out_r, out_i, alpha, speeds, flip,
                   ordered, runs, lane_r, lane_i):
    """φ of every distinct area d at the block's lanes (lane i at frequency ``fi[i]``) into ``out_r[d LANES + i]``
    (real part) and ``out_i[d LANES + i]`` (imaginary part), the planes ``phi[0]``, ``phi[1]`` the sweep reads
    (:mod:`lineanalog.frequency.kernels.corrections`), passed apart so that the compiler knows they do not overlap
    (taken here as one array's rows they made the sums' loop about 10 ns a value, against 5).  Each value by the
    arithmetic :func:`_viscous_rows` gives it: α = r_d s_f (the same product); in the Chebyshev range its piece's
    sum (:func:`_piece_values`, each value the same bits whatever its neighbours), else :func:`_factor_row`;
    conjugated for ω < 0 by the same product with −1 (× 1 elsewhere, which changes no bit).  Scratch: ``alpha``
    (areas × LANES, laid out as ``out_r`` or lane after lane), ``speeds`` (bloods, LANES), ``flip`` (LANES),
    ``ordered`` (bloods), ``runs`` (areas × LANES + 1, 3), ``lane_r`` and ``lane_i`` (areas × LANES).

    The values lie area after area in two planes, so that neighbouring areas whose lanes are in one Chebyshev piece
    make one run, summed by one vector loop straight into the planes: the areas are sorted within each blood, and on
    the 55-artery tree's blocks (390 areas, 1000 frequencies) a block is about 100 runs of 60 values, where a loop
    per area had paid its set-up (the coefficients' loads, the loop's remainder) every 16 values and each value had
    been copied into ``phi`` after it.  The runs are listed first and summed at one call site, so the inlined sum is
    compiled once.  On frequencies in order (the lanes' s ascending, checked once per blood and block) an area's α
    rise along the lanes (a product with r > 0, rounded, keeps their order), so an area whose first and last lanes
    lie in the open run's band joins it at once (most areas), and otherwise the lanes of each piece from the first
    lane's to the last's are those below its end and not below the one before (about a seventh of the areas span two
    pieces at 1000 frequencies, more at 81, whose blocks span wider bands of α); unordered lanes in one piece are
    found by one comparison reduction over them.  Any other pattern (a value outside the fitted range, lanes out of
    order in several pieces, NaN) goes through :func:`_factor_row`.  A block in order whose lanes span a wide band
    of s_f (:data:`WIDE_BLOCK`: at 81 frequencies most blocks) is formed lane by lane instead
    (:func:`_lane_runs`), into ``lane_r``, ``lane_i`` (areas × LANES each, lane after lane) and then laid out
    area after area; both forms list their runs for the one summing loop.  Compiled without reference counting:
    the slices and the pieces' coefficient rows are views."""
    flipped = False
    for i in range(_W):
        f = fi[i]
        flip[i] = -1.0 if sign[f] < 0 else 1.0
        flipped = flipped or sign[f] < 0
        for b in range(speed.shape[1]):
            speeds[b, i] = speed[f, b]
    for b in range(speed.shape[1]):
        up = True
        for i in range(_W - 1):  # NaN compares false: not ordered
            up = up & (speeds[b, i] <= speeds[b, i + 1])
        ordered[b] = up
    wide = False
    every = True
    for b in range(speed.shape[1]):
        every = every and ordered[b]
        wide = wide or speeds[b, _W - 1] > WIDE_BLOCK * speeds[b, 0]
    lanewise = every and wide
    if lanewise:
        n_runs = _lane_runs(speeds, radius, blood, coefficients, real, imaginary, alpha, lane_r, lane_i, runs)
        to_r, to_i = lane_r, lane_i
    else:
        n_runs = _area_runs(speeds, radius, blood, coefficients, real, imaginary, out_r, out_i, alpha, ordered, runs)
        to_r, to_i = out_r, out_i
    for k in range(n_runs):  # one call site: the inlined sum compiled once
        _piece_values(alpha, runs[k, 0], runs[k, 1], runs[k, 2], real, imaginary, to_r, to_i)
    if lanewise:  # lane i, area d at lane_r[i A + d] to out_r[d LANES + i]
        n = radius.size
        for d in range(n):
            for i in range(_W):
                out_r[d * _W + i] = lane_r[i * n + d]
                out_i[d * _W + i] = lane_i[i * n + d]
    if flipped:
        for d in range(radius.size):
            o = d * _W
            for i in range(_W):
                out_i[o + i] = flip[i] * out_i[o + i]


@nb.njit(inline="always")
def _area_runs(speeds, radius, blood, coefficients, real, imaginary, out_r, out_i, alpha, ordered, runs):
    """The runs of φ of a block area after area (see :func:`_block_factors`), listed in ``runs`` (start, stop,
    piece: offsets into ``alpha``, ``out_r``, ``out_i``); the values outside them made here by
    :func:`_factor_row`; returns the count of runs."""
    n_runs = 0
    run_piece = -1  # the open run: values run_start … d LANES − 1, all of piece run_piece (none while −1)
    run_start = 0
    run_low = math.inf  # the open run's band [run_low, run_high) (empty while there is none)
    run_high = -math.inf
    for d in range(radius.size):
        r = radius[d]
        b = blood[d]
        o = d * _W
        for i in range(_W):
            alpha[o + i] = r * speeds[b, i]
        a0 = alpha[o]
        if ordered[b] and run_low <= a0 and 1.0 < a0 and alpha[o + _W - 1] < run_high:
            continue  # lanes ordered and all in the open run's band (inside the fitted range): the run goes on
        first = _fitted_piece(a0)
        last = _fitted_piece(alpha[o + _W - 1])
        if first >= 0 and last >= 0 and ordered[b]:  # α_0 <= α_i <= α_last: the lanes of each piece in turn
            lane = 0
            for piece in range(first, last + 1):  # the bands meet: each one's end is the next one's start
                low, width = _band(piece)
                high = low + width
                stop = _W
                if piece < last:
                    stop = 0
                    for i in range(_W):
                        stop += np.int64(alpha[o + i] < high)
                if stop > lane:  # lanes lane … stop − 1 join the open run if it is of their piece, else open one
                    if run_piece != piece:
                        n_runs = _close_run(runs, n_runs, run_start, o + lane, run_piece)
                        run_piece = piece
                        run_start = o + lane
                        run_low, run_high = low, high
                    lane = stop
            continue
        inside = first >= 0 and first == last
        if inside:  # lanes out of order: all in one piece?
            low, width = _band(first)
            high = low + width
            for i in range(_W):
                a = alpha[o + i]
                inside = inside & (low <= a) & (a < high) & _fitted(a)
        if not inside:  # value by value; the open run ends here
            n_runs = _close_run(runs, n_runs, run_start, o, run_piece)
            run_piece = -1
            run_low = math.inf
            run_high = -math.inf
            _factor_row(alpha[o:o + _W], coefficients, real, imaginary, out_r[o:o + _W], out_i[o:o + _W])
            continue
        if run_piece != first:
            n_runs = _close_run(runs, n_runs, run_start, o, run_piece)
            run_piece = first
            run_start = o
            run_low, run_high = low, high
    return _close_run(runs, n_runs, run_start, radius.size * _W, run_piece)


@nb.njit(cache=True, nogil=True, no_cfunc_wrapper=True)
def _group_input_womersley(g, omega, R, L, C, ppos, srow, zcol, ycol, xy, is_open, chain, root_mode, root_a, root_b,
                           order, p_sel, p_col, out_p, out_zin, status, ratio, state, rows_at, mark_state,
                           mark_first, mark_end, mark_log2, viscous, phi_block, counter):
    """The blocks of frequencies thread group ``g`` takes from ``counter``, as the input-only group of
    :mod:`lineanalog.frequency.kernels.blocks` solves them, but for the series corrections: first φ of every
    distinct area at the block's lanes into ``phi_block[g]`` (:func:`_block_factors`), then the forward sweep
    with ``xz`` the tuple (φ, the Womersley map) from which each position's Σ R_k φ is summed where the sweep
    reads it (:mod:`lineanalog.frequency.kernels.corrections`).

    ``viscous`` = (radius, blood, indptr, indices, data, coefficients, real, imaginary, speed, sign): as
    :func:`lineanalog.physics.bessel_ratio.viscous_arguments` makes them (``speed`` (nf, bloods) and ``sign``
    (nf,) of all frequencies); the map's rows are the columns of the branches' corrections."""
    radius, blood, indptr, indices, data, coefficients, real, imaginary, speed, sign = viscous
    nf = omega.size
    n_blocks = -(-nf // _W)
    fi, om, ew, st, lam0, acc = _workspace()
    ratio_g = ratio[g]
    state_g = state[g]
    phi_g = phi_block[g]
    phi_r = phi_g[0]
    phi_i = phi_g[1]
    xz = (phi_g, indptr, indices, data)
    alpha = np.empty(radius.size * _W)
    speeds = np.empty((speed.shape[1], _W))
    flip = np.empty(_W)
    ordered = np.empty(speed.shape[1], dtype=np.bool_)
    runs = np.empty((radius.size * _W + 1, 3), dtype=np.int64)  # a run opens at most once a value
    lane_r = np.empty(radius.size * _W)  # φ lane by lane (_lane_rows)
    lane_i = np.empty(radius.size * _W)
    keep = p_sel.size < 0  # False, typed as the groups of blocks.py type theirs (not a literal)
    full = keep
    while True:
        blk = _take_block(counter)
        if blk >= n_blocks:
            break
        f0 = blk * _W
        fb = min(_W, nf - f0)
        _lanes(f0, omega, fi, om)
        _block_factors(fi, speed, sign, radius, blood, coefficients, real, imaginary, phi_r, phi_i, alpha, speeds,
                       flip, ordered, runs, lane_r, lane_i)
        # the forward sweep and the source (forward_sweep._forward's three calls)
        for i in range(_W):
            acc[i] = np.inf
        _init_rows(state_g, rows_at, is_open, C, ycol, xy, fi, om)
        _sweep(ppos.size - 1, np.int64(0), np.int64(-1), keep, R, L, C, ppos, srow, zcol, xz, ycol, xy, chain, ratio_g,
               state_g, mark_state[g], mark_first[g], mark_end[g], mark_log2[g], np.int64(0), acc, fi, om, ew, st)
        _source(f0, omega, srow, root_mode, root_a, root_b, full, order, out_p, out_zin, status, ratio_g, state_g,
                lam0, acc)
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
    phi_block = np.empty((groups, 2, viscous[0].size * _W))  # φ of each area at a block's lanes, per group
    args = (omega, plan.R, plan.L, plan.C, plan.ppos, plan.srow, plan.zcol, plan.ycol, np.ascontiguousarray(xy),
            plan.is_open, plan.chain, root_mode, root_a, root_b, plan.order, p_sel[p_col], p_col, out_p, out_zin,
            status, ratio, state, plan.state_position, mark_state, mark_first, mark_end, mark_log2, tuple(viscous),
            phi_block)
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


@nb.njit(**_KERNEL)
def _block_table(phi, indptr, indices, data, out):
    """The block's corrections as a table of its own, lane i's row ``out[i]`` (LANES, columns): each column's
    Σ R_k φ summed from the block's φ in the map's order from 0, as
    :func:`lineanalog.physics.bessel_ratio._viscous_rows` sums the chunk's table (the same bits), for the backward
    error of the block's frequencies (:func:`lineanalog.frequency.kernels.residual._backward_error`, its table form).

    Why a table here, where the sweep and the back substitution sum from φ as they go: the backward error takes
    one frequency at a time and every branch in the circuit's order, so summed from φ each branch's terms are
    2–4 cache lines of φ apart for one value, where the table's row is read in sequence.  Summed from φ there, the
    55-artery tree's backward error took 57 ms of CPU time at 1000 frequencies against 40 from the chunk's table
    (load 3, 2026-12-24); this table is a quarter of a MB per thread group, in the cache while it is read."""
    for col in range(indptr.size - 1):
        start = indptr[col]
        stop = indptr[col + 1]
        if stop - start == 2:  # most columns: one pass over the lanes
            w = data[start]
            w2 = data[start + 1]
            d = np.uint64(indices[start]) * np.uint64(_W)
            d2 = np.uint64(indices[start + 1]) * np.uint64(_W)
            for i in range(_W):
                lane = np.uint64(i)
                out[i, col] = complex((0.0 + w * phi[0, d + lane]) + w2 * phi[0, d2 + lane],
                                      (0.0 + w * phi[1, d + lane]) + w2 * phi[1, d2 + lane])
            continue
        for i in range(_W):
            lane = np.uint64(i)
            sr = 0.0
            si = 0.0
            for j in range(start, stop):
                w = data[j]
                d = np.uint64(indices[j]) * np.uint64(_W) + lane
                sr += w * phi[0, d]
                si += w * phi[1, d]
            out[i, col] = complex(sr, si)


def _make_womersley_group(back, name):
    """The kernel ``name`` of a thread group of a Womersley tree's solve with a back substitution (``back``:
    :data:`~lineanalog.frequency.kernels.blocks.EVERY_NODE` or :data:`~lineanalog.frequency.kernels.blocks.SITES`,
    a constant to numba): the group of :func:`lineanalog.frequency.kernels.blocks._make_group` with φ of the
    block's lanes formed first (:func:`_block_factors`) and ``xz`` the tuple (φ, the Womersley map) for the
    forward sweep and the back substitution (whose segments, swept again from their marks, read the corrections
    again: from the same φ, still in ``phi_block[g]``); every node asked for, then the backward error of the
    block's frequencies (:func:`lineanalog.frequency.kernels.residual._backward_error`, which the tabulated path
    runs on the whole chunk after the solve, reading the chunk's table), from the block's own small table of the
    corrections (:func:`_block_table`).  So no table of corrections per chunk is made.  Each value is made by the
    same operations in the same order as on the tabulated path: the same bits.

    ``residual`` = (bf, bt, R, L, zcol, C, ycol, fixed, terms, root) in the circuit's node and branch order
    (:func:`lineanalog.frequency.kernels.residual._node_order`); ``eta``, ``row`` the chunk's backward errors
    (unused at chosen sites)."""

    def group(g, omega, R, L, C, ppos, srow, zcol, ycol, xy, is_open, chain, stash, root_mode, root_a, root_b,
              full, stream, order, branch, sign, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, out_zin, status,
              ratio, state, rows_at, mark_state, mark_first, mark_end, mark_log2, sbuf, viscous, phi_block,
              residual, eta, row, counter):
        """The blocks of frequencies thread group ``g`` takes from ``counter``: φ of the block, then the block as
        :func:`lineanalog.frequency.kernels.blocks._make_group`'s group solves it, with ``xz`` the tuple."""
        radius, blood, indptr, indices, data, coefficients, real, imaginary, speed, f_sign = viscous
        nf = omega.size
        n_blocks = -(-nf // _W)
        fi, om, ew, st, lam0, acc = _workspace()
        ratio_g = ratio[g]
        state_g = state[g]
        marks_g = (mark_state[g], mark_first[g], mark_end[g], mark_log2[g])
        sbuf_g = sbuf[g]
        phi_g = phi_block[g]
        phi_r = phi_g[0]
        phi_i = phi_g[1]
        xz = (phi_g, indptr, indices, data)
        alpha = np.empty(radius.size * _W)
        speeds = np.empty((speed.shape[1], _W))
        flip = np.empty(_W)
        ordered = np.empty(speed.shape[1], dtype=np.bool_)
        runs = np.empty((radius.size * _W + 1, 3), dtype=np.int64)
        lane_r = np.empty(radius.size * _W)
        lane_i = np.empty(radius.size * _W)
        bf, bt, rR, rL, rzcol, rC, rycol, fixed, terms, root = residual
        kcl = np.zeros(rC.size, dtype=np.complex128)  # the backward error's scratch, left as zeros by each call
        kcl_scale = np.zeros(rC.size)
        table = np.empty((_W, indptr.size - 1), dtype=np.complex128)  # the block's corrections, for the error
        keep = p_sel.size >= 0  # True, typed as the groups of blocks.py type theirs (not a literal)
        while True:
            blk = _take_block(counter)
            if blk >= n_blocks:
                break
            f0 = blk * _W
            fb = min(_W, nf - f0)
            _lanes(f0, omega, fi, om)
            _block_factors(fi, speed, f_sign, radius, blood, coefficients, real, imaginary, phi_r, phi_i, alpha,
                           speeds, flip, ordered, runs, lane_r, lane_i)
            for i in range(_W):
                acc[i] = np.inf
            _init_rows(state_g, rows_at, is_open, C, ycol, xy, fi, om)
            n_marks = _sweep(ppos.size - 1, np.int64(0), np.int64(-1), keep, R, L, C, ppos, srow, zcol, xz, ycol, xy,
                             chain, ratio_g, state_g, marks_g[0], marks_g[1], marks_g[2], marks_g[3], np.int64(0),
                             acc, fi, om, ew, st)
            _source(f0, omega, srow, root_mode, root_a, root_b, full, order, out_p, out_zin, status, ratio_g,
                    state_g, lam0, acc)
            if back == EVERY_NODE:
                _back_full_inlined(ratio_g, state_g, srow, lam0, ppos, stash, order, branch, sign, om, fi, R, L, C,
                                   zcol, xz, ycol, xy, chain,
                                   (marks_g[0], marks_g[1], marks_g[2], marks_g[3], n_marks), sbuf_g, acc, out_p,
                                   out_q, f0, fb, stream, (np.int64(1), ppos.size, n_marks - 1, lam0[:0]))
                _flag_short_to_open(acc, status, f0, fb)
                _block_table(phi_g, indptr, indices, data, table)
                end = f0 + fb
                _backward_error(np.int64(0), np.int64(fb), omega[f0:end], bf, bt, rR, rL, rzcol, table, rC, rycol,
                                xy[f0:end], fixed, terms, root, root_mode, root_a[f0:end], root_b[f0:end],
                                out_p[f0:end], out_q[f0:end], eta[f0:end], row[f0:end], kcl, kcl_scale)
            else:
                _back_sites(ratio_g, state_g, srow, lam0, ppos, stash, om, fi, R, L, C, zcol, xz, ycol, xy, chain,
                            (marks_g[0], marks_g[1], marks_g[2], marks_g[3], n_marks), sbuf_g, acc, p_sel, p_col,
                            q_sel, q_col, q_sign, out_p, out_q, f0, fb)
                _flag_short_to_open(acc, status, f0, fb)

    group.__name__ = group.__qualname__ = name
    return nb.njit(cache=True, nogil=True, no_cfunc_wrapper=True)(group)


_group_full_womersley = _make_womersley_group(EVERY_NODE, "_group_full_womersley")
_group_sites_womersley = _make_womersley_group(SITES, "_group_sites_womersley")


def womersley_tree_solve(plan, omega, viscous, xy, root_mode, root_a, root_b, out_p, out_q, out_zin, *, full,
                         residual=None, eta=None, row=None, p_sel=None, q_sel=None, q_sign=None, threads=2):
    """Every node (``full``; with the backward error of each frequency into ``eta``, ``row``, from ``residual``)
    or chosen sites of a tree whose series corrections are Womersley's only, their rows formed per block; as
    :func:`lineanalog.frequency.kernels.tree_solve` with ``xz`` the table of them, bit for bit, and
    :func:`lineanalog.frequency.kernels.residual.backward_error` after it.  Returns the status array.

    ``viscous`` as for :func:`womersley_input_solve`; ``residual`` the backward error's element values in the
    circuit's order (:func:`lineanalog.frequency.kernels.residual._node_order` with the circuit's branch ends:
    (bf, bt, R, L, zcol, C, ycol, fixed, terms, root)).  Whole blocks only: a solve of one block goes by the
    tabulated path, which can split it over two threads (``kernels._split_back``)."""
    from lineanalog.frequency.kernels import _group_setup, _run_groups

    nf = omega.size
    groups, stream, scratch, status, sites = _group_setup(plan, nf, full, out_p, out_q, threads, p_sel, q_sel, q_sign)
    ratio, state, mark_state, mark_first, mark_end, mark_log2, sbuf = scratch
    p_sel, p_col, q_sel, q_col, q_sign = sites
    if not full:  # typed as the every-node group's, unused
        eta, row = np.zeros(0), np.zeros(0, dtype=np.int64)
        residual = (np.zeros(0, dtype=np.int64),) * 2 + (np.zeros(0),) * 2 + (np.zeros(0, dtype=np.int64),) + (
            np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.bool_), np.zeros(0), -1)
    phi_block = np.empty((groups, 2, viscous[0].size * _W))
    args = (omega, plan.R, plan.L, plan.C, plan.ppos, plan.srow, plan.zcol, plan.ycol, np.ascontiguousarray(xy),
            plan.is_open, plan.chain, plan.stash, root_mode, root_a, root_b, full, stream, plan.order, plan.branch,
            plan.sign, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, out_zin, status, ratio,
            state, plan.state_position, mark_state, mark_first, mark_end, mark_log2, sbuf, tuple(viscous), phi_block,
            tuple(residual), eta, row)
    _run_groups(_group_full_womersley if full else _group_sites_womersley, groups, args)
    return status
