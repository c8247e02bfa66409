"""Sampling plans: the variants each plan makes, and the mapping of the unit interval onto each parameter's range or
distribution."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from lineanalog.errors import StudyError
from lineanalog.study import Parameter, Sampling
from lineanalog.study.sampling import sample


def test_grid_is_the_full_factorial_first_parameter_slowest():
    a = Parameter("a", values=(1.0, 2.0))
    b = Parameter("b", low=0.0, high=1.0, levels=3)
    values = sample([a, b], Sampling("grid"))
    assert values.tolist() == [[1, 0], [1, 0.5], [1, 1], [2, 0], [2, 0.5], [2, 1]]


def test_a_log_range_spaces_levels_geometrically():
    p = Parameter("k", low=0.5, high=2.0, scale="log", levels=3)
    np.testing.assert_allclose(p.grid(), [0.5, 1.0, 2.0], rtol=1e-15)  # exp(log 0.5 + u log 4): a few ulps


def test_latin_hypercube_puts_one_point_in_each_stratum_of_each_parameter():
    """n points: for every parameter, exactly one value in each of the n equal strata of its range (of its log for
    scale = "log"); a plain random sample of 20 almost surely fails this."""
    params = [Parameter("a", low=-1.0, high=3.0), Parameter("b", low=0.1, high=10.0, scale="log")]
    values = sample(params, Sampling("lhs", samples=20, seed=7))
    u_a = (values[:, 0] + 1.0) / 4.0
    u_b = np.log(values[:, 1] / 0.1) / np.log(100.0)
    for u in (u_a, u_b):
        assert sorted(np.floor(u * 20).astype(int).tolist()) == list(range(20))


def test_the_seed_decides_the_sample():
    params = [Parameter("a", low=0.0, high=1.0)]
    one = sample(params, Sampling("sobol", samples=8, seed=3))
    assert np.array_equal(one, sample(params, Sampling("sobol", samples=8, seed=3)))
    assert not np.array_equal(one, sample(params, Sampling("sobol", samples=8, seed=4)))


def test_saltelli_makes_n_times_d_plus_2_variants():
    params = [Parameter(n, low=0.0, high=1.0) for n in "abc"]
    assert sample(params, Sampling("saltelli", samples=16)).shape == (16 * 5, 3)
    assert sample(params, Sampling("saltelli", samples=16, second_order=True)).shape == (16 * 8, 3)


def test_distributions_map_the_unit_interval_through_their_quantiles():
    u = np.array([0.01, 0.25, 0.5, 0.9])
    normal = Parameter("n", distribution="normal", mean=2.0, sd=0.5)
    # the same scipy call on both sides: identical bits (measured 0); 1e-15 = 4.5 ε would allow a differently
    # rounded loc + scale x (condition <= 3.8 at u = 0.01: ~4 ε)
    np.testing.assert_allclose(normal.ppf(u), stats.norm.ppf(u, 2.0, 0.5), rtol=1e-15)
    truncated = Parameter("t", distribution="normal", mean=0.0, sd=1.0, low=0.0)
    x = truncated.ppf(np.linspace(0.001, 0.999, 50))
    assert np.all(x >= 0.0)
    # the median of a half-normal is Φ⁻¹(3/4); scipy's truncnorm to rounding of its own quantile function (1e-12)
    assert truncated.ppf(0.5) == pytest.approx(stats.norm.ppf(0.75), rel=1e-12)
    lognormal = Parameter("l", distribution="lognormal", median=3.0, sigma=0.2)
    assert lognormal.ppf(0.5) == pytest.approx(3.0, rel=1e-15)  # exp(log 3 + 0): 0.5 ε + exp's ulp; measured 1 ε
    # Φ(1)'s rounding through Φ⁻¹ (ε·Φ/φ = 3.5 ε) + Φ⁻¹'s own ~2 ε, × σ = 0.2, + log 3, the sum and exp: ~4 ε =
    # 9e-16; was rel=1e-12, too loose to fail (measured 0); 4e-15 leaves 4.5x
    assert lognormal.ppf(stats.norm.cdf(1.0)) == pytest.approx(3.0 * math.exp(0.2), rel=4e-15)


def test_rows_come_from_a_csv_with_units(tmp_path):
    (tmp_path / "rows.csv").write_text("# two variants\nr [dyn*s/cm^5],k\n1000,0.5\n2000,2\n")
    params = [Parameter("k", "vessel.parent.stiffness", low=0.1, high=10.0),
              Parameter("r", "termination.left-end.r2", low=0.0, high=1e9)]
    values = sample(params, Sampling("rows", file="rows.csv"), folder=tmp_path)
    assert values.tolist() == [[0.5, 1e8], [2.0, 2e8]]  # 1 dyn*s/cm^5 = 1e5 Pa*s/m^3


@pytest.mark.parametrize("sampling, field", [
    (Sampling("sobol", samples=12), "samples"),
    (Sampling("lhs"), "samples"),
    (Sampling("monte-carlo", samples=4), "method"),
    (Sampling("grid", second_order=True), "second_order"),
    (Sampling("rows"), "file"),
    (Sampling("grid", samples=4), "samples"),
    (Sampling("rows", samples=4, file="rows.csv"), "samples"),
])
def test_bad_sampling_names_the_field(sampling, field):
    with pytest.raises(StudyError) as caught:
        sample([Parameter("a", low=0.0, high=1.0)], sampling, source="s.toml")
    assert str(caught.value).startswith("s.toml: [sampling], field '" + field + "'")


@pytest.mark.parametrize("kwargs, field", [
    (dict(low=2.0, high=1.0), "low"),
    (dict(low=-1.0, high=1.0, scale="log"), "low"),
    (dict(distribution="normal", mean=1.0), "sd"),
    (dict(distribution="normal", mean=1.0, sd=-1.0), "sd"),
    (dict(distribution="lognormal", mean=1.0, sd=1.0), "mean"),
    (dict(distribution="gamma", low=0.0, high=1.0), "distribution"),
    (dict(low=0.0), "high"),
])
def test_a_parameter_that_cannot_be_sampled_names_its_field(kwargs, field):
    with pytest.raises(StudyError) as caught:
        Parameter("p", "vessel.x.stiffness", **kwargs)
    assert f"parameter 'p', field '{field}'" in str(caught.value)
