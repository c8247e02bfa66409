"""The continuous theory (lineanalog.physics.theory): the reference solver against exact solutions, and every closed
form against the reference solver in its regime, with the scaling the paper's derivations predict."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from conftest import fitted_slope
from lineanalog.errors import LineanalogError, SolveError
from lineanalog.model.boundary import Closed, ImpedanceTable, Open, Resistance, Source, Windkessel
from lineanalog.physics import theory

RHO = 1050.0
EPS = np.finfo(float).eps
# The reference solver runs at rtol 1e-12 (observed error ~1e-12); the issue asks for agreement with exact
# solutions to 1e-8, which leaves four orders of margin for the interpolation of its dense output.
EXACT = 1e-8


@pytest.fixture(scope="module")
def fig5():
    return lineanalog.examples.load("fig5-tube").vessels[0]


@pytest.fixture(scope="module")
def aorta():
    return lineanalog.examples.load("dog-aorta-fig6").vessels[0]


def reference_speed(vessel):
    return float(np.sqrt(vessel.area(vessel.length) * vessel.stiffness(vessel.length) / vessel.density))


def relative(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(np.asarray(b))))


def slope(x, y):
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def assert_order(x, errors, order):
    """The errors' fitted slope against x is ``order`` within its 99 % window (conftest.fitted_slope: the theory's
    next terms are not known in closed form, so the window is the fit's own), a window that tells the order from
    its neighbours."""
    value, window = fitted_slope(x, errors)
    assert window < 0.25, (value, window, errors)
    assert abs(value - order) <= window, (value, window, errors)


class TaperedConstantImpedance:
    """c rises linearly 4 → 7 m/s and A0 ∝ c, so c/A0 is constant: no internal reflections (eqs. 23–24 exact)."""

    name = "constant c/A0"
    density = RHO
    length = 0.4

    def wave_speed(self, s):
        return 4.0 + 3.0 * np.asarray(s, dtype=float) / self.length

    def area(self, s):
        return 2e-5 * self.wave_speed(s)

    def stiffness(self, s):
        return self.density * self.wave_speed(s) ** 2 / self.area(s)


LINE = theory.UniformLine(area=1e-4, wave_speed=5.0, density=RHO, length=0.5)
HORN = theory.ExponentialHorn(area_proximal=2e-4, flare=1.5, wave_speed=5.0, density=RHO, length=0.5)
TERMINATIONS = [None, Open(), Closed(), Resistance(3e7), Windkessel(1e7, 5e7, 1e-9),
                ImpedanceTable(f=(0.0, 50.0), impedance_values=(2e7 + 0j, 4e7 - 3e7j))]


# --- the reference solver against exact solutions ---------------------------------------------------------------
@pytest.mark.parametrize("termination", TERMINATIONS, ids=lambda t: getattr(t, "kind", "matched"))
@pytest.mark.parametrize("omega", [0.0, 3.0, 40.0, 200.0])
def test_uniform_line_exact(termination, omega):
    if omega == 0 and isinstance(termination, Closed):  # no steady flow into a closed end: refused, both ways
        for solver in (theory.solve_line, lambda *a, **k: LINE.solve(*a[1:], **k)):
            with pytest.raises(SolveError):
                solver(LINE, omega, termination=termination)
        return
    rk = theory.solve_line(LINE, omega, termination=termination)
    exact = LINE.solve(omega, termination=termination)
    z0 = RHO * 5.0 / 1e-4
    scale = max(np.max(np.abs(exact.pressure)), z0 * np.max(np.abs(exact.flow)))  # P = 0 everywhere when open at 0
    assert np.max(np.abs(rk.pressure - exact.pressure)) < EXACT * scale
    assert np.max(np.abs(rk.flow - exact.flow)) * z0 < EXACT * scale


@pytest.mark.parametrize("load", [0.0, np.inf, 3e7, 1e7 - 2e7j, 1050.0 * 5.0 / 1e-4])
def test_uniform_line_input_impedance_formula(load):
    """Z_in = Z0 (Z_L + j Z0 tan kl)/(Z0 + j Z_L tan kl) against the reference solver, open and closed included."""
    for omega in (1.0, 7.0, 31.0):
        z_rk = theory.solve_line(LINE, omega, termination=load).input_impedance
        assert abs(z_rk / LINE.input_impedance(omega, load) - 1) < EXACT


@pytest.mark.parametrize("omega", [2.0, 7.5, 7.5 * (1 + 1e-9), 12.0, 80.0])
@pytest.mark.parametrize("termination", [None, Open(), Closed(), Resistance(5e7)], ids=lambda t: getattr(
    t, "kind", "matched"))
def test_evans_horn_exact(omega, termination):
    """Evans' exponential tube: below (2), at (7.5 = m c) and above its cut-off, any termination."""
    rk = theory.solve_line(HORN, omega, termination=termination)
    exact = HORN.solve(omega, termination=termination)
    assert HORN.cutoff_angular_frequency == 7.5  # m c = 1.5 × 5: exact in binary
    assert relative(rk.pressure, exact.pressure) < EXACT
    assert relative(rk.flow, exact.flow) < EXACT


@pytest.mark.parametrize("omega", [3.0, 20.0])
def test_horn_modes_are_webster_exponentials(omega):
    """Independent of the transfer matrix: P = e^{λs} with λ = m ± (m² − k²)^{1/2} and Q = j A0 λ P/(ω rho)
    (from dP/ds = −jω rho Q/A0) is a solution; the reference solver started on it must reproduce it."""
    s = np.linspace(0.0, HORN.length, 101)
    for lam in HORN.exponents(omega):
        q0 = 1j * float(HORN.area(0.0)) * lam / (omega * RHO)
        line = theory.integrate_line(HORN, omega, pressure=1.0, flow=q0, end="proximal", s=s)
        assert relative(line.pressure, np.exp(lam * s)) < EXACT
        matrix = HORN.integrate(omega, pressure=1.0, flow=q0, end="proximal", s=s)
        # closed form: rounding only, 8ε of the terms e^{ms}(|cosh μs| + |m sinh(μs)/μ|) + |M_PQ q0| it sums
        # (cosh, sinh, exp and their arguments a rounding each, the products and the sum 4); observed 4ε
        m = HORN.transfer_matrix(omega, 0.0, s)
        mu = np.sqrt(complex(HORN.flare**2 - (omega / 5.0) ** 2))
        terms = np.abs(np.exp(HORN.flare * s)) * (np.abs(np.cosh(mu * s)) + HORN.flare * np.abs(
            s * np.sinc(1j * mu * s / np.pi))) + np.abs(m[0, 1]) * abs(q0)
        assert relative(matrix.pressure, np.exp(lam * s)) <= 8 * EPS * np.max(terms) / np.max(np.abs(np.exp(lam * s)))
    if omega < HORN.cutoff_angular_frequency:
        assert all(abs(np.imag(lam)) == 0 for lam in HORN.exponents(omega))  # evanescent: both real
    else:
        # amplitude e^{ms}: m ± the root of a negative real, j√(k² − m²) exactly, so Re λ = m exactly
        assert all(np.real(lam) == HORN.flare for lam in HORN.exponents(omega))


@pytest.mark.parametrize("omega", [0.5, 10.0, 150.0])
@pytest.mark.parametrize("end_impedance", [1.0, 0.0, np.inf, 2.0 - 0.5j])
def test_constant_impedance_taper_eqs_23_24_exact(omega, end_impedance):
    """Where c/A0 is constant, eqs. 23–24 hold at every frequency for any Γ (the paper, after eq. 26)."""
    tube = TaperedConstantImpedance()
    c_r = tube.wave_speed(tube.length)
    p_r, v_r = (0.0, 1.0) if end_impedance == 0 else (1.0, 0.0) if np.isinf(end_impedance) else \
        (1.0, 1.0 / (RHO * c_r * end_impedance))
    s = np.linspace(0.0, tube.length, 121)
    line = theory.integrate_line(tube, omega, pressure=p_r, velocity=v_r, s=s)
    p, v = theory.infinite_frequency_solution(tube, omega, s, pressure=p_r, velocity=v_r)
    assert relative(p, line.pressure) < EXACT
    assert relative(v, line.velocity) < EXACT


def test_zero_frequency_is_exact_and_explicit():
    """At ω = 0 the equations say P and Q are constant; the solver returns that without integrating."""
    sol = theory.solve_line(LINE, 0.0, termination=Resistance(2e7), amplitude=3e-6)
    assert np.all(sol.flow == 3e-6) and np.all(sol.pressure == 2e7 * 3e-6)
    matched = theory.solve_line(HORN, 0.0)
    # P and Q constant: Z_in is the load P/Q itself, a division and its inverse at most (observed exact)
    assert matched.input_impedance == pytest.approx(float(HORN.characteristic_impedance(HORN.length)), rel=2 * EPS)
    with pytest.raises(SolveError, match="no flow"):
        theory.solve_line(LINE, 0.0, termination=Closed())
    with pytest.raises(SolveError, match="shorted"):
        theory.solve_line(LINE, 0.0, termination=Open(), source="pressure")
    closed = theory.solve_line(LINE, 0.0, termination=Closed(), source="pressure", amplitude=5.0)
    assert np.isinf(closed.input_impedance) and np.all(closed.pressure == 5.0)


def test_pressure_source_with_impedance_and_source_object():
    """P(0) + Z_s Q(0) = P_s; a lineanalog.model.boundary.Source carries kind, amplitude table and impedance."""
    z0 = RHO * 5.0 / 1e-4
    sol = theory.solve_line(LINE, 12.0, termination=Resistance(2 * z0), source="pressure", amplitude=2.0,
                            source_impedance="matched")
    p0, q0 = sol.proximal
    # the state is scaled to meet the source exactly: 4 roundings of the terms p0 and Z_s q0 (observed 2.8e-17)
    assert abs(p0 + z0 * q0 - 2.0) <= 4 * EPS * (abs(p0) + abs(z0 * q0))
    source = Source(node="in", kind="pressure", amplitude_table=((0.0, 1.0 + 0j), (10.0, 3.0 + 0j)),
                    impedance=z0)
    table = theory.solve_line(LINE, 2 * np.pi * 5.0, termination=Resistance(2 * z0), source=source)
    p0, q0 = table.proximal  # the amplitude 2 interpolated from the table at 5 Hz: exact (1 + 2 × 0.5)
    assert abs(p0 + z0 * q0 - 2.0) <= 4 * EPS * (abs(p0) + abs(z0 * q0))


def test_refusals():
    lossy = dataclasses.replace(lineanalog.examples.load("fig5-tube").vessels[0], viscous="poiseuille",
                                viscosity=3.5e-3)
    with pytest.raises(LineanalogError, match="losses"):
        theory.solve_line(lossy, 1.0)
    with pytest.raises(LineanalogError, match="exactly one"):
        theory.integrate_line(LINE, 1.0, pressure=1.0)
    with pytest.raises(LineanalogError, match="non-negative"):
        theory.solve_line(LINE, -1.0)
    with pytest.raises(LineanalogError, match="large-"):
        theory.high_frequency_amplitude(LINE, 0.0, [0.1])


# --- junctions and step waves -------------------------------------------------------------------------------------
def test_junction_closed_forms():
    """Eq. 6 as printed equals the admittance form; n daughters in parallel; power balance
    |Γ|² Y1 + |1 + Γ|² ΣYk = Y1 (what is not reflected is transmitted)."""
    c1, a1, c2, a2 = 5.0, 1e-4, 7.0, 0.6e-4
    y1, y2 = a1 / (RHO * c1), a2 / (RHO * c2)
    # each Y within 2 roundings of the other form's, moving Γ = (Y1 − Y2)/(Y1 + Y2) by 2 Y1 Y2/|Y1² − Y2²| (1.05
    # here) times 4ε, and Γ's own subtraction, sum and division 3ε (observed ε/2; 1e-14 had been stated)
    gain = 2 * y1 * y2 / abs(y1**2 - y2**2)
    assert theory.step_junction_reflection(c1, a1, c2, a2) == pytest.approx(float(theory.junction_reflection(
        y1, [y2])), rel=4 * gain * EPS + 3 * EPS)
    daughters = np.array([0.3, 0.25, 0.6]) * y1
    gamma = theory.junction_reflection(y1, daughters)
    # the same sum and formula in another order: 4 roundings (observed exact)
    assert gamma == pytest.approx((y1 - daughters.sum()) / (y1 + daughters.sum()), rel=4 * EPS)
    # |Γ|² Y1 + |1 + Γ|² ΣY: Γ's and T's 4 roundings each, doubled by the squares, then 3 products and a sum, all
    # of terms below Y1: 20ε (observed exact; 1e-14 had been stated)
    assert gamma ** 2 * y1 + theory.junction_transmission(y1, daughters) ** 2 * daughters.sum() == \
        pytest.approx(y1, rel=20 * EPS, abs=0)  # abs=0: Y1 is 1.9e-8, under approx's default abs=1e-12's reach


@pytest.mark.parametrize("daughters", [[(0.5e-4, 5.0)], [(0.575e-4, 5.0), (0.575e-4, 5.0)],
                                       [(0.3e-4, 6.0), (0.3e-4, 6.0), (0.2e-4, 7.0)]])
def test_junction_reflection_against_reference_solver(daughters):
    """The parent tube loaded by its matched daughters (their admittances in parallel) reflects, at its end,
    P−/P+ = Γ of eq. 6 generalised."""
    y_sum = sum(a / (RHO * c) for a, c in daughters)
    line = theory.solve_line(LINE, 17.0, s=[LINE.length], termination=1.0 / y_sum)
    forward, backward = line.forward_backward()
    # at the end the solver's state is the load's own (P, Q) = (Z_L, 1) times the source's scale, so P∓ = (P ∓ Z0 Q)/2
    # and their ratio carry 3 roundings each of P and Z0 Q, and eq. 6 as many: 8ε (1 + |Γ|) for a resistive load,
    # where P and Z0 Q add without cancelling (observed 8e-17; abs = 1e-10 had been stated)
    gamma = complex(theory.junction_reflection(1e-4 / (RHO * 5.0), [a / (RHO * c) for a, c in daughters]))
    assert backward[0] / forward[0] == pytest.approx(gamma, abs=8 * EPS * (1 + abs(gamma)))


def test_step_wave_amplitude_and_front_time_are_the_high_frequency_limit(aorta):
    """Eq. 10 and ∫ds/c are what a high-frequency sinusoid does: from the matched end x = 0, |P(s)/P_r| → the
    square root of the c/A0 ratio (eq. 10 with its start at x = 0), with the ripple of eq. 21, O(1/β); and the
    phase delay arg(P(s)/P_r)/ω → ∫_s^l ds/c, the front's travel time, the ripple being O(1/β) in phase."""
    s = np.linspace(0.0, aorta.length, 481)
    amplitude = theory.step_wave_amplitude(aorta, s, s_start=aorta.length)
    arrival = theory.front_arrival_time(aorta, aorta.length, s_start=s)
    # two quadratures of ∫ds/c: transit_time's adaptive Gauss–Legendre (halves agreeing within 4e-15) and the
    # cumulative 10-point rule on 512 panels, each panel exact to rounding for these profiles, summed: 521ε
    assert theory.front_arrival_time(aorta, aorta.length)[()] == pytest.approx(float(aorta.transit_time()[0]),
                                                                               rel=4e-15 + 521 * EPS)
    amp_err, delay_err = [], []
    betas = np.array([20.0, 40.0, 80.0, 160.0])
    for beta in betas:
        omega = beta * reference_speed(aorta) / aorta.length
        line = theory.solve_line(aorta, omega, s=s)
        transfer = line.pressure / line.distal[0]
        amp_err.append(np.max(np.abs(np.abs(transfer) / amplitude - 1)))
        delay = np.unwrap(np.angle(transfer[::-1]))[::-1] / omega
        delay_err.append(np.max(np.abs(delay - arrival)) * omega)  # in radians of phase
    assert_order(betas, amp_err, -1)  # observed −1.015 within 0.027 (was ±0.1)
    assert_order(betas, delay_err, -1)  # observed −0.998 within 0.009 (was ±0.15)
    # a stated accuracy, not a rounding bound: 0.01 rad of phase at β = 160 (observed 9.6e-3, the O(1/β) term
    # 1.54/β; the values are those of the reference solver, the same on any machine to its 1e-12)
    assert delay_err[-1] < 0.01


# --- eqs. 16–21 -----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["fig5-tube", "dog-aorta-fig6"])
def test_eq18_reflection_sums_error_falls_like_beta_squared(name):
    """Eq. 18 (first order in the reflections, c(x) allowed through τ = ∫dx/c) errs by the neglected second order
    ~ (λ/𝓛)² ∝ 1/β²."""
    vessel = lineanalog.examples.load(name).vessels[0]
    s = np.linspace(0.0, vessel.length, 401)
    betas = np.array([10.0, 20.0, 40.0, 80.0])
    errors = []
    for beta in betas:
        omega = beta * reference_speed(vessel) / vessel.length
        exact = theory.integrate_line(vessel, omega, pressure=1.0, velocity=1.0 / (RHO * reference_speed(vessel)),
                                      s=s)
        _, _, amplitude = theory.reflection_sums(vessel, omega, s)
        errors.append(np.max(np.abs(amplitude - np.abs(exact.pressure))))
    assert_order(betas, errors, -2)  # observed −1.980, −1.966 within 0.095, 0.062 (was ±0.15)


@pytest.fixture(scope="module", params=["fig5-tube", "dog-aorta-fig6"])
def ripple(request):
    """The exact deviation from the infinite-frequency limit on a fine grid, at several β."""
    vessel = lineanalog.examples.load(request.param).vessels[0]
    s = np.linspace(0.0, vessel.length, 3001)
    c_r = reference_speed(vessel)
    out = {"vessel": vessel, "s": s, "betas": np.array([10.0, 20.0, 40.0, 80.0]), "d": [], "omega": []}
    limit = theory.table_one(vessel, s, "infinite").pressure_ratio
    for beta in out["betas"]:
        omega = beta * c_r / vessel.length
        line = theory.integrate_line(vessel, omega, pressure=1.0, velocity=1.0 / (RHO * c_r), s=s)
        out["d"].append(np.abs(line.pressure) / limit - 1)
        out["omega"].append(omega)
    out["tau"] = theory.front_arrival_time(vessel, s, vessel.length)
    return out


def test_eq21_ripple_amplitude_within_one_percent(ripple):
    """The oscillation of |P/Pr| / sqrt((c/A0)/(c_r/A_r)) about 1, fitted by least squares with sin and cos of
    2ωτ (plus a slowly varying mean), has the half-amplitude of eq. 21, [(1+ε)^{1/2} − (1−ε)^{1/2}]/2 with
    ε = (1/π)(4𝓛/λ)⁻¹ at x = 0, to 1 % at β ≥ 10; the eq. 21 profile itself errs like 1/β²."""
    vessel, s, tau = ripple["vessel"], ripple["s"], ripple["tau"]
    profile_errors = []
    for beta, omega, d in zip(ripple["betas"], ripple["omega"], ripple["d"]):
        basis = np.stack([np.ones_like(s), (s - vessel.length) / vessel.length, np.sin(2 * omega * tau),
                          np.cos(2 * omega * tau)], axis=1)
        coefficients = np.linalg.lstsq(basis, d, rcond=None)[0]
        fitted = np.hypot(coefficients[2], coefficients[3])
        epsilon = float(theory.ripple_coefficient(vessel, omega))
        predicted = 0.5 * (np.sqrt(1 + epsilon) - np.sqrt(1 - epsilon))
        assert abs(fitted / predicted - 1) < 0.01, (beta, fitted, predicted)
        assert coefficients[2] < 0  # −ε sin(2ωτ): the sign of eq. 21
        limit = theory.table_one(vessel, s, "infinite").pressure_ratio
        profile_errors.append(np.max(np.abs(theory.high_frequency_amplitude(vessel, omega, s) - (1 + d) * limit)))
    assert_order(ripple["betas"], profile_errors, -2)  # observed −1.981, −1.970 within 0.090, 0.073 (was ±0.2)


def test_ripple_period_is_half_the_local_wavelength(ripple):
    """Zero crossings of the deviation about its running mean: every period equals π c(x)/ω, half the local
    wavelength, to 1 % (observed ≤ 0.55 %, dog aorta at β = 10: c changes within a period, and the ripple varies at
    O(1/β²))."""
    from lineanalog.analysis.validation import ripple_periods

    vessel, s = ripple["vessel"], ripple["s"]
    for omega, d in zip(ripple["omega"], ripple["d"]):
        ratios = ripple_periods(s, d, vessel.wave_speed(s), omega)
        assert ratios.size >= 3  # β = 10 leaves three whole periods inside the detrended interior
        assert np.max(np.abs(ratios - 1)) < 0.01, ratios


def test_deviation_falls_like_one_over_beta_and_its_running_mean_faster(ripple):
    """Max |deviation from the infinite-frequency limit| ∝ 1/β (the ripple of eq. 21); averaged over one
    oscillation (π/ω in τ) the ripple cancels and what is left is second order, ∝ 1/β²."""
    from lineanalog.analysis.validation import running_mean

    maxima, means = [], []
    for omega, d in zip(ripple["omega"], ripple["d"]):
        maxima.append(np.max(np.abs(d)))
        means.append(np.max(np.abs(running_mean(d, ripple["tau"], np.pi / omega)[1])))
    assert_order(ripple["betas"], maxima, -1)  # observed −1.020, −1.028 within 0.033, 0.057 (was ±0.1)
    assert_order(ripple["betas"], means, -2)  # observed −1.953, −1.997 within 0.11, 0.090 (was < −1.7)
    # second order against first: the ratio falls like 1/β, to 0.04 and 0.05 at β = 80; 0.1 fails for a mean
    # that kept the first order
    assert means[-1] < 0.1 * maxima[-1]


# --- eqs. 27–34 and Table I -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["fig5-tube", "dog-aorta-fig6"])
@pytest.mark.parametrize("end_impedance", [1.0, 2.0 - 1.0j])
def test_low_frequency_solution_orders(name, end_impedance):
    """Eqs. 33–34: the error of the second-order solution falls like β³, of the first order alone like β²;
    for a matched end and for a mismatched one (P_r / (rho c_r V_r) = 2 − j)."""
    vessel = lineanalog.examples.load(name).vessels[0]
    c_r = reference_speed(vessel)
    s = np.linspace(0.0, vessel.length, 201)
    betas = np.array([0.01, 0.02, 0.04, 0.08])
    velocity = 1.0 / (RHO * c_r * end_impedance)
    errors = {1: [], 2: []}
    for beta in betas:
        omega = beta * c_r / vessel.length
        exact = theory.integrate_line(vessel, omega, pressure=1.0, velocity=velocity, s=s)
        for order in (1, 2):
            p, v = theory.low_frequency_solution(vessel, omega, s, pressure=1.0, velocity=velocity, order=order)
            errors[order].append(max(relative(p, exact.pressure), relative(v, exact.velocity)))
    assert_order(betas, errors[1], 2)  # observed 1.959 to 2.008 within 1e-3 to 0.09 (was ±0.1)
    assert_order(betas, errors[2], 3)  # observed 2.942 to 3.000 within 7e-4 to 0.13 (was ±0.1)


def test_eq31_misprint_matters(aorta):
    """With the printed first-order bracket of eq. 31 (no E′), the first-order flow would be −jω P_r ∫dx/E_r:
    its error then falls only like β, not β² — so the bracket must carry E′."""
    c_r = reference_speed(aorta)
    s = np.linspace(0.0, aorta.length, 201)
    betas = np.array([0.005, 0.01, 0.02, 0.04])
    errors = []
    for beta in betas:
        omega = beta * c_r / aorta.length
        exact = theory.integrate_line(aorta, omega, pressure=1.0, velocity=1.0 / (RHO * c_r), s=s)
        q_r = float(aorta.area(aorta.length)) / (RHO * c_r)
        printed = q_r - 1j * omega * (s - aorta.length) / float(aorta.stiffness(aorta.length))
        errors.append(relative(printed, exact.flow))
    assert_order(betas, errors, 1)


@pytest.mark.parametrize("name", ["fig5-tube", "dog-aorta-fig6"])
def test_table_one_limits(name):
    """Table I: the reference solution approaches the zero-frequency column like β² and the infinite-frequency
    column like 1/β, for all four quantities (phase velocities from exact phase gradients)."""
    from lineanalog.analysis.along import AlongVessel

    vessel = lineanalog.examples.load(name).vessels[0]
    c_r = reference_speed(vessel)
    s = np.linspace(0.0, vessel.length, 801)
    # four β each for the fit's window (three had been used, with windows [1.8, 2.1] and ±0.15 stated); over
    # β = 10–80 the dog aorta's a_v error is not one power law yet (local slopes 0.995, 1.020, 1.027, 1.024: the
    # largest O(1/β) term moves along the vessel), so the infinite column is fitted over 5–40
    for limit, betas, order in (("zero", np.array([0.005, 0.01, 0.02, 0.04]), 2),
                                ("infinite", np.array([5.0, 10.0, 20.0, 40.0]), -1)):
        table = theory.table_one(vessel, s, limit)
        along = AlongVessel.from_line(theory.solve_line(vessel, betas * c_r / vessel.length, s=s))
        for quantity in table._fields:
            errors = np.max(np.abs(getattr(along, quantity) - getattr(table, quantity)), axis=1)
            assert_order(betas, errors, order)


def test_table_one_values(fig5):
    """Table I for the Fig. 5 tube, by hand: A0 = A_r, E/E_r = 1 + 0.6 x/l, c/c_r = (E/E_r)^{1/2}."""
    s = np.array([0.0, 0.25, 0.5])
    ratio = 1 + 0.6 * (s - 0.5) / 0.5
    zero, infinite = theory.table_one(fig5, s, "zero"), theory.table_one(fig5, s, "infinite")
    # the ratio by hand and from the stiffness profile, 3 roundings each, then a power and a ratio of A's and c's:
    # 8ε (observed ε at most; 1e-14 had been stated)
    np.testing.assert_allclose(zero.velocity_phase_velocity, ratio, rtol=8 * EPS)
    np.testing.assert_allclose(zero.pressure_phase_velocity, 1.0, rtol=8 * EPS)
    np.testing.assert_allclose(infinite.pressure_ratio, ratio ** 0.25, rtol=8 * EPS)
    np.testing.assert_allclose(infinite.velocity_ratio, ratio ** -0.25, rtol=8 * EPS)
    np.testing.assert_allclose(infinite.pressure_phase_velocity, ratio ** 0.5, rtol=8 * EPS)


def test_apparent_phase_velocity_of_a_forward_wave():
    """Eq. 22 on P = e^{−jωx/c}: a = c, positive for the distally travelling wave; NaN at ω = 0 by design."""
    omega = np.array([0.0, 12.0])
    gradient = np.array([[0.0, 0.0], [-12.0 / 5.0, -12.0 / 5.0]])
    a = theory.apparent_phase_velocity(omega, gradient)
    assert np.all(np.isnan(a[0]))
    np.testing.assert_allclose(a[1], 5.0, rtol=2 * EPS)  # −ω/θ' of −12/5: two divisions (observed exact)


def test_impedance_log_gradient(fig5, aorta):
    """𝓛⁻¹ at x = 0 by finite differences against the derivative by hand: Fig. 5: ½ · 0.6/l; Fig. 6:
    ½ (2.5356 + 2.52)/36 cm⁻¹ (ln c/A0 = ½ ln(E/A0) + const)."""
    cases = [(fig5, None, 0.3 / 0.5), (aorta, None, 0.5 * (2.5356 + 2.52) / 0.36),
             (fig5, 0.25, 0.3 / 0.5 / (1 + 0.6 * (-0.5)))]
    for vessel, s, exact in cases:  # observed 1.5e-12, 7.4e-12, 5.0e-13 against 1.6e-11, 1.4e-11, 1.6e-12
        bound = log_gradient_bound(vessel, vessel.length if s is None else s) / abs(exact)
        assert bound < 1e-9  # the 1e-9 that had been stated
        assert theory.impedance_log_gradient(vessel, s) == pytest.approx(exact, rel=bound)


def log_gradient_bound(vessel, s) -> float:
    """How far impedance_log_gradient's fourth-order difference of f = ln(c/A0) with step h = l/2000 may be from
    f'(s): truncation h⁴ |f⁽⁵⁾|/5 one-sided (h⁴ |f⁽⁵⁾|/30 central), f⁽⁵⁾ from the fifth difference of f at step
    l/400 (doubled: it is f⁽⁵⁾ somewhere within 5 of those steps), and rounding: each ln(z/z_s) within ε, times
    Σ|coefficients|/12 = 128/12 (one-sided; 18/12 central) over h."""
    length = float(vessel.length)
    h, step = length / 2000.0, length / 400.0
    central = s - 2 * h >= 0 and s + 2 * h <= length
    sign = -1.0 if s + 5 * step > length else 1.0

    def f(t):
        t = np.asarray(t, dtype=float)
        z = np.sqrt(vessel.area(t) * vessel.stiffness(t) / vessel.density) / vessel.area(t)
        return np.log(z / np.sqrt(vessel.area(s) * vessel.stiffness(s) / vessel.density) * vessel.area(s))

    fifth = abs(np.diff(f(s + sign * step * np.arange(6)), 5)[0]) / step**5
    truncation = h**4 * 2 * fifth / (30 if central else 5)
    rounding = EPS * (18 if central else 128) / 12 / h
    return float(truncation + rounding)
