r"""Hardware-style electrical analogues: a fixed number of cells per segment, element values fixed at one frequency.

The analogues of Noordergraaf and Westerhof [1]_ represented each arterial segment by a few lumped cells whose
resistance R, inductance L, capacitance C and leakage conductance G were chosen once, at a design frequency
ω_d, and then held for every frequency.  Per unit length, from Womersley's series impedance z'(ω)
(:func:`lineanalog.physics.losses.womersley_series_impedance_per_length`) and the wall's shunt admittance y'(ω):

=======  =================================  ===========================================  =========================
symbol   meaning                            design value                                 SI unit
=======  =================================  ===========================================  =========================
R'       series resistance per length       Re z'(ω_d)                                   Pa·s/m⁴
L'       series inertance per length        Im z'(ω_d) / ω_d; at ω_d = 0 the limit       Pa·s²/m⁴
                                            (4/3) ρ/A0 (Womersley's low-frequency term)
C'       compliance per length              1/E, the static compliance                   m⁴/(Pa·m)
G'       leakage conductance per length     ω_d C' tan φ(ω_d) (Westerhof et al.),        m⁴/(Pa·s·m)
                                            φ the wall's loss angle at ω_d
=======  =================================  ===========================================  =========================

Each cell then has Z_k(ω) = R_k + jω L_k and Y_k(ω) = G_k + jω C_k, exact at ω = ω_d (for an elastic wall, and
for the phase of a viscoelastic one) and approximate elsewhere.  :class:`AnalogueCircuit` is a
:class:`~lineanalog.circuit.cells.Circuit` with those element values, so the ordinary solver, the SPICE exporter
(:mod:`lineanalog.io.spice`) and every derived quantity work on it unchanged.

The comparison of an analogue with the frequency-exact network and the continuous line is
:mod:`lineanalog.analysis.analogue`.

References
----------
.. [1] N. Westerhof, F. Bosman, C. J. De Vries and A. Noordergraaf, "Analog studies of the human systemic arterial
   tree", J. Biomech. 2:121-143, 1969.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from lineanalog.circuit.cells import CellKinds, Circuit, build_circuit
from lineanalog.errors import LineanalogError
from lineanalog.model.network import CELL_SHAPES, Discretisation, Network
from lineanalog.physics import losses
from lineanalog.physics.special import sinhc, tanhc

__all__ = ["AnalogueCircuit", "analogue_circuit", "design_per_length", "with_cells", "with_womersley"]


# --- element values at the design frequency ------------------------------------------------------------------------
def design_per_length(vessel, area, compliance_per_length, omega_design: float):
    """Per-length design values (R', L', G', C') of ``vessel`` at areas ``area`` (m²) and compliances C' (m²/Pa).

    R' and L' come from the vessel's viscous model at ω_d (Womersley: Re z'(ω_d) and Im z'(ω_d)/ω_d; at ω_d = 0 the
    exact limits R' = 8πμ/A0² and L' = (4/3)ρ/A0), C' is the static compliance, and G' is the leakage
    conductance that gives the shunt the wall's loss angle φ at ω_d (Westerhof et al.;
    :func:`lineanalog.physics.losses.westerhof_leakage_conductance_per_length`).  An elastic wall has G' = 0; the
    ``"conductance"`` wall keeps its own G'.

    Returns
    -------
    tuple of numpy.ndarray
        (R', L', G', C'), each the shape of ``area``.
    """
    area = np.asarray(area, dtype=float)
    compliance = np.asarray(compliance_per_length, dtype=float) * np.ones_like(area)
    rho, mu = vessel.density, vessel.viscosity
    if omega_design < 0 or not np.isfinite(omega_design):
        raise LineanalogError(f"the design frequency must be finite and non-negative (got {omega_design:g} rad/s)")
    if vessel.viscous == "none":
        resistance, inertance = np.zeros_like(area), rho / area
    elif vessel.viscous == "poiseuille":
        resistance, inertance = losses.poiseuille_resistance_per_length(area, mu) * np.ones_like(area), rho / area
    elif omega_design == 0:
        # Womersley's w(α) = 1 + jα²/6 + O(α⁴): Im z' / ω → (4/3) ρ/A0 as ω → 0 (see womersley_low_frequency_limit).
        resistance = losses.poiseuille_resistance_per_length(area, mu) * np.ones_like(area)
        inertance = (4.0 / 3.0) * rho / area
    else:
        z = np.asarray(losses.series_impedance_per_length(vessel.viscous, area, omega_design, rho, mu))
        resistance, inertance = z.real.copy(), z.imag / omega_design
    if vessel.wall == "elastic":
        conductance = np.zeros_like(area)
    elif vessel.wall == "conductance":
        conductance = np.full(area.shape, float(vessel.wall_parameters["conductance_per_length"]))
    elif omega_design == 0:
        conductance = np.zeros_like(area)  # G' = ω_d C' tan φ vanishes with ω_d (every such wall has finite φ)
    else:
        y = np.asarray(losses.shunt_admittance_per_length(vessel.wall, compliance, omega_design,
                                                          **vessel.wall_parameters))
        phase_angle = 0.5 * np.pi - np.angle(y)  # arg y' = π/2 − φ
        conductance = np.asarray(losses.westerhof_leakage_conductance_per_length(compliance, omega_design,
                                                                                 phase_angle)) * np.ones_like(area)
    return resistance, inertance, conductance, compliance


@dataclass
class AnalogueCircuit(Circuit):
    """A circuit whose cells have fixed R_k, L_k, C_k, G_k (values chosen at ``design_frequency``, Hz).

    ``cell_resistance`` and ``cell_inertance`` hold the design values (not the Poiseuille and ρ/A0 integrals of a
    plain :class:`~lineanalog.circuit.cells.Circuit`); ``cell_conductance`` holds G_k.  ``end_design`` maps
    (vessel index, end) to the per-length design values (R', L', G', C') at that end, used for matched
    terminations: the analogue is terminated in its own line's characteristic impedance.
    """

    design_frequency: float = 0.0
    cell_conductance: np.ndarray = field(default=None)
    end_design: dict = field(default_factory=dict)

    def cell_impedances(self, omega, cells=None) -> tuple[np.ndarray, np.ndarray]:
        """Z_k = R_k + jωL_k and Y_k = G_k + jωC_k (nf, n_cells), or of the cells ``cells`` only; exact cells get
        the hyperbolic transformation of their fixed-value uniform line."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))[:, None]
        chosen = slice(None) if cells is None else np.asarray(cells, dtype=np.int64)
        series = self.cell_resistance[chosen] + 1j * omega * self.cell_inertance[chosen]
        shunt = self.cell_conductance[chosen] + 1j * omega * self.cell_compliance[chosen]
        exact = self.cell_shape[chosen] == CELL_SHAPES.index("exact")
        if np.any(exact):
            gamma = np.sqrt(series[:, exact] * shunt[:, exact])  # sinhc, tanhc are even: any root will do
            series[:, exact] = series[:, exact] * sinhc(gamma)
            shunt[:, exact] = shunt[:, exact] * tanhc(gamma / 2.0)
        return series, shunt

    def cell_kinds(self) -> CellKinds:
        """Fixed values: Z_k = R_k + jω L_k for every cell but exact ones, Y_k = jω C_k where G_k = 0."""
        fixed = self.cell_shape != CELL_SHAPES.index("exact")
        return CellKinds(series_affine=fixed, womersley=np.zeros_like(fixed),
                         shunt_affine=fixed & (self.cell_conductance == 0))

    def end_characteristic_admittance(self, vessel_index: int, end: str, omega) -> np.ndarray:
        """sqrt((G' + jωC') / (R' + jωL')) of the fixed-value line at a vessel end; at ω = 0 the limit sqrt(G'/R')
        (or sqrt(C'/L') for a line without R' and G')."""
        r, l, g, c = self.end_design[(vessel_index, end)]
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        result = np.empty(omega.shape, dtype=complex)
        dc = omega == 0
        result[~dc] = np.sqrt((g + 1j * omega[~dc] * c) / (r + 1j * omega[~dc] * l))
        if np.any(dc):
            if r == 0 and g == 0:
                result[dc] = np.sqrt(c / l)
            elif r == 0:
                result[dc] = np.inf
            else:
                result[dc] = np.sqrt(g / r)
        return result

    def cutoff_frequency(self) -> np.ndarray:
        f_c = 1.0 / (np.pi * np.sqrt(self.cell_inertance * self.cell_compliance))
        return np.where(self.cell_shape == CELL_SHAPES.index("exact"), np.inf, f_c)


def analogue_circuit(network: Network, design_frequency: float, *, cells=None, shape: str | None = None,
                     f_max: float | None = None) -> AnalogueCircuit:
    """The hardware-style circuit of ``network``: element values fixed at ``design_frequency`` (Hz).

    Parameters
    ----------
    network : Network
    design_frequency : float
        f_d in Hz (0 allowed: the steady-flow limits).
    cells : int or mapping, optional
        Cells per segment: one count for every vessel, or {vessel name: count} (a segment table); vessels not named
        keep the network's rule.  Default: the network's own discretisation.
    shape : str, optional
        Cell shape for every vessel (default: the network's; the classic analogues used ``"gamma"``).
    f_max : float, optional
        Highest frequency for the network's cells-per-wavelength rule (default its highest analysis frequency).

    Notes
    -----
    Each cell's values are the per-length design values (:func:`design_per_length`) at the cell's effective area
    A_k = ρh/L_k (the harmonic mean, as the per-frequency lossy cells use) times the cell length h; the compliance
    is the exact cell integral C_k = ∫ds/E.  Vessels without viscous losses keep L_k = ∫ρ/A0 ds exactly.
    """
    if cells is not None or shape is not None:
        network = with_cells(network, cells, shape)
    base = build_circuit(network, f_max, warn_cutoff=False)
    omega_design = 2.0 * np.pi * float(design_frequency)
    resistance = base.cell_resistance.copy()
    inertance = base.cell_inertance.copy()
    conductance = np.zeros_like(base.cell_compliance)
    end_design = {}
    for vi, vessel in enumerate(network.vessels):
        cells_slice = base.layouts[vi].cells
        h = base.cell_length[cells_slice]
        area = vessel.density * h / base.cell_inertance[cells_slice]
        compliance = base.cell_compliance[cells_slice] / h
        r, l, g, _ = design_per_length(vessel, area, compliance, omega_design)
        if vessel.viscous == "poiseuille":
            r = base.cell_resistance[cells_slice] / h  # the exact cell integral, as the per-frequency circuit uses
        if vessel.viscous in ("none", "poiseuille"):
            l = base.cell_inertance[cells_slice] / h
        resistance[cells_slice], inertance[cells_slice], conductance[cells_slice] = r * h, l * h, g * h
        for end, s in (("proximal", 0.0), ("distal", vessel.length)):
            values = design_per_length(vessel, vessel.area(np.array([s])),
                                       1.0 / vessel.stiffness(np.array([s])), omega_design)
            end_design[(vi, end)] = tuple(float(v[0]) for v in values)
    fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(Circuit)}
    fields.update(cell_resistance=resistance, cell_inertance=inertance)
    return AnalogueCircuit(**fields, design_frequency=float(design_frequency), cell_conductance=conductance,
                           end_design=end_design)


# --- network transformations -------------------------------------------------------------------------------------
def with_cells(network: Network, cells=None, shape: str | None = None) -> Network:
    """``network`` with a fixed number of cells per segment and/or one cell shape for every vessel.

    ``cells`` is an int (every vessel) or a mapping {vessel name: count}; unknown names raise
    :class:`~lineanalog.errors.LineanalogError` listing the vessels.  Set as each vessel's own discretisation
    override, in place of any rule the vessel had, so it holds whatever the network's default discretisation
    and the vessel's own overrides said (the validation's ``with_cells(network, shape, cells)``, deprecated,
    comes here).
    """
    if shape is not None and shape not in CELL_SHAPES:
        raise LineanalogError(f"unknown cell shape {shape!r}; expected one of {', '.join(CELL_SHAPES)}")
    if isinstance(cells, Mapping):
        unknown = sorted(set(cells) - set(network.vessel_names))
        if unknown:
            raise LineanalogError(f"segment table names vessels not in {network.origin}: {', '.join(unknown)}; "
                                  f"vessels are: {', '.join(network.vessel_names)}")
        counts = dict(cells)
    elif cells is None:
        counts = {}
    else:
        counts = {name: cells for name in network.vessel_names}
    vessels = []
    for vessel in network.vessels:
        override = dict(vessel.discretisation)
        if vessel.name in counts:
            n = int(counts[vessel.name])
            if n < 1:
                raise LineanalogError(f"vessel '{vessel.name}': cells per segment must be at least 1 (got {n})")
            for key in Discretisation.RULES:
                override.pop(key, None)
            override["cells"] = n
        if shape is not None:
            override["shape"] = shape
        vessels.append(dataclasses.replace(vessel, discretisation=override))
    return dataclasses.replace(network, vessels=vessels, check_on_init=False)


def with_womersley(network: Network, viscosity: float | None = None) -> Network:
    """``network`` with Womersley's series impedance in every vessel (walls unchanged).

    ``viscosity`` (Pa·s) replaces the blood viscosity; without it the netlist's must be positive.
    """
    mu = network.viscosity if viscosity is None else float(viscosity)
    if not mu > 0:
        raise LineanalogError(f"{network.origin}: [blood] viscosity is {mu:g} Pa·s; Womersley's impedance needs a "
                              "positive viscosity (give one in the netlist or with --viscosity)")
    vessels = [dataclasses.replace(v, viscous="womersley", viscosity=mu) for v in network.vessels]
    return dataclasses.replace(network, vessels=vessels, viscosity=mu, check_on_init=False)
