"""The first run on a machine says what it does: one line before the kernels compile, and a
timing line that counts the compilation apart from the evaluation."""

import os
import subprocess
import sys

import pytest

import workbench
from helpers import haor_study

STUDY = haor_study("first-run", "sobol", 16, ["log10(required_ozone_scale)"], seed=2,
                   drag_coefficient=(0.1, 0.4))


@pytest.mark.slow
def test_the_first_run_says_it_compiles_and_times_it_apart(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text(STUDY)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "kernels")}  # empty: a fresh machine

    def run(name):
        res = subprocess.run([sys.executable, "-m", "workbench.cli", "run", str(study), "-o",
                              str(tmp_path / name)], capture_output=True, text=True, env=env,
                             cwd=tmp_path, timeout=600)
        assert res.returncode == 0, res.stderr
        return res.stderr, workbench.open_archive(tmp_path / name)

    err, cold = run("cold.nc")
    assert "compiling the physics kernels for this machine, once: about " in err
    assert err.index("compiling the physics kernels") < err.index("evaluations in")
    assert cold.attrs["timing_compile_s"] > 1.0  # the envelope kernel took seconds
    assert "s compiling the physics kernels, once;" in err
    err, warm = run("warm.nc")
    assert "compiling the physics kernels" not in err
    assert warm.attrs["timing_compile_s"] < 0.05
    assert float(warm["S1"].sel(output="log10_required_ozone_scale").item()) == \
        float(cold["S1"].sel(output="log10_required_ozone_scale").item())
