"""The error estimate's comparison of the node pressures with the finer solve (all vessels at once, in chunks of
frequencies) against the vessel-by-vessel loop through ``Solution.pressure`` it replaces, bit for bit.

Both take the largest |P − P_fine| and |P_fine| per frequency from the same values: at a coarse node that is a
fine node the fine sample itself, elsewhere np.interp's arithmetic (slope (s − s_j) + p_j on the real and
imaginary parts), and maxima do not depend on the order they are taken in — so equality is exact.  With three
times the cells every coarse node is a fine node (its position may differ from the fine one's by rounding, and is
then interpolated); with twice the cells (T cells have their nodes at cell centres) most are not, which exercises
the interpolation throughout.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog.circuit.cells import build_circuit
from lineanalog.frequency import error_estimate


def _finer(solution, factor):
    network, circuit = solution.network, solution.circuit
    counts = np.bincount(circuit.cell_vessel, minlength=len(network.vessels))
    vessels = [dataclasses.replace(v, discretisation={"shape": circuit.layouts[i].shape,
                                                       "cells": int(factor * counts[i])})
               for i, v in enumerate(network.vessels)]
    network = dataclasses.replace(network, vessels=vessels, check_on_init=False)
    return lineanalog.solve(network, solution.f, circuit=build_circuit(network, float(solution.f.max()),
                                                                       warn_cutoff=False))


@pytest.mark.parametrize("name", ["dog-aorta-fig6", "circle-of-willis", "bifurcation", "fig5-tube-mean-flow"])
@pytest.mark.parametrize("factor", [3, 2])
def test_node_differences_are_the_vessel_loops(name, factor):
    network = lineanalog.examples.load(name)
    solution = lineanalog.solve(network)
    fine = _finer(solution, factor)
    ours = error_estimate._node_differences(solution, fine)
    loop = error_estimate._node_differences_by_vessel(solution, fine)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(ours, loop))
    between = sum(int(np.count_nonzero(~np.isin(solution.circuit.layout(v).pressure_positions,
                                                fine.circuit.layout(v).pressure_positions)))
                  for v in network.vessel_names)
    assert factor == 3 or between > 0  # with twice the cells the interpolation is exercised (with three, the
    # positions of the same node computed for both counts may differ by rounding, and are interpolated too)
    if factor == 3:  # the estimate's own refinement: the coarse nodes are fine nodes, nothing is interpolated
        assert ours[0].max() > 0  # (the two discretisations differ: the comparison is not of zeros)


@pytest.mark.parametrize("name, backend", [("adan56", "auto"), ("circle-of-willis", "auto"), ("bifurcation", "numpy"),
                                           ("fig5-tube-mean-flow", "auto")])
def test_finer_solve_in_pieces_is_one_piece(name, backend, monkeypatch):
    """The estimate's finer solve made in pieces of 16 frequencies (each written over the last one's arrays, the last
    one shorter) gives the estimate of one piece bit for bit: every frequency is solved by the same operations
    whichever frequencies share its solve (whole blocks of lanes), and the estimate's per-frequency numbers are
    maxima and ratios of those."""
    network = lineanalog.examples.load(name)
    f = np.linspace(0.0, 20.0, 57) if network.frequencies.size < 40 else None  # pieces 16, 16, 16, 9
    whole = lineanalog.solve(network, f, backend=backend, estimate_error=True).error_estimate
    monkeypatch.setattr(error_estimate, "FINE_CHUNK_BYTES", 1)  # the smallest piece: one block of lanes
    pieces = lineanalog.solve(network, f, backend=backend, estimate_error=True).error_estimate
    assert whole.f.size > 3 * error_estimate.PIECE_BLOCK  # (so that there are several pieces and a shorter last one)
    for field in ("input_impedance", "pressure", "input_scale", "input_impedance_natural"):
        assert getattr(whole, field).tobytes() == getattr(pieces, field).tobytes(), field


def test_piece_block_is_the_kernels_lanes():
    kernels = pytest.importorskip("lineanalog.frequency.kernels")
    assert error_estimate.PIECE_BLOCK == kernels.LANES
    assert error_estimate.piece_length(1000, 10_000) == 1000  # all fit: one piece
    assert error_estimate.piece_length(1000, 100) == 96 and error_estimate.piece_length(1000, 3) == 16
