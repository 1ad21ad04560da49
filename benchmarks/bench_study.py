"""Benchmark: a Sobol' study end to end (validate, sample, evaluate, analyse, write).

Issue 3: 8 inputs, N = 2^14 (163 840 evaluations), 1000 bootstrap resamples:
    python benchmarks/bench_study.py
Issue 5 (scale): N = 2^20 (10.5 million evaluations), serial and with 2 dask workers:
    python benchmarks/bench_study.py --n 1048576 --resamples 100
    python benchmarks/bench_study.py --n 1048576 --resamples 100 --workers 2
Trajectory outputs (one-hour point-mass flights, trajectory_damping), serial and 2 workers:
    python benchmarks/bench_study.py --trajectory --n 1024 --resamples 100 [--workers 2]
Prints where the time goes and the peak resident memory; with ``--trajectory`` also the
engine's own rate on the same rows (one model call, in-process) and the study's share of it.
"""

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

from workbench import parse_study, run_study

STUDY = """
[study]
name = "bench-sobol-8"
method = "sobol"
samples = {n}
seed = 1
outputs = ["sustainable_mach"]
num_resamples = {resamples}
[model]
thrust = "energy"
air_density = 0.01204
[parameters.energy_density]
distribution = "uniform"
low = 20.0
high = 40.0
[parameters.efficiency]
distribution = "uniform"
low = 0.5
high = 0.95
[parameters.drag_coefficient]
distribution = "loguniform"
low = 0.0005
high = 0.005
[parameters.induced_drag_factor]
distribution = "uniform"
low = 0.05
high = 0.5
[parameters.mass_kg]
distribution = "uniform"
low = 15.0
high = 25.0
[parameters.reference_area_m2]
distribution = "uniform"
low = 0.3
high = 1.0
[parameters.capture_area_m2]
distribution = "uniform"
low = 0.3
high = 1.0
[parameters.mach]
distribution = "uniform"
low = 3.0
high = 8.0
"""


TRAJECTORY = """
[study]
name = "bench-sobol-trajectory"
method = "sobol"
samples = {n}
seed = 1
outputs = ["trajectory_damping"]
num_resamples = {resamples}
on_failure = "drop"
[model]
preset = "paper"  # the paper's world: every one-hour flight oscillates (realistic: all crash)
thrust = "paper"
energy_density = 33.532
air_density = 0.01204
lift_coefficient = 0.1184
duration_s = 3600.0
[parameters.efficiency]
distribution = "uniform"
low = 0.8
high = 0.95
[parameters.drag_coefficient]
distribution = "uniform"
low = 0.001
high = 0.0015
[parameters.initial_speed]
distribution = "uniform"
low = 900.0
high = 1000.0
[parameters.initial_flight_path_deg]
distribution = "uniform"
low = 60.0
high = 75.0
"""


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=2**14, help="Sobol' base N (default 2^14)")
    p.add_argument("--resamples", type=int, default=1000, help="bootstrap resamples")
    p.add_argument("--workers", type=int, default=None, help="dask LocalCluster workers")
    p.add_argument("--chunk-size", type=int, default=None)
    p.add_argument("--trajectory", action="store_true",
                   help="trajectory outputs (4 inputs) instead of the steady study (8 inputs)")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    text = TRAJECTORY if args.trajectory else STUDY
    study = parse_study(text.format(n=args.n, resamples=args.resamples), source="bench")
    t_validate = time.perf_counter() - t0
    if args.trajectory:  # load the compiled engine once (numba's cache), timed apart
        from workbench.run.execution import evaluate_rows, model_outputs

        t = time.perf_counter()
        design = study.design()
        evaluate_rows(study.model_object(), study.fixed, design.names, design.value_rows(0, 2),
                      model_outputs(study))
        print(f"  engine start-up (numba cache load, this process): {time.perf_counter() - t:.2f} s")
        t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        ds = run_study(study, output=Path(tmp) / "bench.nc", workers=args.workers,
                       chunk_size=args.chunk_size)
        size = (Path(tmp) / "bench.nc").stat().st_size
    wall = time.perf_counter() - t0
    cpu = time.process_time() - cpu0
    n_eval = ds.sizes["sample"]
    a = ds.attrs
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    kind = "trajectory, 4 inputs" if args.trajectory else "steady, 8 inputs"
    print(f"Sobol' study ({kind}), N = {args.n}: {n_eval:,} evaluations, "
          f"{args.resamples} bootstrap resamples, workers = {args.workers or 'in-process'}")
    print(f"  validate  {t_validate:8.3f} s")
    for key in ("sample", "evaluate", "analyse", "write"):
        print(f"  {key:9s} {a[f'timing_{key}_s']:8.3f} s")
    print(f"  total     {wall:8.3f} s   ({n_eval / a['timing_evaluate_s']:,.0f} evaluations/s "
          f"in the model; archive {size / 1e6:.1f} MB; peak RSS {peak:,.0f} MB)")
    # CPU time of this process (every thread): the number to compare when other work shares
    # the cores and wall times vary by tens of percent.
    print(f"  cpu       {cpu:8.3f} s   (load average {os.getloadavg()[0]:.1f})")
    if args.trajectory:
        # the engine's own rate on the same rows: one call of the model, no chunks
        t = time.perf_counter()
        evaluate_rows(study.model_object(), study.fixed, design.names,
                      design.value_rows(0, design.n_samples), model_outputs(study))
        engine = design.n_samples / (time.perf_counter() - t)
        study_rate = n_eval / a["timing_evaluate_s"]
        print(f"  engine    {engine:8,.0f} evaluations/s (one call on all rows, in-process); the "
              f"study runs at {study_rate / engine:.0%} of it (target >= 80 %)")


if __name__ == "__main__":
    main()
