"""Reading waveform files: a time column and one quantity (an inflow Q(t) over one beat), with clear errors.

Format
------
- Lines that are empty or start with ``#`` are comments.
- An optional header line names the two columns with their units in brackets or parentheses, e.g.
  ``t [s],Q [ml/s]`` or ``time (ms); flow (l/min)``.  The first column must be time (a name starting with ``t``)
  and the second the quantity (for an inflow, a name starting with ``Q`` or ``flow``); units come from the closed
  table of :mod:`lineanalog.model.units`.
- Without a header the columns are SI (s and m³/s), the convention of openBF's ``*_inlet.dat`` files.
- Each data line holds exactly two numbers, separated by a comma, a semicolon, a tab or spaces (with spaces, a
  header's bracketed unit stays with its name: ``t [s] Q [ml/s]``); the times increase strictly; at least two
  lines and at most :data:`MAX_WAVEFORM_ROWS`, in a file of at most :data:`MAX_WAVEFORM_BYTES`; every value finite.

Every problem raises :class:`~lineanalog.errors.InputFileError` naming the file, the line and what was expected.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from lineanalog.errors import InputFileError, UnitError
from lineanalog.model import units

__all__ = ["read_inflow", "parse_inflow", "read_waveform", "parse_waveform", "bundled_inflow_path",
           "bundled_inflow"]

MAX_WAVEFORM_ROWS = 100_000
"""The most rows a waveform may have: one beat sampled at 100 kHz (the bundled inflows have a few hundred; a
periodic solve keeps half as many harmonics, each a solve of the network)."""
MAX_WAVEFORM_BYTES = 8 << 20
"""The largest waveform file read (100,000 rows of two 17-digit numbers are about 4 MB)."""

_HEADER_COLUMN = re.compile(r"^\s*([A-Za-z_][\w .-]*?)\s*(?:\[([^\]]*)\]|\(([^)]*)\))\s*$")
_NAMES = {"flow": ("q", "flow"), "pressure": ("p", "pressure")}


def bundled_inflow_path() -> Path:
    """The bundled typical aortic inflow (``lineanalog/data/aortic_inflow.csv``; source in its header)."""
    return Path(__file__).resolve().parent.parent / "data" / "aortic_inflow.csv"


def bundled_inflow() -> tuple[np.ndarray, np.ndarray]:
    """(t in s, Q in m³/s) of the bundled typical aortic inflow over one beat (period 0.955 s).

    >>> t, q = bundled_inflow()
    >>> round(float(t[-1]), 3), round(float(np.trapezoid(q, t) / t[-1]) * 1e6, 1)   # s, ml/s
    (0.955, 103.1)
    """
    return read_inflow(bundled_inflow_path())


def read_inflow(path) -> tuple[np.ndarray, np.ndarray]:
    """Read an inflow file: (t in s, Q in m³/s).  See the module notes for the format."""
    return read_waveform(path, "flow")


def parse_inflow(text: str, source: str = "<string>") -> tuple[np.ndarray, np.ndarray]:
    """Parse inflow text: (t in s, Q in m³/s)."""
    return parse_waveform(text, "flow", source)


def read_waveform(path, dimension: str = "flow") -> tuple[np.ndarray, np.ndarray]:
    """Read a two-column waveform file of time and ``dimension`` ("flow" or "pressure"), in SI."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_WAVEFORM_BYTES:
            raise InputFileError(f"{path}: {size:,} bytes, more than a waveform file may have "
                                 f"({MAX_WAVEFORM_BYTES:,}; at most {MAX_WAVEFORM_ROWS:,} rows)")
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputFileError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise InputFileError(f"{path}: is a folder, not a waveform file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputFileError(f"{path}: cannot read the file ({error})") from None
    return parse_waveform(text, dimension, str(path))


def _split(line: str) -> list[str]:
    for delimiter in (",", ";", "\t"):
        if delimiter in line:
            return [field.strip() for field in line.split(delimiter)]
    fields = []
    for token in line.split():  # spaces: a bracketed unit belongs to the name before it ("t [s] Q [ml/s]")
        if fields and token[:1] in "[(" and _number(fields[-1]) is None:
            fields[-1] += " " + token
        else:
            fields.append(token)
    return fields


def _number(text: str):
    try:
        value = float(text)
    except ValueError:
        return None
    return value


def parse_waveform(text: str, dimension: str = "flow", source: str = "<string>") -> tuple[np.ndarray, np.ndarray]:
    """Parse waveform text (see the module notes); returns (t, values) in SI."""
    if dimension not in _NAMES:
        raise ValueError(f"dimension must be one of {', '.join(_NAMES)}")
    quantity = "an inflow" if dimension == "flow" else "a pressure waveform"
    example = "t [s],Q [ml/s]" if dimension == "flow" else "t [s],P [mmHg]"
    time_factor, value_factor = 1.0, 1.0
    header_seen = False
    times, values, lines = [], [], []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = _split(line)
        numeric = [_number(f) for f in fields]
        where = f"{source}: line {number}"
        if not times and not header_seen and any(v is None for v in numeric):
            time_factor, value_factor = _header(fields, dimension, where, example)
            header_seen = True
            continue
        if len(fields) != 2:
            raise InputFileError(f"{where}: expected two columns (time, then {dimension}), found {len(fields)}: "
                                 f"{_cut(line)}; {quantity} has exactly two columns, e.g. a header '{example}' and "
                                 "rows '0.0,1.3'")
        if len(times) == MAX_WAVEFORM_ROWS:
            raise InputFileError(f"{where}: more than {MAX_WAVEFORM_ROWS:,} rows; {quantity} over one beat needs "
                                 "far fewer (a few hundred resolve it)")
        for column, (field, value) in enumerate(zip(fields, numeric)):
            name = "time" if column == 0 else dimension
            if value is None:
                raise InputFileError(f"{where}: {name} {_cut(field)} is not a number")
            if not math.isfinite(value):
                raise InputFileError(f"{where}: {name} is {_cut(field)}; every value must be a finite number")
        t, v = numeric[0] * time_factor, numeric[1] * value_factor
        if times and not t > times[-1]:
            raise InputFileError(f"{where}: time {numeric[0]:g} is not after the previous line's "
                                 f"{times[-1] / time_factor:g} (line {lines[-1]}); times must increase strictly")
        times.append(t)
        values.append(v)
        lines.append(number)
    if not times:
        raise InputFileError(f"{source}: no data lines; expected {quantity} as rows of time and {dimension}, e.g. "
                             f"'{example}' then '0.0,1.3'")
    if len(times) < 2:
        raise InputFileError(f"{source}: line {lines[0]}: only one data line; {quantity} over one beat needs at "
                             "least two (its first and last rows span the period)")
    return np.array(times), np.array(values)


def _cut(text: str, limit: int = 60) -> str:
    """repr of a field or line for a message, cut to ``limit`` characters."""
    return repr(text) if len(text) <= limit else f"{text[:limit]!r}… ({len(text):,} characters)"


def _header(fields, dimension, where, example):
    if len(fields) != 2:
        raise InputFileError(f"{where}: the header has {len(fields)} columns ({', '.join(map(_cut, fields[:4]))}); "
                             f"expected two, time and {dimension} with units, e.g. '{example}'")
    factors = []
    for column, (field, dim, names) in enumerate(zip(fields, ("time", dimension), (("t", "time"), _NAMES[dimension]))):
        match = _HEADER_COLUMN.match(field)
        if match is None:
            raise InputFileError(f"{where}: header column {column + 1} {_cut(field)} does not say its unit; expected a "
                                 f"name and a unit in brackets, e.g. '{example}'")
        name, unit = match.group(1), (match.group(2) if match.group(2) is not None else match.group(3)).strip()
        if not name.lower().startswith(names):
            what = "time (a name starting with 't')" if column == 0 else (
                f"{dimension} (a name starting with {' or '.join(repr(n) for n in names)})")
            raise InputFileError(f"{where}: header column {column + 1} is {_cut(name)}; expected {what}, e.g. "
                                 f"'{example}'")
        try:
            factors.append(units.to_si(f"1 {unit}", dim))
        except UnitError as error:
            raise InputFileError(f"{where}: header column {column + 1} ({name}): {error}") from None
    return factors[0], factors[1]
