"""[[element]] in the netlist: units as everywhere (strings with a unit, or bare numbers in the netlist's system),
exact round trips through ``to_toml``, and each kind of bad input one named error (file, element, field, what was
expected), without a traceback from the CLI."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import lineanalog
from bad_netlists import check_message, cli_refusal, distinct_messages, replace_once
from lineanalog.model import schema, units

GOOD = """
[netlist]
units = "CGS"
[blood]
density = 1.05
[analysis]
frequencies = [1, 2]
[[vessel]]
name = "upper"
proximal = "root"
distal = "mid"
length = 20
area = 2
wave_speed = 500
[[vessel]]
name = "lower"
proximal = "mid"
distal = "foot"
length = 30
area = 0.5
wave_speed = 700
[[termination]]
node = "foot"
kind = "resistance"
resistance = 3000
[[element]]
name = "R1"
kind = "R"
nodes = ["mid", "wk"]
resistance = 1000
[[element]]
name = "R2C"
kind = "parallel-RC"
nodes = ["wk", "ground"]
resistance = "2e4 dyn*s/cm^5"
compliance = "1e-5 cm^5/dyn"
[source]
node = "root"
kind = "flow"
"""


variant = functools.partial(replace_once, GOOD)


def test_units_bare_numbers_and_strings_agree():
    network = lineanalog.parse_netlist(GOOD)
    r1, r2c = network.elements
    assert r1.resistance == 1000 * 1e5 and r2c.resistance == pytest.approx(2e4 * 1e5, rel=1e-15)
    assert r2c.compliance == pytest.approx(1e-10, rel=1e-15)
    si = lineanalog.parse_netlist(variant("resistance = 1000\n", 'resistance = "1e8 Pa*s/m^3"\n'))
    assert si.elements[0].resistance == r1.resistance
    mmhg = lineanalog.parse_netlist(variant("resistance = 1000\n", 'resistance = "0.75 mmHg*s/ml"\n'))
    # the conversion is one product and one quotient: 2 roundings
    assert mmhg.elements[0].resistance == pytest.approx(0.75 * units.MMHG / 1e-6, rel=2 * np.finfo(float).eps)


def test_to_toml_round_trips_every_kind_exactly():
    text = GOOD + "".join(
        f'[[element]]\nname = "{kind}"\nkind = "{kind}"\nnodes = ["root", "ground"]\n'
        + "".join(f"{key} = {value}\n" for key, value in values.items())
        for kind, values in {"L": {"inertance": 3.3}, "C": {"compliance": 1.7e-6}, "G": {"conductance": 2.9e-5},
                             "series-RL": {"resistance": 123.4, "inertance": 0.77},
                             "parallel-RC": {"resistance": 55.5, "compliance": 3e-6}}.items())
    network = lineanalog.parse_netlist(text)
    again = lineanalog.parse_netlist(network.to_toml())
    assert again.elements == network.elements  # dataclass equality: the same floats, bit for bit
    assert again.terminations == network.terminations and again.nodes == network.nodes


def test_every_example_with_elements_round_trips():
    for title, text in schema.EXAMPLES:
        if "[[element]]" in text:
            network = lineanalog.parse_netlist(text)
            assert lineanalog.parse_netlist(network.to_toml()).elements == network.elements, title


def test_a_source_at_a_node_only_elements_reach():
    """The source may sit anywhere: here at "wk", behind R1 from the vessels; the root is then a terminal."""
    text = variant('[source]\nnode = "root"', '[[termination]]\nnode = "root"\nkind = "resistance"\n'
                   'resistance = 500\n[source]\nnode = "wk"')
    network = lineanalog.parse_netlist(text)
    solution = lineanalog.solve(network, f=[0.0, 2.0])
    # at 0 Hz everything is resistive: Z_in = R2 ∥ (R1 + (500 ∥ 3000)) (CGS → SI ×1e5), a few roundings: 8ε
    r = 1 / (1 / 2e9 + 1 / (1e8 + 1 / (1 / 5e7 + 1 / 3e8)))
    assert solution.input_impedance()[0].real == pytest.approx(r, rel=8 * np.finfo(float).eps)


def test_tables_and_summary_know_the_elements():
    network = lineanalog.parse_netlist(GOOD)
    elements = network.tables.elements
    assert list(elements.index) == ["R1", "R2C"]
    assert elements.loc["R2C", "node_b"] == "ground" and elements.loc["R1", "resistance"] == 1e8
    assert np.isnan(elements.loc["R1", "compliance"])
    assert elements.attrs["units"]["resistance"] == "Pa*s/m^3"
    assert network.summary()["elements"] == 2
    assert "wk" in list(network.tables.nodes.index)


# (name, netlist text, phrases that must all appear in the message)
CASES = [
    ("unknown node", variant('nodes = ["mid", "wk"]', 'nodes = ["mdi", "wk"]'),
     ["element 'R1'", "nodes", "unknown node 'mdi'"]),
    ("element to itself", variant('nodes = ["mid", "wk"]', 'nodes = ["mid", "mid"]'),
     ["element 'R1'", "nodes", "both terminals are node 'mid'"]),
    ("both ends ground", variant('nodes = ["wk", "ground"]', 'nodes = ["ground", "ground"]'),
     ["element 'R2C'", "nodes", "both terminals are ground"]),
    ("negative resistance", variant("resistance = 1000", "resistance = -1000"),
     ["element 'R1'", "resistance", "must be positive"]),
    ("unit of the wrong dimension", variant('compliance = "1e-5 cm^5/dyn"', 'compliance = "1e-5 dyn*s/cm^5"'),
     ["element 'R2C'", "compliance", "resistance"]),
    ("infinite value", variant("resistance = 1000", "resistance = inf"), ["element 'R1'", "resistance"]),
    ("missing parameter", variant('compliance = "1e-5 cm^5/dyn"\n', ""),
     ["element 'R2C'", "compliance", "needs 'compliance'"]),
    ("parameter of another kind", variant("resistance = 1000", "resistance = 1000\ninertance = 2"),
     ["element 'R1'", "inertance", "does not belong to kind = 'R'"]),
    ("unknown kind", variant('kind = "R"', 'kind = "diode"'), ["element 'R1'", "kind", "diode"]),
    ("one node only", variant('nodes = ["mid", "wk"]', 'nodes = ["mid"]'), ["element 'R1'", "nodes", "two node"]),
    ("duplicate name", variant('name = "R2C"', 'name = "R1"'), ["element 'R1'", "name", "duplicate"]),
    ("a vessel node named ground", GOOD.replace('"foot"', '"ground"').replace(
        'nodes = ["wk", "ground"]', 'nodes = ["wk", "root"]'), ["vessel 'lower'", "distal", "'ground' is reserved"]),
    ("elements apart from the network", GOOD + '[[element]]\nname = "island"\nkind = "R"\nnodes = ["p", "q"]\n'
     'resistance = 1\n[[element]]\nname = "island2"\nkind = "G"\nnodes = ["p", "q"]\nconductance = 1\n',
     ["not connected to the source node", "elements 'island', 'island2'"]),
    ("matched source impedance where no vessel is", variant('[source]\nnode = "root"\nkind = "flow"',
                                                            '[source]\nnode = "wk"\nkind = "pressure"\n'
                                                            'impedance = "matched"'),
     ["source at node 'wk'", "impedance", "no vessel ends at node 'wk'"]),
    ("matched termination at a junction", variant('[source]', '[[termination]]\nnode = "mid"\nkind = "matched"\n'
                                                               '[source]'), ["node 'mid'", "kind", "matched"]),
]


@pytest.mark.parametrize("name, text, phrases", CASES, ids=[c[0] for c in CASES])
def test_message(name, text, phrases):
    check_message(text, phrases)


def test_messages_are_distinct():
    assert distinct_messages(CASES) == len(CASES)


@pytest.mark.parametrize("name, text, phrases", CASES[:5], ids=[c[0] for c in CASES[:5]])
def test_cli_exit_code_and_no_traceback(tmp_path, name, text, phrases):
    stderr = cli_refusal(tmp_path, text)
    assert phrases[0] in stderr and phrases[-1] in stderr
