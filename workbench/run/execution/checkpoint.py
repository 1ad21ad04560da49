"""Checkpoints: the finished chunks of a run, saved beside its output.

One rule decides whether saved chunks may be reused: the **evaluation hash**
(:func:`evaluation_hash`), the identity of the evaluations apart from the input values
(which every chunk file keeps and which are compared chunk by chunk). Analysis-only changes
(failure policy, bootstrap resamples, thresholds, PCE order, ...) do not enter it, so they
reuse every chunk, for runs and sweeps alike.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import hashlib
import json
import os
import shutil
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["Checkpoint", "ChunkSlices", "run_lock", "remove_stale_temporaries",
           "evaluation_hash", "output_target", "load_member", "atomic_write_text"]


def evaluation_hash(model, fixed: dict, names, n_rows: int, outputs, **extra) -> str:
    """Return the identity of a run's evaluations, apart from the input values.

    Parameters
    ----------
    model : Model
        The model (its ``name`` and ``version`` enter).
    fixed : dict
        The fixed inputs and settings (``[model]``).
    names : sequence of str
        The columns of the design rows.
    n_rows : int
        Rows evaluated.
    outputs : sequence of str
        Model outputs evaluated.
    **extra
        Anything else that changes an evaluated number (a sweep's grid).

    Returns
    -------
    str
        SHA-256, 64 hex digits. Also holds the workbench version.
    """
    from workbench.archive import provenance

    content = {"model": model.name, "model_version": model.version, "fixed": fixed,
               "outputs": list(outputs), "names": list(names), "rows": int(n_rows),
               "workbench": provenance()["workbench_version"], **extra}
    text = json.dumps(content, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def atomic_write_text(path: Path, text: str) -> None:
    """Write a text file atomically (a temporary file, then ``os.replace``)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def load_member(path: str, key: str) -> np.ndarray:
    """Return one array of a chunk file (npz members are read one by one)."""
    with np.load(path, allow_pickle=False) as z:
        return z[key]


class ChunkSlices(Sequence):
    """The row slices of ``n_rows`` rows in chunks of ``chunk_size``: a lazy sequence.

    ``len``, indexing and iteration cost nothing per chunk up front (a run of 2^40 rows
    would otherwise build a list of millions of slices before evaluating anything).

    ``breaks`` are row counts where a chunk must end (the designs of earlier stages of a
    growing run: ``samples = "auto"``, ``--extend``): the slices of a shorter run with the
    same breaks are then the first slices of the longer one.
    """

    def __init__(self, n_rows: int, chunk_size: int, breaks=()):
        self.n_rows, self.chunk_size = int(n_rows), int(chunk_size)
        self.breaks = tuple(sorted({int(b) for b in breaks if 0 < int(b) < self.n_rows}))
        bounds = (0,) + self.breaks + (self.n_rows,)
        self._segments = list(zip(bounds[:-1], bounds[1:]))
        counts = [-(-(b - a) // self.chunk_size) for a, b in self._segments]
        self._first = np.cumsum([0] + counts)  # first chunk index of every segment

    def __len__(self) -> int:
        return int(self._first[-1])

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        n = len(self)
        index = int(index)
        if index < 0:
            index += n
        if not 0 <= index < n:
            raise IndexError(f"chunk {index} of {n}")
        seg = int(np.searchsorted(self._first, index, side="right")) - 1
        lo, hi = self._segments[seg]
        start = lo + (index - int(self._first[seg])) * self.chunk_size
        return slice(start, min(start + self.chunk_size, hi))

    def __iter__(self):
        for lo, hi in self._segments:
            for start in range(lo, hi, self.chunk_size):
                yield slice(start, min(start + self.chunk_size, hi))

    def __repr__(self) -> str:
        extra = f", breaks={list(self.breaks)}" if self.breaks else ""
        return f"ChunkSlices(n_rows={self.n_rows}, chunk_size={self.chunk_size}{extra})"


class Checkpoint:
    """Finished chunks of one run, saved in a folder (``OUT.nc.partial/`` for a run).

    Every chunk file holds the chunk's outputs, its status codes and the input values it was
    evaluated on (``input_values``), so a resume checks each reused chunk against the design
    and the archive's ``inputs`` are read back from disk instead of held in memory.

    Parameters
    ----------
    folder : Path
        Where the chunks live (created).
    key : str
        The :func:`evaluation_hash`; a folder holding another one is refused.
    chunk_size : int
        Rows per chunk (a resume keeps the folder's own chunk size, and says so).
    n_rows : int
        Rows of the whole run.
    fresh : bool
        Discard what the folder holds first.
    log : callable
        ``log(message)`` for what is discarded or kept.
    breaks : sequence of int
        Row counts where a chunk must end (:class:`ChunkSlices`); a resume adds the
        folder's own.
    """

    def __init__(self, folder: Path, key: str, chunk_size: int, n_rows: int, fresh: bool,
                 log, breaks=()):
        self.dir = Path(folder)
        self.log = log
        manifest = {"evaluation_hash": key, "chunk_size": int(chunk_size), "rows": int(n_rows),
                    "breaks": sorted(int(b) for b in breaks)}
        path = self.dir / "manifest.json"
        if fresh and self.dir.exists():
            shutil.rmtree(self.dir)
            log(f"--fresh: discarded the checkpoint in {self.dir}")
        if path.exists():
            old = json.loads(path.read_text())
            if old.get("evaluation_hash") != key:
                raise self.changed(f"hash {str(old.get('evaluation_hash', '?'))[:12]}, this "
                                   f"study {key[:12]}")
            if old.get("chunk_size") != chunk_size:
                log(f"resuming with the checkpoint's chunk size {old['chunk_size']} "
                    f"(not {chunk_size})")
                manifest = old
            manifest["breaks"] = sorted(set(old.get("breaks", [])) | set(manifest["breaks"]))
        self.chunk_size = int(manifest["chunk_size"])
        self.breaks = tuple(manifest["breaks"])
        self.n_rows = int(n_rows)
        self.reused_rows = 0  # rows of the chunks reused by the last execute()
        self.dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, json.dumps(manifest, indent=1))

    @classmethod
    def beside(cls, output: Path, *args, **kwargs) -> "Checkpoint":
        """Return the checkpoint of an archive path: ``OUT.nc.partial/``."""
        output = Path(output)
        return cls(output.with_name(output.name + ".partial"), *args, **kwargs)

    @property
    def slices(self) -> "ChunkSlices":
        """The chunks' row slices, in order (a lazy sequence: nothing is built up front)."""
        return ChunkSlices(self.n_rows, self.chunk_size, self.breaks)

    def changed(self, why: str) -> ValueError:
        """Return the error for chunks of a different study."""
        return ValueError(
            f"{self.dir} holds chunks of a different study ({why}); they will not be reused. "
            "Rerun with --fresh to discard them, or choose another output path")

    def path(self, index: int) -> Path:
        """Return the file of chunk ``index``."""
        return self.dir / f"chunk_{index:06d}.npz"

    def paths(self) -> list[str]:
        """Return the files of every chunk, in order."""
        return [str(self.path(i)) for i in range(len(self.slices))]

    def nbytes(self) -> int:
        """Return the bytes of the chunk files present (an ``.npz`` holds its arrays
        uncompressed: about the bytes of the run's per-row variables)."""
        return sum(os.path.getsize(p) for p in self.paths() if os.path.exists(p))

    def saved(self) -> list[int]:
        """Return the indices of the chunk files present (finished or damaged), sorted.

        Read from the folder's listing, so a resume costs what was saved, not what the run
        will make.
        """
        if not self.dir.is_dir():
            return []
        n = len(self.slices)
        found = []
        with os.scandir(self.dir) as entries:
            for entry in entries:
                name = entry.name
                if name.startswith("chunk_") and name.endswith(".npz"):
                    digits = name[len("chunk_"):-len(".npz")]
                    if digits.isdigit() and int(digits) < n:
                        found.append(int(digits))
        return sorted(found)

    def load(self, index: int):
        """Return the whole chunk as a dict, or None when it is missing or damaged."""
        p = self.path(index)
        if not p.exists():
            return None
        try:
            with np.load(p, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except Exception:  # a damaged chunk (power loss mid-write) is simply recomputed
            p.unlink(missing_ok=True)
            return None

    def member(self, index: int, key: str) -> np.ndarray:
        """Return one array of a finished chunk (the others are not read)."""
        return load_member(str(self.path(index)), key)

    def save(self, index: int, result: dict) -> None:
        """Save a chunk atomically (written, flushed, synced, then renamed)."""
        p = self.path(index)
        tmp = p.with_name(p.name + ".tmp")
        try:
            with open(tmp, "wb") as fh:
                np.savez(fh, **result)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, p)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise self.kept(exc, f"saving chunk {index}") from None

    def kept(self, exc: OSError, doing: str) -> OSError:
        """Return ``exc`` as a sentence: what failed, and that the finished chunks are kept."""
        reason = {errno.ENOSPC: "no space left on the disk", errno.EDQUOT: "disk quota "
                  "exceeded"}.get(exc.errno, exc.strerror or str(exc))
        if exc.errno in (errno.ENOSPC, errno.EDQUOT):
            free = "free some space"
        else:
            free = "fix the cause"
        if exc.strerror and exc.errno is not None and exc.strerror != os.strerror(exc.errno):
            reason = exc.strerror  # already a sentence of ours
        return OSError(exc.errno, f"{doing} failed: {reason}; the finished chunks are kept in "
                                  f"{self.dir}: {free} and run the same command again to "
                                  "resume", exc.filename)

    def remove(self) -> None:
        """Delete the folder (after the archive is complete)."""
        shutil.rmtree(self.dir, ignore_errors=True)


def _alive(pid: int) -> bool:
    if os.name != "posix":  # pragma: no cover - os.kill(pid, 0) would end it on Windows
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def _holder(lock: Path) -> dict | None:
    """The run recorded in a lock file, or None when it is unreadable or empty."""
    try:
        return json.loads(lock.read_text())
    except (OSError, ValueError):
        return None


#: A lock file with nothing readable in it is taken over after this many seconds (its
#: writer died between creating and filling it).
_EMPTY_LOCK_S = 30.0


@contextlib.contextmanager
def run_lock(target: Path, log=lambda msg: None):
    """Hold ``OUT.nc.lock`` (created with ``O_EXCL``, holding this process's pid and host)
    while a run writes ``OUT.nc`` and its checkpoint; then clean up what a killed run left.

    A lock whose process is gone (same host, no such pid) is taken over, and said so. On
    entry, stale temporary files of this output (a kill during the archive write or a chunk
    save) are removed: the lock guarantees that no other run is writing them.

    Raises
    ------
    ValueError
        Another live run holds the lock: its pid, host and start time, and what to do.
    """
    import datetime
    import socket

    target = Path(target)
    lock = target.with_name(target.name + ".lock")
    me = {"pid": os.getpid(), "host": socket.gethostname(),
          "started": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
    for _ in range(5):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            holder = _holder(lock)
            if holder is None:
                try:
                    age = time.time() - lock.stat().st_mtime
                except FileNotFoundError:
                    continue
                if age < _EMPTY_LOCK_S:
                    raise ValueError(f"output {str(target)!r} is being started by another haor "
                                     f"run ({lock} was just created); wait a moment, or choose "
                                     "another output (-o)") from None
            elif holder.get("host") != me["host"] or _alive(int(holder.get("pid", -1))):
                if holder.get("pid") == me["pid"] and holder.get("host") == me["host"]:
                    raise ValueError(f"output {str(target)!r} is already being written by this "
                                     "process: choose another output (-o)")
                raise ValueError(
                    f"output {str(target)!r} is being written by another haor run (process "
                    f"{holder.get('pid')} on {holder.get('host')}, since "
                    f"{holder.get('started', '?')}): wait for it to finish, or choose another "
                    f"output (-o); if that process is gone, delete {lock}")
            log(f"taking over the lock {lock} of a run that is gone"
                + (f" (process {holder.get('pid')})" if holder else ""))
            try:
                lock.unlink()
            except FileNotFoundError:
                pass
            continue
        with os.fdopen(fd, "w") as fh:
            json.dump(me, fh)
        break
    else:  # pragma: no cover - five races in a row
        raise ValueError(f"could not take the lock {lock}: another run keeps taking it")
    try:
        removed = remove_stale_temporaries(target)
        if removed:
            log(f"removed {removed} temporary file(s) left by an interrupted run")
        yield lock
    finally:
        if (_holder(lock) or {}).get("pid") == me["pid"]:
            lock.unlink(missing_ok=True)


def remove_stale_temporaries(target: Path) -> int:
    """Remove the temporary files of ``target`` that a killed run left; return how many.

    The archive's (``.OUT.nc.XXXXXXXX.tmp`` beside it) and the checkpoint's (``*.tmp`` in
    ``OUT.nc.partial/`` and its groups). Call it only while holding :func:`run_lock`.
    """
    target = Path(target)
    found = list(target.parent.glob(f".{glob.escape(target.name)}.*.tmp"))
    partial = target.with_name(target.name + ".partial")
    if partial.is_dir():
        found += list(partial.glob("*.tmp")) + list(partial.glob("group_*/*.tmp"))
    n = 0
    for path in found:
        try:
            if path.is_file() and not path.is_symlink():
                path.unlink()
                n += 1
        except OSError:
            pass
    return n


@contextlib.contextmanager
def output_target(output, log=lambda msg: None):
    """Yield the archive path to checkpoint beside; without one, a temporary folder's.

    An output is checked (:func:`workbench.archive.check_output_path`) and locked
    (:func:`run_lock`) before anything is computed.

    Yields
    ------
    Path
        ``output``, or ``<tmp>/run.nc`` in a folder removed afterwards.
    """
    if output is not None:
        from workbench.archive import check_output_path

        target = check_output_path(output)  # refused before anything is computed
        target.parent.mkdir(parents=True, exist_ok=True)
        with run_lock(target, log):
            yield target
        return
    tmpdir = tempfile.mkdtemp(prefix="haor-run-")
    try:
        yield Path(tmpdir) / "run.nc"
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)

