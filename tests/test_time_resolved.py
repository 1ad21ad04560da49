"""Time-resolved Sobol' indices: the vectorised pass against the per-column analyser."""

import warnings

import numpy as np
import pytest
import xarray as xr

from workbench.methods import sobol
from workbench.methods.distributions import ParameterSpec, Problem

KEYS = ("S1_series", "S1_series_conf", "ST_series", "ST_series_conf", "n_effective_series")


def design_of(n, d=3, seed=5, **options):
    problem = Problem(tuple(ParameterSpec(f"x{i + 1}", "uniform", {"low": 0.0, "high": 1.0})
                            for i in range(d)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # N not a multiple of the replicates
        return sobol.sample(problem, n, seed, **options)


def series_of(design, n_time=40, crash=True, seed=3):
    """y(t) = x1 cos t + x2 sin t + 0.3 x1 x3 t, NaN after a crash that depends on x2."""
    x = design.values
    t = np.linspace(0.0, 3.0, n_time)
    y = x[:, :1] * np.cos(t) + x[:, 1:2] * np.sin(t) + 0.3 * x[:, :1] * x[:, 2:3] * t
    y[:, 0] = 30.0  # a constant column: NaN indices
    if crash:
        rng = np.random.default_rng(seed)
        t_crash = np.where(x[:, 1] > 0.8, rng.uniform(1.0, 3.0, x.shape[0]), np.inf)
        y[t[None, :] > t_crash[:, None]] = np.nan
    return xr.DataArray(y, dims=("sample", "time"), coords={"time": t})


def both(design, series, status=None):
    fast = sobol.time_resolved(design, series, status)
    ref = sobol.time_resolved(design, series, status, per_column=True)
    return fast, ref


def assert_same(fast, ref):
    for k in KEYS:
        a, b = fast[k].values, ref[k].values
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=k)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12, err_msg=k)


@pytest.mark.parametrize("n, d, options", [(256, 3, {}), (100, 4, {}), (64, 3, {"replicates": 4}),
                                           (128, 3, {"second_order": True})])
def test_vectorised_equals_the_per_column_analysis(n, d, options):
    design = design_of(n, d, **options)
    series = {"y": series_of(design), "z": 2.0 - series_of(design, crash=False)}
    status = np.zeros(design.n_samples, np.int8)
    status[::37] = 3  # hard failures: their groups are dropped at every time
    fast, ref = both(design, series, status)
    assert_same(fast, ref)
    assert np.isnan(fast.S1_series.values[:, :, 0]).all()  # the constant column
    assert (fast.n_effective_series.sel(series="y").values[-1]
            < fast.n_effective_series.sel(series="z").values[-1])  # crashes dropped


def test_single_columns_equal_analyse():
    """A few time steps against :func:`sobol.analyse` of that column alone (drop policy)."""
    design = design_of(512)
    da = series_of(design)
    res = sobol.time_resolved(design, {"y": da})
    for k in (1, 17, 39):
        direct = sobol.analyse(design, {"y": da.values[:, k]}, on_failure="drop")
        for index in ("S1", "ST"):
            np.testing.assert_allclose(res[f"{index}_series"].values[0, :, k],
                                       direct[index].sel(output="y").values, rtol=0, atol=1e-12)
            np.testing.assert_allclose(res[f"{index}_series_conf"].values[0, :, k],
                                       direct[f"{index}_conf"].sel(output="y").values,
                                       rtol=0, atol=1e-12)
        assert int(res.n_effective_series.values[0, k]) == int(direct.n_effective.sel(output="y"))


def test_linear_series_against_the_analytic_indices():
    """y(t) = cos t x1 + sin t x2 on uniform inputs: S1 = ST = cos^2 t, sin^2 t, 0."""
    design = design_of(4096)
    x = design.values
    t = np.linspace(0.2, 1.4, 7)
    y = x[:, :1] * np.cos(t) + x[:, 1:2] * np.sin(t)
    res = sobol.time_resolved(design, {"y": xr.DataArray(y, dims=("sample", "time"))})
    exact = np.stack([np.cos(t) ** 2, np.sin(t) ** 2, 0 * t])
    for index in ("S1", "ST"):
        est, half = res[f"{index}_series"].values[0], res[f"{index}_series_conf"].values[0]
        assert np.all(np.abs(est - exact) < 0.02)
        assert np.all(half < 0.05) and np.all(half[:2] > 0)


def test_an_emptied_replicate_is_left_out_per_column():
    """Every group of replicate 0 failing at late times: those columns use R - 1 replicates."""
    design = design_of(64, replicates=4)
    da = series_of(design, crash=False)
    y = da.values.copy()
    step = 3 + 2
    groups = np.arange(design.n_samples) // step
    y[(groups % 4 == 0)[:, None] & (da.time.values > 1.5)[None, :]] = np.nan
    fast, ref = both(design, {"y": da.copy(data=y)})
    assert_same(fast, ref)
    late = da.time.values > 1.5
    assert np.all(fast.n_effective_series.values[0, late] == 48)
    assert np.all(np.isfinite(fast.ST_series_conf.values[0, :, late]))


def test_bootstrap_interval_keeps_the_per_column_bootstrap():
    design = design_of(64, interval="bootstrap", num_resamples=50)
    da = series_of(design, n_time=5)
    fast, ref = both(design, {"y": da})
    for k in KEYS:
        np.testing.assert_array_equal(fast[k].values, ref[k].values)
