"""The bundled trees side by side with ngspice, and Womersley's losses against the same tree without them.

Run from the repository root:  ``python benchmarks/bundled_speed.py``  (``--help`` for the options).  In one
process, for each network and each frequency count (the netlist's own 81, and 1000 from 0 Hz to its highest), it
times :func:`lineanalog.solve` on the built circuit, every node and ``outputs="input"`` (medians of ``--repeats``
solves in ``--rounds`` interleaved rounds, the median of the rounds kept), and, where the circuit has a SPICE
form, ngspice ``-b`` on the exported deck (``.ac`` only) as a whole process, as exported (``.options noopac
pivrel=1``) and with ``noopac`` alone, with ngspice's own ``Total analysis time`` (``.option acct``) beside
(:func:`_common.ngspice_times`).

``name:model`` replaces every vessel's series loss by ``model`` (``none``, ``poiseuille``) and ``name:elastic``
every wall by an elastic one; every form of one netlist is built with the cell counts of the netlist as bundled
(:func:`lineanalog.circuit.cells.cell_counts` at its highest frequency), so that the forms differ in their
losses only.  ``--cells N`` re-discretises every network to about N cells of one length first (as
``solve_speed.py`` does; the issue's table was measured at N = 1000).  The default networks: the 55-artery tree
as bundled (Womersley losses; no SPICE form), as an R-L-C circuit (``:poiseuille``) and lossless (``:none``), for
the ratio of Womersley's solve to the lossless one; ADAN56 (Poiseuille losses, an R-L-C circuit as bundled);
PWDB (Voigt walls, 8 loops) and its elastic-walled form ``pwdb-baseline:elastic``.  The load average is printed
before and after.
"""

from __future__ import annotations

import argparse
import shutil

import numpy as np
from _common import (  # first: it puts this checkout's package first on sys.path
    circuit_of,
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
from lineanalog.circuit.cells import cell_counts
from lineanalog.errors import LineanalogError

load_kernels()

NETWORKS = ("stergiopulos1992-55", "stergiopulos1992-55:poiseuille", "stergiopulos1992-55:none", "adan56",
            "pwdb-baseline", "pwdb-baseline:elastic")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--networks", nargs="*", default=list(NETWORKS))
    parser.add_argument("--frequencies", nargs="*", type=int, default=[81, 1000])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--ngspice-repeats", type=int, default=3)
    parser.add_argument("--ngspice-timeout", type=float, default=60.0, help="seconds per ngspice run at most")
    parser.add_argument("--no-ngspice", action="store_true", help="lineanalog only")
    parser.add_argument("--cells", type=int, help="re-discretise every network to about this many cells of one "
                        "length (default: as bundled, the tolerance rule at the netlist's highest frequency)")
    parser.add_argument("--json", help="also write the numbers here")
    args = parser.parse_args(argv)
    print_load_before()
    counts = {}
    cases = []
    for name in args.networks:
        network = network_form(name, args.cells)
        base = name.partition(":")[0]
        f_max = float(np.max(network.frequencies))
        if base not in counts:  # the bundled netlist's cells, for every form of it
            counts[base] = cell_counts(network_form(base, args.cells), f_max)
        circuit = circuit_of(network, f_max, counts[base])
        for count in args.frequencies:
            f = frequencies_of(network, count)
            warm(network, f, circuit)
            cases.append(dict(network=name, nodes=circuit.n_nodes, cells=circuit.n_cells, frequencies=f.size,
                              chords=circuit.n_branches - circuit.n_nodes + 1, _net=network, _f=f, _c=circuit))
    columns = {"all_s": {}, "input_s": dict(outputs="input")}

    def timings(case):
        for key, options in columns.items():
            yield key, lambda o=options: median_time(
                lambda: lineanalog.solve(case["_net"], f=case["_f"], circuit=case["_c"], **o), args.repeats)

    rounds = interleaved_rounds(cases, timings, args.rounds)
    rows = []
    for case, times in zip(cases, rounds):
        row = public(case)
        for key in columns:
            row[key] = float(np.median(times[key]))
            row[key.replace("_s", "_rounds")] = [float(min(times[key])), float(max(times[key]))]
        deck = None
        if shutil.which("ngspice") and not args.no_ngspice:
            try:
                deck = ngspice_deck(case["_net"], case["_c"], case["_f"], "ac")
            except LineanalogError as error:  # Womersley, viscoelastic walls: no SPICE form
                row["ngspice"] = f"no SPICE form ({str(error)[:60]})"
        if deck is not None:
            row.update(ngspice_times(deck, args.ngspice_repeats, args.ngspice_timeout))
        rows.append(row)
        text = (f"{row['network']:32s} N={row['nodes']:5d} k={row['chords']} F={row['frequencies']:4d}  "
                f"all nodes {1e3 * row['all_s']:8.2f} ms  input {1e3 * row['input_s']:8.2f} ms")
        if row.get("ngspice_noopac_s"):
            text += ngspice_text(row, args.ngspice_timeout, row["all_s"], row["input_s"])
        print(text, flush=True)
    by_name = {(row["network"], row["frequencies"]): row for row in rows}
    for (name, nf), row in by_name.items():
        lossless = by_name.get((name.partition(":")[0] + ":none", nf))
        if ":" not in name and lossless is not None:
            print(f"{name} F={nf}: as bundled / lossless (same cells) x{row['all_s'] / lossless['all_s']:.2f} all "
                  f"nodes, x{row['input_s'] / lossless['input_s']:.2f} input", flush=True)
    return finish(rows, args.json)


if __name__ == "__main__":
    raise SystemExit(main())
