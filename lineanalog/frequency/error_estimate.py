"""How far a solution is from the continuous line: a Richardson estimate from a second solve with three times the
cells.

A ladder of N cells of order p has, at each frequency, X_N = X + a h^p + O(h^(p+1)).  With X_3N from the same
vessels cut into three times as many cells, the error of X_N is estimated as

    e_N ≈ (X_N − X_3N) · 3^p / (3^p − 1)            (9/8 for T, π and exact cells, 3/2 for Γ cells)

Three, not two: the nodes of N cells are nodes of 3N cells for every shape (T cells have theirs at cell centres,
which halving would not keep), so pressures are compared node by node with no interpolation.  The estimate is
asymptotic: it holds once the cells resolve the waves (the tolerance rule's counts do), and it measures the
discretisation only — not the model's departure from the physics it idealises.  Where a network mixes shapes, the
lowest order present sets the factor.

The relative error of the input impedance is |e| / |Z_in(3N)| per frequency; that of the pressures is the largest
|e| over all nodes relative to the largest |P| at that frequency (a pointwise ratio means nothing at the nodes of a
standing wave).

At a zero of Z_in (a lossless tube with an open end at its half-wave frequency) the relative error has no bound
however fine the cells, and at a pole neither has it (nor has that of the pressures behind a flow source); the
error on the natural scale stays small there: |e| relative to the characteristic impedance Z_ref of the vessels at
the source (ρc/A, in parallel) where |Z_in| < Z_ref, the error of the admittance relative to 1/Z_ref where
|Z_in| > Z_ref (``input_impedance_natural``).  A frequency where the relative error exceeds the tolerance but the
natural one does not, and |Z_in| is within :data:`RESONANCE_BAND` of 0 or of ∞ on that scale, is *at a
resonance*: :func:`refine_to_tolerance` does not refine for it (no refinement could help) and says so.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from lineanalog.circuit.cells import ORDER, build_circuit

__all__ = ["ErrorEstimate", "REFINEMENT", "DiscretisationWarning", "estimate_discretisation_error",
           "refine_to_tolerance", "FINE_CHUNK_BYTES", "REFINEMENT_BYTES", "MAX_REFINEMENT_FACTOR",
           "MAX_REFINEMENTS", "piece_length"]

REFINEMENT = 3
"""Cells of the second solve per cell of the first."""

MAX_REFINEMENTS = 2
"""Refinements :func:`refine_to_tolerance` makes before it warns."""

MAX_REFINEMENT_FACTOR = 4.0
"""The most one refinement multiplies a vessel's cells by: near a zero of Z_in (a lossless open tube at its half-wave
frequency) the relative estimate is unbounded, and an unbounded factor had asked for 23 GB."""

RESONANCE_BAND = 1e-2
"""|Z_in| / Z_ref below this, or above its inverse, counts as at a zero or a pole of Z_in."""

REFINEMENT_BYTES = 256 * 2**20
"""No refinement whose estimate (three times its cells, every node and branch at every frequency, complex) would
exist in more than this; past it :func:`refine_to_tolerance` stops and warns."""


class DiscretisationWarning(UserWarning):
    """The estimated discretisation error of a solution exceeds the tolerance asked for."""


@dataclass(frozen=True)
class ErrorEstimate:
    """Estimated relative discretisation error of a solution, per frequency.

    Attributes
    ----------
    f : (nf,) frequencies, Hz
    input_impedance : (nf,) relative error of Z_in (0 where Z_in is infinite in both solves, NaN where only one is)
    pressure : (nf,) largest error of the node pressures relative to the largest pressure
    order : the order p used in the Richardson factor
    cells : cells of the solution; the second solve had ``REFINEMENT`` times as many
    input_scale : (nf,) |Z_in| / Z_ref of the finer solve (Z_ref: the source vessels' ρc/A in parallel)
    input_impedance_natural : (nf,) the error of Z_in relative to Z_ref where |Z_in| < Z_ref, of Y_in relative to
        1/Z_ref where |Z_in| > Z_ref
    """

    f: np.ndarray
    input_impedance: np.ndarray
    pressure: np.ndarray
    order: int
    cells: int
    input_scale: np.ndarray | None = None
    input_impedance_natural: np.ndarray | None = None

    def at_resonance(self, tolerance: float) -> np.ndarray:
        """Frequencies at a zero or a pole of Z_in: the relative error of Z_in above ``tolerance`` only because
        |Z_in| nearly vanishes or diverges (its error on the natural scale is within ``tolerance``)."""
        if self.input_scale is None:
            return np.zeros(self.f.shape, dtype=bool)
        near = (self.input_scale < RESONANCE_BAND) | (self.input_scale > 1.0 / RESONANCE_BAND)
        exceeds = ~(np.nan_to_num(self.input_impedance, nan=np.inf) <= tolerance)
        return near & exceeds & (np.nan_to_num(self.input_impedance_natural, nan=np.inf) <= tolerance)

    def worst_away_from_resonances(self, tolerance: float) -> tuple[float, float, float]:
        """As :meth:`worst`, over the frequencies not :meth:`at_resonance`."""
        keep = ~self.at_resonance(tolerance)
        if not keep.any():
            return 0.0, 0.0, float("nan")
        zin, p = self.input_impedance[keep], self.pressure[keep]
        k = int(np.nanargmax(np.maximum(zin, p)))
        return float(np.nanmax(zin)), float(np.nanmax(p)), float(self.f[keep][k])

    def worst(self) -> tuple[float, float, float]:
        """(largest Z_in error, largest pressure error, the frequency of the larger of the two)."""
        zin = float(np.nanmax(self.input_impedance)) if self.f.size else 0.0
        p = float(np.nanmax(self.pressure)) if self.f.size else 0.0
        k = int(np.nanargmax(np.maximum(self.input_impedance, self.pressure))) if self.f.size else 0
        return zin, p, float(self.f[k]) if self.f.size else float("nan")


def _refined_network(circuit):
    """The circuit's network with every vessel fixed at REFINEMENT times its cells, in its own shape."""
    network = circuit.network
    counts = np.bincount(circuit.cell_vessel, minlength=len(network.vessels))
    vessels = []
    for vi, vessel in enumerate(network.vessels):
        layout = circuit.layouts[vi]
        override = {"shape": layout.shape, "cells": int(REFINEMENT * counts[vi])}
        vessels.append(dataclasses.replace(vessel, discretisation=override))
    return dataclasses.replace(network, vessels=vessels, check_on_init=False)


def estimate_discretisation_error(solution, solve) -> ErrorEstimate:
    """The Richardson estimate of ``solution``'s error (a full :class:`~lineanalog.frequency.solution.Solution`),
    from ``solve`` (:func:`lineanalog.frequency.solver.solve`, passed in by the caller) at three times the cells."""
    circuit = solution.circuit
    if not circuit.layouts:  # lumped elements only: no cells, so nothing is discretised and nothing to estimate
        zero = np.zeros(solution.f.size)
        return ErrorEstimate(f=solution.f, input_impedance=zero, pressure=zero.copy(), order=2, cells=0)
    fine_network = _refined_network(circuit)
    fine_circuit = build_circuit(fine_network, float(np.max(solution.f)), warn_cutoff=False)
    z_fine, difference, largest = _finer_solve(solution, fine_network, fine_circuit, solve)
    order = min(ORDER[layout.shape] for layout in circuit.layouts)
    factor = REFINEMENT ** order / (REFINEMENT ** order - 1.0)

    z = solution.input_impedance()
    with np.errstate(divide="ignore", invalid="ignore"):
        zin = factor * np.abs(z - z_fine) / np.abs(z_fine)
    both_infinite = np.isinf(z) & np.isinf(z_fine)
    zin = np.where(both_infinite | (z == z_fine), 0.0, np.where(np.isinf(z) | np.isinf(z_fine), np.nan, zin))

    with np.errstate(divide="ignore", invalid="ignore"):
        pressure = np.where(largest > 0, factor * difference / largest, 0.0)
    network = circuit.network
    z_ref = 1.0 / sum(1.0 / float(v.characteristic_impedance(0.0 if end == "proximal" else v.length))
                      for v, end in network.vessels_at(network.source.node))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        scale = np.abs(z_fine) / z_ref
        natural = np.where(scale <= 1.0, factor * np.abs(z - z_fine) / z_ref,
                           factor * np.abs(1.0 / z - 1.0 / z_fine) * z_ref)
    natural = np.where(both_infinite, 0.0, np.where(np.isfinite(natural), natural, np.nan))
    return ErrorEstimate(f=solution.f.copy(), input_impedance=zin, pressure=pressure, order=order,
                         cells=int(circuit.n_cells), input_scale=scale, input_impedance_natural=natural)


FINE_CHUNK_BYTES = 64 * 2**20
"""The most memory one piece of the finer solve's results may take (:func:`_finer_solve`): each piece is a call of
the solve, with its set-up (adan56 at 1000 f: 64 frequencies a piece, 16 calls; pieces of 16 frequencies had cost 40 %
more CPU than pieces of 96, measured; benchmarks/README.md).  The flow samples are counted apart even where they are
the branch flows (T cells), so a piece may take less."""

PIECE_BLOCK = 16
"""Pieces of the finer solve hold whole blocks of this many frequencies: the compiled kernels' blocks
(:data:`lineanalog.frequency.kernels.LANES`, not imported here: that imports numba; tests/frequency checks that the
two agree)."""


def _finer_solve(solution, fine_network, fine_circuit, solve):
    """(Z_in, the largest |P − P_fine| and the largest |P_fine| per frequency) of the finer solve, made in pieces of
    whole blocks of frequencies whose results take at most :data:`FINE_CHUNK_BYTES`, each piece's arrays written
    over the last one's (``solve(..., out=)``).

    Only these three numbers per frequency are kept of the finer solve, yet as one piece its results were the
    largest arrays of a run (adan56 at 1000 frequencies: 21,003 nodes and 21,002 branches, 672 MB), every page of
    them faulting on first touch and read back from memory by the checks and the comparison.  Each piece is a
    full solve with every check a solve makes (finite values, backward errors); every frequency is solved by the
    same operations whatever the frequencies beside it (pieces hold whole blocks of
    :data:`lineanalog.frequency.kernels.LANES`), so the numbers are those of one piece, bit for bit
    (tests/frequency/test_error_estimate_nodes.py)."""
    f = solution.f
    nf = f.size
    columns = fine_circuit.n_nodes + fine_circuit.n_branches + fine_circuit.sample_branch.size
    step = piece_length(nf, FINE_CHUNK_BYTES // (16 * max(columns, 1)))
    plan = _node_plan(solution, fine_circuit)
    z_fine = np.empty(nf, dtype=complex)
    difference, largest = np.zeros(nf), np.zeros(nf)
    fine = None
    for start in range(0, nf, step):
        rows = slice(start, min(start + step, nf))
        reuse = fine if fine is not None and fine.f.size == rows.stop - start else None
        fine = solve(fine_network, f[rows], circuit=fine_circuit, out=reuse)
        z_fine[rows] = fine.input_impedance()
        coarse = solution if step >= nf else dataclasses.replace(
            solution, f=f[rows], pressure_nodes=solution.pressure_nodes[rows], branch_flow=solution.branch_flow[rows],
            flow_samples=solution.flow_samples[rows], error_estimate=None)
        difference[rows], largest[rows] = _node_differences(coarse, fine, plan)
    return z_fine, difference, largest


def piece_length(nf: int, rows: int) -> int:
    """Frequencies per piece of :func:`_finer_solve`: all of them when they fit in ``rows``, else ``rows`` rounded
    down to whole blocks of lanes (at least one block)."""
    if rows >= nf:
        return nf
    return max(PIECE_BLOCK, rows // PIECE_BLOCK * PIECE_BLOCK)


def _node_plan(solution, fine_circuit):
    """Where :func:`_node_differences` reads each coarse node's pressure in the finer solve's nodes (np.interp's
    weights, for all vessels at once), or None where a node lies outside its vessel's fine samples (never: node
    positions lie in the vessel)."""
    coarse_nodes, low, high, width, offset, take, direct = [], [], [], [], [], [], []
    for name in solution.network.vessel_names:
        layout, fine_layout = solution.circuit.layout(name), fine_circuit.layout(name)
        s, positions, nodes = layout.pressure_positions, fine_layout.pressure_positions, fine_layout.pressure_nodes
        n = len(positions)
        if not (np.all(np.isfinite(s)) and s.min(initial=0.0) >= positions[0] and s.max(initial=0.0) <= positions[-1]):
            return None
        below = np.searchsorted(positions, s, side="right") - 1
        j = np.clip(below, 0, max(n - 2, 0))
        after = np.minimum(j + 1, n - 1)
        nearest = np.clip(below, 0, n - 1)
        coarse_nodes.append(layout.pressure_nodes)
        low.append(nodes[j])
        high.append(nodes[after])
        width.append(positions[after] - positions[j])
        offset.append(s - positions[j])
        take.append(nodes[nearest])  # a position at a sample takes it
        direct.append((positions[nearest] == s) | (n == 1))
    coarse_nodes, low, high, width, offset, take, direct = (
        np.concatenate(a) for a in (coarse_nodes, low, high, width, offset, take, direct))
    between = np.flatnonzero(~direct)  # (the position of a node computed for both counts may differ by rounding)
    return coarse_nodes, low, high, width, offset, take, between


def _node_differences(solution, fine, plan=None) -> tuple[np.ndarray, np.ndarray]:
    """Per frequency, the largest |P − P_fine| over the nodes of every vessel of ``solution`` and the largest |P_fine|
    there, P_fine read off ``fine`` at the node's position (the coarse nodes are fine nodes: weights 0 and 1);
    ``plan`` is :func:`_node_plan`'s for the two circuits (made here if not given).

    The arithmetic of ``fine.pressure(vessel, positions)`` (np.interp's, :meth:`Solution._interpolate`) vessel by
    vessel, done for the nodes of all vessels at once in chunks of frequencies: the loop over vessels with its
    (frequencies × nodes) gathers had been 76 ms of adan56's estimate (77 vessels, 81 f), for the same bits (the
    same operations per value, and maxima, which do not depend on the order)."""
    nf = solution.f.size
    plan = _node_plan(solution, fine.circuit) if plan is None else plan
    if plan is None:
        return _node_differences_by_vessel(solution, fine)  # (never: node positions lie in the vessel)
    coarse_nodes, low, high, width, offset, take, between = plan
    difference, largest = np.zeros(nf), np.zeros(nf)
    high_between, low_between, width_between, offset_between = high[between], low[between], width[between], offset[
        between]
    step = max(1, (1 << 17) // max(coarse_nodes.size, 1))
    for start in range(0, nf, step):
        rows = slice(start, start + step)
        values = fine.pressure_nodes[rows]
        # a sample itself where a node is one (the interpolation's p.real + 1j p.imag differs from it in the sign
        # of a zero part at most, which no magnitude below sees)
        on_fine = np.take(values, take, axis=1)  # (row-major, as the maxima along the rows read it)
        if between.size:
            parts = []
            upper, lower = np.take(values, high_between, axis=1), np.take(values, low_between, axis=1)
            for top, bottom in ((upper.real, lower.real), (upper.imag, lower.imag)):
                with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
                    slope = (top - bottom) / width_between
                    parts.append(slope * offset_between + bottom)
            on_fine[:, between] = parts[0] + 1j * parts[1]
        if not np.isfinite(on_fine.view(float)).all():  # np.interp's own fallbacks for non-finite slopes: vessel
            return _node_differences_by_vessel(solution, fine)  # by vessel (the float view: a third of the time)
        largest[rows] = np.maximum(largest[rows], np.max(np.abs(on_fine), axis=1))
        away = np.take(solution.pressure_nodes[rows], coarse_nodes, axis=1)
        away -= on_fine  # (a gathered copy: P − P_fine in its place)
        difference[rows] = np.maximum(difference[rows], np.max(np.abs(away), axis=1))
    return difference, largest


def _node_differences_by_vessel(solution, fine) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_node_differences` through ``fine.pressure``, one vessel at a time."""
    difference = np.zeros(solution.f.size)
    largest = np.zeros(solution.f.size)
    for name in solution.network.vessel_names:
        positions, coarse = solution.pressure_profile(name)
        on_fine = fine.pressure(name, positions)  # the coarse nodes are fine nodes: weights 0 and 1
        difference = np.maximum(difference, np.max(np.abs(coarse - on_fine), axis=1))
        largest = np.maximum(largest, np.max(np.abs(on_fine), axis=1))
    return difference, largest


def _tolerance_vessels(network) -> list:
    """(index, tolerance) of the vessels whose cell count comes from the tolerance rule."""
    chosen = []
    for vi, vessel in enumerate(network.vessels):
        rule = network.discretisation.for_vessel(vessel)
        if rule.rule == "tolerance":
            chosen.append((vi, rule.tolerance))
    return chosen


def refine_to_tolerance(solution, solve, estimate: ErrorEstimate, check_memory=None):
    """A solution whose estimated error meets the tolerance rule, refining where the a-priori law fell short.

    The law of :func:`lineanalog.circuit.cells.cells_for_tolerance` bounds the error of the propagation along each
    vessel; at the input of a lossless line whose far end reflects, the error of Z_in is that times the sensitivity
    of Z_in to the line's phase, 2/|sin 2φ| for an open or closed end, which grows without bound at a resonance.
    So, where the estimate of Z_in or of the pressures exceeds the smallest tolerance of the vessels that follow
    the tolerance rule, those vessels get (estimate / tolerance)^(1/p) × 1.2 times their cells (at most
    :data:`MAX_REFINEMENT_FACTOR`, and only while the refined estimate fits in :data:`REFINEMENT_BYTES`) and the
    network is solved and estimated again, up to :data:`MAX_REFINEMENTS` times; fixed counts (``cells = N``) are never
    changed.  Before each refinement ``check_memory(held, refined network, cells per vessel, f)`` is asked
    whether its memory fits beside the solutions held (the solver passes
    :func:`lineanalog.frequency.budget.check_refinement` with its ``max_memory``): where it returns a reason the
    refinement is not made.  Returns (solution, estimate); warns with
    :class:`DiscretisationWarning`, naming the worst frequency (and the memory, where the budget stopped it), if
    the tolerance is still not met (a frequency on an exact resonance of a lossless network).
    """
    import warnings

    network = solution.network
    chosen = _tolerance_vessels(network)
    if not chosen:
        return solution, estimate
    tolerance = min(tol for _, tol in chosen)
    first, over_budget = solution, None  # (the caller holds the first solution while it refines)
    for _ in range(MAX_REFINEMENTS):
        zin, p, _f = estimate.worst_away_from_resonances(tolerance)
        worst = max(np.nan_to_num(zin, nan=np.inf), p)
        if worst <= tolerance or not np.isfinite(worst):
            break
        factor = min((worst / tolerance) ** (1.0 / estimate.order) * 1.2, MAX_REFINEMENT_FACTOR)
        counts = np.bincount(solution.circuit.cell_vessel, minlength=len(network.vessels))
        refined_cells = counts.sum() + sum((factor - 1.0) * counts[vi] for vi, _tol in chosen)
        needed = REFINEMENT * refined_cells * 2 * solution.f.size * 16 * 3
        if needed > REFINEMENT_BYTES:  # the estimate of the refined network would not fit: say so below
            over_budget = (f"refining it ({factor:.2g} times the cells) was not tried: its estimate would take about "
                           f"{needed / 2**20:.0f} MiB, more than the {REFINEMENT_BYTES / 2**20:.0f} MiB a refinement "
                           "may (lineanalog.frequency.error_estimate.REFINEMENT_BYTES)")
            break
        vessels, cells = list(network.vessels), counts.copy()
        for vi, _tol in chosen:
            layout = solution.circuit.layouts[vi]
            cells[vi] = int(np.ceil(counts[vi] * factor))
            vessels[vi] = dataclasses.replace(vessels[vi], discretisation={
                "shape": layout.shape, "cells": int(cells[vi])})
        refined = dataclasses.replace(network, vessels=vessels, check_on_init=False)
        held = [first] if solution is first else [first, solution]
        over_budget = None if check_memory is None else check_memory(held, refined, cells, solution.f)
        if over_budget is not None:
            break
        circuit = build_circuit(refined, float(np.max(solution.f)), warn_cutoff=False)
        solution = solve(network, solution.f, circuit=circuit)
        estimate = estimate_discretisation_error(solution, solve)
    name = network.title or network.origin or "network"
    zin, p, f_worst = estimate.worst_away_from_resonances(tolerance)
    if over_budget is not None:
        warnings.warn(f"{name}: the estimated discretisation error ({max(zin, p):.2g}, at {f_worst:g} Hz) exceeds "
                      f"the tolerance {tolerance:g}; {over_budget}", DiscretisationWarning, stacklevel=3)
    elif not (max(zin, p) <= tolerance):
        warnings.warn(f"{name}: the estimated discretisation error ({max(zin, p):.2g}, at {f_worst:g} Hz) exceeds "
                      f"the tolerance {tolerance:g} after refinement; leave that frequency out, add losses, or use "
                      "exact cells", DiscretisationWarning, stacklevel=3)
    resonant = estimate.at_resonance(tolerance)
    if resonant.any():
        k = np.flatnonzero(resonant)
        listed = ", ".join(f"{estimate.f[i]:g} Hz ({'a zero' if estimate.input_scale[i] < 1 else 'a pole'}, "
                           f"|Z_in| = {estimate.input_scale[i]:.1e} Z0)" for i in k[:4]) + (", ..." if k.size > 4
                                                                                           else "")
        warnings.warn(f"{name}: Z_in is at a resonance of a lossless part of the network at {listed}, where its "
                      "relative error is unbounded whatever the cells; on the scale of the source vessel's "
                      "characteristic impedance Z0 its error there is at most "
                      f"{float(np.nanmax(estimate.input_impedance_natural[k])):.1e}, within the tolerance",
                      DiscretisationWarning, stacklevel=3)
    return solution, estimate
