"""``lineanalog compile``: compile the numerical kernels for this machine once, ahead of the runs that use them.

numba compiles lineanalog's kernels on their first use and caches them (:func:`lineanalog.compiled.numba_cache_dir`
says where); until then a run either waits tens of seconds for the compile or, if small, takes the slower numpy
path (:data:`lineanalog.compiled.COLD_SECONDS`).  This command runs small solves of every kind through the compiled
paths — trees (input impedance only, chosen sites, every node, one long block split over two threads), Womersley
trees (the tabulated kernels and the fused ones: input only, every node, chosen sites), networks with loops, the
batch of networks, Womersley's φ and the transient's step loop — so that numba compiles and caches each kernel
with the one signature the solves use (``tests/frequency/test_kernel_specialisations.py``), then writes the stamps
of every kind of solve (:data:`lineanalog.compiled.KINDS`, :func:`lineanalog.compiled.mark_built`) once numba has
them all in its cache.  Once they are there it says so without importing numba.  Runs write the stamps of the
kinds they compiled themselves (:func:`lineanalog.compiled.kind_done`).
"""

from __future__ import annotations

import io
import os
import sys
import time
import warnings

import numpy as np


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "compile", help="compile the numerical kernels for this machine (once after installing or upgrading)",
        description="Compile lineanalog's numerical kernels (numba) for this machine and keep them in numba's cache "
                    "(NUMBA_CACHE_DIR, else __pycache__ beside the package, else the user's cache folder), so that "
                    "no later run waits for the compile or takes the slower numpy path for want of it.  Optional: "
                    "runs compile what they need themselves.  Says so at once when they are up to date.")
    parser.add_argument("--jobs", type=int, default=2, choices=(1, 2),
                        help="processes to compile on (default 2: the tree kernels on one, the others on the second)")
    parser.set_defaults(handler=run)


def run(args) -> int:
    from lineanalog import compiled

    if not compiled.numba_allowed():
        print("lineanalog compile: LINEANALOG_NO_NUMBA is set: lineanalog uses its numpy paths, nothing to compile")
        return 0
    if not compiled._installed("numba"):
        print("lineanalog compile: numba is not installed (pip install numba): lineanalog uses its numpy paths, "
              "nothing to compile", file=sys.stderr)
        return 1
    if compiled.kernels_built(*compiled.KINDS):
        print("lineanalog: the compiled kernels are up to date (numba's cache: "
              f"{', '.join(_folders(compiled))})")
        return 0
    jobs = max(1, min(args.jobs, 2))
    start, cpu = time.perf_counter(), time.process_time()
    print("lineanalog: compiling the numerical kernels for this machine into numba's cache "
          f"({', '.join(_folders(compiled))}); {compiled.COMPILE_TIME}{', on two processes' if jobs > 1 else ''} ...",
          flush=True)
    if jobs == 1:
        cached = _compile(_FIRST + _SECOND, echo=True)[-1] == "cached"
        other_cpu = 0.0
    else:
        import concurrent.futures
        import multiprocessing

        # the two halves share no kernel but the small ones of every solve (flow samples, Windkessel admittances):
        # each process compiles its own, and numba writes each cache entry whole (a file renamed into place)
        with concurrent.futures.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
            second = pool.submit(_compile, _SECOND)
            cached = _compile(_FIRST, echo=True)[-1] == "cached"
            lines = second.result()
        for line in lines[:-2]:
            print(line)
        other_cpu = float(lines[-2])
        cached = cached and lines[-1] == "cached"
    if not cached:
        print("lineanalog compile: numba did not keep every kernel in its cache (a cache folder it cannot write?): "
              "runs compile them again, and small ones take the numpy path", file=sys.stderr)
        return 1
    for kind in compiled.KINDS:
        compiled.mark_built(kind)
    print(f"lineanalog: done in {time.perf_counter() - start:.1f} s "
          f"({time.process_time() - cpu + other_cpu:.1f} s CPU); runs load them from the cache from now on")
    return 0


def _compile(steps, echo=False) -> list:
    """Run ``steps`` (pairs of a description and a function), counting the kernels numba compiles for each; the
    lines saying so, printed as they come with ``echo``, then the CPU seconds of it all, and last "cached" where
    numba has every kernel it compiled in its cache (:func:`lineanalog.compiled._kernels_cached`), else "missing"."""
    import numba  # noqa: F401  (loaded, so that every compiled path is taken, whatever its size)

    from lineanalog import compiled

    compiled.announce_compilation(io.StringIO())  # the compiles counted here and told below, not by the notices
    lines, cpu = [], time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the small solves' own warnings (cells below a cutoff ...) are not the user's
        for what, step in steps:
            kernels, seconds, wall = compiled._ANNOUNCE["kernels"], time.process_time(), time.perf_counter()
            step()
            made = compiled._ANNOUNCE["kernels"] - kernels
            state = f"{made} kernels compiled" if made else "loaded from the cache"
            lines.append(f"  {what}: {state} in {time.perf_counter() - wall:.1f} s "
                         f"({time.process_time() - seconds:.1f} s CPU)")
            if echo:
                print(lines[-1], flush=True)
    return lines + [f"{time.process_time() - cpu}", "cached" if compiled._kernels_cached() else "missing"]


def _folders(compiled) -> list:
    folders = [compiled.numba_cache_dir(os.path.join(compiled._ROOT, *folder.split("/")))
               for _, folder, _ in compiled.FAMILIES.values()]
    return list(dict.fromkeys(folder or "where numba is told" for folder in folders))


def _bessel() -> None:
    from lineanalog.physics import bessel_ratio, losses  # noqa: F401  (numba loaded: the compiled φ is taken)

    # α from below 1 to beyond 128: the series, the fitted middle (compiled), the asymptote
    omega = 2.0 * np.pi * np.geomspace(0.01, 1e4, 64)
    area = np.full(omega.size, 3e-4)
    losses.womersley_viscous_factor(area, omega, 1050.0, 3.5e-3)
    losses.womersley_series_impedance_per_length(area, omega, 1050.0, 3.5e-3)


def _trees() -> None:
    import lineanalog
    from lineanalog.circuit.analogue import with_cells
    from lineanalog.frequency.kernels import SPLIT_POSITIONS

    # an affine tree (the kernels' specialisation without tabulated steps, TreePlan.affine) and one with a
    # tabulated correction (the general one): the bifurcation, and the same with a lumped R between two nodes
    for name in ("bifurcation", "bifurcation-lumped-load"):
        network = lineanalog.examples.load(name)
        f = np.linspace(0.0, 20.0, 40)
        lineanalog.solve(network, f, outputs="input", backend="compiled")
        lineanalog.solve(network, f, outputs=["left-end", ("right", 0.01)], backend="compiled")
        lineanalog.solve(network, f, backend="compiled")
        # one block of frequencies over more positions than SPLIT_POSITIONS: the back substitution on two threads
        lineanalog.solve(with_cells(network, SPLIT_POSITIONS // 2 + 1), [0.0, 1.0, 5.0, 10.0], backend="compiled")


def _womersley() -> None:
    import lineanalog

    tree = lineanalog.examples.load("stergiopulos1992-55")
    f = np.linspace(0.0, 20.0, 40)
    # one block of frequencies: the tabulated corrections (φ summed into the table, the tree kernels' table form)
    lineanalog.solve(tree, f[:16], backend="compiled")
    # more than one block: the fused kernels, every node, input only, chosen sites
    lineanalog.solve(tree, f, backend="compiled")
    lineanalog.solve(tree, f, outputs="input", backend="compiled")
    lineanalog.solve(tree, f, outputs=[tree.source.node], backend="compiled")
    lineanalog.solve(tree, f, outputs=[next(iter(tree.terminations))], backend="compiled")


def _loops() -> None:
    import lineanalog

    for name in ("circle-of-willis", "pwdb-baseline"):
        network = lineanalog.examples.load(name)
        f = np.linspace(0.0, 20.0, 20)
        lineanalog.solve(network, f, backend="compiled")
        lineanalog.solve(network, f, outputs="input", backend="compiled")


def _batch() -> None:
    import lineanalog
    from lineanalog.study.batch import solve_networks

    network = lineanalog.examples.load("bifurcation")
    solve_networks([network, network], np.linspace(0.0, 20.0, 20), sites=["root"])


def _time() -> None:
    import lineanalog
    from lineanalog.time import stepping  # noqa: F401  (numba loaded: the compiled step loop is taken)
    from lineanalog.time.transient import Ramp, simulate

    simulate(lineanalog.examples.load("uniform-matched"), Ramp(1e-6, rise_time=0.01), t_end=0.02)


# the two halves, on two processes: the tree kernels, which the Womersley trees and the batches call inside theirs
# (one process, so that each is compiled once), and the rest
_FIRST = (("trees", _trees), ("Womersley trees", _womersley), ("batches of networks", _batch))
_SECOND = (("Womersley's φ", _bessel), ("networks with loops", _loops), ("time-domain stepping", _time))
