"""Frequency-domain solve of the lumped circuit: pressure at every node, flow in every branch, per frequency.

Two methods solve the same equations (Kirchhoff's current law at the nodes, the branch law P_from − P_to = z Q):

``tree``
    For networks without loops.  The circuit is rooted at the source and eliminated from the terminations towards
    the source: each node keeps its subtree's input admittance as a ratio ``b / a`` (projective, so an open end,
    ``a = 0``, and a closed one, ``b = 0``, are ordinary values and ω = 0 needs no special value), then pressures
    and flows are recovered from the source outwards.  This ordering is backward stable: every step combines
    quantities of one sign pattern, and it stays accurate where the nodal matrix is ill-conditioned (fine cells at
    low frequency).  Vectorised over frequency.
``sparse``
    Any graph, loops included: modified nodal analysis (MNA) with the branch flows as unknowns, so no 1/(jωL) term
    appears, flows scaled by a reference impedance, one sparse LU (SuperLU) per frequency.

``auto`` picks ``tree`` for trees and ``sparse`` otherwise.  Frequencies are processed in chunks so memory stays
bounded.  ω = 0 is solved exactly (the steady-flow limit): inductors are shorts, capacitors open; the cases it makes
indeterminate or singular are detected and reported by name before any arithmetic (:func:`check_steady`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from .boundary import Open
from .circuit import Circuit, build_circuit
from .errors import SolveError
from .network import Network

__all__ = ["solve", "SOLVERS", "assemble", "check_steady", "solve_tree", "solve_sparse", "Excitation"]

SOLVERS = ("auto", "tree", "sparse")


@dataclass
class Excitation:
    """Element values and sources of one frequency chunk, ready for a solver.

    Attributes
    ----------
    omega : (nf,) angular frequencies
    series : (nf, n_branches) branch impedances z_b
    shunt : (nf, n_nodes) node admittances to ground (cells, terminations, source impedance)
    injection : (nf, n_nodes) injected flows (only the source node is non-zero)
    fixed : dict node index -> (nf,) imposed pressures (open ends and a pressure source)
    cell_shunt : (nf, n_cells) cell shunt admittances, for the flow samples
    """

    omega: np.ndarray
    series: np.ndarray
    shunt: np.ndarray
    injection: np.ndarray
    fixed: dict
    cell_shunt: np.ndarray


def assemble(circuit: Circuit, f) -> Excitation:
    """Element values, terminations and source at frequencies ``f`` (Hz)."""
    network = circuit.network
    f = np.atleast_1d(np.asarray(f, dtype=float))
    omega = 2.0 * np.pi * f
    cell_series, cell_shunt = circuit.cell_impedances(omega)
    series = (circuit.series_map @ cell_series.T).T
    shunt = (circuit.shunt_map @ cell_shunt.T).T
    injection = np.zeros_like(shunt)
    fixed = {}
    for node, termination in network.terminations.items():
        index = circuit.node_index[node]
        if isinstance(termination, Open):
            fixed[index] = np.zeros(omega.shape, dtype=complex)
            continue
        (vessel, end), = network.vessels_at(node)
        vi = network.vessel_names.index(vessel.name)
        admittance = termination.admittance(omega, functools.partial(circuit.end_characteristic_admittance, vi, end))
        if np.any(~np.isfinite(admittance)):
            raise SolveError(f"termination at node '{node}' has an infinite admittance at "
                             f"{f[~np.isfinite(admittance)][0]:g} Hz (a zero impedance); use an open end instead")
        shunt[:, index] += admittance
    source = network.source
    root = circuit.node_index[source.node]
    amplitude = source.amplitude_at(f)
    if source.kind == "flow":
        injection[:, root] = amplitude
    elif source.impedance is None:
        fixed[root] = amplitude
    else:
        if isinstance(source.impedance, str):  # "matched": the parallel characteristic admittance of the root
            source_admittance = sum(
                circuit.end_characteristic_admittance(network.vessel_names.index(v.name), end, omega)
                for v, end in network.vessels_at(source.node))
        else:
            source_admittance = np.full(omega.shape, 1.0 / source.impedance, dtype=complex)
        shunt[:, root] += source_admittance
        injection[:, root] = amplitude * source_admittance  # Norton equivalent of P_s behind Z_s
    return Excitation(omega=omega, series=series, shunt=shunt, injection=injection, fixed=fixed,
                      cell_shunt=cell_shunt)


# --- the steady (ω = 0) case ----------------------------------------------------------------------------------
class _UnionFind:
    def __init__(self, n):
        self.parent = np.arange(n)

    def find(self, i):
        root = i
        while self.parent[root] != root:
            root = self.parent[root]
        while self.parent[i] != root:
            self.parent[i], i = root, self.parent[i]
        return root

    def union(self, i, j) -> bool:
        ri, rj = self.find(i), self.find(j)
        if ri == rj:
            return False
        self.parent[ri] = rj
        return True


def check_steady(circuit: Circuit, excitation: Excitation, index: int) -> None:
    """Refuse a steady (ω = 0) problem that has no unique solution, naming the place.

    At ω = 0 inductors are shorts and capacitors open.  Three things then go wrong: a loop of branches without
    resistance carries an indeterminate circulating flow; two fixed-pressure nodes joined without resistance are
    either shorted (infinite flow) or share flow indeterminately; and with a flow source, a network with no path to
    the reference pressure has nowhere to send the steady flow.
    """
    network = circuit.network
    z = excitation.series[index]
    shorts = _UnionFind(circuit.n_nodes)
    for b in np.flatnonzero(z == 0):
        if not shorts.union(circuit.branch_from[b], circuit.branch_to[b]):
            loop = network.vessels[circuit.branch_vessel[b]].name
            raise SolveError(f"at 0 Hz the steady flow round a loop through vessel '{loop}' is indeterminate: the loop "
                             "has no resistance (give the vessels viscous losses, or leave 0 Hz out)")
    fixed_by_group = {}
    for node in excitation.fixed:
        fixed_by_group.setdefault(shorts.find(node), []).append(node)
    for nodes in fixed_by_group.values():
        if len(nodes) > 1:
            names = [f"'{circuit.node_names[n]}'" for n in nodes]
            values = {complex(excitation.fixed[n][index]) for n in nodes}
            what = ("the imposed pressures conflict (infinite steady flow)" if len(values) > 1
                    else "the steady flow divides indeterminately between them")
            raise SolveError(f"at 0 Hz nodes {', '.join(names)} are joined by vessels without resistance and both "
                             f"have a fixed pressure: {what}; give the vessels viscous losses or leave 0 Hz out")
    grounded = bool(excitation.fixed) or np.any(excitation.shunt[index] != 0)
    if network.source.kind == "flow" and not grounded:
        ends = ", ".join(f"'{n}' ({t.kind})" for n, t in network.terminations.items()) or "none"
        raise SolveError(f"at 0 Hz the steady flow injected at '{network.source.node}' has no return path: no "
                         f"termination passes steady flow (terminations: {ends}); add a resistance, Windkessel or "
                         "open end, or leave 0 Hz out (a matched end of a vessel with viscous losses has an infinite "
                         "characteristic impedance at 0 Hz)")


# --- tree elimination -----------------------------------------------------------------------------------------
@dataclass
class _TreeOrder:
    order: np.ndarray  # nodes, source first, every node after its parent
    parent: np.ndarray
    parent_branch: np.ndarray
    parent_sign: np.ndarray  # +1 when the parent branch points parent -> child
    children: list


def tree_order(circuit: Circuit) -> _TreeOrder:
    """Breadth-first order of the circuit from the source node; raises if the circuit has a loop."""
    n = circuit.n_nodes
    if circuit.n_branches != n - 1:
        raise SolveError("the tree solver needs a network without loops; use solver='sparse'")
    rows = np.concatenate([circuit.branch_from, circuit.branch_to])
    cols = np.concatenate([circuit.branch_to, circuit.branch_from])
    ids = np.concatenate([np.arange(circuit.n_branches), np.arange(circuit.n_branches)]) + 1
    adjacency = sp.csr_matrix((ids, (rows, cols)), shape=(n, n))
    root = circuit.node_index[circuit.network.source.node]
    order, predecessors = csgraph.breadth_first_order(adjacency, root, directed=False)
    parent = predecessors.copy()
    parent[root] = -1
    parent_branch = np.full(n, -1)
    child_nodes = order[1:]
    parent_branch[child_nodes] = np.asarray(adjacency[parent[child_nodes], child_nodes]).ravel() - 1
    parent_sign = np.zeros(n, dtype=int)
    parent_sign[child_nodes] = np.where(circuit.branch_from[parent_branch[child_nodes]] == parent[child_nodes], 1, -1)
    children = [[] for _ in range(n)]
    for c in child_nodes:
        children[parent[c]].append(c)
    return _TreeOrder(order=order, parent=parent, parent_branch=parent_branch, parent_sign=parent_sign,
                      children=[np.array(c, dtype=np.int64) for c in children])


def solve_tree(circuit: Circuit, excitation: Excitation, order: _TreeOrder | None = None, dtype=complex):
    """Eliminate from the terminations towards the source, then substitute back.  Returns (P, Q_branch).

    Each node n carries (a_n, b_n) with Q_in = (b_n / a_n) P_n for its subtree.  Through a branch of impedance z,
    (a, b) becomes (a + z b, b); at a node the children's ratios add, b/a = y + Σ b_i/a_i, kept as numerator and
    denominator without division and rescaled at each step.  ``dtype`` may be ``np.clongdouble`` for an
    extended-precision reference of the same circuit.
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
        a[p] = new_a / scale
        b[p] = new_b / scale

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
    for p in order.order:
        kids = order.children[p]
        if kids.size == 0:
            continue
        through = a_through[kids]
        shorted = through == 0
        with np.errstate(divide="ignore", invalid="ignore"):  # shorted entries are replaced just below
            q = pressure[p] * (b[kids] / through)
            pressure[kids] = pressure[p] * (a[kids] / through)
        if np.any(shorted):  # ω = 0 only: a short to P = 0; its flow is what the node's balance leaves over
            q[shorted] = 0
            rest = flow_in[p] + injection[p] - shunt[p] * pressure[p] - q.sum(axis=0)
            q = np.where(shorted, rest[None, :], q)
            pressure[kids] = np.where(shorted, pressure[p] - z[order.parent_branch[kids]] * q, pressure[kids])
        flow_in[kids] = q
        branch_flow[order.parent_branch[kids]] = q * order.parent_sign[kids][:, None]
    return pressure.T, branch_flow.T


def _indeterminate_message(circuit, excitation, node, mask) -> str:
    f = excitation.omega[mask][0] / (2 * np.pi)
    return (f"at {f:g} Hz the flow below node '{circuit.node_names[node]}' divides indeterminately between "
            "branches that reach a fixed pressure without resistance; give the vessels viscous losses or leave "
            "this frequency out")


# --- general sparse MNA -----------------------------------------------------------------------------------------
def reference_impedance(circuit: Circuit) -> float:
    """Geometric mean of the vessels' mid-length characteristic impedances: the scale of flows in MNA."""
    values = [float(v.characteristic_impedance(0.5 * v.length)) for v in circuit.network.vessels]
    return float(np.exp(np.mean(np.log(values))))


def solve_sparse(circuit: Circuit, excitation: Excitation, dtype=complex):
    """Modified nodal analysis with branch flows as unknowns, one sparse LU per frequency.  Returns (P, Q_branch).

    Unknowns are the free node pressures and the scaled branch flows Z_ref Q.  Rows: Kirchhoff's current law at
    each free node (times Z_ref) and P_from − P_to − (z / Z_ref) (Z_ref Q) = 0 for each branch.  No 1/(jωL)
    appears, so the matrix stays bounded as ω → 0 and at ω = 0 it is exactly the steady problem.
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
    pressure = np.empty((nf, n), dtype=dtype)
    branch_flow = np.empty((nf, nb), dtype=dtype)
    for i in range(nf):
        values = np.concatenate([static, -excitation.series[i] / z_ref, z_ref * excitation.shunt[i, free]])
        matrix = sp.csc_matrix((values, (rows, cols)), shape=(m, m))
        rhs = np.zeros(m, dtype=complex)
        rhs[:free.size] = z_ref * excitation.injection[i, free]
        known = np.zeros(n, dtype=complex)
        for node, value in excitation.fixed.items():
            known[node] = value[i]
        rhs[free.size:] = -(known[bf] - known[bt])
        try:
            x = spla.splu(matrix).solve(rhs)
        except RuntimeError as error:  # an exactly singular matrix: a resonance or an unreported degeneracy
            raise SolveError(f"the circuit matrix is singular at {excitation.omega[i] / (2 * np.pi):g} Hz "
                             f"({error}); the network resonates or has no unique solution there") from None
        pressure[i, free] = x[:free.size]
        pressure[i, fixed] = known[fixed]
        branch_flow[i] = x[free.size:] / z_ref
    return pressure, branch_flow


# --- the entry point --------------------------------------------------------------------------------------------
def solve(network: Network, f=None, *, solver: str = "auto", shape: str | None = None, chunk_size: int = 512,
          circuit: Circuit | None = None):
    """Solve ``network`` at frequencies ``f`` (Hz; default the netlist's own).

    Parameters
    ----------
    network : Network
    f : array_like, optional
        Frequencies in Hz, any order; 0 is allowed and solved exactly.
    solver : {"auto", "tree", "sparse"}
        ``auto`` uses the tree elimination when the network has no loop.
    shape : str, optional
        Override the cell shape of every vessel (``"T"``, ``"pi"``, ``"gamma"``, ``"exact"``).
    chunk_size : int
        Frequencies per chunk; bounds the memory of the element arrays.
    circuit : Circuit, optional
        A circuit already built for this network (its discretisation is then used as is).

    Returns
    -------
    Solution

    Examples
    --------
    >>> import lineanalog
    >>> net = lineanalog.examples.load("uniform-matched")
    >>> sol = lineanalog.solve(net, f=[0.0, 5.0], shape="exact")
    >>> z0 = net.vessels[0].characteristic_impedance(0.0)
    >>> bool(abs(sol.input_impedance()[1] / z0 - 1) < 1e-12)  # exact cells on a uniform tube
    True
    """
    from .solution import Solution

    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; expected one of {', '.join(SOLVERS)}")
    f = network.frequencies if f is None else np.atleast_1d(np.asarray(f, dtype=float))
    if f.size == 0:
        raise SolveError("no frequencies to solve at")
    if np.any(~np.isfinite(f)) or np.any(f < 0):
        raise SolveError("frequencies must be finite and non-negative (Hz)")
    if circuit is None:
        circuit = build_circuit(network, float(np.max(f)), shape=shape)
    method = solver
    if method == "auto":
        method = "tree" if network.is_tree() else "sparse"
    order = tree_order(circuit) if method == "tree" else None
    nf = f.size
    pressure = np.empty((nf, circuit.n_nodes), dtype=complex)
    branch_flow = np.empty((nf, circuit.n_branches), dtype=complex)
    samples = np.empty((nf, circuit.sample_branch.size), dtype=complex)
    for start in range(0, nf, chunk_size):
        chunk = slice(start, min(start + chunk_size, nf))
        excitation = assemble(circuit, f[chunk])
        for i in np.flatnonzero(excitation.omega == 0):
            check_steady(circuit, excitation, i)
        if method == "tree":
            p, q = solve_tree(circuit, excitation, order)
        else:
            p, q = solve_sparse(circuit, excitation)
        pressure[chunk], branch_flow[chunk] = p, q
        samples[chunk] = flow_samples(circuit, excitation, p, q)
    return Solution(network=network, circuit=circuit, f=f, pressure_nodes=pressure, branch_flow=branch_flow,
                    flow_samples=samples, solver=method)


def flow_samples(circuit: Circuit, excitation: Excitation, pressure, branch_flow):
    """Flows at the sample positions: the branch flow plus the boundary's share of the cell shunt current."""
    shunt_current = (circuit.sample_weight * excitation.cell_shunt[:, circuit.sample_cell]
                     * pressure[:, np.maximum(circuit.sample_node, 0)])
    return branch_flow[:, circuit.sample_branch] + np.where(circuit.sample_node >= 0, shunt_current, 0)
