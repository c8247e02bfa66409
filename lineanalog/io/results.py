"""Result files of ``lineanalog run``: tidy CSV with units in the column names, and NPZ of complex arrays.

CSV files use a unit system (CGS or SI) chosen at the boundary; the NPZ is always SI.  Pressure is given at the
circuit nodes of each vessel (where the solve computes it); flow there is interpolated linearly between the flow
samples (cell boundaries), to the same second order as the cells.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from lineanalog import __version__
from lineanalog.io.files import atomic_path, atomic_write_text
from lineanalog.model import units

__all__ = ["write_csv_tables", "write_npz", "read_npz", "metadata", "csv_cell", "csv_text"]


def metadata(solution) -> dict:
    """What was solved and how: recorded in every result file."""
    network = solution.network
    return {
        "lineanalog_version": __version__,
        "netlist": network.origin,
        "title": network.title,
        "solver": solution.solver,
        "cell_shapes": sorted({layout.shape for layout in solution.circuit.layouts}),
        "cells": int(solution.circuit.n_cells),
        "losses": {v.name: {"viscous": v.viscous, "wall": v.wall, **v.wall_parameters} for v in network.vessels},
        "source": {"node": network.source.node, "kind": network.source.kind},
        "units": "SI",
    }


def _label(dimension, system):
    return units.unit_label(dimension, system).replace("/", "_per_").replace("^", "").replace("*", "_")


_FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def csv_cell(value):
    """A CSV cell that a spreadsheet shows as written: a text (a vessel, node or site name ...) starting with
    ``=``, ``+``, ``-``, ``@``, a tab or a carriage return would be read as a formula, so it gets a leading single
    quote.  Numbers, and texts that read as a number (``"-1.5e-3"``, ``"-inf"``), stay as they are.

    >>> [csv_cell(v) for v in ("=1+2", "@SUM(A1)", "-aorta", "aorta", "-1.5e-3", -2.0)]
    ["'=1+2", "'@SUM(A1)", "'-aorta", 'aorta', '-1.5e-3', -2.0]
    """
    if not isinstance(value, str) or not value.startswith(_FORMULA_STARTS):
        return value
    try:
        float(value)
    except ValueError:
        return "'" + value
    return value


def csv_text(header, rows) -> str:
    """A CSV table (header and rows, quoted where needed, ``\\n`` line ends), every cell through
    :func:`csv_cell`.  Every CSV file lineanalog writes goes through here."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([csv_cell(cell) for cell in header])
    writer.writerows([csv_cell(cell) for cell in row] for row in rows)
    return buffer.getvalue()


def _csv_field(text: str) -> str:
    """One text cell as :func:`csv_text` writes it (formula guard, then quoted where the csv module would)."""
    return csv_text([text], [])[:-1]


ALONG_ROWS_BY_DEFAULT = 100_000
"""``along_vessels.csv`` is written by default only up to this many rows (frequencies × circuit nodes): formatting
costs about 5 µs a row (it was 25 µs when each cell was formatted from a numpy scalar), 0.5 s at this limit, and
results.npz holds every node anyway."""


def along_rows(solution) -> int:
    """Rows ``along_vessels.csv`` would have: frequencies × pressure nodes of all vessels."""
    return int(solution.f.size * sum(layout.pressure_nodes.size for layout in solution.circuit.layouts))


def write_csv_tables(solution, directory, system: str = "CGS", along: bool = True) -> list[Path]:
    """Write ``input_impedance.csv`` and, with ``along``, ``along_vessels.csv`` into ``directory``; returns the
    paths."""
    directory = Path(directory)
    f = solution.f
    to = {d: units.from_si(1.0, d, units.unit_label(d, system)) for d in ("pressure", "flow", "length",
                                                                          "resistance")}
    z = solution.input_impedance()
    rl = _label("resistance", system)
    header = ["f_Hz", f"Zin_real_{rl}", f"Zin_imag_{rl}", f"Zin_modulus_{rl}", "Zin_phase_deg"]
    rows = [[f"{fi:.10g}", f"{zi.real * to['resistance']:.10g}", f"{zi.imag * to['resistance']:.10g}",
             f"{abs(zi) * to['resistance']:.10g}", f"{np.degrees(np.angle(zi)):.10g}"] for fi, zi in zip(f, z)]
    paths = [directory / "input_impedance.csv"]
    atomic_write_text(paths[0], csv_text(header, rows))
    if not along:
        return paths

    pl, ql, ll = _label("pressure", system), _label("flow", system), _label("length", system)
    header = ["f_Hz", "vessel", f"s_{ll}", "node", f"P_real_{pl}", f"P_imag_{pl}", f"P_modulus_{pl}", "P_phase_deg",
              f"Q_real_{ql}", f"Q_imag_{ql}"]
    chunks = [csv_text(header, [])]
    circuit = solution.circuit
    # Every column of a vessel formed as an array and the rows formatted from Python floats in one %-format each:
    # the same text as formatting numpy scalars cell by cell (f"{x:.10g}" and "%.10g" % x agree for every float,
    # nan and inf included), at a tenth of the cost.  Names are quoted once per vessel, as csv_text would.
    row_format = "%.10g,{vessel},%.10g,%s,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g\n"
    for vessel in solution.network.vessels:
        s, p = solution.pressure_profile(vessel.name)
        q = solution.flow(vessel.name, s)
        nodes = [_csv_field(circuit.node_names[i]) if circuit.node_vessel[i] < 0 else "" for i in
                 circuit.layout(vessel.name).pressure_nodes]
        pk, qk = p * to["pressure"], q * to["flow"]
        columns = [np.repeat(f, s.size), np.tile(s * to["length"], f.size), np.tile(np.arange(s.size), f.size),
                   pk.real.ravel(), pk.imag.ravel(), np.abs(pk).ravel(), np.degrees(np.angle(pk)).ravel(),
                   qk.real.ravel(), qk.imag.ravel()]
        fmt = row_format.replace("{vessel}", _csv_field(vessel.name).replace("%", "%%"))
        chunks.append("".join(fmt % (fi, sk, nodes[k], *rest) for fi, sk, k, *rest in
                              zip(*(column.tolist() for column in columns))))
    paths.append(directory / "along_vessels.csv")
    atomic_write_text(paths[1], "".join(chunks))
    return paths


def write_npz(solution, path) -> Path:
    """Complex arrays (SI) with labels and metadata, frequency-first: the file :func:`numpy.savez` writes (see
    :func:`_write_npz`); read it with :func:`read_npz`.

    ``f_Hz`` (nf,); ``pressure_Pa`` (nf, nodes) at the circuit nodes (``node_names``, ``node_vessel``,
    ``node_position_m``); ``branch_flow_m3_per_s`` (nf, branches), positive ``branch_from`` → ``branch_to``;
    ``flow_samples_m3_per_s`` (nf, samples), the flow at every vessel's cell boundaries
    (:attr:`~lineanalog.circuit.cells.VesselLayout.flow_positions`); ``input_impedance_Pa_s_per_m3`` (nf,);
    ``vessel_names``; ``metadata`` (JSON text, :func:`metadata`).

    Where the flow samples are the branch flows themselves — T cells, whose boundaries are their branches, one
    sample per branch in branch order (the compiled path then holds one array for both), and every value the same
    bit for bit — ``flow_samples_m3_per_s`` is not written a second time: the metadata's ``flow_samples_m3_per_s``
    names the array that holds them (``"branch_flow_m3_per_s"``) and :func:`read_npz` gives them under their own
    name.  A third of the file and of its writing (adan56 at 1000 frequencies: 340 → 227 MB)."""
    circuit = solution.circuit
    record = metadata(solution)
    same = _samples_are_branch_flows(solution)
    if same:
        record["flow_samples_m3_per_s"] = "branch_flow_m3_per_s"
    arrays = dict(
        f_Hz=solution.f, pressure_Pa=solution.pressure_nodes, branch_flow_m3_per_s=solution.branch_flow,
        **({} if same else {"flow_samples_m3_per_s": solution.flow_samples}),
        input_impedance_Pa_s_per_m3=solution.input_impedance(),
        node_names=np.array(circuit.node_names), node_vessel=circuit.node_vessel,
        node_position_m=circuit.node_position, branch_from=circuit.branch_from, branch_to=circuit.branch_to,
        vessel_names=np.array(solution.network.vessel_names),
        metadata=np.array(json.dumps(record)))
    with atomic_path(path) as temporary:
        with open(temporary, "wb") as handle:
            _write_npz(handle, arrays)
    return Path(path)


def _samples_are_branch_flows(solution) -> bool:
    """Whether the flow samples are the branch flows, sample k being branch k, bit for bit (signed zeros and NaN
    payloads too: compared as integers)."""
    samples, flows = solution.flow_samples, solution.branch_flow
    if samples is flows:
        return True
    circuit = solution.circuit
    if samples.shape != flows.shape or not (np.all(circuit.sample_node < 0)
                                            and np.array_equal(circuit.sample_branch, np.arange(flows.shape[1]))):
        return False
    if not (samples.dtype == flows.dtype == complex and samples.flags.c_contiguous and flows.flags.c_contiguous):
        return False
    return bool(np.array_equal(samples.view(np.int64), flows.view(np.int64)))


def read_npz(path) -> dict:
    """The arrays of a ``results.npz`` (:func:`write_npz`) by name, ``metadata`` decoded from its JSON, and
    ``flow_samples_m3_per_s`` given where the file holds them under another name (the metadata's
    ``flow_samples_m3_per_s``: T cells' flow samples are their branch flows, written once): the same array
    object, the numbers written, bit for bit.  Files written before 0.2.0, which hold it under its own name, read
    the same.

    >>> import tempfile, pathlib, lineanalog
    >>> solution = lineanalog.solve(lineanalog.examples.load("bifurcation"))
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "results.npz"
    >>> results = read_npz(write_npz(solution, path))
    >>> bool(np.array_equal(results["flow_samples_m3_per_s"], solution.flow_samples))
    True
    >>> results["metadata"]["units"]
    'SI'
    """
    with np.load(path, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    record = json.loads(str(arrays["metadata"]))
    arrays["metadata"] = record
    held_as = record.get("flow_samples_m3_per_s")
    if "flow_samples_m3_per_s" not in arrays and held_as in arrays:
        arrays["flow_samples_m3_per_s"] = arrays[held_as]
    return arrays


def _write_npz(handle, arrays: dict) -> None:
    """What ``np.savez(handle, **arrays)`` writes — a zip archive, stored (uncompressed: complex results compress
    by a quarter only, at 20x the time), of one ``NAME.npy`` per array, zip64 forced — without its copies: savez
    hands each array to zipfile in 16 MiB pieces, each first copied into nditer's buffer and then again by
    ``tobytes``, where a contiguous numeric array's own memory can be handed over as it is (adan56 at 1000
    frequencies, 100 MB: the writing's CPU time about halves; zipfile's CRC-32 of every byte remains, since the
    format records it and readers check it).  The same .npy header (:func:`numpy.lib.format.write_array`
    chooses version 1.0 for any numeric dtype's header) and the same bytes in the same order, so the file is
    savez's (tests/io/test_outputs.py compares them); other arrays (text, objects) go through
    :func:`numpy.lib.format.write_array` as in savez."""
    import zipfile

    from numpy.lib import format as npy

    with zipfile.ZipFile(handle, mode="w", compression=zipfile.ZIP_STORED, allowZip64=True) as archive:
        for name, value in arrays.items():
            value = np.asanyarray(value)
            with archive.open(name + ".npy", "w", force_zip64=True) as member:
                c_order, f_order = value.flags.c_contiguous, value.flags.f_contiguous
                if value.dtype.kind in "biufc" and value.dtype.isnative and value.size and (c_order or f_order):
                    npy.write_array_header_1_0(member, npy.header_data_from_array_1_0(value))
                    # a Fortran-ordered array's bytes are those of its C-ordered transpose
                    member.write(memoryview(value if c_order else value.T).cast("B"))
                else:
                    npy.write_array(member, value)
