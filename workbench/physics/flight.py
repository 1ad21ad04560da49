"""Aerodynamics and steady level flight: drag polar, lift, gravity and the sustainable speed.

Equations (SI units throughout; ``docs/physics.md`` gives the derivations and sources):

* Gravity with altitude, inverse-square law:
  ``g(h) = g0 (R / (R + h))^2``  [m/s^2], g0 = 9.80665 m/s^2, R = 6 371 km.
* Level flight on a spherical Earth with centrifugal relief:
  ``L = m (g(h) - v^2 / (R + h))``  [N]  (``centrifugal_relief = False``: ``L = m g(h)``).
* Lift ``L = 1/2 rho v^2 S_ref C_L``, so the trimmed lift coefficient is
  ``C_L = L / (1/2 rho v^2 S_ref)``  [-].
* Drag polar ``C_D = C_D0 + k C_L^2``; drag ``D = 1/2 rho v^2 S_ref C_D``  [N].
  The paper's axial-force coefficient C_A (eq. 12, its "C_x" in eq. 23) is C_D0 at zero
  incidence; its normal-force slope C_N_alpha gives C_L ~ C_N_alpha alpha and, for a body
  whose force is normal to its axis, an induced factor k ~ 1 / C_N_alpha
  (``docs/physics.md`` section 6).
* Sustainable speed: the largest v with T(v) >= D(v) in level flight at altitude h. With the
  paper's thrust T = eta e A_c, A_c = S_ref and k = 0 this is the paper's eq. 23,
  ``v = sqrt(2 e eta / (rho C_x))``.

Root finding is vectorised over samples (a compiled kernel, parallel over samples): the
excess thrust is tabulated on a logarithmic speed grid shared by all samples, the highest and
lowest sign changes are located per sample, and each is refined by a bracketing method.
Where the grid never shows T >= D, the grid maximum is refined so that a thrust curve
tangent to the drag curve (a double root between grid points) is still found.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.physics import thrust as thrust_models
from workbench.physics.constants import EARTH_RADIUS, G0

__all__ = [
    "gravity",
    "level_flight_lift",
    "lift_coefficient",
    "drag_polar",
    "FlightCondition",
    "Envelope",
    "envelope",
    "SPEED_SEARCH_RANGE",
]

#: Speed range [m/s] searched for the level-flight envelope (Mach ~0.003 to ~65 at 30 km).
SPEED_SEARCH_RANGE = (1.0, 2.0e4)
_GRID_POINTS = 24


def gravity(altitude):
    """Gravitational acceleration g(h) = g0 (R/(R+h))^2 [m/s^2].

    Parameters
    ----------
    altitude : array_like
        Geometric altitude h [m].

    Notes
    -----
    Inverse-square law with g0 = 9.80665 m/s^2 and R = 6 371 km (spherical Earth).
    """
    return G0 * (EARTH_RADIUS / (EARTH_RADIUS + np.asarray(altitude, dtype=float))) ** 2


def level_flight_lift(mass, altitude, speed, centrifugal_relief=True):
    """Lift needed for level flight L = m (g(h) - v^2/(R+h)) [N].

    Parameters
    ----------
    mass : array_like
        Vehicle mass m [kg].
    altitude : array_like
        Geometric altitude h [m].
    speed : array_like
        Flight speed v [m/s].
    centrifugal_relief : bool
        Include the centrifugal relief v^2/(R+h) of flight along a circle of radius R+h
        (spherical non-rotating Earth). False gives the flat-Earth L = m g(h).
    """
    g = gravity(altitude)
    if centrifugal_relief:
        g = g - np.asarray(speed, dtype=float) ** 2 / (EARTH_RADIUS + np.asarray(altitude))
    return np.asarray(mass, dtype=float) * g


def lift_coefficient(lift, density, speed, reference_area):
    """Lift coefficient C_L = L / (1/2 rho v^2 S_ref) [-]."""
    return lift / (0.5 * density * np.asarray(speed, dtype=float) ** 2 * reference_area)


def drag_polar(density, speed, reference_area, drag_coefficient, induced_drag_factor, cl):
    """Drag D = 1/2 rho v^2 S_ref (C_D0 + k C_L^2) [N] of the parabolic drag polar."""
    q_s = 0.5 * density * np.asarray(speed, dtype=float) ** 2 * reference_area
    return q_s * (drag_coefficient + induced_drag_factor * cl * cl)


@dataclass(frozen=True)
class FlightCondition:
    """Everything the steady analysis needs per sample, as arrays broadcasting to (n,).

    Attributes are SI: ``altitude`` [m], ``density`` [kg/m^3], ``temperature`` [K],
    ``pressure`` [Pa], ``speed_of_sound`` [m/s], ``energy_density`` e [J/m^3],
    ``specific_energy`` q = e/rho [J/kg], ``mass`` [kg], ``reference_area`` and
    ``capture_area`` [m^2], ``drag_coefficient`` C_D0, ``induced_drag_factor`` k,
    ``efficiency`` eta, ``inlet_recovery`` pi_d (NaN: MIL-E-5008B), ``combustion_efficiency``,
    ``nozzle_efficiency``; ``thrust`` is the model name and ``centrifugal_relief`` a flag.
    """

    thrust: str
    centrifugal_relief: bool
    altitude: np.ndarray
    density: np.ndarray
    temperature: np.ndarray
    pressure: np.ndarray
    speed_of_sound: np.ndarray
    energy_density: np.ndarray
    specific_energy: np.ndarray
    mass: np.ndarray
    reference_area: np.ndarray
    capture_area: np.ndarray
    drag_coefficient: np.ndarray
    induced_drag_factor: np.ndarray
    efficiency: np.ndarray
    inlet_recovery: np.ndarray
    combustion_efficiency: np.ndarray
    nozzle_efficiency: np.ndarray

    _ARRAYS = (
        "altitude", "density", "temperature", "pressure", "speed_of_sound", "energy_density",
        "specific_energy", "mass", "reference_area", "capture_area", "drag_coefficient",
        "induced_drag_factor", "efficiency", "inlet_recovery", "combustion_efficiency",
        "nozzle_efficiency",
    )

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The per-sample arrays in a fixed order (for elementwise solvers' ``args``)."""
        return tuple(np.asarray(getattr(self, k), dtype=float) for k in self._ARRAYS)

    def thrust_at(self, speed):
        """Net thrust T(v) [N] of the chosen model (see :mod:`workbench.physics.thrust`)."""
        return _thrust(self.thrust, speed, *self.arrays())

    def lift_coefficient_at(self, speed):
        """Trimmed level-flight lift coefficient C_L(v) [-]."""
        lift = level_flight_lift(self.mass, self.altitude, speed, self.centrifugal_relief)
        return lift_coefficient(lift, self.density, speed, self.reference_area)

    def drag_at(self, speed):
        """Level-flight drag D(v) [N] with C_L trimmed for level flight."""
        return _drag(self.centrifugal_relief, speed, *self.arrays())

    def excess_thrust_at(self, speed):
        """Excess thrust T(v) - D(v) [N] in level flight."""
        return _excess(self.thrust, self.centrifugal_relief, speed, *self.arrays())


def _thrust(model, v, h, rho, temp, p, a, e, q, m, s_ref, a_c, cd0, k, eta, pi_d, eta_b, eta_n):
    if model == "paper":
        return np.broadcast_to(thrust_models.thrust_paper(eta, e, a_c), np.broadcast(v, e).shape)
    if model == "energy":
        return thrust_models.thrust_energy(rho, v, a_c, eta, q)
    if model == "ramjet":
        return thrust_models.thrust_ramjet(
            temp, p, rho, v / a, a_c, q, inlet_recovery=pi_d,
            combustion_efficiency=eta_b, nozzle_efficiency=eta_n,
        )
    raise ValueError(f"unknown thrust model {model!r}")


def _drag(relief, v, h, rho, temp, p, a, e, q, m, s_ref, a_c, cd0, k, eta, pi_d, eta_b, eta_n):
    cl = lift_coefficient(level_flight_lift(m, h, v, relief), rho, v, s_ref)
    return drag_polar(rho, v, s_ref, cd0, k, cl)


def _excess(model, relief, v, *args):
    return _thrust(model, v, *args) - _drag(relief, v, *args)


@dataclass(frozen=True)
class Envelope:
    """Level-flight envelope per sample.

    Attributes
    ----------
    max_speed : ndarray
        Largest speed with T >= D [m/s]; 0 where there is none, NaN beyond the search range.
    min_speed : ndarray
        Smallest speed with T >= D [m/s]; 0 where the envelope reaches the bottom of the
        search range (no lower limit, e.g. k = 0), NaN where there is no envelope.
    status : ndarray of int8
        ``registry.STATUS`` codes: ok (0), no-equilibrium (1) or beyond-search-range (4).
    """

    max_speed: np.ndarray
    min_speed: np.ndarray
    status: np.ndarray


def envelope(cond: FlightCondition) -> Envelope:
    """Sustainable (largest) and minimum level-flight speeds, vectorised over samples.

    Parameters
    ----------
    cond : FlightCondition
        Per-sample flight condition, arrays of shape (n,) (or broadcasting to it).

    Returns
    -------
    Envelope

    Notes
    -----
    The envelope is {v : T(v) - D(v) >= 0}. Its upper end solves T(v) = D(v) with
    T - D changing from + to - (for the paper thrust and k = 0: v = sqrt(2 eta e/(rho C_x)),
    the paper's eq. 23). Brackets come from a log-spaced grid of 24 speeds over
    :data:`SPEED_SEARCH_RANGE`; roots are refined by the Illinois method to 1e-12 relative;
    a maximum of T - D between grid points (an envelope narrower than the grid spacing, or
    thrust tangent to drag) is found by golden section. The compiled kernel
    (:func:`workbench.physics._kernels.envelope_kernel`, numba, one sample per thread) uses
    the same thrust and drag equations as :meth:`FlightCondition.excess_thrust_at`, and each
    sample's arithmetic is independent of the others: results do not depend on how samples
    are batched.
    """
    from workbench.physics import _kernels

    arrays = cond.arrays()
    n = np.broadcast_shapes(*(a.shape for a in arrays), (1,))[0]
    (h, rho, temp, _p, _a, e, _q, m, s_ref, a_c, cd0, k, eta, pi_d, eta_b,
     eta_n) = (np.ascontiguousarray(np.broadcast_to(a, (n,)), dtype=float) for a in arrays)
    vmax = np.empty(n)
    vmin = np.empty(n)
    status = np.empty(n, dtype=np.int8)
    grid = np.geomspace(*SPEED_SEARCH_RANGE, _GRID_POINTS)
    _kernels.envelope_kernel(_kernels.THRUST_CODES[cond.thrust], bool(cond.centrifugal_relief),
                             grid, h, rho, temp, e, m, s_ref, a_c, cd0, k, eta, pi_d, eta_b,
                             eta_n, vmax, vmin, status)
    return Envelope(vmax, vmin, status)
