"""Closed-form cell integrals (profiles.PowerForm, Exponential) against the adaptive Gauss-Legendre quadrature.

Bound: the closed forms take ~10 correctly rounded operations (log1p, expm1, a power, products), so they are within
~5 ε of the integral; the quadrature stops where the whole and the halves agree to ``_AGREEMENT`` = 4e-15 (about 18
ε) and its sum over ≤ 2^12 pieces adds ≤ 12 ε.  The two agree to ~35 ε ≈ 8e-15; the bound 1e-14 is the issue's.
"""

from pathlib import Path

import numpy as np
import pytest

from lineanalog.circuit.cells import build_circuit
from lineanalog.io.netlist import read_netlist
from lineanalog.model import profiles
from lineanalog.model.profiles import Constant, Exponential, Linear, Power, Product, gauss_legendre_integral

BOUND = 1e-14
LENGTH = 0.2
ROOT = Path(__file__).resolve().parents[2]


def _intervals():
    """Cells from 1e-6 of the vessel to the whole of it, forwards and one reversed."""
    edges = [np.linspace(0.0, LENGTH, n + 1) for n in (1, 7, 1000)]
    a = np.concatenate([e[:-1] for e in edges] + [[0.3 * LENGTH, LENGTH * (1 - 1e-6)]])
    b = np.concatenate([e[1:] for e in edges] + [[0.1 * LENGTH, LENGTH]])
    return a, b


def _quadrature(function, a, b):
    lower, upper = np.minimum(a, b), np.maximum(a, b)
    return np.where(a > b, -1.0, 1.0) * gauss_legendre_integral(function, lower, upper)


RADII = [(0.012, 0.003), (0.01, 0.01 * (1 - 1e-9)), (0.004, 0.011), (0.008, 0.008)]  # 4:1, 1e-9, widening, uniform


@pytest.mark.parametrize("proximal, distal", RADII)
def test_powers_of_a_tapered_radius_integrate_in_closed_form(proximal, distal):
    radius = Linear(proximal, distal, LENGTH)
    area = Power(radius, 2.0, np.pi)
    stiffness = Product(((Constant(2.0e5, LENGTH), 1.0), (Constant(1.3, LENGTH), 1.0), (area, -1.5)), 0.7, LENGTH)
    a, b = _intervals()
    for profile in (radius, area, stiffness):
        assert profile.power_form() is not None  # the closed form is taken, not the quadrature
        closed = profile.integrate_inverse(a, b)
        reference = _quadrature(lambda s, p=profile: 1.0 / p.evaluate(s), a, b)
        assert np.max(np.abs(closed / reference - 1)) <= BOUND
    for exponent in (-2.0, -0.5, 0.5, -1.0 / 1.0):  # Poiseuille's A^-2, a slowness, a square root, the log case
        form = area.power_form().raised(exponent)
        reference = _quadrature(lambda s, e=exponent: area.evaluate(s) ** e, a, b)
        assert np.max(np.abs(form.integral(a, b) / reference - 1)) <= BOUND


@pytest.mark.parametrize("proximal, distal", [(3.0, 1.0), (1.0, 1.0 + 1e-9), (0.5, 4.0)])
def test_exponential_profiles_integrate_in_closed_form(proximal, distal):
    profile = Exponential(proximal, distal, LENGTH)
    a, b = _intervals()
    reference = _quadrature(lambda s: 1.0 / profile.evaluate(s), a, b)
    assert np.max(np.abs(profile.integrate_inverse(a, b) / reference - 1)) <= BOUND


def test_two_different_lines_fall_back_to_quadrature():
    area = Power(Linear(0.01, 0.005, LENGTH), 2.0, np.pi)
    product = Product(((area, 1.0), (Linear(2.0, 3.0, LENGTH), 1.0)), 1.0, LENGTH)
    assert product.power_form() is None
    a, b = _intervals()
    reference = _quadrature(lambda s: 1.0 / product.evaluate(s), a, b)
    assert np.max(np.abs(product.integrate_inverse(a, b) / reference - 1)) <= BOUND


@pytest.mark.parametrize("name", ["literature/stergiopulos1992/stergiopulos1992-55.toml",
                                  "literature/charlton2019/pwdb-baseline.toml", "basic/bifurcation.toml"])
def test_bundled_circuits_equal_the_quadrature_ones(name, monkeypatch):
    """Every cell inertance, compliance and resistance of a bundled tree, and its cell counts (the transit time
    sets them), as the quadrature gave them: the closed forms change the arithmetic, not the circuit."""
    network = read_netlist(ROOT / "netlists" / name)
    closed = build_circuit(network, warn_cutoff=False)
    monkeypatch.setattr(profiles.Product, "power_form", lambda self: None)
    monkeypatch.setattr(profiles.Linear, "power_form", lambda self: None)
    quadrature = build_circuit(network, warn_cutoff=False)
    assert np.array_equal(closed.cell_vessel, quadrature.cell_vessel)
    for values in ("cell_inertance", "cell_compliance", "cell_resistance"):
        a, b = getattr(closed, values), getattr(quadrature, values)
        assert np.all(np.abs(a - b) <= BOUND * np.abs(b)), values  # zero (inviscid) resistances equal exactly


@pytest.mark.parametrize("seed", range(6))
def test_the_pchip_tables_equal_scipys(seed):
    """The tables' own monotone cubic (profiles._pchip_coefficients) against scipy's PchipInterpolator.  The two
    form the same derivatives and coefficients in a different order of operations: each derivative within ~3 ulps,
    the Hermite coefficients then within ~4 ulps of |Δy|, and Horner's four operations add 4 — within 16 ε of
    max |y| everywhere, the bound."""
    from scipy.interpolate import PchipInterpolator

    rng = np.random.default_rng(seed)
    n = [2, 3, 5, 11, 11, 40][seed]
    positions = np.concatenate([[0.0], np.sort(rng.uniform(0, LENGTH, n - 2)), [LENGTH]])
    values = [rng.uniform(1.0, 5.0, n),                        # no order
              np.sort(rng.uniform(1.0, 5.0, n)),               # monotone
              np.r_[np.full(n // 2, 2.0), rng.uniform(1, 3, n - n // 2)],  # a flat stretch (zero slopes)
              5.8 + 1e-9 * np.arange(n),                       # nearly constant, as PWDB's wave-speed tables
              np.sort(rng.uniform(1.0, 5.0, n))[::-1],         # decreasing
              rng.uniform(1.0, 5.0, n)][seed]
    table = profiles.Table(tuple(positions), tuple(values), "pchip", LENGTH)
    s = np.concatenate([np.linspace(0.0, LENGTH, 2001), positions])
    reference = PchipInterpolator(positions, values)(s)
    assert np.max(np.abs(table(s) - reference)) <= 16 * np.finfo(float).eps * np.max(np.abs(values))
