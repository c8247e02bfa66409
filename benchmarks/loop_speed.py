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

``--against DIR`` times the loop kernel alone instead (``kernels.loop_solve`` on the same inputs, one thread, the
thread's CPU time, with and without its check), this checkout's against the kernel of the checkout at DIR
(its ``lineanalog/frequency/kernels/loops.py`` loaded as a module of its own beside this one), called in turns,
``--repeats`` × ``--rounds`` times each (each on a scratch of its own rule's size), with the largest differences
of their pressures and branch flows and whether both, and the check's status, backward errors and rows, are the
same bit for bit.  numba keys its cache files by the source file's name, so the other checkout recompiles its loop
kernel at its next run.
"""

from __future__ import annotations

import argparse
import shutil

import numpy as np
from _common import (  # first: it puts this checkout's package first on sys.path
    finish,
    frequencies_of,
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
    parser.add_argument("--against", help="time the loop kernel alone against this checkout's (a directory)")
    args = parser.parse_args(argv)
    print_load_before()
    if args.against:
        return kernel_against(args)
    cases = []
    for name in args.networks:
        network = network_form(name)
        for count in args.frequencies:
            f = frequencies_of(network, count)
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


def kernel_against(args) -> int:
    """The loop kernel alone, this checkout's and ``args.against``'s in turns (the module docstring)."""
    import importlib.util
    import os
    import time

    from lineanalog.frequency import kernels, loops
    from lineanalog.frequency.compiled_tree import _plan_tables
    from lineanalog.frequency.residual import TINY, loop_limit, loop_terms

    path = os.path.join(args.against, "lineanalog", "frequency", "kernels", "loops.py")
    spec = importlib.util.spec_from_file_location("against_loop_kernel", path)
    other = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(other)
    rows = []
    for name in args.networks:
        network = network_form(name)
        for count in args.frequencies:
            f = frequencies_of(network, count)
            circuit = build_circuit(network, float(np.max(f)))
            plan = loops.loop_plan(circuit)
            omega = 2.0 * np.pi * f
            xz, xy, _, boundary = _plan_tables(circuit, plan, f, omega)
            root_a = np.ascontiguousarray(boundary.pressure if boundary.root_mode == 1 else boundary.injection)
            root_b = np.ascontiguousarray(boundary.source_admittance)
            row = dict(network=name, nodes=circuit.n_nodes, frequencies=f.size, chords=plan.n_chords)
            for check in (True, False):
                outputs = {}
                flows = {}
                measured = {}  # the check's status, backward errors and rows
                times = {"this": [], "against": []}
                scratches = {key: np.empty((_kernel_rows(module, plan, check) + 1, kernels.LANES))
                             for key, module in (("this", kernels.loops), ("against", other))}
                for _ in range(args.repeats * args.rounds + 1):  # the first of each: compilation or cache load
                    for key, module in (("this", kernels.loops), ("against", other)):
                        p = outputs.setdefault(key, np.zeros((f.size, circuit.n_nodes), dtype=complex))
                        q = flows.setdefault(key, np.zeros((f.size, circuit.n_branches), dtype=complex))
                        status, eta, where = np.zeros(f.size, np.int8), np.zeros(f.size), np.zeros(f.size, np.int64)
                        start = time.thread_time()
                        module.loop_solve(
                            0, f.size, omega, plan.R, plan.L, plan.C, plan.voigt_ptr, plan.voigt_c, plan.voigt_tau,
                            plan.ppos, plan.zcol, xz, plan.ycol, xy, plan.is_open, plan.anc, plan.anc_pos,
                            plan.chord_from, plan.chord_to, plan.chord_R, plan.chord_L, plan.chord_zcol,
                            boundary.root_mode, root_a, root_b, plan.order, plan.branch, plan.sign, plan.chords,
                            plan.last_child, plan.leaf, loop_terms(circuit, plan.n_chords) * TINY,
                            loop_limit(circuit, plan.n_chords), True, check, p, q, status, eta, where, scratches[key])
                        times[key].append(time.thread_time() - start)
                        measured[key] = (status, eta, where)
                label = "check" if check else "no_check"
                for key in times:
                    row[f"{key}_{label}_s"] = float(np.median(times[key][1:]))
                row[f"difference_{label}"] = float(np.max(np.abs(outputs["this"] - outputs["against"]))
                                                   / np.max(np.abs(outputs["against"])))
                row[f"flow_difference_{label}"] = float(np.max(np.abs(flows["this"] - flows["against"]))
                                                        / np.max(np.abs(flows["against"])))
                row[f"identical_{label}"] = bool(np.array_equal(outputs["this"], outputs["against"])
                                                 and np.array_equal(flows["this"], flows["against"])
                                                 and all(np.array_equal(a, b) for a, b in
                                                         zip(measured["this"], measured["against"])))
            rows.append(row)
            print(f"{name:30s} N={row['nodes']:5d} k={row['chords']} F={row['frequencies']:4d}  kernel, thread CPU: "
                  f"with the check {1e3 * row['against_check_s']:7.1f} -> {1e3 * row['this_check_s']:7.1f} ms, "
                  f"without {1e3 * row['against_no_check_s']:7.1f} -> {1e3 * row['this_no_check_s']:7.1f} ms  "
                  f"|P - P_against| {row['difference_check']:.1e}, |Q - Q_against| {row['flow_difference_check']:.1e}"
                  f"{'  (bit for bit)' if row['identical_check'] and row['identical_no_check'] else ''}", flush=True)
    return finish(rows, args.json)


def _kernel_rows(module, plan, check: bool) -> int:
    """The scratch rows a checkout's loop kernel takes, each sized by its own rule: by key rows where it has
    ``_key_rows``, else (checkouts before it) by every ancestor."""
    if hasattr(module, "_key_rows"):
        n_key = module._key_rows(plan.anc, plan.anc_pos, plan.ppos, plan.chord_from, plan.chord_to, plan.is_open)
        return int(module._scratch_rows(plan.ppos.size, plan.anc_pos.size, n_key, plan.n_chords, check))
    return int(module._scratch_rows(plan.ppos.size, plan.anc_pos.size, plan.n_chords, check))


if __name__ == "__main__":
    raise SystemExit(main())
