"""Interruption of a real `haor run` process: Ctrl-C (SIGINT) and kill -9 (SIGKILL).

The child process is the real CLI with a gate in front of its chunks (a wrapper script patches
`executor.evaluate_rows`): the first few chunks are evaluated, the next waits until the test
creates the gate file, so the signal lands mid-run however fast or loaded the machine is
(no sleep decides it). After it, there must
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

GATED_CLI = textwrap.dedent("""
    import os, sys, time
    from workbench import cli
    from workbench.run.execution import executor
    real, calls = executor.evaluate_rows, []
    def gated(*args, **kwargs):
        calls.append(1)
        if len(calls) > {free}:  # the chunks after the first {free} wait for the gate file
            while not os.path.exists({gate!r}):
                time.sleep(0.01)
        return real(*args, **kwargs)
    executor.evaluate_rows = gated
    sys.exit(cli.main(sys.argv[1:]))
""")


@pytest.fixture
def gated_run(tmp_path):
    """Start ``haor run`` whose chunks after the first ``free`` wait until the returned gate
    file exists (the test creates it, or never does): ``gated_run(study, out, free) ->
    (process, gate)``. A child still running at the end of the test is killed."""
    children = []

    def start(study, out, free):
        gate = tmp_path / "gate"
        script = tmp_path / "gated_cli.py"
        script.write_text(GATED_CLI.format(free=free, gate=str(gate)))
        proc = subprocess.Popen([sys.executable, str(script), "run", str(study), "-o",
                                 str(out), "--quiet"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        children.append(proc)
        return proc, gate
    yield start
    for proc in children:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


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


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL, signal.SIGTERM])
def test_interrupted_run_resumes_with_identical_numbers(tmp_path, study_file, haor_process,
                                                       gated_run, sig):
    study = study_file(STUDY, "s.toml")
    out = tmp_path / "out.nc"
    partial = out.with_name(out.name + ".partial")
    proc, _ = gated_run(study, out, free=3)  # the gate stays closed: 3 chunks, then wait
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
    assert saved == 3  # every finished chunk kept, the one held at the gate not saved

    res = haor_process("run", study, "-o", out)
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


@pytest.mark.slow
def test_a_second_run_on_the_same_output_is_refused_while_the_first_runs(tmp_path, study_file,
                                                                         haor_process, gated_run):
    # Issue 13: two `haor run` on one output both evaluated everything and one died with a
    # missing-chunk error. The second now says which process holds the output, exit 2, and
    # the first finishes untouched.
    study = study_file(STUDY, "s.toml")
    out = tmp_path / "out.nc"
    first, gate = gated_run(study, out, free=1)  # runs until the gate opens
    _wait_for_chunks(out.with_name(out.name + ".partial"), 1, first)
    second = haor_process("run", study, "-o", out, "--quiet", timeout=120)
    assert second.returncode == 2, second.stderr
    assert f"process {first.pid}" in second.stderr and "Traceback" not in second.stderr
    gate.touch()
    _, err = first.communicate(timeout=240)
    assert first.returncode == 0, err
    assert out.exists() and not out.with_name(out.name + ".lock").exists()
