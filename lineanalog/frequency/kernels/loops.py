"""The compiled (numba) kernel of the loop solver (:mod:`lineanalog.frequency.loops`), :func:`loop_solve`.

Blocks of :data:`LANES` frequencies, real and imaginary parts in separate rows so that every step is a loop over
the lanes that LLVM turns into SIMD code (as in :mod:`lineanalog.frequency.kernels`): the projective tree elimination of
:mod:`lineanalog.frequency.tree` over the spanning tree, with a Norton term c beside (a, b) at the ancestors of the
chords' ends only, a back substitution of those ancestors for the source and every chord's unit flow, the small
dense system of the chord flows, and one back substitution of the whole tree with the flows found.  The arithmetic
is that of :func:`lineanalog.frequency.loops.solve_loops` (the numpy reference) step for step but at the
*links*: the ancestors with one child among the ancestors and no injection of their own, most of them on real
networks (2,191 of PWDB's 2,223, in 29 chains of up to 404 cells).  Down a chain of links every column is the same
two-port, so a link carries one Norton factor G (c = G c_bottom for every column) and one pair (α, β)
(Pʲ = α Pʲ_top + β cʲ_bottom), formed with the same steps (t = 1 + τ or a / a', u = z / a') as the columns of
the key rows, and its pressure and Norton term are recovered from its chain's ends once the chord flows are
known (:func:`_chains`, :func:`_link_lanes`).  The k + 1 columns are carried only through the key rows.  Each
link's values are one rounding per step from its neighbour's, as each column's were, so the check's measure
holds as derived in :func:`~lineanalog.frequency.loops.solve_loops`, with S_P = |α| S_P(top) + |β| S_N(bottom)
and S_N = |G| S_N(bottom) at a link.

Imports numpy, numba, the package's compilation settings and its intrinsics (the exact power-of-two rescale); in
the package so that its on-disk cache carries the package's stamp (an edit of an intrinsic it inlines recompiles
it, :mod:`~lineanalog.frequency.kernels.compilation`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from lineanalog.frequency.kernels.compilation import LANES, _noalias_option
from lineanalog.frequency.kernels.intrinsics import _inverse_power_of_two


@nb.njit(cache=True, nogil=True)
def _solve_dense(m, rhs, k, perm):
    """Gaussian elimination with partial pivoting of the k × k system m x = rhs, in place: rhs becomes x, m the
    factors L (below the diagonal, unit diagonal implied) and U of the rows in the order ``perm`` (P m = L U, row
    i of the factors being row ``perm[i]`` of m).  False if a pivot is zero."""
    for i in range(k):
        perm[i] = i
    for col in range(k):
        best = col
        big = abs(m[col, col])
        for r in range(col + 1, k):
            if abs(m[r, col]) > big:
                big = abs(m[r, col])
                best = r
        if big == 0.0:
            return False
        if best != col:
            for j in range(k):
                m[col, j], m[best, j] = m[best, j], m[col, j]
            rhs[col], rhs[best] = rhs[best], rhs[col]
            perm[col], perm[best] = perm[best], perm[col]
        pivot = m[col, col]
        for r in range(col + 1, k):
            factor = m[r, col] / pivot
            m[r, col] = factor
            if factor != 0:
                for j in range(col + 1, k):
                    m[r, j] -= factor * m[col, j]
                rhs[r] -= factor * rhs[col]
    for col in range(k - 1, -1, -1):
        total = rhs[col]
        for j in range(col + 1, k):
            total -= m[col, j] * rhs[j]
        rhs[col] = total / m[col, col]
    return True


@nb.njit(cache=True, nogil=True)
def _factor_bound(m, x, perm, k, work, out):
    """out[perm[i]] = (|L||U||x|)_i from the factors :func:`_solve_dense` left in ``m``: what bounds the residual of
    its solution, |rhs − m x| ≤ γ₃ₖ Pᵀ|L||U||x| (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed.,
    Thm. 9.4), in the magnitudes |Re| + |Im| of lineanalog.frequency.residual."""
    for i in range(k):
        total = 0.0
        for j in range(i, k):
            total += _mag(m[i, j]) * _mag(x[j])
        work[i] = total
    for i in range(k):
        total = work[i]
        for j in range(i):
            total += _mag(m[i, j]) * work[j]
        out[perm[i]] = total


@nb.njit(cache=True, nogil=True, inline="always")
def _mag(x):
    """|Re x| + |Im x| (lineanalog.frequency.residual.magnitude)."""
    return abs(x.real) + abs(x.imag)


@nb.njit(cache=True, nogil=True, inline="always")
def _through(t_r, t_i, b_r, b_i):
    """1/a' and w = b/a' of a position from its a' = (t_r, t_i) and b: (1/a' re, im, w re, im, |a'|²)."""
    mag = t_r * t_r + t_i * t_i
    ir = t_r / mag
    ii = -t_i / mag
    return ir, ii, b_r * ir - b_i * ii, b_r * ii + b_i * ir, mag


@nb.njit(cache=True, nogil=True, inline="always")
def _track(er, ei, scale, limit, worst, scale_at, where, lane, index):
    """One row's residual (|r| = |er| + |ei|) against its scale: keep the largest |r| − limit × scale of the lane,
    positive once a row fails, with its scale and row ``index`` (selects, no branch: the lane loops stay SIMD)."""
    excess = (abs(er) + abs(ei)) - limit * scale
    larger = excess > worst[lane]
    worst[lane] = excess if larger else worst[lane]
    scale_at[lane] = scale if larger else scale_at[lane]
    where[lane] = index if larger else where[lane]


@nb.njit(cache=True, nogil=True, inline="always")
def _chord_impedance(d, chord_R, chord_L, chord_zcol, w, xz, f):
    """Chord d's impedance R + jωL (+ its tabulated part) at frequency f of the chunk."""
    z = complex(chord_R[d], w * chord_L[d])
    if chord_zcol[d] >= 0:
        z += xz[f, chord_zcol[d]]
    return z


@nb.njit(cache=True, nogil=True)
def _check_chords(k, anc, chord_from, chord_to, chords, chord_R, chord_L, chord_zcol, om, xz, fi, qr, qi, oq, flows,
                  sp, bound, jr, ji, js, oj, tiny, limit, worst, scale_at, where):
    """The chords' branch laws P_from − P_to − z q against their scale (solve_loops derives it), and each chord's
    flow into the current laws of its ends' rows among the ancestors (row ``oj[r]`` of ``jr``, ``ji``; magnitudes
    ``js``: :func:`_end_rows`).  An ancestor row r's pressures are rows ``oq[r]`` … of ``qr``, ``qi``
    (:func:`_column_rows`)."""
    for lane in range(om.size):
        for d in range(k):
            rf = anc[chord_from[d]]
            rt = anc[chord_to[d]]
            z = _chord_impedance(d, chord_R, chord_L, chord_zcol, om[lane], xz, fi[lane])
            q = flows[lane, d]
            zq = z * q
            size_q = _mag(q)
            scale = sp[rf, lane] + sp[rt, lane] + _mag(z) * size_q + 3.0 * bound[lane, d] + tiny
            _track(qr[oq[rf], lane] - qr[oq[rt], lane] - zq.real, qi[oq[rf], lane] - qi[oq[rt], lane] - zq.imag, scale,
                   limit, worst, scale_at, where, lane, 2 * chords[d] + 1)
            jf = oj[rf]
            jt = oj[rt]
            jr[jf, lane] += q.real
            ji[jf, lane] += q.imag
            js[jf, lane] += size_q
            jr[jt, lane] -= q.real
            ji[jt, lane] -= q.imag
            js[jt, lane] += size_q


@nb.njit(cache=True, nogil=True)
def _norton_columns(anc, ppos, chord_from, chord_to, n_anc, k):
    """The columns of the Norton terms c that can be nonzero at each ancestor row, in increasing order:
    ``cols[r, :ncol[r]]``.  Column 0 (the source's current) is set at the source only and column d + 1 (chord d's
    unit flow) at chord d's ends; the elimination carries a column only from a child to its parent, so column
    d + 1 is nonzero only on the paths from chord d's ends to the source, column 0 only at the source.  Every
    other column stays an exact 0 (0 × finite), which the kernel neither forms nor adds."""
    m = k + 1
    mark = np.zeros((n_anc, m), dtype=np.bool_)
    mark[0, 0] = True
    for e in range(2 * k):
        pos = chord_from[e] if e < k else chord_to[e - k]
        d = e if e < k else e - k
        while True:
            mark[anc[pos], d + 1] = True
            if pos == 0:
                break
            pos = ppos[pos]
    cols = np.empty((n_anc, m), dtype=np.int64)
    ncol = np.zeros(n_anc, dtype=np.int64)
    for r in range(n_anc):
        for j in range(m):
            if mark[r, j]:
                cols[r, ncol[r]] = j
                ncol[r] += 1
    return cols, ncol


@nb.njit(cache=True, nogil=True)
def _chains(anc, anc_pos, ppos, chord_from, chord_to, is_open, n_anc):
    """The ancestors' rows in chains: ``key[r]`` for the root, a chord's end, an open end and a row with other
    than one child among the ancestors; the others are *links*, one ancestor child and no injection of their own,
    in unbranched chains of rows between two key rows.  ``top[r]`` is the nearest key row above row r (r ≥ 1),
    ``bottom[r]`` a link's key row below.  Down a chain every column j of the Norton terms is the bottom's times
    one factor per link, c^j = G cʲ_bottom, and every column's pressure is Pʲ = α Pʲ_top + β cʲ_bottom with one
    (α, β) per link (the same two-port for all k + 1 columns): the kernel carries the columns through the key rows
    only (issue 24)."""
    children = np.zeros(n_anc, dtype=np.int64)
    for r in range(1, n_anc):
        children[anc[ppos[anc_pos[r]]]] += 1
    key = np.empty(n_anc, dtype=np.bool_)
    for r in range(n_anc):
        key[r] = r == 0 or children[r] != 1 or is_open[anc_pos[r]]
    for d in range(chord_from.size):
        key[anc[chord_from[d]]] = True
        key[anc[chord_to[d]]] = True
    top = np.zeros(n_anc, dtype=np.int64)
    for r in range(1, n_anc):  # parents first (rows in increasing position)
        rp = anc[ppos[anc_pos[r]]]
        top[r] = rp if key[rp] else top[rp]
    bottom = np.zeros(n_anc, dtype=np.int64)
    for r in range(n_anc - 1, 0, -1):  # children first; a link has one child row, so one bottom
        rp = anc[ppos[anc_pos[r]]]
        if not key[rp]:
            bottom[rp] = r if key[r] else bottom[r]
    return key, top, bottom


@nb.njit(cache=True, nogil=True)
def _column_rows(key, k):
    """The first row of each ancestor's Norton terms (``oc``) and pressures (``oq``) in the kernel's ``cr``, ``ci``
    and ``qr``, ``qi``, and their rows in all (c, q): a key row takes k + 1 of each (its columns), a link one of c
    (its factor G) and two of q (its two-port α, β, then its pressure in the first) — it never holds a column."""
    m = k + 1
    n_anc = key.size
    oc = np.empty(n_anc, dtype=np.int64)
    oq = np.empty(n_anc, dtype=np.int64)
    c = 0
    q = 0
    for r in range(n_anc):
        oc[r] = c
        oq[r] = q
        c += m if key[r] else 1
        q += m if key[r] else 2
    return oc, oq, c, q


@nb.njit(cache=True, nogil=True)
def _end_rows(anc, chord_from, chord_to, n_anc):
    """Each ancestor row's row in the chords' flows into the current laws (the kernel's ``jr``, ``ji``, ``js``):
    rows 1, 2, … for the chords' ends, the only rows the chords write (:func:`_check_chords`), and row 0 for every
    other ancestor, which stays at the 0 each of their rows held: at most 2 k + 1 rows where every ancestor had
    had its own."""
    oj = np.zeros(n_anc, dtype=np.int64)
    rows = 1
    for e in range(2 * chord_from.size):
        r = anc[chord_from[e]] if e < chord_from.size else anc[chord_to[e - chord_from.size]]
        if oj[r] == 0:
            oj[r] = rows
            rows += 1
    return oj


@nb.njit(cache=True, nogil=True)
def _key_rows(anc, anc_pos, ppos, chord_from, chord_to, is_open):
    """The number of key rows among the ancestors (:func:`_chains`), for :func:`_scratch_rows`."""
    return int(np.sum(_chains(anc, anc_pos, ppos, chord_from, chord_to, is_open, anc_pos.size)[0]))


@nb.njit(cache=True, nogil=True)
def _scratch_rows(n, n_anc, n_key, k, check):
    """The rows of :data:`LANES` floats :func:`loop_solve` takes from its ``scratch`` for n positions, n_anc
    ancestors of which n_key are key rows (:func:`_key_rows`) and k chords: ten per position, two more with the
    check; four per key row and column (k + 1 columns), six per link (:func:`_column_rows`); with the check two
    more per ancestor (the magnitudes of its pressure and Norton term, read at every ancestor) and three per row of
    the chords' flows into the current laws (2 k + 1 at most: :func:`_end_rows`)."""
    return 10 * n + 4 * n_key * (k + 1) + 6 * (n_anc - n_key) + ((2 * n + 2 * n_anc + 3 * (2 * k + 1)) if check
                                                                 else 0)


_TILE = 64  # positions per tile of the output: their rows of the scratch, 64 × 4 rows of 128 bytes, in L1/L2


# The lane loops of the kernel's passes over positions, each handed rows of the kernel's arrays (never one row
# twice): with ``noalias`` LLVM may take each as SIMD code without checking at run time that the rows do not
# overlap, which inside loop_solve, where a child's row and its parent's are rows of one array, it could not
# (it left them scalar: ~38 ns per node and frequency for the tree part alone on PWDB, against 2–5 ns for the tree
# kernels).  Compiled apart (not inline="always", which would drop the noalias) and inlined by LLVM; with their
# CPython wrappers, for the kernel's ``py_func`` (tests/frequency/test_loop_check.py).  Arithmetic unchanged.
_LANE = dict(cache=True, nogil=True, error_model="numpy", **_noalias_option())


@nb.njit(**_LANE)
def _eliminate_lanes(a_r, a_i, b_r, b_i, z_r, z_i, t_r, t_i, pa_r, pa_i, pb_r, pb_i, least, apr, api, scr, sci):
    """One position into its parent: a' = a + z b (into ``t``), (a_p, b_p) <- (a_p a', b_p a' + a_p b) rescaled
    by an exact power of two, the parent's old a_p and a' times the rescale kept for the Norton terms."""
    for lane in range(LANES):
        zr_ = z_r[lane]
        zi_ = z_i[lane]
        br_ = b_r[lane]
        bi_ = b_i[lane]
        thr = a_r[lane] + (zr_ * br_ - zi_ * bi_)
        thi = a_i[lane] + (zr_ * bi_ + zi_ * br_)
        t_r[lane] = thr
        t_i[lane] = thi
        ar_ = pa_r[lane]
        ai_ = pa_i[lane]
        b_r_ = pb_r[lane]
        b_i_ = pb_i[lane]
        nar = ar_ * thr - ai_ * thi
        nai = ar_ * thi + ai_ * thr
        nbr = (b_r_ * thr - b_i_ * thi) + (ar_ * br_ - ai_ * bi_)
        nbi = (b_r_ * thi + b_i_ * thr) + (ar_ * bi_ + ai_ * br_)
        s = max(max(abs(nar), abs(nai)), max(abs(nbr), abs(nbi)))
        least[lane] = min(least[lane], s)
        inv = _inverse_power_of_two(s)
        apr[lane] = ar_ * inv
        api[lane] = ai_ * inv
        pa_r[lane] = nar * inv
        pa_i[lane] = nai * inv
        pb_r[lane] = nbr * inv
        pb_i[lane] = nbi * inv
        scr[lane] = thr * inv
        sci[lane] = thi * inv


@nb.njit(**_LANE)
def _norton_lanes(cp_r, cp_i, ck_r, ck_i, scr, sci, apr, api):
    """A Norton column of the parent, c_p <- c_p a' + a_p c (both rescaled)."""
    for lane in range(LANES):
        c_r = cp_r[lane]
        c_i = cp_i[lane]
        x_r = ck_r[lane]
        x_i = ck_i[lane]
        new_r = c_r * scr[lane] - c_i * sci[lane]
        new_i = c_r * sci[lane] + c_i * scr[lane]
        new_r += apr[lane] * x_r - api[lane] * x_i
        new_i += apr[lane] * x_i + api[lane] * x_r
        cp_r[lane] = new_r
        cp_i[lane] = new_i


@nb.njit(**_LANE)
def _norton_scale(cp_r, cp_i, scr, sci):
    """A Norton column of the parent whose child has none: c_p <- c_p a' (rescaled)."""
    for lane in range(LANES):
        c_r = cp_r[lane]
        c_i = cp_i[lane]
        cp_r[lane] = c_r * scr[lane] - c_i * sci[lane]
        cp_i[lane] = c_r * sci[lane] + c_i * scr[lane]


@nb.njit(**_LANE)
def _chain_step(t_r, t_i, b_r, b_i, z_r, z_i, a_r, a_i, pa_r, pa_i, pb_r, pb_i, g_r, g_i, least, al_r, al_i, be_r,
                be_i, linked, link):
    """One ancestor row's step of its chain's two-port: its own P = t P_p + u G c_bottom (t = 1 + τ where |τ| ≤
    1/2, τ = −z b / a', else a / a'; u = z / a'; G its Norton factor where it is a link, else 1), composed with
    its parent's (α_p, β_p) where the parent is a link: (α, β) = (t α_p, t β_p + u G), else (t, u G)."""
    for lane in range(LANES):
        ir, ii, wr, wi, mag = _through(t_r[lane], t_i[lane], b_r[lane], b_i[lane])
        least[lane] = min(least[lane], mag)
        zr_ = z_r[lane]
        zi_ = z_i[lane]
        taur = -(zr_ * wr - zi_ * wi)
        taui = -(zr_ * wi + zi_ * wr)
        near = taur * taur + taui * taui <= 0.25
        ar_ = a_r[lane]
        ai_ = a_i[lane]
        sr = (1.0 + taur) if near else (ar_ * ir - ai_ * ii)
        si = taui if near else (ar_ * ii + ai_ * ir)
        ur = zr_ * ir - zi_ * ii
        ui = zr_ * ii + zi_ * ir
        gr = g_r[lane] if link else 1.0
        gi = g_i[lane] if link else 0.0
        vr = ur * gr - ui * gi
        vi = ur * gi + ui * gr
        if linked:
            xr = pa_r[lane]
            xi = pa_i[lane]
            yr = pb_r[lane]
            yi = pb_i[lane]
            al_r[lane] = sr * xr - si * xi
            al_i[lane] = sr * xi + si * xr
            be_r[lane] = (sr * yr - si * yi) + vr
            be_i[lane] = (sr * yi + si * yr) + vi
        else:
            al_r[lane] = sr
            al_i[lane] = si
            be_r[lane] = vr
            be_i[lane] = vi


@nb.njit(**_LANE)
def _chain_column(q_r, q_i, pt_r, pt_i, c_r, c_i, al_r, al_i, be_r, be_i):
    """One column's pressure at a key row from its chain's top and its own Norton term: P = α P_top + β c."""
    for lane in range(LANES):
        xr = pt_r[lane]
        xi = pt_i[lane]
        cr_ = c_r[lane]
        ci_ = c_i[lane]
        q_r[lane] = (al_r[lane] * xr - al_i[lane] * xi) + (be_r[lane] * cr_ - be_i[lane] * ci_)
        q_i[lane] = (al_r[lane] * xi + al_i[lane] * xr) + (be_r[lane] * ci_ + be_i[lane] * cr_)


@nb.njit(**_LANE)
def _link_lanes(p_r, p_i, b_r, b_i, n_r, n_i, pt_r, pt_i, nb_r, nb_i, sp, sn, sp_top, sn_bottom, check):
    """A link's pressure and Norton term from its chain's ends, in place of its (α, β) and G: P = α P_top + β
    N_bottom, N = G N_bottom; with ``check``, the magnitudes they are formed from, S_P = |α| S_P(top) + |β|
    S_N(bottom) and S_N = |G| S_N(bottom) (|x| = |Re x| + |Im x|, which bounds |x y| by |x| |y|)."""
    for lane in range(LANES):
        alr = p_r[lane]
        ali = p_i[lane]
        ber = b_r[lane]
        bei = b_i[lane]
        gr = n_r[lane]
        gi = n_i[lane]
        xr = pt_r[lane]
        xi = pt_i[lane]
        yr = nb_r[lane]
        yi = nb_i[lane]
        p_r[lane] = (alr * xr - ali * xi) + (ber * yr - bei * yi)
        p_i[lane] = (alr * xi + ali * xr) + (ber * yi + bei * yr)
        n_r[lane] = gr * yr - gi * yi
        n_i[lane] = gr * yi + gi * yr
        if check:
            sp[lane] = (abs(alr) + abs(ali)) * sp_top[lane] + (abs(ber) + abs(bei)) * sn_bottom[lane]
            sn[lane] = (abs(gr) + abs(gi)) * sn_bottom[lane]


@nb.njit(**_LANE)
def _check_lanes(v_r, v_i, f_r, f_i, z_r, z_i, pp_r, pp_i, sum_r, sum_i, sum_s, own_r, own_i, own_s, y_r, y_i, sp_own,
                 sp_parent, sn_own, w_size, i_size, j_r, j_i, j_s, ancestor, tiny, limit, worst, scale_at, where,
                 index):
    """A position's rows as it is substituted back (P = ``v``, the flow Q = ``f`` from its parent): its parent
    branch's law P_p − P − z Q against its scale, Q into the parent's current law's sum (``sum``, its magnitudes
    ``sum_s``), and the position's own part y P − Q (with its chords' shares ``j`` at an ancestor) into
    ``own``.  The magnitudes of what P and Q were formed from: the superpositions' (S_P, S_N) at an ancestor,
    else |P̂| and |b / a'| |P̂_p| (:func:`lineanalog.frequency.loops.solve_loops`)."""
    for lane in range(LANES):
        vr = v_r[lane]
        vi = v_i[lane]
        fr = f_r[lane]
        fim = f_i[lane]
        zr_ = z_r[lane]
        zi_ = z_i[lane]
        ppr = pp_r[lane]
        ppi = pp_i[lane]
        if ancestor:
            size_p = sp_own[lane]
            size_pp = sp_parent[lane]
            size_q = w_size[lane] * size_pp + sn_own[lane] * i_size[lane]
        else:
            size_p = abs(vr) + abs(vi)
            size_pp = abs(ppr) + abs(ppi)
            size_q = w_size[lane] * size_pp
        scale = size_pp + size_p + (abs(zr_) + abs(zi_)) * size_q + tiny
        _track(ppr - vr - (zr_ * fr - zi_ * fim), ppi - vi - (zr_ * fim + zi_ * fr), scale, limit, worst, scale_at,
               where, lane, index)
        sum_r[lane] += fr
        sum_i[lane] += fim
        sum_s[lane] += size_q
        yr_ = y_r[lane]
        yi_ = y_i[lane]
        o_r = yr_ * vr - yi_ * vi - fr
        o_i = yr_ * vi + yi_ * vr - fim
        o_s = (abs(yr_) + abs(yi_)) * size_p + size_q + tiny
        if ancestor:
            o_r += j_r[lane]
            o_i += j_i[lane]
            o_s += j_s[lane]
        own_r[lane] = o_r
        own_i[lane] = o_i
        own_s[lane] = o_s


@nb.njit(**_LANE)
def _back_lanes(t_r, t_i, b_r, b_i, z_r, z_i, a_r, a_i, pp_r, pp_i, p_r, p_i, sg, least, q_r, q_i, w_size,
                i_size):
    """A position off the ancestors, substituted back: Q = P_p b / a', P = P_p + P_p τ where |τ| ≤ 1/2 (τ =
    −z b / a'), else P_p a / a' (both formed, one selected); the signed Q into ``t`` (a' no longer read)."""
    for lane in range(LANES):
        ir, ii, wr, wi, mag = _through(t_r[lane], t_i[lane], b_r[lane], b_i[lane])
        least[lane] = min(least[lane], mag)
        ppr = pp_r[lane]
        ppi = pp_i[lane]
        fr = wr * ppr - wi * ppi
        fim = wr * ppi + wi * ppr
        zr_ = z_r[lane]
        zi_ = z_i[lane]
        taur = -(zr_ * wr - zi_ * wi)
        taui = -(zr_ * wi + zi_ * wr)
        ar_ = a_r[lane]
        ai_ = a_i[lane]
        xr = ar_ * ir - ai_ * ii
        xi = ar_ * ii + ai_ * ir
        close = taur * taur + taui * taui <= 0.25
        p_r[lane] = (ppr + (ppr * taur - ppi * taui)) if close else (ppr * xr - ppi * xi)
        p_i[lane] = (ppi + (ppr * taui + ppi * taur)) if close else (ppr * xi + ppi * xr)
        t_r[lane] = sg * fr
        t_i[lane] = sg * fim
        q_r[lane] = fr
        q_i[lane] = fim
        w_size[lane] = abs(wr) + abs(wi)
        i_size[lane] = abs(ir) + abs(ii)


@nb.njit(**_LANE)
def _back_ancestor_lanes(t_r, t_i, b_r, b_i, c_r, c_i, s_r, s_i, pp_r, pp_i, p_r, p_i, sg, least, q_r, q_i,
                         w_size, i_size):
    """An ancestor, substituted back: its pressure as superposed (``s``), Q = (P_p b − c) / a' with its Norton
    term c; the signed Q into ``t``."""
    for lane in range(LANES):
        ir, ii, wr, wi, mag = _through(t_r[lane], t_i[lane], b_r[lane], b_i[lane])
        least[lane] = min(least[lane], mag)
        ppr = pp_r[lane]
        ppi = pp_i[lane]
        fr = wr * ppr - wi * ppi
        fim = wr * ppi + wi * ppr
        cr_ = c_r[lane]
        ci_ = c_i[lane]
        fr -= cr_ * ir - ci_ * ii
        fim -= cr_ * ii + ci_ * ir
        p_r[lane] = s_r[lane]
        p_i[lane] = s_i[lane]
        t_r[lane] = sg * fr
        t_i[lane] = sg * fim
        q_r[lane] = fr
        q_i[lane] = fim
        w_size[lane] = abs(wr) + abs(wi)
        i_size[lane] = abs(ir) + abs(ii)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def loop_solve(lo, hi, omega, R, L, C, voigt_ptr, voigt_c, voigt_tau, ppos, zcol, xz, ycol, xy, is_open, anc,
               anc_pos, chord_from, chord_to, chord_R, chord_L, chord_zcol, root_mode, root_a, root_b, order, branch,
               sign, chords, last_child, leaf, tiny, limit, full, check, out_p, out_q, status, eta, row, scratch):
    """Frequencies lo … hi − 1, in blocks of :data:`LANES`: pressures into ``out_p[f, node]``, branch flows into
    ``out_q[f, branch]``; ``status[f] = 1`` where a step met a zero or the result is not finite (the ω = 0
    degeneracies, an exact resonance), for the caller to solve again with the sparse LU.  Positions are the
    spanning tree's breadth-first order from the source (a node's children at consecutive positions,
    ``last_child[k]`` where k is its parent's last, ``leaf[k]`` where it has none); ``anc[k]`` is the row of
    position k among the ancestors of the chords' ends (−1 for the others), ``anc_pos`` the inverse.  Without
    ``full`` only the source's pressure and the flows of the branches at the source are written (the input
    impedance's share: the back substitution stops at the source's children), the rest of ``out_p`` and
    ``out_q`` is left as it was.  ``scratch`` (rows, :data:`LANES`) holds the large scratch, at least
    :func:`_scratch_rows` rows, its contents never read before written.

    With ``check`` (and ``full``) every row of the nodal equations is measured against the magnitudes its values
    were computed from, as :func:`lineanalog.frequency.loops.solve_loops` derives and measures it (``tiny``, the
    rows' terms × the smallest normal number, added to every scale): ``status[f] = 2`` where a row's backward
    error exceeds ``limit`` (and the solve was otherwise sound), and ``row[f]`` the row whose |r| − limit × scale
    is largest (2 node for a current law, 2 branch + 1 for a branch law), ``eta[f]`` its backward error: above
    the limit where the frequency fails, else that of the row nearest to failing.  No division and no branch a
    row: the largest |r| / scale would cost both."""
    W = LANES
    n = ppos.size
    k = chord_from.size
    m = k + 1
    n_anc = anc_pos.size
    check = check and full
    key, top_row, bottom = _chains(anc, anc_pos, ppos, chord_from, chord_to, is_open, n_anc)
    oc, oq, c_rows, q_rows = _column_rows(key, k)  # each ancestor's first row of c and of q
    n_key = int(np.sum(key))
    if scratch.shape[0] < _scratch_rows(n, n_anc, n_key, k, check):  # (never, from the caller): the sparse LU for all
        status[lo:hi] = 1
        return
    nc = n if check else 0
    na = n_anc if check else 0
    nj = 2 * k + 1 if check else 0
    oj = _end_rows(anc, chord_from, chord_to, n_anc)
    # the large scratch, rows of the caller's ``scratch`` (kept from call to call: fresh pages fault on first touch,
    # which had cost more than the arithmetic on PWDB at 81 frequencies)
    o = 0
    ar = scratch[o:o + n]  # after the back substitution has read them, a, b hold the current laws' sums
    o += n
    ai = scratch[o:o + n]
    o += n
    br = scratch[o:o + n]
    o += n
    bi = scratch[o:o + n]
    o += n
    zr = scratch[o:o + n]
    o += n
    zi = scratch[o:o + n]
    o += n
    tr = scratch[o:o + n]
    o += n
    ti = scratch[o:o + n]
    o += n
    pr = scratch[o:o + n]
    o += n
    pi = scratch[o:o + n]
    o += n
    yr = scratch[o:o + nc]  # each node's own admittance, for the check
    o += nc
    yi = scratch[o:o + nc]
    o += nc
    cr = scratch[o:o + c_rows]  # the ancestors' Norton terms: row oc[r] + j column j of row r (a link's: G)
    o += c_rows
    ci = scratch[o:o + c_rows]
    o += c_rows
    qr = scratch[o:o + q_rows]  # the ancestors' pressures per column: row oq[r] + j (a link's: α, β)
    o += q_rows
    qi = scratch[o:o + q_rows]
    o += q_rows
    sp = scratch[o:o + na]  # Σ_j |q_j| |P^j| and Σ_j |q_j| |c^j| of the ancestors' superpositions (q_0 = 1)
    o += na
    sn = scratch[o:o + na]
    o += na
    jr = scratch[o:o + nj]  # the chords' flows into the current laws of their ends' rows (oj), and their magnitudes
    o += nj
    ji = scratch[o:o + nj]
    o += nj
    js = scratch[o:o + nj]
    o += nj
    apr = np.empty(W)
    api = np.empty(W)
    scr = np.empty(W)  # a' times the rescale, for the Norton terms
    sci = np.empty(W)
    least = np.empty(W)
    worst = np.empty(W)  # the largest |r| − limit × scale of the block's rows, its scale and row
    scale_at = np.empty(W)
    where = np.empty(W, dtype=np.int64)
    q_r = np.empty(W)  # a position's flow from its parent, and |b/a'|, |1/a'|, for the check
    q_i = np.empty(W)
    w_size = np.empty(W)
    i_size = np.empty(W)
    om = np.empty(W)
    fi = np.empty(W, dtype=np.int64)
    system = np.empty((k, k), dtype=np.complex128)
    flows = np.empty((W, k), dtype=np.complex128)
    rhs = np.empty(k, dtype=np.complex128)
    perm = np.empty(k, dtype=np.int64)
    work = np.empty(k)
    bound = np.empty((W, k))  # (|L||U||q|)_d of the chord system's solution
    u_ir = np.empty(W)  # (unused magnitudes of the links without the check)
    u_ii = np.empty(W)
    al_r = np.empty(W)  # a row's two-port (α, β) down its chain
    al_i = np.empty(W)
    be_r = np.empty(W)
    be_i = np.empty(W)
    fl_r = np.empty((k, W))  # the chord flows by chord and lane, and their magnitudes
    fl_i = np.empty((k, W))
    fl_s = np.empty((k, W))
    s_r = np.empty(W)  # the superpositions' sums (pressure, Norton term) and their magnitudes
    s_i = np.empty(W)
    s_s = np.empty(W)
    n_r = np.empty(W)
    n_i = np.empty(W)
    n_s = np.empty(W)
    cols, ncol = _norton_columns(anc, ppos, chord_from, chord_to, n_anc, k)
    one = np.ones(W)  # a chain bottom's factor, G = 1
    nil = np.zeros(W)
    h_r = np.empty(W)  # a_p G of a chain's top, for its key row's columns
    h_i = np.empty(W)
    nan_at = np.empty(W)
    node_pos = np.empty(n, dtype=np.int64)  # the position of each node, of each tree branch (0 for a chord)
    for pos in range(n):
        node_pos[order[pos]] = pos
    n_out = out_q.shape[1]
    branch_pos = np.zeros(n_out, dtype=np.int64)
    for pos in range(1, n):
        branch_pos[branch[pos]] = pos
    top = n  # the positions written out: all, or the source and its children (the first, breadth-first)
    if not full:
        top = 1
        while top < n and ppos[top] == 0:
            top += 1
    for start in range(lo, hi, W):
        for lane in range(W):  # a last block short of lanes repeats its last frequency
            fi[lane] = min(start + lane, hi - 1)
            om[lane] = omega[fi[lane]]
            least[lane] = np.inf
            worst[lane] = -np.inf
            scale_at[lane] = 1.0
            where[lane] = 0
        for pos in range(n):
            c_ = C[pos]
            col = ycol[pos]
            if is_open[pos]:  # P = 0: the ratio a = 0
                for lane in range(W):
                    ar[pos, lane] = 0.0
                    ai[pos, lane] = 0.0
                    br[pos, lane] = 1.0
                    bi[pos, lane] = 0.0
                if check:  # (no current law of its own)
                    for lane in range(W):
                        yr[pos, lane] = 0.0
                        yi[pos, lane] = 0.0
            else:
                for lane in range(W):
                    ar[pos, lane] = 1.0
                    ai[pos, lane] = 0.0
                    br[pos, lane] = 0.0
                    bi[pos, lane] = om[lane] * c_
                if col >= 0:
                    for lane in range(W):
                        y = xy[fi[lane], col]
                        br[pos, lane] += y.real
                        bi[pos, lane] += y.imag
                for term in range(voigt_ptr[pos], voigt_ptr[pos + 1]):
                    # a Voigt wall, jω c / (1 + jω τ), in real parts as losses.voigt_shunt_admittance_per_length
                    cv = voigt_c[term]
                    tau = voigt_tau[term]
                    for lane in range(W):
                        wt = om[lane] * tau
                        scale = om[lane] * cv / (1.0 + wt * wt)
                        br[pos, lane] += scale * wt
                        bi[pos, lane] += scale
                if check:
                    for lane in range(W):
                        yr[pos, lane] = br[pos, lane]
                        yi[pos, lane] = bi[pos, lane]
            r_ = R[pos]
            l_ = L[pos]
            col = zcol[pos]
            for lane in range(W):
                zr[pos, lane] = r_
                zi[pos, lane] = om[lane] * l_
            if col >= 0:
                for lane in range(W):
                    z = xz[fi[lane], col]
                    zr[pos, lane] += z.real
                    zi[pos, lane] += z.imag
        for r in range(n_anc):  # the Norton terms start at 0: every column at a key row, a link's factor G
            for j in range(m if key[r] else 1):
                for lane in range(W):
                    cr[oc[r] + j, lane] = 0.0
                    ci[oc[r] + j, lane] = 0.0
        if root_mode == 0:
            for lane in range(W):
                y = root_b[fi[lane]]
                br[0, lane] += y.real
                bi[0, lane] += y.imag
                if check:
                    yr[0, lane] += y.real
                    yi[0, lane] += y.imag
                j = root_a[fi[lane]]
                cr[oc[0], lane] = j.real
                ci[oc[0], lane] = j.imag
        for d in range(k):  # the chord's flow leaves its 'from' end and arrives at its 'to' end
            if not is_open[chord_from[d]]:
                for lane in range(W):
                    cr[oc[anc[chord_from[d]]] + d + 1, lane] -= 1.0
            if not is_open[chord_to[d]]:
                for lane in range(W):
                    cr[oc[anc[chord_to[d]]] + d + 1, lane] += 1.0
        # the elimination towards the source: a' = a + z b, (a_p, b_p, c_p) <- (a_p a', b_p a' + a_p b,
        # c_p a' + a_p c), rescaled by an exact power of two
        for pos in range(n - 1, 0, -1):
            p = ppos[pos]
            _eliminate_lanes(ar[pos], ai[pos], br[pos], bi[pos], zr[pos], zi[pos], tr[pos], ti[pos], ar[p], ai[p],
                             br[p], bi[p], least, apr, api, scr, sci)
            rp = anc[p]
            if rp >= 0:
                rk = anc[pos]
                if not key[rp]:  # a link: its factor G (column 0's place) for all columns, c = G c_bottom
                    if rk < 0:
                        _norton_scale(cr[oc[rp]], ci[oc[rp]], scr, sci)
                    elif key[rk]:  # (its child the chain's bottom: G_child = 1)
                        _norton_lanes(cr[oc[rp]], ci[oc[rp]], one, nil, scr, sci, apr, api)
                    else:
                        _norton_lanes(cr[oc[rp]], ci[oc[rp]], cr[oc[rk]], ci[oc[rk]], scr, sci, apr, api)
                    continue
                if rk >= 0 and not key[rk]:  # a chain's top into its key row: a_p G_top on the bottom's columns
                    for lane in range(W):
                        g_r = cr[oc[rk], lane]
                        g_i = ci[oc[rk], lane]
                        h_r[lane] = apr[lane] * g_r - api[lane] * g_i
                        h_i[lane] = apr[lane] * g_i + api[lane] * g_r
                    rb = bottom[rk]
                    for t in range(ncol[rp]):
                        j = cols[rp, t]
                        _norton_lanes(cr[oc[rp] + j], ci[oc[rp] + j], cr[oc[rb] + j], ci[oc[rb] + j], scr, sci, h_r,
                                      h_i)
                    continue
                for t in range(ncol[rp]):  # only the parent's columns that can be nonzero (the others stay 0)
                    j = cols[rp, t]
                    if rk >= 0:
                        _norton_lanes(cr[oc[rp] + j], ci[oc[rp] + j], cr[oc[rk] + j], ci[oc[rk] + j], scr, sci, apr,
                                      api)
                    else:
                        _norton_scale(cr[oc[rp] + j], ci[oc[rp] + j], scr, sci)
        # the source: an imposed pressure (the chords' columns see P = 0 there), or the flow balance at the root
        for lane in range(W):
            if root_mode == 1:
                v = root_a[fi[lane]]
                qr[oq[0], lane] = v.real
                qi[oq[0], lane] = v.imag
                for j in range(1, m):
                    qr[oq[0] + j, lane] = 0.0
                    qi[oq[0] + j, lane] = 0.0
            else:
                b_r = br[0, lane]
                b_i = bi[0, lane]
                mag = b_r * b_r + b_i * b_i
                least[lane] = min(least[lane], mag)
                ir = b_r / mag
                ii = -b_i / mag
                for j in range(m):
                    qr[oq[0] + j, lane] = cr[oc[0] + j, lane] * ir - ci[oc[0] + j, lane] * ii
                    qi[oq[0] + j, lane] = cr[oc[0] + j, lane] * ii + ci[oc[0] + j, lane] * ir
        # the chords' ends and their ancestors, every column: Q = (b P_p − c) / a', P = P_p − z Q where |τ| ≤ 1/2
        # (τ = −z b / a'), else P = (a P_p + z c) / a'
        # A chain of links and its key row below are one two-port for every column: Pʲ = α Pʲ_top + β cʲ_bottom,
        # composed down the chain from each step's P = t P_p + u c (t = 1 + τ where |τ| ≤ 1/2, else a / a';
        # u = z / a'), kept at the links (columns 0 and 1 of their rows) and applied to the columns at key rows
        for r in range(1, n_anc):
            pos = anc_pos[r]
            rp = anc[ppos[pos]]
            linked = not key[rp]
            _chain_step(tr[pos], ti[pos], br[pos], bi[pos], zr[pos], zi[pos], ar[pos], ai[pos], qr[oq[rp]], qi[oq[rp]],
                        qr[oq[rp] + 1], qi[oq[rp] + 1], cr[oc[r]], ci[oc[r]], least, al_r, al_i, be_r, be_i, linked,
                        not key[r])
            if key[r]:
                rt = top_row[r]
                for j in range(m):  # column by column
                    _chain_column(qr[oq[r] + j], qi[oq[r] + j], qr[oq[rt] + j], qi[oq[rt] + j], cr[oc[r] + j],
                                  ci[oc[r] + j], al_r, al_i, be_r, be_i)
            else:
                for lane in range(W):
                    qr[oq[r], lane] = al_r[lane]
                    qi[oq[r], lane] = al_i[lane]
                    qr[oq[r] + 1, lane] = be_r[lane]
                    qi[oq[r] + 1, lane] = be_i[lane]
        # the chord flows, lane by lane: z_d q_d = P_from − P_to with P = P⁰ + Σ q_e Pᵉ
        for lane in range(W):
            for d in range(k):
                rf = anc[chord_from[d]]
                rt = anc[chord_to[d]]
                rhs[d] = complex(qr[oq[rf], lane] - qr[oq[rt], lane], qi[oq[rf], lane] - qi[oq[rt], lane])
                for e in range(k):
                    system[d, e] = -complex(qr[oq[rf] + e + 1, lane] - qr[oq[rt] + e + 1, lane],
                                            qi[oq[rf] + e + 1, lane] - qi[oq[rt] + e + 1, lane])
                system[d, d] += _chord_impedance(d, chord_R, chord_L, chord_zcol, om[lane], xz, fi[lane])
            if not _solve_dense(system, rhs, k, perm):
                least[lane] = 0.0
            for d in range(k):
                flows[lane, d] = rhs[d]
            if check:
                _factor_bound(system, rhs, perm, k, work, bound[lane])
        # the ancestors' pressures and Norton terms with the flows found (into column 0); with the check, the
        # magnitudes they were summed from.  Over the lanes column by column (SIMD), each sum in the order d = 0 … k − 1
        for lane in range(W):
            for d in range(k):
                fl_r[d, lane] = flows[lane, d].real
                fl_i[d, lane] = flows[lane, d].imag
                fl_s[d, lane] = abs(flows[lane, d].real) + abs(flows[lane, d].imag)
        for r in range(n_anc):
            if not key[r]:  # (the links after the key rows, from their chains' ends)
                continue
            for lane in range(W):
                s_r[lane] = qr[oq[r], lane]
                s_i[lane] = qi[oq[r], lane]
                n_r[lane] = cr[oc[r], lane]
                n_i[lane] = ci[oc[r], lane]
            if check:
                for lane in range(W):
                    s_s[lane] = abs(s_r[lane]) + abs(s_i[lane])
                    n_s[lane] = abs(n_r[lane]) + abs(n_i[lane])
            for d in range(k):
                if check:  # (the magnitudes in the same pass: each column read once)
                    for lane in range(W):
                        fr = fl_r[d, lane]
                        fim = fl_i[d, lane]
                        x_r = qr[oq[r] + d + 1, lane]
                        x_i = qi[oq[r] + d + 1, lane]
                        s_r[lane] += fr * x_r - fim * x_i
                        s_i[lane] += fr * x_i + fim * x_r
                        s_s[lane] += fl_s[d, lane] * (abs(x_r) + abs(x_i))
                else:
                    for lane in range(W):
                        fr = fl_r[d, lane]
                        fim = fl_i[d, lane]
                        x_r = qr[oq[r] + d + 1, lane]
                        x_i = qi[oq[r] + d + 1, lane]
                        s_r[lane] += fr * x_r - fim * x_i
                        s_i[lane] += fr * x_i + fim * x_r
            for t in range(ncol[r]):  # the Norton terms: the columns that can be nonzero here (the rest add 0)
                j = cols[r, t]
                if j == 0:
                    continue
                for lane in range(W):
                    fr = fl_r[j - 1, lane]
                    fim = fl_i[j - 1, lane]
                    x_r = cr[oc[r] + j, lane]
                    x_i = ci[oc[r] + j, lane]
                    n_r[lane] += fr * x_r - fim * x_i
                    n_i[lane] += fr * x_i + fim * x_r
                    n_s[lane] += fl_s[j - 1, lane] * (abs(x_r) + abs(x_i))  # (read only with the check)
            for lane in range(W):
                qr[oq[r], lane] = s_r[lane]
                qi[oq[r], lane] = s_i[lane]
                cr[oc[r], lane] = n_r[lane]
                ci[oc[r], lane] = n_i[lane]
            if check:
                for lane in range(W):
                    sp[r, lane] = s_s[lane]
                    sn[r, lane] = n_s[lane]
        # the links: P = α P_top + β N_bottom, N = G N_bottom, with the check the magnitudes they are formed from
        for r in range(1, n_anc):
            if key[r]:
                continue
            rt = top_row[r]
            rb = bottom[r]
            if check:
                _link_lanes(qr[oq[r]], qi[oq[r]], qr[oq[r] + 1], qi[oq[r] + 1], cr[oc[r]], ci[oc[r]], qr[oq[rt]],
                            qi[oq[rt]], cr[oc[rb]], ci[oc[rb]], sp[r], sn[r], sp[rt], sn[rb], True)
            else:
                _link_lanes(qr[oq[r]], qi[oq[r]], qr[oq[r] + 1], qi[oq[r] + 1], cr[oc[r]], ci[oc[r]], qr[oq[rt]],
                            qi[oq[rt]], cr[oc[rb]], ci[oc[rb]], s_s, n_s, u_ir, u_ii, False)
        if check:
            for j in range(nj):  # (row 0 stays 0: the ancestors that are no chord's end)
                for lane in range(W):
                    jr[j, lane] = 0.0
                    ji[j, lane] = 0.0
                    js[j, lane] = 0.0
            _check_chords(k, anc, chord_from, chord_to, chords, chord_R, chord_L, chord_zcol, om, xz, fi, qr, qi, oq,
                          flows, sp, bound, jr, ji, js, oj, tiny, limit, worst, scale_at, where)
            # the source's own current law: y P − J (the chords' shares come with them)
            for lane in range(W):
                pr_ = qr[oq[0], lane]
                pi_ = qi[oq[0], lane]
                ar[0, lane] = yr[0, lane] * pr_ - yi[0, lane] * pi_ + jr[oj[0], lane]
                ai[0, lane] = yr[0, lane] * pi_ + yi[0, lane] * pr_ + ji[oj[0], lane]
                br[0, lane] = (abs(yr[0, lane]) + abs(yi[0, lane])) * sp[0, lane] + js[oj[0], lane] + tiny
                if root_mode == 0:
                    j = root_a[fi[lane]]
                    ar[0, lane] -= j.real
                    ai[0, lane] -= j.imag
                    br[0, lane] += abs(j.real) + abs(j.imag)
        # every node from the source outwards
        for lane in range(W):
            pr[0, lane] = qr[oq[0], lane]
            pi[0, lane] = qi[oq[0], lane]
        for pos in range(1, n):
            p = ppos[pos]
            if not full and p != 0:
                continue
            r = anc[pos]
            rp = anc[p]
            if r >= 0:
                _back_ancestor_lanes(tr[pos], ti[pos], br[pos], bi[pos], cr[oc[r]], ci[oc[r]], qr[oq[r]], qi[oq[r]],
                                     pr[p], pi[p], pr[pos], pi[pos], sign[pos], least, q_r, q_i, w_size, i_size)
            else:
                _back_lanes(tr[pos], ti[pos], br[pos], bi[pos], zr[pos], zi[pos], ar[pos], ai[pos], pr[p], pi[p],
                            pr[pos], pi[pos], sign[pos], least, q_r, q_i, w_size, i_size)
            if check:
                # the rows of this position, now substituted back: its parent branch's law P_p − P − z Q, and the
                # current laws, whose sums wait in the rows of a and b (read for the last time by now): Q leaves
                # the parent and enters pos, whose own part y P − Q (with its chords' shares) waits for its
                # children.  A node's law is complete once its last child is substituted (children are
                # consecutive), a leaf's at once; fixed pressures (open ends, a pressure source) have none
                ra = r if r >= 0 else 0  # (rows of the ancestors' magnitudes read only at an ancestor)
                rpa = rp if rp >= 0 else 0
                _check_lanes(pr[pos], pi[pos], q_r, q_i, zr[pos], zi[pos], pr[p], pi[p], ar[p], ai[p], br[p], ar[pos],
                             ai[pos], br[pos], yr[pos], yi[pos], sp[ra], sp[rpa], sn[ra], w_size, i_size, jr[oj[ra]],
                             ji[oj[ra]], js[oj[ra]], r >= 0, tiny, limit, worst, scale_at, where, 2 * branch[pos] + 1)
                if last_child[pos] and not is_open[p] and not (p == 0 and root_mode == 1):
                    for lane in range(W):
                        _track(ar[p, lane], ai[p, lane], br[p, lane], limit, worst, scale_at, where, lane,
                               2 * order[p])
                if leaf[pos] and not is_open[pos]:
                    for lane in range(W):
                        _track(ar[pos, lane], ai[pos, lane], br[pos, lane], limit, worst, scale_at, where, lane,
                               2 * order[pos])
        # into the outputs: every node, in the outputs' order, all lanes of a node together (each lane's row of
        # the outputs written in order, each position's rows of the scratch read once); the input impedance's few
        # in tiles of positions, every lane of a tile before the next
        used = min(W, hi - start)
        for lane in range(W):
            nan_at[lane] = 0.0
        if full:
            for node in range(n):
                pos = node_pos[node]
                for lane in range(used):
                    vr = pr[pos, lane]
                    vi = pi[pos, lane]
                    nan_at[lane] += (vr - vr) + (vi - vi)  # 0 for every finite x, NaN for an infinity or a NaN
                    out_p[fi[lane], node] = complex(vr, vi)
            for br_ in range(n_out):
                pos = branch_pos[br_]
                if pos <= 0:  # (a chord: below)
                    continue
                for lane in range(used):
                    vr = tr[pos, lane]
                    vi = ti[pos, lane]
                    nan_at[lane] += (vr - vr) + (vi - vi)
                    out_q[fi[lane], br_] = complex(vr, vi)
        else:
            for t0 in range(0, top, _TILE):
                t1 = min(t0 + _TILE, top)
                for lane in range(used):
                    f = fi[lane]
                    # x − x is 0 for every finite x and NaN for an infinity or a NaN: one test per lane at the end
                    nan = nan_at[lane]
                    for pos in range(t0, t1):
                        if not full and pos > 0 and ppos[pos] != 0:
                            continue
                        vr = pr[pos, lane]
                        vi = pi[pos, lane]
                        nan += (vr - vr) + (vi - vi)
                        out_p[f, order[pos]] = complex(vr, vi)
                    for pos in range(max(t0, 1), t1):
                        if not full and ppos[pos] != 0:
                            continue
                        vr = tr[pos, lane]
                        vi = ti[pos, lane]
                        nan += (vr - vr) + (vi - vi)
                        out_q[f, branch[pos]] = complex(vr, vi)
                    nan_at[lane] = nan
        for lane in range(used):
            f = fi[lane]
            nan = nan_at[lane]
            for d in range(k):
                out_q[f, chords[d]] = flows[lane, d]
                nan += (flows[lane, d].real - flows[lane, d].real) + (flows[lane, d].imag - flows[lane, d].imag)
            if not (least[lane] > 0.0 and nan == 0.0):
                status[f] = 1
            elif check and worst[lane] > 0.0:
                status[f] = 2
            if check:  # the backward error of the row nearest to failing (or failing most)
                eta[f] = worst[lane] / scale_at[lane] + limit
                row[f] = where[lane]
