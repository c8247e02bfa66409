"""Outflow (venous) pressures: the netlist keys, and the steady state they add (lineanalog.frequency.outflow).

The references are resistor networks solved by hand: at 0 Hz a vessel with Poiseuille losses is its resistance
8 μ L / (π r⁴) = 8 π μ L / A² (the cells of a uniform vessel sum to it exactly), and its capacitances are open.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import lineanalog
from conftest import solve_agreement_bound
from lineanalog.errors import NetlistError
from lineanalog.frequency.outflow import outflow_pressures, outflow_state
from lineanalog.io.waveforms import bundled_inflow
from lineanalog.time.periodic import periodic_steady_state
from networks import netlist, source_table, termination_table, vessel_table

MMHG = 133.322387415
POISEUILLE = '[losses]\nviscous = "poiseuille"\n'
EPS = np.finfo(float).eps


def vessel_resistance(length_cm: float, area_cm2: float = 1.0, viscosity=4e-3) -> float:
    """8 π μ L / A² in Pa·s/m³ for a uniform vessel (SI inside)."""
    return 8 * math.pi * viscosity * length_cm * 1e-2 / (area_cm2 * 1e-4) ** 2


def y_network(end_b: str, end_c: str, source=None, extra=""):
    """Parent a (in → j, 10 cm) and daughters b (j → x, 20 cm) and c (j → y, 5 cm), 1 cm² each, Poiseuille."""
    body = (vessel_table("a", "in", "j") + vessel_table("b", "j", "x", 20) + vessel_table("c", "j", "y", 5)
            + end_b + end_c + (source or source_table("in")))
    return netlist(body, frequencies="[0, 2, 4]", extra=POISEUILLE + extra)


def test_netlist_default_and_override_reach_the_terminations():
    net = y_network(termination_table("x", "resistance", resistance=2000),
                    termination_table("y", "windkessel", r1=100, r2=1900, compliance=1e-5,
                                      outflow_pressure="5 mmHg"))
    assert outflow_pressures(net) == {"y": pytest.approx(5 * MMHG, rel=4 * EPS, abs=0)}  # one unit conversion
    text = ('[netlist]\nunits = "CGS"\noutflow_pressure = "10 mmHg"\n[blood]\ndensity = 1.05\nviscosity = 0.04\n'
            + '[analysis]\nfrequencies = [0]\n'
            + vessel_table("a", "in", "j") + vessel_table("b", "j", "x") + vessel_table("c", "j", "y")
            + termination_table("x", "resistance", resistance=2000)
            + termination_table("y", "resistance", resistance=2000, outflow_pressure="2 mmHg")
            + source_table("in"))
    net = lineanalog.parse_netlist(text)
    assert outflow_pressures(net) == {"x": pytest.approx(10 * MMHG, rel=4 * EPS, abs=0),
                                      "y": pytest.approx(2 * MMHG, rel=4 * EPS, abs=0)}
    assert "p_out" in net.terminations["x"].describe()


@pytest.mark.parametrize("kind", ["open", "closed", "matched"])
def test_an_outflow_pressure_on_a_load_that_cannot_drain_is_refused(kind):
    with pytest.raises(NetlistError) as caught:
        netlist(vessel_table("a", "in", "x") + termination_table("x", kind, outflow_pressure="5 mmHg")
                + source_table("in"))
    message = str(caught.value)
    assert "termination at node 'x'" in message and "outflow_pressure" in message and kind in message


def test_no_outflow_pressure_means_no_state():
    net = y_network(termination_table("x", "resistance", resistance=2000),
                    termination_table("y", "resistance", resistance=3000))
    assert outflow_pressures(net) == {} and outflow_state(net) is None


def test_one_outflow_pressure_everywhere_lifts_every_pressure_and_moves_no_flow():
    p_v = 5 * MMHG
    net = y_network(termination_table("x", "resistance", resistance=2000, outflow_pressure="5 mmHg"),
                    termination_table("y", "windkessel", r1=100, r2=1900, compliance=1e-5,
                                      outflow_pressure="5 mmHg"))
    state = outflow_state(net)
    bound = solve_agreement_bound(state)  # the MNA solve against the exact P = p_v, Q = 0
    assert np.max(np.abs(state.pressure_nodes / p_v - 1)) <= bound
    # flows relative to the scale p_v / R of the loads' flows
    assert np.max(np.abs(state.branch_flow)) <= bound * p_v / 2000e5


def test_different_outflow_pressures_drive_the_steady_flow_of_the_resistor_network():
    # loads in dyn·s/cm⁵ (1 dyn·s/cm⁵ = 1e5 Pa·s/m³); the source is at rest, so the parent carries no flow and the
    # junction sits at the conductance-weighted mean of the two outflow pressures
    r_x, r_y, p_x, p_y = 2000e5, 3000e5, 4 * MMHG, 12 * MMHG
    net = y_network(termination_table("x", "resistance", resistance=2000, outflow_pressure="4 mmHg"),
                    termination_table("y", "resistance", resistance=3000, outflow_pressure="12 mmHg"))
    g_b, g_c = 1 / (vessel_resistance(20) + r_x), 1 / (vessel_resistance(5) + r_y)
    p_j = (g_b * p_x + g_c * p_y) / (g_b + g_c)
    q_b = g_b * (p_j - p_x)  # distally along b: negative, flow comes in from y and leaves through x
    state = outflow_state(net)
    bound = solve_agreement_bound(state) + 16 * EPS  # the MNA solve, and the few operations of the reference
    assert abs(state.node_pressure("in")[0] / p_j - 1) <= bound
    assert abs(state.node_pressure("j")[0] / p_j - 1) <= bound
    assert abs(state.flow("b", 0.1)[0] / q_b - 1) <= bound
    assert abs(state.flow("c", 0.0)[0] / q_b + 1) <= bound  # what leaves by x came in by y
    assert abs(state.flow("a", 0.05)[0]) <= bound * abs(q_b)


def test_a_pressure_source_at_rest_takes_the_outflow_as_a_flow_back():
    # an ideal pressure source at rest holds the root at 0: each bed drains backwards through its path to the root
    net = y_network(termination_table("x", "resistance", resistance=2000, outflow_pressure="6 mmHg"),
                    termination_table("y", "resistance", resistance=3000, outflow_pressure="6 mmHg"),
                    source=source_table("in", kind="pressure", amplitude="1 mmHg"))
    p_v = 6 * MMHG
    r_a = vessel_resistance(10)
    g = 1 / (vessel_resistance(20) + 2000e5) + 1 / (vessel_resistance(5) + 3000e5)
    q_a = -p_v / (r_a + 1 / g)  # flow along a (distally), towards the root
    state = outflow_state(net)
    bound = solve_agreement_bound(state) + 16 * EPS
    assert state.node_pressure("in")[0] == 0
    assert abs(state.flow("a", 0.0)[0] / q_a - 1) <= bound
    assert abs(state.node_pressure("j")[0] / (-q_a * r_a) - 1) <= bound


def test_periodic_synthesis_adds_the_outflow_pressure_to_the_mean_only():
    # a tree with one venous pressure: the waveform at every site is that of p_out = 0 shifted by p_v exactly
    ends = {"resistance": 2000, "outflow_pressure": "8 mmHg"}
    with_venous = y_network(termination_table("x", "resistance", **ends),
                            termination_table("y", "resistance", **ends))
    without = y_network(termination_table("x", "resistance", resistance=2000),
                        termination_table("y", "resistance", resistance=2000))
    a = periodic_steady_state(with_venous, bundled_inflow(), harmonics=8, samples=64)
    b = periodic_steady_state(without, bundled_inflow(), harmonics=8, samples=64)
    p_v = 8 * MMHG
    shifted = a.pressure("b", 0.1) - b.pressure("b", 0.1)
    root = a.node_pressure("in") - b.node_pressure("in")
    # the same circuit and transfer functions (identical solves) plus the outflow state: the only rounding is the
    # state's MNA solve (relative bound times p_v) and the sum's (a few ε of the largest pressure)
    scale = np.max(np.abs(a.node_pressure("in")))
    bound = solve_agreement_bound(a.outflow) * p_v + 8 * EPS * scale
    assert np.max(np.abs(shifted - p_v)) <= bound and np.max(np.abs(root - p_v)) <= bound
    assert np.max(np.abs(a.flow("c", 0.02) - b.flow("c", 0.02))) <= bound / 2000e5
