"""Benchmark: what a user waits for on short commands, against the libraries' own start-up.

Issue 15's targets: ``haor --help`` under 0.3 s, a 1024-sample steady study end to end
(``haor run studies/sobol_sustainable_mach.toml``: parse, sample, 8192 evaluations,
analysis, archive written and summarised) under 1.5 s. Each command runs in a fresh
interpreter (as a user runs it), warm caches, best and median of ``--repeat`` runs:

    python benchmarks/bench_startup.py

The baseline, measured in the same run, is the floor no workbench code can go under: a
fresh interpreter that only imports what the run needs of the libraries and does their
first calls: xarray makes a Dataset (xarray then imports ``dask.array``, and with it
``scipy.fft`` and ``scipy.special``, whenever dask is installed), numba loads its CPU
target (what loading a cached kernel does first), netCDF4 and pydantic are imported. The
ratio says how much of the run is the workbench's own.
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies" / "sobol_sustainable_mach.toml"

#: The libraries' start-up alone (module docstring).
FLOOR = """
import numpy as np, xarray as xr
xr.Dataset({"a": ("x", np.zeros(3))})
import netCDF4, numba, pydantic
from numba.core.registry import cpu_target
cpu_target.target_context.refresh()
"""


def wall(argv, repeat: int) -> list[float]:
    """Wall times [s] of ``repeat`` runs of ``argv`` (after one unmeasured warm-up run)."""
    times = []
    for k in range(repeat + 1):
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if k:
            times.append(time.perf_counter() - t0)
    return times


def report(label: str, times: list[float], target: float | None = None,
           floor: float | None = None) -> None:
    best, median = min(times), statistics.median(times)
    line = f"  {label:<42} best {best:6.3f} s  median {median:6.3f} s"
    if target is not None:
        line += f"  target < {target:g} s: {'met' if median < target else 'not met'}"
    if floor is not None:
        line += f"  ({median / floor:.2f}x the floor, {median - floor:+.3f} s)"
    print(line)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeat", type=int, default=5, help="measured runs of each command")
    args = p.parse_args(argv)
    py = sys.executable
    haor = [py, "-m", "workbench.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        floor = wall([py, "-c", FLOOR], args.repeat)
        bare = wall([py, "-c", "pass"], args.repeat)
        help_ = wall(haor + ["--help"], args.repeat)
        run = wall(haor + ["run", str(STUDY), "-o", str(Path(tmp) / "q.nc"), "--overwrite",
                           "--quiet"], args.repeat)
    base = statistics.median(floor)
    print(f"Start-up, fresh interpreter per run ({args.repeat} runs each, warm caches)")
    report("python -c pass", bare)
    report("libraries' floor (xarray+dask, numba, ...)", floor)
    report("haor --help", help_, target=0.3)
    report("haor run sobol_sustainable_mach (N=1024)", run, target=1.5, floor=base)


if __name__ == "__main__":
    main()
