"""Benchmark: peak memory of a Sobol' run against N (issue 5: bounded for any N).

Runs ``bench_study.py`` (8 inputs, steady core, archive written) in a fresh process for each
N and prints the peak resident set size of each. Memory should stay flat while the
evaluations grow a hundredfold:

    python benchmarks/bench_memory.py                    # N = 2^16, 2^18, 2^20
    python benchmarks/bench_memory.py --max-exponent 22  # up to 42 million evaluations
"""

import argparse
import re
import subprocess
import sys
from pathlib import Path


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--min-exponent", type=int, default=16)
    p.add_argument("--max-exponent", type=int, default=20)
    p.add_argument("--resamples", type=int, default=100)
    args = p.parse_args(argv)
    script = Path(__file__).with_name("bench_study.py")
    print(f"{'N':>10} {'evaluations':>12} {'wall s':>8} {'peak RSS MB':>12}")
    for k in range(args.min_exponent, args.max_exponent + 1, 2):
        out = subprocess.run([sys.executable, str(script), "--n", str(2**k), "--resamples",
                              str(args.resamples)], capture_output=True, text=True, check=True)
        text = out.stdout
        evals = re.search(r"([\d,]+) evaluations", text).group(1)
        wall = re.search(r"total\s+([\d.]+) s", text).group(1)
        peak = re.search(r"peak RSS ([\d,]+) MB", text).group(1)
        print(f"{'2^' + str(k):>10} {evals:>12} {wall:>8} {peak:>12}", flush=True)


if __name__ == "__main__":
    main()
