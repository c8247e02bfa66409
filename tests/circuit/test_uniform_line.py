"""Uniform line against the exact transmission-line formula: order of accuracy of each cell shape.

Z_in = Z0 (Z_L + j Z0 tan kl) / (Z0 + j Z_L tan kl), k = omega / c, Z0 = rho c / A0, with e^{+j omega t}.  For the
lossless uniform tube this is the paper's eqs. 23-26 with c/A0 constant, where they are exact.
"""

from __future__ import annotations

import numpy as np
import pytest

import lineanalog
from conftest import check_invariants, observed_order
from networks import discretisation_table, netlist, source_table, termination_table, uniform_tube, vessel_table

LENGTH, AREA, SPEED, RHO = 0.20, 1e-4, 5.0, 1050.0  # SI: 20 cm, 1 cm^2, 5 m/s
Z0 = RHO * SPEED / AREA
F = 7.3  # Hz: kl = 1.83 rad, away from the open and closed resonances (kl = pi/2, pi)


def tube(end: str, cells: int, shape: str) -> lineanalog.Network:
    return netlist(discretisation_table(shape=shape, cells=cells) + uniform_tube(end), frequencies=f"[{F}]")


def exact_input_impedance(end: str, f: float) -> complex:
    t = np.tan(2 * np.pi * f / SPEED * LENGTH)
    if end == "matched":
        return complex(Z0)
    if end == "open":
        return 1j * Z0 * t
    return Z0 / (1j * t)


@pytest.mark.parametrize("end", ["matched", "open", "closed"])
@pytest.mark.parametrize("shape, order", [("T", 2), ("pi", 2), ("gamma", 1)])
def test_observed_order(end, shape, order):
    # first-order cells need finer meshes before the leading term dominates (at 8 cells the Γ error is 70 %)
    cells = np.array([8, 16, 32, 64, 128]) * (1 if order == 2 else 4)
    exact = exact_input_impedance(end, F)
    errors = []
    for n in cells:
        solution = lineanalog.solve(tube(end, int(n), shape))
        check_invariants(solution)
        errors.append(abs(solution.input_impedance()[0] - exact) / abs(exact))
    measured = observed_order(1.0 / cells, errors)
    # +-0.15: from these meshes on the leading error term dominates; the next term shifts a 5-point fit by < 0.1.
    assert abs(measured - order) < 0.15, f"{shape}, {end}: observed order {measured:.3f}, errors {errors}"


@pytest.mark.parametrize("end", ["matched", "open", "closed"])
@pytest.mark.parametrize("cells", [1, 3, 7])
def test_exact_cell_equals_formula(end, cells):
    solution = lineanalog.solve(tube(end, cells, "exact"), f=[0.5, F, 23.0])
    check_invariants(solution)
    exact = np.array([exact_input_impedance(end, f) for f in solution.f])
    # 1e-10: the two-port is the formula itself; only rounding in sinh/tanh and the elimination remains.
    np.testing.assert_allclose(solution.input_impedance(), exact, rtol=1e-10)


def test_matched_tube_has_no_reflection():
    solution = lineanalog.solve(tube("matched", 1, "exact"), f=[2.0, 9.0])
    forward, backward = solution.forward_backward("tube", np.linspace(0, LENGTH, 5))
    # 1e-12 of the forward wave: exact cells on a uniform line, so only rounding separates P- from zero.
    assert np.max(np.abs(backward)) < 1e-12 * np.max(np.abs(forward))
    # the forward wave travels distally: its phase falls by omega l / c along the tube (e^{+j omega t})
    phase_drop = np.angle(forward[:, -1] / forward[:, 0])
    np.testing.assert_allclose(phase_drop, np.angle(np.exp(-2j * np.pi * solution.f * LENGTH / SPEED)), atol=1e-12)


def test_agrees_with_scikit_rf():
    """An independent implementation of the same transmission line: scikit-rf's DistributedCircuit medium.

    In the flow analogue a line with per-length L' = rho/A0 and C' = 1/E = A0/(rho c^2) is an electrical line; the
    input impedance with a load Z_L is scikit-rf's line terminated in that load (z0 of its ports set to Z0).
    """
    skrf = pytest.importorskip("skrf")
    f = np.array([0.5, 3.0, 7.3, 15.0])
    frequency = skrf.Frequency.from_f(f, unit="Hz")
    inertance, compliance = RHO / AREA, AREA / (RHO * SPEED**2)
    medium = skrf.media.DistributedCircuit(frequency, C=compliance, L=inertance, R=0.0, G=0.0, z0_port=Z0)
    load_impedance = 3.7 * Z0
    line = medium.line(LENGTH, unit="m")
    load = medium.load((load_impedance - Z0) / (load_impedance + Z0))
    reference = (line ** load).z[:, 0, 0]
    end = termination_table("out", "resistance", resistance=f"{load_impedance} Pa*s/m^3")
    network = netlist(vessel_table("tube", "in", "out", 20) + discretisation_table(shape="exact", cells=1) + end
                      + source_table("in"), frequencies="[1]")
    solution = lineanalog.solve(network, f=f)
    check_invariants(solution)
    # 1e-9: scikit-rf goes through S-parameters and back (a few conditioned complex divisions); both are exact
    # line theory, so only rounding differs.
    np.testing.assert_allclose(solution.input_impedance(), reference, rtol=1e-9)


def test_exact_cell_with_poiseuille_losses_matches_lossy_line_formula():
    """A lossy uniform line, exact cells: Z_in = Z_c coth(gamma l) for a closed end, Z_c = sqrt(z'/y')."""
    from lineanalog.physics.losses import poiseuille_resistance_per_length

    mu = 0.004  # Pa s (0.04 P in the CGS head of networks.netlist)
    solution = lineanalog.solve(netlist(discretisation_table(shape="exact", cells=2) + uniform_tube("closed"),
                                        frequencies="[0.5, 4, 11]", extra='[losses]\nviscous = "poiseuille"\n'))
    check_invariants(solution)
    omega = solution.omega
    z = poiseuille_resistance_per_length(AREA, mu) + 1j * omega * RHO / AREA
    y = 1j * omega * AREA / (RHO * SPEED**2)
    gamma, zc = np.sqrt(z * y), np.sqrt(z / y)
    # 1e-10: exact cells reproduce the lossy line exactly; rounding only.
    np.testing.assert_allclose(solution.input_impedance(), zc / np.tanh(gamma * LENGTH), rtol=1e-10)
