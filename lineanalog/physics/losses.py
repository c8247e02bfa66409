r"""Per-unit-length loss models: the series impedance z'(ω) and the shunt admittance y'(ω) of a vessel.

Flow analogue (pressure ↔ voltage, volume flow Q ↔ current), SI units, time dependence ``e^{+jωt}``.  Per metre of
an elastic vessel with reference area A0, blood density ρ, viscosity μ and wall compliance C' = 1/E (E = ∂p/∂A)::

    -∂p/∂x = z'(ω) Q,    -∂Q/∂x = y'(ω) p,    L' = ρ/A0,    R' = 8πμ/A0²   (Poiseuille)

Viscous (series) models, :data:`VISCOUS_MODELS`: ``"none"`` z' = jωL'; ``"poiseuille"`` z' = R' + jωL';
``"womersley"`` z' for fully developed oscillatory flow in a rigid tube [1]_, [2]_ (see
:func:`womersley_series_impedance_per_length`).

Wall (shunt) models, :data:`WALL_MODELS`: ``"elastic"`` jωC'; ``"voigt"`` jωC'/(1 + jωτ); ``"constant-phase"``
jωC' e^{-jφ}; ``"conductance"`` G' + jωC' (the leakage conductance of Westerhof et al. [3]_);
``"standard-linear-solid"`` jωC'(1 + jωτ_r)/(1 + jωτ_c).

Every function broadcasts; combine frequencies with properties as ``omega[:, None]`` to get frequency-first
arrays of shape (n_frequencies, ...).  ω = 0 is evaluated from the exact limits, never from a regularised ω.
Negative ω return the complex conjugate of the value at |ω| (real time-domain kernels), so a two-sided FFT
frequency grid may be passed directly.

References
----------
.. [1] J. R. Womersley, "An elastic tube theory of pulse transmission and oscillatory flow in mammalian arteries",
   WADC Technical Report TR 56-614, Wright Air Development Center, 1957.
.. [2] J. R. Womersley, "Method for the calculation of velocity, rate of flow and viscous drag in arteries when the
   pressure gradient is known", J. Physiol. 127:553-563, 1955.
.. [3] N. Westerhof, F. Bosman, C. J. De Vries and A. Noordergraaf, "Analog studies of the human systemic arterial
   tree", J. Biomech. 2:121-143, 1969.
.. [4] M. Zamir, "The Physics of Pulsatile Flow", Springer, 2000, ch. 4 (oscillatory flow in a rigid tube).
"""

from __future__ import annotations

from fractions import Fraction
from math import factorial

import numpy as np

from lineanalog.errors import LineanalogError
from lineanalog.model.vessel import (  # the names, declared where the netlist's model sees them
    VISCOUS_MODELS,
    WALL_MODELS,
)

__all__ = [
    "VISCOUS_MODELS", "WALL_MODELS", "constant_phase_shunt_admittance_per_length",
    "elastic_shunt_admittance_per_length", "poiseuille_resistance_per_length", "series_impedance_per_length",
    "shunt_admittance_per_length", "standard_linear_solid_shunt_admittance_per_length",
    "voigt_shunt_admittance_per_length", "westerhof_leakage_conductance_per_length", "womersley_high_frequency_limit",
    "womersley_low_frequency_limit", "womersley_number", "womersley_series_impedance_per_length",
    "womersley_viscous_factor",
]



def _floats(*values):
    return [np.asarray(v, dtype=float) for v in values]


def _require_positive(**values):
    for name, value in values.items():
        if not np.all(value > 0):
            raise LineanalogError(f"{name} must be positive (smallest value given: {float(np.min(value))})")


def _require_nonnegative(**values):
    for name, value in values.items():
        if not np.all(value >= 0):
            raise LineanalogError(f"{name} must be non-negative (smallest value given: {float(np.min(value))})")


def poiseuille_resistance_per_length(area, viscosity):
    """Steady (Poiseuille) resistance per length, R' = 8πμ/A0² [Pa·s/m⁴].

    From Q = -πr⁴/(8μ) ∂p/∂x with A0 = πr².
    """
    area, viscosity = _floats(area, viscosity)
    return (8.0 * np.pi * viscosity / area**2)[()]


def womersley_number(area, omega, density, viscosity):
    """Womersley number α = r sqrt(|ω|ρ/μ), r = sqrt(A0/π) (dimensionless) [1]_.

    |ω| is used so that negative frequencies of a two-sided spectrum have the α of their positive partner.
    """
    area, omega, density, viscosity = _floats(area, omega, density, viscosity)
    return (np.sqrt(area / np.pi) * np.sqrt(np.abs(omega) * density / viscosity))[()]


# --- Womersley impedance, normalised as w(α) = z'/R' -------------------------------------------------------------
#
# With Λ = α j^{3/2} (so Λ² = -jα²) and 1 - F10(Λ) = -J2(Λ)/J0(Λ) (from J2 = 2J1/Λ - J0), and jωρ/A0 = R' jα²/8:
#     w(α) = z'/R' = (Λ²/8) J0(Λ)/J2(Λ) = N(t)/D(t),  t = jα²/4,
#     N(t) = Σ t^k/(k!)²,   D(t) = Σ 2 t^k/(k! (k+2)!).
# D vanishes first at t = -j_{2,1}²/4 ≈ -6.594 (j_{2,1} the first zero of J2), the radius of convergence of the
# series of w in t.  Dividing the series term by term gives w = 1 + (2/3)t - t²/72 + t³/540 - ...

def _womersley_series_coefficients(n_terms):
    """Exact coefficients c_k of w = Σ c_k t^k, by power-series division N/D (D_0 = 1)."""
    numerator = [Fraction(1, factorial(k) ** 2) for k in range(n_terms)]
    denominator = [Fraction(2, factorial(k) * factorial(k + 2)) for k in range(n_terms)]
    coefficients = []
    for k in range(n_terms):
        coefficients.append(numerator[k] - sum(denominator[i] * coefficients[k - i] for i in range(1, k + 1)))
    return coefficients


# Below α = 1 the series is used: |t| <= 1/4, so term k is of order (0.25/6.594)^k; 16 terms reach 1e-22, far below
# rounding.  It is exact at α = 0 (w = 1) and free of the 0/0 that Λ²/J2(Λ) becomes when J2 underflows.
_SERIES_COEFFICIENTS = np.array([float(c) for c in _womersley_series_coefficients(16)])
_SERIES_ALPHA_MAX = 1.0
# Above α = 1e6 the three-term boundary-layer expansion (error ≈ 3.75/α³ < 4e-18) is exact to rounding, so the
# Bessel library is never asked for arguments of unbounded modulus (μ → 0 would otherwise reach them).
_ASYMPTOTIC_ALPHA_MIN = 1.0e6
_J_THREE_HALVES = complex(-np.sqrt(0.5), np.sqrt(0.5))   # j^{3/2} = e^{3jπ/4}


def _womersley_series_ratio(alpha):
    return np.polynomial.polynomial.polyval(0.25j * alpha**2, _SERIES_COEFFICIENTS)


def _womersley_bessel_ratio(alpha):
    from scipy.special import jve  # here: scipy.special takes ~0.1 s to import, and a netlist needs it only for this

    lam = alpha * _J_THREE_HALVES
    # jve(n, Λ) = J_n(Λ) e^{-|Im Λ|}: the common scale cancels in the ratio, so it never overflows.
    return -0.125j * alpha**2 * jve(0, lam) / jve(2, lam)


# Between α = 1 and 128 the viscous factor φ = w − jα²/8 itself comes from Chebyshev series fitted to 40-digit
# values (lineanalog.physics.womersley_table, made by tools/womersley_chebyshev.py), summed in powers of x
# (power_table, _powers_sum): within 2.9 ε of |φ| by their rounding bound (1.00 ε measured), where w − jα²/8 from
# w loses a factor of about α/3 to the subtraction, and 16 coefficients a value where Miller's recurrence takes
# |Λ| + 15 complex steps.
CHEBYSHEV_ALPHA_MAX = 128.0
_CHEBYSHEV = None
_POWERS = None


def chebyshev_table() -> np.ndarray:
    """The coefficients of :mod:`lineanalog.physics.womersley_table` as a (pieces, DEGREE + 1, 2) float array."""
    global _CHEBYSHEV
    if _CHEBYSHEV is None:
        from lineanalog.physics import womersley_table

        _CHEBYSHEV = np.ascontiguousarray(womersley_table.COEFFICIENTS, dtype=float)
    return _CHEBYSHEV


def chebyshev_piece(alpha):
    """Piece index and the piece's coordinate x ∈ [−1, 1] of each 1 <= α < 128: unit pieces below 8, pieces of 2
    up to 32, of 8 up to 128 (:data:`lineanalog.physics.womersley_table.BANDS`).  Every operation is exact but the
    subtraction for x, whose rounding the fit allows for; :func:`lineanalog.physics.bessel_ratio._chebyshev_piece` does
    the same arithmetic."""
    alpha = np.asarray(alpha, dtype=float)
    index = np.where(alpha < 8.0, np.floor(alpha) - 1.0,
                     np.where(alpha < 32.0, 7.0 + np.floor((alpha - 8.0) * 0.5),
                              19.0 + np.floor((alpha - 32.0) * 0.125)))
    low = np.where(alpha < 8.0, index + 1.0, np.where(alpha < 32.0, 8.0 + 2.0 * (index - 7.0),
                                                      32.0 + 8.0 * (index - 19.0)))
    width = np.where(alpha < 8.0, 1.0, np.where(alpha < 32.0, 2.0, 8.0))
    return index.astype(np.int64), (2.0 * alpha - (2.0 * low + width)) / width


def power_table() -> np.ndarray:
    """The fitted series of :func:`chebyshev_table` in powers of the piece's coordinate x, (pieces, DEGREE + 1, 2):
    Σ c_k T_k(x) = Σ a_j x^j with a_j = Σ_k c_k t_kj (t_kj the integer coefficients of T_k), summed exactly (the
    float64 c_k are dyadic fractions, so in integers over one power of two) and rounded once to float64.

    The same polynomials, evaluated with a shorter chain of dependent operations than Clenshaw's recurrence
    (:func:`_womersley_chebyshev_factor`).  The fitted series decay fast (|c_{k+1}/c_k| ≈ 1/10), so the powers
    do not cancel: Σ_j |a_j| is at most 1.11 |a_0|, and at most 1.25 |φ| over the whole range
    (tests/physics/test_bessel_ratio.py), so rounding a_j moves φ by ½ε Σ_j|a_j| ≤ 0.62 ε |φ| at most."""
    global _POWERS
    if _POWERS is None:
        table = chebyshev_table()
        n = table.shape[1]
        if n != 16:  # _powers_sum is written out for degree 15
            raise AssertionError(f"the Chebyshev table has degree {n - 1}; the sums in powers are written for 15")
        t = [[1] + [0] * (n - 1), [0, 1] + [0] * (n - 2)]  # T_0, T_1; T_k = 2x T_{k−1} − T_{k−2}
        for k in range(2, n):
            t.append([2 * (t[k - 1][j - 1] if j else 0) - t[k - 2][j] for j in range(n)])
        ratios = [float(c).as_integer_ratio() for c in table.ravel()]
        shift = max(d.bit_length() - 1 for _, d in ratios)  # every denominator is a power of two, 2^shift the largest
        scaled = np.array([m << (shift - (d.bit_length() - 1)) for m, d in ratios], dtype=object).reshape(table.shape)
        exact = np.moveaxis(scaled, 2, 1) @ np.array(t, dtype=object)  # (pieces, part, j): Python integers
        powers = np.moveaxis(np.array([value / (1 << shift) for value in exact.ravel()],  # int / int: rounded once
                                      dtype=float).reshape(exact.shape), 1, 2)
        _POWERS = np.ascontiguousarray(powers)
    return _POWERS


def _powers_sum(a, x, x2, x4, x8):
    """Σ_j a[j] x^j for 16 coefficients: a_0 + x (a_1 + x T) with the tail T = Σ_{j≥2} a_j x^{j−2} by Estrin's
    scheme (pairs, then pairs of pairs in x², x⁴, x⁸).  The longest chain of dependent operations is twelve,
    against 45 in Clenshaw's recurrence; the two outer steps are Horner's, so the rounding on a_0 and a_1, which
    carry φ, is that of a Horner sum.  Rounding bound, to first order in u = ε/2: u (|a_0| + 3|a_1| + 20
    Σ_{j≥2} |a_j|) for each part (tests/physics/test_bessel_ratio.py follows each coefficient through).

    The one definition of this sum: ``a`` is indexed by the power first, so ``a`` (16,) with scalar x is one
    value and ``a`` (16, n) with x (n,) is n values (:func:`_womersley_chebyshev_factor`), and it is plain
    arithmetic, which numba compiles as it stands (:func:`lineanalog.physics.bessel_ratio._powers_sum`, inlined
    into the compiled loops): both forms make each value by the same operations in the same order."""
    t0 = a[2] + a[3] * x
    t1 = a[4] + a[5] * x
    t2 = a[6] + a[7] * x
    t3 = a[8] + a[9] * x
    t4 = a[10] + a[11] * x
    t5 = a[12] + a[13] * x
    t6 = a[14] + a[15] * x
    tail = ((t0 + t1 * x2) + (t2 + t3 * x2) * x4) + ((t4 + t5 * x2) + t6 * x4) * x8
    return a[0] + x * (a[1] + x * tail)


def _womersley_chebyshev_factor(alpha):
    """φ(α) for 1 < α < 128 from the fitted series, in powers of x (:func:`power_table`, :func:`_powers_sum`)."""
    piece, x = chebyshev_piece(alpha)
    table = power_table()
    x2 = x * x
    x4 = x2 * x2
    x8 = x4 * x4
    out = np.empty(x.shape, dtype=complex)
    powers = np.moveaxis(table[piece], -2, 0)  # (DEGREE + 1, …, 2): indexed by the power first
    out.real = _powers_sum(powers[..., 0], x, x2, x4, x8)
    out.imag = _powers_sum(powers[..., 1], x, x2, x4, x8)
    return out


def _womersley_asymptotic_ratio(alpha, order=2):
    correction = 1.0 + 0j
    if order >= 1:
        correction = correction + (1 - 1j) * np.sqrt(2.0) / alpha
    if order >= 2:
        correction = correction - 3j / alpha**2
    return 0.125j * alpha**2 * correction


def _womersley_ratio(alpha):
    alpha = np.asarray(alpha, dtype=float)
    ratio = np.empty(alpha.shape, dtype=complex)
    small = alpha <= _SERIES_ALPHA_MAX
    large = alpha > _ASYMPTOTIC_ALPHA_MIN
    middle = ~(small | large)
    ratio[small] = _womersley_series_ratio(alpha[small])
    compiled = _compiled_ratio(int(np.count_nonzero(middle)))
    if compiled:
        ratio[middle] = compiled.womersley_middle(alpha[middle])
        from lineanalog.compiled import kind_done

        kind_done("womersley-ratio")  # compiled and run: its stamp for the next job (lineanalog.compiled.KINDS)
    else:  # below α = 128 φ's fitted series plus jα²/8 (within 4.4 ε of |w|: 2.9 ε|φ| ≤ 2.9 ε|w| as Im φ > 0, the
        # sum's rounding, α²'s): 8× cheaper than jve, and no scipy.special import (~0.04 s) for most networks
        fitted = middle & (alpha < CHEBYSHEV_ALPHA_MAX)
        ratio[fitted] = _womersley_chebyshev_factor(alpha[fitted]) + 0.125j * alpha[fitted] ** 2
        rest = middle & ~fitted
        if rest.any():
            ratio[rest] = _womersley_bessel_ratio(alpha[rest])
    ratio[large] = _womersley_asymptotic_ratio(alpha[large])
    return ratio


def _compiled_ratio(n_values: int):
    """:mod:`lineanalog.physics.bessel_ratio` (Miller's recurrence and Hankel's expansion, compiled: 4–10× faster than
    ``jve``, which takes about 1 µs per value) when it pays (:func:`lineanalog.compiled.compiled_module`)."""
    from lineanalog.compiled import compiled_module

    return compiled_module("lineanalog.physics.bessel_ratio", 1e-6 * n_values, kind="womersley-ratio")


def _womersley_prepare(area, omega, density, viscosity):
    area, omega, density, viscosity = np.broadcast_arrays(*_floats(area, omega, density, viscosity))
    _require_positive(area=area, density=density, viscosity=viscosity)
    return area, omega, womersley_number(area, omega, density, viscosity), poiseuille_resistance_per_length(
        area, viscosity)


def womersley_series_impedance_per_length(area, omega, density, viscosity):
    r"""Series impedance per length of oscillatory flow in a rigid tube (Womersley) [Pa·s/m⁴].

    .. math::

        z'(ω) = \frac{jωρ}{A_0} \frac{1}{1 - F_{10}(α)}, \quad F_{10} = \frac{2 J_1(Λ)}{Λ J_0(Λ)}, \quad
        Λ = α j^{3/2},

    from the velocity profile u(r) = G/(jωρ) [1 - J0(Λr/R)/J0(Λ)] of the Stokes problem
    jωρu = G + μ(u'' + u'/r), u(R) = 0, integrated over the cross-section [1]_, [2]_, [4]_.  Evaluated as
    z' = R' w(α) with w = (Λ²/8) J0(Λ)/J2(Λ) (identity 1 - F10 = -J2/J0, no subtraction), as

    * the series w = 1 + (2/3)t - t²/72 + t³/540 + ..., t = jα²/4, for α <= 1 (16 exact rational terms),
      which is exactly R' at ω = 0;
    * for 1 < α <= 1e6, Miller's backward recurrence (α < 30) and Hankel's expansion (α >= 30), compiled
      (:mod:`lineanalog.physics.bessel_ratio`), when numba is available; else φ's fitted series plus jα²/8 below
      α = 128 (:func:`womersley_viscous_factor`) and exponentially scaled Bessel functions (``scipy.special.jve``)
      above.  They agree to 1.5e-15 (the series within 4.4 ε of |w|);
    * w = (jα²/8)(1 + (1 - j)√2/α - 3j/α²) for α > 1e6 (see :func:`womersley_high_frequency_limit`).

    The branches agree to rounding at both switch-overs.  For ω < 0 the conjugate of z'(|ω|) is returned.

    Parameters
    ----------
    area : array_like
        Reference lumen area A0 [m²], positive.
    omega : array_like
        Angular frequency [rad/s].
    density, viscosity : array_like
        Blood density ρ [kg/m³] and dynamic viscosity μ [Pa·s], positive.

    Returns
    -------
    numpy.ndarray
        Complex z' with the broadcast shape of the inputs.
    """
    area, omega, alpha, resistance = _womersley_prepare(area, omega, density, viscosity)
    ratio = _womersley_ratio(alpha)
    ratio = np.where(omega < 0, np.conj(ratio), ratio)
    return (resistance * ratio)[()]


def womersley_viscous_factor(area, omega, density, viscosity):
    r"""Viscous part of Womersley's impedance over its steady value (dimensionless):

    .. math::

        φ = \frac{z'(ω) − jωρ/A_0}{R'} = w(α) − \frac{jα^2}{8},

    since jωρ/A0 = R' jα²/8.  φ = 1 at ω = 0 and φ ≈ (1 + j) α / (4√2) as α → ∞ (the boundary layer).  A cell of
    inertance L_k and steady resistance R_k then has Z_k = jω L_k + R_k φ, where only φ, a function of α alone,
    needs the Bessel functions.  Evaluated from w(α) as in :func:`womersley_series_impedance_per_length`, with
    the same subtraction of jα²/8 that z' − jωρ/A0 makes (a relative cancellation of about 1/α at large α, in
    the viscous part only), except for 1 < α < 128, where φ comes from Chebyshev series fitted to 40-digit values
    (:func:`chebyshev_table`), summed in powers of x (:func:`power_table`; within 2.9 ε of |φ| by the rounding
    bound of the fit, the conversion and the sum, 1.00 ε measured).  For ω < 0 the conjugate of φ(|ω|).
    """
    area, omega, alpha, _ = _womersley_prepare(area, omega, density, viscosity)
    factor = np.empty(alpha.shape, dtype=complex)
    fitted = (alpha > _SERIES_ALPHA_MAX) & (alpha < CHEBYSHEV_ALPHA_MAX)
    compiled = _compiled_ratio(int(np.count_nonzero(fitted)))
    factor[fitted] = (compiled.womersley_factor_middle if compiled else _womersley_chebyshev_factor)(alpha[fitted])
    rest = alpha[~fitted]
    factor[~fitted] = _womersley_ratio(rest) - 0.125j * rest * rest
    if np.any(omega < 0):
        factor = np.where(omega < 0, np.conj(factor), factor)
    return factor[()]


def womersley_low_frequency_limit(area, omega, density, viscosity):
    """Low-frequency (α → 0) limit of the Womersley impedance, z' ≈ R' + jω (4/3) ρ/A0.

    The first two terms of w = 1 + jα²/6 + α⁴/1152 - jα⁶/34560 + ...; since jωρ/A0 = R' jα²/8 the jα²/6 term is an
    inertance (4/3)ρ/A0: the parabolic profile carries more momentum flux per unit flow than a flat one.  Both the
    real and the imaginary parts are then in error by O(α⁴) relative.
    """
    area, omega, density, viscosity = _floats(area, omega, density, viscosity)
    return (poiseuille_resistance_per_length(area, viscosity) + 1j * omega * (4.0 / 3.0) * density / area)[()]


def womersley_high_frequency_limit(area, omega, density, viscosity, *, order=1):
    """High-frequency (α → ∞) limit of the Womersley impedance, z' ≈ jωρ/A0 (1 + (1 - j)√2/α - 3j/α² ...).

    For Im Λ → +∞ the Hankel expansion gives J1(Λ)/J0(Λ) = j + 1/(2Λ) + O(Λ⁻²), so F10 = 2j/Λ + 1/Λ² and
    1/(1 - F10) = 1 + 2j/Λ - 3/Λ² + O(Λ⁻³); with Λ = α e^{3jπ/4}, 2j/Λ = (1 - j)√2/α and -3/Λ² = -3j/α².
    The 1/α term is the Stokes boundary layer of thickness sqrt(2μ/(ωρ)): resistance Re z' = √2 ωρ/(A0 α) > 0 and
    the same amount of extra inertance.  ``order`` (0, 1 or 2) is the number of correction terms kept; the relative
    error is O(α^-(order+1)).
    """
    if order not in (0, 1, 2):
        raise LineanalogError(f"order must be 0, 1 or 2 (got {order!r})")
    area, omega, alpha, resistance = _womersley_prepare(area, omega, density, viscosity)
    with np.errstate(divide="ignore", invalid="ignore"):   # α = 0 is outside this limit; it gives nan, not 0
        ratio = _womersley_asymptotic_ratio(alpha, order)
    ratio = np.where(omega < 0, np.conj(ratio), ratio)
    return (resistance * ratio)[()]


# --- Wall (shunt) admittance ---------------------------------------------------------------------------------------

def elastic_shunt_admittance_per_length(compliance_per_length, omega):
    """Purely elastic wall, y' = jωC' [m⁴/(Pa·s) per m].  Exactly 0 at ω = 0."""
    compliance, omega = _floats(compliance_per_length, omega)
    return (1j * omega * compliance)[()]


def voigt_shunt_admittance_per_length(compliance_per_length, omega, relaxation_time):
    r"""Kelvin-Voigt viscoelastic wall, y' = jωC'/(1 + jωτ).

    The wall modulus E*(ω) = E(1 + jωτ), τ = η/E (the spring-dashpot time constant, strictly the retardation time
    of the element), gives the complex compliance C*(ω) = C'/(1 + jωτ).  Re y' = ω²τC'/(1 + ω²τ²) >= 0: the wall
    only dissipates.  Exactly 0 at ω = 0; τ = 0 is the elastic wall.
    """
    compliance, omega, tau = _floats(compliance_per_length, omega, relaxation_time)
    _require_nonnegative(relaxation_time=tau)
    # Real and imaginary parts written out, so that Re y' >= 0 holds exactly in floating point too.
    scale = omega * compliance / (1.0 + (omega * tau) ** 2)
    return (scale * (omega * tau) + 1j * scale)[()]


def constant_phase_shunt_admittance_per_length(compliance_per_length, omega, phase_angle):
    r"""Wall with a frequency-independent loss angle, y' = jωC' e^{-jφ sgn ω}, so arg y' = π/2 - φ for ω > 0.

    E* = E e^{jφ} with |E*| = E fixed and 0 <= φ <= π/2 (stress leads strain by φ).  A constant phase at every
    frequency with constant modulus violates the Kramers-Kronig relations, so the model is not strictly causal; it
    is meant to be used frequency by frequency, as a fit to measured loss angles, not as a time-domain kernel.
    Re y' = |ω|C' sin φ >= 0.  Exactly 0 at ω = 0.
    """
    compliance, omega, phi = _floats(compliance_per_length, omega, phase_angle)
    _require_nonnegative(phase_angle=phi)
    # Written as magnitude times a unit phasor so that the phase is π/2 - φ to rounding.
    return (np.abs(omega) * compliance * np.exp(1j * np.sign(omega) * (0.5 * np.pi - phi)))[()]


def westerhof_leakage_conductance_per_length(compliance_per_length, omega_design, phase_angle):
    r"""Shunt conductance G' = ω_d C' tan φ that gives jωC' + G' the wall loss angle φ at the design frequency ω_d.

    Westerhof et al. [3]_ represented wall viscosity in their electrical analogue by a leakage conductance in
    parallel with each segment's capacitor, a single value per segment.  Requiring arg(G' + jω_dC') = π/2 - φ, the
    phase of the constant-phase (or any viscoelastic) wall at ω_d, gives tan(π/2 - φ) = ω_dC'/G', i.e.

    .. math:: G' = ω_d C' \tan φ.

    For a Voigt wall tan φ = ω_dτ, so G' = ω_d²τC'.  Only the phase is matched: |G' + jω_dC'| = ω_dC'/cos φ, and
    away from ω_d the loss angle of the RC shunt, atan(G'/(ωC')), falls with ω instead of staying φ.  Units
    [m⁴/(Pa·s) per m].
    """
    compliance, omega_design, phi = _floats(compliance_per_length, omega_design, phase_angle)
    _require_nonnegative(omega_design=omega_design, phase_angle=phi)
    if not np.all(phi < 0.5 * np.pi):
        raise LineanalogError(f"phase_angle must be below π/2 (largest value given: {float(np.max(phi))})")
    return (omega_design * compliance * np.tan(phi))[()]


def standard_linear_solid_shunt_admittance_per_length(compliance_per_length, omega, relaxation_time,
                                                      retardation_time):
    r"""Standard linear solid (Zener) wall, y' = jωC'(1 + jωτ_r)/(1 + jωτ_c), with C' the static compliance.

    Relaxation modulus E(t) = E_R + (E_U - E_R) e^{-t/τ_r} gives E*(ω) = E_R(1 + jωτ_c)/(1 + jωτ_r) with the
    retardation (creep) time τ_c = τ_r E_U/E_R >= τ_r.  Re y' = ω²C'(τ_c - τ_r)/|1 + jωτ_c|² >= 0.  τ_r = 0 is the
    Voigt wall with τ = τ_c; τ_r = τ_c the elastic wall.  Exactly 0 at ω = 0.
    """
    compliance, omega, tau_r, tau_c = _floats(compliance_per_length, omega, relaxation_time, retardation_time)
    _require_nonnegative(relaxation_time=tau_r)
    if not np.all(tau_c >= tau_r):
        raise LineanalogError("retardation_time must be at least relaxation_time (a passive wall)")
    # j(1 + jωτ_r)(1 - jωτ_c) = ω(τ_c - τ_r) + j(1 + ω²τ_rτ_c): explicit parts keep Re y' >= 0 exact.
    scale = omega * compliance / (1.0 + (omega * tau_c) ** 2)
    return (scale * omega * (tau_c - tau_r) + 1j * scale * (1.0 + omega**2 * tau_r * tau_c))[()]


# --- Dispatchers -----------------------------------------------------------------------------------------------------

def series_impedance_per_length(model, area, omega, density, viscosity):
    """Series impedance per length z'(ω) [Pa·s/m⁴] of the viscous model named ``model`` (see :data:`VISCOUS_MODELS`).

    ``"none"``: jωρ/A0; ``"poiseuille"``: 8πμ/A0² + jωρ/A0; ``"womersley"``:
    :func:`womersley_series_impedance_per_length`.
    """
    if model == "womersley":
        return womersley_series_impedance_per_length(area, omega, density, viscosity)
    area, omega, density, viscosity = _floats(area, omega, density, viscosity)
    inertia = 1j * omega * density / area
    if model == "none":
        return (inertia + 0.0 * viscosity)[()]   # keeps the broadcast shape of all inputs
    if model == "poiseuille":
        return (poiseuille_resistance_per_length(area, viscosity) + inertia)[()]
    raise LineanalogError(f"unknown viscous model {model!r}; expected one of {', '.join(VISCOUS_MODELS)}")


def shunt_admittance_per_length(model, compliance_per_length, omega, **params):
    """Shunt admittance per length y'(ω) of the wall model named ``model`` (see :data:`WALL_MODELS`).

    Parameters by model: ``"elastic"`` none; ``"voigt"`` ``relaxation_time``; ``"constant-phase"``
    ``phase_angle``; ``"conductance"`` ``conductance_per_length`` (G', y' = G' + jωC'); ``"standard-linear-solid"``
    ``relaxation_time`` and ``retardation_time``.
    """
    functions = {
        "elastic": elastic_shunt_admittance_per_length,
        "voigt": voigt_shunt_admittance_per_length,
        "constant-phase": constant_phase_shunt_admittance_per_length,
        "conductance": _conductance_shunt_admittance_per_length,
        "standard-linear-solid": standard_linear_solid_shunt_admittance_per_length,
    }
    if model not in functions:
        raise LineanalogError(f"unknown wall model {model!r}; expected one of {', '.join(WALL_MODELS)}")
    try:
        return functions[model](compliance_per_length, omega, **params)
    except TypeError as error:   # a missing or misspelt parameter name
        raise LineanalogError(f"wall model {model!r}: {error}") from None


def _conductance_shunt_admittance_per_length(compliance_per_length, omega, conductance_per_length):
    compliance, omega, conductance = _floats(compliance_per_length, omega, conductance_per_length)
    _require_nonnegative(conductance_per_length=conductance)
    return (conductance + 1j * omega * compliance)[()]
