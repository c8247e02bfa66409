"""The arterial network: vessels as edges of a graph between named nodes, with node roles.

Topology lives here and only here; the numerics (:mod:`lineanalog.circuit.cells`, :mod:`lineanalog.frequency.solver`)
see integer arrays.  Node roles: the *source* node (where the source acts), *terminals* (end nodes with a termination),
*junctions* (three or more vessel ends), and *internal* nodes (two ends: a change of vessel).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from lineanalog.errors import TopologyError
from lineanalog.model.boundary import Matched, Source
from lineanalog.model.elements import GROUND
from lineanalog.model.vessel import Vessel

__all__ = ["Network", "Discretisation", "CELL_SHAPES"]

CELL_SHAPES = ("T", "pi", "gamma", "exact")
"""Symmetric T (Z/2 – Y – Z/2) and pi (Y/2 – Z – Y/2), second order; the Γ (L) cell of the hardware analogues
(Z then Y), first order; and the exact uniform-line two-port of each cell's mean line."""


MAX_CELLS_PER_VESSEL = 10**6
"""The most cells a vessel may have: a netlist's fixed count above it is refused when read, and a rule asking for
more (the tolerance, a cell length, cells per wavelength) when the circuit is planned, naming the vessel."""

MAX_FREQUENCIES = 10**7
"""The most analysis frequencies a netlist may ask for (a list, a count or a step)."""


@dataclass(frozen=True)
class Discretisation:
    """How vessels become cells.

    One rule decides the cell count of a vessel, the first of these that is set (so a fixed count given beside the
    default tolerance wins):

    ``cells``
        A fixed count (the hardware analogues; never changed).
    ``cell_length``
        A target cell length (m).
    ``cells_per_wavelength``
        At the highest analysis frequency, the number of wavelengths being ∫ f_max / c ds.
    ``tolerance`` (the default, 1e-3)
        The relative error of the vessel's propagation against the continuous line at the highest analysis
        frequency, over its whole length: the count comes from the cell shape's error law
        (:func:`lineanalog.circuit.cells.cells_for_tolerance`), so a long vessel gets more cells per wavelength
        than a short one.

    A vessel always gets at least ``min_cells``.
    """

    shape: str = "T"
    tolerance: float | None = 1e-3
    cells_per_wavelength: float | None = None
    cells: int | None = None
    cell_length: float | None = None
    min_cells: int = 1

    RULES = ("cells", "cell_length", "cells_per_wavelength", "tolerance")

    @property
    def rule(self) -> str:
        """The name of the rule in force: the first of :data:`RULES` that is set."""
        for name in self.RULES:
            if getattr(self, name) is not None:
                return name
        raise ValueError("a discretisation needs one of " + ", ".join(self.RULES))

    def cells_for(self, vessel: Vessel, f_max: float, law=None) -> int:
        """Number of cells for ``vessel``, after its own overrides.

        ``law(vessel, f_max, rule)`` gives the count of the ``tolerance`` rule (the circuit layer's error laws); without
        it the tolerance rule is refused here, since the model layer does not know the cells' error.
        """
        rule = self.for_vessel(vessel)
        if rule.cells is not None:
            return int(rule.cells)
        if rule.cell_length is not None:
            return max(rule.min_cells, int(np.ceil(vessel.length / rule.cell_length - 1e-9)))
        if rule.cells_per_wavelength is not None:
            wavelengths = vessel.wavelengths(f_max)
            return max(rule.min_cells, int(np.ceil(rule.cells_per_wavelength * wavelengths - 1e-9)))
        if law is None:
            raise ValueError("the tolerance rule needs the cells' error law (lineanalog.circuit.cells)")
        return max(rule.min_cells, int(law(vessel, f_max, rule)))

    def for_vessel(self, vessel: Vessel) -> Discretisation:
        """The rule with ``vessel.discretisation`` overrides applied (a given rule replaces the others)."""
        if not vessel.discretisation:
            return self  # (most vessels: no copy of an empty dict)
        override = dict(vessel.discretisation)
        if any(k in override for k in self.RULES):
            base = replace(self, **{name: None for name in self.RULES})
        else:
            base = self
        return replace(base, **override)


REPR_ROWS = 8
"""Rows of a table in a notebook's summary (``_repr_html_``) before "… and N more"."""


def summary_html(heading: str, subheading: str, facts, table=None) -> str:
    """The HTML of a notebook summary (``_repr_html_`` of Network, Circuit and Solution): a heading, a two-column
    table of ``facts`` ((name, value) pairs) and optionally a table ``(header, rows)``; every text escaped, so a
    name from a netlist is shown, never read as markup.

    >>> summary_html("Network <b>", "x.toml", [("vessels", 3)])[:61]
    '<div><strong>Network &lt;b&gt;</strong> <small>x.toml</small>'
    """
    from html import escape

    def cells(values, tag="td"):
        return "".join(f'<{tag} style="text-align:left">{escape(str(v))}</{tag}>' for v in values)

    parts = [f"<div><strong>{escape(str(heading))}</strong> <small>{escape(str(subheading))}</small>",
             "<table>" + "".join(f"<tr>{cells([k], 'th')}{cells([v])}</tr>" for k, v in facts) + "</table>"]
    if table is not None:
        header, rows = table
        parts.append(f"<table><tr>{cells(header, 'th')}</tr>" + "".join(f"<tr>{cells(r)}</tr>" for r in rows)
                     + "</table>")
    return "".join(parts) + "</div>"


@dataclass
class Network:
    """An arterial network ready to be discretised and solved.

    Parameters
    ----------
    vessels : list of Vessel
        In netlist order; names unique.
    terminations : dict
        End node name → :class:`~lineanalog.model.boundary.Termination`.
    source : Source
        The driving source.
    frequencies : numpy.ndarray
        The analysis frequencies in Hz (the default of :func:`lineanalog.solve`).
    discretisation : Discretisation
        The cell rule.
    density, viscosity : float
        Blood properties (SI).
    title, description, references : str
        Metadata from the netlist.
    origin : str
        File name the network came from (for messages).
    unit_system : str
        The netlist's unit system (``"SI"`` or ``"CGS"``): the default units of reports and files.
    sites : dict
        Named measurement sites (the netlist's ``[sites]``): label → (vessel name, s in m from the vessel's
        proximal end).  Empty by default; the root (the source node) is implicit and never listed.
    elements : list of Element
        Lumped elements (the netlist's ``[[element]]``, :mod:`lineanalog.model.elements`) between two nodes or a
        node and ground.  A node that only elements join comes after the vessels' nodes in :attr:`nodes`.
    """

    vessels: list
    terminations: dict
    source: Source
    frequencies: np.ndarray
    discretisation: Discretisation = field(default_factory=Discretisation)
    density: float = 1050.0
    viscosity: float = 0.0
    title: str = ""
    description: str = ""
    references: list = field(default_factory=list)
    origin: str = "<network>"
    unit_system: str = "SI"
    check_on_init: bool = True
    sites: dict = field(default_factory=dict)
    elements: list = field(default_factory=list)

    def __repr__(self) -> str:
        # a summary: the dataclass's own repr lists every profile of every vessel (60,000 characters for the
        # 55-artery tree)
        name = f"'{self.title}'" if self.title else "(untitled)"
        return (f"<Network {name} from {self.origin}: {len(self.vessels)} vessels, {len(self.nodes)} nodes, "
                f"{len(self.terminations)} terminations, "
                + (f"{len(self.elements)} elements, " if self.elements else "")
                + f"{self.source.kind} source at '{self.source.node}'>")

    def plot(self, ax=None, **options):
        """Draw the network as a schematic and return the figure (:func:`lineanalog.plotting.tree.network_figure`).

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw into it; default a new figure (no pyplot, no backend switch).
        **options
            ``values``, ``value_label``, ``to_scale``, ``cmap``, ``title`` as for ``network_figure``.

        Examples
        --------
        >>> import lineanalog
        >>> figure = lineanalog.examples.load("bifurcation").plot(to_scale=False)
        >>> len(figure.axes[0].texts) >= 3  # a label per vessel
        True
        """
        # at call time only, as pandas' DataFrame.plot reaches its plotting backend: the one import from the model
        # to a later layer, declared in tests/test_layers.py (CALL_TIME_IMPORTS)
        from lineanalog.plotting.tree import network_figure

        return network_figure(self, ax=ax, **options)

    def _repr_html_(self) -> str:
        # a notebook's summary: the counts, then the first vessels; every netlist text escaped
        f = self.frequencies
        band = f"{f.size} ({f.min():g}–{f.max():g} Hz)" if f.size else "none"
        kinds: dict = {}
        for termination in self.terminations.values():
            kinds[termination.kind] = kinds.get(termination.kind, 0) + 1
        rows = [("vessels", len(self.vessels)), ("nodes", len(self.nodes)),
                ("terminations", ", ".join(f"{n} {k}" for k, n in kinds.items()) or "none"),
                ("source", f"{self.source.kind} at '{self.source.node}'"), ("frequencies", band),
                ("units", self.unit_system), ("sites", ", ".join(self.sites) or "none")]
        shown = self.vessels[:REPR_ROWS]
        vessels = [(v.name, f"{v.proximal} → {v.distal}", f"{100 * v.length:.4g} cm") for v in shown]
        if len(self.vessels) > len(shown):
            vessels.append((f"… and {len(self.vessels) - len(shown)} more", "", ""))
        return summary_html(f"Network {self.title or '(untitled)'}", self.origin, rows,
                            (("vessel", "from → to", "length"), vessels))

    def __post_init__(self):
        self.frequencies = np.asarray(self.frequencies, dtype=float)
        self._by_name = {vessel.name: vessel for vessel in self.vessels}
        if len(self._by_name) < len(self.vessels):  # a name used twice: the first vessel that repeats one
            seen = set()
            for vessel in self.vessels:
                if vessel.name in seen:
                    raise TopologyError("vessel name used twice; names must be unique", source=self.origin,
                                        where=f"vessel '{vessel.name}'", field="name")
                seen.add(vessel.name)
        # the nodes in order of first mention (proximal, then distal, vessel by vessel: networkx's order) and each
        # node's vessel ends; networkx (a fifth of a second to import) only when the graph itself is asked for
        ends: dict = {}
        for vessel in self.vessels:
            ends.setdefault(vessel.proximal, []).append((vessel, "proximal"))
            ends.setdefault(vessel.distal, []).append((vessel, "distal"))
        self._ends = ends
        # nodes that only elements join, in order of first mention, after the vessels' nodes
        self.elements = list(self.elements)
        extra: dict = {}
        for element in self.elements:
            for node in element.nodes:
                if node != GROUND and node not in ends:
                    extra[node] = None
        self._element_nodes = list(extra)
        self._graph = None
        if self.check_on_init:
            self.check()

    @property
    def graph(self):
        """The vessels as a networkx ``MultiDiGraph`` (proximal → distal, keyed by vessel name, edge data
        ``vessel``), built on first use."""
        if self._graph is None:
            import networkx as nx

            graph = nx.MultiDiGraph()
            for vessel in self.vessels:
                graph.add_edge(vessel.proximal, vessel.distal, key=vessel.name, vessel=vessel)
            graph.add_nodes_from(self._element_nodes)  # (the elements themselves are no edges of it)
            self._graph = graph
        return self._graph

    # --- access -----------------------------------------------------------------------------------------------
    def vessel(self, name: str) -> Vessel:
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"no vessel named {name!r}; vessels are: {', '.join(self._by_name)}") from None

    @property
    def vessel_names(self) -> list:
        return [v.name for v in self.vessels]

    def vessel_index(self, name: str) -> int:
        """The position of vessel ``name`` in :attr:`vessels` (``vessel_names.index(name)`` without the scan: a
        look-up per terminal or vessel that scanned all vessels made reading a 10,000-vessel tree quadratic)."""
        index = self.__dict__.get("_index")
        if index is None or len(index) != len(self.vessels):
            index = self.__dict__["_index"] = {vessel.name: i for i, vessel in enumerate(self.vessels)}
        try:
            return index[name]
        except KeyError:
            raise KeyError(f"no vessel named {name!r}; vessels are: {', '.join(self._by_name)}") from None

    @property
    def nodes(self) -> list:
        """Every node: the vessels' (in order of first mention), then those only elements join."""
        return list(self.graph.nodes) if self._graph is not None else list(self._ends) + self._element_nodes

    @property
    def between_elements(self) -> list:
        """The elements joining two nodes (not to ground): branches of the circuit beside the vessels' cells."""
        return [element for element in self.elements if not element.to_ground]

    def load_elements(self, node) -> list:
        """The lumped elements that load ``node`` alone: those that elements join to it through nodes no vessel
        reaches (and so to ground, or to terminations there); [] when they reach another vessel's node (then they
        are part of the network beyond, not a load of this node)."""
        if not self.elements:
            return []
        reached, frontier, chosen = {node}, [node], []
        while frontier:
            here = frontier.pop()
            for element in self.elements_at(here):
                if element in chosen:
                    continue
                chosen.append(element)
                for other in element.nodes:
                    if other == GROUND or other in reached:
                        continue
                    if other in self._ends:
                        return []
                    reached.add(other)
                    frontier.append(other)
        return chosen

    def elements_at(self, node) -> list:
        """The elements with a terminal at ``node``."""
        return [element for element in self.elements if node in element.nodes]

    def degree(self, node) -> int:
        if self._graph is not None:
            return self.graph.degree(node)
        return len(self._ends.get(node, ()))

    @property
    def junctions(self) -> list:
        """Nodes where three or more vessel ends meet."""
        return [n for n in self.nodes if self.degree(n) >= 3]

    @property
    def terminal_nodes(self) -> list:
        return list(self.terminations)

    def is_tree(self) -> bool:
        """True when the undirected vessel graph has no loop (found once per graph: every solve asks); elements
        between two nodes count as edges."""
        if self.elements:
            return self.loop_count() == 0 and len(self._components()) == 1
        if self._graph is not None:  # the graph handed out may have been rewired in place: it is the network then
            key = (id(self._graph), tuple(self._graph.edges()))  # the edges themselves: a rewired vessel changes it
            if getattr(self, "_tree_key", None) != key:
                import networkx as nx

                undirected = nx.Graph(self._graph)
                self._is_tree = (self._graph.number_of_edges() == undirected.number_of_edges()
                                 and nx.is_tree(undirected))
                self._tree_key = key
            return self._is_tree
        if getattr(self, "_tree_key", None) != "vessels":
            # a connected graph of N nodes is a tree exactly when it has N - 1 edges (parallel vessels and loops
            # included, each an edge of the multigraph)
            self._is_tree = len(self.vessels) == len(self._ends) - 1 and len(self._components()) == 1
            self._tree_key = "vessels"
        return self._is_tree

    def _components(self) -> list:
        """The connected node sets of the undirected vessel graph, the one with the first node first (union by
        vessel, path halving): linear in vessels, no networkx."""
        index = {node: i for i, node in enumerate(list(self._ends) + self._element_nodes)}
        parent = list(range(len(index)))
        pairs = [(vessel.proximal, vessel.distal) for vessel in self.vessels]
        pairs += [element.nodes for element in self.between_elements]
        # (the root walks written out: a call per walk had been half of the network's checks)
        for u, v in pairs:
            a = index[u]
            while parent[a] != a:
                parent[a] = a = parent[parent[a]]
            b = index[v]
            while parent[b] != b:
                parent[b] = b = parent[parent[b]]
            if a < b:  # every root is the smallest index of its set
                parent[b] = a
            elif b < a:
                parent[a] = b
        if sum(1 for i, up in enumerate(parent) if up == i) == 1:  # connected (every check of a good network)
            return [set(index)]
        groups: dict = {}
        for node, i in index.items():
            while parent[i] != i:
                parent[i] = i = parent[parent[i]]
            groups.setdefault(i, set()).add(node)
        return list(groups.values())

    def loop_count(self) -> int:
        """The number of independent loops, ``len(self.loops())``: vessels − nodes + connected parts (the cyclomatic
        number of the undirected multigraph), without forming the loops; elements between two nodes count as
        edges."""
        edges = len(self.vessels) + len(self.between_elements)
        return edges - len(self._ends) - len(self._element_nodes) + len(self._components())

    def loops(self) -> list:
        """Independent loops of the vessels, each as a list of vessel names (a cycle basis of the undirected
        multigraph; loops that elements close are counted by :meth:`loop_count`, not listed here)."""
        import networkx as nx

        basis = []
        undirected = _undirected(self.graph)
        for cycle in nx.cycle_basis(nx.Graph(undirected)):
            names = []
            for a, b in zip(cycle, cycle[1:] + cycle[:1]):
                names.append(sorted(undirected.get_edge_data(a, b))[0])
            basis.append(names)
        for a, b in {(a, b) for a, b, _ in undirected.edges(keys=True)}:
            parallel = sorted(undirected.get_edge_data(a, b))
            for extra in parallel[1:]:
                basis.append([parallel[0], extra])
        return basis

    def vessels_at(self, node) -> list:
        """Vessels with an end at ``node``, as (vessel, end) with end ``"proximal"`` or ``"distal"``."""
        if self._graph is not None:
            ends = [(d["vessel"], "distal") for _, _, d in self.graph.in_edges(node, data=True)]
            ends += [(d["vessel"], "proximal") for _, _, d in self.graph.out_edges(node, data=True)]
            return ends
        # networkx's order: distal ends first, then proximal, each grouped by the node at the other end in the
        # order that node first joined this one (vessel order within a group)
        ends = []
        for end, other in (("distal", "proximal"), ("proximal", "distal")):
            groups: dict = {}
            for vessel, e in self._ends.get(node, ()):
                if e == end:
                    groups.setdefault(getattr(vessel, other), []).append((vessel, e))
            ends += [pair for group in groups.values() for pair in group]
        return ends

    def path_to(self, node) -> list:
        """Vessel names on the path from the source node to ``node`` (the shortest, counted in vessels)."""
        return [vessel.name for vessel, _ in self.path_segments(node)]

    def path_segments(self, node) -> list:
        """The path from the source node to ``node`` as (vessel, along) pairs; ``along`` is False where the path
        runs against the vessel's proximal → distal orientation.  Lumped elements between nodes carry a path where
        no vessels do (a node only elements reach has one); they are steps of it without a vessel, left out of the
        pairs, and a path along vessels is always preferred to one through an element."""
        if self._graph is None and not self.elements and self.is_tree():  # one path: no search, no networkx
            steps = self._tree_steps()
            if node in steps:
                segments = []
                while steps[node] is not None:
                    vessel, node = steps[node]
                    segments.append((vessel, vessel.proximal == node))
                return segments[::-1]
        import networkx as nx

        undirected, simple = self._path_graphs()
        if self.elements:
            nodes = nx.shortest_path(simple, self.source.node, node, weight="steps")
        else:
            nodes = nx.shortest_path(simple, self.source.node, node)
        segments = []
        for a, b in zip(nodes, nodes[1:]):
            data = undirected.get_edge_data(a, b)
            if not data:  # an element's step
                continue
            vessel = self.vessel(sorted(data)[0])
            segments.append((vessel, vessel.proximal == a))
        return segments

    def _tree_steps(self) -> dict:
        """Node -> (the vessel into it from the source's side, the node at its other end), None at the source: the
        tree's paths from one walk of its vessels (the network must be a tree of vessels alone)."""
        if getattr(self, "_steps", None) is None:  # the vessels do not change: walked once
            steps, front = {self.source.node: None}, [self.source.node]
            while front:
                here = front.pop()
                for vessel, end in self._ends.get(here, ()):
                    there = vessel.distal if end == "proximal" else vessel.proximal
                    if there not in steps:
                        steps[there] = (vessel, here)
                        front.append(there)
            self._steps = steps
        return self._steps

    def _path_graphs(self):
        """(the undirected vessel multigraph, its simple graph with the elements' steps) that
        :meth:`path_segments` searches, built once per graph: a figure asks for the path to every terminal, and
        building them per path was most of that figure's own time.  Kept by the graph's edges, as :meth:`is_tree`
        is (the graph handed out may be rewired in place)."""
        import networkx as nx

        graph = self.graph
        key = (id(graph), tuple(graph.edges(keys=True)), tuple(tuple(e.nodes) for e in self.between_elements))
        if getattr(self, "_paths_key", None) != key:
            undirected = _undirected(graph)
            simple = nx.Graph(undirected)
            if self.elements:  # an element's step counts as more than all the vessels: any vessel path is preferred
                nx.set_edge_attributes(simple, 1, "steps")
                simple.add_edges_from((*e.nodes, {"steps": len(self.vessels) + 1}) for e in self.between_elements
                                      if not simple.has_edge(*e.nodes))
            self._path_graphs_cached = (undirected, simple)
            self._paths_key = key
        return self._path_graphs_cached

    def total_compliance(self) -> float:
        """Sum of the vessels' ∫ ds/E plus terminal Windkessel compliances, m³/Pa."""
        total = sum(float(v.compliance()[0]) for v in self.vessels)
        total += sum(getattr(t, "compliance", 0.0) for t in self.terminations.values())
        total += sum(element.compliance for element in self.elements)
        return total

    def with_frequencies(self, frequencies) -> Network:
        return replace(self, frequencies=np.asarray(frequencies, dtype=float), check_on_init=False)

    # --- editing: each returns a new network, checked again; this one is unchanged (lineanalog.model.edit) ----------
    def with_vessel(self, name: str, /, **changes) -> Network:
        """A copy with fields of vessel ``name`` changed.

        Parameters
        ----------
        name : str
            The vessel.
        **changes
            Any of :data:`lineanalog.model.edit.VESSEL_FIELDS`: ``proximal``, ``distal``, ``length``, ``area`` or
            ``radius``, ``stiffness`` or ``wave_speed`` or ``young_modulus``/``thickness``/``wall_law``, ``viscous``,
            ``wall``, ``wall_parameters``, ``discretisation``, ``description``.  A value is a number (SI), a quantity
            string (``"40 cm"``), a :class:`~lineanalog.model.profiles.Profile`, or a callable receiving the old
            value (the old profile: ``stiffness=lambda e: 1.5 * e``).

        Returns
        -------
        Network

        Notes
        -----
        The vessel is edited through the inputs its netlist gave (:mod:`lineanalog.model.inputs`), and A0 and E are
        derived again by the netlist's formulas: a new radius keeps a given wave speed (E = rho c² / A0 follows), a
        new stiffness replaces a wave speed.  ``length`` is applied first and stretches every profile (the value at
        each fraction of the length kept); the sites on the vessel keep their fraction too.  Each profile must stay
        positive, as in a netlist.

        Examples
        --------
        >>> import lineanalog
        >>> net = lineanalog.examples.load("bifurcation")
        >>> stiffer = net.with_vessel("parent", stiffness=lambda e: 1.5 * e, length="20 cm")
        >>> round(float(stiffer.vessel("parent").wave_speed(0.1) / net.vessel("parent").wave_speed(0.1)) ** 2, 12)
        1.5
        >>> stiffer.vessel("parent").length, net.vessel("parent").length
        (0.2, 0.15)
        """
        from lineanalog.model import edit

        self.vessel(name)
        return edit.with_vessels(self, [name], changes)

    def with_vessels(self, selector, **changes) -> Network:
        """A copy with the same ``changes`` (as :meth:`with_vessel`) applied to several vessels.

        Parameters
        ----------
        selector : str, iterable of str, or callable
            Vessel names, or a predicate ``selector(vessel) -> bool``.
        **changes
            As :meth:`with_vessel`; a callable is applied to each vessel's own old value.

        Returns
        -------
        Network
        """
        from lineanalog.model import edit

        return edit.with_vessels(self, selector, changes)

    def with_blood(self, density=None, viscosity=None) -> Network:
        """A copy with another blood density and/or viscosity (SI numbers or quantity strings such as ``"3.5 cP"``),
        in every vessel too.  Vessels given by their wave speed or wall keep it, and E = rho c² / A0 follows the new
        density, as a netlist with the new ``[blood]`` would have it; vessels given by their stiffness keep E."""
        from lineanalog.model import edit

        return edit.with_blood(self, density, viscosity)

    def renamed_vessel(self, old: str, new: str) -> Network:
        """A copy with vessel ``old`` named ``new`` (the sites on it follow)."""
        from lineanalog.model import edit

        return edit.renamed_vessel(self, old, new)

    def renamed_node(self, old: str, new: str) -> Network:
        """A copy with node ``old`` named ``new`` (vessel ends, its termination and the source follow)."""
        from lineanalog.model import edit

        return edit.renamed_node(self, old, new)

    def with_termination(self, node: str, termination) -> Network:
        """A copy with end node ``node`` terminated by ``termination``: a
        :class:`~lineanalog.model.boundary.Termination` (``Windkessel(r1, r2, compliance)`` …, SI) or ``"matched"``,
        ``"open"``, ``"closed"``."""
        from lineanalog.model import edit

        return edit.with_termination(self, node, termination)

    def without_subtree(self, node: str, termination) -> Network:
        """A copy without everything beyond ``node`` seen from the source (the vessels, nodes, terminations and
        sites that the source reaches only through it), ``node`` terminated by ``termination`` (as
        :meth:`with_termination`).  Refused at the source node, at a terminal (nothing beyond it) and on a loop."""
        from lineanalog.model import edit

        return edit.without_subtree(self, node, termination)

    def grafted(self, node: str, other: Network, at: str | None = None, prefix: str = "") -> Network:
        """A copy with network ``other`` joined at terminal ``node`` (its termination goes).

        Parameters
        ----------
        node : str
            A terminal node of this network.
        other : Network
            The network grafted on; its blood must be this network's.
        at : str, optional
            The node of ``other`` that becomes ``node``; default its source node.  Its source, frequencies,
            discretisation rule and metadata are dropped; its vessels (with their own overrides), terminations and
            sites come along.
        prefix : str
            Put before the names of ``other``'s vessels, nodes and sites (a name in both networks is refused).

        Returns
        -------
        Network
        """
        from lineanalog.model import edit

        return edit.grafted(self, node, other, at=at, prefix=prefix)

    # --- views and writing ----------------------------------------------------------------------------------------
    @property
    def tables(self):
        """The vessels, nodes and terminations as pandas DataFrames, SI, units in ``df.attrs["units"]`` (a
        :class:`~lineanalog.model.tables.NetworkTables`; pandas is imported when a table is asked for)."""
        from lineanalog.model.tables import NetworkTables

        return NetworkTables(self)

    def to_document(self) -> dict:
        """The netlist document of this network (:func:`lineanalog.model.document.network_document`): what
        :func:`lineanalog.parse_document` reads back to the same network."""
        from lineanalog.model.document import network_document

        return network_document(self)

    def to_toml(self, header: str | None = None) -> str:
        """This network as netlist text (TOML), every value in SI with its unit, floats exact: parsing it gives the
        same vessels, terminations, source and sites (:func:`lineanalog.model.document.network_document`).
        ``header`` becomes leading comment lines.  Write a file with :func:`lineanalog.io.netlist.write_netlist`."""
        from lineanalog.model.document import dump_netlist, network_document

        return dump_netlist(network_document(self), header)

    # --- checks -----------------------------------------------------------------------------------------------
    def check(self) -> None:
        """Raise :class:`~lineanalog.errors.TopologyError` for the first topology problem found.

        Checks: no node name contains '@' (reserved for internal nodes); no vessel joins a node to itself; the
        source and every termination name a node of the graph; the lumped elements' own checks (unique names, two
        distinct terminals not both ground, no node that one element alone mentions); a matched termination only at
        an end node (one vessel end), a matched source impedance only where vessels leave; every end node except
        the source is terminated or loaded by an element; the graph (vessels and elements) is connected (so every
        node is reachable from the source); every named site lies on a vessel of the network, within its length.
        """
        where_src = f"source at node '{self.source.node}'"
        for vessel in self.vessels:
            for end in (("proximal", "distal") if "@" in vessel.proximal or "@" in vessel.distal else ()):
                if "@" in getattr(vessel, end):  # the circuit names its internal nodes "vessel@position"
                    raise TopologyError(f"node name '{getattr(vessel, end)}' contains '@', which is reserved for the "
                                        "circuit's internal nodes (vessel@position)", source=self.origin,
                                        where=f"vessel '{vessel.name}'", field=end)
            if vessel.proximal == vessel.distal:
                raise TopologyError(f"proximal and distal node are both '{vessel.proximal}'", source=self.origin,
                                    where=f"vessel '{vessel.name}'", field="distal")
        nodes = self.nodes
        if self.source.node not in self._ends and self.source.node not in self._element_nodes:
            raise TopologyError(f"unknown node '{self.source.node}'; nodes are: {_listing(nodes)}",
                                source=self.origin, where=where_src, field="node")
        self._check_elements()
        if isinstance(self.source.impedance, str) and not self.degree(self.source.node):
            raise TopologyError(f"a matched source impedance is the characteristic impedance of the vessels leaving "
                                f"the source node, but no vessel ends at node '{self.source.node}'; give the "
                                "impedance as a number", source=self.origin, where=where_src, field="impedance")
        for node in self.terminations:
            if node not in self._ends and node not in self._element_nodes:
                raise TopologyError(f"unknown node; nodes are: {_listing(nodes)}", source=self.origin,
                                    where=f"termination at node '{node}'", field="node")
            if isinstance(self.terminations[node], Matched) and self.degree(node) != 1:
                raise TopologyError(f"a matched termination is the characteristic impedance of the one vessel "
                                    f"ending at its node, but node '{node}' joins {self.degree(node)} vessel ends",
                                    source=self.origin, where=f"termination at node '{node}'", field="kind")
            if node == self.source.node:
                raise TopologyError("the source node cannot also be terminated; give the source an impedance "
                                    "instead", source=self.origin, where=f"termination at node '{node}'",
                                    field="node")
        loaded = {element.node for element in self.elements if element.to_ground}
        # the end nodes (degree 1): read off the vessel ends where the graph has not been handed out (a call of
        # degree() per node had been a fifth of the checks), else the graph's degrees (it may have been rewired)
        ends = ([node for node, at in self._ends.items() if len(at) == 1] if self._graph is None
                else [node for node in nodes if self.degree(node) == 1])
        for node in ends:
            if (node != self.source.node and node not in self.terminations
                    and node not in loaded and not self.elements_at(node)):
                vessel, end = self.vessels_at(node)[0]
                raise TopologyError(f"end node '{node}' ({end} end of vessel '{vessel.name}') has no termination; "
                                    "add one (matched, open, closed, resistance, windkessel, impedance)",
                                    source=self.origin, where=f"node '{node}'")
        components = self._components()
        if len(components) > 1:
            main = next(c for c in components if self.source.node in c)
            stray = sorted(set().union(*[c for c in components if c is not main]))
            strays = set(stray)
            stray_vessels = sorted({v.name for v in self.vessels if v.proximal in strays})
            stray_elements = sorted({e.name for e in self.elements if set(e.nodes) & strays})
            joined = f"vessels {_listing(stray_vessels)}" + (f", elements {_listing(stray_elements)}"
                                                             if stray_elements else "")
            raise TopologyError(f"part of the network is not connected to the source node '{self.source.node}': "
                                f"nodes {_listing(stray)} ({joined})",
                                source=self.origin, where="network")
        for label, (name, s) in self.sites.items():
            if name not in self._by_name:
                raise TopologyError(f"unknown vessel '{name}'", source=self.origin, where=f"site '{label}'",
                                    field="vessel")
            if not 0.0 <= s <= self._by_name[name].length:
                raise TopologyError(f"s = {s:g} m is outside vessel '{name}' (0 to {self._by_name[name].length:g} m)",
                                    source=self.origin, where=f"site '{label}'", field="s")

    def _check_elements(self) -> None:
        """The elements' own checks: unique names, two distinct terminals, not both ground, node names without
        '@' and not a vessel node named 'ground', and no node that a single element alone mentions (a dangling
        terminal carries no flow, and is almost always a misspelt node)."""
        if not self.elements:
            return
        if GROUND in self._ends:
            vessel, end = self.vessels_at(GROUND)[0]
            raise TopologyError(f"node name '{GROUND}' is reserved for the reference pressure when the network has "
                                "[[element]] entries; rename the node", source=self.origin,
                                where=f"vessel '{vessel.name}'", field=end)
        seen = set()
        mentions: dict = {}
        for element in self.elements:
            where = f"element '{element.name}'"
            if element.name in seen:
                raise TopologyError("element name used twice; names must be unique", source=self.origin,
                                    where=where, field="name")
            seen.add(element.name)
            a, b = element.nodes
            if a == b == GROUND:
                raise TopologyError("both terminals are ground; an element joins a node to another node or to "
                                    "ground", source=self.origin, where=where, field="nodes")
            if a == b:
                raise TopologyError(f"both terminals are node '{a}'; an element joins two different nodes",
                                    source=self.origin, where=where, field="nodes")
            for node in element.nodes:
                if "@" in node:
                    raise TopologyError(f"node name '{node}' contains '@', which is reserved for the circuit's "
                                        "internal nodes (vessel@position)", source=self.origin, where=where,
                                        field="nodes")
                if node != GROUND:
                    mentions.setdefault(node, []).append(element.name)
        named = set(self._ends) | {self.source.node} | set(self.terminations)
        for node in self._element_nodes:
            if len(mentions[node]) == 1 and node not in named:
                raise TopologyError(f"unknown node '{node}': no vessel ends there and no other element, "
                                    f"termination or source joins it; nodes are: {_listing(self.nodes)}",
                                    source=self.origin, where=f"element '{mentions[node][0]}'", field="nodes")

    def summary(self) -> dict:
        """Counts and totals for ``lineanalog check``."""
        return {
            "vessels": len(self.vessels),
            "nodes": len(self.nodes),
            "junctions": self.junctions,
            "terminals": self.terminal_nodes,
            "loops": self.loop_count(),
            "elements": len(self.elements),
            "total_length_m": sum(v.length for v in self.vessels),
            "total_compliance_m3_per_Pa": self.total_compliance(),
        }


def _undirected(graph):
    """The vessel graph as an undirected networkx ``MultiGraph``, one edge per vessel.  ``nx.MultiGraph(graph)``
    of the directed graph merges two vessels that run between the same nodes in opposite directions (it reads each
    pair of nodes once), and a loop of two such vessels went uncounted."""
    import networkx as nx

    undirected = nx.MultiGraph()
    undirected.add_nodes_from(graph.nodes)
    undirected.add_edges_from(graph.edges(keys=True))
    return undirected


def _listing(items, limit=12) -> str:
    items = [str(i) for i in items]
    shown = ", ".join(f"'{i}'" for i in items[:limit])
    return shown + (f" and {len(items) - limit} more" if len(items) > limit else "")
