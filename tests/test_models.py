"""Models: the protocol's three built-in instances, users' own models (registered from a
script or installed with an entry point) and the shipped example, through every method.

References: the cantilever formulas of ``examples/cantilever.py`` (Euler-Bernoulli beam,
exact here), the Ishigami function evaluated directly, and SALib-free properties of the
methods (indices of an additive model, a sweep's common random numbers).
"""

import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import workbench
from helpers import uniform, y_study
from workbench.models import (FunctionModel, Model, get_model, model_names, register_model,
                              unregister_model)
from workbench.specs import STATUS, Input, Output
from workbench.study import StudyError, parse_study
from workbench.models.analytic import ishigami

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
import cantilever  # noqa: E402

cantilever.register()


def beam_study(method: str, samples: int, extra: str = "", outputs='["deflection_mm"]') -> str:
    return textwrap.dedent(f"""
        [study]
        name = "beam-{method}"
        method = "{method}"
        samples = {samples}
        seed = 5
        outputs = {outputs}
        {extra}
        [model]
        name = "cantilever"
        b = 0.1
        E = 200.0
    """) + uniform(P=(5, 15), L=(1.8, 2.2), h=(0.15, 0.25))


def test_built_in_models_are_three_instances_of_one_protocol():
    assert {"haor", "ishigami", "sobol-g"} <= set(model_names())
    for name in ("haor", "ishigami", "sobol-g"):
        assert isinstance(get_model(name), Model)
    haor = get_model("haor")
    assert haor.inputs() is workbench.haor.registry.INPUTS
    assert haor.outputs() is workbench.haor.registry.OUTPUTS
    assert haor.unit("altitude_km") == "km" and haor.is_setting("atmosphere")
    with pytest.raises(ValueError, match="unknown model 'ishigam'.*did you mean 'ishigami'"):
        get_model("ishigam")


def test_verification_models_honour_fixed_inputs():
    text = y_study("montecarlo", 64, 'name = "ishigami"\nx3 = 1.0\nb = 0.2',
                   x1=(-3, 3), x2=(-3, 3))
    ds = workbench.run_study(parse_study(text))
    x = ds["inputs"].values
    np.testing.assert_array_equal(ds["y"].values, ishigami(x[:, 0], x[:, 1], 1.0, b=0.2))
    g = workbench.run_study(parse_study(y_study(
        "montecarlo", 32, 'name = "sobol-g"\na = [0.0, 1.0, 9.0]\nx2 = 0.25',
        x1=(0, 1), x3=(0, 1))))
    x = g["inputs"].values
    expected = workbench.models.analytic.sobol_g(
        np.stack([x[:, 0], np.full(32, 0.25), x[:, 1]], axis=1), [0.0, 1.0, 9.0])
    np.testing.assert_array_equal(g["y"].values, expected)


def test_register_model_with_ranges_and_names():
    def additive(x, z):
        return {"y": 2.0 * x + z, "w": x * 0.0 + 1.0}

    register_model("additive-test", additive, {"x": (0, 1), "z": (0, 1)}, ["y", "w"])
    try:
        model = get_model("additive-test")
        assert isinstance(model, FunctionModel)
        assert model.inputs()["x"].low == 0 and model.inputs()["x"].high == 1
        ds = workbench.run_study(parse_study(y_study("sobol", 256, 'name = "additive-test"',
                                                     x=(0, 1), z=(0, 1))))
        # V = 4/12 + 1/12: S_x = 0.8, S_z = 0.2, no interaction.
        np.testing.assert_allclose(ds["S1"].sel(output="y").values, [0.8, 0.2], atol=0.05)
        np.testing.assert_allclose(ds["ST"].sel(output="y").values, [0.8, 0.2], atol=0.05)
        assert ds.attrs["model"] == "additive-test"
    finally:
        unregister_model("additive-test")
    with pytest.raises(StudyError, match="unknown model 'additive-test'"):
        parse_study('[study]\nname = "a"\nmethod = "sobol"\nsamples = 8\noutputs = ["y"]\n'
                    '[model]\nname = "additive-test"\n' + uniform(x=(0, 1)))


def test_register_model_rejects_bad_declarations():
    def f(x):
        return {"y": x}

    with pytest.raises(ValueError, match="built-in"):
        register_model("haor", f, {"x": (0, 1)}, ["y"])
    with pytest.raises(ValueError, match="low 1 must be below high 0"):
        register_model("bad", f, {"x": (1, 0)}, ["y"])
    with pytest.raises(ValueError, match="give \\(low, high\\)"):
        register_model("bad", f, {"x": "wide"}, ["y"])
    with pytest.raises(ValueError, match="no extra dimensions"):
        register_model("bad", f, {"x": (0, 1)}, [Output("y", "1", "y", "y", dims=("time",))])
    assert "bad" not in model_names()


def test_user_model_statuses_instead_of_exceptions():
    def ratio(x, z):
        return {"y": x / z}

    model = FunctionModel("ratio", ratio, {"x": (0, 1), "z": Input("z", "1", None, "z",
                                                                       low=0.0, high=1.0)},
                          ["y"])
    out = model.evaluate_rows({}, ("x", "z"), [[0.5, 0.5], [0.5, 0.0], [2.0, 0.5]], ("y",))
    assert out["status"].tolist() == [STATUS["ok"], STATUS["non-finite"], STATUS["invalid-input"]]
    assert out["y"][0] == 1.0 and np.isnan(out["y"][2])
    broken = FunctionModel("broken", lambda x: {"v": x}, {"x": (0, 1)}, ["y"])
    with pytest.raises(ValueError, match="returned no output 'y'"):
        broken.evaluate_rows({}, ("x",), [[0.5]], ("y",))


def test_study_file_cannot_import_a_module():
    for name in ("os.path:join", "os", "workbench.haor.evaluate:evaluate", "examples.cantilever"):
        with pytest.raises(StudyError, match="unknown model"):
            parse_study('[study]\nname = "a"\nmethod = "sobol"\nsamples = 8\noutputs = ["y"]\n'
                        f'[model]\nname = "{name}"\n' + uniform(x=(0, 1)))


def test_example_model_matches_its_formula():
    ds = workbench.run_study(parse_study(beam_study("montecarlo", 64, outputs=(
        '["deflection_mm", "stress_mpa"]'))))
    x = {p: ds["inputs"].sel(parameter=p).values for p in ("P", "L", "h")}
    inertia = 0.1 * x["h"] ** 3 / 12
    np.testing.assert_allclose(ds["deflection_mm"].values,
                               x["P"] * 1e3 * x["L"] ** 3 / (3 * 200e9 * inertia) * 1e3,
                               rtol=1e-12)
    assert ds["deflection_mm"].attrs["units"] == "mm"
    assert ds["parameter_units"].values.tolist() == ["kN", "m", "m"]


@pytest.mark.parametrize("method, samples, extra", [
    ("sobol", 128, ""), ("morris", 16, ""), ("fast", 130, ""), ("pce", 64, ""),
    ("montecarlo", 128, "thresholds = { deflection_mm = [5.0] }")])
def test_example_model_through_every_method(method, samples, extra):
    ds = workbench.run_study(parse_study(beam_study(method, samples, extra)))
    assert (ds["status"].values == 0).all()
    if method in ("sobol", "fast", "pce"):
        s1 = ds["S1"].sel(output="deflection_mm").values
        # The load and the height dominate; the length's +-10 % matters less.
        assert np.all(np.isfinite(s1)) and s1[2] > s1[1]
    if method == "morris":
        assert ds["mu_star"].sel(output="deflection_mm", parameter="h") > \
            ds["mu_star"].sel(output="deflection_mm", parameter="L")
    if method == "montecarlo":
        assert 0 < float(ds["exceedance_probability"].squeeze()) < 1


def test_example_model_in_a_sweep():
    text = beam_study("sweep", 32, 'sweep_method = "montecarlo"').replace(
        "E = 200.0\n", "") + "[sweep]\nE = [70.0, 200.0]\n"
    ds = workbench.run_study(parse_study(text))
    soft, stiff = (ds["deflection_mm"].sel(E=e).values for e in (70.0, 200.0))
    np.testing.assert_allclose(soft / stiff, 200.0 / 70.0, rtol=1e-12)  # common random numbers


DIST_INFO = """Metadata-Version: 2.1
Name: wb-plugin-test
Version: 0.1
"""


def make_plugin(root: Path) -> Path:
    """An installed package with a ``workbench.models`` entry point (a dist-info on sys.path)."""
    pkg = root / "wbplugin_test"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(textwrap.dedent('''
        import numpy as np
        from workbench.models import FunctionModel

        def square(x):
            """x squared."""
            return {"y": np.asarray(x) ** 2}

        MODEL = FunctionModel("square-ep", square, {"x": (0.0, 2.0)}, ["y"])
    '''))
    info = root / "wb_plugin_test-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(DIST_INFO)
    (info / "entry_points.txt").write_text(
        "[workbench.models]\nsquare-ep = wbplugin_test:MODEL\n")
    return root


def test_entry_point_model(tmp_path, study_file, monkeypatch):
    monkeypatch.syspath_prepend(str(make_plugin(tmp_path / "site")))
    assert "square-ep" in model_names()
    assert "wbplugin_test" not in sys.modules  # listed without importing it
    study = study_file('[study]\nname = "sq"\nmethod = "montecarlo"\nsamples = 16\n'
                       'outputs = ["y"]\n[model]\nname = "square-ep"\n' + uniform(x=(0, 2)),
                       "sq.toml")
    from workbench.cli import main

    assert main(["run", str(study), "-o", str(tmp_path / "sq.nc"), "--quiet"]) == 0
    ds = workbench.open_archive(tmp_path / "sq.nc")
    np.testing.assert_array_equal(ds["y"].values, ds["inputs"].values[:, 0] ** 2)
    unregister_model("square-ep")


def test_haor_model_takes_the_paper_preset_as_a_setting():
    # Reference: the paper's eq. 23, 2239 m/s, holds only in its world (preset = "paper").
    haor = get_model("haor")
    paper = haor.evaluate_rows({"preset": "paper"}, ("mach",), [[5.0]], ("sustainable_speed",))
    real = haor.evaluate_rows({}, ("mach",), [[5.0]], ("sustainable_speed",))
    assert paper["sustainable_speed"][0] == pytest.approx(2238.99, abs=0.01)
    assert real["sustainable_speed"][0] == 0.0
    study = parse_study('[study]\nname = "p"\nmethod = "montecarlo"\nsamples = 8\n'
                        'outputs = ["sustainable_mach"]\n[model]\npreset = "paper"\n'
                        + uniform(mach=(3.0, 6.0)))
    assert study.fixed == {"preset": "paper"}
    with pytest.raises(StudyError, match="model.preset"):
        parse_study(study.source_text.replace('preset = "paper"', 'preset = "book"'))


def test_user_model_on_dask_workers_is_bit_identical():
    pytest.importorskip("dask.distributed")
    study = parse_study(beam_study("sobol", 64, outputs='["deflection_mm", "log10(stress_mpa)"]'))
    serial = workbench.run_study(study, chunk_size=64)
    parallel = workbench.run_study(study, chunk_size=64, workers=2)
    for name in ("inputs", "deflection_mm", "log10_stress_mpa", "status", "S1", "ST"):
        np.testing.assert_array_equal(serial[name].values, parallel[name].values)
