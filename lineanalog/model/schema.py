"""The netlist schema, declared once as data.

Every table and key of a netlist is listed here with its dimension (which fixes the accepted units), default and
meaning.  The parser (:mod:`lineanalog.io.netlist`) validates against it, and the reference page ``docs/netlist.md``
is generated from it (``python -m lineanalog.model.schema > docs/netlist.md``; a test keeps the two in step).

A *quantity* is a bare number (in the unit system of ``[netlist] units``) or a string ``"<number> <unit>"``.
A *profile* is a quantity (constant along the vessel) or an inline table with a ``kind`` (see ``PROFILE_FIELDS``).
"""

from __future__ import annotations

from dataclasses import dataclass

from lineanalog.model.boundary import TERMINATION_KINDS
from lineanalog.model.elements import ELEMENT_KINDS
from lineanalog.model.network import CELL_SHAPES
from lineanalog.model.vessel import VISCOUS_MODELS, WALL_LAWS, WALL_MODELS

__all__ = ["Field", "SECTIONS", "PROFILE_FIELDS", "EXAMPLES", "TEMPLATE", "reference_markdown"]


@dataclass(frozen=True)
class Field:
    """One key of a netlist table.

    Attributes
    ----------
    name : str
    kind : str
        ``quantity`` (with ``dimension``), ``profile`` (with ``dimension``), ``string``, ``choice`` (one of
        ``choices``), ``integer``, ``number``, ``list``, ``table``, ``strings``.
    dimension : str
        A dimension of :mod:`lineanalog.model.units` for quantities and profiles.
    default : object
        ``None`` for no default; ``REQUIRED`` when the key must be present.
    description : str
    choices : tuple
    """

    name: str
    kind: str
    description: str
    dimension: str = ""
    default: object = None
    choices: tuple = ()

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


class _Required:
    def __repr__(self):
        return "required"


REQUIRED = _Required()

PROFILE_KINDS = ("constant", "linear", "exponential", "polynomial", "table")

_LOSS_FIELDS = (
    Field("viscous", "choice", "Series loss: none (inviscid), Poiseuille resistance 8 pi mu / A0^2, or Womersley's "
          "frequency-dependent impedance.", default="none", choices=VISCOUS_MODELS),
    Field("wall", "choice", "Wall model: elastic, Kelvin-Voigt E(1 + j omega tau), constant phase angle, a shunt "
          "leakage conductance G', or a standard linear solid.", default="elastic", choices=WALL_MODELS),
    Field("relaxation_time", "quantity", "tau of the Voigt wall (and of the standard linear solid).", "time"),
    Field("retardation_time", "quantity", "Second time constant of the standard linear solid.", "time"),
    Field("phase_angle", "quantity", "Phase of the complex modulus for the constant-phase wall.", "angle"),
    Field("conductance_per_length", "quantity", "G' of the leaky wall.", "conductance_per_length"),
)

SECTIONS: dict[str, tuple[Field, ...]] = {
    "netlist": (
        Field("title", "string", "One line naming the network.", default=""),
        Field("units", "choice", "Unit system of bare numbers.", default="SI", choices=("SI", "CGS")),
        Field("description", "string", "Free text.", default=""),
        Field("references", "strings", "Sources of the data (cite the paper and table).", default=()),
        Field("outflow_pressure", "quantity", "Outflow (venous) pressure that every resistance, Windkessel and "
              "impedance termination drains to unless it gives its own; it adds a steady state (the mean "
              "pressure), not the response to the source.", "pressure", default=0.0),
    ),
    "blood": (
        Field("density", "quantity", "Blood density rho.", "density", default=REQUIRED),
        Field("viscosity", "quantity", "Dynamic viscosity mu (needed by viscous losses).", "viscosity", default=0.0),
    ),
    "losses": _LOSS_FIELDS,
    "analysis": (
        Field("frequencies", "list", "Analysis frequencies: a list of quantities (bare numbers in "
              "frequency_unit).", "frequency"),
        Field("frequency_range", "table", "start, stop and count (linearly spaced, inclusive) or step.",
              "frequency"),
        Field("frequency_unit", "choice", "Unit of bare frequency numbers.", default="Hz", choices=("Hz", "rad/s")),
    ),
    "discretisation": (
        Field("shape", "choice", "Cell shape: T and pi (2nd order), gamma (1st order, the hardware analogues' L "
              "section), exact (uniform-line two-port per cell).", default="T", choices=CELL_SHAPES),
        Field("tolerance", "number", "The default rule: the relative error of each vessel's propagation against the "
              "continuous line at the highest analysis frequency, over its whole length; cells per vessel from the "
              "cell shape's error law (long vessels get more cells per wavelength).", default=1e-3),
        Field("cells_per_wavelength", "number", "Cells per shortest wavelength at the highest analysis frequency "
              "(replaces the tolerance rule)."),
        Field("cells", "integer", "A fixed number of cells per vessel (replaces the tolerance rule; never changed)."),
        Field("cell_length", "quantity", "A target cell length (replaces the tolerance rule).", "length"),
        Field("min_cells", "integer", "Fewest cells in any vessel.", default=1),
    ),
    "vessel": (
        Field("name", "string", "Unique vessel name.", default=REQUIRED),
        Field("proximal", "string", "Node at s = 0 (the source side).", default=REQUIRED),
        Field("distal", "string", "Node at s = length.", default=REQUIRED),
        Field("length", "quantity", "Vessel length l.", "length", default=REQUIRED),
        Field("area", "profile", "Rest lumen area A0(s); give area or radius.", "area"),
        Field("radius", "profile", "Lumen radius r(s); A0 = pi r^2.", "length"),
        Field("stiffness", "profile", "E(s) = dp/dA at A0 (paper eq. 11); give exactly one of stiffness, "
              "wave_speed, or young_modulus + thickness + wall_law.", "stiffness"),
        Field("wave_speed", "profile", "c(s); E = rho c^2 / A0.", "wave_speed"),
        Field("young_modulus", "profile", "Wall Young's modulus E_w(s).", "young_modulus"),
        Field("thickness", "profile", "Wall thickness h(s), less than the radius everywhere (the wall laws are "
              "thin-wall results).", "length"),
        Field("wall_law", "choice", "How E_w and h give c: Moens-Korteweg c^2 = E_w h / (2 rho r), or the thin-wall "
              "incompressible c^2 = 2 E_w h / (3 rho r).", choices=WALL_LAWS),
        Field("losses", "table", "Per-vessel override of [losses] (same keys)."),
        Field("discretisation", "table", "Per-vessel override: shape, cells, cell_length or "
              "cells_per_wavelength."),
        Field("description", "string", "Free text.", default=""),
    ),
    "termination": (
        Field("node", "string", "The end node terminated.", default=REQUIRED),
        Field("kind", "choice", "Termination type.", default=REQUIRED, choices=TERMINATION_KINDS),
        Field("resistance", "quantity", "R of kind = resistance.", "resistance"),
        Field("r1", "quantity", "Windkessel series resistance R1, or \"matched\": the characteristic impedance rho c "
              "/ A0 of the vessel ending at the node, at its end (lossless), so the Windkessel does not reflect at "
              "high frequency.", "resistance"),
        Field("r2", "quantity", "Windkessel peripheral resistance R2.", "resistance"),
        Field("compliance", "quantity", "Windkessel compliance C.", "compliance"),
        Field("table", "list", "kind = impedance: rows [f, Re Z, Im Z]; f in frequency_unit of [analysis] (or "
              "a string), Z as quantities of resistance dimension.", "resistance"),
        Field("outflow_pressure", "quantity", "kinds resistance, windkessel, impedance, structured-tree: the pressure "
              "the load drains to (default [netlist] outflow_pressure).", "pressure"),
        Field("active", "boolean", "kind = impedance: true allows Re Z < 0 (an active load, one that gives out "
              "power). Without it a table must be passive, Re Z >= 0 at every row (so everywhere between them, "
              "interpolated linearly), to within 16 eps abs(Z) for rounding; a row below is refused naming it.",
              default=False),
        Field("root_radius", "quantity", "kind = structured-tree: radius r_root of the tree's root vessel (default: "
              "the terminal vessel's radius at its end).", "length"),
        Field("alpha", "number", "kind = structured-tree (required): radius ratio alpha of the larger daughter, "
              "beta <= alpha < 1 (Olufsen's program: 0.9087, from exponent 2.7 and asymmetry ratio 0.4048)."),
        Field("beta", "number", "kind = structured-tree (required): radius ratio beta of the smaller daughter, "
              "0 < beta <= alpha (Olufsen's program: 0.5782)."),
        Field("length_ratio", "number", "kind = structured-tree: lambda = l/r of every vessel of the tree (Olufsen: "
              "50).", default=50.0),
        Field("min_radius", "quantity", "kind = structured-tree (required): r_min < r_root; a vessel of radius <= "
              "r_min is the last of its line (it ends in terminal_impedance), a wider one bifurcates.", "length"),
        Field("k1", "quantity", "kind = structured-tree: wall law Eh/r0 = k1 exp(k2 r0) + k3 of the tree's vessels "
              "(Olufsen et al. 2000: 2.00e7 g/(s^2 cm)).", "pressure", default="2e7 dyn/cm^2"),
        Field("k2", "quantity", "kind = structured-tree: k2 of the wall law (Olufsen et al. 2000: -22.53 1/cm).",
              "inverse_length", default="-22.53 1/cm"),
        Field("k3", "quantity", "kind = structured-tree: k3 of the wall law (Olufsen et al. 2000: 8.65e5 "
              "g/(s^2 cm)).", "pressure", default="8.65e5 dyn/cm^2"),
        Field("wall_law", "choice", "kind = structured-tree: compliance per length from Eh/r0: thin-wall-"
              "incompressible C' = 3 A0 r0 / (2 E h) (Olufsen's) or moens-korteweg C' = 2 A0 r0 / (E h).",
              default="thin-wall-incompressible", choices=WALL_LAWS),
        Field("viscous", "choice", "kind = structured-tree: the series impedance of the tree's vessels.",
              default="womersley", choices=("womersley", "poiseuille")),
        Field("terminal_impedance", "quantity", "kind = structured-tree: the resistance Z_T >= 0 that ends every "
              "terminal vessel (Olufsen: 0).", "resistance", default=0.0),
    ),
    "element": (
        Field("name", "string", "Unique among the elements (a label for messages, tables and the SPICE deck).",
              default=REQUIRED),
        Field("kind", "choice", "R, L (an inertance), C (a compliance), G (a leakage conductance), series-RL "
              "(R + j omega L) or parallel-RC (R / (1 + j omega R C)).", default=REQUIRED, choices=ELEMENT_KINDS),
        Field("nodes", "strings", "The two terminals [a, b]: any two nodes, vessels' or new ones (a node no vessel "
              "reaches must be joined by two elements, or carry the source or a termination), or a node and "
              "\"ground\" (the reference pressure). Terminations may sit at any node but the source's, so a load "
              "at a junction is a termination there or elements to ground.", default=REQUIRED),
        Field("resistance", "quantity", "R of kinds R, series-RL and parallel-RC (positive).", "resistance"),
        Field("inertance", "quantity", "L of kinds L and series-RL (positive).", "inertance"),
        Field("compliance", "quantity", "C of kinds C and parallel-RC (positive).", "compliance"),
        Field("conductance", "quantity", "G of kind G (positive).", "conductance"),
        Field("description", "string", "Free text.", default=""),
    ),
    "source": (
        Field("node", "string", "Where the source acts.", default=REQUIRED),
        Field("kind", "choice", "Inject a flow or impose a pressure.", default=REQUIRED,
              choices=("flow", "pressure")),
        Field("amplitude", "quantity", "Amplitude at every frequency (flow or pressure units by kind).",
              "flow|pressure", default=1.0),
        Field("phase", "quantity", "Phase of the amplitude.", "angle", default=0.0),
        Field("impedance", "quantity", "Source impedance behind a pressure source, or \"matched\" (the root "
              "vessel's characteristic impedance).", "resistance"),
        Field("table", "list", "Amplitude per frequency: rows [f, amplitude, phase].", "flow|pressure"),
        Field("inflow", "file or table", "kind = flow only: the volume flow over one heart beat that `lineanalog "
              "pulse` drives the network with (the frequency-domain solve uses amplitude).  A CSV file of t and Q "
              "(header `t [s],Q [ml/s]`, units in brackets; without a header SI; the rows span one period) named "
              "relative to the netlist's folder (for a netlist parsed from a string, to the current directory or the "
              "folder= given to parse_netlist), or "
              "an inline table `{ t = [...], flow = [...], units = [\"s\", \"ml/s\"] }` whose bare numbers are in "
              "the given units (without units, in the netlist's unit system; a string with its unit also works).",
              "time|flow"),
        Field("mean_flow", "quantity", "The steady flow Qm the equations are linearised about (docs/mean-flow.md): "
              "waves travel at c + U downstream and c - U upstream, U = Qm/A0.  Each vessel carries its share of "
              "the network's own 0 Hz flow split; junctions conserve flow and the total pressure P + rho U v.  "
              "Inviscid, elastic vessels with T cells only; refused where |U| >= c.", "flow", default=0.0),
    ),
    "sites": (
        Field("vessel", "string", "Named measurement sites: each key of [sites] is a label (carotid, femoral ...) "
              "whose value is an inline table { vessel, s }; this is the vessel the site lies on. The root (the "
              "source node) is implicit.", default=REQUIRED),
        Field("s", "quantity", "Where along the vessel, from its proximal end: a length (\"3 cm\"; a bare number "
              "is in the netlist's units), a fraction of its length (\"50%\"), or \"start\" / \"end\".", "length",
              default=REQUIRED),
    ),
}

PROFILE_FIELDS: dict[str, tuple[str, ...]] = {
    "constant": ("value",),
    "linear": ("proximal", "distal"),
    "exponential": ("proximal", "distal"),
    "polynomial": ("ref", "coefficients", "coordinate", "scale"),
    "table": ("positions", "values", "coordinate", "interpolation"),
}
"""Keys of each profile kind.  ``coordinate`` is ``"s"`` (distance from the proximal end, the default) or ``"x"``
(the paper's x = s − l, from −l to 0); a polynomial's ``scale`` (a length, default the vessel length) normalises it;
a table's ``interpolation`` is ``"linear"`` (default) or ``"pchip"``."""

TEMPLATE = '''\
# lineanalog netlist: every table, with the defaults written out.
[netlist]
title = "A template"
units = "CGS"                      # bare numbers are CGS: cm, cm^2, g/cm^3, dyn/cm^2, ml/s, dyn*s/cm^5, ...
description = "What this network is."
references = ["Author (year), Journal, Table N"]

[blood]
density = 1.05                     # g/cm^3
viscosity = "3.5 cP"               # any unit of the table may be spelled out

[losses]                           # defaults for every vessel
viscous = "none"                   # none | poiseuille | womersley
wall = "elastic"                   # elastic | voigt | constant-phase | conductance | standard-linear-solid

[analysis]
frequency_range = { start = 0, stop = 20, count = 41 }   # or: frequencies = [0, 1, 2.5, "10 rad/s"]
frequency_unit = "Hz"

[discretisation]
shape = "T"                        # T | pi | gamma | exact
tolerance = 1e-3                   # or: cells = 10, cell_length = "1 cm", cells_per_wavelength = 20
min_cells = 1

[[vessel]]
name = "aorta"
proximal = "root"
distal = "bifurcation"
length = "40 cm"
radius = { kind = "linear", proximal = "1.2 cm", distal = "0.8 cm" }
wave_speed = "5 m/s"

[[vessel]]
name = "left"
proximal = "bifurcation"
distal = "left-end"
length = 20
area = 0.5
young_modulus = "400 kPa"
thickness = "0.8 mm"
wall_law = "moens-korteweg"

[[vessel]]
name = "right"
proximal = "bifurcation"
distal = "right-end"
length = 20
area = 0.5
stiffness = "2e6 dyn/cm^4"
losses = { viscous = "poiseuille" }
discretisation = { cells = 8 }

[[termination]]
node = "left-end"
kind = "windkessel"
r1 = 2000                          # dyn*s/cm^5
r2 = 20000
compliance = 1e-5                  # cm^5/dyn

[[termination]]
node = "right-end"
kind = "matched"

[source]
node = "root"
kind = "flow"
amplitude = "1 ml/s"
phase = "0 deg"
'''

_HEAD = '''\
[netlist]
units = "CGS"
[blood]
density = 1.05
[analysis]
frequencies = [0, 5, 10]
'''

_TUBE = '''\
[[vessel]]
name = "tube"
proximal = "in"
distal = "out"
length = 20
area = 1
wave_speed = 500
'''

_SOURCE = '''\
[source]
node = "in"
kind = "flow"
'''

_MATCHED = '''\
[[termination]]
node = "out"
kind = "matched"
'''

_RESISTIVE = '''\
[[termination]]
node = "out"
kind = "resistance"
resistance = 2000
'''


def _example(body: str, *, tube: bool = True, termination: bool = True, source: bool = True,
             end: str = _MATCHED) -> str:
    return _HEAD + (_TUBE if tube else "") + body + (end if termination else "") + (_SOURCE if source else "")


EXAMPLES: tuple[tuple[str, str], ...] = (
    ("Units: bare numbers in the declared system, or strings with a unit", _example(
        '''[[vessel]]\nname = "second"\nproximal = "out"\ndistal = "far"\nlength = "12 mm"\n'''
        '''area = "0.8 cm^2"\nstiffness = "1.5e6 dyn/cm^4"\n''', termination=False)
     + '''[[termination]]\nnode = "far"\nkind = "resistance"\nresistance = "2e7 Pa*s/m^3"\n'''),
    ("Area as a radius profile, linear taper", _example(
        '''[[vessel]]\nname = "taper"\nproximal = "out"\ndistal = "end"\nlength = 10\n'''
        '''radius = { kind = "linear", proximal = 0.6, distal = 0.4 }\nwave_speed = 600\n''', termination=False)
     + '''[[termination]]\nnode = "end"\nkind = "open"\n'''),
    ("Exponential taper (Evans' tube)", _example(
        '''[[vessel]]\nname = "horn"\nproximal = "out"\ndistal = "end"\nlength = 10\n'''
        '''area = { kind = "exponential", proximal = 1.0, distal = 0.25 }\nwave_speed = 500\n''',
        termination=False) + '''[[termination]]\nnode = "end"\nkind = "matched"\n'''),
    ("Polynomial in the paper's x coordinate (the dog aorta of Fig. 6)", _HEAD + '''\
[[vessel]]
name = "aorta"
proximal = "heart"
distal = "iliac"
length = 36
area = { kind = "polynomial", ref = 1.0, coordinate = "x", scale = 36, coefficients = [1, -2.52, 0.648, -1.87] }
[vessel.stiffness]                 # a profile may also be written as a sub-table of the vessel
kind = "polynomial"
ref = 2.38e5
coordinate = "x"
scale = 36
coefficients = [1, 2.5356, 2.3063, 0.7347]
[[termination]]
node = "iliac"
kind = "matched"
[source]
node = "heart"
kind = "flow"
'''),
    ("Table profile with monotone cubic interpolation", _example(
        '''[[vessel]]\nname = "measured"\nproximal = "out"\ndistal = "end"\nlength = 10\n'''
        '''area = { kind = "table", positions = [0, 5, 10], values = [1.0, 0.8, 0.7], interpolation = "pchip" }\n'''
        '''wave_speed = 550\n''', termination=False) + '''[[termination]]\nnode = "end"\nkind = "matched"\n'''),
    ("Stiffness from wall properties", _example(
        '''[[vessel]]\nname = "walled"\nproximal = "out"\ndistal = "end"\nlength = 10\narea = 0.5\n'''
        '''young_modulus = "0.4 MPa"\nthickness = "1 mm"\nwall_law = "thin-wall-incompressible"\n''',
        termination=False) + '''[[termination]]\nnode = "end"\nkind = "matched"\n'''),
    ("A trifurcation (n-way junction) with resistance terminations", _HEAD + '''\
[[vessel]]
name = "parent"
proximal = "in"
distal = "j"
length = 10
area = 1
wave_speed = 500
''' + "".join(f'''[[vessel]]
name = "d{i}"
proximal = "j"
distal = "e{i}"
length = 8
area = 0.33
wave_speed = 500
[[termination]]
node = "e{i}"
kind = "resistance"
resistance = 1.5e4
''' for i in (1, 2, 3)) + _SOURCE),
    ("A loop (two parallel vessels) with Poiseuille losses, solved by the loop method", _HEAD.replace(
        "density = 1.05", "density = 1.05\nviscosity = 0.035") + '''\
[losses]
viscous = "poiseuille"
[[vessel]]
name = "a"
proximal = "in"
distal = "j"
length = 10
area = 1
wave_speed = 500
[[vessel]]
name = "b1"
proximal = "j"
distal = "k"
length = 10
area = 0.5
wave_speed = 500
[[vessel]]
name = "b2"
proximal = "j"
distal = "k"
length = 12
area = 0.5
wave_speed = 500
[[vessel]]
name = "c"
proximal = "k"
distal = "out"
length = 5
area = 1
wave_speed = 500
''' + _RESISTIVE + _SOURCE),
    ("Terminations: Windkessel and impedance table", _HEAD + _TUBE.replace('"out"', '"j"') + '''\
[[vessel]]
name = "left"
proximal = "j"
distal = "l"
length = 10
area = 0.5
wave_speed = 500
[[vessel]]
name = "right"
proximal = "j"
distal = "r"
length = 10
area = 0.5
wave_speed = 500
[[termination]]
node = "l"
kind = "windkessel"
r1 = 1000
r2 = 10000
compliance = 1e-4
[[termination]]
node = "r"
kind = "impedance"
table = [[0, 11000, 0], [10, 1100, -2000]]
''' + _SOURCE),
    ("Pressure source behind a matched source impedance", _example(
        "", source=False) + '''[source]\nnode = "in"\nkind = "pressure"\namplitude = "1 mmHg"\n'''
                            '''impedance = "matched"\n'''),
    ("A flow source naming its inflow over one beat (inline here; usually a CSV beside the netlist)", _example(
        "", source=False) + '''[source]\nnode = "in"\nkind = "flow"\namplitude = "1 ml/s"\n'''
                            '''inflow = { t = [0.0, 0.1, 0.3, 0.35, 0.8], flow = [0, 400, 50, 0, 0], '''
                            '''units = ["s", "ml/s"] }\n'''
                            '''# or a file beside the netlist: inflow = "tube-inflow.csv"\n'''),
    ("A steady mean flow through the network (waves at c + U downstream, c - U upstream; docs/mean-flow.md)",
     _example("", source=False) + '''[source]\nnode = "in"\nkind = "flow"\namplitude = "1 ml/s"\n'''
                                  '''mean_flow = "30 ml/s"             # U = 30 cm/s in the 1 cm^2 tube: M = 0.06\n'''),
    ("Source amplitude and phase per frequency", _example(
        "", source=False) + '''[source]\nnode = "in"\nkind = "flow"\n'''
                            '''table = [[0, "50 ml/s", "0 deg"], [10, "20 ml/s", "-90 deg"]]\n'''),
    ("Frequencies as a range in rad/s, and a fixed cell count", _example(
        "").replace("frequencies = [0, 5, 10]", "frequency_range = { start = 0, stop = 200, count = 11 }\n"
                                                "frequency_unit = \"rad/s\"")
     + '''[discretisation]\nshape = "pi"\ncells = 40\n'''),
    ("Viscous and viscoelastic losses", _example(
        "", end=_RESISTIVE).replace("[blood]\ndensity = 1.05", "[blood]\ndensity = 1.05\nviscosity = \"4 cP\"")
     + '''[losses]\nviscous = "womersley"\nwall = "voigt"\nrelaxation_time = "2 ms"\n'''),
    ("A Windkessel whose R1 is the terminal vessel's characteristic impedance", _example(
        "", end='''[[termination]]\nnode = "out"\nkind = "windkessel"\n'''
        '''r1 = "matched"                     # rho c / A0 of the tube at its end\nr2 = 20000\ncompliance = 1e-5\n''')),
    ("A three-element Windkessel drawn as lumped elements: R1 to a new node, then R2 parallel to C to ground",
     _example('''[[element]]\nname = "R1"\nkind = "R"\nnodes = ["out", "wk"]\nresistance = "1500 dyn*s/cm^5"\n\n'''
              '''[[element]]\nname = "R2C"\nkind = "parallel-RC"\nnodes = ["wk", "ground"]\n'''
              '''resistance = "2e4 dyn*s/cm^5"\ncompliance = "1e-4 cm^5/dyn"\n''', termination=False)),
    ("A lumped load where two vessels meet (a Westerhof-style segment), an inertance between nodes and a "
     "termination at an internal node", _HEAD + '''\
[[vessel]]
name = "upper"
proximal = "in"
distal = "mid"
length = 10
area = 1
wave_speed = 500

[[vessel]]
name = "lower"
proximal = "mid"
distal = "out"
length = 10
area = 1
wave_speed = 500

[[element]]
name = "leak"
kind = "G"
nodes = ["mid", "ground"]
conductance = "1e-4 cm^5/(dyn*s)"

[[element]]
name = "bypass"
kind = "series-RL"
nodes = ["in", "out"]
resistance = 5000                 # bare numbers are in the netlist's units (here CGS: dyn*s/cm^5)
inertance = "2 g/cm^4"

[[termination]]
node = "out"
kind = "resistance"
resistance = 2000

[[termination]]
node = "mid"                      # a termination at a node joined by two vessels
kind = "windkessel"
r1 = 1000
r2 = 20000
compliance = 1e-5
''' + _SOURCE),
    ("A structured tree (Olufsen 1999, 2000) below the terminal: the input impedance of a binary tree of Womersley "
     "vessels", _example("", end='''[[termination]]\nnode = "out"\nkind = "structured-tree"\n'''
        '''alpha = 0.9087                     # radius ratios of the daughters\nbeta = 0.5782\n'''
        '''min_radius = "0.1 mm"              # root_radius: the tube's radius at "out"\n'''
        '''length_ratio = 50\n''').replace("[blood]\ndensity = 1.05",
                                            "[blood]\ndensity = 1.05\nviscosity = \"4.9 cP\"")),
)
"""One small complete netlist per feature (titles and TOML text); every one parses in the tests."""


def reference_markdown() -> str:
    """The netlist reference page (``docs/netlist.md``), generated from :data:`SECTIONS`."""
    from lineanalog.model import units

    lines = ["# Netlist reference", "",
             "<!-- generated by `python -m lineanalog.model.schema > docs/netlist.md`; do not edit by hand -->", "",
             "A netlist is a TOML 1.0 file (read by `tomli`, a dependency, which also reads TOML 1.1's additions "
             "such as inline tables over several lines; Python's own `tomllib`, the reader where `tomli` is "
             "missing, refuses those).  Bare numbers are in the unit system that `[netlist] units` declares "
             "(`SI` or `CGS`); any quantity may instead be a string `\"<number> <unit>\"` such as `\"12 mm\"`, "
             "`\"100 mmHg\"` or `\"5 ml/s\"`.  Everything is converted to SI on reading; converted, a quantity "
             "must be 0 or of magnitude 1e-30 to 1e30, the range where the solve stays in floating point.  Arrays "
             "and inline tables may be nested at most 32 deep.", "",
             "Vessels are edges between named nodes, proximal → distal (s from 0 to the length), so any graph "
             "can be written: n-way junctions and loops.  Every end node except the source node needs a "
             "termination (or lumped [[element]]s to load it); terminations may also sit at junctions and other "
             "internal nodes.  Lumped elements join any two nodes or a node and `ground` (docs/lumped-elements.md). "
             " Node names may be any string without `@`, which the circuit reserves for its "
             "internal nodes (`vessel@s`, s in m).", ""]
    for section, fields in SECTIONS.items():
        array = section in ("vessel", "termination", "element")
        lines += [f"## `[{'[' if array else ''}{section}{']' if array else ''}]`", "",
                  "| key | kind | unit (SI / CGS) | default | meaning |", "|---|---|---|---|---|"]
        for f in fields:
            unit = ""
            if f.dimension and "|" not in f.dimension:
                unit = f"{units.unit_label(f.dimension, 'SI')} / {units.unit_label(f.dimension, 'CGS')}"
            elif f.dimension:
                unit = " or ".join(f"{units.unit_label(d, 'SI')} / {units.unit_label(d, 'CGS')}"
                                   for d in f.dimension.split("|"))
            kind = f.kind + (": " + ", ".join(f"`{c}`" for c in f.choices) if f.choices else "")
            default = "required" if f.required else ("" if f.default is None else f"`{f.default!r}`")
            lines.append(f"| `{f.name}` | {kind} | {unit} | {default} | {f.description} |")
        lines.append("")
    lines += ["## Profiles", "",
              "A profile is a quantity (constant along the vessel) or an inline table with `kind`:", "",
              "| kind | keys | value at s |", "|---|---|---|",
              "| `constant` | `value` | v |",
              "| `linear` | `proximal`, `distal` | v_p + (v_d − v_p) s / l |",
              "| `exponential` | `proximal`, `distal` | v_p (v_d / v_p)^(s/l) |",
              "| `polynomial` | `ref`, `coefficients`, `coordinate`, `scale` | ref · Σ a_k u^k, u = s/scale or "
              "(s − l)/scale |",
              "| `table` | `positions`, `values`, `coordinate`, `interpolation` | linear or PCHIP through the points |",
              "",
              "`coordinate = \"s\"` (default) measures from the proximal end; `coordinate = \"x\"` is the paper's "
              "x = s − l, from −l at the proximal end to 0 at the distal (reference) end, so the paper's "
              "polynomials in x/36 go in verbatim with `scale = 36` (cm, in CGS).  A polynomial's `ref` and a "
              "table's `values` carry the profile's unit; `positions` and `scale` are lengths.", "",
              "## Units", "", "| dimension | SI | CGS | accepted spellings |", "|---|---|---|---|"]
    for dimension in units.DIMENSIONS:
        spellings = ", ".join(f"`{u}`" for u in units.UNITS[dimension])
        lines.append(f"| {dimension} | `{units.unit_label(dimension, 'SI')}` | "
                     f"`{units.unit_label(dimension, 'CGS')}` | {spellings} |")
    lines += ["", "`*`, `·` and a space all mean multiplication; `²` means `^2`; `µ` means `u`.  Units are "
              "case-sensitive and the table is closed: anything else is an error.", "",
              "## A complete template", "", "```toml", TEMPLATE.rstrip(), "```", "", "## One example per feature", ""]
    for title, text in EXAMPLES:
        lines += [f"### {title}", "", "```toml", text.rstrip(), "```", ""]
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover - documentation generator
    print(reference_markdown())
