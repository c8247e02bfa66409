"""The network's own node index (no networkx on the reading path) against networkx's graph, which it replaces
there: node order, degrees, the ends at each node in networkx's order, tree-ness, the number of loops and the
connected parts, on every bundled netlist and on seeded random multigraphs (loops, parallel and antiparallel
vessels, several parts).  Exact comparisons: both are counts and orders, no arithmetic."""

import dataclasses
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from lineanalog.errors import TopologyError
from lineanalog.io.netlist import read_netlist
from lineanalog.model.boundary import Source
from lineanalog.model.network import Network
from lineanalog.model.profiles import Constant
from lineanalog.model.vessel import Vessel

ROOT = Path(__file__).resolve().parents[2]
BUNDLED = sorted((ROOT / "netlists").rglob("*.toml"))


def _random_network(seed: int) -> Network:
    """Vessels between random nodes of a small set (so loops, parallel vessels and several parts happen), left
    unchecked (the index must describe any graph, not only valid netlists)."""
    rng = np.random.default_rng(seed)
    nodes = [f"n{i}" for i in range(int(rng.integers(2, 12)))]
    vessels = []
    for k in range(int(rng.integers(1, 25))):
        a, b = rng.choice(len(nodes), size=2, replace=False)
        vessels.append(Vessel(name=f"v{k}", proximal=nodes[a], distal=nodes[b], length=0.1,
                              area=Constant(1e-4, 0.1), stiffness=Constant(1e8, 0.1), density=1050.0))
    return Network(vessels=vessels, terminations={}, source=Source(node=vessels[0].proximal, kind="flow"),
                   frequencies=np.array([1.0]), check_on_init=False)


def _networks():
    return [read_netlist(path) for path in BUNDLED] + [_random_network(seed) for seed in range(60)]


def _graph_of(network):
    """The vessels as edges, then the nodes only lumped elements reach (as Network.graph has them)."""
    graph = nx.MultiDiGraph()
    for vessel in network.vessels:
        graph.add_edge(vessel.proximal, vessel.distal, key=vessel.name, vessel=vessel)
    graph.add_nodes_from(n for e in network.elements for n in e.nodes if n != "ground")
    return graph


def _joined(graph, network):
    """The graph with the elements between nodes as edges too: what tree-ness and the parts count."""
    joined = nx.MultiDiGraph(graph)
    joined.add_edges_from((*e.nodes, f"element {e.name}") for e in network.between_elements)
    return joined


@pytest.mark.parametrize("network", _networks(), ids=lambda n: n.origin if n.origin != "<network>" else "random")
def test_the_index_answers_as_networkx_does(network):
    graph = _graph_of(network)
    assert network._graph is None  # nothing below may build it
    assert network.nodes == list(graph.nodes)
    assert [network.degree(node) for node in graph.nodes] == [graph.degree(node) for node in graph.nodes]
    for node in graph.nodes:
        ends = [(d["vessel"].name, "distal") for _, _, d in graph.in_edges(node, data=True)]
        ends += [(d["vessel"].name, "proximal") for _, _, d in graph.out_edges(node, data=True)]
        assert [(v.name, end) for v, end in network.vessels_at(node)] == ends
    joined = _joined(graph, network)
    undirected = nx.Graph(joined)
    assert network.is_tree() == (joined.number_of_edges() == undirected.number_of_edges() and nx.is_tree(undirected))
    parts = sorted(sorted(part) for part in nx.weakly_connected_components(joined))
    assert sorted(sorted(part) for part in network._components()) == parts
    assert network._graph is None
    # loops() builds the graph (networkx's cycle basis, of the vessels); the elements close the loops it leaves out
    assert network.loop_count() == len(network.loops()) + (
        joined.number_of_edges() - graph.number_of_edges()
        - (nx.number_weakly_connected_components(graph) - nx.number_weakly_connected_components(joined)))
    assert network._graph is not None and network.nodes == list(graph.nodes)


def test_vessel_index_is_the_position_in_the_list():
    network = read_netlist(ROOT / "netlists/literature/stergiopulos1992/stergiopulos1992-55.toml")
    assert [network.vessel_index(name) for name in network.vessel_names] == list(range(len(network.vessels)))
    with pytest.raises(KeyError, match="no vessel named"):
        network.vessel_index("no such vessel")


def _networkx_path(network, node):
    """The path as networkx finds it (what Network.path_segments returned before its tree walk): the shortest path
    in the simple graph, each step's vessel the first of its name-sorted parallel vessels."""
    undirected = nx.MultiGraph()
    undirected.add_nodes_from(network.nodes)
    undirected.add_edges_from((v.proximal, v.distal, v.name) for v in network.vessels)
    nodes = nx.shortest_path(nx.Graph(undirected), network.source.node, node)
    steps = [sorted(undirected.get_edge_data(a, b))[0] for a, b in zip(nodes, nodes[1:])]
    return [(name, network.vessel(name).proximal == a) for name, a in zip(steps, nodes)]


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_paths_are_networkx_paths_trees_walked_without_it(path):
    # a tree has one path between two nodes, so the walk from the source and networkx's search agree exactly
    # (names and orientations, no arithmetic); networks with loops or elements still take networkx
    network = read_netlist(path)
    walked = network.is_tree() and not network.elements
    for node in network.nodes:
        got = [(vessel.name, along) for vessel, along in network.path_segments(node)]
        assert (network._graph is None) == walked  # the walk builds no graph; loops and elements search one
        if not network.elements:  # (elements are steps of a path the helper's graph does not have)
            assert got == _networkx_path(network, node)
    with pytest.raises(nx.NodeNotFound):  # a node not in the network: networkx's own error, as before
        network.path_segments("no such node")


def test_a_repeated_vessel_name_is_refused_naming_the_first_repeat():
    network = read_netlist(ROOT / "netlists/basic/trifurcation.toml")
    a, b, c, d = network.vessels
    for vessels, repeated in (([a, b, dataclasses.replace(c, name=b.name), d], b.name),
                              ([a, b, c, dataclasses.replace(d, name=a.name)], a.name)):
        with pytest.raises(TopologyError, match=f"vessel '{repeated}'.*used twice"):
            dataclasses.replace(network, vessels=vessels, check_on_init=False)
