"""``net.tables``: the vessels, nodes and terminations as DataFrames, SI, with units, equal to what the network's
own methods give (the same computations, so equal to the last bit), and snapshots that do not write back."""

from __future__ import annotations

import math

import numpy as np
import pytest

import lineanalog
from lineanalog.model import schema, units
from lineanalog.model.tables import NODE_COLUMNS, TERMINATION_COLUMNS, VESSEL_COLUMNS

pytest.importorskip("pandas")  # imported by the tables when they are made, not a dependency of lineanalog itself


@pytest.fixture(scope="module")
def template():
    return lineanalog.parse_netlist(schema.TEMPLATE, source="template")


def test_the_vessel_table_holds_the_vessels_quantities(template):
    table = template.tables.vessels
    assert list(table.columns) == list(VESSEL_COLUMNS) and list(table.index) == template.vessel_names
    assert table.index.name == "vessel"
    for vessel in template.vessels:
        row = table.loc[vessel.name]
        ends = np.array([0.0, vessel.length])
        assert (row.proximal, row.distal, row.length) == (vessel.proximal, vessel.distal, vessel.length)
        np.testing.assert_array_equal([row.area_proximal, row.area_distal], vessel.area(ends))
        np.testing.assert_array_equal([row.wave_speed_proximal, row.wave_speed_distal], vessel.wave_speed(ends))
        np.testing.assert_array_equal([row.impedance_proximal, row.impedance_distal],
                                      vessel.characteristic_impedance(ends))
        assert row.compliance == float(vessel.compliance()[0]) and row.inertance == float(vessel.inertance()[0])
        assert row.stiffness_given_as == vessel.stiffness_given_as
    # the template's aorta: radius 1.2 -> 0.8 cm; A0 = pi r^2, r recovered as sqrt(A0 / pi): two roundings, 1e-15
    assert table.loc["aorta", "radius_proximal"] == pytest.approx(0.012, rel=1e-15)
    assert table.loc["aorta", "radius_distal"] == pytest.approx(0.008, rel=1e-15)
    # the wall vessel: E_w = 400 kPa, h = 0.8 mm as given; the others have no wall law, so NaN
    assert (table.loc["left", "young_modulus_proximal"], table.loc["left", "thickness_distal"]) == (4e5, 0.8e-3)
    assert table.loc["left", "wall_law"] == "moens-korteweg"
    assert math.isnan(table.loc["aorta", "young_modulus_proximal"]) and table.loc["aorta", "wall_law"] == ""
    # Poiseuille's ∫ 8 pi mu / A0^2 ds of the uniform right vessel: 8 pi mu l / A0^2 (quadrature of a constant, 1e-15)
    right = template.vessel("right")
    # ~6 roundings each side (8, π, μ, l, A², the quotient) in another order, half an ulp each: 6 ε = 1.3e-15, above
    # the 1e-15 this had; 4e-15 leaves 3x
    assert table.loc["right", "poiseuille_resistance"] == pytest.approx(
        8 * math.pi * template.viscosity * right.length / float(right.area(0.0)) ** 2, rel=4e-15)


def test_units_are_in_the_attributes_and_read_by_the_unit_table(template):
    for table, columns in ((template.tables.vessels, VESSEL_COLUMNS), (template.tables.nodes, NODE_COLUMNS),
                           (template.tables.terminations, TERMINATION_COLUMNS)):
        assert table.attrs["units"] == {c: units.SYSTEMS["SI"][d] for c, d in columns.items() if d}
        assert table.attrs["network"] == template.title
        for column, unit in table.attrs["units"].items():
            assert units.to_si(f"1 {unit}", columns[column]) == 1.0  # each one is its dimension's SI unit


def test_the_node_and_termination_tables(template):
    nodes = template.tables.nodes
    assert nodes["kind"].to_dict() == {"root": "root", "bifurcation": "junction", "left-end": "terminal",
                                       "right-end": "terminal"}
    assert nodes.loc["bifurcation", "degree"] == 3 and nodes.loc["bifurcation", "vessels"] == "aorta, left, right"
    assert nodes.loc["left-end", "termination"] == "windkessel" and nodes.loc["root", "termination"] == ""
    terminations = template.tables.terminations
    left = template.terminations["left-end"]
    row = terminations.loc["left-end"]
    assert (row.kind, row.vessel, row.r1, row.r2, row.compliance) == ("windkessel", "left", left.r1, left.r2,
                                                                      left.compliance)
    assert row.total_resistance == left.r1 + left.r2 and row.time_constant == (left.r1 + left.r2) * left.compliance
    left_vessel = template.vessel("left")
    assert row.vessel_impedance == float(left_vessel.characteristic_impedance(left_vessel.length))
    assert terminations.loc["right-end", "kind"] == "matched" and math.isnan(terminations.loc["right-end", "r1"])


def test_internal_nodes_and_a_snapshot_that_does_not_write_back():
    network = lineanalog.examples.load("adan56")
    nodes = network.tables.nodes
    assert set(nodes["kind"]) <= {"root", "junction", "internal", "terminal"}
    assert (nodes["kind"] == "terminal").sum() == len(network.terminations)
    vessels = network.tables.vessels
    first = network.vessel_names[0]
    vessels.loc[first, "length"] = 1.0
    assert network.vessel(first).length != 1.0 and network.tables.vessels.loc[first, "length"] != 1.0
