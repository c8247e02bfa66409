"""The size of a solve, estimated before anything is built, and the memory limit it must fit in.

A netlist can ask for more than a machine holds without a single unreasonable number: a tolerance of 1e-6 on a long
tapered tree, a frequency step of 1e-4 Hz, a stiffness that makes the wave speed tiny.  :func:`estimate` counts the
cells each vessel's rule gives (the same counts :func:`~lineanalog.circuit.cells.build_circuit` will use, before it
allocates anything) and bounds the bytes of the circuit, of the results asked for and of the solver's working
tables; :func:`check_budget` refuses a job above the limit with one message giving the numbers and what to change.

The limit is ``max_memory`` when given (bytes, or a string such as ``"4 GB"``), else :data:`DEFAULT_FRACTION` of
the memory the operating system reports available now (Linux ``MemAvailable``; where nothing is reported there is
no default limit).  The figures per cell were measured with tracemalloc on ladders of 10⁴–10⁵ cells and on the
55-artery tree; they are upper estimates of the arrays lineanalog makes, not of Python's or the libraries' own
overheads: the interpreter, numpy, SciPy, numba and its loaded kernels, which no estimate here counts (the peak
resident memory of a process that solved a tiny network at two frequencies with its error estimate, 2026-12-24:
56 MB on the numpy path, which a small ``lineanalog run`` takes, 172 MB with the tree kernels, 181 MB with the loop
kernel's; 28 MB for the imports of ``lineanalog run`` alone).

The tables of a chunk are counted at the numpy path's bound (``NUMPY_CHUNK_BYTES``,
:func:`~lineanalog.frequency.compiled_tree.chunk_length`), as the path is chosen only once the circuit is built;
the compiled path's are smaller.

With the error estimate, what a run holds at its peak is counted as the run makes it: the result arrays of the
solve; the finer solve's (three times the cells) one piece at a time, the largest piece
(:func:`~lineanalog.frequency.error_estimate.piece_length`, at most
:data:`~lineanalog.frequency.error_estimate.FINE_CHUNK_BYTES` or one block of frequencies), whose arrays the result
pool keeps after it (:mod:`lineanalog.frequency.memory`); the residual's temporaries
(:meth:`~lineanalog.frequency.solution.Solution.residual`, in chunks of frequencies); and, on a network with loops,
the loop kernel's scratch, kept for the next solve (:func:`loop_scratch_bytes`).  Writing results.npz makes no
copy of the results (:func:`lineanalog.io.results.write_npz`).

A refinement (:func:`~lineanalog.frequency.error_estimate.refine_to_tolerance`) is not counted up front: whether
one is made, and with how many cells, is known only once the first estimate is (counting every refinement the rule
might make at its worst had put the bifurcation, which holds 10 MB, at 318 MB).  Before each,
:func:`check_refinement` counts it with its real cell counts (:func:`refinement_estimate`: on the path the first
solve took, whose tables on the compiled path are bounded by its own rule) beside what the solutions before it and
their runs leave alive (:func:`held_bytes`), and where that passes the limit
the refinement is not made: the solution already solved, with its estimate, is returned, and a
:class:`~lineanalog.frequency.error_estimate.DiscretisationWarning` gives the numbers and what to change.  A warning,
not a refusal: the budget is kept either way, and the solution returned is a complete one whose estimate says how
far it is from the tolerance; refusing would throw away a result the budget allowed (the refinement's other stops,
:data:`~lineanalog.frequency.error_estimate.MAX_REFINEMENTS` and
:data:`~lineanalog.frequency.error_estimate.REFINEMENT_BYTES`, warn the same way).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

import numpy as np

from lineanalog.circuit.cells import cell_counts
from lineanalog.errors import LineanalogError, SolveError
from lineanalog.frequency.error_estimate import FINE_CHUNK_BYTES, PIECE_BLOCK, REFINEMENT, piece_length
from lineanalog.model.boundary import Open
from lineanalog.model.network import Network

__all__ = ["JobEstimate", "estimate", "memory_limit", "check_budget", "check_refinement", "held_bytes",
           "refinement_estimate", "compiled_tables", "loop_scratch_bytes",
           "parse_bytes", "DEFAULT_FRACTION"]

DEFAULT_FRACTION = 0.8
"""Of the memory available when the job starts."""

CIRCUIT_BYTES_PER_CELL = 450  # the circuit's arrays and the compiled plan, at peak while building (ladders)
CIRCUIT_BYTES_PER_VESSEL = 40_000  # per-vessel layouts, profiles, quadrature (the 55-artery tree: ~1 kB a cell)
WORK_BYTES_PER_UNKNOWN = 400  # sparse LU fill and the solver's per-node state, per node or branch
CHUNK_TABLE_BYTES = 256 << 20  # the element tables of one chunk of frequencies (see chunk_length)
RESIDUAL_ROWS_BYTES = 1 << 18  # Solution.residual's chunk: this many complex values a row of nodes, at most
RESIDUAL_ARRAYS = 16  # its temporaries of one chunk alive at once (tracemalloc, adan56 at 1000 f: 14 of 4.2 MB)
LOOP_THREADS = 2  # the loop kernel's scratch arrays: one per thread of a solve (frequency.loops._run_loop_kernel)
KEPT_TABLE_BYTES = 64 << 20  # the compiled path's chunk table kept for the next solve (compiled_tree._kept_table)

_UNITS = {"": 1, "b": 1, "k": 1e3, "kb": 1e3, "m": 1e6, "mb": 1e6, "g": 1e9, "gb": 1e9, "t": 1e12, "tb": 1e12,
          "kib": 1 << 10, "mib": 1 << 20, "gib": 1 << 30, "tib": 1 << 40}


@dataclass(frozen=True)
class JobEstimate:
    """Counts and bytes of one solve (upper estimates).

    Attributes
    ----------
    cells, nodes, branches, frequencies : int
    result_bytes : int
        The result arrays asked for (every node and branch at every frequency, or the sites only).
    circuit_bytes, work_bytes : int
        The circuit and plan (with the error estimate: its finer circuit too); the solver's tables and working
        arrays, and the residual's temporaries.
    error_estimate : bool
        Whether the error estimate's finer solve (three times the cells) is counted.
    fine_bytes : int
        The finer solve's largest piece of results (0 without the error estimate).
    fine_frequencies : int
        Frequencies in that piece.
    loop_bytes : int
        The loop kernel's scratch (of the solve and, with the estimate, of its finer solve; 0 for a tree), part of
        ``work_bytes``.
    transient_bytes : int
        The largest of the phases' transient arrays (a chunk's tables, the residual's temporaries), part of
        ``work_bytes``.
    """

    cells: int
    nodes: int
    branches: int
    frequencies: int
    result_bytes: int
    circuit_bytes: int
    work_bytes: int
    error_estimate: bool = False
    fine_bytes: int = 0
    fine_frequencies: int = 0
    loop_bytes: int = 0
    transient_bytes: int = 0

    @property
    def total_bytes(self) -> int:
        return self.result_bytes + self.circuit_bytes + self.work_bytes + self.fine_bytes

    def describe(self) -> str:
        """One line: counts and the memory they need."""
        loops = f" (of which the loop kernel's scratch {format_bytes(self.loop_bytes)})" if self.loop_bytes else ""
        extra = ""
        if self.error_estimate:
            extra = (f", error estimate {format_bytes(self.fine_bytes)} (its solve at 3x the cells in pieces of "
                     f"{self.fine_frequencies:,} frequencies)")
        return (f"{self.cells:,} cells, about {self.nodes:,} nodes, {self.frequencies:,} frequencies: about "
                f"{format_bytes(self.total_bytes)} (results {format_bytes(self.result_bytes)}, circuit "
                f"{format_bytes(self.circuit_bytes)}, solver {format_bytes(self.work_bytes)}{loops}{extra})")


def format_bytes(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def _round_up(n: float) -> float:
    """``n`` rounded up to the three significant digits :func:`format_bytes` shows, so that a limit read off the
    message is never below it."""
    if n <= 0:
        return n
    step = 10.0 ** (np.floor(np.log10(n)) - 2)
    return float(np.ceil(n / step) * step)


def parse_bytes(value) -> float:
    """Bytes from a number or a string such as ``"4 GB"``, ``"512MiB"`` or ``"2g"`` (decimal and binary units)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        number = float(value)
    else:
        match = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([A-Za-z]*)\s*", str(value))
        if match is None or match.group(2).lower() not in _UNITS:
            raise LineanalogError(f"a memory size is a number of bytes or a number with a unit (B, kB, MB, GB, TB, "
                                  f"KiB, MiB, GiB, TiB), got {value!r}")
        number = float(match.group(1)) * _UNITS[match.group(2).lower()]
    if not (np.isfinite(number) and number > 0):
        raise LineanalogError(f"a memory size must be positive and finite, got {value!r}")
    return number


def available_memory() -> float | None:
    """Bytes the operating system reports available (Linux ``MemAvailable``), or None where it reports nothing."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def memory_limit(max_memory=None) -> float | None:
    """The limit in bytes: ``max_memory`` when given, else :data:`DEFAULT_FRACTION` of the available memory."""
    if max_memory is not None:
        return parse_bytes(max_memory)
    available = available_memory()
    return None if available is None else DEFAULT_FRACTION * available


def estimate(network: Network, frequencies: int, f_max: float, *, shape: str | None = None, outputs="all",
             estimate_error: bool = False, cells=None, tables=None, kept_scratch: int | None = None) -> JobEstimate:
    """Counts and bytes of solving ``network`` at ``frequencies`` frequencies up to ``f_max`` Hz.

    ``cells`` (a per-vessel count) is used when the circuit is already built; otherwise each vessel's rule is
    evaluated as :func:`~lineanalog.circuit.cells.build_circuit` will.  With ``estimate_error`` the bytes are those
    of the peak of a run with the estimate, refinements apart (the module's docstring lists what is counted).

    :func:`check_refinement` counts a refinement with two more: ``tables`` (nodes, branches, frequencies, cells)
    → bytes of one chunk's tables, for the path the refinement is known to take (default: the numpy path's bound,
    :func:`_tables`); ``kept_scratch``, the loop kernel's scratch the runs before it keep (counted there), which the
    refinement's own solves use before they allocate more.
    """
    tables = tables or (lambda nodes, branches, rows, _cells: _tables(nodes, branches, rows))
    if cells is None:
        cells = cell_counts(network, f_max, shape)
    cells = np.asarray(cells, dtype=np.int64)
    n_cells = int(np.sum(cells, dtype=np.int64))
    frequencies = int(frequencies)
    nodes, branches = _unknowns(network, n_cells)
    all_nodes = isinstance(outputs, str) and outputs == "all"
    if all_nodes:
        result = _result_bytes(nodes, branches, frequencies)
    else:
        sites = 1 if isinstance(outputs, str) else len(outputs)
        result = 16 * frequencies * 4 * (sites + 1)
    circuit = _circuit_bytes(network, n_cells)
    work = WORK_BYTES_PER_UNKNOWN * (nodes + branches)
    # the transient arrays of one phase at a time: a chunk's tables while solving (the finer solve's pieces are
    # solves of their own, one chunk at a time), the residual's temporaries after the solve
    transient = [tables(nodes, branches, frequencies, cells), _residual_bytes(nodes, branches, frequencies)
                 if all_nodes else 0]
    # the loop kernel's scratch is kept for the next solve: the finer solve's replaces the first's, both alive for
    # the moment of the replacement (frequency.loops._loop_scratch), so both are counted
    loops = loop_scratch_bytes(network, cells, nodes)
    fine = fine_rows = 0
    if estimate_error:
        fine_nodes, fine_branches = _unknowns(network, REFINEMENT * n_cells)
        fine_rows, fine = _fine_piece(fine_nodes, fine_branches, frequencies)
        circuit += _circuit_bytes(network, REFINEMENT * n_cells)
        work += WORK_BYTES_PER_UNKNOWN * (fine_nodes + fine_branches)
        transient.append(tables(fine_nodes, fine_branches, fine_rows, REFINEMENT * cells))
        fine_loops = loop_scratch_bytes(network, REFINEMENT * cells, fine_nodes)
        if kept_scratch is not None:  # after the scratch kept from before: max(kept, first) + fine at once, at most
            loops = max(0, loops - kept_scratch) + fine_loops
        else:
            loops += fine_loops
    elif kept_scratch is not None:
        loops = max(0, loops - kept_scratch)
    work += max(transient) + loops
    return JobEstimate(cells=n_cells, nodes=nodes, branches=branches, frequencies=frequencies,
                       result_bytes=int(result), circuit_bytes=int(circuit), work_bytes=int(work),
                       error_estimate=estimate_error, fine_bytes=int(fine), fine_frequencies=int(fine_rows),
                       loop_bytes=int(loops), transient_bytes=int(max(transient)))


def loop_scratch_bytes(network: Network, cells, nodes: int) -> int:
    """An upper bound on the loop kernel's scratch for a circuit of ``nodes`` nodes with ``cells`` per vessel (0
    for a network without loops).

    The kernel takes :func:`lineanalog.frequency.kernels.loops._scratch_rows` rows of
    :data:`~lineanalog.frequency.error_estimate.PIECE_BLOCK` (its lanes) floats per thread, with the check and every
    node: 12 n + 8 n_a + (4 k − 2) n_key + 3 (2 k + 1) for n positions (the nodes), k chords (the network's loops),
    n_a positions that are chord ends or their ancestors in the spanning tree and n_key of them key rows (the root,
    the chords' ends, open ends, rows with other than one child among the ancestors), whose k + 1 columns the links
    between them do not carry; the check's rows of the chords' flows into the current laws are the chords' ends'
    (2 k) and a row of zeros.  The tree is chosen on the circuit, but every ancestor of a chord end lies on a cycle
    or on a path from the source to one: not in a part of the network that hangs off it as a tree.  So n_a is at
    most the nodes of the vessels left once vessels ending in a leaf (a node of one vessel or element, not the
    source) are taken off again and again: their cells, and one node per network node.  The ancestors' rows with no
    ancestor child are chord ends (at most 2 k), so at most 2 k − 1 rows have more than one: n_key ≤ 1 + 2 k +
    (2 k − 1) + the open ends.  On pwdb-baseline (8 loops, 5,586 cells) those bounds are 2,292 ancestors, of which
    2,223 are, and 32 key rows, all of which are; its scratch 22.4 MB against the kernel's 22.3 MB on two threads
    (three times the cells: 65.7 against 65.6 MB)."""
    k = network.loop_count()
    if k == 0:
        return 0
    kept = _core_vessels(network)
    ancestors = min(int(np.sum(np.asarray(cells, dtype=np.int64)[kept])) + len(network.nodes), nodes)
    opens = sum(isinstance(t, Open) for t in network.terminations.values())
    keys = min(4 * k + opens, ancestors)
    rows = 12 * nodes + 8 * ancestors + (4 * k - 2) * keys + 3 * (2 * k + 1)
    return LOOP_THREADS * 8 * PIECE_BLOCK * rows


def _core_vessels(network: Network) -> np.ndarray:
    """Indices of the vessels left when those with a leaf end (not the source's node) are removed until none is."""
    edges = [(v.proximal, v.distal) for v in network.vessels] + [e.nodes for e in network.between_elements]
    degree: dict = {}
    for u, v in edges:
        degree[u] = degree.get(u, 0) + 1
        degree[v] = degree.get(v, 0) + 1
    alive = [True] * len(edges)
    touching: dict = {}
    for i, (u, v) in enumerate(edges):
        touching.setdefault(u, []).append(i)
        touching.setdefault(v, []).append(i)
    source = network.source.node
    leaves = [node for node, d in degree.items() if d == 1 and node != source]
    while leaves:
        node = leaves.pop()
        for i in touching[node]:
            if alive[i]:
                alive[i] = False
                for end in edges[i]:
                    degree[end] -= 1
                    if degree[end] == 1 and end != source:
                        leaves.append(end)
    return np.flatnonzero(alive[:len(network.vessels)])


def _unknowns(network: Network, n_cells: int) -> tuple[int, int]:
    """(nodes, branches) of a circuit of ``n_cells`` cells: T cells have one node per cell inside each vessel, π
    one fewer; one branch per cell and one per vessel at most."""
    return n_cells + len(network.nodes), n_cells + len(network.vessels)


def _result_bytes(nodes: int, branches: int, frequencies: int) -> int:
    return 16 * frequencies * (nodes + 2 * branches)  # pressures, branch flows, flow samples (T cells: the flows)


def _circuit_bytes(network: Network, n_cells: int) -> int:
    return CIRCUIT_BYTES_PER_CELL * n_cells + CIRCUIT_BYTES_PER_VESSEL * len(network.vessels)


def _tables(nodes: int, branches: int, frequencies: int) -> int:
    # a chunk's tables: sixteen complex values per unknown and frequency, for up to 512 frequencies, within
    # CHUNK_TABLE_BYTES (frequency.compiled_tree.chunk_length; the compiled path's are smaller still)
    return min(CHUNK_TABLE_BYTES, 16 * 16 * (nodes + branches) * min(frequencies, 512))


def _residual_bytes(nodes: int, branches: int, frequencies: int) -> int:
    """Solution.residual's temporaries: chunks of RESIDUAL_ROWS_BYTES // nodes frequencies."""
    rows = min(frequencies, max(1, RESIDUAL_ROWS_BYTES // max(nodes, 1)))
    return RESIDUAL_ARRAYS * 16 * rows * max(nodes, branches)


def _fine_piece(nodes: int, branches: int, frequencies: int) -> tuple[int, int]:
    """(frequencies, bytes) of the finer solve's largest piece (error_estimate._finer_solve's own rule)."""
    columns = nodes + 2 * branches
    rows = min(frequencies, piece_length(frequencies, FINE_CHUNK_BYTES // (16 * columns)))
    return rows, 16 * rows * columns


def check_budget(job: JobEstimate, max_memory=None) -> None:
    """Refuse ``job`` when it needs more than the limit (:func:`memory_limit`), saying what to change."""
    limit = memory_limit(max_memory)
    if limit is None or job.total_bytes <= limit:
        return
    where = (f"the limit given, {format_bytes(limit)}" if max_memory is not None else
             f"{DEFAULT_FRACTION:.0%} of the memory available now, {format_bytes(limit)}")
    raise SolveError(f"the solve needs {job.describe()}; that is more than {where}. Ask for fewer outputs "
                     "(outputs='input' or a list of sites), fewer frequencies, or a "
                     "coarser discretisation (a larger [discretisation] tolerance, cells = N, or exact cells), "
                     + ("leave out the error estimate (--no-error-estimate), " if job.error_estimate else "")
                     + "or raise the limit (solve(..., max_memory=...), --max-memory)")


def check_refinement(held, network: Network, cells, f, max_memory=None) -> str | None:
    """None when a refinement of ``network`` to ``cells`` (per vessel) at frequencies ``f`` fits the limit
    (:func:`memory_limit`) beside the solutions ``held``, else the sentence saying why it is not made.

    Asked by :func:`~lineanalog.frequency.error_estimate.refine_to_tolerance` before each refinement (the solver
    hands it this function with its ``max_memory``), with the cell counts it would build: the sum of
    :func:`held_bytes` (what the solutions before it and their runs leave alive) and :func:`refinement_estimate`'s
    total (its solve, its estimate and its residual).  Each term bounds what it counts from above, so the sum
    bounds the peak from the check to the next (tests/frequency/test_budget.py: tracemalloc's peak of every array
    lineanalog makes, on refinements of PWDB and adan56 on the compiled path and of small networks on numpy's).
    Before 2026-12-24 19:00 every solution held was counted as its whole run (its finer circuit, the loop scratch
    of both its solves, a kept chunk table each) and the refinement's tables at the numpy path's bound whatever
    the path: PWDB's one refinement at 880 MB, where 314 MB of arrays are alive at its peak; now 511 MB."""
    limit = memory_limit(max_memory)
    if limit is None:
        return None
    before = held_bytes(held, f)
    job = refinement_estimate(held, network, cells, f)
    need = before + job.total_bytes
    if need <= limit:
        return None
    where = (f"the limit given, {format_bytes(limit)}" if max_memory is not None else
             f"{DEFAULT_FRACTION:.0%} of the memory available now, {format_bytes(limit)}")
    solutions = "solution before it holds" if len(held) == 1 else f"{len(held)} solutions before it hold"
    return (f"a refinement to {job.cells:,} cells was not made: it needs about {format_bytes(job.total_bytes)} "
            f"besides the {format_bytes(before)} that the {solutions}, {format_bytes(need)} in all, more than "
            f"{where}; raise the limit to {format_bytes(_round_up(need))} (--max-memory, solve(..., max_memory=...)) "
            "or ask for fewer frequencies to have it refined, or leave out the error estimate "
            "(--no-error-estimate) to skip the estimate and its refinements")


def _cells_of(solution) -> np.ndarray:
    return np.bincount(solution.circuit.cell_vessel, minlength=len(solution.circuit.network.vessels))


def held_bytes(held, f) -> int:
    """What the solutions ``held`` (each made with its estimate at frequencies ``f``) and what their runs left
    behind take while a refinement is made.

    Of each solution: its result arrays (their own bytes: they exist), its circuit and plan (its estimate's finer
    circuit is gone with the estimate) and the solver's per-node state, as :func:`estimate` counts them; and the
    finer solve's last piece, which the result pool keeps (:mod:`lineanalog.frequency.memory`; counted for each run,
    as a larger piece does not take a smaller one's memory).  Once, not per solution: what the kernels keep for the
    next solve in the calling thread, one buffer each, replaced by a larger one: the loop kernel's scratch (the
    largest of the runs', :func:`loop_scratch_bytes`) and the compiled path's chunk table (at most
    :data:`KEPT_TABLE_BYTES`; the numpy path keeps none)."""
    f = np.asarray(f, dtype=float)
    f_max = float(np.max(f))
    total = scratch = table = 0
    for solution in held:
        network, cells = solution.circuit.network, _cells_of(solution)
        job = estimate(network, f.size, f_max, estimate_error=True, cells=cells)
        arrays = {id(a): a.nbytes for a in (solution.pressure_nodes, solution.branch_flow, solution.flow_samples)}
        nodes, branches = _unknowns(network, job.cells)
        total += (sum(arrays.values()) + _circuit_bytes(network, job.cells)
                  + WORK_BYTES_PER_UNKNOWN * (nodes + branches) + job.fine_bytes)
        scratch = max(scratch, loop_scratch_bytes(network, REFINEMENT * cells, _unknowns(network, REFINEMENT
                                                                                           * job.cells)[0]),
                      loop_scratch_bytes(network, cells, nodes))
        if solution.metadata.get("backend") == "compiled" and solution.solver in ("tree", "loops"):
            bound, fine_nodes = compiled_tables(solution), _unknowns(network, REFINEMENT * job.cells)
            table = max(table, min(KEPT_TABLE_BYTES, max(bound(nodes, branches, f.size, cells),
                                                         bound(*fine_nodes, job.fine_frequencies, REFINEMENT * cells))))
    return int(total + scratch + table)


def refinement_estimate(held, network: Network, cells, f) -> JobEstimate:
    """The refinement of ``network`` to ``cells`` at ``f`` with its estimate, counted as :func:`estimate` counts a
    first run with two differences known once the solutions ``held`` exist: where they were solved by the compiled
    kernels, the refinement is too (numba is loaded then: ``solver._worth_compiling``), and its chunk tables are
    bounded by that path's rule (:func:`compiled_tables`) rather than the numpy path's; and the loop kernel's
    scratch kept from their runs (counted in :func:`held_bytes`) is used before more is allocated."""
    f = np.asarray(f, dtype=float)
    first = held[0]
    tables = None
    if all(s.metadata.get("backend") == "compiled" for s in held) and first.solver in ("tree", "loops"):
        tables = compiled_tables(first)
    kept = 0
    for solution in held:
        solution_cells = _cells_of(solution)
        n_cells = int(solution_cells.sum())
        kept = max(kept, loop_scratch_bytes(solution.network, solution_cells, _unknowns(solution.network,
                                                                                       n_cells)[0]),
                   loop_scratch_bytes(solution.network, REFINEMENT * solution_cells,
                                      _unknowns(solution.network, REFINEMENT * n_cells)[0]))
    return estimate(network, f.size, float(np.max(f)), estimate_error=True, cells=cells, tables=tables,
                    kept_scratch=kept)


def compiled_tables(solution):
    """A function (nodes, branches, frequencies, cells per vessel) → an upper bound on the bytes of one chunk's
    tables on the compiled path, for circuits of ``solution``'s network with other cell counts (a refinement, its
    estimate's finer circuit).

    The compiled path tabulates per frequency only what its loops cannot form
    (:func:`~lineanalog.frequency.compiled_tree.chunk_length`): columns for the terminations and elements
    (``plan.n_terminal_columns``, four per termination, eight more), one per branch with a tabulated series part
    or Womersley's R φ, one per node with a tabulated shunt part, eight per tabulated cell and, where φ is formed
    in numpy, eight per distinct area; 16 B each per frequency, in chunks of max(32, CHUNK_BYTES / (16 columns))
    frequencies, so at most max(CHUNK_BYTES, 16 × 32 columns) and 16 B × columns × frequencies.  Which cells are
    tabulated is decided by their kind, which is their vessel's (its wall, its losses, its shape and whether a flow
    sample shares its shunt, all kept by a refinement): so every cell of a vessel that has a tabulated cell in
    ``solution``'s circuit is counted as one (a branch, a node, eight columns, one more of each for the vessel's
    end), every cell of a vessel with a Womersley cell as one (a branch; eight columns for φ in numpy), and a
    vessel with neither adds nothing (tests/frequency/test_budget.py checks the bound on every bundled network in
    T, π and exact cells, and on their circuits of three times the cells).  The loop plan on PWDB tabulates none
    (its Voigt walls are formed in the kernel): the tables are the terminations' columns alone, 0.3 MB where the
    numpy path's bound had counted 256 MiB.  A Womersley tree the fused kernels take
    (:func:`~lineanalog.frequency.compiled_tree.fused_plan`) has no Womersley rows in its chunks' tables but where a
    chunk is one block of frequencies or less, which the tabulated path solves (its rows counted for at most
    :data:`~lineanalog.frequency.kernels.LANES` frequencies)."""
    from lineanalog.compiled import compiled_module
    from lineanalog.frequency.compiled_tree import CHUNK_BYTES, MIN_CHUNK, fused_plan, tree_plan
    from lineanalog.frequency.loops import loop_plan

    circuit = solution.circuit
    plan = loop_plan(circuit) if solution.solver == "loops" else tree_plan(circuit)
    vessels = len(circuit.network.vessels)
    tabulated = np.bincount(circuit.cell_vessel[plan.tabulated], minlength=vessels) > 0
    womersley = np.bincount(circuit.cell_vessel[circuit.cell_kinds().womersley], minlength=vessels) > 0
    numpy_phi = bool(plan.womersley_groups) and compiled_module("lineanalog.physics.bessel_ratio", 0.0) is None
    fixed = plan.n_terminal_columns + circuit.element_branch.size + 4 * len(circuit.network.terminations) + 8
    fused = fused_plan(circuit, plan)
    if fused:  # (fused_plan holds with the compiled φ loaded: numba is imported already)
        from lineanalog.frequency.kernels import LANES

    def chunk(columns, frequencies):
        # a chunk's rows × 16 columns B: at most all the frequencies, and at most CHUNK_BYTES unless MIN_CHUNK
        # rows pass it (bounds that grow with the columns, as its rows shrink where they grow)
        return min(16 * columns * frequencies, max(CHUNK_BYTES, 16 * columns * MIN_CHUNK))

    def tables(nodes, branches, frequencies, cells):
        cells = np.asarray(cells, dtype=np.int64)
        # a vessel's tabulated cells: a z and a y row each (its branches and nodes: cells + 1 at most) and eight
        # columns; its Womersley cells: a z row each, and eight columns for φ per area where numpy forms it
        tab, wom = int(np.sum(cells[tabulated] + 1)), int(np.sum(cells[womersley] + 1))
        columns = fixed + 10 * tab + wom + (8 * wom if numpy_phi else 0)
        if fused:
            return max(chunk(fixed + 10 * tab, frequencies), 16 * columns * min(frequencies, LANES))
        return chunk(columns, frequencies)

    return tables


