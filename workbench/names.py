"""Archive variable names, defined once for the producers (runs, sweeps, methods) and the
readers (plots, tables, report).

Rules (``docs/archive.md``):

* an analysed output's variable is :func:`variable_name` of its study label
  (``log10(thrust_to_drag)`` -> ``log10_thrust_to_drag``);
* a stored output keeps its name, or gets :data:`SERIES_SUFFIX` when an analysed output
  already took the name (:func:`stored_name`);
* the confidence half-width of a variable ``X`` is ``X_conf`` (:func:`conf_name`), for the
  scalar indices (``S1_conf``) and the time-resolved ones (``S1_series_conf``) alike;
* time-resolved Sobol' indices of stored time series are ``<index>_series``
  (:func:`series_name`) with dims ``(series, parameter, time)``, and
  ``n_effective_series(series, time)``;
* Sobol' indices re-estimated on the first N' base samples are ``<index>_convergence``
  (:func:`convergence_name`) with dims ``(n_base, output, parameter)``.
"""

from __future__ import annotations

import re

__all__ = ["variable_name", "conf_name", "series_name", "convergence_name", "stored_name",
           "SERIES_SUFFIX", "CONF_SUFFIX", "CONVERGENCE_SUFFIX", "TIME_RESOLVED_INDICES",
           "N_EFFECTIVE_SERIES", "FAILURE_PVALUE", "FAILURE_DEPENDENCE", "PCE_Q2",
           "PCE_Q2_FIXED_BASIS", "PCE_Q2_VALIDATION", "PCE_N_VALIDATION", "MAX_HALFWIDTH_CONVERGENCE",
           "AUTO_TARGET", "AUTO_CONVERGED", "EXTENDED_FROM"]

#: Suffix of a confidence half-width variable.
CONF_SUFFIX = "_conf"

#: Suffix of a time-resolved index, and of a stored output whose name is taken.
SERIES_SUFFIX = "_series"

#: Suffix of the indices re-estimated on growing prefixes of a Sobol' design.
CONVERGENCE_SUFFIX = "_convergence"

#: The Sobol' indices computed along time for stored time series.
TIME_RESOLVED_INDICES = ("S1", "ST")

#: Base samples used at each time step of the time-resolved indices.
N_EFFECTIVE_SERIES = "n_effective" + SERIES_SUFFIX

#: p-value of the two-sample Kolmogorov-Smirnov test of the inputs of failed against kept
#: samples, ``(output, parameter)``; and the archive attribute that says which outputs'
#: failures depend on which inputs (their indices are then conditional on success).
FAILURE_PVALUE = "failure_ks_pvalue"
FAILURE_DEPENDENCE = "failure_dependence"

#: PCE accuracy per output: the cross-validated Q2 with the selection redone per fold (the
#: honest one), the leave-one-out Q2 with the selected basis held fixed (optimistic after a
#: selection), the Q2 on the independent validation rows and how many of them were used.
PCE_Q2 = "pce_q2"
PCE_Q2_FIXED_BASIS = "pce_q2_fixed_basis"
PCE_Q2_VALIDATION = "pce_q2_validation"
PCE_N_VALIDATION = "pce_n_validation"

#: ``samples = "auto"`` (Sobol'): the widest 95 % half-width of the reported indices at each
#: stage, ``(n_base)`` beside the ``<index>_convergence`` variables of the stages; and the
#: archive attributes holding the target and whether the last stage met it (0/1).
MAX_HALFWIDTH_CONVERGENCE = "max_halfwidth" + CONVERGENCE_SUFFIX
AUTO_TARGET = "auto_target_halfwidth"
AUTO_CONVERGED = "auto_converged"

#: ``haor run --extend``: the archive attribute holding the N the design was grown from.
EXTENDED_FROM = "extended_from_samples"


def variable_name(label: str) -> str:
    """Return the archive variable name of an analysed output's label.

    Parameters
    ----------
    label : str
        The study label, e.g. ``log10(thrust_to_drag)``.

    Returns
    -------
    str
        NetCDF- and attribute-access-friendly: ``log10_thrust_to_drag``.
    """
    return re.sub(r"[^A-Za-z0-9_]+", "_", label).strip("_")


def conf_name(var: str) -> str:
    """Return the name of the confidence half-width of a variable (``S1`` -> ``S1_conf``)."""
    return var + CONF_SUFFIX


def series_name(index: str) -> str:
    """Return the name of a time-resolved index (``S1`` -> ``S1_series``)."""
    return index + SERIES_SUFFIX


def convergence_name(var: str) -> str:
    """Return the name of an index against N' (``S1`` -> ``S1_convergence``)."""
    return var + CONVERGENCE_SUFFIX


def stored_name(name: str, taken) -> str:
    """Return the variable of a stored output: its name, or ``<name>_series`` if taken.

    Parameters
    ----------
    name : str
        The model output.
    taken : container of str
        Names already used (analysed outputs, sweep dimensions).
    """
    return name + SERIES_SUFFIX if name in taken else name
