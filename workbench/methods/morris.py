"""Morris elementary-effects screening.

Sampler: :func:`SALib.sample.morris.sample` (``levels``-level grid, one-at-a-time
trajectories, optionally Campolongo's optimal trajectories). Analyser:
:func:`SALib.analyze.morris.analyze`.

Effects in the unit cube
------------------------
The trajectories live on the grid :math:`\\{0, 1/(p-1), \\dots, 1\\}^d` of quantile space,
where the elementary effects are computed:

.. math::

    EE_i^{(t)} = \\frac{f(\\mathbf{x}(\\mathbf{u} + \\Delta \\mathbf{e}_i)) - f(\\mathbf{x}(\\mathbf{u}))}{\\Delta},
    \\qquad \\Delta = \\frac{p}{2(p - 1)},

in output units per unit of the input's quantile range, comparable across inputs whatever
their units (Saltelli et al. 2008, *Global Sensitivity Analysis: The Primer*, sec. 3.4);
for ``uniform(low, high)`` this is classical Morris on [low, high]. On an unbounded side
(``normal``, the upper side of ``lognormal``) the grid maps onto the quantiles
``[tail, 1 - tail]`` instead (option ``tail``, 0.01).

Statistics (Morris 1991; Campolongo et al. 2007)
------------------------------------------------
Over the :math:`r` trajectories:

.. math::

    \\mu_i = \\frac{1}{r}\\sum_t EE_i^{(t)}, \\quad
    \\mu_i^* = \\frac{1}{r}\\sum_t |EE_i^{(t)}|, \\quad
    \\sigma_i = \\sqrt{\\frac{1}{r-1}\\sum_t (EE_i^{(t)} - \\mu_i)^2}

``mu_star_conf`` is SALib's bootstrap half-width of the ``conf_level`` interval of
:math:`\\mu_i^*` over the independent trajectories (its coverage: ``docs/uncertainty.md``);
with ``optimal_trajectories`` (selected, not independent) it is NaN. A large :math:`\\mu^*`
marks an influential input, a large :math:`\\sigma` a non-linear or interacting one.

References
----------
Morris, M. D. (1991). Factorial sampling plans for preliminary computational experiments.
Technometrics 33, 161-174.

Campolongo, F., Cariboni, J., Saltelli, A. (2007). An effective screening design for
sensitivity analysis of large models. Environmental Modelling & Software 22, 1509-1518.
"""

from __future__ import annotations

import warnings
from typing import Annotated, Mapping, Optional

import numpy as np
import xarray as xr
from pydantic import AfterValidator, Field

from workbench.messages import about, issue

from ._design import (AS_OUTPUT, Design, base_dataset, check_design, check_int, check_problem,
                      check_seed, derived_seed, put, ConfLevel, Finite, MethodOptions,
                      Resamples, resolve_options)
from ._failures import add_failure_dependence, clean_outputs
from .distributions import Problem

__all__ = ["Options", "OPTIONS", "sample", "analyse", "n_evaluations"]

METHOD = "morris"

#: Beyond independent continuous inputs, what the method takes (:meth:`Problem.require`).
ACCEPTS = frozenset()

def _even(value: int) -> int:
    if value % 2:
        raise issue(f"must be even (4, 6, 8, ...): Morris designs with odd levels are biased "
                    f"(got {value})")
    return value


class Options(MethodOptions):
    """Options of the Morris method."""

    levels: Annotated[int, Field(ge=2), AfterValidator(_even)] = 4
    optimal_trajectories: Optional[Annotated[int, Field(ge=2)]] = None
    num_resamples: Resamples = 1000
    conf_level: ConfLevel = 0.95
    tail: Annotated[Finite, Field(ge=0, lt=0.5)] = 0.01


#: Options and their defaults (from :class:`Options`).
OPTIONS: dict[str, object] = Options.defaults()

DROP_HELP = "drops every trajectory that holds a failed sample (n_effective trajectories are used)"


def n_evaluations(num_vars: int, n: int, **options) -> int:
    """Return the number of model evaluations of a Morris design: :math:`r(d + 1)`, with
    :math:`r` = ``optimal_trajectories`` if given, else ``n`` (arguments as for :func:`sample`)."""
    o = resolve_options(METHOD, Options, options)
    d = check_int("num_vars", num_vars, 1, METHOD)
    with about("samples"):
        n = check_int("N", n, 2, METHOD)
    return (o["optimal_trajectories"] or n) * (d + 1)


def _quantile_span(problem: Problem, tail: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-parameter quantiles ``(lo, hi)`` that the grid's 0 and 1 map to."""
    sup = problem.support()
    lo = np.where(np.isinf(sup[:, 0]), tail, 0.0)
    hi = np.where(np.isinf(sup[:, 1]), 1.0 - tail, 1.0)
    return lo, hi


def sample(problem: Problem, n: int, seed: int, **options) -> Design:
    """Generate ``n`` Morris trajectories on the unit-cube grid: ``r (d + 1)`` rows, ``group``
    the trajectory (arguments: :mod:`workbench.methods`, ``**options`` the fields of
    :class:`Options`; ``optimal_trajectories`` keeps that many of the ``n`` candidates,
    Campolongo 2007 with Ruano's local optimisation)."""
    from SALib.sample import morris as salib_morris

    problem = check_problem(problem)
    o = resolve_options(METHOD, Options, options)
    problem.require(METHOD, ACCEPTS)
    n = check_int("N", n, 2, METHOD)
    seed = check_seed(seed, METHOD)
    if o["optimal_trajectories"] is not None and o["optimal_trajectories"] > n:
        raise ValueError(
            f"morris: optimal_trajectories ({o['optimal_trajectories']}) must not exceed N ({n}), "
            "the number of candidate trajectories")
    grid = salib_morris.sample(problem.salib_problem(), n, num_levels=o["levels"],
                               optimal_trajectories=o["optimal_trajectories"],
                               local_optimization=True, seed=seed)
    lo, hi = _quantile_span(problem, o["tail"])
    unit = lo + (hi - lo) * grid
    return Design(METHOD, problem, unit, problem.transform(unit), seed, n, o,
                  np.arange(unit.shape[0]) // (problem.num_vars + 1))


def analyse(design: Design, outputs: Mapping[str, np.ndarray], status=None, *,
            on_failure: str = "error", fill_value=None) -> xr.Dataset:
    """Compute the Morris statistics of the elementary effects.

    The arguments are those of the method protocol (:mod:`workbench.methods`); ``"drop"``
    removes whole trajectories.

    Returns
    -------
    xarray.Dataset
        ``mu, mu_star, sigma, mu_star_conf (output, parameter)`` (in output units per unit
        of input quantile), ``n_effective(output)`` (trajectories used) and
        ``n_failed(output)``.
    """
    from SALib.analyze import morris as salib_morris

    design = check_design(design, METHOD)
    cleaned = clean_outputs(design, outputs, status, on_failure, fill_value, method=METHOD, drop_help=DROP_HELP)
    o = design.options
    d = design.problem.num_vars
    lo, hi = _quantile_span(design.problem, o["tail"])
    grid = (np.asarray(design.unit) - lo) / (hi - lo)
    stats = {k: np.full((len(cleaned), d), np.nan) for k in ("mu", "mu_star", "sigma", "mu_star_conf")}
    n_eff = np.zeros(len(cleaned), dtype=np.int64)
    for k, c in enumerate(cleaned):
        n_eff[k] = int(c.keep.sum()) // (d + 1)
        if n_eff[k] < 2:
            warnings.warn(f"morris: output {c.name!r} has {n_eff[k]} complete trajectories left; statistics are NaN")
            continue
        res = salib_morris.analyze(design.problem.salib_problem(), grid[c.keep], c.y[c.keep],
                                   num_resamples=o["num_resamples"], conf_level=o["conf_level"],
                                   num_levels=o["levels"],
                                   seed=derived_seed(design.seed, f"morris-bootstrap-{c.name}"))
        for key, arr in stats.items():
            arr[k] = np.ma.filled(np.ma.asarray(res[key], dtype=float), np.nan)
        if o["optimal_trajectories"] is not None:
            stats["mu_star_conf"][k] = np.nan
        if np.ptp(c.y[c.keep]) == 0:
            warnings.warn(f"morris: output {c.name!r} is constant; its elementary effects are all 0")

    ds = base_dataset(design, [c.name for c in cleaned])
    ds.attrs["delta"] = o["levels"] / (2.0 * (o["levels"] - 1))
    dims = ("output", "parameter")
    unit_note = "output change per unit of input quantile (unit-cube elementary effect)"
    for key, what in (("mu", "mean elementary effect (Morris 1991)"),
                      ("mu_star", "mean absolute elementary effect (Campolongo 2007)"),
                      ("sigma", "standard deviation of the elementary effects")):
        put(ds, key, dims, stats[key], AS_OUTPUT, what, comment=unit_note)
    interval = ("none (NaN): the optimal trajectories are selected to spread out, not drawn "
                "independently, so a bootstrap over them has no stated coverage"
                if o["optimal_trajectories"] is not None else
                "bootstrap over the independent trajectories (SALib's, normal interval): for the "
                "expectation of |EE| over random trajectories on this grid")
    put(ds, "mu_star_conf", dims, stats["mu_star_conf"], AS_OUTPUT,
        f"half-width of the {o['conf_level']:g} bootstrap interval of mu_star", comment=f"{unit_note}; {interval}")
    ds.attrs["interval"] = interval
    put(ds, "n_effective", ("output",), n_eff, "1", "trajectories used")
    put(ds, "n_failed", ("output",), [c.n_failed for c in cleaned], "1", "failed samples (rows)")
    add_failure_dependence(ds, design, {c.name: c.failed for c in cleaned}, on_failure)
    return ds

