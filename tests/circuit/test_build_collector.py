"""Reading and building pause Python's cyclic garbage collector (its passes over every live object made building
40,000 vessels grow faster than the tree) and leave it as they found it: on, off, and after an error."""

from __future__ import annotations

import dataclasses
import gc

import pytest

import lineanalog
from lineanalog.circuit.cells import build_circuit
from lineanalog.errors import NetlistError

NAME = "bifurcation"


@pytest.mark.parametrize("enabled", [True, False])
def test_reading_and_building_leave_the_collector_as_they_found_it(enabled):
    was = gc.isenabled()
    try:
        (gc.enable if enabled else gc.disable)()
        network = lineanalog.examples.load(NAME)
        assert gc.isenabled() is enabled
        build_circuit(network, warn_cutoff=False)
        assert gc.isenabled() is enabled
    finally:
        (gc.enable if was else gc.disable)()


def test_a_failed_build_or_read_turns_the_collector_back_on():
    network = lineanalog.examples.load(NAME)
    assert gc.isenabled()
    with pytest.raises(ValueError, match="unknown cell shape"):
        build_circuit(network, shape="hexagon", warn_cutoff=False)
    assert gc.isenabled()
    with pytest.raises(NetlistError):
        lineanalog.parse_netlist("a = = 1", source="bad.toml")
    assert gc.isenabled()


def test_the_collector_is_paused_while_building():
    """The pause is there (a build that ran with the collector on would pass the tests above as well)."""
    seen = []
    network = lineanalog.examples.load(NAME)
    original = network.discretisation.for_vessel

    class Watching(type(network.discretisation)):
        def for_vessel(self, vessel):
            seen.append(gc.isenabled())
            return original(vessel)

    watched = dataclasses.replace(network, discretisation=Watching(**vars(network.discretisation)),
                                  check_on_init=False)
    build_circuit(watched, warn_cutoff=False)
    assert seen and not any(seen)
