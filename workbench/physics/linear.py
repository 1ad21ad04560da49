"""Linearised longitudinal point-mass dynamics at level flight: phugoid and height mode.

State (Delta V, gamma, Delta h) about level flight at altitude h* and speed V* (the
sustainable speed, C_L trimmed there; ``docs/physics.md`` sections 5 and 7). Linearising the
point-mass equations of :mod:`workbench.physics.trajectory` (Etkin, *Dynamics of Atmospheric
Flight*, 1972, section 9.4 "effect of vertical density gradient"; Etkin & Reid, *Dynamics of
Flight*, 3rd ed., section 6.5; physics notes section 8) at fixed C_L:

    d(Delta V)/dt = (T_V - D_V)/m Delta V - g gamma + (T_h - D_h)/m Delta h
    d gamma/dt    = (L_V/(m V) - L/(m V^2) + g/V^2 + 1/r) Delta V
                    + (L_h/(m V) + 2 g/(r V) - V/r^2) Delta h
    d(Delta h)/dt = V gamma

with r = R + h, g = g0 (R/r)^2 (so dg/dh = -2 g/r), D_V = 2 D/V, L_V = 2 L/V (fixed C_L),
D_h = D d ln(rho)/dh, L_h = L d ln(rho)/dh, T_V = dT/dV, T_h = dT/dh of the thrust model at
the local atmosphere. At the trim L = m (g - V^2/r) the gamma-row speed term is 2 g/V^2.
A flat Earth (``centrifugal_relief = False``) drops the 1/r and V/r^2 terms (L = m g; the
inverse-square g(h), and so its 2 g/(r V) gradient term, is kept, as in the simulation).

The three eigenvalues of the 3 x 3 Jacobian J (``np.linalg.eigvals`` on the stacked (n, 3, 3)
array; no loop over samples) are a complex pair, the phugoid, and a real root, the height
mode (Etkin section 9.4: the fifth-order root of the vehicle seeking its equilibrium
altitude):

    phugoid_damping   zeta = -Re(lambda) / |lambda|
    phugoid_period_s  T_d  = 2 pi / |Im(lambda)|       (damped period, comparable with the
                                                          oscillation_period_s of a simulation)
    height_mode_rate  lambda_h [1/s]                    (> 0: slowly divergent)

Oracles (``tests/test_linear.py``): uniform atmosphere, speed-independent thrust:
T_p = pi sqrt(2) V/g (Lanchester) and zeta = 1/(sqrt(2) L/D); exponential atmosphere:
omega^2 = 2 g^2/V^2 + g/H_rho; physics notes section 8 table at 2000 m/s, MLS 30 km.
Where all three roots are real there is no phugoid oscillation: NaN damping and period,
the slowest root as the height mode, status ``no-oscillation``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.physics import flight
from workbench.physics.constants import EARTH_RADIUS

__all__ = ["jacobian", "LinearModes", "modes", "linear_outputs", "LINEAR_OUTPUTS"]

LINEAR_OUTPUTS = ("phugoid_damping", "phugoid_period_s", "height_mode_rate")


def jacobian(speed, altitude, mass, lift, drag, thrust_v, thrust_h, dlnrho_dh,
             centrifugal_relief=True):
    """Jacobian of (V, gamma, h) at level flight, stacked: shape (n, 3, 3).

    Parameters
    ----------
    speed : array_like
        V* [m/s].
    altitude : array_like
        h* [m].
    mass : array_like
        m [kg].
    lift, drag : array_like
        L and D at the equilibrium [N] (L = m (g - V^2/r) or m g; D = T).
    thrust_v, thrust_h : array_like
        dT/dV [N s/m] and dT/dh [N/m] of the thrust model.
    dlnrho_dh : array_like
        d ln(rho)/dh [1/m] (= -1/H_rho).
    centrifugal_relief : bool
        Spherical (True) or flat (False) Earth.

    Returns
    -------
    numpy.ndarray
        (n, 3, 3), rows d/dt of (Delta V, gamma, Delta h) (module docstring).
    """
    v, h, m, lift, drag, t_v, t_h, lam = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (speed, altitude, mass, lift, drag, thrust_v,
                                                thrust_h, dlnrho_dh)))
    v, h, m, lift, drag, t_v, t_h, lam = (np.atleast_1d(a) for a in
                                          (v, h, m, lift, drag, t_v, t_h, lam))
    r = EARTH_RADIUS + h
    g = flight.gravity(h)
    d_v = 2.0 * drag / v
    d_h = drag * lam
    l_v = 2.0 * lift / v
    l_h = lift * lam
    J = np.zeros(v.shape + (3, 3))
    J[..., 0, 0] = (t_v - d_v) / m
    J[..., 0, 1] = -g
    J[..., 0, 2] = (t_h - d_h) / m
    if centrifugal_relief:
        J[..., 1, 0] = l_v / (m * v) - lift / (m * v * v) + g / (v * v) + 1.0 / r
        J[..., 1, 2] = l_h / (m * v) + 2.0 * g / (r * v) - v / (r * r)
    else:
        J[..., 1, 0] = l_v / (m * v) - lift / (m * v * v) + g / (v * v)
        J[..., 1, 2] = l_h / (m * v) + 2.0 * g / (r * v)
    J[..., 2, 1] = v
    return J


@dataclass(frozen=True)
class LinearModes:
    """Modes of stacked Jacobians: ``eigenvalues`` (n, 3) complex, ``damping``,
    ``period`` [s], ``height_mode_rate`` [1/s] and ``oscillatory`` (n,) (a complex pair)."""

    eigenvalues: np.ndarray
    damping: np.ndarray
    period: np.ndarray
    height_mode_rate: np.ndarray
    oscillatory: np.ndarray


def modes(J) -> LinearModes:
    """Phugoid and height mode from stacked (n, 3, 3) Jacobians (see the module docstring)."""
    J = np.asarray(J, dtype=float)
    finite = np.isfinite(J).all(axis=(-2, -1))
    lam = np.full(J.shape[:-1], np.nan + 0j)
    if finite.any():
        lam[finite] = np.linalg.eigvals(J[finite])
    im = lam.imag
    pair = im > 0.0                                   # the upper member of a complex pair
    oscillatory = pair.any(axis=-1)
    k_pair = np.argmax(pair, axis=-1)
    rows = np.arange(lam.shape[0])
    lp = lam[rows, k_pair]
    real = (im == 0.0) & np.isfinite(lam.real)
    # height mode: the real root (with a pair there is exactly one); else the slowest real root
    score = np.where(real, np.abs(lam.real), np.inf)
    k_h = np.argmin(score, axis=-1)
    h_rate = np.where(real.any(axis=-1), lam.real[rows, k_h], np.nan)
    with np.errstate(all="ignore"):
        zeta = np.where(oscillatory, -lp.real / np.abs(lp), np.nan)
        period = np.where(oscillatory, 2.0 * np.pi / np.abs(lp.imag), np.nan)
    return LinearModes(lam, zeta, period, h_rate, oscillatory)


def linear_outputs(problem, arrays=None):
    """Phugoid and height-mode outputs of a :class:`~workbench.physics.trajectory.PointMassProblem`.

    Linearised at the level-flight equilibrium at ``reference_altitude`` (V* the sustainable
    speed, C_L trimmed there; the problem's ``lift_coefficient`` is not used). The thrust
    derivatives: paper model T_V = 0, T_h = T d ln(n_O3)/dh (analytic, e follows the ozone
    profile's shape); energy and ramjet models by central differences of the thrust model at
    the local atmosphere (dV = 1e-5 V, dh = 0.5 m).

    Returns
    -------
    outputs : dict of str to (n,) arrays
        ``phugoid_damping``, ``phugoid_period_s``, ``height_mode_rate``.
    status : (n,) array of str
        ``ok``, ``no-equilibrium``, ``beyond-search-range`` or ``no-oscillation``.
    modes : LinearModes
    """
    from workbench.physics import trajectory as tr

    a = problem.arrays() if arrays is None else arrays
    eq = tr.equilibrium(problem, a)
    h = a["reference_altitude"]
    have = np.isfinite(eq.speed) & (eq.speed > 0)
    v = np.where(have, eq.speed, 1.0)
    cond = eq.condition
    m = a["mass"]
    lift = flight.level_flight_lift(m, h, v, problem.centrifugal_relief)
    with np.errstate(all="ignore"):
        cl = flight.lift_coefficient(lift, cond.density, v, a["reference_area"])
        drag = flight.drag_polar(cond.density, v, a["reference_area"], a["drag_coefficient"],
                                 a["induced_drag_factor"], cl)
        t0 = cond.thrust_at(v)
        if problem.thrust == "paper":
            t_v = np.zeros_like(v)
            t_h = t0 * eq.dln_e_dh
        else:
            dv = 1e-5 * v
            t_v = (cond.thrust_at(v + dv) - cond.thrust_at(v - dv)) / (2.0 * dv)
            dh = 0.5
            up = tr.local_condition(problem, a, h + dh).thrust_at(v)
            down = tr.local_condition(problem, a, h - dh).thrust_at(v)
            t_h = (up - down) / (2.0 * dh)
    J = jacobian(v, h, m, lift, drag, t_v, t_h, eq.dlnrho_dh, problem.centrifugal_relief)
    md = modes(J)
    status = np.where(have, "ok", np.where(eq.status == "ok", "no-equilibrium", eq.status))
    status = np.where((status == "ok") & ~md.oscillatory, "no-oscillation", status)
    bad = ~have
    out = {
        "phugoid_damping": np.where(bad, np.nan, md.damping),
        "phugoid_period_s": np.where(bad, np.nan, md.period),
        "height_mode_rate": np.where(bad, np.nan, md.height_mode_rate),
    }
    return out, status.astype(str), md
