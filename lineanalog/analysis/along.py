"""Along-vessel results normalised the paper's way: |P/Pr|, |V/Vr|, a_p/c_r and a_v/c_r against x.

The subscript r is the distal end of the vessel (x = 0, s = l), the matched end of the paper's Figs. 5 and 6;
V = Q / A0; the apparent phase velocities follow eq. 22, a = −ω (dθ/dx)⁻¹, positive for a wave travelling
distally (e^{+jωt}); λ_r = 2π c_r / ω.

One class, :class:`AlongVessel`, holds the samples and computes the four quantities.  It is built either from the
reference solver (:meth:`AlongVessel.from_line`, phase gradients exact from eqs. 1 and 12) or from a solved network
(:meth:`AlongVessel.from_solution`: pressures at the circuit's pressure nodes, flows interpolated to the same
positions, the phase unwrapped along s and differentiated by second-order finite differences on the non-uniform
grid), so the two are normalised and compared identically.

Examples
--------
>>> import lineanalog
>>> from lineanalog.analysis.along import AlongVessel
>>> net = lineanalog.examples.load("fig5-tube")
>>> sol = lineanalog.solve(net, f=[200 / 6.283185307179586])
>>> along = AlongVessel.from_solution(sol, "tube")
>>> round(float(along.pressure_ratio[0, -1]), 12), float(along.x[-1])
(1.0, 0.0)
>>> bool(abs(along.pressure_phase_velocity[0, -1] - 1.0) < 0.01)  # a_p → c_r at the matched end (Fig. 5c)
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lineanalog.errors import LineanalogError
from lineanalog.physics.theory import apparent_phase_velocity

__all__ = ["AlongVessel", "phase_gradient"]


def phase_gradient(values, s):
    """dθ/ds of complex ``values`` (nf, n) sampled at positions ``s`` (n,), rad/m.

    The phase is unwrapped along s (the samples must be closer than half a wavelength) and differentiated with
    :func:`numpy.gradient` (``edge_order=2``): three-point Lagrange differences, second order on a non-uniform grid
    at interior and end points alike.
    """
    s = np.asarray(s, dtype=float)
    if s.size < 3:
        raise LineanalogError("the phase gradient needs at least three positions along the vessel")
    theta = np.unwrap(np.angle(values), axis=-1)
    return np.gradient(theta, s, axis=-1, edge_order=2)


@dataclass
class AlongVessel:
    """Pressure and velocity along one vessel at one or more frequencies, and the paper's normalised quantities.

    Attributes
    ----------
    s : (n,) array
        Positions from the proximal end (m), ascending, the last at s = l.
    length : float
        l (m).
    omega : (nf,) array
        Angular frequencies (rad/s).
    pressure, velocity : (nf, n) complex
        P (Pa) and V = Q / A0 (m/s).
    reference_wave_speed : float
        c_r = c(x = 0), m/s.
    pressure_phase_slope, velocity_phase_slope : (nf, n) arrays or None
        dθ/ds of P and V if known exactly; otherwise computed by :func:`phase_gradient`.
    source : str
        Where the samples came from (for labels).
    """

    s: np.ndarray
    length: float
    omega: np.ndarray
    pressure: np.ndarray
    velocity: np.ndarray
    reference_wave_speed: float
    pressure_phase_slope: np.ndarray | None = None
    velocity_phase_slope: np.ndarray | None = None
    source: str = ""

    def __post_init__(self):
        self.s = np.asarray(self.s, dtype=float)
        self.omega = np.atleast_1d(np.asarray(self.omega, dtype=float))
        self.pressure = np.atleast_2d(self.pressure)
        self.velocity = np.atleast_2d(self.velocity)
        if not np.isclose(self.s[-1], self.length, rtol=1e-12, atol=0):
            raise LineanalogError("along-vessel samples must end at the distal end s = l (the reference x = 0)")
        if self.pressure_phase_slope is None:
            self.pressure_phase_slope = phase_gradient(self.pressure, self.s)
        if self.velocity_phase_slope is None:
            self.velocity_phase_slope = phase_gradient(self.velocity, self.s)

    # --- constructors -------------------------------------------------------------------------------------------
    @classmethod
    def from_line(cls, line):
        """From a :class:`lineanalog.physics.theory.LineSolution` whose positions end at s = l.

        The phase slopes are exact: dθ_P/ds = Im(P′/P), dθ_V/ds = Im(Q′/Q) (A0′/A0 is real), with P′, Q′ from
        eqs. 1 and 12.
        """
        vessel = line.vessel
        length = float(vessel.length)
        c_r = float(np.sqrt(vessel.area(length) * vessel.stiffness(length) / vessel.density))
        pressure, flow = np.atleast_2d(line.pressure), np.atleast_2d(line.flow)
        with np.errstate(divide="ignore", invalid="ignore"):
            p_slope = np.imag(np.atleast_2d(line.pressure_gradient) / pressure)
            v_slope = np.imag(np.atleast_2d(line.flow_gradient) / flow)
        return cls(s=line.s, length=length, omega=line.omega, pressure=pressure,
                   velocity=flow / vessel.area(line.s), reference_wave_speed=c_r, pressure_phase_slope=p_slope,
                   velocity_phase_slope=v_slope, source=f"reference solver ({line.method})")

    @classmethod
    def from_solution(cls, solution, vessel):
        """From a solved network: P at the circuit's pressure nodes of ``vessel``, Q interpolated to them (linear
        between the flow samples, second order), V = Q / A0, phase slopes by :func:`phase_gradient`.

        The velocity's phase slope is taken on the flow samples' own grid and then interpolated to the pressure
        nodes.  For T cells the two grids differ: differencing the interpolated flow instead would mix exact end
        values with O(h²)-interpolated neighbours half a cell away, a first-order error in a_v at both ends.
        """
        name = vessel if isinstance(vessel, str) else vessel.name
        v = solution.network.vessel(name)
        s, pressure = solution.pressure_profile(name)
        flow = solution.flow(name, s)
        s_flow, flow_samples = solution.flow_profile(name)
        if s_flow.size >= 3:
            slope_on_flow_grid = phase_gradient(flow_samples / v.area(s_flow), s_flow)
            velocity_slope = np.array([np.interp(s, s_flow, row) for row in slope_on_flow_grid])
        else:  # a single T cell has two flow samples: difference the interpolated flows instead
            velocity_slope = None
        return cls(s=s, length=v.length, omega=solution.omega, pressure=pressure, velocity=flow / v.area(s),
                   reference_wave_speed=float(v.wave_speed(v.length)), velocity_phase_slope=velocity_slope,
                   source=f"network ({', '.join(sorted({lay.shape for lay in solution.circuit.layouts}))} cells)")

    # --- coordinates --------------------------------------------------------------------------------------------
    @property
    def x(self) -> np.ndarray:
        """The paper's x = s − l (m), from −l to 0."""
        return self.s - self.length

    @property
    def x_over_length(self) -> np.ndarray:
        """x / l, from −1 to 0."""
        return self.x / self.length

    @property
    def reference_wavelength(self) -> np.ndarray:
        """λ_r = 2π c_r / ω (m), (nf,); inf at ω = 0."""
        with np.errstate(divide="ignore"):
            return np.where(self.omega == 0, np.inf, 2.0 * np.pi * self.reference_wave_speed
                            / np.where(self.omega == 0, 1.0, self.omega))

    @property
    def x_over_wavelength(self) -> np.ndarray:
        """x / λ_r, (nf, n) (0 at ω = 0)."""
        return self.x[None, :] / self.reference_wavelength[:, None]

    @property
    def beta(self) -> np.ndarray:
        """β = ω l / c_r, (nf,)."""
        return self.omega * self.length / self.reference_wave_speed

    # --- the paper's quantities ---------------------------------------------------------------------------------
    @property
    def pressure_ratio(self) -> np.ndarray:
        """|P / P_r|, (nf, n)."""
        return np.abs(self.pressure / self.pressure[:, -1:])

    @property
    def velocity_ratio(self) -> np.ndarray:
        """|V / V_r|, (nf, n)."""
        return np.abs(self.velocity / self.velocity[:, -1:])

    @property
    def pressure_phase_velocity(self) -> np.ndarray:
        """a_p / c_r (eq. 22), (nf, n); NaN at ω = 0 (see :func:`lineanalog.physics.theory.apparent_phase_velocity`)."""
        return apparent_phase_velocity(self.omega, self.pressure_phase_slope) / self.reference_wave_speed

    @property
    def velocity_phase_velocity(self) -> np.ndarray:
        """a_v / c_r (eq. 22), (nf, n)."""
        return apparent_phase_velocity(self.omega, self.velocity_phase_slope) / self.reference_wave_speed

    def quantities(self) -> dict:
        """The four normalised quantities by name: ``pressure_ratio``, ``velocity_ratio``,
        ``pressure_phase_velocity``, ``velocity_phase_velocity`` (as in :class:`lineanalog.physics.theory.TableOne`)."""
        return {"pressure_ratio": self.pressure_ratio, "velocity_ratio": self.velocity_ratio,
                "pressure_phase_velocity": self.pressure_phase_velocity,
                "velocity_phase_velocity": self.velocity_phase_velocity}
