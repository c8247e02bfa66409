"""The componentwise backward error of a compiled tree solve (:func:`backward_error`), from the plan's element
values as the kernels form them: what :func:`lineanalog.frequency.residual.tree_backward_error` computes from an
assembled excitation, without one.

Imports numba only.
"""

from __future__ import annotations

import numba as nb
import numpy as np

_TINY = float(np.finfo(float).tiny)


@nb.njit(cache=True, nogil=True, inline="always")
def _mag(x):
    """|Re x| + |Im x|, the magnitude the check uses (no square root; lineanalog.frequency.residual)."""
    return abs(x.real) + abs(x.imag)


@nb.njit(cache=True, nogil=True, inline="always")
def _worse(residual, scale, terms, worst):
    """|r| / (scale + terms × the smallest normal number) where that exceeds ``worst``, else -1
    (lineanalog.frequency.residual.componentwise); a division only for the rows that may be the worst of their
    frequency."""
    denominator = scale + terms * _TINY
    magnitude = _mag(residual)
    if magnitude <= worst * denominator:
        return -1.0
    return magnitude / denominator


@nb.njit(cache=True, nogil=True)
def _backward_error(f_start, f_stop, omega, R, L, C, ppos, zcol, xz, ycol, xy, is_open, order, branch, sign,
                    root_mode, root_a, root_b, pressure, flow, eta, row):
    # One sweep per frequency from the last position to the source: a position's children come after it, so
    # when it is reached its current law has every child's flow and is closed with its own shunt and inflow,
    # and its branch law is checked; then its inflow goes to its parent's sum.
    n = ppos.size
    kcl = np.zeros(n, dtype=np.complex128)
    kcl_scale = np.zeros(n)
    terms = np.full(n, 2.0)  # the number of terms of each current law: its branches, shunt and source
    for k in range(1, n):
        terms[k] += 1.0
        terms[ppos[k]] += 1.0
    for f in range(f_start, f_stop):
        w = omega[f]
        worst = 0.0
        where = 0
        for k in range(n - 1, -1, -1):
            p = pressure[f, order[k]]
            y = complex(0.0, w * C[k])
            if ycol[k] >= 0:
                y += xy[f, ycol[k]]
            if k == 0:
                if root_mode == 0:  # a flow behind the source admittance
                    y += root_b[f]
                    r = kcl[0] + y * p - root_a[f]
                    scale = kcl_scale[0] + _mag(y) * _mag(p) + _mag(root_a[f])
                    value = _worse(r, scale, terms[0], worst)
                    if value >= 0.0 or value != value:
                        worst = value
                        where = 2 * order[0]
                kcl[0] = 0.0
                kcl_scale[0] = 0.0
                break
            parent = ppos[k]
            q = sign[k] * flow[f, branch[k]]  # parent → child
            aq = _mag(q)
            if not is_open[k]:  # a fixed pressure has no current law of its own
                value = _worse(kcl[k] + y * p - q, kcl_scale[k] + _mag(y) * _mag(p) + aq, terms[k], worst)
                if value >= 0.0 or value != value:  # the worst so far, or NaN
                    worst = value
                    where = 2 * order[k]
            kcl[k] = 0.0  # ready for the next frequency
            kcl_scale[k] = 0.0
            p_parent = pressure[f, order[parent]]
            z = complex(R[k], w * L[k])
            if zcol[k] >= 0:
                z += xz[f, zcol[k]]
            value = _worse(p_parent - p - z * q, _mag(p_parent) + _mag(p) + _mag(z) * aq, 3.0, worst)
            if value >= 0.0 or value != value:
                worst = value
                where = 2 * branch[k] + 1
            kcl[parent] += q
            kcl_scale[parent] += aq
        eta[f] = worst
        row[f] = where


def backward_error(plan, omega, xz, xy, root_mode, root_a, root_b, pressure, flow, eta, row, run):
    """Fill ``eta[f]`` with the componentwise backward error of the solve (``pressure`` (nf, nodes), ``flow``
    (nf, branches)) at each frequency and ``row[f]`` with the row of its largest residual (2 node for a current
    law, 2 branch + 1 for a branch law), from the plan's element values and the chunk's tables, as the kernels
    used them.  ``run(first, second)`` runs two callables, perhaps at once (the kernels' ``_on_two_threads``);
    each takes half of the frequencies."""
    nf = omega.size
    args = (omega, plan.R, plan.L, plan.C, plan.ppos, plan.zcol, xz, plan.ycol, xy, plan.is_open, plan.order,
            plan.branch, plan.sign, root_mode, root_a, root_b, pressure, flow, eta, row)
    half = nf // 2
    if half == 0 or nf * plan.ppos.size < 50_000:  # as tree_solve: a small job on one thread
        _backward_error(0, nf, *args)
        return
    run(lambda: _backward_error(0, half, *args), lambda: _backward_error(half, nf, *args))
