"""The netlist's world: what a network *is*, in SI units, before any discretisation.

- :mod:`~lineanalog.model.units`: the closed unit table and conversion at the boundary;
- :mod:`~lineanalog.model.schema`: every netlist key with its dimension, default and meaning (generates
  ``docs/netlist.md``);
- :mod:`~lineanalog.model.profiles`: A0(s), E(s), c(s) … as vectorised functions with exact cell integrals;
- :mod:`~lineanalog.model.vessel`: one tube, its local and integrated quantities, and the names of its loss
  models;
- :mod:`~lineanalog.model.boundary`: terminations and the source;
- :mod:`~lineanalog.model.network`: the networkx graph, node roles, topology checks.

May import :mod:`lineanalog.errors` only.
"""
