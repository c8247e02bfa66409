r"""Time domain: the transient of the lumped circuit, driven by a step, a ramp, a table or a periodic waveform.

State equations
---------------
The unknowns are the free node pressures (capacitor voltages) and the branch flows (inductor currents) of the
circuit of :func:`lineanalog.circuit.cells.build_circuit`, plus one pressure per three-element Windkessel (the pressure
on its capacitor).  With the source value u(t) (a flow in m³/s or a pressure in Pa) they obey

.. math::

    M \dot x + K x = g\,u(t), \qquad
    M = \mathrm{diag}(C_\text{node}, L_\text{branch}), \qquad
    K = \begin{pmatrix} G & A \\ -A^\mathsf{T} & R \end{pmatrix}

node rows: Kirchhoff's current law C dP/dt + G P + Σ (flows leaving) = injection; branch rows: the branch law
L dQ/dt + R Q = P_from − P_to (the paper's eq. 1 per cell; eq. 12 is the node row).  Per branch L and R are
``series_map @ cell_inertance`` and ``series_map @ cell_resistance``; per node C is ``shunt_map @ cell_compliance``.
A is the oriented incidence matrix, so the off-diagonal blocks of K are skew and the symmetric part of K holds only
the dissipation (R, G): for a lossless network ½ΣC P² + ½ΣL Q² changes only by the work of the source.

Womersley cells: the viscous part R_k φ(α) of each cell's series impedance is the fitted ladder of
:mod:`lineanalog.physics.womersley_ladder`, R_k + Σ_j R_j ∥ L_j, so each branch share of a Womersley cell adds K
unknowns after the branch flows, the currents I_j in the pairs' inductors: the branch law gains Σ_j R_j (Q − I_j)
and each pair its row L_j dI_j/dt + R_j (I_j − Q) = 0 (symmetric, dissipating R_j (Q − I_j)²).  The fit holds over
the band asked (``womersley_band``, by default the circuit's highest frequency) to its measured relative error
(:attr:`StateEquations.womersley`), so the transient is the frequency-domain solution of the Womersley cells to
that error plus the time step's.

Nodes without a capacitor (the vessel ends and junctions of T cells, a source node behind a source impedance) give
algebraic rows (M = 0): the system is a differential-algebraic one, of index 1 where the node has a conductance
and of index 2 where it only joins inductors (a T-cell junction, a flow source feeding a T cell).

Integration
-----------
The trapezoidal rule, written so that differential rows are averaged over the step and algebraic rows hold exactly
at the new time:

.. math::

    (2M/h + K)\,x_{n+1} = g\,u_{n+1} + D\,[(2M/h - K)\,x_n + g\,u_n],  \qquad D = \mathrm{diag}(M \ne 0).

The matrix 2M/h + K is scaled (flows times a reference impedance, as in the frequency-domain solver) and factorised
once with SuperLU (:func:`scipy.sparse.linalg.splu`); each step is one sparse product and one pair of triangular
solves, run by the compiled loop of :mod:`lineanalog.time.stepping` with SuperLU's factors when numba is available
(a step response of a 1e4-cell ladder: 0.27 ms per step against 0.44–1.0 ms for SuperLU's solve called from Python,
chiefly because the loop flushes subnormals to zero; see that module), else in Python.  The trapezoidal rule is
A-stable and, for a lossless LC circuit, conserves the discrete energy exactly:
E_{n+1} − E_n = h x̄ᵀ(g ū − K x̄) with x̄ the mean of the two states, so the only change is the source's work minus
the dissipation (the energy tests rely on this; backward Euler would lose energy at every step).

At the start and at every jump of the input (a step) the rule takes two backward-Euler half steps instead: with
step h/2 its matrix M/(h/2) + K is the same matrix, so nothing is refactorised.  This is how circuit simulators treat
a breakpoint: the algebraic unknowns that jump there are set consistently before the trapezoidal rule uses them.
The price is one step of first-order local error.

Index-2 unknowns: the trapezoidal rule fixes only their mean over a step, and leaves in their stored values an
undamped alternating (−1)ⁿ mode that no other unknown sees (excited wherever du/dt jumps when a flow source feeds an
inductor).  Reported pressures of such nodes are therefore computed from their hidden constraint at the output time
(:attr:`StateEquations.pressure_map`); everything else is the stored state.

Initial state: ``"rest"`` (all zero: consistent with u = 0 before the start) or ``"steady"``: the DC solution
K x = g u for the input's value just before the start (its mean for a periodic waveform), so a periodic run starts
without the slow charging of the compliances; :func:`run_to_periodicity` then blends the waveform in over the first
period, so no abrupt start rings the ladder near its cut-off.

What the time domain refuses, with a message saying what to use instead
-----------------------------------------------------------------------
- exact cells (a frequency-domain two-port, hyperbolic in ω): simulate with ``shape="pi"`` (or T, gamma);
- viscoelastic walls (Voigt, constant phase, standard linear solid): frequency dependent, so a convolution in
  time; the periodic synthesis (:mod:`lineanalog.time.periodic`) handles them.  Poiseuille resistance, Womersley
  losses (by the fitted ladder above) and the leakage-conductance wall are supported;
- impedance-table terminations (known only at tabulated frequencies).

Terminations in the time domain: matched → a resistance equal to the lossless characteristic impedance ρc/A0 of
the vessel at its end (exact for a lossless vessel; for a vessel with Poiseuille losses it is the high-frequency
limit of the matched load); open → P = 0 (the node is eliminated); closed → nothing; resistance R; Windkessel
R1 + (R2 ∥ C) with its capacitor pressure as an extra state.  Sources: a flow injected at the node; a pressure
imposed on it (eliminated); or a pressure behind a source impedance (``"matched"``: the parallel lossless Z0 of
the vessels at the node), as its Norton equivalent.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lineanalog.circuit.cells import Circuit, build_circuit
from lineanalog.circuit.womersley_pairs import womersley_pairs
from lineanalog.errors import SolveError
from lineanalog.frequency.sparse import reference_impedance
from lineanalog.model.boundary import Closed, ImpedanceTable, Matched, Open, Resistance, Windkessel
from lineanalog.model.network import CELL_SHAPES, Network
from lineanalog.physics.womersley_ladder import DEFAULT_TOLERANCE, WomersleyLadder

__all__ = [
    "Waveform", "Step", "Ramp", "Table", "Periodic", "StateEquations", "state_equations", "Transient", "simulate",
    "run_to_periodicity", "default_time_step", "terminal_sites", "path_profile", "path_sites", "site_maps",
    "steady_state",
    "LinearMap", "SCHEMES",
]

SCHEMES = ("trapezoidal", "backward-euler")


# --- input waveforms --------------------------------------------------------------------------------------------
class Waveform:
    """A source value u(t) (m³/s for a flow source, Pa for a pressure source).

    Subclasses give ``value(t)`` (right-continuous at jumps), ``left_value(t)`` (the limit from the left),
    ``rate(t)`` (the right derivative du/dt, needed where a flow source feeds an inductor directly) and ``jumps``
    (times where the value jumps).
    """

    jumps: tuple = ()

    def value(self, t):  # pragma: no cover - abstract
        raise NotImplementedError

    def rate(self, t):  # pragma: no cover - abstract
        raise NotImplementedError

    def left_value(self, t):
        return self.value(t)

    def __call__(self, t):
        return self.value(t)

    def value_before(self, t0: float) -> float:
        """The value just before ``t0``: what a DC-consistent start at ``t0`` is in equilibrium with."""
        return float(self.left_value(np.asarray(t0, dtype=float)))


@dataclass(frozen=True)
class Step(Waveform):
    """u(t) = amplitude for t ≥ t0, else 0."""

    amplitude: float = 1.0
    t0: float = 0.0

    @property
    def jumps(self):
        return (self.t0,)

    def value(self, t):
        return np.where(np.asarray(t, dtype=float) >= self.t0, self.amplitude, 0.0)

    def left_value(self, t):
        return np.where(np.asarray(t, dtype=float) > self.t0, self.amplitude, 0.0)

    def rate(self, t):
        return np.zeros(np.shape(t))


@dataclass(frozen=True)
class Ramp(Waveform):
    """u(t) rising linearly from 0 at t0 to ``amplitude`` at t0 + rise_time, then constant."""

    amplitude: float = 1.0
    rise_time: float = 1e-3
    t0: float = 0.0

    def __post_init__(self):
        if not self.rise_time > 0:
            raise ValueError(f"rise_time must be positive, got {self.rise_time!r} (a step is Step)")

    def value(self, t):
        return self.amplitude * np.clip((np.asarray(t, dtype=float) - self.t0) / self.rise_time, 0.0, 1.0)

    def rate(self, t):
        t = np.asarray(t, dtype=float)
        return np.where((t >= self.t0) & (t < self.t0 + self.rise_time), self.amplitude / self.rise_time, 0.0)


@dataclass(frozen=True)
class Table(Waveform):
    """u(t) interpolated linearly in a table of (t, value); held at the first and last value outside it."""

    t: tuple
    values: tuple

    def __post_init__(self):
        t, v = np.asarray(self.t, dtype=float), np.asarray(self.values, dtype=float)
        if t.ndim != 1 or t.shape != v.shape or t.size < 2:
            raise ValueError("a table needs matching 1-D arrays of at least two times and values")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ValueError("table times and values must be finite")
        if np.any(np.diff(t) <= 0):
            raise ValueError("table times must increase strictly")

    def value(self, t):
        return np.interp(np.asarray(t, dtype=float), np.asarray(self.t, float), np.asarray(self.values, float))

    def rate(self, t):
        grid, v = np.asarray(self.t, float), np.asarray(self.values, float)
        t = np.asarray(t, dtype=float)
        k = np.clip(np.searchsorted(grid, t, side="right") - 1, 0, grid.size - 2)
        slope = np.diff(v)[k] / np.diff(grid)[k]
        return np.where((t >= grid[0]) & (t < grid[-1]), slope, 0.0)


@dataclass(frozen=True)
class Periodic(Waveform):
    r"""A periodic waveform as a finite Fourier series: u(t) = Re Σ_k a_k e^{j 2π k t / T}, k = 0 … K.

    ``coefficients[0]`` is the mean (real); ``coefficients[k]`` the complex amplitude of harmonic k.  Build one from
    samples over one period with :meth:`from_samples`.
    """

    period: float
    coefficients: tuple

    def __post_init__(self):
        if not self.period > 0:
            raise ValueError(f"period must be positive, got {self.period!r}")
        if len(self.coefficients) < 1:
            raise ValueError("a periodic waveform needs at least its mean")

    @property
    def harmonics(self) -> np.ndarray:
        return np.asarray(self.coefficients, dtype=complex)

    @property
    def frequencies(self) -> np.ndarray:
        """Harmonic frequencies k / T (Hz), k = 0 … K."""
        return np.arange(len(self.coefficients)) / self.period

    @property
    def mean(self) -> float:
        return float(np.real(self.coefficients[0]))

    def value_before(self, t0: float) -> float:
        return self.mean

    def value(self, t):
        t = np.asarray(t, dtype=float)
        a = self.harmonics
        phase = np.exp(2j * np.pi * np.multiply.outer(t, np.arange(a.size)) / self.period)
        return np.real(phase @ a)

    def rate(self, t):
        t = np.asarray(t, dtype=float)
        a = self.harmonics
        jw = 2j * np.pi * np.arange(a.size) / self.period
        return np.real(np.exp(np.multiply.outer(t, jw)) @ (jw * a))

    @classmethod
    def from_samples(cls, t, values, *, period=None, harmonics=None) -> Periodic:
        r"""The Fourier series of the periodic piecewise-linear curve through samples over one period.

        Parameters
        ----------
        t, values : array_like
            Strictly increasing times and the values there.  By default the rows span exactly one period,
            ``period = t[-1] - t[0]`` (so the last row closes the beat; if its value differs from the first, the
            curve jumps at the wrap).  With ``period`` larger than the span, the curve closes linearly from the last
            row to the first one period later.
        harmonics : int, optional
            Highest harmonic kept (default: half the number of rows, the resolution of the samples).

        Notes
        -----
        The coefficients are exact integrals of the piecewise-linear curve (no resampling): over a segment from
        (t_a, f_a) to (t_b, f_b) with slope s, ∫ f e^{-jωt} dt = (f_a E_a − f_b E_b)/(jω) − s (E_a − E_b)/ω²,
        E = e^{-jωt}; the mean is the trapezoidal integral divided by T.
        """
        t = np.asarray(t, dtype=float)
        f = np.asarray(values, dtype=float)
        span = t[-1] - t[0]
        period = span if period is None else float(period)
        if period < span * (1 - 1e-12) or not period > 0:
            raise ValueError(f"period {period:g} s is shorter than the samples' span {span:g} s")
        if period > span * (1 + 1e-12):  # close the curve: back to the first value one period later
            t = np.append(t, t[0] + period)
            f = np.append(f, f[0])
        rows = t.size - (1 if f[-1] == f[0] else 0)
        k_max = max(1, rows // 2) if harmonics is None else int(harmonics)
        if k_max < 0:
            raise ValueError("harmonics must be non-negative")
        ta, tb, fa, fb = t[:-1], t[1:], f[:-1], f[1:]
        mean = float(np.sum(0.5 * (fa + fb) * (tb - ta)) / period)
        k = np.arange(1, k_max + 1)
        omega = 2 * np.pi * k[:, None] / period
        ea, eb = np.exp(-1j * omega * ta), np.exp(-1j * omega * tb)
        slope = (fb - fa) / (tb - ta)
        integral = np.sum((fa * ea - fb * eb) / (1j * omega) - slope * (ea - eb) / omega**2, axis=1)
        coefficients = np.concatenate(([mean], 2.0 * integral / period))  # one-sided amplitudes for k >= 1
        return cls(period=period, coefficients=tuple(coefficients))


# --- the state equations -----------------------------------------------------------------------------------------
@dataclass
class LinearMap:
    """y = X x + u_coefficient u + rate_coefficient du/dt: an output as a linear map of state and input."""

    x: sp.csr_matrix
    u: np.ndarray
    rate: np.ndarray

    def __call__(self, states, inputs, rates=None) -> np.ndarray:
        states = np.atleast_2d(states)
        out = (self.x @ states.T).T + np.multiply.outer(np.asarray(inputs, dtype=float), self.u)
        if rates is not None:
            out = out + np.multiply.outer(np.asarray(rates, dtype=float), self.rate)
        return out

    def rows(self, matrix) -> LinearMap:
        """The map of ``matrix @ y`` (e.g. interpolation to sites)."""
        return LinearMap((matrix @ self.x).tocsr(), matrix @ self.u, matrix @ self.rate)


@dataclass
class StateEquations:
    """M dx/dt + K x = g u(t) of a circuit, and how its unknowns map to circuit quantities.

    Attributes
    ----------
    circuit : Circuit
    mass : (n,) diagonal of M: node capacitances (m³/Pa), then branch inertances (Pa·s²/m³)
    stiffness : (n, n) sparse K (conductances, incidence, resistances; the source's own conductance included)
    dissipation : (n, n) sparse symmetric part of K without the source conductance (power lost = xᵀ D x)
    source_vector : (n,) g
    node_unknown : (n_nodes,) index of each circuit node's pressure in x, −1 for a fixed node
    fixed : dict circuit node -> "open" (P = 0) or "source" (P = u)
    windkessel : dict terminal node name -> index in x of its capacitor pressure
    n_pressures : number of pressure unknowns (free nodes and Windkessel capacitors); flows follow
    source_conductance : the Norton conductance of a pressure source behind an impedance (0 otherwise)
    womersley : the fitted ladder of the Womersley cells (None without them); its ``error`` is the relative error
        of the cells' viscous impedance over ``womersley_band`` (Hz)
    n_pairs : number of Womersley R–L pairs, whose inductor currents are the last unknowns
    reference_impedance : scale of the flows in the factorised matrix (Pa·s/m³)
    hidden : (nodes, neighbour map, flow map, rate coefficients) of the index-2 nodes, see :meth:`pressures`
    """

    circuit: Circuit
    mass: np.ndarray
    stiffness: sp.csr_matrix
    dissipation: sp.csr_matrix
    source_vector: np.ndarray
    node_unknown: np.ndarray
    fixed: dict
    windkessel: dict
    n_pressures: int
    source_kind: str
    source_conductance: float
    reference_impedance: float
    cell_conductance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    hidden: tuple = ()
    womersley: WomersleyLadder | None = None
    womersley_band: float = 0.0
    n_pairs: int = 0

    @property
    def n_unknowns(self) -> int:
        return self.mass.size

    @property
    def network(self) -> Network:
        return self.circuit.network

    def branch_slice(self) -> slice:
        """The branch flows in x (the Womersley pairs' inductor currents, if any, follow them)."""
        return slice(self.n_pressures, self.n_unknowns - self.n_pairs)

    @cached_property
    def pressure_map(self) -> LinearMap:
        """Circuit node pressures as a linear map of (state, u, du/dt), rows = circuit nodes.

        Free nodes read their unknown; an open end is 0; an imposed source pressure is u.  A node with neither
        capacitor nor conductance, joined only to inductive branches (a T-cell junction, or a flow source feeding
        a T cell), is an index-2 unknown: its pressure follows from the derivative of its current law,
        Σ σ_b dQ_b/dt = dJ/dt, and the branch laws σ_b L_b dQ_b/dt = P_j − P_b − σ_b R_b Q_b:

            P_j = (dJ/dt + Σ_b (P_b + σ_b R_b Q_b) / L_b) / Σ_b 1/L_b.

        The trapezoidal rule fixes only the mean of such a pressure over a step and leaves an undamped alternating
        mode in its stored value (a null mode of the scheme that no other unknown sees), so the value reported is
        this relation at the output time, not the stored one.
        """
        c, n = self.circuit, self.n_unknowns
        free = np.flatnonzero(self.node_unknown >= 0)
        base = sp.csr_matrix((np.ones(free.size), (free, self.node_unknown[free])), shape=(c.n_nodes, n))
        u = np.zeros(c.n_nodes)
        for node, what in self.fixed.items():
            u[node] = 1.0 if what == "source" else 0.0
        rate = np.zeros(c.n_nodes)
        if not self.hidden:
            return LinearMap(base, u, rate)
        nodes, neighbours, flows, rate_coefficient = self.hidden
        keep = np.ones(c.n_nodes)
        keep[nodes] = 0.0
        select = sp.csr_matrix((np.ones(nodes.size), (nodes, np.arange(nodes.size))), shape=(c.n_nodes, nodes.size))
        flows_in_x = sp.hstack([sp.csr_matrix((nodes.size, self.n_pressures)), flows]).tocsr()
        x = sp.diags(keep) @ base + select @ (neighbours @ base + flows_in_x)
        u = keep * u + select @ (neighbours @ u)
        rate[nodes] = rate_coefficient
        return LinearMap(x.tocsr(), u, rate)

    @cached_property
    def derivative_map(self) -> LinearMap:
        """dP/dt at the circuit nodes with a capacitor, from M dx/dt = g u − K x; du/dt at an imposed source
        pressure; 0 elsewhere (open ends, nodes without a capacitor)."""
        c, n = self.circuit, self.n_unknowns
        nodes = np.array([i for i in range(c.n_nodes)
                          if self.node_unknown[i] >= 0 and self.mass[self.node_unknown[i]] > 0], dtype=np.int64)
        rows = self.node_unknown[nodes] if nodes.size else np.zeros(0, dtype=np.int64)
        inverse = 1.0 / self.mass[rows]
        pick = sp.csr_matrix((inverse, (nodes, rows)), shape=(c.n_nodes, n))
        rate = np.zeros(c.n_nodes)
        for node, what in self.fixed.items():
            rate[node] = 1.0 if what == "source" else 0.0
        return LinearMap((-(pick @ self.stiffness)).tocsr(), pick @ self.source_vector, rate)

    @cached_property
    def flow_map(self) -> LinearMap:
        """Flows at the sample positions of every vessel: the branch flow plus the boundary's share of the cell's
        shunt current C_k dP/dt + G_k P (as the frequency-domain solver samples them)."""
        c, n = self.circuit, self.n_unknowns
        samples = c.sample_branch.size
        branch = sp.csr_matrix((np.ones(samples), (np.arange(samples), self.n_pressures + c.sample_branch)),
                               shape=(samples, n))
        has_node = c.sample_node >= 0
        node = np.maximum(c.sample_node, 0)
        w_c = np.where(has_node, c.sample_weight * c.cell_compliance[c.sample_cell], 0.0)
        w_g = np.where(has_node, c.sample_weight * self.cell_conductance[c.sample_cell], 0.0)
        at = sp.csr_matrix((np.ones(samples), (np.arange(samples), node)), shape=(samples, c.n_nodes))
        d, p = self.derivative_map.rows(at), self.pressure_map.rows(at)
        x = branch + sp.diags(w_c) @ d.x + sp.diags(w_g) @ p.x
        return LinearMap(x.tocsr(), w_c * d.u + w_g * p.u, w_c * d.rate + w_g * p.rate)

    def pressures(self, states, inputs, rates=None) -> np.ndarray:
        """Circuit node pressures (nt, n_nodes) from states (nt, n), inputs u and rates du/dt (nt,)."""
        return self.pressure_map(states, inputs, rates)

    def energy(self, states) -> np.ndarray:
        """Stored energy ½ Σ C P² + ½ Σ L Q² (J) of each state (rows of ``states``)."""
        states = np.atleast_2d(states)
        return 0.5 * np.sum(self.mass * states**2, axis=1)


def refuse_network(network: Network) -> None:
    """The SolveError of a network the transient cannot take whatever its cells (a mean flow, lumped elements);
    nothing when it can."""
    if network.source.mean_flow:  # (docs/mean-flow.md)
        raise SolveError("[source] mean_flow: the transient has no mean-flow cells (their convective lead "
                         "e^{jw tau} is a time advance, not a lumped element); solve it in the frequency domain")
    if network.elements:  # (their branches and shunts are not among the state equations' cells yet)
        raise SolveError(f"element '{network.elements[0].name}': lumped [[element]]s are not in the transient yet; "
                         "use the periodic synthesis (lineanalog.time.periodic, lineanalog pulse), which solves "
                         "them in the frequency domain, or export the deck to SPICE (lineanalog export)")


def _refusals(network: Network, circuit: Circuit) -> None:
    refuse_network(network)
    exact = CELL_SHAPES.index("exact")
    for layout in circuit.layouts:
        vessel = network.vessels[layout.index]
        if np.any(circuit.cell_shape[layout.cells] == exact):
            raise SolveError(f"vessel '{vessel.name}' uses exact cells, which exist only in the frequency domain "
                             "(their two-port is a hyperbolic function of frequency); simulate the transient with "
                             "lumped cells: shape='pi' (or 'T', 'gamma'), on the command line --shape pi")
        if vessel.viscous not in ("none", "poiseuille", "womersley"):
            raise SolveError(f"vessel '{vessel.name}' has viscous = '{vessel.viscous}', an impedance that depends on "
                             "frequency (a convolution in time); the transient supports viscous 'none' and "
                             "'poiseuille' — for Womersley losses use the periodic synthesis "
                             "(lineanalog.time.periodic, lineanalog pulse)")
        if vessel.wall not in ("elastic", "conductance"):
            raise SolveError(f"vessel '{vessel.name}' has wall = '{vessel.wall}', a viscoelastic wall whose "
                             "admittance depends on frequency; the transient supports 'elastic' and 'conductance' "
                             "walls — use the periodic synthesis (lineanalog.time.periodic, lineanalog pulse) for it")
    for node, termination in network.terminations.items():
        if isinstance(termination, ImpedanceTable):
            raise SolveError(f"termination at node '{node}' is an impedance table over frequency, which has no "
                             "circuit in the time domain; use a resistance or Windkessel termination for the "
                             "transient, or the periodic synthesis (lineanalog.time.periodic, lineanalog pulse)")
        if termination.kind == "structured-tree":
            raise SolveError(f"termination at node '{node}' is a structured tree, whose impedance is known in the "
                             "frequency domain only (no rational approximation of it exists yet); use the periodic "
                             "synthesis (lineanalog.time.periodic, lineanalog pulse), or a Windkessel for the "
                             "transient")
        if not isinstance(termination, (Matched, Open, Closed, Resistance, Windkessel)):
            raise SolveError(f"termination at node '{node}' ({termination.kind}) has no time-domain model")


def state_equations(network: Network, *, circuit: Circuit | None = None, shape: str | None = None,
                    f_max: float | None = None, womersley_band: float | str | None = None,
                    womersley_tolerance: float = DEFAULT_TOLERANCE) -> StateEquations:
    """Assemble M, K and g of ``network``'s lumped circuit (see the module notes).

    Parameters
    ----------
    network : Network
    circuit : Circuit, optional
        A circuit already built (its cells are used as they are).
    shape, f_max :
        Passed to :func:`~lineanalog.circuit.cells.build_circuit` when ``circuit`` is not given.
    womersley_band : float or "cutoff", optional
        The highest frequency (Hz) over which Womersley cells' viscous impedance is fitted by R–L pairs (default
        ``f_max``, else the network's highest frequency); ``"cutoff"`` (and the default when neither is positive):
        the lowest cut-off of the Womersley cells, everything the ladder carries (what a step excites).
    womersley_tolerance : float
        The relative error of the viscous factor φ allowed over that band
        (:func:`~lineanalog.physics.womersley_ladder.fit_womersley_ladder`); the error reached is
        ``womersley.error``.

    Raises
    ------
    SolveError
        For what has no time-domain circuit (exact cells, frequency-dependent losses, impedance tables).
    """
    if circuit is None:
        circuit = build_circuit(network, f_max, shape=shape)
    _refusals(network, circuit)
    n_nodes, nb = circuit.n_nodes, circuit.n_branches
    source = network.source
    root = circuit.node_index[source.node]
    fixed = {}
    for node, termination in network.terminations.items():
        if isinstance(termination, Open):
            fixed[circuit.node_index[node]] = "open"
    if source.kind == "pressure" and source.impedance is None:
        fixed[root] = "source"
    node_unknown = np.full(n_nodes, -1)
    free = np.array([i for i in range(n_nodes) if i not in fixed], dtype=np.int64)
    node_unknown[free] = np.arange(free.size)
    windkessel = {}
    extra = free.size
    for node, termination in network.terminations.items():
        if isinstance(termination, Windkessel) and termination.r1 > 0 and termination.r2 > 0 \
                and termination.compliance > 0:
            windkessel[node] = extra
            extra += 1
    n_pressures = extra
    ladder, band, pair_branch, pair_resistance, pair_inertance = _womersley_pairs(
        network, circuit, f_max, womersley_band, womersley_tolerance)
    n_pairs = pair_branch.size
    n = n_pressures + nb + n_pairs

    mass = np.zeros(n)
    node_capacitance = circuit.shunt_map @ circuit.cell_compliance
    mass[node_unknown[free]] = node_capacitance[free]
    mass[n_pressures:n_pressures + nb] = circuit.series_map @ circuit.cell_inertance
    mass[n_pressures + nb:] = pair_inertance
    branch_resistance = circuit.series_map @ circuit.cell_resistance

    # conductances to ground and between pressure unknowns, as (row, col, value) of a symmetric matrix
    rows, cols, vals = [], [], []

    def ground(i, g):
        rows.append(i), cols.append(i), vals.append(g)

    def couple(i, j, g):
        rows.extend([i, j, i, j]), cols.extend([i, j, j, i]), vals.extend([g, g, -g, -g])

    cell_conductance = np.zeros(circuit.n_cells)
    for layout in circuit.layouts:
        vessel = network.vessels[layout.index]
        if vessel.wall == "conductance":
            cell_conductance[layout.cells] = (float(vessel.wall_parameters["conductance_per_length"])
                                              * circuit.cell_length[layout.cells])
    node_conductance = circuit.shunt_map @ cell_conductance
    for i in free:
        if node_conductance[i] != 0:
            ground(node_unknown[i], node_conductance[i])
    for node, termination in network.terminations.items():
        i = circuit.node_index[node]
        if i in fixed:
            continue
        row = node_unknown[i]
        if isinstance(termination, Matched):  # (a matched end has one vessel: the netlist reader requires it)
            (vessel, end), = network.vessels_at(node)
            ground(row, float(vessel.characteristic_admittance(0.0 if end == "proximal" else vessel.length)))
        elif isinstance(termination, Resistance):
            ground(row, 1.0 / termination.resistance)
        elif isinstance(termination, Windkessel):
            r1, r2, c = termination.r1, termination.r2, termination.compliance
            if node in windkessel:  # R1 to the capacitor node, R2 and C from it to ground
                w = windkessel[node]
                couple(row, w, 1.0 / r1)
                ground(w, 1.0 / r2)
                mass[w] = c
            elif r2 == 0 or c == 0:  # the capacitor is shorted, or absent: a resistance R1 (+ R2)
                ground(row, 1.0 / (r1 + (r2 if c == 0 else 0.0)))
            else:  # r1 = 0: R2 ∥ C at the node itself
                ground(row, 1.0 / r2)
                mass[row] += c
    # each Womersley pair R_p ∥ L_p carries the branch flow Q_b: its voltage R_p (Q_b − I_p) adds to the branch
    # law, and L_p dI_p/dt = R_p (Q_b − I_p) is its own row; the block R_p [[1, −1], [−1, 1]] is symmetric and
    # positive semi-definite (power lost R_p (Q_b − I_p)²)
    pair_rows = n_pressures + nb + np.arange(n_pairs)
    flow_rows = n_pressures + pair_branch
    rows += list(flow_rows) + list(pair_rows) + list(flow_rows) + list(pair_rows)
    cols += list(flow_rows) + list(pair_rows) + list(pair_rows) + list(flow_rows)
    vals += list(pair_resistance) * 2 + list(-pair_resistance) * 2
    dissipation_pp = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
    dissipation = dissipation_pp + sp.diags(np.concatenate([np.zeros(n_pressures), branch_resistance,
                                                            np.zeros(n_pairs)]))

    # incidence: node rows get +Q for branches leaving, −Q for branches entering; branch rows the transpose, negated
    source_vector = np.zeros(n)
    inc_rows, inc_cols, inc_vals = [], [], []
    for b in range(nb):
        for node, sign in ((circuit.branch_from[b], 1.0), (circuit.branch_to[b], -1.0)):
            i = node_unknown[node]
            if i >= 0:
                inc_rows += [i, n_pressures + b]
                inc_cols += [n_pressures + b, i]
                inc_vals += [sign, -sign]
            elif fixed[node] == "source":  # the imposed pressure drives the branch row
                source_vector[n_pressures + b] += sign
    incidence = sp.csr_matrix((inc_vals, (inc_rows, inc_cols)), shape=(n, n))

    source_conductance = 0.0
    if source.kind == "flow":
        source_vector[node_unknown[root]] = 1.0
    elif source.impedance is not None:
        if isinstance(source.impedance, str):  # "matched": the parallel lossless Z0 of the vessels at the node
            source_conductance = sum(float(v.characteristic_admittance(0.0 if end == "proximal" else v.length))
                                     for v, end in network.vessels_at(source.node))
        else:
            source_conductance = 1.0 / float(source.impedance)
        source_vector[node_unknown[root]] = source_conductance  # Norton: u / Z_s injected, 1 / Z_s to ground
    stiffness = (dissipation + incidence).tocsr()
    if source_conductance:
        stiffness = (stiffness + sp.csr_matrix(([source_conductance], ([node_unknown[root]], [node_unknown[root]])),
                                               shape=(n, n))).tocsr()
    hidden = _hidden_constraints(circuit, node_unknown, mass, stiffness, source_vector, n_pressures,
                                 branch_resistance, pair_branch, pair_resistance)
    return StateEquations(circuit=circuit, mass=mass, stiffness=stiffness, dissipation=dissipation.tocsr(),
                          source_vector=source_vector, node_unknown=node_unknown, fixed=fixed, windkessel=windkessel,
                          n_pressures=n_pressures, source_kind=source.kind, source_conductance=source_conductance,
                          reference_impedance=reference_impedance(circuit), cell_conductance=cell_conductance,
                          hidden=hidden, womersley=ladder, womersley_band=band, n_pairs=n_pairs)


def _womersley_pairs(network, circuit, f_max, band, tolerance):
    """(ladder or None, band in Hz, pair branch, pair R, pair L) of
    :func:`~lineanalog.circuit.womersley_pairs.womersley_pairs`, the band ``f_max`` when none is given."""
    pairs = womersley_pairs(circuit, f_max if band is None and f_max is not None and f_max > 0 else band, tolerance)
    if pairs is None:
        empty = np.zeros(0)
        return None, 0.0, np.zeros(0, dtype=np.int64), empty, empty
    return pairs.ladder, pairs.band, pairs.branch, pairs.resistance, pairs.inductance


def _hidden_constraints(circuit, node_unknown, mass, stiffness, source_vector, n_pressures, branch_resistance,
                        pair_branch, pair_resistance):
    """The index-2 nodes and the maps of :meth:`StateEquations.pressures` (empty tuple when there are none).

    A branch with Womersley pairs has the voltage R_b Q_b + Σ_p R_p (Q_b − I_p) across its resistances: the
    pairs add to its Q coefficient and give the pair currents their own."""
    nb = circuit.n_branches
    inertance = mass[n_pressures:n_pressures + nb]
    total_resistance = branch_resistance + np.bincount(pair_branch, pair_resistance, minlength=nb)
    pairs_of = {}
    for p, b in enumerate(pair_branch):
        pairs_of.setdefault(int(b), []).append(p)
    diagonal = stiffness.diagonal()
    candidates = [i for i in range(circuit.n_nodes)
                  if node_unknown[i] >= 0 and mass[node_unknown[i]] == 0 and diagonal[node_unknown[i]] == 0]
    if not candidates:
        return ()
    candidate_set = set(candidates)
    nodes, n_rows, n_cols, n_vals, q_rows, q_cols, q_vals, rate = [], [], [], [], [], [], [], []
    for j in candidates:
        leaving = np.flatnonzero(circuit.branch_from == j)
        entering = np.flatnonzero(circuit.branch_to == j)
        others = np.concatenate([circuit.branch_to[leaving], circuit.branch_from[entering]])
        if any(o in candidate_set for o in others):  # two hidden nodes side by side: keep the stored value
            continue
        branches = np.concatenate([leaving, entering])
        sigma = np.concatenate([np.ones(leaving.size), -np.ones(entering.size)])
        inverse = 1.0 / inertance[branches]
        total = inverse.sum()
        row = len(nodes)
        nodes.append(j)
        n_rows += [row] * branches.size
        n_cols += list(others)
        n_vals += list(inverse / total)
        q_rows += [row] * branches.size
        q_cols += list(branches)
        q_vals += list(sigma * total_resistance[branches] * inverse / total)
        for b, sign, weight in zip(branches, sigma, inverse / total):
            for p in pairs_of.get(int(b), ()):
                q_rows.append(row), q_cols.append(nb + p), q_vals.append(-sign * pair_resistance[p] * weight)
        rate.append(source_vector[node_unknown[j]] / total)
    if not nodes:
        return ()
    neighbours = sp.csr_matrix((n_vals, (n_rows, n_cols)), shape=(len(nodes), circuit.n_nodes))
    flows = sp.csr_matrix((q_vals, (q_rows, q_cols)), shape=(len(nodes), nb + pair_branch.size))
    return np.array(nodes, dtype=np.int64), neighbours, flows, np.array(rate)


def default_time_step(equations: StateEquations, fraction: float = 0.5) -> float:
    """``fraction`` of the shortest cell transit time sqrt(L_k C_k) (s).

    A T or pi ladder rings at up to its cut-off ω_c = 2 / sqrt(L_k C_k); with h = τ/2 the trapezoidal rule's
    frequency warping there is tan(ω_c h/2)/(ω_c h/2) − 1 = 9 %, and 0.2 % at a tenth of the cut-off.
    """
    c = equations.circuit
    return float(fraction * np.min(np.sqrt(c.cell_inertance * c.cell_compliance)))


# --- the integrator ---------------------------------------------------------------------------------------------
class _Integrator:
    """The factorised matrix of one step size and scheme, and the step loop."""

    def __init__(self, equations: StateEquations, dt: float, scheme: str):
        if scheme not in SCHEMES:
            raise ValueError(f"unknown scheme {scheme!r}; expected one of {', '.join(SCHEMES)}")
        if not dt > 0:
            raise ValueError(f"the time step must be positive, got {dt!r}")
        self.eq, self.dt, self.scheme = equations, dt, scheme
        n, m = equations.n_unknowns, equations.mass
        z = equations.reference_impedance
        # unknowns scaled to pressures (flows times Z_ref), node rows times Z_ref: entries of order one
        self.col = np.concatenate([np.ones(equations.n_pressures), np.full(n - equations.n_pressures, 1.0 / z)])
        self.row = np.concatenate([np.full(equations.n_pressures, z), np.ones(n - equations.n_pressures)])
        factor = 2.0 if scheme == "trapezoidal" else 1.0
        self.m_over_h = factor * m / dt  # 2M/h (trapezoid, also BE with h/2) or M/h (BE)
        matrix = sp.diags(self.m_over_h) + equations.stiffness
        scaled = sp.diags(self.row) @ matrix @ sp.diags(self.col)
        try:
            self.lu = spla.splu(sp.csc_matrix(scaled))
        except RuntimeError as error:
            raise SolveError(f"the time-step matrix is singular ({error}); the circuit has no unique solution "
                             "(a node with nothing to ground and no flow path?)") from None
        self.differential = (m > 0).astype(float)
        self.history = sp.diags(self.differential) @ (sp.diags(self.m_over_h) - equations.stiffness)
        self.history = self.history.tocsr()
        self.g = equations.source_vector

    def solve(self, rhs):
        return self.col * self.lu.solve(self.row * rhs)

    def factors(self, stepping):
        """SuperLU's factors laid out for the compiled loop (made once per integrator)."""
        if getattr(self, "_factors", None) is None:
            self._factors = stepping.Factors(self.lu, self.row, self.col)
        return self._factors

    def trapezoid(self, x, u_now, u_next):
        return self.solve(self.g * u_next + self.differential * self.g * u_now + self.history @ x)

    def backward_euler(self, x, u_next):
        """One backward-Euler step of the size this matrix was made for (h/2 for the trapezoidal matrix)."""
        return self.solve(self.g * u_next + self.m_over_h * x)


def steady_state(equations: StateEquations, u: float) -> np.ndarray:
    """The DC solution K x = g u (inductors short, capacitors open) for a constant input ``u``."""
    n = equations.n_unknowns
    if u == 0:
        return np.zeros(n)
    z = equations.reference_impedance
    col = np.concatenate([np.ones(equations.n_pressures), np.full(n - equations.n_pressures, 1.0 / z)])
    row = np.concatenate([np.full(equations.n_pressures, z), np.ones(n - equations.n_pressures)])
    matrix = sp.csc_matrix(sp.diags(row) @ equations.stiffness @ sp.diags(col))
    try:
        x = col * spla.splu(matrix).solve(row * equations.source_vector * u)
    except RuntimeError:
        raise SolveError("the circuit has no unique steady state to start from: no path for steady flow to the "
                         "reference pressure (closed or matched-lossy ends only), or a loop without resistance; "
                         "start from rest (initial='rest') or add a resistive termination") from None
    if not np.all(np.isfinite(x)):
        raise SolveError("the steady state to start from is not finite (the circuit is singular at 0 Hz)")
    return x


# --- results ----------------------------------------------------------------------------------------------------
@dataclass
class Transient:
    """The response of a circuit in time.

    Attributes
    ----------
    equations : StateEquations
    t : (nt,) output times, s
    states : (nt, n) the unknowns at those times (None when only sites were kept)
    inputs : (nt,) the source value u(t)
    rates : (nt,) its rate du/dt (for index-2 node pressures)
    dt : time step, s
    scheme : str
    sites : list of (vessel name, s)
    site_pressure, site_flow : (nt, n_sites), Pa and m³/s
    metadata : dict (beats run, periodicity change, ...)
    """

    equations: StateEquations
    t: np.ndarray
    states: np.ndarray | None
    inputs: np.ndarray
    dt: float
    scheme: str
    rates: np.ndarray | None = None
    sites: list = field(default_factory=list)
    site_pressure: np.ndarray | None = None
    site_flow: np.ndarray | None = None
    metadata: dict = field(default_factory=dict)

    @property
    def network(self) -> Network:
        return self.equations.network

    @property
    def circuit(self) -> Circuit:
        return self.equations.circuit

    def _need_states(self):
        if self.states is None:
            raise ValueError("this transient kept only its sites (everywhere=False); ask for sites or rerun")
        return self.states

    @property
    def pressure_nodes(self) -> np.ndarray:
        """Pressure (Pa) at every circuit node, (nt, n_nodes)."""
        return self.equations.pressures(self._need_states(), self.inputs, self.rates)

    @property
    def branch_flow(self) -> np.ndarray:
        """Flow (m³/s) in every series branch, (nt, n_branches)."""
        return self._need_states()[:, self.equations.branch_slice()]

    @property
    def flow_samples(self) -> np.ndarray:
        """Flow at the sample positions of every vessel (:attr:`VesselLayout.flow_positions`), (nt, n_samples)."""
        return self.equations.flow_map(self._need_states(), self.inputs, self.rates)

    def node_pressure(self, node: str) -> np.ndarray:
        return self.pressure_nodes[:, self.circuit.node_index[node]]

    def pressure_profile(self, vessel: str):
        """(positions s, pressures (nt, n)) at the circuit nodes of ``vessel``."""
        layout = self.circuit.layout(vessel)
        return layout.pressure_positions, self.pressure_nodes[:, layout.pressure_nodes]

    def flow_profile(self, vessel: str):
        layout = self.circuit.layout(vessel)
        return layout.flow_positions, self.flow_samples[:, layout.flow_samples]

    def pressure(self, vessel: str, s):
        """Pressure (Pa) at ``s`` (m) along ``vessel``, linear between circuit nodes; (nt,) or (nt, len(s))."""
        return _interpolate(self.network, vessel, s, *self.pressure_profile(vessel))

    def flow(self, vessel: str, s):
        """Flow (m³/s, positive distally) at ``s`` along ``vessel``."""
        return _interpolate(self.network, vessel, s, *self.flow_profile(vessel))

    def forward_backward(self, vessel: str, s):
        """P± = (P ± Z0 Q)/2 with the lossless Z0 = ρc/A0 at s: the distally and proximally running waves."""
        z0 = self.network.vessel(vessel).characteristic_impedance(np.asarray(s, dtype=float))
        p, q = self.pressure(vessel, s), self.flow(vessel, s)
        return 0.5 * (p + z0 * q), 0.5 * (p - z0 * q)

    # --- energy ------------------------------------------------------------------------------------------------
    def stored_energy(self) -> np.ndarray:
        """½ Σ C P² + ½ Σ L Q² over the circuit (Windkessel capacitors included), J, (nt,)."""
        return self.equations.energy(self._need_states())

    def source_power(self) -> np.ndarray:
        """Power the source delivers to the circuit, W, (nt,): P × Q at the source node, Q leaving the source."""
        eq, x, u = self.equations, self._need_states(), self.inputs
        root = self.circuit.node_index[self.network.source.node]
        if eq.source_kind == "flow":
            return self.pressure_nodes[:, root] * u
        if eq.node_unknown[root] >= 0:  # behind an impedance: P_root × (u − P_root)/Z_s
            p = self.pressure_nodes[:, root]
            return p * eq.source_conductance * (u - p)
        branch = x[:, eq.branch_slice()]  # imposed: u × the flows leaving the node
        c = self.circuit
        leaving = np.where(c.branch_from == root, 1.0, 0.0) - np.where(c.branch_to == root, 1.0, 0.0)
        return u * (branch @ leaving)

    def dissipated_power(self) -> np.ndarray:
        """Power lost in resistances and conductances (terminations, Windkessels, Poiseuille, walls), W, (nt,)."""
        x = self._need_states()
        return np.einsum("ti,ti->t", x, (self.equations.dissipation @ x.T).T)

    def work(self) -> np.ndarray:
        """Cumulative ∫ (source power − dissipated power) dt by the trapezoidal rule over the output times, J."""
        net = self.source_power() - self.dissipated_power()
        return np.concatenate(([0.0], np.cumsum(0.5 * (net[1:] + net[:-1]) * np.diff(self.t))))


def _interpolate(network, vessel, s, positions, values):
    v = network.vessel(vessel)
    s_arr = np.atleast_1d(np.asarray(s, dtype=float))
    if np.any(s_arr < 0) or np.any(s_arr > v.length * (1 + 1e-12)):
        raise ValueError(f"s must lie in [0, {v.length:g}] m along vessel '{v.name}'")
    out = np.empty((values.shape[0], s_arr.size))
    for j, sj in enumerate(s_arr):
        k = int(np.clip(np.searchsorted(positions, sj) - 1, 0, positions.size - 2))
        w = (sj - positions[k]) / (positions[k + 1] - positions[k])
        out[:, j] = (1 - w) * values[:, k] + w * values[:, k + 1]
    return out if np.ndim(s) else out[:, 0]


def site_maps(equations: StateEquations, sites) -> tuple[LinearMap, LinearMap]:
    """Pressure and flow at sites (vessel, s) as linear maps of (state, u, du/dt): linear interpolation between a
    vessel's circuit nodes and between its flow samples."""
    c = equations.circuit
    p_rows, p_cols, p_vals, q_rows, q_cols, q_vals = [], [], [], [], [], []
    for j, (name, s) in enumerate(sites):
        vessel = equations.network.vessel(name)
        if not 0 <= s <= vessel.length * (1 + 1e-12):
            raise ValueError(f"site s = {s:g} m is outside vessel '{name}' (length {vessel.length:g} m)")
        layout = c.layout(name)
        for k, w in _weights(layout.pressure_positions, s):
            p_rows.append(j), p_cols.append(layout.pressure_nodes[k]), p_vals.append(w)
        for k, w in _weights(layout.flow_positions, s):
            q_rows.append(j), q_cols.append(layout.flow_samples.start + k), q_vals.append(w)
    pressure = sp.csr_matrix((p_vals, (p_rows, p_cols)), shape=(len(sites), c.n_nodes))
    flow = sp.csr_matrix((q_vals, (q_rows, q_cols)), shape=(len(sites), c.sample_branch.size))
    return equations.pressure_map.rows(pressure), equations.flow_map.rows(flow)


def _weights(positions, s):
    """Linear-interpolation weights [(index, weight)] of position s among increasing ``positions``."""
    k = int(np.clip(np.searchsorted(positions, s) - 1, 0, positions.size - 2))
    w = (s - positions[k]) / (positions[k + 1] - positions[k])
    return [(k, 1.0 - w), (k + 1, w)]


def terminal_sites(network: Network, include_source: bool = True) -> list:
    """(vessel, s) at the source node (first) and at every terminal: the vessel end at that node."""
    sites, names = [], []
    nodes = ([network.source.node] if include_source else []) + list(network.terminal_nodes)
    for node in nodes:
        vessel, end = network.vessels_at(node)[0]
        sites.append((vessel.name, 0.0 if end == "proximal" else vessel.length))
        names.append(node)
    return sites


def path_sites(circuit: Circuit, terminal: str):
    """The circuit's pressure nodes along the path from the source node to ``terminal``, as sites.

    Returns (distance from the source (m), sites [(vessel, s)], sign (+1 where the path runs proximal → distal,
    −1 against, to turn site flows into flows away from the source), Z0 (lossless, at each site)); a node where two
    vessels of the path meet appears once.
    """
    distance, sites, sign, z0 = [], [], [], []
    offset = 0.0
    for vessel, along in circuit.network.path_segments(terminal):
        s = circuit.layout(vessel.name).pressure_positions
        s = s if along else s[::-1]
        d = offset + (s if along else vessel.length - s)
        start = 1 if sites else 0  # the join node is already there
        distance += list(d[start:])
        sites += [(vessel.name, float(x)) for x in s[start:]]
        sign += [1.0 if along else -1.0] * (s.size - start)
        z0 += list(np.atleast_1d(vessel.characteristic_impedance(s[start:])))
        offset += vessel.length
    return np.array(distance), sites, np.array(sign), np.array(z0)


def path_profile(result, terminal: str):
    """Pressure and flow along the path from the source node to ``terminal``, at the circuit's pressure nodes.

    ``result`` is a :class:`Transient` (kept everywhere) or a :class:`~lineanalog.time.periodic.PeriodicSolution`.
    Returns (distance from the source (m), P (nt, m), Q (nt, m) positive away from the source, Z0 (m,) the local
    lossless characteristic impedance); a node where two vessels of the path meet appears once.  The forward
    (away from the source) and backward waves are P± = (P ± Z0 Q) / 2.
    """
    network, circuit = result.network, result.circuit
    pressure, flow = result.pressure_nodes, result.flow_samples
    distance, p_parts, q_parts, z_parts = [], [], [], []
    offset = 0.0
    for vessel, along in network.path_segments(terminal):
        layout = circuit.layout(vessel.name)
        s = layout.pressure_positions
        p = pressure[:, layout.pressure_nodes]
        q_samples = flow[:, layout.flow_samples]
        q = np.column_stack([np.interp(s, layout.flow_positions, row) for row in q_samples]).T \
            if q_samples.shape[0] else np.zeros_like(p)
        z0 = vessel.characteristic_impedance(s)
        d = offset + s
        if not along:
            p, q, z0, d = p[:, ::-1], -q[:, ::-1], z0[::-1], offset + vessel.length - s[::-1]
        start = 1 if distance else 0  # the join node is already there
        distance.append(d[start:])
        p_parts.append(p[:, start:])
        q_parts.append(q[:, start:])
        z_parts.append(np.asarray(z0)[start:])
        offset += vessel.length
    return (np.concatenate(distance), np.concatenate(p_parts, axis=1), np.concatenate(q_parts, axis=1),
            np.concatenate(z_parts))


# --- simulation -------------------------------------------------------------------------------------------------
def _as_equations(network_or_equations, circuit, shape, f_max) -> StateEquations:
    if isinstance(network_or_equations, StateEquations):
        return network_or_equations
    return state_equations(network_or_equations, circuit=circuit, shape=shape, f_max=f_max)


def simulate(network, waveform: Waveform, t_end: float, dt: float | None = None, *, stride: int = 1,
             sites=None, everywhere: bool = True, initial="rest", scheme: str = "trapezoidal",
             damp_breakpoints: bool = True, circuit: Circuit | None = None, shape: str | None = None,
             f_max: float | None = None, t_start: float = 0.0) -> Transient:
    """Integrate the circuit's state equations from ``t_start`` to ``t_end``.

    Parameters
    ----------
    network : Network or StateEquations
        The network (its source says where u acts and whether it is a flow or a pressure), or equations already
        assembled by :func:`state_equations`.
    waveform : Waveform
        The source value u(t): :class:`Step`, :class:`Ramp`, :class:`Table` or :class:`Periodic` (SI: m³/s or
        Pa).  It replaces the netlist's source amplitude.
    t_end : float
        End time, s.
    dt : float, optional
        Time step (default :func:`default_time_step`).  The grid is t_start + n dt; t_end is rounded up to it.
    stride : int
        Keep every ``stride``-th step (the first and last are always kept).
    sites : list of (vessel name, s), optional
        Positions where P and Q are recorded at every kept step (``site_pressure``, ``site_flow``).
    everywhere : bool
        Keep the whole state at the kept steps (needed for profiles, energy and wave diagrams).
    initial : "rest", "steady" or array
        Zero state, the DC state for the input just before ``t_start``, or a state vector.
    scheme : "trapezoidal" or "backward-euler"
        The integrator; backward Euler is first order and dissipative, offered for comparison.
    damp_breakpoints : bool
        Take two backward-Euler half steps at the start and at every jump of the input (trapezoidal only).

    Returns
    -------
    Transient

    Examples
    --------
    A matched uniform tube driven by a flow ramp: once it has passed, the pressure is Z0 times the flow.

    >>> import lineanalog
    >>> from lineanalog.time.transient import Ramp, simulate
    >>> net = lineanalog.examples.load("uniform-matched")
    >>> run = simulate(net, Ramp(1e-6, rise_time=0.01), t_end=0.08)
    >>> z0 = net.vessels[0].characteristic_impedance(0.0)
    >>> bool(abs(run.node_pressure("out")[-1] / (z0 * 1e-6) - 1) < 0.01)
    True
    """
    eq = _as_equations(network, circuit, shape, f_max)
    dt = default_time_step(eq) if dt is None else float(dt)
    if not t_end > t_start:
        raise ValueError(f"t_end ({t_end:g} s) must be after t_start ({t_start:g} s)")
    # the grid is t_start + n dt; 1e-9 of a step absorbs the rounding of a t_end meant to lie on it
    n_steps = int(np.ceil((t_end - t_start) / dt - 1e-9))
    integrator = _Integrator(eq, dt, scheme)
    if isinstance(initial, str):
        if initial == "rest":
            x = np.zeros(eq.n_unknowns)
        elif initial == "steady":
            x = steady_state(eq, waveform.value_before(t_start))
        else:
            raise ValueError(f"initial must be 'rest', 'steady' or a state vector, not {initial!r}")
    else:
        x = np.array(initial, dtype=float)
    return _run(integrator, waveform, x, t_start, n_steps, stride=stride, sites=sites, everywhere=everywhere,
                damp_breakpoints=damp_breakpoints)


_TRAPEZOID, _HALF_STEPS, _BACKWARD_EULER = 0, 1, 2  # step kinds (as in lineanalog.time.stepping)


def _step_plan(integrator, waveform, t, u, u_left, breaks):
    """Per step n = 1 … n_steps: its kind and the two input values it uses (start and end of the step for the
    trapezoid; the mid-step value and the end value for the two backward-Euler half steps at a breakpoint)."""
    n_steps = t.size - 1
    if integrator.scheme == "backward-euler":
        return np.full(n_steps, _BACKWARD_EULER, dtype=np.int8), np.zeros(n_steps), u[1:].copy()
    kinds = np.where(breaks[:-1], _HALF_STEPS, _TRAPEZOID).astype(np.int8)
    first = u[:-1].copy()
    at_breaks = np.flatnonzero(breaks[:-1])
    if at_breaks.size:
        first[at_breaks] = np.asarray(waveform.value(t[at_breaks] + 0.5 * integrator.dt), dtype=float)
    return kinds, first, u_left[1:].copy()


def _compiled_steps(n_unknowns: int, n_steps: int):
    """The compiled step loop (:mod:`lineanalog.time.stepping`) when it pays
    (:func:`lineanalog.compiled.compiled_module`; the Python loop costs about 30 µs per step plus 30 ns per unknown and
    step, measured here)."""
    from lineanalog.compiled import compiled_module

    return compiled_module("lineanalog.time.stepping", n_steps * (30e-6 + 30e-9 * n_unknowns))


def _add_input_terms(values, inputs, rates, linear_map: LinearMap) -> np.ndarray:
    """``values`` (kept steps × sites, the state part) plus the terms in u and du/dt, in place and only in the
    columns that have them (few sites see the input directly: at 3883 sites of ADAN56 the full outer products
    had taken 5 s of a 23 s run)."""
    for coefficients, series in ((linear_map.u, inputs), (linear_map.rate, rates)):
        columns = np.flatnonzero(coefficients)
        if columns.size:
            values[:, columns] += np.multiply.outer(series, coefficients[columns])
    return values


def _run(integrator: _Integrator, waveform, x, t_start, n_steps, *, stride, sites, everywhere, damp_breakpoints,
         values=None) -> Transient:
    eq, dt = integrator.eq, integrator.dt
    stride = max(1, int(stride))
    t = t_start + dt * np.arange(n_steps + 1)
    u = np.asarray(waveform.value(t), dtype=float) if values is None else values
    u_left = np.asarray(waveform.left_value(t), dtype=float) if values is None else values
    breaks = np.zeros(n_steps + 1, dtype=bool)
    if damp_breakpoints and integrator.scheme == "trapezoidal":
        breaks[0] = True
        for jump in waveform.jumps:
            k = (jump - t_start) / dt
            if 0 < k <= n_steps:
                # a jump between grid points takes effect at the next one; 1e-9 of a step absorbs rounding
                breaks[int(np.ceil(k - 1e-9))] = True
    keep = np.zeros(n_steps + 1, dtype=bool)
    keep[::stride] = True
    keep[-1] = True
    kept = np.flatnonzero(keep)
    sites = list(sites or [])
    states = np.empty((kept.size, eq.n_unknowns)) if everywhere else None
    if sites:
        p_map, q_map = site_maps(eq, sites)
        site_p, site_q = np.empty((kept.size, len(sites))), np.empty((kept.size, len(sites)))
    kinds, first, second = _step_plan(integrator, waveform, t, u, u_left, breaks)
    stepping = _compiled_steps(eq.n_unknowns, n_steps)
    if stepping is not None:
        site_map = sp.vstack([p_map.x, q_map.x]).tocsr() if sites else sp.csr_matrix((0, eq.n_unknowns))
        site_out = np.empty((kept.size, site_map.shape[0]))
        x = np.array(x, dtype=float)
        stepping.run_steps(integrator.factors(stepping), kinds, first, second, keep, x, integrator.g,
                           integrator.m_over_h, integrator.differential, integrator.history,
                           states if everywhere else np.empty((0, eq.n_unknowns)), site_map, site_out)
        from lineanalog.compiled import kind_done

        kind_done("stepping")  # compiled and run: its stamp for the next job (lineanalog.compiled.KINDS)
        if sites:
            site_p, site_q = site_out[:, :len(sites)], site_out[:, len(sites):]
    else:
        row = 0
        for n in range(n_steps + 1):
            if n > 0:
                if kinds[n - 1] == _BACKWARD_EULER:
                    x = integrator.backward_euler(x, second[n - 1])
                elif kinds[n - 1] == _HALF_STEPS:
                    x = integrator.backward_euler(x, first[n - 1])
                    x = integrator.backward_euler(x, second[n - 1])
                else:
                    x = integrator.trapezoid(x, first[n - 1], second[n - 1])
            if keep[n]:
                if everywhere:
                    states[row] = x
                if sites:
                    site_p[row] = p_map.x @ x
                    site_q[row] = q_map.x @ x
                row += 1
    rates = np.asarray(waveform.rate(t[kept]), dtype=float)
    result = Transient(equations=eq, t=t[kept], states=states, inputs=u[kept], dt=dt, scheme=integrator.scheme,
                       rates=rates, sites=sites)
    if sites:
        result.site_pressure = _add_input_terms(site_p, u[kept], rates, p_map)
        result.site_flow = _add_input_terms(site_q, u[kept], rates, q_map)
    result.metadata["final_state"] = x
    return result


def run_to_periodicity(network, waveform: Periodic, *, dt: float | None = None, steps_per_period: int | None = None,
                       tolerance: float = 1e-6, max_periods: int = 200, min_periods: int = 2, stride: int = 1,
                       sites=None, everywhere: bool = True, initial="steady", circuit: Circuit | None = None,
                       shape: str | None = None, f_max: float | None = None) -> Transient:
    """Run the transient period after period until it repeats; return the last period.

    The grid has an integer number of steps per period (``steps_per_period``, default the period over
    :func:`default_time_step`, rounded up).  The run stops when the largest change of any unknown from one period
    to the next, at the same phase, is below ``tolerance`` times the largest swing of that kind of unknown
    (pressures, flows) over the period.  The start is the DC state for the waveform's mean (``initial="steady"``).

    Returns
    -------
    Transient
        The last period, t from 0 to T (both ends kept); ``metadata["periods"]`` how many were run and
        ``metadata["change"]`` the last relative change.

    Raises
    ------
    SolveError
        When the change is still above ``tolerance`` after ``max_periods``.
    """
    if not isinstance(waveform, Periodic):
        raise TypeError("run_to_periodicity needs a Periodic waveform")
    eq = _as_equations(network, circuit, shape, f_max)
    period = waveform.period
    if steps_per_period is None:
        step = default_time_step(eq) if dt is None else float(dt)
        steps_per_period = int(np.ceil(period / step - 1e-9))
    steps_per_period = int(steps_per_period)
    dt = period / steps_per_period
    integrator = _Integrator(eq, dt, "trapezoidal")
    if isinstance(initial, str):
        x = steady_state(eq, waveform.mean) if initial == "steady" else np.zeros(eq.n_unknowns)
    else:
        x = np.array(initial, dtype=float)
    grid = dt * np.arange(steps_per_period + 1)
    values = np.asarray(waveform.value(grid), dtype=float)
    previous, change = None, np.inf
    # the stored values of index-2 pressures carry the scheme's undamped alternating mode (reported values are
    # reconstructed, see StateEquations.pressure_map), so they are left out of the periodicity test
    hidden = set(eq.node_unknown[eq.hidden[0]]) if eq.hidden else set()
    pressure_rows = np.array([i for i in range(eq.n_pressures) if i not in hidden], dtype=np.int64)
    # soft start: over the first period the input blends from its mean (which the DC start is in equilibrium with)
    # into the waveform, u = ū + s(t)(u(t) − ū) with s = (1 − cos(π t/T))/2, so it is continuous with a continuous
    # slope; an abrupt start would ring the ladder near its cut-off, where modes trapped between cells of
    # different cut-offs decay only slowly
    blend = 0.5 * (1.0 - np.cos(np.pi * grid / period))
    first = waveform.mean + blend * (values - waveform.mean) if initial == "steady" else values
    for count in range(1, max_periods + 1):
        beat = _run(integrator, waveform, x, 0.0, steps_per_period, stride=1, sites=None, everywhere=True,
                    damp_breakpoints=(count == 1 and initial != "steady"), values=first if count == 1 else values)
        x = beat.metadata["final_state"]
        if previous is not None:
            change = 0.0
            for rows in (pressure_rows, eq.branch_slice()):
                swing = np.ptp(beat.states[:, rows], axis=0).max() if beat.states[:, rows].size else 0.0
                if swing > 0:
                    change = max(change, np.max(np.abs(beat.states[:, rows] - previous[:, rows])) / swing)
            if change < tolerance and count >= min_periods:
                break
        previous = beat.states
    else:
        raise SolveError(f"the transient has not settled to a periodic state after {max_periods} periods (change "
                         f"{change:.2e} per period, asked for {tolerance:.1e}); the network may have no damping "
                         "(lossless with closed ends) — give it resistive terminations or more periods")
    kept = np.zeros(steps_per_period + 1, dtype=bool)
    kept[::max(1, int(stride))] = True
    kept[-1] = True
    result = Transient(equations=eq, t=grid[kept], states=beat.states[kept], inputs=values[kept], dt=dt,
                       scheme="trapezoidal", rates=np.asarray(waveform.rate(grid[kept]), dtype=float),
                       sites=list(sites or []), metadata={"periods": count, "change": change})
    if sites:
        p_map, q_map = site_maps(eq, result.sites)
        result.site_pressure = p_map(result.states, result.inputs, result.rates)
        result.site_flow = q_map(result.states, result.inputs, result.rates)
    if not everywhere:
        result.states = None
    return result
