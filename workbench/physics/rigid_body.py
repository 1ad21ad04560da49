"""Six-degree-of-freedom rigid-body trajectories (``dynamics = "rigid-body"``), batched.

The paper's eqs. 6-19 with the corrections of ``docs/physics.md`` section 7 (physics notes
section 7). Formulation of Stevens & Lewis, *Aircraft Control and Simulation*, 3rd ed. (2016),
sections 1.6-1.8 (quaternion attitude, Euler's equations) and Zipfel, *Modeling and Simulation
of Aerospace Vehicle Dynamics*, 3rd ed. (2014), chapters 3-5 and 10 (rotating spherical
Earth, transport rate):

States (13 per sample): position (x_N, y_E, h) on a flat Earth or (latitude lambda,
longitude mu, h) on a spherical one [m or rad, m]; velocity relative to the Earth in local
North-East-Down axes V^n = (V_N, V_E, V_D) [m/s]; the attitude quaternion q = (q0, q1, q2, q3)
of the body relative to NED; the body rates relative to inertial space omega = (p, q, r)
[rad/s] in body axes (x forward, y starboard, z down).

Kinematics and frames
    C_bn (NED -> body, the matrix of the paper's eq. 19, which the paper mislabels
    body -> Earth; section 7) =
        [[q0^2+q1^2-q2^2-q3^2, 2(q1 q2 + q0 q3),    2(q1 q3 - q0 q2)],
         [2(q1 q2 - q0 q3),    q0^2-q1^2+q2^2-q3^2, 2(q2 q3 + q0 q1)],
         [2(q1 q3 + q0 q2),    2(q2 q3 - q0 q1),    q0^2-q1^2-q2^2+q3^2]]
    (= the paper's T with T13 = -sin(theta), T23 = sin(phi) cos(theta), ...).
    Earth rate omega_ie^n = Omega (cos lambda, 0, -sin lambda), Omega = 7.292115e-5 rad/s
    (``earth_rotation``; 0 otherwise); transport rate
    omega_en^n = (mu' cos lambda, -lambda', -mu' sin lambda) with
    lambda' = V_N/(R + h), mu' = V_E/((R + h) cos lambda), h' = -V_D (flat Earth:
    x_N' = V_N, y_E' = V_E, omega_en = omega_ie = 0).
    Corrected eq. 18: the body rate relative to NED is
    omega_bn = omega - C_bn (omega_ie^n + omega_en^n)   (the paper has the roll angle for the
    latitude and the angles for their rates), and q' = 1/2 q (x) (0, omega_bn)
    (Stevens & Lewis eq. 1.8-15); q is renormalised after every step.

Translation (Zipfel eq. 10.x; Stevens & Lewis eq. 1.7-x), in NED:
    dV^n/dt = C_nb F_b/m + (0, 0, g) - (2 omega_ie^n + omega_en^n) x V^n
              - omega_ie^n x (omega_ie^n x r^n),   r^n = (0, 0, -(R + h)),
    g = g0 (R/(R + h))^2. (The paper's eqs. 6-8 are the same in body axes; with z down the
    gravity term of eq. 8 is +g cos(theta) cos(phi), section 7.)

Forces and moments (paper eqs. 12-17 with the reference area S in the moments, section 7),
q_bar = 1/2 rho V^2, V the airspeed (no wind), alpha = atan2(w, u), beta = asin(v/V):
    F_x = T - q_bar S C_A,   F_y = -q_bar S C_Y_beta beta,   F_z = -q_bar S C_N_alpha alpha
    M_x = q_bar S L (C_l + C_l_p p_e L/(2V))
    M_y = q_bar S L (C_m_alpha (alpha - alpha_trim) + (C_m_alphadot + C_m_q) q_e L/(2V))
    M_z = q_bar S L (C_n_beta beta + (C_n_r r_e + C_n_p p_e) L/(2V))
with (p_e, q_e, r_e) = omega - C_bn omega_ie^n the rates relative to the air mass. Thrust T
(the chosen model at the local atmosphere, :mod:`workbench.physics.thrust`) acts along the
body x axis through the centre of mass (no engine moment: the paper's M_propulsion = 0).
alpha_trim solves C_N_alpha a cos(a) - C_A sin(a) = C_L for the point-mass trim C_L
(``lift_coefficient``; default the level-flight trim at the equilibrium at ``altitude_km``),
so the rigid body is trimmed to fly the point-mass model's lift coefficient: the paper's
"trimmed up" vehicle. Its drag, C_A cos(alpha) + C_N sin(alpha), includes the induced
part C_N_alpha alpha^2 = C_L^2/C_N_alpha (``docs/physics.md`` section 6).

Euler's equations for principal axes (corrected eqs. 9-11, section 7):
    I_xx p' = M_x + (I_yy - I_zz) q r,  I_yy q' = M_y + (I_zz - I_xx) r p,
    I_zz r' = M_z + (I_xx - I_yy) p q.

Integration: classical RK4 in a numba kernel parallel over samples, with the point-mass
engine's events, extremum detection and damping extraction. Default step: 0.2/omega_fast,
omega_fast the fastest of the short-period frequency sqrt(q_bar S L |C_m_alpha|/I_yy), the
yaw frequency and the roll / pitch / yaw damping rates q_bar S L^2 |C|/(2 V I), at 4 x the
larger of the burnout and equilibrium dynamic pressures; at most the point-mass step,
reduced to divide ``output_interval_s``. ``range_km`` is the great-circle (flat: straight)
distance from the burnout point at sea level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from workbench.physics import _kernels as K
from workbench.physics import trajectory as tr
from workbench.physics.constants import EARTH_RADIUS, EARTH_ROTATION_RATE, G0

__all__ = ["RigidBodyProblem", "simulate", "euler_to_quaternion",
           "trim_angle_of_attack", "N_STATES", "EARTH_MODELS"]

N_STATES = 13
EARTH_MODELS = {"flat": 0, "spherical": 1, "rotating": 2}

(R_MASS, R_SREF, R_AC, R_CA, R_CNA, R_CYB, R_CMA, R_CMQ, R_CNB, R_CNR, R_CNP, R_CL0, R_CLP,
 R_LREF, R_IXX, R_IYY, R_IZZ, R_ATRIM, R_ETA, R_PID, R_ETAB, R_ETAN, R_RHOF, R_EF, R_DT,
 R_DUR) = range(26)
N_RB_PARAMS = 26


# ==========================================================================================
# kernel
# ==========================================================================================
@njit(cache=True)
def rb_rhs(y, out, RP, i, model, earth, kind, z, c_rho, c_o3, t_lev, layers, h_lo, h_hi):
    """Write dy/dt of the 13 rigid-body states of sample i into ``out``; returns the Mach
    number's speed of sound [m/s] (module docstring for the equations)."""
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

    rho, e, temp = K.atm_eval(kind, z, c_rho, c_o3, t_lev, layers, h_lo, h_hi, h,
                              RP[i, R_RHOF], RP[i, R_EF])
    thrust = K.thrust_at(model, rho, e, temp, vt, RP[i, R_AC], RP[i, R_ETA], RP[i, R_PID],
                         RP[i, R_ETAB], RP[i, R_ETAN])

    rr = EARTH_RADIUS + h
    ratio = EARTH_RADIUS / rr
    g = G0 * (ratio * ratio)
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

    qbar_s = 0.5 * rho * vt * vt * RP[i, R_SREF]
    lref = RP[i, R_LREF]
    kk = lref / (2.0 * vt) if vt > 0.0 else 0.0
    fx = thrust - qbar_s * RP[i, R_CA]
    fy = -qbar_s * RP[i, R_CYB] * beta
    fz = -qbar_s * RP[i, R_CNA] * alpha
    mx = qbar_s * lref * (RP[i, R_CL0] + RP[i, R_CLP] * pe * kk)
    my = qbar_s * lref * (RP[i, R_CMA] * (alpha - RP[i, R_ATRIM]) + RP[i, R_CMQ] * qe * kk)
    mz = qbar_s * lref * (RP[i, R_CNB] * beta + (RP[i, R_CNR] * re + RP[i, R_CNP] * pe) * kk)

    ixx = RP[i, R_IXX]
    iyy = RP[i, R_IYY]
    izz = RP[i, R_IZZ]
    out[10] = (mx + (iyy - izz) * q * r) / ixx
    out[11] = (my + (izz - ixx) * r * p) / iyy
    out[12] = (mz + (ixx - iyy) * p * q) / izz

    m = RP[i, R_MASS]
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
    # centripetal: -w_ie x (w_ie x r), r = (0, 0, -rr)
    # w_ie x r = (0*(-rr) - wie_d*0, wie_d*0 - wie_n*(-rr), 0) = (0, wie_n rr, 0)
    # w_ie x (0, wie_n rr, 0) = (-wie_d wie_n rr, 0, wie_n wie_n rr)
    out[3] = fn + cor_n + wie_d * wie_n * rr
    out[4] = fe + cor_e
    out[5] = fd + g + cor_d - wie_n * wie_n * rr

    out[6] = 0.5 * (-pn * q1 - qn * q2 - rn * q3)
    out[7] = 0.5 * (pn * q0 + rn * q2 - qn * q3)
    out[8] = 0.5 * (qn * q0 - rn * q1 + pn * q3)
    out[9] = 0.5 * (rn * q0 + qn * q1 - pn * q2)
    return K.speed_of_sound(temp)


@njit(cache=True)
def _airspeed(y):
    return math.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5])


@njit(cache=True, parallel=True)
def integrate_rigid_body(Y0, RP, n_steps, out_every, n_out_i, model, earth, kind, z, c_rho,
                         c_o3, t_lev, layers, h_lo, h_hi, h_top, amp_abs, amp_rel, normalise,
                         y_out, t_end, status, ext_t, ext_h, n_ext, series_h, series_v,
                         series_a, store):
    """RK4 over all samples (one per thread); arguments as
    :func:`workbench.physics._kernels.integrate_point_mass` with ``Y0`` (n, 13) initial
    states, ``RP`` (n, N_RB_PARAMS) parameters, ``earth`` 0/1/2 (flat / spherical /
    rotating) and ``normalise`` (renormalise the quaternion after every step)."""
    n = RP.shape[0]
    ns = N_STATES
    for i in prange(n):
        y = Y0[i].copy()
        yi = np.empty(ns)
        kk = np.empty(ns)
        acc = np.empty(ns)
        yn = np.empty(ns)
        dt = RP[i, R_DT]
        dur = RP[i, R_DUR]
        nst = n_steps[i]
        every = out_every[i]
        st = K.K_OK
        t_stop = dur
        a0 = rb_rhs(y, kk, RP, i, model, earth, kind, z, c_rho, c_o3, t_lev, layers, h_lo,
                    h_hi)
        if store:
            series_h[i, 0] = y[2]
            series_v[i, 0] = _airspeed(y)
            series_a[i, 0] = a0
        last_h = 0.0
        max_amp = 0.0
        settled = False
        n_ext[i] = 0
        h_prev = y[2]
        hd_prev = 0.0
        hs_prev = 0.0
        t_prev = 0.0
        t = 0.0
        hs = 0.0
        half = 0.0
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
                a_s = rb_rhs(yi, kk, RP, i, model, earth, kind, z, c_rho, c_o3, t_lev, layers,
                             h_lo, h_hi)
                if stage == 0:
                    hd = kk[2]
                    if step > 0 and ((hd_prev > 0.0 and hd <= 0.0) or (hd_prev < 0.0 and hd >= 0.0)):
                        s, he = K.hermite_extremum_nb(h_prev, y[2], hs_prev * hd_prev, hs_prev * hd)
                        last_h, max_amp, settled = K.record_extremum(
                            i, t_prev + s * hs_prev, he, ext_t, ext_h, n_ext, last_h, max_amp,
                            settled, amp_abs, amp_rel)
                    if store and step > 0 and step % every == 0:
                        jj = step // every
                        if jj < n_out_i[i]:
                            series_h[i, jj] = y[2]
                            series_v[i, jj] = _airspeed(y)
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
            if normalise and finite:
                nq = math.sqrt(yn[6] * yn[6] + yn[7] * yn[7] + yn[8] * yn[8] + yn[9] * yn[9])
                for m in range(6, 10):
                    yn[m] = yn[m] / nq
            if not finite or _airspeed(yn) <= 0.0:
                st = K.K_DIVERGED
                t_stop = t
                break
            if yn[2] <= 0.0 or yn[2] > h_top:
                target = 0.0 if yn[2] <= 0.0 else h_top
                st = K.K_CRASHED if yn[2] <= 0.0 else K.K_ESCAPED
                f = (y[2] - target) / (y[2] - yn[2])
                for m in range(ns):
                    y[m] = y[m] + f * (yn[m] - y[m])
                y[2] = target
                t_stop = t + f * hs
                break
            h_prev = y[2]
            hs_prev = hs
            t_prev = t
            for m in range(ns):
                y[m] = yn[m]
        for m in range(ns):
            y_out[i, m] = y[m]
        t_end[i] = t_stop
        status[i] = st


# ==========================================================================================
# helpers
# ==========================================================================================
def euler_to_quaternion(roll, pitch, yaw):
    """Quaternion (q0, q1, q2, q3) of the 3-2-1 Euler angles (psi, theta, phi) [rad]
    (Stevens & Lewis eq. 1.8-x); arrays broadcast."""
    cr, sr = np.cos(np.asarray(roll) / 2), np.sin(np.asarray(roll) / 2)
    cp, sp = np.cos(np.asarray(pitch) / 2), np.sin(np.asarray(pitch) / 2)
    cy, sy = np.cos(np.asarray(yaw) / 2), np.sin(np.asarray(yaw) / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def dcm_body_from_ned(q):
    """C_bn (n, 3, 3) from quaternions q (n, 4) (the paper's eq. 19 matrix)."""
    q0, q1, q2, q3 = (np.asarray(q)[..., k] for k in range(4))
    return np.stack([
        np.stack([q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2 * (q1 * q2 + q0 * q3),
                  2 * (q1 * q3 - q0 * q2)], -1),
        np.stack([2 * (q1 * q2 - q0 * q3), q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
                  2 * (q2 * q3 + q0 * q1)], -1),
        np.stack([2 * (q1 * q3 + q0 * q2), 2 * (q2 * q3 - q0 * q1),
                  q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3], -1),
    ], -2)


def trim_angle_of_attack(lift_coefficient, c_n_alpha, c_a):
    """alpha [rad] with C_N_alpha alpha cos(alpha) - C_A sin(alpha) = C_L (Newton, vectorised;
    NaN where C_L exceeds what the linear normal force can give below 60 degrees)."""
    cl = np.asarray(lift_coefficient, float)
    cna = np.asarray(c_n_alpha, float)
    ca = np.asarray(c_a, float)
    a = cl / (cna - ca)
    for _ in range(30):
        f = cna * a * np.cos(a) - ca * np.sin(a) - cl
        df = cna * (np.cos(a) - a * np.sin(a)) - ca * np.cos(a)
        a = a - f / df
    ok = np.abs(cna * a * np.cos(a) - ca * np.sin(a) - cl) <= 1e-12 * np.maximum(1, np.abs(cl))
    return np.where(ok & (np.abs(a) < np.pi / 3), a, np.nan)


# ==========================================================================================
# problem and driver
# ==========================================================================================
@dataclass
class RigidBodyProblem:
    """A batch of rigid-body flights: the point-mass problem (vehicle, thrust, atmosphere,
    initial conditions, trim C_L) plus inertia, reference length, aerodynamic derivatives
    and the Earth model (arrays broadcasting to (n,), SI units, angles in radians)."""

    point_mass: tr.PointMassProblem
    inertia_xx: np.ndarray = 0.159
    inertia_yy: np.ndarray = 10.5
    inertia_zz: np.ndarray = 10.5
    reference_length: np.ndarray = 0.252
    C_A: np.ndarray = np.nan
    C_N_alpha: np.ndarray = 2.0
    C_Y_beta: np.ndarray = 2.0
    C_m_alpha: np.ndarray = -2.0
    C_m_q: np.ndarray = -20.0
    C_m_alphadot: np.ndarray = 0.0
    C_n_beta: np.ndarray = 2.0
    C_n_r: np.ndarray = -20.0
    C_n_p: np.ndarray = 0.0
    C_l: np.ndarray = 0.0
    C_l_p: np.ndarray = -5.0
    earth_rotation: bool = False
    initial_latitude: np.ndarray = math.radians(45.0)
    initial_longitude: np.ndarray = 0.0
    initial_heading: np.ndarray = math.radians(90.0)

    _ARRAYS = ("inertia_xx", "inertia_yy", "inertia_zz", "reference_length", "C_A", "C_N_alpha",
               "C_Y_beta", "C_m_alpha", "C_m_q", "C_m_alphadot", "C_n_beta", "C_n_r", "C_n_p",
               "C_l", "C_l_p", "initial_latitude", "initial_longitude", "initial_heading")

    @classmethod
    def from_inputs(cls, x) -> "RigidBodyProblem":
        """From registry-named inputs (degrees -> radians)."""
        deg = lambda name: np.radians(np.asarray(x[name], float))  # noqa: E731
        return cls(
            point_mass=tr.PointMassProblem.from_inputs(x), inertia_xx=x["inertia_xx_kg_m2"],
            inertia_yy=x["inertia_yy_kg_m2"], inertia_zz=x["inertia_zz_kg_m2"],
            reference_length=x["reference_length_m"], C_A=x["C_A"], C_N_alpha=x["C_N_alpha"],
            C_Y_beta=x["C_Y_beta"], C_m_alpha=x["C_m_alpha"], C_m_q=x["C_m_q"],
            C_m_alphadot=x["C_m_alphadot"], C_n_beta=x["C_n_beta"], C_n_r=x["C_n_r"],
            C_n_p=x["C_n_p"], C_l=x["C_l"], C_l_p=x["C_l_p"],
            earth_rotation=bool(x["earth_rotation"]),
            initial_latitude=deg("initial_latitude_deg"),
            initial_longitude=deg("initial_longitude_deg"),
            initial_heading=deg("initial_heading_deg"),
        )

    @property
    def earth(self) -> int:
        if not self.point_mass.centrifugal_relief:
            return EARTH_MODELS["flat"]
        return EARTH_MODELS["rotating" if self.earth_rotation else "spherical"]


def initial_state(speed, flight_path, heading, altitude, alpha, latitude, longitude, earth):
    """(n, 13) states: velocity along (heading, flight path), body pitched alpha above it,
    wings level, body rates equal to the NED frame's rotation (omega_bn = 0)."""
    v, gam, psi, h, a, lat, lon = np.broadcast_arrays(
        *(np.asarray(b, float) for b in (speed, flight_path, heading, altitude, alpha, latitude,
                                         longitude)))
    n = v.size
    y = np.zeros((n, N_STATES))
    if earth != EARTH_MODELS["flat"]:
        y[:, 0], y[:, 1] = lat, lon
    y[:, 2] = h
    y[:, 3] = v * np.cos(gam) * np.cos(psi)
    y[:, 4] = v * np.cos(gam) * np.sin(psi)
    y[:, 5] = -v * np.sin(gam)
    q = np.stack(euler_to_quaternion(np.zeros(n), gam + a, psi), axis=1)
    y[:, 6:10] = q
    if earth != EARTH_MODELS["flat"]:
        rr = EARTH_RADIUS + h
        lat_dot = y[:, 3] / rr
        lon_dot = y[:, 4] / (rr * np.cos(lat))
        om = EARTH_ROTATION_RATE if earth == EARTH_MODELS["rotating"] else 0.0
        w_in = np.stack([(om + lon_dot) * np.cos(lat), -lat_dot, -(om + lon_dot) * np.sin(lat)], 1)
        y[:, 10:13] = np.einsum("nij,nj->ni", dcm_body_from_ned(q), w_in)
    return y


def default_time_step(rp, pm_dt, qbar_ref, speed_ref):
    """0.2 / omega_fast, at most the point-mass step (module docstring)."""
    s, lref = rp[:, R_SREF], rp[:, R_LREF]
    ixx, iyy, izz = rp[:, R_IXX], rp[:, R_IYY], rp[:, R_IZZ]
    q = 4.0 * qbar_ref
    w_pitch = np.sqrt(q * s * lref * np.abs(rp[:, R_CMA]) / iyy)
    w_yaw = np.sqrt(q * s * lref * np.abs(rp[:, R_CNB]) / izz)
    damp = q * s * lref * lref / (2.0 * speed_ref)
    rates = np.stack([w_pitch, w_yaw, damp * np.abs(rp[:, R_CLP]) / ixx,
                      damp * np.abs(rp[:, R_CMQ]) / iyy,
                      damp * np.abs(rp[:, R_CNR] + 0 * rp[:, R_CNP]) / izz], axis=1)
    fast = np.nanmax(rates, axis=1)
    with np.errstate(divide="ignore"):
        dt = np.where(fast > 0, 0.2 / fast, np.inf)
    return np.clip(np.minimum(dt, pm_dt), 1e-4, None)


def simulate(problem: RigidBodyProblem, *, store=(), y0=None, chunk_size: int = tr.CHUNK_SIZE,
             normalise_quaternion: bool = True, alpha_trim=None) -> tr.TrajectoryResult:
    """Fly every sample of a :class:`RigidBodyProblem`; outputs as
    :func:`workbench.physics.trajectory.simulate` (``final_state`` is (n, 13)).

    ``y0`` (n, 13) overrides the initial states (tests: torque-free precession);
    ``alpha_trim`` overrides the trim angle of attack [rad].
    """
    pm = problem.point_mass
    prep = tr.prepare(pm)
    a = prep.arrays
    n = prep.n
    b = {k: np.broadcast_to(np.asarray(getattr(problem, k), float).reshape(-1)
                            if np.ndim(getattr(problem, k)) else np.asarray(getattr(problem, k), float), (n,))
         for k in problem._ARRAYS}
    c_a = np.where(np.isnan(b["C_A"]), a["drag_coefficient"], b["C_A"])
    cl = prep.lift_coefficient
    atrim = trim_angle_of_attack(cl, b["C_N_alpha"], c_a) if alpha_trim is None else \
        np.broadcast_to(np.asarray(alpha_trim, float), (n,))
    P = prep.P
    rp = np.empty((n, N_RB_PARAMS))
    for j, col in {R_MASS: a["mass"], R_SREF: a["reference_area"], R_AC: a["capture_area"],
                   R_CA: c_a, R_CNA: b["C_N_alpha"], R_CYB: b["C_Y_beta"],
                   R_CMA: b["C_m_alpha"], R_CMQ: b["C_m_q"] + b["C_m_alphadot"],
                   R_CNB: b["C_n_beta"], R_CNR: b["C_n_r"], R_CNP: b["C_n_p"], R_CL0: b["C_l"],
                   R_CLP: b["C_l_p"], R_LREF: b["reference_length"], R_IXX: b["inertia_xx"],
                   R_IYY: b["inertia_yy"], R_IZZ: b["inertia_zz"], R_ATRIM: atrim,
                   R_ETA: a["efficiency"], R_PID: a["inlet_recovery"],
                   R_ETAB: a["combustion_efficiency"], R_ETAN: a["nozzle_efficiency"],
                   R_RHOF: P[:, K.P_RHOF], R_EF: P[:, K.P_EF]}.items():
        rp[:, j] = col

    # time step: fastest rotational mode at 4 x the larger dynamic pressure
    table = pm.table
    rho0, _e, _t = table.evaluate(a["initial_altitude"], P[:, K.P_RHOF], P[:, K.P_EF])
    q0 = 0.5 * rho0 * a["initial_speed"] ** 2
    eq = prep.equilibrium
    if eq is not None:
        v_eq = np.where(np.isfinite(eq.speed) & (eq.speed > 0), eq.speed, 0.0)
        q_eq = 0.5 * eq.density * v_eq ** 2
    else:
        q_eq = np.zeros(n)
    user_dt = np.isfinite(a["time_step"])
    interval = float(pm.output_interval)
    dt_req = np.where(user_dt, a["time_step"],
                      default_time_step(rp, prep.time_step, np.maximum(q0, q_eq),
                                        a["initial_speed"]))
    out_every = np.maximum(np.ceil(interval / dt_req - 1e-9), 1).astype(np.int64)
    dt = interval / out_every
    dur = a["duration"]
    n_steps = np.maximum(np.ceil(dur / dt - 1e-9), 1).astype(np.int64)
    rp[:, R_DT] = dt
    rp[:, R_DUR] = dur
    earth = problem.earth
    if y0 is None:
        y0 = initial_state(a["initial_speed"], a["initial_flight_path"], b["initial_heading"],
                           a["initial_altitude"], atrim, b["initial_latitude"],
                           b["initial_longitude"], earth)
    y0 = np.ascontiguousarray(np.broadcast_to(np.asarray(y0, float), (n, N_STATES)))
    raw = tr._allocate(n, prep.n_out, bool(store))
    raw.y = np.empty((n, N_STATES))
    store = tuple(store)
    kind, z, c_rho, c_o3, t_lev, layers, lo, hi = table.kernel_args()
    for start in range(0, n, chunk_size):
        sl = slice(start, min(start + chunk_size, n))
        series = (raw.series_h[sl], raw.series_v[sl], raw.series_a[sl]) if store else (
            raw.series_h, raw.series_v, raw.series_a)
        integrate_rigid_body(
            y0[sl], np.ascontiguousarray(rp[sl]), n_steps[sl], out_every[sl], prep.n_out_i[sl],
            K.THRUST_CODES[pm.thrust], earth, kind, z, c_rho, c_o3, t_lev, layers, lo, hi,
            prep.h_top, tr.AMPLITUDE_FLOOR, tr.AMPLITUDE_FLOOR_REL, bool(normalise_quaternion),
            raw.y[sl], raw.t_end[sl], raw.status[sl], raw.ext_t[sl], raw.ext_h[sl],
            raw.n_ext[sl], *series, bool(store))
    # outputs (same extraction as the point-mass engine)
    prep.time_step = dt
    prep.lift_coefficient = cl
    res = tr._finish_common(prep, raw, store, altitude=raw.y[:, 2],
                            speed=np.sqrt(np.sum(raw.y[:, 3:6] ** 2, axis=1)),
                            ground_range=_ground_range(y0, raw.y, earth))
    return res


def _ground_range(y0, y, earth):
    if earth == EARTH_MODELS["flat"]:
        return np.hypot(y[:, 0] - y0[:, 0], y[:, 1] - y0[:, 1])
    lat1, lon1, lat2, lon2 = y0[:, 0], y0[:, 1], y[:, 0], y[:, 1]
    hav = (np.sin((lat2 - lat1) / 2) ** 2
           + np.cos(lat1) * np.cos(lat2) * np.sin((lon2 - lon1) / 2) ** 2)
    return 2.0 * EARTH_RADIUS * np.arcsin(np.sqrt(np.clip(hav, 0.0, 1.0)))
