"""The bundled literature trees (netlists/literature/): they load, check and solve; the solvers agree; the
benchmark's characteristic-impedance and mean-pressure identities hold; and the committed numbers are the
reference data's numbers (transcription checks against the copies in data/, see data/README.md)."""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import lineanalog
from conftest import REFERENCE_DATA, REPOSITORY
from lineanalog import examples
from lineanalog.circuit.cells import build_circuit
from lineanalog.errors import SolveError
from lineanalog.io.openbf import empirical_thickness

LITERATURE = REPOSITORY / "netlists" / "literature"
REFERENCE = REFERENCE_DATA
TREES = ["boileau2015-common-carotid", "boileau2015-upper-thoracic-aorta", "boileau2015-aortic-bifurcation", "adan56",
         "stergiopulos1992-55", "matthys2007-37"]
LOOPED = ["circle-of-willis", "pwdb-baseline"]
ALL = TREES + LOOPED
# A few frequencies span the steady limit, the first harmonics and the top of the default 0-20 Hz range; the
# invariants tested hold frequency by frequency, so more frequencies would only slow the tests.
F = np.array([0.0, 1.1, 4.0, 12.5])
EPS = np.finfo(float).eps
# Kirchhoff residuals of a correct solve are rounding-level (measured below 1e-15); 1e-12 leaves a thousandfold
# margin for the few thousand terms summed per equation, and catches any real error, which is O(1).
ROUNDING = 1e-12


def steady_resistance(termination) -> float:
    """Z(0) of a termination: R1 + R2 of a Windkessel (its compliance passes no steady flow), R of a resistance."""
    if termination.kind == "windkessel":
        return termination.r1 + termination.r2
    assert termination.kind == "resistance", termination.kind
    return termination.resistance


def csv_rows(path):
    return list(csv.DictReader(Path(path).read_text(encoding="utf-8").splitlines()))


def needs_reference():
    """The transcribed tables are in the repository (data/): their absence is a failure, not a skip."""
    assert REFERENCE.is_dir(), f"reference data not found at {REFERENCE}"


@pytest.fixture(scope="module")
def solutions():
    cache = {}

    def solve(name, solver="auto"):
        key = (name, solver)
        if key not in cache:
            cache[key] = lineanalog.solve(examples.load(name), f=F, solver=solver)
        return cache[key]

    return solve


def test_every_literature_netlist_is_listed_and_loads_by_name():
    on_disk = sorted(p.stem for p in LITERATURE.rglob("*.toml"))
    assert on_disk == sorted(ALL)
    for name in ALL:
        assert name in examples.names()
        assert examples.path(name).parent.parent == LITERATURE  # the name is not shadowed by another netlist
        assert (examples.path(name).parent / "README.md").is_file()


@pytest.mark.parametrize("name", ALL)
def test_tree_loads_checks_and_solves(name, solutions):
    network = examples.load(name)
    network.check()
    assert network.references and network.description
    solution = solutions(name)
    assert np.all(np.isfinite(solution.pressure_nodes)) and np.all(np.isfinite(solution.branch_flow))
    kcl, law = solution.residual()
    assert kcl < ROUNDING and law < ROUNDING
    assert np.max(solution.flow_imbalance()) < ROUNDING
    # Passivity: the network absorbs power, Re Z_in >= 0, and at 0 Hz its input resistance is positive.
    z = solution.input_impedance()
    assert np.all(z.real > 0)


@pytest.mark.parametrize("name", TREES)
def test_tree_and_sparse_solvers_agree(name, solutions):
    assert examples.load(name).is_tree()
    tree, sparse = solutions(name, "tree"), solutions(name, "sparse")
    assert tree.solver == "tree" and sparse.solver == "sparse"
    for a, b in ((tree.pressure_nodes, sparse.pressure_nodes), (tree.branch_flow, sparse.branch_flow)):
        assert np.max(np.abs(a - b)) / np.max(np.abs(b)) < ROUNDING


@pytest.mark.parametrize("name", TREES + LOOPED)
def test_the_circuit_is_a_tree_where_the_network_is(name):
    """solve() picks its method by the circuit's own (cached) test, not by the network graph's."""
    network = examples.load(name)
    assert build_circuit(network, 10.0, warn_cutoff=False).is_tree == network.is_tree() == (name in TREES)


def test_a_circuit_in_two_pieces_is_not_a_tree():
    """n − 1 branches but a loop in one piece and a lone node in another: not a tree (counting alone would say so)."""
    circuit = build_circuit(examples.load("bifurcation"), 10.0, warn_cutoff=False)
    bf, bt = circuit.branch_from.copy(), circuit.branch_to.copy()
    leaf = int(np.setdiff1d(np.arange(circuit.n_nodes), bf)[0])  # a node no branch leaves from: a terminal end
    (b,) = np.flatnonzero(bt == leaf)
    bf[b], bt[b] = bf[0], bt[0]  # its branch becomes a second copy of branch 0: a loop, and the end left alone
    loose = dataclasses.replace(circuit, branch_from=bf, branch_to=bt)
    assert leaf not in np.r_[bf, bt] and loose.n_branches == loose.n_nodes - 1
    assert circuit.is_tree and not loose.is_tree


@pytest.mark.parametrize("name", LOOPED)
def test_networks_with_loops_take_the_loop_solver(name, solutions):
    network = examples.load(name)
    assert not network.is_tree() and network.loops()
    with pytest.raises(SolveError, match="loops"):
        lineanalog.solve(network, f=[1.0], solver="tree")
    assert solutions(name).solver == "loops"  # a spanning tree and its chords (lineanalog.frequency.loops)


@pytest.mark.parametrize("name, r1_stated", [("boileau2015-common-carotid", 2.4875e8),
                                             ("boileau2015-upper-thoracic-aorta", 1.1752e7),
                                             ("boileau2015-aortic-bifurcation", 6.8123e7)])
def test_benchmark_r1_is_the_characteristic_impedance(name, r1_stated):
    """Boileau et al. 2015 set R1 to the terminal vessel's Z0 = rho c / A0, c = sqrt(2 E h / (3 rho R)).

    The benchmark prints R1 to five significant figures, so agreement within 1e-4 is what its rounding allows
    (the largest difference, 3e-5 for the upper thoracic aorta, is that rounding)."""
    network = examples.load(name)
    assert network.terminations
    for node, termination in network.terminations.items():
        (vessel, end), = network.vessels_at(node)
        assert end == "distal"
        assert termination.r1 == r1_stated
        radius = math.sqrt(float(vessel.area(vessel.length)) / math.pi)
        # The wall properties as written in the netlist, combined here by hand (independently of Vessel):
        spec = _vessel_spec(name, vessel.name)
        young, thickness = spec["young_modulus"], spec["thickness"]
        speed = math.sqrt(2.0 * young * thickness / (3.0 * network.density * radius))
        by_hand = network.density * speed / (math.pi * radius**2)
        assert abs(by_hand / r1_stated - 1) < 1e-4  # five printed figures: half a unit of the fifth, ≤ 5e-5
        assert abs(float(vessel.characteristic_impedance(vessel.length)) / by_hand - 1) < ROUNDING


def _vessel_spec(name, vessel_name):
    import tomllib

    document = tomllib.loads(examples.path(name).read_text())
    return next(v for v in document["vessel"] if v["name"] == vessel_name)


@pytest.mark.parametrize("name", TREES)
def test_mean_terminal_pressure_is_mean_flow_times_total_resistance(name):
    """At 0 Hz each Windkessel passes its mean flow at P = Q (R1 + R2).  With inviscid vessels nothing else
    resists steady flow, so every node sits at the same pressure, Q_in / sum 1/(R1 + R2)."""
    network = examples.load(name)
    inviscid = dataclasses.replace(
        network, vessels=[dataclasses.replace(v, viscous="none") for v in network.vessels])
    for net, lossless in ((network, False), (inviscid, True)):
        solution = lineanalog.solve(net, f=[0.0])
        flows = {}
        for node, termination in net.terminations.items():
            (vessel, end), = net.vessels_at(node)
            pressure, flow = solution.end_values(vessel.name, end)
            total = steady_resistance(termination)
            assert abs(pressure[0] - flow[0] * total) <= ROUNDING * abs(pressure[0])
            flows[node] = flow[0]
        assert abs(sum(flows.values()) - solution.source_flow()[0]) <= ROUNDING * abs(solution.source_flow()[0])
        if lossless:
            conductance = sum(1.0 / steady_resistance(t) for t in net.terminations.values())
            expected = solution.source_flow()[0].real / conductance
            p = solution.pressure_nodes[0]
            assert np.max(np.abs(p - expected)) <= ROUNDING * expected
        else:  # viscous vessels add a pressure drop: the root pressure exceeds every terminal pressure
            root = solution.node_pressure(net.source.node)[0].real
            assert all(root > solution.node_pressure(n)[0].real for n in net.terminations)


@pytest.mark.parametrize("name, stated, digits", [
    ("boileau2015-common-carotid", 6.5, 1), ("boileau2015-upper-thoracic-aorta", 103.1, 1),
    ("boileau2015-aortic-bifurcation", 7.985, 3), ("adan56", 112.9, 1), ("matthys2007-37", 52.0, 1)])
def test_inflow_files_have_the_stated_mean(name, stated, digits):
    """The inflow CSVs beside the netlists are the openBF inlet files unchanged: their period-mean (trapezoidal,
    as openBF interpolates linearly) rounds to the mean the reference data's PROVENANCE states."""
    path = examples.path(name).parent / f"{name}-inflow.csv"
    rows = [line.split(",") for line in path.read_text().splitlines() if line and not line.startswith(("#", "time"))]
    t, q = np.array(rows, dtype=float).T
    assert path.read_text().splitlines()[next(i for i, line in enumerate(path.read_text().splitlines())
                                              if not line.startswith("#"))] == "time [s],flow [m^3/s]"
    mean_ml = np.trapezoid(q, t) / (t[-1] - t[0]) * 1e6
    assert abs(mean_ml - stated) <= 0.5 * 10.0**-digits


def test_tapered_thickness_tables_follow_the_empirical_law():
    """Tapered openBF vessels without h0 carry an 11-point PCHIP table of h(s) = R(s) (a e^{bR} + c e^{dR}); it
    meets the law everywhere to 5e-5 (PCHIP's error for this smooth law, measured 2.7e-5 on ADAN56)."""
    network = examples.load("adan56")
    tapered = 0
    for vessel in network.vessels:
        spec = _vessel_spec("adan56", vessel.name)
        if not isinstance(spec["radius"], dict):
            # the netlist's h0 is the law's value at the netlist's radius, written with all its digits (two
            # exponentials, products and a sum evaluated again: 8ε; abs=0, h0 being 1e-3 m)
            assert spec["thickness"] == pytest.approx(float(empirical_thickness(spec["radius"])), rel=8 * EPS, abs=0)
            continue
        tapered += 1
        s = np.linspace(0.0, vessel.length, 501)
        radius = np.sqrt(vessel.area(s) / np.pi)
        thickness = spec["thickness"]
        values = np.interp(s, thickness["positions"], thickness["values"])  # linear, for the pointwise bound
        assert np.max(np.abs(values / empirical_thickness(radius) - 1)) < 2e-3
        # The wave speed the netlist implies (via PCHIP) against the law evaluated exactly:
        exact = np.sqrt(2 * 225e3 * empirical_thickness(radius) / (3 * network.density * radius))
        assert np.max(np.abs(vessel.wave_speed(s) / exact - 1)) < 5e-5
    assert tapered > 20


# --- transcription checks against the reference files -------------------------------------------------------
# stergiopulos1992-55: tests/io/test_stergiopulos1992.py


def test_openbf_trees_match_their_yaml():
    needs_reference()
    import yaml

    cases = [("adan56", "boileau2015-openbf/adan56.yaml"),
             ("matthys2007-37", "matthys2007-invitro37-openbf/invitro_model.yaml"),
             ("circle-of-willis", "alastruey2007-circle-of-willis-openbf/circle_of_willis.yaml")]
    for name, path in cases:
        network = examples.load(name)
        config = yaml.safe_load((REFERENCE / path).read_text())
        assert len(config["network"]) == len(network.vessels)
        for spec in config["network"]:
            vessel = network.vessel(spec["label"])
            assert (vessel.proximal, vessel.distal) == (f"n{spec['sn']}", f"n{spec['tn']}")
            assert vessel.length == float(spec["L"])
            rp = float(spec.get("Rp", spec.get("R0")))
            rd = float(spec.get("Rd", rp))
            # r → π r² → √(A/π): three roundings and a root's half, 4ε (abs=0: radii of 1e-3 m would pass within
            # approx's default abs=1e-12 at 1e-9 relative whatever rel said)
            assert math.sqrt(float(vessel.area(0.0)) / math.pi) == pytest.approx(rp, rel=4 * EPS, abs=0)
            assert math.sqrt(float(vessel.area(vessel.length)) / math.pi) == pytest.approx(rd, rel=4 * EPS, abs=0)
            if "R1" in spec and "R2" in spec:  # ADAN56: the benchmark's Windkessels verbatim
                termination = network.terminations[vessel.distal]
                assert (termination.r1, termination.r2, termination.compliance) == (
                    float(spec["R1"]), float(spec["R2"]), float(spec["Cc"]))
            elif "R1" in spec:  # total peripheral resistance R_T = openBF's R1
                termination = network.terminations[vessel.distal]
                # R_T split into R1 + R2 and summed again: three roundings, 4ε
                assert steady_resistance(termination) == pytest.approx(float(spec["R1"]), rel=4 * EPS, abs=0)


def test_pwdb_baseline_matches_its_geometry_file():
    needs_reference()
    network = examples.load("pwdb-baseline")
    rows = [{k.strip(): float(v) for k, v in r.items()} for r in
            csv_rows(REFERENCE / "charlton2019-pwdb/pwdb_geo_0001.csv")]
    assert len(rows) == len(network.vessels) == 116
    total = 0.0
    for row, vessel in zip(rows, network.vessels):
        assert (vessel.proximal, vessel.distal) == (f"n{int(row['inlet_node'])}", f"n{int(row['outlet_node'])}")
        assert vessel.length == row["length"]
        # as for openBF's trees: 4ε, abs=0
        assert math.sqrt(float(vessel.area(0.0)) / math.pi) == pytest.approx(row["inlet_radius"], rel=4 * EPS, abs=0)
        assert math.sqrt(float(vessel.area(vessel.length)) / math.pi) == pytest.approx(row["outlet_radius"],
                                                                                      rel=4 * EPS, abs=0)
        if row["peripheral_r"]:
            termination = network.terminations[vessel.distal]
            assert steady_resistance(termination) == pytest.approx(row["peripheral_r"], rel=4 * EPS, abs=0)  # as above
            assert termination.compliance == row["peripheral_c"]
            total += 1.0 / row["peripheral_r"]
    # The database's peripheral vascular resistance for subject 1 is the parallel sum of its terminals:
    # pwdb_model_configs.csv prints 5 figures: half a unit of the fifth is 5.4e-6 of 9.2167e7, and the parallel
    # sum of 116 terms rounds by 116ε more (1e-4 had been set)
    assert 1.0 / total == pytest.approx(9.2167e7, rel=0.5e-4 / 9.2167 + 2 * len(rows) * EPS, abs=0)


def test_is_tree_follows_a_graph_rewired_in_place():
    """is_tree is found once per graph (every solve asks); rewiring a vessel in place, which closes a loop with the
    same numbers of edges and nodes, must still be seen (found in review: the cache had keyed on the counts)."""
    network = lineanalog.examples.load("bifurcation")
    assert network.is_tree()
    graph = network.graph
    u, v, key, data = next((u, v, k, d) for u, v, k, d in graph.edges(keys=True, data=True)
                           if graph.out_degree(v) == 0)  # a terminal vessel, junction → end
    other_end = next(n for n in graph.nodes if graph.out_degree(n) == 0 and n != v)
    graph.remove_edge(u, v, key)
    graph.add_edge(other_end, u, **data)  # now the two daughters' ends form a loop with the junction
    assert graph.number_of_edges() == len(network.vessels)
    assert not network.is_tree()
