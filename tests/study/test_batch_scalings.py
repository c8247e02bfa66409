"""The factor route with areas, lengths and blood (lineanalog.study.batch.solve_variants, corrected cells): each
variant's cell values formed from the base's cells (lineanalog.circuit.batch.SCALINGS), all variants at once.

The one-by-one reference of a variant is the same route on the variant's own network (apply_parameters: the
profiles scaled and stretched, its integrals taken anew) with the same counts: no discretisation difference, so
the two agree to rounding — bit for bit where every scaling is a power of two, within a first-order bound of the
element values' differences otherwise.  The shared counts are checked against every variant's own, and the
answers against a fine discretisation; a known answer (Γ at a junction, eq. 6) runs through a study's batch
path.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import lineanalog
from lineanalog.circuit.batch import cell_table, corrected_pi, table_cell_values
from lineanalog.compiled import compiled_module
from lineanalog.model.boundary import Resistance, Windkessel
from lineanalog.study import Analysis, Parameter, Sampling, Study, run_study
from lineanalog.study.batch import _factor_base, solve_variants
from lineanalog.study.parameters import apply_parameters, resolve

EPS = np.finfo(float).eps
pytestmark = pytest.mark.skipif(compiled_module("lineanalog.frequency.kernels", 1.0) is None,
                                reason="the batch path runs the compiled kernels")
F55 = np.arange(0, 9) * 1.25


@pytest.fixture(scope="module")
def tree55():
    return lineanalog.examples.load("stergiopulos1992-55")


@pytest.fixture(scope="module")
def bifurcation():
    return lineanalog.examples.load("bifurcation")


def _parameters(net):
    """An aortic area factor, a length factor on every vessel, blood density and viscosity factors (55-artery) or
    the daughters' area and the parent's length (bifurcation)."""
    if len(net.vessels) > 3:
        return [Parameter("a", ("vessel.*[Aa]ort*.area",), low=0.5, high=2.0),
                Parameter("l", ("vessel.*.length",), low=0.5, high=2.0, apply="factor"),
                Parameter("rho", ("blood.density",), low=0.5, high=2.0, apply="factor"),
                Parameter("mu", ("blood.viscosity",), low=0.5, high=2.0, apply="factor")]
    return [Parameter("a", ("vessel.left.area", "vessel.right.area"), low=0.25, high=4.0),
            Parameter("l", ("vessel.parent.length",), low=0.5, high=2.0, apply="factor")]


def _sites(net):
    if len(net.vessels) > 3:
        far = net.vessels[30]
        return ["root", (net.vessels[10].name, 0.37 * net.vessels[10].length), far.distal, (far.name, far.length)]
    return ["root", ("left", 0.03), ("parent", 0.1), "left-end"]


def _one_by_one(net, assignments, k, f, sites, counts):
    """Variant k on its own: its network, its sites moved with its vessels' lengths (as a [sites] label moves), the
    same route and counts."""
    variant, _ = apply_parameters(net, None, [(name, values[k], targets) for name, values, targets in assignments])
    moved = [s if isinstance(s, str) else (s[0], s[1] * variant.vessel(s[0]).length / net.vessel(s[0]).length)
             for s in sites]
    return variant, solve_variants(variant, [], f, sites=moved, counts=counts)


@pytest.mark.parametrize(("name", "scaled"), [("tree55", False), ("tree55", True), ("bifurcation", False)],
                         ids=["55-artery", "55-artery, z' scaled", "bifurcation"])
def test_power_of_two_area_length_and_blood_factors_give_the_one_by_one_answer_bit_for_bit(name, scaled, request):
    """With factors 2^m every scaled number of the batch route — λh, λ d L_k / a, λ C_k, λ m R_k / a², the area
    a A0 at the base's points, the density and viscosity — is the one-by-one route's own integral or value
    exactly (a power of two scales without rounding, in the closed forms and at the stretched points alike), so
    the same inputs enter the same arithmetic (the Womersley factor at the same α, the kernel's cells and the
    sites' partial cells): Z_in, pressure and flow equal bit for bit, on the Womersley 55-artery tree and the
    lossless bifurcation.  Where z' is the base's times d / a (an inviscid vessel, or viscosity × a d: the
    bifurcation, and the 55-artery tree with density and viscosity scaled together), the batch route scales the
    base cells' values instead, which powers of two also leave exact."""
    net = request.getfixturevalue(name)
    parameters = _parameters(net)
    levels = [[0.5, 2.0, 1.0, 4.0], [2.0, 1.0, 0.5, 0.5], [1.0, 0.5, 2.0, 1.0], [2.0, 0.5, 1.0, 0.25]]
    if scaled:  # lengths, and density and viscosity by the same factor (no area): z' × d, φ's α unchanged
        parameters, levels = parameters[1:], [levels[1], levels[2], levels[2]]
    assignments = [(p.name, np.asarray(levels[j]), resolve(p, net)) for j, p in enumerate(parameters)]
    sites = _sites(net)
    out = solve_variants(net, assignments, F55, sites=sites)
    assert out.route == "factors" and not out.failed
    for k in range(4):
        _, one = _one_by_one(net, assignments, k, F55, sites, out.counts)
        assert np.array_equal(out.input_impedance[k], one.input_impedance[0])
        assert np.array_equal(out.pressure[k], one.pressure[0], equal_nan=True)
        assert np.array_equal(out.flow[k], one.flow[0], equal_nan=True)


def _pi_values(cz, cy, ca, k):
    """(series, proximal shunt, distal shunt) (nf, cells) of corrected cells with stiffness factors k per cell."""
    return corrected_pi(cz, cy / k, ca / k)


@pytest.mark.parametrize("name", ["tree55", "bifurcation"])
def test_any_area_length_and_blood_factors_give_the_one_by_one_z_in_within_the_rounding_bound(name, request):
    """Random factors: the two routes' cells differ by the roundings of their integrals and products (the batch
    route scales the base's L_k, C_k, R_k and evaluates z' at a A0; the one-by-one route integrates the scaled
    and stretched profiles).  Their π values (series B_c, end shunts y₁, y₂) are formed from both routes' (Z, Y,
    α) below and their differences ΔB, Δy taken as they are.

    To first order, for a circuit driven by a flow Q_s, Z_in moves by ΔZ_in = Σ_c (I_c/Q_s)² ΔB_c −
    Σ_n (P_n/Q_s)² ΔY_n (reciprocity: ∂P_0/∂Y_n = −P_0n P_n, and likewise for a series impedance with the branch
    flows); each solve also carries its own rounding: the kernel's π formation from (Z, Y, α) — Horner sums of
    13 terms in u, |u| ≤ 4, whose terms sum to at most 4 times the value (sinhc: Σ|u|ⁿ/(2n+1)! ≤ sinh(2)/2 =
    1.81 against |sinhc| ≥ sin(2)/2 = 0.45; κ: 0.69 against 0.35), so 26 roundings × 4 and a few more for the
    products, at most 128 ε of each element — and the elimination's componentwise backward error η =
    tree_limit (compiled).  Each moves Z_in by at most (128 ε + η) Σ(|I_c|²|B_c| + |P_n|²|Y_n|)/|Q_s|², Y_n
    including the terminations'.  The bound is the sum of the first-order term and twice the rounding term,
    doubled for the terms of second order.  P and I come from the variant's own solve at every cell boundary
    (P_a and the flow Q_a into each cell, I_c = Q_a − y₁ P_a; at a vessel's end P_b).  The π form of a cell
    that is long against its wavelength has large series and shunts that cancel, so the bound is loose (about
    1e-10 of |Z_in| here, where the two routes measured 1.5–10 ε apart); the bit-for-bit test above is the
    sharp check of the arithmetic."""
    from lineanalog.frequency.residual import tree_limit

    net = request.getfixturevalue(name)
    parameters = _parameters(net)
    rng = np.random.default_rng(23)
    values = [rng.uniform(p.low, p.high, 3) for p in parameters]
    assignments = [(p.name, v, resolve(p, net)) for p, v in zip(parameters, values)]
    f = F55
    out = solve_variants(net, assignments, f)
    assert not out.failed
    omega = 2 * np.pi * f
    base = _factor_base(net, f, out.counts, None, [], True)
    base_circuit = base.circuit
    for k in range(3):
        variant, _ = apply_parameters(net, None, [(n, v[k], t) for n, v, t in assignments])
        own = _factor_base(variant, f, out.counts, None, [], True)
        circuit = own.circuit
        cz, cy, ca = own.cells[:3]
        bz, by, ba = np.empty_like(cz), np.empty_like(cy), np.empty_like(ca)
        factors = {p.name: v[k] for p, v in zip(parameters, values)}
        for vessel, layout in zip(net.vessels, base_circuit.layouts):
            changed = {"area": 1.0, "length": 1.0, "density": 1.0, "viscosity": 1.0}
            for p in parameters:
                for target in resolve(p, net):
                    if target.kind == "blood" or target.name == vessel.name:
                        changed[target.field] *= factors[p.name]
            cells = layout.cells
            table = cell_table([vessel], [layout.boundaries], base_circuit.cell_inertance[cells],
                               base_circuit.cell_compliance[cells], base_circuit.cell_resistance[cells])
            z, y, a = table_cell_values(table, omega, **{key: np.array([[x]]) for key, x in changed.items()})
            bz[:, cells], by[:, cells], ba[:, cells] = z[0], y[0], a[0]
        one = np.ones(circuit.n_cells)
        batch_pi = _pi_values(bz, by, ba, one)
        own_pi = _pi_values(cz, cy, ca, one)
        # every boundary of every vessel of the variant: P there and the flow into the next cell (or out at the end)
        sites = [(v.name, float(s)) for v, layout in zip(variant.vessels, circuit.layouts) for s in layout.boundaries]
        solved = solve_variants(variant, [], f, sites=sites, counts=out.counts)
        p_all, q_all = solved.pressure[0], solved.flow[0]
        q_s = solved.pressure[0][:, 0] / solved.input_impedance[0]  # the source's flow, as the pressures are scaled
        first = np.zeros(f.size)
        total = np.zeros(f.size)
        j = 0
        for i, layout in enumerate(circuit.layouts):
            cells = np.arange(layout.cells.start, layout.cells.stop)
            n = cells.size
            p = p_all[:, j:j + n + 1]
            q = q_all[:, j:j + n]
            j += n + 1
            series, y1, y2 = (x[:, cells] for x in own_pi)
            d_series, d_y1, d_y2 = (np.abs(x[:, cells] - y[:, cells]) for x, y in zip(batch_pi, own_pi))
            current = np.abs(q) + np.abs(y1) * np.abs(p[:, :-1])  # |I_c| ≤ |Q_a| + |y₁ P_a|
            pa2, pb2 = np.abs(p[:, :-1]) ** 2, np.abs(p[:, 1:]) ** 2
            first += (current**2 * d_series + pa2 * d_y1 + pb2 * d_y2).sum(axis=1)
            total += (current**2 * np.abs(series) + pa2 * np.abs(y1) + pb2 * np.abs(y2)).sum(axis=1)
            end = variant.vessels[i].distal
            termination = variant.terminations.get(end)
            if isinstance(termination, Windkessel):
                r1, r2, c = termination.r1, termination.r2, termination.compliance
                total += np.abs(p[:, -1]) ** 2 * np.abs(1 / (r1 + r2 / (1 + 1j * omega * r2 * c)))
            elif isinstance(termination, Resistance):
                total += np.abs(p[:, -1]) ** 2 / termination.resistance
        eta = 128 * EPS + tree_limit(circuit, compiled=True)
        bound = 2 * (first + 2 * eta * total) / np.abs(q_s) ** 2
        difference = np.abs(out.input_impedance[k] - solved.input_impedance[0])
        assert np.all(difference <= bound)
        # a rounding bound, far below the discretisation tolerance it must not hide
        assert np.all(bound < 1e-9 * np.abs(solved.input_impedance[0]))


def test_the_shared_counts_cover_every_variant_s_own_counts(tree55):
    """The counts for a batch are taken vessel by vessel at its most demanding variants (the largest electrical
    length λ √(d / (a k)); the smallest a d / m); every variant's own corrected_cell_counts (the least count with
    its two-port within the tolerance) is then at most the shared count, vessel by vessel, so every variant's
    discretisation error is within the tolerance."""
    from lineanalog.io.cell_counts import corrected_cell_counts

    parameters = _parameters(tree55) + [Parameter("e", ("vessel.*.stiffness",), low=0.5, high=2.0)]
    rng = np.random.default_rng(5)
    values = [rng.uniform(p.low, p.high, 6) for p in parameters]
    assignments = [(p.name, v, resolve(p, tree55)) for p, v in zip(parameters, values)]
    f_max = 10.0
    out = solve_variants(tree55, assignments, [0.0, f_max])
    tolerance = tree55.discretisation.tolerance
    for k in range(6):
        variant, _ = apply_parameters(tree55, None, [(n, v[k], t) for n, v, t in assignments])
        assert np.all(np.asarray(corrected_cell_counts(variant, tolerance, f_max)) <= out.counts)
    assert out.counts.sum() > np.sum(corrected_cell_counts(tree55, tolerance, f_max))  # the sweep needs more


def test_area_and_length_variants_are_within_the_tolerance_of_a_fine_discretisation(tree55):
    """The most demanding corners of an area and length sweep (every vessel 1.6 times as long with the aorta's
    area halved, and the other way round) on the shared counts against the tree's exact cells at four times the
    taper law's counts (second order: the reference within 1/16 of the budget): Z_in and the site pressures within
    the tolerance, as test_batch's stiffness variants are."""
    from lineanalog.circuit.cells import build_circuit
    from lineanalog.frequency.solver import solve
    from lineanalog.io.cell_counts import taper_cell_counts

    parameters = _parameters(tree55)[:2]
    assignments = [(p.name, np.asarray(v), resolve(p, tree55)) for p, v in zip(parameters, [[0.5, 2.0],
                                                                                                [1.6, 0.625]])]
    f = np.concatenate([F55, [52.36]])
    sites = list(_sites(tree55))
    out = solve_variants(tree55, assignments, f, sites=sites)
    tolerance = tree55.discretisation.tolerance
    for k in range(2):
        variant, _ = apply_parameters(tree55, None, [(n, v[k], t) for n, v, t in assignments])
        moved = [s if isinstance(s, str) else (s[0], s[1] * variant.vessel(s[0]).length / tree55.vessel(s[0]).length)
                 for s in out.sites]
        fine = 4 * np.asarray(taper_cell_counts(variant, tolerance, f.max()))
        circuit = build_circuit(variant, float(f.max()), counts=fine, shape="exact", warn_cutoff=False)
        probes = solve(variant, f, outputs=moved, circuit=circuit)
        assert np.max(np.abs(out.input_impedance[k] / probes.input_impedance() - 1)) <= tolerance
        pressure = np.stack([probes.node_pressure(s) if isinstance(s, str) else probes.pressure(*s) for s in moved],
                            1)
        assert np.max(np.abs(out.pressure[k] / pressure - 1)) <= tolerance


def test_gamma_at_a_junction_over_an_area_sweep_is_eq_6_through_a_study_s_batch_path(bifurcation, tmp_path):
    """The known answer of test_known_answers through run_study's batch path: the bifurcation's parent driven at
    its far end, its daughters uniform and each ended in a resistance equal to its characteristic impedance,
    the daughters' area ×k (E kept: Z0 = √(ρE/A0) falls by √k, so the rows file sets each daughter's resistance
    to Z0_d/√k with its k: matched for every k).  The default cells are exact on uniform vessels, so the parent's
    Z_in = Z0 (1 + Γ e^{−2jωτ}) / (1 − Γ e^{−2jωτ}) and Γ = e^{2jωτ} (Z_in − Z0)/(Z_in + Z0) is eq. 6 to rounding.
    Bound as test_batch's: about 10 ε per cell on the path and as much again for the inversion,
    |ΔΓ| ≤ 2 |dΓ/dZ_in| |Z_in| 10 (n + 1) ε, dΓ/dZ_in = 2 Z0/(Z_in + Z0)², plus eq. 6's own few operations."""
    import dataclasses

    from lineanalog.analysis.reflection import matched_daughters_network, reflection_site
    from lineanalog.physics.theory import junction_reflection

    matched = matched_daughters_network(bifurcation, reflection_site(bifurcation, "bifurcation"))
    rho = 1.05e3
    z_daughter = rho * 8.0 / (math.pi * 0.004**2)
    network = dataclasses.replace(matched, terminations={node: Resistance(z_daughter)
                                                         for node in matched.terminations})
    levels = (0.25, 0.5, 1.0, 2.0, 4.0)
    rows = "k,r\n" + "".join(f"{k!r},{z_daughter / math.sqrt(k)!r}\n" for k in levels)
    (tmp_path / "rows.csv").write_text(rows)
    f = (0.5, 3.0, 12.0)
    study = Study(network=network,
                  parameters=[Parameter("k", ("vessel.left|uniform.area", "vessel.right|uniform.area"), low=0.2,
                                        high=5.0),
                              Parameter("r", ("termination.*.resistance",), low=1.0, high=1e12)],
                  outputs=["zin"], sampling=Sampling("rows", file=str(tmp_path / "rows.csv")),
                  analysis=Analysis(frequencies=f))
    ds = run_study(study)
    assert json.loads(ds.attrs["study"])["solver"]["path"] == "batch"
    assert ds["status"].values.tolist() == [1] * len(levels)
    y_parent = math.pi * 0.006**2 / (rho * 7.0)
    expected = junction_reflection(y_parent, np.sqrt(np.asarray(levels))[:, None] / z_daughter * [1.0, 1.0])
    z0 = 1.0 / y_parent
    tau = network.vessel("parent").length / 7.0
    zin = ds["zin"].values
    f = np.asarray(f)
    measured = np.exp(2j * 2 * np.pi * f * tau) * (zin - z0) / (zin + z0)
    n = sum(json.loads(ds.attrs["study"])["solver"]["cells"])
    bound = 2 * np.abs(2 * z0 / (zin + z0) ** 2) * np.abs(zin) * 10 * (n + 1) * EPS
    assert np.all(np.abs(measured - expected[:, None]) <= bound + 4 * EPS)
    assert expected[0] > 0.4 and expected[-1] < -0.2  # the sweep crosses from closed-type to open-type


def test_values_of_length_and_density_are_their_ratios_to_the_base(bifurcation):
    """A length or a density given as a value (SI) is the factor value / base on the batch route: the values 2 l
    and ρ/2 give the factors' answer (2 and 1/2, exact ratios) bit for bit; and a variant the network cannot take
    (a length of 0) fails with the per-variant path's message left to it."""
    parent = bifurcation.vessel("parent")
    by_value = [("l", np.array([2 * parent.length, 0.0]),
                 resolve(Parameter("l", ("vessel.parent.length",), low=0.01, high=1.0), bifurcation)),
                ("rho", np.array([bifurcation.density / 2, bifurcation.density]),
                 resolve(Parameter("rho", ("blood.density",), low=100.0, high=2000.0), bifurcation))]
    by_factor = [("l", np.array([2.0, 1.0]),
                  resolve(Parameter("l", ("vessel.parent.length",), low=0.5, high=2.0, apply="factor"), bifurcation)),
                 ("rho", np.array([0.5, 1.0]),
                  resolve(Parameter("rho", ("blood.density",), low=0.5, high=2.0, apply="factor"), bifurcation))]
    values = solve_variants(bifurcation, by_value, F55, sites=_sites(bifurcation))
    factors = solve_variants(bifurcation, by_factor, F55, sites=_sites(bifurcation), counts=values.counts)
    assert list(values.failed) == [1]
    assert np.array_equal(values.input_impedance[0], factors.input_impedance[0])
    assert np.array_equal(values.pressure[0], factors.pressure[0], equal_nan=True)
