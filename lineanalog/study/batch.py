"""Many variants of one tree in one pass: shared cell counts, element values as (variants × positions) arrays, and
one compiled call (:func:`lineanalog.frequency.kernels.batch.variants_solve`) with the variants as a batch axis
before the frequencies.

Two routes:

:func:`solve_networks`
    Networks of one topology (same vessels, nodes, terminated nodes and source; any lengths, profiles, loss
    models' parameters and termination values).  Each network is discretised with one shared set of cell counts
    (by default the largest of the networks' own counts, vessel by vessel) by
    :func:`~lineanalog.circuit.cells.build_circuit` — a Python build per network, as yet — and its element values
    and tables are those its own solve would use; the solve is one compiled call for a chunk of networks.  Every
    network's answer is therefore that of ``solve(network, f, outputs=sites, circuit=<its circuit>)``, bit for
    bit.
:func:`solve_variants`
    Factors on vessels' stiffness (``stiffness``, ``young_modulus``, ``wave_speed``) and values or factors of
    Windkessel and resistance terminations, as a study's parameters give them — and, with the default cells,
    vessels' areas and lengths and the blood's density and viscosity (:data:`SCALING_FIELDS`;
    :data:`lineanalog.circuit.batch.SCALINGS`: each variant's cells the base's with the constants taken out of
    their integrals, every cell of every variant in one pass): one base circuit, and each variant's element
    values formed from it as arrays, no network or circuit per variant.  By default its cells are the
    taper-corrected exact cells (:data:`lineanalog.circuit.batch.CORRECTED_CELL`: the exact two-port of each
    cell's mean uniform line with the second Magnus term of its taper — exact on a uniform vessel of any length,
    fourth order on a taper), counted by :func:`lineanalog.io.cell_counts.corrected_cell_counts` (step doubling
    of each vessel's two-port at the network's tolerance / LAW_SAFETY), vessel by vessel the largest at its most
    demanding variants (:func:`_demanding_variants`: with stiffness factors only, its smallest factor); each
    variant's cell values (y = Y/k, α/k, the π's series and end shunts) are formed inside the compiled call,
    block of frequencies by block (:func:`lineanalog.frequency.kernels.batch.variants_solve`), and the sites
    inside a cell are the partial cell's two-port from the cell's proximal node.  There is no per-variant
    ``solve`` with these cells; a variant's one-by-one answer is this route on the variant's own network with the
    same counts (equal bit for bit with power-of-two factors), and the tests measure the answers against a fine
    discretisation (within the tolerance) and prove the cell's orders.  With ``shape="T"`` (or ``"pi"``,
    ``"gamma"``; stiffness and terminals only) the tolerance rule's counts for that shape at the smallest factors,
    the compliances C_k / k from the base (:mod:`lineanalog.circuit.batch`; the Windkessel admittances by
    :func:`~lineanalog.frequency.assembly._boundary`'s own arithmetic), and the answer equals the per-variant solve
    with the same counts to rounding: the compliances differ by a few ulps between the two routes
    (tests/study/test_batch.py derives the bound on Z_in).

Results are :class:`BatchResult`: Z_in (variants, frequencies) and pressure and flow at the sites (variants,
frequencies, sites), SI, with the shared counts.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from lineanalog.circuit.batch import node_compliance, variant_cell_compliance
from lineanalog.circuit.cells import LAW_SAFETY, _wave_laws, build_circuit, cell_counts, second_order_law
from lineanalog.compiled import compiled_module, kind_done
from lineanalog.errors import LineanalogError, StudyError
from lineanalog.model.boundary import Open, Resistance, Windkessel

__all__ = ["BatchResult", "solve_networks", "solve_variants", "factor_route", "TABLE_BYTES"]

TABLE_BYTES = 64 * 2**20
"""Per chunk of variants, the stacked element tables stay within this (a chunk holds at least one variant)."""

STIFFNESS_FIELDS = {"stiffness": 1.0, "young_modulus": 1.0, "wave_speed": 2.0}
SCALING_FIELDS = ("area", "length", "density", "viscosity")
"""Vessel (and blood) fields the corrected cells' factor route takes as per-variant cell values
(:data:`lineanalog.circuit.batch.SCALINGS`): areas, lengths, density and viscosity."""
TERMINATION_FIELDS = {"r1": Windkessel, "r2": Windkessel, "compliance": Windkessel, "resistance": Resistance}
CORRECTED = "corrected"
"""The batch path's default cell: the taper-corrected exact cell (:data:`lineanalog.circuit.batch.CORRECTED_CELL`)."""


@dataclass
class BatchResult:
    """Many variants' solves.

    Attributes
    ----------
    frequencies : (nf,) Hz
    input_impedance : (variants, nf) complex, Pa·s/m³
    pressure : (variants, nf, sites) complex, Pa (per unit of the source's amplitude, as a solve gives it)
    flow : (variants, nf, sites) complex, m³/s; NaN at node sites
    sites : list
        As asked for: node names and (vessel, s) pairs.
    counts : (vessels,) int
        The shared cells per vessel.
    failed : dict
        Variant → message (its rows are NaN).
    route : str
        ``"networks"`` or ``"factors"``; ``"per-variant"`` where numba is not available.
    notes : dict
        How the counts were chosen, and the discretisation error the tolerance rule's law gives for them.
    """

    frequencies: np.ndarray
    input_impedance: np.ndarray
    pressure: np.ndarray
    flow: np.ndarray
    sites: list
    counts: np.ndarray
    failed: dict = field(default_factory=dict)
    route: str = "networks"
    notes: dict = field(default_factory=dict)


# --- shared pieces ------------------------------------------------------------------------------------------------
def _frequencies(frequencies) -> tuple[np.ndarray, float]:
    f = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise StudyError(f"frequencies must be a non-empty 1-D array of finite values >= 0 Hz, got {f!r}")
    return f, float(f.max())


def _kernels(cost_seconds: float):
    return compiled_module("lineanalog.frequency.kernels", cost_seconds, kind="batch")


def _site_list(network, sites) -> list:
    """Sites as :func:`lineanalog.solve` takes them: "root" → the source node, a [sites] label → its (vessel, s)."""
    out = []
    for site in sites or ():
        if isinstance(site, str):
            if site == "root":
                out.append(network.source.node)
            elif site in network.sites:
                vessel, s = network.sites[site]
                out.append((vessel, float(s)))
            else:
                out.append(site)
        else:
            out.append((site[0], float(site[1])))
    return out


def _topology(network) -> tuple:
    return (tuple((v.name, v.proximal, v.distal) for v in network.vessels),
            tuple((node, isinstance(t, Open)) for node, t in network.terminations.items()),
            network.source.node, network.source.kind, network.source.impedance is None)


def batch_refusal(network) -> str | None:
    """Why the batch routes cannot take ``network`` at all (None when they can): they are written for vessels
    between nodes with terminations at end nodes, and no mean flow."""
    if network.elements:
        return f"lumped element '{network.elements[0].name}'"
    if network.source.mean_flow:
        return "a mean flow ([source] mean_flow)"
    inner = next((node for node in network.terminations if network.degree(node) != 1), None)
    if inner is not None:
        return f"a termination at node '{inner}', which is not an end node"
    return None


def _check_topology(networks) -> None:
    for k, network in enumerate(networks):
        reason = batch_refusal(network)
        if reason is not None:
            raise StudyError(f"network {k} ({network.origin}): solve_networks cannot take {reason}")
    first = _topology(networks[0])
    for k, network in enumerate(networks[1:], start=1):
        mine = _topology(network)
        if mine != first:
            what = ["vessels (names and end nodes)", "terminated nodes (and which are open)", "source node",
                    "source kind", "source impedance"][next(i for i in range(5) if mine[i] != first[i])]
            raise StudyError(f"network {k} ({network.origin}) differs from network 0 ({networks[0].origin}) in its "
                             f"{what}: solve_networks needs networks of one topology")


def _shared_counts(networks, f_max, shape, shared_cells) -> np.ndarray:
    names = networks[0].vessel_names
    if shared_cells is None:
        return np.max(np.array([cell_counts(net, f_max, shape) for net in networks], dtype=np.int64), axis=0)
    if isinstance(shared_cells, dict):
        missing = [name for name in names if name not in shared_cells]
        if missing:
            raise StudyError(f"shared_cells names no count for vessel '{missing[0]}'", field="shared_cells")
        counts = np.array([shared_cells[name] for name in names])
    else:
        counts = np.asarray(shared_cells)
    if counts.shape != (len(names),) or not np.all(counts == np.round(counts)) or np.any(counts < 1):
        raise StudyError(f"shared_cells must give a positive integer count for each of the {len(names)} vessels",
                         field="shared_cells")
    return counts.astype(np.int64)


class _Sites:
    """What the kernel gathers for a list of sites on one circuit, and how the sites are formed from it
    (:func:`lineanalog.frequency.probes._probes`'s arithmetic)."""

    def __init__(self, circuit, sites):
        from lineanalog.frequency.probes import _parse_sites

        self.sites, self.node_sites, self.vessel_sites = _parse_sites(circuit, sites)
        source_node = circuit.node_index[circuit.network.source.node]
        need_nodes, samples = [index for _, index in self.node_sites], []
        for _, p_rule, q_rule in self.vessel_sites:
            need_nodes += [index for _, index in p_rule]
            samples += [j for _, j in q_rule]
        self.samples = np.unique(np.asarray(samples, dtype=np.int64))
        sample_nodes = circuit.sample_node[self.samples]
        self.nodes = np.unique(np.concatenate([np.asarray(need_nodes, dtype=np.int64),
                                               sample_nodes[sample_nodes >= 0], [source_node]]))
        self.branches = np.unique(circuit.sample_branch[self.samples])
        self.source = source_node
        self._tabulated = None

    def key(self):
        return (self.nodes.tobytes(), self.branches.tobytes())

    def form(self, circuit, omega, out_p, out_q, sample_compliance=None):
        """(pressure, flow) (..., nf, sites) from the gathered columns (..., nf, columns): one variant's, or a
        chunk's with a variant axis first (the same arithmetic elementwise, so the same bits).
        ``sample_compliance``: (..., samples) the compliances of the sample cells where they are not the
        circuit's."""
        p_cols = {int(n): k for k, n in enumerate(self.nodes)}
        q_cols = {int(b): k for k, b in enumerate(self.branches)}
        lead = out_p.shape[:-2]
        nf = omega.size
        sample_flow = {}
        if self.samples.size:
            cells = circuit.sample_cell[self.samples]
            compliance = circuit.cell_compliance[cells] if sample_compliance is None else sample_compliance
            shunt = 1j * omega[:, None] * np.asarray(compliance)[..., None, :]
            if self._tabulated is None:
                self._tabulated = ~circuit.cell_kinds().shunt_affine[cells]
            if np.any(self._tabulated):
                shunt = np.array(np.broadcast_to(shunt, lead + (nf, cells.size)))
                shunt[..., self._tabulated] = circuit.cell_impedances(omega, cells[self._tabulated])[1]
            for k, j in enumerate(self.samples):
                q = out_q[..., q_cols[int(circuit.sample_branch[j])]].copy()
                node = circuit.sample_node[j]
                if node >= 0:
                    q += circuit.sample_weight[j] * shunt[..., k] * out_p[..., p_cols[int(node)]]
                sample_flow[int(j)] = q
        pressure = np.full(lead + (nf, len(self.sites)), np.nan + 0j)
        flow = np.full(lead + (nf, len(self.sites)), np.nan + 0j)
        column = {site: k for k, site in enumerate(self.sites)}
        for name, index in self.node_sites:
            pressure[..., column[name]] = out_p[..., p_cols[index]]
        for key, p_rule, q_rule in self.vessel_sites:
            pressure[..., column[key]] = sum(w * out_p[..., p_cols[index]] for w, index in p_rule)
            flow[..., column[key]] = sum(w * sample_flow[j] for w, j in q_rule)
        return pressure, flow


def _checked_sites(circuit, sites, k=None) -> _Sites:
    """:class:`_Sites`, or a :class:`StudyError` naming the network and the site (an unknown node or vessel, a
    position beyond a vessel's end: a shorter vessel of one network may not reach a site of another)."""
    try:
        return _Sites(circuit, sites)
    except ValueError as error:
        which = "" if k is None else f"network {k} ({circuit.network.origin}): "
        raise StudyError(f"{which}{error}", field="sites") from None


def _per_variant(network, f, sites, circuit):
    """One network's solve the ordinary way: (Z_in, pressure, flow) as :class:`BatchResult` rows."""
    from lineanalog.frequency.solver import solve

    probes = solve(network, f, outputs=sites if sites else "input", circuit=circuit)
    nf = f.size
    pressure = np.full((nf, len(sites)), np.nan + 0j)
    flow = np.full((nf, len(sites)), np.nan + 0j)
    for k, site in enumerate(sites):
        if isinstance(site, str):
            pressure[:, k] = probes.node_pressure(site)
        else:
            pressure[:, k] = probes.pressure(*site)
            flow[:, k] = probes.flow(*site)
    return probes.input_impedance(), pressure, flow


def _chunk_variants(nf, plan, n_variants, per_variant_tables=True) -> int:
    per = 16 * nf * ((plan.z_extra.shape[0] if per_variant_tables else 0) + plan.ky) + 24 * plan.ppos.size
    return int(max(1, min(n_variants, TABLE_BYTES // max(per, 1))))


def _check_finite(zin, pressure, flow) -> np.ndarray:
    """Variants whose solve left a value that is not finite (Z_in may be infinite where no flow enters)."""
    bad = ~np.isfinite(pressure).all(axis=(1, 2))
    bad |= ~(np.isfinite(flow) | np.isnan(flow)).all(axis=(1, 2))
    bad |= np.isnan(zin).any(axis=1)
    return bad


# --- networks of one topology -------------------------------------------------------------------------------------
def solve_networks(networks: Sequence, frequencies, *, sites: Sequence | None = None, shared_cells=None,
                   shape: str | None = None) -> BatchResult:
    """Solve many networks of one topology at once.

    Parameters
    ----------
    networks : sequence of Network
        The same vessels (names, end nodes), terminated nodes (open or not) and source; lengths, area and stiffness
        profiles, blood, wall parameters and termination values may all differ.  Trees only.
    frequencies : array_like
        Hz, the same for every network (0 allowed).
    sites : sequence, optional
        Node names, ``"root"`` (the source node), labels of each network's ``[sites]`` (its own position: a
        longer vessel moves its sites) and ``(vessel, s)`` pairs, s in m.  Pressure at every site; flow at vessel
        sites (positive distally).
    shared_cells : sequence or dict of int, optional
        Cells per vessel (in ``network.vessels`` order, or by name) for every network; default the largest of the
        networks' own counts by their discretisation rules at the highest frequency (each network's count by its
        tolerance rule is the least that keeps its error within the tolerance, so the largest keeps every
        network's).
    shape : str, optional
        Cell shape for every vessel (default each network's rule).

    Returns
    -------
    BatchResult
        ``input_impedance`` (networks, frequencies), ``pressure`` and ``flow`` (networks, frequencies, sites), SI
        units, per unit of each network's source amplitude; ``counts`` the shared counts.  A network that cannot be
        solved (any :class:`~lineanalog.errors.LineanalogError`) is in ``failed`` with its message and NaN rows.

    Notes
    -----
    Each network is discretised by :func:`~lineanalog.circuit.cells.build_circuit` with the shared counts (a
    Python build per network), and its element values and correction tables are made as its own compiled solve
    makes them; the solves of a chunk of networks (:data:`TABLE_BYTES` of tables) are one compiled call with the
    networks as a batch axis.  Each network's numbers are those of ``lineanalog.solve(network, f, outputs=sites,
    circuit=build_circuit(network, counts=counts))`` bit for bit, whatever the other networks and the chunking.
    Frequencies the kernel declines (ω = 0 degeneracies) and networks that are not trees are solved the ordinary
    way.

    Examples
    --------
    >>> import numpy as np, lineanalog
    >>> from lineanalog.study.batch import solve_networks
    >>> base = lineanalog.examples.load("uniform-matched")
    >>> nets = [base.with_vessel(base.vessels[0].name, stiffness=lambda e, k=k: k * e) for k in (1.0, 2.0)]
    >>> out = solve_networks(nets, [0.0, 1.0, 2.0], sites=["root"])
    >>> out.input_impedance.shape, out.pressure.shape
    ((2, 3), (2, 3, 1))
    """
    networks = list(networks)
    if not networks:
        raise StudyError("solve_networks needs at least one network")
    _check_topology(networks)
    f, f_max = _frequencies(frequencies)
    omega = 2.0 * np.pi * f
    counts = _shared_counts(networks, f_max, shape, shared_cells)
    n_variants, nf = len(networks), f.size
    site_lists = [_site_list(net, sites) for net in networks]
    n_sites = len(site_lists[0])
    zin = np.full((n_variants, nf), np.nan + 0j)
    pressure = np.full((n_variants, nf, n_sites), np.nan + 0j)
    flow = np.full((n_variants, nf, n_sites), np.nan + 0j)
    failed = {}
    kernels = _kernels(1e-6 * nf * int(counts.sum()) * n_variants)
    batch_kernel = None
    if kernels is not None:
        from lineanalog.frequency.kernels import batch as batch_kernel
    from lineanalog.frequency.compiled_tree import tree_plan

    k = 0
    while k < n_variants:
        items, limit = [], None  # (variant, circuit, plan, sites) of one chunk, of at most limit networks
        while k < n_variants and (limit is None or len(items) < limit):
            try:
                circuit = build_circuit(networks[k], f_max, counts=counts, shape=shape, warn_cutoff=False)
                sites_k = _checked_sites(circuit, site_lists[k], k)
                if batch_kernel is None or not circuit.is_tree:
                    zin[k], pressure[k], flow[k] = _per_variant(networks[k], f, site_lists[k], circuit)
                else:
                    items.append((k, circuit, tree_plan(circuit), sites_k))
            except LineanalogError as error:
                failed[k] = " ".join(str(error).split())
            k += 1
            if limit is None and items:
                limit = _chunk_variants(nf, items[0][2], n_variants)
        _solve_chunk(items, f, omega, site_lists, zin, pressure, flow, failed, batch_kernel)
    return BatchResult(frequencies=f, input_impedance=zin, pressure=pressure, flow=flow, sites=site_lists[0],
                       counts=counts, failed=failed, route="networks" if batch_kernel is not None else "per-variant",
                       notes={"counts": "given" if shared_cells is not None else
                              "the largest of the networks' own counts, vessel by vessel"})


def _layout_key(plan, sites: _Sites):
    return (plan.order.tobytes(), plan.zcol.tobytes(), plan.ycol.tobytes(), plan.ky, plan.z_extra.shape[0],
            plan.n_terminal_columns) + sites.key()


def _solve_chunk(items, f, omega, site_lists, zin, pressure, flow, failed, batch_kernel):
    """Solve the (variant, circuit, plan, sites) of one chunk: those sharing the first one's layout in one call,
    any other the ordinary way."""
    from lineanalog.frequency.compiled_tree import _check_steady_once, _plan_tables

    if not items:
        return
    key = _layout_key(items[0][2], items[0][3])
    same, others = [], []
    for item in items:
        (same if _layout_key(item[2], item[3]) == key else others).append(item)
    for k, circuit, _, _ in others:
        try:
            zin[k], pressure[k], flow[k] = _per_variant(circuit.network, f, site_lists[k], circuit)
        except LineanalogError as error:
            failed[k] = " ".join(str(error).split())
    plan0, sites0 = same[0][2], same[0][3]
    nf, n, v = f.size, plan0.ppos.size, len(same)
    R, L, C = (np.empty((v, n)) for _ in range(3))
    xz = np.empty((v, nf, plan0.z_extra.shape[0]), dtype=complex)
    xy = np.empty((v, nf, plan0.ky), dtype=complex)
    root_a, root_b = (np.empty((v, nf), dtype=complex) for _ in range(2))
    ok = np.ones(v, dtype=bool)
    root_mode = None
    for i, (k, circuit, plan, _) in enumerate(same):
        try:
            if np.any(omega == 0):
                _check_steady_once(circuit, plan)
            tz, ty, _, boundary = _plan_tables(circuit, plan, f, omega)
        except LineanalogError as error:
            failed[k] = " ".join(str(error).split())
            ok[i] = False
            continue
        R[i], L[i], C[i] = plan.R, plan.L, plan.C
        xz[i], xy[i] = tz, ty  # copied: the Womersley table is a buffer the next call reuses
        root_mode = boundary.root_mode
        root_a[i] = boundary.pressure if boundary.root_mode == 1 else boundary.injection
        root_b[i] = boundary.source_admittance
    if root_mode is None:
        return
    out_p = np.empty((v, nf, sites0.nodes.size), dtype=complex)
    out_q = np.empty((v, nf, sites0.branches.size), dtype=complex)
    out_zin = np.empty((v, nf), dtype=complex)
    status = batch_kernel.variants_solve(plan0, omega, R, L, C, xz, xy, root_mode, root_a, root_b, out_p, out_q,
                                         out_zin, p_sel=plan0.position[sites0.nodes],
                                         q_sel=plan0.branch_position[sites0.branches],
                                         q_sign=plan0.sign[plan0.branch_position[sites0.branches]])
    kind_done("batch")  # compiled and run: its stamp for the next job (lineanalog.compiled.KINDS)
    for i, (k, circuit, _, sites) in enumerate(same):
        if not ok[i]:
            continue
        try:
            if status[i].any():  # an ω = 0 degeneracy: the ordinary solve treats or names it
                zin[k], pressure[k], flow[k] = _per_variant(circuit.network, f, site_lists[k], circuit)
                continue
            zin[k] = out_zin[i]
            pressure[k], flow[k] = sites.form(circuit, omega, out_p[i], out_q[i])
        except LineanalogError as error:
            failed[k] = " ".join(str(error).split())
    _mark_not_finite(zin, pressure, flow, failed, [item[0] for item in same])


def _mark_not_finite(zin, pressure, flow, failed, rows):
    rows = np.asarray([k for k in rows if k not in failed], dtype=np.int64)
    if rows.size == 0:
        return
    bad = _check_finite(zin[rows], pressure[rows], flow[rows])
    for k in rows[bad]:
        failed[int(k)] = "the solve gave a value that is not finite"
        zin[k], pressure[k], flow[k] = np.nan, np.nan, np.nan


# --- factors on one base network ----------------------------------------------------------------------------------
def factor_route(network, assignments, shape: str | None = None) -> str | None:
    """None when :func:`solve_variants` can take these study assignments ((name, values, targets) per
    parameter) on ``network`` with cells ``shape``, else why not.

    Every cell shape takes stiffness factors and termination values; the corrected cells (the default) also take
    vessels' areas and lengths, and their (or the blood's) density and viscosity (:data:`SCALING_FIELDS`)."""
    if network is None:
        return "no network"
    refusal = batch_refusal(network)
    if refusal is not None:
        return f"the network has {refusal}"
    if not all(type(t) in (Open, Resistance, Windkessel) for t in network.terminations.values()):
        return "a termination other than open, resistance or Windkessel"
    corrected = shape in (None, CORRECTED)
    for name, _, targets in assignments:
        for target in targets:
            if target.kind in ("vessel", "blood"):
                if target.field not in STIFFNESS_FIELDS and target.field not in SCALING_FIELDS:
                    return f"parameter '{name}' changes the vessels' {target.field}"
                if target.field in SCALING_FIELDS and not corrected:
                    return (f"parameter '{name}' changes the vessels' {target.field}: with shape '{shape}' the "
                            "factor route takes stiffness factors only (the default, corrected cells take areas, "
                            "lengths and blood)")
                vessels = network.vessels if target.kind == "blood" else [network.vessel(target.name)]
                wall = next((v.wall for v in vessels if v.wall != "elastic"), None)
                if wall is not None:
                    return f"parameter '{name}' changes the {target.field} of a vessel with a {wall} wall"
            elif target.kind == "termination":
                kind = TERMINATION_FIELDS.get(target.field)
                if kind is None or type(network.terminations[target.name]) is not kind:
                    return f"parameter '{name}' changes termination field {target.field}"
            else:
                return f"parameter '{name}' changes the {target.kind}"
    return None


def _factors(network, assignments, n_variants, scalings=None):
    """Per-variant stiffness factors (variants, vessels), termination fields {(node, field): (variants,)}, and the
    variants whose values a network cannot take (left to the per-variant path, which names the reason).  With
    ``scalings`` a dict, it is filled with the vessels' factors on area, length, density and viscosity
    (:data:`SCALING_FIELDS`, (variants, vessels) each) that vary."""
    names = network.vessel_names
    stiffness = np.ones((n_variants, len(names)))
    scale = {}
    fields = {}
    bad = np.zeros(n_variants, dtype=bool)
    for _, values, targets in assignments:
        values = np.asarray(values, dtype=float)
        for target in targets:
            if target.apply == "factor":
                bad |= ~(np.isfinite(values) & (values > 0))
            if target.kind in ("vessel", "blood") and target.field in SCALING_FIELDS:
                column = scale.setdefault(target.field, np.ones((n_variants, len(names))))
                chosen = range(len(names)) if target.kind == "blood" else [names.index(target.name)]
                for i in chosen:
                    if target.apply == "factor":
                        column[:, i] = column[:, i] * values
                    else:  # a value: its ratio to the base's
                        column[:, i] = values / getattr(network.vessels[i], target.field)
            elif target.kind == "vessel":
                i = names.index(target.name)
                stiffness[:, i] = stiffness[:, i] * values ** STIFFNESS_FIELDS[target.field]
            else:
                key = (target.name, target.field)
                old = fields.get(key, np.full(n_variants, float(getattr(network.terminations[target.name],
                                                                        target.field))))
                fields[key] = old * values if target.apply == "factor" else np.broadcast_to(values, old.shape)
    for (_, name), value in fields.items():
        bad |= ~np.isfinite(value)
        bad |= (value <= 0) if name == "resistance" else (value < 0)
    for node, termination in network.terminations.items():
        if type(termination) is Windkessel:
            r1 = fields.get((node, "r1"), termination.r1)
            r2 = fields.get((node, "r2"), termination.r2)
            bad |= ~(np.asarray(r1 + r2) > 0)
    bad |= ~np.isfinite(stiffness).all(axis=1)
    for name, column in scale.items():
        if name == "viscosity":  # 0 is a viscosity an inviscid vessel may take; a viscous one needs it positive
            viscous = np.array([v.viscous != "none" for v in network.vessels])
            bad |= ~(np.isfinite(column) & (column >= 0)).all(axis=1) | ((column == 0) & viscous).any(axis=1)
        else:
            bad |= ~(np.isfinite(column) & (column > 0)).all(axis=1)
    if scalings is not None:
        scalings.update({name: column for name, column in scale.items() if np.any(column != 1.0)})
    return stiffness, fields, bad


def _scaled_vessel(vessel, k=1.0, area=1.0, length=1.0, density=1.0, viscosity=1.0):
    """``vessel`` with its stiffness × k, area × a, length × λ (profiles stretched), density and viscosity scaled,
    as :func:`~lineanalog.study.parameters.apply_parameters` makes it."""
    from lineanalog.study.parameters import _scaled, _stretched

    change = {}
    if k != 1.0:
        change["stiffness"] = _scaled(vessel.stiffness, float(k))
    if area != 1.0:
        change["area"] = _scaled(vessel.area, float(area))
    if length != 1.0:
        for name in ("area", "stiffness"):
            change[name] = _stretched(change.get(name, getattr(vessel, name)), float(length))
        change["length"] = vessel.length * float(length)
    if density != 1.0:
        change["density"] = vessel.density * float(density)
    if viscosity != 1.0:
        change["viscosity"] = vessel.viscosity * float(viscosity)
    return dataclasses.replace(vessel, **change) if change else vessel


def _demanding_variants(stiffness, scalings) -> list[np.ndarray]:
    """For each vessel, the variants whose cells the counts are taken for (one array of variant indices
    (vessels,) per candidate network): the variant with the largest electrical length, λ √(d / (a k)) times the
    base's (with z' ∝ d/a, y' ∝ 1/k and the length λ, the inviscid vessel's two-port is the base's with its
    impedance level and its electrical length scaled, so its relative step-doubling error grows with the
    electrical length alone), and, where area, density or viscosity vary, the one with the smallest a d / m, the
    square of its Womersley number over the base's (the most viscous: its z' departs furthest from the base's
    shape)."""
    one = np.ones_like(stiffness)
    a, lam = scalings.get("area", one), scalings.get("length", one)
    d, m = scalings.get("density", one), scalings.get("viscosity", one)
    candidates = [np.argmax(lam * np.sqrt(d / (a * stiffness)), axis=0)]
    if any(name in scalings for name in ("area", "density", "viscosity")):
        with np.errstate(divide="ignore"):
            candidates.append(np.argmin(a * d / m, axis=0))
    return candidates


def _shared_factor_counts(network, stiffness, f_max, shape, scalings=None):
    """The counts for the base with every vessel at its most demanding variant's factors (:func:`_demanding_variants`;
    with stiffness factors only, its smallest factor), the largest over the candidates vessel by vessel, and the
    largest error their rule gives any vessel of any variant: for the corrected cells (``shape`` None or
    ``"corrected"``) :func:`~lineanalog.io.cell_counts.corrected_cell_counts`, whose step doubling keeps each
    vessel's two-port within tolerance / LAW_SAFETY; else the tolerance rule's law for ``shape``."""
    scalings = scalings or {}
    one = np.ones_like(stiffness)
    networks = []
    for chosen in _demanding_variants(stiffness, scalings):
        vessels = [_scaled_vessel(v, stiffness[j, i], *(float(scalings.get(name, one)[j, i])
                                                        for name in SCALING_FIELDS))
                   for i, (v, j) in enumerate(zip(network.vessels, chosen))]
        networks.append(dataclasses.replace(network, vessels=vessels, check_on_init=False))
    demanding = networks[0]
    if shape in (None, CORRECTED):
        from lineanalog.io.cell_counts import corrected_cell_counts

        tolerance = _tolerance(network)
        counts = np.max([corrected_cell_counts(net, tolerance, f_max) for net in networks], axis=0)
        return np.asarray(counts, dtype=np.int64), tolerance / LAW_SAFETY
    counts = np.asarray(cell_counts(demanding, f_max, shape), dtype=np.int64)
    # φ and, for T cells, B (the centre nodes) from one evaluation of the vessels' profiles
    phi, node = _wave_laws(demanding.vessels, f_max, [shape == "T"] * len(demanding.vessels))
    law = second_order_law(phi, node) / counts.astype(float) ** 2
    return counts, float(np.max(law)) if law.size else 0.0


def _tolerance(network) -> float:
    """The network's discretisation tolerance, or the default 1e-3 where its rule is another (cells, lengths)."""
    tolerance = network.discretisation.tolerance
    return float(tolerance) if tolerance is not None else 1e-3


def solve_variants(network, assignments, frequencies, *, sites: Sequence | None = None, shape: str | None = None,
                   counts=None) -> BatchResult:
    """Solve the variants of ``network`` that factors on stiffness, areas, lengths and blood and termination values
    make, without a network or a circuit per variant.

    Parameters
    ----------
    network : Network
        The base network (a tree whose terminations are open ends, resistances and Windkessels).
    assignments : sequence of (name, values, targets)
        Per study parameter: its name, its values (variants,) and its resolved
        :class:`~lineanalog.study.parameters.Target` list, applied in order as
        :func:`~lineanalog.study.parameters.apply_parameters` applies them: factors on ``stiffness``,
        ``young_modulus`` (E ×k) and ``wave_speed`` (E ×k²) of elastic vessels; values or factors of ``r1``,
        ``r2``, ``compliance`` (Windkessels) and ``resistance``; with the default cells factors on ``area``,
        factors or values of ``length``, ``density`` and ``viscosity`` (of vessels, or ``blood.*``).  A site on a
        vessel whose length varies keeps its place relative to the length.  :func:`factor_route` says whether
        they qualify.
    frequencies : array_like
        Hz.
    sites : sequence, optional
        As :func:`solve_networks`.
    shape : str, optional
        ``None`` or ``"corrected"`` (the default): the taper-corrected exact cells of
        :data:`lineanalog.circuit.batch.CORRECTED_CELL` (exact on uniform vessels, fourth order on tapers), counted
        by :func:`~lineanalog.io.cell_counts.corrected_cell_counts` at the network's tolerance, their values
        formed per variant inside the compiled call; sites inside a cell are the cell's own two-port from its
        proximal node (a partial corrected cell).  A cell shape of :func:`~lineanalog.circuit.cells.build_circuit`
        (``"T"``, ``"pi"``, ``"gamma"``): that shape, counted by the tolerance rule, every variant's answer that of
        its own solve with the same counts.
    counts : sequence of int, optional
        Shared cells per vessel; default the rule's for the most demanding variant (module notes).

    Returns
    -------
    BatchResult
        ``route="factors"``; ``notes`` has the counts' rule and the largest error the tolerance rule's law gives
        them (``law_error``, the relative error of propagation and image impedance; the rule itself asks for its
        tolerance / LAW_SAFETY).  Variants whose values the network cannot take (a factor ≤ 0, R1 + R2 ≤ 0 …)
        are in ``failed``.
    """
    reason = factor_route(network, assignments, shape)
    if reason is not None:
        raise StudyError(f"solve_variants cannot take these parameters: {reason}")

    f, f_max = _frequencies(frequencies)
    omega = 2.0 * np.pi * f
    lengths = {len(np.atleast_1d(values)) for _, values, _ in assignments}
    if len(lengths) > 1:
        raise StudyError("every parameter needs one value per variant")
    n_variants = lengths.pop() if lengths else 1
    scalings = {}
    stiffness, fields, bad = _factors(network, assignments, n_variants, scalings)
    law = None
    if counts is None:
        counts, law = _shared_factor_counts(network, np.where(bad[:, None], 1.0, stiffness), f_max, shape,
                                            {name: np.where(bad[:, None], 1.0, x) for name, x in scalings.items()})
    counts = np.asarray(counts, dtype=np.int64)
    site_list = _site_list(network, sites)
    nf, n_sites = f.size, len(site_list)
    zin = np.full((n_variants, nf), np.nan + 0j)
    pressure = np.full((n_variants, nf, n_sites), np.nan + 0j)
    flow = np.full((n_variants, nf, n_sites), np.nan + 0j)
    failed = {int(k): "values the network cannot take (the per-variant path names them)"
              for k in np.flatnonzero(bad)}
    notes = {"counts": "the tolerance rule's for the smallest stiffness factor of each vessel over the variants"
             if law is not None else "given",
             "law_error": law, "law_safety": LAW_SAFETY}
    if _kernels(10.0) is None:  # no Python path: the kernels are needed whatever the size
        raise StudyError("solve_variants needs the compiled kernels (numba)")
    from lineanalog.frequency.kernels import batch as batch_kernel

    corrected = shape in (None, CORRECTED)
    notes["cells"] = CORRECTED if corrected else (shape or "the network's rule")
    if corrected:
        notes["counts"] = ("corrected_cell_counts (step doubling, each vessel's two-port within tolerance / "
                           "LAW_SAFETY), vessel by vessel the largest of its counts at its most demanding "
                           "variants' factors (the largest electrical length; the most viscous)" if law is not None
                           else "given")
    base = _factor_base(network, f, counts, None if corrected else shape, site_list, corrected)
    circuit, plan, sites_of, setup = base.circuit, base.plan, base.sites, base.setup
    xz0, xy0, root_a, root_b, boundary = base.xz0, base.xy0, base.root_a, base.root_b, base.boundary
    wk_nodes, resistance_columns, affine = base.wk_nodes, base.resistance_columns, base.affine
    p_sel, q_sel, q_sign, skip = base.p_sel, base.q_sel, base.q_sign, base.skip
    single_cell_nodes, position_vessel = base.single_cell_nodes, base.position_vessel
    good = np.flatnonzero(~bad)
    varied = _varied_vessels(scalings) if corrected else []
    chunk = _chunk_variants(nf, plan, good.size, per_variant_tables=False)
    if varied:  # each variant's own lanes of the varied vessels' cells (and their temporaries)
        per = 8 * base.lanes.size + 16 * 12 * nf * sum(
            circuit.layouts[i].cells.stop - circuit.layouts[i].cells.start for i in varied)
        chunk = int(max(1, min(chunk, TABLE_BYTES // per)))
    for start in range(0, good.size, chunk):
        rows = good[start:start + chunk]
        v = rows.size
        if corrected:
            C = plan.C[None]
        elif single_cell_nodes:  # C of a node = 1.0 × one cell's: C_node / k, the same bits as (1.0 × C_k / k)
            C = plan.C[None, :] / stiffness[rows][:, position_vessel]
        else:
            C = node_compliance(circuit, variant_cell_compliance(circuit, stiffness[rows]), affine)[:, plan.order]
        # the corrected route's tables are formed in the kernel: only the terminations' columns per variant
        xy = np.repeat((xy0[:, :plan.n_terminal_columns] if corrected else xy0)[None], v, axis=0)
        if wk_nodes:
            _windkessel_columns(network, fields, rows, setup, wk_nodes, omega, xy)
        for column, node in resistance_columns:
            value = fields.get((node, "resistance"))
            if value is not None:
                xy[:, :, column] = (1.0 / value[rows])[:, None] + 0j
        out_p = np.empty((v, nf, sites_of.nodes.size), dtype=complex)
        out_q = np.empty((v, nf, sites_of.branches.size), dtype=complex)
        out_zin = np.empty((v, nf), dtype=complex)
        lanes = base.lanes
        if varied:
            lanes = _variant_lanes(base, scalings, varied, rows, omega)
        cells = (lanes, np.ascontiguousarray(stiffness[rows])) + base.cells[3:] if corrected else None
        status = batch_kernel.variants_solve(plan, omega, plan.R[None], plan.L[None], C, xz0, xy, boundary.root_mode,
                                             root_a, root_b, out_p, out_q, out_zin, p_sel=p_sel, q_sel=q_sel,
                                             q_sign=q_sign, skip=skip, cells=cells)
        kind_done("batch")
        declined = status.any(axis=1)
        for k in rows[declined]:
            failed[int(k)] = "an ω = 0 degeneracy the batch kernel leaves to the per-variant path"
        if corrected:
            p_rows, f_rows = sites_of.form(out_p, out_q, stiffness[rows],
                                           {name: x[rows] for name, x in scalings.items()})
        else:
            sample_cells = circuit.sample_cell[sites_of.samples]
            sample_c = (circuit.cell_compliance[sample_cells][None, :]
                        / stiffness[rows][:, circuit.cell_vessel[sample_cells]])
            p_rows, f_rows = sites_of.form(circuit, omega, out_p, out_q, sample_c)
        kept = rows[~declined]
        zin[kept], pressure[kept], flow[kept] = out_zin[~declined], p_rows[~declined], f_rows[~declined]
        _mark_not_finite(zin, pressure, flow, failed, rows)
    return BatchResult(frequencies=f, input_impedance=zin, pressure=pressure, flow=flow, sites=site_list,
                       counts=counts, failed=failed, route="factors", notes=notes)


def _varied_vessels(scalings) -> list[int]:
    """The vessels whose area, length, density or viscosity differ from the base's in some variant."""
    if not scalings:
        return []
    return [int(i) for i in np.flatnonzero(np.any([np.any(x != 1.0, axis=0) for x in scalings.values()], axis=0))]


def _variant_lanes(base, scalings, varied, rows, omega) -> np.ndarray:
    """The lanes (variants, blocks, 10, cells, LANES) of the variants ``rows``: the base's, with the cells of the
    ``varied`` vessels formed from each variant's factors (:data:`lineanalog.circuit.batch.SCALINGS`).

    Where z' of a vessel is the base's times one constant p = d / a for every variant of the chunk (no viscous
    loss, or m = a d: the viscous part 8πμm/(a A0)² φ then scales as d / a too, φ's α unchanged), the cell's
    values are the base's scaled — Z, ZY, α by λ p, λ² p, λ² p, Y by λ, α² by λ⁴ p² — one product of the
    lanes; the other vessels' cells are formed anew, every cell of every variant in one pass
    (:func:`~lineanalog.circuit.batch.table_cell_values`)."""
    from lineanalog.circuit.batch import cell_table, table_cell_values
    from lineanalog.frequency.kernels.batch import cell_lanes

    circuit = base.circuit
    one = np.ones((rows.size, len(varied)))
    a, lam, d, m = (scalings[name][rows][:, varied] if name in scalings else one
                    for name in ("area", "length", "density", "viscosity"))
    inviscid = np.array([circuit.network.vessels[i].viscous == "none" for i in varied])
    scalable = np.all(inviscid[None, :] | (m == a * d), axis=0)
    lanes = np.repeat(base.lanes[None], rows.size, axis=0)
    if np.any(scalable):
        p = d / a
        powers = np.stack([lam * p, lam * p, lam * lam * p, lam * lam * p, lam, lam, lam * lam * p, lam * lam * p,
                           (lam * lam * p) ** 2, (lam * lam * p) ** 2], axis=1)  # (variants, 10, vessels)
        for j in np.flatnonzero(scalable):
            cells = circuit.layouts[varied[j]].cells
            lanes[:, :, :, cells] *= powers[:, None, :, j, None, None]
    anew = [varied[j] for j in np.flatnonzero(~scalable)]
    if anew:
        key = tuple(anew)
        if base.tables.get(key) is None:  # the vessels' cells, kept for the next chunk
            layouts = [circuit.layouts[i] for i in anew]
            cells = np.concatenate([np.arange(x.cells.start, x.cells.stop) for x in layouts])
            base.tables[key] = (cells, cell_table([circuit.network.vessels[i] for i in anew],
                                                  [x.boundaries for x in layouts], circuit.cell_inertance[cells],
                                                  circuit.cell_compliance[cells], circuit.cell_resistance[cells]))
        cells, table = base.tables[key]
        Z, Y, alpha = table_cell_values(table, omega, **{name: x[rows][:, anew] for name, x in scalings.items()})
        lanes[:, :, :, cells] = cell_lanes(Z, Y, alpha)
    return lanes


_BASES: dict = {}  # the last few bases of solve_variants: (network, its base), by key (see _factor_base)


def _factor_base(network, f, counts, shape, site_list, corrected=False):
    """What :func:`solve_variants` makes once per base network, frequencies, counts and sites: the circuit, its
    plan and tables, the sites' columns and the maps of the variants' element values.  Kept for the next call
    with the same (the chunks of a study on one process or worker: a base costs about 0.2 s on the 55-artery
    tree, as much as 25 of its variants)."""
    from types import SimpleNamespace

    from lineanalog.frequency.assembly import _kept_terminal_setup
    from lineanalog.frequency.compiled_tree import _check_steady_once, _plan_tables, tree_plan
    from lineanalog.frequency.kernels import batch as batch_kernel

    key = (id(network), f.tobytes(), np.asarray(counts).tobytes(), shape, repr(site_list), corrected)
    kept = _BASES.get(key)
    if kept is not None and kept[0] is network:
        return kept[1]
    omega = 2.0 * np.pi * f
    circuit = build_circuit(network, float(f.max()), counts=counts, shape="exact" if corrected else shape,
                            warn_cutoff=False)
    if not circuit.is_tree:
        raise StudyError("solve_variants needs a tree")
    plan = tree_plan(circuit)
    if plan.y_extra.nnz and not corrected:
        if shape == "exact":  # the solver's exact cells tabulate every value: the corrected cells are their route
            raise StudyError("solve_variants: shape 'exact' has no factor route; the default cells (None, "
                             "'corrected') are the exact cells with their taper's correction", field="shape")
        raise StudyError("solve_variants: cells add to a terminated node's table (a lossy wall there)")
    if np.any(omega == 0):
        _check_steady_once(circuit, plan)
    xz0, xy0, _, boundary = _plan_tables(circuit, plan, f, omega)
    setup = _kept_terminal_setup(circuit, plan.boundary_layout)
    cells = None
    if corrected:
        cells, xy0 = _corrected_tables(circuit, plan, omega, boundary)
        sites_of = _CellSites(circuit, site_list, omega)
        sites_of.cell_values = cells[:3]
    else:
        sites_of = _checked_sites(circuit, site_list)
    affine = circuit.cell_kinds().shunt_affine
    p_sel = plan.position[sites_of.nodes]
    q_sel = plan.branch_position[sites_of.branches]
    # the plan's node compliances: where each node's is one elastic cell's with weight 1 (T cells), the variant's
    # is the base's over its vessel's factor; otherwise the shunt map sums each variant's cell compliances
    part = circuit.shunt_map[:, affine].tocsr()
    node_vessel = np.zeros(circuit.n_nodes, dtype=np.int64)
    rows_with = np.flatnonzero(np.diff(part.indptr) == 1)
    node_vessel[rows_with] = circuit.cell_vessel[np.flatnonzero(affine)[part.indices[part.indptr[rows_with]]]]
    node_name = {index: name for name, index in circuit.node_index.items()}
    base = SimpleNamespace(
        circuit=circuit, plan=plan, sites=sites_of, setup=setup, xz0=xz0.copy()[None], xy0=np.array(xy0), cells=cells,
        lanes=batch_kernel.cell_lanes(*cells[:3]) if corrected else None,
        root_a=(boundary.pressure if boundary.root_mode == 1 else boundary.injection)[None],
        root_b=boundary.source_admittance[None], boundary=boundary,
        wk_nodes=[name for name, t in network.terminations.items() if type(t) is Windkessel],
        # (column, node name) of each resistance (setup.names are messages, "termination at node '…'")
        resistance_columns=[(column, node_name[setup.nodes[column]]) for column, termination, *_ in setup.columns
                            if type(termination) is Resistance],
        affine=affine, p_sel=p_sel, q_sel=q_sel, q_sign=plan.sign[q_sel],
        skip=batch_kernel.subtree_skips(plan.ppos, p_sel, q_sel),
        single_cell_nodes=bool(np.all(np.diff(part.indptr) <= 1) and np.all(part.data == 1.0)),
        position_vessel=node_vessel[plan.order],  # nodes without compliance: C = 0 / k = 0 whatever the vessel
        tables={})  # the varied vessels' cell tables (_variant_lanes)
    while len(_BASES) >= 2:
        _BASES.pop(next(iter(_BASES)))
    _BASES[key] = (network, base)
    return base


def _corrected_tables(circuit, plan, omega, boundary):
    """The corrected cells' arrays for the kernel (:func:`~lineanalog.frequency.kernels.batch.variants_solve`'s
    ``cells`` but the factors) and the terminations' table (nf, ky) with zeros in the cells' columns."""
    from lineanalog.circuit.batch import corrected_cell_values

    nf = omega.size
    cz = np.empty((nf, circuit.n_cells), dtype=complex)
    cy = np.empty_like(cz)
    ca = np.empty_like(cz)
    for vessel, layout in zip(circuit.network.vessels, circuit.layouts):
        cells = layout.cells
        try:
            cz[:, cells], cy[:, cells], ca[:, cells] = corrected_cell_values(
                vessel, layout.boundaries[:-1], layout.boundaries[1:], circuit.cell_inertance[cells],
                circuit.cell_compliance[cells], circuit.cell_resistance[cells], omega)
        except ValueError as error:
            raise StudyError(f"solve_variants: {error}") from None
    # exact-shape layout: cell c is branch b_c from its proximal node to its distal node
    branch = circuit.series_map.tocsc().indices
    if branch.size != circuit.n_cells:
        raise AssertionError("an exact cell must have one branch")
    zrow = plan.zcol[plan.branch_position[branch]]
    zrow_cell = np.empty(plan.z_extra.shape[0], dtype=np.int64)
    zrow_cell[zrow] = np.arange(circuit.n_cells)
    ends = np.concatenate([circuit.branch_from[branch], circuit.branch_to[branch]])
    yrow = plan.ycol[plan.position[ends]]
    cell = np.tile(np.arange(circuit.n_cells), 2)
    side = np.repeat(np.array([0, 1], dtype=np.int64), circuit.n_cells)
    order = np.lexsort((side, cell, yrow))
    yptr = np.concatenate([[0], np.cumsum(np.bincount(yrow, minlength=plan.ky))]).astype(np.int64)
    xy0 = np.zeros((nf, plan.ky), dtype=complex)
    xy0[:, :plan.n_terminal_columns] = boundary.admittance
    return (cz, cy, ca, circuit.cell_vessel.astype(np.int64), zrow_cell, yptr, cell[order].astype(np.int64),
            side[order]), xy0


class _CellSites:
    """The sites of a corrected-cell circuit: node sites as gathered; a vessel site at s in cell [a, b] is the
    partial corrected cell [a, s]'s two-port applied forwards to (P_a, Q_a), Q_a the flow into the cell at a
    (branch flow + proximal shunt × P_a): [P_s, Q_s] = [[D, −B], [−C, A]] [P_a, Q_a]."""

    def __init__(self, circuit, sites, omega):
        from lineanalog.circuit.batch import corrected_cell_values

        try:
            self.sites, node_sites, vessel_sites = _parse(circuit, sites)
        except ValueError as error:
            raise StudyError(str(error), field="sites") from None
        branch_of = circuit.series_map.tocsc().indices
        self.omega = omega
        self.node_sites = node_sites
        self.vessel_sites = []
        self.partial = {}  # vessel site → its partial cell [a, s] on the base, and its integrals
        self.tables = {}  # the varied sites' cell tables (_scaled_values)
        self.circuit = circuit
        nodes, branches = [circuit.node_index[circuit.network.source.node]], []
        for key in vessel_sites:
            name, s = key
            vi = circuit.network.vessel_index(name)
            vessel, layout = circuit.network.vessels[vi], circuit.layouts[vi]
            bounds = layout.boundaries
            i = int(np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, bounds.size - 2))
            c = layout.cells.start + i
            b = int(branch_of[c])
            a, end = float(bounds[i]), min(float(s), float(bounds[i + 1]))
            integrals = (np.atleast_1d(vessel.inertance(a, end)), np.atleast_1d(vessel.compliance(a, end)),
                         np.atleast_1d(vessel.poiseuille_resistance(a, end) if vessel.viscous != "none" else 0.0))
            part = corrected_cell_values(vessel, np.array([a]), np.array([end]), *integrals, omega)
            node = int(circuit.branch_from[b])
            nodes.append(node)
            branches.append(b)
            self.vessel_sites.append((key, vi, node, b, c, tuple(x[:, 0] for x in part)))
            self.partial[key] = (a, end, integrals)
        nodes += [index for _, index in node_sites]
        self.nodes = np.unique(np.asarray(nodes, dtype=np.int64))
        self.branches = np.unique(np.asarray(branches, dtype=np.int64))
        self.cell_values = None  # (cz, cy, ca) of the circuit's cells, set by the base

    def form(self, out_p, out_q, stiffness, scalings=None):
        """(pressure, flow) (variants, nf, sites) from the gathered columns, ``stiffness`` (variants, vessels)
        (:func:`~lineanalog.frequency.kernels.batch.cell_sites`); on a vessel whose area, length or blood vary
        (``scalings``: :func:`_factors`'), the site's cell and partial cell are each variant's own
        (:meth:`_scaled_values`): a site keeps its place relative to the vessel's length, as a ``[sites]`` label
        moves with a stretched vessel."""
        p_cols = {int(n): k for k, n in enumerate(self.nodes)}
        q_cols = {int(b): k for k, b in enumerate(self.branches)}
        lead, nf = out_p.shape[:-2], self.omega.size
        column = {site: k for k, site in enumerate(self.sites)}
        pressure = np.full(lead + (nf, len(self.sites)), np.nan + 0j)
        flow = np.full(lead + (nf, len(self.sites)), np.nan + 0j)
        for name, index in self.node_sites:
            pressure[..., column[name]] = out_p[..., p_cols[index]]
        from lineanalog.frequency.kernels.batch import cell_sites

        cz, cy, ca = self.cell_values
        varied = set(_varied_vessels(scalings))
        scaled = [site for site in self.vessel_sites if site[1] in varied]
        if scaled:
            whole, part = self._scaled_values(scaled, scalings)
        for key, vi, node, b, c, (pz, py, pa) in self.vessel_sites:
            out = np.empty((2,) + lead + (nf,), dtype=complex)
            if vi in varied:  # each variant's own cell and partial cell
                j = scaled.index(next(site for site in scaled if site[0] == key))
                values = tuple(x[..., j] for x in whole + part)
            else:
                values = tuple(x[None] for x in (cz[:, c], cy[:, c], ca[:, c], pz, py, pa))
            cell_sites(*(np.ascontiguousarray(x) for x in values), np.ascontiguousarray(stiffness[:, vi]),
                       np.ascontiguousarray(out_p[..., p_cols[node]]), np.ascontiguousarray(out_q[..., q_cols[b]]),
                       out[0], out[1])
            pressure[..., column[key]], flow[..., column[key]] = out[0], out[1]
        return pressure, flow

    def _scaled_values(self, scaled, scalings):
        """((Z, Y, α) of the whole cells, (Z, Y, α) of the partial cells), each (variants, nf, sites), of the
        vessel sites ``scaled`` on vessels whose factors vary: every site of every variant in one pass
        (:func:`~lineanalog.circuit.batch.table_cell_values`); the sites' tables kept for the next chunk."""
        from lineanalog.circuit.batch import cell_table, table_cell_values

        key = tuple(site[0] for site in scaled)
        if key not in self.tables:
            circuit = self.circuit
            vessels, whole, part, cells, integrals = [], [], [], [], []
            for site, vi, _, _, c, _ in scaled:
                layout = circuit.layouts[vi]
                i = c - layout.cells.start
                a, end, values = self.partial[site]
                vessels.append(circuit.network.vessels[vi])
                whole.append(layout.boundaries[i:i + 2])
                part.append(np.array([a, end]))
                cells.append(c)
                integrals.append(values)
            cells = np.asarray(cells)
            L, C, R = (np.concatenate(x) for x in zip(*integrals))
            self.tables[key] = (cell_table(vessels, whole, circuit.cell_inertance[cells],
                                           circuit.cell_compliance[cells], circuit.cell_resistance[cells]),
                                cell_table(vessels, part, L, C, R), np.array([site[1] for site in scaled]))
        whole, part, vessel = self.tables[key]
        factors = {name: x[:, vessel] for name, x in scalings.items()}
        return table_cell_values(whole, self.omega, **factors), table_cell_values(part, self.omega, **factors)


def _parse(circuit, sites):
    """(sites, node sites [(name, node)], vessel sites [(vessel, s)]) as :func:`lineanalog.frequency.probes.
    _parse_sites` checks them."""
    from lineanalog.frequency.probes import _parse_sites

    parsed, node_sites, vessel_sites = _parse_sites(circuit, sites)
    return parsed, node_sites, [key for key, _, _ in vessel_sites]


def _windkessel_columns(network, fields, rows, setup, wk_nodes, omega, xy):
    """The Windkessels' admittances of the variants ``rows`` into their columns of ``xy`` (variants, nf, ky):
    :func:`~lineanalog.frequency.assembly._boundary`'s constants and arithmetic, per variant."""
    v = rows.size
    values = {}
    for name in ("r1", "r2", "compliance"):
        base = np.array([getattr(network.terminations[node], name) for node in wk_nodes], dtype=float)
        column = np.repeat(base[None], v, axis=0)
        for j, node in enumerate(wk_nodes):
            changed = fields.get((node, name))
            if changed is not None:
                column[:, j] = changed[rows]
        values[name] = column
    r1, r2, compliance = values["r1"], values["r2"], values["compliance"]
    total, tau1, tau2, r2_squared_c = r1 + r2, r1 * r2 * compliance, r2 * compliance, (r2 * r2) * compliance
    w2 = (omega * omega)[None, :, None]
    denominator = total[:, None, :] * total[:, None, :] + w2 * (tau1 * tau1)[:, None, :]
    real = (total[:, None, :] + w2 * (tau1 * tau2)[:, None, :]) / denominator
    imag = omega[None, :, None] * r2_squared_c[:, None, :] / denominator
    admittance = np.empty(real.shape, dtype=complex)
    admittance.real, admittance.imag = real, imag
    xy[:, :, setup.wk_index] = admittance


# --- studies ------------------------------------------------------------------------------------------------------
def study_route(network, parameters, targets: dict, values: np.ndarray, outputs, frequencies, shape) -> dict:
    """How :func:`lineanalog.study.run_study` computes a study's variants, decided once when it is planned (so
    every chunk, worker and resumed run takes the same route): ``{"path": "batch", ...}`` with the shared cell
    counts when every output is ``zin``, every parameter a factor route's (:func:`factor_route`) and the compiled
    kernels are there; else ``{"path": "per-variant", "reason": ...}``.  JSON-able (it goes into the results'
    ``study`` attribute)."""
    def per_variant(reason):
        return {"path": "per-variant", "reason": reason}

    if network is None:
        return per_variant("no network")
    if not outputs or any(spec.kind != "zin" for spec in outputs):
        return per_variant("an output other than zin (the batch path gives the input impedance)")
    f = np.asarray(frequencies, dtype=float)
    if f.size == 0:
        return per_variant("no frequencies")
    assignments = [(p.name, values[:, j], targets[p.name]) for j, p in enumerate(parameters) if targets[p.name]]
    reason = factor_route(network, assignments, shape)
    if reason is not None:
        return per_variant(reason)
    if not network.is_tree():
        return per_variant("the network has loops")
    if _kernels(10.0) is None:
        return per_variant("the compiled kernels (numba) are not available")
    scalings = {}
    stiffness, _, bad = _factors(network, assignments, values.shape[0], scalings)
    counts, law = _shared_factor_counts(network, np.where(bad[:, None], 1.0, stiffness), float(f.max()), shape,
                                        {name: np.where(bad[:, None], 1.0, x) for name, x in scalings.items()})
    corrected = shape in (None, CORRECTED)
    rule = ("corrected_cell_counts (step doubling: each vessel's two-port within tolerance / LAW_SAFETY)" if corrected
            else "the tolerance rule's")
    return {"path": "batch", "route": "factors", "cell": CORRECTED if corrected else shape,
            "cells": [int(c) for c in counts], "total_cells": int(counts.sum()),
            "counts_rule": f"{rule}, vessel by vessel the largest at its most demanding variants over all the "
                           "variants (the largest electrical length λ √(d / (a k)); where area or blood vary, "
                           "also the smallest a d / m): every variant's discretisation error within the tolerance",
            "law_error": law}


def study_chunk(plan, rows: slice):
    """The zin of the variants ``rows`` of a batch-route study plan: (Z_in (variants, nf), failed variants as
    positions within ``rows``), or None when the chunk must go variant by variant (a base network that cannot be
    solved: every variant then fails with its own message)."""
    assignments = [(p.name, plan.values[rows, j], plan.targets[p.name]) for j, p in enumerate(plan.parameters)
                   if plan.targets[p.name]]
    try:
        out = solve_variants(plan.network, assignments, plan.frequencies, shape=plan.analysis.shape,
                             counts=plan.batch["cells"])
    except LineanalogError:
        return None
    return out.input_impedance, sorted(out.failed)
