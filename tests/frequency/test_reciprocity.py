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
from lineanalog.circuit.cells import CutoffWarning
from lineanalog.model.boundary import Source
from networks import random_network, random_tree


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


@settings(max_examples=40, deadline=None)
@given(random_tree(), st.lists(st.floats(0.1, 25), min_size=1, max_size=4))
def test_reciprocity_on_random_trees(body, f):
    """Per unit injected flow, P at a free node with the source at the root equals P at the root with the source at
    that node (random losses, walls, cell shapes and terminations; the solvers' agreement is in test_solver_fast)."""
    if body is None:
        return
    network = random_network(body)
    ports = [n for n in network.nodes if n != network.source.node and n not in network.terminations]
    if not ports:
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CutoffWarning)  # coarse random cells: reciprocity holds for any circuit
        forward = lineanalog.solve(moved_source(network, network.source.node), f=f).node_pressure(ports[0])
        backward = lineanalog.solve(moved_source(network, ports[0]), f=f).node_pressure(network.source.node)
    # 1e-9 of the largest: near a resonance of a lossless tree both solves amplify rounding alike (condition
    # numbers up to ~1e6 on these random trees)
    assert np.max(np.abs(forward - backward)) <= 1e-9 * np.max(np.abs(forward))
