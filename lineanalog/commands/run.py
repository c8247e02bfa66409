"""``lineanalog run NETLIST -o DIR``: solve over the netlist's frequencies; write CSV, NPZ and PNG plots."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from lineanalog.commands import (
    add_format_argument,
    add_memory_argument,
    add_netlist_argument,
    check_output,
    figure_formats,
    load_network,
)


def register(subparsers) -> None:
    parser = subparsers.add_parser("run", help="solve a netlist and write results and plots",
                                   description="Solve a netlist over its frequencies.  Writes input_impedance.csv, "
                                               "along_vessels.csv (tidy, units in the column names; see --csv), "
                                               "results.npz (complex SI arrays with metadata), input_impedance.png and "
                                               "pressure_along_paths.png, and prints the estimated discretisation "
                                               "error.  Files appear only when all are complete.")
    add_netlist_argument(parser)
    parser.add_argument("-o", "--output", default="out", help="output folder (default: out)")
    parser.add_argument("--units", choices=("CGS", "SI"), default=None,
                        help="unit system of the CSV files and plots (default: the netlist's own)")
    parser.add_argument("--solver", choices=("auto", "tree", "loops", "sparse"), default="auto")
    parser.add_argument("--shape", choices=("T", "pi", "gamma", "exact"), default=None,
                        help="override every vessel's cell shape")
    parser.add_argument("--no-plots", action="store_true", help="skip the plots")
    add_format_argument(parser)
    parser.add_argument("--csv", choices=("auto", "input", "all"), default="auto",
                        help="which CSV files: input_impedance.csv only, or also along_vessels.csv (every node at "
                             "every frequency); auto (default) writes along_vessels.csv up to 100,000 rows")
    parser.add_argument("--no-error-estimate", action="store_true",
                        help="skip the discretisation error estimate (a second solve at three times the cells)")
    add_memory_argument(parser)
    parser.set_defaults(handler=run)


def run(args) -> int:
    from lineanalog.frequency.solver import solve
    from lineanalog.io.files import staged_directory
    from lineanalog.io.results import ALONG_ROWS_BY_DEFAULT, along_rows, write_csv_tables, write_npz
    from lineanalog.model import units

    network = load_network(args.netlist)
    formats = figure_formats(args)
    check_output(args.output, ["input_impedance.csv", "along_vessels.csv", "results.npz"]
                 + ([] if args.no_plots else ["input_impedance.png", "pressure_along_paths.png"]))
    system = args.units or network.unit_system
    solution = solve(network, solver=args.solver, shape=args.shape, estimate_error=not args.no_error_estimate,
                     max_memory=args.max_memory)
    with ThreadPoolExecutor(max_workers=1) as worker, staged_directory(args.output) as staging:
        # the residual check in a second thread while the files are written: both are passes over the results
        # that release the GIL (numpy's, the CRC and the writes), and each waited on memory the other did not need
        # (adan56 at 1000 f: 0.47 s of checking, 1.05 s of writing results.npz, benchmarks/README.md); its result,
        # or its error, is in hand before the files are moved into place
        residual = worker.submit(solution.residual)
        rows = along_rows(solution)
        along = args.csv == "all" or (args.csv == "auto" and rows <= ALONG_ROWS_BY_DEFAULT)
        written = write_csv_tables(solution, staging, system, along=along)
        written.append(write_npz(solution, staging / "results.npz"))
        if not args.no_plots:
            from lineanalog.plotting import outputs, saving
            from lineanalog.plotting.run import input_impedance_figure, pressure_along_paths_figure

            with saving(formats):
                input_impedance_figure(solution, staging / "input_impedance.png", system)
                written += outputs(staging / "input_impedance.png")
                if network.vessels:  # (lumped elements only: no paths along vessels to draw)
                    pressure_along_paths_figure(solution, staging / "pressure_along_paths.png", system)
                    written += outputs(staging / "pressure_along_paths.png")
        kcl, law = residual.result()
    z = solution.input_impedance()
    unit = units.unit_label("resistance", system)
    print(f"{network.origin}: {network.title or '(untitled)'}")
    print(f"  solved {solution.f.size} frequencies ({solution.f.min():g}–{solution.f.max():g} Hz), "
          f"{solution.circuit.n_cells} cells, {solution.solver} solver; residuals: current law {kcl:.1e}, "
          f"branch law {law:.1e}")
    if solution.error_estimate is not None:
        estimate, rule = solution.error_estimate, network.discretisation
        tolerance = rule.tolerance if rule.rule == "tolerance" else None
        resonant = estimate.at_resonance(tolerance) if tolerance else np.zeros(estimate.f.shape, dtype=bool)
        zin, p, f_worst = estimate.worst_away_from_resonances(tolerance) if tolerance else estimate.worst()
        asked = f", rule: tolerance {rule.tolerance:g}" if rule.rule == "tolerance" else f", rule: {rule.rule}"
        print(f"  estimated discretisation error (Richardson, 3x cells{asked}): Z_in {zin:.1e}, "
              f"pressure {p:.1e} (worst at {f_worst:g} Hz)"
              + (f"; at the {int(resonant.sum())} resonance frequencies of Z_in (zeros and poles), where a "
                 f"relative error has no bound, {np.nanmax(estimate.input_impedance_natural[resonant]):.1e} "
                 "on the scale of Z0" if resonant.any() else ""))
    if "mean_flow" in solution.metadata:  # (docs/mean-flow.md)
        mean = units.format_quantity(network.source.mean_flow, "flow", units.unit_label("flow", system), 4)
        print(f"  mean flow {mean} split by the 0 Hz flows: node pressures are total-pressure perturbations "
              "P + rho U v, and Z_in is their ratio to the flow")
    print(f"  input impedance at '{network.source.node}' ({unit}):")
    for i in _summary_rows(solution.f):
        zi = z[i]
        modulus = units.format_quantity(abs(zi), "resistance", unit, 5) if np.isfinite(zi) else "inf"
        print(f"    {solution.f[i]:8.4g} Hz   |Z| = {modulus:>22}   phase = {np.degrees(np.angle(zi)):7.2f} deg")
    print(f"  wrote {len(written)} files to {args.output}/: " + ", ".join(p.name for p in written))
    if not along and args.csv == "auto":
        print(f"  (along_vessels.csv left out: {rows:,} rows; --csv all writes it, results.npz has every node)")
    return 0


def _summary_rows(f, count=6):
    order = np.argsort(f)
    picks = np.linspace(0, f.size - 1, min(count, f.size)).round().astype(int)
    return [order[k] for k in dict.fromkeys(picks)]
