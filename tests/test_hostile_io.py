"""Issue 30: the hostile user's inputs, class by class.

* **No one else gets in**: the local dask cluster of ``--workers N`` refuses a client
  without its certificate; its processes never import from the current folder; text from a
  study file or an archive reaches the terminal with its control characters escaped.
* **Writes that never follow a link**: symbolic links planted at the archive path or in the
  report folder are refused, and the files they point to are untouched.
* **Readers that bound their work**: FIFOs, devices, foreign, truncated and crafted files
  given to ``show``, ``report``, ``analyse``, ``run`` and ``validate`` get one line naming
  the file and what was expected, exit code 2, no traceback, no hang.

Archives are built with the real command line (``haor run``), never by hand; crafted ones
are real archives with their attributes or dimensions changed.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from helpers import ishigami_study

ROOT = Path(__file__).resolve().parent.parent

#: Escape sequences a terminal acts on: clear the screen, set the title, write the clipboard
#: (OSC 52), a C1 CSI, a carriage return that overwrites the line, a bidi override.
HOSTILE_TEXT = ["\x1b[2J\x1b[H", "\x1b]0;pwned\x07", "\x1b]52;c;ZXZpbA==\x07", "\x9b31m",
                "safe\rEVIL", "\u202egnp.exe"]

#: Characters that must never reach the terminal raw.
UNSAFE = ["\x1b", "\x07", "\x9b", "\r", "\u202e"]


def one_line_error(code: int, err: str, *words: str) -> None:
    """Exit code 2 and one ``haor: error:`` line holding ``words``, no traceback."""
    assert code == 2, err
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("haor: error:"), err
    for word in words:
        assert word in err, (word, err)


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string, every control character as a ``\\uXXXX`` escape."""
    return '"' + "".join(f"\\u{ord(c):04x}" if ord(c) < 0x20 or 0x7f <= ord(c) < 0xa0
                         or c in '"\\' else c for c in text) + '"'


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    """A small Sobol' archive of the Ishigami function written by ``haor run``."""
    from workbench import cli

    folder = tmp_path_factory.mktemp("hostile")
    study = folder / "study.toml"
    study.write_text(ishigami_study("sobol", 16))
    out = folder / "sobol.nc"
    assert cli.main(["run", str(study), "-o", str(out), "--quiet"]) == 0
    return out


def crafted(archive: Path, tmp_path: Path, edit, name: str = "crafted.nc") -> Path:
    """A copy of ``archive`` in ``tmp_path`` changed by ``edit(netCDF4.Dataset)``."""
    import netCDF4

    path = tmp_path / name
    path.write_bytes(archive.read_bytes())
    with netCDF4.Dataset(path, "a") as nc:
        edit(nc)
    return path


# ---------------------------------------------------------------------------------------
# No one else gets in
# ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("text", HOSTILE_TEXT)
def test_terminal_text_escapes_what_a_terminal_acts_on(text):
    from workbench.messages import terminal_text

    shown = terminal_text(f"a\t{text}\nb")
    assert not any(c in shown for c in UNSAFE), repr(shown)
    assert shown.startswith("a\t") and shown.endswith("\nb")  # tab and newline kept


@pytest.mark.parametrize("text", HOSTILE_TEXT)
def test_a_hostile_study_description_is_printed_escaped(text, tmp_path, haor):
    study = tmp_path / "study.toml"
    study.write_text(ishigami_study("sobol", 16, description="x").replace(
        'description = "x"', f"description = {toml_string(text)}"))
    for args in (("validate", study), ("run", study, "-o", tmp_path / "a.nc", "--quiet"),
                 ("show", tmp_path / "a.nc")):
        code, out, err = haor(*args)
        assert code == 0, err
        assert not any(c in out + err for c in UNSAFE), (args, out)
    assert "\\x" in out or "\\u202e" in out, out  # shown escaped, not dropped


@pytest.mark.parametrize("attribute", ["study_name", "study_description", "method", "seed",
                                       "samples"])
def test_hostile_archive_attributes_are_printed_escaped(archive, tmp_path, haor, attribute):
    text = "".join(HOSTILE_TEXT)
    path = crafted(archive, tmp_path, lambda nc: nc.setncattr(attribute, text))
    code, out, err = haor("show", path)
    assert not any(c in out + err for c in UNSAFE), (out, err)
    if code == 0:
        assert "\\x1b]52;c;" in out, out
    else:
        one_line_error(code, err, str(path))


def test_a_hostile_error_message_is_printed_escaped(tmp_path, haor):
    study = tmp_path / "study.toml"
    study.write_text(ishigami_study("sobol", 16).replace(
        '[model]\nname = "ishigami"', '[model]\nname = "ishi\\u001b]52;c;eA==\\u0007"'))
    code, out, err = haor("validate", study)
    assert code == 2 and "\x1b" not in err and "\x07" not in err, err
    assert "\\x1b]52;c;eA==\\x07" in err


@pytest.mark.slow
def test_the_local_cluster_refuses_a_client_without_its_certificate():
    from dask.distributed import Client

    from workbench.run.execution.executor import local_cluster

    with local_cluster(1) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://127.0.0.1:"), address
        workers = list(cluster.scheduler_info["workers"])
        assert workers and all(w.startswith("tls://127.0.0.1:") for w in workers), workers
        with Client(cluster) as owner:  # the owner's client holds the certificate
            assert owner.submit(sum, [1, 2]).result() == 3
        # another local process: each attempt must fail at the handshake
        proc = subprocess.run([sys.executable, "-P", "-c", INTRUDER, address, *workers],
                              text=True, capture_output=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    results = proc.stdout.split()
    assert len(results) == 3 + len(workers) and set(results) == {"refused"}, proc.stdout


#: A client without the cluster's certificate, trying the scheduler (no certificate, plain
#: TCP, a certificate of its own) and every worker, each time asking for its identity (the
#: first message of any dask client): prints ``refused`` or ``connected`` for each.
INTRUDER = textwrap.dedent("""
    import asyncio, sys
    from dask.distributed import Security
    from distributed.comm import connect

    async def attempt(address, security):
        kwargs = security.get_connection_args("client") if security else {}
        try:
            comm = await asyncio.wait_for(connect(address, timeout=3, **kwargs), 10)
            await comm.write({"op": "identity"})
            await asyncio.wait_for(comm.read(), 5)
            return "connected"
        except Exception:
            return "refused"

    scheduler, workers = sys.argv[1], sys.argv[2:]
    tries = [(scheduler, None), (scheduler.replace("tls://", "tcp://"), None),
             (scheduler, Security.temporary())] + [(w, Security.temporary()) for w in workers]
    for address, security in tries:
        print(asyncio.run(attempt(address, security)), flush=True)
""")


PLANTED = {"multiprocessing": "multiprocessing/__init__.py", "workbench": "workbench/__init__.py"}


@pytest.mark.slow
@pytest.mark.parametrize("package", sorted(PLANTED))
def test_no_process_imports_from_the_current_folder(package, tmp_path):
    """A package planted in the current folder is never imported by ``haor run
    --workers 2`` (the driver started as the console script starts it, the workers by
    dask's spawn): it would write a marker file."""
    cwd, marker = tmp_path / "cwd", tmp_path / "marker"
    (cwd / package).mkdir(parents=True)
    (cwd / PLANTED[package]).write_text(f"open({str(marker)!r}, 'w').write('imported')\n")
    (cwd / "study.toml").write_text(ishigami_study("sobol", 16))
    script = tmp_path / "bin" / "haor"  # what pip's console script does
    script.parent.mkdir()
    script.write_text("import sys\nfrom workbench.cli import main\n"
                      "if __name__ == '__main__':\n    sys.exit(main())\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("PYTHONSAFEPATH", None)
    proc = subprocess.run([sys.executable, str(script), "run", "study.toml", "-o", "out.nc",
                           "--workers", "2", "--quiet"], cwd=cwd, env=env, text=True,
                          capture_output=True, timeout=300)
    assert not marker.exists(), "the planted package was imported"
    assert proc.returncode == 0, proc.stderr
    assert (cwd / "out.nc").is_file()
    assert "PYTHONSAFEPATH" not in os.environ


# ---------------------------------------------------------------------------------------
# Writes that never follow a link or touch what they did not create
# ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("member", ["report.html", "sobol_indices.png", "convergence.png"])
def test_a_link_planted_in_the_report_folder_is_refused(archive, tmp_path, haor, member):
    outside = tmp_path / "precious.txt"
    outside.write_text("keep me")
    out = tmp_path / "report"
    out.mkdir()
    (out / member).symlink_to(outside)
    code, _, err = haor("report", archive, "-o", out)
    one_line_error(code, err, member, "symbolic link")
    assert outside.read_text() == "keep me"
    assert sorted(p.name for p in out.iterdir()) == [member]  # nothing drawn, nothing left


def test_a_report_folder_that_is_a_link_is_refused(archive, tmp_path, haor):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "report").symlink_to(elsewhere)
    code, _, err = haor("report", archive, "-o", tmp_path / "report")
    one_line_error(code, err, "report", "symbolic link")
    assert list(elsewhere.iterdir()) == []


def test_a_fifo_in_the_report_folder_is_refused_without_blocking(archive, tmp_path, haor):
    out = tmp_path / "report"
    out.mkdir()
    os.mkfifo(out / "report.html")
    with alarm(30):
        code, _, err = haor("report", archive, "-o", out)
    one_line_error(code, err, "report.html", "FIFO")


def test_the_report_replaces_its_own_regular_files(archive, tmp_path, haor):
    out = tmp_path / "report"
    assert haor("report", archive, "-o", out)[0] == 0
    first = {p.name: p.stat().st_ino for p in out.iterdir()}
    assert "report.html" in first and "sobol_indices.png" in first
    assert haor("report", archive, "-o", out)[0] == 0
    second = {p.name: p.stat().st_ino for p in out.iterdir()}
    assert second.keys() == first.keys()  # no temporary file left behind
    assert all(second[k] != first[k] for k in first)  # each one new, renamed into place


@pytest.mark.parametrize("target", ["file", "folder", "missing"])
def test_a_link_at_the_archive_path_is_refused(tmp_path, haor, target):
    outside = tmp_path / "outside"
    if target == "file":
        outside.write_text("keep me")
    elif target == "folder":
        outside.mkdir()
    study = tmp_path / "study.toml"
    study.write_text(ishigami_study("sobol", 16))
    link = tmp_path / "out.nc"
    link.symlink_to(outside)
    code, _, err = haor("run", study, "-o", link, "--quiet")
    one_line_error(code, err, "out.nc", "symbolic link")
    assert link.is_symlink()
    if target == "file":
        assert outside.read_text() == "keep me"
    elif target == "folder":
        assert list(outside.iterdir()) == []
    else:
        assert not outside.exists()


def test_a_link_planted_at_the_archive_path_during_the_run_is_refused(tmp_path, haor,
                                                                       monkeypatch):
    from workbench.archive import io

    outside = tmp_path / "outside"
    outside.write_text("keep me")
    link = tmp_path / "out.nc"
    write = io._write_variables

    def plant_then_write(*args, **kwargs):  # an attacker, while the archive is written
        link.symlink_to(outside)
        return write(*args, **kwargs)

    monkeypatch.setattr(io, "_write_variables", plant_then_write)
    study = tmp_path / "study.toml"
    study.write_text(ishigami_study("sobol", 16))
    code, _, err = haor("run", study, "-o", link, "--quiet")
    one_line_error(code, err, "out.nc", "symbolic link")
    assert outside.read_text() == "keep me" and link.is_symlink()
    assert not list(tmp_path.glob(".out.nc.*.tmp"))  # its temporary file removed


def test_write_file_never_writes_through_a_link(tmp_path):
    from workbench.archive import write_file

    outside = tmp_path / "outside"
    outside.write_text("keep me")
    (tmp_path / "f").symlink_to(outside)
    with pytest.raises(ValueError, match="symbolic link"):
        write_file(tmp_path / "f", b"evil", "report file")
    assert outside.read_text() == "keep me"
    write_file(tmp_path / "g", b"data")
    assert (tmp_path / "g").read_bytes() == b"data"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f", "g", "outside"]


# ---------------------------------------------------------------------------------------
# Readers that bound their work
# ---------------------------------------------------------------------------------------

class alarm:
    """Fail instead of hanging: SIGALRM after ``seconds`` interrupts a blocked open."""

    def __init__(self, seconds: int):
        self.seconds = seconds

    def __enter__(self):
        import signal

        def hung(signum, frame):
            raise AssertionError(f"still blocked after {self.seconds} s")
        self.previous = signal.signal(signal.SIGALRM, hung)
        signal.alarm(self.seconds)

    def __exit__(self, *exc):
        import signal

        signal.alarm(0)
        signal.signal(signal.SIGALRM, self.previous)


READERS = [("show",), ("report", "-o", "{tmp}/report"),
           ("analyse", "--method", "delta", "-o", "{tmp}/analysis.nc")]


def reader_args(command: tuple, path: Path, tmp_path: Path) -> list[str]:
    return [command[0], str(path), *(a.format(tmp=tmp_path) for a in command[1:])]


@pytest.mark.parametrize("command", READERS, ids=lambda c: c[0])
@pytest.mark.parametrize("kind", ["fifo", "device", "folder"])
def test_a_reader_refuses_a_file_that_is_not_regular_without_opening_it(command, kind,
                                                                         tmp_path, haor):
    path = {"device": Path("/dev/zero"), "folder": tmp_path / "folder.nc"}.get(
        kind, tmp_path / "fifo.nc")
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    with alarm(30):
        code, _, err = haor(*reader_args(command, path, tmp_path))
    one_line_error(code, err, str(path), {"fifo": "FIFO", "device": "device",
                                          "folder": "directory"}[kind])


@pytest.mark.parametrize("command", ["validate", "run"])
def test_a_fifo_as_the_study_file_is_refused_without_blocking(command, tmp_path, haor):
    os.mkfifo(tmp_path / "study.toml")
    with alarm(30):
        code, _, err = haor(command, tmp_path / "study.toml")
    one_line_error(code, err, "study.toml", "FIFO", "not a study file")


def _huge_dimension(nc):
    nc.createDimension("rows", 10**12)
    nc.createVariable("big", "f8", ("rows",), chunksizes=(1024,))


def _huge_unlimited(nc):
    nc.createDimension("rows", None)
    nc.createVariable("big", "f8", ("rows",))[10**12 - 1] = 1.0  # one chunk written


def _compound(nc):
    pair = nc.createCompoundType(np.dtype([("a", "f8"), ("b", "i4")]), "pair")
    nc.createVariable("pairs", pair, ("sample",))


def _vlen(nc):
    ragged = nc.createVLType(np.float64, "ragged_t")
    nc.createVariable("ragged", ragged, ("sample",))


#: Real archives changed one way each: (edit of the netCDF4.Dataset, words of the message).
CRAFTED = {
    "10^12 rows": (_huge_dimension, ["'big'", "8 TB", "truncated or crafted"]),
    "10^12 unlimited rows": (_huge_unlimited, ["'big'", "8 TB", "truncated or crafted"]),
    "compound type": (_compound, ["'pairs'", "compound type"]),
    "variable-length type": (_vlen, ["'ragged'", "variable-length type"]),
    "no workbench_version": (lambda nc: nc.delncattr("workbench_version"),
                             ["workbench_version"]),
    "samples an array": (lambda nc: nc.setncattr("samples", np.arange(3)),
                         ["'samples'", "not an integer"]),
    "samples a text": (lambda nc: nc.setncattr("samples", "16; rm -rf"),
                       ["'samples'", "not an integer"]),
    "seed a float": (lambda nc: nc.setncattr("seed", 7.5), ["'seed'", "not an integer"]),
}


@pytest.mark.parametrize("command", READERS[:2], ids=lambda c: c[0])
@pytest.mark.parametrize("case", sorted(CRAFTED))
def test_a_crafted_archive_is_one_line_naming_the_file(archive, tmp_path, haor, command, case):
    edit, words = CRAFTED[case]
    path = crafted(archive, tmp_path, edit)
    assert path.stat().st_size < 200_000  # what a reader must not trust
    with alarm(60):
        code, _, err = haor(*reader_args(command, path, tmp_path))
    one_line_error(code, err, str(path), *words)
    assert not (tmp_path / "report").exists()


@pytest.mark.parametrize("case", ["10^12 rows", "compound type", "variable-length type"])
def test_analyse_refuses_a_crafted_archive_before_reading(archive, tmp_path, haor, case):
    edit, words = CRAFTED[case]
    path = crafted(archive, tmp_path, edit)
    with alarm(60):
        code, _, err = haor(*reader_args(READERS[2], path, tmp_path))
    one_line_error(code, err, str(path), *words)
    assert not (tmp_path / "analysis.nc").exists()


@pytest.mark.parametrize("command", READERS, ids=lambda c: c[0])
@pytest.mark.parametrize("cut", [0, 7, 4096, 0.5, 0.9])
def test_a_truncated_archive_is_one_line_naming_the_file(archive, tmp_path, haor, command, cut):
    data = archive.read_bytes()
    path = tmp_path / "truncated.nc"
    path.write_bytes(data[:int(cut * len(data)) if isinstance(cut, float) else cut])
    with alarm(60):
        code, _, err = haor(*reader_args(command, path, tmp_path))
    one_line_error(code, err, str(path))


def test_a_variable_larger_than_memory_is_refused(archive, tmp_path, monkeypatch, haor):
    from workbench.archive import io

    monkeypatch.setattr(io, "available_memory", lambda: 100)  # a tight ulimit -v
    code, _, err = haor("show", archive)
    one_line_error(code, err, str(archive), "of memory available", "more memory")
    assert "samples" not in err  # not the advice of a run


def test_declared_sizes_pass_for_real_archives(archive):
    import netCDF4

    from workbench.archive import check_declared_sizes

    with netCDF4.Dataset(archive) as nc:
        check_declared_sizes(nc, archive, lazy=False)


def test_out_of_memory_while_reading_names_the_archive_not_the_study(archive, monkeypatch,
                                                                      haor):
    from workbench.report import text

    def exhausted(ds):
        raise MemoryError
    monkeypatch.setattr(text, "summarize", exhausted)
    code, _, err = haor("show", archive)
    one_line_error(code, err, str(archive), "more memory")
    assert "samples" not in err
