"""Hardware-style analogues: design values from Womersley theory, and the errors they cost against the continuous
reference, which shrink with cells per segment at the cell shape's order."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog.analysis import analogue as analysis_analogue
from lineanalog.circuit import analogue
from lineanalog.circuit.cells import build_circuit
from lineanalog.cli import main
from lineanalog.errors import InputFileError, LineanalogError
from lineanalog.io import cell_counts
from lineanalog.physics import losses

MU = 4e-3  # Pa s
F = np.array([0.0, 1.0, 5.0, 10.0, 20.0])
F_DESIGN = 5.0
K_DESIGN = 2  # index of F_DESIGN in F


def womersley_bifurcation():
    """The bundled bifurcation (uniform vessels, Windkessel ends) with Womersley's impedance in every vessel."""
    return analogue.with_womersley(lineanalog.examples.load("bifurcation"), MU)


def reference_impedance(network):
    """Continuous reference: exact cells are exact for uniform vessels, whatever their number."""
    return analysis_analogue.solve_frequency_exact(network, F, cells=4, shape="exact").input_impedance()


def observed_order(cells, errors):
    return float(-np.polyfit(np.log(cells), np.log(errors), 1)[0])


def test_design_values_are_womersley_at_the_design_frequency():
    vessel = womersley_bifurcation().vessel("parent")
    area = vessel.area(np.array([0.0, 0.05]))
    compliance = 1.0 / vessel.stiffness(np.array([0.0, 0.05]))
    omega = 2 * np.pi * 5.0
    r, l, g, c = analogue.design_per_length(vessel, area, compliance, omega)
    z = losses.womersley_series_impedance_per_length(area, omega, vessel.density, vessel.viscosity)
    assert np.allclose(r + 1j * omega * l, z, rtol=1e-15, atol=0)  # R' + jω_d L' = z'(ω_d) to rounding
    assert np.all(g == 0) and np.array_equal(c, compliance)  # elastic wall: no leakage, static compliance
    # ω_d = 0 is the exact limit: Poiseuille's R' and Womersley's low-frequency inertance (4/3) ρ/A0.
    r0, l0, _, _ = analogue.design_per_length(vessel, area, compliance, 0.0)
    assert np.allclose(r0, losses.poiseuille_resistance_per_length(area, MU), rtol=1e-15, atol=0)
    assert np.allclose(l0, 4 / 3 * vessel.density / area, rtol=1e-15, atol=0)
    # and it is the limit: at α = 0.1 the next term of w(α) is 1.7e-4 α⁴ relative
    small = 0.1**2 * MU / (vessel.density * float(area[0]) / np.pi)  # ω with α = 0.1 at the first area
    _, l_small, _, _ = analogue.design_per_length(vessel, area[:1], compliance[:1], small)
    assert l_small[0] == pytest.approx(l0[0], rel=1e-7)


def test_westerhof_leakage_conductance_of_a_voigt_wall():
    network = lineanalog.examples.load("bifurcation")
    tau = 2e-3
    vessel = dataclasses.replace(network.vessel("parent"), wall="voigt", wall_parameters={"relaxation_time": tau})
    omega = 2 * np.pi * 3.0
    area, compliance = np.array([1e-4]), np.array([2e-9])
    _, _, g, c = analogue.design_per_length(vessel, area, compliance, omega)
    # tan φ = ω_d τ for the Voigt wall, so Westerhof's G' = ω_d C' tan φ = ω_d² τ C'
    assert g[0] == pytest.approx(omega**2 * tau * compliance[0], rel=1e-14)
    assert c[0] == compliance[0]
    _, _, g0, _ = analogue.design_per_length(vessel, area, compliance, 0.0)
    assert g0[0] == 0.0


def test_analogue_cells_equal_the_frequency_exact_cells_at_the_design_frequency():
    network = analogue.with_cells(womersley_bifurcation(), 6, "T")
    fixed = analogue.analogue_circuit(network, F_DESIGN)
    exact = build_circuit(network, warn_cutoff=False)
    omega = 2 * np.pi * np.array([F_DESIGN, 12.0])
    z_fixed, y_fixed = fixed.cell_impedances(omega)
    z_exact, y_exact = exact.cell_impedances(omega)
    assert np.allclose(z_fixed[0], z_exact[0], rtol=1e-14, atol=0)  # at ω_d: the same elements
    assert np.allclose(y_fixed, y_exact, rtol=1e-14, atol=0)  # elastic walls: C at every frequency
    assert np.max(np.abs(z_fixed[1] / z_exact[1] - 1)) > 1e-3  # elsewhere the fixed values differ
    assert np.allclose(fixed.cell_compliance, exact.cell_compliance, rtol=0, atol=0)
    vi = network.vessel_names.index("left")
    assert np.allclose(fixed.end_characteristic_admittance(vi, "distal", omega[:1]),
                       exact.end_characteristic_admittance(vi, "distal", omega[:1]), rtol=1e-14, atol=0)


@pytest.mark.parametrize("shape, order", [("T", 2), ("pi", 2), ("gamma", 1)])
def test_error_at_the_design_frequency_shrinks_at_the_cell_order(shape, order):
    """At f_d the analogue's elements are Womersley's, so its error against the continuous reference is the
    discretisation error alone: it falls like N^-order over 5 refinements."""
    network = womersley_bifurcation()
    reference = reference_impedance(network)
    cells = np.array([4, 8, 16, 32, 64])
    errors = []
    for n in cells:
        z = analysis_analogue.solve_analogue(network, F_DESIGN, F, cells=int(n), shape=shape).input_impedance()
        errors.append(abs(z[K_DESIGN] / reference[K_DESIGN] - 1))
    assert observed_order(cells, errors) == pytest.approx(order, abs=0.1)  # observed 2.00, 2.00, 0.99
    assert errors[-1] < 2e-3 if order == 2 else errors[-1] < 2e-2


@pytest.mark.parametrize("shape, order", [("T", 2), ("gamma", 1)])
def test_away_from_the_design_frequency_the_error_levels_off_at_the_cost_of_fixed_values(shape, order):
    """The analogue converges, at the cell order, to its own continuum (the fixed-value line, exact cells); that
    continuum differs from Womersley's by a plateau that more cells cannot remove, zero only at f_d."""
    network = womersley_bifurcation()
    reference = reference_impedance(network)
    continuum = analysis_analogue.solve_analogue(network, F_DESIGN, F, cells=4, shape="exact").input_impedance()
    plateau = np.abs(continuum / reference - 1)
    assert plateau[K_DESIGN] < 1e-12  # exactly Womersley's values at f_d (observed 1e-16)
    assert np.all(np.delete(plateau, K_DESIGN) > 3e-3)  # observed 5e-3 (0 Hz) to 4e-2 (20 Hz)
    cells = np.array([4, 8, 16, 32, 64])
    to_continuum = []
    for n in cells:
        z = analysis_analogue.solve_analogue(network, F_DESIGN, F, cells=int(n), shape=shape).input_impedance()
        to_continuum.append(np.max(np.abs(z / continuum - 1)))
    assert observed_order(cells, to_continuum) == pytest.approx(order, abs=0.15)  # observed 2.0, 1.0
    if order == 2:  # at 64 T cells the fixed values cost 20× more than the discretisation (observed 8e-5)
        assert np.min(np.delete(plateau, K_DESIGN)) > 20 * to_continuum[-1]


def test_frequency_exact_network_converges_over_the_whole_band():
    network = womersley_bifurcation()
    reference = reference_impedance(network)
    cells = np.array([4, 8, 16, 32])
    errors = [np.max(np.abs(analysis_analogue.solve_frequency_exact(network, F, cells=int(n),
    shape="T").input_impedance()
                            / reference - 1)) for n in cells]
    assert observed_order(cells, errors) == pytest.approx(2.0, abs=0.1)  # observed 2.0


def test_tree_and_sparse_solvers_agree_on_the_analogue_circuit():
    """The analogue's element values reach both solvers (the tree path tabulates the non-affine cells)."""
    network = analogue.with_cells(womersley_bifurcation(), 5, "gamma")
    circuit = analogue.analogue_circuit(network, 2.0)
    tree = lineanalog.solve(network, F, circuit=circuit, solver="tree")
    sparse = lineanalog.solve(network, F, circuit=circuit, solver="sparse")
    scale = np.max(np.abs(tree.pressure_nodes), axis=1, keepdims=True)
    assert np.max(np.abs(tree.pressure_nodes - sparse.pressure_nodes) / scale) <= 1e-11  # two direct solves


def test_a_tapered_vessel_reference_is_richardson_extrapolated():
    network = analogue.with_womersley(lineanalog.examples.load("dog-aorta-fig6"), MU)
    f = np.array([1.0, 5.0, 10.0])
    positions = np.linspace(0.0, 0.36, 5)
    coarse = analysis_analogue.continuous_reference(network, f, [("aorta", positions)], cells=16)
    fine = analysis_analogue.continuous_reference(network, f, [("aorta", positions)], cells=64)
    # the exact cells' O(M⁻²) error is removed, leaving O(M⁻⁴): the 16-cell extrapolation is already within
    # its own error estimate of the 64-cell one, which is far smaller
    assert np.max(np.abs(coarse.input_impedance / fine.input_impedance - 1)) <= coarse.error_estimate
    assert fine.error_estimate < coarse.error_estimate / 10


def test_study_rows_orders_and_design_sweep():
    network = womersley_bifurcation()
    study = analysis_analogue.analogue_study(network, cells=(4, 8, 16), design_frequency=5.0,
                                    design_frequencies=(1.0, 10.0), shape="T", f=np.linspace(0, 20, 21),
                                    points_per_vessel=9, reference_cells=16)
    rows = study.errors()
    assert {r["kind"] for r in rows} == {"analogue", "frequency-exact", "analogue (design sweep)"}
    assert [r["design_frequency_Hz"] for r in rows if r["kind"] == "analogue (design sweep)"] == [1.0, 5.0, 10.0]
    orders = study.observed_orders()
    assert orders["analogue Zin at f_d"] == pytest.approx(2.0, abs=0.15)
    assert study.path == ["parent"]  # no aorta in the bifurcation: the vessel leaving the source
    sweep = {r["design_frequency_Hz"]: r for r in rows if r["kind"] == "analogue (design sweep)"}
    # every design frequency is best near itself: its own f_d error is below its worst error over the band
    assert all(r["Zin_rel_error_at_fd"] < r["Zin_max_rel_error"] for r in sweep.values())


def test_segment_table_and_cells_mapping(tmp_path):
    network = womersley_bifurcation()
    table = tmp_path / "segments.csv"
    table.write_text("vessel,cells\nparent,3\nleft,2\nright,2\n")
    counts = cell_counts.read_segment_table(table)
    assert counts == {"parent": 3, "left": 2, "right": 2}
    circuit = analogue.analogue_circuit(network, 5.0, cells=counts, shape="gamma")
    assert [circuit.layouts[i].cells.stop - circuit.layouts[i].cells.start for i in range(3)] == [3, 2, 2]
    with pytest.raises(LineanalogError, match="not in .*vessels are: parent, left, right"):
        analogue.with_cells(network, {"aorta": 2})
    table.write_text("vessel,cells\nparent,three\n")
    with pytest.raises(InputFileError, match="line 2: vessel 'parent': 'cells' must be a whole number"):
        cell_counts.read_segment_table(table)
    with pytest.raises(LineanalogError, match="viscosity"):
        analogue.with_womersley(lineanalog.examples.load("bifurcation"))


def test_analogue_command_writes_a_report(tmp_path, capsys):
    out = tmp_path / "report"
    segments = tmp_path / "segments.csv"
    segments.write_text("vessel,cells\nparent,2\nleft,1\nright,1\n")
    status = main(["analogue", "bifurcation", "--viscosity", "4 cP", "-o", str(out), "--cells", "1,2,4",
                   "--segments", str(segments), "--shape", "T", "--design-sweep", "2,10"])
    assert status == 0
    names = {p.name for p in out.iterdir()}
    assert names == {"report.md", "errors.csv", "input_impedance.csv", "input_impedance.png",
                     "pressure_along_vessel.png", "error_vs_cells.png", "error_vs_design_frequency.png"}
    report = (out / "report.md").read_text()
    assert "## Error against cells per segment" in report and "Observed orders" in report
    assert "Segment table: parent 2, left 1, right 1" in report
    assert "observed order" in capsys.readouterr().out
    header = (out / "errors.csv").read_text().splitlines()[0]
    assert header.startswith("kind,cells,design_frequency_Hz,Zin_max_rel_error")


def test_analogue_command_needs_a_viscosity(tmp_path, capsys):
    assert main(["analogue", "bifurcation", "-o", str(tmp_path / "x"), "--no-plots"]) == 1
    error = capsys.readouterr().err
    assert "viscosity" in error and "--viscosity" in error and "Traceback" not in error


def test_the_profile_follows_the_aorta_through_its_segments():
    network = lineanalog.parse_netlist(lineanalog.examples.path("bifurcation").read_text().replace(
        'name = "parent"', 'name = "thoracic aorta"').replace('name = "left"', 'name = "abdominal aorta"'))
    path = [v.name for v, _ in analysis_analogue.study_path(network)]
    assert path == ["thoracic aorta", "abdominal aorta"]
    sites, distance = analysis_analogue.path_sites(analysis_analogue.study_path(network), 5)
    assert [s.size for _, s in sites] == [5, 4]  # the shared node once
    assert distance[-1] == pytest.approx(0.15 + 0.06, rel=1e-15)
    assert np.all(np.diff(distance) > 0)
