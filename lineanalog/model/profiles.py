"""Longitudinal profiles: a property of a vessel as a function of the distance s from its proximal end.

A profile maps ``s`` in metres (``0 <= s <= length``) to a value in SI.  Five kinds cover the literature:

==============  ==================================================================================
kind            value at s
==============  ==================================================================================
constant        v
linear          v_p + (v_d - v_p) s / l
exponential     v_p (v_d / v_p)^(s / l)   (geometric interpolation; Evans' tube, ref. 2 of the paper)
polynomial      v_ref * sum_k a_k u^k, with u = (s - s_origin) / scale (see below)
table           interpolated from (position, value) points, linearly or with a monotone cubic (PCHIP)
==============  ==================================================================================

A polynomial (and a table) can be written in the paper's coordinate ``x = s - l``, which runs from ``-l`` at the
proximal end to 0 at the distal end (the reference end, subscript r).  The dog aorta of the paper's Fig. 6,
``A0/Ar = 1 - 2.52 (x/36) + 0.648 (x/36)^2 - 1.87 (x/36)^3``, is then ``Polynomial(ref=Ar, coefficients=(1, -2.52,
0.648, -1.87), coordinate="x", scale=0.36, length=0.36)``: the numbers go in verbatim.

Profiles are immutable and vectorised.  Cell integrals (``integrate_inverse``) are what the discretisation needs:
cell inertance ``∫ rho / A0 ds`` and cell compliance ``∫ ds / E``.

Profiles have arithmetic with numbers and with each other (of the same length): ``k * p``, ``p * k``, ``p / k``,
``p + k``, ``p - k``, ``k - p``, ``-p``, ``p + q``, ``p - q``, ``p * q``, ``p / q``, ``k / p`` and ``p ** e``.
Scaling (``k * p``, ``p / k``) keeps the kind: every stored value is multiplied (divided), so a scaled constant,
linear, exponential, polynomial or table profile is one again and writes to a netlist exactly.  Adding a number keeps
the kind of a constant, linear, polynomial or table profile; the sum of two linear profiles is linear, of two
polynomials in the same coordinate and scale a polynomial, of two linearly interpolated tables on the same positions a
table.  Every other combination is a composite, :class:`Sum` or :class:`Product`.  :meth:`Profile.stretched` gives the
same profile over a new length (the values at each fraction of the length kept).
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np

__all__ = [
    "Profile", "Constant", "Linear", "Exponential", "Polynomial", "Table", "Product", "Power", "Sum", "COORDINATES",
    "INTERPOLATIONS", "PowerForm", "gauss_legendre_integral", "integrate_batch",
    "evaluate_batch",
]

COORDINATES = ("s", "x")
"""``s``: distance from the proximal end; ``x = s - length``: the paper's coordinate, 0 at the distal end."""

INTERPOLATIONS = ("linear", "pchip")

# Gauss-Legendre nodes on [-1, 1].  Ten points integrate a degree-19 polynomial exactly; the reciprocal of a smooth
# profile over one cell is integrated to rounding for any cell a wave can resolve.
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(10)
_AGREEMENT = 4e-15  # about 20 ulps: two estimates closer than this agree to rounding

SAMPLE_FRACTIONS = np.linspace(0.0, 1.0, 401)
"""Where a check looks along a vessel, as fractions of its length (``length * SAMPLE_FRACTIONS``: one product, not
a call of ``numpy.linspace`` — tens of microseconds — per profile checked)."""


def gauss_legendre_integral(function, lower, upper, labels=None):
    """Integrate ``function`` over each interval ``[lower[i], upper[i]]`` to rounding accuracy.

    Each interval gets 10-point Gauss-Legendre on the whole and on its halves; where the two disagree by more than
    a few ulps the halves are refined again (at most 12 times), so a single cell spanning a strongly tapered vessel is
    integrated as accurately as a fine one.  The integrands here (1/A0, 1/E, 1/A0², 1/c) are positive, so the
    relative test is safe.

    Parameters
    ----------
    function : callable
        Vectorised function of position; with ``labels``, ``function(points, rows)``, ``rows[r]`` the label of the
        interval that row ``r`` of ``points`` lies in (one integrand per label: many vessels' profiles at once,
        :func:`integrate_batch`).
    lower, upper : array_like
        Interval ends, same shape.
    labels : array_like of int, optional
        One label per interval (flattened order).

    Returns
    -------
    numpy.ndarray
        One integral per interval.
    """
    lower = np.atleast_1d(np.asarray(lower, dtype=float))
    upper = np.atleast_1d(np.asarray(upper, dtype=float))
    shape = np.broadcast(lower, upper).shape
    a, b = np.broadcast_to(lower, shape).ravel(), np.broadcast_to(upper, shape).ravel()
    owner = np.arange(a.size)
    if labels is not None:
        labels = np.broadcast_to(np.asarray(labels, dtype=np.int64), shape).ravel()
    total = np.zeros(a.size)
    for depth in range(13):
        mid = 0.5 * (a + b)
        # the whole intervals and both halves in one evaluation of the function: the same points and sums as three
        # calls, a third of the calls (building the 55-artery tree is mostly these integrals)
        m = a.size
        if labels is None:
            estimates = _gauss_legendre(function, np.concatenate([a, a, mid]), np.concatenate([b, mid, b]))
        else:
            rows = np.tile(labels[owner], 3)
            estimates = _gauss_legendre(lambda points, rows=rows: function(points, rows), np.concatenate([a, a, mid]),
                                        np.concatenate([b, mid, b]))
        whole = estimates[:m]
        halves = estimates[m:2 * m] + estimates[2 * m:]
        done = np.abs(whole - halves) <= _AGREEMENT * np.abs(halves) if depth < 12 else np.ones(a.size, bool)
        np.add.at(total, owner[done], halves[done])
        if np.all(done):
            break
        keep = ~done
        a, b, mid, owner = a[keep], b[keep], mid[keep], owner[keep]
        a, b, owner = np.concatenate([a, mid]), np.concatenate([mid, b]), np.concatenate([owner, owner])
    return total.reshape(shape)


def _gauss_legendre(function, lower, upper):
    half = 0.5 * (upper - lower)
    mid = 0.5 * (upper + lower)
    points = mid[..., None] + half[..., None] * _GL_NODES
    return half * np.sum(function(points) * _GL_WEIGHTS, axis=-1)


class PowerForm(NamedTuple):
    """A profile of the form ``k (alpha + beta s)^p`` (``line = (alpha, beta)``; ``None`` with ``p = 0`` for a
    constant ``k``): constants, linear profiles and products of powers of one line — a linearly tapered radius
    ``r(s)``, its area ``pi r^2``, a stiffness ``E h / r ∝ r^-1.5`` of the bundled trees — whose cell integrals
    have a closed form (:meth:`integral`).  A named tuple: reading a netlist forms several per vessel (a frozen
    dataclass cost four times as much to make)."""

    k: float
    line: tuple | None
    p: float

    def raised(self, exponent: float) -> PowerForm | None:
        """``v ** exponent`` (None where ``k^exponent`` is not a positive real)."""
        if not self.k > 0:
            return None
        return PowerForm(self.k ** exponent, self.line, self.p * exponent if self.line is not None else 0.0)

    def times(self, other: PowerForm) -> PowerForm | None:
        """The product of two forms; None unless both lines are the same up to a positive factor."""
        if self.line is None or other.line is None:
            return PowerForm(self.k * other.k, self.line or other.line,
                             self.p if other.line is None else other.p)
        (a1, b1), (a2, b2) = self.line, other.line
        if not (a1 > 0 and a2 > 0) or b2 * a1 != b1 * a2:  # not one line (exactly: a shared profile object is)
            return None
        ratio = a2 / a1  # other's line = ratio × this line
        return PowerForm(self.k * other.k * ratio ** other.p, self.line, self.p + other.p)

    def integral(self, s_from, s_to) -> np.ndarray:
        """``∫ k (alpha + beta s)^p ds`` over each interval, to a few ulps for any taper.

        With ``u = alpha + beta a``, ``t = beta (b - a) / u`` and ``q = p + 1`` the integral is
        ``k u^p (b - a) E`` with ``E = ((1 + t)^q - 1) / (q t) = expm1(q log1p(t)) / (q t)`` (``log1p(t) / t`` at
        ``q = 0``, 1 at ``t = 0``): written this way no difference of nearly equal powers is formed, so a short
        cell of a mild taper keeps full precision (the textbook ``(w^q - u^q) / (beta q)`` loses ``log10(1/t)``
        digits).
        """
        a = np.atleast_1d(np.asarray(s_from, dtype=float))
        width = np.atleast_1d(np.asarray(s_to, dtype=float)) - a  # the intervals' broadcast shape
        if self.line is None or self.p == 0:
            return self.k * width
        alpha, beta = self.line
        u = alpha + beta * a
        t = beta * width / u
        q = self.p + 1.0
        flat = t == 0
        t_safe = np.where(flat, 1.0, t)  # t = 0 (a uniform line or an empty interval): E = 1, taken below
        growth = np.log1p(t_safe) / t_safe if q == 0 else np.expm1(q * np.log1p(t_safe)) / (q * t_safe)
        growth = np.where(flat, 1.0, growth)
        return self.k * u ** self.p * width * growth


class Profile:
    """Base class: a vectorised SI-valued function of the distance ``s`` from the proximal end."""

    length: float

    def __call__(self, s):
        return self.evaluate(np.asarray(s, dtype=float))

    def evaluate(self, s: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def breakpoints(self) -> np.ndarray:
        """Positions in (0, length) where the profile or a derivative may be discontinuous (tables only)."""
        return np.empty(0)

    def minimum(self) -> tuple[float, float]:
        """(smallest value, where) over the whole vessel, 0 <= s <= length — in closed form for every kind, not at
        sample points (a profile that dips to zero between samples is found)."""
        raise NotImplementedError  # pragma: no cover - every kind has its own

    def power_form(self) -> PowerForm | None:
        """The profile as ``k (alpha + beta s)^p`` where it is one (:class:`PowerForm`), else None."""
        return None

    def value_bounds(self) -> tuple[float, float] | None:
        """``(low, high)`` with ``low <= v(s) <= high`` for every ``0 <= s <= length``, found without sampling
        (the extremes themselves for constant, linear, exponential and table profiles and a power of a line;
        products of powers of positive factors multiply their factors' bounds); None where no bound is known
        (polynomials, sums).  What a check can accept without looking at 401 points."""
        return None

    def integrate_inverse(self, s_from, s_to) -> np.ndarray:
        """``∫ ds / v(s)`` from ``s_from`` to ``s_to`` (elementwise), exact to rounding for smooth profiles.

        In closed form where the profile is a power of a line (:meth:`power_form`); otherwise by quadrature, the
        intervals split at :meth:`breakpoints` so that it never straddles a kink of a table.
        """
        form = self.power_form()
        inverse = form.raised(-1.0) if form is not None else None
        if inverse is not None:
            return inverse.integral(s_from, s_to)
        return self.integrate(lambda s: 1.0 / self.evaluate(s), s_from, s_to)

    def integrate(self, function, s_from, s_to, kinks=None) -> np.ndarray:
        """``∫ function(s) ds`` over each interval, split at ``kinks`` (sorted; default the profile's breakpoints:
        pass those of every profile ``function`` involves)."""
        s_from = np.atleast_1d(np.asarray(s_from, dtype=float))
        s_to = np.atleast_1d(np.asarray(s_to, dtype=float))
        kinks = self.breakpoints() if kinks is None else np.asarray(kinks, dtype=float)
        if kinks.size == 0:
            return gauss_legendre_integral(function, s_from, s_to)
        shape = np.broadcast(s_from, s_to).shape
        s_from, s_to = np.broadcast_to(s_from, shape).ravel(), np.broadcast_to(s_to, shape).ravel()
        a, b = np.minimum(s_from, s_to), np.maximum(s_from, s_to)  # a reversed interval: its negative, below
        # every interval cut at the kinks strictly inside it, all pieces integrated in one call (a loop over the
        # intervals had made table profiles the slowest part of building a circuit)
        first = np.searchsorted(kinks, a, side="right")  # the first kink > a
        inside = np.maximum(np.searchsorted(kinks, b, side="left") - first, 0)  # kinks in (a, b)
        owner = np.repeat(np.arange(a.size), inside + 1)
        piece = np.arange(owner.size) - np.repeat(np.cumsum(inside + 1) - (inside + 1), inside + 1)
        kink_before = kinks[np.clip(first[owner] + piece - 1, 0, kinks.size - 1)]
        kink_after = kinks[np.clip(first[owner] + piece, 0, kinks.size - 1)]
        lower = np.where(piece == 0, a[owner], kink_before)
        upper = np.where(piece == inside[owner], b[owner], kink_after)
        pieces = gauss_legendre_integral(function, lower, upper)
        total = np.zeros(a.size)
        np.add.at(total, owner, pieces)  # in order along each interval, as the sum of its pieces
        return np.where(s_from > s_to, -total, total).reshape(shape)

    # --- arithmetic -------------------------------------------------------------------------------------------
    __array_ufunc__ = None  # ``numpy.float64(2) * profile`` defers to the profile's own arithmetic

    def _map(self, function) -> Profile:
        """The profile with ``function`` (a scaling ``v -> k v`` or ``v -> v / k``) applied to its values; the same
        kind where the kind stores values, else a :class:`Product` with the factor ``function(1)``."""
        return Product(((self, 1.0),), function(1.0), self.length)

    def _shift(self, k: float) -> Profile:
        """The profile plus ``k``: the same kind where adding a number keeps it, else a :class:`Sum`."""
        return Sum((self,), k, self.length)

    def _stretch(self, length: float) -> Profile:  # pragma: no cover - every kind has its own
        raise NotImplementedError

    def scaled(self, k) -> Profile:
        """``k * self``: the same kind for constant, linear, exponential, polynomial and table profiles (every
        stored value multiplied by ``k``), the factor of a :class:`Product` multiplied, every term of a :class:`Sum`
        scaled."""
        k = _scalar(k, "scale a profile by")
        return self._map(lambda v: v * k)

    def stretched(self, length) -> Profile:
        """The same profile over a vessel of ``length`` (m): the value at each fraction s / length is kept (a table's
        positions and a polynomial's scale stretch with it; its scale stays the vessel length if it was)."""
        length = _scalar(length, "stretch a profile to")
        if not length > 0:
            raise ValueError(f"a profile's length must be positive, got {length!r}")
        return self if length == self.length else self._stretch(length)

    def __mul__(self, other):
        if _is_scalar(other):
            return self.scaled(other)
        if isinstance(other, Profile):
            return _product(self, other)
        return NotImplemented

    __rmul__ = __mul__

    def __truediv__(self, other):
        if _is_scalar(other):
            k = _scalar(other, "divide a profile by")
            if k == 0:
                raise ZeroDivisionError("a profile divided by zero")
            return self._map(lambda v: v / k)
        if isinstance(other, Profile):
            return _product(self, Power(other, -1.0))
        return NotImplemented

    def __rtruediv__(self, other):
        if _is_scalar(other):
            return Power(self, -1.0, _scalar(other, "divide by a profile"))
        return NotImplemented

    def __add__(self, other):
        if _is_scalar(other):
            return self._shift(_scalar(other, "add to a profile"))
        if isinstance(other, Profile):
            return _sum(self, other)
        return NotImplemented

    __radd__ = __add__

    def __sub__(self, other):
        if _is_scalar(other):
            return self._shift(-_scalar(other, "subtract from a profile"))
        if isinstance(other, Profile):
            return _sum(self, -other)
        return NotImplemented

    def __rsub__(self, other):
        if _is_scalar(other):
            return (-self)._shift(_scalar(other, "subtract a profile from"))
        return NotImplemented

    def __neg__(self):
        """``-p``: the same kind with every value negated.  A negated positive profile reports a negative (or zero)
        :meth:`minimum`, so the positivity checks of a vessel refuse it."""
        return self.scaled(-1.0)

    def __pow__(self, exponent):
        if _is_scalar(exponent):
            return Power(self, _scalar(exponent, "raise a profile to"))
        return NotImplemented


@dataclass(frozen=True)
class Constant(Profile):
    """A value that does not change along the vessel."""

    value: float
    length: float

    def evaluate(self, s):
        return np.full(np.shape(s), float(self.value))

    def minimum(self):
        return float(self.value), 0.0

    def value_bounds(self):
        return float(self.value), float(self.value)

    def power_form(self):
        return PowerForm(float(self.value), None, 0.0)

    def integrate_inverse(self, s_from, s_to):
        return np.atleast_1d(np.asarray(s_to, dtype=float) - np.asarray(s_from, dtype=float)) / self.value

    def _map(self, function):
        return Constant(function(float(self.value)), self.length)

    def _shift(self, k):
        return Constant(float(self.value) + k, self.length)

    def _stretch(self, length):
        return replace(self, length=length)


@dataclass(frozen=True)
class Linear(Profile):
    """Linear from ``proximal`` at s = 0 to ``distal`` at s = length."""

    proximal: float
    distal: float
    length: float

    def evaluate(self, s):
        return self.proximal + (self.distal - self.proximal) * (s / self.length)

    def minimum(self):  # a straight line: its smaller end
        return (float(self.proximal), 0.0) if self.proximal <= self.distal else (float(self.distal), self.length)

    def value_bounds(self):
        ends = (float(self.proximal), float(self.distal))
        return min(ends), max(ends)

    def power_form(self):
        return PowerForm(1.0, (float(self.proximal), (float(self.distal) - float(self.proximal)) / self.length), 1.0)

    def _map(self, function):
        return Linear(function(float(self.proximal)), function(float(self.distal)), self.length)

    def _shift(self, k):
        return Linear(float(self.proximal) + k, float(self.distal) + k, self.length)

    def _stretch(self, length):
        return replace(self, length=length)


@dataclass(frozen=True)
class Exponential(Profile):
    """Geometric interpolation ``proximal * (distal / proximal) ** (s / length)``; both ends positive."""

    proximal: float
    distal: float
    length: float

    @property
    def rate(self) -> float:
        """Logarithmic rate ``d ln v / ds`` in 1/m."""
        return np.log(self.distal / self.proximal) / self.length

    def evaluate(self, s):
        return self.proximal * np.exp(self.rate * s)

    def minimum(self):  # monotone: its smaller end
        return (float(self.proximal), 0.0) if self.proximal <= self.distal else (float(self.distal), self.length)

    def value_bounds(self):  # monotone: its ends
        ends = (float(self.proximal), float(self.distal))
        return min(ends), max(ends)

    def integrate_inverse(self, s_from, s_to):
        """``∫ ds / v = e^{-r a} (b - a) (1 - e^{-r (b - a)}) / (r (b - a))`` with ``r`` the :attr:`rate`, written
        with ``expm1`` so that a short cell keeps full precision."""
        a, b = np.broadcast_arrays(np.atleast_1d(np.asarray(s_from, dtype=float)),
                                   np.atleast_1d(np.asarray(s_to, dtype=float)))
        width, rate = b - a, float(self.rate)
        x = -rate * width
        with np.errstate(invalid="ignore", divide="ignore"):
            growth = np.where(x == 0, 1.0, np.expm1(x) / x)
        return np.exp(-rate * a) / float(self.proximal) * width * growth

    def _map(self, function):
        proximal, distal = function(float(self.proximal)), function(float(self.distal))
        if proximal == 0 and distal == 0:  # zero times a geometric interpolation: no ratio left to keep
            return Constant(0.0, self.length)
        return Exponential(proximal, distal, self.length)

    def _stretch(self, length):
        return replace(self, length=length)


@dataclass(frozen=True)
class Polynomial(Profile):
    """``ref * sum_k coefficients[k] * u**k`` with ``u = (s - origin) / scale``.

    Parameters
    ----------
    ref : float
        The reference value (SI) the dimensionless polynomial multiplies.
    coefficients : tuple of float
        ``a_0, a_1, ...`` in increasing powers.
    coordinate : {"s", "x"}
        ``"s"``: u measured from the proximal end; ``"x"``: u = (s - length) / scale, the paper's x (negative
        inside the vessel, 0 at the distal end).
    scale : float
        Length (m) that normalises the coordinate; the paper's Fig. 6 uses 36 cm.
    length : float
        Vessel length (m).
    """

    ref: float
    coefficients: tuple
    coordinate: str
    scale: float
    length: float

    def normalised(self, s):
        origin = 0.0 if self.coordinate == "s" else self.length
        return (s - origin) / self.scale

    def evaluate(self, s):
        return self.ref * np.polynomial.polynomial.polyval(self.normalised(s), self.coefficients)

    def minimum(self):
        """The smallest value at the ends and at the real roots of the derivative inside the vessel; a real root
        of the polynomial itself inside the vessel is reported as a zero there, whatever rounding makes of the
        value at it (a double root touches zero without a sign change).

        Leading coefficients too small to change any value on the vessel beyond rounding are left out of the root
        finding (their companion matrix would leave floating point).  Where the roots still cannot be found in
        floating point the minimum is NaN, which no positivity check accepts."""
        lo, hi = sorted((float(self.normalised(0.0)), float(self.normalised(self.length))))
        polynomial = np.polynomial.Polynomial(self._significant(max(abs(lo), abs(hi))))
        candidates = [lo, hi]
        try:
            with np.errstate(all="ignore"):
                derivative_roots = polynomial.deriv().roots() if polynomial.degree() > 0 else []
                value_roots = polynomial.roots() if polynomial.degree() > 0 else []
        except (np.linalg.LinAlgError, ValueError):  # a companion matrix with an infinity or NaN
            return float("nan"), 0.0
        for roots, is_zero in ((derivative_roots, False), (value_roots, True)):
            for root in np.atleast_1d(roots):
                # a root is real when its imaginary part is at rounding level of its size
                if abs(root.imag) <= 1e3 * np.finfo(float).eps * max(1.0, abs(root)) and lo <= root.real <= hi:
                    if is_zero:
                        return 0.0, float(root.real * self.scale + (0.0 if self.coordinate == "s" else self.length))
                    candidates.append(float(root.real))
        u = np.asarray(candidates)
        with np.errstate(all="ignore"):
            values = self.ref * np.polynomial.polynomial.polyval(u, self.coefficients)
        if not np.all(np.isfinite(values)):
            return float("nan"), 0.0
        k = int(np.argmin(values))
        return float(values[k]), float(u[k] * self.scale + (0.0 if self.coordinate == "s" else self.length))

    def _map(self, function):
        return replace(self, ref=function(float(self.ref)))

    def _shift(self, k):
        if self.ref == 0:
            return Constant(k, self.length)
        coefficients = tuple(float(c) for c in self.coefficients)
        return replace(self, coefficients=(coefficients[0] + k / self.ref,) + coefficients[1:])

    def _stretch(self, length):
        scale = length if self.scale == self.length else self.scale * (length / self.length)
        return replace(self, scale=scale, length=length)

    def _significant(self, reach: float) -> tuple:
        """The coefficients without the leading ones whose term stays below rounding of the largest term for
        |u| <= ``reach`` (at least the constant)."""
        c = np.asarray(self.coefficients, dtype=float)
        with np.errstate(all="ignore"):
            terms = np.abs(c) * np.maximum(reach, 1.0) ** np.arange(c.size)
        largest = np.max(terms[np.isfinite(terms)]) if np.any(np.isfinite(terms)) else np.inf
        keep = c.size
        while keep > 1 and np.isfinite(terms[keep - 1]) and terms[keep - 1] <= np.finfo(float).eps * largest * 1e-3:
            keep -= 1
        return tuple(c[:keep])


@dataclass(frozen=True)
class Table(Profile):
    """Interpolated from points.  ``positions`` are s (from the proximal end) after conversion.

    ``linear`` is piecewise linear (breakpoints at the inner points); ``pchip`` is the monotone piecewise cubic
    Hermite interpolant (:func:`_pchip_coefficients`, the same as scipy's ``PchipInterpolator``), which never
    overshoots the data.  The table must cover [0, length].
    """

    positions: tuple
    values: tuple
    interpolation: str
    length: float
    _interpolant: object = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.interpolation == "pchip":
            x, y = np.asarray(self.positions, dtype=float), np.asarray(self.values, dtype=float)
            with np.errstate(all="ignore"):
                slopes = np.diff(y) / np.diff(x)
            if not np.all(np.isfinite(slopes)):
                raise ValueError("the table's slopes leave floating point: its positions are too close together "
                                 "for the change of its values")
            object.__setattr__(self, "_interpolant", _pchip_coefficients(x, y, slopes))

    def evaluate(self, s):
        if self.interpolation == "pchip":
            x, c = self._interpolant
            s = np.asarray(s, dtype=float)
            k = np.clip(np.searchsorted(x, s, side="right") - 1, 0, x.size - 2)  # the edge pieces extend outwards
            t = s - x[k]
            return c[3, k] + t * (c[2, k] + t * (c[1, k] + t * c[0, k]))
        return np.interp(s, self.positions, self.values)

    def breakpoints(self):
        inner = np.asarray(self.positions[1:-1], dtype=float)
        return inner

    def minimum(self):
        """The smallest table value: piecewise-linear interpolation and PCHIP (monotone on every interval, Fritsch
        & Carlson 1980, SIAM J Numer Anal 17:238) both stay between the values at each interval's ends."""
        k = int(np.argmin(self.values))
        return float(self.values[k]), float(self.positions[k])

    def value_bounds(self):  # both interpolations stay between the values at each interval's ends (minimum)
        return float(min(self.values)), float(max(self.values))

    def _map(self, function):
        return Table(self.positions, tuple(function(float(v)) for v in self.values), self.interpolation, self.length)

    def _shift(self, k):
        # linear interpolation and PCHIP both commute with adding a constant to the values
        return Table(self.positions, tuple(float(v) + k for v in self.values), self.interpolation, self.length)

    def _stretch(self, length):
        ratio = length / self.length
        positions = tuple(length if p == self.length else (0.0 if p == 0 else float(p) * ratio) for p in self.positions)
        return Table(positions, self.values, self.interpolation, length)


def _pchip_coefficients(x, y, slopes):
    """The monotone cubic Hermite interpolant through (x, y): ``(x, c)`` with the piece on ``[x_k, x_k+1]`` equal
    to ``c[3,k] + t (c[2,k] + t (c[1,k] + t c[0,k]))``, ``t = s - x_k``.

    The derivatives are Fritsch & Butland's (1984, SIAM J Sci Stat Comput 5:300) weighted harmonic mean of the
    neighbouring slopes, zero where the slopes differ in sign or one is zero (so each piece is monotone, Fritsch
    & Carlson 1980), and at the ends the three-point formula limited to keep the end piece monotone — the rules of
    scipy's ``PchipInterpolator``, written out here because constructing and calling that object cost ~1 ms per
    table, most of the time of reading a tree of tabulated vessels.
    """
    h = np.diff(x)
    d = np.empty_like(y)
    if x.size == 2:
        d[:] = slopes[0]
    else:
        w1, w2 = 2.0 * h[1:] + h[:-1], h[1:] + 2.0 * h[:-1]
        same = np.sign(slopes[:-1]) * np.sign(slopes[1:]) > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            d[1:-1] = np.where(same, (w1 + w2) / (w1 / slopes[:-1] + w2 / slopes[1:]), 0.0)
        d[0] = _pchip_end(h[0], h[1], slopes[0], slopes[1])
        d[-1] = _pchip_end(h[-1], h[-2], slopes[-1], slopes[-2])
    excess = (d[:-1] + d[1:] - 2.0 * slopes) / h
    c = np.array([excess / h, (slopes - d[:-1]) / h - excess, d[:-1], y[:-1]])
    return x, c


def _pchip_end(h0, h1, m0, m1):
    """The end derivative: the non-centred three-point estimate, zero if it points against the end slope, three
    times the end slope at most where the slopes change sign (Fritsch & Carlson's monotonicity region)."""
    d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > 3.0 * abs(m0):
        return 3.0 * m0
    return d


_UNSET = object()  # (no cached value yet: None is a cached "no power form")


@dataclass(frozen=True)
class Product(Profile):
    """Pointwise product of profiles raised to powers: ``factor * prod_i p_i(s) ** e_i``.

    Used to derive one property from others, e.g. E = rho c^2 / A0 from a wave-speed profile.
    """

    factors: tuple  # of (Profile, exponent)
    factor: float
    length: float

    def evaluate(self, s):
        result = np.full(np.shape(s), float(self.factor))
        for profile, exponent in self.factors:
            result = result * profile.evaluate(s) ** exponent
        return result

    def power_form(self):
        # formed once per profile (the build asks for it once per cell integral); a look-up, not a KeyError caught:
        # the first call of every profile misses, and raising had been a quarter of reading a vessel's stiffness
        form = self.__dict__.get("_power_form", _UNSET)
        if form is _UNSET:
            form = self.__dict__["_power_form"] = self._form()
        return form

    def _form(self):
        k, form = float(self.factor), None
        for profile, exponent in self.factors:
            if type(profile) is Constant and form is None:
                # PowerForm(k).times(the Constant's form raised): the same products, without the forms made on the
                # way (a netlist's ρc²/A0 of two constants is read per vessel)
                value = float(profile.value)
                if not value > 0:
                    return None
                k = k * value ** exponent
                continue
            if form is None:
                form = PowerForm(k, None, 0.0)
            part = profile.power_form()
            part = part.raised(exponent) if part is not None else None
            form = form.times(part) if part is not None else None
            if form is None:
                return None
        return form if form is not None else PowerForm(k, None, 0.0)

    def breakpoints(self):
        try:  # found once per profile (a build asks for each vessel's several times)
            return self.__dict__["_breakpoints"]
        except KeyError:
            parts = [p.breakpoints() for p, _ in self.factors]
            kinks = self.__dict__["_breakpoints"] = np.unique(np.concatenate(parts)) if parts else np.empty(0)
            kinks.flags.writeable = False
            return kinks

    def minimum(self):
        """Positive when every factor is (real exponents); a factor's non-positive minimum is returned as such.
        Otherwise the value is the smallest at 401 points — positive, and for messages only."""
        for profile, _ in self.factors:
            low, at = profile.minimum()
            if not low > 0:
                return low, at
        form = self.power_form()
        if form is not None:  # k (alpha + beta s)^p is monotone: its smaller end
            ends = np.array([0.0, self.length])
            values = self.evaluate(ends)
            k = int(np.argmin(values))
            return float(values[k]), float(ends[k])
        s = self.length * SAMPLE_FRACTIONS
        values = self.evaluate(s)
        k = int(np.argmin(values))
        return float(values[k]), float(s[k])

    def value_bounds(self):
        """A power of a line (:meth:`power_form`) positive at both ends is monotone: its values at the ends.
        Otherwise, with a positive factor and every factor's bounds positive, the product of the bounds' powers
        (``low^e`` and ``high^e``, swapped for a negative exponent): an enclosure, not the extremes."""
        form = self.power_form()
        if form is not None:
            try:  # in Python floats (a numpy call per end costs more than the rest of reading a vessel)
                if form.line is None or form.p == 0:
                    return form.k, form.k
                alpha, beta = form.line
                if alpha > 0 and alpha + beta * self.length > 0:
                    ends = (form.k * alpha ** form.p, form.k * (alpha + beta * self.length) ** form.p)
                    return min(ends), max(ends)
            except (OverflowError, ZeroDivisionError):  # beyond floating point: no bound, the samples decide
                return None
        if not self.factor > 0:
            return None
        low = high = float(self.factor)
        with np.errstate(all="ignore"):
            for profile, exponent in self.factors:
                bounds = profile.value_bounds()
                if bounds is None or not bounds[0] > 0:
                    return None
                a, b = bounds[0] ** exponent, bounds[1] ** exponent
                low, high = low * min(a, b), high * max(a, b)
        return low, high

    def _map(self, function):
        return replace(self, factor=function(float(self.factor)))

    def _stretch(self, length):
        return Product(tuple((p.stretched(length), e) for p, e in self.factors), self.factor, length)


def Power(profile: Profile, exponent: float, factor: float = 1.0) -> Product:
    """``factor * profile(s) ** exponent`` as a :class:`Product`."""
    return Product(factors=((profile, exponent),), factor=factor, length=profile.length)


def constant_of(value: float, length: float) -> Constant:
    """``Constant(value, length)`` made without the frozen dataclass's ``__init__`` (two assignments through
    ``object.__setattr__``, half of making one), for readers of many vessels: the same object (equal, the same repr
    and attributes), as :func:`lineanalog.model.vessel.vessel_of` makes a vessel.

    >>> constant_of(2.0, 0.1) == Constant(2.0, 0.1), repr(constant_of(2.0, 0.1))
    (True, 'Constant(value=2.0, length=0.1)')
    """
    profile = _new(Constant)
    profile.__dict__.update(value=value, length=length)
    return profile


def product_of(factors: tuple, factor: float, length: float) -> Product:
    """``Product(factors, factor, length)`` made as :func:`constant_of` makes a constant: the same object.

    >>> a, c = Constant(1e-4, 0.1), Constant(5.0, 0.1)
    >>> product_of(((c, 2.0), (a, -1.0)), 1050.0, 0.1) == Product(((c, 2.0), (a, -1.0)), 1050.0, 0.1)
    True
    """
    profile = _new(Product)
    profile.__dict__.update(factors=factors, factor=factor, length=length)
    return profile


_new = object.__new__


@dataclass(frozen=True)
class Sum(Profile):
    """Pointwise sum of profiles and a number: ``offset + sum_i terms[i](s)``.

    What ``p + q`` gives when no single kind holds the sum (an exponential plus anything, a product plus anything,
    tables on different positions ...).
    """

    terms: tuple  # of Profile
    offset: float
    length: float

    def evaluate(self, s):
        result = np.full(np.shape(s), float(self.offset))
        for term in self.terms:
            result = result + term.evaluate(s)
        return result

    def breakpoints(self):
        parts = [term.breakpoints() for term in self.terms]
        return np.unique(np.concatenate(parts)) if parts else np.empty(0)

    def minimum(self):
        """The smallest value at 401 points and the breakpoints, when that is not positive (then the sum is not
        positive); else, when the terms' minima (closed form) add up to a positive bound, the sum is positive and the
        sampled value is returned for messages; else that bound, which is not positive: a sum whose positivity the
        terms cannot prove is reported as not positive (the vessel checks then refuse it, on the safe side)."""
        s = np.unique(np.concatenate([self.length * SAMPLE_FRACTIONS, self.breakpoints()]))
        values = self.evaluate(s)
        k = int(np.argmin(values))
        sampled, at = float(values[k]), float(s[k])
        bound = float(self.offset) + sum(term.minimum()[0] for term in self.terms)
        if not sampled > 0 or bound > 0:
            return sampled, at
        return bound, at

    def _map(self, function):
        return Sum(tuple(term._map(function) for term in self.terms), function(float(self.offset)), self.length)

    def _shift(self, k):
        return Sum(self.terms, float(self.offset) + k, self.length)

    def _stretch(self, length):
        return Sum(tuple(term.stretched(length) for term in self.terms), self.offset, length)


# --- arithmetic helpers ----------------------------------------------------------------------------------------
def _is_scalar(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _scalar(value, what: str) -> float:
    if not _is_scalar(value):
        raise TypeError(f"cannot {what} a {type(value).__name__}; expected a real number")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"cannot {what} {value!r}; expected a finite number")
    return value


def _same_length(a: Profile, b: Profile) -> float:
    """The common length of two profiles (equal to 1e-12 relative: lengths typed in other units and converted)."""
    if abs(a.length - b.length) > 1e-12 * max(abs(a.length), abs(b.length)):
        raise ValueError(f"profiles over different lengths ({a.length!r} m and {b.length!r} m) cannot be combined; "
                         "stretch one first (Profile.stretched)")
    return a.length


def _sum(a: Profile, b: Profile) -> Profile:
    length = _same_length(a, b)
    if isinstance(b, Constant):
        return a._shift(float(b.value))
    if isinstance(a, Constant):
        return b._shift(float(a.value))
    if isinstance(a, Linear) and isinstance(b, Linear):
        return Linear(float(a.proximal) + float(b.proximal), float(a.distal) + float(b.distal), length)
    if (isinstance(a, Polynomial) and isinstance(b, Polynomial) and a.coordinate == b.coordinate
            and a.scale == b.scale and a.ref != 0):
        n = max(len(a.coefficients), len(b.coefficients))
        ca = [float(c) for c in a.coefficients] + [0.0] * (n - len(a.coefficients))
        cb = [float(c) for c in b.coefficients] + [0.0] * (n - len(b.coefficients))
        ratio = b.ref / a.ref
        return replace(a, coefficients=tuple(x + ratio * y for x, y in zip(ca, cb)))
    if (isinstance(a, Table) and isinstance(b, Table) and a.interpolation == b.interpolation == "linear"
            and tuple(a.positions) == tuple(b.positions)):
        return Table(a.positions, tuple(float(x) + float(y) for x, y in zip(a.values, b.values)), "linear", length)
    terms, offset = [], 0.0
    for part in (a, b):
        if isinstance(part, Sum):
            terms += list(part.terms)
            offset += float(part.offset)
        else:
            terms.append(part)
    return Sum(tuple(terms), offset, length)


def _product(a: Profile, b: Profile) -> Profile:
    length = _same_length(a, b)
    if isinstance(b, Constant):
        return a.scaled(b.value)
    if isinstance(a, Constant):
        return b.scaled(a.value)
    factors, factor = [], 1.0
    for part in (a, b):
        pairs = part.factors if isinstance(part, Product) else ((part, 1.0),)
        factor *= float(part.factor) if isinstance(part, Product) else 1.0
        for profile, exponent in pairs:
            for i, (known, power) in enumerate(factors):  # p * p is p ** 2, one factor
                if known == profile:
                    factors[i] = (known, power + exponent)
                    break
            else:
                factors.append((profile, exponent))
    factors = tuple((p, e) for p, e in factors if e != 0)
    return Product(factors, factor, length) if factors else Constant(factor, length)


# --- many profiles at once ------------------------------------------------------------------------------------
def integrate_batch(profiles, owner, s_from, s_to, exponent: float = -1.0, *, integrand=None) -> np.ndarray:
    """``∫ v(s)^exponent ds`` over each interval ``[s_from[r], s_to[r]]`` of ``v = profiles[owner[r]]``, for many
    profiles at once: exponent -1 is :meth:`Profile.integrate_inverse`'s ``1 / v`` (a cell's inertance, compliance),
    -2 Poiseuille's ``A0^-2``.

    The rule is each profile's own :meth:`Profile.integrate`: the intervals cut at the profile's
    :meth:`~Profile.breakpoints`, every piece given 10-point Gauss-Legendre on the whole and on its halves and
    refined where the two differ by more than a few ulps (:func:`gauss_legendre_integral`).  Only the integrand's
    evaluation is shared: all profiles of one kind in a few numpy calls (:class:`_Batch`, the operations of each
    kind's own ``evaluate`` in the same order), instead of some forty numpy calls per profile — what building a
    tree of tabulated vessels had cost.

    Parameters
    ----------
    profiles : sequence of Profile, or of tuples of Profile with ``integrand``
        One entry per owner.
    owner : array_like of int
        The entry of each interval.
    s_from, s_to : array_like
        Interval ends (a reversed interval gives the negative), same shape as ``owner``.
    exponent : float
    integrand : callable, optional
        ``integrand(rows, *values)``: the integrand from the values of an entry's profiles (each an array of the
        points' shape; ``rows``, the entry of each row of points), instead of ``v ** exponent``; the intervals are
        then cut at the breakpoints of all of an entry's profiles.

    Returns
    -------
    numpy.ndarray
        One integral per interval.
    """
    owner = np.asarray(owner, dtype=np.int64).ravel()
    s_from = np.asarray(s_from, dtype=float).ravel()
    s_to = np.asarray(s_to, dtype=float).ravel()
    if not owner.size:
        return np.zeros(0)
    entries = [tuple(entry) for entry in profiles] if integrand is not None else [(p,) for p in profiles]
    batches = [_Batch([entry[j] for entry in entries]) for j in range(len(entries[0]))]
    kinks = [functools.reduce(np.union1d, [np.asarray(p.breakpoints(), dtype=float) for p in entry])
             if len(entry) > 1 else np.asarray(entry[0].breakpoints(), dtype=float) for entry in entries]
    count = np.array([k.size for k in kinks], dtype=np.int64)
    a, b = np.minimum(s_from, s_to), np.maximum(s_from, s_to)
    if integrand is not None:
        def function(points, rows):
            return integrand(rows, *(batch.evaluate(rows, points) for batch in batches))
    elif exponent == -1.0:  # as integrate_inverse: 1 / v, not v ** -1
        def function(points, rows):
            return 1.0 / batches[0].evaluate(rows, points)
    else:
        def function(points, rows):
            return batches[0].evaluate(rows, points) ** exponent
    if not count.any():
        total = gauss_legendre_integral(function, a, b, labels=owner)
    else:  # each interval cut at its profile's kinks strictly inside it, as Profile.integrate does
        values, start = np.concatenate(kinks), np.cumsum(count) - count
        kink_owner = np.repeat(np.arange(count.size), count)
        first = _count_at_most(kink_owner, values, owner, a, strict=False)  # kinks <= a
        inside = np.maximum(_count_at_most(kink_owner, values, owner, b, strict=True) - first, 0)  # in (a, b)
        piece_of = np.repeat(np.arange(a.size), inside + 1)
        piece = np.arange(piece_of.size) - np.repeat(np.cumsum(inside + 1) - (inside + 1), inside + 1)
        kink = start[owner[piece_of]] + first[piece_of] + piece  # the kink after the piece
        last = np.maximum(values.size - 1, 0)
        lower = np.where(piece == 0, a[piece_of], values[np.clip(kink - 1, 0, last)])
        upper = np.where(piece == inside[piece_of], b[piece_of], values[np.clip(kink, 0, last)])
        pieces = gauss_legendre_integral(function, lower, upper, labels=owner[piece_of])
        total = np.zeros(a.size)
        np.add.at(total, piece_of, pieces)  # in order along each interval, as the sum of its pieces
    return np.where(s_from > s_to, -total, total)


def evaluate_batch(profiles, rows, s) -> np.ndarray:
    """``profiles[rows[r]](s[r])`` for every row ``r`` of the 2-d array ``s``: many profiles evaluated together, by
    kind (:class:`_Batch`; the same operations as each profile's own ``evaluate``)."""
    return _Batch(profiles).evaluate(np.asarray(rows, dtype=np.int64), np.asarray(s, dtype=float))


def _count_at_most(key_group, key_value, group, value, strict: bool) -> np.ndarray:
    """For each query ``(group[r], value[r])``: how many keys of its group are ``<= value[r]`` (``< value[r]`` if
    ``strict``) — ``numpy.searchsorted`` (side right; left if strict) within each group, for all groups in one sort
    (the keys of each group sorted).  Exact: only comparisons."""
    n_keys = key_value.size
    tag = np.concatenate([np.full(n_keys, 1 if strict else 0), np.full(value.size, 0 if strict else 1)])
    order = np.lexsort((tag, np.concatenate([key_value, value]), np.concatenate([key_group, group])))
    is_key = order < n_keys
    keys_before = np.cumsum(is_key) - is_key  # keys sorted before each entry
    position = np.empty(order.size, dtype=np.int64)
    position[order] = np.arange(order.size)
    below = keys_before[position[n_keys:]]
    group_start = np.searchsorted(key_group, group, side="left")  # keys of earlier groups (key_group is sorted)
    return below - group_start


def _kind(profile) -> str:
    """Which evaluation of :class:`_Batch` a profile takes: its class's own ``evaluate`` (a subclass with an
    ``evaluate`` of its own is ``other``, evaluated by itself)."""
    method = type(profile).evaluate
    for name, cls in (("constant", Constant), ("linear", Linear), ("exponential", Exponential),
                      ("polynomial", Polynomial), ("product", Product), ("sum", Sum)):
        if method is cls.evaluate:
            return name
    if method is Table.evaluate:
        return "pchip" if profile.interpolation == "pchip" else "table"
    return "other"


class _Batch:
    """Many profiles evaluated together: ``evaluate(rows, s)`` is ``profiles[rows[r]].evaluate(s[r])`` for every
    row r of ``s``, each kind's formula applied to all its rows at once with per-row parameters, in the order of
    operations of the kind's own ``evaluate`` (so the values are the same numbers; a linear table's
    ``numpy.interp`` is written out and may differ by an ulp).  Products and sums evaluate their k-th factors
    (terms) of one exponent as a batch of their own."""

    def __init__(self, profiles):
        groups: dict = {}
        for i, profile in enumerate(profiles):
            groups.setdefault(_kind(profile), []).append(i)
        self.parts = []
        for kind, members in groups.items():
            local = np.full(len(profiles), -1, dtype=np.int64)
            local[members] = np.arange(len(members))
            if len(members) == 1:  # one profile of its kind: its own evaluate, with no per-row parameters to gather
                self.parts.append((local, lambda rows, s, profile=profiles[members[0]]: profile.evaluate(s)))
            else:
                self.parts.append((local, getattr(self, "_" + kind)([profiles[i] for i in members])))

    def evaluate(self, rows, s):
        if len(self.parts) == 1:
            local, part = self.parts[0]
            return part(local[rows], s)
        out = np.empty(s.shape)
        for local, part in self.parts:
            mine = local[rows]
            chosen = np.flatnonzero(mine >= 0)
            if chosen.size:
                out[chosen] = part(mine[chosen], s[chosen])
        return out

    @staticmethod
    def _constant(profiles):
        value = np.array([float(p.value) for p in profiles])

        def evaluate(rows, s):
            out = np.empty(s.shape)
            out[...] = value[rows][:, None]
            return out
        return evaluate

    @staticmethod
    def _linear(profiles):
        proximal = np.array([p.proximal for p in profiles], dtype=float)
        change = np.array([p.distal - p.proximal for p in profiles], dtype=float)
        length = np.array([p.length for p in profiles], dtype=float)
        return lambda rows, s: proximal[rows][:, None] + change[rows][:, None] * (s / length[rows][:, None])

    @staticmethod
    def _exponential(profiles):
        proximal = np.array([p.proximal for p in profiles], dtype=float)
        rate = np.array([p.rate for p in profiles], dtype=float)
        return lambda rows, s: proximal[rows][:, None] * np.exp(rate[rows][:, None] * s)

    @staticmethod
    def _polynomial(profiles):
        ref = np.array([p.ref for p in profiles], dtype=float)
        origin = np.array([0.0 if p.coordinate == "s" else p.length for p in profiles])
        scale = np.array([p.scale for p in profiles], dtype=float)
        degree = max(len(p.coefficients) for p in profiles)
        # highest power first, zeros above a profile's own degree: Horner's steps through them give 0 exactly, and
        # then numpy.polyval's own steps
        c = np.zeros((len(profiles), degree))
        for i, p in enumerate(profiles):
            c[i, degree - len(p.coefficients):] = np.asarray(p.coefficients, dtype=float)[::-1]

        def evaluate(rows, s):
            u = (s - origin[rows][:, None]) / scale[rows][:, None]
            k = c[rows]
            total = k[:, :1] + u * 0
            for j in range(1, degree):
                total = k[:, j:j + 1] + total * u
            return ref[rows][:, None] * total
        return evaluate

    @staticmethod
    def _tables(profiles):
        """The tables' positions concatenated, the owner of each and where each table starts."""
        x = [np.asarray(p.positions, dtype=float) for p in profiles]
        size = np.array([v.size for v in x], dtype=np.int64)
        return np.concatenate(x), np.repeat(np.arange(size.size), size), np.cumsum(size) - size, size

    @classmethod
    def _piece(cls, tables, rows, s):
        """Each point's interval of its table, ``searchsorted(x, s, side="right") - 1`` clipped to the table (the
        edge pieces extend outwards), as an index into the concatenated positions: found for each row's middle
        point (the quadrature's rows lie between kinks), then checked for every point and searched again where
        that is not its interval.  Shape (rows, 1) when one interval serves each whole row."""
        x, x_owner, start, size = tables
        middle = s[:, s.shape[1] // 2]
        k = np.clip(_count_at_most(x_owner, x, rows, middle, strict=False) - 1, 0, size[rows] - 2)
        first, last = k == 0, k == size[rows] - 2
        k = (start[rows] + k)[:, None]
        wrong = np.flatnonzero(~np.all((first[:, None] | (x[k] <= s)) & (last[:, None] | (s < x[k + 1])), axis=1))
        if not wrong.size:
            return k
        k = np.repeat(k, s.shape[1], axis=1)
        owner = np.repeat(rows[wrong], s.shape[1])
        every = np.clip(_count_at_most(x_owner, x, owner, s[wrong].ravel(), strict=False) - 1, 0, size[owner] - 2)
        k[wrong] = (start[owner] + every).reshape(wrong.size, s.shape[1])
        return k

    @classmethod
    def _pchip(cls, profiles):
        tables = cls._tables(profiles)
        c = np.concatenate([p._interpolant[1] for p in profiles], axis=1)  # n - 1 pieces of a table of n points

        def evaluate(rows, s):
            k = cls._piece(tables, rows, s)
            t = s - tables[0][k]
            k = k - rows[:, None]  # the piece: the tables before have one fewer each than their points
            return c[3, k] + t * (c[2, k] + t * (c[1, k] + t * c[0, k]))
        return evaluate

    @classmethod
    def _table(cls, profiles):
        tables = cls._tables(profiles)
        y = np.concatenate([np.asarray(p.values, dtype=float) for p in profiles])

        def evaluate(rows, s):  # numpy.interp's formula
            k = cls._piece(tables, rows, s)
            x = tables[0]
            slope = (y[k + 1] - y[k]) / (x[k + 1] - x[k])
            return slope * (s - x[k]) + y[k]
        return evaluate

    @staticmethod
    def _slots(profiles, parts):
        """For every k and exponent e: the profiles whose k-th part (``parts(p)``: (profile, exponent) pairs) has
        exponent e, and a batch of those parts."""
        slots = []
        for k in range(max((len(parts(p)) for p in profiles), default=0)):
            by_exponent: dict = {}
            for i, p in enumerate(profiles):
                if len(parts(p)) > k:
                    part, e = parts(p)[k]
                    by_exponent.setdefault(e, []).append((i, part))
            for e, members in by_exponent.items():
                local = np.full(len(profiles), -1, dtype=np.int64)
                local[[i for i, _ in members]] = np.arange(len(members))
                slots.append((local, e, _Batch([part for _, part in members])))
        return slots

    @classmethod
    def _product(cls, profiles):
        factor = np.array([float(p.factor) for p in profiles])
        slots = cls._slots(profiles, lambda p: p.factors)

        def evaluate(rows, s):
            result = np.empty(s.shape)
            result[...] = factor[rows][:, None]
            for local, exponent, batch in slots:
                mine = local[rows]
                chosen = np.flatnonzero(mine >= 0)
                if chosen.size == rows.size:
                    result = result * batch.evaluate(mine, s) ** exponent
                elif chosen.size:
                    result[chosen] = result[chosen] * batch.evaluate(mine[chosen], s[chosen]) ** exponent
            return result
        return evaluate

    @classmethod
    def _sum(cls, profiles):
        offset = np.array([float(p.offset) for p in profiles])
        slots = cls._slots(profiles, lambda p: [(term, 1) for term in p.terms])

        def evaluate(rows, s):
            result = np.empty(s.shape)
            result[...] = offset[rows][:, None]
            for local, _, batch in slots:
                mine = local[rows]
                chosen = np.flatnonzero(mine >= 0)
                if chosen.size:
                    result[chosen] = result[chosen] + batch.evaluate(mine[chosen], s[chosen])
            return result
        return evaluate

    @staticmethod
    def _other(profiles):
        def evaluate(rows, s):
            out = np.empty(s.shape)
            for i, profile in enumerate(profiles):
                chosen = np.flatnonzero(rows == i)
                if chosen.size:
                    out[chosen] = profile.evaluate(s[chosen])
            return out
        return evaluate
