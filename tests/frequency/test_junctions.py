"""Junction reflection: one parent, 2-4 matched daughters.  The paper's eq. 6, generalised to n daughters:

    Gamma = (Y_parent - sum Y_daughters) / (Y_parent + sum Y_daughters),   Y = A0 / (rho c).
"""

from __future__ import annotations

import numpy as np
import pytest

import lineanalog
from conftest import check_invariants, observed_order
from networks import discretisation_table, netlist, source_table, termination_table, vessel_table

RHO = 1050.0


def junction(daughters, cells=None, shape="T"):
    """Parent area 1 cm^2, c = 500 cm/s; daughters (area cm^2, c cm/s) with matched ends."""
    rule = {"cells": cells} if cells else {"cells_per_wavelength": 20}
    body = discretisation_table(shape=shape, **rule) + vessel_table("parent", "root", "j", 15) + source_table("root")
    for i, (area, speed) in enumerate(daughters):
        body += vessel_table(f"d{i}", "j", f"e{i}", 8 + 2 * i, area, speed) + termination_table(f"e{i}", "matched")
    return netlist(body, frequencies="[6.0]")


def eq6(daughters):
    y_parent = 1e-4 / (RHO * 5.0)
    y_daughters = sum(a * 1e-4 / (RHO * c * 1e-2) for a, c in daughters)
    return (y_parent - y_daughters) / (y_parent + y_daughters)


CASES = [
    [(0.5, 600), (0.5, 600)],                 # daughters stiffer: positive reflection
    [(0.7, 450), (0.6, 500)],                 # more area than the parent: negative reflection
    [(0.3, 550), (0.4, 600), (0.2, 700)],     # a trifurcation
    [(0.25, 500), (0.25, 500), (0.25, 500), (0.25, 500)],  # four equal daughters: matched, Gamma = 0
]


@pytest.mark.parametrize("daughters", CASES)
def test_exact_cells_give_eq6(daughters):
    solution = lineanalog.solve(junction(daughters, cells=1, shape="exact"), f=[0.5, 6.0, 17.0])
    check_invariants(solution)
    # 1e-12: exact cells on uniform vessels, so the daughters present exactly Y0; rounding only
    np.testing.assert_allclose(solution.in_network_reflection_coefficient("j"), eq6(daughters), atol=1e-12)
    np.testing.assert_allclose(solution.theory_reflection_coefficient("j"), eq6(daughters), atol=1e-15)


@pytest.mark.parametrize("daughters", CASES[:3])
def test_lumped_cells_converge_to_eq6_at_second_order(daughters):
    cells = np.array([4, 8, 16, 32, 64])
    errors = []
    for n in cells:
        solution = lineanalog.solve(junction(daughters, cells=int(n)))
        check_invariants(solution)
        errors.append(abs(solution.in_network_reflection_coefficient("j")[0] - eq6(daughters)))
    order = observed_order(1.0 / cells, errors)
    # +-0.15 around 2: the T ladder's image admittance differs from Y0 by O((omega h / c)^2)
    assert abs(order - 2) < 0.15, f"observed order {order:.3f}, errors {errors}"
    # the finest mesh (about 140 cells per wavelength) is within 1e-4 of the theory
    assert errors[-1] < 1e-4


def test_matched_daughters_without_reflection_are_transparent():
    """Four daughters whose admittances sum to the parent's: no reflected wave in the parent at all."""
    daughters = CASES[3]
    # y_p − Σy of four equal parts, each y a product and a quotient: (4 + 2)ε of y_p + Σy, so Γ to 8ε
    # (observed exact; 1e-15 had been set)
    assert eq6(daughters) == pytest.approx(0.0, abs=8 * np.finfo(float).eps)
    solution = lineanalog.solve(junction(daughters, cells=1, shape="exact"), f=[3.0, 11.0])
    forward, backward = solution.forward_backward("parent", np.linspace(0, 0.15, 4))
    assert np.max(np.abs(backward)) < 1e-12 * np.max(np.abs(forward))  # rounding only


def test_terminal_reflection_coefficient():
    """A resistance R at the end of a uniform tube reflects (R - Z0)/(R + Z0) (eq. 6 with a lumped load)."""
    z0 = RHO * 5.0 / 1e-4
    network = netlist(discretisation_table(shape="exact", cells=1) + vessel_table("tube", "in", "out", 20)
                      + termination_table("out", "resistance", resistance=f"{3 * z0} Pa*s/m^3") + source_table("in"))
    solution = lineanalog.solve(network)
    check_invariants(solution)
    gamma = solution.in_network_reflection_coefficient("out")
    np.testing.assert_allclose(gamma, 0.5, atol=1e-12)  # (3-1)/(3+1); rounding
    np.testing.assert_allclose(solution.theory_reflection_coefficient("out"), 0.5, atol=1e-15)
