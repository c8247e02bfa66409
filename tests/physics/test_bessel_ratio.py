"""The compiled Womersley ratio (lineanalog.physics.bessel_ratio: Miller's backward recurrence below α = 30, Hankel's
expansion above) against scipy's AMOS Bessel functions, across its switch, and through the public loss function
against the direct Stokes solution."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import jve

from lineanalog.physics import losses
from networks import AREA, MU, RHO, omega_for_alpha, stokes_reference

pytest.importorskip("numba")
from lineanalog.physics.bessel_ratio import HANKEL_ALPHA_MIN, womersley_middle  # noqa: E402

J_THREE_HALVES = complex(-np.sqrt(0.5), np.sqrt(0.5))

# jve (AMOS) and the two methods here are each accurate to a few units in the last place of w: measured largest
# relative difference 1.5e-15 over 2e5 points of (1, 1e6].  4e-15 leaves room for other platforms' libm and is
# still far below any error that matters (a wrong term or a recurrence started too low gives 1e-13 or more).
AGREEMENT = 4e-15


def reference(alpha):
    lam = alpha * J_THREE_HALVES
    return -0.125j * alpha**2 * jve(0, lam) / jve(2, lam)


def test_the_compiled_ratio_equals_the_bessel_library_over_its_whole_range():
    alpha = np.geomspace(np.nextafter(1.0, 2.0), 1e6, 200_001)
    w = womersley_middle(alpha)
    assert np.max(np.abs(w / reference(alpha) - 1)) < AGREEMENT


def test_the_recurrence_needs_its_fifteen_extra_orders():
    """The backward recurrence's start, |Λ| + 15, is what makes it converge: started at |Λ| + 5 it is off by far
    more than the agreement above (the check is not vacuous)."""
    from lineanalog.physics import bessel_ratio

    alpha = np.linspace(1.5, 29.5, 57)
    miller = bessel_ratio._miller.py_func  # the plain Python function reads the module's constant when called
    assert np.max(np.abs(np.array([miller(a) for a in alpha]) / reference(alpha) - 1)) < AGREEMENT
    previous = bessel_ratio._MILLER_EXTRA
    try:
        bessel_ratio._MILLER_EXTRA = 5
        short = np.array([miller(a) for a in alpha])
    finally:
        bessel_ratio._MILLER_EXTRA = previous
    assert np.max(np.abs(short / reference(alpha) - 1)) > 100 * AGREEMENT


def test_the_ratio_is_smooth_across_the_switch_to_hankel():
    """Third differences on a grid straddling α = 30: a jump δ between the two methods would show up as δ in
    one of them.  Away from the switch (α = 25, 35) they are 1.7e-15 of |w| (rounding; the smooth part h³|w'''|
    is smaller), at it 1.1e-15: 1e-14 of |w| catches any jump above that, and the next check any above
    AGREEMENT."""
    h = 1e-3
    alpha = HANKEL_ALPHA_MIN + h * np.arange(-6, 7) + h / 2
    w = womersley_middle(alpha)
    d2 = w[2:] - 2 * w[1:-1] + w[:-2]
    # a third difference sums 1 + 3 + 3 + 1 = 8 values' rounding, each a few ulp (measured <= 4.0 ε against jve
    # here): 32 ε = 7.1e-15 of |w| with no jump; measured 4.9 ε = 1.1e-15; 1e-14 leaves 1.4x on that, 9x measured
    assert np.max(np.abs(np.diff(d2))) < 1e-14 * np.max(np.abs(w))
    below, at = womersley_middle(np.array([np.nextafter(HANKEL_ALPHA_MIN, 0.0), HANKEL_ALPHA_MIN]))
    assert abs(at / below - 1) < AGREEMENT


def test_the_public_function_uses_it_and_agrees_with_the_library_path(monkeypatch):
    alpha = np.geomspace(0.5, 2e6, 301)  # across all four branches
    omega = omega_for_alpha(alpha)
    compiled = losses.womersley_series_impedance_per_length(AREA, omega, RHO, MU)  # numba is loaded here
    monkeypatch.setenv("LINEANALOG_NO_NUMBA", "1")
    library = losses.womersley_series_impedance_per_length(AREA, omega, RHO, MU)
    assert not np.array_equal(compiled, library)  # the two paths really differ (in the last bits)
    assert np.max(np.abs(compiled / library - 1)) < AGREEMENT


@pytest.mark.parametrize("alpha", [1.3, 7.0, 29.0, 31.0])
def test_the_compiled_ratio_matches_the_direct_stokes_solution(alpha):
    # the Chebyshev collocation reference of test_losses is converged to ~1e-10 (checked there)
    assert abs(womersley_middle(np.array([alpha]))[0] / stokes_reference(alpha) - 1) < 1e-9


def test_a_non_finite_alpha_gives_nan_not_an_error():
    """NaN and ±inf give NaN, alone and inside a group of sixteen (−inf once passed the group's `α < 30` test
    and looped for ever on an undefined starting order, found in review)."""
    out = womersley_middle(np.array([np.nan, np.inf, 2.0]))
    assert np.all(np.isnan(out[:2])) and np.isfinite(out[2])
    for bad in (-np.inf, np.inf, np.nan):
        out = womersley_middle(np.r_[np.full(5, 2.0), bad, np.full(10, 3.0)])
        assert np.isnan(out[5]) and np.all(np.isfinite(np.delete(out, 5)))


def test_sixteen_values_at_a_time_give_each_value_bit_for_bit():
    """Groups of values below α = 30 are swept together (SIMD) from the group's largest start; each value must
    still be exactly what the one-value recurrence gives, whatever its neighbours: in random order, sorted,
    in groups that mix Miller and Hankel values or hold a NaN, and in a short last group."""
    import numba as nb

    from lineanalog.physics import bessel_ratio

    @nb.njit
    def one_at_a_time(alpha, out):
        for i in range(alpha.size):
            a = alpha[i]
            if not np.isfinite(a):
                out[i] = complex(np.nan, np.nan)
            else:
                out[i] = bessel_ratio._miller(a) if a < HANKEL_ALPHA_MIN else bessel_ratio._hankel(a)

    rng = np.random.default_rng(3)
    spread = rng.uniform(1.0 + 1e-12, HANKEL_ALPHA_MIN - 1e-12, 20_003)
    mixed = np.geomspace(1.5, 200.0, 20_003)
    mixed[::97] = np.nan
    for alpha in (spread, np.sort(spread), mixed):
        grouped = np.empty(alpha.size, dtype=complex)
        single = np.empty(alpha.size, dtype=complex)
        bessel_ratio._middle(alpha, grouped)
        one_at_a_time(alpha, single)
        np.testing.assert_array_equal(grouped, single)


def test_the_fused_viscous_corrections_equal_the_table_and_sparse_product():
    """The compiled path forms R_k φ into the branch corrections one frequency row at a time
    (bessel_ratio.add_viscous_corrections); it must equal the (frequencies × areas) table of
    losses.womersley_viscous_factor times the sparse map, over every branch of w (α from 0 through the series,
    Miller, Hankel and the boundary layer above 1e6), at ω = 0 and ω < 0, for two bloods.  The arithmetic is the
    same, so they agree bit for bit (1e-15 allows for a platform's libm)."""
    import scipy.sparse as sp

    from lineanalog.physics.bessel_ratio import add_viscous_corrections

    groups = [(RHO, MU, np.pi * np.geomspace(1e-5, 3e-2, 700) ** 2),
              (1060.0, 4.5e-3, np.pi * np.geomspace(3e-5, 1e-2, 300) ** 2)]
    n_areas = sum(areas.size for _, _, areas in groups)
    matrix = sp.random(2000, n_areas, density=0.002, random_state=3, format="csr") * 1e7
    omega = np.r_[0.0, np.geomspace(1e-4, 1e12, 60), -3.0]
    alpha = np.concatenate([losses.womersley_number(areas[None, :], omega[:, None], density, viscosity)
                            for density, viscosity, areas in groups], axis=1)
    assert alpha.min() == 0 and (alpha <= 1).any() and (alpha > 1e6).any()
    phi = np.concatenate([losses.womersley_viscous_factor(areas[None, :], omega[:, None], density, viscosity)
                          for density, viscosity, areas in groups], axis=1)
    expected = 1.0 + (matrix @ phi.T).T
    fused = add_viscous_corrections(omega, groups, matrix, np.ones((omega.size, 2000), dtype=complex))
    scale = np.max(np.abs(expected - 1.0), axis=1, keepdims=True)
    # the same <= 8 products a row (max of diff(indptr)) summed in the same order and added to 1: what is left is the
    # last rounding of 1 + Σ, <= 0.5 ulp of Σ (scale >= 5e7 here) plus a libm's ulp in φ: ~2 ε; measured
    # 0.75 ε = 1.7e-16; 1e-15 = 4.5 ε leaves 2x
    assert np.max(np.abs(fused - expected) / scale) <= 1e-15


# --- the Chebyshev series of φ = w − jα²/8 on (1, 128) (lineanalog.physics.womersley_table) ---------------------------

def _mpmath_factor(alpha):
    mp = pytest.importorskip("mpmath")
    with mp.workdps(40):
        z = mp.mpf(alpha) * mp.expjpi(mp.mpf(3) / 4)
        return complex((z * z / 8) * mp.besselj(0, z) / mp.besselj(2, z) - mp.mpc(0, 1) * mp.mpf(alpha) ** 2 / 8)


def test_the_chebyshev_factor_equals_40_digit_values_to_two_ulp():
    """The table was fitted to mpmath values; 400 fresh points of (1, 128), the edges of the bands and of pieces
    included, must agree to 4.4e-16 relative (2 ulp; the generator measured 2.25e-16 over 2001 points a piece for
    the Clenshaw sum, and the sum in powers that replaced it, whose a-priori bound is 2.9 ε (the test above),
    gives 0.95 ε over these points, as Clenshaw's did, and 1.00 ε over 3,250 others, as Clenshaw's: +, × only,
    so the same on any IEEE machine).  w − jα²/8 from Miller's w is shown alongside to lose a factor of about
    α/3 to the subtraction, which is why φ is fitted itself."""
    rng = np.random.default_rng(11)
    alpha = np.concatenate([rng.uniform(1.0, 128.0, 380), [1.0 + 2**-40, 2.0, 7.999999, 8.0, 8.000001, 31.9999,
                                                          32.0, 40.0, 127.99999, 5.5, 17.0, 100.0, 64.0, 96.0,
                                                          3.0, 4.0, 9.0, 10.0, 120.0, 126.0]])
    area = np.pi * (alpha / np.sqrt(RHO / MU)) ** 2
    # the α the function sees, back from the area, is 2 ε from α (measured); φ at that α is what the series owes
    # (comparing with φ at α instead had measured 1.61 ε = 3.6e-16 against the 2 ε bound, the round trip's share)
    alpha = losses.womersley_number(area, 1.0, RHO, MU)
    exact = np.array([_mpmath_factor(a) for a in alpha])
    fitted = losses.womersley_viscous_factor(area, 1.0, RHO, MU)
    # 2 ulp (docstring); measured 0.95 ε = 2.1e-16 at the α seen: 2x
    np.testing.assert_allclose(fitted, exact, rtol=2 * np.finfo(float).eps, atol=0)
    subtracted = losses._womersley_ratio(alpha) - 0.125j * alpha**2
    assert np.max(np.abs(subtracted - exact) / np.abs(exact)) > 4 * 4.4e-16  # the old form is visibly worse


def test_the_sums_in_powers_are_the_fitted_chebyshev_series_rounded_once():
    """losses.power_table converts each piece's Σ c_k T_k(x) to Σ a_j x^j in scaled integers; here the same
    conversion in exact rationals by another route (T_k from its closed form cos(k arccos x) expanded, via the
    binomial sum T_k = Σ_m C(k, 2m) x^{k−2m} (x² − 1)^m), each a_j rounded once: the same bits."""
    from fractions import Fraction
    from math import comb

    table = losses.chebyshev_table()
    powers = losses.power_table()
    n = table.shape[1]
    for piece in (0, 6, 7, 18, 19, 30):  # both ends of every band
        for part in range(2):
            exact = [Fraction(0)] * n
            for k in range(n):
                c = Fraction(float(table[piece, k, part]))
                for m in range(k // 2 + 1):  # C(k, 2m) x^{k−2m} (x² − 1)^m
                    for i in range(m + 1):  # (x² − 1)^m = Σ_i C(m, i) x^{2i} (−1)^{m−i}
                        exact[k - 2 * m + 2 * i] += c * comb(k, 2 * m) * comb(m, i) * (-1) ** (m - i)
            np.testing.assert_array_equal(powers[piece, :, part], [float(value) for value in exact])


def _sum_in_powers_bound():
    """A bound on |φ̂ − φ| / |φ| per piece for the sum in powers, to first order in u = ε/2 (each operation
    fl(a ∘ b) = (a ∘ b)(1 + δ), |δ| ≤ u), for each of the real and imaginary parts with |x| ≤ 1:

    * the evaluation (losses._powers_sum): x² carries ⟨1⟩ factors (1 + δ), x⁴ ⟨3⟩, x⁸ ⟨7⟩; following each
      coefficient through the pairs, Estrin's levels and the two Horner steps, a_0 collects ⟨1⟩, a_1 ⟨3⟩ and
      every a_j, j ≥ 2, at most ⟨20⟩ (a_15 x x⁴ x⁸: 2 + 3 + 7 + 2 levels × 2 + 2 + 2): u (|a_0| + 3|a_1| +
      20 Σ_{j≥2} |a_j|);
    * x = (2α − shift)/width rounds once (the rest is exact): p(x(1 + δ)) − p(x) ≈ δ x p'(x), u Σ j |a_j|;
    * each a_j rounded once from its exact value (power_table): u Σ |a_j|;
    * each c_k rounded once from its 40-digit value (tools/womersley_chebyshev.py): u Σ |c_k|;
    * the interpolant's own error, at most twice the series' tail beyond degree 15, which with the table's
      decay (|c_{k+1}|/|c_k| of the complex coefficients ≈ 1/10, at most 1/3 from degree 10 on in every piece)
      is below |c_15|.

    The parts are added and divided by |a_0| − Σ_{j≥1} |a_j| ≤ |p(x)| on [−1, 1]."""
    u = np.finfo(float).eps / 2
    table, powers = losses.chebyshev_table(), losses.power_table()
    j = np.arange(table.shape[1])
    bound = np.zeros(table.shape[0])
    for part in range(2):
        a, c = np.abs(powers[:, :, part]), np.abs(table[:, :, part])
        bound += u * (a[:, 0] + 3 * a[:, 1] + 20 * a[:, 2:].sum(axis=1) + (j * a).sum(axis=1) + a.sum(axis=1)
                      + c.sum(axis=1))
    fitted = np.abs(table[:, :, 0] + 1j * table[:, :, 1])
    assert np.all(fitted[:, 11:] <= fitted[:, 10:-1] / 3)  # the decay used above
    bound += fitted[:, 15]
    modulus = np.abs(powers[:, :, 0] + 1j * powers[:, :, 1])
    lower = modulus[:, 0] - modulus[:, 1:].sum(axis=1)
    assert np.all(lower > 0)
    return bound / lower, modulus.sum(axis=1) / lower


def test_the_sum_in_powers_has_a_bound_of_four_ulp_and_keeps_it_against_40_digit_values():
    """The a-priori bound (_sum_in_powers_bound) is at most 4 ε on every piece (2.9 ε at worst; the powers do
    not cancel: Σ |a_j| ≤ 1.25 |φ|, as losses.power_table states), and 300 fresh 40-digit values stay within
    their piece's bound (they are within 1 ε: test_the_chebyshev_factor_equals_40_digit_values_to_two_ulp)."""
    bound, spread = _sum_in_powers_bound()
    eps = np.finfo(float).eps
    assert np.max(bound) <= 4 * eps
    assert np.max(spread) <= 1.25
    rng = np.random.default_rng(29)
    alpha = np.concatenate([rng.uniform(1.0, 128.0, 280), np.arange(2.0, 9.0), [16.0, 31.99999, 32.0, 64.0,
                                                                               127.99999, 1.0 + 2**-40]])
    area = np.pi * (alpha / np.sqrt(RHO / MU)) ** 2
    alpha = losses.womersley_number(area, 1.0, RHO, MU)  # the α the function sees (see the next test)
    exact = np.array([_mpmath_factor(a) for a in alpha])
    fitted = losses.womersley_viscous_factor(area, 1.0, RHO, MU)
    piece, _ = losses.chebyshev_piece(alpha)
    assert np.all(np.abs(fitted - exact) <= bound[piece] * np.abs(exact))


def test_the_compiled_chebyshev_factor_is_the_numpy_one_bit_for_bit():
    """Sixteen lanes at a time, with one shared piece or lanes in different pieces, compiled or in numpy: the
    same arithmetic, so the same bits (a network's φ must not depend on which path or neighbours it had)."""
    from lineanalog.physics.bessel_ratio import womersley_factor_middle

    rng = np.random.default_rng(5)
    mixed = rng.uniform(1.0 + 1e-12, 128.0 - 1e-12, 40_000)  # neighbours in different pieces
    sorted_ = np.sort(mixed)  # mostly one piece per group of sixteen
    for alpha in (mixed, sorted_, sorted_[:17], mixed[:3]):
        np.testing.assert_array_equal(womersley_factor_middle(alpha), losses._womersley_chebyshev_factor(alpha))


def test_the_sum_in_powers_has_one_definition_for_both_paths():
    """The compiled sum is numba's compilation of the numpy path's own function (not a copy that could drift), and
    it gives that function's bits for one value as the numpy form does for a column of them."""
    from lineanalog.physics import bessel_ratio

    assert bessel_ratio._powers_sum.py_func is losses._powers_sum
    table = losses.power_table()
    x = np.array([-1.0, -0.3, 0.0, 0.7, 1.0])
    x2 = x * x
    x4 = x2 * x2
    x8 = x4 * x4
    for piece in (0, 13, table.shape[0] - 1):
        column = losses._powers_sum(table[piece, :, 1][:, None], x, x2, x4, x8)  # (16, 1) against x (5,)
        one = [bessel_ratio._powers_sum(table[piece, :, 1], x[i], x2[i], x4[i], x8[i]) for i in range(x.size)]
        np.testing.assert_array_equal(column, one)


def test_the_piece_formulas_match_the_tables_bands():
    """Both piece functions hard-code the bands for speed; a table regenerated with other bands must fail here,
    not give wrong φ silently."""
    from lineanalog.physics import bessel_ratio, womersley_table

    assert womersley_table.BANDS == ((1, 1, 7), (8, 2, 12), (32, 8, 12))
    start, width, count = womersley_table.BANDS[-1]
    assert losses.CHEBYSHEV_ALPHA_MAX == bessel_ratio.CHEBYSHEV_ALPHA_MAX == start + width * count
    assert len(womersley_table.COEFFICIENTS) == sum(n for _, _, n in womersley_table.BANDS)
    lows = np.array([s + w * i for s, w, n in womersley_table.BANDS for i in range(n)], dtype=float)
    piece, x = losses.chebyshev_piece(lows)
    np.testing.assert_array_equal(piece, np.arange(lows.size))
    np.testing.assert_array_equal(x, -1.0)


def test_the_factor_row_gives_each_value_whatever_its_neighbours():
    """bessel_ratio._factor_row sums each run of neighbours in one Chebyshev piece with that piece's coefficients
    held (SIMD over the run); a value must come out the same in any order and next to any neighbours: runs cut
    by the piece edges (α = low exactly), by α = 1 (the series' own, which is not fitted) and 128, by NaN, by
    values of the other branches, and runs of one.  Its arithmetic is the numpy forms' in their order (x scaled
    by 1/width, exact for the widths 1, 2, 8), so the bits are theirs (above α = 1e6 within 2 ulp)."""
    from lineanalog.physics import bessel_ratio

    rng = np.random.default_rng(17)
    edges = np.array([1.0, 2.0, 7.0, 8.0, 10.0, 30.0, 32.0, 40.0, 120.0, 128.0])
    values = np.concatenate([rng.uniform(1.0, 128.0, 3000), edges, np.nextafter(edges, 0.0),
                             np.nextafter(edges, 200.0), [0.0, 0.3, 1e3, 1e6, 2e6, 1e9, np.nan]])
    fitted = (values > 1.0) & (values < 128.0)
    expected = np.empty(values.size, dtype=complex)
    expected[fitted] = losses._womersley_chebyshev_factor(values[fitted])
    rest = values[~fitted]
    expected[~fitted] = losses._womersley_ratio(rest) - 0.125j * rest * rest
    real, imaginary = bessel_ratio._chebyshev_parts()
    for order in (np.arange(values.size), np.argsort(values), rng.permutation(values.size)):
        alpha = np.ascontiguousarray(values[order])
        out_r, out_i = np.empty(alpha.size), np.empty(alpha.size)
        bessel_ratio._factor_row(alpha, losses._SERIES_COEFFICIENTS, real, imaginary, out_r, out_i)
        got, want = out_r + 1j * out_i, expected[order]
        layer = alpha > 1e6  # the boundary layer: (jα²/8)·(1 + ...) multiplied out in another order than numpy's
        np.testing.assert_array_equal(got[~layer], want[~layer])
        # two complex products rounded differently: ≤ 2 ulp of each part (measured 1 ulp at α = 1e9)
        np.testing.assert_allclose(got[layer], want[layer], rtol=2 * np.finfo(float).eps, atol=0)


def test_the_corrections_are_the_same_written_or_added_on_one_thread_or_two():
    """add_viscous_corrections writes every row with ``assign`` (rows with no term become 0) and adds without it
    (rows with no term left as they were); blocks of VISCOUS_LANES frequencies, a short last block and the
    split between threads (by whole blocks) must not change a bit: each value is the same sum in the same
    order."""
    import scipy.sparse as sp

    from lineanalog.physics import bessel_ratio

    groups = [(RHO, MU, np.pi * np.geomspace(1e-4, 2e-2, 300) ** 2)]
    matrix = sp.random(500, 300, density=0.004, random_state=8, format="csr") * 1e6
    empty_rows = np.diff(matrix.indptr) == 0
    assert empty_rows.any()
    omega = np.r_[0.0, np.linspace(0.5, 150.0, 9 * bessel_ratio.VISCOUS_LANES + 5)]
    start = np.full((omega.size, 500), 2.0 + 3.0j)
    added = bessel_ratio.add_viscous_corrections(omega, groups, matrix, start.copy())
    written = bessel_ratio.add_viscous_corrections(omega, groups, matrix, start.copy(), assign=True)
    assert omega.size * 300 >= bessel_ratio.PARALLEL_MIN  # the two-thread split is taken
    one_by_one = np.concatenate([bessel_ratio.add_viscous_corrections(omega[i:i + 1], groups, matrix,
                                                                      np.zeros((1, 500), dtype=complex), assign=True)
                                 for i in range(omega.size)])
    np.testing.assert_array_equal(written, one_by_one)
    np.testing.assert_array_equal(written[:, empty_rows], 0.0)
    np.testing.assert_array_equal(added[:, empty_rows], start[:, empty_rows])
    # 2 + 3j + Σ against Σ then + (2 + 3j): the same single rounding of the last sum
    np.testing.assert_array_equal(added[:, ~empty_rows], start[:, ~empty_rows] + written[:, ~empty_rows])
