"""The size of a job, estimated before anything is built (lineanalog.frequency.budget; issue 22's "budget before
work"): counts equal to what is then built, bytes bounding what the result holds, refusal before allocation."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import lineanalog
from lineanalog.errors import LineanalogError, SolveError
from lineanalog.frequency import budget
from networks import netlist, uniform_tube


@pytest.mark.parametrize("name", ["bifurcation", "stergiopulos1992-55", "circle-of-willis"])
def test_the_estimate_counts_what_is_built_and_bounds_what_the_result_holds(name):
    network = lineanalog.examples.load(name)
    job = budget.estimate(network, network.frequencies.size, float(network.frequencies.max()))
    solution = lineanalog.solve(network)
    circuit = solution.circuit
    assert job.cells == circuit.n_cells  # the same rule, evaluated before building
    assert circuit.n_nodes <= job.nodes <= circuit.n_nodes + len(network.vessels) + 1
    assert circuit.n_branches <= job.branches
    held = solution.pressure_nodes.nbytes + solution.branch_flow.nbytes
    if solution.flow_samples is not solution.branch_flow:
        held += solution.flow_samples.nbytes
    # an upper estimate, and not a loose one: the three arrays it counts are at least the two a T-cell result keeps
    assert held <= job.result_bytes <= 2 * held


def test_a_job_above_the_limit_is_refused_before_the_circuit_is_built(monkeypatch):
    network = lineanalog.examples.load("stergiopulos1992-55")

    def no_build(*args, **kwargs):  # pragma: no cover - the point is that it is not reached
        raise AssertionError("the circuit was built before the budget was checked")

    monkeypatch.setattr("lineanalog.frequency.solver.build_circuit", no_build)
    with pytest.raises(SolveError) as caught:
        lineanalog.solve(network, f=np.linspace(0.0, 20.0, 100_000), max_memory="1 GB")
    message = str(caught.value)
    cells = budget.estimate(network, 1, 20.0).cells  # the same rule, counted without the build
    assert message.startswith(f"{network.origin}: the solve needs {cells:,} cells")  # the file, then the numbers
    assert "100,000 frequencies" in message and "more than the limit given, 1 GB" in message
    assert "outputs='input'" in message and "--max-memory" in message


def test_probes_need_little_and_pass_where_all_nodes_do_not():
    network = lineanalog.examples.load("stergiopulos1992-55")
    f = np.linspace(0.0, 20.0, 20_000)
    with pytest.raises(SolveError, match="more than the limit given"):
        lineanalog.solve(network, f=f, max_memory="1 GB")
    probes = lineanalog.solve(network, f=f, outputs="input", max_memory="1 GB")
    assert probes.input_impedance().shape == (20_000,)


def test_a_rule_asking_for_too_many_cells_names_the_vessel():
    network = netlist(uniform_tube("matched", discretisation={"cell_length": 1e-7}))  # 20 cm in 1 nm cells
    with pytest.raises(SolveError, match=r"vessel 'tube': the discretisation rule \(cell_length\) asks for 2e\+08"):
        lineanalog.solve(network)


@pytest.mark.parametrize("text, expected", [("4 GB", 4e9), ("512MiB", 512 * 2**20), ("2g", 2e9), (1e6, 1e6),
                                            ("1.5e3 kB", 1.5e6)])
def test_memory_sizes_are_read_with_their_units(text, expected):
    assert budget.parse_bytes(text) == expected


@pytest.mark.parametrize("text", ["four GB", "4 parsecs", -1, 0, float("nan"), "inf GB", True])
def test_a_bad_memory_size_is_a_lineanalog_error(text):
    with pytest.raises(LineanalogError, match="memory size"):
        budget.parse_bytes(text)


def test_check_reports_the_estimate_and_run_refuses_above_the_limit(tmp_path):
    command = [sys.executable, "-m", "lineanalog"]
    checked = subprocess.run(command + ["check", "bifurcation"], capture_output=True, text=True, check=False)
    assert checked.returncode == 0 and "memory       `run` needs about" in checked.stdout
    assert "a refinement the estimate asks for is counted when it is made" in checked.stdout
    out = tmp_path / "out"
    refused = subprocess.run(command + ["run", "bifurcation", "-o", str(out), "--max-memory", "1kB"],
                             capture_output=True, text=True, check=False)
    assert refused.returncode == 1 and "more than the limit given, 1 kB" in refused.stderr
    assert "Traceback" not in refused.stderr and len(refused.stderr.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize("analysis, message", [
    ("frequency_range = { start = 0, stop = 20, count = 1000000000000 }", "frequency_range.count"),
    ("frequency_range = { start = 0, stop = 20, step = 1e-12 }", "frequency_range.step"),
])
def test_a_netlist_asking_for_too_many_frequencies_is_refused_before_any_array(analysis, message):
    text = ('[netlist]\nunits = "CGS"\n[blood]\ndensity = 1.05\n[analysis]\n' + analysis + "\n"
            + uniform_tube("matched"))
    with pytest.raises(lineanalog.errors.NetlistError, match=rf"\[analysis\], field '{message}'.*10,000,000"):
        lineanalog.parse_netlist(text)


def test_a_fixed_cell_count_above_the_limit_is_refused_when_read():
    with pytest.raises(lineanalog.errors.NetlistError, match=r"field 'cells': cells must be an integer from 1 to "
                                                             r"1,000,000, got 1000000000"):
        netlist(uniform_tube("matched", discretisation={"cells": 10**9}))


def _coarse_a_priori(network):
    """``network`` with every vessel but the first given the tolerance rule at 1e-2 a priori: the threshold its
    refinements aim at stays the network's 1e-3 (the smallest of its vessels'), so the first estimate is some ten
    times over it and the rule refines (PWDB twice, to 5,789 and 8,112 cells; adan56 once), whatever the a-priori
    rule's counts at 1e-3."""
    import dataclasses

    vessels = [network.vessels[0]] + [dataclasses.replace(v, discretisation={"tolerance": 1e-2})
                                      for v in network.vessels[1:]]
    return dataclasses.replace(network, vessels=vessels)


@pytest.mark.parametrize("name, count, coarse", [("adan56", 1000, False), ("pwdb-baseline", 81, True),
                                                 ("adan56", 81, True)])
def test_a_run_with_the_error_estimate_holds_what_the_estimate_counts(name, count, coarse, monkeypatch):
    """What a ``run`` holds at its peak (the solve with its estimate, its refinements, then the residual), from the
    arrays it makes: the result arrays and the finer solve's pieces by their nbytes, everything lineanalog allocates
    by tracemalloc's count of bytes (the same for the same code on any machine: no resident-memory figure, which is
    the machine's).  The estimate leaves out the interpreter's and the libraries' own memory
    (lineanalog.frequency.budget's docstring: 170-230 MB measured).  adan56 at 1000 f is the large case (pieces of
    the finer solve, and no refinement fits); PWDB and adan56 made to refine (:func:`_coarse_a_priori`) are refined
    while the solutions before are held: the count up front is the first run's, and each refinement's the check
    made before it, with the cells it then builds, which must hold the peak from that check to the next (the last:
    to the end of the residual)."""
    import importlib.util
    import tracemalloc

    from lineanalog.compiled import numba_allowed
    from lineanalog.frequency import error_estimate, memory

    network = lineanalog.examples.load(name)
    network = _coarse_a_priori(network) if coarse else network
    f = np.linspace(0.0, 20.0, count)
    if numba_allowed() and importlib.util.find_spec("numba") is not None:
        # numba's import and the kernels' loads before the count: the library's, not the job's
        lineanalog.solve(network, f=f[:2], backend="compiled", estimate_error=True)
    elif count >= 1000 or name == "pwdb-baseline":
        pytest.skip("the numpy path's finer solves of adan56 at 1000 f and of PWDB's refinements take minutes")
    job = budget.estimate(network, f.size, float(f.max()), estimate_error=True)
    pieces, finer, checks, check = [], error_estimate._finer_solve, [], budget.check_refinement

    def recording(solution, fine_network, fine_circuit, solve):
        def piece(*args, **options):
            fine = solve(*args, **options)
            pieces.append((fine.f.size, _held(fine)))
            return fine
        return finer(solution, fine_network, fine_circuit, piece)

    def checking(held, refined, cells, frequencies, max_memory=None):
        count = budget.held_bytes(held, frequencies) + budget.refinement_estimate(held, refined, cells,
                                                                                  frequencies).total_bytes
        checks.append(([s.circuit.n_cells for s in held], np.array(cells), count, tracemalloc.get_traced_memory()[1]))
        tracemalloc.reset_peak()  # (the peak of the phase the check counts starts here)
        return check(held, refined, cells, frequencies, max_memory)

    monkeypatch.setattr(error_estimate, "_finer_solve", recording)
    monkeypatch.setattr(budget, "check_refinement", checking)
    memory.release()
    tracemalloc.start()
    try:
        solution = lineanalog.solve(network, f=f, estimate_error=True)
        solution.residual()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert (solution.circuit.n_cells > job.cells) == coarse  # (so that both kinds of run are what is tested)
    first_rows, first_piece = pieces[0]  # the first estimate's finer solve (of the unrefined network)
    # its pieces are those the estimate counts, by the same rule: frequencies exactly; bytes from above, within the
    # estimate's three arrays where T cells on the compiled path keep two (3/2 when nodes ≈ branches), its counts
    # above the circuit's by at most a node per network node and a branch per vessel: within 2x
    assert first_rows == job.fine_frequencies and first_piece <= job.fine_bytes <= 2 * first_piece
    # each phase's count against its peak: the first run's up to the first check, each check's up to the next
    phases = [job.total_bytes] + [count for _, _, count, _ in checks]
    peaks = [p for *_, p in checks] + [peak]
    for i, (counted, reached) in enumerate(zip(phases, peaks)):
        assert counted >= reached  # every array a run makes, at its peak, within the count
        # and not a loose bound: within 2x (as the results and pieces are; the loop scratch within 1 %, below; the
        # compiled path's chunk tables by its own rule, below), on the large first run too, though the count up
        # front puts its tables at the numpy path's bound (CHUNK_TABLE_BYTES, the path being chosen later): that
        # bound is most of the small first runs' counts (PWDB's 1,830 cells: 313 MB for a peak of 55 MB)
        if i > 0 or not coarse:
            assert counted <= 2 * reached
    if coarse:  # each refinement was checked beside the solutions before it, with the cells then built
        assert len(checks) >= 1 and checks[0][0] == [job.cells]
        assert [len(held) for held, *_ in checks] == [1, 2][:len(checks)]  # the first, then the last refinement too
        assert np.array_equal(checks[-1][1], np.bincount(solution.circuit.cell_vessel,
                                                          minlength=len(network.vessels)))
        second = budget.estimate(solution.circuit.network, f.size, float(f.max()), estimate_error=True,
                                 cells=checks[-1][1])
        assert _held(solution) <= second.result_bytes <= 2 * _held(solution)
    else:
        assert checks == [] and _held(solution) <= job.result_bytes <= 2 * _held(solution)  # (the same counts)


def _held(solution) -> int:
    """Bytes of a Solution's result arrays (T cells' flow samples are the branch flows themselves)."""
    held = solution.pressure_nodes.nbytes + solution.branch_flow.nbytes
    return held + (0 if solution.flow_samples is solution.branch_flow else solution.flow_samples.nbytes)


# uniform-open (a lossless tube, open end) at 6 Hz, near its quarter-wave pole at 6.25 Hz: the tolerance rule's 42
# cells estimate an error above 1e-3 there, and one refinement (to 58 cells) meets it: a refinement in milliseconds
REFINED_AT = [6.0]


def _first_and_refined(monkeypatch):
    """(the count up front, the cells and held solutions each refinement was checked with) of uniform-open at 6 Hz."""
    checks, check = [], budget.check_refinement

    def checking(held, refined, cells, f, max_memory=None):
        count = budget.held_bytes(held, f) + budget.refinement_estimate(held, refined, cells, f).total_bytes
        checks.append(([s.circuit.n_cells for s in held], np.array(cells), max_memory, count))
        return check(held, refined, cells, f, max_memory)

    monkeypatch.setattr(budget, "check_refinement", checking)
    network = lineanalog.examples.load("uniform-open")
    return network, budget.estimate(network, 1, REFINED_AT[0], estimate_error=True), checks


def test_each_refinement_is_checked_with_the_cells_it_builds(monkeypatch):
    network, first, checks = _first_and_refined(monkeypatch)
    solution = lineanalog.solve(network, f=REFINED_AT, estimate_error=True, max_memory="1 GB")
    assert solution.circuit.n_cells > first.cells  # refined (so that the check is what is tested)
    (held, cells, limit, _), = checks  # once: the refined estimate meets the tolerance
    assert held == [first.cells] and limit == "1 GB"  # beside the first solution, against the limit given
    assert cells.tolist() == [solution.circuit.n_cells]  # the counts the refinement then built
    assert solution.discretisation_error().cells == solution.circuit.n_cells


def test_a_refinement_past_the_limit_is_not_made_and_the_warning_gives_the_numbers(monkeypatch):
    """A limit that the first solve and its estimate fit (their count exactly) but the refinement beside them does
    not: the solution already made is returned with its own estimate, and one DiscretisationWarning says which
    refinement was not made, what it would need and what the limit was."""
    from lineanalog.frequency.error_estimate import DiscretisationWarning

    network, first, checks = _first_and_refined(monkeypatch)
    with pytest.warns(DiscretisationWarning) as caught:
        solution = lineanalog.solve(network, f=REFINED_AT, estimate_error=True, max_memory=first.total_bytes)
    assert len(caught) == 1
    (held, cells, _, counted), = checks
    need = budget.format_bytes(counted)  # what the first run leaves alive, and the refinement
    message = str(caught[0].message)
    assert f"a refinement to {int(cells.sum()):,} cells was not made" in message
    assert f"{need} in all, more than the limit given, {budget.format_bytes(first.total_bytes)}" in message
    assert "--max-memory" in message and "fewer frequencies" in message and "--no-error-estimate" in message
    raise_to = message.split("raise the limit to ")[1].split(" (")[0]  # a limit read off the message suffices
    assert budget.parse_bytes(raise_to) >= counted
    estimate = solution.discretisation_error()
    assert solution.circuit.n_cells == estimate.cells == first.cells  # unrefined, with the estimate of what it is
    assert f"({max(estimate.worst()[:2]):.2g}, at 6 Hz) exceeds the tolerance 0.001" in message


def test_the_count_up_front_leaves_refinements_to_their_check():
    """The count before the solve is the first run's: refinements are counted when they are made, so the 1000-cell
    first estimate of a tolerance-rule network is counted as such and not at the cells a refinement might reach."""
    network = lineanalog.examples.load("uniform-open")
    with_rule = budget.estimate(network, 81, 20.0, estimate_error=True)
    fixed = budget.estimate(network, 81, 20.0, estimate_error=True, cells=[with_rule.cells])
    assert with_rule == fixed  # the same counts whether or not the vessels may be refined later


def test_the_loop_scratch_bound_holds_the_kernels_scratch():
    """loop_scratch_bytes against the rows the loop kernel takes (kernels.loops._scratch_rows, with the check and
    every node, on two threads), for the circuits of the bundled networks with loops and their estimates' (three
    times the cells): a bound, which fails if an ancestor of a chord end were left out of the vessels it counts or
    a key row (k + 1 columns) were not among the 4 k + open ends it allows; and a tight one."""
    pytest.importorskip("numba")
    from lineanalog.circuit.cells import build_circuit
    from lineanalog.frequency import error_estimate
    from lineanalog.frequency.kernels import LANES
    from lineanalog.frequency.kernels import loops as kernel_loops
    from lineanalog.frequency.loops import loop_plan

    for name in ("pwdb-baseline", "circle-of-willis"):
        network = lineanalog.examples.load(name)
        circuit = build_circuit(network, 20.0)
        for c in (circuit, build_circuit(error_estimate._refined_network(circuit), 20.0, warn_cutoff=False)):
            plan = loop_plan(c)
            n_key = kernel_loops._key_rows(plan.anc, plan.anc_pos, plan.ppos, plan.chord_from, plan.chord_to,
                                           plan.is_open)
            rows = kernel_loops._scratch_rows(plan.ppos.size, plan.anc_pos.size, n_key, plan.n_chords, True)
            counts = np.bincount(c.cell_vessel, minlength=len(network.vessels))
            bound = budget.loop_scratch_bytes(network, counts, c.n_nodes)
            assert 2 * 8 * LANES * rows <= bound, name
            # the ancestor tree's leaves are chord ends (≤ 2 k), so ≤ 2 k − 1 rows branch: with the root ≤ 4 k key
            # rows (neither network has open ends), and both reach it (every chord's ends apart, binary branchings)
            assert n_key == 4 * plan.n_chords, name
            # the check's rows of the chords' flows into the current laws: one per chord end's row, row 0 (zeros)
            # for every other ancestor, within the 2 k + 1 rows _scratch_rows gives them
            ends = np.unique(plan.anc[np.concatenate([plan.chord_from, plan.chord_to])])
            oj = kernel_loops._end_rows(plan.anc, plan.chord_from, plan.chord_to, plan.anc_pos.size)
            assert np.array_equal(np.flatnonzero(oj), ends) and sorted(oj[ends]) == list(range(1, ends.size + 1))
            assert ends.size <= 2 * plan.n_chords
            # tight: the bound's only slack is the ancestors counted by whole vessels (a vessel's every cell and
            # end node, where the tree's ancestors stop short of some), 11 rows each: 69 of 2,223 on PWDB (3 %), a
            # fraction of the ancestors' 11 n_a of 12 n + 11 n_a + (4 k − 2) n_key rows: under 1 % of all
            assert bound <= 1.01 * 2 * 8 * LANES * rows, name
    assert budget.loop_scratch_bytes(lineanalog.examples.load("adan56"), [10] * 77, 1000) == 0  # a tree: none


def test_a_small_network_runs_under_a_small_limit_and_a_refused_job_writes_nothing(tmp_path):
    """fig5-tube's first run and estimate need a few tens of MB (tracemalloc: lineanalog's own arrays), so 256 MB
    lets it run; a limit its count does not fit is refused before anything is written."""
    command = [sys.executable, "-m", "lineanalog", "run", "fig5-tube", "--no-plots"]
    done = subprocess.run(command + ["-o", str(tmp_path / "ok"), "--max-memory", "256MB"], capture_output=True,
                          text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "ok" / "results.npz").exists()
    network = lineanalog.examples.load("fig5-tube")
    job = budget.estimate(network, network.frequencies.size, float(network.frequencies.max()), estimate_error=True)
    refused = subprocess.run(command + ["-o", str(tmp_path / "no"), "--max-memory", str(job.total_bytes - 1)],
                             capture_output=True, text=True, check=False)
    assert refused.returncode == 1 and "more than the limit given" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1 and not (tmp_path / "no").exists()


def test_run_with_a_refinement_past_the_limit_warns_and_writes_or_under_strict_warnings_writes_nothing(tmp_path):
    """``lineanalog run`` of uniform-open at 6 Hz with the limit at its first run's count: by default the run
    completes, its one warning line naming the refinement not made; where warnings are errors
    (LINEANALOG_STRICT_WARNINGS and -W error, as this suite runs its commands) it stops with that message and
    leaves no output folder, not a half-written one."""
    import os
    from pathlib import Path

    origin = lineanalog.examples.load("uniform-open").origin
    if not (origin and os.path.exists(origin)):
        pytest.skip("the bundled netlist's file is not on disk")
    path = tmp_path / "open-6Hz.toml"
    text = Path(origin).read_text(encoding="utf-8")
    path.write_text(text.replace("frequency_range = { start = 0, stop = 20, count = 81 }", "frequencies = [6.0]"))
    limit = str(budget.estimate(lineanalog.read_netlist(path), 1, 6.0, estimate_error=True).total_bytes)
    command = ["-m", "lineanalog", "run", str(path), "--no-plots", "--max-memory", limit, "-o"]
    quiet = {k: v for k, v in os.environ.items() if k != "LINEANALOG_STRICT_WARNINGS"}
    done = subprocess.run([sys.executable, *command, str(tmp_path / "ok")], capture_output=True, text=True,
                          check=False, env=quiet)
    assert done.returncode == 0, done.stderr
    assert "cells was not made" in done.stderr and (tmp_path / "ok" / "results.npz").exists()
    strict = subprocess.run([sys.executable, "-W", "error", *command, str(tmp_path / "no")], capture_output=True,
                            text=True, check=False)
    assert strict.returncode == 1 and "cells was not made" in strict.stderr
    assert not (tmp_path / "no").exists()


@pytest.mark.parametrize("name", ["bifurcation", "fig5-tube"])
def test_a_small_network_is_counted_above_what_it_holds_and_within_three_times(name):
    """The small networks the count had put at 318 and 483 MB (they hold about 10 MB): the first solve and its
    estimate, then the residual, on the numpy path that a small ``run`` takes (numba is not loaded for it), against
    tracemalloc's peak of every array they make.  The bound: every term counts its arrays from above.  The factor:
    the largest term is the finer solve's chunk tables, counted at sixteen complex values per unknown and frequency
    where the numpy path's tables hold 6.2 (bifurcation) and 8.0 (fig5-tube: tracemalloc, a solve less its result
    arrays), so 2-2.6x; the results are counted as three arrays where T cells keep two (1.5x), the finer solve's
    pieces within 2x (above): the sum within 3x."""
    import tracemalloc

    from lineanalog.frequency import memory

    network = lineanalog.examples.load(name)
    f = network.frequencies
    job = budget.estimate(network, f.size, float(f.max()), estimate_error=True)
    lineanalog.solve(network, f=f, estimate_error=True, backend="numpy")  # (the imports' own allocations first)
    memory.release()
    tracemalloc.start()
    try:
        solution = lineanalog.solve(network, f=f, estimate_error=True, backend="numpy")
        solution.residual()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert solution.circuit.n_cells == job.cells  # (not refined: the first run is all there is)
    assert peak <= job.total_bytes <= 3 * peak


@pytest.mark.parametrize("shape", [None, "pi", "exact"])
def test_the_compiled_tables_bound_holds_every_bundled_networks_tables_and_their_refinements(shape):
    """budget.compiled_tables, made from a circuit's plan, against the tables its chunks take on the compiled path
    (compiled_tree.chunk_length's columns × its rows × 16 B) for that circuit and its estimate's (three times the
    cells; a refinement changes the counts, never a vessel's kind): a bound, which fails if a vessel whose cells are
    tabulated or Womersley cells were counted as having none, or a kind of column were left out; tight where the
    tables grow with the cells (exact cells: within 6 %; Womersley and π cells' tables within 14 %)."""
    pytest.importorskip("numba")
    from lineanalog.circuit.cells import build_circuit
    from lineanalog.frequency import error_estimate
    from lineanalog.frequency.compiled_tree import chunk_length, fused_plan, tree_plan
    from lineanalog.frequency.loops import loop_plan
    from lineanalog.frequency.solver import BLOCK

    for name in lineanalog.examples.names():
        network = lineanalog.examples.load(name)
        if network.source.mean_flow:
            continue  # (the numpy path's only)
        f = network.frequencies
        solution = lineanalog.solve(network, f=f[-1:], backend="compiled", shape=shape)
        bound = budget.compiled_tables(solution)
        circuit = solution.circuit
        fine = build_circuit(error_estimate._refined_network(circuit), float(f.max()), warn_cutoff=False)
        for c in (circuit, fine):
            plan = loop_plan(c) if solution.solver == "loops" else tree_plan(c)
            fused = fused_plan(c, plan)  # (no series table in its chunks of more than one block)
            series = 0 if fused and f.size > BLOCK else plan.z_extra.shape[0]
            columns = plan.ky + series + 4 * len(network.terminations) + 8 + 8 * plan.tabulated.size
            tables = 16 * columns * chunk_length(c, plan, f.size)
            counted = bound(c.n_nodes, c.n_branches, f.size, np.bincount(c.cell_vessel, minlength=len(network.vessels)))
            assert tables <= counted, (name, shape, c.n_cells)
            if plan.tabulated.size or (plan.womersley_groups and not fused):
                assert counted <= 1.15 * tables, (name, shape, c.n_cells)
    pwdb = lineanalog.solve(lineanalog.examples.load("pwdb-baseline"), f=[20.0], backend="compiled")
    assert budget.compiled_tables(pwdb)(6000, 6000, 81, [50] * 116) < 1e6  # its Voigt walls in the kernel: no table
