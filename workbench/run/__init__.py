"""Running a study: the driver (:mod:`.driver`: :func:`run_study`, :func:`run_sweep`, the
keepers of what is evaluated), the re-analysis of an archive (:mod:`.analyse`) and the
execution layer under them (:mod:`.execution`: checkpoints, chunks, local and dask executors,
the archive's per-row variables)."""

from importlib import import_module

_EXPORTS = {"run_study": "driver", "run_sweep": "driver", "RunInterrupted": "driver",
            "default_output_path": "driver", "analyse_archive": "analyse",
            "default_analysis_path": "analyse"}

__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(import_module(f"workbench.run.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'workbench.run' has no attribute {name!r}")
