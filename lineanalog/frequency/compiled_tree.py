"""The compiled tree path: a circuit laid out once for the kernels, and the driver that runs them chunk by chunk.

A :class:`TreePlan` orders a tree circuit depth-first from the source and keeps, per position, what the kernels
of :mod:`lineanalog.frequency.kernels` read: cell values that are affine in jω (R, L, C), the columns of the
corrections that are not (terminations, Womersley's viscous factor per distinct area, viscoelastic walls, exact
cells), runs of single children and the junctions between them.  Plans are kept per circuit.
:func:`_compiled_tree` fills the outputs of every frequency, tabulating the corrections per chunk; the frequencies
a kernel declines (the ω = 0 degeneracies) are solved again by :func:`lineanalog.frequency.tree.solve_tree`,
which treats or names them.
"""

from __future__ import annotations

import functools
import threading
import weakref
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from lineanalog.circuit import graph
from lineanalog.circuit.cells import Circuit, womersley_cell_areas, womersley_viscous_factor
from lineanalog.compiled import compiled_module, kind_done, kind_used
from lineanalog.frequency import memory
from lineanalog.frequency.assembly import (
    Excitation,
    _boundary,
    _boundary_layout,
    _frozen,
    assemble,
    boundary_nodes,
    check_steady,
    element_impedances,
    flow_samples,
)
from lineanalog.frequency.residual import tree_backward_error
from lineanalog.frequency.tree import _TreeOrder, solve_tree, tree_order
from lineanalog.model.boundary import Open
from lineanalog.model.network import CELL_SHAPES


def _womersley_columns(circuit: Circuit, womersley: np.ndarray):
    """The φ columns of the Womersley cells: a list of (density, viscosity, distinct areas), one per blood, in
    column order, and each Womersley cell's column (−1 for the others)."""
    groups, column = [], np.full(circuit.n_cells, -1, dtype=np.int64)
    vessels = circuit.network.vessels
    bloods = sorted({(vessels[i].density, vessels[i].viscosity) for i in np.unique(circuit.cell_vessel[womersley])})
    start = 0
    for density, viscosity in bloods:
        same = np.array([(v.density, v.viscosity) == (density, viscosity) for v in vessels], dtype=bool)
        cells = np.flatnonzero(womersley & same[circuit.cell_vessel])
        distinct, index = np.unique(womersley_cell_areas(circuit, cells, density), return_inverse=True)
        column[cells] = start + index
        groups.append((density, viscosity, distinct))
        start += distinct.size
    return groups, column


@dataclass
class TreePlan:
    """A tree circuit laid out for the compiled elimination, by depth-first (pre-order) position from the source.

    Per position k (node ``order[k]``, its parent at position ``ppos[k]``, joined by branch ``branch[k]`` of
    direction ``sign[k]``): the affine parts of its parent branch, z = R + jω L, and of its shunt, y = jω C;
    ``zcol``/``ycol`` the column of a tabulated correction (Womersley's viscous part, exact cells, lossy walls,
    terminations) or −1.
    """

    order: np.ndarray
    ppos: np.ndarray
    branch: np.ndarray
    sign: np.ndarray
    position: np.ndarray  # node -> position
    branch_position: np.ndarray  # branch -> position of its child end
    R: np.ndarray
    L: np.ndarray
    C: np.ndarray
    zcol: np.ndarray
    ycol: np.ndarray
    is_open: np.ndarray
    chain: np.ndarray  # position k's parent is k − 1 and has no other child: swept in one run
    stash: np.ndarray  # position k is the parent of a position other than k + 1
    srow: np.ndarray  # position -> its row of the kernels' state array, or −1 inside a run (state_rows)
    n_state: int
    n_runs: int  # runs of chains the kernels sweep (positions k with chain[k] but not chain[k + 1])
    first_run: int  # the last position of the run that leaves the source (positions 1 … first_run), or 0
    tabulated: np.ndarray  # cells with values from Circuit.cell_impedances (exact cells, lossy walls)
    z_extra: sp.csr_matrix  # (kz, n_tabulated): their series parts in the branches' corrections
    y_extra: sp.csr_matrix  # (ky, n_tabulated): their shunt parts in the nodes' (terminations have own columns)
    womersley_groups: list  # (density, viscosity, distinct areas) of the φ columns, per blood
    z_womersley: sp.csr_matrix  # (kz, n_φ): R_k φ of the Womersley cells in the branches' corrections
    ky: int
    n_terminal_columns: int  # columns 0 … n − 1 of xy: the non-open terminations, in _Boundary order
    boundary_layout: dict  # _boundary_layout
    sample_c: np.ndarray
    sample_col: np.ndarray
    samples_are_branches: bool  # T cells only: every flow sample is a branch flow, in branch order
    termination_layout: tuple = ()  # _termination_layout of the network the plan was made for (set by tree_plan)
    element_zcol: np.ndarray = None  # the xz columns of the elements between nodes (Circuit.element_branch order)

    @functools.cached_property
    def junction_split(self) -> tuple[int, int] | None:
        """(c, J) for the two-thread back substitution of one block of frequencies (kernels._split_back) when the
        first run is too short to split: J a junction of the prefix 0 … K of positions that are each other's first
        children (the path from the source, in depth-first order), c one of J's later children.  The path 1 … J
        is substituted first, then one thread takes J + 1 … c − 1 and the other c … n − 1: the c minimising the
        path plus the larger share, if that is at most three quarters of the positions; else None."""
        ppos = self.ppos
        n = ppos.size
        if n < 3:
            return None
        breaks = np.flatnonzero(ppos[1:] != np.arange(n - 1))
        prefix_end = int(breaks[0]) if breaks.size else n - 1  # positions 0 … prefix_end follow one another
        later = np.flatnonzero((ppos >= 0) & (ppos <= prefix_end) & (np.arange(n) != ppos + 1))
        if later.size == 0:
            return None
        larger = ppos[later] + np.maximum(later - 1 - ppos[later], n - later)
        best = int(np.argmin(larger))
        if larger[best] > 0.75 * n:
            return None
        return int(later[best]), int(ppos[later[best]])

    @functools.cached_property
    def forward_split(self) -> tuple[int, int, np.ndarray, int] | None:
        """(c, J, deferred, saving) for the two-thread forward sweep of one block of frequencies
        (kernels._split_forward): c a later child of the junction J.  One thread sweeps c … n − 1 (c's subtree,
        J's later children and what follows J's subtree, none of which adds into a row of J + 1 … c − 1), the
        other J + 1 … c − 1 but for the additions of J's children there into J, which are ``deferred`` (in
        descending order) until both are done; then J … 1 as usual.  Each row receives its additions in the
        order of one thread, so the bits are the same.  The (c, J) of least J + max(n − c, c − 1 − J); None
        without a junction.

        ``saving`` is what that saves against one thread in affine positions (R-L-C steps, about 7 ns each for
        one block): the positions saved, three times over where at least half the branches have a tabulated
        correction (Womersley's φ, an exact cell: about 21 ns a position), for kernels.FORWARD_SPLIT_WORK to
        weigh against the cost of going to two threads."""
        ppos = self.ppos
        n = ppos.size
        k = np.arange(1, n)
        later = k[ppos[1:] != k - 1]  # a junction's children after its first (which is at J + 1)
        if later.size == 0:
            return None
        junction = ppos[later]
        cost = junction + np.maximum(n - later, later - 1 - junction)
        best = int(np.argmin(cost))
        c, j = int(later[best]), int(junction[best])
        deferred = (np.flatnonzero(ppos[j + 1:c] == j) + j + 1)[::-1].astype(np.int64)
        weight = 3 if 2 * np.count_nonzero(self.zcol >= 0) >= n else 1
        return c, j, deferred, weight * int(n - 1 - cost[best])

    @functools.cached_property
    def affine(self) -> bool:
        """Whether no branch has a tabulated series part and no position inside a run a tabulated shunt part (the
        terminations at the leaves and the junctions may have one): every step of the runs and every elimination
        is then affine in jω, and the kernels are handed ``xz`` None (:func:`kernel_corrections`), for which numba
        compiles them without their tabulated steps (:mod:`lineanalog.frequency.kernels.corrections`): the
        lossless and R-L-C trees' first solve on a fresh install compiles less (issue 24)."""
        inside = self.chain[1:]  # position k + 1 in a run: its parent k's shunt is a step of the run
        return bool(np.all(self.zcol < 0) and not np.any(self.ycol[:-1][inside] >= 0))

    @functools.cached_property
    def state_position(self) -> np.ndarray:
        """The position of each row of the kernels' state array (``srow[state_position[s]] == s``)."""
        return np.flatnonzero(self.srow >= 0)


_PLANS: dict = {}


def _termination_layout(circuit: Circuit) -> tuple:
    """The source node (the plan's order starts there), which nodes are terminated and which of them open: what
    a plan's order, columns and open ends were made for."""
    network = circuit.network
    return (network.source.node,) + tuple((node, isinstance(termination, Open))
                                          for node, termination in network.terminations.items()) + tuple(
        element.node for element in network.elements if element.to_ground)


def tree_plan(circuit: Circuit, order: _TreeOrder | None = None) -> TreePlan:
    """The :class:`TreePlan` of a tree circuit, made once per circuit and kept while the circuit lives, and made
    again when its network's source moves or its terminations move or change between open and not (their values
    are read at every solve; switching back and forth between two such layouts makes the plan again each
    time).  The vessels themselves are the circuit's: a network with other vessels needs a new circuit."""
    return kept_plan(_PLANS, circuit, lambda: _make_plan(circuit, order or tree_order(circuit)))


def kept_plan(plans: dict, circuit: Circuit, make):
    """The plan ``plans`` keeps for ``circuit``, or ``make()``'s, kept while the circuit lives and made again when
    the layout of its terminations changes (:func:`_termination_layout`); a plan of None (no plan for this
    circuit) is made again each time.  Shared by the tree and loop plans."""
    key = id(circuit)
    cached = plans.get(key)
    ends = _termination_layout(circuit)
    if cached is not None and cached[0]() is circuit and cached[1] is not None \
            and cached[1].termination_layout == ends:
        return cached[1]
    plan = make()
    if plan is not None:
        plan.termination_layout = ends
    if cached is None or cached[0]() is not circuit:  # one finalizer per circuit, however often its plan is made
        weakref.finalize(circuit, plans.pop, key, None)
    plans[key] = (weakref.ref(circuit), plan)
    return plan


def _make_plan(circuit: Circuit, tree: _TreeOrder) -> TreePlan:
    n, nb = circuit.n_nodes, circuit.n_branches
    # depth-first (pre-)order: every node after its parent, as in the breadth-first order, and each chain of
    # single-child nodes (the cells of a vessel) at consecutive positions, which the kernels sweep as one run
    # with its state held in a few registers' worth of scratch instead of a row per node
    order = tree.depth_first
    if order is None:  # (an order made by hand)
        order = graph.depth_first_order(n, circuit.branch_from, circuit.branch_to, int(tree.order[0]))
    position = np.empty(n, dtype=np.int64)
    position[order] = np.arange(n)
    branch = tree.parent_branch[order].copy()
    branch[0] = 0  # the source has no parent branch; never read
    ppos = np.full(n, -1, dtype=np.int64)
    ppos[1:] = position[tree.parent[order[1:]]]
    sign = tree.parent_sign[order].astype(float)
    branch_position = np.empty(nb, dtype=np.int64)
    branch_position[tree.parent_branch[order[1:]]] = np.arange(1, n)

    values = element_layout(circuit)
    R = np.zeros(n)
    L = np.zeros(n)
    R[1:] = values.R[branch[1:]]
    L[1:] = values.L[branch[1:]]
    C = values.C[order]
    zcol = values.zcol[branch]
    zcol[0] = -1
    network = circuit.network
    open_nodes = [circuit.node_index[node] for node, t in network.terminations.items() if isinstance(t, Open)]
    is_open = np.zeros(n, dtype=np.bool_)
    is_open[position[open_nodes]] = True
    # chain[k]: the parent of position k is position k − 1, k is its only child and it is not an open end
    n_children = np.bincount(ppos[1:], minlength=n)
    chain = np.zeros(n, dtype=np.bool_)
    chain[1:] = (ppos[1:] == np.arange(n - 1)) & (n_children[ppos[1:]] == 1) & ~is_open[ppos[1:]]
    # stash[k]: a child of k sits elsewhere than at k + 1, so the back substitution keeps P_k in k's row
    stash = np.zeros(n, dtype=np.bool_)
    far = np.flatnonzero(ppos[1:] != np.arange(n - 1)) + 1
    stash[ppos[far]] = True
    srow, n_state = state_rows(ppos, chain)

    return TreePlan(order=order, ppos=ppos, branch=branch, sign=sign, position=position,
                    branch_position=branch_position, R=R, L=L, C=np.ascontiguousarray(C), zcol=zcol,
                    ycol=values.ycol[order], is_open=is_open, chain=chain, stash=stash,
                    srow=srow, n_state=n_state, n_runs=int(np.count_nonzero(chain & ~np.append(chain[1:], False))),
                    first_run=int(np.argmin(np.append(chain[1:], False))),
                    **values.tables())


@dataclass
class ElementLayout:
    """How a circuit's element values are formed in the kernels, per branch and per node whatever the solver's
    order: the affine parts z = R + jωL of each branch and y = jωC of each node, each branch's and node's column of
    the tabulated corrections (−1 for none: Womersley's viscous part, exact cells, lossy walls, terminations), and
    the maps that fill those tables per chunk (:func:`_plan_tables`).  Shared by the tree plan and the loop plan
    (:mod:`lineanalog.frequency.loops`)."""

    R: np.ndarray  # (branches,)
    L: np.ndarray
    C: np.ndarray  # (nodes,)
    zcol: np.ndarray  # (branches,)
    ycol: np.ndarray  # (nodes,)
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
    # with voigt=True: each node's Voigt-wall shunt terms y = jω C / (1 + jω τ) (rows voigt_ptr[i] … of voigt_c,
    # voigt_tau; the cells not tabulated), for kernels that form them in their loop
    voigt_ptr: np.ndarray | None = None
    voigt_c: np.ndarray | None = None
    voigt_tau: np.ndarray | None = None
    element_zcol: np.ndarray | None = None  # the zcol of each element branch (Circuit.element_branch order)

    def tables(self) -> dict:
        """The fields a plan keeps to fill its tables and flow samples (all but the per-branch and per-node ones)."""
        return {name: getattr(self, name) for name in
                ("tabulated", "z_extra", "y_extra", "ky", "womersley_groups", "z_womersley", "n_terminal_columns",
                 "boundary_layout", "sample_c", "sample_col", "samples_are_branches", "element_zcol")}


def element_layout(circuit: Circuit, voigt: bool = False) -> ElementLayout:
    """The :class:`ElementLayout` of a circuit (any graph).  With ``voigt``, the cells of Kelvin–Voigt walls
    (y = jω C / (1 + jω τ)) whose series value is formed in the loop anyway, that are not exact cells and that no
    flow sample takes a shunt share of, are left out of the tabulated cells and given as per-node terms instead
    (``voigt_ptr``, ``voigt_c``, ``voigt_tau``): a kernel that forms them needs no table of them."""
    n, nb = circuit.n_nodes, circuit.n_branches
    kinds = circuit.cell_kinds()
    inductive = kinds.series_affine | kinds.womersley  # jω L_k in the loop; Womersley's R_k φ is tabulated
    tabulated_mask = kinds.tabulated.copy()
    in_loop = np.zeros(circuit.n_cells, dtype=bool)
    if voigt:
        vessels = circuit.network.vessels
        walls = np.array([v.wall == "voigt" for v in vessels], dtype=bool)[circuit.cell_vessel]
        shared = np.zeros(circuit.n_cells, dtype=bool)
        shared[circuit.sample_cell[circuit.sample_node >= 0]] = True
        in_loop = (tabulated_mask & walls & inductive & ~shared
                   & (circuit.cell_shape != CELL_SHAPES.index("exact")))
        tabulated_mask &= ~in_loop
    R = np.asarray(circuit.series_map[:, kinds.series_affine] @ circuit.cell_resistance[kinds.series_affine],
                   dtype=float)
    L = np.asarray(circuit.series_map[:, inductive] @ circuit.cell_inertance[inductive], dtype=float)
    C = np.ascontiguousarray(circuit.shunt_map[:, kinds.shunt_affine] @ circuit.cell_compliance[kinds.shunt_affine],
                             dtype=float)

    tabulated = np.flatnonzero(tabulated_mask)
    series_tabulated = ~inductive[tabulated]  # of those, the cells whose series value is tabulated too
    series_rest = (circuit.series_map[:, tabulated] @ sp.diags(series_tabulated.astype(float))).tocsr()
    shunt_rest = (circuit.shunt_map[:, tabulated] @ sp.diags((~kinds.shunt_affine[tabulated]).astype(float))).tocsr()
    series_rest.eliminate_zeros()
    shunt_rest.eliminate_zeros()
    womersley_groups, phi_column = _womersley_columns(circuit, kinds.womersley)
    wom = np.flatnonzero(kinds.womersley)
    n_phi = sum(group[2].size for group in womersley_groups)
    to_phi = sp.csr_matrix((circuit.cell_resistance[wom], (wom, phi_column[wom])), shape=(circuit.n_cells, n_phi))
    series_womersley = (circuit.series_map @ to_phi).tocsr()  # (branches, n_φ): Σ w R_k per branch and area
    z_rows = np.flatnonzero(np.diff(series_rest.indptr) + np.diff(series_womersley.indptr))
    if circuit.element_branch.size:  # elements between nodes: z(ω) tabulated (their rows of both maps are empty)
        z_rows = np.union1d(z_rows, circuit.element_branch).astype(np.int64)
    zcol_branch = np.full(nb, -1, dtype=np.int64)
    zcol_branch[z_rows] = np.arange(z_rows.size)
    terminals = boundary_nodes(circuit)  # terminations and elements to ground, one column per node
    y_cell_rows = np.flatnonzero(np.diff(shunt_rest.indptr))
    # the terminations' columns first, in _Boundary order: their admittances are then the table's first columns
    # as they come (the whole table, without a zeroed table and a scattered sum, when no cell adds to it)
    terminal_rows = np.asarray(terminals, dtype=np.int64)
    y_rows = np.concatenate([terminal_rows, np.setdiff1d(y_cell_rows, terminal_rows)])
    ycol_node = np.full(n, -1, dtype=np.int64)
    ycol_node[y_rows] = np.arange(y_rows.size)
    # the cells' part of the y corrections, as a (ky, n_tabulated) map
    y_extra = sp.csr_matrix((np.ones(y_cell_rows.size), (ycol_node[y_cell_rows], np.arange(y_cell_rows.size))),
                            shape=(y_rows.size, y_cell_rows.size)) @ shunt_rest[y_cell_rows]
    sample_cell = circuit.sample_cell
    sample_affine = kinds.shunt_affine[sample_cell] if sample_cell.size else np.zeros(0, dtype=bool)
    tabulated_column = np.full(circuit.n_cells, -1, dtype=np.int64)
    tabulated_column[tabulated] = np.arange(tabulated.size)
    samples_are_branches = bool(np.all(circuit.sample_node < 0)
                                and np.array_equal(circuit.sample_branch, np.arange(nb)))
    voigt_terms = _voigt_terms(circuit, np.flatnonzero(in_loop)) if voigt else (None, None, None)
    return ElementLayout(R=R, L=L, C=C, zcol=zcol_branch, ycol=ycol_node, tabulated=tabulated,
                         z_extra=series_rest[z_rows], y_extra=y_extra.tocsr(), ky=int(y_rows.size),
                         womersley_groups=womersley_groups, z_womersley=series_womersley[z_rows],
                         n_terminal_columns=terminal_rows.size, boundary_layout=_boundary_layout(circuit),
                         sample_c=np.where(sample_affine, circuit.cell_compliance[sample_cell], 0.0),
                         sample_col=np.where(sample_affine, -1, tabulated_column[sample_cell]),
                         samples_are_branches=samples_are_branches, element_zcol=zcol_branch[circuit.element_branch],
                         voigt_ptr=voigt_terms[0],
                         voigt_c=voigt_terms[1], voigt_tau=voigt_terms[2])


def _voigt_terms(circuit: Circuit, cells: np.ndarray):
    """(ptr, c, τ): node i's Voigt shunt is Σ_t jω c_t / (1 + jω τ_t) over t in ptr[i] … ptr[i + 1] − 1, the
    cells' weighted compliances summed per node and relaxation time."""
    n = circuit.n_nodes
    vessels = circuit.network.vessels
    tau_of_vessel = np.array([float(v.wall_parameters.get("relaxation_time", 0.0)) if v.wall == "voigt" else 0.0
                              for v in vessels])
    part = circuit.shunt_map[:, cells].tocoo()  # (nodes, these cells): the weights
    node = part.row.astype(np.int64)
    tau = tau_of_vessel[circuit.cell_vessel[cells[part.col]]]
    weighted = part.data * circuit.cell_compliance[cells[part.col]]
    keys, inverse = np.unique(np.stack([node.astype(float), tau]), axis=1, return_inverse=True)
    c = np.bincount(np.ravel(inverse), weights=weighted, minlength=keys.shape[1])
    term_node = keys[0].astype(np.int64)  # sorted by node, then τ
    ptr = np.zeros(n + 1, dtype=np.int64)
    ptr[1:] = np.cumsum(np.bincount(term_node, minlength=n))
    return ptr, c, np.ascontiguousarray(keys[1])


def state_rows(ppos: np.ndarray, chain: np.ndarray) -> tuple[np.ndarray, int]:
    """The positions whose (a, b) the compiled forward sweep keeps in a row of its own, numbered: the source,
    the leaves, every position that is not inside a run (``chain`` false) and the parents of those.  Inside a
    run the state is carried from cell to cell, so a vessel's cells need no state rows and the per-position
    scratch holds only what the back substitution reads (w = b / a').

    Returns ``(srow, n_state)``: ``srow[k]`` the row of position k, or −1.
    """
    n = ppos.size
    needed = np.zeros(n, dtype=bool)
    needed[0] = True
    needed[np.bincount(ppos[1:], minlength=n) == 0] = True  # leaves
    outside = np.flatnonzero(~chain[1:]) + 1
    needed[outside] = True
    needed[ppos[outside]] = True
    srow = np.full(n, -1, dtype=np.int64)
    srow[needed] = np.arange(int(needed.sum()))
    return srow, int(needed.sum())


def _plan_tables(circuit: Circuit, plan: TreePlan, f: np.ndarray, omega: np.ndarray, viscous: bool = True):
    """Tabulated corrections of one chunk: (xz (nf, kz), xy (nf, ky), cell shunts of the tabulated cells
    (nf, n_tabulated), boundary).  Womersley's viscous part enters xz as R_k φ from one φ per distinct area;
    with ``viscous`` False, for :func:`fused_kernel`'s plans only, xz is None (their only series parts are
    Womersley's, which that kernel forms itself)."""
    nf = omega.size
    boundary = _boundary(circuit, f, omega, plan.boundary_layout)
    n_terminal = plan.n_terminal_columns
    if boundary.admittance.shape[1] != n_terminal:  # tree_plan makes a new plan when they change
        raise AssertionError("the plan was made for other terminations")
    if plan.ky == n_terminal:  # (0 + y) + a = y + a: the same bits as a zeroed table with both added
        # the boundary's own array, copied only if cells add to it below (the boundary keeps its values)
        xy = boundary.admittance if not plan.y_extra.nnz else boundary.admittance.copy()
    else:
        xy = np.zeros((nf, plan.ky), dtype=complex)
        xy[:, :n_terminal] = boundary.admittance
    if not viscous:
        if plan.tabulated.size:
            _, cell_shunt = circuit.cell_impedances(omega, plan.tabulated)
            cell_shunt = np.ascontiguousarray(cell_shunt)
            if plan.y_extra.nnz:
                xy += (plan.y_extra @ cell_shunt.T).T
        else:
            cell_shunt = np.zeros((nf, 0), dtype=complex)
        return None, xy, cell_shunt, boundary
    compiled = plan.womersley_groups and compiled_module("lineanalog.physics.bessel_ratio",
                                                         1e-6 * nf * plan.z_womersley.shape[1])
    if compiled:  # one compiled pass per frequency, which writes every row: no zeros, and a kept buffer
        if plan.z_womersley.shape[0] != plan.z_extra.shape[0]:  # every row written: the two maps share their rows
            raise AssertionError("the Womersley map and the tabulated map must have the same rows")
        xz = _kept_table(nf, plan.z_extra.shape[0])
        compiled.add_viscous_corrections(omega, plan.womersley_groups, plan.z_womersley, xz, assign=True)
        kind_done("womersley-cells")  # compiled and run: its stamp (lineanalog.compiled.KINDS)
    else:
        xz = np.zeros((nf, plan.z_extra.shape[0]), dtype=complex)
    if plan.womersley_groups and not compiled:
        phi = np.concatenate([womersley_viscous_factor(omega, areas, density, viscosity)
                              for density, viscosity, areas in plan.womersley_groups], axis=1)
        xz += (plan.z_womersley @ phi.T).T
    if plan.tabulated.size:
        cell_series, cell_shunt = circuit.cell_impedances(omega, plan.tabulated)
        cell_shunt = np.ascontiguousarray(cell_shunt)
        if plan.z_extra.nnz:
            xz += (plan.z_extra @ cell_series.T).T
        if plan.y_extra.nnz:
            xy += (plan.y_extra @ cell_shunt.T).T
    else:
        cell_shunt = np.zeros((nf, 0), dtype=complex)
    if circuit.element_branch.size:  # the elements between nodes: their z(ω) in their columns
        xz[:, plan.element_zcol] += element_impedances(circuit, omega)
    return xz, xy, cell_shunt, boundary


_kept_tables = threading.local()


def _kept_table(rows: int, columns: int) -> np.ndarray:
    """An uninitialised (rows, columns) complex table for the Womersley corrections of a chunk, from a buffer kept
    for the calling thread's next chunk or solve: a fresh one of 16 MiB faulted in every page again each chunk,
    2.6 ms of a 96-frequency chunk of the 55-artery tree at 1e4 cells (about 25 ms of a solve at F = 1000).
    Kept per thread (solves in different threads at once must not share it), only the last shape, up to
    :data:`CHUNK_BYTES` × 4."""
    kept = getattr(_kept_tables, "buffer", None)
    if kept is None or kept.shape[1] != columns or kept.shape[0] < rows:
        kept = np.empty((rows, columns), dtype=complex)
        _kept_tables.buffer = kept if kept.nbytes <= 4 * CHUNK_BYTES else None
    return kept[:rows]


memory.register_release(lambda: setattr(_kept_tables, "buffer", None))


def _steady_excitation(circuit: Circuit, plan: TreePlan) -> Excitation:
    """What :func:`check_steady` reads of the excitation at 0 Hz, from the plan's element values (a tree plan's or
    a loop plan's, chords added): the branch impedances R + tabulated part (ωL = 0), the node admittances (ωC = 0,
    plus terminations, tabulated cells and the source's admittance) and the fixed pressures; :func:`assemble`
    would evaluate every cell (the lossless ladder of 1e5 cells: about 5 ms)."""
    zero = np.zeros(1)
    xz, xy, _, boundary = _plan_tables(circuit, plan, zero, zero)
    positions = np.arange(1, plan.ppos.size)
    series = np.zeros((1, circuit.n_branches), dtype=complex)
    groups = [(plan.branch[positions], plan.R[positions], plan.zcol[positions])]
    if hasattr(plan, "chords"):  # a loop plan (lineanalog.frequency.loops): its chords' impedances too
        groups.append((plan.chords, plan.chord_R, plan.chord_zcol))
    for branches, r, column in groups:
        z = r.astype(complex)
        tabulated = column >= 0
        z[tabulated] += xz[0, column[tabulated]]
        series[0, branches] = z
    shunt = np.zeros((1, circuit.n_nodes), dtype=complex)
    with_column = plan.ycol >= 0
    shunt[0, plan.order[with_column]] = xy[0, plan.ycol[with_column]]
    fixed = {index: np.zeros(1, dtype=complex) for index in boundary.open_nodes}
    if boundary.root_mode == 1:
        fixed[boundary.root] = boundary.pressure
    else:
        shunt[0, boundary.root] += boundary.source_admittance[0]
    return Excitation(omega=zero, series=series, shunt=shunt, injection=np.zeros_like(shunt), fixed=fixed,
                      cell_shunt=np.zeros((1, 0), dtype=complex))


def _check_steady_once(circuit: Circuit, plan: TreePlan) -> None:
    """:func:`check_steady` at 0 Hz, made again only when the terminations or the source are other objects than
    at the last check that passed (frozen dataclasses, as all of lineanalog's are, so the same objects have the
    same values; other classes are checked every time; the plan holds them, so their ids are not reused):
    3.5 ms a solve on a ladder of 1e5 cells otherwise."""
    network = circuit.network
    key = (tuple(network.terminations), tuple(network.terminations.values()), network.source)
    if not all(_frozen(part) for part in key[1] + (key[2],)):  # a user's class whose values may change in place
        check_steady(circuit, _steady_excitation(circuit, plan), 0)
        return
    known = getattr(plan, "_steady_passed", None)
    if (known is not None and known[0] == key[0] and known[2] is key[2]
            and all(old is new for old, new in zip(known[1], key[1]))):
        return
    check_steady(circuit, _steady_excitation(circuit, plan), 0)
    plan._steady_passed = key


def _compiled_tree(kernels, circuit, plan, f, chunk_size, full, out_p, out_q, out_zin, p_sel=None, q_sel=None,
                   q_sign=None, samples=None, eta=None, row=None):
    """Fill the outputs for all ``f`` with the compiled elimination, chunk by chunk; frequencies the kernel
    declines (ω = 0 degeneracies) are solved by :func:`solve_tree`, which treats or names them.  With ``full``
    and ``eta``/``row`` given, these receive each frequency's componentwise backward error and the row of its
    largest residual (:mod:`lineanalog.frequency.residual`), while the chunk's tables are at hand."""
    nf = f.size
    for start in range(0, nf, chunk_size):
        chunk = slice(start, min(start + chunk_size, nf))
        fc = f[chunk]
        omega = 2.0 * np.pi * fc
        if np.any(omega == 0):  # the same element values at every 0 Hz: checked once
            _check_steady_once(circuit, plan)
        fused = fused_kernel(circuit, plan, full, p_sel, q_sel, samples, omega.size, eta is not None)
        # with the fused kernel Womersley's corrections are formed block by block in the compiled call (xz None)
        xz, xy, cell_shunt, boundary = _plan_tables(circuit, plan, fc, omega, viscous=fused is None)
        root_a = boundary.pressure if boundary.root_mode == 1 else boundary.injection
        kind = _fused_kind(full, p_sel, q_sel) if fused is not None else None
        if kind == "womersley-fused":
            status = fused.womersley_input_solve(
                plan, omega, fused_viscous_arguments(plan, omega), xy, boundary.root_mode,
                np.ascontiguousarray(root_a), np.ascontiguousarray(boundary.source_admittance), out_p[chunk],
                out_zin[chunk], p_sel=p_sel)
        elif fused is not None:  # every node (with the backward error, formed per block too) or chosen sites
            residual = None
            if full:
                residual = (circuit.branch_from, circuit.branch_to) + kernels.residual._node_order(
                    plan, circuit.n_nodes, circuit.n_branches, boundary.root_mode)
            status = fused.womersley_tree_solve(
                plan, omega, fused_viscous_arguments(plan, omega), xy, boundary.root_mode,
                np.ascontiguousarray(root_a), np.ascontiguousarray(boundary.source_admittance), out_p[chunk],
                out_q[chunk], out_zin[chunk], full=full, residual=residual,
                eta=eta[chunk] if full else None, row=row[chunk] if full else None, p_sel=p_sel, q_sel=q_sel,
                q_sign=q_sign)
        else:
            status = kernels.tree_solve(plan, omega, kernel_corrections(plan, xz), xy, boundary.root_mode,
                                        np.ascontiguousarray(root_a),
                                        np.ascontiguousarray(boundary.source_admittance), out_p[chunk],
                                        out_q[chunk], out_zin[chunk], full=full, p_sel=p_sel, q_sel=q_sel,
                                        q_sign=q_sign)
        redo = np.flatnonzero(status)
        if full and eta is not None and fused is None:  # (the fused kernel's blocks have theirs)
            kernels.backward_error(plan, circuit, omega, xz, xy, boundary.root_mode, np.ascontiguousarray(root_a),
                                   np.ascontiguousarray(boundary.source_admittance), out_p[chunk], out_q[chunk],
                                   eta[chunk], row[chunk], kernels._on_two_threads)
        if redo.size:
            excitation = assemble(circuit, fc[redo])
            p, q = solve_tree(circuit, excitation)
            rows = start + redo
            if full:
                out_p[rows], out_q[rows] = p, q
                if eta is not None:
                    eta[rows], row[rows] = tree_backward_error(circuit, excitation, p, q)
            else:
                nodes = plan.order[p_sel] if p_sel is not None else np.zeros(0, dtype=np.int64)
                branches = plan.branch[q_sel] if q_sel is not None else np.zeros(0, dtype=np.int64)
                out_p[rows] = p[:, nodes]
                out_q[rows] = q[:, branches]  # q_sign turns the kernel's parent → child flows into these
            out_zin[rows] = _input_impedance(circuit, excitation, p, q)
        if samples is not None and not plan.samples_are_branches:
            kernels.flow_samples(omega, out_p[chunk], out_q[chunk], circuit.sample_branch, circuit.sample_node,
                                 circuit.sample_weight, plan.sample_c, plan.sample_col, cell_shunt, samples[chunk])
        # the kernels this chunk called, for their stamps once the solve is done (lineanalog.compiled.KINDS)
        kind_used(kind or _group_kind(full, p_sel, q_sel, AFFINE_KERNELS and plan.affine))
        # else this chunk's tables live on while the next chunk's are made: twice the memory (and 20–27 % of a
        # chunk more for the boundary's arrays on the 56-artery tree, found in review)
        del xz, xy, cell_shunt, boundary, root_a, status


def _group_kind(full: bool, p_sel, q_sel, affine: bool = False) -> str:
    """The kind (:data:`lineanalog.compiled.KINDS`) of the thread-group kernel ``kernels.tree_solve`` runs: every
    node, or a back substitution to chosen sites (a site other than the source), or the input impedance only; each
    in its own form for an affine tree (``affine``: handed ``xz`` None, :func:`kernel_corrections`), which numba
    compiles apart, so that a stamp of one form never stands for the other."""
    if full:
        kind = "tree"
    else:
        sites = (q_sel is not None and len(q_sel)) or (p_sel is not None and np.any(np.asarray(p_sel) != 0))
        kind = "tree-sites" if sites else "tree-input"
    return kind + "-affine" if affine else kind
AFFINE_KERNELS = True
"""Whether the kernels of an affine tree (:attr:`TreePlan.affine`) are handed ``xz`` None, their specialisation
without the tabulated steps; False: the general one (the tests compare the two)."""


def kernel_corrections(plan: TreePlan, xz: np.ndarray):
    """The ``xz`` the tree kernels are handed for this plan's table of series corrections: None for an affine tree
    (:attr:`TreePlan.affine`, with :data:`AFFINE_KERNELS`), whose kernels never read it, else the table."""
    return None if AFFINE_KERNELS and plan.affine else xz


FUSED_WOMERSLEY = True
"""Whether solves of Womersley trees form the corrections inside the compiled call
(:mod:`lineanalog.frequency.kernels.womersley`: input only, every node, chosen sites); False: the tabulated path
(the tests compare the two)."""


def _fused_kind(full: bool, p_sel, q_sel) -> str:
    """The kind (:data:`lineanalog.compiled.KINDS`) of the fused Womersley kernel a solve runs: every node, chosen
    sites (a site other than the source), or the input impedance (and the source's pressure) only."""
    if full:
        return "womersley-fused-tree"
    sites = (q_sel is not None and len(q_sel)) or (p_sel is not None and np.any(np.asarray(p_sel) != 0))
    return "womersley-fused-sites" if sites else "womersley-fused"


def fused_kernel(circuit: Circuit, plan: TreePlan, full: bool, p_sel, q_sel, samples, nf: int,
                 residual: bool = True):
    """:mod:`lineanalog.frequency.kernels.womersley` where it applies to this solve of ``nf`` frequencies (a
    chunk), else None: a solve of more than one block of frequencies (one block's table is small, and the
    tabulated path can split one block over two threads: ``kernels._split_forward``, ``kernels._split_back``) of a
    tree whose only tabulated series parts are Womersley's (no exact cell or lossy-wall cell with a series part,
    no element between nodes), every row of the Womersley map being a column of the branches' corrections: the
    input impedance, chosen sites, or every node with its backward error (``residual``: the fused kernel forms it
    per block; without it, the tabulated path); flow samples only with every node."""
    from lineanalog.frequency.kernels import LANES

    if nf <= LANES or (full and not residual) or (samples is not None and not full) or not fused_plan(circuit, plan):
        return None
    return compiled_module("lineanalog.frequency.kernels.womersley", 0.0)


def fused_plan(circuit: Circuit, plan) -> bool:
    """Whether :func:`fused_kernel` takes ``plan``'s solves of more than one block (its conditions on the plan: a
    tree whose only tabulated series parts are Womersley's, φ compiled), so that their chunks make no table of
    series corrections (:func:`chunk_length`)."""
    return bool(FUSED_WOMERSLEY and isinstance(plan, TreePlan) and plan.womersley_groups and not plan.z_extra.nnz
                and not circuit.element_branch.size and plan.z_womersley.shape[0] == plan.z_extra.shape[0]
                and compiled_module("lineanalog.physics.bessel_ratio", 0.0) is not None)


def fused_viscous_arguments(plan: TreePlan, omega: np.ndarray) -> tuple:
    """:func:`lineanalog.physics.bessel_ratio.viscous_arguments` of the plan's Womersley map for ``omega``; the
    parts that do not depend on ω are made once per plan."""
    from lineanalog.physics import bessel_ratio

    kept = getattr(plan, "_viscous_arguments", None)
    if kept is None:
        kept = plan._viscous_arguments = bessel_ratio.viscous_arguments(np.zeros(1), plan.womersley_groups,
                                                                        plan.z_womersley)[:8]
    return kept + bessel_ratio.viscous_speeds(omega, plan.womersley_groups)


def _input_impedance(circuit, excitation, p, q):
    from lineanalog.frequency.solution import Solution

    samples = flow_samples(circuit, excitation, p, q)
    return Solution(network=circuit.network, circuit=circuit, f=excitation.omega / (2 * np.pi), pressure_nodes=p,
                    branch_flow=q, flow_samples=samples, solver="tree").input_impedance()


CHUNK_BYTES = 16 * 2**20  # per-chunk work memory the default chunk length allows
MIN_CHUNK = 32  # frequencies per chunk at least (when there are as many): two blocks of lanes, one per core


NUMPY_CHUNK_BYTES = 256 << 20
"""The numpy and sparse paths' tables of one chunk of frequencies stay within this (for chunks of at least 8)."""


def chunk_length(circuit: Circuit, plan, nf: int) -> int:
    """Frequencies per chunk by default.

    The compiled path (``plan`` given) tabulates per frequency only the corrections it cannot form in its loop:
    terminations, Womersley's viscous factor per distinct area, and the series and shunt values of the cells that
    are neither affine in jω nor Womersley cells on an elastic wall (viscoelastic walls, exact cells;
    :meth:`Circuit.cell_impedances` of those cells only).  Both evaluations peak at about eight complex values per
    cell (or area) and frequency (128 B, measured with tracemalloc on the 55-artery tree); the compiled Womersley
    factor (:mod:`lineanalog.physics.bessel_ratio`) makes no table per area at all, so only the numpy one counts it.
    Its chunks keep that within :data:`CHUNK_BYTES`, hold whole blocks of :data:`lineanalog.frequency.kernels.LANES`
    frequencies and at least :data:`MIN_CHUNK` of them, whatever the budget: so the tables of a chunk stay within
    max(CHUNK_BYTES, 32 rows of corrections), O(cells).  Measured on the 55-artery tree, F = 1000: at 1e5 cells
    the budget alone gave chunks of 11, run in blocks of 16 lanes on one thread (2.42 s against 1.87 s with 32);
    at 1e4 cells, chunks of 96 took 152 ms and chunks of 400 (64 MiB of tables) 160–250 ms, the fresh pages of
    each chunk's tables faulting again.  An affine network has tables for its terminations only, so it is solved
    in one chunk unless it has many terminations and very many frequencies (the 56-artery tree: 6432 a chunk);
    each chunk costs about 0.2 ms of set-up, which at 100 nodes and 1000 frequencies had been a fifth of the
    solve.  The numpy path vectorises over the frequencies of a chunk and loops over nodes in Python, so fewer,
    larger chunks are what make it fast: 512 frequencies, or fewer where their tables (about sixteen complex
    values per node and branch and frequency: the element values, the elimination's a, b and the results) would pass
    :data:`NUMPY_CHUNK_BYTES` (a loop network of 10⁵ cells had asked 13 GB for one chunk of 512), but at least 8.
    A Womersley tree the fused kernels take (:func:`fused_plan`) tabulates no series corrections at all, only its
    terminations and lossy walls: the 55-artery tree at 1000 frequencies goes in one chunk rather than five of 224
    (every node 44.3 → 40.6 ms, the input impedance 6.0 → 5.4 ms; Matthys' tree 29.4 → 26.1 and 6.1 → 5.1 ms).
    """
    if plan is None:
        per_frequency = 16 * 16 * (circuit.n_nodes + circuit.n_branches)
        return int(min(nf, 512, max(8, NUMPY_CHUNK_BYTES // per_frequency)))
    # the fused Womersley kernels form the series corrections block by block: their chunks have no such table
    series = 0 if fused_plan(circuit, plan) else plan.z_extra.shape[0]
    columns = plan.ky + series + 4 * len(circuit.network.terminations) + 8
    if plan.womersley_groups and compiled_module("lineanalog.physics.bessel_ratio", 0.0) is None:
        columns += 8 * sum(group[2].size for group in plan.womersley_groups)  # φ per distinct area, in numpy
    columns += 8 * plan.tabulated.size
    length = int(min(nf, max(MIN_CHUNK, CHUNK_BYTES // (16 * columns))))
    from lineanalog.frequency.kernels import LANES

    if length < nf:  # whole blocks of lanes: a chunk of 11 had run 16 lanes for 11 frequencies
        length -= length % LANES
    return length
