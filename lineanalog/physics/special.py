"""Elementary functions with removable singularities filled exactly: the propagation factors of exact cells and
of the continuous line (:mod:`lineanalog.circuit.cells`, :mod:`lineanalog.physics.theory`)."""

from __future__ import annotations

import numpy as np

__all__ = ["sinhc", "tanhc"]


def sinhc(x):
    """sinh(x)/x with the removable singularity at 0 filled exactly (series below |x| = 1e-3)."""
    x = np.asarray(x, dtype=complex)
    small = np.abs(x) < 1e-3
    safe = np.where(small, 1.0, x)
    x2 = x * x
    # Taylor series 1 + x²/6 + x⁴/120: the next term is below 1e-17 for |x| < 1e-3.
    return np.where(small, 1.0 + x2 / 6.0 + x2 * x2 / 120.0, np.sinh(safe) / safe)


def tanhc(x):
    """tanh(x)/x with the removable singularity at 0 filled exactly (series below |x| = 1e-3)."""
    x = np.asarray(x, dtype=complex)
    small = np.abs(x) < 1e-3
    safe = np.where(small, 1.0, x)
    x2 = x * x
    # Taylor series 1 - x²/3 + 2x⁴/15: the next term is below 1e-17 for |x| < 1e-3.
    return np.where(small, 1.0 - x2 / 3.0 + 2.0 * x2 * x2 / 15.0, np.tanh(safe) / safe)
