"""Extended Fourier Amplitude Sensitivity Test (eFAST).

Sampler: :func:`SALib.sample.fast_sampler.sample`. Analyser:
:func:`SALib.analyze.fast.analyze`.

Design (Saltelli, Tarantola & Chan 1999)
---------------------------------------
For each parameter :math:`i` a search curve of :math:`N` points
:math:`s_k = 2\\pi k / N` is run with

.. math:: u_j(s) = \\tfrac12 + \\tfrac1\\pi \\arcsin(\\sin(\\omega_j s + \\varphi_i))

in the unit cube, where parameter :math:`i` gets the high frequency
:math:`\\omega_i = \\lfloor (N - 1)/(2M) \\rfloor` and the others low frequencies
:math:`\\le \\omega_i / (2M)`; :math:`\\varphi_i` is a random phase. :math:`N d` rows in
total; :math:`N > 4M^2` is required.

Estimators
----------
With the Fourier spectrum :math:`\\Lambda_p = |\\hat f_p|^2` of the curve of parameter
:math:`i`, :math:`V = 2 \\sum_{p \\ge 1} \\Lambda_p`:

.. math::

    S_i = \\frac{2 \\sum_{q=1}^{M} \\Lambda_{q\\omega_i}}{V}, \\qquad
    S_{Ti} = 1 - \\frac{2 \\sum_{p=1}^{\\omega_i / 2} \\Lambda_p}{V}

No interval is reported (``S1_conf``, ``ST_conf`` are NaN; :data:`NO_INTERVAL` and
``docs/uncertainty.md`` say why). Use an even N: with odd N SALib's spectrum leaks
interaction variance into :math:`S_i` (Ishigami: :math:`S_3` = 0.029 instead of 0), so
:func:`sample` warns. Failed samples cannot be dropped (the estimator is a Fourier
transform of the complete periodic curve): use ``on_failure="fill"``.

References
----------
Saltelli, A., Tarantola, S., Chan, K. P.-S. (1999). A quantitative model-independent method
for global sensitivity analysis of model output. Technometrics 41, 39-56.

Cukier, R. I. et al. (1973). Study of the sensitivity of coupled reaction systems to
uncertainties in rate coefficients. I Theory. J. Chem. Phys. 59, 3873-3878.
"""

from __future__ import annotations

import warnings
from typing import Annotated, Mapping

import numpy as np
import xarray as xr
from pydantic import Field

from ._design import (INDEX, Design, base_dataset, check_design, check_int, check_problem,
                      check_seed, derived_seed, is_constant, put, ConfLevel, MethodOptions,
                      Resamples, resolve_options)
from ._failures import add_failure_dependence, clean_outputs
from .distributions import Problem
from workbench.messages import about

__all__ = ["Options", "OPTIONS", "sample", "analyse", "n_evaluations"]

METHOD = "fast"

#: Beyond independent continuous inputs, what the method takes (:meth:`Problem.require`).
ACCEPTS = frozenset({"choice"})

#: Failure policies eFAST refuses, and why (the study schema reports it at ``on_failure``).
REFUSED_POLICIES = {"drop": "on_failure = \"drop\" is not possible with fast (its estimator is "
                            "a Fourier transform of the complete search curve): use \"fill\" "
                            "with a fill_value, or \"error\""}

class Options(MethodOptions):
    """Options of eFAST: ``M`` interference harmonics; ``num_resamples`` and ``conf_level``
    are accepted for compatibility and unused (no interval is reported)."""

    M: Annotated[int, Field(ge=1)] = 4
    num_resamples: Resamples = 100
    conf_level: ConfLevel = 0.95


#: Options and their defaults (from :class:`Options`).
OPTIONS: dict[str, object] = Options.defaults()

#: Why eFAST reports no interval (stored in the archive).
NO_INTERVAL = (
    "none: SALib's bootstrap over sub-curves gives ~1e-14 half-widths that exclude the truth "
    "(SALib issue #649), and random-phase replicates measure only the phase spread, far below the "
    "estimator's systematic error (Ishigami, N = 1024, M = 4: half-widths <= 7e-4, errors 0.006 "
    "in S1(x1) and 0.020 in ST(x2)); use method = \"sobol\" for calibrated intervals")


def _check_n(n: object, M: int) -> int:
    with about("samples"):
        n = check_int("N", n, 1, METHOD)
        if n <= 4 * M * M:
            raise ValueError(f"fast: N (samples per parameter) must be > 4*M^2 = {4 * M * M} "
                             f"for M={M}; got {n}")
    return n


def n_evaluations(num_vars: int, n: int, **options) -> int:
    """Return the number of model evaluations of an eFAST design: :math:`N d` (arguments as
    for :func:`sample`)."""
    o = resolve_options(METHOD, Options, options)
    d = check_int("num_vars", num_vars, 1, METHOD)
    return _check_n(n, o["M"]) * d


def sample(problem: Problem, n: int, seed: int, **options) -> Design:
    """Generate the eFAST search curves of ``n`` points each (> 4 M^2): ``N d`` rows, rows
    ``i N .. (i + 1) N - 1`` the curve of parameter ``i`` (arguments: :mod:`workbench.methods`,
    ``**options`` the fields of :class:`Options`)."""
    from SALib.sample import fast_sampler

    problem = check_problem(problem)
    o = resolve_options(METHOD, Options, options)
    n = _check_n(n, o["M"])
    problem.require(METHOD, ACCEPTS)
    seed = check_seed(seed, METHOD)
    if n % 2:
        warnings.warn(
            f"fast: N={n} is odd; with odd N the eFAST spectrum leaks interaction variance into the "
            "first-order index of interacting parameters (Ishigami x3: S1 = 0.029 instead of 0 for "
            f"N = 8k + 1, 0 for even N); use an even N such as {n + 1}", UserWarning, stacklevel=2)
    unit = fast_sampler.sample(problem.salib_problem(), n, M=o["M"], seed=seed)
    return Design(METHOD, problem, unit, problem.transform(unit), seed, n, o,
                  np.arange(unit.shape[0]))


def analyse(design: Design, outputs: Mapping[str, np.ndarray], status=None, *,
            on_failure: str = "error", fill_value=None) -> xr.Dataset:
    """Estimate first- and total-order indices by eFAST.

    The arguments are those of the method protocol (:mod:`workbench.methods`);
    ``on_failure="drop"`` raises ``ValueError``.

    Returns
    -------
    xarray.Dataset
        ``S1, S1_conf, ST, ST_conf (output, parameter)`` (``*_conf`` NaN: see the module
        notes; attribute ``interval`` says why), ``n_effective(output)`` (= N) and
        ``n_failed(output)``.
    """
    from SALib.analyze import fast as salib_fast

    design = check_design(design, METHOD)
    cleaned = clean_outputs(design, outputs, status, on_failure, fill_value, method=METHOD, drop_help=None)
    o = design.options
    d = design.problem.num_vars
    S1, ST = (np.full((len(cleaned), d), np.nan) for _ in range(2))
    for k, c in enumerate(cleaned):
        if is_constant(c.y):
            warnings.warn(f"fast: output {c.name!r} is constant; its indices are undefined (NaN)")
            continue
        state = np.random.get_state()
        try:
            np.random.seed(derived_seed(design.seed, f"fast-bootstrap-{c.name}") % (2**32))
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="FAST confidence intervals are estimated")
                res = salib_fast.analyze(
                    design.problem.salib_problem(), c.y, M=o["M"], num_resamples=o["num_resamples"],
                    conf_level=o["conf_level"], seed=None)
        finally:  # SALib's bootstrap draws from numpy's global generator: seeded, then restored
            np.random.set_state(state)
        S1[k], ST[k] = res["S1"], res["ST"]  # SALib's S1_conf/ST_conf are not reported

    ds = base_dataset(design, [c.name for c in cleaned])
    dims = ("output", "parameter")
    for index, value, order in (("S1", S1, "first"), ("ST", ST, "total")):
        put(ds, index, dims, value, INDEX, f"{order}-order index (eFAST, Saltelli 1999)")
        put(ds, f"{index}_conf", dims, np.full_like(value, np.nan), INDEX,
            "no interval (NaN): see the attribute comment", comment=NO_INTERVAL)
    ds.attrs["interval"] = NO_INTERVAL
    put(ds, "n_effective", ("output",), np.full(len(cleaned), design.n, dtype=np.int64), INDEX,
        "points per search curve used")
    put(ds, "n_failed", ("output",), np.array([c.n_failed for c in cleaned]), INDEX, "failed samples (rows)")
    add_failure_dependence(ds, design, {c.name: c.failed for c in cleaned}, on_failure)
    return ds
