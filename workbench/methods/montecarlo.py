"""Monte Carlo (quasi-Monte Carlo) propagation: moments, quantiles, exceedance probabilities.

Design: ``n`` scrambled Sobol' points (:class:`scipy.stats.qmc.Sobol`, seeded) mapped to
input values by the inverse CDF of each marginal.

Estimators (:math:`m` usable samples :math:`y_1..y_m`, confidence level :math:`\\gamma`,
:math:`z = \\Phi^{-1}((1 + \\gamma)/2)`)
--------------------------------------------------------------------------------------
* mean :math:`\\bar y`, standard deviation :math:`s` (``ddof=1``), and the CLT half-width
  ``mean_conf`` :math:`= z\\, s / \\sqrt m`;
* quantile :math:`\\hat q_p` = ``numpy.quantile(y, p)`` (linear interpolation), with the
  distribution-free order-statistic interval :math:`[y_{(l)}, y_{(u)}]`: with
  :math:`K \\sim \\mathrm{Binomial}(m, p)` the number of samples below the true
  quantile :math:`q_p`, :math:`P(y_{(l)} \\le q_p < y_{(u)}) = P(l \\le K \\le u - 1)`, so

  .. math:: l = F_K^{-1}\\left(\\tfrac{1-\\gamma}{2}\\right), \\qquad
            u = F_K^{-1}\\left(\\tfrac{1+\\gamma}{2}\\right) + 1

  give coverage :math:`\\ge \\gamma` for any continuous output distribution (e.g. Hahn &
  Meeker 1991, *Statistical Intervals*, sec. 5.2). When :math:`l < 1` (or :math:`u > m`)
  the sample is too small for a bound on that side, which is reported as -inf (+inf);
* exceedance probability :math:`\\hat P(Y > t) = k / m` for each declared threshold
  :math:`t`, with the Wilson (1927) score interval

  .. math:: \\frac{\\hat P + z^2/(2m)}{1 + z^2/m} \\pm
            \\frac{z}{1 + z^2/m}\\sqrt{\\frac{\\hat P(1 - \\hat P)}{m} + \\frac{z^2}{4m^2}}

The intervals assume independent samples; for scrambled Sobol' points they are
conservative (randomised QMC has no larger variance than MC for these estimators in
practice).

Thresholds differ per output (``thresholds = {output: [t1, t2, ...]}``): the ``threshold``
dimension indexes them, ``threshold_value(output, threshold)`` holds them, NaN-padded (and
the exceedance variables are NaN there).
"""

from __future__ import annotations

import math
import numbers
import warnings
from typing import Annotated, Mapping

import numpy as np
import xarray as xr
from pydantic import AfterValidator, BeforeValidator, Field

from workbench.messages import about, no_repeats

from ._design import (AS_OUTPUT, INDEX, Design, base_dataset, check_design, check_int,
                      normal_quantile, put, ConfLevel, Finite, MethodOptions, resolve_options,
                      sobol_points_arguments, SobolRows)
from ._failures import add_failure_dependence, clean_outputs
from .distributions import Problem, unknown_name_message

__all__ = ["Options", "OPTIONS", "sample", "analyse", "n_evaluations", "quantile_interval", "wilson_interval"]

METHOD = "montecarlo"

#: Beyond independent continuous inputs, what the method takes (:meth:`Problem.require`).
ACCEPTS = frozenset({"dependent", "choice"})

def _threshold_lists(value):
    """``None`` is no thresholds; a single number is a list of one."""
    if not isinstance(value, Mapping):
        return {} if value is None else value
    return {k: [v] if isinstance(v, numbers.Real) and not isinstance(v, bool) else v
            for k, v in value.items()}


class Options(MethodOptions):
    """Options of Monte Carlo: thresholds per output, quantiles, the interval level."""

    thresholds: Annotated[dict[str, Annotated[list[Finite], Field(min_length=1)]],
                          BeforeValidator(_threshold_lists)] = {}
    quantiles: Annotated[list[Annotated[Finite, Field(gt=0, lt=1)]], Field(min_length=1),
                         AfterValidator(no_repeats)] = [0.05, 0.5, 0.95]
    conf_level: ConfLevel = 0.95


#: Options and their defaults (from :class:`Options`).
OPTIONS: dict[str, object] = Options.defaults()

DROP_HELP = "drops the failed samples (statistics over the remaining ones; n_effective reports how many)"


def n_evaluations(num_vars: int, n: int, **options) -> int:
    """Return the number of model evaluations of a Monte Carlo design: ``n`` (arguments as
    for :func:`sample`)."""
    resolve_options(METHOD, Options, options)
    check_int("num_vars", num_vars, 1, METHOD)
    with about("samples"):
        return check_int("N", n, 2, METHOD)


def sample(problem: Problem, n: int, seed: int, **options) -> Design:
    """Generate ``n`` scrambled Sobol' samples of the inputs (a power of 2 is recommended;
    arguments: :mod:`workbench.methods`, ``**options`` the fields of :class:`Options`)."""
    problem, o, n, seed = sobol_points_arguments(METHOD, Options, problem, n, seed, options,
                                                 "(samples)")
    problem.require(METHOD, ACCEPTS)
    return Design.generated(METHOD, problem, SobolRows(problem.num_vars, seed), n_samples=n,
                            seed=seed, n=n, options=o)


def quantile_interval(sorted_y: np.ndarray, p: float, conf_level: float) -> tuple[float, float]:
    """Return the order-statistic interval :math:`(y_{(l)}, y_{(u)})` of the ``p``-quantile
    of the ascending sample ``sorted_y`` at level ``conf_level`` (module notes); -inf / +inf
    when the sample is too small for that bound."""
    from scipy.stats import binom

    m = sorted_y.size
    a = (1.0 - conf_level) / 2.0
    lo_rank = int(binom.ppf(a, m, p))
    hi_rank = int(binom.ppf(1.0 - a, m, p)) + 1
    low = float(sorted_y[lo_rank - 1]) if lo_rank >= 1 else -math.inf
    high = float(sorted_y[hi_rank - 1]) if hi_rank <= m else math.inf
    return low, high


def wilson_interval(k: int, m: int, conf_level: float) -> tuple[float, float]:
    """Return the Wilson score interval ``(low, high)`` of a binomial proportion ``k / m``
    (successes over trials) at level ``conf_level`` (module notes)."""
    z = normal_quantile(conf_level)
    p = k / m
    den = 1.0 + z * z / m
    centre = (p + z * z / (2 * m)) / den
    half = z / den * math.sqrt(p * (1 - p) / m + z * z / (4 * m * m))
    return max(0.0, centre - half), min(1.0, centre + half)


def std_standard_error(y: np.ndarray, s: float) -> float:
    """Asymptotic, distribution-free standard error of the sample standard deviation.

    .. math:: \\mathrm{Var}(s^2) \\approx \\frac{1}{m}\\left(\\mu_4 - \\frac{m-3}{m-1}\\sigma^4\\right),
              \\qquad \\mathrm{se}(s) \\approx \\frac{\\mathrm{se}(s^2)}{2 s}

    with the fourth central moment :math:`\\mu_4` estimated from the sample (delta method;
    e.g. Casella & Berger, *Statistical Inference*, 2nd ed., ex. 5.8 and section 5.5.4). Unlike
    the chi-square interval it does not assume normal outputs.
    """
    m = y.size
    mu4 = np.mean((y - y.mean()) ** 4)
    var_s2 = max((mu4 - (m - 3) / (m - 1) * s**4) / m, 0.0)
    return math.sqrt(var_s2) / (2.0 * s)


def analyse(design: Design, outputs: Mapping[str, np.ndarray], status=None, *,
            on_failure: str = "error", fill_value=None) -> xr.Dataset:
    """Estimate moments, quantiles and exceedance probabilities of every output.

    The arguments are those of the method protocol (:mod:`workbench.methods`); ``"drop"``
    removes the failed samples.

    Returns
    -------
    xarray.Dataset
        ``mean, mean_conf, std, std_conf (output)``; ``quantile_value, quantile_low, quantile_high
        (output, quantile)`` with coordinate ``quantile`` = the probabilities; when
        thresholds were declared, ``threshold_value, exceedance_probability,
        exceedance_low, exceedance_high (output, threshold)``; ``n_effective`` (samples
        used) and ``n_failed (output)``.

    Raises
    ------
    ValueError
        A threshold was declared for an output that is not in ``outputs``.
    """
    design = check_design(design, METHOD)
    o = design.options
    unknown = [k for k in o["thresholds"] if k not in outputs]
    if unknown:
        raise ValueError("montecarlo: thresholds: " + unknown_name_message("output", unknown[0], outputs))
    cleaned = clean_outputs(design, outputs, status, on_failure, fill_value, method=METHOD, drop_help=DROP_HELP)
    gamma = o["conf_level"]
    z = normal_quantile(gamma)
    qs = o["quantiles"]
    n_out = len(cleaned)
    n_th = max([len(v) for v in o["thresholds"].values()], default=0)
    mean, mean_conf, std, std_conf = (np.full(n_out, np.nan) for _ in range(4))
    qv, qlo, qhi = (np.full((n_out, len(qs)), np.nan) for _ in range(3))
    tv, pe, plo, phi = (np.full((n_out, n_th), np.nan) for _ in range(4))
    n_eff = np.zeros(n_out, dtype=np.int64)
    for k, c in enumerate(cleaned):
        y = np.sort(c.y[c.keep])
        m = n_eff[k] = y.size
        if m == 0:
            warnings.warn(f"montecarlo: output {c.name!r} has no usable samples; statistics are NaN")
            continue
        mean[k] = y.mean()
        if m >= 2:
            std[k] = y.std(ddof=1)
            mean_conf[k] = z * std[k] / math.sqrt(m)
        if m >= 4 and std[k] > 0:
            std_conf[k] = z * std_standard_error(y, std[k])
        qv[k] = np.quantile(y, qs)
        qlo[k], qhi[k] = np.array([quantile_interval(y, p, gamma) for p in qs]).T
        for j, t in enumerate(o["thresholds"].get(c.name, [])):
            hits = int(m - np.searchsorted(y, t, side="right"))
            tv[k, j], pe[k, j] = t, hits / m
            plo[k, j], phi[k, j] = wilson_interval(hits, m, gamma)

    ds = base_dataset(design, [c.name for c in cleaned])
    ds = ds.assign_coords(quantile=("quantile", np.array(qs, dtype=float)))
    ds["quantile"].attrs.update(units="1", long_name="probability of the quantile")
    put(ds, "mean", ("output",), mean, AS_OUTPUT, "sample mean")
    put(ds, "mean_conf", ("output",), mean_conf, AS_OUTPUT, f"half-width of the {gamma:g} CLT interval of the mean")
    put(ds, "std", ("output",), std, AS_OUTPUT, "sample standard deviation (ddof=1)")
    put(ds, "std_conf", ("output",), std_conf, AS_OUTPUT,
        f"half-width of the {gamma:g} asymptotic (distribution-free) interval of the std")
    dims = ("output", "quantile")
    put(ds, "quantile_value", dims, qv, AS_OUTPUT, "sample quantile (linear interpolation)")
    put(ds, "quantile_low", dims, qlo, AS_OUTPUT, f"lower bound of the {gamma:g} order-statistic interval")
    put(ds, "quantile_high", dims, qhi, AS_OUTPUT, f"upper bound of the {gamma:g} order-statistic interval")
    if n_th:
        ds = ds.assign_coords(threshold=("threshold", np.arange(n_th)))
        ds["threshold"].attrs.update(long_name="index of the declared threshold of each output")
        dims = ("output", "threshold")
        put(ds, "threshold_value", dims, tv, AS_OUTPUT, "declared threshold (NaN padded)")
        put(ds, "exceedance_probability", dims, pe, INDEX, "estimated P(output > threshold_value)")
        put(ds, "exceedance_low", dims, plo, INDEX, f"lower bound of the {gamma:g} Wilson interval")
        put(ds, "exceedance_high", dims, phi, INDEX, f"upper bound of the {gamma:g} Wilson interval")
    put(ds, "n_effective", ("output",), n_eff, INDEX, "samples used")
    put(ds, "n_failed", ("output",), np.array([c.n_failed for c in cleaned]), INDEX, "failed samples")
    add_failure_dependence(ds, design, {c.name: c.failed for c in cleaned}, on_failure)
    return ds
