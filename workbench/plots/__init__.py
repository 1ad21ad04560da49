"""Matplotlib figures from archive Datasets.

Every function takes an archive :class:`xarray.Dataset` (plus optional selections) and
returns a :class:`matplotlib.figure.Figure`; none shows or writes anything (the report does
the I/O: ``fig.savefig(path)``). Figures are built without :mod:`matplotlib.pyplot`, so
they need no backend and no closing. Variables are selected by named dimensions and axis
labels come from the ``long_name`` and ``units`` attributes.

The plots know nothing of the physics and compute no analysis: they draw what the archive
holds (names from :mod:`workbench.names`).

function                   applies to
=========================  ==============================================================
:func:`sobol_indices`      ``S1``/``ST`` (sobol, fast, pce): bars with interval whiskers
:func:`second_order`       ``S2`` (sobol with second order, pce): heatmap
:func:`morris`             ``mu_star``/``sigma`` (morris)
:func:`convergence`        ``S1_convergence`` (sobol): indices on the first N' base samples
:func:`pce_validation`     pce: leave-one-out prediction against evaluation, Q2
:func:`distributions`      analysed outputs: histogram and ECDF, exceedance probabilities
:func:`excess_thrust_band` ``excess_thrust_curve (sample, speed)``: Fig. 4 band
:func:`altitude_fan`       ``altitude_km (sample, time)``: Fig. 3 percentile fan
:func:`sobol_time_series`  ``S1_series`` (sobol with stored time series)
:func:`flight_table`       ``sustainable_mach (atmosphere, altitude_km[, quantile])``
:func:`importance_factors` ``importance_factor (parameter)`` (reliability methods): bars
:func:`subset_levels`      ``subset_level_* (level)`` (subset simulation): the levels
=========================  ==============================================================
=======
===========================  ==============================================================
function                     applies to
===========================  ==============================================================
:func:`sobol_indices`        ``S1``/``ST`` (sobol, fast, pce; ``S1`` alone: rbd_fast): bars, whiskers
:func:`given_data_indices`   ``delta`` (delta) or ``pawn_median`` (pawn): bars
:func:`second_order`         ``S2`` (sobol with second order, pce): heatmap
:func:`morris`               ``mu_star``/``sigma`` (morris)
:func:`convergence`          ``S1_convergence`` (sobol): indices on the first N' base samples
:func:`pce_validation`       pce: leave-one-out prediction against evaluation, Q2
:func:`distributions`        analysed outputs: histogram and ECDF, exceedance probabilities
:func:`excess_thrust_band`   ``excess_thrust_curve (sample, speed)``: Fig. 4 band
:func:`altitude_fan`         ``altitude_km (sample, time)``: Fig. 3 percentile fan
:func:`sobol_time_series`    ``S1_series`` (sobol with stored time series)
:func:`flight_table`         ``sustainable_mach (atmosphere, altitude_km[, quantile])``
:func:`importance_factors`   ``importance_factor (parameter)`` (reliability methods): bars
:func:`subset_levels`        ``subset_level_* (level)`` (subset simulation): the levels
===========================  ==============================================================

Examples
--------
>>> import workbench
>>> from workbench import plots
>>> ds = workbench.open_archive("out.nc")                       # doctest: +SKIP
>>> for name, func in plots.applicable(ds):                     # doctest: +SKIP
...     func(ds).savefig(f"{name}.png")
"""

from __future__ import annotations

from typing import Callable

import xarray as xr

from ._base import conf_level, method
from .distributions import (altitude_fan, distributions, exceedance_rows, excess_thrust_band,
                            flight_table, flight_table_data, percentile_band, table_variables)
from .indices import (convergence, given_data_indices, morris, pce_validation, second_order,
                      sobol_indices, sobol_time_series)
from .reliability import importance_factors, subset_levels
from workbench.names import (DELTA, FIRST_ORDER, IMPORTANCE_FACTOR, LEVEL_THRESHOLD,
                             convergence_name, pawn_name, series_name)

__all__ = [
    "applicable",
    "conf_level",
    "sobol_indices",
    "given_data_indices",
    "second_order",
    "morris",
    "convergence",
    "pce_validation",
    "distributions",
    "excess_thrust_band",
    "altitude_fan",
    "sobol_time_series",
    "flight_table",
    "flight_table_data",
    "exceedance_rows",
    "percentile_band",
    "importance_factors",
    "subset_levels",
]


def _dims(ds: xr.Dataset, name: str) -> tuple | None:
    return tuple(ds[name].dims) if name in ds.data_vars else None


def _has_sample_output(ds: xr.Dataset) -> bool:
    if "output" not in ds.coords:
        return False
    return any(_dims(ds, str(o)) == ("sample",) for o in ds["output"].values)


def _is_flight_table(ds: xr.Dataset) -> bool:
    names = table_variables(ds)
    if not names or (method(ds) not in ("sweep", "") and "sample" in ds.dims):
        return False
    try:
        flight_table_data(ds, names[0])
    except (ValueError, KeyError):
        return False
    return True


def applicable(ds: xr.Dataset) -> list[tuple[str, Callable]]:
    """The figures that apply to an archive, by its method and its variables.

    Every rule checks the exact dimensions the function draws, so sweep archives (whose
    analysis variables carry the sweep dimensions first) only get the flight table.

    Parameters
    ----------
    ds : xarray.Dataset
        An archive (or a flight table).

    Returns
    -------
    list of (str, callable)
        ``(name, function)`` in report order; ``function(ds)`` returns the Figure and
        ``name`` is a file-name-safe identifier (the report writes ``<name>.png``).
    """
    m = method(ds)
    per_parameter = ("output", "parameter")
    out: list[tuple[str, Callable]] = []
    if _dims(ds, FIRST_ORDER) == per_parameter and _dims(ds, "ST") in (per_parameter, None):
        out.append(("sobol_indices", sobol_indices))
    if per_parameter in (_dims(ds, DELTA), _dims(ds, pawn_name("median"))):
        out.append(("given_data_indices", given_data_indices))
    if _dims(ds, "S2") == ("output", "parameter", "parameter_j"):
        out.append(("second_order", second_order))
    if _dims(ds, "mu_star") == per_parameter and _dims(ds, "sigma") == per_parameter:
        out.append(("morris", morris))
    if (_dims(ds, convergence_name("S1")) == ("n_base",) + per_parameter
            and ds.sizes["n_base"] >= 2):
        out.append(("convergence", convergence))
    if _dims(ds, "pce_loo_prediction") == ("output", "design_sample"):
        out.append(("pce_validation", pce_validation))
    if m != "morris" and _has_sample_output(ds):
        out.append(("distributions", distributions))
    if set(_dims(ds, "excess_thrust_curve") or ()) == {"sample", "speed"}:
        out.append(("excess_thrust_band", excess_thrust_band))
    if set(_dims(ds, "altitude_km") or ()) == {"sample", "time"}:
        out.append(("altitude_fan", altitude_fan))
    if _dims(ds, series_name("S1")) is not None or _dims(ds, series_name("ST")) is not None:
        out.append(("sobol_time_series", sobol_time_series))
    if _is_flight_table(ds):
        out.append(("flight_table", flight_table))
    if _dims(ds, IMPORTANCE_FACTOR) == ("parameter",):
        out.append(("importance_factors", importance_factors))
    if _dims(ds, LEVEL_THRESHOLD) == ("level",):
        out.append(("subset_levels", subset_levels))
    return out
