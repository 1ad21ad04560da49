"""The archive's variables and attributes, shared by runs and sweeps.

Names come from :mod:`workbench.names`; units and long names from the model's declared
inputs and outputs (:class:`workbench.models.Model`).
"""

from __future__ import annotations

import json
import sys

import numpy as np
import xarray as xr

from workbench import registry
from workbench.names import OUTPUT_UNITS, PARAMETER_UNITS, UNITS_NOTE

__all__ = ["output_attrs", "stored_attrs", "parameter_coords", "study_attrs",
           "summary_line", "label_output_coord", "model_outputs", "logger", "cf_conform",
           "INPUTS_ATTRS"]

#: Attributes of the ``inputs(sample, parameter)`` matrix. CF gives a variable one unit, and
#: the inputs have one each: the matrix has no ``units`` (CF reads that as dimensionless, so
#: ``units_note`` says where the units are) and ``parameter_units`` holds every input's.
INPUTS_ATTRS = {"long_name": "uncertain input values of every sample",
                UNITS_NOTE: f"the units of each input: coordinate {PARAMETER_UNITS}"}


def model_outputs(study) -> tuple[str, ...]:
    """Return the model outputs a study evaluates: analysed, then stored, each once."""
    return tuple(dict.fromkeys([o.name for o in study.outputs] + list(study.store)))


def output_attrs(model, spec) -> dict:
    """Return the attributes of an analysed output's variable.

    Returns
    -------
    dict
        ``units``, ``long_name`` (``log10 of ...`` for a transform) and ``label``.
    """
    out = model.outputs()[spec.name]
    if spec.transform == "identity":
        return {"units": out.units, "long_name": out.long_name, "label": spec.label}
    return {"units": "1", "long_name": f"log10 of {out.long_name}", "label": spec.label}


def stored_attrs(model, name: str) -> tuple[tuple[str, ...], dict]:
    """Return the extra dims and the attributes of a stored output.

    Returns
    -------
    dims : tuple of str
        Dimensions besides ``sample``.
    attrs : dict
        ``units`` and ``long_name``.
    """
    out = model.outputs()[name]
    return tuple(out.dims), {"units": out.units, "long_name": out.long_name}


def parameter_coords(model, names) -> dict:
    """Return the ``parameter`` and ``parameter_units`` coordinates."""
    return {"parameter": ("parameter", list(names), {"long_name": "uncertain input"}),
            PARAMETER_UNITS: ("parameter", [model.unit(p) for p in names],
                              {"long_name": "units of the uncertain input"})}


def label_output_coord(ds: xr.Dataset, labels) -> xr.Dataset:
    """Return ``ds`` with the ``output`` coordinate (the analysed outputs' variables) and
    ``output_units`` (each output's ``units``)."""
    labels = list(labels)
    ds = ds.assign_coords(output=("output", labels))
    ds["output"].attrs["long_name"] = "analysed output"
    ds = ds.assign_coords({OUTPUT_UNITS: ("output", [str(ds[v].attrs.get("units", "1"))
                                                     for v in labels],
                                          {"long_name": "units of the analysed output"})})
    return ds


#: Units the methods give to statistics in the units of their output (``mean``,
#: ``quantile_value``, Morris ``mu``, ``pce_coefficients``, ...), which vary along ``output``.
_OUTPUT_UNITS_NOTES = {"as output": f"the units of each output: coordinate {OUTPUT_UNITS}",
                       "as output squared": "the squares of the units of each output "
                                            f"(coordinate {OUTPUT_UNITS})"}

#: Integer dtypes CF-1.8 allows (section 2.2: no 64-bit integers).
_CF_INTEGERS = (np.int8, np.int16, np.int32)


def cf_conform(ds: xr.Dataset) -> xr.Dataset:
    """Return the archive Dataset ``ds`` following CF-1.8 (``docs/archive.md``).

    * 64-bit (and unsigned) integer variables become int32 (CF-1.8 has no int64), or float64
      when a value does not fit int32 (exact up to 2^53);
    * a statistic whose units are those of its output (``"as output"``, varying along
      ``output``) has no ``units`` and a ``units_note`` naming ``output_units`` instead.

    Variables backed by chunk files (dask) are float or int8 and are left lazy.
    """
    ds = ds.copy()
    for name in list(ds.variables):
        var = ds.variables[name]
        if var.dtype.kind in "iu" and var.dtype not in _CF_INTEGERS and not var.chunks:
            values = np.asarray(var.values)
            info = np.iinfo(np.int32)
            fits = values.size == 0 or (values.min() >= info.min and values.max() <= info.max)
            new = xr.Variable(var.dims, values.astype(np.int32 if fits else np.float64),
                              var.attrs, var.encoding)
            if name in ds.coords:
                ds = ds.assign_coords({name: new})
            else:
                ds[name] = new
        note = _OUTPUT_UNITS_NOTES.get(str(ds.variables[name].attrs.get("units")))
        if note is not None:
            attrs = ds.variables[name].attrs
            del attrs["units"]
            attrs[UNITS_NOTE] = note
    return ds


def study_attrs(study) -> dict:
    """Return the archive's global attributes that describe the study.

    Returns
    -------
    dict
        Provenance is added apart.
    """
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


def summary_line(ds: xr.Dataset, wall: float) -> str:
    """Return the line printed at the end of a run: evaluations, time, rate, failures.

    Parameters
    ----------
    ds : xarray.Dataset
        The archive.
    wall : float
        Seconds of the whole run.
    """
    n = int(ds.attrs["n_evaluations"])
    counts = registry.count_statuses(ds["status"])
    names = {v: k for k, v in registry.STATUS.items()}
    failed = ", ".join(f"{names.get(c, c)}: {k}" for c, k in counts.items() if c != 0)
    t_eval = max(float(ds.attrs.get("timing_evaluate_s", wall)), 1e-9)
    reused = int(ds.attrs.get("evaluations_reused", 0))
    computed = int(ds.attrs.get("evaluations_computed", n - reused))
    if reused:  # the rate counts only what this run computed
        rate = f"{computed / t_eval:,.0f} evaluations/s" if computed else "nothing to compute"
        done = (f"{n} evaluations: {reused} reused from the checkpoint, {computed} computed "
                f"in {t_eval:.2f} s ({rate}; ")
    else:
        done = f"{n} evaluations in {t_eval:.2f} s ({n / t_eval:,.0f} evaluations/s; "
    return f"{done}{wall:.2f} s in all with the analysis); failed samples: {failed or 'none'}"


def logger(quiet: bool):
    """Return ``log(message)``: to stderr, or nothing when ``quiet``."""
    def log(msg):
        if not quiet:
            print(msg, file=sys.stderr)
    return log
