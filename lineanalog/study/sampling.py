"""Sampling plans: the parameter sets (variants) of a study, all made before any is computed.

Every plan but ``grid`` and ``rows`` draws points u in the unit hypercube and maps each coordinate through its
parameter's inverse distribution function (:meth:`~lineanalog.study.parameters.Parameter.ppf`), so one mapping
serves every plan:

``grid``
    The full factorial of each parameter's levels (:meth:`~lineanalog.study.parameters.Parameter.grid`), the first
    parameter varying slowest.
``lhs``
    Latin hypercube, :class:`scipy.stats.qmc.LatinHypercube` (``samples`` points, ``seed``).
``sobol``
    Scrambled Sobol' points, :class:`scipy.stats.qmc.Sobol` (``samples`` points, a power of two, ``seed``).
``saltelli``
    SALib's Saltelli scheme for Sobol' indices (:func:`SALib.sample.sobol.sample`, scrambled, ``seed``):
    ``samples`` = N base points (a power of two) give N (D + 2) variants, or N (2D + 2) with ``second_order``.  The
    variants are in SALib's order, which :func:`lineanalog.study.sensitivity.sobol_indices` relies on.
``rows``
    The rows of a CSV file (``file``), one column per parameter, headed by its name (optionally ``name [unit]``
    for a parameter applied as a value).

The seed is used once, here: the variants' computations are deterministic, so results do not depend on how the
variants are split into chunks or among workers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lineanalog.errors import LineanalogError, StudyError

__all__ = ["Sampling", "METHODS", "sample", "saltelli_problem", "saltelli_points"]

METHODS = ("grid", "lhs", "sobol", "saltelli", "rows")


@dataclass(frozen=True)
class Sampling:
    """How the variants are chosen.

    Parameters
    ----------
    method : {"grid", "lhs", "sobol", "saltelli", "rows"}
    samples : int, optional
        Points of ``lhs`` and ``sobol``; the base N of ``saltelli``.  Not used by ``grid`` and ``rows``.
    seed : int
        Of ``lhs``, ``sobol`` and ``saltelli`` (and of the Sobol' indices' bootstrap).
    second_order : bool
        ``saltelli`` only: also the samples for second-order indices.
    file : str or path, optional
        ``rows``: the CSV file.
    """

    method: str = "lhs"
    samples: int | None = None
    seed: int = 0
    second_order: bool = False
    file: str | Path | None = None

    def check(self, source: str | None = None) -> None:
        def error(message, field):
            return StudyError(message, source=source, where="[sampling]", field=field)

        if self.method not in METHODS:
            raise error(f"must be one of {', '.join(METHODS)}, got {self.method!r}", "method")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise error(f"must be a non-negative integer, got {self.seed!r}", "seed")
        if self.method in ("lhs", "sobol", "saltelli"):
            if not isinstance(self.samples, int) or isinstance(self.samples, bool) or self.samples < 1:
                raise error(f"method '{self.method}' needs a positive integer number of samples, got "
                            f"{self.samples!r}", "samples")
            if self.method in ("sobol", "saltelli") and self.samples & (self.samples - 1):
                below = 2 ** int(math.log2(self.samples))
                raise error(f"method '{self.method}' needs a power of two (its balance properties), got "
                            f"{self.samples}; {below} or {2 * below}", "samples")
        if self.method in ("grid", "rows") and self.samples is not None:
            # refused, not ignored: a user who wrote samples = 4 for a grid expects 4 of something
            makes = ("each parameter's 'levels' (default 3) or 'values' make the grid" if self.method == "grid"
                     else "the CSV file's rows are the variants")
            raise error(f"method '{self.method}' takes no samples ({makes}), got {self.samples!r}", "samples")
        if self.method == "rows" and not self.file:
            raise error("method 'rows' needs the CSV file of the variants", "file")
        if self.second_order and self.method != "saltelli":
            raise error("second_order belongs to method 'saltelli'", "second_order")


def sample(parameters, sampling: Sampling, *, source: str | None = None, folder=None) -> np.ndarray:
    """The variants' parameter values, (n, number of parameters), in the parameters' order and SI (or factors).

    Parameters
    ----------
    parameters : list of Parameter
    sampling : Sampling
    source : str, optional
        The study file, for messages.
    folder : path, optional
        Where a relative ``rows`` file is (the study file's folder).
    """
    sampling.check(source)
    d = len(parameters)
    if d == 0:
        raise StudyError("a study needs at least one parameter", source=source, where="[[parameter]]")
    method = sampling.method
    if method == "grid":
        for p in parameters:
            if p.values is None and p.low is None and (p.distribution or "uniform") == "uniform":
                raise p.error("a grid needs levels over a range, or values", "values", source)
        levels = [p.grid() for p in parameters]
        mesh = np.meshgrid(*levels, indexing="ij")
        return np.column_stack([m.ravel() for m in mesh])
    if method == "rows":
        return _rows(parameters, sampling, source, folder)
    for p in parameters:
        if p.values is not None and p.low is None and p.distribution is None:
            raise p.error(f"grid values only serve method 'grid'; method '{method}' needs a range or a "
                          "distribution", "values", source)
    if method == "lhs":
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d, rng=np.random.default_rng(sampling.seed)).random(sampling.samples)
    elif method == "sobol":
        from scipy.stats import qmc

        u = qmc.Sobol(d, scramble=True, rng=np.random.default_rng(sampling.seed)).random(sampling.samples)
    else:
        u = saltelli_points(d, sampling.samples, second_order=sampling.second_order, seed=sampling.seed)
    return np.column_stack([p.ppf(u[:, j]) for j, p in enumerate(parameters)])


def saltelli_problem(d: int) -> dict:
    """SALib's problem of ``d`` inputs on the unit interval: the study maps them through the parameters' own
    distributions, which leaves Saltelli's estimators unchanged (they need independent draws from the inputs'
    distributions, whatever those are)."""
    return {"num_vars": d, "names": [f"u{j}" for j in range(d)], "bounds": [[0.0, 1.0]] * d}


def saltelli_points(d: int, n: int, *, second_order: bool = False, seed: int = 0) -> np.ndarray:
    """SALib's Saltelli points in the unit hypercube: n (d + 2) rows, or n (2d + 2) with ``second_order``."""
    from SALib.sample import sobol

    return sobol.sample(saltelli_problem(d), n, calc_second_order=second_order, scramble=True, seed=seed)


def _rows(parameters, sampling: Sampling, source, folder) -> np.ndarray:
    import csv

    from lineanalog.model import units

    path = Path(sampling.file)
    if folder is not None and not path.is_absolute():
        path = Path(folder) / path
    where = f"rows file {path}"
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as error:
        raise StudyError(f"cannot read {path}: {error.strerror or error}", source=source, where="[sampling]",
                         field="file") from None
    reader = csv.reader(line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#"))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise StudyError("is empty; it needs a header naming the parameters and one row per variant",
                         source=source, where=where) from None
    columns, factors = {}, {}
    for k, cell in enumerate(header):
        name, unit = cell, None
        if cell.endswith("]") and "[" in cell:
            name, unit = cell[:-1].split("[", 1)
            name, unit = name.strip(), unit.strip()
        columns[name] = k
        factors[name] = unit
    by_name = {p.name: p for p in parameters}
    for name in columns:
        if name not in by_name:
            raise StudyError(f"column '{name}' names no parameter; parameters are: {', '.join(by_name)}",
                             source=source, where=where, field="header")
    scale = []
    for p in parameters:
        if p.name not in columns:
            raise StudyError(f"no column for parameter '{p.name}'", source=source, where=where, field="header")
        unit = factors[p.name]
        if unit and p.dimension == "dimensionless" and unit != "1":
            raise p.error(f"is a factor (dimensionless), but the rows file gives it in [{unit}]", "unit", source)
        try:
            scale.append(units.to_si(f"1 {unit}", p.dimension) if unit else 1.0)
        except LineanalogError as error:
            raise StudyError(f"column '{p.name}': {error}", source=source, where=where, field="header") from None
    values = []
    for number, row in enumerate(reader, start=2):
        if len(row) != len(header):
            raise StudyError(f"has {len(row)} cells where the header has {len(header)}", source=source,
                             where=f"{where}, row {number}")
        record = []
        for p, factor in zip(parameters, scale):
            cell = row[columns[p.name]].strip()
            try:
                x = float(cell)
            except ValueError:
                raise StudyError(f"cannot read {cell!r} as a number", source=source,
                                 where=f"{where}, row {number}", field=p.name) from None
            if not math.isfinite(x):
                raise StudyError(f"must be finite, got {cell!r}", source=source, where=f"{where}, row {number}",
                                 field=p.name)
            record.append(x * factor)
        values.append(record)
    if not values:
        raise StudyError("has a header but no rows", source=source, where=where)
    return np.asarray(values, dtype=float)

