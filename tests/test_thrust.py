"""Tests for workbench.physics.thrust.

Each test names its independent reference in a comment. "Physics notes" is
shared/reference/physics_notes.md (published as docs/physics.md); "paper" is the HAOR paper
(shared/reference/haor_paper.txt).
"""

from __future__ import annotations

from decimal import Decimal, localcontext

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from workbench.physics.constants import CP_AIR, GAMMA, GAS_CONSTANT_AIR
from workbench.physics.thrust import (
    brayton_efficiency,
    mil_e_5008b_recovery,
    thrust_energy,
    thrust_paper,
    thrust_ramjet,
)

# Midlatitude summer (AFGL 1986), 30 km -- physics notes section 5 header.
T0_MLS30 = 233.7  # K
RHO_MLS30 = 0.01969  # kg/m^3
E_MLS30 = 0.679  # J/m^3
Q_MLS30 = 34.5  # J/kg (rounded e/rho)
P0_MLS30 = RHO_MLS30 * GAS_CONSTANT_AIR * T0_MLS30  # Pa, ideal gas p = rho R T


def sig(x, n):
    """Round x to n significant figures."""
    return float(f"{x:.{n - 1}e}")


def speed_of(mach, t0=T0_MLS30):
    return mach * np.sqrt(GAMMA * GAS_CONSTANT_AIR * t0)


def ideal_ramjet(mach, q, t0=T0_MLS30, rho=RHO_MLS30, area=1.0):
    return thrust_ramjet(t0, rho * GAS_CONSTANT_AIR * t0, rho, mach, area, q, inlet_recovery=1.0)


# ---------------------------------------------------------------------------------------------
# Physics notes section 5 table: ideal ramjet at MLS 30 km.
# Columns: M, eta_th, v_e - v [m/s], T/A_c exact [Pa].
SECTION5_TABLE = [
    (2, 0.444, 0.0250, 0.302),
    (3, 0.643, 0.0241, 0.436),
    (4, 0.762, 0.0214, 0.517),
    (5, 0.833, 0.0188, 0.566),
    (6, 0.878, 0.0165, 0.596),
    (7, 0.907, 0.0146, 0.616),
    (8, 0.928, 0.0130, 0.630),
    (10, 0.952, 0.0107, 0.647),
]


@pytest.mark.parametrize("mach, eta_ref, dv_ref, t_per_area_ref", SECTION5_TABLE)
def test_section5_table_ideal_ramjet(mach, eta_ref, dv_ref, t_per_area_ref):
    # Reference: physics notes section 5 table (columns eta_th, v_e - v, T/A_c exact), 3 s.f.
    # The table was computed with q = e/rho = 34.4845 J/kg (so that T/A_c -> eta_th e exactly);
    # with the rounded q = 34.5 the M3, M4 (T/A_c) and M8 (v_e - v) entries would round the
    # other way (0.437, 0.518, 0.0131), so q = e/rho is used here.
    q = E_MLS30 / RHO_MLS30
    thrust = ideal_ramjet(mach, q)
    speed = speed_of(mach)
    assert sig(brayton_efficiency(mach), 3) == eta_ref
    assert sig(thrust, 3) == t_per_area_ref
    assert sig(thrust / (RHO_MLS30 * speed), 3) == dv_ref  # T = m_dot (v_e - v), m_dot = rho v A
    # The rounded q only moves the values by 0.05 %:
    assert ideal_ramjet(mach, Q_MLS30) == pytest.approx(t_per_area_ref, rel=2.5e-3)


def test_section5_table_stagnation_temperature():
    # Reference: physics notes section 5 table, column "Tt K (ideal gas)": Tt0 = T0/(1 - eta_th).
    mach = np.array([2, 3, 4, 5, 6, 7, 8, 10])
    tt_ref = np.array([421, 654, 982, 1402, 1916, 2524, 3225, 4908])
    tt = T0_MLS30 / (1.0 - brayton_efficiency(mach))
    np.testing.assert_array_equal(np.round(tt), tt_ref)


# ---------------------------------------------------------------------------------------------
def test_energy_model_tends_to_paper_model():
    # Reference: analytic limit. With eps = 2 eta q / v^2 and s = sqrt(1 + eps),
    # T_energy / T_paper = 2 / (1 + s), so the relative difference is exactly
    #   r = 1 - T_energy/T_paper = eps / (1 + s)^2,
    # bounded by eps/4 (1 - eps/2) <= r <= eps/4 = eta q / (2 v^2).
    speed = np.geomspace(300.0, 5000.0, 25)[:, None, None]
    eta = np.geomspace(0.01, 1.0, 7)[None, :, None]
    q = np.geomspace(1.0, 3000.0, 9)[None, None, :]
    rho = 0.01969
    t_energy = thrust_energy(rho, speed, 1.0, eta, q)
    t_paper = thrust_paper(eta, rho * q, 1.0)
    rel = 1.0 - t_energy / t_paper
    eps = 2.0 * eta * q / speed**2
    assert np.all(eps < 0.07)  # the v^2 >> 2 eta q regime
    slack = 1e-14
    assert np.all(rel > 0.0)  # energy model is always below the paper's limit
    assert np.all(rel <= eta * q / (2.0 * speed**2) + slack)
    assert np.all(rel >= eps / 4.0 * (1.0 - eps / 2.0) - slack)
    # The ozone case (physics notes section 5: 2 eta_th q / v^2 ~ 2e-5 at M6, 30 km).
    v6 = speed_of(6.0)
    eta6 = brayton_efficiency(6.0)
    r6 = 1.0 - thrust_energy(RHO_MLS30, v6, 1.0, eta6, Q_MLS30) / thrust_paper(eta6, RHO_MLS30 * Q_MLS30, 1.0)
    assert 0.0 < r6 <= eta6 * Q_MLS30 / (2.0 * v6**2) < 5e-6


def test_energy_model_cancellation_free_against_naive_limit():
    # Reference: Taylor expansion sqrt(v^2 + h) - v = h/(2v) - h^2/(8 v^3) + ...; for h = 2e-9
    # at v = 2000 the naive float64 difference has no correct digits, the model must keep all.
    speed, h = 2000.0, 2e-9
    t = thrust_energy(1.0, speed, 1.0, 1.0, h / 2.0)
    expected = speed * (h / (2 * speed) - h**2 / (8 * speed**3))
    assert t == pytest.approx(expected, rel=1e-14)


# ---------------------------------------------------------------------------------------------
def test_ramjet_ideal_limit_equals_energy_model_with_brayton_efficiency():
    # Reference: physics notes section 5, v_e^2 = v^2 + 2 eta_th q for the ideal cycle; the
    # energy model (second method: rho v A_c 2 eta q / (sqrt(v^2 + 2 eta q) + v)).
    mach = np.linspace(1.5, 12.0, 22)[:, None]
    q = np.geomspace(1.0, 3000.0, 15)[None, :]
    for t0, rho in [(233.7, 0.01969), (216.65, 0.3639), (270.0, 1.0e-3)]:
        ramjet = thrust_ramjet(t0, rho * GAS_CONSTANT_AIR * t0, rho, mach, 0.37, q, inlet_recovery=1.0)
        energy = thrust_energy(rho, speed_of(mach, t0), 0.37, brayton_efficiency(mach), q)
        assert ramjet.shape == (22, 15)
        np.testing.assert_allclose(ramjet, energy, rtol=1e-9, atol=0.0)


def _ramjet_decimal(t0, p0, rho, mach, area, q, pi_d, eta_b, eta_n, gamma=GAMMA, r_gas=GAS_CONSTANT_AIR):
    """Straightforward cycle (the ramjet docstring's station equations) in 50-digit decimal."""
    with localcontext() as ctx:
        ctx.prec = 50
        t0, p0, rho, mach, area, q, pi_d, eta_b, eta_n, gamma, r_gas = map(
            Decimal, (t0, p0, rho, mach, area, q, pi_d, eta_b, eta_n, gamma, r_gas)
        )
        cp = gamma * r_gas / (gamma - 1)
        v = mach * (gamma * r_gas * t0).sqrt()
        tt0 = t0 * (1 + (gamma - 1) / 2 * mach * mach)
        pt0 = p0 * (tt0 / t0) ** (gamma / (gamma - 1))
        pt4 = pi_d * pt0
        tt4 = tt0 + eta_b * q / cp
        ve2 = eta_n * 2 * cp * tt4 * (1 - (p0 / pt4) ** ((gamma - 1) / gamma))
        ve = ve2.sqrt() if ve2 > 0 else Decimal(0)
        return float(rho * v * area * (ve - v))


@pytest.mark.parametrize(
    "mach, q, pi_d, eta_b, eta_n",
    [
        (6.0, 34.5, 1.0, 1.0, 1.0),
        (6.0, 1e-6, 1.0, 1.0, 1.0),  # naive float64 loses 3 digits here
        (3.0, 34.5, 0.81, 0.9, 0.98),
        (8.0, 2000.0, 0.99999, 0.95, 0.999),
        (10.0, 34.5, 0.9995, 1.0, 1.0),  # just below break-even
        (2.0, 500.0, 0.3, 0.7, 0.95),
    ],
)
def test_ramjet_matches_high_precision_cycle(mach, q, pi_d, eta_b, eta_n):
    # Reference: the station equations evaluated naively in 50-digit decimal arithmetic
    # (independent of the cancellation-free algebra in thrust_ramjet).
    expected = _ramjet_decimal(T0_MLS30, P0_MLS30, RHO_MLS30, mach, 1.0, q, pi_d, eta_b, eta_n)
    got = thrust_ramjet(
        T0_MLS30, P0_MLS30, RHO_MLS30, mach, 1.0, q,
        inlet_recovery=pi_d, combustion_efficiency=eta_b, nozzle_efficiency=eta_n,
    )
    assert got == pytest.approx(expected, rel=1e-12)


# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "mach, pi_ref", [(3, 0.99967), (5, 0.99957), (6, 0.99955), (8, 0.99952), (10, 0.99951)]
)
def test_break_even_inlet_recovery(mach, pi_ref):
    # Reference: physics notes section 5, "net internal thrust is zero at pi_d = ..." (q = 34.5).
    def net(pi_d):
        return thrust_ramjet(T0_MLS30, P0_MLS30, RHO_MLS30, mach, 1.0, Q_MLS30, inlet_recovery=pi_d)

    pi_zero = brentq(net, 0.99, 1.0, xtol=1e-12)
    assert abs(pi_zero - pi_ref) < 2e-5
    assert net(pi_zero + 1e-6) > 0.0 > net(pi_zero - 1e-6)


# Physics notes section 5, MIL-E-5008B bullet: pi_d, v_e - v [m/s], T/A_c [kN/m^2].
MIL_TABLE = [
    (3, 0.81, -16, -0.29),
    (5, 0.51, -33, -0.98),
    (6, 0.36, -44, -1.6),
    (8, 0.16, -67, -3.2),
    (10, 0.07, -86, -5.2),
]


@pytest.mark.parametrize("mach, pi_ref, dv_ref, t_ref_kn", MIL_TABLE)
def test_mil_e_5008b_ramjet_is_a_drag_device(mach, pi_ref, dv_ref, t_ref_kn):
    # Reference: physics notes section 5 (MIL-E-5008B schedule, MLS 30 km, q = 34.5 J/kg).
    pi_d = mil_e_5008b_recovery(mach)
    assert round(pi_d, 2) == pi_ref
    t_default = thrust_ramjet(T0_MLS30, P0_MLS30, RHO_MLS30, mach, 1.0, Q_MLS30)
    t_nan = thrust_ramjet(T0_MLS30, P0_MLS30, RHO_MLS30, mach, 1.0, Q_MLS30, inlet_recovery=np.nan)
    t_explicit = thrust_ramjet(T0_MLS30, P0_MLS30, RHO_MLS30, mach, 1.0, Q_MLS30, inlet_recovery=pi_d)
    assert t_default == t_nan == t_explicit
    assert sig(t_default / 1e3, 2) == t_ref_kn
    assert sig(t_default / (RHO_MLS30 * speed_of(mach)), 2) == dv_ref


def test_mil_e_5008b_m5_both_branches_round_alike():
    # Reference: MIL-E-5008B (Mattingly 2006). At M = 5 the branches give 0.51271 and 0.51282;
    # both reproduce the notes' 0.51 / -33 m/s / -0.98 kN, so the table cannot tell which was used.
    low = 1.0 - 0.075 * 4.0**1.35
    high = 800.0 / (5.0**4 + 935.0)
    assert mil_e_5008b_recovery(5.0) == pytest.approx(low, rel=1e-15)
    for pi_d in (low, high):
        t = thrust_ramjet(T0_MLS30, P0_MLS30, RHO_MLS30, 5.0, 1.0, Q_MLS30, inlet_recovery=pi_d)
        assert sig(t / 1e3, 2) == -0.98
        assert sig(t / (RHO_MLS30 * speed_of(5.0)), 2) == -33


def test_mil_e_5008b_schedule_branches():
    # Reference: MIL-E-5008B as in Mattingly, Elements of Propulsion (AIAA 2006).
    mach = np.array([0.0, 0.5, 1.0, 2.0, 4.0, 5.0, 6.0, 10.0, np.nan])
    expected = np.array(
        [1.0, 1.0, 1.0, 1.0 - 0.075, 1.0 - 0.075 * 3.0**1.35, 1.0 - 0.075 * 4.0**1.35,
         800.0 / 2231.0, 800.0 / 10935.0, np.nan]
    )
    np.testing.assert_allclose(mil_e_5008b_recovery(mach), expected, rtol=1e-15)
    # Near-continuity at the M = 5 junction (2e-4 jump).
    assert abs(mil_e_5008b_recovery(5.0) - mil_e_5008b_recovery(np.nextafter(5.0, 6.0))) < 2e-4


def test_stagnated_nozzle_gives_minus_momentum():
    # Reference: documented convention -- if pt4 < p0 the nozzle cannot expand, v_e = 0 and
    # T = -m_dot v = -rho v^2 A_c. At M2, pt0/p0 = 1.8^3.5 = 7.82, so pi_d = 0.1 gives pt4 < p0.
    assert 0.1 * 1.8**3.5 < 1.0
    v = speed_of(2.0)
    t = thrust_ramjet(T0_MLS30, P0_MLS30, RHO_MLS30, 2.0, 2.0, 34.5, inlet_recovery=0.1)
    assert t == pytest.approx(-RHO_MLS30 * v**2 * 2.0, rel=1e-15)
    # Continuous at the boundary pt4 = p0 (pi_d = 1.8^-3.5): v_e -> 0 from above.
    pi_edge = 1.8**-3.5
    t_edge = thrust_ramjet(T0_MLS30, P0_MLS30, RHO_MLS30, 2.0, 2.0, 0.0, inlet_recovery=pi_edge * (1 + 1e-12))
    assert t_edge == pytest.approx(-RHO_MLS30 * v**2 * 2.0, rel=1e-4)


# ---------------------------------------------------------------------------------------------
def test_paper_eq23_cross_check():
    # Reference: paper eq. (23) and its numbers; physics notes section 4 (v = 2239.0 m/s,
    # paper prints 2238). T = eta e S equals drag 0.5 rho v^2 S Cx at v = sqrt(2 e eta/(rho Cx)).
    e, eta, cx, rho, area = 33.532, 0.9, 0.001, 0.01204, 0.25
    v = np.sqrt(2.0 * e * eta / (rho * cx))
    assert round(v, 1) == 2239.0
    assert abs(v - 2238.0) < 1.5
    assert thrust_paper(eta, e, area) == pytest.approx(0.5 * rho * v**2 * cx * area, rel=1e-14)


def test_brayton_efficiency_definition():
    # Reference: eta_th = 1 - T0/Tt0 with Tt0/T0 = 1 + (g-1)/2 M^2 (standard ideal cycle).
    mach = np.linspace(0.0, 12.0, 49)
    np.testing.assert_allclose(brayton_efficiency(mach), 1.0 - 1.0 / (1.0 + 0.2 * mach**2), atol=1e-15)
    assert brayton_efficiency(2.0, gamma=1.3) == pytest.approx(0.6 / 1.6, rel=1e-15)
    # Small-M accuracy of the a/(1+a) form: 0.2 M^2 (1 - 0.2 M^2) to leading orders.
    assert brayton_efficiency(1e-6) == pytest.approx(2e-13, rel=1e-12)


def test_cp_constant_matches_ideal_gas():
    # Reference: constants.py, c_p = gamma R/(gamma - 1); the ramjet's v^2 = 2 c_p (Tt0 - T0).
    assert CP_AIR == pytest.approx(1004.675, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# hypothesis property tests (reference: monotonicity of the closed-form cycle equations).
pos = dict(allow_nan=False, allow_infinity=False)
rho_st = st.floats(1e-4, 1.3, **pos)
t0_st = st.floats(180.0, 300.0, **pos)
mach_st = st.floats(0.2, 12.0, **pos)
area_st = st.floats(1e-3, 10.0, **pos)
q_st = st.floats(1e-3, 3000.0, **pos)
speed_st = st.floats(1.0, 5000.0, **pos)
frac_st = st.floats(0.01, 1.0, **pos)
pi_st = st.floats(0.05, 1.0, **pos)


@settings(max_examples=150, deadline=None)
@given(rho=rho_st, v=speed_st, area=area_st, eta=frac_st, q=q_st, f1=st.floats(1.001, 10.0), f2=st.floats(1.001, 10.0))
def test_energy_thrust_positive_and_increasing(rho, v, area, eta, q, f1, f2):
    t = thrust_energy(rho, v, area, eta, q)
    assert t > 0.0
    assert thrust_energy(rho, v, area, eta * f1, q) > t
    assert thrust_energy(rho, v, area, eta, q * f2) > t


def _ramjet(t0, rho, mach, q, pi_d, eta_b, eta_n):
    return thrust_ramjet(t0, rho * GAS_CONSTANT_AIR * t0, rho, mach, 1.0, q,
                         inlet_recovery=pi_d, combustion_efficiency=eta_b, nozzle_efficiency=eta_n)


@settings(max_examples=150, deadline=None)
@given(t0=t0_st, rho=rho_st, mach=mach_st, q=q_st, pi_pair=st.tuples(pi_st, pi_st),
       eb_pair=st.tuples(frac_st, frac_st), en_pair=st.tuples(frac_st, frac_st))
def test_ramjet_thrust_increases_with_efficiencies(t0, rho, mach, q, pi_pair, eb_pair, en_pair):
    pi_lo, pi_hi = sorted(pi_pair)
    eb_lo, eb_hi = sorted(eb_pair)
    en_lo, en_hi = sorted(en_pair)
    v = speed_of(mach, t0)
    tol = 1e-12 * rho * v * (v + np.sqrt(2 * q))  # rounding scale of T [N per m^2]
    base = _ramjet(t0, rho, mach, q, pi_lo, eb_lo, en_lo)
    assert _ramjet(t0, rho, mach, q, pi_hi, eb_lo, en_lo) >= base - tol
    assert _ramjet(t0, rho, mach, q, pi_lo, eb_hi, en_lo) >= base - tol
    assert _ramjet(t0, rho, mach, q, pi_lo, eb_lo, en_hi) >= base - tol
    # Bounded by the stagnated-flow limit below and the ideal cycle above.
    assert base >= -rho * v * v - tol
    assert base <= _ramjet(t0, rho, mach, q, 1.0, 1.0, 1.0) + tol


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(t0_st, rho_st, mach_st, area_st, q_st,
                          st.one_of(pi_st, st.just(float("nan"))), frac_st, frac_st),
                min_size=1, max_size=12))
def test_vectorised_equals_scalar_calls(rows):
    cols = [np.array(c) for c in zip(*rows)]
    t0, rho, mach, area, q, pi_d, eta_b, eta_n = cols
    p0 = rho * GAS_CONSTANT_AIR * t0
    vec = thrust_ramjet(t0, p0, rho, mach, area, q, inlet_recovery=pi_d,
                        combustion_efficiency=eta_b, nozzle_efficiency=eta_n)
    scal = [thrust_ramjet(*(float(c[i]) for c in (t0, p0, rho, mach, area, q)),
                          inlet_recovery=float(pi_d[i]), combustion_efficiency=float(eta_b[i]),
                          nozzle_efficiency=float(eta_n[i])) for i in range(len(rows))]
    np.testing.assert_allclose(vec, scal, rtol=1e-13, atol=0.0)
    v = speed_of(mach, t0)
    vec_e = thrust_energy(rho, v, area, eta_b, q)
    scal_e = [thrust_energy(float(rho[i]), float(v[i]), float(area[i]), float(eta_b[i]), float(q[i]))
              for i in range(len(rows))]
    np.testing.assert_allclose(vec_e, scal_e, rtol=1e-13, atol=0.0)
    np.testing.assert_allclose(mil_e_5008b_recovery(mach), [mil_e_5008b_recovery(float(m)) for m in mach], rtol=1e-15)
    np.testing.assert_allclose(brayton_efficiency(mach), [brayton_efficiency(float(m)) for m in mach], rtol=1e-15)


# ---------------------------------------------------------------------------------------------
def test_broadcasting_samples_by_speeds():
    # Reference: docs/architecture.md conventions ((n_samples, n_speeds) curves).
    n, m = 5, 7
    rng = np.random.default_rng(0)
    rho = rng.uniform(0.01, 0.03, (n, 1))
    t0 = rng.uniform(220.0, 250.0, (n, 1))
    q = rng.uniform(20.0, 50.0, (n, 1))
    pi_d = rng.uniform(0.9995, 1.0, (n, 1))
    mach = np.linspace(2.0, 10.0, m)[None, :]
    speed = np.linspace(500.0, 3000.0, m)[None, :]
    p0 = rho * GAS_CONSTANT_AIR * t0

    assert brayton_efficiency(mach).shape == (1, m)
    assert mil_e_5008b_recovery(mach).shape == (1, m)
    assert thrust_paper(brayton_efficiency(mach), rho * q, 1.0).shape == (n, m)
    t_e = thrust_energy(rho, speed, 0.02, brayton_efficiency(mach), q)
    t_r = thrust_ramjet(t0, p0, rho, mach, 0.02, q, inlet_recovery=pi_d)
    t_mil = thrust_ramjet(t0, p0, rho, mach, 0.02, q)
    assert t_e.shape == t_r.shape == t_mil.shape == (n, m)
    for i in range(n):
        for j in range(m):
            assert t_r[i, j] == pytest.approx(
                thrust_ramjet(t0[i, 0], p0[i, 0], rho[i, 0], mach[0, j], 0.02, q[i, 0], inlet_recovery=pi_d[i, 0]),
                rel=1e-13,
            )
    # NaN entries of an inlet_recovery array fall back to the schedule elementwise.
    pi_mixed = np.where(np.arange(m)[None, :] % 2 == 0, np.nan, 0.5)
    t_mixed = thrust_ramjet(t0, p0, rho, mach, 0.02, q, inlet_recovery=pi_mixed)
    t_half = thrust_ramjet(t0, p0, rho, mach, 0.02, q, inlet_recovery=0.5)
    even = np.arange(m) % 2 == 0
    np.testing.assert_array_equal(t_mixed[:, even], t_mil[:, even])
    np.testing.assert_array_equal(t_mixed[:, ~even], t_half[:, ~even])


def test_scalar_in_scalar_out_and_zero_flow():
    # Reference: convention of the module (scalar inputs give 0-d results); m_dot = 0 at v = 0.
    t = thrust_ramjet(T0_MLS30, P0_MLS30, RHO_MLS30, 6.0, 1.0, Q_MLS30, inlet_recovery=1.0)
    assert np.ndim(t) == 0 and isinstance(float(t), float)
    assert np.ndim(thrust_energy(0.02, 1000.0, 1.0, 0.9, 34.5)) == 0
    assert thrust_energy(0.02, 0.0, 1.0, 0.9, 34.5) == 0.0
    assert thrust_energy(0.02, 0.0, 1.0, 0.9, 0.0) == 0.0
    assert thrust_ramjet(T0_MLS30, P0_MLS30, RHO_MLS30, 0.0, 1.0, Q_MLS30) == 0.0


def test_out_of_domain_values_propagate_as_nan():
    # Reference: module convention (per-sample failures are status codes, not exceptions,
    # docs/architecture.md), so nan in or an impossible value must give nan out, never a number.
    mach = np.array([6.0, 6.0, np.nan, 6.0])
    t = thrust_ramjet(T0_MLS30, P0_MLS30, RHO_MLS30, mach, 1.0, Q_MLS30,
                      inlet_recovery=np.array([-1.0, 0.5, 0.5, 0.5]))
    assert np.isnan(t[0]) and np.isnan(t[2]) and np.isfinite(t[1]) and t[1] == t[3]
    assert np.isnan(thrust_ramjet(-5.0, P0_MLS30, RHO_MLS30, 6.0, 1.0, Q_MLS30))
    assert np.isnan(thrust_energy(0.02, np.nan, 1.0, 0.9, 34.5))
    assert np.isnan(thrust_energy(0.02, 1000.0, 1.0, np.nan, 34.5))
    assert np.isnan(brayton_efficiency(np.nan)) and np.isnan(mil_e_5008b_recovery(np.nan))


def test_ramjet_pressure_cancels_but_broadcasts():
    # Reference: (p0/pt4) = (T0/Tt0)^(g/(g-1)) / pi_d depends on M and pi_d only (ideal gas).
    p0 = np.array([[100.0], [P0_MLS30], [1e5], [np.nan]])
    t = thrust_ramjet(T0_MLS30, p0, RHO_MLS30, np.array([3.0, 6.0]), 1.0, Q_MLS30, inlet_recovery=0.9999)
    assert t.shape == (4, 2)
    np.testing.assert_array_equal(t[0], t[1])
    np.testing.assert_array_equal(t[0], t[2])
    assert np.all(np.isnan(t[3]))
