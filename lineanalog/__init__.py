"""lineanalog: electrical-analogue transmission-line networks for pulse waves in arterial trees.

The public names are loaded lazily, so ``import lineanalog`` stays cheap and never imports matplotlib.
"""

from __future__ import annotations

__version__ = "0.1.0"

_LAZY = {
    "read_netlist": "lineanalog.io.netlist",
    "parse_netlist": "lineanalog.io.netlist",
    "solve": "lineanalog.solver",
    "Network": "lineanalog.network",
    "Vessel": "lineanalog.vessel",
    "Solution": "lineanalog.solution",
    "LineanalogError": "lineanalog.errors",
    "NetlistError": "lineanalog.errors",
    "SolveError": "lineanalog.errors",
}

_SUBMODULES = ("examples", "units", "theory", "along", "validation", "losses", "profiles", "schema", "circuit",
               "solver", "memory", "timedomain", "periodic", "fronts", "reflection", "analogue", "comparison")

__all__ = sorted(_LAZY) + ["__version__"]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        import importlib

        return importlib.import_module(f"lineanalog.{name}")
    raise AttributeError(f"module 'lineanalog' has no attribute {name!r}")


def __dir__():
    return __all__
