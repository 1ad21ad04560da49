"""Analytic test functions: closed-form indices against published values and brute force."""

import math

import numpy as np
import pytest

from workbench.models.analytic import (
    ishigami,
    ishigami_indices,
    ishigami_problem,
    sobol_g,
    sobol_g_indices,
    sobol_g_problem,
)


def binned_first_order(x, y, bins=100):
    """Brute-force S_i = Var(E[Y | X_i]) / Var(Y) by equal-count binning of X_i."""
    order = np.argsort(x)
    cond_means = np.array([c.mean() for c in np.array_split(y[order], bins)])
    return cond_means.var() / y.var()


def test_ishigami_indices_match_published_values():
    # Saltelli et al. (2008), The Primer, sec. 4.9; Sobol' & Levitan (1999)
    ref = ishigami_indices()
    np.testing.assert_allclose(ref["S1"], [0.3139, 0.4424, 0.0], atol=1e-4)
    np.testing.assert_allclose(ref["ST"], [0.5576, 0.4424, 0.2437], atol=1e-4)
    assert ref["mean"] == 3.5
    assert ref["variance"] == pytest.approx(13.8446, abs=1e-4)
    # the only interaction is (x1, x3): S13 = ST1 - S1 = ST3
    assert ref["S2"][0, 2] == pytest.approx(ref["ST"][0] - ref["S1"][0])
    assert ref["S2"][0, 2] == pytest.approx(ref["ST"][2])
    # S1 + S13 + S2 add up to 1
    assert ref["S1"].sum() + ref["S2"][0, 2] == pytest.approx(1.0)


def test_ishigami_brute_force_moments_and_first_order():
    rng = np.random.default_rng(12)
    x = rng.uniform(-math.pi, math.pi, size=(3, 1_000_000))
    y = ishigami(*x)
    ref = ishigami_indices()
    assert y.mean() == pytest.approx(ref["mean"], abs=0.02)
    assert y.var() == pytest.approx(ref["variance"], rel=0.01)
    s1 = [binned_first_order(x[i], y) for i in range(3)]
    np.testing.assert_allclose(s1, ref["S1"], atol=0.01)


def test_ishigami_other_coefficients_brute_force():
    rng = np.random.default_rng(3)
    x = rng.uniform(-math.pi, math.pi, size=(3, 400_000))
    y = ishigami(*x, a=5.0, b=0.05)
    ref = ishigami_indices(a=5.0, b=0.05)
    assert y.mean() == pytest.approx(ref["mean"], abs=0.02)
    assert y.var() == pytest.approx(ref["variance"], rel=0.01)


def test_ishigami_broadcasts_like_the_model():
    y = ishigami(np.zeros((4, 1)), np.full(5, math.pi / 2), 1.0)
    assert y.shape == (4, 5)
    np.testing.assert_allclose(y, 7.0)


def test_sobol_g_indices_are_consistent():
    a = [0.0, 1.0, 4.5, 9.0]
    ref = sobol_g_indices(a)
    # for d = 2 the decomposition is complete: S1 + S2 + S12 = 1
    r2 = sobol_g_indices([0.0, 1.0])
    assert r2["S1"].sum() + r2["S2"][0, 1] == pytest.approx(1.0)
    assert np.all(ref["ST"] >= ref["S1"])
    assert np.all(np.diff(ref["S1"]) < 0)  # larger a -> less important
    # V_i = 1 / (3 (1 + a_i)^2): a = 0 -> 1/3
    assert ref["S1"][0] * ref["variance"] == pytest.approx(1.0 / 3.0)


def test_sobol_g_brute_force():
    a = np.array([0.0, 1.0, 4.5, 9.0])
    rng = np.random.default_rng(5)
    x = rng.random((1_000_000, 4))
    y = sobol_g(x, a)
    ref = sobol_g_indices(a)
    assert y.mean() == pytest.approx(1.0, abs=0.005)
    assert y.var() == pytest.approx(ref["variance"], rel=0.01)
    s1 = [binned_first_order(x[:, i], y) for i in range(4)]
    np.testing.assert_allclose(s1, ref["S1"], atol=0.01)


def test_sobol_g_shape_check():
    with pytest.raises(ValueError, match="parameters"):
        sobol_g(np.zeros((3, 2)), [1.0, 2.0, 3.0])
    assert sobol_g(np.full((7, 3), 0.5), [0, 1, 2]).shape == (7,)


def test_problems():
    pb = ishigami_problem()
    assert pb.names == ("x1", "x2", "x3")
    np.testing.assert_allclose(pb.support(), [[-math.pi, math.pi]] * 3)
    assert sobol_g_problem(5).num_vars == 5
