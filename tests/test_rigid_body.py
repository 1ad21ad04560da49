"""Tests for workbench.physics.rigid_body (6-DOF, quaternion attitude, flat / spherical /
rotating Earth).

References: Euler's equations of a torque-free rigid body (Goldstein, *Classical Mechanics*,
section 5.6: axisymmetric body precession), conservation laws (energy, angular momentum, the
Jacobi integral in a rotating frame), and the point-mass phugoid (workbench.physics.linear,
itself checked against Lanchester / Etkin in tests/test_linear.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench import evaluate
from workbench.atmosphere import AtmosphereTable, get_atmosphere
from workbench.physics import flight, linear
from workbench.physics import rigid_body as rb
from workbench.physics import trajectory as tr
from workbench.physics.constants import (EARTH_RADIUS, EARTH_ROTATION_RATE, G0,
                                        OZONE_ENERGY_PER_MOLECULE)

VACUUM = AtmosphereTable.synthetic(0.0, energy_density=0.0)


def vacuum_problem(duration, dt, relief=False, **kw):
    pm = tr.PointMassProblem(atmosphere=VACUUM, centrifugal_relief=relief, lift_coefficient=0.0,
                             time_step=dt, duration=duration, output_interval=duration,
                             efficiency=0.0)
    return rb.RigidBodyProblem(pm, **kw)


def state(h=50e3, v=(100.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0), lat=0.0,
          lon=0.0):
    y = np.zeros((1, rb.N_STATES))
    y[0, :3] = (lat, lon, h)
    y[0, 3:6] = v
    y[0, 6:10] = q
    y[0, 10:13] = w
    return y


def test_torque_free_axisymmetric_precession():
    # Goldstein 5.6: I_yy = I_zz = I_t, omega = (p0, q0, 0): p stays p0, the transverse rate
    # turns at lambda = (I_t - I_xx) p0 / I_t in body axes: q = q0 cos(lambda t),
    # r = -q0 sin(lambda t); the body axis precesses about the fixed H at |H| / I_t.
    ixx, it, p0, q0, t_end = 1.0, 4.0, 10.0, 2.0, 2.0
    prob = vacuum_problem(t_end, 1e-3, inertia_xx=ixx, inertia_yy=it, inertia_zz=it)
    y0 = state(w=(p0, q0, 0.0))
    res = rb.simulate(prob, y0=y0, alpha_trim=0.0)
    y = res.final_state[0]
    lam = (it - ixx) * p0 / it
    np.testing.assert_allclose(y[10], p0, rtol=1e-12)
    np.testing.assert_allclose(y[11], q0 * math.cos(lam * t_end), atol=1e-9)
    np.testing.assert_allclose(y[12], -q0 * math.sin(lam * t_end), atol=1e-9)
    # angular momentum fixed in inertial (flat-Earth NED) axes
    cbn0 = rb.dcm_body_from_ned(y0[0, 6:10])
    cbn = rb.dcm_body_from_ned(y[6:10])
    h0 = cbn0.T @ (np.array([ixx, it, it]) * y0[0, 10:13])
    h1 = cbn.T @ (np.array([ixx, it, it]) * y[10:13])
    np.testing.assert_allclose(h1, h0, atol=1e-9)
    # space precession of the body x axis about H-hat at |H| / I_t (Rodrigues rotation)
    k = h0 / np.linalg.norm(h0)
    phi = np.linalg.norm(h0) / it * t_end
    x0 = cbn0.T @ np.array([1.0, 0.0, 0.0])
    want = (x0 * math.cos(phi) + np.cross(k, x0) * math.sin(phi)
            + k * np.dot(k, x0) * (1 - math.cos(phi)))
    np.testing.assert_allclose(cbn.T @ np.array([1.0, 0.0, 0.0]), want, atol=1e-8)
    assert abs(np.linalg.norm(y[6:10]) - 1.0) < 1e-14


def test_asymmetric_body_conserves_energy_momentum_and_quaternion_norm():
    # Torque-free body with I_xx < I_yy < I_zz: kinetic energy and |H| are exact invariants of
    # the corrected Euler equations (with the paper's eqs. 9-11 -- no rate products -- the
    # rates would stay constant and |H| would still be conserved, but the attitude
    # would not follow H; the energy check alone could not tell). RK4 with dt = 1e-3 s.
    inertia = np.array([1.0, 2.0, 3.0])
    prob = vacuum_problem(10.0, 1e-3, inertia_xx=1.0, inertia_yy=2.0, inertia_zz=3.0)
    w0 = np.array([0.3, 1.5, 0.4])  # near the unstable intermediate axis: strong coupling
    y0 = state(w=tuple(w0))
    res = rb.simulate(prob, y0=y0, alpha_trim=0.0)
    y = res.final_state[0]
    w = y[10:13]
    assert np.max(np.abs(w - w0)) > 0.05  # the rates really moved
    # independent reference: Euler's equations integrated by scipy (DOP853, rtol 1e-12)
    from scipy.integrate import solve_ivp

    def euler(_t, om):
        p, q, r = om
        return [(2.0 - 3.0) * q * r / 1.0, (3.0 - 1.0) * r * p / 2.0, (1.0 - 2.0) * p * q / 3.0]

    ref = solve_ivp(euler, (0.0, 10.0), w0, method="DOP853", rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(w, ref.y[:, -1], atol=1e-9)
    np.testing.assert_allclose(0.5 * inertia @ w ** 2, 0.5 * inertia @ w0 ** 2, rtol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(inertia * w), np.linalg.norm(inertia * w0),
                               rtol=1e-9)
    h0 = rb.dcm_body_from_ned(y0[0, 6:10]).T @ (inertia * w0)
    h1 = rb.dcm_body_from_ned(y[6:10]).T @ (inertia * w)
    np.testing.assert_allclose(h1, h0, atol=1e-7)
    drift = abs(np.linalg.norm(y[6:10]) - 1.0)
    assert drift < 1e-14  # renormalised after every step


@pytest.mark.parametrize("rotating", [False, True])
def test_vacuum_flight_conserves_the_jacobi_integral(rotating):
    # In vacuum over a spherical Earth, the energy in the Earth-fixed frame
    # E = V^2/2 - g0 R^2/r - (Omega r cos(lat))^2 / 2 is conserved (Coriolis does no work);
    # it tests the transport-rate, Coriolis and centripetal terms together.
    prob = vacuum_problem(120.0, 0.01, relief=True, earth_rotation=rotating)
    lat0 = math.radians(40.0)
    v0 = np.array([1200.0, 900.0, -800.0])
    y0 = state(h=60e3, v=tuple(v0), lat=lat0, lon=0.3)
    res = rb.simulate(prob, y0=y0, alpha_trim=0.0)
    y = res.final_state[0]
    om = EARTH_ROTATION_RATE if rotating else 0.0

    def jacobi(lat, h, v):
        r = EARTH_RADIUS + h
        return 0.5 * v @ v - G0 * EARTH_RADIUS ** 2 / r - 0.5 * (om * r * math.cos(lat)) ** 2

    e0 = jacobi(lat0, 60e3, v0)
    e1 = jacobi(y[0], y[2], y[3:6])
    assert res.status[0] == "no-oscillation"  # no event; a 120 s arc has < 3 extrema
    assert abs(e1 - e0) / abs(e0) < 1e-10
    assert y[2] > 60e3  # it climbed (V_D = -800 m/s)


def test_pitch_plane_phugoid_matches_point_mass():
    # A statically stable (C_m_alpha = -20), well-damped (C_m_q = -200) rigid body trimmed to
    # the point-mass C_L at the level equilibrium (MLS 30 km, 2000 m/s, L/D = 3, T ~ n_O3,
    # spherical Earth), released 100 m high: its altitude oscillation has the period of the
    # linear point-mass phugoid within 5 %.
    h, v, m, s, cna = 30e3, 2000.0, 20.0, 0.05, 2.0
    st = get_atmosphere("midlatitude-summer").state(h)
    rho, n_o3 = st.density, st.ozone_number_density
    lift = float(flight.level_flight_lift(m, h, v, True))
    cl = lift / (0.5 * rho * v * v * s)
    k = 1.0 / cna  # normal-force drag C_N alpha^2 = C_L^2 / C_N_alpha (docs/physics.md s. 6)
    cd = cl / 3.0
    pm = tr.PointMassProblem(
        thrust="paper", atmosphere="midlatitude-summer", mass=m, reference_area=s,
        capture_area=0.5 * rho * v * v * s * cd / (0.9 * n_o3 * OZONE_ENERGY_PER_MOLECULE),
        drag_coefficient=cd - k * cl * cl, induced_drag_factor=k, reference_altitude=h,
        initial_altitude=h + 100.0, initial_speed=v, initial_flight_path=0.0, duration=1000.0)
    lin, status, _m = linear.linear_outputs(pm)
    assert status[0] == "ok"
    res = rb.simulate(rb.RigidBodyProblem(pm, C_N_alpha=cna, C_m_alpha=-20.0, C_m_q=-200.0))
    assert res.status[0] == "ok"
    period = res.outputs["oscillation_period_s"][0]
    assert abs(period - lin["phugoid_period_s"][0]) / lin["phugoid_period_s"][0] < 0.05
    assert abs(res.outputs["equilibrium_altitude_km"][0] - 30.0) < 0.5
    # the short period is fast and damped: the attitude follows the flight path
    assert res.time_step[0] < 0.01


def test_rigid_body_through_evaluate():
    # The paper's Fig. 3 burnout flown as a rigid body (defaults: slender body, trimmed to
    # the point-mass C_L) for 300 s: climbs like the point mass (same forces at small alpha).
    outs = ["flight_time_s", "range_km", "altitude_km", "final_mach"]
    kw = dict(energy_density=33.532, air_density=0.01204, duration_s=300.0)
    a = evaluate(outs, dynamics="rigid-body", **kw)
    b = evaluate(outs, **kw)
    assert int(a.status[0]) == 0
    top_a, top_b = float(a.altitude_km.max()), float(b.altitude_km.max())
    assert abs(top_a - top_b) / top_b < 0.02
    c = evaluate(outs, dynamics="rigid-body", earth_rotation=True, **kw)
    assert int(c.status[0]) == 0
    # rotation changes the path slightly, not grossly
    assert abs(float(c.range_km[0]) - float(a.range_km[0])) / float(a.range_km[0]) < 0.05
