r"""Hardware-style electrical analogues: a fixed number of cells per segment, element values fixed at one frequency.

The analogues of Noordergraaf and Westerhof [1]_ represented each arterial segment by a few lumped cells whose
resistance R, inductance L, capacitance C and leakage conductance G were chosen once, at a design frequency
ω_d, and then held for every frequency.  Per unit length, from Womersley's series impedance z'(ω)
(:func:`lineanalog.losses.womersley_series_impedance_per_length`) and the wall's shunt admittance y'(ω):

=======  =================================  ===========================================  =========================
symbol   meaning                            design value                                 SI unit
=======  =================================  ===========================================  =========================
R'       series resistance per length       Re z'(ω_d)                                   Pa·s/m⁴
L'       series inertance per length        Im z'(ω_d) / ω_d; at ω_d = 0 the limit       Pa·s²/m⁴
                                            (4/3) ρ/A0 (Womersley's low-frequency term)
C'       compliance per length              1/E, the static compliance                   m⁴/(Pa·m)
G'       leakage conductance per length     ω_d C' tan φ(ω_d) (Westerhof et al. [1]_),   m⁴/(Pa·s·m)
                                            φ the wall's loss angle at ω_d
=======  =================================  ===========================================  =========================

Each cell then has Z_k(ω) = R_k + jω L_k and Y_k(ω) = G_k + jω C_k, exact at ω = ω_d (for an elastic wall, and
for the phase of a viscoelastic one) and approximate elsewhere.  :class:`AnalogueCircuit` is a
:class:`~lineanalog.circuit.Circuit` with those element values, so the ordinary solver, the SPICE exporter
(:mod:`lineanalog.io.spice`) and every derived quantity work on it unchanged.

The comparison (:func:`analogue_study`) sets three solutions side by side over frequency: the analogue (N cells per
segment, values fixed at ω_d), the *frequency-exact network* (the same N cells and shape, Womersley evaluated at
every frequency) and the *continuous reference* (exact uniform-line cells with Womersley at every frequency, M and
2M cells per vessel, Richardson-extrapolated: exact for uniform vessels, error O(M⁻⁴) for tapered ones).

References
----------
.. [1] N. Westerhof, F. Bosman, C. J. De Vries and A. Noordergraaf, "Analog studies of the human systemic arterial
   tree", J. Biomech. 2:121-143, 1969.
"""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from . import losses
from .circuit import CellKinds, Circuit, build_circuit, sinhc, tanhc
from .errors import InputFileError, LineanalogError, SolveError
from .network import CELL_SHAPES, Network

__all__ = [
    "AnalogueCircuit", "AnalogueStudy", "analogue_circuit", "analogue_study", "continuous_reference",
    "design_per_length", "path_pressure", "path_sites", "read_segment_table", "solve_analogue",
    "solve_frequency_exact", "study_path",
    "with_cells", "with_womersley",
]


# --- element values at the design frequency ------------------------------------------------------------------------
def design_per_length(vessel, area, compliance_per_length, omega_design: float):
    """Per-length design values (R', L', G', C') of ``vessel`` at areas ``area`` (m²) and compliances C' (m²/Pa).

    R' and L' come from the vessel's viscous model at ω_d (Womersley: Re z'(ω_d) and Im z'(ω_d)/ω_d; at ω_d = 0 the
    exact limits R' = 8πμ/A0² and L' = (4/3)ρ/A0), C' is the static compliance, and G' is the leakage
    conductance that gives the shunt the wall's loss angle φ at ω_d (Westerhof et al.;
    :func:`lineanalog.losses.westerhof_leakage_conductance_per_length`).  An elastic wall has G' = 0; the
    ``"conductance"`` wall keeps its own G'.

    Returns
    -------
    tuple of numpy.ndarray
        (R', L', G', C'), each the shape of ``area``.
    """
    area = np.asarray(area, dtype=float)
    compliance = np.asarray(compliance_per_length, dtype=float) * np.ones_like(area)
    rho, mu = vessel.density, vessel.viscosity
    if omega_design < 0 or not np.isfinite(omega_design):
        raise LineanalogError(f"the design frequency must be finite and non-negative (got {omega_design:g} rad/s)")
    if vessel.viscous == "none":
        resistance, inertance = np.zeros_like(area), rho / area
    elif vessel.viscous == "poiseuille":
        resistance, inertance = losses.poiseuille_resistance_per_length(area, mu) * np.ones_like(area), rho / area
    elif omega_design == 0:
        # Womersley's w(α) = 1 + jα²/6 + O(α⁴): Im z' / ω → (4/3) ρ/A0 as ω → 0 (see womersley_low_frequency_limit).
        resistance = losses.poiseuille_resistance_per_length(area, mu) * np.ones_like(area)
        inertance = (4.0 / 3.0) * rho / area
    else:
        z = np.asarray(losses.series_impedance_per_length(vessel.viscous, area, omega_design, rho, mu))
        resistance, inertance = z.real.copy(), z.imag / omega_design
    if vessel.wall == "elastic":
        conductance = np.zeros_like(area)
    elif vessel.wall == "conductance":
        conductance = np.full(area.shape, float(vessel.wall_parameters["conductance_per_length"]))
    elif omega_design == 0:
        conductance = np.zeros_like(area)  # G' = ω_d C' tan φ vanishes with ω_d (every such wall has finite φ)
    else:
        y = np.asarray(losses.shunt_admittance_per_length(vessel.wall, compliance, omega_design,
                                                          **vessel.wall_parameters))
        phase_angle = 0.5 * np.pi - np.angle(y)  # arg y' = π/2 − φ
        conductance = np.asarray(losses.westerhof_leakage_conductance_per_length(compliance, omega_design,
                                                                                 phase_angle)) * np.ones_like(area)
    return resistance, inertance, conductance, compliance


@dataclass
class AnalogueCircuit(Circuit):
    """A circuit whose cells have fixed R_k, L_k, C_k, G_k (values chosen at ``design_frequency``, Hz).

    ``cell_resistance`` and ``cell_inertance`` hold the design values (not the Poiseuille and ρ/A0 integrals of a
    plain :class:`~lineanalog.circuit.Circuit`); ``cell_conductance`` holds G_k.  ``end_design`` maps
    (vessel index, end) to the per-length design values (R', L', G', C') at that end, used for matched
    terminations: the analogue is terminated in its own line's characteristic impedance.
    """

    design_frequency: float = 0.0
    cell_conductance: np.ndarray = field(default=None)
    end_design: dict = field(default_factory=dict)

    def cell_impedances(self, omega, cells=None) -> tuple[np.ndarray, np.ndarray]:
        """Z_k = R_k + jωL_k and Y_k = G_k + jωC_k (nf, n_cells), or of the cells ``cells`` only; exact cells get
        the hyperbolic transformation of their fixed-value uniform line."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))[:, None]
        chosen = slice(None) if cells is None else np.asarray(cells, dtype=np.int64)
        series = self.cell_resistance[chosen] + 1j * omega * self.cell_inertance[chosen]
        shunt = self.cell_conductance[chosen] + 1j * omega * self.cell_compliance[chosen]
        exact = self.cell_shape[chosen] == CELL_SHAPES.index("exact")
        if np.any(exact):
            gamma = np.sqrt(series[:, exact] * shunt[:, exact])  # sinhc, tanhc are even: any root will do
            series[:, exact] = series[:, exact] * sinhc(gamma)
            shunt[:, exact] = shunt[:, exact] * tanhc(gamma / 2.0)
        return series, shunt

    def cell_kinds(self) -> CellKinds:
        """Fixed values: Z_k = R_k + jω L_k for every cell but exact ones, Y_k = jω C_k where G_k = 0."""
        fixed = self.cell_shape != CELL_SHAPES.index("exact")
        return CellKinds(series_affine=fixed, womersley=np.zeros_like(fixed),
                         shunt_affine=fixed & (self.cell_conductance == 0))

    def end_characteristic_admittance(self, vessel_index: int, end: str, omega) -> np.ndarray:
        """sqrt((G' + jωC') / (R' + jωL')) of the fixed-value line at a vessel end; at ω = 0 the limit sqrt(G'/R')
        (or sqrt(C'/L') for a line without R' and G')."""
        r, l, g, c = self.end_design[(vessel_index, end)]
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        result = np.empty(omega.shape, dtype=complex)
        dc = omega == 0
        result[~dc] = np.sqrt((g + 1j * omega[~dc] * c) / (r + 1j * omega[~dc] * l))
        if np.any(dc):
            if r == 0 and g == 0:
                result[dc] = np.sqrt(c / l)
            elif r == 0:
                result[dc] = np.inf
            else:
                result[dc] = np.sqrt(g / r)
        return result

    def cutoff_frequency(self) -> np.ndarray:
        f_c = 1.0 / (np.pi * np.sqrt(self.cell_inertance * self.cell_compliance))
        return np.where(self.cell_shape == CELL_SHAPES.index("exact"), np.inf, f_c)


def analogue_circuit(network: Network, design_frequency: float, *, cells=None, shape: str | None = None,
                     f_max: float | None = None) -> AnalogueCircuit:
    """The hardware-style circuit of ``network``: element values fixed at ``design_frequency`` (Hz).

    Parameters
    ----------
    network : Network
    design_frequency : float
        f_d in Hz (0 allowed: the steady-flow limits).
    cells : int or mapping, optional
        Cells per segment: one count for every vessel, or {vessel name: count} (a segment table); vessels not named
        keep the network's rule.  Default: the network's own discretisation.
    shape : str, optional
        Cell shape for every vessel (default: the network's; the classic analogues used ``"gamma"``).
    f_max : float, optional
        Highest frequency for the network's cells-per-wavelength rule (default its highest analysis frequency).

    Notes
    -----
    Each cell's values are the per-length design values (:func:`design_per_length`) at the cell's effective area
    A_k = ρh/L_k (the harmonic mean, as the per-frequency lossy cells use) times the cell length h; the compliance
    is the exact cell integral C_k = ∫ds/E.  Vessels without viscous losses keep L_k = ∫ρ/A0 ds exactly.
    """
    if cells is not None or shape is not None:
        network = with_cells(network, cells, shape)
    base = build_circuit(network, f_max, warn_cutoff=False)
    omega_design = 2.0 * np.pi * float(design_frequency)
    resistance = base.cell_resistance.copy()
    inertance = base.cell_inertance.copy()
    conductance = np.zeros_like(base.cell_compliance)
    end_design = {}
    for vi, vessel in enumerate(network.vessels):
        cells_slice = base.layouts[vi].cells
        h = base.cell_length[cells_slice]
        area = vessel.density * h / base.cell_inertance[cells_slice]
        compliance = base.cell_compliance[cells_slice] / h
        r, l, g, _ = design_per_length(vessel, area, compliance, omega_design)
        if vessel.viscous == "poiseuille":
            r = base.cell_resistance[cells_slice] / h  # the exact cell integral, as the per-frequency circuit uses
        if vessel.viscous in ("none", "poiseuille"):
            l = base.cell_inertance[cells_slice] / h
        resistance[cells_slice], inertance[cells_slice], conductance[cells_slice] = r * h, l * h, g * h
        for end, s in (("proximal", 0.0), ("distal", vessel.length)):
            values = design_per_length(vessel, vessel.area(np.array([s])),
                                       1.0 / vessel.stiffness(np.array([s])), omega_design)
            end_design[(vi, end)] = tuple(float(v[0]) for v in values)
    fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(Circuit)}
    fields.update(cell_resistance=resistance, cell_inertance=inertance)
    return AnalogueCircuit(**fields, design_frequency=float(design_frequency), cell_conductance=conductance,
                           end_design=end_design)


# --- network transformations -------------------------------------------------------------------------------------
def with_cells(network: Network, cells=None, shape: str | None = None) -> Network:
    """``network`` with a fixed number of cells per segment and/or one cell shape for every vessel.

    ``cells`` is an int (every vessel) or a mapping {vessel name: count}; unknown names raise
    :class:`~lineanalog.errors.LineanalogError` listing the vessels.
    """
    if shape is not None and shape not in CELL_SHAPES:
        raise LineanalogError(f"unknown cell shape {shape!r}; expected one of {', '.join(CELL_SHAPES)}")
    if isinstance(cells, Mapping):
        unknown = sorted(set(cells) - set(network.vessel_names))
        if unknown:
            raise LineanalogError(f"segment table names vessels not in {network.origin}: {', '.join(unknown)}; "
                                  f"vessels are: {', '.join(network.vessel_names)}")
        counts = dict(cells)
    elif cells is None:
        counts = {}
    else:
        counts = {name: cells for name in network.vessel_names}
    vessels = []
    for vessel in network.vessels:
        override = dict(vessel.discretisation)
        if vessel.name in counts:
            n = int(counts[vessel.name])
            if n < 1:
                raise LineanalogError(f"vessel '{vessel.name}': cells per segment must be at least 1 (got {n})")
            for key in ("cells", "cell_length", "cells_per_wavelength"):
                override.pop(key, None)
            override["cells"] = n
        if shape is not None:
            override["shape"] = shape
        vessels.append(dataclasses.replace(vessel, discretisation=override))
    return dataclasses.replace(network, vessels=vessels, check_on_init=False)


def with_womersley(network: Network, viscosity: float | None = None) -> Network:
    """``network`` with Womersley's series impedance in every vessel (walls unchanged).

    ``viscosity`` (Pa·s) replaces the blood viscosity; without it the netlist's must be positive.
    """
    mu = network.viscosity if viscosity is None else float(viscosity)
    if not mu > 0:
        raise LineanalogError(f"{network.origin}: [blood] viscosity is {mu:g} Pa·s; Womersley's impedance needs a "
                              "positive viscosity (give one in the netlist or with --viscosity)")
    vessels = [dataclasses.replace(v, viscous="womersley", viscosity=mu) for v in network.vessels]
    return dataclasses.replace(network, vessels=vessels, viscosity=mu, check_on_init=False)


def read_segment_table(path) -> dict:
    """A segment table: CSV with columns ``vessel`` and ``cells`` (one row per vessel) → {vessel: cells}."""
    from pathlib import Path

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InputFileError(f"{path}: cannot read the segment table ({error})") from None
    rows = list(csv.DictReader(text.splitlines()))
    if not rows or not {"vessel", "cells"} <= set(rows[0]):
        raise InputFileError(f"{path}: a segment table needs a header with columns 'vessel' and 'cells'")
    table = {}
    for line, row in enumerate(rows, start=2):
        try:
            count = int(row["cells"])
        except (TypeError, ValueError):
            raise InputFileError(f"{path}, line {line}: vessel '{row['vessel']}': 'cells' must be a whole number "
                                 f"(got {row['cells']!r})") from None
        if count < 1:
            raise InputFileError(f"{path}, line {line}: vessel '{row['vessel']}': 'cells' must be at least 1")
        table[row["vessel"].strip()] = count
    return table


# --- solutions -----------------------------------------------------------------------------------------------------
def solve_analogue(network: Network, design_frequency: float, f, *, cells=None, shape: str | None = None):
    """Solve the analogue (values fixed at ``design_frequency``) at frequencies ``f``; returns a Solution."""
    from .solver import solve

    circuit = analogue_circuit(network, design_frequency, cells=cells, shape=shape, f_max=float(np.max(f)))
    return solve(network, f, circuit=circuit)


def solve_frequency_exact(network: Network, f, *, cells=None, shape: str | None = None):
    """Solve with the same cells as the analogue but the loss models evaluated at every frequency."""
    from .solver import solve

    net = with_cells(network, cells, shape) if (cells is not None or shape is not None) else network
    return solve(net, f, circuit=build_circuit(net, float(np.max(f)), warn_cutoff=False))


@dataclass
class Reference:
    """The continuous reference: input impedance (nf,) and pressure (nf, n_points) at the study's sites.

    ``error_estimate`` is the largest relative change made by the Richardson step (an upper estimate of the
    error of the unextrapolated 2M-cell values, and far above that of the extrapolated ones).
    """

    f: np.ndarray
    input_impedance: np.ndarray
    pressure: np.ndarray
    cells: int
    error_estimate: float


def path_pressure(solution, sites) -> np.ndarray:
    """Pressures (nf, n_points) at ``sites`` = [(vessel name, positions s)], concatenated in order."""
    return np.concatenate([solution.pressure(name, s) for name, s in sites], axis=1)


def continuous_reference(network: Network, f, sites, *, cells: int = 64) -> Reference:
    """Frequency-exact continuous solution: exact uniform-line cells, M = ``cells`` and 2M per vessel, extrapolated.

    Exact cells reproduce a uniform vessel exactly for any M; for tapered vessels their error is a smooth O(M⁻²)
    series, so (4 X_2M − X_M)/3 removes the leading term.  ``sites`` = [(vessel, positions s)]; the positions
    should be multiples of length/M so that both grids have nodes there (no interpolation).
    """
    f = np.asarray(f, dtype=float)
    results = []
    for m in (cells, 2 * cells):
        solution = solve_frequency_exact(network, f, cells=m, shape="exact")
        results.append((solution.input_impedance(), path_pressure(solution, sites)))
    (z1, p1), (z2, p2) = results
    z = (4.0 * z2 - z1) / 3.0
    p = (4.0 * p2 - p1) / 3.0
    scale = np.max(np.abs(p2), axis=1, keepdims=True)
    estimate = max(float(np.max(np.abs(z - z2) / np.abs(z2))), float(np.max(np.abs(p - p2) / scale)))
    return Reference(f=f, input_impedance=z, pressure=p, cells=cells, error_estimate=estimate)


def study_path(network: Network, name: str | None = None) -> list:
    """The vessels whose pressure profile the study reports, as (vessel, along) from the source: the vessel
    ``name``; else the path from the source through the most vessels named like the aorta (``aort`` in the name:
    ascending aorta, arch, thoracic and abdominal segments); else the first vessel leaving the source."""
    if name is not None:
        vessel = network.vessel(name)
        return [(vessel, True)]
    best = []
    for vessel in network.vessels:
        if "aort" not in vessel.name.lower():
            continue
        path = network.path_segments(vessel.distal)
        count = sum("aort" in v.name.lower() for v, _ in path)
        if count > sum("aort" in v.name.lower() for v, _ in best):
            best = path
    if best:
        return best
    return [(network.vessels_at(network.source.node)[0][0], True)]


def path_sites(path, points_per_vessel: int):
    """Sites [(vessel name, s)] evenly spaced along each vessel of ``path`` (points_per_vessel per vessel, the
    shared node between consecutive vessels once) and their distance (m) from the start of the path."""
    sites, distance, offset = [], [], 0.0
    for k, (vessel, along) in enumerate(path):
        u = np.linspace(0.0, 1.0, points_per_vessel)[(1 if k else 0):]
        s = vessel.length * (u if along else 1.0 - u)
        sites.append((vessel.name, s))
        distance.append(offset + vessel.length * u)
        offset += vessel.length
    return sites, np.concatenate(distance)


def impedance_error(z, reference) -> np.ndarray:
    """|Z − Z_ref| / |Z_ref| per frequency."""
    return np.abs(z - reference) / np.abs(reference)


def profile_error(p, reference) -> np.ndarray:
    """max over positions of |P − P_ref|, relative to max |P_ref| along the vessel, per frequency."""
    return np.max(np.abs(p - reference), axis=1) / np.max(np.abs(reference), axis=1)


@dataclass
class AnalogueStudy:
    """Everything :func:`analogue_study` computes (SI; frequencies in Hz).

    Attributes
    ----------
    f : (nf,) analysis frequencies
    path : names of the vessels of the pressure profile, from the source; ``sites`` [(vessel, s)] and
        ``positions`` (m, distance along the path) of its points
    reference : :class:`Reference`
    cells : list of cells per segment studied; ``design_frequency`` the base f_d; ``design_frequencies`` the sweep
    z_analogue, z_exact : {cells: (nf,)} input impedance of the analogue (at the base f_d) and the frequency-exact
        network with the same cells
    p_analogue, p_exact : {cells: (nf, n_points)} pressure along the path
    z_sweep, p_sweep : {f_d: ...} the analogue at ``sweep_cells`` cells for each design frequency
    """

    network: Network
    f: np.ndarray
    path: list
    sites: list
    positions: np.ndarray
    shape: str
    reference: Reference
    cells: list
    design_frequency: float
    design_frequencies: list
    sweep_cells: int
    z_analogue: dict
    z_exact: dict
    p_analogue: dict
    p_exact: dict
    z_sweep: dict
    p_sweep: dict
    notes: list = field(default_factory=list)
    segment_table: dict | None = None

    @property
    def path_label(self) -> str:
        """The profile's vessels, e.g. "'Ascending aorta' … 'Abdominal aorta V' (12 vessels)"."""
        if len(self.path) == 1:
            return f"'{self.path[0]}'"
        return f"'{self.path[0]}' … '{self.path[-1]}' ({len(self.path)} vessels)"

    def errors(self) -> list[dict]:
        """One row per (kind, cells, f_d): the largest relative error over the band of Z_in and of P along the
        vessel, and their values at f_d."""
        rows = []
        ref = self.reference
        k_d = int(np.argmin(np.abs(self.f - self.design_frequency)))
        for n in self.cells:
            for kind, z, p, fd in (("analogue", self.z_analogue[n], self.p_analogue[n], self.design_frequency),
                                   ("frequency-exact", self.z_exact[n], self.p_exact[n], None)):
                ez, ep = impedance_error(z, ref.input_impedance), profile_error(p, ref.pressure)
                rows.append({"kind": kind, "cells": n, "design_frequency_Hz": fd, "Zin_max_rel_error": ez.max(),
                             "P_max_rel_error": ep.max(), "Zin_rel_error_at_fd": ez[k_d], "P_rel_error_at_fd": ep[k_d]})
        for fd in self.design_frequencies:
            k = int(np.argmin(np.abs(self.f - fd)))
            ez = impedance_error(self.z_sweep[fd], ref.input_impedance)
            ep = profile_error(self.p_sweep[fd], ref.pressure)
            rows.append({"kind": "analogue (design sweep)", "cells": self.sweep_cells, "design_frequency_Hz": fd,
                         "Zin_max_rel_error": ez.max(), "P_max_rel_error": ep.max(), "Zin_rel_error_at_fd": ez[k],
                         "P_rel_error_at_fd": ep[k]})
        return rows

    def observed_orders(self) -> dict:
        """Least-squares slopes of log error against log cells: at f_d (analogue), over the band (frequency-exact)."""
        ref = self.reference
        k_d = int(np.argmin(np.abs(self.f - self.design_frequency)))
        n = np.array(self.cells, dtype=float)
        out = {}
        if n.size >= 2:
            at_fd = [impedance_error(self.z_analogue[c], ref.input_impedance)[k_d] for c in self.cells]
            exact = [impedance_error(self.z_exact[c], ref.input_impedance).max() for c in self.cells]
            out["analogue Zin at f_d"] = observed_order(n, at_fd)
            out["frequency-exact Zin (max over band)"] = observed_order(n, exact)
        return out


def observed_order(cells, errors) -> float:
    """−slope of the least-squares line through (log cells, log error)."""
    errors = np.asarray(errors, dtype=float)
    if np.any(errors <= 0):
        return float("nan")
    return float(-np.polyfit(np.log(np.asarray(cells, dtype=float)), np.log(errors), 1)[0])


def analogue_study(network: Network, *, cells=(1, 2, 4, 8, 16), design_frequency: float = 5.0,
                   design_frequencies=(0.0, 1.0, 2.0, 5.0, 10.0, 20.0), sweep_cells: int | None = None,
                   shape: str = "gamma", vessel: str | None = None, f=None, points_per_vessel: int | None = None,
                   reference_cells: int = 64, segment_table: Mapping | None = None) -> AnalogueStudy:
    """Compare the hardware-style analogue with the frequency-exact network and the continuous reference.

    Parameters
    ----------
    network : Network
        Carrying the loss models wanted (see :func:`with_womersley`).
    cells : sequence of int
        Cells per segment to study; with ``segment_table`` they are multipliers of the table's counts.
    design_frequency : float
        The base f_d (Hz) of the cells sweep.
    design_frequencies : sequence of float
        The f_d sweep, at ``sweep_cells`` (default the largest of ``cells``).
    shape : str
        Cell shape of the analogue and the frequency-exact network (the classic analogues: ``"gamma"``).
    vessel : str, optional
        Vessel of the pressure profile (default: the aorta's path, :func:`study_path`).
    f : array_like, optional
        Frequencies, default 0–20 Hz in 0.25 Hz steps; 0 Hz is dropped when the network passes no steady flow
        (a flow source into matched ends of lossy vessels).
    points_per_vessel, reference_cells : int
        Points of the profile per vessel (default 33 for one vessel, 9 for a path) and cells per vessel of the
        reference (a multiple of ``points_per_vessel`` − 1).
    segment_table : mapping, optional
        {vessel: cells} of a hardware analogue; vessels not in it get one cell per level.
    """
    cells = sorted({int(c) for c in cells})
    sweep_cells = int(sweep_cells or cells[-1])
    notes = []
    if f is None:
        f = np.linspace(0.0, 20.0, 81)
    f = np.asarray(f, dtype=float)
    if design_frequency not in design_frequencies:
        design_frequencies = tuple(sorted(set(design_frequencies) | {design_frequency}))
    f = np.unique(np.concatenate([f, [design_frequency], list(design_frequencies)]))
    path = study_path(network, vessel)
    points = points_per_vessel or (33 if len(path) == 1 else 9)
    if reference_cells % (points - 1):
        raise LineanalogError("reference_cells must be a multiple of points_per_vessel - 1 (points on the grid)")
    sites, positions = path_sites(path, points)
    try:
        reference = continuous_reference(network, f, sites, cells=reference_cells)
    except SolveError as error:
        if f[0] != 0:
            raise
        notes.append(f"0 Hz left out: {error}")
        f = f[1:]
        reference = continuous_reference(network, f, sites, cells=reference_cells)

    def counts(level):
        if segment_table is None:
            return level
        return {v.name: int(segment_table.get(v.name, 1)) * level for v in network.vessels}

    z_a, z_x, p_a, p_x = {}, {}, {}, {}
    for n in cells:
        analogue = solve_analogue(network, design_frequency, f, cells=counts(n), shape=shape)
        exact = solve_frequency_exact(network, f, cells=counts(n), shape=shape)
        z_a[n], p_a[n] = analogue.input_impedance(), path_pressure(analogue, sites)
        z_x[n], p_x[n] = exact.input_impedance(), path_pressure(exact, sites)
    z_s, p_s = {}, {}
    for fd in design_frequencies:
        analogue = solve_analogue(network, fd, f, cells=counts(sweep_cells), shape=shape)
        z_s[fd], p_s[fd] = analogue.input_impedance(), path_pressure(analogue, sites)
    notes.append(f"continuous reference: exact cells, {reference_cells} and {2 * reference_cells} per vessel, "
                 f"Richardson-extrapolated (largest Richardson correction {reference.error_estimate:.1e})")
    return AnalogueStudy(network=network, f=f, path=[v.name for v, _ in path], sites=sites, positions=positions,
                         shape=shape, reference=reference,
                         cells=cells, design_frequency=float(design_frequency),
                         design_frequencies=[float(x) for x in design_frequencies], sweep_cells=sweep_cells,
                         z_analogue=z_a, z_exact=z_x, p_analogue=p_a, p_exact=p_x, z_sweep=z_s, p_sweep=p_s,
                         notes=notes, segment_table=dict(segment_table) if segment_table else None)
