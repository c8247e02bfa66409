"""The solution's array helpers against the plain numpy they replace, bit for bit: interpolation along a vessel
at all frequencies at once against ``np.interp`` per frequency, and the residual's scatter of branch flows onto
nodes against ``np.add.at``/``np.subtract.at``.  Both do the same IEEE operations in the same order as the loops
they replace (np.interp: the sample at a sample, ``slope·(s − s_j) + p_j`` between, the end sample outside; the
scatter: each node's terms in the order of the branches), so equality is exact, not within a tolerance."""

import numpy as np
import pytest

import lineanalog
from lineanalog.circuit.cells import build_circuit
from lineanalog.frequency.assembly import assemble, assemble_injected
from lineanalog.frequency.solution import SCATTER_RUN, _scatter_plan, _scatter_rows, _scatter_runs, _take_rows


def _loop_interpolation(solution, vessel, s):
    positions, values = solution.pressure_profile(vessel)
    s = np.atleast_1d(s)
    return np.array([np.interp(s, positions, row.real) + 1j * np.interp(s, positions, row.imag) for row in values])


@pytest.mark.parametrize("name", ["dog-aorta-fig6", "circle-of-willis", "uniform-open"])
def test_pressure_along_a_vessel_is_np_interp_per_frequency(name):
    network = lineanalog.examples.load(name)
    solution = lineanalog.solve(network)
    rng = np.random.default_rng(7)
    for vessel in network.vessels:
        positions, _ = solution.pressure_profile(vessel.name)
        length = vessel.length
        s = np.concatenate([positions, rng.random(9) * length, [0.0, length, -1e-13 * length,
                                                              length * (1 + 1e-13)]])
        got = solution.pressure(vessel.name, s)
        assert got.tobytes() == _loop_interpolation(solution, vessel.name, s).tobytes(), vessel.name
        one = solution.pressure(vessel.name, float(s[-5]))
        assert one.shape == (solution.f.size,)
        assert one.tobytes() == _loop_interpolation(solution, vessel.name, s[-5])[:, 0].tobytes()


@pytest.mark.parametrize("seed", range(40))
def test_scatter_rows_is_ufunc_at(seed):
    rng = np.random.default_rng(seed)
    n, m, nf = int(rng.integers(1, 40)), int(rng.integers(0, 90)), int(rng.integers(1, 5))
    index = rng.integers(0, n, m)  # repeated nodes, as at a junction
    target = rng.standard_normal((n, nf)) + 1j * rng.standard_normal((n, nf))
    values = (rng.standard_normal((m, nf)) + 1j * rng.standard_normal((m, nf))) * 10.0 ** rng.uniform(-9, 9, m)[:, None]
    for operation in (np.add, np.subtract):
        expected = target.copy()
        operation.at(expected, index, values)
        got = target.copy()
        _scatter_rows(got, index, values, operation)
        assert got.tobytes() == expected.tobytes()


def _cell_like_index(rng, n):
    """Row indices as a circuit's branch ends are numbered: runs of consecutive nodes (a vessel's cells, some longer
    than SCATTER_RUN, some shorter), joined at repeated junction nodes, in a shuffled order of the runs."""
    pieces, start = [], 0
    while start < n:
        length = int(rng.integers(1, 3 * SCATTER_RUN))
        pieces.append(np.arange(start, min(start + length, n)))
        if rng.random() < 0.5:
            pieces.append(rng.integers(0, n, int(rng.integers(1, 4))))  # junctions: nodes met again
        start += length
    rng.shuffle(pieces)
    return np.concatenate(pieces)


@pytest.mark.parametrize("seed", range(40))
def test_scatter_and_gather_by_runs_are_ufunc_at_and_take(seed):
    """The runs of consecutive rows applied as slices (:func:`_scatter_runs`) do, element by element, the
    operations of ``ufunc.at`` and of the gather in the same order, so the bits are equal (not within a
    tolerance)."""
    rng = np.random.default_rng(seed)
    n, nf = int(rng.integers(1, 120)), int(rng.integers(1, 5))
    index = _cell_like_index(rng, n)
    m = index.size
    target = rng.standard_normal((n, nf)) + 1j * rng.standard_normal((n, nf))
    values = (rng.standard_normal((m, nf)) + 1j * rng.standard_normal((m, nf))) * 10.0 ** rng.uniform(-9, 9, m)[:, None]
    plan = _scatter_plan(index)
    runs = _scatter_runs(index, plan)
    assert seed > 0 or any(slices for slices, _ in runs)  # (the slices are exercised)
    for operation in (np.add, np.subtract):
        expected = target.copy()
        operation.at(expected, index, values)
        got = target.copy()
        _scatter_rows(got, index, values, operation, plan, runs)
        assert got.tobytes() == expected.tobytes()
    every = _scatter_runs(index, [np.arange(m)])[0]
    assert _take_rows(target, index, every).tobytes() == target[index].tobytes()
    start = values.copy()
    assert (_take_rows(target, index, every, np.subtract, out=start).tobytes()
            == (values - target[index]).tobytes())


@pytest.mark.parametrize("name", ["bifurcation", "fig5-tube-mean-flow", "uniform-matched"])
def test_assemble_injected_is_assemble_with_the_injection_per_node(name):
    """The injected flows kept per node are the nonzero columns of assemble's injection array, and every other
    value is the same array."""
    network = lineanalog.examples.load(name)
    circuit = build_circuit(network, float(network.frequencies.max()))
    f = network.frequencies
    whole = assemble(circuit, f)
    parts, injected = assemble_injected(circuit, f)
    rebuilt = np.zeros_like(whole.injection)
    for index, flow in injected.items():
        rebuilt[:, index] = flow
    assert rebuilt.tobytes() == whole.injection.tobytes()
    assert parts.injection is None
    for field in ("omega", "series", "shunt", "cell_shunt"):
        assert getattr(parts, field).tobytes() == getattr(whole, field).tobytes(), field
    assert whole.fixed.keys() == parts.fixed.keys()
