"""Womersley's losses against the same circuit without them: the ratio of the two solves, and where it goes.

Run from the repository root:  ``python benchmarks/womersley_speed.py``  (``--help`` for the options).  In one
process, for each bundled network with Womersley losses, it builds the network as bundled and its lossless form
``name:none`` (every vessel's viscous loss removed) with the same cells (the bundled netlist's cell counts at its
highest frequency, :func:`lineanalog.circuit.cells.cell_counts`; with ``--cells N`` every network re-discretised
to about N cells of one length first, as ``bundled_speed.py --cells`` does, default 1000), and times
:func:`lineanalog.solve` of both at F = 81 and 1000 frequencies, every node and ``outputs="input"``: medians of
``--repeats`` solves in ``--rounds`` rounds that interleave all the cases, the median of the rounds kept, in wall
clock and in the process's CPU time (both threads; on a loaded machine the steadier of the two).  It prints
Womersley ÷ lossless per case, the issue's target being ≤ 2; every node and input only both as solved (on trees
the corrections formed inside the compiled kernels from φ per area and block,
:mod:`lineanalog.frequency.kernels.womersley`) and by the tabulated path (``compiled_tree.FUSED_WOMERSLEY =
False``).

For tree circuits it then takes the tabulated path's Womersley input-only solve apart, one thread's CPU time, best
of ``--repeats``: φ and
the sum Σ R_k φ into the branch corrections (:func:`lineanalog.physics.bessel_ratio.add_viscous_corrections`),
φ alone, and the compiled elimination given the finished tables
(:func:`lineanalog.frequency.kernels.tree_solve`), beside the same elimination of the lossless form, so that the
floor left by the kernel's reading of a table is visible apart from the cost of φ; and the fused input-only kernel
(φ per area and block of lanes, the sums Σ R_k φ inside the sweep) on one thread, everything it reads made first,
and its φ alone (every area at every whole block of lanes, as the kernel makes them; ns a value).

The frequencies run from 0 Hz to the netlist's highest on trees; on a network with loops from f_max/F, because
a lossless loop's steady flow is indeterminate at 0 Hz (the solver names it).  The load average is printed
before and after.
"""

from __future__ import annotations

import argparse

import numpy as np
from _common import (  # first: it puts this checkout's package first on sys.path
    best_time,
    circuit_of,
    finish,
    interleaved_rounds,
    load_kernels,
    median_cpu,
    median_time,
    network_form,
    print_load_before,
    public,
    warm,
)

import lineanalog
from lineanalog.circuit.cells import cell_counts
from lineanalog.frequency import compiled_tree

load_kernels()

NETWORKS = ("stergiopulos1992-55", "circle-of-willis", "matthys2007-37", "boileau2015-upper-thoracic-aorta",
            "boileau2015-aortic-bifurcation")


def kernel_time(circuit, f, repeats: int) -> tuple[float, object]:
    """One thread's time of the compiled elimination (input only) given the circuit's finished tables."""
    from lineanalog.frequency import kernels
    from lineanalog.frequency.compiled_tree import _plan_tables, tree_plan

    omega = 2.0 * np.pi * f
    plan = tree_plan(circuit)
    xz, xy, _, boundary = _plan_tables(circuit, plan, f, omega)
    xz = xz.copy()  # the kept buffer is reused by later calls
    root = np.ascontiguousarray(boundary.pressure if boundary.root_mode == 1 else boundary.injection)
    source = np.ascontiguousarray(boundary.source_admittance)
    zin = np.empty(f.size, dtype=complex)
    none = np.empty((f.size, 0), dtype=complex)
    return best_time(lambda: kernels.tree_solve(plan, omega, xz, xy, boundary.root_mode, root, source, none, none,
                                                zin, full=False, threads=1), repeats), plan


def fused_time(circuit, f, repeats: int) -> float:
    """One thread's time of the fused input-only kernel (:mod:`lineanalog.frequency.kernels.womersley`: φ per area
    and block, the sums in the sweep), everything it reads made beforehand."""
    from lineanalog.frequency.compiled_tree import _plan_tables, fused_viscous_arguments, tree_plan
    from lineanalog.frequency.kernels import womersley

    omega = 2.0 * np.pi * f
    plan = tree_plan(circuit)
    _, xy, _, boundary = _plan_tables(circuit, plan, f, omega, viscous=False)
    root = np.ascontiguousarray(boundary.pressure if boundary.root_mode == 1 else boundary.injection)
    source = np.ascontiguousarray(boundary.source_admittance)
    viscous = fused_viscous_arguments(plan, omega)
    zin = np.empty(f.size, dtype=complex)
    none = np.empty((f.size, 0), dtype=complex)
    return best_time(lambda: womersley.womersley_input_solve(plan, omega, viscous, xy, boundary.root_mode, root,
                                                             source, none, zin, threads=1), repeats)


def block_factors_time(circuit, f, repeats: int) -> float:
    """One thread's time of φ alone as the fused kernel makes it (``kernels.womersley._block_factors``: every
    distinct area at each block of lanes, in runs of one Chebyshev piece), for every whole block of ``f``."""
    import numba as nb

    from lineanalog.frequency.compiled_tree import fused_viscous_arguments, tree_plan
    from lineanalog.frequency.kernels import LANES, womersley

    @nb.njit(nogil=True)
    def every_block(nf, speed, sign, radius, blood, coefficients, real, imaginary):
        fi = np.empty(LANES, np.int64)
        phi = np.empty((2, radius.size * LANES))
        alpha = np.empty(radius.size * LANES)
        speeds = np.empty((speed.shape[1], LANES))
        flip = np.empty(LANES)
        ordered = np.empty(speed.shape[1], np.bool_)
        runs = np.empty((radius.size * LANES + 1, 3), np.int64)
        lane_r = np.empty(radius.size * LANES)
        lane_i = np.empty(radius.size * LANES)
        for f0 in range(0, nf - LANES + 1, LANES):
            for i in range(LANES):
                fi[i] = f0 + i
            womersley._block_factors(fi, speed, sign, radius, blood, coefficients, real, imaginary, phi[0], phi[1],
                                     alpha, speeds, flip, ordered, runs, lane_r, lane_i)

    viscous = fused_viscous_arguments(tree_plan(circuit), 2.0 * np.pi * f)
    radius, blood, _, _, _, coefficients, real, imaginary, speed, sign = viscous
    args = (f.size, speed, sign, radius, blood, coefficients, real, imaginary)
    every_block(*args)  # compiled here, not timed
    return best_time(lambda: every_block(*args), repeats)


def parts(circuit, lossless, f, repeats: int) -> dict:
    """One thread's time of the pieces of an input-only solve of the tree ``circuit`` (see the module docstring)."""
    from lineanalog.physics import bessel_ratio

    omega = 2.0 * np.pi * f
    out = {}
    out["kernel_womersley_s"], plan = kernel_time(circuit, f, repeats)
    out["kernel_lossless_s"], _ = kernel_time(lossless, f, repeats)
    out["kernel_fused_s"] = fused_time(circuit, f, repeats)
    out["block_factors_s"] = block_factors_time(circuit, f, repeats)
    matrix = plan.z_womersley
    table = np.empty((f.size, matrix.shape[0]), dtype=complex)
    out.update(columns=int(matrix.shape[0]), terms=int(matrix.nnz), areas=int(matrix.shape[1]))
    with_threads = bessel_ratio.PARALLEL_MIN
    bessel_ratio.PARALLEL_MIN = 1 << 62  # one thread
    try:
        out["phi_and_sum_s"] = best_time(lambda: bessel_ratio.add_viscous_corrections(
            omega, plan.womersley_groups, matrix, table, assign=True), repeats)
        out["phi_s"] = best_time(lambda: bessel_ratio.add_viscous_corrections(  # an empty map: φ alone
            omega, plan.womersley_groups, matrix[:0], table[:, :0], assign=True), repeats)
    finally:
        bessel_ratio.PARALLEL_MIN = with_threads
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--networks", nargs="*", default=list(NETWORKS))
    parser.add_argument("--frequencies", nargs="*", type=int, default=[81, 1000])
    parser.add_argument("--cells", type=int, default=1000, help="re-discretise to about this many cells of one "
                        "length (0: as bundled, the tolerance rule at the netlist's highest frequency)")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--no-parts", action="store_true", help="the ratios only")
    parser.add_argument("--json", help="also write the numbers here")
    args = parser.parse_args(argv)
    print_load_before()
    cells = args.cells or None
    cases = []
    for name in args.networks:
        bundled = network_form(name, cells)
        if not any(v.viscous == "womersley" for v in bundled.vessels):
            print(f"{name}: no Womersley vessels, left out", flush=True)
            continue
        f_max = float(np.max(bundled.frequencies))
        counts = cell_counts(bundled, f_max)
        circuits = {}
        for form in ("womersley", "lossless"):
            network = bundled if form == "womersley" else network_form(name + ":none", cells)
            circuits[form] = (network, circuit_of(network, f_max, counts))
        circuit = circuits["womersley"][1]
        for count in args.frequencies:
            start = 0.0 if circuit.is_tree else f_max / count
            f = np.linspace(start, f_max, count)
            for network, c in circuits.values():
                warm(network, f, c)
            cases.append(dict(network=name, nodes=circuit.n_nodes, cells=circuit.n_cells, frequencies=count,
                              loops=circuit.n_branches - circuit.n_nodes + 1, _f=f, _forms=circuits))
    # "tabulated", "all_tabulated": input only and every node by the tabulated path (Womersley's corrections formed
    # before the solve), for comparison
    columns = {"all": {}, "input": dict(outputs="input"), "tabulated": dict(outputs="input"), "all_tabulated": {}}

    def timings(case):
        for form, (network, c) in case["_forms"].items():
            for key, options in columns.items():
                fused = not key.endswith("tabulated")

                def one(n=network, c=c, o=options, f=case["_f"], fused=fused):
                    compiled_tree.FUSED_WOMERSLEY = fused
                    return lineanalog.solve(n, f=f, circuit=c, **o)

                yield (form, key, "wall"), lambda one=one: median_time(one, args.repeats)
                yield (form, key, "cpu"), lambda one=one: median_cpu(one, args.repeats)

    rounds = interleaved_rounds(cases, timings, args.rounds)
    rows = []
    for case, times in zip(cases, rounds):
        row = public(case)
        for form in ("womersley", "lossless"):
            for key in columns:
                row[f"{form}_{key}_s"] = float(np.median(times[form, key, "wall"]))
                row[f"{form}_{key}_cpu_s"] = float(np.median(times[form, key, "cpu"]))
        for key in columns:
            row[f"ratio_{key}"] = row[f"womersley_{key}_s"] / row[f"lossless_{key}_s"]
            row[f"ratio_{key}_cpu"] = row[f"womersley_{key}_cpu_s"] / row[f"lossless_{key}_cpu_s"]
        all_tabulated = row["womersley_all_tabulated_s"] / row["lossless_all_s"]
        all_tabulated_cpu = row["womersley_all_tabulated_cpu_s"] / row["lossless_all_cpu_s"]
        print(f"{row['network']:34s} N={row['nodes']:5d} loops={row['loops']} F={row['frequencies']:4d}  "
              f"all nodes {1e3 * row['womersley_all_s']:8.2f} / {1e3 * row['lossless_all_s']:7.2f} ms "
              f"x{row['ratio_all']:.2f} (tabulated x{all_tabulated:.2f})   "
              f"input {1e3 * row['womersley_input_s']:7.2f} / "
              f"{1e3 * row['lossless_input_s']:6.2f} ms x{row['ratio_input']:.2f} (tabulated "
              f"x{row['womersley_tabulated_s'] / row['lossless_input_s']:.2f})   "
              f"(CPU time: x{row['ratio_all_cpu']:.2f} (tabulated x{all_tabulated_cpu:.2f}), "
              f"x{row['ratio_input_cpu']:.2f}, tabulated "
              f"x{row['womersley_tabulated_cpu_s'] / row['lossless_input_cpu_s']:.2f})", flush=True)
        circuit = case["_forms"]["womersley"][1]
        if not args.no_parts and circuit.is_tree:
            row.update(parts(circuit, case["_forms"]["lossless"][1], case["_f"], args.repeats))
            values = row["areas"] * (row["frequencies"] // 16 * 16)  # φ of every area at every whole block
            print(f"    one thread, input only: phi + sum {1e3 * row['phi_and_sum_s']:.2f} ms (phi alone "
                  f"{1e3 * row['phi_s']:.2f}; {row['areas']} areas, {row['columns']} columns, {row['terms']} "
                  f"terms), kernel {1e3 * row['kernel_womersley_s']:.2f} ms against "
                  f"{1e3 * row['kernel_lossless_s']:.2f} lossless; fused kernel {1e3 * row['kernel_fused_s']:.2f} ms "
                  f"(x{row['kernel_fused_s'] / row['kernel_lossless_s']:.2f}), of which phi per block "
                  f"{1e3 * row['block_factors_s']:.2f} ms ({1e9 * row['block_factors_s'] / values:.2f} ns a value)",
                  flush=True)
        rows.append(row)
    return finish(rows, args.json)


if __name__ == "__main__":
    raise SystemExit(main())
