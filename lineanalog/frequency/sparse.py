"""Modified nodal analysis of any graph, loops included, with one sparse LU per frequency.

The branch flows are unknowns beside the node pressures, so no 1/(jωL) term appears; flows are scaled by a
reference impedance (:func:`reference_impedance`) so that the two blocks of unknowns have comparable sizes; the
pattern and the column order are computed once for all frequencies.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lineanalog.circuit.cells import Circuit
from lineanalog.errors import SolveError
from lineanalog.frequency.assembly import Excitation


# --- general sparse MNA -----------------------------------------------------------------------------------------
def reference_impedance(circuit: Circuit) -> float:
    """Geometric mean of the vessels' mid-length characteristic impedances: the scale of flows in MNA."""
    values = [float(v.characteristic_impedance(0.5 * v.length)) for v in circuit.network.vessels]
    return float(np.exp(np.mean(np.log(values))))


def solve_sparse(circuit: Circuit, excitation: Excitation, dtype=complex):
    """Modified nodal analysis with branch flows as unknowns, one sparse LU per frequency.  Returns (P, Q_branch).

    Unknowns are the free node pressures and the scaled branch flows Z_ref Q.  Rows: Kirchhoff's current law at
    each free node (times Z_ref) and P_from − P_to − (z / Z_ref) (Z_ref Q) = 0 for each branch.  No 1/(jωL)
    appears, so the matrix stays bounded as ω → 0 and at ω = 0 it is exactly the steady problem.  The sparsity
    pattern and a fill-reducing column order (SuperLU's COLAMD, from the first frequency) are computed once; each
    frequency then refills the values and factorises with partial pivoting.
    """
    n, nb = circuit.n_nodes, circuit.n_branches
    nf = excitation.omega.size
    z_ref = reference_impedance(circuit)
    fixed = np.zeros(n, dtype=bool)
    fixed[list(excitation.fixed)] = True
    free = np.flatnonzero(~fixed)
    column = np.full(n, -1)
    column[free] = np.arange(free.size)
    m = free.size + nb
    bf, bt = circuit.branch_from, circuit.branch_to
    b_rows = free.size + np.arange(nb)
    rows, cols, static = [], [], []
    for nodes, sign in ((bf, 1.0), (bt, -1.0)):
        keep = ~fixed[nodes]
        rows += [column[nodes[keep]], b_rows[keep]]  # KCL entry and its transpose in the branch row
        cols += [b_rows[keep], column[nodes[keep]]]
        static += [np.full(keep.sum(), sign)] * 2
    rows = np.concatenate(rows + [b_rows, column[free]])
    cols = np.concatenate(cols + [b_rows, column[free]])
    static = np.concatenate(static)
    # the pattern once: slot[i] is where COO entry i lands in the CSC data (the entries are distinct)
    pattern = sp.csc_matrix((np.arange(1, rows.size + 1, dtype=float), (rows, cols)), shape=(m, m))
    pattern.sort_indices()
    slot = np.empty(rows.size, dtype=np.int64)
    slot[pattern.data.astype(np.int64) - 1] = np.arange(rows.size)
    data = np.empty(rows.size, dtype=complex)
    values = np.empty(rows.size, dtype=complex)
    values[:static.size] = static
    n_series = static.size + nb
    pressure = np.empty((nf, n), dtype=dtype)
    branch_flow = np.empty((nf, nb), dtype=dtype)
    permutation = None
    for i in range(nf):
        values[static.size:n_series] = -excitation.series[i] / z_ref
        values[n_series:] = z_ref * excitation.shunt[i, free]
        data[slot] = values
        matrix = sp.csc_matrix((data, pattern.indices, pattern.indptr), shape=(m, m))
        rhs = np.zeros(m, dtype=complex)
        rhs[:free.size] = z_ref * excitation.injection[i, free]
        known = np.zeros(n, dtype=complex)
        for node, value in excitation.fixed.items():
            known[node] = value[i]
        rhs[free.size:] = -(known[bf] - known[bt])
        try:
            if permutation is None:
                lu = spla.splu(matrix)
                permutation = np.argsort(lu.perm_c)  # A Pc = A[:, argsort(perm_c)]
            else:
                lu = spla.splu(matrix[:, permutation], permc_spec="NATURAL")
                lu = _PermutedLU(lu, permutation)
            x = lu.solve(rhs)
        except RuntimeError as error:  # an exactly singular matrix: a resonance or an unreported degeneracy
            raise SolveError(f"the circuit matrix is singular at {excitation.omega[i] / (2 * np.pi):g} Hz "
                             f"({error}); the network resonates or has no unique solution there") from None
        pressure[i, free] = x[:free.size]
        pressure[i, fixed] = known[fixed]
        branch_flow[i] = x[free.size:] / z_ref
    return pressure, branch_flow


class _PermutedLU:
    """The LU of A[:, perm] solving A x = b: x[perm] = (A[:, perm])⁻¹ b."""

    def __init__(self, lu, permutation):
        self.lu, self.permutation = lu, permutation

    def solve(self, rhs):
        x = np.empty_like(rhs)
        x[self.permutation] = self.lu.solve(rhs)
        return x
