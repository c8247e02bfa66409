"""A study: a base network, parameters, a sampling plan, outputs and how they are computed; built in Python or read
from a TOML study file.

A study file::

    [study]
    netlist = "stergiopulos1992-55"     # a bundled netlist, or a path relative to this file
    title = "What cf-PWV depends on"
    chunk_size = 8                      # variants per chunk (optional)

    [[parameter]]
    name = "aortic_stiffness"
    path = "vessel.*aorta*.stiffness"   # or a list of paths of the same field
    low = 0.5                           # a factor: dimensionless
    high = 2.0
    scale = "log"

    [[parameter]]
    name = "r2_n12"
    path = "termination.n12.r2"         # applied as a value: SI, or a quantity with its unit
    distribution = "normal"
    mean = "6e9 Pa*s/m^3"
    sd = "5e8 Pa*s/m^3"
    low = 0.0                           # truncation

    [sampling]
    method = "saltelli"                 # grid, lhs, sobol, saltelli, rows
    samples = 64
    seed = 1

    [outputs]
    names = ["cf_pwv", "pulse_pressure@root", "zin"]

    [analysis]
    frequencies = { start = 0, stop = 20, count = 41 }   # Hz; default the netlist's
    harmonics = 25
    samples = 100                       # times per beat of the waveforms
    inflow = "netlist"                  # the netlist's own (default; else the bundled one), "bundled", or a CSV

    [sensitivity]
    outputs = ["cf_pwv", "pulse_pressure@root"]         # Sobol' indices (method = "saltelli")
    confidence = 0.95

Every error names the study file, the table or parameter and the field (:class:`~lineanalog.errors.StudyError`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lineanalog.errors import LineanalogError, StudyError
from lineanalog.study.parameters import APPLY, FIELDS, PROFILE_FIELDS, Parameter, parse_path
from lineanalog.study.sampling import Sampling

__all__ = ["Study", "Analysis", "Sensitivity", "read_study", "parse_study", "resolve_inflow", "INFLOWS"]

INFLOWS = ("netlist", "bundled")
"""Named inflows of ``[analysis] inflow``; anything else is a CSV file."""

_TABLES = {
    "study": ("netlist", "title", "description", "chunk_size"),
    "parameter": ("name", "path", "apply", "low", "high", "scale", "distribution", "mean", "sd", "median", "sigma",
                  "levels", "values"),
    "sampling": ("method", "samples", "seed", "second_order", "file"),
    "outputs": ("names",),
    "analysis": ("frequencies", "harmonics", "samples", "inflow", "shape", "rescale_method"),
    "sensitivity": ("outputs", "confidence", "resamples"),
}


@dataclass(frozen=True)
class Analysis:
    """How each variant is computed.

    Parameters
    ----------
    frequencies : tuple of float, optional
        Hz, for ``zin``, ``reflection@`` and the first minimum of |Z_in|; default the netlist's own.
    harmonics : int
        Of the inflow, for the periodic steady state (waveforms and indices).
    samples : int
        Times per beat of the waveforms (``pressure@``, ``flow@``), plus the closing one.
    inflow : str, optional
        "netlist" (the default: the netlist's own ``[source] inflow``, else the bundled generic aortic inflow, as
        ``lineanalog pulse``), "bundled", or a CSV file (relative to the study file).
    shape : str, optional
        Cell shape override of every solve (``"T"``, ``"pi"``, ``"gamma"``, ``"exact"``).
    rescale_method : {"pwdb", "stretch"}
        How ``source.inflow.*`` (stroke volume, heart rate, cardiac output) rescales the inflow
        (:func:`lineanalog.time.inflow.rescale_inflow`).
    """

    frequencies: tuple | None = None
    harmonics: int = 25
    samples: int = 100
    inflow: str | None = None
    shape: str | None = None
    rescale_method: str = "pwdb"

    def __post_init__(self):
        if self.frequencies is not None:
            object.__setattr__(self, "frequencies", tuple(float(f) for f in np.ravel(self.frequencies)))

    def check(self, source=None) -> None:
        def error(message, key):
            return StudyError(message, source=source, where="[analysis]", field=key)

        from lineanalog.model.network import CELL_SHAPES

        if self.frequencies is not None:
            f = np.asarray(self.frequencies)
            if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < 0):
                raise error("must be finite, non-negative frequencies (Hz), at least one", "frequencies")
        for key in ("harmonics", "samples"):
            value = getattr(self, key)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise error(f"must be a positive integer, got {value!r}", key)
        if self.shape is not None and self.shape not in CELL_SHAPES:
            raise error(f"must be one of {', '.join(CELL_SHAPES)}, got {self.shape!r}", "shape")
        if self.rescale_method not in ("pwdb", "stretch"):
            raise error(f"must be 'pwdb' or 'stretch', got {self.rescale_method!r}", "rescale_method")


@dataclass(frozen=True)
class Sensitivity:
    """Sobol' indices of scalar ``outputs`` (``saltelli`` sampling): ``confidence`` the level of the bootstrap
    intervals, ``resamples`` their number."""

    outputs: tuple = ()
    confidence: float = 0.95
    resamples: int = 1000

    def __post_init__(self):
        object.__setattr__(self, "outputs", tuple([self.outputs] if isinstance(self.outputs, str) else self.outputs))

    def check(self, source=None) -> None:
        if not (isinstance(self.confidence, float) and 0 < self.confidence < 1):
            raise StudyError(f"must be a number between 0 and 1, got {self.confidence!r}", source=source,
                             where="[sensitivity]", field="confidence")
        if not isinstance(self.resamples, int) or isinstance(self.resamples, bool) or self.resamples < 10:
            raise StudyError(f"must be an integer of at least 10, got {self.resamples!r}", source=source,
                             where="[sensitivity]", field="resamples")


@dataclass
class Study:
    """A study.

    Parameters
    ----------
    network : Network, str or None
        The base network: a :class:`~lineanalog.model.network.Network`, a bundled netlist's name or a netlist path
        (relative to ``folder``); None for a study whose outputs are all Python callables.
    parameters : list of Parameter
    outputs : list of str or Output
        Output names (:mod:`lineanalog.study.outputs`) or callables.
    sampling : Sampling
    analysis : Analysis
    sensitivity : Sensitivity
    chunk_size : int, optional
        Variants per chunk: the unit of work handed to a worker, written to the results at once, and skipped on
        resuming once complete.  Default: the number of variants over 64, between 1 and 256.
    title, description : str
    source : str, optional
        The study file, for messages.
    folder : path, optional
        Where relative paths of the study are (the study file's folder; default the current folder).
    """

    network: object
    parameters: list
    outputs: list
    sampling: Sampling = field(default_factory=Sampling)
    analysis: Analysis = field(default_factory=Analysis)
    sensitivity: Sensitivity = field(default_factory=Sensitivity)
    chunk_size: int | None = None
    title: str = ""
    description: str = ""
    source: str | None = None
    folder: object = None

    def check(self) -> None:
        """The checks that need no network (:func:`lineanalog.study.runner.prepare` makes the others)."""
        source = self.source
        if not isinstance(self.parameters, (list, tuple)) or not all(isinstance(p, Parameter)
                                                                        for p in self.parameters):
            raise StudyError("parameters must be a list of Parameter", source=source, where="[[parameter]]")
        names = [p.name for p in self.parameters]
        for name in names:
            if names.count(name) > 1:
                raise StudyError("two parameters have this name", source=source, where=f"parameter '{name}'",
                                 field="name")
        for p in self.parameters:
            p.check(source)
        self.sampling.check(source)
        self.analysis.check(source)
        self.sensitivity.check(source)
        if self.chunk_size is not None and (not isinstance(self.chunk_size, int) or isinstance(self.chunk_size, bool)
                                            or self.chunk_size < 1):
            raise StudyError(f"must be a positive integer, got {self.chunk_size!r}", source=source,
                             where="[study]", field="chunk_size")

    def load_network(self):
        """The base network (a Network as given, else read from the bundled name or the path), or None."""
        if self.network is None or not isinstance(self.network, (str, Path)):
            return self.network
        from lineanalog import examples
        from lineanalog.io.netlist import read_netlist

        spec = str(self.network)
        path = Path(spec)
        if self.folder is not None and not path.is_absolute():
            path = Path(self.folder) / path
        if path.exists() or spec.endswith(".toml") or "/" in spec:
            if not path.exists():
                raise StudyError(f"no netlist file {path}", source=self.source, where="[study]", field="netlist")
            return read_netlist(path)
        try:
            return read_netlist(examples.path(spec))
        except KeyError as error:
            raise StudyError(f"no such file, and {error.args[0]}", source=self.source, where="[study]",
                             field="netlist") from None


def read_study(path) -> Study:
    """Read a TOML study file (module notes); relative paths in it are relative to its folder."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise StudyError(f"cannot read the study file: {error.strerror or error}", source=str(path)) from None
    return parse_study(text, source=str(path), folder=path.parent)


def parse_study(text: str, source: str = "<string>", *, folder=None) -> Study:
    """A :class:`Study` from the text of a study file."""
    from lineanalog.io import toml_reader

    try:
        document = toml_reader.loads(text)
    except toml_reader.DECODE_ERRORS as error:
        raise StudyError(f"not valid TOML: {error}", source=source) from None
    for key in document:
        if key not in _TABLES:
            raise StudyError(f"unknown table [{key}]; a study file has {', '.join(f'[{t}]' for t in _TABLES)}",
                             source=source, where=f"[{key}]")
    study = _table(document, "study", source)
    if "netlist" not in study:
        raise StudyError("names the base network: netlist = a bundled name or a netlist file", source=source,
                         where="[study]", field="netlist")
    raw = document.get("parameter", [])
    if not isinstance(raw, list) or not all(isinstance(p, dict) for p in raw) or not raw:
        raise StudyError("a study needs at least one [[parameter]] table", source=source, where="[[parameter]]")
    parameters = [_parameter(spec, k, source) for k, spec in enumerate(raw)]
    sampling_table = _table(document, "sampling", source)
    sampling = Sampling(**{k: (str(v) if k == "file" else v) for k, v in sampling_table.items()})
    outputs = _table(document, "outputs", source)
    names = outputs.get("names")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise StudyError("must be a list of output names", source=source, where="[outputs]", field="names")
    analysis = _analysis(_table(document, "analysis", source), source)
    sensitivity_table = _table(document, "sensitivity", source)
    if "confidence" in sensitivity_table and isinstance(sensitivity_table["confidence"], int):
        sensitivity_table["confidence"] = float(sensitivity_table["confidence"])
    sensitivity = Sensitivity(**sensitivity_table)
    for key in ("netlist", "title", "description"):
        if key in study and not isinstance(study[key], str):
            raise StudyError("must be a string", source=source, where="[study]", field=key)
    result = Study(network=study["netlist"], parameters=parameters, outputs=list(names), sampling=sampling,
                   analysis=analysis, sensitivity=sensitivity, chunk_size=study.get("chunk_size"),
                   title=study.get("title", ""), description=study.get("description", ""), source=source,
                   folder=folder)
    result.check()
    return result


def _table(document, name, source) -> dict:
    table = document.get(name, {})
    if not isinstance(table, dict):
        raise StudyError("must be a table", source=source, where=f"[{name}]")
    for key in table:
        if key not in _TABLES[name]:
            raise StudyError(f"unknown key; [{name}] takes {', '.join(_TABLES[name])}", source=source,
                             where=f"[{name}]", field=key)
    return dict(table)


def _parameter(spec: dict, index: int, source) -> Parameter:
    name = spec.get("name")
    paths = spec.get("path")
    if isinstance(paths, str):
        paths = [paths]
    where = f"parameter '{name}'" if isinstance(name, str) else f"parameter #{index + 1}"
    for key in spec:
        if key not in _TABLES["parameter"]:
            raise StudyError(f"unknown key; a [[parameter]] takes {', '.join(_TABLES['parameter'])}", source=source,
                             where=where, field=key)
    if not isinstance(paths, list) or not paths or not all(isinstance(p, str) for p in paths):
        raise StudyError("must be a path (vessel.<names>.<field>, termination.<nodes>.<field>, blood.<field>, "
                         "source.inflow.heart_rate) or a list of them", source=source, where=where, field="path")
    if name is None:
        if len(paths) > 1 or any(c in paths[0] for c in "*?["):
            raise StudyError("a parameter of a glob or of several paths needs a name", source=source, where=where,
                             field="name")
        name = paths[0]
    if not isinstance(name, str):
        raise StudyError("must be a string", source=source, where=where, field="name")
    where = f"parameter '{name}'"
    apply = spec.get("apply")
    if apply is not None and apply not in APPLY:
        raise StudyError(f"must be one of {', '.join(APPLY)}, got {apply!r}", source=source, where=where,
                         field="apply")
    kind, _, first_field = _parse(paths[0], name, source)
    factor = apply == "factor" or (apply is None and first_field in PROFILE_FIELDS)
    dimension = "dimensionless" if factor else FIELDS[kind][first_field]
    values = {}
    for key in ("low", "high", "mean", "sd", "median"):
        if key in spec:
            values[key] = _number(spec[key], dimension, source, where, key)
    if "sigma" in spec:
        values["sigma"] = _number(spec["sigma"], "dimensionless", source, where, "sigma")
    if "values" in spec:
        raw = spec["values"]
        if not isinstance(raw, list):
            raise StudyError("must be a list of levels", source=source, where=where, field="values")
        values["values"] = tuple(_number(v, dimension, source, where, "values") for v in raw)
    for key in ("scale", "distribution"):
        if key in spec:
            if not isinstance(spec[key], str):
                raise StudyError("must be a string", source=source, where=where, field=key)
            values[key] = spec[key]
    if "levels" in spec:
        values["levels"] = spec["levels"]
    try:
        return Parameter(name=name, path=tuple(paths), apply=apply, **values)
    except StudyError as error:
        raise StudyError(error.message, source=source, where=error.where, field=error.field) from None


def _parse(path, name, source):
    try:
        return parse_path(path, None, source)
    except StudyError as error:
        raise StudyError(error.message, source=source, where=f"parameter '{name}'", field="path") from None


def _number(value, dimension, source, where, key) -> float:
    """A number of the study file: SI (a factor when dimensionless), or a quantity with its unit."""
    from lineanalog.model import units

    if isinstance(value, str) and dimension == "dimensionless":
        raise StudyError(f"a factor is a plain number, got {value!r}", source=source, where=where, field=key)
    try:
        number = units.to_si(value, dimension)
    except LineanalogError as error:
        raise StudyError(str(error), source=source, where=where, field=key) from None
    if not math.isfinite(number):  # pragma: no cover - to_si refuses these
        raise StudyError("must be finite", source=source, where=where, field=key)
    return number


def _analysis(table: dict, source) -> Analysis:
    from lineanalog.model import units

    values = {}
    if "frequencies" in table:
        raw = table["frequencies"]
        where = "[analysis]"
        try:
            if isinstance(raw, dict):
                extra = set(raw) - {"start", "stop", "count"}
                if extra or not {"start", "stop", "count"} <= set(raw):
                    raise StudyError("a range is { start, stop, count }", source=source, where=where,
                                     field="frequencies")
                count = raw["count"]
                if not isinstance(count, int) or isinstance(count, bool) or count < 1:
                    raise StudyError(f"count must be a positive integer, got {count!r}", source=source, where=where,
                                     field="frequencies.count")
                start = units.to_si(raw["start"], "frequency")
                stop = units.to_si(raw["stop"], "frequency")
                values["frequencies"] = tuple(np.linspace(start, stop, count))
            elif isinstance(raw, list):
                values["frequencies"] = tuple(units.to_si(f, "frequency") for f in raw)
            else:
                raise StudyError("must be a list of frequencies or { start, stop, count }", source=source,
                                 where=where, field="frequencies")
        except StudyError:
            raise
        except LineanalogError as error:
            raise StudyError(str(error), source=source, where=where, field="frequencies") from None
    for key in ("harmonics", "samples", "inflow", "shape", "rescale_method"):
        if key in table:
            values[key] = table[key]
    if "inflow" in values and not isinstance(values["inflow"], str):
        raise StudyError("must be 'netlist', 'bundled' or a CSV file", source=source, where="[analysis]",
                         field="inflow")
    return Analysis(**values)


def resolve_inflow(analysis: Analysis, network, *, source=None, folder=None):
    """(label, (t, Q)) of the study's inflow; see :class:`Analysis`."""
    from lineanalog.io.waveforms import bundled_inflow_path, read_inflow

    choice = analysis.inflow or "netlist"
    try:
        if choice == "netlist":
            if network.source.inflow is not None:
                return f"{network.source.inflow_origin} (named by the netlist)", network.source.inflow_waveform()
            return "bundled generic aortic inflow (no inflow named in the netlist)", read_inflow(
                bundled_inflow_path())
        if choice == "bundled":
            return "bundled generic aortic inflow", read_inflow(bundled_inflow_path())
        path = Path(choice)
        if folder is not None and not path.is_absolute():
            path = Path(folder) / path
        return str(path), read_inflow(path)
    except (LineanalogError, OSError) as error:
        message = error.strerror if isinstance(error, OSError) and error.strerror else str(error)
        raise StudyError(message, source=source, where="[analysis]", field="inflow") from None


def replace(study: Study, **changes) -> Study:
    """``study`` with ``changes`` (:func:`dataclasses.replace`), checked."""
    new = dataclasses.replace(study, **changes)
    new.check()
    return new
