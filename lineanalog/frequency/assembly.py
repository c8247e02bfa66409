"""Element values, terminations and the source of a circuit at given frequencies, ready for a solver.

:func:`assemble` forms, per frequency, every branch impedance ``z = series_map @ Z_cell(ω)``, every node admittance
to ground ``y = shunt_map @ Y_cell(ω)`` plus the terminations' admittances, the injected flow of a flow source (or
the Norton equivalent of a pressure source behind an impedance) and the pressures imposed at open ends and by an
ideal pressure source: an :class:`Excitation`.  The compiled tree path forms most element values inside its
kernels and takes only the boundary from here (:func:`_boundary`).

Lumped elements (:mod:`lineanalog.model.elements`): one between two nodes is a branch of the circuit after the
vessels' (``Circuit.element_branch``) whose impedance is z(ω) of the element (:func:`element_impedances`); one to
ground adds its admittance to its node, merged with any termination there into one boundary column per node
(:class:`_GroundLoad`), so every path, the compiled one included, takes it with the terminations.

ω = 0 is explicit: :func:`check_steady` finds, before any arithmetic, the steady-flow cases that a circuit leaves
indeterminate or singular (a loop of impedance-free branches, a flow source with nowhere to go) and names them.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from lineanalog.circuit import graph
from lineanalog.circuit.cells import Circuit
from lineanalog.compiled import compiled_module
from lineanalog.errors import SolveError
from lineanalog.model.boundary import Open, Windkessel


@dataclass
class Excitation:
    """Element values and sources of one frequency chunk, ready for a solver.

    Attributes
    ----------
    omega : (nf,) angular frequencies
    series : (nf, n_branches) branch impedances z_b
    shunt : (nf, n_nodes) node admittances to ground (cells, terminations, source impedance)
    injection : (nf, n_nodes) injected flows (only the source node is non-zero); None from
        :func:`assemble_injected`, which gives them per node
    fixed : dict node index -> (nf,) imposed pressures (open ends and a pressure source)
    cell_shunt : (nf, n_cells) cell shunt admittances, for the flow samples
    convective : None, or (e_f, e_t) of shape (nf, n_branches) each: the branch factors of a mean flow
        (:class:`lineanalog.circuit.cells.MeanFlowCells`); the node values are then the total head ρH
    """

    omega: np.ndarray
    series: np.ndarray
    shunt: np.ndarray
    injection: np.ndarray
    fixed: dict
    cell_shunt: np.ndarray
    convective: tuple | None = None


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
    for node in _loaded_nodes(network):
        at = network.vessels_at(node)
        if len(at) != 1:  # a load at a junction, an internal node or a node only elements join: no vessel end
            ends[node] = (circuit.node_index[node], -1, None, None)
            continue
        (vessel, end), = at
        constant = None
        if plain and vessel.is_lossless:  # what characteristic_admittance gives at every frequency
            s = 0.0 if end == "proximal" else vessel.length
            constant = float(np.asarray(vessel.characteristic_admittance(np.array([s])), dtype=float)[0])
        ends[node] = (circuit.node_index[node], network.vessel_index(vessel.name), end, constant)
    return ends


def _loaded_nodes(network) -> list:
    """The nodes with a boundary column: the terminated ones (netlist order), then those only elements to ground
    load (in element order)."""
    nodes = dict.fromkeys(network.terminations)
    for element in network.elements:
        if element.to_ground:
            nodes.setdefault(element.node)
    return list(nodes)


def boundary_nodes(circuit: Circuit) -> list:
    """The circuit nodes of :func:`_boundary`'s admittance columns, in their order (the compiled plan's layout)."""
    network = circuit.network
    return [circuit.node_index[node] for node in _loaded_nodes(network)
            if not isinstance(network.terminations.get(node), Open)]


@dataclass(frozen=True)
class _GroundLoad:
    """A node's load to ground: its termination (or None) in parallel with its elements to ground."""

    termination: object
    elements: tuple

    def admittance(self, omega, end_admittance):
        total = (np.zeros(np.shape(omega), dtype=complex) if self.termination is None
                 else np.asarray(self.termination.admittance(omega, end_admittance), dtype=complex))
        for element in self.elements:
            total = total + element.admittance(omega)
        return total


def element_impedances(circuit: Circuit, omega) -> np.ndarray:
    """z(ω) of the elements between two nodes, (nf, len(circuit.element_branch)), in ``element_branch`` order."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    between = circuit.network.between_elements if circuit.element_branch.size else []
    values = np.empty((omega.size, len(between)), dtype=complex)
    for k, element in enumerate(between):
        values[:, k] = element.impedance(omega)
    return values


def check_zero_frequency_elements(network, f) -> None:
    """Refuse ω = 0 among ``f`` when an element is open or a short to ground there (the solvers take finite
    immittances), naming the element."""
    if network.elements and np.any(np.asarray(f) == 0):
        for element in network.elements:
            problem = element.zero_frequency_problem()
            if problem:
                raise SolveError(problem)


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
    loads = dict(network.terminations)
    if network.elements:  # elements to ground: in parallel with the node's termination (an open end ignores them)
        shunts: dict = {}
        for element in network.elements:
            if element.to_ground:
                shunts.setdefault(element.node, []).append(element)
        for node, elements in shunts.items():
            termination = loads.get(node)
            if not isinstance(termination, Open):
                loads[node] = _GroundLoad(termination, tuple(elements))
    for node, termination in loads.items():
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
        if isinstance(termination, _GroundLoad):
            parts = ([f"termination at node '{node}'"] if termination.termination is not None else []) + [
                f"element '{e.name}'" for e in termination.elements]
            names.append(f"{' with '.join(parts)} (to ground at node '{node}')")
        else:
            names.append(f"termination at node '{node}'")
    index, r1, r2, compliance = zip(*windkessels) if windkessels else ((), (), (), ())
    r1, r2, compliance = (np.array(values, dtype=float) for values in (r1, r2, compliance))
    constants = (r1 + r2, r1 * r2 * compliance, r2 * compliance, (r2 * r2) * compliance)
    return _TerminalSetup(nodes, names, open_nodes, columns, np.array(index, dtype=np.int64), constants)


def _kept_terminal_setup(circuit: Circuit, layout: dict) -> _TerminalSetup:
    """:func:`_terminal_setup`, kept per circuit and made again when the terminations are other objects than
    those it was made from, or when one is not a frozen dataclass (whose values could change in place); a tree of
    28 Windkessels spent about 20 µs a solve making it."""
    terminations = circuit.network.terminations
    key = (layout, tuple(terminations), tuple(terminations.values()) + tuple(circuit.network.elements))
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
    check_zero_frequency_elements(network, f)
    layout = layout or _boundary_layout(circuit)
    setup = _kept_terminal_setup(circuit, layout)
    nodes, names, open_nodes = setup.nodes, setup.names, setup.open_nodes
    admittance = np.empty((omega.size, len(nodes)), dtype=complex)
    for k, termination, vi, end, constant in setup.columns:
        end_admittance = (_constant_admittance(constant) if constant is not None
                          else functools.partial(circuit.end_characteristic_admittance, vi, end) if vi >= 0
                          else None)  # (no vessel end: a matched load there is refused by Network.check)
        admittance[:, k] = termination.admittance(omega, end_admittance)
    index = setup.wk_index
    if index.size:
        # all three-element Windkessels at once (a tree of 28 had spent 0.3 ms a solve in their own calls), in
        # real arithmetic: 1 / (R1 + R2 / (1 + jωR2C)) = (R + ω²τ1τ2 + jωR2²C) / (R² + ω²τ1²) with R = R1 + R2,
        # τ1 = R1R2C, τ2 = R2C; every term is positive, so nothing cancels (two complex divisions had cost more
        # than the elimination at 184 nodes)
        total, tau1, tau2, r2_squared_c = setup.wk_constants
        kernels = compiled_module("lineanalog.frequency.kernels", 16e-9 * omega.size * index.size)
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
        raise SolveError(f"{names[k]} has an infinite admittance at {f[row]:g} Hz "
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
            circuit.end_characteristic_admittance(network.vessel_index(v.name), end, omega)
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
    excitation, injected = assemble_injected(circuit, f)
    injection = np.zeros_like(excitation.shunt)
    for index, flow in injected.items():
        injection[:, index] = flow
    return dataclasses.replace(excitation, injection=injection)


def assemble_injected(circuit: Circuit, f) -> tuple[Excitation, dict]:
    """:func:`assemble` with the injected flows as {node index: (nf,) flow} (the source node's, if any) and
    ``injection`` None: J is zero at every other node, and a check that reads J (``Solution.residual``) need not
    make and scan a (frequencies × nodes) array of zeros for it (pwdb-baseline at 1000 f: 22 such arrays)."""
    f = np.atleast_1d(np.asarray(f, dtype=float))
    omega = 2.0 * np.pi * f
    cell_series, cell_shunt = circuit.cell_impedances(omega)
    series = (circuit.series_map @ cell_series.T).T
    shunt = (circuit.shunt_map @ cell_shunt.T).T
    boundary = _boundary(circuit, f, omega)
    convective = None
    if circuit.mean_flow is not None:
        boundary = _total_head_boundary(circuit, boundary, f, omega)
        convective = circuit.mean_flow.factors(omega)
    if circuit.element_branch.size:
        series[:, circuit.element_branch] = element_impedances(circuit, omega)
    fixed = {index: np.zeros(omega.shape, dtype=complex) for index in boundary.open_nodes}
    for k, index in enumerate(boundary.nodes):
        shunt[:, index] += boundary.admittance[:, k]
    root = boundary.root
    injected = {}
    if boundary.root_mode == 1:
        fixed[root] = boundary.pressure
    else:
        shunt[:, root] += boundary.source_admittance
        injected[root] = boundary.injection
    return Excitation(omega=omega, series=series, shunt=shunt, injection=None, fixed=fixed, cell_shunt=cell_shunt,
                      convective=convective), injected


def _total_head_boundary(circuit: Circuit, boundary: _Boundary, f: np.ndarray, omega: np.ndarray) -> _Boundary:
    """The terminations and the source of a circuit with mean flow, whose node values are the total head
    ρH = (1 − M²) P + M Z0 q at a vessel end (M = U/c, Z0 = rho c/A0 there, q the flow out of the vessel).

    A load q = Y P becomes q = Y ρH / ((1 − M²) + M Z0 Y); a matched end, which absorbs the downstream wave
    (q/P = (1 + M)/Z0), becomes exactly 1/Z0, the characteristic admittance of the total-head line, as its
    admittance already is; an open end (P = 0) becomes 1/(M Z0).  A pressure source P_s behind Z_s (0 ideal,
    "matched": the upstream wave's Z0/(1 − M), which it then absorbs) becomes the Norton source
    (1 − M²) P_s Y′, Y′ = 1/((1 − M²) Z_s − M Z0); at a source node joined by one vessel only (the static
    pressure it imposes is that vessel's).  Vessel ends without mean flow are left as they are.
    """
    network = circuit.network
    carried = circuit.mean_flow

    def end_values(node):
        ends = network.vessels_at(node)
        if len(ends) != 1:  # whose static pressure would the load see?
            raise SolveError(f"the termination at node '{node}' joins {len(ends)} vessel ends; with [source] mean_flow "
                             "a termination must end one vessel (its static pressure is that vessel's)")
        (vessel, end), = ends
        key = (network.vessel_index(vessel.name), end)
        sign = 1.0 if end == "distal" else -1.0  # M of the flow leaving the vessel into the load
        return sign * carried.end_mach[key], carried.end_impedance[key]

    admittance = boundary.admittance.copy()
    nodes, open_nodes = list(boundary.nodes), []
    by_index = {circuit.node_index[node]: (node, termination) for node, termination in network.terminations.items()}
    for k, index in enumerate(boundary.nodes):
        node, termination = by_index[index]
        mach, z0 = end_values(node)
        if mach != 0 and termination.kind != "matched":
            y = admittance[:, k]
            admittance[:, k] = y / ((1.0 - mach * mach) + mach * z0 * y)
    extra = []
    for index in boundary.open_nodes:
        mach, z0 = end_values(by_index[index][0])
        if mach == 0:
            open_nodes.append(index)
        else:
            nodes.append(index)
            extra.append(np.full(omega.shape, 1.0 / (mach * z0), dtype=complex))
    if extra:
        admittance = np.concatenate([admittance, np.stack(extra, axis=1)], axis=1)
    boundary = dataclasses.replace(boundary, nodes=nodes, admittance=admittance, open_nodes=open_nodes)
    source = network.source
    if source.kind != "pressure":
        return boundary
    at_root = network.vessels_at(source.node)
    machs = [carried.end_mach[(network.vessel_index(v.name), end)] for v, end in at_root]
    if not any(machs):
        return boundary
    if len(at_root) != 1:
        raise SolveError(f"a pressure source at node '{source.node}', where {len(at_root)} vessels with mean flow "
                         "meet, imposes no single static pressure; use a flow source or a node with one vessel")
    (vessel, end), = at_root
    key = (network.vessel_index(vessel.name), end)
    mach = carried.end_mach[key] * (1.0 if end == "proximal" else -1.0)  # M of the flow into the vessel
    z0 = carried.end_impedance[key]
    if source.impedance is None:
        z_s = 0.0
    elif isinstance(source.impedance, str):  # "matched": absorbs the wave coming back, P/q = −Z0/(1 − M)
        z_s = z0 / (1.0 - mach)
    else:
        z_s = float(source.impedance)
    y_source = np.full(omega.shape, 1.0 / ((1.0 - mach * mach) * z_s - mach * z0), dtype=complex)
    amplitude = np.asarray(source.amplitude_at(f), dtype=complex)
    return dataclasses.replace(boundary, root_mode=0, injection=(1.0 - mach * mach) * amplitude * y_source,
                               source_admittance=y_source, pressure=np.zeros(omega.shape, dtype=complex))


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
    pieces, group = graph.connected_components(n, circuit.branch_from[shorts], circuit.branch_to[shorts])
    if shorts.size > n - pieces:  # name the first branch, in branch order, that closes one
        found = _UnionFind(n)
        for b in shorts:
            if not found.union(circuit.branch_from[b], circuit.branch_to[b]):
                vi = int(circuit.branch_vessel[b])
                loop = (f"vessel '{network.vessels[vi].name}'" if vi >= 0 else
                        f"element '{network.between_elements[int(b - circuit.element_branch[0])].name}'")
                raise SolveError(f"at 0 Hz the steady flow round a loop through {loop} is indeterminate: "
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


def _frozen(value) -> bool:
    return dataclasses.is_dataclass(value) and value.__dataclass_params__.frozen


def flow_samples(circuit: Circuit, excitation: Excitation, pressure, branch_flow):
    """Flows at the sample positions: the branch flow plus the boundary's share of the cell shunt current."""
    shunt_current = (circuit.sample_weight * excitation.cell_shunt[:, circuit.sample_cell]
                     * pressure[:, np.maximum(circuit.sample_node, 0)])
    return branch_flow[:, circuit.sample_branch] + np.where(circuit.sample_node >= 0, shunt_current, 0)
