"""Flight tables (``method = "sweep"``): layout, a second computation of every cell, and
the paper's eq. 23 by hand from the AFGL data.

References: direct :func:`workbench.evaluate` calls per cell (a sweep must be exactly the
model on each cell); eq. 23, v = sqrt(2 eta q / C_x), with q = e / rho and T per profile
and altitude from the project's physics notes (section 1 table: T; section 3 table: q),
Mach = v / a, a = sqrt(gamma R T).
"""

import math
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

import workbench
from workbench.methods import FailedSamplesError
from workbench.study import load_study, parse_study
from workbench.report.text import summarize
from workbench.methods.sweep import sweep_cells
from workbench.run.driver import run_sweep

STUDIES = Path(__file__).resolve().parent.parent / "studies"
FLIGHT_TABLE = STUDIES / "flight_table.toml"
PROFILES = ["tropical", "midlatitude-summer", "midlatitude-winter", "subarctic-summer",
            "subarctic-winter", "us-standard"]

PURE = textwrap.dedent("""
    [study]
    name = "pure-sweep"
    method = "sweep"
    outputs = ["sustainable_mach", "log10(thrust_to_drag)", "energy_density"]
    store = ["excess_thrust_curve"]
    [model]
    thrust = "energy"
    drag_coefficient = 0.2
    [sweep]
    atmosphere = ["tropical", "subarctic-winter"]
    altitude_km = [25.0, 30.0, 35.0]
    centrifugal_relief = [true, false]
    mach = [3.0, 6.0]
""")

WITH_PARAMETERS = textwrap.dedent("""
    [study]
    name = "mc-sweep"
    method = "sweep"
    samples = 128
    seed = 9
    outputs = ["sustainable_mach", "sustainable_speed"]
    quantiles = [0.05, 0.25, 0.5, 0.75, 0.95]
    thresholds = { sustainable_mach = [0.1, 0.5] }
    [model]
    thrust = "paper"
    induced_drag_factor = 0.0
    max_lift_coefficient = inf
    [sweep]
    altitude_km = [25.0, 30.0, 35.0]
    atmosphere = ["tropical", "us-standard"]
    [parameters.drag_coefficient]
    distribution = "loguniform"
    low = 0.001
    high = 0.4
    [parameters.efficiency]
    distribution = "uniform"
    low = 0.5
    high = 0.95
""")

# Physics notes, section 1 (T [K]) and section 3 (q = e / rho [J/kg]) at 20/25/30/35/40 km.
NOTES_T = {
    "tropical": [206.7, 221.4, 232.3, 243.1, 254.0],
    "midlatitude-summer": [219.2, 225.1, 233.7, 245.2, 257.5],
    "midlatitude-winter": [215.2, 215.2, 217.4, 227.9, 243.2],
    "subarctic-summer": [225.2, 228.1, 235.1, 247.2, 262.1],
    "subarctic-winter": [214.2, 211.2, 216.0, 222.3, 234.7],
    "us-standard": [216.7, 221.6, 226.5, 236.5, 250.4],
}
NOTES_Q = {
    "tropical": [6.9, 26.6, 45.8, 47.8, 36.9],
    "midlatitude-summer": [9.9, 23.6, 34.5, 43.8, 37.2],
    "midlatitude-winter": [14.3, 25.1, 30.1, 35.0, 34.0],
    "subarctic-summer": [10.3, 22.2, 28.1, 37.9, 34.5],
    "subarctic-winter": [18.2, 23.2, 26.6, 30.5, 29.1],
    "us-standard": [12.7, 25.2, 32.3, 38.6, 36.0],
}
NOTES_KM = [20.0, 25.0, 30.0, 35.0, 40.0]


def _small_flight_table(samples: int = 32) -> str:
    text = FLIGHT_TABLE.read_text()
    text, n = re.subn(r"(?m)^samples = \d+$", f"samples = {samples}", text)
    assert n == 1
    return text


def _paper_drag_flight_table() -> str:
    """The shipped flight table as a sweep without parameters, at the paper's C_x = 0.001."""
    text = FLIGHT_TABLE.read_text().split("[parameters.drag_coefficient]")[0]
    text = re.sub(r"(?m)^(sweep_method|samples|quantiles|thresholds) = .*\n", "", text)
    return text.replace("[model]\n", "[model]\ndrag_coefficient = 0.001\n")


@pytest.fixture(scope="module")
def pure():
    return run_sweep(parse_study(PURE))


@pytest.fixture(scope="module")
def mc():
    return run_sweep(parse_study(WITH_PARAMETERS))


def test_sweep_without_parameters_equals_direct_evaluate_per_cell(pure):
    study = parse_study(PURE)
    dims = ["atmosphere", "altitude_km", "centrifugal_relief", "mach"]
    assert list(pure["sustainable_mach"].dims) == dims
    cells = sweep_cells(study)
    assert len(cells) == 2 * 3 * 2 * 2
    for cell in cells:
        direct = workbench.evaluate(["sustainable_mach", "thrust_to_drag", "energy_density",
                                     "excess_thrust_curve"], on_invalid="flag",
                                    thrust="energy", drag_coefficient=0.2, **cell)
        got = pure.sel(cell)
        assert got["sustainable_mach"].item() == direct["sustainable_mach"].item()
        assert got["log10_thrust_to_drag"].item() == np.log10(direct["thrust_to_drag"].item())
        assert got["energy_density"].item() == direct["energy_density"].item()
        assert np.array_equal(got["excess_thrust_curve"].values,
                              direct["excess_thrust_curve"].values[0], equal_nan=True)
        assert got["status"].item() == direct["status"].item()
    assert np.array_equal(pure["speed"].values, direct["speed"].values)


def test_dims_and_coords_follow_the_file(pure, mc):
    assert pure["atmosphere"].values.tolist() == ["tropical", "subarctic-winter"]
    assert pure["altitude_km"].values.tolist() == [25.0, 30.0, 35.0]
    assert pure["centrifugal_relief"].values.tolist() == [True, False]
    assert pure["mach"].values.tolist() == [3.0, 6.0]
    assert pure["excess_thrust_curve"].dims[-1] == "speed"
    assert "sample" not in pure.dims
    assert pure.attrs["method"] == "sweep" and pure.attrs["sweep_method"] == "none"
    assert pure.attrs["n_cells"] == 24 and pure.attrs["n_evaluations"] == 24
    # with parameters: sweep dims first (in file order), then the method's own dims
    assert mc["quantile_value"].dims == ("altitude_km", "atmosphere", "output", "quantile")
    assert mc["sustainable_mach"].dims == ("altitude_km", "atmosphere", "sample")
    assert mc["exceedance_probability"].dims == ("altitude_km", "atmosphere", "output",
                                                 "threshold")
    assert mc["n_failed"].dims == ("altitude_km", "atmosphere", "output")
    assert mc["inputs"].dims == ("sample", "parameter")
    assert mc["output"].values.tolist() == ["sustainable_mach", "sustainable_speed"]
    assert mc.attrs["method"] == "sweep" and mc.attrs["sweep_method"] == "montecarlo"
    assert mc.attrs["design_method"] == "montecarlo"
    assert mc.attrs["n_evaluations"] == 6 * 128


def test_flight_table_at_paper_drag_is_eq23_by_hand():
    ds = run_sweep(parse_study(_paper_drag_flight_table()))
    assert list(ds["sustainable_mach"].dims) == ["atmosphere", "altitude_km"]
    assert ds["atmosphere"].values.tolist() == PROFILES
    assert np.allclose(ds["altitude_km"].values, np.arange(20.0, 40.01, 2.5))
    for atm in PROFILES:
        for km, T, q in zip(NOTES_KM, NOTES_T[atm], NOTES_Q[atm]):
            v = math.sqrt(2 * 0.9 * q / 0.001)          # eq. 23 with e / rho = q
            mach = v / math.sqrt(1.4 * 287.05 * T)
            got = float(ds["sustainable_mach"].sel(atmosphere=atm, altitude_km=km))
            # the notes round q to 3 digits (6.9 J/kg: +-0.7 %, i.e. +-0.36 % in Mach)
            assert got == pytest.approx(mach, rel=4e-3), (atm, km)
    assert (ds["status"] == 0).all()
    assert float(ds["sustainable_mach"].max()) < 1.0  # no cell reaches Mach 1


def test_with_parameters_quantiles_ordered_and_within_samples(mc):
    q = mc["quantile_value"]
    assert (q.diff("quantile") >= 0).all()
    y = mc["sustainable_mach"]
    median = q.sel(output="sustainable_mach", quantile=0.5)
    assert (median >= y.min("sample")).all() and (median <= y.max("sample")).all()
    assert np.allclose(mc["mean"].sel(output="sustainable_mach"), y.mean("sample"))
    assert (mc["n_failed"] == 0).all() and (mc["n_effective"] == 128).all()
    p = mc["exceedance_probability"].sel(output="sustainable_mach")
    assert ((p >= 0) & (p <= 1)).all()
    assert (p.isel(threshold=0) >= p.isel(threshold=1)).all()


def test_common_random_numbers_and_cells_match_direct_evaluate(mc):
    study = parse_study(WITH_PARAMETERS)
    x = mc["inputs"]
    for cell in sweep_cells(study)[::2]:
        direct = workbench.evaluate(
            ["sustainable_mach"], on_invalid="flag", thrust="paper", induced_drag_factor=0.0,
            max_lift_coefficient=np.inf, **cell,
            drag_coefficient=x.sel(parameter="drag_coefficient").values,
            efficiency=x.sel(parameter="efficiency").values)
        assert np.array_equal(mc["sustainable_mach"].sel(cell).values,
                              direct["sustainable_mach"].values)


def test_sobol_inside_cells_has_indices_per_cell():
    text = WITH_PARAMETERS.replace('samples = 128', 'samples = 64\nsweep_method = "sobol"\n'
                                   'num_resamples = 50')
    text = re.sub(r"(?m)^(quantiles|thresholds) = .*\n", "", text)
    ds = run_sweep(parse_study(text))
    assert ds["S1"].dims == ("altitude_km", "atmosphere", "output", "parameter")
    assert ds["ST_conf"].dims == ds["S1"].dims
    # Mach = sqrt(eta / C_x) * f(cell) and the samples are shared: the indices agree exactly
    assert np.allclose(ds["ST"], ds["ST"].isel(altitude_km=0, atmosphere=0))
    assert float(ds["ST"].sel(output="sustainable_mach", parameter="drag_coefficient")
                 .min()) > 0.9


def test_archive_roundtrip_rerun_and_chunking_are_bit_identical(tmp_path, mc):
    path = tmp_path / "mc.nc"
    study = parse_study(WITH_PARAMETERS)
    run_sweep(study, path)
    back = workbench.open_archive(path)
    assert back["atmosphere"].values.tolist() == ["tropical", "us-standard"]
    assert back.attrs["study_text"] == WITH_PARAMETERS
    assert not (tmp_path / "mc.nc.partial").exists()
    again = workbench.run_study(parse_study(back.attrs["study_text"]), chunk_size=100)
    for name in ("sustainable_mach", "quantile_value", "exceedance_probability", "status"):
        assert np.array_equal(again[name].values, back[name].values, equal_nan=True), name
        assert np.array_equal(mc[name].values, back[name].values, equal_nan=True), name


def test_failed_cell_is_named():
    text = WITH_PARAMETERS.replace('altitude_km = [25.0, 30.0, 35.0]', 'altitude_km = [85.0]')
    text = text.replace('atmosphere = ["tropical", "us-standard"]',
                        'atmosphere = ["us-standard", "us76"]')
    with pytest.raises(FailedSamplesError, match=r"sweep cell altitude_km=85.0, "
                                                 r"atmosphere='us76'"):
        run_sweep(parse_study(text))
    with pytest.warns(UserWarning, match="sweep cell altitude_km=85.0, atmosphere='us76'.*"
                                         "no usable samples"):
        dropped = run_sweep(parse_study(text.replace('seed = 9',
                                                     'seed = 9\non_failure = "drop"')))
    failed = dropped["n_failed"].sel(altitude_km=85.0, output="sustainable_mach")
    assert failed.sel(atmosphere="us76").item() == 128
    assert failed.sel(atmosphere="us-standard").item() == 0
    assert (dropped["status"].sel(atmosphere="us76") == 2).all()  # invalid-input


@pytest.mark.slow
def test_shipped_flight_table_validates_and_runs():
    study = load_study(FLIGHT_TABLE)
    assert study.method == "sweep" and study.sweep_method == "montecarlo"
    assert list(study.sweep) == ["atmosphere", "altitude_km"]
    assert study.sweep["atmosphere"] == PROFILES
    assert study.sweep["altitude_km"] == [20.0 + 2.5 * i for i in range(9)]
    assert study.fixed["thrust"] == "paper" and study.fixed["efficiency"] == 0.9
    assert "energy_density" not in study.fixed and "air_density" not in study.fixed
    ds = workbench.run_study(parse_study(_small_flight_table(32)))
    assert ds["quantile_value"].dims[:2] == ("atmosphere", "altitude_km")
    best = ds["quantile_value"].sel(output="sustainable_mach", quantile=0.95)
    assert 0.5 < float(best.max()) < 1.0
    assert float(ds["exceedance_probability"].sel(output="sustainable_mach").max()) < 1.0
    text = summarize(ds)
    assert "largest median" in text and "tropical" in text and "altitude_km" in text


def test_run_sweep_rejects_other_methods():
    with pytest.raises(ValueError, match="method = \"sweep\""):
        run_sweep(load_study(STUDIES / "paper_eq23.toml"))


def test_interrupted_sweep_resumes_and_fresh_discards(tmp_path, monkeypatch, capsys):
    from workbench.run import driver as runner
    from workbench.run.execution import executor

    study = parse_study(WITH_PARAMETERS)
    reference = run_sweep(study)
    out = tmp_path / "s.nc"
    real, calls = executor.evaluate_rows, []

    def flaky(*args, **kwargs):
        if len(calls) == 1:  # the first group (chunk) is done, the second is interrupted
            raise KeyboardInterrupt
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(executor, "evaluate_rows", flaky)
    with pytest.raises(runner.RunInterrupted, match="run the same command again"):
        run_sweep(study, out)
    monkeypatch.undo()
    assert not out.exists()
    resumed = run_sweep(study, out, quiet=False)
    assert "reusing 1 of 1 finished chunks" in capsys.readouterr().err
    assert resumed.attrs["chunks_reused"] == 1
    assert not out.with_name("s.nc.partial").exists()
    for name in ("sustainable_mach", "quantile_value", "status"):
        assert np.array_equal(reference[name].values, resumed[name].values, equal_nan=True)
    calls.clear()
    monkeypatch.setattr(executor, "evaluate_rows", flaky)
    with pytest.raises(runner.RunInterrupted):
        run_sweep(study, out)
    monkeypatch.undo()
    assert out.with_name("s.nc.partial").exists()
    fresh = run_sweep(study, out, fresh=True)
    assert fresh.attrs["chunks_reused"] == 0


def test_thresholds_are_declared_once(mc):
    assert mc["threshold_value"].dims == ("output", "threshold")
    assert mc["threshold_value"].sel(output="sustainable_mach").values.tolist() == [0.1, 0.5]


def test_sweep_analysis_only_change_reuses_every_chunk(tmp_path, capsys):
    # The same hash rule as a run (the evaluations, not the study text): a sweep stopped by
    # on_failure = "error" is finished by choosing a policy, without evaluating again.
    failing = WITH_PARAMETERS.replace('altitude_km = [25.0, 30.0, 35.0]',
                                      'altitude_km = [25.0, 30.0, 90.0]').replace(
        'atmosphere = ["tropical", "us-standard"]', 'atmosphere = ["tropical", "us76"]')
    out = tmp_path / "f.nc"
    with pytest.raises(FailedSamplesError):
        run_sweep(parse_study(failing), out)
    assert not out.exists()
    fixed = failing.replace("quantiles = [0.05, 0.25, 0.5, 0.75, 0.95]",
                            'quantiles = [0.1, 0.5, 0.9]\non_failure = "drop"')
    ds = run_sweep(parse_study(fixed), out, quiet=False)
    assert ds.attrs["chunks_reused"] == 2  # one chunk per group of settings
    assert capsys.readouterr().err.count("reusing 1 of 1 finished chunks") == 2
    assert ds["quantile"].values.tolist() == [0.1, 0.5, 0.9]
