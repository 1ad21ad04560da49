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

Integration: the point-mass engine's RK4 loop (:func:`workbench.physics.motion.integrate`,
the right-hand side :func:`workbench.physics.motion.rigid_body_rhs`), with its events,
extremum detection and damping extraction. ``max_load_factor_g`` is the aerodynamic force
normal to the velocity over m g(h). Default step: 0.2/omega_fast,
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

from workbench.physics import motion
from workbench.physics import trajectory as tr
from workbench.physics.constants import EARTH_RADIUS, EARTH_ROTATION_RATE

__all__ = ["RigidBodyProblem", "simulate", "euler_to_quaternion",
           "trim_angle_of_attack", "N_STATES", "EARTH_MODELS"]

N_STATES = motion.N_STATES[1]
EARTH_MODELS = {"flat": 0, "spherical": 1, "rotating": 2}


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
        """Earth model code of the integrator: 0 flat, 1 spherical, 2 rotating."""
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


def default_time_step(prm, pm_dt, qbar_ref, speed_ref):
    """0.2 / omega_fast, at most the point-mass step (module docstring); ``prm`` are the
    :data:`~workbench.physics.motion.PARAMS` records."""
    s, lref = prm["reference_area"], prm["reference_length"]
    ixx, iyy, izz = prm["inertia_xx"], prm["inertia_yy"], prm["inertia_zz"]
    q = 4.0 * qbar_ref
    w_pitch = np.sqrt(q * s * lref * np.abs(prm["C_m_alpha"]) / iyy)
    w_yaw = np.sqrt(q * s * lref * np.abs(prm["C_n_beta"]) / izz)
    damp = q * s * lref * lref / (2.0 * speed_ref)
    rates = np.stack([w_pitch, w_yaw, damp * np.abs(prm["C_l_p"]) / ixx,
                      damp * np.abs(prm["C_m_q"]) / iyy, damp * np.abs(prm["C_n_r"]) / izz],
                     axis=1)
    fast = np.nanmax(rates, axis=1)
    with np.errstate(divide="ignore"):
        dt = np.where(fast > 0, 0.2 / fast, np.inf)
    return np.clip(np.minimum(dt, pm_dt), 1e-4, None)


def simulate(problem: RigidBodyProblem, *, store=(), y0=None, chunk_size: int = tr.CHUNK_SIZE,
             alpha_trim=None) -> tr.TrajectoryResult:
    """Fly every sample of a :class:`RigidBodyProblem`; outputs as
    :func:`workbench.physics.trajectory.simulate` (``final_state`` is (n, 13)).

    ``y0`` (n, 13) overrides the initial states (tests: torque-free precession);
    ``alpha_trim`` overrides the trim angle of attack [rad].
    """
    store = tr.check_store(store)
    pm = problem.point_mass
    prep = tr.prepare(pm)
    a = prep.arrays
    n = prep.n
    b = {k: np.broadcast_to(np.asarray(getattr(problem, k), float).reshape(-1)
                            if np.ndim(getattr(problem, k)) else np.asarray(getattr(problem, k), float), (n,))
         for k in problem._ARRAYS}
    prm = prep.params
    c_a = np.where(np.isnan(b["C_A"]), a["drag_coefficient"], b["C_A"])
    cl = prm["lift_coefficient"]
    prm["alpha_trim"] = (trim_angle_of_attack(cl, b["C_N_alpha"], c_a) if alpha_trim is None
                         else np.broadcast_to(np.asarray(alpha_trim, float), (n,)))
    prm["C_A"] = c_a
    prm["C_m_q"] = b["C_m_q"] + b["C_m_alphadot"]
    for name in ("C_N_alpha", "C_Y_beta", "C_m_alpha", "C_n_beta", "C_n_r", "C_n_p", "C_l",
                 "C_l_p", "reference_length", "inertia_xx", "inertia_yy", "inertia_zz"):
        prm[name] = b[name]

    # time step: fastest rotational mode at 4 x the larger dynamic pressure
    st = tr.atmosphere_of(pm.atmosphere).state(a["initial_altitude"])
    q0 = 0.5 * prm["density_factor"] * st.density * a["initial_speed"] ** 2
    eq = prep.equilibrium
    if eq is not None:
        v_eq = np.where(np.isfinite(eq.speed) & (eq.speed > 0), eq.speed, 0.0)
        q_eq = 0.5 * eq.density * v_eq ** 2
    else:
        q_eq = np.zeros(n)
    user_dt = np.isfinite(a["time_step"])
    prep.with_step(np.where(user_dt, a["time_step"],
                            default_time_step(prm, prm["time_step"], np.maximum(q0, q_eq),
                                              a["initial_speed"])))
    earth = problem.earth
    if y0 is None:
        y0 = initial_state(a["initial_speed"], a["initial_flight_path"], b["initial_heading"],
                           a["initial_altitude"], prm["alpha_trim"], b["initial_latitude"],
                           b["initial_longitude"], earth)
    y0 = np.ascontiguousarray(np.broadcast_to(np.asarray(y0, float), (n, N_STATES)))
    raw = tr.integrate(prep, y0, dynamics=1, earth=earth, store=bool(store),
                       chunk_size=chunk_size)
    return tr.finish(prep, raw, store, altitude=raw.y[:, 2],
                     speed=np.sqrt(np.sum(raw.y[:, 3:6] ** 2, axis=1)),
                     ground_range=_ground_range(y0, raw.y, earth))


def _ground_range(y0, y, earth):
    if earth == EARTH_MODELS["flat"]:
        return np.hypot(y[:, 0] - y0[:, 0], y[:, 1] - y0[:, 1])
    lat1, lon1, lat2, lon2 = y0[:, 0], y0[:, 1], y[:, 0], y[:, 1]
    hav = (np.sin((lat2 - lat1) / 2) ** 2
           + np.cos(lat1) * np.cos(lat2) * np.sin((lon2 - lon1) / 2) ** 2)
    return 2.0 * EARTH_RADIUS * np.arcsin(np.sqrt(np.clip(hav, 0.0, 1.0)))
