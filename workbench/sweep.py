"""Flight tables: ``method = "sweep"`` runs a study on every cell of a grid of settings.

The paper (section 2) asks for the propulsion unit's performance "as a function of position
on the globe", i.e. a *flight table*. A sweep study lists inputs and their values in
``[sweep]`` (the six AFGL atmospheres stand for latitude and season, an ``altitude_km``
grid, any other input); every combination is a *cell*. The archive has one dimension per
``[sweep]`` key, in file order, whose coordinate holds the listed values (strings for
settings such as ``atmosphere``).

Without ``[parameters]``
    every cell is evaluated once: ``<output>(<sweep dims>)`` and ``status(<sweep dims>)``.

With ``[parameters]``
    the method ``sweep_method`` (default ``"montecarlo"``) runs inside every cell with
    ``samples`` per cell. **Every cell uses the same design** (same seed, same points: common
    random numbers), so cells differ only by the swept inputs and differences between cells
    are not blurred by sampling noise. The archive keeps the shared design as
    ``inputs(sample, parameter)``, every evaluation as ``<output>(<sweep dims>, sample)`` and
    ``status(<sweep dims>, sample)``, and the method's analysis with the sweep dimensions
    prepended: e.g. ``quantile_value(<sweep dims>, output, quantile)``, ``mean``, ``std``,
    ``exceedance_probability`` (Monte Carlo), ``S1(<sweep dims>, output, parameter)``
    (Sobol', eFAST, PCE), and ``n_effective`` / ``n_failed(<sweep dims>, output)``; only
    ``threshold_value(output, threshold)``, the declared thresholds, has no sweep dims.

Evaluation is vectorised: cells that share the same settings (strings and booleans, e.g.
one atmosphere) form one *group*, and the group's numeric sweep values (e.g. the altitude
grid) are passed as arrays, with the design's rows repeated for every cell. Each group is
evaluated in checkpointed chunks by :func:`workbench.execution.execute`, as a run is
(``OUT.nc.partial/group_NNNN/``, keyed by the same evaluation hash): an interrupted sweep
resumes, an analysis-only change reuses every chunk, ``fresh=True`` discards them, and
results are identical bit for bit whatever the chunk size. Without ``chunk_size`` the chunks
are sized as a run's, by memory and then by time (the first group is probed: a long sweep
gets chunks of tens of seconds), and the free space of the output's disk is checked against
the estimated chunk files before anything is evaluated
(:func:`workbench.execution.check_disk`).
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
from workbench import registry
from workbench.archive import cf_conform, check_overwrite, provenance, write_archive
from workbench.execution.assemble import INPUTS_ATTRS
from workbench.methods import Design, FailedSamplesError, get_method
from workbench.names import INPUTS, stored_name, variable_name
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
    spec = model.inputs({}, (name,)).get(name)
    if all(isinstance(v, (bool, np.bool_)) for v in values):
        data = np.array(values, dtype=bool)
    elif all(isinstance(v, str) for v in values):
        data = np.array(values, dtype=object)
    else:
        data = np.array(values, dtype=float)
    attrs = {"long_name": f"swept input {name}"}
    if spec is not None:
        attrs = {"long_name": spec.description, "units": spec.units or "1"} \
            if not spec.is_setting else {"long_name": spec.description}
    return (name, data, attrs)


def _cell_text(dims, values) -> str:
    return ", ".join(f"{d}={v!r}" for d, v in zip(dims, values))


def run_sweep(study: Study | str, output=None, *, fresh: bool = False,
              quiet: bool = True, overwrite: bool = False) -> xr.Dataset:
    """Run a sweep study (a flight table); return (and optionally write) its archive.

    Parameters
    ----------
    study : Study or path
        A validated study with ``method = "sweep"``, or the path of its file.
    output : path, optional
        Where to write the NetCDF archive (atomically). Without it nothing is written except
        checkpoints in a temporary folder that is removed at the end.
    fresh : bool
        Discard checkpointed chunks of an earlier, interrupted run of the same output.
    quiet : bool
        No progress bar and no log lines.
    overwrite : bool
        Replace an existing ``output`` that is not an archive of this study (as
        :func:`workbench.run_study`).

    Returns
    -------
    xarray.Dataset
        Dimensions: one per ``[sweep]`` key in file order (coordinate = the listed values),
        then ``sample`` / ``output`` / ... as in a run archive; layout in the module notes and
        ``docs/archive.md``.

    Raises
    ------
    ValueError
        The study is not a sweep.
    workbench.study.StudyError
        The estimated cost exceeds a limit (:mod:`workbench.study.cost`).
    OSError
        ENOSPC: the chunk files cannot fit the free space of the output's disk.
    workbench.methods.FailedSamplesError
        Samples of a cell failed and ``on_failure = "error"`` (the message names the cell).
    workbench.runner.RunInterrupted
        Ctrl-C; finished chunks are kept for a resume.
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
    sizes = tuple(len(v) for v in study.sweep.values())
    setting_dims = [d for d in dims if model.is_setting(d)]
    number_dims = [d for d in dims if d not in setting_dims]
    n_cells = math.prod(sizes)

    design = study.design()
    method = get_method(study.sweep_method) if design is not None else None
    per_cell = design.n_samples if design is not None else 1
    if design is not None:  # a sweep's design is small and shared by every cell: hold it
        design = Design(design.method, design.problem, design.unit, design.values, design.seed,
                        design.n, design.options, design.group)
    params = tuple(design.names) if design is not None else ()

    groups = list(itertools.product(*(range(len(study.sweep[d])) for d in setting_dims)))
    numeric = list(itertools.product(*(range(len(study.sweep[d])) for d in number_dims)))
    log(f"sweep over {' x '.join(f'{d} ({len(study.sweep[d])})' for d in dims)}: "
        f"{n_cells} cells in {len(groups)} group(s) of settings, {per_cell} evaluation(s) "
        f"per cell" + (f" ({study.sweep_method}, common random numbers)" if design else ""))

    outputs = ex.model_outputs(study)
    names = tuple(number_dims) + params
    # Every group evaluates the same rows (its cells' numeric values, then the design)
    # under its own settings.
    values = np.array([[study.sweep[d][i] for d, i in zip(number_dims, idx)]
                       for idx in numeric], dtype=float).reshape(len(numeric), len(number_dims))
    if design is not None:
        values = np.hstack([np.repeat(values, per_cell, axis=0),
                            np.tile(design.values, (len(numeric), 1))])
    group_settings = [{d: study.sweep[d][i] for d, i in zip(setting_dims, gidx)}
                      for gidx in groups]
    chunk = study.execution.get("chunk_size")
    if chunk is None:  # as a run's: by memory, then by time (probed on the first group)
        first = {**study.fixed, **group_settings[0]}
        chunk = ex.default_chunk_size(model, first, values, names, outputs)
        chunk = ex.executor.timed_chunk_size(model, first, values, names, outputs, chunk, log)
    cost = study_cost.check(study, chunk_rows=int(chunk))
    with ex.output_target(output, log) as target:
        check_overwrite(target, study.hash(), study.name, overwrite or output is None)
        if cost is not None:

            ex.check_disk(target, cost)
        key = ex.evaluation_hash(model, study.fixed, names, n_cells * per_cell, outputs,
                                 sweep=study.sweep)
        root = ex.Checkpoint.beside(target, key, int(chunk), n_cells * per_cell, fresh, log)
        cell_results: dict[tuple, dict] = {}
        reused_total = 0
        reused_rows = 0
        for g, (gidx, settings) in enumerate(zip(groups, group_settings)):
            fixed = {**study.fixed, **settings}
            checkpoint = ex.Checkpoint(
                root.dir / f"group_{g:04d}",
                ex.evaluation_hash(model, fixed, names, values.shape[0], outputs),
                root.chunk_size, values.shape[0], False, log)
            if settings:
                log(f"group {g + 1}/{len(groups)}: {_cell_text(settings, settings.values())}")
            reused_total += ex.execute(model, fixed, names, outputs, values, checkpoint,
                                       execution=study.execution, quiet=quiet, log=log)
            reused_rows += checkpoint.reused_rows
            results = [checkpoint.load(i) for i in range(len(checkpoint.slices))]
            merged = {k: (np.concatenate([r[k] for r in results], axis=0)
                          if not k.startswith("coord:") else results[0][k])
                      for k in results[0] if k != "input_values"}
            for c, nidx in enumerate(numeric):
                full = [0] * len(dims)
                for d, i in zip(setting_dims, gidx):
                    full[dims.index(d)] = i
                for d, i in zip(number_dims, nidx):
                    full[dims.index(d)] = i
                rows = slice(c * per_cell, (c + 1) * per_cell)
                cell_results[tuple(full)] = {
                    k: (v if k.startswith("coord:") else v[rows]) for k, v in merged.items()}
        t_eval = time.perf_counter() - t0
        ds = _assemble(study, model, dims, sizes, cell_results, design, method)
        wall = time.perf_counter() - t0
        ds.attrs.update({"wall_time_s": round(wall, 3), "timing_evaluate_s": round(t_eval, 3),
                         "chunks_reused": reused_total, "chunk_size": root.chunk_size,
                         "evaluations_reused": int(reused_rows),
                         "evaluations_computed": int(n_cells * per_cell - reused_rows)})
        if output is not None:
            try:
                write_archive(ds, target)
            except OSError as exc:
                raise root.kept(exc, "writing the archive") from None
        root.remove()
        log(ex.summary_line(ds, wall))
    return ds


def _stack(cells: list[np.ndarray], sizes: tuple) -> np.ndarray:
    arr = np.stack(cells, axis=0)
    return arr.reshape(sizes + arr.shape[1:])


def _assemble(study: Study, model, dims: list[str], sizes: tuple, cell_results: dict, design,
              method) -> xr.Dataset:
    """Build the sweep archive from the per-cell results (and the per-cell analyses)."""
    order = list(np.ndindex(*sizes))
    first = cell_results[order[0]]
    with_samples = design is not None
    sample_dims = ("sample",) if with_samples else ()
    coords: dict = {d: _coordinate(d, study.sweep[d], model) for d in dims}
    if with_samples:
        coords["sample"] = ("sample", np.arange(design.n_samples, dtype=np.int32),
                            {"long_name": "sample (row of the design)"})
        coords.update(ex.parameter_coords(model, design.names))
    data: dict = {}
    if with_samples:
        data[INPUTS] = (("sample", "parameter"), design.values,
                        {**INPUTS_ATTRS, "long_name": "uncertain input values of every sample "
                         "(the same design in every sweep cell: common random numbers)"})

    status = {idx: np.array(cell_results[idx]["status"], dtype=np.int8, copy=True)
              for idx in order}
    analysed: dict[str, dict] = {}
    labels = []
    taken = set(dims)
    for spec in study.outputs:
        var = variable_name(spec.label)
        labels.append(var)
        taken.add(var)
        values = {}
        for idx in order:
            with np.errstate(all="ignore"):
                val = np.asarray(spec.apply(cell_results[idx][spec.name]), dtype=float)
            bad = ~np.isfinite(val) & (status[idx] == registry.STATUS["ok"])
            status[idx][bad] = registry.STATUS["non-finite"]
            values[idx] = val if with_samples else val[0]
        analysed[var] = values
        data[var] = (tuple(dims) + sample_dims, _stack([values[i] for i in order], sizes),
                     ex.output_attrs(model, spec))
    for name in study.store:
        extra, attrs = ex.stored_attrs(model, name)
        for dim in extra:
            coord = first.get(f"coord:{dim}")
            if coord is None:
                continue
            for idx in order:
                other = cell_results[idx].get(f"coord:{dim}")
                if other is None or other.shape != coord.shape or not np.array_equal(other,
                                                                                      coord):
                    raise ValueError(
                        f"stored output {name!r}: its {dim!r} axis differs between sweep "
                        f"cells ({_cell_text(dims, _cell_values(study, dims, idx))}); a sweep "
                        f"can store it only on one common {dim} grid")
            coords[dim] = (dim, coord, model.coords.get(dim, {}))
        cells = [cell_results[idx][name] if with_samples else cell_results[idx][name][0]
                 for idx in order]
        data[stored_name(name, taken)] = (tuple(dims) + sample_dims + extra,
                                          _stack(cells, sizes), attrs)
    data["status"] = (tuple(dims) + sample_dims,
                      _stack([status[i] if with_samples else status[i][0] for i in order],
                             sizes),
                      registry.status_attrs())
    ds = xr.Dataset(data, coords=coords)

    analysis_attrs: dict = {}
    if with_samples:
        analysis = _analyse_cells(study, dims, sizes, order, design, method, analysed, labels,
                                  status)
        analysis_attrs = dict(analysis.attrs)
        ds = ds.merge(analysis, compat="override", combine_attrs="override")
    ds = ex.label_output_coord(ds, labels)

    n_cells = len(order)
    attrs = ex.study_attrs(study)
    attrs.update({
        "sweep_method": study.sweep_method or "none",
        "sweep_dims": ",".join(dims),
        "sweep": json.dumps(study.sweep, default=str),
        "n_cells": int(n_cells),
        "seed": int(study.seed),
        "samples": int(study.samples) if study.samples is not None else "none",
        "n_evaluations": int(n_cells * (design.n_samples if with_samples else 1)),
        "common_random_numbers": int(with_samples),
    })
    if with_samples:
        attrs.update({f"design_{k}": v for k, v in design.attrs().items()})
        # The analysis repeats the design's own attributes (its "method" is the sweep_method):
        # the sweep's keys above win.
        attrs.update({k: v for k, v in analysis_attrs.items() if k not in attrs})
    attrs.update(provenance())
    ds.attrs = attrs
    return cf_conform(ds)


def _cell_values(study: Study, dims: list[str], idx: tuple) -> list:
    return [study.sweep[d][i] for d, i in zip(dims, idx)]


#: Analysis variables that restate the study (Monte Carlo thresholds), kept without the sweep
#: dimensions.
_SAME_IN_EVERY_CELL = ("threshold_value",)


def _analyse_cells(study, dims, sizes, order, design, method, analysed, labels, status):
    """Run the method's analysis in every cell; stack the results along the sweep dims."""
    per_cell = []
    for idx in order:
        where = _cell_text(dims, _cell_values(study, dims, idx))
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                res = method.analyse(design, {v: analysed[v][idx] for v in labels},
                                     ex.hard_only(status[idx]),
                                     on_failure=study.options.get("on_failure", "error"),
                                     fill_value=study.options.get("fill_value"))
        except FailedSamplesError as exc:
            raise FailedSamplesError(f"sweep cell {where}: {exc}", exc.status_counts,
                                     exc.nonfinite_counts, exc.indices) from None
        for w in caught:  # say which cell an analysis warning (e.g. a PCE's low Q2) is about
            warnings.warn(f"sweep cell {where}: {w.message}", w.category, stacklevel=4)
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

    out = xr.Dataset(coords={k: v for k, v in ref.coords.items()})
    for name, var in ref.data_vars.items():
        if name in _SAME_IN_EVERY_CELL:  # the study's declarations, not estimates
            out[name] = var
            continue
        stacked = _stack([r[name].values for r in per_cell], sizes)
        out[name] = (tuple(dims) + var.dims, stacked, dict(var.attrs))
    out.attrs = dict(ref.attrs)
    return out
