"""Dependent inputs: the Gaussian copula ([dependence]) and the Shapley effects.

* sampling: the copula design against OpenTURNS' NormalCopula over the same marginals
  (normal-score correlation, marginals by KS tests, a joint functional by a two-sample KS
  test);
* study files: every bad [dependence] reported at its key path; Sobol', Morris, FAST and
  PCE refuse dependent inputs and name the alternative;
* Shapley effects against the closed form of a linear model of correlated Gaussian inputs
  (Owen & Prieur 2017: :math:`c(u) = b^T \\Sigma_{\\cdot u} \\Sigma_{uu}^{-1} \\Sigma_{u \\cdot} b`),
  computed here by enumerating the subsets, within the estimator's interval; they sum to 1.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import stats

import workbench
from workbench.methods import ParameterSpec, Problem, get_method
from workbench.methods.distributions import Dependence
from workbench.study import parse_study

from helpers import study_issues, y_study

R3 = ((1.0, 0.6, -0.3), (0.6, 1.0, 0.2), (-0.3, 0.2, 1.0))


def _problem(r=R3):
    specs = (ParameterSpec("a", "lognormal", {"mu": 0.0, "sigma": 0.5}),
             ParameterSpec("b", "uniform", {"low": 1.0, "high": 3.0}),
             ParameterSpec("c", "normal", {"mean": 2.0, "std": 0.5}),
             ParameterSpec("free", "uniform", {"low": 0.0, "high": 1.0}))
    return Problem(specs, Dependence(("a", "b", "c"), r))


def _openturns_sample(n, seed):
    ot = pytest.importorskip("openturns")
    ot.RandomGenerator.SetSeed(seed)
    marginals = [ot.LogNormal(0.0, 0.5, 0.0), ot.Uniform(1.0, 3.0), ot.Normal(2.0, 0.5)]
    copula = ot.NormalCopula(ot.CorrelationMatrix(3, [v for row in R3 for v in row]))
    return np.asarray(ot.JointDistribution(marginals, copula).getSample(n))


def _scores(x):
    """Normal scores Phi^-1(F_j(x_j)) of the three dependent columns."""
    return np.column_stack([stats.norm.ppf(stats.lognorm.cdf(x[:, 0], 0.5)),
                            stats.norm.ppf(stats.uniform.cdf(x[:, 1], 1.0, 2.0)),
                            (x[:, 2] - 2.0) / 0.5])


def test_copula_sampling_matches_openturns_normal_copula():
    n = 1 << 14
    design = get_method("montecarlo").sample(_problem(), n, seed=5)
    x = design.values
    ours, theirs = _scores(x[:, :3]), _scores(_openturns_sample(n, 5))
    # the normal scores have the copula's correlation (both samplers, to sampling noise)
    tol = 4.0 / math.sqrt(n)
    assert np.allclose(np.corrcoef(ours.T), R3, atol=tol)
    assert np.allclose(np.corrcoef(theirs.T), R3, atol=tol)
    # marginals preserved (KS against the exact CDF) and equal in law to OpenTURNS'
    for j, cdf in enumerate((stats.lognorm(0.5).cdf, stats.uniform(1.0, 2.0).cdf,
                             stats.norm(2.0, 0.5).cdf)):
        assert stats.kstest(x[:, j], cdf).pvalue > 1e-3
    # the joint law, through functionals that depend on the dependence
    ot_x = _openturns_sample(n, 11)
    for f in (lambda v: v[:, 0] * v[:, 1], lambda v: v[:, 1] - v[:, 2], lambda v: v[:, 0] + v[:, 2]):
        assert stats.ks_2samp(f(x), f(ot_x)).pvalue > 1e-3
    # an input outside the copula stays independent and uniform
    assert abs(np.corrcoef(x[:, 3], ours[:, 0])[0, 1]) < tol
    assert stats.kstest(x[:, 3], "uniform").pvalue > 1e-3


def test_transform_is_chaospy_nataf_pointwise():
    # the same map as chaospy's Nataf copula (L Phi^-1(u), then the marginals), row by row
    import chaospy

    pb = _problem()
    u = np.random.default_rng(8).random((500, 4))
    marg = chaospy.J(chaospy.LogNormal(0.0, 0.5), chaospy.Uniform(1.0, 3.0),
                     chaospy.Normal(2.0, 0.5))
    ref = chaospy.Nataf(marg, np.array(R3)).inv(u[:, :3].T).T
    np.testing.assert_allclose(pb.transform(u)[:, :3], ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(pb.transform(u)[:, 3], u[:, 3])


def test_copula_design_is_deterministic_and_chunking_free():
    pb = _problem()
    d1 = get_method("montecarlo").sample(pb, 4096, seed=2)
    d2 = get_method("montecarlo").sample(pb, 4096, seed=2)
    whole = d1.values
    assert np.array_equal(whole, d2.values)
    assert np.array_equal(whole, np.vstack([d1.value_rows(0, 1000), d1.value_rows(1000, 4096)]))


PI = (-3.14159, 3.14159)


def _study(method="montecarlo", samples=256, names='["x1", "x3"]',
           matrix="[[1, 0.5], [0.5, 1]]"):
    return y_study(method, samples, 'name = "ishigami"', x1=PI, x2=PI, x3=PI) + (
        f'[dependence]\ncopula = "gaussian"\nparameters = {names}\ncorrelation = {matrix}\n')


@pytest.mark.parametrize("names, matrix, path, words", [
    ('["x1", "x3"]', "[[1, 0.5], [0.4, 1]]", "dependence.correlation[1][0]", "symmetric"),
    ('["x1", "x3"]', "[[1, 1.5], [1.5, 1]]", "dependence.correlation[0][1]", "[-1, 1]"),
    ('["x1", "x3"]', "[[0.9, 0.5], [0.5, 1]]", "dependence.correlation[0][0]", "diagonal"),
    ('["x1", "x3"]', '[[1, "a"], ["a", 1]]', "dependence.correlation[0][1]", "finite number"),
    ('["x1", "x3"]', "[[1, 0.5, 0], [0.5, 1, 0], [0, 0, 1]]", "dependence.correlation", "3 x 3"),
    ('["x1", "x3"]', "[[1, 0.5], [0.5]]", "dependence.correlation[1]", "list of 2"),
    ('["x1", "x2", "x3"]', "[[1, 0.9, -0.9], [0.9, 1, 0.9], [-0.9, 0.9, 1]]",
     "dependence.correlation", "positive definite"),
    ('["x1", "x4"]', "[[1, 0.5], [0.5, 1]]", "dependence.parameters[1]", "not an uncertain input"),
    ('["x1", "x1"]', "[[1, 0.5], [0.5, 1]]", "dependence.parameters[1]", "twice"),
    ('["x1"]', "[[1]]", "dependence.parameters", "empty"),
])
def test_bad_dependence_reported_at_its_key_path(names, matrix, path, words):
    issues = study_issues(_study(names=names, matrix=matrix))
    assert path in issues, issues
    assert words in issues[path] if words != "empty" else issues[path]


def test_unknown_copula_is_refused():
    issues = study_issues(_study().replace('copula = "gaussian"', 'copula = "clayton"'))
    assert "'clayton' is not one of 'gaussian'" in issues["dependence.copula"]


@pytest.mark.parametrize("method, samples", [("sobol", 256), ("morris", 10), ("fast", 256),
                                             ("pce", 64)])
def test_methods_that_assume_independence_refuse_and_name_the_alternative(method, samples):
    issues = study_issues(_study(method=method, samples=samples))
    message = issues["dependence"]
    assert f"{method} assumes independent inputs" in message
    assert 'method = "shapley"' in message and '"montecarlo"' in message
    # the samplers refuse it from Python too
    with pytest.raises(ValueError, match="shapley"):
        get_method(method).sample(_problem(), samples, seed=0)


def test_dependence_enters_the_hash_and_the_design():
    with_dep = parse_study(_study())
    without = parse_study(_study().split("[dependence]")[0])
    assert with_dep.hash() != without.hash()
    x = with_dep.design().values
    scores = stats.norm.ppf((x[:, [0, 2]] + 3.14159) / (2 * 3.14159))
    assert abs(np.corrcoef(scores.T)[0, 1] - 0.5) < 0.1
    assert abs(np.corrcoef(without.design().values[:, [0, 2]].T)[0, 1]) < 0.15


def test_montecarlo_study_with_dependence_runs_and_archives_the_copula():
    ds = workbench.run_study(parse_study(_study(samples=512)))
    assert ds.attrs["design_copula_parameters"] == "x1,x3"
    assert np.allclose(ds.attrs["design_copula_correlation"], [1, 0.5, 0.5, 1])
    assert np.isfinite(float(ds["mean"].sel(output="y")))


# ---- Shapley effects -------------------------------------------------------------------

def analytic_shapley(b, cov):
    """Shapley effects of y = b.x, x ~ N(mu, cov): closed-set cost c(u) = Var E[y | x_u]."""
    d = len(b)
    var = b @ cov @ b

    def cost(u):
        if not u:
            return 0.0
        s = cov[:, list(u)]
        return float((b @ s) @ np.linalg.solve(cov[np.ix_(u, u)], s.T @ b))

    sh = np.zeros(d)
    for i in range(d):
        others = [j for j in range(d) if j != i]
        for k in range(d):
            weight = math.factorial(k) * math.factorial(d - k - 1) / math.factorial(d)
            for u in itertools.combinations(others, k):
                sh[i] += weight * (cost(u + (i,)) - cost(u))
    return sh / var


@pytest.mark.parametrize("rho", [0.0, 0.6, -0.8])
def test_shapley_effects_of_a_gaussian_linear_model(rho):
    b = np.array([1.0, 1.0, 1.0, 0.5])
    sd = np.array([1.0, 1.0, 2.0, 1.0])
    r = np.eye(4)
    r[1, 2] = r[2, 1] = rho
    r[0, 3] = r[3, 0] = 0.3
    cov = np.diag(sd) @ r @ np.diag(sd)
    specs = tuple(ParameterSpec(f"x{i}", "normal", {"mean": 1.0, "std": s})
                  for i, s in enumerate(sd))
    pb = Problem(specs, Dependence(("x0", "x1", "x2", "x3"), tuple(map(tuple, r))))
    shapley = get_method("shapley")
    design = shapley.sample(pb, 8000, seed=7)
    assert design.n_samples == shapley.n_evaluations(4, 8000) == 8000 * 5
    res = shapley.analyse(design, {"y": design.values @ b})
    est = res["shapley"].sel(output="y").values
    conf = res["shapley_conf"].sel(output="y").values
    exact = analytic_shapley(b, cov)
    assert np.all(np.abs(est - exact) <= 1.5 * conf + 1e-3), (est, exact, conf)
    assert est.sum() == pytest.approx(1.0, abs=1e-12)
    assert res["shapley_variance"].sel(output="y").values.sum() == pytest.approx(
        float(np.var(design.values @ b)), rel=0.05)


def test_shapley_without_dependence_is_goda_on_independent_inputs():
    # Ishigami (independent): the Shapley effect is the first-order index plus shares of
    # the interactions; x1-x3 interact only with each other: Sh = (V1 + V13/2, V2, V13/2) / V
    from workbench.models.analytic import ishigami, ishigami_problem
    a, b = 7.0, 0.1
    v1 = 0.5 * (1 + b * math.pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * math.pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    exact = np.array([v1 + v13 / 2, v2, v13 / 2]) / v
    shapley = get_method("shapley")
    design = shapley.sample(ishigami_problem(), 20000, seed=3)
    res = shapley.analyse(design, {"y": ishigami(**design.inputs())})
    est = res["shapley"].sel(output="y").values
    conf = res["shapley_conf"].sel(output="y").values
    assert np.all(np.abs(est - exact) <= 1.5 * conf + 1e-3), (est, exact, conf)


def test_shapley_study_runs_with_show_table():
    from workbench.report.tables import render_text, sections

    ds = workbench.run_study(parse_study(_study(method="shapley", samples=200)))
    assert ds["shapley"].dims == ("output", "parameter")
    assert float(ds["shapley"].sum()) == pytest.approx(1.0)
    text = render_text(sections(ds))
    assert "Shapley effects" in text and "x1, x3 dependent (Gaussian copula)" in text
    from workbench.report import figures as plots

    fig = dict(plots.applicable(ds))["shapley_effects"](ds)
    heights = [bar.get_height() for bar in fig.axes[0].patches]
    np.testing.assert_allclose(heights, ds["shapley"].sel(output="y").values)


@pytest.mark.parametrize("rho", [-0.5, 0.7])
def test_form_takes_the_copula_linear_limit_state_exact(rho):
    # y = x0 + x1 with x ~ N(0, [[1, rho], [rho, 1]]): P(y >= t) = Phi(-t / sqrt(2 + 2 rho))
    from workbench.methods.reliability import Event, form

    pb = Problem((ParameterSpec("x0", "normal", {"mean": 0.0, "std": 1.0}),
                  ParameterSpec("x1", "normal", {"mean": 0.0, "std": 1.0})),
                 Dependence(("x0", "x1"), ((1.0, rho), (rho, 1.0))))
    t = 4.0
    res = form(lambda x: x.sum(axis=1), pb, Event("y", t, ">="))
    exact = stats.norm.sf(t / math.sqrt(2 + 2 * rho))
    assert res.probability == pytest.approx(exact, rel=1e-6)


def test_form_study_with_dependence_and_refused_choice():
    # y = x0 + x1, x ~ N(0, [[1, rho], [rho, 1]]) through a study file: P = Phi(-t / sqrt(2 + 2 rho))
    import textwrap

    name = "correlated-sum-test"
    workbench.register_model(name, lambda x0, x1: {"y": x0 + x1},
                             inputs={"x0": (-math.inf, math.inf), "x1": (-math.inf, math.inf)},
                             outputs=["y"])
    try:
        text = textwrap.dedent(f"""\
            [study]
            name = "corr-form"
            method = "form"
            outputs = ["y"]
            [model]
            name = "{name}"
            [parameters.x0]
            distribution = "normal"
            mean = 0.0
            std = 1.0
            [parameters.x1]
            distribution = "normal"
            mean = 0.0
            std = 1.0
            [dependence]
            copula = "gaussian"
            parameters = ["x0", "x1"]
            correlation = [[1.0, 0.5], [0.5, 1.0]]
            [event]
            output = "y"
            threshold = 4.0
            direction = ">="
            """)
        ds = workbench.run_study(parse_study(text))
        exact = stats.norm.sf(4.0 / math.sqrt(3.0))
        assert float(ds["probability"].squeeze()) == pytest.approx(exact, rel=1e-6)
    finally:
        workbench.models.unregister_model(name)
    choice = textwrap.dedent("""\
        [study]
        name = "choice-form"
        method = "form"
        outputs = ["sustainable_mach"]
        [parameters.atmosphere]
        distribution = "choice"
        values = ["tropical", "us76"]
        [parameters.drag_coefficient]
        distribution = "uniform"
        low = 0.05
        high = 0.3
        [event]
        output = "sustainable_mach"
        threshold = 5.0
        direction = ">="
        """)
    message = study_issues(choice)["parameters.atmosphere"]
    assert "form cannot take the categorical input(s) atmosphere" in message
