"""Tests for workbench.physics.linear (phugoid and height mode of the linearised point mass).

References: Lanchester's phugoid and Scheubel's density-gradient spring (Etkin, *Dynamics of
Atmospheric Flight*, section 9.4; Etkin & Reid section 6.5) and the table of physics notes
section 8 (shared/reference/physics_notes.md): V = 2000 m/s, AFGL midlatitude summer 30 km,
H_rho = 6.55 km, H_O3 = 10.8 km.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench import evaluate
from workbench.atmosphere import get_atmosphere
from workbench.physics import flight, linear
from workbench.physics.constants import OZONE_ENERGY_PER_MOLECULE
from workbench.specs import STATUS

NAMES = {v: k for k, v in STATUS.items()}
H, V, M = 30e3, 2000.0, 20.0
MLS = get_atmosphere("midlatitude-summer")
LAM_RHO = float(MLS.dlnrho_dh(H))
LAM_O3 = float(MLS.dln_ozone_dh(H))


def modes_for(lift_to_drag, law, relief):
    lift = float(flight.level_flight_lift(M, H, V, relief))
    drag = lift / lift_to_drag
    t_h = {"constant": 0.0, "rho": drag * LAM_RHO, "o3": drag * LAM_O3}[law]
    return linear.modes(linear.jacobian(V, H, M, lift, drag, 0.0, t_h, LAM_RHO, relief))


def test_scale_heights_of_the_notes():
    # physics notes section 8: H_rho = 6.55 km, H_O3 = 10.8 km (MLS 30 km).
    assert abs(-1 / LAM_RHO - 6550.0) < 10.0
    assert abs(-1 / LAM_O3 - 10800.0) < 50.0


# physics notes section 8 table: (L/D, law, period [s], zeta, flat-Earth height root [1/s])
TABLE = [
    (3, "constant", 160.0, 0.042, 0.0),
    (5, "constant", 160.0, 0.025, 0.0),
    (3, "o3", 160.0, 0.017, -1.9e-3),
    (5, "o3", 160.0, 0.010, -1.2e-3),
    (3, "rho", 160.0, 0.0013, -3.2e-3),
    (5, "rho", 160.0, 0.0008, -1.9e-3),
]


@pytest.mark.parametrize("ld,law,period,zeta,root", TABLE)
def test_physics_notes_table_flat_earth(ld, law, period, zeta, root):
    md = modes_for(ld, law, relief=False)
    assert md.oscillatory[0]
    assert abs(md.period[0] - period) / period < 0.02
    # the table gives zeta to 2 significant figures (one for 0.0008)
    assert abs(md.damping[0] - zeta) / zeta < (0.07 if zeta < 0.001 else 0.05)
    if root == 0.0:
        # flat Earth, constant thrust: the height mode is neutral; only the inverse-square
        # gravity gradient (kept here, 2 g/(R V)) moves it off zero
        assert abs(md.height_mode_rate[0]) < 1e-5
    else:
        assert abs(md.height_mode_rate[0] - root) / abs(root) < 0.05


@pytest.mark.parametrize("ld,root", [(3, 2.1e-4), (5, 1.2e-4)])
def test_physics_notes_curved_earth_constant_thrust(ld, root):
    # physics notes section 8: with centrifugal relief the constant-thrust height mode is
    # slowly divergent (+2.1e-4 / +1.2e-4 1/s) and the period 165 s.
    md = modes_for(ld, "constant", relief=True)
    assert abs(md.height_mode_rate[0] - root) / root < 0.05
    assert abs(md.period[0] - 165.0) / 165.0 < 0.02


def test_lanchester_limit():
    # Lanchester: uniform atmosphere, speed-independent thrust, flat Earth:
    # T_p = pi sqrt(2) V/g, zeta = 1/(sqrt(2) L/D).
    speed = np.array([300.0, 600.0, 1000.0])
    ld = np.array([5.0, 10.0, 20.0])
    g = flight.gravity(H)
    lift = M * g
    md = linear.modes(linear.jacobian(speed, H, M, lift, lift / ld, 0.0, 0.0, 0.0, False))
    np.testing.assert_allclose(md.period, math.pi * math.sqrt(2) * speed / g, rtol=0.03)
    np.testing.assert_allclose(md.damping, 1 / (math.sqrt(2) * ld), rtol=0.05)


def test_exponential_atmosphere_frequency():
    # Scheubel / Etkin: omega^2 = 2 g^2/V^2 + g/H_rho.
    speed = np.array([600.0, 1000.0, 2000.0, 3000.0])
    h_rho = 6550.0
    g = flight.gravity(H)
    lift = M * g
    md = linear.modes(linear.jacobian(speed, H, M, lift, lift / 10.0, 0.0, 0.0, -1 / h_rho,
                                      False))
    omega_n = np.abs(md.eigenvalues[np.arange(4), np.argmax(md.eigenvalues.imag, axis=1)])
    np.testing.assert_allclose(omega_n, np.sqrt(2 * g * g / speed ** 2 + g / h_rho), rtol=0.03)
    # physics notes section 8 table of periods (Lanchester 272/453/906/1359 s)
    np.testing.assert_allclose(md.period, [139.0, 153.0, 160.0, 161.0], rtol=0.03)


def test_trimmed_speed_row_is_2g_over_v2():
    # At the trim L = m (g - V^2/r): d(gamma')/dV = 2 g/V^2 exactly (physics notes section 8).
    for relief in (True, False):
        lift = flight.level_flight_lift(M, H, V, relief)
        J = linear.jacobian(V, H, M, lift, lift / 4, 0.0, 0.0, LAM_RHO, relief)
        np.testing.assert_allclose(J[0, 1, 0], 2 * flight.gravity(H) / V ** 2, rtol=1e-12)


def test_evaluate_matches_the_table_through_the_whole_pipeline():
    # The same L/D = 3, T ~ n_O3 case built from model inputs: paper thrust, MLS, 30 km, the
    # capture area sized so that the sustainable speed is 2000 m/s; flat and curved Earth.
    st = get_atmosphere("midlatitude-summer").state(H)
    rho, e = st.density, st.ozone_number_density * OZONE_ENERGY_PER_MOLECULE
    rows = []
    for relief in (False, True):
        lift = float(flight.level_flight_lift(M, H, V, relief))
        cl = lift / (0.5 * rho * V * V * 0.05)
        rows.append(dict(centrifugal_relief=relief, drag_coefficient=cl / 3.0,
                         capture_area_m2=lift / 3.0 / (0.9 * e)))
    for row, want in zip(rows, [(160.0, 0.017, -1.9e-3), (166.2, 0.0176, -1.70e-3)]):
        ds = evaluate(["phugoid_period_s", "phugoid_damping", "height_mode_rate",
                       "sustainable_speed"], atmosphere="midlatitude-summer", thrust="paper",
                      mass_kg=M, reference_area_m2=0.05, induced_drag_factor=0.0, **row)
        assert int(ds.status[0]) == 0
        assert abs(float(ds.sustainable_speed[0]) - V) < 1e-6 * V
        assert abs(float(ds.phugoid_period_s[0]) - want[0]) / want[0] < 0.01
        assert abs(float(ds.phugoid_damping[0]) - want[1]) / want[1] < 0.05
        assert abs(float(ds.height_mode_rate[0]) - want[2]) / abs(want[2]) < 0.05


def test_stacked_samples_equal_single_samples_and_statuses():
    # Vectorised over samples (one stacked eigvals call) = one sample at a time; a sample
    # with no equilibrium (realistic drag, real ozone) gets status no-equilibrium and NaN.
    cd = [0.001, 0.0015, 0.3]
    kw = dict(energy_density=[33.532, 30.0, np.nan], air_density=0.01204, drag_coefficient=cd,
              induced_drag_factor=[0.0, 0.001, 0.5])
    outs = ["phugoid_damping", "phugoid_period_s", "height_mode_rate"]
    ds = evaluate(outs, **kw)
    for i in range(2):
        one = evaluate(outs, energy_density=kw["energy_density"][i], air_density=0.01204,
                       drag_coefficient=cd[i], induced_drag_factor=kw["induced_drag_factor"][i])
        for name in outs:
            np.testing.assert_allclose(ds[name][i], one[name][0], rtol=1e-12)
    assert [NAMES[int(s)] for s in ds.status.values] == ["ok", "ok", "no-equilibrium"]
    assert np.isnan(ds.phugoid_damping[2])


def test_energy_and_ramjet_thrust_derivatives():
    # Reference: a second thrust model. The ideal ramjet (pi_d = eta_b = eta_n = 1) gives
    # v_e^2 - v^2 = 2 eta_th(M) q, exactly the energy model at component efficiency 1
    # (thrust.py), so their linear modes (finite differences of different code paths) agree.
    kw = dict(preset="paper")  # e, rho, C_x of the paper: an equilibrium near Mach 7.5
    outs = ["phugoid_damping", "phugoid_period_s", "height_mode_rate", "sustainable_speed"]
    a = evaluate(outs, thrust="energy", efficiency=1.0, **kw)
    b = evaluate(outs, thrust="ramjet", inlet_recovery=1.0, **kw)
    assert int(a.status[0]) == int(b.status[0]) == 0
    assert float(a.sustainable_speed[0]) == pytest.approx(2262, rel=5e-3)  # notes section 5
    for name in outs:
        np.testing.assert_allclose(b[name], a[name], rtol=1e-5)
