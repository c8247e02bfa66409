"""The circle of Willis network (Alastruey et al. 2007; netlists/literature/alastruey2007/circle-of-willis.toml): a
graph with four loops.  Flow is conserved at every node; the steady solve equals a resistor network solved
directly with numpy; and mirror-symmetric parameters give mirror-symmetric flows."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

import lineanalog
from lineanalog import examples
from lineanalog.errors import SolveError
from lineanalog.io.netlist import parse_document

NAME = "circle-of-willis"
# Rounding-level residuals of a correct solve are ~1e-16; 1e-12 leaves a thousandfold margin (see test_trees).
ROUNDING = 1e-12
# Left/right pairs of the cerebral vessels, by their labels in the source (openBF circle_of_willis.yaml).
MIRROR = {"11-L-int-carotidI": "12-R-int-carotidI", "17-L-vertebral": "14-R-vertebral",
          "18-L-int-carotidII": "21-R-int-carotidII", "19-L-PCoA": "20-R-PCoA", "23-L-MCA": "24-R-MCA",
          "25-L-ACAA1": "26-R-ACAA1", "27-L-PCAP1": "28-R-PCA-P1", "29-L-ACA-A2": "30-R-ACA-A2",
          "32-L-PCA-P2": "33-R-PCA-P2"}
MIDLINE = ("22-Basilar", "31-ACoA")


def document():
    return tomllib.loads(examples.path(NAME).read_text())


@pytest.fixture(scope="module")
def network():
    return examples.load(NAME)


def test_it_is_the_published_graph(network):
    assert len(network.vessels) == 33 and network.graph.number_of_nodes() == 30
    assert len(network.loops()) == 4 and not network.is_tree()
    # Nodes where two vessels arrive (anastomoses), as the reference data's PROVENANCE lists them:
    merging = sorted(n for n in network.nodes if network.graph.in_degree(n) == 2)
    assert merging == ["n12", "n13", "n15", "n26"]
    with pytest.raises(SolveError, match="loops"):
        lineanalog.solve(network, f=[1.0], solver="tree")


def test_flow_is_conserved_at_every_node(network, invariants):
    solution = lineanalog.solve(network, f=[0.0, 0.5, 2.0, 7.5, 15.0])
    invariants(solution)
    # And directly from the vessel end flows: what arrives at a node leaves it (no shunt at internal nodes).
    for node in network.nodes:
        if node in network.terminations or node == network.source.node:
            continue
        net_flow = sum((solution.end_values(v.name, end)[1] * (1 if end == "proximal" else -1))
                       for v, end in network.vessels_at(node))
        scale = max(np.max(np.abs(solution.end_values(v.name, end)[1])) for v, end in network.vessels_at(node))
        assert np.max(np.abs(net_flow)) < ROUNDING * scale


def test_steady_solve_equals_a_direct_resistive_solve(network):
    """At 0 Hz the inductors short and the capacitors open: each vessel is its Poiseuille resistance
    8 mu L / (pi r^4) (the radii are uniform) and each terminal its R1 + R2.  Kirchhoff's law for that resistor
    network, G p = q, solved here with numpy from the netlist's numbers, must give the lineanalog steady solution.
    Both are backward-stable solves of G p = q (LU with partial pivoting; lineanalog's sparse MNA of the same
    network), so they agree to 2 n ε κ₁(G), n the nodes: the conductances span five decades (κ₁ ~ 1e6)."""
    doc = document()
    mu = doc["blood"]["viscosity"]
    nodes = network.nodes
    index = {n: i for i, n in enumerate(nodes)}
    g = np.zeros((len(nodes), len(nodes)))
    resistance = {}
    for v in doc["vessel"]:
        assert isinstance(v["radius"], float)  # uniform radii in this network
        r = 8.0 * mu * v["length"] / (np.pi * v["radius"] ** 4)
        resistance[v["name"]] = r
        i, j = index[v["proximal"]], index[v["distal"]]
        g[[i, j], [i, j]] += 1.0 / r
        g[i, j] -= 1.0 / r
        g[j, i] -= 1.0 / r
    for t in doc["termination"]:
        assert t["kind"] == "windkessel"
        g[index[t["node"]], index[t["node"]]] += 1.0 / (t["r1"] + t["r2"])
    q = np.zeros(len(nodes))
    q[index[doc["source"]["node"]]] = 1e-6  # the netlist's 1 ml/s
    p = np.linalg.solve(g, q)
    rounding = 2 * len(nodes) * np.finfo(float).eps * np.linalg.cond(g, 1)
    assert rounding < 1e-6, rounding  # the check stays far below a wrong resistance (1e-2 or more)
    print(f"2 n eps cond(G) = {rounding:.1e}")

    solution = lineanalog.solve(network, f=[0.0])
    lineanalog_p = np.array([solution.node_pressure(n)[0] for n in nodes])
    assert np.max(np.abs(lineanalog_p.imag)) == 0.0
    assert np.max(np.abs(lineanalog_p.real - p)) < rounding * np.max(p)
    for v in doc["vessel"]:
        direct = (p[index[v["proximal"]]] - p[index[v["distal"]]]) / resistance[v["name"]]
        flow = solution.flow(v["name"], 0.0)[0]
        # a vessel's flow is a pressure difference over its resistance: the pressures' error, over the smallest
        # resistance's share of the inflow
        assert abs(flow - direct) < rounding * np.max(p) / resistance[v["name"]] + rounding * 1e-6


def _symmetric_cerebral_network():
    """The cerebral part of the network (the circle and its inflow and outflow arteries) fed from one root that
    supplies both internal carotids and both vertebrals: a network whose parameters are mirror-symmetric."""
    doc = document()
    keep = set(MIRROR) | set(MIRROR.values()) | set(MIDLINE)
    doc["vessel"] = [v for v in doc["vessel"] if v["name"] in keep]
    for v in doc["vessel"]:
        if v["name"] in ("11-L-int-carotidI", "12-R-int-carotidI", "17-L-vertebral", "14-R-vertebral"):
            v["proximal"] = "root"
    ends = {v["distal"] for v in doc["vessel"]}
    doc["termination"] = [t for t in doc["termination"] if t["node"] in ends]
    doc["source"]["node"] = "root"
    doc.pop("sites", None)  # the measurement sites are on the aorta's branches, cut away here
    doc["source"].pop("inflow")  # the aortic inflow CSV is named relative to the tree's folder, and is not this root's
    return doc


def test_symmetric_parameters_give_symmetric_flows():
    doc = _symmetric_cerebral_network()
    specs = {v["name"]: v for v in doc["vessel"]}
    for left, right in MIRROR.items():  # the parameters are indeed mirror images
        a, b = specs[left], specs[right]
        assert all(a[k] == b[k] for k in ("length", "radius", "young_modulus", "thickness"))
    network = parse_document(doc, source="<symmetric cerebral network>")
    assert len(network.loops()) == 4  # the circle's three loops and the one the two vertebrals close at the root
    solution = lineanalog.solve(network, f=[0.0, 1.0, 4.0, 11.0])
    scale = np.max(np.abs(solution.flow_samples))
    for left, right in MIRROR.items():
        vl, vr = network.vessel(left), network.vessel(right)
        for s in (0.0, 0.5, 1.0):
            ql = solution.flow(left, s * vl.length)
            qr = solution.flow(right, s * vr.length)
            assert np.max(np.abs(ql - qr)) < ROUNDING * scale, left
    # The anterior communicating artery joins the mirror images of each other: no flow crosses it.
    assert np.max(np.abs(solution.flow("31-ACoA", 0.0015))) < ROUNDING * scale
    # The basilar artery carries what the two vertebrals bring.
    basilar = solution.flow("22-Basilar", 0.0)
    vertebrals = solution.flow("17-L-vertebral", 0.148) + solution.flow("14-R-vertebral", 0.148)
    assert np.max(np.abs(basilar - vertebrals)) < ROUNDING * scale


def test_the_full_network_is_not_symmetric(network):
    """The symmetry test can fail: in the full network the right carotid leaves the brachiocephalic trunk and the
    left one the aortic arch, so the circle is fed unequally and the ACoA carries flow."""
    solution = lineanalog.solve(network, f=[0.0, 1.0])
    acoa = np.abs(solution.flow("31-ACoA", 0.0015))
    ica = np.abs(solution.flow("18-L-int-carotidII", 0.0))
    assert np.all(acoa > 1e-3 * ica)


def test_a_3_pa_vessel_is_solved_to_rounding_not_to_noise():
    """The bundled circle of Willis with one vessel's Young's modulus 3 Pa (so slow that the tolerance rule cuts it
    into ~490,000 cells): SuperLU with its COLAMD order had returned a backward error of order one, Re Z_in < 0 at
    48 of 81 frequencies of a passive network and a branch-law residual of 0.6, with exit status 0.  The sparse
    solve now checks every solve's backward error and changes the column order where it is lost.  The loop method
    (a spanning tree of 493,683 nodes and 4 chords) is held to the same residuals."""
    bundled = lineanalog.examples.path("circle-of-willis")
    text = bundled.read_text()
    start = text.index('name = "11-L-int-carotidI"')
    at = text.index("young_modulus = 800000.0", start)
    text = text[:at] + "young_modulus = 3.0" + text[at + len("young_modulus = 800000.0"):]
    network = lineanalog.parse_netlist(text, source="circle-of-willis-3Pa.toml", folder=bundled.parent)  # its inflow
    sparse = lineanalog.solve(network, f=[5.0, 20.0], solver="sparse")
    loops = lineanalog.solve(network, f=[5.0, 20.0], circuit=sparse.circuit)  # auto: the loop method
    assert sparse.solver == "sparse" and loops.solver == "loops"
    for solution in (sparse, loops):
        assert np.all(solution.input_impedance().real > 0)  # a passive network absorbs power
        current_law, branch_law = solution.residual()
        # rounding: relative residuals of a backward-stable solve, ~√m ε with m ~ 1e6 unknowns, and far below 0.6
        assert current_law < 1e-12 and branch_law < 1e-12, solution.solver
