"""Figures of the reliability methods: importance factors and subset-simulation levels.

They draw what a reliability archive holds (``docs/archive.md``, names from
:mod:`workbench.archive.names`); nothing is re-estimated.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from workbench.archive import names as N

from ._base import new_figure

__all__ = ["importance_factors", "subset_levels"]


def importance_factors(ds: xr.Dataset):
    """Importance factors ``alpha_i^2`` of a reliability archive's design point as horizontal
    bars, largest on top, each annotated with the design point in input units and coloured by
    the sign of its standard-space coordinate (``u* > 0``: above the input's median)."""
    params = [str(p) for p in ds["parameter"].values]
    alpha2 = np.asarray(ds[N.IMPORTANCE_FACTOR].values, dtype=float)
    u = np.asarray(ds[N.DESIGN_POINT_STANDARD].values, dtype=float)
    x = np.asarray(ds[N.DESIGN_POINT].values, dtype=float)
    order = np.argsort(np.nan_to_num(alpha2, nan=-1.0))
    fig, axes = new_figure(1, 1, row_height=max(2.6, 0.45 * len(params) + 1.2))
    ax = axes[0, 0]
    y = np.arange(len(params))
    colors = np.where(u[order] >= 0, "#d62728", "#1f77b4")
    ax.barh(y, np.nan_to_num(alpha2[order]), color=colors, label="importance factor")
    for k, i in enumerate(order):
        ax.annotate(f" x* = {x[i]:.4g} (u* = {u[i]:+.2f})", (np.nan_to_num(alpha2[i]), k),
                    va="center", fontsize=8)
    ax.set_yticks(y, [params[i] for i in order])
    ax.set_xlim(0, 1.25)
    ax.set_xlabel("importance factor (u*_i / |u*|)^2   (red: above the median, blue: below)")
    ax.set_title(f"{ds.attrs.get('method', '')}: P({ds.attrs.get('event', '')}) = "
                 f"{float(ds[N.PROBABILITY]):.3g}, beta = {float(ds[N.RELIABILITY_INDEX]):.3g}")
    return fig


def subset_levels(ds: xr.Dataset):
    """Subset simulation's levels (an archive's ``subset_level_* (level)``): the intermediate
    threshold per level (the event's dashed), and ``P(F_k)`` (log scale) with the conditional
    probabilities annotated."""
    level = np.asarray(ds[N.LEVEL].values)
    thresholds = np.asarray(ds[N.LEVEL_THRESHOLD].values, dtype=float)
    cumulative = np.asarray(ds[N.LEVEL_PROBABILITY].values, dtype=float)
    conditional = np.asarray(ds[N.LEVEL_CONDITIONAL_PROBABILITY].values, dtype=float)
    fig, axes = new_figure(1, 2)
    ax = axes[0, 0]
    ax.plot(level, thresholds, "o-", label="intermediate threshold")
    if "event_threshold" in ds.attrs:
        ax.axhline(float(ds.attrs["event_threshold"]), ls="--", color="k",
                   label="event threshold")
    ax.set_xlabel("level k")
    ax.set_ylabel(str(ds.attrs.get("event_output", "output")))
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    ax = axes[0, 1]
    ax.semilogy(level, cumulative, "o-", label="P(F_k)")
    for k, p, c in zip(level, cumulative, conditional):
        ax.annotate(f"{c:.2g}", (k, p), textcoords="offset points", xytext=(4, 4), fontsize=8)
    p_hat, low, high = (float(ds[k]) for k in (N.PROBABILITY, N.PROBABILITY_LOW,
                                                N.PROBABILITY_HIGH))
    if np.isfinite(low) and np.isfinite(high) and high > 0:
        ax.errorbar([level[-1]], [p_hat], yerr=[[p_hat - max(low, 1e-300)], [high - p_hat]],
                    fmt="none", color="k", capsize=4, label="95 % interval")
    ax.set_xlabel("level k (annotated: P(F_k | F_k-1))")
    ax.set_ylabel("probability")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    fig.suptitle(f"subset simulation of P({ds.attrs.get('event', '')})")
    return fig
