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


def names() -> list[str]:
    """Names of the bundled netlists (file stems), sorted."""
    return sorted(p.stem for p in directory().rglob("*.toml"))


def path(name: str) -> Path:
    """Path of the bundled netlist ``name``."""
    matches = sorted(directory().rglob(f"{name}.toml"))
    if not matches:
        raise KeyError(f"no bundled netlist named {name!r}; bundled netlists are: {', '.join(names())}")
    return matches[0]


def load(name: str):
    """Read the bundled netlist ``name`` into a :class:`~lineanalog.model.network.Network`."""
    from lineanalog.io.netlist import read_netlist

    return read_netlist(path(name))
