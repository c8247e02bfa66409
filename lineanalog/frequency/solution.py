"""The solution of a network over frequency, and everything derived from it.

Arrays are frequency-first: ``pressure_nodes[nf, n_nodes]``.  Values along a vessel are interpolated linearly
between the circuit's samples (second-order accurate, like the T and pi cells).  Sign conventions: flow is positive
from a vessel's proximal to its distal node; ``P+`` travels towards increasing s (distally), ``P−`` towards the
source; time-harmonic factor e^{+jωt}.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from lineanalog.circuit.cells import Circuit
from lineanalog.model.network import Network

__all__ = ["Solution", "theory_reflection_coefficient"]


@dataclass
class Solution:
    """Pressure and flow of a solved network at every circuit node and frequency.

    Attributes
    ----------
    network, circuit :
        What was solved.
    f : numpy.ndarray
        Frequencies, Hz.  ``omega`` is 2 pi f.
    pressure_nodes : (nf, n_nodes) complex
        Pressure (Pa) at every circuit node.
    branch_flow : (nf, n_branches) complex
        Flow (m³/s) in every series branch, positive ``branch_from`` → ``branch_to``.
    flow_samples : (nf, n_samples) complex
        Flow at the sample positions of every vessel (:attr:`VesselLayout.flow_positions`).
    solver : str
        ``"tree"``, ``"loops"`` or ``"sparse"``.

    Examples
    --------
    A uniform tube (20 cm, 1 cm², c = 5 m/s) with an open end, exact cells, driven by 1 ml/s:

    >>> import numpy as np, lineanalog
    >>> net = lineanalog.examples.load("uniform-open")
    >>> sol = lineanalog.solve(net, f=[0.0, 2.0], shape="exact")
    >>> sol.f, sol.omega.round(4)
    (array([0., 2.]), array([ 0.    , 12.5664]))
    >>> z0 = 1050 * 5.0 / 1e-4                          # rho c / A0, Pa s/m^3
    >>> zin = sol.input_impedance()                     # j Z0 tan(kl) for an open end
    >>> bool(np.allclose(zin, 1j * z0 * np.tan(sol.omega * 0.2 / 5.0), rtol=1e-12))
    True
    >>> p = sol.pressure("tube", 0.2)                   # P = 0 at the open end
    >>> bool(np.all(p == 0))
    True
    >>> q = sol.flow("tube", 0.2)                       # flow at the open end, m^3/s
    >>> bool(np.allclose(q[1], 1e-6 / np.cos(sol.omega[1] * 0.2 / 5.0)))
    True
    >>> t = sol.transfer("tube", 0.1)                   # P(s) / P(source)
    >>> bool(np.isclose(abs(t[1]), np.sin(sol.omega[1] * 0.1 / 5.0) / np.sin(sol.omega[1] * 0.2 / 5.0)))
    True
    >>> forward, backward = sol.forward_backward("tube", 0.2)
    >>> bool(np.allclose(backward[1] / forward[1], -1))   # an open end reflects with Gamma = -1
    True
    >>> sol.in_network_reflection_coefficient("out")[1].round(12)
    np.complex128(-1+0j)

    Notes
    -----
    Reflection coefficients: three quantities, not to be confused.

    - :meth:`theory_reflection_coefficient`: Γ = (Y_in − ΣY_out)/(Y_in + ΣY_out) from the characteristic
      admittances at the node (eq. 6, with n daughters and losses); it assumes the daughters are matched.
    - :func:`lineanalog.analysis.reflection.local_reflection_coefficient` ``(network, node, f)``: Γ *measured* with
      that premise — the incident vessel alone, the node's other vessels replaced by uniform vessels of their end
      properties ending in their characteristic impedance, solved and split into P±.  It tends to eq. 6 at the
      order of the cell shape; it is the measurement to set beside the theory.  (It lives in the analysis layer
      because it builds and solves another network.)
    - :meth:`in_network_reflection_coefficient`: P−/P+ at the same place in *this* network, which also carries every
      reflection from downstream.  At the bundled bifurcation its modulus falls from 0.86 at 0 Hz to 0.09–0.10
      above 10 Hz, against 0.125 from eq. 6 (and the local measurement), because the Windkessel ends send back what
      the junction passed.
    """

    network: Network
    circuit: Circuit
    f: np.ndarray
    pressure_nodes: np.ndarray
    branch_flow: np.ndarray
    flow_samples: np.ndarray
    solver: str
    metadata: dict = field(default_factory=dict)
    error_estimate: object = field(default=None, repr=False)

    def __repr__(self) -> str:
        # a summary, not the arrays (the dataclass's repr had been 200,000 characters for the 55-artery tree)
        band = f"{self.f.min():g}–{self.f.max():g} Hz" if self.f.size else "no frequencies"
        return (f"<Solution of {self.network.title or self.network.origin!r}: {self.f.size} frequencies "
                f"({band}), {self.circuit.n_nodes} nodes, {self.circuit.n_cells} cells, {self.solver} solver>")

    def _repr_html_(self) -> str:
        from lineanalog.model import units
        from lineanalog.model.network import REPR_ROWS, summary_html

        network = self.network
        band = f"{self.f.size} ({self.f.min():g}–{self.f.max():g} Hz)" if self.f.size else "none"
        facts = [("frequencies", band), ("solver", self.solver), ("nodes", self.circuit.n_nodes),
                 ("cells", self.circuit.n_cells)]
        if self.error_estimate is not None:
            rule = network.discretisation  # away from Z_in's zeros and poles, as `lineanalog run` reports it
            zin, p, f_worst = (self.error_estimate.worst_away_from_resonances(rule.tolerance)
                               if rule.rule == "tolerance" else self.error_estimate.worst())
            facts.append(("discretisation error (Richardson)", f"Z_in {zin:.1e}, pressure {p:.1e} (worst at "
                                                               f"{f_worst:g} Hz)"))
        unit = units.unit_label("resistance", network.unit_system)
        rows = []
        if self.f.size:
            z = self.input_impedance()
            order = np.argsort(self.f)
            for i in dict.fromkeys(order[np.linspace(0, self.f.size - 1, min(REPR_ROWS, self.f.size)).round()
                                         .astype(int)]):
                modulus = abs(z[i]) * units.from_si(1.0, "resistance", unit)
                rows.append((f"{self.f[i]:g}", f"{modulus:.5g}", f"{np.degrees(np.angle(z[i])):.2f}"))
        return summary_html(f"Solution of {network.title or '(untitled)'}", network.origin, facts,
                            (("f (Hz)", f"|Z_in| ({unit})", "phase (deg)"), rows))

    @property
    def omega(self) -> np.ndarray:
        return 2.0 * np.pi * self.f

    # --- raw access ------------------------------------------------------------------------------------------
    def node_pressure(self, node: str) -> np.ndarray:
        """Pressure at a named network node, (nf,)."""
        return self.pressure_nodes[:, self.circuit.node_index[node]]

    def _vessel_layout(self, vessel):
        name = vessel if isinstance(vessel, str) else vessel.name
        return self.network.vessel(name), self.circuit.layout(name)

    def pressure_profile(self, vessel, rows=None) -> tuple[np.ndarray, np.ndarray]:
        """(positions s, pressures (nf, n)) at the circuit nodes of ``vessel``, proximal end first; ``rows``
        (indices into :attr:`f`) takes those frequencies only, in that order, without gathering the others."""
        _, layout = self._vessel_layout(vessel)
        if rows is None:
            return layout.pressure_positions, self.pressure_nodes[:, layout.pressure_nodes]
        return layout.pressure_positions, self.pressure_nodes[np.ix_(np.asarray(rows, dtype=np.intp),
                                                                     layout.pressure_nodes)]

    def flow_profile(self, vessel) -> tuple[np.ndarray, np.ndarray]:
        """(positions s, flows (nf, n)) at the flow samples of ``vessel``, proximal end first."""
        _, layout = self._vessel_layout(vessel)
        return layout.flow_positions, self.flow_samples[:, layout.flow_samples]

    # --- along a vessel --------------------------------------------------------------------------------------
    def pressure(self, vessel, s) -> np.ndarray:
        """Pressure (Pa) at distance ``s`` (m) from the proximal end of ``vessel``; shape (nf,) or (nf, len(s))."""
        return self._interpolate(*self.pressure_profile(vessel), vessel, s)

    def flow(self, vessel, s) -> np.ndarray:
        """Volume flow (m³/s, positive distally) at distance ``s`` (m) along ``vessel``."""
        return self._interpolate(*self.flow_profile(vessel), vessel, s)

    def velocity(self, vessel, s) -> np.ndarray:
        """Mean velocity V = Q / A0 (m/s)."""
        v, _ = self._vessel_layout(vessel)
        return self.flow(vessel, s) / v.area(s)

    def transfer(self, vessel, s) -> np.ndarray:
        """Pressure at (vessel, s) relative to the pressure at the source node.

        Undefined (NaN) at frequencies where the source pressure is exactly zero, e.g. an open lossless tube at 0 Hz.
        """
        source = _broadcast(self.node_pressure(self.network.source.node), np.ndim(s))
        pressure = self.pressure(vessel, s)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = pressure / source
        return np.where(source == 0, np.nan + 0j, ratio)

    def characteristic_impedance(self, vessel, s) -> np.ndarray:
        """Local characteristic impedance Z0(ω, s) (Pa·s/m³): rho c / A0, or sqrt(z'/y') with losses (0 or inf in the
        ω = 0 limits of :func:`lineanalog.circuit.cells.characteristic_admittance`)."""
        y0 = self.characteristic_admittance(vessel, s)
        with np.errstate(divide="ignore"):
            return np.where(y0 == 0, np.inf + 0j, 1.0 / y0)

    def characteristic_admittance(self, vessel, s) -> np.ndarray:
        """Local characteristic admittance Y0(ω, s) = 1 / Z0 (m³/(Pa·s))."""
        from lineanalog.circuit.cells import characteristic_admittance

        v, _ = self._vessel_layout(vessel)
        y0 = characteristic_admittance(v, s, self.omega)
        return y0 if np.ndim(s) else y0[:, 0]

    def forward_backward(self, vessel, s) -> tuple[np.ndarray, np.ndarray]:
        """Forward and backward pressure waves P± = (P ± Z0 Q) / 2 at (vessel, s)."""
        p, q = self.pressure(vessel, s), self.flow(vessel, s)
        z0 = self.characteristic_impedance(vessel, s)
        return 0.5 * (p + z0 * q), 0.5 * (p - z0 * q)

    # --- network quantities ----------------------------------------------------------------------------------
    def source_flow(self) -> np.ndarray:
        """Flow from the source node into the network (sum over the vessels that leave it, and the lumped
        elements there), (nf,)."""
        total = np.zeros(self.f.size, dtype=complex)
        for vessel, end in self.network.vessels_at(self.network.source.node):
            layout = self.circuit.layout(vessel.name)
            samples = self.flow_samples[:, layout.flow_samples]
            total += samples[:, 0] if end == "proximal" else -samples[:, -1]
        return total + self._element_outflow(self.network.source.node)

    def element_flow(self, name: str) -> np.ndarray:
        """Flow through lumped element ``name`` (m³/s), (nf,), from its first node to its second (to ground, an
        element's flow is y(ω) P of its node; written [ground, node] it is −y(ω) P)."""
        for k, element in enumerate(self.network.between_elements):
            if element.name == name:
                return self.branch_flow[:, self.circuit.element_branch[k]]
        for element in self.network.elements:
            if element.name == name:
                sign = 1.0 if element.nodes[1] == element.GROUND_NAME else -1.0
                with np.errstate(invalid="ignore"):
                    return sign * element.admittance(self.omega) * self.node_pressure(element.node)
        names = ", ".join(e.name for e in self.network.elements) or "none"
        raise KeyError(f"no element named {name!r}; elements are: {names}")

    def _element_outflow(self, node: str) -> np.ndarray:
        """The flow leaving ``node`` through lumped elements, (nf,)."""
        total = np.zeros(self.f.size, dtype=complex)
        for element in self.network.elements_at(node) if self.network.elements else ():
            flow = self.element_flow(element.name)
            total += flow if element.nodes[0] == node else -flow
        return total

    def discretisation_error(self):
        """The estimated relative discretisation error per frequency of Z_in and of the node pressures (an
        :class:`~lineanalog.frequency.error_estimate.ErrorEstimate`), made by ``solve(..., estimate_error=True)``."""
        if self.error_estimate is None:
            from lineanalog.errors import LineanalogError

            raise LineanalogError("this solution carries no error estimate: solve with estimate_error=True")
        return self.error_estimate

    def input_impedance(self) -> np.ndarray:
        """Input impedance Z_in(ω) = P / Q at the source node (Pa·s/m³).

        Where no flow enters (a closed network at 0 Hz) it is infinite, and returned as inf.
        """
        q = self.source_flow()
        p = self.node_pressure(self.network.source.node)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = p / q
        return np.where(q == 0, np.inf + 0j, z)

    def end_values(self, vessel, end: str) -> tuple[np.ndarray, np.ndarray]:
        """(P, Q) at one end of a vessel, Q positive distally."""
        layout = self.circuit.layout(vessel)
        k = 0 if end == "proximal" else -1
        return (self.pressure_nodes[:, layout.pressure_nodes[k]],
                self.flow_samples[:, layout.flow_samples][:, k])

    def incident_vessel(self, node: str):
        """The vessel end through which waves from the source arrive at ``node``: (vessel, end)."""
        path = self.network.path_to(node)
        if not path:
            raise ValueError(f"node '{node}' is the source node; no wave arrives there")
        last = self.network.vessel(path[-1])
        return last, ("distal" if last.distal == node else "proximal")

    def in_network_reflection_coefficient(self, node: str) -> np.ndarray:
        """Reflection coefficient at ``node`` measured in the whole solved network: P_reflected / P_incident in the
        vessel that carries waves from the source to the node, at its end there (P± from the solved P and Q, Z0 of
        that end), (nf,) complex.

        This is what a probe at that end would see: the wave coming back carries the node's own reflection *and*
        every reflection from downstream (terminals, other junctions, tapers), so it is not the local Γ of eq. 6
        unless nothing downstream reflects.  At a terminal it is local (the termination is all there is); at a
        junction compare :meth:`theory_reflection_coefficient` with
        :func:`lineanalog.analysis.reflection.local_reflection_coefficient` instead (see the class notes).
        """
        vessel, end = self.incident_vessel(node)
        p, q = self.end_values(vessel.name, end)
        q = q if end == "distal" else -q  # flow towards the node
        y0 = self.characteristic_admittance(vessel.name, vessel.length if end == "distal" else 0.0)
        # Γ = (Y0 P − q) / (Y0 P + q), which is P−/P+ written so that Y0 = 0 (Z0 = ∞: a viscous vessel at 0 Hz)
        # needs no special case; where Y0 = ∞ (a leaky inviscid wall at 0 Hz) Γ = (P − Z0 q)/(P + Z0 q) with Z0 = 0.
        infinite = ~np.isfinite(y0)
        y0 = np.where(infinite, 0.0, y0)
        with np.errstate(divide="ignore", invalid="ignore"):
            gamma = (y0 * p - q) / (y0 * p + q)
        return np.where(infinite, 1.0 + 0j, gamma)

    def reflection_coefficient(self, node: str) -> np.ndarray:
        """Deprecated (goes in 0.3): the in-network P−/P+, :meth:`in_network_reflection_coefficient`, under a name
        that let it pass for the local Γ of eq. 6.  Warns with a :class:`DeprecationWarning`."""
        warnings.warn("Solution.reflection_coefficient is deprecated and goes in lineanalog 0.3: it is P-/P+ measured "
                      "in the whole network; call Solution.in_network_reflection_coefficient (the same values), or "
                      "lineanalog.analysis.reflection.local_reflection_coefficient for the junction's own Gamma to "
                      "compare with eq. 6 (Solution.theory_reflection_coefficient)", DeprecationWarning, stacklevel=2)
        return self.in_network_reflection_coefficient(node)

    def theory_reflection_coefficient(self, node: str) -> np.ndarray:
        """Reflection coefficient at ``node`` from the local characteristic admittances (paper eq. 6 generalised):
        the junction alone, its other vessels seen as matched.  Measured, that is
        :func:`lineanalog.analysis.reflection.local_reflection_coefficient`, not
        :meth:`in_network_reflection_coefficient`."""
        return theory_reflection_coefficient(self, node)

    # --- invariants ------------------------------------------------------------------------------------------
    def flow_imbalance(self) -> np.ndarray:
        """For every network node, |Σ flow in − Σ flow out − flow to ground − injection| / (largest term), (nf, n).

        Kirchhoff's current law holds at every node up to rounding; tests check this after every solve.  The
        largest term is the largest flow, or the largest injection or flow to ground where one is larger (the
        Norton equivalent of a pressure source behind a small impedance injects far more than flows on, and only
        the difference enters the network).
        """
        network = self.network
        names = network.nodes
        imbalance = np.zeros((self.f.size, len(names)), dtype=complex)
        from lineanalog.frequency.assembly import assemble

        excitation = assemble(self.circuit, self.f)
        largest = float(np.max(np.abs(self.flow_samples), initial=0.0))
        for i, node in enumerate(names):
            index = self.circuit.node_index[node]
            total = -excitation.injection[:, index]
            largest = max(largest, float(np.max(np.abs(excitation.injection[:, index]), initial=0.0)))
            for vessel, end in network.vessels_at(node):
                _, q = self.end_values(vessel.name, end)
                total += q if end == "proximal" else -q
            if network.elements:  # through the elements between nodes (those to ground are in the node's shunt)
                for element in network.between_elements:
                    if node in element.nodes:
                        q = self.element_flow(element.name)
                        total += q if element.nodes[0] == node else -q
            if index in excitation.fixed:
                continue  # a fixed node's flow to ground is whatever arrives
            to_ground = self._node_own_shunt(excitation, index)
            largest = max(largest, float(np.max(np.abs(to_ground), initial=0.0)))
            total += to_ground
            imbalance[:, i] = total
        return np.abs(imbalance) / (largest or 1.0)

    def _node_own_shunt(self, excitation, index):
        """Current to ground at a network node not already in the vessel end flows: terminations and a source
        impedance (the cells' shunt shares at the node are part of the end flows)."""
        cells_share = (self.circuit.shunt_map[index] @ excitation.cell_shunt.T).ravel()
        return (excitation.shunt[:, index] - cells_share) * self.pressure_nodes[:, index]

    def residual(self) -> tuple[float, float]:
        """Relative residuals of the circuit equations: (Kirchhoff's current law at every free circuit node,
        the branch law P_from − P_to − z Q), each divided by the largest term of its kind.  Both are rounding-level
        for a correct solve."""
        from lineanalog.frequency.assembly import assemble_injected

        c = self.circuit
        flow_max = injection_max = pressure_max = kcl_worst = law_worst = 0.0
        # in chunks of frequencies: every term is per frequency, and whole (nf, nodes) temporaries at 1000
        # frequencies were most of a run's time (adan56: 2.9 s of CPU against 0.6 s for the solve itself)
        step = max(1, (1 << 18) // max(c.n_nodes, 1))
        bf, bt = c.branch_from, c.branch_to
        into, out_of = _scatter_plan(bf), _scatter_plan(bt)
        into_runs, out_of_runs = _scatter_runs(bf, into), _scatter_runs(bt, out_of)
        every = [np.arange(bf.size)]
        from_runs, to_runs = _scatter_runs(bf, every)[0], _scatter_runs(bt, every)[0]
        for start in range(0, self.f.size, step):
            chunk = slice(start, start + step)
            excitation, injected = assemble_injected(c, self.f[chunk])
            # Node-major throughout (adan56 at 1000 f: 0.68 → 0.56 s, benchmarks/README.md): assemble forms its
            # element values node-major (series_map @ Z_cellᵀ) and hands out their transposes, so ``.T`` is their
            # own memory, and the branches' rows of P are whole rows to gather.  Every element sees the operations
            # it did frame major, in their order, on arrays contiguous both ways (the bits of the numbers returned
            # are those of the frame-major evaluation, tests/frequency/test_residual_check.py), and each operation
            # writes over a temporary of its own where it can (pwdb-baseline at 1000 f: its passes over
            # (nodes × frequencies) were most of the residual's time).
            p, q = np.ascontiguousarray(self.pressure_nodes[chunk].T), np.ascontiguousarray(self.branch_flow[chunk].T)
            series, shunt = np.ascontiguousarray(excitation.series.T), np.ascontiguousarray(excitation.shunt.T)
            kcl = np.multiply(shunt, p)
            # J is zero but at the source node: y P − 0 is y P to the bit, so J is subtracted and measured there
            # only, not as a whole (nodes × frequencies) array of zeros
            for index, flow in injected.items():
                kcl[index] -= flow
                injection_max = np.maximum(injection_max, np.max(np.abs(flow)))
            if excitation.convective is None:  # (factors of 1 would change no magnitude below)
                into_node = out_of_node = q
                drop = _take_rows(p, bf, from_runs)
                _take_rows(p, bt, to_runs, np.subtract, out=drop)
            else:  # a mean flow's branch factors (MeanFlowCells)
                e_f, e_t = (np.ascontiguousarray(e.T) for e in excitation.convective)
                into_node, out_of_node = q / e_f, q * e_t
                drop = e_f * p[bf] - p[bt] / e_t
            _scatter_rows(kcl, bf, into_node, np.add, into, into_runs)
            _scatter_rows(kcl, bt, out_of_node, np.subtract, out_of, out_of_runs)
            # (np.maximum, not max: a NaN anywhere stays NaN, as in one pass)
            flow_max = np.maximum(flow_max, np.max(np.abs(q)) if q.size else 0.0)
            law = np.multiply(series, q, out=series)  # (the chunk's own z, read nowhere after)
            np.subtract(drop, law, out=law)
            pressure_max = np.maximum(pressure_max, np.max(np.abs(p)))
            fixed = list(excitation.fixed)
            if len(fixed) < c.n_nodes:  # every node may be fixed
                kcl[fixed] = 0.0  # (|0| raises no maximum, and a fixed node's NaN is left out as before)
                kcl_worst = np.maximum(kcl_worst, np.max(np.abs(kcl)))
            if law.size:
                law_worst = np.maximum(law_worst, np.max(np.abs(law)))
        flow_scale = max(flow_max, injection_max) or 1.0  # all-zero: absolute
        pressure_scale = pressure_max or 1.0
        return float(kcl_worst) / flow_scale, float(law_worst) / pressure_scale

    # --- labelled results -------------------------------------------------------------------------------------
    def to_xarray(self):
        """The solution as an :class:`xarray.Dataset` (xarray is imported here, not before).

        Returns
        -------
        xarray.Dataset
            ``pressure`` (frequency, node), complex, Pa, at every circuit node: the network's nodes first, then the
            internal nodes of each vessel (``vessel@s``); ``flow`` (frequency, sample), complex, m³/s, positive from
            the proximal to the distal end, at every vessel's flow samples (its cell boundaries);
            ``input_impedance`` (frequency), Pa·s/m³.  Coordinates: ``frequency`` (Hz), ``node`` (names),
            ``node_vessel`` and ``node_s`` (the vessel and position s in m of an internal node; "" and NaN for a
            network node), ``sample_vessel`` and ``sample_s``.  Every variable and coordinate has its SI unit in
            ``attrs["units"]``; the dataset's attrs name the network (title, netlist), the solver, the cells and
            the sign conventions.

        Examples
        --------
        >>> import lineanalog
        >>> sol = lineanalog.solve(lineanalog.examples.load("bifurcation"), f=[1.0, 2.0])
        >>> ds = sol.to_xarray()
        >>> ds.pressure.sel(node="bifurcation").values.tolist() == sol.node_pressure("bifurcation").tolist()
        True
        >>> ds.flow.attrs["units"], ds.frequency.attrs["units"]
        ('m^3/s', 'Hz')
        """
        import xarray

        from lineanalog import __version__

        circuit, network = self.circuit, self.network
        names = network.vessel_names
        node_vessel = np.array([names[i] if i >= 0 else "" for i in circuit.node_vessel], dtype=str)
        sample_vessel, sample_s = [], []
        for layout in circuit.layouts:
            sample_vessel += [names[layout.index]] * layout.flow_positions.size
            sample_s.append(layout.flow_positions)
        coords = {
            "frequency": ("frequency", np.asarray(self.f, dtype=float), {"units": "Hz", "long_name": "frequency"}),
            "node": ("node", np.array(list(circuit.node_names), dtype=str), {"long_name": "circuit node"}),
            "node_vessel": ("node", node_vessel, {"long_name": "vessel of an internal node ('' at a network node)"}),
            "node_s": ("node", np.asarray(circuit.node_position, dtype=float),
                       {"units": "m", "long_name": "position from the vessel's proximal end (NaN at a network node)"}),
            "sample_vessel": ("sample", np.array(sample_vessel, dtype=str), {"long_name": "vessel of a flow sample"}),
            "sample_s": ("sample", np.concatenate(sample_s) if sample_s else np.zeros(0),
                         {"units": "m", "long_name": "position from the vessel's proximal end"}),
        }
        data = {
            "pressure": (("frequency", "node"), self.pressure_nodes,
                         {"units": "Pa", "long_name": "complex pressure amplitude"}),
            "flow": (("frequency", "sample"), self.flow_samples,
                     {"units": "m^3/s", "long_name": "complex volume flow amplitude, positive proximal to distal"}),
            "input_impedance": (("frequency",), self.input_impedance(),
                                {"units": "Pa*s/m^3", "long_name": f"input impedance at '{network.source.node}'"}),
        }
        attrs = {
            "title": network.title, "netlist": network.origin, "description": network.description,
            "unit_system": network.unit_system, "solver": self.solver, "cells": int(circuit.n_cells),
            "cell_shapes": ", ".join(sorted({layout.shape for layout in circuit.layouts})),
            "source_node": network.source.node, "source_kind": network.source.kind,
            "conventions": "SI units; time-harmonic factor exp(+j omega t); flow positive from a vessel's proximal "
                           "to its distal node",
            "lineanalog_version": __version__,
        }
        return xarray.Dataset(data, coords=coords, attrs=attrs)

    def to_netcdf(self, path):
        """Write :meth:`to_xarray` to a netCDF-4 file with the h5netcdf engine (complex values as HDF5 compound
        types, which h5netcdf and xarray read back as complex), atomically: the file is complete or not there.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        from pathlib import Path

        from lineanalog.io.files import atomic_path

        dataset = self.to_xarray()
        with atomic_path(path) as temporary:
            dataset.to_netcdf(temporary, engine="h5netcdf")
        return Path(path)

    def _interpolate(self, positions, values, vessel, s):
        v, _ = self._vessel_layout(vessel)
        s_arr = np.atleast_1d(np.asarray(s, dtype=float))
        slack = 1e-12 * v.length  # positions computed from the length may miss its ends by rounding only
        if not np.all(np.isfinite(s_arr)) or np.any(s_arr < -slack) or np.any(s_arr > v.length + slack):
            raise ValueError(f"s must lie in [0, {v.length:g}] m along vessel '{v.name}'")
        # np.interp's arithmetic on all frequencies at once (the error estimate asks at every node of every vessel):
        # a position at a sample takes it (the last one at or below), one between two samples j, j+1 gets
        # slope (s - s_j) + p_j, and one outside the samples (by rounding) the end sample; real and imaginary
        # parts apart and joined as p.real + 1j p.imag, as the loop over frequencies this replaces did
        n = len(positions)
        below = np.searchsorted(positions, s_arr, side="right") - 1
        j = np.clip(below, 0, max(n - 2, 0))
        exact = positions[np.clip(below, 0, n - 1)] == s_arr
        outside = (s_arr < positions[0]) | (s_arr > positions[-1])
        parts = []
        for part in (values.real, values.imag):
            if n > 1:
                with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
                    slope = (part[:, j + 1] - part[:, j]) / (positions[j + 1] - positions[j])
                    result = slope * (s_arr - positions[j]) + part[:, j]
            else:
                result = np.repeat(part[:, :1], s_arr.size, axis=1)
            result[:, exact] = part[:, np.clip(below, 0, n - 1)[exact]]
            result[:, outside] = np.where(s_arr[outside] < positions[0], part[:, :1], part[:, -1:])
            parts.append(result)
        out = parts[0] + 1j * parts[1]
        unusual = ~np.isfinite(out).all(axis=0)  # np.interp's own fallbacks for non-finite slopes: take them there
        for k in np.flatnonzero(unusual):
            for i in range(self.f.size):
                out[i, k] = (np.interp(s_arr[k], positions, values[i].real)
                             + 1j * np.interp(s_arr[k], positions, values[i].imag))
        return out if np.ndim(s) else out[:, 0]


def _scatter_plan(index) -> list:
    """The positions k of ``index`` in passes: the first use of each value of ``index`` (in the order of k), then
    the second, ...; within a pass no value repeats (see :func:`_scatter_rows`)."""
    order = np.argsort(index, kind="stable")
    ranked = index[order]
    first = np.r_[0, np.flatnonzero(ranked[1:] != ranked[:-1]) + 1] if ranked.size else np.zeros(0, dtype=int)
    rank = np.arange(ranked.size) - np.repeat(first, np.diff(np.r_[first, ranked.size]))
    return [order[rank == r] for r in range(int(rank.max()) + 1 if rank.size else 0)]


SCATTER_RUN = 8
"""The shortest run of a pass of :func:`_scatter_plan` that :func:`_scatter_rows` applies as one slice."""


def _scatter_runs(index, plan) -> list:
    """Each pass of ``plan`` (:func:`_scatter_plan` of ``index``) split into its runs of at least
    :data:`SCATTER_RUN` positions k, k + 1, ... whose rows ``index[k]`` are consecutive too, as (row, k, length),
    and the rest as one index array: the cells of a vessel are numbered in order, so a pass over a tree of cells is
    a few hundred such runs (pwdb-baseline: 5,649 branches in 179 runs), each a slice instead of a gather."""
    passes = []
    for chosen in plan:
        rows = index[chosen]
        breaks = np.flatnonzero((np.diff(rows) != 1) | (np.diff(chosen) != 1)) + 1
        starts, stops = np.r_[0, breaks], np.r_[breaks, chosen.size]
        long = stops - starts >= SCATTER_RUN
        runs = [(int(rows[a]), int(chosen[a]), int(b - a)) for a, b in zip(starts[long], stops[long])]
        rest = np.concatenate([chosen[a:b] for a, b in zip(starts[~long], stops[~long])] or [chosen[:0]])
        passes.append((runs, rest))
    return passes


def _scatter_rows(target, index, values, operation, plan=None, runs=None) -> None:
    """``operation.at(target, index, values)`` — each row ``values[k]`` applied to row ``index[k]`` of ``target``
    in the order of k — as a few fancy-indexed updates, one per pass of :func:`_scatter_plan`, so that every
    element sees the same operations in the same order (the same bits), without ``at``'s element-by-element
    loop.  With ``runs`` (:func:`_scatter_runs` of that plan) each pass's long runs are applied in place as slices
    (within a pass no row repeats, so the order of its parts does not matter)."""
    if runs is None:
        for chosen in _scatter_plan(index) if plan is None else plan:
            rows = index[chosen]
            target[rows] = operation(target[rows], values[chosen])
        return
    for slices, rest in runs:
        for row, k, length in slices:
            part = target[row:row + length]
            operation(part, values[k:k + length], out=part)
        if rest.size:
            rows = index[rest]
            target[rows] = operation(target[rows], values[rest])


def _take_rows(source, index, runs, operation=None, out=None) -> np.ndarray:
    """``source[index]``, or ``operation(out, source[index], out=out)``, with the runs of :func:`_scatter_runs`
    (``[(row, k, length)]``, rest: ``_scatter_runs(index, [np.arange(index.size)])[0]``) copied or applied as
    slices: the same values, element by element, as the gather."""
    slices, rest = runs
    if operation is None:
        out = np.empty((index.size,) + source.shape[1:], dtype=source.dtype)
        for row, k, length in slices:
            out[k:k + length] = source[row:row + length]
        if rest.size:
            out[rest] = source[index[rest]]
        return out
    for row, k, length in slices:
        part = out[k:k + length]
        operation(part, source[row:row + length], out=part)
    if rest.size:
        out[rest] = operation(out[rest], source[index[rest]])
    return out


def _broadcast(array, ndim):
    return array[:, None] if ndim else array


def theory_reflection_coefficient(solution: Solution, node: str) -> np.ndarray:
    """Γ = (Y_in − Y_out) / (Y_in + Y_out) at ``node`` (paper eq. 6; n daughters: eq. 6 with ΣY).

    Y_in is the characteristic admittance of the vessel carrying the incident wave at its end; Y_out is the sum of
    the other vessels' characteristic admittances at their ends (the junction sees matched daughters), or the
    termination's admittance at an end node.  With losses the admittances are complex and frequency dependent.
    """
    network, circuit = solution.network, solution.circuit
    incident, incident_end = solution.incident_vessel(node)
    names = network.vessel_names
    omega = solution.omega
    y_in = circuit.end_characteristic_admittance(network.vessel_index(incident.name), incident_end, omega)
    others = [(v, e) for v, e in network.vessels_at(node) if v.name != incident.name]
    y_out = np.zeros(omega.shape, dtype=complex)
    for vessel, end in others:
        y_out = y_out + circuit.end_characteristic_admittance(names.index(vessel.name), end, omega)
    if node in network.terminations:  # at an end node or, beside the other vessels, at a junction
        termination = network.terminations[node]
        if termination.kind == "open":
            return -np.ones(omega.shape, dtype=complex)
        y_out = y_out + termination.admittance(omega, lambda w: y_in)
    if network.elements:  # lumped elements loading the node ([[element]])
        y_out = y_out + lumped_load_admittance(network, node, omega)
    with np.errstate(divide="ignore", invalid="ignore"):
        gamma = (y_in - y_out) / (y_in + y_out)
    # the ω = 0 limits: an infinite admittance on one side dominates; where both sides vanish (viscous vessels
    # without leakage) each Y0 ≈ k sqrt(jω) with k = sqrt(C'/R'), and Γ is the ratio of the coefficients
    gamma = np.where(np.isinf(y_in) & np.isfinite(y_out), 1.0 + 0j, gamma)
    gamma = np.where(np.isinf(y_out) & np.isfinite(y_in), -1.0 + 0j, gamma)
    both_zero = (omega == 0) & (y_in == 0) & (y_out == 0)
    if np.any(both_zero):
        from lineanalog.circuit.cells import low_frequency_admittance_coefficient

        def coefficient(vessel, end):
            s = vessel.length if end == "distal" else 0.0
            return 0.0 if vessel.viscous == "none" else float(low_frequency_admittance_coefficient(vessel, s)[0])

        k_in = coefficient(incident, incident_end)
        k_out = sum(coefficient(v, e) for v, e in others)
        gamma = np.where(both_zero, (k_in - k_out) / (k_in + k_out), gamma)
    return gamma


def lumped_load_admittance(network, node: str, omega) -> np.ndarray:
    """The admittance to ground of the lumped elements that load ``node`` alone (``network.load_elements``), with
    the terminations at the nodes only they reach, by nodal analysis of that small circuit per frequency; 0 where
    none do.  (An open termination there, or an element infinite at 0 Hz, gives inf or NaN as its limit.)"""
    omega = np.asarray(omega, dtype=float)
    elements = network.load_elements(node)
    if not elements:
        return np.zeros(omega.shape, dtype=complex)
    inner = sorted({n for e in elements for n in e.nodes if n not in (node, "ground")})
    index = {n: i for i, n in enumerate(inner)}
    m = len(inner)
    total = np.zeros(omega.shape, dtype=complex)
    with np.errstate(all="ignore"):
        for k, w in np.ndenumerate(omega):
            matrix = np.zeros((m, m), dtype=complex)
            rhs = np.zeros(m, dtype=complex)  # from P = 1 at the node
            direct = 0j
            for e in elements:
                y = complex(e.admittance(np.array([w]))[0])
                a, b = e.nodes
                ia, ib = index.get(a), index.get(b)
                for i, j in ((ia, ib), (ib, ia)):
                    if i is not None:
                        matrix[i, i] += y
                        if j is not None:
                            matrix[i, j] -= y
                if node in e.nodes:
                    direct += y
                    other = index.get(b if a == node else a)
                    if other is not None:
                        rhs[other] += y
            for n, i in index.items():
                if n in network.terminations:
                    matrix[i, i] += complex(network.terminations[n].admittance(np.array([w]), None)[0])
            pressure = np.linalg.solve(matrix, rhs) if m else np.zeros(0, dtype=complex)
            # the flow from the node into the elements: Σ y (1 − P_other)
            flow = direct
            for e in elements:
                if node in e.nodes:
                    other = index.get(e.nodes[1] if e.nodes[0] == node else e.nodes[0])
                    if other is not None:
                        flow -= complex(e.admittance(np.array([w]))[0]) * pressure[other]
            total[k] = flow
    return total
