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


# Without numba's reference counting, its scratch (kcl, kcl_scale: zeros, one pair per thread) from the caller, and
# numpy's error model (its one division is by a sum > 0, terms ≥ 2 times the smallest normal number): the
# allocations numba would compile for np.zeros here, and their second compile under Python's error model, are
# left out of a cold compile (issue 24).  The arithmetic is unchanged.
@nb.njit(cache=True, nogil=True, error_model="numpy", _nrt=False, no_cfunc_wrapper=True)
def _backward_error(f_start, f_stop, omega, bf, bt, R, L, zcol, xz, C, ycol, xy, fixed, terms, root, root_mode,
                    root_a, root_b, pressure, flow, eta, row, kcl, kcl_scale):
    # In the circuit's own node and branch order, so that the rows of the results are read in sequence: the branch
    # laws first, each branch's flow added to its two nodes' sums on the way, then every node's current law
    # (kcl and kcl_scale come in as zeros and are left so)
    n, nb = C.size, bf.size
    for f in range(f_start, f_stop):
        w = omega[f]
        worst = 0.0
        where = 0
        for b in range(nb):
            a, c = bf[b], bt[b]
            q = flow[f, b]
            pa = pressure[f, a]
            pc = pressure[f, c]
            z = complex(R[b], w * L[b])
            if zcol[b] >= 0:
                z += xz[f, zcol[b]]
            aq = _mag(q)
            value = _worse(pa - pc - z * q, _mag(pa) + _mag(pc) + _mag(z) * aq, 3.0, worst)
            if value >= 0.0 or value != value:  # the worst so far, or NaN
                worst = value
                where = 2 * b + 1
            kcl[a] += q
            kcl[c] -= q
            kcl_scale[a] += aq
            kcl_scale[c] += aq
        for k in range(n):
            p = pressure[f, k]
            y = complex(0.0, w * C[k])
            if ycol[k] >= 0:
                y += xy[f, ycol[k]]
            r = kcl[k] + y * p
            scale = kcl_scale[k]
            kcl[k] = 0.0  # ready for the next frequency
            kcl_scale[k] = 0.0
            if fixed[k]:  # a fixed pressure has no current law of its own
                continue
            if k == root:  # a flow behind the source admittance
                ys = root_b[f]
                r += ys * p - root_a[f]
                scale += _mag(y + ys) * _mag(p) + _mag(root_a[f])
            else:
                scale += _mag(y) * _mag(p)
            value = _worse(r, scale, terms[k], worst)
            if value >= 0.0 or value != value:
                worst = value
                where = 2 * k
        eta[f] = worst
        row[f] = where


def _node_order(plan, n_nodes, n_branches, root_mode):
    """The plan's element values by branch and by node (it keeps them by position), made once per plan."""
    kept = plan.__dict__.get("_residual_order")
    if kept is not None and kept[0] == root_mode:
        return kept[1]
    position, branch_position = plan.position, plan.branch_position
    degree = np.bincount(plan.ppos[1:], minlength=n_nodes)[position] + 1.0  # children, and the parent branch
    degree[plan.order[0]] -= 1.0
    fixed = plan.is_open[position].copy()
    root = int(plan.order[0])
    if root_mode == 1:
        fixed[root] = True
    arrays = (np.ascontiguousarray(plan.R[branch_position]), np.ascontiguousarray(plan.L[branch_position]),
              np.ascontiguousarray(plan.zcol[branch_position]), np.ascontiguousarray(plan.C[position]),
              np.ascontiguousarray(plan.ycol[position]), fixed, degree + 2.0, root if root_mode == 0 else -1)
    plan.__dict__["_residual_order"] = (root_mode, arrays)
    return arrays


def backward_error(plan, circuit, omega, xz, xy, root_mode, root_a, root_b, pressure, flow, eta, row, run):
    """Fill ``eta[f]`` with the componentwise backward error of the solve (``pressure`` (nf, nodes), ``flow``
    (nf, branches)) at each frequency and ``row[f]`` with the row of its largest residual (2 node for a current
    law, 2 branch + 1 for a branch law), from the plan's element values and the chunk's tables, as the kernels
    used them.  ``run(first, second)`` runs two callables, perhaps at once (the kernels' ``_on_two_threads``);
    each takes half of the frequencies."""
    nf = omega.size
    R, L, zcol, C, ycol, fixed, terms, root = _node_order(plan, circuit.n_nodes, circuit.n_branches, root_mode)
    args = (omega, circuit.branch_from, circuit.branch_to, R, L, zcol, xz, C, ycol, xy, fixed, terms, root,
            root_mode, root_a, root_b, pressure, flow, eta, row)
    half = nf // 2
    if half == 0 or nf * C.size < 50_000:  # as tree_solve: a small job on one thread
        _backward_error(0, nf, *args, np.zeros(C.size, dtype=complex), np.zeros(C.size))
        return
    scratch = [(np.zeros(C.size, dtype=complex), np.zeros(C.size)) for _ in range(2)]  # one pair per thread
    run(lambda: _backward_error(0, half, *args, *scratch[0]), lambda: _backward_error(half, nf, *args, *scratch[1]))
