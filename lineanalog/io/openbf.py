"""Import openBF network configurations (YAML) as netlist documents.

openBF [1]_ is a 1-D finite-volume blood-flow solver; its models are YAML files with a ``blood`` table and a
``network`` list of vessels.  :func:`read_openbf` turns one into a netlist *document* (the dict a TOML netlist
parses to, see :mod:`lineanalog.model.schema`), which :func:`lineanalog.io.netlist.parse_document` builds a network from
and :func:`lineanalog.io.netlist.write_netlist` saves for editing.  Everything is written in SI, as openBF is.

How openBF's keys map
=====================

=====================  ==============================================================================================
openBF                 netlist
=====================  ==============================================================================================
``label``              vessel ``name`` (must be unique)
``sn``, ``tn``         ``proximal`` = ``"n<sn>"``, ``distal`` = ``"n<tn>"``
``L``                  ``length``
``R0`` | ``Rp, Rd``    ``radius``: constant, or ``linear`` from ``Rp`` to ``Rd`` (openBF tapers R0 linearly)
``E``, ``h0``          ``young_modulus``, ``thickness``, ``wall_law = "thin-wall-incompressible"``
no ``h0``              thickness from openBF's empirical law h0 = R (a e^{bR} + c e^{dR}) [2]_ (see
                       :func:`empirical_thickness`): a constant for a uniform vessel, a PCHIP ``table`` profile of
                       ``thickness_points`` points for a tapered one
``gamma_profile``      the series loss: 2 (parabolic, friction 8πμ) → ``"poiseuille"``; any other value (9, the
                       flat profile with friction 2(γ+2)πμ) → ``"womersley"``, the linear frequency-domain theory of
                       which the flat profile is a time-domain stand-in (unless ``viscous`` is given)
``R1, R2, Cc``         ``windkessel`` termination r1 = R1, r2 = R2, compliance = Cc
``R1, Cc`` (no R2)     "two-element" outlet: R1 is the total peripheral resistance R_T (openBF manual); see ``wk2``
``Rt``                 reflection coefficient: 0 → ``matched``, 1 → ``closed``, −1 → ``open``, otherwise a
                       ``resistance`` Z0 (1 + Rt)/(1 − Rt) with Z0 the lossless characteristic impedance at the end
no outlet data         openBF's default Rt = 0: ``matched``
``inlet_impedance_``   r1 = Z0 and r2 = R1 + R2 − Z0 (what openBF does at run time)
``matching: true``
inlet                  the vessel with an ``inlet`` key, else the one whose ``sn`` is 1 (openBF's rule): a flow
                       source of 1 ml/s (``inlet: P`` gives a 1 mmHg pressure source) at its proximal node, so
                       results are transfer functions per unit inflow; the inlet *waveform* file is named in the
                       description, not imported (a netlist is in the frequency domain)
=====================  ==============================================================================================

Z0 = ρc/A0 uses the same wall law, c² = 2Eh/(3ρR): openBF's β = √(π/A0) h E/(1 − ν²) with ν = 1/2 gives exactly
this wave speed at A = A0, so the netlist's linearised vessels are openBF's vessels about their reference state.

Documented quirks of the format (each has a test)
=================================================

* **YAML 1.1 floats.**  PyYAML implements YAML 1.1, where a float needs a decimal point *and* a signed exponent:
  ``1e-13`` and ``1.0e8`` are read as *strings* (openBF's Julia reader takes them as numbers).  Every numeric field
  accepts a string that is a plain decimal number; anything else is an error naming the vessel and field.
* **Key spellings.**  Older files write keys with spaces (``gamma profile``, ``inlet file``, ``project name``);
  spaces and underscores are treated alike.  (Current openBF reads only ``gamma_profile`` and would silently use
  its default 2 for ``gamma profile``; the importer honours the file's evident intent.)
* **Two-element outlets** (``R1`` and ``Cc`` without ``R2``).  The manual calls R1 "peripheral resistance"; the code
  sets R2 = R1 − Z0 but keeps R1 as the series resistance, so its steady terminal resistance is 2 R1 − Z0.
  ``wk2 = "matched"`` (default) follows the manual and the papers these models come from: r1 = Z0,
  r2 = R1 − Z0, so R1 + R2 = R_T; ``"parallel"`` gives r1 = 0, r2 = R1 (a pure R ∥ C); ``"openbf-code"`` reproduces
  the code (r1 = R1, r2 = R1 − Z0).
* **Outflow pressure** ``Pout`` (Pa) of a Windkessel outlet becomes the termination's ``outflow_pressure``: it lifts
  the mean pressures (a steady state, :mod:`lineanalog.frequency.outflow`), not the response to the inflow.  On a
  reflection outlet (``Rt``) openBF does not use it, and the importer notes that it was left out.
* **Bounded YAML.**  The file is read with PyYAML's safe loader under two limits: nesting at most
  :data:`MAX_YAML_DEPTH` deep (an openBF file needs four levels), and at most :data:`MAX_YAML_NODES` values once
  every alias (``*name``) is expanded, recursive aliases refused; so a small file can neither recurse the reader
  to exhaustion nor expand, like the "billion laughs", into a document no memory holds.  Anchors and merge keys
  (``<<: *defaults``) within those limits read as usual.
* **Checked values.**  Every number must be finite and in the physical range of :mod:`lineanalog.io.ranges`
  (lengths and radii 0.1 µm to 100 m, E 1 Pa to 1e12 Pa, ...); a node id a whole number from 0 to 2^53; a label
  text or a number (``yes``/``no``, which YAML 1.1 reads as booleans, must be quoted); ``inlet`` Q or P.  YAML
  1.1's base-60 numbers (``L: 1:20``, which PyYAML reads as 80) are not numbers here: they are refused naming the
  field.
* **Ignored keys** that have no linear frequency-domain meaning (``Pext``, the reference pressure A0 refers to;
  ``M``; solver settings; ``visco-elastic`` and
  ``phi`` when non-zero) are listed in the netlist description, never dropped silently.

References
----------
.. [1] openBF, the INSIGNEO Institute's 1-D blood-flow solver, https://github.com/INSIGNEO/openBF (Apache-2.0);
   configuration keys as in its manual, docs/src/man/config.md.
.. [2] E. Boileau et al., "A benchmark study of numerical schemes for one-dimensional arterial blood flow
   modelling", Int J Numer Meth Biomed Eng 31:e02732, 2015 (the empirical wall-thickness law, Benchmark 6).
"""

from __future__ import annotations

import math
import re
from collections import Counter
from pathlib import Path

import numpy as np

from lineanalog.errors import InputFileError
from lineanalog.io.ranges import range_problem, thickness_problem

__all__ = ["read_openbf", "openbf_document", "empirical_thickness", "WK2_MODES", "EMPIRICAL_THICKNESS",
           "MAX_YAML_DEPTH", "MAX_YAML_NODES"]

MAX_YAML_DEPTH = 50
"""The deepest nesting of YAML collections read (an openBF file has four levels: file, network, vessel, value)."""

MAX_YAML_NODES = 1_000_000
"""The most values (scalars and collections) a YAML file may hold with every alias expanded."""

EMPIRICAL_THICKNESS = (0.2802, -505.3, 0.1324, -11.14)
"""(a, b [1/m], c, d [1/m]) of the wall-thickness law h = R (a e^{bR} + c e^{dR}), R in m (openBF's constants;
b = −5.053 cm⁻¹, d = −0.1114 cm⁻¹ in the benchmark's CGS form)."""

WK2_MODES = ("matched", "parallel", "openbf-code")

_FLOW_AMPLITUDE = 1.0e-6      # 1 ml/s, in m^3/s: a unit inflow, so results are per ml/s
_PRESSURE_AMPLITUDE = 133.322387415  # 1 mmHg, in Pa
_DEFAULT_FREQUENCIES = {"start": 0.0, "stop": 20.0, "count": 41}

_VESSEL_KEYS = {"label", "sn", "tn", "L", "E", "R0", "Rp", "Rd", "h0", "gamma_profile", "outlet", "R1", "R2", "Cc",
                "Rt", "inlet_impedance_matching", "inlet", "inlet_file", "inlet_number", "Pout"}
_IGNORED_VESSEL_KEYS = {"M", "Pext", "Pc", "to_save", "tosave", "initial_pressure", "initial_flow",
                        "visco-elastic", "visco_elastic", "phi", "Cv"}


def empirical_thickness(radius):
    """Wall thickness from openBF's empirical law, h = R (a e^{bR} + c e^{dR}) (m; R in m) [2]_."""
    a, b, c, d = EMPIRICAL_THICKNESS
    radius = np.asarray(radius, dtype=float)
    return (radius * (a * np.exp(b * radius) + c * np.exp(d * radius)))[()]


def read_openbf(path, *, viscous: str | None = None, wk2: str = "matched", thickness_points: int = 11,
                frequencies: dict | None = None) -> dict:
    """Read an openBF YAML configuration into a netlist document.

    Parameters
    ----------
    path : str or Path
        The ``.yaml``/``.yml`` file.
    viscous : {"none", "poiseuille", "womersley"}, optional
        Series loss model of every vessel; default: from each vessel's ``gamma_profile`` (see the module notes).
    wk2 : {"matched", "parallel", "openbf-code"}
        How an outlet with R1 and Cc but no R2 is read (see the module notes).
    thickness_points : int
        Points of the thickness table of a tapered vessel without ``h0`` (at least 2).
    frequencies : dict, optional
        The ``[analysis] frequency_range`` to write; default 0–20 Hz in 41 steps.

    Returns
    -------
    dict
        A netlist document; ``lineanalog.io.netlist.parse_document(document)`` gives the network.

    Raises
    ------
    InputFileError
        For an unreadable file, invalid YAML, or a vessel with a missing or malformed field (the message names the
        file, the vessel and the field).

    Examples
    --------
    >>> from lineanalog.io.openbf import openbf_document
    >>> doc = openbf_document({"blood": {"rho": 1060, "mu": "4.0e-3"}, "network": [
    ...     {"label": "cca", "sn": 1, "tn": 2, "L": 0.126, "R0": 3e-3, "h0": 3e-4, "E": "7.0e5",
    ...      "R1": "2.4875e8", "R2": 1.8697e9, "Cc": 1.7529e-10}]}, "cca.yaml")
    >>> doc["termination"][0]["r1"], doc["losses"]["viscous"]
    (248750000.0, 'poiseuille')
    """
    path = Path(path)
    return openbf_document(load_yaml(path), str(path), viscous=viscous, wk2=wk2, thickness_points=thickness_points,
                           frequencies=frequencies)


def load_yaml(path) -> dict:
    """Parse a YAML file with PyYAML's safe loader; errors become :class:`InputFileError` naming the file."""
    try:
        import yaml
    except ImportError:  # pragma: no cover - pyyaml is a test dependency
        raise InputFileError(f"{path}: reading openBF YAML needs PyYAML (pip install pyyaml)") from None
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputFileError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputFileError(f"{path}: cannot read the file ({error})") from None
    try:
        config = yaml.load(text, Loader=_bounded_loader())  # noqa: S506 - a SafeLoader, with limits
    except _YamlLimit as error:
        raise InputFileError(f"{path}: {error}") from None
    except yaml.YAMLError as error:
        raise InputFileError(f"{path}: not valid YAML: {error}") from None
    if not isinstance(config, dict):
        raise InputFileError(f"{path}: expected a YAML mapping with 'blood' and 'network', got "
                             f"{type(config).__name__}")
    return config


class _YamlLimit(Exception):
    """A YAML file beyond the reader's limits (nesting depth, expanded size, recursive aliases)."""


_LOADER = []
_NUMBER_TAGS = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")


class _NotSexagesimal:
    """A YAML resolver pattern that matches what ``pattern`` matches, except a value with a colon (a YAML 1.1
    base-60 number; no other int or float has one)."""

    def __init__(self, pattern):
        self.pattern = pattern

    def match(self, value):
        return None if ":" in value else self.pattern.match(value)


def _bounded_loader():
    """PyYAML's SafeLoader with the limits of the module notes (made once, on first use: yaml is imported
    lazily)."""
    if _LOADER:
        return _LOADER[0]
    import yaml

    class BoundedLoader(yaml.SafeLoader):
        def __init__(self, stream):
            super().__init__(stream)
            self._depth = 0

        def compose_node(self, parent, index):
            if self.check_event(yaml.AliasEvent):  # an alias adds no depth of its own; it is counted when expanded
                return super().compose_node(parent, index)
            self._depth += 1
            try:
                if self._depth > MAX_YAML_DEPTH:
                    mark = self.peek_event().start_mark
                    raise _YamlLimit(f"line {mark.line + 1}, column {mark.column + 1}: nested more than "
                                     f"{MAX_YAML_DEPTH} deep (the reader's limit; an openBF file needs four levels)")
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1

        def compose_document(self):
            node = super().compose_document()
            _check_expanded_size(node)
            return node

        def construct_yaml_int(self, node):  # an explicit !!int 1:20 is not base 60 either
            if ":" in str(node.value):
                return self.construct_scalar(node)
            return super().construct_yaml_int(node)

        def construct_yaml_float(self, node):
            if ":" in str(node.value):
                return self.construct_scalar(node)
            return super().construct_yaml_float(node)

    # YAML 1.1's sexagesimal numbers (1:20 is 80, 1:20.5 is 80.5) read as the text they are: a time or a ratio
    # written so is far likelier than a base-60 length, and _number refuses the text naming the field
    BoundedLoader.yaml_implicit_resolvers = {
        first: [(tag, _NotSexagesimal(pattern) if tag in _NUMBER_TAGS else pattern) for tag, pattern in entries]
        for first, entries in yaml.SafeLoader.yaml_implicit_resolvers.items()}
    BoundedLoader.add_constructor("tag:yaml.org,2002:int", BoundedLoader.construct_yaml_int)
    BoundedLoader.add_constructor("tag:yaml.org,2002:float", BoundedLoader.construct_yaml_float)
    _LOADER.append(BoundedLoader)
    return BoundedLoader


def _check_expanded_size(root) -> None:
    """Refuse a composed YAML document that would hold more than MAX_YAML_NODES values with its aliases expanded
    (each node's expanded size counted once, so this is linear in the file), or that refers to itself."""
    import yaml

    sizes: dict[int, int] = {}
    open_nodes: set[int] = set()
    stack = [(root, False)]
    while stack:
        node, closing = stack.pop()
        key = id(node)
        if isinstance(node, yaml.MappingNode):
            children = [item for pair in node.value for item in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        else:
            children = []
        if closing:
            open_nodes.discard(key)
            sizes[key] = 1 + sum(sizes[id(child)] for child in children)
            if sizes[key] > MAX_YAML_NODES:
                mark = node.start_mark
                raise _YamlLimit(f"line {mark.line + 1}: with its aliases (*name) expanded the file holds more than "
                                 f"{MAX_YAML_NODES:,} values (the reader's limit): refused, as an alias bomb would be")
            continue
        if key in sizes:
            continue
        if key in open_nodes:
            mark = node.start_mark
            raise _YamlLimit(f"line {mark.line + 1}: an alias refers to a collection that contains it (a recursive "
                             "alias); an openBF file has none")
        open_nodes.add(key)
        stack.append((node, True))
        stack.extend((child, False) for child in children if id(child) not in sizes)


def openbf_document(config: dict, source: str = "<openBF>", *, viscous: str | None = None, wk2: str = "matched",
                    thickness_points: int = 11, frequencies: dict | None = None) -> dict:
    """Convert a parsed openBF configuration (a dict) into a netlist document; see :func:`read_openbf`."""
    if not isinstance(config, dict):
        raise InputFileError(f"{source}: expected a YAML mapping with 'blood' and 'network', got "
                             f"{type(config).__name__}")
    if wk2 not in WK2_MODES:
        raise ValueError(f"wk2 must be one of {', '.join(WK2_MODES)}, got {wk2!r}")
    if viscous is not None and viscous not in ("none", "poiseuille", "womersley"):
        raise ValueError(f"viscous must be 'none', 'poiseuille' or 'womersley', got {viscous!r}")
    if isinstance(thickness_points, bool) or not isinstance(thickness_points, int) or thickness_points < 2:
        raise ValueError(f"thickness_points must be an integer >= 2, got {thickness_points!r}")
    top = _normalised_keys(config)
    blood = top.get("blood")
    if not isinstance(blood, dict):
        raise InputFileError(f"{source}: missing 'blood' table (rho, mu)")
    blood = _normalised_keys(blood)
    density = _number(blood.get("rho"), source, "blood", "rho", positive=True, dimension="density")
    viscosity = _number(blood.get("mu"), source, "blood", "mu", nonnegative=True, dimension="viscosity")
    network = top.get("network")
    if not isinstance(network, list) or not network or not all(isinstance(v, dict) for v in network):
        raise InputFileError(f"{source}: 'network' must be a non-empty list of vessel tables")

    notes: list[str] = []
    vessels = [_Vessel(_normalised_keys(spec), i, source, density) for i, spec in enumerate(network)]
    names = {}
    for vessel in vessels:
        if vessel.label in names:
            raise InputFileError(f"{source}: vessel '{vessel.label}' (#{vessel.index + 1}): label used twice "
                                 f"(also vessel #{names[vessel.label] + 1}); labels must be unique")
        names[vessel.label] = vessel.index

    ends = Counter()
    for vessel in vessels:
        ends[vessel.sn] += 1
        ends[vessel.tn] += 1
    inlet = _inlet_vessel(vessels, source)
    gamma_models = {v.label: _viscous_for(v.gamma, viscosity, viscous) for v in vessels}
    default_model = Counter(gamma_models.values()).most_common(1)[0][0]

    document_vessels, terminations = [], []
    ignored = Counter()
    for vessel in vessels:
        entry = vessel.netlist_entry(thickness_points)
        if gamma_models[vessel.label] != default_model:
            entry["losses"] = {"viscous": gamma_models[vessel.label]}
        document_vessels.append(entry)
        for key in vessel.ignored:
            ignored[key] += 1
        is_end = ends[vessel.tn] == 1
        if is_end:
            terminations.append(vessel.termination(wk2, notes))
        elif vessel.has_outlet_data:
            notes.append(f"vessel '{vessel.label}': outlet data ignored (its distal node joins other vessels)")
    if ends[inlet.sn] != 1:
        raise InputFileError(f"{source}: vessel '{inlet.label}' is the inlet, but its proximal node {inlet.sn} joins "
                             f"{ends[inlet.sn]} vessel ends; the inlet must be at an end node")

    if ignored:
        listing = ", ".join(f"{k} ({n} vessel{'s' if n > 1 else ''})" for k, n in sorted(ignored.items()))
        notes.append(f"keys without a linear frequency-domain meaning, not imported: {listing}")
    unknown = sorted({k for v in vessels for k in v.unknown})
    if unknown:
        notes.append(f"unrecognised vessel keys, not imported: {', '.join(unknown)}")
    inlet_file = _text(inlet.spec.get("inlet_file"), f"{_where(source, inlet.label, inlet.index)}, field "
                       "'inlet_file'") or _text(top.get("inlet_file"), f"{source}: field 'inlet_file'")
    kind = "pressure" if inlet.inlet == "P" else "flow"
    amplitude = _PRESSURE_AMPLITUDE if kind == "pressure" else _FLOW_AMPLITUDE
    title = _text(top.get("project_name"), f"{source}: field 'project_name'") or Path(source).stem
    description = [f"Imported from the openBF configuration {Path(source).name} by lineanalog.io.openbf.",
                   f"{len(vessels)} vessels; inlet: vessel '{inlet.label}' ({kind} source of unit amplitude: "
                   f"{'1 mmHg' if kind == 'pressure' else '1 ml/s'}, so results are per unit {kind})."]
    if inlet_file:
        description.append(f"openBF inlet waveform file: {inlet_file} (not part of the netlist).")
    description.append("Wall: c^2 = 2 E h / (3 rho R) (openBF's tube law linearised, Poisson ratio 1/2).")
    models = Counter(gamma_models.values())
    description.append("Series losses: " + ", ".join(f"{m} ({n} vessels)" for m, n in sorted(models.items()))
                       + ("" if viscous else " (gamma_profile 2 -> poiseuille, other values -> womersley)") + ".")
    description += [note + ("" if note.endswith(".") else ".") for note in notes]
    document = {
        "netlist": {"title": title, "units": "SI", "description": " ".join(description),
                    "references": [f"openBF configuration {Path(source).name}"]},
        "blood": {"density": density, "viscosity": viscosity},
        "losses": {"viscous": default_model},
        "analysis": {"frequency_range": dict(frequencies or _DEFAULT_FREQUENCIES)},
        "vessel": document_vessels,
        "termination": terminations,
        "source": {"node": _node(inlet.sn), "kind": kind, "amplitude": amplitude},
    }
    return document


# --- helpers ----------------------------------------------------------------------------------------------------
def _normalised_keys(table: dict) -> dict:
    """Keys with spaces read as underscores (``gamma profile`` = ``gamma_profile``); the first spelling wins."""
    result = {}
    for key, value in table.items():
        name = str(key).strip().replace(" ", "_")
        result.setdefault(name, value)
    return result


def _where(source, vessel_label, index):
    return f"{source}: vessel '{vessel_label}' (#{index + 1})" if index is not None else f"{source}: {vessel_label}"


def _text(value, where: str) -> str | None:
    """A text field (a title, a file name): a string or a number as written, None when absent or empty."""
    if value is None or value == "":
        return None
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise InputFileError(f"{where}: expected text, got a {type(value).__name__}"
                             + (" (YAML 1.1 reads yes/no/on/off as booleans: quote it)" if isinstance(value, bool)
                                else ""))
    return str(value).strip() or None


def _number(value, source, what, field, *, positive=False, nonnegative=False, index=None,
            dimension: str | None = None) -> float:
    """A finite number from YAML, accepting the YAML 1.1 'floats' PyYAML returns as strings (``1e-13``); with
    ``dimension``, also in its physical range (:mod:`lineanalog.io.ranges`)."""
    where = _where(source, what, index) if index is not None else f"{source}: {what}"
    if value is None:
        raise InputFileError(f"{where}, field '{field}': missing; expected a number")
    if isinstance(value, bool):
        raise InputFileError(f"{where}, field '{field}': expected a number, got a boolean ({value})")
    if isinstance(value, str):
        text = value.strip()
        try:
            number = float(text)
        except ValueError:
            if _SEXAGESIMAL.fullmatch(text):
                raise InputFileError(f"{where}, field '{field}': expected a number, got {_shown(value)}, which "
                                     "YAML 1.1 reads as a base-60 number and this reader does not; write the "
                                     "value itself") from None
            raise InputFileError(f"{where}, field '{field}': expected a number, got {_shown(value)}") from None
        if text.lower() in ("nan", "inf", "+inf", "-inf", "infinity", "-infinity", "+infinity"):
            raise InputFileError(f"{where}, field '{field}': expected a finite number, got {_shown(value)}")
    elif isinstance(value, (int, float)):
        try:
            number = float(value)
        except OverflowError:  # an integer beyond floating point
            raise InputFileError(f"{where}, field '{field}': {_shown(value)} is too large for a number") from None
    else:
        raise InputFileError(f"{where}, field '{field}': expected a number, got a {type(value).__name__}")
    if not math.isfinite(number):
        raise InputFileError(f"{where}, field '{field}': expected a finite number, got {_shown(value)}")
    if positive and not number > 0:
        raise InputFileError(f"{where}, field '{field}': must be positive, got {_shown(value)}")
    if nonnegative and not number >= 0:
        raise InputFileError(f"{where}, field '{field}': must not be negative, got {_shown(value)}")
    if dimension is not None:
        problem = range_problem(number, dimension)
        if problem:
            raise InputFileError(f"{where}, field '{field}': {problem}")
    return number


_SEXAGESIMAL = re.compile(r"[-+]?[0-9][0-9_]*(:[0-5]?[0-9])+(\.[0-9_]*)?")


def _shown(value) -> str:
    """repr of a value for a message, cut to 60 characters."""
    text = repr(value)
    return text if len(text) <= 60 else text[:50] + f"... ({len(text)} characters)"


def _node_id(value, source, label, index, field) -> int:
    number = _number(value, source, label, field, index=index)
    if not 0 <= number <= 2**53 or number != int(number):
        raise InputFileError(f"{_where(source, label, index)}, field '{field}': a node id must be an integer "
                             f"from 0 to 2^53, got {_shown(value)}")
    return int(number)


def _node(number: int) -> str:
    return f"n{number}"


def _viscous_for(gamma, viscosity, forced):
    if forced is not None:
        return forced if viscosity > 0 else "none"
    if viscosity <= 0:
        return "none"
    return "poiseuille" if gamma == 2 else "womersley"


def _inlet_vessel(vessels, source):
    marked = [v for v in vessels if "inlet" in v.spec]
    if len(marked) > 1:
        raise InputFileError(f"{source}: vessels {', '.join(repr(v.label) for v in marked)} all have an 'inlet'; "
                             "a netlist has one source")
    if marked:
        return marked[0]
    first = [v for v in vessels if v.sn == 1]
    if not first:
        raise InputFileError(f"{source}: no inlet: no vessel has an 'inlet' key or source node sn = 1 (openBF's "
                             "rule for the inlet vessel)")
    if len(first) > 1:
        raise InputFileError(f"{source}: vessels {', '.join(repr(v.label) for v in first)} all start at node 1; "
                             "openBF takes the inlet to be the vessel with sn = 1, so it must be unique")
    return first[0]


class _Vessel:
    """One openBF vessel, validated."""

    def __init__(self, spec: dict, index: int, source: str, density: float):
        self.spec, self.index, self.source, self.density = spec, index, source, density
        label = spec.get("label")
        if label is None or (isinstance(label, str) and not label.strip()):
            raise InputFileError(f"{source}: vessel #{index + 1}: field 'label': missing; every vessel needs a label")
        self.label = _text(label, f"{source}: vessel #{index + 1}: field 'label'")

        def number(field, **kw):
            return _number(spec.get(field), source, self.label, field, index=index, **kw)

        self.sn = _node_id(spec.get("sn"), source, self.label, index, "sn")
        self.tn = _node_id(spec.get("tn"), source, self.label, index, "tn")
        if self.sn == self.tn:
            raise InputFileError(f"{_where(source, self.label, index)}, field 'tn': source and target node are both "
                                 f"{self.sn}")
        self.length = number("L", positive=True, dimension="length")
        self.young_modulus = number("E", positive=True, dimension="young_modulus")
        if "R0" in spec:
            self.rp = self.rd = number("R0", positive=True, dimension="length")
            if "Rp" in spec or "Rd" in spec:
                raise InputFileError(f"{_where(source, self.label, index)}, field 'R0': give R0 or Rp/Rd, not both")
        elif "Rp" in spec:
            self.rp = number("Rp", positive=True, dimension="length")
            self.rd = number("Rd", positive=True, dimension="length") if "Rd" in spec else self.rp  # (openBF's)
        else:
            raise InputFileError(f"{_where(source, self.label, index)}, field 'R0': missing radius; give R0 (constant) "
                                 "or Rp and Rd (linear taper)")
        self.h0 = number("h0", positive=True, dimension="length") if "h0" in spec else None
        if self.h0 is not None:  # R is linear from Rp to Rd: thinnest at the smaller end (the empirical law: h < R)
            problem = thickness_problem(self.h0, min(self.rp, self.rd))
            if problem:
                raise InputFileError(f"{_where(source, self.label, index)}, field 'h0': {problem}")
        self.gamma = number("gamma_profile", positive=True) if "gamma_profile" in spec else 2.0  # openBF's default
        if not self.gamma <= 1e3:
            raise InputFileError(f"{_where(source, self.label, index)}, field 'gamma_profile': the velocity profile's "
                                 f"exponent is 2 (parabolic) to about 10 (flat), got {_shown(spec['gamma_profile'])}")
        self.ignored = [k for k in spec if k in _IGNORED_VESSEL_KEYS and not (k == "phi" and _is_zero(spec[k]))
                        and not (k in ("visco-elastic", "visco_elastic") and spec[k] is False)]
        self.unknown = [k for k in spec if k not in _VESSEL_KEYS and k not in _IGNORED_VESSEL_KEYS]
        self.outlet = None
        if "outlet" in spec:
            if not isinstance(spec["outlet"], str):
                raise InputFileError(f"{_where(source, self.label, index)}, field 'outlet': expected wk2, wk3 or "
                                     f"reflection, got {_shown(spec['outlet'])}")
            self.outlet = spec["outlet"].strip().lower()
        self.inlet = "Q"
        if "inlet" in spec:
            inlet = spec["inlet"]
            if not isinstance(inlet, str) or inlet.strip().upper() not in ("Q", "P"):
                raise InputFileError(f"{_where(source, self.label, index)}, field 'inlet': expected Q (a flow inlet) "
                                     f"or P (a pressure inlet), got {_shown(inlet)}")
            self.inlet = inlet.strip().upper()
        self.has_outlet_data = any(k in spec for k in ("R1", "R2", "Cc", "Rt", "outlet"))

    def thickness_at(self, radius):
        return self.h0 if self.h0 is not None else float(empirical_thickness(radius))

    def distal_impedance(self) -> float:
        """Lossless Z0 = rho c / A0 at the distal end, c^2 = 2 E h / (3 rho R)."""
        radius = self.rd
        speed = math.sqrt(2.0 * self.young_modulus * self.thickness_at(radius) / (3.0 * self.density * radius))
        return self.density * speed / (math.pi * radius * radius)

    def netlist_entry(self, thickness_points: int) -> dict:
        entry = {"name": self.label, "proximal": _node(self.sn), "distal": _node(self.tn), "length": self.length}
        if self.rp == self.rd:
            entry["radius"] = self.rp
        else:
            entry["radius"] = {"kind": "linear", "proximal": self.rp, "distal": self.rd}
        entry["young_modulus"] = self.young_modulus
        if self.h0 is not None:
            entry["thickness"] = self.h0
        elif self.rp == self.rd:
            entry["thickness"] = float(empirical_thickness(self.rp))
        else:
            s = np.linspace(0.0, self.length, thickness_points)
            s[-1] = self.length
            radius = self.rp + (self.rd - self.rp) * s / self.length
            entry["thickness"] = {"kind": "table", "positions": [float(x) for x in s],
                                  "values": [float(h) for h in empirical_thickness(radius)], "interpolation": "pchip"}
        entry["wall_law"] = "thin-wall-incompressible"
        notes = [f"openBF vessel #{self.index + 1} (sn {self.sn} -> tn {self.tn})"]
        if self.h0 is None:
            notes.append("no h0: thickness from openBF's empirical law")
        entry["description"] = "; ".join(notes)
        return entry

    def termination(self, wk2: str, notes: list) -> dict:
        """The outlet as a netlist ``[[termination]]`` (a Windkessel outlet with openBF's ``Pout`` as its outflow
        pressure)."""
        entry = self._outlet(wk2, notes)
        if "Pout" in self.spec:
            p_out = _number(self.spec["Pout"], self.source, self.label, "Pout", index=self.index,
                            dimension="pressure")
            if entry["kind"] == "windkessel":
                if p_out:
                    entry["outflow_pressure"] = p_out
            elif p_out:
                notes.append(f"vessel '{self.label}': Pout = {p_out:g} Pa left out (openBF uses it at Windkessel "
                             "outlets only)")
        return entry

    def _outlet(self, wk2: str, notes: list) -> dict:
        spec, node = self.spec, _node(self.tn)
        where = _where(self.source, self.label, self.index)

        def number(field, **kw):
            return _number(spec.get(field), self.source, self.label, field, index=self.index, **kw)

        if self.outlet not in (None, "wk3", "wk2", "reflection"):
            raise InputFileError(f"{where}, field 'outlet': {_shown(spec['outlet'])} is not one of wk2, wk3, "
                                 "reflection")
        r1 = number("R1", nonnegative=True, dimension="resistance") if "R1" in spec else None
        r2 = number("R2", nonnegative=True, dimension="resistance") if "R2" in spec else None
        compliance = number("Cc", nonnegative=True, dimension="compliance") if "Cc" in spec else 0.0
        matching = spec.get("inlet_impedance_matching", False)
        if not isinstance(matching, bool):
            raise InputFileError(f"{where}, field 'inlet_impedance_matching': expected true or false, got "
                                 f"{_shown(matching)}")
        if r1 is not None and self.outlet != "reflection":
            z0 = self.distal_impedance()
            if r2 is not None and r2 != 0.0:
                if matching:
                    total = r1 + r2
                    if total <= z0:
                        raise InputFileError(f"{where}, field 'R1': R1 + R2 = {total:.6g} Pa s/m^3 is not above the "
                                             f"vessel's characteristic impedance {z0:.6g}, which "
                                             "inlet_impedance_matching puts in series")
                    return {"node": node, "kind": "windkessel", "r1": z0, "r2": total - z0, "compliance": compliance}
                return {"node": node, "kind": "windkessel", "r1": r1, "r2": r2, "compliance": compliance}
            # R1 (and Cc) only: R1 is the total peripheral resistance (see the module notes on wk2).
            if wk2 == "parallel":
                return {"node": node, "kind": "windkessel", "r1": 0.0, "r2": r1, "compliance": compliance}
            if r1 <= z0:
                raise InputFileError(f"{where}, field 'R1': the peripheral resistance {r1:.6g} Pa s/m^3 is not above "
                                     f"the vessel's characteristic impedance {z0:.6g}; use wk2='parallel'")
            if wk2 == "openbf-code":
                return {"node": node, "kind": "windkessel", "r1": r1, "r2": r1 - z0, "compliance": compliance}
            return {"node": node, "kind": "windkessel", "r1": z0, "r2": r1 - z0, "compliance": compliance}
        reflection = number("Rt") if "Rt" in spec else 0.0
        if not -1.0 <= reflection <= 1.0:
            raise InputFileError(f"{where}, field 'Rt': a reflection coefficient lies in [-1, 1], got "
                                 f"{_shown(spec['Rt'])}")
        if "Rt" not in spec:
            notes.append(f"vessel '{self.label}': no outlet data, openBF's default Rt = 0 (matched) used")
        if reflection == 0.0:
            return {"node": node, "kind": "matched"}
        if reflection == 1.0:
            return {"node": node, "kind": "closed"}
        if reflection == -1.0:
            return {"node": node, "kind": "open"}
        z0 = self.distal_impedance()
        return {"node": node, "kind": "resistance", "resistance": z0 * (1.0 + reflection) / (1.0 - reflection)}


def _is_zero(value) -> bool:
    try:
        return float(value) == 0.0
    except (TypeError, ValueError, OverflowError):
        return False
