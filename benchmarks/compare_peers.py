"""Benchmark: the workbench against the pipelines a user would otherwise write, in one process.

    python benchmarks/compare_peers.py            # all three (a few minutes on 2 busy cores)
    python benchmarks/compare_peers.py --only sobol|pce|trajectory

On the same inputs and the same model (the HAOR core through :func:`workbench.evaluate`):

* **Sobol'** (8 inputs of ``bench_study.py``, N = 2^14, 1000 resamples): by hand,
  ``SALib.sample.sobol.sample`` in the unit cube, the inverse CDFs written out,
  ``workbench.evaluate``, ``SALib.analyze.sobol.analyze(num_resamples=1000)``; the
  workbench, ``run_study`` end to end with the archive written, with its default interval
  (replicate jackknife) and with ``interval = "bootstrap"`` (SALib's estimator and 1000
  resamples: the like-for-like comparison, indices equal to SALib's to rounding).
* **PCE** (the 6 inputs of ``studies/pce_sustainable_mach.toml``, 512 Sobol' points,
  total degree 3, least squares, ``log10(required_ozone_scale)``): by hand,
  ``chaospy.generate_expansion`` + ``chaospy.fit_regression`` + ``chaospy.Sens_m`` /
  ``Sens_t``; the workbench, ``run_study`` of the same study (``order = 4``, archive written;
  it also computes the LOO error).
* **Trajectories** (the paper's Fig. 3 burnout of ``bench_trajectory.py``): a
  ``scipy.integrate.solve_ivp`` loop with a hand-written scalar right-hand side
  (``bench_trajectory.reference_damping``, imported) against the workbench's engine
  (``bench_trajectory.run``), per one-hour trajectory; the damping of both is compared.

Prints each time and the ratio (peer / workbench).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import workbench
from workbench import parse_study, run_study

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import bench_trajectory  # noqa: E402  (its solve_ivp reference, one definition)
from bench_study import STUDY  # noqa: E402

PCE_STUDY = HERE.parent / "studies" / "pce_sustainable_mach.toml"


def timed(f):
    """(wall seconds, result) of ``f()``."""
    t = time.perf_counter()
    out = f()
    return time.perf_counter() - t, out


def values_from_unit(study, unit: np.ndarray) -> dict[str, np.ndarray]:
    """The inverse CDFs of the study's uniform / log-uniform inputs, written by hand."""
    out = {}
    for j, p in enumerate(study.parameters):
        lo, hi = p.params["low"], p.params["high"]
        if p.distribution == "uniform":
            out[p.name] = lo + unit[:, j] * (hi - lo)
        elif p.distribution == "loguniform":
            out[p.name] = np.exp(math.log(lo) + unit[:, j] * (math.log(hi) - math.log(lo)))
        else:
            raise ValueError(f"compare_peers: no hand-written inverse CDF for {p.distribution!r}")
    return out


def report(label: str, peer: float, ours: float, what: str, unit: str = "s") -> None:
    scale = 1e3 if unit == "ms" else 1.0
    print(f"  {label:44s} {peer * scale:9.3f} {unit}  workbench {ours * scale:8.3f} {unit}  "
          f"ratio {peer / ours:7.1f} x  {what}")


def compare_sobol(n: int, resamples: int) -> None:
    from SALib.analyze import sobol as salib_analyze
    from SALib.sample import sobol as salib_sample

    text = STUDY.format(n=n, resamples=resamples)
    study = parse_study(text, source="compare_peers")
    names = [p.name for p in study.parameters]
    problem = {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names)}
    workbench.evaluate(["sustainable_mach"], **study.fixed, **values_from_unit(study, np.full((4, 8), 0.5)))

    def by_hand():
        unit = salib_sample.sample(problem, n, calc_second_order=False, seed=1)
        y = workbench.evaluate(["sustainable_mach"], **study.fixed,
                               **values_from_unit(study, unit))["sustainable_mach"].values
        return salib_analyze.analyze(problem, y, calc_second_order=False, num_resamples=resamples,
                                     seed=1)

    with tempfile.TemporaryDirectory() as tmp:
        t_ours, _ = timed(lambda: run_study(study, output=Path(tmp) / "a.nc"))
        boot = parse_study(text.replace("num_resamples", 'interval = "bootstrap"\nnum_resamples'),
                           source="compare_peers")
        t_boot, ds = timed(lambda: run_study(boot, output=Path(tmp) / "b.nc"))
        t_peer, si = timed(by_hand)
        diff = float(np.max(np.abs(ds.ST.sel(output="sustainable_mach").values - si["ST"])))
        ds.close()
    print(f"Sobol', {len(names)} inputs, N = {n} ({n * (len(names) + 2):,} evaluations), "
          f"{resamples} resamples")
    report("SALib sample/analyze by hand vs run_study", t_peer, t_ours,
           "(workbench: replicate jackknife, archive written)")
    report("SALib by hand vs run_study, bootstrap", t_peer, t_boot,
           f"(same estimator; max |ST difference| {diff:.1e})")


def compare_pce(n: int, order: int) -> None:
    import chaospy

    text = PCE_STUDY.read_text().replace("samples = 512", f"samples = {n}")
    text = text.replace('outputs = ["log10(required_ozone_scale)", "log10(max_thrust_to_drag)", '
                        '"sustainable_mach"]', 'outputs = ["log10(required_ozone_scale)"]')
    text = text.replace("[model]", f"order = {order}\n\n[model]", 1)
    study = parse_study(text, source="compare_peers")
    joint = chaospy.J(*[chaospy.Uniform(p.params["low"], p.params["high"]) for p in study.parameters])
    names = [p.name for p in study.parameters]

    def by_hand():
        x = joint.sample(n, rule="sobol", seed=1)
        y = np.log10(workbench.evaluate(["required_ozone_scale"], **study.fixed,
                                        **dict(zip(names, x)))["required_ozone_scale"].values)
        expansion = chaospy.generate_expansion(order, joint, normed=True)
        model = chaospy.fit_regression(expansion, x, y)
        t_sens = time.perf_counter()
        s1, st = chaospy.Sens_m(model, joint), chaospy.Sens_t(model, joint)
        return s1, st, time.perf_counter() - t_sens

    with tempfile.TemporaryDirectory() as tmp:
        t_ours, ds = timed(lambda: run_study(study, output=Path(tmp) / "p.nc"))
        t_peer, (s1, st, t_sens) = timed(by_hand)
        diff = float(np.max(np.abs(ds.ST.isel(output=0).values - st)))
        ds.close()
    print(f"PCE, {len(names)} inputs, {n} points, total degree {order} "
          f"({math.comb(order + len(names), order)} terms), least squares")
    report("chaospy expansion/fit_regression vs run_study", t_peer, t_ours,
           f"(chaospy's Sens_m + Sens_t: {t_sens:.1f} s; archive written, LOO included; "
           f"max |ST difference| {diff:.1e}, other points)")


def compare_trajectory(n_engine: int, n_reference: int, rtol: float) -> None:
    tr = bench_trajectory.tr
    bench_trajectory.run(tr.prepare(bench_trajectory.make_problem(4)))  # compile / cache load
    prep = tr.prepare(bench_trajectory.make_problem(n_engine))
    # the best of 3 (about 1 s each): a shared machine's noise only ever adds time
    t_ours, raw = min((timed(lambda: bench_trajectory.run(prep)) for _ in range(3)),
                      key=lambda r: r[0])
    zeta = tr.damping_from_extrema(raw.ext_t, raw.ext_h, raw.n_ext)[0]
    idx = np.arange(n_reference)
    t_peer, zeta_ref = timed(lambda: bench_trajectory.reference_damping(prep, idx, rtol))
    err = float(np.nanmax(np.abs(zeta_ref - zeta[idx]) / np.abs(zeta[idx])))
    per_ours, per_peer = t_ours / n_engine, t_peer / n_reference
    print(f"Trajectories: one-hour point-mass flights, engine on {n_engine}, solve_ivp (RK45, "
          f"rtol {rtol:g}) on {n_reference}; per trajectory")
    report("solve_ivp loop vs the engine", per_peer, per_ours,
           f"(max relative damping difference {err:.1e})", unit="ms")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--only", choices=("sobol", "pce", "trajectory"), default=None)
    p.add_argument("--n", type=int, default=2**14, help="Sobol' base N")
    p.add_argument("--resamples", type=int, default=1000)
    p.add_argument("--pce-points", type=int, default=512)
    p.add_argument("--pce-order", type=int, default=3)
    p.add_argument("--engine", type=int, default=10_000, help="trajectories through the engine")
    p.add_argument("--reference", type=int, default=10, help="trajectories through solve_ivp")
    p.add_argument("--rtol", type=float, default=1e-8, help="solve_ivp rtol")
    args = p.parse_args(argv)
    if args.only in (None, "sobol"):
        compare_sobol(args.n, args.resamples)
    if args.only in (None, "pce"):
        compare_pce(args.pce_points, args.pce_order)
    if args.only in (None, "trajectory"):
        compare_trajectory(args.engine, args.reference, args.rtol)


if __name__ == "__main__":
    main()
