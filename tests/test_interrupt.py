"""Interruption of a real `haor run` process: Ctrl-C (SIGINT) and kill -9 (SIGKILL).

The child process is the real CLI with every chunk slowed down (a wrapper script patches
`runner.evaluate_rows` to sleep), so the signal reliably lands mid-run. After it, there must
be no archive at the output path, the finished chunks must be on disk, and rerunning the
same command must reuse them and give the same numbers as an uninterrupted run.
"""

import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import workbench
from helpers import DRAG_AND_EFFICIENCY, uniform

STUDY = textwrap.dedent("""
    [study]
    name = "interrupt-check"
    method = "sobol"
    samples = 256
    seed = 5
    outputs = ["sustainable_mach"]
    num_resamples = 50
    [model]
    thrust = "energy"
""") + uniform(**DRAG_AND_EFFICIENCY) + textwrap.dedent("""\
    [execution]
    chunk_size = 64
""")

SLOW_CLI = textwrap.dedent("""
    import sys, time
    from workbench import cli
    from workbench.execution import executor
    real = executor.evaluate_rows
    def slow(*args, **kwargs):
        time.sleep(0.25)
        return real(*args, **kwargs)
    executor.evaluate_rows = slow
    sys.exit(cli.main(sys.argv[1:]))
""")


def _start(tmp_path, study, out, delay=0.25):
    script = tmp_path / "slow_cli.py"
    script.write_text(SLOW_CLI.replace("time.sleep(0.25)", f"time.sleep({delay})"))
    return subprocess.Popen([sys.executable, str(script), "run", str(study), "-o", str(out),
                             "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _wait_for_chunks(partial, k, proc, timeout=900):
    # generous: on a fresh install the child compiles (and caches) the numba kernels first
    deadline = time.time() + timeout
    while time.time() < deadline:
        if len(list(partial.glob("chunk_*.npz"))) >= k:
            return
        if proc.poll() is not None:
            pytest.fail(f"run ended early: {proc.communicate()}")
        time.sleep(0.02)
    pytest.fail("no chunks appeared")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL, signal.SIGTERM])
def test_interrupted_run_resumes_with_identical_numbers(tmp_path, sig):
    study = tmp_path / "s.toml"
    study.write_text(STUDY)
    out = tmp_path / "out.nc"
    partial = out.with_name(out.name + ".partial")
    proc = _start(tmp_path, study, out)
    _wait_for_chunks(partial, 3, proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if sig == signal.SIGINT:
        assert proc.returncode == 130
        assert "run the same command again to resume" in err and "Traceback" not in err
    elif sig == signal.SIGTERM:  # what batch schedulers send: handled like Ctrl-C (issue 13)
        assert proc.returncode == 128 + signal.SIGTERM
        assert "terminated (SIGTERM)" in err and "Traceback" not in err
        assert "run the same command again to resume" in err
    else:
        assert proc.returncode == -signal.SIGKILL
    assert not out.exists()  # never a half-written archive
    saved = len(list(partial.glob("chunk_*.npz")))
    assert 3 <= saved < 16

    res = subprocess.run([sys.executable, "-m", "workbench.cli", "run", str(study), "-o",
                          str(out)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert f"reusing {saved} of 16 finished chunks" in res.stderr
    # the summary says what was reused and what computed (issue 13)
    assert (f"1024 evaluations: {saved * 64} reused from the checkpoint, "
            f"{1024 - saved * 64} computed") in res.stderr
    assert not out.with_name(out.name + ".lock").exists()
    assert out.exists() and not partial.exists()
    resumed = workbench.open_archive(out)
    fresh = workbench.run_study(workbench.parse_study(STUDY))
    for name in ("inputs", "sustainable_mach", "S1", "ST", "S1_conf"):
        assert np.array_equal(resumed[name].values, fresh[name].values, equal_nan=True), name


def test_a_second_run_on_the_same_output_is_refused_while_the_first_runs(tmp_path):
    # Issue 13: two `haor run` on one output both evaluated everything and one died with a
    # missing-chunk error. The second now says which process holds the output, exit 2, and
    # the first finishes untouched.
    study = tmp_path / "s.toml"
    study.write_text(STUDY)
    out = tmp_path / "out.nc"
    first = _start(tmp_path, study, out, delay=1.5)  # 16 chunks: over 20 s
    _wait_for_chunks(out.with_name(out.name + ".partial"), 1, first)
    second = subprocess.run([sys.executable, "-m", "workbench.cli", "run", str(study), "-o",
                             str(out), "--quiet"], capture_output=True, text=True, timeout=120)
    assert second.returncode == 2, second.stderr
    assert f"process {first.pid}" in second.stderr and "Traceback" not in second.stderr
    _, err = first.communicate(timeout=240)
    assert first.returncode == 0, err
    assert out.exists() and not out.with_name(out.name + ".lock").exists()
