"""Junction and terminal reflection: eq. 6 generalised against the solved network."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog.analysis import reflection
from lineanalog.circuit import analogue
from lineanalog.circuit.cells import build_circuit
from lineanalog.cli import main
from networks import cgs_head, rejoining_paths, source_table, table, termination_table, vessel_table

RHO = 1050.0
F = np.array([2.0, 8.0, 20.0])
CELLS = np.array([4, 8, 16, 32, 64])
EPS = np.finfo(float).eps


def asymmetric_bifurcation():
    """The bundled bifurcation with its vessels lengthened unequally (so no two paths share a resonance)."""
    network = lineanalog.examples.load("bifurcation")
    vessels = [dataclasses.replace(v, length=v.length * (1 + 0.3 * i)) for i, v in enumerate(network.vessels)]
    return dataclasses.replace(network, vessels=vessels, check_on_init=False)


def test_theory_is_eq6_generalised_from_the_netlist_numbers():
    """Trifurcation: Γ = (Y_p − ΣY_k)/(Y_p + ΣY_k), Y = A0/(ρc), from the netlist's areas and wave speeds."""
    study = reflection.reflection_study(lineanalog.examples.load("trifurcation"))
    admittance = [area * 1e-4 / (RHO * c * 1e-2) for area, c in ((1.5, 500), (0.6, 550), (0.4, 600), (0.2, 650))]
    expected = (admittance[0] - sum(admittance[1:])) / (admittance[0] + sum(admittance[1:]))
    # lossless: the same at every f.  The admittances a product and a quotient each, their sums, and the quotient
    # (Y_p − ΣY)/(Y_p + ΣY), whose difference loses 1/|Γ| = 5.4 in relative terms: 4ε (1 + 1/|Γ|) (measured 1ε;
    # 1e-14 had been set)
    assert np.allclose(study.theory["junction"], expected, rtol=4 * EPS * (1 + 1 / abs(expected)), atol=0)
    assert expected > 0 and study.kind("junction") == "closed-type (positive)"  # daughters narrower in sum
    assert not study.well_matched("junction")
    assert all(study.well_matched(n) for n in ("first-end", "second-end", "third-end"))  # matched ends: Γ = 0


@pytest.mark.parametrize("lossy", [False, True], ids=["lossless", "womersley"])
@pytest.mark.parametrize("shape, order", [("T", 2), ("pi", 2), ("gamma", 1)])
def test_measured_junction_reflection_tends_to_the_theory_at_the_cell_order(shape, order, lossy):
    """With matched daughters, Γ measured by splitting P, Q just upstream of the junction converges to eq. 6
    over 5 refinements, at the order of the cell shape."""
    network = asymmetric_bifurcation()
    if lossy:
        network = analogue.with_womersley(network, 4e-3)
    errors = []
    for cells in CELLS:
        study = reflection.reflection_study(analogue.with_cells(network, int(cells), shape), F)
        errors.append(np.max(np.abs(study.matched["bifurcation"] - study.theory["bifurcation"])))
    observed = -np.polyfit(np.log(CELLS), np.log(errors), 1)[0]
    assert observed == pytest.approx(order, abs=0.1)  # observed 2.00 (T, pi) and 1.00 (gamma), with or without loss
    assert errors[-1] < (1e-4 if order == 2 else 2e-2)  # observed 5.5e-5 and 1.0e-2 at 64 cells
    if lossy:  # with Womersley losses the theory is complex and frequency dependent
        gamma = study.theory["bifurcation"]
        assert np.min(np.abs(gamma.imag)) > 1e-4 and np.ptp(np.abs(gamma)) > 1e-4


def test_terminals_are_measured_exactly():
    """At a terminal the measurement is local: Q = Y_T P at the end node, so P−/P+ is eq. 6 to rounding."""
    text = lineanalog.examples.path("bifurcation").read_text()
    for replacement in ('kind = "open"', 'kind = "closed"', 'kind = "resistance"\nresistance = 5000',
                        'kind = "matched"'):
        edited = text.replace('kind = "windkessel"\nr1 = 1671\nr2 = 15000\ncompliance = 1e-4', replacement, 1)
        network = lineanalog.parse_netlist(edited)
        study = reflection.reflection_study(network, F)
        # Γ = (Y0 − Y_T)/(Y0 + Y_T) by eq. 6 and as P−/P+ = (P − Z0 Q)/(P + Z0 Q) with Q = Y_T P: a few roundings
        # each on values |Γ| ≤ 1: 8ε (measured ≤ 0.8ε; 1e-13 had been set)
        for node in ("left-end", "right-end"):
            assert np.max(np.abs(study.matched[node] - study.theory[node])) <= 8 * EPS
            assert np.max(np.abs(study.network_measured[node] - study.theory[node])) <= 8 * EPS
        assert any(t.kind == replacement.split('"')[1] for t in network.terminations.values())
        if replacement == 'kind = "open"':
            node, = [n for n, t in network.terminations.items() if t.kind == "open"]
            # P = 0: total negative reflection, (Y0 − ∞)/(Y0 + ∞) taken as −1 (observed exact)
            assert np.allclose(study.theory[node], -1.0, rtol=0, atol=4 * EPS)


def test_in_the_real_network_reflections_from_downstream_add_up():
    """Trifurcation with matched uniform daughters: the real network is the matched-daughters network, so the two
    measurements agree to rounding; in the Windkessel-terminated bifurcation they do not."""
    network = lineanalog.examples.load("trifurcation")
    study = reflection.reflection_study(network)
    # both are P−/P+ at the junction of two solves whose daughters present exactly their matched ends: rounding
    # along the daughters' cells (an ε per cell at worst), which the split P− = (P − Z0 Q)/2 enlarges by 1/|Γ|
    # (measured 0.7ε against 2.0e-13; 1e-12 had been set)
    gamma = np.abs(study.theory["junction"])
    bound = build_circuit(network).n_cells * EPS * np.max(1 + 1 / gamma)
    assert np.max(np.abs(study.network_measured["junction"] - study.matched["junction"])) <= bound
    bifurcation = reflection.reflection_study(lineanalog.examples.load("bifurcation"))
    assert np.max(np.abs(bifurcation.network_measured["bifurcation"] - bifurcation.theory["bifurcation"])) > 0.1


def test_sites_of_a_network_with_a_loop():
    head = cgs_head() + table("losses", viscous="poiseuille") + table("analysis", frequencies=[1, 5])
    network = lineanalog.parse_netlist(head + rejoining_paths()
                                       + vessel_table("outlet", "b", "end", 6, radius=0.45, wave_speed=700)
                                       + termination_table("end", "resistance", resistance=20000)
                                       + source_table("root"))
    sites = {s.node: s for s in reflection.reflection_sites(network)}
    assert set(sites) == {"a", "b", "end"}
    assert sites["a"].role == "junction" and sorted(sites["a"].others) == ["lower", "upper"]
    # the incident vessel is one of the two shortest paths; the wave also splits into the other parallel vessel
    assert sites["b"].incident in ("upper", "lower")
    assert sorted(sites["b"].others) == sorted({"upper", "lower", "outlet"} - {sites["b"].incident})
    study = reflection.reflection_study(network)
    assert study.f.size == 2 and all(np.all(np.isfinite(study.theory[n])) for n in sites)


def test_reflect_command(tmp_path, capsys):
    out = tmp_path / "refl"
    assert main(["reflect", "trifurcation", "-o", str(out), "--threshold", "0.2"]) == 0
    printed = capsys.readouterr().out
    assert {p.name for p in out.iterdir()} == {"reflection.csv", "reflection.png", "summary.txt"}
    rows = (out / "reflection.csv").read_text().splitlines()
    assert rows[0].startswith("node,role,incident_vessel,downstream,f_Hz,gamma_theory_real")
    assert len(rows) == 1 + 4 * 81  # 4 sites × 81 frequencies
    assert "junction" in printed and "well matched" in printed
    assert "junctions and joints well matched (|Gamma| <= 0.2, no gross reflection in the paper's sense): junction" \
        in printed  # |Γ| = 0.185 is below this threshold
    assert main(["reflect", "no-such-netlist", "-o", str(out)]) == 1
    assert "no bundled netlist" in capsys.readouterr().err
