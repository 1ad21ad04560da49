"""Numba kernels of the trajectory engine: atmosphere tables, thrust models, point-mass RK4.

Everything here is a scalar port of the array code the steady core uses, written so that the
numba path and the pure-numpy path of :mod:`workbench.physics.trajectory` give the same
numbers (``tests/test_trajectory.py`` checks the agreement):

* :func:`atm_eval` evaluates an atmosphere *table* (see
  :class:`workbench.physics.trajectory.AtmosphereTable`): the monotone cubic (PCHIP) pieces of
  ln rho(h) and ln n_O3(h) of an AFGL 1986 profile, in scipy's ``PPoly`` layout (coefficients
  ``c[k, i]`` of ``(h - z_i)^(3-k)``, summed in the same order as scipy's evaluator), and the
  linear temperature; or, for ``"us76"``, the US Standard Atmosphere 1976 layer formulas of
  ``ambiance`` (geopotential H = r0 h/(r0 + h), r0 = 6 356 766 m;
  T = T_b + beta (H - H_b); p = p_b (1 + beta (H - H_b)/T_b)^(-g0/(R beta)), or
  p_b exp(-g0 (H - H_b)/(R T)) for beta = 0; rho = p/(R T), R = 287.05287 J/(kg K)) with the
  AFGL us-standard ozone. Paper-mode overrides enter as per-sample factors:
  rho = f_rho rho_prof(h), e = f_e n_O3,prof(h) (``core.local_atmosphere``; docs/physics.md
  section 3).
* :func:`thrust_paper`, :func:`thrust_energy`, :func:`thrust_ramjet` and
  :func:`mil_e_5008b_recovery` are line-by-line ports of :mod:`workbench.physics.thrust`
  (same cancellation-free forms, same operation order).
* :func:`point_mass_rhs` is the point-mass model of :mod:`workbench.physics.trajectory`.
* :func:`integrate_point_mass` is the fused kernel: classical RK4, events, altitude-extremum
  detection and decimated output, one sample per thread (``prange``), every step of a sample
  inside one compiled loop.

The small hot functions are ``inline="always"`` (inlined at numba-IR level: with
``cache=True`` separately compiled callees are not inlined by LLVM, which cost a factor ~3)
and the four RK4 stages share one call site, which keeps the compile time of the kernel
(~15 s, cached on disk afterwards) reasonable. No ``fastmath``: the numpy path must give the
same numbers.

All units SI.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from workbench.physics.constants import EARTH_RADIUS, G0, GAMMA, GAS_CONSTANT_AIR

# ---- per-sample parameter columns of the point-mass kernel ------------------------------
P_MASS, P_SREF, P_AC, P_CD0, P_K, P_CL, P_ETA, P_PID, P_ETAB, P_ETAN, P_RHOF, P_EF = range(12)
P_H0, P_V0, P_GAM0, P_DT, P_DUR = range(12, 17)
N_PARAMS = 17

# ---- thrust models and atmosphere kinds --------------------------------------------------
THRUST_CODES = {"paper": 0, "energy": 1, "ramjet": 2}
ATM_PPOLY, ATM_US76 = 0, 1

# ---- kernel status codes (mapped to registry.STATUS by the caller) -----------------------
K_OK, K_CRASHED, K_ESCAPED, K_DIVERGED = 0, 1, 2, 3

# US76 constants exactly as ambiance uses them (ambiance.CONST).
US76_R = 287.05287
US76_R0 = 6_356_766.0
US76_G0 = 9.80665


# ==========================================================================================
# atmosphere
# ==========================================================================================
@njit(cache=True, inline="always")
def _segment(z, x):
    """Index i with z[i] <= x < z[i+1] (the last interval includes its right end)."""
    n = z.shape[0]
    if x >= z[n - 2]:
        return n - 2
    lo = 0
    hi = n - 2
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if x >= z[mid]:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, inline="always")
def _segment_from(z, x, i):
    """:func:`_segment`, trying the interval ``i`` of the previous call first (the altitude
    moves little between RK4 stages); returns the same index as :func:`_segment`."""
    last = z.shape[0] - 2
    if x >= z[i] and (i == last or x < z[i + 1]):
        return i
    return _segment(z, x)


@njit(cache=True, inline="always")
def _cubic(c, i, s):
    """c[3,i] + c[2,i] s + c[1,i] s^2 + c[0,i] s^3, summed in scipy PPoly's order."""
    res = c[3, i]
    zz = s
    res = res + c[2, i] * zz
    zz = zz * s
    res = res + c[1, i] * zz
    zz = zz * s
    res = res + c[0, i] * zz
    return res


@njit(cache=True)
def us76_state(h, layers):
    """US76 temperature [K], pressure [Pa] and density [kg/m^3] at geometric altitude h [m].

    ``layers`` is (4, n_layers): base geopotential height H_b [m], base temperature T_b [K],
    lapse beta [K/m], base pressure p_b [Pa] (ambiance's ``LAYER_DICTS``). Formulas of the
    U.S. Standard Atmosphere 1976 as coded in ambiance (see the module docstring).
    """
    big_h = US76_R0 * h / (US76_R0 + h)
    j = 0
    for m in range(layers.shape[1]):
        if big_h >= layers[0, m]:
            j = m
    h_b = layers[0, j]
    t_b = layers[1, j]
    beta = layers[2, j]
    p_b = layers[3, j]
    temperature = t_b + beta * (big_h - h_b)
    if beta == 0.0:
        pressure = p_b * math.exp((-US76_G0 / (US76_R * temperature)) * (big_h - h_b))
    else:
        pressure = p_b * (1.0 + (beta / t_b) * (big_h - h_b)) ** ((1.0 / beta) * (-US76_G0 / US76_R))
    return temperature, pressure, pressure / (US76_R * temperature)


@njit(cache=True, inline="always")
def atm_eval(kind, z, c_rho, c_o3, t_lev, layers, h_lo, h_hi, h, rho_fac, e_fac):
    """Density rho [kg/m^3], ozone energy density e [J/m^3] and temperature T [K] at h [m].

    h is clamped to [h_lo, h_hi] (the table's data range). rho = rho_fac rho_prof(h),
    e = e_fac n_O3,prof(h) with n_O3,prof = exp(P_O3(h)).
    """
    rho, e, temp, _i = atm_eval_from(kind, z, c_rho, c_o3, t_lev, layers, h_lo, h_hi, h,
                                     rho_fac, e_fac, 0)
    return rho, e, temp


@njit(cache=True, inline="always")
def atm_eval_from(kind, z, c_rho, c_o3, t_lev, layers, h_lo, h_hi, h, rho_fac, e_fac, seg):
    """:func:`atm_eval` starting the interval search at ``seg``; also returns the interval."""
    hc = h
    if hc < h_lo:
        hc = h_lo
    if hc > h_hi:
        hc = h_hi
    i = _segment_from(z, hc, seg)
    s = hc - z[i]
    e = e_fac * math.exp(_cubic(c_o3, i, s))
    if kind == ATM_PPOLY:
        rho = rho_fac * math.exp(_cubic(c_rho, i, s))
        slope = (t_lev[i + 1] - t_lev[i]) / (z[i + 1] - z[i])
        temp = slope * (hc - z[i]) + t_lev[i]
    else:
        temp, _p, rho0 = us76_state(hc, layers)
        rho = rho_fac * rho0
    return rho, e, temp, i


@njit(cache=True, inline="always")
def speed_of_sound(temp):
    """a = sqrt(gamma R T) [m/s] (gamma = 1.4, R = 287.05 J/(kg K))."""
    return math.sqrt(GAMMA * GAS_CONSTANT_AIR * temp)


# ==========================================================================================
# thrust (ports of workbench.physics.thrust)
# ==========================================================================================
@njit(cache=True)
def jet_speed_gain(speed_sq_gain, speed):
    """v_e - v = d / (v_e + v), v_e = sqrt(v^2 + d); -v where v^2 + d < 0; 0 where v_e + v = 0."""
    exit_sq = speed * speed + speed_sq_gain
    if exit_sq < 0.0:
        return -speed
    denom = math.sqrt(exit_sq) + speed
    if denom == 0.0:
        return 0.0
    return speed_sq_gain / denom


@njit(cache=True)
def mil_e_5008b_recovery(mach):
    """pi_d = 1 (M <= 1); 1 - 0.075 (M - 1)^1.35 (1 < M <= 5); 800/(M^4 + 935) (M > 5)."""
    if mach != mach:
        return math.nan
    if mach <= 1.0:
        return 1.0
    if mach <= 5.0:
        return 1.0 - 0.075 * max(mach - 1.0, 0.0) ** 1.35
    return 800.0 / (mach ** 4 + 935.0)


@njit(cache=True, inline="always")
def thrust_paper(efficiency, energy_density, capture_area):
    """T = eta e A_c [N]."""
    return efficiency * energy_density * capture_area


@njit(cache=True)
def thrust_energy(density, speed, capture_area, efficiency, specific_energy):
    """T = rho v A_c 2 eta q / (sqrt(v^2 + 2 eta q) + v) [N]."""
    heat_to_jet = 2.0 * efficiency * specific_energy
    return density * speed * capture_area * jet_speed_gain(heat_to_jet, speed)


@njit(cache=True)
def thrust_ramjet(t0, rho, mach, area, q, pi_d, eta_b, eta_n):
    """Net thrust of the 1-D heat-addition ramjet [N] (``thrust.thrust_ramjet``; NaN pi_d:
    MIL-E-5008B)."""
    if pi_d != pi_d:
        pi_d = mil_e_5008b_recovery(mach)
    gamma = GAMMA
    r_gas = GAS_CONSTANT_AIR
    k = (gamma - 1.0) / gamma
    cp = gamma * r_gas / (gamma - 1.0)
    speed = mach * math.sqrt(gamma * r_gas * t0)
    a = 0.5 * (gamma - 1.0) * mach * mach
    loss = math.expm1(-k * math.log(pi_d))
    one_minus_x = (a - loss) / (1.0 + a)
    d_tt = eta_b * q / cp
    speed_sq_gain = eta_n * 2.0 * cp * (d_tt * one_minus_x - t0 * loss) - (1.0 - eta_n) * speed * speed
    gain = jet_speed_gain(speed_sq_gain, speed)
    if one_minus_x < 0.0:
        gain = -speed
    return rho * speed * area * gain


@njit(cache=True, inline="always")
def thrust_at(model, rho, e, temp, v, ac, eta, pi_d, eta_b, eta_n):
    """Thrust [N] of model 0 (paper), 1 (energy) or 2 (ramjet) at the local state."""
    if model == 0:
        return thrust_paper(eta, e, ac)
    q = e / rho
    if model == 1:
        return thrust_energy(rho, v, ac, eta, q)
    a = speed_of_sound(temp)
    return thrust_ramjet(temp, rho, v / a, ac, q, pi_d, eta_b, eta_n)


# ==========================================================================================
# point-mass dynamics
# ==========================================================================================
def point_mass_core(h, v, gam, rho, thrust, mass, sref, cd0, k, cl, relief):
    """Point-mass equations of motion (spherical non-rotating Earth, or flat).

    Written with arithmetic and ``np.sin``/``np.cos`` only so that the same source serves
    numpy arrays (the numpy path) and, compiled, scalars (the numba path). See
    :func:`workbench.physics.trajectory.point_mass_derivatives` for the equations.
    """
    r = EARTH_RADIUS + h
    ratio = EARTH_RADIUS / r
    g = G0 * (ratio * ratio)
    qs = 0.5 * rho * v * v * sref
    drag = qs * (cd0 + k * cl * cl)
    lift = qs * cl
    sg = np.sin(gam)
    cg = np.cos(gam)
    dv = (thrust - drag) / mass - g * sg
    if relief:
        dgam = lift / (mass * v) - (g / v - v / r) * cg
        dx = v * cg * ratio
    else:
        dgam = lift / (mass * v) - (g / v) * cg
        dx = v * cg
    dh = v * sg
    return dx, dh, dv, dgam


_pm_core = njit(cache=True, inline="always")(point_mass_core)


@njit(cache=True, inline="always")
def point_mass_rhs(h, v, gam, model, relief, kind, z, c_rho, c_o3, t_lev, layers, h_lo, h_hi,
                   P, i, seg):
    """(dx/dt, dh/dt, dV/dt, dgamma/dt) of sample i at (h, V, gamma), and the table
    interval of h (the search starts at ``seg``)."""
    rho, e, temp, seg = atm_eval_from(kind, z, c_rho, c_o3, t_lev, layers, h_lo, h_hi, h,
                                      P[i, P_RHOF], P[i, P_EF], seg)
    thrust = thrust_at(model, rho, e, temp, v, P[i, P_AC], P[i, P_ETA], P[i, P_PID],
                       P[i, P_ETAB], P[i, P_ETAN])
    dx, dh, dv, dg = _pm_core(h, v, gam, rho, thrust, P[i, P_MASS], P[i, P_SREF], P[i, P_CD0],
                              P[i, P_K], P[i, P_CL], relief)
    return dx, dh, dv, dg, seg


# ==========================================================================================
# extremum refinement (shared with the rigid-body kernel)
# ==========================================================================================
def hermite_extremum(h0, h1, d0, d1):
    """Extremum of the cubic Hermite through (0, h0), (1, h1) with end slopes d0, d1.

    d0 = dt dh/dt(t_n), d1 = dt dh/dt(t_n+1) of opposite signs. The derivative of the cubic,
    p'(s) = A s^2 + B s + C with A = 3 d0 + 3 d1 - 6 (h1 - h0), B = 6 (h1 - h0) - 4 d0 - 2 d1,
    C = d0, has exactly one root s in [0, 1] (a parabolic refinement of the sign change of
    dh/dt); returns (s, p(s)). Falls back to the linear zero of dh/dt if the parabola's root is
    not usable. Error O(dt^4) in time and O(dt^5) in altitude.
    """
    dh = h1 - h0
    a = 3.0 * d0 + 3.0 * d1 - 6.0 * dh
    b = 6.0 * dh - 4.0 * d0 - 2.0 * d1
    c = d0
    s = d0 / (d0 - d1)  # linear fallback
    disc = b * b - 4.0 * a * c
    if a != 0.0 and disc >= 0.0:
        sq = math.sqrt(disc)
        qq = -0.5 * (b + sq) if b >= 0.0 else -0.5 * (b - sq)
        r1 = qq / a
        r2 = c / qq if qq != 0.0 else -1.0
        if 0.0 <= r1 <= 1.0:
            s = r1
        elif 0.0 <= r2 <= 1.0:
            s = r2
    elif a == 0.0 and b != 0.0:
        r = -c / b
        if 0.0 <= r <= 1.0:
            s = r
    s2 = s * s
    s3 = s2 * s
    val = ((2.0 * s3 - 3.0 * s2 + 1.0) * h0 + (s3 - 2.0 * s2 + s) * d0
           + (-2.0 * s3 + 3.0 * s2) * h1 + (s3 - s2) * d1)
    return s, val


hermite_extremum_nb = njit(cache=True)(hermite_extremum)


@njit(cache=True)
def record_extremum(i, te, he, ext_t, ext_h, n_ext, last_h, max_amp, settled, amp_abs, amp_rel):
    """Append extremum (te, he) of sample i to its ring buffer unless the motion has settled.

    An extremum whose distance from the previous one is below max(amp_abs, amp_rel * largest
    amplitude so far) marks the sample settled: no further extrema are recorded (they would be
    integration noise). Returns the updated (last_h, max_amp, settled).
    """
    if settled:
        return last_h, max_amp, settled
    kk = ext_t.shape[1]
    if n_ext[i] > 0:
        amp = abs(he - last_h)
        if amp < max(amp_abs, amp_rel * max_amp):
            return last_h, max_amp, True
        if amp > max_amp:
            max_amp = amp
    j = n_ext[i] % kk
    ext_t[i, j] = te
    ext_h[i, j] = he
    n_ext[i] += 1
    return he, max_amp, settled


# ==========================================================================================
# the fused point-mass kernel
# ==========================================================================================
@njit(cache=True, parallel=True)
def integrate_point_mass(P, n_steps, out_every, n_out_i, model, relief, kind, z, c_rho, c_o3,
                         t_lev, layers, h_lo, h_hi, h_top, amp_abs, amp_rel,
                         y_out, t_end, status, ext_t, ext_h, n_ext, series_h, series_v,
                         series_a, store):
    """Integrate every sample with classical RK4; one sample per thread.

    Parameters (arrays of the first dimension n = samples)
    ----------------------------------------------------
    P : (n, N_PARAMS) per-sample parameters (columns ``P_*``).
    n_steps, out_every, n_out_i : (n,) int64 -- steps, steps per output interval, number of
        output times within the sample's duration.
    model, relief, kind : thrust code, centrifugal relief (spherical Earth) flag, atmosphere
        kind. z, c_rho, c_o3, t_lev, layers, h_lo, h_hi: the atmosphere table.
    h_top : escape altitude [m]. amp_abs, amp_rel : extremum amplitude floor.
    y_out (n, 4) [x, h, V, gamma], t_end (n,), status (n,) int8, ext_t / ext_h (n, K),
    n_ext (n,) int64 : outputs. series_h / series_v / series_a (n, n_out) : altitude, speed
    and speed of sound at the output times (written only if ``store``; entries after an
    event are left as they are, NaN).

    Step n: k1 = f(y_n) (which is also dh/dt at y_n for the extremum test on [t_n-1, t_n]),
    k2 = f(y_n + dt/2 k1), k3 = f(y_n + dt/2 k2), k4 = f(y_n + dt k3),
    y_n+1 = y_n + dt/6 (k1 + 2 k2 + 2 k3 + k4). The four evaluations share one call site
    (the stage loop), which keeps the compiled kernel small.
    """
    n = P.shape[0]
    for i in prange(n):
        rho_f = P[i, P_RHOF]
        e_f = P[i, P_EF]
        x = 0.0
        h = P[i, P_H0]
        v = P[i, P_V0]
        gam = P[i, P_GAM0]
        dt = P[i, P_DT]
        dur = P[i, P_DUR]
        nst = n_steps[i]
        every = out_every[i]
        st = K_OK
        t_stop = dur
        if store:
            _r, _e, temp = atm_eval(kind, z, c_rho, c_o3, t_lev, layers, h_lo, h_hi, h,
                                    rho_f, e_f)
            series_h[i, 0] = h
            series_v[i, 0] = v
            series_a[i, 0] = speed_of_sound(temp)
        last_h = 0.0
        max_amp = 0.0
        settled = False
        n_ext[i] = 0
        # previous accepted state and its dh/dt, for the extremum test
        h_prev = h
        hd_prev = 0.0
        hs_prev = 0.0
        t_prev = 0.0
        t = 0.0
        hs = 0.0
        half = 0.0
        kx = 0.0
        kh = 0.0
        kv = 0.0
        kg = 0.0
        ax = 0.0
        ah = 0.0
        av = 0.0
        ag = 0.0
        seg = 0
        for step in range(nst + 1):
            for stage in range(4):
                if stage == 0:
                    hi_ = h
                    vi = v
                    gi = gam
                elif stage < 3:
                    hi_ = h + half * kh
                    vi = v + half * kv
                    gi = gam + half * kg
                else:
                    hi_ = h + hs * kh
                    vi = v + hs * kv
                    gi = gam + hs * kg
                kx, kh, kv, kg, seg = point_mass_rhs(hi_, vi, gi, model, relief, kind, z,
                                                     c_rho, c_o3, t_lev, layers, h_lo, h_hi,
                                                     P, i, seg)
                if stage == 0:
                    # ---- altitude extrema: sign change of dh/dt on [t_prev, t] -----------
                    if step > 0 and ((hd_prev > 0.0 and kh <= 0.0)
                                     or (hd_prev < 0.0 and kh >= 0.0)):
                        s, he = hermite_extremum_nb(h_prev, h, hs_prev * hd_prev, hs_prev * kh)
                        last_h, max_amp, settled = record_extremum(
                            i, t_prev + s * hs_prev, he, ext_t, ext_h, n_ext, last_h, max_amp,
                            settled, amp_abs, amp_rel)
                    if step == nst:
                        break
                    hd_prev = kh
                    t = step * dt
                    hs = dt if step < nst - 1 else dur - t
                    half = 0.5 * hs
                    ax = kx
                    ah = kh
                    av = kv
                    ag = kg
                elif stage < 3:
                    ax = ax + 2.0 * kx
                    ah = ah + 2.0 * kh
                    av = av + 2.0 * kv
                    ag = ag + 2.0 * kg
                else:
                    ax = ax + kx
                    ah = ah + kh
                    av = av + kv
                    ag = ag + kg
            if step == nst:
                break
            sixth = hs / 6.0
            xn = x + sixth * ax
            hn = h + sixth * ah
            vn = v + sixth * av
            gn = gam + sixth * ag
            # ---- events ------------------------------------------------------------------
            if not (math.isfinite(xn) and math.isfinite(hn) and math.isfinite(vn)
                    and math.isfinite(gn)) or vn <= 0.0:
                st = K_DIVERGED
                t_stop = t
                break
            if hn <= 0.0 or hn > h_top:
                target = 0.0 if hn <= 0.0 else h_top
                st = K_CRASHED if hn <= 0.0 else K_ESCAPED
                f = (h - target) / (h - hn)
                x = x + f * (xn - x)
                v = v + f * (vn - v)
                gam = gam + f * (gn - gam)
                h = target
                t_stop = t + f * hs
                break
            h_prev = h
            hs_prev = hs
            t_prev = t
            x = xn
            h = hn
            v = vn
            gam = gn
            # ---- decimated output ------------------------------------------------------------
            if store and (step + 1) % every == 0:
                jj = (step + 1) // every
                if jj < n_out_i[i]:
                    _r, _e, temp = atm_eval(kind, z, c_rho, c_o3, t_lev, layers, h_lo, h_hi,
                                            h, rho_f, e_f)
                    series_h[i, jj] = h
                    series_v[i, jj] = v
                    series_a[i, jj] = speed_of_sound(temp)
        # after an event the series stay NaN (the flight has ended); the frozen state is in
        # y_out
        y_out[i, 0] = x
        y_out[i, 1] = h
        y_out[i, 2] = v
        y_out[i, 3] = gam
        t_end[i] = t_stop
        status[i] = st


# ==========================================================================================
# steady level-flight envelope (workbench.physics.flight.envelope)
# ==========================================================================================
ENV_OK, ENV_NO_EQUILIBRIUM, ENV_BEYOND = 0, 1, 4  # = registry.STATUS codes


@njit(cache=True, inline="always")
def level_excess(model, v, p):
    """T(v) - D(v) [N] in level flight: D = c v^2 (C_D0 + k C_L^2), c = rho S_ref / 2,
    C_L = m (g - v^2 inv_r) / (c v^2) (``flight.level_flight_lift``, ``flight.drag_polar``).

    ``p`` = (rho, T, e, m, S_ref, A_c, C_D0, k, eta, pi_d, eta_b, eta_n, g, 1/(R+h)) of one
    sample (1/(R+h) = 0 without centrifugal relief).
    """
    rho, temp, e, m, sref, ac, cd0, k, eta, pi_d, eta_b, eta_n, g, inv_r = p
    v2 = v * v
    qs = 0.5 * rho * sref * v2
    cl = m * (g - v2 * inv_r) / qs
    drag = qs * (cd0 + k * cl * cl)
    return thrust_at(model, rho, e, temp, v, ac, eta, pi_d, eta_b, eta_n) - drag


@njit(cache=True)
def _illinois(model, a, b, fa, fb, p):
    """Illinois (modified regula falsi) root of T - D in [a, b], f(a) f(b) <= 0; stops when
    the iterate moves by less than 1e-12 relative, the bracket is that narrow, or f = 0."""
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    side = 0
    prev = math.nan
    c = b
    for _ in range(100):
        c = (a * fb - b * fa) / (fb - fa)
        if not (c >= min(a, b) and c <= max(a, b)):
            c = 0.5 * (a + b)
        fc = level_excess(model, c, p)
        if (fc > 0.0) == (fa > 0.0):
            if side == 1:
                fb *= 0.5
            a, fa, side = c, fc, 1
        else:
            if side == -1:
                fa *= 0.5
            b, fb, side = c, fc, -1
        tol = 1e-12 * abs(c)
        if fc == 0.0 or abs(b - a) <= tol or abs(c - prev) <= tol:
            break
        prev = c
    return c


@njit(cache=True)
def _golden_max(model, lo, hi, p):
    """Golden-section maximum of T - D on [lo, hi] (relative width 1e-10): (v, f(v))."""
    invphi = 0.6180339887498949
    x1 = hi - invphi * (hi - lo)
    x2 = lo + invphi * (hi - lo)
    f1 = level_excess(model, x1, p)
    f2 = level_excess(model, x2, p)
    for _ in range(200):
        if hi - lo <= 1e-10 * hi:
            break
        if f1 > f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - invphi * (hi - lo)
            f1 = level_excess(model, x1, p)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + invphi * (hi - lo)
            f2 = level_excess(model, x2, p)
    return (x1, f1) if f1 > f2 else (x2, f2)


@njit(cache=True, parallel=True)
def envelope_kernel(model, relief, grid, h, rho, temp, e, m, sref, ac, cd0, k, eta, pi_d, eta_b,
                    eta_n, vmax, vmin, status):
    """Level-flight envelope of every sample, one sample per thread (see ``flight.envelope``).

    T - D is tabulated on ``grid``; the highest grid point with T >= D and the next one
    bracket the sustainable speed, the lowest such point and the previous one the minimum
    speed; both are refined by :func:`_illinois`. Where no grid point has T >= D, a parabola
    in ln v through the grid maximum and its neighbours estimates how far the true maximum
    rises above the grid maximum; where twice that reaches zero the maximum is refined
    (:func:`_golden_max`) and, if T >= D there, both envelope edges are found on either
    side of it (both equal it when the curves are exactly tangent).
    """
    n_grid = grid.shape[0]
    for i in prange(h.shape[0]):
        r = EARTH_RADIUS + h[i]
        g = G0 * (EARTH_RADIUS / r) ** 2
        inv_r = 1.0 / r if relief else 0.0
        a_ = (rho[i], temp[i], e[i], m[i], sref[i], ac[i], cd0[i], k[i], eta[i], pi_d[i],
              eta_b[i], eta_n[i], g, inv_r)
        ex = np.empty(n_grid)
        first = -1
        last = -1
        peak = 0
        for j in range(n_grid):
            f = level_excess(model, grid[j], a_)
            if f != f:
                f = -math.inf
            ex[j] = f
            if f >= 0.0:
                if first < 0:
                    first = j
                last = j
            if f > ex[peak]:
                peak = j
        vmax[i] = 0.0
        vmin[i] = math.nan
        status[i] = ENV_NO_EQUILIBRIUM
        if first >= 0:
            status[i] = ENV_OK
            if last == n_grid - 1:
                vmax[i] = math.nan
                status[i] = ENV_BEYOND
            else:
                vmax[i] = _illinois(model, grid[last], grid[last + 1], ex[last], ex[last + 1],
                                    a_)
            if first == 0:
                vmin[i] = 0.0
            else:
                vmin[i] = _illinois(model, grid[first - 1], grid[first], ex[first - 1],
                                    ex[first], a_)
            continue
        peak = min(max(peak, 1), n_grid - 2)
        y0, ym, yp = ex[peak], ex[peak - 1], ex[peak + 1]
        if not (y0 > -math.inf):
            continue
        curv = ym + yp - 2.0 * y0
        lift = (yp - ym) ** 2 / (8.0 * (2.0 * y0 - ym - yp)) if curv < 0.0 else math.inf
        if y0 + 2.0 * lift + 1e-12 * abs(y0) < 0.0:
            continue
        v_pk, f_pk = _golden_max(model, grid[peak - 1], grid[peak + 1], a_)
        if f_pk >= 0.0:
            status[i] = ENV_OK
            vmax[i] = _illinois(model, v_pk, grid[peak + 1], f_pk, yp, a_)
            vmin[i] = _illinois(model, grid[peak - 1], v_pk, ym, f_pk, a_)
