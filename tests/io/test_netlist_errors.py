"""Malformed netlists: each gets its own clear message naming the place, and the CLI exits 1 without a traceback."""

from __future__ import annotations

import functools
import subprocess
import sys

import pytest

import lineanalog
from bad_netlists import check_message, cli_refusal, distinct_messages, replace_once

GOOD = """
[netlist]
units = "CGS"
[blood]
density = 1.05
[analysis]
frequencies = [1, 2]
[[vessel]]
name = "aorta"
proximal = "root"
distal = "j"
length = 20
area = 2
wave_speed = 500
[[vessel]]
name = "leg"
proximal = "j"
distal = "foot"
length = 30
area = 0.5
wave_speed = 700
[[termination]]
node = "foot"
kind = "matched"
[source]
node = "root"
kind = "flow"
"""


variant = functools.partial(replace_once, GOOD)


# (name, netlist text, phrases that must all appear in the message)
CASES = [
    ("unknown key", variant("length = 20", "lenght = 20"), ["vessel 'aorta'", "lenght", "did you mean 'length'"]),
    ("unknown top-level table", GOOD + "\n[solver]\nx = 1\n", ["top level", "solver"]),
    ("missing unit system value", variant('units = "CGS"', 'units = "imperial"'), ["units", "imperial"]),
    ("unknown unit", variant("length = 20", 'length = "20 furlong"'), ["vessel 'aorta'", "length", "furlong"]),
    ("unit of the wrong dimension", variant("length = 20", 'length = "20 mmHg"'), ["length", "pressure"]),
    ("number without unit in a string", variant("length = 20", 'length = "cm 20"'), ["length", "cm 20"]),
    ("negative length", variant("length = 20", "length = -20"), ["vessel 'aorta'", "length", "positive"]),
    ("zero area", variant("area = 2", "area = 0"), ["vessel 'aorta'", "area", "positive"]),
    ("negative stiffness", variant("wave_speed = 500", "stiffness = -3"), ["stiffness", "positive"]),
    ("area profile going negative", variant("area = 2", 'area = { kind = "linear", proximal = 2, distal = -1 }'),
     ["area", "not positive"]),
    ("no stiffness", variant("wave_speed = 500\n", ""), ["vessel 'aorta'", "stiffness"]),
    ("two stiffness forms", variant("wave_speed = 500", "wave_speed = 500\nstiffness = 1e6"),
     ["exactly one", "stiffness"]),
    ("area and radius", variant("area = 2", "area = 2\nradius = 0.8"), ["exactly one of 'area' or 'radius'"]),
    ("young modulus without wall law", variant("wave_speed = 500", 'young_modulus = "400 kPa"\nthickness = 0.1'),
     ["wall_law"]),
    ("unknown profile kind", variant("area = 2", 'area = { kind = "cubic", value = 2 }'), ["area.kind", "cubic"]),
    ("unknown node for the source", variant('node = "root"', 'node = "heart"'),
     ["source at node 'heart'", "unknown node"]),
    ("unknown node for a termination", variant('node = "foot"', 'node = "toe"'),
     ["termination at node 'toe'", "unknown node"]),
    ("duplicate vessel name", variant('name = "leg"', 'name = "aorta"'), ["duplicate vessel name", "aorta"]),
    ("no source", GOOD.split("[source]")[0], ["no [source]"]),
    ("unterminated end", variant('node = "foot"\nkind = "matched"', 'node = "j"\nkind = "matched"'),
     ["node 'j'"]),
    ("end without termination", GOOD.replace('[[termination]]\nnode = "foot"\nkind = "matched"\n', ""),
     ["end node 'foot'", "no termination"]),
    ("disconnected part", GOOD + '[[vessel]]\nname = "island"\nproximal = "a"\ndistal = "b"\nlength = 1\narea = 1\n'
     'wave_speed = 500\n[[termination]]\nnode = "b"\nkind = "closed"\n[[termination]]\nnode = "a"\nkind = "closed"\n',
     ["not connected", "island"]),
    ("empty frequency list", variant("frequencies = [1, 2]", "frequencies = []"), ["analysis", "empty"]),
    ("negative frequency", variant("frequencies = [1, 2]", "frequencies = [-1, 2]"), ["non-negative"]),
    ("no frequencies", variant("frequencies = [1, 2]", ""), ["exactly one of 'frequencies'"]),
    ("bad termination kind", variant('kind = "matched"', 'kind = "absorbing"'), ["termination at node 'foot'",
                                                                               "absorbing"]),
    ("windkessel missing r2", variant('kind = "matched"', 'kind = "windkessel"\nr1 = 100\ncompliance = 1e-5'),
     ["windkessel", "r2"]),
    ("parameter of another kind", variant('kind = "matched"', 'kind = "matched"\nresistance = 100'),
     ["'resistance' does not belong"]),
    ("self loop", variant('distal = "j"', 'distal = "root"'), ["vessel 'aorta'", "both 'root'"]),
    ("node name with the internal nodes' '@'", variant('distal = "j"', 'distal = "j@2"'),
     ["vessel 'aorta'", "distal", "reserved"]),
    ("missing density", variant("density = 1.05", ""), ["[blood]", "density"]),
    ("invalid TOML", GOOD + "\nlength = = 3\n", ["not valid TOML"]),
    ("bad cell count", GOOD + "[discretisation]\ncells = 0\n", ["cells", "an integer from 1 to 1,000,000"]),
    ("two cell rules", GOOD + "[discretisation]\ncells = 4\ncell_length = 1\n", ["one cell rule"]),
    ("viscous losses without viscosity", GOOD + '[losses]\nviscous = "womersley"\n', ["viscosity"]),
    ("voigt wall without relaxation time", GOOD + '[losses]\nwall = "voigt"\n', ["relaxation_time"]),
    ("table not covering the vessel", variant("area = 2", 'area = { kind = "table", positions = [0, 10], '
                                                         'values = [2, 1] }'), ["not extrapolated"]),
    ("source impedance on a flow source", variant('kind = "flow"', 'kind = "flow"\nimpedance = 100'),
     ["source impedance"]),
]


@pytest.mark.parametrize("name, text, phrases", CASES, ids=[c[0] for c in CASES])
def test_message(name, text, phrases):
    check_message(text, phrases)


def test_messages_are_distinct():
    assert distinct_messages(CASES) == len(CASES) >= 20


def test_the_good_netlist_is_good():
    assert lineanalog.parse_netlist(GOOD).vessel_names == ["aorta", "leg"]


@pytest.mark.parametrize("command", ["check", "run"])
@pytest.mark.parametrize("name, text, phrases", CASES[::4], ids=[c[0] for c in CASES[::4]])
def test_cli_exit_code_and_no_traceback(tmp_path, command, name, text, phrases):
    out = tmp_path / "out"
    assert phrases[0] in cli_refusal(tmp_path, text, command, *(["-o", str(out)] if command == "run" else []))
    assert not out.exists() or not any(out.iterdir()), "no output may be written after an error"


def test_missing_file(tmp_path):
    result = subprocess.run([sys.executable, "-W", "error", "-m", "lineanalog", "check", str(tmp_path / "nope.toml")],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1 and "file not found" in result.stderr and "Traceback" not in result.stderr
