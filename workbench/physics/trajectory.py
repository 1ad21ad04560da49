"""Batched point-mass trajectories after boost burnout: RK4, events, phugoid damping.

The paper's Fig. 3 "wave-like trajectory" is the phugoid (``docs/physics.md`` section 7). This
module flies whole batches of samples at once and measures how fast the wave damps. The paper
flies a 6-DOF model (its eqs. 6-19; :mod:`workbench.physics.rigid_body`); the damping studies
use this point-mass reduction, which carries the phugoid and the height mode exactly when the
short-period motion is fast and damped (docs/physics.md section 7).

Equations of motion (``dynamics = "point-mass"``)
-------------------------------------------------
States x [m] (ground range), h [m], V [m/s], gamma [rad] over a spherical non-rotating Earth
(Etkin, *Dynamics of Atmospheric Flight*, 1972, section 9.4 / Etkin & Reid, *Dynamics of
Flight*, 3rd ed., section 6.5, with the centrifugal term of flight over a sphere; Stevens &
Lewis, *Aircraft Control and Simulation*, 3rd ed., section 1.7 in the pitch plane):

    dV/dt     = (T - D)/m - g sin(gamma)                                   [m/s^2]
    dgamma/dt = L/(m V) - (g/V - V/(R + h)) cos(gamma)                     [rad/s]
    dh/dt     = V sin(gamma)                                               [m/s]
    dx/dt     = V cos(gamma) R/(R + h)                                     [m/s]

    g = g0 (R/(R + h))^2,  R = 6 371 km,  g0 = 9.80665 m/s^2
    D = 1/2 rho V^2 S_ref (C_D0 + k C_L^2),   L = 1/2 rho V^2 S_ref C_L    [N]

``centrifugal_relief = False`` flies a flat Earth: dgamma/dt = L/(m V) - (g/V) cos(gamma),
dx/dt = V cos(gamma) (g(h) keeps the inverse-square law, as in the steady core). C_L is fixed
(the trim, input ``lift_coefficient``); by default it is the level-flight trim at the
equilibrium at ``altitude_km``: V* = sustainable speed (:func:`workbench.physics.flight.envelope`),

    C_L = m (g(h*) - V*^2/(R + h*)) / (1/2 rho(h*) V*^2 S_ref)             [-]

(``docs/physics.md`` section 5). Where there is no equilibrium (no sustainable speed) the
vehicle is trimmed for level flight at the burnout state (h0, V0) instead. T is the chosen
thrust model (:mod:`workbench.physics.thrust`) at the local atmosphere and speed; the
atmosphere at every step has exactly the semantics of ``core.local_atmosphere``
(``ozone_scale``; paper-mode ``energy_density`` / ``air_density`` scaled with the profile's
shape relative to ``altitude_km``; ``docs/physics.md`` section 3).

Integrator
----------
Classical fixed-step RK4 (the paper's choice; Butcher 1987) on all samples at once. Default
step: dt = T_p / 100 with T_p = 2 pi / omega, omega^2 = 2 g^2/V^2 + g/H_rho (Lanchester plus
the density-gradient spring; physics notes section 8) at V = min(V0, V*) and H_rho at
``altitude_km``, bounded to [0.01, 5] s and reduced so that it divides ``output_interval_s``
exactly (1.43 s, 2520 steps per hour, on the paper's Fig. 3 case). ``tests/test_trajectory.py``
shows that halving it changes ``trajectory_damping`` by < 0.5 % (measured: 0.01 %) on the
paper's Fig. 3 case; over 300 samples around that case (``benchmarks/bench_trajectory.py``)
the damping is within 3e-4 relative of the converged value (T_p/50 would give 5e-3).

Events (checked after every step): h <= 0 -> ``crashed``; h > 120 km (or the top of the
atmosphere's data, 81 km for ``us76``) -> ``escaped``; a non-finite state or V <= 0 ->
``diverged``. A crashed or escaped sample is frozen at the state linearly interpolated to the
crossing (h = 0 or the top), a diverged one at its last finite state; ``flight_time_s`` is the
time of the event (or the duration). The stored time series are NaN after an event.

Damping
-------
Altitude extrema are found at full RK4 resolution without storing the steps: a sign change of
dh/dt = V sin(gamma) between two steps is refined on the cubic Hermite through the two states
(the zero of its derivative, a parabola). The last :data:`N_EXTREMA` extrema of each sample
are kept in fixed-size ring buffers; once the distance between successive extrema falls below
max(1 mm, 1e-6 x the largest one) the motion counts as settled and no more are recorded.
From the last (odd number of) extrema h_0 ... h_M with peak-to-trough amplitudes
A_j = |h_{j+1} - h_j|:

    delta = mean_j ln(A_j / A_{j+2})     (one full cycle apart; 2 ln(A_0/A_1) with 3 extrema)
    zeta  = delta / sqrt(4 pi^2 + delta^2)                       (trajectory_damping)
    T_d   = 2 (t_M - t_0) / M                                     (oscillation_period_s)
    h_eq  = mean_j (h_j + h_{j+1}) / 2                            (equilibrium_altitude_km)

Comparing amplitudes one full cycle apart cancels the bias a slowly drifting mean (the height
mode) puts on alternate half-cycles. Fewer than 3 extrema: status ``no-oscillation``, NaN
damping. Crashed, escaped and diverged samples have NaN damping too.

Two engines give the same numbers (``tests/test_trajectory.py``: 1e-9 relative): ``"numba"``
(the fused kernel in :mod:`workbench.physics._kernels`, one sample per thread) and
``"numpy"`` (pure numpy, vectorised over samples, looping over steps in Python). Samples are
processed in chunks (default 16 384) so memory stays bounded; every step of every sample is
never stored, only the decimated time series when asked for. Results do not depend on the
chunk size.
"""

from __future__ import annotations

import functools
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from workbench import registry
from workbench.atmosphere import get_atmosphere
from workbench.physics import _kernels as K
from workbench.physics import flight
from workbench.physics import thrust as thrust_models
from workbench.physics.constants import (
    AVOGADRO,
    GAMMA,
    GAS_CONSTANT_AIR,
    OZONE_REACTION_ENTHALPY,
)

__all__ = [
    "AtmosphereTable",
    "PointMassProblem",
    "TrajectoryResult",
    "point_mass_derivatives",
    "default_time_step",
    "simulate",
    "damping_from_extrema",
    "ENGINES",
    "N_EXTREMA",
    "TOP_ALTITUDE",
    "SCALAR_OUTPUTS",
    "SERIES_OUTPUTS",
]

ENGINES = ("numba", "numpy")

#: Extrema kept per sample (the damping uses the last odd number of them: 4 cycles).
N_EXTREMA = 9
#: Amplitude floor [m] and relative floor below which the motion counts as settled.
AMPLITUDE_FLOOR = 1e-3
AMPLITUDE_FLOOR_REL = 1e-6
#: Escape altitude [m] (the AFGL data end at 120 km).
TOP_ALTITUDE = 120e3
#: Default step: this many steps per estimated phugoid period, within these bounds [s].
STEPS_PER_PERIOD = 100
TIME_STEP_BOUNDS = (0.01, 5.0)
#: Samples integrated per chunk.
CHUNK_SIZE = 16384

SCALAR_OUTPUTS = ("trajectory_damping", "oscillation_period_s", "equilibrium_altitude_km",
                  "final_mach", "range_km", "flight_time_s")
SERIES_OUTPUTS = ("altitude_km", "mach")

_E_PER_MOLECULE = OZONE_REACTION_ENTHALPY / AVOGADRO
_KERNEL_STATUS = {K.K_OK: "ok", K.K_CRASHED: "crashed", K.K_ESCAPED: "escaped",
                  K.K_DIVERGED: "diverged"}


# ==========================================================================================
# atmosphere tables (numba-friendly form of workbench.atmosphere)
# ==========================================================================================
@dataclass(frozen=True, eq=False)
class AtmosphereTable:
    """An atmosphere as arrays a compiled kernel can evaluate.

    Attributes
    ----------
    name : str
    kind : int
        0: piecewise-cubic ln rho and ln n_O3 on breakpoints ``z`` plus linear T (the AFGL
        profiles, exactly their PCHIP interpolants; synthetic test atmospheres); 1: US76
        layer formulas (``layers``) with the piecewise-cubic AFGL us-standard ozone.
    z : (m+1,) breakpoints [m]; c_rho, c_o3 : (4, m) scipy ``PPoly`` coefficients of
        ln rho [ln(kg/m^3)] and ln n_O3 [ln(m^-3)]; temperature : (m+1,) [K] at ``z``;
        layers : (4, L) US76 layers (H_b [m], T_b [K], beta [K/m], p_b [Pa]).
    altitude_range : (float, float)
        Data range [m]; evaluation clamps to it.

    Evaluation is :func:`workbench.physics._kernels.atm_eval` (numba) or :meth:`evaluate`
    (numpy), with the same arithmetic. For the AFGL profiles and us76 the values equal
    ``atmosphere.get_atmosphere(name).state`` (``tests/test_trajectory.py``: 1e-12).
    """

    name: str
    kind: int
    z: np.ndarray
    c_rho: np.ndarray
    c_o3: np.ndarray
    temperature: np.ndarray
    layers: np.ndarray
    altitude_range: tuple[float, float]

    # ---- constructors --------------------------------------------------------------------
    @staticmethod
    def from_name(name: str) -> "AtmosphereTable":
        """The table of a named atmosphere (``atmosphere.ATMOSPHERES``), built once."""
        return _table_from_name(name)

    @staticmethod
    def synthetic(density, density_scale_height=math.inf, energy_density=1.0,
                  energy_scale_height=math.inf, temperature=250.0, reference_altitude=30e3,
                  top=TOP_ALTITUDE, name="synthetic") -> "AtmosphereTable":
        """An analytic test atmosphere: rho = rho_ref exp(-(h - h_ref)/H_rho) and
        e = e_ref exp(-(h - h_ref)/H_e) [J/m^3], constant T.

        ``math.inf`` scale heights give a uniform atmosphere (the Lanchester oracle); a finite
        H_rho the exponential atmosphere of Scheubel / Etkin section 9.4. ln rho and ln n_O3
        are linear in h, so the cubic pieces represent them exactly.
        """
        z = np.array([0.0, float(top)])
        lam_rho = 0.0 if math.isinf(density_scale_height) else 1.0 / density_scale_height
        lam_e = 0.0 if math.isinf(energy_scale_height) else 1.0 / energy_scale_height
        with np.errstate(divide="ignore"):
            ln_rho0 = np.log(float(density)) + lam_rho * reference_altitude
            ln_n0 = np.log(float(energy_density) / _E_PER_MOLECULE) + lam_e * reference_altitude
        c_rho = np.array([[0.0], [0.0], [-lam_rho], [ln_rho0]])
        c_o3 = np.array([[0.0], [0.0], [-lam_e], [ln_n0]])
        return AtmosphereTable(name, K.ATM_PPOLY, z, c_rho, c_o3,
                               np.full(2, float(temperature)), np.zeros((4, 1)), (0.0, float(top)))

    # ---- evaluation ----------------------------------------------------------------------
    def _pieces(self, h):
        lo, hi = self.altitude_range
        hc = np.clip(np.asarray(h, dtype=float), lo, hi)
        i = np.clip(np.searchsorted(self.z, hc, side="right") - 1, 0, self.z.size - 2)
        return hc, i, hc - self.z[i]

    # The numba kernel's cubic, run as plain Python on arrays: one source, same numbers.
    _cubic = staticmethod(K._cubic.py_func)

    def evaluate(self, h, rho_factor=1.0, e_factor=_E_PER_MOLECULE):
        """rho [kg/m^3], e [J/m^3], T [K] at h [m]: rho = f_rho rho_prof, e = f_e n_O3,prof.

        Same arithmetic as :func:`workbench.physics._kernels.atm_eval`.
        """
        hc, i, s = self._pieces(h)
        e = e_factor * np.exp(self._cubic(self.c_o3, i, s))
        if self.kind == K.ATM_PPOLY:
            rho = rho_factor * np.exp(self._cubic(self.c_rho, i, s))
            t = self.temperature
            slope = (t[i + 1] - t[i]) / (self.z[i + 1] - self.z[i])
            temp = slope * (hc - self.z[i]) + t[i]
        else:
            temp, _p, rho0 = _us76_numpy(hc, self.layers)
            rho = rho_factor * rho0
        return rho, e, temp

    def profile(self, h):
        """Unscaled profile: rho [kg/m^3], n_O3 [m^-3], T [K] at h [m]."""
        rho, n_o3, temp = self.evaluate(h, 1.0, 1.0)
        return rho, n_o3, temp

    def dlnrho_dh(self, h):
        """d ln(rho)/dh [1/m]: analytic derivative of the cubic pieces; for US76
        -(g0/R + beta)/T (dH/dh), dH/dh = (r0/(r0 + h))^2."""
        hc, i, s = self._pieces(h)
        if self.kind == K.ATM_PPOLY:
            c = self.c_rho
            return c[2, i] + s * (2.0 * c[1, i] + 3.0 * c[0, i] * s)
        temp, _p, _rho = _us76_numpy(hc, self.layers)
        j = _us76_layer(hc, self.layers)
        beta = self.layers[2, j]
        ratio = K.US76_R0 / (K.US76_R0 + hc)
        return -(K.US76_G0 / K.US76_R + beta) / temp * ratio * ratio

    def dln_ozone_dh(self, h):
        """d ln(n_O3)/dh [1/m] (analytic derivative of the cubic pieces)."""
        _hc, i, s = self._pieces(h)
        c = self.c_o3
        return c[2, i] + s * (2.0 * c[1, i] + 3.0 * c[0, i] * s)

    def factors(self, reference_altitude, ozone_scale=1.0, energy_density=np.nan,
                air_density=np.nan):
        """Per-sample (f_rho, f_e) with rho = f_rho rho_prof(h), e = f_e n_O3,prof(h).

        ``core.local_atmosphere`` semantics: e = ozone_scale n_O3 dH/N_A, or in paper mode
        e = e0 n_O3(h)/n_O3(h0); rho = rho_prof, or rho0 rho_prof(h)/rho_prof(h0)
        (``docs/physics.md`` section 3).
        """
        rho_ref, n_ref, _t = self.profile(reference_altitude)
        e0 = np.asarray(energy_density, dtype=float)
        rho0 = np.asarray(air_density, dtype=float)
        f_e = np.where(np.isfinite(e0), e0 / n_ref, np.asarray(ozone_scale, float) * _E_PER_MOLECULE)
        f_rho = np.where(np.isfinite(rho0), rho0 / rho_ref, 1.0)
        return f_rho, f_e

    def kernel_args(self):
        """(kind, z, c_rho, c_o3, temperature, layers, h_lo, h_hi) for the numba kernels."""
        lo, hi = self.altitude_range
        return (self.kind, self.z, self.c_rho, self.c_o3, self.temperature, self.layers,
                float(lo), float(hi))


def _us76_layer(hc, layers):
    big_h = K.US76_R0 * hc / (K.US76_R0 + hc)
    j = np.zeros(np.shape(hc), dtype=np.intp)
    for m in range(layers.shape[1]):
        j = np.where(big_h >= layers[0, m], m, j)
    return j


def _us76_numpy(hc, layers):
    """US76 T [K], p [Pa], rho [kg/m^3] (same arithmetic as ``_kernels.us76_state``)."""
    big_h = K.US76_R0 * hc / (K.US76_R0 + hc)
    j = _us76_layer(hc, layers)
    h_b, t_b, beta, p_b = (layers[r, j] for r in range(4))
    temp = t_b + beta * (big_h - h_b)
    with np.errstate(divide="ignore", invalid="ignore"):
        p_iso = p_b * np.exp((-K.US76_G0 / (K.US76_R * temp)) * (big_h - h_b))
        p_grad = p_b * (1.0 + (beta / t_b) * (big_h - h_b)) ** (
            (1.0 / np.where(beta == 0.0, 1.0, beta)) * (-K.US76_G0 / K.US76_R))
    pressure = np.where(beta == 0.0, p_iso, p_grad)
    return temp, pressure, pressure / (K.US76_R * temp)


@functools.lru_cache(maxsize=None)
def _table_from_name(name: str) -> AtmosphereTable:
    if name == "us76":
        import ambiance

        src = get_atmosphere("us-standard")._ozone_log_pchip
        layers = np.array([[d["H_base"], d["T"], d["beta"], d["p"]]
                           for _, d in sorted(ambiance.CONST.LAYER_DICTS.items())]).T
        lo, hi = get_atmosphere("us76").altitude_range_m
        z = np.ascontiguousarray(src.x, dtype=float)
        return AtmosphereTable("us76", K.ATM_US76, z, np.zeros((4, z.size - 1)),
                               np.ascontiguousarray(src.c, dtype=float),
                               np.zeros(z.size), np.ascontiguousarray(layers), (lo, hi))
    atm = get_atmosphere(name)
    pp = atm._log_pchip  # rows: ln p, ln rho, ln n, ln n_O3 (workbench.atmosphere)
    z = np.ascontiguousarray(pp.x, dtype=float)
    return AtmosphereTable(name, K.ATM_PPOLY, z, np.ascontiguousarray(pp.c[:, :, 1]),
                           np.ascontiguousarray(pp.c[:, :, 3]),
                           np.ascontiguousarray(atm._temperature, dtype=float),
                           np.zeros((4, 1)), tuple(float(v) for v in atm.altitude_range_m))


def _table(atmosphere) -> AtmosphereTable:
    return atmosphere if isinstance(atmosphere, AtmosphereTable) else _table_from_name(atmosphere)


# ==========================================================================================
# the problem
# ==========================================================================================
@dataclass
class PointMassProblem:
    """Per-sample inputs of a point-mass trajectory batch, SI units, arrays broadcasting to (n,).

    ``atmosphere`` is a name or an :class:`AtmosphereTable` (tests pass synthetic ones).
    NaN ``lift_coefficient`` = level-flight trim at the equilibrium at ``reference_altitude``
    (at burnout where there is none); NaN ``time_step`` = :func:`default_time_step`; NaN
    ``energy_density`` / ``air_density`` = no paper-mode override; NaN ``inlet_recovery`` =
    MIL-E-5008B.
    """

    thrust: str = "paper"
    centrifugal_relief: bool = True
    atmosphere: object = "us-standard"
    mass: np.ndarray = 20.0
    reference_area: np.ndarray = 0.05
    capture_area: np.ndarray = 0.05
    drag_coefficient: np.ndarray = 0.001
    induced_drag_factor: np.ndarray = 0.0
    efficiency: np.ndarray = 0.9
    inlet_recovery: np.ndarray = np.nan
    combustion_efficiency: np.ndarray = 1.0
    nozzle_efficiency: np.ndarray = 1.0
    ozone_scale: np.ndarray = 1.0
    energy_density: np.ndarray = np.nan
    air_density: np.ndarray = np.nan
    reference_altitude: np.ndarray = 30e3
    lift_coefficient: np.ndarray = np.nan
    initial_altitude: np.ndarray = 30e3
    initial_speed: np.ndarray = 950.0
    initial_flight_path: np.ndarray = math.radians(70.0)
    duration: np.ndarray = 3600.0
    time_step: np.ndarray = np.nan
    output_interval: float = 10.0

    _ARRAYS = ("mass", "reference_area", "capture_area", "drag_coefficient",
               "induced_drag_factor", "efficiency", "inlet_recovery", "combustion_efficiency",
               "nozzle_efficiency", "ozone_scale", "energy_density", "air_density",
               "reference_altitude", "lift_coefficient", "initial_altitude", "initial_speed",
               "initial_flight_path", "duration", "time_step")

    @classmethod
    def from_inputs(cls, x) -> "PointMassProblem":
        """From registry-named inputs (``core.ResolvedInputs`` or a mapping): km -> m,
        degrees -> radians."""
        return cls(
            thrust=x["thrust"], centrifugal_relief=bool(x["centrifugal_relief"]),
            atmosphere=x["atmosphere"], mass=x["mass_kg"], reference_area=x["reference_area_m2"],
            capture_area=x["capture_area_m2"], drag_coefficient=x["drag_coefficient"],
            induced_drag_factor=x["induced_drag_factor"], efficiency=x["efficiency"],
            inlet_recovery=x["inlet_recovery"], combustion_efficiency=x["combustion_efficiency"],
            nozzle_efficiency=x["nozzle_efficiency"], ozone_scale=x["ozone_scale"],
            energy_density=x["energy_density"], air_density=x["air_density"],
            reference_altitude=np.asarray(x["altitude_km"], float) * 1e3,
            lift_coefficient=x["lift_coefficient"],
            initial_altitude=np.asarray(x["initial_altitude_km"], float) * 1e3,
            initial_speed=x["initial_speed"],
            initial_flight_path=np.radians(np.asarray(x["initial_flight_path_deg"], float)),
            duration=x["duration_s"], time_step=x["time_step_s"],
            output_interval=float(np.asarray(x["output_interval_s"], float).reshape(-1)[0]),
        )

    @property
    def table(self) -> AtmosphereTable:
        return _table(self.atmosphere)

    def arrays(self) -> dict[str, np.ndarray]:
        """The per-sample arrays broadcast to (n,)."""
        vals = {k: np.asarray(getattr(self, k), dtype=float) for k in self._ARRAYS}
        n = np.broadcast_shapes(*(v.shape for v in vals.values()), (1,))[0]
        return {k: np.broadcast_to(v.reshape(-1) if v.ndim else v, (n,)).astype(float)
                for k, v in vals.items()}


@dataclass
class Equilibrium:
    """Level-flight equilibrium at the reference altitude, per sample.

    ``speed`` V* [m/s] (0 / NaN where none; ``status`` as :class:`flight.Envelope`),
    ``lift_coefficient`` the trim there [-], and the local atmosphere: ``density``,
    ``energy_density``, ``temperature``, ``dlnrho_dh`` [1/m], ``dln_e_dh`` [1/m].
    """

    speed: np.ndarray
    status: np.ndarray
    lift_coefficient: np.ndarray
    density: np.ndarray
    energy_density: np.ndarray
    temperature: np.ndarray
    dlnrho_dh: np.ndarray
    dln_e_dh: np.ndarray
    condition: flight.FlightCondition


def local_condition(problem: PointMassProblem, a: dict, altitude) -> flight.FlightCondition:
    """The steady :class:`~workbench.physics.flight.FlightCondition` at ``altitude`` [m]."""
    table = problem.table
    f_rho, f_e = table.factors(a["reference_altitude"], a["ozone_scale"], a["energy_density"],
                               a["air_density"])
    rho, e, temp = table.evaluate(altitude, f_rho, f_e)
    return flight.FlightCondition(
        thrust=problem.thrust, centrifugal_relief=problem.centrifugal_relief,
        altitude=np.asarray(altitude, float), density=rho, temperature=temp,
        pressure=rho * GAS_CONSTANT_AIR * temp,  # enters the ramjet only through NaN checks
        speed_of_sound=np.sqrt(GAMMA * GAS_CONSTANT_AIR * temp), energy_density=e,
        specific_energy=e / rho, mass=a["mass"], reference_area=a["reference_area"],
        capture_area=a["capture_area"], drag_coefficient=a["drag_coefficient"],
        induced_drag_factor=a["induced_drag_factor"], efficiency=a["efficiency"],
        inlet_recovery=a["inlet_recovery"], combustion_efficiency=a["combustion_efficiency"],
        nozzle_efficiency=a["nozzle_efficiency"],
    )


def equilibrium(problem: PointMassProblem, arrays: dict | None = None) -> Equilibrium:
    """Level-flight equilibrium at ``reference_altitude`` (V* = sustainable speed) per sample."""
    a = problem.arrays() if arrays is None else arrays
    h = a["reference_altitude"]
    cond = local_condition(problem, a, h)
    env = flight.envelope(cond)
    v = env.max_speed
    ok = np.isfinite(v) & (v > 0)
    with np.errstate(all="ignore"):
        cl = np.where(ok, cond.lift_coefficient_at(np.where(ok, v, 1.0)), np.nan)
    table = problem.table
    labels = np.array(list(registry.STATUS), dtype=object)  # code -> status name
    return Equilibrium(v, labels[env.status], cl, cond.density, cond.energy_density, cond.temperature,
                       table.dlnrho_dh(h), table.dln_ozone_dh(h), cond)


def default_time_step(speed, altitude, dlnrho_dh):
    """Default RK4 step [s]: T_p / :data:`STEPS_PER_PERIOD`, bounded to
    :data:`TIME_STEP_BOUNDS`.

    T_p = 2 pi / omega with omega^2 = 2 g^2/V^2 + g/H_rho (Lanchester's phugoid plus the
    density-gradient spring, Etkin section 9.4; physics notes section 8), g = g(h),
    1/H_rho = -d ln(rho)/dh (0 if the density grows with height).
    """
    g = flight.gravity(altitude)
    inv_h = np.maximum(-np.asarray(dlnrho_dh, float), 0.0)
    omega = np.sqrt(2.0 * g * g / np.asarray(speed, float) ** 2 + g * inv_h)
    return np.clip(2.0 * np.pi / omega / STEPS_PER_PERIOD, *TIME_STEP_BOUNDS)


def point_mass_derivatives(state, problem: PointMassProblem, arrays=None, factors=None,
                           lift_coefficient=None):
    """Time derivatives of (x, h, V, gamma) for arrays of states (numpy).

    ``state`` is (x [m], h [m], V [m/s], gamma [rad]), each broadcasting to (n,). Equations in
    the module docstring; thrust from :mod:`workbench.physics.thrust` at the local
    atmosphere. Used by the numpy engine and the ``solve_ivp`` reference of the benchmark.
    """
    a = problem.arrays() if arrays is None else arrays
    table = problem.table
    f_rho, f_e = factors if factors is not None else table.factors(
        a["reference_altitude"], a["ozone_scale"], a["energy_density"], a["air_density"])
    cl = a["lift_coefficient"] if lift_coefficient is None else lift_coefficient
    _x, h, v, gam = state
    return _rhs_numpy(problem.thrust, problem.centrifugal_relief, table, h, v, gam, f_rho, f_e,
                      a["capture_area"], a["efficiency"], a["inlet_recovery"],
                      a["combustion_efficiency"], a["nozzle_efficiency"], a["mass"],
                      a["reference_area"], a["drag_coefficient"], a["induced_drag_factor"], cl)


def _thrust_numpy(model, rho, e, temp, v, ac, eta, pi_d, eta_b, eta_n):
    if model == "paper":
        return thrust_models.thrust_paper(eta, e, ac)
    q = e / rho
    if model == "energy":
        return thrust_models.thrust_energy(rho, v, ac, eta, q)
    a = np.sqrt(GAMMA * GAS_CONSTANT_AIR * temp)
    # The pressure argument only propagates NaN (it cancels from the thrust): pass rho R T.
    return thrust_models.thrust_ramjet(temp, rho * GAS_CONSTANT_AIR * temp, rho, v / a, ac, q,
                                       inlet_recovery=pi_d, combustion_efficiency=eta_b,
                                       nozzle_efficiency=eta_n)


def _rhs_numpy(model, relief, table, h, v, gam, f_rho, f_e, ac, eta, pi_d, eta_b, eta_n, mass,
               sref, cd0, k, cl):
    rho, e, temp = table.evaluate(h, f_rho, f_e)
    thrust = _thrust_numpy(model, rho, e, temp, v, ac, eta, pi_d, eta_b, eta_n)
    return K.point_mass_core(h, v, gam, rho, thrust, mass, sref, cd0, k, cl, relief)


# ==========================================================================================
# preparation: trim, time step, parameter matrix
# ==========================================================================================
@dataclass
class Prepared:
    """Everything the engines need (built by :func:`prepare`)."""

    problem: PointMassProblem
    arrays: dict
    P: np.ndarray
    n_steps: np.ndarray
    out_every: np.ndarray
    n_out_i: np.ndarray
    n_out: int
    time: np.ndarray
    h_top: float
    equilibrium: Equilibrium | None
    lift_coefficient: np.ndarray
    time_step: np.ndarray

    @property
    def n(self) -> int:
        return self.P.shape[0]


def prepare(problem: PointMassProblem) -> Prepared:
    """Resolve the trim, the time step and the output grid of every sample."""
    a = problem.arrays()
    n = a["mass"].shape[0]
    table = problem.table
    f_rho, f_e = table.factors(a["reference_altitude"], a["ozone_scale"], a["energy_density"],
                               a["air_density"])
    need_eq = np.isnan(a["lift_coefficient"]) | np.isnan(a["time_step"])
    eq = equilibrium(problem, a) if need_eq.any() else None

    cl = a["lift_coefficient"].copy()
    if np.isnan(cl).any():
        # Trim at the burnout state where there is no equilibrium (documented choice).
        cond0 = local_condition(problem, a, a["initial_altitude"])
        with np.errstate(all="ignore"):
            cl0 = cond0.lift_coefficient_at(a["initial_speed"])
        cl = np.where(np.isnan(cl), np.where(np.isfinite(eq.lift_coefficient), eq.lift_coefficient,
                                             cl0), cl)

    interval = float(problem.output_interval)
    dt_req = a["time_step"].copy()
    if np.isnan(dt_req).any():
        v_eq = np.where(np.isfinite(eq.speed) & (eq.speed > 0), eq.speed, np.inf)
        v_ref = np.minimum(a["initial_speed"], v_eq)
        dt_def = default_time_step(v_ref, a["reference_altitude"], eq.dlnrho_dh)
        dt_req = np.where(np.isnan(dt_req), dt_def, dt_req)
    out_every = np.maximum(np.ceil(interval / dt_req - 1e-9), 1).astype(np.int64)
    dt = interval / out_every
    dur = a["duration"]
    n_steps = np.maximum(np.ceil(dur / dt - 1e-9), 1).astype(np.int64)
    n_out_i = (np.floor(dur / interval + 1e-9) + 1).astype(np.int64)
    n_out = int(n_out_i.max()) if n else 1

    P = np.empty((n, K.N_PARAMS))
    cols = {K.P_MASS: a["mass"], K.P_SREF: a["reference_area"], K.P_AC: a["capture_area"],
            K.P_CD0: a["drag_coefficient"], K.P_K: a["induced_drag_factor"], K.P_CL: cl,
            K.P_ETA: a["efficiency"], K.P_PID: a["inlet_recovery"],
            K.P_ETAB: a["combustion_efficiency"], K.P_ETAN: a["nozzle_efficiency"],
            K.P_RHOF: f_rho, K.P_EF: f_e, K.P_H0: a["initial_altitude"],
            K.P_V0: a["initial_speed"], K.P_GAM0: a["initial_flight_path"], K.P_DT: dt,
            K.P_DUR: dur}
    for j, col in cols.items():
        P[:, j] = col
    h_top = min(TOP_ALTITUDE, table.altitude_range[1])
    return Prepared(problem, a, P, n_steps, out_every, n_out_i, n_out,
                    np.arange(n_out) * interval, h_top, eq, cl, dt)


# ==========================================================================================
# engines
# ==========================================================================================
@dataclass
class _Raw:
    y: np.ndarray
    t_end: np.ndarray
    status: np.ndarray
    ext_t: np.ndarray
    ext_h: np.ndarray
    n_ext: np.ndarray
    series_h: np.ndarray | None
    series_v: np.ndarray | None
    series_a: np.ndarray | None


def _allocate(n, n_out, store):
    shape = (n, n_out) if store else (1, 1)
    return _Raw(np.empty((n, 4)), np.empty(n), np.empty(n, np.int8),
                np.full((n, N_EXTREMA), np.nan), np.full((n, N_EXTREMA), np.nan),
                np.zeros(n, np.int64), np.full(shape, np.nan), np.full(shape, np.nan),
                np.full(shape, np.nan))


def _run_numba(prep: Prepared, sl: slice, raw: _Raw, store: bool):
    table = prep.problem.table
    kind, z, c_rho, c_o3, t_lev, layers, lo, hi = table.kernel_args()
    series = (raw.series_h[sl], raw.series_v[sl], raw.series_a[sl]) if store else (
        raw.series_h, raw.series_v, raw.series_a)
    K.integrate_point_mass(
        np.ascontiguousarray(prep.P[sl]), prep.n_steps[sl], prep.out_every[sl], prep.n_out_i[sl],
        K.THRUST_CODES[prep.problem.thrust], bool(prep.problem.centrifugal_relief), kind, z,
        c_rho, c_o3, t_lev, layers, lo, hi, prep.h_top, AMPLITUDE_FLOOR, AMPLITUDE_FLOOR_REL,
        raw.y[sl], raw.t_end[sl], raw.status[sl], raw.ext_t[sl], raw.ext_h[sl], raw.n_ext[sl],
        *series, store)


def _hermite_extremum_numpy(h0, h1, d0, d1):
    """Vectorised :func:`workbench.physics._kernels.hermite_extremum` (same arithmetic)."""
    dh = h1 - h0
    a = 3.0 * d0 + 3.0 * d1 - 6.0 * dh
    b = 6.0 * dh - 4.0 * d0 - 2.0 * d1
    c = d0
    with np.errstate(all="ignore"):
        s = d0 / (d0 - d1)
        disc = b * b - 4.0 * a * c
        quad = (a != 0.0) & (disc >= 0.0)
        sq = np.sqrt(np.where(quad, disc, 0.0))
        qq = np.where(b >= 0.0, -0.5 * (b + sq), -0.5 * (b - sq))
        r1 = qq / a
        r2 = np.where(qq != 0.0, c / qq, -1.0)
        r1_ok = quad & (r1 >= 0.0) & (r1 <= 1.0)
        r2_ok = quad & ~r1_ok & (r2 >= 0.0) & (r2 <= 1.0)
        s = np.where(r1_ok, r1, np.where(r2_ok, r2, s))
        lin = (a == 0.0) & (b != 0.0)
        r = -c / b
        s = np.where(lin & (r >= 0.0) & (r <= 1.0), r, s)
    s2 = s * s
    s3 = s2 * s
    val = ((2.0 * s3 - 3.0 * s2 + 1.0) * h0 + (s3 - 2.0 * s2 + s) * d0
           + (-2.0 * s3 + 3.0 * s2) * h1 + (s3 - s2) * d1)
    return s, val


def _run_numpy(prep: Prepared, sl: slice, raw: _Raw, store: bool):
    """Pure-numpy engine: the kernel's algorithm, vectorised over the samples of ``sl``."""
    pb = prep.problem
    table = pb.table
    P = prep.P[sl]
    n = P.shape[0]
    col = lambda j: P[:, j]  # noqa: E731
    model, relief = pb.thrust, pb.centrifugal_relief
    args = (col(K.P_RHOF), col(K.P_EF), col(K.P_AC), col(K.P_ETA), col(K.P_PID), col(K.P_ETAB),
            col(K.P_ETAN), col(K.P_MASS), col(K.P_SREF), col(K.P_CD0), col(K.P_K), col(K.P_CL))

    def rhs(h, v, g):
        return _rhs_numpy(model, relief, table, h, v, g, *args)

    n_steps, every, n_out_i = prep.n_steps[sl], prep.out_every[sl], prep.n_out_i[sl]
    dt, dur = col(K.P_DT), col(K.P_DUR)
    x = np.zeros(n)
    h = col(K.P_H0).copy()
    v = col(K.P_V0).copy()
    gam = col(K.P_GAM0).copy()
    status = np.zeros(n, np.int8)
    t_stop = dur.copy()
    running = np.ones(n, bool)
    ext_t, ext_h, n_ext = raw.ext_t[sl], raw.ext_h[sl], raw.n_ext[sl]
    n_ext[:] = 0
    last_h = np.zeros(n)
    max_amp = np.zeros(n)
    settled = np.zeros(n, bool)
    rows = np.arange(n)
    if store:
        s_h, s_v, s_a = raw.series_h[sl], raw.series_v[sl], raw.series_a[sl]

        def record(idx, j):
            _r, _e, temp = table.evaluate(h[idx], col(K.P_RHOF)[idx], col(K.P_EF)[idx])
            s_h[idx, j] = h[idx]
            s_v[idx, j] = v[idx]
            s_a[idx, j] = np.sqrt(GAMMA * GAS_CONSTANT_AIR * temp)

        record(rows, 0)

    with np.errstate(all="ignore"):
        k1x, k1h, k1v, k1g = rhs(h, v, gam)
        for step in range(int(n_steps.max()) if n else 0):
            run = running & (step < n_steps)
            if not run.any():
                break
            t = step * dt
            hs = np.where(step < n_steps - 1, dt, dur - t)
            half = 0.5 * hs
            k2x, k2h, k2v, k2g = rhs(h + half * k1h, v + half * k1v, gam + half * k1g)
            k3x, k3h, k3v, k3g = rhs(h + half * k2h, v + half * k2v, gam + half * k2g)
            k4x, k4h, k4v, k4g = rhs(h + hs * k3h, v + hs * k3v, gam + hs * k3g)
            sixth = hs / 6.0
            xn = x + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            hn = h + sixth * (k1h + 2.0 * k2h + 2.0 * k3h + k4h)
            vn = v + sixth * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            gn = gam + sixth * (k1g + 2.0 * k2g + 2.0 * k3g + k4g)

            finite = (np.isfinite(xn) & np.isfinite(hn) & np.isfinite(vn) & np.isfinite(gn)
                      & (vn > 0.0))
            div = run & ~finite
            if div.any():
                status[div] = K.K_DIVERGED
                t_stop[div] = t[div]
                running[div] = False
            hit = run & finite & ((hn <= 0.0) | (hn > prep.h_top))
            if hit.any():
                crash = hn <= 0.0
                target = np.where(crash, 0.0, prep.h_top)
                f = (h - target) / (h - hn)
                x = np.where(hit, x + f * (xn - x), x)
                v = np.where(hit, v + f * (vn - v), v)
                gam = np.where(hit, gam + f * (gn - gam), gam)
                h = np.where(hit, target, h)
                t_stop = np.where(hit, t + f * hs, t_stop)
                status[hit] = np.where(crash[hit], K.K_CRASHED, K.K_ESCAPED)
                running[hit] = False
            ok = run & finite & ~hit
            n1x, n1h, n1v, n1g = rhs(hn, vn, gn)

            ext = ok & (((k1h > 0.0) & (n1h <= 0.0)) | ((k1h < 0.0) & (n1h >= 0.0)))
            if ext.any():
                idx = np.flatnonzero(ext & ~settled)
                if idx.size:
                    s, he = _hermite_extremum_numpy(h[idx], hn[idx], hs[idx] * k1h[idx],
                                                    hs[idx] * n1h[idx])
                    te = t[idx] + s * hs[idx]
                    first = n_ext[idx] == 0
                    amp = np.abs(he - last_h[idx])
                    small = ~first & (amp < np.maximum(AMPLITUDE_FLOOR,
                                                       AMPLITUDE_FLOOR_REL * max_amp[idx]))
                    settled[idx[small]] = True
                    keep = ~small
                    rec = idx[keep]
                    max_amp[rec] = np.where(~first[keep] & (amp[keep] > max_amp[rec]),
                                            amp[keep], max_amp[rec])
                    j = n_ext[rec] % N_EXTREMA
                    ext_t[rec, j] = te[keep]
                    ext_h[rec, j] = he[keep]
                    n_ext[rec] += 1
                    last_h[rec] = he[keep]

            x = np.where(ok, xn, x)
            h = np.where(ok, hn, h)
            v = np.where(ok, vn, v)
            gam = np.where(ok, gn, gam)
            k1x = np.where(ok, n1x, k1x)
            k1h = np.where(ok, n1h, k1h)
            k1v = np.where(ok, n1v, k1v)
            k1g = np.where(ok, n1g, k1g)
            if store:
                jj = (step + 1) // every
                due = ok & ((step + 1) % every == 0) & (jj < n_out_i)
                if due.any():
                    idx = np.flatnonzero(due)
                    record(idx, jj[idx])

    raw.y[sl] = np.stack([x, h, v, gam], axis=1)
    raw.t_end[sl] = t_stop
    raw.status[sl] = status


def integrate(prep: Prepared, engine: str = "numba", store: bool = False,
              chunk_size: int = CHUNK_SIZE, threads: int = 2) -> _Raw:
    """Run an engine over all samples of ``prep`` in chunks of ``chunk_size``."""
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    n = prep.n
    raw = _allocate(n, prep.n_out, store)
    slices = [slice(i, min(i + chunk_size, n)) for i in range(0, n, chunk_size)]
    if engine == "numba":
        for sl in slices:  # the kernel is parallel over samples itself
            _run_numba(prep, sl, raw, store)
    elif len(slices) > 1 and threads > 1:
        with ThreadPoolExecutor(max_workers=threads) as pool:
            list(pool.map(lambda sl: _run_numpy(prep, sl, raw, store), slices))
    else:
        for sl in slices:
            _run_numpy(prep, sl, raw, store)
    return raw


# ==========================================================================================
# damping from the extrema buffers
# ==========================================================================================
def damping_from_extrema(ext_t, ext_h, n_ext):
    """Damping ratio, period and mean altitude from ring buffers of altitude extrema.

    Parameters
    ----------
    ext_t, ext_h : (n, K) arrays
        Times [s] and altitudes [m] of extrema, as ring buffers (entry ``m % K`` is the m-th).
    n_ext : (n,) int
        Extrema recorded per sample.

    Returns
    -------
    zeta, period, h_eq, enough : arrays (n,)
        zeta = delta/sqrt(4 pi^2 + delta^2) with delta the mean log ratio of peak-to-trough
        amplitudes one full cycle apart (2 ln(A_0/A_1) with only 3 extrema); the period
        2 (t_M - t_0)/M; h_eq the mean of the peak-to-trough midpoints [m], over the last odd
        number W <= K of extrema (M = W - 1 half cycles); ``enough`` = at least 3 extrema.
    """
    ext_t = np.asarray(ext_t, float)
    ext_h = np.asarray(ext_h, float)
    n_ext = np.asarray(n_ext, np.int64)
    n, kk = ext_t.shape
    cnt = np.minimum(n_ext, kk)
    w = np.where(cnt % 2 == 1, cnt, cnt - 1)
    enough = cnt >= 3
    w = np.where(enough, w, 0)
    m_idx = np.arange(kk)[None, :]
    valid = m_idx < w[:, None]
    pos = (n_ext[:, None] - w[:, None] + m_idx) % kk
    rows = np.arange(n)[:, None]
    tt = np.where(valid, ext_t[rows, pos], np.nan)
    hh = np.where(valid, ext_h[rows, pos], np.nan)
    with np.errstate(all="ignore"):
        amp = np.abs(np.diff(hh, axis=1))            # (n, K-1), NaN beyond M
        mid = 0.5 * (hh[:, 1:] + hh[:, :-1])
        full = np.log(amp[:, :-2] / amp[:, 2:])      # ln(A_j / A_{j+2})
        cnt_full = np.sum(np.isfinite(full), axis=1)
        delta_full = np.nansum(np.where(np.isfinite(full), full, 0.0), axis=1) / cnt_full
        delta_half = 2.0 * np.log(amp[:, 0] / amp[:, 1])
        delta = np.where(cnt_full > 0, delta_full, delta_half)
        zeta = delta / np.sqrt(4.0 * np.pi ** 2 + delta ** 2)
        last = np.maximum(w - 1, 0)
        t_last = tt[np.arange(n), last]
        period = 2.0 * (t_last - tt[:, 0]) / (w - 1)
        fin = np.isfinite(mid)
        h_eq = np.where(fin, mid, 0.0).sum(axis=1) / fin.sum(axis=1)
    nan = np.full(n, np.nan)
    return (np.where(enough, zeta, nan), np.where(enough, period, nan),
            np.where(enough, h_eq, nan), enough)


# ==========================================================================================
# the public entry point
# ==========================================================================================
@dataclass
class TrajectoryResult:
    """Result of :func:`simulate`.

    Attributes
    ----------
    outputs : dict of str to (n,) arrays
        :data:`SCALAR_OUTPUTS` in registry units (km for altitudes and range).
    status : (n,) array of str
        ``ok``, ``no-oscillation``, ``crashed``, ``escaped`` or ``diverged``.
    time : (n_time,) [s]
        Output times k * output_interval within the longest duration.
    series : dict of str to (n, n_time) arrays
        ``altitude_km`` [km] and ``mach`` [-] when stored; NaN after an event (the flight has
        ended; the frozen state is in ``final_state`` and the scalar outputs) and beyond a
        sample's duration.
    lift_coefficient, time_step : (n,) arrays
        The C_L flown and the RK4 step used [s].
    final_state : (n, 4) array
        x [m], h [m], V [m/s], gamma [rad] at the end.
    extrema : tuple
        (ext_t, ext_h, n_ext) ring buffers.
    """

    outputs: dict
    status: np.ndarray
    time: np.ndarray
    series: dict
    lift_coefficient: np.ndarray
    time_step: np.ndarray
    final_state: np.ndarray
    extrema: tuple = field(repr=False, default=())


def simulate(problem: PointMassProblem, *, engine: str = "numba", store=(),
             chunk_size: int = CHUNK_SIZE, threads: int = 2) -> TrajectoryResult:
    """Fly every sample of ``problem`` and measure the phugoid damping.

    Parameters
    ----------
    problem : PointMassProblem
    engine : {"numba", "numpy"}
        Fused compiled kernel (default) or the pure-numpy path (same numbers).
    store : iterable of str
        Time series to keep: ``"altitude_km"``, ``"mach"``.
    chunk_size : int
        Samples integrated at once (bounds memory; results do not depend on it).
    threads : int
        Concurrent chunks of the numpy engine.

    Returns
    -------
    TrajectoryResult
    """
    store = tuple(store)
    for name in store:
        if name not in SERIES_OUTPUTS:
            raise ValueError(f"unknown time series {name!r}; one of {SERIES_OUTPUTS}")
    prep = prepare(problem)
    raw = integrate(prep, engine, bool(store), chunk_size, threads)
    return _finish(prep, raw, store)


def _finish(prep: Prepared, raw: _Raw, store) -> TrajectoryResult:
    return _finish_common(prep, raw, store, altitude=raw.y[:, 1], speed=raw.y[:, 2],
                          ground_range=raw.y[:, 0])


def _finish_common(prep: Prepared, raw: _Raw, store, altitude, speed,
                   ground_range) -> TrajectoryResult:
    """Outputs and statuses from the raw kernel results (shared with the rigid body)."""
    zeta, period, h_eq, enough = damping_from_extrema(raw.ext_t, raw.ext_h, raw.n_ext)
    status = np.array([_KERNEL_STATUS[int(s)] for s in range(4)], dtype=object)[raw.status]
    event = status != "ok"
    status = np.where(~event & ~enough, "no-oscillation", status)
    bad = status != "ok"
    zeta, period, h_eq = (np.where(bad, np.nan, a) for a in (zeta, period, h_eq))
    table = prep.problem.table
    f_rho, f_e = prep.P[:, K.P_RHOF], prep.P[:, K.P_EF]
    _rho, _e, temp = table.evaluate(altitude, f_rho, f_e)
    a_end = np.sqrt(GAMMA * GAS_CONSTANT_AIR * temp)
    outputs = {
        "trajectory_damping": zeta,
        "oscillation_period_s": period,
        "equilibrium_altitude_km": h_eq / 1e3,
        "final_mach": speed / a_end,
        "range_km": ground_range / 1e3,
        "flight_time_s": raw.t_end.copy(),
    }
    series = {}
    if "altitude_km" in store:
        series["altitude_km"] = raw.series_h / 1e3
    if "mach" in store:
        series["mach"] = raw.series_v / raw.series_a
    return TrajectoryResult(outputs, status.astype(str), prep.time, series, prep.lift_coefficient,
                            prep.time_step, raw.y, (raw.ext_t, raw.ext_h, raw.n_ext))
