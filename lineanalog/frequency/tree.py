"""The tree elimination in numpy: vectorised over frequency, in any complex precision.

For a circuit without loops, rooted at the source: each node keeps its subtree's input admittance as a ratio
``b / a`` (projective, so an open end, ``a = 0``, and a closed one, ``b = 0``, are ordinary values and ω = 0 needs
no special value), eliminated from the terminations towards the source; pressures and flows are then substituted
back from the source outwards.  Backward stable where the nodal matrix is ill-conditioned (fine cells at low
frequency).  :func:`solve_tree` is the reference of the compiled path (:mod:`lineanalog.frequency.compiled_tree`) and,
with ``dtype=np.clongdouble``, the extended-precision reference of the accuracy tests.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from lineanalog.circuit import graph
from lineanalog.circuit.cells import Circuit
from lineanalog.errors import SolveError
from lineanalog.frequency.assembly import Excitation


# --- tree elimination -----------------------------------------------------------------------------------------
@dataclass
class _TreeOrder:
    order: np.ndarray  # nodes, source first, every node after its parent
    parent: np.ndarray
    parent_branch: np.ndarray
    parent_sign: np.ndarray  # +1 when the parent branch points parent -> child
    depth_first: np.ndarray | None = None  # the nodes in depth-first pre-order (the compiled path's positions)

    @functools.cached_property
    def children(self) -> list:
        """Children of every node, in breadth-first order (only the numpy path needs them)."""
        child_nodes = self.order[1:]
        by_parent = child_nodes[np.argsort(self.parent[child_nodes], kind="stable")]
        counts = np.bincount(self.parent[child_nodes], minlength=self.parent.size)
        return np.split(by_parent, np.cumsum(counts)[:-1])


def tree_order(circuit: Circuit) -> _TreeOrder:
    """Breadth-first order of the circuit from the source node (and its depth-first order); raises if the circuit
    has a loop (:func:`lineanalog.circuit.graph.tree_orders`)."""
    n = circuit.n_nodes
    nb = circuit.n_branches
    if nb != n - 1:
        raise SolveError("the tree solver needs a network without loops; use solver='sparse'")
    bf, bt = circuit.branch_from, circuit.branch_to
    root = circuit.node_index[circuit.network.source.node]
    walks = graph.tree_orders(n, bf, bt, root)
    if walks is None:
        raise SolveError("the tree solver needs a connected network without loops; use solver='sparse'")
    order, parent = walks.breadth_first, walks.predecessors.copy()
    parent[root] = -1
    # n - 1 branches joining n nodes: each branch joins a node to its parent, in one direction or the other
    forward = parent[bt] == bf
    parent_branch = np.full(n, -1, dtype=np.int64)
    parent_sign = np.zeros(n, dtype=np.int64)
    branches = np.arange(nb)
    parent_branch[bt[forward]] = branches[forward]
    parent_sign[bt[forward]] = 1
    parent_branch[bf[~forward]] = branches[~forward]
    parent_sign[bf[~forward]] = -1
    return _TreeOrder(order=order, parent=parent, parent_branch=parent_branch, parent_sign=parent_sign,
                      depth_first=walks.depth_first)


def solve_tree(circuit: Circuit, excitation: Excitation, order: _TreeOrder | None = None, dtype=complex):
    """Eliminate from the terminations towards the source, then substitute back.  Returns (P, Q_branch).

    Each node n carries (a_n, b_n) with Q_in = (b_n / a_n) P_n for its subtree.  Through a branch of impedance z,
    (a, b) becomes (a + z b, b); at a node the children's ratios add, b/a = y + Σ b_i/a_i, kept as numerator and
    denominator without division and rescaled at each step.  ``dtype`` may be ``np.clongdouble`` for an
    extended-precision reference of the same circuit.

    With a mean flow (``excitation.convective``) the branches are not reciprocal (Y12 ≠ Y21): branch b maps
    (P, q) at its from-node to e_f e_t (P − z q) and e_f e_t q at its to-node (:class:`lineanalog.circuit.cells.
    MeanFlowCells`).  The common factor cancels in every admittance, so the elimination is unchanged and only the
    substitution multiplies each child's pressure and flow by the factor of its parent branch.
    """
    order = order or tree_order(circuit)
    nf = excitation.omega.size
    n = circuit.n_nodes
    z = np.ascontiguousarray(excitation.series.T, dtype=dtype)  # node-major inside: rows are contiguous
    a = np.ones((n, nf), dtype=dtype)
    b = np.array(excitation.shunt.T, dtype=dtype, order="C", copy=True)  # a copy: the excitation stays intact
    root = order.order[0]
    for node in excitation.fixed:
        if node != root:  # an open end (a leaf): P = 0 is the ratio a = 0
            a[node], b[node] = 0, 1
    a_through = np.empty_like(a)
    parent, parent_branch = order.parent, order.parent_branch
    for c in order.order[:0:-1]:
        p = parent[c]
        ac = a[c] + z[parent_branch[c]] * b[c]
        a_through[c] = ac
        bc = b[c]
        new_a = a[p] * ac
        new_b = b[p] * ac + a[p] * bc
        scale = np.maximum(np.abs(new_a), np.abs(new_b))
        if np.any(scale == 0):
            raise SolveError(_indeterminate_message(circuit, excitation, p, scale == 0))
        # rescale by a power of two: exact, so no rounding enters the ratio b/a, which a lossless chain does not
        # contract (its rounding would otherwise accumulate along the chain)
        inverse = np.ldexp(np.ones_like(scale), -np.frexp(scale)[1])
        a[p] = new_a * inverse
        b[p] = new_b * inverse

    pressure = np.empty((n, nf), dtype=dtype)
    flow_in = np.empty((n, nf), dtype=dtype)  # flow arriving at each node through its parent branch
    injection = np.ascontiguousarray(excitation.injection.T, dtype=dtype)
    shunt = np.ascontiguousarray(excitation.shunt.T, dtype=dtype)
    if root in excitation.fixed:
        pressure[root] = excitation.fixed[root]
        with np.errstate(divide="ignore", invalid="ignore"):
            source_flow = pressure[root] * b[root] / a[root]
        if np.any(a[root] == 0):
            raise SolveError("the pressure source is shorted to a fixed pressure without resistance")
        flow_in[root] = source_flow - injection[root]
    else:
        if np.any(b[root] == 0):
            bad = excitation.omega[b[root] == 0][0] / (2 * np.pi)
            raise SolveError(f"at {bad:g} Hz the network presents no admittance to the source at "
                             f"'{circuit.network.source.node}' (no return path, or an exact resonance)")
        pressure[root] = injection[root] * a[root] / b[root]
        flow_in[root] = 0
    branch_flow = np.empty((circuit.n_branches, nf), dtype=dtype)
    lead = None
    if excitation.convective is not None:  # a mean flow: the branch factors, branch-major
        lead = tuple(np.ascontiguousarray(e.T, dtype=dtype) for e in excitation.convective)
    for p in order.order:
        kids = order.children[p]
        if kids.size == 0:
            continue
        through = a_through[kids]
        shorted = through == 0
        with np.errstate(divide="ignore", invalid="ignore"):  # shorted entries are replaced just below
            q = pressure[p] * (b[kids] / through)
            # P_p + P_p τ with τ = a/a' − 1 = −z b / a': small on fine cells, so the rounding of a ratio that is the
            # same at every cell of a uniform chain does not pile up (N ε) along it; the sums' rounding varies.
            # Where |τ| > 1/2 the product P_p a / a' instead: near τ = −1 (a cell far past its cut-off, a
            # near-short to ground) the sum cancels to rounding of P_p, far above the pressure a / a' of it
            tau = -(z[order.parent_branch[kids]] * b[kids]) / through
            pressure[kids] = np.where(np.abs(tau) <= 0.5, pressure[p] + pressure[p] * tau,
                                      pressure[p] * (a[kids] / through))
        if np.any(shorted):  # ω = 0 only: a short to P = 0; its flow is what the node's balance leaves over
            q[shorted] = 0
            rest = flow_in[p] + injection[p] - shunt[p] * pressure[p] - q.sum(axis=0)
            q = np.where(shorted, rest[None, :], q)
            pressure[kids] = np.where(shorted, pressure[p] - z[order.parent_branch[kids]] * q, pressure[kids])
        if lead is None:
            flow_in[kids] = q
            branch_flow[order.parent_branch[kids]] = q * order.parent_sign[kids][:, None]
        else:  # a mean flow (MeanFlowCells): the admittances b/a, so q and the ratio P_c/P_p, are those of the
            # lead-free circuit; the child's pressure and arriving flow carry the branch's lead G = e_f e_t (1/G
            # where the branch points towards the parent), the branch flow sits at the branch's boundary
            parents = order.parent_branch[kids]
            e_f, e_t = lead[0][parents], lead[1][parents]
            down = (order.parent_sign[kids] > 0)[:, None]
            gain = np.where(down, e_f * e_t, 1.0 / (e_f * e_t))
            pressure[kids] *= gain
            flow_in[kids] = q * gain
            branch_flow[parents] = np.where(down, e_f * q, -q / e_t)
    return pressure.T, branch_flow.T


def _indeterminate_message(circuit, excitation, node, mask) -> str:
    f = excitation.omega[mask][0] / (2 * np.pi)
    return (f"at {f:g} Hz the flow below node '{circuit.node_names[node]}' divides indeterminately between "
            "branches that reach a fixed pressure without resistance; give the vessels viscous losses or leave "
            "this frequency out")
