"""Run a study end to end: design -> checkpointed chunks -> model -> analysis -> archive.

Chunks, checkpoints, resume and memory: ``docs/running.md``; the archive: ``docs/archive.md``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from workbench import execution as ex
from workbench import names as N
from workbench import registry
from workbench.archive import (WRITE_IN_MEMORY_BYTES, archive_study, cf_conform, check_overwrite, open_archive,
                               provenance, write_archive)
from workbench.execution import DEFAULT_CHUNK_SIZE, RunInterrupted
from workbench.methods import ParameterSpec, Problem, get_method
from workbench.names import stored_name, variable_name
from workbench.study import Study, StudyError, StudyIssue, load_study, parse_study
from workbench.study import cost as study_cost

__all__ = ["run_study", "default_output_path", "scheduler_address", "variable_name",
           "DEFAULT_CHUNK_SIZE", "RunInterrupted", "IN_MEMORY_RESULT_BYTES", "analyse_archive",
           "default_analysis_path"]

#: Results up to this size are returned by :func:`run_study` in memory (the file closed);
#: larger ones as the archive opened lazily.
IN_MEMORY_RESULT_BYTES = 256 * 2**20


def default_output_path(study_path, study: Study) -> Path:
    """Return ``results/<name>.nc`` beside the study file."""
    return Path(study_path).resolve().parent / "results" / f"{study.name}.nc"


def run_study(study: Study | str | os.PathLike, output: str | os.PathLike | None = None, *,
              fresh: bool = False, quiet: bool = True, chunk_size: int | None = None,
              workers: int | None = None, scheduler: str | None = None,
              overwrite: bool = False, extend: int | None = None) -> xr.Dataset:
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
        Override the study's ``[execution]`` (``scheduler``: else the environment's
        ``DASK_SCHEDULER_ADDRESS``, :func:`scheduler_address`).
    overwrite : bool
        Replace an existing ``output`` that is not an archive of this study (else refused
        before computing); an archive of the same study is always replaced.
    extend : int, optional
        Grow the Sobol' archive ``output`` of this study to ``extend`` base samples,
        evaluating only the new rows: bit for bit the study with ``samples = extend``.
        ``samples = "auto"`` grows N the same way until ``target_halfwidth`` is met
        (``docs/running.md``).

    Returns
    -------
    xarray.Dataset
        The archive (``docs/archive.md``); above :data:`IN_MEMORY_RESULT_BYTES`, the written
        archive opened lazily (``ds.close()`` releases it).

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
    study = study.with_overrides(chunk_size=chunk_size, workers=workers,
                                 scheduler=scheduler_address(scheduler, workers))
    given = study
    if extend is not None:
        study = extended_study(study, extend, output)
    cost = study_cost.check(study)  # again: --chunk-size and --workers may change it
    if study.method == "sweep":
        from workbench.sweep import run_sweep

        return run_sweep(study, output, fresh=fresh, quiet=quiet, overwrite=overwrite)
    if study.method in N.RELIABILITY:
        return _run_adaptive(study, output, fresh=fresh, quiet=quiet, overwrite=overwrite)
    log = ex.logger(quiet)
    t0 = time.perf_counter()
    model = study.model_object()
    for message in model.warnings(study.fixed, [p.name for p in study.parameters]):
        warnings.warn(message, stacklevel=2)
    design = study.design()
    t_sample = time.perf_counter()

    outputs = ex.model_outputs(study)
    chunk = ex.choose_chunk_size(model, study.fixed, design, design.names, outputs,
                                 study.execution.get("chunk_size"), log)
    execution = _placement(study, model, design, outputs, log)
    with ex.output_target(output, log) as target:
        old_rows = 0 if extend is None else _check_extendable(target, given, study)
        ex.check_target(target, study, overwrite or output is None or extend is not None, cost)
        key = ex.evaluation_hash(model, study.fixed, design.names, design.n_samples, outputs)
        stages = _stages(study, design)
        breaks = [rows for _, rows in stages[:-1]] + ([old_rows] if old_rows else [])
        computed = reused = 0
        widths = []  # samples = "auto": the widest half-width of every stage
        for k, (n_base, rows) in enumerate(stages):
            stage = design if rows == design.n_samples else design.prefix(rows, n_base)
            checkpoint = ex.Checkpoint.beside(target, key, chunk, rows, fresh and k == 0,
                                              log, breaks=breaks)
            if old_rows:
                _seed_checkpoint(checkpoint, target, study, old_rows)
            reused += ex.execute(model, study.fixed, design.names, outputs, stage, checkpoint,
                                 execution=execution, quiet=quiet, log=log)
            computed += rows - checkpoint.reused_rows
            if len(stages) > 1:
                widths.append(_stage_width(study, stage, checkpoint, log))
                if widths[-1] < study.options["target_halfwidth"]:
                    break
        design = stage
        sizes = [n for n, _ in stages[:len(widths)]] if widths else None
        t_eval = time.perf_counter()
        try:
            ds = _assemble(study, model, design, checkpoint, sizes, widths)
        except KeyboardInterrupt:
            raise RunInterrupted(
                f"interrupted during the analysis: all chunks are saved in {checkpoint.dir}; "
                "run the same command again to analyse without re-evaluating") from None
        t_analyse = time.perf_counter()
        ds.attrs.update({"timing_sample_s": round(t_sample - t0, 3),
                         "timing_evaluate_s": round(t_eval - t_sample, 3),
                         "timing_analyse_s": round(t_analyse - t_eval, 3),
                         "chunks_reused": reused, "chunk_size": checkpoint.chunk_size,
                         "evaluations_reused": int(design.n_samples - computed),
                         "evaluations_computed": int(computed)})
        if old_rows:
            ds.attrs[N.EXTENDED_FROM] = int(old_rows // (design.n_samples // design.n))
        return ex.finish(ds, output, target, checkpoint, log, t0, t_analyse,
                         lazy_above=IN_MEMORY_RESULT_BYTES, block_rows=checkpoint.chunk_size)


def _policy(study: Study) -> dict:
    """The study's failure policy, as the analysers take it."""
    return {"on_failure": study.options.get("on_failure", "error"),
            "fill_value": study.options.get("fill_value")}


def _stages(study: Study, design) -> list[tuple[int, int]]:
    """``(N, rows)`` of every stage of the run: one, or the doublings of ``samples = "auto"``."""
    if study.samples != "auto":
        return [(design.n, design.n_samples)]
    from workbench.methods import sobol

    per = design.n_samples // design.n
    return [(n, n * per) for n in sobol.auto_sizes(study.options)]


def _placement(study: Study, model, design, outputs, log) -> dict:
    """The study's ``[execution]``, without ``workers`` when in-process is faster here
    (:func:`workbench.execution.executor.local_is_faster`)."""
    execution = dict(study.execution)
    workers = int(execution.get("workers") or 0)
    if workers > 1 and not execution.get("scheduler"):
        faster, t = ex.executor.local_is_faster(model, study.fixed, design, design.names,
                                                outputs, workers)
        if faster:
            why = ("the model already runs on every core in one call"
                   if getattr(model, "uses_all_cores", False) else
                   f"the whole run takes about {t:.2g} s here, less than starting {workers} "
                   f"dask workers would gain (~{ex.executor.CLUSTER_START_S:g} s to start)")
            log(f"evaluating in this process, not on {workers} local dask workers: {why}, so "
                "a local cluster could only be slower (docs/performance.md); --scheduler "
                "sends the work to a cluster of other machines")
            execution.pop("workers")
    return execution


def _analysis_inputs(study: Study, checkpoint) -> tuple[dict, object]:
    """The analysed outputs and the hard status of a run, as chunk columns (read by slices)."""
    analysed = {variable_name(spec.label): ex.ChunkColumn(checkpoint, ex.chunk_output, spec, float)
                for spec in study.outputs}
    hard = ex.ChunkColumn(checkpoint, ex.chunk_hard_status, tuple(study.outputs), np.int8)
    return analysed, hard


def _stage_width(study: Study, design, checkpoint, log) -> float:
    """The widest half-width of one stage of ``samples = "auto"`` (``sobol.max_halfwidth``)."""
    from workbench.methods import sobol

    analysed, hard = _analysis_inputs(study, checkpoint)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the final stage's analysis warns once, in the run
        result = sobol.analyse(design, analysed, hard, **_policy(study))
    widest, target = sobol.max_halfwidth(result), study.options["target_halfwidth"]
    met = widest < target
    log(f"N = {design.n}: widest half-width {widest:.4g} "
        f"{'<' if met else '>='} target {target:g}" + ("" if met else "; doubling N"))
    return widest


def with_samples(study: Study, n: int) -> Study:
    """Return ``study`` with ``samples = n``, as parsing its text so edited gives (without
    ``target_halfwidth`` and ``max_samples``; the same :meth:`~Study.hash`).

    Raises
    ------
    ValueError
        The file's ``samples`` is not on a line of its own (``samples = ...``).
    """
    import re

    text, count = re.subn(r'(?m)^([ \t]*samples[ \t]*=[ \t]*)("auto"|[0-9_]+)', rf"\g<1>{int(n)}",
                          study.source_text)
    if count != 1:
        raise ValueError(f"{study.source_path or 'the study'}: cannot set samples = {n}: write "
                         "samples = ... on a line of its own in [study]")
    text = re.sub(r"(?m)^[ \t]*(target_halfwidth|max_samples)[ \t]*=.*\n?", "", text)
    grown = parse_study(text, study.source_path or "<string>")
    return dataclasses.replace(grown, source_path=study.source_path, execution=study.execution)


def extended_study(study: Study, n: int, output) -> Study:
    """Return the study of ``haor run --extend n``: checked, with ``samples = n``.

    Raises
    ------
    ValueError
        Not a Sobol' study, no output, or ``n`` not a valid N.
    """
    if study.method != "sobol":
        raise ValueError(f"--extend grows a Sobol' design (whose first rows at a larger N are "
                         f"the design at a smaller one); this study's method is {study.method}")
    if output is None:
        raise ValueError("--extend needs the archive to grow (output)")
    from workbench.methods import sobol

    try:
        sobol.n_evaluations(len(study.parameters), n, **{
            k: v for k, v in study.sample_options().items()
            if k not in ("target_halfwidth", "max_samples")})
    except ValueError as exc:
        raise ValueError(f"--extend {n}: {exc}") from None
    return with_samples(study, n)


def _check_extendable(target: Path, given: Study, grown: Study) -> int:
    """The rows of ``target``, checked to be an archive of ``given`` smaller than ``grown``."""
    if not Path(target).is_file() or archive_study(target) is None:
        raise ValueError(f"--extend: {str(target)!r} is not an archive of this study: run the "
                         "study first (without --extend), or give its archive with -o")
    with open_archive(target, lazy=True) as old:
        n_old, rows = int(old.attrs.get("design_N", 0)), int(old.sizes.get("sample", 0))
        hashes = {given.hash()}
        if n_old and given.samples != n_old:
            hashes.add(with_samples(given, n_old).hash())
        if old.attrs.get("study_hash") not in hashes:
            raise ValueError(f"--extend: {str(target)!r} holds the archive of another study "
                             f"({old.attrs.get('study_name', '?')!r}); only the samples may "
                             "differ between the archive's study and this one")
    if n_old >= grown.samples:
        raise ValueError(f"--extend {grown.samples}: the archive already has N = {n_old} base "
                         "samples; give a larger N (e.g. twice as many)")
    return rows


def _seed_checkpoint(checkpoint, target: Path, study: Study, old_rows: int) -> None:
    """Write the archive's evaluations as the missing chunks of its first ``old_rows`` rows."""
    from workbench.execution.chunks import ANALYSED_MEMBER

    todo = [(i, s) for i, s in enumerate(checkpoint.slices) if s.stop <= old_rows
            and not checkpoint.path(i).exists()]
    if not todo:
        return
    analysed = [variable_name(spec.label) for spec in study.outputs]
    with open_archive(target, lazy=True) as old:
        for i, s in todo:
            part = old.isel(sample=s)
            chunk = {"input_values": np.asarray(part["inputs"], dtype=float),
                     "status": np.asarray(part["status"], dtype=np.int8)}
            for spec, var in zip(study.outputs, analysed):
                chunk[ANALYSED_MEMBER + spec.label] = np.asarray(part[var], dtype=float)
            for name in study.store:
                var = stored_name(name, analysed)
                chunk[name] = np.asarray(part[var])
                for dim in part[var].dims[1:]:
                    chunk[f"coord:{dim}"] = np.asarray(old[dim])
            checkpoint.save(i, chunk)


def scheduler_address(given: str | None = None, workers: int | None = None) -> str | None:
    """Return the dask scheduler a run sends its chunks to, or None (compute here).

    ``given`` (``--scheduler``), else, unless ``workers`` were given, the environment's
    ``DASK_SCHEDULER_ADDRESS`` (dask's convention); never a study file.
    """
    if given or workers is not None:
        return given or None
    return os.environ.get("DASK_SCHEDULER_ADDRESS") or None


def _assemble(study: Study, model, design, checkpoint, sizes=None, widths=()) -> xr.Dataset:
    """Build the archive from the chunk files and the analysis: lazy dask arrays over the
    files, or, when they hold no more than :data:`~workbench.archive.WRITE_IN_MEMORY_BYTES`
    (which the writer would load whole), arrays read now."""
    lazy = checkpoint.nbytes() > WRITE_IN_MEMORY_BYTES
    data, coords, stored = ex.row_variables(
        study, model, inputs=ex.chunked(checkpoint, "input_values", lazy), names=design.names,
        outputs=lambda spec: ex.chunk_array(checkpoint, ex.chunk_output, spec, float,
                                            lazy=lazy),
        stored=lambda name: ex.chunked(checkpoint, name, lazy),
        coord=lambda name, dim: checkpoint.member(0, f"coord:{dim}"),
        status=ex.chunk_array(checkpoint, ex.chunk_status, tuple(study.outputs), np.int8,
                              lazy=lazy))
    ds = xr.Dataset(data, coords=coords)
    if lazy:  # chunk columns, read by blocks
        analysed, hard = _analysis_inputs(study, checkpoint)
    else:  # the rows just read, not the chunk files again
        analysed = {v: ds[v].values for v in (variable_name(s.label) for s in study.outputs)}
        hard = ex.hard_only(ds["status"].values)
    series = {name: var for name, var in stored.items()
              if ex.stored_attrs(model, name)[0] == ("time",)}

    method = get_method(study.method)
    if study.method != "sobol":  # the other analysers take their outputs in memory
        analysed = {v: np.asarray(a) for v, a in analysed.items()}
        hard = np.asarray(hard)
    analysis = method.analyse(design, analysed, hard, **_policy(study))
    analysis = analysis.rename({d: f"design_{d}" for d in analysis.dims if d == "sample"})
    ds = ds.merge(analysis, compat="override", combine_attrs="override")
    ds = ex.label_output_coord(ds, list(analysed))
    # Sobol' indices against N' and along time: plots and reports only read the archive
    if hasattr(method, "convergence") and design.n_samples <= method.IN_MEMORY_ROWS:
        ds = ds.merge(method.convergence(design, analysed, hard, **_policy(study),
                                         full=analysis, sizes=sizes))
    if sizes is not None:  # samples = "auto": what the stopping rule compared, per stage
        ds = ds.merge(xr.Dataset({N.MAX_HALFWIDTH_CONVERGENCE: (
            "n_base", np.array(widths, dtype=float), {
                "units": "1", "long_name": "widest confidence half-width of the reported "
                                           "indices at each stage N' (the stopping rule's)",
                "target_halfwidth": study.options["target_halfwidth"]})},
            coords={"n_base": ("n_base", np.array(sizes))}))
    if hasattr(method, "time_resolved") and series:
        ds = ds.merge(method.time_resolved(design, {n: ds[v] for n, v in series.items()},
                                           hard))

    auto = {} if sizes is None else {
        "samples_rule": "auto", N.AUTO_TARGET: study.options["target_halfwidth"],
        N.AUTO_CONVERGED: int(widths[-1] < study.options["target_halfwidth"])}
    ds.attrs = ex.archive_attrs(study, {"samples": int(design.n),
                                        "n_evaluations": int(design.n_samples)},
                                auto, ex.design_attrs(design), analysis.attrs)
    return cf_conform(ds)


def _run_adaptive(study: Study, output, *, fresh: bool, quiet: bool, overwrite: bool
                  ) -> xr.Dataset:
    """The reliability methods: every block of points OpenTURNS asks for is evaluated, cached
    and recorded (:mod:`workbench.execution.adaptive`) and archived in order."""
    from workbench.execution import adaptive
    from workbench.methods.reliability import Event, FailedEvaluationError

    if int(study.execution.get("workers") or 1) > 1 or study.execution.get("scheduler"):
        key = "execution.workers" if study.execution.get("workers") else "execution.scheduler"
        raise StudyError(study.source_path or "<string>", [StudyIssue(key, (
            f"{study.method} evaluates the blocks of points OpenTURNS asks for one after "
            "another in this process (each block depends on the last): run without "
            "--workers/--scheduler"))])
    log = ex.logger(quiet)
    t0 = time.perf_counter()
    model = study.model_object()
    names = tuple(p.name for p in study.parameters)
    outputs = ex.model_outputs(study)
    event = Event(**study.options["event"])
    spec = next(o for o in study.outputs if o.label == event.output)
    with ex.output_target(output, log) as target:
        ex.check_target(target, study, overwrite or output is None)
        cache = adaptive.open_block_cache(target, model, study.fixed, names, outputs, fresh, log)
        if cache.blocks():
            log(f"{cache.blocks()} evaluated block(s) in {cache.dir}: reused where OpenTURNS "
                "asks for them again")
        evaluator = adaptive.BlockEvaluator(model, study.fixed, names, outputs, cache)
        options = {k: v for k, v in study.sample_options().items() if k != "event"}
        try:
            result = get_method(study.method).run(
                evaluator.event_function(spec),
                Problem(tuple(study.parameters), study.dependence), event,
                seed=study.seed, on_failure=study.options["on_failure"],
                samples=study.samples, **options)
        except KeyboardInterrupt:
            raise RunInterrupted(
                f"interrupted: the {len(evaluator.records)} evaluated block(s) are saved in "
                f"{cache.dir}; run the same command again to resume (same seed: OpenTURNS asks "
                "for the same blocks and every saved one is reused)") from None
        except RuntimeError as exc:  # the solver or a failed evaluation: one line, blocks kept
            kept = (f" (the {len(evaluator.records)} evaluated block(s) are kept in {cache.dir}"
                    " and reused by the next run)")
            if isinstance(exc, FailedEvaluationError):
                raise FailedEvaluationError(f"{exc}{kept}", exc.point, exc.count) from None
            raise ValueError(f"{exc}{kept}") from None
        t_eval = time.perf_counter()
        ds = _adaptive_dataset(study, model, evaluator, result)
        ds.attrs.update({"timing_evaluate_s": round(t_eval - t0, 3),
                         "evaluations_reused": evaluator.reused_rows,
                         "evaluations_computed": evaluator.computed_rows,
                         "blocks_reused": evaluator.reused_blocks})
        return ex.finish(ds, output, target, cache, log, t0, lazy_above=IN_MEMORY_RESULT_BYTES)


def _adaptive_dataset(study: Study, model, evaluator, result) -> xr.Dataset:
    """The archive of a reliability run: the evaluated rows and the method's result."""
    rows = evaluator.rows(study.outputs)

    def applied(spec):
        with np.errstate(all="ignore"):
            return np.asarray(spec.apply(rows[spec.name]), dtype=float)

    data, coords, _ = ex.row_variables(
        study, model, inputs=rows["input_values"], names=evaluator.names,
        inputs_long_name="input values of every evaluated point, in the order OpenTURNS "
                         "asked for them",
        extra={N.EVALUATION_BLOCK: (("sample",), rows["block"], {
            "long_name": "block (call of the method) of each point", "units": "1"})},
        outputs=applied, stored=rows.__getitem__, status=rows["status"],
        coord=lambda name, dim: evaluator.records[0][f"coord:{dim}"])
    ds = xr.Dataset(data, coords=coords)
    res = result.to_dataset().drop_vars("parameter")
    ds = ds.merge(res, combine_attrs="override")  # the variables keep their attributes
    medians = Problem(tuple(study.parameters)).transform(np.full((1, len(evaluator.names)), 0.5))
    ds[N.PARAMETER_MEDIAN] = (("parameter",), medians[0],
                              {"long_name": "median of each input (the origin of standard space)",
                               N.UNITS_NOTE: ex.INPUTS_ATTRS[N.UNITS_NOTE]})
    details = json.dumps({k: (v.tolist() if isinstance(v, np.ndarray) else v)
                          for k, v in result.details.items()}, default=str, sort_keys=True)
    ds.attrs = ex.archive_attrs(
        study, res.attrs, {"n_evaluations": int(ds.sizes["sample"]),
                           "reliability_details": details},
        {"event_meaning": model.event_meaning} if model.event_meaning else {},
        {} if study.samples is None else {"samples": int(study.samples)})  # form, sorm: none
    return ds


def default_analysis_path(archive, method: str) -> Path:
    """Return ``<archive stem>-<method>.nc`` beside the archive."""
    archive = Path(archive)
    return archive.with_name(f"{archive.stem}-{method}.nc")


def analyse_archive(archive: str | os.PathLike, method: str,
                    output: str | os.PathLike | None = None, *, overwrite: bool = False,
                    on_failure: str | None = None, fill_value=None, **options) -> xr.Dataset:
    """Run a given-data method on the rows of an existing archive, without the model.

    The result keeps the archive's rows and says where they came from (``source_archive``,
    ``source_sha256``, ...; ``docs/uncertainty.md``); the archive is never changed.

    Parameters
    ----------
    archive : path
        An archive written by ``haor run`` (Monte Carlo, PCE, a given-data method, or, for
        delta and PAWN, Sobol').
    method : str
        ``delta``, ``pawn`` or ``rbd_fast`` (:mod:`workbench.methods.given_data`).
    output : path, optional
        Where to write (default: :func:`default_analysis_path`); never the archive itself.
    overwrite : bool
        Replace an existing ``output`` that is not an analysis of this archive by this method.
    on_failure, fill_value
        The failure policy (default: the archive's study's).
    **options
        The method's options (``num_resamples``, ``slides``, ``M``, ...).

    Returns
    -------
    xarray.Dataset
        The written archive, in memory.

    Raises
    ------
    ValueError
        Not a workbench archive or a given-data method, a design the method cannot read, bad
        options, too few rows, or ``output`` equal to ``archive``.
    FileNotFoundError
        No archive at ``archive``.
    """
    import hashlib
    import tomllib

    from workbench.methods.given_data import GIVEN_DATA, check_source

    archive = Path(archive)
    if method not in GIVEN_DATA:
        raise ValueError(f"analyse runs a given-data method ({', '.join(GIVEN_DATA)}), got "
                         f"{method!r}{registry.suggest(str(method), GIVEN_DATA)}; the other "
                         "methods need their own design: run a study")
    target = Path(output) if output is not None else default_analysis_path(archive, method)
    if target.resolve() == archive.resolve():
        raise ValueError(f"output {str(target)!r} is the archive being analysed: an analysis "
                         "never replaces its source; choose another output (-o)")
    source = open_archive(archive)
    a = source.attrs
    if "workbench_version" not in a or "study_text" not in a:
        raise ValueError(f"{archive} is not an archive written by haor run (no study_text / "
                         "workbench_version attributes)")
    check_source(method, str(a.get("method")))
    try:
        tables = tomllib.loads(str(a["study_text"])).get("parameters", {})
        problem = Problem(tuple(ParameterSpec(name, t["distribution"],
                                              {k: v for k, v in t.items() if k != "distribution"})
                                for name, t in tables.items()))
    except (tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{archive}: the study_text attribute does not declare the uncertain "
                         f"inputs ([parameters]): {exc}") from None
    if "inputs" not in source or list(map(str, source["parameter"].values)) != list(problem.names):
        raise ValueError(f"{archive}: its inputs variable does not hold the parameters "
                         f"{', '.join(problem.names)} of its study")
    values = np.asarray(source["inputs"].transpose("sample", "parameter").values, dtype=float)
    seed = int(a.get("seed", 0))
    design = GIVEN_DATA[method].given_design(problem, values, seed, **options)
    names = [str(v) for v in source["output"].values]
    study_options = json.loads(str(a.get("options", "{}")))
    policy = on_failure or study_options.get("on_failure", "error")
    fill = fill_value if fill_value is not None else study_options.get("fill_value")
    analysis = GIVEN_DATA[method].analyse(design, {v: source[v].values for v in names},
                                          ex.hard_only(source["status"].values), on_failure=policy,
                                          fill_value=fill)
    ds = source[["inputs", "status", *names]].merge(analysis, compat="override",
                                                     combine_attrs="drop_conflicts")
    ds = ds.drop_vars([c for c in ds.coords if c not in ("parameter", "parameter_units",
                                                         "output")])
    with open(archive, "rb") as fh:
        digest = hashlib.file_digest(fh, "sha256")
    run = {k: a[k] for k in ("study_name", "study_description", "study_text", "study_path",
                             "model", "fixed_inputs") if k in a}
    run.update({
        "title": f"HAOR workbench: {method} on the rows of {archive.name}",
        "method": method, "seed": seed, "samples": design.n, "n_evaluations": 0,
        "options": json.dumps({**design.options, "on_failure": policy, "fill_value": fill},
                              sort_keys=True, default=str),
        "history": f"created by `haor analyse {archive.name} --method {method}` (no model "
                   "evaluation)",
        N.SOURCE_ARCHIVE: archive.name, N.SOURCE_SHA256: digest.hexdigest(),
        N.SOURCE_METHOD: str(a.get("method")),
        N.SOURCE_STUDY_HASH: str(a.get("study_hash", "")),
    })
    # check_overwrite's identity: this archive and method (an analysis with other options
    # is replaced)
    run["study_hash"] = hashlib.sha256(json.dumps([run[N.SOURCE_SHA256], method]).encode()
                                       ).hexdigest()
    run.update(ex.design_attrs(design))
    run.update(analysis.attrs)
    run.update(provenance())
    ds.attrs = run
    check_overwrite(target, run["study_hash"], str(a.get("study_name", "?")), overwrite)
    write_archive(ds, target)
    return open_archive(target)
