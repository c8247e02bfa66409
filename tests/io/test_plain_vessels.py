"""The reader's plain-vessel path (``netlist._plain_vessel``: bare numbers; an area or radius and a wave speed or
stiffness or a wall; nothing else) gives what the full path (``netlist._vessel``) gives: the same vessels, attribute by
attribute and type by type, on every bundled netlist and the synthetic trees, and for every edge of what it takes
(ints, huge ints, booleans, the ends of SI_RANGE, NaN, infinities, zero, negatives, units in strings, empty names,
stray keys, a derived area or stiffness outside the range, walls as thick as the radius, unknown wall laws,
losses) the same vessel or the same error.  Likewise the
plain resistances of ``netlist._terminations``.  The plain path must also be taken (else these comparisons would
compare the full path with itself)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from lineanalog.errors import LineanalogError
from lineanalog.io import netlist
from lineanalog.io.netlist import parse_netlist, read_netlist

ROOT = Path(__file__).resolve().parents[2]
BUNDLED = sorted((ROOT / "netlists").rglob("*.toml"))
sys.path.insert(0, str(ROOT / "benchmarks"))
from build_speed import synthetic_tree  # noqa: E402


def _state(value):
    """Everything of a value that reading sets: type, and the attributes of a vessel or profile, recursively
    (a cached power form included), floats by their bits (0.0 and -0.0 differ, NaN equals itself)."""
    if isinstance(value, float):
        return ("float", value.hex())
    if isinstance(value, (list, tuple)):
        return (type(value).__name__, tuple(_state(v) for v in value))
    if isinstance(value, dict):
        return ("dict", tuple((k, _state(v)) for k, v in value.items()))
    if hasattr(value, "__dict__") and not isinstance(value, type):
        return (type(value).__name__, tuple((k, _state(v)) for k, v in vars(value).items()))
    return (type(value).__name__, repr(value))


def _outcome(read):
    """The network's vessels' states, or the error's class and message."""
    try:
        network = read()
    except LineanalogError as error:
        return ("error", type(error).__name__, str(error))
    return ("vessels", tuple(_state(v) for v in network.vessels))


def _both(monkeypatch, read):
    """``read()`` with the plain path, counting the vessels it took, and without it."""
    taken = []
    original = netlist._plain_vessel

    def counting(*args):
        vessel = original(*args)
        taken.append(vessel is not None)
        return vessel

    with monkeypatch.context() as m:
        m.setattr(netlist, "_plain_vessel", counting)
        fast = _outcome(read)
    with monkeypatch.context() as m:
        m.setattr(netlist, "_plain_vessel", lambda *args: None)
        full = _outcome(read)
    return fast, full, taken


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_every_bundled_netlist_reads_the_same(monkeypatch, path):
    fast, full, _ = _both(monkeypatch, lambda: read_netlist(path))
    assert fast[0] == "vessels" and fast == full


@pytest.mark.parametrize("system", ["CGS", "SI"])
def test_the_synthetic_trees_read_the_same_every_vessel_plain(monkeypatch, system):
    text = synthetic_tree(40).replace('units = "CGS"', f'units = "{system}"')
    fast, full, taken = _both(monkeypatch, lambda: parse_netlist(text))
    assert fast[0] == "vessels" and fast == full
    assert len(taken) == 40 and all(taken)  # the plain path read them all


@pytest.mark.parametrize("name", ["basic/bifurcation", "literature/alastruey2007/circle-of-willis"])
def test_some_bundled_trees_take_the_plain_path(monkeypatch, name):
    """The bundled comparison above covers the plain path: every vessel of the bifurcation (radius, wave speed) and
    of the circle of Willis (radius, Young's modulus, thickness, wall law) is plain."""
    _, _, taken = _both(monkeypatch, lambda: read_netlist(ROOT / "netlists" / f"{name}.toml"))
    assert taken and all(taken)


ONE = """\
[netlist]
units = "{system}"
[blood]
density = 1.05
viscosity = {viscosity}
{losses}
[analysis]
frequencies = [1]
[[vessel]]
{vessel}
[[termination]]
node = "b"
kind = "matched"
[source]
node = "a"
kind = "flow"
"""

PLAIN = {"name": '"v"', "proximal": '"a"', "distal": '"b"', "length": "5", "area": "1", "wave_speed": "500"}

WALL = {"wave_speed": None, "young_modulus": "4e6", "thickness": "0.1", "wall_law": '"thin-wall-incompressible"'}

EDGES = [  # one key of PLAIN changed (None: left out), or added
    {}, {"length": "5.0"}, {"area": "3"}, {"wave_speed": None, "stiffness": "2e6"}, {"stiffness": "2e6"},
    {"wave_speed": None}, {"length": "0"}, {"length": "-5"}, {"length": "nan"}, {"length": "inf"},
    {"length": "-inf"}, {"length": "true"}, {"length": '"5 cm"'}, {"length": '"5"'}, {"length": "1e-28"},
    {"length": "1e-29"}, {"length": "1e32"}, {"length": "1e31"}, {"area": "1e-26"}, {"area": "1e-25"},
    {"length": str(2 ** 1100)}, {"length": str(2 ** 62)}, {"wave_speed": "1e29"}, {"wave_speed": "1e20"},
    {"wave_speed": "1e-28"}, {"area": "1e33"}, {"wave_speed": "1e-15"}, {"name": '""'}, {"name": '"  "'},
    {"name": "3"}, {"proximal": '"b"'}, {"distal": '" "'}, {"description": '"a vessel"'}, {"description": "3"},
    {"radius": "0.5"}, {"area": None, "radius": "0.5"}, {"area": None, "radius": "1e-16"},
    {"area": None, "radius": "1e-15"}, {"area": None, "radius": "1e16"}, {"area": None, "radius": "1e14"},
    {"area": None, "radius": "0.5", "wave_speed": None, "stiffness": "2e6"}, {"area": None, "radius": "-1"},
    {"unknown": "1"}, {"losses": '{ viscous = "poiseuille" }'},
    {"discretisation": "{ cells = 3 }"}, {"area": "{ kind = \"constant\", value = 1 }"}, {"name": None},
    {"area": None}, {"length": None}, {"area": "[1]"},
    # a wall: Young's modulus, thickness and law (CGS: dyn/cm², cm)
    {**WALL}, {**WALL, "area": None, "radius": "0.5"}, {**WALL, "thickness": "0.56"}, {**WALL, "thickness": "0.57"},
    {**WALL, "area": None, "radius": "0.5", "thickness": "0.5"}, {**WALL, "area": None, "radius": "0.5",
                                                                   "thickness": "0.49"},
    {**WALL, "wall_law": '"moens-korteweg"'}, {**WALL, "wall_law": '"no such law"'}, {**WALL, "wall_law": "3"},
    {**WALL, "wall_law": None}, {**WALL, "thickness": None}, {**WALL, "young_modulus": "0"},
    {**WALL, "young_modulus": "-4e6"}, {**WALL, "young_modulus": '"4e5 Pa"'}, {**WALL, "thickness": "-0.1"},
    {**WALL, "young_modulus": "1e35"}, {**WALL, "young_modulus": "1e-25"}, {**WALL, "thickness": "1e-29"},
    {**WALL, "wave_speed": "500"}, {"thickness": "0.1"}, {"wall_law": '"moens-korteweg"'},
    {**WALL, "thickness": "{ kind = \"constant\", value = 0.1 }"},
]


def _vessel_text(change):
    keys = dict(PLAIN)
    keys.update(change)
    return "\n".join(f"{k} = {v}" for k, v in keys.items() if v is not None)


@pytest.mark.parametrize("system", ["CGS", "SI"])
@pytest.mark.parametrize("change", EDGES, ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()) or "plain")
def test_every_edge_gives_the_same_vessel_or_error(monkeypatch, system, change):
    text = ONE.format(system=system, viscosity="0.04", losses="", vessel=_vessel_text(change))
    fast, full, taken = _both(monkeypatch, lambda: parse_netlist(text))
    assert fast == full
    if not change and system == "CGS":
        assert taken == [True]


@pytest.mark.parametrize("viscosity, losses", [("0.04", '[losses]\nviscous = "poiseuille"'),
                                               ("0", '[losses]\nviscous = "poiseuille"'),
                                               ("0", '[losses]\nwall = "voigt"\nrelaxation_time = 0.01'),
                                               ("0", "")])
def test_the_network_losses_give_the_same_vessel_or_error(monkeypatch, viscosity, losses):
    text = ONE.format(system="CGS", viscosity=viscosity, losses=losses, vessel=_vessel_text({}))
    fast, full, _ = _both(monkeypatch, lambda: parse_netlist(text))
    assert fast == full


def _terminations_both(monkeypatch, text):
    """The terminations of ``text`` (or its error) with the plain resistance path and without it."""
    def outcome():
        try:
            return ("terminations", repr(parse_netlist(text).terminations))
        except LineanalogError as error:
            return ("error", type(error).__name__, str(error))

    fast = outcome()
    with monkeypatch.context() as m:
        m.setattr(netlist, "_PLAIN_RESISTANCE", frozenset(["(no table has this key)"]))
        full = outcome()
    return fast, full


TERMINATION = '[[termination]]\nnode = "{node}"\nkind = "{kind}"\n{extra}\n'
TWO = ONE.replace('[[termination]]\nnode = "b"\nkind = "matched"\n', "{terminations}").replace(
    "[[vessel]]\n{vessel}", "[[vessel]]\n{vessel}\n[[vessel]]\n" + _vessel_text({"name": '"w"', "proximal": '"b"',
                                                                                   "distal": '"c"'}).replace("{", "{{"))


@pytest.mark.parametrize("resistance", ["1e5", "100000", "0", "-1", "nan", "inf", "1e-30", "1e40", '"1e5 Pa*s/m^3"',
                                        "true", "[1]", str(2 ** 1100)])
@pytest.mark.parametrize("system", ["CGS", "SI"])
def test_plain_resistances_read_as_the_full_path(monkeypatch, resistance, system):
    """At the end node and at the junction between the two vessels (a load there is allowed)."""
    terminations = (TERMINATION.format(node="c", kind="resistance", extra=f"resistance = {resistance}")
                    + TERMINATION.format(node="b", kind="resistance", extra="resistance = 2e5"))
    text = TWO.format(system=system, viscosity="0.04", losses="", vessel=_vessel_text({}), terminations=terminations)
    fast, full = _terminations_both(monkeypatch, text)
    assert fast == full


@pytest.mark.parametrize("extra", ['node = "c"\nkind = "resistance"\nresistance = 1e5',  # terminated twice
                                   'node = "a"\nkind = "resistance"\nresistance = 1e5',  # the source node
                                   'node = ""\nkind = "resistance"\nresistance = 1e5',
                                   'node = 3\nkind = "resistance"\nresistance = 1e5',
                                   'node = "x"\nkind = 3\nresistance = 1e5',
                                   'node = "x"\nkind = "resistance"\nresistance = 1e5\nr1 = 3'])
def test_refused_resistances_are_refused_alike(monkeypatch, extra):
    terminations = (TERMINATION.format(node="c", kind="resistance", extra="resistance = 1e5")
                    + "[[termination]]\n" + extra + "\n")
    text = TWO.format(system="CGS", viscosity="0.04", losses="", vessel=_vessel_text({}), terminations=terminations)
    fast, full = _terminations_both(monkeypatch, text)
    assert fast[0] == "error" and fast == full
