"""Adaptive runs: the blocks of points a reliability method asks for, evaluated through the
model protocol, cached by content beside the output and recorded in order.

OpenTURNS decides the next points from the last outputs, so there is no design to chunk up
front. Instead every block it asks for is

* evaluated by :func:`~workbench.run.execution.evaluate_chunk` (the same model call as every
  chunk of the other methods: outputs and status codes),
* saved at once in the run's checkpoint folder as ``block_<sha256 of its rows>.npz``
  (:class:`BlockCache`, a :class:`~workbench.run.execution.Checkpoint` whose files are named by
  content, not by position),
* recorded in order: the archive's design rows are the points OpenTURNS asked for, in the
  order it asked (``evaluation_block`` numbers the blocks).

Resume: a run killed half-way leaves its blocks in ``OUT.nc.partial/``. The same command
again replays OpenTURNS with the same seed; as long as the outputs are the same, it asks for
the same blocks, bit for bit, and each one found in the folder is read back instead of
evaluated (a block's key is the hash of its input rows, so a changed option that asks for
other points simply evaluates them). The folder's manifest holds the
:func:`~workbench.run.execution.evaluation_hash` of the model, its fixed inputs and the outputs: a
folder of another model or other fixed inputs is refused, as for chunks.
"""

from __future__ import annotations

import hashlib

import numpy as np

from workbench.run.execution.checkpoint import Checkpoint, evaluation_hash
from workbench.run.execution.chunks import row_status
from workbench.run.execution.executor import evaluate_chunk

__all__ = ["BlockCache", "BlockEvaluator", "block_key", "open_block_cache"]


def block_key(values: np.ndarray) -> str:
    """Return the content key of a block of input rows: SHA-256 of its shape and bytes."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    digest = hashlib.sha256(repr(values.shape).encode())
    digest.update(values.tobytes())
    return digest.hexdigest()


class BlockCache(Checkpoint):
    """The evaluated blocks of an adaptive run, one file per block named by its content."""

    def path(self, key: str):
        """Return the file of the block whose :func:`block_key` is ``key``."""
        return self.dir / f"block_{key}.npz"

    def blocks(self) -> int:
        """Return the number of block files in the folder."""
        return len(list(self.dir.glob("block_*.npz"))) if self.dir.is_dir() else 0


def open_block_cache(target, model, fixed: dict, names, outputs, fresh: bool, log) -> BlockCache:
    """Return the block cache beside an archive path (``OUT.nc.partial/``).

    Raises
    ------
    ValueError
        The folder holds the blocks of another model, fixed inputs or outputs.
    """
    key = evaluation_hash(model, fixed, names, 0, outputs, adaptive=True)
    return BlockCache.beside(target, key, 1, 0, fresh, log)


class BlockEvaluator:
    """Evaluate the blocks an adaptive algorithm asks for, reusing the cached ones.

    Parameters
    ----------
    model : Model
    fixed : dict
        The study's ``[model]``.
    names : tuple of str
        The uncertain inputs, the columns of every block.
    outputs : tuple of str
        The model outputs evaluated (analysed and stored).
    cache : BlockCache

    Attributes
    ----------
    reused_rows, computed_rows : int
        Rows read from the cache (evaluated by an earlier, interrupted run) and rows
        evaluated by this run. A block asked for twice in one run (FORM evaluates its start
        and design point again) is read back too, and counted in neither.
    reused_blocks : int
    """

    def __init__(self, model, fixed: dict, names, outputs, cache: BlockCache):
        self.model, self.fixed, self.names, self.outputs = model, fixed, tuple(names), outputs
        self.cache = cache
        self.records: list[dict] = []
        self.reused_rows = self.computed_rows = self.reused_blocks = 0
        self._seen: set[str] = set()

    def __call__(self, values: np.ndarray) -> dict:
        """Return the model's outputs and status for a block ``(rows, d)`` (recorded)."""
        values = np.ascontiguousarray(values, dtype=np.float64).reshape(-1, len(self.names))
        key = block_key(values)
        out = self.cache.load(key)
        if out is not None and np.array_equal(out.get("input_values"), values):
            if key not in self._seen:
                self.reused_rows += len(values)
                self.reused_blocks += 1
        else:
            out = evaluate_chunk(self.model, self.fixed, self.names, self.outputs, values, 0,
                                 len(values))
            self.cache.save(key, out)
            self.computed_rows += len(values)
        self._seen.add(key)
        self.records.append(out)
        return out

    def rows(self, specs) -> dict[str, np.ndarray]:
        """Return every recorded row in order: ``input_values``, the model outputs, ``status``
        (an ok row with a non-finite analysed output is ``non-finite``) and ``block``."""
        d = len(self.names)
        recs = self.records
        cat = {"input_values": np.concatenate([r["input_values"] for r in recs]) if recs
               else np.empty((0, d))}
        for name in self.outputs:
            cat[name] = np.concatenate([np.asarray(r[name], dtype=float) for r in recs]) \
                if recs else np.empty(0)
        status = np.concatenate([r["status"] for r in recs]) if recs else np.empty(0, np.int8)
        with np.errstate(all="ignore"):
            cat["status"] = row_status(status, [np.asarray(spec.apply(cat[spec.name]),
                                                           dtype=float) for spec in specs])
        cat["block"] = np.repeat(np.arange(len(recs)), [len(r["status"]) for r in recs])
        return cat
