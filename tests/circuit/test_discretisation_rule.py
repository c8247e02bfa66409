"""The default discretisation rule (``tolerance = 1e-3``) against the continuous theory, and the Richardson estimate
of the error that ``solve(..., estimate_error=True)`` reports, against the true error.

The reference is the continuous line itself: :func:`lineanalog.physics.theory.solve_line` (eqs. 1 and 12
integrated at rtol 1e-12, so its own error is four orders below the tolerance tested) for single vessels, the
closed form Z0 (Z_L + j Z0 tan kl) / (Z0 + j Z_L tan kl) for uniform tubes, and for the tapered bifurcation the same
network cut into exact cells fine enough that their O(h²) error is below 1e-6 (measured by its own halving).
Errors are relative: |Z_in − Z_ref| / |Z_ref| per frequency, and for pressure the largest |P − P_ref| over the
circuit's nodes relative to the largest |P_ref| at that frequency.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog.circuit.analogue import with_cells
from lineanalog.physics import theory

TOLERANCE = 1e-3


def solved(network, f, **options):
    return lineanalog.solve(network, f=f, estimate_error=True, **options)


def line_reference(network, f):
    """solve_line on the network's single vessel, driven like the network (flow source), its termination."""
    vessel = network.vessels[0]
    termination = network.terminations.get(vessel.distal)
    return vessel, lambda s: theory.solve_line(vessel, 2 * np.pi * f, s=s, termination=termination,
                                               amplitude=network.source.amplitude)


def errors_against_line(network, f):
    solution = solved(network, f)
    vessel, reference = line_reference(network, f)
    s, p = solution.pressure_profile(vessel.name)
    line = reference(s)
    zin = np.abs(solution.input_impedance() / line.input_impedance - 1)
    pressure = np.max(np.abs(p - line.pressure), axis=1) / np.max(np.abs(line.pressure), axis=1)
    return solution, zin, pressure


@pytest.mark.parametrize("name", ["fig5-tube", "dog-aorta-fig6"])
def test_the_paper_tubes_meet_the_default_tolerance(name):
    network = lineanalog.examples.load(name)
    assert network.discretisation.rule == "tolerance" and network.discretisation.tolerance == TOLERANCE
    _, zin, pressure = errors_against_line(network, network.frequencies[network.frequencies > 0])
    assert np.max(zin) <= TOLERANCE and np.max(pressure) <= TOLERANCE, (np.max(zin), np.max(pressure))


@pytest.mark.parametrize("name", ["uniform-matched", "uniform-open", "uniform-closed"])
@pytest.mark.parametrize("shape", ["T", "pi"])
def test_uniform_tubes_meet_the_default_tolerance_from_half_a_hertz_to_ten(name, shape):
    """Open and closed ends resonate at 6.25 Hz multiples (l = 20 cm, c = 5 m/s); 0.5–10 Hz in 37 steps passes
    within 0.07 Hz of the first, where Z_in's sensitivity to the phase, 2/|sin 2kl|, is about 15: the a-priori law
    alone misses there and the estimate's refinement must catch it."""
    network = lineanalog.examples.load(name)
    network = dataclasses.replace(network, discretisation=dataclasses.replace(network.discretisation, shape=shape))
    f = np.linspace(0.5, 10.0, 37)
    _, zin, pressure = errors_against_line(network, f)
    assert np.max(zin) <= TOLERANCE and np.max(pressure) <= TOLERANCE, (np.max(zin), np.max(pressure))


def test_the_estimate_is_within_a_factor_of_three_of_the_true_error():
    """On the paper's tubes and the uniform tubes, wherever the true error is above rounding (1e-9: the solves are
    backward stable, 1e-13 on these cell counts)."""
    ratios = []
    cases = [(lineanalog.examples.load(name), None) for name in ("fig5-tube", "dog-aorta-fig6", "uniform-matched",
                                                                   "uniform-open", "uniform-closed")]
    for network, _ in cases:
        f = network.frequencies[network.frequencies > 0] if network.title.startswith("The paper") else \
            np.linspace(0.5, 10.0, 37)
        solution, zin, pressure = errors_against_line(network, f)
        estimate = solution.discretisation_error()
        for true, estimated in ((zin, estimate.input_impedance), (pressure, estimate.pressure)):
            keep = true > 1e-9
            ratios.append(estimated[keep] / true[keep])
    ratios = np.concatenate(ratios)
    assert ratios.size > 100
    assert np.all((ratios > 1 / 3) & (ratios < 3)), (ratios.min(), ratios.max())


@pytest.mark.parametrize("wavelengths", [0.5, 2, 5, 50])
def test_long_uniform_tubes_keep_the_tolerance_as_they_grow(wavelengths):
    """A lossless uniform tube into R = 3 Z0 at f = 10 Hz, ½ to 50 wavelengths long: at 20 cells per wavelength
    the error had grown from 3.6 % to 660 %; the tolerance rule gives long tubes more cells per wavelength."""
    c, area, density, f = 5.0, 1e-4, 1050.0, 10.0
    length = wavelengths * c / f
    z0 = density * c / area
    network = lineanalog.parse_netlist(f"""
[netlist]
units = "SI"
[blood]
density = {density}
[analysis]
frequencies = [{f}]
[[vessel]]
name = "tube"
proximal = "in"
distal = "out"
length = {length}
area = {area}
wave_speed = {c}
[[termination]]
node = "out"
kind = "resistance"
resistance = {3 * z0}
[source]
node = "in"
kind = "flow"
amplitude = 1e-6
""")
    solution = solved(network, [f])
    exact = theory.uniform_line_input_impedance(z0, 2 * np.pi * f * length / c, 3 * z0)
    error = abs(solution.input_impedance()[0] / exact - 1)
    assert error <= TOLERANCE, (error, solution.circuit.n_cells)
    estimated = solution.discretisation_error().input_impedance[0]
    assert 1 / 3 < estimated / error < 3


def test_a_tapered_bifurcation_meets_the_default_tolerance():
    """The bundled bifurcation (Windkessel ends) with its daughters tapered 20 %: the reference is the same network in
    exact cells, 4096 per vessel, whose own error (from 2048) is below 1e-7."""
    base = lineanalog.examples.load("bifurcation")
    vessels = []
    for vessel in base.vessels:
        if vessel.proximal != base.source.node:
            radius0 = float(np.sqrt(vessel.area(0.0) / np.pi))
            area = lineanalog.model.profiles.Linear(proximal=np.pi * radius0 ** 2,
                                                    distal=np.pi * (0.8 * radius0) ** 2, length=vessel.length)
            vessel = dataclasses.replace(vessel, area=area)
        vessels.append(vessel)
    network = dataclasses.replace(base, vessels=vessels)
    f = np.linspace(0.5, 20.0, 40)
    solution = solved(network, f)

    def exact(cells):
        return lineanalog.solve(with_cells(network, cells, "exact"), f=f)

    reference, half = exact(4096), exact(2048)
    # exact cells on a taper are second order in h, so the step from 2048 to 4096 cells is 3 times the error left
    # at 4096: below 1e-7 it bounds the reference's own error by 3.3e-8, far under the tolerance tested
    assert np.max(np.abs(half.input_impedance() / reference.input_impedance() - 1)) < 1e-7
    zin = np.abs(solution.input_impedance() / reference.input_impedance() - 1)
    assert np.max(zin) <= TOLERANCE
    pressure = np.zeros(f.size)
    largest = np.zeros(f.size)
    for vessel in network.vessels:
        s, p = solution.pressure_profile(vessel.name)
        p_ref = reference.pressure(vessel.name, s)
        pressure = np.maximum(pressure, np.max(np.abs(p - p_ref), axis=1))
        largest = np.maximum(largest, np.max(np.abs(p_ref), axis=1))
    assert np.max(pressure / largest) <= TOLERANCE
    ratio = solution.discretisation_error().input_impedance / zin
    assert np.all((ratio > 1 / 3) & (ratio < 3)), (ratio.min(), ratio.max())


def test_a_fixed_cell_count_is_never_changed():
    network = lineanalog.examples.load("uniform-open")
    fixed = dataclasses.replace(network, discretisation=dataclasses.replace(network.discretisation, cells=4))
    solution = solved(fixed, [6.0])  # near resonance, far from 1e-3 at 4 cells: estimated, not refined
    assert solution.circuit.n_cells == 4
    assert solution.discretisation_error().input_impedance[0] > 1e-2


def test_an_estimate_needs_every_node():
    network = lineanalog.examples.load("bifurcation")
    with pytest.raises(ValueError, match="outputs='all'"):
        lineanalog.solve(network, f=[1.0], outputs="input", estimate_error=True)
    with pytest.raises(lineanalog.LineanalogError, match="estimate_error=True"):
        lineanalog.solve(network, f=[1.0]).discretisation_error()


def test_at_a_zero_or_pole_of_the_input_impedance_there_is_no_refinement_but_a_warning():
    """A lossless open tube at its half-wave frequency (12.5 Hz here) has Z_in = 0 on the continuous line and at
    its quarter-wave frequency (6.25 Hz) a pole, so the relative estimate there is unbounded whatever the cells
    (an unbounded refinement had asked for 23 GB through ``lineanalog run uniform-open``).  Those frequencies are
    recognised as resonances (|Z_in| within 1e-2 of 0 or of ∞ on the scale of Z0, the error on that scale within
    the tolerance): no cells are added for them, a warning names them, and on the natural scale the error against
    the continuous line, jZ0 tan(kl) (its admittance −j cot(kl)/Z0 at the pole), is within the tolerance."""
    from lineanalog.circuit.cells import build_circuit
    from lineanalog.frequency.error_estimate import DiscretisationWarning

    network = lineanalog.examples.load("uniform-open")
    base = build_circuit(network, 12.5).n_cells
    with pytest.warns(DiscretisationWarning, match=r"6.25 Hz \(a pole.*12.5 Hz \(a zero"):
        solution = solved(network, [6.25, 12.5])
    assert solution.circuit.n_cells == base
    vessel = network.vessels[0]
    z0 = float(vessel.characteristic_impedance(0.0))
    kl = solution.omega * vessel.length / float(vessel.wave_speed(0.0))
    z = solution.input_impedance()
    assert abs(1 / z[0] - (-1j / np.tan(kl[0])) / z0) * z0 <= 1e-3  # the pole, on the admittance scale
    assert abs(z[1] - 1j * z0 * np.tan(kl[1])) / z0 <= 1e-3           # the zero, on the impedance scale
    assert solution.discretisation_error().at_resonance(1e-3).all()


def test_a_refinement_too_large_for_its_estimate_is_not_made_and_the_warning_says_so(monkeypatch):
    """The uniform open tube at 19 Hz, off its resonances, asks for a refinement (uniform-open: 184 cells refined
    to 329 by `lineanalog run`); with REFINEMENT_BYTES below that refinement's estimate it is not made, and the
    warning says why, not "after refinement" (which it had said, though no refinement was made)."""
    from lineanalog.circuit.cells import build_circuit
    from lineanalog.frequency import error_estimate

    network = lineanalog.examples.load("uniform-open")
    base = build_circuit(network, 19.0).n_cells
    assert solved(network, [19.0]).circuit.n_cells > base  # (refined where the bytes allow)
    monkeypatch.setattr(error_estimate, "REFINEMENT_BYTES", 1024)
    with pytest.warns(error_estimate.DiscretisationWarning, match="was not tried") as caught:
        solution = solved(network, [19.0])
    assert solution.circuit.n_cells == base
    assert not any("after refinement" in str(w.message) for w in caught)
