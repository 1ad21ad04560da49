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

Memory
------
Nothing is held whole: a generated design (Sobol', Monte Carlo) makes each chunk's rows on
demand, every chunk file keeps its input values, outputs and status, the archive is written
from the chunk files one chunk at a time, and a large Sobol' analysis reads them block by
block (:func:`workbench.methods.sobol.streamed_estimates`). See ``docs/running.md``.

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
from pathlib import Path

import numpy as np
import xarray as xr

from workbench import registry
from workbench.archive import open_archive, provenance, write_archive
from workbench.methods import Design, Problem, get_method
from workbench.study import Study, load_study

__all__ = ["run_study", "evaluate_rows", "default_output_path", "variable_name",
           "DEFAULT_CHUNK_SIZE", "RunInterrupted"]

#: Rows per chunk when the study does not say: steady outputs need ~1 kB per row in flight,
#: so 2^16 rows keep a chunk below 100 MB; trajectories chunk further inside.
DEFAULT_CHUNK_SIZE = 65536

#: Output bytes per chunk that :func:`default_chunk_size` aims at for wide rows (stored
#: curves and time series).
CHUNK_OUTPUT_BYTES = 64 * 2**20

#: Results up to this size are returned by :func:`run_study` in memory (the file closed);
#: larger ones as the archive opened lazily.
IN_MEMORY_RESULT_BYTES = 256 * 2**20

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
    """Finished chunks of one run, saved beside the output as ``OUT.nc.partial/``.

    Every chunk file holds the chunk's outputs, its status codes and the input values it was
    evaluated on (``input_values``), so a resume can check each reused chunk against the
    design and the archive's ``inputs`` are read back from disk instead of held in memory.
    """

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
                raise self.changed(f"hash {old.get('study_hash', '?')[:12]}, this study "
                                   f"{study_hash[:12]}")
            if old.get("chunk_size") != chunk_size:
                log(f"resuming with the checkpoint's chunk size {old['chunk_size']} "
                    f"(not {chunk_size})")
                manifest = old
        self.chunk_size = int(manifest["chunk_size"])
        self.dir.mkdir(parents=True, exist_ok=True)
        _atomic_write_text(path, json.dumps(manifest, indent=1))

    def changed(self, why: str) -> ValueError:
        return ValueError(
            f"{self.dir} holds chunks of a different study ({why}); they will not be reused. "
            "Rerun with --fresh to discard them, or choose another output path")

    def path(self, index: int) -> Path:
        return self.dir / f"chunk_{index:06d}.npz"

    def load(self, index: int):
        """The whole chunk as a dict, or None when it is missing or damaged."""
        p = self.path(index)
        if not p.exists():
            return None
        try:
            with np.load(p, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except Exception:  # a damaged chunk (power loss mid-write) is simply recomputed
            p.unlink(missing_ok=True)
            return None

    def member(self, index: int, key: str) -> np.ndarray:
        """One array of a finished chunk (the others are not read)."""
        return _load_member(str(self.path(index)), key)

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


def evaluation_hash(study: Study, names, n_rows: int, outputs) -> str:
    """Identity of a run's *evaluations*, apart from the input values.

    SHA-256 of the model, its fixed inputs, the evaluated outputs, the uncertain inputs'
    names, the number of design rows and the workbench version. The input values are checked
    chunk by chunk instead (each chunk file keeps the values it was evaluated on), so the
    design is never held whole. Analysis-only settings (failure policy, bootstrap resamples,
    confidence level, thresholds, PCE order, ...) do not enter, so changing them after a long
    run reuses every chunk; anything that changes a single evaluated number does not.
    """
    import hashlib

    h = hashlib.sha256()
    h.update(json.dumps({"model": study.model, "fixed": study.fixed, "outputs": list(outputs),
                         "names": list(names), "rows": int(n_rows),
                         "workbench": provenance()["workbench_version"]},
                        sort_keys=True, default=str).encode())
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


def _rows(source, s: slice) -> np.ndarray:
    """Input values of the rows ``s`` of a design (generated on demand) or of an array."""
    if isinstance(source, Design):
        return source.value_rows(s.start, s.stop)
    return np.asarray(source[s], dtype=float)


def _n_rows(source) -> int:
    return source.n_samples if isinstance(source, Design) else int(np.shape(source)[0])


def evaluate_chunk(model: str, fixed: dict, names: tuple[str, ...], outputs: tuple[str, ...],
                   source, start: int, stop: int) -> dict[str, np.ndarray]:
    """Generate the rows ``start .. stop - 1`` of ``source`` and evaluate them (one task).

    ``source`` is a :class:`~workbench.methods.Design` (whose rows a dask worker generates
    itself, so the design never travels) or the input values of exactly these rows. The
    result is :func:`evaluate_rows`' plus ``"input_values"``, the rows evaluated.
    """
    if isinstance(source, Design):
        values = source.value_rows(start, stop)
    else:
        values = np.asarray(source, dtype=float)
    out = evaluate_rows(model, fixed, names, values, outputs)
    out["input_values"] = np.ascontiguousarray(values, dtype=float)
    return out


def _execute(study: Study, source, names, outputs, checkpoint, quiet, log) -> int:
    """Make sure every chunk of ``source``'s rows is evaluated and saved in ``checkpoint``.

    Finished chunks are reused after checking that they were evaluated on exactly these
    input values; the others are evaluated (here or on dask) and saved one by one, so no
    more than the chunks in flight are ever in memory. Returns the number reused.
    """
    n_rows = _n_rows(source)
    slices = _chunks(n_rows, checkpoint.chunk_size)
    todo = []
    for i, s in enumerate(slices):
        old = checkpoint.load(i)
        if old is None:
            todo.append(i)
        elif not np.array_equal(old.get("input_values"), _rows(source, s)):
            raise checkpoint.changed(f"chunk {i} was evaluated on other input values: the "
                                     "parameters, seed or samples changed")
    reused = len(slices) - len(todo)
    if reused:
        log(f"reusing {reused} of {len(slices)} finished chunks from {checkpoint.dir}")
    bar = _progress(n_rows, quiet)
    if bar is not None:
        bar.update(n_rows - sum(slices[i].stop - slices[i].start for i in todo))
    args = (study.model, dict(study.fixed), tuple(names), tuple(outputs))
    done = reused
    try:
        if study.execution.get("workers") or study.execution.get("scheduler"):
            for i in _execute_dask(study, source, slices, todo, args, checkpoint, log):
                done += 1
                if bar is not None:
                    bar.update(slices[i].stop - slices[i].start)
        else:
            for i in todo:
                s = slices[i]
                checkpoint.save(i, evaluate_chunk(*args, source, s.start, s.stop))
                done += 1
                if bar is not None:
                    bar.update(s.stop - s.start)
    except KeyboardInterrupt:
        raise RunInterrupted(
            f"interrupted: {done} of {len(slices)} chunks are saved in {checkpoint.dir}; "
            "run the same command again to resume") from None
    finally:
        if bar is not None:
            bar.close()
    return reused


def _execute_dask(study, source, slices, todo, args, checkpoint, log):
    """Evaluate the chunks ``todo`` on dask, saving each as it arrives; yields its index."""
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
        # A generated design is a recipe of under a kilobyte: every task carries it and
        # generates its own rows. Held rows are sliced and sent.
        generated = isinstance(source, Design) and source.generated_rows

        def submit(i):
            s = slices[i]
            task_source = source if generated else _rows(source, s)
            return client.submit(evaluate_chunk, *args, task_source, s.start, s.stop,
                                 key=f"haor-chunk-{checkpoint.dir.name}-{i}", retries=3,
                                 pure=False)

        # A bounded window of chunks in flight, 4 per worker thread (recounted as workers
        # join or leave, e.g. an adaptive dask-jobqueue cluster): results arrive in any
        # order and are saved at once, so memory does not grow with the number of chunks.
        pending = list(todo)
        futures = {}
        queue = as_completed()

        def top_up():
            window = 4 * max(1, sum(client.nthreads().values()))
            while pending and len(futures) < window:
                j = pending.pop(0)
                fut = submit(j)
                futures[fut] = j
                queue.add(fut)

        top_up()
        for fut in queue:
            i = futures.pop(fut)
            result = fut.result()
            if generated and not np.array_equal(result["input_values"], _rows(source, slices[i])):
                raise RuntimeError(
                    f"a dask worker generated other input values for chunk {i} than this "
                    "machine does: the workers' numpy/scipy/chaospy versions differ from the "
                    "driver's; install the same environment on every worker")
            checkpoint.save(i, result)
            fut.release()
            yield i
            top_up()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ---- the run --------------------------------------------------------------------------

def _model_outputs(study: Study) -> tuple[str, ...]:
    names = [o.name for o in study.outputs] + list(study.store)
    return tuple(dict.fromkeys(names))


def default_chunk_size(study: Study, source, names, outputs) -> int:
    """Rows per chunk when the study does not say.

    :data:`DEFAULT_CHUNK_SIZE` rows, fewer when stored curves or time series make a row
    wide: one row is evaluated first, and the chunk gets as many rows (a power of 2, at
    least 256) as fit :data:`CHUNK_OUTPUT_BYTES` of outputs. What a run holds at once is then
    a few chunks plus the analysed outputs, whatever N.
    """
    wide = [o for o in outputs if o in registry.OUTPUTS and registry.OUTPUTS[o].dims]
    if study.model != "haor" or not wide or _n_rows(source) == 0:
        return DEFAULT_CHUNK_SIZE
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        probe = evaluate_rows(study.model, dict(study.fixed), tuple(names),
                              _rows(source, slice(0, 1)), tuple(outputs))
    per_row = 64 + sum(v.nbytes for k, v in probe.items() if not k.startswith("coord:"))
    fit = max(1, CHUNK_OUTPUT_BYTES // per_row)
    return int(min(DEFAULT_CHUNK_SIZE, max(256, 1 << (fit.bit_length() - 1))))


def _load_member(path: str, key: str) -> np.ndarray:
    """One array of a chunk file (npz members are read one by one)."""
    with np.load(path, allow_pickle=False) as z:
        return z[key]


def _lazy_chunks(checkpoint, slices, func, arg, dtype, trailing=()) -> "dask.array.Array":  # noqa: F821
    """``func(chunk_path, arg)`` of every chunk file as one lazy dask array along ``sample``
    (each chunk is read when the array is written or computed)."""
    import dask
    import dask.array as da

    parts = [da.from_delayed(dask.delayed(func, pure=False)(str(checkpoint.path(i)), arg),
                             shape=(s.stop - s.start,) + tuple(trailing), dtype=dtype)
             for i, s in enumerate(slices)]
    return da.concatenate(parts, axis=0)


def _chunked(checkpoint, slices, key: str) -> "dask.array.Array":  # noqa: F821
    """One stored array of every chunk file, lazily (shape and dtype from the first chunk)."""
    first = checkpoint.member(0, key)
    return _lazy_chunks(checkpoint, slices, _load_member, key, first.dtype, first.shape[1:])


def _chunk_output(path: str, spec) -> np.ndarray:
    """An analysed output of one chunk: the model output with the study's transform."""
    with np.errstate(all="ignore"):
        return np.asarray(spec.apply(_load_member(path, spec.name)), dtype=float)


def _chunk_status(path: str, specs) -> np.ndarray:
    """Status codes of one chunk; an ok sample with a NaN/inf analysed output becomes
    ``non-finite``."""
    status = _load_member(path, "status").astype(np.int8)
    for spec in specs:
        bad = ~np.isfinite(_chunk_output(path, spec)) & (status == registry.STATUS["ok"])
        status[bad] = registry.STATUS["non-finite"]
    return status


def _chunk_hard_status(path: str, specs) -> np.ndarray:
    """Status of one chunk for the analysers: only the codes that exclude a whole sample."""
    status = _chunk_status(path, specs)
    hard = [registry.STATUS[k] for k in registry.HARD_FAILURES]
    return np.where(np.isin(status, hard), status, 0).astype(np.int8)


class _ChunkColumn:
    """A 1-D array spread over the chunk files, read by slices (what the analysers get).

    ``column[a:b]`` reads only the chunks that rows ``a .. b - 1`` touch, keeping the last
    one, so reading consecutive blocks loads every chunk about once; ``numpy.asarray``
    reads it all. Unlike a dask array over many chunks, a slice costs the same whatever
    the number of chunks.
    """

    ndim = 1

    def __init__(self, checkpoint, slices, func, arg, dtype):
        self._paths = [str(checkpoint.path(i)) for i in range(len(slices))]
        self._starts = np.array([s.start for s in slices], dtype=np.int64)
        self._func, self._arg = func, arg
        self.dtype = np.dtype(dtype)
        self.shape = (int(slices[-1].stop) if slices else 0,)
        self._cached = (-1, None)

    def __len__(self) -> int:
        return self.shape[0]

    def _chunk(self, i: int) -> np.ndarray:
        if self._cached[0] != i:
            self._cached = (i, np.asarray(self._func(self._paths[i], self._arg), dtype=self.dtype))
        return self._cached[1]

    def __getitem__(self, key) -> np.ndarray:
        if not isinstance(key, slice) or key.step not in (None, 1):
            return np.asarray(self)[key]
        start, stop, _ = key.indices(self.shape[0])
        if stop <= start:
            return np.zeros(0, self.dtype)
        first = int(np.searchsorted(self._starts, start, side="right")) - 1
        last = int(np.searchsorted(self._starts, stop - 1, side="right")) - 1
        parts = [self._chunk(i)[max(start - self._starts[i], 0):stop - self._starts[i]]
                 for i in range(first, last + 1)]
        return parts[0].copy() if len(parts) == 1 else np.concatenate(parts)

    def __array__(self, dtype=None, copy=None):
        out = self[0:self.shape[0]]
        return out if dtype is None else out.astype(dtype)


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
        The archive (layout in ``docs/archive.md``). Results of more than
        :data:`IN_MEMORY_RESULT_BYTES` come back as the written archive opened lazily
        (variables are read from the file when used; ``ds.close()`` releases it); smaller
        ones, and every run without ``output``, in memory.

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
    chunk = study.execution.get("chunk_size")
    if chunk is None:
        chunk = default_chunk_size(study, design, problem.names, outputs)
    with output_target(output) as target:
        checkpoint = _Checkpoint(target, evaluation_hash(study, problem.names, design.n_samples,
                                                         outputs),
                                 int(chunk), design.n_samples, fresh, log)
        reused = _execute(study, design, problem.names, outputs, checkpoint, quiet, log)
        t_eval = time.perf_counter()
        try:
            ds = _assemble(study, design, checkpoint, method)
        except KeyboardInterrupt:
            raise RunInterrupted(
                f"interrupted during the analysis: all chunks are saved in {checkpoint.dir}; "
                "run the same command again to analyse without re-evaluating") from None
        t_analyse = time.perf_counter()
        ds.attrs.update({"timing_sample_s": round(t_sample - t0, 3),
                         "timing_evaluate_s": round(t_eval - t_sample, 3),
                         "timing_analyse_s": round(t_analyse - t_eval, 3),
                         "chunks_reused": reused, "chunk_size": checkpoint.chunk_size})
        if output is not None:
            # The inputs and stored series stream from the chunk files into the archive;
            # the Dataset returned is the archive, in memory if small, else opened lazily.
            ds.attrs["wall_time_s"] = round(time.perf_counter() - t0, 3)
            small = sum(v.nbytes for v in ds.variables.values()) <= IN_MEMORY_RESULT_BYTES
            write_archive(ds, target)
            ds = open_archive(target, lazy=not small)
        else:
            ds = _load(ds)
        wall = time.perf_counter() - t0
        ds.attrs["timing_write_s"] = round(wall - (t_analyse - t0), 3)
        ds.attrs["wall_time_s"] = round(wall, 3)
        checkpoint.remove()
        log(summary_line(ds, wall))
    return ds


def _load(ds: xr.Dataset) -> xr.Dataset:
    """Read the chunk-backed variables into memory (one chunk at a time)."""
    import dask

    with dask.config.set(scheduler="synchronous"):
        return ds.load()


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
    counts = registry.count_statuses(ds["status"])
    names = {v: k for k, v in registry.STATUS.items()}
    failed = ", ".join(f"{names.get(c, c)}: {k}" for c, k in counts.items() if c != 0)
    t_eval = max(float(ds.attrs.get("timing_evaluate_s", wall)), 1e-9)
    return (f"{n} evaluations in {t_eval:.2f} s ({n / t_eval:,.0f} evaluations/s; "
            f"{wall:.2f} s in all with the analysis); failed samples: {failed or 'none'}")


def _assemble(study: Study, design, checkpoint, method) -> xr.Dataset:
    """Build the archive Dataset from the chunk files and the analysis.

    Nothing per sample is read into memory here: the archive's variables are lazy dask
    arrays over the chunk files (read chunk by chunk when the archive is written), and the
    analysers get :class:`_ChunkColumn` views of the analysed outputs and the status (the
    Sobol' analyser reads them by blocks when the design is large, the others whole).
    """
    n = design.n_samples
    slices = _chunks(n, checkpoint.chunk_size)
    status = _lazy_chunks(checkpoint, slices, _chunk_status, tuple(study.outputs), np.int8)
    coords = {"parameter": list(design.names)}
    data = {"inputs": (("sample", "parameter"), _chunked(checkpoint, slices, "input_values"),
                       {"long_name": "uncertain input values of every sample",
                        "units": "various (see parameter_units)"})}
    coords["parameter_units"] = ("parameter", [_units(study.model, p) for p in design.names])

    analysed = {}  # what the analysers read: chunk columns, read by blocks
    labels = []
    for spec in study.outputs:
        var = variable_name(spec.label)
        labels.append(var)
        analysed[var] = _ChunkColumn(checkpoint, slices, _chunk_output, spec, float)
        meta = _output_meta(study.model, spec.name)
        units = meta[0] if spec.transform == "identity" else "1"
        long_name = meta[1] if spec.transform == "identity" else f"log10 of {meta[1]}"
        data[var] = (("sample",), _lazy_chunks(checkpoint, slices, _chunk_output, spec, float),
                     {"units": units, "long_name": long_name, "label": spec.label})
    for name in study.store:
        meta = _output_meta(study.model, name)
        out_spec = registry.OUTPUTS.get(name)
        dims = ("sample",) + (out_spec.dims if out_spec else ())
        data[f"{name}_series" if name in analysed else name] = (
            dims, _chunked(checkpoint, slices, name), {"units": meta[0], "long_name": meta[1]})
        for dim in dims[1:]:
            coords[dim] = (dim, checkpoint.member(0, f"coord:{dim}"), _coord_attrs(dim))
    data["status"] = (("sample",), status, registry.status_attrs())
    ds = xr.Dataset(data, coords=coords)
    ds["parameter"].attrs.update(long_name="uncertain input")
    ds["parameter_units"].attrs.update(long_name="units of the uncertain input")

    hard = _ChunkColumn(checkpoint, slices, _chunk_hard_status, tuple(study.outputs), np.int8)
    if study.method != "sobol":  # the other analysers take their outputs in memory
        analysed = {v: np.asarray(a) for v, a in analysed.items()}
        hard = np.asarray(hard)
    analysis = method.analyse(design, {v: analysed[v] for v in labels}, hard,
                              on_failure=study.options.get("on_failure", "error"),
                              fill_value=study.options.get("fill_value"))
    analysis = analysis.rename({d: f"design_{d}" for d in analysis.dims if d == "sample"})
    ds = ds.merge(analysis, compat="override", combine_attrs="override")
    ds = ds.assign_coords(output=("output", labels))
    ds["output"].attrs["long_name"] = "analysed output"
    if study.method == "sobol":
        ds = _time_resolved_indices(ds, study, design, method, hard)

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


#: Bytes of a stored time series read at once for its time-resolved indices.
SERIES_BLOCK_BYTES = 256 * 2**20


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
    import dask

    out = {}
    n_time = ds.sizes["time"]
    # In blocks of time steps, read chunk by chunk: at most SERIES_BLOCK_BYTES of a series
    # is in memory at once.
    step = max(1, SERIES_BLOCK_BYTES // (8 * max(1, ds.sizes["sample"])))
    for name in series:
        var = f"{name}_series" if f"{name}_series" in ds else name
        blocks: dict[str, list] = {}
        for t0 in range(0, n_time, step):
            with dask.config.set(scheduler="synchronous"):
                values = np.asarray(ds[var].isel(time=slice(t0, t0 + step))
                                    .transpose("sample", "time").values, dtype=float)
            cols = {f"t{t0 + i}": values[:, i] for i in range(values.shape[1])}
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # constant columns (t = 0) give NaN indices
                res = method.analyse(design, cols, status, on_failure="drop")
            for key in ("S1", "S1_conf", "ST", "ST_conf", "n_effective"):
                blocks.setdefault(key, []).append(res[key].values)
            del values, cols
        for key, parts in blocks.items():
            out.setdefault(key, []).append(np.concatenate(parts, axis=0))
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
