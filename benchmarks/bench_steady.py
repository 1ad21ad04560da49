"""Benchmark: sustainable Mach with induced drag (vectorised root finding) for 1e6 samples.

Run:  python benchmarks/bench_steady.py [--samples 1000000] [--thrust paper]
Target (issue 2): 1e6 samples in under 2 s on 2 cores.
"""

import argparse
import time

import numpy as np

from workbench import evaluate


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--samples", type=int, default=1_000_000)
    p.add_argument("--thrust", default="paper", choices=["paper", "energy", "ramjet"])
    args = p.parse_args(argv)
    rng = np.random.default_rng(1)
    n = args.samples
    inputs = dict(
        thrust=args.thrust,
        efficiency=rng.uniform(0.5, 0.95, n),
        energy_density=rng.uniform(20.0, 40.0, n),
        air_density=0.01204,
        drag_coefficient=rng.uniform(0.0005, 0.003, n),
        induced_drag_factor=rng.uniform(0.05, 0.5, n),
        mass_kg=rng.uniform(15, 25, n),
        reference_area_m2=rng.uniform(0.3, 1.0, n),
        capture_area_m2=rng.uniform(0.3, 1.0, n),
    )
    if args.thrust == "ramjet":
        inputs["inlet_recovery"] = np.ones(n)
    evaluate(["sustainable_mach"], **{k: v[:1000] if isinstance(v, np.ndarray) else v
                                      for k, v in inputs.items()})  # warm-up
    t0 = time.perf_counter()
    ds = evaluate(["sustainable_mach"], **inputs)
    dt = time.perf_counter() - t0
    ok = int((ds.status == 0).sum())
    print(f"{n} samples, thrust={args.thrust}: {dt:.3f} s, {n / dt:,.0f} samples/s "
          f"({ok} ok, median Mach {float(ds.sustainable_mach.median()):.3f})")
    print("target: < 2 s for 1e6 samples on 2 cores:", "PASS" if dt < 2 * n / 1e6 else "FAIL")


if __name__ == "__main__":
    main()
