"""UQ methods: one module per method, sampler and analyser paired over one problem.

Every method module (:mod:`.sobol`, :mod:`.morris`, :mod:`.fast`, :mod:`.pce`,
:mod:`.montecarlo`, :mod:`.shapley`), and each given-data method of :mod:`.given_data`
(``delta``, ``pawn``, ``rbd_fast``: objects with the same attributes), has the same call shape::

    Options: pydantic model                          # the options, their types and defaults
    OPTIONS: dict[str, object]                       # the defaults
    sample(problem, n, seed, **options) -> Design
    analyse(design, outputs, status=None, *, on_failure="error", fill_value=None) -> xarray.Dataset
    n_evaluations(num_vars, n, **options) -> int
    ACCEPTS: frozenset                               # "dependent", "choice": beyond independent
                                                     # continuous inputs (Problem.require)

The arguments every method shares:

``problem`` (:class:`Problem`)
    The uncertain inputs. ``n`` is the method's size (its meaning is the method's) and
    ``seed`` makes the design a pure function of the arguments.
``design`` (:class:`Design`)
    From the same method's ``sample``.
``outputs`` (mapping of str to array ``(n_samples,)``)
    Model outputs in design row order.
``status`` (array of int ``(n_samples,)``, optional)
    0 = ok; anything else marks the sample failed (as does a NaN/inf output).
``on_failure`` (``"error"``, ``"drop"`` or ``"fill"``) and ``fill_value`` (float or mapping)
    What to do with failed samples (raise :class:`FailedSamplesError`, drop them as the
    method's design allows, or replace them by ``fill_value``).
``**options``
    The method's ``Options`` (a pydantic model; ``OPTIONS`` holds the defaults).

The layer knows nothing about the model: it samples the unit cube, maps points to input
values with :meth:`Problem.transform`, and analyses plain arrays of outputs.

Examples
--------
>>> from workbench.methods import Problem, get_method
>>> from workbench.verification import ishigami, ishigami_problem
>>> sobol = get_method("sobol")
>>> design = sobol.sample(ishigami_problem(), 1024, seed=1)
>>> y = ishigami(**design.inputs())
>>> result = sobol.analyse(design, {"y": y})
>>> result["S1"].dims
('output', 'parameter')
"""

from __future__ import annotations

from types import ModuleType

from . import fast, montecarlo, morris, pce, shapley, sobol
from workbench.names import RELIABILITY as _RELIABILITY_NAMES
from .given_data import GIVEN_DATA
from ._design import Design
from ._failures import FailedSamplesError
from .distributions import (DISTRIBUTIONS, ParameterSpec, Problem, make_distribution, support,
                            unknown_name_message)

__all__ = ["METHODS", "RELIABILITY", "DISTRIBUTIONS", "Design", "FailedSamplesError",
           "ParameterSpec", "Problem", "get_method", "make_distribution", "support"]

#: Method name -> module (or given-data method object) with ``OPTIONS``, ``sample``,
#: ``analyse``, ``n_evaluations``. (``RELIABILITY``: the adaptive reliability methods,
#: name -> ``StudyMethod``.)
METHODS: dict[str, ModuleType] = {"sobol": sobol, "morris": morris, "fast": fast, "pce": pce,
                                  "montecarlo": montecarlo, **GIVEN_DATA, "shapley": shapley}


def get_method(name: str) -> ModuleType:
    """Return the module of the UQ method ``name`` (one of ``METHODS``), or the
    :class:`~workbench.methods.reliability.StudyMethod` of one of ``RELIABILITY`` (with
    ``OPTIONS``, ``n_evaluations`` and ``run``); ``ValueError`` suggesting the nearest valid
    name for an unknown one."""
    try:
        if name in METHODS or name in _RELIABILITY_NAMES:
            return METHODS[name] if name in METHODS else __getattr__("RELIABILITY")[name]
    except TypeError:  # an unhashable name
        pass
    raise ValueError(unknown_name_message("method", name, [*METHODS, *_RELIABILITY_NAMES]))


def __getattr__(name: str):
    """``RELIABILITY``, imported on first use (the reliability methods import OpenTURNS)."""
    if name == "RELIABILITY":
        from .reliability import STUDY_METHODS

        return STUDY_METHODS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
