r"""Compiled (numba) Womersley ratio w(α) = (Λ²/8) J0(Λ)/J2(Λ), Λ = α j^{3/2}, for 1 < α ≤ 1e6.

:func:`lineanalog.physics.losses.womersley_series_impedance_per_length` needs w at every cell and frequency of a network
with Womersley losses: on a tapered tree every cell has its own area, so one value per cell and frequency.
``scipy.special.jve`` (AMOS) costs 0.55–1.3 µs per complex argument and two are needed; that had made Womersley
networks a hundred times slower than lossless ones.  Two classical methods give w directly, to about 1.5e-15:

* 1 < α < 30, **Miller's backward recurrence**: y_{n−1} = (2n/Λ) y_n − y_{n+1} from y_{N+1} = 0, y_N = 1 with
  N = |Λ| + 15.  J_n is the recurrence's minimal solution for n > |Λ|, so y_n is proportional to J_n to within
  the ratio of minimal to dominant solutions at N (below 1e-17 at N − |Λ| = 15, measured), and
  w = (Λ²/8) y_0 / y_2: the unknown normalisation cancels and no subtraction of nearly equal values occurs.  The
  values stay below 1e19 for 1 < α < 30 (the largest, 1.4e18, near α = 1).
* α ≥ 30, **Hankel's asymptotic expansion** J_ν(Λ) = √(2/(πΛ)) (P_ν cos χ − Q_ν sin χ), χ = Λ − νπ/2 − π/4,
  summed until a term falls below 1e-18 (19 terms at α = 30, 3 at 1e6; its smallest term is of order e^{−2|Λ|}).
  With χ_2 = χ_0 − π, J2/J0 = −(P_2 − Q_2 τ)/(P_0 − Q_0 τ), τ = tan χ_0 = −j (e^{2jχ_0} − 1)/(e^{2jχ_0} + 1);
  Im χ_0 = α/√2 > 0, so e^{2jχ_0} is small and nothing overflows.

Values below α = 30 go through the recurrence sixteen at a time (:func:`_miller_group`, SIMD), each bit for bit
what the one-value recurrence gives: 28 ns a value on sorted input, 40 ns in random order, against 100 ns one at
a time.

The solver needs the viscous factor φ = w − jα²/8 rather than w
(:func:`lineanalog.physics.losses.womersley_viscous_factor`), and for 1 < α < 128 takes it from Chebyshev series fitted
to 40-digit values (:mod:`lineanalog.physics.womersley_table`, made by ``tools/womersley_chebyshev.py``): 31 pieces of
degree 15, without the subtraction, which costs w − jα²/8 a factor of about α/3 in relative accuracy.  The series
are summed in powers of the piece's coordinate x (:func:`lineanalog.physics.losses.power_table`, the Chebyshev
series converted exactly and rounded once): a_0 + x (a_1 + x T), the tail T by Estrin's scheme
(:func:`_powers_sum`), twelve dependent operations a value where Clenshaw's recurrence, used before, chained 45;
the recurrence's latency, not its operation count, had set the cost (one chain of four SIMD lanes at a time).  Its
bound, to first order in the rounding, is 2.9 ε of |φ| (tests/physics/test_bessel_ratio.py derives it from the
coefficients); measured against 40-digit values, 1.00 ε at worst, as Clenshaw's sum.  A row of values (one
frequency, the distinct areas sorted) is a few runs of neighbours in one piece; each run is summed with its
piece's coefficients held, vectorised over the run (:func:`_factor_row`): 6.4–7.2 ns of one thread's CPU time
a value against 11.3–12.5 ns for Clenshaw's recurrence in the same loop (the rows of the 55-artery tree and of
Matthys's 37 arteries at 1000 cells and 1000 frequencies, the same process, load 10.5).  The solver's
corrections Σ R_k φ are then summed eight frequencies at a time, with the lanes side by side
(:func:`add_viscous_corrections`).  Every form gives the bits of the numpy sum
(:func:`lineanalog.physics.losses._womersley_chebyshev_factor`).

Against ``jve`` over α ∈ (1, 1e6] both agree to 1.5e-15 relative (tests/physics/test_bessel_ratio.py); against
40-digit mpmath values the largest error found in review was 6.7e-16.  The series below
α = 1 and the boundary-layer expansion above 1e6 stay in :mod:`lineanalog.physics.losses`.
"""

from __future__ import annotations

import cmath
import math
import os

import numba as nb
import numpy as np

from lineanalog.cache_stamp import package_file, stamp_caches
from lineanalog.physics.losses import CHEBYSHEV_ALPHA_MAX  # Chebyshev series for φ below it, Hankel's expansion above
from lineanalog.physics.losses import _powers_sum as _python_powers_sum
from lineanalog.physics.womersley_table import DEGREE as _DEGREE  # a compile-time constant of the kernels

__all__ = ["womersley_middle", "womersley_factor_middle", "add_viscous_corrections", "viscous_arguments",
           "HANKEL_ALPHA_MIN"]

COMPILED_IN = ("physics/losses.py", "physics/womersley_table.py")
"""The modules (relative to ``lineanalog/``) whose functions or constants this module's compiled functions take
in (:func:`_powers_sum` and :data:`CHEBYSHEV_ALPHA_MAX` from :mod:`~lineanalog.physics.losses`, the table's
degree from :mod:`~lineanalog.physics.womersley_table`): with this file, the stamp of their on-disk cache
(:func:`lineanalog.cache_stamp.stamp_caches`), so that an edit of φ's sum or table recompiles them rather than
leaving them stale.  ``tests/physics/test_bessel_ratio_stamp.py`` checks that every lineanalog module imported
here is listed, or is used on the Python side only."""
STAMPED = stamp_caches([__file__], [package_file(relative) for relative in COMPILED_IN])  # before any cache=True

HANKEL_ALPHA_MIN = 30.0
_MILLER_EXTRA = 15  # orders above |Λ| where the backward recurrence starts
_J_THREE_HALVES = complex(-math.sqrt(0.5), math.sqrt(0.5))


@nb.njit(inline="always")
def _miller(alpha):
    z = alpha * _J_THREE_HALVES
    start = int(abs(z)) + _MILLER_EXTRA
    two_over_z = 2.0 / z
    above = 0j  # y_{n+1}
    here = 1.0 + 0j  # y_n
    y2 = 0j
    for n in range(start, 0, -1):
        below = (n * two_over_z) * here - above
        above = here
        here = below
        if n == 3:
            y2 = below
    return (z * z / 8.0) * here / y2


@nb.njit(inline="always")
def _hankel(alpha):
    """Orders 0 and 2 in one pass: term k of order ν is a_k(ν)/Λ^k, a_k = a_{k−1} (4ν² − (2k − 1)²)/(8k), with
    (−1)^{k//2} into P (k even) or Q (k odd); stops once both terms are below 1e-18 (compared squared)."""
    z = alpha * _J_THREE_HALVES
    inverse_z = 1.0 / z
    power = 1.0 + 0j  # Λ^{-k}
    a0 = 1.0
    a2 = 1.0
    p0 = 1.0 + 0j
    q0 = 0j
    p2 = 1.0 + 0j
    q2 = 0j
    for k in range(1, 64):
        power = power * inverse_z
        odd = (2 * k - 1) ** 2
        a0 = a0 * (0.0 - odd) / (8.0 * k)
        a2 = a2 * (16.0 - odd) / (8.0 * k)
        sign = 1.0 if (k // 2) % 2 == 0 else -1.0
        t0 = (sign * a0) * power
        t2 = (sign * a2) * power
        if k % 2 == 0:
            p0 += t0
            p2 += t2
        else:
            q0 += t0
            q2 += t2
        size = power.real * power.real + power.imag * power.imag
        if size * max(a0 * a0, a2 * a2) < 1e-36:
            break
    e = cmath.exp(2j * (z - math.pi / 4.0))
    tau = -1j * (e - 1.0) / (e + 1.0)
    return -(z * z / 8.0) * (p0 - q0 * tau) / (p2 - q2 * tau)


MILLER_LANES = 16  # values swept together by _miller_group (8: 46 ns a value, 16: 22 ns, 32: 23 ns)
# rows of the lane state (one array, so that the loop vectoriser needs no alias checks between them)
_TR, _TI, _AR, _AI, _HR, _HI, _Y2R, _Y2I, _START = range(9)
_LANE_ROWS = 9


@nb.njit(inline="always")
def _miller_step(n, tr, ti, hr, hi, ar, ai):
    """y_{n−1} = (2n/Λ) y_n − y_{n+1} in real and imaginary parts (2/Λ = tr + j ti), as :func:`_miller`'s complex
    arithmetic does it."""
    tr = n * tr
    ti = n * ti
    return (tr * hr - ti * hi) - ar, (tr * hi + ti * hr) - ai


@nb.njit(inline="always")
def _miller_group(alpha, out, first, last, st):
    """:func:`_miller` for the values ``first`` … ``last − 1`` (at most :data:`MILLER_LANES`, all 1 < α < 30) in
    one loop over lanes, which LLVM turns into SIMD code.  Alone, one value's recurrence is a chain of dependent
    complex products and runs at the chain's latency (about 100 ns a value); sixteen independent ones fill the
    vector units (about 22 ns a value when neighbouring values are close, as within a row of a table over sorted
    areas, 30 ns for values in random order).

    The loop runs from the largest starting order of the group; a lane holds y_{n+1} = 0, y_n = 1 until n reaches
    its own start, and every step is the same arithmetic as :func:`_miller`, so each value is bit for bit what
    :func:`_miller` gives, whatever its neighbours."""
    start = 0
    lowest = 1 << 62
    for i in range(MILLER_LANES):
        z = alpha[min(first + i, last - 1)] * _J_THREE_HALVES
        own = int(abs(z)) + _MILLER_EXTRA
        two_over_z = 2.0 / z
        st[_TR, i] = two_over_z.real
        st[_TI, i] = two_over_z.imag
        st[_AR, i] = 0.0  # y_{n+1}
        st[_AI, i] = 0.0
        st[_HR, i] = 1.0  # y_n
        st[_HI, i] = 0.0
        st[_START, i] = own
        start = max(start, own)
        lowest = min(lowest, own)
    for n in range(start, lowest, -1):  # some lanes still waiting for their start
        for i in range(MILLER_LANES):
            hr = st[_HR, i]
            hi = st[_HI, i]
            br, bi = _miller_step(n, st[_TR, i], st[_TI, i], hr, hi, st[_AR, i], st[_AI, i])
            started = n <= st[_START, i]
            st[_AR, i] = hr if started else 0.0
            st[_AI, i] = hi if started else 0.0
            st[_HR, i] = br if started else 1.0
            st[_HI, i] = bi if started else 0.0
    for n in range(lowest, 0, -1):  # every lane under way (lowest > 3, so y_2 is kept here)
        for i in range(MILLER_LANES):
            hr = st[_HR, i]
            hi = st[_HI, i]
            br, bi = _miller_step(n, st[_TR, i], st[_TI, i], hr, hi, st[_AR, i], st[_AI, i])
            st[_AR, i] = hr
            st[_AI, i] = hi
            st[_HR, i] = br
            st[_HI, i] = bi
        if n == 3:
            for i in range(MILLER_LANES):
                st[_Y2R, i] = st[_HR, i]
                st[_Y2I, i] = st[_HI, i]
    for i in range(last - first):
        z = alpha[first + i] * _J_THREE_HALVES
        out[first + i] = (z * z / 8.0) * complex(st[_HR, i], st[_HI, i]) / complex(st[_Y2R, i], st[_Y2I, i])


@nb.njit(cache=True, nogil=True)
def _middle(alpha, out):
    """w for each value: groups of :data:`MILLER_LANES` values all below :data:`HANKEL_ALPHA_MIN` by
    :func:`_miller_group`, any other group value by value."""
    st = np.zeros((_LANE_ROWS, MILLER_LANES))
    for first in range(0, alpha.size, MILLER_LANES):
        last = min(first + MILLER_LANES, alpha.size)
        together = True
        for i in range(first, last):
            together = together and math.isfinite(alpha[i]) and alpha[i] < HANKEL_ALPHA_MIN
        if together:
            _miller_group(alpha, out, first, last, st)
            continue
        for i in range(first, last):
            a = alpha[i]
            if not math.isfinite(a):  # NaN in, NaN out (as jve), never an undefined int(NaN) in _miller
                out[i] = complex(math.nan, math.nan)
            else:
                out[i] = _miller(a) if a < HANKEL_ALPHA_MIN else _hankel(a)


PARALLEL_MIN = 20_000  # values from which both cores share the work (a thread's start costs ~50 µs)


def womersley_middle(alpha) -> np.ndarray:
    """w(α) for 1 < α ≤ 1e6 (a 1-D float array); see the module docstring.  Large arrays are split between the
    cores (the loop releases the GIL)."""
    alpha = np.ascontiguousarray(alpha, dtype=float).ravel()
    out = np.empty(alpha.size, dtype=complex)
    if alpha.size < PARALLEL_MIN:
        _middle(alpha, out)
        return out
    from lineanalog.compiled import thread_pool

    pieces = min(os.cpu_count() or 1, 8)
    bounds = np.linspace(0, alpha.size, pieces + 1).astype(int)
    futures = [thread_pool().submit(_middle, alpha[a:b], out[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]
    for future in futures:
        future.result()
    return out


# --- Womersley's viscous factor tabulated straight into the solver's branch corrections -----------------------

_SERIES_ALPHA_MAX = 1.0  # as lineanalog.physics.losses: the series below, the boundary-layer expansion above 1e6
_ASYMPTOTIC_ALPHA_MIN = 1.0e6


@nb.njit(inline="always")
def _series(alpha, coefficients):
    """w = Σ c_k t^k, t = jα²/4 (Horner), for α ≤ 1 (:func:`lineanalog.physics.losses._womersley_series_ratio`)."""
    t = complex(0.0, 0.25 * alpha * alpha)
    w = complex(coefficients[coefficients.size - 1], 0.0)
    for k in range(coefficients.size - 2, -1, -1):
        w = w * t + coefficients[k]
    return w


@nb.njit(inline="always")
def _boundary_layer(alpha):
    """w = (jα²/8)(1 + (1 − j)√2/α − 3j/α²) for α > 1e6
    (:func:`lineanalog.physics.losses._womersley_asymptotic_ratio`)."""
    correction = 1.0 + complex(1.0, -1.0) * math.sqrt(2.0) / alpha - complex(0.0, 3.0) / (alpha * alpha)
    return complex(0.0, 0.125 * alpha * alpha) * correction


@nb.njit(inline="always")
def _chebyshev_piece(a):
    """(piece, x) of 1 <= α < 128, the arithmetic of :func:`lineanalog.physics.losses.chebyshev_piece`."""
    if a < 8.0:
        index = math.floor(a) - 1.0
        low = index + 1.0
        width = 1.0
    elif a < 32.0:
        index = 7.0 + math.floor((a - 8.0) * 0.5)
        low = 8.0 + 2.0 * (index - 7.0)
        width = 2.0
    else:
        index = 19.0 + math.floor((a - 32.0) * 0.125)
        low = 32.0 + 8.0 * (index - 19.0)
        width = 8.0
    return int(index), (2.0 * a - (2.0 * low + width)) / width


@nb.njit(inline="always")
def _band(piece):
    """(low, width) of Chebyshev piece ``piece``: the inverse of :func:`_chebyshev_piece` (its interval is
    [low, low + width))."""
    if piece < 7:
        return piece + 1.0, 1.0
    if piece < 19:
        return 8.0 + 2.0 * (piece - 7), 2.0
    return 32.0 + 8.0 * (piece - 19), 8.0


@nb.njit(inline="always")
def _fitted(a):
    """True where φ comes from the Chebyshev series (False for NaN too)."""
    return _SERIES_ALPHA_MAX < a < CHEBYSHEV_ALPHA_MAX


# Σ_j a_j x^j for one value (a: one piece's row of 16), compiled from the one definition, which the numpy form
# (lineanalog.physics.losses._womersley_chebyshev_factor) runs too: the same operations in the same order
_powers_sum = nb.njit(inline="always")(_python_powers_sum)


@nb.njit(inline="always")
def _piece_values(alpha, first, stop, piece, real, imaginary, out_real, out_imaginary):
    """φ of ``alpha[first:stop]``, all in Chebyshev piece ``piece``, into ``out_real``, ``out_imaginary``: the
    piece's series in powers of x (:func:`_powers_sum`), x = (2α − (2 low + width)) / width with 1/width exact
    (widths 1, 2 and 8), one loop of straight-line code that the compiler turns into SIMD code."""
    low, width = _band(piece)
    cr = real[piece]
    ci = imaginary[piece]
    shift = 2.0 * low + width
    scale = 1.0 / width
    for i in range(first, stop):
        x = (2.0 * alpha[i] - shift) * scale
        x2 = x * x
        x4 = x2 * x2
        x8 = x4 * x4
        out_real[i] = _powers_sum(cr, x, x2, x4, x8)
        out_imaginary[i] = _powers_sum(ci, x, x2, x4, x8)


@nb.njit(inline="always")
def _one_piece(alpha):
    """The Chebyshev piece that holds every value of ``alpha`` (each fitted, :func:`_fitted`), or −1: one
    comparison reduction over the values, with no branch per value (which finding the runs of :func:`_factor_row`
    takes: 2 of its 5 ns a value on one long run)."""
    if not _fitted(alpha[0]):
        return -1
    piece = _chebyshev_piece(alpha[0])[0]
    low, width = _band(piece)
    high = low + width
    inside = True
    for i in range(alpha.size):
        a = alpha[i]
        inside = inside & (low <= a) & (a < high) & (_SERIES_ALPHA_MAX < a) & (a < CHEBYSHEV_ALPHA_MAX)
    return piece if inside else -1


@nb.njit(cache=True, nogil=True)
def _factor_row(alpha, coefficients, real, imaginary, out_real, out_imaginary):
    """φ(α) = w − jα²/8 of every value of ``alpha`` (any order, any α ≥ 0 or NaN) into ``out_real``,
    ``out_imaginary``, by the branches of :func:`lineanalog.physics.losses.womersley_viscous_factor`.

    For 1 < α < 128, each maximal run of neighbouring values in one Chebyshev piece is summed with that piece's
    coefficients in powers of x held fixed (``real``, ``imaginary``: pieces × (DEGREE + 1),
    :func:`_chebyshev_parts`): one loop over the run of straight-line code (:func:`_powers_sum`) that the compiler
    turns into SIMD code, four values at a time, with no gathers and no lane state in memory (on sorted areas a
    row of a frequency is a few long runs).  The arithmetic is that of
    :func:`lineanalog.physics.losses._womersley_chebyshev_factor` in its order (x scaled by 1/width, exact for
    the widths 1, 2 and 8), so the bits are the same.  Else w from the series (α ≤ 1), Hankel's expansion or the
    boundary layer (α > 1e6), less jα²/8; NaN gives NaN."""
    n = alpha.size
    d = 0
    while d < n:
        a = alpha[d]
        if not _fitted(a):
            if not math.isfinite(a):
                out_real[d] = math.nan
                out_imaginary[d] = math.nan
            else:
                if a <= _SERIES_ALPHA_MAX:
                    w = _series(a, coefficients)
                elif a <= _ASYMPTOTIC_ALPHA_MIN:  # 128 <= α: Hankel's expansion
                    w = _hankel(a)
                else:
                    w = _boundary_layer(a)
                out_real[d] = w.real
                out_imaginary[d] = w.imag - (0.125 * a) * a
            d += 1
            continue
        piece, _ = _chebyshev_piece(a)
        low, width = _band(piece)
        high = low + width
        end = d + 1
        while end < n and low <= alpha[end] < high and _fitted(alpha[end]):
            end += 1
        _piece_values(alpha, d, end, piece, real, imaginary, out_real, out_imaginary)
        d = end


@nb.njit(cache=True, nogil=True)
def _factor_middle(alpha, coefficients, real, imaginary, out):
    out_real = np.empty(alpha.size)
    out_imaginary = np.empty(alpha.size)
    _factor_row(alpha, coefficients, real, imaginary, out_real, out_imaginary)
    for i in range(alpha.size):
        out[i] = complex(out_real[i], out_imaginary[i])


def _chebyshev_parts():
    """The fitted series' real and imaginary coefficients in powers of x
    (:func:`lineanalog.physics.losses.power_table`), each pieces × (DEGREE + 1), contiguous."""
    from lineanalog.physics.losses import power_table

    table = power_table()
    if table.shape[1] != _DEGREE + 1:  # the kernels are compiled for this degree
        raise AssertionError(f"the Chebyshev table has degree {table.shape[1] - 1}, the kernels {_DEGREE}")
    return np.ascontiguousarray(table[:, :, 0]), np.ascontiguousarray(table[:, :, 1])


def _split(function, n, *args):
    """``function(a, b, *args)`` over ``0 … n`` in one piece per core (at most 8), on the shared thread pool."""
    from lineanalog.compiled import thread_pool

    pieces = min(os.cpu_count() or 1, 8, n)
    bounds = np.linspace(0, n, pieces + 1).astype(int)
    futures = [thread_pool().submit(function, a, b, *args) for a, b in zip(bounds[:-1], bounds[1:])]
    for future in futures:
        future.result()


@nb.njit(cache=True, nogil=True)
def _factor_span(first, last, alpha, coefficients, real, imaginary, out):
    _factor_middle(alpha[first:last], coefficients, real, imaginary, out[first:last])


def womersley_factor_middle(alpha) -> np.ndarray:
    """φ(α) = w − jα²/8 for 1 < α < 128 (a 1-D float array) from the fitted series, bit for bit
    :func:`lineanalog.physics.losses._womersley_chebyshev_factor` (:func:`_factor_row`); large arrays split
    between the cores."""
    from lineanalog.physics.losses import _SERIES_COEFFICIENTS

    alpha = np.ascontiguousarray(alpha, dtype=float).ravel()
    out = np.empty(alpha.size, dtype=complex)
    args = (alpha, _SERIES_COEFFICIENTS, *_chebyshev_parts(), out)
    if alpha.size < PARALLEL_MIN:
        _factor_span(0, alpha.size, *args)
    else:
        _split(_factor_span, alpha.size, *args)
    return out


VISCOUS_LANES = 8  # frequencies whose φ rows are summed into the corrections together (_viscous_rows spells out 8)
VISCOUS_SPAN = 4 * VISCOUS_LANES  # frequencies whose φ are made together, area by area (_viscous_rows)


@nb.njit(cache=True, nogil=True)
def _viscous_rows(first, last, speed, sign, radius, blood, indptr, indices, data, coefficients, real, imaginary, xz,
                  assign):
    """Rows ``first`` … ``last − 1`` of the corrections: for each frequency, α = r_d s_f of every distinct area
    (r_d = √(A/π), s_f = √(|ω|ρ/μ) of its blood), φ by :func:`_factor_row`, conjugated for ω < 0; then, for
    :data:`VISCOUS_LANES` frequencies at once, ``xz[f, row] += Σ data φ[indices]`` over each row of the CSR map
    (``xz[f, row] = …`` with ``assign``: every row is written, so the table needs no zeros first; without it,
    rows of the map with no entry are left as they are).  φ is kept area by area with the lanes' frequencies
    side by side, so each term of a row is one vector multiply-add over the lanes, read from a table of the
    areas that stays in cache; the sum over a row's terms is in the map's order, as ``matrix @ φ`` adds them."""
    nd = radius.size
    rows = indptr.size - 1
    # φ are made for up to VISCOUS_SPAN frequencies at a time, whole blocks of lanes (fewer for a short call)
    span = min(VISCOUS_SPAN, max(1, -(-(last - first) // VISCOUS_LANES)) * VISCOUS_LANES)
    alpha = np.empty(span)
    flip = np.empty(span)
    speeds = np.empty((speed.shape[1], span))
    lanes_r = np.empty((nd, span))
    lanes_i = np.empty((nd, span))
    for g0 in range(first, last, span):
        g_width = min(span, last - g0)
        flipped = False
        for j in range(span):  # past the end the span repeats its last frequency: summed, but not written out
            f = g0 + min(j, g_width - 1)
            flip[j] = -1.0 if sign[f] < 0 else 1.0
            flipped = flipped or sign[f] < 0
            for b in range(speed.shape[1]):
                speeds[b, j] = speed[f, b]
        for d in range(nd):  # one area over the span's frequencies: long runs in one Chebyshev piece
            r = radius[d]
            s = speeds[blood[d]]
            for j in range(span):
                alpha[j] = r * s[j]
            out_r = lanes_r[d]
            out_i = lanes_i[d]
            piece = _one_piece(alpha)
            if piece >= 0:  # nearly always: a span's frequencies at one area lie in one piece
                _piece_values(alpha, 0, span, piece, real, imaginary, out_r, out_i)
            else:
                _factor_row(alpha, coefficients, real, imaginary, out_r, out_i)
            if flipped:  # conjugated for ω < 0 (× 1 elsewhere, which changes no bit)
                for j in range(span):
                    out_i[j] = flip[j] * out_i[j]
        for f0 in range(g0, g0 + g_width, VISCOUS_LANES):
            width = min(VISCOUS_LANES, last - f0)
            o = f0 - g0
            for row in range(rows):
                start = indptr[row]
                stop = indptr[row + 1]
                if start == stop and not assign:
                    continue
                # the eight lanes' sums as sixteen scalars, which the compiler keeps in vector registers (as arrays
                # they went through memory at every term: 13 against 9 ms for the 55-artery tree's 1000 frequencies)
                r0 = r1 = r2 = r3 = r4 = r5 = r6 = r7 = 0.0
                i0 = i1 = i2 = i3 = i4 = i5 = i6 = i7 = 0.0
                for j in range(start, stop):
                    w = data[j]
                    c = indices[j]
                    r0 += w * lanes_r[c, o + 0]
                    r1 += w * lanes_r[c, o + 1]
                    r2 += w * lanes_r[c, o + 2]
                    r3 += w * lanes_r[c, o + 3]
                    r4 += w * lanes_r[c, o + 4]
                    r5 += w * lanes_r[c, o + 5]
                    r6 += w * lanes_r[c, o + 6]
                    r7 += w * lanes_r[c, o + 7]
                    i0 += w * lanes_i[c, o + 0]
                    i1 += w * lanes_i[c, o + 1]
                    i2 += w * lanes_i[c, o + 2]
                    i3 += w * lanes_i[c, o + 3]
                    i4 += w * lanes_i[c, o + 4]
                    i5 += w * lanes_i[c, o + 5]
                    i6 += w * lanes_i[c, o + 6]
                    i7 += w * lanes_i[c, o + 7]
                if width == VISCOUS_LANES and assign:  # spelled out: a tuple indexed by a variable went
                    # through memory at every value (the 55-artery tree's sums, 1000 f: 3.6 -> 2.7 ms, load 9)
                    xz[f0, row] = complex(r0, i0)
                    xz[f0 + 1, row] = complex(r1, i1)
                    xz[f0 + 2, row] = complex(r2, i2)
                    xz[f0 + 3, row] = complex(r3, i3)
                    xz[f0 + 4, row] = complex(r4, i4)
                    xz[f0 + 5, row] = complex(r5, i5)
                    xz[f0 + 6, row] = complex(r6, i6)
                    xz[f0 + 7, row] = complex(r7, i7)
                    continue
                sums_r = (r0, r1, r2, r3, r4, r5, r6, r7)
                sums_i = (i0, i1, i2, i3, i4, i5, i6, i7)
                for lane in range(width):
                    value = complex(sums_r[lane], sums_i[lane])
                    if assign:
                        xz[f0 + lane, row] = value
                    else:
                        xz[f0 + lane, row] += value


def add_viscous_corrections(omega, groups, matrix, xz, assign=False):
    """``xz += (matrix @ φ.T).T`` (``xz = …`` with ``assign``) with φ(ω, A) Womersley's viscous factor
    (:func:`lineanalog.physics.losses.womersley_viscous_factor`) for ``groups`` = [(density, viscosity, distinct
    areas)], whose areas, in order, are the columns of the sparse ``matrix``: one compiled pass per block of
    frequencies, no (frequencies × areas) table in memory (:func:`_viscous_rows`).  Areas sorted within each
    group make the fewest Chebyshev runs (:func:`_factor_row`), but any order gives the same values.  Large
    tables are split between the cores by frequency, in whole blocks."""
    omega = np.ascontiguousarray(omega, dtype=float)
    radius, blood, indptr, indices, data, coefficients, real, imaginary, speed, sign = viscous_arguments(
        omega, groups, matrix)
    args = (speed, sign, radius, blood, indptr, indices, data, coefficients, real, imaginary, xz, assign)
    nf = omega.size
    blocks = -(-nf // VISCOUS_LANES)
    if nf * radius.size < PARALLEL_MIN or blocks < 2:
        _viscous_rows(0, nf, *args)
        return xz
    _split(lambda a, b, *rest: _viscous_rows(min(nf, a * VISCOUS_LANES), min(nf, b * VISCOUS_LANES), *rest), blocks,
           *args)
    return xz


def viscous_arguments(omega, groups, matrix) -> tuple:
    """What :func:`_viscous_rows` reads for the frequencies ``omega`` (rad/s), the ``groups`` = [(density,
    viscosity, distinct areas)] and the sparse ``matrix`` of :func:`add_viscous_corrections`: (radius, blood,
    indptr, indices, data, coefficients, real, imaginary, speed, sign), contiguous and of the types it is
    compiled for; also read by the fused input-only kernel (:mod:`lineanalog.frequency.kernels.womersley`)."""
    from lineanalog.physics.losses import _SERIES_COEFFICIENTS

    omega = np.ascontiguousarray(omega, dtype=float)
    radius = np.concatenate([np.sqrt(np.asarray(areas, dtype=float) / np.pi) for _, _, areas in groups])
    blood = np.concatenate([np.full(len(areas), g, dtype=np.int64) for g, (_, _, areas) in enumerate(groups)])
    speed, sign = viscous_speeds(omega, groups)
    matrix = matrix.tocsr()
    return (radius, blood, matrix.indptr.astype(np.int64), matrix.indices.astype(np.int64),
            np.asarray(matrix.data, dtype=float), _SERIES_COEFFICIENTS, *_chebyshev_parts(), speed, sign)


def viscous_speeds(omega, groups) -> tuple:
    """(speed, sign) of :func:`viscous_arguments`: s_f = √(|ω|ρ/μ) per frequency and blood (nf, bloods), and the
    sign of each ω (φ is conjugated for ω < 0)."""
    omega = np.ascontiguousarray(omega, dtype=float)
    speed = np.ascontiguousarray(np.stack([np.sqrt(np.abs(omega) * density / viscosity)
                                           for density, viscosity, _ in groups], axis=1))
    return speed, np.where(omega < 0, -1.0, 1.0)
