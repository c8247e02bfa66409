"""Windkessel authoring: ``r1 = "matched"`` is the terminal vessel's rho c / A0 at its end, and
:func:`distribute_windkessels` meets its targets (the parallel sum of the terminals' R_T and the sum of their C) to
rounding, with the steady flows dividing as the flow split says.

Tolerances: ``U = 2**-53``.  With n terminals the fractions q_i = w_i / fsum(w) carry 2 roundings each; R_T,i =
R / q_i one more; the parallel sum 1 / Σ 1/R_T,i adds n - 1 additions and two divisions: (2 + 1 + 1 + n + 1) U, so
(n + 6) U relative; Σ C_i = C Σ q_i: (n + 3) U.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import lineanalog
from lineanalog.errors import NetlistError
from lineanalog.model.boundary import Windkessel
from lineanalog.model.windkessel import distribute_windkessels, end_characteristic_impedance

U = 2.0**-53
R_TOTAL = 1.1 * 133.322387415e6  # 1.1 mmHg*s/ml in Pa*s/m^3
C_TOTAL = 1.4e-6 / 133.322387415  # 1.4 ml/mmHg in m^3/Pa


def _inviscid(network):
    return network.with_vessels(lambda v: True, viscous="none", wall="elastic")


@pytest.fixture(scope="module")
def tree():
    """The 55-artery tree (28 terminals), inviscid and elastic: at 0 Hz every node has the same pressure."""
    return _inviscid(lineanalog.examples.load("stergiopulos1992-55"))


def _end_radius(network, node):
    vessel, end = network.vessels_at(node)[0]
    return math.sqrt(float(vessel.area(vessel.length if end == "distal" else 0.0)) / math.pi)


@pytest.mark.parametrize("rule", ["resistance", "time_constant"])
@pytest.mark.parametrize("split", ["murray", "area"])
def test_the_targets_are_met_to_rounding(tree, split, rule):
    net = distribute_windkessels(tree, R_TOTAL, C_TOTAL, flow_split=split, compliance_rule=rule)
    terminals = [net.terminations[n] for n in tree.terminations]
    n = len(terminals)
    assert all(isinstance(t, Windkessel) for t in terminals)
    parallel = 1.0 / math.fsum(1.0 / (t.r1 + t.r2) for t in terminals)
    assert abs(parallel / R_TOTAL - 1) <= (n + 6) * U  # the module notes' bound
    assert abs(math.fsum(t.compliance for t in terminals) / C_TOTAL - 1) <= (n + 3) * U + n * U  # + the fsum inputs
    for node in tree.terminations:  # R1 = Z0 of the terminal vessel, R2 the rest
        assert net.terminations[node].r1 == end_characteristic_impedance(tree.vessels, node)


def test_murray_splits_the_steady_flow_as_the_cube_of_the_radius(tree):
    """At 0 Hz inviscid vessels drop no pressure, so every terminal sees the root's pressure and takes P / R_T,i:
    the flows divide as r³ exactly, but for the roundings of R_T,i ((n + 6) U = 34 U, the module notes) and of the
    solve (an elimination of positive conductances along the tree: about 4 U per level, at most 20 levels here, 80 U):
    114 U ≈ 1.3e-14, so 2e-14 (measured: 2 U)."""
    net = distribute_windkessels(tree, R_TOTAL, C_TOTAL, flow_split="murray")
    solution = lineanalog.solve(net, f=[0.0])
    flows = {}
    for node in net.terminations:
        vessel, end = net.vessels_at(node)[0]
        flows[node] = solution.end_values(vessel.name, end)[1][0].real * (1 if end == "distal" else -1)
    cubes = {node: _end_radius(net, node) ** 3 for node in net.terminations}
    total_flow, total_cube = math.fsum(flows.values()), math.fsum(cubes.values())
    for node in net.terminations:
        assert flows[node] / total_flow == pytest.approx(cubes[node] / total_cube, rel=2e-14, abs=0)  # 114 U: above
    assert total_flow == pytest.approx(solution.source_flow()[0].real, rel=2e-14, abs=0)  # abs=0: 1e-6 m³/s


def test_equal_time_constants(tree):
    """``resistance``: R_T,i C_i = R_total C_total in every bed (as the 55-artery tree's 0.186 s);
    ``time_constant``: R2,i C_i the same in every bed.  Each product is a few roundings from the common value
    (n + 6 U as the module notes, plus one multiplication)."""
    n = len(tree.terminations)
    by_resistance = distribute_windkessels(tree, R_TOTAL, C_TOTAL)
    tau = R_TOTAL * C_TOTAL
    for t in by_resistance.terminations.values():
        assert abs((t.r1 + t.r2) * t.compliance / tau - 1) <= (n + 8) * U
    by_r2 = distribute_windkessels(tree, R_TOTAL, C_TOTAL, compliance_rule="time_constant")
    taus = [t.r2 * t.compliance for t in by_r2.terminations.values()]
    assert max(taus) / min(taus) - 1 <= 2 * (n + 8) * U
    plain = distribute_windkessels(tree, R_TOTAL, C_TOTAL, match_r1=False)
    assert all(t.r1 == 0.0 for t in plain.terminations.values())
    again = distribute_windkessels(tree, R_TOTAL, C_TOTAL, match_r1=False, compliance_rule="time_constant")
    for node in tree.terminations:  # without R1 the two rules agree (to the roundings of two normalisations)
        assert again.terminations[node].compliance == pytest.approx(plain.terminations[node].compliance,
                                                                    rel=4 * n * U, abs=0)


def test_a_given_split_and_a_subset_of_terminals(tree):
    nodes = list(tree.terminations)[:3]
    net = distribute_windkessels(tree, "1 mmHg*s/ml", "1 ml/mmHg", flow_split=dict(zip(nodes, (1, 2, 5))),
                                 nodes=nodes, outflow_pressure="5 mmHg", match_r1=False)
    r = [net.terminations[n].r2 for n in nodes]
    # R_T,i = R / q_i with q = (1, 2, 5) / 8: ratios of R_T are 1 : 1/2 : 1/5 to three roundings
    assert r[0] / r[1] == pytest.approx(2.0, rel=4 * U) and r[0] / r[2] == pytest.approx(5.0, rel=4 * U)
    assert all(net.terminations[n].outflow_pressure == 5 * 133.322387415 for n in nodes)
    untouched = list(tree.terminations)[3]
    assert net.terminations[untouched] == tree.terminations[untouched]


def test_refusals(tree):
    with pytest.raises(NetlistError, match="not above the terminal vessel's characteristic impedance"):
        distribute_windkessels(tree, 1e6, C_TOTAL)  # 1e6 Pa*s/m^3 shared by 28 beds: far below any Z0
    assert distribute_windkessels(tree, 1e6, C_TOTAL, match_r1=False)  # without R1 it is a valid (low) load
    with pytest.raises(NetlistError, match="is not a terminal"):
        distribute_windkessels(tree, R_TOTAL, C_TOTAL, nodes=[tree.source.node])
    with pytest.raises(NetlistError, match="the terminals are"):
        distribute_windkessels(tree, R_TOTAL, C_TOTAL, flow_split={"x": 1.0})
    with pytest.raises(NetlistError, match="is not one of"):
        distribute_windkessels(tree, R_TOTAL, C_TOTAL, flow_split="poiseuille")
    with pytest.raises(NetlistError, match="must be positive"):
        distribute_windkessels(tree, -1.0, C_TOTAL)


def test_r1_matched_is_rho_c_over_a_at_the_end():
    """A tube whose radius tapers 1 → 0.5 cm, c = 5 m/s: Z0 at the far end is rho c / (pi r²) in closed form (two
    roundings of the formula against the profile's evaluation: 4 U)."""
    text = '''
[netlist]
units = "CGS"
[blood]
density = 1.05
[analysis]
frequencies = [1]
[[vessel]]
name = "tube"
proximal = "in"
distal = "out"
length = 20
radius = { kind = "linear", proximal = 1, distal = 0.5 }
wave_speed = "5 m/s"
[[termination]]
node = "out"
kind = "windkessel"
r1 = "matched"
r2 = 1e4
compliance = 1e-5
[source]
node = "in"
kind = "flow"
'''
    network = lineanalog.parse_netlist(text)
    r1 = network.terminations["out"].r1
    assert r1 == pytest.approx(1050.0 * 5.0 / (math.pi * 0.005**2), rel=8 * U)
    assert r1 == float(network.vessel("tube").characteristic_impedance(network.vessel("tube").length))
    # the vessel drawn the other way: the terminal is its proximal end, radius 1 cm there
    flipped = text.replace('proximal = "in"\ndistal = "out"', 'proximal = "out"\ndistal = "in"')
    network = lineanalog.parse_netlist(flipped)
    assert network.terminations["out"].r1 == pytest.approx(1050.0 * 5.0 / (math.pi * 0.01**2), rel=8 * U)
    with pytest.raises(NetlistError, match="is the end of 0 vessels"):
        lineanalog.parse_netlist(text.replace('node = "out"\nkind = "windkessel"', 'node = "far"\nkind = "windkessel"'))
    assert np.isfinite(lineanalog.solve(network).input_impedance()).all()
