"""The module paths of lineanalog 0.1, kept as aliases of the modules that now hold their names.

Until 0.2 the package was flat (``lineanalog.theory``, ``lineanalog.solver``, ``lineanalog.timedomain`` …).  Each
old path still imports: it gives a module whose attributes are looked up, in order, in the modules that took over
its contents, and importing it warns once with a :class:`DeprecationWarning` naming the new place.  The aliases go
in lineanalog 0.3.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import types
import warnings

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


class _Finder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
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
