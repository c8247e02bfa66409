"""The compiled (numba) kernel of the loop solver (:mod:`lineanalog.frequency.loops`).

One frequency at a time per thread, in complex arithmetic: the projective tree elimination of
:mod:`lineanalog.frequency.tree` over the spanning tree, with a Norton term c beside (a, b) at the ancestors of the
chords' ends only, a back substitution of those ancestors for the source and every chord's unit flow, the small
dense system of the chord flows, and one back substitution of the whole tree with the flows found.  The arithmetic
is that of :func:`lineanalog.frequency.loops.solve_loops` (the numpy reference) step for step.

Imports numpy and numba only.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True, inline="always")
def _rescale(s):
    """2^−e with s = m 2^e, 1/2 ≤ m < 1: an exact scale that brings s into [1/2, 1)."""
    return math.ldexp(1.0, -math.frexp(s)[1])


@nb.njit(cache=True, nogil=True)
def _solve_dense(m, rhs, k):
    """Gaussian elimination with partial pivoting of the k × k system m x = rhs, in place (rhs becomes x).
    False if a pivot is zero."""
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
        pivot = m[col, col]
        for r in range(col + 1, k):
            factor = m[r, col] / pivot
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
def loop_solve(lo, hi, omega, R, L, C, ppos, zcol, xz, ycol, xy, is_open, anc, anc_pos, chord_from, chord_to,
               chord_R, chord_L, chord_zcol, root_mode, root_a, root_b, order, branch, sign, chords, out_p, out_q,
               status):
    """Frequencies lo … hi − 1: pressures into ``out_p[f, node]``, branch flows into ``out_q[f, branch]``;
    ``status[f] = 1`` where a step meets a zero (the ω = 0 degeneracies, an exact resonance), for the caller to
    solve again with the sparse LU.  Positions are the spanning tree's breadth-first order from the source;
    ``anc[k]`` is the row of position k among the ancestors of the chords' ends (−1 for the others), ``anc_pos``
    the inverse."""
    n = ppos.size
    k = chord_from.size
    m = k + 1
    n_anc = anc_pos.size
    a = np.empty(n, dtype=np.complex128)
    b = np.empty(n, dtype=np.complex128)
    z = np.empty(n, dtype=np.complex128)
    through = np.empty(n, dtype=np.complex128)
    pressure = np.empty(n, dtype=np.complex128)
    c = np.zeros((n_anc, m), dtype=np.complex128)
    p_anc = np.empty((n_anc, m), dtype=np.complex128)
    system = np.empty((k, k), dtype=np.complex128)
    flows = np.empty(k, dtype=np.complex128)
    for i in range(lo, hi):
        w = omega[i]
        for pos in range(n):
            y = complex(0.0, w * C[pos])
            if ycol[pos] >= 0:
                y += xy[i, ycol[pos]]
            if is_open[pos]:
                a[pos] = 0.0
                b[pos] = 1.0
            else:
                a[pos] = 1.0
                b[pos] = y
            if pos > 0:
                zz = complex(R[pos], w * L[pos])
                if zcol[pos] >= 0:
                    zz += xz[i, zcol[pos]]
                z[pos] = zz
        c[:, :] = 0.0
        if root_mode == 0:
            b[0] += root_b[i]
            c[0, 0] = root_a[i]
        for d in range(k):  # the chord's flow leaves its 'from' end and arrives at its 'to' end
            if not is_open[chord_from[d]]:
                c[anc[chord_from[d]], d + 1] -= 1.0
            if not is_open[chord_to[d]]:
                c[anc[chord_to[d]], d + 1] += 1.0
        bad = False
        for pos in range(n - 1, 0, -1):
            p = ppos[pos]
            t = a[pos] + z[pos] * b[pos]
            through[pos] = t
            ap = a[p]
            new_a = ap * t
            new_b = b[p] * t + ap * b[pos]
            s = max(max(abs(new_a.real), abs(new_a.imag)), max(abs(new_b.real), abs(new_b.imag)))
            if not (s > 0.0 and s < np.inf):
                bad = True
                break
            inv = _rescale(s)
            a[p] = new_a * inv
            b[p] = new_b * inv
            rp = anc[p]
            if rp >= 0:
                rk = anc[pos]
                if rk >= 0:
                    for j in range(m):
                        c[rp, j] = (c[rp, j] * t + ap * c[rk, j]) * inv
                else:
                    for j in range(m):
                        c[rp, j] = c[rp, j] * t * inv
        if bad:
            status[i] = 1
            continue
        # the source: an imposed pressure (the chords' columns see it as P = 0), or the flow balance at the root
        if root_mode == 1:
            p_anc[0, 0] = root_a[i]
            for j in range(1, m):
                p_anc[0, j] = 0.0
        else:
            if b[0] == 0:
                status[i] = 1
                continue
            for j in range(m):
                p_anc[0, j] = c[0, j] / b[0]
        # the chords' ends and their ancestors, every column: Q = (b P_p − c) / a', P = P_p − z Q
        for r in range(1, n_anc):
            pos = anc_pos[r]
            rp = anc[ppos[pos]]
            t = through[pos]
            if t == 0:
                bad = True
                break
            ratio = b[pos] / t
            tau = -z[pos] * ratio
            near = abs(tau) <= 0.5
            for j in range(m):
                pp = p_anc[rp, j]
                if near:
                    p_anc[r, j] = pp - z[pos] * (ratio * pp - c[r, j] / t)
                else:
                    p_anc[r, j] = (a[pos] * pp + z[pos] * c[r, j]) / t
        if bad:
            status[i] = 1
            continue
        # the chord flows: z_d q_d = P_from − P_to, with P = P⁰ + Σ q_e Pᵉ
        for d in range(k):
            rf = anc[chord_from[d]]
            rt = anc[chord_to[d]]
            flows[d] = p_anc[rf, 0] - p_anc[rt, 0]
            for e in range(k):
                system[d, e] = -(p_anc[rf, e + 1] - p_anc[rt, e + 1])
            zz = complex(chord_R[d], w * chord_L[d])
            if chord_zcol[d] >= 0:
                zz += xz[i, chord_zcol[d]]
            system[d, d] += zz
        if not _solve_dense(system, flows, k):
            status[i] = 1
            continue
        # every node with the flows found: the ancestors' pressures and Norton terms superposed, then the rest
        for r in range(n_anc):
            total = p_anc[r, 0]
            norton = c[r, 0]
            for d in range(k):
                total += flows[d] * p_anc[r, d + 1]
                norton += flows[d] * c[r, d + 1]
            p_anc[r, 0] = total
            c[r, 0] = norton
        pressure[0] = p_anc[0, 0]
        out_p[i, order[0]] = pressure[0]
        for pos in range(1, n):
            pp = pressure[ppos[pos]]
            t = through[pos]
            if t == 0:
                bad = True
                break
            r = anc[pos]
            if r >= 0:
                q = (b[pos] * pp - c[r, 0]) / t
                pressure[pos] = p_anc[r, 0]
            else:
                ratio = b[pos] / t
                q = ratio * pp
                tau = -z[pos] * ratio
                if abs(tau) <= 0.5:
                    pressure[pos] = pp + pp * tau
                else:
                    pressure[pos] = pp * (a[pos] / t)
            out_p[i, order[pos]] = pressure[pos]
            out_q[i, branch[pos]] = sign[pos] * q
        if bad:
            status[i] = 1
            continue
        for d in range(k):
            out_q[i, chords[d]] = flows[d]
