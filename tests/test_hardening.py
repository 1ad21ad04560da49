"""Issue 13: nothing lost, nothing clobbered, every bad input answered.

Every bad input of the command line gets one line naming the path or key and what to do,
exit code 2, no traceback; checked before any evaluation where possible. The CLI is called
in-process (``cli.main``) where a subprocess is not needed, to keep the suite fast.
"""

import errno
import os
import textwrap

import numpy as np
import pytest

import workbench
from helpers import DRAG_AND_EFFICIENCY, uniform
from workbench import cli
from workbench.run.execution import executor
from workbench.study import StudyError, parse_study

TINY = textwrap.dedent("""
    [study]
    name = "tiny"
    method = "sobol"
    samples = 16
    seed = 1
    outputs = ["sustainable_mach"]
    num_resamples = 10
""") + uniform(**DRAG_AND_EFFICIENCY)


def one_line_error(code, err, *words):
    assert code == 2, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("haor: error:")]
    assert lines, err
    for word in words:
        assert word in err, (word, err)


@pytest.fixture
def no_evaluation(monkeypatch):
    """Fail the test if any row is evaluated."""
    def forbidden(*args, **kwargs):
        raise AssertionError("a row was evaluated before the input was checked")
    monkeypatch.setattr(executor, "evaluate_rows", forbidden)


@pytest.fixture
def tiny(study_file):
    path = study_file(TINY, "tiny.toml")
    return path


# ---------------------------------------------------------------------------------------
# 1. tracebacks -> one-line messages
# ---------------------------------------------------------------------------------------


def test_deeply_nested_toml_is_a_study_error(study_file, haor):
    deep = study_file("a = " + "[" * 5000 + "]" * 5000 + "\n", "deep.toml")
    with pytest.raises(StudyError, match="nested too deeply"):
        workbench.study.load_study(deep)
    code, _, err = haor("validate", deep)
    one_line_error(code, err, "deep.toml", "nested too deeply")


def test_too_long_study_name_is_refused_by_validate(study_file, haor):
    path = study_file(TINY.replace('name = "tiny"', f'name = "{"x" * 300}"'), "long.toml")
    code, _, err = haor("validate", path)
    one_line_error(code, err, "study.name", "300 characters", "at most 128")


def test_too_long_output_name_is_refused_before_computing(tiny, tmp_path, haor,
                                                          no_evaluation):
    code, _, err = haor("run", tiny, "-o", tmp_path / ("y" * 250 + ".nc"), "--quiet")
    one_line_error(code, err, "too long", "shorter name")


def test_output_under_a_file_is_refused_before_computing(tiny, tmp_path, haor,
                                                         no_evaluation):
    (tmp_path / "afile").write_text("x")
    code, _, err = haor("run", tiny, "-o", tmp_path / "afile" / "x.nc", "--quiet")
    one_line_error(code, err, "afile", "is not a folder")


def test_read_only_output_folder_is_refused_before_computing(tiny, tmp_path, haor,
                                                             no_evaluation, monkeypatch):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    if os.geteuid() == 0:  # root writes anywhere: make os.access answer as for a user
        real = os.access
        monkeypatch.setattr(os, "access", lambda p, mode, **k: False if str(p) == str(folder)
                            else real(p, mode, **k))
    code, _, err = haor("run", tiny, "-o", folder / "x.nc", "--quiet")
    one_line_error(code, err, str(folder), "not writable")


@pytest.mark.parametrize("errno_, words", [
    (errno.EACCES, ("permission denied", "choose a folder")),
    (errno.ENOSPC, ("no space left", "free some")),
    (errno.ENAMETOOLONG, ("file name too long",)),
    (errno.EROFS, ("read-only",)),
])
def test_every_os_error_is_one_line(haor, monkeypatch, errno_, words):
    def fail(args):
        raise OSError(errno_, os.strerror(errno_), "/some/where.nc")
    monkeypatch.setattr(cli, "_cmd_parameters", fail)
    code, _, err = haor("parameters")
    one_line_error(code, err, "/some/where.nc", *words)


def test_full_disk_while_saving_a_chunk_keeps_the_others(tiny, tmp_path, haor, monkeypatch):
    real = np.savez
    calls = []

    def savez(fh, **arrays):
        calls.append(1)
        if len(calls) == 3:
            fh.write(b"half a chunk")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fh, **arrays)
    monkeypatch.setattr(np, "savez", savez)
    out = tmp_path / "o.nc"
    code, _, err = haor("run", tiny, "-o", out, "--chunk-size", "16", "--quiet")
    one_line_error(code, err, "no space left", "chunks are kept", "o.nc.partial",
                   "run the same command again")
    assert len(list((tmp_path / "o.nc.partial").glob("chunk_*.npz"))) == 2
    assert not list((tmp_path / "o.nc.partial").glob("*.tmp"))


def test_hdf_error_during_the_archive_write_says_disk_space(tiny, tmp_path, haor,
                                                            monkeypatch):
    import shutil

    from workbench.archive import io as archive

    full = []

    def write_variables(ds, path, *args, **kwargs):
        with open(path, "wb") as fh:
            fh.write(b"\0" * 1000)
        full.append(True)  # the disk fills up during the write
        raise RuntimeError("NetCDF: HDF error")
    monkeypatch.setattr(archive, "_write_variables", write_variables)
    real = shutil.disk_usage
    usage = real("/")
    monkeypatch.setattr(archive.shutil, "disk_usage",
                        lambda p: type(usage)(usage.total, usage.total, 0) if full else real(p))
    out = tmp_path / "o.nc"
    code, _, err = haor("run", tiny, "-o", out, "--quiet")
    one_line_error(code, err, "no space left", "o.nc", "0 bytes free", "chunks are kept")
    assert not out.exists() and not list(tmp_path.glob(".o.nc.*"))
    assert list((tmp_path / "o.nc.partial").glob("chunk_*.npz"))


def test_report_into_an_existing_file_is_refused(tmp_path, haor):
    ds = workbench.run_study(parse_study(TINY), output=tmp_path / "a.nc")
    ds.close()
    (tmp_path / "taken").write_text("x")
    code, _, err = haor("report", tmp_path / "a.nc", "-o", tmp_path / "taken")
    one_line_error(code, err, "taken", "not a folder")


@pytest.mark.parametrize("args, words", [
    (("--speed-step", "0"), ("--speed-step", "positive")),
    (("--speed-step", "-5"), ("--speed-step", "positive")),
    (("--speed-step", "nan"), ("--speed-step", "positive")),
    (("--max-speed", "1e12"), ("--max-speed", "rows", "raise --speed-step")),
    (("--max-speed", "inf"), ("--max-speed", "finite")),
    (("--max-speed", "-1"), ("--max-speed",)),
])
def test_envelope_table_arguments_are_checked_before_any_evaluation(haor, monkeypatch,
                                                                    args, words):
    import workbench.haor.evaluate

    monkeypatch.setattr(workbench.haor.evaluate, "evaluate",
                        lambda *a, **k: pytest.fail("evaluated before checking"))
    code, _, err = haor("envelope", *args)
    one_line_error(code, err, *words)


# ---------------------------------------------------------------------------------------
# 2. a study file never chooses where work goes
# ---------------------------------------------------------------------------------------


def test_a_study_file_cannot_name_a_scheduler(study_file, haor):
    path = study_file(TINY + '[execution]\nscheduler = "tcp://203.0.113.1:8786"\n', "s.toml")
    code, _, err = haor("validate", path)
    one_line_error(code, err, "execution.scheduler", "--scheduler", "DASK_SCHEDULER_ADDRESS")


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_is_one_line_within_seconds(tiny, tmp_path, haor,
                                                             monkeypatch, no_evaluation):
    # No wall-clock ceiling (it failed on a loaded machine): the real Client is called, and
    # the test checks that it was given the 2 s of HAOR_SCHEDULER_TIMEOUT to give up in.
    import dask.distributed

    real, timeouts = dask.distributed.Client, []

    def client(*args, **kwargs):
        timeouts.append(kwargs.get("timeout"))
        return real(*args, **kwargs)
    monkeypatch.setattr(dask.distributed, "Client", client)
    monkeypatch.setenv("HAOR_SCHEDULER_TIMEOUT", "2")
    address = f"tcp://127.0.0.1:{_free_port()}"
    code, _, err = haor("run", tiny, "-o", tmp_path / "o.nc", "--scheduler", address,
                        "--quiet")
    assert timeouts == [2.0]
    one_line_error(code, err, address, "cannot reach the dask scheduler", "within 2 s")


def test_the_scheduler_comes_from_the_environment(tiny, tmp_path, haor, monkeypatch,
                                                  no_evaluation):
    from workbench.run.driver import scheduler_address

    monkeypatch.setenv("HAOR_SCHEDULER_TIMEOUT", "1")
    address = f"tcp://127.0.0.1:{_free_port()}"
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", address)
    assert scheduler_address() == address
    assert scheduler_address("tcp://given:1") == "tcp://given:1"
    assert scheduler_address(None, workers=2) is None  # --workers: a local cluster
    code, _, err = haor("run", tiny, "-o", tmp_path / "o.nc", "--quiet")
    one_line_error(code, err, address, "DASK_SCHEDULER_ADDRESS")


def test_workers_are_capped_by_the_cores(monkeypatch):
    monkeypatch.setattr(executor, "available_cores", lambda: 2)
    with pytest.warns(UserWarning, match="workers = 100000 is more than the 2 core"):
        assert executor.capped_workers(100000) == 2
    assert executor.capped_workers(2) == 2


# ---------------------------------------------------------------------------------------
# 3. unbounded work
# ---------------------------------------------------------------------------------------


def test_samples_2_to_the_40_is_refused_at_validate_time_without_allocating(study_file,
                                                                           haor):
    import tracemalloc

    path = study_file(TINY.replace("samples = 16", "samples = 1099511627776"), "big.toml")
    tracemalloc.start()
    try:
        with pytest.raises(StudyError) as info:
            workbench.study.load_study(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50 * 2**20
    text = str(info.value)
    assert "study.samples" in text and "4.4e+12 evaluations" in text
    assert "HAOR_MAX_EVALUATIONS" in text and "TB" in text
    code, _, err = haor("validate", path)
    one_line_error(code, err, "study.samples", "HAOR_MAX_EVALUATIONS")


def test_the_limits_are_configurable(tmp_path, monkeypatch):
    from workbench.study import cost

    study = parse_study(TINY.replace("samples = 16", "samples = 4096"))
    c = cost.estimate(study)
    assert c.evaluations == 4096 * 4 and c.archive_bytes == c.evaluations * 25
    monkeypatch.setenv("HAOR_MAX_EVALUATIONS", "1000")
    with pytest.raises(StudyError, match="HAOR_MAX_EVALUATIONS=1000"):
        parse_study(TINY.replace("samples = 16", "samples = 4096"))
    monkeypatch.delenv("HAOR_MAX_EVALUATIONS")
    monkeypatch.setenv("HAOR_MAX_MEMORY", "1MB")
    with pytest.raises(StudyError, match="memory.*HAOR_MAX_MEMORY"):
        parse_study(TINY.replace("samples = 16", "samples = 65536"))
    monkeypatch.setenv("HAOR_MAX_MEMORY", "lots")
    with pytest.raises(ValueError, match="HAOR_MAX_MEMORY='lots' is not a size"):
        parse_study(TINY)


def test_a_chunk_that_cannot_fit_memory_is_refused(monkeypatch, tiny, tmp_path, haor,
                                                   no_evaluation):
    monkeypatch.setenv("HAOR_MAX_MEMORY", "200MB")
    tiny.write_text(TINY.replace("samples = 16", "samples = 65536"))
    code, _, err = haor("validate", tiny)
    assert code == 0, err
    code, _, err = haor("run", tiny, "-o", tmp_path / "o.nc", "--chunk-size",
                        str(2**20), "--quiet")
    one_line_error(code, err, "execution.chunk_size", "lower chunk_size")


def test_a_run_that_cannot_fit_the_disk_is_refused_before_computing(tiny, tmp_path, haor,
                                                                    monkeypatch,
                                                                    no_evaluation):
    import shutil

    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(shutil, "disk_usage", lambda p: type(usage)(usage.total, usage.used, 10))
    code, _, err = haor("run", tiny, "-o", tmp_path / "o.nc", "--quiet")
    one_line_error(code, err, "chunk files need", "10 bytes free", "o.nc")


def test_chunk_slices_are_lazy():
    from workbench.run.execution.checkpoint import ChunkSlices

    slices = ChunkSlices(2**40, 65536)
    assert len(slices) == 2**24
    assert slices[0] == slice(0, 65536) and slices[-1] == slice(2**40 - 65536, 2**40)
    assert list(ChunkSlices(10, 4)) == [slice(0, 4), slice(4, 8), slice(8, 10)]
    assert ChunkSlices(10, 4)[1:] == [slice(4, 8), slice(8, 10)]
    with pytest.raises(IndexError):
        ChunkSlices(10, 4)[3]


def test_validate_prints_the_estimated_cost(tiny, haor):
    code, out, _ = haor("validate", tiny)
    assert code == 0 and "64 evaluations" in out and "archive" in out and "memory" in out


# ---------------------------------------------------------------------------------------
# 4. validate refuses what run refuses
# ---------------------------------------------------------------------------------------

PCE = TINY.replace('method = "sobol"', 'method = "pce"').replace(
    "num_resamples = 10", "order = 50").replace("samples = 16", "samples = 64")


def test_validate_refuses_a_pce_order_that_run_refuses(study_file, haor):
    path = study_file(PCE, "pce.toml")
    code, _, err = haor("validate", path)
    one_line_error(code, err, "order 50", "terms", "lower order")
    # the key: study.order (this branch's check) or study.samples (pce.n_evaluations' own)
    assert "study.order" in err or "study.samples" in err
    with pytest.raises(ValueError, match="order 50"):  # what run says: the same refusal
        workbench.methods.get_method("pce").sample(
            parse_study(TINY).design().problem, 64, 0, order=50)


def test_sobol_n_not_a_power_of_two_warns():
    with pytest.warns(UserWarning, match="N = 100 is not a power of 2"):
        parse_study(TINY.replace("samples = 16", "samples = 100"))


# ---------------------------------------------------------------------------------------
# 5. concurrent runs
# ---------------------------------------------------------------------------------------


def _lock(path, pid, host=None):
    import json
    import socket

    path.with_name(path.name + ".lock").write_text(json.dumps(
        {"pid": pid, "host": host or socket.gethostname(), "started": "2026-12-15T09:00:00"}))


def test_a_second_run_on_the_same_output_says_who_holds_it(tiny, tmp_path, haor,
                                                           no_evaluation):
    import subprocess
    import sys

    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        out = tmp_path / "o.nc"
        _lock(out, holder.pid)
        code, _, err = haor("run", tiny, "-o", out, "--quiet")
        one_line_error(code, err, "being written by another haor run",
                       f"process {holder.pid}", "o.nc.lock")
        assert not (tmp_path / "o.nc.partial").exists()  # nothing touched
    finally:
        holder.kill()
        holder.wait()


def test_a_stale_lock_of_a_dead_process_is_taken_over(tiny, tmp_path, haor):
    import subprocess
    import sys

    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    out = tmp_path / "o.nc"
    _lock(out, gone.pid)
    code, _, err = haor("run", tiny, "-o", out)
    assert code == 0, err
    assert "taking over the lock" in err and f"process {gone.pid}" in err
    assert out.exists() and not (tmp_path / "o.nc.lock").exists()


def test_the_lock_is_held_during_the_run(tiny, tmp_path, monkeypatch):
    import json

    out = tmp_path / "o.nc"
    seen = []
    real = executor.evaluate_rows

    def spy(*args, **kwargs):
        seen.append(json.loads((tmp_path / "o.nc.lock").read_text())["pid"])
        return real(*args, **kwargs)
    monkeypatch.setattr(executor, "evaluate_rows", spy)
    workbench.run_study(parse_study(TINY), output=out)
    assert seen and set(seen) == {os.getpid()}
    assert not (tmp_path / "o.nc.lock").exists()


# ---------------------------------------------------------------------------------------
# 6. clean-up and an honest summary
# ---------------------------------------------------------------------------------------


def test_stale_temporary_files_of_this_output_are_removed(tiny, tmp_path, haor):
    out = tmp_path / "o.nc"
    stale = [tmp_path / ".o.nc.abcd1234.tmp", tmp_path / "o.nc.partial" / "chunk_000000.npz.tmp"]
    other = tmp_path / ".other.nc.abcd1234.tmp"  # another output's: kept
    (tmp_path / "o.nc.partial").mkdir()
    # what a killed run leaves: half a netCDF/HDF5 archive, half a chunk (a zip file)
    stale[0].write_bytes(b"\x89HDF\r\n\x1a\nhalf")
    stale[1].write_bytes(b"PK\x03\x04half")
    other.write_bytes(b"\x89HDF\r\n\x1a\nhalf")
    code, _, err = haor("run", tiny, "-o", out)
    assert code == 0, err
    assert "removed 2 temporary file(s)" in err
    assert not any(p.exists() for p in stale) and other.exists()


def test_archives_get_the_users_normal_file_mode(tmp_path):
    old = os.umask(0o022)
    try:
        workbench.run_study(parse_study(TINY), output=tmp_path / "o.nc")
    finally:
        os.umask(old)
    assert (tmp_path / "o.nc").stat().st_mode & 0o777 == 0o644


def test_the_summary_of_a_resume_counts_reused_and_computed(tmp_path, monkeypatch, capsys):
    from workbench.run.execution import assemble

    study = parse_study(TINY.replace("samples = 16", "samples = 64"))  # 256 rows
    out = tmp_path / "o.nc"
    real = executor.evaluate_rows
    calls = []

    def stop_after_two(*args, **kwargs):
        calls.append(1)
        if len(calls) > 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)
    monkeypatch.setattr(executor, "evaluate_rows", stop_after_two)
    with pytest.raises(KeyboardInterrupt):
        workbench.run_study(study, output=out, chunk_size=64)
    monkeypatch.setattr(executor, "evaluate_rows", real)
    ds = workbench.run_study(study, output=out, chunk_size=64)
    assert ds.attrs["evaluations_reused"] == 128 and ds.attrs["evaluations_computed"] == 128
    line = assemble.summary_line(ds, 1.0)
    assert "256 evaluations: 128 reused from the checkpoint, 128 computed" in line
    rate = 128 / float(ds.attrs["timing_evaluate_s"])
    assert f"{rate:,.0f} evaluations/s" in line


# ---------------------------------------------------------------------------------------
# 8. show / report on a NetCDF that is not a workbench archive
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("command", ["show", "report"])
def test_show_and_report_refuse_a_netcdf_that_is_not_an_archive(tmp_path, haor, command):
    import xarray as xr

    path = tmp_path / "other.nc"
    xr.Dataset({"t": ("x", np.arange(3.0))}).to_netcdf(path)
    code, _, err = haor(command, path)
    one_line_error(code, err, "other.nc", "not a workbench archive")
    assert not (tmp_path / "other").exists()
    (tmp_path / "text.nc").write_text("not netcdf")
    code, _, err = haor(command, tmp_path / "text.nc")
    one_line_error(code, err, "text.nc", "not a NetCDF archive")


# ---------------------------------------------------------------------------------------
# 9. overwriting
# ---------------------------------------------------------------------------------------


def test_an_archive_of_another_study_is_replaced_only_with_overwrite(tiny, tmp_path, study_file,
                                                                      haor):
    out = tmp_path / "o.nc"
    code, _, err = haor("run", tiny, "-o", out, "--quiet")
    assert code == 0, err
    first = out.stat().st_mtime_ns
    code, _, err = haor("run", tiny, "-o", out, "--quiet")  # the same study: replaced
    assert code == 0, err and out.stat().st_mtime_ns != first
    other = study_file(TINY.replace("seed = 1", "seed = 2"), "other.toml")
    before = out.read_bytes()
    code, _, err = haor("run", other, "-o", out, "--quiet")
    one_line_error(code, err, "o.nc", "another study", "--overwrite")
    assert out.read_bytes() == before
    code, _, err = haor("run", other, "-o", out, "--quiet", "--overwrite")
    assert code == 0, err
    assert workbench.open_archive(out).attrs["seed"] == 2


def test_a_file_that_is_not_an_archive_is_not_clobbered(tiny, tmp_path, haor,
                                                        no_evaluation):
    out = tmp_path / "data.nc"
    out.write_text("precious")
    code, _, err = haor("run", tiny, "-o", out, "--quiet")
    one_line_error(code, err, "data.nc", "not a workbench archive", "--overwrite")
    assert out.read_text() == "precious"


# ---------------------------------------------------------------------------------------
# 10. --version, help, tables that fit 100 columns
# ---------------------------------------------------------------------------------------


def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.startswith("haor ")


def test_help_imports_no_numerical_library():
    """`haor --help` and argument parsing import only what they need (start-up time)."""
    import subprocess
    import sys

    code = ("import sys, workbench.cli as c; c.build_parser(); "
            "print(sorted(m for m in ('numpy', 'scipy', 'xarray', 'numba', 'pandas') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_every_argument_has_help():
    import argparse

    parser = cli.build_parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, sub in [("haor", parser), *subs.choices.items()]:
        for action in sub._actions:
            if isinstance(action, argparse._SubParsersAction):
                continue
            assert action.help, f"haor {name}: {action.dest} has no help text"


@pytest.mark.parametrize("command", ["parameters", "outputs", "models"])
def test_tables_fit_100_columns_unless_wide(haor, command, monkeypatch):
    from workbench import models

    if command == "models":  # a user's model with a long description wraps too
        models.register_model("wordy-test-model", lambda x: {"y": x}, inputs={"x": (0, 1)},
                              outputs=["y"], description="a very long description " * 10)
    try:
        code, out, _ = haor(command)
    finally:
        models.unregister_model("wordy-test-model")
    assert code == 0
    assert max(len(line) for line in out.splitlines()) <= 100, command
    if command == "parameters":
        for name in workbench.haor.registry.INPUTS:  # nothing lost to the wrapping
            assert name in out
        code, wide, _ = haor(command, "--wide")
        assert max(len(line) for line in wide.splitlines()) > 100


def test_one_wall_time_everywhere_and_the_write_time_reaches_the_file(tmp_path, capsys):
    out = tmp_path / "o.nc"
    ds = workbench.run_study(parse_study(TINY), output=out, quiet=False)
    err = capsys.readouterr().err
    stored = workbench.open_archive(out).attrs
    assert stored["wall_time_s"] == ds.attrs["wall_time_s"]
    assert stored["timing_write_s"] == ds.attrs["timing_write_s"] >= 0
    assert f"{ds.attrs['wall_time_s']:.2f} s in all" in err


def test_an_endless_or_huge_study_file_is_refused(study_file, haor):
    code, _, err = haor("validate", "/dev/zero")
    one_line_error(code, err, "/dev/zero", "not a study file")
    big = study_file(TINY + "# " + "x" * 2**21 + "\n", "big.toml")
    code, _, err = haor("validate", big)
    one_line_error(code, err, "big.toml", "larger than 1 MB")


@pytest.mark.slow
def test_a_lognormal_whose_tail_outside_the_range_is_negligible_is_accepted_and_runs(tmp_path):
    # issue 13's example: lognormal capture_area_m2 against its range (0, 1e4]
    text = TINY + ('[parameters.capture_area_m2]\ndistribution = "lognormal"\n'
                   'mu = -3.0\nsigma = 0.2\n')
    with pytest.warns(UserWarning, match="capture_area_m2: lognormal.*probability 0.*accepted"):
        study = parse_study(text)
    ds = workbench.run_study(study)
    assert (ds["status"] != workbench.specs.STATUS["invalid-input"]).all()
    with pytest.raises(StudyError, match="outside the range is .*more than the 1e-09 accepted"):
        parse_study(text.replace("sigma = 0.2", "sigma = 2.5"))


def test_the_chunk_size_is_a_rule_of_the_rows_not_a_timing_probe(monkeypatch):
    """Every row is evaluated once, in its chunk: no probe evaluation chooses the chunks
    (a steady output is one value a row: the default chunk size)."""
    study = parse_study(TINY.replace("samples = 16", "samples = 16384"))  # 65536 rows
    calls = []
    real = executor.evaluate_rows

    def spy(model, fixed, names, values, outputs):
        calls.append(len(values))
        return real(model, fixed, names, values, outputs)
    monkeypatch.setattr(executor, "evaluate_rows", spy)
    ds = workbench.run_study(study)
    assert ds.attrs["chunk_size"] == executor.DEFAULT_CHUNK_SIZE
    assert sum(calls) == ds.sizes["sample"] == 65536 and calls == [65536]


# ---------------------------------------------------------------------------------------
# evaluate: the type of every input is checked and named
# ---------------------------------------------------------------------------------------

NOT_A_NUMBER = "input 'mass_kg': expected a real number or an array of real numbers, got "


@pytest.mark.parametrize("inputs, message", [
    ({"mass_kg": True}, NOT_A_NUMBER + "bool True"),  # numpy would take it as 1 kg
    ({"mass_kg": np.bool_(False)}, NOT_A_NUMBER + "bool False"),
    ({"mass_kg": [True, False]}, NOT_A_NUMBER + "list [True, False]"),
    ({"mass_kg": "abc"}, NOT_A_NUMBER + "str 'abc'"),
    ({"mass_kg": "20"}, NOT_A_NUMBER + "str '20'"),  # a string is not a number
    ({"mass_kg": b"20"}, NOT_A_NUMBER + "bytes b'20'"),
    ({"mass_kg": 20 + 1j}, NOT_A_NUMBER + "complex (20+1j)"),
    ({"mass_kg": np.array([20.0, 21.0], dtype=complex)},
     NOT_A_NUMBER + "an array of dtype complex128"),
    ({"mass_kg": None}, NOT_A_NUMBER.replace(", got ", " ((0, 1e+06] kg), got ") + "None"),
    ({"mass_kg": np.array([20.0, 21.0], dtype=object)}, NOT_A_NUMBER + "an array of dtype object"),
    ({"mass_kg": [20.0, None]}, NOT_A_NUMBER + "list [20.0, None]"),
    ({"mass_kg": [[20.0], [21.0, 22.0]]}, NOT_A_NUMBER + "list [[20.0], [21.0, 22.0]]"),
    ({"mass_kg": np.inf}, "input 'mass_kg' = inf is outside (0, 1e+06] kg"),
    ({"mass_kg": [20.0, -np.inf]},
     "input 'mass_kg' = -inf is outside (0, 1e+06] kg (1 of 2 samples)"),
    ({"mass_kg": [np.inf, -1.0, np.nan]}, "offending values from -1 to inf and 1 NaN"),
    ({"mass_kg": np.nan}, "input 'mass_kg' = nan is outside (0, 1e+06] kg"),
    ({"atmosphere": 1}, "input 'atmosphere' is a setting: expected one string (one of 'tropical'"),
    ({"atmosphere": None}, "input 'atmosphere' is a setting: expected one string"),
    ({"thrust": True}, "input 'thrust' is a setting: expected one string (one of 'paper', "
                       "'energy', 'ramjet'), got bool True"),
    ({"preset": 3}, "input 'preset' is a setting: expected one string (one of 'realistic', "
                    "'paper'), got int 3"),
    ({"centrifugal_relief": 1}, "input 'centrifugal_relief': expected true or false (a bool), "
                                "got int 1"),
    ({"centrifugal_relief": "yes"}, "got str 'yes'"),
])
def test_evaluate_refuses_inputs_of_the_wrong_type_naming_them(inputs, message):
    with pytest.raises(ValueError) as info:
        workbench.evaluate(["sustainable_mach"], **inputs)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("value", [20, 20.0, np.float32(20.0), np.int64(20), [20, 21],
                                   np.array([20.0, 21.0]), np.array(20.0)])
def test_evaluate_takes_real_numbers_of_any_numeric_type(value):
    """Integers, floats and numeric arrays give the same numbers as the float value."""
    got = workbench.evaluate(["sustainable_mach"], mass_kg=value)
    ref = workbench.evaluate(["sustainable_mach"], mass_kg=np.asarray(value, dtype=float))
    np.testing.assert_array_equal(got["sustainable_mach"].values, ref["sustainable_mach"].values)
    assert got.sizes["sample"] == np.size(value)


def test_evaluate_takes_none_for_an_optional_input():
    """None means "computed by the model" where the input is optional (energy_density)."""
    a = workbench.evaluate(["sustainable_mach"], energy_density=None)
    b = workbench.evaluate(["sustainable_mach"])
    np.testing.assert_array_equal(a["sustainable_mach"].values, b["sustainable_mach"].values)


# ---------------------------------------------------------------------------------------
# sweeps: the disk space and time-sized chunks of a run
# ---------------------------------------------------------------------------------------

SWEEP = textwrap.dedent("""
    [study]
    name = "tiny-sweep"
    method = "sweep"
    samples = 8
    seed = 2
    outputs = ["log10(thrust_to_drag)"]
    sweep_method = "montecarlo"
    [sweep]
    atmosphere = ["tropical", "us-standard"]
    altitude_km = [25.0, 30.0]
""") + uniform(**DRAG_AND_EFFICIENCY)


def test_a_sweep_that_cannot_fit_the_disk_is_refused_before_computing(tmp_path, study_file, haor,
                                                                      monkeypatch,
                                                                      no_evaluation):
    import shutil

    study = study_file(SWEEP, "sweep.toml")
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(shutil, "disk_usage", lambda p: type(usage)(usage.total, usage.used, 10))
    code, _, err = haor("run", study, "-o", tmp_path / "s.nc", "--quiet")
    one_line_error(code, err, "chunk files need", "10 bytes free", "s.nc")
    assert not (tmp_path / "s.nc").exists()


def test_a_sweep_in_small_chunks_gives_the_same_numbers(tmp_path, monkeypatch):
    from workbench.run.driver import run_sweep

    whole = run_sweep(parse_study(SWEEP))  # 2 groups of 2 x 8 rows: one chunk each
    assert whole.attrs["chunk_size"] == executor.DEFAULT_CHUNK_SIZE
    rows = []
    real = executor.evaluate_rows

    def spy(model, fixed, names, values, outputs):
        rows.append(len(values))
        return real(model, fixed, names, values, outputs)
    monkeypatch.setattr(executor, "evaluate_rows", spy)
    chunked = workbench.run_study(parse_study(SWEEP), output=tmp_path / "s.nc", chunk_size=4)
    assert chunked.attrs["chunk_size"] == 4 and rows and max(rows) <= 4
    assert sum(rows) == 2 * 16
    assert np.unique(whole["log10_thrust_to_drag"].values).size == 2 * 2 * 8  # all differ
    for name in ("log10_thrust_to_drag", "status", "quantile_value", "mean", "inputs"):
        np.testing.assert_array_equal(chunked[name].values, whole[name].values)
