"""[[element]]s in SPICE: exported beside the cells, imported back as the same circuit, a hand-drawn deck of passive
elements read as drawn (``lineanalog import``), and ngspice's .ac of the exported deck against lineanalog."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest

import lineanalog
from conftest import solve_agreement_bound
from lineanalog.errors import InputFileError
from lineanalog.io import ngspice, spice
from lineanalog.io.netlist import parse_document
from lineanalog.model import schema

EXAMPLES = dict(schema.EXAMPLES)
WINDKESSEL = EXAMPLES["A three-element Windkessel drawn as lumped elements: R1 to a new node, then R2 parallel to C "
                      "to ground"]
WESTERHOF = EXAMPLES["A lumped load where two vessels meet (a Westerhof-style segment), an inertance between nodes "
                     "and a termination at an internal node"]
LOSSY = WESTERHOF.replace("density = 1.05", 'density = 1.05\nviscosity = "4 cP"').replace(
    "[analysis]", '[losses]\nviscous = "poiseuille"\n[analysis]')  # cells with R: an R and an L per branch


def imported(network):
    """export → deck text → parse → network document of the deck → network."""
    deck = spice.parse_spice(spice.deck_from_network(network).to_text(), source="exported.cir")
    return parse_document(spice.network_document_of_deck(deck), source="imported.toml")


def deck_values(network):
    """The deck's passive elements as a sorted list of (kind, value), and its sources' (kind, AC)."""
    deck = spice.deck_from_network(network)
    passive = sorted((e.kind, e.value) for e in deck.elements if e.kind in "RLC")
    sources = sorted((e.kind, e.ac) for e in deck.elements if e.kind in "VI")
    return passive, sources


@pytest.mark.parametrize("text", [WINDKESSEL, WESTERHOF, LOSSY], ids=["windkessel", "westerhof", "lossy"])
def test_export_then_import_is_the_same_circuit(text):
    network = lineanalog.parse_netlist(text)
    again = imported(network)
    assert not again.vessels and again.source.node == network.source.node
    # the elements written from [[element]]s come back whole, with their names
    for element in network.elements:
        back = next(e for e in again.elements if e.name == element.name)
        if element.kind != "G":  # (a G is written as the resistor 1/G, and comes back as that R)
            assert back == element
    # the same circuit: every R, L and C of the deck again, value for value (floats travel as repr), and the source
    assert deck_values(again) == deck_values(network)
    # and so the same solution: each a backward-stable solve of its own equations, which have the same exact
    # solution at the shared nodes, so they differ by at most the sum of the two bounds m ε κ₁ (conftest)
    first, second = lineanalog.solve(network), lineanalog.solve(again)
    bound = solve_agreement_bound(first) / 2 + solve_agreement_bound(second) / 2
    assert bound < 1e-6  # far below a wrong element (one cell's L off by 1 % moves the nodes by 1e-4)
    deck = spice.deck_from_network(network)
    for label in first.circuit.node_names:
        node = label if label in network.nodes else deck.node_for_label(label)  # internal nodes: their SPICE names
        p, q = first.node_pressure(label), second.node_pressure(node)
        assert np.max(np.abs(p - q)) <= bound * np.max(np.abs(first.pressure_nodes)), label


# A published-style analogue drawn by hand: two T sections of a line (L/2, C, L/2), a leak, a Windkessel of R1 and
# R2 ∥ C at the end, driven by a current source; values in SI (ohm = Pa s/m^3, H = Pa s^2/m^3, F = m^3/Pa).
DRAWN = """Two T sections into a Windkessel, as drawn
I1 0 n1 AC 1e-6
L1a n1 m1 4e5
C1 m1 0 2e-10
L1b m1 n2 4e5
Rleak m1 0 5e10
L2a n2 m2 4e5
C2 m2 0 2e-10
L2b m2 n3 4e5
R1 n3 wk 1e8
R2 wk 0 1.2e9
Cwk wk 0 1e-9
.ac lin 6 0 25
.end
"""


def test_a_drawn_deck_is_imported_as_drawn_and_solves_as_spice_does(tmp_path):
    path = tmp_path / "drawn.cir"
    path.write_text(DRAWN)
    out = tmp_path / "drawn.toml"
    result = subprocess.run([sys.executable, "-W", "error", "-m", "lineanalog", "import", str(path), "-o", str(out)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "10 elements" in result.stdout
    network = lineanalog.read_netlist(out)
    assert [e.name for e in network.elements][:3] == ["L1a", "C1", "L1b"] and network.source.node == "n1"
    assert network.elements[1].nodes == ("m1", "ground") and network.elements[1].compliance == 2e-10
    assert not network.vessels and lineanalog.parse_netlist(network.to_toml()).elements == network.elements
    solution = lineanalog.solve(network)
    assert solution.solver == "tree"  # elements between nodes and to ground, no loop: the tree elimination
    deck = spice.read_spice(path).solve_ac()
    # lineanalog's tree elimination and the reader's sparse MNA (an independent program) are backward stable
    # solves of the same circuit: 2 m ε κ₁ (conftest.solve_agreement_bound)
    bound = max(solve_agreement_bound(solution), 16 * np.finfo(float).eps)
    scale = np.max(np.abs(solution.pressure_nodes))
    for node in ("n1", "m1", "n2", "m2", "n3", "wk"):
        assert np.max(np.abs(solution.node_pressure(node) - deck.voltage(node))) <= bound * scale, node
    # at 0 Hz the inductors are shorts and C open: Z_in = Rleak ∥ (R1 + R2), as rounded in a few operations
    r = 1 / (1 / 5e10 + 1 / (1e8 + 1.2e9))
    assert solution.input_impedance()[0].real == pytest.approx(r, rel=8 * np.finfo(float).eps)


@pytest.mark.parametrize("change, message", [
    (("I1 0 n1 AC 1e-6", "I1 n2 n1 AC 1e-6"), "source I1 joins nodes 'n2' and 'n1'"),
    (("I1 0 n1 AC 1e-6", "I1 0 n1 AC 1e-6\nI2 0 n3 AC 1e-6"), "exactly one source with an AC amplitude"),
    ((".ac lin 6 0 25\n", ""), "no analysis frequencies"),
])
def test_decks_that_are_no_network_are_refused_by_name(change, message):
    deck = spice.parse_spice(DRAWN.replace(*change), source="bad.cir")
    with pytest.raises(InputFileError, match=message):
        spice.network_document_of_deck(deck)


def test_an_element_to_itself_in_a_deck_is_a_named_netlist_error(tmp_path):
    path = tmp_path / "self.cir"
    path.write_text(DRAWN.replace("R1 n3 wk 1e8", "R1 n3 wk 1e8\nRself n2 n2 1e3"))
    result = subprocess.run([sys.executable, "-W", "error", "-m", "lineanalog", "import", str(path), "-o",
                             str(tmp_path / "x.toml")], capture_output=True, text=True, timeout=120)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "element 'Rself'" in result.stderr and "both terminals are node 'n2'" in result.stderr


needs_ngspice = pytest.mark.skipif(shutil.which("ngspice") is None, reason="ngspice is not installed")


@needs_ngspice
@pytest.mark.parametrize("text", [WINDKESSEL, WESTERHOF, LOSSY], ids=["windkessel", "westerhof", "lossy"])
def test_ngspice_ac_of_the_exported_deck_agrees_with_lineanalog(text):
    network = lineanalog.parse_netlist(text)
    solution = lineanalog.solve(network)
    deck = spice.deck_from_network(network)
    stats = ngspice.compare_ac(deck, solution, ngspice.run_ngspice(deck, tran=False))
    # as tests/io/test_ngspice.py: two backward-stable sparse LUs of one circuit, 2 m ε κ₁ plus the 16 printed
    # digits (1e-15), at least 1e-9; the bound itself below 1e-4, under any wrong element or orientation
    bound = max(1e-9, solve_agreement_bound(solution) + 1e-15)
    assert bound < 1e-4
    assert stats["nodes"] == len(deck.nodes)
    assert stats["max_relative"] <= bound, stats
