"""Traversals of a circuit's graph (nodes joined by branches, undirected): the depth- and breadth-first orders
from a node and the connected pieces, in exactly the orders of :mod:`scipy.sparse.csgraph`.

Why not csgraph itself: importing it imports ``scipy.sparse.linalg`` and ``scipy.linalg``, about 0.1 s of CPU
time here, a tenth of a small ``lineanalog run``, for walks that take a few milliseconds without it.  So:

- a tree (:func:`tree_orders`, every tree path's walk) is walked in numpy, any size up to :data:`TREE_LIMIT`, by
  its Euler tour: each branch taken once down and once up, each node's branches in the order (children by
  ascending number, then its parent), the tour's positions found by pointer jumping (log₂ of the number of
  branches passes over arrays).  Its pre-order is the depth-first order; stably sorted by depth, the breadth-first
  order (two nodes of the same depth are in both orders by the first node where their paths from the start part,
  the lower-numbered first);
- the connected pieces of any graph (:func:`connected_components`) are found in numpy too, up to the same size, by
  hooking roots and pointer jumping;
- the walks of any other graph (the loop solver's spanning tree), up to :data:`PYTHON_LIMIT` nodes + branches, in
  Python (about 1 µs per node and branch);
- larger ones by csgraph, imported then (its C loops repay the import there), and every graph once the process
  has imported csgraph anyway (then its walks are the cheaper).

The orders are those of csgraph's algorithms on the adjacency matrix in canonical form (each node's neighbours in
ascending order, a pair joined twice counted once), which is what csgraph makes of the matrix
``(1, (ends, other ends))`` the solvers had handed it: ``tests/circuit/test_graph.py`` compares them on random
graphs and trees.

Imports numpy only (scipy.sparse.csgraph above the limits).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

__all__ = ["TREE_LIMIT", "PYTHON_LIMIT", "PREFER_LOADED_CSGRAPH", "NO_PREDECESSOR", "TreeOrders", "is_tree",
           "tree_orders", "breadth_first_order", "depth_first_order", "connected_components"]

TREE_LIMIT = 1 << 15
"""Branches up to which :func:`tree_orders`, :func:`is_tree` and :func:`connected_components` walk a graph in
numpy (about 1 µs a branch here: some 30 ms at this size, against csgraph's ~0.1 s import and its walk of a few
ms); above it, csgraph."""

PYTHON_LIMIT = 20_000
"""Nodes + branches up to which a graph that is not a tree is walked in Python (about 1 µs per node and branch: at
most some 20 ms, against csgraph's import of ~0.1 s and its walk of ~1 ms); above it, csgraph."""

NO_PREDECESSOR = -9999
"""csgraph's predecessor of the start node and of nodes not reached."""


@dataclass(frozen=True)
class TreeOrders:
    """The walks of a tree from its node ``start``: ``depth_first`` (pre-order, each node's children by ascending
    number), ``breadth_first`` and ``predecessors`` (each node's parent; :data:`NO_PREDECESSOR` at ``start``), all
    int64 — csgraph's ``depth_first_order`` and ``breadth_first_order(..., directed=False)``."""

    depth_first: np.ndarray
    breadth_first: np.ndarray
    predecessors: np.ndarray


def is_tree(n: int, first, second) -> bool:
    """Whether the graph of ``n`` nodes and branches ``first[k]``–``second[k]`` is a tree (n − 1 branches joining all
    the nodes): the first tour of :func:`tree_orders` only."""
    first = np.asarray(first, dtype=np.int64)
    second = np.asarray(second, dtype=np.int64)
    if first.size != n - 1:
        return False
    if _csgraph(first.size > TREE_LIMIT):
        from scipy.sparse import csgraph

        return csgraph.connected_components(_csgraph_adjacency(n, first, second), directed=False,
                                            return_labels=False) == 1
    return n == 1 or _rooting_tour(n, first, second, 0) is not None


def _rooting_tour(n, first, second, start):
    """(source, target, reverse, degree, begin, the positions of the first tour) of :func:`tree_orders`, or None
    when the graph with n − 1 branches is not a tree."""
    m = first.size
    if np.any(first == second):
        return None
    source = np.concatenate([first, second])  # directed branches: e = k down one way, e = k + m the other
    target = np.concatenate([second, first])
    reverse = np.concatenate([np.arange(m, 2 * m), np.arange(m)])
    degree = np.bincount(source, minlength=n)
    if np.any(degree == 0):
        return None
    begin = np.zeros(n, dtype=np.int64)
    np.cumsum(degree[:-1], out=begin[1:])
    # each node's branches in ascending order of the other end: the tour from the start takes every branch both
    # ways exactly when the graph is a tree (with n − 1 branches and no node alone, a connected graph), and a
    # branch's way down comes before its way up
    position = _tour(np.lexsort((target, source)), source, target, reverse, degree, begin, start)
    return None if position is None else (source, target, reverse, degree, begin, position)


def tree_orders(n: int, first, second, start: int) -> TreeOrders | None:
    """The :class:`TreeOrders` of the graph of ``n`` nodes and branches ``first[k]``–``second[k]`` from node
    ``start``, or None when the graph is not a tree (not n − 1 branches joining all the nodes)."""
    first = np.asarray(first, dtype=np.int64)
    second = np.asarray(second, dtype=np.int64)
    m = first.size
    if m != n - 1:
        return None
    if _csgraph(m > TREE_LIMIT):
        return _csgraph_tree_orders(n, first, second, start)
    if n == 1:
        return TreeOrders(np.array([start], dtype=np.int64), np.array([start], dtype=np.int64),
                          np.array([NO_PREDECESSOR], dtype=np.int64))
    rooting = _rooting_tour(n, first, second, start)
    if rooting is None:
        return None
    source, target, reverse, degree, begin, position = rooting
    down = position < position[reverse]  # (the first tour roots the tree)
    parent = np.full(n, NO_PREDECESSOR, dtype=np.int64)
    parent[target[down]] = source[down]
    # the second tour, each node's children by ascending number and then its parent: its pre-order is csgraph's
    # depth-first order
    up = target == parent[source]
    position = _tour(np.lexsort((target, up, source)), source, target, reverse, degree, begin, start)
    tour = np.empty(2 * m, dtype=np.int64)
    tour[position] = np.arange(2 * m)
    depth_along = np.cumsum(np.where(up[tour], -1, 1))
    arrivals = tour[~up[tour]]  # the branches down, in the order taken: the nodes after the start in pre-order
    depth_first = np.concatenate([[start], target[arrivals]])
    depth = np.zeros(n, dtype=np.int64)
    depth[target[arrivals]] = depth_along[~up[tour]]
    breadth_first = depth_first[np.argsort(depth[depth_first], kind="stable")]
    return TreeOrders(depth_first, breadth_first, parent)


def _tour(ranked, source, target, reverse, degree, begin, start):
    """Positions of the directed branches in the tour from ``start`` that leaves each node by the branch after the
    one it arrived by, in the order ``ranked`` (directed branches sorted by their node, then in each node's order,
    cyclically); None when the tour does not take every branch."""
    count = ranked.size
    rank = np.empty(count, dtype=np.int64)
    rank[ranked] = np.arange(count)
    node = target  # after arriving at node v by u → v: leave v by the branch after v → u in v's order
    after = rank[reverse] + 1
    after = np.where(after == begin[node] + degree[node], begin[node], after)
    successor = ranked[after]
    first = ranked[begin[start]]
    last = reverse[ranked[begin[start] + degree[start] - 1]]  # back to the start by its last branch: the end
    successor[last] = last
    steps = np.ones(count, dtype=np.int64)
    steps[last] = 0
    for _ in range(int(count).bit_length() + 1):  # pointer jumping: steps to the end, doubling each pass
        steps += steps[successor]
        successor = successor[successor]
    if np.any(successor != last) or steps[first] != count - 1:
        return None
    return (count - 1) - steps


def _csgraph_tree_orders(n: int, first: np.ndarray, second: np.ndarray, start: int) -> TreeOrders | None:
    from scipy.sparse import csgraph

    adjacency = _csgraph_adjacency(n, first, second)
    if csgraph.connected_components(adjacency, directed=False, return_labels=False) != 1:
        return None
    breadth_first, predecessors = csgraph.breadth_first_order(adjacency, start, directed=False)
    depth_first = csgraph.depth_first_order(adjacency, start, directed=False, return_predecessors=False)
    return TreeOrders(depth_first.astype(np.int64), breadth_first.astype(np.int64), predecessors.astype(np.int64))


PREFER_LOADED_CSGRAPH = True
"""Walk every graph by csgraph once the process has imported it anyway (its walks are then the cheaper: a study
that builds thousands of circuits would otherwise pay a few ms of numpy per circuit).  The tests turn it off to
compare the two ways."""


def _csgraph(large: bool) -> bool:
    """Whether to walk by csgraph: for a ``large`` graph, or when the process has imported it already."""
    return large or (PREFER_LOADED_CSGRAPH and "scipy.sparse.csgraph" in sys.modules)


def _python(n: int, first: np.ndarray) -> bool:
    return not _csgraph(n + first.size > PYTHON_LIMIT)


def _neighbours(n: int, first: np.ndarray, second: np.ndarray):
    """(indptr, indices) as lists: each node's neighbours, ascending, each once (the canonical adjacency)."""
    first = np.asarray(first, dtype=np.int64)
    second = np.asarray(second, dtype=np.int64)
    key = np.unique(np.concatenate([first * n + second, second * n + first]))
    rows = key // n
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return indptr.tolist(), (key - rows * n).tolist()


def _csgraph_adjacency(n: int, first: np.ndarray, second: np.ndarray):
    import scipy.sparse as sp

    rows = np.concatenate([first, second])
    columns = np.concatenate([second, first])
    return sp.coo_matrix((np.ones(rows.size), (rows, columns)), shape=(n, n)).tocsr()


def breadth_first_order(n: int, first, second, start: int):
    """(order, predecessors) of a breadth-first walk from node ``start`` over the branches ``first[k]``–``second[k]``
    of a graph of ``n`` nodes: the nodes reached, in the order reached (int64), and each node's predecessor
    (int64; :data:`NO_PREDECESSOR` for ``start`` and for nodes not reached) — csgraph's
    ``breadth_first_order(A, start, directed=False)`` on the graph's adjacency A."""
    first, second = np.asarray(first), np.asarray(second)
    if not _python(n, first):
        from scipy.sparse import csgraph

        order, predecessors = csgraph.breadth_first_order(_csgraph_adjacency(n, first, second), start,
                                                          directed=False)
        return order.astype(np.int64), predecessors.astype(np.int64)
    indptr, indices = _neighbours(n, first, second)
    predecessors = [NO_PREDECESSOR] * n
    order = [start]
    for node in order:  # (a list's iterator takes in what is appended meanwhile: the queue)
        for other in indices[indptr[node]:indptr[node + 1]]:
            if predecessors[other] == NO_PREDECESSOR and other != start:
                predecessors[other] = node
                order.append(other)
    return np.array(order, dtype=np.int64), np.array(predecessors, dtype=np.int64)


def depth_first_order(n: int, first, second, start: int) -> np.ndarray:
    """The nodes reached by a depth-first walk from ``start`` in pre-order (int64), each step to the lowest-numbered
    neighbour not yet reached — csgraph's ``depth_first_order(A, start, directed=False)``."""
    first, second = np.asarray(first), np.asarray(second)
    if not _python(n, first):
        from scipy.sparse import csgraph

        order = csgraph.depth_first_order(_csgraph_adjacency(n, first, second), start, directed=False,
                                          return_predecessors=False)
        return order.astype(np.int64)
    indptr, indices = _neighbours(n, first, second)
    reached = bytearray(n)
    reached[start] = 1
    order = [start]
    path = [iter(indices[indptr[start]:indptr[start + 1]])]  # each node's neighbours not looked at yet
    while path:
        for other in path[-1]:
            if not reached[other]:
                reached[other] = 1
                order.append(other)
                path.append(iter(indices[indptr[other]:indptr[other + 1]]))
                break
        else:  # every neighbour reached: back to the node before
            path.pop()
    return np.array(order, dtype=np.int64)


def connected_components(n: int, first, second) -> tuple[int, np.ndarray]:
    """(number of pieces, each node's piece (int32)) of the graph, pieces numbered in the order of their
    lowest-numbered node — csgraph's ``connected_components(A, directed=False)``.

    In numpy up to :data:`TREE_LIMIT` branches: every node starts as its own root; each pass hooks, across every
    branch whose ends have different roots, the larger root onto the smallest root it meets, then follows the
    pointers until each points at its root.  Pointers only ever go to smaller numbers, so the root of a piece ends
    as its lowest-numbered node; each pass at least halves the roots of a piece (a root no one hooks onto and that
    hooks onto no one is met by a hooked root in the next), so O(log n) passes."""
    first = np.asarray(first, dtype=np.int64)
    second = np.asarray(second, dtype=np.int64)
    if _csgraph(first.size > TREE_LIMIT):
        from scipy.sparse import csgraph

        return csgraph.connected_components(_csgraph_adjacency(n, first, second), directed=False)
    root = np.arange(n, dtype=np.int64)
    while True:
        a, b = root[first], root[second]
        apart = a != b
        if not apart.any():
            break
        low, high = np.minimum(a[apart], b[apart]), np.maximum(a[apart], b[apart])
        np.minimum.at(root, high, low)
        while True:  # pointer jumping to the roots
            further = root[root]
            if np.array_equal(further, root):
                break
            root = further
    pieces, labels = np.unique(root, return_inverse=True)
    return int(pieces.size), labels.astype(np.int32)
