"""Hardware-style analogues: design values from Womersley theory, and the errors they cost against the continuous
reference, which shrink with cells per segment at the cell shape's order."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from conftest import slope_contamination, solve_agreement_bound
from lineanalog.analysis import analogue as analysis_analogue
from lineanalog.circuit import analogue
from lineanalog.circuit.cells import build_circuit, characteristic_admittance
from lineanalog.cli import main
from lineanalog.errors import InputFileError, LineanalogError
from lineanalog.io import cell_counts
from lineanalog.physics import losses

EPS = np.finfo(float).eps
MU = 4e-3  # Pa s
# Two evaluations of Womersley's w (scipy's jve, the compiled ratio, the series) agree within 4e-15 of |w|: the
# measured spread of 1.5e-15 with room for other libms (AGREEMENT in tests/physics/test_bessel_ratio.py).
WOMERSLEY_AGREEMENT = 4e-15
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


def reflection_factor(network, f):
    """S = (1 + g)/(1 − g), g the largest |Γ| at f (Hz, > 0) of the network's junctions and terminals (the vessels'
    characteristic admittances from their loss models).  On a line whose far end reflects by g, |Z_in/Z0| lies in
    [1/S, S]: a relative error of a vessel's propagation or image impedance (the error law, which is relative to
    Z0) reaches Z_in scaled by at most S."""
    omega = 2 * np.pi * np.atleast_1d(np.asarray(f, dtype=float))
    g = np.zeros(omega.size)
    for vessel in network.vessels:
        y_end = characteristic_admittance(vessel, [vessel.length], omega)[:, 0]
        if vessel.distal in network.terminations:
            y_load = network.terminations[vessel.distal].admittance(omega, lambda w, y=y_end: y)
        else:
            y_load = sum(characteristic_admittance(d, [0.0], omega)[:, 0] for d in network.vessels
                         if d.proximal == vessel.distal)
        g = np.maximum(g, np.abs((y_end - y_load) / (y_end + y_load)))
    return (1 + g) / (1 - g)


def analogue_phase(vessel, f_design, f):
    """φ = l |γ| of the analogue's own line at f: γ² = (R' + jωL')(G' + jωC') from its values fixed at f_design (at
    f = f_design, the vessel's Womersley line: electrical_length)."""
    area, compliance = vessel.area(np.array([0.0])), 1.0 / vessel.stiffness(np.array([0.0]))
    r, l, g, c = analogue.design_per_length(vessel, area, compliance, 2 * np.pi * f_design)
    omega = 2 * np.pi * f
    return float(vessel.length * np.abs(np.sqrt((r + 1j * omega * l) * (g + 1j * omega * c)))[0])


def error_law(network, f, n, shape, f_design=F_DESIGN):
    """The error law of cells_for_tolerance at f, summed over the network's vessels and scaled by S (above), and the
    next term of its expansion, for n cells per vessel (uniform vessels; φ of the analogue's line, x = φ/n):

    - T, π: phase φ x²/24 (θ = arccos(1 − x²/2) = x (1 + x²/24 + 3x⁴/640 + …)) and image impedance x²/8
      (Z0 (1 − x²/4)^{±1/2} = Z0 (1 ∓ x²/8 − x⁴/128 …) for T, (1 + x²/8 + 3x⁴/128 …) for π); next φ 3x⁴/640 and
      x⁴/128 (T) or 3x⁴/128 (π).
    - Γ: x/2, half a cell's series impedance at the input (a Γ ladder is Z/2, then a T ladder, less Z/2 at the
      far end); next the T ladder's law and the (x/2)² of the half cells moved.

    Returns (leading, next) as relative errors of Z_in.
    """
    leading = following = 0.0
    for vessel in network.vessels:
        phi = analogue_phase(vessel, f_design, f)
        x = phi / n
        if shape == "gamma":
            leading += x / 2
            following += x * x / 8 + phi * x * x / 24 + x * x / 4
        else:
            leading += x * x / 8 + phi * x * x / 24
            following += (x ** 4 / 128 if shape == "T" else 3 * x ** 4 / 128) + 3 * phi * x ** 4 / 640
    scale = float(reflection_factor(network, f)[0])
    return scale * leading, scale * following


def contamination(errors, remainders):
    """The next terms relative to the leading one: error_i = |E_i + R_i| with |R_i| ≤ remainders_i, so the
    leading term |E_i| ≥ error_i − remainders_i and |δ_i| ≤ remainders_i / (error_i − remainders_i)."""
    errors, remainders = np.asarray(errors), np.asarray(remainders)
    return remainders / (errors - remainders)


def test_design_values_are_womersley_at_the_design_frequency():
    vessel = womersley_bifurcation().vessel("parent")
    area = vessel.area(np.array([0.0, 0.05]))
    compliance = 1.0 / vessel.stiffness(np.array([0.0, 0.05]))
    omega = 2 * np.pi * 5.0
    r, l, g, c = analogue.design_per_length(vessel, area, compliance, omega)
    z = losses.womersley_series_impedance_per_length(area, omega, vessel.density, vessel.viscosity)
    # R' = Re z' exactly and L' = Im z'/ω_d, whose product with ω_d is Im z' within two roundings: 2ε |z'|
    assert np.allclose(r + 1j * omega * l, z, rtol=2 * EPS, atol=0)
    assert np.all(g == 0) and np.array_equal(c, compliance)  # elastic wall: no leakage, static compliance
    # ω_d = 0 is the exact limit: Poiseuille's R' and Womersley's low-frequency inertance (4/3) ρ/A0, computed by
    # the same expressions: bit for bit.
    r0, l0, _, _ = analogue.design_per_length(vessel, area, compliance, 0.0)
    np.testing.assert_array_equal(r0, losses.poiseuille_resistance_per_length(area, MU))
    np.testing.assert_array_equal(l0, 4 / 3 * vessel.density / area)
    # and it is the limit: w = Σ c_k (jα²/4)^k (c = 1, 2/3, −1/72, 1/540, −7/25920, 11/272160, …) has
    # Im w = α²/6 − α⁶/34560 + 11 α¹⁰/278691840, so L'(ω)/L'(0) − 1 = −α⁴/5760 + 66 α⁸/278691840 (the next term
    # α¹²-small).  Horner's rule adds the real c_0 to the real part only, so Im w, and L', carry a few roundings
    # relative to themselves: 8ε for the two L' and their ratio.
    alpha = 0.1
    small = alpha**2 * MU / (vessel.density * float(area[0]) / np.pi)  # ω with α = 0.1 at the first area
    _, l_small, _, _ = analogue.design_per_length(vessel, area[:1], compliance[:1], small)
    expected = -alpha**4 / 5760 + 66 * alpha**8 / 278691840
    assert l_small[0] / l0[0] - 1 == pytest.approx(expected, abs=8 * EPS)


def test_westerhof_leakage_conductance_of_a_voigt_wall():
    network = lineanalog.examples.load("bifurcation")
    tau = 2e-3
    vessel = dataclasses.replace(network.vessel("parent"), wall="voigt", wall_parameters={"relaxation_time": tau})
    omega = 2 * np.pi * 3.0
    area, compliance = np.array([1e-4]), np.array([2e-9])
    _, _, g, c = analogue.design_per_length(vessel, area, compliance, omega)
    # tan φ = ω_d τ for the Voigt wall, so Westerhof's G' = ω_d C' tan φ = ω_d² τ C'.  The analogue finds φ as
    # π/2 − arg y': atan2 within an ulp of arg y' ≈ π/2 and π/2 itself within half an ulp, so φ is off by 1.5
    # spacing(π/2) absolutely; tan φ relatively by that over sin φ cos φ (8.8e-15 here, φ = 0.038),
    # and the products ω_d C' tan φ and ω_d² τ C' by 4ε
    phi = np.arctan(omega * tau)
    bound = 1.5 * np.spacing(np.pi / 2) / (np.sin(phi) * np.cos(phi)) + 4 * EPS
    # (abs=0: g is 1.4e-9, below approx's default abs=1e-12 by only 1400 times)
    assert g[0] == pytest.approx(omega**2 * tau * compliance[0], rel=bound, abs=0)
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
    # at ω_d the same elements: R_k w(α) (z'(ω_d) of losses) against jωL_k + R_k φ(α) of the cells, two
    # evaluations of w within WOMERSLEY_AGREEMENT of |w| of each other, and 4 roundings of the products and sums
    assert np.allclose(z_fixed[0], z_exact[0], rtol=WOMERSLEY_AGREEMENT + 4 * EPS, atol=0)
    np.testing.assert_array_equal(y_fixed, y_exact)  # elastic walls: jωC_k at every frequency, the same product
    # elsewhere the fixed values differ, by (R'(ω_d) + jωL'(ω_d))/z'(ω) − 1 (Womersley's dispersion, 3-5 % at
    # 12 Hz); at least half of that, which identical values (0) cannot reach
    dispersion = max(abs((r + 1j * omega[1] * l) / losses.womersley_series_impedance_per_length(
        area, omega[1], vessel.density, vessel.viscosity) - 1)[0] for vessel in network.vessels
        for area in [vessel.area(np.array([0.0]))]
        for r, l, _, _ in [analogue.design_per_length(vessel, area, 1.0 / vessel.stiffness(np.array([0.0])),
                                                      omega[0])])
    assert np.max(np.abs(z_fixed[1] / z_exact[1] - 1)) > dispersion / 2
    assert np.allclose(fixed.cell_compliance, exact.cell_compliance, rtol=0, atol=0)
    vi = network.vessel_names.index("left")
    # the same characteristic admittance sqrt(y'/z') at ω_d, z' by the two evaluations above: half their spread
    assert np.allclose(fixed.end_characteristic_admittance(vi, "distal", omega[:1]),
                       exact.end_characteristic_admittance(vi, "distal", omega[:1]),
                       rtol=(WOMERSLEY_AGREEMENT + 4 * EPS) / 2 + 2 * EPS, atol=0)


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
    # the law bounds each error; its next term bounds how far the fit may be from the order (slope_contamination)
    law, following = np.array([error_law(network, F_DESIGN, int(n), shape) for n in cells]).T
    window = slope_contamination(cells, contamination(errors, following))
    assert window < 0.25  # a window that still tells the order from its neighbours
    # observed 2.0008, 2.0021, 0.9930 within windows of 9.3e-4, 2.4e-3, 0.090
    assert observed_order(cells, errors) == pytest.approx(order, abs=window)
    # observed 1.95e-5, 1.86e-5, 7.4e-3 at 64 cells, below the law's 3.0e-5, 3.0e-5, 1.2e-2
    assert np.all(np.array(errors) <= law + following)


@pytest.mark.parametrize("shape, order", [("T", 2), ("gamma", 1)])
def test_away_from_the_design_frequency_the_error_levels_off_at_the_cost_of_fixed_values(shape, order):
    """The analogue converges, at the cell order, to its own continuum (the fixed-value line, exact cells); that
    continuum differs from Womersley's by a plateau that more cells cannot remove, zero only at f_d."""
    network = womersley_bifurcation()
    reference = reference_impedance(network)
    continuum = analysis_analogue.solve_analogue(network, F_DESIGN, F, cells=4, shape="exact").input_impedance()
    plateau = np.abs(continuum / reference - 1)
    # exactly Womersley's values at f_d: the same 4 exact cells, their elements within the rounding of the design
    # values (2ε, above), so the two solves agree within solve_agreement_bound (observed 1e-16)
    at_design = analysis_analogue.solve_analogue(network, F_DESIGN, [F_DESIGN], cells=4, shape="exact")
    assert plateau[K_DESIGN] <= solve_agreement_bound(at_design)
    # at 0 Hz the plateau is the resistances alone: Re z'(ω_d) instead of Poiseuille's R' in every vessel, the
    # parent in series with the two daughters in parallel (the Windkessels' R1 + R2 the same in both)
    resistance = {v.name: v.length * losses.poiseuille_resistance_per_length(v.area(np.array([0.0])), MU)[0]
                  for v in network.vessels}
    design = {v.name: v.length * analogue.design_per_length(v, v.area(np.array([0.0])), np.array([1.0]),
                                                            2 * np.pi * F_DESIGN)[0][0] for v in network.vessels}
    ends = network.terminations["left-end"]
    z0 = resistance["parent"] + (resistance["left"] + ends.r1 + ends.r2) / 2
    excess = (design["parent"] - resistance["parent"] + (design["left"] - resistance["left"]) / 2) / z0
    # 5.5e-3, within the two 0 Hz solves' agreement (solve_agreement_bound, 6.5e-12) and the closed form's few
    # roundings (observed 1.1e-16 apart)
    at_rest = analysis_analogue.solve_analogue(network, F_DESIGN, [0.0], cells=4, shape="exact")
    assert plateau[0] == pytest.approx(excess, abs=solve_agreement_bound(at_rest) + 8 * EPS)
    assert np.all(np.delete(plateau, K_DESIGN) >= plateau[0])  # and larger elsewhere (observed 5e-3 to 4e-2)
    cells = np.array([4, 8, 16, 32, 64])
    band = np.array([np.abs(analysis_analogue.solve_analogue(network, F_DESIGN, F, cells=int(n), shape=shape)
                            .input_impedance() / continuum - 1) for n in cells])
    to_continuum, worst = np.max(band, axis=1), np.argmax(band, axis=1)
    # the largest error is at one frequency (10 Hz) for every N, so the fit is that frequency's: the law of the
    # analogue's own line there (its φ from the fixed values)
    assert np.all(worst == worst[0])
    law, following = np.array([error_law(network, F[worst[0]], int(n), shape) for n in cells]).T
    window = slope_contamination(cells, contamination(to_continuum, following))
    assert window < 0.25
    # observed 2.0004, 1.0025 within windows of 3.3e-3, 0.16 (Γ's next term, the T law and (x/2)², is loose)
    assert observed_order(cells, to_continuum) == pytest.approx(order, abs=window)
    assert np.all(np.array(to_continuum) <= law + following)  # observed 1.1e-4 (T), 2.0e-2 (Γ) at 64 cells
    if order == 2:  # at 64 T cells the fixed values cost 20× more than the law allows the discretisation
        assert np.min(np.delete(plateau, K_DESIGN)) > 20 * (law[-1] + following[-1])


def test_frequency_exact_network_converges_over_the_whole_band():
    network = womersley_bifurcation()
    reference = reference_impedance(network)
    cells = np.array([4, 8, 16, 32])
    band = np.array([np.abs(analysis_analogue.solve_frequency_exact(network, F, cells=int(n), shape="T")
                            .input_impedance() / reference - 1) for n in cells])
    errors, worst = np.max(band, axis=1), np.argmax(band, axis=1)
    # the largest error is at one frequency (10 Hz) for every N, so the fit is that frequency's: the law of the
    # vessels' own Womersley lines there (design frequency f)
    assert np.all(worst == worst[0])
    f = F[worst[0]]
    law, following = np.array([error_law(network, f, int(n), "T", f_design=f) for n in cells]).T
    window = slope_contamination(cells, contamination(errors, following))
    assert window < 0.25
    assert observed_order(cells, errors) == pytest.approx(2.0, abs=window)  # observed 2.0006 within 4.8e-3
    assert np.all(np.array(errors) <= law + following)  # observed 4.4e-4 at 32 cells


def test_tree_and_sparse_solvers_agree_on_the_analogue_circuit():
    """The analogue's element values reach both solvers (the tree path tabulates the non-affine cells)."""
    network = analogue.with_cells(womersley_bifurcation(), 5, "gamma")
    circuit = analogue.analogue_circuit(network, 2.0)
    tree = lineanalog.solve(network, F, circuit=circuit, solver="tree")
    sparse = lineanalog.solve(network, F, circuit=circuit, solver="sparse")
    scale = np.max(np.abs(tree.pressure_nodes), axis=1, keepdims=True)
    # two direct solves of the same MNA systems (the tree's elimination in its own order, pivot-free on these
    # passive ladders): within 2 m ε κ₁ of each other (9.9e-12 here; observed 1.1e-15)
    assert np.max(np.abs(tree.pressure_nodes - sparse.pressure_nodes) / scale) <= solve_agreement_bound(sparse)


def test_a_tapered_vessel_reference_is_richardson_extrapolated():
    network = analogue.with_womersley(lineanalog.examples.load("dog-aorta-fig6"), MU)
    f = np.array([1.0, 5.0, 10.0])
    positions = np.linspace(0.0, 0.36, 5)
    coarse = analysis_analogue.continuous_reference(network, f, [("aorta", positions)], cells=16)
    fine = analysis_analogue.continuous_reference(network, f, [("aorta", positions)], cells=64)
    # the exact cells' O(M⁻²) error is removed, leaving O(M⁻⁴): the 16-cell extrapolation is already within
    # its own error estimate of the 64-cell one (observed 1.2e-4 against 2.6e-3), which is far smaller
    assert np.max(np.abs(coarse.input_impedance / fine.input_impedance - 1)) <= coarse.error_estimate
    # the estimate is the 2M-cell error's O(M⁻²) term, 16 times smaller at M = 64 than at M = 16 (observed
    # 15.97); 10 lets its own next term, O(M⁻²) relative, reach 60 % at M = 16, and an O(M⁻¹) estimate (4×)
    # fails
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
    # the fit of test_error_at_the_design_frequency_shrinks_at_the_cell_order over 4, 8, 16 cells: its window
    # from the law's next term (observed 2.0016 within 2.2e-3)
    k_d = int(np.argmin(np.abs(study.f - 5.0)))
    at_fd = [abs(study.z_analogue[n][k_d] / study.reference.input_impedance[k_d] - 1) for n in study.cells]
    following = [error_law(network, 5.0, n, "T")[1] for n in study.cells]
    window = slope_contamination(study.cells, contamination(at_fd, following))
    assert orders["analogue Zin at f_d"] == pytest.approx(2.0, abs=window)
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
    assert distance[-1] == pytest.approx(0.15 + 0.06, rel=2 * EPS, abs=0)  # a sum of two lengths: a rounding each
    assert np.all(np.diff(distance) > 0)
