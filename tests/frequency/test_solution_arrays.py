"""The solution's array helpers against the plain numpy they replace, bit for bit: interpolation along a vessel
at all frequencies at once against ``np.interp`` per frequency, and the residual's scatter of branch flows onto
nodes against ``np.add.at``/``np.subtract.at``.  Both do the same IEEE operations in the same order as the loops
they replace (np.interp: the sample at a sample, ``slope·(s − s_j) + p_j`` between, the end sample outside; the
scatter: each node's terms in the order of the branches), so equality is exact, not within a tolerance."""

import numpy as np
import pytest

import lineanalog
from lineanalog.frequency.solution import _scatter_rows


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
