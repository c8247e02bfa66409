"""Running a study: the plan made once, variants in chunks, serially or on Dask workers, results written as each
chunk finishes.

:func:`prepare` turns a :class:`~lineanalog.study.spec.Study` into a :class:`Plan`: the base network read, every
parameter path resolved, the outputs resolved, the inflow read, and every variant's parameter values sampled — so
every mistake in the study is found before any work, and the plan is all a worker needs.

The variants are split into chunks of ``chunk_size`` (the last one shorter).  :func:`compute_chunk` computes one
chunk.  Where the study allows it (:func:`lineanalog.study.batch.study_route`, decided once in the plan: every
output ``zin``, every parameter a factor on vessels' stiffness or a termination's value), the chunk's variants are
solved together (:func:`lineanalog.study.batch.solve_variants`: element values as arrays over the variants, one
compiled call, cell counts shared by all the study's variants); otherwise variant by variant, each on its own (its
own network, circuit and solves).  Either way a variant's numbers depend on nothing but its own values and the
plan, so they are the same whatever chunk it falls in and wherever it runs, and the results are identical bit for
bit serially, on one worker or on many, and across a resumed run.  The results' ``study`` attribute says which
path ran (``solver``) and, for the batch path, the shared counts.  A variant that
the network cannot take (:class:`~lineanalog.study.parameters.VariantError`: a factor at or below 0, R2 < 0 ...)
or that cannot be solved (any :class:`~lineanalog.errors.LineanalogError`) is recorded as failed with its message;
any other exception is a bug and stops the study (every chunk finished before it is kept).

Execution (:func:`run`):

* serial, in this process (the default);
* ``workers=N``: a :class:`distributed.LocalCluster` of N single-threaded worker processes, started and stopped
  here;
* ``scheduler=ADDRESS`` or ``client=``: a running Dask cluster.

On Dask each chunk is a task (the plan a task of its own that every chunk depends on, so a worker that dies loses
nothing the scheduler cannot recompute: it reschedules the lost tasks on the workers left).  Results come back to
this process, which writes them (:mod:`lineanalog.study.store`): workers need no access to the output's folder.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lineanalog._moved import renamed
from lineanalog.errors import LineanalogError, OutputError, StudyError
from lineanalog.study.batch import study_chunk, study_route
from lineanalog.study.outputs import VariantContext, index_requirements, resolve_outputs
from lineanalog.study.parameters import apply_parameters, check_overlaps, resolve
from lineanalog.study.sampling import sample
from lineanalog.study.spec import Study, resolve_inflow

__all__ = ["Plan", "ChunkedPlan", "ChunkResult", "ChunkDone", "StudyRun", "prepare", "compute_chunk", "run",
           "run_study", "variants_per_chunk"]


def variants_per_chunk(n: int) -> int:
    """The default chunk of a study of ``n`` variants: ⌈n / 64⌉ variants, between 1 and 256, so about 64 chunks,
    for a progress bar that moves and little lost to an interruption, while each chunk's write stays a small part
    of its work.  (A cohort's subjects are chunked by another rule:
    :func:`lineanalog.study.cohort.subjects_per_chunk`.)"""
    return max(1, min(256, math.ceil(n / 64)))


def __getattr__(name: str):
    """``default_chunk_size``, the earlier name of :func:`variants_per_chunk`: it still works, with a
    DeprecationWarning, until 0.3 (:data:`lineanalog._moved.RENAMED`)."""
    return renamed(__name__, name)


class ChunkedPlan:
    """The chunk arithmetic every study plan shares (:class:`Plan`, the cohort's
    :class:`~lineanalog.study.cohort.CohortPlan`): ``values`` (n, parameters), ``chunk_size``, ``frequencies`` and
    ``times`` (None or an array) are the plan's own fields."""

    @property
    def n(self) -> int:
        return int(self.values.shape[0])

    @property
    def n_chunks(self) -> int:
        return math.ceil(self.n / self.chunk_size)

    def chunk(self, index: int) -> slice:
        """The rows of chunk ``index`` (the last one shorter)."""
        return slice(index * self.chunk_size, min((index + 1) * self.chunk_size, self.n))

    @property
    def sizes(self) -> dict:
        """The lengths of the outputs' dims other than ``variant``."""
        return {"frequency": int(np.asarray(self.frequencies).size),
                "time": 0 if self.times is None else int(self.times.size)}

    def with_chunk_size(self, chunk_size: int):
        return dataclasses.replace(self, chunk_size=int(chunk_size))


@dataclass
class Plan(ChunkedPlan):
    """Everything a worker needs, made once by :func:`prepare` (picklable)."""

    network: object
    parameters: tuple
    targets: dict
    values: np.ndarray
    outputs: tuple
    frequencies: np.ndarray
    times: np.ndarray | None
    inflow: tuple | None
    inflow_label: str
    analysis: object
    sampling: object
    sensitivity: object
    chunk_size: int
    index_sites: tuple = ()
    pwv_pairs: tuple = ()
    first_minimum: bool = False
    title: str = ""
    netlist: str = ""
    source: str | None = None
    fingerprint: str = ""
    description: dict = field(default_factory=dict)
    batch: dict | None = None  # the batch route (lineanalog.study.batch.study_route), or None: variant by variant



@dataclass
class ChunkResult:
    """One chunk's results: ``arrays`` output name → (variants of the chunk, ...), ``status`` 1 or 2 per variant,
    ``message`` the failures' messages."""

    index: int
    start: int
    stop: int
    arrays: dict
    status: np.ndarray
    message: list
    seconds: float = 0.0


@dataclass
class ChunkDone:
    """Told to ``on_chunk`` after each chunk is written."""

    index: int
    chunks_done: int
    chunks: int
    variants_done: int
    variants: int
    failed: int


@dataclass
class StudyRun:
    """What :func:`run` did: the results, the plan, the chunks skipped (resumed) and computed, the failures, the
    wall time and the Sobol' indices."""

    dataset: object
    plan: Plan
    skipped: int
    computed: int
    failed: int
    seconds: float
    output: Path | None = None
    sobol: list = field(default_factory=list)
    workers: int = 1
    executor: str = "serial"
    variants_computed: int = 0


# --- the plan ---------------------------------------------------------------------------------------------------
def prepare(study: Study, *, chunk_size: int | None = None) -> Plan:
    """Check ``study`` and make its :class:`Plan`; :class:`~lineanalog.errors.StudyError` for anything that cannot be
    run, before any variant is computed."""
    study.check()
    source = study.source
    network = study.load_network()
    parameters = tuple(study.parameters)
    targets = {p.name: (resolve(p, network, source) if p.path else []) for p in parameters}
    check_overlaps(parameters, targets, source)
    outputs = tuple(resolve_outputs(study.outputs, network, source=source))
    analysis = study.analysis
    if network is not None:
        frequencies = np.asarray(network.frequencies if analysis.frequencies is None else analysis.frequencies,
                                 dtype=float)
    else:
        frequencies = np.asarray(analysis.frequencies or (), dtype=float)
    if any("frequency" in spec.dims for spec in outputs) and frequencies.size == 0:
        raise StudyError("an output over frequency needs [analysis] frequencies", source=source,
                         where="[analysis]", field="frequencies")
    needs_inflow = any(spec.needs_periodic for spec in outputs) or any(
        t.kind == "source" for ts in targets.values() for t in ts)
    inflow, label, times = None, "", None
    if network is not None and needs_inflow:
        label, inflow = resolve_inflow(analysis, network, source=source, folder=study.folder)
        inflow = tuple(np.asarray(a, dtype=float) for a in inflow)
        period = float(inflow[0][-1] - inflow[0][0])
        times = np.linspace(0.0, period, analysis.samples + 1)
        if any(t.kind == "source" and t.field != "stroke_volume" for ts in targets.values() for t in ts):
            times = times / period  # the period varies: waveforms share beat fractions, not times (store.py)
    if any("time" in spec.dims for spec in outputs) and times is None:
        times = np.linspace(0.0, 1.0, analysis.samples + 1)  # callable outputs over "time" without an inflow
    values = sample(parameters, study.sampling, source=source, folder=study.folder)
    sites, pairs, minimum = index_requirements(outputs)
    for spec in study.sensitivity.outputs:
        _sobol_output(spec, outputs, study, source)
    n = values.shape[0]
    size = chunk_size or study.chunk_size or variants_per_chunk(n)
    description = _description(study, network, outputs, label, frequencies)
    route = study_route(network, parameters, targets, values, outputs, frequencies, analysis.shape)
    description["solver"] = route  # which path ran, and the batch path's shared cell counts (the results' attrs)
    plan = Plan(network=network, parameters=parameters, targets=targets, values=values, outputs=outputs,
                frequencies=frequencies, times=times, inflow=inflow, inflow_label=label, analysis=analysis,
                sampling=study.sampling, sensitivity=study.sensitivity, chunk_size=int(size), index_sites=sites,
                pwv_pairs=pairs, first_minimum=minimum, title=study.title or (network.title if network else ""),
                netlist="" if network is None else str(network.origin), source=source, description=description,
                batch=route if route["path"] == "batch" else None)
    plan.fingerprint = _fingerprint(plan)
    return plan


def _sobol_output(name, outputs, study, source):
    """Check that ``name`` can have Sobol' indices: a real scalar output of a Saltelli study."""
    by_name = {spec.name: spec for spec in outputs}
    if name not in by_name:
        raise StudyError(f"'{name}' is not among the study's outputs ({', '.join(by_name)})", source=source,
                         where="[sensitivity]", field="outputs")
    spec = by_name[name]
    if spec.dims or spec.dtype != "float":
        raise StudyError(f"'{name}' is not a real scalar (dims {('variant',) + spec.dims}, {spec.dtype}); Sobol' "
                         "indices are of one number per variant", source=source, where="[sensitivity]",
                         field="outputs")
    if study.sampling.method != "saltelli":
        raise StudyError(f"Sobol' indices need [sampling] method = 'saltelli' (this study's is "
                         f"'{study.sampling.method}')", source=source, where="[sensitivity]", field="outputs")
    return spec


def _description(study, network, outputs, inflow_label, frequencies) -> dict:
    """The study as JSON-able data (the results' ``study`` attribute)."""
    def parameter(p):
        data = {k: v for k, v in dataclasses.asdict(p).items() if v is not None}
        data["path"] = list(p.path)
        return data

    return {"title": study.title, "description": study.description,
            "netlist": None if network is None else str(network.origin),
            "parameters": [parameter(p) for p in study.parameters],
            "sampling": {k: (str(v) if isinstance(v, Path) else v)
                         for k, v in dataclasses.asdict(study.sampling).items()},
            "outputs": [spec.name for spec in outputs],
            "analysis": {k: v for k, v in dataclasses.asdict(study.analysis).items() if k != "frequencies"},
            "frequencies_hz": [float(f) for f in frequencies], "inflow": inflow_label,
            "sensitivity": dataclasses.asdict(study.sensitivity)}


def _fingerprint(plan: Plan) -> str:
    """SHA-256 of what decides the results: the network (its vessels, terminations, source, frequencies and rules,
    by their exact reprs), the parameters' targets and values, the outputs, the inflow and the analysis.  Not in
    it: the chunk size (a resumed store keeps its own), the title, and the Sobol' indices asked for (computed from
    the results at the end)."""
    h = hashlib.sha256()
    network = plan.network
    if network is not None:
        h.update(repr((network.vessels, network.terminations, network.source, network.discretisation,
                       network.density, network.viscosity, sorted(network.sites.items()))).encode())
    h.update(np.ascontiguousarray(plan.values).tobytes())
    h.update(repr(plan.targets).encode())
    h.update(repr([(s.name, s.kind, s.dims, s.where, s.quantity,
                    getattr(s.function, "__qualname__", None)) for s in plan.outputs]).encode())
    h.update(np.asarray(plan.frequencies).tobytes())
    if plan.inflow is not None:
        h.update(plan.inflow[0].tobytes() + plan.inflow[1].tobytes())
    h.update(repr(plan.analysis).encode())
    decisive = {k: v for k, v in plan.description.items() if k not in ("title", "description", "sensitivity")}
    h.update(json.dumps(decisive, sort_keys=True, default=str).encode())
    return h.hexdigest()


# --- one chunk --------------------------------------------------------------------------------------------------
def compute_chunk(plan: Plan, index: int) -> ChunkResult:
    """The results of chunk ``index``, variant by variant (module notes)."""
    from lineanalog.frequency.solver import compiled_available

    compiled_available()  # load the kernels if they can be: every solve then takes the same path in every process
    started = time.perf_counter()
    rows = plan.chunk(index)
    n = rows.stop - rows.start
    arrays = {spec.name: spec.empty(n, plan.sizes) for spec in plan.outputs}
    status = np.zeros(n, dtype=np.int8)
    messages = [""] * n
    todo = range(n)
    batched = None if plan.batch is None else study_chunk(plan, rows)
    if batched is not None:  # every output is zin (study_route): the chunk's in one compiled call
        zin, todo = batched  # the variants it leaves (values the network cannot take ...) go one by one below
        for spec in plan.outputs:
            arrays[spec.name][:] = zin
        status[:] = 1
    for k in todo:
        values, ok, message = evaluate_variant(plan, rows.start + k)
        status[k] = 1 if ok else 2
        messages[k] = message
        for name, value in values.items():
            arrays[name][k] = value
    return ChunkResult(index, rows.start, rows.stop, arrays, status, messages, time.perf_counter() - started)


def evaluate_variant(plan: Plan, k: int) -> tuple[dict, bool, str]:
    """(output name → value, ok, message) of variant ``k``."""
    values = {p.name: float(v) for p, v in zip(plan.parameters, plan.values[k])}
    try:
        network, inflow = plan.network, plan.inflow
        if network is not None:
            assignments = [(p.name, values[p.name], plan.targets[p.name]) for p in plan.parameters
                           if plan.targets[p.name]]
            network, inflow = apply_parameters(network, inflow, assignments, label=f"variant {k}",
                                               rescale_method=plan.analysis.rescale_method)
        context = VariantContext(k, values, network, inflow, plan.frequencies, plan.analysis,
                                 index_sites=plan.index_sites, pwv_pairs=plan.pwv_pairs,
                                 first_minimum=plan.first_minimum)
        out = {}
        for spec in plan.outputs:
            value = np.asarray(spec.compute(context))
            expected = tuple(plan.sizes[d] for d in spec.dims)
            if value.shape != expected:
                raise ValueError(f"output '{spec.name}' gave shape {value.shape} for variant {k}; its dims "
                                 f"{spec.dims} need {expected}")
            out[spec.name] = value
        return out, True, ""
    except LineanalogError as error:
        return {}, False, " ".join(str(error).split())


# --- executors --------------------------------------------------------------------------------------------------
class _Serial:
    workers = 1

    def chunks(self, plan, todo):
        for index in todo:
            yield compute_chunk(plan, index)


def _identity(value):
    return value


class _Dask:
    def __init__(self, client):
        self.client = client
        self.workers = max(1, len(client.scheduler_info().get("workers", {})))

    def chunks(self, plan, todo):
        import uuid

        from distributed import as_completed

        run = uuid.uuid4().hex[:12]
        plan_future = self.client.submit(_identity, plan, key=f"lineanalog-study-plan-{run}", pure=False)
        futures = [self.client.submit(compute_chunk, plan_future, index, key=f"lineanalog-study-chunk-{run}-{index}",
                                      pure=False) for index in todo]
        try:
            for future in as_completed(futures):
                result = future.result()
                future.release()
                yield result
        finally:
            self.client.cancel(futures + [plan_future])


@contextlib.contextmanager
def executor(*, workers: int | None = None, scheduler: str | None = None, client=None):
    """The serial executor, or a Dask one on ``client``, a cluster at ``scheduler``, or a new LocalCluster of
    ``workers`` single-threaded processes (closed on leaving)."""
    if sum(x is not None for x in (workers, scheduler, client)) > 1:
        raise StudyError("give one of workers, scheduler and client")
    if client is not None:
        yield _Dask(client)
        return
    if scheduler is None and workers is None:
        yield _Serial()
        return
    import logging

    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            connection = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as error:
            raise StudyError(f"cannot reach the Dask scheduler at {scheduler}: {error}", field="--scheduler") \
                from None
        with connection:
            yield _Dask(connection)
        return
    if not (isinstance(workers, int) and workers >= 1):
        raise StudyError(f"workers must be a positive integer, got {workers!r}", field="--workers")
    import dask

    with dask.config.set({NANNY_MALLOC_KEY: None}), \
            LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                         silence_logs=logging.ERROR) as cluster, Client(cluster) as connection:
        yield _Dask(connection)


NANNY_MALLOC_KEY = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"
"""The Dask setting the LocalCluster's workers start without (None: glibc's own allocation thresholds).

Dask's nannies start workers with ``MALLOC_TRIM_THRESHOLD_=65536`` so that freed memory goes back to the system at
once.  Setting it switches off glibc's dynamic mmap threshold: every array of 128 KiB or more is then a fresh
``mmap`` and its pages are faulted in and zeroed again on every use.  A study's chunks allocate and free the same
few-MB arrays thousands of times (the compiled kernels' scratch, the chunk's temporaries): with the setting, the
cohort's CPU per subject went from 17 to 31 ms, 3,200 page faults a subject against 100, most of it system time.
A study's workers hold no data between tasks, so keeping freed memory costs nothing.  On a cluster of your own, set
it in the workers' Dask configuration (``distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_: null``)."""


# --- running ----------------------------------------------------------------------------------------------------
def run(study: Study, store=None, *, workers: int | None = None, scheduler: str | None = None, client=None,
        chunk_size: int | None = None, resume: bool = False, overwrite: bool = False, on_chunk=None,
        on_start=None) -> StudyRun:
    """Run ``study``; see :func:`run_study` (which returns the dataset of this :class:`StudyRun`).

    ``on_start(plan, done)`` is called once the plan is made, with the sorted chunks already done (resumed).
    """
    from lineanalog.study import store as stores

    started = time.perf_counter()
    plan = prepare(study, chunk_size=chunk_size)
    output = partial = None
    if store is not None:
        output = Path(store)
        stores.output_format(output)
        partial = stores.partial_path(output)
        _check_destination(output, partial, resume=resume, overwrite=overwrite)
        if resume and partial.exists():
            stored = stores.open_results(partial)
            size = int(stored.attrs.get("chunk_size", plan.chunk_size))
            stored.close()
            plan = plan.with_chunk_size(size)
    failed = 0
    variants_computed = 0
    with executor(workers=workers, scheduler=scheduler, client=client) as runner:  # first: a cluster that cannot
        if store is None:                                                            # start leaves no store behind
            sink = stores.MemorySink(plan)
        else:
            if partial.exists() and not resume:  # overwrite: start again
                import shutil

                shutil.rmtree(partial)
            sink = stores.ZarrSink(plan, partial, resume=resume)
        done = sink.done()
        todo = [i for i in range(plan.n_chunks) if i not in done]
        if on_start is not None:
            on_start(plan, sorted(done))
        variants_done = sum(plan.chunk(i).stop - plan.chunk(i).start for i in done)
        for count, result in enumerate(runner.chunks(plan, todo), start=1):
            sink.write(result)
            failed += int(np.count_nonzero(result.status == 2))
            variants_done += result.stop - result.start
            variants_computed += result.stop - result.start
            if on_chunk is not None:
                on_chunk(ChunkDone(result.index, len(done) + count, plan.n_chunks, variants_done, plan.n, failed))
        worker_count = runner.workers
        kind = "serial" if isinstance(runner, _Serial) else "dask"
    from lineanalog.study.sensitivity import add_sobol, sobol_indices, write_sobol

    ds = sink.result() if store is None else stores.open_results(partial)
    sobol, problem = [], None
    try:
        sobol = [sobol_indices(ds, name, confidence=plan.sensitivity.confidence,
                               resamples=plan.sensitivity.resamples) for name in plan.sensitivity.outputs]
    except StudyError as error:  # the results are kept all the same; the error comes once they are in place
        problem = error
    if store is None:
        ds = add_sobol(ds, sobol) if sobol else ds
    else:
        ds.close()
        if sobol:
            write_sobol(partial, sobol)
        sink.mark_complete()
        stores.finalise(partial, output, overwrite=overwrite)
        ds = stores.open_results(output)
    if problem is not None:
        kept = f"; the results are in {output}" if output is not None else ""
        raise StudyError(f"{problem}{kept}", source=plan.source, where="[sensitivity]")
    failed_total = int(np.count_nonzero(np.asarray(ds["status"]) == 2))
    return StudyRun(dataset=ds, plan=plan, skipped=len(done), computed=len(todo), failed=failed_total,
                    seconds=time.perf_counter() - started, output=output, sobol=sobol, workers=worker_count,
                    executor=kind, variants_computed=variants_computed)


def _check_destination(output: Path, partial: Path, *, resume: bool, overwrite: bool) -> None:
    """Refuse, before any work, an output that exists (without ``overwrite``), a stopped study's partial store
    left without ``resume`` or ``overwrite``, or a place that cannot be written."""
    from lineanalog.io.files import check_output_directory, check_output_file

    if resume and overwrite:
        raise StudyError("--resume continues the stopped study; --overwrite starts again: give one")
    if output.exists() and not overwrite:
        raise OutputError("exists; --overwrite replaces it (once the new study is complete)", path=output)
    if output.exists() and output.suffix == ".zarr" and not output.is_dir():
        raise OutputError("is a file, not a Zarr store", path=output)
    if output.exists():
        check_output_directory(output.parent)
    else:
        check_output_file(output)
    if partial.exists() and not (resume or overwrite):
        raise OutputError("holds a stopped study's finished chunks: --resume finishes it, --overwrite starts "
                          "again", path=partial)


def run_study(study: Study, store=None, *, workers: int | None = None, scheduler: str | None = None, client=None,
              chunk_size: int | None = None, resume: bool = False, overwrite: bool = False, on_chunk=None):
    """Run a study and return its results.

    Parameters
    ----------
    study : Study
        Built in Python or read by :func:`lineanalog.study.read_study`.
    store : str or path, optional
        ``.zarr`` or ``.nc``: the results are written there (through ``<store>.partial`` while running; module
        notes of :mod:`lineanalog.study.store`).  Without it they stay in memory.
    workers : int, optional
        Start a LocalCluster of this many single-threaded worker processes.
    scheduler : str, optional
        The address of a running Dask scheduler.
    client : distributed.Client, optional
        A client of a running cluster.
    chunk_size : int, optional
        Variants per chunk (default the study's, else :func:`variants_per_chunk`).
    resume : bool
        Continue the stopped study in ``<store>.partial``: chunks complete there are skipped.
    overwrite : bool
        Replace an existing ``store`` (once the new results are complete) and any partial store.
    on_chunk : callable, optional
        Called with a :class:`ChunkDone` after each chunk is written (a progress bar).

    Returns
    -------
    xarray.Dataset
        Dims ``variant`` (and ``frequency``, ``time``); the parameters' values as coordinates; one variable per
        output, ``status`` and ``message`` per variant; SI units in the attributes.  Opened from the store when
        there is one.

    Examples
    --------
    >>> import numpy as np
    >>> from lineanalog.study import Output, Parameter, Sampling, Study, run_study
    >>> study = Study(network=None, parameters=[Parameter("x", low=0.0, high=1.0, values=(0.0, 0.5, 1.0))],
    ...               outputs=[Output("square", lambda v: v.parameters["x"] ** 2)], sampling=Sampling("grid"))
    >>> run_study(study)["square"].values.tolist()
    [0.0, 0.25, 1.0]
    """
    return run(study, store, workers=workers, scheduler=scheduler, client=client, chunk_size=chunk_size,
               resume=resume, overwrite=overwrite, on_chunk=on_chunk).dataset
