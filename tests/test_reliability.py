"""Verification of :mod:`workbench.methods.reliability` (FORM, SORM, subset simulation,
importance sampling on OpenTURNS). Every test names its independent reference.

The slow coverage studies (many seeds) are in ``benchmarks/bench_reliability.py``.
"""

from __future__ import annotations

import math

import chaospy
import numpy as np
import pytest
from scipy import integrate, special, stats

from workbench.methods.distributions import ParameterSpec, Problem, make_distribution
from workbench.methods.reliability import (
    Event,
    FailedEvaluationError,
    ReliabilityResult,
    form,
    importance_sampling,
    joint_distribution,
    sorm,
    subset,
    to_openturns,
)

# ---------------------------------------------------------------- shared problems

# Linear limit state of independent normals X_i ~ N(m_i, s_i):
#   Y = sum_i a_i (X_i - m_i) / s_i,  event Y >= beta |a|   =>  P = Phi(-beta) exactly,
#   u* = beta a / |a|,  x* = m + s u*,  importance factors a_i^2 / |a|^2.
A = np.array([1.0, 2.0, -0.5, 3.0])
M = np.array([10.0, -1.0, 0.0, 2.0])
S = np.array([2.0, 0.5, 1.0, 0.1])
BETA = 4.0


def family(name, **params):
    """The workbench distribution family ``name`` with ``params`` (a reliability marginal)."""
    return ParameterSpec("x", name, params).family


def linear_marginals():
    return [(f"x{i}", family("normal", mean=M[i], std=S[i])) for i in range(len(A))]


def linear_model(x):
    return ((x - M) / S) @ A


LINEAR_EVENT = Event("y", BETA * float(np.linalg.norm(A)), ">=")
U_STAR = BETA * A / np.linalg.norm(A)


def standard_normals(d):
    return [(f"u{i}", family("normal", mean=0.0, std=1.0)) for i in range(d)]


# ---------------------------------------------------------------- FORM


@pytest.mark.parametrize("solver", ["AbdoRackwitz", "Cobyla"])
def test_form_linear_normal_is_exact(solver):
    """Reference: P = Phi(-beta) (scipy), u* = beta a/|a|, alpha_i^2 = a_i^2/|a|^2, analytic.
    Measured: relative error 2e-15 (AbdoRackwitz, 14 evaluations), 2e-7 (Cobyla, ~200)."""
    res = form(linear_model, linear_marginals(), LINEAR_EVENT, solver=solver)
    exact = stats.norm.sf(BETA)
    assert isinstance(res, ReliabilityResult) and res.converged, res.message
    assert res.probability == pytest.approx(exact, rel=1e-6)
    assert res.reliability_index == pytest.approx(BETA, rel=1e-7)
    assert res.log10_probability == pytest.approx(math.log10(exact), rel=1e-7)
    np.testing.assert_allclose(res.design_point_standard, U_STAR, atol=1e-5)
    np.testing.assert_allclose(res.design_point_physical, M + S * U_STAR, atol=1e-5 * S.max())
    np.testing.assert_allclose(res.importance_factors, A**2 / np.sum(A**2), atol=1e-6)
    assert res.importance_factors.sum() == pytest.approx(1.0, abs=1e-12)
    assert math.isnan(res.probability_low) and math.isnan(res.probability_high)
    assert res.evaluations > 0 and res.failed_evaluations == 0


def test_form_lower_tail_and_origin_in_event():
    """Reference: P(Y <= -beta|a|) = Phi(-beta); P(Y >= -beta|a|) = 1 - Phi(-beta) (the
    origin of standard space lies in the event), scipy."""
    below = form(linear_model, linear_marginals(), Event("y", -LINEAR_EVENT.threshold, "<="))
    assert below.probability == pytest.approx(stats.norm.sf(BETA), rel=1e-6)
    np.testing.assert_allclose(below.design_point_standard, -U_STAR, atol=1e-5)
    above = form(linear_model, linear_marginals(), Event("y", -LINEAR_EVENT.threshold, ">"))
    assert above.probability == pytest.approx(stats.norm.cdf(BETA), rel=1e-9)
    assert above.reliability_index == pytest.approx(-BETA, rel=1e-7)


def test_form_far_tail_does_not_underflow():
    """Reference: log10 Phi(-50) = log_ndtr(-50)/ln 10 (scipy); Phi(-50) ~ 1e-545 underflows."""
    res = form(lambda x: x.sum(axis=1) / math.sqrt(2), standard_normals(2), Event("y", 50.0, ">="))
    assert res.probability == 0.0
    assert res.log10_probability == pytest.approx(special.log_ndtr(-50.0) / math.log(10), rel=1e-9)
    assert res.reliability_index == pytest.approx(50.0, rel=1e-9)


def test_model_is_called_in_blocks():
    """Reference: the call shapes themselves. A FORM gradient is one block of 2d points, the
    check of a design point one block of 2 d^2 + 1; a subset-simulation Markov step one block
    of p0 N points (the number of chains)."""
    sizes = []

    def model(x):
        sizes.append(len(x))
        return linear_model(x)

    res = form(model, linear_marginals(), LINEAR_EVENT)
    d = len(A)
    assert 2 * d in sizes and set(sizes) <= {1, 2 * d, 2 * d * d + 1}
    assert sum(sizes) == res.evaluations
    sizes.clear()
    res = subset(model, linear_marginals(), Event("y", 2.0 * np.linalg.norm(A), ">="),
                 n_per_level=1000, seed=1)
    assert set(sizes) == {100} and sum(sizes) == res.evaluations


# ---------------------------------------------------------------- SORM


def test_sorm_parabolic_limit_state():
    """Parabolic limit state in standard space, g = beta - u1 + kappa/2 sum_{i>1} u_i^2
    (d = 4, beta = 3, kappa = 0.2; event g <= 0).

    References: (1) Breitung's formula Phi(-beta) (1 + beta kappa)^-(d-1)/2 = 6.6699e-4 with
    the exact curvatures, which OpenTURNS' SORM must reproduce from its finite-difference
    Hessian (tolerance 1e-6 relative; measured 1e-11); (2) the exact probability
    E[Phi(-(beta + kappa/2 Q))], Q ~ chi2(d - 1), by scipy quadrature = 6.1775e-4: Breitung is
    asymptotic (measured +8.0 %, tolerance 10 %), Tvedt's formula closer (measured -0.5 %,
    tolerance 1 %)."""
    d, beta, kappa = 4, 3.0, 0.2

    def g(x):
        return beta - x[:, 0] + 0.5 * kappa * np.sum(x[:, 1:] ** 2, axis=1)

    res = sorm(g, standard_normals(d), Event("g", 0.0, "<="))
    breitung = stats.norm.sf(beta) * (1 + beta * kappa) ** (-(d - 1) / 2)
    exact = integrate.quad(lambda q: stats.norm.sf(beta + 0.5 * kappa * q) * stats.chi2.pdf(q, d - 1),
                           0, np.inf, epsabs=0, epsrel=1e-12, limit=200)[0]
    assert res.converged, res.message
    assert res.probability == pytest.approx(breitung, rel=1e-6)
    np.testing.assert_allclose(np.sort(res.details["curvatures"]), [0, kappa, kappa, kappa], atol=1e-6)
    np.testing.assert_allclose(res.design_point_standard, [beta, 0, 0, 0], atol=1e-6)
    assert res.probability == pytest.approx(exact, rel=0.10)
    assert res.details["probability_tvedt"] == pytest.approx(exact, rel=0.01)
    assert res.details["probability_form"] == pytest.approx(stats.norm.sf(beta), rel=1e-6)
    tvedt = sorm(g, standard_normals(d), Event("g", 0.0, "<="), formula="tvedt")
    assert tvedt.probability == res.details["probability_tvedt"]
    assert tvedt.reliability_index == pytest.approx(-stats.norm.ppf(tvedt.probability), rel=1e-12)


# ---------------------------------------------------------------- subset simulation


def _crude_mc_sum_lognormal(t, n=10**7, chunk=10**6, seed=12345):
    """Crude Monte Carlo of P(exp(0.5 Z1) + exp(0.5 Z2) + exp(0.5 Z3) >= t), vectorised numpy."""
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(n // chunk):
        hits += int(np.count_nonzero(np.exp(0.5 * rng.standard_normal((chunk, 3))).sum(axis=1) >= t))
    p = hits / n
    half = 1.959963984540054 * math.sqrt(p * (1 - p) / n)
    return p, p - half, p + half


def test_subset_against_crude_monte_carlo_1e4():
    """Reference: crude Monte Carlo with 1e7 samples (numpy, seed 12345) of
    P(X1 + X2 + X3 >= 10.2), X_i lognormal(0, 0.5): measured 1.092e-4 +- 6 %. Subset simulation
    (N = 4000 per level, p0 = 0.1) must contain it in its own 95 % interval."""
    t = 10.2
    p_mc, lo_mc, hi_mc = _crude_mc_sum_lognormal(t)
    marg = [(f"x{i}", family("lognormal", mu=0.0, sigma=0.5)) for i in range(3)]
    res = subset(lambda x: x.sum(axis=1), marg, Event("y", t, ">="), n_per_level=4000, seed=3)
    assert res.converged, res.message
    assert res.probability_low <= p_mc <= res.probability_high, (res.summary(), p_mc)
    assert 5e-5 < p_mc < 2e-4
    # The levels: decreasing toward the threshold, conditional probabilities p0 until the last.
    assert res.level_thresholds[-1] == t and np.all(np.diff(res.level_thresholds) > 0)
    np.testing.assert_allclose(res.level_conditional_probabilities[:-1], 0.1, rtol=1e-3)
    assert np.prod(res.level_conditional_probabilities) == pytest.approx(res.probability, rel=1e-12)
    assert res.evaluations == 4000 * len(res.level_thresholds)
    assert res.importance_factors.sum() == pytest.approx(1.0)
    assert np.all(res.design_point_physical > 0) and res.design_point_physical.sum() >= t


def test_subset_rare_chi_square_1e8():
    """Reference: P(sum_{i<4} U_i^2 >= chi2.isf(1e-8, 4)) = 1e-8 exactly (chi-square tail,
    scipy). Subset simulation must contain it in its 95 % interval with < 1e5 evaluations
    (measured: 8 levels, 32000 evaluations)."""
    d = 4
    t = stats.chi2.isf(1e-8, d)
    res = subset(lambda x: np.sum(x**2, axis=1), standard_normals(d), Event("q", t, ">="),
                 n_per_level=4000, seed=11)
    assert res.converged, res.message
    assert res.evaluations < 10**5
    assert res.probability_low <= 1e-8 <= res.probability_high, res.summary()
    assert 0.05 < res.coefficient_of_variation < 0.6


def test_subset_budget_stops_with_an_upper_bound():
    """Reference: the level structure: with a budget of 3 levels a P ~ 1e-8 event is not
    reached; the result says so and its probability is P(F_3) >= P."""
    t = stats.chi2.isf(1e-8, 4)
    res = subset(lambda x: np.sum(x**2, axis=1), standard_normals(4), Event("q", t, ">="),
                 n_per_level=1000, seed=1, max_evaluations=3000)
    assert not res.converged and "max_evaluations" in res.message
    assert res.evaluations <= 3000
    assert res.probability >= 1e-8 and res.level_thresholds[-1] < t


def test_subset_on_a_constant_output_stops_with_a_clear_error():
    """Reference: a constant output far below the threshold (as every failed evaluation
    counted "outside" is) has no intermediate level, and OpenTURNS 1.27 would loop for ever:
    the run stops one level beyond its budget and says why."""
    with pytest.raises(ValueError, match="levels stopped moving.*hardly varies"):
        subset(lambda x: np.full(len(x), -3e6), standard_normals(2), Event("q", 3.0, ">="),
               n_per_level=200, seed=1, max_evaluations=600)


# ---------------------------------------------------------------- importance sampling


def test_importance_sampling_around_form_design_point():
    """Reference: P = Phi(-beta) of the linear limit state (scipy). Importance sampling with
    N(u*, I) around FORM's design point: 2000 points, interval within +-15 % and containing
    the exact value (measured 3.00e-5 in [2.71e-5, 3.30e-5])."""
    f = form(linear_model, linear_marginals(), LINEAR_EVENT)
    res = importance_sampling(linear_model, linear_marginals(), LINEAR_EVENT, design_point=f,
                              n=2000, seed=5)
    exact = stats.norm.sf(BETA)
    assert res.probability_low <= exact <= res.probability_high, res.summary()
    assert res.probability_high - res.probability_low < 0.3 * exact
    assert res.evaluations == 2000
    np.testing.assert_allclose(res.design_point_standard, U_STAR, atol=1e-5)


def test_importance_sampling_corrects_sorm_curvature():
    """Reference: the exact parabolic probability (scipy quadrature, as in the SORM test);
    importance sampling around the design point reproduces it within its interval where FORM
    is 2.2 times too large."""
    d, beta, kappa = 4, 3.0, 0.2

    def g(x):
        return beta - x[:, 0] + 0.5 * kappa * np.sum(x[:, 1:] ** 2, axis=1)

    exact = integrate.quad(lambda q: stats.norm.sf(beta + 0.5 * kappa * q) * stats.chi2.pdf(q, d - 1),
                           0, np.inf, epsabs=0, epsrel=1e-12, limit=200)[0]
    res = importance_sampling(g, standard_normals(d), Event("g", 0.0, "<="),
                              design_point=[beta, 0, 0, 0], n=4000, seed=2)
    assert res.probability_low <= exact <= res.probability_high, res.summary()


# ---------------------------------------------------------------- marginals


SPECS = [
    ParameterSpec("a", "uniform", {"low": -1.0, "high": 3.0}),
    ParameterSpec("b", "loguniform", {"low": 0.01, "high": 10.0}),
    ParameterSpec("c", "normal", {"mean": 2.0, "std": 0.5}),
    ParameterSpec("d", "truncnormal", {"mean": 0.3, "std": 0.2, "low": 0.1, "high": 0.9}),
    ParameterSpec("e", "lognormal", {"mu": math.log(0.3), "sigma": 0.3}),
    ParameterSpec("f", "triangular", {"low": 0.0, "mode": 0.2, "high": 1.0}),
    ParameterSpec("g", "beta", {"alpha": 2.5, "beta": 1.5, "low": 1.0, "high": 4.0}),
]
P_GRID = np.array([1e-10, 1e-6, 1e-3, 0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99, 0.999, 1 - 1e-6, 1 - 1e-10])


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.distribution)
def test_marginal_conversion_preserves_cdf_and_quantiles(spec):
    """Reference: chaospy's own CDF and inverse CDF of the workbench's marginal
    (make_distribution). CDFs equal to 1e-12 at 13 probabilities from 1e-10 to 1 - 1e-10
    (measured <= 4e-16); quantiles to 1e-12 relative for p <= 0.999 (measured <= 2e-15).
    Above 0.999 OpenTURNS' normal/lognormal quantile (not chaospy/scipy's) loses digits near
    p = 1 (1e-11 at 1 - 1e-6, 3e-9 at 1 - 1e-10), so the upper tail is checked by the CDF."""
    cd = make_distribution(spec)
    for od in (spec.family.openturns(), to_openturns(spec)):
        x = np.asarray(cd.inv(P_GRID), dtype=float)
        cdf_ot = np.array(od.computeCDF(x.reshape(-1, 1))).ravel()
        np.testing.assert_allclose(cdf_ot, np.asarray(cd.cdf(x)), rtol=0, atol=1e-12)
        body = P_GRID <= 0.999
        q_ot = np.array(od.computeQuantile(P_GRID[body])).ravel()
        np.testing.assert_allclose(q_ot, x[body], rtol=1e-12, atol=1e-300)


def test_problem_and_pairs_give_the_same_joint_distribution():
    """Reference: the workbench Problem's own marginals (same specs, two routes)."""
    pb = Problem(tuple(SPECS))
    j1 = joint_distribution(pb)
    j2 = joint_distribution(list(zip(pb.names, pb.families)))
    assert list(j1.getDescription()) == list(pb.names)
    pts = np.array(pb.transform(np.full((1, len(SPECS)), 0.3)))
    assert j1.computePDF(pts[0].tolist()) == pytest.approx(j2.computePDF(pts[0].tolist()), rel=1e-12)
    # Standard space: u_i = Phi^-1(F_i(x_i)) = Phi^-1(0.3) for every input.
    u = np.array(j1.getIsoProbabilisticTransformation()(pts[0].tolist()))
    np.testing.assert_allclose(u, stats.norm.ppf(0.3), atol=1e-9)


def test_unsupported_marginal_names_the_families():
    """A chaospy distribution is refused (its parameters are not public): the message
    names the families and OpenTURNS."""
    with pytest.raises(ValueError, match=r"marginals\[0\].*workbench distribution family.*"
                                         r"normal.*OpenTURNS"):
        form(linear_model, [("x", chaospy.Exponential(1.0))], LINEAR_EVENT)


# ---------------------------------------------------------------- determinism, validation


def test_same_seed_same_numbers():
    """Reference: the run itself, repeated (OpenTURNS' global generator seeded per call)."""
    args = (lambda x: np.sum(x**2, axis=1), standard_normals(3), Event("q", 20.0, ">="))
    r1 = subset(*args, n_per_level=1000, seed=7)
    r2 = subset(*args, n_per_level=1000, seed=7)
    r3 = subset(*args, n_per_level=1000, seed=8)
    assert r1.probability == r2.probability and r1.evaluations == r2.evaluations
    np.testing.assert_array_equal(r1.level_thresholds, r2.level_thresholds)
    assert r3.probability != r1.probability
    i1 = importance_sampling(*args, design_point=[20**0.5, 0, 0], n=500, seed=3)
    i2 = importance_sampling(*args, design_point=[20**0.5, 0, 0], n=500, seed=3)
    assert i1.probability == i2.probability


@pytest.mark.parametrize("make, match", [
    (lambda: Event("y", 1.0, "=>"), "direction"),
    (lambda: Event("y", math.nan, ">="), "threshold"),
    (lambda: Event("y", math.inf, ">="), "threshold"),
    (lambda: Event("", 1.0, ">="), "output"),
    (lambda: form(linear_model, [], LINEAR_EVENT), "marginals"),
    (lambda: form(lambda x: x, linear_marginals(), LINEAR_EVENT), "model"),
    (lambda: form(lambda x: x[:5, 0], linear_marginals(), LINEAR_EVENT), "model"),
    (lambda: form(linear_model, linear_marginals(), LINEAR_EVENT, solver="newton"), "solver"),
    (lambda: form(linear_model, linear_marginals(), LINEAR_EVENT, start=[0.0]), "start"),
    (lambda: form(linear_model, linear_marginals(), "y >= 3"), "event"),
    (lambda: form(linear_model, [("x", family("normal", mean=0.0, std=1.0)),
                                 ("x", family("normal", mean=0.0, std=1.0))], LINEAR_EVENT),
     "duplicate"),
    (lambda: subset(linear_model, linear_marginals(), LINEAR_EVENT, n_per_level=1005), "n_per_level"),
    (lambda: subset(linear_model, linear_marginals(), LINEAR_EVENT, conditional_probability=0.9),
     "conditional_probability"),
    (lambda: subset(linear_model, linear_marginals(), LINEAR_EVENT, seed=-1), "seed"),
    (lambda: importance_sampling(linear_model, linear_marginals(), LINEAR_EVENT,
                                 design_point=[1.0, 2.0]), "design_point"),
    (lambda: sorm(linear_model, linear_marginals(), LINEAR_EVENT, formula="laplace"), "formula"),
    (lambda: form(linear_model, linear_marginals(), LINEAR_EVENT, on_failure="ignore"), "on_failure"),
])
def test_bad_inputs_raise_value_error_naming_the_argument(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_failed_evaluations():
    """NaN = failed evaluation: raised by default, counted as outside the event on request;
    a design point whose evaluation fails is refused."""
    def holes(x):  # NaN on a slab far from the design point
        y = linear_model(x)
        return np.where(np.abs(x[:, 2]) > 2.5, np.nan, y)

    ev = Event("y", 2.0 * np.linalg.norm(A), ">=")
    with pytest.raises(FailedEvaluationError, match="on_failure='outside'"):
        subset(holes, linear_marginals(), ev, n_per_level=1000, seed=1)
    res = subset(holes, linear_marginals(), ev, n_per_level=1000, seed=1, on_failure="outside")
    assert res.failed_evaluations > 0 and "failed evaluation" in res.message

    def no_design_point(x):  # the model fails everywhere near its limit state
        y = linear_model(x)
        return np.where(y > 0.99 * LINEAR_EVENT.threshold, np.nan, y)

    # FORM refuses: no design point where the model fails (FailedEvaluationError is a
    # RuntimeError; here the solver cannot reach the limit state at all).
    with pytest.raises(RuntimeError, match="design point|limit state"):
        form(no_design_point, linear_marginals(), LINEAR_EVENT, on_failure="outside")
    with pytest.raises(FailedEvaluationError, match="starting point"):
        form(lambda x: np.full(len(x), np.nan), linear_marginals(), LINEAR_EVENT,
             on_failure="outside")


# ---------------------------------------------------------------- the real HAOR model

HAOR_NAMES = ("drag_coefficient", "efficiency", "ozone_scale")
HAOR_MU, HAOR_SIGMA = math.log(0.3), 0.3


def haor_model(x):
    import workbench

    ds = workbench.evaluate(["required_ozone_scale"], on_invalid="flag",
                            **{n: x[:, i] for i, n in enumerate(HAOR_NAMES)})
    return ds["required_ozone_scale"].values


def haor_reference_log10(n_grid=40, iterations=45, sigma=HAOR_SIGMA):
    """Independent reference for P(required_ozone_scale <= 1) by conditional quadrature.

    required_ozone_scale increases with drag_coefficient, so for every (efficiency, ozone)
    the event is drag_coefficient <= c*(efficiency, ozone_scale), found by bisection in
    ln c, and P = E[F_CD(c*)] over the two uniforms, integrated by the trapezoid rule on a
    grid refined geometrically toward their upper bounds (where the integrand lives), in
    logarithms (P underflows a double)."""
    t = np.concatenate([[0.0], np.geomspace(1e-5, 1.0, n_grid)])
    e, o = np.meshgrid(0.95 - 0.45 * t, 1.41 - 0.67 * t, indexing="ij")
    e, o = e.ravel(), o.ravel()
    lo, hi = np.full(e.size, math.log(1e-12)), np.full(e.size, math.log(0.3))
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        inside = haor_model(np.column_stack([np.exp(mid), e, o])) <= 1.0
        lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
    log_f = special.log_ndtr((0.5 * (lo + hi) - HAOR_MU) / sigma).reshape(t.size, t.size)
    w = np.zeros(t.size)
    w[:-1] += np.diff(t) / 2
    w[1:] += np.diff(t) / 2
    return float(special.logsumexp(log_f + np.log(w)[:, None] + np.log(w)[None, :])) / math.log(10)


@pytest.mark.slow
def test_haor_required_ozone_scale_rare_event():
    """The realistic HAOR at 30 km, drag_coefficient lognormal(ln 0.3, 0.3), efficiency
    U(0.5, 0.95), ozone_scale U(0.74, 1.41); event required_ozone_scale <= 1.

    Reference: conditional quadrature over the two uniforms of the lognormal CDF at the
    critical drag coefficient (haor_reference_log10, 75 645 model evaluations): log10 P =
    -369.18. Measured: FORM -368.45 (beta 41.08, 360 evaluations; tolerance 1 decade), SORM
    Breitung -369.20 (tolerance 0.1 decade). Design point: C_D0 = 1.38e-6, efficiency 0.9445,
    ozone_scale 1.4019 (drag importance 0.994)."""
    marg = [("drag_coefficient", family("lognormal", mu=HAOR_MU, sigma=HAOR_SIGMA)),
            ("efficiency", family("uniform", low=0.5, high=0.95)),
            ("ozone_scale", family("uniform", low=0.74, high=1.41))]
    ev = Event("required_ozone_scale", 1.0, "<=")
    f = form(haor_model, marg, ev)
    s = sorm(haor_model, marg, ev)
    ref = haor_reference_log10()
    assert f.converged and s.converged, (f.message, s.message)
    assert f.log10_probability < -300 and f.probability == 0.0  # astronomically small
    assert abs(f.log10_probability - ref) < 1.0, (f.log10_probability, ref)
    assert abs(s.log10_probability - ref) < 0.1, (s.log10_probability, ref)
    x = dict(zip(HAOR_NAMES, f.design_point_physical))
    assert 1e-7 < x["drag_coefficient"] < 1e-5
    assert 0.9 < x["efficiency"] < 0.95 and 1.35 < x["ozone_scale"] < 1.41
    assert f.importance_factors[0] > 0.95
    assert haor_model(f.design_point_physical[None, :])[0] == pytest.approx(1.0, rel=1e-3)


@pytest.mark.slow
def test_haor_wide_drag_prior_subset_simulation():
    """The same HAOR event with a deliberately wide drag prior, lognormal(ln 0.3, 1.5), so
    that P ~ 1e-17 is within subset simulation's reach. Reference: the conditional quadrature
    (log10 P = -16.87). Measured: FORM -16.66, SORM -16.92, subset -17.21 [-17.65, -16.77]
    (N = 2000, 18 levels, 36 000 evaluations; samples with C_D0 > 10 leave the registry's
    range and count as outside the event). Tolerance: one decade each, 0.1 for SORM."""
    sigma = 1.5
    marg = [("drag_coefficient", family("lognormal", mu=HAOR_MU, sigma=sigma)),
            ("efficiency", family("uniform", low=0.5, high=0.95)),
            ("ozone_scale", family("uniform", low=0.74, high=1.41))]
    ev = Event("required_ozone_scale", 1.0, "<=")
    ref = haor_reference_log10(sigma=sigma)
    f = form(haor_model, marg, ev)
    s = sorm(haor_model, marg, ev)
    sub = subset(haor_model, marg, ev, n_per_level=2000, seed=1, on_failure="outside")
    assert sub.converged, sub.message
    assert abs(ref + 16.87) < 0.05
    assert abs(f.log10_probability - ref) < 1.0
    assert abs(s.log10_probability - ref) < 0.1
    assert abs(sub.log10_probability - ref) < 1.0
    assert sub.evaluations < 10**5


def test_result_as_dataset_and_docstring_examples(tmp_path):
    """Reference: the result object's own fields; the archive path (NetCDF round trip)."""
    import doctest

    import xarray as xr

    import workbench.methods.reliability as rel

    assert doctest.testmod(rel).failed == 0
    r = subset(lambda x: np.sum(x**2, axis=1), standard_normals(3), Event("q", 20.0, ">="),
               n_per_level=1000, seed=7)
    ds = r.to_dataset()
    assert float(ds.probability) == r.probability
    assert ds.design_point.dims == ("parameter",) and list(ds.parameter.values) == ["u0", "u1", "u2"]
    np.testing.assert_array_equal(ds.subset_level_threshold.values, r.level_thresholds)
    assert ds.attrs["event"] == "q >= 20"
    path = tmp_path / "r.nc"
    ds.to_netcdf(path)
    with xr.open_dataset(path) as back:
        np.testing.assert_allclose(back.importance_factor.values, r.importance_factors)
    f = form(linear_model, linear_marginals(), LINEAR_EVENT).to_dataset()
    assert np.isnan(float(f.probability_low)) and "level" not in f.dims
