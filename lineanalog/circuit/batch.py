"""Element values of many variants of one circuit at once: arrays (variants × cells) instead of a circuit each.

A factor k on a vessel's stiffness E = ∂p/∂A (of any profile) divides every one of its cell compliances
C_k = ∫ ds / E by k and leaves the inertances ∫ ρ/A0 ds and Poiseuille resistances ∫ 8πμ/A0² ds (area only) as
they are, so with the cell counts fixed a variant's cells are the base circuit's with per-vessel factors.  In exact
arithmetic this is the circuit :func:`~lineanalog.circuit.cells.build_circuit` makes of the variant; in floating
point the two differ by the roundings of the two routes (a few ulps of each C_k).
"""

from __future__ import annotations

import math

import numpy as np

from lineanalog.circuit.cells import Circuit

__all__ = ["variant_cell_compliance", "node_compliance", "corrected_cell_values", "scaled_corrected_cell_values",
           "corrected_pi", "corrected_vessel_two_port", "CORRECTED_CELL", "SCALINGS"]


def variant_cell_compliance(circuit: Circuit, stiffness_factor: np.ndarray) -> np.ndarray:
    """Cell compliances (variants, cells) of the variants whose vessel i has its stiffness times
    ``stiffness_factor[:, i]`` (shape (variants, vessels))."""
    factor = np.asarray(stiffness_factor, dtype=float)
    return circuit.cell_compliance[None, :] / factor[:, circuit.cell_vessel]


def node_compliance(circuit: Circuit, cell_compliance: np.ndarray, affine: np.ndarray) -> np.ndarray:
    """Σ of the shunt weights times the compliances of the elastic-wall cells ``affine`` (a cell mask) at every node,
    (variants, nodes): what :func:`~lineanalog.frequency.compiled_tree.element_layout` forms for one circuit, each
    variant's column summed in the same order."""
    part = circuit.shunt_map[:, affine]
    return np.ascontiguousarray((part @ np.ascontiguousarray(cell_compliance[:, affine].T)).T)


# --- the taper-corrected exact cell (fourth order) -----------------------------------------------------------------
GAUSS_NODES = np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])
GAUSS_WEIGHTS = np.array([5.0, 8.0, 5.0]) / 18.0

CORRECTED_CELL = """\
The taper-corrected exact cell: the exact cell (the two-port of the cell's mean uniform line, exp(−Ω₁) with
Ω₁ = ∫ M ds, M = [[0, −z'], [−y', 0]] the line's d(P, Q)/ds = M (P, Q)) with the second Magnus term of the
taper, Ω₂ = ½ ∫∫_{s₂<s₁} [M(s₁), M(s₂)] = (h³/12) [M_s, M̄] + O(h⁵) = α diag(1, −1),
α = (h/12) (Δz Y − Z Δy) (Z = ∫ z' ds, Y = ∫ y' ds, Δz, Δy the changes of z', y' across the cell).  Then
Ω = Ω₁ + Ω₂ = [[α, −Z], [−Y, −α]] is traceless, μ² = α² + Z Y, and the cell's two-port
[P₀, Q₀] = [[A, B], [C, D]] [P₁, Q₁] = exp(−Ω) is

    A = cosh μ − α sinhc μ,  B = Z sinhc μ,  C = Y sinhc μ,  D = cosh μ + α sinhc μ   (AD − BC = 1),

as a π: series B, shunts (D − 1)/B at the proximal end and (A − 1)/B at the distal end — with
cosh μ − 1 = μ² κ(μ²), κ = Σ uⁿ/(2n + 2)!, the shunts are y κ/s ± α(α κ ± s)/(s Z) (s = sinhc μ; the second
term is 0 where α is: at ω = 0).  α = 0 (a uniform vessel) is the exact cell, exact for any length.  The
truncation of the Magnus series after Ω₂ leaves a local error O(h⁵): the cell is of fourth order on tapers
(the exact cell, Ω₂ dropped, of second: :func:`lineanalog.io.cell_counts.taper_error_coefficients`).  Z is
jω L_k + R_k times the R'-weighted 3-point Gauss mean of Womersley's viscous factor (Poiseuille: R_k; both exact
at ω = 0), Y = jω C_k (elastic walls)."""


def corrected_cell_values(vessel, a, b, L, C, R, omega):
    """(Z, Y, α) of the taper-corrected exact cells [a_k, b_k] of ``vessel`` (module's :data:`CORRECTED_CELL`),
    each (nf, cells), from the cells' integrals L_k, C_k, R_k and ω (nf,).  Elastic walls only."""
    from lineanalog.circuit.cells import per_length_immittances
    from lineanalog.physics.losses import poiseuille_resistance_per_length

    if vessel.wall != "elastic":
        raise ValueError(f"vessel '{vessel.name}': the corrected cell takes elastic walls only, not {vessel.wall}")
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    h = b - a
    w = omega[:, None]
    Z = np.empty((omega.size, a.size), dtype=complex)
    Z.real[...] = R[None, :] if vessel.viscous != "none" else 0.0
    np.multiply(w, L[None, :], out=Z.imag)
    Y = np.empty_like(Z)
    Y.real[...] = 0.0
    np.multiply(w, C[None, :], out=Y.imag)
    if vessel.viscous == "womersley":
        points = (0.5 * (a + b)[:, None] + 0.5 * h[:, None] * GAUSS_NODES[None, :]).ravel()
        z, _ = per_length_immittances(vessel, points, omega)
        viscous = (z - 1j * w * vessel.inertance_per_length(points)[None, :]).reshape(omega.size, a.size, 3)
        weight = GAUSS_WEIGHTS * poiseuille_resistance_per_length(vessel.area(points), vessel.viscosity).reshape(
            a.size, 3)
        factor = (viscous * GAUSS_WEIGHTS).sum(axis=-1) / weight.sum(axis=-1)
        Z = 1j * w * L[None, :] + R[None, :] * np.where(w == 0, 1.0, factor)
    za, ya = per_length_immittances(vessel, a, omega)
    zb, yb = per_length_immittances(vessel, b, omega)
    alpha = (h / 12.0) * ((zb - za) * Y - Z * (yb - ya))
    alpha[omega == 0] = 0.0  # Y = Δy = 0: the mean line is the line at ω = 0
    return Z, Y, alpha


SCALINGS = """\
A vessel's area A0 × a (E kept), its length × λ (the profiles stretched with it: the value at λs is the old one
at s), its blood's density × d and viscosity × m.  With the cell count kept, cell k of the variant is [λa_k, λb_k]
and its integrals are the base cell's scaled: L_k = ∫ ρ/A0 ds → λ d L_k / a, C_k = ∫ ds/E → λ C_k,
R_k = ∫ 8πμ/A0² ds → λ m R_k / a² (constant factors come out of the integrals: no quadrature per variant); the
per-length immittances at the stretched edges and Gauss points are the base's points' with area a A0, density
d ρ and viscosity m μ (Womersley's factor is a function of α = r √(ωρ/μ), evaluated anew where a, d or m
change); h → λ h.  The stiffness factor k (y = Y/k, α/k) stays with the compiled kernel.  In exact arithmetic
this is :func:`corrected_cell_values` of the variant's own vessel and cells; in floating point the two differ by
the roundings of the two routes' integrals and products."""


def scaled_corrected_cell_values(vessel, a, b, L, C, R, omega, *, area=1.0, length=1.0, density=1.0,
                                 viscosity=1.0):
    """(Z, Y, α) (variants, nf, cells) of the corrected cells of variants of ``vessel`` (:data:`SCALINGS`), from
    the base cells' [a_k, b_k] and integrals L_k, C_k, R_k, each variant's factors ``area``, ``length``,
    ``density``, ``viscosity`` (variants,) on the vessel: :func:`corrected_cell_values`' arithmetic with the
    variants as a leading axis.  Elastic walls only."""
    from lineanalog.physics.losses import poiseuille_resistance_per_length, series_impedance_per_length

    if vessel.wall != "elastic":
        raise ValueError(f"vessel '{vessel.name}': the corrected cell takes elastic walls only, not {vessel.wall}")
    factors = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=float)) for x in (area, length, density,
                                                                                           viscosity)))
    af, lam, d, m = (x[:, None, None] for x in factors)
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    w = omega[None, :, None]
    h = lam * (b - a)[None, None, :]
    rho, mu = vessel.density * d, vessel.viscosity * m
    L_v = (lam * d / af) * np.asarray(L)[None, None, :]
    C_v = lam * np.asarray(C)[None, None, :]
    R_v = (lam * m / (af * af)) * np.asarray(R)[None, None, :]
    shape = (lam.shape[0], omega.size, a.size)
    Y = np.empty(shape, dtype=complex)
    Y.real[...] = 0.0
    np.multiply(w, C_v, out=Y.imag)
    if vessel.viscous == "womersley":
        h0 = b - a
        points = (0.5 * (a + b)[:, None] + 0.5 * h0[:, None] * GAUSS_NODES[None, :]).ravel()
        areas = af * vessel.area(points)[None, None, :]
        viscous = (series_impedance_per_length("womersley", areas, w, rho, mu) - 1j * w * (rho / areas))
        viscous = viscous.reshape(shape + (3,))
        weight = GAUSS_WEIGHTS * poiseuille_resistance_per_length(areas, mu).reshape(areas.shape[:2] + (a.size, 3))
        factor = (viscous * GAUSS_WEIGHTS).sum(axis=-1) / weight.sum(axis=-1)
        Z = 1j * w * L_v + R_v * np.where(w == 0, 1.0, factor)
    else:
        Z = np.empty(shape, dtype=complex)
        Z.real[...] = R_v if vessel.viscous != "none" else 0.0
        np.multiply(w, L_v, out=Z.imag)
    edges = np.concatenate([a, b[-1:]]) if a.size and np.array_equal(a[1:], b[:-1]) else None
    if edges is not None:  # a vessel's consecutive cells share their edges: each edge once
        z = series_impedance_per_length(vessel.viscous, af * vessel.area(edges)[None, None, :], w, rho, mu)
        z = np.broadcast_to(z, shape[:2] + (edges.size,))
        za, zb = z[..., :-1], z[..., 1:]
        y = 1j * w * (1.0 / vessel.stiffness(edges))[None, None, :]
        ya, yb = y[..., :-1], y[..., 1:]
    else:
        za = series_impedance_per_length(vessel.viscous, af * vessel.area(a)[None, None, :], w, rho, mu)
        zb = series_impedance_per_length(vessel.viscous, af * vessel.area(b)[None, None, :], w, rho, mu)
        ya = 1j * w * (1.0 / vessel.stiffness(a))[None, None, :]
        yb = 1j * w * (1.0 / vessel.stiffness(b))[None, None, :]
    alpha = (h / 12.0) * ((zb - za) * Y - Z * (yb - ya))
    alpha[:, omega == 0] = 0.0  # Y = Δy = 0: the mean line is the line at ω = 0
    return Z, Y, alpha


_SINHC = 1.0 / np.array([math.factorial(2 * n + 1) for n in range(13)], dtype=float)
_KAPPA = 1.0 / np.array([math.factorial(2 * n + 2) for n in range(13)], dtype=float)
SERIES_LIMIT = 4.0
"""Below |μ²| = 4, sinhc μ and κ(μ²) are summed as their series in μ² (13 terms: the next below 1e-22 of the
first); above, from cosh and sinh of μ (no cancellation there)."""


def corrected_pi(Z, y, alpha):
    """(series, proximal shunt, distal shunt) of corrected cells (:data:`CORRECTED_CELL`), y the cells' Y with the
    variant's stiffness factor applied (Y / k, α / k): numpy's reference of the compiled kernel's arithmetic."""
    Z, y, alpha = (np.asarray(x, dtype=complex) for x in (Z, y, alpha))
    u = alpha * alpha + Z * y
    small = np.abs(u) <= SERIES_LIMIT
    s = np.zeros(u.shape, dtype=complex)
    kappa = np.zeros(u.shape, dtype=complex)
    for n in range(12, -1, -1):
        s = s * u + _SINHC[n]
        kappa = kappa * u + _KAPPA[n]
    with np.errstate(all="ignore"):
        mu = np.sqrt(u)
        big_s = np.sinh(mu) / mu
        big_kappa = (np.cosh(mu) - 1.0) / u
    s = np.where(small, s, big_s)
    kappa = np.where(small, kappa, big_kappa)
    base = y * kappa / s
    with np.errstate(all="ignore"):
        extra_1 = np.where(alpha == 0, 0.0, alpha * (alpha * kappa + s) / (s * Z))
        extra_2 = np.where(alpha == 0, 0.0, alpha * (alpha * kappa - s) / (s * Z))
    return Z * s, base + extra_1, base + extra_2


def corrected_vessel_two_port(vessel, n: int, omega) -> np.ndarray:
    """The two-port (nf, 2, 2) of ``vessel`` as ``n`` equal corrected cells, their [[A, B], [C, D]] multiplied
    proximal first: for the count rule's step doubling and the tests."""
    edges = np.arange(n + 1) * (vessel.length / n)
    edges[-1] = vessel.length
    a, b = edges[:-1], edges[1:]
    L = vessel.inertance(a, b) * np.ones(n)
    C = vessel.compliance(a, b) * np.ones(n)
    R = vessel.poiseuille_resistance(a, b) * np.ones(n) if vessel.viscous != "none" else np.zeros(n)
    Z, Y, alpha = corrected_cell_values(vessel, a, b, L, C, R, omega)
    series, y1, y2 = corrected_pi(Z, Y, alpha)
    # π → ABCD: A = 1 + B y2, D = 1 + B y1, C = y1 + y2 + B y1 y2
    T = np.empty(Z.shape + (2, 2), dtype=complex)
    T[..., 0, 0] = 1.0 + series * y2
    T[..., 0, 1] = series
    T[..., 1, 0] = y1 + y2 + series * y1 * y2
    T[..., 1, 1] = 1.0 + series * y1
    out = np.broadcast_to(np.eye(2, dtype=complex), (Z.shape[0], 2, 2)).copy()
    for k in range(n):
        out = out @ T[:, k]
    return out
