"""``lineanalog compare [-o DIR]``: the benchmark cases against digitised reference curves, and the tree pulses."""

from __future__ import annotations

from lineanalog.commands import add_format_argument, add_quiet_argument, figure_formats


def register(subparsers) -> None:
    # (nothing of lineanalog.analysis here: every command's parser is made at start-up, for every command run)
    parser = subparsers.add_parser(
        "compare", help="compare the 2015 benchmark cases with digitised reference waveforms and write a report",
        description="Compute the periodic steady state of the bundled common carotid, upper thoracic aorta and "
                    "aortic bifurcation cases for their inflows and compare pressure and flow at the benchmark's "
                    "sites with the digitised reference curves (RMS and peak errors, overlaid plots); show the "
                    "input impedance and the pressure along the aorta to the femoral artery of adan56 and "
                    "stergiopulos1992-55.  Writes README.md, errors.csv and PNG figures to DIR (files appear only "
                    "when all are complete).")
    parser.add_argument("-o", "--output", default="docs/benchmarks", help="output folder (default: docs/benchmarks)")
    curves = parser.add_mutually_exclusive_group()
    curves.add_argument("--digitised-curves", default=None, metavar="DIR",
                        help="the folder of digitised benchmark curves to compare with (default: the copy that "
                             "ships with lineanalog, lineanalog/data/reference/xiao2014-flores2016-digitized)")
    curves.add_argument("--reference-data", default=None, metavar="DIR",
                        help="deprecated, goes in 0.3: the folder holding xiao2014-flores2016-digitized/; give "
                             "--digitised-curves DIR/xiao2014-flores2016-digitized instead")
    parser.add_argument("--harmonics", type=int, default=None,
                        help="harmonics of each inflow kept (default 40)")
    add_format_argument(parser)
    add_quiet_argument(parser)
    parser.set_defaults(handler=run)


def run(args) -> int:
    import dataclasses
    import sys

    from lineanalog.analysis.comparison import BENCHMARKS, TREES, Settings, build_report, default_reference_data
    from lineanalog.commands import Stages, check_output
    from lineanalog.errors import LineanalogError
    from lineanalog.plotting import saving
    from lineanalog.reports.comparison import write_report

    formats = figure_formats(args)
    if args.reference_data is not None:
        print("lineanalog compare: --reference-data is deprecated and goes in 0.3; give --digitised-curves "
              f"{args.reference_data}/xiao2014-flores2016-digitized instead", file=sys.stderr)
    check_output(args.output, ("README.md", "errors.csv"))
    settings = Settings()
    if args.harmonics is not None:
        if args.harmonics < 1:
            raise LineanalogError(f"--harmonics must be at least 1, got {args.harmonics}")
        settings = dataclasses.replace(settings, harmonics=args.harmonics, tree_harmonics=args.harmonics)
    names = [b.name for b in BENCHMARKS] + [t.name for t in TREES] + ["figures"]
    with Stages(names, quiet=args.quiet, desc="lineanalog compare") as stages:
        report = build_report(settings, args.reference_data or default_reference_data(), progress=stages.next,
                              curves=args.digitised_curves)
        stages.next("figures")
        with saving(formats):
            written = write_report(report, args.output)
    print("lineanalog compare: the 2015 benchmark cases against the digitised reference curves")
    for result in report.benchmarks:
        print(f"  {result.benchmark.name}: clock offset {result.offset * 1e3:+.1f} ms")
        for c in result.comparisons:
            print(f"    {c.site:<14} {c.quantity:<9} RMS {c.rms / c.amplitude:6.2%}  peak {c.peak / c.amplitude:6.2%}"
                  f"  (unshifted {c.rms_raw / c.amplitude:6.2%}, {c.peak_raw / c.amplitude:6.2%})"
                  f"  budget {c.budget_rms:5.1%} / {c.budget_peak:5.1%}")
    for tree in report.trees:
        z = tree.band_means[tuple(settings.high_band[:2])]
        print(f"  {tree.tree.name}: mean Z_in / Z0 over {settings.high_band[0]:g}-{settings.high_band[1]:g} Hz "
              f"{z.real:.3f}{z.imag:+.3f}j; aorta to {tree.femoral}")
    print(f"  {sum(report.timings.values()):.1f} s; wrote {len(written)} files to {args.output}/: "
          + ", ".join(p.name for p in written))
    return 0
