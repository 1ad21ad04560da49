"""Coverage of the Sobol' intervals when the run stops on them (``samples = "auto"``).

Stopping at the first N whose widest half-width is below a target selects, among the
stages, one whose estimated half-widths happen to be small, so the interval at the stopping
N may cover the truth less often than a fixed-N interval (optional stopping). This measures
it on Ishigami: for each seed the stages N = 64, 128, ... of the design are analysed
exactly as the runner does (:func:`workbench.methods.sobol.max_halfwidth` against the
target; the first N' rows of the design at the largest N are the design at N'), and the
intervals at the stopping N are checked against the analytic indices.

Run: ``python benchmarks/bench_auto_stop.py [--seeds 200] [--target 0.05]``
(about a minute).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from workbench.methods import sobol
from workbench.models.analytic import ishigami, ishigami_indices, ishigami_problem


def main() -> None:
    """Print the stopping N and the coverage of every index at it."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=200)
    ap.add_argument("--target", type=float, default=0.05)
    ap.add_argument("--max-samples", type=int, default=8192)
    args = ap.parse_args()
    ref = ishigami_indices()
    truth = np.r_[ref["S1"], ref["ST"]]
    options = {"target_halfwidth": args.target, "max_samples": args.max_samples}
    sizes = sobol.auto_sizes(options)
    t0 = time.perf_counter()
    stops, covered, errors, halves = [], [], [], []
    for seed in range(args.seeds):
        full = sobol.sample(ishigami_problem(), "auto", seed, **options)
        for n in sizes:
            design = full.prefix(n * 5, n)
            v = design.values
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = sobol.analyse(design, {"y": ishigami(v[:, 0], v[:, 1], v[:, 2])})
            if sobol.max_halfwidth(res) < args.target or n == sizes[-1]:
                break
        r = res.sel(output="y")
        est = np.r_[r["S1"].values, r["ST"].values]
        half = np.r_[r["S1_conf"].values, r["ST_conf"].values]
        stops.append(n)
        covered.append(np.abs(est - truth) <= half)
        errors.append(est - truth)
        halves.append(half)
    covered, errors, halves = map(np.array, (covered, errors, halves))
    values, counts = np.unique(stops, return_counts=True)
    print(f"Ishigami, target half-width {args.target}, {args.seeds} seeds: stopping N "
          + ", ".join(f"{v} ({c})" for v, c in zip(values, counts)))
    names = [f"S1(x{i})" for i in (1, 2, 3)] + [f"ST(x{i})" for i in (1, 2, 3)]
    print(f"{'index':<8} {'coverage':>9} {'mean half-width':>16} {'1.96 RMSE':>10}")
    for k, name in enumerate(names):
        print(f"{name:<8} {covered[:, k].mean():>9.3f} {halves[:, k].mean():>16.4f} "
              f"{1.96 * np.sqrt(np.mean(errors[:, k] ** 2)):>10.4f}")
    print(f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
