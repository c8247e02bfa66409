"""Zero-frequency limits of the characteristic impedance and the reflection coefficients of lossy vessels, and the
cut-off check of a circuit passed in (regressions from a review: each failed on the code before its fix).

The networks are two short SI tubes built from a TOML-shaped dict, solved with exact cells (3-4 cells, < 1 s).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog.io.netlist import parse_document

RHO, MU = 1050.0, 0.004          # kg/m³, Pa·s
A_A, C_A, L_A = 1e-4, 5.0, 0.2    # vessel "a": area m², wave speed m/s, length m
A_B, C_B, L_B = 0.5e-4, 6.0, 0.15
G_LEAK = 1e-9                     # wall leakage conductance per length, m²/(Pa·s)


def _network(viscous, wall="elastic", wall_extra=None, frequencies=(0.0, 1.0)):
    """in --a--> j --b--> out, a resistance at "out", a unit flow at "in"."""
    doc = {
        "netlist": {"units": "SI"}, "blood": {"density": RHO, "viscosity": MU},
        "losses": {"viscous": viscous, "wall": wall, **(wall_extra or {})},
        "analysis": {"frequencies": list(frequencies)},
        "discretisation": {"shape": "exact", "cells": 4},
        "vessel": [{"name": "a", "proximal": "in", "distal": "j", "length": L_A, "area": A_A, "wave_speed": C_A},
                   {"name": "b", "proximal": "j", "distal": "out", "length": L_B, "area": A_B, "wave_speed": C_B}],
        "termination": [{"node": "out", "kind": "resistance", "resistance": 2e8}],
        "source": {"node": "in", "kind": "flow", "amplitude": 1e-6},
    }
    return parse_document(doc, "<review>")


def _solve(network):
    # The bugs below also emit numpy RuntimeWarnings (inf·0, 0/0); silence them so that the failure shows the value.
    with np.errstate(invalid="ignore", divide="ignore"):
        return lineanalog.solve(network, shape="exact")


def _leaky_poiseuille():
    return _network("poiseuille", "conductance", {"conductance_per_length": G_LEAK}, frequencies=(0.0, 1e-6, 1.0))


def test_characteristic_impedance_at_dc_with_leaky_wall_is_sqrt_r_over_g():
    """Solution.characteristic_impedance at ω = 0 ignores the wall's y'(0).

    For a Poiseuille vessel with a leakage-conductance wall z'(0) = R' and y'(0) = G', so Z0(0) = sqrt(R'/G')
    (finite; Circuit.end_characteristic_admittance gets this right).  The code sets Z0(0) = inf whenever z'(0) != 0
    (solution.py, ``z0[dc] = np.where(z[dc] == 0, ..., np.inf)``).  Expected sqrt(R'/G') ≈ 2.005e8 Pa·s/m³ at the
    distal end of vessel b.
    """
    solution = _solve(_leaky_poiseuille())
    r_per_length = 8.0 * np.pi * MU / A_B**2
    expected = np.sqrt(r_per_length / G_LEAK)
    z0 = solution.characteristic_impedance("b", L_B)
    # Closed form in floats: rounding only.
    assert z0[0] == pytest.approx(expected, rel=1e-12)
    # and the circuit's own dc admittance agrees with it (the two must describe the same line)
    y0 = solution.circuit.end_characteristic_admittance(1, "distal", solution.omega)
    assert z0[0] == pytest.approx(1.0 / y0[0], rel=1e-12)


def test_characteristic_impedance_at_dc_inviscid_leaky_wall_is_zero():
    """Inviscid vessel with a leaky wall: z'(0) = 0, y'(0) = G' > 0, so Z0 → sqrt(jωρ/A / G') → 0 as ω → 0.

    The code returns the lossless ρc/A0 whenever z'(0) == 0, without looking at y'(0).  The circuit's
    end_characteristic_admittance returns inf there (i.e. Z0 = 0), so the two disagree.
    """
    solution = _solve(_network("none", "conductance", {"conductance_per_length": G_LEAK}))
    z0 = solution.characteristic_impedance("b", L_B)
    assert z0[0] == 0


def test_measured_reflection_at_dc_leaky_poiseuille_matches_theory():
    """With a finite Z0(0) = sqrt(R'/G') P± are well defined at 0 Hz, and the measured Γ at the terminal must equal
    eq. 6 (which the theory function evaluates correctly, Γ ≈ −1.32e-3).  The measured value is NaN (and a
    RuntimeWarning under ``-W error``) because Z0(0) was set to inf (finding above) and inf·Q/inf·Q = NaN.
    """
    solution = _solve(_leaky_poiseuille())
    with np.errstate(invalid="ignore", divide="ignore"):
        measured = solution.in_network_reflection_coefficient("out")
    theory = solution.theory_reflection_coefficient("out")
    # Both are exact for exact cells on a uniform line: rounding only.
    assert np.isfinite(measured[0])
    assert measured[0] == pytest.approx(theory[0], abs=1e-10)


def test_measured_reflection_at_dc_viscous_vessel_is_the_limit():
    """Poiseuille vessel, elastic wall: Z0 → ∞ as ω → 0, so Γ = (P − Z0 Q)/(P + Z0 Q) → −1 whenever Q != 0.

    theory_reflection_coefficient returns this limit (−1, from Y0 = 0); reflection_coefficient returns NaN (with an
    "invalid value" RuntimeWarning) because forward_backward multiplies Q by Z0 = inf.  Computing Γ in admittance
    form, (Y0 P − Q)/(Y0 P + Q), gives −1 at Y0 = 0 with no special case.
    """
    solution = _solve(_network("poiseuille", frequencies=(0.0, 1e-9)))
    with np.errstate(invalid="ignore", divide="ignore"):
        measured = solution.in_network_reflection_coefficient("out")
    assert solution.theory_reflection_coefficient("out")[0] == -1
    # The limit: Γ ≈ −1 + 2 Y0 R_load with Y0 ∝ sqrt(ω), 1.3e-4 at 1e-9 Hz; at 0 Hz it is −1 exactly.
    assert measured[1] == pytest.approx(-1.0, abs=1e-3)
    assert measured[0] == pytest.approx(-1.0, abs=1e-12)


def test_theory_reflection_at_dc_junction_of_viscous_vessels_is_the_limit():
    """At a junction of Poiseuille vessels both Y_in and Y_out vanish at ω = 0 and eq. 6 becomes 0/0 → NaN (with a
    RuntimeWarning).  The limit is finite: Y0 ≈ sqrt(jω C'/R') for small ω, so
    Γ(0) = (k_a − k_b)/(k_a + k_b) with k = sqrt(C'/R') = sqrt((A/ρc²)/(8πμ/A²)) ≈ 0.5448 here, the value the
    function returns at 1e-9 Hz.
    """
    solution = _solve(_network("poiseuille", frequencies=(0.0, 1e-9)))

    def k(area, c):
        return np.sqrt((area / (RHO * c * c)) / (8.0 * np.pi * MU / area**2))

    expected = (k(A_A, C_A) - k(A_B, C_B)) / (k(A_A, C_A) + k(A_B, C_B))
    with np.errstate(invalid="ignore", divide="ignore"):
        gamma = solution.theory_reflection_coefficient("j")
    # At 1e-9 Hz the O(ω L'/R') correction is ~1e-9: the closed-form limit holds to 1e-8.
    assert gamma[1] == pytest.approx(expected, abs=1e-8)
    assert gamma[0] == pytest.approx(expected, abs=1e-12)


def test_reflection_at_dc_inviscid_leaky_wall_is_plus_one():
    """Inviscid vessel, leaky wall: Z0(0) = 0 (Y0 = ∞), so a resistance load reflects with Γ = (R − 0)/(R + 0) = +1.

    theory_reflection_coefficient gives (∞ − Y)/(∞ + Y) = NaN; reflection_coefficient uses the wrong Z0(0) = ρc/A0
    and reports Γ ≈ 0.227 (the lossless value), although at 1e-4 Hz it is already ≈ 0.974 and rising to 1.
    """
    network = _network("none", "conductance", {"conductance_per_length": G_LEAK}, frequencies=(0.0, 1e-4))
    solution = _solve(network)
    with np.errstate(invalid="ignore", divide="ignore"):
        measured = solution.in_network_reflection_coefficient("out")
        theory = solution.theory_reflection_coefficient("out")
    # Closed-form limit; rounding only.
    assert theory[0] == pytest.approx(1.0, abs=1e-12)
    assert measured[0] == pytest.approx(1.0, abs=1e-12)


def test_solve_with_a_supplied_circuit_checks_the_cutoff():
    """``lineanalog.solve(network, f, circuit=c)`` never checks ``f`` against the supplied circuit's cut-off.

    build_circuit warns (CutoffWarning) only for the f_max it was built for; solve calls it only when it builds the
    circuit itself.  Here a 1-cell T ladder (cut-off 7.96 Hz) is solved at 100 Hz without a warning, and the matched
    tube's |Z_in| comes out 12.5 Z0 instead of Z0.  (periodic_steady_state passes a transient's circuit the same
    way.)  Expected: a CutoffWarning, as build_circuit(network, 100) with these cells would give.
    """
    from lineanalog.circuit.cells import CutoffWarning, build_circuit

    network = lineanalog.examples.load("uniform-matched")
    network = dataclasses.replace(network, discretisation=dataclasses.replace(network.discretisation, cells=1))
    circuit = build_circuit(network, 1.0)
    assert circuit.cutoff_frequency().min() < 10.0  # so 100 Hz is far beyond it
    with pytest.warns(CutoffWarning):
        lineanalog.solve(network, f=[100.0], circuit=circuit)


def test_a_waived_cutoff_is_not_checked_again_and_a_warning_comes_once():
    """build_circuit(..., warn_cutoff=False) waives the check up to its f_max (the analogue command's deliberately
    coarse cells had warned twice in its report after the check above was added); beyond it the solve warns, once
    per circuit and frequency."""
    import warnings

    from lineanalog.circuit.cells import CutoffWarning, build_circuit
    from networks import ladder

    network = ladder("matched", 2)
    waived = build_circuit(network, 100.0, warn_cutoff=False)
    assert 100.0 > 0.5 * waived.cutoff_frequency().min()  # 2 cells: 100 Hz is beyond what they resolve
    with warnings.catch_warnings():
        warnings.simplefilter("error", CutoffWarning)
        lineanalog.solve(network, f=[100.0], circuit=waived)
    with pytest.warns(CutoffWarning):
        lineanalog.solve(network, f=[400.0], circuit=waived)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CutoffWarning)
        lineanalog.solve(network, f=[400.0], circuit=waived)


def test_a_stricter_cutoff_check_is_made_even_after_a_lenient_one():
    """The check remembers f_max / fraction, so a later check with a smaller fraction at the same frequency is
    not skipped (found in review: only f_max had been remembered)."""
    import warnings

    from lineanalog.circuit.cells import CutoffWarning, build_circuit

    circuit = build_circuit(lineanalog.examples.load("uniform-matched"), 1.0)
    f = 0.3 * circuit.cutoff_frequency().min()
    with warnings.catch_warnings():
        warnings.simplefilter("error", CutoffWarning)
        circuit.check_cutoff(f)  # 0.3 of the cut-off: within the default half
    with pytest.warns(CutoffWarning):
        circuit.check_cutoff(f, fraction=0.2)
