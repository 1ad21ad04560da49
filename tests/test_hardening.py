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
from workbench.execution import executor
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


def haor(capsys, *args):
    """Run ``haor ARGS`` in this process; return (exit code, stdout, stderr)."""
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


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
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


# ---------------------------------------------------------------------------------------
# 1. tracebacks -> one-line messages
# ---------------------------------------------------------------------------------------


def test_deeply_nested_toml_is_a_study_error(tmp_path, capsys):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(StudyError, match="nested too deeply"):
        workbench.study.load_study(deep)
    code, _, err = haor(capsys, "validate", deep)
    one_line_error(code, err, "deep.toml", "nested too deeply")


def test_too_long_study_name_is_refused_by_validate(tmp_path, capsys):
    path = tmp_path / "long.toml"
    path.write_text(TINY.replace('name = "tiny"', f'name = "{"x" * 300}"'))
    code, _, err = haor(capsys, "validate", path)
    one_line_error(code, err, "study.name", "300 characters", "at most 128")


def test_too_long_output_name_is_refused_before_computing(tiny, tmp_path, capsys,
                                                          no_evaluation):
    code, _, err = haor(capsys, "run", tiny, "-o", tmp_path / ("y" * 250 + ".nc"), "--quiet")
    one_line_error(code, err, "too long", "shorter name")


def test_output_under_a_file_is_refused_before_computing(tiny, tmp_path, capsys,
                                                         no_evaluation):
    (tmp_path / "afile").write_text("x")
    code, _, err = haor(capsys, "run", tiny, "-o", tmp_path / "afile" / "x.nc", "--quiet")
    one_line_error(code, err, "afile", "is not a folder")


def test_read_only_output_folder_is_refused_before_computing(tiny, tmp_path, capsys,
                                                             no_evaluation, monkeypatch):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    if os.geteuid() == 0:  # root writes anywhere: make os.access answer as for a user
        real = os.access
        monkeypatch.setattr(os, "access", lambda p, mode, **k: False if str(p) == str(folder)
                            else real(p, mode, **k))
    code, _, err = haor(capsys, "run", tiny, "-o", folder / "x.nc", "--quiet")
    one_line_error(code, err, str(folder), "not writable")


@pytest.mark.parametrize("errno_, words", [
    (errno.EACCES, ("permission denied", "choose a folder")),
    (errno.ENOSPC, ("no space left", "free some")),
    (errno.ENAMETOOLONG, ("file name too long",)),
    (errno.EROFS, ("read-only",)),
])
def test_every_os_error_is_one_line(capsys, monkeypatch, errno_, words):
    def fail(args):
        raise OSError(errno_, os.strerror(errno_), "/some/where.nc")
    monkeypatch.setattr(cli, "_cmd_parameters", fail)
    code, _, err = haor(capsys, "parameters")
    one_line_error(code, err, "/some/where.nc", *words)


def test_full_disk_while_saving_a_chunk_keeps_the_others(tiny, tmp_path, capsys, monkeypatch):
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
    code, _, err = haor(capsys, "run", tiny, "-o", out, "--chunk-size", "16", "--quiet")
    one_line_error(code, err, "no space left", "chunks are kept", "o.nc.partial",
                   "run the same command again")
    assert len(list((tmp_path / "o.nc.partial").glob("chunk_*.npz"))) == 2
    assert not list((tmp_path / "o.nc.partial").glob("*.tmp"))


def test_hdf_error_during_the_archive_write_says_disk_space(tiny, tmp_path, capsys,
                                                            monkeypatch):
    import shutil
    import xarray as xr

    from workbench import archive

    def to_netcdf(self, path, *args, **kwargs):
        with open(path, "wb") as fh:
            fh.write(b"\0" * 1000)
        raise RuntimeError("NetCDF: HDF error")
    monkeypatch.setattr(xr.Dataset, "to_netcdf", to_netcdf)
    usage = shutil.disk_usage("/")
    monkeypatch.setattr(archive.shutil, "disk_usage",
                        lambda p: type(usage)(usage.total, usage.total, 0))
    out = tmp_path / "o.nc"
    code, _, err = haor(capsys, "run", tiny, "-o", out, "--quiet")
    one_line_error(code, err, "no space left", "o.nc", "0 bytes free", "chunks are kept")
    assert not out.exists() and not list(tmp_path.glob(".o.nc.*"))
    assert list((tmp_path / "o.nc.partial").glob("chunk_*.npz"))


def test_report_into_an_existing_file_is_refused(tmp_path, capsys):
    ds = workbench.run_study(parse_study(TINY), output=tmp_path / "a.nc")
    ds.close()
    (tmp_path / "taken").write_text("x")
    code, _, err = haor(capsys, "report", tmp_path / "a.nc", "-o", tmp_path / "taken")
    one_line_error(code, err, "taken", "not a folder")


@pytest.mark.parametrize("args, words", [
    (("--speed-step", "0"), ("--speed-step", "positive")),
    (("--speed-step", "-5"), ("--speed-step", "positive")),
    (("--speed-step", "nan"), ("--speed-step", "positive")),
    (("--max-speed", "1e12"), ("--max-speed", "rows", "raise --speed-step")),
    (("--max-speed", "inf"), ("--max-speed", "finite")),
    (("--max-speed", "-1"), ("--max-speed",)),
])
def test_envelope_table_arguments_are_checked_before_any_evaluation(capsys, monkeypatch,
                                                                    args, words):
    import workbench.core

    monkeypatch.setattr(workbench.core, "evaluate",
                        lambda *a, **k: pytest.fail("evaluated before checking"))
    code, _, err = haor(capsys, "envelope", *args)
    one_line_error(code, err, *words)


# ---------------------------------------------------------------------------------------
# 2. a study file never chooses where work goes
# ---------------------------------------------------------------------------------------


def test_a_study_file_cannot_name_a_scheduler(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(TINY + '[execution]\nscheduler = "tcp://203.0.113.1:8786"\n')
    code, _, err = haor(capsys, "validate", path)
    one_line_error(code, err, "execution.scheduler", "--scheduler", "DASK_SCHEDULER_ADDRESS")


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_is_one_line_within_seconds(tiny, tmp_path, capsys,
                                                             monkeypatch, no_evaluation):
    import time

    monkeypatch.setenv("HAOR_SCHEDULER_TIMEOUT", "2")
    address = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.perf_counter()
    code, _, err = haor(capsys, "run", tiny, "-o", tmp_path / "o.nc", "--scheduler", address,
                        "--quiet")
    assert time.perf_counter() - t0 < 30
    one_line_error(code, err, address, "cannot reach the dask scheduler", "within 2 s")


def test_the_scheduler_comes_from_the_environment(tiny, tmp_path, capsys, monkeypatch,
                                                  no_evaluation):
    from workbench.runner import scheduler_address

    monkeypatch.setenv("HAOR_SCHEDULER_TIMEOUT", "1")
    address = f"tcp://127.0.0.1:{_free_port()}"
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", address)
    assert scheduler_address() == address
    assert scheduler_address("tcp://given:1") == "tcp://given:1"
    assert scheduler_address(None, workers=2) is None  # --workers: a local cluster
    code, _, err = haor(capsys, "run", tiny, "-o", tmp_path / "o.nc", "--quiet")
    one_line_error(code, err, address, "DASK_SCHEDULER_ADDRESS")


def test_workers_are_capped_by_the_cores(monkeypatch):
    monkeypatch.setattr(executor, "available_cores", lambda: 2)
    with pytest.warns(UserWarning, match="workers = 100000 is more than the 2 core"):
        assert executor.capped_workers(100000) == 2
    assert executor.capped_workers(2) == 2
