"""The physical range of the values the importers read, so that no absurd number becomes a netlist.

openBF YAML files and CSV segment lists are written by hand or by scripts; a misplaced exponent (``E: 4e-5``
instead of ``4e5``, ``R0: 1e308``) is a finite number that the netlist schema accepts but that makes a vessel no
solve can treat, or one whose answer means nothing.  :mod:`lineanalog.io.openbf` and :mod:`lineanalog.io.segments`
check every value against :data:`RANGES` before a netlist is written, and refuse what lies outside with the file,
the vessel and the field.

The ranges are wide on purpose: several orders of magnitude beyond anything physiological or in vitro (capillaries
to the largest silicone models, water to mercury, a soft gel to steel), so a real model is never refused, and
narrow enough that every derived quantity (wave speed, characteristic impedance, cell values) stays far inside
floating point.  Zero is allowed where the importer means "none" (a viscosity, a Windkessel element, an outflow
pressure).

================  ============================  ================================================
dimension         range (SI)                    what it covers
================  ============================  ================================================
length            1e-7 to 100 m                 lengths, radii, wall thicknesses
young_modulus     1 Pa to 1e12 Pa               wall moduli (gels to steel)
wave_speed        1e-3 to 1e5 m/s               pulse wave speeds
density           1 to 1e5 kg/m^3               blood and test fluids
viscosity         0 to 10 Pa*s                  blood and test fluids
resistance        0 to 1e16 Pa*s/m^3            terminal resistances (physiological: 1e7 to 1e11)
compliance        0 to 1e-3 m^3/Pa              terminal compliances (physiological: 1e-12 to 1e-8)
pressure          -1e7 to 1e7 Pa                outflow pressures
================  ============================  ================================================
"""

from __future__ import annotations

import math

__all__ = ["RANGES", "range_problem", "thickness_problem"]

RANGES: dict[str, tuple[float, float, str]] = {
    "length": (1e-7, 100.0, "m"),
    "young_modulus": (1.0, 1e12, "Pa"),
    "wave_speed": (1e-3, 1e5, "m/s"),
    "density": (1.0, 1e5, "kg/m^3"),
    "viscosity": (0.0, 10.0, "Pa*s"),
    "resistance": (0.0, 1e16, "Pa*s/m^3"),
    "compliance": (0.0, 1e-3, "m^3/Pa"),
    "pressure": (-1e7, 1e7, "Pa"),
}
"""dimension -> (lowest, highest, SI unit).  A lowest of 0 admits 0 and any positive value up to the highest."""


def range_problem(value: float, dimension: str) -> str | None:
    """None when ``value`` (SI) is finite and in the range of ``dimension``, else what is wrong, for a message.

    >>> range_problem(0.004, "length") is None, range_problem(1e308, "length")
    (True, 'outside the physical range of a length, 1e-07 to 100 m (got 1e+308 m)')
    """
    low, high, unit = RANGES[dimension]
    if not math.isfinite(value):
        return f"expected a finite number, got {value!r}"
    if low <= value <= high:
        return None
    noun = dimension.replace("_", " ").replace("young modulus", "Young's modulus")
    article = "an" if noun[0] in "aeiou" else "a"
    return f"outside the physical range of {article} {noun}, {low:g} to {high:g} {unit} (got {value:g} {unit})"


def thickness_problem(thickness: float, radius: float, where: str = "") -> str | None:
    """None when a wall thickness is less than the lumen radius it surrounds (both in m), else what is wrong.

    Both wall laws (Moens–Korteweg, c² = E h / (2ρr), and the thin-wall incompressible one, c² = 2E h / (3ρr)) are
    thin-wall results: their error grows with h/r, and at h = r the wall is as thick as the lumen is wide in
    radius, beyond any artery (h/r is about 0.05 to 0.5, openBF's empirical law gives at most 0.41) and beyond
    where a thin-wall formula means anything; a thickness of the radius or more is a unit slip or a diameter taken
    for a radius.  So h < r is required, h = r refused too.

    >>> thickness_problem(0.001, 0.01) is None, thickness_problem(0.02, 0.01)[:58]
    (True, 'the wall thickness 0.02 m is not less than the radius 0.01')
    """
    if thickness < radius:
        return None
    there = f" {where}" if where else ""
    return (f"the wall thickness {thickness:.6g} m is not less than the radius {radius:.6g} m{there}; the wall laws "
            "are for walls thin against the radius (h/r about 0.05 to 0.5 in arteries)")
