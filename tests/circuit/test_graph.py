"""lineanalog.circuit.graph: the walks of a circuit's graph are csgraph's, exactly, on random trees and graphs.

The solvers' elimination orders come from these walks, and a different order changes the rounding of every
result: so the test is equality of the integer arrays with scipy.sparse.csgraph's (the implementation they
replace below the size limits), not a property of the orders alone.  Both the numpy / Python walks and, with the
limits set to zero, the csgraph ones behind the same functions are compared.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csgraph

from lineanalog.circuit import graph


def adjacency(n, first, second):
    """The adjacency the solvers had handed csgraph: ones at (ends, other ends) both ways, duplicates summed."""
    rows, columns = np.concatenate([first, second]), np.concatenate([second, first])
    return sp.coo_matrix((np.ones(rows.size), (rows, columns)), shape=(n, n)).tocsr()


@st.composite
def graphs(draw, tree=False):
    """(n, first, second, start): a random tree on n nodes, numbered at random, each branch's direction at random;
    unless ``tree``, with 0–4 extra branches (loops, parallel pairs) and possibly some branches left out (pieces)."""
    n = draw(st.integers(1, 60))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    first = np.arange(1, n, dtype=np.int64)
    second = np.array([rng.integers(0, i) for i in range(1, n)], dtype=np.int64)
    if not tree:
        extra = draw(st.integers(0, 4)) if n > 1 else 0
        first = np.concatenate([first, rng.integers(0, n, extra)])
        second = np.concatenate([second, rng.integers(0, n, extra)])
        keep = first != second  # (a circuit has no branch from a node to itself)
        first, second = first[keep], second[keep]
        if draw(st.booleans()):
            kept = rng.random(first.size) < 0.8
            first, second = first[kept], second[kept]
    labels = rng.permutation(n)
    first, second = labels[first], labels[second]
    flip = rng.random(first.size) < 0.5
    first, second = np.where(flip, second, first), np.where(flip, first, second)
    return n, first, second, int(rng.integers(0, n))


@pytest.fixture(params=["own", "csgraph"])
def walker(request, monkeypatch):
    """The module's own walks (numpy / Python; this test imports csgraph, which the module would otherwise use
    from then on), or csgraph behind the same calls (the limits at zero)."""
    monkeypatch.setattr(graph, "PREFER_LOADED_CSGRAPH", False)
    if request.param == "csgraph":
        monkeypatch.setattr(graph, "TREE_LIMIT", -1)
        monkeypatch.setattr(graph, "PYTHON_LIMIT", -1)
    return graph


@settings(max_examples=150, deadline=None)
@given(graphs())
def test_walks_of_any_graph_are_csgraphs(sample):
    kept = graph.TREE_LIMIT, graph.PYTHON_LIMIT, graph.PREFER_LOADED_CSGRAPH
    for limits in (kept[:2], (-1, -1)):  # (set by hand: hypothesis does not rerun function-scoped fixtures)
        graph.TREE_LIMIT, graph.PYTHON_LIMIT = limits
        graph.PREFER_LOADED_CSGRAPH = False  # (this test has imported csgraph)
        try:
            n, first, second, start = sample
            matrix = adjacency(n, first, second)
            order, predecessors = csgraph.breadth_first_order(matrix, start, directed=False)
            ours, our_predecessors = graph.breadth_first_order(n, first, second, start)
            assert np.array_equal(ours, order) and np.array_equal(our_predecessors, predecessors)
            depth_first = csgraph.depth_first_order(matrix, start, directed=False, return_predecessors=False)
            assert np.array_equal(graph.depth_first_order(n, first, second, start), depth_first)
            joined = sp.coo_matrix((np.ones(first.size), (first, second)), shape=(n, n))
            count, labels = csgraph.connected_components(joined, directed=False)
            our_count, our_labels = graph.connected_components(n, first, second)
            assert our_count == count and np.array_equal(our_labels, labels)
            is_tree = first.size == n - 1 and csgraph.connected_components(matrix, return_labels=False) == 1
            assert graph.is_tree(n, first, second) == is_tree
            assert (graph.tree_orders(n, first, second, start) is not None) == is_tree
        finally:
            graph.TREE_LIMIT, graph.PYTHON_LIMIT, graph.PREFER_LOADED_CSGRAPH = kept


@settings(max_examples=150, deadline=None)
@given(graphs(tree=True))
def test_tree_orders_are_csgraphs(sample):
    n, first, second, start = sample
    matrix = adjacency(n, first, second)
    kept, graph.PREFER_LOADED_CSGRAPH = graph.PREFER_LOADED_CSGRAPH, False  # (this test has imported csgraph)
    try:
        walks = graph.tree_orders(n, first, second, start)
    finally:
        graph.PREFER_LOADED_CSGRAPH = kept
    order, predecessors = csgraph.breadth_first_order(matrix, start, directed=False)
    assert np.array_equal(walks.breadth_first, order)
    assert np.array_equal(walks.predecessors, predecessors)
    depth_first = csgraph.depth_first_order(matrix, start, directed=False, return_predecessors=False)
    assert np.array_equal(walks.depth_first, depth_first)
    assert all(a.dtype == np.int64 for a in (walks.depth_first, walks.breadth_first, walks.predecessors))


@pytest.mark.parametrize("shape", ["chain", "comb", "star"])
def test_large_trees_both_ways(walker, shape):
    """Trees of 5,000 nodes whose walks go deep (a chain: 5,000 levels), wide (a star) or both (a comb), numbered
    at random: the same arrays from the numpy tours and from csgraph."""
    n = 5000
    rng = np.random.default_rng(7)
    if shape == "chain":
        parent = np.arange(n - 1)
    elif shape == "star":
        parent = np.zeros(n - 1, dtype=np.int64)
    else:  # every other node hangs off the spine
        child = np.arange(1, n)
        parent = np.where(child % 2 == 0, child - 2, child - 1).clip(0)
    labels = rng.permutation(n)
    first, second = labels[np.arange(1, n)], labels[parent]
    start = int(labels[n // 3])
    matrix = adjacency(n, first, second)
    walks = walker.tree_orders(n, first, second, start)
    assert np.array_equal(walks.breadth_first, csgraph.breadth_first_order(matrix, start, directed=False)[0])
    assert np.array_equal(walks.depth_first,
                          csgraph.depth_first_order(matrix, start, directed=False, return_predecessors=False))
    assert walker.is_tree(n, first, second)
    # the last branch (to a leaf) replaced by a second copy of the first: a loop, and a node alone
    assert not walker.is_tree(n, np.r_[first[:-1], first[0]], np.r_[second[:-1], second[0]])
    assert walker.tree_orders(n, np.r_[first[:-1], first[0]], np.r_[second[:-1], second[0]], start) is None


def test_once_csgraph_is_imported_it_walks(monkeypatch):
    """With csgraph imported (as this test has), the module walks by it whatever the size: the same arrays."""
    calls = []
    real = csgraph.breadth_first_order
    monkeypatch.setattr(csgraph, "breadth_first_order", lambda *a, **k: calls.append(1) or real(*a, **k))
    n, first, second = 4, np.array([0, 1, 2]), np.array([1, 2, 3])
    walks = graph.tree_orders(n, first, second, 0)
    assert calls and np.array_equal(walks.breadth_first, [0, 1, 2, 3])
    monkeypatch.setattr(graph, "PREFER_LOADED_CSGRAPH", False)
    calls.clear()
    assert np.array_equal(graph.tree_orders(n, first, second, 0).breadth_first, [0, 1, 2, 3]) and not calls
