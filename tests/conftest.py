"""Shared test helpers: small netlists written inline, and the physics invariants checked after every solve."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import strategies as st

import lineanalog

HEAD = """
[netlist]
units = "CGS"
[blood]
density = 1.05
viscosity = 0.04
"""


def netlist(body: str, frequencies="[1, 5, 10]", extra="") -> lineanalog.Network:
    """A network from a netlist body (vessels, terminations, source) in CGS units."""
    return lineanalog.parse_netlist(HEAD + extra + f"\n[analysis]\nfrequencies = {frequencies}\n" + body,
                                    source="<test>")


def check_invariants(solution, rtol=1e-12) -> None:
    """Physics that every solve must satisfy, whatever the network.

    - Kirchhoff's current law at every circuit node and the branch law on every branch: rounding level, so 1e-12
      relative to the largest flow / pressure (a few hundred operations per unknown at most).
    - Flow conservation at every network node from the vessel end flows (junctions, terminals, source).
    - Passivity: Re Z_in >= 0 at the source (a passive network absorbs power); a negative value beyond rounding of
      |Z_in| would mean energy created.
    """
    kcl, law = solution.residual()
    assert kcl < rtol and law < rtol, f"circuit residuals {kcl:.2e}, {law:.2e}"
    imbalance = solution.flow_imbalance()
    assert np.max(imbalance) < rtol, f"flow imbalance {np.max(imbalance):.2e} at a network node"
    z = solution.input_impedance()
    finite = np.isfinite(z)
    assert np.all(z[finite].real >= -1e-12 * np.abs(z[finite])), f"Re Z_in < 0: {z[finite].real.min()}"


@pytest.fixture
def invariants():
    return check_invariants


def observed_order(h, errors) -> float:
    """Least-squares slope of log(error) against log(h)."""
    return float(np.polyfit(np.log(h), np.log(errors), 1)[0])


# The repository's root (tests/ is one folder below it), whatever sub-folder of tests/ a test sits in.
REPOSITORY = Path(__file__).resolve().parents[1]
# The shared design material sits beside the repository (../shared), on a developer's machine and in CI alike.
REFERENCE_DATA = Path(__file__).resolve().parents[2] / "shared" / "reference-data"
PAPER = Path(__file__).resolve().parents[2] / "shared" / "paper"


def ladder(end: str, cells: int, extra=""):
    return netlist(f"""
[discretisation]
shape = "T"
cells = {cells}
[[vessel]]
name = "tube"
proximal = "in"
distal = "out"
length = 100
area = 1
wave_speed = 500
{extra}
[[termination]]
node = "out"
kind = "{end}"
[source]
node = "in"
kind = "flow"
""", frequencies="[0.1]")


@st.composite
def random_tree(draw):
    """A random tree of 1-8 vessels: random losses, walls, cell shapes, terminations and source kinds (CGS)."""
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


# A parent "a" (in -> j) and two equal daughters to an open end "x" and an end "y" whose termination kind is filled
# in: the steady (0 Hz) degeneracies between zero-resistance paths are tested on it.
Y_JUNCTION = """
[[vessel]]
name = "a"
proximal = "in"
distal = "j"
length = 10
area = 1
wave_speed = 500
[[vessel]]
name = "b"
proximal = "j"
distal = "x"
length = 10
area = 1
wave_speed = 500
[[vessel]]
name = "c"
proximal = "j"
distal = "y"
length = 10
area = 1
wave_speed = 500
[[termination]]
node = "x"
kind = "open"
[[termination]]
node = "y"
kind = {kind}
[source]
node = "in"
kind = "flow"
"""
