"""Figures of sensitivity indices: Sobol'/eFAST/PCE bars, second-order heatmaps, Morris
screening, convergence against N, PCE validation and time-resolved Sobol' indices.

The convergence and time-resolved figures re-run the workbench's Sobol' analyser
(:func:`workbench.methods.sobol.analyse`) on the archive's own samples; the design they need
is rebuilt from the archive (:func:`sobol_design`).
"""

from __future__ import annotations

import warnings

import numpy as np
import xarray as xr

from ._base import (conf_level, hard_status, method, new_figure, options, output_label,
                    output_names, output_title, sample_values, units)

__all__ = ["sobol_indices", "second_order", "morris", "convergence", "convergence_indices",
           "pce_validation", "sobol_time_series", "time_resolved_indices", "sobol_design",
           "time_series_names"]

_ANALYSIS_ONLY = ("on_failure", "fill_value")
_S1_COLOR, _ST_COLOR = "#1f77b4", "#d62728"


def _index_units(ds: xr.Dataset, name: str) -> str:
    return units(ds[name], "1") if name in ds else "1"


# ---- S1 / ST bars --------------------------------------------------------------------

def sobol_indices(ds: xr.Dataset, output=None):
    """First- and total-order indices per parameter as bars, with confidence whiskers.

    Works for every archive with ``S1`` and ``ST (output, parameter)``: Sobol' (whiskers
    are the bootstrap half-widths ``S1_conf``/``ST_conf``), eFAST, and PCE (no whiskers).

    Parameters
    ----------
    ds : xarray.Dataset
        An archive.
    output : str or list of str, optional
        Analysed output(s) to draw (default: all, one axes each).

    Returns
    -------
    matplotlib.figure.Figure
        One axes per output; the bar containers are labelled ``"S1 ..."`` and ``"ST ..."``.
    """
    outs = output_names(ds, output)
    params = [str(p) for p in ds["parameter"].values]
    fig, axes = new_figure(len(outs), 1)
    x = np.arange(len(params))
    w = 0.38
    level = conf_level(ds)
    for ax, out in zip(axes[:, 0], outs):
        for k, (name, color, shift, text) in enumerate((
                ("S1", _S1_COLOR, -w / 2, "S1 (first order)"),
                ("ST", _ST_COLOR, w / 2, "ST (total order)"))):
            vals = ds[name].sel(output=out).transpose("parameter").values.astype(float)
            conf = None
            if f"{name}_conf" in ds:
                conf = ds[f"{name}_conf"].sel(output=out).transpose("parameter").values
                text = f"{text}, ± {level:g} interval"
            ax.bar(x + shift, np.nan_to_num(vals), w, yerr=conf, capsize=3, color=color,
                   alpha=0.85, label=text, error_kw={"elinewidth": 1.0, "ecolor": "0.2"})
        ax.axhline(0.0, color="0.3", lw=0.8)
        ax.set_xticks(x, params)
        ax.set_xlabel("uncertain input parameter")
        ax.set_ylabel(f"Sobol' index [{_index_units(ds, 'S1')}]")
        by = f" ({method(ds)})" if method(ds) else ""
        ax.set_title(f"{output_title(ds, out)}: Sobol' indices{by}")
        ax.set_ylim(min(0.0, ax.get_ylim()[0]), max(1.05, ax.get_ylim()[1]))
        ax.legend(fontsize="small", loc="upper right")
        ax.grid(axis="y", alpha=0.3)
    return fig


# ---- S2 heatmap ----------------------------------------------------------------------

def second_order(ds: xr.Dataset, output=None):
    """Second-order indices ``S2 (output, parameter, parameter_j)`` as an annotated heatmap.

    Parameters
    ----------
    ds : xarray.Dataset
        A Sobol' archive with ``second_order = true``, or a PCE archive.
    output : str or list of str, optional
        Analysed output(s) (default: all, one axes each).

    Returns
    -------
    matplotlib.figure.Figure
        One image per output (the diagonal is empty); cells are annotated with the value
        and, for Sobol', the half-width of its interval.
    """
    if "S2" not in ds:
        raise ValueError("the archive has no second-order indices S2 (run sobol with "
                         "second_order = true, or pce)")
    outs = output_names(ds, output)
    params = [str(p) for p in ds["parameter"].values]
    d = len(params)
    fig, axes = new_figure(1, len(outs), width=max(4.5, 4.2 * len(outs)),
                           row_height=max(3.4, 0.55 * d + 2.0))
    for ax, out in zip(axes[0], outs):
        s2 = ds["S2"].sel(output=out).transpose("parameter", "parameter_j").values.astype(float)
        conf = (ds["S2_conf"].sel(output=out).transpose("parameter", "parameter_j").values
                if "S2_conf" in ds else None)
        masked = np.ma.masked_invalid(s2)
        vmax = max(0.05, float(np.nanmax(np.abs(s2))) if np.isfinite(s2).any() else 0.05)
        im = ax.imshow(masked, cmap="RdBu_r", vmin=-vmax, vmax=vmax, origin="upper")
        for i in range(d):
            for j in range(d):
                if not np.isfinite(s2[i, j]):
                    continue
                text = f"{s2[i, j]:.3f}"
                if conf is not None and np.isfinite(conf[i, j]):
                    text += f"\n± {conf[i, j]:.3f}"
                ax.text(j, i, text, ha="center", va="center", fontsize="small",
                        color="white" if abs(s2[i, j]) > 0.6 * vmax else "black")
        ax.set_xticks(np.arange(d), params, rotation=30, ha="right")
        ax.set_yticks(np.arange(d), params)
        ax.set_xlabel("uncertain input parameter j")
        ax.set_ylabel("uncertain input parameter i")
        ax.set_title(f"{output_title(ds, out)}: S2")
        fig.colorbar(im, ax=ax, label=f"second-order Sobol' index [{_index_units(ds, 'S2')}]",
                     shrink=0.85)
    return fig


# ---- Morris --------------------------------------------------------------------------

def morris(ds: xr.Dataset, output=None):
    """Morris screening: ``sigma`` against ``mu_star`` (with its interval) per parameter.

    The dashed lines are ``sigma / mu_star`` = 0.1, 0.5 and 1: below 0.1 an input acts
    almost linearly, above 1 its effect is strongly non-linear or interacting (Garcia
    Sanchez et al. 2014).

    Parameters
    ----------
    ds : xarray.Dataset
        A Morris archive (``mu_star``, ``mu_star_conf``, ``sigma``).
    output : str or list of str, optional
        Analysed output(s) (default: all, one axes each).

    Returns
    -------
    matplotlib.figure.Figure
        One axes per output; the first collection holds the points ``(mu_star, sigma)``.
    """
    outs = output_names(ds, output)
    params = [str(p) for p in ds["parameter"].values]
    fig, axes = new_figure(len(outs), 1, width=7.0, row_height=4.2)
    level = conf_level(ds)
    for ax, out in zip(axes[:, 0], outs):
        mu_star = ds["mu_star"].sel(output=out).transpose("parameter").values.astype(float)
        sigma = ds["sigma"].sel(output=out).transpose("parameter").values.astype(float)
        xerr = (ds["mu_star_conf"].sel(output=out).transpose("parameter").values
                if "mu_star_conf" in ds else None)
        ax.scatter(mu_star, sigma, s=36, color=_S1_COLOR, zorder=3, label="inputs")
        if xerr is not None:
            ax.errorbar(mu_star, sigma, xerr=xerr, fmt="none", ecolor="0.4", capsize=3,
                        lw=1.0, label=f"{level:g} interval of mu*")
        for p, mx, sy in zip(params, mu_star, sigma):
            if np.isfinite(mx) and np.isfinite(sy):
                ax.annotate(p, (mx, sy), xytext=(4, 4), textcoords="offset points",
                            fontsize="small")
        top = np.nanmax(np.concatenate([mu_star + (xerr if xerr is not None else 0), sigma]))
        top = 1.1 * top if np.isfinite(top) and top > 0 else 1.0
        ref = np.array([0.0, top])
        for ratio, ls in ((0.1, ":"), (0.5, "--"), (1.0, "-.")):
            ax.plot(ref, ratio * ref, color="0.6", ls=ls, lw=0.9, label=f"sigma/mu* = {ratio:g}")
        ax.set_xlim(0, top)
        ax.set_ylim(0, top)
        out_units = units(ds[out]) if out in ds else ""
        per = f"{out_units} per unit input quantile" if out_units else "per unit input quantile"
        ax.set_xlabel(f"mu*, mean |elementary effect| [{per}]")
        ax.set_ylabel(f"sigma of the effects [{per}]")
        ax.set_title(f"{output_title(ds, out)}: Morris screening")
        ax.legend(fontsize="x-small", loc="upper left")
        ax.grid(alpha=0.3)
    return fig


# ---- rebuilding the Sobol' design from an archive ------------------------------------

def _sample_options(ds: xr.Dataset) -> dict:
    from workbench.methods import sobol

    opts = {k: v for k, v in options(ds).items() if k not in _ANALYSIS_ONLY}
    if not opts:  # older archives: the design_* attributes
        for key in sobol.OPTIONS:
            if f"design_{key}" in ds.attrs:
                value = ds.attrs[f"design_{key}"]
                opts[key] = bool(value) if key == "second_order" else value
    if "second_order" in opts:
        opts["second_order"] = bool(opts["second_order"])
    for key in ("num_resamples",):
        if key in opts:
            opts[key] = int(opts[key])
    return {k: v for k, v in opts.items() if k in sobol.OPTIONS}


def _study_problem(ds: xr.Dataset, names: list[str]):
    """The study's real Problem (from ``study_text``), or None when it cannot be parsed."""
    text = ds.attrs.get("study_text")
    if not text:
        return None
    try:
        from workbench.methods import Problem
        from workbench.study import parse_study

        study = parse_study(str(text), "<archive study_text>")
        problem = Problem(tuple(study.parameters))
    except Exception:  # noqa: BLE001 - an archive of an older schema: fall back
        return None
    return problem if list(problem.names) == names else None


def sobol_design(ds: xr.Dataset):
    """Rebuild the Saltelli design of a Sobol' archive (rows, groups, options).

    The sampler is a pure function of ``(d, N, seed, options)`` and its unit-cube points do
    not depend on the input distributions, so the design is regenerated with
    :func:`workbench.methods.sobol.sample` and its input values are replaced by the
    archive's ``inputs``. When the study text parses, the regenerated values are checked
    against the archive's (a wrong layout raises instead of giving wrong indices).

    Parameters
    ----------
    ds : xarray.Dataset
        A Sobol' archive.

    Returns
    -------
    workbench.methods.Design

    Raises
    ------
    ValueError
        Not a Sobol' archive, or the regenerated design does not match its samples.
    """
    from workbench.methods import Design, ParameterSpec, Problem, sobol

    if method(ds) != "sobol":
        raise ValueError(f"not a Sobol' archive (method {method(ds)!r})")
    names = [str(p) for p in ds["parameter"].values]
    n = int(ds.attrs.get("design_N", ds.attrs.get("samples", 0)))
    seed = int(ds.attrs.get("design_seed", ds.attrs.get("seed", 0)))
    opts = _sample_options(ds)
    problem = _study_problem(ds, names)
    checked = problem is not None
    if problem is None:  # the analyser uses only the names; the unit points are the same
        problem = Problem(tuple(ParameterSpec(p, "uniform", {"low": 0.0, "high": 1.0})
                                for p in names))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = sobol.sample(problem, n, seed, **opts)
    values = ds["inputs"].transpose("sample", "parameter").values.astype(float)
    if ref.n_samples != values.shape[0]:
        raise ValueError(f"the archive has {values.shape[0]} samples but its Sobol' design "
                         f"(N={n}, d={len(names)}, {opts}) has {ref.n_samples} rows")
    if checked and not np.allclose(ref.values, values, rtol=1e-9, atol=1e-12):
        raise ValueError("the archive's inputs do not match the design regenerated from its "
                         "study (seed, N, options); the rows cannot be grouped")
    # held arrays from here on: the sub-designs below slice them repeatedly
    return Design(method="sobol", problem=problem, unit=ref.unit, values=values, seed=seed,
                  n=n, options=ref.options, group=ref.group)


def _sub_design(design, n_base: int):
    from workbench.methods import Design

    rows = design.group < n_base
    return Design(method="sobol", problem=design.problem, unit=design.unit[rows],
                  values=design.values[rows], seed=design.seed, n=n_base,
                  options=design.options, group=design.group[rows]), rows


def _base_sizes(n: int, halvings: int, min_base: int) -> list[int]:
    sizes = sorted({n // 2**k for k in range(halvings + 1) if n // 2**k >= min_base})
    return sizes or [n]


# ---- indices against N ---------------------------------------------------------------

def convergence_indices(ds: xr.Dataset, output=None, *, halvings: int = 4,
                        min_base: int = 4, num_resamples: int | None = None) -> xr.Dataset:
    """Sobol' indices of a Sobol' archive re-estimated on its first N' base samples.

    For N' = N/2^halvings, ..., N/2, N the first N' Saltelli groups (each ``d + 2`` rows,
    ``2d + 2`` with second order: ``A, AB_1..AB_d, [BA_1..BA_d,] B`` of one base sample) are
    analysed again with :func:`workbench.methods.sobol.analyse`, the archive's failure
    policy and options. The prefix of a scrambled Sobol' sequence is itself a Saltelli
    design, identical to a run with ``samples = N'`` and the same seed.

    Parameters
    ----------
    ds : xarray.Dataset
        A Sobol' archive.
    output : str or list of str, optional
        Analysed output(s) (default: all).
    halvings : int
        Number of halvings of N (default 4: N/16 ... N).
    min_base : int
        Smallest N' used.
    num_resamples : int, optional
        Bootstrap resamples (default: the archive's, so the last point equals the archive).

    Returns
    -------
    xarray.Dataset
        ``S1, S1_conf, ST, ST_conf (n_base, output, parameter)`` and ``n_effective
        (n_base, output)``, coordinate ``n_base`` = N'.
    """
    from workbench.methods import sobol

    outs = output_names(ds, output)
    design = sobol_design(ds)
    if num_resamples is not None:
        design = _with_options(design, num_resamples=int(num_resamples))
    opts = options(ds)
    status = hard_status(ds)
    results = []
    sizes = _base_sizes(design.n, halvings, min_base)
    for n_base in sizes:
        sub, rows = _sub_design(design, n_base)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = sobol.analyse(sub, {o: ds[o].values[rows] for o in outs}, status[rows],
                                on_failure=opts.get("on_failure", "error"),
                                fill_value=opts.get("fill_value"))
        keep = [v for v in ("S1", "S1_conf", "ST", "ST_conf", "n_effective") if v in res]
        results.append(res[keep])
    out = xr.concat(results, dim="n_base", coords="minimal", compat="override",
                    combine_attrs="override")
    out = out.assign_coords(n_base=("n_base", np.array(sizes)))
    out["n_base"].attrs.update(long_name="base samples N'", units="1")
    return out


def _with_options(design, **changes):
    from workbench.methods import Design

    opts = dict(design.options)
    opts.update(changes)
    return Design(method=design.method, problem=design.problem, unit=design.unit,
                  values=design.values, seed=design.seed, n=design.n, options=opts,
                  group=design.group)


def convergence(ds: xr.Dataset, output=None, *, halvings: int = 4, min_base: int = 4,
                num_resamples: int | None = None):
    """S1 and ST with their intervals against the number of base samples N'.

    Computed from the archive's own samples by :func:`convergence_indices` (see there).

    Parameters
    ----------
    ds : xarray.Dataset
        A Sobol' archive.
    output : str or list of str, optional
        Analysed output(s) (default: all; one row of two axes, S1 and ST, each).
    halvings, min_base, num_resamples
        As for :func:`convergence_indices`.

    Returns
    -------
    matplotlib.figure.Figure
        Per output and index one axes with one line per parameter (x: N', log 2 scale)
        and the interval as a shaded band.
    """
    conv = convergence_indices(ds, output, halvings=halvings, min_base=min_base,
                               num_resamples=num_resamples)
    outs = [str(o) for o in conv["output"].values]
    params = [str(p) for p in conv["parameter"].values]
    n = conv["n_base"].values
    fig, axes = new_figure(len(outs), 2, width=10.0, sharey="row")
    colors = [f"C{i % 10}" for i in range(len(params))]
    level = conf_level(ds)
    for row, out in enumerate(outs):
        for col, name in enumerate(("S1", "ST")):
            ax = axes[row, col]
            for p, color in zip(params, colors):
                v = conv[name].sel(output=out, parameter=p).values.astype(float)
                ax.plot(n, v, "o-", color=color, label=p, ms=4)
                if f"{name}_conf" in conv:
                    c = conv[f"{name}_conf"].sel(output=out, parameter=p).values.astype(float)
                    ax.fill_between(n, v - c, v + c, color=color, alpha=0.15, lw=0)
            ax.set_xscale("log", base=2)
            ax.set_xticks(n, [str(int(k)) for k in n])
            ax.minorticks_off()
            ax.axhline(0.0, color="0.3", lw=0.8)
            ax.set_xlabel("base samples N' [1]")
            ax.set_ylabel(f"{name} [{_index_units(ds, name)}]")
            ax.set_title(f"{output_title(ds, out)}: {name} against N' "
                         f"(band: {level:g} interval)", fontsize="medium")
            ax.grid(alpha=0.3)
        axes[row, 1].legend(fontsize="small", loc="best")
    return fig


# ---- PCE validation ------------------------------------------------------------------

def pce_validation(ds: xr.Dataset, output=None):
    """Leave-one-out PCE predictions against the evaluated outputs, with Q2.

    Parameters
    ----------
    ds : xarray.Dataset
        A PCE archive (``pce_loo_prediction (output, design_sample)``, ``pce_q2``).
    output : str or list of str, optional
        Analysed output(s) (default: all, one axes each).

    Returns
    -------
    matplotlib.figure.Figure
        Per output the scatter (first collection: x evaluated, y predicted) and the 1:1
        line; the title gives Q2 and the order.
    """
    if "pce_loo_prediction" not in ds:
        raise ValueError("the archive has no PCE leave-one-out predictions (method pce)")
    outs = output_names(ds, output)
    fig, axes = new_figure(1, len(outs), width=max(4.8, 4.6 * len(outs)), row_height=4.6)
    for ax, out in zip(axes[0], outs):
        pred = ds["pce_loo_prediction"].sel(output=out).values.astype(float)
        y = ds[out].values.astype(float)
        ok = np.isfinite(pred) & np.isfinite(y)
        ax.scatter(y[ok], pred[ok], s=10, alpha=0.6, color=_S1_COLOR,
                   label=f"design points ({int(ok.sum())})")
        if ok.any():
            lo = float(min(y[ok].min(), pred[ok].min()))
            hi = float(max(y[ok].max(), pred[ok].max()))
            pad = 0.03 * (hi - lo or 1.0)
            ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color="0.3", lw=1, ls="--",
                    label="1:1")
        lab = output_label(ds, out)
        ax.set_xlabel(f"evaluated {lab}")
        ax.set_ylabel(f"leave-one-out PCE prediction [{units(ds[out]) or '-'}]")
        q2 = float(ds["pce_q2"].sel(output=out)) if "pce_q2" in ds else np.nan
        order = int(ds["pce_order"].sel(output=out)) if "pce_order" in ds else None
        extra = f", order {order}" if order is not None else ""
        ax.set_title(f"{output_title(ds, out)}: Q2 = {q2:.4f}{extra}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize="small", loc="upper left")
        ax.grid(alpha=0.3)
    return fig


# ---- time-resolved Sobol' indices ----------------------------------------------------

def time_series_names(ds: xr.Dataset) -> list[str]:
    """Stored time series of an archive: data variables with dims ``(sample, time)``."""
    return [str(v) for v, da in ds.data_vars.items()
            if set(da.dims) == {"sample", "time"}]


def time_resolved_indices(ds: xr.Dataset, series=None, *, num_resamples: int = 100,
                          max_times: int = 60) -> xr.Dataset:
    """First- and total-order Sobol' indices at every stored time of a Sobol' archive.

    Each time step of each time series ``(sample, time)`` is analysed as one output by
    :func:`workbench.methods.sobol.analyse` on the archive's design, with
    ``on_failure="drop"`` (a sample that has no value at that time, e.g. after a crash,
    drops its Saltelli group at that time only) and hard-failed samples excluded.

    Parameters
    ----------
    ds : xarray.Dataset
        A Sobol' archive with stored time series.
    series : str or list of str, optional
        Time series to analyse (default: all).
    num_resamples : int
        Bootstrap resamples per time step (default 100: the intervals are indicative).
    max_times : int
        At most this many time steps (evenly spaced, first and last kept) are analysed.

    Returns
    -------
    xarray.Dataset
        ``S1_series, S1_series_conf, ST_series, ST_series_conf (series, parameter, time)``.
        Steps where a series is constant (e.g. its initial value) are NaN.
    """
    from workbench.methods import sobol

    names = time_series_names(ds)
    if series is not None:
        asked = [series] if isinstance(series, str) else list(series)
        bad = [s for s in asked if s not in names]
        if bad:
            raise ValueError(f"no time series {bad[0]!r} (sample, time) in the archive; it "
                             f"has {', '.join(names) or 'none'}")
        names = asked
    if not names:
        raise ValueError("the archive has no time series (variables with dims sample, time)")
    design = _with_options(sobol_design(ds), num_resamples=int(num_resamples))
    time = ds["time"].values
    idx = np.unique(np.linspace(0, time.size - 1, min(time.size, max_times)).round().astype(int))
    status = hard_status(ds)
    shape = (len(names), design.problem.num_vars, idx.size)
    out = {k: np.full(shape, np.nan) for k in ("S1", "S1_conf", "ST", "ST_conf")}
    for s, name in enumerate(names):
        values = sample_values(ds, name, "time")[:, idx]
        outputs = {f"t{k}": values[:, k] for k in range(idx.size)}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = sobol.analyse(design, outputs, status, on_failure="drop")
        for key in out:
            out[key][s] = res[key].transpose("output", "parameter").values.T
    coords = {"series": ("series", names), "parameter": ds["parameter"].values,
              "time": ("time", time[idx], dict(ds["time"].attrs))}
    dims = ("series", "parameter", "time")
    level = float(design.options.get("conf_level", 0.95))
    result = xr.Dataset(coords=coords)
    for key in ("S1", "ST"):
        result[f"{key}_series"] = (dims, out[key], {"units": "1", "long_name":
                                                    f"{key} Sobol' index at each time"})
        result[f"{key}_series_conf"] = (dims, out[f"{key}_conf"], {
            "units": "1", "long_name": f"half-width of the {level:g} bootstrap interval"})
    return result


def sobol_time_series(ds: xr.Dataset, series=None, *, indices=("S1", "ST"),
                      num_resamples: int = 100, max_times: int = 60):
    """Sobol' indices along a trajectory: one line per parameter against time.

    Uses ``S1_series``/``ST_series (series, parameter, time)`` when the archive has them
    (with ``*_series_conf`` bands if present); otherwise computes them from the archive's
    time series with :func:`time_resolved_indices`.

    Parameters
    ----------
    ds : xarray.Dataset
        An archive with ``S1_series``, or a Sobol' archive with stored time series.
    series : str or list of str, optional
        Series to draw (default: all; one row each).
    indices : tuple of {"S1", "ST"}
        Indices to draw (one column each).
    num_resamples, max_times
        As for :func:`time_resolved_indices` (only when computing).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if "S1_series" in ds or "ST_series" in ds:
        res = ds
        if series is not None:
            res = ds.sel(series=[series] if isinstance(series, str) else list(series))
    else:
        res = time_resolved_indices(ds, series, num_resamples=num_resamples,
                                    max_times=max_times)
    indices = [i for i in indices if f"{i}_series" in res]
    if not indices:
        raise ValueError("no S1_series or ST_series to draw")
    names = [str(s) for s in res["series"].values]
    params = [str(p) for p in res["parameter"].values]
    fig, axes = new_figure(len(names), len(indices), width=5.0 * len(indices) + 1.0,
                           sharex=True)
    t = res["time"]
    for r, name in enumerate(names):
        for c, key in enumerate(indices):
            ax = axes[r, c]
            for i, p in enumerate(params):
                v = res[f"{key}_series"].sel(series=name, parameter=p).transpose("time").values
                ax.plot(t.values, v, color=f"C{i % 10}", label=p, lw=1.5)
                if f"{key}_series_conf" in res:
                    cf = res[f"{key}_series_conf"].sel(series=name, parameter=p)
                    cf = cf.transpose("time").values
                    ax.fill_between(t.values, v - cf, v + cf, color=f"C{i % 10}", alpha=0.15,
                                    lw=0)
            ax.set_ylim(-0.05, 1.05)
            what = ds[name].attrs.get("long_name", name) if name in ds else name
            ax.set_title(f"{key} of {what}", fontsize="medium")
            ax.set_ylabel(f"{key} [{units(res[f'{key}_series'], '1')}]")
            ax.set_xlabel(_time_label(t))
            ax.grid(alpha=0.3)
        axes[r, -1].legend(fontsize="small", loc="best")
    return fig


def _time_label(t) -> str:
    u = t.attrs.get("units", "")
    name = t.attrs.get("long_name", "time")
    return f"{name} [{u}]" if u else str(name)
