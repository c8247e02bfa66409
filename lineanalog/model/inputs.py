"""A vessel's inputs: the profiles a netlist gives for it, recovered from a :class:`~lineanalog.model.vessel.Vessel`.

A netlist gives the lumen as ``area`` or ``radius`` and the wall as ``stiffness`` (E = ∂p/∂A), ``wave_speed`` or
``young_modulus`` with ``thickness`` and ``wall_law``; a Vessel stores only A0(s) and E(s), derived from them by the
formulas here (the netlist reader uses the same functions, so a vessel built again from its inputs is equal to the one
read).  :func:`vessel_inputs` recovers the inputs from the structure of those derived profiles, exactly;
:func:`with_inputs` builds the vessel again from (changed) inputs, so the derived profiles stay consistent: a new
radius with a wave speed given keeps the wave speed and derives E again, as the netlist would.

:func:`writable_inputs` finds inputs that a netlist can hold (constant, linear, exponential, polynomial or table
profiles) for any vessel whose A0 and E are products of such profiles in the netlist's forms, scaling an input by a
rounded number where the product's factor is not the netlist's (a stiffness scaled by k becomes a wave speed scaled
by √k), and says which vessel and field cannot be written otherwise.
"""

from __future__ import annotations

import math

from lineanalog.model import profiles as pr

__all__ = ["AREA_INPUTS", "STIFFNESS_INPUTS", "INPUT_DIMENSIONS", "WALL_LAW_FACTORS", "area_from_radius",
           "stiffness_from_wave_speed", "wall_stiffness", "vessel_inputs", "with_inputs", "derived_input",
           "writable_inputs", "BASIC_KINDS", "NotWritable"]

AREA_INPUTS = ("area", "radius")
STIFFNESS_INPUTS = ("stiffness", "wave_speed", "young_modulus", "thickness", "wall_law")
INPUT_DIMENSIONS = {"area": "area", "radius": "length", "stiffness": "stiffness", "wave_speed": "wave_speed",
                    "young_modulus": "young_modulus", "thickness": "length"}
"""The unit dimension of each profile input (:mod:`lineanalog.model.units`)."""

WALL_LAW_FACTORS = {"moens-korteweg": 0.5, "thin-wall-incompressible": 2.0 / 3.0}
"""k of c² = k E_w h / (rho r) for each wall law (:data:`lineanalog.model.vessel.WALL_LAWS`)."""

BASIC_KINDS = (pr.Constant, pr.Linear, pr.Exponential, pr.Polynomial, pr.Table)
"""The profile kinds a netlist writes (``kind`` of :data:`lineanalog.model.schema.PROFILE_FIELDS`)."""


class NotWritable(ValueError):
    """A vessel field that no netlist profile holds exactly (a sum of profiles, a product not of the netlist's
    forms); the message names the vessel and the field."""


# --- the netlist's formulas ------------------------------------------------------------------------------------
def area_from_radius(radius: pr.Profile) -> pr.Profile:
    """A0 = pi r² as a :class:`~lineanalog.model.profiles.Product` (``radius = ...`` in a netlist)."""
    return pr.product_of(((radius, 2.0),), math.pi, radius.length)  # (pr.Power(radius, 2.0, math.pi), made faster)


def stiffness_from_wave_speed(speed: pr.Profile, area: pr.Profile, density: float) -> pr.Profile:
    """E = rho c² / A0 (``wave_speed = ...``; the definition of c below eq. 6 of the paper)."""
    return pr.product_of(((speed, 2.0), (area, -1.0)), density, speed.length)  # (Product(...), made faster)


def wall_stiffness(law: str, modulus: pr.Profile, thickness: pr.Profile, area: pr.Profile) -> pr.Profile:
    """E = rho c² / A0 with c² = k E_w h / (rho r), r = sqrt(A0 / pi): E = k sqrt(pi) E_w h A0^(-3/2) (``young_modulus``
    with ``thickness`` and ``wall_law``; k from :data:`WALL_LAW_FACTORS`)."""
    if law not in WALL_LAW_FACTORS:
        raise ValueError(f"unknown wall law {law!r}; expected one of {', '.join(WALL_LAW_FACTORS)}")
    k = 0.5 if law == "moens-korteweg" else 2.0 / 3.0
    return pr.product_of(((modulus, 1.0), (thickness, 1.0), (area, -1.5)), k * math.sqrt(math.pi),
                         modulus.length)  # (pr.Product(...), made faster)


# --- recovering and applying the inputs ------------------------------------------------------------------------
def _same(a, b) -> bool:
    return a is b or a == b


def vessel_inputs(vessel) -> dict:
    """The inputs of ``vessel`` as a netlist gives them: ``{"area": A0}`` or ``{"radius": r}``, then
    ``{"stiffness": E}``, ``{"wave_speed": c}`` or ``{"young_modulus": E_w, "thickness": h, "wall_law": law}``.

    Recovered from the structure of the stored profiles (``A0 = pi r²``; ``E = rho c² / A0`` or
    ``k sqrt(pi) E_w h A0^-1.5`` with the vessel's own A0 and density, as :attr:`Vessel.stiffness_given_as` says),
    so exactly; a vessel built otherwise has its A0 and E as the inputs."""
    inputs = {}
    area = vessel.area
    if (isinstance(area, pr.Product) and len(area.factors) == 1 and area.factors[0][1] == 2.0
            and area.factor == math.pi):
        inputs["radius"] = area.factors[0][0]
    else:
        inputs["area"] = area
    stiffness = vessel.stiffness
    given = vessel.stiffness_given_as
    factors = stiffness.factors if isinstance(stiffness, pr.Product) else ()
    if (given == "wave_speed" and len(factors) == 2 and factors[0][1] == 2.0 and factors[1][1] == -1.0
            and _same(factors[1][0], area) and stiffness.factor == vessel.density):
        inputs["wave_speed"] = factors[0][0]
    elif (given.startswith("wall:") and given[5:] in WALL_LAW_FACTORS and len(factors) == 3
          and [e for _, e in factors] == [1.0, 1.0, -1.5] and _same(factors[2][0], area)
          and stiffness.factor == WALL_LAW_FACTORS[given[5:]] * math.sqrt(math.pi)):
        inputs.update(young_modulus=factors[0][0], thickness=factors[1][0], wall_law=given[5:])
    else:
        inputs["stiffness"] = stiffness
    return inputs


def derived_input(vessel, name: str):
    """The value of input ``name`` for ``vessel`` whether or not it was given: the given profile, else the one its
    A0 and E imply (r = sqrt(A0 / pi), A0, E, c = sqrt(A0 E / rho)); None for ``young_modulus``, ``thickness``,
    ``wall_law`` of a vessel not given by its wall (no wall law to split E into them)."""
    inputs = vessel_inputs(vessel)
    if name in inputs:
        return inputs[name]
    if name == "area":
        return vessel.area
    if name == "radius":
        return pr.Power(vessel.area, 0.5, 1.0 / math.sqrt(math.pi))
    if name == "stiffness":
        return vessel.stiffness
    if name == "wave_speed":
        return pr.Product(((vessel.area, 0.5), (vessel.stiffness, 0.5)), vessel.density ** -0.5, vessel.length)
    return None


def with_inputs(vessel, inputs: dict):
    """``vessel`` with A0 and E derived from ``inputs`` (as :func:`vessel_inputs` gives them) by the netlist's
    formulas, and :attr:`~lineanalog.model.vessel.Vessel.stiffness_given_as` set to match."""
    from dataclasses import replace

    area = inputs["area"] if "area" in inputs else area_from_radius(inputs["radius"])
    if "stiffness" in inputs:
        stiffness, given = inputs["stiffness"], "stiffness"
    elif "wave_speed" in inputs:
        stiffness, given = stiffness_from_wave_speed(inputs["wave_speed"], area, vessel.density), "wave_speed"
    else:
        law = inputs["wall_law"]
        stiffness = wall_stiffness(law, inputs["young_modulus"], inputs["thickness"], area)
        given = f"wall:{law}"
    return replace(vessel, area=area, stiffness=stiffness, stiffness_given_as=given)


# --- what a netlist can hold -------------------------------------------------------------------------------------
def _monomial(profile) -> tuple[float, list]:
    """``profile`` as ``factor * prod base ** exponent`` with bases that are not products (nested products
    multiplied out; equal bases joined)."""
    if not isinstance(profile, pr.Product):
        return 1.0, [(profile, 1.0)]
    factor, bases = float(profile.factor), []
    for inner, exponent in profile.factors:
        inner_factor, inner_bases = _monomial(inner)
        factor *= inner_factor ** exponent
        for base, power in inner_bases:
            _join(bases, base, power * exponent)
    return factor, [(b, e) for b, e in bases if e != 0]


def _join(bases: list, base, exponent: float) -> None:
    for i, (known, power) in enumerate(bases):
        if _same(known, base):
            bases[i] = (known, power + exponent)
            return
    bases.append((base, exponent))


def _times(a: tuple, b: tuple, power: float = 1.0) -> tuple[float, list]:
    """The monomial a * b**power."""
    factor, bases = a[0] * b[0] ** power, list(a[1])
    for base, exponent in b[1]:
        _join(bases, base, exponent * power)
    return factor, [(x, e) for x, e in bases if e != 0]


def _scaled(profile, ratio: float):
    """``profile`` times ``ratio``, untouched (so exact) when the ratio is exactly one."""
    return profile if ratio == 1.0 else profile.scaled(ratio)


def _basic(bases, exponents) -> bool:
    return (len(bases) == len(exponents) and [e for _, e in bases] == list(exponents)
            and all(isinstance(b, BASIC_KINDS) for b, _ in bases))


def writable_inputs(vessel, where: str | None = None) -> dict:
    """Inputs of ``vessel`` that a netlist writes: as :func:`vessel_inputs`, every profile of a kind in
    :data:`BASIC_KINDS`.

    The netlist's own forms are recognised exactly; otherwise A0 and E are multiplied out into a number times powers
    of netlist profiles, and written as ``area`` (A0 = k p: p scaled by k), ``radius`` (A0 = k r²: r scaled by
    sqrt(k / pi)), ``stiffness`` (E = k p), ``wave_speed`` (E A0 = k c²: c scaled by sqrt(k / rho)) or a wall (E A0^1.5
    = k E_w h).  Where a number had to be multiplied in, the profile written differs from the vessel's by a few
    roundings of its values (≤ 3 units in the last place); the forms the netlist reader and the edits make are written
    exactly.

    Raises
    ------
    NotWritable
        Naming the vessel and the field, for A0 or E of no such form (a :class:`~lineanalog.model.profiles.Sum`, a
        product of other powers).
    """
    where = where or f"vessel '{vessel.name}'"
    inputs = vessel_inputs(vessel)
    result = {}
    for group in (("area",), ("radius",), ("stiffness",), ("wave_speed",), ("young_modulus", "thickness")):
        if all(name in inputs and isinstance(inputs[name], BASIC_KINDS) for name in group):
            result.update({name: inputs[name] for name in group})
    if "young_modulus" in result:
        result["wall_law"] = inputs["wall_law"]
    area_monomial = _monomial(vessel.area)
    if not ("area" in result or "radius" in result):
        factor, bases = area_monomial
        if _basic(bases, [1.0]):
            result["area"] = _scaled(bases[0][0], factor)
        elif _basic(bases, [2.0]):
            result["radius"] = _scaled(bases[0][0], math.sqrt(factor / math.pi))
        else:
            raise NotWritable(f"{where}: the area A0(s) is {_describe(vessel.area)}, which no netlist profile holds "
                              "exactly (area, or radius with A0 = pi r^2, of kind constant, linear, exponential, "
                              "polynomial or table); sample it into a Table to write it")
    if not any(k in result for k in ("stiffness", "wave_speed", "young_modulus")):
        result.update(_writable_stiffness(vessel, area_monomial, where))
    return result


def _law(vessel, factor: float) -> str:
    """The wall law to write a wall-form E = factor E_w h A0^-1.5 with: the vessel's own, else the one whose k sqrt(pi)
    is nearest the factor (the law a stiffness edit of a wall vessel came from, for any scaling below sqrt(4/3))."""
    given = vessel.stiffness_given_as[5:]
    if vessel.stiffness_given_as.startswith("wall:") and given in WALL_LAW_FACTORS:
        return given
    return min(WALL_LAW_FACTORS, key=lambda law: abs(math.log(factor / (WALL_LAW_FACTORS[law] * math.sqrt(math.pi)))))


def _writable_stiffness(vessel, area_monomial, where) -> dict:
    stiffness, area = vessel.stiffness, vessel.area
    factors = stiffness.factors if isinstance(stiffness, pr.Product) else ()
    law = _law(vessel, float(stiffness.factor)) if factors else "moens-korteweg"
    # the netlist's forms with another number in front (an edit scaled E): exact but for that number
    if (len(factors) == 2 and [e for _, e in factors] == [2.0, -1.0] and _same(factors[1][0], area)
            and isinstance(factors[0][0], BASIC_KINDS)):
        return {"wave_speed": _scaled(factors[0][0], math.sqrt(stiffness.factor / vessel.density))}
    if (len(factors) == 3 and [e for _, e in factors] == [1.0, 1.0, -1.5] and _same(factors[2][0], area)
            and isinstance(factors[0][0], BASIC_KINDS) and isinstance(factors[1][0], BASIC_KINDS)):
        k = stiffness.factor / (WALL_LAW_FACTORS[law] * math.sqrt(math.pi))
        return {"young_modulus": _scaled(factors[0][0], k), "thickness": factors[1][0], "wall_law": law}
    monomial = _monomial(stiffness)
    factor, bases = monomial
    if _basic(bases, [1.0]):
        return {"stiffness": _scaled(bases[0][0], factor)}
    factor, bases = _times(monomial, area_monomial)  # E A0 = rho c^2
    if _basic(bases, [2.0]):
        return {"wave_speed": _scaled(bases[0][0], math.sqrt(factor / vessel.density))}
    factor, bases = _times(monomial, area_monomial, 1.5)  # E A0^1.5 = k sqrt(pi) E_w h
    if vessel.stiffness_given_as.startswith("wall:") and _basic(bases, [1.0, 1.0]):
        law = _law(vessel, factor)
        k = factor / (WALL_LAW_FACTORS[law] * math.sqrt(math.pi))
        return {"young_modulus": _scaled(bases[0][0], k), "thickness": bases[1][0], "wall_law": law}
    raise NotWritable(f"{where}: the stiffness E(s) is {_describe(stiffness)}, which no netlist profile holds exactly "
                      "(stiffness, wave_speed with E = rho c^2 / A0, or young_modulus and thickness, each of kind "
                      "constant, linear, exponential, polynomial or table); sample it into a Table to write it")


def _describe(profile) -> str:
    if isinstance(profile, pr.Sum):
        terms = [type(term).__name__ for term in profile.terms] + (["number"] if profile.offset else [])
        return "a sum (" + " + ".join(terms) + ")"
    if isinstance(profile, pr.Product):
        kinds = ", ".join(f"{type(p).__name__}^{e:g}" for p, e in profile.factors)
        return f"a product {profile.factor:.6g} * {kinds}"
    return f"a {type(profile).__name__} profile"
