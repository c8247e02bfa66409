"""Where the time of the Pulse Wave Database cohort goes (lineanalog.study.cohort), per subject, and what each
discretisation costs and gives:

- ``rules``: every rule for all 4,374 subjects at once (:func:`lineanalog.study.cohort.generate`);
- per discretisation (``--cells``, :func:`lineanalog.study.cohort.parse_cells`): the shared circuit's cells, the
  build of every subject's cell values from the rules' arrays (:func:`~lineanalog.study.cohort.cell_values`), the
  solve of one subject by the compiled loop kernel (:func:`~lineanalog.study.cohort.solve_shared`), CPU time per
  subject over ``--solves`` subjects spread over the cohort; and subject 1's accuracy against a fine solve
  (``--fine``, exact cells per segment): Z_in (largest relative error over the harmonics), the site pressures'
  waveforms (largest error over the beat and the 13 sites, over the site's pulse pressure) and the pulse
  pressures (mmHg);
- ``outputs``: the waveforms and indices of a chunk of subjects from their transfer functions, per subject;
- ``store``: bytes per subject of the Zarr store and the time of one chunk's write (per chunk and per subject);
- ``--dask-tasks N``: the wall time per empty task on a LocalCluster of two workers (the scheduler's overhead);
- ``--whole``: the whole cohort through :func:`~lineanalog.study.cohort.run_cohort` on 1 and on 2 local workers
  (the workers write the store), wall time each, and the two stores compared bit for bit.

CPU times (``time.process_time``) are given beside the wall times: the 2 cores are shared, so print the load
(``uptime``) too.

    python benchmarks/cohort_speed.py
    python benchmarks/cohort_speed.py --cells rule-0.3,exact-4 --solves 16 --dask-tasks 200 --whole
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path[:0] = [os.path.dirname(os.path.dirname(os.path.abspath(__file__)))]

from lineanalog.study import cohort as co  # noqa: E402

MMHG = 133.322387415


def load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", default="rule,rule-0.1,rule-0.3,T-16,exact-4,exact-8",
                        help="the discretisations to measure, comma-separated")
    parser.add_argument("--solves", type=int, default=16, help="subjects timed per discretisation")
    parser.add_argument("--harmonics", type=int, default=50)
    parser.add_argument("--fine", type=int, default=512, help="exact cells per segment of the reference solve")
    parser.add_argument("--chunk", type=int, default=0, help="subjects of the store's chunk (default the cohort's)")
    parser.add_argument("--dask-tasks", type=int, default=0,
                        help="also time this many empty tasks on a LocalCluster of 2 workers (scheduler overhead)")
    parser.add_argument("--whole", action="store_true", help="also run the whole cohort on 1 and 2 local workers")
    args = parser.parse_args(argv)
    print(f"load average: {load()}")
    subjects = co.read_subjects()
    template = co._template()
    t0, c0 = time.perf_counter(), time.process_time()
    cohort = co.generate(subjects, template=template)
    print(f"rules     {cohort.n} subjects in {time.perf_counter() - t0:.3f} s wall, {time.process_time() - c0:.3f} s "
          f"CPU: {1e6 * (time.process_time() - c0) / cohort.n:.1f} us per subject")
    accuracy_and_cost(args, cohort)
    store(args, subjects, template)
    if args.dask_tasks:
        dask_overhead(args.dask_tasks)
    if args.whole:
        whole(args)
    print(f"load average: {load()}")
    return 0


def accuracy_and_cost(args, cohort) -> None:
    from lineanalog.frequency.loops import loop_kernel
    from lineanalog.time.transient import Periodic

    kernel = loop_kernel("compiled", True)
    first = cohort.subset([0])
    f1 = np.arange(args.harmonics + 1) * first.subjects.table["hr"][0] / 60.0
    a = Periodic.from_samples(first.inflow_t[0], first.inflow_q[0], harmonics=args.harmonics).harmonics
    phase = np.exp(2j * np.pi * np.multiply.outer(np.linspace(0.0, 1.0, 401), np.arange(a.size)))

    def waves(pressure):
        return (phase @ (a[:, None] * pressure)).real            # (time, sites), the p_out offset aside

    def solve_first(cells, counts):
        shared = co.shared_circuit(cohort.template, cells, counts)
        return co.solve_shared(shared, first, co.cell_values(shared, first, slice(0, 1)), 0, f1, kernel)

    t0 = time.perf_counter()
    z_ref, p_ref, _ = solve_first(f"exact-{args.fine}", [args.fine] * 116)
    half = args.fine // 2
    z_half, p_half, _ = solve_first(f"exact-{half}", [half] * 116)
    pp_ref = np.ptp(waves(p_ref), axis=0)
    own = np.max(np.abs(waves(p_half) - waves(p_ref)), axis=0) / pp_ref
    print(f"fine      exact-{args.fine} ({116 * args.fine} cells) in {time.perf_counter() - t0:.1f} s; its own error, "
          f"second order, about a third of exact-{half}'s difference from it: Z_in "
          f"{np.max(np.abs(z_half / z_ref - 1)) / 3:.1e}, waveforms {own.max() / 3:.1e} of PP")
    rows = np.linspace(0, cohort.n - 1, args.solves).astype(int)
    sample = cohort.subset(rows)
    labels = list(co.SITES)
    for cells in args.cells.split(","):
        shape, count, tolerance = co.parse_cells(cells)
        counts = co.rule_counts(cohort, args.harmonics, tolerance) if count is None else [count] * 116
        shared = co.shared_circuit(cohort.template, cells, counts)
        c0 = time.process_time()
        values = co.cell_values(shared, sample, slice(None))
        build = (time.process_time() - c0) / sample.n
        solves = min(sample.n, max(2, int(2e5 // shared.n_cells)))   # the rule's 35k cells: a few subjects
        f = np.arange(args.harmonics + 1)[None, :] * (sample.subjects.table["hr"] / 60.0)[:, None]
        co.solve_shared(shared, sample, values, 0, f[0], kernel)   # the kernel loaded
        c0 = time.process_time()
        for k in range(solves):
            co.solve_shared(shared, sample, values, k, f[k], kernel)
        solve = (time.process_time() - c0) / solves
        z, p, _ = co.solve_shared(shared, first, co.cell_values(shared, first, slice(0, 1)), 0, f1, kernel)
        error = np.max(np.abs(waves(p) - waves(p_ref)), axis=0) / pp_ref
        pp = np.abs(np.ptp(waves(p), axis=0) - pp_ref) / MMHG
        print(f"cells     {cells:9s} {shared.n_cells:6d} cells: build {1e3 * build:5.2f} ms, solve {1e3 * solve:6.1f} "
              f"ms CPU per subject ({solves} subjects); subject 1 against the fine solve: Z_in "
              f"{np.max(np.abs(z / z_ref - 1)):.1e}, "
              f"waveforms {error.max():.1e} of PP (at {labels[int(np.argmax(error))]}), PP {pp.max():.3f} mmHg "
              f"(load {load()})", flush=True)


def store(args, subjects, template) -> None:
    from lineanalog.study import store as stores

    size = args.chunk or co.subjects_per_chunk(subjects.n)
    sub = subjects.rows(slice(0, 2 * size))
    plan = co._plan(sub, template, harmonics=args.harmonics, samples=100, chunk_size=size, population=subjects)
    c0, t0 = time.process_time(), time.perf_counter()
    result = co.compute_chunk(plan, 0)
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    n = result.stop - result.start
    print(f"chunk     {n} subjects ({plan.cells}): {wall:.2f} s wall, {cpu:.2f} s CPU = {1e3 * cpu / n:.1f} ms CPU per "
          f"subject; wall per subject: rules {1e3 * result.rules / n:.2f} ms, cells {1e3 * result.generation / n:.2f}, "
          f"solve {1e3 * result.solve / n:.1f}, outputs {1e3 * result.post / n:.2f} (load {load()})")
    folder = Path(tempfile.mkdtemp(prefix="cohort-speed-"))
    try:
        path = folder / "s.zarr"
        t0 = time.perf_counter()
        stores.ZarrSink(plan, path)
        create = time.perf_counter() - t0
        c0, t0 = time.process_time(), time.perf_counter()
        stores.write_chunk(path, result)
        write, write_cpu = time.perf_counter() - t0, time.process_time() - c0
        files = [p for p in path.rglob("*") if p.is_file() and "/c/" in str(p).replace(os.sep, "/")]
        data = sum(p.stat().st_size for p in files)
        raw = sum(v.nbytes for v in result.arrays.values())
        print(f"store     metadata of {len(plan.outputs)} variables made in {create:.2f} s; one chunk written in "
              f"{write:.2f} s wall ({write_cpu:.2f} s CPU) = {n / write:.0f} subjects/s; {data / n / 1e3:.1f} kB per "
              f"subject on disk ({raw / n / 1e3:.1f} kB raw) (load {load()})")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _nothing(k):
    return k


def dask_overhead(n: int) -> None:
    """Wall time per task of ``n`` empty tasks submitted at once and gathered as they complete (the runner's
    pattern), on a LocalCluster of two single-threaded worker processes."""
    import logging

    from distributed import Client, LocalCluster, as_completed

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        client.submit(_nothing, -1).result()   # the workers up
        t0 = time.perf_counter()
        futures = [client.submit(_nothing, k, pure=False) for k in range(n)]
        for future in as_completed(futures):
            future.result()
        per = (time.perf_counter() - t0) / n
    print(f"dask      {n} empty tasks on 2 workers: {1e3 * per:.2f} ms per task (submit to result, wall; "
          f"load {load()})")


def whole(args) -> None:
    """The whole cohort on 1 and on 2 local workers (start-up included), and the stores compared bit for bit."""
    from lineanalog.study import open_results

    folder = Path(tempfile.mkdtemp(prefix="cohort-whole-"))
    try:
        stores = {}
        for workers in (1, 2):
            out = folder / f"w{workers}.zarr"
            before = load()
            t0 = time.perf_counter()
            run = co.run_cohort(out, harmonics=args.harmonics, workers=workers)
            print(f"whole     {run.plan.n} subjects on {workers} worker(s): {time.perf_counter() - t0:.1f} s wall "
                  f"(load before {before}, after {load()}); summed over workers: cells "
                  f"{run.generation_seconds:.1f} s, solve {run.solve_seconds:.1f} s, outputs {run.post_seconds:.1f} s, "
                  f"store {run.write_seconds:.1f} s", flush=True)
            stores[workers] = open_results(out)
        a, b = stores[1], stores[2]
        differ = [name for name in a.data_vars if name != "message"
                  and a[name].values.tobytes() != b[name].values.tobytes()]
        print(f"whole     1 vs 2 workers: {'bit-identical' if not differ else 'DIFFER in ' + ', '.join(differ)}")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
