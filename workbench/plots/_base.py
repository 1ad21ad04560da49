"""Shared helpers of the figure functions: figures, labels from attributes, selections.

Every figure is a :class:`matplotlib.figure.Figure` built without :mod:`matplotlib.pyplot`
(no global figure manager, nothing to close, safe under any backend); ``Figure.savefig``
renders it with Agg.
"""

from __future__ import annotations

import difflib
import json

import numpy as np
import xarray as xr

__all__ = ["new_figure", "label", "units", "long_name", "output_names", "output_label",
           "method", "options", "finite", "conf_level"]

#: Width of a figure [inch]; rows are ``ROW_HEIGHT`` high.
WIDTH = 8.0
ROW_HEIGHT = 3.4


def new_figure(nrows: int = 1, ncols: int = 1, *, width: float = WIDTH,
               row_height: float = ROW_HEIGHT, **subplot_kw):
    """Return ``(figure, axes)`` with ``axes`` a 2-D object array ``(nrows, ncols)``.

    Parameters
    ----------
    nrows, ncols : int
        Grid of axes.
    width, row_height : float
        Figure width and height per row, in inches.
    **subplot_kw
        Passed to :meth:`matplotlib.figure.Figure.subplots` (``sharex``, ...).
    """
    from matplotlib.figure import Figure  # imported here: tables and `haor run` need no matplotlib

    fig = Figure(figsize=(width, max(2.6, row_height * nrows)), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **subplot_kw)
    return fig, axes


def units(obj, default: str = "") -> str:
    """Return the ``units`` attribute of a DataArray (or a dict of attributes)."""
    attrs = obj if isinstance(obj, dict) else getattr(obj, "attrs", {})
    value = attrs.get("units", default)
    return str(value) if value is not None else default


def long_name(obj, default: str = "") -> str:
    """Return the ``long_name`` attribute (else ``default``, else the variable's name)."""
    attrs = obj if isinstance(obj, dict) else getattr(obj, "attrs", {})
    name = attrs.get("long_name") or default or getattr(obj, "name", "") or ""
    return str(name)


def label(obj, default: str = "", *, units_default: str = "", max_len: int | None = None) -> str:
    """Axis label ``"long_name [units]"`` from a DataArray's attributes.

    Parameters
    ----------
    obj : xarray.DataArray or dict
        The variable (or coordinate), or its attributes.
    default : str
        Name used when there is no ``long_name``.
    units_default : str
        Units used when there is no ``units`` attribute (nothing is shown if empty).
    max_len : int, optional
        A ``long_name`` longer than this is replaced by ``default`` (or the name).
    """
    text = long_name(obj, default)
    if max_len is not None and len(text) > max_len:
        text = default or str(getattr(obj, "name", text))
    u = units(obj, units_default)
    return f"{text} [{u}]" if u else text


def method(ds: xr.Dataset) -> str:
    """The archive's UQ method (``attrs["method"]``), or ``""``."""
    return str(ds.attrs.get("method", ""))


def options(ds: xr.Dataset) -> dict:
    """The archive's resolved method options (``attrs["options"]``, JSON), or ``{}``."""
    text = ds.attrs.get("options")
    if not text:
        return {}
    try:
        value = json.loads(text)
    except (TypeError, ValueError):
        return {}
    return value if isinstance(value, dict) else {}


def conf_level(ds: xr.Dataset) -> float:
    """Confidence level of the archive's intervals (0.95 when not recorded)."""
    for key in ("design_conf_level", "conf_level"):
        if key in ds.attrs:
            return float(ds.attrs[key])
    return float(options(ds).get("conf_level", 0.95))


def output_names(ds: xr.Dataset, output=None) -> list[str]:
    """The analysed outputs to draw: all of ``ds.output``, or the one(s) asked for.

    Parameters
    ----------
    ds : xarray.Dataset
        An archive with an ``output`` dimension.
    output : str or list of str, optional
        Archive variable name(s) of analysed outputs (``ds.output`` values) or their study
        labels (``log10(thrust_to_drag)``).

    Raises
    ------
    ValueError
        The archive has no analysed outputs, or an unknown output (the nearest is named).
    """
    if "output" not in ds.coords:
        raise ValueError("the archive has no analysed outputs (no 'output' coordinate)")
    valid = [str(o) for o in ds["output"].values]
    if output is None:
        return valid
    asked = [output] if isinstance(output, str) else list(output)
    by_label = {str(ds[o].attrs.get("label", o)): o for o in valid if o in ds}
    out = []
    for name in asked:
        name = by_label.get(name, name)
        if name not in valid:
            near = difflib.get_close_matches(str(name), valid, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ValueError(f"unknown output {name!r}{hint}; the archive's outputs are "
                             f"{', '.join(valid)}")
        out.append(name)
    return out


def output_label(ds: xr.Dataset, out: str, *, with_units: bool = True) -> str:
    """Label of an analysed output: its long name (and units) when the archive has them."""
    if out not in ds:
        return out
    da = ds[out]
    text = str(da.attrs.get("long_name") or da.attrs.get("label") or out)
    u = units(da)
    return f"{text} [{u}]" if (with_units and u) else text


def output_title(ds: xr.Dataset, out: str) -> str:
    """Short title of an analysed output: the study label (``log10(thrust_to_drag)``)."""
    if out in ds:
        return str(ds[out].attrs.get("label", out))
    return out


def finite(values) -> np.ndarray:
    """Flattened finite values of an array."""
    v = np.asarray(values, dtype=float).ravel()
    return v[np.isfinite(v)]


def sample_values(ds: xr.Dataset, var: str, dim: str) -> np.ndarray:
    """Values of ``var`` as ``(sample, dim)``, whatever the stored dimension order."""
    da = ds[var]
    others = [d for d in da.dims if d not in ("sample", dim)]
    if others:
        raise ValueError(f"{var} has dimensions {da.dims}; expected ('sample', {dim!r})")
    return np.asarray(da.transpose("sample", dim).values, dtype=float)
