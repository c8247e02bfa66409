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
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from lineanalog.circuit.cells import ORDER, build_circuit

__all__ = ["ErrorEstimate", "REFINEMENT", "DiscretisationWarning", "estimate_discretisation_error",
           "refine_to_tolerance"]

REFINEMENT = 3
"""Cells of the second solve per cell of the first."""

MAX_REFINEMENTS = 2
"""Refinements :func:`refine_to_tolerance` makes before it warns."""

MAX_REFINEMENT_FACTOR = 4.0
"""The most one refinement multiplies a vessel's cells by: near a zero of Z_in (a lossless open tube at its half-wave
frequency) the relative estimate is unbounded, and an unbounded factor had asked for 23 GB."""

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
    """

    f: np.ndarray
    input_impedance: np.ndarray
    pressure: np.ndarray
    order: int
    cells: int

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
    fine_network = _refined_network(circuit)
    fine_circuit = build_circuit(fine_network, float(np.max(solution.f)), warn_cutoff=False)
    fine = solve(fine_network, solution.f, circuit=fine_circuit)
    order = min(ORDER[layout.shape] for layout in circuit.layouts)
    factor = REFINEMENT ** order / (REFINEMENT ** order - 1.0)

    z, z_fine = solution.input_impedance(), fine.input_impedance()
    with np.errstate(divide="ignore", invalid="ignore"):
        zin = factor * np.abs(z - z_fine) / np.abs(z_fine)
    both_infinite = np.isinf(z) & np.isinf(z_fine)
    zin = np.where(both_infinite, 0.0, np.where(np.isinf(z) | np.isinf(z_fine), np.nan, zin))

    difference = np.zeros(solution.f.size)
    largest = np.zeros(solution.f.size)
    for name in circuit.network.vessel_names:
        positions, coarse = solution.pressure_profile(name)
        on_fine = fine.pressure(name, positions)  # the coarse nodes are fine nodes: weights 0 and 1
        difference = np.maximum(difference, np.max(np.abs(coarse - on_fine), axis=1))
        largest = np.maximum(largest, np.max(np.abs(on_fine), axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        pressure = np.where(largest > 0, factor * difference / largest, 0.0)
    return ErrorEstimate(f=solution.f.copy(), input_impedance=zin, pressure=pressure, order=order,
                         cells=int(circuit.n_cells))


def _tolerance_vessels(network) -> list:
    """(index, tolerance) of the vessels whose cell count comes from the tolerance rule."""
    chosen = []
    for vi, vessel in enumerate(network.vessels):
        rule = network.discretisation.for_vessel(vessel)
        if rule.rule == "tolerance":
            chosen.append((vi, rule.tolerance))
    return chosen


def refine_to_tolerance(solution, solve, estimate: ErrorEstimate):
    """A solution whose estimated error meets the tolerance rule, refining where the a-priori law fell short.

    The law of :func:`lineanalog.circuit.cells.cells_for_tolerance` bounds the error of the propagation along each
    vessel; at the input of a lossless line whose far end reflects, the error of Z_in is that times the sensitivity
    of Z_in to the line's phase, 2/|sin 2φ| for an open or closed end, which grows without bound at a resonance.
    So, where the estimate of Z_in or of the pressures exceeds the smallest tolerance of the vessels that follow
    the tolerance rule, those vessels get (estimate / tolerance)^(1/p) × 1.2 times their cells (at most
    :data:`MAX_REFINEMENT_FACTOR`, and only while the refined estimate fits in :data:`REFINEMENT_BYTES`) and the
    network is solved and estimated again, up to :data:`MAX_REFINEMENTS` times; fixed counts (``cells = N``) are never
    changed.  Returns (solution, estimate); warns with :class:`DiscretisationWarning`, naming the worst
    frequency, if the tolerance is still not met (a frequency on an exact resonance of a lossless network).
    """
    import warnings

    network = solution.network
    chosen = _tolerance_vessels(network)
    if not chosen:
        return solution, estimate
    tolerance = min(tol for _, tol in chosen)
    for _ in range(MAX_REFINEMENTS):
        zin, p, _f = estimate.worst()
        worst = max(np.nan_to_num(zin, nan=np.inf), p)
        if worst <= tolerance or not np.isfinite(worst):
            break
        factor = min((worst / tolerance) ** (1.0 / estimate.order) * 1.2, MAX_REFINEMENT_FACTOR)
        counts = np.bincount(solution.circuit.cell_vessel, minlength=len(network.vessels))
        refined_cells = counts.sum() + sum((factor - 1.0) * counts[vi] for vi, _tol in chosen)
        if REFINEMENT * refined_cells * 2 * solution.f.size * 16 * 3 > REFINEMENT_BYTES:
            break  # the estimate of the refined network would not fit: warn below instead
        vessels = list(network.vessels)
        for vi, _tol in chosen:
            layout = solution.circuit.layouts[vi]
            vessels[vi] = dataclasses.replace(vessels[vi], discretisation={
                "shape": layout.shape, "cells": int(np.ceil(counts[vi] * factor))})
        refined = dataclasses.replace(network, vessels=vessels, check_on_init=False)
        circuit = build_circuit(refined, float(np.max(solution.f)), warn_cutoff=False)
        solution = solve(network, solution.f, circuit=circuit)
        estimate = estimate_discretisation_error(solution, solve)
    zin, p, f_worst = estimate.worst()
    if not (max(zin, p) <= tolerance):
        warnings.warn(f"{network.title or network.origin or 'network'}: the estimated discretisation error "
                      f"({max(zin, p):.2g}, at {f_worst:g} Hz) exceeds the tolerance {tolerance:g} after "
                      "refinement; the frequency may sit on a resonance (or a zero of Z_in) of a lossless part of "
                      "the network (where Z_in's sensitivity to the phase is unbounded): leave it out, add losses, "
                      "or use exact cells", DiscretisationWarning, stacklevel=3)
    return solution, estimate
