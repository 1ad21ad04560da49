"""Benchmark: archive compression, measured on a real steady Sobol' archive.

    python benchmarks/bench_archive.py              # N = 2^18 (2.6 million rows), every filter
    python benchmarks/bench_archive.py --n 1048576  # N = 2^20 (10.5 million rows; ~1 GB RAM)
    python benchmarks/bench_archive.py --quick      # zlib 1, 4, 9 and the default only

Runs the 8-input steady Sobol' study of ``bench_study.py`` at N, loads its archive into
memory, chunks it like the run (the run's chunk size), and writes it again with
:func:`workbench.archive.write_archive` once per compression: zlib levels 1-9 with and
without the shuffle filter, and zstd / blosc (lz4, zstd) when this netCDF4 build has them
(``netCDF4.__has_zstandard_support__``, ``__has_blosc_support__``). For each: the write
time, the rate (uncompressed bytes of the numeric variables / write time), the file size
and its ratio to zlib level 4 (the former default, the baseline), and whether the file
opens with plain ``xarray.open_dataset`` (values equal) and with a plain ``ncdump`` (when
installed; run without the ``HDF5_PLUGIN_PATH`` that importing netCDF4 sets to the filter
plugins of its wheel, as a user's shell would: zstd and blosc need those plugins). The criterion (issue 15): >= 150 MB/s, <= 1.3 x the zlib-4 size, readable by
both; ``*`` marks the workbench's default (:data:`workbench.archive.COMPRESSION`).

Last, the ceiling of deflate (zlib, the one filter besides szip that every netCDF-4 reader
has) on this machine: Python's ``zlib.compress`` at levels 1 and 4 on the same bytes, in
blocks of ~1 MB of one variable (as the HDF5 chunks), on one core, with no HDF5 and no
I/O. HDF5 runs its filters serially, so no zlib write through netCDF4 can be faster.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

import netCDF4
import numpy as np
import xarray as xr

from workbench import parse_study, run_study
from workbench.archive import COMPRESSION, write_archive

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_study import STUDY  # noqa: E402  (the benchmark study, one definition)


def variants(quick: bool) -> dict[str, dict]:
    """Label -> netCDF4 compression keys."""
    out = {"none": {"zlib": False}}  # the cost of writing alone
    levels = (1, 4, 9) if quick else range(1, 10)
    for shuffle in (False, True):
        for level in levels:
            out[f"zlib {level}{' +shuffle' if shuffle else ''}"] = {
                "zlib": True, "complevel": level, "shuffle": shuffle}
    if quick:
        return out
    if getattr(netCDF4, "__has_zstandard_support__", 0):
        for level in (1, 3):
            for shuffle in (False, True):
                out[f"zstd {level}{' +shuffle' if shuffle else ''}"] = {
                    "compression": "zstd", "complevel": level, "shuffle": shuffle}
    if getattr(netCDF4, "__has_blosc_support__", 0):
        for codec in ("blosc_lz4", "blosc_zstd"):
            out[f"{codec} 4"] = {"compression": codec, "complevel": 4, "blosc_shuffle": 1}
    return out


def readable(path: Path, reference: xr.Dataset) -> tuple[bool, str]:
    """(plain ``xarray.open_dataset`` reads equal values, ``ncdump -h`` result)."""
    try:  # every variable (the inputs: one per input, as plain xarray shows them)
        with xr.open_dataset(path) as ds:
            ok = set(ds.variables) == set(reference.variables) and all(
                np.array_equal(ds[v].values, reference[v].values,
                               equal_nan=ds[v].dtype.kind == "f")
                for v in reference.variables)
    except Exception:  # noqa: BLE001 - a filter this build cannot read: report, not crash
        ok = False
    if shutil.which("ncdump") is None:
        return ok, "n/a"
    # -h: the header; -v n_effective: a variable's data through the filter (an unreadable
    # filter fails here)
    # filter), as a plain ncdump runs: without the HDF5_PLUGIN_PATH that importing netCDF4
    # sets to the wheel's own filter plugins
    env = {k: v for k, v in os.environ.items() if k != "HDF5_PLUGIN_PATH"}
    runs = [subprocess.run(["ncdump", *flags, str(path)], capture_output=True, text=True, env=env)
            for flags in (["-h"], ["-v", "n_effective"])]
    return ok, "yes" if all(r.returncode == 0 and "error" not in r.stderr.lower() for r in runs) else "no"


def deflate_rate(ds: xr.Dataset, level: int, block: int = 2**20) -> float:
    """MB/s of ``zlib.compress(level)`` alone over the numeric bytes of ``ds``: every
    variable one column at a time (the input matrix as its per-input variables), in
    ``block``-byte pieces (module docstring)."""
    columns = []
    for name, var in ds.variables.items():
        if var.dtype.kind not in "fiub" or var.ndim == 0:
            continue
        values = np.asarray(var.values)
        if name == "inputs":
            columns += [np.ascontiguousarray(values[:, j]) for j in range(values.shape[1])]
        else:
            columns.append(np.ascontiguousarray(values))
    total, t = 0, time.perf_counter()
    for col in columns:
        data = memoryview(col.reshape(-1).view(np.uint8))
        for start in range(0, len(data), block):
            zlib.compress(data[start:start + block], level)
        total += len(data)
    return total / (time.perf_counter() - t) / 1e6


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=2**18, help="Sobol' base N (default 2^18)")
    p.add_argument("--quick", action="store_true", help="zlib 1, 4, 9 (with/without shuffle)")
    args = p.parse_args(argv)
    study = parse_study(STUDY.format(n=args.n, resamples=100), source="bench")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        run = run_study(study, output=tmp / "run.nc")
        chunk = int(run.attrs["chunk_size"])
        run.close()
        with xr.open_dataset(tmp / "run.nc") as f:
            ds = f.load()
        ds.attrs.clear()
        blocks = ds.chunk({"sample": chunk, "design_sample": chunk} if "design_sample" in ds.dims
                          else {"sample": chunk})
        raw = sum(v.nbytes for v in ds.variables.values() if v.dtype.kind in "fiub")
        print(f"steady Sobol' archive, N = {args.n}: {ds.sizes['sample']:,} rows, "
              f"{raw / 1e6:.0f} MB uncompressed, written in blocks of {chunk:,} rows; "
              f"netCDF {netCDF4.__netcdf4libversion__}, HDF5 {netCDF4.__hdf5libversion__}")
        print(f"{'compression':22s} {'write s':>8s} {'MB/s':>7s} {'file MB':>8s} {'x zlib-4':>8s} "
              f"{'xarray':>7s} {'ncdump':>7s} {'criterion':>10s}", flush=True)
        rows = []
        todo = variants(args.quick)
        ceiling = {level: deflate_rate(ds, level) for level in (1, 4)}
        for label in ["zlib 4"] + [k for k in todo if k != "zlib 4"]:  # the baseline first
            comp = todo[label]
            path = tmp / "v.nc"
            t = time.perf_counter()
            try:
                write_archive(blocks, path, compression=comp)
            except OSError as exc:  # e.g. this build's blosc refusing incompressible blocks
                print(f"{label:22s} write failed: {str(exc)[:60]}", flush=True)
                continue
            dt = time.perf_counter() - t
            ok, dump = readable(path, ds)
            size = path.stat().st_size
            path.unlink()
            rows.append((label, comp, dt, size, ok, dump))
            rate, rel = raw / dt / 1e6, size / rows[0][3]
            met = rate >= 150 and rel <= 1.3 and ok and dump != "no"
            star = "*" if comp == COMPRESSION else " "
            print(f"{label + star:22s} {dt:8.2f} {rate:7.0f} {size / 1e6:8.1f} {rel:8.2f} "
                  f"{'yes' if ok else 'no':>7s} {dump:>7s} {'met' if met else '-':>10s}", flush=True)
    base = rows[0]
    default = next((r for r in rows if r[1] == COMPRESSION), None)
    if default is not None:
        print(f"default ({default[0]}) against zlib 4: {base[2] / default[2]:.1f} x faster, "
              f"{default[3] / base[3]:.2f} x the size")
    print("deflate alone on the same bytes (zlib.compress, ~1 MB blocks, one core, no HDF5, "
          "no I/O): " + ", ".join(f"level {k} {v:.0f} MB/s" for k, v in ceiling.items())
          + ": the ceiling of a zlib write through netCDF4 (HDF5 filters serially)")


if __name__ == "__main__":
    main()
