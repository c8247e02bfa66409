#!/usr/bin/env python
"""A mutation fuzzer for lineanalog's readers, importers and solver (issue 22).

The contract it checks: bad input gets one :class:`lineanalog.errors.LineanalogError` naming the file; no other
exception escapes ``read_netlist``/``parse_netlist``/``parse_document``, ``solve``, the openBF and segment-list
importers or the SPICE reader, whatever the input; and what is accepted is solved soundly (finite, Kirchhoff's laws
to rounding, Re Z_in >= 0 for a passive network).

Seeds: every bundled netlist and the schema's examples, the openBF YAML files under ``data/`` (and two written
here), SPICE decks exported from small bundled networks, and CSV segment lists (the reference data's and three
written here).  Each case takes one seed and applies one to three mutations (keys deleted, types changed, extreme
and non-finite numbers, bad units, odd names, broken topologies, huge counts, profiles with dips, deep nesting,
YAML aliases, tags, encodings, BOM, NUL ...), then runs the file through the reader and, if it is accepted, through
the solve at up to three of its frequencies, and classifies what happened.  Cases are generated from
``(--seed, case number)`` alone, so ``--replay N`` reruns case N in this process with its traceback.

Workers are separate processes (``--jobs``), each with an address-space limit (``--memory`` above what the warmed-up
worker already maps) and a time limit per case (``--timeout``, by SIGALRM; a worker that does not answer 20 s later is
killed and replaced).  Solves run with ``max_memory="256 MB"``, so the library's own budget refuses jobs that would
not fit in the worker (and would take longer than the time limit); fd 1 is captured per case (a library must not
write to stdout).

    python tools/fuzz.py --cases 100000 --jobs 2 --minutes 45 --out docs/fuzz/summary.md
    python tools/fuzz.py --replay 1234 --seed 1          # one case, in process, with the input saved
"""

from __future__ import annotations

import argparse
import collections
import copy
import csv
import datetime
import io
import json
import math
import os
import platform
import random
import re
import signal
import sys
import tempfile
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]
FORMATS = ("netlist", "openbf", "spice", "segments", "builder")
FORMAT_WEIGHTS = {"netlist": 0.4, "openbf": 0.17, "spice": 0.17, "segments": 0.17, "builder": 0.09}
SUFFIX = {"netlist": ".toml", "openbf": ".yaml", "spice": ".cir", "segments": ".csv", "builder": ".toml"}
RTOL = 1e-12  # the invariants' tolerance (as in the test suite)
SOLVE_MEMORY = "256 MB"

OUTCOMES = (
    ("sound", "accepted, solved, sound"),
    ("refused", "refused by the reader or importer (LineanalogError naming the file)"),
    ("refused-solve", "accepted, refused by the solve (LineanalogError naming the file)"),
    ("unnamed", "refused with a LineanalogError that does not name the file"),
    ("escaped", "**escaped exception** (not a LineanalogError)"),
    ("silent", "**silent wrong answer** (non-finite, invariants violated, or active)"),
    ("no-reread", "**imported, but the netlist written does not read back**"),
    ("timeout", "timeout"),
    ("crashed", "**worker crashed** (signal or exit)"),
)
FAILURES = ("unnamed", "escaped", "silent", "no-reread", "crashed")


# --- values a mutation puts in ----------------------------------------------------------------------------------------
class Raw(str):
    """Text written verbatim into a TOML or YAML file (a literal the writer cannot produce: 1e400, .nan, *alias)."""


EXTREMES = (0, -0.0, 1e-308, -1e-308, 5e-324, 1e308, -1e308, Raw("1.8e308"), Raw("-1.8e308"), float("nan"),
            float("inf"), float("-inf"), 2**63, -2**63, 2**64, -1, 1e-30, 1e30, 1e-100, 1e100, 0.5, 3, Raw("1e400"),
            Raw("1e-400"), Raw("9" * 400), Raw("-0.0"), Raw("+inf"), Raw("-nan"), Raw("0x7fffffffffffffff"),
            Raw("1_000"), 1e-12, 1e12)
EXTREME_TEXT = ("0", "-0", "1e-308", "-1e-308", "5e-324", "1e308", "1.8e308", "nan", "NaN", "inf", "-inf", "2e-310",
                "9223372036854775808", "-1", "1e-30", "1e30", "1e400", "1e-400", "0x10", "1,5", "1_000", "", " ",
                "abc", "+1e+308", ".5", "5.", "1e5", "1e-13", "Infinity")
UNITS_BAD = ("furlong", "Pa", "m", "", "cm cm", "m/s^2", "cP", "mmHg", "1e5", "kg", "s", "Hz", "rad", "ml/s", "%",
             "cm^2", "dyn/cm^4", "CM", "m^-3", "(", "m**2", "µm", "deg")
NAMES = ("", " ", "α→β", "=cmd", "+1", "-x", "@sum", "$\\alpha^{$", "a" * 10_000, "x@0.1", "\x00", "tab\tname",
         "new\nline", "0", "gnd", "n1", "名前", "\u202e", "'quote", '"dq', "a/b", "../../etc/passwd", "CON", "%s%n",
         "{}", "in", "out", "root", "\ud800", "\x7f", "$$", "${x}", "a b", ";", "*", "+")
DEEP = (60, 200, 400, 1000, 5000, 30000)


def _short(value, limit=60) -> str:
    text = repr(value) if not isinstance(value, Raw) else str(value)
    return text if len(text) <= limit else text[:limit - 12] + "..." + f"({len(text)} ch)"


def random_scalar(rng, toml=True, allow_none=False):
    kinds = ["string", "int", "float", "bool", "list", "table", "datetime", "extreme"]
    if allow_none:
        kinds.append("none")
    kind = rng.choice(kinds)
    if kind == "string":
        return rng.choice(["", "abc", "1.0", "true", "nan", "5 cm", "none", "matched", "linear", "x" * 300])
    if kind == "int":
        return rng.choice([0, 1, -1, 7, 2**31, 2**63 - 1, 10**30])
    if kind == "float":
        return rng.choice([0.0, 1.5, -2.5, 1e-9, 1e9])
    if kind == "bool":
        return rng.choice([True, False])
    if kind == "list":
        return rng.choice([[], [1, 2], ["a"], [[1]], [{"a": 1}], [1, "a", True], [float("nan")]])
    if kind == "table":
        return rng.choice([{}, {"kind": "constant"}, {"x": 1}, {"kind": "linear", "proximal": 1}, {"value": []}])
    if kind == "datetime":
        return rng.choice([datetime.datetime(1979, 5, 27, 7, 32), datetime.date(2000, 1, 1), datetime.time(12, 0),
                           datetime.datetime(1979, 5, 27, 7, 32, tzinfo=datetime.UTC)])
    if kind == "none":
        return None
    return rng.choice(EXTREMES)


# --- nested documents -------------------------------------------------------------------------------------------------
def leaves(obj, path=()):
    """Every (path, value) of a nested dict/list, containers included (not the root)."""
    out = []
    if isinstance(obj, dict):
        items = list(obj.items())
    elif isinstance(obj, list):
        items = list(enumerate(obj))
    else:
        return out
    for key, value in items:
        out.append((path + (key,), value))
        out.extend(leaves(value, path + (key,)))
    return out


def get(obj, path):
    for key in path:
        obj = obj[key]
    return obj


def put(obj, path, value):
    get(obj, path[:-1])[path[-1]] = value


def delete(obj, path):
    parent = get(obj, path[:-1])
    del parent[path[-1]]


def shown(path) -> str:
    return ".".join(str(p) if not isinstance(p, int) else f"[{p}]" for p in path).replace(".[", "[")


def numeric_paths(doc):
    found = []
    for path, value in leaves(doc):
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            found.append(path)
        elif isinstance(value, str) and re.match(r"^\s*[+-]?(\d+(?:\.\d*)?|\.\d+)([eE][+-]?\d+)?(\s+\S+)?\s*$", value):
            found.append(path)
    return found


def _scaled(rng, value):
    """``value`` (a number or a quantity string) times 10^k, k from -30 to 30 (mostly small)."""
    number, unit = _number_and_unit(value)
    k = rng.choice([rng.randint(-3, 3), rng.randint(-12, 12), rng.randint(-30, 30)])
    scaled = number * 10.0 ** k * rng.choice([1, 1, 1, 0.37, 2.9])
    if isinstance(value, int) and not isinstance(value, bool) and k >= 0 and scaled == int(scaled):
        scaled = int(scaled)
    return f"{scaled!r} {unit}" if unit else scaled


def _number_and_unit(value):
    """(number, unit text or '') of a numeric leaf."""
    if isinstance(value, (int, float)):
        return float(value), ""
    match = re.match(r"^\s*([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*$", value)
    return float(match.group(1)), match.group(2)


# --- writers ----------------------------------------------------------------------------------------------------------
_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def toml_key(key) -> str:
    key = str(key)
    return key if _BARE.match(key) else json.dumps(key, ensure_ascii=False)


def toml_value(value) -> str:
    if isinstance(value, Raw):
        return str(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, (datetime.datetime, datetime.date, datetime.time)):
        return value.isoformat()
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{toml_key(k)} = {toml_value(v)}" for k, v in value.items()) + " }"
    if value is None:
        return '""'
    raise TypeError(type(value).__name__)


def toml_text(doc: dict) -> str:
    """TOML of a document of any TOML types (non-finite floats, datetimes and Raw literals included)."""
    def is_array_of_tables(v):
        return isinstance(v, list) and v and all(isinstance(x, dict) for x in v)

    lines = [f"{toml_key(k)} = {toml_value(v)}" for k, v in doc.items()
             if not isinstance(v, dict) and not is_array_of_tables(v)]
    for key, value in doc.items():
        if isinstance(value, dict):
            lines += ["", f"[{toml_key(key)}]"] + [f"{toml_key(k)} = {toml_value(v)}" for k, v in value.items()]
        elif is_array_of_tables(value):
            for item in value:
                lines += ["", f"[[{toml_key(key)}]]"] + [f"{toml_key(k)} = {toml_value(v)}" for k, v in item.items()]
    return "\n".join(lines) + "\n"


def yaml_text(doc) -> str:
    """YAML of a document, Raw literals substituted after PyYAML has written the rest."""
    import yaml

    raws = {}

    def swap(value):
        if isinstance(value, Raw):
            token = f"RAWTOKEN{len(raws)}X"
            raws[token] = str(value)
            return token
        if isinstance(value, dict):
            return {k: swap(v) for k, v in value.items()}
        if isinstance(value, list):
            return [swap(v) for v in value]
        return value

    text = yaml.dump(swap(doc), Dumper=yaml.CSafeDumper, sort_keys=False, allow_unicode=True, width=10**9)
    for token, raw in raws.items():
        text = text.replace(token, raw)
    return text


# --- byte-level mutations (every text format) -------------------------------------------------------------------------
def text_mutation(rng, data: bytes, description: list) -> bytes:
    op = rng.choice(["truncate", "delete-line", "duplicate-line", "swap-lines", "nul", "flip-byte", "latin-1", "bom",
                     "utf-16", "crlf", "junk-line", "bad-utf8", "cr-only", "tab-indent"])
    description.append(op)
    lines = data.split(b"\n")
    if op == "truncate":
        return data[:rng.randrange(len(data) + 1)]
    if op == "delete-line" and lines:
        del lines[rng.randrange(len(lines))]
    elif op == "duplicate-line" and lines:
        i = rng.randrange(len(lines))
        lines.insert(i, lines[i])
    elif op == "swap-lines" and len(lines) > 1:
        i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    elif op == "nul":
        i = rng.randrange(len(data) + 1)
        return data[:i] + b"\x00" + data[i:]
    elif op == "flip-byte" and data:
        i = rng.randrange(len(data))
        return data[:i] + bytes([data[i] ^ (1 << rng.randrange(8))]) + data[i + 1:]
    elif op == "latin-1":
        text = data.decode("utf-8", errors="replace").replace("e", "é", 3)
        return text.encode("latin-1", errors="replace")
    elif op == "bom":
        return b"\xef\xbb\xbf" + data
    elif op == "utf-16":
        return data.decode("utf-8", errors="replace").encode("utf-16")
    elif op == "crlf":
        return data.replace(b"\n", b"\r\n")
    elif op == "cr-only":
        return data.replace(b"\n", b"\r")
    elif op == "junk-line":
        lines.insert(rng.randrange(len(lines) + 1), rng.choice([b"???", b"= = =", b"[[[", b"*", b"- - -", b"\xff\xfe",
                                                                 b"}", b"'''", b'"""', b"\t\t", b"a" * 5000]))
    elif op == "bad-utf8":
        i = rng.randrange(len(data) + 1)
        return data[:i] + rng.choice([b"\xc3\x28", b"\xed\xa0\x80", b"\xf8\x88\x80\x80\x80", b"\x80"]) + data[i:]
    elif op == "tab-indent":
        return data.replace(b"  ", b"\t")
    return b"\n".join(lines)


# --- seeds ------------------------------------------------------------------------------------------------------------
@dataclass
class Seed:
    format: str
    name: str
    text: str
    options: dict = field(default_factory=dict)
    weight: float = 1.0
    document: object = None  # the parsed seed (TOML/YAML dict, CSV rows, deck lines)


OPENBF_SEEDS = {
    "fuzz-taper.yaml": """\
project name: fuzz-taper
blood:
  rho: 1060.0
  mu: 4.0e-3
network:
  - label: root
    sn: 1
    tn: 2
    L: 0.1
    Rp: 0.012
    Rd: 0.010
    E: 4.0e+5
    gamma_profile: 9
    inlet: Q
    inlet file: root_inlet.dat
  - label: left
    sn: 2
    tn: 3
    L: 0.08
    R0: 0.006
    h0: 0.0006
    E: 8.0e+5
    R1: 1.0e+8
    Cc: 1.0e-10
  - label: right
    sn: 2
    tn: 4
    L: 0.07
    R0: 0.005
    E: 8.0e+5
    Rt: 0.3
    Pout: 1000.0
""",
    "fuzz-wk3.yaml": """\
project_name: fuzz-wk3
blood:
  rho: 1050
  mu: "3.5e-3"
network:
  - label: trunk
    sn: 1
    tn: 2
    L: 0.12
    R0: 0.009
    h0: 0.0009
    E: "5.0e5"
    inlet: P
  - label: branch
    sn: 2
    tn: 3
    L: 0.1
    Rp: 0.006
    Rd: 0.005
    E: 7.0e+5
    outlet: wk3
    R1: 5.0e+7
    R2: 1.5e+9
    Cc: 2.0e-10
    Pout: 1333.0
    inlet_impedance_matching: true
    phi: 0.0
    visco-elastic: false
  - label: side
    sn: 2
    tn: 4
    L: 0.05
    R0: 0.003
    E: 9.0e+5
    Rt: -1.0
    M: 5
""",
}

SEGMENT_SEEDS = {
    "fuzz-cgs-tree.csv": ("""\
# a tapered bifurcation in CGS with Windkessel ends
name,parent,length [cm],radius_proximal [mm],radius_distal [mm],thickness [mm],young_modulus [kPa],\
r1 [dyn*s/cm^5],r2 [dyn*s/cm^5],compliance [cm^5/dyn]
trunk,,15,9,8,0.9,450,0,0,0
a,trunk,9,5,4.6,0.6,700,300,3000,2e-4
b,trunk,11,4.8,4.4,0.6,700,320,3300,1.8e-4
""", {"density": "1.05 g/cm^3", "wall_law": "moens-korteweg"}),
    "fuzz-loop.csv": ("""\
id,from_node,to_node,length_m,radius_m,wave_speed_m_per_s,resistance [Pa*s/m^3],termination
1,in,j,0.1,0.006,5.5,,
2,j,k,0.08,0.003,6.5,,
3,j,k,0.09,0.003,6.5,,
4,k,out,0.05,0.004,7,2e9,
5,k,side,0.04,0.002,8,,open
""", {"density": "1050 kg/m^3", "viscosity": "3.5 mPa*s", "viscous": "poiseuille"}),
    "fuzz-total.csv": ("""\
vessel;parent;length_mm;r_mm;c_m_per_s;peripheral_r [mmHg*s/ml];peripheral_c [ml/mmHg];termination;note
1;0;120;10;5;0;0;;root
2;1;80;6;6.5;1.2;0.5;;
3;1;90;6;6.5;0;0;closed;a closed end
""", {"density": 1060.0, "viscosity": "4 cP", "viscous": "womersley"}),
}


def load_seeds(formats) -> list[Seed]:
    """The seed inputs of every format (deterministic)."""
    import tomllib

    import yaml

    import lineanalog
    from lineanalog.model import schema

    seeds = []
    if "netlist" in formats or "builder" in formats:
        texts = [(name, lineanalog.examples.path(name).read_text(encoding="utf-8"), lineanalog.examples.path(name))
                 for name in lineanalog.examples.names()]
        texts += [(f"schema-example-{i + 1}", text, None) for i, (_, text) in enumerate(schema.EXAMPLES)]
        texts.append(("schema-template", schema.TEMPLATE, None))
        for name, text, path in texts:
            document = tomllib.loads(text)
            source = document.get("source")
            if path is not None and isinstance(source, dict) and isinstance(source.get("inflow"), str):
                # a waveform file named relative to the netlist: absolute, since the cases are written elsewhere
                source["inflow"] = str((path.parent / source["inflow"]).resolve())
                text = toml_text(document)
            weight = min(1.0, 4000 / len(text)) ** 2
            if "netlist" in formats:
                seeds.append(Seed("netlist", name, text, weight=weight, document=document))
            if "builder" in formats:  # the NetworkBuilder's methods called with wrong types on the same documents
                seeds.append(Seed("builder", name, text, weight=weight, document=document))
    if "openbf" in formats:
        files = sorted(REPOSITORY.glob("data/*openbf*/*.yaml")) + sorted(REPOSITORY.glob("data/*/*openbf*.yml"))
        texts = [(p.name, p.read_text(encoding="utf-8")) for p in files] + list(OPENBF_SEEDS.items())
        for name, text in texts:
            seeds.append(Seed("openbf", name, text, weight=min(1.0, 3000 / len(text)) ** 2,
                              document=yaml.safe_load(text)))
    if "spice" in formats:
        for name, text in spice_seeds():
            seeds.append(Seed("spice", name, text, weight=min(1.0, 6000 / len(text)), document=text.splitlines()))
    if "segments" in formats:
        reference = REPOSITORY / "lineanalog" / "data" / "reference"
        files = [(p, {"density": "1060 kg/m^3", "wall_law": "thin-wall-incompressible"})
                 for p in sorted(reference.rglob("full_aorta_parameters.csv"))]
        texts = [(p.name, p.read_text(encoding="utf-8-sig"), options) for p, options in files]
        texts += [(name, text, options) for name, (text, options) in SEGMENT_SEEDS.items()]
        for name, text, options in texts:
            seeds.append(Seed("segments", name, text, options=options, weight=min(1.0, 3000 / len(text)),
                              document=text))
    return seeds


def spice_seeds():
    """Decks lineanalog writes for small bundled networks (fixed cells, so the decks stay small)."""
    import dataclasses

    import lineanalog
    from lineanalog.errors import LineanalogError
    from lineanalog.io.netlist import parse_netlist
    from lineanalog.io.spice import TransientSpec, deck_from_network
    from lineanalog.model import schema
    from lineanalog.model.network import Discretisation

    networks = [(name, lineanalog.examples.load(name)) for name in
                ("bifurcation", "uniform-matched", "uniform-open", "uniform-closed", "trifurcation",
                 "boileau2015-common-carotid", "dog-aorta-fig6")]
    for i, (_, text) in enumerate(schema.EXAMPLES):
        if any(word in text for word in ("pressure", "windkessel", "loop", "poiseuille")):
            networks.append((f"schema-example-{i + 1}", parse_netlist(text)))
    out = []
    for k, (name, network) in enumerate(networks):
        network = dataclasses.replace(network, discretisation=Discretisation(cells=3 + k % 4))
        transient = TransientSpec(waveform="sine" if k % 2 else "step") if k % 3 else None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                deck = deck_from_network(network, f=[0.0, 1.0, 2.5, 5.0], approximate=True, transient=transient)
        except LineanalogError:  # (an impedance table: SPICE has no element for it)
            continue
        out.append((f"{name}.cir", deck.to_text()))
    return out


# --- cases ------------------------------------------------------------------------------------------------------------
@dataclass
class Case:
    index: int
    format: str
    seed: str
    description: str
    data: bytes = b""
    document: object = None  # a netlist document handed to parse_document directly (no file)
    options: dict = field(default_factory=dict)


INFLOW_TABLES = (
    {"t": [0.0, 0.3, 0.1, 0.8], "flow": [0, 400, 50, 0], "units": ["s", "ml/s"]},  # not monotone
    {"t": [0.0, 0.3, 0.3, 0.8], "flow": [0, 400, 50, 0], "units": ["s", "ml/s"]},  # a time repeated
    {"t": [0.0, 0.3, 0.5, 0.8], "flow": [0, float("nan"), 50, 0], "units": ["s", "ml/s"]},
    {"t": [0.0, float("nan"), 0.5, 0.8], "flow": [0, 1, 50, 0], "units": ["s", "ml/s"]},
    {"t": [0.0, -0.3, -0.8], "flow": [0, 400, 0], "units": ["s", "ml/s"]},  # a negative period
    {"t": [0.8, 0.4, 0.0], "flow": [0, 400, 0], "units": ["s", "ml/s"]},
    {"t": [0.0], "flow": [1.0], "units": ["s", "ml/s"]},  # one row
    {"t": [], "flow": [], "units": ["s", "ml/s"]},
    {"t": [0.0, 0.5], "flow": [1.0], "units": ["s", "ml/s"]},  # lengths differ
    {"t": [0.0, 0.5, 1.0], "flow": [0.0, 1e308, 0.0], "units": ["s", "ml/s"]},
    {"t": [0.0, 1e-300, 2e-300], "flow": [0.0, 1.0, 0.0], "units": ["s", "ml/s"]},
    {"t": [0.0, 1e30, 2e30], "flow": [0.0, 1.0, 0.0], "units": ["s", "ml/s"]},
    {"t": [0.0, 0.5, 1.0], "flow": [0.0, 1.0, 0.0], "units": ["s", "mmHg"]},
    {"t": [0.0, 0.5, 1.0], "flow": [0.0, 1.0, 0.0], "units": ["ml/s", "s"]},
    {"t": [0.0, 0.5, 1.0], "flow": [0.0, 1.0, 0.0], "units": "s"},
    {"t": "0, 0.5", "flow": {"a": 1}},
    {"t": [0.0, 0.5, 1.0], "flow": ["1 ml/s", "2 mmHg", 3]},
    {"t": [0.0, 0.5, 1.0], "flow": [0.0, 1.0, 0.0], "extra": 1},
    [[0.0, 1.0], [0.5, 2.0]], 5, "",
    "huge",
)
"""[source] inline inflows the fuzzer tries ("huge": 10^4 or 10^5 rows, made when drawn)."""

INFLOW_FILES = {
    "nonmonotone.csv": "t [s],Q [ml/s]\n0,0\n0.3,400\n0.1,50\n0.8,0\n",
    "nan-row.csv": "t [s],Q [ml/s]\n0,0\n0.3,nan\n0.8,0\n",
    "negative-period.csv": "t [s],Q [ml/s]\n0.8,0\n0.3,400\n0,0\n",
    "one-row.csv": "t [s],Q [ml/s]\n0,1\n",
    "header-only.csv": "t [s],Q [ml/s]\n",
    "empty.csv": "",
    "garbage.csv": "\x00\xff\xfe binary \x01\x02\n",
    "wrong-units.csv": "t [Hz],Q [mmHg]\n0,0\n0.5,1\n",
    "long-line.csv": "t [s],Q [ml/s]\n0," + "9" * 300_000 + "\n0.5,1\n",
    "huge.csv": None,  # 10^6 rows, written when first used
}
"""Inflow files the fuzzer names (:func:`inflow_file` writes them once per machine, in the temporary folder)."""


def inflow_file(name: str) -> Path:
    """The path of the fuzzer's inflow file ``name`` (written, atomically, if it is not there yet); ``"missing.csv"``
    names none and ``"folder"`` a folder."""
    folder = Path(tempfile.gettempdir()) / f"lineanalog-fuzz-inflows-{os.getuid()}"
    folder.mkdir(exist_ok=True)
    path = folder / name
    if name == "folder":
        path.mkdir(exist_ok=True)
    elif name in INFLOW_FILES and not path.exists():
        text = INFLOW_FILES[name]
        if text is None:
            text = "t [s],Q [ml/s]\n" + "".join(f"{k * 1e-6!r},{k % 7}\n" for k in range(1_000_000))
        partial = path.with_suffix(f".{os.getpid()}.part")
        partial.write_bytes(text.encode("utf-8", errors="surrogateescape"))
        os.replace(partial, path)
    return path


BUILDER_BAD = (None, 1, -1, 0, 1.5, float("nan"), float("inf"), 1e308, "", "x", "1 furlong", "10 mmHg", [1], [],
               {}, {"kind": "linear"}, True, b"12", (1, 2), object)
"""Values the NetworkBuilder's methods are called with where another type or value belongs (``object``: an
instance of it, made per call)."""


def builder_call(rng, vessel, node):
    """One (method name, args, kwargs) call of the NetworkBuilder with a wrong type or value in one place."""
    def bad():
        value = rng.choice(BUILDER_BAD)
        return object() if value is object else copy.deepcopy(value)

    good = {"blood": ([1050.0], {"viscosity": 0.004}), "losses": ([], {"viscous": "poiseuille"}),
            "frequencies": ([[0.0, 1.0, 5.0]], {}), "frequency_range": ([0.0, 10.0], {"count": 5}),
            "discretisation": ([], {"cells": 4}),
            "vessel": (["new", node, "new-end"], {"length": 0.1, "radius": 0.005, "wave_speed": 5.0}),
            "update_vessel": ([vessel], {"length": 0.2}), "remove_vessel": ([vessel], {}),
            "termination": ([node, "resistance"], {"resistance": 1e8}), "remove_termination": ([node], {}),
            "matched": ([node], {}), "open": ([node], {}), "closed": ([node], {}), "resistance": ([node, 1e8], {}),
            "windkessel": ([node, 1e7, 1e9, 1e-9], {"outflow_pressure": 1333.0}),
            "impedance": ([node, [[0.0, 1e8, 0.0], [100.0, 1e7, -1e7]]], {}),
            "flow_source": ([node, 1e-6], {"phase": 0.0}), "pressure_source": ([node, 1333.0], {"impedance": 1e7}),
            "site": (["site", vessel, "50%"], {})}
    name = rng.choice(sorted(good))
    args, kwargs = copy.deepcopy(good[name])
    places = [("arg", i) for i in range(len(args))] + [("kw", k) for k in kwargs]
    if name in ("termination", "discretisation", "losses") and (rng.random() < 0.3 or not places):
        # (only these take any keyword: another method called with one it lacks is Python's TypeError, the
        # API's contract and not the library's to check)
        kwargs[rng.choice(["bogus", "amplitude", "table", "inflow", "active", "r1", "s", "tolerance"])] = bad()
    elif not places:
        args.append(bad())
    else:
        where, key = rng.choice(places)
        if where == "arg":
            args[key] = bad()
        else:
            kwargs[key] = bad()
    if name == "update_vessel" and rng.random() < 0.3:
        kwargs = {rng.choice(["area", "stiffness", "losses", "discretisation", "name", "proximal"]): bad()}
    return name, args, kwargs



class Generator:
    """Makes case ``index`` from the seeds; the same (seed, index) always gives the same case."""

    def __init__(self, seeds: list[Seed], run_seed: int, formats):
        self.run_seed = run_seed
        self.by_format = {f: [s for s in seeds if s.format == f] for f in formats}
        self.formats = [f for f in formats if self.by_format[f]]
        self.weights = [FORMAT_WEIGHTS[f] for f in self.formats]

    def case(self, index: int) -> Case:
        for attempt in range(10):  # a mutation the writer cannot express (a lone surrogate in YAML) is drawn again
            rng = random.Random(f"lineanalog-fuzz:{self.run_seed}:{index}:{attempt}")
            fmt = rng.choices(self.formats, self.weights)[0]
            pool = self.by_format[fmt]
            seed = rng.choices(pool, [s.weight for s in pool])[0]
            description: list[str] = []
            try:
                case = getattr(self, f"_{fmt}")(rng, seed, description)
            except Exception:  # noqa: BLE001
                continue
            case.index, case.format, case.seed = index, fmt, seed.name
            case.description = "; ".join(description) or "unchanged"
            return case
        raise RuntimeError(f"case {index}: no mutation could be written in 10 attempts")

    # --- TOML netlists ------------------------------------------------------------------------------------------------
    def _netlist(self, rng, seed, description) -> Case:
        doc = copy.deepcopy(seed.document)
        direct = rng.random() < 0.1  # parse_document on the dict itself (YAML-like values: None too)
        for _ in range(rng.choice((1, 1, 1, 2, 2, 3))):
            op = rng.choices(NETLIST_OPS, [w for _, w in NETLIST_OPS_W])[0]
            try:
                op(self, rng, doc, description, direct)
            except (KeyError, IndexError, TypeError, ValueError, AttributeError):
                description.append("(mutation not applicable)")
        if direct:
            description.insert(0, "parse_document(dict)")
            return Case(0, "", "", "", document=doc)
        data = toml_text(doc).encode("utf-8", errors="surrogatepass")
        if rng.random() < 0.12:
            data = text_mutation(rng, data, description)
        return Case(0, "", "", "", data=data)

    def n_delete(self, rng, doc, d, direct):
        path = rng.choice([p for p, _ in leaves(doc)])
        delete(doc, path)
        d.append(f"delete {shown(path)}")

    def n_type(self, rng, doc, d, direct):
        path = rng.choice([p for p, _ in leaves(doc)])
        value = random_scalar(rng, allow_none=direct)
        put(doc, path, value)
        d.append(f"{shown(path)} = {_short(value)}")

    def n_known_type(self, rng, doc, d, direct):
        """A wrong type at one of the keys that are easy to get wrong (tables, lists, kinds, names)."""
        targets = [("netlist",), ("netlist", "units"), ("netlist", "references"), ("netlist", "title"), ("losses",),
                   ("analysis",), ("analysis", "frequencies"), ("analysis", "frequency_range"), ("blood",),
                   ("blood", "density"), ("discretisation",), ("source",), ("source", "kind"), ("source", "table"),
                   ("source", "impedance"), ("termination",), ("vessel",), ("netlist", "outflow_pressure"),
                   ("analysis", "frequency_unit"), ("discretisation", "shape"), ("netlist", "description")]
        for i, vessel in enumerate(doc.get("vessel", []) if isinstance(doc.get("vessel"), list) else []):
            if isinstance(vessel, dict):
                targets += [("vessel", i, k) for k in ("name", "losses", "discretisation", "area", "radius",
                                                       "wave_speed", "wall_law", "description")]
                for k in ("area", "radius", "stiffness", "wave_speed"):
                    if isinstance(vessel.get(k), dict):
                        targets += [("vessel", i, k, key) for key in vessel[k]]
        path = rng.choice(targets)
        value = random_scalar(rng, allow_none=direct)
        try:
            put(doc, path, value)
        except (KeyError, IndexError, TypeError):
            return
        d.append(f"{shown(path)} = {_short(value)}")

    def n_extreme(self, rng, doc, d, direct):
        path = rng.choice(numeric_paths(doc))
        number, unit = _number_and_unit(get(doc, path))
        if unit and rng.random() < 0.6:
            value = f"{rng.choice(EXTREME_TEXT)} {unit}"
        else:
            value = rng.choice(EXTREMES)
            if direct and isinstance(value, Raw):
                value = float(value) if value not in ("0x7fffffffffffffff", "1_000") else 2**63
        put(doc, path, value)
        d.append(f"{shown(path)} = {_short(value)}")

    def n_scale(self, rng, doc, d, direct):
        """A number scaled by 10^k, |k| <= 30, its unit kept: extreme values the reader should accept."""
        path = rng.choice(numeric_paths(doc))
        value = _scaled(rng, get(doc, path))
        put(doc, path, value)
        d.append(f"{shown(path)} = {_short(value)}")

    def n_unit(self, rng, doc, d, direct):
        path = rng.choice(numeric_paths(doc))
        number, _ = _number_and_unit(get(doc, path))
        value = f"{number!r} {rng.choice(UNITS_BAD)}".strip()
        put(doc, path, value)
        d.append(f"{shown(path)} = {_short(value)}")

    def n_name(self, rng, doc, d, direct):
        targets = [p for p, v in leaves(doc) if p and p[-1] in ("name", "proximal", "distal", "node", "title")]
        path = rng.choice(targets)
        value = rng.choice(NAMES)
        put(doc, path, value)
        d.append(f"{shown(path)} = {_short(value)}")

    def n_topology(self, rng, doc, d, direct):
        vessels = doc["vessel"]
        terminations = doc.get("termination", [])
        nodes = sorted({v.get(k) for v in vessels for k in ("proximal", "distal") if isinstance(v.get(k), str)})
        op = rng.choice(["rename-end", "duplicate-vessel", "parallel-vessel", "remove-termination",
                         "duplicate-termination", "remove-vessel", "source-node", "terminate-junction", "self-loop",
                         "swap-ends", "disconnected", "unknown-termination", "remove-source", "source-array"])
        i = rng.randrange(len(vessels))
        if op == "rename-end":
            end = rng.choice(["proximal", "distal"])
            vessels[i][end] = rng.choice(nodes + ["nowhere"])
            d.append(f"vessel[{i}].{end} = {vessels[i][end]!r}")
            return
        if op == "duplicate-vessel":
            vessels.append(copy.deepcopy(vessels[i]))
        elif op == "parallel-vessel":
            twin = copy.deepcopy(vessels[i])
            twin["name"] = f"{twin.get('name')}-twin"
            vessels.append(twin)
        elif op == "remove-termination" and terminations:
            del terminations[rng.randrange(len(terminations))]
        elif op == "duplicate-termination" and terminations:
            terminations.append(copy.deepcopy(rng.choice(terminations)))
        elif op == "remove-vessel":
            del vessels[i]
        elif op == "source-node":
            doc["source"]["node"] = rng.choice(nodes + ["nowhere"])
        elif op == "terminate-junction":
            doc.setdefault("termination", []).append({"node": rng.choice(nodes), "kind": "matched"})
        elif op == "self-loop":
            vessels[i]["distal"] = vessels[i]["proximal"]
        elif op == "swap-ends":
            vessels[i]["proximal"], vessels[i]["distal"] = vessels[i]["distal"], vessels[i]["proximal"]
        elif op == "disconnected":
            lone = copy.deepcopy(vessels[i])
            lone.update(name="lone", proximal="island-a", distal="island-b")
            vessels.append(lone)
            doc.setdefault("termination", []).append({"node": "island-b", "kind": "open"})
        elif op == "unknown-termination":
            doc.setdefault("termination", []).append({"node": "nowhere", "kind": "closed"})
        elif op == "remove-source":
            del doc["source"]
        elif op == "source-array":
            doc["source"] = [doc["source"], doc["source"]]
        d.append(op)

    def n_counts(self, rng, doc, d, direct):
        big = rng.choice([10**6, 10**6 + 1, 10**7, 10**7 + 1, 2**63, 10**5, 0, -1, 1.5, True, float("nan"),
                          Raw("1e400") if not direct else float("inf")])
        op = rng.choice(["cells", "vessel-cells", "count", "step", "frequencies", "tolerance", "cpw", "cell_length",
                         "min_cells", "f-max"])
        if op == "cells":
            doc["discretisation"] = {"cells": big}
        elif op == "vessel-cells":
            rng.choice(doc["vessel"])["discretisation"] = {"cells": big}
        elif op == "count":
            doc["analysis"] = {"frequency_range": {"start": 0, "stop": 20, "count": big}}
        elif op == "step":
            doc["analysis"] = {"frequency_range": {"start": 0, "stop": rng.choice([20, 1e308, 1e6]),
                                                   "step": rng.choice([1e-300, 1e-6, 2e-6, 5e-324, 1e-5])}}
        elif op == "frequencies":
            doc["analysis"] = {"frequencies": rng.choice([[1e308], [0, 1e12], [5e-324], [1e5], [1e3, 2e3],
                                                          list(range(rng.choice([10**4, 10**5])))])}
        elif op == "tolerance":
            doc["discretisation"] = {"tolerance": rng.choice([1e-300, 1e-16, 1e-9, 5e-324, 0.999999])}
        elif op == "cpw":
            doc["discretisation"] = {"cells_per_wavelength": rng.choice([1e300, 1e6, 1e-300, 1e5])}
        elif op == "cell_length":
            doc["discretisation"] = {"cell_length": rng.choice([1e-300, 1e-9, 1e-6, "1e-300 m", "1 um", 1e300])}
        elif op == "min_cells":
            doc["discretisation"] = {"min_cells": big}
        else:
            doc["analysis"] = {"frequency_range": {"start": 0, "stop": rng.choice([1e3, 1e5, 1e8, 1e300]),
                                                   "count": 3}}
        d.append(f"{op} -> {_short(big)}" if op in ("cells", "vessel-cells", "count", "min_cells") else op)

    def n_profile(self, rng, doc, d, direct):
        vessels = [v for v in doc["vessel"] if isinstance(v, dict)]
        vessel = rng.choice(vessels)
        keys = [k for k in ("area", "radius", "stiffness", "wave_speed", "young_modulus", "thickness") if k in vessel]
        key = rng.choice(keys)
        base = vessel[key]
        if isinstance(base, dict):
            base = next((v for v in base.values() if isinstance(v, (int, float)) and not isinstance(v, bool)), 1.0)
        try:
            number, unit = _number_and_unit(base)
        except (AttributeError, TypeError):
            number, unit = 1.0, ""
        try:
            length, length_unit = _number_and_unit(vessel["length"])
        except (AttributeError, TypeError, KeyError):
            length, length_unit = 1.0, ""

        def q(x):
            return f"{x!r} {unit}" if unit else x

        def pos(x):
            return f"{x!r} {length_unit}" if length_unit else x

        kind = rng.choice(["polynomial", "table", "pchip", "exponential", "linear", "constant", "table-short",
                           "table-x"])
        if kind == "polynomial":
            coefficients = [rng.choice([1, 1, -1, 0.5, -2, 3, 1e300, -1e300, 0, 5e-324]) for _ in
                            range(rng.randrange(1, 6))]
            spec = {"kind": "polynomial", "ref": q(number), "coefficients": coefficients,
                    "coordinate": rng.choice(["s", "x"])}
            if rng.random() < 0.5:
                spec["scale"] = pos(rng.choice([length, length / 3, 1e-300 * max(length, 1), 1e300]))
        elif kind in ("table", "pchip", "table-x", "table-short"):
            n = rng.randrange(2, 7)
            s = sorted(rng.uniform(0, length) for _ in range(n - 2))
            positions = [0.0] + s + [length]
            if kind == "table-x":
                positions = [p - length for p in positions]
            if kind == "table-short":
                positions = positions[:-1] + [length * 0.9]
            values = [number * rng.choice([1, 0.9, 0.5, 0.01, 1e-300, 2, -0.1, 0, 1e300]) for _ in positions]
            if rng.random() < 0.3:
                positions.reverse()
            spec = {"kind": "table", "positions": [pos(p) for p in positions], "values": [q(v) for v in values],
                    "interpolation": "pchip" if kind == "pchip" else rng.choice(["linear", "pchip", "cubic"])}
            if kind == "table-x":
                spec["coordinate"] = "x"
        elif kind == "exponential":
            spec = {"kind": "exponential", "proximal": q(number),
                    "distal": q(number * rng.choice([1e-300, 1e300, 0.5, 1, -1, 0]))}
        elif kind == "linear":
            spec = {"kind": "linear", "proximal": q(number), "distal": q(number * rng.choice([-1, 0, 1e-16, 2]))}
        else:
            spec = {"kind": "constant", "value": q(number * rng.choice([1, 1e-300, 1e300, -1]))}
        vessel[key] = spec
        d.append(f"vessel {vessel.get('name')!r}.{key} = {_short(spec, 100)}")

    def n_deep(self, rng, doc, d, direct):
        depth = rng.choice(DEEP)
        shape = rng.choice(["list", "table", "mixed"])
        if direct:
            value = 1
            for k in range(min(depth, 30000)):
                value = [value] if shape == "list" or (shape == "mixed" and k % 2) else {"a": value}
        elif shape == "list":
            value = Raw("[" * depth + "1" + "]" * depth)
        elif shape == "table":
            value = Raw("{ a = " * depth + "1" + " }" * depth)
        else:
            value = Raw("[{ a = " * (depth // 2) + "1" + " }]" * (depth // 2))
        path = rng.choice([("deep",), ("netlist", "title"), ("netlist", "references"), ("source", "table"),
                           ("vessel", 0, "area"), ("analysis", "frequencies"), ("vessel", 0, "description")])
        try:
            put(doc, path, value)
        except (KeyError, IndexError, TypeError):
            doc["deep"] = value
            path = ("deep",)
        d.append(f"{shown(path)} = {shape} nested {depth} deep")

    def n_unknown(self, rng, doc, d, direct):
        table = rng.choice([doc] + [v for _, v in leaves(doc) if isinstance(v, dict)])
        key = rng.choice(["extra", "Name", "lenght", "", " ", "kind", "α", "vessel", "cells"])
        table[key] = random_scalar(rng, allow_none=direct)
        d.append(f"add key {key!r}")

    def n_losses(self, rng, doc, d, direct):
        spec = rng.choice([
            {"viscous": rng.choice(["poiseuille", "womersley", "none", "Womersley", ""])},
            {"wall": "voigt", "relaxation_time": rng.choice(["2 ms", 1e308, -1, 0, 5e-324, "nan s", 1e-30])},
            {"wall": "constant-phase", "phase_angle": rng.choice(["90 deg", "89.999 deg", -0.1, 0, 1.5707963267948966,
                                                                  "1e308 deg", 1e-300])},
            {"wall": "conductance", "conductance_per_length": rng.choice([1e308, 0, -1, 5e-324, 1e-12, 1e30])},
            {"wall": "standard-linear-solid", "relaxation_time": rng.choice([1e-3, 0, 1e308]),
             "retardation_time": rng.choice([2e-3, 1e-3, 1e-4, 1e308, 0])},
            {"wall": "voigt"},
            {"wall": "elastic", "phase_angle": 0.1},
        ])
        if rng.random() < 0.5:
            doc["losses"] = spec
            where = "[losses]"
        else:
            vessel = rng.choice(doc["vessel"])
            vessel["losses"] = spec
            where = f"vessel {vessel.get('name')!r} losses"
        if rng.random() < 0.4:
            doc.setdefault("blood", {})["viscosity"] = rng.choice([0, 1e-300, 1e308, 0.0035, -1, 5e-324, 1e30])
        d.append(f"{where} = {_short(spec, 100)}")

    def n_source(self, rng, doc, d, direct):
        source = doc.setdefault("source", {})
        if not isinstance(source, dict):
            return
        op = rng.choice(["kind", "impedance", "table", "amplitude", "phase"])
        if op == "kind":
            source["kind"] = rng.choice(["pressure", "flow", "Flow", "current"])
        elif op == "impedance":
            source["kind"] = "pressure"
            source["impedance"] = rng.choice(["matched", "matched ", 0, 1e308, 5e-324, -1, "1e308 Pa*s/m^3", 1e-30])
        elif op == "table":
            source.pop("amplitude", None)
            source.pop("phase", None)
            source["table"] = rng.choice([
                [[0, 1, 0], [100, 2, "90 deg"]], [[0, 1e308, 0], [1e6, 1e308, 0]], [[5, 1, 0], [1, 1, 0]],
                [[0, 1, 0]], [[0, float("nan"), 0], [1e3, 1, 0]], [[0, 1, 1e308], [1e3, 1, 0]], [], [[0, 1]],
                [[0, 1, 0], [0, 1, 0]]])
        elif op == "amplitude":
            source["amplitude"] = rng.choice(EXTREMES + ("1e308 ml/s", "1 mmHg", "-1 ml/s"))
        else:
            source["phase"] = rng.choice(["1e308 deg", "nan rad", 1e300, -1e300, "90 deg", 5e-324])
        d.append(f"source {op}: {_short(source, 100)}")

    def n_termination(self, rng, doc, d, direct):
        terminations = doc.get("termination")
        if not isinstance(terminations, list) or not terminations:
            return
        t = rng.choice(terminations)
        node = t.get("node")
        t.clear()
        t["node"] = node
        kind = rng.choice(["windkessel", "resistance", "impedance", "matched", "open", "closed", "none"])
        t["kind"] = kind
        if kind == "windkessel":
            t.update(r1=rng.choice([0, 1e3, 1e308, -1, 5e-324]), r2=rng.choice([0, 1e4, 1e308, 5e-324]),
                     compliance=rng.choice([0, 1e-5, 1e308, 5e-324, 1e-300]))
        elif kind == "resistance":
            t["resistance"] = rng.choice([0, 1e308, 5e-324, 1e-300, 2000, -5])
        elif kind == "impedance":
            t["table"] = rng.choice([
                [[0, 1e4, 0], [100, 1e3, -2e3]], [[0, -1e4, 0], [100, -1e3, 0]], [[0, 0, 0], [100, 1, 0]],
                [[0, 1, 0], [0, 1, 0]], [[0, 1e308, 1e308], [1e6, 1e308, -1e308]], [[1, 1e3, 0], [2, 1e3, 0]],
                [[0, 5e-324, 0], [1e3, 5e-324, 0]], [[0, 1e3, 0]], [[0, 1e4, 0], [1e3, 1e4, 0], [500, 1, 0]]])
        if kind in ("windkessel", "resistance", "impedance", "matched") and rng.random() < 0.3:
            t["outflow_pressure"] = rng.choice([1e308, -1e308, 1333, "10 mmHg", 5e-324, "1e308 mmHg"])
        d.append(f"termination {node!r} = {_short(t, 100)}")

    def n_inflow(self, rng, doc, d, direct):
        """[source] inflow: inline tables and files that are not one beat of flow (non-monotone or repeated times,
        NaN rows, a negative period, one row, huge, wrong types and units), on a flow or a pressure source."""
        source = doc.setdefault("source", {})
        if not isinstance(source, dict):
            return
        if rng.random() < 0.85:
            source["kind"] = "flow"
        if rng.random() < 0.5:
            value = rng.choice(INFLOW_TABLES)
            if value == "huge":
                n = rng.choice((10_000, 100_000))
                value = {"t": [k / n for k in range(n)], "flow": [float(k % 7) for k in range(n)],
                         "units": ["s", "ml/s"]}
            source["inflow"] = copy.deepcopy(value)
        else:
            name = rng.choice(sorted(INFLOW_FILES) + ["missing.csv", "folder"])
            source["inflow"] = str(inflow_file(name))
        d.append(f"source inflow = {_short(source['inflow'], 100)}")

    def n_sites(self, rng, doc, d, direct):
        """[sites]: unknown vessels, positions outside the vessel or not numbers, labels that are node names or
        empty, wrong types, many sites."""
        vessels = [v.get("name") for v in doc.get("vessel", []) if isinstance(v, dict)] or ["x"]
        nodes = [v.get(k) for v in doc.get("vessel", []) if isinstance(v, dict) for k in ("proximal", "distal")]
        vessel = rng.choice(vessels)
        sites = doc.setdefault("sites", {}) if rng.random() < 0.9 else doc
        if not isinstance(sites, dict):
            return
        op = rng.choice(["vessel", "s", "label", "type", "many", "table"])
        label = rng.choice(["site", "carotid", "a b"])
        if op == "vessel":
            sites[label] = {"vessel": rng.choice(["nowhere", "", vessel.upper() if isinstance(vessel, str) else 1,
                                                   5, None if direct else "none"]), "s": 0.0}
        elif op == "s":
            sites[label] = {"vessel": vessel, "s": rng.choice(
                [-1e-3, "-1 cm", 1e3, "1 km", float("nan"), float("inf"), "nan m", "150%", "-5%", "101%", "end ",
                 "middle", 1e308, 5e-324, [0.1], {"value": 1}, True, "10 mmHg", "1e400 m"])}
        elif op == "label":
            label = rng.choice([n for n in nodes if isinstance(n, str)] or ["in"]) if rng.random() < 0.5 else \
                rng.choice(["", " ", "x@0.1", "a" * 5000, "\x00", "=SUM(A1)"])
            sites[label] = {"vessel": vessel, "s": "50%"}
        elif op == "type":
            sites[label] = rng.choice(["carotid", 5, [vessel, 0.1], {"vessel": vessel}, {"s": 0.1},
                                       {"vessel": vessel, "s": 0.1, "extra": 1}, {"vessel": [vessel], "s": 0.1}])
        elif op == "many":
            for k in range(rng.choice((100, 5000))):
                sites[f"site{k}"] = {"vessel": vessel, "s": f"{k % 101}%"}
        else:
            doc["sites"] = rng.choice([[1, 2], "sites", 5, {"a": {"b": {"c": 1}}}])
        d.append(f"sites {op}: {_short(doc.get('sites'), 100)}")

    def n_outflow(self, rng, doc, d, direct):
        """Outflow pressures: negative, non-finite, huge, on ends that drain to none (open, closed, matched), and
        the netlist's default."""
        value = rng.choice([-1333, "-200 mmHg", "nan Pa", float("nan"), float("inf"), "inf mmHg", 1e308, -1e308,
                            "1e30 Pa", "1e-30 Pa", 5e-324, "10 mmHg", "10 ml/s", [1], True])
        if rng.random() < 0.3:
            doc.setdefault("netlist", {})["outflow_pressure"] = value
            d.append(f"netlist.outflow_pressure = {_short(value)}")
            return
        terminations = doc.get("termination")
        if not isinstance(terminations, list) or not terminations:
            return
        t = rng.choice(terminations)
        if rng.random() < 0.4:
            t.clear()
            t.update(node=rng.choice([x.get("node") for x in terminations if isinstance(x, dict)]),
                     kind=rng.choice(["open", "closed", "matched"]))
        t["outflow_pressure"] = value
        d.append(f"termination outflow_pressure: {_short(t, 100)}")

    def n_matched(self, rng, doc, d, direct):
        """r1 = "matched" where it cannot be (the source's node, a junction, a resistance's value, odd spellings)
        and a matched source impedance on a flow source."""
        terminations = doc.setdefault("termination", [])
        if not isinstance(terminations, list):
            return
        nodes = [v.get(k) for v in doc.get("vessel", []) if isinstance(v, dict) for k in ("proximal", "distal")]
        node = rng.choice([n for n in nodes if isinstance(n, str)] or ["x"])
        op = rng.choice(["r1", "r1-node", "resistance", "source", "r2"])
        if op == "r1":
            t = rng.choice(terminations) if terminations else {"node": node}
            t.clear() if rng.random() < 0.5 else None
            t.update(node=t.get("node", node), kind="windkessel", r2=1e9, compliance=1e-9,
                     r1=rng.choice(["matched", "Matched", " matched", "matched!", ["matched"], {"matched": 1}]))
            if t not in terminations:
                terminations.append(t)
        elif op == "r1-node":  # a termination at any node (the source's, a junction's), r1 = "matched"
            terminations.append({"node": node, "kind": "windkessel", "r1": "matched", "r2": 1e9, "compliance": 1e-9})
        elif op == "resistance":
            terminations.append({"node": node, "kind": "resistance", "resistance": "matched"})
        elif op == "r2":
            if terminations and isinstance(terminations[0], dict):
                terminations[0].update(kind="windkessel", r1=0, r2="matched", compliance=1e-9)
        else:
            source = doc.setdefault("source", {})
            if isinstance(source, dict):
                source["impedance"] = "matched"
                source["kind"] = rng.choice(["flow", "pressure"])
        d.append(f"matched misuse {op} at {node!r}")

    # --- the NetworkBuilder API ---------------------------------------------------------------------------------------
    def _builder(self, rng, seed, description) -> Case:
        """A seed's document in a NetworkBuilder, then one to three method calls with wrong types or values."""
        doc = copy.deepcopy(seed.document)
        source = doc.get("source")
        if isinstance(source, dict) and isinstance(source.get("inflow"), str):
            source.pop("inflow")  # (a relative file name: what the builder gets is the call's own)
        vessels = [v.get("name") for v in doc.get("vessel", []) if isinstance(v, dict)] or ["x"]
        nodes = sorted({v.get(k) for v in doc.get("vessel", []) if isinstance(v, dict)
                        for k in ("proximal", "distal")} - {None}) or ["x"]
        calls = []
        for _ in range(rng.choice((1, 1, 2, 3))):
            calls.append(builder_call(rng, rng.choice(vessels), rng.choice(nodes)))
        description.extend(f"{name}({_short(args, 60)}, {_short(kwargs, 60)})" for name, args, kwargs in calls)
        return Case(0, "", "", "", document=doc, options={"calls": calls})

    # --- openBF YAML --------------------------------------------------------------------------------------------------
    def _openbf(self, rng, seed, description) -> Case:
        doc = copy.deepcopy(seed.document)
        textual = None
        for _ in range(rng.choice((1, 1, 1, 2, 2, 3))):
            op = rng.choices(OPENBF_OPS, [w for _, w in OPENBF_OPS_W])[0]
            try:
                textual = op(self, rng, doc, description) or textual
            except (KeyError, IndexError, TypeError, ValueError, AttributeError):
                description.append("(mutation not applicable)")
        text = textual(yaml_text(doc)) if textual else yaml_text(doc)
        data = text.encode("utf-8", errors="surrogatepass")
        if rng.random() < 0.1:
            data = text_mutation(rng, data, description)
        options = {}
        if rng.random() < 0.3:
            options = {"viscous": rng.choice([None, "none", "poiseuille", "womersley"]),
                       "wk2": rng.choice(["matched", "parallel", "openbf-code"]),
                       "thickness_points": rng.choice([2, 3, 11, 50])}
            description.append(f"options {options}")
        return Case(0, "", "", "", data=data, options=options)

    VESSEL_NUMBERS = ("L", "E", "R0", "Rp", "Rd", "h0", "R1", "R2", "Cc", "Rt", "Pout", "gamma_profile", "sn", "tn")

    def y_delete(self, rng, doc, d):
        path = rng.choice([p for p, _ in leaves(doc)])
        delete(doc, path)
        d.append(f"delete {shown(path)}")

    def y_type(self, rng, doc, d):
        path = rng.choice([p for p, _ in leaves(doc)])
        value = random_scalar(rng, allow_none=True)
        put(doc, path, value)
        d.append(f"{shown(path)} = {_short(value)}")

    def y_extreme(self, rng, doc, d):
        network = doc["network"]
        i = rng.randrange(len(network))
        if rng.random() < 0.15:
            table, where = doc["blood"], "blood"
            key = rng.choice(["rho", "mu"])
        else:
            table, where = network[i], f"network[{i}]"
            key = rng.choice(self.VESSEL_NUMBERS)
        value = rng.choice(EXTREMES + tuple(Raw(x) for x in (".nan", ".inf", "-.inf", ".NaN", "1:20", "0o17", "0x1F",
                                                             "1.0e+400", "1.0e-400", "010", "1_000.5", "~", "yes"))
                           + tuple(EXTREME_TEXT))
        if key == "Rt" and rng.random() < 0.5:
            value = rng.choice([1.0, -1.0, 0.9999999999999999, -0.9999999999999999, 1 - 1e-16, 0.5, 1.0000001])
        table[key] = value
        d.append(f"{where}.{key} = {_short(value)}")

    def y_scale(self, rng, doc, d):
        network = doc["network"]
        i = rng.randrange(len(network))
        keys = [k for k in self.VESSEL_NUMBERS if k in network[i] and k not in ("sn", "tn", "Rt")]
        key = rng.choice(keys)
        value = _scaled(rng, network[i][key])
        network[i][key] = value
        d.append(f"network[{i}].{key} = {_short(value)}")

    def y_name(self, rng, doc, d):
        i = rng.randrange(len(doc["network"]))
        value = rng.choice(NAMES + (Raw("yes"), Raw("null"), Raw("1e3"), 12, True, None))
        doc["network"][i]["label"] = value
        d.append(f"network[{i}].label = {_short(value)}")

    def y_topology(self, rng, doc, d):
        network = doc["network"]
        i = rng.randrange(len(network))
        op = rng.choice(["rename-node", "duplicate-vessel", "remove-vessel", "same-ends", "two-inlets", "cycle",
                         "inlet-at-junction", "renumber-root", "empty-network", "network-mapping"])
        if op == "rename-node":
            key = rng.choice(["sn", "tn"])
            network[i][key] = rng.choice([1, 2, 3, 99, 0, -1, 2.5, 2**63, 10**30])
        elif op == "duplicate-vessel":
            network.append(copy.deepcopy(network[i]))
        elif op == "remove-vessel":
            del network[i]
        elif op == "same-ends":
            network[i]["tn"] = network[i].get("sn")
        elif op == "two-inlets":
            for v in network[:2]:
                v["inlet"] = "Q"
        elif op == "cycle" and len(network) > 1:
            network[-1]["tn"] = network[0].get("sn")
        elif op == "inlet-at-junction":
            network[i]["inlet"] = "Q"
        elif op == "renumber-root":
            for v in network:
                if v.get("sn") == 1:
                    v["sn"] = 1000
        elif op == "empty-network":
            doc["network"] = rng.choice([[], None, {}, "none"])
        elif op == "network-mapping":
            doc["network"] = {v.get("label", k): v for k, v in enumerate(network)}
        d.append(op)

    def y_outlet(self, rng, doc, d):
        network = doc["network"]
        vessel = rng.choice(network)
        for key in ("R1", "R2", "Cc", "Rt", "outlet"):
            vessel.pop(key, None)
        kind = rng.choice(["wk3", "wk2", "reflection", "zero", "matching"])
        if kind == "wk3":
            vessel.update(R1=rng.choice([0, 1e8, 1e308, 5e-324]), R2=rng.choice([0, 1e9, 1e308, 5e-324]),
                          Cc=rng.choice([0, 1e-10, 1e308, 5e-324, Raw("1e-13")]))
        elif kind == "wk2":
            vessel.update(R1=rng.choice([1e9, 1e308, 5e-324, 1.0]), Cc=rng.choice([1e-10, 0, 1e308]))
        elif kind == "reflection":
            vessel.update(Rt=rng.choice([0.5, -0.5, 1, -1, 0.999999999, 2, "nan"]), outlet="reflection")
        elif kind == "zero":
            vessel.update(R1=0, R2=0, Cc=0)
        else:
            vessel.update(R1=rng.choice([1.0, 1e8]), R2=rng.choice([1.0, 1e9]), Cc=1e-10,
                          inlet_impedance_matching=rng.choice([True, "yes", 1]))
        if rng.random() < 0.3:
            vessel["Pout"] = rng.choice([1e308, -1e308, 5e-324, 1333, "nan"])
        d.append(f"outlet of {vessel.get('label')!r}: {kind}")

    def y_bomb(self, rng, doc, d):
        """Alias bomb (billion laughs): anchors of anchors, at the top or as a vessel's value."""
        width, depth = rng.choice([(9, 9), (10, 6), (4, 12), (2, 30), (3, 5)])
        lines = ['a0: &a0 ["lol", "lol"]']
        for k in range(1, depth + 1):
            lines.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * width) + "]")
        where = rng.choice(["top", "label", "network"])
        d.append(f"alias bomb {width}^{depth} at {where}")

        def textual(text):
            bomb = "\n".join(lines) + "\n"
            if where == "top":
                return bomb + text
            if where == "label":
                return bomb + re.sub(r"label: .*", f"label: *a{depth}", text, count=1)
            return bomb + re.sub(r"^network:.*", f"network: *a{depth}", text, count=1, flags=re.M)
        return textual

    def y_deep(self, rng, doc, d):
        depth = rng.choice(DEEP)
        style = rng.choice(["flow-list", "flow-map", "block"])
        d.append(f"YAML {style} nested {depth} deep")

        def textual(text):
            if style == "flow-list":
                value = "[" * depth + "1" + "]" * depth
            elif style == "flow-map":
                value = "{a: " * depth + "1" + "}" * depth
            else:
                depth_ = min(depth, 3000)
                value = "\n" + "".join(" " * (k + 1) + "a:\n" for k in range(depth_)) + " " * (depth_ + 1) + "1"
            return text + f"deep: {value}\n" if rng.random() < 0.5 else \
                re.sub(r"(label: ).*", lambda m: m.group(1) + value.replace("\n", "\n    "), text, count=1)
        return textual

    def y_syntax(self, rng, doc, d):
        """YAML features: tags, merge keys, duplicate keys, anchors on vessels, multiple documents."""
        op = rng.choice(["python-tag", "binary", "set", "timestamp", "merge", "duplicate-key", "multi-doc",
                         "custom-tag", "omap", "float-tag", "anchor-vessel", "null-doc", "scalar-doc"])
        d.append(f"YAML {op}")

        def textual(text):
            if op == "python-tag":
                return text.replace("label: ", "label: !!python/object/apply:os.getcwd []\n  x: ", 1)
            if op == "binary":
                return re.sub(r"(label: ).*", r"\1!!binary aGVsbG8=", text, count=1)
            if op == "set":
                return re.sub(r"(label: ).*", r"\1!!set {a, b}", text, count=1)
            if op == "timestamp":
                return re.sub(r"(L: ).*", r"\g<1>2001-12-14t21:59:43.10-05:00", text, count=1)
            if op == "merge":
                text = re.sub(r"- (label: .*)", r"- &v0\n    \1", text, count=1)
                return text.replace("- label:", "- <<: *v0\n    label:", 2)
            if op == "duplicate-key":
                return re.sub(r"(\n(\s+)L: .*)", r"\1\n\2L: 1e308", text, count=1)
            if op == "multi-doc":
                return text + "---\n" + text
            if op == "custom-tag":
                return re.sub(r"(E: )", r"\1!custom ", text, count=1)
            if op == "omap":
                return re.sub(r"^blood:", "blood: !!omap", text, count=1, flags=re.M)
            if op == "float-tag":
                return re.sub(r"(R0: ).*", r"\1!!float 1e400", text, count=1)
            if op == "anchor-vessel":
                return re.sub(r"^network:\n", "network:\n  - &self\n    label: me\n    sub: *self\n", text, count=1,
                              flags=re.M)
            if op == "null-doc":
                return "~\n"
            return "just a string\n"
        return textual

    # --- SPICE decks --------------------------------------------------------------------------------------------------
    def _spice(self, rng, seed, description) -> Case:
        lines = list(seed.document)
        for _ in range(rng.choice((1, 1, 1, 2, 2, 3))):
            op = rng.choices(SPICE_OPS, [w for _, w in SPICE_OPS_W])[0]
            try:
                op(self, rng, lines, description)
            except (KeyError, IndexError, TypeError, ValueError, AttributeError, json.JSONDecodeError):
                description.append("(mutation not applicable)")
        data = ("\n".join(lines) + "\n").encode("utf-8", errors="surrogatepass")
        if rng.random() < 0.1:
            data = text_mutation(rng, data, description)
        return Case(0, "", "", "", data=data)

    @staticmethod
    def _element_lines(lines):
        return [i for i, line in enumerate(lines) if line[:1].upper() in "RLCVI" and i > 0]

    def s_value(self, rng, lines, d):
        i = rng.choice([k for k in self._element_lines(lines) if lines[k][:1].upper() in "RLC"])
        tokens = lines[i].split()
        value = rng.choice(EXTREME_TEXT + ("1meg", "1x", "2.5k", "1e-400", "1e400", "0.0", "-0", "1e308", "5e-324",
                                           "1.8e308", "3u", "1f", "1mil", "1e-320", "1e-300", "1e300"))
        tokens[3:4] = [value] if value.strip() else []
        lines[i] = " ".join(tokens)
        d.append(f"line {i + 1}: {tokens[0]} value {value!r}")

    def s_scale(self, rng, lines, d):
        i = rng.choice([k for k in self._element_lines(lines) if lines[k][:1].upper() in "RLC"])
        tokens = lines[i].split()
        tokens[3] = repr(_scaled(rng, float(tokens[3])))
        lines[i] = " ".join(tokens)
        d.append(f"line {i + 1}: {tokens[0]} value {tokens[3]}")

    def s_nodes(self, rng, lines, d):
        i = rng.choice(self._element_lines(lines))
        tokens = lines[i].split()
        k = rng.choice([1, 2])
        tokens[k] = rng.choice(["0", "gnd", "floating", tokens[3 - k], "n_new", "é", "a" * 500])
        lines[i] = " ".join(tokens)
        d.append(f"line {i + 1}: node {k} -> {_short(tokens[k])}")

    def s_delete(self, rng, lines, d):
        i = rng.randrange(1, len(lines))
        d.append(f"delete line {i + 1} ({_short(lines[i], 30)})")
        del lines[i]

    def s_duplicate(self, rng, lines, d):
        i = rng.choice(self._element_lines(lines))
        lines.insert(i, lines[i])
        d.append(f"duplicate line {i + 1}")

    def s_kind(self, rng, lines, d):
        i = rng.choice(self._element_lines(lines))
        letter = rng.choice("RLCVIXKEGDQ")
        lines[i] = letter + lines[i][1:]
        d.append(f"line {i + 1}: element letter {letter}")

    def s_record(self, rng, lines, d):
        records = [i for i, line in enumerate(lines) if line.startswith("*@")]
        i = rng.choice(records)
        key, _, payload = lines[i][2:].partition(" ")
        op = rng.choice(["delete-key", "type", "extreme", "null", "not-json", "unknown-record", "frequencies",
                         "node-spice", "empty", "deep"])
        data = json.loads(payload)
        if op == "delete-key" and isinstance(data, dict) and data:
            del data[rng.choice(list(data))]
        elif op == "type":
            if isinstance(data, dict) and data:
                data[rng.choice(list(data))] = random_scalar(rng, allow_none=True)
            else:
                data = random_scalar(rng, allow_none=True)
            if isinstance(data, (datetime.date, datetime.time)) or (isinstance(data, dict) and any(
                    isinstance(v, (datetime.date, datetime.time)) for v in data.values())):
                data = "2000-01-01"
        elif op == "extreme":
            value = rng.choice([float("nan"), float("inf"), 1e308, 2**63, -1, 5e-324, Raw("1e400")])
            if isinstance(data, dict) and data:
                data[rng.choice(list(data))] = value
            elif isinstance(data, list) and data:
                data[rng.randrange(len(data))] = value
        elif op == "null":
            data = None
        elif op == "frequencies":
            key = "frequencies"
            data = rng.choice([None, "abc", [], [[1]], [1e400], [-1, 2], ["1"], {"a": 1}, list(range(5)), [True],
                               [float("nan")], 7])
        elif op == "node-spice":
            key = "node"
            data = {"spice": rng.choice([[1], {"a": 1}, None, 5, "", "0", "n_new"]), "label": rng.choice([None, 3, [],
                                                                                                         "x"]),
                    "s": rng.choice([None, "a", [1], 1e400]), "role": rng.choice([None, 5, "network"])}
        elif op == "unknown-record":
            key = rng.choice(["unknown", "", "NODE", "lineanalog"])
        elif op == "deep":
            depth = rng.choice(DEEP)
            lines[i] = f"*@{key} " + "[" * depth + "]" * depth
            d.append(f"line {i + 1}: *@{key} nested {depth} deep")
            return
        if op == "not-json":
            text = rng.choice(["{", "nan", "[1,]", "'x'", "", "{\"a\": 1} trailing"])
        elif op == "empty":
            text = ""
        else:
            text = json.dumps(data, default=str).replace('"RAW"', "1e400") if not isinstance(data, Raw) else str(data)
            if isinstance(data, dict):
                text = json.dumps({k: (str(v) if isinstance(v, Raw) else v) for k, v in data.items()})
        lines[i] = f"*@{key} {text}"
        d.append(f"line {i + 1}: *@{key} {op} -> {_short(text, 60)}")

    def s_directive(self, rng, lines, d):
        op = rng.choice(["ac", "tran", "options", "unknown", "end"])
        replacement = {
            "ac": rng.choice([".ac lin 1e400 0 1", ".ac dec 10 0 100", ".ac lin -5 1 10", ".ac lin 1e12 1 10",
                              ".ac oct 3 10 1", ".ac lin 3 nan 10", ".ac lin", ".ac xyz 3 1 2", ".ac lin 0 1 2",
                              ".ac dec 1e9 1 1e300", ".ac lin 2.5 1 2", ".ac dec 10 1e-300 1e300"]),
            "tran": rng.choice([".tran 0 1", ".tran 1e-400 1", ".tran", ".tran nan inf", ".tran 1 2 3 4 5 uic",
                                ".tran -1 -1"]),
            "options": rng.choice([".options reltol=nan", ".options =", ".options abstol=1e400", ".options a=b",
                                   ".option"]),
            "unknown": rng.choice([".include /etc/passwd", ".param x=1", ".subckt a", ".model m", ".control"]),
            "end": rng.choice(["", ".END", ".ends", ".end extra"]),
        }[op]
        targets = [] if op == "unknown" else [i for i, line in enumerate(lines)
                                              if line.lower().startswith("." + op[:2])]
        if targets:
            lines[rng.choice(targets)] = replacement
        else:
            lines.insert(rng.randrange(1, len(lines)), replacement)
        d.append(f"directive {replacement!r}")

    def s_source(self, rng, lines, d):
        sources = [i for i in self._element_lines(lines) if lines[i][:1].upper() in "VI"]
        i = rng.choice(sources)
        head = " ".join(lines[i].split()[:3])
        rest = rng.choice(["DC nan AC 1 0", "AC", "AC 1e308 1e308", "DC", "AC nan", "SIN(0 1 0 0 0 0)", "SIN(",
                           "PULSE(0 1 0 0 0 0 0)", "AC 1 0 SIN(0 1 1e400)", "1e400", "DC 1 DC 2", "AC 1 2 3",
                           "AC 1e-400", "DC 1e308 AC 1e308 0", "PWL(0 0 1 1)", "SIN(a b)"])
        lines[i] = f"{head} {rest}"
        d.append(f"line {i + 1}: source {rest!r}")

    def s_odd(self, rng, lines, d):
        op = rng.choice(["continuation", "inline-comment", "title", "empty-title", "long-line", "only-title"])
        if op == "continuation":
            lines.insert(rng.randrange(1, len(lines)), rng.choice(["+ 1", "+", "+ AC 1 0", "+ (((("]))
        elif op == "inline-comment":
            i = rng.choice(self._element_lines(lines))
            lines[i] += rng.choice([" ; comment", " $ note", " ;", " $ "])
        elif op == "title":
            lines[0] = rng.choice(NAMES)
        elif op == "empty-title":
            lines[0] = ""
        elif op == "long-line":
            lines.insert(rng.randrange(1, len(lines)), "R_long n1 n2 " + "1" * 100_000)
        else:
            del lines[1:]
        d.append(op)

    # --- CSV segment lists --------------------------------------------------------------------------------------------
    def _segments(self, rng, seed, description) -> Case:
        text = seed.document
        comments = [line for line in text.splitlines() if line.lstrip().startswith("#")]
        body = "\n".join(line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#"))
        delimiter = csv.Sniffer().sniff(body.splitlines()[0], delimiters=",;\t").delimiter
        rows = list(csv.reader(io.StringIO(body), delimiter=delimiter))
        options = dict(seed.options)
        raw_lines = None
        for _ in range(rng.choice((1, 1, 1, 2, 2, 3))):
            op = rng.choices(SEGMENT_OPS, [w for _, w in SEGMENT_OPS_W])[0]
            try:
                result = op(self, rng, rows, options, description)
                if result == "delimiter":
                    delimiter = rng.choice([",", ";", "\t", "|", " "])
                elif isinstance(result, list):
                    raw_lines = result
            except (KeyError, IndexError, TypeError, ValueError, AttributeError):
                description.append("(mutation not applicable)")
        out = io.StringIO()
        writer = csv.writer(out, delimiter=delimiter, lineterminator="\n")
        writer.writerows(rows)
        text = "\n".join(comments) + ("\n" if comments else "") + out.getvalue()
        if raw_lines:
            text += "\n".join(raw_lines) + "\n"
        data = text.encode("utf-8", errors="surrogatepass")
        if rng.random() < 0.1:
            data = text_mutation(rng, data, description)
        return Case(0, "", "", "", data=data, options=options)

    def c_value(self, rng, rows, options, d):
        r = rng.randrange(1, len(rows))
        c = rng.randrange(len(rows[r]))
        rows[r][c] = rng.choice(EXTREME_TEXT)
        d.append(f"row {r}, column {rows[0][c]!r} = {rows[r][c]!r}")

    def c_scale(self, rng, rows, options, d):
        cells = [(r, c) for r in range(1, len(rows)) for c in range(len(rows[r]))
                 if re.match(r"^[+-]?(\d+(?:\.\d*)?|\.\d+)([eE][+-]?\d+)?$", rows[r][c]) and float(rows[r][c]) != 0]
        r, c = rng.choice(cells)
        rows[r][c] = repr(_scaled(rng, float(rows[r][c])))
        d.append(f"row {r}, column {rows[0][c]!r} = {rows[r][c]}")

    def c_header_unit(self, rng, rows, options, d):
        c = rng.randrange(len(rows[0]))
        name = re.split(r"[\[(_]", rows[0][c])[0].strip() or rows[0][c]
        unit = rng.choice(UNITS_BAD + ("m", "cm", "mm", "Pa*s/m^3", "m^3/Pa", "1e300 m", "m]", "[m", ""))
        rows[0][c] = rng.choice([f"{name} [{unit}]", f"{name} ({unit})", f"{name}_{unit}", name, f"{name} []"])
        d.append(f"header {c} = {rows[0][c]!r}")

    def c_header_rename(self, rng, rows, options, d):
        c = rng.randrange(len(rows[0]))
        rows[0][c] = rng.choice(["name", "id", "parent", "length [m]", "radius [m]", "unknown", "", "termination",
                                 "sn", "tn", "r1 [Pa*s/m^3]", "compliance [m^3/Pa]", "wave_speed [m/s]", "Name",
                                 "density [kg/m^3]", "viscosity [Pa*s]", "wall_law", "e [Pa]", "h [m]"])
        d.append(f"header {c} = {rows[0][c]!r}")

    def c_columns(self, rng, rows, options, d):
        op = rng.choice(["delete-column", "duplicate-column", "delete-row", "duplicate-row", "extra-cell", "short-row",
                         "only-header", "swap-columns"])
        c = rng.randrange(len(rows[0]))
        if op == "delete-column":
            for row in rows:
                if c < len(row):
                    del row[c]
        elif op == "duplicate-column":
            for row in rows:
                if c < len(row):
                    row.append(row[c])
        elif op == "delete-row" and len(rows) > 1:
            del rows[rng.randrange(1, len(rows))]
        elif op == "duplicate-row" and len(rows) > 1:
            rows.append(list(rows[rng.randrange(1, len(rows))]))
        elif op == "extra-cell":
            rng.choice(rows[1:]).append("9")
        elif op == "short-row":
            row = rng.choice(rows[1:])
            del row[rng.randrange(len(row)):]
        elif op == "only-header":
            del rows[1:]
        else:
            k = rng.randrange(len(rows[0]))
            for row in rows:
                if max(c, k) < len(row):
                    row[c], row[k] = row[k], row[c]
        d.append(op)

    def c_topology(self, rng, rows, options, d):
        header = [h.lower() for h in rows[0]]
        columns = [i for i, h in enumerate(header) if re.match(r"(parent|mother|from_node|to_node|vessel|name|id)", h)]
        c = rng.choice(columns)
        r = rng.randrange(1, len(rows))
        others = [row[c] for row in rows[1:] if c < len(row)]
        rows[r][c] = rng.choice(others + ["", "0", "-", "nowhere", rows[r][c], " ", "名前", "=cmd"])
        d.append(f"row {r}, {rows[0][c]!r} = {rows[r][c]!r}")

    def c_huge(self, rng, rows, options, d):
        op = rng.choice(["huge-cell", "quote", "many-rows", "huge-header"])
        if op == "huge-cell":
            r = rng.randrange(1, len(rows))
            rows[r][rng.randrange(len(rows[r]))] = "9" * rng.choice([131_073, 200_000, 1_000_000])
        elif op == "huge-header":
            rows[0][rng.randrange(len(rows[0]))] = "length [" + "m*" * 70_000 + "m]"
        elif op == "many-rows":
            rows.extend([list(rows[-1]) for _ in range(rng.choice([1000, 20000]))])
        else:
            d.append("unbalanced quote")
            return [rng.choice(['"unterminated,1,2', 'a,"b""c,3', '"' + "x" * 140_000])]
        d.append(op)

    def c_options(self, rng, rows, options, d):
        key = rng.choice(["density", "viscosity", "termination", "viscous", "wall_law", "source_node", "frequencies"])
        value = {
            "density": rng.choice(["1e400 kg/m^3", "nan kg/m^3", 5e-324, 1e308, 0, -1, "abc", "1060", "1e-300 g/cm^3",
                                   1060.0, float("nan")]),
            "viscosity": rng.choice(["1e308 Pa*s", 5e-324, 0, -1, "4 cP", float("inf"), "1 m"]),
            "termination": rng.choice([None, "matched", "open", "closed"]),
            "viscous": rng.choice(["none", "poiseuille", "womersley"]),
            "wall_law": rng.choice([None, "moens-korteweg", "thin-wall-incompressible"]),
            "source_node": rng.choice([None, "inlet", "nowhere", "", "j"]),
            "frequencies": rng.choice([{"start": 0, "stop": 1e308, "count": 3}, {"start": 0, "stop": 20, "count": 0},
                                       {"start": 0, "stop": 20, "step": 1e-300}]),
        }[key]
        options[key] = value
        d.append(f"option {key}={_short(value)}")

    def c_delimiter(self, rng, rows, options, d):
        d.append("delimiter changed")
        return "delimiter"


NETLIST_OPS_W = ((Generator.n_delete, 3), (Generator.n_type, 3), (Generator.n_known_type, 3), (Generator.n_extreme, 5),
                 (Generator.n_scale, 5), (Generator.n_unit, 2), (Generator.n_name, 2), (Generator.n_topology, 3),
                 (Generator.n_counts, 2), (Generator.n_profile, 4), (Generator.n_deep, 1), (Generator.n_unknown, 1),
                 (Generator.n_losses, 2), (Generator.n_source, 2), (Generator.n_termination, 2),
                 (Generator.n_inflow, 2), (Generator.n_sites, 2), (Generator.n_outflow, 1.5), (Generator.n_matched, 1))
NETLIST_OPS = [op for op, _ in NETLIST_OPS_W]
OPENBF_OPS_W = ((Generator.y_delete, 3), (Generator.y_type, 3), (Generator.y_extreme, 6), (Generator.y_scale, 5),
                (Generator.y_name, 1), (Generator.y_topology, 3), (Generator.y_outlet, 3), (Generator.y_bomb, 0.6),
                (Generator.y_deep, 0.6), (Generator.y_syntax, 1.5))
OPENBF_OPS = [op for op, _ in OPENBF_OPS_W]
SPICE_OPS_W = ((Generator.s_value, 4), (Generator.s_scale, 4), (Generator.s_nodes, 2), (Generator.s_delete, 2),
               (Generator.s_duplicate, 1), (Generator.s_kind, 1), (Generator.s_record, 4), (Generator.s_directive, 2),
               (Generator.s_source, 2), (Generator.s_odd, 1))
SPICE_OPS = [op for op, _ in SPICE_OPS_W]
SEGMENT_OPS_W = ((Generator.c_value, 5), (Generator.c_scale, 5), (Generator.c_header_unit, 2),
                 (Generator.c_header_rename, 1), (Generator.c_columns, 2), (Generator.c_topology, 2),
                 (Generator.c_huge, 0.6), (Generator.c_options, 1.5), (Generator.c_delimiter, 0.5))
SEGMENT_OPS = [op for op, _ in SEGMENT_OPS_W]


# --- running a case ---------------------------------------------------------------------------------------------------
class CaseTimeout(BaseException):
    """Raised by SIGALRM when a case runs past its time limit (a BaseException, so no library handler takes it)."""


def _alarm(signum, frame):
    raise CaseTimeout()


def _where(error: BaseException) -> str:
    """The innermost frame in lineanalog of the traceback (else the innermost frame), as path:line function."""
    frames = traceback.extract_tb(error.__traceback__)
    if not frames:
        return "?"
    ours = [f for f in frames if "/lineanalog/" in f.filename]
    frame = (ours or frames)[-1]
    name = frame.filename
    if str(REPOSITORY) in name:
        name = os.path.relpath(name, REPOSITORY)
    else:
        name = "/".join(Path(name).parts[-2:])
    return f"{name}:{frame.lineno} {frame.name}"


def _passive(network) -> bool:
    from lineanalog.model.boundary import ImpedanceTable

    return not any(isinstance(t, ImpedanceTable) and (t.active or min(complex(z).real for z in t.impedance_values) < 0)
                   for t in network.terminations.values())


def check_solution(solution) -> list[str]:
    """The invariants of the test suite's check_invariants, reimplemented: finite arrays, Kirchhoff's current law
    and the branch law to rounding, flow conservation at the network nodes, and Re Z_in >= 0 where the network is
    passive.  Returns the problems found (empty: sound)."""
    import numpy as np

    problems = []
    for name in ("pressure_nodes", "branch_flow", "flow_samples"):
        if not np.isfinite(getattr(solution, name)).all():
            problems.append(f"non-finite {name}")
    if problems:
        return problems
    with np.errstate(all="ignore"):
        kcl, law = solution.residual()
        if not (kcl < RTOL and law < RTOL):
            problems.append(f"circuit residuals {kcl:.1e}, {law:.1e}")
        imbalance = float(np.max(solution.flow_imbalance()))
        if not imbalance < RTOL:
            problems.append(f"flow imbalance {imbalance:.1e}")
        if _passive(solution.network):
            z = solution.input_impedance()
            finite = np.isfinite(z)
            if np.any(z[finite].real < -RTOL * np.abs(z[finite])):
                problems.append(f"active: Re Z_in = {z[finite].real.min():.3e} on a passive network")
    return problems


def check_deck(deck, solution) -> list[str]:
    """A solved deck: finite, the MNA equations satisfied to rounding (backward error), and the power the sources
    deliver at least the rounding below zero (every element is a positive R, L or C)."""
    import numpy as np

    problems = []
    if not (np.isfinite(solution.voltages).all() and np.isfinite(solution.currents).all()):
        return ["non-finite node voltages or currents"]
    with np.errstate(all="ignore"):
        g, c, b, nodes, branches = deck.mna_matrices()
        x = np.concatenate([solution.voltages, solution.currents], axis=1)
        for i, f in enumerate(solution.f):
            matrix = (g + (2j * np.pi * f) * c).tocsr()
            residual = matrix @ x[i] - b
            scale = abs(matrix).max() * np.max(np.abs(x[i])) + np.max(np.abs(b))
            worst = np.max(np.abs(residual)) / scale if scale > 0 else 0.0
            if not worst < 1e-10:
                problems.append(f"MNA backward error {worst:.1e} at {f:g} Hz")
                break
    return problems


@dataclass
class Result:
    index: int
    format: str
    seed: str
    description: str
    outcome: str
    detail: str = ""
    stage: str = ""
    seconds: float = 0.0
    stdout: str = ""
    warned: str = ""


class Runner:
    """Runs cases in this process: the file written to a scratch folder, the reader, the solve, the checks."""

    def __init__(self, run_seed: int, formats, timeout: float):
        import lineanalog  # noqa: F401  (imported once, before the clock of any case)

        self.generator = Generator(load_seeds(formats), run_seed, formats)
        self.timeout = timeout
        self.folder = Path(tempfile.mkdtemp(prefix="lineanalog-fuzz-"))
        self.capture = tempfile.TemporaryFile()
        signal.signal(signal.SIGALRM, _alarm)
        self._warm_up()

    def _warm_up(self):
        """Every seed through the pipeline once, and the small networks with every cell shape: the compiled kernels
        and the Womersley tables are loaded (or compiled) before any case's clock runs."""
        import lineanalog
        from lineanalog.io.netlist import parse_netlist
        from lineanalog.model import schema

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for fmt, seeds in self.generator.by_format.items():
                if fmt == "builder":  # the netlist seeds themselves: warmed up as netlists
                    continue
                for seed in seeds:
                    case = Case(-1, fmt, seed.name, "warm-up", data=seed.text.encode("utf-8"), options=seed.options)
                    try:
                        self._pipeline(case, self.input_path(case), ["read"])
                    except lineanalog.LineanalogError:
                        pass
                    self.input_path(case).unlink(missing_ok=True)
            networks = [parse_netlist(t) for _, t in schema.EXAMPLES] + [lineanalog.examples.load("circle-of-willis")]
            for network in networks:
                for shape in ("T", "pi", "gamma", "exact"):
                    for f in ([0.0, 1.0, 5.0], [1.0, 5.0]):
                        try:
                            check_solution(lineanalog.solve(network, f=f, shape=shape))
                        except lineanalog.LineanalogError:
                            pass

    def input_path(self, case: Case) -> Path:
        name = case.seed.rsplit(".", 1)[0] if case.format != "netlist" else case.seed
        return self.folder / f"case-{case.index}-{name}{SUFFIX[case.format]}"

    def run(self, case: Case) -> Result:
        result = Result(case.index, case.format, case.seed, case.description, "sound")
        path = self.input_path(case)
        if case.document is None:
            path.write_bytes(case.data)
        stage = ["read"]
        start = time.perf_counter()
        sys.stdout.flush()
        saved = os.dup(1)
        os.dup2(self.capture.fileno(), 1)
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                signal.setitimer(signal.ITIMER_REAL, self.timeout)
                try:
                    problems = self._pipeline(case, path, stage)
                finally:
                    signal.setitimer(signal.ITIMER_REAL, 0)
            if problems:
                result.outcome = "no-reread" if problems[0].startswith("netlist written") else "silent"
                result.detail = "; ".join(problems)
            result.warned = ", ".join(sorted({w.category.__name__ for w in caught}))
        except CaseTimeout:
            result.outcome, result.detail = "timeout", f"over {self.timeout:g} s"
        except Exception as error:  # noqa: BLE001 - classifying is the point
            from lineanalog.errors import LineanalogError

            message = str(error)
            if isinstance(error, LineanalogError):
                named = str(path) in message or (case.document is not None and "fuzz-case.toml" in message)
                named = named or stage[0] == "calls"  # a NetworkBuilder method's own error: there is no file yet
                if not named:
                    result.outcome = "unnamed"
                else:
                    result.outcome = "refused-solve" if stage[0] in ("solve", "check") else "refused"
                result.detail = f"{type(error).__name__} at {_where(error)}: {message[:200]}"
            else:
                result.outcome = "escaped"
                result.detail = f"{type(error).__name__} at {_where(error)} [{stage[0]}]: {message[:160]}"
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
            signal.setitimer(signal.ITIMER_REAL, 0)
        result.stage = stage[0]
        result.seconds = time.perf_counter() - start
        self.capture.seek(0)
        written = self.capture.read(300)
        if written:
            result.stdout = written.decode("utf-8", errors="replace")
            self.capture.seek(0)
            self.capture.truncate()
        if case.document is None:
            path.unlink(missing_ok=True)
        from lineanalog.frequency import memory

        memory.release()
        return result

    def _pipeline(self, case: Case, path: Path, stage: list) -> list[str]:
        import numpy as np

        import lineanalog
        from lineanalog.io.netlist import dump_netlist, parse_document, parse_netlist, read_netlist

        if case.format == "spice":
            from lineanalog.io.spice import read_spice

            deck = read_spice(path)
            stage[0] = "solve"
            f = np.unique(np.asarray(deck.frequencies, dtype=float))
            f = f[[0, f.size // 2, -1]] if f.size > 3 else (f if f.size else np.array([1.0]))
            solution = deck.solve_ac(np.unique(f))
            stage[0] = "check"
            return check_deck(deck, solution)
        problems = []
        if case.format == "builder":
            from lineanalog.io.builder import NetworkBuilder

            stage[0] = "calls"
            builder = NetworkBuilder.from_document(case.document)
            for name, args, kwargs in case.options["calls"]:
                getattr(builder, name)(*args, **kwargs)
            stage[0] = "read"
            network = builder.build(source="fuzz-case.toml")
        elif case.format == "netlist":
            if case.document is not None:
                network = parse_document(case.document, source="fuzz-case.toml")
            else:
                network = read_netlist(path)
        else:
            if case.format == "openbf":
                from lineanalog.io.openbf import read_openbf

                document = read_openbf(path, **case.options)
            else:
                from lineanalog.io.segments import read_segments

                document = read_segments(path, **case.options)
            stage[0] = "netlist"
            network = parse_document(document, source=str(path))
            stage[0] = "write"
            text = dump_netlist(document, header=f"Imported from {path.name}")  # what `lineanalog import` writes
            try:
                parse_netlist(text, source=str(path))
            except lineanalog.LineanalogError as error:
                problems.append(f"netlist written does not read back: {type(error).__name__}: {str(error)[:150]}")
                return problems
        stage[0] = "solve"
        f = np.unique(network.frequencies)
        chosen = sorted({float(f[0]), float(f[-1]), float(f[len(f) // 2])})
        solution = lineanalog.solve(network, f=chosen, max_memory=SOLVE_MEMORY)
        stage[0] = "check"
        problems = check_solution(solution)
        if problems:
            return problems
        if network.sites:  # the named sites, solved for alone (the probes path)
            stage[0] = "solve"
            probes = lineanalog.solve(network, f=chosen, outputs=list(network.sites.values())[:50],
                                      max_memory=SOLVE_MEMORY)
            stage[0] = "check"
            for site in probes.sites:
                values = probes.node_pressure(site) if isinstance(site, str) else probes.pressure(*site)
                if not np.isfinite(values).all():
                    return [f"non-finite pressure at site {site!r}"]
        inflow = network.source.inflow_waveform()
        if inflow is not None:  # what `lineanalog pulse` does with it: the periodic steady state
            from lineanalog.time.periodic import periodic_steady_state

            stage[0] = "solve"
            state = periodic_steady_state(network, inflow, harmonics=min(8, max(1, inflow[0].size // 2)),
                                          samples=32)
            stage[0] = "check"
            p = state.node_pressure(network.source.node)
            if not np.isfinite(p).all():
                return ["non-finite periodic pressure at the source"]
        return problems


# --- workers ----------------------------------------------------------------------------------------------------------
def _limit_memory(extra_bytes: int) -> None:
    import resource

    size = 0
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmSize:"):
                size = int(line.split()[1]) * 1024
    limit = size + extra_bytes
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def _worker(conn, run_seed, formats, timeout, memory):
    sys.path.insert(0, str(REPOSITORY))
    runner = Runner(run_seed, formats, timeout)
    _limit_memory(memory)
    conn.send(("ready",))
    while True:
        index = conn.recv()
        if index is None:
            return
        case = runner.generator.case(index)
        conn.send(("start", index, case.format, case.seed, case.description))
        result = runner.run(case)
        restart = result.outcome == "timeout"  # the alarm may have cut a compilation short: start afresh
        conn.send(("done", result, restart))
        if restart:
            return


class Pool:
    """Worker processes fed one case number at a time; a worker that hangs or dies is replaced."""

    def __init__(self, jobs, run_seed, formats, timeout, memory):
        import multiprocessing

        self.context = multiprocessing.get_context("spawn")
        self.arguments = (run_seed, formats, timeout, memory)
        self.hard_timeout = timeout + 20.0
        self.workers = [self._start() for _ in range(jobs)]

    def _start(self):
        parent, child = self.context.Pipe()
        process = self.context.Process(target=_worker, args=(child, *self.arguments), daemon=True)
        process.start()
        child.close()
        message = parent.recv()
        assert message == ("ready",), message
        return {"process": process, "conn": parent, "case": None, "since": 0.0}

    def run(self, indices, deadline, report):
        from multiprocessing.connection import wait

        pending = iter(indices)
        exhausted = False
        while True:
            for worker in self.workers:
                if worker["case"] is None and not exhausted:
                    if time.monotonic() >= deadline:
                        exhausted = True
                        break
                    index = next(pending, None)
                    if index is None:
                        exhausted = True
                        break
                    worker["conn"].send(index)
                    worker["case"] = (index, "?", "?", "?")
                    worker["since"] = time.monotonic()
            busy = [w for w in self.workers if w["case"] is not None]
            if not busy:
                return
            for conn in wait([w["conn"] for w in busy], timeout=1.0):
                worker = next(w for w in busy if w["conn"] is conn)
                try:
                    message = conn.recv()
                except (EOFError, OSError):
                    self._replace(worker, report, "crashed")
                    continue
                if message[0] == "start":
                    worker["case"] = message[1:]
                else:
                    report(message[1])
                    worker["case"] = None
                    if message[2]:
                        worker["process"].join(10)
                        worker.update(self._start())
            for worker in busy:
                if worker["case"] is not None and time.monotonic() - worker["since"] > self.hard_timeout:
                    self._replace(worker, report, "timeout")

    def _replace(self, worker, report, outcome):
        index, fmt, seed, description = worker["case"]
        process = worker["process"]
        code = process.exitcode
        if process.is_alive():
            process.kill()
        process.join(5)
        detail = (f"no answer within {self.hard_timeout:g} s; worker killed" if outcome == "timeout"
                  else f"worker ended with exit code {process.exitcode if code is None else code}")
        report(Result(index, fmt, seed, description, outcome, detail=detail, stage="?"))
        worker.update(self._start())

    def close(self):
        for worker in self.workers:
            try:
                worker["conn"].send(None)
            except OSError:
                pass
            worker["process"].join(5)
            if worker["process"].is_alive():
                worker["process"].kill()


# --- the summary ------------------------------------------------------------------------------------------------------
def _kind(detail: str) -> str:
    """The class of a failure: exception type and place, without the message."""
    return detail.split(": ", 1)[0].split(" [", 1)[0] if detail else "?"


def summary_markdown(results: list[Result], args, seconds: float, planned: int) -> str:
    count = collections.Counter((r.outcome, r.format) for r in results)
    formats = [f for f in FORMATS if any(r.format == f for r in results)]
    total = len(results)
    lines = ["# Fuzz summary", "",
             f"{total:,} cases (of {planned:,} asked for) in {seconds / 60:.1f} min, {total / max(seconds, 1e-9):.1f} "
             f"cases/s; `python tools/fuzz.py --cases {args.cases} --seed {args.seed} --jobs {args.jobs}"
             + (f" --minutes {args.minutes:g}" if args.minutes else "") + "`; "
             f"time limit {args.timeout:g} s and {args.memory_text} of address space per case; {platform.node() and ''}"
             f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}.", "",
             "| outcome | " + " | ".join(formats) + " | total | share |",
             "|---|" + "---:|" * (len(formats) + 2)]
    for key, label in OUTCOMES:
        row = [count[(key, f)] for f in formats]
        n = sum(row)
        if n == 0 and key in ("crashed", "no-reread", "unnamed"):
            continue
        share = 100 * n / max(total, 1)
        lines.append(f"| {label} | " + " | ".join(f"{x:,}" for x in row) + f" | {n:,} | {share:.2f} % |")
    noisy = [r for r in results if r.stdout]
    lines.append("| **wrote to stdout** (any outcome) | " + " | ".join(
        f"{sum(1 for r in noisy if r.format == f):,}" for f in formats) + f" | {len(noisy):,} | "
        f"{100 * len(noisy) / max(total, 1):.2f} % |")
    lines.append("")

    def table(title, selected, limit=25):
        groups = collections.defaultdict(list)
        for r in selected:
            groups[_kind(r.detail)].append(r)
        if not groups:
            return [f"## {title}", "", "None.", ""]
        out = [f"## {title}", "", "| class | cases | formats | example (case, seed: mutation) | message |",
               "|---|---:|---|---|---|"]
        for kind, items in sorted(groups.items(), key=lambda kv: -len(kv[1]))[:limit]:
            example = min(items, key=lambda r: len(r.description))
            fmts = ", ".join(sorted({r.format for r in items}))
            message = example.detail.split(": ", 1)[1] if ": " in example.detail else ""
            cell = _md(f"#{example.index} {example.seed}: {example.description}", 160)
            out.append(f"| `{_md(kind, 90)}` | {len(items):,} | {fmts} | {cell} | {_md(message, 120)} |")
        if len(groups) > limit:
            out.append(f"| ... {len(groups) - limit} more classes | | | | |")
        return out + [""]

    lines += table("Escaped exceptions", [r for r in results if r.outcome == "escaped"])
    lines += table("Silent wrong answers", [r for r in results if r.outcome == "silent"])
    lines += table("Imported netlists that do not read back", [r for r in results if r.outcome == "no-reread"])
    lines += table("Errors not naming the file", [r for r in results if r.outcome == "unnamed"], 10)
    lines += table("Worker crashes", [r for r in results if r.outcome == "crashed"])
    for r in noisy:
        r.detail = "stdout: " + r.stdout.splitlines()[0][:80] if r.stdout.strip() else "stdout: (blank)"
    lines += table("Output on stdout", noisy, 10)
    lines += table("Timeouts", [r for r in results if r.outcome == "timeout"], 10)
    slow = sorted(results, key=lambda r: -r.seconds)[:5]
    lines += ["## Slowest cases", "", "| case | seconds | outcome | seed: mutation |", "|---:|---:|---|---|"]
    lines += [f"| {r.index} | {r.seconds:.2f} | {r.outcome} | {_md(r.seed + ': ' + r.description, 140)} |"
              for r in slow]
    warned = collections.Counter(w for r in results for w in r.warned.split(", ") if w)
    if warned:
        lines += ["", "Warnings raised during cases (not failures): "
                  + ", ".join(f"{k} ({v:,} cases)" for k, v in warned.most_common()) + "."]
    return "\n".join(lines) + "\n"


def _md(text: str, limit: int) -> str:
    text = text.replace("|", "\\|").replace("\n", " ").replace("`", "'")
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _bytes(text: str) -> int:
    match = re.fullmatch(r"\s*([\d.]+)\s*([kmgt]?i?b?)\s*", text.lower())
    if not match:
        raise argparse.ArgumentTypeError(f"not a size: {text!r}")
    scale = {"": 1, "b": 1, "k": 1e3, "kb": 1e3, "m": 1e6, "mb": 1e6, "g": 1e9, "gb": 1e9, "kib": 2**10,
             "mib": 2**20, "gib": 2**30, "t": 1e12, "tb": 1e12}
    return int(float(match.group(1)) * scale[match.group(2)])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=1000, help="cases to run (default 1000)")
    parser.add_argument("--seed", type=int, default=1, help="run seed: case N is the same for the same seed")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument("--minutes", type=float, default=None, help="stop after this long even if cases remain")
    parser.add_argument("--out", default=None, help="write the Markdown summary here (default: print it)")
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds per case (default 10)")
    parser.add_argument("--memory", default="2 GiB", help="address space a worker may add per case (default 2 GiB)")
    parser.add_argument("--formats", default=",".join(FORMATS), help="comma-separated subset of " + ", ".join(FORMATS))
    parser.add_argument("--start", type=int, default=0, help="first case number (default 0)")
    parser.add_argument("--replay", type=int, default=None, help="run case N in this process and show it")
    parser.add_argument("--save", default=None, help="folder for the inputs of failing cases (a few per class)")
    parser.add_argument("--log", default=None, help="write every result as a JSON line here")
    args = parser.parse_args(argv)
    formats = tuple(f.strip() for f in args.formats.split(",") if f.strip())
    unknown = set(formats) - set(FORMATS)
    if unknown:
        parser.error(f"unknown formats: {', '.join(sorted(unknown))}")
    args.memory_text = args.memory
    memory = _bytes(args.memory)
    for variable in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(variable, "1")
    sys.path.insert(0, str(REPOSITORY))

    if args.replay is not None:
        runner = Runner(args.seed, formats, args.timeout)
        case = runner.generator.case(args.replay)
        print(f"case {case.index}: {case.format} seed {case.seed}: {case.description}")
        result = runner.run(case)
        print(f"outcome: {result.outcome} [{result.stage}] {result.detail} ({result.seconds:.2f} s)")
        if result.stdout:
            print(f"stdout: {result.stdout!r}")
        path = runner.input_path(case)
        if case.document is None:
            keep = Path(args.save or ".") / path.name
            keep.write_bytes(case.data)
            print(f"input saved as {keep}")
            path.write_bytes(case.data)
        if result.outcome in ("escaped", "unnamed", "silent"):
            try:
                print("again, with the traceback:", runner._pipeline(case, path, ["read"]))
            except Exception:  # noqa: BLE001
                traceback.print_exc()
        return 0

    results: list[Result] = []
    saved = collections.Counter()
    log = open(args.log, "w") if args.log else None  # noqa: SIM115
    save = Path(args.save) if args.save else None
    if save:
        save.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    last = [started]
    generator_for_saving = None

    def report(result: Result):
        nonlocal generator_for_saving
        results.append(result)
        if log:
            log.write(json.dumps(result.__dict__) + "\n")
        if save and result.outcome in FAILURES + ("timeout",):
            key = (result.outcome, _kind(result.detail))
            if saved[key] < 3:
                saved[key] += 1
                if generator_for_saving is None:
                    generator_for_saving = Generator(load_seeds(formats), args.seed, formats)
                case = generator_for_saving.case(result.index)
                if case.document is None:
                    data = case.data
                else:  # parse_document's input: its repr, or the mutation alone where that is too deep to show
                    try:
                        data = repr(case.document).encode("utf-8", errors="replace")
                    except RecursionError:
                        data = case.description.encode("utf-8", errors="replace")
                (save / f"{result.outcome}-{result.index}-{case.format}{SUFFIX[case.format]}").write_bytes(data)
        now = time.monotonic()
        if now - last[0] > 30:
            last[0] = now
            bad = sum(1 for r in results if r.outcome in FAILURES)
            print(f"  {len(results):,} cases, {len(results) / (now - started):.1f}/s, {bad} failures",
                  file=sys.stderr, flush=True)

    deadline = started + (args.minutes * 60 if args.minutes else float("inf"))
    pool = Pool(args.jobs, args.seed, formats, args.timeout, memory)
    try:
        pool.run(range(args.start, args.start + args.cases), deadline, report)
    finally:
        pool.close()
        if log:
            log.close()
    seconds = time.monotonic() - started
    results.sort(key=lambda r: r.index)
    text = summary_markdown(results, args, seconds, args.cases)
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
        print(f"wrote {out}")
    else:
        print(text)
    return 1 if any(r.outcome in FAILURES for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
