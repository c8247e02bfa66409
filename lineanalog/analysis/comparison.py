r"""Benchmark comparison: the bundled 2015 benchmark cases against digitised reference waveforms, and the input
impedance and aortic pressure pulse of ADAN56 and the 55-artery tree.  The numbers behind ``lineanalog compare``.

:func:`build_report` computes everything and returns a :class:`Report` (arrays and numbers, no figures);
:mod:`lineanalog.reports.comparison` turns it into the Markdown page, a CSV of the errors and the figures.

==========================  ===================================================================================
part                        what is compared
==========================  ===================================================================================
common carotid, upper       pressure and flow over one beat at the benchmark's sites, computed by periodic
thoracic aorta, aortic      steady state (:func:`lineanalog.time.periodic.periodic_steady_state`) from the openBF
bifurcation                 inflow beside each netlist, against the curves digitised from Xiao et al. 2014 /
                            Flores et al. 2016 (``xiao2014-flores2016-digitized`` in the reference data)
ADAN56, 55-artery tree      input impedance over 0–20 Hz (and its approach to the root's ρc/A0 at high
                            frequency); pressure along the aorta to the femoral artery per harmonic and over one
                            beat for the tree's own inflow (ADAN56) or the bundled aortic inflow (55-artery)
==========================  ===================================================================================

Error measures (:class:`CurveComparison`)
-----------------------------------------
The digitised rows are not uniformly spaced (denser where the curve is steep) and some are slightly out of order;
they are sorted by time, and every mean is a *time* mean, each row weighted by half the interval to its
neighbours on the closed (periodic) curve, so that no part of the beat counts more because it was clicked more
often.  With e_i = P_model(t_i − Δ) − P_ref(t_i) at the reference rows::

    RMS  = sqrt(Σ w_i e_i² / Σ w_i),   peak = max_i |e_i|,   both also relative to the reference's pulse
    amplitude A = max P_ref − min P_ref.

Δ is the case's clock offset (:func:`clock_offset`): the shift that best aligns the model's inflow with the
digitised inflow curves of the same case.  It is found from the inflow only, never from the compared pressures
and flows, and every error is also reported without it (Δ = 0).

Digitisation budget (:func:`digitisation_budget`): the reference data's stated errors, about 1–3 % in amplitude
and 5–10 ms in time, taken at their upper ends.  A timing error τ alone gives the error
r_τ = RMS_t[P_ref(t) − P_ref(t − τ)] / A, computed from the reference curve itself; the RMS budget is
sqrt(ε_A² + r_τ²) and the peak budget ε_A + max_t |P_ref(t) − P_ref(t − τ)| / A.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lineanalog.errors import InputFileError, LineanalogError
from lineanalog.model import units

__all__ = [
    "REFERENCE_FOLDER", "BENCHMARKS", "TREES", "Site", "Benchmark", "Tree", "Curve", "Settings", "CurveComparison",
    "BenchmarkResult", "TreeResult", "Report", "default_reference_data", "reference_folder", "curves_folder",
    "read_digitised", "time_weights", "weighted_rms", "periodic_mean", "synthesise", "best_lag", "clock_offset",
    "digitisation_budget", "compare_benchmark", "aorta_to_femoral", "analyse_tree", "build_report",
    "benchmark_inflow",
]

REFERENCE_FOLDER = "xiao2014-flores2016-digitized"


# --- the cases ------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Site:
    """A measurement site: ``fraction`` of the length along ``vessel``; the digitised files (stems) there."""

    label: str
    vessel: str
    fraction: float
    pressure: str | None = None
    flow: str | None = None


@dataclass(frozen=True)
class Benchmark:
    """A benchmark case: the bundled netlist, its folder in the reference data, inflow curves and sites."""

    name: str
    title: str
    folder: str
    inflows: tuple
    sites: tuple
    extras: tuple = ()  # (label, file stem, kind) with kind "pin-pout" (inlet minus outlet pressure)


BENCHMARKS = (
    Benchmark("boileau2015-common-carotid", "Common carotid artery (Benchmark 1)", "common_carotid_artery",
              ("CC_inlet_BC", "CC_inlet_BC2", "CC_inlet_BC3"),
              (Site("inlet", "common-carotid", 0.0, "inlet_pressure"),
               Site("midpoint", "common-carotid", 0.5, "mid_pressure"),
               Site("outlet", "common-carotid", 1.0, "outlet_pressure")),
              (("inlet − outlet", "pin_pout", "pin-pout"),)),
    Benchmark("boileau2015-upper-thoracic-aorta", "Upper thoracic aorta (Benchmark 2)", "uper_thoracic_aorta",
              ("UTA_BC", "UTA_BC2"),
              (Site("inlet", "upper-thoracic-aorta", 0.0, "Inlet_pressure"),
               Site("midpoint", "upper-thoracic-aorta", 0.5, "midpoint_pressure", "midpoint_flow"),
               Site("outlet", "upper-thoracic-aorta", 1.0, "outlet_pressure", "outlet_flow"))),
    Benchmark("boileau2015-aortic-bifurcation", "Aortic bifurcation (Benchmark 3)", "bifurcation",
              ("Inlet_BC", "BC", "BC2"),
              (Site("aortic inlet", "parent", 0.0, "Inlet_ao_Pressure"),
               Site("mid-aorta", "parent", 0.5, "mid_ao_Pressure", "mid_ao_flow"),
               Site("junction", "parent", 1.0, "junction_Pressure", "junction_flow"),
               Site("mid-iliac", "daughter-1", 0.5, "mid_il_Pressure", "mid_il_flow"),
               Site("iliac outlet", "daughter-1", 1.0, "outlet_il_Pressure", "outlet_il_flow"))),
)


@dataclass(frozen=True)
class Tree:
    """A tree whose input impedance and aortic pulse are shown; ``inflow`` the CSV beside the netlist, if any."""

    name: str
    inflow: str | None


TREES = (Tree("adan56", "adan56-inflow.csv"), Tree("stergiopulos1992-55", None))


# --- reference data ------------------------------------------------------------------------------------------------
def default_reference_data() -> Path:
    """The reference data that ships with lineanalog (``lineanalog/data/reference``, installed with the package):
    the digitised curves with their provenance note."""
    return Path(__file__).resolve().parents[1] / "data" / "reference"


def reference_folder(reference_data=None) -> Path:
    """The digitised curves' folder in ``reference_data`` (the folder holding :data:`REFERENCE_FOLDER`);
    :class:`InputFileError` if it is not there."""
    root = Path(reference_data) if reference_data is not None else default_reference_data()
    folder = root / REFERENCE_FOLDER
    if not folder.is_dir():
        raise InputFileError(f"{folder}: no such folder; the digitised benchmark curves are expected in "
                             f"'{REFERENCE_FOLDER}/' of the reference data (give the curves' folder itself with "
                             "--digitised-curves)")
    return folder


def curves_folder(folder) -> Path:
    """``folder`` as the digitised curves' folder itself (laid out as ``lineanalog/data/reference/``
    :data:`REFERENCE_FOLDER`); :class:`InputFileError` if it is not a folder."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputFileError(f"{folder}: no such folder; --digitised-curves takes the folder of the digitised "
                             f"benchmark curves, laid out as the copy that ships with lineanalog "
                             f"({default_reference_data() / REFERENCE_FOLDER})")
    return folder


@dataclass(frozen=True)
class Curve:
    """A digitised curve, sorted by time: t (s) and values in SI (Pa, or m³/s)."""

    path: Path
    quantity: str
    t: np.ndarray
    values: np.ndarray
    out_of_order: int

    @property
    def amplitude(self) -> float:
        return float(self.values.max() - self.values.min())


def read_digitised(path, quantity: str) -> Curve:
    """Read a digitised curve: two comma-separated numbers per line, time (s) and pressure (Pa) or flow (ml/s).

    The files have no header.  Rows are sorted by time (stably: equal times keep their order); the number of rows
    that were out of order is kept.  Flow is converted to m³/s.
    """
    if quantity not in ("pressure", "flow"):
        raise ValueError("quantity must be 'pressure' or 'flow'")
    path = Path(path)
    what = "pressure in Pa" if quantity == "pressure" else "flow in ml/s"
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputFileError(f"{path}: file not found (a digitised curve: time in s, {what})") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputFileError(f"{path}: cannot read the file ({error})") from None
    rows = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split(",")]
        if len(fields) != 2:
            raise InputFileError(f"{path}: line {number}: expected two comma-separated numbers (time in s, "
                                 f"{what}), found {len(fields)} fields: {line!r}")
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise InputFileError(f"{path}: line {number}: {line!r} is not two numbers (time in s, {what})") from None
        if not all(math.isfinite(v) for v in values):
            raise InputFileError(f"{path}: line {number}: every value must be a finite number, got {line!r}")
        rows.append(values)
    if len(rows) < 4:
        raise InputFileError(f"{path}: {len(rows)} data lines; a digitised curve over one beat needs at least 4")
    data = np.array(rows)
    order = np.argsort(data[:, 0], kind="stable")
    scale = 1.0 if quantity == "pressure" else units.to_si("1 ml/s", "flow")
    return Curve(path=path, quantity=quantity, t=data[order, 0], values=data[order, 1] * scale,
                 out_of_order=int(np.sum(np.diff(data[:, 0]) < 0)))


# --- measures ------------------------------------------------------------------------------------------------------
def time_weights(t, period: float) -> np.ndarray:
    """Half the interval to each neighbour on the closed curve (sorted ``t`` within one period); they sum to T.

    >>> time_weights([0.0, 0.1, 0.4], 1.0)
    array([0.35, 0.2 , 0.45])
    """
    t = np.asarray(t, dtype=float)
    before = np.concatenate(([t[-1] - period], t[:-1]))
    after = np.concatenate((t[1:], [t[0] + period]))
    return 0.5 * (after - before)


def weighted_rms(values, weights) -> float:
    return float(np.sqrt(np.sum(weights * np.asarray(values) ** 2) / np.sum(weights)))


def periodic_mean(t, values, period: float) -> float:
    """Time mean of the closed piecewise-linear curve through sorted samples (the last row joins the first + T)."""
    t = np.append(np.asarray(t, dtype=float), t[0] + period)
    v = np.append(np.asarray(values, dtype=float), values[0])
    return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)) / period)


def synthesise(harmonics, period: float, t) -> np.ndarray:
    """Re Σ_k c_k e^{j 2π k t / T} at times ``t`` (any shape), for coefficients c_0 … c_K."""
    c = np.asarray(harmonics, dtype=complex)
    omega = 2.0 * np.pi * np.arange(c.size) / period
    return np.real(np.exp(1j * np.multiply.outer(np.asarray(t, dtype=float), omega)) @ c)


def best_lag(harmonics, period: float, t, values, weights=None, resolution: float = 1e-3) -> tuple[float, float]:
    """The delay Δ minimising the time-RMS of model(t − Δ) − values over one period, and that RMS.

    A full-period search on a ``resolution`` grid (the model is a Fourier series, so a delay is a phase factor
    e^{−jωΔ} per harmonic), refined by a bounded scalar minimisation within one grid step.
    """
    from scipy.optimize import minimize_scalar

    t = np.asarray(t, dtype=float)
    y = np.asarray(values, dtype=float)
    w = time_weights(t, period) if weights is None else weights
    c = np.asarray(harmonics, dtype=complex)
    omega = 2.0 * np.pi * np.arange(c.size) / period
    basis = np.exp(1j * np.multiply.outer(t, omega))  # (n, K+1)
    lags = np.arange(-0.5 * period, 0.5 * period, resolution)
    model = np.real(basis @ (c[:, None] * np.exp(-1j * np.multiply.outer(omega, lags))))  # (n, lags)
    cost = np.sum(w[:, None] * (model - y[:, None]) ** 2, axis=0)
    start = float(lags[np.argmin(cost)])

    def rms(lag):
        return weighted_rms(np.real(basis @ (c * np.exp(-1j * omega * lag))) - y, w)

    refined = minimize_scalar(rms, bounds=(start - resolution, start + resolution), method="bounded",
                              options={"xatol": 1e-6})
    return float(refined.x), float(refined.fun)


def clock_offset(inflow_harmonics, period: float, curves) -> tuple[float, list]:
    """The case's clock offset Δ: the mean over the digitised inflow ``curves`` of each one's best delay of the
    model inflow.  Returns (Δ, [(curve, its delay, residual RMS)])."""
    per_curve = [(curve, *best_lag(inflow_harmonics, period, curve.t, curve.values)) for curve in curves]
    return float(np.mean([lag for _, lag, _ in per_curve])), per_curve


def digitisation_budget(curve: Curve, period: float, amplitude_error: float = 0.03,
                        timing_error: float = 0.010, points: int = 4000) -> tuple[float, float]:
    """(RMS budget, peak budget) relative to the curve's amplitude for the stated digitisation errors.

    The timing part is the reference curve against itself delayed by ``timing_error`` (periodic linear
    interpolation of its rows, uniform in time): sqrt(ε_A² + r_τ²) for the RMS and ε_A + max for the peak.
    """
    grid = np.linspace(0.0, period, points, endpoint=False)
    y = np.interp(grid, curve.t, curve.values, period=period)
    delayed = np.interp(grid - timing_error, curve.t, curve.values, period=period)
    shift = (delayed - y) / curve.amplitude
    return (float(np.hypot(amplitude_error, np.sqrt(np.mean(shift ** 2)))),
            float(amplitude_error + np.max(np.abs(shift))))


# --- settings and results -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Settings:
    """What :func:`build_report` computes."""

    harmonics: int = 40            # of each inflow (36 Hz at T = 1.1 s; the waveforms' content ends well below)
    samples: int = 880             # output times per beat for the plots
    amplitude_error: float = 0.03  # the digitisation's stated amplitude error, upper end (of the pulse amplitude)
    timing_error: float = 0.010    # and its timing error, upper end (s)
    impedance_f: tuple = tuple(np.linspace(0.0, 20.0, 401))
    impedance_table_f: tuple = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0)
    high_band: tuple = (40.0, 160.0, 241)  # Hz, Hz, points: where Z_in is averaged to compare with ρc/A0
    low_band: tuple = (5.0, 20.0, 61)
    along_spacing: float = 0.005   # m between points along the aortic path
    along_harmonics: int = 6       # harmonics shown along the path
    tree_harmonics: int = 40


@dataclass
class CurveComparison:
    """One digitised curve against the model at the same site."""

    site: str
    quantity: str                  # "pressure", "flow" or "pin-pout"
    curve: Curve
    period: float
    offset: float                  # the case's clock offset Δ applied
    model_aligned: np.ndarray      # model at the reference rows, t_i − Δ
    model_raw: np.ndarray          # model at the reference rows, Δ = 0
    model_mean: float
    weights: np.ndarray
    lag: float                     # the best delay of this curve alone (diagnostic, not applied)
    lag_rms: float
    budget_rms: float
    budget_peak: float

    @property
    def amplitude(self) -> float:
        return self.curve.amplitude

    @property
    def error(self) -> np.ndarray:
        return self.model_aligned - self.curve.values

    @property
    def rms(self) -> float:
        return weighted_rms(self.error, self.weights)

    @property
    def peak(self) -> float:
        return float(np.max(np.abs(self.error)))

    @property
    def rms_raw(self) -> float:
        return weighted_rms(self.model_raw - self.curve.values, self.weights)

    @property
    def peak_raw(self) -> float:
        return float(np.max(np.abs(self.model_raw - self.curve.values)))

    @property
    def reference_mean(self) -> float:
        return periodic_mean(self.curve.t, self.curve.values, self.period)


@dataclass
class BenchmarkResult:
    """One benchmark case: the model's periodic state, its clock offset and its comparison with the curves."""

    benchmark: Benchmark
    network: object
    inflow_path: Path
    pss: object                    # PeriodicSolution
    offset: float
    inflow_fits: list              # [(Curve, delay, rms)] of the digitised inflows
    comparisons: list              # [CurveComparison]
    t: np.ndarray                  # model times over one beat
    site_pressure: dict            # site label → P(t) (Pa), model clock
    site_flow: dict
    steady_resistance: float       # Pa·s/m³: the mean inlet pressure over the mean inflow, closed form
    discretisation_error: float    # largest |P_T − P_exact| / A over the sites and the beat

    @property
    def period(self) -> float:
        return self.pss.period


@dataclass
class TreeResult:
    """One tree's input impedance, pulse along the aorta and waveforms at its sites."""

    tree: Tree
    network: object
    inflow_label: str
    f: np.ndarray
    z_in: np.ndarray
    z0_root: float
    root_vessel: str
    band_means: dict               # (f_lo, f_hi) → mean Z_in / Z0 over the band (complex)
    target: str                    # femoral node
    femoral: str                   # femoral vessel name
    path_names: list
    distance: np.ndarray           # m, along the path
    harmonics_along: np.ndarray    # (K+1, n) complex pressure amplitudes, Pa
    period: float
    mean_flow: float
    t: np.ndarray
    pressure_along: np.ndarray     # (nt, n), Pa
    sites: list                    # [(label, vessel, distance)]
    site_pressure: np.ndarray      # (nt, n_sites)
    inflow_t: np.ndarray
    inflow_q: np.ndarray


@dataclass
class Report:
    """Every comparison of a ``compare`` run, with its settings and timings."""

    settings: Settings
    reference: Path
    benchmarks: list = field(default_factory=list)
    trees: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)


# --- the benchmark cases ---------------------------------------------------------------------------------------------
def benchmark_inflow(name: str) -> Path:
    """The inflow CSV beside a bundled netlist (``<name>-inflow.csv``)."""
    from lineanalog import examples

    path = examples.path(name).with_name(f"{name}-inflow.csv")
    if not path.is_file():
        raise InputFileError(f"{path}: the inflow of '{name}' is not bundled beside its netlist")
    return path


def _site_harmonics(pss, vessel: str, s: float, quantity: str) -> np.ndarray:
    values = pss.solution.pressure(vessel, [s]) if quantity == "pressure" else pss.solution.flow(vessel, [s])
    return pss.waveform.harmonics * np.asarray(values)[:, 0]


def _steady_resistance(network) -> float:
    """Closed form of P̄_inlet / Q̄ for a tree: Poiseuille resistances and R1 + R2 of every Windkessel, combined in
    series and parallel from the terminals back to the source (the k = 0 term of the synthesis)."""
    def below(node, came_from):
        branches = []
        for vessel, end in network.vessels_at(node):
            if vessel.name == came_from:
                continue
            far = vessel.distal if end == "proximal" else vessel.proximal
            branches.append(vessel.steady_resistance() + below(far, vessel.name))
        if node in network.terminations:
            branches.append(_termination_resistance(network.terminations[node], node))
        return 1.0 / sum(1.0 / r for r in branches)

    return below(network.source.node, None)


def _termination_resistance(termination, node) -> float:
    if hasattr(termination, "r1"):
        return termination.r1 + termination.r2
    if hasattr(termination, "resistance"):
        return termination.resistance
    raise ValueError(f"node '{node}': the steady resistance of a {termination.kind} termination is not defined here")


def _exact_cells_like(network, pss):
    """``network`` with every vessel in exact cells, as many as the periodic state ``pss`` was solved with."""
    from lineanalog.circuit.analogue import with_cells

    counts = np.bincount(pss.circuit.cell_vessel, minlength=len(network.vessels))
    return with_cells(network, {v.name: int(n) for v, n in zip(network.vessels, counts)}, "exact")


def compare_benchmark(benchmark: Benchmark, folder, settings: Settings | None = None) -> BenchmarkResult:
    """The periodic steady state of one benchmark case and its comparison with the digitised curves in ``folder``
    (the ``xiao2014-flores2016-digitized`` folder)."""
    from lineanalog import examples
    from lineanalog.io.waveforms import read_inflow
    from lineanalog.time.periodic import periodic_steady_state

    settings = settings or Settings()
    folder = Path(folder) / benchmark.folder
    network = examples.load(benchmark.name)
    inflow_path = benchmark_inflow(benchmark.name)
    t_in, q_in = read_inflow(inflow_path)
    pss = periodic_steady_state(network, (t_in, q_in), harmonics=settings.harmonics, samples=settings.samples)
    period = pss.period
    inflows = [read_digitised(folder / f"{stem}.csv", "flow") for stem in benchmark.inflows]
    offset, fits = clock_offset(pss.waveform.harmonics, period, inflows)

    def compare(label, quantity, curve, harmonics):
        weights = time_weights(curve.t, period)
        lag, lag_rms = best_lag(harmonics, period, curve.t, curve.values, weights)
        rms_budget, peak_budget = digitisation_budget(curve, period, settings.amplitude_error, settings.timing_error)
        return CurveComparison(site=label, quantity=quantity, curve=curve, period=period, offset=offset,
                               model_aligned=synthesise(harmonics, period, curve.t - offset),
                               model_raw=synthesise(harmonics, period, curve.t), model_mean=float(harmonics[0].real),
                               weights=weights, lag=lag, lag_rms=lag_rms, budget_rms=rms_budget,
                               budget_peak=peak_budget)

    comparisons, site_p, site_q = [], {}, {}
    for site in benchmark.sites:
        s = site.fraction * network.vessel(site.vessel).length
        hp = _site_harmonics(pss, site.vessel, s, "pressure")
        hq = _site_harmonics(pss, site.vessel, s, "flow")
        site_p[site.label] = synthesise(hp, period, pss.t)
        site_q[site.label] = synthesise(hq, period, pss.t)
        if site.pressure:
            comparisons.append(compare(site.label, "pressure", read_digitised(folder / f"{site.pressure}.csv",
                                                                              "pressure"), hp))
        if site.flow:
            comparisons.append(compare(site.label, "flow", read_digitised(folder / f"{site.flow}.csv", "flow"), hq))
    for label, stem, kind in benchmark.extras:
        if kind != "pin-pout":
            raise ValueError(f"unknown extra comparison {kind!r}")
        first, last = benchmark.sites[0], benchmark.sites[-1]
        h = (_site_harmonics(pss, first.vessel, first.fraction * network.vessel(first.vessel).length, "pressure")
             - _site_harmonics(pss, last.vessel, last.fraction * network.vessel(last.vessel).length, "pressure"))
        comparisons.append(compare(label, kind, read_digitised(folder / f"{stem}.csv", "pressure"), h))

    # the discretisation's share: the same synthesis with exact (transmission-line) cells, as many as the T cells
    # (so that both are read at the same nodes)
    exact = periodic_steady_state(_exact_cells_like(network, pss), pss.waveform)
    worst = 0.0
    for site in benchmark.sites:
        s = site.fraction * network.vessel(site.vessel).length
        a, b = (synthesise(_site_harmonics(p, site.vessel, s, "pressure"), period, pss.t) for p in (pss, exact))
        worst = max(worst, float(np.max(np.abs(a - b)) / (b.max() - b.min())))
    return BenchmarkResult(benchmark=benchmark, network=network, inflow_path=inflow_path, pss=pss, offset=offset,
                           inflow_fits=fits, comparisons=comparisons, t=pss.t, site_pressure=site_p, site_flow=site_q,
                           steady_resistance=_steady_resistance(network), discretisation_error=worst)


# --- the trees ------------------------------------------------------------------------------------------------------
_RIGHT = re.compile(r"(?:^|[^A-Za-z])R(?:[^A-Za-z]|$)|right", re.IGNORECASE)
_FEMORAL_SKIP = re.compile(r"profund|deep", re.IGNORECASE)
_SITE_KEYS = (("thoracic aorta", "thoracic"), ("abdominal aorta", "abdominal"), ("aortic bifurcation", "iliac"),
              ("femoral, start", "femoral"))


def aorta_to_femoral(network) -> tuple[str, str]:
    """(node, vessel name): the distal end of the femoral artery farthest from the source.

    The right one if the names say the side (``femoral_R_II``, ``R. Femoral``); deep femoral / profunda branches are
    not the femoral.
    """
    candidates = [v for v in network.vessels if "femoral" in v.name.lower() and not _FEMORAL_SKIP.search(v.name)]
    if not candidates:
        raise LineanalogError(f"{network.origin}: no vessel named like a femoral artery; vessels are: "
                              + ", ".join(v.name for v in network.vessels[:12]) + ", ...")
    right = [v for v in candidates if _RIGHT.search(v.name.lower().replace("femoral", ""))] or candidates

    def reach(vessel):
        node = max((vessel.proximal, vessel.distal),
                   key=lambda n: sum(v.length for v, _ in network.path_segments(n)))
        return sum(v.length for v, _ in network.path_segments(node)), node

    vessel = max(right, key=lambda v: reach(v)[0])
    return reach(vessel)[1], vessel.name


def _band_mean(network, band) -> complex:
    from lineanalog.frequency.solver import solve

    lo, hi, n = band
    f = np.linspace(lo, hi, int(n))
    z = solve(network, f=f).input_impedance()
    return complex(np.trapezoid(z, f) / (hi - lo))


def analyse_tree(tree: Tree, settings: Settings | None = None) -> TreeResult:
    """Input impedance, its high-frequency approach to ρc/A0, and the pressure along the aorta to the femoral."""
    from lineanalog import examples
    from lineanalog.frequency.solver import solve
    from lineanalog.io.waveforms import bundled_inflow, read_inflow
    from lineanalog.time.periodic import periodic_steady_state

    settings = settings or Settings()
    network = examples.load(tree.name)
    f = np.asarray(settings.impedance_f, dtype=float)
    z_in = solve(network, f=f).input_impedance()
    (root, end), = network.vessels_at(network.source.node)[:1]
    z0 = float(root.characteristic_impedance(0.0 if end == "proximal" else root.length))
    bands = {band[:2]: _band_mean(network, band) / z0 for band in (settings.low_band, settings.high_band)}

    if tree.inflow:
        path = examples.path(tree.name).with_name(tree.inflow)
        t_in, q_in = read_inflow(path)
        label = f"its own inflow `{path.name}`"
    else:
        t_in, q_in = bundled_inflow()
        label = "the bundled typical aortic inflow (`lineanalog/data/aortic_inflow.csv`; the tree bundles none)"
    pss = periodic_steady_state(network, (t_in, q_in), harmonics=settings.tree_harmonics, samples=settings.samples)
    target, femoral = aorta_to_femoral(network)

    distance, harmonics, names, sites = [], [], [], []
    offset = 0.0
    keys = list(_SITE_KEYS)
    sites.append(("aortic root", root.name, 0.0))
    for vessel, along in network.path_segments(target):
        names.append(vessel.name)
        if keys and keys[0][1] in vessel.name.lower():
            sites.append((keys.pop(0)[0], vessel.name, offset))
        n = max(2, int(np.ceil(vessel.length / settings.along_spacing)) + 1)
        s = np.linspace(0.0, vessel.length, n)
        if not along:
            s = s[::-1]
        first = 1 if distance else 0  # the join is already there
        distance.append(offset + np.linspace(0.0, vessel.length, n)[first:])
        harmonics.append(pss.waveform.harmonics[:, None] * np.asarray(pss.solution.pressure(vessel.name, s))[:,
                                                                                                           first:])
        offset += vessel.length
    sites.append(("femoral, end", femoral, offset))
    distance = np.concatenate(distance)
    harmonics = np.concatenate(harmonics, axis=1)
    pressure = np.real(np.exp(1j * np.multiply.outer(pss.t, 2 * np.pi * np.arange(harmonics.shape[0]) / pss.period))
                       @ harmonics)
    columns = [int(np.argmin(np.abs(distance - d))) for _, _, d in sites]
    return TreeResult(tree=tree, network=network, inflow_label=label, f=f, z_in=z_in, z0_root=z0,
                      root_vessel=root.name, band_means=bands, target=target, femoral=femoral, path_names=names,
                      distance=distance, harmonics_along=harmonics, period=pss.period, mean_flow=pss.waveform.mean,
                      t=pss.t, pressure_along=pressure, sites=sites, site_pressure=pressure[:, columns],
                      inflow_t=pss.t, inflow_q=pss.waveform.value(pss.t))


def build_report(settings: Settings | None = None, reference_data=None, progress=None, *, curves=None) -> Report:
    """Every comparison (a few seconds); ``progress(name)``, if given, is called as each benchmark and tree
    starts.  The digitised curves are read from ``curves`` (the curves' folder itself, :func:`curves_folder`) if it
    is given, else from :data:`REFERENCE_FOLDER` in ``reference_data`` (:func:`reference_folder`; default the
    copy that ships with lineanalog)."""
    settings = settings or Settings()
    folder = curves_folder(curves) if curves is not None else reference_folder(reference_data)
    report = Report(settings=settings, reference=folder)
    for benchmark in BENCHMARKS:
        if progress is not None:
            progress(benchmark.name)
        start = time.perf_counter()
        report.benchmarks.append(compare_benchmark(benchmark, folder, settings))
        report.timings[benchmark.name] = time.perf_counter() - start
    for tree in TREES:
        if progress is not None:
            progress(tree.name)
        start = time.perf_counter()
        report.trees.append(analyse_tree(tree, settings))
        report.timings[tree.name] = time.perf_counter() - start
    return report
