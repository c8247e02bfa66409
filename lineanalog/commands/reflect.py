"""``lineanalog reflect NETLIST -o DIR``: reflection coefficients at every junction and terminal, theory against
measurement, as a table (CSV and printed) and a plot."""

from __future__ import annotations

import numpy as np

from lineanalog.commands import add_format_argument, add_netlist_argument, check_output, figure_formats, load_network


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "reflect", help="junction and terminal reflection coefficients: theory (eq. 6) against the solved network",
        description="For every junction, joint (change of vessel) and terminal, over frequency: the reflection "
                    "coefficient from theory (paper eq. 6 generalised, from the local characteristic admittances; "
                    "complex when the vessels are lossy), measured by separating forward and backward waves just "
                    "upstream with matched daughters, and measured in the real network. Writes reflection.csv and "
                    "reflection.png; prints a summary that flags the strongest reflectors and says which sites are "
                    "well matched (|Gamma| at most --threshold at every frequency).")
    add_netlist_argument(parser)
    parser.add_argument("-o", "--output", default="reflection", help="output folder (default: reflection)")
    parser.add_argument("--threshold", type=float, default=0.1,
                        help="|Gamma| at or below which a site is well matched (default 0.1)")
    parser.add_argument("--shape", choices=("T", "pi", "gamma", "exact"), default=None,
                        help="override every vessel's cell shape")
    parser.add_argument("--cells-per-wavelength", type=float, default=None,
                        help="refine every network the study solves (default: the netlist's rule)")
    parser.add_argument("--top", type=int, default=3, help="how many of the strongest reflectors to flag")
    parser.add_argument("--no-plots", action="store_true", help="skip the plot")
    add_format_argument(parser)
    parser.set_defaults(handler=run)


def run(args) -> int:
    from lineanalog.analysis.reflection import reflection_study
    from lineanalog.io.files import atomic_write_text, staged_directory

    network = load_network(args.netlist)
    formats = figure_formats(args)
    check_output(args.output, ("reflection.csv", "reflection.png", "summary.txt"))
    study = reflection_study(network, shape=args.shape, cells_per_wavelength=args.cells_per_wavelength,
                             threshold=args.threshold)
    with staged_directory(args.output) as staging:
        atomic_write_text(staging / "reflection.csv", table_csv(study))
        written = [staging / "reflection.csv"]
        if not args.no_plots:
            from lineanalog.plotting import outputs, saving
            from lineanalog.plotting.reflection import reflection_figure

            with saving(formats):
                reflection_figure(study, staging / "reflection.png")
                written += outputs(staging / "reflection.png")
        atomic_write_text(staging / "summary.txt", summary(study, args.top))
        written.append(staging / "summary.txt")
    print(summary(study, args.top), end="")
    print(f"  wrote {len(written)} files to {args.output}/: " + ", ".join(p.name for p in written))
    return 0


def table_csv(study) -> str:
    from lineanalog.io.results import csv_text  # quoted where needed; texts that would start a formula get a '

    rows = study.rows()
    header = list(rows[0])
    return csv_text(header, [[f"{row[k]:.10g}" if isinstance(row[k], float) else str(row[k]) for k in header]
                             for row in rows])


def summary(study, top: int = 3) -> str:
    """The printed table: per site, |Γ| from theory over the band, the measurements' departure from it, and the
    verdict."""
    from lineanalog.reports.html import value_span

    network = study.network
    f = study.f
    lines = [f"{network.origin}: {network.title or '(untitled)'}",
             f"  reflection coefficients at {len(study.sites)} sites, {f.size} frequencies "
             f"({f.min():g}–{f.max():g} Hz); theory = eq. 6 generalised from the local characteristic admittances",
             f"  {'node':<22}{'role':<10}{'from vessel':<16}{'|G| theory':>18}{'|G| network':>18}"
             f"{'matched-theory':>16}  verdict"]
    for site in study.sites:
        theory = np.abs(study.theory[site.node])
        network_gamma = np.abs(study.network_measured[site.node])
        departure = np.max(np.abs(study.matched[site.node] - study.theory[site.node]))
        verdict = "well matched" if study.well_matched(site.node) else "reflects"
        kind = study.kind(site.node)
        if kind != "none":
            verdict += f", {kind}"
        lines.append(f"  {site.node[:21]:<22}{site.role:<10}{site.incident[:15]:<16}"
                     f"{value_span(theory):>18}{value_span(network_gamma):>18}{departure:>16.1e}  {verdict}")
    for title, roles in (("junctions and joints", ("junction", "joint")), ("terminals", ("terminal",))):
        ranking = [s for s in study.ranking() if s.role in roles and study.worst(s.node) > 0][:top]
        if ranking:
            lines.append(f"  {title} that reflect most (largest |Gamma| from theory over the band):")
        for site in ranking:
            k = int(np.argmax(np.abs(study.theory[site.node])))
            lines.append(f"    {site.node}: |Gamma| = {study.worst(site.node):.3f} at {f[k]:g} Hz "
                         f"({site.role} from '{site.incident}' into {', '.join(site.others)})")
    junctions = [s for s in study.sites if s.role != "terminal"]
    matched = [s.node for s in junctions if study.well_matched(s.node)]
    lines.append(f"  junctions and joints well matched (|Gamma| <= {study.threshold:g}, no gross reflection in the "
                 f"paper's sense): {', '.join(matched) if matched else 'none'}"
                 f" ({len(matched)} of {len(junctions)})")
    lines.append(f"  measurement with matched daughters agrees with the theory to {study.agreement():.1e} "
                 "(the discretisation error; it shrinks as the cells are refined)")
    for note in study.notes:
        lines.append(f"  note: {note}")
    return "\n".join(lines) + "\n"
