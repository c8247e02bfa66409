"""Many variants of one tree in one compiled call: the tree elimination of
:func:`lineanalog.frequency.kernels.tree_solve` with a variant axis before the frequency axis.

Every (variant, block of :data:`LANES` frequencies) pair is one task, block by block (all variants of one block
of frequencies, then the next: a table of corrections shared by the variants, such as the Womersley factors
of a tree whose areas do not vary, is then read from the cache by all but the first).  The thread groups take
tasks from a shared atomic counter and solve each with :func:`_block_paths`: the statements a solve of one network
runs per block for chosen sites (:func:`~lineanalog.frequency.kernels.blocks._group_sites`: the forward sweep, then
the back substitution), with the back substitution along the paths to the sites only.  So a variant's numbers are
those of its own solve, bit for bit, whatever the other variants, the number of variants in the call or the thread
that took it.

Element values may be shared by all variants or given per variant: an array whose first axis has length 1 is
read for every variant (the affine parts R, L, C of a :class:`~lineanalog.frequency.compiled_tree.TreePlan`, the
tables of corrections, the source's arrays).  Only the chosen sites are gathered (``full`` is off).

Taper-corrected exact cells (:data:`lineanalog.circuit.batch.CORRECTED_CELL`): given the cells' Z, Y and α per
frequency (shared, or each variant's own where its areas, lengths or blood differ) and each variant's stiffness
factors, every task first forms its variant's cell values for its
block of frequencies (:func:`_fill_cells`: y = Y / k, α / k, the π's series and end shunts), then its tables in
scratch of its thread group, and solves.  A variant's numbers are still those of its values alone.

Imports numpy, numba, :mod:`lineanalog.compiled` and the kernels below it only.
"""

from __future__ import annotations

import cmath
import math

import numba as nb
import numpy as np

from lineanalog.compiled import thread_pool
from lineanalog.frequency.kernels.back_substitution import (
    BACK_ROWS,
    _back_sites,
    _back_start,
    _back_state_lanes,
    _back_step,
    _carry_from,
    _gather_sites,
    _keep_pressure,
    _lambda_at_exit,
    _sweep_segment,
)
from lineanalog.frequency.kernels.blocks import _flag_short_to_open, _lanes, _scratch, _workspace
from lineanalog.frequency.kernels.chain_runs import _OMEGA, STATE_ROWS
from lineanalog.frequency.kernels.compilation import _W
from lineanalog.frequency.kernels.forward_sweep import _init_rows, _source, _sweep
from lineanalog.frequency.kernels.intrinsics import _take_block

__all__ = ["variants_solve", "cell_pi", "cell_lanes", "cell_sites"]

_SINHC = 1.0 / np.array([math.factorial(2 * n + 1) for n in range(13)], dtype=float)  # sinhc μ = Σ uⁿ/(2n+1)!
_KAPPA = 1.0 / np.array([math.factorial(2 * n + 2) for n in range(13)], dtype=float)  # (cosh μ − 1)/μ² = Σ uⁿ/(2n+2)!
SERIES_LIMIT = 4.0  # |u| = |μ²| below which the series are summed (lineanalog.circuit.batch.SERIES_LIMIT)


@nb.njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def cell_pi(Z, y, alpha):
    """(series, proximal shunt, distal shunt) of one corrected cell (:func:`lineanalog.circuit.batch.corrected_pi`,
    the same formulas: u = α² + Z y; sinhc and κ as series in u up to |u| = 4, else from cosh and sinh)."""
    u = alpha * alpha + Z * y
    if abs(u) <= SERIES_LIMIT:
        s = 0j
        kappa = 0j
        for n in range(12, -1, -1):
            s = s * u + _SINHC[n]
            kappa = kappa * u + _KAPPA[n]
    else:
        mu = cmath.sqrt(u)
        s = cmath.sinh(mu) / mu
        kappa = (cmath.cosh(mu) - 1.0) / u
    base = y * kappa / s
    if alpha == 0:
        return Z * s, base, base
    sz = s * Z
    return Z * s, base + alpha * (alpha * kappa + s) / sz, base + alpha * (alpha * kappa - s) / sz


# the series' terms needed below each |u|: |u|^(m+1)/(2m+3)! ≤ 2^-56 of the first term (1) from m + 1 terms on
_TERMS_LIMIT = np.array([(2.0 ** -56 * math.factorial(2 * m + 3)) ** (1.0 / (m + 1)) for m in range(13)])


@nb.njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _fill_cells(f0, fb, lanes, factor, cell_vessel, zrow_of, yrow_of, xy_v, xz_t, xy_t, tmp, uu):
    """Rows f0 … f0 + fb − 1 of one variant's tables from its corrected cells: xz_t[f, zrow_of[c]] the series of
    cell c, xy_t[f, r] = xy_v[f, r] (the terminations', the first columns; 0 beyond them) + the end shunts of the
    cells at node row r (``yrow_of[0, c]``: the row of c's proximal shunt, ``yrow_of[1, c]`` of its distal), added
    cell by cell in cell order (the same order for every variant, block and thread).

    :func:`cell_pi`'s formulas in real arithmetic over the block's frequencies side by side (``lanes``, from
    :func:`cell_lanes`: (10, cells, LANES) per block, so that the loops vectorise), y = Y/k and α = α₀/k by
    1/k: the series of sinhc and κ in u = α₀²/k² + ZY/k with as many terms as the largest |u| of the block needs
    (:data:`_TERMS_LIMIT`), the frequencies with |u| > :data:`SERIES_LIMIT` then redone by :func:`cell_pi`;
    w = 1/(s Z) once (0 where s Z = 0: an inviscid cell at ω = 0, whose shunts are 0 there)."""
    n_cells = cell_vessel.size
    n_terminal = xy_v.shape[1]
    for i in range(fb):
        for r in range(xy_t.shape[1]):
            xy_t[f0 + i, r] = xy_v[f0 + i, r] if r < n_terminal else 0j
    ur, ui, sr_, si_, kr_, ki_ = uu[0], uu[1], uu[2], uu[3], uu[4], uu[5]
    for c in range(n_cells):
        ik = 1.0 / factor[cell_vessel[c]]
        ik2 = ik * ik
        largest = 0.0
        for i in range(_W):
            ur[i] = lanes[8, c, i] * ik2 + lanes[2, c, i] * ik
            ui[i] = lanes[9, c, i] * ik2 + lanes[3, c, i] * ik
            largest = max(largest, ur[i] * ur[i] + ui[i] * ui[i])
        m = 0
        while m < 12 and _TERMS_LIMIT[m] * _TERMS_LIMIT[m] < largest:
            m += 1
        for i in range(_W):  # Horner in u, the frequencies side by side (the inner loop vectorises)
            sr_[i] = _SINHC[m]
            si_[i] = 0.0
            kr_[i] = _KAPPA[m]
            ki_[i] = 0.0
        for n in range(m - 1, -1, -1):
            cs = _SINHC[n]
            ck = _KAPPA[n]
            for i in range(_W):
                a_r = sr_[i] * ur[i] - si_[i] * ui[i] + cs
                a_i = sr_[i] * ui[i] + si_[i] * ur[i]
                b_r = kr_[i] * ur[i] - ki_[i] * ui[i] + ck
                b_i = kr_[i] * ui[i] + ki_[i] * ur[i]
                sr_[i] = a_r
                si_[i] = a_i
                kr_[i] = b_r
                ki_[i] = b_i
        for i in range(_W):
            sr = sr_[i]
            si = si_[i]
            kr = kr_[i]
            ki = ki_[i]
            szr = sr * lanes[0, c, i] - si * lanes[1, c, i]
            szi = sr * lanes[1, c, i] + si * lanes[0, c, i]
            d = szr * szr + szi * szi
            inv = 1.0 / d if d > 0.0 else 0.0
            wr = szr * inv
            wi = -szi * inv
            zwr = lanes[0, c, i] * wr - lanes[1, c, i] * wi  # z w = 1/s
            zwi = lanes[0, c, i] * wi + lanes[1, c, i] * wr
            ykr = (lanes[4, c, i] * kr - lanes[5, c, i] * ki) * ik
            yki = (lanes[4, c, i] * ki + lanes[5, c, i] * kr) * ik
            br = ykr * zwr - yki * zwi  # y κ / s
            bi = ykr * zwi + yki * zwr
            akr = lanes[6, c, i] * ik
            aki = lanes[7, c, i] * ik
            er = akr * wr - aki * wi  # α w
            ei = akr * wi + aki * wr
            qr = akr * kr - aki * ki  # α κ
            qi = akr * ki + aki * kr
            tmp[0, i] = szr
            tmp[1, i] = szi
            tmp[2, i] = br + er * (qr + sr) - ei * (qi + si)
            tmp[3, i] = bi + er * (qi + si) + ei * (qr + sr)
            tmp[4, i] = br + er * (qr - sr) - ei * (qi - si)
            tmp[5, i] = bi + er * (qi - si) + ei * (qr - sr)
        if largest > SERIES_LIMIT * SERIES_LIMIT:
            for i in range(fb):
                if ur[i] * ur[i] + ui[i] * ui[i] > SERIES_LIMIT * SERIES_LIMIT:
                    series, y1, y2 = cell_pi(complex(lanes[0, c, i], lanes[1, c, i]),
                                             complex(lanes[4, c, i] * ik, lanes[5, c, i] * ik),
                                             complex(lanes[6, c, i] * ik, lanes[7, c, i] * ik))
                    tmp[0, i], tmp[1, i] = series.real, series.imag
                    tmp[2, i], tmp[3, i] = y1.real, y1.imag
                    tmp[4, i], tmp[5, i] = y2.real, y2.imag
        zr_ = zrow_of[c]
        y1_ = yrow_of[0, c]
        y2_ = yrow_of[1, c]
        for i in range(fb):
            xz_t[f0 + i, zr_] = complex(tmp[0, i], tmp[1, i])
            xy_t[f0 + i, y1_] += complex(tmp[2, i], tmp[3, i])
            xy_t[f0 + i, y2_] += complex(tmp[4, i], tmp[5, i])


@nb.njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def cell_sites(cz, cy, ca, pz, py, pa, factor, p_a, i_b, out_p, out_q):
    """Pressure and flow (V, nf) at a site inside a corrected cell: (P_a, Q_a), Q_a = I_b + y₁ P_a (the cell's
    branch flow and proximal shunt), carried along the partial cell [a, s] (``pz``, ``py``, ``pa``: its Z, Y, α,
    (nf,)) by its two-port forwards: P_s = D P_a − B Q_a, Q_s = A Q_a − C P_a (:func:`cell_pi`'s π:
    A = 1 + B y₂, D = 1 + B y₁, C = y₁ + y₂ + B y₁ y₂); ``factor`` (V,) the variants' stiffness factors of the
    site's vessel, ``cz``, ``cy``, ``ca`` (1 or V, nf) the whole cell's values (shared, or each variant's own),
    ``pz``, ``py``, ``pa`` likewise."""
    for v in range(factor.size):
        k = factor[v]
        w = v if cz.shape[0] > 1 else 0
        for f in range(cz.shape[1]):
            _, y1, _ = cell_pi(cz[w, f], cy[w, f] / k, ca[w, f] / k)
            q_a = i_b[v, f] + y1 * p_a[v, f]
            b, s1, s2 = cell_pi(pz[w, f], py[w, f] / k, pa[w, f] / k)
            out_p[v, f] = (1.0 + b * s1) * p_a[v, f] - b * q_a
            out_q[v, f] = (1.0 + b * s2) * q_a - (s1 + s2 + b * s1 * s2) * p_a[v, f]


def cell_lanes(cz, cy, ca) -> np.ndarray:
    """The corrected cells' (..., nf, cells) Z, Y, α as :func:`_fill_cells` reads them: (..., blocks, 10, cells,
    LANES) floats, the real and imaginary parts of Z, ZY, Y, α, α² for each block of LANES frequencies (zeros
    beyond the last frequency); a leading axis (variants) is kept."""
    *lead, nf, n = cz.shape
    lead = tuple(lead)
    blocks = -(-nf // _W)
    out = np.zeros(lead + (blocks * _W, 10, n))
    for j, x in enumerate((cz, cz * cy, cy, ca, ca * ca)):
        out[..., :nf, 2 * j, :] = x.real
        out[..., :nf, 2 * j + 1, :] = x.imag
    m = len(lead)
    axes = tuple(range(m)) + (m, m + 2, m + 3, m + 1)
    return np.ascontiguousarray(out.reshape(lead + (blocks, _W, 10, n)).transpose(axes))


@nb.njit(inline="always")
def _pick(array, v):
    """Row ``v`` of ``array``, or its only row when it is shared (first axis of length 1)."""
    return array[v] if array.shape[0] > 1 else array[0]


@nb.njit(cache=True, no_cfunc_wrapper=True)
def _subtrees(ppos, has):
    """Each position's subtree size, and whether it holds a marked position (children come after their parents:
    one pass from the end gathers every subtree)."""
    n = ppos.size
    size = np.ones(n, dtype=np.int64)
    for k in range(n - 1, 0, -1):
        size[ppos[k]] += size[k]
        has[ppos[k]] |= has[k]
    return size


def subtree_skips(ppos: np.ndarray, p_sel: np.ndarray, q_sel: np.ndarray) -> np.ndarray:
    """Per position k: k itself where its subtree holds a site (a position of ``p_sel`` or ``q_sel``), else the
    position after its subtree (depth-first order: a subtree is k … k + size − 1), where :func:`_back_paths`
    continues."""
    n = ppos.size
    has = np.zeros(n, dtype=np.bool_)
    has[np.asarray(p_sel, dtype=np.int64)] = True
    has[np.asarray(q_sel, dtype=np.int64)] = True
    size = _subtrees(np.ascontiguousarray(ppos, dtype=np.int64), has)
    has[0] = True
    return np.where(has, np.arange(n), np.arange(n) + size).astype(np.int64)


# _back_paths is _back_sites with the skip of site-less subtrees added (the same statements at every position it
# visits, hence the same bits; tests/study/test_batch.py checks it).  It is kept apart rather than folded into
# _back_sites as a skip argument: the one-network solve walks every position, and a skip there would change the
# signature and plan of that kernel (blocks._group_sites, compiled_tree) for nothing it uses.
@nb.njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _back_paths(ratio, state, srow, lam0, ppos, stash, om, fi, R, L, C, zcol, xz, ycol, xy, chain, marks, sbuf,
                acc, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, f0, fb, skip):
    """:func:`~lineanalog.frequency.kernels.back_substitution._back_sites` along the paths from the source to the
    sites only: a subtree without a site is passed over (``skip``, :func:`subtree_skips`), with the marks of its
    runs.  Every position it does visit is substituted as there, from the same carried state (its parent's, or
    the pressure a junction keeps), so the sites' values are the same bits.  Not for a block with ω = 0, where
    every run's smallest |a'|² is needed to flag the degeneracies (the caller takes _back_sites there)."""
    mark_state, mark_first, mark_end, _, n_marks = marks
    bs = np.empty((BACK_ROWS, _W))
    st = np.empty(STATE_ROWS * _W)
    tile_p = np.empty((1, _W), dtype=np.complex128)
    tile_q = np.empty((1, _W), dtype=np.complex128)
    zero = np.int64(0)  # not the literal 0: _back_full's specialisations of the helpers (see _back_sites)
    cursor = np.zeros(2, dtype=np.int64)
    for i in range(_W):
        st[_OMEGA * _W + i] = om[i]
    _back_start(bs, ratio, om)
    _gather_sites(bs, tile_q, zero, p_sel, p_col, q_sel, q_col, q_sign, cursor, out_p, out_q, f0, fb)
    chained = False
    m = n_marks - 1
    k = np.int64(1)  # not a literal: _back_sites' specialisation of _sweep_segment
    n = ppos.size
    while k < n:
        if skip[k] != k:  # no site below k: on past its subtree, and past the marks of the runs in it
            k = skip[k]
            while m >= 0 and mark_end[m] + 1 < k:
                m -= 1
            continue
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


@nb.njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _block_paths(f0, omega, R, L, C, ppos, srow, zcol, xz, ycol, xy, is_open, chain, stash, root_mode, root_a,
                 root_b, order, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, out_zin, status, ratio, state,
                 rows_at, mark_state, mark_first, mark_end, mark_log2, sbuf, work, skip):
    """One block of one variant, as :func:`~lineanalog.frequency.kernels.blocks._group_sites` solves a block (``full``
    off), its back substitution along the paths to the sites (:func:`_back_paths`) where the block has no ω = 0."""
    fi, om, ew, st, lam0, acc = work
    fb = min(_W, omega.size - f0)
    keep = q_sel.size > 0
    full = q_sel.size < 0  # False, typed as the groups type theirs: not a second compile of _source for a literal
    for j in range(p_sel.size):
        keep = keep or p_sel[j] != 0
    _lanes(f0, omega, fi, om)
    # the forward sweep and the source (forward_sweep._forward's three calls)
    for i in range(_W):
        acc[i] = np.inf
    _init_rows(state, rows_at, is_open, C, ycol, xy, fi, om)
    n_marks = _sweep(ppos.size - 1, np.int64(0), np.int64(-1), keep, R, L, C, ppos, srow, zcol, xz, ycol, xy, chain,
                     ratio, state, mark_state, mark_first, mark_end, mark_log2, np.int64(0), acc, fi, om, ew, st)
    _source(f0, omega, srow, root_mode, root_a, root_b, full, order, out_p, out_zin, status, ratio, state, lam0, acc)
    if not keep:
        for j in range(p_sel.size):
            for i in range(fb):
                out_p[f0 + i, p_col[j]] = complex(ratio[0, i], ratio[0, _W + i])
        return
    marks = (mark_state, mark_first, mark_end, mark_log2, n_marks)
    steady = False
    for i in range(_W):
        steady = steady or om[i] == 0.0
    if steady:
        _back_sites(ratio, state, srow, lam0, ppos, stash, om, fi, R, L, C, zcol, xz, ycol, xy, chain, marks, sbuf,
                    acc, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, f0, fb)
    else:
        _back_paths(ratio, state, srow, lam0, ppos, stash, om, fi, R, L, C, zcol, xz, ycol, xy, chain, marks, sbuf,
                    acc, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, f0, fb, skip)
    _flag_short_to_open(acc, status, f0, fb)


@nb.njit(cache=True, nogil=True, no_cfunc_wrapper=True)
def _variants_group(g, omega, R, L, C, ppos, srow, zcol, xz, ycol, xy, is_open, chain, stash, root_mode, root_a,
                    root_b, order, branch, sign, p_sel, p_col, q_sel, q_col, q_sign, out_p, out_q, out_zin, status,
                    ratio, state, rows_at, mark_state, mark_first, mark_end, mark_log2, sbuf, skip, counter, lanes,
                    factor, cell_vessel, zrow_of, yrow_of, xz_g, xy_g, tmp_g, uu_g):
    """The (variant, block) tasks thread group ``g`` takes from ``counter``, each solved by :func:`_block_paths`; with
    corrected cells (``cz`` has columns) its tables formed first in the group's scratch by :func:`_fill_cells`."""
    n_variants = out_zin.shape[0]
    n_blocks = -(-omega.size // _W)
    work = _workspace()
    cells = lanes.shape[3] > 0
    while True:
        task = _take_block(counter)
        if task >= n_variants * n_blocks:
            break
        blk = task // n_variants  # block-major: a block's rows of a shared table are read by every variant in turn
        v = task - blk * n_variants
        f0 = blk * _W
        if cells:
            _fill_cells(f0, min(_W, omega.size - f0), _pick(lanes, v)[blk], factor[v], cell_vessel, zrow_of,
                        yrow_of, _pick(xy, v), xz_g[g], xy_g[g], tmp_g[g], uu_g[g])
            xz_v = xz_g[g]
            xy_v = xy_g[g]
        else:
            xz_v = _pick(xz, v)
            xy_v = _pick(xy, v)
        _block_paths(f0, omega, _pick(R, v), _pick(L, v), _pick(C, v), ppos, srow, zcol, xz_v, ycol,
                     xy_v, is_open, chain, stash, root_mode, _pick(root_a, v), _pick(root_b, v), order,
                     p_sel, p_col, q_sel, q_col, q_sign, out_p[v], out_q[v], out_zin[v], status[v], ratio[g],
                     state[g], rows_at, mark_state[g], mark_first[g], mark_end[g], mark_log2[g], sbuf[g], work, skip)


def variants_solve(plan, omega, R, L, C, xz, xy, root_mode, root_a, root_b, out_p, out_q, out_zin, *, p_sel,
                   q_sel, q_sign, threads=2, skip=None, cells=None):
    """Solve every variant at every ω; returns the status array (variants, frequencies): 1 where the numpy path
    must redo (the ω = 0 degeneracies, as :func:`~lineanalog.frequency.kernels.tree_solve`).

    Parameters
    ----------
    plan : TreePlan
        The layout shared by the variants (order, columns, runs); its own R, L, C are not read.
    omega : (nf,) float
    R, L, C : (1 or V, positions) float
    xz, xy : (1 or V, nf, kz or ky) complex
    root_a, root_b : (1 or V, nf) complex
    out_p, out_q : (V, nf, sites) complex
        The pressures at positions ``p_sel`` and the flows at positions ``q_sel`` (times ``q_sign``).
    out_zin : (V, nf) complex
    skip : (positions,) int, optional
        :func:`subtree_skips` of these sites, where the caller keeps it for its next call.
    cells : tuple, optional
        Corrected cells: (cz, cy, ca (nf, cells) complex: Z, Y, α — or their :func:`cell_lanes` in one array,
        shared, or (V, ...) one per variant (a variant's own Z, Y, α: its areas, lengths or blood changed);
        factor (V, vessels) float: the variants' stiffness factors; cell_vessel (cells,); zrow_cell (kz,): the
        cell of each branch row; yptr (ky + 1,),
        ycell, yside: the end shunts of each node row).  ``xz`` is then not read and ``xy`` (1 or V, nf, n) holds
        the terminations' columns only (the plan's first n; the kernel's tables have ky, in per-thread scratch).
    """
    n_variants, nf = out_zin.shape
    n = plan.ppos.size
    groups = max(1, min(threads, n_variants * -(-nf // _W))) if n_variants * nf * n >= 50_000 else 1
    ratio, state, mark_state, mark_first, mark_end, mark_log2, sbuf = _scratch(groups, n, plan.n_state,
                                                                               plan.n_runs)
    status = np.zeros((n_variants, nf), dtype=np.int8)
    uu_g = np.zeros((groups, 6, _W))
    tmp_g = np.zeros((groups, 6, _W))
    if cells is None:
        none_i = np.zeros(0, dtype=np.int64)
        cells = (np.zeros((1, 1, 10, 0, _W)), np.ones((n_variants, 0)), none_i, none_i,
                 np.zeros((2, 0), dtype=np.int64))
        xz_g = np.zeros((groups, 0, 0), dtype=complex)
        xy_g = xz_g
    else:
        given = cells[0].ndim in (4, 5)  # lanes, shared (4-D) or per variant (5-D), or (cz, cy, ca)
        lanes = cells[0] if given else cell_lanes(*cells[:3])
        lanes = lanes[None] if lanes.ndim == 4 else lanes
        factor, cell_vessel, zrow_cell, yptr, ycell, yside = cells[(1 if given else 3):]
        zrow_of = np.empty(zrow_cell.size, dtype=np.int64)  # each cell's branch row, and its two node rows
        zrow_of[zrow_cell] = np.arange(zrow_cell.size)
        yrow_of = np.empty((2, cell_vessel.size), dtype=np.int64)
        rows = np.repeat(np.arange(yptr.size - 1), np.diff(yptr))
        yrow_of[yside, ycell] = rows
        cells = (np.ascontiguousarray(lanes), np.ascontiguousarray(factor),
                 np.ascontiguousarray(cell_vessel, dtype=np.int64), zrow_of, yrow_of)
        xz_g = np.zeros((groups, nf, plan.z_extra.shape[0]), dtype=complex)
        xy_g = np.zeros((groups, nf, plan.ky), dtype=complex)
    p_sel = np.asarray(p_sel, dtype=np.int64)
    q_sel = np.asarray(q_sel, dtype=np.int64)
    q_sign = np.asarray(q_sign, dtype=float)
    p_col = np.argsort(p_sel, kind="stable")
    q_col = np.argsort(q_sel, kind="stable")
    args = (np.ascontiguousarray(omega, dtype=float), *(np.ascontiguousarray(a) for a in (R, L, C)), plan.ppos,
            plan.srow, plan.zcol, np.ascontiguousarray(xz), plan.ycol, np.ascontiguousarray(xy), plan.is_open,
            plan.chain, plan.stash, root_mode, np.ascontiguousarray(root_a), np.ascontiguousarray(root_b),
            plan.order, plan.branch, plan.sign, p_sel[p_col], p_col, q_sel[q_col], q_col, q_sign[q_col], out_p,
            out_q, out_zin, status, ratio, state, plan.state_position, mark_state, mark_first, mark_end, mark_log2,
            sbuf, subtree_skips(plan.ppos, p_sel, q_sel) if skip is None else skip, np.zeros(1, dtype=np.int64),
            *cells, xz_g, xy_g, tmp_g, uu_g)
    from lineanalog.frequency.kernels import _call  # the package's (which imports this module only on demand)

    futures = [thread_pool().submit(_call, _variants_group, g, *args) for g in range(1, groups)]
    try:
        _call(_variants_group, 0, *args)
    finally:  # the workers still write into the outputs: wait for them whatever happened here
        for future in futures:
            future.result()
    return status
