"""The tree path's backward-error check (lineanalog.frequency.residual, issue 22): at rounding level on sound solves,
one SolveError naming the netlist, frequency and node when the elimination goes wrong — shown with the near-short
end that the sum form of the back substitution breaks and with a kernel that returns a corrupted answer."""

from __future__ import annotations

import numpy as np
import pytest

import lineanalog
from lineanalog.errors import SolveError
from lineanalog.frequency import kernels, residual, tree
from lineanalog.frequency.assembly import assemble
from lineanalog.frequency.sparse import MNASystem

NEAR_SHORT = lineanalog.examples.path("uniform-matched").read_text(encoding="utf-8").replace(
    'kind = "matched"', 'kind = "resistance"\nresistance = "1e-25 Pa*s/m^3"')


def near_short():
    return lineanalog.parse_netlist(NEAR_SHORT, source="near-short.toml")


@pytest.mark.parametrize("name", ["bifurcation", "uniform-matched", "stergiopulos1992-55"])
@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_sound_solves_are_at_rounding_level_and_both_measures_agree(name, backend, monkeypatch):
    network = lineanalog.examples.load(name)
    measured = []
    real = residual.check_backward_error
    monkeypatch.setattr(residual, "check_backward_error", lambda *args: measured.append(args[2]) or real(*args))
    solution = lineanalog.solve(network, backend=backend)  # the check ran and passed
    circuit = solution.circuit
    eta, _ = residual.tree_backward_error(circuit, assemble(circuit, solution.f), solution.pressure_nodes,
                                          solution.branch_flow)
    limit = residual.tree_limit(circuit)
    # the derivation in residual's docstring gives a few n ε with n the longest row; the limit is 32 n ε.  The
    # solve's own measure (the compiled kernel's, from the plan's element values, on that path) is the same
    # quantity with the element values formed in another order: also a few n ε
    assert np.max(eta) < limit / 8 and np.max(measured[0]) < limit / 8
    assert np.max(measured[0]) > 0  # it measured something: a solve is never exact to the last bit everywhere


def unguarded_where(condition, *args):
    """np.where for the tree's back substitution without its guard: the sum form P_p + P_p τ everywhere."""
    if len(args) == 2 and getattr(condition, "dtype", None) == np.dtype(bool) and condition.ndim == 2:
        return args[0]
    return np.where(condition, *args)


class _Numpy:
    def __getattr__(self, name):
        return unguarded_where if name == "where" else getattr(np, name)


def test_the_unguarded_near_short_is_caught_by_the_componentwise_measure_only(monkeypatch):
    network = near_short()
    sound = lineanalog.solve(network, f=[1.0, 20.0], backend="numpy")
    monkeypatch.setattr(tree, "np", _Numpy())
    with pytest.raises(SolveError) as caught:
        lineanalog.solve(network, f=[1.0, 20.0], backend="numpy")
    message = str(caught.value)
    assert message.startswith("near-short.toml: the tree solve lost accuracy at 20 Hz")  # the worst of the two
    assert "Kirchhoff's current law at node 'out'" in message
    # the same wrong answer, measured normwise as the sparse path measures its own: at rounding level, since ‖A‖∞
    # holds the near-short's 1e25 admittance (2.6e-18 here) — why the tree path is held to the componentwise one
    circuit = sound.circuit
    excitation = assemble(circuit, np.array([20.0]))
    p, q = tree.solve_tree(circuit, excitation)
    system = MNASystem(circuit, excitation)
    x = np.concatenate([p[0, system.free], system.z_ref * q[0]])
    assert residual.normwise_backward_error(system.matrix(0), x, system.rhs(0)) < 1e3 * np.finfo(float).eps
    eta, _ = residual.tree_backward_error(circuit, excitation, p, q)
    assert eta[0] > 0.1  # the current law at 'out' is wrong by all of its own terms: ω = 1 here


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_the_guarded_near_short_passes(backend):
    solution = lineanalog.solve(near_short(), f=[0.0, 1.0, 20.0], backend=backend)
    assert np.isfinite(solution.pressure_nodes).all()


def test_a_kernel_returning_a_corrupted_answer_is_one_error_naming_netlist_frequency_and_node(monkeypatch):
    network = lineanalog.examples.load("bifurcation")
    real = kernels.tree_solve
    target = sorted(network.terminations)[0]
    column = lineanalog.solve(network, f=[1.0]).circuit.node_index[target]

    def corrupted(*args, **options):  # (plan, omega, xz, xy, root_mode, root_a, root_b, out_p, …)
        status = real(*args, **options)
        if options.get("full"):
            # a relative error of 1e-9 in one pressure: 1e-9 in the laws that hold it, 4e5 times the limit
            args[7][-1, column] *= 1 + 1e-9
        return status

    monkeypatch.setattr(kernels, "tree_solve", corrupted)
    with pytest.raises(SolveError) as caught:
        lineanalog.solve(network, f=[1.0, 5.0], backend="compiled")
    message = str(caught.value)
    assert message.startswith(f"{network.origin}: the tree solve lost accuracy at 5 Hz")
    assert f"'{target}'" in message  # its current law, or the branch law into it


def test_the_probes_of_the_numpy_path_are_checked(monkeypatch):
    network = near_short()
    monkeypatch.setattr(tree, "np", _Numpy())
    with pytest.raises(SolveError, match="lost accuracy at 20 Hz"):
        lineanalog.solve(network, f=[20.0], backend="numpy", outputs="input")


@pytest.mark.parametrize("name", ["bifurcation", "bifurcation-lumped-load", "circle-of-willis", "fig5-tube-mean-flow"])
def test_solution_residual_equals_the_plain_evaluation_of_the_circuit_equations(name):
    """Solution.residual (chunked, node-major, run by ``lineanalog run``) against the circuit equations written out
    whole and frame-major: Kirchhoff's current law y P − J + Σ_from Q/e_f − Σ_to Q e_t at every free node, and the
    branch law e_f P_from − P_to/e_t − z Q (e = 1 without a mean flow), each max |·| over the largest term of its
    kind.  Both evaluate every element with the same operations in the same order, so they agree to the last bit
    (observed); the bound allows what a reordering could change, every row's terms rounded once more, a few ε of
    the scale each: 16 ε on ratios of O(ε) (a term dropped or a sign wrong gives O(1))."""
    solution = lineanalog.solve(lineanalog.examples.load(name), estimate_error=False)
    c, p, q = solution.circuit, solution.pressure_nodes, solution.branch_flow
    e = assemble(c, solution.f)
    e_f, e_t = e.convective if e.convective is not None else (np.ones_like(q), np.ones_like(q))
    kcl = (e.shunt * p - e.injection).T.copy()
    np.add.at(kcl, c.branch_from, (q / e_f).T)
    np.subtract.at(kcl, c.branch_to, (q * e_t).T)
    kcl[list(e.fixed)] = 0.0  # a fixed node's flow to ground is whatever arrives
    law = e_f * p[:, c.branch_from] - p[:, c.branch_to] / e_t - e.series * q
    expected_kcl = np.abs(kcl).max() / max(np.abs(q).max(), np.abs(e.injection).max())
    expected_law = np.abs(law).max() / np.abs(p).max()
    kcl_value, law_value = solution.residual()
    eps = np.finfo(float).eps
    assert abs(kcl_value - expected_kcl) <= 16 * eps and abs(law_value - expected_law) <= 16 * eps
    assert 0 < kcl_value < 1e3 * eps and 0 < law_value < 1e3 * eps  # rounding level: sound solves
