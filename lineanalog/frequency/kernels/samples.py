"""The flow at the sample positions of a solved circuit (:func:`flow_samples`): the branch flow plus the
boundary's share of its cell's shunt current.

Imports numba only.
"""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True, nogil=True, no_cfunc_wrapper=True)
def _samples(omega, pressure, branch_flow, sample_branch, sample_node, sample_weight, sample_c, sample_col, xs, out):
    for f in range(omega.size):
        w = omega[f]
        for j in range(sample_branch.size):
            q = branch_flow[f, sample_branch[j]]
            node = sample_node[j]
            if node >= 0:
                col = sample_col[j]
                y = complex(0.0, w * sample_c[j])
                if col >= 0:
                    y += xs[f, col]
                q += sample_weight[j] * y * pressure[f, node]
            out[f, j] = q


def flow_samples(omega, pressure, branch_flow, sample_branch, sample_node, sample_weight, sample_c, sample_col,
                 xs, out):
    """Flow at the sample positions: the branch flow plus the boundary's share of the cell's shunt current
    (jω C of the cell, plus a tabulated ``xs[:, sample_col]`` where the cell is not affine)."""
    _samples(omega, pressure, branch_flow, sample_branch, sample_node, sample_weight, sample_c, sample_col, xs, out)
    return out
