"""The tree kernels' specialisation for affine trees (``xz`` None, issue 24: the first run on a fresh install) against
the general kernels it stands in for.

An affine tree (:attr:`lineanalog.frequency.compiled_tree.TreePlan.affine`) has no tabulated series part and no
tabulated shunt part inside a run.  The specialisation drops the tabulated steps before numba types them; at every
position it takes the step the general kernels take there (a group of four affine steps or one affine step, the
same elimination at the junctions with no correction added), the same operations in the same order.  So the
rounding bound of the difference is zero: every output must be equal bit for bit, at 0 Hz, in a short last block
of lanes, on one thread group and on two, and in the two-thread splits of one block.  A tabulated correction
anywhere but a leaf or a junction's own shunt (Womersley cells, a Voigt wall, exact cells, an element between
nodes) takes the general kernels.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import lineanalog
import lineanalog.compiled
import lineanalog.examples
from lineanalog.circuit.analogue import with_cells
from lineanalog.circuit.cells import CutoffWarning, build_circuit
from lineanalog.frequency import compiled_tree
from networks import tree as three_vessels

pytest.importorskip("numba")
if not lineanalog.compiled.numba_allowed():  # LINEANALOG_NO_NUMBA: no compiled path to compare
    pytest.skip("the compiled kernels are turned off", allow_module_level=True)
kernels = pytest.importorskip("lineanalog.frequency.kernels")


def _circuit(network):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CutoffWarning)
        return build_circuit(network, float(np.max(network.frequencies)))


def _plan(network):
    return compiled_tree.tree_plan(_circuit(network))


def _affine_bundled():
    names = []
    for name in lineanalog.examples.names():
        network = lineanalog.examples.load(name)
        circuit = _circuit(network)
        # (a mean flow's convective cells are not reciprocal: the compiled kernels do not take them)
        if circuit.is_tree and not network.source.mean_flow and compiled_tree.tree_plan(circuit).affine:
            names.append(name)
    return names


AFFINE = _affine_bundled()


def _bits(values):
    return np.ascontiguousarray(values).view(np.float64).view(np.uint64)


def _solve_both(network, f, monkeypatch, outputs="all"):
    """(specialised, general) solutions of the compiled path and the kinds of ``xz`` tree_solve was handed."""
    kinds = []
    solve = kernels.tree_solve

    def spied(plan, omega, xz, *args, **kwargs):
        kinds.append(None if xz is None else type(xz))
        return solve(plan, omega, xz, *args, **kwargs)

    monkeypatch.setattr(kernels, "tree_solve", spied)
    circuit = _circuit(network)
    solutions = []
    for on in (True, False):
        monkeypatch.setattr(compiled_tree, "AFFINE_KERNELS", on)
        solutions.append(lineanalog.solve(network, f=f, circuit=circuit, outputs=outputs, backend="compiled"))
    return solutions, kinds


def _assert_same_bits(a, b):
    """Every output of two solutions (every node) or probes (the input impedance, the source's pressure and the
    sites) equal bit for bit."""
    if hasattr(a, "pressures"):
        pairs = [("source", a.source_pressure, b.source_pressure)]
        for kind in ("pressures", "flows"):
            assert getattr(a, kind).keys() == getattr(b, kind).keys()
            pairs += [(key, value, getattr(b, kind)[key]) for key, value in getattr(a, kind).items()]
    else:
        pairs = [(name, getattr(a, name), getattr(b, name)) for name in ("pressure_nodes", "branch_flow",
                                                                          "flow_samples")]
    pairs.append(("input impedance", a.input_impedance(), b.input_impedance()))
    for name, x, y in pairs:
        assert np.array_equal(_bits(x), _bits(y)), name


def test_the_bundled_affine_trees_are_checked():
    """The lossless and R-L-C bundled trees are affine (guards the parametrisation), the Womersley trees are not."""
    assert {"adan56", "bifurcation", "uniform-matched", "trifurcation"} <= set(AFFINE)
    assert "stergiopulos1992-55" not in AFFINE and "bifurcation-lumped-load" not in AFFINE


@pytest.mark.parametrize("outputs", ["all", "input", "sites"])
@pytest.mark.parametrize("name", AFFINE)
def test_the_affine_specialisation_equals_the_general_kernels_bit_for_bit(name, outputs, monkeypatch):
    """The netlist's lowest frequency first (0 Hz but where a closed end has no steady solution), then 36 to its
    highest: two full blocks of 16 lanes and a short one of 5; every node, the input impedance alone, and two
    chosen sites (a termination's pressure, a vessel's flow)."""
    network = lineanalog.examples.load(name)
    f_max = float(np.max(network.frequencies))
    f = np.r_[float(np.min(network.frequencies)), np.linspace(f_max / 36, f_max, 36)]
    if outputs == "sites":
        outputs = [next(iter(network.terminations)), (network.vessels[-1].name, 0.5 * network.vessels[-1].length)]
    (a, b), kinds = _solve_both(network, f, monkeypatch, outputs)
    assert kinds[0] is None and kinds[-1] is np.ndarray, kinds
    _assert_same_bits(a, b)


def test_two_thread_groups_and_the_splits_of_one_block_give_the_same_bits(monkeypatch):
    """adan56 at 151 frequencies (two thread groups taking blocks from one counter), and one block of 16
    frequencies with the two-thread back substitution (every node) and forward sweep (input only) made to split
    on it (their thresholds lowered)."""
    network = lineanalog.examples.load("adan56")
    f = np.linspace(0.0, float(np.max(network.frequencies)), 151)
    assert f.size * _circuit(network).n_nodes >= 50_000  # kernels.tree_solve's threshold for a second group
    (a, b), _ = _solve_both(network, f, monkeypatch)
    _assert_same_bits(a, b)
    monkeypatch.setattr(kernels, "SPLIT_POSITIONS", 10)
    monkeypatch.setattr(kernels, "FORWARD_SPLIT_WORK", 0)
    plan = _plan(network)
    assert plan.first_run > 0 or plan.junction_split is not None
    assert plan.forward_split is not None
    for outputs in ("all", "input"):
        (a, b), kinds = _solve_both(network, f[:kernels.LANES], monkeypatch, outputs)
        assert kinds == [None, np.ndarray]
        _assert_same_bits(a, b)


def test_a_long_ladder_split_over_two_threads_gives_the_same_bits(monkeypatch):
    """One block over more than SPLIT_POSITIONS positions of one run, every node: split at a mark of the run."""
    network = with_cells(lineanalog.examples.load("uniform-matched"), kernels.SPLIT_POSITIONS + 1)
    (a, b), kinds = _solve_both(network, np.array([0.0, 1.0, 5.0, 10.0]), monkeypatch)
    assert kinds == [None, np.ndarray]
    _assert_same_bits(a, b)


@pytest.mark.parametrize("tree, affine", [
    (dict(), True),
    (dict(viscous="poiseuille"), True),  # R is affine in jω
    (dict(viscous="womersley"), False),  # Womersley's φ per cell: a series table
    (dict(wall="voigt", wall_parameters="relaxation_time = 0.002"), False),  # a tabulated shunt inside the runs
    (dict(shape="exact"), False),  # exact cells: tabulated series and shunt
])
def test_only_affine_trees_take_the_specialisation(tree, affine, monkeypatch):
    """The three-vessel tree with each kind of loss: the kernels are handed ``xz`` None exactly where the plan is
    affine (else the table, and the general kernels), and the two forms agree where both are possible."""
    network = three_vessels(**tree)
    assert _plan(network).affine is affine
    f = np.linspace(0.0, 20.0, 21)
    # the Womersley tree by the tabulated path (the fused kernels are compared with it in test_womersley_fused.py)
    monkeypatch.setattr(compiled_tree, "FUSED_WOMERSLEY", False)
    (a, b), kinds = _solve_both(network, f, monkeypatch)
    assert kinds == ([None, np.ndarray] if affine else [np.ndarray, np.ndarray])
    _assert_same_bits(a, b)


def test_an_element_between_nodes_takes_the_general_kernels(monkeypatch):
    """bifurcation-lumped-load: a lumped R between two nodes has a column of the series table."""
    network = lineanalog.examples.load("bifurcation-lumped-load")
    assert not _plan(network).affine
    _, kinds = _solve_both(network, np.linspace(0.0, 20.0, 21), monkeypatch)
    assert kinds == [np.ndarray, np.ndarray]
