"""A vessel: a fluid-filled elastic tube between two named nodes, with properties that vary along it.

Quantities per unit length (flow analogue; pressure ↔ voltage, volume flow ↔ current):

=========================  ======  ===========================  ==============
name                       symbol  formula                      SI unit
=========================  ======  ===========================  ==============
``area``                   A0      rest lumen area              m²
``stiffness``              E       ∂p/∂A at A0 (paper, eq. 11)  Pa/m²
``wave_speed``             c       sqrt(A0 E / rho)             m/s
``inertance_per_length``   L'      rho / A0                     Pa·s²/m⁴
``compliance_per_length``  C'      1 / E                        m²/Pa
``characteristic_imp...``  Z0      rho c / A0 = sqrt(L'/C')     Pa·s/m³
=========================  ======  ===========================  ==============

The paper's "local impedance" c/A0 is Z0/rho.  Losses (viscous series impedance, viscoelastic wall) are named by
model strings and evaluated by :mod:`lineanalog.physics.losses`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from lineanalog.model.profiles import Profile

__all__ = ["Vessel", "vessel_of", "WALL_LAWS", "VISCOUS_MODELS", "WALL_MODELS", "stiffness_from_wall"]

WALL_LAWS = ("moens-korteweg", "thin-wall-incompressible")

VISCOUS_MODELS = ("none", "poiseuille", "womersley")
"""A vessel's viscous (series) loss models, computed by
:func:`lineanalog.physics.losses.series_impedance_per_length`."""

WALL_MODELS = ("elastic", "voigt", "constant-phase", "conductance", "standard-linear-solid")
"""A vessel's wall (shunt) models, computed by :func:`lineanalog.physics.losses.shunt_admittance_per_length`."""
"""Wall laws relating Young's modulus E_w and thickness h to the wave speed:
``moens-korteweg``: c² = E_w h / (2 rho r); ``thin-wall-incompressible``: c² = 2 E_w h / (3 rho r) (the form the
2015 1-D benchmark uses, from beta = (4/3) sqrt(pi) E_w h / A0)."""


def stiffness_from_wall(law: str, young_modulus, thickness, area):
    """E = ∂p/∂A from wall properties, E = rho c² / A0 with c from the named ``law`` (see :data:`WALL_LAWS`)."""
    radius = np.sqrt(area / np.pi)
    if law == "moens-korteweg":
        return young_modulus * thickness / (2.0 * radius * area)
    if law == "thin-wall-incompressible":
        return 2.0 * young_modulus * thickness / (3.0 * radius * area)
    raise ValueError(f"unknown wall law {law!r}; expected one of {', '.join(WALL_LAWS)}")


@dataclass(frozen=True)
class Vessel:
    """One vessel (a network edge), oriented from ``proximal`` to ``distal``; s runs from 0 to ``length``.

    Parameters
    ----------
    name, proximal, distal : str
        Vessel name and the nodes at s = 0 and s = length.
    length : float
        Length in m.
    area : Profile
        Rest area A0(s) in m².
    stiffness : Profile
        E(s) = ∂p/∂A in Pa/m² (however the netlist gave it).
    density, viscosity : float
        Blood density (kg/m³) and dynamic viscosity (Pa·s).
    viscous : str
        Series loss model: ``"none"``, ``"poiseuille"`` or ``"womersley"`` (:data:`VISCOUS_MODELS`).
    wall : str
        Wall model: ``"elastic"``, ``"voigt"``, ``"constant-phase"`` or ``"conductance"``.
    wall_parameters : dict
        Parameters of the wall model in SI (``relaxation_time``, ``phase_angle``, ``conductance_per_length``).
    discretisation : dict
        Per-vessel overrides of the network's discretisation (``cells``, ``cell_length``, ``cells_per_wavelength``,
        ``shape``).
    stiffness_given_as : str
        How the netlist gave stiffness (``"stiffness"``, ``"wave_speed"`` or ``"wall:<law>"``), kept for reports.
    description : str
        Free text from the netlist.
    """

    name: str
    proximal: str
    distal: str
    length: float
    area: Profile
    stiffness: Profile
    density: float
    viscosity: float = 0.0
    viscous: str = "none"
    wall: str = "elastic"
    wall_parameters: dict = field(default_factory=dict)
    discretisation: dict = field(default_factory=dict)
    stiffness_given_as: str = "stiffness"
    description: str = ""

    # --- local quantities -------------------------------------------------------------------------------------
    def wave_speed(self, s):
        """c(s) = sqrt(A0 E / rho) (the paper's definition below eq. 6), m/s."""
        return np.sqrt(self.area(s) * self.stiffness(s) / self.density)

    def inertance_per_length(self, s):
        """L'(s) = rho / A0, Pa·s²/m⁴."""
        return self.density / self.area(s)

    def compliance_per_length(self, s):
        """C'(s) = 1 / E, m²/Pa."""
        return 1.0 / self.stiffness(s)

    def characteristic_impedance(self, s):
        """Lossless Z0(s) = rho c / A0, Pa·s/m³."""
        return self.density * self.wave_speed(s) / self.area(s)

    def characteristic_admittance(self, s):
        """Lossless Y0(s) = A0 / (rho c), the admittance of eq. 6 generalised, m³/(Pa·s)."""
        return 1.0 / self.characteristic_impedance(s)

    @property
    def is_lossless(self) -> bool:
        return self.viscous == "none" and self.wall == "elastic"

    # --- integrals ---------------------------------------------------------------------------------------------
    def inertance(self, s_from=0.0, s_to=None):
        """∫ rho / A0 ds over [s_from, s_to] (default: the whole vessel), Pa·s²/m³."""
        s_to = self.length if s_to is None else s_to
        return self.density * self.area.integrate_inverse(s_from, s_to)

    def compliance(self, s_from=0.0, s_to=None):
        """∫ ds / E over [s_from, s_to] (default: the whole vessel), m³/Pa."""
        s_to = self.length if s_to is None else s_to
        return self.stiffness.integrate_inverse(s_from, s_to)

    def poiseuille_resistance(self, s_from=0.0, s_to=None):
        """∫ 8 pi mu / A0² ds over [s_from, s_to], Pa·s/m³ (the steady viscous resistance)."""
        s_to = self.length if s_to is None else s_to
        form = _power(self.area, -2.0)
        if form is not None:  # a power of a line: closed form (PowerForm.integral)
            return 8.0 * np.pi * self.viscosity * form.integral(s_from, s_to)
        return 8.0 * np.pi * self.viscosity * self.area.integrate(lambda s: self.area.evaluate(s) ** -2.0,
                                                                  s_from, s_to)

    def steady_resistance(self):
        """Resistance to steady flow: Poiseuille's for viscous models, 0 for inviscid vessels."""
        return 0.0 if self.viscous == "none" else float(self.poiseuille_resistance()[0])

    def transit_time(self, s_from=0.0, s_to=None):
        """Front travel time ∫ ds / c(s) (the step-wave result below eq. 10), s."""
        s_to = self.length if s_to is None else s_to
        area, stiffness = _power(self.area, -0.5), _power(self.stiffness, -0.5)
        slowness = area.times(stiffness) if area is not None and stiffness is not None else None
        if slowness is not None:  # 1/c = sqrt(rho) (A0 E)^-1/2, a power of one line: closed form
            return np.sqrt(self.density) * slowness.integral(s_from, s_to)
        # split at the kinks of both profiles: a table stiffness's knots, straddled, had the quadrature refine to
        # its depth limit there
        kinks = np.union1d(self.area.breakpoints(), self.stiffness.breakpoints())
        return self.area.integrate(lambda s: 1.0 / self.wave_speed(s), s_from, s_to, kinks=kinks)

    def wavelengths(self, frequency: float) -> float:
        """Number of wavelengths in the vessel at ``frequency`` Hz: ∫ f / c(s) ds."""
        return float(frequency * self.transit_time()[0])


_FIELD_NAMES = frozenset(f.name for f in fields(Vessel))


def vessel_of(values: dict) -> Vessel:
    """``Vessel(**values)`` where ``values`` gives every field, made without the frozen dataclass's ``__init__``
    (fourteen assignments through ``object.__setattr__``: 3–4 µs of the 15–20 µs that reading a vessel takes),
    for readers of many vessels.  The same object (equal, the same repr and attributes); ``dataclasses.replace``
    of it goes through ``__init__`` as always.

    >>> from lineanalog.model.profiles import Constant
    >>> values = dict(name="a", proximal="p", distal="d", length=0.1, area=Constant(1e-4, 0.1),
    ...               stiffness=Constant(1e8, 0.1), density=1050.0, viscosity=0.0, viscous="none", wall="elastic",
    ...               wall_parameters={}, discretisation={}, stiffness_given_as="stiffness", description="")
    >>> vessel_of(values) == Vessel(**values)
    True
    """
    if values.keys() != _FIELD_NAMES:
        raise TypeError(f"vessel_of needs every field of Vessel, exactly: {sorted(_FIELD_NAMES ^ values.keys())} "
                        "missing or unknown")
    vessel = object.__new__(Vessel)
    vessel.__dict__.update(values)
    return vessel


def _power(profile, exponent: float):
    """``profile ** exponent`` as a :class:`~lineanalog.model.profiles.PowerForm`, or None where it is none."""
    form = profile.power_form()
    return form.raised(exponent) if form is not None else None
