"""Networks with a few loops at the tree's speed: a spanning tree and the flows of its chords.

A circuit with loops is a spanning tree (here the breadth-first tree from the source, so the chords' ends lie
near it) plus k *chord* branches, one per independent loop (k = branches − nodes + 1).  With the chord flows
q_d taken as unknown injections (−q_d at the chord's ``from`` end, +q_d at its ``to`` end), the tree is linear in
them: P = P⁰ + Σ_d q_d Pᵈ, where P⁰ answers the source alone and Pᵈ a unit flow round chord d's cut.  Each
chord's own branch law, P_from − P_to = z_d q_d, then gives the k × k system

    (Z + Eᵀ Y_T⁻¹ E) q = Eᵀ P⁰,        Z = diag(z_d),  (Eᵀ Y_T⁻¹ E)_de = −(Pᵉ_from(d) − Pᵉ_to(d)),

the Schur complement of the tree in the modified nodal equations (the loop impedance matrix: z_d plus the
tree's transfer impedance between the chord's ends, symmetric, its real part positive semi-definite for a
passive network).  One elimination of the tree serves all k + 1 right-hand sides: the projective state (a, b)
of :mod:`lineanalog.frequency.tree` (Q_in = (b P − c) / a for a subtree) carries a Norton term c per right-hand
side, and c is non-zero only at the ancestors of the chords' ends (and, for the source, at the root), so the
extra work is (k + 1) × those ancestors; their pressures are substituted back for every column, the k × k
system is solved by Gaussian elimination with partial pivoting, and one back substitution of the whole tree
with the superposed Norton terms gives every node.  No division but those of the tree's own back substitution
and of the dense solve, and each step's rescale is an exact power of two as in the tree path.

Frequencies where a step meets an exact zero (a short to an open end at ω = 0, an exactly singular loop matrix)
are solved again with the sparse LU (:mod:`lineanalog.frequency.sparse`), which solves or names them; the
steady (ω = 0) cases with no unique solution (a loop without resistance) are refused first by
:func:`~lineanalog.frequency.assembly.check_steady`, as on every path.

Every solve is checked before it is returned, as on the tree path (issue 22): each row of the nodal equations,
the chords' branch laws included, against the magnitudes its values were formed from and the limit
:func:`~lineanalog.frequency.residual.loop_limit`, else one SolveError naming the frequency and the node or branch
(:func:`solve_loops` derives the measure; the compiled kernel takes it as it substitutes back).

Densely meshed graphs take the sparse LU instead (:func:`worth_loops`): the loop method's extra work grows as
k × (ancestors of the chords' ends) + k³/3 per frequency, the sparse LU's fill as the mesh's separators.

Two implementations, equal to rounding: the compiled kernel (:mod:`lineanalog.frequency.kernels`; element
values formed in the loop from the tree path's :class:`~lineanalog.frequency.compiled_tree.ElementLayout`) and
:func:`solve_loops` in numpy on an :class:`~lineanalog.frequency.assembly.Excitation` (also in
``np.clongdouble``, an extended-precision reference of the same circuit).  They differ in one step: the kernel
carries the k + 1 columns only through the ancestors that branch or hold a chord's end, and each unbranched
chain of the others (most of them: 2,191 of 2,223 on PWDB) as one two-port for all columns (the columns' Norton
terms one factor G times the chain bottom's, their pressures α Pʲ_top + β cʲ_bottom), recovering the chain's
pressures and Norton terms from its ends once the chord flows are known
(:mod:`lineanalog.frequency.kernels.loops`); the numpy form keeps every column at every ancestor, an independent
check of that composition (tests/frequency/test_loops.py).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from lineanalog.circuit import graph
from lineanalog.circuit.cells import Circuit
from lineanalog.errors import SolveError
from lineanalog.frequency import memory
from lineanalog.frequency.assembly import Excitation, assemble, check_steady, flow_samples
from lineanalog.frequency.compiled_tree import _check_steady_once, _plan_tables, element_layout, kept_plan
from lineanalog.frequency.sparse import solve_sparse
from lineanalog.model.boundary import Open

MAX_CHORDS = 64
"""At most this many chords for the loop method (its dense system costs k³/3 per frequency: 87,000 at 64)."""

WORK_RATIO = 16
"""The loop method is used while its extra work per frequency, (k + 1) × (ancestors of the chords' ends), is at
most this many times the tree's own (the nodes): beyond it a mesh is dense enough for the sparse LU (whose cost
per frequency, set-up included, is some 50–100 times the compiled tree's on the bundled networks)."""


@dataclass
class LoopPlan:
    """A circuit's spanning tree and chords, laid out for :func:`solve_loops` and the compiled kernel.

    Positions are the breadth-first order of the spanning tree from the source (every node after its parent):
    ``order[k]`` the node at position k, ``ppos[k]`` its parent's position, ``branch[k]`` and ``sign[k]`` the tree
    branch joining them and its direction (+1: from the parent to k).  ``chords`` are the other branches, their
    ends at positions ``chord_from``/``chord_to``; ``anc[k]`` numbers the positions that are an end of a chord or
    an ancestor of one (−1 for the rest), in increasing position, and ``anc_pos`` is its inverse.
    """

    order: np.ndarray
    ppos: np.ndarray
    branch: np.ndarray
    sign: np.ndarray
    position: np.ndarray
    chords: np.ndarray
    chord_from: np.ndarray
    chord_to: np.ndarray
    anc: np.ndarray
    anc_pos: np.ndarray
    is_open: np.ndarray
    # the element values in position order (for the kernel) and the tables' maps (for _plan_tables)
    R: np.ndarray
    L: np.ndarray
    C: np.ndarray
    zcol: np.ndarray
    ycol: np.ndarray
    chord_R: np.ndarray
    chord_L: np.ndarray
    chord_zcol: np.ndarray
    tabulated: np.ndarray
    z_extra: sp.csr_matrix
    y_extra: sp.csr_matrix
    ky: int
    womersley_groups: list
    z_womersley: sp.csr_matrix
    n_terminal_columns: int
    boundary_layout: dict
    sample_c: np.ndarray
    sample_col: np.ndarray
    samples_are_branches: bool
    last_child: np.ndarray = None  # position k is its parent's last child (children are consecutive)
    leaf: np.ndarray = None  # position k has no child
    voigt_ptr: np.ndarray = None  # position k's Voigt-wall shunt terms: voigt_c, voigt_tau[ptr[k] … ptr[k + 1] − 1]
    voigt_c: np.ndarray = None
    voigt_tau: np.ndarray = None
    termination_layout: tuple = ()
    element_zcol: np.ndarray = None  # the xz columns of the elements between nodes (Circuit.element_branch order)

    @property
    def n_chords(self) -> int:
        return int(self.chords.size)

    @property
    def work(self) -> int:
        """The loop method's extra work per frequency beyond the tree's: (k + 1) × the ancestors' rows."""
        return (self.n_chords + 1) * int(self.anc_pos.size)


_PLANS: dict = {}


def loop_plan(circuit: Circuit) -> LoopPlan | None:
    """The :class:`LoopPlan` of a connected circuit, kept while the circuit lives (made again when its source or
    the layout of its terminations changes, as :func:`~lineanalog.frequency.compiled_tree.tree_plan`); None for
    a circuit in several pieces (the sparse LU then names its trouble)."""
    return kept_plan(_PLANS, circuit, lambda: _make_loop_plan(circuit))


def _make_loop_plan(circuit: Circuit) -> LoopPlan | None:
    n, nb = circuit.n_nodes, circuit.n_branches
    bf, bt = circuit.branch_from, circuit.branch_to
    root = circuit.node_index[circuit.network.source.node]
    order, parent = graph.breadth_first_order(n, bf, bt, root)
    if order.size != n:
        return None
    order = order.astype(np.int64)
    # each node's parent branch: the first branch (in branch order) joining it to its breadth-first parent
    down = parent[bt] == bf  # the branch runs from the parent to the child
    up = (parent[bf] == bt) & ~down
    child = np.where(down, bt, np.where(up, bf, -1))
    candidates = np.flatnonzero(child >= 0)
    nodes, first = np.unique(child[candidates], return_index=True)
    tree_branches = candidates[first]
    parent_branch = np.full(n, -1, dtype=np.int64)
    parent_branch[nodes] = tree_branches
    parent_sign = np.zeros(n)
    parent_sign[nodes] = np.where(down[tree_branches], 1.0, -1.0)
    in_tree = np.zeros(nb, dtype=bool)
    in_tree[tree_branches] = True
    chords = np.flatnonzero(~in_tree).astype(np.int64)

    position = np.empty(n, dtype=np.int64)
    position[order] = np.arange(n)
    ppos = np.full(n, -1, dtype=np.int64)
    ppos[1:] = position[parent[order[1:]]]
    branch = parent_branch[order].copy()
    branch[0] = 0  # the source has no parent branch; never read
    sign = parent_sign[order]
    chord_from = position[bf[chords]]
    chord_to = position[bt[chords]]
    # breadth-first: a node's children are consecutive and the parents' positions never decrease, so a node's
    # current law is complete once its last child is substituted (the kernel's check relies on it)
    if np.any(np.diff(ppos[1:]) < 0):
        raise AssertionError("the spanning tree's order is not breadth-first")
    leaf = np.bincount(ppos[1:], minlength=n) == 0
    last_child = np.zeros(n, dtype=np.bool_)
    last_child[1:] = np.append(ppos[2:] != ppos[1:-1], True)[:n - 1]
    # the chords' ends and all their ancestors, numbered in increasing position (the root is always one)
    marked = bytearray(n)
    marked[0] = 1
    up = ppos.tolist()
    for end in np.concatenate([chord_from, chord_to]).tolist():  # each end up until it meets a marked position
        while not marked[end]:  # (a Python loop: the ancestors are a few thousand positions at most, and a
            marked[end] = 1  # numpy step per level, up to the depth of a chord end, had been 60 ms a plan)
            end = up[end]
    anc_pos = np.flatnonzero(np.frombuffer(marked, dtype=np.uint8)).astype(np.int64)
    anc = np.full(n, -1, dtype=np.int64)
    anc[anc_pos] = np.arange(anc_pos.size)

    network = circuit.network
    is_open = np.zeros(n, dtype=np.bool_)
    open_nodes = [circuit.node_index[node] for node, t in network.terminations.items() if isinstance(t, Open)]
    is_open[position[open_nodes]] = True
    values = element_layout(circuit, voigt=True)  # Voigt walls formed in the kernel, without tables
    counts = np.diff(values.voigt_ptr)[order]
    voigt_ptr = np.zeros(n + 1, dtype=np.int64)
    voigt_ptr[1:] = np.cumsum(counts)
    # each position's terms where its node's were: the node's first term plus 0, 1, … (a CSR reordered)
    terms = np.repeat(values.voigt_ptr[order] - voigt_ptr[:-1], counts) + np.arange(int(voigt_ptr[-1]))
    R = np.zeros(n)
    L = np.zeros(n)
    R[1:] = values.R[branch[1:]]
    L[1:] = values.L[branch[1:]]
    zcol = values.zcol[branch]
    zcol[0] = -1
    return LoopPlan(order=order, ppos=ppos, branch=branch, sign=sign, position=position, chords=chords,
                    chord_from=chord_from, chord_to=chord_to, anc=anc, anc_pos=anc_pos, is_open=is_open,
                    R=R, L=L, C=np.ascontiguousarray(values.C[order]), zcol=zcol,
                    ycol=np.ascontiguousarray(values.ycol[order]), chord_R=values.R[chords],
                    chord_L=values.L[chords], chord_zcol=values.zcol[chords], last_child=last_child, leaf=leaf,
                    voigt_ptr=voigt_ptr,
                    voigt_c=np.ascontiguousarray(values.voigt_c[terms]),
                    voigt_tau=np.ascontiguousarray(values.voigt_tau[terms]), **values.tables())


def worth_loops(circuit: Circuit) -> bool:
    """Whether ``auto`` solves a circuit with loops by the loop method: connected, at most :data:`MAX_CHORDS`
    chords, and its extra work at most :data:`WORK_RATIO` times the tree's (else the mesh is dense and the sparse
    LU serves)."""
    plan = loop_plan(circuit)
    return plan is not None and plan.n_chords <= MAX_CHORDS and plan.work <= WORK_RATIO * circuit.n_nodes


# --- numpy --------------------------------------------------------------------------------------------------------
def solve_loops(circuit: Circuit, excitation: Excitation, plan: LoopPlan | None = None, dtype=complex, errors=None):
    """The loop method in numpy, vectorised over the frequencies of ``excitation``: returns (P, Q_branch) and the
    indices of the frequencies it could not solve (an exact zero on the way: the caller solves them otherwise).

    The arithmetic of the compiled kernel (:func:`lineanalog.frequency.kernels.loops.loop_solve`), step for step
    but at the chains of single-child ancestors, which the kernel composes (the module's docstring);
    ``dtype`` may be ``np.clongdouble`` for an extended-precision reference.  With ``errors = (eta, row)`` (arrays
    of the frequencies), these receive the backward error of the solve and the row of its largest residual as
    :func:`lineanalog.frequency.residual.tree_backward_error` numbers them, measured as follows (the kernel
    measures the same, from the values it holds).

    The check, and its limit :func:`lineanalog.frequency.residual.loop_limit`
        Every row of the nodal equations is checked (current laws, tree and chord branch laws) as the tree path
        checks its own, |rᵢ| ≤ c n ε sᵢ, with the scale sᵢ the magnitudes of what the row's values were computed
        from.  Off the ancestors of the chords' ends the values are the tree path's and so is sᵢ,
        (|A||x̂| + |b|)ᵢ, with the tree path's derivation (:mod:`lineanalog.frequency.residual`).  At an ancestor,
        P = Σ_j q_j Pʲ and the Norton term N = Σ_j q_j cʲ are sums over the k + 1 columns (q₀ = 1): each column
        satisfies the tree's rows to a few ε of its own terms, so their sum does to ε Σ_j |q_j| |terms_j| plus
        the (k + 1) ε of the sum itself.  The scale therefore takes S_P = Σ_j |q_j||Pʲ| for |P| there and
        |w| S_P(parent) + S_N / |a'| (S_N = Σ_j |q_j||cʲ|) for the flow Q = (b P_p − N)/a' into it, which is
        |Q̂| unless the sum cancels (a flow source behind a stiff tree path and a soft chord, or no flow at all:
        equal pressures at a resistive branch's ends at 0 Hz make its flow rounding, 5e-23 of a typical 1e-7, and
        no componentwise measure of |Q̂| can then hold its current law, on this path or the sparse LU's).  A chord
        d's law P_from − P_to − z_d q_d is the residual of the chord system S q = rhs (S_de = z_d δ_de −
        (Pᵉ_from − Pᵉ_to), rhs_d = P⁰_from − P⁰_to) plus the sums' rounding: Gaussian elimination with partial
        pivoting leaves |rhs − S q̂| ≤ γ₃ₖ Pᵀ|L̂||Û||q̂| (Higham, *Accuracy and Stability of Numerical
        Algorithms*, 2nd ed., Thm. 9.4), so its scale is S_P(from) + S_P(to) + |z_d q_d| + 3 (Pᵀ|L̂||Û||q̂|)_d, and
        its row counts k + 2 terms.  With n the longest row (a node's branches plus two, or k + 2) and c = 32 as
        on the tree path, the limit is c n ε.  What it catches: a wrong chord flow leaves every tree row exact
        (the tree is solved for whatever flows it is given) and its own chord law wrong by (S δq)_d, of the
        relative size of the error against a scale of about |S_dd q_d|; a wrong pressure or flow breaks the
        laws that hold it by its relative error, as on the tree path.  Measured on the bundled looped networks
        and random looped graphs: at most a few n ε (tests/frequency/test_loop_check.py).
    """
    plan = plan or loop_plan(circuit)
    if plan is None:
        raise SolveError("the loop solver needs a connected circuit")
    nf, n, k = excitation.omega.size, circuit.n_nodes, plan.n_chords
    m = k + 1
    order, ppos, anc, anc_pos = plan.order, plan.ppos, plan.anc, plan.anc_pos
    z = np.zeros((n, nf), dtype=dtype)
    z[1:] = excitation.series.T[plan.branch[1:]]
    a = np.ones((n, nf), dtype=dtype)
    b = np.array(excitation.shunt.T[order], dtype=dtype)
    fixed = np.zeros(n, dtype=bool)
    fixed_nodes = [node for node in excitation.fixed if node != order[0]]
    fixed[plan.position[fixed_nodes]] = True  # open ends: P = 0 as the ratio a = 0
    a[fixed], b[fixed] = 0, 1
    c = np.zeros((anc_pos.size, m, nf), dtype=dtype)
    root_fixed = order[0] in excitation.fixed
    if not root_fixed:
        c[0, 0] = excitation.injection.T[order[0]]
    for d in range(k):
        for end, unit in ((plan.chord_from[d], -1), (plan.chord_to[d], 1)):
            if not fixed[end]:
                c[anc[end], d + 1] += unit
    bad = np.zeros(nf, dtype=bool)
    through = np.empty((n, nf), dtype=dtype)
    for pos in range(n - 1, 0, -1):
        p = ppos[pos]
        t = a[pos] + z[pos] * b[pos]
        through[pos] = t
        ap = a[p].copy()
        new_a = ap * t
        new_b = b[p] * t + ap * b[pos]
        scale = np.maximum(np.maximum(np.abs(new_a.real), np.abs(new_a.imag)),
                           np.maximum(np.abs(new_b.real), np.abs(new_b.imag)))
        bad |= ~((scale > 0) & (scale < np.inf))
        inverse = np.ldexp(np.ones_like(scale), -np.frexp(np.where(scale > 0, scale, 1))[1])
        a[p], b[p] = new_a * inverse, new_b * inverse
        rp = anc[p]
        if rp >= 0:
            rk = anc[pos]
            c[rp] = (c[rp] * t + (ap * c[rk] if rk >= 0 else 0)) * inverse
    p_anc = np.zeros((anc_pos.size, m, nf), dtype=dtype)
    with np.errstate(divide="ignore", invalid="ignore"):
        if root_fixed:
            p_anc[0, 0] = excitation.fixed[order[0]]
        else:
            bad |= b[0] == 0
            p_anc[0] = c[0] / b[0]
        for r in range(1, anc_pos.size):
            pos = anc_pos[r]
            t = through[pos]
            bad |= t == 0
            ratio = b[pos] / t
            near = np.abs(-z[pos] * ratio) <= 0.5
            pp = p_anc[anc[ppos[pos]]]
            p_anc[r] = np.where(near, pp - z[pos] * (ratio * pp - c[r] / t), (a[pos] * pp + z[pos] * c[r]) / t)
        rf, rt = anc[plan.chord_from], anc[plan.chord_to]
        rhs = (p_anc[rf, 0] - p_anc[rt, 0]).T  # (nf, k)
        system = -(p_anc[rf, 1:] - p_anc[rt, 1:]).transpose(2, 0, 1)  # (nf, k, k)
        system[:, np.arange(k), np.arange(k)] += excitation.series[:, plan.chords]
        flows, bound = _solve_dense(system, rhs, bad)  # (nf, k)
        total = p_anc[:, 0] + np.einsum("rdf,fd->rf", p_anc[:, 1:], flows)
        norton = c[:, 0] + np.einsum("rdf,fd->rf", c[:, 1:], flows)
        pressure = np.empty((n, nf), dtype=dtype)
        flow = np.empty((circuit.n_branches, nf), dtype=dtype)
        pressure[0] = total[0]
        for pos in range(1, n):
            pp = pressure[ppos[pos]]
            t = through[pos]
            r = anc[pos]
            if r >= 0:
                q = (b[pos] * pp - norton[r]) / t
                pressure[pos] = total[r]
            else:
                ratio = b[pos] / t
                q = ratio * pp
                tau = -z[pos] * ratio
                pressure[pos] = np.where(np.abs(tau) <= 0.5, pp + pp * tau, pp * (a[pos] / t))
            bad |= t == 0
            flow[plan.branch[pos]] = plan.sign[pos] * q
        flow[plan.chords] = flows.T
        result = np.empty((nf, n), dtype=dtype)
        result[:, order] = pressure.T
        if errors is not None:
            sizes = _formed_from(plan, pressure, b, through, flows, p_anc, c)
            _loop_errors(circuit, excitation, plan, result, flow.T, flows, bound, sizes, errors)
    return result, flow.T, np.flatnonzero(bad)


def _formed_from(plan: LoopPlan, pressure, b, through, flows, p_anc, c):
    """The magnitudes the check measures the loop method's values against (:func:`solve_loops`), in position
    order: (S_P per position and frequency: |P̂|, or the superposition's at an ancestor; the same for a position's
    parent as its parent branch's law and flow were formed from it; the flow's)."""
    from lineanalog.frequency.residual import magnitude

    anc, anc_pos, ppos = plan.anc, plan.anc_pos, plan.ppos
    size_q = magnitude(flows).T  # (k, nf)
    sp = magnitude(p_anc[:, 0]) + np.einsum("rdf,df->rf", magnitude(p_anc[:, 1:]), size_q)
    sn = magnitude(c[:, 0]) + np.einsum("rdf,df->rf", magnitude(c[:, 1:]), size_q)
    own = magnitude(pressure)
    size_p = own.copy()
    size_p[anc_pos] = sp
    is_anc = anc[1:] >= 0
    parent = np.where(is_anc[:, None], size_p[ppos[1:]], own[ppos[1:]])
    flow = magnitude(b[1:] / through[1:]) * parent
    flow[is_anc] += sn[anc[1:][is_anc]] * magnitude(1 / through[1:][is_anc])
    return size_p, parent, flow


def _loop_errors(circuit, excitation, plan, pressure, flow, flows, bound, sizes, errors):
    """Fill ``errors = (eta, row)`` with the backward error of a loop solve from the magnitudes of
    :func:`_formed_from` (per position) and the chord system's bound (:func:`solve_loops`)."""
    from lineanalog.frequency.residual import magnitude, tree_backward_error

    size_p, parent, size_flow = sizes
    nf = pressure.shape[0]
    pressure_size = np.empty((nf, circuit.n_nodes))
    pressure_size[:, plan.order] = size_p.T
    flow_size = np.empty((nf, circuit.n_branches))
    tree = plan.branch[1:]
    flow_size[:, tree] = size_flow.T
    flow_size[:, plan.chords] = magnitude(flows)
    series = magnitude(excitation.series)
    law_scale = np.empty((nf, circuit.n_branches))
    law_scale[:, tree] = parent.T + size_p[1:].T + series[:, tree] * flow_size[:, tree]
    ends = pressure_size[:, circuit.branch_from[plan.chords]] + pressure_size[:, circuit.branch_to[plan.chords]]
    law_scale[:, plan.chords] = ends + series[:, plan.chords] * flow_size[:, plan.chords] + 3 * bound
    errors[0][:], errors[1][:] = tree_backward_error(circuit, excitation, pressure, flow, law_scale=law_scale,
                                                     pressure_size=pressure_size, flow_size=flow_size)


def _solve_dense(system, rhs, bad):
    """Each frequency's k × k system by Gaussian elimination with partial pivoting, as the kernel does (numpy's
    solve has no extended precision); frequencies with a zero pivot are marked in ``bad``.  Returns the solutions
    (nf, k) and (Pᵀ|L̂||Û||x̂|) (nf, k), which bounds their residuals (:func:`solve_loops`)."""
    from lineanalog.frequency.residual import magnitude

    nf, k, _ = system.shape
    system, rhs = system.copy(), rhs.copy()
    rows = np.arange(nf)
    perm = np.tile(np.arange(k), (nf, 1))
    for col in range(k):
        best = col + np.argmax(np.abs(system[:, col:, col]), axis=1)
        for array in (system, rhs, perm):
            swap = array[rows, best].copy()
            array[rows, best] = array[:, col]
            array[:, col] = swap
        pivot = system[:, col, col]
        bad |= pivot == 0
        factor = system[:, col + 1:, col] / pivot[:, None]
        system[:, col + 1:, col + 1:] -= factor[:, :, None] * system[:, None, col, col + 1:]
        system[:, col + 1:, col] = factor
        rhs[:, col + 1:] -= factor * rhs[:, col:col + 1]
    for col in range(k - 1, -1, -1):
        total = rhs[:, col] - np.einsum("fj,fj->f", system[:, col, col + 1:], rhs[:, col + 1:])
        rhs[:, col] = total / system[:, col, col]
    size = magnitude(system).astype(float)
    upper = np.einsum("fij,fj->fi", np.triu(size), magnitude(rhs).astype(float))
    bound = np.empty((nf, k))
    bound[rows[:, None], perm] = upper + np.einsum("fij,fj->fi", np.tril(size, -1), upper)
    return rhs, bound


def _redo_sparse(circuit, excitation, rows, pressure, branch_flow):
    """The frequencies ``rows`` of ``excitation`` solved again with the sparse LU, into the outputs."""
    if rows.size:
        sub = Excitation(omega=excitation.omega[rows], series=excitation.series[rows], shunt=excitation.shunt[rows],
                         injection=excitation.injection[rows],
                         fixed={node: values[rows] for node, values in excitation.fixed.items()},
                         cell_shunt=excitation.cell_shunt[rows])
        pressure[rows], branch_flow[rows] = solve_sparse(circuit, sub)


def solve_loops_numpy(circuit: Circuit, excitation: Excitation, plan: LoopPlan | None = None, errors=None):
    """:func:`solve_loops` with the frequencies it declines solved by the sparse LU: (P, Q_branch).  ``errors``
    as :func:`solve_loops`' (0 at the sparse LU's frequencies: it checks its own)."""
    pressure, branch_flow, redo = solve_loops(circuit, excitation, plan, errors=errors)
    _redo_sparse(circuit, excitation, redo, pressure, branch_flow)
    if errors is not None:
        errors[0][redo] = 0.0
    return pressure, branch_flow


# --- compiled -----------------------------------------------------------------------------------------------------
def compiled_loops(kernel, circuit: Circuit, plan: LoopPlan, f: np.ndarray, chunk_size: int, out_p, out_q,
                   samples=None, threads: int = 2, full: bool = True, eta=None, row=None, limit=None) -> None:
    """Fill ``out_p`` (nf, nodes), ``out_q`` (nf, branches) and the flow ``samples`` for all ``f`` with the
    compiled kernel (``kernel``: the module :mod:`lineanalog.frequency.kernels`), chunk by chunk, the
    frequencies of each chunk split over ``threads`` threads; frequencies it declines go to the sparse LU.
    Without ``full``, only the source's pressure and the flows at the source are filled (the rest stays as it
    was, and so do the flow samples that need more).

    With ``full`` and ``eta``/``row`` given, the kernel checks every row as it substitutes back
    (:func:`solve_loops` derives the measure) against ``limit`` (default
    :func:`~lineanalog.frequency.residual.loop_limit`): where a frequency fails, ``eta`` and ``row`` receive a
    failing row's backward error and the row, for :func:`check_loops` to name; elsewhere the backward error of
    the row nearest to failing (0 where the sparse LU solved, which checks its own)."""
    from lineanalog.frequency.residual import TINY, loop_limit, loop_terms

    nf = f.size
    check = full and eta is not None
    tiny = loop_terms(circuit, plan.n_chords) * TINY
    limit = loop_limit(circuit, plan.n_chords) if limit is None else limit
    steady_checked = False
    for start in range(0, nf, chunk_size):
        chunk = slice(start, min(start + chunk_size, nf))
        fc = f[chunk]
        omega = 2.0 * np.pi * fc
        if not steady_checked and np.any(omega == 0):  # names what 0 Hz leaves indeterminate, as every path
            _check_steady_once(circuit, plan)
            steady_checked = True
        xz, xy, cell_shunt, boundary = _plan_tables(circuit, plan, fc, omega)
        root_a = np.ascontiguousarray(boundary.pressure if boundary.root_mode == 1 else boundary.injection)
        root_b = np.ascontiguousarray(boundary.source_admittance)
        p, q = out_p[chunk], out_q[chunk]
        status = np.zeros(fc.size, dtype=np.int8)
        tables = (omega, xz, xy, root_a, root_b)
        measured = (eta[chunk], row[chunk]) if check else (np.zeros(0), np.zeros(0, dtype=np.int64))
        _run_loop_kernel(kernel, plan, boundary.root_mode, tables, tiny, limit, full, check, p, q, status, measured,
                         threads if fc.size * circuit.n_nodes >= 50_000 else 1)
        redo = np.flatnonzero(status == 1)
        if redo.size:
            excitation = assemble(circuit, fc[redo])
            sub_p, sub_q = solve_sparse(circuit, excitation)
            p[redo], q[redo] = sub_p, sub_q
            if check:
                eta[start + redo] = 0.0
        if samples is not None:
            if plan.samples_are_branches:
                samples[chunk] = q
            else:
                from lineanalog.frequency.kernels import flow_samples as compiled_samples

                compiled_samples(omega, p, q, circuit.sample_branch, circuit.sample_node, circuit.sample_weight,
                                 plan.sample_c, plan.sample_col, cell_shunt, samples[chunk])
        del xz, xy, cell_shunt, boundary


def _run_loop_kernel(kernel, plan, root_mode, tables, tiny, limit, full, check, p, q, status, measured, threads):
    """The loop kernel on the frequencies of ``tables`` (ω, xz, xy, root_a, root_b), split in two halves of whole
    blocks of lanes over two threads when ``threads`` is 2 and there are as many."""
    from lineanalog.compiled import thread_pool

    omega, xz, xy, root_a, root_b = tables
    nf = omega.size
    cut = (nf // 2) - (nf // 2) % kernel.LANES
    if threads < 2 or cut == 0:
        cut = nf
    first, second = loop_scratch(kernel, plan, full, check, 2 if cut < nf else 1)
    args = (omega, plan.R, plan.L, plan.C, plan.voigt_ptr, plan.voigt_c, plan.voigt_tau, plan.ppos, plan.zcol, xz,
            plan.ycol, xy, plan.is_open, plan.anc, plan.anc_pos, plan.chord_from, plan.chord_to, plan.chord_R,
            plan.chord_L, plan.chord_zcol, root_mode, root_a, root_b, plan.order, plan.branch, plan.sign,
            plan.chords, plan.last_child, plan.leaf, tiny, limit, full, check, p, q, status, *measured)
    future = thread_pool().submit(kernel.loop_solve, cut, nf, *args, second) if cut < nf else None
    try:
        kernel.loop_solve(0, cut, *args, first)
    finally:
        if future is not None:
            future.result()


def loop_scratch(kernel, plan: LoopPlan, full: bool, check: bool, count: int = 1):
    """The scratch :func:`lineanalog.frequency.kernels.loop_solve` takes as its last argument, for ``plan`` and
    the kernel's ``full`` and ``check`` flags: ``count`` arrays (the second, for a second thread, None when
    ``count`` is 1), kept for the calling thread (:func:`_loop_scratch`).  Every caller of the kernel takes its
    scratch here (the cohort's shared solve as well)."""
    n_key = kernel.loops._key_rows(plan.anc, plan.anc_pos, plan.ppos, plan.chord_from, plan.chord_to, plan.is_open)
    rows = kernel.loops._scratch_rows(plan.ppos.size, plan.anc_pos.size, n_key, plan.n_chords, check and full)
    return _loop_scratch(rows, kernel.LANES, count)


_kept = threading.local()  # the loop kernel's scratch, per calling thread (solves in several threads never share)


def _loop_scratch(rows: int, lanes: int, count: int):
    """``count`` scratch arrays (rows, lanes) for :func:`_run_loop_kernel` (the second for its second thread;
    None if not wanted), kept for the calling thread's next call and grown when one needs more: a fresh large
    allocation faults every page on first touch, which on PWDB at 81 frequencies (some 20 MB of scratch with the
    check) had cost more than the kernel's arithmetic.  At most 512 MiB are kept."""
    kept = getattr(_kept, "scratch", None) or []
    out = []
    for i in range(count):
        if i < len(kept) and kept[i].shape[0] >= rows:
            out.append(kept[i][:rows])
        else:
            buffer = np.empty((rows, lanes))
            kept = kept[:i] + [buffer] + kept[i + 1:]
            out.append(buffer)
    _kept.scratch = kept if sum(a.nbytes for a in kept) <= 512 * 2**20 else None
    return out[0], (out[1] if count > 1 else None)


memory.register_release(lambda: setattr(_kept, "scratch", None))


def numpy_loops(circuit: Circuit, plan: LoopPlan, f: np.ndarray, chunk_size: int, out_p, out_q, samples, eta=None,
                row=None) -> None:
    """The numpy path chunk by chunk into the outputs, as :func:`compiled_loops` (``eta``, ``row`` too)."""
    for start in range(0, f.size, chunk_size):
        chunk = slice(start, min(start + chunk_size, f.size))
        excitation = assemble(circuit, f[chunk])
        for i in np.flatnonzero(excitation.omega == 0):
            check_steady(circuit, excitation, i)
        errors = (eta[chunk], row[chunk]) if eta is not None else None
        p, q = solve_loops_numpy(circuit, excitation, plan, errors=errors)
        out_p[chunk], out_q[chunk] = p, q
        if samples is not None:
            samples[chunk] = flow_samples(circuit, excitation, p, q)


def fill_loops(circuit: Circuit, plan: LoopPlan, f: np.ndarray, chunk_size: int, kernel, out_p, out_q,
               samples=None, eta=None, row=None) -> None:
    """Every node's pressure, every branch flow and the flow samples at all ``f``: compiled when ``kernel`` (the
    module :mod:`lineanalog.frequency.kernels`) is given, else numpy; with ``eta``, ``row`` each frequency's
    backward error and the row of its largest residual for :func:`check_loops` (the compiled path's: the row
    nearest to failing, :func:`compiled_loops`)."""
    if kernel is not None:
        compiled_loops(kernel, circuit, plan, f, chunk_size, out_p, out_q, samples, eta=eta, row=row)
    else:
        numpy_loops(circuit, plan, f, chunk_size, out_p, out_q, samples, eta=eta, row=row)


def check_loops(circuit: Circuit, plan: LoopPlan, f: np.ndarray, eta: np.ndarray, row: np.ndarray) -> None:
    """Refuse a loop solve whose backward error exceeds :func:`lineanalog.frequency.residual.loop_limit` at some
    frequency: one SolveError naming the frequency and the node or branch (the network's file is put in front by
    :func:`lineanalog.frequency.solver.solve`)."""
    from lineanalog.frequency.residual import check_backward_error, loop_limit

    check_backward_error(circuit, f, eta, row, loop_limit(circuit, plan.n_chords), solver="loop")


def loop_chunk(circuit: Circuit, f: np.ndarray, kernel, full: bool = True):
    """(P, Q_branch, Z_in) of one chunk of frequencies, for :mod:`lineanalog.frequency.probes`; without ``full``
    (the input impedance only), the compiled kernel substitutes back only as far as the source's branches and
    the other pressures and flows are zero (checked for finite values only, by the caller).  With ``full`` the
    solve is checked as :func:`lineanalog.frequency.solver.solve` checks it."""
    from lineanalog.frequency.solution import Solution

    plan = loop_plan(circuit)
    nf = f.size
    p = np.zeros((nf, circuit.n_nodes), dtype=complex)
    q = np.zeros((nf, circuit.n_branches), dtype=complex)
    samples = np.empty((nf, circuit.sample_branch.size), dtype=complex)
    eta, row = np.zeros(nf), np.zeros(nf, dtype=np.int64)
    if kernel is not None:
        compiled_loops(kernel, circuit, plan, f, nf, p, q, samples, full=full, eta=eta, row=row)
        steady = np.flatnonzero(f == 0)
        if not full and steady.size:
            # At 0 Hz a value away from the source can come out 0/0 (a lossless vessel's zero series impedance
            # beside an open end) while the source's are finite: the full solve hands that frequency to the sparse
            # LU, which a back substitution stopping at the source's branches cannot see.  So 0 Hz is solved in
            # full, and the input impedance alone is the full solve's, bit for bit (tests/frequency/test_loops.py).
            ps, qs = p[steady], q[steady]
            ss = np.empty((steady.size, samples.shape[1]), dtype=complex)
            compiled_loops(kernel, circuit, plan, f[steady], steady.size, ps, qs, ss, full=True)
            p[steady], q[steady], samples[steady] = ps, qs, ss
    else:
        numpy_loops(circuit, plan, f, nf, p, q, samples, eta=eta, row=row)
    if full or kernel is None:
        check_loops(circuit, plan, f, eta, row)
    zin = Solution(network=circuit.network, circuit=circuit, f=f, pressure_nodes=p, branch_flow=q,
                   flow_samples=samples, solver="loops").input_impedance()
    return p, q, zin


def loop_kernel(backend: str, worth: bool):
    """The compiled loop kernel's module for ``backend`` (None for numpy: ``backend="numpy"``, numba missing or
    disabled, or ``auto`` where it does not pay); ``compiled`` without numba is a :class:`SolveError`."""
    from lineanalog.compiled import compiled_module

    if backend == "numpy" or (backend == "auto" and not worth):
        return None
    kernel = compiled_module("lineanalog.frequency.kernels", float("inf"))
    if kernel is None and backend == "compiled":
        raise SolveError("the compiled backend needs numba (pip install numba) and LINEANALOG_NO_NUMBA unset")
    return kernel
