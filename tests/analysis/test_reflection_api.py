"""The two measured reflection coefficients of the API, local and in-network, against eq. 6.

``lineanalog.analysis.reflection.local_reflection_coefficient`` measures a junction's Γ with its daughters replaced
by matched uniform vessels (eq. 6's premise); ``Solution.in_network_reflection_coefficient`` is P−/P+ in the whole
network.  The local one must equal eq. 6 up to the cells' discretisation, whose bound is derived here for T cells.

Error bound of the local measurement (T cells, kh radians per cell): a T ladder's image impedance at its nodes is
Z0 sqrt(1 − (kh/2)²), off by ε = (kh)²/8.  The junction then sees admittances off by up to ε, which moves
Γ = (Y1 − ΣYk)/(Y1 + ΣYk) by at most (1 − Γ²) ε / 2; splitting P and Q into P± with the continuous Z0 instead of the
ladder's moves the measured ratio by at most (1 − Γ²) ε / 2 again; each daughter's end resistance ρc/A0 is off its
ladder by ε and sends back at most ε/2, of which at most (1 + |Γ|) reaches the parent.  In all, at most
(1 − Γ² + (1 + |Γ|)/2) ε ≤ 2 ε, with kh = 2π f / (N f_max) for N cells per wavelength at the top frequency f_max.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import lineanalog
from lineanalog.analysis.reflection import local_reflection_coefficient
from lineanalog.errors import LineanalogError

F = np.array([0.0, 1.0, 5.0, 10.0, 20.0])  # Hz
README = Path(__file__).resolve().parents[2] / "README.md"  # tests/analysis/ → the repository
EPS = np.finfo(float).eps


def _bound(f, cells_per_wavelength):
    """2 ε = 2 (kh)² / 8 at each frequency (module notes)."""
    return 2.0 * (2.0 * np.pi * f / (cells_per_wavelength * np.max(f))) ** 2 / 8.0


@pytest.mark.parametrize("cells_per_wavelength", [20, 40])
def test_local_measurement_at_the_bundled_bifurcation_is_eq_6(cells_per_wavelength):
    """Bundled bifurcation (parent r = 0.6 cm, c = 7 m/s; two daughters r = 0.4 cm, c = 8 m/s): the local Γ is eq. 6,
    (Y_p − 2 Y_d)/(Y_p + 2 Y_d) = 0.125 with Y = πr²/(ρc), within the derived bound at every frequency.

    The in-network P−/P+ is not: each Windkessel's R1 equals its daughter's characteristic impedance, so it passes
    a fast wave, but at low frequency the ends' R2 and C send back what the junction transmitted, and the parent
    sees the whole tree's reflection (|Γ| 0.86 at 0 Hz, 0.47 at 1 Hz); towards the top of the band its modulus comes
    near eq. 6's (0.13, 0.09, 0.10 at 5, 10, 20 Hz) but its phase does not (0.09, 0.05, 0.02 away from 0.125)."""
    tree = lineanalog.examples.load("bifurcation")
    y_parent, y_daughter = 0.6 ** 2 / 700.0, 0.4 ** 2 / 800.0  # π/ρ cancels
    eq6 = (y_parent - 2 * y_daughter) / (y_parent + 2 * y_daughter)
    # products and quotients (4ε), and the difference y_p − 2 y_d, which loses 1/Γ = 8: 4ε (1 + 8) (measured
    # 2.5ε; 1e-12 had been set); the solution's eq. 6 from its own Y0, as many roundings again
    rounding = 4 * EPS * (1 + 1 / 0.125)
    assert eq6 == pytest.approx(0.125, rel=rounding, abs=0)
    solution = lineanalog.solve(tree, f=F)
    np.testing.assert_allclose(solution.theory_reflection_coefficient("bifurcation"), eq6, rtol=2 * rounding)
    local = local_reflection_coefficient(tree, "bifurcation", F, cells_per_wavelength=cells_per_wavelength)
    assert np.all(np.abs(local - eq6) <= _bound(F, cells_per_wavelength) + 1e-14)  # 1e-14: rounding at 0 Hz
    in_network = solution.in_network_reflection_coefficient("bifurcation")
    low = F <= 5.0
    assert np.all(np.abs(in_network[low] - eq6) > 0.05)  # 0.73, 0.40, 0.09: the ends' echoes
    assert abs(in_network[0]) == pytest.approx(0.855, abs=5e-4)  # the stated value, to its three figures


def test_local_measurement_with_known_ratios_and_closed_ends():
    """Parent 2 cm², 500 cm/s; daughters 0.6 cm², 700 cm/s and 0.5 cm², 800 cm/s, closed ends.  By hand,
    Y ∝ A0/c: 0.004, 8.571e-4 and 6.25e-4, so Γ = (0.004 − 0.0014821)/(0.004 + 0.0014821) = 0.4593; the local
    measurement gives it within the derived bound.

    In the network itself the closed lossless daughters absorb nothing: the junction and what lies beyond it form a
    lossless load, so everything sent into it comes back and the in-network |P−/P+| is 1 at every frequency — the
    energy balance, not the junction's Γ."""
    body = """
[netlist]
units = "CGS"
[blood]
density = 1.05
[analysis]
frequencies = [1, 5, 10, 20]
[[vessel]]
name = "parent"
proximal = "root"
distal = "junction"
length = 30
area = 2.0
wave_speed = 500
[[vessel]]
name = "first"
proximal = "junction"
distal = "first-end"
length = 20
area = 0.6
wave_speed = 700
[[vessel]]
name = "second"
proximal = "junction"
distal = "second-end"
length = 25
area = 0.5
wave_speed = 800
[[termination]]
node = "first-end"
kind = "closed"
[[termination]]
node = "second-end"
kind = "closed"
[source]
node = "root"
kind = "flow"
amplitude = 1
"""
    network = lineanalog.parse_netlist(body, source="<known ratios>")
    f = network.frequencies
    eq6 = (2.0 / 500 - 0.6 / 700 - 0.5 / 800) / (2.0 / 500 + 0.6 / 700 + 0.5 / 800)
    assert eq6 == pytest.approx(0.4593, abs=5e-5)  # the value to its four figures
    local = local_reflection_coefficient(network, "junction", f, cells_per_wavelength=30)
    assert np.all(np.abs(local - eq6) <= _bound(f, 30))
    in_network = lineanalog.solve(network, f=f, shape="T").in_network_reflection_coefficient("junction")
    # closed ends: lossless, |P−| = |P+|.  P± = (P ± Z0 Q)/2 with |P|, |Z0 Q| ≤ 2 |P±|, so the split rounds by a
    # few ε of |P±| even at a node of P: 16ε, and the solve's own error, a few ε on this small network: 64ε
    # (measured 0.5ε; 1e-9 had been set for the node, which costs nothing)
    np.testing.assert_allclose(np.abs(in_network), 1.0, rtol=64 * EPS)
    assert np.all(np.abs(in_network - eq6) > 0.5)


def test_at_a_terminal_both_measurements_are_local():
    """At a terminal there is nothing downstream: in-network and local Γ agree to rounding."""
    tree = lineanalog.examples.load("bifurcation")
    solution = lineanalog.solve(tree, f=F[1:])
    np.testing.assert_allclose(local_reflection_coefficient(tree, "left-end", F[1:]),
                               solution.in_network_reflection_coefficient("left-end"), rtol=0,
                               atol=8 * EPS)  # both P−/P+ with Q = Y_T P at the end: as test_reflection (0.35ε)
    with pytest.raises(LineanalogError, match="source node"):
        local_reflection_coefficient(tree, "root", F)
    with pytest.raises(LineanalogError, match="no node 'nowhere'"):
        local_reflection_coefficient(tree, "nowhere", F)


def test_the_old_name_warns_and_gives_the_in_network_value():
    """Solution.reflection_coefficient stays one release as a deprecated alias naming the new method."""
    solution = lineanalog.solve(lineanalog.examples.load("bifurcation"), f=F)
    with pytest.warns(DeprecationWarning, match="in_network_reflection_coefficient") as caught:
        old = solution.reflection_coefficient("bifurcation")
    assert caught[0].filename == __file__  # attributed to the caller
    np.testing.assert_array_equal(old, solution.in_network_reflection_coefficient("bifurcation"))


def test_the_readme_example_runs_and_pairs_like_with_like():
    """The README's "From Python" block runs without a deprecated call, and sets the local measurement (not the
    in-network one) beside eq. 6."""
    block = re.search(r"## From Python\s+```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S).group(1)
    assert ".reflection_coefficient(" not in block
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        namespace = {}
        exec(compile(block, str(README), "exec"), namespace)  # noqa: S102 - the repository's own README
    lines = block.splitlines()
    theory = next(i for i, line in enumerate(lines) if "theory_reflection_coefficient" in line)
    assert "local_reflection_coefficient" in lines[theory + 1]
