"""Study parameters: what each one changes in the network (its *path*), and the values it takes (a range or a
distribution).

A path names one field of one or more items of the network::

    vessel.<vessels>.<field>            stiffness, young_modulus, wave_speed, area (factors on the profile);
                                        length (stretches the vessel: its profiles and sites with it); density,
                                        viscosity; relaxation_time, retardation_time, phase_angle,
                                        conductance_per_length (wall-model parameters the vessel has)
    termination.<nodes>.<field>         resistance; r1, r2, compliance (Windkessels); outflow_pressure
    blood.<field>                       density, viscosity: every vessel's, and the network's
    source.inflow.<field>               stroke_volume, heart_rate (e.g. "72 bpm"), cardiac_output: the inflow of
                                        the periodic analysis, rescaled (:func:`lineanalog.time.inflow.rescale_inflow`;
                                        the harmonics follow the new period); two of them may vary together, all
                                        three cannot

``<vessels>`` and ``<nodes>`` are a name (vessel names may hold dots and spaces: the kind is what stands before the
first dot and the field what follows the last), or a glob (``*``, ``?``, ``[...]``; matched case-sensitively with
:func:`fnmatch.fnmatchcase`) naming every item that matches *and has the field* (``termination.*.compliance`` takes
the Windkessels and leaves the resistances); a glob must match at least one item.  A parameter may list several
paths of the same field (an explicit group).

How the value applies (``apply``):

``"factor"``
    The field is multiplied by the value (dimensionless).  The only form for the profile fields, where it is the
    profile times a constant (:func:`lineanalog.model.profiles.Power`): ``stiffness`` and ``young_modulus`` scale
    E = ∂p/∂A (for either wall law E is proportional to the Young's modulus at fixed geometry), ``wave_speed``
    scales c, so E by the square of the factor, and ``area`` scales A0 keeping E, so c by its square root.
``"value"``
    The field is set to the value (SI), every item of the group alike.  The default for every other field.

A value a variant cannot take (a factor at or below zero, a Windkessel's R2 below zero, a stroke volume of zero
...) fails that variant (:class:`VariantError`), and the study goes on.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import math
from dataclasses import dataclass

import numpy as np

from lineanalog.errors import LineanalogError, StudyError
from lineanalog.model import profiles as pr
from lineanalog.model.boundary import Resistance, Windkessel

__all__ = ["Parameter", "Target", "VariantError", "FIELDS", "APPLY", "SCALES", "DISTRIBUTIONS", "parse_path",
           "field_dimension", "resolve", "apply_parameters"]

APPLY = ("factor", "value")
SCALES = ("linear", "log")
DISTRIBUTIONS = ("uniform", "normal", "lognormal")

PROFILE_FIELDS = {"stiffness": ("stiffness", 1.0), "young_modulus": ("stiffness", 1.0),
                  "wave_speed": ("stiffness", 2.0), "area": ("area", 1.0)}
"""Vessel fields that are profiles: field → (the profile it scales, the power of the factor applied to it)."""

WALL_FIELDS = {"relaxation_time": "time", "retardation_time": "time", "phase_angle": "angle",
               "conductance_per_length": "conductance_per_length"}

FIELDS = {
    "vessel": {**{name: "dimensionless" for name in PROFILE_FIELDS}, "length": "length", "density": "density",
               "viscosity": "viscosity", **WALL_FIELDS},
    "termination": {"resistance": "resistance", "r1": "resistance", "r2": "resistance", "compliance": "compliance",
                    "outflow_pressure": "pressure"},
    "blood": {"density": "density", "viscosity": "viscosity"},
    "source": {"stroke_volume": "volume", "heart_rate": "frequency", "cardiac_output": "flow"},
}
"""Kind → field → the dimension of its value (:mod:`lineanalog.model.units`) when it applies as a value."""


class VariantError(LineanalogError):
    """A parameter set that the network cannot take: the variant fails, with this message, and the study goes on."""


@dataclass(frozen=True)
class Target:
    """One field of one item that a parameter changes: ``kind`` vessel, termination, blood or source; ``name`` the
    vessel or node (empty for blood and source); ``field`` as in the path; ``apply`` factor or value."""

    kind: str
    name: str
    field: str
    apply: str

    def describe(self) -> str:
        item = {"vessel": f"vessel '{self.name}'", "termination": f"termination at node '{self.name}'",
                "blood": "[blood]", "source": "the inflow"}[self.kind]
        return f"{item}, field '{self.field}'"


@dataclass(frozen=True)
class Parameter:
    """A study parameter.

    Parameters
    ----------
    name : str
        How results name it (a coordinate of the results); unique in a study.
    path : str or tuple of str
        What it changes (module notes); several paths of the same field make an explicit group.  An empty tuple
        makes a *free* parameter, changing nothing in the network, for outputs defined by a Python callable.
    low, high : float, optional
        The range (SI for ``apply = "value"``): sampled uniformly in ``scale``; with ``distribution`` "normal" or
        "lognormal", optional truncation bounds.
    scale : {"linear", "log"}
        Of the range: "log" samples log-uniformly (then ``low`` > 0).
    distribution : {"uniform", "normal", "lognormal"}, optional
        None or "uniform": the range.  "normal": ``mean`` and ``sd``.  "lognormal": ``median`` and ``sigma`` (the
        standard deviation of the logarithm), ln X normal.  Truncated to [low, high] when they are given.
    mean, sd, median, sigma : float, optional
        Of the distributions.
    apply : {"factor", "value"}, optional
        Default: "factor" for the profile fields, "value" for the others.
    levels : int, optional
        For a grid: this many levels over the range (spaced in ``scale``), or at the quantiles (k + 1/2)/levels of
        a distribution.
    values : tuple of float, optional
        For a grid: these levels.
    """

    name: str
    path: tuple = ()
    low: float | None = None
    high: float | None = None
    scale: str = "linear"
    distribution: str | None = None
    mean: float | None = None
    sd: float | None = None
    median: float | None = None
    sigma: float | None = None
    apply: str | None = None
    levels: int | None = None
    values: tuple | None = None

    def __post_init__(self):
        if isinstance(self.path, str):
            object.__setattr__(self, "path", (self.path,))
        else:
            object.__setattr__(self, "path", tuple(self.path))
        if self.values is not None:
            object.__setattr__(self, "values", tuple(float(v) for v in self.values))
        self.check()

    # --- checks -------------------------------------------------------------------------------------------------
    def error(self, message: str, field: str | None = None, source: str | None = None) -> StudyError:
        return StudyError(message, source=source, where=f"parameter '{self.name}'", field=field)

    def check(self, source: str | None = None) -> None:
        """Raise :class:`~lineanalog.errors.StudyError` (naming the parameter and the field) for a definition that
        cannot be sampled or applied."""
        if not isinstance(self.name, str) or not self.name.strip() or "/" in self.name:
            raise StudyError(f"a parameter needs a name without '/', got {self.name!r}", source=source,
                             where="parameter", field="name")
        fields = set()
        for path in self.path:
            kind, _, field = parse_path(path, self, source)
            fields.add((kind if kind in ("blood", "source") else "item", field))
        if len({field for _, field in fields}) > 1:
            raise self.error("the paths of one parameter must all name the same field, got "
                             + ", ".join(repr(p) for p in self.path), "path", source)
        if self.apply is not None and self.apply not in APPLY:
            raise self.error(f"must be one of {', '.join(APPLY)}, got {self.apply!r}", "apply", source)
        if self.apply == "value" and any(parse_path(p, self, source)[2] in PROFILE_FIELDS for p in self.path):
            raise self.error("a profile field (stiffness, young_modulus, wave_speed, area) applies as a factor only",
                             "apply", source)
        if self.scale not in SCALES:
            raise self.error(f"must be one of {', '.join(SCALES)}, got {self.scale!r}", "scale", source)
        if self.distribution is not None and self.distribution not in DISTRIBUTIONS:
            raise self.error(f"must be one of {', '.join(DISTRIBUTIONS)}, got {self.distribution!r}",
                             "distribution", source)
        for key in ("low", "high", "mean", "sd", "median", "sigma"):
            value = getattr(self, key)
            if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise self.error(f"must be a finite number, got {value!r}", key, source)
        kind = self.distribution or "uniform"
        if self.values is not None:
            if not self.values or not all(math.isfinite(v) for v in self.values):
                raise self.error("must be a non-empty list of finite numbers", "values", source)
            if len(set(self.values)) != len(self.values):
                raise self.error("the levels must differ from each other", "values", source)
        if self.levels is not None and not (isinstance(self.levels, int) and not isinstance(self.levels, bool)
                                            and self.levels >= 1):
            raise self.error(f"must be a positive integer, got {self.levels!r}", "levels", source)
        if kind == "uniform":
            for key in ("mean", "sd", "median", "sigma"):
                if getattr(self, key) is not None:
                    raise self.error(f"'{key}' belongs to distribution 'normal' or 'lognormal'", key, source)
            if self.low is None or self.high is None:
                if self.values is not None:
                    return
                missing = "low" if self.low is None else "high"
                raise self.error("a range needs low and high (or a distribution, or grid values)", missing, source)
            if not self.low < self.high:
                raise self.error(f"low ({self.low:g}) must be below high ({self.high:g})", "low", source)
            if self.scale == "log" and not self.low > 0:
                raise self.error(f"must be positive for scale = 'log', got {self.low:g}", "low", source)
            return
        if self.scale != "linear":
            raise self.error("scale belongs to a range; a distribution has its own shape", "scale", source)
        centre, spread = ("mean", "sd") if kind == "normal" else ("median", "sigma")
        for key in {"normal": ("median", "sigma"), "lognormal": ("mean", "sd")}[kind]:
            if getattr(self, key) is not None:
                raise self.error(f"'{key}' does not belong to distribution '{kind}' (it takes {centre} and "
                                 f"{spread})", key, source)
        for key in (centre, spread):
            if getattr(self, key) is None:
                raise self.error(f"distribution '{kind}' needs {centre} and {spread}", key, source)
        if not getattr(self, spread) > 0:
            raise self.error(f"must be positive, got {getattr(self, spread):g}", spread, source)
        if kind == "lognormal":
            if not self.median > 0:
                raise self.error(f"must be positive, got {self.median:g}", "median", source)
            if self.low is not None and not self.low > 0:
                raise self.error(f"a lognormal's truncation must be positive, got {self.low:g}", "low", source)
        if self.low is not None and self.high is not None and not self.low < self.high:
            raise self.error(f"low ({self.low:g}) must be below high ({self.high:g})", "low", source)

    # --- values ----------------------------------------------------------------------------------------------------
    @property
    def default_apply(self) -> str:
        if self.apply is not None:
            return self.apply
        fields = [parse_path(p, self)[2] for p in self.path]
        return "factor" if fields and fields[0] in PROFILE_FIELDS else "value"

    @property
    def dimension(self) -> str:
        """The dimension of the parameter's values: "dimensionless" for a factor or a free parameter."""
        if not self.path or self.default_apply == "factor":
            return "dimensionless"
        kind, _, field = parse_path(self.path[0], self)
        return FIELDS[kind][field]

    def ppf(self, u) -> np.ndarray:
        """The values at the probabilities ``u`` (in (0, 1)): the inverse of the parameter's distribution function.

        A range maps u linearly (or, on a log scale, its logarithm linearly) onto [low, high]; a normal distribution
        is scipy.stats' ``norm`` or, with bounds, ``truncnorm``; a lognormal one is ``exp`` of the normal of ln X.
        """
        u = np.asarray(u, dtype=float)
        kind = self.distribution or "uniform"
        if kind == "uniform":
            if self.scale == "log":
                a, b = math.log(self.low), math.log(self.high)
                return np.exp(a + u * (b - a))
            return self.low + u * (self.high - self.low)
        from scipy import stats

        if kind == "normal":
            loc, width = self.mean, self.sd
            low, high = self.low, self.high
        else:
            loc, width = math.log(self.median), self.sigma
            low = None if self.low is None else math.log(self.low)
            high = None if self.high is None else math.log(self.high)
        if low is None and high is None:
            x = stats.norm.ppf(u, loc=loc, scale=width)
        else:
            a = -np.inf if low is None else (low - loc) / width
            b = np.inf if high is None else (high - loc) / width
            x = stats.truncnorm.ppf(u, a, b, loc=loc, scale=width)
        return x if kind == "normal" else np.exp(x)

    def grid(self) -> np.ndarray:
        """The levels of a grid: ``values``, else ``levels`` (default 3) over the range in its scale, or at the
        quantiles (k + 1/2)/levels of a distribution."""
        if self.values is not None:
            return np.asarray(self.values, dtype=float)
        n = 3 if self.levels is None else self.levels
        if (self.distribution or "uniform") == "uniform":
            if n == 1:
                return self.ppf([0.5])
            return self.ppf(np.linspace(0.0, 1.0, n))
        return self.ppf((np.arange(n) + 0.5) / n)

    def describe(self) -> str:
        """One line: the range or distribution, in SI (or as a factor)."""
        kind = self.distribution or "uniform"
        if self.values is not None and self.low is None:
            body = "levels " + ", ".join(f"{v:.4g}" for v in self.values)
        elif kind == "uniform":
            body = f"{self.low:.4g} to {self.high:.4g}" + (" (log)" if self.scale == "log" else "")
        elif kind == "normal":
            body = f"normal mean {self.mean:.4g}, sd {self.sd:.4g}"
        else:
            body = f"lognormal median {self.median:.4g}, sigma {self.sigma:.4g}"
        if kind != "uniform" and (self.low is not None or self.high is not None):
            body += f", truncated to [{_bound(self.low, '-inf')}, {_bound(self.high, 'inf')}]"
        what = ", ".join(self.path) if self.path else "(free)"
        how = "x" if self.default_apply == "factor" and self.path else ""
        unit = ""
        if self.dimension != "dimensionless":
            from lineanalog.model.units import UNITS

            unit = " " + next(iter(UNITS[self.dimension]))
        return f"{self.name}: {what} {how}{body}{unit}".replace("  ", " ")


def _bound(value, infinite) -> str:
    return infinite if value is None else f"{value:.4g}"


def parse_path(path: str, parameter: Parameter | None = None, source: str | None = None) -> tuple[str, str, str]:
    """(kind, selector, field) of a path; :class:`~lineanalog.errors.StudyError` for one that names no field."""
    where = f"parameter '{parameter.name}'" if parameter is not None else "parameter"

    def error(message):
        return StudyError(f"{message} (path {path!r})", source=source, where=where, field="path")

    if not isinstance(path, str) or "." not in path:
        raise error("a path is kind.items.field (vessel, termination), blood.field or source.inflow.field")
    kind, rest = path.split(".", 1)
    if kind not in FIELDS:
        raise error(f"unknown kind '{kind}'; paths start with {', '.join(FIELDS)}")
    if kind == "blood":
        selector, field = "", rest
    elif kind == "source":
        if not rest.startswith("inflow.") or rest.count(".") != 1:
            raise error(f"the source's parameters are source.inflow.{{{', '.join(FIELDS['source'])}}}")
        selector, field = "inflow", rest.split(".", 1)[1]
    else:
        if "." not in rest:
            raise error(f"a {kind} path is {kind}.<names or glob>.<field>")
        selector, field = rest.rsplit(".", 1)
        if not selector:
            raise error(f"no {kind} named before the field")
    if field not in FIELDS[kind]:
        raise error(f"unknown {kind} field '{field}'; {kind} fields are: {', '.join(FIELDS[kind])}")
    return kind, selector, field


def field_dimension(parameter: Parameter) -> str:
    """The dimension in which the study file gives the parameter's numbers (see :attr:`Parameter.dimension`)."""
    return parameter.dimension


def _is_glob(selector: str) -> bool:
    return any(c in selector for c in "*?[")


def resolve(parameter: Parameter, network, source: str | None = None) -> list[Target]:
    """The fields ``parameter`` changes in ``network``; :class:`~lineanalog.errors.StudyError` (naming the parameter
    and its path) when a path names nothing, or an item without the field."""
    apply = parameter.default_apply
    targets = []
    for path in parameter.path:
        kind, selector, field = parse_path(path, parameter, source)

        def error(message, path=path):
            return parameter.error(f"{message} (path {path!r})", "path", source)

        if network is None:
            raise error("the study has no network, so only free parameters (no path) can be used")
        if kind == "blood":
            targets.append(Target("blood", "", field, apply))
            continue
        if kind == "source":
            targets.append(Target("source", "", field, apply))
            continue
        items = network.vessel_names if kind == "vessel" else list(network.terminations)
        noun = "vessel" if kind == "vessel" else "termination node"
        has = (lambda name, field=field: _vessel_has(network.vessel(name), field)) if kind == "vessel" else \
            (lambda name, field=field: _termination_has(network.terminations[name], field))
        if _is_glob(selector):
            matched = [name for name in items if fnmatch.fnmatchcase(name, selector)]
            if not matched:
                raise error(f"no {noun} matches '{selector}'; {noun}s are: {_listing(items)}")
            chosen = [name for name in matched if has(name)]
            if not chosen:
                raise error(f"none of the {len(matched)} {noun}s matching '{selector}' has a field '{field}' "
                            f"({_listing(matched)})")
        else:
            if selector not in items:
                raise error(f"no {noun} named '{selector}'; {noun}s are: {_listing(items)}")
            if not has(selector):
                what = (network.vessel(selector).wall if kind == "vessel" else
                        network.terminations[selector].kind)
                raise error(f"{noun} '{selector}' ({what}) has no field '{field}'")
            chosen = [selector]
        targets += [Target(kind, name, field, apply) for name in chosen]
    return targets


def _vessel_has(vessel, field: str) -> bool:
    return field not in WALL_FIELDS or field in vessel.wall_parameters


def _termination_has(termination, field: str) -> bool:
    return field in {f.name for f in dataclasses.fields(termination)} if dataclasses.is_dataclass(termination) \
        else False


def _listing(items, limit=8) -> str:
    items = [f"'{i}'" for i in items]
    return ", ".join(items[:limit]) + (f" and {len(items) - limit} more" if len(items) > limit else "")


def check_overlaps(parameters, resolved: dict, source: str | None = None) -> None:
    """No field may be changed by two parameters (the order of application would matter); ``blood.*`` counts as
    every vessel's field of that name."""
    owner = {}
    for parameter in parameters:
        for target in resolved[parameter.name]:
            keys = [(target.kind, target.name, target.field)]
            if target.kind == "blood":
                keys = [("vessel", "*", target.field)]
            elif target.kind == "vessel" and target.field in FIELDS["blood"]:
                keys.append(("vessel", "*", target.field))
            for key in keys:
                if key in owner and owner[key][0] != parameter.name:
                    other, first = owner[key]
                    raise parameter.error(f"{target.describe()} is changed by parameter '{other}' already ("
                                          f"{first.describe()}); each field may belong to one parameter", "path",
                                          source)
                owner.setdefault(key, (parameter.name, target))
    beat = [p for p in parameters if any(t.kind == "source" for t in resolved[p.name])]
    if len({t.field for p in beat for t in resolved[p.name]}) == 3:
        raise beat[-1].error("stroke_volume, heart_rate and cardiac_output of the inflow cannot all vary: any two "
                             "fix the third", "path", source)


# --- applying a parameter set -------------------------------------------------------------------------------------
def _scaled(profile: pr.Profile, factor: float) -> pr.Profile:
    """``factor`` × ``profile``: a constant stays a constant and a product takes the factor into its own, so that
    the cells' closed-form integrals still apply; any other profile becomes :func:`~lineanalog.model.profiles.Power`
    (profile, 1, factor)."""
    if isinstance(profile, pr.Constant):
        return pr.Constant(profile.value * factor, profile.length)
    if isinstance(profile, pr.Product):
        return pr.Product(profile.factors, profile.factor * factor, profile.length)
    return pr.Power(profile, 1.0, factor)


def _stretched(profile: pr.Profile, factor: float) -> pr.Profile:
    """``profile`` over a vessel ``factor`` times as long: the value at s·factor is the old value at s."""
    length = profile.length * factor
    if isinstance(profile, (pr.Constant, pr.Linear, pr.Exponential)):
        return dataclasses.replace(profile, length=length)
    if isinstance(profile, pr.Polynomial):
        return dataclasses.replace(profile, scale=profile.scale * factor, length=length)
    if isinstance(profile, pr.Table):
        return pr.Table(tuple(p * factor for p in profile.positions), profile.values, profile.interpolation, length)
    if isinstance(profile, pr.Product):
        return pr.Product(tuple((_stretched(p, factor), e) for p, e in profile.factors), profile.factor, length)
    raise VariantError(f"a {type(profile).__name__} profile cannot be stretched")


def _checked(value: float, rule: str, what: str) -> float:
    """``value`` if it satisfies ``rule`` ("positive", "nonnegative", "finite"), else a :class:`VariantError`."""
    ok = math.isfinite(value) and (rule == "finite" or (value > 0 if rule == "positive" else value >= 0))
    if not ok:
        raise VariantError(f"{what}: must be {'a finite number' if rule == 'finite' else rule}, got {value:.6g}")
    return value


_SCALAR_RULES = {"length": "positive", "density": "positive", "viscosity": "nonnegative", "relaxation_time":
                 "nonnegative", "retardation_time": "nonnegative", "phase_angle": "nonnegative",
                 "conductance_per_length": "nonnegative", "resistance": "positive", "r1": "nonnegative",
                 "r2": "nonnegative", "compliance": "nonnegative", "outflow_pressure": "finite",
                 "stroke_volume": "positive"}


def _new_value(old: float, value: float, apply: str) -> float:
    return old * value if apply == "factor" else value


def apply_parameters(network, inflow, assignments, *, label: str = "", rescale_method: str = "pwdb"):
    """The network (and inflow) of one variant.

    Parameters
    ----------
    network : Network
        The base network.
    inflow : (t, Q) or None
        The inflow of the periodic analysis (SI arrays), or None when the study needs none.
    assignments : list of (Parameter name, value, list of Target)
        What to change.
    label : str
        Names the variant in the network's ``origin`` (messages of the checks and solves name it).
    rescale_method : str
        Of :func:`~lineanalog.time.inflow.rescale_inflow`, for the stroke volume.

    Returns
    -------
    (Network, inflow)
        Vessels and terminations replaced by :func:`dataclasses.replace`; the network checked
        (:meth:`~lineanalog.model.network.Network.check`, on construction).

    Raises
    ------
    VariantError
        A value the network cannot take, naming the parameter, its value and the field.
    """
    vessels = {v.name: v for v in network.vessels}
    changes = {name: {} for name in vessels}
    terminations = dict(network.terminations)
    sites = dict(network.sites)
    network_fields = {}
    beat = {}  # the inflow's targets: stroke volume, heart rate, cardiac output, applied together below
    for name, value, targets in assignments:
        value = float(value)
        try:
            for target in targets:
                what = target.describe()
                if target.apply == "factor":
                    _checked(value, "positive", f"{what}: the factor")
                if target.kind == "vessel":
                    _apply_vessel(vessels, changes, sites, target, value, what)
                elif target.kind == "termination":
                    old = terminations[target.name]
                    new = _checked(_new_value(getattr(old, target.field), value, target.apply),
                                   _SCALAR_RULES[target.field], what)
                    terminations[target.name] = dataclasses.replace(old, **{target.field: new})
                elif target.kind == "blood":
                    old = getattr(network, target.field)
                    new = _checked(_new_value(old, value, target.apply), _SCALAR_RULES[target.field], what)
                    network_fields[target.field] = new
                    for vessel_name in vessels:
                        vessel_old = getattr(vessels[vessel_name], target.field)
                        changes[vessel_name][target.field] = (new if target.apply == "value"
                                                              else vessel_old * value)
                else:  # source.inflow.<field>
                    beat[target.field] = (value, target.apply, f"parameter '{name}' = {value:.6g}: {what}")
        except VariantError as error:
            raise VariantError(f"parameter '{name}' = {value:.6g}: {error}") from None
    if beat:
        inflow = _rescaled_inflow(inflow, beat, rescale_method)
    for name, change in changes.items():
        if change:
            vessels[name] = dataclasses.replace(vessels[name], **change)
    for name, vessel in vessels.items():
        if vessel.viscous != "none" and not vessel.viscosity > 0:
            raise VariantError(f"vessel '{name}', field 'viscosity': viscous model '{vessel.viscous}' needs a "
                               f"positive viscosity, got {vessel.viscosity:.6g}")
    for node, termination in terminations.items():
        if isinstance(termination, Windkessel) and not termination.r1 + termination.r2 > 0:
            raise VariantError(f"termination at node '{node}': r1 + r2 must be positive, got "
                               f"{termination.r1 + termination.r2:.6g}")
        if isinstance(termination, Resistance) and not termination.resistance > 0:  # pragma: no cover - caught above
            raise VariantError(f"termination at node '{node}': the resistance must be positive")
    origin = f"{network.origin} [{label}]" if label else network.origin
    variant = dataclasses.replace(network, vessels=[vessels[v.name] for v in network.vessels],
                                  terminations=terminations, sites=sites, origin=origin, check_on_init=True,
                                  **network_fields)
    return variant, inflow


def _apply_vessel(vessels, changes, sites, target, value, what):
    vessel = vessels[target.name]
    change = changes[target.name]
    field = target.field
    if field in PROFILE_FIELDS:
        attribute, power = PROFILE_FIELDS[field]
        current = change.get(attribute, getattr(vessel, attribute))
        change[attribute] = _scaled(current, value ** power)
    elif field == "length":
        factor = value if target.apply == "factor" else value / vessel.length
        _checked(factor * vessel.length, "positive", what)
        change["length"] = vessel.length * factor if target.apply == "factor" else value
        for attribute in ("area", "stiffness"):
            change[attribute] = _stretched(change.get(attribute, getattr(vessel, attribute)), factor)
        for label, (name, s) in list(sites.items()):
            if name == vessel.name:
                sites[label] = (name, s * factor)
    elif field in WALL_FIELDS:
        parameters = dict(change.get("wall_parameters", vessel.wall_parameters))
        parameters[field] = _checked(_new_value(parameters[field], value, target.apply), _SCALAR_RULES[field], what)
        if parameters.get("retardation_time", math.inf) < parameters.get("relaxation_time", 0.0):
            raise VariantError(f"{what}: retardation_time must be at least relaxation_time")
        change["wall_parameters"] = parameters
    else:
        change[field] = _checked(_new_value(getattr(vessel, field), value, target.apply), _SCALAR_RULES[field],
                                 what)


def _rescaled_inflow(inflow, beat, method):
    """The inflow with the beat's targets (field → (value, apply, what)), in one rescaling: the PWDB rule's
    ejection time depends on the stroke volume and the heart rate together, so applying them one after the other
    would not give the same beat."""
    from lineanalog.time.inflow import inflow_summary, rescale_inflow

    t, q = inflow
    now = inflow_summary(t, q)
    current = {"stroke_volume": now.stroke_volume, "heart_rate": now.heart_rate, "cardiac_output": now.mean_flow}
    targets = {field: _checked(current[field] * value if apply == "factor" else value, "positive", what)
               for field, (value, apply, what) in beat.items()}
    try:
        rescaled = rescale_inflow(t, q, method=method, **targets)
    except LineanalogError as error:
        whats = "; ".join(what for _, _, what in beat.values())
        raise VariantError(f"{whats}: {error}") from None
    return rescaled.t, rescaled.q
