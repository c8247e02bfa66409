"""``lineanalog analogue NETLIST -o DIR``: the hardware-style analogue against the frequency-exact network and the
continuous reference, as a report (Markdown), tables (CSV) and plots (PNG)."""

from __future__ import annotations

import numpy as np

from lineanalog.commands import add_format_argument, add_netlist_argument, check_output, figure_formats, load_network


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "analogue", help="compare a Westerhof-style analogue (fixed cells, values at one frequency) with theory",
        description="Build the network the hardware way (a fixed number of cells per segment, R, L, C, G fixed at "
                    "one design frequency from Womersley theory) and compare it with the frequency-exact network "
                    "(same cells, Womersley at every frequency) and the continuous reference (exact cells, "
                    "Richardson-extrapolated): input impedance over 0-20 Hz and pressure along the aorta, error "
                    "against cells per segment and against the design frequency. Writes report.md, errors.csv, "
                    "input_impedance.csv and four PNG plots; files appear only when all are complete.")
    add_netlist_argument(parser)
    parser.add_argument("-o", "--output", default="analogue", help="output folder (default: analogue)")
    parser.add_argument("--viscosity", default=None,
                        help="blood viscosity, e.g. '3.5 cP' (default: the netlist's; needed if it has none)")
    parser.add_argument("--cells", default="1,2,4,8,16",
                        help="cells per segment to study, comma-separated (default: 1,2,4,8,16); with --segments, "
                             "multipliers of the table's counts")
    parser.add_argument("--segments", default=None, metavar="CSV",
                        help="a segment table (columns vessel, cells): the analogue's cells per segment")
    parser.add_argument("--shape", choices=("gamma", "T", "pi"), default="gamma",
                        help="cell shape (default: gamma, the L section of the hardware analogues)")
    parser.add_argument("--design-frequency", type=float, default=5.0, metavar="HZ",
                        help="design frequency of the cells study (default: 5 Hz)")
    parser.add_argument("--design-sweep", default="0,1,2,5,10,20", metavar="HZ,HZ,...",
                        help="design frequencies to compare (default: 0,1,2,5,10,20)")
    parser.add_argument("--vessel", default=None, help="vessel of the pressure profile (default: the aorta)")
    parser.add_argument("--f-max", type=float, default=20.0, metavar="HZ", help="highest frequency (default 20)")
    parser.add_argument("--units", choices=("CGS", "SI"), default=None,
                        help="unit system of the tables and plots (default: the netlist's own)")
    parser.add_argument("--no-plots", action="store_true", help="skip the plots")
    add_format_argument(parser)
    parser.set_defaults(handler=run)


def _numbers(text: str, what: str, kind=float) -> list:
    from lineanalog.errors import LineanalogError

    try:
        values = [kind(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise LineanalogError(f"--{what}: expected comma-separated numbers, got {text!r}") from None
    if not values:
        raise LineanalogError(f"--{what}: no values given")
    return values


def run(args) -> int:
    from lineanalog.analysis import analogue as analysis_analogue
    from lineanalog.circuit import analogue
    from lineanalog.io import cell_counts
    from lineanalog.io.files import atomic_write_text, staged_directory
    from lineanalog.model import units

    network = load_network(args.netlist)
    formats = figure_formats(args)
    check_output(args.output, ("errors.csv", "input_impedance.csv", "report.md", "input_impedance.png",
                               "pressure_along_vessel.png", "error_vs_cells.png", "error_vs_design_frequency.png"))
    system = args.units or network.unit_system
    viscosity = None if args.viscosity is None else units.to_si(args.viscosity, "viscosity", network.unit_system)
    womersley = analogue.with_womersley(network, viscosity)
    table = cell_counts.read_segment_table(args.segments) if args.segments else None
    if table:
        analogue.with_cells(womersley, table)  # names checked here, with the list of vessels
    cells = _numbers(args.cells, "cells", int)
    sweep = _numbers(args.design_sweep, "design-sweep")
    f = np.linspace(0.0, args.f_max, int(round(args.f_max / 0.25)) + 1)
    study = analysis_analogue.analogue_study(womersley, cells=cells, design_frequency=args.design_frequency,
                                    design_frequencies=sweep, shape=args.shape, vessel=args.vessel, f=f,
                                    segment_table=table)
    with staged_directory(args.output) as staging:
        written = []
        atomic_write_text(staging / "errors.csv", errors_csv(study))
        atomic_write_text(staging / "input_impedance.csv", impedance_csv(study, system))
        written += [staging / "errors.csv", staging / "input_impedance.csv"]
        plots = []
        if not args.no_plots:
            from lineanalog.plotting import analogue as figures
            from lineanalog.plotting import outputs, saving

            plots = ["input_impedance.png", "pressure_along_vessel.png", "error_vs_cells.png",
                     "error_vs_design_frequency.png"]
            with saving(formats):
                figures.input_impedance_figure(study, staging / plots[0], system)
                figures.pressure_figure(study, staging / plots[1], system)
                figures.error_figure(study, staging / plots[2])
                figures.design_sweep_figure(study, staging / plots[3])
                written += [out for p in plots for out in outputs(staging / p)]
        atomic_write_text(staging / "report.md", report(study, system, plots, args))
        written.append(staging / "report.md")
    orders = study.observed_orders()
    print(f"{network.origin}: {network.title or '(untitled)'}")
    print(f"  analogue: {args.shape} cells, values fixed at {study.design_frequency:g} Hz (Womersley, "
          f"viscosity {womersley.viscosity * 1e3:g} mPa*s); pressure along {study.path_label}")
    for row in study.errors():
        if row["kind"] == "analogue":
            print(f"    {row['cells']:>3} cells/segment: Z_in error {row['Zin_max_rel_error']:.2e} over the band, "
                  f"{row['Zin_rel_error_at_fd']:.2e} at f_d; P error {row['P_max_rel_error']:.2e}")
    for name, value in orders.items():
        print(f"  observed order, {name}: {value:.2f}")
    print(f"  wrote {len(written)} files to {args.output}/: " + ", ".join(p.name for p in written))
    return 0


def errors_csv(study) -> str:
    from lineanalog.io.results import csv_text

    rows = study.errors()
    header = list(rows[0])
    return csv_text(header, [["" if row.get(k) is None else (f"{row[k]:.6g}" if isinstance(row[k], float)
                                                              else row[k]) for k in header] for row in rows])


def impedance_csv(study, system: str) -> str:
    from lineanalog.model import units

    unit = units.unit_label("resistance", system)
    to = units.from_si(1.0, "resistance", unit)
    label = unit.replace("/", "_per_").replace("^", "").replace("*", "_")
    from lineanalog.io.results import csv_text

    header = ["f_Hz", "model", "cells_per_segment", "design_frequency_Hz", f"Zin_real_{label}", f"Zin_imag_{label}",
              f"Zin_modulus_{label}", "Zin_phase_deg"]
    rows = []

    def add(model, cells, fd, z):
        for fi, zi in zip(study.f, z):
            rows.append([f"{fi:.6g}", model, cells, fd, f"{zi.real * to:.10g}", f"{zi.imag * to:.10g}",
                         f"{abs(zi) * to:.10g}", f"{np.degrees(np.angle(zi)):.6f}"])

    add("reference", "", "", study.reference.input_impedance)
    for n in study.cells:
        add("analogue", n, f"{study.design_frequency:g}", study.z_analogue[n])
        add("frequency-exact", n, "", study.z_exact[n])
    for fd in study.design_frequencies:
        add("analogue", study.sweep_cells, f"{fd:g}", study.z_sweep[fd])
    return csv_text(header, rows)


def report(study, system, plots, args) -> str:
    """The Markdown report of an analogue study."""
    from lineanalog.circuit import analogue
    from lineanalog.model import units

    network = study.network
    ref = study.reference
    rows = study.errors()
    orders = study.observed_orders()
    predicted = 1 if study.shape == "gamma" else 2
    coarsest = analogue.analogue_circuit(network, study.design_frequency, cells=study.cells[0] if
                                         study.segment_table is None else
                                         {v.name: study.segment_table.get(v.name, 1) * study.cells[0]
                                          for v in network.vessels}, shape=study.shape)
    f_cut = float(np.min(coarsest.cutoff_frequency()))
    command = "lineanalog analogue " + " ".join(_argv(args))
    lines = [f"# Hardware-style analogue of '{network.title or network.origin}'", "",
             f"Generated by `{command}` (lineanalog; do not edit by hand).", "",
             "## What was compared", "",
             f"- **Analogue**: {study.shape} cells, a fixed number per segment, element values fixed at the design "
             f"frequency f_d = {study.design_frequency:g} Hz: R' = Re z'(ω_d), L' = Im z'(ω_d)/ω_d from Womersley's "
             "impedance, C' the static compliance, G' = ω_d C' tan φ (Westerhof et al. 1969) for a viscoelastic "
             "wall. Matched ends are terminated in the analogue line's own characteristic impedance.",
             "- **Frequency-exact network**: the same cells, Womersley's z'(ω) evaluated at every frequency.",
             f"- **Continuous reference**: {ref.cells} and {2 * ref.cells} exact (hyperbolic) cells per vessel, "
             f"Womersley at every frequency, Richardson-extrapolated (largest Richardson correction "
             f"{ref.error_estimate:.1e}; exact for uniform vessels).",
             f"- Blood viscosity {network.viscosity * 1e3:g} mPa·s, density {network.density:g} kg/m³; "
             f"{study.f.size} frequencies from {study.f.min():g} to {study.f.max():g} Hz; pressure along "
             f"{study.path_label} at {study.positions.size} points, unit source.", ""]
    if study.segment_table:
        lines += ["- Segment table: " + ", ".join(f"{k} {v}" for k, v in study.segment_table.items())
                  + " cells (levels below multiply it).", ""]
    lines += ["Errors are relative: |Z_in − Z_ref|/|Z_ref| (largest over the band, and at f_d), and "
              "max_s |P − P_ref| / max_s |P_ref| (largest over the band).", "",
              "## Error against cells per segment", "",
              "| model | cells/segment | Z_in, max over band | Z_in at f_d | P along the path, max over band |",
              "|---|---:|---:|---:|---:|"]
    for row in rows:
        if row["kind"] in ("analogue", "frequency-exact"):
            lines.append(f"| {row['kind']} | {row['cells']} | {row['Zin_max_rel_error']:.3e} | "
                         f"{row['Zin_rel_error_at_fd']:.3e} | {row['P_max_rel_error']:.3e} |")
    lines += ["", f"Observed orders (least-squares slope over all cell counts; the {study.shape} cell predicts "
              f"{predicted}):", ""]
    lines += [f"- {name}: **{value:.2f}**" for name, value in orders.items()]
    at_fd = orders.get("analogue Zin at f_d", float("nan"))
    lines += ["", "At f_d the analogue's elements equal Womersley's (there it coincides with the frequency-exact "
              "network), so its error at f_d is the discretisation error alone, which falls at the cell's order "
              f"once the cells resolve the waves (observed here: {at_fd:.2f}, predicted {predicted}); away from "
              "f_d the error levels off at the cost of the fixed values, which more cells cannot remove.", "",
              f"The coarsest analogue ({study.cells[0]} cell(s) per segment) has its lowest cell cut-off "
              f"1/(π√(L_k C_k)) at {f_cut:.3g} Hz" + (f" — below {study.f.max():g} Hz, so its upper band is "
                                                       "beyond what the ladder represents." if
                                                       f_cut < study.f.max() else "."), "",
              f"## Error against the design frequency ({study.sweep_cells} cells per segment)", "",
              "| f_d (Hz) | Z_in, max over band | Z_in at f_d | P along the path, max over band |",
              "|---:|---:|---:|---:|"]
    for row in rows:
        if row["kind"] == "analogue (design sweep)":
            lines.append(f"| {row['design_frequency_Hz']:g} | {row['Zin_max_rel_error']:.3e} | "
                         f"{row['Zin_rel_error_at_fd']:.3e} | {row['P_max_rel_error']:.3e} |")
    best = min((r for r in rows if r["kind"] == "analogue (design sweep)"), key=lambda r: r["Zin_max_rel_error"])
    lines += ["", f"The design frequency with the smallest worst-case Z_in error over the band is "
              f"{best['design_frequency_Hz']:g} Hz ({best['Zin_max_rel_error']:.2e}).", ""]
    z = ref.input_impedance
    unit = units.unit_label("resistance", system)
    to = units.from_si(1.0, "resistance", unit)
    lines += ["## Reference input impedance", "", f"| f (Hz) | modulus of Z_ref ({unit}) | phase (deg) |",
              "|---:|---:|---:|"]
    for i in np.unique(np.linspace(0, study.f.size - 1, 9).round().astype(int)):
        lines.append(f"| {study.f[i]:g} | {abs(z[i]) * to:.5g} | {np.degrees(np.angle(z[i])):.2f} |")
    if plots:
        lines += ["", "## Plots", ""]
        captions = ["Input impedance: reference, analogue at each cell count, frequency-exact network",
                    f"Pressure amplitude along {study.path_label}", "Errors against cells per segment",
                    "Errors over frequency for each design frequency, and the worst case against f_d"]
        lines += [f"![{c}]({p})" + "\n" for c, p in zip(captions, plots)]
    if study.notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in study.notes]
    return "\n".join(lines) + "\n"


def _argv(args) -> list:
    out = [str(args.netlist)]
    for key in ("viscosity", "cells", "segments", "shape", "design_frequency", "design_sweep", "vessel"):
        value = getattr(args, key)
        if value is not None:
            out += [f"--{key.replace('_', '-')}", f"'{value}'" if " " in str(value) else str(value)]
    return out
