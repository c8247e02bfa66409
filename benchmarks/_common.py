"""What the speed benchmarks share: the bundled networks in their altered forms, the clocks, the rounds of timings
interleaved over every case, ngspice's times, the load average and the JSON record.

Imported by name from the scripts beside it (``from _common import ...``; Python puts a script's folder on
``sys.path``).  Importing it puts this checkout's package first on ``sys.path``: an installed lineanalog elsewhere
would be imported otherwise.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path[:1]:
    sys.path.insert(0, ROOT)

import lineanalog  # noqa: E402
from lineanalog.circuit.cells import CutoffWarning, build_circuit  # noqa: E402
from lineanalog.physics.losses import VISCOUS_MODELS  # noqa: E402


# --- the networks ---------------------------------------------------------------------------------------------------
def network_form(name: str, cells: int | None = None):
    """The bundled network ``name``, or ``base:model`` with every vessel's viscous loss ``model`` (``none``,
    ``poiseuille``, ``womersley``) or, ``base:elastic``, every wall elastic (the R-L-C forms a SPICE deck holds);
    with ``cells``, re-discretised to about that many cells of one length first."""
    base, _, change = name.partition(":")
    network = lineanalog.examples.load(base)
    if cells:
        total = sum(v.length for v in network.vessels)
        rule = dataclasses.replace(network.discretisation, cells=None, cells_per_wavelength=None,
                                   cell_length=total / cells, min_cells=1)
        network = dataclasses.replace(network, vessels=[dataclasses.replace(v, discretisation={})
                                                        for v in network.vessels], discretisation=rule,
                                      check_on_init=False)
    if not change:
        return network
    if change == "elastic":
        vessels = [dataclasses.replace(v, wall="elastic", wall_parameters={}) for v in network.vessels]
    elif change in VISCOUS_MODELS:
        vessels = [dataclasses.replace(v, viscous=change) for v in network.vessels]
    else:
        raise SystemExit(f"{name}: the form must be one of {', '.join(VISCOUS_MODELS)} or elastic")
    return dataclasses.replace(network, vessels=vessels, check_on_init=False)


def frequencies_of(network, count: int):
    """The network's own frequencies when there are ``count`` of them, else ``count`` evenly from 0 to its highest."""
    if count == network.frequencies.size:
        return network.frequencies
    return np.linspace(0.0, float(np.max(network.frequencies)), count)


def circuit_of(network, f_max: float, counts=None):
    """``build_circuit`` without the cut-off warning (a benchmark times the circuit it is given)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CutoffWarning)
        return build_circuit(network, f_max, counts=counts)


def load_kernels() -> None:
    """Load the compiled kernels up front, so that ``solver="auto"`` uses them at every size."""
    try:
        import lineanalog.frequency.kernels  # noqa: F401
    except ImportError:
        pass


def warm(network, f, circuit, **options) -> None:
    """Solves at the first 17 frequencies, every node and input only (their kernels differ), so that plans and
    kernels are loaded before anything is timed."""
    for outputs in ("all", "input"):
        lineanalog.solve(network, f=f[:17], circuit=circuit, **{"outputs": outputs, **options})


# --- the clocks -----------------------------------------------------------------------------------------------------
def _median_of(clock, function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = clock()
        function()
        times.append(clock() - start)
    return float(np.median(times))


def median_time(function, repeats: int) -> float:
    """The median wall time of ``repeats`` calls (s)."""
    return _median_of(time.perf_counter, function, repeats)


def median_cpu(function, repeats: int) -> float:
    """The median CPU time of the process (every thread) over ``repeats`` calls (s): on a shared machine it is
    inflated far less than wall time."""
    return _median_of(time.process_time, function, repeats)


def best_time(function, repeats: int) -> float:
    """The least CPU time of this thread over ``repeats`` calls (a loaded machine's preemptions left out)."""
    times = []
    for _ in range(repeats):
        start = time.thread_time()
        function()
        times.append(time.thread_time() - start)
    return float(min(times))


def interleaved_rounds(cases, timings, rounds: int) -> list[dict]:
    """Every case's timings in ``rounds`` rounds that each go over all the cases in turn: this host's vCPUs lose
    speed to their neighbours for seconds at a time, and a slow stretch would decide whole rows if each case were
    timed once.  ``timings(case)`` gives (key, timer) pairs, ``timer()`` one round's time; returns, per case in
    order, {key: [its time in each round]}."""
    times = [{} for _ in cases]
    for _ in range(rounds):
        for kept, case in zip(times, cases):
            for key, timer in timings(case):
                kept.setdefault(key, []).append(timer())
    return times


def public(case: dict) -> dict:
    """A case's printable entries (those whose key does not start with ``_``)."""
    return {key: value for key, value in case.items() if not key.startswith("_")}


# --- ngspice --------------------------------------------------------------------------------------------------------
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


def ngspice_text(row: dict, timeout: float, all_nodes: float, input_only: float) -> str:
    """The ngspice columns of a printed row (:func:`ngspice_times`' entries): both decks' times, the analysis
    time, and the faster deck over lineanalog's ``all_nodes`` and ``input_only`` times."""
    best = min(t for t in (row["ngspice_noopac_s"], row["ngspice_exported_s"]) if t is not None)
    exported = (f"{1e3 * row['ngspice_exported_s']:.0f}" if row["ngspice_exported_s"] is not None
                else f">{timeout:.0f} s")
    return (f"  ngspice {exported} / {1e3 * row['ngspice_noopac_s']:.0f} ms (exported / noopac; analysis "
            f"{1e3 * (row['ngspice_noopac_analysis_s'] or 0):.0f} ms)  x{best / all_nodes:.1f} all nodes, "
            f"x{best / input_only:.1f} input")


# --- the machine and the record -------------------------------------------------------------------------------------
def load() -> str:
    """The load average over 1, 5 and 15 minutes: printed beside every table (the 2 cores are shared)."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def print_load_before() -> None:
    print(f"load average before: {load()}  ({os.cpu_count()} cores)", flush=True)


def finish(rows: list, path: str | None) -> int:
    """Print the load average after, and write ``rows`` with it and the time to ``path`` (JSON) if given."""
    print(f"load average after: {load()}")
    if path:
        with open(path, "w") as handle:
            json.dump({"load_after": load(), "rows": rows, "time": time.strftime("%Y-%m-%d %H:%M")}, handle, indent=1)
    return 0
