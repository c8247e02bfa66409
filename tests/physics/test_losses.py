"""Tests of lineanalog.physics.losses: Womersley impedance limits and accuracy, wall models, dispatchers,
broadcasting."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lineanalog.physics import losses
from networks import AREA, MU, RHO, omega_for_alpha, stokes_reference

EPS = np.finfo(float).eps


def normalised_womersley(alpha):
    """w(α) = z'/R' from the public function."""
    z = losses.womersley_series_impedance_per_length(AREA, omega_for_alpha(alpha), RHO, MU)
    return z / losses.poiseuille_resistance_per_length(AREA, MU)


def log_slope(x, y):
    return np.polyfit(np.log(x), np.log(y), 1)[0]


def test_stokes_reference_is_converged_and_poiseuille_at_rest():
    # The reference must itself be far more accurate than the 1e-6 it is used to check.
    for alpha in (0.1, 5.0, 30.0):
        assert abs(stokes_reference(alpha, 96) / stokes_reference(alpha, 160) - 1) < 1e-10
    # At α = 0 the collocation solves the Poiseuille problem: w = 1 up to the conditioning of the n = 96 system.
    assert abs(stokes_reference(0.0) - 1) < 1e-10


@pytest.mark.parametrize("alpha", np.geomspace(0.1, 30.0, 13))
def test_womersley_matches_direct_stokes_solution(alpha):
    # 1e-6 is the specified bound; the reference is converged to ~1e-10, so this leaves a wide margin.
    w = normalised_womersley(alpha)
    assert abs(w / stokes_reference(alpha) - 1) < 1e-6


# --- low-frequency limit -------------------------------------------------------------------------------------------

def test_womersley_at_zero_frequency_is_exactly_poiseuille():
    resistance = losses.poiseuille_resistance_per_length(AREA, MU)
    z = losses.womersley_series_impedance_per_length(AREA, 0.0, RHO, MU)
    assert z == resistance and z.imag == 0.0
    z = losses.womersley_series_impedance_per_length(AREA, np.zeros(3), RHO, MU)
    assert np.all(z == resistance)


def test_womersley_tends_to_poiseuille_like_alpha_squared():
    alpha = np.geomspace(1e-3, 1e-1, 9)
    w = normalised_womersley(alpha)
    # z'/R' - 1 = jα²/6 + O(α⁴): the deviation from Poiseuille falls with slope 2.  The O(α²) relative correction of
    # the leading term is below 2e-3 here, so the fitted slope is 2 to far better than the specified ±0.1.
    slope = log_slope(alpha, np.abs(w - 1))
    assert abs(slope - 2) < 0.1
    assert np.allclose((w - 1) / (1j * alpha**2 / 6), 1, rtol=2e-3)


def test_womersley_low_frequency_limit_is_second_order_contact():
    alpha = np.geomspace(0.03, 0.3, 7)
    omega = omega_for_alpha(alpha)
    z = losses.womersley_series_impedance_per_length(AREA, omega, RHO, MU)
    resistance = losses.poiseuille_resistance_per_length(AREA, MU)
    real_error = z.real / resistance - 1                              # → 0: real part → R'
    inertance_error = (z.imag / omega) / (4.0 / 3.0 * RHO / AREA) - 1  # → 0: Im z'/ω → (4/3) ρ/A0
    # Both vanish like α⁴ (not α²), because the series of z'/R' alternates real and imaginary terms in α².
    assert abs(log_slope(alpha, np.abs(real_error)) - 4) < 0.1
    assert abs(log_slope(alpha, np.abs(inertance_error)) - 4) < 0.1
    # Coefficients of the derived series w = 1 + jα²/6 + α⁴/1152 - jα⁶/34560; the next terms change them by
    # O(α⁴) < 1e-2 at α = 0.3, so 1e-2 relative is the honest tolerance.
    assert np.allclose(real_error / alpha**4, 1 / 1152, rtol=1e-2)
    assert np.allclose(inertance_error / alpha**4, -1 / 5760, rtol=1e-2)
    limit = losses.womersley_low_frequency_limit(AREA, omega, RHO, MU)
    assert abs(log_slope(alpha, np.abs(z - limit) / np.abs(z)) - 4) < 0.1


def test_series_coefficients_are_the_derived_ones():
    from fractions import Fraction

    c = losses._womersley_series_coefficients(4)
    assert c == [1, Fraction(2, 3), Fraction(-1, 72), Fraction(1, 540)]


def test_series_and_bessel_forms_agree_in_their_overlap():
    # Both are accurate to ~1e-15 for 0.2 <= α <= 1.5 (series truncation (0.56/6.59)^16 < 1e-16 at α = 1.5);
    # 1e-12 is the specified bound.
    alpha = np.linspace(0.2, 1.5, 53)
    series = losses._womersley_series_ratio(alpha)
    bessel = losses._womersley_bessel_ratio(alpha)
    assert np.max(np.abs(series / bessel - 1)) < 1e-12


def test_womersley_is_smooth_across_the_series_switch():
    switch = losses._SERIES_ALPHA_MAX
    assert abs(losses._womersley_series_ratio(switch) / losses._womersley_bessel_ratio(switch) - 1) < 1e-14
    # Second differences on a grid straddling the switch: a jump δ between branches would show up as δ in one of
    # them.  Smooth variation between neighbouring second differences is h³|w'''| ≈ 2e-11, rounding ~1e-15.
    h = 1e-3
    alpha = switch + h * np.arange(-6, 7) + h / 2
    w = normalised_womersley(alpha)
    d2 = w[2:] - 2 * w[1:-1] + w[:-2]
    assert np.max(np.abs(np.diff(d2))) < 1e-10
    assert np.allclose(d2, d2.mean(), rtol=1e-3, atol=0)


# --- high-frequency limit ------------------------------------------------------------------------------------------

def test_womersley_tends_to_boundary_layer_limit_like_inverse_alpha_squared():
    alpha = np.geomspace(1e2, 1e4, 9)
    omega = omega_for_alpha(alpha)
    z = losses.womersley_series_impedance_per_length(AREA, omega, RHO, MU)
    limit = losses.womersley_high_frequency_limit(AREA, omega, RHO, MU)
    relative = np.abs(z - limit) / np.abs(z)
    # The leading neglected term is -3j/α² (next 3.75/α³): slope -2 within 0.05 over this range.
    assert abs(log_slope(alpha, relative) + 2) < 0.1
    inviscid = 1j * omega * RHO / AREA
    boundary_layer = (1 - 1j) * np.sqrt(2) / alpha
    second = (z / inviscid - 1 - boundary_layer) * alpha**2
    # The derived O(1/α²) coefficient -3j; the O(1/α³) remainder is 3.75/α, i.e. <= 4e-2 absolute at α = 100.
    assert np.allclose(second, -3j, atol=4 / alpha)
    # Without the boundary-layer term the error falls only like 1/α: the term is correct in sign and size.
    inviscid_error = np.abs(z - inviscid) / np.abs(z)
    assert abs(log_slope(alpha, inviscid_error) + 1) < 0.05
    assert np.all(z.real > 0)


@pytest.mark.parametrize("alpha", [1e3, 1e4, 1e5])
def test_large_alpha_is_finite_and_matches_asymptote(alpha):
    w = normalised_womersley(alpha)
    assert np.isfinite(w)
    asymptote = losses._womersley_asymptotic_ratio(alpha, order=2)
    # The remainder of the three-term asymptote is 3.75/α³ relative; allow 5/α³ plus rounding.
    assert abs(w / asymptote - 1) < 5 / alpha**3 + 1e-14


def test_womersley_is_continuous_at_the_asymptotic_switch_and_beyond():
    switch = losses._ASYMPTOTIC_ALPHA_MIN
    # At α = 1e6 the Bessel ratio and the asymptote differ by 3.75e-18 in theory; rounding dominates.
    bessel = losses._womersley_bessel_ratio(switch)
    assert abs(losses._womersley_asymptotic_ratio(switch) / bessel - 1) < 1e-14
    w = normalised_womersley(np.geomspace(1e6, 1e12, 7))
    assert np.all(np.isfinite(w)) and np.all(w.real > 0)


# --- symmetry, passivity, broadcasting -----------------------------------------------------------------------------

def test_negative_frequencies_give_the_conjugate():
    omega = np.array([3.0, 30.0, 3e3])
    for model in losses.VISCOUS_MODELS:
        z = losses.series_impedance_per_length(model, AREA, omega, RHO, MU)
        assert np.array_equal(losses.series_impedance_per_length(model, AREA, -omega, RHO, MU), np.conj(z))
    y = losses.constant_phase_shunt_admittance_per_length(1e-9, omega, 0.1)
    assert np.array_equal(losses.constant_phase_shunt_admittance_per_length(1e-9, -omega, 0.1), np.conj(y))


@settings(max_examples=200, deadline=None)
@given(st.floats(1e-8, 1e-2), st.floats(0.0, 1e7), st.floats(1e-4, 1.0))
def test_womersley_resistance_is_at_least_poiseuille(area, omega, viscosity):
    # Oscillation only adds dissipation; 1e-14 allows for rounding of the series and Bessel evaluations.
    z = losses.womersley_series_impedance_per_length(area, omega, RHO, viscosity)
    assert np.isfinite(z)
    assert z.real >= losses.poiseuille_resistance_per_length(area, viscosity) * (1 - 1e-14)
    assert z.imag >= 0


@settings(max_examples=300, deadline=None)
@given(st.floats(1e-12, 1e-6), st.floats(0.0, 1e5), st.floats(0.0, 1.0), st.floats(0.0, 1.0),
       st.floats(0.0, np.pi / 2))
def test_wall_models_are_passive(compliance, omega, tau_a, tau_b, phase):
    tau_r, tau_c = sorted((tau_a, tau_b))
    admittances = [
        losses.elastic_shunt_admittance_per_length(compliance, omega),
        losses.voigt_shunt_admittance_per_length(compliance, omega, tau_c),
        losses.constant_phase_shunt_admittance_per_length(compliance, omega, phase),
        losses.standard_linear_solid_shunt_admittance_per_length(compliance, omega, tau_r, tau_c),
        losses.shunt_admittance_per_length("conductance", compliance, omega,
                                           conductance_per_length=tau_a * compliance),
    ]
    # Exactly >= 0: every real part is a product/quotient of non-negative numbers, so no rounding tolerance.
    assert all(y.real >= 0 and y.imag >= 0 for y in admittances)


def test_wall_admittances_vanish_exactly_at_zero_frequency():
    for y in (losses.elastic_shunt_admittance_per_length(1e-9, 0.0),
              losses.voigt_shunt_admittance_per_length(1e-9, 0.0, 0.05),
              losses.constant_phase_shunt_admittance_per_length(1e-9, 0.0, 0.2),
              losses.standard_linear_solid_shunt_admittance_per_length(1e-9, 0.0, 0.01, 0.05)):
        assert y == 0
    assert losses.shunt_admittance_per_length("conductance", 1e-9, 0.0, conductance_per_length=2e-8) == 2e-8


def test_voigt_tends_to_elastic_as_tau_goes_to_zero():
    compliance, omega = 2e-9, np.array([1.0, 10.0, 100.0])
    elastic = losses.elastic_shunt_admittance_per_length(compliance, omega)
    assert np.array_equal(losses.voigt_shunt_admittance_per_length(compliance, omega, 0.0), elastic)
    tau = np.geomspace(1e-8, 1e-4, 5)[:, None]
    voigt = losses.voigt_shunt_admittance_per_length(compliance, omega, tau)
    relative = np.abs(voigt - elastic) / np.abs(elastic)
    # |y_V - y_E| / |y_E| = ωτ / |1 + jωτ| exactly; rtol covers rounding of the subtraction at ωτ = 1e-8.
    assert np.allclose(relative, omega * tau / np.abs(1 + 1j * omega * tau), rtol=1e-6)


def test_standard_linear_solid_limits():
    compliance, omega = 2e-9, np.geomspace(0.1, 1e3, 7)
    voigt = losses.voigt_shunt_admittance_per_length(compliance, omega, 0.03)
    sls = losses.standard_linear_solid_shunt_admittance_per_length(compliance, omega, 0.0, 0.03)
    assert np.array_equal(sls, voigt)
    sls = losses.standard_linear_solid_shunt_admittance_per_length(compliance, omega, 0.03, 0.03)
    assert np.allclose(sls, losses.elastic_shunt_admittance_per_length(compliance, omega), rtol=4 * EPS)
    with pytest.raises(ValueError):
        losses.standard_linear_solid_shunt_admittance_per_length(compliance, omega, 0.05, 0.03)


def test_constant_phase_has_exact_phase():
    phase = np.linspace(0.0, np.pi / 2, 11)
    omega = np.geomspace(0.01, 1e4, 9)[:, None]
    y = losses.constant_phase_shunt_admittance_per_length(3e-9, omega, phase)
    # The value is |ω|C' times a unit phasor, so arg y is π/2 - φ to a few ulp of π/2 (cos, sin and atan2 rounding).
    assert np.max(np.abs(np.angle(y) - (np.pi / 2 - phase))) <= 4 * np.spacing(np.pi / 2)
    assert np.allclose(np.abs(y), omega * 3e-9, rtol=4 * EPS)


def test_westerhof_conductance_matches_phase_at_design_frequency():
    compliance, omega_d, phase = 2e-9, 2 * np.pi * 2.0, np.array([0.0, 0.05, 0.2, 0.5])
    g = losses.westerhof_leakage_conductance_per_length(compliance, omega_d, phase)
    y = losses.shunt_admittance_per_length("conductance", compliance, omega_d, conductance_per_length=g)
    # arg(G' + jω_dC') = atan2(ω_dC', G'): correct to a few ulp of π/2.
    assert np.max(np.abs(np.angle(y) - (np.pi / 2 - phase))) <= 4 * np.spacing(np.pi / 2)
    # A Voigt wall with loss angle atan(ω_d τ) at ω_d gives G' = ω_d² τ C'.
    tau = 0.01
    g = losses.westerhof_leakage_conductance_per_length(compliance, omega_d, np.arctan(omega_d * tau))
    assert np.isclose(g, omega_d**2 * tau * compliance, rtol=4 * EPS)


def test_broadcasting_is_frequency_first():
    omega = np.linspace(0.0, 200.0, 7)
    area = np.array([1e-5, 1e-4, 5e-4])
    compliance = np.array([1e-10, 1e-9, 5e-9])
    for model in losses.VISCOUS_MODELS:
        z = losses.series_impedance_per_length(model, area, omega[:, None], RHO, MU)
        assert z.shape == (7, 3)
        looped = [[losses.series_impedance_per_length(model, a, w, RHO, MU) for a in area] for w in omega]
        assert np.array_equal(z, np.array(looped))
    params = {"elastic": {}, "voigt": {"relaxation_time": 0.01}, "constant-phase": {"phase_angle": 0.1},
              "conductance": {"conductance_per_length": 1e-8},
              "standard-linear-solid": {"relaxation_time": 0.01, "retardation_time": 0.02}}
    assert set(params) == set(losses.WALL_MODELS)
    for model, extra in params.items():
        y = losses.shunt_admittance_per_length(model, compliance, omega[:, None], **extra)
        assert y.shape == (7, 3)
    assert losses.womersley_number(area, omega[:, None], RHO, MU).shape == (7, 3)


def test_dispatchers_match_the_named_functions():
    omega = np.array([0.0, 5.0, 50.0])
    assert np.array_equal(losses.series_impedance_per_length("none", AREA, omega, RHO, MU), 1j * omega * RHO / AREA)
    assert np.array_equal(losses.series_impedance_per_length("poiseuille", AREA, omega, RHO, MU),
                          losses.poiseuille_resistance_per_length(AREA, MU) + 1j * omega * RHO / AREA)
    assert np.array_equal(losses.series_impedance_per_length("womersley", AREA, omega, RHO, MU),
                          losses.womersley_series_impedance_per_length(AREA, omega, RHO, MU))
    assert np.array_equal(losses.shunt_admittance_per_length("voigt", 1e-9, omega, relaxation_time=0.02),
                          losses.voigt_shunt_admittance_per_length(1e-9, omega, 0.02))


def test_unknown_models_and_bad_parameters_raise_value_error():
    with pytest.raises(ValueError, match="none, poiseuille, womersley"):
        losses.series_impedance_per_length("bessel", AREA, 1.0, RHO, MU)
    with pytest.raises(ValueError, match="elastic, voigt, constant-phase, conductance"):
        losses.shunt_admittance_per_length("kelvin", 1e-9, 1.0)
    with pytest.raises(ValueError, match="voigt"):
        losses.shunt_admittance_per_length("voigt", 1e-9, 1.0)   # relaxation_time missing
    with pytest.raises(ValueError):
        losses.womersley_series_impedance_per_length(-1e-4, 1.0, RHO, MU)
    with pytest.raises(ValueError):
        losses.voigt_shunt_admittance_per_length(1e-9, 1.0, -0.1)


def test_viscous_factor_is_the_viscous_part_of_womersley_over_poiseuille():
    """φ = w(α) − jα²/8 must be (z' − jωρ/A0)/R' of the Womersley impedance: 1 at ω = 0, conjugate for ω < 0,
    from α = 0 through the switch to the boundary-layer expansion.  Both subtract jα²/8 from w, so they agree
    to rounding relative to |w| (measured 8e-16), not to |φ| (a cancellation of about 1/α at large α)."""
    area = np.pi * np.geomspace(1e-5, 3e-2, 60) ** 2
    omega = np.r_[0.0, np.geomspace(1e-3, 1e11, 90), -5.0][:, None]
    resistance = losses.poiseuille_resistance_per_length(area, MU)
    z = losses.womersley_series_impedance_per_length(area, omega, RHO, MU)
    phi = losses.womersley_viscous_factor(area, omega, RHO, MU)
    assert np.max(losses.womersley_number(area, omega, RHO, MU)) > 1e6  # every branch of w is visited
    np.testing.assert_allclose(phi, (z - 1j * omega * RHO / area) / resistance, rtol=0,
                               atol=4e-15 * np.max(np.abs(z / resistance)))
    assert np.all(phi[0] == 1.0)
    np.testing.assert_array_equal(phi[-1], np.conj(losses.womersley_viscous_factor(area, 5.0, RHO, MU)))
