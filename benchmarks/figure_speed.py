"""Time to write the two figures ``lineanalog run NAME`` writes by default (``input_impedance.png`` and
``pressure_along_paths.png``), against the drawing before issue 24 (constrained layout, mathtext labels, one
``Line2D`` per path, PNG at zlib level 6; kept below as ``old_*``).

Run from the repository root:  ``python benchmarks/figure_speed.py``  (``--help`` for the options).  Two measures:

- ``fresh``: in ``--repeats`` fresh processes per network and drawing, the network is loaded and solved at its own
  frequencies (not timed), then matplotlib's import and both figures written as ``run`` writes them are timed:
  wall clock and the process's CPU time (``getrusage``), median over the processes.  This is what a user waits for;
  it includes matplotlib's import (~0.3–0.45 s CPU, the same for both drawings) and each process's first-figure
  costs (fonts, caches).
- ``in-process``: in this process, after one figure of each drawing (warm fonts and caches), the old and new
  drawings alternately ``--rounds`` times each: the median CPU time of each and their ratio, which the machine's
  load changes less than the absolute times.

The load average is printed before and after (the machine is shared: state it with every number).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NETWORKS = ("adan56", "pwdb-baseline", "stergiopulos1992-55")


def _cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _load() -> str:
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def _solution(name):
    from lineanalog.commands import load_network
    from lineanalog.frequency.solver import solve

    network = load_network(name)
    return solve(network, estimate_error=False), network.unit_system


# --- the drawing before issue 24 (lineanalog/plotting/run.py at 942e96a), for the ratios ---------------------------

def old_input_impedance_figure(solution, path=None, system="CGS"):
    import numpy as np

    from lineanalog.model import units
    from lineanalog.plotting import figure_for, label, save, title

    unit = units.unit_label("resistance", system)
    order = np.argsort(solution.f)
    f, z = solution.f[order], solution.input_impedance()[order]
    finite = np.isfinite(z)
    fig = figure_for(None, (7, 6))
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(f[finite], np.abs(z[finite]) * units.from_si(1.0, "resistance", unit), "o-", ms=3)
    top.set_ylabel(label(r"$|Z_\mathrm{in}|$", unit))
    top.set_yscale("log")
    top.grid(True, which="both", alpha=0.3)
    bottom.plot(f[finite], np.degrees(np.unwrap(np.angle(z[finite]))), "o-", ms=3)
    bottom.axhline(0.0, color="k", lw=0.6)
    bottom.set_ylabel(r"phase of $Z_\mathrm{in}$ (deg)")
    bottom.set_xlabel("frequency (Hz)")
    bottom.grid(True, alpha=0.3)
    network = solution.network
    title(top, f"Input impedance at '{network.source.node}'" + (f"\n{network.title}" if network.title else ""))
    save(fig, path)
    return fig


def old_pressure_along_paths_figure(solution, path=None, system="CGS", max_panels=4):
    import numpy as np

    from lineanalog.model import units
    from lineanalog.plotting import (
        branch_groups,
        draw_lines,
        figure_for,
        label,
        outside_legend,
        save,
        terminal_vessel,
        title,
    )
    from lineanalog.plotting.run import path_profile

    f = solution.f
    candidates = np.argsort(f)
    nonzero = [i for i in candidates if f[i] > 0] or list(candidates)
    picks = [nonzero[int(round(k))] for k in np.linspace(0, len(nonzero) - 1, min(max_panels, len(nonzero)))]
    picks = list(dict.fromkeys(picks))
    length_unit, pressure_unit = units.unit_label("length", system), units.unit_label("pressure", system)
    to_length = units.from_si(1.0, "length", length_unit)
    to_pressure = units.from_si(1.0, "pressure", pressure_unit)
    network = solution.network
    terminals = network.terminal_nodes
    many = len(terminals) > 10
    fig = figure_for(None, (9.5 if many else 7, 2.4 * len(picks) + 0.9))
    axes = fig.subplots(len(picks), 1, sharex=True, squeeze=False)[:, 0]
    profiles = [path_profile(solution, terminal) for terminal in terminals]
    xs = [d * to_length for d, _ in profiles]
    ys = [[np.abs(p[i]) * to_pressure for _, p in profiles] for i in picks]
    groups = branch_groups(network, terminals)
    names = [terminal_vessel(network, t) for t in terminals]
    handles, labels, note = draw_lines(axes, xs, ys, names, groups=[groups[t] for t in terminals])
    for ax, i in zip(axes, picks):
        ax.set_ylabel(label("|P|", pressure_unit))
        ax.set_title(f"{f[i]:g} Hz", fontsize=9)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel(label("distance from the source along the path", length_unit))
    if len(handles) > 1:
        outside_legend(fig, handles, labels, title="terminal vessel" + ("\n(colour: region)" if many else ""))
    title(fig, f"Pressure amplitude from '{network.source.node}' to each terminal (unit source)"
          + (f"\n{network.title}" if network.title else "") + (f"\n{note}" if note else ""), 10)
    save(fig, path)
    return fig


def _drawings(which):
    if which == "old":
        return old_input_impedance_figure, old_pressure_along_paths_figure
    from lineanalog.plotting.run import input_impedance_figure, pressure_along_paths_figure

    return input_impedance_figure, pressure_along_paths_figure


def child(name, which, out) -> dict:
    """One fresh process's numbers: matplotlib's import and each figure, wall and CPU seconds."""
    solution, system = _solution(name)
    wall, cpu = time.perf_counter(), _cpu()
    import matplotlib.backends.backend_agg  # noqa: F401  (what the first figure would import)
    import matplotlib.figure  # noqa: F401

    numbers = {"import": (time.perf_counter() - wall, _cpu() - cpu)}
    zin, paths = _drawings(which)
    for key, draw in (("zin", zin), ("paths", paths)):
        start, start_cpu = time.perf_counter(), _cpu()
        draw(solution, Path(out) / f"{name}_{which}_{key}.png", system)
        numbers[key] = (time.perf_counter() - start, _cpu() - start_cpu)
    numbers["total"] = (time.perf_counter() - wall, _cpu() - cpu)
    return numbers


def fresh(names, repeats, out) -> None:
    print(f"fresh processes, median of {repeats}: wall / CPU s (matplotlib's import, Z_in figure, along-paths "
          "figure, together)")
    print(f"{'network':<22} {'drawing':<6} {'import':>12} {'Z_in':>12} {'paths':>12} {'together':>12}")
    for name in names:
        for which in ("old", "new"):
            runs = []
            for _ in range(repeats):
                done = subprocess.run([sys.executable, __file__, "--child", name, which, out], cwd=ROOT,
                                      capture_output=True, text=True, check=True)
                runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
            cells = [f"{statistics.median(r[k][0] for r in runs):.3f}/{statistics.median(r[k][1] for r in runs):.3f}"
                     for k in ("import", "zin", "paths", "total")]
            print(f"{name:<22} {which:<6} " + " ".join(f"{c:>12}" for c in cells), flush=True)


def in_process(names, rounds, out) -> None:
    print(f"in one process, warm, median CPU s of {rounds} alternating rounds: old, new, old/new")
    print(f"{'network':<22} {'Z_in old':>9} {'new':>7} {'ratio':>6} {'paths old':>10} {'new':>7} {'ratio':>6}")
    for name in names:
        solution, system = _solution(name)
        old, new = _drawings("old"), _drawings("new")
        times = {(w, k): [] for w in ("old", "new") for k in (0, 1)}
        for r in range(rounds + 1):
            for which, pair in (("old", old), ("new", new)):
                for k, draw in enumerate(pair):
                    start = _cpu()
                    draw(solution, Path(out) / f"{name}_{which}_{k}.png", system)
                    if r:  # the first round warms fonts and caches
                        times[which, k].append(_cpu() - start)
        m = {key: statistics.median(v) for key, v in times.items()}
        print(f"{name:<22} {m['old', 0]:9.3f} {m['new', 0]:7.3f} {m['old', 0] / m['new', 0]:6.2f} "
              f"{m['old', 1]:10.3f} {m['new', 1]:7.3f} {m['old', 1] / m['new', 1]:6.2f}", flush=True)


def main(argv=None) -> int:
    if ROOT.as_posix() not in sys.path[:1]:
        sys.path.insert(0, ROOT.as_posix())
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--child"]:
        print(json.dumps(child(*argv[1:4])))
        return 0
    parser = argparse.ArgumentParser(prog="python benchmarks/figure_speed.py", description=__doc__.split("\n")[0])
    parser.add_argument("--networks", nargs="*", default=list(NETWORKS))
    parser.add_argument("--repeats", type=int, default=3, help="fresh processes per network and drawing")
    parser.add_argument("--rounds", type=int, default=3, help="in-process rounds per drawing")
    parser.add_argument("--out", type=Path, help="keep the PNG files here (default: a temporary folder)")
    args = parser.parse_args(argv)
    print(f"load average {_load()} on {os.cpu_count()} CPUs (before)")
    with tempfile.TemporaryDirectory() as scratch:
        out = str(args.out or scratch)
        Path(out).mkdir(parents=True, exist_ok=True)
        if args.repeats:
            fresh(args.networks, args.repeats, out)
        if args.rounds:
            in_process(args.networks, args.rounds, out)
    print(f"load average {_load()} (after)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
