"""Reading big netlists: the growth of every step from the text to the circuit as the tree doubles (issue 24).

For each ``--sizes`` synthetic binary tree (``build_speed.synthetic_tree``: uniform vessels of 2 cells, resistive
ends, every value a bare CGS number), in one process, the median of ``--repeats`` runs of

- ``toml``: the decoding of the text by lineanalog's reader (:mod:`lineanalog.io.toml_reader`: ``tomli``,
  compiled, where installed);
- ``tomllib``: the same by the standard library's pure-Python ``tomllib`` (the reader without ``tomli``);
- ``read``: :func:`lineanalog.io.netlist.parse_document` of the decoded document (keys, units, profiles, checks,
  the network's topology checks);
- ``parse``: :func:`lineanalog.io.netlist.parse_netlist`, the two together as a user calls them (with the
  collector paused: see :mod:`lineanalog._collector`);
- ``build``: :func:`lineanalog.circuit.cells.build_circuit` of the network;

and the ratio of each to the row before (2.0 is linear for a doubling): CPU time (``time.process_time``), which
other processes on a shared machine inflate far less than the wall clock.  Then ``lineanalog check`` on the
``--check`` size's file, end to end in a fresh process (imports, read, cell counts, build, a 0 Hz solve), once.

    python benchmarks/parse_speed.py
    python benchmarks/parse_speed.py --sizes 5000 10000 20000 40000 --repeats 3 --check 10000
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

sys.path[:0] = [os.path.dirname(os.path.dirname(os.path.abspath(__file__))), os.path.dirname(os.path.abspath(__file__))]

from _common import median_cpu  # noqa: E402
from build_speed import synthetic_tree  # noqa: E402

from lineanalog.circuit.cells import build_circuit  # noqa: E402
from lineanalog.io import toml_reader  # noqa: E402
from lineanalog.io.netlist import parse_document, parse_netlist  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def row(n: int, repeats: int) -> dict:
    text = synthetic_tree(n)
    document = tomllib.loads(text)
    network = parse_netlist(text)
    return {"vessels": n, "megabytes": len(text.encode()) / 1e6,
            "toml": median_cpu(lambda: toml_reader.loads(text), repeats),
            "tomllib": median_cpu(lambda: tomllib.loads(text), repeats),
            "read": median_cpu(lambda: parse_document(document), repeats),
            "parse": median_cpu(lambda: parse_netlist(text), repeats),
            "build": median_cpu(lambda: build_circuit(network), repeats)}


def check_end_to_end(n: int) -> tuple[float, int, str]:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"tree-{n}.toml"
        path.write_text(synthetic_tree(n))
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "lineanalog", "check", str(path)], cwd=ROOT,
                              capture_output=True, text=True)
        seconds = time.perf_counter() - start
    return seconds, done.returncode, (done.stdout + done.stderr).strip().splitlines()[-1]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="*", default=[5000, 10000, 20000, 40000])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--check", type=int, default=10000, help="the size `lineanalog check` runs on (0: none)")
    args = parser.parse_args(argv)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; CPU time, medians of {args.repeats} runs, s "
          "(x: over the row before)")
    print(f"reader {toml_reader.reader.__name__}")
    print(f"{'vessels':>7s} {'MB':>5s} {'toml':>13s} {'tomllib':>13s} {'read':>13s} {'parse':>13s} {'build':>13s}")
    previous = None
    for n in args.sizes:
        r = row(n, args.repeats)
        cells = [f"{r[k]:6.3f}" + (f" (x{r[k] / previous[k]:.1f})" if previous else " " * 7)
                 for k in ("toml", "tomllib", "read", "parse", "build")]
        print(f"{n:7d} {r['megabytes']:5.1f} " + " ".join(cells))
        previous = r
    if args.check:
        seconds, status, last = check_end_to_end(args.check)
        print(f"\nlineanalog check, {args.check} vessels, end to end: {seconds:.2f} s (exit {status}: {last})")
    print(f"load average after {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
