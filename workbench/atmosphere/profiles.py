"""The atmosphere tables and their one compiled evaluator (see :mod:`workbench.atmosphere`)."""


from __future__ import annotations

import difflib
import functools
import importlib.resources
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit, prange

from workbench.physics import constants
from workbench.physics.equations import speed_of_sound

__all__ = [
    "Atmosphere",
    "AtmosphereState",
    "AtmosphereTable",
    "profile_point",
    "profile_state",
    "profile_gradients",
    "scaling_factors",
    "local_state",
    "get_atmosphere",
    "ozone_energy_density",
]

from workbench.atmosphere import ATMOSPHERES, DEFAULT_ATMOSPHERE

_DATA_PACKAGE = "workbench.atmosphere_profiles"
_US76_TOP_M = 81e3  # ambiance's US76 implementation ends at 81.020 km geometric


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


# --------------------------------------------------------------------------------------------
# the one evaluator: tables and compiled kernels
# --------------------------------------------------------------------------------------------
#: Table kinds: piecewise-cubic ln quantities (AFGL profiles, synthetic tests) or US76 layers.
KIND_PPOLY, KIND_US76 = 0, 1
#: Rows of :attr:`AtmosphereTable.coefficients`: ln p, ln rho, ln n, ln n_O3.
ROW_P, ROW_RHO, ROW_N, ROW_O3 = range(4)


@dataclass(frozen=True, eq=False)
class AtmosphereTable:
    """An atmosphere as arrays that the compiled evaluator (:func:`profile_state`) reads.

    Attributes
    ----------
    name : str
    kind : int
        :data:`KIND_PPOLY`: ln p, ln rho, ln n, ln n_O3 piecewise cubic on the breakpoints
        ``z`` (exactly the PCHIP interpolants of the AFGL levels, scipy ``PPoly`` layout:
        ``coefficients[q, k, i]`` multiplies ``(h - z_i)^(3-k)``) and T linear between the
        levels. :data:`KIND_US76`: the US76 layer formulas (``layers``) with the ln n_O3 of
        the AFGL us-standard profile.
    z : (m+1,) breakpoints [m]
    coefficients : (4, 4, m) cubic pieces of ln p [ln Pa], ln rho [ln(kg/m^3)],
        ln n [ln(m^-3)], ln n_O3 [ln(m^-3)]
    temperature : (m+1,) T [K] at ``z`` (PPOLY kind)
    layers : (4, L) US76 base geopotential height H_b [m], base temperature T_b [K],
        lapse beta [K/m], base pressure p_b [Pa]
    constants : (5,) US76 R [J/(kg K)], r0 [m], g0 [m/s^2], N_A [1/mol], R* [J/(mol K)]
    altitude_range : (float, float) data range [m]; the kernels clamp to it.
    """

    name: str
    kind: int
    z: np.ndarray
    coefficients: np.ndarray
    temperature: np.ndarray
    layers: np.ndarray
    constants: np.ndarray
    altitude_range: tuple[float, float]

    def args(self) -> tuple:
        """The table as the tuple the compiled kernels take."""
        lo, hi = self.altitude_range
        return (self.kind, self.z, self.coefficients, self.temperature, self.layers,
                self.constants, float(lo), float(hi))

    @staticmethod
    def synthetic(density, density_scale_height=np.inf, energy_density=1.0,
                  energy_scale_height=np.inf, temperature=250.0, reference_altitude=30e3,
                  top=120e3, name="synthetic") -> "AtmosphereTable":
        """An analytic test atmosphere: rho = rho_ref exp(-(h - h_ref)/H_rho),
        e = e_ref exp(-(h - h_ref)/H_e) [J/m^3], constant T, p = rho R T.

        Infinite scale heights give a uniform atmosphere (the Lanchester oracle); a finite
        H_rho the exponential atmosphere of Scheubel / Etkin section 9.4. The ln quantities
        are linear in h, so the cubic pieces represent them exactly.
        """
        lam_rho = 0.0 if np.isinf(density_scale_height) else 1.0 / density_scale_height
        lam_e = 0.0 if np.isinf(energy_scale_height) else 1.0 / energy_scale_height
        with np.errstate(divide="ignore"):
            ln_rho = np.log(float(density)) + lam_rho * reference_altitude
            ln_n = ln_rho + np.log(constants.AVOGADRO / constants.MOLAR_MASS_AIR)
            ln_p = ln_rho + np.log(constants.GAS_CONSTANT_AIR * temperature)
            ln_o3 = (np.log(float(energy_density) / constants.OZONE_ENERGY_PER_MOLECULE)
                     + lam_e * reference_altitude)
        c = np.zeros((4, 4, 1))
        c[:, 3, 0] = ln_p, ln_rho, ln_n, ln_o3
        c[:, 2, 0] = -lam_rho, -lam_rho, -lam_rho, -lam_e
        return AtmosphereTable(name, KIND_PPOLY, np.array([0.0, float(top)]), c,
                               np.full(2, float(temperature)), np.zeros((4, 1)), np.zeros(5),
                               (0.0, float(top)))


_jit = njit(cache=True, error_model="numpy", inline="always")


@_jit
def _segment(z, x, i):
    """Index i with z[i] <= x < z[i+1] (the last interval includes its right end); the
    interval ``i`` of a previous call is tried first (the altitude moves little per step)."""
    last = z.shape[0] - 2
    if x >= z[i] and (i == last or x < z[i + 1]):
        return i
    if x >= z[last]:
        return last
    lo = 0
    hi = last
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if x >= z[mid]:
            lo = mid
        else:
            hi = mid
    return lo


@_jit
def _cubic(c, q, i, s):
    """c[q,3,i] + c[q,2,i] s + c[q,1,i] s^2 + c[q,0,i] s^3, summed in scipy PPoly's order."""
    res = c[q, 3, i]
    zz = s
    res = res + c[q, 2, i] * zz
    zz = zz * s
    res = res + c[q, 1, i] * zz
    zz = zz * s
    res = res + c[q, 0, i] * zz
    return res


@_jit
def _cubic_slope(c, q, i, s):
    """d/ds of :func:`_cubic`: c[q,2,i] + s (2 c[q,1,i] + 3 c[q,0,i] s)."""
    return c[q, 2, i] + s * (2.0 * c[q, 1, i] + 3.0 * c[q, 0, i] * s)


@_jit
def _us76_layer(h, layers, k):
    """Geopotential height H = r0 h/(r0 + h) [m] and the US76 layer j with H_b[j] <= H."""
    big_h = k[1] * h / (k[1] + h)
    j = 0
    for m in range(layers.shape[1]):
        if big_h >= layers[0, m]:
            j = m
    return big_h, j


@_jit
def _us76(h, layers, k):
    """US76 T [K] and p [Pa] at geometric h [m] (U.S. Standard Atmosphere 1976, as ambiance):
    T = T_b + beta (H - H_b); p = p_b (1 + beta (H - H_b)/T_b)^(-g0/(R beta)), or
    p_b exp(-g0 (H - H_b)/(R T)) for beta = 0."""
    big_h, j = _us76_layer(h, layers, k)
    h_b = layers[0, j]
    t_b = layers[1, j]
    beta = layers[2, j]
    p_b = layers[3, j]
    temperature = t_b + beta * (big_h - h_b)
    if beta == 0.0:
        pressure = p_b * math.exp((-k[2] / (k[0] * temperature)) * (big_h - h_b))
    else:
        pressure = p_b * (1.0 + (beta / t_b) * (big_h - h_b)) ** ((1.0 / beta) * (-k[2] / k[0]))
    return temperature, pressure


@_jit
def profile_point(tab, h, seg):
    """(T [K], rho [kg/m^3], n_O3 [m^-3], p [Pa] for US76 else NaN, interval) at h [m],
    clamped to the table's range: what a trajectory step needs (:func:`profile_state`
    adds p and n). AFGL: x = exp(P_x(h)) and T linear between the levels; US76: the layer
    formulas with rho = p/(R T) (ambiance's constants) and the AFGL us-standard ozone."""
    kind, z, c, t_lev, layers, k, h_lo, h_hi = tab
    hc = min(max(h, h_lo), h_hi)
    i = _segment(z, hc, seg)
    s = hc - z[i]
    n_o3 = math.exp(_cubic(c, 3, i, s))
    if kind == 0:
        slope = (t_lev[i + 1] - t_lev[i]) / (z[i + 1] - z[i])
        temp = slope * (hc - z[i]) + t_lev[i]
        return temp, math.exp(_cubic(c, 1, i, s)), n_o3, math.nan, i
    temp, p = _us76(hc, layers, k)
    return temp, p / (k[0] * temp), n_o3, p, i


@_jit
def profile_state(tab, h, seg):
    """(T [K], p [Pa], rho [kg/m^3], n [m^-3], n_O3 [m^-3], interval) at h [m] (clamped to
    the table's range): :func:`profile_point` with, for AFGL, p and n = exp(P_x(h)) and, for
    US76, n = N_A p/(R* T)."""
    temp, rho, n_o3, p, i = profile_point(tab, h, seg)
    kind, z, c, _t, _l, k, h_lo, h_hi = tab
    if kind == 0:
        s = min(max(h, h_lo), h_hi) - z[i]
        return temp, math.exp(_cubic(c, 0, i, s)), rho, math.exp(_cubic(c, 2, i, s)), n_o3, i
    return temp, p, rho, k[3] * p / (k[4] * temp), n_o3, i


@_jit
def profile_gradients(tab, h):
    """(d ln rho/dh [1/m], d ln n_O3/dh [1/m], dT/dh [K/m]) at h [m]: analytic derivatives
    of the cubic pieces and of the linear T; US76: dT/dh = beta (r0/(r0+h))^2 and the
    hydrostatic d ln rho/dh = -(g0/R + beta)/T (r0/(r0+h))^2."""
    kind, z, c, t_lev, layers, k, h_lo, h_hi = tab
    hc = min(max(h, h_lo), h_hi)
    i = _segment(z, hc, 0)
    s = hc - z[i]
    d_o3 = _cubic_slope(c, 3, i, s)
    if kind == 0:
        return _cubic_slope(c, 1, i, s), d_o3, (t_lev[i + 1] - t_lev[i]) / (z[i + 1] - z[i])
    big_h, j = _us76_layer(hc, layers, k)
    beta = layers[2, j]
    temp = layers[1, j] + beta * (big_h - layers[0, j])
    ratio = k[1] / (k[1] + hc)
    return -(k[2] / k[0] + beta) / temp * ratio * ratio, d_o3, beta * ratio * ratio


def _rows(table: AtmosphereTable, h: np.ndarray, gradients: bool) -> np.ndarray:
    """(9, N) rows of :func:`_evaluate` at the flat altitudes ``h``, or (9, 1) where every
    altitude is the same (a study's fixed altitude broadcast over its samples: evaluated
    once; the caller broadcasts)."""
    if h.size > 1 and (h == h[0]).all():
        h = h[:1]
    out = np.empty((9, h.size))
    # waking the other threads would cost more than the rows (and a process that evaluates
    # no more does not compile the threaded kernel)
    kernel = _evaluate if h.size >= _PARALLEL_FROM else _evaluate_serial
    kernel(table.args(), np.ascontiguousarray(h), out, gradients)
    return out


#: Fewer altitudes than this are evaluated in the calling thread only: a parallel launch
#: costs ~0.05 ms on an idle machine and 1-20 ms when the cores are busy (measured under a
#: load of 15 on 2 cores), against ~1 microsecond per altitude. Same numbers either way.
_PARALLEL_FROM = 4096


@njit(cache=True, error_model="numpy")
def _evaluate_at(tab, h, out, gradients, j):
    """Column j of ``out`` (9, N) at the altitude ``h[j]``: T, p, rho, n, n_O3, the three
    gradients of :func:`profile_gradients` (NaN unless ``gradients``) and the speed of
    sound."""
    temp, p, rho, n, n_o3, _seg = profile_state(tab, h[j], 0)
    d_rho, d_o3, d_t = math.nan, math.nan, math.nan
    if gradients:
        d_rho, d_o3, d_t = profile_gradients(tab, h[j])
    out[8, j] = speed_of_sound(temp)
    out[0, j] = temp
    out[1, j] = p
    out[2, j] = rho
    out[3, j] = n
    out[4, j] = n_o3
    out[5, j] = d_rho
    out[6, j] = d_o3
    out[7, j] = d_t


@njit(cache=True, error_model="numpy", parallel=True)
def _evaluate(tab, h, out, gradients):
    """Rows of ``out`` (9, N) at the altitudes ``h`` (N,) (:func:`_evaluate_at`), across
    threads."""
    for j in prange(h.shape[0]):
        _evaluate_at(tab, h, out, gradients, j)


@njit(cache=True, error_model="numpy")
def _evaluate_serial(tab, h, out, gradients):
    """:func:`_evaluate` in the calling thread (fewer than :data:`_PARALLEL_FROM` altitudes)."""
    for j in range(h.shape[0]):
        _evaluate_at(tab, h, out, gradients, j)


# --------------------------------------------------------------------------------------------
# atmospheres
# --------------------------------------------------------------------------------------------
class Atmosphere:
    """A named atmosphere: its :class:`AtmosphereTable` and array evaluators.

    ``state``, ``dlnrho_dh``, ``dln_ozone_dh`` and ``dT_dh`` take geometric altitudes [m] of
    any shape (validated against :attr:`altitude_range_m`) and evaluate them with the
    compiled kernels of this module, the same ones every trajectory step calls.
    """

    def __init__(self, table: AtmosphereTable):
        self.table = table
        self.name = table.name
        self.altitude_range_m = table.altitude_range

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

    def _rows(self, h_m, gradients=True, rows=range(9)):
        h = self._altitudes(h_m)
        out = _rows(self.table, h.reshape(-1), gradients)
        if out.shape[1] != h.size:  # one altitude for every sample
            return h, {k: np.full(h.shape, out[k, 0]) for k in rows}
        return h, {k: out[k].reshape(h.shape) for k in rows}

    def state(self, h_m) -> AtmosphereState:
        """Atmosphere state at geometric altitudes ``h_m`` [m] (any shape, within range).

        AFGL profiles (AFGL-TR-86-0110 table 1 levels z_i, SI as in the module docstring):
            x(h) = exp(P_x(h)),  P_x = PCHIP of ln x_i vs z_i,  x in {p, rho, n, n_O3}
            T(h) = T_i + (T_{i+1} - T_i) (h - z_i) / (z_{i+1} - z_i)        [K]
        (the tabulated values at the levels). ``"us76"``: U.S. Standard Atmosphere 1976 layer
        formulas with ambiance's constants, rho = p/(R T), n = N_A p/(R* T), and the AFGL
        us-standard ozone. Both: a = sqrt(gamma R T), gamma = 1.4, R = 287.05 J/(kg K).

        Returns
        -------
        AtmosphereState
            Arrays of ``h_m``'s shape (0-d for a scalar).

        Raises
        ------
        ValueError
            If any altitude is outside the range or not finite.
        """
        h, r = self._rows(h_m, gradients=False, rows=(0, 1, 2, 3, 4, 8))
        return AtmosphereState(altitude=h, temperature=r[0], pressure=r[1], density=r[2],
                               number_density=r[3], speed_of_sound=r[8],
                               ozone_number_density=r[4])

    def dlnrho_dh(self, h_m) -> np.ndarray:
        """d ln(rho)/dh = -1/H_rho [1/m]: the analytic derivative of the log-density PCHIP
        (continuous); US76: the hydrostatic -(g0/R + beta)/T (r0/(r0+h))^2. Example (physics
        notes section 8): AFGL midlatitude summer at 30 km, H_rho = 6.55 km."""
        return self._rows(h_m, rows=(5,))[1][5]

    def dln_ozone_dh(self, h_m) -> np.ndarray:
        """d ln(n_O3)/dh [1/m]: analytic derivative of the PCHIP of ln n_O3 (AFGL-TR-86-0110;
        the us-standard profile for ``"us76"``). MLS at 30 km: H_O3 = 10.8 km (notes 8)."""
        return self._rows(h_m, rows=(6,))[1][6]

    def dT_dh(self, h_m) -> np.ndarray:
        """dT/dh [K/m]: the slope of the linear temperature segment (at a level, of the
        segment above it; of the last one at the top); US76: beta (r0/(r0+h))^2 of the layer."""
        return self._rows(h_m, rows=(7,))[1][7]


def _afgl_table(name: str) -> AtmosphereTable:
    """The :class:`AtmosphereTable` of an AFGL 1986 profile (module docstring for the SI
    conversion; the PCHIP pieces of :class:`scipy.interpolate.PchipInterpolator`)."""
    from scipy.interpolate import PchipInterpolator

    table = np.loadtxt(io.StringIO(_read_profile_text(_profile_filename(name))), delimiter=",",
                       skiprows=1)
    # AFGL-TR-86-0110 table 1 columns: z [km], p [mb], t [K], n [cm^-3], H2O, O3 [ppmv], ...
    z_m = table[:, 0] * 1e3
    pressure = table[:, 1] * 100.0  # mb -> Pa
    number_density = table[:, 3] * 1e6  # cm^-3 -> m^-3
    ozone = number_density * table[:, 5] * 1e-6  # ppmv -> number density
    density = number_density * constants.MOLAR_MASS_AIR / constants.AVOGADRO
    log_values = np.log(np.vstack([pressure, density, number_density, ozone]))
    pieces = PchipInterpolator(z_m, log_values.T, axis=0).c  # (4, levels - 1, quantity)
    coefficients = np.ascontiguousarray(pieces.transpose(2, 0, 1))
    return AtmosphereTable(name, KIND_PPOLY, np.ascontiguousarray(z_m), coefficients,
                           np.ascontiguousarray(table[:, 2]), np.zeros((4, 1)), np.zeros(5),
                           (float(z_m[0]), float(z_m[-1])))


def _us76_table() -> AtmosphereTable:
    """US76 layers and constants from ``ambiance`` (its ``CONST``), ozone of AFGL us-standard."""
    import ambiance  # only "us76" needs it

    const = ambiance.CONST
    layers = np.array([[d["H_base"], d["T"], d["beta"], d["p"]]
                       for _, d in sorted(const.LAYER_DICTS.items())]).T
    ozone = _afgl_table("us-standard")
    return AtmosphereTable("us76", KIND_US76, ozone.z, ozone.coefficients,
                           np.zeros(ozone.z.size), np.ascontiguousarray(layers),
                           np.array([const.R, const.r, const.g_0, const.N_A, const.R_star]),
                           (0.0, _US76_TOP_M))


def local_state(atmosphere: Atmosphere, altitude_m, reference_altitude_m, ozone_scale=1.0,
                energy_density=np.nan, air_density=np.nan) -> dict[str, np.ndarray]:
    """Atmosphere state at ``altitude_m`` [m] with the ozone scale and paper-mode overrides.

    Returns a dict with ``temperature`` [K], ``pressure`` [Pa], ``density`` [kg/m^3],
    ``speed_of_sound`` [m/s], ``ozone_number_density`` [m^-3], ``energy_density`` e [J/m^3]
    and ``specific_energy`` q = e / rho [J/kg]: e = f_e n_O3,prof, rho = f_rho rho_prof with
    the factors of :func:`scaling_factors`; T from the profile; with an ``air_density``
    override p = rho R T (ideal gas), otherwise the profile's p; the reported ozone number
    density is the one e stands for, e N_A / dH.
    """
    st = atmosphere.state(altitude_m)
    f_rho, f_e = scaling_factors(atmosphere.table, reference_altitude_m, ozone_scale,
                                 energy_density, air_density)
    e = f_e * st.ozone_number_density
    rho = f_rho * st.density
    pressure = np.where(np.isfinite(np.asarray(air_density, dtype=float)),
                        rho * constants.GAS_CONSTANT_AIR * st.temperature, st.pressure)
    return {"temperature": st.temperature, "pressure": pressure, "density": rho,
            "speed_of_sound": st.speed_of_sound,
            "ozone_number_density": e / constants.OZONE_ENERGY_PER_MOLECULE,
            "energy_density": e, "specific_energy": e / rho}


def scaling_factors(table: AtmosphereTable, reference_altitude, ozone_scale=1.0,
                    energy_density=np.nan, air_density=np.nan):
    """Per-sample factors (f_rho, f_e) with rho(h) = f_rho rho_prof(h), e(h) = f_e n_O3,prof(h).

    e = ozone_scale n_O3 dH/N_A (f_e = ozone_scale dH/N_A). Paper mode (``docs/physics.md``
    section 3): a finite ``energy_density`` e0 [J/m^3] or ``air_density`` rho0 [kg/m^3]
    replaces the local value at ``reference_altitude`` h0 [m] and scales with the profile's
    shape elsewhere: e(h) = e0 n_O3(h)/n_O3(h0) (``ozone_scale`` does not apply to it),
    rho(h) = rho0 rho_prof(h)/rho_prof(h0).
    """
    e0 = np.asarray(energy_density, dtype=float)
    rho0 = np.asarray(air_density, dtype=float)
    h0 = np.asarray(reference_altitude, dtype=float)
    rho_ref = n_ref = np.ones(h0.shape)
    if np.isfinite(e0).any() or np.isfinite(rho0).any():  # paper mode: the reference state
        out = _rows(table, h0.reshape(-1), False)  # (9, 1) for one reference altitude
        rho_ref, n_ref = (np.broadcast_to(out[k], (h0.size,)).reshape(h0.shape) for k in (2, 4))
    f_e = np.where(np.isfinite(e0), e0 / n_ref,
                   np.asarray(ozone_scale, float) * constants.OZONE_ENERGY_PER_MOLECULE)
    f_rho = np.where(np.isfinite(rho0), rho0 / rho_ref, 1.0)
    return f_rho, f_e


# --------------------------------------------------------------------------------------------
# factory
# --------------------------------------------------------------------------------------------
def get_atmosphere(name: str = DEFAULT_ATMOSPHERE) -> Atmosphere:
    """The atmosphere called ``name`` (built once per process, then cached).

    The cache (:func:`functools.lru_cache`) is keyed on the name alone, so ``get_atmosphere()``
    and ``get_atmosphere("us-standard")`` return the same object, and unpickling an atmosphere
    returns the cached instance of that process.

    Parameters
    ----------
    name : str
        One of :data:`ATMOSPHERES`: the six AFGL 1986 profiles (AFGL-TR-86-0110; 0-120 km) or
        ``"us76"`` (US Standard Atmosphere 1976; 0-81 km).

    Returns
    -------
    Atmosphere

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
def _cached_atmosphere(name: str) -> Atmosphere:
    """Build the atmosphere ``name`` (a valid name) once per process."""
    return Atmosphere(_us76_table() if name == "us76" else _afgl_table(name))
