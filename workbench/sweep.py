"""Flight tables: ``method = "sweep"`` runs a study on every cell of a grid of settings.

The paper (section 2) asks for the propulsion unit's performance "as a function of position
on the globe". Every combination of the ``[sweep]`` values is a cell; with ``[parameters]``
the ``sweep_method`` (default Monte Carlo) runs in every cell on the same design (common
random numbers). Cells that share their settings (strings, booleans) form a group, evaluated
in checkpointed chunks with the numeric sweep values as columns. Archive layout:
``docs/archive.md`` (sweep archives); chunks and resume: ``docs/running.md``.
"""

from __future__ import annotations

import itertools
import json
import math
import time
import warnings

import numpy as np
import xarray as xr

from workbench import execution as ex
from workbench.archive import cf_conform
from workbench.methods import Design, FailedSamplesError, get_method
from workbench.names import variable_name
from workbench.study import Study, load_study
from workbench.study import cost as study_cost

__all__ = ["run_sweep", "sweep_cells"]


def sweep_cells(study: Study) -> list[dict]:
    """Return the cells of a sweep study in archive (C) order: one ``{input: value}`` each.

    Parameters
    ----------
    study : Study
        A study with ``method = "sweep"``.
    """
    keys = list(study.sweep)
    return [dict(zip(keys, combo)) for combo in itertools.product(*study.sweep.values())]


def _coordinate(name: str, values: list, model) -> tuple:
    """The coordinate of a sweep dimension: its values and the input's description."""
    spec = model.inputs({}, (name,)).get(name)
    if all(isinstance(v, (bool, np.bool_)) for v in values):
        dtype = bool
    else:
        dtype = object if all(isinstance(v, str) for v in values) else float
    attrs = {"long_name": f"swept input {name}"}
    if spec is not None:
        attrs = {"long_name": spec.description,
                 **({} if spec.is_setting else {"units": spec.units or "1"})}
    return (name, np.array(values, dtype=dtype), attrs)


def _cell_text(cell: dict) -> str:
    """``input=value, ...`` of a cell (or a group's settings)."""
    return ", ".join(f"{d}={v!r}" for d, v in cell.items())


def run_sweep(study: Study | str, output=None, *, fresh: bool = False,
              quiet: bool = True, overwrite: bool = False) -> xr.Dataset:
    """Run a sweep study (a flight table); return (and optionally write) its archive.

    Parameters
    ----------
    study : Study or path
        A validated study with ``method = "sweep"``, or the path of its file.
    output, fresh, quiet, overwrite
        As for :func:`workbench.run_study`.

    Returns
    -------
    xarray.Dataset
        Dimensions: one per ``[sweep]`` key in file order (coordinate = the listed values),
        then ``sample`` / ``output`` / ... as in a run archive (``docs/archive.md``).

    Raises
    ------
    ValueError
        The study is not a sweep.
    workbench.study.StudyError, OSError, workbench.runner.RunInterrupted
        A cost over a limit, no room on the disk for the chunk files, Ctrl-C (chunks kept).
    workbench.methods.FailedSamplesError
        Samples of a cell failed and ``on_failure = "error"`` (the message names the cell).
    """
    if not isinstance(study, Study):
        study = load_study(study)
    if study.method != "sweep":
        raise ValueError(f"run_sweep needs a study with method = \"sweep\", got {study.method!r};"
                         " use workbench.run_study")
    log = ex.logger(quiet)
    t0 = time.perf_counter()
    model = study.model_object()
    dims = list(study.sweep)
    settings = [d for d in dims if model.is_setting(d)]
    numbers = [d for d in dims if d not in settings]
    n_cells = math.prod(len(v) for v in study.sweep.values())
    design = study.design()
    per_cell = 1
    if design is not None:  # a sweep's design is small and shared by every cell: hold it
        design = Design(design.method, design.problem, design.unit, design.values, design.seed,
                        design.n, design.options, design.group)
        per_cell = design.n_samples
    groups = [dict(zip(settings, combo))
              for combo in itertools.product(*(study.sweep[d] for d in settings))]
    log(f"sweep over {' x '.join(f'{d} ({len(study.sweep[d])})' for d in dims)}: "
        f"{n_cells} cells in {len(groups)} group(s) of settings, {per_cell} evaluation(s) "
        f"per cell" + (f" ({study.sweep_method}, common random numbers)" if design else ""))

    # Every group evaluates the same rows (its cells' numeric values, then the design).
    outputs = ex.model_outputs(study)
    names = tuple(numbers) + (tuple(design.names) if design is not None else ())
    values = np.array(list(itertools.product(*(study.sweep[d] for d in numbers))),
                      dtype=float).reshape(n_cells // len(groups), len(numbers))
    if design is not None:
        values = np.hstack([np.repeat(values, per_cell, axis=0),
                            np.tile(design.values, (len(values), 1))])
    # as a run's: by memory, then by time (probed on the first group)
    chunk = ex.choose_chunk_size(model, {**study.fixed, **groups[0]}, values, names, outputs,
                                 study.execution.get("chunk_size"), log)
    cost = study_cost.check(study, chunk_rows=chunk)
    with ex.output_target(output, log) as target:
        ex.check_target(target, study, overwrite or output is None, cost)
        key = ex.evaluation_hash(model, study.fixed, names, n_cells * per_cell, outputs,
                                 sweep=study.sweep)
        root = ex.Checkpoint.beside(target, key, chunk, n_cells * per_cell, fresh, log)
        results, reused_chunks, reused_rows = [], 0, 0
        for g, group in enumerate(groups):
            fixed = {**study.fixed, **group}
            checkpoint = ex.Checkpoint(
                root.dir / f"group_{g:04d}",
                ex.evaluation_hash(model, fixed, names, values.shape[0], outputs),
                root.chunk_size, values.shape[0], False, log)
            if group:
                log(f"group {g + 1}/{len(groups)}: {_cell_text(group)}")
            reused_chunks += ex.execute(model, fixed, names, outputs, values, checkpoint,
                                        execution=study.execution, quiet=quiet, log=log)
            reused_rows += checkpoint.reused_rows
            parts = [checkpoint.load(i) for i in range(len(checkpoint.slices))]
            results.append({k: (parts[0][k] if k.startswith("coord:") else
                                np.concatenate([p[k] for p in parts], axis=0))
                            for k in parts[0] if k != "input_values"})
        t_eval = time.perf_counter() - t0
        ds = _assemble(study, model, groups, settings + numbers, results, design)
        ds.attrs.update({"timing_evaluate_s": round(t_eval, 3),
                         "chunks_reused": reused_chunks, "chunk_size": root.chunk_size,
                         "evaluations_reused": int(reused_rows),
                         "evaluations_computed": int(n_cells * per_cell - reused_rows)})
        return ex.finish(ds, output, target, root, log, t0)


def _assemble(study: Study, model, groups: list[dict], grouped: list[str], results: list,
              design) -> xr.Dataset:
    """Build the sweep archive from every group's rows (and the per-cell analyses).

    ``grouped`` is the order of the sweep dims in the rows: settings (one group each), then
    numbers (one cell per value of the group's rows)."""
    dims = list(study.sweep)
    sizes = tuple(len(v) for v in study.sweep.values())
    perm = [grouped.index(d) for d in dims]
    samples = (design.n_samples,) if design is not None else ()

    def cells(member: str) -> np.ndarray:
        """One member of every group's rows as ``(sweep dims..., [sample,] ...)``."""
        arr = np.stack([r[member] for r in results])
        arr = arr.reshape(tuple(sizes[dims.index(d)] for d in grouped) + samples + arr.shape[2:])
        return np.ascontiguousarray(arr.transpose(perm + list(range(len(dims), arr.ndim))))

    coords: dict = {d: _coordinate(d, study.sweep[d], model) for d in dims}
    if design is not None:
        coords["sample"] = ("sample", np.arange(design.n_samples, dtype=np.int32),
                            {"long_name": "sample (row of the design)"})
    with np.errstate(all="ignore"):
        analysed = {variable_name(spec.label): np.asarray(spec.apply(cells(spec.name)),
                                                          dtype=float) for spec in study.outputs}
    status = ex.row_status(cells("status"), analysed.values())

    def common_coord(name: str, dim: str):
        """The ``dim`` axis of a stored output, the same in every group (else refused)."""
        coord = results[0].get(f"coord:{dim}")
        bad = [g for g, r in enumerate(results)
               if coord is not None and not np.array_equal(r.get(f"coord:{dim}"), coord)]
        if bad:
            cell = next(c for c in sweep_cells(study)
                        if groups.index({d: c[d] for d in groups[0]}) in bad)
            raise ValueError(
                f"stored output {name!r}: its {dim!r} axis differs between sweep "
                f"cells ({_cell_text(cell)}); a sweep can store it only on one common "
                f"{dim} grid")
        return coord

    data, more, _ = ex.row_variables(
        study, model, dims=tuple(dims) + (("sample",) if design is not None else ()),
        inputs=None if design is None else design.values,
        names=() if design is None else design.names,
        inputs_long_name="uncertain input values of every sample (the same design in every "
                         "sweep cell: common random numbers)",
        outputs=lambda spec: analysed[variable_name(spec.label)], stored=cells,
        coord=common_coord, status=status)
    ds = xr.Dataset(data, coords={**coords, **more})
    if design is not None:
        analysis = _analyse_cells(study, design, analysed, status)
        ds = ds.merge(analysis, compat="override", combine_attrs="override")
    ds = ex.label_output_coord(ds, list(analysed))

    # the analysis repeats the design's attributes (its "method" is the sweep_method): the
    # sweep's keys win
    ds.attrs = ex.archive_attrs(study, {
        "sweep_method": study.sweep_method or "none",
        "sweep_dims": ",".join(dims),
        "sweep": json.dumps(study.sweep, default=str),
        "n_cells": math.prod(sizes),
        "samples": int(study.samples) if study.samples is not None else "none",
        "n_evaluations": math.prod(sizes) * (design.n_samples if design is not None else 1),
        "common_random_numbers": int(design is not None),
    }, {} if design is None else ex.design_attrs(design),
        defaults=None if design is None else analysis.attrs)
    return cf_conform(ds)


#: Analysis variables that restate the study (Monte Carlo thresholds), kept without the sweep
#: dimensions.
_SAME_IN_EVERY_CELL = ("threshold_value",)


def _analyse_cells(study, design, analysed, status):
    """Run the sweep method's analysis in every cell; stack the results along the sweep dims."""
    dims = list(study.sweep)
    method = get_method(study.sweep_method)
    per_cell = []
    for idx, cell in zip(np.ndindex(*status.shape[:len(dims)]), sweep_cells(study)):
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                res = method.analyse(design, {v: a[idx] for v, a in analysed.items()},
                                     ex.hard_only(status[idx]),
                                     on_failure=study.options.get("on_failure", "error"),
                                     fill_value=study.options.get("fill_value"))
        except FailedSamplesError as exc:
            raise FailedSamplesError(f"sweep cell {_cell_text(cell)}: {exc}", exc.status_counts,
                                     exc.nonfinite_counts, exc.indices) from None
        for w in caught:  # say which cell an analysis warning (e.g. a PCE's low Q2) is about
            warnings.warn(f"sweep cell {_cell_text(cell)}: {w.message}", w.category,
                          stacklevel=4)
        per_cell.append(res.rename({d: f"design_{d}" for d in res.dims if d == "sample"}))

    # Dimensions whose length depends on the cell (PCE terms: the order is chosen per cell)
    # are padded to the longest, with the padding each method uses (NaN, or -1 for integers).
    ref = per_cell[0]
    for dim in ref.dims:
        longest = max(r.sizes.get(dim, 0) for r in per_cell)
        if any(r.sizes[dim] != longest for r in per_cell):
            fill = {name: (-1 if r.dtype.kind in "iu" else np.nan)
                    for name, r in ref.data_vars.items() if dim in r.dims}
            per_cell = [r.reindex({dim: np.arange(longest)}, fill_value=fill)
                        for r in per_cell]
            ref = per_cell[0]

    out = xr.Dataset(coords=dict(ref.coords.items()))
    for name, var in ref.data_vars.items():
        if name in _SAME_IN_EVERY_CELL:  # the study's declarations, not estimates
            out[name] = var
            continue
        stacked = np.stack([r[name].values for r in per_cell])
        out[name] = (tuple(dims) + var.dims, stacked.reshape(status.shape[:len(dims)]
                                                             + stacked.shape[1:]),
                     dict(var.attrs))
    out.attrs = dict(ref.attrs)
    return out
