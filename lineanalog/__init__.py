"""lineanalog: electrical-analogue transmission-line networks for pulse waves in arterial trees.

The public names are loaded lazily, so ``import lineanalog`` stays cheap and never imports matplotlib.

The package is in layers; each imports only the ones above it in this list (a test walks the imports):

=====================  ========================================================================================
:mod:`~lineanalog.errors`, :mod:`~lineanalog.compiled`   the exceptions; where compiled code is loaded from
:mod:`~lineanalog.model`      the netlist's world: units, schema, profiles, vessels, terminations, the network
:mod:`~lineanalog.physics`    losses, the Womersley function, the continuous theory of the paper
:mod:`~lineanalog.circuit`    discretisation into cells; hardware-analogue element values
:mod:`~lineanalog.io`         files: netlists, results, SPICE decks, importers, waveforms; the bundled netlists
:mod:`~lineanalog.frequency`  :func:`solve` and its methods; the :class:`Solution`
:mod:`~lineanalog.time`       transient, stepping, periodic synthesis, fronts
:mod:`~lineanalog.analysis`   along-vessel quantities, reflections, analogue studies, validation and comparison
:mod:`~lineanalog.plotting`   figures (the only layer that imports matplotlib)
:mod:`~lineanalog.reports`    Markdown pages with their figures
:mod:`~lineanalog.commands`   the command line
=====================  ========================================================================================

Beside the exceptions, at the bottom: :mod:`lineanalog._collector`, the pause of the garbage collector that
reading, building and drawing share, and :mod:`lineanalog.cache_stamp`, the stamp of numba's on-disk cache that
also covers the modules compiled into a function.

The flat module paths of 0.1 (``lineanalog.theory``, ``lineanalog.timedomain``, ``lineanalog.losses`` …) still
import, as aliases that warn (:mod:`lineanalog._moved`), until 0.3.
"""

from __future__ import annotations

__version__ = "0.2.0.dev0"

_LAZY = {
    "read_netlist": "lineanalog.io.netlist",
    "parse_netlist": "lineanalog.io.netlist",
    "parse_document": "lineanalog.io.netlist",
    "network_document": "lineanalog.io.netlist",
    "NetworkBuilder": "lineanalog.io.builder",
    "distribute_windkessels": "lineanalog.model.windkessel",
    "solve": "lineanalog.frequency.solver",
    "Network": "lineanalog.model.network",
    "Vessel": "lineanalog.model.vessel",
    "Solution": "lineanalog.frequency.solution",
    "LineanalogError": "lineanalog.errors",
    "NetlistError": "lineanalog.errors",
    "SolveError": "lineanalog.errors",
    "OutputError": "lineanalog.errors",
    "run_study": "lineanalog.study", "Study": "lineanalog.study",
}

_SUBPACKAGES = ("model", "physics", "circuit", "io", "frequency", "time", "analysis", "plotting", "reports",
                "commands", "examples", "errors", "compiled")
_SUBPACKAGES += ("study",)

__all__ = sorted(_LAZY) + ["__version__"]

from lineanalog import _moved  # noqa: E402  (the old paths resolve through it)

_moved.install()


def __getattr__(name: str):
    import importlib

    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if name in _SUBPACKAGES or name in _moved.MOVED:
        return importlib.import_module(f"lineanalog.{name}")
    raise AttributeError(f"module 'lineanalog' has no attribute {name!r}")


def __dir__():
    return __all__ + list(_SUBPACKAGES)
