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

Root finding is vectorised over samples: the excess thrust is tabulated on a logarithmic
speed grid (a few dozen points, shared by all samples), the highest and lowest sign changes are
located per sample, and each is refined with Chandrupatla's bracketing method
(``scipy.optimize.elementwise.find_root``). Where the grid never shows T >= D, the grid
maximum is refined with ``scipy.optimize.elementwise.find_minimum`` so that a thrust curve
tangent to the drag curve (a double root between grid points) is still found.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.optimize import elementwise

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


class _ExcessThrust:
    """T(v) - D(v) with the per-sample factors precomputed, for the root finder's many calls.

    Same equations as :func:`level_flight_lift`, :func:`drag_polar` and the thrust models:
    D = c v^2 (C_D0 + k C_L^2), c = 1/2 rho S_ref, C_L = m (g - v^2/(R+h)) / (c v^2).
    """

    def __init__(self, model, relief, args):
        h, rho, temp, p, a, e, q, m, s_ref, a_c, cd0, k, eta, pi_d, eta_b, eta_n = args
        self.model, self.args = model, args
        self.c = 0.5 * rho * s_ref
        self.cd0, self.k, self.m = cd0, k, m
        self.g = gravity(h)
        self.inv_r = 1.0 / (EARTH_RADIUS + h) if relief else np.zeros_like(h)
        self.t_paper = thrust_models.thrust_paper(eta, e, a_c) if model == "paper" else None

    def __call__(self, v):
        v2 = v * v
        qs = self.c * v2
        cl = self.m * (self.g - v2 * self.inv_r) / qs
        drag = qs * (self.cd0 + self.k * cl * cl)
        if self.t_paper is not None:
            return self.t_paper - drag
        return _thrust(self.model, v, *self.args) - drag

    def subset(self, idx):
        """The same function for the samples ``idx`` only."""
        out = object.__new__(_ExcessThrust)
        out.model = self.model
        out.args = tuple(a[idx] for a in self.args)
        for name in ("c", "cd0", "k", "m", "g", "inv_r", "t_paper"):
            val = getattr(self, name)
            setattr(out, name, None if val is None else val[idx])
        return out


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
    status : ndarray of str
        ``"ok"``, ``"no-equilibrium"`` or ``"beyond-search-range"``.
    """

    max_speed: np.ndarray
    min_speed: np.ndarray
    status: np.ndarray


def envelope(cond: FlightCondition, chunk_size: int = 131072, threads: int = 2) -> Envelope:
    """Sustainable (largest) and minimum level-flight speeds, vectorised over samples.

    Parameters
    ----------
    cond : FlightCondition
        Per-sample flight condition, arrays of shape (n,) (or broadcasting to it).
    chunk_size : int
        Samples tabulated at once on the speed grid (bounds memory to
        ~ chunk_size x 24 doubles per temporary).
    threads : int
        Chunks evaluated concurrently (numpy releases the GIL in its loops). Results do not
        depend on it: every sample's arithmetic is the same whatever the chunking.

    Returns
    -------
    Envelope

    Notes
    -----
    The envelope is {v : T(v) - D(v) >= 0}. Its upper end solves T(v) = D(v) with
    T - D changing from + to - (for the paper thrust and k = 0: v = sqrt(2 eta e/(rho C_x)),
    the paper's eq. 23). Brackets come from a log-spaced grid over
    :data:`SPEED_SEARCH_RANGE`; roots are refined with Chandrupatla's method to a relative
    tolerance of 1e-12.
    """
    arrays = cond.arrays()
    n = np.broadcast_shapes(*(a.shape for a in arrays), (1,))[0]
    arrays = tuple(np.broadcast_to(a, (n,)) for a in arrays)
    vmax = np.empty(n)
    vmin = np.empty(n)
    status = np.empty(n, dtype=object)
    slices = [slice(i, min(i + chunk_size, n)) for i in range(0, n, chunk_size)]

    def work(sl):
        vmax[sl], vmin[sl], status[sl] = _envelope_chunk(
            cond.thrust, cond.centrifugal_relief, tuple(a[sl] for a in arrays))

    # numpy releases the GIL inside its array loops: two threads use both cores.
    if len(slices) > 1 and threads > 1:
        with ThreadPoolExecutor(max_workers=threads) as pool:
            list(pool.map(work, slices))
    else:
        for sl in slices:
            work(sl)
    return Envelope(vmax, vmin, status)


def _envelope_chunk(model, relief, args):
    n = args[0].shape[0]
    f = _ExcessThrust(model, relief, args)
    grid = np.geomspace(*SPEED_SEARCH_RANGE, _GRID_POINTS)
    with np.errstate(all="ignore"):
        ex = np.stack([f(np.full(n, v)) for v in grid], axis=1)
    ex = np.where(np.isnan(ex), -np.inf, ex)
    pos = ex >= 0.0
    any_pos = pos.any(axis=1)
    rows = np.arange(n)

    # Tangent case: no grid point with T >= D, but the true maximum between grid points may
    # reach it. A parabola in ln(v) through the grid peak and its neighbours estimates how far
    # the true maximum rises above the grid maximum; refine where twice that reaches zero.
    peak = np.clip(np.argmax(ex, axis=1), 1, _GRID_POINTS - 2)
    y0, ym, yp = ex[rows, peak], ex[rows, peak - 1], ex[rows, peak + 1]
    with np.errstate(all="ignore"):
        lift = np.where(ym + yp - 2 * y0 < 0, (yp - ym) ** 2 / (8 * (2 * y0 - ym - yp)), np.inf)
    check = ~any_pos & np.isfinite(y0) & (y0 + 2.0 * lift + 1e-12 * np.abs(y0) >= 0.0)
    touch = np.zeros(n, dtype=bool)
    v_peak = np.full(n, np.nan)
    ex_max = np.full(n, -np.inf)
    if check.any():
        idx = np.flatnonzero(check)
        sub = f.subset(idx)
        res = elementwise.find_minimum(
            lambda v, i: -_excess_idx(sub, v, i),
            (grid[peak[idx] - 1], grid[peak[idx]], grid[peak[idx] + 1]),
            args=(np.arange(idx.size, dtype=float),), tolerances={"xrtol": 1e-10},
        )
        hit = -res.f_x >= 0.0
        touch[idx[hit]] = True
        v_peak[idx[hit]] = res.x[hit]
        ex_max[idx[hit]] = -res.f_x[hit]

    # Upper end: last grid point with T >= D; the root lies between it and the next point.
    last = _GRID_POINTS - 1 - np.argmax(pos[:, ::-1], axis=1)
    first = np.argmax(pos, axis=1)
    beyond = any_pos & (last == _GRID_POINTS - 1)
    vmax = np.zeros(n)
    vmin = np.full(n, np.nan)

    # Envelopes narrower than the grid spacing: roots on both sides of the refined peak
    # (both equal the peak where the curves are exactly tangent).
    t = np.flatnonzero(touch)
    if t.size:
        i = peak[t]
        zero = np.zeros(t.size)
        vmax[t] = _illinois(f.subset(t), v_peak[t], grid[i + 1], ex_max[t], ex[t, i + 1])
        vmin[t] = _illinois(f.subset(t), grid[i - 1], v_peak[t], ex[t, i - 1], ex_max[t] + zero)

    up = np.flatnonzero(any_pos & ~beyond)
    if up.size:
        i = last[up]
        vmax[up] = _illinois(f.subset(up), grid[i], grid[i + 1], ex[up, i], ex[up, i + 1])
    vmax[beyond] = np.nan

    vmin[any_pos & (first == 0)] = 0.0
    lo = np.flatnonzero(any_pos & (first > 0))
    if lo.size:
        i = first[lo]
        vmin[lo] = _illinois(f.subset(lo), grid[i - 1], grid[i], ex[lo, i - 1], ex[lo, i])

    status = np.full(n, "ok", dtype=object)
    status[~any_pos & ~touch] = "no-equilibrium"
    status[beyond] = "beyond-search-range"
    return vmax, vmin, status


def _excess_idx(f, v, index):
    """Evaluate ``f`` for the samples ``index`` (scipy's elementwise solvers pass subsets)."""
    return f.subset(index.astype(np.intp))(v)


def _illinois(f, a, b, fa, fb, xrtol=1e-12, maxiter=100):
    """Vectorised Illinois (modified regula falsi) root of ``f`` in brackets [a, b].

    ``fa`` and ``fb`` have opposite signs (or one is zero); ``f`` is an
    :class:`_ExcessThrust` (callable, with ``subset``). A sample is frozen once its iterate
    moves by less than ``xrtol`` relative (or hits an exact zero, or its bracket is narrower
    than that); the working set is compacted when half of it has converged. Superlinear
    convergence (order ~1.44); bisection where the secant point leaves the bracket.
    """
    a, b, fa, fb = (np.array(x, dtype=float) for x in (a, b, fa, fb))
    root = np.where(fa == 0, a, b)
    where = np.flatnonzero((fa != 0) & (fb != 0))   # original indices of the working set
    a, b, fa, fb = a[where], b[where], fa[where], fb[where]
    side = np.zeros(a.shape, dtype=np.int8)
    prev = np.full(a.shape, np.nan)
    active = np.ones(a.shape, dtype=bool)
    g = f.subset(where)
    for _ in range(maxiter):
        if not active.any():
            break
        with np.errstate(all="ignore"):
            c = (a * fb - b * fa) / (fb - fa)
            c = np.where((c >= np.minimum(a, b)) & (c <= np.maximum(a, b)), c, 0.5 * (a + b))
            fc = g(c)
        same_a = (fc > 0) == (fa > 0)
        # Replace the end whose sign fc shares; halve the kept end's value when the same end
        # was replaced twice in a row (the Illinois modification).
        fb = np.where(same_a & (side == 1), 0.5 * fb, fb)
        fa = np.where(~same_a & (side == -1), 0.5 * fa, fa)
        a, fa = np.where(same_a, c, a), np.where(same_a, fc, fa)
        b, fb = np.where(same_a, b, c), np.where(same_a, fb, fc)
        side = np.where(same_a, 1, -1).astype(np.int8)
        tol = xrtol * np.abs(c)
        # Only samples still iterating record their iterate, so each sample's result is
        # independent of which other samples share its chunk (deterministic chunking).
        root[where[active]] = c[active]
        active &= ~((fc == 0) | (np.abs(b - a) <= tol) | (np.abs(c - prev) <= tol))
        prev = c
        if active.sum() <= active.size // 2:
            keep = np.flatnonzero(active)
            where, g = where[keep], g.subset(keep)
            a, b, fa, fb, side, prev, active = (
                x[keep] for x in (a, b, fa, fb, side, prev, active))
    return root
