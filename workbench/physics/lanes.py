"""Lock-step SIMD lanes for the point-mass trajectory engine: branch-free elementary functions
and the right-hand side of :func:`workbench.physics.motion.point_mass_rhs` for 16 samples.

:func:`workbench.physics.motion.integrate` flies the point mass over an AFGL (piecewise
cubic) atmosphere in groups of :data:`LANES` samples. Every quantity of a group is a row of
16 numbers in one flat buffer (:data:`ROW_NAMES`), and every RK4 stage is a few
straight-line loops ``for l in range(LANES)`` that LLVM compiles to AVX2 vector code (4
doubles per ``ymm`` register, 4 registers per row). Such a loop vectorises only if it calls
no library function: numba here has no SVML, so ``math.exp`` / ``math.sin`` in a loop keep
it scalar. This module therefore writes exp, sin and cos in plain arithmetic:

* :func:`lane_exp`: x = k ln 2 + r, k = round(x / ln 2) (the 1.5 2^52 shifter),
  r = (x - k ln2_hi) - k ln2_lo (Cody-Waite, ln2_hi with 21 trailing zero bits, so k ln2_hi
  is exact), exp(r) = 1 + (r + r^2 P(r)) with P the Taylor series of (e^r - 1 - r)/r^2 to
  degree 12 (truncation below 1e-18 on |r| <= ln2/2; evaluated by Estrin's scheme, whose
  short dependency chains ran 1.5x faster than Horner's), times 2^k built from its bits.
  Valid for |x| < :data:`EXP_LIMIT` = 708 (no overflow or subnormal result); max error
  1 ulp against ``numpy.exp`` (``tests/test_lanes.py``).
* :func:`lane_sincos`: x = k pi/2 + r, k = round(2 x / pi), r = ((x - k p1) - k p2) - k p3
  (pi/2 = p1 + p2 + p3, p1 and p2 of 33 bits: k p1 and k p2 exact for |k| < 2^20), then the
  fdlibm kernels (``__kernel_sin`` / ``__kernel_cos``, minimax on |r| <= pi/4) and the
  quadrant k mod 4 by selects. Valid for |x| < :data:`TRIG_LIMIT` = 1e5 rad; max error
  against ``numpy.sin`` / ``numpy.cos`` 1 ulp for |x| <= 100 rad (flight-path angles stay
  within [-pi, pi]), 2 ulps up to 1e5 rad (``tests/test_lanes.py``).

A lane whose exp arguments or flight-path angle leave those ranges (a non-finite state, an
empty ozone layer with ln n_O3 = -inf, ...) is flagged by :func:`lane_point_mass_rhs`, and
the caller evaluates that lane again with the scalar :func:`~workbench.physics.motion.\
point_mass_rhs` (libm), so its result is the scalar engine's. Every other operation is the
scalar right-hand side's, in the same order, without fast-math flags (no FMA contraction):
a lane's numbers depend only on its own inputs, never on its position in the group or on the
other lanes, and differ from the scalar engine only by the ulps of exp, sin and cos.
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from workbench.physics import equations as eq
from workbench.physics.constants import EARTH_RADIUS

__all__ = ["LANES", "EXP_LIMIT", "TRIG_LIMIT", "ROW_NAMES", "N_RHS_ROWS", "lane_exp",
           "lane_sincos", "lane_point_mass_rhs", "load_parameters", "reset_intervals"]

#: Samples flown in lock step (LLVM vectorises the 16-lane loops fully; at 8 it did not).
LANES = 16
#: |x| below which :func:`lane_exp` is used (beyond: the scalar fallback).
EXP_LIMIT = 708.0
#: |x| [rad] below which :func:`lane_sincos` is used (beyond: the scalar fallback).
TRIG_LIMIT = 1e5

#: Rows of the lane buffer that :func:`lane_point_mass_rhs` reads and writes: the stage
#: input (x, h, V, gamma), the derivatives, the speed of sound and load factor, the per-lane
#: parameters (:data:`workbench.physics.motion.PARAMS` fields), the cached atmosphere interval
#: (its ends, T and dT/dh, the cubics of ln rho and ln n_O3) and temporaries.
ROW_NAMES = ("x", "h", "v", "gamma", "dx", "dh", "dv", "dgamma", "sound", "load", "h_clamped",
             "bad", "mass", "reference_area", "capture_area", "drag_coefficient",
             "induced_drag_factor", "lift_coefficient", "efficiency", "inlet_recovery",
             "combustion_efficiency", "nozzle_efficiency", "density_factor", "energy_factor",
             "z_lo", "z_hi", "t_lo", "t_slope", "rho_c0", "rho_c1", "rho_c2", "rho_c3",
             "o3_c0", "o3_c1", "o3_c2", "o3_c3", "rho", "e", "temperature", "thrust", "sin",
             "cos")
(R_X, R_H, R_V, R_G, R_DX, R_DH, R_DV, R_DG, R_SOUND, R_LOAD, R_HC, R_BAD, R_MASS, R_SREF,
 R_AC, R_CD0, R_KI, R_CL, R_ETA, R_PID, R_ETAB, R_ETAN, R_FRHO, R_FE, R_ZLO, R_ZHI, R_TLO,
 R_TSL, R_CR0, R_CR1, R_CR2, R_CR3, R_CO0, R_CO1, R_CO2, R_CO3, R_RHO, R_E, R_TEMP, R_THRUST,
 R_SIN, R_COS) = (k * 16 for k in range(len(ROW_NAMES)))
#: Rows used by this module; the integrator's own rows follow. The buffer is flat: row
#: ``R`` (a multiple of 16) of lane ``l`` is ``w[R + l]``, so that the compiler sees
#: constant distances between rows and vectorises without run-time alias checks.
N_RHS_ROWS = len(ROW_NAMES)

_jit = njit(cache=True, error_model="numpy", inline="always")


# ---- bits ------------------------------------------------------------------------------------
@intrinsic
def _bits(typingctx, x):
    """The IEEE-754 bits of a float64 as an int64 (an LLVM bitcast; vectorises)."""
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return sig, codegen


@intrinsic
def _from_bits(typingctx, x):
    """The float64 whose IEEE-754 bits are the int64 ``x`` (an LLVM bitcast)."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


# ---- exp, sin, cos ---------------------------------------------------------------------------
_SHIFTER = 6755399441055744.0  # 1.5 * 2^52: x + _SHIFTER - _SHIFTER rounds x to an integer
_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # fdlibm ln2_hi (trailing zeros: k ln2_hi exact)
_LN2_LO = 1.90821492927058770002e-10
_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e+00  # fdlibm: first 33 bits of pi/2
_PIO2_2 = 6.07710050630396597660e-11  # next 33 bits
_PIO2_3 = 2.02226624879595063154e-21  # the rest (pio2_2t)
# 1/n! for the Taylor series of (e^r - 1 - r)/r^2 = sum_n r^(n-2)/n!, n = 2..14
(_E2, _E3, _E4, _E5, _E6, _E7, _E8, _E9, _E10, _E11, _E12, _E13, _E14) = (
    1.0 / math.factorial(n) for n in range(2, 15))


@_jit
def lane_exp(x):
    """e^x for |x| < :data:`EXP_LIMIT`, branch-free (module docstring); max error 1 ulp.

    Outside that range the result is meaningless (the caller falls back to ``math.exp``).
    """
    t = x * _LOG2E + _SHIFTER
    kf = t - _SHIFTER
    r = (x - kf * _LN2_HI) - kf * _LN2_LO
    # P(r) by Estrin's scheme: a dependency chain of 4 multiply-adds instead of Horner's 12
    r2 = r * r
    r4 = r2 * r2
    r8 = r4 * r4
    b0 = (_E2 + _E3 * r) + (_E4 + _E5 * r) * r2
    b1 = (_E6 + _E7 * r) + (_E8 + _E9 * r) * r2
    b2 = (_E10 + _E11 * r) + (_E12 + _E13 * r) * r2
    p = (b0 + b1 * r4) + (b2 + _E14 * r4) * r8
    er = 1.0 + (r + r2 * p)
    k = _bits(t) - _bits(_SHIFTER)  # round(x / ln 2) as an integer
    return er * _from_bits((k + 1023) << 52)


@_jit
def lane_sincos(x):
    """(sin x, cos x) for |x| < :data:`TRIG_LIMIT` [rad], branch-free (module docstring);
    max error 1 ulp for |x| <= 100, 2 ulps beyond. NaN and inf give NaN; larger |x| are
    meaningless (the caller's fallback)."""
    t = x * _TWO_OVER_PI + _SHIFTER
    kf = t - _SHIFTER
    q = (_bits(t) - _bits(_SHIFTER)) & 3  # quadrant k mod 4
    r = ((x - kf * _PIO2_1) - kf * _PIO2_2) - kf * _PIO2_3
    z = r * r
    # fdlibm __kernel_sin (iy = 0) and __kernel_cos (y = 0)
    ps = (8.33333333332248946124e-03 + z * (-1.98412698298579493134e-04
          + z * (2.75573137070700676789e-06 + z * (-2.50507602534068634195e-08
          + z * 1.58969099521155010221e-10))))
    s = r + (z * r) * (-1.66666666666666324348e-01 + z * ps)
    pc = z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03
              + z * (2.48015872894767294178e-05 + z * (-2.75573143513906633035e-07
              + z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * pc)
    odd = (q & 1) != 0
    sn = c if odd else s
    cs = s if odd else c
    sn = -sn if (q & 2) != 0 else sn
    cs = -cs if ((q + 1) & 2) != 0 else cs
    return sn, cs


# ---- the lane right-hand side ----------------------------------------------------------------
@_jit
def load_parameters(w, l, c):
    """Copy the point-mass fields of the :data:`~workbench.physics.motion.PARAMS` record
    ``c`` into lane ``l`` of the buffer ``w``."""
    w[R_MASS + l] = c.mass
    w[R_SREF + l] = c.reference_area
    w[R_AC + l] = c.capture_area
    w[R_CD0 + l] = c.drag_coefficient
    w[R_KI + l] = c.induced_drag_factor
    w[R_CL + l] = c.lift_coefficient
    w[R_ETA + l] = c.efficiency
    w[R_PID + l] = c.inlet_recovery
    w[R_ETAB + l] = c.combustion_efficiency
    w[R_ETAN + l] = c.nozzle_efficiency
    w[R_FRHO + l] = c.density_factor
    w[R_FE + l] = c.energy_factor


@_jit
def reset_intervals(w, seg):
    """Mark every lane's cached atmosphere interval empty (the next call looks it up)."""
    for l in range(LANES):
        w[R_ZLO + l] = 1.0
        w[R_ZHI + l] = 0.0
        seg[l] = 0


@_jit
def _walk(z, x, i):
    """The interval of :func:`workbench.atmosphere.profiles._segment` (z[i] <= x < z[i+1],
    the last one with its top) found by walking from the interval ``i`` of the previous call
    (h moves by an interval or two at most per stage; a binary search costs more). NaN
    stays at ``i`` (such a lane is evaluated by the scalar fallback anyway)."""
    last = z.shape[0] - 2
    while i < last and x >= z[i + 1]:
        i += 1
    while i > 0 and x < z[i]:
        i -= 1
    return i


@_jit
def _load_interval(w, l, z, c, t_lev, i):
    """Cache interval i of the table (ends, T, dT/dh, the two cubics) in lane l."""
    w[R_ZLO + l] = z[i]
    w[R_ZHI + l] = z[i + 1] if i < z.shape[0] - 2 else 1.0 / 0.0  # the last includes its top
    w[R_TLO + l] = t_lev[i]
    w[R_TSL + l] = (t_lev[i + 1] - t_lev[i]) / (z[i + 1] - z[i])
    w[R_CR0 + l] = c[1, 0, i]
    w[R_CR1 + l] = c[1, 1, i]
    w[R_CR2 + l] = c[1, 2, i]
    w[R_CR3 + l] = c[1, 3, i]
    w[R_CO0 + l] = c[3, 0, i]
    w[R_CO1 + l] = c[3, 1, i]
    w[R_CO2 + l] = c[3, 2, i]
    w[R_CO3 + l] = c[3, 3, i]


@_jit
def lane_point_mass_rhs(model, relief, tab, w, seg, first):
    """:func:`~workbench.physics.motion.point_mass_rhs` for the 16 lanes of ``w``.

    Reads the stage input rows x, h, V, gamma (and the parameter rows), writes the rows
    dx/dt, dh/dt, dV/dt, dgamma/dt and, if ``first`` (the stage whose values the integrator
    records), the speed of sound a = sqrt(gamma_air R T) [m/s] and the load factor
    |L|/(m g(h)); ``model`` is the thrust code, ``relief`` the centrifugal relief, ``tab``
    an AFGL (piecewise-cubic) :meth:`~workbench.atmosphere.AtmosphereTable.args`, ``seg``
    (16,) int64 the lanes' atmosphere intervals.

    Atmosphere per lane (:func:`workbench.atmosphere.profile_point`): h clamped to the table,
    its interval kept while h stays in it (else looked up, scalar, and its coefficients
    cached in the lane's rows), T = T_i + dT/dh (h - z_i), rho = f_rho exp(P_rho(h - z_i)),
    e = f_e exp(P_O3(h - z_i)) with :func:`lane_exp`. Thrust by
    :func:`workbench.physics.equations.thrust` (the ramjet's loop calls libm and stays
    scalar; the paper and energy models vectorise), sin/cos gamma by :func:`lane_sincos`.

    Returns the number of lanes whose exp arguments or gamma left the inline functions'
    ranges; those lanes have ``w[R_BAD + l] = 1`` and their derivatives must be recomputed by
    the caller with the scalar right-hand side.
    """
    _kind, z, c, t_lev, _layers, _k, h_lo, h_hi = tab
    moved = 0
    for l in range(LANES):
        hc = min(max(w[R_H + l], h_lo), h_hi)
        w[R_HC + l] = hc
        moved += 0 if (hc >= w[R_ZLO + l]) & (hc < w[R_ZHI + l]) else 1
    if moved:
        for l in range(LANES):
            hc = w[R_HC + l]
            if not (hc >= w[R_ZLO + l] and hc < w[R_ZHI + l]):
                i = _walk(z, hc, seg[l])
                seg[l] = i
                _load_interval(w, l, z, c, t_lev, i)
    # Short loops, one function each: a loop body as long as the whole right-hand side is
    # one long dependency chain per 4 lanes, and the out-of-order window then holds a single
    # iteration; short bodies let the 4 iterations of each loop overlap.
    n_bad = 0
    for l in range(LANES):
        hc = w[R_HC + l]
        s = hc - w[R_ZLO + l]
        s2 = s * s  # the cubics summed as workbench.atmosphere.profiles._cubic does
        s3 = s2 * s
        a_rho = ((w[R_CR3 + l] + w[R_CR2 + l] * s) + w[R_CR1 + l] * s2) + w[R_CR0 + l] * s3
        a_o3 = ((w[R_CO3 + l] + w[R_CO2 + l] * s) + w[R_CO1 + l] * s2) + w[R_CO0 + l] * s3
        ok = ((abs(a_rho) < EXP_LIMIT) & (abs(a_o3) < EXP_LIMIT)
              & (abs(w[R_G + l]) < TRIG_LIMIT))
        w[R_BAD + l] = 0.0 if ok else 1.0
        n_bad += 0 if ok else 1
        w[R_RHO + l] = a_rho
        w[R_E + l] = a_o3
        w[R_TEMP + l] = w[R_TSL + l] * (hc - w[R_ZLO + l]) + w[R_TLO + l]
    for l in range(LANES):
        w[R_RHO + l] = w[R_FRHO + l] * lane_exp(w[R_RHO + l])
    for l in range(LANES):
        w[R_E + l] = w[R_FE + l] * lane_exp(w[R_E + l])
    for l in range(LANES):
        sg, cg = lane_sincos(w[R_G + l])
        w[R_SIN + l] = sg
        w[R_COS + l] = cg
    if model == 0:  # one loop per thrust model, each with its formula alone
        for l in range(LANES):
            w[R_THRUST + l] = eq.thrust(0, w[R_RHO + l], w[R_E + l], w[R_TEMP + l], w[R_V + l],
                                        w[R_AC + l], w[R_ETA + l], w[R_PID + l], w[R_ETAB + l],
                                        w[R_ETAN + l])
    elif model == 1:
        for l in range(LANES):
            w[R_THRUST + l] = eq.thrust(1, w[R_RHO + l], w[R_E + l], w[R_TEMP + l], w[R_V + l],
                                        w[R_AC + l], w[R_ETA + l], w[R_PID + l], w[R_ETAB + l],
                                        w[R_ETAN + l])
    else:  # the ramjet's thrust calls libm (log, expm1, pow): this loop stays scalar
        for l in range(LANES):
            w[R_THRUST + l] = eq.thrust(2, w[R_RHO + l], w[R_E + l], w[R_TEMP + l], w[R_V + l],
                                        w[R_AC + l], w[R_ETA + l], w[R_PID + l], w[R_ETAB + l],
                                        w[R_ETAN + l])
    for l in range(LANES):
        _lane_dynamics(w, l, relief, w[R_RHO + l], w[R_THRUST + l], w[R_SIN + l], w[R_COS + l])
    if first:
        for l in range(LANES):
            v = w[R_V + l]
            m = w[R_MASS + l]
            lift = 0.5 * w[R_RHO + l] * v * v * w[R_SREF + l] * w[R_CL + l]
            w[R_SOUND + l] = eq.speed_of_sound(w[R_TEMP + l])
            w[R_LOAD + l] = abs(lift) / (m * eq.gravity(w[R_H + l]))
    return n_bad


@_jit
def _lane_dynamics(w, l, relief, rho, thrust, sg, cg):
    """Lane l's derivatives (the equations of :func:`~workbench.physics.motion.\
point_mass_rhs`, in its order) into its rows."""
    h = w[R_H + l]
    v = w[R_V + l]
    m = w[R_MASS + l]
    sref = w[R_SREF + l]
    cl = w[R_CL + l]
    drag = eq.drag_polar(rho, v, sref, w[R_CD0 + l], w[R_KI + l], cl)
    lift = 0.5 * rho * v * v * sref * cl
    g = eq.gravity(h)
    r = EARTH_RADIUS + h
    w[R_DV + l] = (thrust - drag) / m - g * sg
    if relief:
        w[R_DG + l] = lift / (m * v) - (g / v - v / r) * cg
        w[R_DX + l] = v * cg * (EARTH_RADIUS / r)
    else:
        w[R_DG + l] = lift / (m * v) - (g / v) * cg
        w[R_DX + l] = v * cg
    w[R_DH + l] = v * sg
