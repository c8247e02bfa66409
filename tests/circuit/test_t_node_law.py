"""The T cells' centre nodes on a resistive taper (:func:`lineanalog.circuit.cells.t_node_coefficients`): the error
the propagation law (φ²/8 + φ³/24) / N² leaves out, measured against an independent discretisation.

The vessel is PWDB's left ophthalmic artery as bundled (pwdb-baseline: 11 mm, radius 0.612 → 0.306 mm, 11.5 m/s,
Poiseuille, Kelvin–Voigt wall τ = 19 ms, its Windkessel), the vessel that held the estimated error of pwdb-baseline
before this law (2.0e-3 of the largest pressure with 3 cells, where the propagation law gave 2.0e-4).  The reference
is the same vessel in exact cells, 2·3⁷ of them: their nodes are cell edges (no split of a cell's series impedance
between two branches, so none of the error tested here), and every centre (k + ½) l / N of N = 3ᵃ T cells is one of
their edges, so no interpolation.  Exact cells are second order on a taper: the step from 2·3⁶ cells bounds their
own error (checked below 1e-8, four orders under the smallest error compared).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog.circuit import cells as cells_module
from lineanalog.circuit.analogue import with_cells
from lineanalog.circuit.cells import (
    LAW_SAFETY,
    cell_counts,
    electrical_lengths,
    per_length_immittances,
    t_node_coefficients,
)
from lineanalog.io.netlist import parse_netlist

F = np.array([1.0, 5.5, 20.0])

OPHTHALMIC = """[netlist]
units = "SI"
[blood]
density = 1060.0
viscosity = 0.0025
[losses]
viscous = "poiseuille"
[analysis]
frequencies = [1.0, 5.5, 20.0]
[[vessel]]
name = "tube"
proximal = "in"
distal = "out"
length = 0.011
radius = {radius}
wave_speed = 11.5
losses = {{ wall = "voigt", relaxation_time = 0.01913210592117907 }}
[[termination]]
node = "out"
kind = "windkessel"
r1 = 45393864712.79214
r2 = 123416135287.20786
compliance = 2.3933e-12
[source]
node = "in"
kind = "flow"
"""
TAPERED = '{ kind = "linear", proximal = 0.000612, distal = 0.000306 }'
UNIFORM = "0.000459"  # the taper's mean radius


def network(radius=TAPERED):
    return parse_netlist(OPHTHALMIC.format(radius=radius))


def node_errors(net, counts):
    """Per count, per frequency: max over the T cells' nodes of |P − P_ref| / max |P_ref|."""
    reference = lineanalog.solve(with_cells(net, 2 * 3 ** 7, "exact"), f=F)
    coarser = lineanalog.solve(with_cells(net, 2 * 3 ** 6, "exact"), f=F)
    s, p = coarser.pressure_profile("tube")
    own = np.max(np.abs(p - reference.pressure("tube", s)), axis=1) / np.max(np.abs(p), axis=1)
    assert np.all(own < 1e-8), own  # (the reference's own error is 9/8 of this step or less)
    errors = []
    for n in counts:
        s, p = lineanalog.solve(with_cells(net, n, "T"), f=F).pressure_profile("tube")
        p_ref = reference.pressure("tube", s)
        errors.append(np.max(np.abs(p - p_ref), axis=1) / np.max(np.abs(p_ref), axis=1))
    return np.array(errors)


def coefficient_at(vessel, f):
    """B at the one frequency f (the law takes the largest over f_max 2⁻ᵏ)."""
    octaves = cells_module.NODE_OCTAVES
    try:
        cells_module.NODE_OCTAVES = 1
        return t_node_coefficients([vessel], f)[0]
    finally:
        cells_module.NODE_OCTAVES = octaves


def test_the_centre_nodes_of_t_cells_on_a_resistive_taper_are_second_order_and_follow_the_law():
    net = network()
    vessel = net.vessels[0]
    errors = node_errors(net, [27, 81, 243])
    order = np.log(errors[1] / errors[2]) / np.log(3.0)
    # second order; the next term is O(h |A'/A|) relative to it, h |A'/A| = 0.025 at the distal end with 81 cells,
    # so the order from 81 to 243 cells is 2 − log₃(1 + O(0.025 · 2/3)) ≥ 2 − 0.02 (measured 1.98 at each frequency)
    assert np.all(np.abs(order - 2.0) < 0.05), order
    # the law is the travelling wave's flow, Q = P/Z0; this vessel's Windkessel (r1 = ρc/A at its end) is below
    # the lossy |Z0| there, so its flow, and the error with it, is |Z0|/|Z_L| = 2.0–2.6 times that: B |Z0|/|Z_L|
    # is the measured e N² to within the O(h) terms left at 243 cells (e N² still grows 2 % from 81 to 243, so
    # about 1 % more to come), the vessel's pressure drop over its length (4 % of P: Q is P/Z_L at the end, not
    # all along) and the propagation error (the uniform vessel's, 1.4 % of this one's): within 10 %
    for j, f in enumerate(F):
        z, y = per_length_immittances(vessel, np.array([vessel.length]), np.array([2 * np.pi * f]))
        load = abs(np.sqrt(z / y)[0, 0]) / abs(net.terminations["out"].impedance(np.array([2 * np.pi * f]))[0])
        predicted = coefficient_at(vessel, f) * load
        measured = errors[2, j] * 243 ** 2
        assert abs(measured / predicted - 1) < 0.10, (f, measured, predicted, load)
    # and the law takes the worst frequency below f_max: that is the one solved here at 20 Hz (Poiseuille
    # resistance grows with the taper faster than the Voigt wall's |y'| saturates)
    assert t_node_coefficients([vessel], 20.0)[0] == pytest.approx(max(coefficient_at(vessel, f) for f in F),
                                                                   rel=1e-12)


def test_on_the_uniform_vessel_there_is_no_centre_node_term_and_the_propagation_law_bounds_the_error():
    net = network(UNIFORM)
    vessel = net.vessels[0]
    assert t_node_coefficients([vessel], 20.0)[0] == 0.0  # F_L = F_R exactly: nothing to add
    errors = node_errors(net, [27])
    phi = np.array([electrical_lengths([vessel], f)[0] for f in F])
    law = (phi ** 2 / 8 + phi ** 3 / 24) / 27 ** 2
    assert np.all(errors[0] <= law), (errors[0], law)
    # the taper's centre-node error is what the propagation law missed: 70 times the uniform vessel's here
    tapered = node_errors(network(), [27])
    assert np.all(tapered[0] > 10 * errors[0])


def test_the_rule_gives_the_taper_the_cells_its_centre_nodes_need():
    """With the propagation law alone the tapered vessel got 3 cells and its nodes were 2.2e-3 off (measured
    here); with the centre-node term the count meets the tolerance, and the estimate (measured) confirms it
    without refining."""
    net = network()
    vessel = net.vessels[0]
    tolerance = net.discretisation.tolerance
    phi = electrical_lengths([vessel], 20.0)[0]
    propagation_only = int(np.ceil(np.sqrt((phi ** 2 / 8 + phi ** 3 / 24) / (tolerance / LAW_SAFETY))))
    (n,) = cell_counts(net, 20.0)
    assert n > propagation_only
    errors = node_errors(net, [propagation_only, n])
    assert np.max(errors[0]) > tolerance
    assert np.max(errors[1]) <= tolerance
    solution = lineanalog.solve(net, estimate_error=True)
    assert solution.circuit.n_cells == n  # not refined
    estimate = solution.discretisation_error()
    assert max(np.max(estimate.pressure), np.max(estimate.input_impedance)) <= tolerance


def test_pwdb_baseline_meets_its_tolerance_without_refinement():
    """The bundled PWDB network: its a-priori counts are the cells solved (no refinement) and the estimate, a real
    second solve at three times the cells, is within the tolerance at every frequency."""
    net = lineanalog.examples.load("pwdb-baseline")
    counts = cell_counts(net, float(np.max(net.frequencies)))
    solution = lineanalog.solve(net, estimate_error=True)
    assert solution.circuit.n_cells == sum(counts)
    estimate = solution.discretisation_error()
    assert max(np.max(estimate.pressure), np.max(estimate.input_impedance)) <= net.discretisation.tolerance


def test_a_t_cell_count_by_one_vessel_agrees_with_the_counts_of_all():
    """cells_for_tolerance (one vessel, its own B) and cell_counts (all at once) give the same T counts."""
    from lineanalog.circuit.cells import vessel_cells

    net = lineanalog.examples.load("pwdb-baseline")
    f_max = float(np.max(net.frequencies))
    counts = cell_counts(net, f_max)
    names = ["Left Opthalmic Artery", "Left Maxillary Artery", "Ascending Aorta"]
    for name in names:
        i = net.vessel_names.index(name)
        assert vessel_cells(net, net.vessels[i], f_max) == counts[i]
    single = dataclasses.replace(net, vessels=[net.vessels[net.vessel_names.index(names[0])]], check_on_init=False)
    assert vessel_cells(single, single.vessels[0], f_max) == counts[net.vessel_names.index(names[0])]
