"""Reciprocity, passivity and random trees.

A network of passive reciprocal elements has a symmetric transfer impedance: the pressure at B per unit flow
injected at A equals the pressure at A per unit flow injected at B.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import lineanalog
from conftest import check_invariants
from lineanalog.boundary import Source
from lineanalog.circuit import CutoffWarning


def moved_source(network, node):
    return dataclasses.replace(network, source=Source(node=node, kind="flow"), check_on_init=False)


def test_reciprocity_on_bundled_trees():
    for name in ("bifurcation", "trifurcation", "dog-aorta-fig6"):
        network = lineanalog.examples.load(name)
        root = network.source.node
        other = network.junctions[0] if network.junctions else None
        if other is None:  # one vessel: use an internal point by splitting is not possible; use the two ends
            continue
        f = [0.7, 4.0, 13.0]
        a = lineanalog.solve(moved_source(network, root), f=f)
        b = lineanalog.solve(moved_source(network, other), f=f, circuit=None)
        check_invariants(a)
        check_invariants(b)
        # 1e-12: rounding only; reciprocity is exact for the discrete circuit too (symmetric admittance matrix)
        np.testing.assert_allclose(a.node_pressure(other), b.node_pressure(root), rtol=1e-12)


@st.composite
def random_tree(draw):
    """A random tree of 1-8 vessels with random terminations, in CGS text."""
    n = draw(st.integers(1, 8))
    lines, children = [], {0: []}
    for i in range(1, n + 1):
        parent = draw(st.sampled_from(sorted(children)))
        children[parent].append(i)
        children[i] = []
        length = draw(st.floats(2, 30))
        area = draw(st.floats(0.05, 3))
        speed = draw(st.floats(300, 1200))
        shape = draw(st.sampled_from(["T", "pi", "gamma", "exact"]))
        lines.append(f'[[vessel]]\nname = "v{i}"\nproximal = "n{parent}"\ndistal = "n{i}"\nlength = {length}\n'
                     f'area = {area}\nwave_speed = {speed}\ndiscretisation = {{ shape = "{shape}", cells = '
                     f'{draw(st.integers(1, 6))} }}\n')
    if not children[0]:
        return None
    for node, kids in children.items():
        if node != 0 and not kids:
            kind = draw(st.sampled_from(["matched", "open", "closed", "resistance", "windkessel"]))
            extra = {"resistance": "resistance = 3000\n", "windkessel": "r1 = 500\nr2 = 5000\ncompliance = 1e-5\n"}
            lines.append(f'[[termination]]\nnode = "n{node}"\nkind = "{kind}"\n{extra.get(kind, "")}')
    lines.append('[source]\nnode = "n0"\nkind = "flow"\n')
    return "\n".join(lines)


@settings(max_examples=40, deadline=None)
@given(random_tree(), st.lists(st.floats(0.1, 25), min_size=1, max_size=4))
def test_random_trees_tree_equals_sparse(body, f):
    """The tree elimination and the general sparse solver agree on random trees, and the invariants hold."""
    if body is None:
        return
    network = lineanalog.parse_netlist('[netlist]\nunits = "CGS"\n[blood]\ndensity = 1.05\n'
                                       '[analysis]\nfrequencies = [1]\n' + body)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CutoffWarning)  # coarse random cells: the solvers, not accuracy, are tested
        tree = lineanalog.solve(network, f=f, solver="tree")
        sparse = lineanalog.solve(network, f=f, solver="sparse", circuit=tree.circuit)
    check_invariants(tree)
    check_invariants(sparse, rtol=1e-10)  # LU of an indefinite matrix: a little growth on near-resonant trees
    scale = np.max(np.abs(tree.pressure_nodes))
    # 1e-9 of the largest: near a resonance of a lossless tree both solves amplify rounding alike (condition
    # numbers up to ~1e6 on these random trees)
    assert np.max(np.abs(tree.pressure_nodes - sparse.pressure_nodes)) <= 1e-9 * scale
    # reciprocity between the root and another node that is not terminated
    ports = [n for n in network.nodes if n != network.source.node and n not in network.terminations]
    if ports:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CutoffWarning)
            swapped = lineanalog.solve(moved_source(network, ports[0]), f=f, circuit=None)
        # per unit injected flow: the netlist's source is 1 ml/s, the moved one 1 m^3/s
        forward = tree.node_pressure(ports[0]) / network.source.amplitude
        backward = swapped.node_pressure(network.source.node)
        assert np.max(np.abs(forward - backward)) <= 1e-9 * np.max(np.abs(forward))  # as above
