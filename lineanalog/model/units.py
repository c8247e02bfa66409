"""Units at the boundary: a closed table of units per physical dimension, and conversion to and from SI.

Everything inside lineanalog is SI.  Units appear only where numbers enter or leave (netlist files, CSV headers,
printed reports), and this module is the one place that knows them.  The table is closed on purpose: a unit that is
not listed is an error, never a guess, because a silently misread mmHg/cmH2O or dyn/N costs orders of magnitude.

Spelling rules (applied to a unit before it is looked up; matching is otherwise exact and case-sensitive):

* ``*``, ``·`` (middle dot), ``⋅`` (dot operator) and whitespace between unit factors all mean multiplication,
  so ``"Pa s"``, ``"Pa·s"`` and ``"Pa*s"`` are the same unit; whitespace around ``*``, ``/``, ``^`` and
  parentheses is ignored.
* Superscript digits equal ``^`` exponents: ``cm²`` is ``cm^2``, ``cm⁵`` is ``cm^5``.
* ``µ`` (micro sign) and ``μ`` (Greek mu) equal ``u``: ``µm`` is ``um``.

A bare number means the unit of its dimension in a unit *system* (:data:`SYSTEMS`): ``"SI"``, or ``"CGS"`` as used in
the physiology literature (cm, ml, dyn/cm^2, dyn*s/cm^5, ...).
"""

from __future__ import annotations

import functools
import math
import numbers
import re
from collections.abc import Mapping
from fractions import Fraction
from types import MappingProxyType

from lineanalog.errors import UnitError

__all__ = ["CMH2O", "DIMENSIONS", "DYN", "MMHG", "POISE", "SYSTEMS", "UNITS",
           "INT_FLOAT", "bare_factor", "dimension_of", "format_quantity", "from_si", "number_to_si", "to_si",
           "unit_label"]

# Exact rational constants, in SI.  Factors are built from these with Fraction arithmetic and rounded to float
# once, so every factor is the float nearest its exact decimal value (e.g. dyn*s/cm^5 is exactly 1e5).
_CM = Fraction(1, 100)
_MM = Fraction(1, 1000)
_UM = Fraction(1, 10**6)
_ML = _CM**3                      # millilitre = cm^3
_L = Fraction(1, 1000)            # litre = dm^3
_G = Fraction(1, 1000)            # gram, in kg
_MIN = 60                         # minute, in s
_MILLI = Fraction(1, 1000)
_DYN = Fraction(1, 10**5)         # g*cm/s^2, in N
_POISE = Fraction(1, 10)          # dyn*s/cm^2, in Pa*s
_G0 = Fraction("9.80665")         # standard gravity, m/s^2 (exact by definition)
_MMHG = Fraction("13595.1") * _G0 * _MM    # conventional mercury density (kg/m^3) * g0 * 1 mm = 133.322387415 Pa
_CMH2O = Fraction(1000) * _G0 * _CM        # conventional water density (kg/m^3) * g0 * 1 cm = 98.0665 Pa

MMHG = float(_MMHG)
CMH2O = float(_CMH2O)
DYN = float(_DYN)
POISE = float(_POISE)

# dimension -> canonical spelling -> factor to SI.  The first unit of each dimension is its SI unit (factor 1).
# Frequency's SI value is in Hz (cycles per second), so rad/s converts with 1/(2*pi); angle's SI unit is the radian.
_TABLE: dict[str, dict[str, Fraction | float | int]] = {
    "length": {"m": 1, "cm": _CM, "mm": _MM, "um": _UM},
    "area": {"m^2": 1, "cm^2": _CM**2, "mm^2": _MM**2},
    "volume": {"m^3": 1, "ml": _ML, "cm^3": _CM**3, "l": _L},
    "density": {"kg/m^3": 1, "g/cm^3": _G / _CM**3, "g/ml": _G / _ML},
    "viscosity": {"Pa*s": 1, "mPa*s": _MILLI, "P": _POISE, "cP": _POISE / 100},
    "pressure": {"Pa": 1, "kPa": 1000, "mmHg": _MMHG, "dyn/cm^2": _DYN / _CM**2, "cmH2O": _CMH2O, "bar": 10**5},
    "wave_speed": {"m/s": 1, "cm/s": _CM, "mm/s": _MM},
    "stiffness": {"Pa/m^2": 1, "dyn/cm^4": _DYN / _CM**4, "mmHg/cm^2": _MMHG / _CM**2, "mmHg/mm^2": _MMHG / _MM**2},
    "flow": {"m^3/s": 1, "ml/s": _ML, "cm^3/s": _CM**3, "l/min": _L / _MIN, "ml/min": _ML / _MIN},
    "resistance": {"Pa*s/m^3": 1, "dyn*s/cm^5": _DYN / _CM**5, "mmHg*s/ml": _MMHG / _ML, "kg/(m^4*s)": 1},
    "compliance": {"m^3/Pa": 1, "cm^5/dyn": _CM**5 / _DYN, "ml/mmHg": _ML / _MMHG},
    "inertance": {"Pa*s^2/m^3": 1, "g/cm^4": _G / _CM**4, "dyn*s^2/cm^5": _DYN / _CM**5,
                  "mmHg*s^2/ml": _MMHG / _ML, "kg/m^4": 1},
    "frequency": {"Hz": 1, "kHz": 1000, "rad/s": 1 / (2 * math.pi), "bpm": 1 / _MIN, "1/min": 1 / _MIN},
    "time": {"s": 1, "ms": _MILLI},
    "angle": {"rad": 1, "deg": math.pi / 180},
    "young_modulus": {"Pa": 1, "kPa": 1000, "MPa": 10**6, "dyn/cm^2": _DYN / _CM**2, "mmHg": _MMHG},
    "resistance_per_length": {"Pa*s/m^4": 1, "dyn*s/cm^6": _DYN / _CM**6},
    "inertance_per_length": {"Pa*s^2/m^4": 1, "g/cm^5": _G / _CM**5},
    # compliance per length is (m^3/Pa)/m = m^2/Pa, which cm^4/dyn = (cm^5/dyn)/cm matches.
    "compliance_per_length": {"m^2/Pa": 1, "cm^4/dyn": _CM**4 / _DYN},
    "conductance": {"m^3/(Pa*s)": 1, "cm^5/(dyn*s)": _CM**5 / _DYN},
    "conductance_per_length": {"m^2/(Pa*s)": 1, "cm^4/(dyn*s)": _CM**4 / _DYN},
    "inverse_length": {"1/m": 1, "1/cm": 1 / _CM, "1/mm": 1 / _MM},  # the k2 of a structured tree's wall law
    "dimensionless": {"1": 1},
}

DIMENSIONS: tuple[str, ...] = tuple(_TABLE)
UNITS: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {dim: MappingProxyType({unit: float(factor) for unit, factor in units.items()}) for dim, units in _TABLE.items()})

# The CGS units of the haemodynamics literature (Womersley, Noordergraaf, Westerhof ...): bare numbers in older
# netlists and tables are in these.
_CGS = {
    "length": "cm", "area": "cm^2", "volume": "ml", "density": "g/cm^3", "viscosity": "P", "pressure": "dyn/cm^2",
    "wave_speed": "cm/s", "stiffness": "dyn/cm^4", "flow": "ml/s", "resistance": "dyn*s/cm^5",
    "compliance": "cm^5/dyn", "inertance": "g/cm^4", "frequency": "Hz", "time": "s", "angle": "rad",
    "young_modulus": "dyn/cm^2", "resistance_per_length": "dyn*s/cm^6", "inertance_per_length": "g/cm^5",
    "compliance_per_length": "cm^4/dyn", "conductance": "cm^5/(dyn*s)", "conductance_per_length": "cm^4/(dyn*s)",
    "inverse_length": "1/cm", "dimensionless": "1",
}
SYSTEMS: Mapping[str, Mapping[str, str]] = MappingProxyType({
    "SI": MappingProxyType({dim: next(iter(units)) for dim, units in _TABLE.items()}),
    "CGS": MappingProxyType({dim: _CGS[dim] for dim in DIMENSIONS}),
})

# Reverse index for dimension_of and for "this is a pressure unit" messages.
_DIMENSIONS_OF: dict[str, list[str]] = {}
for _dim, _units in UNITS.items():
    for _unit in _units:
        _DIMENSIONS_OF.setdefault(_unit, []).append(_dim)

_NOUNS = {"young_modulus": "Young's modulus", "dimensionless": "dimensionless quantity"}
_SUPERSCRIPTS = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹", "0123456789")
# A leading decimal number, then the unit.  The unit must start with something unit-like, so "1,5 mm" is rejected
# as malformed instead of being read as 1 with the unit ",5 mm".
_QUANTITY = re.compile(r"\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)(?:\s*([A-Za-zµμ(1].*?))?\s*")


def _noun(dimension: str) -> str:
    """'a pressure', 'an inertance', "a Young's modulus": for messages."""
    noun = _NOUNS.get(dimension, dimension.replace("_", " "))
    return ("an " if noun[0] in "aeiou" else "a ") + noun


def _normalise(unit: str) -> str:
    """Apply the documented spelling rules, giving the form the table is keyed by."""
    if not isinstance(unit, str):
        raise UnitError(f"a unit must be a string, got {type(unit).__name__}")
    unit = unit.strip().replace("µ", "u").replace("μ", "u").replace("·", "*").replace("⋅", "*")
    unit = re.sub(r"[⁰¹²³⁴⁵⁶⁷⁸⁹]+", lambda m: "^" + m.group().translate(_SUPERSCRIPTS), unit)
    unit = re.sub(r"\s*([*/^()])\s*", r"\1", unit)
    return re.sub(r"\s+", "*", unit)


def _check_dimension(dimension: str) -> Mapping[str, float]:
    if dimension not in UNITS:
        raise UnitError(f"unknown dimension {_shown(dimension)}; expected one of: {', '.join(DIMENSIONS)}")
    return UNITS[dimension]


def _check_system(system: str) -> Mapping[str, str]:
    if system not in SYSTEMS:
        raise UnitError(f"unknown unit system {_shown(system)}; expected one of: {', '.join(SYSTEMS)}")
    return SYSTEMS[system]


def _shown(value, limit: int = 40) -> str:
    """A value from a file for a message, bounded: a string cut to ``limit`` characters (with its length), a float
    to six digits, an integer beyond 64 bits by its number of digits (str() of one of more than 4300 digits raises
    ValueError, and one of 1000 fills a screen)."""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        bits = abs(value).bit_length()
        return str(value) if bits <= 64 else f"an integer of about {int(bits * math.log10(2)) + 1} digits"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, str):
        text = value.strip()
        return repr(text) if len(text) <= limit else f"{text[:limit]!r}… ({len(text):,} characters)"
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "…"


def _factor(dimension: str, unit: str) -> tuple[str, float]:
    """Return (canonical spelling, factor to SI) of ``unit`` in ``dimension``, or raise a UnitError that helps."""
    units = _check_dimension(dimension)
    canonical = _normalise(unit)
    if canonical in units:
        return canonical, units[canonical]
    accepted = ", ".join(units)
    others = _DIMENSIONS_OF.get(canonical)
    if others:
        kinds = " or ".join(_noun(d) for d in others)
        raise UnitError(f"{_shown(unit)} is a unit for {kinds}, not for {_noun(dimension)}; "
                        f"expected one of: {accepted}")
    raise UnitError(f"unknown unit {_shown(unit)} for {_noun(dimension)}; expected one of: {accepted}")


# _factor remembered for the unit strings of quantities (a netlist spells the same few units hundreds of times, and
# the spelling rules are three regular expressions); an error is not remembered, it is raised again
_string_factor = functools.lru_cache(maxsize=1024)(_factor)

_INT_FLOAT = 2**1023  # every int of smaller magnitude converts to a finite float


def _real(value: object, what: str) -> float:
    """Return ``value`` as a float if it is a real number (not a bool); raise UnitError otherwise."""
    # bool is a numbers.Real, but True as a length is always a mistake in the input file.
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        got = f"a boolean ({value})" if isinstance(value, bool) else type(value).__name__[:40]
        raise UnitError(f"expected {what}, got {got}")
    try:
        return float(value)
    except OverflowError:
        raise UnitError(f"{_shown(value)} is too large for a float") from None


def to_si(value: float | str, dimension: str, system: str = "SI") -> float:
    """Convert a quantity from a file to its SI value.

    Parameters
    ----------
    value : int, float or str
        A bare number, meaning the unit of ``dimension`` in ``system``; or a string ``"<number> <unit>"`` such as
        ``"12 mm"`` or ``"1.2e-3 dyn*s/cm^5"``; or a string holding only a number, which again means the system's
        unit.  The spelling rules in the module docstring apply to the unit.
    dimension : str
        One of :data:`DIMENSIONS`.
    system : str, optional
        ``"SI"`` (default) or ``"CGS"``: what a bare number means.

    Returns
    -------
    float
        The value in the SI unit of ``dimension``.  The sign is kept; range checks belong to the caller.

    Raises
    ------
    UnitError
        For a boolean, NaN, infinity, a non-numeric value, a malformed string, an unknown unit, a unit of another
        dimension, or an unknown dimension or system.
    """
    units = _check_dimension(dimension)
    bare_unit = _check_system(system)[dimension]
    if isinstance(value, str):
        if not value.strip():
            raise UnitError("empty quantity; expected '<number> <unit>', e.g. '12 mm'")
        match = _QUANTITY.fullmatch(value)
        if match is None:
            raise UnitError(f"cannot read {_shown(value)} as a quantity; expected '<number> <unit>', e.g. '12 mm'")
        number = float(match.group(1))
        factor = _string_factor(dimension, match.group(2))[1] if match.group(2) else units[bare_unit]
    else:
        # a float as it is (the common case; the abstract-class test of _real is a third of this call)
        kind = type(value)
        if kind is float:
            number = value
        elif kind is int and -_INT_FLOAT < value < _INT_FLOAT:  # (a larger int: _real says it is too large)
            number = float(value)
        else:
            number = _real(value, "a number or a string '<number> <unit>'")
        factor = units[bare_unit]
    if not math.isfinite(number):
        raise UnitError(f"expected a finite number, got {_shown(value if isinstance(value, str) else number)}")
    result = number * factor
    if not math.isfinite(result):
        raise UnitError(f"{_shown(value)} is out of range once converted to SI")
    return result


_BARE_FACTORS = {(system, dimension): UNITS[dimension][unit] for system, table in SYSTEMS.items()
                 for dimension, unit in table.items()}


def bare_factor(dimension: str, system: str) -> float | None:
    """The SI value of a bare number 1 of ``dimension`` in unit ``system`` (the factor :func:`number_to_si`
    multiplies by), or None for an unknown dimension or system.

    >>> bare_factor("length", "CGS"), bare_factor("length", "nowhere")
    (0.01, None)
    """
    return _BARE_FACTORS.get((system, dimension))


INT_FLOAT = _INT_FLOAT
"""Every int of smaller magnitude converts to a finite float (:func:`number_to_si` takes such ints at once)."""


def number_to_si(value, dimension: str, system: str = "SI") -> float | None:
    """:func:`to_si` of a bare ``int`` or ``float`` in a few operations, or None where to_si has more to do (a
    string, any other type, an unknown dimension or system, a number that is not finite or leaves floating point
    once converted): the caller then calls to_si, which gives the number or the error.  The same arithmetic as
    to_si (``float(value) * factor``), so the same float; for readers of many values (a netlist's vessels: to_si's
    checks of its arguments were most of reading a number).

    >>> number_to_si(2, "length", "CGS"), number_to_si("2 cm", "length"), number_to_si(float("inf"), "length")
    (0.02, None, None)
    """
    kind = type(value)
    if kind is float:
        number = value
    elif kind is int and -_INT_FLOAT < value < _INT_FLOAT:
        number = float(value)
    else:
        return None
    factor = _BARE_FACTORS.get((system, dimension))
    if factor is None:
        return None
    result = number * factor
    return result if result - result == 0.0 else None  # (inf - inf and NaN - NaN are NaN: not finite)


def from_si(value_si: float, dimension: str, unit: str) -> float:
    """Convert an SI value of ``dimension`` to ``unit``.

    Parameters
    ----------
    value_si : float
        The value in the SI unit of ``dimension``.  NaN and infinities pass through, so a diverged result can still
        be reported.
    dimension : str
        One of :data:`DIMENSIONS`.
    unit : str
        A unit of that dimension, spelled as :func:`to_si` accepts.

    Returns
    -------
    float
        The value expressed in ``unit``.
    """
    number = _real(value_si, "a number")
    return number / _factor(dimension, unit)[1]


def format_quantity(value_si: float, dimension: str, unit: str, digits: int = 6) -> str:
    """Format an SI value in ``unit`` as ``"<number> <unit>"``, readable back by :func:`to_si`.

    Parameters
    ----------
    value_si : float
        The value in the SI unit of ``dimension``.
    dimension : str
        One of :data:`DIMENSIONS`.
    unit : str
        The unit to show; it is printed in its canonical spelling.  The dimensionless unit ``"1"`` is not printed.
    digits : int, optional
        Significant digits (``%g`` style), default 6.

    Returns
    -------
    str
        E.g. ``format_quantity(13332.2387415, "pressure", "mmHg")`` gives ``"100 mmHg"``.
    """
    if isinstance(digits, bool) or not isinstance(digits, int) or digits < 1:
        raise ValueError(f"digits must be a positive integer, got {digits!r}")
    canonical, _ = _factor(dimension, unit)
    text = f"{from_si(value_si, dimension, unit):.{digits}g}"
    return text if canonical == "1" else f"{text} {canonical}"


def unit_label(dimension: str, system: str) -> str:
    """Return the unit a bare number of ``dimension`` has in ``system`` (e.g. for CSV column names).

    ``unit_label("resistance", "CGS")`` is ``"dyn*s/cm^5"``; the dimensionless label is ``"1"``.
    """
    _check_dimension(dimension)
    return _check_system(system)[dimension]


def dimension_of(unit: str) -> list[str]:
    """Return the dimensions ``unit`` belongs to, in :data:`DIMENSIONS` order; empty if it is in none.

    A spelling can belong to several, e.g. ``dimension_of("dyn/cm^2")`` is ``["pressure", "young_modulus"]``.
    """
    return list(_DIMENSIONS_OF.get(_normalise(unit), []))
