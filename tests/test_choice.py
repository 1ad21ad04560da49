"""Categorical inputs (``distribution = "choice"``).

* sampling: the weights are honoured to binomial sampling noise; codes stand for the values;
* the HAOR model evaluated with a profile per row equals ``workbench.evaluate`` called with
  each row's profile, in row order;
* Sobol' on ``y = g(choice) + x`` against the analytic indices of an additive model;
* study files: errors at their key paths, and the methods without a meaning for a category
  (PCE, Morris) refuse it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import workbench
from workbench.haor import registry
from workbench.methods import ParameterSpec, Problem, get_method
from workbench.models import get_model
from workbench.study import parse_study

from helpers import study_issues

PROFILES = registry.INPUTS["atmosphere"].choices


def test_weights_are_honoured_to_sampling_noise():
    weights = [1.0, 2.0, 7.0]
    spec = ParameterSpec("atmosphere", "choice",
                         {"values": ["us76", "tropical", "subarctic-winter"], "weights": weights,
                          "levels": list(PROFILES)})
    pb = Problem((spec,))
    n = 200_000
    codes = pb.transform(np.random.default_rng(1).random((n, 1)))[:, 0]
    expected_codes = [PROFILES.index(v) for v in ("us76", "tropical", "subarctic-winter")]
    assert set(np.unique(codes)) == set(expected_codes)
    p = np.array(weights) / sum(weights)
    freq = np.array([np.mean(codes == c) for c in expected_codes])
    assert np.all(np.abs(freq - p) < 4 * np.sqrt(p * (1 - p) / n)), freq
    assert list(spec.family.decode(np.array(expected_codes, dtype=float))) == \
        ["us76", "tropical", "subarctic-winter"]


def test_codes_are_the_inverse_cdf_of_the_discrete_law():
    from scipy import stats

    values, p = [0.1, 0.2, 0.4], [0.2, 0.3, 0.5]
    spec = ParameterSpec("k", "choice", {"values": values, "weights": [2, 3, 5]})
    u = np.array([0.01, 0.19, 0.21, 0.49, 0.51, 0.99])
    x = Problem((spec,)).transform(u[:, None])[:, 0]
    np.testing.assert_array_equal(x, stats.rv_discrete(values=(values, p)).ppf(u))


def test_equal_weights_by_default_and_numeric_values_carried_as_themselves():
    spec = ParameterSpec("drag_coefficient", "choice", {"values": [0.1, 0.2, 0.4]})
    x = Problem((spec,)).transform(np.array([[0.1], [0.5], [0.9]]))[:, 0]
    assert x.tolist() == [0.1, 0.2, 0.4]


@pytest.mark.parametrize("params, words", [
    ({"values": ["a", "b"], "weights": [1.0]}, "one weight per value"),
    ({"values": ["a", "b"], "weights": [1.0, -1.0]}, "greater than 0"),
    ({"values": ["a", "a"]}, "listed twice"),
    ({"values": ["a", 1.0]}, "all strings or all numbers"),
    ({"values": ["a"]}, "at least 2"),
])
def test_bad_choice_from_python(params, words):
    with pytest.raises(ValueError, match=words):
        ParameterSpec("atmosphere", "choice", params)


@pytest.mark.slow
def test_haor_per_row_profile_equals_evaluate_per_sample():
    rng = np.random.default_rng(3)
    n = 40
    profiles = rng.choice(["tropical", "us76", "subarctic-winter", "midlatitude-summer"], n)
    drag = rng.uniform(0.05, 0.3, n)
    codes = np.array([PROFILES.index(p) for p in profiles], dtype=float)
    outputs = ("sustainable_mach", "required_ozone_scale")
    out = get_model("haor").evaluate_rows({"preset": "paper"}, ("atmosphere", "drag_coefficient"),
                                          np.column_stack([codes, drag]), outputs)
    for i in range(n):
        ref = workbench.evaluate(list(outputs), preset="paper", atmosphere=str(profiles[i]),
                                 drag_coefficient=float(drag[i]))
        for name in outputs:
            np.testing.assert_array_equal(out[name][i], ref[name].values[0])
        assert out["status"][i] == ref["status"].values[0]


def test_sobol_on_an_additive_model_of_a_category():
    g = np.array([0.0, 1.0, 3.0])
    p = np.array([0.5, 0.3, 0.2])
    pb = Problem((ParameterSpec("c", "choice", {"values": [0.0, 1.0, 2.0],
                                                "weights": p.tolist()}),
                  ParameterSpec("x", "uniform", {"low": 0.0, "high": 1.0})))
    v_c = float(p @ g**2 - (p @ g) ** 2)
    v_x = 1.0 / 12.0
    exact = np.array([v_c, v_x]) / (v_c + v_x)
    sobol = get_method("sobol")
    design = sobol.sample(pb, 4096, seed=4)
    x = design.values
    res = sobol.analyse(design, {"y": g[x[:, 0].astype(int)] + x[:, 1]})
    for index in ("S1", "ST"):
        est = res[index].sel(output="y").values
        conf = res[f"{index}_conf"].sel(output="y").values
        assert np.all(np.abs(est - exact) <= 1.5 * conf + 2e-3), (index, est, exact, conf)


_STUDY = """
[study]
name = "choice"
method = "{method}"
samples = {samples}
outputs = ["sustainable_mach"]

[model]
preset = "paper"

[parameters.atmosphere]
distribution = "choice"
values = {values}
{extra}

[parameters.drag_coefficient]
distribution = "uniform"
low = 0.05
high = 0.3
"""


def _study(method="montecarlo", samples=64, values='["tropical", "us76"]', extra=""):
    return _STUDY.format(method=method, samples=samples, values=values, extra=extra)


@pytest.mark.parametrize("values, extra, path, words", [
    ('["tropical", "mars"]', "", "parameters.atmosphere.values[1]", "'mars' is not one of"),
    ('["tropical", "us76"]', "weights = [1.0]", "parameters.atmosphere.weights",
     "one weight per value"),
    ('["tropical", "us76"]', "weights = [1.0, 0.0]", "parameters.atmosphere.weights[1]", "> 0"),
    ('["tropical", "tropical"]', "", "parameters.atmosphere.values", "listed twice"),
])
def test_bad_choice_reported_at_its_key_path(values, extra, path, words):
    issues = study_issues(_study(values=values, extra=extra))
    assert path in issues and words in issues[path], issues


def test_a_numeric_input_takes_numeric_values_only():
    text = _study().replace('low = 0.05\nhigh = 0.3', '').replace(
        '[parameters.drag_coefficient]\ndistribution = "uniform"',
        '[parameters.drag_coefficient]\ndistribution = "choice"\nvalues = ["a", "b"]')
    issues = study_issues(text)
    assert "must be numbers" in issues["parameters.drag_coefficient.values"]


@pytest.mark.parametrize("method, samples, why", [("pce", 64, "polynomials"),
                                                  ("morris", 10, "gradient")])
def test_pce_and_morris_refuse_a_category(method, samples, why):
    issues = study_issues(_study(method=method, samples=samples))
    message = issues["parameters.atmosphere"]
    assert "categorical" in message and why in message and '"sobol"' in message


def test_study_with_a_profile_per_sample_runs_and_archives_the_codes():
    study = parse_study(_study(extra="weights = [3.0, 1.0]", samples=256))
    ds = workbench.run_study(study)
    codes = ds["inputs"].sel(parameter="atmosphere").values
    assert set(np.unique(codes)) == {PROFILES.index("tropical"), PROFILES.index("us76")}
    assert ds.attrs["design_flag_meanings_atmosphere"] == "tropical us76"
    assert list(ds.attrs["design_flag_values_atmosphere"]) == [PROFILES.index("tropical"),
                                                              PROFILES.index("us76")]
    # the mean over the two profiles, weighted 3:1, from the per-profile runs
    mach = ds["sustainable_mach"].values
    for profile in ("tropical", "us76"):
        rows = codes == PROFILES.index(profile)
        ref = workbench.evaluate(["sustainable_mach"], preset="paper", atmosphere=profile,
                                 drag_coefficient=ds["inputs"].sel(parameter="drag_coefficient")
                                 .values[rows])
        np.testing.assert_array_equal(mach[rows], ref["sustainable_mach"].values)
    assert abs(np.mean(codes == PROFILES.index("tropical")) - 0.75) < 4 * math.sqrt(
        0.75 * 0.25 / 256)


def test_shipped_atmosphere_choice_study_validates():
    study = workbench.load_study("studies/sobol_atmosphere_choice.toml")
    assert [p.name for p in study.parameters if p.categorical] == ["atmosphere"]
