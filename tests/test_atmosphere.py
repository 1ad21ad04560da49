"""Tests of workbench.atmosphere against independent references.

References used (each test cites its own):
* AFGL-TR-86-0110 (Anderson et al. 1986) table 1 files in atmosphere_profiles/ (read here with
  numpy directly, not through the module);
* the project's physics notes (summarised in docs/physics.md) sections 1, 3, 8 and 10;
* U.S. Standard Atmosphere 1976 as tabulated by PDAS (atmosphere_profiles/us76_pdas_table_*.txt);
* the US76 defining equations (hydrostatic equation, layer lapse rates).

Where the data cannot meet a nominal tolerance (the AFGL us-standard levels at 32.5 and
37.5 km differ from US76 by ~3 % in p and rho, in the source report itself), the test pins
the measured deviation instead and says so.
"""

import pickle
from pathlib import Path

import numpy as np
import pytest

from workbench.atmosphere import (
    ATMOSPHERES,
    DEFAULT_ATMOSPHERE,
    PROFILES,
    AtmosphereState,
    get_atmosphere,
    ozone_energy_density,
)
from workbench.physics import constants

DATA = Path(__file__).resolve().parents[1] / "atmosphere_profiles"
FIELDS = (
    "altitude",
    "temperature",
    "pressure",
    "density",
    "number_density",
    "speed_of_sound",
    "ozone_number_density",
)
# AFGL-TR-86-0110 model 6 levels 32.5 and 37.5 km differ from US76 by ~3 % (see below).
AFGL_US_DEFECT_KM = (30.0, 40.0)


# ----------------------------------------------------------------------------- helpers
def afgl_table(profile):
    """Raw AFGL table 1 file -> dict of SI columns (independent of the module's reader)."""
    raw = np.loadtxt(DATA / f"afgl1986_{profile.replace('-', '_')}.csv", delimiter=",", skiprows=1)
    n = raw[:, 3] * 1e6  # cm^-3 -> m^-3 (SOURCES.md)
    return {
        "z_m": raw[:, 0] * 1e3,
        "pressure": raw[:, 1] * 100.0,  # mb -> Pa
        "temperature": raw[:, 2],
        "number_density": n,
        "ozone_number_density": n * raw[:, 5] * 1e-6,  # ppmv
        "density": n * 28.9644e-3 / 6.02214076e23,  # SOURCES.md formula, M_air US76, N_A SI
    }


def pdas_table(name):
    """PDAS US76 table, '#' header lines skipped; columns as documented in SOURCES.md."""
    raw = np.loadtxt(DATA / name, comments="#")
    return {
        "alt_m": raw[:, 0] * 1e3,
        "temperature": raw[:, 4],
        "pressure": raw[:, 5],
        "density": raw[:, 6],
        "speed_of_sound": raw[:, 7],
    }


def max_rel(a, b):
    return float(np.max(np.abs(np.asarray(a) / np.asarray(b) - 1.0)))


# ----------------------------------------------------------------------------- names, factory
def test_names_and_ranges():
    assert PROFILES == (
        "tropical",
        "midlatitude-summer",
        "midlatitude-winter",
        "subarctic-summer",
        "subarctic-winter",
        "us-standard",
    )
    assert ATMOSPHERES == PROFILES + ("us76",)
    assert DEFAULT_ATMOSPHERE == "us-standard"
    assert get_atmosphere() is get_atmosphere("us-standard")  # lru_cache
    for name in PROFILES:
        atm = get_atmosphere(name)
        assert atm.name == name
        assert atm.altitude_range_m == (0.0, 120e3)  # AFGL-TR-86-0110: 0-120 km
    assert get_atmosphere("us76").altitude_range_m == (0.0, 81e3)  # ambiance ends at 81.02 km


def test_unknown_name_suggests_nearest():
    with pytest.raises(ValueError, match="did you mean 'midlatitude-summer'"):
        get_atmosphere("midlatitude-sumer")
    with pytest.raises(ValueError, match="us76"):  # no close match: lists the valid names
        get_atmosphere("mars")


def test_pickle_returns_cached_instance():
    for name in ("tropical", "us76"):
        atm = get_atmosphere(name)
        assert pickle.loads(pickle.dumps(atm)) is atm


# ----------------------------------------------------------------------------- AFGL grid
@pytest.mark.parametrize("profile", PROFILES)
def test_grid_values_are_the_tabulated_values(profile):
    # Reference: the AFGL-TR-86-0110 table 1 file, converted as in SOURCES.md.
    tab = afgl_table(profile)
    st = get_atmosphere(profile).state(tab["z_m"])
    for key in ("temperature", "pressure", "density", "number_density", "ozone_number_density"):
        np.testing.assert_allclose(getattr(st, key), tab[key], rtol=1e-12, err_msg=key)
    np.testing.assert_allclose(
        st.speed_of_sound, np.sqrt(1.4 * 287.05 * tab["temperature"]), rtol=1e-12
    )
    np.testing.assert_array_equal(st.altitude, tab["z_m"])


@pytest.mark.parametrize("profile", PROFILES)
def test_mid_grid_values_lie_between_neighbours(profile):
    # Reference: AFGL table 1 neighbours; PCHIP is monotone on each interval (Fritsch-Carlson),
    # temperature is linear (midpoint = mean of neighbours).
    tab = afgl_table(profile)
    z = tab["z_m"]
    st = get_atmosphere(profile).state(0.5 * (z[1:] + z[:-1]))
    for key in ("pressure", "density", "number_density", "ozone_number_density"):
        lo = np.minimum(tab[key][1:], tab[key][:-1])
        hi = np.maximum(tab[key][1:], tab[key][:-1])
        value = getattr(st, key)
        assert np.all((value >= lo * (1 - 1e-12)) & (value <= hi * (1 + 1e-12))), key
        # and strictly inside where the neighbours differ (a real interpolation, not a step)
        differ = hi > lo * (1 + 1e-9)
        assert np.all((value[differ] > lo[differ]) & (value[differ] < hi[differ])), key
    np.testing.assert_allclose(
        st.temperature, 0.5 * (tab["temperature"][1:] + tab["temperature"][:-1]), rtol=1e-12
    )


@pytest.mark.parametrize("profile", PROFILES)
def test_pressure_and_density_decrease_monotonically(profile):
    # Reference: hydrostatic balance (p, rho strictly decreasing in every AFGL table); PCHIP
    # preserves the monotonicity of ln p and ln rho.
    st = get_atmosphere(profile).state(np.linspace(0.0, 120e3, 24_001))
    assert np.all(np.diff(st.pressure) < 0)
    assert np.all(np.diff(st.density) < 0)


# ------------------------------------------------------------------------- physics notes 1 and 3
# Physics notes section 1 table: (profile, z km, n_O3 [cm^-3], rho [kg/m^3]).
NOTES_SECTION1 = [
    ("tropical", 20, 2.77e12, 0.0953),
    ("tropical", 25, 4.54e12, 0.0405),
    ("tropical", 30, 3.54e12, 0.0183),
    ("tropical", 35, 1.74e12, 0.00860),
    ("tropical", 40, 6.53e11, 0.00419),
    ("midlatitude-summer", 20, 3.93e12, 0.0946),
    ("midlatitude-summer", 25, 4.28e12, 0.0429),
    ("midlatitude-summer", 30, 2.87e12, 0.0197),
    ("midlatitude-summer", 35, 1.72e12, 0.00927),
    ("midlatitude-summer", 40, 7.08e11, 0.00451),
    ("midlatitude-winter", 20, 5.25e12, 0.0870),
    ("midlatitude-winter", 25, 4.19e12, 0.0395),
    ("midlatitude-winter", 30, 2.26e12, 0.0178),
    ("midlatitude-winter", 35, 1.17e12, 0.00792),
    ("midlatitude-winter", 40, 5.20e11, 0.00363),
    ("subarctic-summer", 20, 3.99e12, 0.0913),
    ("subarctic-summer", 25, 3.98e12, 0.0425),
    ("subarctic-summer", 30, 2.36e12, 0.0199),
    ("subarctic-summer", 35, 1.49e12, 0.00932),
    ("subarctic-summer", 40, 6.58e11, 0.00452),
    ("subarctic-winter", 20, 6.28e12, 0.0816),
    ("subarctic-winter", 25, 3.64e12, 0.0372),
    ("subarctic-winter", 30, 1.85e12, 0.0165),
    ("subarctic-winter", 35, 9.51e11, 0.00737),
    ("subarctic-winter", 40, 4.09e11, 0.00333),
    ("us-standard", 20, 4.77e12, 0.0889),
    ("us-standard", 25, 4.27e12, 0.0401),
    ("us-standard", 30, 2.51e12, 0.0184),
    ("us-standard", 35, 1.38e12, 0.00847),
    ("us-standard", 40, 6.07e11, 0.00400),
]


@pytest.mark.parametrize("profile,z_km,n_o3_cm3,rho", NOTES_SECTION1)
def test_notes_section1_ozone_and_density(profile, z_km, n_o3_cm3, rho):
    # Reference: physics notes section 1 table (AFGL 1986; n_O3 in cm^-3 -> x 1e6 for m^-3).
    st = get_atmosphere(profile).state(z_km * 1e3)
    assert st.ozone_number_density == pytest.approx(n_o3_cm3 * 1e6, rel=1e-2)
    assert st.density == pytest.approx(rho, rel=1e-2)


# Physics notes section 3 table: e [J/m^3] and q [J/kg] at 20, 25, 30, 35, 40 km.
NOTES_SECTION3 = {
    "tropical": ([0.657, 1.076, 0.839, 0.411, 0.155], [6.9, 26.6, 45.8, 47.8, 36.9]),
    "midlatitude-summer": ([0.932, 1.014, 0.679, 0.406, 0.168], [9.9, 23.6, 34.5, 43.8, 37.2]),
    "midlatitude-winter": ([1.243, 0.993, 0.535, 0.277, 0.123], [14.3, 25.1, 30.1, 35.0, 34.0]),
    "subarctic-summer": ([0.945, 0.942, 0.558, 0.354, 0.156], [10.3, 22.2, 28.1, 37.9, 34.5]),
    "subarctic-winter": ([1.488, 0.862, 0.438, 0.225, 0.097], [18.2, 23.2, 26.6, 30.5, 29.1]),
    "us-standard": ([1.130, 1.011, 0.594, 0.327, 0.144], [12.7, 25.2, 32.3, 38.6, 36.0]),
}


def test_notes_section3_us_standard_30km():
    # Reference: physics notes section 3, US Standard 30 km: e = 0.594 J/m^3, q = 32.3 J/kg.
    st = get_atmosphere("us-standard").state(30e3)
    e = ozone_energy_density(st.ozone_number_density)
    assert e == pytest.approx(0.594, rel=2e-3)
    assert e / st.density == pytest.approx(32.3, rel=2e-3)


@pytest.mark.parametrize("profile", PROFILES)
def test_notes_section3_energy_table(profile):
    # Reference: physics notes section 3 table (30 km column: 0.839, 0.679, 0.535, 0.558, 0.438,
    # 0.594 J/m^3), all five altitudes; e and q = e / rho within 1 % (table rounding).
    e_ref, q_ref = NOTES_SECTION3[profile]
    st = get_atmosphere(profile).state(np.array([20.0, 25.0, 30.0, 35.0, 40.0]) * 1e3)
    e = ozone_energy_density(st.ozone_number_density)
    np.testing.assert_allclose(e, e_ref, rtol=1e-2)
    np.testing.assert_allclose(e / st.density, q_ref, rtol=1e-2)


def test_ozone_energy_density_formula():
    # Reference: physics notes section 2 / NIST-JANAF: 142.67 kJ/mol -> 2.369e-19 J per molecule.
    assert ozone_energy_density(1e19) == pytest.approx(2.369, rel=1e-3)
    n = np.array([[1e18, 2e18], [0.0, 5e17]])
    e = ozone_energy_density(n)
    assert e.shape == (2, 2)
    np.testing.assert_allclose(e, n * 142.67e3 / 6.02214076e23, rtol=1e-14)
    assert constants.OZONE_REACTION_ENTHALPY == 142.67e3


# ----------------------------------------------------------------------------- US76
def test_us76_matches_pdas_2km_table():
    # Reference: US Standard Atmosphere 1976, PDAS 2 km table (4 significant digits), 0-80 km.
    # Measured worst: T 0.025 %, p 0.046 %, rho 0.063 %, a 0.017 %.
    tab = pdas_table("us76_pdas_table_2km_si.txt")
    rows = (tab["alt_m"] >= 0) & (tab["alt_m"] <= 80e3)
    assert rows.sum() == 41
    st = get_atmosphere("us76").state(tab["alt_m"][rows])
    np.testing.assert_allclose(st.temperature, tab["temperature"][rows], rtol=1e-3)
    np.testing.assert_allclose(st.speed_of_sound, tab["speed_of_sound"][rows], rtol=1e-3)
    np.testing.assert_allclose(st.pressure, tab["pressure"][rows], rtol=2e-3)
    np.testing.assert_allclose(st.density, tab["density"][rows], rtol=2e-3)


def test_us76_matches_pdas_0p5km_table():
    # Reference: PDAS 0.5 km table, 0-20 km; p printed to 1 Pa, rho to 0.001 kg/m^3, T and a to
    # 0.1 (so absolute tolerances of about one printed unit).
    tab = pdas_table("us76_pdas_table_0p5km_si.txt")
    rows = tab["alt_m"] >= 0
    st = get_atmosphere("us76").state(tab["alt_m"][rows])
    np.testing.assert_allclose(st.temperature, tab["temperature"][rows], atol=0.06)
    np.testing.assert_allclose(st.speed_of_sound, tab["speed_of_sound"][rows], atol=0.06)
    np.testing.assert_allclose(st.pressure, tab["pressure"][rows], atol=1.1)
    np.testing.assert_allclose(st.density, tab["density"][rows], atol=6e-4)


def test_us76_state_consistent_with_ambiance_and_ideal_gas():
    # Reference: ambiance's own density / number_density and US76 rho = p / (R T), R = 287.05.
    import ambiance

    h = np.linspace(0.0, 81e3, 163)
    amb = ambiance.Atmosphere(h)
    st = get_atmosphere("us76").state(h)
    np.testing.assert_allclose(st.density, amb.density, rtol=1e-12)
    np.testing.assert_allclose(st.number_density, amb.number_density, rtol=1e-12)
    np.testing.assert_allclose(st.pressure, st.density * 287.05 * st.temperature, rtol=2e-5)
    # ozone: the AFGL us-standard profile (AFGL model 6 = US76)
    np.testing.assert_allclose(
        st.ozone_number_density,
        get_atmosphere("us-standard").state(h).ozone_number_density,
        rtol=1e-14,
    )


def _afgl_vs_pdas():
    tab = pdas_table("us76_pdas_table_2km_si.txt")
    rows = (tab["alt_m"] >= 0) & (tab["alt_m"] <= 86e3)
    st = get_atmosphere("us-standard").state(tab["alt_m"][rows])
    return tab["alt_m"][rows], {
        key: np.abs(getattr(st, key) / tab[key][rows] - 1)
        for key in ("temperature", "pressure", "density")
    }


def test_afgl_us_standard_matches_pdas_table():
    # Reference: PDAS US76 2 km table, 0-86 km (AFGL model 6 is US76).
    # Measured worst (all rows): T 0.86 % (86 km), p 2.79 % and rho 2.95 % (32 km).
    # Outside 32-38 km: T 0.86 %, p 0.50 %, rho 0.57 % -> the 1.5 % holds there.
    # 32-38 km: the AFGL table itself is off at its 32.5 and 37.5 km levels (see the next test).
    alt, dev = _afgl_vs_pdas()
    ok = (alt < AFGL_US_DEFECT_KM[0] * 1e3) | (alt > AFGL_US_DEFECT_KM[1] * 1e3)
    assert np.all(dev["temperature"] < 0.015)
    for key in ("pressure", "density"):
        assert np.all(dev[key][ok] < 0.015), key
        assert np.all(dev[key][~ok] < 0.031), key


def test_afgl_us_standard_levels_32p5_37p5_differ_from_us76():
    # Reference: ambiance US76. AFGL-TR-86-0110 model 6 prints p = 8.010 mb (US76: 8.258 mb) at
    # 32.5 km and 4.150 mb (US76: 4.041 mb) at 37.5 km; the same numbers are in other
    # transcriptions of the AFGL/LBLRTM "U.S. Standard" model, so this is the source data, not a
    # file error. Every other level 0-80 km agrees with US76 within 0.6 %.
    import ambiance

    tab = afgl_table("us-standard")
    levels = tab["z_m"] <= 80e3
    amb = ambiance.Atmosphere(tab["z_m"][levels])
    dev = tab["pressure"][levels] / amb.pressure - 1
    odd = np.isin(tab["z_m"][levels], [32.5e3, 37.5e3])
    np.testing.assert_allclose(dev[odd], [-0.030, 0.027], atol=2e-3)
    assert np.all(np.abs(dev[~odd]) < 6e-3)





def _us76_vs_afgl_density():
    # 0-80 km every 0.5 km
    h = np.arange(0, 161) * 500.0
    ratio = get_atmosphere("us-standard").state(h).density / get_atmosphere("us76").state(h).density
    return h, np.abs(ratio - 1)


def test_us76_vs_afgl_density_fine_grid():
    # Reference: ambiance US76 vs AFGL model 6 (= US76), every 0.5 km, 0-80 km.
    # Measured worst: 0.61 % at 51.5 km outside 30-40 km (0.32 % below 50 km); 3.11 % at
    # 32.5 km inside 30-40 km, caused by the AFGL 32.5/37.5 km levels (previous tests), not by
    # the interpolation across the 5 km levels above 50 km.
    h, dev = _us76_vs_afgl_density()
    inside = (h > AFGL_US_DEFECT_KM[0] * 1e3) & (h < AFGL_US_DEFECT_KM[1] * 1e3)
    assert np.all(dev[~inside] < 0.01)
    assert np.all(dev[inside] < 0.032)
    assert np.all(dev[h <= 30e3] < 0.004)





# ----------------------------------------------------------------------------- ideal gas
@pytest.mark.parametrize("profile", PROFILES)
def test_ideal_gas_law(profile):
    # Reference: ideal gas p = rho R T, R = 287.05 J/(kg K) (US76). At the AFGL levels it holds
    # within 0.12 % (SOURCES.md: 0.15 %); between levels the log-PCHIP p, rho and the linear T
    # are interpolated independently: worst 0.45 % on 0-75 km (subarctic winter, 52.3 km) and
    # 0.66 % on 75-80 km (subarctic summer, 78.3 km; midlatitude summer 0.61 %).
    atm = get_atmosphere(profile)
    z = afgl_table(profile)["z_m"]
    for h, tol in ((z[z <= 80e3], 2e-3), (np.arange(0, 751) * 100.0, 5e-3),
                   (np.arange(750, 801) * 100.0, 7e-3)):
        st = atm.state(h)
        ratio = st.pressure / (st.density * 287.05 * st.temperature)
        assert np.all(np.abs(ratio - 1) < tol), (profile, h[np.argmax(np.abs(ratio - 1))])





# ----------------------------------------------------------------------------- derivatives
@pytest.mark.parametrize("name", ATMOSPHERES)
def test_dlnrho_dh_equals_finite_difference(name):
    # Reference: central difference of ln(state().density) with a 0.1 m step (second method);
    # measured agreement <= 5e-6 relative (the PCHIP second derivative jumps at the levels).
    atm = get_atmosphere(name)
    top = atm.altitude_range_m[1]
    rng = np.random.default_rng(0)
    h = np.concatenate([rng.uniform(1.0, top - 1.0, 500), np.arange(1e3, top - 1.0, 2.5e3)])
    d = 0.1
    fd = (np.log(atm.state(h + d).density) - np.log(atm.state(h - d).density)) / (2 * d)
    np.testing.assert_allclose(atm.dlnrho_dh(h), fd, rtol=1e-5)


@pytest.mark.parametrize("name", ATMOSPHERES)
def test_dln_ozone_dh_equals_finite_difference(name):
    # Reference: central difference of ln(state().ozone_number_density), 0.1 m step.
    atm = get_atmosphere(name)
    top = atm.altitude_range_m[1]
    h = np.random.default_rng(1).uniform(1.0, top - 1.0, 500)
    d = 0.1
    st_p, st_m = atm.state(h + d), atm.state(h - d)
    fd = (np.log(st_p.ozone_number_density) - np.log(st_m.ozone_number_density)) / (2 * d)
    np.testing.assert_allclose(atm.dln_ozone_dh(h), fd, rtol=1e-5, atol=1e-12)


def test_scale_heights_at_30km_midlatitude_summer():
    # Reference: physics notes section 8 (AFGL MLS, 30 km): H_rho = 6.55 km, H_O3 = 10.8 km,
    # d ln(vmr)/dh = +6.0e-5 1/m.
    atm = get_atmosphere("midlatitude-summer")
    dlnrho = atm.dlnrho_dh(30e3)
    dlno3 = atm.dln_ozone_dh(30e3)
    assert dlnrho == pytest.approx(-1 / 6.55e3, rel=5e-2)
    assert dlnrho == pytest.approx(-1 / 6.5e3, rel=5e-2)
    assert dlno3 == pytest.approx(-1 / 10.8e3, rel=5e-2)
    assert dlno3 - dlnrho == pytest.approx(6.0e-5, rel=5e-2)  # rho proportional to n


@pytest.mark.parametrize("profile", PROFILES)
def test_dT_dh_is_the_segment_slope(profile):
    # Reference: AFGL table 1 temperatures; slope of the segment containing h.
    tab = afgl_table(profile)
    z, t = tab["z_m"], tab["temperature"]
    mid = 0.5 * (z[1:] + z[:-1])
    slope = np.diff(t) / np.diff(z)
    atm = get_atmosphere(profile)
    np.testing.assert_allclose(atm.dT_dh(mid), slope, rtol=1e-12)
    np.testing.assert_allclose(atm.dT_dh(z[:-1]), slope, rtol=1e-12)  # at a level: segment above
    assert atm.dT_dh(120e3) == pytest.approx(slope[-1])


def test_dT_dh_us_standard_troposphere_lapse_rate():
    # Reference: US Standard Atmosphere 1976 troposphere lapse rate -6.5 K/km (AFGL model 6 and
    # us76; for us76 in geometric altitude dT/dh = -6.5e-3 (r0 / (r0 + h))^2, r0 = 6356.766 km).
    # AFGL temperatures are printed to 0.1 K, so a 1 km segment slope is good to ~1.5 %
    # (9-10 km: 229.7 -> 223.3 K gives -6.4 K/km).
    h = np.array([500.0, 2500.0, 5000.0, 9500.0])
    np.testing.assert_allclose(get_atmosphere("us-standard").dT_dh(h), -6.5e-3, rtol=1.6e-2)
    r0 = 6_356_766.0
    np.testing.assert_allclose(
        get_atmosphere("us76").dT_dh(h), -6.5e-3 * (r0 / (r0 + h)) ** 2, rtol=1e-6
    )
    # stratosphere 20-32 km geopotential: +1.0 K/km
    h = np.array([22e3, 28e3])
    np.testing.assert_allclose(
        get_atmosphere("us76").dT_dh(h), 1.0e-3 * (r0 / (r0 + h)) ** 2, rtol=1e-6
    )


def test_us76_dlnrho_dh_hydrostatic():
    # Reference: US76 hydrostatic equation + ideal gas in geometric altitude:
    # d ln rho / dh = -(g0 / (R T)) (r0 / (r0 + h))^2 - (1 / T) dT/dh,
    # g0 = 9.80665 m/s^2, R = 287.05287 J/(kg K) (ambiance's US76 value), r0 = 6356.766 km.
    atm = get_atmosphere("us76")
    h = np.array([1e3, 5e3, 15e3, 25e3, 30e3, 40e3, 60e3, 75e3])
    t = atm.state(h).temperature
    r0 = 6_356_766.0
    expected = -(9.80665 / (287.05287 * t)) * (r0 / (r0 + h)) ** 2 - atm.dT_dh(h) / t
    np.testing.assert_allclose(atm.dlnrho_dh(h), expected, rtol=1e-6)


# ----------------------------------------------------------------------------- errors
@pytest.mark.parametrize("name", ATMOSPHERES)
def test_out_of_range_altitude_raises(name):
    atm = get_atmosphere(name)
    top_km = atm.altitude_range_m[1] / 1e3
    bad = np.array([-1e3, 10e3, 20e3, (top_km + 10) * 1e3])
    for method in (atm.state, atm.dlnrho_dh, atm.dln_ozone_dh, atm.dT_dh):
        with pytest.raises(ValueError, match=f"0-{top_km:g} km") as info:
            method(bad)
        message = str(info.value)
        assert repr(name) in message
        assert "2 of 4 values" in message
        assert "min -1 km" in message


def test_non_finite_altitude_raises():
    atm = get_atmosphere("us-standard")
    with pytest.raises(ValueError, match="1 of 3 values.*1 non-finite"):
        atm.state([1e3, np.nan, 2e3])
    with pytest.raises(ValueError, match="non-finite"):
        atm.dlnrho_dh(np.inf)


def test_range_edges_are_valid():
    for name in ATMOSPHERES:
        atm = get_atmosphere(name)
        st = atm.state(np.array(atm.altitude_range_m))
        for key in FIELDS:
            assert np.all(np.isfinite(getattr(st, key))), (name, key)


# ----------------------------------------------------------------------------- shapes
@pytest.mark.parametrize("name", ["us-standard", "us76"])
def test_scalar_input_gives_0d_arrays(name):
    atm = get_atmosphere(name)
    st = atm.state(30e3)
    assert isinstance(st, AtmosphereState)
    for key in FIELDS:
        value = getattr(st, key)
        assert isinstance(value, np.ndarray) and value.shape == (), key
    for method in (atm.dlnrho_dh, atm.dln_ozone_dh, atm.dT_dh):
        value = method(30e3)
        assert isinstance(value, np.ndarray) and value.shape == ()


@pytest.mark.parametrize("name", ["tropical", "us76"])
def test_2d_input_keeps_shape_and_values(name):
    atm = get_atmosphere(name)
    h = np.linspace(0.0, 80e3, 12).reshape(3, 4)
    st2, st1 = atm.state(h), atm.state(h.ravel())
    for key in FIELDS:
        assert getattr(st2, key).shape == (3, 4), key
        np.testing.assert_array_equal(getattr(st2, key).ravel(), getattr(st1, key))
    for method in (atm.dlnrho_dh, atm.dln_ozone_dh, atm.dT_dh):
        assert method(h).shape == (3, 4)
        np.testing.assert_array_equal(method(h).ravel(), method(h.ravel()))
    assert atm.state(np.empty((0, 2))).density.shape == (0, 2)
    assert atm.dlnrho_dh(np.empty(0)).shape == (0,)


def test_state_is_frozen_and_input_not_aliased():
    h = np.array([10e3, 20e3])
    st = get_atmosphere().state(h)
    with pytest.raises(AttributeError):
        st.density = None
    h[0] = 99e3
    assert st.altitude[0] == 10e3


def test_profile_tables_hold_scipys_pchip_of_the_logs():
    """Reference: ``scipy.interpolate.PchipInterpolator`` (its ``c``) of ln p, ln rho, ln n
    and ln n_O3 of every AFGL profile, recomputed here from the CSV tables."""
    from scipy.interpolate import PchipInterpolator

    for name in PROFILES:
        raw = np.loadtxt(DATA / f"afgl1986_{name.replace('-', '_')}.csv", delimiter=",",
                         skiprows=1)
        n = raw[:, 3] * 1e6
        logs = np.log(np.column_stack([raw[:, 1] * 100.0,
                                       n * constants.MOLAR_MASS_AIR / constants.AVOGADRO, n,
                                       n * raw[:, 5] * 1e-6]))
        ref = PchipInterpolator(raw[:, 0] * 1e3, logs, axis=0).c.transpose(2, 0, 1)
        assert np.array_equal(get_atmosphere(name).table.coefficients, ref), name
