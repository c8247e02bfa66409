r"""Front tracking: when a step front reaches a site, how large it is there, and what the ray theory says.

Reading a front from a simulated signal
---------------------------------------
A lumped ladder is dispersive: its phase per cell is θ = 2 asin(ω τ/2) ≈ ωτ (1 + (ωτ)²/24) with τ = sqrt(L_k C_k),
and it cuts off at ω_c = 2/τ (f_c = c/(π Δx)).  A step that has crossed m cells is therefore not a step but, to
leading order, an Airy-integral front: P(t) ≈ A ∫_{−ζ}^{∞} Ai(σ) dσ with ζ = (t − t_0)/W, t_0 = mτ the
dispersion-free arrival time and W = (m/8)^{1/3} τ (from the cubic term of the phase); it overshoots by 27 % and
rings behind, the ringing slowly approaching the cut-off frequency.  :func:`find_front` reads it as follows.

Amplitude
    The level behind the front is a Hann-weighted (sin²) least-squares straight line fitted over a window
    [t_a, t_a + Δ], evaluated at the arrival time t_a; the level before is the same fit over [t_a − Δ, t_a] (or a
    given value, e.g. 0 for a start from rest).  The amplitude is their difference.  The Hann weights vanish at
    both window ends, so the front's own rise and the ringing enter only weakly (the residual falls like (W/Δ)³),
    and the straight line removes the slow change behind a front in a taper (the stream of reflections, eq. 9),
    so the value is the jump *at* the front.  By default Δ is ten 10–90 % rise times of the front (a fixed
    multiple of W: the Airy shape is self-similar, so the reading error is then a fixed ≈ 0.7 % in a uniform
    ladder).  For a refinement study pass a fixed ``window`` (seconds): then the error falls at second order as
    the cells are refined (tests/test_fronts.py measures the rate).
Arrival time
    The first crossing of ``before + fraction × amplitude``, interpolated linearly between samples; the default
    fraction is 1/3 because the Airy-integral front has exactly a third of its height at the dispersion-free
    arrival time (∫_0^∞ Ai = 1/3), so the crossing is unbiased at leading order: its error falls like m^{−4/3}
    instead of the m^{−2/3} of a 50 % crossing, whose delay behind t_0 is a constant number of W.
Amplitude and arrival time depend on each other (the threshold needs the amplitude, the window starts at the
arrival), so they are iterated to a fixed point from the first crossing of a third of the largest excursion.

Ray theory
----------
:func:`front_theory` gives the first front at a site from the paper: at the source the front is the source value
times the divider of the source and the parallel characteristic impedances of the vessels there; along a vessel it
scales as sqrt((c/A0)(s) / (c/A0)(s_0)) (eq. 10) and travels at c(s) (arrival ∫ ds/c); at each node it passes it is
multiplied by 1 + Γ with Γ = (Y_in − ΣY_out)/(Y_in + ΣY_out) (eqs. 4–6 generalised, Y = A0/(ρc)); at a site on a
node the node's own reflection is included.  :func:`quiet_time` bounds how long after the first front any reflected
front can reach the site (a lattice-diagram argument), which caps the reading window.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np

from lineanalog.errors import LineanalogError
from lineanalog.model.boundary import Closed, Matched, Open, Resistance, Windkessel
from lineanalog.model.network import Network

__all__ = ["Front", "FrontNotFound", "find_front", "front_theory", "quiet_time", "source_front", "first_fronts",
           "FrontRecord", "RayTheory", "DEFAULT_FRACTION", "DEFAULT_RISE_TIMES", "arrival_theory", "observed_rate",
           "ringing_period", "node_reflection"]

DEFAULT_FRACTION = 1.0 / 3.0
DEFAULT_RISE_TIMES = 10.0


class FrontNotFound(LineanalogError):
    """No front in the searched interval of a signal."""


@dataclass(frozen=True)
class Front:
    """A front read from a signal.

    Attributes
    ----------
    arrival : float
        Interpolated crossing time of ``threshold``, s.
    amplitude : float
        after − before (the jump at the front), in the signal's unit.
    before, after : float
        Levels just before and just behind the front, at the arrival time.
    threshold : float
        before + fraction × amplitude.
    rise_time : float
        10–90 % rise time of the front, s.
    window : float
        Length of the reading windows, s.
    """

    arrival: float
    amplitude: float
    before: float
    after: float
    threshold: float
    rise_time: float
    window: float


def _first_crossing(t, y, level, direction):
    """First time y crosses ``level`` in ``direction`` (+1 upwards), interpolated; None if never."""
    above = direction * (y - level) >= 0
    if above[0]:
        return float(t[0])
    k = int(np.argmax(above))
    if not above[k]:
        return None
    return float(t[k - 1] + (level - y[k - 1]) / (y[k] - y[k - 1]) * (t[k] - t[k - 1]))


def _hann_line(t, y, t0, t1, at):
    """Hann-weighted (sin² over [t0, t1]) least-squares line through the samples in [t0, t1], evaluated at ``at``."""
    lo, hi = min(t0, t1), max(t0, t1)
    inside = (t >= lo) & (t <= hi)
    if hi <= lo or np.count_nonzero(inside) < 3:
        return None
    tt, yy = t[inside], y[inside]
    w = np.sin(np.pi * (tt - lo) / (hi - lo)) ** 2
    if np.count_nonzero(w > 0) < 2:
        return None
    sw = np.sqrt(w)
    design = np.column_stack([np.ones_like(tt), tt - at]) * sw[:, None]
    coefficients = np.linalg.lstsq(design, yy * sw, rcond=None)[0]
    return float(coefficients[0])


def find_front(t, y, *, start: float | None = None, stop: float | None = None, window: float | None = None,
               rise_times: float = DEFAULT_RISE_TIMES, fraction: float = DEFAULT_FRACTION,
               before: float | None = None, min_window: float | None = None, max_window: float | None = None,
               iterations: int = 30) -> Front:
    """Read the first front of ``y(t)`` after ``start`` (see the module notes for the rule).

    Parameters
    ----------
    t, y : array_like
        Sample times (increasing) and the signal (a pressure, or a forward/backward wave).
    start, stop : float, optional
        The interval searched (default: all of it).  Windows are clipped to it.
    window : float, optional
        Length Δ of the reading windows (s); default ``rise_times`` × the front's 10–90 % rise time.
    fraction : float
        Threshold as a fraction of the amplitude (default 1/3).
    before : float, optional
        The level before the front, when known (0 for a start from rest); default: read from the window before.
    min_window, max_window : float, optional
        Bounds on Δ: e.g. a few ringing periods of the cells (a front next to the source rises in one step, so
        its rise time says nothing about the ringing), and :func:`quiet_time` (so no later front enters).

    Raises
    ------
    FrontNotFound
        When the signal does not move in the interval or never crosses the threshold.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    start = t[0] if start is None else float(start)
    stop = t[-1] if stop is None else float(stop)
    inside = (t >= start) & (t <= stop)
    ts, ys = t[inside], y[inside]
    if ts.size < 4:
        raise FrontNotFound(f"fewer than four samples between {start:g} s and {stop:g} s")
    base = ys[0] if before is None else float(before)
    excursion = ys - base
    extreme = excursion[np.argmax(np.abs(excursion))]
    if extreme == 0 or not np.isfinite(extreme):
        raise FrontNotFound(f"the signal does not move between {start:g} s and {stop:g} s")
    level_before, amplitude = base, float(extreme)
    arrival = None
    for _ in range(iterations):
        direction = 1.0 if amplitude > 0 else -1.0
        threshold = level_before + fraction * amplitude
        new_arrival = _first_crossing(ts, ys, threshold, direction)
        t10 = _first_crossing(ts, ys, level_before + 0.1 * amplitude, direction)
        t90 = _first_crossing(ts, ys, level_before + 0.9 * amplitude, direction)
        if new_arrival is None or t10 is None or t90 is None:
            raise FrontNotFound(f"the signal never crosses {threshold:g} between {start:g} s and {stop:g} s")
        rise = float(max(t90 - t10, ts[1] - ts[0]))
        length = rise_times * rise if window is None else float(window)
        if min_window is not None:
            length = max(length, float(min_window))
        if max_window is not None:
            length = min(length, float(max_window))
        after = _hann_line(ts, ys, new_arrival, new_arrival + length, new_arrival)
        if after is None:
            raise FrontNotFound(f"no samples to read the level behind the front at {new_arrival:g} s (window "
                                f"{length:g} s, interval ends at {stop:g} s)")
        if before is None:
            fitted = _hann_line(ts, ys, new_arrival - length, new_arrival, new_arrival)
            level_before = base if fitted is None else fitted
        new_amplitude = after - level_before
        if new_amplitude * extreme <= 0:
            raise FrontNotFound(f"the level read behind the front at {new_arrival:g} s is not beyond the level "
                                f"before it: the window ({length:g} s) is too short for the front's rise "
                                f"({rise:g} s); refine the cells or lengthen the window")
        converged = (arrival is not None and abs(new_arrival - arrival) <= 1e-12 * max(abs(arrival), rise)
                     and abs(new_amplitude - amplitude) <= 1e-12 * abs(amplitude))
        arrival, amplitude = new_arrival, new_amplitude
        if converged:
            break
    return Front(arrival=arrival, amplitude=amplitude, before=level_before, after=level_before + amplitude,
                 threshold=level_before + fraction * amplitude, rise_time=rise, window=length)


# --- ray theory -------------------------------------------------------------------------------------------------
def _end_admittance(vessel, end) -> float:
    return float(vessel.characteristic_admittance(0.0 if end == "proximal" else vessel.length))


def _front_admittance(termination, y_vessel) -> float | None:
    """The admittance a front sees at a termination (its high-frequency limit); None for P = 0."""
    if isinstance(termination, Open):
        return None
    if isinstance(termination, Matched):
        return y_vessel
    if isinstance(termination, Closed):
        return 0.0
    if isinstance(termination, Resistance):
        return 1.0 / termination.resistance
    if isinstance(termination, Windkessel):  # the capacitor shorts R2 at the front; R1 = 0 is a short
        if termination.r1 == 0 and termination.compliance > 0:
            return None
        return 1.0 / (termination.r1 + (termination.r2 if termination.compliance == 0 else 0.0))
    raise LineanalogError(f"no front admittance for a '{termination.kind}' termination")


def node_reflection(network: Network, node: str, vessel, end: str) -> float:
    """Γ for a front arriving at ``node`` through ``vessel``'s ``end`` (eq. 6 generalised; −1 for P = 0)."""
    y_in = _end_admittance(vessel, end)
    if node in network.terminations:
        y_out = _front_admittance(network.terminations[node], y_in)
        if y_out is None:
            return -1.0
    elif node == network.source.node:
        y_out = _source_admittance(network)
        if y_out is None:
            return -1.0
        y_out += sum(_end_admittance(v, e) for v, e in network.vessels_at(node) if v.name != vessel.name)
    else:
        y_out = sum(_end_admittance(v, e) for v, e in network.vessels_at(node) if v.name != vessel.name)
    return (y_in - y_out) / (y_in + y_out)


def _source_admittance(network: Network):
    """Admittance of the source to ground as a front sees it: 0 (flow source), None (imposed pressure), 1/Z_s."""
    source = network.source
    if source.kind == "flow":
        return 0.0
    if source.impedance is None:
        return None
    if isinstance(source.impedance, str):
        return sum(_end_admittance(v, e) for v, e in network.vessels_at(source.node))
    return 1.0 / float(source.impedance)


def source_front(network: Network, value: float) -> float:
    """Pressure of the front a source step of ``value`` launches at the source node.

    Flow: value / ΣY of the vessels there; imposed pressure: value; pressure behind Z_s: value × Z/(Z_s + Z)
    with Z = 1/ΣY (the vessels' characteristic impedances in parallel are what the front first sees).
    """
    y = sum(_end_admittance(v, e) for v, e in network.vessels_at(network.source.node))
    source = network.source
    if source.kind == "flow":
        return value / y
    if source.impedance is None:
        return value
    y_s = _source_admittance(network)
    return value * y_s / (y_s + y)


class RayTheory:
    """The ray (lattice-diagram) theory of the first front in one network, with its graph of transit times and
    the fastest routes from the source computed once (the functions below build one per call)."""

    def __init__(self, network: Network):
        self.network = network
        self.graph = nx.Graph()
        for vessel in network.vessels:
            weight = float(vessel.transit_time()[0])
            a, b = vessel.proximal, vessel.distal
            if not self.graph.has_edge(a, b) or self.graph[a][b]["weight"] > weight:
                self.graph.add_edge(a, b, weight=weight, vessel=vessel)
        self.times, self.paths = nx.single_source_dijkstra(self.graph, network.source.node)
        self.reflecting = {n for n in self.graph.nodes if _reflects(network, n)}

    def approach(self, vessel_name: str, s: float):
        """The fastest route of the first front to (vessel, s): (arrival time, node path, entering end)."""
        vessel = self.network.vessel(vessel_name)
        options = []
        if vessel.proximal in self.times:
            options.append((self.times[vessel.proximal] + float(vessel.transit_time(0.0, s)[0]), vessel.proximal,
                            "proximal"))
        if vessel.distal in self.times:
            options.append((self.times[vessel.distal] + float(vessel.transit_time(s, vessel.length)[0]),
                            vessel.distal, "distal"))
        arrival, node, end = min(options)
        return arrival, self.paths[node], end

    def front(self, vessel: str, s: float, value: float = 1.0) -> tuple[float, float]:
        """(arrival time, pressure amplitude): see :func:`front_theory`."""
        network = self.network
        arrival, nodes, entering = self.approach(vessel, s)
        target = network.vessel(vessel)
        amplitude = source_front(network, value)
        # walk the node path: in each vessel scale by eq. 10, at each intermediate node multiply by 1 + Γ
        for a, b in zip(nodes, nodes[1:]):
            v = self.graph[a][b]["vessel"]
            a_end = "proximal" if v.proximal == a else "distal"
            b_end = "distal" if a_end == "proximal" else "proximal"
            amplitude *= np.sqrt(float(v.characteristic_impedance(_end_position(v, b_end)))
                                 / float(v.characteristic_impedance(_end_position(v, a_end))))
            amplitude *= 1.0 + node_reflection(network, b, v, b_end)
        s_entry = _end_position(target, entering)
        if s == s_entry:
            return arrival, float(amplitude)
        amplitude *= np.sqrt(float(target.characteristic_impedance(s))
                             / float(target.characteristic_impedance(s_entry)))
        far_end = "distal" if entering == "proximal" else "proximal"
        if s == _end_position(target, far_end):
            node = target.distal if far_end == "distal" else target.proximal
            amplitude *= 1.0 + node_reflection(network, node, target, far_end)
        return arrival, float(amplitude)

    def quiet_time(self, vessel: str, s: float) -> float:
        """See :func:`quiet_time`."""
        _, route, entering = self.approach(vessel, s)
        target = self.network.vessel(vessel)
        graph, reflecting = self.graph, self.reflecting
        candidates = []
        # ahead: through the far end of the site's vessel, avoiding the route
        far_node = target.distal if entering == "proximal" else target.proximal
        to_far = float(target.transit_time(s, target.length)[0] if entering == "proximal"
                       else target.transit_time(0.0, s)[0])
        ahead = graph.subgraph([n for n in graph.nodes if n not in route or n == far_node])
        if far_node in ahead:
            reach = nx.single_source_dijkstra_path_length(ahead, far_node)
            # a site on the far node itself: what that node reflects is part of the front there (front_theory)
            candidates += [to_far + d for n, d in reach.items()
                           if n in reflecting and not (n == far_node and to_far == 0)]
        # side branches at the nodes passed (the entering node included)
        on_route = set(route)
        for node in route:
            side = nx.Graph(graph.subgraph([n for n in graph.nodes if n not in on_route or n == node]))
            if node == route[-1] and side.has_edge(node, far_node):  # the site's own vessel is "ahead"
                side.remove_edge(node, far_node)
            reach = nx.single_source_dijkstra_path_length(side, node)
            candidates += [d for n, d in reach.items() if n in reflecting and n != node]
        # bounces between reflecting nodes along the route
        passed = [n for n in route if n in reflecting]
        candidates += [self.times[b] - self.times[a] for a, b in zip(passed, passed[1:])]
        return 2.0 * min(candidates) if candidates else np.inf

    def distance(self, vessel: str, s: float) -> float:
        """Length along the fastest route from the source to (vessel, s), m."""
        _, route, entering = self.approach(vessel, s)
        length = sum(self.graph[a][b]["vessel"].length for a, b in zip(route, route[1:]))
        target = self.network.vessel(vessel)
        return float(length + (s if entering == "proximal" else target.length - s))


def arrival_theory(network: Network, vessel: str, s: float) -> float:
    """First-front arrival time at (vessel, s): ∫ ds/c along the fastest route from the source (s)."""
    return RayTheory(network).approach(vessel, s)[0]


def front_theory(network: Network, vessel: str, s: float, value: float = 1.0) -> tuple[float, float]:
    """(arrival time, pressure amplitude) of the first front at (vessel, s) for a source step of ``value``.

    See the module notes: eq. 10 along vessels, 1 + Γ (eqs. 5, 6) at the nodes passed, the node's own Γ when
    the site is on a node.  Lossless theory (viscous losses would attenuate the front).
    """
    return RayTheory(network).front(vessel, s, value)


def _end_position(vessel, end) -> float:
    return 0.0 if end == "proximal" else vessel.length


def _reflects(network: Network, node: str) -> bool:
    """Whether waves reflect at ``node``: |Γ| above rounding (1e-9) for some vessel arriving there, or a
    Windkessel (even with R1 = Z0 it passes the front's edge but reflects what follows it, as C charges)."""
    termination = network.terminations.get(node)
    if isinstance(termination, Windkessel) and termination.r2 > 0 and termination.compliance > 0:
        return True
    return any(abs(node_reflection(network, node, v, e)) > 1e-9 for v, e in network.vessels_at(node))


def quiet_time(network: Network, vessel: str, s: float) -> float:
    """A lower bound on the time after the first front reaches (vessel, s) before any reflected front does.

    Lattice diagram: a reflected front needs a detour to a reflecting node and back.  Candidates: from the site
    on to the nearest reflecting node ahead (and back), from any node the first front passed into a side branch
    to a reflecting node there (and back), and between two reflecting nodes on the route.  Tapers reflect
    continuously (eq. 9); that slow change is what the straight-line fit of :func:`find_front` absorbs.
    Returns inf when no reflected front can come back.
    """
    return RayTheory(network).quiet_time(vessel, s)


@dataclass(frozen=True)
class FrontRecord:
    """A first front at one site, measured and from the ray theory."""

    vessel: str
    s: float
    distance: float
    arrival: float
    amplitude: float
    theory_arrival: float
    theory_amplitude: float
    rise_time: float
    window: float


def first_fronts(transient, sites, value: float, *, window: float | None = None,
                 rise_times: float = DEFAULT_RISE_TIMES, fraction: float = DEFAULT_FRACTION,
                 ringing_periods: float = 10.0, initial_level=None) -> list:
    """Read the first front at each site of a step response and set it beside the ray theory.

    Parameters
    ----------
    transient : Transient
        A step response from rest (:func:`lineanalog.time.transient.simulate` with :class:`Step`).
    sites : list of (vessel, s)
    value : float
        The source step (SI), for :func:`front_theory`.
    window, rise_times, fraction :
        As :func:`find_front`.  Each window is at least ``ringing_periods`` periods π sqrt(L_k C_k) of the cut-off
        ringing of the cell at the site, and at most :func:`quiet_time`, so no reflected front enters it.

    Returns
    -------
    list of FrontRecord (sites where no front is found are left out)
    """
    network = transient.network
    rays = RayTheory(network)
    kept = {site: j for j, site in enumerate(transient.sites)}
    records = []
    for vessel, s in sites:
        # a site the run recorded is read from its record (a run may have kept only its sites)
        p = transient.site_pressure[:, kept[vessel, s]] if (vessel, s) in kept else transient.pressure(vessel, s)
        theory_t, theory_p = rays.front(vessel, s, value)
        cap = rays.quiet_time(vessel, s)
        try:
            front = find_front(transient.t, p, window=window, rise_times=rise_times, fraction=fraction,
                               before=0.0 if initial_level is None else initial_level,
                               min_window=ringing_periods * ringing_period(transient.circuit, vessel, s),
                               max_window=cap if np.isfinite(cap) else None)
        except FrontNotFound:
            continue
        records.append(FrontRecord(vessel=vessel, s=float(s), distance=rays.distance(vessel, s),
                                   arrival=front.arrival, amplitude=front.amplitude, theory_arrival=theory_t,
                                   theory_amplitude=theory_p, rise_time=front.rise_time, window=front.window))
    return records


def ringing_period(circuit, vessel: str, s: float) -> float:
    """Period π sqrt(L_k C_k) of the cut-off ringing of the cell of ``vessel`` that contains ``s`` (s)."""
    layout = circuit.layout(vessel)
    k = int(np.clip(np.searchsorted(layout.boundaries, s, side="right") - 1, 0, layout.boundaries.size - 2))
    cell = layout.cells.start + k
    return float(np.pi * np.sqrt(circuit.cell_inertance[cell] * circuit.cell_compliance[cell]))


def observed_rate(cells, errors) -> float:
    """Observed order of convergence: least-squares slope of −log|error| against log(cells)."""
    return float(-np.polyfit(np.log(cells), np.log(np.abs(errors)), 1)[0])
