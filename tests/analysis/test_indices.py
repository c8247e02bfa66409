"""Haemodynamic indices (lineanalog.analysis.indices) on waveforms and networks with known answers, and on the Pulse
Wave Database baseline subject against the database's own numbers."""

from __future__ import annotations

import csv
import dataclasses
import math

import numpy as np
import pytest

import lineanalog
from conftest import REFERENCE_DATA, REPOSITORY
from lineanalog.analysis import indices as ix
from lineanalog.io.waveforms import bundled_inflow, read_inflow
from lineanalog.model import units
from lineanalog.time.periodic import periodic_steady_state
from lineanalog.time.transient import Periodic
from networks import discretisation_table, netlist, source_table, termination_table, tree, uniform_tube, vessel_table

EPS = np.finfo(float).eps

# A smooth beat of six harmonics (Pa), period 0.8 s, and its bounds Σ|c_k| ω_k^n used by the error bounds below.
PERIOD = 0.8
COEFFICIENTS = np.array([1.0e4, 3000 * np.exp(0.3j), 1500 * np.exp(-1.1j), 700 * np.exp(2.0j), 300 * np.exp(-0.4j),
                         100 * np.exp(1.5j)])
OMEGA = 2 * np.pi * np.arange(COEFFICIENTS.size) / PERIOD


def moment(n, c=COEFFICIENTS):
    """Σ |c_k| ω_k^n: a bound on |P^(n)| everywhere."""
    return float(np.sum(np.abs(c) * OMEGA[:c.size] ** n))


def shifted(c, tau, period=PERIOD):
    """The coefficients of P(t − τ)."""
    return c * np.exp(-2j * np.pi * np.arange(c.size) * tau / period)


def values(c, t, order=0, period=PERIOD):
    jw = 2j * np.pi * np.arange(c.size) / period
    return np.real(np.exp(np.multiply.outer(np.asarray(t, float), jw)) @ (c * jw**order))


# --- pressure indices -------------------------------------------------------------------------------------------------
def test_a_pure_sinusoid_has_its_known_indices():
    p0, a, phase = 1.2e4, 2.5e3, 0.7
    series = Periodic(PERIOD, (p0, a * np.exp(1j * phase)))
    got = ix.pressure_indices_of_series(series)
    # Rounding: a two-term series evaluated at the refined extremum, a few ulps of |P0| + A each; the extremum's
    # location error (Brent's xtol 4 ε T) changes the value only at second order, A ω² (4 ε T)² / 2, far below.
    bound = 8 * EPS * (p0 + a)
    assert abs(got.systolic - (p0 + a)) <= bound
    assert abs(got.diastolic - (p0 - a)) <= bound
    assert got.mean == p0                                 # the constant term itself
    assert abs(got.pulse - 2 * a) <= 2 * bound


def test_sampled_indices_of_a_sinusoid():
    """64 uniform samples (plus the closing one): the trapezoidal mean is exact for harmonics below 64, and with the
    peak and trough on samples the extremes are the samples."""
    p0, a, n = 1.2e4, 2.5e3, 64
    t = PERIOD * np.arange(n + 1) / n
    p = p0 + a * np.cos(2 * np.pi * t / PERIOD - 2 * np.pi * 5 / n)  # peak at sample 5, trough at sample 37
    got = ix.pressure_indices(t, p)
    # Each sample carries a few ulps of |P0| + A (the cosine of a rounded argument); the sum of n of them n ε more.
    bound = 4 * n * EPS * (p0 + a)
    assert abs(got.systolic - (p0 + a)) <= bound and abs(got.diastolic - (p0 - a)) <= bound
    assert abs(got.mean - p0) <= bound


def test_amplification_is_distal_over_proximal_pulse_pressure():
    proximal = ix.PressureIndices(systolic=16000.0, diastolic=10000.0, mean=12000.0)
    distal = ix.PressureIndices(systolic=19000.0, diastolic=9500.0, mean=11800.0)
    assert ix.pulse_pressure_amplification(proximal, distal) == 9500.0 / 6000.0


# --- feet -------------------------------------------------------------------------------------------------------------
def test_foot_of_a_shifted_fourier_series_is_shifted_by_the_delay():
    tau = 0.137
    a, b = ix.foot_of_series(Periodic(PERIOD, tuple(COEFFICIENTS))), \
        ix.foot_of_series(Periodic(PERIOD, tuple(shifted(COEFFICIENTS, tau))))
    # The series' own values are exact, so only rounding separates the two feet.  Each evaluation of P (P') errs by
    # (4 + 2πK) ε Σ|c_k| (ω_k): a few ulps per term, and the phase ω_k t rounded (≤ 2πK ε).  The foot
    # t_ms − (P_ms − P_min)/P'_ms then errs by (2 δP + (P_ms − P_min) δP'/P'_ms)/P'_ms; the extrema's locations enter
    # only at second order.  Each foot is wrapped into [0, T) (ε T), and the delay is a difference of two feet.
    k = COEFFICIENTS.size
    d0, d1 = (4 + 2 * np.pi * k) * EPS * moment(0), (4 + 2 * np.pi * k) * EPS * moment(1)
    per_foot = (2 * d0 + (a.value_at_max_slope - a.minimum) * d1 / a.max_slope) / a.max_slope + EPS * PERIOD
    assert abs(ix.foot_to_foot_delay(a, b) - tau) <= 2 * per_foot
    assert abs(b.max_slope - a.max_slope) <= 2 * d1 and abs(b.minimum - a.minimum) <= 2 * d0


def test_spline_foot_of_samples_is_within_its_interpolation_error():
    """The periodic cubic spline through 160 samples of the six-harmonic beat and of a copy shifted by τ: each foot
    within the bound that the spline's error gives, of the exact foot of the series."""
    n, tau = 160, 0.137
    h = PERIOD / n
    t = h * np.arange(n + 1)
    m3, m4 = moment(3), moment(4)
    for c in (COEFFICIENTS, shifted(COEFFICIENTS, tau)):
        exact = ix.foot_of_series(Periodic(PERIOD, tuple(c)))
        p = values(c, t)
        p[-1] = p[0]
        got = ix.foot(t, p)
        # Hall & Meyer (1976) for the cubic spline interpolant at step h (the complete spline's bounds; the periodic
        # spline's end conditions are exact by periodicity): value, slope and curvature within δ0 = 5/384 h⁴ M4,
        # δ1 = 1/24 h³ M4, δ2 = 3/8 h² M4.  Its maximum slope is then within δ1 of P'_ms, at a place Δ ≤ δ2/|P'''_ms|
        # from t_ms; the tangent foot, expanded about t_ms (P'' = 0 there), moves by at most
        # 2 δ0/P' + (P_ms − P_min) δ1/P'² + Δ δ1/P' + Δ³ M3/(6 P'); doubled for the higher orders neglected.
        d0, d1, d2 = 5 / 384 * h**4 * m4, h**3 * m4 / 24, 3 / 8 * h**2 * m4
        p3 = abs(float(values(c, exact.time_of_max_slope, 3)))
        delta = d2 / p3
        slope = exact.max_slope
        bound = 2 * (2 * d0 / slope + (exact.value_at_max_slope - exact.minimum) * d1 / slope**2
                     + delta * d1 / slope + delta**3 * m3 / (6 * slope))
        assert abs(got.time - exact.time) <= bound, (got.time - exact.time, bound)
        assert bound < 1e-3 * PERIOD  # the bound itself is a sharp statement, not a tautology


def ramp_beat(corner, t, p0=1.0e4, slope=2.0e5, rise=0.0763, fall_slope=-3.0e4):
    """A piecewise-linear beat of period 1 s: flat at p0, a ramp of ``slope`` from ``corner`` for ``rise`` s, a
    slower fall back to p0, flat again; the corner may be anywhere in the period (the beat wraps)."""
    u = (np.asarray(t) - corner) % 1.0
    top = p0 + slope * rise
    return np.where(u < rise, p0 + slope * u, np.maximum(p0, top + fall_slope * (u - rise)))


@pytest.mark.parametrize("corner", [0.0237, 0.004, 0.995, 0.5013])
def test_intersecting_tangents_on_a_piecewise_linear_foot_give_the_corner(corner):
    """Linear interpolation of the samples: the steepest segment lies on the ramp and the lowest samples on the flat,
    so the tangent and the horizontal are the ramp and the flat themselves and meet at the corner, between samples,
    also where the minimum lies at the end of the period before an upstroke at its start (0.004) and where the
    upstroke crosses the end of the period (0.995)."""
    t = np.arange(101) / 100.0
    p = ramp_beat(corner, t)
    p[-1] = p[0]
    got = ix.foot(t, p, method="linear")
    # t_j − (p_j − p0)/S with p_j one rounding from p0 + S (t_j − corner): a few ulps of T and of p_max / S.
    assert abs((got.time - corner + 0.5) % 1.0 - 0.5) <= 8 * EPS * (1.0 + 2.6e4 / 2.0e5)
    assert got.minimum == 1.0e4 and got.max_slope == pytest.approx(2.0e5, rel=1e-12)  # 1e-12: a slope of samples
    # one rounding each in ~3e4 / 1e-2: ~1e-12


def test_the_window_takes_the_minimum_before_the_upstroke():
    """A beat whose lowest point is a dip after systole: by default the horizontal runs through it (the lowest point
    of the beat); with a window it runs through the end-diastolic minimum before the upstroke, across the period's
    start."""
    t = np.arange(101) / 100.0
    p = ramp_beat(0.0237, t)
    p -= 1000.0 * np.clip(1 - np.abs(t - 0.8) / 0.05, 0, None)   # a gentle dip to 9000 at 0.8 s (slope 2e4)
    p[-1] = p[0]
    default = ix.foot(t, p, method="linear")
    windowed = ix.foot(t, p, method="linear", window=0.1)
    assert default.minimum == pytest.approx(9000.0, abs=1e-11) and default.time_of_minimum == 0.8  # one rounding
    assert windowed.minimum == 1.0e4 and windowed.time_of_minimum in (0.0, 0.02) + tuple(np.arange(92, 100) / 100)
    assert abs(windowed.time - 0.0237) <= 8 * EPS * (1.0 + 2.6e4 / 2.0e5)   # as in the corner test
    assert default.time < windowed.time      # the lower horizontal meets the ramp earlier, (1e4 − 9e3)/S before


def test_foot_refuses_what_it_cannot_read():
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match="repeat the first"):
        ix.foot(t, t)
    with pytest.raises(ValueError, match="does not rise"):
        ix.foot(t, np.ones(11))
    with pytest.raises(ValueError, match="method"):
        ix.foot(t, np.sin(2 * np.pi * t) ** 2, method="cubic")


def test_foot_to_foot_delay_wraps_to_the_same_beat():
    a = ix.Foot(0.95, 0, 0, 1, 0, 0, 1.0)
    b = ix.Foot(0.05, 0, 0, 1, 0, 0, 1.0)
    assert ix.foot_to_foot_delay(a, b) == pytest.approx(0.1, abs=4 * EPS)       # across the period's end
    assert ix.foot_to_foot_delay(b, a) == pytest.approx(-0.1, abs=4 * EPS)      # a distal foot first: negative


# --- characteristic impedance -----------------------------------------------------------------------------------------
def upstroke_beat(n=1000):
    """A flow pulse over 1 s: zero, a half sine of 300 ml/s from 0.05 to 0.35 s, zero (m³/s); with the times."""
    t = np.arange(n + 1) / n
    q = np.where((t > 0.05) & (t < 0.35), 300e-6 * np.sin(np.pi * (t - 0.05) / 0.3), 0.0)
    return t, q


def test_time_domain_zc_of_a_pure_characteristic_load():
    t, q = upstroke_beat()
    zc = 5.0e6                                             # Pa s/m³
    p = zc * q + 1.1e4                                     # a slow part constant over the upstroke
    window = ix.early_systolic_window(q[:-1])
    assert t[window[0]] == 0.05 and q[window[-1]] >= 0.95 * q.max() > q[window[-2]]
    assert ix.characteristic_impedance_time(t, p, q) == pytest.approx(zc, rel=regression_rounding(p, window))


def regression_rounding(p, window):
    """The rounding of a least-squares slope through n points on a line: its three sums of n terms err by n ε each,
    and P − P̄ loses max|P| / (P's spread over the window) of its digits to the cancellation of the offset: at most
    4 n ε (2 + max|P| / spread) relative."""
    pw = np.asarray(p)[window]
    return 4 * window.size * EPS * (2 + np.max(np.abs(pw)) / np.ptp(pw))


def test_time_domain_zc_bias_of_a_slow_pressure_is_bounded():
    t, q = upstroke_beat()
    zc = 5.0e6
    slow = 1.1e4 + 2.0e3 * np.sin(2 * np.pi * t + 1.0)     # a slow wave running through the upstroke
    got = ix.characteristic_impedance_time(t, zc * q + slow, q)
    w = ix.early_systolic_window(q[:-1])
    # The regression slope is Zc + cov(S, Q)/var(Q) over the window; by Cauchy–Schwarz |cov(S, Q)| ≤ σ_S σ_Q.
    bound = np.std(slow[w]) / np.std(q[w])
    assert 0 < abs(got - zc) <= bound


def test_frequency_domain_zc_is_the_mean_modulus_over_the_band():
    f = np.arange(0, 16) * 1.25
    z = (1 + 0.5j) * (f + 1.0)
    inside = (f >= 2) & (f <= 12)
    assert ix.characteristic_impedance_frequency(f, z) == np.mean(np.abs(z[inside]))
    with pytest.raises(ValueError, match="no frequency"):
        ix.characteristic_impedance_frequency(f, z, band=(30.0, 40.0))


# --- the first minimum of |Z_in| --------------------------------------------------------------------------------------
def parabola_bound(cubic, quartic, h):
    """How far the vertex of the parabola through g = A x² + C x³ + B x⁴ at x = δ + (−h, 0, h), |δ| ≤ h/2, lies from
    the minimum at 0, per the expansion of the vertex formula: |C/A| h²/2 + |B/A| h³/2 to first order in C and B;
    doubled for the higher orders (C², x⁵ …, of relative size (αh)² here)."""
    return 2 * (abs(cubic) * h**2 / 2 + abs(quartic) * h**3 / 2)


def test_first_minimum_of_an_open_tube_with_exact_cells():
    """Z_in = j Z0 tan(2π f l/c) (exact cells: to rounding), so |Z_in| is zero first at c/(2l) = 12.5 Hz."""
    network = lineanalog.examples.load("uniform-open")
    h = 0.3
    f = 0.1 + h * np.arange(66)                            # 12.5 Hz falls between grid points
    z = lineanalog.solve(network, f=f, shape="exact", outputs="input").input_impedance()
    got = ix.first_impedance_minimum(f, z)
    length, c = 0.2, 5.0
    alpha = 2 * np.pi * length / c
    z0 = network.vessels[0].characteristic_impedance(0.0)
    # |Z|² = Z0² tan²(α x) = Z0² (α² x² + (2/3) α⁴ x⁴ + …) about the zero, x = f − c/2l: no cubic term.
    assert abs(got.frequency - c / (2 * length)) <= parabola_bound(0.0, 2 / 3 * alpha**2, h)
    # The parabola's value at its vertex: the interpolation error g'''(ξ)/6 Π(x − x_i) ≤ 4 B (1.5 h)(1.125 h³)
    # = 6.75 B h⁴ Z0² with B = (2/3) α⁴, doubled as above.
    assert got.modulus <= z0 * math.sqrt(2 * 6.75 * (2 / 3) * alpha**4 * h**4)
    assert got.grid_frequency in f


def test_first_minimum_of_an_open_tube_of_t_cells():
    """n T cells: the ladder's Z_in = j Z_T tan(nθ) is zero where nθ = π, cos θ = 1 − ω² L C / 2, i.e. at
    f_n = (n c/(π l)) sin(π/(2n)), below the line's c/(2l) by the discretisation error 1 − sin(x)/x ≤ x²/6,
    x = π/(2n)."""
    n, length, c, h = 10, 0.2, 5.0, 0.3
    network = netlist(discretisation_table(shape="T", cells=n) + uniform_tube(end="open"))
    f = 0.1 + h * np.arange(66)
    got = ix.first_impedance_minimum(f, lineanalog.solve(network, f=f, outputs="input").input_impedance())
    x = math.pi / (2 * n)
    f_n = n * c / (math.pi * length) * math.sin(x)
    # About f_n, |Z|² ∝ Δ² (1 + (2 Z_T'/Z_T + θ''/θ') Δ + …) in ω: with u = ω √(LC)/2 = sin x, Z_T = Z0 √(1 − u²)
    # and θ = 2 arcsin u, the cubic coefficient over the quadratic one is √(LC) u (1/2 − 1)/(1 − u²) per rad/s.
    root_lc = length / n / c
    cubic = 2 * np.pi * root_lc * math.sin(x) * (0.5 - 1.0) / (1 - math.sin(x) ** 2)
    quartic = 2 / 3 * (2 * np.pi * n * root_lc) ** 2 / (1 - math.sin(x) ** 2)   # tan²'s, with θ' = √LC/√(1−u²)
    assert abs(got.frequency - f_n) <= parabola_bound(cubic, quartic, h)
    # and so within the stated discretisation bound of the continuous line's c/(2l):
    assert 0 < c / (2 * length) - got.frequency <= c / (2 * length) * x**2 / 6 + parabola_bound(cubic, quartic, h)


def test_no_minimum_where_the_modulus_is_constant_or_rising():
    network = lineanalog.examples.load("uniform-matched")
    f = np.linspace(0.0, 20.0, 41)
    z = lineanalog.solve(network, f=f, shape="exact", outputs="input").input_impedance()   # Z0 but for rounding
    assert ix.first_impedance_minimum(f, z) is None
    assert ix.first_impedance_minimum(f, 1.0 + f) is None


# --- resistance, compliance, paths ------------------------------------------------------------------------------------
def test_tpr_of_known_resistances():
    """The three-vessel tree with a Windkessel (R1 + R2 = 22000 dyn s/cm⁵) and a resistance (5000) at its ends."""
    r = units.to_si("1 dyn*s/cm^5", "resistance")
    lossless = tree()
    # Z_in(0) = the two ends in parallel (lossless vessels are shorts at 0 Hz).  The steady elimination adds positive
    # conductances only (no cancellation): a few dozen operations, each within ε: 64 ε.
    assert ix.total_peripheral_resistance(lossless) == pytest.approx(1 / (1 / (22000 * r) + 1 / (5000 * r)),
                                                                     rel=64 * EPS)
    viscous = tree(viscous="poiseuille")
    rv = {v.name: v.steady_resistance() for v in viscous.vessels}
    expected = rv["parent"] + 1 / (1 / (rv["first"] + 22000 * r) + 1 / (rv["second"] + 5000 * r))
    assert rv["parent"] > 0 and ix.total_peripheral_resistance(viscous) == pytest.approx(expected, rel=64 * EPS)


def test_compliance_split_of_uniform_vessels_and_a_windkessel():
    network = tree()
    # A uniform vessel given its wave speed has E = ρ c² / A, so ∫ ds / E = l A / (ρ c²) (CGS lengths, areas below).
    rho = 1050.0
    expected = sum(l * 1e-2 * a * 1e-4 / (rho * (c * 1e-2) ** 2)
                   for l, a, c in ((10, 1.5, 500), (8, 0.6, 550), (6, 0.4, 600)))
    split = ix.compliance_split(network)
    # Rounding: the profiles' inverse integrals of constants, a few operations each (16 ε); the Windkessel's C is
    # converted from cm⁵/dyn once.  abs=0: with approx's default abs=1e-12 these compliances of 1e-10 m⁵/N had
    # passed within 1 % of themselves whatever rel said.
    assert split.vessels == pytest.approx(expected, rel=16 * EPS, abs=0)
    assert split.terminals == pytest.approx(units.to_si("1e-5 cm^5/dyn", "compliance"), rel=2 * EPS, abs=0)
    assert split.total == pytest.approx(network.total_compliance(), rel=4 * EPS, abs=0)


def test_path_lengths_from_the_root():
    # "arm" runs against the direction of the waves: its proximal node is the far end
    body = (vessel_table("aorta", "root", "j", 40, 2) + vessel_table("arm", "hand", "j", 30, 0.5, 600)
            + vessel_table("leg", "j", "foot", 20, 0.5, 700) + termination_table("hand", "matched")
            + termination_table("foot", "matched") + source_table("root"))
    network = netlist(body)
    # Lengths in cm scaled once to m; sums of two or three of them: exact to a few ulps of 1 m.
    tol = 8 * EPS
    assert ix.site_distance(network, "aorta", 0.1) == pytest.approx(0.1, abs=tol)
    assert ix.site_distance(network, "arm", 0.05) == pytest.approx(0.40 + 0.25, abs=tol)   # 25 cm from j
    assert ix.site_distance(network, "leg", 0.2) == pytest.approx(0.60, abs=tol)
    arm, leg = ("arm", 0.05), ("leg", 0.1)
    assert ix.path_length(network, arm, leg) == pytest.approx(0.50 - 0.65, abs=tol)         # PWDB: d(b) − d(a)
    assert ix.path_length(network, arm, leg, "along") == pytest.approx(0.25 + 0.10, abs=tol)
    assert ix.path_length(network, ("leg", 0.02), leg, "along") == pytest.approx(0.08, abs=tol)  # the same vessel
    assert ix.path_length(network, ix.ROOT, leg) == pytest.approx(0.50, abs=tol)


# --- everything at once, on a tube with a known answer ----------------------------------------------------------------
def test_indices_of_a_matched_tube():
    """A lossless matched tube with exact cells: P(s, t) = Z0 Q(t − s/c), so every site has the root's pressures,
    amplification 1, and the foot-to-foot velocity is c; Z_in = Z0 at every frequency, so both Zc are Z0 and TPR
    is Z0."""
    network = lineanalog.examples.load("uniform-matched")
    network = dataclasses.replace(network, sites={"mid": ("tube", 0.1), "end": ("tube", 0.2)})
    pss = periodic_steady_state(network, bundled_inflow(), harmonics=20, shape="exact")
    got = ix.haemodynamic_indices(pss, pairs={"root-end": (ix.ROOT, "end"), "mid-end": ("mid", "end")})
    z0 = float(network.vessels[0].characteristic_impedance(0.0))
    c = pss.waveform.harmonics * z0
    # The exact cells' transfer functions are exact to rounding: the Solution's own example holds them to 1e-12
    # relative.  A coefficient error η|c_k| (η = 1e-12) moves P and P' by η Σ|c_k| (ω_k) and the foot by
    # (2 δP + (P_ms − P_min) δP'/P')/P' (as in the shifted-series test): the velocity by that over the delay.
    eta = 1e-12
    omega = 2 * np.pi * np.arange(c.size) / pss.period
    d0, d1 = eta * np.sum(np.abs(c)), eta * np.sum(np.abs(c) * omega)
    root = got.root
    per_foot = (2 * d0 + (root.foot.value_at_max_slope - root.foot.minimum) * d1 / root.foot.max_slope) \
        / root.foot.max_slope
    delay = 0.2 / 5.0
    assert got.pwv["root-end"].velocity == pytest.approx(5.0, rel=2 * per_foot / delay)
    assert got.pwv["mid-end"].path_length == pytest.approx(0.1, abs=8 * EPS)
    for label in ("mid", "end"):
        site = got.sites[label]
        assert site.amplification == pytest.approx(1.0, rel=4 * d0 / root.pressure.pulse)
        assert site.pressure.mean == pytest.approx(root.pressure.mean, rel=4 * eta)
    # Z_in = Z0 to η at every harmonic and grid frequency; TPR is Z_in(0) = Z0 (a matched end).
    assert got.zc_frequency == pytest.approx(z0, rel=eta)
    assert got.total_peripheral_resistance == pytest.approx(z0, rel=eta)
    assert got.first_minimum is None
    # Time domain: P = Z0 Q at the root to η, so the regression slope is Z0 up to η and the rounding of its sums.
    n = max(2048, 32 * (pss.waveform.harmonics.size - 1))
    t = pss.period * np.arange(n + 1) / n
    q = pss.waveform.value(t)
    assert got.zc_time == pytest.approx(z0, rel=eta + regression_rounding(z0 * q, ix.early_systolic_window(q[:-1])))
    records = got.to_records()
    assert {r["quantity"] for r in records} >= {"systolic", "foot_time", "velocity", "total_peripheral_resistance",
                                                "compliance_vessels", "zc_time_95pct", "zc_frequency_2-12Hz"}
    assert ix.sanity_warnings(got, network) == []           # a 0.56 cm tube is not judged as a human aorta


def test_the_root_label_is_reserved():
    network = lineanalog.examples.load("uniform-matched")
    pss = periodic_steady_state(network, bundled_inflow(), harmonics=5)
    with pytest.raises(ValueError, match="source node"):
        ix.haemodynamic_indices(pss, {ix.ROOT: ("tube", 0.1)})


# --- physiology checks ------------------------------------------------------------------------------------------------
def fake_indices(mean_mmhg, systolic_mmhg, diastolic_mmhg, mean_flow_ml_s=80.0, tpr=0.7):
    """Indices with the given root pressures (mmHg), inflow (ml/s) and TPR (mmHg s/ml), the rest plausible."""
    p = ix.PressureIndices(*(units.to_si(f"{x} mmHg", "pressure") for x in (systolic_mmhg, diastolic_mmhg, mean_mmhg)))
    root = ix.SiteIndices(ix.ROOT, "Ascending Aorta", 0.0, 0.0, p, 1.0, ix.Foot(0.01, 0, 0, 1, 0, 0, 0.8))
    return ix.HaemodynamicIndices(
        period=0.8, mean_inflow=units.to_si(f"{mean_flow_ml_s} ml/s", "flow"), sites={ix.ROOT: root}, pwv={},
        total_peripheral_resistance=units.to_si(f"{tpr} mmHg*s/ml", "resistance"),
        compliance=ix.ComplianceSplit(1e-8, 4e-9), zc_frequency=units.to_si("0.04 mmHg*s/ml", "resistance"),
        zc_band=(2.0, 12.0), zc_time=units.to_si("0.04 mmHg*s/ml", "resistance"), zc_fraction=0.95,
        first_minimum=None)


def test_sanity_warnings_name_the_usual_causes():
    network = lineanalog.examples.load("pwdb-baseline")
    assert ix.is_adult_human_tree(network, units.to_si("80 ml/s", "flow"))
    assert ix.sanity_warnings(fake_indices(90, 120, 75), network) == []
    # Mean 56 mmHg = 80 ml/s x 0.7 mmHg s/ml: no outflow pressure, and below 40 only with a low TPR.
    (low,) = ix.sanity_warnings(fake_indices(28, 40, 20, tpr=0.35), network)
    assert "below 40 mmHg" in low and "terminal resistances are low" in low and "outflow (venous) pressure" in low
    (high,) = ix.sanity_warnings(fake_indices(160, 180, 140, mean_flow_ml_s=300.0, tpr=0.5), network)
    assert "above 150 mmHg" in high and "inflow volume is high" in high
    (pulse,) = ix.sanity_warnings(fake_indices(100, 190, 60), network)
    assert "pulse pressure" in pulse and "compliance" in pulse
    # a small tube or a trickle of flow is not judged
    assert ix.sanity_warnings(fake_indices(28, 40, 20), lineanalog.examples.load("uniform-open")) == []
    assert ix.sanity_warnings(fake_indices(28, 40, 20, mean_flow_ml_s=5.0), network) == []


# --- the Pulse Wave Database baseline subject ------------------------------------------------------------------------
PWDB = REFERENCE_DATA / "charlton2019-pwdb"
INFLOW = REPOSITORY / "netlists/literature/charlton2019/pwdb-baseline-inflow.csv"


def pwdb_config() -> dict:
    rows = list(csv.DictReader((PWDB / "pwdb_model_configs.csv").read_text().splitlines(), skipinitialspace=True))
    assert rows[0]["Subject Number"] == "1"
    return rows[0]


def pwdb_design_cf_pwv() -> float:
    """The database's own carotid–femoral PWV for subject 1, by its formula (calculate_pwdb_input_parameters.m,
    which tunes k3 to reach the age's reference value): the path from half-way along the carotid (segment 15) to
    half-way along the femoral (46), d(femoral) − d(carotid), over the difference of the transit times Σ L/c, c from
    the stiffness law E h / r = k1 exp(k2 r) + k3, c² = 2 E h / (3 ρ r), at each segment's mean radius (the half
    segments at their quarter-way radius)."""
    geo = {int(float(r["seg_no"])): {k.strip(): float(v) for k, v in r.items()}
           for r in csv.DictReader((PWDB / "pwdb_geo_0001.csv").read_text().splitlines())}
    config = pwdb_config()
    k1, k2, k3 = (float(config[k]) for k in ("k1 [g/s^2/cm]", "k2 [/cm]", "k3 [g/s^2/cm]"))
    rho = float(config["density [kg /m^3]"])

    def speed(radius):  # CGS law: r in cm, E h / r in g/(s² cm), ρ in g/cm³, c in cm/s -> m/s
        return math.sqrt(2 / 3 * (k1 * math.exp(k2 * radius * 100) + k3) / (rho / 1000)) / 100

    def mean_radius(k):
        return 0.5 * (geo[k]["inlet_radius"] + geo[k]["outlet_radius"])

    def quarter_radius(k):
        return geo[k]["inlet_radius"] - 0.25 * (geo[k]["inlet_radius"] - geo[k]["outlet_radius"])

    femoral_path, carotid_path = [1, 2, 14, 18, 27, 28, 35, 37, 39, 41, 42, 44], [1, 2]
    length = (sum(geo[k]["length"] for k in femoral_path) + geo[46]["length"] / 2
              - sum(geo[k]["length"] for k in carotid_path) - geo[15]["length"] / 2)
    time = (sum(geo[k]["length"] / speed(mean_radius(k)) for k in femoral_path)
            + geo[46]["length"] / 2 / speed(quarter_radius(46))
            - sum(geo[k]["length"] / speed(mean_radius(k)) for k in carotid_path)
            - geo[15]["length"] / 2 / speed(quarter_radius(15)))
    return length / time


@pytest.fixture(scope="module")
def pwdb_elastic():
    """The baseline subject with its Voigt walls made elastic (the design formula's wave speed is the elastic one),
    driven by its own inflow with 60 harmonics (49 Hz: the upstroke, ~60 ms, resolved)."""
    network = lineanalog.examples.load("pwdb-baseline")
    network = dataclasses.replace(network, vessels=[dataclasses.replace(v, wall="elastic", wall_parameters={})
                                                    for v in network.vessels])
    pss = periodic_steady_state(network, read_inflow(INFLOW), harmonics=60)
    return network, ix.haemodynamic_indices(pss, impedance=([0.0, 1.0, 2.0], [1.0, 1.0, 1.0]))


def test_pwdb_carotid_femoral_pwv_against_the_databases_design_value(pwdb_elastic):
    """The database's simulated cf-PWV is not in the repository or the shared reference data (its waveforms are on
    Zenodo only; data/charlton2019-pwdb/PROVENANCE.md); its inputs are, and they fix the cf-PWV it was designed for.

    The linear model's known differences from that design value, each bounded here:

    * the design formula takes each segment's speed at its mean radius, the netlist follows the tapers
      (∫ ds / c): computed below;
    * Poiseuille friction slows a harmonic by (R'/ωL')²/8 of c: computed at 5 Hz, the lowest of the upstroke's
      harmonics, over the path's vessels;
    * reflections change the upstroke's shape between the sites: a reflection Γ P(t − Δ) added to a rising P moves
      the tangent foot by at most 2 |Γ| (t_ms − t_foot), whatever Δ (the reflected part's rise and slope up to t_ms
      are below Γ times the incident's).  The nearest junction downstream of each site (Γ of eq. 6) returns its
      reflection 2 d / c after the foot, checked below to be later than the maximum slope, and the others later
      still, so this term, kept for the tapers' distributed reflections, is a margin;
    * no convective speed and no pressure dependence of c (the foot travels at diastolic pressure, the reference
      pressure of the database's stiffness law): none here, both models' c being that law's.
    """
    network, got = pwdb_elastic
    design = pwdb_design_cf_pwv()
    pwv = got.pwv["carotid-femoral"]
    assert pwv.path_length == pytest.approx(0.738, abs=1e-12)      # the database's path: 1e-12 for the sums of m

    def transit(vessel, s):
        v = network.vessel(vessel)
        return sum(float(x.transit_time()[0]) for x, _ in network.path_segments(v.proximal)) + \
            float(v.transit_time(0.0, s)[0])

    (cv, cs), (fv, fs) = network.sites["carotid"], network.sites["femoral"]
    intrinsic = pwv.path_length / (transit(fv, fs) - transit(cv, cs))
    taper = abs(intrinsic / design - 1)
    assert taper < 2e-4  # not a tolerance: the computed taper share of `bound` below, held to 1 % of its 2 % budget

    path = [v for v, _ in network.path_segments(network.vessel(fv).distal)] + [network.vessel(cv)]
    friction = max((8 * math.pi * v.viscosity / (v.density * 2 * math.pi * 5.0 * float(np.min(v.area(
        np.linspace(0, v.length, 11)))))) ** 2 / 8 for v in path)

    def gamma(node, incoming):
        vessel = network.vessel(incoming)
        y_in = float(vessel.characteristic_admittance(vessel.length))
        y_out = sum(float(v.characteristic_admittance(0.0)) for v, _ in network.vessels_at(node) if v.name != incoming)
        return abs((y_in - y_out) / (y_in + y_out))

    reflection = 0.0
    for label, node in (("carotid", network.vessel(cv).distal), ("femoral", network.vessel(fv).distal)):
        f = got.sites[label].foot
        vessel, s = network.sites[label]
        v = network.vessel(vessel)
        round_trip = 2 * float(v.transit_time(s, v.length)[0])
        assert round_trip > f.time_of_max_slope - f.time
        reflection += 2 * gamma(node, vessel) * (f.time_of_max_slope - f.time)
    delay = pwv.delay
    bound = taper + friction + reflection / delay
    assert pwv.velocity == pytest.approx(design, rel=bound), (pwv.velocity, design, bound)
    assert bound < 0.02                                     # a sharp test: 2 % of 5.95 m/s at most


def test_pwdb_mean_pressure_against_the_database(pwdb_elastic):
    """The database's mean pressure for subject 1, mbp = 88.925 mmHg (pwdb_model_configs.csv), is its expected
    Q̄ · pvr + p_out with Q̄ = hr · sv / 60 (mean_flow = CO, calculate_pwdb_input_parameters.m): 80.61 ml/s x
    0.6913 mmHg s/ml + 33.2 = 88.925.  The linear model's mean is Q̄' · TPR + p_out with its own Q̄' (the inflow file:
    80.41 ml/s) and TPR (the terminals' pvr and the vessels' Poiseuille resistance): so the difference is
    Q̄' (TPR − pvr) + (Q̄' − Q̄) pvr, and what remains is the rounding of the 5-figure values in the table
    (mbp ± 0.0005 mmHg; pvr, hr, sv ± 5e-5 relative each)."""
    _, got = pwdb_elastic
    config = pwdb_config()
    mbp = units.to_si(f"{config['mbp [mmHg]']} mmHg", "pressure")
    pvr = float(config["pvr [Pa s/m^3]"])
    co = units.to_si(f"{float(config['hr [bpm]']) * float(config['sv [ml]']) / 60} ml/s", "flow")
    q = got.mean_inflow
    expected = mbp + q * (got.total_peripheral_resistance - pvr) + (q - co) * pvr
    tolerance = units.to_si("0.0005 mmHg", "pressure") + 3 * 5e-5 * co * pvr
    assert got.root.pressure.mean == pytest.approx(expected, abs=tolerance)


def test_the_report_converts_every_number_once():
    """The reports layer's CSV holds the same numbers in its units: each converts back to the SI record."""
    from lineanalog.reports.indices import indices_report, report_units

    network = dataclasses.replace(lineanalog.examples.load("uniform-matched"), sites={"end": ("tube", 0.2)})
    pss = periodic_steady_state(network, bundled_inflow(), harmonics=10, shape="exact")
    report = indices_report(pss, pairs={"root-end": (ix.ROOT, "end")})
    rows = list(csv.DictReader(report.csv.splitlines()))
    records = report.indices.to_records()
    assert len(rows) == len(records)
    table = report_units("mmHg", "CGS")
    for row, record in zip(rows, records):
        assert (row["group"], row["name"], row["quantity"]) == (record["group"], record["name"], record["quantity"])
        if record["dimension"]:
            assert row["unit"] == table[record["dimension"]]
            # written to 8 significant figures: half a unit of the 8th
            expected = units.from_si(record["value"], record["dimension"], row["unit"])
            assert float(row["value"]) == pytest.approx(expected, rel=5e-8, abs=1e-300)
        else:
            assert row["value"] == record["value"]
    assert "root-end: 5.000 m/s" in report.table and report.warnings == []


def test_the_foot_is_on_the_systolic_upstroke_not_a_steeper_later_rise():
    """A beat whose steepest rise is a late one (a reflected wave after a dip, as in ADAN56's brachial artery, where
    the foot had been read at 0.46 s of a 1 s beat, after the radial's 0.18 s): the tangent belongs to the systolic
    upstroke, from the minimum to the first maximum above half the pulse pressure.  Piecewise linear, the upstroke
    from (0.1, 80) to (0.3, 120) at 200 mmHg/s, the late rise at 750 mmHg/s: the foot is the corner at 0.1 exactly
    (a few ε of the period for the linear reading)."""
    t = np.array([0.0, 0.1, 0.3, 0.45, 0.5, 0.52, 0.6, 1.0])
    p = np.array([80.0, 80.0, 120.0, 120.0, 100.0, 115.0, 112.0, 80.0])
    assert ix.foot(t, p, method="linear").time == pytest.approx(0.1, abs=4 * EPS)
    # the spline through 1001 samples of it and the Fourier series of it: smoothed corners, but on the upstroke
    # (within a few sample steps or the shortest harmonic's period of the corner), far from the late rise at 0.47
    fine = np.linspace(0.0, 1.0, 1001)
    samples = np.interp(fine, t, p)
    assert abs(ix.foot(fine, samples).time - 0.1) < 0.02
    series = Periodic.from_samples(t, p, harmonics=40)
    assert abs(ix.foot_of_series(series).time - 0.1) < 1.0 / 40
