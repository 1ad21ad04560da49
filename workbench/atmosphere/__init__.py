"""Atmosphere state for arrays of altitudes: AFGL 1986 profiles, US76 (ambiance), ozone energy.

Data
----
* **AFGL 1986** (Anderson, Clough, Kneizys, Chetwynd, Shettle, *AFGL Atmospheric Constituent
  Profiles (0-120 km)*, AFGL-TR-86-0110, 1986, tables 1a-f): six model atmospheres
  (``"tropical"``, ``"midlatitude-summer"``, ``"midlatitude-winter"``, ``"subarctic-summer"``,
  ``"subarctic-winter"``, ``"us-standard"``) on 50 geometric-altitude levels from 0 to 120 km
  (1 km steps to 25 km, 2.5 km steps to 50 km, 5 km steps to 120 km). The files are in the
  top-level ``atmosphere_profiles/`` folder (installed as the package
  ``workbench.atmosphere_profiles``; provenance in its ``SOURCES.md``). Columns used:
  ``z`` [km], ``p`` [mb], ``t`` [K], ``n`` [cm^-3] and ``O3`` [ppmv]. Model 6 (``"us-standard"``)
  is the U.S. Standard Atmosphere 1976 with the AFGL ozone profile.
* **US76** (``"us76"``): *U.S. Standard Atmosphere, 1976* (NOAA/NASA/USAF, NOAA-S/T 76-1562),
  evaluated analytically by the ``ambiance`` package (vectorised; geometric altitude 0-81 km
  here, ``ambiance`` itself stops at 81.02 km). US76 has no ozone, so its ozone number density is
  the AFGL ``"us-standard"`` profile (which is the same atmosphere).

Conversion to SI (per AFGL level, exact):

    p [Pa]        = 100 * p [mb]
    n [m^-3]      = 1e6 * n [cm^-3]
    n_O3 [m^-3]   = n [m^-3] * O3 [ppmv] * 1e-6
    rho [kg/m^3]  = n [m^-3] * M_air / N_A          (M_air = 28.9644 g/mol, US76; N_A SI 2019)
    a [m/s]       = sqrt(gamma * R * T)             (gamma = 1.4, R = 287.05 J/(kg K), US76)

The constants come from :mod:`workbench.physics.constants`.

Interpolation
-------------
Between the AFGL levels, pressure, density, air number density and ozone number density are
interpolated in **log space** with a monotone cubic Hermite (PCHIP, Fritsch-Carlson;
:class:`scipy.interpolate.PchipInterpolator`): ``x(h) = exp(P[ln x](h))``. These quantities fall
nearly exponentially with altitude, so ln x is close to linear and the interpolant is accurate
even across the coarse 5 km levels above 50 km; PCHIP never overshoots (no spurious ozone
maxima between levels) and, unlike linear interpolation of ln rho, it is C^1, so the density
gradient ``d ln(rho)/dh`` - the "second spring" of the phugoid and the source of the
altitude dependence of thrust and drag in the trajectory damping (physics notes section 8) - is
continuous instead of jumping at every level. Temperature is interpolated **linearly** (the
AFGL/US76 temperature profiles are piecewise linear in altitude), so ``dT/dh`` is the piecewise
constant slope of that polyline.

Derivatives are analytic derivatives of the interpolants (``PchipInterpolator.derivative()``);
for ``"us76"`` they are central differences of ``ambiance`` with a 1 m step (see
:meth:`_US76Atmosphere.dlnrho_dh`).

Known limitations (measured in ``tests/test_atmosphere.py``)
-------------------------------------------------------------
* The AFGL model 6 ("us-standard") levels at 32.5 and 37.5 km are not the US76 values:
  p = 8.010 mb vs 8.258 mb (-3.0 %) and 4.150 mb vs 4.041 mb (+2.7 %), n likewise (T off by
  0.4-0.5 K). The same numbers appear in other transcriptions of the AFGL/LBLRTM model, so they
  are in the source data. Consequence: "us-standard" and "us76" densities differ by up to
  3.1 % between 30 and 40 km (<= 0.61 % everywhere else from 0 to 80 km).
* p = rho R T holds within 0.12 % at the AFGL levels; because p, rho (log-PCHIP) and T (linear)
  are interpolated independently it holds within 0.45 % between levels below 75 km and within
  0.66 % between the 75 and 80 km levels.
* ``"us76"`` is slower than the AFGL profiles (``ambiance`` re-evaluates its layer lookup for
  every property): about 0.5 s per 1e6 altitudes for ``state`` and twice that for the
  central-difference derivatives, against about 0.16 s for an AFGL ``state``.

Units
-----
Everything is SI: altitude in metres (geometric), T in K, p in Pa, rho in kg/m^3, number
densities in m^-3, speeds in m/s, derivatives per metre, energy density in J/m^3. Any array
shape is accepted and preserved; nothing loops over altitudes in Python.

Examples
--------
>>> from workbench.atmosphere import get_atmosphere, ozone_energy_density
>>> st = get_atmosphere("us-standard").state(30e3)
>>> round(float(st.density), 4), round(float(ozone_energy_density(st.ozone_number_density)), 3)
(0.0184, 0.594)
"""

from __future__ import annotations

import difflib
import functools
import importlib.resources
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import PchipInterpolator

from workbench.physics import constants

__all__ = [
    "PROFILES",
    "ATMOSPHERES",
    "DEFAULT_ATMOSPHERE",
    "AtmosphereState",
    "get_atmosphere",
    "ozone_energy_density",
]

#: The six AFGL 1986 model atmospheres (AFGL-TR-86-0110, models 1-6).
PROFILES = (
    "tropical",
    "midlatitude-summer",
    "midlatitude-winter",
    "subarctic-summer",
    "subarctic-winter",
    "us-standard",
)

#: Every atmosphere name accepted by :func:`get_atmosphere`.
ATMOSPHERES = PROFILES + ("us76",)

#: The atmosphere used when none is given.
DEFAULT_ATMOSPHERE = "us-standard"

_DATA_PACKAGE = "workbench.atmosphere_profiles"
_US76_TOP_M = 81e3  # ambiance's US76 implementation ends at 81.020 km geometric
_US76_DIFF_STEP_M = 1.0  # central-difference step for the us76 derivatives


# --------------------------------------------------------------------------------------------
# state container and ozone energy
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AtmosphereState:
    """Thermodynamic state and ozone at an array of altitudes (all arrays of the input's shape).

    Attributes
    ----------
    altitude : numpy.ndarray
        Geometric altitude h [m].
    temperature : numpy.ndarray
        Temperature T [K].
    pressure : numpy.ndarray
        Pressure p [Pa].
    density : numpy.ndarray
        Air mass density rho [kg/m^3]; AFGL: rho = n M_air / N_A (AFGL-TR-86-0110),
        US76: rho = p / (R T) (US Standard Atmosphere 1976, via ``ambiance``).
    number_density : numpy.ndarray
        Air number density n [m^-3].
    speed_of_sound : numpy.ndarray
        a = sqrt(gamma R T) [m/s], gamma = 1.4, R = 287.05 J/(kg K) (US76).
    ozone_number_density : numpy.ndarray
        n_O3 = n * vmr_O3 [m^-3] (AFGL-TR-86-0110; the ``"us-standard"`` profile for ``"us76"``).
    """

    altitude: np.ndarray
    temperature: np.ndarray
    pressure: np.ndarray
    density: np.ndarray
    number_density: np.ndarray
    speed_of_sound: np.ndarray
    ozone_number_density: np.ndarray


def ozone_energy_density(n_o3):
    """Chemical energy of ozone per unit volume of air, released by O3 -> 3/2 O2.

    ``e = n_O3 * dH / N_A`` [J/m^3], with dH = -Delta_f H(O3, g, 298.15 K) = 142.67 kJ/mol
    (NIST-JANAF 4th ed., Chase 1998; physics notes section 2) and N_A = 6.02214076e23 mol^-1
    (SI 2019), i.e. 2.369e-19 J per molecule. Example (physics notes section 3): AFGL
    US Standard at 30 km, n_O3 = 2.51e18 m^-3 -> e = 0.594 J/m^3.

    Parameters
    ----------
    n_o3 : array_like
        Ozone number density [m^-3], any shape.

    Returns
    -------
    numpy.ndarray
        Energy density e [J/m^3], same shape as ``n_o3``.
    """
    return np.asarray(n_o3, dtype=float) * (constants.OZONE_REACTION_ENTHALPY / constants.AVOGADRO)


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def _speed_of_sound(temperature):
    """a = sqrt(gamma R T) [m/s] (calorically perfect air, gamma = 1.4, R = 287.05; US76)."""
    return np.sqrt(constants.GAMMA * constants.GAS_CONSTANT_AIR * temperature)


def _read_profile_text(filename: str) -> str:
    """Text of a data file in ``atmosphere_profiles/``.

    First the installed package ``workbench.atmosphere_profiles`` (pyproject maps it to the
    top-level folder), then the source tree ``<repo>/atmosphere_profiles``.
    """
    try:
        resource = importlib.resources.files(_DATA_PACKAGE).joinpath(filename)
        if resource.is_file():
            return resource.read_text(encoding="utf-8")
    except (ModuleNotFoundError, TypeError, FileNotFoundError):
        pass
    path = Path(__file__).resolve().parents[2] / "atmosphere_profiles" / filename
    if not path.is_file():
        raise FileNotFoundError(
            f"atmosphere data file {filename!r} not found in package {_DATA_PACKAGE!r} "
            f"nor at {path}"
        )
    return path.read_text(encoding="utf-8")


def _profile_filename(name: str) -> str:
    """``"midlatitude-summer"`` -> ``"afgl1986_midlatitude_summer.csv"``."""
    return "afgl1986_" + name.replace("-", "_") + ".csv"


class _Atmosphere:
    """Common part: name, valid range, altitude validation and pickling through the cache."""

    name: str
    altitude_range_m: tuple[float, float]

    def __repr__(self) -> str:
        lo, hi = self.altitude_range_m
        return f"<atmosphere {self.name!r}, {lo / 1e3:g}-{hi / 1e3:g} km>"

    def __reduce__(self):
        # Unpickle (e.g. on a dask worker) through the cached factory: one copy per process.
        return (get_atmosphere, (self.name,))

    def _altitudes(self, h_m) -> np.ndarray:
        """Float copy of ``h_m``; ValueError if any value is outside the range or non-finite."""
        h = np.array(h_m, dtype=float)
        lo, hi = self.altitude_range_m
        bad = ~((h >= lo) & (h <= hi))  # NaN compares False -> counted as bad
        if bad.any():
            n_bad = int(np.count_nonzero(bad))
            finite = h[np.isfinite(h)]
            details = []
            if finite.size:
                details.append(f"min {finite.min() / 1e3:g} km, max {finite.max() / 1e3:g} km")
            n_nonfinite = h.size - finite.size
            if n_nonfinite:
                details.append(f"{n_nonfinite} non-finite")
            raise ValueError(
                f"atmosphere {self.name!r}: altitude must be within "
                f"{lo / 1e3:g}-{hi / 1e3:g} km; {n_bad} of {h.size} values are outside "
                f"({', '.join(details)}). Altitudes are geometric, in metres."
            )
        return h


# --------------------------------------------------------------------------------------------
# AFGL 1986 profiles
# --------------------------------------------------------------------------------------------
class _AfglAtmosphere(_Atmosphere):
    """One AFGL 1986 model atmosphere, interpolated (see the module docstring).

    Parameters
    ----------
    name : str
        One of :data:`PROFILES`.
    """

    def __init__(self, name: str):
        table = np.loadtxt(
            io.StringIO(_read_profile_text(_profile_filename(name))), delimiter=",", skiprows=1
        )
        # AFGL-TR-86-0110 table 1 columns: z [km], p [mb], t [K], n [cm^-3], H2O, O3 [ppmv], ...
        z_m = table[:, 0] * 1e3
        pressure = table[:, 1] * 100.0  # mb -> Pa
        temperature = table[:, 2]
        number_density = table[:, 3] * 1e6  # cm^-3 -> m^-3
        ozone = number_density * table[:, 5] * 1e-6  # ppmv -> number density
        density = number_density * constants.MOLAR_MASS_AIR / constants.AVOGADRO

        self.name = name
        self.altitude_range_m = (float(z_m[0]), float(z_m[-1]))
        self._z_m = z_m
        self._temperature = temperature
        self._dT_dh_segments = np.diff(temperature) / np.diff(z_m)
        # one PCHIP for the four log quantities, rows: ln p, ln rho, ln n, ln n_O3
        log_values = np.log(np.vstack([pressure, density, number_density, ozone]))
        self._log_pchip = PchipInterpolator(z_m, log_values, axis=1, extrapolate=False)
        self._dlnrho = PchipInterpolator(z_m, log_values[1], extrapolate=False).derivative()
        self._ozone_log_pchip = PchipInterpolator(z_m, log_values[3], extrapolate=False)
        self._dlnozone = self._ozone_log_pchip.derivative()

    # ---- private, unvalidated evaluators on flat float arrays --------------------------------
    def _ozone(self, h: np.ndarray) -> np.ndarray:
        return np.exp(self._ozone_log_pchip(h))

    def _dln_ozone(self, h: np.ndarray) -> np.ndarray:
        return self._dlnozone(h)

    # ---- public ------------------------------------------------------------------------------
    def state(self, h_m) -> AtmosphereState:
        """Atmosphere state at geometric altitudes ``h_m``.

        Between AFGL levels z_i (AFGL-TR-86-0110 table 1, converted to SI as in the module
        docstring):

            x(h) = exp(P_x(h)),  P_x = PCHIP of ln x_i vs z_i,  x in {p [Pa], rho [kg/m^3],
                                                                   n [m^-3], n_O3 [m^-3]}
            T(h) = T_i + (T_{i+1} - T_i) (h - z_i) / (z_{i+1} - z_i)   [K]
            a(h) = sqrt(gamma R T(h))                                   [m/s]

        At the levels the tabulated values are returned exactly (to float rounding).

        Parameters
        ----------
        h_m : array_like
            Geometric altitude [m], any shape, within :attr:`altitude_range_m`.

        Returns
        -------
        AtmosphereState
            Arrays of ``h_m``'s shape (0-d for a scalar).

        Raises
        ------
        ValueError
            If any altitude is outside the range or not finite.
        """
        h = self._altitudes(h_m)
        flat = h.reshape(-1)
        logs = self._log_pchip(flat)  # shape (4, N)
        np.exp(logs, out=logs)
        temperature = np.interp(flat, self._z_m, self._temperature)
        shape = h.shape
        return AtmosphereState(
            altitude=h,
            temperature=temperature.reshape(shape),
            pressure=logs[0].reshape(shape),
            density=logs[1].reshape(shape),
            number_density=logs[2].reshape(shape),
            speed_of_sound=_speed_of_sound(temperature).reshape(shape),
            ozone_number_density=logs[3].reshape(shape),
        )

    def dlnrho_dh(self, h_m) -> np.ndarray:
        """Logarithmic density gradient d ln(rho)/dh = -1/H_rho [1/m].

        Analytic derivative of the log-density PCHIP, dP_lnrho/dh (continuous, piecewise
        quadratic); source data AFGL-TR-86-0110. Example (physics notes section 8): AFGL
        midlatitude summer at 30 km, H_rho = 6.55 km.

        Parameters
        ----------
        h_m : array_like
            Geometric altitude [m], any shape.

        Returns
        -------
        numpy.ndarray
            d ln(rho)/dh [1/m], shape of ``h_m``.
        """
        h = self._altitudes(h_m)
        return self._dlnrho(h.reshape(-1)).reshape(h.shape)

    def dln_ozone_dh(self, h_m) -> np.ndarray:
        """Logarithmic ozone number-density gradient d ln(n_O3)/dh [1/m].

        Analytic derivative of the PCHIP of ln n_O3 (AFGL-TR-86-0110). Example (physics notes
        section 8): midlatitude summer at 30 km, H_O3 = 10.8 km.

        Parameters
        ----------
        h_m : array_like
            Geometric altitude [m], any shape.

        Returns
        -------
        numpy.ndarray
            d ln(n_O3)/dh [1/m], shape of ``h_m``.
        """
        h = self._altitudes(h_m)
        return self._dln_ozone(h.reshape(-1)).reshape(h.shape)

    def dT_dh(self, h_m) -> np.ndarray:
        """Temperature lapse dT/dh [K/m] of the linear temperature interpolant.

        dT/dh = (T_{i+1} - T_i) / (z_{i+1} - z_i) on z_i <= h < z_{i+1} (AFGL-TR-86-0110 levels);
        at a level the slope of the segment above it is returned (of the last segment at the top).

        Parameters
        ----------
        h_m : array_like
            Geometric altitude [m], any shape.

        Returns
        -------
        numpy.ndarray
            dT/dh [K/m], shape of ``h_m``.
        """
        h = self._altitudes(h_m)
        segment = np.searchsorted(self._z_m, h.reshape(-1), side="right") - 1
        np.clip(segment, 0, self._dT_dh_segments.size - 1, out=segment)
        return self._dT_dh_segments[segment].reshape(h.shape)


# --------------------------------------------------------------------------------------------
# US Standard Atmosphere 1976 via ambiance
# --------------------------------------------------------------------------------------------
class _US76Atmosphere(_Atmosphere):
    """US Standard Atmosphere 1976 (``ambiance``) with the AFGL us-standard ozone profile."""

    def __init__(self):
        import ambiance  # imported lazily: only "us76" needs it

        self._ambiance = ambiance
        self.name = "us76"
        self.altitude_range_m = (0.0, _US76_TOP_M)
        self._ozone_source = get_atmosphere("us-standard")

    def _t_p(self, h: np.ndarray):
        """US76 temperature [K] and pressure [Pa] from ambiance on a flat non-empty array."""
        amb = self._ambiance.Atmosphere(h)
        return amb.temperature, amb.pressure

    def _density(self, temperature, pressure):
        """rho = p / (R T) [kg/m^3] with ambiance's R = 287.05287 (= ``ambiance`` ``.density``)."""
        return pressure / (self._ambiance.CONST.R * temperature)

    def state(self, h_m) -> AtmosphereState:
        """US76 state at geometric altitudes ``h_m`` (US Standard Atmosphere 1976).

        From ``ambiance.Atmosphere(h)``: T(h) [K] and p(h) [Pa] (hydrostatic, piecewise linear
        T in geopotential altitude H = r0 h / (r0 + h), r0 = 6 356 766 m), and, with ambiance's
        constants (identical to its ``density`` and ``number_density`` properties, computed once
        here because ambiance re-evaluates T and p for each property):

            rho = p / (R T),   R = 287.05287 J/(kg K)            [kg/m^3]
            n   = N_A p / (R* T),  R* = 8.31432 J/(mol K), N_A = 6.02257e23 (US76)  [m^-3]
            a   = sqrt(gamma R T), gamma = 1.4, R = 287.05 (workbench constants)  [m/s]

        Ozone: n_O3 from the AFGL ``"us-standard"`` profile (AFGL-TR-86-0110 model 6 = US76).

        Parameters
        ----------
        h_m : array_like
            Geometric altitude [m], any shape, within 0-81 km.

        Returns
        -------
        AtmosphereState
            Arrays of ``h_m``'s shape (0-d for a scalar).

        Raises
        ------
        ValueError
            If any altitude is outside the range or not finite.
        """
        h = self._altitudes(h_m)
        flat = h.reshape(-1)
        shape = h.shape
        if flat.size == 0:
            empty = np.empty(shape)
            return AtmosphereState(h, empty, empty.copy(), empty.copy(), empty.copy(),
                                   empty.copy(), empty.copy())
        temperature, pressure = self._t_p(flat)
        const = self._ambiance.CONST
        return AtmosphereState(
            altitude=h,
            temperature=temperature.reshape(shape),
            pressure=pressure.reshape(shape),
            density=self._density(temperature, pressure).reshape(shape),
            number_density=(const.N_A * pressure / (const.R_star * temperature)).reshape(shape),
            speed_of_sound=_speed_of_sound(temperature).reshape(shape),
            ozone_number_density=self._ozone_source._ozone(flat).reshape(shape),
        )

    def _central_difference(self, h_m, quantity):
        """[f(h + d) - f(h - d)] / (2 d), d = 1 m, f = quantity(T, p) from ambiance."""
        h = self._altitudes(h_m)
        flat = h.reshape(-1)
        if flat.size == 0:
            return np.empty(h.shape)
        d = _US76_DIFF_STEP_M
        temperature, pressure = self._t_p(np.concatenate([flat + d, flat - d]))
        f = quantity(temperature, pressure)
        return ((f[: flat.size] - f[flat.size:]) / (2.0 * d)).reshape(h.shape)

    def dlnrho_dh(self, h_m) -> np.ndarray:
        """d ln(rho)/dh [1/m] by a central difference of ambiance's US76 density (step 1 m).

        [ln rho(h + 1 m) - ln rho(h - 1 m)] / 2 m; truncation error O(1 m^2 * (ln rho)'''), i.e.
        relative ~1e-9, except within 1 m of a US76 layer boundary, where it is the mean of the two
        one-sided gradients (US Standard Atmosphere 1976, via ``ambiance``).

        Parameters
        ----------
        h_m : array_like
            Geometric altitude [m], any shape, within 0-81 km.

        Returns
        -------
        numpy.ndarray
            d ln(rho)/dh [1/m], shape of ``h_m``.
        """
        return self._central_difference(
            h_m, lambda t, p: np.log(self._density(t, p))
        )

    def dln_ozone_dh(self, h_m) -> np.ndarray:
        """d ln(n_O3)/dh [1/m] of the AFGL ``"us-standard"`` ozone profile (analytic PCHIP).

        Parameters
        ----------
        h_m : array_like
            Geometric altitude [m], any shape, within 0-81 km.

        Returns
        -------
        numpy.ndarray
            d ln(n_O3)/dh [1/m], shape of ``h_m``.
        """
        h = self._altitudes(h_m)
        return self._ozone_source._dln_ozone(h.reshape(-1)).reshape(h.shape)

    def dT_dh(self, h_m) -> np.ndarray:
        """dT/dh [K/m] by a central difference of ambiance's US76 temperature (step 1 m).

        [T(h + 1 m) - T(h - 1 m)] / 2 m: exact (to rounding) inside a layer, where US76 T is
        linear in geopotential altitude (dT/dh = beta (r0 / (r0 + h))^2, beta the layer lapse
        rate); the mean of the two layer gradients within 1 m of a layer boundary.

        Parameters
        ----------
        h_m : array_like
            Geometric altitude [m], any shape, within 0-81 km.

        Returns
        -------
        numpy.ndarray
            dT/dh [K/m], shape of ``h_m``.
        """
        return self._central_difference(h_m, lambda t, p: t)


# --------------------------------------------------------------------------------------------
# factory
# --------------------------------------------------------------------------------------------
def get_atmosphere(name: str = DEFAULT_ATMOSPHERE):
    """The atmosphere called ``name`` (built once per process, then cached).

    The cache (:func:`functools.lru_cache`) is keyed on the name alone, so ``get_atmosphere()``
    and ``get_atmosphere("us-standard")`` return the same object, and unpickling an atmosphere
    returns the cached instance of that process.

    Parameters
    ----------
    name : str
        One of :data:`ATMOSPHERES`: the six AFGL 1986 profiles (AFGL-TR-86-0110; 0-120 km) or
        ``"us76"`` (US Standard Atmosphere 1976 via ``ambiance``; 0-81 km).

    Returns
    -------
    object
        An atmosphere with attributes ``name``, ``altitude_range_m`` (metres) and methods
        ``state(h_m) -> AtmosphereState``, ``dlnrho_dh(h_m)``, ``dln_ozone_dh(h_m)`` and
        ``dT_dh(h_m)`` (all per metre of geometric altitude).

    Raises
    ------
    ValueError
        If ``name`` is unknown; the message suggests the nearest valid name.
    """
    if name not in ATMOSPHERES:  # checked before the cache: unhashable names fail cleanly too
        close = difflib.get_close_matches(str(name), ATMOSPHERES, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else "."
        raise ValueError(
            f"unknown atmosphere {name!r}{hint} Valid names: {', '.join(ATMOSPHERES)}"
        )
    return _cached_atmosphere(name)


@functools.lru_cache(maxsize=None)
def _cached_atmosphere(name: str):
    """Build the atmosphere ``name`` (a valid name) once per process."""
    if name == "us76":
        return _US76Atmosphere()
    return _AfglAtmosphere(name)
