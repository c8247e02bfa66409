"""``lineanalog validate [-o DIR]``: compare the network with the continuous theory; write README.md and figures."""

from __future__ import annotations


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "validate", help="compare the lumped network with the continuous theory and write a report",
        description="Regenerate the paper's Figs. 5-7 and Table I with the network overlaid on the reference "
                    "solver, and measure convergence and junction reflection.  Writes README.md and PNG figures "
                    "to DIR (files appear only when all are complete).")
    parser.add_argument("-o", "--output", default="docs/validation", help="output folder (default: docs/validation)")
    parser.add_argument("--quick", action="store_true",
                        help="a reduced setting (fewer frequencies and refinements), for a fast check")
    parser.set_defaults(handler=run)


def run(args) -> int:
    from lineanalog.analysis.validation import Settings, build_report
    from lineanalog.commands import check_output
    from lineanalog.reports.validation import write_report

    check_output(args.output, ("README.md",))
    settings = Settings.quick() if args.quick else Settings()
    report = build_report(settings)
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
