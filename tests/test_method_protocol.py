"""The method protocol: a user's own method, registered in Python, runs from a study file
through the real CLI into an archive that ``haor show`` reads; and no code outside
``workbench/methods`` needs to know a method's name."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
import xarray as xr

import workbench
from helpers import ishigami_study
from workbench import cli
from workbench.methods import Design, DesignMethod, MethodOptions, get_method


class MeanOptions(MethodOptions):
    conf_level: float = 0.95


class PlainMean(DesignMethod):
    """Crude Monte Carlo of each output's mean with a normal interval: a user's method."""

    name = "plain-mean"
    Options = MeanOptions
    accepts = frozenset({"dependent"})

    def n_evaluations(self, num_vars, n, **options):
        MeanOptions(**options)
        if not isinstance(n, int) or n < 2:
            raise ValueError(f"plain-mean: N must be an integer >= 2, got {n!r}")
        return n

    def sample(self, problem, n, seed, **options):
        unit = np.random.default_rng(seed).random((n, problem.num_vars))
        return Design(self.name, problem, unit, problem.transform(unit), seed, n,
                      MeanOptions(**options).model_dump())

    def analyse(self, design, outputs, status=None, *, on_failure="error", fill_value=None):
        from scipy.stats import norm

        names = list(outputs)
        y = np.array([np.asarray(outputs[k], dtype=float) for k in names])
        z = norm.ppf(0.5 + design.options["conf_level"] / 2)
        return xr.Dataset({
            "mean_estimate": ("output", y.mean(axis=1), {"units": "1", "long_name": "mean"}),
            "mean_halfwidth": ("output", z * y.std(axis=1, ddof=1) / np.sqrt(y.shape[1]),
                               {"units": "1", "long_name": "half-width of the mean"})},
            attrs={"interval": "normal approximation of the sample mean"})


STUDY = ishigami_study("plain-mean", 4000, name="own-method")


@pytest.fixture
def own_method():
    method = workbench.register_method(PlainMean())
    yield method
    workbench.methods.unregister_method(method.name)


def test_a_users_method_runs_from_a_study_file_through_the_cli(own_method, tmp_path, capsys):
    path = tmp_path / "own.toml"
    path.write_text(STUDY)
    out = tmp_path / "own.nc"
    assert cli.main(["run", str(path), "-o", str(out), "--quiet"]) == 0
    ds = workbench.open_archive(out)
    assert ds.attrs["method"] == "plain-mean" and ds.sizes["sample"] == 4000
    # the estimate is the mean of the archived rows, and E[Ishigami] = a / 2 = 3.5 exactly
    y = ds["y"].values
    assert float(ds["mean_estimate"].sel(output="y")) == pytest.approx(y.mean(), rel=1e-12)
    half = float(ds["mean_halfwidth"].sel(output="y"))
    assert abs(float(ds["mean_estimate"].sel(output="y")) - 3.5) < 2 * half
    capsys.readouterr()
    assert cli.main(["show", str(out)]) == 0
    shown = capsys.readouterr().out
    assert "plain-mean" in shown and "own-method" in shown


def test_a_users_method_is_validated_by_its_declarations(own_method):
    bad = ishigami_study("plain-mean", 1)
    with pytest.raises(workbench.study.StudyError, match="plain-mean: N must be"):
        workbench.parse_study(bad)
    with pytest.raises(workbench.study.StudyError, match="applies to"):
        workbench.parse_study(ishigami_study("plain-mean", 4000, "second_order = true\n"))


def test_register_method_refuses_what_is_not_a_method():
    with pytest.raises(ValueError, match="takes a workbench.methods.Method"):
        workbench.register_method(lambda x: x)
    with pytest.raises(ValueError, match="built-in"):
        workbench.register_method(get_method("sobol"))


def test_methods_from_entry_points_load_only_when_named(monkeypatch):
    """An installed method is listed without being imported; a broken one is one line."""
    from importlib.metadata import EntryPoint

    import workbench.methods as methods

    broken = EntryPoint("broken", "no_such_package.module:thing", methods.ENTRY_POINT_GROUP)
    monkeypatch.setattr(methods, "_entry_points", lambda: {"broken": broken})
    assert "broken" in methods.method_names()
    with pytest.raises(ValueError, match="'broken': its entry point .* failed to load"):
        get_method("broken")


@pytest.mark.slow
def test_show_imports_no_executor_and_no_method(tmp_path):
    """``haor show`` reads an archive: it loads neither the execution layer nor a method."""
    out = tmp_path / "q.nc"
    study = tmp_path / "q.toml"
    study.write_text(ishigami_study("montecarlo", 4096))
    assert cli.main(["run", str(study), "-o", str(out), "--quiet"]) == 0
    code = textwrap.dedent(f"""
        import sys
        from workbench import cli
        cli.main(["show", {str(out)!r}])
        loaded = sorted(m for m in sys.modules if m.startswith("workbench"))
        print("MODULES", loaded)
    """)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    loaded = eval(res.stdout.split("MODULES", 1)[1])
    assert not [m for m in loaded if m.startswith(("workbench.methods", "workbench.run.execution",
                                                   "workbench.run.driver"))], loaded
    assert len(loaded) <= 15, loaded


def test_one_run_validates_once_estimates_once_and_never_probes(monkeypatch, tmp_path):
    """The quick start's shape: options validated once (at the study's boundary), the cost
    estimated once, the model looked up once, and every row evaluated once, in its chunk
    (no timing probe chooses the chunks)."""
    import collections

    from workbench.methods import _design, sobol
    from workbench.run.execution import executor
    from workbench.study import cost

    calls = collections.Counter()

    def counted(owner, name, key):
        real = getattr(owner, name)

        def spy(*a, **k):
            calls[key] += 1
            return real(*a, **k)
        monkeypatch.setattr(owner, name, spy)

    monkeypatch.setattr(_design, "_RESOLVED", {})
    real_validate = sobol.Options.model_validate
    monkeypatch.setattr(sobol.Options, "model_validate",
                        lambda *a, **k: calls.update(["options"]) or real_validate(*a, **k))
    counted(cost, "estimate", "cost")
    counted(executor, "evaluate_rows", "evaluations")
    import workbench.models
    import workbench.study.schema as schema
    counted(schema, "get_model", "model")
    monkeypatch.setattr(workbench.study, "get_model",
                        lambda name: calls.update(["model"]) or workbench.models.get_model(name))
    study = tmp_path / "q.toml"
    study.write_text(ishigami_study("sobol", 64))
    assert cli.main(["run", str(study), "-o", str(tmp_path / "q.nc"), "--quiet"]) == 0
    assert calls == {"options": 1, "cost": 1, "model": 1, "evaluations": 1}


def test_the_readme_method_example_runs():
    """The README's "Your own method" code, as written, registers a method that a study runs
    (reference: E[Ishigami] = 3.5, within four standard errors at N = 2000)."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    code = text.split("## Your own method", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    try:
        exec(compile(code, "README.md", "exec"), {})
        ds = workbench.run_study(workbench.parse_study(
            ishigami_study("crude-mean", 2000)))
    finally:
        workbench.methods.unregister_method("crude-mean")
    assert ds.attrs["method"] == "crude-mean"
    y = ds["y"].values
    assert float(ds["mean_estimate"][0]) == pytest.approx(y.mean(), rel=1e-12)
    assert abs(y.mean() - 3.5) < 4 * y.std(ddof=1) / np.sqrt(y.size)
