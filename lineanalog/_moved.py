"""The module paths of lineanalog 0.1, kept as aliases of the modules that now hold their names, and the names
renamed within a module since.

Until 0.2 the package was flat (``lineanalog.theory``, ``lineanalog.solver``, ``lineanalog.timedomain`` …).  Each
old path still imports: it gives a module whose attributes are looked up, in order, in the modules that took over
its contents, and importing it warns once with a :class:`DeprecationWarning` naming the new place.  A renamed
name (:data:`RENAMED`) still resolves in its module, through the module's ``__getattr__`` (:func:`renamed`), and
warns at each use with a :class:`DeprecationWarning` naming what replaces it.  The aliases go in lineanalog 0.3.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
import warnings
from typing import NamedTuple

MOVED = {
    "units": ("lineanalog.model.units",),
    "schema": ("lineanalog.model.schema",),
    "profiles": ("lineanalog.model.profiles",),
    "vessel": ("lineanalog.model.vessel",),
    "boundary": ("lineanalog.model.boundary",),
    "network": ("lineanalog.model.network",),
    "losses": ("lineanalog.physics.losses",),
    "bessel_ratio": ("lineanalog.physics.bessel_ratio",),
    "womersley_table": ("lineanalog.physics.womersley_table",),
    "theory": ("lineanalog.physics.theory",),
    "analogue": ("lineanalog.circuit.analogue", "lineanalog.analysis.analogue", "lineanalog.io.cell_counts"),
    "solver": ("lineanalog.frequency.solver", "lineanalog.frequency.assembly", "lineanalog.frequency.tree",
               "lineanalog.frequency.compiled_tree", "lineanalog.frequency.sparse", "lineanalog.frequency.probes",
               "lineanalog.compiled"),
    "kernels": ("lineanalog.frequency.kernels",),
    "memory": ("lineanalog.frequency.memory",),
    "solution": ("lineanalog.frequency.solution",),
    "timedomain": ("lineanalog.time.transient",),
    "stepping": ("lineanalog.time.stepping",),
    "periodic": ("lineanalog.time.periodic",),
    "fronts": ("lineanalog.time.fronts",),
    "along": ("lineanalog.analysis.along",),
    "reflection": ("lineanalog.analysis.reflection",),
    "validation": ("lineanalog.analysis.validation", "lineanalog.reports.validation"),
    "comparison": ("lineanalog.analysis.comparison", "lineanalog.reports.comparison"),
    "ngspice": ("lineanalog.io.ngspice",),
}
"""Old name under ``lineanalog`` → the modules that hold its names now, searched in this order."""


class Renamed(NamedTuple):
    """What an old name of a module gives: its attribute ``serves``, with a warning that names ``replacement``
    (default: that attribute, where the new name is a plain rename)."""

    serves: str
    replacement: str = ""


RENAMED = {
    "lineanalog.study.runner": {"default_chunk_size": Renamed("variants_per_chunk")},
    "lineanalog.study.cohort": {"default_chunk_size": Renamed("subjects_per_chunk")},
    "lineanalog.analysis.validation": {
        "with_cells": Renamed("_with_cells_shape_first", "lineanalog.circuit.analogue.with_cells(network, cells, "
                                                         "shape), whose cells come before the shape"),
    },
}
"""Module → {old name: :class:`Renamed`} of the names renamed in 0.2: two rules for a study's and a cohort's
chunks had one name, ``default_chunk_size``; the validation's ``with_cells(network, shape, cells)`` was the
circuit layer's ``with_cells`` with its arguments the other way round, and it changed the network's default
discretisation, which a vessel's own overrides win over."""


def renamed(module: str, name: str):
    """The object that the old name ``name`` of ``module`` gives now (:data:`RENAMED`), with a
    :class:`DeprecationWarning`; an AttributeError for any other name.  For the module's ``__getattr__``."""
    entry = RENAMED.get(module, {}).get(name)
    if entry is None:
        raise AttributeError(f"module {module!r} has no attribute {name!r}")
    replacement = entry.replacement or f"{module}.{entry.serves}"
    warnings.warn(f"{module}.{name} is renamed: use {replacement}; the old name goes in lineanalog 0.3",
                  DeprecationWarning, stacklevel=3)
    return getattr(sys.modules[module], entry.serves)


class MovedModule(types.ModuleType):
    """A module of 0.1's layout: attributes come from the modules its contents moved to."""

    def __init__(self, name: str, targets: tuple):
        super().__init__(name, f"Moved in lineanalog 0.2 to {', '.join(targets)}; this alias goes in 0.3.")
        self._targets = targets

    def __getattr__(self, attribute: str):
        if attribute.startswith("__"):
            raise AttributeError(attribute)
        for target in self._targets:
            module = importlib.import_module(target)
            if hasattr(module, attribute):
                return getattr(module, attribute)
        raise AttributeError(f"module {self.__name__!r} (moved to {', '.join(self._targets)}) has no attribute "
                             f"{attribute!r}")

    def __dir__(self):
        names = set()
        for target in self._targets:
            names.update(dir(importlib.import_module(target)))
        return sorted(names)


class _Finder:
    """The meta path finder and loader of the old paths, by the import protocol's methods alone (PEP 451): the
    abstract classes of :mod:`importlib.abc` would import :mod:`importlib.resources` with ``tempfile`` and
    ``pathlib`` on every ``import lineanalog`` (~0.02–0.07 s of a start)."""

    def find_spec(self, fullname, path=None, target=None):
        package, _, name = fullname.rpartition(".")
        if package == "lineanalog" and name in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        return MovedModule(spec.name, MOVED[spec.name.rpartition(".")[2]])

    def exec_module(self, module):
        warnings.warn(f"{module.__name__} moved to {', '.join(module._targets)} in lineanalog 0.2; the old path is "
                      "an alias until 0.3", DeprecationWarning, stacklevel=2)


def install() -> None:
    """Put the finder of the old paths on :data:`sys.meta_path` (once)."""
    if not any(isinstance(finder, _Finder) for finder in sys.meta_path):
        sys.meta_path.append(_Finder())
