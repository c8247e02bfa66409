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
overheads.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

import numpy as np

from lineanalog.circuit.cells import cell_counts
from lineanalog.errors import LineanalogError, SolveError
from lineanalog.model.network import Network

__all__ = ["JobEstimate", "estimate", "memory_limit", "check_budget", "parse_bytes", "DEFAULT_FRACTION"]

DEFAULT_FRACTION = 0.8
"""Of the memory available when the job starts."""

CIRCUIT_BYTES_PER_CELL = 450  # the circuit's arrays and the compiled plan, at peak while building (ladders)
CIRCUIT_BYTES_PER_VESSEL = 40_000  # per-vessel layouts, profiles, quadrature (the 55-artery tree: ~1 kB a cell)
WORK_BYTES_PER_UNKNOWN = 400  # sparse LU fill and the solver's per-node state, per node or branch
CHUNK_TABLE_BYTES = 256 << 20  # the element tables of one chunk of frequencies (see chunk_length)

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
        The circuit and plan; the solver's tables and working arrays.
    error_estimate : bool
        Whether the second solve of the error estimate (three times the cells) is counted.
    """

    cells: int
    nodes: int
    branches: int
    frequencies: int
    result_bytes: int
    circuit_bytes: int
    work_bytes: int
    error_estimate: bool = False

    @property
    def total_bytes(self) -> int:
        return self.result_bytes + self.circuit_bytes + self.work_bytes

    def describe(self) -> str:
        """One line: counts and the memory they need."""
        extra = " with the error estimate's solve at 3x the cells" if self.error_estimate else ""
        return (f"{self.cells:,} cells, about {self.nodes:,} nodes, {self.frequencies:,} frequencies: about "
                f"{format_bytes(self.total_bytes)} (results {format_bytes(self.result_bytes)}, circuit "
                f"{format_bytes(self.circuit_bytes)}, solver {format_bytes(self.work_bytes)}){extra}")


def format_bytes(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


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
             estimate_error: bool = False, cells=None) -> JobEstimate:
    """Counts and bytes of solving ``network`` at ``frequencies`` frequencies up to ``f_max`` Hz.

    ``cells`` (a per-vessel count) is used when the circuit is already built; otherwise each vessel's rule is
    evaluated as :func:`~lineanalog.circuit.cells.build_circuit` will.
    """
    if cells is None:
        cells = cell_counts(network, f_max, shape)
    n_cells = int(np.sum(cells, dtype=np.int64))
    n_vessels = len(network.vessels)
    nodes = n_cells + len(network.nodes)  # T cells: one node per cell inside each vessel; π: one fewer
    branches = n_cells + n_vessels
    factor = 4 if estimate_error else 1  # the estimate's second solve has three times the cells
    if isinstance(outputs, str) and outputs == "all":
        result = 16 * frequencies * (nodes + 2 * branches)  # pressures, branch flows, flow samples
    else:
        sites = 1 if isinstance(outputs, str) else len(outputs)
        result = 16 * frequencies * 4 * (sites + 1)
    circuit = CIRCUIT_BYTES_PER_CELL * n_cells + CIRCUIT_BYTES_PER_VESSEL * n_vessels
    # a chunk's tables: sixteen complex values per unknown and frequency, for up to 512 frequencies, within
    # CHUNK_TABLE_BYTES (frequency.compiled_tree.chunk_length; the compiled path's are smaller still)
    tables = min(CHUNK_TABLE_BYTES, 16 * 16 * (nodes + branches) * min(int(frequencies), 512))
    work = factor * WORK_BYTES_PER_UNKNOWN * (nodes + branches) + tables
    return JobEstimate(cells=n_cells, nodes=nodes, branches=branches, frequencies=int(frequencies),
                       result_bytes=int(factor * result), circuit_bytes=int(factor * circuit), work_bytes=int(work),
                       error_estimate=estimate_error)


def check_budget(job: JobEstimate, max_memory=None) -> None:
    """Refuse ``job`` when it needs more than the limit (:func:`memory_limit`), saying what to change."""
    limit = memory_limit(max_memory)
    if limit is None or job.total_bytes <= limit:
        return
    where = (f"the limit given, {format_bytes(limit)}" if max_memory is not None else
             f"{DEFAULT_FRACTION:.0%} of the memory available now, {format_bytes(limit)}")
    raise SolveError(f"the solve needs {job.describe()}; that is more than {where}. Ask for fewer outputs "
                     "(outputs='input' or a list of sites), fewer frequencies, or a "
                     "coarser discretisation (a larger [discretisation] tolerance, cells = N, or exact cells), or "
                     "raise the limit (solve(..., max_memory=...), --max-memory)")
