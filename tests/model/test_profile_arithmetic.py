"""Profile arithmetic: scaling keeps the kind (so a scaled profile writes to a netlist exactly), sums and products
evaluate and integrate as the pointwise operation, and the positivity checks keep their meaning.

Tolerances: ``U`` is the unit roundoff 2**-53.  A profile's value is a handful (at most 8) of rounded operations on
values of one sign whose condition (Σ|terms| / |result|) is at most 4 here, so two ways of computing the same value
agree to 8·4·2 U ≈ 7e-15 relative; 1e-14 is used where that is the bound."""

from __future__ import annotations

import numpy as np
import pytest

from lineanalog.model import profiles as pr

U = 2.0**-53
L = 0.4
S = np.linspace(0.0, L, 41)
KINDS = [
    pr.Constant(2.5, L),
    pr.Linear(1.0, 3.0, L),
    pr.Exponential(2.0, 0.5, L),
    pr.Polynomial(1.5, (1.0, -0.5, 0.25), "x", 0.36, L),
    pr.Table((0.0, 0.1, 0.4), (1.0, 2.0, 1.5), "linear", L),
    pr.Table((0.0, 0.1, 0.25, 0.4), (1.0, 2.0, 1.2, 1.5), "pchip", L),
]
IDS = ["constant", "linear", "exponential", "polynomial", "table", "pchip"]


@pytest.mark.parametrize("profile", KINDS, ids=IDS)
def test_scaling_keeps_the_kind_and_scales_the_values(profile):
    for k in (3.0, 0.125, -2.0, 1.5e-7):
        for scaled in (k * profile, profile * k, profile.scaled(k), np.float64(k) * profile):
            assert type(scaled) is type(profile)
            # 1e-14: the value of the scaled profile against k times the value (rounding, see the module notes)
            np.testing.assert_allclose(scaled(S), k * profile(S), rtol=1e-14)
        divided = profile / k
        assert type(divided) is type(profile)
        np.testing.assert_allclose(divided(S), profile(S) / k, rtol=1e-14)  # as above (module notes); measured 2.1 U


def test_a_scaled_profile_stores_the_scaled_numbers_exactly():
    """One multiplication (division) per stored number, nothing else: what a netlist writer writes."""
    assert pr.Linear(1.0, 3.0, L) * 0.1 == pr.Linear(1.0 * 0.1, 3.0 * 0.1, L)
    assert pr.Linear(1.0, 3.0, L) / 3.0 == pr.Linear(1.0 / 3.0, 3.0 / 3.0, L)
    assert pr.Constant(2.5, L) * 7 == pr.Constant(17.5, L)
    assert pr.Polynomial(1.5, (1.0, 2.0), "s", L, L) * 2.0 == pr.Polynomial(3.0, (1.0, 2.0), "s", L, L)
    table = pr.Table((0.0, 0.4), (1.0, 3.0), "pchip", L) * 0.3
    assert table.values == (1.0 * 0.3, 3.0 * 0.3) and table.positions == (0.0, 0.4)
    product = pr.Power(pr.Linear(1.0, 2.0, L), 2.0, np.pi) * 1.5
    assert isinstance(product, pr.Product) and product.factor == np.pi * 1.5
    assert product.factors == ((pr.Linear(1.0, 2.0, L), 2.0),)


@pytest.mark.parametrize("profile", KINDS, ids=IDS)
def test_adding_a_number(profile):
    shifted = profile + 0.75
    assert type(shifted) is (pr.Sum if isinstance(profile, pr.Exponential) else type(profile))
    np.testing.assert_allclose(shifted(S), profile(S) + 0.75, rtol=1e-14)  # rounding (module notes)
    np.testing.assert_allclose((0.75 + profile)(S), profile(S) + 0.75, rtol=1e-14)
    # values 0.75-3 here, so p - 0.5 and 5 - p have condition <= 4 (the module notes' bound); measured <= 2.5 U
    np.testing.assert_allclose((profile - 0.5)(S), profile(S) - 0.5, rtol=1e-14)
    np.testing.assert_allclose((5.0 - profile)(S), 5.0 - profile(S), rtol=1e-14)  # as the line above


def test_sums_of_two_profiles_keep_a_kind_where_one_holds_them():
    a, b = pr.Linear(1.0, 3.0, L), pr.Linear(0.5, 0.25, L)
    assert a + b == pr.Linear(1.5, 3.25, L)
    p = pr.Polynomial(2.0, (1.0, 0.5), "s", 0.2, L) + pr.Polynomial(1.0, (0.0, 0.0, 1.0), "s", 0.2, L)
    assert isinstance(p, pr.Polynomial)
    u = S / 0.2
    np.testing.assert_allclose(p(S), 2.0 * (1 + 0.5 * u) + u**2, rtol=1e-14)  # rounding (module notes)
    t1 = pr.Table((0.0, 0.2, 0.4), (1.0, 2.0, 3.0), "linear", L)
    t2 = pr.Table((0.0, 0.2, 0.4), (0.5, 0.5, 1.0), "linear", L)
    assert t1 + t2 == pr.Table((0.0, 0.2, 0.4), (1.5, 2.5, 4.0), "linear", L)
    mixed = pr.Exponential(1.0, 2.0, L) + a
    assert isinstance(mixed, pr.Sum)
    np.testing.assert_allclose(mixed(S), pr.Exponential(1.0, 2.0, L)(S) + a(S), rtol=1e-14)  # module notes; meas. 0
    assert isinstance(pr.Constant(1.0, L) + a, pr.Linear)


def test_a_sum_integrates_as_its_closed_form():
    """Two exponentials of the same ratio add to an exponential of the summed ends, whose ∫ v ds and ∫ ds / v are
    known in closed form; the Sum is integrated by Gauss-Legendre on an entire function, to rounding: 10 nodes,
    each value a few operations, condition 1 (positive terms): 1e-14 as in the module notes."""
    e1, e2 = pr.Exponential(2.0, 0.5, L), pr.Exponential(1.0, 0.25, L)
    total = e1 + e2
    assert isinstance(total, pr.Sum)
    rate = np.log(0.25) / L
    a, b = np.array([0.0, 0.1]), np.array([0.1, 0.4])
    # quadrature: 10 positive terms of ~5 roundings + 9 adds ≈ 20 U; the closed form: two exps' ulps (2 U) times the
    # cancellation (1 + e^{-0.35}) / (1 - e^{-0.35}) = 5.8, + 3 more, ≈ 15 U: 35 U = 3.9e-15; measured 2.5 U and
    # 3.0 U; 1e-14 leaves 2.5x
    np.testing.assert_allclose(total.integrate(total.evaluate, a, b),
                               3.0 * (np.exp(rate * b) - np.exp(rate * a)) / rate, rtol=1e-14)
    np.testing.assert_allclose(total.integrate_inverse(a, b),  # as the line above
                               (np.exp(-rate * a) - np.exp(-rate * b)) / (3.0 * rate), rtol=1e-14)
    table_sum = pr.Table((0.0, 0.1, 0.4), (1.0, 2.0, 2.0), "linear", L) + pr.Exponential(1.0, 1.0, L)
    assert isinstance(table_sum, pr.Sum)
    np.testing.assert_array_equal(table_sum.breakpoints(), [0.1])  # the table's kink is kept


def test_products_quotients_and_powers():
    a, b = pr.Linear(1.0, 3.0, L), pr.Exponential(2.0, 0.5, L)
    for combined, expected in ((a * b, a(S) * b(S)), (a / b, a(S) / b(S)), (2.0 / a, 2.0 / a(S)),
                               (a**1.5, a(S) ** 1.5), (a * a, a(S) ** 2)):
        assert isinstance(combined, pr.Product)
        np.testing.assert_allclose(combined(S), expected, rtol=1e-14)  # rounding (module notes)
    assert (a * a).factors == ((a, 2.0),)  # p * p is one factor squared
    assert a / a == pr.Constant(1.0, L)
    assert isinstance(a * pr.Constant(2.0, L), pr.Linear)


def test_positivity_checks_keep_their_meaning():
    assert (-pr.Linear(1.0, 2.0, L)).minimum() == (-2.0, L)
    assert (-pr.Table((0.0, 0.4), (1.0, 3.0), "pchip", L)).minimum() == (-3.0, L)
    assert not (-pr.Polynomial(1.0, (1.0, 0.5), "s", L, L)).minimum()[0] > 0
    assert not (-pr.Exponential(1.0, 2.0, L)).minimum()[0] > 0
    positive = pr.Exponential(1.0, 2.0, L) + pr.Linear(0.5, 0.25, L)
    low, at = positive.minimum()
    assert low == pytest.approx(1.5, rel=1e-15) and at == 0.0  # both terms' minima at s = 0; a sample there
    assert not (pr.Exponential(1.0, 2.0, L) - 3.0).minimum()[0] > 0
    # 2 * 2^t - 3.5^t stays positive on [0, 1] (1 at t = 0, 0.5 at t = 1), but the terms' minima, 2 and -3.5, do not
    # prove it: the sum is reported as not positive, on the safe side
    unproven = pr.Exponential(2.0, 4.0, L) - pr.Exponential(1.0, 3.5, L)
    assert np.all(unproven(S) > 0)
    # 2 + (-3.5): the terms' end values, each 1-2 roundings (a power at the end) from exact: 4 U; measured exactly
    # -1.5; was approx's default rel=1e-6
    assert unproven.minimum()[0] == pytest.approx(-1.5, rel=4 * U, abs=0)


@pytest.mark.parametrize("profile", KINDS + [pr.Power(KINDS[1], 2.0, np.pi), KINDS[2] + KINDS[4]],
                         ids=IDS + ["product", "sum"])
def test_stretching_keeps_the_values_at_each_fraction(profile):
    longer = profile.stretched(0.5)
    assert longer.length == 0.5 and type(longer) is type(profile)
    # the position s' = 0.5 s / 0.4 is one rounding off s scaled, and the values one evaluation: 1e-14 (module notes)
    np.testing.assert_allclose(longer(S * (0.5 / L)), profile(S), rtol=1e-14)
    assert profile.stretched(L) is profile
    if isinstance(profile, pr.Table):
        assert longer.positions[0] == 0.0 and longer.positions[-1] == 0.5


def test_the_polynomial_scale_follows_the_length_when_it_was_the_length():
    p = pr.Polynomial(1.0, (1.0, 1.0), "s", L, L).stretched(0.3)
    assert p.scale == 0.3
    q = pr.Polynomial(1.0, (1.0, 1.0), "x", 0.36, L).stretched(0.8)
    assert q.scale == 0.36 * 2


def test_bad_operands_are_refused():
    a = pr.Linear(1.0, 2.0, L)
    with pytest.raises(ValueError, match="different lengths"):
        a + pr.Linear(1.0, 2.0, 0.5)
    with pytest.raises(TypeError):
        a * "2"
    with pytest.raises(TypeError):
        a * True
    with pytest.raises(ZeroDivisionError):
        a / 0
    with pytest.raises(ValueError, match="finite"):
        a * float("nan")
    with pytest.raises(ValueError, match="positive"):
        a.stretched(0.0)
    assert pr.Exponential(1.0, 2.0, L) * 0 == pr.Constant(0.0, L)
