"""Speed of the frequency-domain solve against ngspice and a plain ``spsolve`` loop, and of the transient.

Run from the repository root:  ``python benchmarks/solve_speed.py``  (``--help`` for the options).  Everything runs
in one process and one run; each number is the median of ``--repeats`` runs (lineanalog's: the median of
``--rounds`` such medians, the rounds interleaved over every size).  What is timed:

- ``setup``: :func:`lineanalog.circuit.cells.build_circuit` (netlist → circuit arrays), reported apart;
- ``solve``: :func:`lineanalog.solve` on the built circuit, everything per frequency included (element values,
  terminations, the elimination, the Solution's arrays).  ``first``: the first solve of that size in the
  process, once (its fresh pages are new to the virtual machine too, and the host backs them: several times
  ``cold``); ``cold``: fresh output arrays every run after it, :mod:`lineanalog.frequency.memory`'s pool turned off (a
  first touch of every page faults, and the kernel zeroes each); ``pooled``: solves as a loop of them runs by
  default, each result dropped and its memory reused by the pool; ``warm``: the arrays of the previous run
  reused through ``out=``; ``input``: only the input impedance (``outputs="input"``);
- ``spsolve``: the nodal admittance matrix Y P = I assembled and solved with ``scipy.sparse.linalg.spsolve`` once
  per frequency (the plain approach);
- ``ngspice``: ``ngspice -b`` on the exported deck (``.ac`` only, ``.option noopac``), timed as a whole process,
  start-up and file output included;
- transient: :func:`lineanalog.time.transient.simulate` against ngspice ``.tran`` with the same step and end time.

Throughputs are node·frequency solutions per second (circuit nodes × frequencies / time); the ratios to ngspice
are given against the cold, the pooled, the warm and the first solve.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from _common import median_time, network_form  # first: it puts this checkout's package first on sys.path

import lineanalog
from lineanalog.circuit.cells import CutoffWarning, build_circuit
from lineanalog.frequency import memory
from lineanalog.frequency.assembly import assemble

try:  # load the compiled kernels up front, so that `auto` uses them at every size (solver._worth_compiling)
    import lineanalog.frequency.kernels  # noqa: F401
except ImportError:  # numba missing: the numpy path is measured
    pass

LADDER = """
[netlist]
units = "SI"
[blood]
density = 1050
[analysis]
frequencies = [1]
[discretisation]
shape = "T"
cells = {cells}
[[vessel]]
name = "tube"
proximal = "in"
distal = "out"
length = 1.0
area = 1e-4
wave_speed = 5.0
[[termination]]
node = "out"
kind = "matched"
[source]
node = "in"
kind = "flow"
amplitude = 1e-6
"""


def ladder(cells: int):
    """A uniform lossless LC ladder of ``cells`` T cells with a matched end."""
    return lineanalog.parse_netlist(LADDER.format(cells=cells), source="<ladder>")


def bundled_tree(name: str, cells: int):
    """A bundled tree with about ``cells`` cells in all: one cell length for every vessel.

    ``name:model`` replaces every vessel's series loss by ``model`` (``none``, ``poiseuille``): the 55-artery tree
    is bundled with Womersley losses, which no SPICE deck can hold, and ``stergiopulos1992-55:poiseuille`` is the
    same tree as an R-L-C circuit that ngspice solves too (:func:`_common.network_form`)."""
    return network_form(name, cells)


def spsolve_loop(circuit, f, chunk=64):
    """Y P = I per frequency with Y = A diag(1/z) Aᵀ + diag(y), the plain nodal form (element values included,
    evaluated ``chunk`` frequencies at a time: all at once, N = 1e5 and F = 1000 would need some 10 GB)."""
    n, nb = circuit.n_nodes, circuit.n_branches
    incidence = sp.csr_matrix((np.r_[np.ones(nb), -np.ones(nb)],
                               (np.r_[circuit.branch_from, circuit.branch_to], np.r_[np.arange(nb), np.arange(nb)])),
                              shape=(n, nb))
    pressure = np.zeros((len(f), n), dtype=complex)
    for start in range(0, len(f), chunk):
        excitation = assemble(circuit, f[start:start + chunk])
        free = np.setdiff1d(np.arange(n), list(excitation.fixed))
        for i in range(excitation.omega.size):
            matrix = (incidence @ sp.diags(1 / excitation.series[i]) @ incidence.T
                      + sp.diags(excitation.shunt[i])).tocsc()[free][:, free]
            pressure[start + i, free] = spla.spsolve(matrix, excitation.injection[i, free])
    return pressure


def ngspice_deck(network, circuit, f, analysis: str, tran=None) -> str:
    """The exported deck with only the analysis asked for (``ac`` or ``tran``)."""
    from lineanalog.io.spice import TransientSpec, deck_from_network

    spec = TransientSpec(waveform="step", stop=tran[1], step=tran[0]) if tran else None
    text = deck_from_network(network, f=f, circuit=circuit, transient=spec).to_text()
    drop = ".tran" if analysis == "ac" else ".ac"
    lines = [line for line in text.splitlines() if not line.lower().startswith(drop)]
    if analysis == "tran":  # the step response sampled at every step, as lineanalog computes it
        lines = [line if not line.lower().startswith(".tran") else f".tran {tran[0]:g} {tran[1]:g} 0 {tran[0]:g} uic"
                 for line in lines]
    return "\n".join(lines) + "\n"


def time_ngspice(deck: str, repeats: int, timeout: float) -> float:
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "deck.cir")
        with open(path, "w") as handle:
            handle.write(deck)
        raw = os.path.join(folder, "out.raw")

        def run():  # the whole process: start-up, parse, setup, solve, raw file
            subprocess.run(["ngspice", "-b", "-r", raw, path], check=True, capture_output=True, timeout=timeout)

        return median_time(run, repeats)


def _time_lineanalog(network, circuit, f, repeats, with_first):
    """The lineanalog times of one size (medians of ``repeats``): cold, pooled, warm and input, and first."""
    times = {}
    lineanalog.solve(network, f=f[:1], circuit=circuit)  # kernels and plan loaded (another size)
    # the first solve of this size in the process: its fresh pages are new to the VM as well, which makes the
    # host back them (ladder, 1e4 cells, F = 1000: 560–590 ms, then 65–85 ms a solve with fresh arrays, 28–40 ms
    # reusing them); timed apart, in the first round only, then ``cold`` as the median of the runs after
    solve = functools.partial(lineanalog.solve, network, f=f, circuit=circuit)
    with memory.pooling(False):  # fresh arrays each solve, as without lineanalog.frequency.memory's pool
        if with_first:
            start = time.perf_counter()
            solve()
            times["first_s"] = time.perf_counter() - start
        times["cold_s"] = median_time(solve, repeats)
    # as a loop of solves runs by default: each result dropped, its memory reused by the next (one solve first,
    # untimed, for the pool to hold arrays of this size)
    solve()
    times["pooled_s"] = median_time(solve, repeats)
    first = lineanalog.solve(network, f=f, circuit=circuit)
    times["warm_s"] = median_time(functools.partial(lineanalog.solve, network, f=f, circuit=circuit, out=first),
                                  repeats)
    del first
    times["input_s"] = median_time(functools.partial(lineanalog.solve, network, f=f, circuit=circuit,
                                                     outputs="input"), repeats)
    return times


LINEANALOG_TIMES = ("cold_s", "pooled_s", "warm_s", "input_s")


def frequency_benchmarks(args, report):
    """Every network and size built first; then ``--rounds`` rounds, each timing lineanalog at every size in
    turn (medians of ``--repeats`` solves), and each time reported as the median of its rounds' medians, its
    range across rounds alongside in the JSON (``*_rounds``).  This host's vCPUs lose speed to its neighbours
    for seconds at a time (the same solve, 55-artery LC tree at 1e5 cells, F = 10, input only, moving between
    0.83 and 1.3 ms from one second to the next with nothing changed): interleaved rounds keep one slow stretch
    from deciding a whole row.  Then spsolve and ngspice, once per size (they run for seconds to minutes)."""
    cases = []
    for kind in args.networks:
        for cells in args.cells:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", CutoffWarning)
                network = ladder(cells) if kind == "ladder" else bundled_tree(kind, cells)
                start = time.perf_counter()
                circuit = build_circuit(network, 10.0)
                setup = time.perf_counter() - start
            nodes = circuit.n_nodes
            for nf in args.frequencies:
                repeats = max(1, min(args.repeats, int(args.budget / max(nodes * nf, 1) * 1e7)))
                row = dict(network=kind, cells=circuit.n_cells, nodes=nodes, F=nf, setup_s=setup, spsolve_s=None,
                           ngspice_s=None)
                cases.append((row, network, circuit, np.linspace(0.1, 10.0, nf), repeats, []))
    for round_ in range(args.rounds):
        for row, network, circuit, f, repeats, rounds in cases:
            times = _time_lineanalog(network, circuit, f, repeats, with_first=round_ == 0)
            if "first_s" in times:
                row["first_s"] = times["first_s"]
            rounds.append(times)
        print(f"round {round_ + 1} of {args.rounds} timed", flush=True)
    rows = []
    for row, network, circuit, f, repeats, rounds in cases:
        for key in LINEANALOG_TIMES:
            values = [times[key] for times in rounds]
            row[key] = float(np.median(values))
            row[key[:-len("_s")] + "_rounds"] = [min(values), max(values)]
        if row["nodes"] * row["F"] <= args.spsolve_limit:
            row["spsolve_s"] = median_time(functools.partial(spsolve_loop, circuit, f), max(1, min(repeats, 3)))
        if shutil.which("ngspice") and row["nodes"] <= args.ngspice_limit:
            try:
                deck = ngspice_deck(network, circuit, f, "ac")
                row["ngspice_s"] = time_ngspice(deck, max(1, min(repeats, args.ngspice_repeats)),
                                                args.ngspice_timeout)
            except Exception as error:  # noqa: BLE001 - a deck ngspice refuses is reported, not fatal
                row["ngspice_error"] = str(error)[:120]
        rows.append(row)
        print(format_row(row), flush=True)
    report["frequency"] = rows


def format_row(row) -> str:
    work = row["nodes"] * row["F"]
    text = (f"{row['network']:>22s} N={row['cells']:>7d} F={row['F']:>5d}  setup {row['setup_s'] * 1e3:8.1f} ms  "
            f"first {row['first_s'] * 1e3:9.2f} ms  cold {row['cold_s'] * 1e3:9.2f} ms {work / row['cold_s']:8.2e}/s  "
            f"pooled {row['pooled_s'] * 1e3:9.2f} ms {work / row['pooled_s']:8.2e}/s  "
            f"warm {row['warm_s'] * 1e3:9.2f} ms {work / row['warm_s']:8.2e}/s  "
            f"input {row['input_s'] * 1e3:8.2f} ms {work / row['input_s']:8.2e}/s")
    if row.get("spsolve_s"):
        text += f"  spsolve {work / row['spsolve_s']:8.2e}/s (x{row['spsolve_s'] / row['cold_s']:6.1f})"
    if row.get("ngspice_s"):
        ratio = row["ngspice_s"] / row["cold_s"]
        text += (f"  ngspice {row['ngspice_s']:7.2f} s {work / row['ngspice_s']:8.2e}/s (x{ratio:7.1f} cold, "
                 f"x{row['ngspice_s'] / row['pooled_s']:7.1f} pooled, "
                 f"x{row['ngspice_s'] / row['warm_s']:7.1f} warm, x{row['ngspice_s'] / row['first_s']:7.1f} first)")
    return text


def transient_benchmarks(args, report):
    try:
        from lineanalog.time import transient as timedomain
    except ImportError:
        print("transient: lineanalog.time.transient is not available")
        return
    rows = []
    for cells in args.transient_cells:
        network = ladder(cells)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CutoffWarning)
            circuit = build_circuit(network, 10.0)
        dt = 1e-4
        t_end = dt * args.steps
        waveform = timedomain.Step(1e-6) if _takes_amplitude(timedomain.Step) else timedomain.Step()
        run = functools.partial(timedomain.simulate, network, waveform, t_end, dt, circuit=circuit)
        ours = median_time(run, args.transient_repeats)
        row = dict(cells=cells, steps=args.steps, dt=dt, lineanalog_s=ours, ngspice_s=None)
        if shutil.which("ngspice"):
            try:
                deck = ngspice_deck(network, circuit, [1.0], "tran", tran=(dt, t_end))
                row["ngspice_s"] = time_ngspice(deck, args.transient_repeats, args.ngspice_timeout)
            except Exception as error:  # noqa: BLE001
                row["ngspice_error"] = str(error)[:120]
        rows.append(row)
        ratio = f" ngspice {row['ngspice_s']:.2f} s (x{row['ngspice_s'] / ours:.1f})" if row.get("ngspice_s") else ""
        print(f"transient N={cells:>6d} {args.steps} steps: lineanalog {ours:.3f} s{ratio}", flush=True)
    report["transient"] = rows


def _takes_amplitude(cls) -> bool:
    import inspect

    return len(inspect.signature(cls).parameters) > 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, nargs="+", default=[100, 1000, 10_000, 100_000])
    parser.add_argument("--frequencies", type=int, nargs="+", default=[10, 100, 1000])
    parser.add_argument("--networks", nargs="*", default=["ladder", "bifurcation", "stergiopulos1992-55:poiseuille",
                                                   "stergiopulos1992-55"],
                        help="'ladder' and/or bundled tree names, each optionally ':none' or ':poiseuille'")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--rounds", type=int, default=3,
                        help="rounds of the lineanalog timings over every size, interleaved; medians across them")
    parser.add_argument("--budget", type=float, default=3.0, help="fewer repeats beyond this many 1e7 node·freq")
    parser.add_argument("--spsolve-limit", type=float, default=1e9,
                        help="largest nodes × F for the spsolve loop (default: every size; 1e8 takes about a minute)")
    parser.add_argument("--ngspice-limit", type=int, default=200_000, help="largest circuit (nodes) for ngspice")
    parser.add_argument("--ngspice-repeats", type=int, default=3)
    parser.add_argument("--ngspice-timeout", type=float, default=900.0)
    parser.add_argument("--transient-cells", type=int, nargs="*", default=[1000, 10_000])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--transient-repeats", type=int, default=3)
    parser.add_argument("--json", help="also write the numbers to this file")
    args = parser.parse_args(argv)
    report = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0], "numpy": np.__version__,
                          "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
                          "backend": lineanalog.solve(lineanalog.examples.load("bifurcation")).metadata["backend"],
                          "load_average": os.getloadavg()}}
    print(json.dumps(report["machine"]))
    frequency_benchmarks(args, report)
    if args.transient_cells:
        transient_benchmarks(args, report)
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(report, handle, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
