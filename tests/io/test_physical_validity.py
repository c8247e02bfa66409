"""Physical validity of a netlist beyond the sign of each number (issue 22): passive walls only, and profiles
positive over the whole vessel, not only at the points where they are sampled."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lineanalog.errors import NetlistError
from lineanalog.model import profiles as pr
from networks import netlist, source_table, termination_table, uniform_tube, vessel_table


def wall(**losses) -> str:
    return uniform_tube("matched", losses=losses)


@pytest.mark.parametrize("angle", ["200 deg", 4.0, "90 deg", -0.1])
def test_a_constant_phase_wall_outside_0_to_90_degrees_is_refused(angle):
    # Re y' = |ω| C' sin φ: φ = 200° or 4 rad gives Re y' < 0 (a wall that gives out energy); 90° is a pure
    # conductance, which the constant-phase form cannot hold with |E*| fixed; a negative angle is refused as such
    with pytest.raises(NetlistError) as caught:
        netlist(wall(wall="constant-phase", phase_angle=angle))
    message = str(caught.value)
    assert "vessel 'tube'" in message and "phase_angle" in message


def test_a_constant_phase_wall_inside_the_range_is_accepted():
    network = netlist(wall(wall="constant-phase", phase_angle="10 deg"))
    # degrees to radians: one product, as math.radians (abs=0: 0.17 rad is below approx's default abs's reach)
    assert network.vessels[0].wall_parameters["phase_angle"] == pytest.approx(math.radians(10), rel=1e-15, abs=0)


def test_a_standard_linear_solid_with_creep_faster_than_relaxation_is_refused():
    with pytest.raises(NetlistError, match="retardation_time .* must be at least relaxation_time") as caught:
        netlist(wall(wall="standard-linear-solid", relaxation_time="2 ms", retardation_time="1 ms"))
    assert "vessel 'tube'" in str(caught.value)


def dipping_coefficients(depth):
    """(u − 0.5012)² − depth: positive at the 401 sample points u = k/400 for depth 1e-7 (the nearest, u = 0.5,
    is 1.44e-6 − 1e-7 > 0) and negative on (0.5012 ± 3.2e-4)."""
    centre = 0.5012
    return [centre**2 - depth, -2 * centre, 1.0]


def test_a_polynomial_area_that_dips_through_zero_between_samples_is_refused():
    assert all(np.polynomial.polynomial.polyval(np.arange(401) / 400, dipping_coefficients(1e-7)) > 0)
    area = {"kind": "polynomial", "ref": 1.0, "coefficients": dipping_coefficients(1e-7)}
    with pytest.raises(NetlistError) as caught:
        netlist(vessel_table("tube", "in", "out", 20, area=area) + termination_table("out", "matched")
                + source_table("in"))
    message = str(caught.value)
    assert "vessel 'tube'" in message and "field 'area'" in message and "not positive everywhere" in message
    # the place is the first root, u = 0.5012 − √1e-7 of the 20 cm vessel
    at = float(message.split("s = ")[1].split(" m")[0])
    assert at == pytest.approx(0.2 * (0.5012 - math.sqrt(1e-7)), rel=1e-4)


def test_a_polynomial_touching_zero_is_refused_and_one_staying_above_is_not():
    touching = pr.Polynomial(1.0, (0.25, -1.0, 1.0), "s", 1.0, 1.0)  # (u − 1/2)²: a double root at 1/2
    assert touching.minimum()[0] == 0.0
    above = pr.Polynomial(2.0, (1.0, 0.5, -0.2), "x", 0.36, 0.2)  # on x/0.36 in [-0.556, 0]: smallest at x = -L
    u = -0.2 / 0.36
    # ~6 roundings each side (Horner there, this form here), condition (1 + 0.28 + 0.06) / 0.66 = 2: 2 × 6 × 2 half-ulps
    # = 12 ε = 2.7e-15 worst, above the 1e-15 this had; 1e-14 leaves 4x
    assert above.minimum() == (pytest.approx(2.0 * (1.0 + 0.5 * u - 0.2 * u * u), rel=1e-14, abs=0), 0.0)


@pytest.mark.parametrize("interpolation", ["linear", "pchip"])
def test_an_interpolated_table_of_positive_values_stays_positive(interpolation):
    # the premise of Table.minimum: linear and PCHIP (Fritsch–Carlson, monotone on each interval) stay between the
    # values at each interval's ends, so the smallest table value is the smallest of the profile
    rng = np.random.default_rng(7)
    positions = np.concatenate([[0.0], np.sort(rng.uniform(0, 0.2, 12)), [0.2]])
    values = rng.uniform(1e-6, 1.0, positions.size) ** 4  # spread over 24 decades: sharp turns
    table = pr.Table(tuple(positions), tuple(values), interpolation, 0.2)
    s = np.linspace(0.0, 0.2, 200_001)
    assert table.minimum()[0] == values.min() and table(s).min() >= values.min() * (1 - 4 * np.finfo(float).eps)


def walled_tube(thickness, radius=0.5) -> str:
    """The tube of 0.5 cm radius with its stiffness from a Young's modulus and a wall ``thickness`` (cm or a
    profile table)."""
    return (vessel_table("tube", "in", "out", radius=radius, wave_speed=None, young_modulus="400 kPa",
                         thickness=thickness, wall_law="moens-korteweg")
            + termination_table("out", "matched") + source_table("in"))


@pytest.mark.parametrize("thickness, at", [(0.5, "s = 0 m"), (0.8, "s = 0 m"),
                                           ({"kind": "linear", "proximal": 0.1, "distal": 0.6}, "s = 0.1 m")])
def test_a_wall_as_thick_as_the_radius_or_thicker_is_refused(thickness, at):
    # the thin-wall laws need h < r (lineanalog.io.ranges.thickness_problem); h = r is refused too; a linear
    # thickness from 0.1 to 0.6 cm passes r = 0.5 cm at 4/5 of the 10 cm vessel and is worst at its distal end
    with pytest.raises(NetlistError) as caught:
        netlist(walled_tube(thickness))
    message = str(caught.value)
    assert "vessel 'tube', field 'thickness': the wall thickness" in message and "not less than the radius" in message
    assert at in message


def test_a_wall_thinner_than_the_radius_is_accepted():
    # the length as written, <= 1 unit conversion: 1 ε; was approx's default rel=1e-6 (and abs=1e-12)
    assert netlist(walled_tube(0.499)).vessels[0].length == pytest.approx(0.1, rel=1e-15, abs=0)  # 1 ε: 4.5x


def table_tube(rows, **fields) -> str:
    return (vessel_table("tube", "in", "out", 20) + termination_table("out", "impedance", table=rows, **fields)
            + source_table("in"))


def test_an_impedance_table_with_a_negative_real_part_is_refused_naming_the_row():
    # Re Z < 0 at 5 Hz: a load that gives out power (linear interpolation: negative between 2 and 10 Hz too)
    with pytest.raises(NetlistError) as caught:
        netlist(table_tube([[0, 11000, 0], [5, -300, -2000], [10, 1100, -2000]]), frequencies="[1]")
    message = str(caught.value)
    # -300 dyn s/cm^5 = -3e7 Pa s/m^3
    assert message.startswith("<test>: termination at node 'out', field 'table': Re Z = -3e+07 Pa*s/m^3 < 0 at 5 Hz")
    assert "active = true" in message  # and says how to ask for it


def test_an_active_load_is_accepted_when_the_netlist_says_so_and_written_back():
    from lineanalog.model.document import network_document

    network = netlist(table_tube([[0, 11000, 0], [5, -300, -2000], [10, 1100, -2000]], active=True),
                      frequencies="[1]")
    assert network.terminations["out"].active
    assert network_document(network)["termination"][0]["active"] is True


def test_the_passivity_allowance_is_rounding_only():
    # Re Z = -1e-14 |Z| is a reactance's rounding (16 eps |Z| = 3.6e-15 |Z| is the allowance): refused at 1e-14,
    # accepted at 1e-15 and at exactly 0
    for fraction, refused in ((1e-14, True), (1e-15, False), (0.0, False)):
        rows = [[0, 11000, 0], [10, -fraction * 2000, -2000]]
        if refused:
            with pytest.raises(NetlistError, match="Re Z = .* < 0 at 10 Hz"):
                netlist(table_tube(rows), frequencies="[1]")
        else:
            assert not netlist(table_tube(rows), frequencies="[1]").terminations["out"].active


@pytest.mark.parametrize("fields, message", [({"active": "yes"}, "field 'active': expected true or false"),
                                             ({"active": 1}, "field 'active': expected true or false")])
def test_active_is_a_boolean(fields, message):
    with pytest.raises(NetlistError, match=message):
        netlist(table_tube([[0, 11000, 0], [10, 1100, -2000]], **fields), frequencies="[1]")


def test_active_belongs_to_impedance_tables_only():
    text = vessel_table("tube", "in", "out", 20) + termination_table("out", "resistance", resistance=1e3, active=True)
    with pytest.raises(NetlistError, match="'active' does not belong to kind = 'resistance'"):
        netlist(text + source_table("in"), frequencies="[1]")


def test_an_active_table_set_through_the_api_is_refused_too():
    from lineanalog.model.boundary import ImpedanceTable
    from lineanalog.model.edit import with_termination

    network = netlist(table_tube([[0, 11000, 0], [10, 1100, -2000]]), frequencies="[1]")
    with pytest.raises(NetlistError, match="Re Z = -1 Pa"):
        with_termination(network, "out", ImpedanceTable((0.0, 10.0), (1.0 + 0j, -1.0 + 0j)))
    assert with_termination(network, "out", ImpedanceTable((0.0, 10.0), (1.0 + 0j, -1.0 + 0j), active=True))
