"""Networks with extreme values that the fuzzer (tools/fuzz.py, issue 22) made escape from the solve and the
profiles, built here through the Python API (the netlist reader refuses most of them now): each is one SolveError
naming the vessel, or a correct answer, never a ZeroDivisionError, OverflowError or ValueError from deep inside."""

from __future__ import annotations

import contextlib
import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog.circuit.cells import CutoffWarning
from lineanalog.errors import SolveError
from lineanalog.model import profiles as pr
from lineanalog.model import schema
from lineanalog.model.network import Discretisation


@pytest.fixture(scope="module")
def bifurcation():
    return lineanalog.examples.load("bifurcation")


@pytest.mark.parametrize("rule, message", [
    (Discretisation(tolerance=5e-324), "vessel 'parent': the tolerance 4.94066e-324 at 20 Hz needs inf T cells"),
    (Discretisation(cell_length=5e-324), "vessel 'parent': the discretisation rule (cell_length) gives inf cells"),
])
def test_a_rule_beyond_floating_point_is_a_solve_error(bifurcation, rule, message):
    # ZeroDivisionError (the tolerance's budget underflowed to 0) and OverflowError (int of an infinite count)
    with pytest.raises(SolveError) as caught:
        lineanalog.solve(dataclasses.replace(bifurcation, discretisation=rule), f=[0.0, 20.0])
    assert message in str(caught.value) and str(caught.value).startswith(bifurcation.origin)


def test_a_frequency_whose_electrical_length_overflows_is_a_solve_error(bifurcation):
    # phi**3 raised OverflowError, int(ceil(inf)) another
    with pytest.raises(SolveError, match="vessel 'parent': the tolerance 0.001 at 1e\\+300 Hz needs inf T cells"):
        lineanalog.solve(bifurcation, f=[1e300])


def test_a_polynomial_whose_companion_matrix_overflows_has_a_minimum():
    # a leading coefficient of 5e-324 put an infinity into the companion matrix: LinAlgError from np.roots
    profile = pr.Polynomial(1.0, (1.0, 1.0, 5e-324), "x", 0.2, 0.2)
    assert profile.minimum() == (0.0, 0.0)  # 1 + u on u in [-1, 0]: zero at the proximal end
    assert pr.Polynomial(2.0, (1.0, 0.5, 5e-324), "s", 0.2, 0.2).minimum() == (2.0, 0.0)
    low, _ = pr.Polynomial(1.0, (1e308, 1e-300, 1e308), "s", 0.2, 0.2).minimum()  # 2e308 at the far end
    assert np.isnan(low)  # which no positivity check passes


def test_a_pchip_table_whose_slopes_overflow_is_a_value_error_saying_so():
    with pytest.raises(ValueError, match="slopes leave floating point"):
        pr.Table((0.0, 1e-310, 1.0), (1.0, 1e300, 1.0), "pchip", 1.0)


def test_the_flow_balance_of_a_near_ideal_pressure_source_is_measured_against_its_terms():
    # a source impedance of 1e-20: the Norton injection is 1e20 times the flow that enters the network, and the
    # imbalance, divided by the largest flow only, was 1e16 although the answer is right
    network = lineanalog.parse_netlist(dict(schema.EXAMPLES)["Pressure source behind a matched source impedance"])
    ideal = lineanalog.solve(dataclasses.replace(network, source=dataclasses.replace(network.source, impedance=None)))
    small = lineanalog.solve(dataclasses.replace(network, source=dataclasses.replace(network.source, impedance=1e-20)))
    # rounding against the largest term (the injection): a few ε, measured 0.73 ε and 0.50 ε; the failure guarded
    # against is 1e16.  1e-12 (4500 ε) is a separation, not a rounding bound: it leaves room for the forward error
    # of Z_in (condition × backward error), not derived here
    assert np.max(small.flow_imbalance()) < 1e-12
    assert np.max(np.abs(small.input_impedance() / ideal.input_impedance() - 1)) < 1e-12  # as the line above


NEAR_SHORT = lineanalog.examples.path("uniform-matched").read_text(encoding="utf-8").replace(
    'kind = "matched"', 'kind = "resistance"\nresistance = "1e-25 Pa*s/m^3"')
PAST_CUTOFF = schema.TEMPLATE.replace('stiffness = "2e6 dyn/cm^4"', 'stiffness = "1e-30 dyn/cm^4"')


@pytest.mark.parametrize("text", [NEAR_SHORT, PAST_CUTOFF], ids=["near-short end", "cells 1e17 past cut-off"])
@pytest.mark.parametrize("solver, backend", [("tree", "numpy"), ("tree", "compiled"), ("sparse", "numpy")])
def test_a_subtree_that_draws_far_more_than_its_branch_passes_on_is_solved_to_rounding(text, solver, backend):
    # P_child = P_p + P_p τ cancels near τ = −1: the numpy tree path put the pressure at the end of a 1e-25 Pa·s/m³
    # load at rounding of the source's (Kirchhoff residual 1e15 relative to the flows), and the compiled one the
    # first node of a vessel whose fixed cells are 1e17 times past their cut-off (residual 1.9e19); both now take
    # P_p a / a' there (the compiled kernels hand such frequencies to the numpy path)
    with pytest.warns(CutoffWarning) if text is PAST_CUTOFF else contextlib.nullcontext():
        solution = lineanalog.solve(lineanalog.parse_netlist(text), f=[0.0, 1.0, 20.0], solver=solver,
                                    backend=backend)
    kcl, law = solution.residual()
    # residuals against the largest term of their kind: tree solves (d + 4) ε backward + (d + 2) ε to evaluate, d <= 3:
    # 12 ε = 2.7e-15; measured <= 2.4 ε (tree), <= 4.3 ε (sparse LU, whose pivot growth is not bounded here).  The
    # failures guarded against are 1e15 and 1e19: 1e-12 (4500 ε) separates them without bounding the LU's growth
    assert kcl < 1e-12 and law < 1e-12 and np.max(solution.flow_imbalance()) < 1e-12
