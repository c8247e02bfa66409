"""Tests of lineanalog.physics.losses: Womersley impedance limits and accuracy, wall models, dispatchers,
broadcasting."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import slope_contamination
from lineanalog.physics import losses
from networks import AREA, MU, RHO, chebyshev, clenshaw_curtis_weights, omega_for_alpha, stokes_reference

EPS = np.finfo(float).eps
# Two evaluations of w (scipy's jve, the compiled ratio) agree within 4e-15 of |w|: the measured 1.5e-15 with room
# for other libms (AGREEMENT in tests/physics/test_bessel_ratio.py).
WOMERSLEY_AGREEMENT = 4e-15


def normalised_womersley(alpha):
    """w(α) = z'/R' from the public function."""
    z = losses.womersley_series_impedance_per_length(AREA, omega_for_alpha(alpha), RHO, MU)
    return z / losses.poiseuille_resistance_per_length(AREA, MU)


def log_slope(x, y):
    return np.polyfit(np.log(x), np.log(y), 1)[0]


def series(alpha, start=0, terms=9):
    """Σ_{k ≥ start} c_k (jα²/4)^k of the derived series of w(α), to 9 terms (the first neglected one is below 1e-22
    relative at α ≤ 0.3); from start = 1 or 2 it is w − 1 or w − 1 − jα²/6 without the cancellation."""
    t = 0.25j * np.asarray(alpha, dtype=float) ** 2
    return sum(float(c) * t**k for k, c in enumerate(losses._womersley_series_coefficients(terms)) if k >= start)


def asymptotic(alpha):
    """w(α)/(jα²/8) to five terms, 1 + 2y + 3y² + 3.75y³ + 3.75y⁴ with y = 1/(α √j) (= (1 − j)/(√2 α)): from
    1/(1 − F10), F10 = (2/x) I1(x)/I0(x) at x = α √j and I1/I0 ~ 1 − 1/(2x) − 1/(8x²) − 1/(8x³).  The next term
    is about 2.1 y⁵ (fitted to the Bessel ratio: 2.04 at α = 30 to 2.10 at 200), so 10/α⁵ bounds what is left
    at α ≥ 100."""
    y = (1 - 1j) / (np.sqrt(2.0) * np.asarray(alpha, dtype=float))
    return 1 + 2 * y + 3 * y**2 + 3.75 * y**3 + 3.75 * y**4


def stokes_rounding(alpha, n=96) -> float:
    """Rounding bound on stokes_reference(α, n): the collocation system A u = b is solved by LU with partial
    pivoting, backward stable componentwise within (n+1) ε |A| |u| (growth factors are small on it), and w depends
    on Q = qᵀu, whose componentwise condition is (|c|ᵀ |A| |u| + |c|ᵀ |b| + |q|ᵀ |u|)/|Q| with c = A⁻ᵀ q.  (The
    normwise (n+1) ε κ(A) is 3e-4: the functional is far better conditioned than the matrix, 9e3 at n = 96.)"""
    x, d = chebyshev(n)
    s = 0.5 * (1.0 + x)
    ds = 2.0 * d
    operator = 4.0 * (s[:, None] * (ds @ ds) + ds) - 1j * alpha**2 * np.eye(n + 1)
    operator[0] = 0.0
    operator[0, 0] = 1.0
    rhs = -np.ones(n + 1, dtype=complex)
    rhs[0] = 0.0
    u = np.linalg.solve(operator, rhs)
    q = 0.5 * clenshaw_curtis_weights(n)
    c = np.linalg.solve(operator.T, q)
    condition = (np.abs(c) @ (np.abs(operator) @ np.abs(u)) + np.abs(c) @ np.abs(rhs) + np.abs(q) @ np.abs(u))
    return float((n + 1) * EPS * condition / abs(q @ u))


def test_stokes_reference_is_converged_and_poiseuille_at_rest():
    # The reference must itself be far more accurate than the 1e-6 it is used to check: the collocation converges
    # spectrally (u is entire), so 96 and 160 points differ by their rounding alone (observed 2e-13 to 9e-13,
    # bound 1.1e-9 at α = 0.1, the (n+1) ε times the componentwise condition of each; 1e-10 had been stated)
    for alpha in (0.1, 5.0, 30.0):
        bound = stokes_rounding(alpha, 96) + stokes_rounding(alpha, 160)
        assert bound < 1e-8  # the computed bound (1.1e-9 at α = 0.1, above) far below the 1e-6 it is used to check
        assert abs(stokes_reference(alpha, 96) / stokes_reference(alpha, 160) - 1) <= bound
    # At α = 0 the collocation solves the Poiseuille problem: w = 1 up to the rounding of the n = 96 solve
    assert abs(stokes_reference(0.0) - 1) <= stokes_rounding(0.0)  # observed 1.4e-13, bound 2.0e-10


@pytest.mark.parametrize("alpha", np.geomspace(0.1, 30.0, 13))
def test_womersley_matches_direct_stokes_solution(alpha):
    # 1e-6 is the specified bound; what the comparison can resolve is the reference's rounding (stokes_rounding,
    # 3e-12 to 2e-10; its truncation at 96 points is below that, previous test) and w's own few roundings
    # (observed 3.7e-13 at most)
    bound = stokes_rounding(alpha) + WOMERSLEY_AGREEMENT
    assert bound < 1e-6
    w = normalised_womersley(alpha)
    assert abs(w / stokes_reference(alpha) - 1) <= bound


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
    # z'/R' - 1 = jα²/6 (1 − jα²/192 − α⁴/5760 + …): the deviation from Poiseuille falls with slope 2, its
    # magnitude (α²/6)(1 + δ) with δ ≈ −1.6e-4 α⁴ (the series' next terms, computed), and w − 1 is its imaginary
    # part within a few roundings relative to itself (the series adds the real c_0 = 1 to the real part only), 8ε:
    # a window of 5e-9 about 2 (the specified ±0.1 is far wider)
    leading = alpha**2 / 6
    contamination = np.abs(np.abs(series(alpha, 1)) / leading - 1) + 8 * EPS
    window = slope_contamination(alpha, contamination)
    assert abs(log_slope(alpha, np.abs(w - 1)) - 2) <= window
    # (w − 1)/(jα²/6) is the series' 1 − jα²/192 − … (5e-5 from 1 at α = 0.1, which rtol = 2e-3 had allowed 40
    # times over), except Re w − 1: Re w ≈ 1 carries three roundings (the series, R' w, its division by R'), 3ε
    # absolute against |w − 1| = α²/6
    ratio = (w - 1) / (1j * leading)
    assert np.all(np.abs(ratio - series(alpha, 1) / (1j * leading)) <= 3 * EPS / leading + 8 * EPS)


def test_womersley_low_frequency_limit_is_second_order_contact():
    alpha = np.geomspace(0.03, 0.3, 7)
    omega = omega_for_alpha(alpha)
    z = losses.womersley_series_impedance_per_length(AREA, omega, RHO, MU)
    resistance = losses.poiseuille_resistance_per_length(AREA, MU)
    real_error = z.real / resistance - 1                              # → 0: real part → R'
    inertance_error = (z.imag / omega) / (4.0 / 3.0 * RHO / AREA) - 1  # → 0: Im z'/ω → (4/3) ρ/A0
    # Both vanish like α⁴ (not α²), because the series of z'/R' alternates real and imaginary terms in α²:
    # Re w − 1 = (α⁴/1152)(1 − 1.2e-3 α⁴ + …) and Im w/(α²/6) − 1 = −(α⁴/5760)(1 − 1.4e-3 α⁴ + …) (the derived
    # series, computed), each value after its subtraction within 4ε and 8ε absolutely (the roundings of z, R',
    # ω and (4/3) ρ/A0): windows of 1e-5 and 4e-5 about 4 (were ±0.1)
    real_leading, inertance_leading = alpha**4 / 1152, -alpha**4 / 5760
    real_exact = series(alpha, 1).real
    inertance_exact = series(alpha, 1).imag / (alpha**2 / 6) - 1
    real_bound = np.abs(real_exact / real_leading - 1) + 4 * EPS / real_leading
    inertance_bound = np.abs(inertance_exact / inertance_leading - 1) + 8 * EPS / np.abs(inertance_leading)
    assert abs(log_slope(alpha, np.abs(real_error)) - 4) <= slope_contamination(alpha, real_bound)
    assert abs(log_slope(alpha, np.abs(inertance_error)) - 4) <= slope_contamination(alpha, inertance_bound)
    # Coefficients of the derived series w = 1 + jα²/6 + α⁴/1152 - jα⁶/34560: within those next terms and the
    # rounding (1e-5 relative at α = 0.3, 1.3e-6 at α = 0.03; the 1e-2 stated had been the O(α⁴) without its
    # coefficients, 1.2e-3 and 1.4e-3)
    assert np.all(np.abs(real_error / real_leading - 1) <= real_bound)
    assert np.all(np.abs(inertance_error / inertance_leading - 1) <= inertance_bound)
    # z − limit = R'(w − 1 − jα²/6) = R' (α⁴/1152)(1 − jα²/30 − …), over |z| = R' |w|: its relative contamination
    # from the series, and the subtraction's rounding 4ε |z|
    limit = losses.womersley_low_frequency_limit(AREA, omega, RHO, MU)
    exact = np.abs(series(alpha, 2)) / np.abs(series(alpha))
    bound = np.abs(exact / real_leading - 1) + 4 * EPS / real_leading
    assert abs(log_slope(alpha, np.abs(z - limit) / np.abs(z)) - 4) <= slope_contamination(alpha, bound)


def test_series_coefficients_are_the_derived_ones():
    from fractions import Fraction

    c = losses._womersley_series_coefficients(4)
    assert c == [1, Fraction(2, 3), Fraction(-1, 72), Fraction(1, 540)]


def test_series_and_bessel_forms_agree_in_their_overlap():
    # Both are accurate to rounding for 0.2 <= α <= 1.5: the series' truncation is (0.56/6.59)^16 < 1e-16 at
    # α = 1.5, its Horner sum a few ε, jve's ratio within WOMERSLEY_AGREEMENT (no cancellation in J0/J2 at small
    # α either): 1e-12 is the specified bound, 4.9e-15 the derived one (observed 6.7e-16).
    alpha = np.linspace(0.2, 1.5, 53)
    series_ratio = losses._womersley_series_ratio(alpha)
    bessel = losses._womersley_bessel_ratio(alpha)
    assert np.max(np.abs(series_ratio / bessel - 1)) <= WOMERSLEY_AGREEMENT + 4 * EPS


def test_without_numba_w_below_128_is_the_fitted_factor_plus_its_subtracted_term(monkeypatch):
    """The numpy path (no compiled ratio) forms w for 1 < α < 128 as φ's fitted series plus jα²/8, and jve only
    above.  Against 40-digit values within 4.4 ε of |w|: φ within 2.9 ε of |φ| (its rounding bound,
    tests/physics/test_bessel_ratio.py), and |φ| ≤ |w| because Im φ > 0 (checked); α² and the sum rounded once each
    (½ ε and ε); plus the reference's own rounding to float64 (½ ε a part, ≤ 0.71 ε of |w|).  And within
    WOMERSLEY_AGREEMENT of jve, which the compiled ratio is held to as well."""
    mp = pytest.importorskip("mpmath")
    from scipy.special import jve

    monkeypatch.setenv("LINEANALOG_NO_NUMBA", "1")
    rng = np.random.default_rng(5)
    alpha = np.concatenate([rng.uniform(1.0, 128.0, 200), [np.nextafter(1.0, 2.0), 2.0, 8.0, 32.0, 127.9999]])
    w = losses._womersley_ratio(alpha)
    factor = losses._womersley_chebyshev_factor(alpha)
    np.testing.assert_array_equal(w, factor + 0.125j * alpha**2)
    assert np.all(factor.imag > 0)

    def exact(a):
        with mp.workdps(40):
            z = mp.mpf(a) * mp.expjpi(mp.mpf(3) / 4)
            return complex((z * z / 8) * mp.besselj(0, z) / mp.besselj(2, z))

    reference = np.array([exact(a) for a in alpha])
    assert np.max(np.abs(w - reference) / np.abs(reference)) <= (4.4 + 0.71) * EPS
    lam = alpha * losses._J_THREE_HALVES
    assert np.max(np.abs(w / (-0.125j * alpha**2 * jve(0, lam) / jve(2, lam)) - 1)) < WOMERSLEY_AGREEMENT
    above = np.array([128.0, 500.0, 1e5])  # jve's range: the same expression, so the same bits
    np.testing.assert_array_equal(losses._womersley_ratio(above), losses._womersley_bessel_ratio(above))


def test_womersley_is_smooth_across_the_series_switch():
    switch = losses._SERIES_ALPHA_MAX
    # the two forms at the switch: within the bound of the previous test (observed 8e-17)
    assert abs(losses._womersley_series_ratio(switch) / losses._womersley_bessel_ratio(switch) - 1) <= (
        WOMERSLEY_AGREEMENT + 4 * EPS)
    # Third differences on a grid straddling the switch: a jump δ between branches would show up as δ in one of
    # them.  The smooth part is h³ w'''(ξ) in the real and the imaginary part (each its own ξ in the stencil), so
    # within h³ (max Re² + max Im²)^½ of w''' (2.09e-11, from the derived series); rounding WOMERSLEY_AGREEMENT/2
    # of |w| per value from exact, (1 + 3 + 3 + 1) times that in a third difference.
    h = 1e-3
    alpha = switch + h * np.arange(-6, 7) + h / 2
    w = normalised_womersley(alpha)
    fine = np.linspace(alpha[0], alpha[-1], 1001)
    coefficients = losses._womersley_series_coefficients(16)

    def derivative(order):  # d^order/dα^order Σ c_k (j/4)^k α^2k on the grid's span
        return sum(float(c) * 0.25j**k * np.prod(2 * k - np.arange(order)) * fine ** (2 * k - order)
                   for k, c in enumerate(coefficients) if 2 * k >= order)

    third = np.hypot(np.max(np.abs(derivative(3).real)), np.max(np.abs(derivative(3).imag)))

    rounding = 4 * WOMERSLEY_AGREEMENT * np.max(np.abs(w))
    d2 = w[2:] - 2 * w[1:-1] + w[:-2]
    assert np.max(np.abs(np.diff(d2))) <= h**3 * third + rounding  # observed 2.087e-11
    # and the second differences h² w''(ξ) vary over the 12h of the grid by at most 12 h³ of that, relative to
    # h² min |w''| (7.5e-4; observed 3.1e-4; 1e-3 had been stated)
    spread = (12 * h**3 * third + rounding) / (h**2 * np.min(np.abs(derivative(2))))
    assert np.allclose(d2, d2.mean(), rtol=spread, atol=0)


# --- high-frequency limit ------------------------------------------------------------------------------------------

def test_womersley_tends_to_boundary_layer_limit_like_inverse_alpha_squared():
    alpha = np.geomspace(1e2, 1e4, 9)
    omega = omega_for_alpha(alpha)
    z = losses.womersley_series_impedance_per_length(AREA, omega, RHO, MU)
    limit = losses.womersley_high_frequency_limit(AREA, omega, RHO, MU)
    relative = np.abs(z - limit) / np.abs(z)
    # z/(jωρ/A0) = 1 + 2y + 3y² + 3.75y³ + 3.75y⁴ + O(y⁵), y = (1 − j)/(√2 α) (asymptotic(), derived there): the
    # two-term limit misses (3/α²)(1 + δ), δ from those series (5.3e-3 at α = 100; the O(y⁵) remainder adds
    # 10/α⁵ over 3/α²), and z carries WOMERSLEY_AGREEMENT of itself, α²/3 times that relative to z − limit
    series_z = asymptotic(alpha)
    leading = 3 / alpha**2
    bound = (np.abs(np.abs(series_z - 1 - 2 * (1 - 1j) / (np.sqrt(2) * alpha)) / np.abs(series_z) / leading - 1)
             + 10 / alpha**5 / leading + WOMERSLEY_AGREEMENT / leading)
    assert abs(log_slope(alpha, relative) + 2) <= slope_contamination(alpha, bound)  # 9.6e-4 within 1.0e-3
    inviscid = 1j * omega * RHO / AREA
    boundary_layer = (1 - 1j) * np.sqrt(2) / alpha
    second = (z / inviscid - 1 - boundary_layer) * alpha**2
    # The derived O(1/α²) coefficient -3j; the remainder 3.75 (y³ + y⁴) α² ≤ (3.75/α)(1 + 1/α), the O(y⁵) term
    # 10/α³, and z's relative rounding times α² (4e-7 at α = 1e4)
    assert np.all(np.abs(second + 3j) <= 3.75 / alpha * (1 + 1 / alpha) + 10 / alpha**3
                  + WOMERSLEY_AGREEMENT * alpha**2)
    # Without the boundary-layer term the error falls only like 1/α: the term is correct in sign and size.
    # |z − jωρ/A0|/|z| = (2/α)(1 + δ), δ from the same series
    inviscid_error = np.abs(z - inviscid) / np.abs(z)
    leading = 2 / alpha
    bound = (np.abs(np.abs(series_z - 1) / np.abs(series_z) / leading - 1) + 10 / alpha**5 / leading
             + WOMERSLEY_AGREEMENT / leading)
    assert abs(log_slope(alpha, inviscid_error) + 1) <= slope_contamination(alpha, bound)  # 6.4e-4 within 6.9e-4
    assert np.all(z.real > 0)


@pytest.mark.parametrize("alpha", [1e3, 1e4, 1e5])
def test_large_alpha_is_finite_and_matches_asymptote(alpha):
    w = normalised_womersley(alpha)
    assert np.isfinite(w)
    asymptote = losses._womersley_asymptotic_ratio(alpha, order=2)
    # The remainder of the three-term asymptote is 3.75 (y³ + y⁴)/(1 + 2y + 3y²) relative (asymptotic()): at most
    # (3.75/α³)(1 + 2/α), and the O(y⁵) term 10/α⁵; w (Hankel's expansion or jve) and the asymptote agree with
    # their exact values within WOMERSLEY_AGREEMENT (observed 3.7e-9, 3.7e-12, 3.4e-15 against 3.76e-9, 3.75e-12,
    # 7.8e-15; 5/α³ + 1e-14 had been allowed)
    assert abs(w / asymptote - 1) <= 3.75 / alpha**3 * (1 + 2 / alpha) + 10 / alpha**5 + WOMERSLEY_AGREEMENT


def test_womersley_is_continuous_at_the_asymptotic_switch_and_beyond():
    switch = losses._ASYMPTOTIC_ALPHA_MIN
    # At α = 1e6 the Bessel ratio and the asymptote differ by 3.75e-18 in theory; rounding dominates: within
    # WOMERSLEY_AGREEMENT (observed 1.1e-17; 1e-14 had been stated)
    bessel = losses._womersley_bessel_ratio(switch)
    assert abs(losses._womersley_asymptotic_ratio(switch) / bessel - 1) <= 3.75 / switch**3 + WOMERSLEY_AGREEMENT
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
    # Oscillation only adds dissipation, and exactly so in floating point: z' = R' w with the same R' as
    # Poiseuille's; below α = 1 the series' Re w is 1 plus a positive sum (t = jα²/4 is imaginary, so the sign of
    # each real part is exact), ≥ 1 after rounding; above, Re w − 1 ≥ 8.7e-4 (its value at α = 1, increasing),
    # far above w's rounding (WOMERSLEY_AGREEMENT |w|/Re w, 3e-9 at α = 1e6, where Re w is 1.8e5); and rounding
    # R' Re w is monotone.  (2e6 random cases in review: none below.)
    z = losses.womersley_series_impedance_per_length(area, omega, RHO, viscosity)
    assert np.isfinite(z)
    assert z.real >= losses.poiseuille_resistance_per_length(area, viscosity)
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
    # |y_V - y_E| / |y_E| = ωτ / |1 + jωτ| exactly, x = ωτ.  y_V = s x + j s, s = ωC'/(1 + x²): its real part, the
    # difference's, within 5 roundings; the imaginary difference s − ωC' = −ωC' x²/(1 + x²) within 2ε ωC', which
    # moves |y_V − y_E| ≈ ωC' x by 2ε x relative along it and (2ε/x)²/2 across; the expected value 3 roundings.
    # At x = 1e-8 the last is 4.4ε: 10ε + 2(ε/x)² in all (observed 1ε; rtol = 1e-6 had been stated).
    x = omega * tau
    expected = x / np.abs(1 + 1j * x)
    assert np.all(np.abs(relative / expected - 1) <= 10 * EPS + 2 * (EPS / x) ** 2)


def test_standard_linear_solid_limits():
    compliance, omega = 2e-9, np.geomspace(0.1, 1e3, 7)
    voigt = losses.voigt_shunt_admittance_per_length(compliance, omega, 0.03)
    sls = losses.standard_linear_solid_shunt_admittance_per_length(compliance, omega, 0.0, 0.03)
    assert np.array_equal(sls, voigt)
    sls = losses.standard_linear_solid_shunt_admittance_per_length(compliance, omega, 0.03, 0.03)
    # jωC'(1 + jωτ)/(1 + jωτ): the complex division of equal numbers within 2 roundings, the product 2 more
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
    # φ's own evaluation and w's each within WOMERSLEY_AGREEMENT/2 of exact relative to |w|; the subtraction
    # and the division by R' 4 roundings of |w|
    np.testing.assert_allclose(phi, (z - 1j * omega * RHO / area) / resistance, rtol=0,
                               atol=(WOMERSLEY_AGREEMENT + 4 * EPS) * np.max(np.abs(z / resistance)))
    assert np.all(phi[0] == 1.0)
    np.testing.assert_array_equal(phi[-1], np.conj(losses.womersley_viscous_factor(area, 5.0, RHO, MU)))
