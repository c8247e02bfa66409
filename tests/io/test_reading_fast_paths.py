"""The reader's shortcuts give the answers of the long way: a bare number converted at once
(units.number_to_si) is to_si's float, bit for bit; a wall found thinner than the lumen from the profiles' bounds is
one the 2001-point check passes, and a wall the bounds cannot clear still goes through the points (refused where
it is too thick anywhere)."""

import math

import numpy as np
import pytest

from lineanalog.errors import NetlistError, UnitError
from lineanalog.io.netlist import parse_netlist
from lineanalog.model import units
from networks import tube_netlist


@pytest.mark.parametrize("system", list(units.SYSTEMS))
def test_bare_numbers_convert_as_to_si(system):
    values = [0, 1, -3, 7, 2.5, -1e-300, 5e-324, 1e300, 10**30, 2**1023 - 1, float("inf"), float("nan"), True,
              "2", "2 cm", None]
    for dimension in units.DIMENSIONS:
        for value in values:
            fast = units.number_to_si(value, dimension, system)
            try:
                slow = units.to_si(value, dimension, system)
            except UnitError:
                slow = None  # the long way refuses it: the short one must hand it over (None)
            if fast is not None:
                assert slow is not None and fast == slow and math.copysign(1, fast) == math.copysign(1, slow)
            assert not (fast is None and type(value) in (int, float) and slow is not None
                        and abs(value) < 1e300 and value == value and abs(value) != math.inf), (dimension, value)


WALL = tube_netlist(frequencies="[1]", vessel="length = 0.1\nradius = {radius}\nyoung_modulus = 4e5\n"
                    'thickness = {thickness}\nwall_law = "moens-korteweg"')


def _ends(spec):
    """A thickness given as above: its values at the two ends."""
    if spec.startswith("{"):
        parts = dict(part.split(" = ") for part in spec.strip("{} ").split(", "))
        return parts["proximal"], parts["distal"]
    return spec, spec


def _linear(proximal, distal):
    return f'{{ kind = "linear", proximal = {proximal}, distal = {distal} }}'


@pytest.mark.parametrize("radius, thickness, accepted", [
    ("0.01", "0.001", True),                                        # the bounds clear it: no samples
    (_linear(0.01, 0.002), _linear(0.003, 0.0005), True),           # h < r everywhere, but max h > min r: sampled
    (_linear(0.01, 0.002), _linear(0.003, 0.0025), False),          # thicker than the lumen at the narrow end
    ("0.01", "0.01", False),                                        # h = r is refused too
])
def test_walls_thinner_than_the_lumen(radius, thickness, accepted):
    text = WALL.format(radius=radius, thickness=thickness)
    if accepted:
        vessel = parse_netlist(text).vessels[0]  # read without a refusal
        s = np.linspace(0.0, vessel.length, 2001)
        h = np.interp(s, [0.0, vessel.length], [float(x) for x in _ends(thickness)])
        assert np.all(h < np.sqrt(vessel.area(s) / np.pi))  # and it is indeed thinner everywhere
    else:
        with pytest.raises(NetlistError, match="not less than the radius"):
            parse_netlist(text)
