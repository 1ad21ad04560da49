"""Run a study end to end: design -> chunks -> model -> analysis -> archive.

Data flows one way: the study's uncertain inputs become a :class:`~workbench.methods.Problem`,
the method samples a :class:`~workbench.methods.Design`, the design's rows are evaluated by the
vectorised model in chunks (each finished chunk is checkpointed beside the output), the
outputs are analysed by the same method, and everything lands in one self-describing
:class:`xarray.Dataset` that is written atomically as NetCDF.

Chunks, checkpoints and resume
------------------------------
Rows are split into fixed chunks (``[execution] chunk_size`` or ``--chunk-size``). Each
finished chunk is saved as ``OUT.nc.partial/chunk_NNNNNN.npz`` next to a ``manifest.json``
holding the study's hash and the chunk size. Running the same study again reuses the
finished chunks (and says how many), a changed study refuses to (and says so), ``fresh=True``
discards them. The partial folder is removed only after the archive is complete. Every
sample's arithmetic is independent of the chunk it lands in, so results are identical bit
for bit whatever the chunk size, the number of workers or the interruptions.

Parallel and distributed
------------------------
By default chunks run in this process (the physics core uses both cores itself). With
``workers=N`` a ``dask.distributed.LocalCluster`` of N worker processes is started; with
``scheduler="tcp://host:port"`` the chunks go to an existing dask cluster. Lost chunks are
retried by dask; results are gathered in chunk order.
"""

from __future__ import annotations

import json
import os
import re
import contextlib
import shutil
import sys
import tempfile
import time
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import xarray as xr

from workbench import registry
from workbench.archive import provenance, write_archive
from workbench.methods import Problem, get_method
from workbench.study import Study, load_study

__all__ = ["run_study", "evaluate_rows", "default_output_path", "variable_name",
           "DEFAULT_CHUNK_SIZE", "RunInterrupted"]

#: Rows per chunk when the study does not say: steady outputs need ~1 kB per row in flight,
#: so 2^16 rows keep peak memory far below 2 GB; trajectories chunk further inside.
DEFAULT_CHUNK_SIZE = 65536

_ANALYSIS_ONLY = ("on_failure", "fill_value")


class RunInterrupted(KeyboardInterrupt):
    """Raised on Ctrl-C after the finished chunks are safe; the message says how to resume."""


def variable_name(label: str) -> str:
    """Archive variable name of an analysed output: ``log10(thrust_to_drag)`` ->
    ``log10_thrust_to_drag`` (NetCDF- and attribute-access-friendly)."""
    return re.sub(r"[^A-Za-z0-9_]+", "_", label).strip("_")


def default_output_path(study_path, study: Study) -> Path:
    """``results/<name>.nc`` beside the study file."""
    return Path(study_path).resolve().parent / "results" / f"{study.name}.nc"


# ---- the model, row by row ------------------------------------------------------------

def evaluate_rows(model: str, fixed: dict, names: tuple[str, ...], values: np.ndarray,
                  outputs: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Evaluate a block of design rows: the function each chunk runs (locally or on dask).

    Parameters
    ----------
    model : {"haor", "ishigami", "sobol-g"}
        The model.
    fixed : dict
        Fixed inputs (``[model]`` of the study).
    names : tuple of str
        Uncertain inputs, the columns of ``values``.
    values : ndarray, shape (rows, len(names))
        Input values.
    outputs : tuple of str
        Model outputs to compute (raw names, before any ``log10``).

    Returns
    -------
    dict
        Output name -> array (rows, ...) and ``"status"`` -> int8 (rows,). Curves and time
        series also return their coordinate under ``"coord:<dim>"``.
    """
    values = np.asarray(values, dtype=float)
    rows = values.shape[0]
    columns = {name: values[:, j] for j, name in enumerate(names)}
    if model == "haor":
        from workbench.core import evaluate

        ds = evaluate(list(outputs), on_invalid="flag", **fixed, **columns)
        out = {name: ds[name].values for name in outputs}
        out["status"] = ds["status"].values.astype(np.int8)
        for dim in ds.dims:
            if dim != "sample":
                out[f"coord:{dim}"] = ds[dim].values
        return out
    from workbench import verification

    if model == "ishigami":
        y = verification.ishigami(columns["x1"], columns["x2"], columns["x3"],
                                  a=float(fixed.get("a", 7.0)), b=float(fixed.get("b", 0.1)))
    elif model == "sobol-g":
        a = [float(v) for v in fixed["a"]]
        x = np.stack([columns[f"x{i + 1}"] for i in range(len(a))], axis=1)
        y = verification.sobol_g(x, a)
    else:
        raise ValueError(f"unknown model {model!r}")
    status = np.where(np.isfinite(y), registry.STATUS["ok"], registry.STATUS["non-finite"])
    return {"y": np.broadcast_to(y, (rows,)).copy(), "status": status.astype(np.int8)}


# ---- checkpoints ----------------------------------------------------------------------

class _Checkpoint:
    """Finished chunks of one run, saved beside the output as ``OUT.nc.partial/``."""

    def __init__(self, output: Path, study_hash: str, chunk_size: int, n_rows: int,
                 fresh: bool, log):
        self.dir = output.with_name(output.name + ".partial")
        self.log = log
        manifest = {"study_hash": study_hash, "chunk_size": chunk_size, "rows": n_rows}
        path = self.dir / "manifest.json"
        if fresh and self.dir.exists():
            shutil.rmtree(self.dir)
            log(f"--fresh: discarded the checkpoint in {self.dir}")
        if path.exists():
            old = json.loads(path.read_text())
            if old.get("study_hash") != study_hash:
                raise ValueError(
                    f"{self.dir} holds chunks of a different study (hash "
                    f"{old.get('study_hash', '?')[:12]}, this study {study_hash[:12]}); they "
                    "will not be reused. Rerun with --fresh to discard them, or choose "
                    "another output path")
            if old.get("chunk_size") != chunk_size or old.get("rows") != n_rows:
                log(f"resuming with the checkpoint's chunk size {old['chunk_size']} "
                    f"(not {chunk_size})")
                manifest = old
        self.chunk_size = int(manifest["chunk_size"])
        self.dir.mkdir(parents=True, exist_ok=True)
        _atomic_write_text(path, json.dumps(manifest, indent=1))

    def path(self, index: int) -> Path:
        return self.dir / f"chunk_{index:06d}.npz"

    def load(self, index: int):
        p = self.path(index)
        if not p.exists():
            return None
        try:
            with np.load(p, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except Exception:  # a damaged chunk (power loss mid-write) is simply recomputed
            p.unlink(missing_ok=True)
            return None

    def save(self, index: int, result: dict) -> None:
        p = self.path(index)
        tmp = p.with_name(p.name + ".tmp")
        with open(tmp, "wb") as fh:
            np.savez(fh, **result)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)

    def remove(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)


def evaluation_hash(study: Study, values: np.ndarray, outputs) -> str:
    """Identity of a run's *evaluations*: what the checkpointed chunks depend on.

    SHA-256 of the model, its fixed inputs, the evaluated outputs and the design's input
    values (bytes). Analysis-only settings (failure policy, bootstrap resamples, confidence
    level, thresholds, PCE order, ...) do not enter, so changing them after a long run reuses
    every chunk; anything that changes a single evaluated number does.
    """
    import hashlib

    h = hashlib.sha256()
    h.update(json.dumps({"model": study.model, "fixed": study.fixed, "outputs": list(outputs),
                         "workbench": provenance()["workbench_version"]},
                        sort_keys=True, default=str).encode())
    h.update(np.ascontiguousarray(values, dtype=float).tobytes())
    return h.hexdigest()


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


# ---- execution ------------------------------------------------------------------------

def _chunks(n_rows: int, chunk_size: int) -> list[slice]:
    return [slice(i, min(i + chunk_size, n_rows)) for i in range(0, n_rows, chunk_size)]


def _progress(total: int, quiet: bool):
    if quiet:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="eval", unit_scale=True, file=sys.stderr,
                desc="evaluating", smoothing=0.1)


def _execute(study: Study, values: np.ndarray, names, outputs, checkpoint, quiet, log):
    """Evaluate every chunk (reusing checkpointed ones); returns the chunk results in order."""
    slices = _chunks(values.shape[0], checkpoint.chunk_size)
    results: list[dict | None] = [checkpoint.load(i) for i in range(len(slices))]
    reused = sum(r is not None for r in results)
    if reused:
        log(f"reusing {reused} of {len(slices)} finished chunks from {checkpoint.dir}")
    todo = [i for i, r in enumerate(results) if r is None]
    bar = _progress(values.shape[0], quiet)
    if bar is not None:
        bar.update(sum(slices[i].stop - slices[i].start for i, r in enumerate(results)
                       if r is not None))
    args = (study.model, dict(study.fixed), tuple(names))
    try:
        if study.execution.get("workers") or study.execution.get("scheduler"):
            _execute_dask(study, values, slices, todo, args, outputs, results, checkpoint, bar,
                          log)
        else:
            for i in todo:
                results[i] = evaluate_rows(*args, values[slices[i]], outputs)
                checkpoint.save(i, results[i])
                if bar is not None:
                    bar.update(slices[i].stop - slices[i].start)
    except KeyboardInterrupt:
        done = sum(r is not None for r in results)
        raise RunInterrupted(
            f"interrupted: {done} of {len(slices)} chunks are saved in {checkpoint.dir}; "
            "run the same command again to resume") from None
    finally:
        if bar is not None:
            bar.close()
    return results, reused


def _execute_dask(study, values, slices, todo, args, outputs, results, checkpoint, bar, log):
    from dask.distributed import Client, LocalCluster, as_completed

    scheduler = study.execution.get("scheduler")
    cluster = None
    if scheduler:
        client = Client(scheduler)
        log(f"dask: sending chunks to {scheduler}")
    else:
        n = int(study.execution["workers"])
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
        log(f"dask: local cluster with {n} workers")
    try:
        futures = {client.submit(evaluate_rows, *args, values[slices[i]], outputs,
                                 key=f"haor-chunk-{checkpoint.dir.name}-{i}", retries=3,
                                 pure=False): i for i in todo}
        for fut in as_completed(futures):
            i = futures[fut]
            results[i] = fut.result()
            checkpoint.save(i, results[i])
            if bar is not None:
                bar.update(slices[i].stop - slices[i].start)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ---- the run --------------------------------------------------------------------------

def _model_outputs(study: Study) -> tuple[str, ...]:
    names = [o.name for o in study.outputs] + list(study.store)
    return tuple(dict.fromkeys(names))


def _concat(results: list[dict], key: str) -> np.ndarray:
    return np.concatenate([r[key] for r in results], axis=0)


def run_study(study: Study | str | os.PathLike, output: str | os.PathLike | None = None, *,
              fresh: bool = False, quiet: bool = True, chunk_size: int | None = None,
              workers: int | None = None, scheduler: str | None = None) -> xr.Dataset:
    """Run a study: sample, evaluate, analyse; return (and optionally write) the archive.

    Parameters
    ----------
    study : Study or path
        A validated study, or the path of a study file.
    output : path, optional
        Where to write the NetCDF archive. Without it nothing is written, except checkpoints
        in a temporary folder that is removed at the end.
    fresh : bool
        Discard checkpointed chunks of an earlier, interrupted run.
    quiet : bool
        No progress bar and no log lines (the CLI passes ``False``).
    chunk_size, workers, scheduler
        Override the study's ``[execution]`` settings.

    Returns
    -------
    xarray.Dataset
        The archive (layout in ``docs/archive.md``).

    Raises
    ------
    workbench.study.StudyError
        The study file is invalid.
    workbench.methods.FailedSamplesError
        Samples failed and ``on_failure = "error"``.
    RunInterrupted
        Ctrl-C; finished chunks are kept for a resume.
    """
    if not isinstance(study, Study):
        study = load_study(study)
    study = study.with_overrides(chunk_size=chunk_size, workers=workers, scheduler=scheduler)
    if study.method == "sweep":
        from workbench.sweep import run_sweep

        return run_sweep(study, output, fresh=fresh, quiet=quiet)

    def log(msg):
        if not quiet:
            print(msg, file=sys.stderr)

    t0 = time.perf_counter()
    _warn_unused_inputs(study)
    method = get_method(study.method)
    problem = Problem(tuple(study.parameters))
    sample_options = {k: v for k, v in study.options.items() if k not in _ANALYSIS_ONLY}
    design = method.sample(problem, study.samples, study.seed, **sample_options)
    t_sample = time.perf_counter()

    outputs = _model_outputs(study)
    chunk = int(study.execution.get("chunk_size", DEFAULT_CHUNK_SIZE))
    with output_target(output) as target:
        checkpoint = _Checkpoint(target, evaluation_hash(study, design.values, outputs), chunk,
                                 design.n_samples, fresh, log)
        results, reused = _execute(study, design.values, problem.names, outputs, checkpoint,
                                   quiet, log)
        t_eval = time.perf_counter()
        try:
            ds = _assemble(study, design, results, method)
        except KeyboardInterrupt:
            raise RunInterrupted(
                f"interrupted during the analysis: all chunks are saved in {checkpoint.dir}; "
                "run the same command again to analyse without re-evaluating") from None
        t_analyse = time.perf_counter()
        ds.attrs.update({"timing_sample_s": round(t_sample - t0, 3),
                         "timing_evaluate_s": round(t_eval - t_sample, 3),
                         "timing_analyse_s": round(t_analyse - t_eval, 3),
                         "chunks_reused": reused})
        if output is not None:
            ds.attrs["wall_time_s"] = round(time.perf_counter() - t0, 3)
            write_archive(ds, target)
        wall = time.perf_counter() - t0
        ds.attrs["timing_write_s"] = round(wall - (t_analyse - t0), 3)
        ds.attrs["wall_time_s"] = round(wall, 3)
        checkpoint.remove()
        log(summary_line(ds, wall))
    return ds


@contextlib.contextmanager
def output_target(output):
    """The archive path to checkpoint beside; without one, a temporary folder removed after."""
    if output is not None:
        yield Path(output)
        return
    tmpdir = tempfile.mkdtemp(prefix="haor-run-")
    try:
        yield Path(tmpdir) / "run.nc"
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def _warn_unused_inputs(study: Study) -> None:
    """Warn about uncertain inputs that the chosen thrust model ignores (index 0 by design)."""
    if study.model != "haor":
        return
    thrust = study.fixed.get("thrust", registry.INPUTS["thrust"].default)
    for p in study.parameters:
        models = registry.THRUST_MODEL_INPUTS.get(p.name)
        if models and thrust not in models:
            warnings.warn(f"uncertain input {p.name!r} does not enter the {thrust!r} thrust "
                          f"model (only {', '.join(repr(m) for m in models)}): its indices "
                          "will be 0", stacklevel=3)


def summary_line(ds: xr.Dataset, wall: float) -> str:
    """The one line printed at the end of a run: evaluations, time, rate, failures by reason."""
    n = int(ds.attrs["n_evaluations"])
    counts = Counter(int(s) for s in np.asarray(ds["status"].values).ravel())
    names = {v: k for k, v in registry.STATUS.items()}
    failed = ", ".join(f"{names[c]}: {k}" for c, k in sorted(counts.items()) if c != 0)
    t_eval = max(float(ds.attrs.get("timing_evaluate_s", wall)), 1e-9)
    return (f"{n} evaluations in {t_eval:.2f} s ({n / t_eval:,.0f} evaluations/s; "
            f"{wall:.2f} s in all with the analysis); failed samples: {failed or 'none'}")


def _assemble(study: Study, design, results, method) -> xr.Dataset:
    """Build the archive Dataset from the design, the chunk results and the analysis."""
    n = design.n_samples
    status = _concat(results, "status").astype(np.int8)
    coords = {"sample": np.arange(n), "parameter": list(design.names)}
    data = {"inputs": (("sample", "parameter"), design.values,
                       {"long_name": "uncertain input values of every sample",
                        "units": "various (see parameter_units)"})}
    coords["parameter_units"] = ("parameter", [_units(study.model, p) for p in design.names])

    analysed = {}
    labels = []
    for spec in study.outputs:
        raw = _concat(results, spec.name)
        with np.errstate(all="ignore"):
            val = np.asarray(spec.apply(raw), dtype=float)
        var = variable_name(spec.label)
        labels.append(var)
        analysed[var] = val
        meta = _output_meta(study.model, spec.name)
        units = meta[0] if spec.transform == "identity" else "1"
        long_name = meta[1] if spec.transform == "identity" else f"log10 of {meta[1]}"
        data[var] = (("sample",), val, {"units": units, "long_name": long_name,
                                        "label": spec.label})
        bad = ~np.isfinite(val) & (status == registry.STATUS["ok"])
        status[bad] = registry.STATUS["non-finite"]
    for name in study.store:
        raw = _concat(results, name)
        meta = _output_meta(study.model, name)
        out_spec = registry.OUTPUTS.get(name)
        dims = ("sample",) + (out_spec.dims if out_spec else ())
        data[f"{name}_series" if name in analysed else name] = (
            dims, raw, {"units": meta[0], "long_name": meta[1]})
        for dim in dims[1:]:
            coord = results[0].get(f"coord:{dim}")
            if coord is not None:
                coords[dim] = (dim, coord, _coord_attrs(dim))
    data["status"] = (("sample",), status, registry.status_attrs())
    ds = xr.Dataset(data, coords=coords)
    ds["sample"].attrs.update(long_name="sample (design row)", units="1")
    ds["parameter"].attrs.update(long_name="uncertain input")
    ds["parameter_units"].attrs.update(long_name="units of the uncertain input")

    hard = np.isin(status, [registry.STATUS[k] for k in registry.HARD_FAILURES])
    analysis = method.analyse(design, {v: analysed[v] for v in labels},
                              np.where(hard, status, 0),
                              on_failure=study.options.get("on_failure", "error"),
                              fill_value=study.options.get("fill_value"))
    analysis = analysis.rename({d: f"design_{d}" for d in analysis.dims if d == "sample"})
    ds = ds.merge(analysis, compat="override", combine_attrs="override")
    ds = ds.assign_coords(output=("output", labels))
    ds["output"].attrs["long_name"] = "analysed output"
    if study.method == "sobol":
        ds = _time_resolved_indices(ds, study, design, method, np.where(hard, status, 0))

    attrs = study_attrs(study)
    attrs.update({"samples": int(study.samples), "n_evaluations": int(n)})
    attrs.update({f"design_{k}": v for k, v in design.attrs().items()})
    attrs.update(analysis.attrs)
    attrs.update(provenance())
    ds.attrs = attrs
    return ds


def study_attrs(study: Study) -> dict:
    """The archive's global attributes that describe the study (provenance is added apart)."""
    return {
        "title": f"HAOR workbench study {study.name}",
        "study_name": study.name,
        "study_description": study.description,
        "study_text": study.source_text,
        "study_path": study.source_path or "",
        "study_hash": study.hash(),
        "model": study.model,
        "method": study.method,
        "seed": int(study.seed),
        "options": json.dumps(study.options, sort_keys=True, default=str),
        "fixed_inputs": json.dumps(study.fixed, sort_keys=True, default=str),
        "history": "created by `haor run`",
    }


def _time_resolved_indices(ds, study, design, method, status) -> xr.Dataset:
    """Sobol' indices along time for stored time series: ``S1_series(series, parameter, time)``.

    Each stored output with a ``time`` dimension is analysed at every stored time by the
    same Sobol' analyser as the scalar outputs (one output per time step). Base-sample groups
    with a NaN at a time step (a crashed trajectory) are dropped at that step, so the
    estimator stays valid; ``n_effective_series(series, time)`` says how many remained.
    """
    series = [name for name in study.store
              if "time" in (registry.OUTPUTS[name].dims if name in registry.OUTPUTS else ())]
    if not series:
        return ds
    out = {}
    for name in series:
        var = f"{name}_series" if f"{name}_series" in ds else name
        values = ds[var].transpose("sample", "time").values
        cols = {f"t{i}": values[:, i] for i in range(values.shape[1])}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # constant columns (t = 0) give NaN indices
            res = method.analyse(design, cols, status, on_failure="drop")
        for key in ("S1", "S1_conf", "ST", "ST_conf"):
            out.setdefault(key, []).append(res[key].values)
        out.setdefault("n_effective", []).append(res["n_effective"].values)
    ds = ds.assign_coords(series=("series", series))
    ds["series"].attrs["long_name"] = "analysed time series"
    for key in ("S1", "S1_conf", "ST", "ST_conf"):
        arr = np.stack(out[key])  # (series, time, parameter)
        ds[f"{key}_series"] = (("series", "time", "parameter"), arr, {
            "units": "1", "long_name": f"{key} Sobol' index along time"
            + (" (confidence half-width)" if key.endswith("conf") else "")})
        ds[f"{key}_series"] = ds[f"{key}_series"].transpose("series", "parameter", "time")
    ds["n_effective_series"] = (("series", "time"), np.stack(out["n_effective"]),
                                {"units": "1", "long_name": "base samples used at each time"})
    return ds


def _units(model: str, name: str) -> str:
    spec = registry.INPUTS.get(name) if model == "haor" else None
    return spec.units if spec is not None else "1"


def _output_meta(model: str, name: str) -> tuple[str, str]:
    if model == "haor":
        o = registry.get_output(name)
        return o.units, o.long_name
    return "1", f"{model} function value"


def _coord_attrs(dim: str) -> dict:
    return {"time": {"units": "s", "long_name": "time since burnout"},
            "speed": {"units": "m/s", "long_name": "flight speed"}}.get(dim, {})
