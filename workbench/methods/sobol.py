"""Variance-based (Sobol') sensitivity indices with the Saltelli design.

Sampler: :func:`SALib.sample.sobol.sample` (scrambled Sobol' sequence of dimension 2d,
Saltelli's cross-sampling). Analyser: the estimators and bootstrap of
:func:`SALib.analyze.sobol.analyze`, computed by :func:`saltelli_estimates` (same numbers,
checked against SALib in the tests; vectorised over parameters and chunked over resamples
so that large N and many parameters stay fast and within memory).

Design
------
For every base sample :math:`k = 1..N` the design holds the rows

.. math::

    A_k,\\; (A_B^{(1)})_k, \\dots, (A_B^{(d)})_k,\\; [(B_A^{(1)})_k, \\dots, (B_A^{(d)})_k,]\\; B_k

where :math:`A_B^{(i)}` is :math:`A` with column :math:`i` taken from :math:`B` (and
:math:`B_A^{(i)}` the reverse, only with ``second_order=True``): :math:`N(d + 2)` rows, or
:math:`N(2d + 2)` rows with second order. These :math:`d + 2` (or :math:`2d + 2`) rows are one
*group*: ``on_failure="drop"`` removes whole groups, which leaves a valid Saltelli design with
``n_effective`` base samples.

Estimators
----------
With :math:`f_A = f(A)`, :math:`V = \\operatorname{Var}[f]` estimated over the A and B rows
(SALib standardises the output first):

* first order, Saltelli et al. (2010), eq. (b) of Table 2:

  .. math:: S_i = \\frac{1}{V} \\frac{1}{N} \\sum_k f(B)_k \\left(f(A_B^{(i)})_k - f(A)_k\\right)

* total order, Jansen (1999), Saltelli et al. (2010), eq. (f) of Table 2:

  .. math:: S_{Ti} = \\frac{1}{V} \\frac{1}{2N} \\sum_k \\left(f(A)_k - f(A_B^{(i)})_k\\right)^2

* second order, Saltelli (2002):

  .. math::

      S_{ij} = \\frac{1}{V} \\frac{1}{N} \\sum_k \\left(f(B_A^{(i)})_k f(A_B^{(j)})_k - f(A)_k f(B)_k\\right)
               - S_i - S_j

Confidence intervals are bootstrap half-widths :math:`z_{(1+\\gamma)/2}\\,\\hat\\sigma_{boot}` at
``conf_level`` :math:`\\gamma` over ``num_resamples`` resamples of the base samples.

References
----------
Saltelli, A. (2002). Making best use of model evaluations to compute sensitivity indices.
Computer Physics Communications 145, 280-297.

Saltelli, A., Annoni, P., Azzini, I., Campolongo, F., Ratto, M., Tarantola, S. (2010).
Variance based sensitivity analysis of model output. Design and estimator for the total
sensitivity index. Computer Physics Communications 181, 259-270.

Jansen, M. J. W. (1999). Analysis of variance designs for model output. Computer Physics
Communications 117, 35-43.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Mapping

import numpy as np
import xarray as xr

from ._design import (
    INDEX,
    Design,
    base_dataset,
    check_bool,
    check_conf_level,
    check_design,
    check_int,
    check_problem,
    check_seed,
    derived_seed,
    is_constant,
    put,
    resolve_options,
    sobol_unit_points,
    warn_not_power_of_two,
)
from ._failures import clean_outputs
from .distributions import Problem

__all__ = ["OPTIONS", "sample", "analyse", "n_evaluations", "saltelli_estimates"]

METHOD = "sobol"

#: Options and their defaults.
OPTIONS: dict[str, object] = {
    "second_order": False,
    "num_resamples": 1000,
    "conf_level": 0.95,
}

DROP_HELP = (
    "drops every Saltelli base-sample group (its A, AB_i, [BA_i,] B rows) that holds a failed "
    "sample, so the estimator stays valid with a smaller effective N (reported as n_effective)"
)


def _validate(o: dict) -> dict:
    o["second_order"] = check_bool("second_order", o["second_order"], METHOD)
    o["num_resamples"] = check_int("num_resamples", o["num_resamples"], 2, METHOD)
    o["conf_level"] = check_conf_level(o["conf_level"], METHOD)
    return o


def _rows_per_group(num_vars: int, second_order: bool) -> int:
    return 2 * num_vars + 2 if second_order else num_vars + 2


def n_evaluations(num_vars: int, n: int, **options) -> int:
    """Return the number of model evaluations of a Sobol' design.

    Parameters
    ----------
    num_vars : int
        Number of uncertain parameters :math:`d`.
    n : int
        Base sample size :math:`N`.
    **options
        As for :func:`sample`.

    Returns
    -------
    int
        :math:`N(d + 2)`, or :math:`N(2d + 2)` with ``second_order=True``.
    """
    o = resolve_options(METHOD, OPTIONS, options, _validate)
    d = check_int("num_vars", num_vars, 1, METHOD)
    n = check_int("N", n, 2, METHOD)
    return n * _rows_per_group(d, o["second_order"])


def saltelli_unit_design(d: int, n: int, seed: int, second_order: bool) -> np.ndarray:
    """The Saltelli design in the unit cube, exactly as ``SALib.sample.sobol.sample`` makes it.

    A scrambled Sobol' sequence of dimension 2d (``scipy.stats.qmc.Sobol(2 d, scramble=True,
    seed=seed)``, N points) gives A (first d columns) and B (last d); each base sample i
    contributes the rows A_i, AB_i^(1..d) (A_i with column k from B_i), [BA_i^(1..d)], B_i
    (Saltelli 2002, 2010). SALib builds this with a Python loop over rows; this is the same
    array (bit for bit: ``tests/test_methods.py`` compares them), built with numpy, which
    matters at N = 2^20. A run never builds it whole: see :class:`SaltelliRows`.
    """
    return SaltelliRows(d, seed, second_order)(0, n * _rows_per_group(d, second_order))


@dataclass(frozen=True)
class SaltelliRows:
    """Rows ``start .. stop - 1`` of the Saltelli design, generated without the rest.

    Row ``r`` belongs to base sample ``k = r // (d + 2)`` (``2 d + 2`` with second order);
    the base samples ``k0 .. k1 - 1`` that a block touches are drawn from the Sobol'
    sequence fast-forwarded to ``k0`` (:func:`~workbench.methods._design.sobol_unit_points`),
    so every block equals the same rows of :func:`saltelli_unit_design`, bit for bit.
    """

    d: int
    seed: int
    second_order: bool

    def __call__(self, start: int, stop: int) -> np.ndarray:
        d = self.d
        step = _rows_per_group(d, self.second_order)
        k0, k1 = start // step, -(-stop // step)
        base = sobol_unit_points(2 * d, k1 - k0, self.seed, k0)
        a, b = base[:, :d], base[:, d:]
        # Written in place into one (N, rows per base sample, d) array: no temporary blocks.
        out = np.empty((k1 - k0, step, d))
        out[:, 0] = a
        for k in range(d):
            out[:, 1 + k] = a
            out[:, 1 + k, k] = b[:, k]
            if self.second_order:
                out[:, 1 + d + k] = b
                out[:, 1 + d + k, k] = a[:, k]
        out[:, -1] = b
        return out.reshape(-1, d)[start - k0 * step: stop - k0 * step]


def sample(problem: Problem, n: int, seed: int, **options) -> Design:
    """Generate the Saltelli design from a scrambled Sobol' sequence.

    Parameters
    ----------
    problem : Problem
        The uncertain inputs.
    n : int
        Base sample size :math:`N` (a power of 2 is recommended; otherwise a warning).
    seed : int
        Seed of the scrambling; the design is a pure function of the arguments.
    **options
        ``second_order`` (bool, default False), ``num_resamples`` (int, 1000),
        ``conf_level`` (float, 0.95).

    Returns
    -------
    Design
        ``n_evaluations(d, n, ...)`` rows, generated block by block on demand
        (:class:`SaltelliRows`); ``group`` is the base-sample index.

    Raises
    ------
    ValueError
        Unknown option or invalid value.
    """
    problem = check_problem(problem)
    o = resolve_options(METHOD, OPTIONS, options, _validate)
    n = check_int("N", n, 2, METHOD)
    seed = check_seed(seed, METHOD)
    warn_not_power_of_two(METHOD, n, "(base samples)")
    step = _rows_per_group(problem.num_vars, o["second_order"])
    return Design.generated(METHOD, problem, SaltelliRows(problem.num_vars, seed, o["second_order"]),
                            n_samples=n * step, seed=seed, n=n, options=o, group_size=step)


def saltelli_estimates(
    y: np.ndarray,
    num_vars: int,
    *,
    second_order: bool,
    num_resamples: int,
    conf_level: float,
    seed: int,
) -> dict[str, np.ndarray]:
    """The estimators and bootstrap of :func:`SALib.analyze.sobol.analyze`, fast and lean.

    Gives the numbers of ``SALib.analyze.sobol.analyze(problem, y, calc_second_order,
    num_resamples, conf_level, seed=seed)`` to rounding (same standardisation of ``y``, same
    estimators, same bootstrap resamples ``numpy.random.default_rng(seed).integers(N,
    size=(N, R))``; the test suite checks the agreement). Every estimator is a mean over
    base samples of a per-sample term, so a bootstrap replicate is a weighted mean with the
    resample's counts :math:`w_{bk}`:

    .. math:: \\hat\\theta_b = \\frac{1}{N}\\sum_k w_{bk}\\, t_k, \\qquad
              \\operatorname{Var}_b = \\overline{y^2}_b - \\bar y_b^2 \\text{ over the A and B rows},

    computed for all terms at once as one matrix product :math:`W T`, in chunks of
    resamples. SALib instead gathers several ``N x R`` arrays per parameter; this is one to
    two orders of magnitude faster for many parameters and keeps memory at a few tens of MB.

    Parameters
    ----------
    y : numpy.ndarray
        Outputs of complete Saltelli groups, in design order.
    num_vars : int
        Number of parameters :math:`d`.
    second_order : bool
        Whether the design has the :math:`B_A^{(i)}` rows.
    num_resamples : int
        Bootstrap resamples :math:`R`.
    conf_level : float
        Confidence level of the half-widths.
    seed : int
        Bootstrap seed.

    Returns
    -------
    dict
        ``S1, S1_conf, ST, ST_conf`` (d,), and with second order ``S2, S2_conf`` (d, d),
        upper triangle filled, NaN elsewhere.
    """
    from scipy.stats import norm

    d = num_vars
    step = _rows_per_group(d, second_order)
    n = y.size // step
    y = (y - y.mean()) / y.std()
    blocks = y[: n * step].reshape(n, step)
    A, B = blocks[:, 0], blocks[:, -1]
    AB = blocks[:, 1 : d + 1]
    pairs = [(i, j) for i in range(d) for j in range(i + 1, d)] if second_order else []
    # per-base-sample terms: [A, B, A^2, B^2, S1 terms (d), ST terms (d), S2 terms (pairs)]
    terms = [A, B, A * A, B * B]
    terms += [B * (AB[:, j] - A) for j in range(d)]
    terms += [0.5 * (A - AB[:, j]) ** 2 for j in range(d)]
    if second_order:
        BA = blocks[:, d + 1 : 2 * d + 1]
        terms += [BA[:, i] * AB[:, j] - A * B for i, j in pairs]
    T = np.column_stack(terms)  # (n, k)
    # SALib draws all resample indices at once, an (N, R) integer array: 8 GB at N = 2^20,
    # R = 1000. Up to 2^25 indices we draw exactly SALib's array (same numbers as SALib);
    # beyond, each chunk of resamples draws its own indices from one seeded stream (equally
    # valid resamples, deterministic, memory bounded by the chunk).
    rng = np.random.default_rng(seed)
    r = rng.integers(n, size=(n, num_resamples)) if n * num_resamples <= 1 << 25 else None
    z = norm.ppf(0.5 + conf_level / 2)
    tiny = np.finfo(float).eps

    def indices(means: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(S1, ST, S2 pairs) from means of the terms; ``means`` is (..., k)."""
        mean_ab = 0.5 * (means[..., 0] + means[..., 1])
        var = 0.5 * (means[..., 2] + means[..., 3]) - mean_ab**2
        var = var[..., None]
        ok = var > tiny

        def ratio(num):
            return np.divide(num, var, out=np.zeros(np.broadcast(num, var).shape), where=ok)

        s1 = ratio(means[..., 4 : 4 + d])
        st = ratio(means[..., 4 + d : 4 + 2 * d])
        v2 = ratio(means[..., 4 + 2 * d :])
        s2 = np.stack([v2[..., m] - s1[..., i] - s1[..., j] for m, (i, j) in enumerate(pairs)], axis=-1) \
            if pairs else v2
        return s1, st, s2

    s1, st, s2 = indices(T.mean(axis=0))
    boot = np.empty((num_resamples, T.shape[1]))
    chunk = max(1, (1 << 22) // max(n, 1))
    rows = np.arange(chunk)[:, None] * n
    for start in range(0, num_resamples, chunk):
        stop = min(start + chunk, num_resamples)
        c = stop - start
        idx = r[:, start:stop] if r is not None else rng.integers(n, size=(n, c))
        flat = (rows[:c] + idx.T).ravel()
        W = np.bincount(flat, minlength=c * n).reshape(c, n).astype(float)
        boot[start:stop] = W @ T / n
    s1_b, st_b, s2_b = indices(boot)
    spread = np.ptp(np.r_[A, B]) != 0.0
    out = {
        "S1": s1,
        "ST": st,
        "S1_conf": z * s1_b.std(axis=0, ddof=1) if spread else np.zeros(d),
        "ST_conf": z * st_b.std(axis=0, ddof=1) if spread else np.zeros(d),
    }
    if second_order:
        out["S2"] = np.full((d, d), np.nan)
        out["S2_conf"] = np.full((d, d), np.nan)
        for m, (i, j) in enumerate(pairs):
            out["S2"][i, j] = s2[m]
            out["S2_conf"][i, j] = z * s2_b[:, m].std(ddof=1)
    return out


def analyse(
    design: Design,
    outputs: Mapping[str, np.ndarray],
    status: np.ndarray | None = None,
    *,
    on_failure: str = "error",
    fill_value=None,
) -> xr.Dataset:
    """Estimate first-, total- (and second-) order Sobol' indices.

    Parameters
    ----------
    design : Design
        From :func:`sample`.
    outputs : mapping of str to numpy.ndarray (n_samples,)
        Model outputs in design row order.
    status : numpy.ndarray of int (n_samples,), optional
        0 = ok; anything else marks the sample failed (as does a NaN/inf output).
    on_failure : {"error", "drop", "fill"}
        Failure policy; ``"drop"`` removes whole base-sample groups.
    fill_value : float or mapping, optional
        Replacement value for ``"fill"``.

    Returns
    -------
    xarray.Dataset
        ``S1, S1_conf, ST, ST_conf (output, parameter)``; with ``second_order`` also
        ``S2, S2_conf (output, parameter, parameter_j)``, symmetric with NaN on the
        diagonal; ``n_effective(output)`` (base samples used) and ``n_failed(output)``.
        The ``*_conf`` variables are half-widths of the ``conf_level`` interval. Indices of
        a constant output (or of one with fewer than 2 groups left) are NaN, with a warning.

    Raises
    ------
    FailedSamplesError
        Failed samples and ``on_failure="error"``.
    """
    design = check_design(design, METHOD)
    cleaned = clean_outputs(design, outputs, status, on_failure, fill_value, method=METHOD, drop_help=DROP_HELP)
    o = design.options
    d = design.problem.num_vars
    so = o["second_order"]
    step = _rows_per_group(d, so)
    names = [c.name for c in cleaned]
    n_out = len(cleaned)
    S1, S1c, ST, STc = (np.full((n_out, d), np.nan) for _ in range(4))
    S2, S2c = (np.full((n_out, d, d), np.nan) for _ in range(2))
    n_eff = np.zeros(n_out, dtype=np.int64)
    for k, c in enumerate(cleaned):
        y = c.y[c.keep]
        n_eff[k] = y.size // step
        if n_eff[k] < 2:
            warnings.warn(f"sobol: output {c.name!r} has {n_eff[k]} complete base samples left; indices are NaN")
            continue
        if is_constant(y):
            warnings.warn(f"sobol: output {c.name!r} is constant; its Sobol' indices are undefined (NaN)")
            continue
        res = saltelli_estimates(
            y,
            d,
            second_order=so,
            num_resamples=o["num_resamples"],
            conf_level=o["conf_level"],
            seed=derived_seed(design.seed, f"sobol-bootstrap-{c.name}"),
        )
        S1[k], S1c[k], ST[k], STc[k] = res["S1"], res["S1_conf"], res["ST"], res["ST_conf"]
        if so:
            s2, s2c = np.asarray(res["S2"], float), np.asarray(res["S2_conf"], float)
            iu = np.triu_indices(d, 1)
            for m, src in ((S2, s2), (S2c, s2c)):
                m[k][iu] = src[iu]
                m[k][(iu[1], iu[0])] = src[iu]

    ds = base_dataset(design, names)
    dims = ("output", "parameter")
    put(ds, "S1", dims, S1, INDEX, "first-order Sobol' index (Saltelli 2010)")
    put(ds, "S1_conf", dims, S1c, INDEX, f"half-width of the {o['conf_level']:g} bootstrap interval of S1")
    put(ds, "ST", dims, ST, INDEX, "total-order Sobol' index (Jansen 1999)")
    put(ds, "ST_conf", dims, STc, INDEX, f"half-width of the {o['conf_level']:g} bootstrap interval of ST")
    if so:
        ds = ds.assign_coords(parameter_j=("parameter_j", np.array(design.problem.names, dtype=object)))
        ds["parameter_j"].attrs.update(long_name="second uncertain input parameter")
        dims3 = ("output", "parameter", "parameter_j")
        put(ds, "S2", dims3, S2, INDEX, "second-order Sobol' index (Saltelli 2002), symmetric")
        put(ds, "S2_conf", dims3, S2c, INDEX, f"half-width of the {o['conf_level']:g} bootstrap interval of S2")
    put(ds, "n_effective", ("output",), n_eff, INDEX, "base samples N used (complete Saltelli groups)")
    put(ds, "n_failed", ("output",), np.array([c.n_failed for c in cleaned]), INDEX, "failed samples (rows)")
    return ds
