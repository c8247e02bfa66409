"""Steady Poiseuille flow against svOneDSolver's regression decks (SimVascular, tests/cases/*.in).

svOneDSolver's own tests assert the steady pressures of a straight tube and of the Xiao/Boileau aortic bifurcation
under a constant inflow; at 0 Hz lineanalog's network is exactly that resistor problem, so it must reproduce them to
the digits the decks quote.  The decks are read here in their keyword format (``NODE``, ``SEGMENT``, ``MATERIAL``,
``DATATABLE`` ... ``ENDDATATABLE``, ``SOLVEROPTIONS``) from the copy in the repository (data/svonedsolver-tests,
see its PROVENANCE.md); the same decks' numbers are also written below with the line they come from, and a test
checks the two agree.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

import lineanalog
from conftest import REFERENCE_DATA
from lineanalog import examples
from lineanalog.io.netlist import parse_document
from lineanalog.model.boundary import Resistance

DECKS = REFERENCE_DATA / "svonedsolver-tests"
# The decks quote results to 9-10 significant figures (3958.0048 has 8): 1e-7 relative is their rounding.
QUOTED = 1e-7

# Expected steady results: the "# results to be checked" block of each deck (dyn/cm^2 and cm^3/s), the numbers
# svOneDSolver's tests/test_integration.py asserts.
EXPECTED = {
    "tube_r": {"pressure": {"0": 11005.30965, "1": 10000.0}},
    "tube_rcr": {"pressure": {"0": 11005.30965, "1": 10000.0}},
    "tube_pressure": {"pressure": {"0": 11005.30965}},
    "bifurcation_R": {"pressure": {"0": 3997.46433118937, "1": 3984.67700709878, "2": 3958.0048, "3": 3958.0048},
                      "flow": {"seg1": 3.9925, "seg2": 3.9925}},
}

# The decks' parameters, for when the reference folder is absent (each line as in the deck).
EMBEDDED = {
    "tube_r": """
SEGMENT seg0 0 10.0 50 0 1 1.0 1.0 0.0 MAT1 NONE 0.0 0 0 RESISTANCE OUTLETDATA
DATATABLE INLETDATA LIST
0.0 100.0
10.0 100.0
ENDDATATABLE
DATATABLE OUTLETDATA LIST
0.0 100.0
ENDDATATABLE
SOLVEROPTIONS 0.001 1000 1000 2 INLETDATA FLOW 1.0e-8 1 1
MATERIAL MAT1 OLUFSEN 1.06 0.04 0 2.0 1.0e15 -20 1e9
""",
    "tube_rcr": """
SEGMENT seg0 0 10.0 50 0 1 1.0 1.0 0.0 MAT1 NONE 0.0 0 0 RCR OUTLETDATA
DATATABLE INLETDATA LIST
0.0 100.0
10.0 100.0
ENDDATATABLE
DATATABLE OUTLETDATA LIST
0.0 50.0
0.0 0.001
0.0 50.0
ENDDATATABLE
SOLVEROPTIONS 0.001 1000 1000 2 INLETDATA FLOW 1.0e-8 1 1
MATERIAL MAT1 OLUFSEN 1.06 0.04 0 2.0 1.0e15 -20 1e9
""",
    "tube_pressure": """
SEGMENT seg0 0 10.0 50 0 1 1.0 1.0 0.0 MAT1 NONE 0.0 0 0 PRESSURE OUTLETDATA
DATATABLE INLETDATA LIST
0.0 100.0
10.0 100.0
ENDDATATABLE
DATATABLE OUTLETDATA LIST
0.0 10000.0
ENDDATATABLE
SOLVEROPTIONS 0.001 1000 1000 2 INLETDATA FLOW 1.0e-8 1 1
MATERIAL MAT1 OLUFSEN 1.06 0.04 0 2.0 1.0e15 -20 1e9
""",
    "bifurcation_R": """
SEGMENT seg0 0 8.6 50 0 1 2.32352192659501 2.32352192659501 0.0 MAT1 NONE 0.0 0 0 NOBOUND NONE
SEGMENT seg1 1 8.5 50 1 3 1.13097335529233 1.13097335529233 0.0 MAT1 NONE 0.0 0 0 RESISTANCE R_VALS
SEGMENT seg2 2 8.5 50 1 2 1.13097335529233 1.13097335529233 0.0 MAT1 NONE 0.0 0 0 RESISTANCE R_VALS
DATATABLE R_VALS LIST
0.0 991.36
ENDDATATABLE
DATATABLE STEADY_FLOW LIST
0.0 7.985
1.0 7.985
ENDDATATABLE
MATERIAL MAT1 OLUFSEN 1.06 0.04 0 2.0 1.0e15 -20 1e9
SOLVEROPTIONS 0.001087 50 1000 2 STEADY_FLOW FLOW 1.0e-6 1 1
""",
}


def deck_text(name: str) -> str:
    return (DECKS / f"{name}.in").read_text()


def parse_deck(text: str) -> dict:
    """The keyword deck as {"segments": [...], "tables": {name: [[t, v], ...]}, "material": {...}, "options": ...}.

    Comment lines start with '#'; a DATATABLE runs to ENDDATATABLE.  Only what a steady linear solve needs is
    interpreted; JOINT lines are implied by the segments' node numbers."""
    deck = {"segments": [], "tables": {}, "materials": {}, "options": None}
    lines = iter(line.split() for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#"))
    for words in lines:
        keyword = words[0]
        if keyword == "SEGMENT":
            deck["segments"].append({"name": words[1], "length": float(words[3]), "in": words[5], "out": words[6],
                                     "area_in": float(words[7]), "area_out": float(words[8]), "material": words[10],
                                     "bc": words[15], "table": words[16]})
        elif keyword == "DATATABLE":
            assert words[2] == "LIST", words
            rows = []
            for row in lines:
                if row[0] == "ENDDATATABLE":
                    break
                rows.append([float(x) for x in row])
            deck["tables"][words[1]] = rows
        elif keyword == "MATERIAL":
            assert words[2] == "OLUFSEN", words
            rho, mu, p_ref, exponent, k1, k2, k3 = (float(x) for x in words[3:10])
            deck["materials"][words[1]] = {"density": rho, "viscosity": mu, "exponent": exponent, "k": (k1, k2, k3)}
        elif keyword == "SOLVEROPTIONS":
            deck["options"] = {"inlet_table": words[5], "inlet_kind": words[6]}
    return deck


def steady_netlist(deck: dict) -> tuple[dict, float]:
    """A CGS netlist document of the deck at 0 Hz, and the outlet pressure a PRESSURE outlet adds on top.

    The OLUFSEN law gives E h / r0 = k1 exp(k2 r0) + k3 and the wave speed c^2 = (2/3) E h / (rho r0) (it does not
    matter at 0 Hz); exponent 2 is the parabolic profile, i.e. Poiseuille friction 8 pi mu / A^2.  A PRESSURE
    outlet is an open end plus, by superposition (the steady problem is linear), the imposed pressure."""
    (material,) = deck["materials"].values()
    assert material["exponent"] == 2.0
    k1, k2, k3 = material["k"]
    vessels, terminations, offset = [], [], 0.0
    outs = {s["out"] for s in deck["segments"]}
    for s in deck["segments"]:
        assert s["area_in"] == s["area_out"]  # the tested decks are untapered
        r0 = math.sqrt(s["area_in"] / math.pi)
        speed = math.sqrt(2.0 / 3.0 * (k1 * math.exp(k2 * r0) + k3) / material["density"])
        vessels.append({"name": s["name"], "proximal": s["in"], "distal": s["out"], "length": s["length"],
                        "area": s["area_in"], "wave_speed": speed})
        table = deck["tables"].get(s["table"])
        if s["bc"] == "RESISTANCE":
            terminations.append({"node": s["out"], "kind": "resistance", "resistance": table[0][1]})
        elif s["bc"] == "RCR":  # rows: R1, C, R2
            terminations.append({"node": s["out"], "kind": "windkessel", "r1": table[0][1], "compliance": table[1][1],
                                 "r2": table[2][1]})
        elif s["bc"] == "PRESSURE":
            terminations.append({"node": s["out"], "kind": "open"})
            offset = table[0][1]
        else:
            assert s["bc"] == "NOBOUND"
    (inlet,) = [s["in"] for s in deck["segments"] if s["in"] not in outs]
    inflow = deck["tables"][deck["options"]["inlet_table"]]
    assert deck["options"]["inlet_kind"] == "FLOW" and len({v for _, v in inflow}) == 1  # a steady inflow
    document = {
        "netlist": {"units": "CGS", "title": "svOneDSolver deck"},
        "blood": {"density": material["density"], "viscosity": material["viscosity"]},
        "losses": {"viscous": "poiseuille"},
        "analysis": {"frequencies": [0.0]},
        "vessel": vessels, "termination": terminations,
        "source": {"node": inlet, "kind": "flow", "amplitude": inflow[0][1]},
    }
    return document, offset


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_steady_pressures_and_flows_match_svonedsolver(name, invariants):
    document, offset = steady_netlist(parse_deck(deck_text(name)))
    network = parse_document(document, source=f"{name}.in")
    solution = lineanalog.solve(network, f=[0.0])
    invariants(solution)
    for node, expected in EXPECTED[name]["pressure"].items():
        pressure = solution.node_pressure(node)[0]
        assert pressure.imag == 0.0
        computed = pressure.real * 10.0 + offset  # Pa -> dyn/cm^2
        assert abs(computed / expected - 1) < QUOTED, (node, computed, expected)
    for vessel, expected in EXPECTED[name].get("flow", {}).items():
        computed = solution.flow(vessel, 0.0)[0].real * 1e6  # m^3/s -> cm^3/s
        assert abs(computed / expected - 1) < QUOTED


def test_the_embedded_numbers_are_the_decks():
    for name, text in EMBEDDED.items():
        embedded, deck = parse_deck(text), parse_deck((DECKS / f"{name}.in").read_text())
        for key in ("segments", "materials", "options"):
            assert embedded[key] == deck[key]
        # Every table the embedded copy keeps (the bifurcation deck also has an unused pulsatile one):
        assert embedded["tables"] == {k: deck["tables"][k] for k in embedded["tables"]}


def test_tube_pressure_drop_is_poiseuille():
    """The deck's own reference: R = 8 pi mu L / A^2 = 10.05309649 dyn s/cm^5 for L = 10 cm, A = 1 cm^2,
    mu = 0.04 P; the steady drop is Q R exactly, for any cell count."""
    document, _ = steady_netlist(parse_deck(deck_text("tube_r")))
    for cells in (1, 7):
        document["discretisation"] = {"cells": cells}
        solution = lineanalog.solve(parse_document(document), f=[0.0])
        drop = (solution.node_pressure("0")[0] - solution.node_pressure("1")[0]).real * 10.0
        assert abs(drop / (100.0 * 8 * math.pi * 0.04 * 10.0) - 1) < 1e-13  # rounding of a few additions


def test_bundled_aortic_bifurcation_is_the_svonedsolver_case():
    """svOneDSolver's bifurcation_R is the Boileau/Xiao aortic bifurcation at its nominal radii, untapered; the
    bundled netlist with the deck's outlet resistances (991.36 dyn s/cm^5) reproduces the deck's steady numbers
    (its Womersley losses are Poiseuille's at 0 Hz)."""
    network = examples.load("boileau2015-aortic-bifurcation")
    resistance = 991.36 * 1e5  # dyn s/cm^5 -> Pa s/m^3
    network = dataclasses.replace(network, terminations={n: Resistance(resistance) for n in network.terminations})
    solution = lineanalog.solve(network, f=[0.0])
    inflow = 7.985e-6  # cm^3/s -> m^3/s; the netlist's source is 1 ml/s and the problem is linear
    scale = inflow / 1e-6
    for node, expected in (("inlet", 3997.46433118937), ("junction", 3984.67700709878), ("outlet-1", 3958.0048)):
        computed = solution.node_pressure(node)[0].real * 10.0 * scale
        assert abs(computed / expected - 1) < QUOTED
