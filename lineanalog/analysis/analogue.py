r"""Hardware-style analogues against the frequency-exact network and the continuous line.

The comparison (:func:`analogue_study`) sets three solutions side by side over frequency: the analogue (N cells per
segment, values fixed at ω_d), the *frequency-exact network* (the same N cells and shape, Womersley evaluated at
every frequency) and the *continuous reference* (exact uniform-line cells with Womersley at every frequency, M and
2M cells per vessel, Richardson-extrapolated: exact for uniform vessels, error O(M⁻⁴) for tapered ones).

The analogue's element values are :mod:`lineanalog.circuit.analogue`'s.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from lineanalog.analysis.validation import observed_order
from lineanalog.circuit.analogue import analogue_circuit, with_cells
from lineanalog.circuit.cells import build_circuit
from lineanalog.errors import LineanalogError, SolveError
from lineanalog.frequency.solver import solve
from lineanalog.model.network import Network

__all__ = ["AnalogueStudy", "analogue_study", "continuous_reference", "path_pressure", "path_sites",
           "solve_analogue", "solve_frequency_exact", "study_path"]


# --- solutions -----------------------------------------------------------------------------------------------------
def solve_analogue(network: Network, design_frequency: float, f, *, cells=None, shape: str | None = None):
    """Solve the analogue (values fixed at ``design_frequency``) at frequencies ``f``; returns a Solution."""
    circuit = analogue_circuit(network, design_frequency, cells=cells, shape=shape, f_max=float(np.max(f)))
    return solve(network, f, circuit=circuit)


def solve_frequency_exact(network: Network, f, *, cells=None, shape: str | None = None):
    """Solve with the same cells as the analogue but the loss models evaluated at every frequency."""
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
