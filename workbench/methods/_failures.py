"""Failed samples: detection and the ``on_failure`` policies shared by every analyser.

A sample *fails* for an output when its status code is not 0 or its value is NaN or
infinite. ``"error"`` (default) raises :class:`FailedSamplesError` (counts per status code,
the first failed rows, the other policies); ``"drop"`` leaves out whole groups of rows
(``Design.group``), which keeps the estimator valid (FAST cannot drop); ``"fill"``
replaces failed values by ``fill_value`` (a number, or ``{output: number}``).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ._design import Design

__all__ = ["FailedSamplesError", "Cleaned", "clean_outputs", "check_outputs", "status_codes",
           "fill_values", "failed_samples_error", "POLICIES", "failure_dependence",
           "add_failure_dependence", "FAILURE_ALPHA"]

#: Family-wise level of the per-input tests of :func:`failure_dependence` (Bonferroni over
#: the inputs of an output).
FAILURE_ALPHA = 0.01

#: The failure test reads at most this many first rows of a design (for Sobol' designs a
#: prefix of whole Saltelli groups, for the others of the samples).
FAILURE_TEST_ROWS = 1 << 18

POLICIES = ("error", "drop", "fill")
_SHOW = 10


class FailedSamplesError(ValueError):
    """Some samples failed and ``on_failure="error"`` (the default) was in force.

    Attributes: ``status_counts`` (samples per non-zero status code), ``nonfinite_counts``
    (per output, samples with status 0 but a NaN or infinite value), ``indices`` (every
    failed row, sorted).
    """

    def __init__(self, message: str, status_counts: dict, nonfinite_counts: dict, indices: np.ndarray):
        super().__init__(message)
        self.status_counts = status_counts
        self.nonfinite_counts = nonfinite_counts
        self.indices = indices


@dataclass
class Cleaned:
    """One output after the failure policy: ``y`` (failed values filled, or NaN with
    ``"drop"``), the ``failed`` rows, the rows to ``keep`` (all unless ``"drop"``)."""

    name: str
    y: np.ndarray
    failed: np.ndarray
    keep: np.ndarray
    n_failed: int


def clean_outputs(design: Design, outputs: Mapping[str, np.ndarray], status: np.ndarray | None,
                  on_failure: str, fill_value: object, *, method: str,
                  drop_help: str | None) -> list[Cleaned]:
    """Validate outputs and status against the design and apply the failure policy.

    ``outputs``, ``status``, ``on_failure`` and ``fill_value`` are those of the method
    protocol (:mod:`workbench.methods`); ``method`` names the method in messages and
    ``drop_help`` says what ``"drop"`` does for it (``None``: it cannot drop). Returns one
    :class:`Cleaned` per output; raises :class:`FailedSamplesError` for failed samples with
    ``on_failure="error"``, ``ValueError`` for bad input.
    """
    check_outputs(method, outputs, status, design.n_samples, on_failure, drop_help)
    n = design.n_samples
    st = np.zeros(n, dtype=np.int64) if status is None else status_codes(method, status)
    bad_status = st != 0
    arrays = {name: np.asarray(values).astype(float) for name, values in outputs.items()}
    failed = {name: bad_status | ~np.isfinite(y) for name, y in arrays.items()}
    any_failed = np.logical_or.reduce(list(failed.values()))
    if on_failure == "error" and any_failed.any():
        codes, counts = np.unique(st[bad_status], return_counts=True)
        nonfinite = {name: int((~np.isfinite(y) & ~bad_status).sum()) for name, y in arrays.items()}
        raise failed_samples_error(method, n, dict(zip(codes.tolist(), counts.tolist())), nonfinite,
                                   np.flatnonzero(any_failed), drop_help)
    if on_failure == "fill":
        fills = fill_values(method, fill_value, [name for name in arrays if failed[name].any()])
    cleaned = []
    for name, y in arrays.items():
        f = failed[name]
        keep = np.ones(n, dtype=bool)
        if f.any():
            if on_failure == "fill":
                y[f] = fills[name]
            else:  # drop
                hit = np.unique(design.group[f])
                keep = ~np.isin(design.group, hit)
                y[f] = np.nan
        cleaned.append(Cleaned(name=name, y=y, failed=f, keep=keep, n_failed=int(f.sum())))
    return cleaned


def check_outputs(method: str, outputs: Mapping, status, n: int, on_failure: str,
                  drop_help: str | None) -> None:
    """Raise ``ValueError`` unless the policy is known and ``outputs`` and ``status`` (numpy or
    dask arrays) fit a design of ``n`` rows (``drop_help`` as for :func:`clean_outputs`)."""
    if on_failure not in POLICIES:
        raise ValueError(f"{method}: on_failure must be one of {', '.join(map(repr, POLICIES))}; "
                         f"got {on_failure!r}")
    if on_failure == "drop" and drop_help is None:
        raise ValueError(
            f'{method}: on_failure="drop" is not possible: the FAST estimator is a Fourier '
            "transform of the complete periodic search curve, so no sample can be left out. Use "
            'on_failure="fill" with a fill_value, or on_failure="error" (and fix or re-run the '
            "failed samples).")
    if not isinstance(outputs, Mapping) or not outputs:
        raise ValueError(f"{method}: outputs must be a non-empty mapping of output name -> "
                         "array (n_samples,)")
    if status is not None and np.shape(status) != (n,):
        raise ValueError(f"{method}: status must have shape ({n},) like the design; "
                         f"got {np.shape(status)}")
    for name, values in outputs.items():
        if not isinstance(name, str):
            raise ValueError(f"{method}: output names must be strings, got {name!r}")
        if np.shape(values) != (n,):
            hint = " (one value per design row, in design order)" if np.ndim(values) == 1 else ""
            raise ValueError(f"{method}: output {name!r} must have shape ({n},){hint}; "
                             f"got {np.shape(values)}")
        dtype = values.dtype if hasattr(values, "dtype") else np.asarray(values).dtype
        if dtype.kind not in "iufb":
            raise ValueError(f"{method}: output {name!r} must be numeric, got dtype {dtype}")


def status_codes(method: str, status) -> np.ndarray:
    """Return ``status`` as int64 codes; ``ValueError`` when it holds non-integer values."""
    st = np.asarray(status)
    if st.dtype.kind not in "iub" and not np.all(np.isfinite(st) & (st == np.round(st))):
        raise ValueError(f"{method}: status must hold integer codes (0 = ok)")
    return st.astype(np.int64)


def fill_values(method: str, fill_value: object, need: list) -> dict[str, float]:
    """Resolve ``fill_value`` into one finite number per output named in ``need``."""
    if isinstance(fill_value, Mapping):
        missing = [name for name in need if name not in fill_value]
        if missing:
            raise ValueError(f'{method}: on_failure="fill": fill_value has no entry for output(s) {", ".join(missing)}')
        values = {name: fill_value[name] for name in need}
    else:
        values = {name: fill_value for name in need}
    out = {}
    for name, v in values.items():
        if v is None or isinstance(v, bool) or not isinstance(v, numbers.Real) or not np.isfinite(float(v)):
            raise ValueError(
                f'{method}: on_failure="fill" needs a finite number as fill_value '
                f"(or a mapping output -> number); got {v!r} for output {name!r}"
            )
        out[name] = float(v)
    return out


def failed_samples_error(method: str, n: int, status_counts: dict, nonfinite: dict, idx: np.ndarray,
                         drop_help: str | None) -> FailedSamplesError:
    """The ``FailedSamplesError`` of ``n`` samples from the counts per status code and of
    non-finite outputs, the sorted failed rows ``idx`` and ``drop_help`` (:func:`clean_outputs`)."""
    nonfinite = {k: v for k, v in nonfinite.items() if v}
    parts = [f"status {c}: {k}" for c, k in sorted(status_counts.items())]
    parts += [f"NaN/inf in output {name!r} (status 0): {k}" for name, k in nonfinite.items()]
    shown = ", ".join(str(i) for i in idx[:_SHOW]) + (", ..." if idx.size > _SHOW else "")
    fill = 'on_failure="fill" with fill_value=<number> replaces the failed values'
    if drop_help is None:
        policies = fill + ' (on_failure="drop" is not possible for FAST)'
    else:
        policies = f'on_failure="drop" {drop_help}; {fill}'
    msg = (
        f"{method}: {idx.size} of {n} samples failed ({'; '.join(parts)}). "
        f"First failed sample indices: {shown}. Choose a failure policy: {policies}."
    )
    return FailedSamplesError(msg, status_counts, nonfinite, idx)


def failure_dependence(unit: np.ndarray, failed: np.ndarray) -> np.ndarray:
    """p-values (d,) of the two-sample Kolmogorov-Smirnov test, per input, of the failed rows'
    unit-cube points ``unit`` (n_samples, d) against the kept ones' (NaN when none or all of
    ``failed`` (n_samples,) failed); approximate, a detector (``docs/uncertainty.md``)."""
    from scipy.stats import ks_2samp

    failed = np.asarray(failed, bool)
    d = unit.shape[1]
    k = int(failed.sum())
    if k == 0 or k == failed.size:
        return np.full(d, np.nan)
    return np.array([ks_2samp(unit[failed, j], unit[~failed, j]).pvalue for j in range(d)])


def add_failure_dependence(ds, design: Design, failed: Mapping[str, np.ndarray], on_failure: str) -> None:
    """Add ``failure_ks_pvalue (output, parameter)`` and the ``failure_dependence`` attribute
    to the result ``ds`` of ``design`` (in place); ``failed`` maps every output to its
    failed rows, ``None`` (nothing failed) or a note (not tested)."""
    from workbench.archive.names import FAILURE_DEPENDENCE, FAILURE_PVALUE

    names = [str(o) for o in ds["output"].values]
    d = design.problem.num_vars
    p = np.full((len(names), d), np.nan)
    unit = None
    rows = min(design.n_samples, FAILURE_TEST_ROWS)
    notes = []
    for k, name in enumerate(names):
        f = failed.get(name)
        if isinstance(f, str):
            notes.append(f"{name}: {f}")
            continue
        if f is None or not np.any(f[:rows]):
            continue
        if unit is None:
            unit = np.asarray(design.unit_rows(0, rows))
        p[k] = failure_dependence(unit, np.asarray(f)[:rows])
        hit = [(design.problem.names[j], p[k, j]) for j in range(d) if p[k, j] < FAILURE_ALPHA / d]
        if hit:
            which = ", ".join(f"{n} (KS p {'< 1e-16' if v < 1e-16 else f'= {v:.1e}'})"
                              for n, v in hit)
            notes.append(f"{name}: failures depend on {which}; with on_failure={on_failure!r} the indices "
                         "describe the inputs conditioned on success")
    ds[FAILURE_PVALUE] = (("output", "parameter"), p)
    ds[FAILURE_PVALUE].attrs.update(
        units="1", alpha=FAILURE_ALPHA, long_name="p-value of the two-sample KS test of failed against kept samples, per input",
        comment=(f"below {FAILURE_ALPHA:g}/d (Bonferroni over the d inputs) the failures depend on that "
                 "input and the indices are conditional on success; NaN: no failure (or not tested)"))
    ds.attrs[FAILURE_DEPENDENCE] = "; ".join(notes) if notes else "none detected"
