"""Benchmark: the quick start's first run on a fresh install (empty kernel caches) and the next.

    python benchmarks/bench_first_run.py              # one cold and one warm run
    python benchmarks/bench_first_run.py --repeat 3   # three (cold, warm) pairs

Issue 25's target: with empty numba caches, ``haor run studies/sobol_sustainable_mach.toml``
finishes in at most 20 s wall on 2 idle cores, and the warm run is no slower than before
(~2.5 s). Each run is a fresh interpreter, as a user runs it::

    python -m workbench.cli run studies/sobol_sustainable_mach.toml -o <tmp>/x.nc --overwrite

The caches are emptied without touching the user's: every pair gets a new temporary folder
as ``NUMBA_CACHE_DIR``, where numba then reads and writes every compiled kernel (numba uses
that folder instead of ``__pycache__``, not as well). The workbench's stale-kernel stamp
(:mod:`workbench.physics`, ``haor-jit-sources.sha256``) follows the caches into the same
folder, so the in-tree ``__pycache__`` is neither read nor cleaned by these runs. The cold
run compiles every kernel the study calls into the empty folder; the warm run loads them.

Printed per run: wall time, CPU time of the child (user + system: less sensitive to other
jobs on a shared machine than the wall time) and the 1-minute load average before it.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies" / "sobol_sustainable_mach.toml"


def run_once(study: Path, tmp: Path, cache_dir: Path) -> tuple[float, float]:
    """(wall [s], child CPU [s]) of one ``haor run`` of ``study`` in a fresh interpreter
    with ``NUMBA_CACHE_DIR=cache_dir``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    argv = [sys.executable, "-m", "workbench.cli", "run", str(study), "-o", str(tmp / "x.nc"),
            "--overwrite"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode:
        sys.exit(f"{' '.join(argv)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeat", type=int, default=1, help="(cold, warm) pairs to run")
    p.add_argument("--study", type=Path, default=STUDY, help="study file (the quick start)")
    args = p.parse_args(argv)
    cold, warm = [], []
    print(f"first run of {args.study.name}, fresh interpreter per run, "
          f"{os.cpu_count()} cores")
    for k in range(args.repeat):
        with tempfile.TemporaryDirectory(prefix="haor-first-run-") as tmp:
            tmp = Path(tmp)
            for label, times in (("cold (empty caches)", cold), ("warm (cached)", warm)):
                load = os.getloadavg()[0]
                wall, cpu = run_once(args.study, tmp, tmp / "numba-cache")
                times.append(wall)
                print(f"  {k + 1}: {label:<20} {wall:7.2f} s wall  {cpu:7.2f} s CPU  "
                      f"(load {load:.2f} before)", flush=True)
    for label, times in (("cold", cold), ("warm", warm)):
        print(f"{label}: best {min(times):.2f} s, median {statistics.median(times):.2f} s wall "
              f"over {len(times)} run(s)")


if __name__ == "__main__":
    main()
