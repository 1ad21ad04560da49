"""Figures of sampled distributions: histogram and ECDF with exceedance probabilities,
percentile bands of curves (excess thrust against speed, the paper's Fig. 4) and of
trajectories (altitude against time, the paper's Fig. 3), and the flight-table heatmap.

They compute only order statistics (percentiles, empirical CDFs), nothing of the physics.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from workbench.report.view import exceedance_rows, flight_table_data, table_variables  # noqa: F401

from ._base import (annotate_cells, conf_level, drawable_outputs, finite, label, new_figure,
                    output_label, output_title, outside_legend, sample_values, tick, wrap)

__all__ = ["distributions", "excess_thrust_band", "altitude_fan", "flight_table",
           "flight_table_data", "table_variables", "percentile_band", "exceedance_rows"]


def distributions(ds: xr.Dataset, output=None, *, bins="auto"):
    """Histogram and empirical CDF of the analysed outputs (``output``, default all; a row
    each), thresholds marked.

    For an archive of any method but Morris (whose grid is not a random sample); ``bins`` as
    :func:`numpy.histogram_bin_edges`. Monte Carlo archives add the declared thresholds,
    ``P(Y > t)`` with its Wilson interval on the ECDF at ``1 - P``, and the quantiles with
    their order-statistic intervals.
    """
    outs = drawable_outputs(ds, output)
    fig, axes = new_figure(len(outs), 2, width=11.0)
    level = conf_level(ds)
    for (ax_h, ax_e), out in zip(axes, outs):
        y = finite(ds[out].values)
        lab, title = output_label(ds, out), output_title(ds, out)
        if y.size == 0:
            for ax in (ax_h, ax_e):
                ax.text(0.5, 0.5, "no finite values", ha="center", transform=ax.transAxes)
            continue
        edges = np.histogram_bin_edges(y, bins=bins if np.ptp(y) > 0 else 1)
        ax_h.hist(y, bins=edges, density=True, color="#1f77b4", alpha=0.75)
        ax_h.set_xlabel(lab)
        u = str(ds[out].attrs.get("units", "1") or "1")
        ax_h.set_ylabel("probability density [1]" if u == "1" else
                        f"probability density [1/({u})]")
        ax_h.set_title(wrap(f"{title}: histogram ({y.size} of {int(ds[out].size)} samples "
                            "finite)", 45), fontsize="medium")
        xs = np.sort(y)
        ps = np.arange(1, xs.size + 1) / xs.size
        ax_e.step(np.r_[xs[0], xs], np.r_[0.0, ps], where="post", color="#1f77b4", lw=1.5,
                  label="empirical CDF")
        ax_e.set_xlabel(lab)
        ax_e.set_ylabel("P(Y <= y) [1]")
        ax_e.set_ylim(-0.02, 1.02)
        ax_e.set_title(wrap(f"{title}: empirical CDF", 45), fontsize="medium")
        for k, (t, p, lo, hi) in enumerate(exceedance_rows(ds, out)):
            for ax in (ax_h, ax_e):
                ax.axvline(t, color="#d62728", ls="--", lw=1.0)
            if np.isfinite(p):
                yerr = [[max(0.0, hi - p)], [max(0.0, p - lo)]] if (  # of 1 - P
                    np.isfinite(lo) and np.isfinite(hi)) else None
                ax_e.errorbar([t], [1.0 - p], yerr=yerr, fmt="o", color="#d62728", ms=5,
                              capsize=3, label="P(Y > t), Wilson interval" if k == 0 else None)
                ax_e.annotate(f"P(Y > {t:g}) = {p:.3g}\n[{lo:.3g}, {hi:.3g}]", (t, 1.0 - p),
                              xytext=(6, -14 if p < 0.5 else 8), textcoords="offset points",
                              fontsize="x-small", color="#d62728")
        if "quantile_value" in ds and "quantile" in ds.coords:
            qv = ds["quantile_value"].sel(output=out).values.astype(float)
            lo, hi = (ds[n].sel(output=out).values if n in ds else qv
                      for n in ("quantile_low", "quantile_high"))
            lo = np.where(np.isfinite(lo), lo, xs[0])
            hi = np.where(np.isfinite(hi), hi, xs[-1])
            ax_e.errorbar(qv, ds["quantile"].values,
                          xerr=[np.maximum(qv - lo, 0), np.maximum(hi - qv, 0)],
                          fmt="s", color="0.2", ms=4, capsize=3,
                          label=f"quantiles, {level:g} interval")
        outside_legend(ax_e, fontsize="x-small")
        for ax in (ax_h, ax_e):
            ax.grid(alpha=0.3)
    return fig


def percentile_band(values: np.ndarray, percentiles) -> np.ndarray:
    """Percentiles over samples (axis 0), ignoring NaN: shape ``(len(percentiles), n)``."""
    v = np.asarray(values, dtype=float)
    out = np.full((len(percentiles), v.shape[1]), np.nan)
    ok = np.isfinite(v).any(axis=0)
    if ok.any():
        out[:, ok] = np.nanpercentile(v[:, ok], percentiles, axis=0)
    return out


def excess_thrust_band(ds: xr.Dataset, variable: str = "excess_thrust_curve", *,
                       band=(5.0, 95.0), claim_mach: float | None = 6.0,
                       speed_of_sound: float | None = None, yscale: str = "linear"):
    """Excess thrust against speed: median and percentile band (the paper's Fig. 4).

    ``ds`` holds ``variable (sample, speed)`` (study ``store = ["excess_thrust_curve"]``, or
    ``haor envelope -o``); ``band`` is the lower and upper percentile of the shaded band. The
    paper's claimed Mach number ``claim_mach`` (``None``: none) is a vertical line at
    ``claim_mach * speed_of_sound`` [m/s], by default the median of the archive's
    ``speed_of_sound`` (without either, no line and no Mach axis). ``yscale = "symlog"`` is
    linear within 1 % of the largest ``|T - D|``: a thin positive region and kilonewtons of
    net drag on one axis.
    """
    if variable not in ds:
        raise ValueError(f"the archive has no {variable!r}; add store = [\"{variable}\"] to "
                         "the study")
    values = sample_values(ds, variable, "speed")
    speed = ds["speed"]
    v = speed.values.astype(float)
    lo_p, hi_p = band
    lo, med, hi = percentile_band(values, [lo_p, 50.0, hi_p])
    fig, axes = new_figure(1, 1, width=8.0, row_height=4.8)
    ax = axes[0, 0]
    ax.fill_between(v, lo, hi, color="#1f77b4", alpha=0.25,
                    label=f"{lo_p:g}-{hi_p:g} % of {values.shape[0]} samples")
    ax.plot(v, med, color="#1f77b4", lw=2, label="median")
    ax.axhline(0.0, color="black", lw=1.0, label="T = D")
    a = speed_of_sound
    if a is None and "speed_of_sound" in ds and finite(ds["speed_of_sound"].values).size:
        a = float(np.median(finite(ds["speed_of_sound"].values)))
    if claim_mach is not None and a is not None:
        a, claim = float(a), float(claim_mach) * float(a)
        ax.axvline(claim, color="#d62728", ls="--", lw=1.2,
                   label=f"paper's claim: Mach {claim_mach:g} ({claim:.0f} m/s)")
        ax.secondary_xaxis("top", functions=(lambda s: s / a, lambda m: m * a)) \
            .set_xlabel("Mach number [1]")
    ax.set_xlabel(label(speed, "flight speed", units_default="m/s"))
    ax.set_ylabel(label(ds[variable], "excess thrust T - D"))
    ax.set_title("Excess thrust against speed (paper's Fig. 4)", fontsize="medium")
    top = float(np.max(np.abs(finite(np.r_[lo, hi])), initial=0.0))
    if yscale != "symlog":
        ax.set_yscale(yscale)
    elif top > 0:
        ax.set_yscale("symlog", linthresh=max(0.01 * top, 1e-12))
    outside_legend(ax)
    ax.grid(alpha=0.3)
    return fig


def altitude_fan(ds: xr.Dataset, variable: str = "altitude_km", *,
                 percentiles=(5.0, 25.0, 50.0, 75.0, 95.0), n_lines: int = 0):
    """Trajectory fan: percentile bands of a time series over the samples (paper's Fig. 3).

    ``ds`` holds the time series ``variable (sample, time)``; ``percentiles`` are symmetric,
    lowest first, the median in the middle (one band per pair, NaN after a crash ignored);
    ``n_lines`` individual trajectories are drawn as thin grey lines.
    """
    if variable not in ds:
        raise ValueError(f"the archive has no time series {variable!r}")
    p = [float(x) for x in percentiles]
    if len(p) % 2 != 1 or p != sorted(p):
        raise ValueError("percentiles must be an odd, ascending sequence around the median, "
                         f"e.g. (5, 25, 50, 75, 95); got {percentiles}")
    values = sample_values(ds, variable, "time")
    t = ds["time"]
    q = percentile_band(values, p)
    fig, axes = new_figure(1, 1, width=8.0, row_height=4.6)
    ax = axes[0, 0]
    for k in range(min(int(n_lines), values.shape[0])):
        ax.plot(t.values, values[k], color="0.6", lw=0.5, alpha=0.6,
                label="samples" if k == 0 else None)
    half = len(p) // 2
    for k in range(half):
        alpha = 0.18 + 0.22 * k / max(1, half - 1) if half > 1 else 0.3
        ax.fill_between(t.values, q[k], q[-1 - k], color="#1f77b4", alpha=alpha, lw=0,
                        label=f"{p[k]:g}-{p[-1 - k]:g} %")
    ax.plot(t.values, q[half], color="#08306b", lw=2, label="median")
    ax.set_xlabel(label(t, "time", units_default="s"))
    ax.set_ylabel(label(ds[variable], variable))
    ax.set_title(f"{ds[variable].attrs.get('long_name', variable)}: percentiles over "
                 f"{values.shape[0]} samples (paper's Fig. 3)", fontsize="medium")
    outside_legend(ax)
    ax.grid(alpha=0.3)
    return fig


def flight_table(ds: xr.Dataset, variable=None, *, quantile: float = 0.5,
                 fmt: str = "{:.3g}", sel: dict | None = None):
    """Heatmap of a flight table (e.g. ``sustainable_mach (atmosphere, altitude_km)``).

    ``ds`` and ``sel`` as in :func:`flight_table_data`; one axes per ``variable`` (default:
    :func:`table_variables`). With a ``quantile`` dimension the colour is ``quantile``
    (nearest stored) and each cell reads ``value`` over ``[lowest, highest]`` quantile, in
    the format ``fmt``.
    """
    names = table_variables(ds) if variable is None else (
        [variable] if isinstance(variable, str) else list(variable))
    if not names:
        raise ValueError("no variable to tabulate")
    tables = [flight_table_data(ds, v, sel=sel) for v in names]
    nr, nc = (tables[0].sizes[d] for d in tables[0].dims if d != "quantile")
    fig, axes = new_figure(len(names), 1, width=max(6.0, 1.25 * nc + 3.5),
                           row_height=max(3.0, 0.62 * nr + 1.9))
    for ax, name, da in zip(axes[:, 0], names, tables):
        rows_dim, cols_dim = [d for d in da.dims if d != "quantile"]
        title = str(ds[name].attrs.get("label", name)) if name in ds else name
        if "quantile" in da.dims:
            qs = da["quantile"].values.astype(float)
            q = float(qs[np.argmin(np.abs(qs - quantile))])
            centre = da.sel(quantile=q)
            low, high = (da.sel(quantile=x).values.astype(float) for x in (qs.min(), qs.max()))
            extra = lambda i, j: (  # noqa: E731
                f"\n[{fmt.format(low[i, j])}, {fmt.format(high[i, j])}]")
            title = (f"{title}: quantile {q:g} (colour, first line) and "
                     f"[{qs.min():g}, {qs.max():g}] quantiles")
        else:
            centre, extra = da, lambda i, j: ""
        grid = centre.values.astype(float)
        im = ax.imshow(np.ma.masked_invalid(grid), cmap="viridis", aspect="auto", origin="upper")
        vals = grid[np.isfinite(grid)]
        mid = float(0.5 * (vals.min() + vals.max())) if vals.size else 0.0
        annotate_cells(ax, grid, lambda i, j: fmt.format(grid[i, j]) + extra(i, j),
                       lambda v: not v > mid)
        ax.set_xticks(np.arange(grid.shape[1]), [tick(v) for v in da[cols_dim].values])
        ax.set_yticks(np.arange(grid.shape[0]), [tick(v) for v in da[rows_dim].values])
        coord = lambda d: ds[d] if d in ds.coords else da[d]  # noqa: E731
        ax.set_xlabel(label(coord(cols_dim), cols_dim, max_len=40))
        ax.set_ylabel(label(coord(rows_dim), rows_dim, max_len=40))
        ax.set_title(title, fontsize="medium")
        fig.colorbar(im, ax=ax, label=label(da, name))
    return fig
