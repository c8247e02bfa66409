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


@pytest.mark.parametrize("name, count", [("adan56", 1000), ("pwdb-baseline", 81)])
def test_a_run_with_the_error_estimate_holds_what_the_estimate_counts(name, count, monkeypatch):
    """What a ``run`` holds at its peak (the solve with its estimate, then the residual), from the arrays it makes:
    the result arrays and the finer solve's pieces by their nbytes, everything lineanalog allocates by tracemalloc's
    count of bytes (the same for the same code on any machine: no resident-memory figure, which is the machine's).
    The estimate leaves out the interpreter's and the libraries' own memory (lineanalog.frequency.budget's
    docstring: 170-230 MB measured).  adan56 at 1000 f is the large case (pieces of the finer solve, and no
    refinement fits); pwdb-baseline at 81 f is refined (its tolerance rule) while the first solution is held."""
    import importlib.util
    import tracemalloc

    from lineanalog.compiled import numba_allowed
    from lineanalog.frequency import error_estimate, memory

    network = lineanalog.examples.load(name)
    f = np.linspace(0.0, 20.0, count)
    if numba_allowed() and importlib.util.find_spec("numba") is not None:
        # numba's import and the kernels' loads before the count: the library's, not the job's
        lineanalog.solve(network, f=f[:2], backend="compiled", estimate_error=True)
    elif count >= 1000:
        pytest.skip("the numpy path's finer solve of adan56 at 1000 f takes minutes")
    job = budget.estimate(network, f.size, float(f.max()), estimate_error=True)
    pieces, finer = [], error_estimate._finer_solve

    def recording(solution, fine_network, fine_circuit, solve):
        def piece(*args, **options):
            fine = solve(*args, **options)
            pieces.append((fine.f.size, _held(fine)))
            return fine
        return finer(solution, fine_network, fine_circuit, piece)

    monkeypatch.setattr(error_estimate, "_finer_solve", recording)
    memory.release()
    tracemalloc.start()
    try:
        solution = lineanalog.solve(network, f=f, estimate_error=True)
        solution.residual()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    refined = solution.circuit.n_cells > job.cells
    assert refined == (name == "pwdb-baseline")  # (so that both kinds of run are what is tested)
    first_rows, first_piece = pieces[0]  # the first estimate's finer solve (of the unrefined network)
    # its pieces are those the estimate counts, by the same rule: frequencies exactly; bytes from above, within the
    # estimate's three arrays where T cells on the compiled path keep two (3/2 when nodes ≈ branches), its counts
    # above the circuit's by at most a node per network node and a branch per vessel: within 2x
    assert first_rows == job.fine_frequencies and first_piece <= job.fine_bytes <= 2 * first_piece
    if refined:  # a refinement's solve and its pieces, counted apart
        assert 0 < max(p for _, p in pieces[1:]) + _held(solution) <= job.refinement_bytes
    else:
        assert _held(solution) <= job.result_bytes <= 2 * _held(solution)  # (the same counts)
    assert job.total_bytes >= peak  # every array a run makes, at its peak, within the estimate
    if not refined:
        # and not a loose bound on the large case: within 2x (as the results and pieces are), though its chunk
        # tables are counted at the numpy path's bound (CHUNK_TABLE_BYTES), where the compiled path's are smaller
        assert job.total_bytes <= 2 * peak


def _held(solution) -> int:
    """Bytes of a Solution's result arrays (T cells' flow samples are the branch flows themselves)."""
    held = solution.pressure_nodes.nbytes + solution.branch_flow.nbytes
    return held + (0 if solution.flow_samples is solution.branch_flow else solution.flow_samples.nbytes)
