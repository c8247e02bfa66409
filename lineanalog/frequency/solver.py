"""The public entry point of the frequency domain: :func:`solve` picks a method, chunks the frequencies and
collects the result.

Two methods solve the same equations (Kirchhoff's current law at the nodes, the branch law P_from − P_to = z Q):

``tree``
    For networks without loops (:mod:`lineanalog.frequency.tree`): the circuit is rooted at the source and
    eliminated from the terminations towards it, then substituted back.  O(cells × frequencies).  Two
    implementations: the compiled kernels (:mod:`lineanalog.frequency.kernels`, numba; element values formed
    inside the loop, frequencies in SIMD lanes, both cores) on a plan kept per circuit
    (:mod:`lineanalog.frequency.compiled_tree`), used when numba is installed and it pays; and the numpy one
    (:func:`~lineanalog.frequency.tree.solve_tree`), the reference of the compiled one.
``loops``
    Any connected graph, made for a few loops (:mod:`lineanalog.frequency.loops`): a spanning tree eliminated as
    above with the chord flows as unknowns, and their small dense system (the Schur complement of the tree).
    Compiled (:mod:`lineanalog.frequency.kernels.loops`) or numpy, as the tree path.
``sparse``
    Any graph, loops included (:mod:`lineanalog.frequency.sparse`): modified nodal analysis, one sparse LU per
    frequency.

``auto`` picks ``tree`` for trees, ``loops`` for graphs with few loops
(:func:`~lineanalog.frequency.loops.worth_loops`) and ``sparse`` for densely meshed ones; the Solution's
``solver`` names the one used.  Frequencies are processed in chunks so memory stays
bounded (:func:`chunk_length`).  ω = 0 is solved exactly (the steady-flow limit): inductors are shorts, capacitors
open; the cases it makes indeterminate or singular are detected and reported by name before any arithmetic
(:func:`~lineanalog.frequency.assembly.check_steady`).

``solve(..., outputs="input")`` or ``outputs=[sites]`` returns a :class:`~lineanalog.frequency.probes.Probes`
(:mod:`lineanalog.frequency.probes`) without making any (frequencies × nodes) array.  Set
``LINEANALOG_NO_NUMBA=1`` (or pass ``backend="numpy"``) to use the numpy path only.
"""
from __future__ import annotations

import sys

import numpy as np

from lineanalog.circuit.cells import Circuit, build_circuit, cell_counts
from lineanalog.compiled import (
    COLD_SECONDS,
    FAMILIES,
    START_SECONDS,
    cold_notice,
    cold_route,
    compiled_module,
    kernels_built,
    kind_done,
    numba_allowed,
)
from lineanalog.errors import SolveError
from lineanalog.frequency import budget, memory, residual
from lineanalog.frequency.assembly import assemble, check_steady, flow_samples
from lineanalog.frequency.budget import check_budget
from lineanalog.frequency.budget import estimate as job_estimate
from lineanalog.frequency.compiled_tree import _compiled_tree, chunk_length, tree_plan
from lineanalog.frequency.loops import check_loops, fill_loops, loop_kernel, loop_plan, worth_loops
from lineanalog.frequency.probes import _probes
from lineanalog.frequency.sparse import solve_sparse
from lineanalog.frequency.tree import solve_tree, tree_order
from lineanalog.model.network import Network

SOLVERS = ("auto", "tree", "loops", "sparse")
BACKENDS = ("auto", "compiled", "numpy")


# --- the compiled tree path -------------------------------------------------------------------------------------
def compiled_available() -> bool:
    """True when the compiled kernels can run: numba importable and ``LINEANALOG_NO_NUMBA`` not set."""
    return _kernels() is not None


_KERNELS = None


def _kernels():
    global _KERNELS
    if not numba_allowed():
        return None
    if _KERNELS is None:
        # None when numba is not installed (the numpy path serves); a kernel module that fails to import for any
        # other reason warns once (CompiledCodeWarning) rather than passing for a missing numba
        _KERNELS = compiled_module("lineanalog.frequency.kernels", float("inf")) or False
    return _KERNELS or None


def _worth_compiling(circuit: Circuit, n_frequencies: int, work: float = 1.0, loops: bool = False,
                     outputs="all") -> bool:
    """Whether ``auto`` should use the compiled kernels: always once numba is loaded; otherwise only when the numpy
    path would take longer (:func:`_numpy_seconds`) than numba's start in a process
    (:data:`lineanalog.compiled.START_SECONDS`: its import, its target set-up and the cached kernels' loads), so that
    a small ``lineanalog run`` never pays for it; and, on the command line (:func:`lineanalog.compiled.cold_route`),
    while the kernels it needs are not compiled yet
    (:func:`lineanalog.compiled.kernels_built` of :func:`solve_kinds`: not imported in this process, nor
    compiled and cached by ``lineanalog compile`` or an earlier run of that kind), numba loaded or not, only when
    the numpy path would take more than :data:`lineanalog.compiled.COLD_SECONDS`, so that a first run does not
    wait for numba's compile (it says so once: :func:`lineanalog.compiled.cold_notice`).  ``work``: the job in
    units of this solve — 4 with the error estimate, whose second solve has three times the cells (the 55-artery
    tree's first solve had gone to numpy for 0.42 s, then the estimate paid for loading the kernels too);
    ``loops``: the loop method's numpy path; ``outputs``: the solve's (they decide which kernels it needs)."""
    if (cold_route() and not _frequency_kernels_loaded()
            and not kernels_built(*solve_kinds(circuit, n_frequencies, outputs, loops))):
        seconds = _numpy_seconds(circuit, n_frequencies, work, loops)
        if seconds <= START_SECONDS:
            return False
        if seconds <= COLD_SECONDS:  # the numpy path is done before numba would have compiled the kernels
            cold_notice(seconds)
            return False
        return True
    if "numba" in sys.modules:
        return True
    return _numpy_seconds(circuit, n_frequencies, work, loops) > START_SECONDS


def _frequency_kernels_loaded() -> bool:
    """Whether this process has imported the frequency-domain kernels already (and so paid for them)."""
    return FAMILIES["frequency"][0] in sys.modules


BLOCK = 16
"""Frequencies per block of the compiled kernels (``lineanalog.frequency.kernels.LANES``, which imports numba: a
test checks the two are equal)."""


def solve_kinds(circuit: Circuit, n_frequencies: int, outputs="all", loops: bool = False) -> tuple:
    """The kinds of compiled solve (:data:`lineanalog.compiled.KINDS`) a compiled solve of ``circuit`` at
    ``n_frequencies`` with ``outputs`` will call, as :func:`lineanalog.compiled.kind_used` will note them: the loop
    kernel, or the tree kernels for every node, chosen sites or the input impedance; with Womersley cells, φ summed
    into the cells' impedances, or in their place, for more than one block of frequencies, the fused kernel of the
    same output.
    Sites all at the source, or a Womersley tree the fused kernel does not take, run other kernels than these:
    their job takes the cold route until those named here are built, never the compiled path on another kind's
    stamp."""
    from lineanalog.circuit.cells import _womersley_groups

    womersley = bool(_womersley_groups(circuit, np.arange(circuit.n_cells)))
    if loops:
        return ("loops", "womersley-cells") if womersley else ("loops",)
    if isinstance(outputs, str):
        kind = "tree" if outputs == "all" else "tree-input"
    else:
        kind = "tree-sites"
    if not womersley:  # (a Womersley tree is never affine: its R_k φ is a tabulated series part)
        from lineanalog.frequency.compiled_tree import AFFINE_KERNELS, tree_plan

        return (kind + "-affine" if AFFINE_KERNELS and tree_plan(circuit).affine else kind,)
    if n_frequencies > BLOCK:  # formed per block inside the fused kernels (compiled_tree.fused_kernel)
        return ({"tree": "womersley-fused-tree", "tree-sites": "womersley-fused-sites"}.get(kind, "womersley-fused"),)
    return kind, "womersley-cells"


def _numpy_seconds(circuit: Circuit, n_frequencies: int, work: float = 1.0, loops: bool = False) -> float:
    """The numpy tree (or loop) path's CPU seconds for ``work`` solves of ``circuit`` at ``n_frequencies`` (with
    ``work`` > 1: this solve and the error estimate's, of ``work − 1`` times the nodes).

    Measured on the project's 2-core machine, idle, with the circuit built: about 50 µs per node and chunk of
    frequencies (:func:`~lineanalog.frequency.compiled_tree.chunk_length`: its Python loop over the nodes runs once
    a chunk; adan56's 7053 nodes at 81 frequencies take two) plus 200 ns per node and frequency (a ladder of 1000
    nodes took 50 ms at 1 frequency and 255 ms at 1000; the figures first written here, 8 µs and 5 ns, had it
    choose numpy for a 10⁴-node ladder at 1000 frequencies, 1.0 s against the kernels' 0.05 s); the loop method's
    numpy path about 1.3 times the tree's per node (the circle of Willis, 1756 nodes at 81 frequencies: 100 µs a
    node against 61–89 µs on trees at the same load); plus 1 µs per distinct Womersley area and frequency for the
    Bessel ratios (scipy's ``jve``), which the compiled path forms in its own loops: on a tapered tree that is
    half the numpy path's time (matthys2007-37, 1461 distinct areas, 4332 in the estimate's circuit), on the
    circle of Willis (42) nothing.  The estimate's circuit counts ``work − 1`` times the areas too (a taper's
    areas are per cell; a uniform vessel keeps its one, so that overestimates the few).  Since below α = 128 the
    numpy path forms them from φ's fitted series (~0.1 µs each, :func:`lineanalog.physics.losses._womersley_ratio`)
    the 1 µs overstates them there; it is kept, so every bundled netlist keeps the route its runs were measured on
    (matthys2007-37 with its estimate, 0.96 s by this law, stays compiled: its nodes' figure alone says 0.49 s,
    below START_SECONDS, and its `run --no-plots` measured 1.58 s CPU on the numpy path with the fitted φ against
    1.34–1.37 s compiled, load 12, 2026-12-24)."""
    from lineanalog.frequency.compiled_tree import NUMPY_CHUNK_BYTES

    per_node = (65e-6 if loops else 50e-6)
    sizes = (1.0,) if work <= 1.0 else (1.0, work - 1.0)
    seconds = 0.0
    for scale in sizes:  # as chunk_length(circuit, None, nf) for a circuit of scale times the nodes and branches
        per_frequency = 16 * 16 * (circuit.n_nodes + circuit.n_branches) * scale
        chunk = min(n_frequencies, 512, max(8, int(NUMPY_CHUNK_BYTES // per_frequency)))
        chunks = -(-n_frequencies // chunk)
        seconds += scale * circuit.n_nodes * (per_node * chunks + 200e-9 * n_frequencies)
    if seconds > START_SECONDS:  # (the areas need not be counted)
        return seconds
    return seconds + max(work, 1.0) * 1e-6 * _womersley_areas(circuit) * n_frequencies


def _womersley_areas(circuit: Circuit) -> int:
    """The distinct areas of the circuit's Womersley cells (one φ each per frequency), counted per blood."""
    from lineanalog.circuit.cells import _womersley_groups

    return sum(group[2].size for group in _womersley_groups(circuit, np.arange(circuit.n_cells)))


# --- the entry point --------------------------------------------------------------------------------------------
def solve(network: Network, f=None, *, solver: str = "auto", shape: str | None = None, chunk_size: int | None = None,
          circuit: Circuit | None = None, outputs="all", backend: str = "auto", out=None,
          estimate_error: bool = False, max_memory=None):
    """Solve ``network`` at frequencies ``f`` (Hz; default the netlist's own).

    Parameters
    ----------
    network : Network
    f : array_like, optional
        Frequencies in Hz, any order; 0 is allowed and solved exactly.
    solver : {"auto", "tree", "loops", "sparse"}
        ``auto`` uses the tree elimination when the network has no loop, the loop method (spanning tree and chord
        flows) when it has few, else the sparse MNA solve.
    shape : str, optional
        Override the cell shape of every vessel (``"T"``, ``"pi"``, ``"gamma"``, ``"exact"``).
    chunk_size : int, optional
        Frequencies per chunk; bounds the memory of the element tables and of the numpy path's work arrays.
        Default (:func:`chunk_length`): on the compiled tree path, as many as keep the per-chunk tables within
        about 16 MiB (but at least 32 frequencies, two blocks of lanes); on the numpy and sparse paths, 512.
    circuit : Circuit, optional
        A circuit already built for this network (its discretisation is then used as is).
    outputs : "all", "input" or list of sites
        ``"all"`` (default) returns a :class:`~lineanalog.frequency.solution.Solution` with every node and branch.
        ``"input"`` returns a :class:`Probes` with the input impedance and the source pressure only; a list of
        sites (node names and ``(vessel, s)`` pairs, s in m) adds the pressure (and, along vessels, the flow)
        there.  Neither makes a (frequencies × nodes) array.
    backend : {"auto", "compiled", "numpy"}
        The tree and loop solvers' implementation: ``auto`` uses the compiled kernels when numba is installed (and
        ``LINEANALOG_NO_NUMBA`` is not set); ``compiled`` insists on them.  The sparse solver is numpy/SciPy.
    estimate_error : bool
        Also estimate the discretisation error (:mod:`lineanalog.frequency.error_estimate`: a second solve with
        three times the cells, Richardson's factor for the cells' order), kept on the Solution and returned by
        :meth:`~lineanalog.frequency.solution.Solution.discretisation_error`.  Where the vessels follow the
        tolerance rule and the estimate exceeds it (near a resonance of a lossless network), they are refined
        and solved again (:func:`~lineanalog.frequency.error_estimate.refine_to_tolerance`), with a
        :class:`~lineanalog.frequency.error_estimate.DiscretisationWarning` if that does not suffice.  Needs
        ``outputs="all"``.
    max_memory : int, float or str, optional
        The most memory the job may need (bytes, or ``"4 GB"``); default 80 % of the memory available now.  The
        size is estimated before anything is built (:mod:`lineanalog.frequency.budget`) and a job above the limit
        is refused with a :class:`~lineanalog.errors.SolveError` giving the numbers.  With ``estimate_error``, a
        refinement that would pass the limit is not made: the solution already solved is returned with its
        estimate, and a :class:`~lineanalog.frequency.error_estimate.DiscretisationWarning` gives the numbers.
    out : Solution, optional
        A previous Solution of the same circuit and number of frequencies whose arrays are overwritten and reused
        (a fresh large allocation is slow: every page faults on first touch).  ``out`` then shares them.  Without
        it, arrays of 1 MiB and more come from :mod:`lineanalog.frequency.memory`'s pool, which reuses the memory of
        results no longer referenced anywhere: the memory of a dropped result stays with the pool (up to 512 MiB
        in all) until a later solve takes it or :func:`lineanalog.frequency.memory.release` gives it back.

    Returns
    -------
    Solution or Probes

    Examples
    --------
    >>> import lineanalog
    >>> net = lineanalog.examples.load("uniform-matched")
    >>> sol = lineanalog.solve(net, f=[0.0, 5.0], shape="exact")
    >>> z0 = net.vessels[0].characteristic_impedance(0.0)
    >>> bool(abs(sol.input_impedance()[1] / z0 - 1) < 1e-12)  # exact cells on a uniform tube
    True
    >>> probes = lineanalog.solve(net, f=[5.0], shape="exact", outputs=["out", ("tube", 0.1)])
    >>> bool(abs(probes.input_impedance()[0] / z0 - 1) < 1e-12)
    True
    """
    try:
        # an overflow or NaN on the way shows as a non-finite result, which check_finite reports as one error
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return _solve(network, f, solver, shape, chunk_size, circuit, outputs, backend, out, estimate_error,
                          max_memory)
    except SolveError as error:  # name the netlist, as the parse errors do
        raise _naming_the_network(error, network) from None


def _naming_the_network(error: SolveError, network: Network) -> SolveError:
    """``error`` with the network's file in front of its message (once)."""
    message, origin = str(error), network.origin
    if not origin or message.startswith(origin):
        return error
    named = SolveError(f"{origin}: {message}")
    named.__dict__.update({k: v for k, v in error.__dict__.items() if k != "args"})
    return named


def _solve(network, f, solver, shape, chunk_size, circuit, outputs, backend, out, estimate_error, max_memory):
    from lineanalog.frequency.solution import Solution

    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; expected one of {', '.join(SOLVERS)}")
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
    f = network.frequencies if f is None else np.atleast_1d(np.asarray(f, dtype=float))
    f = np.ascontiguousarray(f, dtype=float)
    if f.size == 0:
        raise SolveError("no frequencies to solve at")
    if np.any(~np.isfinite(f)) or np.any(f < 0):
        raise SolveError("frequencies must be finite and non-negative (Hz)")
    given_circuit = circuit
    f_max = float(np.max(f))
    if circuit is None:  # the job's size before anything is allocated
        counts = cell_counts(network, f_max, shape)
        check_budget(job_estimate(network, f.size, f_max, outputs=outputs, estimate_error=estimate_error, cells=counts),
                     max_memory)
        circuit = build_circuit(network, f_max, shape=shape, counts=counts)
    else:  # a circuit built for other frequencies may not resolve these
        circuit.check_cutoff(f_max)
        counts = np.bincount(circuit.cell_vessel, minlength=len(network.vessels))
        check_budget(job_estimate(network, f.size, f_max, outputs=outputs, estimate_error=estimate_error, cells=counts),
                     max_memory)
    method = solver
    choice = {}
    if network.source.mean_flow and circuit.mean_flow is None:  # the convective cells (docs/mean-flow.md)
        from lineanalog.frequency.mean_flow import mean_flow_circuit

        circuit = mean_flow_circuit(circuit)
    if circuit.mean_flow is not None:
        method, backend, choice = _mean_flow_route(circuit, method, backend, outputs)
    if method == "auto":  # by the circuit that is solved (a tree of vessels makes a tree of cells)
        method = "tree" if circuit.is_tree else ("loops" if worth_loops(circuit) else "sparse")
    if method == "loops" and loop_plan(circuit) is None:
        raise SolveError("the loop solver needs a connected network; use solver='sparse'")
    kernels = None
    work = 4.0 if estimate_error else 1.0  # the estimate's solve has three times the cells
    if method == "tree" and (backend == "compiled"
                             or (backend == "auto" and _worth_compiling(circuit, f.size, work, outputs=outputs))):
        kernels = _kernels()
        if kernels is None and backend == "compiled":
            raise SolveError("the compiled backend needs numba (pip install numba) and LINEANALOG_NO_NUMBA unset")
    # the compiled path's plan is kept per circuit and makes its own order: none is needed again per solve
    order = tree_order(circuit) if method == "tree" and kernels is None else None
    plan = tree_plan(circuit) if kernels is not None else None
    if method == "loops":  # the loop kernel in the tree kernels' place (None: numpy)
        kernels = loop_kernel(backend, _worth_compiling(circuit, f.size, work, loops=True, outputs=outputs))
        plan = loop_plan(circuit) if kernels is not None else None
    if chunk_size is None:
        chunk_size = chunk_length(circuit, plan, f.size)
    elif not (isinstance(chunk_size, (int, np.integer)) and chunk_size >= 1):
        raise ValueError(f"chunk_size must be a positive integer, not {chunk_size!r}")
    if not (isinstance(outputs, str) and outputs == "all"):
        if isinstance(outputs, str) and outputs != "input":
            raise ValueError(f"outputs must be 'all', 'input' or a list of sites; got {outputs!r}")
        if estimate_error:
            raise ValueError("estimate_error needs outputs='all' (it compares every node's pressure)")
        probes = _probes(circuit, plan, f, outputs, chunk_size, kernels, method, network)
        if kernels is not None:  # the kernels it used are compiled: their stamps (the next job's route)
            kind_done(*(("loops",) if method == "loops" else ()))
        return probes

    nf = f.size
    pressure, branch_flow, samples = _output_arrays(circuit, nf, out, plan)
    eta, worst = np.zeros(nf), np.zeros(nf, dtype=np.int64)  # the tree and loop paths' backward errors
    if method == "loops":
        fill_loops(circuit, loop_plan(circuit), f, chunk_size, kernels, pressure, branch_flow, samples, eta=eta,
                   row=worst)
    elif kernels is not None:
        _compiled_tree(kernels, circuit, plan, f, chunk_size, True, pressure, branch_flow,
                       np.empty(nf, dtype=complex), samples=samples, eta=eta, row=worst)
    else:
        for start in range(0, nf, chunk_size):
            chunk = slice(start, min(start + chunk_size, nf))
            excitation = assemble(circuit, f[chunk])
            for i in np.flatnonzero(excitation.omega == 0):
                check_steady(circuit, excitation, i)
            if method == "tree":
                p, q = solve_tree(circuit, excitation, order)
                if excitation.convective is not None:
                    from lineanalog.frequency.mean_flow import backward_error

                    eta[chunk], worst[chunk] = backward_error(circuit, excitation, p, q)
                else:
                    eta[chunk], worst[chunk] = residual.tree_backward_error(circuit, excitation, p, q)
            else:
                p, q = solve_sparse(circuit, excitation)
            pressure[chunk], branch_flow[chunk] = p, q
            samples[chunk] = flow_samples(circuit, excitation, p, q)
    if kernels is not None:  # the kernels it used are compiled: their stamps (the next job's route)
        kind_done(*(("loops",) if method == "loops" else ()))
    check_finite(circuit, f, pressure, samples)
    if method == "tree":  # the sparse path checks each frequency's backward error as it solves
        residual.check_backward_error(circuit, f, eta, worst, residual.tree_limit(circuit, kernels is not None))
    elif method == "loops":
        check_loops(circuit, loop_plan(circuit), f, eta, worst)
    solution = Solution(network=network, circuit=circuit, f=f, pressure_nodes=pressure, branch_flow=branch_flow,
                        flow_samples=samples, solver=method,
                        metadata={"backend": "compiled" if kernels is not None else "numpy", **choice})
    if estimate_error:
        from lineanalog.frequency.error_estimate import estimate_discretisation_error, refine_to_tolerance

        def again(*args, **options):
            # (the finer and refined solves are held to the limit given, not to the default, as the whole run is)
            return solve(*args, solver=solver, backend=backend, max_memory=max_memory, **options)

        estimate = estimate_discretisation_error(solution, again)
        if given_circuit is None:  # a circuit handed in is used as it is
            def check_memory(held, refined, cells, frequencies):  # (budget.check_refinement: looked up here)
                return budget.check_refinement(held, refined, cells, frequencies, max_memory)

            solution, estimate = refine_to_tolerance(solution, again, estimate, check_memory)
        solution.error_estimate = estimate
    return solution



def _mean_flow_route(circuit: Circuit, method: str, backend: str, outputs):
    """(method, backend, the choice record) for a circuit with mean flow: its branches are not reciprocal, which
    the compiled tree kernels and the loop method assume, so a tree goes to the numpy tree elimination and a graph
    with loops to the sparse LU; ``backend="compiled"`` and ``outputs`` other than "all" are refused."""
    if backend == "compiled":
        raise SolveError("a network with [source] mean_flow is solved by the numpy tree elimination or the sparse "
                         "LU (the compiled kernels assume reciprocal cells); use backend='auto' or 'numpy'")
    if not (isinstance(outputs, str) and outputs == "all"):
        raise SolveError("a network with [source] mean_flow is solved with outputs='all' only (the probes path "
                         "assumes reciprocal cells)")
    routed = method
    if method in ("auto", "loops"):
        routed = "tree" if circuit.is_tree else "sparse"
    record = {"mean_flow": f"{circuit.network.source.mean_flow:g} m^3/s split by the 0 Hz flows; "
                           f"{routed} solver, numpy (asked: solver={method}, backend={backend}); node values are the "
                           "total-pressure perturbation rho*H = P + rho*U*v",
              "pressure": "total head"}
    return routed, "numpy", record


def check_finite(circuit: Circuit, f: np.ndarray, pressure: np.ndarray, flow: np.ndarray) -> None:
    """Refuse a result with a NaN or an infinity, naming the first node (or flow sample) and frequency
    (:func:`lineanalog.frequency.residual.check_finite`)."""
    def sample(column):
        vessel = circuit.network.vessels[int(circuit.branch_vessel[circuit.sample_branch[column]])].name
        return f"vessel '{vessel}' (flow sample {column})"

    residual.check_finite(pressure, lambda column: f"node '{circuit.node_names[column]}'", "pressure", f)
    residual.check_finite(flow, sample, "flow", f)


def _output_arrays(circuit: Circuit, nf: int, out, plan):
    """(pressure, branch flow, flow samples) arrays to fill: ``out``'s when their shapes fit, else new ones.
    With T cells only, the flow samples are the branch flows themselves, so one array serves both."""
    shapes = ((nf, circuit.n_nodes), (nf, circuit.n_branches), (nf, circuit.sample_branch.size))
    if out is not None:
        arrays = (out.pressure_nodes, out.branch_flow, out.flow_samples)
        if any(a.shape != s or a.dtype != complex or not a.flags.c_contiguous for a, s in zip(arrays, shapes)):
            raise ValueError("out must be a Solution of the same circuit and number of frequencies")
        pressure, branch_flow, samples = arrays
    else:
        pressure = _result_array(shapes[0])
        branch_flow = _result_array(shapes[1])
        samples = None
    if plan is not None and plan.samples_are_branches:
        return pressure, branch_flow, branch_flow
    if samples is None or samples is branch_flow:
        samples = _result_array(shapes[2])
    return pressure, branch_flow, samples


def _result_array(shape) -> np.ndarray:
    """A complex array for the solve to fill: memory of a dropped result when :mod:`lineanalog.frequency.memory`'s pool
    has some, else a fresh one, up to 32 MiB with every page touched first, in order.

    On these virtual machines the first touch of a page is slow, and for arrays of some MB slower when it comes
    from the kernels' frequency-by-frequency stores (16 rows at a time, from two threads) than from one
    sequential fill: in the benchmark (ladder, all nodes) N = 1e3, F = 1000 went from 30–38 ms cold to 13–16 ms
    (warm 5–8 ms).  For larger arrays the fill was as often slower as faster (the cost of a fault there varies
    from run to run by 2× or more), so they are left to the kernels."""
    array, reused = memory.RESULTS.empty(shape)
    if not reused and array.nbytes <= 32 * 2**20:  # (a reused one has had its pages touched)
        array.fill(0.0)
    return array
