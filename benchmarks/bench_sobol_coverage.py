"""Benchmark: coverage and width of the Sobol' intervals on Ishigami (issue 12).

Run:  python benchmarks/bench_sobol_coverage.py [--seeds 200] [--n 512 2048]
      [--interval replicates bootstrap] [--markdown]

For every seed the Ishigami function is analysed with ``workbench.methods.sobol`` (first and
total order, 95 % intervals) and each index's interval is checked against the analytic value
(``workbench.models.analytic.ishigami_indices``). Per index and N it reports

* ``coverage``: the share of seeds whose interval holds the analytic value;
* ``width ratio``: the mean half-width over the seeds divided by 1.96 x the index's RMSE
  over the seeds (1 for a calibrated normal interval, at most 1.5 asked).

Target (issue 12), for the default ``interval = "replicates"``: every coverage in
[0.92, 0.98] and every width ratio <= 1.5, at N = 512 and N = 2048 over 200 seeds. The
script exits 1 when the default scheme misses the target. ``interval = "bootstrap"``
(SALib's, kept as an option) is shown for comparison and is not expected to meet it.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

import numpy as np

from workbench.methods import sobol
from workbench.models.analytic import ishigami, ishigami_indices, ishigami_problem

COVERAGE = (0.92, 0.98)
MAX_WIDTH_RATIO = 1.5


def measure(n: int, seeds: int, interval: str, num_resamples: int = 1000, replicates: int | None = None) -> dict:
    """Per index (``S1(x1)`` ...): coverage, width ratio, RMSE, mean half-width."""
    truth = ishigami_indices()
    problem = ishigami_problem()
    est = {k: np.empty((seeds, 3)) for k in ("S1", "ST")}
    half = {k: np.empty((seeds, 3)) for k in ("S1", "ST")}
    for seed in range(seeds):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            opts = {} if replicates is None else {"replicates": replicates}
            design = sobol.sample(problem, n, seed, interval=interval, num_resamples=num_resamples, **opts)
            res = sobol.analyse(design, {"y": ishigami(**design.inputs())})
        for k in est:
            est[k][seed] = res[k].values[0]
            half[k][seed] = res[f"{k}_conf"].values[0]
    rows = {}
    for k in est:
        err = est[k] - truth[k]
        rmse = np.sqrt(np.mean(err**2, axis=0))
        cover = np.mean(np.abs(err) <= half[k], axis=0)
        for j, p in enumerate(problem.names):
            rows[f"{k}({p})"] = dict(coverage=float(cover[j]), rmse=float(rmse[j]),
                                     halfwidth=float(half[k][:, j].mean()),
                                     ratio=float(half[k][:, j].mean() / (1.96 * rmse[j])))
    return rows


def passes(row: dict) -> bool:
    return COVERAGE[0] <= row["coverage"] <= COVERAGE[1] and row["ratio"] <= MAX_WIDTH_RATIO


def table(results: dict, markdown: bool) -> str:
    """One row per (interval, N, index)."""
    head = ["interval", "N", "index", "coverage", "mean half-width", "RMSE", "width ratio", "target"]
    lines = []
    for (interval, n), rows in results.items():
        for name, r in rows.items():
            lines.append([interval, str(n), name, f"{r['coverage']:.3f}", f"{r['halfwidth']:.4f}",
                          f"{r['rmse']:.4f}", f"{r['ratio']:.2f}", "met" if passes(r) else "missed"])
    if markdown:
        out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        out += ["| " + " | ".join(line) + " |" for line in lines]
        return "\n".join(out)
    widths = [max(len(h), *(len(line[i]) for line in lines)) for i, h in enumerate(head)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return "\n".join([fmt.format(*head)] + [fmt.format(*line) for line in lines])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=200)
    p.add_argument("--n", type=int, nargs="+", default=[512, 2048])
    p.add_argument("--interval", nargs="+", default=["replicates", "bootstrap"],
                   choices=list(sobol.INTERVALS))
    p.add_argument("--num-resamples", type=int, default=1000, help="bootstrap resamples")
    p.add_argument("--replicates", type=int, default=None,
                   help="replicates of interval = replicates (default: the method's default)")
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    results = {(iv, n): measure(n, args.seeds, iv, args.num_resamples, args.replicates)
               for iv in args.interval for n in args.n}
    print(table(results, args.markdown))
    ok = all(passes(r) for (iv, _), rows in results.items() if iv == "replicates" for r in rows.values())
    print(f"\n{args.seeds} seeds, {time.perf_counter() - t0:.0f} s; default scheme (replicates) "
          f"{'meets' if ok else 'MISSES'} the target: coverage in {COVERAGE}, width ratio <= {MAX_WIDTH_RATIO}")
    return 0 if ok or "replicates" not in args.interval else 1


if __name__ == "__main__":
    sys.exit(main())
