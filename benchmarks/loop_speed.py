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
import shutil

import numpy as np
from _common import (  # first: it puts this checkout's package first on sys.path
    finish,
    interleaved_rounds,
    load_kernels,
    median_time,
    network_form,
    ngspice_text,
    ngspice_times,
    print_load_before,
    public,
    warm,
)
from solve_speed import ngspice_deck

import lineanalog
from lineanalog.circuit.cells import build_circuit

load_kernels()

NETWORKS = ("circle-of-willis", "pwdb-baseline", "circle-of-willis:poiseuille", "pwdb-baseline:elastic")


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
    print_load_before()
    cases = []
    for name in args.networks:
        network = network_form(name)
        for count in args.frequencies:
            f = (network.frequencies if count == network.frequencies.size
                 else np.linspace(0.0, float(np.max(network.frequencies)), count))
            circuit = build_circuit(network, float(np.max(f)))
            warm(network, f, circuit, solver="loops")
            cases.append(dict(network=name, nodes=circuit.n_nodes, frequencies=f.size,
                              chords=circuit.n_branches - circuit.n_nodes + 1, _net=network, _f=f, _c=circuit))
    columns = {"loops_s": dict(solver="loops"), "loops_input_s": dict(solver="loops", outputs="input"),
               "sparse_s": dict(solver="sparse"), "sparse_input_s": dict(solver="sparse", outputs="input")}

    def timings(case):
        for key, options in columns.items():
            repeats = args.repeats if not key.startswith("sparse") else max(1, args.repeats // 2)
            yield key, lambda o=options, r=repeats: median_time(
                lambda: lineanalog.solve(case["_net"], f=case["_f"], circuit=case["_c"], **o), r)

    rounds = interleaved_rounds(cases, timings, args.rounds)
    rows = []
    for case, times in zip(cases, rounds):
        row = public(case)
        for key in columns:
            row[key] = float(np.median(times[key]))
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
            text += ngspice_text(row, args.ngspice_timeout, row["loops_s"], row["loops_input_s"])
        print(text, flush=True)
    return finish(rows, args.json)


if __name__ == "__main__":
    raise SystemExit(main())
