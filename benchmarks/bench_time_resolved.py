"""Benchmark: time-resolved Sobol' indices of the Fig. 3 study, vectorised vs per column.

    python benchmarks/bench_time_resolved.py                 # N = 4096: runs the study first
    python benchmarks/bench_time_resolved.py --archive A.nc  # reuse an archive of that study

The study is ``studies/trajectory_paper_fig3.toml`` with ``samples = N`` (N (d + 2) = 9 N
one-hour trajectories, two stored series of 361 time steps). On its stored series
(``altitude_km``, ``mach``) this times, in the same process and on the same arrays:

* baseline: :func:`workbench.methods.sobol.time_resolved` with ``per_column=True``, every
  time step analysed on its own by the analyser's code (what the workbench did before);
* vectorised: the default, one compiled pass over each (sample, time) block with the
  replicates shared (:func:`workbench.methods.sobol.series_estimates`), after one warm-up
  call (numba's cache load).

Prints both times, their ratio (target >= 10, and the vectorised analysis under 5 s at
N = 4096) and the largest difference between the two results (target <= 1e-12).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from workbench import open_archive, parse_study, run_study
from workbench.run.execution import hard_only
from workbench.methods import sobol

STUDY = Path(__file__).resolve().parents[1] / "studies" / "trajectory_paper_fig3.toml"
SERIES = ("altitude_km", "mach")


def study_of(n: int):
    """The Fig. 3 study with ``samples = n``."""
    text = STUDY.read_text().replace("samples = 256", f"samples = {n}")
    return parse_study(text, source=str(STUDY))


def best_of(repeat: int, f):
    """(smallest wall time of ``repeat`` calls, the last result)."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return min(times), out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=4096, help="Sobol' base N (default 4096)")
    p.add_argument("--archive", type=Path, default=None,
                   help="an archive of the Fig. 3 study at this N (skips the evaluations)")
    p.add_argument("--repeat", type=int, default=3, help="repeats of the vectorised timing")
    args = p.parse_args(argv)
    study = study_of(args.n)
    design = study.design()
    with tempfile.TemporaryDirectory() as tmp:
        path = args.archive
        if path is None:
            path = Path(tmp) / "fig3.nc"
            t = time.perf_counter()
            run = run_study(study, output=path)
            print(f"study run: {time.perf_counter() - t:.1f} s (evaluate "
                  f"{run.attrs['timing_evaluate_s']:.1f} s, analyse {run.attrs['timing_analyse_s']:.2f} s"
                  " including the time-resolved indices)")
            run.close()
        ds = open_archive(path, lazy=False)
    series = {name: ds[name] for name in SERIES}
    status = hard_only(ds["status"].values)
    n_time = sum(da.sizes["time"] for da in series.values())
    print(f"Fig. 3 study, N = {args.n}: {design.n_samples:,} samples, {len(series)} series, "
          f"{n_time} time columns, {sobol.n_replicates(design.options, design.n)} replicates")

    sobol.time_resolved(design, {k: v.isel(time=slice(0, 2)) for k, v in series.items()}, status)
    t_fast, fast = best_of(args.repeat, lambda: sobol.time_resolved(design, series, status))
    t_base, base = best_of(1, lambda: sobol.time_resolved(design, series, status, per_column=True))
    diff = max(float(np.nanmax(np.abs(fast[k].values - base[k].values))) for k in fast.data_vars)
    same_nan = all(np.array_equal(np.isnan(fast[k].values), np.isnan(base[k].values))
                   for k in fast.data_vars)
    print(f"  per-column baseline  {t_base:8.3f} s")
    print(f"  vectorised           {t_fast:8.3f} s   (best of {args.repeat})")
    print(f"  ratio                {t_base / t_fast:8.1f} x   (target >= 10; vectorised < 5 s: "
          f"{'met' if t_fast < 5 else 'missed'})")
    print(f"  max |difference|     {diff:8.1e}     (target <= 1e-12; NaN pattern equal: {same_nan})")


if __name__ == "__main__":
    main()
