"""The benchmark comparison: the 2015 benchmark cases against the digitised reference curves, and the identities
the periodic steady state and the trees' input impedance must satisfy.

The digitised curves ship with lineanalog, in lineanalog/data/reference/xiao2014-flores2016-digitized/ (see its
PROVENANCE.md), where ``lineanalog compare`` reads them by default.  Thresholds come from the reference data's
stated digitisation error, about 1–3 % in amplitude and 5–10 ms in time, at the upper ends (3 %, 10 ms): see
:func:`lineanalog.analysis.comparison.digitisation_budget`.  The model gets no allowance of its own.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog import examples
from lineanalog.analysis import comparison
from lineanalog.cli import main
from lineanalog.errors import InputFileError
from lineanalog.io.waveforms import read_inflow
from lineanalog.time.periodic import periodic_steady_state, pressure_summary

DIGITISED = comparison.reference_folder()  # the packaged copy; InputFileError, not a skip, if it were missing
SETTINGS = comparison.Settings(harmonics=40)  # 36 Hz at T = 1.1 s, well past the waveforms' content
TAU = SETTINGS.timing_error                   # 10 ms, the upper end of the stated timing error
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def results():
    return {b.name: comparison.compare_benchmark(b, DIGITISED, SETTINGS) for b in comparison.BENCHMARKS}


@pytest.fixture(scope="module")
def trees():
    return {t.name: comparison.analyse_tree(t, SETTINGS) for t in comparison.TREES}


# --- the measures themselves ---------------------------------------------------------------------------------------
def test_read_digitised_sorts_rows_and_converts_flow(tmp_path):
    path = tmp_path / "curve.csv"
    path.write_text("0.0, 1.0\n0.2, 3.0\n0.1, 2.0\n0.3, 4.0\n\n", encoding="utf-8")
    curve = comparison.read_digitised(path, "flow")
    np.testing.assert_array_equal(curve.t, [0.0, 0.1, 0.2, 0.3])
    # ml/s -> m^3/s: one product by 1e-6 against the literal, an ulp each (1e-15 had been allowed)
    np.testing.assert_allclose(curve.values, [1e-6, 2e-6, 3e-6, 4e-6], rtol=2 * np.finfo(float).eps)
    assert curve.out_of_order == 1
    assert comparison.read_digitised(path, "pressure").values[-1] == 4.0  # Pa, unchanged


@pytest.mark.parametrize("text, expected", [("0.0, 1.0, 2.0\n", "found 3 fields"), ("0.0, one\n", "not two numbers"),
                                            ("0.0, nan\n", "finite"), ("0.0, 1\n0.1, 2\n", "at least 4")])
def test_read_digitised_errors_name_file_and_line(tmp_path, text, expected):
    path = tmp_path / "bad.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputFileError, match=expected) as error:
        comparison.read_digitised(path, "pressure")
    assert str(path) in str(error.value)
    with pytest.raises(InputFileError, match="file not found"):
        comparison.read_digitised(tmp_path / "missing.csv", "flow")


def test_time_weights_sum_to_the_period_and_weight_sparse_rows_more():
    rng = np.random.default_rng(1)
    t = np.sort(rng.uniform(0.0, 1.1, 50))
    w = comparison.time_weights(t, 1.1)
    # a telescoping sum of N differences, rounding only: N ε (observed exact)
    assert w.sum() == pytest.approx(1.1, rel=t.size * EPS, abs=0)
    # the time-RMS of a constant is the constant, however the rows are spaced: the same sum, a quotient and a root
    assert comparison.weighted_rms(np.full(t.size, 3.0), w) == pytest.approx(3.0, rel=t.size * EPS, abs=0)


def test_best_lag_recovers_a_known_delay():
    """A Fourier series sampled at irregular times after a 23 ms delay: the lag search finds 23 ms."""
    period = 1.1
    c = np.array([5.0, 2.0 - 1.0j, 0.7 + 0.4j, 0.2j, 0.1])
    rng = np.random.default_rng(2)
    t = np.sort(rng.uniform(0.0, period, 120))
    y = comparison.synthesise(c, period, t - 0.023)
    lag, rms = comparison.best_lag(c, period, t, y)
    assert lag == pytest.approx(0.023, abs=1e-6)  # the minimiser's tolerance, 1e-6 s
    assert rms < 1e-5  # the residual at a lag 1e-6 s off: |dy/dt| * 1e-6 ~ 1e-5


def test_digitisation_budget_of_a_sinusoid_is_its_closed_form():
    """For y = sin(2πt/T), A = 2, y(t) − y(t − τ) = 2 sin(πτ/T) cos(...): RMS 2 sin(πτ/T)/√2 and max 2 sin(πτ/T),
    both over A.  The uniform grid of 4000 points integrates a trigonometric polynomial exactly."""
    period, tau, eps = 1.0, 0.010, 0.03
    t = np.linspace(0.0, period, 2001)[:-1]
    curve = comparison.Curve(path=None, quantity="pressure", t=t, values=np.sin(2 * np.pi * t / period),
                             out_of_order=0)
    rms, peak = comparison.digitisation_budget(curve, period, eps, tau)
    shift = 2 * np.sin(np.pi * tau / period) / 2.0
    # 1e-5: the curve is linear between its 2000 rows (error h²/8 · max|y''| = 1.2e-6 of A)
    assert rms == pytest.approx(np.hypot(eps, shift / np.sqrt(2)), rel=1e-5)
    assert peak == pytest.approx(eps + shift, rel=1e-5)


# --- the digitised curves --------------------------------------------------------------------------------------------
def _table(result, raw=False):
    return "\n".join(f"  {c.site} {c.quantity}: RMS {(c.rms_raw if raw else c.rms) / c.amplitude:.2%} "
                     f"(budget {c.budget_rms:.1%}), peak {(c.peak_raw if raw else c.peak) / c.amplitude:.2%} "
                     f"(budget {c.budget_peak:.1%})" for c in result.comparisons)


@pytest.mark.parametrize("name", [b.name for b in comparison.BENCHMARKS])
def test_waveforms_within_the_digitisation_budget(results, name):
    """With the clock offset from the inflow, every curve of the case (pressure, flow, and the carotid's inlet −
    outlet pressure) is within its digitisation budget in RMS and peak.  Measured: pressure RMS 1.1–3.3 % of the
    pulse amplitude against budgets of 3.8–4.8 %, flow 1.0–1.7 % against 4.5–5.1 %; the upper thoracic aorta's
    inlet pressure (3.3 %, an early-systolic notch the linear model lacks) is the closest to its budget."""
    result = results[name]
    assert result.comparisons, name
    bad = [c for c in result.comparisons
           if c.rms / c.amplitude > c.budget_rms or c.peak / c.amplitude > c.budget_peak]
    assert not bad, f"{name} outside the digitisation budget:\n{_table(result)}"


@pytest.mark.parametrize("name", [b.name for b in comparison.BENCHMARKS])
def test_unshifted_waveforms_where_the_clocks_agree(results, name):
    """Where the inflow-derived clock offset is within the digitisation's timing error, the offset is not
    evidence of a different clock, and the curves must be within budget unshifted too.  Only the carotid's
    −56 ms exceeds it (there, unshifted, the pressure RMS is 14 %: the test checks that it is indeed outside)."""
    result = results[name]
    within = all(c.rms_raw / c.amplitude <= c.budget_rms and c.peak_raw / c.amplitude <= c.budget_peak
                 for c in result.comparisons)
    assert within == (abs(result.offset) < TAU), f"{name}, Δ = {result.offset * 1e3:.1f} ms:\n{_table(result, True)}"


def test_clock_offsets_come_from_the_inflow_and_agree_between_digitisations(results):
    """Each case's digitised inflows (two or three digitisations) give the same delay to within the timing error,
    and fit the openBF inflow to within the amplitude error once delayed (residual RMS 0.3–1.1 % measured)."""
    expected = {"boileau2015-common-carotid": -0.056, "boileau2015-upper-thoracic-aorta": -0.0015,
                "boileau2015-aortic-bifurcation": -0.0065}
    for name, result in results.items():
        lags = [lag for _, lag, _ in result.inflow_fits]
        assert max(lags) - min(lags) < TAU, (name, lags)
        assert result.offset == pytest.approx(expected[name], abs=1e-3), name  # the documented values, to 1 ms
        for curve, _, rms in result.inflow_fits:
            assert rms / curve.amplitude < SETTINGS.amplitude_error, (name, curve.path.name, rms / curve.amplitude)


def test_no_curve_needs_more_than_the_timing_error_beyond_the_clock_offset(results):
    """The delay that would fit each curve alone differs from the case's offset by less than τ = 10 ms (measured
    up to 7 ms: the bifurcation's pressure figures against its inflow figure), so no hidden shift is needed."""
    for name, result in results.items():
        for c in result.comparisons:
            assert abs(c.lag - c.offset) < TAU, (name, c.site, c.quantity, c.lag - c.offset)


def test_mean_pressures_need_no_outflow_pressure_offset(results):
    """The benchmark's outflow pressure is zero: the model's mean (Q̄ times the steady resistance) equals the
    digitised curves' time means to within the amplitude error (3 % of the pulse, 1.3–1.8 mmHg); measured at most
    0.6 mmHg, so an outflow pressure of 2 mmHg added to the model would fail this test."""
    for name, result in results.items():
        for c in result.comparisons:
            if c.quantity != "pressure":
                continue
            difference = abs(c.model_mean - c.reference_mean)
            assert difference < SETTINGS.amplitude_error * c.amplitude, (name, c.site, difference)


def test_the_discretisation_is_not_part_of_the_error(results):
    """T cells against exact transmission-line cells at the sites: below 0.1 % of the pulse amplitude (measured
    5e-4 at most), far under the errors against the digitised curves."""
    for name, result in results.items():
        # the stated 0.1 %, an order below the 1-3 % digitisation errors (measured 5e-4 at most)
        assert result.discretisation_error < 1e-3, (name, result.discretisation_error)


# --- identities of the periodic steady state --------------------------------------------------------------------
def _inviscid(network):
    return dataclasses.replace(network, vessels=[dataclasses.replace(v, viscous="none") for v in network.vessels])


def _inflow(name):
    return read_inflow(comparison.benchmark_inflow(name))


def _poiseuille(vessel):
    """8μL/(πr⁴) of a uniform vessel."""
    r = np.sqrt(float(vessel.area(0.0)) / np.pi)
    return 8 * vessel.viscosity * vessel.length / (np.pi * r**4)


def _expected_resistance(network, viscous: bool) -> float:
    """P̄_inlet / Q̄ by hand: one vessel and its Windkessel in series, or the bifurcation's parent in series with
    its two (daughter + Windkessel) branches in parallel."""
    def rp(v):
        return _poiseuille(v) if viscous else 0.0

    first = network.vessels_at(network.source.node)[0][0]
    branches = [(v, network.terminations[v.distal]) for v in network.vessels if v.distal in network.terminations]
    below = [rp(v) + w.r1 + w.r2 for v, w in branches]
    parallel = 1.0 / sum(1.0 / r for r in below)
    return parallel if first.distal in network.terminations else rp(first) + parallel


@pytest.mark.parametrize("name", [b.name for b in comparison.BENCHMARKS])
def test_mean_inlet_pressure_is_mean_flow_times_total_resistance(name):
    """The k = 0 term of the synthesis is the steady problem.  With inviscid vessels the mean inlet pressure is
    Q̄ (R1 + R2) of the single Windkessel, or Q̄ (R1 + R2)/2 for the bifurcation's two equal ones; with the
    viscous vessels the Poiseuille resistances 8μL/(πr⁴) (Womersley's impedance at ω = 0 is Poiseuille's) add in
    series.  The period mean of the uniformly sampled synthesis is exact for a trigonometric polynomial of lower
    degree, so the agreement is rounding: the cells' resistances summed along the path (n_cells ε at most) and
    the trapezoidal mean of N samples (N ε of the largest pressure), measured up to 219ε (the upper thoracic aorta's
    654 cells) against 990ε there."""
    network = examples.load(name)
    t, q = _inflow(name)
    for net, viscous in ((_inviscid(network), False), (network, True)):
        pss = periodic_steady_state(net, (t, q), harmonics=40)
        p = pss.node_pressure(net.source.node)
        mean_p = pressure_summary(pss.t, p)["mean"]
        expected = pss.waveform.mean * _expected_resistance(net, viscous)
        bound = (pss.circuit.n_cells + pss.t.size * np.max(np.abs(p)) / abs(mean_p) + 16) * EPS
        assert mean_p == pytest.approx(expected, rel=bound, abs=0), (name, viscous)
    # the bifurcation's inviscid value is half of one Windkessel's R1 + R2: two inversions, a sum, an inversion
    # (observed exact)
    if len(network.terminations) == 2:
        w = next(iter(network.terminations.values()))
        assert _expected_resistance(network, False) == pytest.approx((w.r1 + w.r2) / 2, rel=4 * EPS, abs=0)


def test_steady_resistance_closed_form_matches_the_solver():
    """The report's closed form for P̄/Q̄ (series and parallel from the terminals back) against the 0 Hz solve,
    on the bifurcation and on ADAN56 (77 vessels): rounding.  The closed form takes a sum, an inversion and a sum
    per vessel (3ε each); the solve's elimination sums the cells' resistances (an ε per cell at most, all
    positive, so no cancellation): (3 vessels + cells) ε, 1.5e-12 on ADAN56 (measured 0 and 1ε; the 1e-12 of
    before was below this worst case)."""
    for name in ("boileau2015-aortic-bifurcation", "adan56"):
        network = examples.load(name)
        solution = lineanalog.solve(network, f=[0.0])
        z0 = solution.input_impedance()[0].real
        bound = (3 * len(network.vessels) + solution.circuit.n_cells) * EPS
        assert comparison._steady_resistance(network) == pytest.approx(z0, rel=bound, abs=0), name


# --- the trees ------------------------------------------------------------------------------------------------------
def test_the_aortic_path_ends_at_the_right_femoral(trees):
    assert trees["adan56"].femoral == "femoral_R_II"
    assert trees["stergiopulos1992-55"].femoral == "R. Femoral"
    for result in trees.values():
        names = [n.lower() for n in result.path_names]
        assert "aort" in names[0] and "femoral" in names[-1]
        assert any("iliac" in n for n in names)
        assert [label for label, _, _ in result.sites][0] == "aortic root"
        assert np.all(np.diff([d for _, _, d in result.sites]) > 0)


def test_input_impedance_tends_to_the_root_characteristic_impedance(trees):
    """Averaged over 40–160 Hz, Z_in/Z0(root) is within 5 % of 1 (measured 0.991 − 0.031j for ADAN56, 1.022 −
    0.008j for the 55-artery tree), and much closer than over 5–20 Hz (0.23 and 0.22 off).  The 5 % is what the
    reflections leave: the nearest junction's echo, |Γ| ≈ 0.1 returning after τ ≈ 2 × 7 cm / 6 m/s, averages
    over a band Δf to about 2|Γ|/(2πΔf τ) ≈ 1 %, and the distributed reflection of ADAN56's arch taper (Z0 rises
    54 % over its 7.4 cm) is about (Z0'/Z0)/(4k) ≈ 3 % at 40 Hz; the T cells add 0.1 %."""
    high = tuple(SETTINGS.high_band[:2])
    low = tuple(SETTINGS.low_band[:2])
    for name, result in trees.items():
        z_high, z_low = result.band_means[high], result.band_means[low]
        assert abs(z_high - 1.0) < 0.05, (name, z_high)
        assert abs(z_high - 1.0) < 0.5 * abs(z_low - 1.0), (name, z_high, z_low)


def test_tree_mean_pressure_is_mean_flow_times_input_resistance(trees):
    """With inviscid vessels every node of a tree sits at Q̄ / Σ 1/(R1 + R2) on average (no resistance but the
    terminals'), whatever the inflow's shape: rounding, the terminal conductances summed (an ε each) and the
    trapezoidal mean of N samples (N ε of the largest pressure; the harmonics k ≥ 1 sum to zero over a period)."""
    for name, result in trees.items():
        network = _inviscid(result.network)
        conductance = sum(1.0 / (w.r1 + w.r2) for w in network.terminations.values())
        pss = periodic_steady_state(network, (result.t, result.inflow_q), harmonics=4)
        p = pss.pressure_nodes
        means = np.trapezoid(p, pss.t, axis=0) / pss.period
        expected = pss.waveform.mean / conductance
        bound = (2 * len(network.terminations) + pss.t.size * np.max(np.abs(p)) / abs(expected) + 16) * EPS
        np.testing.assert_allclose(means, expected, rtol=bound, atol=0, err_msg=name)
        # and the viscous tree's root mean is Q̄ × R_in(0) as the report states
        # 1e-4: the two solves use different cells (f_max 20 Hz and 42 Hz); a tapered Womersley cell's steady
        # resistance depends on its length (docs/trees.md: 0.004 % at the default resolution)
        root = result.harmonics_along[0, 0].real
        assert root == pytest.approx(result.mean_flow * result.z_in[0].real, rel=1e-4)


def test_the_pulse_is_amplified_along_the_aorta(trees):
    """The pulse pressure grows from the root to the femoral artery (reflections from the tapering, branching
    periphery), while the mean falls only by the small viscous drop (below 10 %)."""
    for name, result in trees.items():
        summary = pressure_summary(result.t, result.site_pressure)
        assert summary["pulse"][-1] > 1.3 * summary["pulse"][0], name
        assert 0.9 * summary["mean"][0] < summary["mean"][-1] < summary["mean"][0], name


# --- the command ----------------------------------------------------------------------------------------------------
def test_compare_without_the_digitised_curves_is_a_clear_error(tmp_path, capsys):
    missing = tmp_path / "curves"
    status = main(["compare", "-o", str(tmp_path / "out"), "--digitised-curves", str(missing)])
    assert status == 1
    error = capsys.readouterr().err
    assert f"{missing}: no such folder" in error and "--digitised-curves" in error and "Traceback" not in error
    assert not (tmp_path / "out").exists()
    # the deprecated alias names the folder it looked for, and the option to use instead
    assert main(["compare", "-o", str(tmp_path / "out"), "--reference-data", str(tmp_path)]) == 1
    error = capsys.readouterr().err
    assert str(tmp_path / comparison.REFERENCE_FOLDER) in error and "--digitised-curves" in error
    assert not (tmp_path / "out").exists()


def test_the_deprecated_reference_data_option_reads_the_same_curves(tmp_path, capsys, monkeypatch):
    """--reference-data DIR (the folder holding REFERENCE_FOLDER) still works, as --digitised-curves
    DIR/REFERENCE_FOLDER, and says once that it is deprecated; no option reads the packaged copy."""
    read = []

    def stop(settings=None, reference_data=None, progress=None, *, curves=None):
        read.append(comparison.curves_folder(curves) if curves is not None
                    else comparison.reference_folder(reference_data))
        raise InputFileError("stopped after choosing the folder")

    monkeypatch.setattr(comparison, "build_report", stop)
    packaged = comparison.default_reference_data()
    out = ["compare", "-o", str(tmp_path / "out")]
    assert main(out + ["--reference-data", str(packaged)]) == 1
    assert "--reference-data is deprecated" in capsys.readouterr().err
    assert main(out + ["--digitised-curves", str(packaged / comparison.REFERENCE_FOLDER)]) == 1
    assert main(out) == 1
    assert "deprecated" not in capsys.readouterr().err
    assert read == [packaged / comparison.REFERENCE_FOLDER] * 3


def test_compare_writes_the_report(tmp_path, capsys, monkeypatch):
    """From any folder, with the digitised curves that ship with the package (no --digitised-curves)."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "bench"
    assert main(["compare", "-o", str(out), "--harmonics", "20"]) == 0
    names = sorted(p.name for p in out.iterdir())
    expected = {"README.md", "errors.csv", "input_impedance.png"} | {f"{b.name}.png" for b in comparison.BENCHMARKS} \
        | {f"{t.name}-{k}.png" for t in comparison.TREES for k in ("along", "waveforms")}
    assert set(names) == expected
    page = (out / "README.md").read_text(encoding="utf-8")
    for b in comparison.BENCHMARKS:
        assert f"]({b.name}.png)" in page
    rows = (out / "errors.csv").read_text(encoding="utf-8").strip().splitlines()
    curves = sum(bool(s.pressure) + bool(s.flow) for b in comparison.BENCHMARKS for s in b.sites) + sum(
        len(b.extras) for b in comparison.BENCHMARKS)
    assert len(rows) == 1 + curves  # one row per digitised curve compared
    assert "clock offset" in capsys.readouterr().out
