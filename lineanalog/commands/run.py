"""``lineanalog run NETLIST -o DIR``: solve over the netlist's frequencies; write CSV, NPZ and PNG plots."""

from __future__ import annotations

import numpy as np

from lineanalog.commands import add_netlist_argument, load_network


def register(subparsers) -> None:
    parser = subparsers.add_parser("run", help="solve a netlist and write results and plots",
                                   description="Solve a netlist over its frequencies.  Writes input_impedance.csv, "
                                               "along_vessels.csv (tidy, units in the column names), results.npz "
                                               "(complex SI arrays with metadata), input_impedance.png and "
                                               "pressure_along_paths.png.  Files appear only when all are complete.")
    add_netlist_argument(parser)
    parser.add_argument("-o", "--output", default="out", help="output folder (default: out)")
    parser.add_argument("--units", choices=("CGS", "SI"), default=None,
                        help="unit system of the CSV files and plots (default: the netlist's own)")
    parser.add_argument("--solver", choices=("auto", "tree", "sparse"), default="auto")
    parser.add_argument("--shape", choices=("T", "pi", "gamma", "exact"), default=None,
                        help="override every vessel's cell shape")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    parser.set_defaults(handler=run)


def run(args) -> int:
    from lineanalog.frequency.solver import solve
    from lineanalog.io.files import staged_directory
    from lineanalog.io.results import write_csv_tables, write_npz
    from lineanalog.model import units

    network = load_network(args.netlist)
    system = args.units or network.unit_system
    solution = solve(network, solver=args.solver, shape=args.shape)
    kcl, law = solution.residual()
    with staged_directory(args.output) as staging:
        written = write_csv_tables(solution, staging, system)
        written.append(write_npz(solution, staging / "results.npz"))
        if not args.no_plots:
            from lineanalog.plotting.run import input_impedance_figure, pressure_along_paths_figure

            input_impedance_figure(solution, staging / "input_impedance.png", system)
            pressure_along_paths_figure(solution, staging / "pressure_along_paths.png", system)
            written += [staging / "input_impedance.png", staging / "pressure_along_paths.png"]
    z = solution.input_impedance()
    unit = "dyn*s/cm^5" if system == "CGS" else "Pa*s/m^3"
    print(f"{network.origin}: {network.title or '(untitled)'}")
    print(f"  solved {solution.f.size} frequencies ({solution.f.min():g}–{solution.f.max():g} Hz), "
          f"{solution.circuit.n_cells} cells, {solution.solver} solver; residuals: current law {kcl:.1e}, "
          f"branch law {law:.1e}")
    print(f"  input impedance at '{network.source.node}' ({unit}):")
    for i in _summary_rows(solution.f):
        zi = z[i]
        modulus = units.format_quantity(abs(zi), "resistance", unit, 5) if np.isfinite(zi) else "inf"
        print(f"    {solution.f[i]:8.4g} Hz   |Z| = {modulus:>22}   phase = {np.degrees(np.angle(zi)):7.2f} deg")
    print(f"  wrote {len(written)} files to {args.output}/: " + ", ".join(p.name for p in written))
    return 0


def _summary_rows(f, count=6):
    order = np.argsort(f)
    picks = np.linspace(0, f.size - 1, min(count, f.size)).round().astype(int)
    return [order[k] for k in dict.fromkeys(picks)]
