"""Profiles and cell integrals: total inertance and compliance are exact for any cell count (Table I's zero-frequency
limits depend on them)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog.circuit.cells import build_circuit
from lineanalog.model import profiles as pr
from lineanalog.model.network import Discretisation

EPS = np.finfo(float).eps


def test_exponential_inverse_integral_is_exact():
    p = pr.Exponential(2.0, 0.5, 3.0)
    rate = np.log(0.25) / 3.0
    a, b = np.array([0.0, 1.0]), np.array([1.0, 3.0])
    exact = (np.exp(-rate * a) - np.exp(-rate * b)) / (2.0 * rate)
    # 10-point Gauss-Legendre on an entire function over a short interval: its error (b − a)^21 f^(20) / … is below
    # 1e-20, so rounding only, a weighted sum of 10 terms: 16ε (the former 1e-14 was 45ε)
    np.testing.assert_allclose(p.integrate_inverse(a, b), exact, rtol=16 * EPS)


def test_linear_table_integral_splits_at_the_kinks():
    table = pr.Table((0.0, 1.0, 3.0), (1.0, 2.0, 2.0), "linear", 3.0)
    # ∫ ds / v: ln(2) over [0, 1] (v = 1 + s) plus 2/2 over [1, 3]
    # 10-point Gauss-Legendre on each kink-free piece: on [0, 1], 1/(1 + s) has its pole at t = −3 of the mapped
    # interval, so the error falls like ρ^(−20), ρ = 3 + √8: 5e-16; with the rounding of the sums, 16ε in all
    assert table.integrate_inverse(0.0, 3.0)[0] == pytest.approx(np.log(2.0) + 1.0, rel=16 * EPS, abs=0)


def test_table_integrals_split_every_interval_at_the_kinks_inside_it():
    """Many intervals at once, with 0, 1 or many kinks inside, ends exactly on kinks, and reversed: ∫ v ds of a
    piecewise-linear table is exact (the trapezoid rule between the kinks), and Gauss-Legendre is exact on each
    linear piece, so only rounding separates them.  Intervals not cut at their kinks are off
    by up to 6e-7 here (as the reversed ones were, before they too were cut)."""
    rng = np.random.default_rng(7)
    positions = np.concatenate(([0.0], np.sort(rng.uniform(0.0, 10.0, 15)), [10.0]))
    values = rng.uniform(1.0, 3.0, positions.size)
    table = pr.Table(tuple(positions), tuple(values), "linear", 10.0)
    cumulative = np.concatenate(([0.0], np.cumsum(np.diff(positions) * 0.5 * (values[1:] + values[:-1]))))

    def exact(x):  # ∫_0^x v ds
        i = np.clip(np.searchsorted(positions, x, side="right") - 1, 0, positions.size - 2)
        return cumulative[i] + (x - positions[i]) * 0.5 * (values[i] + np.interp(x, positions, values))

    a = np.concatenate((rng.uniform(0, 10, 40), positions[3:6], [0.0, 2.0]))
    b = np.concatenate((rng.uniform(0, 10, 40), positions[9:12], [10.0, 2.0]))  # some reversed, one empty
    integral = table.integrate(table.evaluate, a, b)
    # rounding only: per piece a 10-point Gauss sum (16ε of it) against a trapezoid, summed over up to n pieces of
    # the table ((n − 1)ε of the total): (16 + n)ε of ∫|v| over the table, 650ε here (measured 32ε; rtol=1e-14
    # with atol=1e-14 had been set)
    scale = (16 + positions.size) * EPS * float(np.sum(np.diff(positions) * 0.5 * np.abs(values[1:] + values[:-1])))
    np.testing.assert_allclose(integral, exact(b) - exact(a), rtol=0, atol=scale)


def test_pchip_table_does_not_overshoot():
    table = pr.Table((0.0, 1.0, 2.0, 3.0), (1.0, 1.0, 3.0, 3.0), "pchip", 3.0)
    s = np.linspace(0, 3, 301)
    assert np.all(table(s) >= 1.0 - 1e-15) and np.all(table(s) <= 3.0 + 1e-15)


def test_polynomial_from_either_end():
    from_proximal = pr.Polynomial(2.0, (1.0, 0.5), "s", 4.0, 4.0)
    from_distal = pr.Polynomial(3.0, (1.0, 0.5), "x", 4.0, 4.0)  # 3 (1 + 0.5 (s - 4)/4)
    # 2 (1 + 0.5 · 1) and 3 (1 + 0.5 (s − 4)/4): a few roundings of exact binary fractions (observed exact)
    assert from_proximal(4.0) == pytest.approx(3.0, rel=4 * EPS, abs=0)
    assert from_distal(0.0) == pytest.approx(1.5, rel=4 * EPS, abs=0)
    assert from_distal(4.0) == pytest.approx(3.0, rel=4 * EPS, abs=0)


@pytest.mark.parametrize("shape", ["T", "pi", "gamma", "exact"])
@pytest.mark.parametrize("cells", [1, 3, 17])
def test_cell_totals_are_the_vessel_integrals(shape, cells):
    network = lineanalog.examples.load("dog-aorta-fig6")
    rule = Discretisation(shape=shape, cells=cells, cells_per_wavelength=None)
    circuit = build_circuit(dataclasses.replace(network, discretisation=rule, check_on_init=False), 1.0)
    vessel = network.vessels[0]
    # the cells partition the vessel and each cell's integral is its quadrature to rounding (a weighted sum of
    # 10 points, 16ε), then n cells are summed ((n − 1)ε): (16 + n)ε.  abs=0: the compliance, 3.7e-9 m⁴/N,
    # had passed within approx's default abs of 1e-12 (270 times itself) whatever the cells held
    bound = (16 + cells) * EPS
    assert circuit.cell_inertance.sum() == pytest.approx(float(vessel.inertance()[0]), rel=bound, abs=0)
    assert circuit.cell_compliance.sum() == pytest.approx(float(vessel.compliance()[0]), rel=bound, abs=0)
    # the branch and node maps distribute each cell's series and shunt values completely: shares w and 1 − w,
    # their sum off by an ulp or two
    np.testing.assert_allclose(np.asarray(circuit.series_map.sum(axis=0)).ravel()[: circuit.n_cells], 1.0,
                               rtol=2 * EPS)
    np.testing.assert_allclose(np.asarray(circuit.shunt_map.sum(axis=0)).ravel(), 1.0, rtol=2 * EPS)


def test_wall_laws():
    from lineanalog.model.vessel import stiffness_from_wall

    area, rho, modulus, thickness = 2e-4, 1050.0, 4e5, 1e-3
    radius = np.sqrt(area / np.pi)
    mk = stiffness_from_wall("moens-korteweg", modulus, thickness, area)
    twi = stiffness_from_wall("thin-wall-incompressible", modulus, thickness, area)
    # each side a handful of products, a quotient and a root (√ halves the relative error): 8ε
    assert np.sqrt(area * mk / rho) == pytest.approx(np.sqrt(modulus * thickness / (2 * rho * radius)),
                                                     rel=8 * EPS, abs=0)
    assert np.sqrt(area * twi / rho) == pytest.approx(np.sqrt(2 * modulus * thickness / (3 * rho * radius)),
                                                      rel=8 * EPS, abs=0)
    # the netlist's wall form must give the same stiffness as the function
    text = lineanalog.model.schema.EXAMPLES[5][1]
    vessel = lineanalog.parse_netlist(text).vessel("walled")
    expected = stiffness_from_wall("thin-wall-incompressible", 4e5, 1e-3, 0.5e-4)
    # the same function of the same inputs after a unit conversion of each (one rounding each, three inputs): 8ε
    assert float(vessel.stiffness(0.0)) == pytest.approx(expected, rel=8 * EPS, abs=0)
