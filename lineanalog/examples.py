"""The bundled netlists in ``netlists/``, by name.

>>> import lineanalog
>>> "dog-aorta-fig6" in lineanalog.examples.names()
True
>>> net = lineanalog.examples.load("fig5-tube")
>>> net.vessels[0].name
'tube'
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["names", "path", "load", "directory"]


def directory() -> Path:
    """Where the bundled netlists are: inside the installed package, or ``netlists/`` of a source checkout."""
    packaged = Path(__file__).parent / "_netlists"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parent.parent / "netlists"


def _bundled() -> dict:
    """Bundled netlists by name (file stem); where two folders hold the same name, the first path in sorted
    order."""
    found = {}
    for netlist in sorted(directory().rglob("*.toml")):
        found.setdefault(netlist.stem, netlist)
    return found


def names() -> list[str]:
    """Names of the bundled netlists (file stems), sorted."""
    return sorted(_bundled())


def path(name: str) -> Path:
    """Path of the bundled netlist ``name``: the name exactly as given (no wildcards, no case folding)."""
    bundled = _bundled()
    if not isinstance(name, str) or name not in bundled:
        raise KeyError(f"no bundled netlist named {name!r}; bundled netlists are: {', '.join(sorted(bundled))}")
    return bundled[name]


def load(name: str):
    """Read the bundled netlist ``name`` into a :class:`~lineanalog.model.network.Network`."""
    from lineanalog.io.netlist import read_netlist

    return read_netlist(path(name))
