"""Reading and writing netlists (TOML), validated against :mod:`lineanalog.model.schema`.

Every problem is reported as a :class:`~lineanalog.errors.NetlistError` naming the file, the table (vessel,
termination, node) and the key, and saying what was expected.  That holds for any input: text nested deeper than
:data:`MAX_NESTING`, values of the wrong type anywhere, integers beyond floating point, quantities outside
:data:`SI_RANGE` (where the solve would leave floating point: ``E = 5e-324``, ``R0 = 1e308``) are all refused so.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import re
import reprlib
from pathlib import Path

import numpy as np

from lineanalog._collector import paused
from lineanalog.errors import NetlistError, UnitError
from lineanalog.io import toml_reader
from lineanalog.io.ranges import thickness_problem
from lineanalog.model import inputs, schema, units
from lineanalog.model import profiles as pr
from lineanalog.model.boundary import (
    OUTFLOW_KINDS,
    Closed,
    ImpedanceTable,
    Matched,
    Open,
    Resistance,
    Source,
    Windkessel,
)
from lineanalog.model.document import dump_netlist, network_document
from lineanalog.model.elements import ELEMENT_KINDS, ELEMENT_PARAMETERS, GROUND, PARAMETER_DIMENSIONS, Element
from lineanalog.model.network import MAX_CELLS_PER_VESSEL, MAX_FREQUENCIES, Discretisation, Network
from lineanalog.model.vessel import Vessel, vessel_of
from lineanalog.model.windkessel import end_characteristic_impedance, terminal_vessel_end
from lineanalog.physics.structured_tree import (
    OLUFSEN_2000_WALL,
    TREE_VISCOUS_MODELS,
    StructuredTree,
    structured_tree_problem,
)

__all__ = ["read_netlist", "parse_netlist", "parse_document", "write_netlist", "dump_netlist", "network_document",
           "MAX_NESTING",
           "SI_RANGE"]

MAX_NESTING = 32
"""The deepest nesting of TOML arrays and inline tables read (a netlist needs three: a table profile's list of
positions in an inline table; a source table's rows).  Deeper text is refused before the TOML reader, which
recurses once per level, sees it."""

SI_RANGE = (1e-30, 1e30)
"""The magnitudes a quantity may have in SI, or be 0 (an inflow's flows may also be smaller): thirty orders of
magnitude either side of 1, beyond any
physiological or laboratory value (compliances of 1e-12 m^3/Pa, stiffnesses of 1e14 Pa/m^2), and narrow enough that
the products the circuit and the solve form stay in floating point."""

_TOP_LEVEL = tuple(schema.SECTIONS)
_SECTION_KEY_SETS: dict = {}


@functools.cache
def _section_keys(section: str) -> tuple:
    """A schema section's keys in order and its required ones (a tuple, checked in order for the messages),
    worked out once."""
    fields = schema.SECTIONS[section]
    _SECTION_KEY_SETS[section] = (frozenset(f.name for f in fields), frozenset(f.name for f in fields if f.required))
    return tuple(f.name for f in fields), tuple(f.name for f in fields if f.required)
_ARRAYS = ("vessel", "termination", "element")


def read_netlist(path) -> Network:
    """Read a netlist file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Network

    Examples
    --------
    >>> import lineanalog
    >>> net = lineanalog.read_netlist(lineanalog.examples.path("bifurcation"))
    >>> sorted(net.terminal_nodes)
    ['left-end', 'right-end']
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise NetlistError("file not found", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as error:
        raise NetlistError(f"cannot read the file ({error})", source=str(path)) from None
    return parse_netlist(text, source=str(path))


def parse_netlist(text: str, source: str = "<string>", *, folder=None) -> Network:
    """Parse netlist text (TOML) into a :class:`~lineanalog.model.network.Network`.

    ``source`` names the text in messages.  A relative ``[source] inflow`` file is read from ``folder`` if given,
    else from the folder of ``source`` when it is a file name, else (a source like ``"<string>"``) from the current
    directory: pass ``folder`` when the text is a bundled netlist changed in memory.

    Examples
    --------
    >>> import lineanalog
    >>> net = lineanalog.parse_netlist('''
    ... [netlist]
    ... units = "CGS"
    ... [blood]
    ... density = 1.05
    ... [analysis]
    ... frequencies = [1, 2]
    ... [[vessel]]
    ... name = "tube"
    ... proximal = "in"
    ... distal = "out"
    ... length = "20 cm"
    ... area = 1
    ... wave_speed = "5 m/s"
    ... [[termination]]
    ... node = "out"
    ... kind = "matched"
    ... [source]
    ... node = "in"
    ... kind = "flow"
    ... ''')
    >>> round(float(net.vessels[0].characteristic_impedance(0.0)) / 1e5, 6)   # Pa*s/m^3 -> dyn*s/cm^5
    525.0
    """
    if not isinstance(text, str):
        raise NetlistError(f"expected netlist text (a str), got {type(text).__name__}", source=source)
    with paused():  # (reading makes a few dozen objects per vessel and frees none: lineanalog._collector)
        # the nesting scan (a Python loop over every string and bracket: 1–2 ms of a 100-vessel netlist, as much as
        # reading its values) runs where it can refuse something: when the reader fails (its message first, as
        # before the reader ran) or the document holds containers more than MAX_NESTING deep — the scan's depth,
        # brackets outside strings and comments, is never more than that (each bracket opens a container inside
        # the one around it), so a shallower document passes it
        try:
            document = toml_reader.loads(text)
        except toml_reader.DECODE_ERRORS as error:
            _check_nesting(text, source)
            raise NetlistError(f"not valid TOML: {error}", source=source) from None
        except RecursionError:
            _check_nesting(text, source)  # (nesting the scan misses, e.g. inside a construct it misreads)
            raise NetlistError(f"nested too deeply for the TOML reader (at most {MAX_NESTING} levels)",
                               source=source) from None
        if _deeper_than(document, MAX_NESTING):
            _check_nesting(text, source)
        return parse_document(document, source=source, folder=folder)


def _deeper_than(document: dict, limit: int) -> bool:
    """Whether tables and arrays nest more than ``limit`` deep below the document (the document itself depth 0),
    without recursion."""
    level, depth = [document], 0
    while level:
        depth += 1
        inner = []
        for container in level:
            for value in (container.values() if type(container) is dict else container):
                if type(value) is dict or type(value) is list:
                    inner.append(value)
        if inner and depth > limit:
            return True
        level = inner
    return False


_NESTING_TOKENS = re.compile(r'"""|\'\'\'|["\'#\[\]{}]')


def _check_nesting(text: str, source: str) -> None:
    """Refuse arrays and inline tables nested deeper than MAX_NESTING, naming the line.  Strings and comments
    are skipped as TOML reads them; the TOML reader remains the judge of everything else."""
    depth, i, n = 0, 0, len(text)
    while i < n:
        match = _NESTING_TOKENS.search(text, i)
        if match is None:
            return
        token, i = match.group(), match.end()
        if token == "#":
            end = text.find("\n", i)
            i = n if end < 0 else end + 1
        elif token in ('"""', "'''"):
            end = text.find(token, i)
            while token == '"""' and end > 0 and _escaped(text, end):
                end = text.find(token, end + 1)
            i = n if end < 0 else end + 3
        elif token in ('"', "'"):
            end = i
            while True:
                end = text.find(token, end)
                if end < 0 or token == "'" or not _escaped(text, end):
                    break
                end += 1
            newline = text.find("\n", i)
            i = n if end < 0 else (end + 1 if newline < 0 or end < newline else newline)
        elif token in "[{":
            depth += 1
            if depth > MAX_NESTING:
                line = text.count("\n", 0, match.start()) + 1
                raise NetlistError(f"line {line}: arrays or inline tables nested more than {MAX_NESTING} deep "
                                   "(a netlist needs three)", source=source)
        else:
            depth = max(depth - 1, 0)


def _escaped(text: str, at: int) -> bool:
    """Whether the character at ``at`` is escaped by an odd number of backslashes before it."""
    k = at - 1
    while k >= 0 and text[k] == "\\":
        k -= 1
    return (at - 1 - k) % 2 == 1


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother, _REPR.maxlong = 3, 60, 60, 40
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 6


def _shown(value) -> str:
    """repr of a value from the file for a message, bounded in length and depth (a value may be nested 10,000 deep,
    or be a list of a million frequencies)."""
    return _REPR.repr(value)


def write_netlist(document, path, header: str | None = None) -> None:
    """Write a netlist document (a dict in the schema's shape), or a :class:`~lineanalog.model.network.Network`
    (through :func:`network_document`), as TOML, atomically."""
    from lineanalog.io.files import atomic_write_text

    if isinstance(document, Network):
        document = network_document(document)
    atomic_write_text(Path(path), dump_netlist(document, header))


# --- the parser ---------------------------------------------------------------------------------------------
class _Reader:
    """Holds the file name and unit system while the document is read."""

    def __init__(self, document: dict, source: str):
        self.document = document
        self.source = source
        if not isinstance(document, dict):
            raise self.error(f"expected a netlist document (a table), got {type(document).__name__}")
        meta = document.get("netlist", {})
        if not isinstance(meta, dict):
            raise self.error("must be a table", "[netlist]")
        self.system = meta.get("units", "SI")
        if not isinstance(self.system, str) or self.system not in units.SYSTEMS:
            raise self.error(f"unknown unit system {_shown(self.system)}; expected one of {', '.join(units.SYSTEMS)}",
                             "[netlist]", "units")

    def error(self, message, where=None, field=None) -> NetlistError:
        return NetlistError(message, source=self.source, where=where, field=field)

    # --- keys and values -------------------------------------------------------------------------------------
    def check_keys(self, table: dict, allowed, where: str, required=()):
        if not isinstance(table, dict):
            raise self.error(f"expected a table, got {_shown(table)}", where)
        for key in table:
            if key not in allowed:
                hint = difflib.get_close_matches(key, list(allowed), n=1) if isinstance(key, str) else []
                suggestion = f" (did you mean '{hint[0]}'?)" if hint else ""
                raise self.error(f"unknown key{suggestion}; expected one of: {', '.join(allowed)}", where,
                                 key if isinstance(key, str) else _shown(key))
        for key in required:
            if key not in table:
                raise self.error("missing required key", where, key)

    def check_fields(self, table: dict, section: str, where: str, extra=()):
        known = _SECTION_KEY_SETS.get(section)
        if known is not None and not extra and type(table) is dict and known[0] >= table.keys() >= known[1]:
            return  # (every table of a well-formed netlist: two set comparisons, no loop in Python)
        allowed, required = _section_keys(section)
        if extra:
            allowed = allowed + tuple(extra)
        elif isinstance(table, dict) and table.keys() <= _SECTION_KEY_SETS[section][0] \
                and table.keys() >= _SECTION_KEY_SETS[section][1]:
            return
        self.check_keys(table, allowed, where, required)

    def quantity(self, value, dimension: str, where: str, field: str, *, positive=False, nonnegative=False,
                 system=None, tiny=False) -> float:
        number = units.number_to_si(value, dimension, system or self.system)  # (a bare number: at once)
        if number is None:
            if isinstance(value, (dict, list)):
                raise self.error(f"expected a {dimension.replace('_', ' ')} quantity (a number or a string like "
                                 f"'{_example_unit(dimension)}'), got a {type(value).__name__}", where, field)
            try:
                number = units.to_si(value, dimension, system or self.system)
            except UnitError as error:
                raise self.error(str(error), where, field) from None
        if positive and not number > 0:
            raise self.error(f"must be positive, got {_shown(value)}", where, field)
        if nonnegative and not number >= 0:
            raise self.error(f"must not be negative, got {_shown(value)}", where, field)
        low, high = SI_RANGE
        magnitude = abs(number)
        if low <= magnitude <= high:
            return number  # (nearly every quantity: one comparison chain)
        # the lower bound everywhere but in a waveform's rows (tiny=True): a flow of -2e-55 m^3/s there (openBF's
        # ADAN56 inflow) is a zero that underflowed, and harmless, where an amplitude of 1e-308 scales the solve
        if number != 0 and not (magnitude <= high and (magnitude >= low or tiny)):
            raise self.error(f"{_shown(value)} is {number:g} {units.unit_label(dimension, 'SI')}, outside the range "
                             f"where the solve stays in floating point: 0 or a magnitude from {low:g} to {high:g} "
                             "in SI", where, field)
        return number

    def string(self, table, key, where, *, required=True, default=None) -> str:
        if key not in table:
            if required:
                raise self.error("missing required key", where, key)
            return default
        value = table[key]
        if not isinstance(value, str) or not value.strip():
            raise self.error(f"expected a non-empty string, got {_shown(value)}", where, key)
        return value

    def text(self, table, key, where, default=""):
        """An optional free-text key (a title, a description): a string."""
        value = table.get(key, default)
        if not isinstance(value, str):
            raise self.error(f"expected a string, got {_shown(value)}", where, key)
        return value

    def choice(self, table, key, choices, where, default=None):
        value = table.get(key, default)
        if not isinstance(value, str) or value not in choices:
            raise self.error(f"{_shown(value)} is not one of: {', '.join(map(str, choices))}", where, key)
        return value

    # --- profiles -------------------------------------------------------------------------------------------
    def profile(self, spec, dimension: str, length: float, where: str, field: str) -> pr.Profile:
        """A profile from a quantity or an inline table; checked positive along the whole vessel."""
        if not isinstance(spec, dict):
            # quantity's checks (positive, finite, inside SI_RANGE) are check_positive's for a constant: done
            return pr.constant_of(self.quantity(spec, dimension, where, field, positive=True), length)
        kind = spec.get("kind")
        if not isinstance(kind, str) or kind not in schema.PROFILE_FIELDS:
            raise self.error(f"profile kind {_shown(kind)} is not one of: {', '.join(schema.PROFILE_FIELDS)}",
                             where, f"{field}.kind")
        keys = schema.PROFILE_FIELDS[kind]
        optional = {"coordinate", "scale", "interpolation"}
        self.check_keys(spec, ("kind",) + keys, where, [k for k in keys if k not in optional])
        sub = f"{field}"

        def q(key, dim=dimension, **kw):
            return self.quantity(spec[key], dim, where, f"{sub}.{key}", **kw)

        coordinate = self.choice(spec, "coordinate", pr.COORDINATES, where, default="s")
        if kind == "constant":
            profile = pr.Constant(q("value", positive=True), length)
        elif kind == "linear":
            profile = pr.Linear(q("proximal"), q("distal"), length)
        elif kind == "exponential":
            profile = pr.Exponential(q("proximal", positive=True), q("distal", positive=True), length)
        elif kind == "polynomial":
            coefficients = spec["coefficients"]
            if (not isinstance(coefficients, list) or not coefficients
                    or not all(_is_number(c) for c in coefficients)):
                raise self.error("expected a non-empty list of numbers (a_0, a_1, ...)", where,
                                 f"{sub}.coefficients")
            scale = q("scale", "length", positive=True) if "scale" in spec else length
            profile = pr.Polynomial(q("ref", positive=True), tuple(float(c) for c in coefficients), coordinate,
                                    scale, length)
        else:
            profile = self.table_profile(spec, dimension, length, coordinate, where, sub)
        self.check_positive(profile, length, where, field, dimension)
        return profile

    def table_profile(self, spec, dimension, length, coordinate, where, sub):
        positions, values = spec["positions"], spec["values"]
        if not isinstance(positions, list) or not isinstance(values, list) or len(positions) != len(values):
            raise self.error("positions and values must be lists of the same length", where, sub)
        if len(positions) < 2:
            raise self.error("a table needs at least two points", where, f"{sub}.positions")
        s = np.array([self.quantity(p, "length", where, f"{sub}.positions") for p in positions])
        if coordinate == "x":
            s = s + length
        if np.any(np.diff(s) <= 0):
            raise self.error("positions must increase strictly", where, f"{sub}.positions")
        tolerance = 1e-9 * length  # positions typed in cm and converted may miss the ends by rounding only
        if s[0] > tolerance or s[-1] < length - tolerance:
            raise self.error(f"the table covers s = {s[0]:g}..{s[-1]:g} m but the vessel runs 0..{length:g} m; "
                             "tables are not extrapolated", where, f"{sub}.positions")
        v = [self.quantity(x, dimension, where, f"{sub}.values", positive=True) for x in values]
        interpolation = self.choice(spec, "interpolation", pr.INTERPOLATIONS, where, default="linear")
        try:
            return pr.Table(tuple(s), tuple(v), interpolation, length)
        except ValueError as error:  # (positions so close that the slopes leave floating point)
            raise self.error(str(error), where, f"{sub}.positions") from None

    def check_positive(self, profile, length, where, field, dimension=None):
        """Positive over the whole vessel (:meth:`Profile.minimum`, in closed form), finite at 401 points and there
        within :data:`SI_RANGE`, as every quantity is (a polynomial's coefficients, a radius squared into an area or
        a wave speed into a stiffness can leave it where each number given is inside).

        A profile whose bounds (:meth:`Profile.value_bounds`, the extremes of most kinds) lie inside the range
        passes without the samples; any other goes through them all, for the messages below."""
        if _bounds_in_range(profile):
            return  # (positive, finite and in range everywhere: NaN fails the comparisons)
        low, at = profile.minimum()
        if math.isnan(low):
            raise self.error("the profile's smallest value cannot be found in floating point (coefficients or a "
                             "scale many orders of magnitude apart)", where, field)
        if not low > 0:
            raise self.error(f"the profile is not positive everywhere: {low:g} (SI) at s = {at:g} m", where, field)
        s = length * pr.SAMPLE_FRACTIONS
        with np.errstate(all="ignore"):
            values = profile(s)
        bad = ~np.isfinite(values)
        if np.any(bad):
            raise self.error(f"the profile is not finite everywhere: {values[bad][0]:g} at s = {s[bad][0]:g} m",
                             where, field)
        bad = (values < SI_RANGE[0]) | (values > SI_RANGE[1])
        if np.any(bad):
            unit = f" {units.unit_label(dimension, 'SI')}" if dimension else " (SI)"
            named = f"{dimension.replace('_', ' ')} " if dimension else ""
            raise self.error(f"gives a {named}of {values[bad][0]:g}{unit} at s = {s[bad][0]:g} m, outside the range "
                             f"where the solve stays in floating point (a magnitude from {SI_RANGE[0]:g} to "
                             f"{SI_RANGE[1]:g} in SI)", where, field)

    def check_thinner_than_radius(self, thickness, area, length, where):
        """h(s) < r(s) = √(A0(s)/π) (:func:`lineanalog.io.ranges.thickness_problem`), at 2001 points and the
        profiles' breakpoints: h/r is smooth between them (a ratio of the kinds' smooth pieces), and a slip of units
        or a diameter for a radius shows everywhere, not between two points.  Where the profiles' bounds
        (:meth:`~lineanalog.model.profiles.Profile.value_bounds`) show the thickest wall thinner than the narrowest
        lumen, every point passes and none is sampled (most of reading a tree given by wall properties had been
        these 2001 points)."""
        if _thinner_by_bounds(thickness, area):
            return
        s = np.unique(np.concatenate([np.linspace(0.0, length, 2001), thickness.breakpoints(), area.breakpoints()]))
        s = s[(s >= 0) & (s <= length)]
        with np.errstate(all="ignore"):
            h, r = thickness(s), np.sqrt(area(s) / np.pi)
        bad = np.flatnonzero(~(h < r))
        if bad.size:
            k = int(bad[np.argmax(h[bad] / r[bad])])
            raise self.error(thickness_problem(float(h[k]), float(r[k]), f"at s = {s[k]:.6g} m"), where,
                             "thickness")

    # --- sections ---------------------------------------------------------------------------------------------
    def section(self, name) -> dict:
        table = self.document.get(name, {})
        if not isinstance(table, dict):
            raise self.error(f"must be a table, got {_shown(table)}", f"[{name}]")
        self.check_fields(table, name, f"[{name}]")
        return table

    def losses(self, table: dict, where: str, base: dict | None = None) -> dict:
        allowed = [f.name for f in schema.SECTIONS["losses"]]
        self.check_keys(table, allowed, where)
        merged = dict(base or {"viscous": "none", "wall": "elastic", "params": {}})
        if "viscous" in table:
            merged["viscous"] = self.choice(table, "viscous", schema.VISCOUS_MODELS, where)
        if "wall" in table:
            merged["wall"] = self.choice(table, "wall", schema.WALL_MODELS, where)
            merged["params"] = {}
        params = dict(merged["params"])
        dims = {f.name: f.dimension for f in schema.SECTIONS["losses"] if f.dimension}
        for key, dim in dims.items():
            if key in table:
                params[key] = self.quantity(table[key], dim, where, key, nonnegative=True)
        needed = {"voigt": ("relaxation_time",), "constant-phase": ("phase_angle",),
                  "conductance": ("conductance_per_length",),
                  "standard-linear-solid": ("relaxation_time", "retardation_time")}.get(merged["wall"], ())
        merged["params"] = {k: v for k, v in params.items() if k in needed}
        for key in needed:
            if key not in params:
                raise self.error(f"wall model '{merged['wall']}' needs {key}", where, key)
        # passive walls only (Re y' >= 0 at every frequency): a loss angle outside [0, π/2) or a creep time shorter
        # than the relaxation time makes a wall that gives out energy
        phase = merged["params"].get("phase_angle")
        if phase is not None and not phase < 0.5 * math.pi:
            raise self.error(f"a constant-phase wall's loss angle must lie in [0, 90°), got {math.degrees(phase):g}° "
                             f"({phase:g} rad): outside it the wall gives out energy", where, "phase_angle")
        params = merged["params"]
        if merged["wall"] == "standard-linear-solid" and not params["retardation_time"] >= params["relaxation_time"]:
            raise self.error(f"retardation_time ({params['retardation_time']:g} s) must be at least relaxation_time "
                             f"({params['relaxation_time']:g} s): the unrelaxed modulus is the larger one in a passive "
                             "wall", where, "retardation_time")
        return merged


def parse_document(document: dict, source: str = "<document>", *, folder=None) -> Network:
    """Build a Network from a parsed netlist document (the dict TOML gives); ``source`` and ``folder`` as in
    :func:`parse_netlist`."""
    reader = _Reader(document, source)
    reader.folder = None if folder is None else Path(folder)
    reader.check_keys(document, _TOP_LEVEL, "top level")
    meta = reader.section("netlist")
    title = reader.text(meta, "title", "[netlist]")
    description = reader.text(meta, "description", "[netlist]")
    references = meta.get("references", [])
    if isinstance(references, str):
        references = [references]
    if not isinstance(references, list) or not all(isinstance(r, str) for r in references):
        raise reader.error(f"expected a list of strings, got {_shown(references)}", "[netlist]", "references")
    blood = document.get("blood")
    if blood is None:
        raise reader.error("missing [blood] table (density is required)", "[blood]")
    blood = reader.section("blood")
    density = reader.quantity(blood["density"], "density", "[blood]", "density", positive=True)
    viscosity = reader.quantity(blood.get("viscosity", 0.0), "viscosity", "[blood]", "viscosity", nonnegative=True)
    network_losses = reader.losses(document.get("losses", {}), "[losses]")
    frequencies = _frequencies(reader)
    discretisation = _discretisation(reader, reader.section("discretisation"), "[discretisation]")

    lumped = bool(document.get("element"))  # a circuit of lumped elements alone (a SPICE deck read as drawn)
    raw_vessels = document.get("vessel", [] if lumped else None)
    if (not isinstance(raw_vessels, list) or not (raw_vessels or lumped)
            or not all(isinstance(v, dict) for v in raw_vessels)):
        raise reader.error("a netlist needs at least one [[vessel]] table (or [[element]] entries)", "[[vessel]]")
    plain = _plain_rule(reader.system, viscosity, network_losses)
    vessels = [_plain_vessel(spec, plain, density, viscosity) or _vessel(reader, spec, i, density, viscosity,
                                                                          network_losses)
               for i, spec in enumerate(raw_vessels)]
    seen = {}
    # by position: list.index compared dataclasses, O(n²) (8,000: 11 s); and only where a name repeats (the set of
    # the names, as the network's own check of them)
    for index, vessel in enumerate(vessels if len({vessel.name for vessel in vessels}) < len(vessels) else ()):
        if vessel.name in seen:
            raise reader.error(f"duplicate vessel name (vessels #{seen[vessel.name] + 1} and #{index + 1})",
                               f"vessel '{vessel.name}'", "name")
        seen[vessel.name] = index
    outflow = reader.quantity(meta.get("outflow_pressure", 0.0), "pressure", "[netlist]", "outflow_pressure")
    terminations = _terminations(reader, document.get("termination", []), outflow, vessels)
    source_table = document.get("source")
    if source_table is None:
        raise reader.error("no [source] table; a netlist needs one source (flow or pressure) at a node", "[source]")
    if not isinstance(source_table, dict):
        raise reader.error("must be a single table, not an array", "[source]")
    driver = _source(reader, source_table)
    elements = _elements(reader, document.get("element", []))
    return Network(vessels=vessels, terminations=terminations, source=driver, frequencies=frequencies,
                   elements=elements, discretisation=discretisation, density=density, viscosity=viscosity,
                   title=title, description=description, references=list(references), origin=source,
                   sites=_sites(reader, document.get("sites"), vessels),
                   unit_system=reader.system)


def _frequencies(reader: _Reader) -> np.ndarray:
    table = reader.section("analysis")
    where = "[analysis]"
    unit = reader.choice(table, "frequency_unit", ("Hz", "rad/s"), where, default="Hz")
    bare = 1.0 if unit == "Hz" else 1.0 / (2.0 * math.pi)

    def freq(value, field):
        if isinstance(value, str):
            return reader.quantity(value, "frequency", where, field, nonnegative=True)
        if not _is_number(value):
            raise reader.error(f"expected a frequency (a number or a string like '2 Hz'), got {_shown(value)}", where,
                               field)
        if value < 0 or not math.isfinite(value):
            raise reader.error(f"frequencies must be finite and non-negative, got {_shown(value)}", where, field)
        return float(value) * bare

    if ("frequencies" in table) == ("frequency_range" in table):
        raise reader.error("give exactly one of 'frequencies' (a list) or 'frequency_range' (start, stop, count)",
                           where)
    if "frequencies" in table:
        values = table["frequencies"]
        if not isinstance(values, list):
            raise reader.error("expected a list of frequencies", where, "frequencies")
        if not values:
            raise reader.error("the frequency list is empty", where, "frequencies")
        if len(values) > MAX_FREQUENCIES:
            raise reader.error(f"{len(values):,} frequencies; at most {MAX_FREQUENCIES:,}", where, "frequencies")
        return np.array([freq(v, "frequencies") for v in values])
    spec = table["frequency_range"]
    if not isinstance(spec, dict):
        raise reader.error("expected an inline table { start, stop, count } or { start, stop, step }", where,
                           "frequency_range")
    reader.check_keys(spec, ("start", "stop", "count", "step"), where, ("start", "stop"))
    start, stop = freq(spec["start"], "frequency_range.start"), freq(spec["stop"], "frequency_range.stop")
    if stop < start:
        raise reader.error(f"stop ({stop:g} Hz) is below start ({start:g} Hz)", where, "frequency_range")
    if ("count" in spec) == ("step" in spec):
        raise reader.error("give exactly one of count or step", where, "frequency_range")
    if "count" in spec:
        count = spec["count"]
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise reader.error(f"count must be a positive integer, got {_shown(count)}", where,
                               "frequency_range.count")
        if count > MAX_FREQUENCIES:
            raise reader.error(f"count {count:,} is more than the {MAX_FREQUENCIES:,} frequencies a netlist may ask "
                               "for", where, "frequency_range.count")
        return np.linspace(start, stop, count)
    step = freq(spec["step"], "frequency_range.step")
    if step <= 0:
        raise reader.error("step must be positive", where, "frequency_range.step")
    if (stop - start) / step >= MAX_FREQUENCIES:  # (a float comparison: no count is made that could overflow)
        raise reader.error(f"a step of {step:g} Hz from {start:g} to {stop:g} Hz makes more than the "
                           f"{MAX_FREQUENCIES:,} frequencies a netlist may ask for", where, "frequency_range.step")
    count = int(math.floor((stop - start) / step * (1 + 1e-12))) + 1  # include stop when it is a whole step away
    return start + step * np.arange(count)


def _discretisation(reader: _Reader, table: dict, where: str, base: Discretisation | None = None):
    allowed = [f.name for f in schema.SECTIONS["discretisation"]]
    reader.check_keys(table, allowed, where)
    values = {}
    if "shape" in table:
        values["shape"] = reader.choice(table, "shape", schema.CELL_SHAPES, where)
    rules = [k for k in Discretisation.RULES if k in table]
    if len(rules) > 1:
        raise reader.error(f"give one cell rule, not {' and '.join(rules)}", where, rules[1])
    if "cells" in table:
        cells = table["cells"]
        if not isinstance(cells, int) or isinstance(cells, bool) or not 1 <= cells <= MAX_CELLS_PER_VESSEL:
            raise reader.error(f"cells must be an integer from 1 to {MAX_CELLS_PER_VESSEL:,}, got {_shown(cells)}",
                               where, "cells")
        values["cells"] = cells
    if "cell_length" in table:
        values["cell_length"] = reader.quantity(table["cell_length"], "length", where, "cell_length", positive=True)
    if "cells_per_wavelength" in table:
        cpw = table["cells_per_wavelength"]
        if not _is_number(cpw) or not cpw > 0:
            raise reader.error(f"must be a positive number, got {_shown(cpw)}", where, "cells_per_wavelength")
        values["cells_per_wavelength"] = float(cpw)
    if "tolerance" in table:
        tolerance = table["tolerance"]
        if not _is_number(tolerance) or not 0 < tolerance < 1:
            raise reader.error(f"must be a number between 0 and 1 (a relative error), got {_shown(tolerance)}", where,
                               "tolerance")
        values["tolerance"] = float(tolerance)
    if "min_cells" in table:
        m = table["min_cells"]
        if not isinstance(m, int) or isinstance(m, bool) or not 1 <= m <= MAX_CELLS_PER_VESSEL:
            raise reader.error(f"must be an integer from 1 to {MAX_CELLS_PER_VESSEL:,}, got {_shown(m)}", where,
                               "min_cells")
        values["min_cells"] = m
    if base is not None:  # a per-vessel override: returned as a dict of what it changes
        return values
    return Discretisation(**values)


def _vessel(reader: _Reader, spec: dict, index: int, density, viscosity, network_losses) -> Vessel:
    name = spec.get("name")
    where = f"vessel '{name}'" if isinstance(name, str) and name else f"vessel #{index + 1}"
    reader.check_fields(spec, "vessel", where)
    name = reader.string(spec, "name", where)
    proximal = reader.string(spec, "proximal", where)
    distal = reader.string(spec, "distal", where)
    length = reader.quantity(spec["length"], "length", where, "length", positive=True)
    if ("area" in spec) == ("radius" in spec):
        raise reader.error("give exactly one of 'area' or 'radius'", where, "area")
    if "area" in spec:
        area = reader.profile(spec["area"], "area", length, where, "area")
    else:
        area = inputs.area_from_radius(reader.profile(spec["radius"], "length", length, where, "radius"))
    given = [k for k in ("stiffness", "wave_speed", "young_modulus") if k in spec]
    wall_keys = [k for k in ("thickness", "wall_law") if k in spec]
    if len(given) != 1:
        raise reader.error("give exactly one way to set stiffness: 'stiffness' (E = dp/dA), 'wave_speed', or "
                           "'young_modulus' with 'thickness' and 'wall_law'" +
                           (f" (got {', '.join(given)})" if given else ""), where, given[1] if given else "stiffness")
    if given[0] != "young_modulus" and wall_keys:
        raise reader.error(f"'{wall_keys[0]}' only goes with 'young_modulus'", where, wall_keys[0])
    if given[0] == "stiffness":
        stiffness = reader.profile(spec["stiffness"], "stiffness", length, where, "stiffness")
        given_as = "stiffness"
    elif given[0] == "wave_speed":
        speed = reader.profile(spec["wave_speed"], "wave_speed", length, where, "wave_speed")
        stiffness = inputs.stiffness_from_wave_speed(speed, area, density)  # E = rho c^2 / A0
        given_as = "wave_speed"
    else:
        for key in ("thickness", "wall_law"):
            if key not in spec:
                raise reader.error("'young_modulus' needs 'thickness' and 'wall_law'", where, key)
        law = reader.choice(spec, "wall_law", schema.WALL_LAWS, where)
        modulus = reader.profile(spec["young_modulus"], "young_modulus", length, where, "young_modulus")
        thickness = reader.profile(spec["thickness"], "length", length, where, "thickness")
        reader.check_thinner_than_radius(thickness, area, length, where)
        # E = rho c^2 / A0 with c^2 = k E_w h / (rho r), r = sqrt(A0/pi): E = k sqrt(pi) E_w h A0^(-3/2)
        stiffness = inputs.wall_stiffness(law, modulus, thickness, area)
        given_as = f"wall:{law}"
    # the profiles the vessel keeps, derived from those given: in range too
    if "radius" in spec:
        reader.check_positive(area, length, where, "radius", "area")
    if given[0] != "stiffness":
        reader.check_positive(stiffness, length, where, given[0], "stiffness")
    loss = reader.losses(spec.get("losses", {}), where + " losses", network_losses) if "losses" in spec \
        else network_losses
    if loss["viscous"] != "none" and viscosity <= 0:
        raise reader.error(f"viscous model '{loss['viscous']}' needs a positive [blood] viscosity", where,
                           "losses.viscous")
    override = {}
    if "discretisation" in spec:
        if not isinstance(spec["discretisation"], dict):
            raise reader.error("expected an inline table", where, "discretisation")
        override = _discretisation(reader, spec["discretisation"], where + " discretisation",
                                   base=Discretisation())
    return vessel_of({"name": name, "proximal": proximal, "distal": distal, "length": length, "area": area,
                      "stiffness": stiffness, "density": density, "viscosity": viscosity, "viscous": loss["viscous"],
                      "wall": loss["wall"], "wall_parameters": dict(loss["params"]), "discretisation": override,
                      "stiffness_given_as": given_as, "description": reader.text(spec, "description", where)})


_PLAIN_KEYS = frozenset(("name", "proximal", "distal", "length", "area", "radius", "wave_speed", "stiffness",
                         "young_modulus", "thickness", "wall_law", "description"))
_PLAIN_REQUIRED = frozenset(("name", "proximal", "distal", "length"))


def _plain_rule(system: str, viscosity: float, losses: dict):
    """What :func:`_plain_vessel` needs of the network, worked out once: the SI factors of a bare number of length,
    area, wave speed, stiffness and Young's modulus in ``system``, and the losses every vessel without its own
    takes; None where no vessel can be plain (a viscous model without a viscosity, refused vessel by vessel by
    :func:`_vessel`)."""
    factors = tuple(units.bare_factor(dimension, system) for dimension in ("length", "area", "wave_speed",
                                                                          "stiffness", "young_modulus"))
    if None in factors or (losses["viscous"] != "none" and not viscosity > 0):
        return None
    return factors + (losses,)


def _plain_si(value, factor: float):
    """A bare number's SI value where :meth:`_Reader.quantity` takes it at once with ``positive=True`` (an int or
    float whose product with ``factor`` is positive and inside :data:`SI_RANGE`: the same float), else None."""
    kind = type(value)
    if kind is float:
        number = value * factor
    elif kind is int and -units.INT_FLOAT < value < units.INT_FLOAT:
        number = float(value) * factor
    else:
        return None
    return number if SI_RANGE[0] <= number <= SI_RANGE[1] else None  # (NaN fails: None)


def _thinner_by_bounds(thickness, area) -> bool:
    """:meth:`_Reader.check_thinner_than_radius`'s pass without samples: the thickest wall (its bounds) thinner
    than the narrowest lumen's radius √(A0/π)."""
    thickest, narrowest = thickness.value_bounds(), area.value_bounds()
    return thickest is not None and narrowest is not None and thickest[1] < math.sqrt(narrowest[0] / math.pi)


def _bounds_in_range(profile) -> bool:
    """:meth:`_Reader.check_positive`'s pass without samples: the profile's bounds inside :data:`SI_RANGE` (False:
    :func:`_vessel` decides)."""
    bounds = profile.value_bounds()
    return bounds is not None and SI_RANGE[0] <= bounds[0] and bounds[1] <= SI_RANGE[1]


def _plain_vessel(spec, plain, density: float, viscosity: float) -> Vessel | None:
    """The vessel of a plain ``[[vessel]]`` table, as :func:`_vessel` reads it, or None for any other.

    Plain: names, a length, an area or radius and a wave speed, stiffness or Young's modulus with a thickness and
    wall law, every number bare in the netlist's units (positive and inside :data:`SI_RANGE` in SI, and so the
    derived A0 = πr² and E; a wall thinner than the radius by the profiles' bounds), a description perhaps, nothing
    else (no inline profiles, losses or discretisation of its own).  It is the same object
    :func:`_vessel` makes, with none of its checks left out: what this one cannot take at once (anything it would
    refuse, and every other form) goes to :func:`_vessel`, which reads it or names the fault.  Per vessel of the
    100-vessel tree about half of :func:`_vessel`'s time (6–7 against 12–13 µs of CPU at load 5: no method calls
    per value, no ``where`` text, the profiles made without their dataclasses' ``__init__``);
    ``tests/io/test_plain_vessels.py`` checks that both give the same vessels and the same errors."""
    if plain is None or type(spec) is not dict:
        return None
    keys = spec.keys()
    wall = "young_modulus" in spec
    if (not (keys <= _PLAIN_KEYS and keys >= _PLAIN_REQUIRED) or ("area" in spec) == ("radius" in spec)
            or ("wave_speed" in spec) + ("stiffness" in spec) + wall != 1
            or ("thickness" in spec) + ("wall_law" in spec) != (2 if wall else 0)):
        return None
    name, proximal, distal = spec["name"], spec["proximal"], spec["distal"]
    description = spec.get("description", "")
    if not (isinstance(name, str) and isinstance(proximal, str) and isinstance(distal, str)
            and isinstance(description, str) and name.strip() and proximal.strip() and distal.strip()):
        return None
    length_factor, area_factor, speed_factor, stiffness_factor, modulus_factor, losses = plain
    length = _plain_si(spec["length"], length_factor)
    if length is None:
        return None
    if "area" in spec:
        value = _plain_si(spec["area"], area_factor)
        if value is None:
            return None
        area = pr.constant_of(value, length)
    else:
        value = _plain_si(spec["radius"], length_factor)
        if value is None:
            return None
        area = inputs.area_from_radius(pr.constant_of(value, length))
        if not _bounds_in_range(area):  # _vessel's check of the derived A0 = πr²
            return None
    if "wave_speed" in spec:
        speed = _plain_si(spec["wave_speed"], speed_factor)
        if speed is None:
            return None
        stiffness = inputs.stiffness_from_wave_speed(pr.constant_of(speed, length), area, density)
        if not _bounds_in_range(stiffness):  # _vessel's check of the derived E = ρc²/A0
            return None
        given_as = "wave_speed"
    elif wall:  # E = k √π E_w h A0^-3/2 of a wall law, a Young's modulus and a thickness
        law, modulus, value = spec["wall_law"], _plain_si(spec["young_modulus"], modulus_factor), \
            _plain_si(spec["thickness"], length_factor)
        if not (isinstance(law, str) and law in schema.WALL_LAWS) or modulus is None or value is None:
            return None
        thickness = pr.constant_of(value, length)
        if not _thinner_by_bounds(thickness, area):  # _vessel's check of h < r, by the bounds as it makes it
            return None
        stiffness = inputs.wall_stiffness(law, pr.constant_of(modulus, length), thickness, area)
        if not _bounds_in_range(stiffness):
            return None
        given_as = f"wall:{law}"
    else:
        value = _plain_si(spec["stiffness"], stiffness_factor)
        if value is None:
            return None
        stiffness, given_as = pr.constant_of(value, length), "stiffness"
    return vessel_of({"name": name, "proximal": proximal, "distal": distal, "length": length, "area": area,
                      "stiffness": stiffness, "density": density, "viscosity": viscosity,
                      "viscous": losses["viscous"], "wall": losses["wall"], "wall_parameters": dict(losses["params"]),
                      "discretisation": {}, "stiffness_given_as": given_as, "description": description})


_TERMINATION_KEYS = {"matched": (), "open": (), "closed": (), "resistance": ("resistance",),
                     "windkessel": ("r1", "r2", "compliance"), "impedance": ("table",),
                     "structured-tree": ("alpha", "beta", "min_radius")}
_PLAIN_RESISTANCE = frozenset(("node", "kind", "resistance"))
_TREE_OPTIONAL = ("root_radius", "length_ratio", "k1", "k2", "k3", "wall_law", "viscous", "terminal_impedance")
_TERMINATION_PLAIN = {kind: frozenset(("node", "kind") + needed
                                     + (("outflow_pressure",) if kind in OUTFLOW_KINDS else ()))
                      for kind, needed in _TERMINATION_KEYS.items()}
"""The keys each kind of termination takes that its key loop passes without a word (the kind's own parameters, and
an outflow pressure where it drains to one)."""


def _terminations(reader: _Reader, raw, outflow_default: float = 0.0, vessels=()) -> dict:
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise reader.error("expected an array of tables [[termination]]", "[[termination]]")
    result = {}
    factor = units.bare_factor("resistance", reader.system)
    for i, spec in enumerate(raw):
        # a plain resistance (a node, a bare positive number in range): what the checks below pass, made at once
        if factor is not None and spec.keys() == _PLAIN_RESISTANCE and spec["kind"] == "resistance":
            node, value = spec["node"], _plain_si(spec["resistance"], factor)
            if value is not None and isinstance(node, str) and node.strip() and node not in result:
                result[node] = Resistance(value, outflow_default)
                continue
        node = spec.get("node")
        where = f"termination at node '{node}'" if isinstance(node, str) else f"termination #{i + 1}"
        reader.check_fields(spec, "termination", where)
        node = reader.string(spec, "node", where)
        kind = reader.choice(spec, "kind", schema.TERMINATION_KINDS, where)
        needed = _TERMINATION_KEYS[kind]
        takes_outflow = kind in OUTFLOW_KINDS
        for key in (() if spec.keys() <= _TERMINATION_PLAIN[kind] else spec):  # (plain keys: none is refused below)
            if (key == "active" and kind == "impedance") or (key in _TREE_OPTIONAL and kind == "structured-tree"):
                continue
            if key == "outflow_pressure" and not takes_outflow:
                raise reader.error(f"kind = '{kind}' takes no outflow pressure (only "
                                   f"{', '.join(OUTFLOW_KINDS)} drain to one)", where, key)
            if key not in ("node", "kind", "outflow_pressure") + needed:
                raise reader.error(f"'{key}' does not belong to kind = '{kind}'"
                                   + (f" (it takes {', '.join(needed)})" if needed else " (it takes no parameters)"),
                                   where, key)
        for key in needed:
            if key not in spec:
                raise reader.error(f"kind = '{kind}' needs '{key}'", where, key)
        if node in result:
            raise reader.error("the node is terminated twice", where, "node")
        outflow = (reader.quantity(spec["outflow_pressure"], "pressure", where, "outflow_pressure")
                   if "outflow_pressure" in spec else outflow_default)
        if kind == "matched":
            termination = Matched()
        elif kind == "open":
            termination = Open()
        elif kind == "closed":
            termination = Closed()
        elif kind == "resistance":
            termination = Resistance(reader.quantity(spec["resistance"], "resistance", where, "resistance",
                                                     positive=True), outflow_pressure=outflow)
        elif kind == "windkessel":
            if spec["r1"] == "matched":  # the terminal vessel's rho c / A0 at its end
                try:
                    r1 = end_characteristic_impedance(vessels, node)
                except ValueError as error:
                    raise reader.error(f"r1 = 'matched' is the characteristic impedance of the vessel ending here, "
                                       f"but {error}", where, "r1") from None
            else:
                r1 = reader.quantity(spec["r1"], "resistance", where, "r1", nonnegative=True)
            r2 = reader.quantity(spec["r2"], "resistance", where, "r2", nonnegative=True)
            c = reader.quantity(spec["compliance"], "compliance", where, "compliance", nonnegative=True)
            if r1 + r2 <= 0:
                raise reader.error("r1 + r2 must be positive (use kind = 'open' for P = 0)", where, "r1")
            termination = Windkessel(r1, r2, c, outflow_pressure=outflow)
        elif kind == "structured-tree":
            termination = _structured_tree(reader, spec, where, node, vessels, outflow)
        else:
            active = spec.get("active", False)
            if not isinstance(active, bool):
                raise reader.error(f"expected true or false, got {_shown(active)}", where, "active")
            termination = dataclasses.replace(_impedance_table(reader, spec["table"], where),
                                              outflow_pressure=outflow, active=active)
            problem = termination.passivity_problem()
            if problem:
                raise reader.error(problem, where, "table")
        result[node] = termination
    return result


def _elements(reader: _Reader, raw) -> list:
    """The ``[[element]]`` tables: kind, two terminals, the kind's parameters (positive, finite, in the kind's
    dimension), each problem named by element and key."""
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise reader.error("expected an array of tables [[element]]", "[[element]]")
    result, seen = [], {}
    for i, spec in enumerate(raw):
        name = spec.get("name")
        where = f"element '{name}'" if isinstance(name, str) else f"element #{i + 1}"
        reader.check_fields(spec, "element", where)
        name = reader.string(spec, "name", where)
        if name in seen:
            raise reader.error(f"duplicate element name (elements #{seen[name] + 1} and #{i + 1})", where, "name")
        seen[name] = i
        kind = reader.choice(spec, "kind", ELEMENT_KINDS, where)
        needed = ELEMENT_PARAMETERS[kind]
        for key in spec:
            if key in PARAMETER_DIMENSIONS and key not in needed:
                raise reader.error(f"'{key}' does not belong to kind = '{kind}' (it takes {', '.join(needed)})",
                                   where, key)
        nodes = spec.get("nodes")
        if (not isinstance(nodes, list) or len(nodes) != 2
                or not all(isinstance(n, str) and n.strip() for n in nodes)):
            raise reader.error(f"expected two node names [a, b] (one may be \"{GROUND}\"), got {_shown(nodes)}",
                               where, "nodes")
        values = {}
        for key in needed:
            if key not in spec:
                raise reader.error(f"kind = '{kind}' needs '{key}'", where, key)
            values[key] = reader.quantity(spec[key], PARAMETER_DIMENSIONS[key], where, key, positive=True)
        description = reader.text(spec, "description", where)
        result.append(Element(name, kind, tuple(nodes), description=description, **values))
    return result


def _structured_tree(reader, spec, where, node, vessels, outflow):
    """kind = "structured-tree": Olufsen's tree below the node, its blood that of the vessel ending there."""
    try:
        vessel, s = terminal_vessel_end(vessels, node)
    except ValueError as error:
        raise reader.error(f"a structured tree continues the one vessel ending here, but {error}", where,
                           "kind") from None
    if not vessel.viscosity > 0:
        raise reader.error(f"a structured tree's vessels are viscous: vessel '{vessel.name}' ending here has no "
                           "positive [blood] viscosity", where, "kind")
    values = {"density": float(vessel.density), "viscosity": float(vessel.viscosity)}
    values["root_radius"] = (reader.quantity(spec["root_radius"], "length", where, "root_radius", positive=True)
                             if "root_radius" in spec else math.sqrt(float(vessel.area(s)) / math.pi))
    for key in ("alpha", "beta", "length_ratio"):
        if key in spec:
            if not _is_number(spec[key]):
                raise reader.error(f"expected a number, got {_shown(spec[key])}", where, key)
            values[key] = float(spec[key])
    values.setdefault("length_ratio", 50.0)
    values["min_radius"] = reader.quantity(spec["min_radius"], "length", where, "min_radius", positive=True)
    for key, dimension, default in (("k1", "pressure", OLUFSEN_2000_WALL[0]), ("k2", "inverse_length",
                                    OLUFSEN_2000_WALL[1]), ("k3", "pressure", OLUFSEN_2000_WALL[2]),
                                    ("terminal_impedance", "resistance", 0.0)):
        values[key] = reader.quantity(spec[key], dimension, where, key) if key in spec else default
    values["wall_law"] = reader.choice(spec, "wall_law", schema.WALL_LAWS, where, "thin-wall-incompressible")
    values["viscous"] = reader.choice(spec, "viscous", TREE_VISCOUS_MODELS, where, "womersley")
    problem = structured_tree_problem(**values)
    if problem:
        field, message = problem
        if field == "min_radius" and "root_radius" not in spec:
            message += " (the root radius is the terminal vessel's radius at its end; give root_radius to change it)"
        raise reader.error(message, where, field)
    return StructuredTree(**values, outflow_pressure=outflow)


def _frequency_value(reader, value, where, field):
    analysis = reader.document.get("analysis", {})
    bare = 1.0 if analysis.get("frequency_unit", "Hz") == "Hz" else 1.0 / (2.0 * math.pi)
    if isinstance(value, str):
        return reader.quantity(value, "frequency", where, field, nonnegative=True)
    if not _is_number(value) or value < 0:
        raise reader.error(f"expected a non-negative frequency, got {_shown(value)}", where, field)
    return float(value) * bare


def _impedance_table(reader, rows, where):
    if not isinstance(rows, list) or len(rows) < 2:
        raise reader.error("expected at least two rows [f, Re Z, Im Z]", where, "table")
    f, z = [], []
    for row in rows:
        if not isinstance(row, list) or len(row) != 3:
            raise reader.error(f"each row must be [f, Re Z, Im Z], got {_shown(row)}", where, "table")
        f.append(_frequency_value(reader, row[0], where, "table"))
        z.append(reader.quantity(row[1], "resistance", where, "table")
                 + 1j * reader.quantity(row[2], "resistance", where, "table"))
    if np.any(np.diff(f) <= 0):
        raise reader.error("table frequencies must increase strictly", where, "table")
    if any(value == 0 for value in z):
        raise reader.error("an impedance of zero is a short to ground; use kind = 'open'", where, "table")
    return ImpedanceTable(tuple(f), tuple(z))


def _source(reader, spec) -> Source:
    where = "[source]"
    reader.check_fields(spec, "source", where)
    node = reader.string(spec, "node", where)
    kind = reader.choice(spec, "kind", ("flow", "pressure"), where)
    dimension = "flow" if kind == "flow" else "pressure"
    impedance = None
    inflow = {}
    if "inflow" in spec:
        if kind != "flow":
            raise reader.error("an inflow waveform goes with kind = 'flow' (it is the volume flow into the node over "
                               "one beat)", where, "inflow")
        inflow = _inflow(reader, spec["inflow"], where)
    if "mean_flow" in spec:  # the steady flow the equations are linearised about (docs/mean-flow.md)
        mean_flow = reader.quantity(spec["mean_flow"], "flow", where, "mean_flow")
        inflow = {**inflow, "mean_flow": mean_flow} if mean_flow != 0 else inflow  # (0: the Source's default)
    if "impedance" in spec:
        if kind != "pressure":
            raise reader.error("a source impedance goes with kind = 'pressure' (a flow source is ideal)", where,
                               "impedance")
        impedance = "matched" if spec["impedance"] == "matched" else reader.quantity(
            spec["impedance"], "resistance", where, "impedance", positive=True)
    if "table" in spec:
        if "amplitude" in spec or "phase" in spec:
            raise reader.error("give either amplitude/phase or table, not both", where, "table")
        rows = spec["table"]
        if not isinstance(rows, list) or not rows:
            raise reader.error("expected rows [f, amplitude, phase]", where, "table")
        table = []
        for row in rows:
            if not isinstance(row, list) or len(row) != 3:
                raise reader.error(f"each row must be [f, amplitude, phase], got {_shown(row)}", where, "table")
            f = _frequency_value(reader, row[0], where, "table")
            amplitude = reader.quantity(row[1], dimension, where, "table")
            phase = reader.quantity(row[2], "angle", where, "table")
            table.append((f, amplitude * complex(math.cos(phase), math.sin(phase))))
        if np.any(np.diff([r[0] for r in table]) <= 0):
            raise reader.error("table frequencies must increase strictly", where, "table")
        return Source(node=node, kind=kind, amplitude_table=tuple(table), impedance=impedance, **inflow)
    amplitude = reader.quantity(spec.get("amplitude", 1.0), dimension, where, "amplitude")
    phase = reader.quantity(spec.get("phase", 0.0), "angle", where, "phase")
    return Source(node=node, kind=kind, amplitude=amplitude * complex(math.cos(phase), math.sin(phase)),
                  impedance=impedance, **inflow)


_INFLOW_KEYS = ("t", "flow", "units")


def _inflow(reader, value, where) -> dict:
    """``[source] inflow``: a CSV file (relative to the netlist's folder, or the ``folder`` given to the parser; for a
    netlist parsed from a string, to the current directory) read by :func:`lineanalog.io.waveforms.read_inflow`, or
    an inline table ``{ t = [...], flow = [...], units = ["s", "ml/s"] }``.  Returns the Source keywords ``inflow``
    (SI tuples) and ``inflow_origin``."""
    from lineanalog.errors import InputFileError
    from lineanalog.io.waveforms import MAX_WAVEFORM_ROWS, read_inflow

    field = "inflow"
    if isinstance(value, str):
        if not value.strip():
            raise reader.error("expected the name of an inflow file (a CSV of t and Q over one beat, relative to the "
                               "netlist's folder) or an inline table { t = [...], flow = [...] }, got an empty "
                               "string", where, field)
        from_string = reader.source.startswith("<")
        folder = getattr(reader, "folder", None)
        if folder is not None:
            base, relative_to = folder, f"the folder given, {folder}"
        elif from_string:
            base, relative_to = Path.cwd(), "the current directory, as the netlist was not read from a file"
        else:
            base, relative_to = Path(reader.source).parent, "the netlist's folder"
        path = Path(value).expanduser()
        path = path if path.is_absolute() else base / path
        try:
            found, is_file = path.exists(), path.is_file()
        except OSError as error:  # a name the system cannot look up (ENAMETOOLONG, say): Python 3.11 raises
            shown = value if len(value) <= 60 else value[:60] + "…"
            raise reader.error(f"inflow file '{shown}' cannot be looked up ({error.strerror})", where,
                               field) from None
        if not found:
            raise reader.error(f"inflow file '{path}' not found ('{value}' is taken relative to {relative_to})",
                               where, field)
        if not is_file:
            raise reader.error(f"inflow '{path}' is a folder, not a CSV file of t and Q over one beat", where, field)
        try:
            t, q = read_inflow(path)
        except InputFileError as error:
            raise InputFileError(f"{reader.source}: {where}, field '{field}': {error}") from None
        return {"inflow": (t, q), "inflow_origin": str(path)}
    if not isinstance(value, dict):
        raise reader.error(f"expected the name of an inflow file (a CSV of t and Q over one beat, relative to the "
                           f"netlist's folder) or an inline table {{ t = [...], flow = [...] }}, got a "
                           f"{type(value).__name__}", where, field)
    reader.check_keys(value, _INFLOW_KEYS, f"{where} inflow", ("t", "flow"))
    unit_names = value.get("units")
    if unit_names is not None:
        if (not isinstance(unit_names, list) or len(unit_names) != 2
                or not all(isinstance(u, str) and u.strip() for u in unit_names)):
            raise reader.error(f"expected two unit names, of time and of flow, e.g. [\"s\", \"ml/s\"], got "
                               f"{_shown(unit_names)}", where, "inflow.units")
        for unit, dimension in zip(unit_names, ("time", "flow")):
            try:
                units.to_si(f"1 {unit}", dimension)
            except UnitError as error:
                raise reader.error(str(error), where, "inflow.units") from None
    columns = []
    for column, dimension in enumerate(("time", "flow")):
        key = ("t", "flow")[column]
        values = value[key]
        sub = f"inflow.{key}"
        if not isinstance(values, list):
            raise reader.error(f"expected a list of {dimension} values, got a {type(values).__name__}", where, sub)
        if len(values) > MAX_WAVEFORM_ROWS:
            raise reader.error(f"{len(values):,} values, more than the {MAX_WAVEFORM_ROWS:,} rows an inflow over one "
                               "beat may have (a few hundred resolve it)", where, sub)
        if values and all(type(item) is float or (type(item) is int and abs(item) < 2**53) for item in values):
            # bare numbers, the common case (10^5 rows: 7.7 s one by one): one factor, checked as a whole, each
            # value as reader.quantity would (finite, 0 or in SI_RANGE; a flow may be tinier)
            factor = (units.to_si(f"1 {unit_names[column]}", dimension) if unit_names is not None
                      else units.to_si(1.0, dimension, reader.system))
            with np.errstate(over="ignore", invalid="ignore"):
                array = np.array(values, dtype=float) * factor
            low, high = SI_RANGE
            size = np.abs(array)
            bad = ~np.isfinite(array) | (size > high) | ((array != 0) & (size < low) & (dimension != "flow"))
            if not np.any(bad):  # (else one by one below, for the reader's own message)
                columns.append(array.tolist())
                continue
        converted = []
        for item in values:
            if unit_names is not None and _is_number(item):
                item = f"{item!r} {unit_names[column]}"
            converted.append(reader.quantity(item, dimension, where, sub, tiny=dimension == "flow"))
        columns.append(converted)
    t, q = columns
    if len(t) != len(q):
        raise reader.error(f"t has {len(t)} values and flow {len(q)}; give one flow per time", where, "inflow")
    if len(t) < 2:
        raise reader.error(f"an inflow over one beat needs at least two rows (its first and last span the period), "
                           f"got {len(t)}", where, "inflow")
    for i in range(1, len(t)):
        if not t[i] > t[i - 1]:
            raise reader.error(f"times must increase strictly: t[{i}] = {t[i]:g} s is not after t[{i - 1}] = "
                               f"{t[i - 1]:g} s", where, "inflow.t")
    return {"inflow": (tuple(t), tuple(q)), "inflow_origin": f"inline table in {reader.source}"}


def _sites(reader, table, vessels) -> dict:
    """``[sites]``: label → (vessel name, s in m).  ``s`` is a length from the vessel's proximal end, a fraction
    ``"NN%"`` of its length, or ``"start"`` / ``"end"``; it must lie within the vessel."""
    if table is None:
        return {}
    if not isinstance(table, dict):
        raise reader.error("must be a table of label = { vessel = ..., s = ... }", "[sites]")
    lengths = {vessel.name: vessel.length for vessel in vessels}
    sites = {}
    for label, spec in table.items():
        where = f"[sites] site {_shown(label)}"
        if not isinstance(spec, dict):
            raise reader.error(f"expected an inline table {{ vessel = ..., s = ... }}, got {_shown(spec)}", where)
        reader.check_fields(spec, "sites", where)
        name = reader.string(spec, "vessel", where)
        if name not in lengths:
            hint = difflib.get_close_matches(name, list(lengths), n=1)
            hint = f" (did you mean '{hint[0]}'?)" if hint else ""
            raise reader.error(f"no vessel named {_shown(name)}{hint}", where, "vessel")
        length, value = lengths[name], spec["s"]
        if value in ("start", "end"):
            s = 0.0 if value == "start" else length
        elif isinstance(value, str) and value.strip().endswith("%"):
            try:
                fraction = float(value.strip()[:-1]) / 100.0
            except ValueError:
                raise reader.error(f"expected a percentage such as '50%', got {_shown(value)}", where, "s") from None
            s = fraction * length
        else:
            s = reader.quantity(value, "length", where, "s")
        if not (math.isfinite(s) and 0.0 <= s <= length * (1 + 1e-12)):  # 1e-12: a length typed in cm, rounded
            raise reader.error(f"{_shown(value)} is outside the vessel '{name}', which runs from 0 to {length:g} m",
                               where, "s")
        sites[label] = (name, min(s, length))
    return sites


def _is_number(value) -> bool:
    """A finite int or float (not a bool; an int beyond floating point is not a number here)."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _example_unit(dimension: str) -> str:
    return f"1 {units.unit_label(dimension, 'CGS')}"
