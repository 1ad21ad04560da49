"""Shared helpers of the figure functions: figures (a :class:`matplotlib.figure.Figure`, no
:mod:`matplotlib.pyplot` state), labels from attributes, selections."""

from __future__ import annotations

import difflib

import numpy as np
import xarray as xr

from workbench.report.view import conf_level  # noqa: F401 - the figures' shared helper


def new_figure(nrows: int = 1, ncols: int = 1, *, width: float = 8.0, row_height: float = 3.4,
               **subplot_kw):
    """Return ``(figure, axes)``, ``axes`` a 2-D object array ``(nrows, ncols)``.

    ``width`` and ``row_height`` are in inches; ``subplot_kw`` goes to
    :meth:`matplotlib.figure.Figure.subplots` (``sharex``, ...).
    """
    from matplotlib.figure import Figure  # imported here: tables and `haor run` need no matplotlib

    fig = Figure(figsize=(width, max(2.6, row_height * nrows)), layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False, **subplot_kw)


def units(obj, default: str = "") -> str:
    """Return the ``units`` attribute of a DataArray (or a dict of attributes)."""
    attrs = obj if isinstance(obj, dict) else getattr(obj, "attrs", {})
    value = attrs.get("units", default)
    return str(value) if value is not None else default


def label(obj, default: str = "", *, units_default: str = "", max_len: int | None = None) -> str:
    """Axis label ``"long_name [units]"`` of a DataArray (or a dict of attributes).

    Without ``long_name``: ``default``, else the variable's name (also when the
    ``long_name`` is longer than ``max_len``); without ``units``: ``units_default``.
    """
    attrs = obj if isinstance(obj, dict) else getattr(obj, "attrs", {})
    text = str(attrs.get("long_name") or default or getattr(obj, "name", "") or "")
    if max_len is not None and len(text) > max_len:
        text = default or str(getattr(obj, "name", text))
    u = units(obj, units_default)
    return f"{text} [{u}]" if u else text


def method(ds: xr.Dataset) -> str:
    """The archive's UQ method (``attrs["method"]``), or ``""``."""
    return str(ds.attrs.get("method", ""))


def output_names(ds: xr.Dataset, output=None) -> list[str]:
    """The analysed outputs to draw: all of ``ds.output``, or the one(s) ``output`` names by
    archive name or study label (``log10(thrust_to_drag)``); an unknown one is a
    ``ValueError`` naming the nearest."""
    if "output" not in ds.coords:
        raise ValueError("the archive has no analysed outputs (no 'output' coordinate)")
    valid = [str(o) for o in ds["output"].values]
    if output is None:
        return valid
    by_label = {str(ds[o].attrs.get("label", o)): o for o in valid if o in ds}
    out = []
    for name in [output] if isinstance(output, str) else list(output):
        name = by_label.get(name, name)
        if name not in valid:
            near = difflib.get_close_matches(str(name), valid, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ValueError(f"unknown output {name!r}{hint}; the archive's outputs are "
                             f"{', '.join(valid)}")
        out.append(name)
    return out


def output_label(ds: xr.Dataset, out: str) -> str:
    """Axis label of an analysed output: its long name (else study label) and units."""
    return label(ds[out], str(ds[out].attrs.get("label") or out)) if out in ds else out


def output_title(ds: xr.Dataset, out: str) -> str:
    """Short title of an analysed output: the study label (``log10(thrust_to_drag)``)."""
    return str(ds[out].attrs.get("label", out)) if out in ds else out


def finite(values) -> np.ndarray:
    """Flattened finite values of an array."""
    v = np.asarray(values, dtype=float).ravel()
    return v[np.isfinite(v)]


def sample_values(ds: xr.Dataset, var: str, dim: str) -> np.ndarray:
    """Values of ``var`` as ``(sample, dim)``, whatever the stored dimension order."""
    da = ds[var]
    if any(d not in ("sample", dim) for d in da.dims):
        raise ValueError(f"{var} has dimensions {da.dims}; expected ('sample', {dim!r})")
    return np.asarray(da.transpose("sample", dim).values, dtype=float)


def tick(value) -> str:
    """A coordinate value as a tick or cell label (floats with ``:g``)."""
    return f"{float(value):g}" if isinstance(value, (float, np.floating)) else str(value)


def annotate_cells(ax, grid: np.ndarray, text, dark) -> None:
    """Write ``text(i, j)`` on every finite cell of an image of ``grid``; white where
    ``dark(value)``, else black."""
    for i, j in zip(*np.nonzero(np.isfinite(grid))):
        ax.text(j, i, text(i, j), ha="center", va="center", fontsize="small",
                color="white" if dark(grid[i, j]) else "black")
