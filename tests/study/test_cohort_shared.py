"""The cohort's shared circuit (lineanalog.study.cohort.SharedCircuit): every subject's cells formed from the rules'
arrays on one topology equal the cells ``build_circuit`` makes of the subject's own network, its solve by the
compiled loop kernel equals ``lineanalog.solve`` of that network, the exact cells converge at second order, and
the store written by two Dask workers directly equals the serial one bit for bit, a killed worker included."""

from __future__ import annotations

import numpy as np
import pytest

from lineanalog.circuit.cells import build_circuit
from lineanalog.errors import StudyError
from lineanalog.study import cohort as co
from lineanalog.study import open_results
from lineanalog.time.periodic import flow_driven

EPS = np.finfo(float).eps
NUMBERS = [1, 7, 2000, 4374]


@pytest.fixture(scope="module")
def cohort():
    return co.generate(co.read_subjects().select(NUMBERS))


def kernel():
    from lineanalog.frequency.loops import loop_kernel

    module = loop_kernel("auto", True)
    if module is None:
        pytest.skip("the shared-circuit solve runs the compiled loop kernel (numba)")
    return module


def value_bound(counts):
    """|cell value / build_circuit's − 1| allowed.  The closed forms (L, R) and the sums are a dozen roundings of
    ε/2 each (16 ε).  The cell edges: build_circuit forms k·(l/n), here (k/n)·l, each within ε·l of the exact edge,
    so a width l/n differs by up to 4 ε l / (l/n) = 4 n ε relatively.  The compliance's 6-point Gauss–Legendre
    remainder, (n!)⁴ h^13 f^(12) / (13 ((2n)!)³) = 1.9e-16 h^13 f^(12), is below ε: on a piece (a tenth of a
    segment at most) r and c change by under 10 %, so the analytic r²/c² has f^(12) ≤ 12! f (0.1/h)^12, and
    1.9e-16 · 4.8e8 · 1e-12 · f h ≪ ε f h."""
    return (4 * int(np.max(counts)) + 16) * EPS


@pytest.mark.parametrize("cells", ["rule-0.3", "exact-4", "T-3"])
def test_shared_cells_are_each_subjects_own(cohort, cells):
    shape, count, tolerance = co.parse_cells(cells)
    counts = co.rule_counts(cohort, 50, tolerance) if count is None else [count] * 116
    shared = co.shared_circuit(cohort.template, cells, counts)
    values = co.cell_values(shared, cohort, slice(None))
    for k in range(cohort.n):
        own = build_circuit(flow_driven(cohort.network(k)), shape=shape, counts=[int(c) for c in counts],
                            warn_cutoff=False)
        assert own.n_cells == shared.n_cells
        np.testing.assert_array_equal(own.branch_from, shared.circuit.branch_from)
        for mine, theirs in ((values["L"][k], own.cell_inertance), (values["C"][k], own.cell_compliance),
                             (values["R"][k], own.cell_resistance)):
            assert np.max(np.abs(mine / theirs - 1.0)) <= value_bound(counts)


@pytest.mark.parametrize("cells", ["rule-0.3", "exact-4"])
def test_shared_solve_is_lineanalog_solve(cohort, cells):
    """solve_shared against lineanalog.solve of the subject's own network and circuit.  The two differ by the
    element values (value_bound) and by rounding in two eliminations of the same order, each with a backward error
    under the loop check's limit (both checked).  How much the network's response moves for element changes of
    that size is measured here (every value perturbed by ±δ at random), so the tolerance is 4 × that response
    plus the two backward errors carried by the same factor."""
    module = kernel()
    shape, count, tolerance = co.parse_cells(cells)
    counts = co.rule_counts(cohort, 50, tolerance) if count is None else [count] * 116
    shared = co.shared_circuit(cohort.template, cells, counts)
    values = co.cell_values(shared, cohort, slice(None))
    rng = np.random.default_rng(1)
    delta = value_bound(counts) + 2 * shared.limit
    for k in (0, cohort.n - 1):
        network = cohort.network(k)
        f = np.arange(51) * cohort.subjects.table["hr"][k] / 60.0
        zin, pressure, flow = co.solve_shared(shared, cohort, values, k, f, module)
        moved = {key: (v * (1.0 + delta * rng.choice([-1.0, 1.0], v.shape)) if v.ndim == 2 else v)
                 for key, v in values.items()}
        z2, p2, _ = co.solve_shared(shared, cohort, moved, k, f, module)
        response = max(np.max(np.abs(z2 / zin - 1)), np.max(np.abs(p2 - pressure)) / np.max(np.abs(pressure)))
        tol = 4 * max(response, delta)
        z_ref, p_ref, q_ref = co._solve_subject_network(shared, network, f)
        assert np.max(np.abs(zin / z_ref - 1)) <= tol
        assert np.max(np.abs(pressure - p_ref)) <= tol * np.max(np.abs(p_ref))
        assert np.max(np.abs(flow - q_ref)) <= tol * np.max(np.abs(q_ref))


def test_exact_cells_converge_at_second_order(cohort):
    """Exact cells on a taper are second order (lineanalog.circuit.cells.cells_for_tolerance): Z_in of subject 1
    with N = 4, 8, 16 cells per segment; the observed order log2(e(N)/e(2N)), e(N) = |Z_N − Z_2N|, tends to 2 —
    between 1.8 and 2.2 once the cells resolve the shortest waves (the next term is O(N⁻⁴): at N = 8 it moves the
    order by under 0.1 for a leading-term ratio of 4)."""
    module = kernel()
    f = np.arange(51) * cohort.subjects.table["hr"][0] / 60.0
    z = {}
    for n in (4, 8, 16, 32):
        shared = co.shared_circuit(cohort.template, f"exact-{n}", [n] * 116)
        z[n] = co.solve_shared(shared, cohort, co.cell_values(shared, cohort, slice(0, 1)), 0, f, module)[0]
    e = {n: np.max(np.abs(z[2 * n] / z[n] - 1)) for n in (4, 8, 16)}
    order = np.log2(e[8] / e[16])
    assert 1.8 <= order <= 2.2, order


def test_bad_cells_are_one_error():
    for text in ("exact", "exact-0", "exact-x", "rule-2", "rule-", "pi-3", "T-1.5"):
        with pytest.raises(StudyError, match="cells must be"):
            co.parse_cells(text)


SUBJECTS = [1, 7, 100, 2000, 3000, 4374]


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "cohort.zarr"
    co.run_cohort(out, subjects=SUBJECTS, harmonics=12, chunk_size=1, cells="exact-2")
    return open_results(out)


def same_bits(a, b):
    for name in list(a.data_vars):
        if name == "message":
            assert [str(m) for m in a[name].values] == [str(m) for m in b[name].values]
            continue
        assert a[name].values.tobytes() == b[name].values.tobytes(), name


def test_workers_write_the_store_themselves(tmp_path, client, serial):
    out = tmp_path / "cohort.zarr"
    run = co.run_cohort(out, subjects=SUBJECTS, harmonics=12, chunk_size=1, cells="exact-2", client=client)
    assert run.executor == "dask" and run.computed == len(SUBJECTS) and run.write_seconds > 0
    same_bits(open_results(out), serial)
    assert open_results(out).attrs["complete"] == 1


def test_a_killed_worker_and_a_resume_lose_nothing(tmp_path, client, serial, worker_killer):
    """One worker killed (SIGKILL) while chunks are in flight: the scheduler recomputes its tasks, whose writes
    (a chunk's region, its marker last) are made again whole; then a run stopped after two chunks resumes on the
    workers.  Both end with the serial numbers (last in the file: it leaves the cluster with a new worker)."""
    out = tmp_path / "stopped.zarr"

    def stop(info):
        if info.chunks_done >= 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        co.run_cohort(out, subjects=SUBJECTS, harmonics=12, chunk_size=1, cells="exact-2", on_chunk=stop)
    resumed = co.run_cohort(out, subjects=SUBJECTS, harmonics=12, chunk_size=1, cells="exact-2", client=client,
                            resume=True)
    assert resumed.skipped >= 2 and resumed.computed == len(SUBJECTS) - resumed.skipped
    same_bits(open_results(out), serial)

    out = tmp_path / "killed.zarr"
    co.run_cohort(out, subjects=SUBJECTS, harmonics=12, chunk_size=1, cells="exact-2", client=client,
                  on_chunk=worker_killer.on_chunk)
    assert worker_killer.killed
    same_bits(open_results(out), serial)
