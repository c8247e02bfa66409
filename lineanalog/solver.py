"""Frequency-domain solve of the lumped circuit: pressure at every node, flow in every branch, per frequency.

Two methods solve the same equations (Kirchhoff's current law at the nodes, the branch law P_from − P_to = z Q):

``tree``
    For networks without loops.  The circuit is rooted at the source and eliminated from the terminations towards
    the source: each node keeps its subtree's input admittance as a ratio ``b / a`` (projective, so an open end,
    ``a = 0``, and a closed one, ``b = 0``, are ordinary values and ω = 0 needs no special value), then pressures
    and flows are recovered from the source outwards.  This ordering is backward stable: every step combines
    quantities of one sign pattern, and it stays accurate where the nodal matrix is ill-conditioned (fine cells at
    low frequency).  O(cells × frequencies).  Two implementations: a compiled one (:mod:`lineanalog.kernels`,
    numba; element values formed inside the loop, frequencies in SIMD lanes, both cores) used when numba is
    installed, and the numpy one (:func:`solve_tree`, vectorised over frequency), which also runs in extended
    precision (``dtype=np.clongdouble``) as the reference of the accuracy tests.
``sparse``
    Any graph, loops included: modified nodal analysis (MNA) with the branch flows as unknowns, so no 1/(jωL) term
    appears, flows scaled by a reference impedance, one sparse LU (SuperLU) per frequency on a pattern and column
    order computed once.

``auto`` picks ``tree`` for trees and ``sparse`` otherwise.  Frequencies are processed in chunks so memory stays
bounded.  ω = 0 is solved exactly (the steady-flow limit): inductors are shorts, capacitors open; the cases it makes
indeterminate or singular are detected and reported by name before any arithmetic (:func:`check_steady`).

``solve(..., outputs="input")`` or ``outputs=[sites]`` returns a :class:`Probes` (input impedance and the chosen
sites) without making any (frequencies × nodes) array.  Set ``LINEANALOG_NO_NUMBA=1`` (or pass
``backend="numpy"``) to use the numpy path only.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import os
import sys
import threading
import weakref
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from . import memory
from .boundary import Open, Windkessel
from .circuit import Circuit, build_circuit, womersley_cell_areas, womersley_viscous_factor
from .errors import SolveError
from .network import Network

__all__ = ["solve", "SOLVERS", "BACKENDS", "assemble", "check_steady", "solve_tree", "solve_sparse", "Excitation",
           "Probes", "tree_order", "tree_plan", "compiled_available"]

SOLVERS = ("auto", "tree", "sparse")
BACKENDS = ("auto", "compiled", "numpy")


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


@dataclass
class _Boundary:
    """Terminations and source at one chunk of frequencies, as the solvers need them.

    ``nodes``/``admittance`` (nf, k): shunt admittances of the non-open terminations; ``open_nodes``: P = 0;
    ``root_mode`` 0 for an injected flow ``injection`` behind the source admittance ``source_admittance``
    (a flow source has none; a pressure source with an impedance is its Norton equivalent), 1 for an imposed
    pressure ``pressure``.
    """

    nodes: list
    admittance: np.ndarray
    open_nodes: list
    root: int
    root_mode: int
    injection: np.ndarray
    source_admittance: np.ndarray
    pressure: np.ndarray


def _boundary_layout(circuit: Circuit) -> dict:
    """What :func:`_boundary` needs of a circuit that depends neither on the frequencies nor on the terminations'
    values: per terminated node its index, the vessel and end it terminates, and that end's characteristic
    admittance when it is a constant (a lossless vessel of a plain :class:`Circuit`), else None.  The
    terminations themselves are read from the network at every solve, so a changed one is never missed."""
    network = circuit.network
    plain = type(circuit).end_characteristic_admittance is Circuit.end_characteristic_admittance
    ends = {}
    for node in network.terminations:
        (vessel, end), = network.vessels_at(node)
        constant = None
        if plain and vessel.is_lossless:  # what characteristic_admittance gives at every frequency
            s = 0.0 if end == "proximal" else vessel.length
            constant = float(np.asarray(vessel.characteristic_admittance(np.array([s])), dtype=float)[0])
        ends[node] = (circuit.node_index[node], network.vessel_names.index(vessel.name), end, constant)
    return ends


def _constant_admittance(value: float):
    return lambda omega: np.full(np.shape(omega), value, dtype=complex)


@dataclass
class _TerminalSetup:
    """What :func:`_boundary` needs of the terminations that does not depend on the frequencies: their nodes and
    names in netlist order, the open ends, the columns evaluated one by one (column, termination, vessel index,
    end, constant characteristic admittance or None) and the three-element Windkessels' columns and constants
    (R = R1 + R2, τ1 = R1R2C, τ2 = R2C, R2²C), all evaluated at once."""

    nodes: list
    names: list
    open_nodes: list
    columns: list
    wk_index: np.ndarray
    wk_constants: tuple


def _terminal_setup(circuit: Circuit, layout: dict) -> _TerminalSetup:
    network = circuit.network
    nodes, names, columns, open_nodes = [], [], [], []
    windkessels = []  # (column, r1, r2, C): evaluated together in _boundary
    for node, termination in network.terminations.items():
        known = layout.get(node)
        if known is None:  # a node terminated since the layout was made
            layout = _boundary_layout(circuit)
            known = layout[node]
        index, vi, end, constant = known
        if isinstance(termination, Open):
            open_nodes.append(index)
            continue
        if type(termination) is Windkessel:
            windkessels.append((len(nodes), termination.r1, termination.r2, termination.compliance))
        else:  # (no bound method of the circuit kept: the kept setup must not keep its circuit alive)
            columns.append((len(nodes), termination, vi, end, constant))
        nodes.append(index)
        names.append(node)
    index, r1, r2, compliance = zip(*windkessels) if windkessels else ((), (), (), ())
    r1, r2, compliance = (np.array(values, dtype=float) for values in (r1, r2, compliance))
    constants = (r1 + r2, r1 * r2 * compliance, r2 * compliance, (r2 * r2) * compliance)
    return _TerminalSetup(nodes, names, open_nodes, columns, np.array(index, dtype=np.int64), constants)


def _kept_terminal_setup(circuit: Circuit, layout: dict) -> _TerminalSetup:
    """:func:`_terminal_setup`, kept per circuit and made again when the terminations are other objects than
    those it was made from, or when one is not a frozen dataclass (whose values could change in place); a tree of
    28 Windkessels spent about 20 µs a solve making it."""
    terminations = circuit.network.terminations
    key = (layout, tuple(terminations), tuple(terminations.values()))
    kept = circuit.__dict__.get("_terminal_setup")  # kept by the circuit itself (as its cached properties are)
    if (kept is not None and kept[0][0] is layout and kept[0][1] == key[1]
            and all(old is new for old, new in zip(kept[0][2], key[2]))):
        return kept[1]  # the same objects, all frozen when they were kept
    setup = _terminal_setup(circuit, layout)
    if all(_frozen(termination) for termination in key[2]):
        circuit.__dict__["_terminal_setup"] = (key, setup)
    return setup


def _boundary(circuit: Circuit, f: np.ndarray, omega: np.ndarray, layout: dict | None = None) -> _Boundary:
    """Terminations and source at frequencies ``f`` (``layout``: the circuit's :func:`_boundary_layout`, kept by
    the compiled path's plan so that a solve does not look the vessels up again)."""
    network = circuit.network
    layout = layout or _boundary_layout(circuit)
    setup = _kept_terminal_setup(circuit, layout)
    nodes, names, open_nodes = setup.nodes, setup.names, setup.open_nodes
    admittance = np.empty((omega.size, len(nodes)), dtype=complex)
    for k, termination, vi, end, constant in setup.columns:
        end_admittance = (_constant_admittance(constant) if constant is not None
                          else functools.partial(circuit.end_characteristic_admittance, vi, end))
        admittance[:, k] = termination.admittance(omega, end_admittance)
    index = setup.wk_index
    if index.size:
        # all three-element Windkessels at once (a tree of 28 had spent 0.3 ms a solve in their own calls), in
        # real arithmetic: 1 / (R1 + R2 / (1 + jωR2C)) = (R + ω²τ1τ2 + jωR2²C) / (R² + ω²τ1²) with R = R1 + R2,
        # τ1 = R1R2C, τ2 = R2C; every term is positive, so nothing cancels (two complex divisions had cost more
        # than the elimination at 184 nodes)
        total, tau1, tau2, r2_squared_c = setup.wk_constants
        kernels = compiled_module("kernels", 16e-9 * omega.size * index.size)
        if kernels is not None:  # the same arithmetic, without (frequencies × terminations) temporaries
            kernels.windkessel_admittance(np.ascontiguousarray(omega, dtype=float), total, tau1, tau2, r2_squared_c,
                                          admittance, index)
        else:
            w2 = (omega * omega)[:, None]
            denominator = total * total + w2 * (tau1 * tau1)
            block = admittance[:, index]
            block.real = (total + w2 * (tau1 * tau2)) / denominator
            block.imag = omega[:, None] * r2_squared_c / denominator
            admittance[:, index] = block
    if not np.isfinite(admittance.view(float)).all():  # (on the float view: a third of the complex test's time)
        finite = np.isfinite(admittance)  # the first termination in netlist order, at its first such frequency
        k = int(np.flatnonzero(~finite.all(axis=0))[0])
        row = int(np.flatnonzero(~finite[:, k])[0])
        raise SolveError(f"termination at node '{names[k]}' has an infinite admittance at {f[row]:g} Hz "
                         "(a zero impedance); use an open end instead")
    source = network.source
    root = circuit.node_index[source.node]
    amplitude = np.asarray(source.amplitude_at(f), dtype=complex)
    zero = np.zeros(omega.shape, dtype=complex)
    if source.kind == "flow":
        return _Boundary(nodes, admittance, open_nodes, root, 0, amplitude, zero, zero)
    if source.impedance is None:
        return _Boundary(nodes, admittance, open_nodes, root, 1, zero, zero, amplitude)
    if isinstance(source.impedance, str):  # "matched": the parallel characteristic admittance of the root
        source_admittance = sum(
            circuit.end_characteristic_admittance(network.vessel_names.index(v.name), end, omega)
            for v, end in network.vessels_at(source.node))
    else:
        source_admittance = np.full(omega.shape, 1.0 / source.impedance, dtype=complex)
    if np.any(~np.isfinite(source_admittance)):  # the Norton form below would be inf × P_s: NaN everywhere
        raise SolveError(f"the matched source impedance at node '{source.node}' is zero at "
                         f"{f[~np.isfinite(source_admittance)][0]:g} Hz (a vessel there leaks through its wall "
                         "and has no viscous loss, so its Z0 vanishes at 0 Hz); give the source impedance as a "
                         "number, leave it out for an ideal pressure source, or leave 0 Hz out")
    # Norton equivalent of P_s behind Z_s
    return _Boundary(nodes, admittance, open_nodes, root, 0, amplitude * source_admittance,
                     source_admittance, zero)


def assemble(circuit: Circuit, f) -> Excitation:
    """Element values, terminations and source at frequencies ``f`` (Hz)."""
    f = np.atleast_1d(np.asarray(f, dtype=float))
    omega = 2.0 * np.pi * f
    cell_series, cell_shunt = circuit.cell_impedances(omega)
    series = (circuit.series_map @ cell_series.T).T
    shunt = (circuit.shunt_map @ cell_shunt.T).T
    injection = np.zeros_like(shunt)
    boundary = _boundary(circuit, f, omega)
    fixed = {index: np.zeros(omega.shape, dtype=complex) for index in boundary.open_nodes}
    for k, index in enumerate(boundary.nodes):
        shunt[:, index] += boundary.admittance[:, k]
    root = boundary.root
    if boundary.root_mode == 1:
        fixed[root] = boundary.pressure
    else:
        shunt[:, root] += boundary.source_admittance
        injection[:, root] = boundary.injection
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
    n = circuit.n_nodes
    shorts = np.flatnonzero(excitation.series[index] == 0)
    # the nodes joined by branches without impedance, in C (a lossless ladder of 1e5 cells: 100 ms as a Python
    # union-find over its branches); k branches among n nodes in c pieces close a loop exactly when k > n − c
    joined = sp.coo_matrix((np.ones(shorts.size), (circuit.branch_from[shorts], circuit.branch_to[shorts])),
                           shape=(n, n))
    pieces, group = csgraph.connected_components(joined, directed=False)
    if shorts.size > n - pieces:  # name the first branch, in branch order, that closes one
        found = _UnionFind(n)
        for b in shorts:
            if not found.union(circuit.branch_from[b], circuit.branch_to[b]):
                loop = network.vessels[circuit.branch_vessel[b]].name
                raise SolveError(f"at 0 Hz the steady flow round a loop through vessel '{loop}' is indeterminate: "
                                 "the loop has no resistance (give the vessels viscous losses, or leave 0 Hz out)")
    fixed_by_group = {}
    for node in excitation.fixed:
        fixed_by_group.setdefault(int(group[node]), []).append(node)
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

    @functools.cached_property
    def children(self) -> list:
        """Children of every node, in breadth-first order (only the numpy path needs them)."""
        child_nodes = self.order[1:]
        by_parent = child_nodes[np.argsort(self.parent[child_nodes], kind="stable")]
        counts = np.bincount(self.parent[child_nodes], minlength=self.parent.size)
        return np.split(by_parent, np.cumsum(counts)[:-1])


def tree_order(circuit: Circuit) -> _TreeOrder:
    """Breadth-first order of the circuit from the source node; raises if the circuit has a loop."""
    n = circuit.n_nodes
    nb = circuit.n_branches
    if nb != n - 1:
        raise SolveError("the tree solver needs a network without loops; use solver='sparse'")
    bf, bt = circuit.branch_from, circuit.branch_to
    adjacency = sp.coo_matrix((np.ones(2 * nb), (np.concatenate([bf, bt]), np.concatenate([bt, bf]))),
                              shape=(n, n)).tocsr()
    root = circuit.node_index[circuit.network.source.node]
    order, predecessors = csgraph.breadth_first_order(adjacency, root, directed=False)
    if order.size != n:
        raise SolveError("the tree solver needs a connected network without loops; use solver='sparse'")
    parent = predecessors.astype(np.int64)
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
    return _TreeOrder(order=order.astype(np.int64), parent=parent, parent_branch=parent_branch,
                      parent_sign=parent_sign)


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
    for p in order.order:
        kids = order.children[p]
        if kids.size == 0:
            continue
        through = a_through[kids]
        shorted = through == 0
        with np.errstate(divide="ignore", invalid="ignore"):  # shorted entries are replaced just below
            q = pressure[p] * (b[kids] / through)
            # P_p + P_p τ with τ = a/a' − 1 = −z b / a': small on fine cells, so the rounding of a ratio that is the
            # same at every cell of a uniform chain does not pile up (N ε) along it; the sums' rounding varies
            pressure[kids] = pressure[p] + pressure[p] * (-(z[order.parent_branch[kids]] * b[kids]) / through)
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


# --- the compiled tree path -------------------------------------------------------------------------------------
def compiled_available() -> bool:
    """True when the compiled kernels can run: numba importable and ``LINEANALOG_NO_NUMBA`` not set."""
    return _kernels() is not None


_KERNELS = None


def numba_allowed() -> bool:
    """False when ``LINEANALOG_NO_NUMBA`` is set (to anything but 0, false, no): the numpy/SciPy paths are used."""
    return os.environ.get("LINEANALOG_NO_NUMBA", "").strip().lower() in ("", "0", "false", "no")


def compiled_module(name: str, python_seconds: float):
    """The compiled module ``lineanalog.<name>`` when numba may be used and it pays: always once numba is loaded,
    otherwise when the Python path would take ``python_seconds`` or more, against the ~0.3 s of importing numba
    and loading cached kernels (so that a small run never pays for it).  None when it does not pay, when numba is
    missing or when ``LINEANALOG_NO_NUMBA`` is set."""
    if not numba_allowed() or ("numba" not in sys.modules and python_seconds < 0.3):
        return None
    try:
        return importlib.import_module(f"{__package__}.{name}")
    except ImportError:
        return None


def _kernels():
    global _KERNELS
    if not numba_allowed():
        return None
    if _KERNELS is None:
        try:
            from . import kernels
        except ImportError:  # numba missing: the numpy path serves
            _KERNELS = False
        else:
            _KERNELS = kernels
    return _KERNELS or None


def _worth_compiling(circuit: Circuit, n_frequencies: int) -> bool:
    """Whether ``auto`` should use the compiled kernels: always once numba is loaded; otherwise only when the numpy
    path would take longer than importing numba and loading the cached kernels (about 0.3 s here), so that a small
    ``lineanalog run`` stays well under a second.  The numpy path costs about 8 µs per node plus 5 ns per node and
    frequency (measured on the project's 2-core machine)."""
    if "numba" in sys.modules:
        return True
    return circuit.n_nodes * (8e-6 + 5e-9 * n_frequencies) > 0.3


def _womersley_columns(circuit: Circuit, womersley: np.ndarray):
    """The φ columns of the Womersley cells: a list of (density, viscosity, distinct areas), one per blood, in
    column order, and each Womersley cell's column (−1 for the others)."""
    groups, column = [], np.full(circuit.n_cells, -1, dtype=np.int64)
    vessels = circuit.network.vessels
    bloods = sorted({(vessels[i].density, vessels[i].viscosity) for i in np.unique(circuit.cell_vessel[womersley])})
    start = 0
    for density, viscosity in bloods:
        same = np.array([(v.density, v.viscosity) == (density, viscosity) for v in vessels], dtype=bool)
        cells = np.flatnonzero(womersley & same[circuit.cell_vessel])
        distinct, index = np.unique(womersley_cell_areas(circuit, cells, density), return_inverse=True)
        column[cells] = start + index
        groups.append((density, viscosity, distinct))
        start += distinct.size
    return groups, column


@dataclass
class TreePlan:
    """A tree circuit laid out for the compiled elimination, by depth-first (pre-order) position from the source.

    Per position k (node ``order[k]``, its parent at position ``ppos[k]``, joined by branch ``branch[k]`` of
    direction ``sign[k]``): the affine parts of its parent branch, z = R + jω L, and of its shunt, y = jω C;
    ``zcol``/``ycol`` the column of a tabulated correction (Womersley's viscous part, exact cells, lossy walls,
    terminations) or −1.
    """

    order: np.ndarray
    ppos: np.ndarray
    branch: np.ndarray
    sign: np.ndarray
    position: np.ndarray  # node -> position
    branch_position: np.ndarray  # branch -> position of its child end
    R: np.ndarray
    L: np.ndarray
    C: np.ndarray
    zcol: np.ndarray
    ycol: np.ndarray
    is_open: np.ndarray
    chain: np.ndarray  # position k's parent is k − 1 and has no other child: swept in one run
    stash: np.ndarray  # position k is the parent of a position other than k + 1
    srow: np.ndarray  # position -> its row of the kernels' state array, or −1 inside a run (state_rows)
    n_state: int
    n_runs: int  # runs of chains the kernels sweep (positions k with chain[k] but not chain[k + 1])
    first_run: int  # the last position of the run that leaves the source (positions 1 … first_run), or 0
    tabulated: np.ndarray  # cells with values from Circuit.cell_impedances (exact cells, lossy walls)
    z_extra: sp.csr_matrix  # (kz, n_tabulated): their series parts in the branches' corrections
    y_extra: sp.csr_matrix  # (ky, n_tabulated): their shunt parts in the nodes' (terminations have own columns)
    womersley_groups: list  # (density, viscosity, distinct areas) of the φ columns, per blood
    z_womersley: sp.csr_matrix  # (kz, n_φ): R_k φ of the Womersley cells in the branches' corrections
    ky: int
    n_terminal_columns: int  # columns 0 … n − 1 of xy: the non-open terminations, in _Boundary order
    boundary_layout: dict  # _boundary_layout
    sample_c: np.ndarray
    sample_col: np.ndarray
    samples_are_branches: bool  # T cells only: every flow sample is a branch flow, in branch order
    termination_layout: tuple = ()  # _termination_layout of the network the plan was made for (set by tree_plan)

    @functools.cached_property
    def junction_split(self) -> tuple[int, int] | None:
        """(c, J) for the two-thread back substitution of one block of frequencies (kernels._split_back) when the
        first run is too short to split: J a junction of the prefix 0 … K of positions that are each other's first
        children (the path from the source, in depth-first order), c one of J's later children.  The path 1 … J
        is substituted first, then one thread takes J + 1 … c − 1 and the other c … n − 1: the c minimising the
        path plus the larger share, if that is at most three quarters of the positions; else None."""
        ppos = self.ppos
        n = ppos.size
        if n < 3:
            return None
        breaks = np.flatnonzero(ppos[1:] != np.arange(n - 1))
        prefix_end = int(breaks[0]) if breaks.size else n - 1  # positions 0 … prefix_end follow one another
        later = np.flatnonzero((ppos >= 0) & (ppos <= prefix_end) & (np.arange(n) != ppos + 1))
        if later.size == 0:
            return None
        larger = ppos[later] + np.maximum(later - 1 - ppos[later], n - later)
        best = int(np.argmin(larger))
        if larger[best] > 0.75 * n:
            return None
        return int(later[best]), int(ppos[later[best]])

    @functools.cached_property
    def forward_split(self) -> tuple[int, int, np.ndarray, int] | None:
        """(c, J, deferred, saving) for the two-thread forward sweep of one block of frequencies
        (kernels._split_forward): c a later child of the junction J.  One thread sweeps c … n − 1 (c's subtree,
        J's later children and what follows J's subtree, none of which adds into a row of J + 1 … c − 1), the
        other J + 1 … c − 1 but for the additions of J's children there into J, which are ``deferred`` (in
        descending order) until both are done; then J … 1 as usual.  Each row receives its additions in the
        order of one thread, so the bits are the same.  The (c, J) of least J + max(n − c, c − 1 − J); None
        without a junction.

        ``saving`` is what that saves against one thread in affine positions (R-L-C steps, about 7 ns each for
        one block): the positions saved, three times over where at least half the branches have a tabulated
        correction (Womersley's φ, an exact cell: about 21 ns a position), for kernels.FORWARD_SPLIT_WORK to
        weigh against the cost of going to two threads."""
        ppos = self.ppos
        n = ppos.size
        k = np.arange(1, n)
        later = k[ppos[1:] != k - 1]  # a junction's children after its first (which is at J + 1)
        if later.size == 0:
            return None
        junction = ppos[later]
        cost = junction + np.maximum(n - later, later - 1 - junction)
        best = int(np.argmin(cost))
        c, j = int(later[best]), int(junction[best])
        deferred = (np.flatnonzero(ppos[j + 1:c] == j) + j + 1)[::-1].astype(np.int64)
        weight = 3 if 2 * np.count_nonzero(self.zcol >= 0) >= n else 1
        return c, j, deferred, weight * int(n - 1 - cost[best])

    @functools.cached_property
    def state_position(self) -> np.ndarray:
        """The position of each row of the kernels' state array (``srow[state_position[s]] == s``)."""
        return np.flatnonzero(self.srow >= 0)


_PLANS: dict = {}


def _termination_layout(circuit: Circuit) -> tuple:
    """The source node (the plan's order starts there), which nodes are terminated and which of them open: what
    a plan's order, columns and open ends were made for."""
    network = circuit.network
    return (network.source.node,) + tuple((node, isinstance(termination, Open))
                                          for node, termination in network.terminations.items())


def tree_plan(circuit: Circuit, order: _TreeOrder | None = None) -> TreePlan:
    """The :class:`TreePlan` of a tree circuit, made once per circuit and kept while the circuit lives, and made
    again when its network's source moves or its terminations move or change between open and not (their values
    are read at every solve; switching back and forth between two such layouts makes the plan again each
    time).  The vessels themselves are the circuit's: a network with other vessels needs a new circuit."""
    key = id(circuit)
    cached = _PLANS.get(key)
    ends = _termination_layout(circuit)
    if cached is not None and cached[0]() is circuit and cached[1].termination_layout == ends:
        return cached[1]
    order = order or tree_order(circuit)
    plan = _make_plan(circuit, order)
    plan.termination_layout = ends
    if cached is None or cached[0]() is not circuit:  # one finalizer per circuit, however often its plan is made
        weakref.finalize(circuit, _PLANS.pop, key, None)
    _PLANS[key] = (weakref.ref(circuit), plan)
    return plan


def _make_plan(circuit: Circuit, tree: _TreeOrder) -> TreePlan:
    n, nb = circuit.n_nodes, circuit.n_branches
    # depth-first (pre-)order: every node after its parent, as in the breadth-first order, and each chain of
    # single-child nodes (the cells of a vessel) at consecutive positions, which the kernels sweep as one run
    # with its state held in a few registers' worth of scratch instead of a row per node
    bf, bt = circuit.branch_from, circuit.branch_to
    adjacency = sp.coo_matrix((np.ones(2 * nb), (np.concatenate([bf, bt]), np.concatenate([bt, bf]))),
                              shape=(n, n)).tocsr()
    order = csgraph.depth_first_order(adjacency, int(tree.order[0]), directed=False,
                                      return_predecessors=False).astype(np.int64)
    position = np.empty(n, dtype=np.int64)
    position[order] = np.arange(n)
    branch = tree.parent_branch[order].copy()
    branch[0] = 0  # the source has no parent branch; never read
    ppos = np.full(n, -1, dtype=np.int64)
    ppos[1:] = position[tree.parent[order[1:]]]
    sign = tree.parent_sign[order].astype(float)
    branch_position = np.empty(nb, dtype=np.int64)
    branch_position[tree.parent_branch[order[1:]]] = np.arange(1, n)

    kinds = circuit.cell_kinds()
    inductive = kinds.series_affine | kinds.womersley  # jω L_k in the loop; Womersley's R_k φ is tabulated
    R = np.zeros(n)
    L = np.zeros(n)
    R[1:] = (circuit.series_map[:, kinds.series_affine] @ circuit.cell_resistance[kinds.series_affine])[branch[1:]]
    L[1:] = (circuit.series_map[:, inductive] @ circuit.cell_inertance[inductive])[branch[1:]]
    C = (circuit.shunt_map[:, kinds.shunt_affine] @ circuit.cell_compliance[kinds.shunt_affine])[order]

    tabulated = np.flatnonzero(kinds.tabulated)
    series_tabulated = ~inductive[tabulated]  # of those, the cells whose series value is tabulated too
    series_rest = (circuit.series_map[:, tabulated] @ sp.diags(series_tabulated.astype(float))).tocsr()
    shunt_rest = (circuit.shunt_map[:, tabulated] @ sp.diags((~kinds.shunt_affine[tabulated]).astype(float))).tocsr()
    series_rest.eliminate_zeros()
    shunt_rest.eliminate_zeros()
    womersley_groups, phi_column = _womersley_columns(circuit, kinds.womersley)
    wom = np.flatnonzero(kinds.womersley)
    n_phi = sum(group[2].size for group in womersley_groups)
    to_phi = sp.csr_matrix((circuit.cell_resistance[wom], (wom, phi_column[wom])), shape=(circuit.n_cells, n_phi))
    series_womersley = (circuit.series_map @ to_phi).tocsr()  # (branches, n_φ): Σ w R_k per branch and area
    z_rows = np.flatnonzero(np.diff(series_rest.indptr) + np.diff(series_womersley.indptr))
    zcol_branch = np.full(nb, -1, dtype=np.int64)
    zcol_branch[z_rows] = np.arange(z_rows.size)
    zcol = zcol_branch[branch]
    zcol[0] = -1
    network = circuit.network
    terminals = [circuit.node_index[node] for node, t in network.terminations.items() if not isinstance(t, Open)]
    open_nodes = [circuit.node_index[node] for node, t in network.terminations.items() if isinstance(t, Open)]
    y_cell_rows = np.flatnonzero(np.diff(shunt_rest.indptr))
    # the terminations' columns first, in _Boundary order: their admittances are then the table's first columns
    # as they come (the whole table, without a zeroed table and a scattered sum, when no cell adds to it)
    terminal_rows = np.asarray(terminals, dtype=np.int64)
    y_rows = np.concatenate([terminal_rows, np.setdiff1d(y_cell_rows, terminal_rows)])
    ycol_node = np.full(n, -1, dtype=np.int64)
    ycol_node[y_rows] = np.arange(y_rows.size)
    # the cells' part of the y corrections, as a (ky, n_tabulated) map
    y_extra = sp.csr_matrix((np.ones(y_cell_rows.size), (ycol_node[y_cell_rows], np.arange(y_cell_rows.size))),
                            shape=(y_rows.size, y_cell_rows.size)) @ shunt_rest[y_cell_rows]
    is_open = np.zeros(n, dtype=np.bool_)
    is_open[position[open_nodes]] = True
    # chain[k]: the parent of position k is position k − 1, k is its only child and it is not an open end
    n_children = np.bincount(ppos[1:], minlength=n)
    chain = np.zeros(n, dtype=np.bool_)
    chain[1:] = (ppos[1:] == np.arange(n - 1)) & (n_children[ppos[1:]] == 1) & ~is_open[ppos[1:]]
    # stash[k]: a child of k sits elsewhere than at k + 1, so the back substitution keeps P_k in k's row
    stash = np.zeros(n, dtype=np.bool_)
    far = np.flatnonzero(ppos[1:] != np.arange(n - 1)) + 1
    stash[ppos[far]] = True
    srow, n_state = state_rows(ppos, chain)

    sample_cell = circuit.sample_cell
    sample_affine = kinds.shunt_affine[sample_cell] if sample_cell.size else np.zeros(0, dtype=bool)
    tabulated_column = np.full(circuit.n_cells, -1, dtype=np.int64)
    tabulated_column[tabulated] = np.arange(tabulated.size)
    samples_are_branches = bool(np.all(circuit.sample_node < 0)
                                and np.array_equal(circuit.sample_branch, np.arange(nb)))
    return TreePlan(order=order, ppos=ppos, branch=branch, sign=sign, position=position,
                    branch_position=branch_position, R=R, L=L, C=np.ascontiguousarray(C), zcol=zcol,
                    ycol=ycol_node[order], is_open=is_open, chain=chain, stash=stash,
                    srow=srow, n_state=n_state, n_runs=int(np.count_nonzero(chain & ~np.append(chain[1:], False))),
                    first_run=int(np.argmin(np.append(chain[1:], False))),
                    tabulated=tabulated, z_extra=series_rest[z_rows], y_extra=y_extra.tocsr(), ky=int(y_rows.size),
                    womersley_groups=womersley_groups, z_womersley=series_womersley[z_rows],
                    n_terminal_columns=terminal_rows.size,
                    boundary_layout=_boundary_layout(circuit),
                    sample_c=np.where(sample_affine, circuit.cell_compliance[sample_cell], 0.0),
                    sample_col=np.where(sample_affine, -1, tabulated_column[sample_cell]),
                    samples_are_branches=samples_are_branches)


def state_rows(ppos: np.ndarray, chain: np.ndarray) -> tuple[np.ndarray, int]:
    """The positions whose (a, b) the compiled forward sweep keeps in a row of its own, numbered: the source,
    the leaves, every position that is not inside a run (``chain`` false) and the parents of those.  Inside a
    run the state is carried from cell to cell, so a vessel's cells need no state rows and the per-position
    scratch holds only what the back substitution reads (w = b / a').

    Returns ``(srow, n_state)``: ``srow[k]`` the row of position k, or −1.
    """
    n = ppos.size
    needed = np.zeros(n, dtype=bool)
    needed[0] = True
    needed[np.bincount(ppos[1:], minlength=n) == 0] = True  # leaves
    outside = np.flatnonzero(~chain[1:]) + 1
    needed[outside] = True
    needed[ppos[outside]] = True
    srow = np.full(n, -1, dtype=np.int64)
    srow[needed] = np.arange(int(needed.sum()))
    return srow, int(needed.sum())


def _plan_tables(circuit: Circuit, plan: TreePlan, f: np.ndarray, omega: np.ndarray):
    """Tabulated corrections of one chunk: (xz (nf, kz), xy (nf, ky), cell shunts of the tabulated cells
    (nf, n_tabulated), boundary).  Womersley's viscous part enters xz as R_k φ from one φ per distinct area."""
    nf = omega.size
    boundary = _boundary(circuit, f, omega, plan.boundary_layout)
    n_terminal = plan.n_terminal_columns
    if boundary.admittance.shape[1] != n_terminal:  # tree_plan makes a new plan when they change
        raise AssertionError("the plan was made for other terminations")
    if plan.ky == n_terminal:  # (0 + y) + a = y + a: the same bits as a zeroed table with both added
        # the boundary's own array, copied only if cells add to it below (the boundary keeps its values)
        xy = boundary.admittance if not plan.y_extra.nnz else boundary.admittance.copy()
    else:
        xy = np.zeros((nf, plan.ky), dtype=complex)
        xy[:, :n_terminal] = boundary.admittance
    compiled = plan.womersley_groups and compiled_module("bessel_ratio", 1e-6 * nf * plan.z_womersley.shape[1])
    if compiled:  # one compiled pass per frequency, which writes every row: no zeros, and a kept buffer
        if plan.z_womersley.shape[0] != plan.z_extra.shape[0]:  # every row written: the two maps share their rows
            raise AssertionError("the Womersley map and the tabulated map must have the same rows")
        xz = _kept_table(nf, plan.z_extra.shape[0])
        compiled.add_viscous_corrections(omega, plan.womersley_groups, plan.z_womersley, xz, assign=True)
    else:
        xz = np.zeros((nf, plan.z_extra.shape[0]), dtype=complex)
    if plan.womersley_groups and not compiled:
        phi = np.concatenate([womersley_viscous_factor(omega, areas, density, viscosity)
                              for density, viscosity, areas in plan.womersley_groups], axis=1)
        xz += (plan.z_womersley @ phi.T).T
    if plan.tabulated.size:
        cell_series, cell_shunt = circuit.cell_impedances(omega, plan.tabulated)
        cell_shunt = np.ascontiguousarray(cell_shunt)
        if plan.z_extra.nnz:
            xz += (plan.z_extra @ cell_series.T).T
        if plan.y_extra.nnz:
            xy += (plan.y_extra @ cell_shunt.T).T
    else:
        cell_shunt = np.zeros((nf, 0), dtype=complex)
    return xz, xy, cell_shunt, boundary


_kept_tables = threading.local()


def _kept_table(rows: int, columns: int) -> np.ndarray:
    """An uninitialised (rows, columns) complex table for the Womersley corrections of a chunk, from a buffer kept
    for the calling thread's next chunk or solve: a fresh one of 16 MiB faulted in every page again each chunk,
    2.6 ms of a 96-frequency chunk of the 55-artery tree at 1e4 cells (about 25 ms of a solve at F = 1000).
    Kept per thread (solves in different threads at once must not share it), only the last shape, up to
    :data:`CHUNK_BYTES` × 4."""
    kept = getattr(_kept_tables, "buffer", None)
    if kept is None or kept.shape[1] != columns or kept.shape[0] < rows:
        kept = np.empty((rows, columns), dtype=complex)
        _kept_tables.buffer = kept if kept.nbytes <= 4 * CHUNK_BYTES else None
    return kept[:rows]


memory.register_release(lambda: setattr(_kept_tables, "buffer", None))


def _steady_excitation(circuit: Circuit, plan: TreePlan) -> Excitation:
    """What :func:`check_steady` reads of the excitation at 0 Hz, from the plan's element values: the branch
    impedances R + tabulated part (ωL = 0), the node admittances (ωC = 0, plus terminations, tabulated cells
    and the source's admittance) and the fixed pressures; :func:`assemble` would evaluate every cell (the
    lossless ladder of 1e5 cells: about 5 ms)."""
    zero = np.zeros(1)
    xz, xy, _, boundary = _plan_tables(circuit, plan, zero, zero)
    positions = np.arange(1, plan.ppos.size)
    series = np.zeros((1, circuit.n_branches), dtype=complex)
    z = plan.R[positions].astype(complex)
    tabulated = plan.zcol[positions] >= 0
    z[tabulated] += xz[0, plan.zcol[positions[tabulated]]]
    series[0, plan.branch[positions]] = z
    shunt = np.zeros((1, circuit.n_nodes), dtype=complex)
    with_column = plan.ycol >= 0
    shunt[0, plan.order[with_column]] = xy[0, plan.ycol[with_column]]
    fixed = {index: np.zeros(1, dtype=complex) for index in boundary.open_nodes}
    if boundary.root_mode == 1:
        fixed[boundary.root] = boundary.pressure
    else:
        shunt[0, boundary.root] += boundary.source_admittance[0]
    return Excitation(omega=zero, series=series, shunt=shunt, injection=np.zeros_like(shunt), fixed=fixed,
                      cell_shunt=np.zeros((1, 0), dtype=complex))


def _frozen(value) -> bool:
    return dataclasses.is_dataclass(value) and value.__dataclass_params__.frozen


def _check_steady_once(circuit: Circuit, plan: TreePlan) -> None:
    """:func:`check_steady` at 0 Hz, made again only when the terminations or the source are other objects than
    at the last check that passed (frozen dataclasses, as all of lineanalog's are, so the same objects have the
    same values; other classes are checked every time; the plan holds them, so their ids are not reused):
    3.5 ms a solve on a ladder of 1e5 cells otherwise."""
    network = circuit.network
    key = (tuple(network.terminations), tuple(network.terminations.values()), network.source)
    if not all(_frozen(part) for part in key[1] + (key[2],)):  # a user's class whose values may change in place
        check_steady(circuit, _steady_excitation(circuit, plan), 0)
        return
    known = getattr(plan, "_steady_passed", None)
    if (known is not None and known[0] == key[0] and known[2] is key[2]
            and all(old is new for old, new in zip(known[1], key[1]))):
        return
    check_steady(circuit, _steady_excitation(circuit, plan), 0)
    plan._steady_passed = key


def _compiled_tree(kernels, circuit, plan, f, chunk_size, full, out_p, out_q, out_zin, p_sel=None, q_sel=None,
                   q_sign=None, samples=None):
    """Fill the outputs for all ``f`` with the compiled elimination, chunk by chunk; frequencies the kernel
    declines (ω = 0 degeneracies) are solved by :func:`solve_tree`, which treats or names them."""
    nf = f.size
    for start in range(0, nf, chunk_size):
        chunk = slice(start, min(start + chunk_size, nf))
        fc = f[chunk]
        omega = 2.0 * np.pi * fc
        if np.any(omega == 0):  # the same element values at every 0 Hz: checked once
            _check_steady_once(circuit, plan)
        xz, xy, cell_shunt, boundary = _plan_tables(circuit, plan, fc, omega)
        root_a = boundary.pressure if boundary.root_mode == 1 else boundary.injection
        status = kernels.tree_solve(plan, omega, xz, xy, boundary.root_mode, np.ascontiguousarray(root_a),
                                    np.ascontiguousarray(boundary.source_admittance), out_p[chunk], out_q[chunk],
                                    out_zin[chunk], full=full, p_sel=p_sel, q_sel=q_sel, q_sign=q_sign)
        redo = np.flatnonzero(status)
        if redo.size:
            excitation = assemble(circuit, fc[redo])
            p, q = solve_tree(circuit, excitation)
            rows = start + redo
            if full:
                out_p[rows], out_q[rows] = p, q
            else:
                nodes = plan.order[p_sel] if p_sel is not None else np.zeros(0, dtype=np.int64)
                branches = plan.branch[q_sel] if q_sel is not None else np.zeros(0, dtype=np.int64)
                out_p[rows] = p[:, nodes]
                out_q[rows] = q[:, branches]  # q_sign turns the kernel's parent → child flows into these
            out_zin[rows] = _input_impedance(circuit, excitation, p, q)
        if samples is not None and not plan.samples_are_branches:
            kernels.flow_samples(omega, out_p[chunk], out_q[chunk], circuit.sample_branch, circuit.sample_node,
                                 circuit.sample_weight, plan.sample_c, plan.sample_col, cell_shunt, samples[chunk])
        # else this chunk's tables live on while the next chunk's are made: twice the memory (and 20–27 % of a
        # chunk more for the boundary's arrays on the 56-artery tree, found in review)
        del xz, xy, cell_shunt, boundary, root_a, status


def _input_impedance(circuit, excitation, p, q):
    from .solution import Solution

    samples = flow_samples(circuit, excitation, p, q)
    return Solution(network=circuit.network, circuit=circuit, f=excitation.omega / (2 * np.pi), pressure_nodes=p,
                    branch_flow=q, flow_samples=samples, solver="tree").input_impedance()


# --- only what is asked for ------------------------------------------------------------------------------------
@dataclass
class Probes:
    """What a solve with ``outputs="input"`` or a list of sites returns: no (frequencies × nodes) array is made.

    Attributes
    ----------
    network, circuit, f, solver :
        As in :class:`~lineanalog.solution.Solution`.
    sites : list
        The sites asked for: node names (``"name"``), and ``(vessel name, s)`` pairs (s in m from the proximal end).
    pressures : dict
        Site → pressure (nf,), Pa.  Node sites and vessel sites.
    flows : dict
        ``(vessel, s)`` → flow (nf,), m³/s, positive distally (vessel sites only).
    """

    network: Network
    circuit: Circuit
    f: np.ndarray
    solver: str
    sites: list
    pressures: dict
    flows: dict
    _input_impedance: np.ndarray = field(repr=False)
    source_pressure: np.ndarray = field(repr=False)
    metadata: dict = field(default_factory=dict)

    @property
    def omega(self) -> np.ndarray:
        return 2.0 * np.pi * self.f

    def input_impedance(self) -> np.ndarray:
        """Input impedance Z_in(ω) at the source node (Pa·s/m³), inf where no flow enters."""
        return self._input_impedance

    def source_flow(self) -> np.ndarray:
        """Flow from the source node into the network, (nf,)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            q = self.source_pressure / self._input_impedance
        return np.where(np.isinf(self._input_impedance), 0, q)

    def node_pressure(self, node: str) -> np.ndarray:
        """Pressure at a node asked for (the source node is always there)."""
        if node == self.network.source.node:
            return self.source_pressure
        return self._site(self.pressures, node)

    def pressure(self, vessel: str, s: float) -> np.ndarray:
        return self._site(self.pressures, (vessel, float(s)))

    def flow(self, vessel: str, s: float) -> np.ndarray:
        return self._site(self.flows, (vessel, float(s)))

    def _site(self, table, key):
        if key not in table:
            raise KeyError(f"{key!r} was not among the sites solved for ({', '.join(map(repr, self.sites))}); "
                           "pass it in outputs=")
        return table[key]


def _parse_sites(circuit: Circuit, outputs) -> tuple[list, list, list]:
    """(sites, node sites as circuit nodes, vessel sites as (vessel, s, pressure rule, flow rule)).

    A rule is a list of (weight, kind, index, extra): kind "p" (pressure at a circuit node) or "q" (flow sample j,
    built from the branch flow and the cell shunt share), linear interpolation as in :class:`Solution`.
    """
    if isinstance(outputs, str):
        outputs = []
    sites, nodes, vessels = [], [], []
    for site in outputs:
        if isinstance(site, str):
            if site not in circuit.node_index:
                raise ValueError(f"unknown node {site!r} in outputs (a network or circuit node name)")
            sites.append(site)
            nodes.append((site, circuit.node_index[site]))
            continue
        try:
            name, s = site
            s = float(s)
        except (TypeError, ValueError):
            raise ValueError(f"a site is a node name or a (vessel, s) pair; got {site!r}") from None
        if name not in circuit.network.vessel_names:
            raise ValueError(f"unknown vessel {name!r} in outputs")
        vessel = circuit.network.vessel(name)
        if not 0 <= s <= vessel.length * (1 + 1e-12):
            raise ValueError(f"s must lie in [0, {vessel.length:g}] m along vessel '{name}'")
        layout = circuit.layout(name)
        sites.append((name, s))
        vessels.append(((name, s), _bracket(layout.pressure_positions, s, layout.pressure_nodes),
                        _bracket(layout.flow_positions, s, np.arange(layout.flow_samples.start,
                                                                     layout.flow_samples.stop))))
    return sites, nodes, vessels


def _bracket(positions, s, indices):
    """[(weight, index)] of the linear interpolation at s (np.interp's rule: the last interval is closed)."""
    i = int(np.clip(np.searchsorted(positions, s, side="right") - 1, 0, positions.size - 2))
    h = positions[i + 1] - positions[i]
    w = (s - positions[i]) / h if h > 0 else 0.0
    w = min(max(w, 0.0), 1.0)
    return [(1.0 - w, int(indices[i])), (w, int(indices[i + 1]))]


def _probes(circuit, plan, f, outputs, chunk_size, kernels, method, network):
    """Solve for the input impedance and the sites only."""
    sites, node_sites, vessel_sites = _parse_sites(circuit, outputs)
    source_node = circuit.node_index[network.source.node]
    if sites:
        need_nodes = [index for _, index in node_sites]
        need_samples = []
        for _, p_rule, q_rule in vessel_sites:
            need_nodes += [index for _, index in p_rule]
            need_samples += [j for _, j in q_rule]
        need_samples = np.unique(np.asarray(need_samples, dtype=np.int64))
        sample_nodes = circuit.sample_node[need_samples]
        need_nodes = np.unique(np.concatenate([np.asarray(need_nodes, dtype=np.int64),
                                               sample_nodes[sample_nodes >= 0], [source_node]]))
        need_branches = np.unique(circuit.sample_branch[need_samples])
    else:  # the input impedance only (and the source's pressure, which comes with it)
        need_nodes = np.array([source_node], dtype=np.int64)
        need_samples = need_branches = np.zeros(0, dtype=np.int64)
    nf = f.size
    p_cols = {int(n): k for k, n in enumerate(need_nodes)}
    q_cols = {int(b): k for k, b in enumerate(need_branches)}
    out_p = np.empty((nf, need_nodes.size), dtype=complex)
    out_q = np.empty((nf, need_branches.size), dtype=complex)
    zin = np.empty(nf, dtype=complex)
    if kernels is not None and method == "tree":
        _compiled_tree(kernels, circuit, plan, f, chunk_size, False, out_p, out_q, zin,
                       p_sel=plan.position[need_nodes], q_sel=plan.branch_position[need_branches],
                       q_sign=plan.sign[plan.branch_position[need_branches]])
    shunt_sample = np.zeros((nf, need_samples.size), dtype=complex)
    shunt_affine = circuit.cell_kinds().shunt_affine if need_samples.size else None  # O(cells): only for sites
    for start in range(0, nf, chunk_size):
        chunk = slice(start, min(start + chunk_size, nf))
        if kernels is None or method != "tree":
            excitation = assemble(circuit, f[chunk])
            for i in np.flatnonzero(excitation.omega == 0):
                check_steady(circuit, excitation, i)
            p, q = (solve_tree(circuit, excitation) if method == "tree" else solve_sparse(circuit, excitation))
            out_p[chunk], out_q[chunk] = p[:, need_nodes], q[:, need_branches]
            zin[chunk] = _input_impedance(circuit, excitation, p, q)
        if need_samples.size:
            omega = 2 * np.pi * f[chunk]
            cells = circuit.sample_cell[need_samples]
            shunt_sample[chunk] = 1j * omega[:, None] * circuit.cell_compliance[cells]
            tabulated = ~shunt_affine[cells]
            if np.any(tabulated):  # a lossy wall or exact cell at a site: its shunt from the loss models
                _, cell_shunt = circuit.cell_impedances(omega, cells[tabulated])
                shunt_sample[chunk, tabulated] = cell_shunt
    sample_flow = {}
    for k, j in enumerate(need_samples):
        q = out_q[:, q_cols[int(circuit.sample_branch[j])]].copy()
        node = circuit.sample_node[j]
        if node >= 0:
            q += circuit.sample_weight[j] * shunt_sample[:, k] * out_p[:, p_cols[int(node)]]
        sample_flow[int(j)] = q
    pressures = {name: out_p[:, p_cols[index]].copy() for name, index in node_sites}
    flows = {}
    for key, p_rule, q_rule in vessel_sites:
        pressures[key] = sum(w * out_p[:, p_cols[index]] for w, index in p_rule)
        flows[key] = sum(w * sample_flow[j] for w, j in q_rule)
    source = out_p[:, p_cols[circuit.node_index[network.source.node]]].copy()
    return Probes(network=network, circuit=circuit, f=f, solver=method, sites=sites, pressures=pressures,
                  flows=flows, _input_impedance=zin, source_pressure=source,
                  metadata={"backend": "compiled" if kernels is not None and method == "tree" else "numpy"})


# --- the entry point --------------------------------------------------------------------------------------------
def solve(network: Network, f=None, *, solver: str = "auto", shape: str | None = None, chunk_size: int | None = None,
          circuit: Circuit | None = None, outputs="all", backend: str = "auto", out=None):
    """Solve ``network`` at frequencies ``f`` (Hz; default the netlist's own).

    Parameters
    ----------
    network : Network
    f : array_like, optional
        Frequencies in Hz, any order; 0 is allowed and solved exactly.
    solver : {"auto", "tree", "sparse"}
        ``auto`` uses the tree elimination when the network has no loop, else the sparse MNA solve.
    shape : str, optional
        Override the cell shape of every vessel (``"T"``, ``"pi"``, ``"gamma"``, ``"exact"``).
    chunk_size : int, optional
        Frequencies per chunk; bounds the memory of the element tables and of the numpy path's work arrays.
        Default (:func:`chunk_length`): on the compiled tree path, as many as keep the per-chunk tables within
        about 16 MiB (but at least 32 frequencies, two blocks of lanes); on the numpy and sparse paths, 512.
    circuit : Circuit, optional
        A circuit already built for this network (its discretisation is then used as is).
    outputs : "all", "input" or list of sites
        ``"all"`` (default) returns a :class:`~lineanalog.solution.Solution` with every node and branch.
        ``"input"`` returns a :class:`Probes` with the input impedance and the source pressure only; a list of
        sites (node names and ``(vessel, s)`` pairs, s in m) adds the pressure (and, along vessels, the flow)
        there.  Neither makes a (frequencies × nodes) array.
    backend : {"auto", "compiled", "numpy"}
        The tree solver's implementation: ``auto`` uses the compiled kernels when numba is installed (and
        ``LINEANALOG_NO_NUMBA`` is not set); ``compiled`` insists on them.  The sparse solver is numpy/SciPy.
    out : Solution, optional
        A previous Solution of the same circuit and number of frequencies whose arrays are overwritten and reused
        (a fresh large allocation is slow: every page faults on first touch).  ``out`` then shares them.  Without
        it, arrays of 1 MiB and more come from :mod:`lineanalog.memory`'s pool, which reuses the memory of
        results no longer referenced anywhere: the memory of a dropped result stays with the pool (up to 512 MiB
        in all) until a later solve takes it or :func:`lineanalog.memory.release` gives it back.

    Returns
    -------
    Solution or Probes

    Examples
    --------
    >>> import lineanalog
    >>> net = lineanalog.examples.load("uniform-matched")
    >>> sol = lineanalog.solve(net, f=[0.0, 5.0], shape="exact")
    >>> z0 = net.vessels[0].characteristic_impedance(0.0)
    >>> bool(abs(sol.input_impedance()[1] / z0 - 1) < 1e-12)  # exact cells on a uniform tube
    True
    >>> probes = lineanalog.solve(net, f=[5.0], shape="exact", outputs=["out", ("tube", 0.1)])
    >>> bool(abs(probes.input_impedance()[0] / z0 - 1) < 1e-12)
    True
    """
    from .solution import Solution

    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; expected one of {', '.join(SOLVERS)}")
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
    f = network.frequencies if f is None else np.atleast_1d(np.asarray(f, dtype=float))
    f = np.ascontiguousarray(f, dtype=float)
    if f.size == 0:
        raise SolveError("no frequencies to solve at")
    if np.any(~np.isfinite(f)) or np.any(f < 0):
        raise SolveError("frequencies must be finite and non-negative (Hz)")
    if circuit is None:
        circuit = build_circuit(network, float(np.max(f)), shape=shape)
    else:  # a circuit built for other frequencies may not resolve these
        circuit.check_cutoff(float(np.max(f)))
    method = solver
    if method == "auto":  # by the circuit that is solved (a tree of vessels makes a tree of cells)
        method = "tree" if circuit.is_tree else "sparse"
    kernels = None
    if method == "tree" and (backend == "compiled" or (backend == "auto" and _worth_compiling(circuit, f.size))):
        kernels = _kernels()
        if kernels is None and backend == "compiled":
            raise SolveError("the compiled backend needs numba (pip install numba) and LINEANALOG_NO_NUMBA unset")
    # the compiled path's plan is kept per circuit and makes its own order: none is needed again per solve
    order = tree_order(circuit) if method == "tree" and kernels is None else None
    plan = tree_plan(circuit) if kernels is not None else None
    if chunk_size is None:
        chunk_size = chunk_length(circuit, plan, f.size)
    elif not (isinstance(chunk_size, (int, np.integer)) and chunk_size >= 1):
        raise ValueError(f"chunk_size must be a positive integer, not {chunk_size!r}")
    if not (isinstance(outputs, str) and outputs == "all"):
        if isinstance(outputs, str) and outputs != "input":
            raise ValueError(f"outputs must be 'all', 'input' or a list of sites; got {outputs!r}")
        return _probes(circuit, plan, f, outputs, chunk_size, kernels, method, network)

    nf = f.size
    pressure, branch_flow, samples = _output_arrays(circuit, nf, out, plan)
    if kernels is not None:
        _compiled_tree(kernels, circuit, plan, f, chunk_size, True, pressure, branch_flow,
                       np.empty(nf, dtype=complex), samples=samples)
    else:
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
                    flow_samples=samples, solver=method,
                    metadata={"backend": "compiled" if kernels is not None else "numpy"})


CHUNK_BYTES = 16 * 2**20  # per-chunk work memory the default chunk length allows
MIN_CHUNK = 32  # frequencies per chunk at least (when there are as many): two blocks of lanes, one per core


def chunk_length(circuit: Circuit, plan, nf: int) -> int:
    """Frequencies per chunk by default.

    The compiled path (``plan`` given) tabulates per frequency only the corrections it cannot form in its loop:
    terminations, Womersley's viscous factor per distinct area, and the series and shunt values of the cells that
    are neither affine in jω nor Womersley cells on an elastic wall (viscoelastic walls, exact cells;
    :meth:`Circuit.cell_impedances` of those cells only).  Both evaluations peak at about eight complex values per
    cell (or area) and frequency (128 B, measured with tracemalloc on the 55-artery tree); the compiled Womersley
    factor (:mod:`lineanalog.bessel_ratio`) makes no table per area at all, so only the numpy one counts it.  Its
    chunks keep that within :data:`CHUNK_BYTES`, hold whole blocks of :data:`lineanalog.kernels.LANES` frequencies
    and at least :data:`MIN_CHUNK` of them, whatever the budget: so the tables of a chunk stay within
    max(CHUNK_BYTES, 32 rows of corrections), O(cells).  Measured on the 55-artery tree, F = 1000: at 1e5 cells
    the budget alone gave chunks of 11, run in blocks of 16 lanes on one thread (2.42 s against 1.87 s with 32);
    at 1e4 cells, chunks of 96 took 152 ms and chunks of 400 (64 MiB of tables) 160–250 ms, the fresh pages of
    each chunk's tables faulting again.  An affine network has tables for its terminations only, so it is solved
    in one chunk unless it has many terminations and very many frequencies (the 56-artery tree: 6432 a chunk);
    each chunk costs about 0.2 ms of set-up, which at 100 nodes and 1000 frequencies had been a fifth of the
    solve.  The numpy path vectorises over the frequencies of a chunk and loops over nodes in Python, so fewer,
    larger chunks are what make it fast: 512 frequencies, whatever the memory.
    """
    if plan is None:
        return int(min(nf, 512))
    columns = plan.ky + plan.z_extra.shape[0] + 4 * len(circuit.network.terminations) + 8
    if plan.womersley_groups and compiled_module("bessel_ratio", 0.0) is None:
        columns += 8 * sum(group[2].size for group in plan.womersley_groups)  # φ per distinct area, in numpy
    columns += 8 * plan.tabulated.size
    length = int(min(nf, max(MIN_CHUNK, CHUNK_BYTES // (16 * columns))))
    from .kernels import LANES

    if length < nf:  # whole blocks of lanes: a chunk of 11 had run 16 lanes for 11 frequencies
        length -= length % LANES
    return length


def _output_arrays(circuit: Circuit, nf: int, out, plan):
    """(pressure, branch flow, flow samples) arrays to fill: ``out``'s when their shapes fit, else new ones.
    With T cells only, the flow samples are the branch flows themselves, so one array serves both."""
    shapes = ((nf, circuit.n_nodes), (nf, circuit.n_branches), (nf, circuit.sample_branch.size))
    if out is not None:
        arrays = (out.pressure_nodes, out.branch_flow, out.flow_samples)
        if any(a.shape != s or a.dtype != complex or not a.flags.c_contiguous for a, s in zip(arrays, shapes)):
            raise ValueError("out must be a Solution of the same circuit and number of frequencies")
        pressure, branch_flow, samples = arrays
    else:
        pressure = _result_array(shapes[0])
        branch_flow = _result_array(shapes[1])
        samples = None
    if plan is not None and plan.samples_are_branches:
        return pressure, branch_flow, branch_flow
    if samples is None or samples is branch_flow:
        samples = _result_array(shapes[2])
    return pressure, branch_flow, samples


def _result_array(shape) -> np.ndarray:
    """A complex array for the solve to fill: memory of a dropped result when :mod:`lineanalog.memory`'s pool has
    some, else a fresh one, up to 32 MiB with every page touched first, in order.

    On these virtual machines the first touch of a page is slow, and for arrays of some MB slower when it comes
    from the kernels' frequency-by-frequency stores (16 rows at a time, from two threads) than from one
    sequential fill: in the benchmark (ladder, all nodes) N = 1e3, F = 1000 went from 30–38 ms cold to 13–16 ms
    (warm 5–8 ms).  For larger arrays the fill was as often slower as faster (the cost of a fault there varies
    from run to run by 2× or more), so they are left to the kernels."""
    array, reused = memory.RESULTS.empty(shape)
    if not reused and array.nbytes <= 32 * 2**20:  # (a reused one has had its pages touched)
        array.fill(0.0)
    return array


def flow_samples(circuit: Circuit, excitation: Excitation, pressure, branch_flow):
    """Flows at the sample positions: the branch flow plus the boundary's share of the cell shunt current."""
    shunt_current = (circuit.sample_weight * excitation.cell_shunt[:, circuit.sample_cell]
                     * pressure[:, np.maximum(circuit.sample_node, 0)])
    return branch_flow[:, circuit.sample_branch] + np.where(circuit.sample_node >= 0, shunt_current, 0)
