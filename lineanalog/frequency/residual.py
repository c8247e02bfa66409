"""Checks of a solve's answer before it is returned: finite values, and backward errors at rounding level.

Both solvers answer the same equations, written in the modified nodal form of :mod:`lineanalog.frequency.sparse`:
per free node n, Kirchhoff's current law y_n P_n + Σ_out Q − Σ_in Q = J_n, and per branch the branch law
P_from − P_to − z Q = 0 (a fixed pressure moves to the right-hand side).  For a computed answer x̂ = (P̂, Q̂) with
residual r = b − A x̂:

normwise backward error (:func:`normwise_backward_error`, the sparse path's check)
    η = ‖r‖∞ / (‖A‖∞ ‖x̂‖∞ + ‖b‖∞): the smallest relative change of A and b, as wholes, that makes x̂ exact.  LU
    with partial pivoting is normwise backward stable, so the sparse path is held to it
    (:data:`lineanalog.frequency.sparse.BACKWARD_ERROR_LIMIT`).
componentwise backward error (:func:`tree_backward_error`, :func:`plan_backward_error`, the tree path's check)
    ω = maxᵢ |rᵢ| / (|A| |x̂| + |b|)ᵢ (Oettli and Prager): the smallest relative change of every single element
    value and source that makes x̂ exact.  The tree elimination is held to this stronger measure because it
    satisfies it (below), and because the normwise one cannot see its known failure: with the pressure of a
    near-short to ground formed as P_p + P_p τ (τ → −1, see :func:`lineanalog.frequency.tree.solve_tree`), the
    node's pressure is rounding of its parent's, its current law is wrong by 10¹⁵ times the flows, yet η stays at
    ε, since ‖A‖∞ holds the near-short's 10²⁵ admittance.  ω is 1 there.

Why the tree elimination is componentwise backward stable, and the bound :func:`tree_limit`
    Each row's residual involves only values computed at that row's own nodes.  Branch law, child k of p:
    P̂_k = fl(P̂_p a/a') or fl(P̂_p (1 + τ)) and Q̂_k = fl(P̂_p b/a'), with a' = fl(a + z b); then
    P̂_p − P̂_k − z Q̂_k = P̂_p (a' − a − z b)/a' + O(ε)(|P̂_k| + |z Q̂_k|), and a' − a − z b is the rounding of a'
    itself, ε (|a| + |z b|): so |r| ≤ c₁ ε (|P̂_p| + |P̂_k| + |z| |Q̂_k|), the row's (|A||x̂|) (the sum form is used
    only where |τ| ≤ 1/2, where 1 + τ does not cancel).  Current law at p with d children: Q̂_in = P̂_pp b_p/a'_p
    where b_p/a_p is y_p + Σ b_c/a'_c summed with d + 1 roundings, so |r| ≤ (d + c₂) ε (|y_p P̂_p| + Σ|Q̂| + |J|).
    The compiled kernels' P = λ a, Q = λ b along a run have the same residuals: λ (a' − a − z b) and
    λ (b_p − y a' − b).  Rounding of earlier rows does not enter, so no growth factor and no n of the whole
    circuit appears: the residual of a row of n_i terms is within γ-type bounds c n_i ε of that row's terms, and
    evaluating r in floating point adds at most n_i ε more (Higham, *Accuracy and Stability of Numerical
    Algorithms*, 2nd ed., §3.1 and §7.2).  The limit is :data:`TREE_BACKWARD_ERROR_FACTOR` n ε, n the longest row
    (the largest number of branches at a node, plus two), with c = 32 covering c₁, c₂, the few roundings of the
    element values (z = R + jωL + a tabulated part, formed again here, perhaps in another order: a few ε |z|) and
    the complex products (√2 γ₄ each).  The compiled kernels keep the sum form P_p + P_p τ wherever
    |1 + τ| = |a/a'| ≥ 1e-3 (:mod:`lineanalog.frequency.kernels.forward_sweep` hands the rest to the numpy path):
    there P̂_k carries the rounding of P̂_p, ε |P̂_p| = ε |P̂_k| / |1 + τ| ≤ 1e3 ε |P̂_k|, and the rows holding it
    a backward error up to about 1e3 c₁ ε; their limit is :data:`COMPILED_BACKWARD_ERROR_FACTOR` n ε, c = 4096.
    Measured on the bundled networks, the literature trees and the fuzzer's near-shorts, ω stays below 3 n ε
    (numpy) and 60 n ε (compiled: a one-cell Womersley vessel 4 wavelengths long, 275 ε); the unguarded
    near-short gives 1, a corrupted value about its relative error.

Magnitudes of complex values are taken as |Re x| + |Im x| (:func:`magnitude`), within √2 of the modulus and
without its square root (the compiled check, 81 frequencies of the 55-artery tree: 50 → 3 ms): ω is then the
backward error for perturbations measured so, within √2 of the usual one, which c absorbs.

Cost: one more pass over P and Q, O(nodes × frequencies); on the compiled path 20–40 ns per node and frequency on
the project's loaded 2-core machine, 13–47 % of a solve of the 55- and 56-artery trees at 81 and 1000 frequencies
(benchmarks/README.md); computing it inside the back substitution would make it a few per cent.  The compiled path's
``outputs="input"`` and site solves do not make every node's P and Q, and are checked for finite values only.

The loop method (:mod:`lineanalog.frequency.loops`) is checked by the same rows and the same c, each row measured
against the magnitudes its values were formed from (:func:`lineanalog.frequency.loops.solve_loops` derives it), with
n the longest row, a chord's row of its k × k system counted (:func:`loop_limit`); its compiled kernel measures it
as it substitutes back, in the same pass.

Below the underflow threshold rounding is absolute, not relative: at most half the spacing of the subnormal
numbers, ε × the smallest normal number, an operation.  So row i is measured as |rᵢ| / ((|A||x̂| + |b|)ᵢ + n_i
× the smallest normal number), which for a normal scale is the plain ratio and for a row of subnormal values
(a pressure of 1e-310) is within c ε too; a row of zeros (a closed end's flow) measures 0.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from lineanalog.errors import SolveError

EPS = float(np.finfo(float).eps)
TINY = float(np.finfo(float).tiny)
TREE_BACKWARD_ERROR_FACTOR = 32.0
"""c of the numpy tree path's limit c n ε (see the module's docstring for its derivation)."""
COMPILED_BACKWARD_ERROR_FACTOR = 4096.0
"""c of the compiled tree path's limit c n ε: its back substitution keeps the sum form down to |1 + τ| = 1e-3
(module docstring)."""


# --- finite values ----------------------------------------------------------------------------------------------
def check_finite(values: np.ndarray, names, what: str, f: np.ndarray) -> None:
    """Refuse an (nf, k) result with a NaN or an infinity, naming its column (``names[j]``, e.g. ``"node 'a'"``)
    and frequency: every finite netlist gives finite element values, but their products can leave floating point
    (an amplitude of 1e308, a density of 5e-324) and the solve then returns NaN or inf without an error of its own.
    One pass over the array (17 ms for 10⁷ complex values here, against 50 ms for the compiled solve that made
    them).  ``names`` may be a callable of the column index."""
    if np.isfinite(values.view(float)).all():
        return
    bad = ~np.isfinite(values)
    row = int(np.flatnonzero(bad.any(axis=1))[0])
    column = int(np.flatnonzero(bad[row])[0])
    place = names(column) if callable(names) else names[column]
    raise SolveError(f"the {what} at {place} is {values[row, column]} at {f[row]:g} Hz: the element values or "
                     "the source amplitude leave floating point (check the netlist for extreme values: "
                     "amplitudes, densities, areas or viscosities many orders of magnitude from physiological)")


# --- backward errors --------------------------------------------------------------------------------------------
def normwise_backward_error(matrix, x: np.ndarray, rhs: np.ndarray) -> float:
    """‖A x − b‖∞ / (‖A‖∞ ‖x‖∞ + ‖b‖∞) of one system (a SciPy sparse or dense matrix); 0 for an all-zero one."""
    residual = matrix @ x - rhs
    if sp.issparse(matrix):
        import scipy.sparse.linalg as spla  # (the sparse path's only: it imports scipy.linalg, ~0.1 s)

        norm = spla.norm(matrix, np.inf)
    else:
        norm = np.linalg.norm(matrix, np.inf)
    scale = norm * np.max(np.abs(x), initial=0.0) + np.max(np.abs(rhs), initial=0.0)
    return float(np.max(np.abs(residual)) / scale) if scale > 0 else 0.0


def magnitude(x: np.ndarray) -> np.ndarray:
    """|Re x| + |Im x| (module docstring)."""
    return np.abs(x.real) + np.abs(x.imag)


def componentwise(residual: np.ndarray, scale: np.ndarray, terms) -> np.ndarray:
    """|rᵢ| / (scaleᵢ + termsᵢ × the smallest normal number) (module docstring): the plain ratio for normal
    scales, within c ε for rows of subnormal values, 0 for a row of zeros."""
    return magnitude(residual) / (scale + np.asarray(terms, dtype=float) * TINY)


def tree_limit(circuit, compiled: bool = False) -> float:
    """The largest componentwise backward error the tree path accepts: c n ε, n the longest row, c for the numpy
    or the ``compiled`` path (module docstring)."""
    factor = COMPILED_BACKWARD_ERROR_FACTOR if compiled else TREE_BACKWARD_ERROR_FACTOR
    return factor * (_degrees(circuit).max(initial=0) + 2) * EPS


def loop_limit(circuit, n_chords: int) -> float:
    """The largest backward error the loop method accepts, :data:`TREE_BACKWARD_ERROR_FACTOR` n ε with n the
    longest row: a node's branches plus two, or a chord's system row, k + 2 (its derivation is in
    :func:`lineanalog.frequency.loops.solve_loops`)."""
    return TREE_BACKWARD_ERROR_FACTOR * loop_terms(circuit, n_chords) * EPS


def loop_terms(circuit, n_chords: int) -> int:
    """The longest row of the loop method's check (:func:`loop_limit`)."""
    return int(max(_degrees(circuit).max(initial=0) + 2, n_chords + 2))


def _degrees(circuit) -> np.ndarray:
    return np.bincount(np.concatenate([circuit.branch_from, circuit.branch_to]), minlength=circuit.n_nodes)


def _incidence(circuit):
    """(n_nodes, n_branches) signed incidence (+1 at a branch's from node, −1 at its to node) and its |·|, kept by
    the circuit (as its cached properties are)."""
    kept = circuit.__dict__.get("_incidence")
    if kept is not None:
        return kept
    nb = circuit.n_branches
    rows = np.concatenate([circuit.branch_from, circuit.branch_to])
    columns = np.concatenate([np.arange(nb), np.arange(nb)])
    signed = sp.csr_matrix((np.concatenate([np.ones(nb), -np.ones(nb)]), (rows, columns)),
                           shape=(circuit.n_nodes, nb))
    circuit.__dict__["_incidence"] = kept = (signed, abs(signed))
    return kept


def tree_backward_error(circuit, excitation, pressure: np.ndarray, flow: np.ndarray, law_scale=None,
                        pressure_size=None, flow_size=None):
    """The componentwise backward error of a tree solve, per frequency of ``excitation``: (ω (nf,), the row of the
    largest residual (nf,): ``2 node`` for the current law at a node, ``2 branch + 1`` for a branch law).

    The scales are (|A||x̂| + |b|)ᵢ unless given: ``law_scale`` (nf, branches) for the branch laws, and the
    magnitudes ``pressure_size`` (nf, nodes) and ``flow_size`` (nf, branches) that the current laws' scales are
    formed from, in place of |P̂| and |Q̂| (the loop method's, :func:`lineanalog.frequency.loops.solve_loops`)."""
    signed, absolute = _incidence(circuit)
    bf, bt = circuit.branch_from, circuit.branch_to
    nf = pressure.shape[0]
    law = pressure[:, bf] - pressure[:, bt] - excitation.series * flow
    p_size = magnitude(pressure) if pressure_size is None else pressure_size
    q_size = magnitude(flow) if flow_size is None else flow_size
    if law_scale is None:
        law_scale = p_size[:, bf] + p_size[:, bt] + magnitude(excitation.series) * q_size
    law_w = componentwise(law, law_scale, 3)
    kcl = excitation.shunt * pressure - excitation.injection + (signed @ flow.T).T
    kcl_scale = (magnitude(excitation.shunt) * p_size + magnitude(excitation.injection)
                 + (absolute @ q_size.T).T)
    kcl_w = componentwise(kcl, kcl_scale, _degrees(circuit) + 2)
    if excitation.fixed:
        kcl_w[:, list(excitation.fixed)] = 0.0  # a fixed node's flow to ground is whatever arrives
    kcl_w = kcl_w if kcl_w.size else np.zeros((nf, 1))
    law_w = law_w if law_w.size else np.zeros((nf, 1))
    worst_kcl, worst_law = np.argmax(kcl_w, axis=1), np.argmax(law_w, axis=1)
    eta_kcl = np.take_along_axis(kcl_w, worst_kcl[:, None], axis=1)[:, 0]
    eta_law = np.take_along_axis(law_w, worst_law[:, None], axis=1)[:, 0]
    eta = np.maximum(eta_kcl, eta_law)
    row = np.where(eta_law > eta_kcl, 2 * worst_law + 1, 2 * worst_kcl)
    return eta, row


def check_backward_error(circuit, f: np.ndarray, eta: np.ndarray, row: np.ndarray, limit: float,
                         solver: str = "tree") -> None:
    """Refuse a solve whose backward error ``eta`` (nf,) exceeds ``limit`` at some frequency: one SolveError naming
    the frequency of the largest and the node whose equation has the largest residual there (``row`` as
    :func:`tree_backward_error` numbers them).  The network's file is put in front by :func:`solve`."""
    if not np.any(eta > limit):  # NaN never exceeds: check_finite has run before
        return
    i = int(np.argmax(np.where(np.isnan(eta), -np.inf, eta)))
    kind, index = divmod(int(row[i]), 2)[::-1]
    if kind == 0:
        place = f"Kirchhoff's current law at node '{circuit.node_names[index]}'"
    else:
        place = (f"the branch law between nodes '{circuit.node_names[circuit.branch_from[index]]}' and "
                 f"'{circuit.node_names[circuit.branch_to[index]]}'")
    raise SolveError(f"the {solver} solve lost accuracy at {f[i]:g} Hz: {place} has a backward error of "
                     f"{eta[i]:.1e}, above the rounding bound {limit:.1e}; the element values there span more "
                     "than double precision carries (check the netlist for extreme values), or this is a bug to "
                     "report")
