"""Conditioning: solves of fine ladders at low frequency against an extended-precision solve of the same circuit.

The plain nodal matrix with 1/(jωL) terms has a condition number growing like N²/f (matched end) or N²/f² (open
end).  The tree elimination runs from the terminations to the source and never forms that matrix; the sparse
method uses modified nodal analysis with branch flows, which has no 1/(jωL) term.  The reference is the same tree
elimination carried out in numpy's extended precision (np.clongdouble, 64-bit mantissa on x86).
"""

from __future__ import annotations

import numpy as np
import pytest

import lineanalog
from lineanalog.circuit.cells import build_circuit
from lineanalog.frequency.assembly import assemble
from lineanalog.frequency.sparse import solve_sparse
from lineanalog.frequency.tree import solve_tree
from networks import ladder

EXTENDED = np.finfo(np.longdouble).eps < 1e-18  # x86 80-bit long double; elsewhere the reference is no better


def relative_to_largest(value, reference):
    return float(np.max(np.abs(value - reference)) / np.max(np.abs(reference)))


@pytest.mark.skipif(not EXTENDED, reason="np.longdouble is not extended precision on this platform")
@pytest.mark.parametrize("end", ["matched", "open"])
@pytest.mark.parametrize("cells", [1000, 10000])
def test_tree_solver_against_extended_precision(end, cells):
    network = ladder(end, cells)
    circuit = build_circuit(network, 0.1)
    excitation = assemble(circuit, [0.1, 1.0])
    p_ref, q_ref = solve_tree(circuit, excitation, dtype=np.clongdouble)
    p, q = solve_tree(circuit, excitation)
    # 1e-12 of the largest value: the bound the project promises; measured 6e-14 at N = 1e4 (matched end)
    assert relative_to_largest(p, p_ref) < 1e-12
    assert relative_to_largest(q, q_ref) < 1e-12


@pytest.mark.skipif(not EXTENDED, reason="np.longdouble is not extended precision on this platform")
@pytest.mark.parametrize("end", ["matched", "open"])
def test_sparse_mna_against_extended_precision(end):
    network = ladder(end, 4000)
    circuit = build_circuit(network, 0.1)
    excitation = assemble(circuit, [0.1])
    p_ref, _ = solve_tree(circuit, excitation, dtype=np.clongdouble)
    p, _ = solve_sparse(circuit, excitation)
    error = relative_to_largest(p, p_ref)
    # 1e-12: MNA with branch flows avoids the N^2/f growth of the nodal form (measured 3e-15 at N = 4000)
    assert error < 1e-12, error


def nodal_solve(circuit, excitation):
    """The plain nodal form Y P = I with Y = A diag(1/z) A^T + diag(y): what the other solvers avoid."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    n, nb = circuit.n_nodes, circuit.n_branches
    incidence = sp.csr_matrix((np.r_[np.ones(nb), -np.ones(nb)],
                               (np.r_[circuit.branch_from, circuit.branch_to], np.r_[np.arange(nb), np.arange(nb)])),
                              shape=(n, nb))
    matrix = (incidence @ sp.diags(1 / excitation.series[0]) @ incidence.T + sp.diags(excitation.shunt[0])).tocsc()
    free = np.setdiff1d(np.arange(n), list(excitation.fixed))
    pressure = np.zeros((1, n), dtype=complex)
    pressure[0, free] = spla.spsolve(matrix[free][:, free], excitation.injection[0, free])
    return pressure


@pytest.mark.skipif(not EXTENDED, reason="np.longdouble is not extended precision on this platform")
def test_the_reference_detects_an_ill_conditioned_formulation():
    """The check above can fail: the nodal 1/(jωL) form misses the 1e-12 bound on the same ladder."""
    circuit = build_circuit(ladder("matched", 10000), 0.1)
    excitation = assemble(circuit, [0.1])
    p_ref, _ = solve_tree(circuit, excitation, dtype=np.clongdouble)
    error = relative_to_largest(nodal_solve(circuit, excitation), p_ref)
    assert error > 1e-10, error  # measured 1.4e-7: condition number ~ N^2/f


def test_tree_and_sparse_agree_on_every_bundled_network():
    for name in lineanalog.examples.names():
        network = lineanalog.examples.load(name)
        if not network.is_tree():
            continue
        f = np.sort(network.frequencies)[:: max(1, network.frequencies.size // 5)]
        tree = lineanalog.solve(network, f=f, solver="tree")
        sparse = lineanalog.solve(network, f=f, solver="sparse", circuit=tree.circuit)
        # 1e-11 of the largest: both are stable solves of one circuit; rounding differs in order only
        assert relative_to_largest(tree.pressure_nodes, sparse.pressure_nodes) < 1e-11, name
        assert relative_to_largest(tree.flow_samples, sparse.flow_samples) < 1e-11, name


def test_chunked_and_unchunked_solves_agree():
    network = lineanalog.examples.load("bifurcation")
    whole = lineanalog.solve(network, chunk_size=10_000)
    chunked = lineanalog.solve(network, chunk_size=7)
    # bit for bit: frequencies are independent and the arithmetic per frequency is the same
    np.testing.assert_array_equal(whole.pressure_nodes, chunked.pressure_nodes)
    np.testing.assert_array_equal(whole.flow_samples, chunked.flow_samples)
