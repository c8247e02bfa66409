"""Only what is asked for: the input impedance and chosen sites, without a (frequencies × nodes) array.

``solve(..., outputs="input")`` or ``outputs=[sites]`` returns a :class:`Probes`: node sites by name and vessel
sites as ``(vessel, s)`` pairs, interpolated linearly between the circuit's samples as
:class:`~lineanalog.frequency.solution.Solution` does.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lineanalog.circuit.cells import Circuit
from lineanalog.frequency.assembly import assemble, check_steady
from lineanalog.frequency.compiled_tree import _compiled_tree, _input_impedance
from lineanalog.frequency.loops import loop_chunk
from lineanalog.frequency.residual import check_backward_error, check_finite, tree_backward_error, tree_limit
from lineanalog.frequency.sparse import solve_sparse
from lineanalog.frequency.tree import solve_tree
from lineanalog.model.network import Network


# --- only what is asked for ------------------------------------------------------------------------------------
@dataclass
class Probes:
    """What a solve with ``outputs="input"`` or a list of sites returns: no (frequencies × nodes) array is made.

    Attributes
    ----------
    network, circuit, f, solver :
        As in :class:`~lineanalog.frequency.solution.Solution`.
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

    def to_xarray(self):
        """The sites as an :class:`xarray.Dataset`: ``pressure`` and ``flow`` (frequency, site), complex, Pa and m³/s
        (flow NaN at a node site), ``input_impedance`` (frequency); coordinates ``frequency`` (Hz), ``site``
        (the node name, or ``vessel@s``), ``site_vessel`` ("" for a node) and ``site_s`` (m, NaN for a node)."""
        import xarray

        labels, vessels, positions, pressure, flow = [], [], [], [], []
        nan = np.full(self.f.size, np.nan + 0j)
        for site in self.sites:
            if isinstance(site, str):
                labels.append(site)
                vessels.append("")
                positions.append(np.nan)
                pressure.append(self.node_pressure(site))
                flow.append(nan)
            else:
                labels.append(f"{site[0]}@{site[1]:.6g}")
                vessels.append(site[0])
                positions.append(site[1])
                pressure.append(self.pressures[site])
                flow.append(self.flows[site])

        def stacked(columns):
            return np.stack(columns, axis=1) if columns else np.zeros((self.f.size, 0), dtype=complex)

        coords = {"frequency": ("frequency", np.asarray(self.f, dtype=float), {"units": "Hz"}),
                  "site": ("site", np.array(labels, dtype=str)),
                  "site_vessel": ("site", np.array(vessels, dtype=str)),
                  "site_s": ("site", np.array(positions, dtype=float), {"units": "m"})}
        data = {"pressure": (("frequency", "site"), stacked(pressure), {"units": "Pa"}),
                "flow": (("frequency", "site"), stacked(flow), {"units": "m^3/s"}),
                "input_impedance": (("frequency",), self.input_impedance(), {"units": "Pa*s/m^3"})}
        attrs = {"title": self.network.title, "netlist": self.network.origin, "solver": self.solver,
                 "conventions": "SI units; time-harmonic factor exp(+j omega t); flow positive from a vessel's "
                                "proximal to its distal node"}
        return xarray.Dataset(data, coords=coords, attrs=attrs)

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
    checked = method == "tree" and kernels is None
    eta, worst = np.zeros(nf), np.zeros(nf, dtype=np.int64)
    if kernels is not None and method == "tree":
        _compiled_tree(kernels, circuit, plan, f, chunk_size, False, out_p, out_q, zin,
                       p_sel=plan.position[need_nodes], q_sel=plan.branch_position[need_branches],
                       q_sign=plan.sign[plan.branch_position[need_branches]])
    shunt_sample = np.zeros((nf, need_samples.size), dtype=complex)
    shunt_affine = circuit.cell_kinds().shunt_affine if need_samples.size else None  # O(cells): only for sites
    for start in range(0, nf, chunk_size):
        chunk = slice(start, min(start + chunk_size, nf))
        if kernels is None or method != "tree":
            if method == "loops":  # every node of the chunk (its kernel gathers no sites), then the columns
                p, q, zin[chunk] = loop_chunk(circuit, f[chunk], kernels, full=bool(sites))
            else:
                excitation = assemble(circuit, f[chunk])
                for i in np.flatnonzero(excitation.omega == 0):
                    check_steady(circuit, excitation, i)
                p, q = (solve_tree(circuit, excitation) if method == "tree" else solve_sparse(circuit, excitation))
                if checked:
                    eta[chunk], worst[chunk] = tree_backward_error(circuit, excitation, p, q)
                zin[chunk] = _input_impedance(circuit, excitation, p, q)
            out_p[chunk], out_q[chunk] = p[:, need_nodes], q[:, need_branches]
        if need_samples.size:
            omega = 2 * np.pi * f[chunk]
            cells = circuit.sample_cell[need_samples]
            shunt_sample[chunk] = 1j * omega[:, None] * circuit.cell_compliance[cells]
            tabulated = ~shunt_affine[cells]
            if np.any(tabulated):  # a lossy wall or exact cell at a site: its shunt from the loss models
                _, cell_shunt = circuit.cell_impedances(omega, cells[tabulated])
                shunt_sample[chunk, tabulated] = cell_shunt
    # as solve's check_finite, on the columns solved for
    check_finite(out_p, lambda k: f"node '{circuit.node_names[int(need_nodes[k])]}'", "pressure", f)
    check_finite(out_q, lambda k: f"vessel '{network.vessels[int(circuit.branch_vessel[int(need_branches[k])])].name}'",
                 "flow", f)
    if checked:  # the numpy tree path solved every node: its backward error, as solve's (the compiled one here
        # gathers the sites only, and the sparse path checks each frequency as it solves)
        check_backward_error(circuit, f, eta, worst, tree_limit(circuit))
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
                  metadata={"backend": "compiled" if kernels is not None and method in ("tree", "loops") else "numpy"})
