"""``lineanalog validate [-o DIR]``: compare the network with the continuous theory; write README.md and figures."""

from __future__ import annotations

from lineanalog.commands import add_format_argument, add_quiet_argument, figure_formats


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "validate", help="compare the lumped network with the continuous theory and write a report",
        description="Regenerate the paper's Figs. 5-7 and Table I with the network overlaid on the reference "
                    "solver, and measure convergence and junction reflection.  Writes README.md and PNG figures "
                    "to DIR (files appear only when all are complete).")
    parser.add_argument("-o", "--output", default="docs/validation", help="output folder (default: docs/validation)")
    parser.add_argument("--quick", action="store_true",
                        help="a reduced setting (fewer frequencies and refinements), for a fast check")
    add_format_argument(parser)
    add_quiet_argument(parser)
    parser.set_defaults(handler=run)


def run(args) -> int:
    from lineanalog.analysis.validation import PARTS, Settings, build_report
    from lineanalog.commands import Stages, check_output
    from lineanalog.plotting import saving
    from lineanalog.reports.validation import write_report

    formats = figure_formats(args)
    check_output(args.output, ("README.md",))
    settings = Settings.quick() if args.quick else Settings()
    with Stages(list(PARTS) + ["figures"], quiet=args.quiet, desc="lineanalog validate") as stages:
        report = build_report(settings, progress=stages.next)
        stages.next("figures")
        with saving(formats):
            written = write_report(report, args.output)
    convergence = report.convergence["results"]
    print("lineanalog validate: the network against the continuous theory")
    print("  observed orders (dog aorta, complex P): "
          + ", ".join(f"{shape} {r['order']:.2f}" for shape, r in convergence.items()))
    worst = max(j["error_exact"] for j in report.junctions)
    print(f"  junction reflection, exact cells: largest |Γ_network − Γ_theory| = {worst:.1e}")
    print(f"  {sum(report.timings.values()):.1f} s; wrote {len(written)} files to {args.output}/: "
          + ", ".join(p.name for p in written))
    return 0
