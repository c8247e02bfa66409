"""The test networks the suite builds again and again, as netlist text and as parsed networks.

Every test folder imports this module by name (``from networks import tube, netlist``): pytest puts ``tests/`` on
``sys.path`` when it loads ``tests/conftest.py`` (the default ``prepend`` import mode, no ``__init__.py`` files).

The tables are written as TOML text, one function a table (:func:`vessel_table`, :func:`termination_table`,
:func:`source_table`, :func:`discretisation_table`), so that a test still shows the network it solves in a few
lines, and a test that edits the text (``.replace(...)``) still can; :func:`netlist` puts a body under the CGS head
and parses it.  Networks used by more than one test file have a function of their own: the :func:`uniform_tube`
and its fine :func:`ladder`, the :data:`Y_JUNCTION`, the three-vessel :func:`tree` of the time-domain tests, the
:func:`rejoining_paths` of the looped networks, the :func:`random_tree` strategy, and :func:`tube_netlist`, the
whole one-tube netlist (its own head, any units) that the io tests edit, extend and break.  Where a test is *about*
other netlist text (importers' output written by hand, transcribed decks) the text stays inline in it.

Units are those of :data:`HEAD` (CGS: cm, cm², cm/s, dyn·s/cm⁵, ml/s) unless a netlist says otherwise.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

import lineanalog


# --- one table each --------------------------------------------------------------------------------------------------
def toml_value(value) -> str:
    """A Python value as TOML: str quoted, bool, int and float as Python writes them (exponents without a leading
    zero: 1e-5, not 1e-05), dict as an inline table, list as an array."""
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        text = repr(value)
        if "e" in text:
            mantissa, exponent = text.split("e")
            text = f"{mantissa}e{int(exponent)}"
        return text
    if isinstance(value, int):
        return str(value)
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{key} = {toml_value(item)}" for key, item in value.items()) + " }"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(item) for item in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")



def _lines(fields: dict) -> str:
    return "".join(f"{key} = {toml_value(value)}\n" for key, value in fields.items() if value is not None)


def table(name: str, **fields) -> str:
    """One ``[name]`` table, the fields in order (one given as None is left out):
    ``table("analysis", frequency_range={"start": 0, "stop": 20, "count": 41})``."""
    return f"[{name}]\n" + _lines(fields)


def cgs_head(viscosity="4 cP", title=None) -> str:
    """The ``[netlist]`` (CGS units, and a title if given) and ``[blood]`` tables: density 1.05 g/cm³, the viscosity
    as given (a string with its unit or a number in poise; None: none)."""
    return "\n" + table("netlist", title=title, units="CGS") + table("blood", density=1.05, viscosity=viscosity)


def discretisation_table(**rule) -> str:
    """The global ``[discretisation]`` table: ``discretisation_table(shape="T", cells=8)``."""
    return table("discretisation", **rule)


def vessel_table(name: str, proximal: str, distal: str, length=10, area=1, wave_speed=500, **fields) -> str:
    """One ``[[vessel]]`` table: name, ends, length (cm), area (cm²), wave speed (cm/s), then ``fields`` in order
    (``losses={"viscous": "womersley"}``, ``discretisation={"cells": 4}`` …).  A ``radius`` in ``fields`` takes
    the place of the area (written where the area would be); a field given as None is left out."""
    size = {"radius": fields.pop("radius")} if "radius" in fields else {"area": area}
    return "[[vessel]]\n" + _lines({"name": name, "proximal": proximal, "distal": distal, "length": length,
                                    **size, "wave_speed": wave_speed, **fields})



def termination_table(node: str, kind: str, **parameters) -> str:
    """One ``[[termination]]`` table: ``termination_table("out", "windkessel", r1=1000, r2=9000, compliance=1e-5)``."""
    return "[[termination]]\n" + _lines({"node": node, "kind": kind, **parameters})



def source_table(node="in", kind="flow", **parameters) -> str:
    """The ``[source]`` table; a flow source of the default amplitude (1 ml/s) unless told otherwise."""
    return "[source]\n" + _lines({"node": node, "kind": kind, **parameters})



# --- parsed networks -------------------------------------------------------------------------------------------------
HEAD = cgs_head(viscosity=0.04)  # the head of every netlist(): CGS units, blood of 1.05 g/cm³ and 0.04 P (4 mPa s)


def netlist(body: str, frequencies="[1, 5, 10]", extra="") -> lineanalog.Network:
    """A network from a netlist body (vessels, terminations, source) in CGS units; ``extra`` is TOML put before
    the ``[analysis]`` table (``'[losses]\\nviscous = "poiseuille"\\n'``)."""
    return lineanalog.parse_netlist(HEAD + extra + f"\n[analysis]\nfrequencies = {frequencies}\n" + body,
                                    source="<test>")


def random_network(body: str) -> lineanalog.Network:
    """A body drawn by :func:`random_tree` under :data:`HEAD`, at 1 Hz (the tests pass their own frequencies)."""
    return lineanalog.parse_netlist(HEAD + table("analysis", frequencies=[1]) + body)


# --- networks of more than one test file -----------------------------------------------------------------------------
def uniform_tube(end="matched", length=20, name="tube", **fields) -> str:
    """The uniform tube: vessel ``name`` from "in" to "out" (20 cm, 1 cm², 500 cm/s unless given; ``fields`` as
    for :func:`vessel_table`), a termination of kind ``end`` at "out" and a flow source at "in".  A body: add a
    ``[discretisation]`` and pass it to :func:`netlist`.  For other terminations or sources use
    ``vessel_table(name, "in", "out", ...)`` and add the tables."""
    return vessel_table(name, "in", "out", length, **fields) + termination_table("out", end) + source_table("in")



def tube_netlist(units="SI", density="1050", frequencies="[0, 1]", vessel="length = 0.1\narea = 1e-4\nstiffness = 1e8",
                 end='kind = "matched"', source='kind = "flow"', title=None) -> str:
    """A whole netlist of one vessel "tube" from "in" to "out": the io tests' netlist, which they edit, extend and
    break.  ``vessel``, ``end`` and ``source`` are the TOML lines of the vessel's table after its name and ends,
    of the termination at "out" after its node and of the source at "in" after its node; ``units``, ``density``
    and ``frequencies`` are written as given (TOML text, so a test's ``.replace`` finds what it wrote) and the
    ``title``, when given, after the units.  One key a line, no blank lines and no comments, so a test can count
    the lines it appends to (19 with the defaults)."""
    head = f'[netlist]\nunits = "{units}"\n' + (f"title = {toml_value(title)}\n" if title is not None else "")
    return (head + f"[blood]\ndensity = {density}\n[analysis]\nfrequencies = {frequencies}\n"
            f'[[vessel]]\nname = "tube"\nproximal = "in"\ndistal = "out"\n{vessel}\n'
            f'[[termination]]\nnode = "out"\n{end}\n[source]\nnode = "in"\n{source}\n')



def ladder(end: str, cells: int, extra=""):
    """A long uniform tube (100 cm) in ``cells`` T cells at 0.1 Hz, ended by ``end``: the fine, ill-conditioned
    ladders of the accuracy tests.  ``extra`` is TOML added to the vessel's table."""
    return netlist(discretisation_table(shape="T", cells=cells) + vessel_table("tube", "in", "out", 100) + extra + "\n"
                   + termination_table("out", end) + source_table("in"), frequencies="[0.1]")



# A parent "a" (in -> j) and two equal daughters to an open end "x" and an end "y" whose termination kind is filled
# in (``Y_JUNCTION.format(kind='"open"')``): the steady (0 Hz) degeneracies between zero-resistance paths are tested
# on it.  Every vessel 10 cm, 1 cm², 500 cm/s, no losses.
Y_JUNCTION = (vessel_table("a", "in", "j") + vessel_table("b", "j", "x") + vessel_table("c", "j", "y")
              + termination_table("x", "open") + '[[termination]]\nnode = "y"\nkind = {kind}\n' + source_table("in"))

WINDKESSEL = 'kind = "windkessel"\nr1 = 2000\nr2 = 20000\ncompliance = 1e-5'


def tree(shape="T", cells=6, viscous="none", wall="elastic", wall_parameters="", first=WINDKESSEL,
         second='kind = "resistance"\nresistance = 5000', source='kind = "flow"'):
    """The time-domain tests' three-vessel tree: "parent" (root -> junction, 10 cm, 1.5 cm², 500 cm/s), "first"
    (to "first-end", 8 cm, 0.6 cm², 550 cm/s) and "second" (to "second-end", 6 cm, 0.4 cm², 600 cm/s), ``cells``
    cells of ``shape`` per vessel, at 1 Hz.  ``first``, ``second`` and ``source`` are the TOML lines of the two
    terminations and the source after their node (a Windkessel, a resistance and a flow unless given);
    ``wall_parameters`` are TOML lines added to ``[losses]``."""
    return netlist(discretisation_table(shape=shape, cells=cells)
                   + f'[losses]\nviscous = "{viscous}"\nwall = "{wall}"\n{wall_parameters}\n'
                   + vessel_table("parent", "root", "junction", 10, 1.5)
                   + vessel_table("first", "junction", "first-end", 8, 0.6, 550)
                   + vessel_table("second", "junction", "second-end", 6, 0.4, 600)
                   + f'[[termination]]\nnode = "first-end"\n{first}\n'
                   + f'[[termination]]\nnode = "second-end"\n{second}\n'
                   + f'[source]\nnode = "root"\n{source}\n', frequencies="[1]")



def rejoining_paths() -> str:
    """An "inlet" (root -> a, 10 cm, radius 0.6 cm, 600 cm/s) and two paths from "a" that rejoin at "b": "upper"
    (8 cm, radius 0.35 cm, 700 cm/s) and "lower" (12 cm, radius 0.3 cm, 750 cm/s).  The vessels only: the loop
    of the looped test networks, which add what lies beyond "b"."""
    return (vessel_table("inlet", "root", "a", 10, radius=0.6, wave_speed=600)
            + vessel_table("upper", "a", "b", 8, radius=0.35, wave_speed=700)
            + vessel_table("lower", "a", "b", 12, radius=0.3, wave_speed=750))



@st.composite
def random_tree(draw):
    """A random tree of 1-8 vessels: random losses, walls, cell shapes, terminations and source kinds (CGS): a
    netlist body for :func:`random_network`."""
    n = draw(st.integers(1, 8))
    lines, children = [], {0: []}
    for i in range(1, n + 1):
        parent = draw(st.sampled_from(sorted(children)))
        children[parent].append(i)
        children[i] = []
        viscous = draw(st.sampled_from(["none", "poiseuille", "womersley"]))
        wall = draw(st.sampled_from(['"elastic"', '"voigt", relaxation_time = 0.002']))
        lines.append(f'[[vessel]]\nname = "v{i}"\nproximal = "n{parent}"\ndistal = "n{i}"\n'
                     f'length = {draw(st.floats(2, 30))}\narea = {draw(st.floats(0.05, 3))}\n'
                     f'wave_speed = {draw(st.floats(300, 1200))}\nlosses = {{ viscous = "{viscous}", wall = {wall} }}\n'
                     f'discretisation = {{ shape = "{draw(st.sampled_from(["T", "pi", "gamma", "exact"]))}", '
                     f'cells = {draw(st.integers(1, 6))} }}\n')
    if not children[0]:
        return None
    for node, kids in children.items():
        if node != 0 and not kids:
            kind = draw(st.sampled_from(["matched", "open", "closed", "resistance", "windkessel"]))
            extra = {"resistance": "resistance = 3000\n", "windkessel": "r1 = 500\nr2 = 5000\ncompliance = 1e-5\n"}
            lines.append(f'[[termination]]\nnode = "n{node}"\nkind = "{kind}"\n{extra.get(kind, "")}')
    source = draw(st.sampled_from(['kind = "flow"', 'kind = "pressure"', 'kind = "pressure"\nimpedance = 800']))
    lines.append(f'[source]\nnode = "n0"\n{source}\n')
    return "\n".join(lines)


# --- the loss tests' tube (SI) and an independent Womersley reference on it ------------------------------------------
# Representative large-artery values (SI); the dimensionless results do not depend on them.
RHO = 1050.0
MU = 3.5e-3
AREA = 3.0e-4


def omega_for_alpha(alpha, area=AREA, density=RHO, viscosity=MU):
    """Angular frequency at which the tube has Womersley number ``alpha`` (α² = A0 ω ρ / (π μ))."""
    return np.asarray(alpha, dtype=float) ** 2 * np.pi * viscosity / (area * density)


# Independent reference: Chebyshev collocation of the oscillatory Stokes problem.
def chebyshev(n):
    """Gauss-Lobatto points x_j = cos(πj/n) and the collocation differentiation matrix on them."""
    x = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.ones(n + 1)
    c[[0, -1]] = 2.0
    c *= (-1.0) ** np.arange(n + 1)
    dx = x[:, None] - x[None, :]
    d = np.outer(c, 1.0 / c) / (dx + np.eye(n + 1))
    d -= np.diag(d.sum(axis=1))
    return x, d


def clenshaw_curtis_weights(n):
    """Quadrature weights on the Gauss-Lobatto points, from integrating the Chebyshev interpolant term by term."""
    k = np.arange(n + 1)
    integrals = np.where(k % 2 == 0, 2.0 / (1.0 - k.astype(float) ** 2 + (k == 1)), 0.0)
    integrals[[0, -1]] *= 0.5                              # first and last coefficients carry half weight
    half = np.ones(n + 1)
    half[[0, -1]] = 0.5
    cosines = np.cos(np.pi * np.outer(k, k) / n)           # [coefficient k, point j]
    return (2.0 / n) * half * (integrals @ cosines)


def stokes_reference(alpha, n=96):
    """w(α) = z'/R' by collocation, in units R = μ = G = 1 (so ωρ = α² and R' = 8/π).

    In s = r² the operator u'' + u'/r becomes 4 (s u_s)_s, which is regular at the axis: collocating the equation
    at s = 0 itself enforces a bounded solution, and u(s) is entire, so Chebyshev converges spectrally.
    Equation 4(s u_ss + u_s) - jα² u = -1 on s in [0, 1], u(1) = 0;  Q = π ∫ u ds;  w = (1/Q)/(8/π).
    """
    x, d = chebyshev(n)
    s = 0.5 * (1.0 + x)
    ds = 2.0 * d                                           # d/ds = 2 d/dx
    operator = 4.0 * (s[:, None] * (ds @ ds) + ds) - 1j * alpha**2 * np.eye(n + 1)
    rhs = -np.ones(n + 1, dtype=complex)
    operator[0] = 0.0                                      # x_0 = 1 is the wall s = 1: no slip
    operator[0, 0] = 1.0
    rhs[0] = 0.0
    u = np.linalg.solve(operator, rhs)
    integral = 0.5 * clenshaw_curtis_weights(n) @ u        # ∫_0^1 u ds = (1/2) ∫_{-1}^{1} u dx
    return 1.0 / (8.0 * integral)
