"""Time to write the two figures ``lineanalog run NAME`` writes by default (``input_impedance.png`` and
``pressure_along_paths.png``), against the drawing of a pinned older commit: by default 942e96a, the commit before
issue 24 (constrained layout, mathtext labels, one ``Line2D`` per path, PNG at zlib level 6).

Run from the repository root:  ``python benchmarks/figure_speed.py``  (``--help`` for the options).

The baseline is that commit's own package, not a copy of its code: its tree is written to a temporary folder by
``git archive`` (read only for the repository: no worktree to register or remove) and each of its processes
imports lineanalog from there, as each of the current ones does from this checkout.  Per network, ``--repeats``
pairs of fresh processes, the baseline's and this checkout's alternately (so both meet the same load), each:

- loads and solves the network at its own frequencies with its own package (not timed; the baseline's first solve
  compiles its kernels into its temporary tree, once);
- ``fresh``: times matplotlib's import and both figures written as ``run`` writes them, wall clock and the
  process's CPU time (``getrusage``).  This is what a user waits for; it includes matplotlib's import (~0.3–0.45 s
  CPU, the same for both) and each process's first-figure costs (fonts, caches);
- ``warm``: then draws each figure ``--rounds`` more times in the same process: the median CPU time of each, and
  the ratio baseline / now of their medians over the processes, which the machine's load changes less than the
  absolute times.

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
BASELINE_REV = "942e96a"
"""The commit whose drawing is the baseline: the one before issue 24's (``lineanalog/plotting/run.py`` there)."""


def _cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _load() -> str:
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def child(root, name, out, rounds) -> dict:
    """One fresh process's numbers with the package of the tree ``root``: matplotlib's import and each figure
    (wall and CPU seconds), then the median CPU seconds of each figure over ``rounds`` more draws."""
    sys.path.insert(0, root)
    from lineanalog.commands import load_network
    from lineanalog.frequency.solver import solve

    assert Path(sys.modules["lineanalog"].__file__).is_relative_to(root), "lineanalog imported from elsewhere"
    network = load_network(name)
    solution, system = solve(network, estimate_error=False), network.unit_system
    wall, cpu = time.perf_counter(), _cpu()
    import matplotlib.backends.backend_agg  # noqa: F401  (what the first figure would import)
    import matplotlib.figure  # noqa: F401

    numbers = {"import": (time.perf_counter() - wall, _cpu() - cpu)}
    from lineanalog.plotting.run import input_impedance_figure, pressure_along_paths_figure

    drawings = (("zin", input_impedance_figure), ("paths", pressure_along_paths_figure))
    for key, draw in drawings:
        start, start_cpu = time.perf_counter(), _cpu()
        draw(solution, Path(out) / f"{name}_{key}.png", system)
        numbers[key] = (time.perf_counter() - start, _cpu() - start_cpu)
    numbers["total"] = (time.perf_counter() - wall, _cpu() - cpu)
    for key, draw in drawings:
        times = []
        for _ in range(int(rounds)):
            start = _cpu()
            draw(solution, Path(out) / f"{name}_{key}.png", system)
            times.append(_cpu() - start)
        numbers[f"warm_{key}"] = statistics.median(times) if times else None
    return numbers


def baseline_tree(rev: str, folder: Path) -> Path:
    """The tree of commit ``rev`` written into ``folder`` by ``git archive`` (the whole tree: the package and the
    bundled netlists beside it); a rev git does not know stops the benchmark with git's message."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", rev], capture_output=True)
    if archive.returncode:
        raise SystemExit(f"--baseline-rev {rev}: {archive.stderr.decode().strip()}")
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive.stdout, check=True)
    return folder


def measure(names, repeats, rounds, out, trees) -> None:
    sides = list(trees)
    print(f"fresh processes, median of {repeats}: wall / CPU s (matplotlib's import, Z_in figure, along-paths "
          f"figure, together); warm: median CPU s of {rounds} more draws in each process, then of the processes")
    print(f"{'network':<22} {'drawing':<10} {'import':>12} {'Z_in':>12} {'paths':>12} {'together':>12} "
          f"{'warm Z_in':>10} {'warm paths':>11}")
    for name in names:
        runs = {side: [] for side in sides}
        for _ in range(repeats):
            for side in sides:  # the baseline's and this checkout's processes alternately: the same load for both
                done = subprocess.run([sys.executable, __file__, "--child", str(trees[side]), name,
                                       str(Path(out) / side), str(rounds)],
                                      cwd=trees[side], capture_output=True, text=True, check=True)
                runs[side].append(json.loads(done.stdout.strip().splitlines()[-1]))
        warm = {}
        for side in sides:
            cells = [f"{statistics.median(r[k][0] for r in runs[side]):.3f}/"
                     f"{statistics.median(r[k][1] for r in runs[side]):.3f}"
                     for k in ("import", "zin", "paths", "total")]
            warm[side] = [statistics.median(r[k] for r in runs[side]) if rounds else float("nan")
                          for k in ("warm_zin", "warm_paths")]
            print(f"{name:<22} {side:<10} " + " ".join(f"{c:>12}" for c in cells)
                  + f" {warm[side][0]:10.3f} {warm[side][1]:11.3f}", flush=True)
        if len(sides) == 2 and rounds:
            (old_zin, old_paths), (new_zin, new_paths) = warm[sides[0]], warm[sides[1]]
            print(f"{name:<22} {'ratio':<10} {'':>51} {old_zin / new_zin:10.2f} {old_paths / new_paths:11.2f}",
                  flush=True)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--child"]:
        print(json.dumps(child(*argv[1:5])))
        return 0
    parser = argparse.ArgumentParser(prog="python benchmarks/figure_speed.py", description=__doc__.split("\n")[0])
    parser.add_argument("--networks", nargs="*", default=list(NETWORKS))
    parser.add_argument("--repeats", type=int, default=3, help="fresh processes per network and drawing")
    parser.add_argument("--rounds", type=int, default=3, help="warm draws of each figure in each process")
    parser.add_argument("--baseline-rev", default=BASELINE_REV,
                        help=f"the commit whose drawing is timed beside this checkout's (default {BASELINE_REV}); "
                             "'' for none")
    parser.add_argument("--out", type=Path, help="keep the PNG files here (default: a temporary folder)")
    args = parser.parse_args(argv)
    print(f"load average {_load()} on {os.cpu_count()} CPUs (before)")
    with tempfile.TemporaryDirectory() as scratch, tempfile.TemporaryDirectory() as old:
        trees = {}
        if args.baseline_rev:
            trees[args.baseline_rev] = baseline_tree(args.baseline_rev, Path(old))
        trees["now"] = ROOT
        out = Path(args.out or scratch)
        for side in trees:
            (out / side).mkdir(parents=True, exist_ok=True)
        measure(args.networks, args.repeats, args.rounds, str(out), trees)
    print(f"load average {_load()} (after)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
