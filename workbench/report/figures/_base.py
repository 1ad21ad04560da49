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
    """Title of an analysed output: its long name and units, then the study label in
    parentheses (``log10 of thrust-to-drag ratio (log10(thrust_to_drag))``)."""
    if out not in ds:
        return out
    lab = str(ds[out].attrs.get("label", out))
    long = ds[out].attrs.get("long_name")
    if not long:
        return lab
    u = units(ds[out])
    return f"{long}{f' [{u}]' if u not in ('', '1') else ''} ({lab})"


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


#: The qualitative palette of the inputs (matplotlib's tab10, then tab20's light shades).
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
           "#7f7f7f", "#bcbd22", "#17becf", "#aec7e8", "#ffbb78", "#98df8a", "#ff9896",
           "#c5b0d5", "#c49c94", "#f7b6d2", "#c7c7c7", "#dbdb8d", "#9edae5")


def input_colors(ds: xr.Dataset) -> dict[str, str]:
    """One colour per uncertain input, by its position in ``ds.parameter``: the same input
    has the same colour in every figure of an archive (bars, lines, bands, points)."""
    if "parameter" not in ds.coords:
        return {}
    return {str(p): PALETTE[i % len(PALETTE)] for i, p in enumerate(ds["parameter"].values)}


def is_degenerate(ds: xr.Dataset, out: str) -> bool:
    """True for a sampled output with nothing to draw: no finite sample, or the same value
    in every sample (the report says so in one sentence instead of a panel)."""
    if out not in ds.data_vars or tuple(ds[out].dims) != ("sample",):
        return False
    v = np.asarray(ds[out].values, dtype=float)
    fv = v[np.isfinite(v)]
    return bool(v.size and (not fv.size or (fv.size == v.size and v.size > 1
                                            and np.all(fv == fv[0]))))


def drawable_outputs(ds: xr.Dataset, output=None, index: str | None = None) -> list[str]:
    """:func:`output_names` without the degenerate outputs (:func:`is_degenerate`) and, with
    ``index``, without those whose ``index`` variable is NaN throughout; ``ValueError`` when
    none is left."""
    outs = [o for o in output_names(ds, output) if not is_degenerate(ds, o)]
    if index is not None and index in ds:
        outs = [o for o in outs if np.isfinite(ds[index].sel(output=o).values.astype(float)).any()]
    if not outs:
        raise ValueError("no analysed output to draw: every one is constant or failed in "
                         "every sample")
    return outs


def outside_legend(ax, **kwargs) -> None:
    """A legend to the right of the axes, off the data (constrained layout makes room)."""
    kwargs.setdefault("fontsize", "small")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, **kwargs)


def wrap(text: str, width: int = 60) -> str:
    """``text`` wrapped at ``width`` characters (titles that would run past their axes)."""
    import textwrap

    return "\n".join(textwrap.wrap(str(text), width)) or str(text)


def tick_labels(names, width: int = 14) -> list[str]:
    """Input names as tick labels, broken at underscores into lines of at most ``width``
    characters (``induced_drag_factor`` -> ``induced_drag\\nfactor``)."""
    out = []
    for name in names:
        lines, line = [], ""
        for part in str(name).split("_"):
            joined = f"{line}_{part}" if line else part
            if line and len(joined) > width:
                lines.append(line + "_")
                line = part
            else:
                line = joined
        out.append("\n".join([*lines, line]))
    return out
