"""Element values of many variants of one circuit at once: arrays (variants × cells) instead of a circuit each.

A factor k on a vessel's stiffness E = ∂p/∂A (of any profile) divides every one of its cell compliances
C_k = ∫ ds / E by k and leaves the inertances ∫ ρ/A0 ds and Poiseuille resistances ∫ 8πμ/A0² ds (area only) as
they are, so with the cell counts fixed a variant's cells are the base circuit's with per-vessel factors.  In exact
arithmetic this is the circuit :func:`~lineanalog.circuit.cells.build_circuit` makes of the variant; in floating
point the two differ by the roundings of the two routes (a few ulps of each C_k).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lineanalog.circuit.cells import Circuit

__all__ = ["variant_cell_compliance", "node_compliance", "corrected_cell_values", "CellTable", "cell_table",
           "table_cell_values", "corrected_pi", "corrected_vessel_two_port", "CORRECTED_CELL", "SCALINGS"]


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
at ω = 0), Y = jω C_k (elastic walls); Womersley's z' at the edges is jωρ/A0 + R' φ, φ
(:func:`lineanalog.physics.losses.womersley_viscous_factor`) as at the Gauss points."""


def corrected_cell_values(vessel, a, b, L, C, R, omega):
    """(Z, Y, α) of the taper-corrected exact cells [a_k, b_k] of ``vessel`` (module's :data:`CORRECTED_CELL`),
    each (nf, cells), from the cells' integrals L_k, C_k, R_k and ω (nf,).  Elastic walls only.

    :func:`table_cell_values` with every factor 1 (exact: each scaling is then a product by 1.0), so
    that a variant formed from a base and the variant's own network take the same arithmetic."""
    a, b = np.atleast_1d(np.asarray(a, dtype=float)), np.atleast_1d(np.asarray(b, dtype=float))
    if a.size and np.array_equal(a[1:], b[:-1]):  # consecutive cells: each edge once
        table = cell_table([vessel], [np.concatenate([a, b[-1:]])], L, C, R)
    else:  # separate cells (a site's partial cell): each its own two edges
        table = cell_table([vessel] * a.size, [np.array([x, y]) for x, y in zip(a, b)], L, C, R)
        table.vessel[:] = 0
    return tuple(x[0] for x in table_cell_values(table, omega))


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


@dataclass
class CellTable:
    """What :func:`table_cell_values` needs of corrected cells, variant-independent, per cell: [a, b], the
    integrals L, C, R, the vessel, its viscous model (0 none, 1 Poiseuille, 2 Womersley), density and
    viscosity, the areas at the 3 Gauss points, and the indices of its two edges into the edge arrays (area and
    1/E there; consecutive cells of a vessel share an edge)."""

    a: np.ndarray
    b: np.ndarray
    L: np.ndarray
    C: np.ndarray
    R: np.ndarray
    vessel: np.ndarray
    viscous: np.ndarray
    density: np.ndarray
    viscosity: np.ndarray
    point_area: np.ndarray
    edge_a: np.ndarray
    edge_b: np.ndarray
    edge_area: np.ndarray
    edge_compliance: np.ndarray

    def cell_of_edge(self) -> np.ndarray:
        """The cell each edge takes its factors from (an edge two cells share: the later one, as both have the
        same vessel)."""
        cells = np.zeros(self.edge_area.size, dtype=np.int64)
        cells[self.edge_a] = np.arange(self.a.size)
        cells[self.edge_b] = np.arange(self.a.size)
        return cells


_VISCOUS = {"none": 0, "poiseuille": 1, "womersley": 2}


def cell_table(vessels, bounds, L, C, R) -> CellTable:
    """The :class:`CellTable` of consecutive cells ``bounds[i]`` (the cell edges, (n_i + 1,)) of each of
    ``vessels``, with their integrals L, C, R (all cells, vessel by vessel).  Elastic walls only."""
    parts = {key: [] for key in ("a", "b", "vessel", "viscous", "density", "viscosity", "point_area", "edge_a",
                                 "edge_b", "edge_area", "edge_compliance")}
    edges = 0
    for i, (vessel, edge) in enumerate(zip(vessels, bounds)):
        if vessel.wall != "elastic":
            raise ValueError(f"vessel '{vessel.name}': the corrected cell takes elastic walls only, not "
                             f"{vessel.wall}")
        edge = np.asarray(edge, dtype=float)
        a, b = edge[:-1], edge[1:]
        n = a.size
        points = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * GAUSS_NODES[None, :]
        parts["a"].append(a)
        parts["b"].append(b)
        parts["vessel"].append(np.full(n, i, dtype=np.int64))
        parts["viscous"].append(np.full(n, _VISCOUS[vessel.viscous], dtype=np.int64))
        parts["density"].append(np.full(n, vessel.density))
        parts["viscosity"].append(np.full(n, vessel.viscosity))
        parts["point_area"].append(vessel.area(points.ravel()).reshape(n, 3))
        parts["edge_a"].append(edges + np.arange(n))
        parts["edge_b"].append(edges + 1 + np.arange(n))
        parts["edge_area"].append(vessel.area(edge))
        parts["edge_compliance"].append(1.0 / vessel.stiffness(edge))
        edges += n + 1
    joined = {key: (np.concatenate(value) if value else np.zeros(0)) for key, value in parts.items()}
    joined["point_area"] = joined["point_area"].reshape(-1, 3)
    for key in ("vessel", "viscous", "edge_a", "edge_b"):
        joined[key] = joined[key].astype(np.int64)
    return CellTable(L=np.asarray(L, dtype=float), C=np.asarray(C, dtype=float), R=np.asarray(R, dtype=float),
                     **joined)


def _base_phi(table: CellTable, omega) -> tuple:
    """Womersley's factor (nf, edges) at the table's Womersley edges and (nf, points) at its Womersley cells'
    Gauss points, with no factor applied; kept on the table for its last ω."""
    from lineanalog.physics.losses import womersley_viscous_factor

    kept = table.__dict__.get("_phi")
    if kept is not None and np.array_equal(kept[0], omega):
        return kept[1]
    womersley = np.flatnonzero(table.viscous == 2)
    cell_of_edge = table.cell_of_edge()
    edges = np.flatnonzero(table.viscous[cell_of_edge] == 2)
    w = omega[:, None]
    c = cell_of_edge[edges]
    at_edges = womersley_viscous_factor(table.edge_area[edges][None, :], w, table.density[c][None, :],
                                        table.viscosity[c][None, :])
    points = table.point_area[womersley].ravel()
    owner = np.repeat(womersley, 3)
    at_points = womersley_viscous_factor(points[None, :], w, table.density[owner][None, :],
                                         table.viscosity[owner][None, :])
    value = (np.array(np.broadcast_to(at_edges, (omega.size, edges.size))),
             np.array(np.broadcast_to(at_points, (omega.size, points.size))))
    table.__dict__["_phi"] = (omega.copy(), value)
    return value


def _phi_where_changed(base, changed, area, density, viscosity, omega):
    """(variants, nf, n) Womersley factors: the base's (nf, n) where ``changed`` (variants, n) is False, else
    evaluated at the variant's ``area``, ``density``, ``viscosity`` (variants, n) — one call for all."""
    from lineanalog.physics.losses import womersley_viscous_factor

    out = np.repeat(base[None], changed.shape[0], axis=0)
    rows, cols = np.nonzero(changed)
    if rows.size:
        out[rows, :, cols] = womersley_viscous_factor(area[rows, cols][:, None], omega[None, :],
                                                      density[rows, cols][:, None], viscosity[rows, cols][:, None])
    return out


def table_cell_values(table: CellTable, omega, *, area=None, length=None, density=None, viscosity=None):
    """(Z, Y, α) (variants, nf, cells) of the corrected cells of ``table`` for variants whose vessel i has its
    area, length, density and viscosity times ``area[:, i]`` … (variants, vessels; None: 1) — :data:`SCALINGS`,
    every cell of every variant in one pass (one evaluation of Womersley's factor for all of them)."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    given = [x for x in (area, length, density, viscosity) if x is not None]
    v = np.asarray(given[0]).shape[0] if given else 1

    def per_cell(x):  # (variants, 1, cells) of a vessel factor
        if x is None:
            return np.ones((v, 1, table.a.size))
        return np.asarray(x, dtype=float)[:, table.vessel][:, None, :]

    af, lam, d, m = (per_cell(x) for x in (area, length, density, viscosity))
    w = omega[None, :, None]
    shape = (v, omega.size, table.a.size)
    h = lam * (table.b - table.a)
    rho, mu = table.density * d, table.viscosity * m
    L_v = (lam * d / af) * table.L
    C_v = lam * table.C
    R_v = (lam * m / (af * af)) * table.R
    Y = np.empty(shape, dtype=complex)
    Y.real[...] = 0.0
    np.multiply(w, C_v, out=Y.imag)
    Z = np.empty(shape, dtype=complex)
    Z.real[...] = np.where(table.viscous > 0, R_v, 0.0)
    np.multiply(w, L_v, out=Z.imag)
    # z' at the edges: jωρ/A0, + R' (Poiseuille), + R' φ (Womersley); each edge's factors are its cell's
    n_edges = table.edge_area.size
    cell_of_edge = table.cell_of_edge()
    e_area = af[..., cell_of_edge] * table.edge_area
    e_rho, e_mu = rho[..., cell_of_edge], mu[..., cell_of_edge]
    e_kind = table.viscous[cell_of_edge]
    inertia = 1j * w * (e_rho / e_area)
    resistance = 8.0 * np.pi * e_mu / (e_area * e_area)
    z = np.array(np.broadcast_to(inertia, shape[:2] + (n_edges,)))
    z += np.where(e_kind == 1, resistance, 0.0)
    womersley = np.flatnonzero(table.viscous == 2)
    if womersley.size:
        # φ is a function of α² = A0 ω ρ / (π μ): where a d / m is 1 (a length, or nothing, changed) its inputs
        # are the base's bit for bit, and so is φ, kept from the base's evaluation
        same = (af * d / m)[:, 0, :] == 1.0
        if np.any(same):
            base_phi = _base_phi(table, omega)
        else:  # every entry evaluated anew
            base_phi = (np.zeros((omega.size, np.count_nonzero(e_kind == 2)), dtype=complex),
                        np.zeros((omega.size, 3 * womersley.size), dtype=complex))
        wom_edges = np.flatnonzero(e_kind == 2)
        phi = _phi_where_changed(base_phi[0], ~same[:, cell_of_edge[wom_edges]], e_area[:, 0, wom_edges],
                                 e_rho[:, 0, wom_edges], e_mu[:, 0, wom_edges], omega)
        z[..., wom_edges] += resistance[..., wom_edges] * phi
        p_area = af[..., womersley, None] * table.point_area[womersley]
        p_rho, p_mu = rho[..., womersley, None], mu[..., womersley, None]
        p_resistance = 8.0 * np.pi * p_mu / (p_area * p_area)
        changed = np.repeat(~same[:, womersley], 3, axis=1)
        phi = _phi_where_changed(base_phi[1], changed, p_area[:, 0].reshape(v, -1),
                                 np.broadcast_to(p_rho[:, 0], p_area[:, 0].shape).reshape(v, -1),
                                 np.broadcast_to(p_mu[:, 0], p_area[:, 0].shape).reshape(v, -1),
                                 omega).reshape(v, omega.size, womersley.size, 3)
        factor = ((p_resistance * phi) * GAUSS_WEIGHTS).sum(axis=-1) / (GAUSS_WEIGHTS * p_resistance).sum(axis=-1)
        Z[..., womersley] = 1j * w * L_v[..., womersley] + R_v[..., womersley] * np.where(w == 0, 1.0, factor)
    y = 1j * w * table.edge_compliance
    za, zb = z[..., table.edge_a], z[..., table.edge_b]
    alpha = (h / 12.0) * ((zb - za) * Y - Z * (y[..., table.edge_b] - y[..., table.edge_a]))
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
