"""The admittance of Windkessel terminations at many frequencies, for
:func:`lineanalog.frequency.assembly._boundary` (the arithmetic of its numpy form, bit for bit).

Imports numpy and numba only.
"""

from __future__ import annotations

import numba as nb
import numpy as np


# R1 = R2 = 0 gives inf/NaN for the caller to name
@nb.njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def windkessel_admittance(omega, total, tau1, tau2, r2_squared_c, out, columns):
    """``out[f, columns[k]]`` = (R + ω²τ1τ2 + jωR2²C) / (R² + ω²τ1²) of Windkessel k (R = R1 + R2, τ1 = R1R2C,
    τ2 = R2C, R2²C given), the arithmetic of :func:`lineanalog.frequency.assembly._boundary`'s numpy form, bit for bit.

    Per frequency the real and imaginary parts go to two short contiguous rows first, a loop LLVM turns into
    SIMD code, and then into ``out``: stored straight into the complex columns, the loop had run one value at a
    time (28 Windkessels, F = 1000: 63 → 32 µs, about 1.1 ns a value, bound by the two divisions; numpy's
    temporaries of (frequencies × 28) had taken 16 ns a value)."""
    n = columns.size
    real = np.empty(n)
    imag = np.empty(n)
    for f in range(omega.size):
        w = omega[f]
        w2 = w * w
        for k in range(n):
            denominator = total[k] * total[k] + w2 * (tau1[k] * tau1[k])
            real[k] = (total[k] + w2 * (tau1[k] * tau2[k])) / denominator
            imag[k] = w * r2_squared_c[k] / denominator
        for k in range(n):
            out[f, columns[k]] = complex(real[k], imag[k])
