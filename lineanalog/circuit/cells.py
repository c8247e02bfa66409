"""Discretisation: vessels become lumped cells, and the network becomes an integer-indexed circuit.

Each vessel of length l is cut into n cells of equal length h.  Cell values are integrals over the cell, so the total
inertance and compliance are exact and the zero-frequency limits of Table I hold for any n:

    L_k = ∫ rho / A0 ds,   C_k = ∫ ds / E,   R_k = ∫ 8 pi mu / A0² ds  (Poiseuille).

Every cell contributes a series impedance Z_k(ω) and a shunt admittance Y_k(ω) (losses included).  The cell shape
decides where they go:

=======  ==============================================================================================  =========
shape    layout                                                                                          order
=======  ==============================================================================================  =========
T        Z/2 – Y – Z/2: a node at the cell centre carries Y_k; Z_k split as the half-cell inertances     2
pi       Y/2 – Z – Y/2: nodes at the cell ends; the shunt halves are the half-cell compliance integrals  2
gamma    Z then Y (the hardware analogues' L section): Y_k at the distal end of the cell                 1
exact    the exact two-port of the cell's mean uniform line, as its pi equivalent:                       2
         series Z sinh(γ)/γ, shunts (Y/2) tanh(γ/2)/(γ/2) at both ends, γ² = Z_k Y_k                     (exact if
                                                                                                         uniform)
=======  ==============================================================================================  =========

Pressure is known at circuit nodes and flow on series branches.  For pi, gamma and exact cells the flow at a cell
boundary is the branch flow plus the boundary's share of the shunt current, so flows are sampled at the cell
boundaries; for T cells they are the branch flows, which sit at the boundaries already.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from lineanalog._collector import paused
from lineanalog.circuit import graph
from lineanalog.errors import SolveError
from lineanalog.model import profiles as pr
from lineanalog.model.network import CELL_SHAPES, MAX_CELLS_PER_VESSEL, Network
from lineanalog.model.vessel import Vessel
from lineanalog.physics.special import sinhc, tanhc

__all__ = ["Circuit", "VesselLayout", "build_circuit", "CutoffWarning", "characteristic_admittance",
           "low_frequency_admittance_coefficient", "per_length_immittances", "vessel_cells",
           "cells_for_tolerance", "second_order_law", "electrical_length", "electrical_lengths", "t_node_coefficients",
           "cell_counts", "MeanFlowCells",
           "with_mean_flow"]


class CutoffWarning(UserWarning):
    """Frequencies near or above a lumped ladder's cut-off c / (pi h): the ladder no longer represents the line."""


@dataclass
class VesselLayout:
    """Where one vessel's unknowns live in the circuit.

    Attributes
    ----------
    cells : slice
        Its cells in the circuit's cell arrays.
    shape : str
        Cell shape.
    boundaries : numpy.ndarray
        Cell boundary positions s_0 = 0 … s_n = l.
    pressure_nodes, pressure_positions : numpy.ndarray
        Circuit nodes along the vessel (proximal end first) and their s.
    flow_samples : slice
        Its flow samples in the circuit's sample arrays; positions in ``flow_positions``.
    """

    index: int
    cells: slice
    shape: str
    boundaries: np.ndarray
    pressure_nodes: np.ndarray
    pressure_positions: np.ndarray
    flow_samples: slice
    flow_positions: np.ndarray


class NodeLabels(Sequence):
    """The circuit's node names: the network's own nodes, then ``"vessel@s"`` (s the position along the vessel in
    m, six significant figures) for the internal nodes, formatted only when asked for (one formatted string per
    node had been a third of :func:`build_circuit` at 1e5 cells)."""

    def __init__(self, named: list, vessel_names: list, node_vessel: np.ndarray, node_position: np.ndarray):
        self._named = list(named)
        self._vessel_names = list(vessel_names)
        self._node_vessel = node_vessel
        self._node_position = node_position

    def __len__(self) -> int:
        return self._node_vessel.size

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        index = range(len(self))[index]  # negative indices; IndexError beyond the end
        if index < len(self._named):
            return self._named[index]
        return f"{self._vessel_names[self._node_vessel[index]]}@{self._node_position[index]:.6g}"

    def __eq__(self, other) -> bool:
        return list(self) == list(other) if isinstance(other, (Sequence, list)) else NotImplemented

    def __repr__(self) -> str:
        return f"NodeLabels({len(self)} nodes: {', '.join(self[:3])}, ...)"


class NodeIndex(Mapping):
    """Node name → index: the network's own nodes at once, internal labels (:class:`NodeLabels`) from a table
    made on the first lookup of one."""

    def __init__(self, labels: NodeLabels):
        self._labels = labels
        self._named = {name: i for i, name in enumerate(labels._named)}
        self._all = None

    def _table(self) -> dict:
        if self._all is None:
            self._all = {name: i for i, name in enumerate(self._labels)}
        return self._all

    def __getitem__(self, name):
        index = self._named.get(name)
        return index if index is not None else self._table()[name]

    def __contains__(self, name) -> bool:
        return name in self._named or name in self._table()

    def __iter__(self):
        return iter(self._labels)

    def __len__(self) -> int:
        return len(self._labels)


@dataclass
class Circuit:
    """The lumped circuit of a network, as integer-indexed arrays.

    Node 0..n_network_nodes-1 are the network's named nodes, in ``network.nodes`` order; the rest are internal.
    Branches run ``branch_from`` → ``branch_to`` (positive flow in that direction).
    """

    network: Network
    node_names: Sequence  # NodeLabels
    node_index: Mapping  # NodeIndex
    node_vessel: np.ndarray
    node_position: np.ndarray
    branch_from: np.ndarray
    branch_to: np.ndarray
    branch_vessel: np.ndarray
    cell_vessel: np.ndarray
    cell_shape: np.ndarray  # index into CELL_SHAPES
    cell_length: np.ndarray
    cell_inertance: np.ndarray
    cell_compliance: np.ndarray
    cell_resistance: np.ndarray
    series_map: sp.csr_matrix  # branches × cells: branch impedance = map @ cell impedance
    shunt_map: sp.csr_matrix  # nodes × cells: node admittance = map @ cell admittance
    sample_branch: np.ndarray
    sample_node: np.ndarray
    sample_cell: np.ndarray
    sample_weight: np.ndarray  # signed share of the cell shunt current added to the branch flow
    layouts: list
    # the largest f_max / fraction (Hz) already checked, or waived by build_circuit(..., warn_cutoff=False) for
    # its f_max and the default fraction: a check it covers is not made again
    cutoff_checked: float = 0.0
    # the convective terms of a steady mean flow (:func:`with_mean_flow`); None without one
    mean_flow: MeanFlowCells | None = None
    # the branches of the network's elements between two nodes (network.between_elements, in order): after the
    # vessels' branches, their rows of series_map empty; the solvers add z(ω) of each (frequency.assembly)
    element_branch: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __repr__(self) -> str:
        return (f"<Circuit of {self.network.title or self.network.origin!r}: {self.n_cells} cells, "
                f"{self.n_nodes} nodes, {self.n_branches} branches>")

    def _repr_html_(self) -> str:
        from lineanalog.model.network import REPR_ROWS, summary_html

        per_vessel = np.bincount(np.asarray(self.cell_vessel, dtype=int), minlength=len(self.network.vessels))
        vessels = self.network.vessels
        rows = [(v.name, int(n)) for v, n in zip(vessels[:REPR_ROWS], per_vessel[:REPR_ROWS])]
        if len(vessels) > REPR_ROWS:
            rows.append((f"… and {len(vessels) - REPR_ROWS} more", ""))
        return summary_html(f"Circuit of {self.network.title or '(untitled)'}", self.network.origin,
                            [("cells", self.n_cells), ("nodes", self.n_nodes), ("branches", self.n_branches)],
                            (("vessel", "cells"), rows))

    @property
    def n_nodes(self) -> int:
        return len(self.node_names)

    @property
    def n_branches(self) -> int:
        return len(self.branch_from)

    @property
    def n_cells(self) -> int:
        return len(self.cell_vessel)

    @functools.cached_property
    def is_tree(self) -> bool:
        """True when the branches join all the nodes without a loop (n − 1 branches, one connected piece): the
        tree solver applies.  Found once per circuit (every solve asks; the network's own
        :meth:`~lineanalog.model.network.Network.is_tree` reads its graph each time)."""
        n = self.n_nodes
        if self.n_branches != n - 1:
            return False
        return graph.is_tree(n, self.branch_from, self.branch_to)

    def layout(self, vessel_name: str) -> VesselLayout:
        return self.layouts[self.network.vessel_index(vessel_name)]

    # --- frequency-dependent element values ------------------------------------------------------------------
    def cell_impedances(self, omega, cells=None) -> tuple[np.ndarray, np.ndarray]:
        """Series impedance Z_k(ω) and shunt admittance Y_k(ω) of every cell, or of the cells ``cells`` (an index
        array, in its order), shapes (nf, n_cells) or (nf, len(cells)).

        Losses come from :mod:`lineanalog.physics.losses`; the exact cell's hyperbolic transformation is applied here.
        Only the vessels that hold one of ``cells`` are evaluated (the compiled solver asks for the few cells it
        cannot form itself: a single viscoelastic vessel must not cost every cell's Bessel ratio).
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))[:, None]
        if cells is None:
            return self._cell_values(omega, np.arange(self.n_cells))
        # each distinct cell once: a cell asked for twice (two flow sites in one cell) must fill both columns
        distinct, copies = np.unique(np.asarray(cells, dtype=np.int64), return_inverse=True)
        series, shunt = self._cell_values(omega, distinct)
        return series[:, copies], shunt[:, copies]

    def _cell_values(self, omega, chosen):
        """:meth:`cell_impedances` of the distinct cells ``chosen``, ω as a column (nf, 1).

        Vectorised over cells: the affine parts written straight into the result (real part R_k, imaginary part
        ω L_k: the bits of jω L_k + R_k), the Womersley cells of every vessel with one blood given R_k φ by one
        compiled pass per block of frequencies (:func:`_add_womersley`; one φ per distinct area), and the lossy
        walls evaluated for all cells of one wall model at once, with per-cell parameters
        (:func:`_lossy_walls`).  No Python loop over vessels or cells per call."""
        nf, m = omega.shape[0], chosen.size
        omega_row = omega[:, 0]
        kinds = self._impedance_kinds
        series = np.empty((nf, m), dtype=complex)
        series.real[...] = np.where(kinds.womersley[chosen], 0.0, self.cell_resistance[chosen])
        np.multiply(omega, self.cell_inertance[chosen], out=series.imag)
        shunt = np.empty((nf, m), dtype=complex)
        shunt.real[...] = 0.0
        np.multiply(omega, self.cell_compliance[chosen], out=shunt.imag)
        if kinds.womersley[chosen].any():
            _add_womersley(self, chosen, omega_row, series)
        _lossy_walls(self, chosen, omega_row, shunt)
        exact = self.cell_shape[chosen] == CELL_SHAPES.index("exact")
        if np.any(exact):
            gamma_squared = series[:, exact] * shunt[:, exact]
            gamma = np.sqrt(gamma_squared)  # sinhc, tanhc are even, so the branch of the root does not matter
            series[:, exact] = series[:, exact] * sinhc(gamma)
            shunt[:, exact] = shunt[:, exact] * tanhc(gamma / 2.0)
        return series, shunt

    @functools.cached_property
    def _impedance_kinds(self) -> _ImpedanceKinds:
        """Per cell, what :meth:`_cell_values` adds to the affine parts (found once per circuit)."""
        vessels = self.network.vessels
        womersley = np.array([v.viscous == "womersley" for v in vessels], dtype=bool)[self.cell_vessel]
        walls: dict = {}  # (wall model, parameter names) -> vessel indices
        for index, vessel in enumerate(vessels):
            if vessel.wall != "elastic":
                walls.setdefault((vessel.wall, tuple(sorted(vessel.wall_parameters))), []).append(index)
        return _ImpedanceKinds(womersley=womersley, walls=walls)

    def cell_kinds(self) -> CellKinds:
        """How :meth:`cell_impedances` forms each cell's values, for solvers that form them in their own loops
        (the compiled tree elimination): see :class:`CellKinds`.  A subclass that forms them otherwise overrides
        this with its own."""
        vessels = self.network.vessels
        exact = self.cell_shape == CELL_SHAPES.index("exact")
        per_cell = [np.array([test(v) for v in vessels], dtype=bool)[self.cell_vessel] & ~exact
                    for test in (lambda v: v.viscous in ("none", "poiseuille"), lambda v: v.viscous == "womersley",
                                 lambda v: v.wall == "elastic")]
        return CellKinds(*per_cell)

    def element_values(self, omega) -> tuple[np.ndarray, np.ndarray]:
        """Branch impedances (nf, n_branches) and node shunt admittances (nf, n_nodes) from the cells."""
        series, shunt = self.cell_impedances(omega)
        return (self.series_map @ series.T).T, (self.shunt_map @ shunt.T).T

    def end_characteristic_admittance(self, vessel_index: int, end: str, omega) -> np.ndarray:
        """Characteristic admittance of a vessel at one end, shape of ``omega`` (:func:`characteristic_admittance`)."""
        vessel = self.network.vessels[vessel_index]
        s = 0.0 if end == "proximal" else vessel.length
        return characteristic_admittance(vessel, np.array([s]), omega)[:, 0]

    def cutoff_frequency(self) -> np.ndarray:
        """Per-cell cut-off 1/(pi sqrt(L_k C_k)) (Hz) of the lumped ladder; inf for exact cells."""
        f_c = 1.0 / (np.pi * np.sqrt(self.cell_inertance * self.cell_compliance))
        return np.where(self.cell_shape == CELL_SHAPES.index("exact"), np.inf, f_c)

    def check_cutoff(self, f_max: float, fraction: float = 0.5) -> None:
        """Warn with :class:`CutoffWarning` when ``f_max`` exceeds ``fraction`` of any cell's cut-off.

        Once per circuit: a check no stricter than one already made (``f_max / fraction`` at most
        :attr:`cutoff_checked`) is skipped.

        Half the cut-off is about six cells per wavelength: beyond it the ladder's phase error exceeds a few percent.
        """
        if f_max <= 0 or f_max / fraction <= self.cutoff_checked or not self.n_cells:  # (no cells: elements only)
            return
        f_c = self.cutoff_frequency()
        worst = int(np.argmin(f_c))
        if f_max > fraction * f_c[worst]:
            vessel = self.network.vessels[self.cell_vessel[worst]]
            warnings.warn(f"{f_max:g} Hz is {f_max / f_c[worst]:.2f} of the cut-off {f_c[worst]:.4g} Hz of the "
                          f"cells of vessel '{vessel.name}'; refine the discretisation (cells_per_wavelength) or "
                          "use exact cells", CutoffWarning, stacklevel=3)
        self.cutoff_checked = f_max / fraction  # after the warning: one raised as an error is raised again


@dataclass
class CellKinds:
    """Per cell, which closed form :meth:`Circuit.cell_impedances` follows.

    ``series_affine``: Z_k = R_k + jω L_k exactly (inviscid or Poiseuille); ``womersley``: Z_k = jω L_k + R_k φ
    with φ = :func:`womersley_viscous_factor` at A_k = :func:`womersley_cell_areas` (density and viscosity of the
    cell's vessel); ``shunt_affine``: Y_k = jω C_k exactly (elastic wall).  Exact cells are none of these.
    ``tabulated``: the cells some of whose values only :meth:`Circuit.cell_impedances` gives.
    """

    series_affine: np.ndarray
    womersley: np.ndarray
    shunt_affine: np.ndarray

    @property
    def tabulated(self) -> np.ndarray:
        return ~(self.series_affine | self.womersley) | ~self.shunt_affine


def characteristic_admittance(vessel, s, omega) -> np.ndarray:
    """Local characteristic admittance Y0 = sqrt(y'/z') of ``vessel`` at positions ``s``, shape (nf, len(s)).

    Lossless: A0/(rho c) at every frequency.  Lossy, at ω = 0, the limit as ω → 0 is taken explicitly: with z' = y'
    = 0 the lossless value; with only the wall leaking (z' = 0, y' = G') infinity; with only viscosity (y' = 0) zero;
    with both sqrt(G'/R').  The constant-phase wall's limit carries a phase e^{−jφ/2} that is not applied at exactly
    ω = 0 (the model is defined per frequency only).
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    lossless = np.asarray(vessel.characteristic_admittance(s), dtype=float)
    if vessel.is_lossless:
        return np.broadcast_to(lossless, (omega.size, s.size)).astype(complex)
    z, y = per_length_immittances(vessel, s, omega)
    result = np.empty((omega.size, s.size), dtype=complex)
    dc = omega == 0
    result[~dc] = np.sqrt(y[~dc] / z[~dc])
    if np.any(dc):
        z0, y0 = z[dc][0], y[dc][0]
        with np.errstate(divide="ignore", invalid="ignore"):
            limit = np.where((z0 == 0) & (y0 == 0), lossless + 0j,
                             np.where(z0 == 0, np.inf + 0j, np.sqrt(y0 / np.where(z0 == 0, 1.0, z0))))
        result[dc] = limit
    return result


def low_frequency_admittance_coefficient(vessel, s) -> np.ndarray:
    """k with Y0 ≈ k sqrt(jω) as ω → 0, for a viscous vessel without wall leakage: k = sqrt(C'/R'), C' = 1/E.

    Used where every admittance at a node vanishes at ω = 0 and Γ is the ratio of these coefficients.
    """
    from lineanalog.physics import losses

    s = np.atleast_1d(np.asarray(s, dtype=float))
    resistance = losses.poiseuille_resistance_per_length(vessel.area(s), vessel.viscosity)
    return np.sqrt(1.0 / (vessel.stiffness(s) * resistance))


ORDER = {"T": 2, "pi": 2, "gamma": 1, "exact": 2}
"""Order of accuracy of each cell shape in the cell length h (``exact``: exact on uniform vessels, 2 on tapers)."""

LAW_SAFETY = 4.0
"""The tolerance rule asks the error law for ``tolerance / LAW_SAFETY``: the law is that of the propagation and of
the image impedance of a uniform line; at the input of a line whose far end reflects, the error is that times the
sensitivity of Z_in to the line's phase, which measured on the bundled uniform tubes with open and closed ends,
0.5–30 Hz, reached 1.1–5.7 times the law (tests/…/test_discretisation_rule.py)."""



def electrical_length(vessel, f_max: float) -> float:
    """φ = ∫ |γ(s, ω_max)| ds, γ² = z'(ω) y'(ω) from the vessel's loss models: its phase (ω l / c for a lossless
    vessel, computed exactly from the transit time) and, where the losses make |γ| larger than ω/c, that too (the
    largest ratio |γ| c / ω over 33 points along the vessel scales the lossless phase)."""
    return float(electrical_lengths([vessel], f_max)[0])


def electrical_lengths(vessels, f_max: float) -> np.ndarray:
    """:func:`electrical_length` of every vessel in ``vessels``, the loss models evaluated once per group of
    vessels with the same models and blood (one Womersley evaluation for a whole tree, not one per vessel)."""
    return _wave_laws(vessels, f_max)[0]


def _wave_laws(vessels, f_max: float, t_cells=None) -> tuple[np.ndarray, np.ndarray]:
    """(:func:`electrical_lengths`, :func:`t_node_coefficients` of the vessels where ``t_cells`` is true (0
    elsewhere; None: none)): each group's profiles evaluated once for both."""
    phi = np.zeros(len(vessels))
    node = np.zeros(len(vessels))
    if f_max <= 0:
        return phi, node
    omega = 2.0 * np.pi * f_max
    phi[:] = omega * transit_times(vessels)
    groups: dict = {}
    for i, vessel in enumerate(vessels):
        if not vessel.is_lossless:
            key = (vessel.viscous, vessel.wall, tuple(sorted(vessel.wall_parameters)), vessel.density,
                   vessel.viscosity)
            groups.setdefault(key, []).append(i)
    points = 33
    for (viscous, wall, names, density, viscosity), members in groups.items():
        # the profiles at np.linspace(0, l, 33) of each vessel (its arithmetic: k (l / 32), the last point l), all
        # vessels' areas (stiffnesses) as one batch
        length = np.array([vessels[i].length for i in members], dtype=float)
        s = np.arange(points) * (length / (points - 1))[:, None]
        s[:, -1] = length
        rows = np.arange(len(members))
        area = pr.evaluate_batch([vessels[i].area for i in members], rows, s).reshape(1, -1)
        stiffness = pr.evaluate_batch([vessels[i].stiffness for i in members], rows, s).reshape(1, -1)
        parameters = {name: np.repeat([float(vessels[i].wall_parameters[name]) for i in members], points)
                      for name in names}  # each vessel's wall parameters at each of its points
        phi[members] *= _loss_factors(viscous, wall, density, viscosity, omega, area.reshape(len(members), points),
                                      stiffness.reshape(len(members), points),
                                      {name: v.reshape(len(members), points) for name, v in parameters.items()})
        if t_cells is None or viscous == "none":
            continue
        # the T cells' centre-node law (t_node_coefficients) on the tapered vessels with T cells
        by_vessel = area.reshape(len(members), points)
        chosen = np.flatnonzero(np.asarray([t_cells[i] for i in members], dtype=bool) & (np.ptp(by_vessel, axis=1)
                                                                                         > 0))
        if chosen.size:
            node[np.asarray(members)[chosen]] = _node_law(
                viscous, wall, density, viscosity, f_max, length[chosen], by_vessel[chosen],
                stiffness.reshape(len(members), points)[chosen],
                {name: v.reshape(len(members), points)[chosen] for name, v in parameters.items()})
    return phi, node


def _loss_factors(viscous, wall, density, viscosity, omega, area, stiffness, parameters) -> np.ndarray:
    """:func:`electrical_lengths`' loss factor of vessels of one loss group: max(1, the largest |γ| c / ω over each
    row's points) of ``area``, ``stiffness`` and the wall ``parameters`` (rows: vessels).  ``density``,
    ``viscosity`` and ``omega`` are numbers, or arrays of one value per row (the cohort's subjects, each with its
    own blood and highest harmonic: :func:`lineanalog.study.cohort.rule_counts`)."""
    from lineanalog.physics import losses

    count, points = area.shape
    if _per_row(density, viscosity, omega):  # z' at every point, each row at its own ω, ρ and μ
        density, viscosity, omega = _row_columns(count, density, viscosity, omega)
        z = losses.series_impedance_per_length(viscous, area, omega, density, viscosity)
        y = losses.shunt_admittance_per_length(wall, 1.0 / stiffness, omega, **parameters)
    else:
        # z' depends on the area alone: evaluated once per distinct area (a uniform vessel has one; Womersley's
        # Bessel ratio is the cost here)
        distinct, index = np.unique(area, return_inverse=True)
        z = _series_at(viscous, distinct.tobytes(), omega, density, viscosity)[index.reshape(count, points)]
        y = losses.shunt_admittance_per_length(wall, 1.0 / stiffness, np.array([[omega]]), **parameters)
    speed = np.sqrt(area * stiffness / density)
    ratio = np.abs(np.sqrt(np.asarray(z, dtype=complex) * np.asarray(y, dtype=complex))) * speed / omega
    return np.maximum(1.0, np.max(ratio, axis=1))


def _node_law(viscous, wall, density, viscosity, f_max, length, area, stiffness, parameters) -> np.ndarray:
    """:func:`t_node_coefficients` of vessels of one loss group: ``area``, ``stiffness`` and the wall
    ``parameters`` at the 33 points k l/32 of each (rows).  ``density``, ``viscosity`` and ``f_max`` are numbers,
    or arrays of one value per row (as for :func:`_loss_factors`)."""
    from lineanalog.physics import losses

    count, points = area.shape
    per_row = _per_row(density, viscosity, f_max)
    if per_row:  # z' at every point, each row at its own frequencies, ρ and μ
        density, viscosity, f_max = (v.ravel() for v in _row_columns(count, density, viscosity, f_max))
        density, viscosity, f_max = (np.repeat(v, points) for v in (density, viscosity, f_max))
    flat = area.ravel()
    if not per_row:  # z' per distinct area, remembered (_series_at)
        distinct, index = np.unique(flat, return_inverse=True)
        index = index.ravel()
    largest = np.zeros(count)
    # an elastic wall's r'/|Z0| = r' (ωC'/|z'|)^½ grows with ω (r' does, |z'|/ω falls toward ρ/A): f_max suffices
    for k in range(min(1, NODE_OCTAVES) if wall == "elastic" else NODE_OCTAVES):
        omega = 2.0 * np.pi * f_max * 2.0 ** -k
        if per_row:
            z = np.asarray(losses.series_impedance_per_length(viscous, flat, omega, density, viscosity),
                           dtype=complex)
        else:
            z = _series_at(viscous, distinct.tobytes(), omega, density, viscosity)[index]
        y = np.asarray(losses.shunt_admittance_per_length(
            wall, 1.0 / stiffness.ravel(), omega, **{name: v.ravel() for name, v in parameters.items()}),
            dtype=complex)
        r = np.abs(z - 1j * omega * density / flat)  # the viscous part's density r'
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = np.gradient(np.log(r * flat).reshape(count, points), axis=1, edge_order=2)  # per step l/32
            value = (r * np.sqrt(np.abs(y) / np.abs(z))).reshape(count, points) * np.abs(slope)
        largest = np.maximum(largest, np.max(value, axis=1))
    return length ** 2 / 8.0 * largest / (length / (points - 1))


def _per_row(*values) -> bool:
    """Whether any of ``values`` is an array (one value per row) rather than a number."""
    return any(np.ndim(v) for v in values)


def _row_columns(count: int, *values) -> tuple:
    """Each of ``values`` (a number, or one per row) as a (count, 1) column of floats."""
    return tuple(np.broadcast_to(np.asarray(v, dtype=float).reshape(-1), (count,))[:, None] for v in values)


NODE_OCTAVES = 8
"""The frequencies at which :func:`t_node_coefficients` looks for the largest error: f_max, f_max/2, … f_max/2⁷ (with
a Voigt wall the error peaks below f_max; the peak is broad on a scale of octaves)."""


def t_node_coefficients(vessels, f_max: float) -> np.ndarray:
    """Per vessel, the coefficient B of the error e(N) = B / N² of the pressure at the centre nodes of N T cells on a
    taper, which the propagation law (φ²/8 + φ³/24) / N² leaves out (:func:`cells_for_tolerance`).

    A T cell's two halves share its whole series impedance Z_k = jωL_k + R̃_k(ω) (R̃: the viscous part, R_k
    for Poiseuille, R_k times Womersley's factor) in the proportion of the half-cell inertance integrals,
    F_L = ∫ₐᶜ L' / ∫ₐᵇ L' (c the cell's centre).  The viscous part's own share is F_R = ∫ₐᶜ r' / ∫ₐᵇ r', with
    r' = |z' − jωρ/A| its density.  For a density g varying smoothly over a cell of length h,
    ∫ₐᶜ g / ∫ₐᵇ g = ½ − (h/8) g_s/g + O(h²), so the left half carries R̃_k (F_L − F_R) = (h²/8) r' d ln(r'/L')/ds
    + O(h³) of viscous impedance too much (L' = ρ/A: d ln(r' A)/ds; Poiseuille, r' A = 8πμ/A: −A_s/A).  The
    centre node's pressure is off by the flow through that impedance, δP = Q (h²/8) r' |d ln(r' A)/ds|, and the
    flow is Q = −(dP/ds)/z' with |dP/ds| = |γ| |P| on a travelling wave (γ² = z'y'), so

        |δP| / |P| = (h²/8) (r' / |Z0|) |d ln(r' A)/ds|,   Z0 = √(z'/y'),

    a local error (it does not accumulate along the vessel, and the two-port between the vessel's ends does not
    see it at ω = 0, where the halves of R_k sum to R_k), second order in h, zero on a uniform vessel and at
    ω = 0 (r'/|Z0| = √(r' ω C')).  With a Kelvin–Voigt wall |y'| = ωC'/√(1 + ω²τ²) saturates, and r'/|Z0| peaks
    at ω* = √(R'/(τ L')) (Poiseuille): PWDB's ophthalmic arteries (radius 0.61 → 0.31 mm over 11 mm, τ = 19 ms)
    at 8–16 Hz along the vessel.  So, over the N cells (h = l/N),

        B = (l² / 8) max over s and ω of (r' / |Z0|) |d ln(r' A)/ds|,

    the maximum over :data:`NODE_OCTAVES` frequencies f_max 2⁻ᵏ (f_max alone for an elastic wall, where r'/|Z0|
    grows with ω) and the 33 points of :func:`electrical_lengths`
    (second-order differences).  Measured on the ophthalmic arteries in PWDB at 3 cells: 2.0e-3 of the largest
    pressure at 5.5 Hz (2.2–2.4e-3 of the vessel's own), B/N² = 2.2e-3; the propagation law gave 2.0e-4.  Where a
    vessel's load Z_L is below |Z0| the flow is P/Z_L, not P/Z0, and the error |Z0|/|Z_L| times B/N²: the isolated
    ophthalmic artery with its Windkessel (r1 = ρc/A, below the lossy |Z0|) measured against exact cells, order
    1.98 and B |Z0|/|Z_L| within 6 % of the error, |Z0|/|Z_L| = 2.0–2.6 (tests/circuit/test_t_node_law.py) — which
    the law's margin LAW_SAFETY covers, as it covers Z_in's sensitivity to the phase.  Vessels without viscous
    losses (``viscous = "none"``) have r' = 0 and B = 0.
    """
    return _wave_laws(vessels, f_max, np.ones(len(vessels), dtype=bool))[1]


def transit_times(vessels) -> np.ndarray:
    """Every vessel's :meth:`~lineanalog.model.vessel.Vessel.transit_time` over its whole length, the closed
    forms (``sqrt(rho) (A0 E)^-1/2`` a power of one line) of all vessels at once (:func:`_grouped_integrals`),
    the others by their own method."""
    groups: dict = {}
    for i, vessel in enumerate(vessels):
        area, stiffness = _raised(vessel.area, -0.5), _raised(vessel.stiffness, -0.5)
        _group_power(groups, i, area.times(stiffness) if area is not None and stiffness is not None else None,
                     batched=(type(vessel).transit_time is Vessel.transit_time
                              and type(vessel.area).integrate is pr.Profile.integrate))
    if not vessels:
        return np.zeros(0)
    owner = np.arange(len(vessels))
    length = np.array([vessel.length for vessel in vessels], dtype=float)
    scale = np.sqrt(np.array([vessel.density for vessel in vessels], dtype=float))
    batched = [i for i, _ in groups.pop("batch", [])]
    times = _grouped_integrals(groups, len(vessels), owner, np.zeros(len(vessels)), length, scale,
                               lambda i, a, b: vessels[i].transit_time(float(a[0]), float(b[0])))
    if batched:  # ∫ 1 / c with c = sqrt(A0 E / rho), as Vessel.transit_time evaluates it
        density = np.array([vessels[i].density for i in batched], dtype=float)
        times[batched] = pr.integrate_batch(
            [(vessels[i].area, vessels[i].stiffness) for i in batched], np.arange(len(batched)),
            np.zeros(len(batched)), length[batched],
            integrand=lambda rows, area, stiffness: 1.0 / np.sqrt(area * stiffness / density[rows][:, None]))
    return times


def _raised(profile, exponent: float):
    form = profile.power_form()
    return form.raised(exponent) if form is not None else None


@functools.lru_cache(maxsize=64)
def _series_at(viscous: str, areas: bytes, omega: float, density: float, viscosity: float) -> np.ndarray:
    """z'(ω) at the areas (float64 bytes): remembered, since the variants of a study that change stiffness or loads
    keep every area, and the Womersley evaluation is most of the cell-count rule's cost."""
    from lineanalog.physics import losses

    area = np.frombuffer(areas, dtype=float)
    z = np.asarray(losses.series_impedance_per_length(viscous, area[None, :], np.array([[omega]]), density,
                                                      viscosity), dtype=complex)[0]
    z.flags.writeable = False
    return z


def _is_uniform(vessel) -> bool:
    s = np.linspace(0.0, vessel.length, 33)
    return bool(np.ptp(vessel.area(s)) == 0 and np.ptp(vessel.stiffness(s)) == 0)


def second_order_law(phi, node=0.0):
    """N² times the relative error of N cells of a second-order shape (T, π) on a vessel of electrical length
    ``phi``: φ²/8 + φ³/24 (the image impedance and the phase, :func:`cells_for_tolerance`) plus ``node``, B of the T
    cells' centre nodes on a viscous taper (:func:`t_node_coefficients`; 0 for π).  One law for every caller that
    counts T or π cells (the tolerance rule here, the batch's shared counts, the cohort's)."""
    return phi * phi / 8.0 + phi ** 3 / 24.0 + node


def cells_for_tolerance(vessel, f_max: float, rule, shape: str | None = None, phi: float | None = None,
                        node: float | None = None) -> int:
    """Cells that keep the relative error of ``vessel``'s propagation at ``f_max`` within ``rule.tolerance``.

    With φ the electrical length (:func:`electrical_length`) and N cells of a second-order shape (T, π), the phase
    error of a uniform ladder is φ (φ/N)²/24 (cos θ = 1 − (ωτ)²/2 per cell of delay τ, so θ = ωτ (1 + (ωτ)²/24))
    and its image impedance is off by (φ/N)²/8 (Z_T = Z0 (1 + ZY/4)^½): the law is (φ²/8 + φ³/24) / N².  On a
    taper with viscous losses a T cell's centre node adds B / N² (:func:`t_node_coefficients`: its halves split
    the viscous resistance in the inertance's proportion), so the T law is (φ²/8 + φ³/24 + B) / N².  A Γ cell
    adds half a cell's series impedance at the input, jωL_k/2, a first-order error φ/(2N).  Exact cells are exact
    at their nodes on a uniform vessel, and values between the nodes are interpolated linearly (as for every shape),
    with an error (φ/N)²/8: N = φ/√(8 tol); on a taper they are second order (the T law, a bound: the mean line per
    cell is closer than a T cell).  The law is asked for ``tolerance / LAW_SAFETY``;
    :meth:`Solution.discretisation_error` measures what it gives.  ``phi``, ``node``: the electrical length and
    B, where the caller has them (:func:`_wave_laws`).
    """
    shape = shape or rule.shape
    budget = np.float64(rule.tolerance) / LAW_SAFETY
    if f_max <= 0:
        return rule.min_cells
    with np.errstate(all="ignore"):  # an electrical length or a budget beyond floating point is refused below
        phi = np.float64(electrical_length(vessel, f_max) if phi is None else phi)
        if shape == "exact" and _is_uniform(vessel):
            n = phi / np.sqrt(8.0 * budget)  # exact at the nodes: as many as interpolating between them needs
        elif shape == "gamma":
            n = phi / (2.0 * budget)
        else:
            if shape == "T" and node is None:
                node = t_node_coefficients([vessel], f_max)[0]
            n = np.sqrt(second_order_law(phi, node if shape == "T" else 0.0) / budget)
    if not np.isfinite(phi):
        raise SolveError(f"vessel '{vessel.name}': its electrical length at {f_max:g} Hz is {phi} (its wave speed, "
                         "losses or length leave floating point); no cell count follows")
    if not n <= MAX_CELLS_PER_VESSEL:  # (NaN and infinity included)
        raise SolveError(f"vessel '{vessel.name}': the tolerance {rule.tolerance:g} at {f_max:g} Hz needs {n:.3g} "
                         f"{shape} cells (an electrical length of {phi:.3g} rad), more than "
                         f"{MAX_CELLS_PER_VESSEL:.0e}; use exact cells, a fixed count (cells = N) or a looser "
                         "tolerance")
    return max(rule.min_cells, int(np.ceil(n - 1e-9)))


def cell_counts(network, f_max: float, shape: str | None = None) -> list[int]:
    """:func:`vessel_cells` of every vessel of ``network``, in order, the electrical lengths the tolerance rule
    needs evaluated together (:func:`electrical_lengths`)."""
    vessels = network.vessels
    base = network.discretisation
    rules = [base.for_vessel(vessel) for vessel in vessels]
    if base.cells is not None and 1 <= base.cells <= MAX_CELLS_PER_VESSEL and all(rule is base for rule in rules):
        return [int(base.cells)] * len(vessels)  # one fixed count for all (what the loops below give each)
    # the rule of every vessel without overrides, named once (and only where one has none: a base without a rule
    # is refused by .rule)
    base_rule = base.rule if any(rule is base for rule in rules) else None
    by_tolerance = [i for i, rule in enumerate(rules) if (base_rule if rule is base else rule.rule) == "tolerance"]
    lengths, nodes = _wave_laws([vessels[i] for i in by_tolerance], f_max,
                                [(shape or rules[i].shape) == "T" for i in by_tolerance])
    phi = dict(zip(by_tolerance, lengths))
    node = dict(zip(by_tolerance, nodes))
    counts = [None] * len(vessels)
    # the second-order shapes' law, (φ²/8 + φ³/24 + B) / N² = budget (B: the T cells' centre nodes on a taper, 0
    # for pi), for all of them at once (cells_for_tolerance's operations on arrays); a count it cannot give (not
    # finite, too many) goes to vessel_cells for the message
    second = [j for j, i in enumerate(by_tolerance) if (shape or rules[i].shape) in ("T", "pi")]
    if second and f_max > 0:
        chosen = [by_tolerance[j] for j in second]
        budget = np.array([rules[i].tolerance for i in chosen], dtype=float) / LAW_SAFETY
        with np.errstate(all="ignore"):
            p = np.asarray(lengths, dtype=float)[second]
            n = np.sqrt(second_order_law(p, nodes[second]) / budget)
        fine = np.isfinite(p) & (n <= MAX_CELLS_PER_VESSEL)
        whole = np.ceil(n - 1e-9)
        for j, i in enumerate(chosen):
            if fine[j]:
                counts[i] = max(rules[i].min_cells, int(whole[j]))
    for i, rule in enumerate(rules):  # a fixed count is itself (vessel_cells's checks pass it as it is)
        if counts[i] is None and rule.cells is not None and 1 <= rule.cells <= MAX_CELLS_PER_VESSEL:
            counts[i] = int(rule.cells)
    return [count if count is not None else vessel_cells(network, vessel, f_max, shape, phi=phi.get(i),
                                                         node=node.get(i))
            for i, (vessel, count) in enumerate(zip(vessels, counts))]


def vessel_cells(network, vessel, f_max: float, shape: str | None = None, phi: float | None = None,
                 node: float | None = None) -> int:
    """The number of cells of ``vessel`` in ``network`` at ``f_max`` by its discretisation rule (fixed count, cell
    length, cells per wavelength or, the default, the tolerance rule's error law); ``shape`` overrides the rule's
    cell shape; ``phi`` and ``node``, the vessel's electrical length and T-cell node coefficient at ``f_max``
    where the caller has them."""
    rule = network.discretisation.for_vessel(vessel)
    vessel_shape = shape or rule.shape
    with np.errstate(all="ignore"):  # the counts the cell-length and per-wavelength rules form, checked finite first
        if rule.rule == "cell_length":
            count = vessel.length / rule.cell_length
        elif rule.rule == "cells_per_wavelength":
            count = rule.cells_per_wavelength * vessel.wavelengths(f_max)
        else:
            count = 0.0
    if not np.isfinite(count):
        raise SolveError(f"vessel '{vessel.name}': the discretisation rule ({rule.rule}) gives {count} cells at "
                         f"{f_max:g} Hz (the vessel's length or wave speed leave floating point)")
    n = network.discretisation.cells_for(
        vessel, f_max, law=lambda v, fm, r: cells_for_tolerance(v, fm, r, vessel_shape, phi, node))
    if n > MAX_CELLS_PER_VESSEL:  # a tiny cell_length, or many cells per wavelength of a slow wave
        raise SolveError(f"vessel '{vessel.name}': the discretisation rule ({rule.rule}) asks for {n:.3g} cells at "
                         f"{f_max:g} Hz, more than {MAX_CELLS_PER_VESSEL:.0e}; use exact cells, fewer cells or a "
                         "longer cell length")
    return n


def per_length_immittances(vessel, s, omega):
    """Loss-model series impedance and shunt admittance per length at positions s, shapes (nf, len(s))."""
    from lineanalog.physics import losses

    area = vessel.area(s)
    z = losses.series_impedance_per_length(vessel.viscous, area[None, :], omega[:, None], vessel.density,
                                           vessel.viscosity)
    y = losses.shunt_admittance_per_length(vessel.wall, (1.0 / vessel.stiffness(s))[None, :], omega[:, None],
                                           **vessel.wall_parameters)
    return np.asarray(z, dtype=complex), np.asarray(y, dtype=complex)


def womersley_viscous_factor(omega, area, density: float, viscosity: float) -> np.ndarray:
    """φ(ω, A) = (z'_Womersley − jωρ/A)/R'_Poiseuille, shape (nf, len(area))
    (:func:`lineanalog.physics.losses.womersley_viscous_factor`; φ = 1 at ω = 0).  A cell's series impedance is then
    Z_k = jω L_k + R_k φ at its effective area (:func:`_add_womersley`), which the compiled solver forms from
    one φ per distinct area."""
    from lineanalog.physics import losses

    omega = np.atleast_1d(np.asarray(omega, dtype=float))[:, None]
    area = np.atleast_1d(np.asarray(area, dtype=float))[None, :]
    return np.asarray(losses.womersley_viscous_factor(area, omega, density, viscosity), dtype=complex)


def womersley_cell_areas(circuit: Circuit, cells: np.ndarray, density: float) -> np.ndarray:
    """Effective areas A_k = ρ h / L_k of the cells (the harmonic mean, so that the inviscid part is jω L_k)."""
    return density * circuit.cell_length[cells] / circuit.cell_inertance[cells]


@dataclass
class _ImpedanceKinds:
    """``womersley``: per cell, True on vessels with Womersley losses; ``walls``: the vessels of each lossy wall
    model, keyed by (model, parameter names)."""

    womersley: np.ndarray
    walls: dict


def _womersley_groups(circuit: Circuit, cells: np.ndarray):
    """The Womersley cells among ``cells`` (an index array) by blood: [(density, viscosity, distinct areas,
    positions in ``cells``, each one's column among the distinct areas)], the bloods sorted, each blood's distinct
    areas sorted (:func:`womersley_cell_areas`; equal areas share one φ)."""
    vessels = circuit.network.vessels
    cell_vessel = circuit.cell_vessel[cells]
    mine = circuit._impedance_kinds.womersley[cells]
    blood = np.array([(v.density, v.viscosity) for v in vessels], dtype=float).reshape(-1, 2)
    groups = []
    for density, viscosity in sorted({tuple(blood[i]) for i in np.unique(cell_vessel[mine])}):
        same = np.all(blood == (density, viscosity), axis=1)
        positions = np.flatnonzero(mine & same[cell_vessel])
        areas = womersley_cell_areas(circuit, cells[positions], density)
        distinct, index = np.unique(areas, return_inverse=True)
        groups.append((density, viscosity, distinct, positions, index))
    return groups


def _add_womersley(circuit: Circuit, cells: np.ndarray, omega, series) -> None:
    """``series[:, p] += R_k φ(ω, A_k)`` at the positions p of the Womersley cells among ``cells``.

    Compiled (:func:`lineanalog.physics.bessel_ratio.add_viscous_corrections`: one φ per distinct area and
    frequency, summed into the table with the frequencies side by side) when numba is there and pays; else
    the (frequencies × areas) table of :func:`womersley_viscous_factor` gathered by cell, the same values.
    Z_k = jω L_k + R_k φ: the viscous part of z' at the cell's effective area, rescaled so that at ω = 0 it is the
    exact cell integral R_k (on a taper the harmonic-mean area alone underestimates it: 43 % on one cell of a 4:1
    radius taper).  Uniform cells are unchanged."""
    from lineanalog.compiled import compiled_module, kind_done

    groups = _womersley_groups(circuit, cells)
    if not groups:  # none of these cells is a Womersley cell
        return
    n_areas = sum(group[2].size for group in groups)
    compiled = compiled_module("lineanalog.physics.bessel_ratio", 1e-6 * omega.size * n_areas, kind="womersley-cells")
    if compiled is None:
        for density, viscosity, distinct, positions, index in groups:
            factor = womersley_viscous_factor(omega, distinct, density, viscosity)[:, index]
            series[:, positions] += circuit.cell_resistance[cells[positions]] * factor
        return
    rows, columns, weights, start = [], [], [], 0
    for _, _, distinct, positions, index in groups:
        rows.append(positions)
        columns.append(start + index)
        weights.append(circuit.cell_resistance[cells[positions]])
        start += distinct.size
    matrix = sp.csr_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(columns))),
                           shape=(cells.size, start))
    compiled.add_viscous_corrections(omega, [group[:3] for group in groups], matrix, series)
    kind_done("womersley-cells")  # compiled and run: its stamp for the next job (lineanalog.compiled.KINDS)


def _lossy_walls(circuit: Circuit, cells: np.ndarray, omega, shunt) -> None:
    """``shunt[:, p] = h_k y'(ω)`` at the positions p of the cells on lossy walls among ``cells``, one call of
    :func:`lineanalog.physics.losses.shunt_admittance_per_length` per wall model, with each cell's own
    parameters, at the per-length compliance C_k / h_k."""
    from lineanalog.physics import losses

    walls = circuit._impedance_kinds.walls
    if not walls:
        return
    vessels = circuit.network.vessels
    cell_vessel = circuit.cell_vessel[cells]
    for (model, names), members in walls.items():
        on = np.zeros(len(vessels), dtype=bool)
        on[members] = True
        positions = np.flatnonzero(on[cell_vessel])
        if not positions.size:
            continue
        mine = cells[positions]
        owner = circuit.cell_vessel[mine]
        parameters = {}
        for name in names:
            value = np.full(len(vessels), np.nan)
            value[members] = [vessels[i].wall_parameters[name] for i in members]
            parameters[name] = value[owner][None, :]
        h = circuit.cell_length[mine]
        admittance = losses.shunt_admittance_per_length(
            model, (circuit.cell_compliance[mine] / h)[None, :], omega[:, None], **parameters)
        if positions.size == shunt.shape[1]:  # every cell on this wall (pwdb-baseline's Voigt walls): in place
            np.multiply(h, admittance, out=shunt)
        else:
            shunt[:, positions] = h * admittance


# the integrate_inverse methods whose formulas _grouped_integrals repeats (as defined: a kind whose method is
# another, overridden or replaced, goes to its own method)
_CLOSED_FORMS = {"constant": pr.Constant.integrate_inverse, "exponential": pr.Exponential.integrate_inverse,
                 "power": pr.Profile.integrate_inverse}


def _inverse_integrals(profiles, owner, a, b, scale, fallback):
    """``scale[i] * ∫ ds / v_i(s)`` over every interval ``[a, b]`` of vessel ``i = owner``, ``v_i`` =
    ``profiles[i]``: the closed forms evaluated on the intervals of all vessels of one kind at once (constants;
    exponentials; powers of a line, grouped by exponent), so that a tree costs a few numpy calls per kind, not
    per vessel.  Each interval gets the operations, in the order,
    :meth:`~lineanalog.model.profiles.Profile.integrate_inverse` of its own profile gives it (and with one
    exponent per group numpy's special cases of ``u ** p`` are the same); any other profile (tables,
    polynomials, sums, a kind with an ``integrate_inverse`` of its own) goes to ``fallback(i, a_i, b_i)``, the
    vessel's own method, with its intervals (the quadrature treats every interval on its own)."""
    groups: dict = {}  # kind -> [(vessel, parameters)]
    constant, exponential, power = _CLOSED_FORMS["constant"], _CLOSED_FORMS["exponential"], _CLOSED_FORMS["power"]
    # the vessels by their profiles' class (most trees: one or two), each class's parameters in one comprehension
    # (a method look-up and a group look-up per vessel had been half of a build's cell integrals)
    classes: dict = {}
    for i, profile in enumerate(profiles):
        classes.setdefault(type(profile), []).append(i)
    for cls, members in classes.items():
        method = cls.integrate_inverse
        if method is constant:
            _extend(groups, "constant", [(i, (float(profiles[i].value),)) for i in members])
        elif method is exponential:
            _extend(groups, "exponential", [(i, (float(profiles[i].rate), float(profiles[i].proximal)))
                                            for i in members])
        elif method is power:
            batched = cls.integrate is pr.Profile.integrate
            forms = [profiles[i].power_form() for i in members]
            # a constant form's inverse, k^-1 (PowerForm.raised(-1.0)'s number), filed at once: ρc²/A0 of two
            # constants, every stiffness a netlist gives by wave speed (_group_power's ("power", None) group)
            flat = [(i, (form.k ** -1.0, 0.0, 0.0)) for i, form in zip(members, forms)
                    if form is not None and form.k > 0 and (form.line is None or form.p == 0)]
            if flat:
                _extend(groups, ("power", None), flat)
            if len(flat) < len(members):
                for i, form in zip(members, forms):
                    if not (form is not None and form.k > 0 and (form.line is None or form.p == 0)):
                        _group_power(groups, i, form.raised(-1.0) if form is not None else None, batched=batched)
        else:
            _extend(groups, "other", [(i, ()) for i in members])
    if len(classes) > 1:  # each group's vessels in netlist order, as one pass over the vessels files them
        groups = {kind: sorted(members, key=_first) for kind, members in groups.items()}
    return _grouped_integrals(groups, len(profiles), owner, a, b, scale, fallback, profiles, -1.0)


def _extend(groups: dict, kind, members: list) -> None:
    groups.setdefault(kind, []).extend(members)


def _first(member):
    return member[0]


def _group_power(groups: dict, i: int, form, batched: bool = False) -> None:
    """File vessel ``i``'s :class:`~lineanalog.model.profiles.PowerForm` by exponent; without one (None), in
    ``batch`` (the quadrature of :func:`~lineanalog.model.profiles.integrate_batch`, all such vessels together)
    if ``batched``, else in ``other`` (each vessel's own method)."""
    if form is None:
        groups.setdefault("batch" if batched else "other", []).append((i, ()))
    elif form.line is None or form.p == 0:
        groups.setdefault(("power", None), []).append((i, (form.k, 0.0, 0.0)))
    else:
        groups.setdefault(("power", float(form.p)), []).append((i, (form.k, form.line[0], form.line[1])))


def _grouped_integrals(groups: dict, count: int, owner, a, b, scale, fallback, profiles=None,
                       exponent=None) -> np.ndarray:
    """The grouped closed forms (and ``batch``: ``scale[i] * ∫ profiles[i]^exponent`` by
    :func:`~lineanalog.model.profiles.integrate_batch`, which repeats the quadrature of each profile's own
    ``integrate``) on every interval of their vessels at once; ``other`` by ``fallback``, vessel by vessel."""
    result = np.empty(a.size)
    order = bounds = None
    for kind, members in groups.items():
        if kind != "batch" and len(members) == count and members[0][0] == 0 and members[-1][0] == count - 1:
            # every vessel (in order: each group is filed vessel by vessel) and a closed form, which treats each
            # interval on its own: all the intervals as they lie, not sorted by vessel first
            if a.size:
                _closed_form(kind, result, slice(None), owner, np.array([v for _, v in members], dtype=float),
                             a, b, scale)
            continue
        if order is None:
            order = np.argsort(owner, kind="stable")  # each vessel's intervals together, in their own order
            bounds = np.searchsorted(owner[order], np.arange(count + 1))
        if kind == "other":
            for i, _ in members:
                take = order[bounds[i]:bounds[i + 1]]
                if take.size:
                    result[take] = fallback(i, a[take], b[take])
            continue
        chosen = np.zeros(count, dtype=bool)
        chosen[[i for i, _ in members]] = True
        take = order[chosen[owner[order]]]  # the members' intervals, vessel by vessel (order sorts by vessel)
        if not take.size:
            continue
        if kind == "batch":
            local = np.full(count, -1, dtype=np.int64)
            local[[i for i, _ in members]] = np.arange(len(members))
            who = owner[take]
            result[take] = scale[who] * pr.integrate_batch([profiles[i] for i, _ in members], local[who], a[take],
                                                           b[take], exponent)
            continue
        table = np.zeros((count, len(members[0][1])))
        table[[i for i, _ in members]] = [values for _, values in members]
        _closed_form(kind, result, take, owner[take], table, a, b, scale)
    return result


def _closed_form(kind, result, take, who, table, a, b, scale) -> None:
    """``result[take]``: the closed form of group ``kind`` on the intervals ``take`` of vessels ``who``, each
    vessel's parameters a row of ``table``."""
    parameters = table[who].T
    x0, width = a[take], b[take] - a[take]
    if kind == "constant":  # (b - a) / v, as Constant.integrate_inverse
        value = b[take] - x0
        result[take] = scale[who] * (value / parameters[0])
    elif kind == "exponential":  # as Exponential.integrate_inverse
        rate, proximal = parameters
        x = -rate * width
        with np.errstate(invalid="ignore", divide="ignore"):
            growth = np.where(x == 0, 1.0, np.expm1(x) / x)
        result[take] = scale[who] * (np.exp(-rate * x0) / proximal * width * growth)
    else:  # k (alpha + beta s)^p, as PowerForm.integral
        p = kind[1]
        k, alpha, beta = parameters
        if p is None:
            result[take] = scale[who] * (k * width)
            return
        u = alpha + beta * x0
        t = beta * width / u
        q = p + 1.0
        flat = t == 0
        t_safe = np.where(flat, 1.0, t)
        growth = np.log1p(t_safe) / t_safe if q == 0 else np.expm1(q * np.log1p(t_safe)) / (q * t_safe)
        growth = np.where(flat, 1.0, growth)
        result[take] = scale[who] * (k * u ** p * width * growth)


def _poiseuille_integrals(vessels, owner, a, b) -> np.ndarray:
    """Each viscous vessel's ``∫ 8 pi mu / A0² ds`` over its intervals (:meth:`Vessel.poiseuille_resistance`:
    ``A0^-2`` of a power of a line in closed form, for all such vessels at once), 0 for inviscid ones."""
    groups: dict = {}
    scale = np.zeros(len(vessels))
    for i, vessel in enumerate(vessels):
        if vessel.viscous == "none":
            continue
        scale[i] = 8.0 * np.pi * vessel.viscosity
        form = vessel.area.power_form()
        _group_power(groups, i, form.raised(-2.0) if form is not None else None,
                     batched=(type(vessel).poiseuille_resistance is Vessel.poiseuille_resistance
                              and type(vessel.area).integrate is pr.Profile.integrate))
    if not groups:
        return np.zeros(a.size)
    result = np.zeros(a.size)
    chosen = np.isin(owner, [i for members in groups.values() for i, _ in members])
    result[chosen] = _grouped_integrals(groups, len(vessels), owner[chosen], a[chosen], b[chosen], scale,
                                        lambda i, x, y: vessels[i].poiseuille_resistance(x, y),
                                        [vessel.area for vessel in vessels], -2.0)
    return result


def _segments(counts):
    """For vessels of ``counts`` items each: the owner of every item and its position within its vessel."""
    counts = np.asarray(counts, dtype=np.int64)
    owner = np.repeat(np.arange(counts.size), counts)
    starts = np.cumsum(counts) - counts
    return owner, np.arange(owner.size) - starts[owner], starts


def build_circuit(network: Network, f_max: float | None = None, *, shape: str | None = None,
                  warn_cutoff: bool = True, counts=None) -> Circuit:
    """Discretise every vessel of ``network`` and assemble the circuit arrays.

    Parameters
    ----------
    network : Network
    f_max : float, optional
        Highest frequency (Hz) the cells must resolve; default the network's highest analysis frequency.
    shape : str, optional
        Overrides the cell shape of every vessel.
    warn_cutoff : bool
        Warn when ``f_max`` approaches the ladder cut-off; False waives the check up to ``f_max`` (a solve up to
        it with this circuit does not warn either).
    counts : sequence of int, optional
        The cell count of every vessel, as :func:`vessel_cells` gives them for these ``f_max`` and ``shape`` (a
        solve that checked the job's size first passes them on, so the rules are not evaluated twice).

    Notes
    -----
    Every array is made for all vessels at once (the cells, nodes, branches and samples of vessel after vessel,
    in netlist order, as numpy index arithmetic), and the cell integrals of each kind of profile in one
    evaluation (:func:`_inverse_integrals`): the Python work per vessel is a few look-ups, not some forty numpy
    calls.
    """
    with paused():  # (a build makes a few objects per vessel and frees none: lineanalog._collector)
        return _build_circuit(network, f_max, shape, warn_cutoff, counts)


def _build_circuit(network: Network, f_max, shape, warn_cutoff, counts) -> Circuit:
    """:func:`build_circuit`'s work."""
    if f_max is None:
        f_max = float(np.max(network.frequencies)) if network.frequencies.size else 0.0
    network_nodes = network.nodes
    named = {name: i for i, name in enumerate(network_nodes)}
    vessels = network.vessels
    nv = len(vessels)
    if counts is None:
        counts = cell_counts(network, f_max, shape)
    rule = network.discretisation
    shapes = [shape] * nv if shape else [rule.for_vessel(vessel).shape for vessel in vessels]
    code = {name: i for i, name in enumerate(CELL_SHAPES)}
    for vessel_shape in (shapes[:1] if shape else dict.fromkeys(shapes)):  # (each shape used, once)
        if vessel_shape not in code:
            raise ValueError(f"unknown cell shape {vessel_shape!r}; expected one of {', '.join(CELL_SHAPES)}")
    shape_code = np.array([code[x] for x in shapes], dtype=np.int64)
    is_t = shape_code == CELL_SHAPES.index("T")
    n = np.array([int(c) for c in counts], dtype=np.int64)
    length = np.array([vessel.length for vessel in vessels], dtype=float)
    density = np.array([vessel.density for vessel in vessels], dtype=float)
    n_named = len(network_nodes)

    # cells and their edges: np.linspace(0, l, n + 1) per vessel is k * (l / n) with the last set to l
    cell_owner, k, cell_start = _segments(n)
    n_cells = int(cell_owner.size)
    edge_owner, edge_k, edge_start = _segments(n + 1)
    edges = edge_k * (length / n)[edge_owner]
    edges[edge_start + n] = length
    lower, upper = edges[np.arange(n_cells) + cell_owner], edges[np.arange(n_cells) + cell_owner + 1]
    mids = 0.5 * (lower + upper)
    cell_shape = shape_code[cell_owner]
    t_cell = is_t[cell_owner]
    pi_cell = cell_shape == CELL_SHAPES.index("pi")

    # the cell integrals and the halves the shapes split (T the inertance, pi the compliance), each interval once
    def with_halves(halved):
        a = np.concatenate([lower, lower[halved]])
        b = np.concatenate([upper, mids[halved]])
        return a, b, np.concatenate([cell_owner, cell_owner[halved]])

    a, b, owner = with_halves(t_cell)
    values = _inverse_integrals([v.area for v in vessels], owner, a, b, density,
                                lambda i, x, y: vessels[i].inertance(x, y))
    inertance, inertance_left = values[:n_cells], values[n_cells:]
    a, b, owner = with_halves(pi_cell)
    values = _inverse_integrals([v.stiffness for v in vessels], owner, a, b, np.ones(nv),
                                lambda i, x, y: vessels[i].compliance(x, y))
    compliance, compliance_left = values[:n_cells], values[n_cells:]
    resistance = _poiseuille_integrals(vessels, cell_owner, lower, upper)

    # the left share of each cell's split element, as a fraction
    left = np.zeros(n_cells)
    left[t_cell] = inertance_left / inertance[t_cell]
    left[pi_cell] = compliance_left / compliance[pi_cell]
    left[cell_shape == CELL_SHAPES.index("exact")] = 0.5

    # the chain of nodes along each vessel: proximal end, m internal nodes (T: the n cell centres; else the n - 1
    # inner edges), distal end; m + 1 branches join them
    m = np.where(is_t, n, n - 1)
    internal_owner, internal_k, internal_start = _segments(m)
    node_vessel_internal = internal_owner
    internal_position = np.where(is_t[internal_owner], mids[np.minimum(cell_start[internal_owner] + internal_k,
                                                                        max(n_cells - 1, 0))],
                                 edges[edge_start[internal_owner] + internal_k + 1])
    chain_owner, chain_k, chain_start = _segments(m + 2)
    proximal = np.array([named[vessel.proximal] for vessel in vessels], dtype=np.int64)
    distal = np.array([named[vessel.distal] for vessel in vessels], dtype=np.int64)
    chain = n_named + internal_start[chain_owner] + chain_k - 1
    chain[chain_start] = proximal
    chain[chain_start + m + 1] = distal
    chain_position = np.empty(chain.size)
    inner = (chain_k > 0) & (chain_k <= m[chain_owner])
    chain_position[inner] = internal_position
    chain_position[chain_start] = 0.0
    chain_position[chain_start + m + 1] = length
    # branches: consecutive chain nodes of one vessel
    not_last = np.ones(chain.size, dtype=bool)
    not_last[chain_start + m + 1] = False
    branch_from, branch_to = chain[not_last], chain[1:][not_last[:-1]]
    branch_owner, branch_k, branch_start = _segments(m + 1)
    n_branches = int(branch_owner.size)
    cells = np.arange(n_cells)
    first_branch = branch_start[cell_owner] + k  # branch k of the vessel, k = 0 … n - 1

    # series map: T splits cell k between branches k (left half) and k + 1 (right half); others one branch each
    t_cells, o_cells = cells[t_cell], cells[~t_cell]
    series = (np.concatenate([first_branch[t_cells] + 1, first_branch[t_cells], first_branch[o_cells]]),
              np.concatenate([t_cells, t_cells, o_cells]),
              np.concatenate([1 - left[t_cells], left[t_cells], np.ones(o_cells.size)]))
    # shunt map: T's centre node carries the cell; others share it between the cell's ends (left, 1 - left)
    chain_cell = chain_start[cell_owner] + k  # the cell's proximal node in the chain
    has_left = ~t_cell & (left != 0)
    shunt = (np.concatenate([chain[chain_cell[t_cells] + 1], chain[chain_cell[has_left]],
                             chain[chain_cell[o_cells] + 1]]),
             np.concatenate([t_cells, cells[has_left], o_cells]),
             np.concatenate([np.ones(t_cells.size), left[has_left], 1 - left[o_cells]]))
    # flow samples, n + 1 per vessel at its cell boundaries: T the branch flows; others the branch flow plus the
    # left shunt's current at each cell's proximal boundary, and at the distal end the last cell's flow minus its
    # right shunt's current
    sample_owner, sample_k, sample_start = edge_owner, edge_k, edge_start  # (the same n + 1 per vessel)
    last = sample_k == n[sample_owner]
    t_sample = is_t[sample_owner]
    sample_cell_index = cell_start[sample_owner] + np.where(last, n[sample_owner] - 1, sample_k)
    sample_branch = np.where(t_sample, branch_start[sample_owner] + sample_k,
                             branch_start[sample_owner] + np.where(last, n[sample_owner] - 1, sample_k))
    sample_node = np.where(t_sample, -1, chain[chain_start[sample_owner] + sample_k])
    sample_cell = np.where(t_sample, 0, sample_cell_index)
    sample_left = left[np.minimum(sample_cell_index, max(n_cells - 1, 0))] if n_cells else np.zeros(0)
    sample_weight = np.where(t_sample, 0.0, np.where(last, -(1 - sample_left), sample_left))

    boundaries, flow_positions = edges, edges.copy()
    layouts = []
    # (Python ints for the loop: a numpy scalar per look-up and conversion had been half of it)
    for vi, (e0, nc, c0, mc, k0, q0) in enumerate(zip(edge_start.tolist(), n.tolist(), chain_start.tolist(),
                                                         m.tolist(), cell_start.tolist(), sample_start.tolist())):
        # (positional, in the fields' order: index, cells, shape, boundaries, pressure_nodes, pressure_positions,
        # flow_samples, flow_positions — keywords were half of making a layout)
        layouts.append(VesselLayout(vi, slice(k0, k0 + nc), shapes[vi], boundaries[e0:e0 + nc + 1],
                                    chain[c0:c0 + mc + 2], chain_position[c0:c0 + mc + 2], slice(q0, q0 + nc + 1),
                                    flow_positions[e0:e0 + nc + 1]))
    between = network.between_elements if network.elements else []
    element_branch = n_branches + np.arange(len(between), dtype=np.int64)
    if between:  # lumped elements between two nodes: branches of their own after the vessels' (no cells)
        branch_from = np.concatenate([branch_from, [named[e.nodes[0]] for e in between]]).astype(np.int64)
        branch_to = np.concatenate([branch_to, [named[e.nodes[1]] for e in between]]).astype(np.int64)
        branch_owner = np.concatenate([branch_owner, np.full(len(between), -1)])
        n_branches += len(between)
    n_nodes = n_named + int(internal_owner.size)
    node_vessel = np.concatenate([np.full(n_named, -1), node_vessel_internal]).astype(np.int64)
    node_position = np.concatenate([np.full(n_named, np.nan), internal_position])
    node_names = NodeLabels(network_nodes, network.vessel_names, node_vessel, node_position)

    circuit = Circuit(
        network=network, node_names=node_names, node_index=NodeIndex(node_names),
        node_vessel=node_vessel, node_position=node_position,
        branch_from=branch_from.astype(np.int64), branch_to=branch_to.astype(np.int64),
        branch_vessel=branch_owner.astype(np.int64),
        cell_vessel=cell_owner.astype(np.int64), cell_shape=cell_shape.astype(np.int64),
        cell_length=upper - lower, cell_inertance=inertance, cell_compliance=compliance,
        cell_resistance=resistance,
        series_map=sp.csr_matrix((series[2], (series[0], series[1])), shape=(n_branches, n_cells)),
        shunt_map=sp.csr_matrix((shunt[2], (shunt[0], shunt[1])), shape=(n_nodes, n_cells)),
        sample_branch=sample_branch.astype(np.int64), sample_node=sample_node.astype(np.int64),
        sample_cell=sample_cell.astype(np.int64), sample_weight=sample_weight.astype(float), layouts=layouts,
        element_branch=element_branch,
    )
    if warn_cutoff:
        circuit.check_cutoff(f_max)
    elif f_max is not None:
        circuit.cutoff_checked = float(f_max) / 0.5  # the caller waived the default check up to f_max
    return circuit


# --- mean flow (docs/mean-flow.md) -------------------------------------------------------------------------------
@dataclass
class MeanFlowCells:
    """The convective terms of a steady mean flow, as the circuit of :func:`with_mean_flow` carries them.

    The node values of such a circuit are the total-pressure perturbation ρH = P + rho U v (what a junction keeps
    continuous), its branch flows the volume-flow perturbation q at the cell boundaries.  Branch b (T cells: from
    one cell centre to the next, the boundary s_b between them) obeys

        e_f P_from − P_to / e_t = z_b Q_b,   flow leaving its from-node Q_b / e_f,   arriving at its to-node e_t Q_b,

    e_f = exp(jω τ_from[b]), e_t = exp(jω τ_to[b]), τ the integrals of U / (c² − U²) from the from-node to s_b and
    from s_b to the to-node (:func:`lineanalog.physics.theory.mean_flow_line_integrals`): the scalar lead
    e^{jω∫U/(c² − U²)} of the total-head form, exact for any profile, while z_b and the shunts are the ordinary
    T cell of L′ = L / (1 − M²), C′ = C / (1 − M²).  det of a branch's two-port is e_f² e_t² ≠ 1: not reciprocal.

    Attributes
    ----------
    vessel_flow : (n_vessels,) Qm of every vessel, m³/s
    tau_from, tau_to : (n_branches,) s
    end_mach, end_impedance : dict (vessel index, "proximal" | "distal") -> M = U / c and Z0 = rho c / A0 there
    """

    vessel_flow: np.ndarray
    tau_from: np.ndarray
    tau_to: np.ndarray
    end_mach: dict
    end_impedance: dict

    def factors(self, omega) -> tuple[np.ndarray, np.ndarray]:
        """(e_f, e_t), shapes (nf, n_branches), at angular frequencies ``omega`` (rad/s); 1 at ω = 0."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))[:, None]
        return np.exp(1j * omega * self.tau_from), np.exp(1j * omega * self.tau_to)


def with_mean_flow(circuit: Circuit, vessel_flows) -> Circuit:
    """``circuit`` with the cells of a steady mean flow: each vessel carries ``vessel_flows[i]`` (m³/s).

    The cells of a vessel with Qm ≠ 0 become the T cells of the total-head form
    (:func:`lineanalog.physics.theory.mean_flow_line_integrals`): inertance ∫ rho/(A0 (1 − M²)) split between the
    half branches as its half-cell integrals, compliance ∫ 1/(E (1 − M²)), and each branch's convective leads
    (:class:`MeanFlowCells`).  Vessels without mean flow keep their cells (their leads are 0).  Refused, naming
    the vessel: a cell shape other than T, viscous or wall losses (the linearisation about a mean flow is made
    for the inviscid, elastic equations), and |U| ≥ c anywhere along it.
    """
    from lineanalog.errors import LineanalogError
    from lineanalog.physics import theory

    network = circuit.network
    if network.elements:  # the total-head form is derived for vessels and their junctions only
        raise SolveError(f"element '{network.elements[0].name}': [source] mean_flow with lumped [[element]]s is not "
                         "supported (the linearisation about a mean flow is made for vessels and their junctions)")
    flows = np.asarray(vessel_flows, dtype=float)
    inertance = circuit.cell_inertance.copy()
    compliance = circuit.cell_compliance.copy()
    tau_from = np.zeros(circuit.n_branches)
    tau_to = np.zeros(circuit.n_branches)
    series = circuit.series_map.tocoo()
    rows, cols, weights = series.row.copy(), series.col.copy(), series.data.copy()
    end_mach, end_impedance = {}, {}
    for vi, vessel in enumerate(network.vessels):
        qm = float(flows[vi])
        for end, s_end in (("proximal", 0.0), ("distal", float(vessel.length))):
            area = float(vessel.area(s_end))
            c = float(np.sqrt(area * float(vessel.stiffness(s_end)) / vessel.density))
            end_mach[(vi, end)] = qm / area / c
            end_impedance[(vi, end)] = vessel.density * c / area
        if qm == 0.0:
            continue
        layout = circuit.layouts[vi]
        if layout.shape != "T":
            raise SolveError(f"vessel '{vessel.name}' carries a mean flow of {qm:g} m³/s and has {layout.shape} cells; "
                             "the convective terms are carried by T cells only (shape = \"T\")")
        if not vessel.is_lossless:
            raise SolveError(f"vessel '{vessel.name}' carries a mean flow of {qm:g} m³/s and has viscous or wall "
                             "losses; the equations linearised about a mean flow are the inviscid, elastic ones "
                             "(viscous = \"none\", wall = \"elastic\")")
        try:
            theory._check_mean_flow(vessel, qm)
        except LineanalogError as error:
            raise SolveError(f"{error} (its share of [source] mean_flow)") from None
        cells = np.arange(layout.cells.start, layout.cells.stop)
        edges = np.asarray(layout.boundaries, dtype=float)
        mids = 0.5 * (edges[:-1] + edges[1:])
        n = cells.size
        # branch j spans cell centre j − 1 (or s = 0) to cell centre j (or s = l); its flow sits at boundary j
        start = np.concatenate(([0.0], mids))
        stop = np.concatenate((mids, [float(vessel.length)]))
        ell, cee, lead = theory.mean_flow_line_integrals(vessel, qm, np.concatenate((edges[:-1], mids, start, edges)),
                                                         np.concatenate((mids, edges[1:], edges, stop)))
        left, right = ell[:n], ell[n:2 * n]
        inertance[cells] = left + right
        compliance[cells] = cee[:n] + cee[n:2 * n]
        # T: cell k's left half on the vessel's branch k, its right half on branch k + 1
        branches = np.flatnonzero(circuit.branch_vessel == vi)
        mine = np.isin(cols, cells)
        k = cols[mine] - cells[0]
        weights[mine] = np.where(rows[mine] == branches[k], left[k], right[k]) / (left + right)[k]
        tau_from[branches] = lead[2 * n:3 * n + 1]
        tau_to[branches] = lead[3 * n + 1:]
    series_map = sp.csr_matrix((weights, (rows, cols)), shape=circuit.series_map.shape)
    carried = MeanFlowCells(vessel_flow=flows, tau_from=tau_from, tau_to=tau_to, end_mach=end_mach,
                            end_impedance=end_impedance)
    return dataclasses.replace(circuit, cell_inertance=inertance, cell_compliance=compliance, series_map=series_map,
                               mean_flow=carried)
