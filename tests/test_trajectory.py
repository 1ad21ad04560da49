"""Tests for workbench.physics.trajectory (point-mass engine, events, damping extraction).

Each test names its independent reference. "Physics notes" is
shared/reference/physics_notes.md (published as docs/physics.md); Lanchester's phugoid and the
density-gradient spring are Etkin, *Dynamics of Atmospheric Flight*, section 9.4 and Etkin &
Reid, *Dynamics of Flight*, section 6.5.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from workbench import evaluate
from workbench.atmosphere import ATMOSPHERES, get_atmosphere
from workbench.core import local_atmosphere
from workbench.physics import _kernels as K
from workbench.physics import flight
from workbench.physics import thrust as thrust_models
from workbench.physics import trajectory as tr
from workbench.physics.constants import G0
from workbench.registry import STATUS

PAPER = dict(energy_density=33.532, air_density=0.01204)  # the paper's eq. 23 inputs
E_PER_MOLECULE = tr._E_PER_MOLECULE
NAMES = {v: k for k, v in STATUS.items()}


def rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)) / np.abs(np.asarray(b))


def level_case(table, h, speed, lift_to_drag, relief, mass=20.0, area=0.05, eta=0.9, **kw):
    """A vehicle whose only level-flight equilibrium at h is `speed` with the given L/D
    (paper thrust T = eta e A_c = D; k = 0, so L/D = C_L / C_D0)."""
    rho, n_o3, _t = table.profile(h)
    lift = float(flight.level_flight_lift(mass, h, speed, relief))
    cl = lift / (0.5 * rho * speed ** 2 * area)
    drag = lift / lift_to_drag
    e = n_o3 * E_PER_MOLECULE
    return dict(thrust="paper", atmosphere=table, centrifugal_relief=relief, mass=mass,
                reference_area=area, capture_area=drag / (eta * e), efficiency=eta,
                drag_coefficient=cl / lift_to_drag, induced_drag_factor=0.0,
                reference_altitude=h, **kw)


# ---------------------------------------------------------------------------------------------
# atmosphere tables and kernel ports against the steady core
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ATMOSPHERES)
def test_table_equals_atmosphere_state(name):
    # Reference: workbench.atmosphere state() (scipy PCHIP / ambiance), the steady core's source.
    table = tr.AtmosphereTable.from_name(name)
    lo, hi = table.altitude_range
    h = np.concatenate([np.linspace(lo, hi, 997), table.z[(table.z >= lo) & (table.z <= hi)]])
    st = get_atmosphere(name).state(h)
    rho, n_o3, temp = table.profile(h)
    np.testing.assert_allclose(rho, st.density, rtol=1e-12)
    np.testing.assert_allclose(n_o3, st.ozone_number_density, rtol=1e-12)
    np.testing.assert_allclose(temp, st.temperature, rtol=1e-12)
    np.testing.assert_allclose(table.dlnrho_dh(h[3:-60]),
                               get_atmosphere(name).dlnrho_dh(h[3:-60]), rtol=2e-5, atol=1e-9)


@pytest.mark.parametrize("mode", ["plain", "scaled", "paper"])
def test_factors_reproduce_local_atmosphere(mode):
    # Reference: core.local_atmosphere (ozone_scale; paper-mode overrides scaled with the shape).
    h = np.linspace(1e3, 70e3, 50)
    kw = {"plain": {}, "scaled": {"ozone_scale": 2.5},
          "paper": {"energy_density": 33.532, "air_density": 0.01204}}[mode]
    ref = local_atmosphere("midlatitude-summer", h, 30e3, **kw)
    table = tr.AtmosphereTable.from_name("midlatitude-summer")
    f_rho, f_e = table.factors(30e3, kw.get("ozone_scale", 1.0), kw.get("energy_density", np.nan),
                               kw.get("air_density", np.nan))
    rho, e, temp = table.evaluate(h, f_rho, f_e)
    np.testing.assert_allclose(rho, ref["density"], rtol=1e-12)
    np.testing.assert_allclose(e, ref["energy_density"], rtol=1e-12)
    np.testing.assert_allclose(temp, ref["temperature"], rtol=1e-12)


@njit
def _kernel_atm(kind, z, c_rho, c_o3, t_lev, layers, lo, hi, h, f_rho, f_e):
    out = np.empty((3, h.size))
    for j in range(h.size):
        out[0, j], out[1, j], out[2, j] = K.atm_eval(kind, z, c_rho, c_o3, t_lev, layers, lo, hi,
                                                     h[j], f_rho, f_e)
    return out


@njit
def _kernel_thrust(model, rho, e, temp, v, ac, eta, pi_d, eta_b, eta_n):
    out = np.empty(v.size)
    for j in range(v.size):
        out[j] = K.thrust_at(model, rho[j], e[j], temp[j], v[j], ac, eta, pi_d[j], eta_b, eta_n)
    return out


@pytest.mark.parametrize("name", ["us-standard", "tropical", "us76"])
def test_numba_atmosphere_equals_numpy(name):
    # Reference: the numpy evaluator (itself equal to the atmosphere module, test above).
    table = tr.AtmosphereTable.from_name(name)
    h = np.linspace(-500.0, table.altitude_range[1] + 500.0, 2001)  # includes clamping
    got = _kernel_atm(*table.kernel_args(), h, 0.7, 3e-19)
    want = table.evaluate(h, 0.7, 3e-19)
    np.testing.assert_allclose(got, np.array(want), rtol=1e-13)


def test_numba_thrust_equals_thrust_module():
    # Reference: workbench.physics.thrust (the steady core's thrust models).
    rng = np.random.default_rng(3)
    n = 4000
    mach = np.concatenate([rng.uniform(0.2, 12.0, n - 4), [1.0, 5.0, 0.5, 8.0]])
    temp = rng.uniform(190.0, 290.0, n)
    a = np.sqrt(1.4 * 287.05 * temp)
    v = mach * a
    rho = rng.uniform(1e-4, 1.0, n)
    e = rng.uniform(0.0, 40.0, n)
    q = e / rho
    pi_d = np.where(rng.uniform(size=n) < 0.5, np.nan, rng.uniform(0.3, 1.0, n))
    ac, eta, eta_b, eta_n = 0.05, 0.9, 0.95, 0.97
    paper = _kernel_thrust(0, rho, e, temp, v, ac, eta, pi_d, eta_b, eta_n)
    energy = _kernel_thrust(1, rho, e, temp, v, ac, eta, pi_d, eta_b, eta_n)
    ramjet = _kernel_thrust(2, rho, e, temp, v, ac, eta, pi_d, eta_b, eta_n)
    np.testing.assert_allclose(paper, thrust_models.thrust_paper(eta, e, ac), rtol=1e-15)
    np.testing.assert_allclose(energy, thrust_models.thrust_energy(rho, v, ac, eta, q),
                               rtol=1e-13, atol=1e-300)
    want = thrust_models.thrust_ramjet(temp, rho * 287.05 * temp, rho, v / a, ac, q,
                                       inlet_recovery=pi_d, combustion_efficiency=eta_b,
                                       nozzle_efficiency=eta_n)
    np.testing.assert_allclose(ramjet, want, rtol=1e-12)
    assert (ramjet < 0).any() and (ramjet > 0).any()  # both regimes exercised
    # ideal inlet: net positive thrust branch of the cycle
    ideal = _kernel_thrust(2, rho, e, temp, v, ac, eta, np.ones(n), 1.0, 1.0)
    np.testing.assert_allclose(ideal, thrust_models.thrust_ramjet(
        temp, rho * 287.05 * temp, rho, v / a, ac, q, inlet_recovery=1.0), rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# analytic oracles
# ---------------------------------------------------------------------------------------------
def test_lanchester_uniform_atmosphere():
    # Reference: Lanchester's phugoid (uniform atmosphere, speed-independent thrust, L = W):
    # T_p = pi sqrt(2) V/g, zeta = 1/(sqrt(2) L/D) (physics notes section 8).
    h, speed, ld = 30e3, 600.0, 8.0
    table = tr.AtmosphereTable.synthetic(0.0184, energy_density=0.6)
    case = level_case(table, h, speed, ld, relief=False)
    pm = tr.PointMassProblem(**case, initial_altitude=h, initial_speed=speed * 1.02,
                             initial_flight_path=0.0, duration=2000.0)
    res = tr.simulate(pm)
    from workbench.physics import linear

    lin, status, _m = linear.linear_outputs(pm)
    g = float(flight.gravity(h))
    period = math.pi * math.sqrt(2.0) * speed / g
    zeta = 1.0 / (math.sqrt(2.0) * ld)
    assert status[0] == "ok" and res.status[0] == "ok"
    assert rel(res.outputs["oscillation_period_s"][0], period) < 0.03
    assert rel(lin["phugoid_period_s"][0], period) < 0.03
    assert rel(res.outputs["trajectory_damping"][0], zeta) < 0.05
    assert rel(lin["phugoid_damping"][0], zeta) < 0.05


def test_exponential_atmosphere_frequency():
    # Reference: Scheubel / Etkin section 9.4: omega^2 = 2 g^2/V^2 + g/H_rho (flat Earth,
    # constant thrust), physics notes section 8.
    h, speed, h_rho = 30e3, 2000.0, 6500.0
    table = tr.AtmosphereTable.synthetic(0.0184, density_scale_height=h_rho, energy_density=0.6)
    case = level_case(table, h, speed, 5.0, relief=False)
    pm = tr.PointMassProblem(**case, initial_altitude=h + 50.0, initial_speed=speed,
                             initial_flight_path=0.0, duration=1200.0)
    res = tr.simulate(pm)
    from workbench.physics import linear

    lin, _status, _m = linear.linear_outputs(pm)
    g = float(flight.gravity(h))
    omega = math.sqrt(2.0 * g * g / speed ** 2 + g / h_rho)
    assert rel(2 * math.pi / res.outputs["oscillation_period_s"][0], omega) < 0.03
    assert rel(2 * math.pi / lin["phugoid_period_s"][0], omega) < 0.03


def test_small_perturbation_matches_linear_damping():
    # Reference: workbench.physics.linear (eigenvalues of the Jacobian) -- an independent
    # computation from the RK4 simulation and the log-decrement extraction. MLS 30 km,
    # 2000 m/s, T = eta e(h) A_c (T ~ n_O3), L/D = 3, spherical Earth; 100 m altitude offset.
    h = 30e3
    table = tr.AtmosphereTable.from_name("midlatitude-summer")
    case = level_case(table, h, 2000.0, 3.0, relief=True)
    case["atmosphere"] = "midlatitude-summer"
    pm = tr.PointMassProblem(**case, initial_altitude=h + 100.0, initial_speed=2000.0,
                             initial_flight_path=0.0, duration=1500.0)
    res = tr.simulate(pm)
    from workbench.physics import linear

    lin, _status, _m = linear.linear_outputs(pm)
    assert abs(lin["phugoid_damping"][0] - 0.0176) < 0.0005  # physics notes section 8 (curved)
    assert rel(res.outputs["trajectory_damping"][0], lin["phugoid_damping"][0]) < 0.05
    assert rel(res.outputs["oscillation_period_s"][0], lin["phugoid_period_s"][0]) < 0.01
    assert abs(res.outputs["equilibrium_altitude_km"][0] - 30.0) < 0.05


def test_damping_from_extrema_of_a_damped_sinusoid():
    # Reference: exact extrema of h = h0 + a exp(-zeta w t) cos(w_d t + phi) are not at the
    # cosine's extrema; use a pure exponentially decaying alternating sequence instead, whose
    # log decrement is exact: h_j = h0 + (-1)^j a r^j, r = exp(-delta/2).
    zeta = 0.05
    delta = 2 * math.pi * zeta / math.sqrt(1 - zeta ** 2)
    j = np.arange(23)
    h = 30e3 + (-1.0) ** j * 800.0 * np.exp(-delta / 2 * j)
    t = 50.0 * j
    kk = tr.N_EXTREMA
    # ring buffer holding the last K of 23 extrema
    ext_t = np.empty((2, kk))
    ext_h = np.empty((2, kk))
    for m in range(23):
        ext_t[:, m % kk] = t[m]
        ext_h[:, m % kk] = h[m]
    z, period, h_eq, ok = tr.damping_from_extrema(ext_t, ext_h, np.array([23, 23]))
    assert ok.all()
    np.testing.assert_allclose(z, zeta, rtol=1e-12)
    np.testing.assert_allclose(period, 100.0, rtol=1e-12)
    assert abs(h_eq[0] - 30e3) < 50.0
    # with 3 extrema: half-cycle decrement doubled
    z3, _p, _h, ok3 = tr.damping_from_extrema(ext_t[:, :3], ext_h[:, :3], np.array([3, 2]))
    assert ok3.tolist() == [True, False]
    z_exact = 2 * np.log(np.abs(h[1] - h[0]) / np.abs(h[2] - h[1]))
    np.testing.assert_allclose(z3[0], z_exact / np.sqrt(4 * np.pi ** 2 + z_exact ** 2))
    assert np.isnan(z3[1])


# ---------------------------------------------------------------------------------------------
# integrator accuracy, engines, chunking
# ---------------------------------------------------------------------------------------------
def test_halving_the_default_step_changes_damping_by_less_than_half_a_percent():
    # Reference: the same simulation with half the step (RK4 convergence). The paper's Fig. 3
    # case: 20 kg, 950 m/s at 70 degrees, paper-mode ozone, one hour.
    base = evaluate(["trajectory_damping"], **PAPER)
    pm = tr.PointMassProblem(**PAPER)
    dt = tr.prepare(pm).time_step[0]
    half = evaluate(["trajectory_damping"], time_step_s=dt / 2, **PAPER)
    assert int(base.status[0]) == 0
    assert rel(base.trajectory_damping[0], half.trajectory_damping[0]) < 0.005


def _mixed_batch(duration=500.0):
    return dict(
        thrust="paper", atmosphere="us-standard", mass_kg=[20.0, 18.0, 22.0, 20.0, 20.0, 20.0],
        efficiency=[0.9, 0.85, 0.95, 0.9, 0.9, 0.9],
        energy_density=[33.532, 30.0, np.nan, 33.532, 33.532, 33.532],
        air_density=[0.01204, np.nan, 0.01204, 0.01204, 0.01204, 0.01204],
        initial_flight_path_deg=[70.0, 45.0, 20.0, -70.0, 85.0, 5.0],
        initial_speed=[950.0, 1500.0, 2000.0, 950.0, 3500.0, 2200.0],
        initial_altitude_km=[30.0, 30.0, 25.0, 10.0, 40.0, 30.0],
        lift_coefficient=[np.nan, np.nan, 0.2, np.nan, np.nan, 0.1],
        duration_s=duration)


@pytest.mark.parametrize("thrust,atmosphere", [("paper", "us-standard"), ("energy", "us76"),
                                               ("ramjet", "tropical")])
def test_numpy_engine_equals_numba_engine(thrust, atmosphere):
    # Reference: the pure-numpy engine (thrust.py and the numpy atmosphere evaluator).
    inputs = _mixed_batch()
    inputs.update(thrust=thrust, atmosphere=atmosphere)
    if thrust == "ramjet":
        inputs["inlet_recovery"] = [1.0, 0.99999, 1.0, 1.0, np.nan, 1.0]
    outs = ["trajectory_damping", "oscillation_period_s", "equilibrium_altitude_km",
            "final_mach", "range_km", "flight_time_s", "altitude_km", "mach"]
    a = evaluate(outs, engine="numba", **inputs)
    b = evaluate(outs, engine="numpy", **inputs)
    np.testing.assert_array_equal(a.status.values, b.status.values)
    for name in outs:
        np.testing.assert_allclose(a[name].values, b[name].values, rtol=1e-9, atol=1e-12,
                                   err_msg=name)


def test_results_do_not_depend_on_chunk_size():
    # Reference: the same samples integrated in one chunk.
    rng = np.random.default_rng(5)
    n = 11
    pm = tr.PointMassProblem(**PAPER, efficiency=rng.uniform(0.8, 0.95, n),
                             initial_flight_path=np.radians(rng.uniform(-10, 80, n)),
                             duration=400.0)
    for engine in tr.ENGINES:
        one = tr.simulate(pm, engine=engine, store=("altitude_km",))
        many = tr.simulate(pm, engine=engine, store=("altitude_km",), chunk_size=3)
        for name in tr.SCALAR_OUTPUTS:
            np.testing.assert_array_equal(one.outputs[name], many.outputs[name])
        np.testing.assert_array_equal(one.series["altitude_km"], many.series["altitude_km"])
        # and a sample alone gives the same numbers as inside the batch
        alone = tr.simulate(tr.PointMassProblem(
            **PAPER, efficiency=pm.efficiency[4], initial_flight_path=pm.initial_flight_path[4],
            duration=400.0), engine=engine)
        for name in tr.SCALAR_OUTPUTS:
            np.testing.assert_array_equal(alone.outputs[name][0], one.outputs[name][4])


# ---------------------------------------------------------------------------------------------
# events, statuses and time series through evaluate
# ---------------------------------------------------------------------------------------------
def test_events_are_flagged_with_nan_damping():
    # Reference: kinematics. A 60-degree dive from 5 km must hit the ground; 4 km/s at 85
    # degrees leaves 120 km (ballistic apex ~ 40 + 800 km); a vertical dive from 3 km at
    # 300 m/s lands within 10 s; 60 s is too short for 3 extrema.
    inputs = dict(**PAPER, initial_altitude_km=[5.0, 40.0, 3.0, 30.0, 30.0],
                  initial_flight_path_deg=[-60.0, 85.0, -90.0, 70.0, 70.0],
                  initial_speed=[950.0, 4000.0, 300.0, 950.0, 950.0],
                  duration_s=[600.0, 600.0, 600.0, 60.0, 3600.0])
    outs = ["trajectory_damping", "oscillation_period_s", "flight_time_s", "range_km",
            "altitude_km"]
    ds = evaluate(outs, **inputs)
    status = [NAMES[int(s)] for s in ds.status.values]
    assert status == ["crashed", "escaped", "crashed", "no-oscillation", "ok"]
    zeta = ds.trajectory_damping.values
    assert np.isnan(zeta[:4]).all() and np.isfinite(zeta[4])
    assert np.isnan(ds.oscillation_period_s.values[:4]).all()
    ft = ds.flight_time_s.values
    # straight dive: impact after 5000 m / (950 sin 60) = 6.1 s; lift shallows the dive
    assert 6.0 < ft[0] < 15.0
    # straight vertical dive: 3000 = 300 t + g t^2/2 -> t = 8.1 s; lift bends the path
    assert 8.0 < ft[2] < 12.0
    assert ft[1] < 600.0 and ft[3] == 60.0 and ft[4] == 3600.0
    # the series end at the event (NaN after it); before it they are finite
    alt = ds.altitude_km.values
    t = ds.time.values
    for i in range(3):
        assert np.isnan(alt[i, t > ft[i]]).all() and np.isfinite(alt[i, t < ft[i]]).all()
    assert alt[1, t < ft[1]].max() > 110.0
    # beyond a shorter duration the series is NaN
    assert np.isnan(alt[3, t > 60.0]).all() and np.isfinite(alt[3, t <= 60.0]).all()
    assert ds.altitude_km.dims == ("sample", "time") and ds.time.attrs["units"] == "s"
    assert alt[4, 0] == 30.0


def test_unstable_step_is_flagged_diverged():
    # Reference: RK4's stability limit. A 50 s step on a vehicle with C_L = 5 at 30 km
    # (dgamma/dt ~ 1 rad/s) blows up to a non-finite state.
    ds = evaluate(["trajectory_damping", "flight_time_s", "final_mach"], **PAPER,
                  initial_flight_path_deg=0.0, lift_coefficient=5.0, time_step_s=50.0,
                  output_interval_s=50.0, duration_s=600.0)
    assert NAMES[int(ds.status[0])] == "diverged"
    assert np.isnan(ds.trajectory_damping[0])
    assert float(ds.flight_time_s[0]) < 600.0
    assert np.isfinite(ds.final_mach[0])  # frozen at the last finite state


def test_range_only_does_not_flag_no_oscillation():
    # Reference: the status rules of core.evaluate (no-oscillation only for oscillation outputs).
    ds = evaluate(["range_km", "final_mach"], **PAPER, duration_s=60.0)
    assert int(ds.status[0]) == 0
    # straight-line check: 60 s of ~950 m/s climbing at 70 deg -> x ~ 950 cos70 * 60 ~ 19 km
    assert 10.0 < float(ds.range_km[0]) < 25.0


def test_paper_fig3_case_oscillates():
    # Reference: the paper's Fig. 3 description (a damped "wave-like" trajectory after a
    # 70-degree, 950 m/s burnout) -- qualitatively: it climbs well above 30 km, oscillates
    # for an hour without crashing, with a period of a few minutes and a small damping ratio.
    ds = evaluate(["trajectory_damping", "oscillation_period_s", "altitude_km",
                   "equilibrium_altitude_km"], **PAPER)
    assert int(ds.status[0]) == 0
    assert 0.0 < float(ds.trajectory_damping[0]) < 0.05
    assert 100.0 < float(ds.oscillation_period_s[0]) < 400.0
    assert float(ds.altitude_km.max()) > 60.0
    # the Lanchester/Scheubel frequency at the equilibrium speed bounds the period from below
    v_star = float(evaluate(["sustainable_speed"], **PAPER).sustainable_speed[0])
    g = G0 * (6371.0 / 6401.0) ** 2
    assert float(ds.oscillation_period_s[0]) > 2 * math.pi / math.sqrt(
        2 * g * g / v_star ** 2 + g / 6000.0)


def test_sobol_indices_along_time_from_the_stored_series():
    # Time-resolved sensitivity: the Saltelli design's trajectories, the stored altitude
    # series and the Sobol' analyser applied at each output time give S1(output, parameter,
    # time). Reference (physics): 100 s after burnout the altitude gained is ~ V sin(gamma) t
    # - g t^2/2, so the burnout angle (60-80 deg) dominates and the efficiency (thrust/m ~
    # 0.07 m/s^2) hardly matters.
    import xarray as xr

    from workbench.methods import ParameterSpec, Problem, get_method

    sobol = get_method("sobol")
    problem = Problem([ParameterSpec("efficiency", "uniform", {"low": 0.8, "high": 0.95}),
                       ParameterSpec("initial_flight_path_deg", "uniform",
                                     {"low": 60.0, "high": 80.0})])
    design = sobol.sample(problem, 64, seed=7, num_resamples=50)
    ds = evaluate(["altitude_km"], **PAPER, duration_s=400.0, output_interval_s=100.0,
                  **design.inputs())
    slices = [sobol.analyse(design, {"altitude_km": ds.altitude_km.values[:, k]},
                            ds.status.values) for k in range(1, ds.time.size)]
    s1 = xr.concat([s.S1 for s in slices], dim=ds.time[1:])
    assert s1.dims == ("time", "output", "parameter")
    s1 = s1.transpose("output", "parameter", "time")
    at100 = s1.sel(time=100.0, output="altitude_km")
    assert float(at100.sel(parameter="initial_flight_path_deg")) > 0.9
    assert abs(float(at100.sel(parameter="efficiency"))) < 0.05
