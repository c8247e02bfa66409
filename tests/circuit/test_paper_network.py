"""The network against the reference solver on the paper's tubes (Fig. 5, Fig. 6): observed orders of accuracy,
the error at 40 cells per shortest wavelength, no spurious internal reflection where c/A0 is constant, and Evans'
exponential horn above and below its cut-off."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog.analysis.along import AlongVessel
from lineanalog.analysis.validation import cells_per_shortest_wavelength, observed_order
from lineanalog.circuit.analogue import with_cells
from lineanalog.io.netlist import parse_document
from lineanalog.model.boundary import Windkessel
from lineanalog.physics import theory

# (netlist, ω in rad/s): the Fig. 5 tube at ωl/c_r = 20 (the highest of the figure) and the dog aorta at the
# Fig. 6 frequency, ωl/c_r = 14.4
CASES = [("fig5-tube", 200.0), ("dog-aorta-fig6", 200.0)]
REFINEMENTS = (20, 40, 80, 160)  # cells per shortest local wavelength 2π c_min / ω


def compare(name, omega, shape, per_wavelength, termination=None):
    """Network and reference at the network's pressure nodes: errors in complex P (scaled by max |P|), |P|
    (relative, pointwise) and a_p (relative, pointwise)."""
    network = lineanalog.examples.load(name)
    vessel = network.vessels[0]
    if termination is not None:
        network = dataclasses.replace(network, terminations={vessel.distal: termination})
    cells = cells_per_shortest_wavelength(vessel, omega, per_wavelength)
    solution = lineanalog.solve(with_cells(network, cells, shape), f=[omega / (2 * np.pi)])
    net = AlongVessel.from_solution(solution, vessel.name)
    ref = AlongVessel.from_line(theory.solve_line(vessel, omega, s=net.s, termination=network.terminations[
        vessel.distal], amplitude=network.source.amplitude))
    p_net, p_ref = net.pressure[0], ref.pressure[0]
    return {"P": float(np.max(np.abs(p_net - p_ref)) / np.max(np.abs(p_ref))),
            "|P|": float(np.max(np.abs(np.abs(p_net) / np.abs(p_ref) - 1))),
            "a_p": float(np.max(np.abs(net.pressure_phase_velocity[0] / ref.pressure_phase_velocity[0] - 1)))}


@pytest.fixture(scope="module")
def convergence():
    out = {}
    for name, omega in CASES:
        for shape in ("T", "pi", "gamma", "exact"):
            out[name, shape] = [compare(name, omega, shape, n) for n in REFINEMENTS]
    return out


@pytest.mark.parametrize("name", [c[0] for c in CASES])
@pytest.mark.parametrize("shape", ["T", "pi", "exact"])
def test_second_order(convergence, name, shape):
    """T, π (and exact) cells converge to the reference solver at order 2 in P, |P| and a_p, fitted over four
    refinements.  The band ±0.15 allows for the pre-asymptotic curvature at 20 cells per wavelength."""
    errors = convergence[name, shape]
    for key in ("P", "|P|", "a_p"):
        values = [e[key] for e in errors]
        order = observed_order(REFINEMENTS, values)
        assert 1.85 < order < 2.15, f"{name}, {shape} cells, {key}: observed order {order:.3f}, errors {values}"


@pytest.mark.parametrize("name", [c[0] for c in CASES])
def test_gamma_cells_are_first_order(convergence, name):
    """The Γ (L) section of the hardware analogues is first order."""
    values = [e["P"] for e in convergence[name, "gamma"]]
    order = observed_order(REFINEMENTS, values)
    assert 0.85 < order < 1.25, f"{name}, gamma cells: observed order {order:.3f}, errors {values}"


@pytest.mark.parametrize("name", [c[0] for c in CASES])
def test_error_at_40_cells_per_shortest_wavelength(convergence, name):
    """At 40 cells per shortest wavelength exact cells are within 0.1 % in |P|.  T and π ladders carry their
    inherent O((kh)²) errors — image impedance off by (kh)²/8 = 0.31 % and phase speed by (kh)²/24 = 0.10 % at
    kh = 2π/40 — so there they are within 0.6 % in |P| and 0.4 % in a_p, and reach 0.1 % at 100 cells per
    shortest wavelength (tested below).  Observed: T |P| 0.26 / 0.55 %, π 0.33 / 0.29 % (Fig. 5 / Fig. 6)."""
    k = REFINEMENTS.index(40)
    exact = convergence[name, "exact"][k]
    assert exact["|P|"] < 1e-3, exact  # the 0.1 % target; exact cells carry no ladder error, only the sampling's
    for shape in ("T", "pi"):
        e = convergence[name, shape][k]
        assert e["|P|"] < 6e-3 and e["a_p"] < 4e-3, (shape, e)  # the ladders' (kh)²/8 and (kh)²/24 (docstring)
        assert e["|P|"] > 1e-3, (shape, e)  # the ladder error is real: a test that cannot fail is a defect


@pytest.mark.parametrize("name, omega", CASES)
@pytest.mark.parametrize("shape", ["T", "pi"])
def test_one_per_mille_at_100_cells_per_shortest_wavelength(name, omega, shape):
    """0.1 % in |P| and a_p, the issue's target, is reached by T and π cells at 100 cells per shortest
    wavelength (the ladder errors above scaled by (40/100)² = 0.16)."""
    e = compare(name, omega, shape, 100)
    assert e["|P|"] < 1e-3 and e["a_p"] < 1e-3, e  # 0.55 % × 0.16 = 8.8e-4 for the worst (T, Fig. 6), within 1e-3


def test_fig5_a_p_at_40_cells_with_exact_cells():
    """On the Fig. 5 tube exact cells also give a_p within 0.1 % at 40 cells per shortest wavelength.  (On the dog
    aorta the second-order difference of its strongly rippled phase, amplitude ~4 %, is itself ~0.2 % off at that
    spacing, whatever the cells.)"""
    assert compare("fig5-tube", 200.0, "exact", 40)["a_p"] < 1e-3  # the 0.1 % target, as the docstring says


@pytest.mark.parametrize("shape", ["T", "pi"])
def test_second_order_with_a_windkessel(shape):
    """The same order with a reflecting termination (a Windkessel whose R1 is 0.5 Z0 of the aorta's end)."""
    aorta = lineanalog.examples.load("dog-aorta-fig6").vessels[0]
    z0 = float(aorta.characteristic_impedance(aorta.length))
    wk = Windkessel(r1=0.5 * z0, r2=5 * z0, compliance=1e-9)
    values = [compare("dog-aorta-fig6", 200.0, shape, n, termination=wk)["P"] for n in REFINEMENTS]
    order = observed_order(REFINEMENTS, values)
    assert 1.85 < order < 2.15, f"{shape} cells with a Windkessel: observed order {order:.3f}, errors {values}"


# --- no internal reflection where c/A0 is constant ------------------------------------------------------------------
def tapered_network(area, cells, shape="T"):
    """A 0.4 m vessel with c rising linearly 4 → 7 m/s, matched, driven by flow at 15 Hz (about 1.1 wavelengths)."""
    document = {"netlist": {"title": "taper", "units": "SI"}, "blood": {"density": 1050.0},
                "analysis": {"frequencies": [15.0]}, "discretisation": {"shape": shape, "cells": int(cells)},
                "vessel": [{"name": "v", "proximal": "in", "distal": "out", "length": 0.4, "area": area,
                            "wave_speed": {"kind": "linear", "proximal": 4.0, "distal": 7.0}}],
                "termination": [{"node": "out", "kind": "matched"}],
                "source": {"node": "in", "kind": "flow", "amplitude": 1e-6}}
    return parse_document(document, source="<taper>")


def largest_backward_ratio(solution):
    s, _ = solution.pressure_profile("v")
    forward, backward = solution.forward_backward("v", s)
    return float(np.max(np.abs(backward / forward)))


def test_constant_impedance_vessel_reflects_nothing_beyond_discretisation_error():
    """A0 ∝ c (c/A0 constant): the backward wave P− = (P − Z0 Q)/2 along the network vanishes like h² (T cells:
    the ladder's O((kh)²) image-impedance error); with the same c but constant area (c/A0 rising 75 %) it
    converges to the reference solver's physical backward wave, 4 %; exact cells of a constant-c/A0 vessel
    reflect nothing but rounding."""
    counts = np.array([20, 40, 80, 160])
    proportional = {"kind": "linear", "proximal": 0.8e-4, "distal": 1.4e-4}
    ratios = [largest_backward_ratio(lineanalog.solve(tapered_network(proportional, n))) for n in counts]
    order = observed_order(counts, ratios)
    assert 1.85 < order < 2.15, f"constant c/A0: observed order {order:.3f}, |P−/P+| {ratios}"
    assert ratios[-1] < 5e-4  # the T ladder's end mismatch (kh)²/16 = 2.2e-4 at 160 cells, shortest wavelength
    exact_cells = largest_backward_ratio(lineanalog.solve(tapered_network(proportional, 40, "exact")))
    assert exact_cells < 1e-12  # each exact cell is the uniform line of its own Z0, and Z0 is the same in all

    network = tapered_network(1e-4, 160)
    vessel = network.vessels[0]
    s = np.linspace(0.0, vessel.length, 81)
    forward, backward = theory.solve_line(vessel, 2 * np.pi * 15.0, s=s).forward_backward()
    physical = float(np.max(np.abs(backward / forward)))
    assert physical > 0.02
    measured = largest_backward_ratio(lineanalog.solve(network))
    assert abs(measured / physical - 1) < 1e-2  # T cells at 160 per vessel: O(1e-3) off


# --- Evans' exponential horn in the network -------------------------------------------------------------------------
def horn_network(cells, frequencies, shape="T"):
    area_p, m, length = 2e-4, 1.5, 0.5
    area = {"kind": "exponential", "proximal": area_p, "distal": area_p * np.exp(-2 * m * length)}
    document = {"netlist": {"title": "Evans horn", "units": "SI"}, "blood": {"density": 1050.0},
                "analysis": {"frequencies": [float(f) for f in frequencies]},
                "discretisation": {"shape": shape, "cells": int(cells)},
                "vessel": [{"name": "horn", "proximal": "in", "distal": "out", "length": length,
                            "area": area,
                            "wave_speed": 5.0}],
                "termination": [{"node": "out", "kind": "resistance", "resistance": 5e7}],
                "source": {"node": "in", "kind": "flow", "amplitude": 1e-6}}
    return parse_document(document, source="<horn>")


@pytest.mark.parametrize("shape", ["T", "pi", "exact"])
def test_network_converges_to_evans_horn_below_and_above_cutoff(shape):
    """The horn's cut-off is ω_c = m c = 7.5 rad/s (1.19 Hz): the input impedance of the network converges at
    order 2 to Evans' exact one below it (0.5 Hz, evanescent), near it and above it (4 Hz)."""
    horn = theory.ExponentialHorn(area_proximal=2e-4, flare=1.5, wave_speed=5.0, density=1050.0, length=0.5)
    f = np.array([0.5, 1.19, 4.0])
    exact = horn.solve(2 * np.pi * f, termination=5e7).input_impedance
    counts = np.array([10, 20, 40, 80])
    errors = [np.max(np.abs(lineanalog.solve(horn_network(n, f, shape)).input_impedance() / exact - 1))
              for n in counts]
    order = observed_order(counts, errors)
    assert 1.85 < order < 2.15, f"{shape} cells on the horn: observed order {order:.3f}, errors {errors}"
