"""Start-up of the command line, and the first compiled solve on a fresh install: each number from fresh processes.

Run from the repository root:  ``python benchmarks/startup_speed.py``  (``--help`` for the options).  What is timed,
each as the median of ``--repeats`` fresh processes (wall clock and the process's CPU time, children included):

- ``python``: ``python -c pass``, the interpreter alone;
- ``import``: ``import lineanalog.frequency.solver`` (everything a solve imports before numba);
- ``numba``: ``import lineanalog.frequency.kernels`` on top of that (numba and the kernels' modules);
- ``cached``: the first compiled solve of a small tree (the bifurcation) in a process whose numba cache is warm
  (numba loading the kernels that solve uses from its cache, with their typing), less the same solve run again;
- ``run``: ``lineanalog run NAME --no-plots --no-error-estimate`` end to end, warm cache, on every bundled
  network at its own frequencies and at ``--frequencies`` (1000: a copy of the netlist with its
  ``frequency_range`` count, or its list, replaced), with the error estimate, and with the error estimate and
  the plots (``run NAME`` as a user types it);
- ``start``: numba's fixed start in a process that has imported what a numpy-path run imports anyway
  (``lineanalog.frequency.solver`` and ``scipy.special``): ``import lineanalog.frequency.kernels`` and the first
  compiled solve of the bifurcation, less its second solve — what :data:`lineanalog.compiled.START_SECONDS`
  stands for (numba's import, its CPU target set-up on the first cached kernel, the kernels' loads);
- ``beside``: with ``--beside``, ``lineanalog run NAME --no-plots`` (the error estimate on, as typed) at its own
  frequencies and at ``--frequencies``, each run right after a process of the start alone (``FLOOR``: the
  imports of the command and of the kernels, and numba's cached start-up through a compiled solve of the
  bifurcation, whose work is nil) — the issue's "import and numba's cached start-up … measured separately", in the
  same minutes as each run it is subtracted from, so that what is lineanalog's (parsing, building, the solves, the
  estimate, the checks, the files) shows apart from a machine whose speed drifts;
- ``paths``: with ``--paths``, ``lineanalog run NAME --no-plots`` on every network as the automatic choice makes
  it and with ``LINEANALOG_NO_NUMBA=1`` (the numpy paths throughout), with the error estimate and without: where
  the choice is right, its column is the smaller (the numpy column is the same run when it already takes numpy);
- ``cold``: with ``--cold``, the first compiled solve with numba's cache empty (a fresh ``NUMBA_CACHE_DIR``):
  ``lineanalog run stergiopulos1992-55 --no-plots`` and a uniform ladder of 1000 cells at 100 frequencies
  (every node), once each (minutes under load); and in one process the 55-artery Womersley tree solved every node
  (the tabulated path), then input only (the fused kernel, which compiles its own forward sweep: the form of its
  corrections is another type), then input only again, each solve's CPU time.

The machine is shared: every table states the load (``os.getloadavg``) before and after, and CPU time is the
number to compare between loads.  The timed processes run without ``PYTHONDONTWRITEBYTECODE`` (the warm-up runs
write the checkout's bytecode, as an installed copy has it).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

LADDER_SOLVE = """
import sys, time
sys.path.insert(0, {bench!r})
import numpy as np
from solve_speed import ladder
import lineanalog
network = ladder({cells})
f = np.linspace(0.0, 20.0, {nf})
t = time.perf_counter()
lineanalog.solve(network, f)
first = time.perf_counter() - t
t = time.perf_counter()
lineanalog.solve(network, f)
print(first, time.perf_counter() - t)
"""

WOMERSLEY_SOLVES = """
import time
import numpy as np
import lineanalog
import lineanalog.frequency.kernels
network = lineanalog.examples.load("stergiopulos1992-55")
f = np.linspace(0.0, 20.0, 81)
cpu = []
for outputs in ("all", "input", "input"):
    c = time.process_time()
    lineanalog.solve(network, f, outputs=outputs)
    cpu.append(time.process_time() - c)
print("cpu", *cpu)
"""

CACHED_SOLVE = """
import time
import lineanalog
import lineanalog.frequency.kernels
network = lineanalog.examples.load("bifurcation")
t, c = time.perf_counter(), time.process_time()
lineanalog.solve(network)
first, first_cpu = time.perf_counter() - t, time.process_time() - c
t, c = time.perf_counter(), time.process_time()
lineanalog.solve(network)
print(first, time.perf_counter() - t, first_cpu, time.process_time() - c)
"""


START = """
import time
import lineanalog
import lineanalog.frequency.solver
import scipy.special
network = lineanalog.examples.load("bifurcation")
lineanalog.solve(network, backend="numpy")
t, c = time.perf_counter(), time.process_time()
import lineanalog.frequency.kernels
lineanalog.solve(network, backend="compiled")
first, first_cpu = time.perf_counter() - t, time.process_time() - c
t, c = time.perf_counter(), time.process_time()
lineanalog.solve(network, backend="compiled")
print(first, time.perf_counter() - t, first_cpu, time.process_time() - c)
"""


FLOOR = """
import lineanalog.cli, lineanalog.commands.run, lineanalog.frequency.solver, lineanalog.frequency.kernels
import lineanalog
lineanalog.solve(lineanalog.examples.load("bifurcation"), backend="compiled")
"""


def timed(command, env=None, cwd=ROOT):
    """(wall s, CPU s of the child, stdout) of one fresh process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, command))} failed:\n{done.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, done.stdout + done.stderr


def median_of(repeats, command, env=None):
    runs = [timed(command, env) for _ in range(repeats)]
    return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs), runs[-1][2]


def with_frequencies(name: str, count: int, folder: Path) -> Path:
    """A copy of bundled netlist ``name`` solved at ``count`` frequencies over its own band, in a folder of
    ``folder`` with copies of the files beside the original (a netlist may name them relative to itself)."""
    import shutil

    import lineanalog.examples

    original = lineanalog.examples.path(name)
    folder = folder / name
    folder.mkdir()
    for other in original.parent.iterdir():
        if other.is_file() and other != original:
            shutil.copy(other, folder)
    text = original.read_text()
    if re.search(r"frequency_range\s*=", text):
        text = re.sub(r"(frequency_range\s*=\s*\{[^}]*count\s*=\s*)\d+", rf"\g<1>{count}", text, count=1)
    else:  # a list of frequencies: the same band, 0 to its largest plain number, in its unit
        line = re.search(r"^frequencies\s*=\s*\[([^\]]*)\]", text, flags=re.M)
        numbers = [float(v) for v in re.findall(r"(?<![\w.\"])(\d+(?:\.\d*)?)(?![\w.\"])", line.group(1))]
        text = text[:line.start()] + (f"frequency_range = {{ start = {min(numbers)}, stop = {max(numbers)}, "
                                      f"count = {count} }}") + text[line.end():]
    path = folder / f"{name}-{count}.toml"
    path.write_text(text)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--frequencies", type=int, default=1000)
    parser.add_argument("--networks", nargs="*", default=None, help="bundled networks (default: all)")
    parser.add_argument("--cold", action="store_true", help="also the first compiled solve with an empty cache")
    parser.add_argument("--runs-only", action="store_true", help="only the `run` rows (not python, import, numba, "
                        "cached): to interleave two checkouts network by network")
    parser.add_argument("--paths", action="store_true", help="also each run with LINEANALOG_NO_NUMBA=1 beside the "
                        "automatic choice (numba's fixed start against the numpy paths)")
    parser.add_argument("--beside", action="store_true", help="only the runs with the error estimate (own and "
                        "--frequencies), each beside a process of the start alone (FLOOR), and their differences")
    parser.add_argument("--json", help="also write the numbers here")
    args = parser.parse_args()

    sys.path.insert(0, str(ROOT))  # this checkout's package, as the timed processes get (PYTHONPATH)
    import lineanalog.examples

    python = sys.executable
    # bytecode written and read as after a pip install: with PYTHONDONTWRITEBYTECODE set (as in some shells and
    # containers) every fresh process of a checkout whose __pycache__ is empty compiles lineanalog's modules from
    # source again, ~0.1 s of CPU time that no installed copy pays
    env = {key: value for key, value in os.environ.items() if key != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    results = {"load_before": os.getloadavg()}
    print(f"load {os.getloadavg()[0]:.2f}; repeats {args.repeats}; median wall / CPU s per fresh process")

    names = args.networks or lineanalog.examples.names()
    # warm the cache of every kernel the runs use (a first run of each network; not timed)
    for name in names:
        warm = tempfile.mkdtemp(prefix="lineanalog-warm-")
        timed([python, "-m", "lineanalog", "run", name, "--no-plots", "-o", warm], env)
    if args.beside:
        beside(args, names, python, env, results)
        return
    rows = {
        "python": [python, "-c", "pass"],
        "import": [python, "-c", "import lineanalog.frequency.solver"],
        "numba": [python, "-c", "import lineanalog.frequency.solver, lineanalog.frequency.kernels"],
    }
    for label, command in rows.items() if not args.runs_only else ():
        wall, cpu, _ = median_of(args.repeats, command, env)
        results[label] = (wall, cpu)
        print(f"  {label:8s} {wall:6.3f} s wall  {cpu:6.3f} s CPU")
    if not args.runs_only:
        firsts = [[float(v) for v in timed([python, "-c", CACHED_SOLVE], env)[2].split()]
                  for _ in range(args.repeats)]
        cached = (statistics.median(a - b for a, b, _, _ in firsts),
                  statistics.median(c - d for _, _, c, d in firsts))
        results["cached"] = cached
        print(f"  cached   {cached[0]:6.3f} s wall  {cached[1]:6.3f} s CPU: numba loading from its cache what a first "
              "tree solve uses (the first solve in a process less the second)")
        starts = [[float(v) for v in timed([python, "-c", START], env)[2].split()] for _ in range(args.repeats)]
        start = (statistics.median(a - b for a, b, _, _ in starts), statistics.median(c - d for _, _, c, d in starts))
        results["start"] = start
        print(f"  start    {start[0]:6.3f} s wall  {start[1]:6.3f} s CPU: numba's fixed start (its import and the "
              "cached kernels' first solve less the second, after the imports a numpy run has too)")

    results["run"] = {}
    with tempfile.TemporaryDirectory(prefix="lineanalog-startup-") as folder:
        folder = Path(folder)
        print(f"  lineanalog run NAME --no-plots: own frequencies | {args.frequencies} frequencies | own, with the "
              "error estimate | own, with the estimate and the plots (s wall / CPU)")
        for name in names:
            many = with_frequencies(name, args.frequencies, folder)
            cells = []
            for netlist, extra in ((name, ["--no-plots", "--no-error-estimate"]),
                                   (str(many), ["--no-plots", "--no-error-estimate"]), (name, ["--no-plots"]),
                                   (name, [])):
                command = [python, "-m", "lineanalog", "run", netlist, *extra, "-o",
                           str(folder / f"out-{len(cells)}-{name}")]
                cells.append(median_of(args.repeats, command, env)[:2])
                subprocess.run(["rm", "-rf", str(folder / f"out-{len(cells) - 1}-{name}")])
            results["run"][name] = cells
            print(f"    {name:34s} " + " | ".join(f"{w:5.2f} / {c:5.2f}" for w, c in cells))

    if args.paths:
        results["paths"] = {}
        print("  lineanalog run NAME --no-plots, automatic | LINEANALOG_NO_NUMBA=1, with the estimate | without "
              "(s wall / CPU)")
        numpy_env = dict(env, LINEANALOG_NO_NUMBA="1")
        with tempfile.TemporaryDirectory(prefix="lineanalog-paths-") as folder:
            for name in names:
                cells = []
                for extra in ([], ["--no-error-estimate"]):
                    for environment in (env, numpy_env):
                        command = [python, "-m", "lineanalog", "run", name, "--no-plots", *extra, "-o",
                                   str(Path(folder) / f"out-{len(cells)}-{name}")]
                        cells.append(median_of(args.repeats, command, environment)[:2])
                results["paths"][name] = cells
                print(f"    {name:34s} " + " | ".join(f"{w:5.2f} / {c:5.2f}" for w, c in cells))

    if args.cold:
        results["cold"] = {}
        for label, command in (
                ("run stergiopulos1992-55", [python, "-m", "lineanalog", "run", "stergiopulos1992-55", "--no-plots",
                                             "-o", tempfile.mkdtemp(prefix="lineanalog-cold-")]),
                ("ladder 1e3 cells, 100 f", [python, "-c", LADDER_SOLVE.format(bench=str(ROOT / "benchmarks"),
                                                                              cells=1000, nf=100)])):
            cold_env = dict(env, NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="lineanalog-numba-"))
            load = os.getloadavg()[0]
            wall, cpu, out = timed(command, cold_env)
            notice = [line for line in out.splitlines() if line.startswith("lineanalog: ")]
            results["cold"][label] = (wall, cpu, load, os.getloadavg()[0], notice)
            print(f"  cold {label}: {wall:.1f} s wall, {cpu:.1f} s CPU (load {load:.1f} → {os.getloadavg()[0]:.1f})")
            for line in notice:
                print(f"      {line}")
        cold_env = dict(env, NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="lineanalog-numba-"))
        load = os.getloadavg()[0]
        wall, cpu, out = timed([python, "-c", WOMERSLEY_SOLVES], cold_env)
        # its line "cpu …" (stderr, after stdout in ``out``, may hold numba's warnings)
        every, fused, again = (float(v) for v in next(line for line in out.splitlines()
                                                       if line.startswith("cpu ")).split()[1:])
        results["cold"]["stergiopulos1992-55 every node, then input only"] = (wall, cpu, load, os.getloadavg()[0],
                                                                             [every, fused, again])
        print(f"  cold stergiopulos1992-55, 81 f, one process: every node {every:.1f} s CPU, then input only (the "
              f"fused kernel) {fused:.1f} s, again {again:.3f} s (load {load:.1f} → {os.getloadavg()[0]:.1f})")
    finish(args, results)


def finish(args, results) -> None:
    """The load after, printed and recorded, and the JSON record if asked for."""
    results["load_after"] = os.getloadavg()
    print(f"load {os.getloadavg()[0]:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))


def beside(args, names, python, env, results) -> None:
    """The ``--beside`` rows: per network and frequency count, ``--repeats`` pairs of (the start alone, the run),
    in turns over the networks, and the medians of each and of their differences."""
    pairs = {}
    with tempfile.TemporaryDirectory(prefix="lineanalog-beside-") as folder:
        folder = Path(folder)
        cases = []
        for name in names:
            cases += [(name, name), (f"{name} at {args.frequencies} f", str(with_frequencies(name, args.frequencies,
                                                                                           folder)))]
        for _ in range(args.repeats):
            for label, netlist in cases:
                out = folder / "out"
                floor = timed([python, "-c", FLOOR], env)[:2]
                run = timed([python, "-m", "lineanalog", "run", netlist, "--no-plots", "-o", str(out)], env)[:2]
                subprocess.run(["rm", "-rf", str(out)])
                pairs.setdefault(label, []).append((floor, run, os.getloadavg()[0]))
    print("  lineanalog run NAME --no-plots (estimate on), each beside the start alone (FLOOR); medians of "
          f"{args.repeats}, s wall / CPU: run | start | run less start (median of the pairs' differences) | load")
    results["beside"] = {}
    for label, rows in pairs.items():
        median = [statistics.median(v) for v in (
            [r[1][0] for r in rows], [r[1][1] for r in rows], [r[0][0] for r in rows], [r[0][1] for r in rows],
            [r[1][0] - r[0][0] for r in rows], [r[1][1] - r[0][1] for r in rows])]
        spread = f"{min(r[1][0] for r in rows):.2f}–{max(r[1][0] for r in rows):.2f}"
        loads = f"{min(r[2] for r in rows):.1f}–{max(r[2] for r in rows):.1f}"
        results["beside"][label] = {"pairs": rows, "medians": median}
        print(f"    {label:44s} {median[0]:5.2f} / {median[1]:5.2f} ({spread}) | {median[2]:5.2f} / {median[3]:5.2f}"
              f" | {median[4]:5.2f} / {median[5]:5.2f} | {loads}")
    finish(args, results)


if __name__ == "__main__":
    main()
