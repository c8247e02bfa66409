"""vessel_of (the netlist reader's way to make a Vessel without the frozen dataclass's __init__) makes the object
__init__ makes: on every bundled netlist, each vessel read equals the Vessel built from its fields by __init__,
field by field and as a whole."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import lineanalog
from lineanalog.model.profiles import Constant
from lineanalog.model.vessel import Vessel, vessel_of

BUNDLED = sorted((Path(__file__).resolve().parents[2] / "netlists").rglob("*.toml"))


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_every_vessel_read_is_the_one_init_makes(path):
    for vessel in lineanalog.read_netlist(path).vessels:
        values = {field.name: getattr(vessel, field.name) for field in dataclasses.fields(Vessel)}
        made = Vessel(**values)
        assert vars(vessel) == vars(made) and list(vars(vessel)) == list(vars(made))  # the same fields, in order
        assert vessel == made and repr(vessel) == repr(made)
        assert dataclasses.replace(vessel, length=2 * vessel.length).length == 2 * vessel.length


def test_vessel_of_is_frozen_as_init_makes_it():
    values = dict(name="a", proximal="p", distal="d", length=0.1, area=Constant(1e-4, 0.1),
                  stiffness=Constant(1e8, 0.1), density=1050.0, viscosity=0.0, viscous="none", wall="elastic",
                  wall_parameters={}, discretisation={}, stiffness_given_as="stiffness", description="")
    vessel = vessel_of(values)
    with pytest.raises(dataclasses.FrozenInstanceError):
        vessel.length = 1.0


@pytest.mark.parametrize("change", ["missing", "unknown"])
def test_vessel_of_refuses_anything_but_every_field(change):
    values = dict(name="a", proximal="p", distal="d", length=0.1, area=Constant(1e-4, 0.1),
                  stiffness=Constant(1e8, 0.1), density=1050.0, viscosity=0.0, viscous="none", wall="elastic",
                  wall_parameters={}, discretisation={}, stiffness_given_as="stiffness", description="")
    if change == "missing":
        del values["description"]
    else:
        values["colour"] = "red"
    with pytest.raises(TypeError, match="every field of Vessel"):
        vessel_of(values)
