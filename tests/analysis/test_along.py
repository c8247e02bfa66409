"""Along-vessel quantities (lineanalog.analysis.along): normalisation, phase gradients and their order of accuracy, and
the same class built from the reference solver and from a solved network."""

from __future__ import annotations

import numpy as np
import pytest

import lineanalog
from conftest import fitted_slope, solve_agreement_bound
from lineanalog.analysis.along import AlongVessel, phase_gradient
from lineanalog.circuit.analogue import with_cells
from lineanalog.errors import LineanalogError
from lineanalog.physics import theory

EPS = np.finfo(float).eps
RHO = 1050.0
LINE = theory.UniformLine(area=1e-4, wave_speed=5.0, density=RHO, length=0.5)


def test_uniform_matched_line_is_a_pure_forward_wave():
    """A matched uniform tube: |P/Pr| = |V/Vr| = 1 and a_p = a_v = c everywhere (eq. 22 with θ = −ωx/c)."""
    omega, s = np.array([3.0, 40.0]), np.linspace(0, 0.5, 51)
    line = theory.solve_line(LINE, omega, s=s)
    along = AlongVessel.from_line(line)
    # The reference solver's own error on this line, against its closed form: e relative to |P| and |Z0 Q|, which
    # are constant along a matched line (1.25e-12 at 40 rad/s; the quantities are within 1.23e-12 of 1).  A ratio
    # |P/Pr| carries it twice, and so does a phase velocity ω/θ' with θ' = Im(P'/P) from eq. 1 (P' = −jωρQ/A0):
    # 2e, and 8ε for the arithmetic (atol = 1e-10 had been stated).
    exact = LINE.solve(omega, s=s)
    z0 = RHO * 5.0 / 1e-4
    error = max(np.max(np.abs(line.pressure - exact.pressure) / np.abs(exact.pressure)),
                np.max(np.abs(line.flow - exact.flow) * z0 / np.abs(exact.pressure)))
    bound = 2 * error + 8 * EPS
    assert bound < 1e-10  # the derived bound (2e + 8ε ≈ 2.5e-12 above) must itself stay small enough to mean much
    for quantity in ("pressure_ratio", "velocity_ratio", "pressure_phase_velocity", "velocity_phase_velocity"):
        np.testing.assert_allclose(getattr(along, quantity), 1.0, atol=bound, err_msg=quantity)
    assert along.x[-1] == 0.0 and along.x[0] == -0.5
    # x/λ = x ω/(2π c) and β = ωl/c: a few products and quotients, 4 roundings
    np.testing.assert_allclose(along.x_over_wavelength[1, 0], -0.5 * 40.0 / (2 * np.pi * 5.0), rtol=4 * EPS)
    np.testing.assert_allclose(along.beta, [0.3, 4.0], rtol=4 * EPS)


def test_phase_gradient_is_second_order_on_a_non_uniform_grid():
    """np.gradient(edge_order=2) on the unwrapped phase: the error at interior and end points falls like h² on a
    grid whose spacing varies by a factor 3 (like a T ladder's half-cells at the ends, but worse)."""
    errors, counts = [], np.array([20, 40, 80, 160])
    rng = np.random.default_rng(3)
    base = np.sort(rng.uniform(0.0, 1.0, 7))
    for n in counts:
        u = np.linspace(0.0, 1.0, n + 1)
        s = u + 0.1 * np.sin(np.pi * u) ** 2 * np.interp(u, np.linspace(0, 1, 7), base)  # smooth, non-uniform
        theta = -9.0 * s + 0.3 * np.sin(7.0 * s)  # a wave with a ripple in its phase, several turns long
        values = (1.0 + 0.2 * s) * np.exp(1j * theta)
        exact = -9.0 + 2.1 * np.cos(7.0 * s)
        errors.append(np.max(np.abs(phase_gradient(values[None, :], s)[0] - exact)))
    # the window is the fit's own (conftest.fitted_slope; the next term of the non-uniform differences is not in
    # closed form): observed 1.986 within 0.062 (±0.1 had been stated)
    order, window = fitted_slope(1.0 / counts, errors)
    assert window < 0.25 and abs(order - 2) <= window, (order, window, errors)


def test_from_line_uses_exact_gradients(tmp_path):
    """from_line takes dθ/ds from eqs. 1 and 12; differencing the same samples converges to it at order 2."""
    vessel = lineanalog.examples.load("dog-aorta-fig6").vessels[0]
    omega = 200.0
    errors, counts = [], np.array([200, 400, 800, 1600])  # at 100 points: ratio 4.5, pre-asymptotic
    for n in counts:
        line = theory.solve_line(vessel, omega, s=np.linspace(0.0, vessel.length, n + 1))
        exact = AlongVessel.from_line(line)
        differenced = AlongVessel(s=line.s, length=vessel.length, omega=omega, pressure=line.pressure,
                                  velocity=line.velocity, reference_wave_speed=exact.reference_wave_speed)
        errors.append(np.max(np.abs(differenced.pressure_phase_velocity / exact.pressure_phase_velocity - 1)))
    # the worst point is the one-sided difference at x = −l, whose h³ term still shows: ratios 4.4, 4.2, 4.1, … → 4;
    # the window is the fit's own, over four counts (three had been used, with [1.9, 2.2] stated): observed 2.081
    # within 0.126
    order, window = fitted_slope(1.0 / counts, errors)
    assert window < 0.25 and abs(order - 2) <= window, (order, window, errors)


@pytest.mark.parametrize("shape", ["T", "pi"])
def test_from_solution_matches_from_line_at_second_order(shape):
    """The same class built from the network converges to the one built from the reference solver, at order 2 in
    all four quantities — a_v included, whose slope is taken on the flow samples' own grid (for T cells,
    differencing flows interpolated to the pressure nodes would be first order at the ends)."""
    network = lineanalog.examples.load("fig5-tube")
    vessel = network.vessels[0]
    omega = np.array([1.0, 100.0])  # ωl/c_r = 0.1 and 10
    # at 50 and 100 T cells the largest a_v error is inside the vessel, from 200 on next to its end (where the flow
    # samples' one-sided difference is): the maximum is one error's from 200 cells on (from 50, the fit of
    # a_v over 50-400 was 1.926 with a window of 0.033 about it, off 2 by more)
    counts = np.array([200, 400, 800, 1600])
    errors = {q: [] for q in ("pressure_ratio", "velocity_ratio", "pressure_phase_velocity",
                              "velocity_phase_velocity")}
    for n in counts:
        solution = lineanalog.solve(with_cells(network, n, shape), f=omega / (2 * np.pi))
        net = AlongVessel.from_solution(solution, "tube")
        ref = AlongVessel.from_line(theory.solve_line(vessel, omega, s=net.s))
        for q in errors:
            errors[q].append(np.max(np.abs(getattr(net, q) / getattr(ref, q) - 1)))
    for q, e in errors.items():  # the fit's own window (conftest.fitted_slope): 6e-4 to 0.079 (±0.15 had been stated)
        order, window = fitted_slope(1.0 / counts, e)
        assert window < 0.25 and abs(order - 2) <= window, (q, order, window, e)


def test_zero_frequency():
    """ω = 0: the ratios are defined (Table I's zero-frequency values hold exactly in the network, whose cell
    values are exact integrals); the phase velocities are NaN by design, λ_r is infinite."""
    network = lineanalog.examples.load("fig5-tube")
    along = AlongVessel.from_solution(lineanalog.solve(network, f=[0.0]), "tube")
    vessel = network.vessels[0]
    zero = theory.table_one(vessel, along.s, "zero")
    # the network's 0 Hz solve: its pressures and flows within solve_agreement_bound of exact (2 m ε κ₁), twice
    # in a ratio: 1e-13 (observed exact; 1e-12 had been stated)
    solution = lineanalog.solve(network, f=[0.0])
    bound = 2 * solve_agreement_bound(solution)
    np.testing.assert_allclose(along.pressure_ratio[0], zero.pressure_ratio, rtol=bound)
    np.testing.assert_allclose(along.velocity_ratio[0], zero.velocity_ratio, rtol=bound)
    assert np.all(np.isnan(along.pressure_phase_velocity)) and np.isinf(along.reference_wavelength[0])


def test_samples_must_end_at_the_reference_end():
    line = theory.solve_line(LINE, 3.0, s=np.linspace(0.0, 0.4, 11))
    with pytest.raises(LineanalogError, match="distal end"):
        AlongVessel.from_line(line)
    with pytest.raises(LineanalogError, match="three"):
        phase_gradient(np.ones((1, 2)), np.array([0.0, 1.0]))
