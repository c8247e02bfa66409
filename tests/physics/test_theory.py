"""The continuous theory (lineanalog.physics.theory): the reference solver against exact solutions, and every closed
form against the reference solver in its regime, with the scaling the paper's derivations predict."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog.errors import LineanalogError, SolveError
from lineanalog.model.boundary import Closed, ImpedanceTable, Open, Resistance, Source, Windkessel
from lineanalog.physics import theory

RHO = 1050.0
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
    assert HORN.cutoff_angular_frequency == pytest.approx(7.5, rel=1e-15)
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
        assert relative(matrix.pressure, np.exp(lam * s)) < 1e-12  # closed form: rounding only
    if omega < HORN.cutoff_angular_frequency:
        assert all(abs(np.imag(lam)) == 0 for lam in HORN.exponents(omega))  # evanescent: both real
    else:
        assert all(np.real(lam) == pytest.approx(HORN.flare) for lam in HORN.exponents(omega))  # amplitude e^{ms}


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
    assert matched.input_impedance == pytest.approx(float(HORN.characteristic_impedance(HORN.length)), rel=1e-15)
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
    assert abs(p0 + z0 * q0 - 2.0) < 1e-12
    source = Source(node="in", kind="pressure", amplitude_table=((0.0, 1.0 + 0j), (10.0, 3.0 + 0j)),
                    impedance=z0)
    table = theory.solve_line(LINE, 2 * np.pi * 5.0, termination=Resistance(2 * z0), source=source)
    assert abs(table.proximal[0] + z0 * table.proximal[1] - 2.0) < 1e-12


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
    assert theory.step_junction_reflection(c1, a1, c2, a2) == pytest.approx(float(theory.junction_reflection(
        y1, [y2])), rel=1e-14)
    daughters = np.array([0.3, 0.25, 0.6]) * y1
    gamma = theory.junction_reflection(y1, daughters)
    assert gamma == pytest.approx((y1 - daughters.sum()) / (y1 + daughters.sum()), rel=1e-15)
    assert gamma ** 2 * y1 + theory.junction_transmission(y1, daughters) ** 2 * daughters.sum() == \
        pytest.approx(y1, rel=1e-14)


@pytest.mark.parametrize("daughters", [[(0.5e-4, 5.0)], [(0.575e-4, 5.0), (0.575e-4, 5.0)],
                                       [(0.3e-4, 6.0), (0.3e-4, 6.0), (0.2e-4, 7.0)]])
def test_junction_reflection_against_reference_solver(daughters):
    """The parent tube loaded by its matched daughters (their admittances in parallel) reflects, at its end,
    P−/P+ = Γ of eq. 6 generalised."""
    y_sum = sum(a / (RHO * c) for a, c in daughters)
    line = theory.solve_line(LINE, 17.0, s=[LINE.length], termination=1.0 / y_sum)
    forward, backward = line.forward_backward()
    assert backward[0] / forward[0] == pytest.approx(complex(theory.junction_reflection(1e-4 / (RHO * 5.0), [
        a / (RHO * c) for a, c in daughters])), abs=1e-10)


def test_step_wave_amplitude_and_front_time_are_the_high_frequency_limit(aorta):
    """Eq. 10 and ∫ds/c are what a high-frequency sinusoid does: from the matched end x = 0, |P(s)/P_r| → the
    square root of the c/A0 ratio (eq. 10 with its start at x = 0), with the ripple of eq. 21, O(1/β); and the
    phase delay arg(P(s)/P_r)/ω → ∫_s^l ds/c, the front's travel time, the ripple being O(1/β) in phase."""
    s = np.linspace(0.0, aorta.length, 481)
    amplitude = theory.step_wave_amplitude(aorta, s, s_start=aorta.length)
    arrival = theory.front_arrival_time(aorta, aorta.length, s_start=s)
    assert theory.front_arrival_time(aorta, aorta.length)[()] == pytest.approx(float(aorta.transit_time()[0]),
                                                                               rel=1e-10)  # independent quadrature
    amp_err, delay_err = [], []
    betas = np.array([20.0, 40.0, 80.0, 160.0])
    for beta in betas:
        omega = beta * reference_speed(aorta) / aorta.length
        line = theory.solve_line(aorta, omega, s=s)
        transfer = line.pressure / line.distal[0]
        amp_err.append(np.max(np.abs(np.abs(transfer) / amplitude - 1)))
        delay = np.unwrap(np.angle(transfer[::-1]))[::-1] / omega
        delay_err.append(np.max(np.abs(delay - arrival)) * omega)  # in radians of phase
    assert -1.1 < slope(betas, amp_err) < -0.9, amp_err
    assert -1.15 < slope(betas, delay_err) < -0.85, delay_err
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
    assert -2.15 < slope(betas, errors) < -1.85, errors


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
    assert -2.2 < slope(ripple["betas"], profile_errors) < -1.8, profile_errors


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
    assert -1.1 < slope(ripple["betas"], maxima) < -0.9, maxima
    assert slope(ripple["betas"], means) < -1.7, means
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
    assert 1.9 < slope(betas, errors[1]) < 2.1, errors[1]
    assert 2.9 < slope(betas, errors[2]) < 3.1, errors[2]


def test_eq31_misprint_matters(aorta):
    """With the printed first-order bracket of eq. 31 (no E′), the first-order flow would be −jω P_r ∫dx/E_r:
    its error then falls only like β, not β² — so the bracket must carry E′."""
    c_r = reference_speed(aorta)
    s = np.linspace(0.0, aorta.length, 201)
    betas = np.array([0.01, 0.02, 0.04])
    errors = []
    for beta in betas:
        omega = beta * c_r / aorta.length
        exact = theory.integrate_line(aorta, omega, pressure=1.0, velocity=1.0 / (RHO * c_r), s=s)
        q_r = float(aorta.area(aorta.length)) / (RHO * c_r)
        printed = q_r - 1j * omega * (s - aorta.length) / float(aorta.stiffness(aorta.length))
        errors.append(relative(printed, exact.flow))
    assert 0.9 < slope(betas, errors) < 1.1, errors


@pytest.mark.parametrize("name", ["fig5-tube", "dog-aorta-fig6"])
def test_table_one_limits(name):
    """Table I: the reference solution approaches the zero-frequency column like β² and the infinite-frequency
    column like 1/β, for all four quantities (phase velocities from exact phase gradients)."""
    from lineanalog.analysis.along import AlongVessel

    vessel = lineanalog.examples.load(name).vessels[0]
    c_r = reference_speed(vessel)
    s = np.linspace(0.0, vessel.length, 801)
    for limit, betas, low, high in (("zero", np.array([0.02, 0.04, 0.08]), 1.8, 2.1),
                                    ("infinite", np.array([10.0, 20.0, 40.0]), -1.15, -0.85)):
        table = theory.table_one(vessel, s, limit)
        along = AlongVessel.from_line(theory.solve_line(vessel, betas * c_r / vessel.length, s=s))
        for quantity in table._fields:
            errors = np.max(np.abs(getattr(along, quantity) - getattr(table, quantity)), axis=1)
            assert low < slope(betas, errors) < high, (limit, quantity, errors)


def test_table_one_values(fig5):
    """Table I for the Fig. 5 tube, by hand: A0 = A_r, E/E_r = 1 + 0.6 x/l, c/c_r = (E/E_r)^{1/2}."""
    s = np.array([0.0, 0.25, 0.5])
    ratio = 1 + 0.6 * (s - 0.5) / 0.5
    zero, infinite = theory.table_one(fig5, s, "zero"), theory.table_one(fig5, s, "infinite")
    np.testing.assert_allclose(zero.velocity_phase_velocity, ratio, rtol=1e-14)
    np.testing.assert_allclose(zero.pressure_phase_velocity, 1.0, rtol=1e-14)
    np.testing.assert_allclose(infinite.pressure_ratio, ratio ** 0.25, rtol=1e-14)
    np.testing.assert_allclose(infinite.velocity_ratio, ratio ** -0.25, rtol=1e-14)
    np.testing.assert_allclose(infinite.pressure_phase_velocity, ratio ** 0.5, rtol=1e-14)


def test_apparent_phase_velocity_of_a_forward_wave():
    """Eq. 22 on P = e^{−jωx/c}: a = c, positive for the distally travelling wave; NaN at ω = 0 by design."""
    omega = np.array([0.0, 12.0])
    gradient = np.array([[0.0, 0.0], [-12.0 / 5.0, -12.0 / 5.0]])
    a = theory.apparent_phase_velocity(omega, gradient)
    assert np.all(np.isnan(a[0]))
    np.testing.assert_allclose(a[1], 5.0, rtol=1e-15)


def test_impedance_log_gradient(fig5, aorta):
    """𝓛⁻¹ at x = 0 by finite differences against the derivative by hand: Fig. 5: ½ · 0.6/l; Fig. 6:
    ½ (2.5356 + 2.52)/36 cm⁻¹ (ln c/A0 = ½ ln(E/A0) + const)."""
    assert theory.impedance_log_gradient(fig5) == pytest.approx(0.3 / 0.5, rel=1e-9)
    assert theory.impedance_log_gradient(aorta) == pytest.approx(0.5 * (2.5356 + 2.52) / 0.36, rel=1e-9)
    assert theory.impedance_log_gradient(fig5, 0.25) == pytest.approx(0.3 / 0.5 / (1 + 0.6 * (-0.5)), rel=1e-9)
