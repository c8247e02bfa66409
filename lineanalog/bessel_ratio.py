r"""Compiled (numba) Womersley ratio w(α) = (Λ²/8) J0(Λ)/J2(Λ), Λ = α j^{3/2}, for 1 < α ≤ 1e6.

:func:`lineanalog.losses.womersley_series_impedance_per_length` needs w at every cell and frequency of a network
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

Against ``jve`` over α ∈ (1, 1e6] both agree to 1.5e-15 relative (tests/test_bessel_ratio.py); against
40-digit mpmath values the largest error found in review was 6.7e-16.  The series below
α = 1 and the boundary-layer expansion above 1e6 stay in :mod:`lineanalog.losses`.
"""

from __future__ import annotations

import cmath
import math
import os

import numba as nb
import numpy as np

__all__ = ["womersley_middle", "HANKEL_ALPHA_MIN"]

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


@nb.njit(cache=True, nogil=True)
def _middle(alpha, out):
    for i in range(alpha.size):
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
    from .kernels import thread_pool

    pieces = min(os.cpu_count() or 1, 8)
    bounds = np.linspace(0, alpha.size, pieces + 1).astype(int)
    futures = [thread_pool().submit(_middle, alpha[a:b], out[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]
    for future in futures:
        future.result()
    return out
