"""The fast tree solve (compiled kernels and the numpy path), the light outputs, chunking and the accuracy bound.

- The compiled elimination, the numpy elimination and the general sparse MNA solver are three programs for the same
  equations: each tree elimination must be backward stable, its componentwise backward error within its budget
  (conftest.tree_backward_error_budget, (d + 4) ε), and the three must agree within the sum of their forward error
  bounds (conftest.forward_error_bound: the budget times Skeel's condition of each network, the sparse LU's from its
  own residual) on every bundled network and on random trees.
- Accuracy: every node within 1e-12 of the largest value against the same circuit solved in extended precision
  (np.clongdouble, 64-bit mantissa on x86), up to 1e5 cells at 0.1 Hz, matched and open ends; loops within 1e-10,
  the looped reference being the symmetry of two identical parallel vessels, which carry what one vessel of twice
  the area carries.
- Chunked and unchunked solves are the same kernel arithmetic per frequency, so they agree bit for bit where the
  tables are exact (numpy's tables of lossy exact cells and some terminations can differ in the last bit with the
  chunk length: 7.6e-16 at most in review, on 4 of 630 random trees).
"""

from __future__ import annotations

import dataclasses
import tracemalloc
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import lineanalog
from conftest import (
    backward_error,
    check_invariants,
    flow_sample_bound,
    forward_error_bound,
    input_impedance_bound,
    tree_backward_error_budget,
)
from lineanalog.circuit.cells import CutoffWarning, build_circuit
from lineanalog.errors import SolveError
from lineanalog.frequency.assembly import assemble
from lineanalog.frequency.solver import compiled_available
from lineanalog.frequency.tree import solve_tree
from lineanalog.model.boundary import Open, Source
from networks import (
    Y_JUNCTION,
    discretisation_table,
    ladder,
    netlist,
    random_network,
    random_tree,
    source_table,
    termination_table,
    vessel_table,
)

EXTENDED = np.finfo(np.longdouble).eps < 1e-18  # x86 80-bit long double; elsewhere the reference is no better
EPS = np.finfo(float).eps
# Two evaluations of Womersley's w (scipy's jve, the compiled ratio) agree within 4e-15 of |w|: the measured 1.5e-15
# with room for other libms (AGREEMENT in tests/physics/test_bessel_ratio.py).
WOMERSLEY_AGREEMENT = 4e-15
# The compiled path forms some element values itself (R + jωL per cell, Womersley's φ by its own evaluation): they
# differ from assemble's by at most this much of themselves (test_cell_kinds_are_the_closed_forms_of_cell_impedances),
# a perturbation of the equations that its backward error budget must take in beside the rounding.
COMPILED_DATA = WOMERSLEY_AGREEMENT + 4 * EPS
needs_numba = pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
BACKENDS = [pytest.param("compiled", marks=needs_numba), "numpy"]


def relative_to_largest(value, reference):
    return float(np.max(np.abs(value - reference)) / np.max(np.abs(reference)))


def budget(solution) -> float:
    """The componentwise backward error a tree elimination of ``solution``'s circuit may reach: the rounding of
    the elimination (conftest.tree_backward_error_budget) and, on the compiled path, its own element values."""
    data = COMPILED_DATA if solution.metadata.get("backend") == "compiled" else 0.0
    return tree_backward_error_budget(solution.circuit) + data


def assert_within_forward_bounds(solution, reference, reference_budget=None, samples=True, label=""):
    """``solution``, a tree elimination, is backward stable (its componentwise backward error within
    :func:`budget`), and it and ``reference`` (the same circuit by another solver) agree, per frequency, within
    the sum of their forward error bounds (conftest.forward_error_bound): the budget's for ``solution``; for the
    reference its own budget, or, with ``reference_budget=None``, the rigorous bound from its own residual (the
    sparse LU, whose componentwise backward error is not bounded a priori).  The compiled path forms pressures as
    increments, so its KCL rows are measured on the wider scale that allows for (conftest._equations: 46 ε on the
    narrow scale, 0.8 ε on this one, on a random tree's single 22 cm cell at 24 Hz).  Measured: backward errors ≤ 1.6 ε
    against budgets of 6–8 ε (+ COMPILED_DATA); differences 200–7000 times below the bound, which takes the
    worst alignment of every row's rounding (Skeel's condition grows like the cells of a path, the errors of
    independent roundings like its square root at most)."""
    eta, increments = budget(solution), solution.metadata.get("backend") == "compiled"
    omega = backward_error(solution, increments)
    assert np.all(omega <= eta), (label, omega / EPS, eta / EPS)
    p_bound, q_bound = forward_error_bound(solution, eta, increments)
    p_ref, q_ref = forward_error_bound(reference, reference_budget)
    p_bound, q_bound = p_bound + p_ref, q_bound + q_ref
    dp = np.max(np.abs(solution.pressure_nodes - reference.pressure_nodes), axis=1)
    dq = np.max(np.abs(solution.branch_flow - reference.branch_flow), axis=1)
    assert np.all(dp <= p_bound), (label, dp, p_bound)
    assert np.all(dq <= q_bound), (label, dq, q_bound)
    if samples:  # formed from (P, Q) on each side, the compiled one with its own cell admittances
        data = COMPILED_DATA if solution.metadata.get("backend") == "compiled" else 0.0
        bound = 2 * flow_sample_bound(solution, p_bound, q_bound, data)  # each side's forming rounds
        ds = np.max(np.abs(solution.flow_samples - reference.flow_samples), axis=1, initial=0.0)
        assert np.all(ds <= bound), (label, ds, bound)


def impedance_bound(full) -> np.ndarray:
    """The bound on the error of Z_in (conftest.input_impedance_bound) of a tree elimination within its budget,
    from its full solution ``full`` (the bound depends on the solution to first order only, so a solve of the same
    circuit that keeps only Z_in has the same)."""
    compiled = full.metadata.get("backend") == "compiled"
    p_bound, q_bound = forward_error_bound(full, budget(full), compiled)
    return input_impedance_bound(full, p_bound, q_bound, COMPILED_DATA if compiled else 0.0)


def assert_impedances_within_bounds(mine, theirs, full_mine, full_theirs):
    """Z_in of two tree eliminations agree within the sum of their bounds (:func:`impedance_bound`)."""
    difference = np.abs(mine.input_impedance() - theirs.input_impedance())
    bound = impedance_bound(full_mine) + impedance_bound(full_theirs)
    assert np.all(difference <= bound), (difference, bound)


def test_the_compiled_path_is_the_default_and_the_switch_turns_it_off(monkeypatch):
    network = lineanalog.examples.load("bifurcation")
    expected = "compiled" if compiled_available() else "numpy"
    assert lineanalog.solve(network).metadata["backend"] == expected
    monkeypatch.setenv("LINEANALOG_NO_NUMBA", "1")
    assert not compiled_available()
    assert lineanalog.solve(network).metadata["backend"] == "numpy"
    with pytest.raises(SolveError, match="numba"):
        lineanalog.solve(network, backend="compiled")


def bundled_f(network):
    """A handful of the netlist's own frequencies, 0 Hz included where the netlist has it."""
    return np.sort(network.frequencies)[:: max(1, network.frequencies.size // 6)]


@pytest.mark.parametrize("name", lineanalog.examples.names())
def test_tree_solvers_equal_the_general_solver_on_every_bundled_network(name):
    network = lineanalog.examples.load(name)
    f = bundled_f(network)
    sparse = lineanalog.solve(network, f=f, solver="sparse")
    if not network.is_tree():  # a loop: the general solver and the loop method, which must satisfy the circuit laws
        # 10 × check_invariants' default 1e-12 (conftest: a few hundred roundings an unknown) for the sparse LU and
        # the chords' Schur complement on loops; a margin, not derived further
        check_invariants(sparse, rtol=1e-11)
        check_invariants(lineanalog.solve(network, f=f, solver="loops", circuit=sparse.circuit), rtol=1e-11)  # same
        with pytest.raises(SolveError, match="loops"):
            lineanalog.solve(network, f=f, solver="tree", circuit=sparse.circuit)
        return
    if network.source.mean_flow:  # non-reciprocal branches: the numpy tree only, checked against the mean-flow
        # equations as it solves (lineanalog.frequency.mean_flow.backward_error within the tree budget); the two
        # stable solves of one circuit then agree to 1e-11 of the largest (test_accuracy's bound; here 2e-15)
        tree = lineanalog.solve(network, f=f, solver="tree", circuit=sparse.circuit)
        assert tree.metadata["backend"] == "numpy" and "mean_flow" in tree.metadata
        assert relative_to_largest(tree.pressure_nodes, sparse.pressure_nodes) < 1e-11
        assert relative_to_largest(tree.branch_flow, sparse.branch_flow) < 1e-11
        return
    for backend in ("numpy", "compiled") if compiled_available() else ("numpy",):
        tree = lineanalog.solve(network, f=f, solver="tree", circuit=sparse.circuit, backend=backend)
        assert tree.metadata["backend"] == backend
        # within the tree path's budget and the sparse LU's residual bound (assert_within_forward_bounds): at a
        # resonance of a lossless network the bound grows with the condition, where no two solvers need agree
        assert_within_forward_bounds(tree, sparse, label=backend)


@needs_numba
@pytest.mark.parametrize("shape", ["T", "pi", "gamma", "exact"])
def test_compiled_equals_numpy_for_every_cell_shape_and_loss_model(shape):
    """Affine cells are formed inside the kernel, others (Womersley, viscoelastic walls, exact cells) come from
    tables; both routes must give the numpy path's answer."""
    for name in ("dog-aorta-fig6", "stergiopulos1992-55", "boileau2015-aortic-bifurcation", "uniform-open"):
        network = lineanalog.examples.load(name)
        f = bundled_f(network)
        numpy_path = lineanalog.solve(network, f=f, shape=shape, backend="numpy")
        compiled = lineanalog.solve(network, f=f, shape=shape, backend="compiled", circuit=numpy_path.circuit)
        # two eliminations, each within its budget (the kernel's exact power-of-two rescaling and its
        # z = R + jωL per branch round differently in the last place): the sum of their forward bounds
        assert_within_forward_bounds(compiled, numpy_path, budget(numpy_path), label=name)


@needs_numba
def test_a_cold_cache_sends_a_small_job_to_the_numpy_path_and_says_so_once(monkeypatch):
    """With the kernels not compiled for this machine (issue 24, the first run on a fresh install), a job the numpy
    path does within COLD_SECONDS takes it, the notice is shown once however many solves, and its numbers are the
    compiled path's within the two eliminations' forward bounds; a job above COLD_SECONDS still compiles, and one
    below START_SECONDS takes the numpy path without a word, as on a warm cache."""
    import io

    from lineanalog import compiled
    from lineanalog.frequency import solver

    network = lineanalog.examples.load("stergiopulos1992-55")  # Womersley: the compiled path's own φ too
    f = bundled_f(network)
    warm = lineanalog.solve(network, f=f)
    assert warm.metadata["backend"] == "compiled"  # the kernels are loaded in this process: as before
    stream = io.StringIO()
    for key, value in (("stream", stream), ("cold", False)):
        monkeypatch.setitem(compiled._ANNOUNCE, key, value)
    monkeypatch.setattr(solver, "_frequency_kernels_loaded", lambda: False)
    monkeypatch.setattr(solver, "kernels_built", lambda *families: False)
    seconds = [0.5 * (compiled.START_SECONDS + compiled.COLD_SECONDS)]
    monkeypatch.setattr(solver, "_numpy_seconds", lambda *args, **kwargs: seconds[0])
    cold = lineanalog.solve(network, f=f, circuit=warm.circuit)
    assert cold.metadata["backend"] == "numpy"
    assert lineanalog.solve(network, f=f, circuit=warm.circuit).metadata["backend"] == "numpy"
    assert stream.getvalue().count("lineanalog compile") == 1, stream.getvalue()
    assert "not built for this machine yet" in stream.getvalue()
    assert_within_forward_bounds(cold, warm, budget(warm), label="cold route")
    seconds[0] = 2 * compiled.COLD_SECONDS
    assert lineanalog.solve(network, f=f, circuit=warm.circuit).metadata["backend"] == "compiled"
    seconds[0] = 0.5 * compiled.START_SECONDS
    monkeypatch.setitem(compiled._ANNOUNCE, "cold", False)
    assert lineanalog.solve(network, f=f, circuit=warm.circuit).metadata["backend"] == "numpy"
    assert stream.getvalue().count("lineanalog compile") == 1, stream.getvalue()
    # a library call (nothing announced: not the command line) compiles as it always did, without a word
    seconds[0] = 0.5 * (compiled.START_SECONDS + compiled.COLD_SECONDS)
    monkeypatch.setitem(compiled._ANNOUNCE, "stream", None)
    monkeypatch.setitem(compiled._ANNOUNCE, "cold", False)
    assert lineanalog.solve(network, f=f, circuit=warm.circuit).metadata["backend"] == "compiled"
    assert not compiled._ANNOUNCE["cold"]


def _circuits_of_every_kind():
    """Circuits of every bundled network, with T and exact cells, and a hardware analogue with a leaky
    (Voigt) wall: each kind of cell the compiled path forms in its own way."""
    from lineanalog.circuit import analogue

    for name in lineanalog.examples.names():
        network = lineanalog.examples.load(name)
        for shape in ("T", "exact"):
            yield name, build_circuit(network, float(np.max(network.frequencies)), shape=shape, warn_cutoff=False)
    bifurcation = analogue.with_womersley(lineanalog.examples.load("bifurcation"), 3.5e-3)
    voigt = dataclasses.replace(bifurcation, vessels=[
        dataclasses.replace(v, wall="voigt", wall_parameters={"relaxation_time": 0.01}) if i % 2 else v
        for i, v in enumerate(bifurcation.vessels)], check_on_init=False)
    for network in (bifurcation, voigt):
        yield "analogue", analogue.analogue_circuit(network, 3.0, cells=5)


def test_cell_kinds_are_the_closed_forms_of_cell_impedances():
    """The compiled path forms Z_k and Y_k itself where Circuit.cell_kinds says they follow a closed form (the
    analogue circuit, whose fixed values override cell_impedances, has its own kinds).  The forms must be what
    cell_impedances computes, at ω = 0 too; and cell_impedances of some cells, which the compiled path asks for
    the rest, must be exactly those cells' values."""
    from lineanalog.circuit.cells import womersley_cell_areas, womersley_viscous_factor

    omega = 2 * np.pi * np.array([0.0, 0.7, 3.0, 25.0])
    seen = set()
    for name, circuit in _circuits_of_every_kind():
        series, shunt = circuit.cell_impedances(omega)
        some = np.random.default_rng(5).permutation(circuit.n_cells)[: max(1, circuit.n_cells // 3)]
        some = np.concatenate([some, some[:3], some[:1]])  # cells asked for twice (two flow sites in one cell)
        for part, whole in zip(circuit.cell_impedances(omega, some), (series, shunt)):  # only the cells asked for
            # the whole and the part may take different evaluations of Womersley's φ (compiled once the numpy
            # one would take 0.3 s, lineanalog.compiled.compiled_module; the tree under the default rule has
            # enough cells for the whole to cross that and not the third asked for), which agree within
            # WOMERSLEY_AGREEMENT of |w| ≥ |φ|, and R_k φ + jωL_k rounds 4 times more; a wrong cell is off by
            # O(1).  (3e-15 had been derived from the 1.5e-15 measured here, without the other platforms' room.)
            np.testing.assert_allclose(part, whole[:, some], rtol=WOMERSLEY_AGREEMENT + 4 * EPS, atol=0,
                                       err_msg=name)
        kinds = circuit.cell_kinds()
        jw = 1j * omega[:, None]
        affine = kinds.series_affine
        # R_k + jωL_k and jωC_k of the same cell values: a product and a sum, an ulp of each part, 4ε of |z|
        # (observed exact; 1e-14 had been stated)
        np.testing.assert_allclose(series[:, affine], circuit.cell_resistance[affine] + jw * circuit.cell_inertance[
            affine], rtol=4 * EPS, atol=0, err_msg=name)
        np.testing.assert_allclose(shunt[:, kinds.shunt_affine], jw * circuit.cell_compliance[kinds.shunt_affine],
                                   rtol=4 * EPS, atol=0, err_msg=name)
        for vessel_index in np.unique(circuit.cell_vessel[kinds.womersley]):
            vessel = circuit.network.vessels[vessel_index]
            cells = np.flatnonzero(kinds.womersley & (circuit.cell_vessel == vessel_index))
            phi = womersley_viscous_factor(omega, womersley_cell_areas(circuit, cells, vessel.density),
                                           vessel.density, vessel.viscosity)
            # φ by possibly another evaluation (as above): WOMERSLEY_AGREEMENT and 4 roundings (observed exact;
            # 1e-14 had been stated)
            np.testing.assert_allclose(series[:, cells], jw * circuit.cell_inertance[cells]
                                       + circuit.cell_resistance[cells] * phi, rtol=WOMERSLEY_AGREEMENT + 4 * EPS,
                                       atol=0, err_msg=name)
        seen.update(kind for kind, mask in (("affine", affine), ("womersley", kinds.womersley),
                                            ("tabulated", kinds.tabulated)) if mask.any())
    assert seen == {"affine", "womersley", "tabulated"}  # every route was checked


@settings(max_examples=30, deadline=None)
@given(random_tree(), st.lists(st.floats(0.1, 25), min_size=1, max_size=18))
def test_random_trees_three_solvers_agree(body, f):
    if body is None:
        return
    network = random_network(body)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CutoffWarning)  # coarse random cells: the solvers, not accuracy, are tested
        numpy_path = lineanalog.solve(network, f=f, solver="tree", backend="numpy")
        sparse = lineanalog.solve(network, f=f, solver="sparse", circuit=numpy_path.circuit)
        compiled = (lineanalog.solve(network, f=f, solver="tree", backend="compiled", circuit=numpy_path.circuit)
                    if compiled_available() else None)
    # near a resonance of a lossless tree every solver amplifies rounding alike (condition numbers up to ~1e6 on
    # these random trees): the forward bounds follow each tree's condition at each frequency
    assert_within_forward_bounds(numpy_path, sparse, label="numpy")
    if compiled is not None:
        assert_within_forward_bounds(compiled, numpy_path, budget(numpy_path), label="compiled")


@pytest.mark.skipif(not EXTENDED, reason="np.longdouble is not extended precision on this platform")
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("end", ["matched", "open"])
@pytest.mark.parametrize("cells", [100, 100_000])
def test_accuracy_against_extended_precision(backend, end, cells):
    """Every node within 1e-12 of the largest value of the extended-precision solve, 0.1 Hz to 10 Hz.  (The
    nodal 1/(jωL) form misses this by orders of magnitude on the same ladders: test_accuracy.py.)"""
    network = ladder(end, cells)
    circuit = build_circuit(network, 10.0)
    f = [0.1, 1.0, 10.0]
    p_ref, q_ref = solve_tree(circuit, assemble(circuit, f), dtype=np.clongdouble)
    solution = lineanalog.solve(network, f=f, circuit=circuit, backend=backend)
    # measured at 1e5 cells over the three frequencies: 3.2e-14 (compiled) and 5.3e-14 (numpy), matched end;
    # 3.4e-14 both, open end.  The bound leaves the growth with N (about √N ε) a factor of 30
    assert relative_to_largest(solution.pressure_nodes, p_ref) < 1e-12
    assert relative_to_largest(solution.branch_flow, q_ref) < 1e-12


def parallel_loop(end, n, areas):
    """"a" (in -> j) and "c" (k -> out), 30 cm each, joined by parallel 40 cm vessels "b1", "b2" … of the given
    areas; n T cells in every vessel, a termination of kind ``end`` at "out"."""
    cells = {"cells": n}
    parallel = [vessel_table(f"b{i}", "j", "k", 40, area, discretisation=cells) for i, area in enumerate(areas, 1)]
    return (discretisation_table(shape="T", cells_per_wavelength=20)
            + vessel_table("a", "in", "j", 30, discretisation=cells) + "".join(parallel)
            + vessel_table("c", "k", "out", 30, discretisation=cells)
            + termination_table("out", end) + source_table("in"))


@pytest.mark.skipif(not EXTENDED, reason="np.longdouble is not extended precision on this platform")
@pytest.mark.parametrize("end", ["matched", "open"])
def test_loops_against_extended_precision(end):
    """A loop of two identical parallel vessels carries what one vessel of twice the area carries (series
    impedance halved, shunt admittance doubled, cell by cell), so the looped network's sparse solve is checked
    against the extended-precision tree solve of the equivalent tree: within 1e-10 of the largest, 0.1 Hz."""
    n = 6000
    looped = netlist(parallel_loop(end, n, [0.5, 0.5]), frequencies="[0.1, 2]")
    single = netlist(parallel_loop(end, n, [1.0]), frequencies="[0.1, 2]")
    assert not looped.is_tree()
    reference_circuit = build_circuit(single)
    p_ref, _ = solve_tree(reference_circuit, assemble(reference_circuit, single.frequencies), dtype=np.clongdouble)
    for solver in ("loops", "sparse"):  # the loop method (auto's choice) and the sparse LU
        solution = lineanalog.solve(looped, solver=solver)
        assert solution.solver == solver
        for vessel in ("a", "b1", "c"):
            _, p = solution.pressure_profile(vessel)
            ref = p_ref[:, reference_circuit.layout(vessel).pressure_nodes]
            error = float(np.max(np.abs(p - ref)) / np.max(np.abs(p_ref)))
            # measured 1e-13 (the cell values round differently at area 0.5)
            assert error < 1e-10, (solver, vessel, error)


@pytest.mark.parametrize("backend", BACKENDS)
def test_chunked_and_unchunked_solves_agree_bit_for_bit(backend):
    network = lineanalog.examples.load("dog-aorta-fig6")
    f = np.linspace(0.0, 20.0, 53)
    whole = lineanalog.solve(network, f=f, chunk_size=10_000, backend=backend)
    for chunk in (1, 7, 16, 17):
        chunked = lineanalog.solve(network, f=f, chunk_size=chunk, backend=backend, circuit=whole.circuit)
        if backend == "compiled":
            # bit for bit: frequencies are independent and the arithmetic of every frequency (one SIMD lane) is
            # the same whatever block it falls in
            np.testing.assert_array_equal(whole.pressure_nodes, chunked.pressure_nodes)
            np.testing.assert_array_equal(whole.flow_samples, chunked.flow_samples)
        else:
            # to rounding: numpy's SIMD loops (with fused multiply-adds) and their scalar tails round differently
            # in the last bit, and where an array's tail falls depends on the chunk length; each solve within its
            # budget, the two within their forward bounds
            assert_within_forward_bounds(chunked, whole, budget(whole), label=chunk)


def test_default_chunks_bound_the_tables_and_bad_chunk_sizes_are_refused():
    """An affine network needs no per-cell tables (only its terminations'), so the compiled path solves it in one
    chunk at any usual number of frequencies; bad sizes are refused."""
    from lineanalog.frequency.compiled_tree import tree_plan
    from lineanalog.frequency.solver import chunk_length

    affine = lineanalog.examples.load("dog-aorta-fig6")
    circuit = build_circuit(affine)
    # its tables have 13 columns in the estimate of a row (terminations, source, 8 spare): 16 MiB hold 80 000 rows
    assert chunk_length(circuit, tree_plan(circuit), 50_000) == 50_000
    # the numpy path: 512, or what keeps 16 complex values per node and branch within 256 MiB (here 1265 nodes)
    per_frequency = 16 * 16 * (circuit.n_nodes + circuit.n_branches)
    assert chunk_length(circuit, None, 50_000) == min(512, (256 << 20) // per_frequency) == 414
    for bad in (0, -3, 2.5):
        with pytest.raises(ValueError, match="chunk_size"):
            lineanalog.solve(affine, chunk_size=bad)


@needs_numba
def test_default_chunks_hold_whole_blocks_of_lanes_and_at_least_two(monkeypatch):
    """A chunk of the compiled path is a whole number of blocks of LANES frequencies, and at least MIN_CHUNK (two
    blocks, one per core) whatever the budget: at 1e5 cells the 55-artery tree had gone in chunks of 11 (16 lanes
    for 11 frequencies, one thread), 1.3× slower."""
    from lineanalog.frequency import compiled_tree, kernels
    from lineanalog.frequency.compiled_tree import fused_plan, tree_plan

    network = lineanalog.examples.load("stergiopulos1992-55")
    circuit = build_circuit(network)
    plan = tree_plan(circuit)
    series = 0 if fused_plan(circuit, plan) else plan.z_extra.shape[0]  # (the fused kernels tabulate none)
    row = 16 * (plan.ky + series + 4 * len(network.terminations) + 8)  # bytes per frequency
    monkeypatch.setattr(compiled_tree, "CHUNK_BYTES", 50 * row)
    assert compiled_tree.chunk_length(circuit, plan, 1000) == 48 == 3 * kernels.LANES
    monkeypatch.setattr(compiled_tree, "CHUNK_BYTES", row)
    assert compiled_tree.chunk_length(circuit, plan, 1000) == compiled_tree.MIN_CHUNK == 2 * kernels.LANES
    assert compiled_tree.chunk_length(circuit, plan, 20) == 20  # fewer than that: one chunk


@needs_numba
def test_default_chunks_keep_a_womersley_solve_within_the_chunk_memory(monkeypatch):
    """Womersley cells are tabulated per frequency (eight complex values per cell at the peak of their
    evaluation), so the default chunk must bound the memory of a long sweep: measured with tracemalloc, with the
    budget lowered to 2 MiB so that the tables of 4096 frequencies (about 170 MB unchunked) need many chunks.
    Bound: the budget × 1.5 (the estimate of the peak per cell is measured, not exact) plus 200 B per frequency
    for the outputs and frequency arrays; unchunked, the same solve must exceed ten budgets (the check can fail).
    By the tabulated path (input only is solved by the fused kernel otherwise, which makes no such table: it
    stays below ten budgets even unchunked, checked last)."""
    from lineanalog.frequency import compiled_tree

    network = lineanalog.examples.load("stergiopulos1992-55")
    circuit = build_circuit(network)
    f = np.linspace(0.1, 10.0, 4096)
    monkeypatch.setattr(compiled_tree, "CHUNK_BYTES", 2 * 2**20)
    monkeypatch.setattr(compiled_tree, "FUSED_WOMERSLEY", False)

    def peak(**options):
        lineanalog.solve(network, f=f, circuit=circuit, outputs="input", **options)
        tracemalloc.start()
        try:
            lineanalog.solve(network, f=f, circuit=circuit, outputs="input", **options)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    assert peak() < 1.5 * compiled_tree.CHUNK_BYTES + 200 * f.size
    assert peak(chunk_size=f.size) > 10 * compiled_tree.CHUNK_BYTES
    monkeypatch.setattr(compiled_tree, "FUSED_WOMERSLEY", True)
    assert peak(chunk_size=f.size) < 10 * compiled_tree.CHUNK_BYTES


@pytest.mark.parametrize("backend", BACKENDS)
def test_sites_and_input_impedance_equal_the_full_solution(backend):
    network = lineanalog.examples.load("stergiopulos1992-55")
    f = bundled_f(network)
    full = lineanalog.solve(network, f=f, backend=backend)
    vessel = network.vessels[3]
    sites = [vessel.distal, (vessel.name, 0.37 * vessel.length), (network.vessels[0].name, 0.0)]
    probes = lineanalog.solve(network, f=f, outputs=sites, backend=backend, circuit=full.circuit)
    only_input = lineanalog.solve(network, f=f, outputs="input", backend=backend, circuit=full.circuit)
    # The same elimination, its steps grouped and its values gathered in another order.  Each step of the forward
    # sweep (Z of a subtree, one branch further) and of the back substitution (P_k = P_p + P_p τ, Q = P_p w) is a
    # complex product and a sum, 4ε of its result; relative errors add along a chain.  So Z_in and the source flow
    # differ by at most 2 · 4ε times the deepest path in branches (953 here), and a site's P and Q by 2 · 4ε times
    # the branches from the source to it (71 here; one more step for Q, one interpolation).  Measured ≤ 1.1ε
    # throughout (1e-13 and 1e-12 had been set).
    counts = np.bincount(full.circuit.branch_vessel, minlength=len(network.vessels))

    def branches_to(node):
        return int(sum(counts[network.vessel_names.index(v)] for v in network.path_to(node)))

    sweep = 8 * EPS * max(branches_to(node) for node in network.terminations)
    back = 8 * EPS * (branches_to(vessel.distal) + 2)
    for result in (probes, only_input):
        np.testing.assert_allclose(result.input_impedance(), full.input_impedance(), rtol=sweep)
        np.testing.assert_allclose(result.source_flow(), full.source_flow(), rtol=sweep)
    np.testing.assert_allclose(probes.node_pressure(vessel.distal), full.node_pressure(vessel.distal), rtol=back)
    s = 0.37 * vessel.length
    np.testing.assert_allclose(probes.pressure(vessel.name, s), full.pressure(vessel.name, s), rtol=back)
    np.testing.assert_allclose(probes.flow(vessel.name, s), full.flow(vessel.name, s), rtol=back)
    np.testing.assert_allclose(probes.flow(network.vessels[0].name, 0.0), full.source_flow(), rtol=sweep)
    with pytest.raises(KeyError, match="not among the sites"):
        only_input.node_pressure(vessel.distal)
    with pytest.raises(ValueError, match="unknown vessel"):
        lineanalog.solve(network, f=f, outputs=[("nowhere", 0.0)])


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("shape", ["pi", "gamma"])
def test_flow_sites_in_one_cell_of_a_viscoelastic_vessel_equal_the_full_solution(backend, shape):
    """With π and Γ cells a flow site takes a share of its cell's shunt current; sites in the same cell of a Voigt
    vessel ask for that cell's shunt twice (found in review: the second copy had kept the lossless value)."""
    from lineanalog.circuit import analogue

    base = analogue.with_womersley(lineanalog.examples.load("bifurcation"), 3.5e-3)
    network = dataclasses.replace(base, vessels=[dataclasses.replace(v, wall="voigt",
                                                                     wall_parameters={"relaxation_time": 0.01})
                                                 for v in base.vessels], check_on_init=False)
    f = np.array([0.5, 3.0, 10.0])
    full = lineanalog.solve(network, f=f, shape=shape, backend=backend)
    vessel = network.vessels[0]
    edges = full.circuit.layout(vessel.name).flow_positions
    inside = [edges[-2] + w * (edges[-1] - edges[-2]) for w in (0.2, 0.5, 0.9)]  # three sites, one cell
    probes = lineanalog.solve(network, f=f, shape=shape, outputs=[(vessel.name, s) for s in inside],
                              backend=backend, circuit=full.circuit)
    for s in inside:  # 1e-12: the same solve, the site's share of the shunt current added in another order
        np.testing.assert_allclose(probes.flow(vessel.name, s), full.flow(vessel.name, s), rtol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_terminations_replaced_in_the_dict_or_changed_in_place_are_used_by_the_next_solve(backend):
    """What the solver makes of the terminations once (nodes, columns, Windkessel constants) is kept per circuit
    for the same termination objects, and only when they are frozen dataclasses: a Windkessel replaced in the
    network's dict, and a user's mutable termination changed in place, must both be seen by the next solve."""
    from lineanalog.model.boundary import Termination, Windkessel

    class Leak(Termination):  # not a dataclass: its value can change in place
        kind = "leak"

        def __init__(self, resistance):
            self.resistance = resistance

        def admittance(self, omega, end_admittance):
            return np.full(np.shape(omega), 1.0 / self.resistance, dtype=complex)

    network = lineanalog.examples.load("stergiopulos1992-55")
    f = np.linspace(0.0, 20.0, 64)
    first = lineanalog.solve(network, f=f, backend=backend)
    windkessel, leaky = [node for node, t in network.terminations.items() if type(t) is Windkessel][:2]
    old = network.terminations[windkessel]
    network.terminations[windkessel] = Windkessel(old.r1 * 3, old.r2 / 2, old.compliance * 5)
    leak = Leak(1e9)
    network.terminations[leaky] = leak
    second = lineanalog.solve(network, f=f, backend=backend, circuit=first.circuit)
    leak.resistance = 1e7
    third = lineanalog.solve(network, f=f, backend=backend, circuit=first.circuit)
    fresh = lineanalog.solve(network, f=f, backend=backend, circuit=build_circuit(network, 20.0))
    # the same circuit and method, a kept setup against one made afresh: each within its budget, the two within
    # their forward bounds
    assert_within_forward_bounds(third, fresh, budget(fresh))
    # each change must matter for the check to mean anything (1e-3: orders of magnitude above rounding)
    assert relative_to_largest(second.pressure_nodes, first.pressure_nodes) > 1e-3
    assert relative_to_largest(third.pressure_nodes, second.pressure_nodes) > 1e-3


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_termination_changed_after_a_solve_is_used_by_the_next(backend):
    """The compiled path keeps per circuit where the terminations are (found in review: it had kept the
    terminations themselves, so a changed one was ignored).  Changed in place or by a new network, the next
    solve of the same circuit must use it, as a fresh circuit would."""
    from lineanalog.model.boundary import Resistance

    network = lineanalog.examples.load("bifurcation")
    f = bundled_f(network)
    circuit = lineanalog.solve(network, f=f, backend=backend).circuit
    node = next(iter(network.terminations))
    changed = dict(network.terminations, **{node: Resistance(1e9)})
    circuit.network = dataclasses.replace(network, terminations=changed, check_on_init=False)
    again = lineanalog.solve(circuit.network, f=f, backend=backend, circuit=circuit)
    fresh = lineanalog.solve(circuit.network, f=f, backend="numpy")
    # the same circuit, solved by the compiled (or numpy) and the numpy elimination: within their forward bounds
    assert_within_forward_bounds(again, fresh, budget(fresh))
    # the change must matter for the check above to mean anything: a 1e9 Pa·s/m³ end moves P by far more than
    # rounding (1e-3 of the largest is a margin of orders of magnitude)
    assert relative_to_largest(again.pressure_nodes, lineanalog.solve(network, f=f).pressure_nodes) > 1e-3


@needs_numba
def test_input_impedance_mode_makes_no_frequency_by_node_array():
    network = ladder("matched", 20_000)
    circuit = build_circuit(network, 10.0)
    f = np.linspace(0.1, 10.0, 1024)
    lineanalog.solve(network, f=f[:16], circuit=circuit, outputs="input")  # plan and kernels loaded
    tracemalloc.start()
    probes = lineanalog.solve(network, f=f, circuit=circuit, outputs=["out"])
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    full_pressures = f.size * circuit.n_nodes * 16
    # the kernel's scratch is (nodes × 16 lanes × 2 threads) whatever the number of frequencies: 1/16 here
    assert peak < 0.1 * full_pressures, (peak, full_pressures)
    assert probes.node_pressure("out").shape == f.shape


@pytest.mark.parametrize("backend", BACKENDS)
def test_reused_output_arrays_give_the_same_solution(backend):
    network = lineanalog.examples.load("bifurcation")
    first = lineanalog.solve(network, backend=backend)
    kept = first.pressure_nodes.copy()
    again = lineanalog.solve(network, backend=backend, circuit=first.circuit, out=first)
    assert again.pressure_nodes is first.pressure_nodes
    np.testing.assert_array_equal(again.pressure_nodes, kept)
    with pytest.raises(ValueError, match="same circuit"):
        lineanalog.solve(network, f=[1.0], circuit=first.circuit, out=first)


@pytest.mark.parametrize("backend", BACKENDS)
def test_steady_degeneracies_are_named_on_both_paths(backend):
    """ω = 0 goes through the kernel too; the cases it declines are redone and named by the numpy path."""
    body = Y_JUNCTION
    with pytest.raises(SolveError, match="indeterminate"):
        lineanalog.solve(netlist(body.format(kind='"open"'), frequencies="[0, 1]"), backend=backend)
    # one open end through an inviscid vessel: a short at 0 Hz, P = 0 on that side and the flow all goes there
    network = netlist(body.format(kind='"resistance"\nresistance = 4000'), frequencies="[0, 1, 3]")
    solution = lineanalog.solve(network, backend=backend)
    check_invariants(solution)
    assert np.all(solution.pressure_nodes[0] == 0)
    np.testing.assert_allclose(solution.flow("b", 0.05)[0], 1e-6, rtol=1e-12)  # 1 ml/s default amplitude, SI
    moved = dataclasses.replace(network, source=Source(node="y", kind="flow"), check_on_init=False)
    check_invariants(lineanalog.solve(moved, backend=backend))
    # a matched pressure source on an inviscid vessel with a leaking wall: Z0 = 0 at 0 Hz (found in review: the
    # solution had been NaN at 0 Hz on both paths, with no error)
    leaking = netlist(vessel_table("a", "in", "out", losses={"wall": "conductance", "conductance_per_length": 1e-6})
                      + termination_table("out", "resistance", resistance=3000)
                      + source_table("in", "pressure", impedance="matched"), frequencies="[0, 1]")
    with pytest.raises(SolveError, match="matched source impedance at node 'in' is zero at 0 Hz"):
        lineanalog.solve(leaking, backend=backend)


@pytest.mark.parametrize("outputs", ["all", "input"])
def test_a_source_moved_after_a_solve_is_used_by_the_next(outputs):
    """The compiled path's plan is ordered from the source node; moving the source on a kept circuit must give a
    plan from the new one (found in review: the old plan gave Z_in 4e16 times too large every node, 36 % off
    for the input impedance alone)."""
    network = netlist(Y_JUNCTION.format(kind='"resistance"\nresistance = 4000'), frequencies="[0.5, 2, 7]")
    circuit = lineanalog.solve(network).circuit
    circuit.network = dataclasses.replace(network, source=Source(node="j", kind="flow"), check_on_init=False)
    kept = lineanalog.solve(circuit.network, circuit=circuit, outputs=outputs)
    fresh = lineanalog.solve(circuit.network, backend="numpy", outputs=outputs)
    # two eliminations of the same circuit, within the sum of their bounds on Z_in (about 1e-13 of |Z_in|); the
    # stale plan is off by far more
    assert_impedances_within_bounds(kept, fresh, lineanalog.solve(circuit.network, circuit=circuit),
                                    lineanalog.solve(circuit.network, backend="numpy", circuit=fresh.circuit))


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_steady_check_follows_terminations_changed_after_a_passing_solve(backend):
    """The compiled path checks 0 Hz once per circuit and termination objects (a lossless ladder of 1e5 cells
    had spent 100 ms a solve on it); a solve of the same circuit after its terminations changed must check
    again: here a resistance at y becomes an open end, which with the open end at x makes the steady flow
    indeterminate."""
    network = netlist(Y_JUNCTION.format(kind='"resistance"\nresistance = 4000'), frequencies="[0, 1, 3]")
    circuit = lineanalog.solve(network, backend=backend).circuit
    lineanalog.solve(network, backend=backend, circuit=circuit)  # passes again, now from the kept check
    circuit.network = dataclasses.replace(network, terminations={**network.terminations, "y": Open()},
                                          check_on_init=False)
    with pytest.raises(SolveError, match="indeterminate"):
        lineanalog.solve(circuit.network, backend=backend, circuit=circuit)
    circuit.network = network  # and back: the first terminations pass
    check_invariants(lineanalog.solve(network, backend=backend, circuit=circuit))


@needs_numba
def test_solves_in_several_threads_at_once_do_not_disturb_each_other():
    """The kernels release the GIL, so solves in different threads overlap; each must get its own scratch (a kept
    scratch shared between threads had made 5 of 20 such solves wrong, found in review).  Two networks of the same
    size but different element values, solved alternately in two threads, must give exactly their serial results."""
    from concurrent.futures import ThreadPoolExecutor

    networks = [ladder("matched", 4000), ladder("closed", 4000)]
    f = np.linspace(0.1, 10.0, 64)
    circuits = [build_circuit(n, 10.0) for n in networks]
    assert circuits[0].n_nodes == circuits[1].n_nodes  # the same shape: a kept scratch would be shared
    serial = [lineanalog.solve(n, f=f, circuit=c).pressure_nodes for n, c in zip(networks, circuits)]

    def run(i):
        return [lineanalog.solve(networks[i], f=f, circuit=circuits[i]).pressure_nodes for _ in range(8)]

    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(run, [0, 1]))
    for i in (0, 1):
        for p in results[i]:
            np.testing.assert_array_equal(p, serial[i])


@needs_numba
def test_streamed_outputs_equal_cached_ones_bit_for_bit(monkeypatch):
    """Large outputs are written with non-temporal stores; they must hold exactly what ordinary stores write.
    The size threshold is lowered so that a small ladder and the bundled bifurcation (non-consecutive node
    numbers, so many short runs per tile) take that path."""
    from lineanalog.frequency import kernels

    f = np.linspace(0.0, 10.0, 37)  # 0 Hz included: the frequencies the kernel declines are redone outside it
    for network in (ladder("matched", 300), lineanalog.examples.load("bifurcation")):
        cached = lineanalog.solve(network, f=f, backend="compiled")
        with monkeypatch.context() as patch:
            patch.setattr(kernels, "STREAM_BYTES", 0)
            streamed = lineanalog.solve(network, f=f, backend="compiled", circuit=cached.circuit)
        np.testing.assert_array_equal(streamed.pressure_nodes, cached.pressure_nodes)
        np.testing.assert_array_equal(streamed.branch_flow, cached.branch_flow)
        np.testing.assert_array_equal(streamed.flow_samples, cached.flow_samples)


@needs_numba
def test_the_kernels_multiply_add_rounds_once():
    """The steps along a run are fused multiply-adds (kernels._fma, LLVM's llvm.fma) where numba targets a CPU with
    FMA: one rounding, fixed whatever the code around it.  With a = 1 + 2⁻³⁰, b = 1 − 2⁻³⁰, c = −1 the exact
    a b + c is −2⁻⁶⁰, and a product rounded first gives 1 and the sum 0, so an unfused form fails this, inside a
    lane loop as the kernels use it; llvm.fmuladd would pass it on this machine, so the compiled code is read too
    (found in review).  Elsewhere (NUMBA_CPU_NAME=generic) it must be the product and the sum."""
    import numba as nb

    from lineanalog.frequency import kernels

    @nb.njit
    def fused_lanes(a, b, c, out):
        for i in range(a.size):
            out[i] = kernels._fma(a[i], b[i], c[i])

    lanes = kernels.LANES
    a = np.full(lanes, 1.0 + 2.0**-30)
    b = np.full(lanes, 1.0 - 2.0**-30)
    c = np.full(lanes, -1.0)
    out = np.empty(lanes)
    fused_lanes(a, b, c, out)
    assert a[0] * b[0] + c[0] == 0.0  # what numpy (two roundings) gives
    code = fused_lanes.inspect_llvm(fused_lanes.signatures[0])
    if kernels.FUSED:
        np.testing.assert_array_equal(out, -(2.0**-60))
        assert "llvm.fma." in code and "fmuladd" not in code
    else:
        np.testing.assert_array_equal(out, 0.0)
        assert "llvm.fma." not in code


@needs_numba
def test_the_kernels_array_arguments_are_compiled_noalias():
    """The kernels' option ``noalias`` (kernels._noalias_option) reaches the compiled code: each array argument's
    data pointer is marked noalias, which lets LLVM vectorise the lane loops without run-time overlap checks
    (55-artery tree, 1086 nodes, input impedance: about a quarter of the kernel's time).  The same function compiled
    without the option has them without, so a numba that dropped the flag, or a mapping that stopped reaching
    it, fails here."""
    import re

    import numba as nb

    from lineanalog.frequency import kernels

    assert kernels._KERNEL.get("noalias") is True  # the numba this project pins (≥ 0.60) has the flag

    def copy_lanes(src, dst):
        for i in range(src.size):
            dst[i] = src[i]

    def noalias_data(options):  # which of the two arrays' data pointers (numba's argument field 4) are noalias
        kernel = nb.njit(**options)(copy_lanes)
        kernel(np.ones(kernels.LANES), np.zeros(kernels.LANES))
        code = kernel.inspect_llvm(kernel.signatures[0])
        header = next(line for line in code.splitlines() if line.startswith("define") and "copy_lanes" in line)
        return [bool(re.search(rf"ptr noalias[^,%]*%arg\.{name}\.4\b", header)) for name in ("src", "dst")]

    options = {key: value for key, value in kernels._KERNEL.items() if key != "cache"}
    assert noalias_data(dict(options, noalias=False)) == [False, False]
    assert noalias_data(options) == [True, True]


@needs_numba
def test_the_multiply_add_refuses_complex_arguments_at_typing():
    """A complex argument is a typing error at the call, not a failure inside code generation (found in review)."""
    import numba as nb
    from numba.core.errors import TypingError

    from lineanalog.frequency import kernels

    @nb.njit
    def complex_fma(x):
        return kernels._fma(x, x, x)

    with pytest.raises(TypingError):
        complex_fma(1.0 + 1.0j)


@needs_numba
@pytest.mark.parametrize("tabulated", [False, True])
@pytest.mark.parametrize("keep", ["KEEP_SCALES", "KEEP_STATES"])
def test_four_steps_rescaled_once_equal_four_single_steps_bit_for_bit(keep, tabulated):
    """The forward sweep rescales a run's state once every four affine cells, or four cells with a tabulated z
    (Womersley's R φ) and an affine y.  Rescaling is by a power of two and each step is homogeneous in (a, b),
    so the result must be bit for bit that of four steps each rescaled (_chain_affine, or _chain_lanes with the
    corrections in rows _Z_RE, _Z_IM and y's in rows _Y_RE, _Y_IM zero; there up to the sign of an exact zero,
    which assert_array_equal does not tell apart), for element values from nothing to the
    extremes of small vessels at high frequency (R to 1e11, L to 1e9 and C to 1e-16 in SI, ω to 1e5 rad/s,
    ω = 0 in one lane; corrections of either sign up to R).  With KEEP_STATES the kept states differ (the group
    keeps three unscaled), but P = λ a and Q = λ b rebuilt from them as the back substitution does (λ times each
    step's rescale) must agree bit for bit: every factor in between is a power of two."""
    import numba as nb

    from lineanalog.frequency import kernels

    mode = getattr(kernels, keep)
    W = kernels.LANES
    rows = [(kernels._Z_RE, kernels._Z_IM), (kernels._Z1_RE, kernels._Z1_IM), (kernels._Z2_RE, kernels._Z2_IM),
            (kernels._Z3_RE, kernels._Z3_IM)]
    z_rows = np.array(rows, dtype=np.int64)

    @nb.njit
    def grouped(st, ratio, k, R, L, C, corrections):
        if tabulated:
            for j in range(4):
                for i in range(W):
                    st[z_rows[j, 0] * W + i] = corrections[j, 0, i]
                    st[z_rows[j, 1] * W + i] = corrections[j, 1, i]
        kernels._chain_affine_group(st, ratio, k, 0, R, L, C, mode, tabulated)

    @nb.njit
    def single(st, ratio, k, R, L, C, corrections):
        for j in range(4):
            if tabulated:  # as the run function fills the rows for one step of _chain_lanes
                for i in range(W):
                    st[z_rows[0, 0] * W + i] = corrections[j, 0, i]
                    st[z_rows[0, 1] * W + i] = corrections[j, 1, i]
                    st[kernels._Y_RE * W + i] = 0.0
                    st[kernels._Y_IM * W + i] = 0.0
                kernels._chain_lanes(st, ratio, k - j, 0, R[k - j], L[k - j], C[k - j - 1], mode)
            else:
                kernels._chain_affine(st, ratio, k - j, 0, R[k - j], L[k - j], C[k - j - 1], mode)

    def rebuilt(kept, n, lanes):
        """P and Q at positions 2 … 5 from the kept rows, λ = 1 at position 1 (the state the group ends in)."""
        rows = kept.reshape(n, 5, lanes)
        a, b, s = rows[:, 0] + 1j * rows[:, 1], rows[:, 2] + 1j * rows[:, 3], rows[:, 4]
        lam, p, q = np.ones(lanes, dtype=complex), [], []
        for k in range(2, 6):
            lam = lam * s[k]
            p.append(lam * a[k])
            q.append(lam * b[k])
        return np.array(p), np.array(q)

    rng = np.random.default_rng(7)
    lanes = kernels.LANES
    for trial in range(200):
        n = 6
        R = np.where(rng.random(n) < 0.3, 0.0, 10.0 ** rng.uniform(-2, 11, n))
        L = 10.0 ** rng.uniform(-2, 9, n)
        C = 10.0 ** rng.uniform(-16, -6, n)
        state = np.zeros((kernels.STATE_ROWS, lanes))
        state[:4] = rng.uniform(-2, 2, (4, lanes))
        state[kernels._OMEGA] = 10.0 ** rng.uniform(-1, 5, lanes)
        state[kernels._OMEGA, 0] = 0.0
        state[kernels._ACC] = np.inf
        one, other = state.ravel().copy(), state.ravel().copy()  # the kernels' state is flat
        shape = (n * kernels.STATES_WIDTH,) if mode == kernels.KEEP_STATES else (n, 2 * lanes)
        ratio_one, ratio_other = np.zeros(shape), np.zeros(shape)
        corrections = rng.uniform(-1, 1, (4, 2, lanes)) * R[5 - np.arange(4), None, None]
        grouped(one, ratio_one, 5, R, L, C, corrections)
        single(other, ratio_other, 5, R, L, C, corrections)
        one, other = one.reshape(state.shape), other.reshape(state.shape)
        # both end with the rescaling that brings the largest part into [1, 2): the states are equal exactly
        np.testing.assert_array_equal(one[:4], other[:4], err_msg=f"trial {trial}")
        if mode == kernels.KEEP_STATES:
            for mine, theirs in zip(rebuilt(ratio_one, n, lanes), rebuilt(ratio_other, n, lanes)):
                np.testing.assert_array_equal(mine, theirs, err_msg=f"trial {trial}")
        else:
            np.testing.assert_array_equal(ratio_one, ratio_other, err_msg=f"trial {trial}")
        if mode == kernels.KEEP_STATES:
            assert np.array_equal(one[kernels._ACC] > 0, other[kernels._ACC] > 0)
        else:  # the one rescale of the group is the product of the four single ones: powers of two, exactly
            np.testing.assert_array_equal(one[kernels._LOG2], other[kernels._LOG2], err_msg=f"trial {trial}")


@needs_numba
@pytest.mark.parametrize("cells", [1, 31, 32, 33, 35, 36, 37, 69, 100])
def test_runs_swept_again_from_marks_equal_the_numpy_path(cells):
    """Every node of a run is solved from states swept again, segment by segment, from marks the forward sweep
    left every SEGMENT (32) positions, as P = λ a and Q = λ b (kernels._back_full), λ found where each run is
    left.  Runs of one to three segments and a few cells more or fewer, four runs joined at two junctions (one
    of them a stashed parent), a Womersley vessel below an affine one (so that four-cell groups and single steps
    meet at the marks) and a low-resistance daughter (10 dyn s/cm^5 against Z0 ≈ 525).  Compiled and numpy paths
    are two independent eliminations of the same circuit: each within its backward error budget, the two within
    the sum of their forward bounds (assert_within_forward_bounds; measured ≤ 7e-15 of the largest value), which
    a wrong λ or rescale (a factor of two at least) cannot pass.  ω = 0 is among the frequencies."""
    network = netlist(discretisation_table(shape="T", cells=cells) + vessel_table("top", "in", "j")
                      + vessel_table("lossy", "j", "k", 10, 0.5, 600, losses={"viscous": "womersley"})
                      + vessel_table("short", "j", "s", 5, 0.3, 700) + vessel_table("tail", "k", "out", 7, 0.4, 800)
                      + termination_table("s", "resistance", resistance=10) + termination_table("out", "matched")
                      + source_table("in"),
                      frequencies="[0, 0.1, 1, 3.3, 10, 25, 40, 60, 80, 100, 120, 140, 160, 180, 200, 220, 240]")
    with warnings.catch_warnings():  # coarse cells at 240 Hz: both paths solve the same circuit
        warnings.simplefilter("ignore", CutoffWarning)
        compiled = lineanalog.solve(network, backend="compiled")
        reference = lineanalog.solve(network, backend="numpy")
    assert_within_forward_bounds(compiled, reference, budget(reference))
    check_invariants(compiled)




# a short path from the source (2 cells, a junction, a vessel of one π cell, whose end is a junction again), then
# long vessels: the path holds a junction whose w is read and whose row then keeps its pressure, which two
# threads running over the path at once had raced on (kernels._split_back)
SHORT_PATH = (vessel_table("r", "in", "x", 0.2, discretisation={"cells": 2})
              + vessel_table("a", "x", "y", 0.1, discretisation={"cells": 1, "shape": "pi"})
              + vessel_table("b", "x", "z") + vessel_table("e", "y", "u") + vessel_table("g", "y", "v")
              + "".join(termination_table(node, "matched") for node in "zuv") + source_table("in"))

class _LatePool:
    """A worker that starts only when its result is asked for: the calling thread finds the share unclaimed."""

    def submit(self, function, *args):
        class Deferred:
            def result(self):
                return function(*args)

        return Deferred()


class _EagerPool:
    """A worker that runs its share at once, before the calling thread starts its own."""

    def submit(self, function, *args):
        from concurrent.futures import Future

        future = Future()
        future.set_result(function(*args))
        return future


@pytest.fixture(params=["pool", "late worker", "eager worker"])
def worker(request, monkeypatch):
    """The two shares of a split run at once (the real pool), one after the other on the calling thread (a worker
    that wakes too late: kernels._on_two_threads claims its share), or the worker's share first."""
    from lineanalog.frequency import kernels

    if request.param != "pool":
        fake = _LatePool() if request.param == "late worker" else _EagerPool()
        monkeypatch.setattr(kernels, "thread_pool", lambda: fake)
    return request.param


SPLIT_CASES = {  # netlist body, cells per vessel, back substitutions started from Python
    "Y junction": (Y_JUNCTION.replace("kind = {kind}", 'kind = "matched"'), 200, 2),
    "womersley first run": (Y_JUNCTION.replace("kind = {kind}", 'kind = "matched"').replace(
        'name = "a"\n', 'name = "a"\nlosses = { viscous = "womersley" }\n'), 150, 2),
    "short path, then a junction": (SHORT_PATH, 200, 3),  # the path, then two threads
    "source with two children": (vessel_table("a", "in", "x") + vessel_table("b", "in", "y")
                                 + termination_table("x", "open") + termination_table("y", "matched")
                                 + source_table("in"), 200, 3),
}


@needs_numba
@pytest.mark.parametrize("case", SPLIT_CASES)
def test_back_substitution_on_two_threads_equals_one_thread_bit_for_bit(monkeypatch, case, worker):
    """With one block of frequencies, every node asked for and many positions, the back substitution runs on
    two threads (kernels._split_back): split at a mark of the run that leaves the source, λ there being λ at the
    source times powers of two, which are exact; or, where that run is short, at a junction of the path from
    the source, substituted first.  Either way the solution must be bit for bit that of
    one thread (while λ stays a normal number, as it does here): for a Y junction (the split at the end of the
    first run), a Womersley first run (single steps, no four-cell groups), a short path through two junctions
    and a source with two children (the junction splits: three back substitutions).  The threshold is lowered
    so that small networks take this path; the test counts the back substitutions it starts."""
    from lineanalog.frequency import kernels

    body, cells, split = SPLIT_CASES[case]
    network = netlist(f"[discretisation]\nshape = \"T\"\ncells = {cells}\n" + body,
                      frequencies="[0, 0.1, 1, 3, 10, 30, 60, 100]")
    calls = []
    call = kernels._call  # patched rather than the kernel itself, which compiled kernels call by name

    def counted(kernel, *args):
        calls.append(kernel is kernels._back_full)
        return call(kernel, *args)

    monkeypatch.setattr(kernels, "_call", counted)
    monkeypatch.setattr(kernels, "SPLIT_POSITIONS", 10)
    two = lineanalog.solve(network, backend="compiled")
    assert sum(calls) == split  # back substitutions started from Python
    monkeypatch.setattr(kernels, "SPLIT_POSITIONS", 10**9)
    one = lineanalog.solve(network, backend="compiled")
    np.testing.assert_array_equal(two.pressure_nodes, one.pressure_nodes)
    np.testing.assert_array_equal(two.branch_flow, one.branch_flow)
    check_invariants(two)


def _womersley_everywhere(body):
    return body.replace("[[vessel]]\n", '[[vessel]]\nlosses = { viscous = "womersley" }\n')


FORWARD_SPLIT_CASES = {  # netlist body (R-L-C cells; with Womersley losses too), cells per vessel
    "Y junction": (Y_JUNCTION.replace("kind = {kind}", 'kind = "matched"'), 300),
    "junctions off the first path": (SHORT_PATH, 200),
    "source with two children": (SPLIT_CASES["source with two children"][0], 200),
    # two of the four daughters on each thread: the two deferred additions must go into J in one thread's order
    "four daughters": (
        vessel_table("root", "in", "j", 2)
        + "".join(vessel_table(f"d{k}", "j", f"e{k}", 10 + 3 * k) for k in range(4))
        + "".join(termination_table(f"e{k}", kind) for k, kind in enumerate(["matched", "open"] * 2))
        + source_table("in"), 100),
}


@needs_numba
@pytest.mark.parametrize("case", FORWARD_SPLIT_CASES)
@pytest.mark.parametrize("outputs", ["input", "source"])
@pytest.mark.parametrize("womersley", [False, True], ids=["RLC", "womersley"])
def test_forward_sweep_on_two_threads_equals_one_thread_bit_for_bit(monkeypatch, case, outputs, womersley, worker):
    """With one block of frequencies and only the input impedance (or the source's pressure) asked for, the
    forward sweep runs on two threads (kernels._split_forward), split at a junction, the additions into it from
    the first thread's share deferred: every row receives its additions in one thread's order, so Z_in and the
    source's pressure must be bit for bit those of one thread, with R-L-C cells (four-cell groups) and with
    Womersley ones (tabulated steps).  The threshold is lowered so that small networks take this path; the test
    counts the sweeps it starts (two at once, then the rest)."""
    from lineanalog.frequency import kernels

    body, cells = FORWARD_SPLIT_CASES[case]
    body = _womersley_everywhere(body) if womersley else body
    network = netlist(f"[discretisation]\nshape = \"T\"\ncells = {cells}\n" + body,
                      frequencies="[0.1, 1, 3, 10, 30, 60, 100]")
    sites = "input" if outputs == "input" else [network.source.node]
    calls = []
    call = kernels._call

    def counted(kernel, *args):
        calls.append(kernel is kernels._sweep)
        return call(kernel, *args)

    monkeypatch.setattr(kernels, "_call", counted)
    monkeypatch.setattr(kernels, "FORWARD_SPLIT_WORK", 10)
    two = lineanalog.solve(network, backend="compiled", outputs=sites)
    assert sum(calls) == 3
    monkeypatch.setattr(kernels, "FORWARD_SPLIT_WORK", 10**9)
    one = lineanalog.solve(network, backend="compiled", outputs=sites)
    np.testing.assert_array_equal(two.input_impedance(), one.input_impedance())
    np.testing.assert_array_equal(two.source_pressure, one.source_pressure)
    if outputs == "source":
        np.testing.assert_array_equal(two.node_pressure(network.source.node), one.node_pressure(network.source.node))
    # and the elimination is the right one: the numpy path within the sum of their bounds on Z_in (the bounds
    # from full solves of each backend)
    reference = lineanalog.solve(network, backend="numpy", outputs=sites)
    assert_impedances_within_bounds(two, reference, lineanalog.solve(network, backend="compiled"),
                                    lineanalog.solve(network, backend="numpy"))


@needs_numba
@settings(max_examples=40, deadline=None)
@given(random_tree(), st.lists(st.sampled_from([0.0, 0.1, 1.0, 7.0, 25.0]), min_size=1, max_size=16),
       st.booleans())
def test_random_trees_forward_split_equals_one_thread_bit_for_bit(body, f, source_pressure):
    """The two-thread forward sweep (kernels._split_forward, forced on) on random trees of mixed cells, 0 Hz among
    the frequencies at times (where the kernel may leave a frequency to the numpy path, which must happen alike):
    Z_in and the source's pressure bit for bit those of one thread."""
    from lineanalog.frequency import kernels

    if body is None:
        return
    network = random_network(body)
    sites = [network.source.node] if source_pressure else "input"
    results = []
    for work in (1, 10**12):  # every tree with a junction split, then none
        with pytest.MonkeyPatch.context() as patch, warnings.catch_warnings():
            patch.setattr(kernels, "FORWARD_SPLIT_WORK", work)
            warnings.simplefilter("ignore", CutoffWarning)  # coarse random cells: only the split is tested
            try:
                results.append(lineanalog.solve(network, f=f, backend="compiled", outputs=sites))
            except SolveError as error:  # a steady problem without a unique solution: refused alike
                results.append(str(error))
    two, one = results
    if isinstance(one, str):
        assert two == one
        return
    np.testing.assert_array_equal(two.input_impedance(), one.input_impedance())
    np.testing.assert_array_equal(two.source_pressure, one.source_pressure)


def test_forward_split_saving_counts_positions_weighted_by_their_cost():
    """TreePlan.forward_split's saving, weighed against kernels.FORWARD_SPLIT_WORK, is the positions one thread
    no longer sweeps (all n − 1 but the path to J and the larger share): about one daughter of the Y junction,
    300 cells; three times that with Womersley cells, whose steps cost about three R-L-C ones."""
    from lineanalog.frequency.compiled_tree import tree_plan

    body = Y_JUNCTION.replace("kind = {kind}", 'kind = "matched"')
    splits = []
    for text in (body, _womersley_everywhere(body)):
        plan = tree_plan(build_circuit(netlist('[discretisation]\nshape = "T"\ncells = 300\n' + text), 10.0))
        splits.append(plan.forward_split)
    (c, j, _, rlc), (c_w, j_w, _, womersley) = splits
    n = plan.ppos.size
    assert (c, j) == (c_w, j_w) and plan.ppos[c] == j
    assert rlc == n - 1 - j - max(n - c, c - 1 - j) and 250 < rlc < 350
    assert womersley == 3 * rlc


@needs_numba
@pytest.mark.parametrize("outputs", ["all", "input"])
def test_blocks_taken_from_a_shared_counter_are_each_solved_once_and_alike(monkeypatch, outputs):
    """Two threads take the blocks of frequencies one at a time from a shared atomic counter
    (kernels._take_block): every block must be solved exactly once, by whichever thread takes it, with the bits
    of one thread solving them all (nothing of a block depends on the thread)."""
    import functools

    from lineanalog.frequency import compiled_tree, kernels

    network = lineanalog.examples.load("stergiopulos1992-55")
    f = np.linspace(0.0, 20.0, 203)  # 13 blocks of 16, the last one partly filled; 0 Hz among them
    counters = []
    call = kernels._call
    # the tabulated path's groups (input only would go by the fused kernel: tests/frequency/test_womersley_fused.py)
    monkeypatch.setattr(compiled_tree, "FUSED_WOMERSLEY", False)

    def spied(kernel, *args):
        if kernel in kernels.GROUPS.values():  # the thread groups' kernel for these outputs
            counters.append(args[-1])
        return call(kernel, *args)

    monkeypatch.setattr(kernels, "_call", spied)
    two = lineanalog.solve(network, f=f, backend="compiled", outputs=outputs)
    assert len(counters) == 2 and counters[0] is counters[1]  # two groups, one counter
    # each group takes blocks until one past the end: 13 blocks handed out, then one refusal per group
    assert counters[0][0] == 13 + 2
    monkeypatch.setattr(kernels, "tree_solve", functools.partial(kernels.tree_solve, threads=1))
    one = lineanalog.solve(network, f=f, backend="compiled", outputs=outputs)
    assert len(counters) == 3
    np.testing.assert_array_equal(two.input_impedance(), one.input_impedance())
    if outputs == "all":
        np.testing.assert_array_equal(two.pressure_nodes, one.pressure_nodes)
        np.testing.assert_array_equal(two.branch_flow, one.branch_flow)
        check_invariants(two)


@needs_numba
def test_solves_on_two_threads_leave_numba_settings_as_they_found_them(monkeypatch):
    """The kernels switch numba's SLP vectoriser on while they run and must restore it, also when two of them
    run at once (a save and restore per call had left it on after about half of the two-thread solves)."""
    from numba.core import config

    from lineanalog.frequency import kernels

    monkeypatch.setattr(kernels, "SPLIT_POSITIONS", 10)
    before = config.SLP_VECTORIZE
    network = ladder("matched", 2000)
    for f in ([0.1, 1.0], np.linspace(0.1, 10, 40)):  # one block split over two threads; two blocks, two threads
        for _ in range(20):
            lineanalog.solve(network, f=f, backend="compiled")
            assert config.SLP_VECTORIZE == before


def test_node_labels_are_formatted_on_demand_but_read_as_the_list_they_stand_for():
    """Circuit.node_names formats "vessel@s" only when read; it and node_index must behave as the eager list and
    dict did: same labels, negative indices and slices, IndexError past the end, lookups of named and internal
    nodes, `in`."""
    network = lineanalog.examples.load("adan56")
    circuit = build_circuit(network, warn_cutoff=False)
    names, vessels = list(network.nodes), network.vessel_names
    eager = [names[i] if v < 0 else f"{vessels[v]}@{s:.6g}"
             for i, (v, s) in enumerate(zip(circuit.node_vessel, circuit.node_position))]
    assert len(circuit.node_names) == len(eager) == circuit.n_nodes
    assert list(circuit.node_names) == eager
    assert circuit.node_names[-1] == eager[-1] and circuit.node_names[5:9] == eager[5:9]
    with pytest.raises(IndexError):
        circuit.node_names[len(eager)]
    assert all(circuit.node_index[label] == i for i, label in enumerate(eager))
    assert eager[-1] in circuit.node_index and "nowhere@0" not in circuit.node_index
    with pytest.raises(KeyError):
        circuit.node_index["nowhere@0"]


def test_the_compile_decision_prices_the_error_estimate_too(monkeypatch):
    """A solve under the numpy path's break-even (START_SECONDS of starting numba) goes compiled when the error
    estimate's solve at three times the cells comes with it (its job is four solves' work)."""
    import sys

    from lineanalog.compiled import START_SECONDS
    from lineanalog.frequency import solver as solver_module

    class Sized:
        n_nodes, n_branches = 4000, 3999  # 4000 × (50 µs + 200 ns × 81) = 0.26 s: numpy alone; the estimate's
        # 12000 nodes take two chunks of frequencies (chunk_length), 12000 × (2 × 50 µs + 16 µs) = 1.4 s more

    monkeypatch.delitem(sys.modules, "numba", raising=False)  # as in a fresh process (restored after the test)
    monkeypatch.setattr(solver_module, "_womersley_areas", lambda circuit: 0)
    assert solver_module._numpy_seconds(Sized(), 81) < START_SECONDS < solver_module._numpy_seconds(Sized(), 81, 4.0)
    assert not solver_module._worth_compiling(Sized(), 81)
    assert solver_module._worth_compiling(Sized(), 81, 4.0)
    # the Bessel ratios of the numpy path: 1 µs per distinct Womersley area and frequency, in both solves
    monkeypatch.setattr(solver_module, "_womersley_areas", lambda circuit: 5000)
    assert solver_module._worth_compiling(Sized(), 81)  # 0.26 s + 5000 × 81 × 1 µs = 0.67 s


def test_a_small_job_with_the_estimate_stays_on_the_numpy_path(monkeypatch):
    """The circle of Willis at its 81 frequencies with the error estimate: the numpy loop path's ~0.5 s (1756 nodes,
    and 5268 in the estimate's circuit, 42 distinct Womersley areas) is less than numba's start, so a fresh
    process does not import numba for it (it had, at the 0.3 s first assumed for that start)."""
    import sys

    from lineanalog.circuit.cells import build_circuit
    from lineanalog.compiled import START_SECONDS
    from lineanalog.frequency import solver as solver_module

    network = lineanalog.examples.load("circle-of-willis")
    circuit = build_circuit(network, float(network.frequencies.max()))
    monkeypatch.delitem(sys.modules, "numba", raising=False)
    seconds = solver_module._numpy_seconds(circuit, network.frequencies.size, 4.0, loops=True)
    assert 0.3 < seconds < START_SECONDS
    assert not solver_module._worth_compiling(circuit, network.frequencies.size, 4.0, loops=True)
    assert solver_module._worth_compiling(circuit, 1000, 4.0, loops=True)  # at 1000 frequencies it pays
