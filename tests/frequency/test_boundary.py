"""Terminations and sources against closed forms; the cut-off warning."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from conftest import check_invariants
from lineanalog.circuit.cells import CutoffWarning, build_circuit
from networks import discretisation_table, netlist, source_table, termination_table, vessel_table

Z0 = 1050.0 * 5.0 / 1e-4

TUBE = discretisation_table(shape="exact", cells=1) + vessel_table("tube", "in", "out", 20)
EPS = np.finfo(float).eps


def line_input(load, f):
    t = np.tan(2 * np.pi * f * 0.2 / 5.0)
    return Z0 * (load + 1j * Z0 * t) / (Z0 + 1j * load * t)


def line_rounding(f):
    """How far one exact cell of the tube and :func:`line_input` may differ, relative: kl rounds by ε kl, which
    tan(kl) amplifies by 1 / |sin kl cos kl|, and the load formula by a few more: 16ε (1 + max kl / |sin kl cos kl|)
    (1.1e-13 at 10 Hz, kl = 2.5, measured 16ε there)."""
    kl = 2 * np.pi * np.asarray(f, dtype=float) * 0.2 / 5.0
    kl = kl[kl > 0]
    return 16 * EPS * (1 + np.max(kl / np.abs(np.sin(kl) * np.cos(kl)), initial=0.0))


def test_windkessel_termination():
    r1, r2, c = 1000e5, 9000e5, 1e-5 * 1e-5  # CGS numbers below, SI here
    network = netlist(TUBE + termination_table("out", "windkessel", r1=1000, r2=9000, compliance=1e-5)
                      + source_table("in"), frequencies="[0, 0.5, 3, 12]")
    solution = lineanalog.solve(network)
    check_invariants(solution)
    omega = solution.omega
    load = r1 + r2 / (1 + 1j * omega * r2 * c)
    np.testing.assert_allclose(solution.input_impedance(), line_input(load, solution.f),
                               rtol=line_rounding(solution.f))  # exact cells (1e-10 had been set)


def test_windkessels_of_a_tree_evaluated_together_equal_their_own_impedance():
    """The solvers take every three-element Windkessel in one real expression (assembly._boundary); it must equal
    1 / Windkessel.impedance term by term.  Bound 4 ulp: the two forms round differently, each by a few ulp
    (measured 8e-16 over 200 random R1, R2, C spanning five decades, R1 = 0 included)."""
    from lineanalog.compiled import compiled_module
    from lineanalog.frequency import assembly
    from lineanalog.model.boundary import Windkessel

    network = lineanalog.examples.load("stergiopulos1992-55")
    circuit = build_circuit(network, 10.0, warn_cutoff=False)
    f = np.r_[0.0, np.logspace(-2, 3, 41)]
    boundary = assembly._boundary(circuit, f, 2 * np.pi * f)
    kessels = [(circuit.node_index[node], t) for node, t in network.terminations.items() if isinstance(t, Windkessel)]
    assert len(kessels) == 28  # the tree's terminals: a test of the batch, not of one termination
    columns = {index: k for k, index in enumerate(boundary.nodes)}
    for index, termination in kessels:
        expected = 1.0 / termination.impedance(2 * np.pi * f)
        # the batch's closed form against 1 / Z(ω) of the termination: each a quotient of sums of products, a few
        # roundings apart: 4ε
        np.testing.assert_allclose(boundary.admittance[:, columns[index]], expected, rtol=4 * EPS, atol=0)
    if compiled_module("lineanalog.frequency.kernels", 1.0) is not None:  # compiled: the numpy form, bit for bit
        r1, r2, c = (np.array([getattr(t, name) for _, t in kessels]) for name in ("r1", "r2", "compliance"))
        w = 2 * np.pi * f[:, None]
        denominator = (r1 + r2) ** 2 + w * w * (r1 * r2 * c) ** 2
        numpy_form = (((r1 + r2) + w * w * ((r1 * r2 * c) * (r2 * c))) / denominator
                      + 1j * (w * (r2 * r2 * c) / denominator))
        compiled = np.column_stack([boundary.admittance[:, columns[index]] for index, _ in kessels])
        assert np.array_equal(compiled.view(float), numpy_form.view(float))
    # R1 = 0 (a pure R2 ∥ C) and a zero compliance (a resistance R1 + R2) go through the same expression
    first, second = [node for node, t in network.terminations.items() if isinstance(t, Windkessel)][:2]
    edge_cases = {first: Windkessel(0.0, 3e9, 2e-10), second: Windkessel(1e8, 2e9, 0.0)}
    changed = dataclasses.replace(network, terminations={**network.terminations, **edge_cases})
    circuit = build_circuit(changed, 10.0, warn_cutoff=False)
    boundary = assembly._boundary(circuit, f, 2 * np.pi * f)
    for node, termination in edge_cases.items():
        column = boundary.nodes.index(circuit.node_index[node])
        np.testing.assert_allclose(boundary.admittance[:, column], 1.0 / termination.impedance(2 * np.pi * f),
                                   rtol=4 * EPS, atol=0)  # as above


def test_a_windkessel_of_no_resistance_is_named_not_a_division_error():
    """R1 = R2 = 0 is a zero impedance at 0 Hz: the solve names the node (the compiled Windkessel loop returns
    inf/NaN for the check to find; with Python's error model it had raised ZeroDivisionError, found in review)."""
    pytest.importorskip("numba")
    import lineanalog.frequency.kernels  # noqa: F401  (loaded: the compiled Windkessel loop is used)
    from lineanalog.errors import SolveError
    from lineanalog.model.boundary import Windkessel

    network = lineanalog.examples.load("bifurcation")
    node = next(iter(network.terminations))
    network = dataclasses.replace(network, terminations={**network.terminations, node: Windkessel(0.0, 0.0, 1e-9)})
    with pytest.raises(SolveError, match=f"node '{node}' has an infinite admittance at 0 Hz"):
        lineanalog.solve(network, f=[0.0, 1.0])


def test_impedance_table_termination_and_refusal_outside_it():
    network = netlist(TUBE + termination_table("out", "impedance", table=[[0, 5000, 0], [10, 1000, -3000]])
                      + source_table("in"), frequencies="[0, 5, 10]")
    solution = lineanalog.solve(network)
    load = np.array([5000, 3000 - 1500j, 1000 - 3000j]) * 1e5  # linear interpolation of Re and Im
    # one exact cell against the closed form (line_rounding; 1e-10 had been set)
    np.testing.assert_allclose(solution.input_impedance(), line_input(load, solution.f), rtol=line_rounding(solution.f))
    with pytest.raises(lineanalog.SolveError, match="outside"):
        lineanalog.solve(network, f=[11.0])


def test_pressure_source_with_matched_impedance_launches_half_the_pressure():
    """A pressure source P_s behind Z0 into a matched tube: the tube sees P_s / 2 and no reflection."""
    network = netlist(TUBE + termination_table("out", "matched")
                      + source_table("in", "pressure", amplitude="2 mmHg", phase="30 deg", impedance="matched"),
                      frequencies="[1, 7]")
    solution = lineanalog.solve(network)
    check_invariants(solution)
    expected = 133.322387415 * np.exp(1j * np.pi / 6)
    # the unit conversion, e^{jπ/6} and the divider Z0 / (Z0 + Z0): a few roundings; |e^{−jkl}| of the exact cell
    # one more: 8ε (measured 1.1ε; 1e-12 had been set)
    np.testing.assert_allclose(solution.node_pressure("in"), expected, rtol=8 * EPS)
    np.testing.assert_allclose(np.abs(solution.node_pressure("out")), abs(expected), rtol=8 * EPS)


def test_ideal_pressure_source_and_transfer():
    network = netlist(TUBE + termination_table("out", "closed") + source_table("in", "pressure", amplitude=100),
                      frequencies="[2.5]")
    solution = lineanalog.solve(network)
    assert solution.node_pressure("in")[0] == 10.0  # 100 dyn/cm^2 = 10 Pa, imposed exactly
    kl = 2 * np.pi * 2.5 * 0.2 / 5.0
    # closed end: P(l)/P(0) = 1 / cos(kl); exact cells
    # cos(kl) of a rounded kl, condition kl tan kl = 0.46, and the cell's own: 8ε (measured 1ε; 1e-10 had been set)
    assert solution.transfer("tube", 0.2)[0] == pytest.approx(1 / np.cos(kl), rel=8 * EPS, abs=0)


def test_source_amplitude_table():
    network = netlist(TUBE + termination_table("out", "matched")
                      + source_table("in", table=[[0, 2, "0 deg"], [10, 4, "90 deg"]]), frequencies="[0, 5, 10]")
    solution = lineanalog.solve(network)
    flows = solution.source_flow()
    # Re and Im interpolated linearly, the unit conversions and 1e6 back: 8ε of the largest, 4 (measured 3.8ε)
    np.testing.assert_allclose(flows * 1e6, [2, 1 + 2j, 4j], rtol=0, atol=8 * EPS * 4)


def test_cutoff_warning():
    network = netlist(TUBE.replace('shape = "exact"', 'shape = "T"').replace("cells = 1", "cells = 4")
                      + termination_table("out", "matched") + source_table("in"), frequencies="[30]")
    # cut-off c / (pi h) = 5 / (pi 0.05) = 31.8 Hz per cell
    with pytest.warns(CutoffWarning, match="cut-off"):
        lineanalog.solve(network)
    lineanalog.solve(network, f=[5.0])  # far below: no warning (warnings are errors in the test run)
