"""The result pool (lineanalog.frequency.memory): a dropped result's memory is reused, one still referenced never is.

Every test runs on a pool of its own that takes arrays of any size (the default pool takes those of 1 MiB and more,
which the small bundled networks never make)."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import lineanalog
from lineanalog.frequency import memory
from lineanalog.frequency.solver import compiled_available

needs_numba = pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
# (solver, backend, shape): both tree paths, the sparse solve, and π cells, whose flow samples are a third array
PATHS = [pytest.param(("tree", "compiled", None), marks=needs_numba), ("tree", "numpy", None),
         ("sparse", "numpy", None), pytest.param(("tree", "compiled", "pi"), marks=needs_numba)]


@pytest.fixture
def pool(monkeypatch):
    fresh = memory.ResultPool(min_bytes=0, max_kept_bytes=memory.MAX_KEPT_BYTES)
    monkeypatch.setattr(memory, "RESULTS", fresh)
    return fresh


def arrays(solution):
    return solution.pressure_nodes, solution.branch_flow, solution.flow_samples


def owner(array):
    return array.base if array.base is not None else array


def poison(solution):
    for array in arrays(solution):
        array[...] = np.nan


def solve(path, network, **options):
    method, backend, shape = path
    return lineanalog.solve(network, solver=method, backend=backend, shape=shape, **options)


@pytest.mark.parametrize("path", PATHS)
def test_a_dropped_result_is_reused_and_every_value_is_written_again(pool, path):
    network = lineanalog.examples.load("stergiopulos1992-55")
    fresh = solve(path, network)
    reference = [a.copy() for a in arrays(fresh)]
    owners = {id(owner(a)) for a in arrays(fresh)}
    poison(fresh)  # a value the solve failed to write would show
    del fresh
    again = solve(path, network)
    assert {id(owner(a)) for a in arrays(again)} == owners  # the same memory
    for a, b in zip(arrays(again), reference):
        np.testing.assert_array_equal(a, b)  # bit for bit: the same arithmetic on the same circuit


def test_a_result_still_referenced_is_never_reused(pool):
    network = lineanalog.examples.load("bifurcation")
    f = [1.0, 2.0, 3.0]
    kept = lineanalog.solve(network, f=f)
    column = lineanalog.solve(network, f=f).pressure_nodes[:, 2]  # a view outlives its Solution
    alive = [kept.pressure_nodes, kept.branch_flow, column]
    before = [a.copy() for a in alive]
    others = [lineanalog.solve(network, f=f) for _ in range(3)]
    everything = alive + [a for other in others for a in arrays(other)[:2]]
    for i, a in enumerate(everything):  # no two arrays alive share memory, within a result or across
        for b in everything[i + 1:]:
            assert not np.shares_memory(a, b)
    for a, b in zip(alive, before):
        np.testing.assert_array_equal(a, b)
    assert pool.kept_bytes > 0


def test_the_smallest_free_array_that_fits_is_taken_and_never_one_over_twice_the_size(pool):
    larger, _ = pool.empty((12,))
    smaller, _ = pool.empty((10,))
    huge, _ = pool.empty((100,))
    larger_id, smaller_id = id(owner(larger)), id(owner(smaller))  # ids: a reference would keep them in use
    del larger, smaller, huge
    array, reused = pool.empty((8,))
    assert reused and id(owner(array)) == smaller_id
    array2, reused2 = pool.empty((8,))
    assert reused2 and id(owner(array2)) == larger_id  # the smaller one is in use
    array3, reused3 = pool.empty((8,))
    assert not reused3  # only the huge one is free: a small result must not hold on to it
    empty, reused_empty = pool.empty((5, 0))
    assert not reused_empty and empty.shape == (5, 0)


def test_the_pool_keeps_at_most_its_limit_and_forgets_free_arrays_first():
    pool = memory.ResultPool(min_bytes=0, max_kept_bytes=16 * 100)  # a hundred complex values
    in_use, _ = pool.empty((40,))
    free, _ = pool.empty((40,))
    del free
    newest, _ = pool.empty((50,))  # 130 values: the free one goes, the one in use stays
    assert pool.kept_bytes == 16 * 90
    assert any(o is owner(in_use) for o in pool._owners)
    too_big, reused = pool.empty((101,))
    assert not reused and pool.kept_bytes == 16 * 90  # larger than the whole pool: a plain array
    more, _ = pool.empty((60,))  # 150 values, none free: the oldest in use go first, and stay valid
    assert pool.kept_bytes == 16 * 60
    assert not any(o is owner(in_use) for o in pool._owners)
    in_use[...] = 1.0
    assert np.all(in_use == 1.0)


def test_pooling_off_in_one_thread_and_release(pool):
    network = lineanalog.examples.load("bifurcation")
    lineanalog.solve(network)
    kept = pool.kept_bytes
    assert kept > 0
    seen = []
    with memory.pooling(False):
        solution = lineanalog.solve(network)
        other = threading.Thread(target=lambda: seen.append(pool.empty((4,))[0]))
        other.start()
        other.join()
    assert all(not any(owner(a) is o for o in pool._owners) for a in arrays(solution))
    assert any(owner(seen[0]) is o for o in pool._owners)  # the other thread still pooled
    assert pool.enabled
    seen.clear()
    memory.release()
    assert pool.kept_bytes == 0


@needs_numba
def test_solves_in_threads_at_once_never_share_memory(pool):
    """Each thread solves at its own frequencies, so two threads handed the same memory would overwrite each
    other's numbers.  The pool's lock is what prevents it; without the lock the race lies within a few bytecodes
    under the GIL, which this test checks the outcome of but cannot force."""
    network = lineanalog.examples.load("stergiopulos1992-55")
    frequencies = [np.linspace(0.1 + t, 10.0 + t, 40) for t in range(4)]
    references = [lineanalog.solve(network, f=f).pressure_nodes.copy() for f in frequencies]
    results, errors = [], []

    def work(t):
        try:
            for _ in range(10):
                solution = lineanalog.solve(network, f=frequencies[t])
                results.append(solution)
                if len(results) > 4:
                    results.pop(0)  # dropped while other threads take arrays
                np.testing.assert_array_equal(solution.pressure_nodes, references[t])
        except Exception as error:  # noqa: BLE001 - reported below, on the main thread
            errors.append(error)

    threads = [threading.Thread(target=work, args=(t,)) for t in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors, errors
    for i, a in enumerate(results):
        for b in results[i + 1:]:
            assert not np.shares_memory(a.pressure_nodes, b.pressure_nodes)
