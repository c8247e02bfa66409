"""From the netlist file to the circuit arrays: decoding, reading, cell counts and cell integrals, per bundled tree.

For every bundled netlist, in one process, the median CPU time (``time.process_time``: on a shared machine it is
inflated far less than wall time) of ``--repeats`` runs of

- ``file``: the whole path from the file to the circuit, ``build_circuit(read_netlist(path))`` (reading the file,
  decoding, reading the values, cell counts, cell integrals) — what a command spends before its first solve;
- ``toml``: the decoding of the file's text by the reader lineanalog uses (:mod:`lineanalog.io.toml_reader`:
  ``tomli``, compiled, where installed), and ``(%)`` its share of ``file``;
- ``tomllib``: the same text decoded by the standard library's pure-Python ``tomllib`` (the reader without
  ``tomli``, and before it), and ``(x)`` its time over ``toml``'s;
- ``file (tomllib)``: ``file`` with ``tomllib`` as the reader;
- ``read``: :func:`lineanalog.io.netlist.parse_document` of the decoded document (checks, units, profiles);
- ``counts``: :func:`lineanalog.circuit.cells.cell_counts` at the netlist's highest frequency (the tolerance rule);
- ``build``: :func:`lineanalog.circuit.cells.build_circuit` (counts and cell integrals: the discretisation);
- ``quadrature``: the same build with the closed-form cell integrals turned off and every profile integrated vessel
  by vessel by its own adaptive Gauss-Legendre quadrature (as before either existed): the baseline, measured in the
  same process, and ``(x)`` its time over ``build``'s.

Then the same for the 100-vessel synthetic tree of the issue's target (``synthetic_tree(100)``: uniform vessels, 2
cells each, bare CGS numbers), and ``--sizes`` synthetic binary trees doubling in size, read and built once each
(wall time): the growth per doubling shows that every step is linear in the number of vessels.

``--against DIR`` (another checkout, e.g. ``git worktree add --detach /tmp/base <commit>``) times the 100-vessel
tree's file → circuit path (``build_circuit(parse_netlist(text))``, the collector as a user has it) in ``--rounds``
fresh processes of each checkout taking turns, 500 runs each (the first 20 left out), and prints every round's
median and lower quartile of CPU time and the median of the rounds' medians: before and after in the same minutes,
which a loaded machine's drift between two separate runs would swamp.

    python benchmarks/build_speed.py
    python benchmarks/build_speed.py --repeats 21 --sizes 1000 2000 4000 8000
    python benchmarks/build_speed.py --against /tmp/base --rounds 5
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
import tomllib
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from _common import load, median_cpu  # first: it puts this checkout's package first on sys.path

from lineanalog.circuit.cells import build_circuit, cell_counts
from lineanalog.io import toml_reader
from lineanalog.io.netlist import parse_document, parse_netlist, read_netlist
from lineanalog.model import profiles

ROOT = Path(__file__).resolve().parents[1]


def _each_on_its_own(profile_list, owner, s_from, s_to, exponent=-1.0, *, integrand=None):
    """profiles.integrate_batch as it was before it existed: each profile's own quadrature, vessel by vessel."""
    result = np.empty(np.size(owner))
    for i, entry in enumerate(profile_list):
        mine = np.flatnonzero(owner == i)
        if not mine.size:
            continue
        if integrand is not None:
            area, stiffness = entry
            result[mine] = area.integrate(lambda s, i=i, a=area, e=stiffness: integrand(np.full(len(s), i), a(s), e(s)),
                                          s_from[mine], s_to[mine],
                                          kinks=np.union1d(area.breakpoints(), stiffness.breakpoints()))
        elif exponent == -1.0:
            result[mine] = entry.integrate_inverse(s_from[mine], s_to[mine])
        else:
            result[mine] = entry.integrate(lambda s, p=entry: p.evaluate(s) ** exponent, s_from[mine], s_to[mine])
    return result


@contextmanager
def quadrature_only():
    """Every cell integral by the adaptive quadrature, vessel by vessel: the closed forms' entry points (power
    forms, the exponential's integral) set back to the base class's and the batched quadrature to a loop over the
    vessels."""
    saved = [(cls, name, cls.__dict__[name]) for cls in (profiles.Linear, profiles.Constant, profiles.Product)
             for name in ("power_form",) if name in cls.__dict__]
    saved.append((profiles.Exponential, "integrate_inverse", profiles.Exponential.__dict__["integrate_inverse"]))
    batch = profiles.integrate_batch
    try:
        for cls, name, _ in saved:
            setattr(cls, name, getattr(profiles.Profile, name))
        profiles.integrate_batch = _each_on_its_own
        yield
    finally:
        for cls, name, value in saved:
            setattr(cls, name, value)
        profiles.integrate_batch = batch


def synthetic_tree(n: int) -> str:
    """A binary tree of ``n`` uniform vessels with resistive ends, 2 cells per vessel, as netlist text."""
    lines = ['[netlist]\nunits = "CGS"\n[blood]\ndensity = 1.05\nviscosity = 0.04\n[analysis]\n'
             'frequencies = [0, 1, 5]\n[discretisation]\ncells = 2\n']
    for i in range(1, n + 1):
        parent = "root" if i == 1 else f"n{i // 2}"
        lines.append(f'[[vessel]]\nname = "v{i}"\nproximal = "{parent}"\ndistal = "n{i}"\nlength = 5\narea = 1\n'
                     'wave_speed = 500\n')
    for i in range(n // 2 + 1, n + 1):
        lines.append(f'[[termination]]\nnode = "n{i}"\nkind = "resistance"\nresistance = 1e5\n')
    lines.append('[source]\nnode = "root"\nkind = "flow"\n')
    return "".join(lines)


@contextmanager
def standard_library_reader():
    """``tomllib`` as the reader of :mod:`lineanalog.io.toml_reader`, as where ``tomli`` is not installed."""
    saved = toml_reader.reader, toml_reader.DECODE_ERRORS
    toml_reader.reader, toml_reader.DECODE_ERRORS = tomllib, (tomllib.TOMLDecodeError,)
    try:
        yield
    finally:
        toml_reader.reader, toml_reader.DECODE_ERRORS = saved


def row(name: str, text: str, read, repeats: int) -> dict:
    """The columns for one netlist: ``read()`` reads it from its file (or text) to a Network."""
    document = tomllib.loads(text)
    network = read()
    f_max = float(np.max(network.frequencies))
    result = {"netlist": name, "vessels": len(network.vessels)}
    result["file"] = median_cpu(lambda: build_circuit(read(), warn_cutoff=False), repeats)
    result["toml"] = median_cpu(lambda: toml_reader.loads(text), repeats)
    result["tomllib"] = median_cpu(lambda: tomllib.loads(text), repeats)
    with standard_library_reader():
        result["file_tomllib"] = median_cpu(lambda: build_circuit(read(), warn_cutoff=False), repeats)
    result["read"] = median_cpu(lambda: parse_document(document, network.origin), repeats)
    result["counts"] = median_cpu(lambda: cell_counts(network, f_max), repeats)
    result["build"] = median_cpu(lambda: build_circuit(network, warn_cutoff=False), repeats)
    result["cells"] = build_circuit(network, warn_cutoff=False).n_cells
    with quadrature_only():
        result["quadrature"] = median_cpu(lambda: build_circuit(network, warn_cutoff=False), repeats)
    return result


def bundled_row(path: Path, repeats: int) -> dict:
    return row(str(path.relative_to(ROOT / "netlists")), path.read_text(), lambda: read_netlist(path), repeats)


def _print(r: dict) -> None:
    print(f"{r['netlist']:52s} {r['vessels']:7d} {r['cells']:6d} {1e3 * r['file']:7.2f} {1e3 * r['toml']:7.2f} "
          f"({100 * r['toml'] / r['file']:3.0f}%) {1e3 * r['tomllib']:7.2f} (x{r['tomllib'] / r['toml']:.1f}) "
          f"{1e3 * r['file_tomllib']:7.2f} {1e3 * r['read']:7.2f} {1e3 * r['counts']:7.2f} "
          f"{1e3 * r['build']:7.2f} {1e3 * r['quadrature']:8.2f} (x{r['quadrature'] / r['build']:.1f})")


_ONE_CHECKOUT = """
import sys, time
sys.path[:0] = [sys.argv[1], sys.argv[1] + "/benchmarks"]
from build_speed import synthetic_tree
from lineanalog.circuit.cells import build_circuit
from lineanalog.io.netlist import parse_netlist
text = synthetic_tree(100)
times = []
for _ in range(520):
    start = time.process_time()
    build_circuit(parse_netlist(text), warn_cutoff=False)
    times.append(time.process_time() - start)
times = sorted(times[20:])
print(times[len(times) // 2], times[len(times) // 4])
"""


def against(other: Path, rounds: int) -> None:
    """The 100-vessel file → circuit path of this checkout and of ``other``, in turns (module docstring)."""
    checkouts = {"this checkout": ROOT, str(other): other.resolve()}
    medians: dict = {name: [] for name in checkouts}
    print(f"load average {load()}; the 100-vessel tree, build_circuit(parse_netlist(text)), CPU ms per round "
          "(median, lower quartile of 500 runs)")
    for k in range(rounds):
        for name, path in checkouts.items():
            done = subprocess.run([sys.executable, "-c", _ONE_CHECKOUT, str(path)], capture_output=True, text=True,
                                  check=True, cwd=path)
            median, quartile = (1e3 * float(x) for x in done.stdout.split())
            medians[name].append(median)
            print(f"round {k + 1}  {name:32s} {median:6.3f} {quartile:6.3f}")
    for name, values in medians.items():
        print(f"{name:40s} median of the rounds' medians {statistics.median(values):6.3f} ms "
              f"(least {min(values):.3f})")
    print(f"load average {load()}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21)
    parser.add_argument("--sizes", type=int, nargs="*", default=[1000, 2000, 4000, 8000])
    parser.add_argument("--against", type=Path, help="another checkout: its 100-vessel path and this one's in turns")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)
    if args.against:
        against(args.against, args.rounds)
        return 0
    print(f"load average {load()}; CPU time, medians of {args.repeats} runs, ms; reader "
          f"{toml_reader.reader.__name__} {getattr(toml_reader.reader, '__version__', '')}")
    print(f"{'netlist':52s} {'vessels':>7s} {'cells':>6s} {'file':>7s} {'toml':>7s} {'':6s} {'tomllib':>7s} "
          f"{'':6s} {'file(tl)':>8s} {'read':>7s} {'counts':>7s} {'build':>7s} {'quadrature':>15s}")
    for path in sorted((ROOT / "netlists").rglob("*.toml")):
        _print(bundled_row(path, args.repeats))
    text = synthetic_tree(100)
    _print(row("synthetic tree, 100 vessels", text, lambda: parse_netlist(text), 5 * args.repeats))
    if args.sizes:
        print(f"\n{'vessels':>7s} {'parse_netlist s':>16s} {'build s':>8s}   (synthetic binary trees, once each, wall)")
        for n in args.sizes:
            text = synthetic_tree(n)
            start = time.perf_counter()
            network = parse_netlist(text)
            parsed = time.perf_counter()
            build_circuit(network)
            built = time.perf_counter()
            print(f"{n:7d} {parsed - start:16.3f} {built - parsed:8.3f}")
    print(f"load average {load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
