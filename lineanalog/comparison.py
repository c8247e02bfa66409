r"""Benchmark comparison: the bundled 2015 benchmark cases against digitised reference waveforms, and the input
impedance and aortic pressure pulse of ADAN56 and the 55-artery tree.  The numbers behind ``lineanalog compare``.

:func:`build_report` computes everything and returns a :class:`Report` (arrays and numbers, no figures);
:func:`render_markdown` writes the page and :func:`write_report` the page, a CSV of the errors and the figures
(made by :mod:`lineanalog.plotting.comparison`) atomically into a folder.

==========================  ===================================================================================
part                        what is compared
==========================  ===================================================================================
common carotid, upper       pressure and flow over one beat at the benchmark's sites, computed by periodic
thoracic aorta, aortic      steady state (:func:`lineanalog.periodic.periodic_steady_state`) from the openBF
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

from . import units
from .errors import InputFileError, LineanalogError

__all__ = [
    "REFERENCE_FOLDER", "BENCHMARKS", "TREES", "Site", "Benchmark", "Tree", "Curve", "Settings", "CurveComparison",
    "BenchmarkResult", "TreeResult", "Report", "default_reference_data", "reference_folder", "read_digitised",
    "time_weights", "weighted_rms", "periodic_mean", "synthesise", "best_lag", "clock_offset", "digitisation_budget",
    "compare_benchmark", "aorta_to_femoral", "analyse_tree", "build_report", "render_markdown", "write_report",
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
    """``../shared/reference-data`` beside the repository (where it sits on a developer's machine and in CI)."""
    return Path(__file__).resolve().parents[2] / "shared" / "reference-data"


def reference_folder(reference_data=None) -> Path:
    """The digitised curves' folder in ``reference_data``; :class:`InputFileError` if it is not there."""
    root = Path(reference_data) if reference_data is not None else default_reference_data()
    folder = root / REFERENCE_FOLDER
    if not folder.is_dir():
        raise InputFileError(f"{folder}: no such folder; the digitised benchmark curves are expected in "
                             f"'{REFERENCE_FOLDER}/' of the reference data (give its parent with --reference-data)")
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
    settings: Settings
    reference: Path
    benchmarks: list = field(default_factory=list)
    trees: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)


# --- the benchmark cases ---------------------------------------------------------------------------------------------
def benchmark_inflow(name: str) -> Path:
    """The inflow CSV beside a bundled netlist (``<name>-inflow.csv``)."""
    from . import examples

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


def compare_benchmark(benchmark: Benchmark, folder, settings: Settings | None = None) -> BenchmarkResult:
    """The periodic steady state of one benchmark case and its comparison with the digitised curves in ``folder``
    (the ``xiao2014-flores2016-digitized`` folder)."""
    from . import examples
    from .io.waveforms import read_inflow
    from .periodic import periodic_steady_state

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

    # the discretisation's share: the same synthesis with exact (transmission-line) cells
    exact = periodic_steady_state(network, pss.waveform, shape="exact")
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
    """(node, vessel name): the distal end of the femoral artery farthest from the source, the right one if the
    names say the side (``femoral_R_II``, ``R. Femoral``); deep femoral / profunda branches are not the femoral."""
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
    from .solver import solve

    lo, hi, n = band
    f = np.linspace(lo, hi, int(n))
    z = solve(network, f=f).input_impedance()
    return complex(np.trapezoid(z, f) / (hi - lo))


def analyse_tree(tree: Tree, settings: Settings | None = None) -> TreeResult:
    """Input impedance, its high-frequency approach to ρc/A0, and the pressure along the aorta to the femoral."""
    from . import examples
    from .io.waveforms import bundled_inflow, read_inflow
    from .periodic import periodic_steady_state
    from .solver import solve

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


def build_report(settings: Settings | None = None, reference_data=None) -> Report:
    """Every comparison (a few seconds)."""
    settings = settings or Settings()
    folder = reference_folder(reference_data)
    report = Report(settings=settings, reference=folder)
    for benchmark in BENCHMARKS:
        start = time.perf_counter()
        report.benchmarks.append(compare_benchmark(benchmark, folder, settings))
        report.timings[benchmark.name] = time.perf_counter() - start
    for tree in TREES:
        start = time.perf_counter()
        report.trees.append(analyse_tree(tree, settings))
        report.timings[tree.name] = time.perf_counter() - start
    return report


# --- Markdown -------------------------------------------------------------------------------------------------------
def _mmhg(pa):
    return units.from_si(pa, "pressure", "mmHg")


def _mls(q):
    return units.from_si(q, "flow", "ml/s")


def _abs(value, quantity):
    return f"{_mls(value):.2f} ml/s" if quantity == "flow" else f"{_mmhg(value):.2f} mmHg"


def figure_name(name: str) -> str:
    return f"{name}.png"


def render_markdown(report: Report) -> str:
    """The benchmark page (Markdown)."""
    s = report.settings
    r_unit = "mmHg*s/ml"
    lines = [
        "# Benchmarks: the 2015 1-D benchmark cases against digitised reference curves; ADAN56 and the 55-artery tree",
        "",
        "Generated by `lineanalog compare -o docs/benchmarks` (code: `lineanalog/comparison.py`, figures "
        "`lineanalog/plotting/comparison.py`; tests `tests/test_comparison.py`). Do not edit by hand.",
        "",
        "## How the waveforms are computed",
        "",
        "* **Periodic steady state by Fourier synthesis** (`lineanalog.periodic.periodic_steady_state`): the "
        "inflow over one beat is the openBF inlet file bundled beside each netlist (`<name>-inflow.csv`, values "
        f"unchanged), expanded in {s.harmonics} harmonics (exact integrals of its piecewise-linear curve); every "
        "harmonic is solved in the frequency domain and the pressure and flow at each site are summed back. The "
        "netlists are the bundled ones, unchanged (`docs/trees.md`, `netlists/literature/boileau2015/README.md`): "
        "nominal radii, c² = 2Eh/(3ρr), Poiseuille losses in the carotid, Womersley's impedance in the thoracic "
        "aorta and the bifurcation, the benchmark's three-element Windkessels.",
        "* **Linear model, 1-D**: the network is linearised about the nominal state; no convective term, no "
        "pressure-dependent area or wave speed.",
        "* **No pressure offset.** The benchmark's outflow pressure is zero: the openBF encodings of the three "
        "cases give no outflow pressure (`Pout`) and none is stated with the digitised data, so nothing is added. "
        "The check is the mean: the model's mean pressure is Q̄ (R1 + R2 + the vessels' Poiseuille resistance) and "
        "it matches the digitised curves' time means to within the digitisation error (column *mean, model − ref* "
        "below); an outflow pressure of 1 mmHg would show there as 1 mmHg.",
        "* **Reference curves** (`../shared/reference-data/xiao2014-flores2016-digitized/`, see its PROVENANCE.md): "
        "digitised with WebPlotDigitizer from the figures of Xiao et al. 2014 as plotted in Flores et al. 2016; "
        "pressure in Pa, flow in ml/s; whether the 3-D (FSI) or the 1-D curve of each figure was digitised is not "
        "certain. Stated error about 1–3 % in amplitude and 5–10 ms in time. Rows are not uniformly spaced and some "
        "are out of order: they are sorted by time, and every mean is a time mean (each row weighted by half the "
        "interval to its neighbours), so densely clicked parts of the beat do not count more.",
        "* **Errors**: e = P_model − P_ref at the reference rows; RMS is the time-RMS of e, peak the largest |e|; "
        "both in percent of the reference's pulse amplitude A = max − min, and absolute (mmHg, ml/s).",
        "* **Alignment in time.** The openBF inflow files and the digitised figures need not start the beat at the "
        "same instant. Each case's *clock offset* Δ is the delay that best aligns the model inflow with the case's "
        "digitised inflow curves (the mean over its digitisations), found from the inflow only, never from the "
        "compared pressures and flows. Every error is given with Δ applied (the model at t − Δ) and without "
        "(Δ = 0). " + _alignment_text(report),
        f"* **Thresholds** (tested in `tests/test_comparison.py`): the digitisation budget of each curve, RMS ≤ "
        f"sqrt(ε_A² + r_τ²) and peak ≤ ε_A + max|P_ref(t) − P_ref(t − τ)|/A with ε_A = {s.amplitude_error:.0%} of A "
        f"and τ = {s.timing_error * 1e3:.0f} ms (the upper ends of the stated errors; the timing part computed from "
        "the reference curve itself; ε_A read as a fraction of the plotted range, which is about the pulse amplitude), "
        "with Δ applied for every curve and also with Δ = 0 where |Δ| is within τ; the own lags within τ; the means "
        "within ε_A A. The model is given no allowance of its own, so the tests claim that what remains is within "
        "what the digitisation alone can explain.",
        "",
    ]
    lines += _benchmark_summary(report)
    for result in report.benchmarks:
        lines += _benchmark_section(result, report)
    lines += _expected_model_error(report)
    lines += _tree_sections(report, r_unit)
    lines += ["## Run", "",
              "Time per part (s): " + ", ".join(f"{k} {v:.1f}" for k, v in report.timings.items()) + ".", ""]
    return "\n".join(lines)


def _alignment_text(report: Report) -> str:
    """Which offsets exceed the timing error, and the spread of the per-curve lags, from the results."""
    tau = report.settings.timing_error
    big = [r for r in report.benchmarks if abs(r.offset) >= tau]
    small = [r for r in report.benchmarks if abs(r.offset) < tau]

    def offsets(results):
        return ", ".join(f"`{r.benchmark.name}` {r.offset * 1e3:+.1f} ms" for r in results)

    text = ""
    if big:
        text += (f"Offsets beyond the digitisation's timing error ({tau * 1e3:.0f} ms): {offsets(big)} — a real "
                 "difference of the clocks, seen alike by every inflow digitisation of the case. ")
    if small:
        text += (f"Within it: {offsets(small)}; there the offset is not distinguishable from digitisation error and "
                 "the unshifted comparison is as meaningful. ")
    text += ("The column *own lag − Δ* is the delay that would best fit each curve by itself, beyond Δ: a "
             "diagnostic, **not applied**. ")
    spread = []
    for r in report.benchmarks:
        lags = {kind: [1e3 * (c.lag - c.offset) for c in r.comparisons if c.quantity == kind]
                for kind in ("pressure", "flow")}
        if lags["pressure"] and lags["flow"]:
            p, q = lags["pressure"], lags["flow"]
            spread.append(f"`{r.benchmark.name}` pressures {round(min(p)):+d} … {round(max(p)):+d} ms, flows "
                          f"{round(min(q)):+d} … {round(max(q)):+d} ms")
    if spread:
        text += ("The figures of one case need not share one clock to better than the stated 5–10 ms (each figure's "
                 "axes are calibrated separately when it is digitised): " + "; ".join(spread) + ".")
    return text


def _benchmark_summary(report: Report) -> list:
    lines = ["## Summary of the benchmark cases", "",
             "Largest time-RMS error over the case's sites, in percent of the reference's pulse amplitude, with the "
             "clock offset Δ applied and without it.", "",
             "| case | clock offset Δ (ms) | Δ over the inflow digitisations (ms) | pressure RMS, worst (Δ / Δ = 0) "
             "| flow RMS, worst (Δ / Δ = 0) | within the digitisation budget (Δ / Δ = 0) |",
             "|---|---|---|---|---|---|"]
    for result in report.benchmarks:
        lags = [lag for _, lag, _ in result.inflow_fits]

        def worst(kind, result=result):
            picked = [c for c in result.comparisons if c.quantity == kind]
            if not picked:
                return "— (no digitised flow)"
            return (f"{max(c.rms / c.amplitude for c in picked):.2%} / "
                    f"{max(c.rms_raw / c.amplitude for c in picked):.2%}")

        ok = all(c.rms / c.amplitude <= c.budget_rms and c.peak / c.amplitude <= c.budget_peak
                 for c in result.comparisons)
        ok_raw = all(c.rms_raw / c.amplitude <= c.budget_rms and c.peak_raw / c.amplitude <= c.budget_peak
                     for c in result.comparisons)
        lines.append(f"| `{result.benchmark.name}` | {result.offset * 1e3:+.1f} | {min(lags) * 1e3:+.1f} … "
                     f"{max(lags) * 1e3:+.1f} | {worst('pressure')} | {worst('flow')} | "
                     f"{'yes' if ok else 'no'} / {'yes' if ok_raw else 'no'} |")
    lines.append("")
    return lines


def _benchmark_section(result: BenchmarkResult, report: Report) -> list:
    b = result.benchmark
    network = result.network
    mean_q = result.pss.waveform.mean
    lines = [f"## {b.title}: `{b.name}`", "",
             f"![{b.title}]({figure_name(b.name)})", "",
             f"Inflow `{result.inflow_path.name}`: period {result.period:.4g} s, mean {_mls(mean_q):.4g} ml/s. "
             f"Digitised inflows: " + ", ".join(
                 f"`{curve.path.name}` delay {lag * 1e3:+.1f} ms (residual RMS {rms / curve.amplitude:.1%} of A)"
                 for curve, lag, rms in result.inflow_fits)
             + f". Clock offset Δ = {result.offset * 1e3:+.1f} ms. Mean inlet pressure Q̄ × "
             f"{units.from_si(result.steady_resistance, 'resistance', 'mmHg*s/ml'):.4g} mmHg·s/ml (R1 + R2 and "
             f"Poiseuille) = {_mmhg(mean_q * result.steady_resistance):.2f} mmHg. Spatial discretisation "
             f"({result.pss.circuit.n_cells} T cells against exact transmission-line cells): at most "
             f"{result.discretisation_error:.1e} of A.", "",
             "| site | quantity | file (rows, out of order) | A | RMS | peak | RMS, Δ = 0 | peak, Δ = 0 | mean, "
             "model − ref | own lag − Δ (ms) | budget RMS / peak |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in result.comparisons:
        kind = {"pin-pout": "P_in − P_out"}.get(c.quantity, c.quantity)
        unit_q = "flow" if c.quantity == "flow" else "pressure"
        lines.append(
            f"| {c.site} | {kind} | `{c.curve.path.name}` ({c.curve.t.size}, {c.curve.out_of_order}) | "
            f"{_abs(c.amplitude, unit_q)} | {c.rms / c.amplitude:.2%} ({_abs(c.rms, unit_q)}) | "
            f"{c.peak / c.amplitude:.2%} ({_abs(c.peak, unit_q)}) | {c.rms_raw / c.amplitude:.2%} | "
            f"{c.peak_raw / c.amplitude:.2%} | {_abs(c.model_mean - c.reference_mean, unit_q)} | "
            f"{(c.lag - c.offset) * 1e3:+.1f} | {c.budget_rms:.1%} / {c.budget_peak:.1%} |")
    lines.append("")
    notes = _notes(result)
    lines += [f"* {note}" for note in notes]
    if notes:
        lines.append("")
    del network
    return lines


def _notes(result: BenchmarkResult) -> list:
    """What the figure of a case shows beyond the table (numbers from the result)."""
    name = result.benchmark.name
    if name == "boileau2015-common-carotid":
        c = next(c for c in result.comparisons if c.quantity == "pin-pout")
        return ["No digitised flow at the sites (only the inflow): the flow panels show the model alone.",
                f"P_in − P_out is the small pressure drop along the vessel (inertia and friction, "
                f"{_mmhg(c.amplitude):.1f} mmHg peak to peak), so relative to its own amplitude every error is "
                "several times larger. After the systolic peak the model's drop stays above the reference's, by up "
                f"to {c.peak / c.amplitude:.0%} of its amplitude ({_mmhg(c.peak):.2f} mmHg): Poiseuille friction "
                "with a flat-profile inertance is the 1-D model's approximation of the wall shear and the velocity "
                "profile, which a 3-D solution resolves."]
    if name == "boileau2015-upper-thoracic-aorta":
        return ["The digitised inlet pressure has an early-systolic notch (about 110–115 mmHg at 120–170 ms) that "
                "the linear model does not have; this case's largest error is there. A feature at the inlet of a "
                "3-D solution (the imposed velocity profile) would look like this, which suggests the 3-D curve was "
                "digitised here (unverified)."]
    if name == "boileau2015-aortic-bifurcation":
        c = next(c for c in result.comparisons if c.curve.path.name == "mid_ao_flow.csv")
        return [f"`{c.curve.path.name}` has {c.curve.out_of_order} rows out of order: on the steep parts of the "
                "beat they lie on a second trace a few ms later (the line's width or the figure's other curve); "
                "they are kept, sorted by time, and give the jagged error of that curve in the first panel."]
    return []


def _expected_model_error(report: Report) -> list:
    lines = ["## What part of the error the model explains", "",
             "The reference is either Xiao et al.'s 3-D fluid–structure simulation or a nonlinear 1-D solution of the "
             "same case; the model here is linear and 1-D. Xiao et al. 2014 find the 1-D and 3-D solutions in good "
             "agreement, best in diastole, and Boileau et al. 2015 report 1-D against 3-D differences of a few "
             "percent: if the 3-D curves were digitised, that much is expected even of an exact 1-D solution. A "
             "linear model adds the error of the nonlinear terms it drops, whose size is set by the relative area "
             "change over the pulse, "
             "ΔA/A ≈ ΔP/(ρc²) (the thin-wall law; the wave speed varies as A^(1/4), a quarter of that), and by the "
             "Mach number U/c of the peak mean velocity:", "",
             "| case | vessel | c (m/s) | pulse ΔP (mmHg) | ΔA/A | peak U/c |", "|---|---|---|---|---|---|"]
    for result in report.benchmarks:
        network = result.network
        first = result.benchmark.sites[0]
        vessel = network.vessel(first.vessel)
        c = float(vessel.wave_speed(0.0))
        p = result.site_pressure[first.label]
        q = result.site_flow[first.label]
        pulse = float(p.max() - p.min())
        strain = pulse / (vessel.density * c ** 2)
        mach = float(np.max(np.abs(q)) / vessel.area(0.0)) / c
        lines.append(f"| `{result.benchmark.name}` | {vessel.name} | {c:.2f} | {_mmhg(pulse):.1f} | {strain:.0%} | "
                     f"{mach:.2f} |")
    lines += ["", "The upper thoracic aorta has the largest area change and by far the largest Mach number, and it is "
              "where the remaining error is largest (its inlet pressure, in systole). Where the curves agree to "
              "within the "
              "digitisation budget the comparison cannot separate the model's own error from the digitisation's; the "
              "steady part (the means) agrees to a fraction of a mmHg, as it must for a linear model with the same "
              "resistances.", ""]
    return lines


def _tree_sections(report: Report, r_unit: str) -> list:
    s = report.settings
    lines = ["## ADAN56 and the 55-artery tree", "",
             "No digitised waveforms of these trees are in the reference data (the benchmark's own ADAN56 results are "
             "in the paper's supplementary material, not here), so this part shows the linear model's own results.",
             "", "### Input impedance, 0–20 Hz", "", "![input impedance](input_impedance.png)", "",
             "| f (Hz) | " + " | ".join(f"`{t.tree.name}` \\|Z\\| ({r_unit}) | phase (deg)" for t in report.trees)
             + " |", "|---" * (1 + 2 * len(report.trees)) + "|"]
    for f in s.impedance_table_f:
        cells = []
        for t in report.trees:
            i = int(np.argmin(np.abs(t.f - f)))
            cells += [f"{units.from_si(abs(t.z_in[i]), 'resistance', r_unit):.4g}",
                      f"{np.degrees(np.angle(t.z_in[i])):.1f}"]
        lines.append(f"| {f:g} | " + " | ".join(cells) + " |")
    lines += ["", "At high frequency the input impedance tends to the characteristic impedance ρc/A0 of the root "
              "(at its inlet): the waves reflected in the tree return with phases that cycle with frequency, so "
              "averaged over a band their contribution cancels, and the more so the wider and higher the band. "
              "Band means of Z_in / Z0 (complex, trapezoidal over the band):", "",
              "| tree | root vessel | Z0 root (" + r_unit + ") | " + " | ".join(
                  f"mean Z_in/Z0, {lo:g}–{hi:g} Hz" for lo, hi in report.trees[0].band_means) + " |",
              "|---|---|---|" + "---|" * len(report.trees[0].band_means)]
    for t in report.trees:
        lines.append(f"| `{t.tree.name}` | {t.root_vessel} | {units.from_si(t.z0_root, 'resistance', r_unit):.4g} | "
                     + " | ".join(f"{z.real:.3f} {z.imag:+.3f}j" for z in t.band_means.values()) + " |")
    lines.append("")
    for t in report.trees:
        from .periodic import pressure_summary

        summary = pressure_summary(t.t, t.site_pressure)
        lines += [f"### Pressure along the aorta to the femoral artery, `{t.tree.name}`", "",
                  f"Inflow: {t.inflow_label}; period {t.period:.4g} s, mean {_mls(t.mean_flow):.4g} ml/s, "
                  f"{s.tree_harmonics} harmonics. Path from the root to the distal end of `{t.femoral}` (node "
                  f"`{t.target}`), found by vessel names: " + " → ".join(f"`{n}`" for n in t.path_names)
                  + f". No outflow pressure is added (none is stated), so the mean is Q̄ × R_in(0) = "
                  f"{_mmhg(t.mean_flow * t.z_in[0].real):.1f} mmHg." + _tree_note(t), "",
                  f"![{t.tree.name} along the aorta]({t.tree.name}-along.png)", "",
                  f"![{t.tree.name} waveforms]({t.tree.name}-waveforms.png)", "",
                  "| site | vessel | distance (cm) | systolic (mmHg) | diastolic (mmHg) | pulse (mmHg) | mean (mmHg) | "
                  "pulse / root pulse |", "|---|---|---|---|---|---|---|---|"]
        root_pulse = summary["pulse"][0]
        for j, (label, vessel, d) in enumerate(t.sites):
            lines.append(f"| {label} | `{vessel}` | {d * 100:.1f} | {_mmhg(summary['systolic'][j]):.1f} | "
                         f"{_mmhg(summary['diastolic'][j]):.1f} | {_mmhg(summary['pulse'][j]):.1f} | "
                         f"{_mmhg(summary['mean'][j]):.1f} | {summary['pulse'][j] / root_pulse:.2f} |")
        k = np.arange(1, s.along_harmonics + 1)
        root = np.abs(t.harmonics_along[k, 0])
        end = np.abs(t.harmonics_along[k, -1])
        lines += ["", "Pressure amplitude per harmonic, root and femoral end (mmHg):", "",
                  "| harmonic | f (Hz) | root | femoral end | ratio |", "|---|---|---|---|---|"]
        for i, kk in enumerate(k):
            lines.append(f"| {kk} | {kk / t.period:.3g} | {_mmhg(root[i]):.2f} | {_mmhg(end[i]):.2f} | "
                         f"{end[i] / root[i]:.2f} |")
        lines.append("")
    return lines


def _tree_note(t: TreeResult) -> str:
    from .periodic import pressure_summary

    if t.tree.name == "stergiopulos1992-55":
        root = pressure_summary(t.t, t.site_pressure[:, 0])
        return (f" The levels are high (about {_mmhg(root['systolic']):.0f}/{_mmhg(root['diastolic']):.0f} mmHg at "
                "the root) because this tree's terminal resistances are inferred (steady input resistance "
                f"{units.from_si(t.z_in[0].real, 'resistance', 'mmHg*s/ml'):.3g} mmHg·s/ml, on the high side, see "
                "its README) and the inflow is not its own; the shape of the pulse and its amplification along the "
                "aorta are the informative part.")
    if t.tree.name == "adan56":
        return (" The walls are elastic, as in the benchmark's encoding (openBF's `adan56.yaml` has no wall "
                "viscosity).")
    return ""


def error_rows(report: Report) -> tuple[list, list]:
    """(header, rows) of the error table as CSV (SI and percent)."""
    header = ["case", "site", "quantity", "file", "rows", "amplitude_si", "rms_si", "rms_percent", "peak_si",
              "peak_percent", "rms_unshifted_percent", "peak_unshifted_percent", "mean_difference_si",
              "clock_offset_s", "own_lag_minus_offset_s", "budget_rms_percent", "budget_peak_percent"]
    rows = []
    for result in report.benchmarks:
        for c in result.comparisons:
            rows.append([result.benchmark.name, c.site, c.quantity, c.curve.path.name, str(c.curve.t.size),
                         f"{c.amplitude:.6g}", f"{c.rms:.6g}", f"{100 * c.rms / c.amplitude:.4f}", f"{c.peak:.6g}",
                         f"{100 * c.peak / c.amplitude:.4f}", f"{100 * c.rms_raw / c.amplitude:.4f}",
                         f"{100 * c.peak_raw / c.amplitude:.4f}", f"{c.model_mean - c.reference_mean:.6g}",
                         f"{c.offset:.6f}", f"{c.lag - c.offset:.6f}", f"{100 * c.budget_rms:.3f}",
                         f"{100 * c.budget_peak:.3f}"])
    return header, rows


def write_report(report: Report, directory) -> list:
    """Write ``README.md``, ``errors.csv`` and the figures into ``directory`` (all or nothing).  Returns the paths."""
    from .io.files import staged_directory
    from .plotting import comparison as plots

    directory = Path(directory)
    with staged_directory(directory) as staging:
        for result in report.benchmarks:
            plots.benchmark_figure(result, staging / figure_name(result.benchmark.name),
                                   report.settings.amplitude_error)
        plots.impedance_figure(report.trees, staging / "input_impedance.png")
        for tree in report.trees:
            plots.along_figure(tree, report.settings.along_harmonics, staging / f"{tree.tree.name}-along.png")
            plots.waveforms_figure(tree, staging / f"{tree.tree.name}-waveforms.png")
        header, rows = error_rows(report)
        (staging / "errors.csv").write_text("\n".join(",".join(r) for r in [header] + rows) + "\n", encoding="utf-8")
        (staging / "README.md").write_text(render_markdown(report), encoding="utf-8")
        names = sorted(p.name for p in staging.iterdir())
    return [directory / name for name in names]
