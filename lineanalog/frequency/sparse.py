"""Modified nodal analysis of any graph, loops included, with one sparse LU per frequency.

The branch flows are unknowns beside the node pressures, so no 1/(jωL) term appears; flows are scaled by a
reference impedance (:func:`reference_impedance`) so that the two blocks of unknowns have comparable sizes; the
pattern and the column order are computed once for all frequencies.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from lineanalog.circuit.cells import Circuit
from lineanalog.errors import SolveError
from lineanalog.frequency.assembly import Excitation
from lineanalog.frequency.residual import normwise_backward_error


# --- general sparse MNA -----------------------------------------------------------------------------------------
def reference_impedance(circuit: Circuit) -> float:
    """Geometric mean of the vessels' mid-length characteristic impedances: the scale of flows in MNA.  A network
    of lumped elements only takes sqrt(ΣL / ΣC) instead, or without both the geometric mean of its resistances (1
    without any)."""
    network = circuit.network
    values = [float(v.characteristic_impedance(0.5 * v.length)) for v in network.vessels]
    if not values:  # the ladder's sqrt(L/C) as a vessel's Z0 would be (the cells' small R would pull a mean down)
        inertance, compliance = (sum(e.inertance for e in network.elements),
                                 sum(e.compliance for e in network.elements))
        if inertance > 0 and compliance > 0:
            return float(np.sqrt(inertance / compliance))
        values = [1.0 / e.conductance if e.kind == "G" else e.resistance for e in network.elements
                  if e.kind in ("R", "G", "series-RL", "parallel-RC")]
    return float(np.exp(np.mean(np.log(values)))) if values else 1.0


class MNASystem:
    """The modified nodal equations of a circuit at the frequencies of an excitation, one sparse system each.

    Unknowns are the free node pressures and the scaled branch flows Z_ref Q.  Rows: Kirchhoff's current law at
    each free node (times Z_ref) and P_from − P_to − (z / Z_ref) (Z_ref Q) = 0 for each branch.  No 1/(jωL)
    appears, so the matrix stays bounded as ω → 0 and at ω = 0 it is exactly the steady problem.  The sparsity
    pattern is laid out once; :meth:`matrix` refills its values for frequency ``i``.  With a mean flow
    (``excitation.convective``) the ±1 of the incidence become the branch factors of
    :class:`lineanalog.circuit.cells.MeanFlowCells`, so the matrix is not symmetric in structure-and-value (the
    network is not reciprocal); SuperLU's general LU with partial pivoting solves it as any other.
    """

    def __init__(self, circuit: Circuit, excitation: Excitation):
        n, nb = circuit.n_nodes, circuit.n_branches
        self.circuit, self.excitation = circuit, excitation
        self.z_ref = reference_impedance(circuit)
        fixed = np.zeros(n, dtype=bool)
        fixed[list(excitation.fixed)] = True
        self.fixed, self.free = fixed, np.flatnonzero(~fixed)
        free = self.free
        column = np.full(n, -1)
        column[free] = np.arange(free.size)
        self.size = m = free.size + nb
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
        # a mean flow's branch factors replace the static ±1 (MeanFlowCells): the branches of those entries
        self.kept_from, self.kept_to = np.flatnonzero(~fixed[bf]), np.flatnonzero(~fixed[bt])
        # the pattern once: slot[i] is where COO entry i lands in the CSC data (the entries are distinct)
        self.pattern = pattern = sp.csc_matrix((np.arange(1, rows.size + 1, dtype=float), (rows, cols)),
                                               shape=(m, m))
        pattern.sort_indices()
        self.slot = np.empty(rows.size, dtype=np.int64)
        self.slot[pattern.data.astype(np.int64) - 1] = np.arange(rows.size)
        self.values = np.empty(rows.size, dtype=complex)
        self.values[:static.size] = static
        self.n_static, self.n_series = static.size, static.size + nb

    def matrix(self, i: int) -> sp.csc_matrix:
        """The system matrix at frequency ``i`` of the excitation."""
        values, free = self.values, self.free
        if self.excitation.convective is not None:  # KCL: Q/e_f leaves, e_t Q arrives; law: e_f P_f − P_t/e_t
            e_f, e_t = (e[i] for e in self.excitation.convective)
            values[:self.n_static] = np.concatenate((1.0 / e_f[self.kept_from], e_f[self.kept_from],
                                                     -e_t[self.kept_to], -1.0 / e_t[self.kept_to]))
        values[self.n_static:self.n_series] = -self.excitation.series[i] / self.z_ref
        values[self.n_series:] = self.z_ref * self.excitation.shunt[i, free]
        data = np.empty(values.size, dtype=complex)
        data[self.slot] = values
        return sp.csc_matrix((data, self.pattern.indices, self.pattern.indptr), shape=(self.size, self.size))

    def known_pressures(self, i: int) -> np.ndarray:
        """Pressures of every node at frequency ``i``, the imposed ones set and the others zero."""
        known = np.zeros(self.circuit.n_nodes, dtype=complex)
        for node, value in self.excitation.fixed.items():
            known[node] = value[i]
        return known

    def rhs(self, i: int) -> np.ndarray:
        """The right-hand side at frequency ``i``: the injected flows and the imposed pressures' share."""
        free = self.free
        rhs = np.zeros(self.size, dtype=complex)
        rhs[:free.size] = self.z_ref * self.excitation.injection[i, free]
        known = self.known_pressures(i)
        if self.excitation.convective is not None:
            e_f, e_t = (e[i] for e in self.excitation.convective)
            rhs[free.size:] = -(e_f * known[self.circuit.branch_from] - known[self.circuit.branch_to] / e_t)
        else:
            rhs[free.size:] = -(known[self.circuit.branch_from] - known[self.circuit.branch_to])
        return rhs


def solve_sparse(circuit: Circuit, excitation: Excitation, dtype=complex):
    """Modified nodal analysis (:class:`MNASystem`) with branch flows as unknowns, one sparse LU per frequency.
    Returns (P, Q_branch).

    A fill-reducing column order (SuperLU's COLAMD, from the first frequency) is computed once; each frequency then
    refills the values and factorises with partial pivoting.
    """
    system = MNASystem(circuit, excitation)
    nf = excitation.omega.size
    free, fixed = system.free, system.fixed
    pressure = np.empty((nf, circuit.n_nodes), dtype=dtype)
    branch_flow = np.empty((nf, circuit.n_branches), dtype=dtype)
    permutation = None
    for i in range(nf):
        matrix = system.matrix(i)
        rhs = system.rhs(i)
        f_hz = excitation.omega[i] / (2 * np.pi)
        x, order = _checked_solve(matrix, rhs, permutation, f_hz)
        if order is not None:
            permutation = order
        pressure[i, free] = x[:free.size]
        pressure[i, fixed] = system.known_pressures(i)[fixed]
        branch_flow[i] = x[free.size:] / system.z_ref
    return pressure, branch_flow


BACKWARD_ERROR_LIMIT = 1e3
"""A solve is accepted when its normwise backward error ‖A x − b‖∞ / (‖A‖∞ ‖x‖∞ + ‖b‖∞) is at most this many
times √m ε (m unknowns): LU with partial pivoting is backward stable, a few √m ε in practice, so a larger value
means the factorisation lost accuracy (SuperLU with its COLAMD order returned a backward error of order one on
the circle of Willis with a 3 Pa vessel: Re Z_in < 0 at 48 of 81 frequencies of a passive network)."""


_backward_error = normwise_backward_error  # (shared with the tree path's checks: lineanalog.frequency.residual)


def _checked_solve(matrix, rhs, permutation, f_hz: float):
    """x with A x = b to rounding, and the column order to keep for later frequencies (None: keep the one given).

    First with the kept order (COLAMD from the first frequency); if the backward error exceeds
    :data:`BACKWARD_ERROR_LIMIT` √m ε, then with SuperLU's MMD on AᵀA and with the natural order, the first that is
    accurate becoming the kept order; a singular matrix, running out of memory or no accurate order is a
    :class:`SolveError` naming the frequency.
    """
    import scipy.sparse.linalg as spla  # here: it imports scipy.linalg (~0.1 s), which the tree paths never need

    limit = BACKWARD_ERROR_LIMIT * np.sqrt(matrix.shape[0]) * np.finfo(float).eps
    attempts = [permutation, "MMD_ATA", "NATURAL"] if permutation is not None else ["COLAMD", "MMD_ATA", "NATURAL"]
    worst = 0.0
    for k, attempt in enumerate(attempts):
        try:
            if isinstance(attempt, str):
                lu = spla.splu(matrix, permc_spec=attempt)
                order = np.argsort(lu.perm_c)  # A Pc = A[:, argsort(perm_c)]
            else:
                lu = _PermutedLU(spla.splu(matrix[:, attempt], permc_spec="NATURAL"), attempt)
                order = None
            x = lu.solve(rhs)
        except MemoryError:
            raise SolveError(f"the sparse LU ran out of memory at {f_hz:g} Hz ({matrix.shape[0]} unknowns, "
                             f"{matrix.nnz} non-zeros); use fewer cells (a looser tolerance) or the tree solver "
                             "where the network has no loops") from None
        except RuntimeError as error:  # an exactly singular matrix: a resonance or an unreported degeneracy
            if "malloc" in str(error).lower() or "memory" in str(error).lower():
                raise SolveError(f"the sparse LU ran out of memory at {f_hz:g} Hz ({matrix.shape[0]} unknowns); "
                                 "use fewer cells (a looser tolerance)") from None
            raise SolveError(f"the circuit matrix is singular at {f_hz:g} Hz ({error}); the network resonates or "
                             "has no unique solution there") from None
        eta = _backward_error(matrix, x, rhs)
        if eta <= limit:
            return x, order if (k > 0 or permutation is None) else None
        worst = max(worst, eta)
    raise SolveError(f"the sparse LU lost accuracy at {f_hz:g} Hz: backward error {worst:.1e} with every column "
                     f"order (COLAMD, MMD on AᵀA, natural), above {limit:.1e}; the circuit is too ill-conditioned "
                     "for double precision there")


class _PermutedLU:
    """The LU of A[:, perm] solving A x = b: x[perm] = (A[:, perm])⁻¹ b."""

    def __init__(self, lu, permutation):
        self.lu, self.permutation = lu, permutation

    def solve(self, rhs):
        x = np.empty_like(rhs)
        x[self.permutation] = self.lu.solve(rhs)
        return x
