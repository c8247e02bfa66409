"""The loop solver (lineanalog.frequency.loops): a spanning tree eliminated as on trees plus the small dense system
of the chord flows.  It must equal the sparse LU (modified nodal analysis, lineanalog.frequency.sparse), an
independent method, on every bundled network with loops and on random graphs with 1–20 chords, lossless and
lossy, 0 Hz included; its compiled kernel must equal its numpy form; an extended-precision run of the same
algorithm bounds its rounding; and a densely meshed graph takes the sparse LU.

Tolerances.  On the random graphs each frequency's agreement is bounded by what the equations allow, computed for
the case: with A x = b the MNA equations (lineanalog.frequency.sparse.MNASystem: the same equations, flows scaled
by Z_ref) and r = A x̂ − b the residual of a computed x̂ (evaluated in extended precision, so exactly enough),
x̂ − x = A⁻¹ r, so two solutions differ by at most (‖r_loops‖ + ‖r_sparse‖) / σ_min(A) in the 2-norm — a bound
that holds whatever the methods are (1 % added for the rounding of σ_min, relative ≲ κ ε ≪ 1 %).  What makes the
comparison able to fail is the second assertion: the loop method's normwise backward error
η = ‖r‖ / (‖A‖ ‖x̂‖ + ‖b‖) must be that of a backward-stable solve, at most the limit the sparse LU itself is held
to (1e3 √m ε, lineanalog.frequency.sparse.BACKWARD_ERROR_LIMIT): the tree elimination's steps are exact
power-of-two rescales and one rounding per product, and the chord system is solved by Gaussian elimination with
partial pivoting (backward error ≲ k ρ ε with growth ρ ≈ 1 for these small loop-impedance matrices).  A wrong
chord flow leaves a residual of the size of the flow.  Where the graph is well conditioned these make the two
equal to far better than 1e-12; a lossless graph near a resonance is ill-conditioned for any method.  On the
bundled networks the project's promise is asserted directly: 1e-12 of the largest value against an
extended-precision run of the same algorithm (its own rounding ~1e-19 κ).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import lineanalog
from lineanalog.circuit.cells import CutoffWarning
from lineanalog.errors import SolveError
from lineanalog.frequency import loops as loop_module
from lineanalog.frequency import memory
from lineanalog.frequency.assembly import assemble
from lineanalog.frequency.loops import loop_plan, solve_loops, worth_loops
from lineanalog.frequency.solver import compiled_available
from lineanalog.frequency.sparse import BACKWARD_ERROR_LIMIT, MNASystem
from networks import HEAD, table

EPS = np.finfo(float).eps
EXTENDED = np.finfo(np.longdouble).eps < 1e-18  # x86 80-bit long double; elsewhere the reference is no better
PROMISE = 1e-12  # of the largest value: the project's accuracy promise, as on trees


def relative_to_largest(value, reference):
    scale = np.max(np.abs(reference))
    return float(np.max(np.abs(value - reference)) / scale) if scale > 0 else float(np.max(np.abs(value)))


BACKWARD_LIMIT = BACKWARD_ERROR_LIMIT  # × √m ε: what the sparse LU is held to, and the loop method here


def mna_check(circuit, f, *solutions):
    """Per frequency of ``f``: (the 2-norm bound on the difference of the solutions' MNA vectors,
    (‖r_1‖ + ‖r_2‖ + …) / σ_min(A) with 1 % for σ_min's rounding; their normwise backward errors; their MNA vectors)
    (dense: small graphs only).  The residuals are formed in np.clongdouble."""
    excitation = assemble(circuit, f)
    system = MNASystem(circuit, excitation)
    rows = []
    for i in range(excitation.omega.size):
        matrix = system.matrix(i).toarray()
        rhs = system.rhs(i)
        vectors = [np.r_[s.pressure_nodes[i, system.free], system.z_ref * s.branch_flow[i]] for s in solutions]
        wide = matrix.astype(np.clongdouble)
        residuals = [float(np.linalg.norm((wide @ x.astype(np.clongdouble) - rhs).astype(complex)))
                     for x in vectors]
        singular = np.linalg.svd(matrix, compute_uv=False)
        etas = [r / (singular[0] * np.linalg.norm(x) + np.linalg.norm(rhs)) for r, x in zip(residuals, vectors)]
        rows.append((1.01 * sum(residuals) / singular[-1], etas, vectors))
    return rows


def solved(network, f, **options):
    """The Solution, or the message of the SolveError it raises (both methods must name the same trouble)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CutoffWarning)  # coarse random cells: methods, not discretisation
            return lineanalog.solve(network, f=f, **options)
    except SolveError as error:
        return str(error)


# --- random graphs ---------------------------------------------------------------------------------------------------
@st.composite
def looped_graph(draw):
    """A random tree of 1–10 vessels and 1–20 chord vessels between any two distinct nodes (parallel vessels
    included, the source node included), with random losses (none, Poiseuille, Womersley; elastic or Voigt walls),
    cell shapes and counts, terminations at the nodes left with one vessel, and a flow or pressure source:
    ``(netlist text, losses)``, losses one of "lossless", "lossy" (every vessel viscous) and "mixed"."""
    n_tree = draw(st.integers(1, 10))
    n_chords = draw(st.integers(1, 20))
    losses = draw(st.sampled_from(["lossless", "lossy", "mixed"]))  # no vessel, every vessel, or each drawn
    ends = [(draw(st.integers(0, i - 1)), i) for i in range(1, n_tree + 1)]
    nodes = n_tree + 1
    for _ in range(n_chords):
        a = draw(st.integers(0, nodes - 1))
        b = draw(st.integers(0, nodes - 2))
        ends.append((a, b + (b >= a)))
    lines = []
    degree = np.zeros(nodes, dtype=int)
    for i, (a, b) in enumerate(ends):
        degree[a] += 1
        degree[b] += 1
        viscous = {"lossless": "none", "lossy": draw(st.sampled_from(["poiseuille", "womersley"])),
                   "mixed": draw(st.sampled_from(["none", "poiseuille", "womersley"]))}[losses]
        wall = ('"elastic"' if losses == "lossless" else
                draw(st.sampled_from(['"elastic"', '"voigt", relaxation_time = 0.002'])))
        lines.append(f'[[vessel]]\nname = "v{i}"\nproximal = "n{a}"\ndistal = "n{b}"\n'
                     f'length = {draw(st.floats(2, 30))}\narea = {draw(st.floats(0.05, 3))}\n'
                     f'wave_speed = {draw(st.floats(300, 1200))}\nlosses = {{ viscous = "{viscous}", wall = {wall} }}\n'
                     f'discretisation = {{ shape = "{draw(st.sampled_from(["T", "pi", "gamma", "exact"]))}", '
                     f'cells = {draw(st.integers(1, 4))} }}\n')
    for node in range(1, nodes):
        if degree[node] == 1:
            kind = draw(st.sampled_from(["matched", "open", "closed", "resistance", "windkessel"]))
            extra = {"resistance": "resistance = 3000\n", "windkessel": "r1 = 500\nr2 = 5000\ncompliance = 1e-5\n"}
            lines.append(f'[[termination]]\nnode = "n{node}"\nkind = "{kind}"\n{extra.get(kind, "")}')
    source = draw(st.sampled_from(['kind = "flow"', 'kind = "pressure"', 'kind = "pressure"\nimpedance = 800']))
    lines.append(f'[source]\nnode = "n0"\n{source}\n')
    return HEAD + table("analysis", frequencies=[1]) + "\n".join(lines), losses


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(looped_graph(), st.lists(st.floats(0.1, 25), min_size=1, max_size=6), st.booleans())
def test_random_graphs_equal_the_sparse_lu(graph, f, steady):
    text, losses = graph
    network = lineanalog.parse_netlist(text, source="<random graph>")
    if losses == "lossy" or steady:  # the steady limit: exact where loops have resistance, else refused alike
        f = [0.0] + f
    sparse = solved(network, f, solver="sparse")
    paths = {"numpy": solved(network, f, solver="loops", backend="numpy")}
    if compiled_available():
        paths["compiled"] = solved(network, f, solver="loops", backend="compiled")
    if isinstance(sparse, str):  # the same error, named the same way
        for backend, result in paths.items():
            assert result == sparse, (backend, result, sparse)
        return
    circuit = sparse.circuit
    assert loop_plan(circuit).n_chords == circuit.n_branches - circuit.n_nodes + 1 >= 1
    m = MNASystem(circuit, assemble(circuit, f[:1])).size
    for backend, result in paths.items():
        assert not isinstance(result, str), (backend, result)
        assert result.solver == "loops"
        for i, (bound, (eta, _), (x, x_sparse)) in enumerate(mna_check(circuit, f, result, sparse)):
            # see the module's docstring for both
            assert eta <= BACKWARD_LIMIT * np.sqrt(m) * EPS, (backend, f[i], eta)
            assert np.linalg.norm(x - x_sparse) <= bound, (backend, f[i])
        # the input impedance alone: the same arithmetic as far as the source's branches, so the same bits
        alone = solved(network, f, solver="loops", backend=backend, outputs="input")
        np.testing.assert_array_equal(alone.input_impedance(), result.input_impedance())


def test_the_input_impedance_alone_at_0_hz_is_the_full_solves_where_a_value_away_from_the_source_is_0_over_0():
    """Found by the random graphs above: at 0 Hz the node behind a lossless vessel to an open end (n4 → n7) comes out
    0/0 in the back substitution while the source's values are finite, so the full solve hands 0 Hz to the sparse LU;
    the input impedance alone, stopping at the source's branches, kept the kernel's value (−5.7e-14 against
    −8.7e-10: both rounding of Z_in(0) = 0, but not the same bits).  0 Hz is now solved in full there too."""
    def vessel(name, proximal, distal, area, viscous="none", cells=1, wave_speed=300.0):
        return (f'[[vessel]]\nname = "{name}"\nproximal = "{proximal}"\ndistal = "{distal}"\nlength = 2.0\n'
                f'area = {area}\nwave_speed = {wave_speed}\nlosses = {{ viscous = "{viscous}", wall = "elastic" }}\n'
                f'discretisation = {{ shape = "T", cells = {cells} }}\n')

    text = (HEAD + "[analysis]\nfrequencies = [1]\n"
            + vessel("v0", "n0", "n1", 0.9242597952506728) + vessel("v1", "n0", "n2", 2.7187934087127554)
            + vessel("v2", "n0", "n3", 2.304185337611717) + vessel("v3", "n0", "n4", 1.6667478748179074, "poiseuille")
            + vessel("v4", "n0", "n5", 1.9814812021996044, "poiseuille")
            + vessel("v5", "n1", "n6", 2.9036987307482054, wave_speed=351.28741343294416)
            + vessel("v6", "n4", "n7", 1.6322007474156248) + vessel("v7", "n5", "n8", 2.3676956585396423)
            + vessel("v8", "n4", "n0", 2.062596987482235) + vessel("v9", "n5", "n2", 0.17602628501423329, cells=2)
            + "".join(f'[[termination]]\nnode = "{node}"\nkind = "{kind}"\n'
                      for node, kind in (("n3", "matched"), ("n6", "matched"), ("n7", "open"), ("n8", "matched")))
            + '[source]\nnode = "n0"\nkind = "flow"\n')
    network = lineanalog.parse_netlist(text, source="<0/0 away from the source>")
    f = [0.0, 18.620946170982787]
    backends = ["numpy"] + (["compiled"] if compiled_available() else [])
    for backend in backends:
        full = solved(network, f, solver="loops", backend=backend)
        alone = solved(network, f, solver="loops", backend=backend, outputs="input")
        np.testing.assert_array_equal(alone.input_impedance(), full.input_impedance())


def test_a_lossless_loop_at_0_hz_is_refused_by_name_as_by_the_sparse_lu():
    text = (HEAD + table("analysis", frequencies=[0, 1])
            + '[[vessel]]\nname = "a"\nproximal = "in"\ndistal = "j"\nlength = 10\narea = 1\nwave_speed = 500\n'
            + '[[vessel]]\nname = "b"\nproximal = "j"\ndistal = "k"\nlength = 8\narea = 0.5\nwave_speed = 600\n'
            + '[[vessel]]\nname = "c"\nproximal = "j"\ndistal = "k"\nlength = 9\narea = 0.4\nwave_speed = 600\n'
            + '[[vessel]]\nname = "d"\nproximal = "k"\ndistal = "out"\nlength = 5\narea = 0.8\nwave_speed = 500\n'
            + '[[termination]]\nnode = "out"\nkind = "resistance"\nresistance = 3000\n'
            + '[source]\nnode = "in"\nkind = "flow"\n[losses]\nviscous = "none"\n')
    network = lineanalog.parse_netlist(text, source="<lossless loop>")
    for options in ({"solver": "loops", "backend": "numpy"}, {"solver": "loops"}, {}):
        with pytest.raises(SolveError, match="round a loop through vessel 'c' is indeterminate"):
            lineanalog.solve(network, **options)
    # without 0 Hz the lossless loop is solved, and equals the sparse LU (well conditioned at 1 Hz: promise)
    loops = lineanalog.solve(network, f=[1.0, 7.0])
    sparse = lineanalog.solve(network, f=[1.0, 7.0], solver="sparse", circuit=loops.circuit)
    assert loops.solver == "loops"
    assert relative_to_largest(loops.pressure_nodes, sparse.pressure_nodes) <= PROMISE


# --- bundled networks ------------------------------------------------------------------------------------------------
LOOPED = [name for name in lineanalog.examples.names() if not lineanalog.examples.load(name).is_tree()]


@pytest.fixture(scope="module")
def bundled():
    kept = {}

    def solutions(name):
        if name not in kept:
            network = lineanalog.examples.load(name)
            f = np.r_[0.0, np.sort(network.frequencies)[1::8]]  # 0 Hz and every eighth of the netlist's own
            loops = lineanalog.solve(network, f=f)
            sparse = lineanalog.solve(network, f=f, solver="sparse", circuit=loops.circuit)
            both = [lineanalog.solve(network, f=f, solver="loops", backend=backend, circuit=loops.circuit)
                    for backend in (("numpy", "compiled") if compiled_available() else ("numpy",))]
            kept[name] = network, f, loops, sparse, both
        return kept[name]
        return kept[name]

    return solutions


def test_the_bundled_looped_networks_are_those_expected():
    assert set(LOOPED) >= {"circle-of-willis", "pwdb-baseline"}


@pytest.mark.parametrize("name", LOOPED)
def test_bundled_networks_with_loops_take_the_loop_method_and_equal_the_sparse_lu(name, bundled):
    network, f, loops, sparse, both = bundled(name)
    assert loops.solver == "loops" and sparse.solver == "sparse"
    assert [solution.metadata["backend"] for solution in both] == ["numpy", "compiled"][:len(both)]
    # Each within 1e-12 of the largest value of the extended-precision reference (the test below), so within
    # 2e-12 of each other by the triangle inequality
    for solution in both:
        for what in ("pressure_nodes", "branch_flow", "flow_samples"):
            assert relative_to_largest(getattr(solution, what), getattr(sparse, what)) <= 2 * PROMISE, what
    current_law, branch_law = both[-1].residual()
    # the circuit equations to rounding: each residual is a sum of a few terms of the largest size, each
    # rounded (≤ 4 ε) times the path length of the rounding accumulated in the elimination (≤ 1e4 cells)
    assert current_law <= 1e4 * 4 * EPS and branch_law <= 1e4 * 4 * EPS


@pytest.mark.skipif(not EXTENDED, reason="np.longdouble is not extended precision on this platform")
@pytest.mark.parametrize("name", LOOPED)
def test_bundled_networks_with_loops_against_extended_precision(name, bundled):
    """The loop method's numpy form in np.clongdouble (64-bit mantissa: its own rounding ~1e-19 κ) on the same
    element values is the reference of the double-precision solves: the loop method (compiled or numpy) and the
    sparse LU each within the project's 1e-12 of the largest."""
    network, f, loops, sparse, both = bundled(name)
    circuit = loops.circuit
    chosen = [0, 1, len(f) // 2, len(f) - 1]
    excitation = assemble(circuit, f[chosen])
    p_ref, q_ref, declined = solve_loops(circuit, excitation, dtype=np.clongdouble)
    assert declined.size == 0
    for solution in (*both, sparse):
        assert relative_to_largest(solution.pressure_nodes[chosen], p_ref) <= PROMISE, solution.solver
        assert relative_to_largest(solution.branch_flow[chosen], q_ref) <= PROMISE, solution.solver


@pytest.mark.skipif(not compiled_available(), reason="the compiled loop kernel needs numba")
def test_the_kept_scratch_is_never_read_before_it_is_written(bundled):
    """The compiled loop kernel keeps its scratch for the next solve (a fresh one faults every page in): a solve on
    kept scratch filled with NaN (what another solve might have left, at its worst) equals the solve before bit for
    bit — a NaN read anywhere would spread to the results, or send the frequency to the sparse LU, whose bits
    differ — and :func:`lineanalog.frequency.memory.release` gives the scratch back."""
    network, f, loops, _, _ = bundled("circle-of-willis")
    before = lineanalog.solve(network, f=f, solver="loops", backend="compiled", circuit=loops.circuit)
    kept = loop_module._kept.scratch
    assert kept, "the compiled solve keeps its scratch"
    for array in kept:
        array[:] = np.nan
    again = lineanalog.solve(network, f=f, solver="loops", backend="compiled", circuit=before.circuit)
    assert loop_module._kept.scratch[0] is kept[0]  # reused, not allocated anew
    for what in ("pressure_nodes", "branch_flow", "flow_samples"):
        assert np.array_equal(getattr(again, what), getattr(before, what)), what
    memory.release()
    assert loop_module._kept.scratch is None


def test_input_only_equals_the_full_solve_on_the_circle_of_willis(bundled):
    network, f, _, _, both = bundled("circle-of-willis")
    for loops in both:
        backend = loops.metadata["backend"]
        probes = lineanalog.solve(network, f=f, circuit=loops.circuit, outputs=["n12", ("22-Basilar", 0.01)],
                                  solver="loops", backend=backend)
        assert probes.solver == "loops" and probes.metadata["backend"] == backend
        # the input impedance alone: the compiled kernel stops its back substitution at the source's branches,
        # with the same arithmetic up to there
        alone = lineanalog.solve(network, f=f, circuit=loops.circuit, outputs="input", solver="loops",
                                 backend=backend)
        np.testing.assert_array_equal(alone.input_impedance(), loops.input_impedance())
        # the same arithmetic on the same frequencies, then columns picked: bit for bit
        np.testing.assert_array_equal(probes.input_impedance(), loops.input_impedance())
        np.testing.assert_array_equal(probes.node_pressure("n12"), loops.node_pressure("n12"))
        # the site's flow: the probes add the cell's shunt share themselves (a product and a sum, each rounded,
        # against the flow samples' own: ≤ 4 ε of the flow, the share being a fraction of it)
        np.testing.assert_allclose(probes.flow("22-Basilar", 0.01), loops.flow("22-Basilar", 0.01), rtol=4 * EPS,
                                   atol=0)


# --- a dense mesh takes the sparse LU ---------------------------------------------------------------------------------
def grid(side: int) -> lineanalog.Network:
    """A side × side grid of nodes joined by one-cell vessels (2 side (side − 1) of them, (side − 1)² loops), a
    flow source at one corner and a resistance at the opposite one."""
    lines = []
    for i in range(side):
        for j in range(side):
            for di, dj in ((0, 1), (1, 0)):
                if i + di < side and j + dj < side:
                    lines.append(f'[[vessel]]\nname = "v{i}-{j}-{di}"\nproximal = "n{i}-{j}"\n'
                                 f'distal = "n{i + di}-{j + dj}"\nlength = 2\narea = 0.5\nwave_speed = 600\n'
                                 'discretisation = { cells = 1 }\n')
    lines.append(f'[[vessel]]\nname = "out"\nproximal = "n{side - 1}-{side - 1}"\ndistal = "end"\nlength = 2\n'
                 'area = 0.5\nwave_speed = 600\n')
    lines.append('[[termination]]\nnode = "end"\nkind = "resistance"\nresistance = 3000\n')
    lines.append('[source]\nnode = "n0-0"\nkind = "flow"\n[losses]\nviscous = "poiseuille"\n')
    return lineanalog.parse_netlist(HEAD + table("analysis", frequencies=[0, 1, 5]) + "\n".join(lines),
                                    source="<grid>")


def test_a_densely_meshed_graph_takes_the_sparse_lu():
    mesh = grid(10)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CutoffWarning)
        solution = lineanalog.solve(mesh)
        circuit = solution.circuit
        plan = loop_plan(circuit)
        assert plan.n_chords == 81 and not worth_loops(circuit)  # more than MAX_CHORDS: the sparse LU's case
        assert solution.solver == "sparse"
        # asked for, the loop method still solves it, and equals the sparse LU: lossy, so well conditioned
        forced = lineanalog.solve(mesh, solver="loops", circuit=circuit)
    assert forced.solver == "loops"
    m = circuit.n_nodes + circuit.n_branches
    for bound, (eta, _), (x, x_sparse) in mna_check(circuit, mesh.frequencies, forced, solution):
        assert eta <= BACKWARD_LIMIT * np.sqrt(m) * EPS  # as on the random graphs (the module's docstring)
        assert np.linalg.norm(x - x_sparse) <= bound


def test_a_grid_with_few_loops_takes_the_loop_method():
    mesh = grid(3)  # 4 loops among 9 junctions
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CutoffWarning)
        solution = lineanalog.solve(mesh)
    assert loop_plan(solution.circuit).n_chords == 4 and solution.solver == "loops"


# --- chains of links (the compiled kernel's two-ports) ---------------------------------------------------------------
def chained_network():
    """A trunk (with a side branch half way: a link with a child off the ancestors) into a ring of two 6-cell
    paths, rejoining at "j2" where an outflow leaves, then a 6-cell stem to a second ring and an exit.  Its
    spanning tree has chains of links ending at a branching (the trunk at "j1", the stem at "j4"), at a chord's
    end (the rings' longer halves) and, because the first ring's halves are equally long, a chord end ("j2")
    with a chain below it: a chord attached mid-chain."""
    from networks import source_table, termination_table, vessel_table

    cells = {"shape": "T", "cells": 6}
    body = (vessel_table("trunk1", "in", "m", 12, radius=0.6, wave_speed=600, discretisation=cells)
            + vessel_table("side", "m", "s", 6, radius=0.2, wave_speed=800, discretisation={"cells": 3})
            + vessel_table("trunk2", "m", "j1", 10, radius=0.55, wave_speed=600, discretisation=cells)
            + vessel_table("left", "j1", "j2", 8, radius=0.35, wave_speed=700, discretisation=cells)
            + vessel_table("right", "j1", "j2", 9, radius=0.3, wave_speed=750, discretisation=cells)
            + vessel_table("stem", "j2", "j4", 10, radius=0.4, wave_speed=650, discretisation=cells)
            + vessel_table("outer", "j2", "o", 5, radius=0.2, wave_speed=800, discretisation={"cells": 2})
            + vessel_table("upper", "j4", "j5", 6, radius=0.3, wave_speed=700, discretisation={"cells": 4})
            + vessel_table("lower", "j4", "j5", 11, radius=0.25, wave_speed=760, discretisation={"cells": 9})
            + vessel_table("exit", "j5", "out", 8, radius=0.3, wave_speed=700, discretisation={"cells": 3})
            + termination_table("s", "resistance", resistance=9000)
            + termination_table("o", "windkessel", r1=800, r2=8000, compliance=2e-5)
            + termination_table("out", "windkessel", r1=500, r2=5000, compliance=3e-5)
            + source_table("in"))
    text = HEAD + '[losses]\nviscous = "poiseuille"\n' + table("analysis", frequencies=[0, 0.5, 3, 12, 20]) + body
    return lineanalog.parse_netlist(text, source="<chains>")


def chain_layout(circuit):
    """The plan and the kernel's chains of its ancestors (kernels.loops._chains, run as Python): (plan, key,
    top, bottom, each row's number of children among the ancestors)."""
    from lineanalog.frequency.kernels.loops import _chains

    plan = loop_plan(circuit)
    key, top, bottom = _chains.py_func(plan.anc, plan.anc_pos, plan.ppos, plan.chord_from, plan.chord_to,
                                       plan.is_open, plan.anc_pos.size)
    children = np.bincount(plan.anc[plan.ppos[plan.anc_pos[1:]]], minlength=plan.anc_pos.size)
    return plan, key, top, bottom, children


def chains_hold(circuit):
    """The chains' definition, row by row, from the plan alone: a row is key exactly where it is the root, a
    chord's end, an open end or has other than one child among the ancestors; ``top`` is the nearest key row
    strictly above; a link's ``bottom`` is the key row reached from it going down through links only, and the
    link lies on the path from its bottom up to its top."""
    plan, key, top, bottom, children = chain_layout(circuit)
    ends = set(plan.anc[plan.chord_from].tolist()) | set(plan.anc[plan.chord_to].tolist())
    parent = plan.anc[plan.ppos[plan.anc_pos]]
    for r in range(plan.anc_pos.size):
        assert key[r] == (r == 0 or r in ends or bool(plan.is_open[plan.anc_pos[r]]) or children[r] != 1), r
        if r == 0:
            continue
        up = parent[r]
        while not key[up]:
            up = parent[up]
        assert top[r] == up, r
        if not key[r]:
            below = bottom[r]
            assert key[below]
            walk = parent[below]
            while walk != r:  # strictly between the bottom and r: links only
                assert not key[walk], (r, walk)
                walk = parent[walk]
    return plan, key, children


@pytest.mark.skipif(not compiled_available(), reason="the kernel's chains are numba code")
def test_the_chains_of_the_constructed_network_have_every_kind_of_end():
    circuit = lineanalog.solve(chained_network(), solver="sparse").circuit
    plan, key, children = chains_hold(circuit)
    ends = set(plan.anc[plan.chord_from].tolist()) | set(plan.anc[plan.chord_to].tolist())
    tree_children = np.bincount(plan.ppos[1:], minlength=circuit.n_nodes)[plan.anc_pos]
    assert plan.n_chords == 2 and np.sum(~key) > 0.6 * key.size  # mostly links
    assert any(children[r] == 1 for r in ends)  # a chord attached mid-chain
    assert any(children[r] == 0 for r in ends)  # chains ending at a chord's end
    assert any(children[r] >= 2 for r in range(key.size))  # and at a branching
    assert np.any(~key & (tree_children > 1))  # a link with a child off the ancestors


@pytest.mark.skipif(not compiled_available(), reason="the kernel's chains are numba code")
@pytest.mark.parametrize("name", LOOPED)
def test_the_chains_of_the_bundled_networks_hold(name, bundled):
    network, f, loops, sparse, both = bundled(name)
    plan, key, _ = chains_hold(loops.circuit)
    assert np.sum(~key) > 0.5 * key.size  # the case the chains are for: most ancestors are links


@pytest.mark.skipif(not compiled_available(), reason="the compiled loop kernel needs numba")
def test_chains_recover_every_node_as_the_per_cell_reference():
    """The compiled kernel (links carried as two-ports, their pressures recovered from their chains' ends) against
    the numpy form (every column at every ancestor, cell by cell) in np.clongdouble, and the sparse LU, at 0 Hz
    and up to 20 Hz on the constructed network: every node and branch within the project's 1e-12 of the largest
    value of the extended-precision reference (its own rounding ~1e-19 κ; the double solves' error is their
    backward error, below, times κ), and a normwise backward error of the MNA equations no larger than the sparse
    LU is held to (the module's docstring: the bound that makes the comparison able to fail)."""
    network = chained_network()
    f = network.frequencies
    compiled = lineanalog.solve(network, solver="loops", backend="compiled")
    sparse = lineanalog.solve(network, solver="sparse", circuit=compiled.circuit)
    circuit = compiled.circuit
    p_ref, q_ref, declined = solve_loops(circuit, assemble(circuit, f), dtype=np.clongdouble)
    assert declined.size == 0
    if EXTENDED:
        assert relative_to_largest(compiled.pressure_nodes, p_ref) <= PROMISE
        assert relative_to_largest(compiled.branch_flow, q_ref) <= PROMISE
    m = MNASystem(circuit, assemble(circuit, f[:1])).size
    for bound, (eta, _), (x, x_sparse) in mna_check(circuit, f, compiled, sparse):
        assert eta <= BACKWARD_LIMIT * np.sqrt(m) * EPS
        assert np.linalg.norm(x - x_sparse) <= bound
    alone = lineanalog.solve(network, solver="loops", backend="compiled", outputs="input", circuit=circuit)
    np.testing.assert_array_equal(alone.input_impedance(), compiled.input_impedance())  # the same arithmetic
