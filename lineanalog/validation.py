"""The network against the continuous theory: the numbers behind ``lineanalog validate``.

:func:`build_report` runs every comparison and returns a :class:`Report` (plain arrays and numbers, no figures);
:func:`render_markdown` turns it into the Markdown page and :func:`write_report` writes the page and the figures
(made by :mod:`lineanalog.plotting.validation`) atomically into a folder.

=====================  ========================================================================================
part                   what is compared
=====================  ========================================================================================
Fig. 5 a–d             the Fig. 5 tube, ωl/c_r = 0.1 … 20: network and reference solver with both Table I limits
Fig. 6 a, b            the dog aorta at ω = 200 rad/s: a_p/c_r against x/λ_r, and the view near x = 0
Fig. 7                 how large ωl/c_r must be for the oscillation about the infinite-frequency limit to stay
                       under 5 % and 12.5 %, c/A0 linear from a matched end
Table I                each limit, the network's value and the error at small and large ωl/c_r; β-slopes
convergence            error against cells per shortest wavelength for T, π, Γ and exact cells (dog aorta)
junctions              Γ of eq. 6 (n daughters) against the reflection measured in the network
=====================  ========================================================================================
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from . import theory
from .along import AlongVessel
from .network import Discretisation

__all__ = [
    "Settings", "Report", "build_report", "render_markdown", "write_report", "with_cells",
    "cells_per_shortest_wavelength", "observed_order", "running_mean", "ripple_periods", "LinearImpedanceTube",
    "oscillation_deviation", "JUNCTIONS",
]

QUANTITIES = ("pressure_ratio", "velocity_ratio", "pressure_phase_velocity", "velocity_phase_velocity")
LABELS = {"pressure_ratio": "|P/Pr|", "velocity_ratio": "|V/Vr|", "pressure_phase_velocity": "a_p/c_r",
          "velocity_phase_velocity": "a_v/c_r"}
CELL_LABELS = {key: value.replace("|", "\\|") for key, value in LABELS.items()}  # inside Markdown tables


@dataclass(frozen=True)
class Settings:
    """What :func:`build_report` computes.  :meth:`quick` is a reduced setting for tests (a few seconds)."""

    fig5_betas: tuple = (0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0)
    cells_per_wavelength: float = 40.0
    shape: str = "T"
    fig6_omega: float = 200.0
    refinements: tuple = (10, 20, 40, 80, 160, 320)
    shapes: tuple = ("T", "pi", "gamma", "exact")
    small_betas: tuple = (0.025, 0.05, 0.1, 0.2)
    large_betas: tuple = (5.0, 10.0, 20.0, 40.0)
    fig7_y: tuple = tuple(np.geomspace(0.03, 5.0, 64))
    fig7_ratios: tuple = tuple(np.geomspace(0.05, 0.9, 12))
    fig7_beta_max: float = 40.0
    fig7_thresholds: tuple = (0.05, 0.125)
    reference_points: int = 1201

    @classmethod
    def quick(cls) -> Settings:
        return cls(fig5_betas=(0.1, 0.5, 5.0, 20.0), refinements=(20, 40, 80, 160), small_betas=(0.05, 0.1, 0.2),
                   large_betas=(10.0, 20.0, 40.0), fig7_y=tuple(np.geomspace(0.1, 3.0, 8)),
                   fig7_ratios=(0.1, 0.3, 0.6), fig7_beta_max=20.0,
                   reference_points=601)


# --- helpers shared with the tests ------------------------------------------------------------------------------
def with_cells(network, shape: str, cells: int):
    """The network with every vessel cut into ``cells`` cells of ``shape``."""
    return dataclasses.replace(network, discretisation=Discretisation(shape=shape, cells=int(cells)))


def cells_per_shortest_wavelength(vessel, omega: float, per_wavelength: float) -> int:
    """Cells so that the shortest local wavelength 2π c_min / ω in ``vessel`` holds ``per_wavelength`` cells."""
    c_min = float(np.min(vessel.wave_speed(np.linspace(0.0, vessel.length, 2001))))
    return int(np.ceil(per_wavelength * vessel.length * omega / (2.0 * np.pi * c_min)))


def observed_order(cells, errors) -> float:
    """Least-squares slope of −log(error) against log(cells): the observed order of accuracy."""
    return float(-np.polyfit(np.log(np.asarray(cells, dtype=float)), np.log(np.asarray(errors, dtype=float)), 1)[0])


def running_mean(values, tau, window, per_window=40):
    """Moving average of ``values`` (…, n) over exactly one ``window`` of the travel time ``tau`` (n,).

    The samples are resampled (linearly) on a uniform τ grid whose step divides the window exactly — the ripple
    of eq. 21 is periodic in τ, not in x when c varies — and averaged by the trapezoidal rule over one window,
    which is exact for a periodic ripple (a boxcar of one sample too many or a rounded window would leak an
    O(1/β) fraction of the ripple into the mean).  Returns (τ at the window centres, means).
    """
    tau = np.asarray(tau, dtype=float)
    order = np.argsort(tau)
    tau, values = tau[order], np.asarray(values)[..., order]
    step = window / per_window
    count = int(np.floor((tau[-1] - tau[0]) / step * (1 + 1e-12))) + 1
    if count <= per_window:
        raise ValueError("the averaging window is longer than the interval")
    grid = tau[0] + step * np.arange(count)
    resampled = np.apply_along_axis(lambda v: np.interp(grid, tau, v), -1, values)
    cumulative = np.concatenate((np.zeros(resampled.shape[:-1] + (1,)), np.cumsum(resampled, axis=-1)), axis=-1)
    sums = cumulative[..., per_window + 1:] - cumulative[..., :-per_window - 1]  # samples j … j + per_window
    ends = 0.5 * (resampled[..., :count - per_window] + resampled[..., per_window:])
    return grid[:count - per_window] + 0.5 * window, (sums - ends) / per_window


def ripple_periods(s, deviation, wave_speed, omega, detrend=True):
    """Periods of an oscillating ``deviation`` along s, as multiples of half the local wavelength π c / ω.

    The deviation's running mean over one oscillation (π/ω in τ) is subtracted (``detrend``; this keeps only the
    interior, half an oscillation from each end), zero crossings are located by linear interpolation, and every
    second crossing closes a period, compared with π c(s) / ω at its middle crossing.  Returns the ratios (empty
    with fewer than 3 crossings).
    """
    s = np.asarray(s, dtype=float)
    d = np.asarray(deviation, dtype=float)
    wave_speed = np.asarray(wave_speed, dtype=float)
    if detrend:
        tau = np.concatenate(([0.0], np.cumsum(np.diff(s) * 0.5 * (1 / wave_speed[1:] + 1 / wave_speed[:-1]))))
        try:
            centres, mean = running_mean(d, tau, np.pi / omega)
        except ValueError:
            return np.empty(0)
        inside = (tau >= centres[0]) & (tau <= centres[-1])
        s, d, wave_speed = s[inside], d[inside] - np.interp(tau[inside], centres, mean), wave_speed[inside]
    flips = np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)
    crossings = s[flips] - d[flips] * (s[flips + 1] - s[flips]) / (d[flips + 1] - d[flips])
    if crossings.size < 3:
        return np.empty(0)
    periods = crossings[2:] - crossings[:-2]
    expected = np.pi * np.interp(crossings[1:-1], s, wave_speed) / omega
    return periods / expected


@dataclass(frozen=True)
class LinearImpedanceTube:
    """The Fig. 7 case: c constant and c/A0 rising linearly towards the impedance-matched end x = 0.

    c/A0 = (c_r/A_r)(1 + x/𝓛) on −l ≤ x ≤ 0 (A0 = A_r / (1 + x/𝓛), l < 𝓛), so (c/A0)⁻¹ d(c/A0)/dx = 1/𝓛 at
    x = 0: 𝓛 is the paper's local length at the matched end.  c/A0 rises distally, as in the aorta and the Fig. 5
    and Fig. 6 tubes.  A duck-typed vessel for :mod:`lineanalog.theory`.
    """

    local_length: float
    length: float
    wave_speed_value: float = 1.0
    area_reference: float = 1.0
    density: float = 1.0
    name: str = "linear c/A0"

    def area(self, s):
        x = np.asarray(s, dtype=float) - self.length
        return self.area_reference / (1.0 + x / self.local_length)

    def stiffness(self, s):
        return self.density * self.wave_speed_value ** 2 / self.area(s)

    def wave_speed(self, s):
        return np.full(np.shape(s), self.wave_speed_value)


def _deviation_along(tube, omega, s):
    """Running D over [x, 0] for every x: max | |P| − |P_∞| | over [x, 0] divided by |P(x)|, from x = 0 outwards."""
    line = theory.integrate_line(tube, omega, pressure=1.0, velocity=1.0 / (tube.density * tube.wave_speed_value),
                                 s=s, rtol=1e-10)
    limit = theory.table_one(tube, s, "infinite").pressure_ratio
    deviation = np.abs(np.abs(line.pressure) - limit)
    return np.maximum.accumulate(deviation[::-1]) / np.abs(line.pressure[::-1])


def oscillation_deviation(local_length_over_wavelength: float, beta_max: float, smallest_ratio=0.05,
                          points_per_wavelength=160):
    """D(β) for the :class:`LinearImpedanceTube` with 𝓛/λ_r given: the largest deviation of |P| from the
    infinite-frequency limit over −l ≤ x ≤ 0, relative to |P(−l)|, as a function of β = ωl/c_r.

    One initial-value solve from the matched end (the paper's Fig. 3) serves every length l at once, since the
    solution on [−l, 0] does not depend on l.  Lengths run up to β_max, or until c/A0 has fallen to
    ``smallest_ratio`` of its value at x = 0 (the linear profile ends at l = 𝓛).  Returns (β samples, D).
    """
    omega = 2.0 * np.pi  # c = 1 and λ_r = 1
    l_max = min(beta_max / omega, (1.0 - smallest_ratio) * local_length_over_wavelength)
    tube = LinearImpedanceTube(local_length=local_length_over_wavelength, length=l_max)
    s = np.linspace(0.0, l_max, max(int(np.ceil(points_per_wavelength * l_max)) + 1, 101))
    d = _deviation_along(tube, omega, s)
    return (omega * (l_max - s[::-1]))[1:], d[1:]


def required_beta(ratio: float, betas, threshold: float):
    """For a linear-c/A0 tube whose c/A0 at x = −l is ``ratio`` times that at x = 0: D at each β (``betas``,
    ascending) and the smallest β beyond which D stays under ``threshold`` (inf if it never does, up to the last β).

    The tube's shape is fixed (𝓛 = l / (1 − ratio)), so β alone sets the wavelength: one solve per β.
    """
    tube = LinearImpedanceTube(local_length=1.0 / (1.0 - ratio), length=1.0)
    d = np.empty(len(betas))
    for k, beta in enumerate(betas):
        s = np.linspace(0.0, 1.0, max(int(np.ceil(160 * beta / (2 * np.pi))) + 1, 101))
        d[k] = _deviation_along(tube, beta, s)[-1]
    above = np.flatnonzero(d >= threshold)
    if above.size == 0:
        return d, float(betas[0])
    return d, (float(betas[above[-1] + 1]) if above[-1] < len(betas) - 1 else np.inf)


# --- the report ---------------------------------------------------------------------------------------------------
@dataclass
class Report:
    """Everything :func:`render_markdown` and the figures need."""

    settings: Settings
    fig5: dict = field(default_factory=dict)
    fig6: dict = field(default_factory=dict)
    fig7: dict = field(default_factory=dict)
    table_one: dict = field(default_factory=dict)
    convergence: dict = field(default_factory=dict)
    junctions: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)


def _reference_along(vessel, omegas, s, termination, amplitude=1.0):
    return AlongVessel.from_line(theory.solve_line(vessel, omegas, s=s, termination=termination, amplitude=amplitude))


def _max_relative(a, b):
    return float(np.nanmax(np.abs(a - b) / np.abs(b)))


def _fig5(settings: Settings) -> dict:
    from . import examples, solve

    network = examples.load("fig5-tube")
    vessel = network.vessels[0]
    c_r = float(vessel.wave_speed(vessel.length))
    betas = np.asarray(settings.fig5_betas, dtype=float)
    omegas = betas * c_r / vessel.length
    cells = cells_per_shortest_wavelength(vessel, omegas.max(), settings.cells_per_wavelength)
    solution = solve(with_cells(network, settings.shape, cells), f=omegas / (2 * np.pi))
    net = AlongVessel.from_solution(solution, vessel.name)
    termination = network.terminations[vessel.distal]
    ref_at_nodes = _reference_along(vessel, omegas, net.s, termination)
    fine = np.linspace(0.0, vessel.length, settings.reference_points)
    ref = _reference_along(vessel, omegas, fine, termination)
    zero, infinite = theory.table_one(vessel, fine, "zero"), theory.table_one(vessel, fine, "infinite")
    errors = {q: [_max_relative(getattr(net, q)[i], getattr(ref_at_nodes, q)[i]) for i in range(betas.size)]
              for q in QUANTITIES}
    # what the paper says the figure shows, in numbers
    zero_nodes = theory.table_one(vessel, net.s, "zero")
    on_zero = {float(b): {q: float(np.max(np.abs(getattr(net, q)[i] / getattr(zero_nodes, q) - 1)))
                          for q in QUANTITIES} for i, b in enumerate(betas) if b <= 0.5}
    tau = theory.front_arrival_time(vessel, fine, vessel.length)
    ripple = {}
    for i, b in enumerate(betas):
        if b < 5:
            continue
        d = ref.pressure_ratio[i] / infinite.pressure_ratio - 1
        _, mean = running_mean(d, tau, np.pi / omegas[i])
        periods = ripple_periods(fine, d, vessel.wave_speed(fine), omegas[i])
        if periods.size == 0:  # under two oscillations in the tube: crossings of the deviation itself
            periods = ripple_periods(fine, d, vessel.wave_speed(fine), omegas[i], detrend=False)
        ripple[float(b)] = {"max_deviation": float(np.max(np.abs(d))), "mean_deviation": float(np.max(np.abs(mean))),
                            "period_ratio": float(np.mean(periods)) if periods.size else float("nan"),
                            "period_spread": float(np.ptp(periods)) if periods.size else float("nan"),
                            "periods": int(periods.size),
                            "eq21_half_amplitude": float(theory.ripple_coefficient(vessel, omegas[i]) / 2)}
    return {"vessel": vessel, "betas": betas, "omegas": omegas, "cells": cells, "shape": settings.shape,
            "network": net, "reference": ref, "zero": zero, "infinite": infinite, "errors": errors,
            "on_zero_limit": on_zero, "ripple": ripple}


def _fig6(settings: Settings) -> dict:
    from . import examples, solve

    network = examples.load("dog-aorta-fig6")
    vessel = network.vessels[0]
    omega = settings.fig6_omega
    cells = cells_per_shortest_wavelength(vessel, omega, settings.cells_per_wavelength)
    solution = solve(with_cells(network, settings.shape, cells), f=[omega / (2 * np.pi)])
    net = AlongVessel.from_solution(solution, vessel.name)
    termination = network.terminations[vessel.distal]
    fine = np.linspace(0.0, vessel.length, 4 * settings.reference_points)
    ref = _reference_along(vessel, omega, fine, termination)
    ref_nodes = _reference_along(vessel, omega, net.s, termination)
    return {"vessel": vessel, "omega": omega, "cells": cells, "network": net, "reference": ref,
            "zero": theory.table_one(vessel, fine, "zero"), "infinite": theory.table_one(vessel, fine, "infinite"),
            "beta": float(net.beta[0]),
            "ap_error": _max_relative(net.pressure_phase_velocity[0], ref_nodes.pressure_phase_velocity[0])}


def _fig7(settings: Settings) -> dict:
    from . import examples

    y = np.asarray(settings.fig7_y, dtype=float)
    beta_grid = np.geomspace(0.1, settings.fig7_beta_max, 160)
    deviation = np.full((y.size, beta_grid.size), np.nan)
    for i, value in enumerate(y):
        beta, d = oscillation_deviation(value, settings.fig7_beta_max)
        inside = beta_grid <= beta[-1]
        deviation[i, inside] = np.interp(beta_grid[inside], beta, d)
    ratios = np.asarray(settings.fig7_ratios, dtype=float)
    betas = np.geomspace(0.2, settings.fig7_beta_max, 48)
    shapes = {}
    for t in settings.fig7_thresholds:
        needed = [required_beta(r, betas, t)[1] for r in ratios]
        # eq. 21: the relative oscillation (1/2π)(4𝓛/λ_r)⁻¹ at x = 0, where |P| = |P_r|, over |P(−l)| ≈ √ratio |P_r|
        estimate = (1.0 - ratios) / (4.0 * t * np.sqrt(ratios))
        shapes[t] = {"computed": np.array(needed), "eq21": estimate}
    aorta = examples.load("dog-aorta-fig6").vessels[0]
    c_r = float(aorta.wave_speed(aorta.length))
    ratio = float(aorta.characteristic_impedance(0.0) / aorta.characteristic_impedance(aorta.length))
    equivalent = aorta.length / (1.0 - ratio)  # the linear c/A0 with the aorta's end-to-end change
    f = np.array([1.0, 2.0, 3.0, 5.0, 8.0, 10.0, 200.0 / (2 * np.pi)])
    return {"y": y, "beta": beta_grid, "deviation": deviation, "ratios": ratios, "shapes": shapes,
            "thresholds": settings.fig7_thresholds,
            "aorta": {"f": f, "y": equivalent * f / c_r, "beta": 2 * np.pi * f * aorta.length / c_r,
                      "ratio": ratio, "equivalent_length": equivalent,
                      "local_length": 1.0 / abs(theory.impedance_log_gradient(aorta))}}


def _table_one(settings: Settings, fig5: dict) -> dict:
    vessel = fig5["vessel"]
    betas = fig5["betas"]
    net = fig5["network"]
    s = net.s
    c_r = float(vessel.wave_speed(vessel.length))
    rows = []
    for regime, beta in (("zero", float(betas.min())), ("infinite", float(betas.max()))):
        i = int(np.argmin(np.abs(betas - beta)))
        limit = theory.table_one(vessel, s, regime)
        tau = theory.front_arrival_time(vessel, s, vessel.length)
        for q in QUANTITIES:
            lim, value = getattr(limit, q), getattr(net, q)[i]
            row = {"quantity": q, "regime": regime, "beta": beta, "limit": float(lim[0]), "network": float(value[0]),
                   "error": float(value[0] - lim[0]), "max_error": float(np.max(np.abs(value - lim)))}
            if regime == "infinite":
                _, mean = running_mean(value - lim, tau, np.pi / fig5["omegas"][i])
                row["max_mean_error"] = float(np.max(np.abs(mean)))
            rows.append(row)
    # β-slopes from the reference solver on the Fig. 5 tube and the dog aorta
    from . import examples

    slopes = {}
    for name in ("fig5-tube", "dog-aorta-fig6"):
        v = examples.load(name).vessels[0]
        c_r = float(v.wave_speed(v.length))
        fine = np.linspace(0.0, v.length, settings.reference_points)
        for regime, beta_values in (("zero", settings.small_betas), ("infinite", settings.large_betas)):
            limit = theory.table_one(v, fine, regime)
            ref = _reference_along(v, np.asarray(beta_values) * c_r / v.length, fine, None)
            errors = {q: [float(np.max(np.abs(getattr(ref, q)[k] - getattr(limit, q))))
                          for k in range(len(beta_values))] for q in QUANTITIES}
            slopes[(name, regime)] = {"betas": list(beta_values), "errors": errors,
                                      "slopes": {q: -observed_order(beta_values, e) for q, e in errors.items()}}
    return {"rows": rows, "slopes": slopes}


def _convergence(settings: Settings) -> dict:
    from . import examples, solve

    network = examples.load("dog-aorta-fig6")
    vessel = network.vessels[0]
    omega = settings.fig6_omega
    termination = network.terminations[vessel.distal]
    results = {}
    for shape in settings.shapes:
        per, complex_error, modulus_error, ap_error = [], [], [], []
        for n in settings.refinements:
            cells = cells_per_shortest_wavelength(vessel, omega, n)
            solution = solve(with_cells(network, shape, cells), f=[omega / (2 * np.pi)])
            net = AlongVessel.from_solution(solution, vessel.name)
            ref = _reference_along(vessel, omega, net.s, termination, network.source.amplitude)
            p_net, p_ref = net.pressure[0], ref.pressure[0]
            per.append(n)
            complex_error.append(float(np.max(np.abs(p_net - p_ref)) / np.max(np.abs(p_ref))))
            modulus_error.append(_max_relative(np.abs(p_net), np.abs(p_ref)))
            ap_error.append(_max_relative(net.pressure_phase_velocity[0], ref.pressure_phase_velocity[0]))
        results[shape] = {"cells_per_wavelength": per, "pressure": complex_error, "modulus": modulus_error,
                          "ap": ap_error, "order": observed_order(per, complex_error),
                          "order_modulus": observed_order(per, modulus_error),
                          "order_ap": observed_order(per, ap_error)}
    return {"vessel": vessel, "omega": omega, "beta": omega * vessel.length / float(vessel.wave_speed(vessel.length)),
            "results": results}


JUNCTIONS = (
    # name, parent (area m², c m/s), daughters [(area, c), ...]
    ("area step 1 → 0.5", (1e-4, 5.0), [(0.5e-4, 5.0)]),
    ("area step 1 → 2", (1e-4, 5.0), [(2e-4, 5.0)]),
    ("stiffer: c 5 → 8 m/s", (1e-4, 5.0), [(1e-4, 8.0)]),
    ("bifurcation, area ratio 1.15", (1e-4, 5.0), [(0.575e-4, 5.0), (0.575e-4, 5.0)]),
    ("bifurcation, ratio 0.8, stiffer daughters", (1e-4, 5.0), [(0.4e-4, 6.0), (0.4e-4, 6.0)]),
    ("asymmetric bifurcation", (1e-4, 5.0), [(0.6e-4, 5.0), (0.25e-4, 7.0)]),
    ("trifurcation", (1e-4, 5.0), [(0.3e-4, 6.0), (0.3e-4, 6.0), (0.2e-4, 7.0)]),
    ("matched trifurcation (ΣY = Y1)", (1e-4, 5.0), [(0.5e-4, 5.0), (0.3e-4, 5.0), (0.2e-4, 5.0)]),
)


def junction_network(parent, daughters, shape, cells_per_wavelength, f):
    """A parent vessel (0.2 m) meeting matched uniform daughters (0.15 m) at node ``junction``, driven by flow."""
    from .io.netlist import parse_document

    vessels = [{"name": "parent", "proximal": "inlet", "distal": "junction", "length": 0.2, "area": parent[0],
                "wave_speed": parent[1]}]
    terminations = []
    for k, (area, c) in enumerate(daughters):
        vessels.append({"name": f"daughter{k + 1}", "proximal": "junction", "distal": f"end{k + 1}", "length": 0.15,
                        "area": area, "wave_speed": c})
        terminations.append({"node": f"end{k + 1}", "kind": "matched"})
    document = {"netlist": {"title": "junction", "units": "SI"}, "blood": {"density": 1050.0},
                "analysis": {"frequencies": [f]},
                "discretisation": {"shape": shape, "cells_per_wavelength": cells_per_wavelength, "min_cells": 2},
                "vessel": vessels, "termination": terminations,
                "source": {"node": "inlet", "kind": "flow", "amplitude": 1e-6}}
    return parse_document(document, source="<junction>")


def _junctions(settings: Settings) -> list:
    from . import solve

    rho, f = 1050.0, 5.0
    out = []
    for name, parent, daughters in JUNCTIONS:
        y1 = parent[0] / (rho * parent[1])
        theory_gamma = float(theory.junction_reflection(y1, [a / (rho * c) for a, c in daughters]))
        measured = {}
        for shape in ("T", "exact"):
            solution = solve(junction_network(parent, daughters, shape, settings.cells_per_wavelength, f))
            measured[shape] = complex(solution.reflection_coefficient("junction")[0])
        out.append({"name": name, "daughters": len(daughters), "theory": theory_gamma, "T": measured["T"],
                    "exact": measured["exact"], "error_T": abs(measured["T"] - theory_gamma),
                    "error_exact": abs(measured["exact"] - theory_gamma)})
    return out


def build_report(settings: Settings | None = None) -> Report:
    """Run every comparison (about half a minute with the default settings)."""
    settings = settings or Settings()
    report = Report(settings=settings)
    for part, job in (("fig5", lambda: _fig5(settings)), ("fig6", lambda: _fig6(settings)),
                      ("fig7", lambda: _fig7(settings)), ("table_one", lambda: _table_one(settings, report.fig5)),
                      ("convergence", lambda: _convergence(settings)), ("junctions", lambda: _junctions(settings))):
        start = time.perf_counter()
        setattr(report, part, job())
        report.timings[part] = time.perf_counter() - start
    return report


# --- Markdown -----------------------------------------------------------------------------------------------------
FIGURES = {
    "fig5a.png": "Fig. 5a: |P/Pr|", "fig5b.png": "Fig. 5b: |V/Vr|", "fig5c.png": "Fig. 5c: a_p/c_r",
    "fig5d.png": "Fig. 5d: a_v/c_r", "fig6a.png": "Fig. 6a: a_p/c_r, dog aorta", "fig6b.png": "Fig. 6b: near x = 0",
    "fig7.png": "Fig. 7-style chart", "convergence.png": "convergence", "junctions.png": "junction reflection",
}


def _g(value, digits=4):
    return f"{value:.{digits}g}"


def _e(value):
    return f"{value:.2e}"


def render_markdown(report: Report) -> str:
    """The validation page (Markdown) for ``report``."""
    s = report.settings
    f5, f6, f7, t1, cv = report.fig5, report.fig6, report.fig7, report.table_one, report.convergence
    lines = [
        "# Validation: the lumped network against the continuous theory",
        "",
        "<!-- generated by `lineanalog validate`; do not edit by hand -->",
        "",
        "Every number and figure on this page is produced by `lineanalog validate -o docs/validation` (source: "
        "`lineanalog/validation.py`, figures `lineanalog/plotting/validation.py`).  The *reference* is "
        "`lineanalog.theory.solve_line`: eqs. 1 and 12 integrated by scipy's DOP853 at rtol = 1e-12 (error against "
        "exact solutions ~1e-12, `tests/test_theory.py`).  The *network* is `lineanalog.solve` on the bundled "
        f"netlists with {f5['shape']} cells, {_g(s.cells_per_wavelength)} cells per shortest wavelength, unless "
        "said otherwise.  Along-vessel quantities are normalised the paper's way (r = the distal matched end, "
        "x = 0); apparent phase velocities follow eq. 22, a = −ω (dθ/dx)⁻¹, from the unwrapped phase "
        "differentiated at second order on the network's node positions (`lineanalog.along.AlongVessel`).",
        "",
        "## Fig. 5: the Fig. 5 tube (A0/Ar = 1, E/Er = 1 + 0.6 x/l, matched at x = 0, zero mean flow)",
        "",
        f"ωl/c_r = {', '.join(_g(b) for b in f5['betas'])}; {f5['cells']} cells.  Lines: reference solver; "
        "markers: network; black dashed: Table I zero-frequency limit; black dotted: infinite-frequency limit.",
        "",
        "![Fig. 5a](fig5a.png) ![Fig. 5b](fig5b.png)",
        "",
        "![Fig. 5c](fig5c.png) ![Fig. 5d](fig5d.png)",
        "",
        "Network against reference, largest relative difference over the tube:",
        "",
        "| ωl/c_r | " + " | ".join(CELL_LABELS[q] for q in QUANTITIES) + " |",
        "|---|" + "---|" * len(QUANTITIES),
    ]
    for i, b in enumerate(f5["betas"]):
        lines.append(f"| {_g(b)} | " + " | ".join(_e(f5["errors"][q][i]) for q in QUANTITIES) + " |")
    lines += ["", "What the paper says the figure shows, measured:", ""]
    for b, dev in f5["on_zero_limit"].items():
        lines.append(f"- ωl/c_r = {_g(b)}: largest relative distance of the network from the zero-frequency limit: "
                     + ", ".join(f"{LABELS[q]} {100 * v:.2g} %" for q, v in dev.items())
                     + " (the departure grows like (ωl/c_r)², Table I below).")
    for b, r in f5["ripple"].items():
        lines.append(f"- ωl/c_r = {_g(b)}: |P/Pr| oscillates about the infinite-frequency limit by at most "
                     f"{100 * r['max_deviation']:.2g} % (eq. 21: ±{100 * r['eq21_half_amplitude']:.2g} %); its "
                     f"running mean over one oscillation departs by at most {100 * r['mean_deviation']:.2g} %; the "
                     f"oscillation's period is {r['period_ratio']:.3f} × half the local wavelength π c(x)/ω "
                     f"({r['periods']} period{'s' if r['periods'] != 1 else ''} measured"
                     + (f", spread {r['period_spread']:.2g})." if r["periods"] > 1 else ")."))
    lines += [
        "",
        f"## Fig. 6: the dog aorta at ω = {_g(f6['omega'])} rad/s (ωl/c_r = {_g(f6['beta'])})",
        "",
        f"{f6['cells']} cells; network a_p/c_r against the reference: largest relative difference "
        f"{_e(f6['ap_error'])}.  Over many wavelengths a_p oscillates about the infinite-frequency limit c/c_r; "
        "within a fraction of a wavelength of x = 0 it follows the zero-frequency limit A0/A_r.",
        "",
        "![Fig. 6a](fig6a.png) ![Fig. 6b](fig6b.png)",
        "",
        "## Fig. 7: how large ωl/c_r must be",
        "",
        "The paper's Fig. 7 is 'a very crude estimate', for c/A0 increasing linearly to an impedance-matched end at "
        "x = 0, of how large ωl/c_r must be for the largest oscillation about the infinite-frequency solution over "
        "the tube to stay under 5 % and 12.5 % of the pressure amplitude at x = −l.  Here it is computed.  The tube "
        "has c constant and c/A0 = (c_r/A_r)(1 + x/𝓛) on −l ≤ x ≤ 0, rising towards the matched end as in the "
        "aorta.  𝓛 is the paper's local length (c/A0)/(d(c/A0)/dx) at x = 0; λ_r = 2π c_r/ω.  The quantity is "
        "D = max over the tube of | |P| − |P_∞| |, divided by |P(−l)|, with P_∞ the infinite-frequency solution "
        "(eq. 23, Γ = 0) and P the reference solution from the matched end (P_r = ρ c_r V_r).",
        "",
        "- Left: D over the paper's plane (𝓛/λ_r, ωl/c_r).  Each point is one tube in units of the wavelength "
        "(l/𝓛 = (ωl/c_r)/(2π 𝓛/λ_r) < 1; the white corner is outside the family).  One initial-value solve per "
        "𝓛/λ_r covers every length.  A tube of fixed shape is a ray through the origin, and its frequencies move "
        "out along it.  So 'how large ωl/c_r must be' is where its ray crosses the contour.  The dashed curves are "
        "eq. 21's estimate: the oscillation (1/2π)(4𝓛/λ_r)⁻¹ relative to |P| at x = 0, over "
        "|P(−l)|/|P_r| = (1 − l/𝓛)^{1/2}.",
        "- Right: the same answer for tubes of fixed shape, against the total change of c/A0 along the tube.  It "
        "is computed (one solve per ωl/c_r) and estimated by eq. 21: ωl/c_r = (1 − R)/(4 t √R), with "
        "R = (c/A0)_{−l}/(c/A0)_r and t the threshold.",
        "",
        f"The circles are the dog aorta of Fig. 6 ({', '.join(_g(fv, 3) for fv in f7['aorta']['f'])} Hz).  Its c/A0 "
        f"falls to R = {f7['aorta']['ratio']:.3f} of the distal value along the aorta, but not linearly.  As in the "
        "paper its place is approximate: it is drawn as the linear profile with the same end-to-end change "
        f"(𝓛 = l/(1 − R) = {100 * f7['aorta']['equivalent_length']:.3g} cm; the true local 𝓛 at x = 0 is "
        f"{100 * f7['aorta']['local_length']:.3g} cm).",
        "",
        "![Fig. 7](fig7.png)",
        "",
        "| R = (c/A0)_{−l}/(c/A0)_r | " + " | ".join(f"ωl/c_r needed, {100 * t:g} % (computed / eq. 21)"
                                                for t in f7["thresholds"]) + " |",
        "|---|" + "---|" * len(f7["thresholds"]),
    ]
    for k, r in enumerate(f7["ratios"]):
        cells = []
        for t in f7["thresholds"]:
            computed, estimate = f7["shapes"][t]["computed"][k], f7["shapes"][t]["eq21"][k]
            cells.append(("> " + _g(s.fig7_beta_max) if np.isinf(computed) else _g(computed, 3)) + " / "
                         + _g(estimate, 3))
        lines.append(f"| {r:.3f} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Table I with numbers (Fig. 5 tube)",
        "",
        f"Network values at x = −l, at ωl/c_r = {_g(t1['rows'][0]['beta'])} (zero-frequency column) and "
        f"{_g(t1['rows'][-1]['beta'])} (infinite-frequency column).  The last columns give the largest difference "
        "over the tube and, at large ωl/c_r, that of the running mean over one oscillation.",
        "",
        "| quantity | limit | ωl/c_r | limit at x = −l | network | network − limit | max over x "
        "| max of running mean |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in t1["rows"]:
        mean = _e(r["max_mean_error"]) if "max_mean_error" in r else "—"
        lines.append(f"| {CELL_LABELS[r['quantity']]} | {r['regime']} | {_g(r['beta'])} | {_g(r['limit'], 6)} | "
                     f"{_g(r['network'], 6)} | {r['error']:+.2e} | {_e(r['max_error'])} | {mean} |")
    lines += ["", "How the reference solution approaches each limit: largest |value − limit| over the tube, with "
              "the fitted slope in ωl/c_r (zero-frequency limit: expected +2; infinite-frequency: expected −1).", "",
              "| tube | limit | ωl/c_r | " + " | ".join(CELL_LABELS[q] for q in QUANTITIES) + " |",
              "|---|---|---|" + "---|" * len(QUANTITIES)]
    for (name, regime), entry in t1["slopes"].items():
        for k, b in enumerate(entry["betas"]):
            lines.append(f"| {name} | {regime} | {_g(b)} | " + " | ".join(_e(entry["errors"][q][k]) for q in QUANTITIES)
                         + " |")
        lines.append(f"| {name} | {regime} | **slope** | " + " | ".join(f"**{entry['slopes'][q]:+.2f}**"
                                                                        for q in QUANTITIES) + " |")
    lines += [
        "",
        f"## Convergence: the dog aorta at ω = {_g(cv['omega'])} rad/s (ωl/c_r = {_g(cv['beta'])})",
        "",
        "Error of the network against the reference solver at the network's pressure nodes, against cells per "
        "shortest local wavelength 2π c_min/ω: complex P (largest |ΔP| / largest |P|), |P| (largest relative), "
        "a_p (largest relative).  Observed orders are least-squares slopes over all refinements.",
        "",
        "![convergence](convergence.png)",
        "",
        "| cells | cells/λ | P | \\|P\\| | a_p |",
        "|---|---|---|---|---|",
    ]
    for shape, r in cv["results"].items():
        for k, n in enumerate(r["cells_per_wavelength"]):
            lines.append(f"| {shape} | {n} | {_e(r['pressure'][k])} | {_e(r['modulus'][k])} | {_e(r['ap'][k])} |")
        lines.append(f"| {shape} | **order** | **{r['order']:.2f}** | **{r['order_modulus']:.2f}** | "
                     f"**{r['order_ap']:.2f}** |")
    t40 = {shape: r for shape, r in cv["results"].items() if 40 in r["cells_per_wavelength"]}
    if t40:
        lines += ["", "At 40 cells per shortest wavelength: " + "; ".join(
            f"{shape} |P| {100 * r['modulus'][r['cells_per_wavelength'].index(40)]:.2g} %, a_p "
            f"{100 * r['ap'][r['cells_per_wavelength'].index(40)]:.2g} %" for shape, r in t40.items()) + ".  "
            "A T or π ladder at kh = 2π/40 has an image impedance off by (kh)²/8 = 0.31 % and a phase velocity "
            "off by (kh)²/24 = 0.10 %, so 0.1 % in |P| needs about 70–100 cells per shortest wavelength with them; "
            "exact cells (the uniform-line two-port of each cell) reach it at 40.  Their a_p error there is not the "
            "cells': the aorta's phase ripples by ~4 % at twice the wavenumber, and its second-order difference "
            "on nodes λ/40 apart is itself ~0.2 % off, with any cells."]
    lines += [
        "",
        "## Junction reflection: eq. 6 (n daughters) against the network",
        "",
        "Parent 0.2 m, uniform daughters 0.15 m with matched ends, flow source, 5 Hz.  Theory: "
        "Γ = (Y1 − ΣYk)/(Y1 + ΣYk), Y = A0/(ρc).  Network: P−/P+ at the parent's distal end "
        "(`Solution.reflection_coefficient`), with T cells at "
        f"{_g(s.cells_per_wavelength)} cells per wavelength and with exact cells.",
        "",
        "![junctions](junctions.png)",
        "",
        "| junction | daughters | Γ theory | Γ network (T) | error (T) | Γ network (exact) | error (exact) |",
        "|---|---|---|---|---|---|---|",
    ]
    for j in report.junctions:
        lines.append(f"| {j['name']} | {j['daughters']} | {j['theory']:+.6f} | {j['T'].real:+.6f}"
                     f"{j['T'].imag:+.1e}j | {_e(j['error_T'])} | {j['exact'].real:+.6f} | {_e(j['error_exact'])} |")
    lines += ["", "## Run", "", "Time per part (s): " + ", ".join(f"{k} {v:.1f}" for k, v in report.timings.items())
              + ".", ""]
    return "\n".join(lines)


def write_report(report: Report, directory) -> list:
    """Write ``README.md`` and the figures into ``directory`` (atomically, all or nothing).  Returns the paths."""
    from pathlib import Path

    from .io.files import staged_directory
    from .plotting import validation as plots

    directory = Path(directory)
    with staged_directory(directory) as staging:
        plots.fig5_panels(report.fig5, staging)
        plots.fig6_panels(report.fig6, staging)
        plots.fig7_chart(report.fig7, staging / "fig7.png")
        plots.convergence_chart(report.convergence, staging / "convergence.png")
        plots.junction_chart(report.junctions, staging / "junctions.png")
        (staging / "README.md").write_text(render_markdown(report), encoding="utf-8")
        names = sorted(p.name for p in staging.iterdir())
    return [directory / name for name in names]
