"""``lineanalog pulse NETLIST [--inflow FILE] -o DIR``: the periodic pressure pulse at every site for a heart outflow.

The inflow over one beat is, in this order: ``--inflow FILE``; the one the netlist names (``[source] inflow``, a CSV
beside it or an inline table; every bundled tree with an inflow of its own names it); the bundled generic aortic
inflow (``lineanalog/data/aortic_inflow.csv``).  The command prints which, with its period, stroke volume, mean flow
(cardiac output) and heart rate.

``--stroke-volume ML``, ``--heart-rate BPM`` and ``--cardiac-output L_PER_MIN`` rescale it first (any two; one
alone keeps the heart rate, or with ``--heart-rate`` alone the stroke volume; three must agree to 0.5 %), by
:func:`lineanalog.time.inflow.rescale_inflow`: the stroke volume by multiplying the flow; a new heart rate by the
Pulse Wave Database's rule (``--rescale-method pwdb``, the default: Charlton et al. 2019) — the ejection time
follows Weissler et al. 1961's LVET = 0.266 + 0.0011 (SV − 82) − 0.0009 (HR − 73) s as a ratio, the time of peak
flow is kept, the end of systole stays at 309/282 of the ejection time, and diastole takes up the rest of the
change of the period — or by stretching every time alike (``--rescale-method stretch``; the only choice for an
inflow whose flow does not fall to zero at valve closure, such as a carotid's).

Writes ``pressure_summary.csv`` (systolic, diastolic, pulse and mean pressure per site), ``waveforms.csv`` (P and Q
over one beat at the root and every terminal), ``path_waveforms.csv`` (P along the path to ``--path``),
``indices.csv`` (the haemodynamic indices of :mod:`lineanalog.analysis.indices` at the root and the netlist's
``[sites]``: pressures, amplification, feet, pulse wave velocities, TPR, compliance, Z_c, first minimum of |Z_in|;
printed as a table, with warnings when the result is far from human physiology) and the
figures ``pulse_along_path.png``, ``terminal_waveforms.png`` and ``wave_diagram.png``.  Nothing is written unless
all succeed.
"""

from __future__ import annotations

import numpy as np

from lineanalog.commands import add_format_argument, add_netlist_argument, check_output, figure_formats, load_network

DEFAULT_HARMONICS = 25
SHORT_TABLE_ROWS = 16
"""Above this many rows the per-site pressure table goes to the CSV only, when the netlist names its [sites]."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "pulse", help="periodic pressure and flow waveforms at every site for an inflow over one beat",
        description="Drive the network's source node with an inflow over one heart beat and compute the periodic "
                    "steady state by Fourier synthesis (harmonics of the inflow times the solved transfer "
                    "functions; any loss model), or by running the transient to periodicity (--method transient, "
                    "lossless or Poiseuille vessels only).  The inflow is --inflow FILE if given, else the one the "
                    "netlist names ([source] inflow; the bundled trees name their own), else the bundled generic "
                    "aortic inflow (lineanalog/data/aortic_inflow.csv); it replaces the netlist's source amplitude.  "
                    "--stroke-volume, --heart-rate and --cardiac-output rescale it (any two; three must agree to "
                    "0.5 %): the flow is multiplied for the stroke volume; a new heart rate changes the time axis by "
                    "--rescale-method.  Prints the haemodynamic indices at the root and the netlist's [sites] "
                    "(pressures, amplification, pulse wave velocities, TPR, compliance, characteristic impedance), "
                    "with a warning when they are far from human physiology.  Writes pressure_summary.csv, "
                    "waveforms.csv, path_waveforms.csv, indices.csv, pulse_along_path.png, terminal_waveforms.png and "
                    "wave_diagram.png.")
    add_netlist_argument(parser)
    parser.add_argument("-o", "--output", default="out", help="output folder (default: out)")
    parser.add_argument("--inflow", default=None, metavar="FILE",
                        help="inflow over one beat: CSV with a header 't [s],Q [ml/s]' (units in brackets; without "
                             "a header SI); the rows span one period.  Default: the netlist's own ([source] inflow), "
                             "else the bundled generic aortic inflow")
    parser.add_argument("--stroke-volume", type=float, default=None, metavar="ML",
                        help="rescale the inflow to this stroke volume (ml per beat), by multiplying the flow")
    parser.add_argument("--heart-rate", type=float, default=None, metavar="BPM",
                        help="rescale the inflow to this heart rate (beats per minute; the period is 60/BPM s)")
    parser.add_argument("--cardiac-output", type=float, default=None, metavar="L_PER_MIN",
                        help="rescale the inflow to this mean flow (l/min): with --heart-rate the stroke volume is "
                             "CO/HR, with --stroke-volume the heart rate CO/SV, alone the heart rate is kept")
    parser.add_argument("--rescale-method", choices=("pwdb", "stretch"), default="pwdb",
                        help="how a new heart rate changes the beat: pwdb (default), the Pulse Wave Database's rule "
                             "(Charlton et al. 2019): the ejection time follows Weissler et al. 1961, LVET = 0.266 + "
                             "0.0011 (SV - 82) - 0.0009 (HR - 73) s, taken as a ratio to the inflow's own; the time "
                             "of peak flow is kept and diastole takes up the rest (for aortic-root inflows, whose "
                             "flow falls to zero at valve closure); or stretch, every time scaled by the ratio of "
                             "the periods")
    parser.add_argument("--harmonics", type=int, default=DEFAULT_HARMONICS,
                        help=f"harmonics of the inflow kept (default {DEFAULT_HARMONICS})")
    parser.add_argument("--method", choices=("synthesis", "transient"), default="synthesis",
                        help="Fourier synthesis (default) or the transient run to periodicity")
    parser.add_argument("--path", default=None, metavar="TERMINAL",
                        help="terminal whose path from the source is shown along (default the farthest one)")
    parser.add_argument("--points", type=int, default=9, help="positions along the path in the tables (default 9)")
    parser.add_argument("--samples", type=int, default=200, help="output times per beat (default 200)")
    parser.add_argument("--shape", choices=("T", "pi", "gamma", "exact"), default=None,
                        help="override every vessel's cell shape")
    parser.add_argument("--units", choices=("CGS", "SI"), default=None,
                        help="unit system of lengths and flows (default: the netlist's own)")
    parser.add_argument("--pressure-unit", default="mmHg", help="pressure unit of tables and plots (default mmHg)")
    parser.add_argument("--no-plots", action="store_true", help="skip the plots")
    add_format_argument(parser)
    parser.set_defaults(handler=run)


def run(args) -> int:
    from lineanalog.commands.step import _csv, _path_nodes, _terminal_name
    from lineanalog.errors import LineanalogError
    from lineanalog.io.files import atomic_write_text, staged_directory
    from lineanalog.model import units
    from lineanalog.time.periodic import pressure_summary
    from lineanalog.time.transient import Periodic, path_profile, terminal_sites

    network = load_network(args.netlist)
    formats = figure_formats(args)
    from lineanalog.reports.indices import CSV_NAME, indices_report

    check_output(args.output, ("pressure_summary.csv", "waveforms.csv", "path_waveforms.csv", CSV_NAME,
                               "pulse_along_path.png", "terminal_waveforms.png", "wave_diagram.png"))
    system = args.units or network.unit_system
    try:
        units.to_si(f"1 {args.pressure_unit}", "pressure")
    except LineanalogError as error:
        raise type(error)(f"--pressure-unit: {error}") from None
    if args.harmonics < 1:
        raise LineanalogError(f"--harmonics must be at least 1, got {args.harmonics}")
    inflow_label, t_in, q_in, rescaled = _inflow(network, args)
    waveform = Periodic.from_samples(t_in - t_in[0], q_in, harmonics=args.harmonics)
    result = _periodic(network, waveform, args)
    # the indices from the Fourier synthesis (with --method transient, of the periodic state the run converged to)
    synthesis = result if args.method == "synthesis" else _periodic(network, waveform, args, method="synthesis")
    report = indices_report(synthesis, pressure_unit=args.pressure_unit, system=system)
    terminal = args.path or _farthest_terminal(network)
    if terminal not in network.terminations:
        raise LineanalogError(f"--path: '{terminal}' is not a terminal; terminals are: "
                              + ", ".join(network.terminal_nodes))

    names = [network.source.node] + list(network.terminal_nodes)
    sites = terminal_sites(network)
    t = result.t
    site_p = np.column_stack([result.pressure(v, s) for v, s in sites])
    site_q = np.column_stack([result.flow(v, s) for v, s in sites])
    distance, path_p, path_q, z0 = path_profile(result, terminal)
    along = np.linspace(0.0, distance[-1], max(2, args.points))
    along_p = np.column_stack([np.interp(along, distance, row) for row in path_p]).T

    pu = args.pressure_unit
    lu, fu = units.unit_label("length", system), units.unit_label("flow", system)
    kp, kl, kq = (units.from_si(1.0, d, u) for d, u in (("pressure", pu), ("length", lu), ("flow", fu)))
    tag = {u: u.replace("/", "_per_").replace("^", "").replace("*", "_") for u in (pu, lu, fu)}
    summary = pressure_summary(t, site_p)
    path_summary = pressure_summary(t, along_p)
    mean_q = np.trapezoid(site_q, t, axis=0) / (t[-1] - t[0])
    header = ["site", "vessel", f"s_{tag[lu]}", f"systolic_{tag[pu]}", f"diastolic_{tag[pu]}", f"pulse_{tag[pu]}",
              f"mean_{tag[pu]}", f"mean_flow_{tag[fu]}", "time_of_peak_s", "time_of_foot_s"]
    rows = []
    for j, (name, (vessel, s)) in enumerate(zip(names, sites)):
        rows.append([name, vessel, f"{s * kl:.6g}"] + [f"{summary[k][j] * kp:.6g}" for k in
                                                         ("systolic", "diastolic", "pulse", "mean")]
                    + [f"{mean_q[j] * kq:.6g}", f"{summary['time_of_peak'][j]:.5f}",
                       f"{summary['time_of_foot'][j]:.5f}"])
    for j, d in enumerate(along):
        rows.append([f"path@{d * kl:.4g}{lu}", terminal, f"{d * kl:.6g}"]
                    + [f"{path_summary[k][j] * kp:.6g}" for k in ("systolic", "diastolic", "pulse", "mean")]
                    + ["", f"{path_summary['time_of_peak'][j]:.5f}", f"{path_summary['time_of_foot'][j]:.5f}"])

    with staged_directory(args.output) as staging:
        atomic_write_text(staging / "pressure_summary.csv", _csv(header, rows))
        columns = ["t_s"] + [f"P_{n}_{tag[pu]}" for n in names] + [f"Q_{n}_{tag[fu]}" for n in names]
        atomic_write_text(staging / "waveforms.csv", _csv(columns, [
            [f"{ti:.6f}"] + [f"{v * kp:.8g}" for v in pr] + [f"{v * kq:.8g}" for v in qr]
            for ti, pr, qr in zip(t, site_p, site_q)]))
        columns = ["t_s"] + [f"P_at_{d * kl:.4g}{tag[lu]}_{tag[pu]}" for d in along]
        atomic_write_text(staging / "path_waveforms.csv", _csv(columns, [
            [f"{ti:.6f}"] + [f"{v * kp:.8g}" for v in row] for ti, row in zip(t, along_p)]))
        atomic_write_text(staging / CSV_NAME, report.csv)
        written = ["pressure_summary.csv", "waveforms.csv", "path_waveforms.csv", CSV_NAME]
        if not args.no_plots:
            from lineanalog.plotting import branch_groups, outputs, saving, terminal_vessel
            from lineanalog.plotting.timedomain import (
                pulse_along_path_figure,
                terminal_waveforms_figure,
                wave_diagram_figure,
            )

            title = network.title or network.origin
            end = _terminal_name(network, terminal)
            regions = branch_groups(network, network.terminal_nodes)
            labels = [f"{terminal_vessel(network, names[0])} (root)"] + [terminal_vessel(network, n)
                                                                       for n in names[1:]]
            with saving(formats):
                pulse_along_path_figure(t, along, along_p, staging / "pulse_along_path.png", length_unit=lu,
                                        pressure_unit=pu, title=f"Pressure pulse from the root to '{end}' — {title}")
                terminal_waveforms_figure(t, labels, site_p, site_q, staging / "terminal_waveforms.png",
                                          pressure_unit=pu, flow_unit=fu, groups=["root"] + [regions[n] for n in
                                                                                             names[1:]],
                                          title=f"Root and terminals over one beat — {title}")
                wave_diagram_figure(distance, t, path_p, path_q, z0, staging / "wave_diagram.png", length_unit=lu,
                                    pressure_unit=pu, nodes=_path_nodes(network, terminal),
                                    title=f"One beat along the path to '{end}' — {title}")
                written += [p.name for name in ("pulse_along_path.png", "terminal_waveforms.png", "wave_diagram.png")
                            for p in outputs(staging / name)]

    print(f"{network.origin}: {network.title or '(untitled)'}")
    print(f"  inflow {inflow_label}")
    if rescaled is None:
        print(f"    {_describe(t_in, q_in)}")
    else:
        print(f"    as given: {rescaled.before.describe()}")
        print(f"    rescaled: {rescaled.after.describe()}; " + (
            f"pwdb rule: ejection {rescaled.phases_before.ejection_end:.4g} -> "
            f"{rescaled.phases_after.ejection_end:.4g} s (x{rescaled.ratio:.4g}, Weissler 1961), peak flow kept at "
            f"{rescaled.phases_after.peak:.4g} s, diastole takes the rest" if rescaled.method == "pwdb" else
            f"stretch: every time x{rescaled.after.period / rescaled.before.period:.4g}"))
    print(f"  {waveform.harmonics.size - 1} harmonics; "
          + (f"Fourier synthesis over {result.circuit.n_cells} cells" if args.method == "synthesis" else
             f"transient to periodicity ({result.metadata['periods']} beats, dt = {result.dt:.3e} s, last change "
             f"{result.metadata['change']:.1e})"))
    if network.sites and len(rows) > SHORT_TABLE_ROWS:  # the indices' table below names the sites that matter
        print(f"  pressure over one beat at the root, {len(names) - 1} terminals and {len(along)} points along the "
              f"path to '{terminal}': pressure_summary.csv")
    else:
        print(f"  pressure over one beat ({pu}):")
        print(f"    {'site':<26} {'systolic':>9} {'diastolic':>9} {'pulse':>8} {'mean':>8}")
        for row in rows:
            print(f"    {row[0][:26]:<26} {float(row[3]):9.2f} {float(row[4]):9.2f} {float(row[5]):8.2f} "
                  f"{float(row[6]):8.2f}")
    print(report.table)
    for warning in report.warnings:
        print(f"  warning: {warning}")
    print(f"  wrote {len(written)} files to {args.output}/: " + ", ".join(written))
    return 0


def _inflow(network, args):
    """(label, t, Q, rescaled or None): the inflow of ``--inflow``, else the netlist's, else the bundled one, rescaled
    when ``--stroke-volume``, ``--heart-rate`` or ``--cardiac-output`` ask for it."""
    from lineanalog.errors import LineanalogError
    from lineanalog.io.waveforms import bundled_inflow_path, read_inflow
    from lineanalog.time.inflow import rescale_inflow

    for name in ("stroke_volume", "heart_rate", "cardiac_output"):
        value = getattr(args, name)
        if value is not None and not (np.isfinite(value) and value > 0):
            raise LineanalogError(f"--{name.replace('_', '-')} must be a positive number, got {value:g}")
    if args.inflow:
        t, q = read_inflow(args.inflow)
        label = f"{args.inflow} (--inflow)"
    elif network.source.inflow is not None:
        t, q = network.source.inflow_waveform()
        label = f"{network.source.inflow_origin} (named by the netlist)"
    else:
        t, q = read_inflow(bundled_inflow_path())
        label = f"bundled generic aortic inflow {bundled_inflow_path()} (no inflow named in the netlist)"
    if args.stroke_volume is None and args.heart_rate is None and args.cardiac_output is None:
        return label, t, q, None
    try:
        rescaled = rescale_inflow(
            t, q, method=args.rescale_method,
            stroke_volume=None if args.stroke_volume is None else args.stroke_volume * 1e-6,
            heart_rate=None if args.heart_rate is None else args.heart_rate / 60.0,
            cardiac_output=None if args.cardiac_output is None else args.cardiac_output * 1e-3 / 60.0)
    except LineanalogError as error:
        raise LineanalogError(f"rescaling the inflow {label}: {error}") from None
    return label, rescaled.t, rescaled.q, rescaled


def _describe(t, q) -> str:
    from lineanalog.time.inflow import inflow_summary

    return inflow_summary(t, q).describe()


def _periodic(network, waveform, args, method=None):
    """The periodic steady state by the method asked for, with ``pressure``/``flow``/``t`` like a PeriodicSolution."""
    from lineanalog.frequency.outflow import outflow_state
    from lineanalog.time.periodic import flow_driven, periodic_steady_state

    if (method or args.method) == "synthesis":
        return periodic_steady_state(network, waveform, samples=args.samples, shape=args.shape)
    from lineanalog.circuit.cells import build_circuit
    from lineanalog.time.transient import run_to_periodicity

    driven = flow_driven(network)
    circuit = build_circuit(driven, float(waveform.frequencies[-1]), shape=args.shape)
    steps = max(args.samples, 1)
    result = run_to_periodicity(driven, waveform, circuit=circuit, tolerance=1e-6)
    # resample the last period on the output grid (it holds an integer number of steps); the outflow pressures'
    # steady state is added, as the synthesis adds it (the transient starts from rest at the reference pressure)
    return _Resampled(result, np.linspace(0.0, waveform.period, steps + 1), outflow_state(driven, circuit))


class _Resampled:
    """A periodic transient seen on a coarser output grid (linear interpolation in time)."""

    def __init__(self, transient, t, outflow=None):
        self.transient, self.t, self.outflow = transient, t, outflow
        self.network, self.circuit = transient.network, transient.circuit
        self.metadata, self.dt = transient.metadata, transient.dt

    def _at(self, values):
        return np.column_stack([np.interp(self.t, self.transient.t, v) for v in np.atleast_2d(values.T)])

    def _steady(self, get, *where):
        return 0.0 if self.outflow is None else float(np.real(get(*where)[0]))

    def pressure(self, vessel, s):
        return self._at(self.transient.pressure(vessel, s)[:, None])[:, 0] + self._steady(self.outflow_pressure,
                                                                                            vessel, s)

    def flow(self, vessel, s):
        return self._at(self.transient.flow(vessel, s)[:, None])[:, 0] + self._steady(self.outflow_flow, vessel, s)

    def outflow_pressure(self, vessel, s):
        return self.outflow.pressure(vessel, s)

    def outflow_flow(self, vessel, s):
        return self.outflow.flow(vessel, s)

    @property
    def pressure_nodes(self):
        steady = 0.0 if self.outflow is None else np.real(self.outflow.pressure_nodes[0])
        return self._at(self.transient.pressure_nodes) + steady

    @property
    def flow_samples(self):
        steady = 0.0 if self.outflow is None else np.real(self.outflow.flow_samples[0])
        return self._at(self.transient.flow_samples) + steady


def _farthest_terminal(network) -> str:
    """The terminal with the longest path (in length) from the source."""
    lengths = {node: sum(v.length for v, _ in network.path_segments(node)) for node in network.terminal_nodes}
    return max(lengths, key=lengths.get)
