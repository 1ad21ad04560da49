"""Reading a run's outputs back from its chunk files, without holding them whole.

:func:`chunk_array` makes one array along ``sample``: lazy (dask, written to the archive
chunk by chunk) or, for a small run, read now; :class:`ChunkColumn` is a 1-D view read by
slices (what the analysers get: a slice costs the same whatever the number of chunks).
"""

from __future__ import annotations

import numpy as np

from workbench.specs import HARD_FAILURES, STATUS
from workbench.run.execution.checkpoint import load_member

__all__ = ["ANALYSED_MEMBER", "ChunkColumn", "chunk_array", "chunked", "chunk_output",
           "chunk_status", "chunk_hard_status", "hard_only", "row_status"]


def chunk_array(checkpoint, func, arg, dtype, trailing=(), lazy=True):
    """Return ``func(chunk_path, arg)`` of every chunk file as one array along ``sample``.

    Parameters
    ----------
    checkpoint : Checkpoint
    func : callable
        ``func(path, arg) -> ndarray`` of the chunk's rows.
    arg : object
    dtype : dtype
    trailing : tuple of int
        Shape after the ``sample`` axis.
    lazy : bool
        One lazy dask array, a block per chunk file (streamed into the archive); else every
        chunk read now into one ndarray (a small run, which the archive writer would load
        whole anyway: no dask graph built and then computed, 0.17 s of a 163,840-row run).
    """
    if not lazy:
        parts = [np.asarray(func(path, arg), dtype=dtype) for path in checkpoint.paths()]
        return (np.concatenate(parts, axis=0) if parts
                else np.zeros((0,) + tuple(trailing), dtype=dtype))
    import dask
    import dask.array as da

    parts = [da.from_delayed(dask.delayed(func, pure=False)(path, arg),
                             shape=(s.stop - s.start,) + tuple(trailing), dtype=dtype)
             for path, s in zip(checkpoint.paths(), checkpoint.slices)]
    return da.concatenate(parts, axis=0)


def chunked(checkpoint, key: str, lazy: bool = True):
    """Return one stored array of every chunk file (shape and dtype of chunk 0), lazily
    unless not ``lazy`` (:func:`chunk_array`)."""
    first = checkpoint.member(0, key)
    return chunk_array(checkpoint, load_member, key, first.dtype, first.shape[1:], lazy)


#: Prefix of a chunk member that holds an analysed output as it is (chunks rebuilt from an
#: archive by ``haor run --extend``: the archive keeps ``log10(x)``, not ``x``).
ANALYSED_MEMBER = "analysed:"


def chunk_output(path: str, spec) -> np.ndarray:
    """Return an analysed output of one chunk: the model output with the study's transform."""
    with np.load(path, allow_pickle=False) as z:
        if ANALYSED_MEMBER + spec.label in z.files:
            return np.asarray(z[ANALYSED_MEMBER + spec.label], dtype=float)
        raw = z[spec.name]
    with np.errstate(all="ignore"):
        return np.asarray(spec.apply(raw), dtype=float)


def chunk_status(path: str, specs) -> np.ndarray:
    """Return the status codes of one chunk; an ok sample with a NaN/inf analysed output
    becomes ``non-finite``."""
    return row_status(load_member(path, "status"), (chunk_output(path, s) for s in specs))


def row_status(status, analysed) -> np.ndarray:
    """Return status codes as archived (int8): an ``ok`` row with a NaN/inf value in one of
    the ``analysed`` outputs (arrays shaped like ``status``) becomes ``non-finite``."""
    status = np.asarray(status).astype(np.int8)
    for values in analysed:
        status[~np.isfinite(values) & (status == STATUS["ok"])] = STATUS[
            "non-finite"]
    return status


def chunk_hard_status(path: str, specs) -> np.ndarray:
    """Return the status of one chunk for the analysers: only codes that exclude a sample."""
    return hard_only(chunk_status(path, specs))


def hard_only(status) -> np.ndarray:
    """Return status codes with every code but the hard failures set to 0."""
    status = np.asarray(status)
    hard = [STATUS[k] for k in HARD_FAILURES]
    return np.where(np.isin(status, hard), status, 0).astype(np.int8)


class ChunkColumn:
    """A 1-D array spread over the chunk files, read by slices (what the analysers get).

    ``column[a:b]`` reads only the chunks that rows ``a .. b - 1`` touch, keeping the last
    one, so reading consecutive blocks loads every chunk about once; ``numpy.asarray``
    reads it all. Unlike a dask array over many chunks, a slice costs the same whatever
    the number of chunks.

    Parameters
    ----------
    checkpoint : Checkpoint
    func : callable
        ``func(path, arg) -> ndarray``: the column's values in one chunk.
    arg : object
    dtype : dtype
    """

    ndim = 1

    def __init__(self, checkpoint, func, arg, dtype):
        slices = checkpoint.slices
        self._paths = checkpoint.paths()
        self._starts = np.array([s.start for s in slices], dtype=np.int64)
        self._func, self._arg = func, arg
        self.dtype = np.dtype(dtype)
        self.shape = (int(slices[-1].stop) if slices else 0,)
        self._cached = (-1, None)

    def __len__(self) -> int:
        return self.shape[0]

    def _chunk(self, i: int) -> np.ndarray:
        if self._cached[0] != i:
            self._cached = (i, np.asarray(self._func(self._paths[i], self._arg), dtype=self.dtype))
        return self._cached[1]

    def __getitem__(self, key) -> np.ndarray:
        if not isinstance(key, slice) or key.step not in (None, 1):
            return np.asarray(self)[key]
        start, stop, _ = key.indices(self.shape[0])
        if stop <= start:
            return np.zeros(0, self.dtype)
        first = int(np.searchsorted(self._starts, start, side="right")) - 1
        last = int(np.searchsorted(self._starts, stop - 1, side="right")) - 1
        parts = [self._chunk(i)[max(start - self._starts[i], 0):stop - self._starts[i]]
                 for i in range(first, last + 1)]
        return parts[0].copy() if len(parts) == 1 else np.concatenate(parts)

    def __array__(self, dtype=None, copy=None):
        out = self[0:self.shape[0]]
        return out if dtype is None else out.astype(dtype)
