"""Speed of the loop solver on the bundled networks with loops, against the sparse LU and ngspice.

Run from the repository root:  ``python benchmarks/loop_speed.py``  (``--help`` for the options).  In one process,
for each network and each frequency count (the netlist's own 81 and 1000 from 0 Hz to its highest), it times
:func:`lineanalog.solve` on the built circuit with the loop method (``solver="loops"``, every node and
``outputs="input"``) and with the sparse LU (``solver="sparse"``), and ngspice ``-b`` on the exported deck
(``.ac`` only) as a whole process, both as exported (``.options noopac pivrel=1``) and with ``noopac`` alone (the
faster of the two is the ratio's baseline); ngspice's own ``Total analysis time`` (``.option acct``) is given
beside.  Each time is the median of ``--repeats`` runs, the lineanalog ones interleaved over ``--rounds`` rounds
(this host's vCPUs lose speed to their neighbours for seconds at a time) and the median of the rounds kept.

Networks: ``circle-of-willis`` and ``pwdb-baseline`` as bundled (Womersley losses; Voigt walls), which no SPICE
deck can hold, and their R-L-C forms ``circle-of-willis:poiseuille`` (Poiseuille's resistance in place of
Womersley's) and ``pwdb-baseline:elastic`` (elastic walls in place of the Voigt walls), the same circuit for both
programs.  The load average is printed before and after.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

# this checkout's package first (an installed lineanalog elsewhere would be imported otherwise), then solve_speed
sys.path[:0] = [os.path.dirname(os.path.dirname(os.path.abspath(__file__))), os.path.dirname(os.path.abspath(__file__))]

from solve_speed import median_time, ngspice_deck  # noqa: E402

import lineanalog  # noqa: E402
from lineanalog.circuit.cells import build_circuit  # noqa: E402

try:  # the compiled kernels loaded up front, so that auto uses them at every size
    import lineanalog.frequency.kernels  # noqa: F401
except ImportError:
    pass

NETWORKS = ("circle-of-willis", "pwdb-baseline", "circle-of-willis:poiseuille", "pwdb-baseline:elastic")


def network_named(name: str):
    """A bundled network, ``name:poiseuille`` with every vessel's viscous loss Poiseuille's, ``name:elastic`` with
    elastic walls: R-L-C circuits a SPICE deck holds."""
    base, _, change = name.partition(":")
    network = lineanalog.examples.load(base)
    if not change:
        return network
    field = {"poiseuille": ("viscous", "poiseuille"), "elastic": ("wall", "elastic")}[change]
    vessels = [dataclasses.replace(v, **{field[0]: field[1]}, **({"wall_parameters": {}} if change == "elastic"
                                                                   else {})) for v in network.vessels]
    return dataclasses.replace(network, vessels=vessels, check_on_init=False)


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def ngspice_times(deck: str, repeats: int, timeout: float) -> dict:
    """The whole process (median of ``repeats``) of the deck as given and with ``noopac`` alone, and ngspice's
    analysis times; a deck that takes longer than ``timeout`` seconds is recorded as None (the exported deck's
    ``pivrel=1`` on the R-L-C form of PWDB: more than 8 minutes at 81 frequencies, against 5 s without it)."""
    plain = re.sub(r"^\.options noopac pivrel=1(\.0)?$", ".options noopac", deck, flags=re.MULTILINE)
    times = {}
    with tempfile.TemporaryDirectory() as folder:
        for key, text in (("ngspice_exported_s", deck), ("ngspice_noopac_s", plain)):
            path = os.path.join(folder, f"{key}.cir")
            with open(path, "w") as handle:
                handle.write(text.replace("\n.end", "\n.option acct\n.end"))
            raw = os.path.join(folder, "out.raw")
            outputs = []

            def run(raw=raw, path=path, outputs=outputs):
                done = subprocess.run(["ngspice", "-b", "-r", raw, path], check=True, capture_output=True, text=True,
                                      timeout=timeout)
                outputs.append(done.stdout + done.stderr)

            try:
                times[key] = median_time(run, repeats)
            except subprocess.TimeoutExpired:
                times[key] = times[key.replace("_s", "_analysis_s")] = None
                continue
            found = re.findall(r"Total analysis time \(seconds\) = ([0-9.eE+-]+)", outputs[-1])
            times[key.replace("_s", "_analysis_s")] = float(found[0]) if found else None
    return times


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--networks", nargs="*", default=list(NETWORKS))
    parser.add_argument("--frequencies", nargs="*", type=int, default=[81, 1000])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--ngspice-repeats", type=int, default=3)
    parser.add_argument("--ngspice-timeout", type=float, default=120.0, help="seconds per ngspice run at most")
    parser.add_argument("--json", help="also write the numbers here")
    args = parser.parse_args(argv)
    print(f"load average before: {load()}  ({os.cpu_count()} cores)")
    cases = []
    for name in args.networks:
        network = network_named(name)
        for count in args.frequencies:
            f = (network.frequencies if count == network.frequencies.size
                 else np.linspace(0.0, float(np.max(network.frequencies)), count))
            circuit = build_circuit(network, float(np.max(f)))
            lineanalog.solve(network, f=f[:17], circuit=circuit, solver="loops")  # plans and kernels loaded
            cases.append(dict(network=name, nodes=circuit.n_nodes, frequencies=f.size,
                              chords=circuit.n_branches - circuit.n_nodes + 1, _net=network, _f=f, _c=circuit))
    columns = {"loops_s": dict(solver="loops"), "loops_input_s": dict(solver="loops", outputs="input"),
               "sparse_s": dict(solver="sparse"), "sparse_input_s": dict(solver="sparse", outputs="input")}
    rounds = {id(case): {key: [] for key in columns} for case in cases}
    for _ in range(args.rounds):
        for case in cases:
            for key, options in columns.items():
                repeats = args.repeats if not key.startswith("sparse") else max(1, args.repeats // 2)
                rounds[id(case)][key].append(median_time(
                    lambda o=options, c=case: lineanalog.solve(c["_net"], f=c["_f"], circuit=c["_c"], **o), repeats))
    rows = []
    for case in cases:
        row = {key: value for key, value in case.items() if not key.startswith("_")}
        for key in columns:
            row[key] = float(np.median(rounds[id(case)][key]))
        solution = lineanalog.solve(case["_net"], f=case["_f"], circuit=case["_c"], solver="loops")
        sparse = lineanalog.solve(case["_net"], f=case["_f"], circuit=case["_c"], solver="sparse")
        row["loops_vs_sparse"] = float(np.max(np.abs(solution.pressure_nodes - sparse.pressure_nodes))
                                       / np.max(np.abs(sparse.pressure_nodes)))
        if shutil.which("ngspice") and ":" in case["network"]:
            row.update(ngspice_times(ngspice_deck(case["_net"], case["_c"], case["_f"], "ac"), args.ngspice_repeats,
                                     args.ngspice_timeout))
        rows.append(row)
        text = (f"{row['network']:30s} N={row['nodes']:5d} k={row['chords']} F={row['frequencies']:4d}  "
                f"loops {1e3 * row['loops_s']:8.1f} ms (input {1e3 * row['loops_input_s']:7.1f})  "
                f"sparse {1e3 * row['sparse_s']:8.1f} ms (x{row['sparse_s'] / row['loops_s']:5.1f})  "
                f"|loops - sparse| {row['loops_vs_sparse']:.1e}")
        if row.get("ngspice_noopac_s"):
            best = min(t for t in (row["ngspice_noopac_s"], row["ngspice_exported_s"]) if t is not None)
            exported = (f"{1e3 * row['ngspice_exported_s']:.0f}" if row["ngspice_exported_s"] is not None
                        else f">{args.ngspice_timeout:.0f} s")
            text += (f"  ngspice {exported} / {1e3 * row['ngspice_noopac_s']:.0f} ms "
                     f"(exported / noopac; analysis {1e3 * (row['ngspice_noopac_analysis_s'] or 0):.0f} ms)  "
                     f"x{best / row['loops_s']:.1f} all nodes, x{best / row['loops_input_s']:.1f} input")
        print(text, flush=True)
    print(f"load average after: {load()}")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"load_after": load(), "rows": rows, "time": time.strftime("%Y-%m-%d %H:%M")}, handle, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
