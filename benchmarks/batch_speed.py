"""Many variants of the 55-artery tree: the batch path (lineanalog.study.batch) against a solve per variant.

The variants are a Latin hypercube over four factors (``--case stiffness``, the default: aortic stiffness ×0.5–2,
leg wave speed ×0.8–1.25, terminal R2 ×0.7–1.4, terminal compliance ×0.5–2; ``--case geometry``: aortic area
×0.7–1.4, every vessel's length ×0.8–1.25, blood viscosity ×0.8–1.25, terminal R2 ×0.7–1.4; ``--case length``:
every vessel's length ×0.8–1.25 with the first case's aortic stiffness, R2 and compliance), at the bundled
inflow's mean and first ``--harmonics`` harmonics, with the input impedance and the pressure at ten sites (the root
and nine points along the tree) asked for.

- ``batch``: :func:`lineanalog.study.batch.solve_variants` on ``--sizes`` variants, build and solve: the shared cell
  counts (the tolerance rule's for each vessel's smallest factor), one base circuit, the variants' compliances and
  Windkessel admittances as arrays, one compiled call per chunk of variants; wall time and time per variant;
- ``networks``: :func:`lineanalog.study.batch.solve_networks` on the first ``--networks`` variants as networks (a
  Python build per network with the shared counts, the solves batched): what the PWDB cohort's route costs per
  network today;
- ``per-variant``: what a study did before, on the first ``--baseline`` variants, in the same process: per variant
  :func:`~lineanalog.study.parameters.apply_parameters`, then ``lineanalog.solve(network, f, outputs=sites)`` (its
  own counts and circuit).

The load average (``os.getloadavg``) is printed beside every number: this host's two vCPUs are shared.  Beside
the wall time the process's CPU time (both threads) is printed: under load the wall time counts the other jobs'
time slices too, the CPU time only this process's work (its caches are still shared).

    python benchmarks/batch_speed.py
    python benchmarks/batch_speed.py --sizes 100 1000 10000 --baseline 300 --json numbers.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path[:0] = [os.path.dirname(os.path.dirname(os.path.abspath(__file__)))]  # this checkout's package first

import lineanalog  # noqa: E402
from lineanalog.io.waveforms import bundled_inflow  # noqa: E402
from lineanalog.study.batch import solve_networks, solve_variants  # noqa: E402
from lineanalog.study.parameters import Parameter, apply_parameters, resolve  # noqa: E402

STIFFNESS = [Parameter("aorta", ("vessel.*[Aa]ort*.stiffness",), low=0.5, high=2.0),
              Parameter("legs", ("vessel.*Iliac*.wave_speed", "vessel.*Femoral*.wave_speed",
                                 "vessel.*Tibial*.wave_speed"), low=0.8, high=1.25),
              Parameter("r2", ("termination.*.r2",), low=0.7, high=1.4, apply="factor"),
              Parameter("compliance", ("termination.*.compliance",), low=0.5, high=2.0, apply="factor")]
# (until 2026-12-24 the two termination parameters had no apply="factor": a termination field's default is a
# value, so the variants had R2 of 0.7-1.4 Pa s/m3 and compliances of 0.5-2 m3/Pa, not factors)
GEOMETRY = [Parameter("aorta", ("vessel.*[Aa]ort*.area",), low=0.7, high=1.4),
            Parameter("height", ("vessel.*.length",), low=0.8, high=1.25, apply="factor"),
            Parameter("viscosity", ("blood.viscosity",), low=0.8, high=1.25, apply="factor"),
            Parameter("r2", ("termination.*.r2",), low=0.7, high=1.4, apply="factor")]
"""``--case geometry``: the aortic segments' area, every vessel's length and the blood's viscosity (every cell of
every variant its own: the Womersley factor at each variant's areas and viscosity), and terminal R2."""
LENGTH = [Parameter("height", ("vessel.*.length",), low=0.8, high=1.25, apply="factor"),
          STIFFNESS[0], STIFFNESS[2], STIFFNESS[3]]
"""``--case length``: every vessel's length with the stiffness and Windkessel factors (a stretch scales each
cell's values: no Womersley factor evaluated anew)."""
CASES = {"stiffness": STIFFNESS, "geometry": GEOMETRY, "length": LENGTH}
PARAMETERS = STIFFNESS


def load() -> str:
    return "load {:.1f} {:.1f} {:.1f}".format(*os.getloadavg())


def record(numbers, path, n, seconds, cpu, before, **extra):
    row = {"path": path, "variants": n, "seconds": seconds, "per_variant_ms": 1e3 * seconds / n,
           "cpu_per_variant_ms": 1e3 * cpu / n, "load_before": before, "load_after": load(), **extra}
    numbers["rows"].append(row)
    print(f"{path:12s} {n:6d} variants  {seconds:8.2f} s  {row['per_variant_ms']:7.2f} ms/variant  "
          f"(cpu {row['cpu_per_variant_ms']:6.2f} ms/variant)  {before} -> {row['load_after']}", flush=True)


def setup(harmonics: int):
    net = lineanalog.examples.load("stergiopulos1992-55")
    t, _ = bundled_inflow()
    period = float(t[-1] - t[0])
    f = np.arange(harmonics + 1) / period
    vessels = [v for v in net.vessels]
    picks = np.linspace(0, len(vessels) - 1, 9).astype(int)
    sites = ["root"] + [(vessels[i].name, 0.5 * vessels[i].length) for i in picks]
    targets = {p.name: resolve(p, net) for p in PARAMETERS}
    return net, f, sites, targets


def variants(n: int, seed: int = 1) -> np.ndarray:
    from scipy.stats import qmc

    u = qmc.LatinHypercube(d=len(PARAMETERS), seed=seed).random(n)
    low = np.log([p.low for p in PARAMETERS])
    high = np.log([p.high for p in PARAMETERS])
    return np.exp(low + u * (high - low))


def assignments(values, targets):
    return [(p.name, values[:, j], targets[p.name]) for j, p in enumerate(PARAMETERS)]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10000])
    parser.add_argument("--baseline", type=int, default=200, help="variants solved one by one")
    parser.add_argument("--networks", type=int, default=100, help="variants through solve_networks")
    parser.add_argument("--harmonics", type=int, default=50)
    parser.add_argument("--sites", type=int, default=10, help="pressure sites (the root first; 0: Z_in only)")
    parser.add_argument("--case", choices=sorted(CASES), default="stiffness",
                        help="stiffness and Windkessel factors, or areas, lengths and viscosity (GEOMETRY)")
    parser.add_argument("--json", help="also write the numbers here")
    args = parser.parse_args(argv)
    global PARAMETERS
    PARAMETERS = CASES[args.case]
    net, f, sites, targets = setup(args.harmonics)
    sites = sites[:args.sites]
    largest = max(args.sizes + [args.baseline, args.networks])
    values = variants(largest)
    warm = solve_variants(net, assignments(values[:2], targets), f, sites=sites)  # compiles or loads the kernels
    out = warm
    print(f"55-artery tree, case {args.case}, {f.size} frequencies (0 to {f.max():.4g} Hz), {len(sites)} sites; "
          f"{int(warm.counts.sum())} cells at the factors of the first 2 variants")
    numbers = {"case": args.case, "frequencies": int(f.size), "sites": len(sites), "rows": []}
    for n in args.sizes:
        before = load()
        start, cpu = time.perf_counter(), time.process_time()
        out = solve_variants(net, assignments(values[:n], targets), f, sites=sites)
        seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
        record(numbers, "batch", n, seconds, cpu, before, cells=int(out.counts.sum()), failed=len(out.failed))
    shared = out.counts  # the counts of the largest batch: its variants include every one below
    n = args.networks
    if n:
        nets = [apply_parameters(net, None, [(name, v[k], t) for name, v, t in assignments(values[:n], targets)])[0]
                for k in range(n)]
        before = load()
        start, cpu = time.perf_counter(), time.process_time()
        out = solve_networks(nets, f, sites=sites, shared_cells=shared)
        seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
        record(numbers, "networks", n, seconds, cpu, before, cells=int(out.counts.sum()))
    n = args.baseline
    if n:
        from lineanalog.frequency.solver import solve

        solve_sites = out.sites if args.networks else warm.sites
        before = load()
        start, cpu = time.perf_counter(), time.process_time()
        for k in range(n):
            variant, _ = apply_parameters(net, None, [(p.name, float(values[k, j]), targets[p.name])
                                                      for j, p in enumerate(PARAMETERS)])
            probes = solve(variant, f, outputs=solve_sites or "input")
            probes.input_impedance()
        seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
        record(numbers, "per-variant", n, seconds, cpu, before)
    if args.json:
        with open(args.json, "w") as stream:
            json.dump(numbers, stream, indent=1)


if __name__ == "__main__":
    main()
