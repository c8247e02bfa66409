"""Building a network in code: :class:`NetworkBuilder` assembles the netlist document that a TOML netlist parses to,
and :meth:`NetworkBuilder.build` reads it with :func:`lineanalog.io.netlist.parse_document`, so a network built in code
has the netlist's units, defaults and checks, and its errors name the vessel or node and field as a netlist's do.

Quantities are what a netlist takes: a bare number in the builder's unit system (``units="CGS"``: cm, g/cm³,
dyn·s/cm⁵ …; ``"SI"`` by default), a string with its unit (``"2 cm"``, ``"1.2 mmHg*s/ml"``), or for a profile an inline
table as a dict (``{"kind": "linear", "proximal": "1.2 cm", "distal": "0.8 cm"}``) or a
:class:`~lineanalog.model.profiles.Profile` (SI, written exactly).  Nodes are the vessels' ends; a junction is a node
where three or more ends meet.
"""

from __future__ import annotations

import copy
import difflib
import numbers

from lineanalog.errors import NetlistError
from lineanalog.io import toml_reader
from lineanalog.model import profiles as pr
from lineanalog.model import schema
from lineanalog.model.document import dump_netlist, network_document, profile_document
from lineanalog.model.inputs import INPUT_DIMENSIONS

__all__ = ["NetworkBuilder"]

_VESSEL_KEYS = tuple(f.name for f in schema.SECTIONS["vessel"])
_GROUPS = (("area", "radius"), ("stiffness", "wave_speed", "young_modulus"))
_WALL = ("young_modulus", "thickness", "wall_law")


def _plain(value, dimension=None, where="value"):
    """A value as a netlist document holds it: numbers as Python numbers, a Profile as its netlist profile (SI),
    lists, tuples and dicts copied with their items made plain."""
    if isinstance(value, pr.Profile):
        if dimension is None:
            raise NetlistError(f"a profile is not a value of {where}", where=where)
        return profile_document(value, dimension, where)
    if isinstance(value, bool) or isinstance(value, str):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    if isinstance(value, dict):
        return {str(k): _plain(v, None, where) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, None, where) for v in value]
    if hasattr(value, "tolist"):  # a numpy array or scalar
        return _plain(value.tolist(), dimension, where)
    return value  # the reader says what it expected


class NetworkBuilder:
    """A network assembled in code, with the units and checks of a netlist.

    Each method fills a part of the netlist document (its table and keys are the method's name and keywords; see
    ``docs/netlist.md``) and returns the builder, so calls chain; :meth:`build` reads the document into a
    :class:`~lineanalog.model.network.Network`, checking everything as the netlist reader does.

    Parameters
    ----------
    units : {"SI", "CGS"}
        The unit system of bare numbers (``[netlist] units``).
    title, description : str
        ``[netlist]`` metadata.
    references : sequence of str
        The sources of the data.
    density, viscosity : float or str, optional
        The blood (``[blood]``; density is required before :meth:`build`, here or by :meth:`blood`).
    outflow_pressure : float or str, optional
        ``[netlist] outflow_pressure``: what resistances, Windkessels and impedance tables drain to by default.

    Examples
    --------
    >>> import lineanalog
    >>> b = lineanalog.NetworkBuilder(units="CGS", title="A tapered aorta", density=1.05)
    >>> _ = b.frequencies([0, 1, 2, 5])
    >>> _ = b.vessel("aorta", "heart", "iliac", length="36 cm",
    ...              radius={"kind": "linear", "proximal": "1.2 cm", "distal": "0.8 cm"}, wave_speed="5 m/s")
    >>> _ = b.windkessel("iliac", r1="matched", r2=1.2e4, compliance=1e-4)   # dyn*s/cm^5, cm^5/dyn
    >>> _ = b.flow_source("heart", "1 ml/s")
    >>> net = b.build()
    >>> aorta = net.vessel("aorta")
    >>> net.terminations["iliac"].r1 == float(aorta.characteristic_impedance(aorta.length))   # r1 = "matched"
    True
    >>> lineanalog.parse_netlist(net.to_toml()).vessels == net.vessels
    True
    """

    def __init__(self, units: str = "SI", *, title: str = "", description: str = "", references=(),
                 density=None, viscosity=None, outflow_pressure=None):
        meta = {"units": units}
        if title:
            meta["title"] = title
        if description:
            meta["description"] = description
        if references:
            meta["references"] = [str(r) for r in references]
        if outflow_pressure is not None:
            meta["outflow_pressure"] = _plain(outflow_pressure)
        self._document = {"netlist": meta}
        if density is not None or viscosity is not None:
            self.blood(density, viscosity)

    # --- from existing networks -----------------------------------------------------------------------------------
    @classmethod
    def from_document(cls, document: dict) -> NetworkBuilder:
        """A builder holding (a copy of) a netlist document, to edit and build again."""
        if not isinstance(document, dict):
            raise TypeError(f"a netlist document is a dict, got a {type(document).__name__}")
        builder = cls.__new__(cls)
        builder._document = copy.deepcopy(document)
        return builder

    @classmethod
    def from_toml(cls, text: str, source: str = "<string>") -> NetworkBuilder:
        """A builder holding the document of netlist text (TOML)."""
        try:
            return cls.from_document(toml_reader.loads(text))
        except toml_reader.DECODE_ERRORS as error:
            raise NetlistError(f"not valid TOML: {error}", source=source) from None

    @classmethod
    def from_network(cls, network) -> NetworkBuilder:
        """A builder holding the document of ``network`` (:func:`lineanalog.io.netlist.network_document`: SI values
        with their units, exact)."""
        return cls.from_document(network_document(network))

    # --- the tables -------------------------------------------------------------------------------------------------
    def _table(self, name: str) -> dict:
        return self._document.setdefault(name, {})

    def _set(self, target: dict, /, **values):
        for key, value in values.items():
            if value is not None:
                target[key] = value
        return self

    def blood(self, density, viscosity=None) -> NetworkBuilder:
        """``[blood]``: density (required) and dynamic viscosity (needed by viscous losses)."""
        return self._set(self._table("blood"), density=_plain(density), viscosity=_plain(viscosity))

    def losses(self, viscous: str | None = None, wall: str | None = None, **parameters) -> NetworkBuilder:
        """``[losses]``, the default of every vessel: ``viscous`` model, ``wall`` model and its parameters
        (``relaxation_time``, ``retardation_time``, ``phase_angle``, ``conductance_per_length``)."""
        return self._set(self._table("losses"), viscous=viscous, wall=wall,
                         **{k: _plain(v) for k, v in parameters.items()})

    def frequencies(self, values, unit: str | None = None) -> NetworkBuilder:
        """``[analysis] frequencies``: a list of frequencies (bare numbers in Hz, or ``unit`` ``"rad/s"``)."""
        if not isinstance(values, str):
            try:
                values = list(values)
            except TypeError:  # a number, None …: the reader's message, not Python's
                raise NetlistError(f"expected a list of frequencies, got a {type(values).__name__}",
                                   where="[analysis]", field="frequencies") from None
        table = self._table("analysis")
        table.pop("frequency_range", None)
        return self._set(table, frequencies=_plain(values), frequency_unit=unit)

    def frequency_range(self, start, stop, *, count: int | None = None, step=None,
                        unit: str | None = None) -> NetworkBuilder:
        """``[analysis] frequency_range``: ``count`` frequencies from ``start`` to ``stop`` inclusive, or a
        ``step``."""
        table = self._table("analysis")
        table.pop("frequencies", None)
        spec = {"start": _plain(start), "stop": _plain(stop)}
        self._set(spec, count=_plain(count), step=_plain(step))
        return self._set(table, frequency_range=spec, frequency_unit=unit)

    def discretisation(self, **rule) -> NetworkBuilder:
        """``[discretisation]``: ``shape``, one of ``tolerance``, ``cells``, ``cell_length``,
        ``cells_per_wavelength``, and ``min_cells`` (a rule given replaces the one set before)."""
        table = self._table("discretisation")
        if any(k in rule for k in ("tolerance", "cells", "cell_length", "cells_per_wavelength")):
            for key in ("tolerance", "cells", "cell_length", "cells_per_wavelength"):
                table.pop(key, None)
        return self._set(table, **{k: _plain(v) for k, v in rule.items()})

    # --- vessels ----------------------------------------------------------------------------------------------------
    def _vessels(self) -> list:
        return self._document.setdefault("vessel", [])

    def _find(self, name) -> dict:
        for spec in self._vessels():
            if spec.get("name") == name:
                return spec
        names = [spec.get("name") for spec in self._vessels()]
        hint = difflib.get_close_matches(str(name), [str(n) for n in names], n=1)
        raise NetlistError(f"no vessel named '{name}'" + (f" (did you mean '{hint[0]}'?)" if hint else "")
                           + f"; vessels are: {', '.join(map(str, names))}", where=f"vessel '{name}'")

    def _fields(self, name, fields: dict) -> dict:
        values = {}
        for key, value in fields.items():
            if key not in _VESSEL_KEYS:
                hint = difflib.get_close_matches(key, _VESSEL_KEYS, n=1)
                raise NetlistError(f"unknown key{f' (did you mean {hint[0]!r}?)' if hint else ''}; expected one of: "
                                   f"{', '.join(_VESSEL_KEYS)}", where=f"vessel '{name}'", field=key)
            values[key] = value if value is None else _plain(value, INPUT_DIMENSIONS.get(key),
                                                            f"vessel '{name}', field '{key}'")
        return values

    def vessel(self, name: str, proximal: str, distal: str, *, length, area=None, radius=None, stiffness=None,
               wave_speed=None, young_modulus=None, thickness=None, wall_law=None, losses=None,
               discretisation=None, description=None) -> NetworkBuilder:
        """A ``[[vessel]]`` from node ``proximal`` (s = 0) to node ``distal`` (s = length).

        Give ``area`` or ``radius``, and one of ``stiffness`` (E = ∂p/∂A), ``wave_speed``, or ``young_modulus``
        with ``thickness`` and ``wall_law``; each a quantity or a profile.  ``losses`` and ``discretisation`` are
        per-vessel overrides (dicts of the ``[losses]`` and ``[discretisation]`` keys).  A name used before is
        refused (change a vessel with :meth:`update_vessel`).
        """
        if any(spec.get("name") == name for spec in self._vessels()):
            raise NetlistError("a vessel of this name exists; change it with update_vessel", where=f"vessel '{name}'",
                               field="name")
        fields = dict(name=name, proximal=proximal, distal=distal, length=length, area=area, radius=radius,
                      stiffness=stiffness, wave_speed=wave_speed, young_modulus=young_modulus, thickness=thickness,
                      wall_law=wall_law, losses=losses, discretisation=discretisation, description=description)
        values = self._fields(name, fields)
        self._vessels().append({k: v for k, v in values.items() if v is not None})
        return self

    def update_vessel(self, name: str, /, **fields) -> NetworkBuilder:
        """Change keys of vessel ``name`` (the keys of :meth:`vessel`, ``name`` included to rename it, which the
        sites on it follow; None removes a key).  A way of giving the lumen (``area``, ``radius``) or the wall
        (``stiffness``, ``wave_speed``, ``young_modulus`` with ``thickness`` and ``wall_law``) replaces the other
        ways."""
        spec = self._find(name)
        values = self._fields(name, fields)
        if values.get("name") not in (None, name):
            if any(other.get("name") == values["name"] for other in self._vessels()):
                raise NetlistError("a vessel of this name exists", where=f"vessel '{values['name']}'", field="name")
            for site in self._document.get("sites", {}).values():
                if isinstance(site, dict) and site.get("vessel") == name:
                    site["vessel"] = values["name"]
        for group in _GROUPS:
            given = [k for k in group if values.get(k) is not None]
            if given:
                drop = [k for k in group if k not in given]
                if "young_modulus" in drop:
                    drop += ["thickness", "wall_law"]
                for key in drop:
                    spec.pop(key, None)
        for key, value in values.items():
            if value is None:
                spec.pop(key, None)
            else:
                spec[key] = value
        return self

    def remove_vessel(self, name: str) -> NetworkBuilder:
        """Remove vessel ``name`` and the sites on it (its ends' terminations stay until removed with
        :meth:`remove_termination`)."""
        self._vessels().remove(self._find(name))
        sites = self._document.get("sites")
        if isinstance(sites, dict):
            self._document["sites"] = {k: s for k, s in sites.items()
                                       if not (isinstance(s, dict) and s.get("vessel") == name)}
        return self

    # --- terminations and the source ------------------------------------------------------------------------------
    def termination(self, node: str, kind: str, **fields) -> NetworkBuilder:
        """A ``[[termination]]`` of ``kind`` at end node ``node``, replacing one there before; ``fields`` are the
        kind's keys (``resistance``; ``r1`` (or ``"matched"``), ``r2``, ``compliance``; ``table``, ``active``;
        ``outflow_pressure``)."""
        terminations = self._document.setdefault("termination", [])
        spec = {"node": node, "kind": kind}
        self._set(spec, **{k: _plain(v) for k, v in fields.items()})
        for i, old in enumerate(terminations):
            if old.get("node") == node:
                terminations[i] = spec
                return self
        terminations.append(spec)
        return self

    def remove_termination(self, node: str) -> NetworkBuilder:
        """Remove the termination at ``node``."""
        terminations = self._document.get("termination", [])
        kept = [t for t in terminations if t.get("node") != node]
        if len(kept) == len(terminations):
            raise NetlistError("no termination at this node", where=f"node '{node}'")
        self._document["termination"] = kept
        return self

    def element(self, name: str, kind: str, a: str, b: str = "ground", *, description: str | None = None,
                **values) -> NetworkBuilder:
        """A lumped ``[[element]]`` ``name`` of ``kind`` (``"R"``, ``"L"``, ``"C"``, ``"G"``, ``"series-RL"``,
        ``"parallel-RC"``) between nodes ``a`` and ``b`` (default ``"ground"``), replacing one of that name before;
        ``values`` are the kind's quantities (``resistance``, ``inertance``, ``compliance``, ``conductance``).

        >>> import lineanalog
        >>> b = lineanalog.NetworkBuilder(units="CGS", density=1.05).frequencies([0, 2])
        >>> _ = b.vessel("tube", "in", "out", length=20, area=1, wave_speed=500).flow_source("in")
        >>> _ = b.element("R1", "R", "out", "wk", resistance=1000).element("R2C", "parallel-RC", "wk",
        ...                                                                resistance=2e4, compliance=1e-5)
        >>> [e.kind for e in b.build().elements]
        ['R', 'parallel-RC']
        """
        elements = self._document.setdefault("element", [])
        spec = {"name": name, "kind": kind, "nodes": [a, b]}
        self._set(spec, **{k: _plain(v) for k, v in values.items()}, description=description)
        for i, old in enumerate(elements):
            if old.get("name") == name:
                elements[i] = spec
                return self
        elements.append(spec)
        return self

    def remove_element(self, name: str) -> NetworkBuilder:
        """Remove the lumped element ``name``."""
        elements = self._document.get("element", [])
        kept = [e for e in elements if e.get("name") != name]
        if len(kept) == len(elements):
            raise NetlistError("no element of this name", where=f"element '{name}'")
        self._document["element"] = kept
        return self

    def matched(self, node: str) -> NetworkBuilder:
        """The terminal vessel's own characteristic impedance (no reflection from a lossless vessel)."""
        return self.termination(node, "matched")

    def open(self, node: str) -> NetworkBuilder:
        """P = 0 at ``node``."""
        return self.termination(node, "open")

    def closed(self, node: str) -> NetworkBuilder:
        """Q = 0 at ``node``."""
        return self.termination(node, "closed")

    def resistance(self, node: str, resistance, *, outflow_pressure=None) -> NetworkBuilder:
        """A resistance R to ground (or to ``outflow_pressure``)."""
        return self.termination(node, "resistance", resistance=resistance, outflow_pressure=outflow_pressure)

    def windkessel(self, node: str, r1, r2, compliance, *, outflow_pressure=None) -> NetworkBuilder:
        """A three-element Windkessel R1 + (R2 ∥ C); ``r1="matched"`` is the terminal vessel's characteristic
        impedance rho c / A0 at its end."""
        return self.termination(node, "windkessel", r1=r1, r2=r2, compliance=compliance,
                                outflow_pressure=outflow_pressure)

    def impedance(self, node: str, table, *, outflow_pressure=None, active=None) -> NetworkBuilder:
        """An impedance Z(f) from rows ``[f, Re Z, Im Z]``; passive (Re Z ≥ 0) unless ``active=True``."""
        return self.termination(node, "impedance", table=table, outflow_pressure=outflow_pressure, active=active)

    def structured_tree(self, node: str, alpha, beta, min_radius, **fields) -> NetworkBuilder:
        """Olufsen's structured tree below ``node`` (:mod:`lineanalog.physics.structured_tree`); ``fields``: the
        optional ``root_radius`` (default the terminal vessel's radius), ``length_ratio``, ``k1``, ``k2``, ``k3``,
        ``wall_law``, ``viscous``, ``terminal_impedance``, ``outflow_pressure``."""
        return self.termination(node, "structured-tree", alpha=alpha, beta=beta, min_radius=min_radius, **fields)

    def flow_source(self, node: str, amplitude=None, *, phase=None, table=None, inflow=None) -> NetworkBuilder:
        """``[source]``: a flow injected at ``node``: a complex amplitude (``amplitude``, ``phase``) or a ``table``
        of rows ``[f, amplitude, phase]``, and optionally the ``inflow`` over one beat (a CSV file name or a dict
        ``{"t": [...], "flow": [...], "units": ["s", "ml/s"]}``).  Replaces the source set before."""
        self._document["source"] = {"node": node, "kind": "flow"}
        return self._set(self._document["source"], amplitude=_plain(amplitude), phase=_plain(phase),
                         table=_plain(table), inflow=_plain(inflow))

    def pressure_source(self, node: str, amplitude=None, *, phase=None, table=None, impedance=None) -> NetworkBuilder:
        """``[source]``: a pressure imposed at ``node``, behind an optional source ``impedance`` (a resistance or
        ``"matched"``).  Replaces the source set before."""
        self._document["source"] = {"node": node, "kind": "pressure"}
        return self._set(self._document["source"], amplitude=_plain(amplitude), phase=_plain(phase),
                         table=_plain(table), impedance=_plain(impedance))

    def site(self, label: str, vessel: str, s) -> NetworkBuilder:
        """A named measurement site (``[sites]``): ``s`` a length from the vessel's proximal end, ``"NN%"``, or
        ``"start"`` / ``"end"``."""
        if not isinstance(label, str):  # a key of [sites]: a list or a dict cannot be one
            raise NetlistError(f"a site's label is text, got a {type(label).__name__}", where="[sites]")
        self._table("sites")[label] = {"vessel": vessel, "s": _plain(s)}
        return self

    # --- results ----------------------------------------------------------------------------------------------------
    def document(self) -> dict:
        """A copy of the netlist document built so far."""
        return copy.deepcopy(self._document)

    def to_toml(self, header: str | None = None) -> str:
        """The document as netlist text (TOML) as it stands (not checked; :meth:`build` checks)."""
        return dump_netlist(self._document, header)

    def build(self, source: str = "<NetworkBuilder>", folder=None):
        """The :class:`~lineanalog.model.network.Network`, read from the document by
        :func:`lineanalog.io.netlist.parse_document` with every check of a netlist (``source`` names it in
        messages; ``folder`` is where a relative inflow file is found)."""
        from lineanalog.io.netlist import parse_document

        return parse_document(self.document(), source=source, folder=folder)
