"""Equations of motion of both trajectory models and the compiled RK4 loops that fly them.

:func:`integrate` is the only time integrator of the package: classical fixed-step RK4
(Butcher 1987; the paper's choice) with the events, the altitude-extremum detection and the
decimated output, every step of a sample inside one compiled loop. The scalar loop
:func:`_fly` (one sample per thread, numba ``prange``) flies either right-hand side:

* :func:`point_mass_rhs` (``dynamics = "point-mass"``, states x, h, V, gamma; equations in
  :mod:`workbench.physics.trajectory`);
* :func:`rigid_body_rhs` (``dynamics = "rigid-body"``, 13 states; equations in
  :mod:`workbench.physics.rigid_body`).

The point mass over an AFGL table is flown by :func:`_fly_lanes` instead: 16 samples in lock
step, every stage in vectorised loops (:mod:`workbench.physics.lanes`), the same semantics
and numbers equal to the scalar loop's to the ulps of its inline exp, sin and cos.

Both evaluate the atmosphere with :func:`workbench.atmosphere.profile_state` and thrust, lift
and drag with :mod:`workbench.physics.equations`, the same compiled functions as the steady
envelope. Per-sample parameters travel by name in one record array of dtype :data:`PARAMS`
(fields :data:`FIELDS`); the point-mass model ignores the rigid-body fields.

Events (after every step): a non-finite state or a speed <= 0 -> ``diverged`` (frozen at the
last finite state); h <= 0 -> ``crashed``, h > ``h_top`` -> ``escaped`` (frozen at the state
linearly interpolated to the crossing). Altitude extrema: a sign change of dh/dt between two
steps is refined on the cubic Hermite through the two states (:func:`hermite_extremum`) and
kept in a ring buffer until the motion settles (:func:`record_extremum`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from workbench.atmosphere.profiles import KIND_PPOLY, profile_point
from workbench.physics import equations as eq
from workbench.physics.constants import EARTH_RADIUS, EARTH_ROTATION_RATE
from workbench.physics.lanes import (LANES, N_RHS_ROWS, R_BAD, R_DH, R_DX, R_LOAD, R_SOUND, R_V,
                                     R_X, lane_point_mass_rhs, load_parameters, reset_intervals)

__all__ = ["FIELDS", "PARAMS", "STATUS_NAMES", "N_STATES", "integrate", "integrate_lanes",
           "integrate_scalar", "point_mass_rhs", "rigid_body_rhs", "hermite_extremum",
           "record_extremum", "parameter_records"]

#: Per-sample parameters of both models, by name: vehicle and thrust (SI), the trimmed
#: lift coefficient, the atmosphere factors (rho = density_factor rho_prof,
#: e = energy_factor n_O3,prof), the step and duration [s]; then the rigid body's
#: aerodynamic derivatives (paper eqs. 12-17), reference length [m], principal inertias
#: [kg m^2] and trim angle of attack [rad].
FIELDS = ("mass", "reference_area", "capture_area", "drag_coefficient", "induced_drag_factor",
          "lift_coefficient", "efficiency", "inlet_recovery", "combustion_efficiency",
          "nozzle_efficiency", "density_factor", "energy_factor", "time_step", "duration",
          "C_A", "C_N_alpha", "C_Y_beta", "C_m_alpha", "C_m_q", "C_n_beta", "C_n_r", "C_n_p",
          "C_l", "C_l_p", "reference_length", "inertia_xx", "inertia_yy", "inertia_zz",
          "alpha_trim")
#: The record dtype of :data:`FIELDS`.
PARAMS = np.dtype([(name, "f8") for name in FIELDS])
#: Kernel status code -> name.
STATUS_NAMES = ("ok", "crashed", "escaped", "diverged")
_OK, _CRASHED, _ESCAPED, _DIVERGED = range(4)
#: States per dynamics code (0 point mass, 1 rigid body) and the index of h among them.
N_STATES = (4, 13)
_ALTITUDE_INDEX = (1, 2)


def parameter_records(n: int, **columns) -> np.ndarray:
    """A (n,) record array of :data:`PARAMS` with the given columns (the rest NaN)."""
    unknown = set(columns) - set(FIELDS)
    if unknown:
        raise ValueError(f"unknown trajectory parameter(s) {sorted(unknown)}; one of {FIELDS}")
    rec = np.full(n, np.nan, dtype=PARAMS)
    for name, values in columns.items():
        rec[name] = values
    return rec


# ---- right-hand sides ------------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def point_mass_rhs(y, out, c, model, relief, atm, seg):
    """d/dt of (x, h, V, gamma) into ``out`` for parameters ``c`` (a :data:`PARAMS` record).

    dV/dt = (T - D)/m - g sin(gamma); dgamma/dt = L/(m V) - (g/V - V/(R+h)) cos(gamma);
    dh/dt = V sin(gamma); dx/dt = V cos(gamma) R/(R+h) (flat Earth: no V/(R+h), dx/dt =
    V cos(gamma)); D = drag polar at the fixed C_L, L = 1/2 rho V^2 S_ref C_L.
    Returns (speed of sound [m/s], V [m/s], load factor L/(m g(h)), atmosphere interval).
    """
    h = y[1]
    v = y[2]
    gam = y[3]
    temp, rho_p, n_o3, _p, seg = profile_point(atm, h, seg)
    rho = c.density_factor * rho_p
    e = c.energy_factor * n_o3
    thrust = eq.thrust(model, rho, e, temp, v, c.capture_area, c.efficiency, c.inlet_recovery,
                       c.combustion_efficiency, c.nozzle_efficiency)
    cl = c.lift_coefficient
    drag = eq.drag_polar(rho, v, c.reference_area, c.drag_coefficient, c.induced_drag_factor, cl)
    lift = 0.5 * rho * v * v * c.reference_area * cl
    g = eq.gravity(h)
    r = EARTH_RADIUS + h
    m = c.mass
    sg = math.sin(gam)
    cg = math.cos(gam)
    out[2] = (thrust - drag) / m - g * sg
    if relief:
        out[3] = lift / (m * v) - (g / v - v / r) * cg
        out[0] = v * cg * (EARTH_RADIUS / r)
    else:
        out[3] = lift / (m * v) - (g / v) * cg
        out[0] = v * cg
    out[1] = v * sg
    return eq.speed_of_sound(temp), v, abs(lift) / (m * g), seg


@njit(cache=True, error_model="numpy", inline="always")
def rigid_body_rhs(y, out, c, model, earth, atm, seg):
    """d/dt of the 13 rigid-body states into ``out`` (equations in
    :mod:`workbench.physics.rigid_body`); ``earth`` 0 flat, 1 spherical, 2 rotating.
    Returns (speed of sound [m/s], airspeed [m/s], load factor |F_aero,normal|/(m g(h)),
    atmosphere interval)."""
    h = y[2]
    vn = y[3]
    ve = y[4]
    vd = y[5]
    q0 = y[6]
    q1 = y[7]
    q2 = y[8]
    q3 = y[9]
    p = y[10]
    q = y[11]
    r = y[12]
    c11 = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
    c12 = 2.0 * (q1 * q2 + q0 * q3)
    c13 = 2.0 * (q1 * q3 - q0 * q2)
    c21 = 2.0 * (q1 * q2 - q0 * q3)
    c22 = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3
    c23 = 2.0 * (q2 * q3 + q0 * q1)
    c31 = 2.0 * (q1 * q3 + q0 * q2)
    c32 = 2.0 * (q2 * q3 - q0 * q1)
    c33 = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
    u = c11 * vn + c12 * ve + c13 * vd
    vb = c21 * vn + c22 * ve + c23 * vd
    w = c31 * vn + c32 * ve + c33 * vd
    vt = math.sqrt(u * u + vb * vb + w * w)
    alpha = math.atan2(w, u)
    beta = math.asin(vb / vt) if vt > 0.0 else 0.0

    temp, rho_p, n_o3, _p, seg = profile_point(atm, h, seg)
    rho = c.density_factor * rho_p
    e = c.energy_factor * n_o3
    thrust = eq.thrust(model, rho, e, temp, vt, c.capture_area, c.efficiency, c.inlet_recovery,
                       c.combustion_efficiency, c.nozzle_efficiency)

    rr = EARTH_RADIUS + h
    g = eq.gravity(h)
    if earth == 0:
        wie_n = 0.0
        wie_d = 0.0
        wen_n = 0.0
        wen_e = 0.0
        wen_d = 0.0
        out[0] = vn
        out[1] = ve
    else:
        lat = y[0]
        clat = math.cos(lat)
        slat = math.sin(lat)
        lat_dot = vn / rr
        lon_dot = ve / (rr * clat)
        out[0] = lat_dot
        out[1] = lon_dot
        wen_n = lon_dot * clat
        wen_e = -lat_dot
        wen_d = -lon_dot * slat
        if earth == 2:
            wie_n = EARTH_ROTATION_RATE * clat
            wie_d = -EARTH_ROTATION_RATE * slat
        else:
            wie_n = 0.0
            wie_d = 0.0
    out[2] = -vd

    # body rates relative to the air (Earth) and to NED
    pe = p - (c11 * wie_n + c13 * wie_d)
    qe = q - (c21 * wie_n + c23 * wie_d)
    re = r - (c31 * wie_n + c33 * wie_d)
    win_n = wie_n + wen_n
    win_e = wen_e
    win_d = wie_d + wen_d
    pn = p - (c11 * win_n + c12 * win_e + c13 * win_d)
    qn = q - (c21 * win_n + c22 * win_e + c23 * win_d)
    rn = r - (c31 * win_n + c32 * win_e + c33 * win_d)

    qbar_s = 0.5 * rho * vt * vt * c.reference_area
    lref = c.reference_length
    kk = lref / (2.0 * vt) if vt > 0.0 else 0.0
    ax = -qbar_s * c.C_A
    fy = -qbar_s * c.C_Y_beta * beta
    fz = -qbar_s * c.C_N_alpha * alpha
    fx = thrust + ax
    mx = qbar_s * lref * (c.C_l + c.C_l_p * pe * kk)
    my = qbar_s * lref * (c.C_m_alpha * (alpha - c.alpha_trim) + c.C_m_q * qe * kk)
    mz = qbar_s * lref * (c.C_n_beta * beta + (c.C_n_r * re + c.C_n_p * pe) * kk)

    ixx = c.inertia_xx
    iyy = c.inertia_yy
    izz = c.inertia_zz
    out[10] = (mx + (iyy - izz) * q * r) / ixx
    out[11] = (my + (izz - ixx) * r * p) / iyy
    out[12] = (mz + (ixx - iyy) * p * q) / izz

    m = c.mass
    fn = (c11 * fx + c21 * fy + c31 * fz) / m
    fe = (c12 * fx + c22 * fy + c32 * fz) / m
    fd = (c13 * fx + c23 * fy + c33 * fz) / m
    # Coriolis and transport: -(2 w_ie + w_en) x V
    an = 2.0 * wie_n + wen_n
    ae = wen_e
    ad = 2.0 * wie_d + wen_d
    cor_n = -(ae * vd - ad * ve)
    cor_e = -(ad * vn - an * vd)
    cor_d = -(an * ve - ae * vn)
    # centripetal: -w_ie x (w_ie x r), r = (0, 0, -rr): (-wie_d wie_n rr, 0, wie_n^2 rr)
    out[3] = fn + cor_n + wie_d * wie_n * rr
    out[4] = fe + cor_e
    out[5] = fd + g + cor_d - wie_n * wie_n * rr

    out[6] = 0.5 * (-pn * q1 - qn * q2 - rn * q3)
    out[7] = 0.5 * (pn * q0 + rn * q2 - qn * q3)
    out[8] = 0.5 * (qn * q0 - rn * q1 + pn * q3)
    out[9] = 0.5 * (rn * q0 + qn * q1 - pn * q2)

    # aerodynamic force normal to the velocity (the rigid body's lift), for the load factor
    normal = 0.0
    if vt > 0.0:
        along = (ax * u + fy * vb + fz * w) / vt
        normal = math.sqrt(max(ax * ax + fy * fy + fz * fz - along * along, 0.0))
    return eq.speed_of_sound(temp), vt, normal / (m * g), seg


@njit(cache=True, error_model="numpy", inline="always")
def _rhs(dyn, y, out, c, model, earth, atm, seg):
    if dyn == 0:
        return point_mass_rhs(y, out, c, model, earth != 0, atm, seg)
    return rigid_body_rhs(y, out, c, model, earth, atm, seg)


# ---- extrema ---------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


# ---- the integrator --------------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def _fly(i, dyn, model, earth, atm, prm, y0, n_steps, out_every, n_out_i, h_top, amp_abs,
         amp_rel, y_out, t_end, status, ext_t, ext_h, n_ext, extremes, series_h, series_v,
         series_a, store):
    """Sample i from its initial state to the end of its flight (see :func:`integrate`)."""
    ns = N_STATES[dyn]
    ih = _ALTITUDE_INDEX[dyn]
    c = prm[i]
    y = y0[i].copy()
    yi = np.empty(ns)
    kk = np.empty(ns)
    acc = np.empty(ns)
    yn = np.empty(ns)
    dt = c.time_step
    dur = c.duration
    nst = n_steps[i]
    every = out_every[i]
    st = _OK
    t_stop = dur
    last_h = 0.0
    max_amp = 0.0
    settled = False
    n_ext[i] = 0
    h_min = y[ih]
    h_max = y[ih]
    load_max = 0.0
    h_prev = y[ih]
    hd_prev = 0.0
    hs_prev = 0.0
    t_prev = 0.0
    t = 0.0
    hs = 0.0
    half = 0.0
    seg = 0
    for step in range(nst + 1):
        for stage in range(4):
            if stage == 0:
                for m in range(ns):
                    yi[m] = y[m]
            elif stage < 3:
                for m in range(ns):
                    yi[m] = y[m] + half * kk[m]
            else:
                for m in range(ns):
                    yi[m] = y[m] + hs * kk[m]
            a_s, speed, load, seg = _rhs(dyn, yi, kk, c, model, earth, atm, seg)
            if stage == 0:
                load_max = max(load_max, load)
                hd = kk[ih]
                if step > 0 and ((hd_prev > 0.0 and hd <= 0.0)
                                 or (hd_prev < 0.0 and hd >= 0.0)):
                    s, he = hermite_extremum(h_prev, y[ih], hs_prev * hd_prev, hs_prev * hd)
                    h_min = min(h_min, he)
                    h_max = max(h_max, he)
                    last_h, max_amp, settled = record_extremum(
                        i, t_prev + s * hs_prev, he, ext_t, ext_h, n_ext, last_h, max_amp,
                        settled, amp_abs, amp_rel)
                if store and step % every == 0:
                    jj = step // every
                    if jj < n_out_i[i]:
                        series_h[i, jj] = y[ih]
                        series_v[i, jj] = speed
                        series_a[i, jj] = a_s
                if step == nst:
                    break
                hd_prev = hd
                t = step * dt
                hs = dt if step < nst - 1 else dur - t
                half = 0.5 * hs
                for m in range(ns):
                    acc[m] = kk[m]
            elif stage < 3:
                for m in range(ns):
                    acc[m] = acc[m] + 2.0 * kk[m]
            else:
                for m in range(ns):
                    acc[m] = acc[m] + kk[m]
        if step == nst:
            break
        sixth = hs / 6.0
        finite = True
        for m in range(ns):
            yn[m] = y[m] + sixth * acc[m]
            if not math.isfinite(yn[m]):
                finite = False
            elif abs(yn[m]) < 1e-280:
                yn[m] = 0.0  # flush decaying rates before they turn subnormal (slow)
        if dyn == 1 and finite:
            nq = math.sqrt(yn[6] * yn[6] + yn[7] * yn[7] + yn[8] * yn[8] + yn[9] * yn[9])
            for m in range(6, 10):
                yn[m] = yn[m] / nq
        if dyn == 0:
            moving = yn[2] > 0.0
        else:
            moving = yn[3] * yn[3] + yn[4] * yn[4] + yn[5] * yn[5] > 0.0
        if not finite or not moving:
            st = _DIVERGED
            t_stop = t
            break
        if yn[ih] <= 0.0 or yn[ih] > h_top:
            target = 0.0 if yn[ih] <= 0.0 else h_top
            st = _CRASHED if yn[ih] <= 0.0 else _ESCAPED
            f = (y[ih] - target) / (y[ih] - yn[ih])
            for m in range(ns):
                y[m] = y[m] + f * (yn[m] - y[m])
            y[ih] = target
            t_stop = t + f * hs
            h_min = min(h_min, target)
            h_max = max(h_max, target)
            break
        h_prev = y[ih]
        hs_prev = hs
        t_prev = t
        for m in range(ns):
            y[m] = yn[m]
        h_min = min(h_min, y[ih])
        h_max = max(h_max, y[ih])
    for m in range(ns):
        y_out[i, m] = y[m]
    t_end[i] = t_stop
    status[i] = st
    extremes[i, 0] = h_min
    extremes[i, 1] = h_max
    extremes[i, 2] = load_max


# ---- the lane integrator (point mass, AFGL tables) ------------------------------------------
#: Rows of the lane buffer after :data:`workbench.physics.lanes.ROW_NAMES`: the state, the RK4
#: sum, the new state, and the per-lane scalars of :func:`_fly`.
_LANE_ROWS = ("y_x", "y_h", "y_v", "y_gamma", "acc_x", "acc_h", "acc_v", "acc_gamma", "yn_x",
              "yn_h", "yn_v", "yn_gamma", "time_step", "duration", "t_stop", "last_h",
              "max_amp", "h_min", "h_max", "load_max", "h_prev", "hd_prev", "hs_prev",
              "t_prev", "t", "hs", "half", "stepping", "flag")
#: (Offsets in the flat buffer, as :data:`workbench.physics.lanes.ROW_NAMES`.)
(_Y, _ACC, _YN) = (N_RHS_ROWS * LANES, (N_RHS_ROWS + 4) * LANES, (N_RHS_ROWS + 8) * LANES)
(_DT, _DUR, _TSTOP, _LASTH, _MAXAMP, _HMIN, _HMAX, _LOADMAX, _HPREV, _HDPREV, _HSPREV, _TPREV,
 _T, _HS, _HALF, _STEPPING, _FLAG) = (k * LANES for k in range(N_RHS_ROWS + 12,
                                                               N_RHS_ROWS + len(_LANE_ROWS)))
_N_ROWS = N_RHS_ROWS + len(_LANE_ROWS)
#: Integer rows (offsets in a flat int64 buffer): sample index, steps, steps per output, next
#: output step, next output index, done, settled, status.
(_I_IDX, _I_NST, _I_EVERY, _I_NEXT, _I_JJ, _I_DONE, _I_SETTLED, _I_STATUS) = (
    k * LANES for k in range(8))
_N_IROWS = 8


@njit(cache=True, error_model="numpy", inline="always")
def _lane_stage(model, relief, atm, prm, w, iw, seg, ys, ks, first):
    """Derivatives of the stage input rows of every lane (:func:`lane_point_mass_rhs`); a
    lane outside the inline functions' ranges is evaluated again by :func:`point_mass_rhs`
    (libm), so that its numbers are the scalar engine's."""
    if lane_point_mass_rhs(model, relief, atm, w, seg, first):
        for l in range(LANES):
            if w[R_BAD + l] != 0.0:
                for m in range(4):
                    ys[m] = w[R_X + m * LANES + l]
                a_s, _v, load, _seg = point_mass_rhs(ys, ks, prm[iw[_I_IDX + l]], model,
                                                     relief, atm, seg[l])
                for m in range(4):
                    w[R_DX + m * LANES + l] = ks[m]
                w[R_SOUND + l] = a_s
                w[R_LOAD + l] = load


@njit(cache=True, error_model="numpy", inline="always")
def _lane_bookkeeping(step, w, iw, amp_abs, amp_rel, ext_t, ext_h, n_ext, n_out_i, series_h,
                      series_v, series_a, store):
    """After k1 of global step ``step``: the load factor, the extremum test on the last
    interval, the stored output and the end of each running lane (per lane, in the order of
    :func:`_fly`), then the step sizes of the lanes that go on. Returns how many go on."""
    n_flag = 0
    for l in range(LANES):
        live = iw[_I_DONE + l] == 0
        load_max = w[_LOADMAX + l]
        new_max = max(load_max, w[R_LOAD + l])
        w[_LOADMAX + l] = new_max if live else load_max
        hd = w[R_DH + l]
        hdp = w[_HDPREV + l]
        # bitwise & and | of bools: no short circuit, no branch (the loop vectorises)
        turn = (step > 0) & (((hdp > 0.0) & (hd <= 0.0)) | ((hdp < 0.0) & (hd >= 0.0)))
        flag = live & (turn | (store & (step == iw[_I_NEXT + l])) | (step == iw[_I_NST + l]))
        w[_FLAG + l] = 1.0 if flag else 0.0
        n_flag += 1 if flag else 0
    if n_flag:
        for l in range(LANES):
            if w[_FLAG + l] == 0.0:
                continue
            i = iw[_I_IDX + l]
            hd = w[R_DH + l]
            hdp = w[_HDPREV + l]
            if step > 0 and ((hdp > 0.0 and hd <= 0.0) or (hdp < 0.0 and hd >= 0.0)):
                hsp = w[_HSPREV + l]
                s, he = hermite_extremum(w[_HPREV + l], w[_Y + LANES + l], hsp * hdp, hsp * hd)
                w[_HMIN + l] = min(w[_HMIN + l], he)
                w[_HMAX + l] = max(w[_HMAX + l], he)
                last_h, max_amp, settled = record_extremum(
                    i, w[_TPREV + l] + s * hsp, he, ext_t, ext_h, n_ext, w[_LASTH + l],
                    w[_MAXAMP + l], iw[_I_SETTLED + l] != 0, amp_abs, amp_rel)
                w[_LASTH + l] = last_h
                w[_MAXAMP + l] = max_amp
                iw[_I_SETTLED + l] = 1 if settled else 0
            if store and step == iw[_I_NEXT + l]:
                jj = iw[_I_JJ + l]
                if jj < n_out_i[i]:
                    series_h[i, jj] = w[_Y + LANES + l]
                    series_v[i, jj] = w[R_V + l]
                    series_a[i, jj] = w[R_SOUND + l]
                iw[_I_JJ + l] = jj + 1
                iw[_I_NEXT + l] = step + iw[_I_EVERY + l]
            if step == iw[_I_NST + l]:
                iw[_I_DONE + l] = 1
    n_stepping = 0
    for l in range(LANES):
        go = iw[_I_DONE + l] == 0
        n_stepping += 1 if go else 0
        w[_STEPPING + l] = 1.0 if go else 0.0
        dt = w[_DT + l]
        t = step * dt
        rest = w[_DUR + l] - t
        hs = dt if step < iw[_I_NST + l] - 1 else rest
        hd = w[R_DH + l]
        hd_prev = w[_HDPREV + l]
        t_old = w[_T + l]
        hs_old = w[_HS + l]
        half_old = w[_HALF + l]
        w[_HDPREV + l] = hd if go else hd_prev
        w[_T + l] = t if go else t_old
        w[_HS + l] = hs if go else hs_old
        w[_HALF + l] = 0.5 * hs if go else half_old
    return n_stepping


@njit(cache=True, error_model="numpy")
def _fly_lanes(start, model, relief, atm, prm, y0, n_steps, out_every, n_out_i, h_top, amp_abs,
               amp_rel, y_out, t_end, status, ext_t, ext_h, n_ext, extremes, series_h,
               series_v, series_a, store):
    """Point-mass samples start .. start + 15 in lock step (see :func:`integrate`).

    Lane l flies sample start + l; past the end of the chunk, a copy of sample ``start`` that
    is marked finished from the beginning (it computes every stage, its results are
    discarded). All lanes take global step ``step`` together; a lane that has finished (its
    last step, or an event) is masked: its state and scalars stay exactly as they were at its
    end while the others go on. The common path is branch-free over the lanes; extrema,
    stored outputs, the end of a lane and events are handled per lane in scalar code, in the
    order :func:`_fly` does them.
    """
    n = prm.shape[0]
    w = np.zeros(_N_ROWS * LANES)
    iw = np.zeros(_N_IROWS * LANES, np.int64)
    seg = np.zeros(LANES, np.int64)
    ys = np.empty(4)
    ks = np.empty(4)
    reset_intervals(w, seg)
    max_steps = 0
    for l in range(LANES):
        i = start + l if start + l < n else start
        c = prm[i]
        load_parameters(w, l, c)
        iw[_I_IDX + l] = i
        iw[_I_NST + l] = n_steps[i]
        iw[_I_EVERY + l] = out_every[i]
        iw[_I_DONE + l] = 0 if start + l < n else 1
        iw[_I_STATUS + l] = _OK
        for m in range(4):
            w[_Y + m * LANES + l] = y0[i, m]
        w[_DT + l] = c.time_step
        w[_DUR + l] = c.duration
        w[_TSTOP + l] = c.duration
        w[_HMIN + l] = y0[i, 1]
        w[_HMAX + l] = y0[i, 1]
        w[_HPREV + l] = y0[i, 1]
        if start + l < n:
            n_ext[i] = 0
            max_steps = max(max_steps, n_steps[i])
    for step in range(max_steps + 1):
        running = True
        for stage in range(4):
            # the stage input: y_n, y_n + dt/2 k1, y_n + dt/2 k2, y_n + dt k3 (a finished
            # lane evaluates its frozen state). Loops over lanes with the 4 components
            # written out and every load before the select: so LLVM vectorises them (a nest
            # over components and lanes, or a load inside a conditional, stays scalar).
            if stage == 0:  # (4 consecutive rows: one flat loop)
                for j in range(4 * LANES):
                    w[R_X + j] = w[_Y + j]
            else:
                fr = _HALF if stage < 3 else _HS
                for l in range(LANES):
                    go = w[_STEPPING + l] != 0.0
                    f = w[fr + l]
                    y_0 = w[_Y + l]
                    y_1 = w[_Y + LANES + l]
                    y_2 = w[_Y + 2 * LANES + l]
                    y_3 = w[_Y + 3 * LANES + l]
                    s_0 = y_0 + f * w[R_DX + l]
                    s_1 = y_1 + f * w[R_DX + LANES + l]
                    s_2 = y_2 + f * w[R_DX + 2 * LANES + l]
                    s_3 = y_3 + f * w[R_DX + 3 * LANES + l]
                    w[R_X + l] = s_0 if go else y_0
                    w[R_X + LANES + l] = s_1 if go else y_1
                    w[R_X + 2 * LANES + l] = s_2 if go else y_2
                    w[R_X + 3 * LANES + l] = s_3 if go else y_3
            _lane_stage(model, relief, atm, prm, w, iw, seg, ys, ks, stage == 0)
            if stage == 0:
                if _lane_bookkeeping(step, w, iw, amp_abs, amp_rel, ext_t, ext_h, n_ext,
                                     n_out_i, series_h, series_v, series_a, store) == 0:
                    running = False
                    break
                for j in range(4 * LANES):
                    w[_ACC + j] = w[R_DX + j]
            elif stage < 3:
                for j in range(4 * LANES):
                    w[_ACC + j] = w[_ACC + j] + 2.0 * w[R_DX + j]
            else:
                for j in range(4 * LANES):
                    w[_ACC + j] = w[_ACC + j] + w[R_DX + j]
        if not running:
            break
        # ---- y_n+1 = y_n + dt/6 (k1 + 2 k2 + 2 k3 + k4), subnormals flushed; the events
        n_event = 0
        for l in range(LANES):
            sixth = w[_HS + l] / 6.0
            yn_0 = w[_Y + l] + sixth * w[_ACC + l]
            yn_1 = w[_Y + LANES + l] + sixth * w[_ACC + LANES + l]
            yn_2 = w[_Y + 2 * LANES + l] + sixth * w[_ACC + 2 * LANES + l]
            yn_3 = w[_Y + 3 * LANES + l] + sixth * w[_ACC + 3 * LANES + l]
            finite = (math.isfinite(yn_0) & math.isfinite(yn_1) & math.isfinite(yn_2)
                      & math.isfinite(yn_3))
            w[_YN + l] = 0.0 if abs(yn_0) < 1e-280 else yn_0
            w[_YN + LANES + l] = 0.0 if abs(yn_1) < 1e-280 else yn_1
            w[_YN + 2 * LANES + l] = 0.0 if abs(yn_2) < 1e-280 else yn_2
            w[_YN + 3 * LANES + l] = 0.0 if abs(yn_3) < 1e-280 else yn_3
            hn = w[_YN + LANES + l]
            event = ((w[_STEPPING + l] != 0.0)
                     & ((not finite) | (not w[_YN + 2 * LANES + l] > 0.0) | (hn <= 0.0)
                        | (hn > h_top)))
            w[_FLAG + l] = 1.0 if event else 0.0
            n_event += 1 if event else 0
        if n_event:
            for l in range(LANES):
                if w[_FLAG + l] == 0.0:
                    continue
                finite = True
                for m in range(4):
                    if not math.isfinite(w[_YN + m * LANES + l]):
                        finite = False
                iw[_I_DONE + l] = 1
                w[_STEPPING + l] = 0.0
                if not finite or not w[_YN + 2 * LANES + l] > 0.0:
                    iw[_I_STATUS + l] = _DIVERGED
                    w[_TSTOP + l] = w[_T + l]
                    continue
                hn = w[_YN + LANES + l]
                target = 0.0 if hn <= 0.0 else h_top
                iw[_I_STATUS + l] = _CRASHED if hn <= 0.0 else _ESCAPED
                f = (w[_Y + LANES + l] - target) / (w[_Y + LANES + l] - hn)
                for m in range(4):
                    y_m = w[_Y + m * LANES + l]
                    w[_Y + m * LANES + l] = y_m + f * (w[_YN + m * LANES + l] - y_m)
                w[_Y + LANES + l] = target
                w[_TSTOP + l] = w[_T + l] + f * w[_HS + l]
                w[_HMIN + l] = min(w[_HMIN + l], target)
                w[_HMAX + l] = max(w[_HMAX + l], target)
        for l in range(LANES):  # the lanes that took the step move on
            go = w[_STEPPING + l] != 0.0
            y_0 = w[_Y + l]
            y_1 = w[_Y + LANES + l]
            y_2 = w[_Y + 2 * LANES + l]
            y_3 = w[_Y + 3 * LANES + l]
            yn_0 = w[_YN + l]
            yn_1 = w[_YN + LANES + l]
            yn_2 = w[_YN + 2 * LANES + l]
            yn_3 = w[_YN + 3 * LANES + l]
            h_prev = w[_HPREV + l]
            hs_prev = w[_HSPREV + l]
            t_prev = w[_TPREV + l]
            hs = w[_HS + l]
            t = w[_T + l]
            h_min = w[_HMIN + l]
            h_max = w[_HMAX + l]
            new_min = min(h_min, yn_1)
            new_max = max(h_max, yn_1)
            w[_HPREV + l] = y_1 if go else h_prev
            w[_HSPREV + l] = hs if go else hs_prev
            w[_TPREV + l] = t if go else t_prev
            w[_Y + l] = yn_0 if go else y_0
            w[_Y + LANES + l] = yn_1 if go else y_1
            w[_Y + 2 * LANES + l] = yn_2 if go else y_2
            w[_Y + 3 * LANES + l] = yn_3 if go else y_3
            w[_HMIN + l] = new_min if go else h_min
            w[_HMAX + l] = new_max if go else h_max
    for l in range(LANES):
        if start + l >= n:
            break
        i = start + l
        for m in range(4):
            y_out[i, m] = w[_Y + m * LANES + l]
        t_end[i] = w[_TSTOP + l]
        status[i] = iw[_I_STATUS + l]
        extremes[i, 0] = w[_HMIN + l]
        extremes[i, 1] = w[_HMAX + l]
        extremes[i, 2] = w[_LOADMAX + l]


def integrate(dyn, model, earth, atm, prm, y0, n_steps, out_every, n_out_i, h_top, amp_abs,
              amp_rel, y_out, t_end, status, ext_t, ext_h, n_ext, extremes, series_h,
              series_v, series_a, store):
    """Integrate every sample with classical RK4.

    Parameters (first dimension n = samples)
    ----------------------------------------
    dyn : 0 point mass, 1 rigid body. model : thrust code. earth : 0 flat, 1 spherical,
        2 rotating (point mass: centrifugal relief unless 0). atm : the atmosphere table
        (:meth:`workbench.atmosphere.AtmosphereTable.args`).
    prm : (n,) :data:`PARAMS` records. y0 : (n, N_STATES[dyn]) initial states.
    n_steps, out_every, n_out_i : (n,) int64 -- steps, steps per output interval, output
        times within the sample's duration. h_top : escape altitude [m].
    amp_abs, amp_rel : extremum amplitude floor (:func:`record_extremum`).
    y_out (n, ns), t_end (n,), status (n,) int8, ext_t / ext_h (n, K), n_ext (n,) int64,
    extremes (n, 3) [min h, max h, max load factor] : outputs. series_h / series_v /
    series_a (n, n_out): altitude, speed and speed of sound at the output times (written
    only if ``store``; entries after an event are left as they are, NaN).

    Step n: k1 = f(y_n) (also dh/dt at y_n for the extremum test on [t_n-1, t_n] and the
    state recorded at t_n), k2 = f(y_n + dt/2 k1), k3 = f(y_n + dt/2 k2), k4 = f(y_n + dt k3),
    y_n+1 = y_n + dt/6 (k1 + 2 k2 + 2 k3 + k4); the last step ends exactly at the duration.
    The rigid body's quaternion is renormalised after every step.

    The point mass over an AFGL (piecewise-cubic) atmosphere is flown by
    :func:`integrate_lanes` (:func:`_fly_lanes`):
    groups of :data:`~workbench.physics.lanes.LANES` = 16 consecutive samples, one group per
    ``prange`` iteration, every RK4 stage computed for the 16 lanes in vectorised loops with
    inline exp, sin and cos (:mod:`workbench.physics.lanes`; a last, partial group is padded
    with finished copies of its first sample). Its results equal the scalar loop's to the
    ulps of those functions (~1e-11 relative after an hour of flight) and do not depend on a
    sample's position in its group or on the chunk. The rigid body and the point mass over
    US76 (layer formulas with a power law per layer, not written for lanes) use the scalar
    loop :func:`_fly`, one sample per thread (:func:`integrate_scalar`, which flies any
    case).
    """
    engine = integrate_lanes if dyn == 0 and atm[0] == KIND_PPOLY else integrate_scalar
    engine(dyn, model, earth, atm, prm, y0, n_steps, out_every, n_out_i, h_top, amp_abs,
           amp_rel, y_out, t_end, status, ext_t, ext_h, n_ext, extremes, series_h, series_v,
           series_a, store)


@njit(cache=True, error_model="numpy", parallel=True)
def integrate_lanes(dyn, model, earth, atm, prm, y0, n_steps, out_every, n_out_i, h_top,
                    amp_abs, amp_rel, y_out, t_end, status, ext_t, ext_h, n_ext, extremes,
                    series_h, series_v, series_a, store):
    """:func:`integrate` for the point mass (``dyn`` must be 0) over an AFGL table: one
    group of 16 consecutive samples (:func:`_fly_lanes`) per ``prange`` iteration."""
    relief = earth != 0
    for g in prange((prm.shape[0] + LANES - 1) // LANES):
        _fly_lanes(g * LANES, model, relief, atm, prm, y0, n_steps, out_every, n_out_i, h_top,
                   amp_abs, amp_rel, y_out, t_end, status, ext_t, ext_h, n_ext, extremes,
                   series_h, series_v, series_a, store)


@njit(cache=True, error_model="numpy", parallel=True)
def integrate_scalar(dyn, model, earth, atm, prm, y0, n_steps, out_every, n_out_i, h_top,
                     amp_abs, amp_rel, y_out, t_end, status, ext_t, ext_h, n_ext, extremes,
                     series_h, series_v, series_a, store):
    """:func:`integrate` with the scalar loop :func:`_fly` for every dynamics and atmosphere
    (one sample per thread, libm exp/sin/cos): the reference the lane integrator is tested
    against (``tests/test_lanes.py``). Same arguments and outputs as :func:`integrate`."""
    for i in prange(prm.shape[0]):
        if dyn == 0:
            _fly(i, 0, model, earth, atm, prm, y0, n_steps, out_every, n_out_i, h_top, amp_abs,
                 amp_rel, y_out, t_end, status, ext_t, ext_h, n_ext, extremes, series_h,
                 series_v, series_a, store)
        else:
            _fly(i, 1, model, earth, atm, prm, y0, n_steps, out_every, n_out_i, h_top, amp_abs,
                 amp_rel, y_out, t_end, status, ext_t, ext_h, n_ext, extremes, series_h,
                 series_v, series_a, store)
