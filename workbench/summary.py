"""Plain-text summaries of archives: what ``haor run`` and ``haor show`` print.

Kept apart from the physics and the analysis (RocketPy's prints/ idea): it only reads a
Dataset and formats tables.
"""

from __future__ import annotations


import numpy as np
import xarray as xr

from workbench import registry

__all__ = ["summarize", "summarize_sweep"]


def _table(rows, headers) -> str:
    widths = [max(len(str(r[i])) for r in [headers, *rows]) for i in range(len(headers))]
    out = ["  ".join(str(h).ljust(w) for h, w in zip(headers, widths)),
           "  ".join("-" * w for w in widths)]
    out += ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(out)


def _f(x, digits=3) -> str:
    x = float(x)
    if not np.isfinite(x):
        return "nan"
    return f"{x:.{digits}f}" if abs(x) >= 10 ** -digits or x == 0 else f"{x:.{digits}g}"


def _pm(ds, name, out, par=None, digits=3) -> str:
    sel = {"output": out} if par is None else {"output": out, "parameter": par}
    value = _f(ds[name].sel(sel), digits)
    conf = f"{name}_conf"
    if conf in ds:
        return f"{value} ± {_f(ds[conf].sel(sel), digits)}"
    return value


def _status_line(ds: xr.Dataset) -> str:
    names = {v: k for k, v in registry.STATUS.items()}
    counts = registry.count_statuses(ds["status"])
    return ", ".join(f"{names.get(c, c)} {k}" for c, k in counts.items())


def summarize(ds: xr.Dataset) -> str:
    """Text summary of an archive: the run, sample statuses and the method's index tables.

    Parameters
    ----------
    ds : xarray.Dataset
        An archive written by ``haor run`` (or returned by ``run_study``).

    Returns
    -------
    str
    """
    if ds.attrs.get("method") == "sweep":
        return summarize_sweep(ds)
    if "method" not in ds.attrs:
        return _summarize_plain(ds)
    a = ds.attrs
    lines = [f"study {a.get('study_name', '?')}: {a.get('study_description', '')}".rstrip(": "),
             f"  method {a.get('method')}, N = {a.get('samples')}, seed {a.get('seed')}, "
             f"{ds.sizes.get('sample', 0)} evaluations"
             + (f" in {a['wall_time_s']:.2f} s" if "wall_time_s" in a else ""),
             f"  samples: {_status_line(ds)}"]
    if "n_effective" in ds and "samples" in a and (ds.n_effective < int(a["samples"])).any():
        eff = ", ".join(f"{o}: {int(ds.n_effective.sel(output=o))}" for o in ds.output.values)
        lines.append(f"  effective N after dropping failed samples: {eff}")
    method = a.get("method")
    if "output" not in ds.dims:
        return "\n".join(lines)
    for out in ds.output.values:
        label = ds[out].attrs.get("label", out) if out in ds else out
        lines.append("")
        lines.append(f"{label}:")
        if out in ds:
            v = ds[out].values[np.isfinite(ds[out].values)]
            if v.size:
                lines.append(f"  sampled: mean {_f(v.mean(), 4)}, std {_f(v.std(), 4)}, "
                             f"min {_f(v.min(), 4)}, max {_f(v.max(), 4)}")
        if method in ("sobol", "fast", "pce") and "S1" in ds:
            rows = [(p, _pm(ds, "S1", out, p), _pm(ds, "ST", out, p))
                    for p in ds.parameter.values]
            conf = f" (± half-width of the {a.get('design_conf_level', 0.95)} interval)" \
                if "S1_conf" in ds else ""
            lines.append(f"  Sobol indices{conf}:")
            lines.append(_indent(_table(rows, ("parameter", "S1", "ST"))))
            if method == "pce":
                lines.append(f"  PCE order {int(ds.pce_order.sel(output=out))}, "
                             f"LOO Q2 = {_f(ds.pce_q2.sel(output=out), 4)}, mean "
                             f"{_f(ds.pce_mean.sel(output=out), 4)}, variance "
                             f"{_f(ds.pce_variance.sel(output=out), 4)}")
        if method == "sobol" and "S2" in ds:
            pars = list(ds.parameter.values)
            rows = []
            for i, p in enumerate(pars):
                for q in pars[i + 1:]:
                    sel = {"output": out, "parameter": p, "parameter_j": q}
                    rows.append((f"{p} x {q}", f"{_f(ds.S2.sel(sel))} ± "
                                               f"{_f(ds.S2_conf.sel(sel))}"))
            lines.append("  second-order indices:")
            lines.append(_indent(_table(rows, ("pair", "S2"))))
        if method == "morris":
            rows = [(p, _f(ds.mu.sel(output=out, parameter=p)),
                     _pm(ds, "mu_star", out, p), _f(ds.sigma.sel(output=out, parameter=p)))
                    for p in ds.parameter.values]
            lines.append("  Morris elementary effects (per unit quantile of each input):")
            lines.append(_indent(_table(rows, ("parameter", "mu", "mu_star", "sigma"))))
        if method == "montecarlo":
            lines.append(f"  mean {_pm(ds, 'mean', out, digits=4)}, std "
                         f"{_pm(ds, 'std', out, digits=4)}")
            rows = []
            for q in ds["quantile"].values:
                sel = {"output": out, "quantile": q}
                rows.append((f"{q:g}", _f(ds["quantile_value"].sel(sel), 4)
                             if "quantile_value" in ds else "",
                             f"[{_f(ds.quantile_low.sel(sel), 4)}, "
                             f"{_f(ds.quantile_high.sel(sel), 4)}]"))
            lines.append(_indent(_table(rows, ("quantile", "value", "interval"))))
            if "exceedance_probability" in ds:
                rows = []
                for t in ds["threshold"].values:
                    sel = {"output": out, "threshold": t}
                    tv = ds["threshold_value"].sel(sel) if "threshold_value" in ds else t
                    if not np.isfinite(float(tv)):
                        continue
                    rows.append((f"P({label} > {float(tv):g})",
                                 _f(ds.exceedance_probability.sel(sel), 4),
                                 f"[{_f(ds.exceedance_low.sel(sel), 4)}, "
                                 f"{_f(ds.exceedance_high.sel(sel), 4)}]"))
                if rows:
                    lines.append(_indent(_table(rows, ("event", "probability", "interval"))))
    return "\n".join(lines)


def _summarize_plain(ds: xr.Dataset) -> str:
    """Summary of a Dataset that is not a study archive (e.g. ``haor envelope -o``)."""
    lines = [f"{ds.attrs.get('title', 'HAOR workbench dataset')}: "
             f"{ds.sizes.get('sample', 0)} sample(s)"]
    if "status" in ds:
        lines.append(f"  samples: {_status_line(ds)}")
    rows = []
    for name, var in ds.data_vars.items():
        if name == "status":
            continue
        v = np.asarray(var.values, dtype=float).ravel()
        v = v[np.isfinite(v)]
        summary = (f"{_f(v.min(), 4)} .. {_f(v.max(), 4)}" if v.size > 1 else
                   _f(v[0], 4) if v.size else "nan")
        rows.append((name, ",".join(var.dims), var.attrs.get("units", ""), summary))
    lines.append(_indent(_table(rows, ("variable", "dims", "units", "value / range"))))
    return "\n".join(lines)


def _indent(text: str, n: int = 4) -> str:
    return "\n".join(" " * n + line for line in text.splitlines())


# ---- sweeps (flight tables) -------------------------------------------------------------

def _sweep_value(ds: xr.Dataset, out: str):
    """The per-cell number a sweep table shows: the value itself (a sweep without
    parameters) or the median (else the mean) of the method inside each cell."""
    if "quantile_value" in ds and 0.5 in [float(q) for q in ds["quantile"].values]:
        return ds["quantile_value"].sel(output=out, quantile=0.5), "median"
    if "mean" in ds and "output" in ds["mean"].dims:
        return ds["mean"].sel(output=out), "mean"
    if "pce_mean" in ds:
        return ds["pce_mean"].sel(output=out), "PCE mean"
    if out in ds and "sample" not in ds[out].dims:
        return ds[out], "value"
    return ds[out].mean("sample"), "sample mean"


def _label(value) -> str:
    if isinstance(value, (float, np.floating)):
        return f"{float(value):g}"
    return str(value)


def summarize_sweep(ds: xr.Dataset) -> str:
    """Text summary of a sweep archive (``method = "sweep"``): one table per analysed output.

    The first two sweep dimensions give the rows (the longer one) and the columns (one table
    per combination of any further ones); each cell shows the value (sweep without parameters)
    or the median of the method inside the cell, with the 5-95 % quantiles when stored.
    The best cell is named below each table.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep archive.

    Returns
    -------
    str
    """
    a = ds.attrs
    dims = [d for d in str(a.get("sweep_dims", "")).split(",") if d]
    sweep_method = a.get("sweep_method", "none")
    inside = (f"{sweep_method} with N = {a.get('samples')} per cell (same samples in every "
              f"cell), seed {a.get('seed')}" if sweep_method != "none"
              else "each cell evaluated once")
    lines = [f"study {a.get('study_name', '?')}: {a.get('study_description', '')}".rstrip(": "),
             f"  sweep over {' x '.join(f'{d} ({ds.sizes[d]})' for d in dims)} = "
             f"{a.get('n_cells')} cells; {inside}; {a.get('n_evaluations')} evaluations"
             + (f" in {a['wall_time_s']:.2f} s" if "wall_time_s" in a else ""),
             f"  samples: {_status_line(ds)}"]
    if "n_failed" in ds:
        failed = int(ds["n_failed"].sum())
        if failed:
            worst = ds["n_failed"].max()
            lines.append(f"  failed samples used by no analysis: {failed} in total, at most "
                         f"{int(worst)} in one cell")
    outputs = list(ds["output"].values) if "output" in ds.coords else []
    for out in outputs:
        label = ds[out].attrs.get("label", out) if out in ds else out
        value, what = _sweep_value(ds, out)
        band = None
        if "quantile_value" in ds:
            qs = [float(q) for q in ds["quantile"].values]
            if min(qs) < 0.5 < max(qs):
                band = (ds["quantile_value"].sel(output=out, quantile=min(qs)),
                        ds["quantile_value"].sel(output=out, quantile=max(qs)), min(qs), max(qs))
        lines.append("")
        head = f"{label} ({what} per cell"
        if band is not None:
            head += f"; [{band[2]:g}, {band[3]:g}] quantiles in brackets"
        lines.append(head + "):")
        rows_dim = dims[0]
        cols_dim = dims[1] if len(dims) > 1 else None
        if cols_dim is not None and ds.sizes[cols_dim] > ds.sizes[rows_dim]:
            rows_dim, cols_dim = cols_dim, rows_dim  # the longer one down the page
        rest = dims[2:]
        pages = [dict(zip(rest, combo)) for combo in
                 np.ndindex(*(ds.sizes[d] for d in rest))] if rest else [{}]
        for page in pages:
            sel = {d: i for d, i in page.items()}
            v = value.isel(sel)
            b = None if band is None else (band[0].isel(sel), band[1].isel(sel))
            if page:
                lines.append("  " + ", ".join(f"{d} = {_label(ds[d].values[i])}"
                                              for d, i in page.items()) + ":")
            cols = range(ds.sizes[cols_dim]) if cols_dim else [None]
            headers = [rows_dim if cols_dim is None else f"{rows_dim} \\ {cols_dim}"] + [
                what if c is None else _label(ds[cols_dim].values[c]) for c in cols]
            rows = []
            for r in range(ds.sizes[rows_dim]):
                row = [_label(ds[rows_dim].values[r])]
                for c in cols:
                    idx = {rows_dim: r} if c is None else {rows_dim: r, cols_dim: c}
                    text = _f(v.isel(idx), 3)
                    if b is not None:
                        text += f" [{_f(b[0].isel(idx), 3)}, {_f(b[1].isel(idx), 3)}]"
                    row.append(text)
                rows.append(row)
            lines.append(_indent(_table(rows, headers)))
        finite = value.where(np.isfinite(value))
        if bool(finite.notnull().any()):
            best = finite.argmax(dim=dims)
            where = ", ".join(f"{d} = {_label(ds[d].values[int(best[d])])}" for d in dims)
            lines.append(f"  largest {what}: {_f(finite.isel(best), 4)} at {where}")
        for index in ("S1", "ST", "mu_star"):
            if index in ds and "parameter" in ds[index].dims:
                for par in ds["parameter"].values:
                    x = ds[index].sel(output=out, parameter=par)
                    lines.append(f"  {index}({par}): {_f(x.min())} to {_f(x.max())} over "
                                 "the cells")
        if "exceedance_probability" in ds:
            for t in ds["threshold"].values:
                tv = ds["threshold_value"].sel(output=out, threshold=t)
                if not bool(np.isfinite(tv).all()):
                    continue
                p = ds["exceedance_probability"].sel(output=out, threshold=t)
                lines.append(f"  P({label} > {float(tv.max()):g}): {_f(p.min(), 4)} to "
                             f"{_f(p.max(), 4)} over the cells")
    return "\n".join(lines)
