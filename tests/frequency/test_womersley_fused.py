"""The solves of Womersley trees with the viscous corrections formed block by block inside the compiled call
(lineanalog.frequency.kernels.womersley: input only, every node with its backward error, chosen sites) against
the tabulated path they replace.

Both make every value by the same operations in the same order: φ(α) value by value (bessel_ratio._factor_row and
its one-piece form give each value's bits whatever its neighbours, tests/physics/test_bessel_ratio.py), the sums
Σ R_k φ in the map's order into the same columns, and the same forward sweep reading them.  So the rounding bound
of the difference is zero: the input impedance, the source's pressure and, with a back substitution, every
pressure and flow asked for (and the backward error of an every-node solve) must be equal bit for bit, at 0 Hz,
in a short last block of lanes, on one thread group and on two.
"""

import warnings

import numpy as np
import pytest

import lineanalog
import lineanalog.compiled
import lineanalog.examples
from conftest import check_invariants
from lineanalog.circuit.cells import CutoffWarning, build_circuit
from lineanalog.frequency import compiled_tree

pytest.importorskip("numba")
if not lineanalog.compiled.numba_allowed():  # LINEANALOG_NO_NUMBA: no compiled path to compare
    pytest.skip("the compiled kernels are turned off", allow_module_level=True)
kernels = pytest.importorskip("lineanalog.frequency.kernels")
fused = pytest.importorskip("lineanalog.frequency.kernels.womersley")


def _womersley_trees():
    names = []
    for name in lineanalog.examples.names():
        network = lineanalog.examples.load(name)
        if any(v.viscous == "womersley" for v in network.vessels):
            names.append(name)
    return names


WOMERSLEY_NETWORKS = _womersley_trees()


def _circuit(network):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CutoffWarning)
        return build_circuit(network, float(np.max(network.frequencies)))


def _both(network, circuit, f, monkeypatch, outputs="input"):
    """(fused, tabulated) solutions, and how many chunks the fused kernels solved."""
    calls = []
    def counted(solve):
        def call(*args, **kwargs):
            calls.append(1)
            return solve(*args, **kwargs)
        return call

    for name in ("womersley_input_solve", "womersley_tree_solve"):
        monkeypatch.setattr(fused, name, counted(getattr(fused, name)))
    monkeypatch.setattr(compiled_tree, "FUSED_WOMERSLEY", True)
    a = lineanalog.solve(network, f=f, circuit=circuit, outputs=outputs)
    monkeypatch.setattr(compiled_tree, "FUSED_WOMERSLEY", False)
    b = lineanalog.solve(network, f=f, circuit=circuit, outputs=outputs)
    return a, b, len(calls)


def _bits(values):
    return np.ascontiguousarray(values).view(np.float64)


def test_every_bundled_womersley_network_is_checked():
    """The list below is not empty and holds the 55-artery tree (guards the parametrisation)."""
    assert "stergiopulos1992-55" in WOMERSLEY_NETWORKS


@pytest.mark.parametrize("name", WOMERSLEY_NETWORKS)
def test_fused_input_impedance_equals_the_tabulated_path_bit_for_bit(name, monkeypatch):
    """0 Hz first, then 36 frequencies to the netlist's highest: two full blocks of 16 lanes and a short one of 5.
    Networks with loops go by the loop path, which has no fused form: the fused kernel must not be called."""
    network = lineanalog.examples.load(name)
    circuit = _circuit(network)
    f_max = float(np.max(network.frequencies))
    f = np.r_[0.0, np.linspace(f_max / 36, f_max, 36)]
    a, b, calls = _both(network, circuit, f, monkeypatch)
    assert calls == (1 if circuit.is_tree else 0)
    assert np.array_equal(_bits(a.input_impedance()), _bits(b.input_impedance()))
    assert np.array_equal(_bits(a.source_pressure), _bits(b.source_pressure))
    assert np.all(np.isfinite(a.input_impedance()[1:]))


def test_two_thread_groups_and_several_chunks_give_the_same_bits(monkeypatch):
    """Enough frequencies × nodes for two thread groups (kernels take blocks from a shared counter), in chunks of
    48 (whole blocks and a short last chunk of 7, one block, which the tabulated path solves)."""
    network = lineanalog.examples.load("stergiopulos1992-55")
    circuit = _circuit(network)
    f = np.linspace(0.0, float(np.max(network.frequencies)), 151)
    assert f.size * circuit.n_nodes >= 50_000  # kernels.tree_solve's threshold for a second group
    calls = []
    solve = fused.womersley_input_solve
    monkeypatch.setattr(fused, "womersley_input_solve", lambda *a, **k: calls.append(1) or solve(*a, **k))
    zin = {}
    for on in (True, False):
        monkeypatch.setattr(compiled_tree, "FUSED_WOMERSLEY", on)
        for chunk in (None, 48):
            zin[on, chunk] = lineanalog.solve(network, f=f, circuit=circuit, outputs="input",
                                              chunk_size=chunk).input_impedance()
    assert len(calls) == 1 + 3  # one chunk, then 48 + 48 + 48 (+ 7: one block, by the tabulated path)
    reference = _bits(zin[False, None])
    for value in zin.values():
        assert np.array_equal(_bits(value), reference)
    # every node likewise (the last chunk's one block by the tabulated path, in the same solution)
    full = {}
    solve_full = fused.womersley_tree_solve
    monkeypatch.setattr(fused, "womersley_tree_solve", lambda *a, **k: calls.append(2) or solve_full(*a, **k))
    for on in (True, False):
        monkeypatch.setattr(compiled_tree, "FUSED_WOMERSLEY", on)
        for chunk in (None, 48):
            full[on, chunk] = lineanalog.solve(network, f=f, circuit=circuit, chunk_size=chunk)
    assert calls.count(2) == 1 + 3
    reference = full[False, None]
    for value in full.values():
        assert np.array_equal(_bits(value.pressure_nodes), _bits(reference.pressure_nodes))
        assert np.array_equal(_bits(value.branch_flow), _bits(reference.branch_flow))
    check_invariants(full[True, 48])


def test_a_fused_trees_chunks_count_no_series_table(monkeypatch):
    """The fused kernels make no (frequencies × branches) table of corrections, so chunk_length gives a Womersley
    tree they take its whole sweep in one chunk: the 55-artery tree's 1000 frequencies in one, where the tabulated
    path's table of a column per branch keeps its chunks within CHUNK_BYTES."""
    network = lineanalog.examples.load("stergiopulos1992-55")
    circuit = _circuit(network)
    plan = compiled_tree.tree_plan(circuit)
    assert compiled_tree.fused_plan(circuit, plan)
    assert compiled_tree.chunk_length(circuit, plan, 1000) == 1000
    monkeypatch.setattr(compiled_tree, "FUSED_WOMERSLEY", False)
    assert not compiled_tree.fused_plan(circuit, plan)
    tabulated = compiled_tree.chunk_length(circuit, plan, 1000)
    assert tabulated < 1000 and 16 * tabulated * plan.z_extra.shape[0] <= compiled_tree.CHUNK_BYTES


def test_the_fused_kernel_is_taken_only_where_it_applies(monkeypatch):
    """Every node, a site other than the source, the input impedance alone or with the source's pressure: the
    fused kernels from two blocks of frequencies on; one block by the tabulated path (which can split it over two
    threads: kernels._split_forward, kernels._split_back), and a tree with a series part other than Womersley's
    (a lumped element between two nodes) too."""
    network = lineanalog.examples.load("boileau2015-aortic-bifurcation")
    circuit = _circuit(network)
    f = np.linspace(0.0, float(np.max(network.frequencies)), 21)
    assert _both(network, circuit, f, monkeypatch, outputs="all")[2] == 1
    site = next(iter(network.terminations))  # a terminated end, not the source
    assert _both(network, circuit, f, monkeypatch, outputs=[site])[2] == 1
    assert _both(network, circuit, f, monkeypatch, outputs=[network.source.node])[2] == 1
    assert _both(network, circuit, f, monkeypatch)[2] == 1
    for outputs in ("all", "input", [site]):  # one block of lanes: the tabulated path
        assert _both(network, circuit, f[:kernels.LANES], monkeypatch, outputs=outputs)[2] == 0
    lumped = lineanalog.examples.load("bifurcation-lumped-load")  # lossless: no Womersley map at all
    assert _both(lumped, _circuit(lumped), f, monkeypatch, outputs="all")[2] == 0


def _same(a, b):
    return np.array_equal(_bits(a), _bits(b))


@pytest.mark.parametrize("name", [name for name in WOMERSLEY_NETWORKS
                                  if build_circuit(lineanalog.examples.load(name), 1.0).is_tree])
def test_fused_every_node_solve_equals_the_tabulated_path_bit_for_bit(name, monkeypatch):
    """Every node of every bundled Womersley tree, 0 Hz first, then 36 frequencies (two full blocks of lanes and a
    short one of 5): every pressure, flow and flow sample the same bits as the tabulated path's, the solution
    passing the invariants (Kirchhoff's laws to rounding, conservation at the junctions, passivity).  Then the
    chosen-sites kernel at a terminated end, a vessel's middle and the source (pressures and flows)."""
    network = lineanalog.examples.load(name)
    circuit = _circuit(network)
    f_max = float(np.max(network.frequencies))
    f = np.r_[0.0, np.linspace(f_max / 36, f_max, 36)]
    a, b, calls = _both(network, circuit, f, monkeypatch, outputs="all")
    assert calls == 1
    assert _same(a.pressure_nodes, b.pressure_nodes) and _same(a.branch_flow, b.branch_flow)
    assert _same(a.flow_samples, b.flow_samples)
    assert _same(a.input_impedance(), b.input_impedance())
    check_invariants(a)
    vessel = network.vessels[len(network.vessels) // 2].name
    sites = [next(iter(network.terminations)), (vessel, 0.5 * network.vessels[len(network.vessels) // 2].length),
             network.source.node]
    a, b, calls = _both(network, circuit, f, monkeypatch, outputs=sites)
    assert calls == 1
    assert a.pressures.keys() == b.pressures.keys() and len(a.pressures) == 3 and len(a.flows) == 1
    for key in a.pressures:
        assert _same(a.pressures[key], b.pressures[key])
    for key in a.flows:
        assert _same(a.flows[key], b.flows[key])
    assert _same(a.source_pressure, b.source_pressure) and _same(a.input_impedance(), b.input_impedance())


def _kernel_pair(circuit, f):
    """(fused, tabulated) input impedance and status of the compiled kernels called directly (``f`` may be
    negative and in any order here: :func:`lineanalog.solve` takes f >= 0 only), on one thread group."""
    omega = 2.0 * np.pi * f
    plan = compiled_tree.tree_plan(circuit)
    xz, xy, _, boundary = compiled_tree._plan_tables(circuit, plan, f, omega)
    xz = xz.copy()  # the kept buffer is reused
    root = np.ascontiguousarray(boundary.pressure if boundary.root_mode == 1 else boundary.injection)
    source = np.ascontiguousarray(boundary.source_admittance)
    none = np.empty((f.size, 0), dtype=complex)
    zin_t = np.empty(f.size, dtype=complex)
    status_t = kernels.tree_solve(plan, omega, xz, xy, boundary.root_mode, root, source, none, none, zin_t,
                                  full=False, threads=1)
    zin_f = np.empty(f.size, dtype=complex)
    status_f = fused.womersley_input_solve(plan, omega, compiled_tree.fused_viscous_arguments(plan, omega), xy,
                                           boundary.root_mode, root, source, none, zin_f, threads=1)
    return zin_f, status_f, zin_t, status_t, plan


def _full_pair(circuit, f, threads):
    """(fused, tabulated) outputs of an every-node solve by the compiled kernels called directly, each as
    (pressures, flows, input impedance, status, backward error, its row): the tabulated path's
    ``kernels.tree_solve`` with the table, then ``kernels.backward_error``; the fused kernel with both inside."""
    omega = 2.0 * np.pi * f
    plan = compiled_tree.tree_plan(circuit)
    xz, xy, _, boundary = compiled_tree._plan_tables(circuit, plan, f, omega)
    xz = xz.copy()  # the kept buffer is reused
    root = np.ascontiguousarray(boundary.pressure if boundary.root_mode == 1 else boundary.injection)
    source = np.ascontiguousarray(boundary.source_admittance)
    out = []
    for form in ("fused", "table"):
        p = np.empty((f.size, circuit.n_nodes), dtype=complex)
        q = np.empty((f.size, circuit.n_branches), dtype=complex)
        zin = np.empty(f.size, dtype=complex)
        eta, row = np.full(f.size, np.nan), np.full(f.size, -1, dtype=np.int64)
        if form == "table":
            status = kernels.tree_solve(plan, omega, xz, xy, boundary.root_mode, root, source, p, q, zin, full=True,
                                        threads=threads)
            kernels.backward_error(plan, circuit, omega, xz, xy, boundary.root_mode, root, source, p, q, eta, row,
                                   kernels._on_two_threads)
        else:
            residual = (circuit.branch_from, circuit.branch_to) + kernels.residual._node_order(
                plan, circuit.n_nodes, circuit.n_branches, boundary.root_mode)
            status = fused.womersley_tree_solve(plan, omega, compiled_tree.fused_viscous_arguments(plan, omega), xy,
                                                boundary.root_mode, root, source, p, q, zin, full=True,
                                                residual=residual, eta=eta, row=row, threads=threads)
        out.append((p, q, zin, status, eta, row))
    return out


def _band_of(alpha):
    """The Chebyshev piece of each α (bessel_ratio._chebyshev_piece, written out in numpy)."""
    return np.where(alpha < 8, np.floor(alpha), np.where(alpha < 32, 8 + np.floor((alpha - 8) / 2),
                                                         20 + np.floor((alpha - 32) / 8)))


def test_every_way_of_forming_the_block_factors_gives_the_tables_bits():
    """The fused kernel forms φ per area and block of lanes by one Chebyshev run, two or more runs (the block's
    α crossing pieces' edges), one run for lanes out of order in one piece, or, for anything else, value by
    value (bessel_ratio._factor_row: lanes out of order in several pieces, α <= 1 by the series, α >= 128 by
    Hankel's expansion), conjugated for ω < 0; the runs of neighbouring areas are summed together; and blocks in
    order whose s_f spans more than ``WIDE_BLOCK`` lane by lane, each lane's row of areas by _factor_row
    (``_lane_rows``).  Each value must keep the bits the tabulated path gives it (rounding bound zero, as above).
    The frequencies below make every one of these happen, which is checked first from the α of the plan's areas
    (so the comparison cannot pass by missing a path)."""
    from lineanalog.physics.bessel_ratio import viscous_speeds

    network = lineanalog.examples.load("stergiopulos1992-55")
    circuit = _circuit(network)
    lanes = kernels.LANES
    rng = np.random.default_rng(7)
    f = np.concatenate([np.linspace(10.0, 11.0, lanes),  # in order: each area in one piece or two
                        np.r_[0.0, np.linspace(150.0, 200.0, lanes - 1)],  # 0 Hz (the series), Hankel's range
                        -np.linspace(10.0, 12.0, 2 * lanes),  # ω < 0: conjugated
                        rng.permutation(np.geomspace(1e-4, 50.0, 2 * lanes)),  # out of order, α <= 1
                        rng.permutation(np.linspace(10.0, 10.3, lanes)),  # out of order, many areas in one piece
                        np.linspace(1.0, 8.0, lanes),  # in order and wide: lane by lane, 0 Hz not among them
                        np.linspace(20.0, 26.0, lanes),  # in order, narrow: an area's runs over three pieces
                        [7.0, 3.0, 5.0]])  # a short last block
    plan = compiled_tree.tree_plan(circuit)
    radius = np.concatenate([np.sqrt(areas / np.pi) for _, _, areas in plan.womersley_groups])
    speed, _ = viscous_speeds(2.0 * np.pi * f, plan.womersley_groups)
    alpha = radius[None, :] * speed[:, :1]  # one blood
    assert alpha[lanes:2 * lanes].max() >= 128 and 0 < alpha[alpha > 0].min() <= 1
    first = alpha[:lanes]
    band = _band_of(first)
    fitted = np.all((first > 1) & (first < 128), axis=0)
    one = np.all(band == band[0], axis=0)
    two = ~one & (np.sum(band == band[0], axis=0) + np.sum(band == band[-1], axis=0) == lanes)
    assert np.any(fitted & one) and np.any(fitted & two)  # areas whose block is one run, and two
    shuffled = alpha[6 * lanes:7 * lanes]  # lanes out of order: one piece found by the comparison reduction
    assert np.any(np.diff(f[6 * lanes:7 * lanes]) < 0)
    assert np.any(np.all((shuffled > 1) & (shuffled < 128), axis=0)
                  & np.all(_band_of(shuffled) == _band_of(shuffled)[0], axis=0))
    blocks = speed[:8 * lanes + lanes, 0].reshape(-1, lanes)  # the whole blocks' s_f (one blood)
    lane_by_lane = np.all(np.diff(blocks, axis=1) >= 0, axis=1) & (blocks[:, -1] > fused.WIDE_BLOCK * blocks[:, 0])
    np.testing.assert_array_equal(np.flatnonzero(lane_by_lane), [1, 7])  # 0 Hz with Hankel's range; 1–8 Hz
    narrow = alpha[8 * lanes:9 * lanes]  # area by area: one run for each piece the lanes of an area span
    assert not lane_by_lane[8]
    assert np.any(np.all((narrow > 1) & (narrow < 128), axis=0) & (_band_of(narrow[-1]) - _band_of(narrow[0]) >= 2))
    zin_f, status_f, zin_t, status_t, _ = _kernel_pair(circuit, f)
    assert np.array_equal(status_f, status_t)
    assert np.array_equal(_bits(zin_f), _bits(zin_t))
    assert np.all(np.isfinite(zin_f[status_f == 0])) and np.count_nonzero(status_f == 0) >= f.size - 1
    # every node, with the back substitution's second sweep of each segment and the backward error reading the
    # same φ, on one thread group and on two (f.size × nodes is past kernels.tree_solve's 50,000 for two)
    assert f.size * circuit.n_nodes >= 50_000
    for threads in (1, 2):
        (p_f, q_f, zin_f, status_f, eta_f, row_f), (p_t, q_t, zin_t, status_t, eta_t, row_t) = _full_pair(
            circuit, f, threads)
        assert np.array_equal(status_f, status_t) and np.count_nonzero(status_f == 0) >= f.size - 1
        solved = status_f == 0  # the numpy path redoes the others (their kernel values are not used)
        for fused_value, table_value in ((p_f, p_t), (q_f, q_t), (zin_f, zin_t), (eta_f, eta_t)):
            assert np.array_equal(_bits(fused_value[solved]), _bits(table_value[solved]))
        assert np.array_equal(row_f[solved], row_t[solved])
        assert np.all(np.isfinite(p_f[solved])) and np.all(eta_f[solved] < 1e-12)  # as check_invariants' bound
