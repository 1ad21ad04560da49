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
interpolated in **log space** with a monotone cubic Hermite (PCHIP, Fritsch-Butland;
the pieces of
:class:`scipy.interpolate.PchipInterpolator`): ``x(h) = exp(P[ln x](h))``.
These quantities fall nearly exponentially with altitude, so ln x is close to linear and
the interpolant is accurate even across the coarse 5 km levels above 50 km; PCHIP never overshoots (no spurious ozone
maxima between levels) and, unlike linear interpolation of ln rho, it is C^1, so the density
gradient ``d ln(rho)/dh`` - the "second spring" of the phugoid and the source of the
altitude dependence of thrust and drag in the trajectory damping (physics notes section 8) - is
continuous instead of jumping at every level. Temperature is interpolated **linearly** (the
AFGL/US76 temperature profiles are piecewise linear in altitude), so ``dT/dh`` is the piecewise
constant slope of that polyline.

Derivatives are analytic derivatives of the interpolants; for ``"us76"`` those of the layer
formulas (hydrostatic d ln rho/dh, lapse rate times (r0/(r0+h))^2).

One evaluator
-------------
The PCHIP interpolants are built once (:class:`AtmosphereTable` holds their pieces); every
evaluation, of a steady state here or of a trajectory step in
:mod:`workbench.physics.trajectory`, goes through the compiled :func:`profile_state` and
:func:`profile_gradients` (numba). US76 is coded from its defining layer formulas with
``ambiance``'s constants and checked against ``ambiance`` and the PDAS tables in the tests.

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

import importlib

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

#: Everything else lives in :mod:`workbench.atmosphere.profiles` (numba, scipy), imported on
#: first use so that reading the names above (the registry, ``haor --help``) stays cheap.
_LAZY = ("Atmosphere", "AtmosphereState", "AtmosphereTable", "profile_point", "profile_state",
         "profile_gradients", "scaling_factors", "local_state", "get_atmosphere",
         "ozone_energy_density")

__all__ = ["PROFILES", "ATMOSPHERES", "DEFAULT_ATMOSPHERE", *_LAZY]


def __getattr__(name: str):
    """The evaluator's names, from :mod:`workbench.atmosphere.profiles` on first use."""
    if name in _LAZY:
        return getattr(importlib.import_module("workbench.atmosphere.profiles"), name)
    raise AttributeError(f"module 'workbench.atmosphere' has no attribute {name!r}")
