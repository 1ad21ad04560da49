"""Benchmark: vectorised point-mass trajectories against a Python loop of solve_ivp.

Run:  python benchmarks/bench_trajectory.py [--reference 20] [--samples 10000]
                                             [--big 100000] [--quick]

The case is the paper's Fig. 3 burnout (20 kg, 950 m/s at 70 degrees, paper-mode ozone,
one hour) with uncertain efficiency, drag coefficient, mass, burnout speed and angle.

* Reference ("the usual approach"): for each of ``--reference`` samples,
  ``scipy.integrate.solve_ivp`` (RK45) on the same model with an event on dh/dt = 0 to find
  the altitude extrema, then the same damping extraction. ``rtol`` is tightened until
  ``trajectory_damping`` agrees with the vectorised result within 1e-3 relative on every
  reference sample (atol scaled accordingly). The right-hand side is the same equations and
  atmosphere data hand-written as a plain-Python scalar function (no numpy per call).
* Vectorised: the engine (:func:`workbench.physics.motion.integrate`) on ``--samples``
  samples (default step).
* Throughput: the engine on ``--big`` one-hour trajectories (target: 1e5 within 60 s on
  2 cores); ``--quick`` times 2e4 and extrapolates.
* The rigid body's cost per one-hour trajectory (``--rigid-body`` samples), same loop.

Prints; no asserts (timings depend on the machine and its load).
"""

from __future__ import annotations

import argparse
import bisect
import math
import os
import time

import numpy as np
from scipy.integrate import solve_ivp

from workbench.physics import trajectory as tr


def make_problem(n, seed=1):
    rng = np.random.default_rng(seed)
    return tr.PointMassProblem(
        thrust="paper", energy_density=33.532, air_density=0.01204,
        efficiency=rng.uniform(0.8, 0.95, n), drag_coefficient=rng.uniform(0.0008, 0.0015, n),
        mass=rng.uniform(18.0, 22.0, n), initial_speed=rng.uniform(900.0, 1000.0, n),
        initial_flight_path=np.radians(rng.uniform(60.0, 75.0, n)), duration=3600.0)


def run(prep):
    """The engine on every sample of ``prep`` from its burnout states."""
    return tr.integrate(prep, tr.initial_states(prep))


def reference_rhs(prep, i):
    """Plain-Python scalar right-hand side of sample i: the engine's equations and data."""
    table = prep.problem.table
    z = table.z.tolist()
    c_rho, c_o3 = table.coefficients[1].T.tolist(), table.coefficients[3].T.tolist()
    lo, hi = table.altitude_range
    c = prep.params[i]
    f_rho, f_e, ac, eta = c["density_factor"], c["energy_factor"], c["capture_area"], c["efficiency"]
    m, s, cd0, k, cl = (c["mass"], c["reference_area"], c["drag_coefficient"],
                        c["induced_drag_factor"], c["lift_coefficient"])
    relief = prep.problem.centrifugal_relief
    last = len(z) - 2

    def cubic(c, x):
        return c[3] + c[2] * x + c[1] * x * x + c[0] * x * x * x

    def rhs(_t, y):
        h, v, gam = y[1], y[2], y[3]
        hc = min(max(h, lo), hi)
        j = min(bisect.bisect_right(z, hc) - 1, last)
        dx_ = hc - z[j]
        rho = f_rho * math.exp(cubic(c_rho[j], dx_))
        e = f_e * math.exp(cubic(c_o3[j], dx_))
        thrust = eta * e * ac  # paper model T = eta e A_c
        r = 6371000.0 + h
        ratio = 6371000.0 / r
        g = 9.80665 * ratio * ratio
        qs = 0.5 * rho * v * v * s
        drag = qs * (cd0 + k * cl * cl)
        lift = qs * cl
        sg, cg = math.sin(gam), math.cos(gam)
        dgam = lift / (m * v) - ((g / v - v / r) if relief else g / v) * cg
        return [v * cg * (ratio if relief else 1.0), v * sg, (thrust - drag) / m - g * sg, dgam]

    return rhs


def reference_damping(prep, idx, rtol):
    """solve_ivp per sample; extrema from the dh/dt = 0 event; same extraction."""
    zeta = np.empty(len(idx))
    for n, i in enumerate(idx):
        rhs = reference_rhs(prep, i)
        a = {k: v[i] for k, v in prep.arrays.items()}

        def climb(t, y):
            return y[2] * math.sin(y[3])

        sol = solve_ivp(rhs, (0.0, a["duration"]),
                        [0.0, a["initial_altitude"], a["initial_speed"], a["initial_flight_path"]],
                        method="RK45", rtol=rtol, atol=[rtol * 1e3, rtol * 1e3, rtol * 10, rtol],
                        events=climb)
        te, ye = sol.t_events[0], sol.y_events[0]
        kk = tr.N_EXTREMA
        ext_t = np.full((1, kk), np.nan)
        ext_h = np.full((1, kk), np.nan)
        for m, (t, y) in enumerate(zip(te, ye)):
            ext_t[0, m % kk], ext_h[0, m % kk] = t, y[1]
        zeta[n] = tr.damping_from_extrema(ext_t, ext_h, np.array([len(te)]))[0][0]
    return zeta


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--reference", type=int, default=20, help="solve_ivp samples")
    p.add_argument("--samples", type=int, default=10_000, help="vectorised samples")
    p.add_argument("--big", type=int, default=100_000, help="numba throughput samples")
    p.add_argument("--quick", action="store_true", help="time 2e4 and extrapolate to --big")
    p.add_argument("--rigid-body", type=int, default=200, help="rigid-body samples")
    args = p.parse_args(argv)
    import numba

    print(f"cores: {os.cpu_count()}, numba threads: {numba.get_num_threads()}")

    # warm-up (compilation, caches)
    run(tr.prepare(make_problem(4)))

    prob = make_problem(args.samples)
    t0 = time.perf_counter()
    prep = tr.prepare(prob)
    t_prep = time.perf_counter() - t0
    print(f"default step: {prep.params['time_step'][0]:.3f} s ({prep.n_steps[0]} RK4 steps per "
          f"hour); prepare (trim, envelope) {t_prep:.2f} s for {args.samples} samples")

    t0 = time.perf_counter()
    raw_nb = run(prep)
    t_numba = (time.perf_counter() - t0) / args.samples
    zeta_nb = tr.damping_from_extrema(raw_nb.ext_t, raw_nb.ext_h, raw_nb.n_ext)[0]
    print(f"engine: {t_numba * 1e3:.3f} ms per one-hour trajectory")

    idx = np.arange(args.reference)
    for rtol in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10):
        t0 = time.perf_counter()
        zeta_ref = reference_damping(prep, idx, rtol)
        t_ref = (time.perf_counter() - t0) / len(idx)
        err = np.nanmax(np.abs(zeta_ref - zeta_nb[idx]) / np.abs(zeta_nb[idx]))
        print(f"(b) solve_ivp RK45, hand-written scalar RHS, rtol={rtol:.0e}: "
              f"{t_ref * 1e3:.1f} ms per trajectory, max relative difference in "
              f"trajectory_damping {err:.1e}")
        if err < 1e-3:
            break
    print(f"speed-up at equal accuracy vs solve_ivp: {t_ref / t_numba:,.0f}x "
          f"(target >= 1000x)")

    n_big = 20_000 if args.quick else args.big
    big = tr.prepare(make_problem(n_big, seed=2))
    t0 = time.perf_counter()
    raw = run(big)
    t_big = time.perf_counter() - t0
    ok = int((raw.status == 0).sum())
    if args.quick:
        est = t_big * args.big / n_big
        print(f"engine: {n_big} one-hour trajectories in {t_big:.1f} s ({ok} without events); "
              f"extrapolated {args.big}: {est:.1f} s (target < 60 s)")
    else:
        print(f"engine: {n_big} one-hour trajectories in {t_big:.1f} s ({ok} without events) "
              f"(target < 60 s for 1e5)")

    # the rigid body (6-DOF, 13 states, a step set by the fastest rotational mode), same loop
    from workbench.physics import rigid_body as rb

    n_rb = max(args.rigid_body, 1)
    rb.simulate(rb.RigidBodyProblem(make_problem(2)))  # warm-up
    t0 = time.perf_counter()
    res = rb.simulate(rb.RigidBodyProblem(make_problem(n_rb, seed=3)))
    t_rb = (time.perf_counter() - t0) / n_rb
    steps = 3600.0 / float(np.median(res.time_step))
    print(f"rigid body: {t_rb * 1e3:.2f} ms per one-hour trajectory ({steps:,.0f} RK4 steps "
          f"of {float(np.median(res.time_step)) * 1e3:.1f} ms; point mass: "
          f"{t_numba * 1e3:.3f} ms for {prep.n_steps[0]} steps)")


if __name__ == "__main__":
    main()
