"""Shapley effects: the importance of dependent (and independent) inputs.

Sampler: :func:`SALib.sample.shapley.sample`. Analyser: :func:`SALib.analyze.shapley.analyze`
(Goda 2021's Monte Carlo estimator over random permutations; its interval is SALib's
delta-method half-width over the independent trajectories). The Shapley effect of input
:math:`i` (Owen 2014; Song, Nelson & Staum 2016) shares the output variance among the inputs,

.. math:: Sh_i = \\frac{1}{d\\,V}\\sum_{u \\subseteq -i} \\binom{d-1}{|u|}^{-1}
          \\left(c(u \\cup \\{i\\}) - c(u)\\right), \\qquad
          c(u) = \\operatorname{Var}(E[Y \\mid X_u]),

so that :math:`\\sum_i Sh_i = 1` with or without dependence (an input correlated with an
influential one gets part of its share: Owen & Prieur 2017).

Dependent inputs
----------------
Row :math:`k` of SALib's trajectory is a point :math:`a` of the unit cube with the
coordinates :math:`S_k = \\{\\pi_1..\\pi_k\\}` of a random permutation taken from a second
point :math:`b`; Goda's estimator needs it to be a draw of :math:`X` sharing
:math:`X_{-S_k}` with row 0. For independent inputs the inverse CDF of the row is one; with
a Gaussian copula (``[dependence]``) :math:`X_{S_k}` is drawn from its conditional
distribution given :math:`X_{-S_k}` of row 0, exactly, in normal-score space
:math:`z = L\\,\\Phi^{-1}(u)` (correlation :math:`R`):

.. math:: z_S = A\\,z^a_{-S} + \\left(z^b_S - A\\,z^b_{-S}\\right), \\qquad
          z_{-S} = z^a_{-S}, \\qquad A = R_{S,-S} R_{-S,-S}^{-1}

(the residual of :math:`z^b_S` on :math:`z^b_{-S}` is independent of it, with the
conditional covariance :math:`R_{SS} - A R_{-S,S}`), then :math:`x = F^{-1}(\\Phi(z))`. The
design keeps SALib's rows (:attr:`Design.unit`, from which the analyser reads which input
each step changes) and evaluates the model on these draws (:attr:`Design.values`),
vectorised over the rows that share a set :math:`S`.

References
----------
Goda, T. (2021). A simple algorithm for global sensitivity analysis with Shapley effects.
Reliability Engineering & System Safety 213, 107702.

Owen, A. B., Prieur, C. (2017). On Shapley value for measuring importance of dependent
inputs. SIAM/ASA Journal on Uncertainty Quantification 5, 986-1002.

Song, E., Nelson, B. L., Staum, J. (2016). Shapley effects for global sensitivity analysis:
theory and computation. SIAM/ASA Journal on Uncertainty Quantification 4, 1060-1083.
"""

from __future__ import annotations

import warnings
from typing import Mapping

import numpy as np
import xarray as xr

from workbench.messages import about
from workbench.archive.names import SHAPLEY, SHAPLEY_VARIANCE, conf_name

from ._design import (INDEX, ConfLevel, Design, MethodOptions, base_dataset,
                      check_design, check_int, check_problem, check_seed, put, resolve_options)
from ._failures import add_failure_dependence, clean_outputs
from .distributions import UNIT_EPS, Problem

__all__ = ["Options", "OPTIONS", "ACCEPTS", "sample", "analyse", "n_evaluations",
           "conditional_values"]

METHOD = "shapley"

#: Beyond independent continuous inputs, what the method takes (:meth:`Problem.require`).
ACCEPTS = frozenset({"dependent", "choice"})

DROP_HELP = "drops whole trajectories (n_effective reports how many are left)"


class Options(MethodOptions):
    """Options of the Shapley effects: the interval level."""

    conf_level: ConfLevel = 0.95


#: Options and their defaults (from :class:`Options`).
OPTIONS: dict[str, object] = Options.defaults()


def n_evaluations(num_vars: int, n: int, **options) -> int:
    """Return the number of model evaluations: ``n (d + 1)`` for ``n`` trajectories."""
    resolve_options(METHOD, Options, options)
    d = check_int("num_vars", num_vars, 1, METHOD)
    with about("samples"):
        return check_int("N", n, 2, METHOD) * (d + 1)


def conditional_values(problem: Problem, unit: np.ndarray) -> np.ndarray:
    """Map SALib's Shapley rows ``unit`` (N (d + 1), d) to input values (same shape), drawing
    the replaced coordinates of every row from their conditional distribution given the kept
    ones under the problem's :class:`~workbench.methods.distributions.Dependence` (module
    notes)."""
    from scipy.special import ndtr, ndtri

    d = problem.num_vars
    unit = np.asarray(unit, dtype=float)
    if problem.dependence is None:
        return problem.transform(unit)
    traj = unit.reshape(-1, d + 1, d)
    first = np.repeat(traj[:, :1, :], d + 1, axis=1).reshape(-1, d)
    second = np.repeat(traj[:, -1:, :], d + 1, axis=1).reshape(-1, d)
    cols = [problem.names.index(n) for n in problem.dependence.parameters]
    r = np.asarray(problem.dependence.correlation)
    chol = problem.dependence.cholesky

    def scores(u):
        return ndtri(np.clip(u[:, cols], UNIT_EPS, 1.0 - UNIT_EPS)) @ chol.T

    za, zb = scores(first), scores(second)
    replaced = unit[:, cols] != first[:, cols]
    key = replaced @ (1 << np.arange(len(cols)))
    z = za.copy()
    for k in np.unique(key):
        rows = key == k
        s = replaced[np.argmax(rows)]
        if not s.any():
            continue
        if s.all():
            z[rows] = zb[rows]
            continue
        a = np.linalg.solve(r[np.ix_(~s, ~s)], r[np.ix_(~s, s)]).T   # R_S,-S R_-S,-S^-1
        z[np.ix_(rows, s)] = za[np.ix_(rows, ~s)] @ a.T + zb[np.ix_(rows, s)] \
            - zb[np.ix_(rows, ~s)] @ a.T
    correlated = unit.copy()
    correlated[:, cols] = ndtr(z)
    return problem.transform(np.clip(correlated, UNIT_EPS, 1.0 - UNIT_EPS), copula=False)


def sample(problem: Problem, n: int, seed: int, **options) -> Design:
    """Generate ``n`` Shapley trajectories, ``n (d + 1)`` evaluations (SALib's sampler;
    ``values``: :func:`conditional_values`; ``group``: the trajectory)."""
    from SALib.sample import shapley as salib_shapley

    problem = check_problem(problem)
    o = resolve_options(METHOD, Options, options)
    problem.require(METHOD, ACCEPTS)
    n = check_int("N", n, 2, METHOD)
    seed = check_seed(seed, METHOD)
    unit = salib_shapley.sample(problem.salib_problem(), n, seed=seed)
    trajectory = np.repeat(np.arange(n), problem.num_vars + 1)
    return Design(METHOD, problem, unit, conditional_values(problem, unit), seed, n, o, trajectory)


def analyse(design: Design, outputs: Mapping[str, np.ndarray], status=None, *,
            on_failure: str = "error", fill_value=None) -> xr.Dataset:
    """Estimate the Shapley effects of every output (:func:`SALib.analyze.shapley.analyze`).

    The arguments are those of :mod:`workbench.methods` (``on_failure="drop"`` removes whole
    trajectories). Returns ``shapley, shapley_conf (output, parameter)`` (they sum to 1),
    ``shapley_variance, shapley_variance_conf`` (in output units squared: they sum to the
    variance), ``n_effective (output)`` (trajectories used) and ``n_failed (output)``.
    """
    from SALib.analyze import shapley as salib_shapley

    design = check_design(design, METHOD)
    cleaned = clean_outputs(design, outputs, status, on_failure, fill_value, method=METHOD,
                            drop_help=DROP_HELP)
    d = design.problem.num_vars
    stats = {k: np.full((len(cleaned), d), np.nan) for k in
             ("shapley_normalized", "shapley_normalized_conf", "shapley", "shapley_conf")}
    n_eff = np.zeros(len(cleaned), dtype=np.int64)
    unit = np.asarray(design.unit)
    for k, c in enumerate(cleaned):
        keep = np.repeat(c.keep.reshape(-1, d + 1).all(axis=1), d + 1)
        n_eff[k] = int(keep.sum()) // (d + 1)
        if n_eff[k] < 2:
            warnings.warn(f"shapley: output {c.name!r} has {n_eff[k]} complete trajectories "
                          "left; effects are NaN")
            continue
        if np.ptp(c.y[keep]) == 0:
            warnings.warn(f"shapley: output {c.name!r} is constant; its Shapley effects are NaN")
        res = salib_shapley.analyze(design.problem.salib_problem(), unit[keep], c.y[keep],
                                    conf_level=design.options["conf_level"])
        for key, arr in stats.items():
            arr[k] = np.asarray(res[key], dtype=float)

    gamma = design.options["conf_level"]
    ds = base_dataset(design, [c.name for c in cleaned])
    dims = ("output", "parameter")
    put(ds, SHAPLEY, dims, stats["shapley_normalized"], INDEX,
        "Shapley effect (share of the output variance; sums to 1)")
    put(ds, conf_name(SHAPLEY), dims, stats["shapley_normalized_conf"], INDEX,
        f"half-width of the {gamma:g} normal interval of the Shapley effect (delta method)")
    put(ds, SHAPLEY_VARIANCE, dims, stats["shapley"], "square of the output's units",
        "Shapley effect in output variance (sums to the variance)")
    put(ds, conf_name(SHAPLEY_VARIANCE), dims, stats["shapley_conf"],
        "square of the output's units",
        f"half-width of the {gamma:g} normal interval of shapley_variance")
    ds.attrs["interval"] = ("normal approximation over the independent trajectories (SALib's "
                            "delta method for the normalised effects)")
    put(ds, "n_effective", ("output",), n_eff, INDEX, "trajectories used")
    put(ds, "n_failed", ("output",), np.array([c.n_failed for c in cleaned]), INDEX,
        "failed samples (rows)")
    add_failure_dependence(ds, design, {c.name: c.failed for c in cleaned}, on_failure)
    return ds
