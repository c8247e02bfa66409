"""The zero-frequency solve: inductors are shorts, capacitors open; it must equal the steady resistive solution."""

from __future__ import annotations

import numpy as np
import pytest

import lineanalog
from conftest import check_invariants
from lineanalog.errors import SolveError
from networks import (
    Y_JUNCTION,
    discretisation_table,
    netlist,
    source_table,
    termination_table,
    uniform_tube,
    vessel_table,
)

MU = 0.004  # Pa s (0.04 P in the CGS head of networks.netlist)

EPS = np.finfo(float).eps


def poiseuille(length_cm, area_cm2):
    """8 pi mu l / A^2 in SI, by hand."""
    return 8 * np.pi * MU * length_cm * 1e-2 / (area_cm2 * 1e-4) ** 2


SMALL_TREE = ('[losses]\nviscous = "poiseuille"\n'
              + vessel_table("parent", "root", "j", 10) + vessel_table("left", "j", "l", 6, 0.4, 600)
              + vessel_table("right", "j", "r", 8, 0.3, 650)
              + termination_table("l", "resistance", resistance=8000)
              + termination_table("r", "windkessel", r1=2000, r2=9000, compliance=1e-5)
              + source_table("root", amplitude="3 ml/s"))


@pytest.mark.parametrize("solver", ["tree", "loops", "sparse"])
@pytest.mark.parametrize("shape", ["T", "pi", "gamma", "exact"])
def test_steady_tree_by_hand(solver, shape):
    network = netlist(SMALL_TREE + f'\n[discretisation]\nshape = "{shape}"\ncells = 5\n', frequencies="[0]")
    solution = lineanalog.solve(network, solver=solver)
    check_invariants(solution)
    q = 3e-6
    left = poiseuille(6, 0.4) + 8000 * 1e5  # dyn s/cm^5 -> Pa s/m^3
    right = poiseuille(8, 0.3) + (2000 + 9000) * 1e5
    parallel = left * right / (left + right)
    p_root = q * (poiseuille(10, 1) + parallel)
    p_junction = q * parallel
    # a handful of operations on numbers of one sign, by hand and in the solve (5 cells a vessel): 16ε, rounding
    # only (measured ≤ 2.5ε).  abs=0: the flows, 3e-6 m³/s, had passed within approx's default abs=1e-12 (3e-7 of
    # themselves) whatever rel said
    bound = 16 * EPS
    assert solution.node_pressure("root")[0].real == pytest.approx(p_root, rel=bound, abs=0)
    assert solution.node_pressure("j")[0].real == pytest.approx(p_junction, rel=bound, abs=0)
    assert solution.flow("left", 0.0)[0].real == pytest.approx(p_junction / left, rel=bound, abs=0)
    assert solution.flow("right", 0.08)[0].real == pytest.approx(p_junction / right, rel=bound, abs=0)
    assert np.all(solution.pressure_nodes.imag == 0)
    # the steady pressure falls linearly along a uniform Poiseuille tube
    s = np.linspace(0, 0.1, 7)
    expected = p_root - q * poiseuille(10, 1) * s / 0.1
    np.testing.assert_allclose(solution.pressure("parent", s)[0].real, expected, rtol=bound)  # as above (2ε)


def test_inviscid_steady_pressure_is_uniform():
    """Without viscosity the steady pressure is the same everywhere: Q times the terminal resistances in parallel."""
    network = netlist(SMALL_TREE.replace('viscous = "poiseuille"', 'viscous = "none"'), frequencies="[0, 2]")
    solution = lineanalog.solve(network)
    check_invariants(solution)
    terminal = 1 / (1 / 8000e5 + 1 / 11000e5)
    # two resistances in parallel and a product, by hand and in the solve: 16ε (observed exact)
    np.testing.assert_allclose(solution.pressure_nodes[0].real, 3e-6 * terminal, rtol=16 * EPS)


def test_open_end_at_zero_frequency_is_a_short():
    network = netlist(uniform_tube("open"), frequencies="[0, 3]")
    solution = lineanalog.solve(network)
    assert solution.input_impedance()[0] == 0
    assert np.all(solution.pressure_nodes[0] == 0)
    np.testing.assert_allclose(solution.flow_samples[0], 1e-6)  # all the flow reaches the open end


def test_closed_tree_has_no_steady_return_path():
    network = netlist(SMALL_TREE.replace('kind = "resistance"\nresistance = 8000', 'kind = "closed"')
                      .replace('kind = "windkessel"\nr1 = 2000\nr2 = 9000\ncompliance = 1e-5', 'kind = "closed"'),
                      frequencies="[0, 1]")
    with pytest.raises(SolveError, match="no return path"):
        lineanalog.solve(network)
    assert lineanalog.solve(network, f=[1.0]).f.size == 1  # above 0 Hz the compliances return the flow


def test_two_open_ends_without_resistance_are_indeterminate():
    network = netlist(Y_JUNCTION.format(kind='"open"'), frequencies="[0]")
    for solver in ("tree", "loops", "sparse"):
        with pytest.raises(SolveError, match="indeterminate"):
            lineanalog.solve(network, solver=solver)


def test_lossless_loop_at_zero_frequency_is_refused_and_lossy_loop_solves():
    loop = (vessel_table("a", "in", "j") + vessel_table("b1", "j", "k", 10, 0.5) + vessel_table("b2", "j", "k", 12, 0.5)
            + vessel_table("c", "k", "out", 5) + termination_table("out", "resistance", resistance=5000)
            + source_table("in"))
    with pytest.raises(SolveError, match="loop"):
        lineanalog.solve(netlist(loop, frequencies="[0]"))
    lossy = netlist('[losses]\nviscous = "poiseuille"\n' + loop, frequencies="[0]")
    solution = lineanalog.solve(lossy)
    check_invariants(solution)
    r1, r2 = poiseuille(10, 0.5), poiseuille(12, 0.5)
    # the steady flow divides inversely to the branch resistances; 1e-12 for rounding in the sparse LU
    assert solution.flow("b1", 0.0)[0].real / solution.flow("b2", 0.0)[0].real == pytest.approx(r2 / r1, rel=1e-12)


@pytest.mark.parametrize("cells", [1, 2, 8])
def test_womersley_taper_has_the_exact_steady_resistance(cells):
    """At 0 Hz Womersley's impedance is Poiseuille's, cell by cell: the steady input resistance of a 4:1 radius taper
    is the exact integral ∫ 8 pi mu / A0² ds for any cell count (the effective-area shortcut alone is 43 % low on one
    cell)."""
    body = (discretisation_table(cells=cells)
            + vessel_table("taper", "a", "b", 20, radius={"kind": "linear", "proximal": 0.8, "distal": 0.2})
            + termination_table("b", "open") + source_table("a"))
    womersley = lineanalog.solve(netlist('[losses]\nviscous = "womersley"\n' + body, frequencies="[0]"))
    # ∫ 8 pi mu / (pi r(s)^2)^2 ds for r linear from r0 to r1 over l: 8 mu l (r0^-3 - r1^-3) / (3 pi (r1 - r0))
    r0, r1, length = 0.008, 0.002, 0.2
    exact = 8 * MU * length * (r0**-3 - r1**-3) / (3 * np.pi * (r1 - r0))
    # 1e-13: exact quadrature of a smooth integrand; rounding only
    assert womersley.input_impedance()[0].real == pytest.approx(exact, rel=1e-13)
