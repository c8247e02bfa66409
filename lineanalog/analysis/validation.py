"""The network against the continuous theory: the numbers behind ``lineanalog validate``.

:func:`build_report` runs every comparison and returns a :class:`Report` (plain arrays and numbers, no figures);
:mod:`lineanalog.reports.validation` turns it into the Markdown page and its figures.

=====================  ========================================================================================
part                   what is compared
=====================  ========================================================================================
Fig. 5 a–d             the Fig. 5 tube, ωl/c_r = 0.1 … 20: network and reference solver with both Table I limits
Fig. 5, mean flow      the same tube with the paper's mean flow Qm/(A_r c_r) = 0.063 beside zero mean flow
                       (reference solver with mean flow, :func:`mean_flow_along`)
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

from lineanalog._moved import renamed
from lineanalog.analysis.along import AlongVessel
from lineanalog.circuit.analogue import with_cells as _with_cells  # not this module's deprecated name
from lineanalog.physics import theory

__all__ = [
    "Settings", "Report", "build_report",
    "cells_per_shortest_wavelength", "observed_order", "running_mean", "ripple_periods", "LinearImpedanceTube",
    "oscillation_deviation", "JUNCTIONS", "FIG5_MEAN_FLOW", "mean_flow_along",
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
def _with_cells_shape_first(network, shape: str, cells: int):
    """What ``with_cells(network, shape, cells)`` of this module gives now: every vessel cut into ``cells`` cells
    of ``shape`` by :func:`lineanalog.circuit.analogue.with_cells` (``network, cells, shape``), which its
    deprecated name serves until 0.3 (:data:`lineanalog._moved.RENAMED`).  It had replaced the network's default
    discretisation, which a vessel's own overrides win over: such a vessel kept its own cells."""
    return _with_cells(network, int(cells), shape)


def __getattr__(name: str):
    """``with_cells(network, shape, cells)``, deprecated: :func:`_with_cells_shape_first`."""
    return renamed(__name__, name)


def cells_per_shortest_wavelength(vessel, omega: float, per_wavelength: float) -> int:
    """Cells so that the shortest local wavelength 2π c_min / ω in ``vessel`` holds ``per_wavelength`` cells."""
    c_min = float(np.min(vessel.wave_speed(np.linspace(0.0, vessel.length, 2001))))
    return int(np.ceil(per_wavelength * vessel.length * omega / (2.0 * np.pi * c_min)))


def observed_order(cells, errors) -> float:
    """Least-squares slope of −log(error) against log(cells): the observed order of accuracy; NaN where an error
    is not positive (an exact result has no order)."""
    errors = np.asarray(errors, dtype=float)
    if np.any(errors <= 0):
        return float("nan")
    return float(-np.polyfit(np.log(np.asarray(cells, dtype=float)), np.log(errors), 1)[0])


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
    and Fig. 6 tubes.  A duck-typed vessel for :mod:`lineanalog.physics.theory`.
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
    fig5_mean_flow: dict = field(default_factory=dict)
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
    from lineanalog import examples
    from lineanalog.frequency.solver import solve

    network = examples.load("fig5-tube")
    vessel = network.vessels[0]
    c_r = float(vessel.wave_speed(vessel.length))
    betas = np.asarray(settings.fig5_betas, dtype=float)
    omegas = betas * c_r / vessel.length
    cells = cells_per_shortest_wavelength(vessel, omegas.max(), settings.cells_per_wavelength)
    solution = solve(_with_cells(network, cells, settings.shape), f=omegas / (2 * np.pi))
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


FIG5_MEAN_FLOW = 0.063
"""Qm / (A_r c_r) of the paper's Fig. 5 (its caption: the mean flow "assumed zero elsewhere in the paper")."""


def mean_flow_along(vessel, omegas, s, mean_flow, termination=None) -> AlongVessel:
    """The reference solver with mean flow Qm (m³/s) as an :class:`AlongVessel`: P, the velocity perturbation v,
    and exact phase slopes from :func:`lineanalog.physics.theory.mean_flow_gradients`.  ``s`` must end at l."""
    line = theory.solve_line(vessel, omegas, s=s, termination=termination, mean_flow=mean_flow)
    dp, dv = theory.mean_flow_gradients(line)
    pressure, velocity = np.atleast_2d(line.pressure), np.atleast_2d(line.velocity)
    length = float(vessel.length)
    c_r = float(np.sqrt(vessel.area(length) * vessel.stiffness(length) / vessel.density))
    with np.errstate(divide="ignore", invalid="ignore"):
        p_slope, v_slope = np.imag(np.atleast_2d(dp) / pressure), np.imag(np.atleast_2d(dv) / velocity)
    return AlongVessel(s=line.s, length=length, omega=line.omega, pressure=pressure, velocity=velocity,
                       reference_wave_speed=c_r, pressure_phase_slope=p_slope, velocity_phase_slope=v_slope,
                       source="reference solver with mean flow")


def _fig5_mean_flow(settings: Settings, fig5: dict) -> dict:
    """The Fig. 5 tube with Qm/(A_r c_r) = 0.063 (reference solver, matched at x = 0 so P_r = rho c_r V_r as the
    caption has it) against the zero-mean-flow reference of :func:`_fig5` on the same points."""
    vessel, betas, omegas = fig5["vessel"], fig5["betas"], fig5["omegas"]
    zero = fig5["reference"]
    length = float(vessel.length)
    c_r = float(vessel.wave_speed(length))
    qm = FIG5_MEAN_FLOW * float(vessel.area(length)) * c_r
    flow = mean_flow_along(vessel, omegas, zero.s, qm)
    mach = qm / vessel.area(zero.s) / vessel.wave_speed(zero.s)
    differences = {q: [_max_relative(getattr(flow, q)[i], getattr(zero, q)[i]) for i in range(betas.size)]
                   for q in QUANTITIES}
    # at large ωl/c_r the pressure wave travels at c + U, so a_p/c_r is expected to rise by U/c_r = 0.063 (relative
    # U/c = M, up to 0.10 at x = −l): the measured high-frequency change set beside M
    p_lim, v_lim, a_lim = theory.mean_flow_zero_frequency_limits(vessel, zero.s, qm)
    limit = {"pressure_ratio": p_lim, "velocity_ratio": v_lim, "pressure_phase_velocity": a_lim}
    table = theory.table_one(vessel, zero.s, "zero")
    limit_change = {q: float(np.max(np.abs(limit[q] / getattr(table, q) - 1))) for q in limit}
    network = _fig5_mean_flow_network(fig5, qm)
    return {"network": network, "betas": betas, "omegas": omegas, "mean_flow": qm, "ratio": FIG5_MEAN_FLOW,
            "zero": zero,
            "flow": flow, "differences": differences, "mach": (float(mach.min()), float(mach.max())),
            "zero_frequency_limit": limit, "limit_change": limit_change,
            "zero_flow_limit": {q: getattr(table, q) for q in QUANTITIES},
            "reciprocity": theory.mean_flow_reciprocity_factor(vessel, omegas, qm)}


def _fig5_mean_flow_network(fig5: dict, qm: float) -> dict:
    """The Fig. 5 tube with ``[source] mean_flow`` = Qm solved as a network (T cells, the count of :func:`_fig5`):
    |P/Pr| of the static pressure at its nodes (lineanalog.frequency.mean_flow.static_pressure) and its largest
    relative difference from the reference solver with mean flow at the same points, per ωl/c_r."""
    from lineanalog import examples
    from lineanalog.frequency.mean_flow import static_pressure
    from lineanalog.frequency.solver import solve

    base = examples.load("fig5-tube")
    network = dataclasses.replace(_with_cells(base, fig5["cells"], "T"),
                                  source=dataclasses.replace(base.source, mean_flow=qm), check_on_init=False)
    vessel, omegas = fig5["vessel"], fig5["omegas"]
    solution = solve(network, f=omegas / (2 * np.pi))
    s, pressure = static_pressure(solution, vessel.name)
    ratio = np.abs(pressure / pressure[:, -1:])
    reference = mean_flow_along(vessel, omegas, s, qm)
    errors = [_max_relative(ratio[i], reference.pressure_ratio[i]) for i in range(omegas.size)]
    return {"x_over_length": s / float(vessel.length) - 1.0, "pressure_ratio": ratio, "errors": errors,
            "cells": int(fig5["cells"]), "solver": solution.solver}


def _fig6(settings: Settings) -> dict:
    from lineanalog import examples
    from lineanalog.frequency.solver import solve

    network = examples.load("dog-aorta-fig6")
    vessel = network.vessels[0]
    omega = settings.fig6_omega
    cells = cells_per_shortest_wavelength(vessel, omega, settings.cells_per_wavelength)
    solution = solve(_with_cells(network, cells, settings.shape), f=[omega / (2 * np.pi)])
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
    from lineanalog import examples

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
    from lineanalog import examples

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
    from lineanalog import examples
    from lineanalog.frequency.solver import solve

    network = examples.load("dog-aorta-fig6")
    vessel = network.vessels[0]
    omega = settings.fig6_omega
    termination = network.terminations[vessel.distal]
    results = {}
    for shape in settings.shapes:
        per, complex_error, modulus_error, ap_error = [], [], [], []
        for n in settings.refinements:
            cells = cells_per_shortest_wavelength(vessel, omega, n)
            solution = solve(_with_cells(network, cells, shape), f=[omega / (2 * np.pi)])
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
    from lineanalog.io.netlist import parse_document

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
    from lineanalog.frequency.solver import solve

    rho, f = 1050.0, 5.0
    out = []
    for name, parent, daughters in JUNCTIONS:
        y1 = parent[0] / (rho * parent[1])
        theory_gamma = float(theory.junction_reflection(y1, [a / (rho * c) for a, c in daughters]))
        measured = {}
        for shape in ("T", "exact"):
            solution = solve(junction_network(parent, daughters, shape, settings.cells_per_wavelength, f))
            # the daughters are uniform and matched, so the in-network P−/P+ is the local Γ here
            measured[shape] = complex(solution.in_network_reflection_coefficient("junction")[0])
        out.append({"name": name, "daughters": len(daughters), "theory": theory_gamma, "T": measured["T"],
                    "exact": measured["exact"], "error_T": abs(measured["T"] - theory_gamma),
                    "error_exact": abs(measured["exact"] - theory_gamma)})
    return out


PARTS = ("fig5", "fig5_mean_flow", "fig6", "fig7", "table_one", "convergence", "junctions")
"""The parts of the report, in the order :func:`build_report` computes them."""


def build_report(settings: Settings | None = None, progress=None) -> Report:
    """Run every comparison (about half a minute with the default settings); ``progress(part)``, if given, is
    called as each of :data:`PARTS` starts."""
    settings = settings or Settings()
    report = Report(settings=settings)
    for part, job in (("fig5", lambda: _fig5(settings)),
                      ("fig5_mean_flow", lambda: _fig5_mean_flow(settings, report.fig5)),
                      ("fig6", lambda: _fig6(settings)),
                      ("fig7", lambda: _fig7(settings)), ("table_one", lambda: _table_one(settings, report.fig5)),
                      ("convergence", lambda: _convergence(settings)), ("junctions", lambda: _junctions(settings))):
        if progress is not None:
            progress(part)
        start = time.perf_counter()
        setattr(report, part, job())
        report.timings[part] = time.perf_counter() - start
    return report
