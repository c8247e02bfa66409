"""The batch path (lineanalog.study.batch): many variants of one tree in one compiled call.

* :func:`solve_networks` gives each network's own solve (the same cell counts), bit for bit: it makes each
  network's element values and tables as its own solve does and runs the same block function on them.
* :func:`solve_variants` forms the variants' compliances as C_k / k from one base circuit; the per-variant build
  integrates ∫ ds / (k E).  With power-of-two factors both are exact scalings of the same numbers, so the answers
  are equal bit for bit; with any other factors they differ by the roundings of the compliances, bounded here by a
  first-order (adjoint) bound on Z_in.
* A known answer through the batch path (Γ at a junction, eq. 6), a study through run_study's batch route,
  chunk-independence, and the fallback.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import lineanalog
from lineanalog.circuit.batch import variant_cell_compliance
from lineanalog.circuit.cells import build_circuit
from lineanalog.compiled import compiled_module
from lineanalog.frequency.assembly import assemble
from lineanalog.frequency.solver import solve
from lineanalog.study import Analysis, Parameter, Sampling, Study, run_study
from lineanalog.study.batch import solve_networks, solve_variants
from lineanalog.study.parameters import apply_parameters, resolve
from tests.networks import random_network, random_tree

EPS = np.finfo(float).eps
pytestmark = pytest.mark.skipif(compiled_module("lineanalog.frequency.kernels", 1.0) is None,
                                reason="the batch path runs the compiled kernels")


@pytest.fixture(scope="module")
def tree55():
    return lineanalog.examples.load("stergiopulos1992-55")


F55 = np.arange(0, 9) * 1.25  # eight harmonics and 0 Hz: the 55-artery tree at a few thousand cells


def _sites(net):
    far = net.vessels[30]
    return ["root", (net.vessels[10].name, 0.37 * net.vessels[10].length), far.distal, (far.name, far.length)]


def _reference(network, f, sites, counts, shape=None):
    """The ordinary solve of one network with the shared counts: (Z_in, pressure, flow) as BatchResult rows."""
    circuit = build_circuit(network, float(np.max(f)), counts=counts, shape=shape, warn_cutoff=False)
    probes = solve(network, f, outputs=sites, circuit=circuit)
    pressure = np.stack([probes.node_pressure(s) if isinstance(s, str) else probes.pressure(*s) for s in sites], 1)
    flow = np.stack([np.full(f.size, np.nan + 0j) if isinstance(s, str) else probes.flow(*s) for s in sites], 1)
    return probes.input_impedance(), pressure, flow


def _same(a, b):
    return np.array_equal(a, b, equal_nan=True)


@pytest.mark.parametrize("f", [F55, F55[1:] + 0.3], ids=["with 0 Hz", "without"])
def test_networks_of_the_55_artery_tree_equal_their_own_solves_bit_for_bit(tree55, f):
    """Stiffness, lengths and a Windkessel changed from network to network (a general field change, not a
    factor the factor route takes), solved together: each network's numbers are its own solve's.  Without 0 Hz in
    a block, the batch kernel substitutes back along the paths to the sites only (kernels.batch._back_paths),
    with it through the whole tree as the solver does: both are tested."""
    names = [v.name for v in tree55.vessels]
    nets = [tree55,
            tree55.with_vessels(names[:20], stiffness=lambda e: 1.7 * e).with_vessel(names[5], length=0.9 *
                                                                                     tree55.vessels[5].length),
            tree55.with_vessels(names[20:], stiffness=lambda e: 0.6 * e)]
    node = next(iter(tree55.terminations))
    nets[2] = dataclasses.replace(nets[2], terminations={**nets[2].terminations, node: dataclasses.replace(
        nets[2].terminations[node], r2=2.0 * nets[2].terminations[node].r2)})
    out = solve_networks(nets, f, sites=_sites(tree55))
    assert out.route == "networks" and not out.failed
    assert out.input_impedance.shape == (3, f.size) and out.pressure.shape == (3, f.size, 4)
    for k, net in enumerate(nets):
        zin, pressure, flow = _reference(net, f, out.sites, out.counts)
        assert _same(out.input_impedance[k], zin) and _same(out.pressure[k], pressure) and _same(out.flow[k], flow)
    # the shared counts are each vessel's largest over the networks (the softest network needs the most cells)
    own = np.array([lineanalog.circuit.cells.cell_counts(net, f.max()) for net in nets])
    assert np.array_equal(out.counts, own.max(axis=0)) and np.any(own[0] < out.counts)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_random_small_trees_equal_their_own_solves_bit_for_bit(data):
    """Random trees (every loss model, wall, cell shape, termination and source kind of tests/networks.py), three
    variants each with random stiffness and lengths, and 0 Hz among the frequencies (the kernels decline some
    ω = 0 cases, which then go the ordinary way)."""
    body = data.draw(random_tree())
    if body is None:
        return
    base = random_network(body)
    variants = [base]
    for _ in range(2):
        net = base
        for vessel in base.vessels:
            k = data.draw(st.floats(0.3, 3.0))
            stretch = data.draw(st.floats(0.5, 2.0))
            net = net.with_vessel(vessel.name, stiffness=lambda e, k=k: k * e, length=stretch * vessel.length)
        variants.append(net)
    f = np.array([0.0, 0.7, 3.0, 11.0]) if data.draw(st.booleans()) else np.array([0.7, 3.0, 11.0])
    sites = [base.source.node, (base.vessels[-1].name, 0.5 * base.vessels[-1].length)]
    try:
        out = solve_networks(variants, f, sites=sites, shared_cells=[3] * len(base.vessels))
    except lineanalog.errors.LineanalogError:
        return  # a tree the solver refuses (e.g. an open end at 0 Hz): the same for both paths, tested elsewhere
    for k, net in enumerate(variants):
        try:
            zin, pressure, flow = _reference(net, f, out.sites, out.counts)
        except lineanalog.errors.LineanalogError:
            assert k in out.failed  # what the ordinary solve refuses, the batch path records as failed
            continue
        assert k not in out.failed
        assert _same(out.input_impedance[k], zin) and _same(out.pressure[k], pressure) and _same(out.flow[k], flow)


def _stiffness_study_assignments(net, stiffness, r2):
    targets_e = resolve(Parameter("e", path=("vessel.*.stiffness",), low=0.5, high=2.0), net)
    # a factor on R2 (a termination field's default is a value: 0.5-2 Pa s/m3 would short the terminals)
    targets_r = resolve(Parameter("r", path=("termination.*.r2",), low=0.5, high=2.0, apply="factor"), net)
    return [("e", np.asarray(stiffness), targets_e), ("r", np.asarray(r2), targets_r)]


@pytest.mark.parametrize(("f", "shape"), [(F55, "T"), (F55[1:] + 0.3, "T"), (F55[1:] + 0.3, "pi")],
                         ids=["with 0 Hz", "without", "pi cells"])
def test_power_of_two_stiffness_factors_give_the_per_variant_answer_bit_for_bit(tree55, f, shape):
    """A factor 2^m on E scales every number of the compliance's closed form by 2^m exactly (no rounding), in the
    per-variant build's ∫ ds/(2^m E) as in the batch path's C_k / 2^m; the terminal resistances are formed by the
    same arithmetic in both.  So the factor route's answer is the per-variant solve's, bit for bit.  With π cells a
junction node sums the end halves of several vessels (the batch path's general route through the shunt map; the
halves' weights are ratios of compliances, unchanged by an exact scaling)."""
    stiffness, r2 = [0.5, 2.0, 4.0], [1.3, 0.8, 1.0]
    assignments = _stiffness_study_assignments(tree55, stiffness, r2)
    out = solve_variants(tree55, assignments, f, sites=_sites(tree55), shape=shape)
    assert out.route == "factors" and not out.failed
    for k in range(3):
        net, _ = apply_parameters(tree55, None, [(name, values[k], targets) for name, values, targets in assignments])
        zin, pressure, flow = _reference(net, f, out.sites, out.counts, shape)
        assert _same(out.input_impedance[k], zin) and _same(out.pressure[k], pressure) and _same(out.flow[k], flow)


def test_any_stiffness_factors_give_the_per_variant_z_in_within_the_rounding_bound(tree55):
    """The routes differ only in the cell compliances: the per-variant build's closed form
    fl(fl(fl(k⁻¹ u^p) w) g) with k⁻¹ = pow(K f, −1) and the batch path's fl(C_k / f) of the base's: three
    roundings of the closed form in each, one of the division, one of K f and the products and pow of the two
    k chains (two and one each): 14 roundings, so |ΔC_k| ≤ 16 ε C_k (checked below on the cells themselves).

    To first order the input impedance of the circuit driven by a flow Q_s moves by ΔZ_in = −Σ_k (P_k/Q_s)² ΔY_k
    (reciprocity: ∂P_0/∂Y_k = −P_0k P_k), and ΔY_k = jω ΔC_k; both solves also carry the elimination's own rounding,
    a componentwise backward error of at most η = tree_limit (the compiled path's) on every element, which moves
    Z_in by at most η Σ (|P_k|²|Y_k| + |Q_b|²|z_b|)/|Q_s|² each.  The bound is the sum, doubled for the terms of
    second order."""
    from lineanalog.frequency.residual import tree_limit

    rng = np.random.default_rng(7)
    stiffness, r2 = rng.uniform(0.5, 2.0, 3), rng.uniform(0.7, 1.4, 3)
    assignments = _stiffness_study_assignments(tree55, stiffness, r2)
    out = solve_variants(tree55, assignments, F55, shape="T")
    assert not out.failed
    for k in range(3):
        net, _ = apply_parameters(tree55, None, [(name, values[k], targets) for name, values, targets in assignments])
        circuit = build_circuit(net, F55.max(), counts=out.counts, warn_cutoff=False)
        base_circuit = build_circuit(tree55, F55.max(), counts=out.counts, warn_cutoff=False)
        batch_c = variant_cell_compliance(base_circuit, np.full((1, len(tree55.vessels)), stiffness[k]))[0]
        assert np.max(np.abs(batch_c / circuit.cell_compliance - 1)) <= 16 * EPS
        full = solve(net, F55, circuit=circuit)
        excitation = assemble(circuit, F55)
        q_s = full.source_flow()
        p2 = np.abs(full.pressure_nodes) ** 2
        q2 = np.abs(full.branch_flow) ** 2
        omega = 2 * np.pi * F55
        node_c = np.abs(circuit.shunt_map @ circuit.cell_compliance)
        compliance_term = 16 * EPS * omega * (p2 @ node_c)
        elements = (p2 * np.abs(excitation.shunt)).sum(axis=1) + (q2 * np.abs(excitation.series)).sum(axis=1)
        bound = 2 * (compliance_term + 2 * tree_limit(circuit, compiled=True) * elements) / np.abs(q_s) ** 2
        difference = np.abs(out.input_impedance[k] - full.input_impedance())
        assert np.all(difference <= bound)
        # and it is a rounding bound, far below the discretisation tolerance (1e-3) it must not hide
        assert np.all(bound < 1e-8 * np.abs(full.input_impedance()))


def test_gamma_at_a_junction_over_an_area_sweep_is_eq_6_through_the_batch_path():
    """The bundled bifurcation's daughters' area ×k (k = 1/4 … 4; E kept, so Y_d = A0/(ρc) grows by √k), its
    incident vessel driven at its far end and the daughters matched (as ``reflection@`` measures), exact cells:
    uniform lossless lines carry no discretisation error, so the parent's input impedance is exactly
    Z_in = Z0 (1 + Γ e^{−2jωτ}) / (1 − Γ e^{−2jωτ}), τ = l/c, and Γ = e^{2jωτ} (Z_in − Z0)/(Z_in + Z0) is eq. 6 to
    rounding.  Bound: as in test_known_answers, about 10 ε per exact cell on the path (cosh/sinh two-ports and the
    elimination step) and as much again for the inversion: |ΔΓ| ≤ 2 |dΓ/dZ_in| |Z_in| 10 (n + 1) ε with
    dΓ/dZ_in = 2 Z0 / (Z_in + Z0)²."""
    from lineanalog.analysis.reflection import matched_daughters_network, reflection_site
    from lineanalog.physics.theory import junction_reflection

    base = lineanalog.examples.load("bifurcation")
    levels = (0.25, 0.5, 1.0, 2.0, 4.0)
    targets = resolve(Parameter("k", ("vessel.left.area", "vessel.right.area"), values=levels), base)
    nets = []
    for k in levels:
        net, _ = apply_parameters(base, None, [("k", k, targets)])
        nets.append(matched_daughters_network(net, reflection_site(net, "bifurcation")))
    f = np.array([0.5, 3.0, 12.0])
    out = solve_networks(nets, f, shape="exact")
    assert out.route == "networks" and not out.failed
    rho = 1.05e3
    y_parent = math.pi * 0.006**2 / (rho * 7.0)
    y_daughter = math.pi * 0.004**2 / (rho * 8.0)
    expected = junction_reflection(y_parent, np.sqrt(np.asarray(levels))[:, None] * [y_daughter, y_daughter])
    parent = nets[0].vessel(reflection_site(base, "bifurcation").incident)
    z0 = 1.0 / y_parent
    tau = parent.length / 7.0
    zin = out.input_impedance
    measured = np.exp(2j * 2 * np.pi * f * tau) * (zin - z0) / (zin + z0)
    n = build_circuit(nets[-1], f.max(), shape="exact", counts=out.counts).n_cells
    bound = 2 * np.abs(2 * z0 / (zin + z0) ** 2) * np.abs(zin) * 10 * (n + 1) * EPS
    assert np.all(np.abs(measured - expected[:, None]) <= bound + 4 * EPS)  # + eq. 6's own few operations
    assert expected[0] > 0.4 and expected[-1] < -0.2  # the sweep crosses from closed-type to open-type


def _study(n, outputs=("zin",), **analysis):
    return Study(network="stergiopulos1992-55",
                 parameters=[Parameter("aorta", ("vessel.*[Aa]ort*.stiffness",), low=0.5, high=2.0),
                             Parameter("legs", ("vessel.*Femoral*.wave_speed",), low=0.8, high=1.25),
                             Parameter("r2", ("termination.*.r2",), low=0.7, high=1.4)],
                 outputs=list(outputs), sampling=Sampling("lhs", samples=n, seed=3),
                 analysis=Analysis(frequencies=tuple(F55), **analysis))


def test_a_stiffness_and_terminal_study_runs_the_batch_path_chunk_independently():
    """run_study takes the batch route for zin with factor parameters, says so in the results, and gives the same
    bits whatever the chunk size (each variant's numbers depend on its values and the plan's shared counts only);
    the answer is the per-variant solve's with those counts to the rounding bound above, and within twice the
    tolerance rule's tolerance of the per-variant path's own counts (each is within the tolerance of the exact
    line)."""
    import json

    study = _study(9)
    results = [run_study(study, chunk_size=size) for size in (1, 4, 9)]
    route = json.loads(results[0].attrs["study"])["solver"]
    assert route["path"] == "batch" and route["total_cells"] == sum(route["cells"])
    for ds in results[1:]:
        assert _same(ds["zin"].values, results[0]["zin"].values)
    assert results[0]["status"].values.tolist() == [1] * 9
    base = lineanalog.examples.load("stergiopulos1992-55")
    tolerance = base.discretisation.tolerance
    for k in (0, 5):
        values = {name: float(results[0][name].values[k]) for name in ("aorta", "legs", "r2")}
        assignments = [(p.name, values[p.name], resolve(p, base)) for p in study.parameters]
        net, _ = apply_parameters(base, None, assignments)
        own = solve(net, F55, outputs="input").input_impedance()
        assert np.all(np.abs(results[0]["zin"].values[k] / own - 1) <= 2 * tolerance)


def test_a_study_with_other_outputs_goes_variant_by_variant_and_says_why():
    import json

    ds = run_study(_study(2, outputs=("zin", "tpr")))
    route = json.loads(ds.attrs["study"])["solver"]
    assert route["path"] == "per-variant" and "zin" in route["reason"]


def test_variants_the_network_cannot_take_fail_with_the_per_variant_message(tree55):
    assignments = _stiffness_study_assignments(tree55, [1.0, -1.0], [1.0, 1.0])
    out = solve_variants(tree55, assignments, F55)
    assert list(out.failed) == [1] and np.all(np.isfinite(out.input_impedance[0]))
    assert np.all(np.isnan(out.input_impedance[1]))


def test_networks_of_different_topologies_are_refused(tree55):
    other = lineanalog.examples.load("bifurcation")
    with pytest.raises(lineanalog.errors.StudyError, match="one topology"):
        solve_networks([tree55, other], F55)


def test_a_variant_s_numbers_do_not_depend_on_the_others_in_the_call(tree55):
    """solve_variants on six variants, and on three of them alone (other chunks, as the Dask path splits them),
    with the same counts: the same bits; and solve_networks likewise on networks 1 and 2 of three."""
    rng = np.random.default_rng(3)
    stiffness, r2 = rng.uniform(0.5, 2.0, 6), rng.uniform(0.7, 1.4, 6)
    whole = solve_variants(tree55, _stiffness_study_assignments(tree55, stiffness, r2), F55, sites=_sites(tree55))
    part = solve_variants(tree55, _stiffness_study_assignments(tree55, stiffness[2:5], r2[2:5]), F55,
                          sites=_sites(tree55), counts=whole.counts)
    assert _same(part.input_impedance, whole.input_impedance[2:5]) and _same(part.pressure, whole.pressure[2:5])
    nets = [tree55.with_vessels([v.name for v in tree55.vessels], stiffness=lambda e, k=k: k * e)
            for k in stiffness[:3]]
    all_three = solve_networks(nets, F55, sites=_sites(tree55))
    two = solve_networks(nets[1:], F55, sites=_sites(tree55), shared_cells=all_three.counts)
    assert _same(two.input_impedance, all_three.input_impedance[1:]) and _same(two.flow, all_three.flow[1:])


def test_what_the_factor_route_cannot_take_is_refused_by_name(tree55):
    """An area factor changes inertance, resistance and the Womersley factor, not only the compliance: the T
    cells' factor route refuses it (the corrected cells take it: tests/study/test_batch_scalings.py), with the
    parameter named; as are a wall model's parameters and bad shared counts."""
    targets = resolve(Parameter("a", path=("vessel.*.area",), low=0.5, high=2.0), tree55)
    with pytest.raises(lineanalog.errors.StudyError, match="parameter 'a' changes the vessels' area: with shape 'T'"):
        solve_variants(tree55, [("a", np.array([1.0, 1.1]), targets)], F55, shape="T")
    from lineanalog.study.batch import factor_route

    voigt = tree55.with_vessel(tree55.vessels[0].name, wall="voigt", wall_parameters={"relaxation_time": 1e-3})
    targets = resolve(Parameter("t", path=(f"vessel.{tree55.vessels[0].name}.relaxation_time",), low=1e-3,
                                high=2e-3), voigt)
    assert factor_route(voigt, [("t", np.array([1e-3]), targets)]) == "parameter 't' changes the vessels' " \
        "relaxation_time"
    targets = resolve(Parameter("l", path=(f"vessel.{tree55.vessels[0].name}.length",), low=0.01, high=0.1), voigt)
    assert "a voigt wall" in factor_route(voigt, [("l", np.array([0.05]), targets)])
    with pytest.raises(lineanalog.errors.StudyError, match="shape 'exact' has no factor route"):
        solve_variants(tree55, _stiffness_study_assignments(tree55, [1.0], [1.0]), F55, shape="exact")
    with pytest.raises(lineanalog.errors.StudyError, match="shared_cells"):
        solve_networks([tree55], F55, shared_cells=[3, 3])
    with pytest.raises(lineanalog.errors.StudyError, match="frequencies"):
        solve_networks([tree55], [])


def test_a_site_beyond_a_shorter_vessel_fails_that_network_by_name(tree55):
    vessel = tree55.vessels[3]
    shorter = tree55.with_vessel(vessel.name, length=0.5 * vessel.length)
    out = solve_networks([tree55, shorter], F55, sites=[(vessel.name, 0.9 * vessel.length)])
    assert list(out.failed) == [1] and "network 1" in out.failed[1] and vessel.name in out.failed[1]
    assert np.all(np.isfinite(out.pressure[0]))


def test_the_paths_only_back_substitution_passes_over_the_subtrees_without_sites():
    """subtree_skips on a small tree (positions in depth-first order: 0 → 1 → 2, 0 → 3 → 4, 3 → 5): with a site
    at 4 only, the subtrees of 1 (positions 1, 2) and 5 are passed over, the path 0, 3, 4 is kept."""
    from lineanalog.frequency.kernels.batch import subtree_skips

    ppos = np.array([-1, 0, 1, 0, 3, 3])
    skips = subtree_skips(ppos, np.array([4]), np.zeros(0, dtype=np.int64))
    assert skips.tolist() == [0, 3, 3, 3, 4, 6]


def test_the_corrected_cells_are_within_the_tolerance_of_a_fine_discretisation(tree55):
    """The default route (taper-corrected exact cells, counted by corrected_cell_counts so that each vessel's
    two-port is within tolerance / LAW_SAFETY) against the tree's exact cells at four times the taper law's
    counts (second order: each vessel within (1/16) of tolerance / LAW_SAFETY, so the reference's own error is
    1/16 of the budget), at 0–10 Hz and at 52 Hz (the 50th harmonic of the bundled inflow): Z_in, and pressure and
    flow at node and vessel sites (the reference's sites at its cell boundaries or between nodes 16 times
    closer), within the tolerance 1e-3 (LAW_SAFETY's margin for the sensitivity of Z_in and the pressures to
    each vessel's error); the T cells of the tolerance rule at the same frequencies are over 20 times as many."""
    from lineanalog.io.cell_counts import taper_cell_counts

    f = np.concatenate([F55, [52.36]])
    rng = np.random.default_rng(11)
    stiffness, r2 = rng.uniform(0.5, 2.0, 2), rng.uniform(0.7, 1.4, 2)
    assignments = _stiffness_study_assignments(tree55, stiffness, r2)
    sites = _sites(tree55)
    out = solve_variants(tree55, assignments, f, sites=sites)
    assert out.notes["cells"] == "corrected" and not out.failed
    tolerance = tree55.discretisation.tolerance
    for k in range(2):
        net, _ = apply_parameters(tree55, None, [(name, values[k], targets) for name, values, targets in assignments])
        fine = 4 * np.asarray(taper_cell_counts(net, tolerance, f.max()))
        zin, pressure, flow = _reference(net, f, out.sites, fine, "exact")
        assert np.max(np.abs(out.input_impedance[k] / zin - 1)) <= tolerance
        assert np.max(np.abs(out.pressure[k] / pressure - 1)) <= tolerance
        vessel_sites = [j for j, s in enumerate(out.sites) if not isinstance(s, str)]
        q = flow[:, vessel_sites]
        assert np.max(np.abs(out.flow[k][:, vessel_sites] - q) / np.abs(q).max(axis=0)) <= tolerance
    assert 20 * out.counts.sum() < build_circuit(net, f.max(), warn_cutoff=False).n_cells


def test_the_threads_and_the_chunks_do_not_change_the_bits(tree55):
    """Every (variant, block of frequencies) task forms its variant's corrected cells and solves them by the same
    function whichever thread takes it: one thread and two give the same bits."""
    from lineanalog.frequency.kernels import batch as batch_kernel
    from lineanalog.study.batch import _factor_base, _site_list

    out = solve_variants(tree55, _stiffness_study_assignments(tree55, [0.7, 1.3, 1.9], [1.0, 1.2, 0.8]), F55,
                         sites=_sites(tree55))
    base = _factor_base(tree55, F55, out.counts, None, _site_list(tree55, _sites(tree55)), True)
    results = []
    for threads in (1, 2):
        v = 40  # enough tasks for two groups (the kernel uses one below 50,000 position-frequencies)
        out_p = np.empty((v, F55.size, base.sites.nodes.size), dtype=complex)
        out_q = np.empty((v, F55.size, base.sites.branches.size), dtype=complex)
        out_zin = np.empty((v, F55.size), dtype=complex)
        factors = np.linspace(0.5, 2.0, v)[:, None] * np.ones((1, len(tree55.vessels)))
        batch_kernel.variants_solve(base.plan, 2 * np.pi * F55, base.plan.R[None], base.plan.L[None],
                                    base.plan.C[None], base.xz0, base.xy0[None], base.boundary.root_mode,
                                    base.root_a, base.root_b, out_p, out_q, out_zin, p_sel=base.p_sel,
                                    q_sel=base.q_sel, q_sign=base.q_sign, threads=threads,
                                    cells=(base.lanes, factors) + base.cells[3:])
        results.append((out_p, out_q, out_zin))
    for one, two in zip(*results):
        assert _same(one, two)


def test_networks_the_batch_routes_are_not_written_for_go_variant_by_variant():
    """Lumped elements, terminations at internal nodes and a mean flow are outside what the batch kernels lay out
    (vessels between nodes, terminations at end nodes): both routes refuse them by name, and a study of such a
    network takes the per-variant path, which solves them."""
    from lineanalog.study.batch import batch_refusal, factor_route

    lumped = lineanalog.examples.load("bifurcation-lumped-load")
    assert "lumped element" in batch_refusal(lumped)
    with pytest.raises(lineanalog.errors.StudyError, match="cannot take lumped element"):
        solve_networks([lumped], [0.0, 1.0])
    assert factor_route(lumped, []).startswith("the network has lumped element")
    text = (Path(lineanalog.examples.path("bifurcation"))).read_text()
    at_junction = lineanalog.parse_netlist(text + '[[termination]]\nnode = "bifurcation"\nkind = "resistance"\n'
                                           'resistance = "1e5 dyn*s/cm^5"\n')
    assert "node 'bifurcation', which is not an end node" in batch_refusal(at_junction)
    tube = lineanalog.examples.load("fig5-tube-mean-flow")
    assert "mean flow" in batch_refusal(tube)
    assert batch_refusal(lineanalog.examples.load("bifurcation")) is None
