"""Reliability methods: the probability of a threshold event, its design point and importance.

Every function of this module has the same call shape::

    method(model, marginals, event, *, seed, ...) -> ReliabilityResult

* ``model`` is a vectorised Python callable ``f(X) -> y``: ``X`` is an array ``(n, d)`` of
  input values in the column order of ``marginals``, ``y`` an array ``(n,)`` of the event's
  output. It is wrapped in ``openturns.PythonFunction(d, 1, func_sample=...)`` so that
  OpenTURNS always calls it on whole blocks of points (a FORM gradient is one block of
  ``2 d`` points, a subset-simulation Markov step one block of ``conditional_probability *
  n_per_level`` points, importance sampling one block of ``n`` points).
* ``marginals`` are the independent inputs: a list of ``(name, chaospy distribution)`` pairs
  as :mod:`workbench.methods.distributions` builds them, or a
  :class:`~workbench.methods.distributions.Problem`. Each marginal is converted to the
  equivalent :mod:`openturns` distribution (:func:`to_openturns`, checked on its quantiles).
* ``event`` is an :class:`Event`: ``output direction threshold``, e.g.
  ``Event("sustainable_mach", 5.0, ">=")``.

Conventions
-----------
Limit state
    The event is OpenTURNS' ``ThresholdEvent(Y, operator, threshold)`` with ``Y = f(X)`` and the
    operator of ``direction`` (``">="`` -> ``GreaterOrEqual`` ...). Written as a limit-state
    function, ``g(x) = threshold - f(x)`` for ``">="``/``">"`` and ``g(x) = f(x) - threshold``
    for ``"<="``/``"<"``; the event (the "failure" of reliability texts) is ``g <= 0``
    (:meth:`Event.limit_state`). Strict and non-strict directions have the same probability
    for a continuous output.
Standard space
    OpenTURNS' iso-probabilistic transformation of the joint distribution; for independent
    marginals it is ``u_i = Phi^-1(F_i(x_i))`` for each input. Design points are given in both
    spaces; importance factors are ``alpha_i^2 = (u*_i / |u*|)^2`` (they sum to 1).
Probability and interval
    ``probability`` with a 95 % interval ``[probability_low, probability_high]``. FORM and
    SORM are approximations without a sampling error: their bounds are NaN (run
    :func:`importance_sampling` around the FORM design point for an interval). Subset
    simulation reports a log-normal interval from its coefficient of variation, importance
    sampling the normal (CLT) interval clipped at 0. ``reliability_index`` is the
    generalised index ``-Phi^-1(probability)``; ``log10_probability`` stays finite for
    probabilities that underflow a double (FORM/SORM at reliability indices above ~37).
Failed evaluations
    A non-finite model value (NaN or +-inf) is a failed evaluation; every result counts them
    (``failed_evaluations``). ``on_failure="error"`` (default) raises
    :class:`FailedEvaluationError` at the first block containing one. ``on_failure="outside"``
    replaces it by a value far outside the event (the point is counted as not in the event,
    so sampling estimates become lower bounds when failures are frequent); FORM and SORM
    still refuse a design point whose own evaluation failed.
Randomness
    OpenTURNS has one global random generator. Each call sets it with
    ``ot.RandomGenerator.SetSeed(seed)`` and leaves it in the state the run produced: the same
    seed gives the same numbers, and any other code using OpenTURNS' generator must seed it
    itself. FORM and SORM draw no random numbers (the seed is accepted for the common call
    shape).

References
----------
* Hasofer, A. M. & Lind, N. C. (1974). Exact and invariant second-moment code format. *J.
  Eng. Mech. Div.* 100(1), 111-121. Rackwitz, R. & Fiessler, B. (1978). Structural
  reliability under combined random load sequences. *Comput. Struct.* 9, 489-494 (FORM).
* Breitung, K. (1984). Asymptotic approximations for multinormal integrals. *J. Eng. Mech.*
  110(3), 357-366 (SORM).
* Au, S.-K. & Beck, J. L. (2001). Estimation of small failure probabilities in high
  dimensions by subset simulation. *Probab. Eng. Mech.* 16(4), 263-277.
* OpenTURNS documentation: FORM, SORM, SubsetSampling, ProbabilitySimulationAlgorithm,
  ImportanceSamplingExperiment (https://openturns.github.io/openturns/latest/).

Examples
--------
>>> import chaospy
>>> from workbench.methods.reliability import Event, form
>>> marginals = [("x1", chaospy.Normal(0, 1)), ("x2", chaospy.Normal(0, 1))]
>>> res = form(lambda x: x[:, 0] + x[:, 1], marginals, Event("y", 3 * 2 ** 0.5, ">="))
>>> round(res.reliability_index, 6)
3.0
"""

from __future__ import annotations

import inspect
import math
import numbers
import re
from dataclasses import dataclass, field
from typing import Annotated, Callable, Literal, Sequence

import chaospy
import numpy as np
import openturns as ot
from pydantic import Field
from scipy import special

from workbench import names as N

from ._design import Finite, MethodOptions, check_int, resolve_options
from .distributions import Problem, make_distribution, unknown_name_message

__all__ = [
    "DIRECTIONS",
    "SOLVERS",
    "SORM_FORMULAS",
    "Event",
    "FailedEvaluationError",
    "ReliabilityResult",
    "to_openturns",
    "joint_distribution",
    "form",
    "sorm",
    "subset",
    "importance_sampling",
    "FormOptions",
    "SormOptions",
    "SubsetOptions",
    "ImportanceSamplingOptions",
    "StudyMethod",
    "STUDY_METHODS",
]

#: Event direction -> OpenTURNS comparison operator class.
DIRECTIONS: dict[str, type] = {
    ">=": ot.GreaterOrEqual,
    ">": ot.Greater,
    "<=": ot.LessOrEqual,
    "<": ot.Less,
}

#: FORM/SORM nearest-point solvers (OpenTURNS optimisation algorithms).
SOLVERS: tuple[str, ...] = ("AbdoRackwitz", "Cobyla", "SQP")

#: SORM formulas OpenTURNS computes; the one asked for is ``probability``.
SORM_FORMULAS: tuple[str, ...] = ("breitung", "hohenbichler", "tvedt")

FAILURE_POLICIES: tuple[str, ...] = ("error", "outside")

_Z95 = 1.959963984540054  # Phi^-1(0.975)
_LN10 = math.log(10.0)


class FailedEvaluationError(RuntimeError, ValueError):
    """The model returned a non-finite value where the method cannot use one.

    A ``ValueError`` too, so that ``haor run`` reports it in one line (exit code 2), as it
    reports the other methods' :class:`~workbench.methods.FailedSamplesError`.

    Attributes
    ----------
    point : numpy.ndarray, shape (d,)
        The first input point (physical units) whose evaluation failed.
    count : int
        Failed evaluations in the block.
    """

    def __init__(self, message: str, point: np.ndarray, count: int):
        super().__init__(message)
        self.point = point
        self.count = count


# --------------------------------------------------------------------------------------------
# Event
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Event:
    """A threshold event ``output direction threshold`` on one model output.

    Parameters
    ----------
    output : str
        The output's name (``"sustainable_mach"``, ``"required_ozone_scale"`` ...).
    threshold : float
        A finite threshold.
    direction : {">=", ">", "<=", "<"}
        The event is ``output >= threshold`` (and so on).

    Notes
    -----
    Limit state: ``g = threshold - y`` for ``>=``/``>``, ``g = y - threshold`` for ``<=``/``<``;
    the event is ``g <= 0``. In OpenTURNS it is ``ThresholdEvent(Y, operator, threshold)``
    with the operator of :data:`DIRECTIONS`.

    Raises
    ------
    ValueError
        Empty output name, non-finite threshold, unknown direction (the message names the
        valid ones).

    Examples
    --------
    >>> Event("sustainable_mach", 5.0, ">=").occurs([4.0, 5.0, 6.0]).tolist()
    [False, True, True]
    """

    output: str
    threshold: float
    direction: str

    def __post_init__(self) -> None:
        if not isinstance(self.output, str) or not self.output:
            raise ValueError(f"event output must be a non-empty output name, got {self.output!r}")
        if isinstance(self.threshold, bool) or not isinstance(self.threshold, numbers.Real):
            raise ValueError(f"event threshold must be a number, got {self.threshold!r}")
        if not math.isfinite(float(self.threshold)):
            raise ValueError(f"event threshold must be finite, got {self.threshold!r}")
        object.__setattr__(self, "threshold", float(self.threshold))
        if self.direction not in DIRECTIONS:
            raise ValueError("event direction: " + unknown_name_message("direction", self.direction, DIRECTIONS))

    @property
    def upper(self) -> bool:
        """bool: True for ``>=``/``>`` (the event is the upper tail of the output)."""
        return self.direction.startswith(">")

    def operator(self) -> ot.ComparisonOperator:
        """Return the OpenTURNS comparison operator of the direction."""
        return ot.ComparisonOperator(DIRECTIONS[self.direction]())

    def limit_state(self, y) -> np.ndarray:
        """Return the limit-state values ``g`` (event: ``g <= 0``) of output values ``y``."""
        y = np.asarray(y, dtype=float)
        return self.threshold - y if self.upper else y - self.threshold

    def occurs(self, y) -> np.ndarray:
        """Return whether the event occurs for output values ``y`` (bool array)."""
        y = np.asarray(y, dtype=float)
        ops = {">=": np.greater_equal, ">": np.greater, "<=": np.less_equal, "<": np.less}
        return ops[self.direction](y, self.threshold)

    def __str__(self) -> str:
        return f"{self.output} {self.direction} {self.threshold:g}"


# --------------------------------------------------------------------------------------------
# Result
# --------------------------------------------------------------------------------------------


@dataclass
class ReliabilityResult:
    """The result of one reliability method (the same fields for every method).

    Attributes
    ----------
    method : str
        ``"form"``, ``"sorm"``, ``"subset"`` or ``"importance_sampling"``.
    event : Event
    names : tuple of str
        Input names, the order of the design point and importance factors.
    probability : float
        The event's probability (FORM: ``Phi(-beta)``; SORM: the formula asked for, Breitung
        by default). May underflow to 0 for FORM/SORM: see ``log10_probability``.
    probability_low, probability_high : float
        95 % interval. NaN for FORM and SORM (approximations without a sampling error).
    log10_probability : float
        ``log10(probability)``, computed without underflow for FORM/SORM.
    reliability_index : float
        Generalised reliability index ``-Phi^-1(probability)`` (FORM: the Hasofer-Lind index).
    evaluations : int
        Model evaluations used (points, not calls), including failed ones.
    failed_evaluations : int
        Evaluations with a non-finite value.
    design_point_physical, design_point_standard : numpy.ndarray, shape (d,)
        Most probable point of the event in input units and in standard space. Subset
        simulation: the event sample closest to the origin in standard space; importance
        sampling: the design point it was centred on.
    importance_factors : numpy.ndarray, shape (d,)
        ``(u*_i / |u*|)^2``, summing to 1 (subset simulation: from the mean of the event
        samples in standard space, OpenTURNS' convention for simulation results).
    coefficient_of_variation : float
        Of the probability estimate (NaN for FORM/SORM).
    converged : bool
    message : str
        How the run ended, in words.
    level_thresholds, level_probabilities : numpy.ndarray or None
        Subset simulation only: the intermediate threshold of each level (the last one is the
        event's threshold) and the probability reached after it (cumulative product of the
        conditional probabilities).
    level_conditional_probabilities : numpy.ndarray or None
        Subset simulation only: ``P(F_k | F_{k-1})`` per level.
    details : dict
        Method-specific extras (SORM: every formula and the curvatures; FORM: the Hasofer
        index, the limit-state value at the design point, the solver ...).
    """

    method: str
    event: Event
    names: tuple[str, ...]
    probability: float
    probability_low: float
    probability_high: float
    log10_probability: float
    reliability_index: float
    evaluations: int
    failed_evaluations: int
    design_point_physical: np.ndarray
    design_point_standard: np.ndarray
    importance_factors: np.ndarray
    coefficient_of_variation: float
    converged: bool
    message: str
    level_thresholds: np.ndarray | None = None
    level_probabilities: np.ndarray | None = None
    level_conditional_probabilities: np.ndarray | None = None
    details: dict = field(default_factory=dict)

    def to_dataset(self):
        """Return the result as an :class:`xarray.Dataset` with the archive's variable names.

        Scalars ``probability``, ``probability_low``, ``probability_high``,
        ``log10_probability``, ``reliability_index``, ``coefficient_of_variation``,
        ``evaluations``, ``failed_evaluations``, ``converged``; per ``parameter``:
        ``design_point``, ``design_point_standard``, ``importance_factor``; subset simulation
        per ``level``: ``subset_level_threshold``, ``subset_level_probability`` (cumulative)
        and ``subset_level_conditional_probability``. Attributes: ``method``, ``event``
        (``"output direction threshold"``), ``event_output``, ``event_direction``,
        ``event_threshold``, ``message``.
        """
        import xarray as xr

        ds = xr.Dataset(coords={"parameter": ("parameter", np.array(self.names, dtype=object),
                                              {"long_name": "uncertain input parameter"})})

        def put(name, dims, data, units, long_name):
            ds[name] = (dims, np.asarray(data))
            ds[name].attrs.update(units=units, long_name=long_name)

        interval = ("95 % sampling interval" if np.isfinite(self.probability_low)
                    else "NaN: FORM/SORM are approximations without a sampling interval")
        put(N.PROBABILITY, (), self.probability, "1", f"probability of {self.event}")
        put(N.PROBABILITY_LOW, (), self.probability_low, "1", f"lower bound, {interval}")
        put(N.PROBABILITY_HIGH, (), self.probability_high, "1", f"upper bound, {interval}")
        put(N.LOG10_PROBABILITY, (), self.log10_probability, "1", "log10 of the probability")
        put(N.RELIABILITY_INDEX, (), self.reliability_index, "1",
            "generalised reliability index -Phi^-1(probability)")
        put(N.COEFFICIENT_OF_VARIATION, (), self.coefficient_of_variation, "1",
            "coefficient of variation of the probability estimate")
        put(N.EVALUATIONS, (), self.evaluations, "1", "model evaluations")
        put(N.FAILED_EVALUATIONS, (), self.failed_evaluations, "1",
            "model evaluations with a non-finite value")
        put(N.CONVERGED, (), np.int8(self.converged), "1", "1 if the method converged")
        put(N.DESIGN_POINT, ("parameter",), self.design_point_physical, "",
            "design point (most probable point of the event) in input units")
        put(N.DESIGN_POINT_STANDARD, ("parameter",), self.design_point_standard, "1",
            "design point in standard normal space")
        put(N.IMPORTANCE_FACTOR, ("parameter",), self.importance_factors, "1",
            "importance factor (u*_i / |u*|)^2")
        if self.level_thresholds is not None:
            ds = ds.assign_coords({N.LEVEL: (N.LEVEL, np.arange(1, len(self.level_thresholds) + 1))})
            put(N.LEVEL_THRESHOLD, (N.LEVEL,), self.level_thresholds, "",
                f"intermediate threshold of {self.event.output} per subset level")
            put(N.LEVEL_PROBABILITY, (N.LEVEL,), self.level_probabilities, "1",
                "probability reached after each subset level")
            put(N.LEVEL_CONDITIONAL_PROBABILITY, (N.LEVEL,),
                self.level_conditional_probabilities, "1",
                "conditional probability P(F_k | F_k-1) per subset level")
        ds.attrs.update(method=self.method, event=str(self.event), event_output=self.event.output,
                        event_direction=self.event.direction,
                        event_threshold=self.event.threshold, message=self.message)
        return ds

    def summary(self) -> str:
        """Return a few lines for a terminal: probability, interval, index, design point."""
        lines = [f"{self.method}: P({self.event}) = {self.probability:.4g}"
                 + (f"  [{self.probability_low:.4g}, {self.probability_high:.4g}]"
                    if np.isfinite(self.probability_low) else "  (no sampling interval)"),
                 f"  log10 P = {self.log10_probability:.4f}, reliability index = "
                 f"{self.reliability_index:.4f}, {self.evaluations} evaluations"
                 f" ({self.failed_evaluations} failed)",
                 f"  converged: {self.converged} ({self.message})"]
        if np.all(np.isfinite(self.design_point_physical)):
            lines.append("  design point (what must be true):")
            for i, name in enumerate(self.names):
                lines.append(f"    {name:>24s} = {self.design_point_physical[i]:.6g}"
                             f"  (u = {self.design_point_standard[i]:+.3f},"
                             f" importance {self.importance_factors[i]:.3f})")
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Marginals: chaospy -> OpenTURNS
# --------------------------------------------------------------------------------------------

_NUMBER = re.compile(r"^(?:np\.)?(?:float\d*|int\d*)?\(?\s*([-+0-9.eEinfa]+)\s*\)?$")


def _chaospy_args(dist: chaospy.Distribution) -> dict[str, float]:
    """The constructor arguments of a chaospy distribution, by name, from its repr args."""
    cls = type(dist)
    try:
        params = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
        raw = list(dist._repr_args)
    except (AttributeError, TypeError, ValueError):
        raise ValueError(f"marginal {dist!r}: cannot read the parameters of a {cls.__name__}") from None
    out: dict[str, float] = {}
    for i, item in enumerate(raw):
        if isinstance(item, str) and "=" in item:
            key, text = item.split("=", 1)
        else:
            if i >= len(params):
                raise ValueError(f"marginal {dist!r}: unexpected parameter {item!r}")
            key, text = params[i], item
        if isinstance(item, numbers.Real) and not isinstance(item, bool):
            value = float(item)
        else:
            m = _NUMBER.match(str(text).strip())
            if not m:
                raise ValueError(f"marginal {dist!r}: parameter {key} = {text!r} is not a number "
                                 "(only scalar, non-composed chaospy distributions are supported)")
            value = float(m.group(1))
        out[key.strip()] = value
    return out


def to_openturns(dist) -> ot.Distribution:
    """Return the OpenTURNS distribution equal to a chaospy marginal (or a ParameterSpec).

    Supported: the workbench families (:data:`workbench.methods.distributions.DISTRIBUTIONS`)
    as :func:`~workbench.methods.distributions.make_distribution` builds them:

    ===========================================  ==============================================
    chaospy                                      OpenTURNS
    ===========================================  ==============================================
    ``Uniform(lower, upper)``                    ``Uniform(a, b)``
    ``LogUniform(ln a, ln b)``                   ``LogUniform(ln a, ln b)``
    ``Normal(mu, sigma)``                        ``Normal(mu, sigma)``
    ``TruncNormal(lower, upper, mu, sigma)``     ``TruncatedNormal(mu, sigma, a, b)``
    ``LogNormal(mu, sigma, shift, scale)``       ``LogNormal(mu + ln scale, sigma, shift)``
    ``Triangle(lower, midpoint, upper)``         ``Triangular(a, m, b)``
    ``Beta(alpha, beta, lower, upper)``          ``Beta(alpha, beta, a, b)``
    ===========================================  ==============================================

    Parameters
    ----------
    dist : chaospy.Distribution or ParameterSpec
        One marginal.

    Returns
    -------
    openturns.Distribution

    Raises
    ------
    ValueError
        Another family, or a conversion whose quantiles differ from chaospy's by more than
        1e-9 (relative to the distribution's scale) at probabilities 1e-6 ... 1 - 1e-6.
    """
    from .distributions import ParameterSpec

    if isinstance(dist, ParameterSpec):
        dist = make_distribution(dist)
    if not isinstance(dist, chaospy.Distribution):
        raise ValueError(f"marginal must be a chaospy distribution, got {type(dist).__name__}")
    name = type(dist).__name__
    a = _chaospy_args(dist)
    g = a.get
    if name == "Uniform":
        out = ot.Uniform(g("lower", 0.0), g("upper", 1.0))
    elif name == "LogUniform":
        out = ot.LogUniform(g("lower", 0.0), g("upper", 1.0))
    elif name == "Normal":
        out = ot.Normal(g("mu", 0.0), g("sigma", 1.0))
    elif name == "TruncNormal":
        out = ot.TruncatedNormal(g("mu", 0.0), g("sigma", 1.0), g("lower", -1.0), g("upper", 1.0))
    elif name == "LogNormal":
        scale = g("scale", 1.0)
        if scale <= 0:
            raise ValueError(f"marginal {dist!r}: LogNormal scale must be > 0")
        out = ot.LogNormal(g("mu", 0.0) + math.log(scale), g("sigma", 1.0), g("shift", 0.0))
    elif name == "Triangle":
        out = ot.Triangular(g("lower", -1.0), g("midpoint", 0.0), g("upper", 1.0))
    elif name == "Beta":
        out = ot.Beta(g("alpha"), g("beta"), g("lower", 0.0), g("upper", 1.0))
    else:
        raise ValueError(f"marginal {dist!r}: {name} has no OpenTURNS conversion; supported: "
                         "Uniform, LogUniform, Normal, TruncNormal, LogNormal, Triangle, Beta "
                         "(the workbench's distribution families)")
    _check_conversion(dist, out)
    return out


_CHECK_P = np.array([1e-6, 1e-3, 0.05, 0.25, 0.5, 0.75, 0.95, 0.999, 1 - 1e-6])


def _check_conversion(cdist: chaospy.Distribution, odist: ot.Distribution) -> None:
    q_ot = np.array(odist.computeQuantile(_CHECK_P)).ravel()
    q_cp = np.asarray(cdist.inv(_CHECK_P), dtype=float).ravel()
    scale = max(float(np.ptp(q_ot)), 1e-300)
    err = np.max(np.abs(q_ot - q_cp)) / scale
    if not err <= 1e-9:
        raise ValueError(f"marginal {cdist!r}: the OpenTURNS conversion {odist} differs from it "
                         f"(quantile error {err:.2g} of its range); please report this")


def _marginals(marginals) -> tuple[tuple[str, ...], list[ot.Distribution]]:
    if isinstance(marginals, Problem):
        return marginals.names, [to_openturns(p) for p in marginals.parameters]
    if isinstance(marginals, (str, bytes)) or not isinstance(marginals, Sequence):
        raise ValueError("marginals must be a list of (name, chaospy distribution) pairs or a "
                         f"Problem, got {type(marginals).__name__}")
    if len(marginals) == 0:
        raise ValueError("marginals is empty: give at least one (name, chaospy distribution) pair")
    names, dists = [], []
    for i, item in enumerate(marginals):
        if not (isinstance(item, (tuple, list)) and len(item) == 2):
            raise ValueError(f"marginals[{i}] must be a (name, chaospy distribution) pair, got {item!r}")
        name, dist = item
        if not isinstance(name, str) or not name:
            raise ValueError(f"marginals[{i}]: the name must be a non-empty string, got {name!r}")
        try:
            dists.append(to_openturns(dist))
        except ValueError as exc:
            raise ValueError(f"marginals[{i}] ({name!r}): {exc}") from None
        names.append(name)
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ValueError(f"marginals: duplicate names {', '.join(dupes)}")
    return tuple(names), dists


def joint_distribution(marginals) -> ot.Distribution:
    """Return the OpenTURNS joint distribution of independent marginals.

    Parameters
    ----------
    marginals : list of (str, chaospy.Distribution) or Problem

    Returns
    -------
    openturns.JointDistribution
        Independent copula, marginals in the given order, described by the input names.
    """
    names, dists = _marginals(marginals)
    return _joint(names, dists)


def _joint(names, dists) -> ot.Distribution:
    joint = ot.JointDistribution(dists)
    joint.setDescription(list(names))
    return joint


# --------------------------------------------------------------------------------------------
# The wrapped model
# --------------------------------------------------------------------------------------------


class _Model:
    """The user's vectorised model as a block-evaluated, counted OpenTURNS function."""

    #: Relative finite-difference steps of the gradient and of the Hessian (OpenTURNS'
    #: defaults are the same numbers, but absolute: 1e-5 and 1e-4).
    GRADIENT_STEP = 1e-5
    HESSIAN_STEP = 1e-4

    def __init__(self, model: Callable, d: int, event: Event, on_failure: str,
                 dists: Sequence[ot.Distribution] = ()):
        if not callable(model):
            raise ValueError(f"model must be a callable f(X: (n, d) array) -> (n,) array, got "
                             f"{type(model).__name__}")
        if on_failure not in FAILURE_POLICIES:
            raise ValueError("on_failure: " + unknown_name_message("policy", on_failure, FAILURE_POLICIES))
        self.model, self.d, self.event, self.on_failure = model, d, event, on_failure
        self.evaluations = 0
        self.failed = 0
        self.calls = 0
        self.error: BaseException | None = None
        self.last: tuple[np.ndarray, np.ndarray] | None = None  # the last block (x, y)
        # The replacement of a failed value: far outside the event, finite for OpenTURNS.
        big = 1e6 * max(1.0, abs(event.threshold))
        self.outside = event.threshold - big if event.upper else event.threshold + big
        # Finite-difference scale and support of every input: steps are relative to
        # max(|x_i|, sd_i) and kept inside the support (a lognormal design point at 1e-6
        # must not be differentiated at a negative value).
        self.scale = np.array([_scale(di) for di in dists]) if dists else np.ones(d)
        self.lower = np.array([di.getRange().getLowerBound()[0] for di in dists]) if dists \
            else np.full(d, -np.inf)
        self.upper = np.array([di.getRange().getUpperBound()[0] for di in dists]) if dists \
            else np.full(d, np.inf)
        self.function = ot.PythonFunction(d, 1, func_sample=self._block,
                                          gradient=self._gradient, hessian=self._hessian)

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        """Evaluate ``(n, d)`` points (counted), returning the raw values ``(n,)``."""
        x = np.ascontiguousarray(x, dtype=float)
        y = self.model(x)
        try:
            y = np.asarray(y, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"model must return a float array of shape ({len(x)},), got "
                             f"{type(y).__name__}") from None
        if y.shape not in ((len(x),), (len(x), 1)):
            raise ValueError(f"model must return an array of shape ({len(x)},) for {len(x)} "
                             f"points of shape ({len(x)}, {self.d}); got shape {y.shape}")
        self.calls += 1
        self.evaluations += len(x)
        y = y.reshape(-1)
        self.failed += int(np.count_nonzero(~np.isfinite(y)))
        return y

    def _block(self, X) -> np.ndarray:
        try:
            x = np.asarray(X, dtype=float).reshape(-1, self.d)
            y = self.evaluate(x)
            bad = ~np.isfinite(y)
            if bad.any():
                if self.on_failure == "error":
                    i = int(np.flatnonzero(bad)[0])
                    raise FailedEvaluationError(
                        f"model returned {bad.sum()} non-finite value(s) in a block of {len(y)} "
                        f"points (first at {x[i].tolist()}); pass on_failure='outside' to count "
                        "failed evaluations as outside the event", x[i].copy(), int(bad.sum()))
                y = np.where(bad, self.outside, y)
            self.last = (x, y)  # importance sampling recomputes its weights from these
            return y.reshape(-1, 1)
        except BaseException as exc:  # re-raised by _run: OpenTURNS would only keep the text
            if self.error is None:
                self.error = exc
            raise

    def _steps(self, x: np.ndarray, rel: float) -> np.ndarray:
        h = rel * np.maximum(np.abs(x), self.scale)
        room = 0.5 * np.minimum(x - self.lower, self.upper - x)
        return np.where(room > 0, np.minimum(h, room), h)

    def _values(self, points: np.ndarray) -> np.ndarray:
        y = self._block(points).reshape(-1)
        return y

    def _gradient(self, X) -> list:
        # One block of 2 d points: centred differences with relative steps.
        try:
            x = np.asarray(X, dtype=float).reshape(self.d)
            h = self._steps(x, self.GRADIENT_STEP)
            eye = np.diag(h)
            y = self._values(np.vstack([x + eye, x - eye]))
            grad = (y[:self.d] - y[self.d:]) / (2.0 * h)
            return grad.reshape(self.d, 1).tolist()
        except BaseException as exc:
            if self.error is None:
                self.error = exc
            raise

    def _hessian(self, X):
        # One block: f(x +- h_i e_i +- h_j e_j) for i < j and f(x +- 2 h_i e_i), f(x).
        try:
            x = np.asarray(X, dtype=float).reshape(self.d)
            d = self.d
            h = self._steps(x, self.HESSIAN_STEP)
            rows, index = [x], {}
            for i in range(d):
                for s_i in (1, -1):
                    index[(i, s_i)] = len(rows)
                    rows.append(x + 2 * s_i * h[i] * np.eye(d)[i])
            for i in range(d):
                for j in range(i + 1, d):
                    for s_i in (1, -1):
                        for s_j in (1, -1):
                            index[(i, j, s_i, s_j)] = len(rows)
                            rows.append(x + s_i * h[i] * np.eye(d)[i] + s_j * h[j] * np.eye(d)[j])
            y = self._values(np.array(rows))
            hess = np.empty((d, d, 1))
            for i in range(d):
                hess[i, i, 0] = (y[index[(i, 1)]] - 2 * y[0] + y[index[(i, -1)]]) / (4 * h[i] ** 2)
                for j in range(i + 1, d):
                    v = (y[index[(i, j, 1, 1)]] - y[index[(i, j, 1, -1)]]
                         - y[index[(i, j, -1, 1)]] + y[index[(i, j, -1, -1)]]) / (4 * h[i] * h[j])
                    hess[i, j, 0] = hess[j, i, 0] = v
            return hess.tolist()
        except BaseException as exc:
            if self.error is None:
                self.error = exc
            raise

    def run(self, thunk):
        """Run an OpenTURNS algorithm, re-raising the model's own exception if it raised."""
        try:
            return thunk()
        except Exception:
            if self.error is not None:
                raise self.error from None
            raise


def _scale(dist: ot.Distribution) -> float:
    sd = float(dist.getStandardDeviation()[0])
    return sd if math.isfinite(sd) and sd > 0 else 1.0


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= int(seed) < 2**32:
        raise ValueError(f"seed must be an integer in [0, 2**32), got {seed!r}")
    return int(seed)


def _check_int(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def _setup(model, marginals, event, on_failure, seed):
    if not isinstance(event, Event):
        raise ValueError(f"event must be an Event(output, threshold, direction), got {type(event).__name__}")
    seed = _check_seed(seed)
    names, dists = _marginals(marginals)
    joint = _joint(names, dists)
    wrapped = _Model(model, len(names), event, on_failure, dists)
    ot.RandomGenerator.SetSeed(seed)
    y = ot.CompositeRandomVector(wrapped.function, ot.RandomVector(joint))
    ot_event = ot.ThresholdEvent(y, event.operator(), event.threshold)
    return names, joint, wrapped, ot_event


def _log10_normal_tail(beta: float) -> float:
    """log10 Phi(-beta) without underflow."""
    return float(special.log_ndtr(-beta)) / _LN10


def _nan(d: int) -> np.ndarray:
    return np.full(d, np.nan)


# --------------------------------------------------------------------------------------------
# FORM / SORM
# --------------------------------------------------------------------------------------------


def _solver(name: str, max_iterations: int, tolerance: float,
            constraint_tolerance: float) -> ot.OptimizationAlgorithm:
    if name not in SOLVERS:
        raise ValueError("solver: " + unknown_name_message("solver", name, SOLVERS))
    algo = getattr(ot, name)()
    algo.setMaximumIterationNumber(max_iterations)
    algo.setMaximumCallsNumber(max(1000, 50 * max_iterations))
    algo.setMaximumAbsoluteError(tolerance)
    algo.setMaximumRelativeError(tolerance)
    algo.setMaximumResidualError(tolerance)
    algo.setMaximumConstraintError(constraint_tolerance)
    return algo


def _start(joint: ot.Distribution, names, start) -> ot.Point:
    d = len(names)
    if start is None:  # the median of every marginal: the origin of standard space
        return ot.Point([joint.getMarginal(i).computeQuantile(0.5)[0] for i in range(d)])
    s = np.asarray(start, dtype=float)
    if s.shape != (d,) or not np.all(np.isfinite(s)):
        raise ValueError(f"start must be {d} finite input values ({', '.join(names)}), got {start!r}")
    for i in range(d):
        rng = joint.getMarginal(i).getRange()
        if not (rng.getLowerBound()[0] <= s[i] <= rng.getUpperBound()[0]):
            raise ValueError(f"start: {names[i]} = {s[i]:g} is outside its distribution's support")
    return ot.Point(s.tolist())


def _analytical(method, model, marginals, event, start, solver, seed, on_failure,
                max_iterations, tolerance, limit_state_tolerance, formula="breitung"):
    names, joint, wrapped, ot_event = _setup(model, marginals, event, on_failure, seed)
    d = len(names)
    x0 = _start(joint, names, start)
    if not (isinstance(tolerance, numbers.Real) and 0 < tolerance < 1):
        raise ValueError(f"tolerance must be in (0, 1), got {tolerance!r}")
    y_ref = float(wrapped.evaluate(np.array(x0, dtype=float)[None, :])[0])
    if not math.isfinite(y_ref):
        raise FailedEvaluationError(f"{method}: the model failed (non-finite value) at the "
                                    f"starting point {dict(zip(names, list(x0)))}; give another "
                                    "start", np.array(x0, dtype=float), 1)
    g_ref = max(abs(float(event.limit_state(y_ref))), 1e-300)
    if limit_state_tolerance is None:
        limit_state_tolerance = 1e-8 * max(1.0, g_ref)
    if not (isinstance(limit_state_tolerance, numbers.Real) and limit_state_tolerance > 0):
        raise ValueError(f"limit_state_tolerance must be > 0, got {limit_state_tolerance!r}")
    algo = _solver(solver, _check_int("max_iterations", max_iterations, 1), float(tolerance),
                   float(limit_state_tolerance))
    algo.setStartingPoint(x0)  # OpenTURNS: the starting point is given in physical space
    cls = ot.FORM if method == "form" else ot.SORM
    analysis = cls(algo, ot_event)
    try:
        wrapped.run(analysis.run)
    except RuntimeError as exc:
        if "not on the limit state" not in str(exc):
            raise
        raise RuntimeError(
            f"{method}: the {solver} solver stopped off the limit state by more than "
            f"limit_state_tolerance = {limit_state_tolerance:.3g} (OpenTURNS: {exc}). If the "
            "model is noisy at that level, raise limit_state_tolerance; otherwise try another "
            "solver or start") from None
    res = analysis.getResult()
    opt = res.getOptimizationResult()
    u_star = np.array(res.getStandardSpaceDesignPoint(), dtype=float)
    x_star = np.array(res.getPhysicalSpaceDesignPoint(), dtype=float)
    beta = float(res.getHasoferReliabilityIndex())
    origin_in = bool(res.getIsStandardPointOriginInFailureSpace())

    # The design point must be a successful evaluation on the limit state.
    y_star = float(wrapped.evaluate(x_star[None, :])[0])
    if not math.isfinite(y_star):
        raise FailedEvaluationError(
            f"{method}: the model failed (non-finite value) at the design point "
            f"{dict(zip(names, x_star.tolist()))}; no {method.upper()} result", x_star, 1)
    g_star = float(event.limit_state(y_star))
    on_surface = abs(g_star) <= 1.01 * float(limit_state_tolerance)

    n_iter = int(opt.getIterationNumber())
    hit_limit = n_iter >= algo.getMaximumIterationNumber()
    details = {"hasofer_index": beta, "solver": solver, "iterations": n_iter,
               "limit_state_at_design_point": g_star,
               "limit_state_at_start": float(event.limit_state(y_ref)),
               "origin_in_event": origin_in, "start": np.array(x0, dtype=float)}

    log10_form = (_log10_normal_tail(-beta) if origin_in else _log10_normal_tail(beta))
    if method == "form":
        log10_p = log10_form
        p = 10.0 ** log10_p
        message = "design point found"
    else:
        curv = np.array(res.getSortedCurvatures(), dtype=float)
        details["curvatures"] = curv
        probs = {}
        for f in SORM_FORMULAS:
            try:
                probs[f] = float(getattr(res, f"getEventProbability{f.capitalize()}")())
            except Exception:  # OpenTURNS refuses a formula outside its domain (1 + beta k <= 0)
                probs[f] = math.nan
        details.update({f"probability_{f}": probs[f] for f in SORM_FORMULAS})
        details["probability_form"] = 10.0 ** log10_form
        p = probs[formula]
        if p > 1e-300 or not math.isfinite(p):
            log10_p = math.log10(p) if p > 0 else (-math.inf if p == 0 else math.nan)
        elif formula == "breitung" and not origin_in and np.all(1 + beta * curv > 0):
            # OpenTURNS' Breitung formula in logarithms, where the product underflows.
            log10_p = log10_form - 0.5 * float(np.sum(np.log1p(beta * curv))) / _LN10
            p = 10.0 ** log10_p
        else:
            log10_p = math.log10(p) if p > 0 else -math.inf
        message = f"design point found; probability: {formula.capitalize()}'s formula"
        if not math.isfinite(p):
            message = f"{formula.capitalize()}'s formula undefined at these curvatures"

    converged = on_surface and not hit_limit and math.isfinite(p)
    if not on_surface:
        message = (f"the solver stopped off the limit state (g = {g_star:.3g} at the design point, "
                   f"{g_ref:.3g} at the start; limit_state_tolerance {limit_state_tolerance:.3g}):"
                   " try another solver or start")
    elif hit_limit:
        message = f"the solver reached max_iterations ({n_iter}); result may be inaccurate"
    if wrapped.failed:
        message += f"; {wrapped.failed} failed evaluation(s) counted outside the event"
    if method == "form":
        index = -beta if origin_in else beta
    else:  # -Phi^-1(P), from log10 P where P underflows
        index = _index_from_log10(log10_p) if math.isfinite(log10_p) else math.nan
    alpha2 = (u_star / np.linalg.norm(u_star)) ** 2 if beta > 0 else _nan(d)
    return ReliabilityResult(
        method=method, event=event, names=names, probability=p, probability_low=math.nan,
        probability_high=math.nan, log10_probability=log10_p, reliability_index=index,
        evaluations=wrapped.evaluations, failed_evaluations=wrapped.failed,
        design_point_physical=x_star, design_point_standard=u_star, importance_factors=alpha2,
        coefficient_of_variation=math.nan, converged=converged, message=message, details=details)


def _index_from_log10(log10_p: float) -> float:
    """Return ``-Phi^-1(P)`` given ``log10 P`` (valid far below the double range)."""
    if log10_p > -300:
        return float(-special.ndtri(10.0 ** log10_p))
    from scipy.optimize import brentq

    ln_p = log10_p * _LN10
    hi = math.sqrt(-2.0 * ln_p) + 1.0
    return float(brentq(lambda b: special.log_ndtr(-b) - ln_p, 1.0, hi, xtol=1e-12))


def form(model: Callable, marginals, event: Event, *, start=None, solver: str = "AbdoRackwitz",
         seed: int = 0, on_failure: str = "error", max_iterations: int = 100,
         tolerance: float = 1e-10, limit_state_tolerance: float | None = None
         ) -> ReliabilityResult:
    """First-order reliability method (OpenTURNS ``FORM``).

    Finds the design point ``u*`` (the point of the event closest to the origin of standard
    space, Hasofer & Lind 1974) by constrained optimisation and approximates the event by the
    half-space through it: ``P ~ Phi(-beta)``, ``beta = |u*|`` (``1 - Phi(-beta)`` if the
    origin lies in the event).

    Parameters
    ----------
    model : callable
        ``f(X: ndarray (n, d)) -> ndarray (n,)`` of the event's output. Gradients are
        OpenTURNS' centred finite differences, one block of ``2 d`` points each.
    marginals : list of (str, chaospy.Distribution) or Problem
        Independent inputs.
    event : Event
    start : array_like (d,), optional
        Physical starting point (default: every marginal's median, the standard-space origin).
    solver : {"AbdoRackwitz", "Cobyla", "SQP"}
        ``"AbdoRackwitz"`` (default): the gradient-based Rackwitz-Fiessler iteration with
        Abdo's step control; ``"Cobyla"``: derivative-free, for non-smooth models.
    seed : int
        Seeds OpenTURNS' global generator (FORM itself draws no random numbers).
    on_failure : {"error", "outside"}
        Failed (non-finite) evaluations: raise, or count them as outside the event. A failed
        design point always raises :class:`FailedEvaluationError`.
    max_iterations : int
        Solver iterations.
    tolerance : float
        Solver's absolute, relative and residual tolerances.
    limit_state_tolerance : float, optional
        Largest ``|g|`` accepted at the design point (OpenTURNS' constraint error and its
        check of the design point); default ``1e-8 max(1, |g(start)|)``. Raise it for a model
        whose output is only known to some precision (an inner root-finding, an ODE).

    Returns
    -------
    ReliabilityResult
        ``probability_low``/``probability_high`` are NaN: FORM has no sampling interval (use
        :func:`importance_sampling` around the design point). ``converged`` is False when the
        solver stopped off the limit state or at ``max_iterations``.

    Raises
    ------
    ValueError
        Bad arguments (named) or a model returning the wrong shape.
    FailedEvaluationError
        A failed evaluation under ``on_failure="error"``, or at the start or design point.
    RuntimeError
        The solver stopped off the limit state by more than ``limit_state_tolerance``.
    """
    return _analytical("form", model, marginals, event, start, solver, seed, on_failure,
                       max_iterations, tolerance, limit_state_tolerance)


def sorm(model: Callable, marginals, event: Event, *, start=None, solver: str = "AbdoRackwitz",
         seed: int = 0, on_failure: str = "error", max_iterations: int = 100,
         tolerance: float = 1e-10, limit_state_tolerance: float | None = None,
         formula: str = "breitung") -> ReliabilityResult:
    """Second-order reliability method (OpenTURNS ``SORM``).

    FORM's design point, then the main curvatures ``kappa_i`` of the limit state there (from
    OpenTURNS' finite-difference Hessian, one block of points) and a second-order formula:

    * Breitung (1984), reported by default: ``P ~ Phi(-beta) prod (1 + beta kappa_i)^-1/2``,
      exact as ``beta -> inf`` with ``beta kappa_i`` fixed;
    * Hohenbichler-Rackwitz and Tvedt's refinements (``formula=``), all three in ``details``.

    Parameters
    ----------
    model, marginals, event, start, solver, seed, on_failure, max_iterations, tolerance, \
limit_state_tolerance
        As for :func:`form`.
    formula : {"breitung", "hohenbichler", "tvedt"}
        The formula given as ``probability``.

    Returns
    -------
    ReliabilityResult
        NaN interval (an approximation, not an estimate). ``details``: ``curvatures``,
        ``probability_breitung``/``_hohenbichler``/``_tvedt``, ``probability_form``.

    Raises
    ------
    ValueError, FailedEvaluationError
        As for :func:`form`.
    """
    if formula not in SORM_FORMULAS:
        raise ValueError("formula: " + unknown_name_message("formula", formula, SORM_FORMULAS))
    return _analytical("sorm", model, marginals, event, start, solver, seed, on_failure,
                       max_iterations, tolerance, limit_state_tolerance, formula)


# --------------------------------------------------------------------------------------------
# Simulation: subset and importance sampling
# --------------------------------------------------------------------------------------------


def _interval_lognormal(p: float, cv: float) -> tuple[float, float]:
    if not (p > 0 and math.isfinite(cv)):
        return (math.nan, math.nan)
    s = math.sqrt(math.log1p(cv * cv))
    return (p * math.exp(-_Z95 * s), p * math.exp(_Z95 * s))


def _event_summary(joint, x_event: np.ndarray, d: int):
    """Most probable event sample and the importance factors of the event samples."""
    if x_event.size == 0:
        return _nan(d), _nan(d), _nan(d)
    t = joint.getIsoProbabilisticTransformation()
    u = np.array(t(ot.Sample(x_event)), dtype=float)
    i = int(np.argmin(np.einsum("ij,ij->i", u, u)))
    mean = u.mean(axis=0)
    alpha2 = mean**2 / np.sum(mean**2) if np.any(mean) else _nan(d)
    return x_event[i].copy(), u[i].copy(), alpha2


def subset(model: Callable, marginals, event: Event, *, n_per_level: int = 10000,
           conditional_probability: float = 0.1, seed: int = 0, max_evaluations: int = 10**6,
           proposal_range: float = 2.0, on_failure: str = "error") -> ReliabilityResult:
    """Subset simulation (Au & Beck 2001; OpenTURNS ``SubsetSampling``).

    ``P = P(F_1) prod_k P(F_k | F_{k-1})``: a crude Monte Carlo level of ``n_per_level``
    points, then levels whose intermediate threshold is the ``conditional_probability``
    quantile of the previous level's outputs, each populated by Markov chains (component-wise
    Metropolis in standard space, uniform proposal of width ``proposal_range``) started from
    the previous level's event samples, until the threshold reaches the event's.

    Parameters
    ----------
    model, marginals, event
        As for :func:`form`.
    n_per_level : int
        Samples per level ``N``; ``conditional_probability * N`` must be a whole number that
        divides ``N`` (the number of chains). Every Markov step advances all chains at once:
        the model is called on blocks of ``conditional_probability * N`` points.
    conditional_probability : float
        ``p0`` in (0, 0.5].
    seed : int
        Seeds OpenTURNS' global generator.
    max_evaluations : int
        Budget. Subset simulation evaluates ``N`` points per level, so at most
        ``max_evaluations // N`` levels are run; a run stopped before the event's threshold
        has ``converged`` False and ``probability`` the upper bound ``P(F_k)`` of the last
        level (``probability_low`` 0). OpenTURNS also stops below ~1e-154.
    proposal_range : float
        Width of the uniform Metropolis proposal in standard space (OpenTURNS' default 2).
    on_failure : {"error", "outside"}
        As for :func:`form`.

    Returns
    -------
    ReliabilityResult
        ``probability_low``/``probability_high``: log-normal 95 % interval
        ``P exp(+-1.96 sqrt(ln(1 + cv^2)))`` from Au & Beck's coefficient of variation
        ``cv^2 = (1 - p_1)/(p_1 N) + sum_{k>1} (1 + gamma_k)(1 - p_k)/(p_k N)`` (``gamma_k``:
        OpenTURNS' estimate of the chains' correlation). It ignores the correlation between
        levels and so is optimistic: measured coverage of the nominal 95 % interval 82 % at
        P = 1e-8, N = 4000 (benchmarks/bench_reliability.py). ``details`` also gives Au &
        Beck's fully correlated upper bound ``sum_k delta_k``
        (``coefficient_of_variation_correlated_bound``). ``level_thresholds``,
        ``level_conditional_probabilities``, ``level_probabilities`` per level.
        Design point: the event sample nearest the origin in standard space; importance
        factors from the mean event sample in standard space.

    Notes
    -----
    OpenTURNS advances each Markov chain only between blocks: with a block larger than the
    number of chains every copy of a seed would take one independent step from the seed
    (a star, not a chain), which in our tests biased ``P ~ 1e-8`` low by a factor 2 and
    made the reported coefficient of variation 4-10 times too small. The block size is
    therefore fixed to the number of chains.

    Raises
    ------
    ValueError, FailedEvaluationError
        As for :func:`form`; ``n_per_level`` and ``conditional_probability`` inconsistent.
    """
    p0 = float(conditional_probability)
    if not 0.0 < p0 <= 0.5:
        raise ValueError(f"conditional_probability must be in (0, 0.5], got {conditional_probability!r}")
    n = _check_int("n_per_level", n_per_level, 10)
    chains = _chains(n, p0)
    budget = _check_int("max_evaluations", max_evaluations, n)
    if not (isinstance(proposal_range, numbers.Real) and proposal_range > 0):
        raise ValueError(f"proposal_range must be > 0, got {proposal_range!r}")
    names, joint, wrapped, ot_event = _setup(model, marginals, event, on_failure, seed)
    d = len(names)
    algo = ot.SubsetSampling(ot_event, float(proposal_range), p0)
    algo.setBlockSize(chains)
    algo.setMaximumOuterSampling(n // chains)
    algo.setKeepSample(True)
    # The budget as a number of levels: OpenTURNS stops (with an exception, its per-level
    # results kept) once the probability falls below its minimum probability, here set just
    # above p0^levels. (A stop callback interrupting a level can crash OpenTURNS 1.27.)
    levels = budget // n
    default_min = float(algo.getMinimumProbability())
    algo.setMinimumProbability(max(default_min, 1.5 * p0**levels))
    too_small = False
    try:
        wrapped.run(algo.run)
    except RuntimeError as exc:
        if "too small" not in str(exc) and "too low" not in str(exc):
            raise
        too_small = True
    thresholds = np.array(algo.getThresholdPerStep(), dtype=float)
    cumulative = np.array(algo.getProbabilityEstimatePerStep(), dtype=float)
    cvs = np.array(algo.getCoefficientOfVariationPerStep(), dtype=float)
    steps = len(thresholds)
    if steps == 0 or len(cumulative) != steps:  # pragma: no cover - OpenTURNS changed
        raise RuntimeError(f"subset: OpenTURNS returned no level results ({steps} thresholds)")
    p = float(cumulative[-1])
    cv = float(cvs[-1]) if steps > 1 else math.sqrt((1 - p) / (p * n)) if p > 0 else math.nan
    if not too_small:
        res = algo.getResult()
        p, cv = float(res.getProbabilityEstimate()), float(res.getCoefficientOfVariation())
    conditional = cumulative / np.concatenate([[1.0], cumulative[:-1]])
    # Per-level squared coefficients of variation: OpenTURNS 1.27 leaves the first (crude
    # Monte Carlo) level's (1 - p_1)/(p_1 N) out of its sum; it is added back here.
    delta2 = np.diff(np.concatenate([[0.0], cvs**2]))
    if steps > 1 and 0 < conditional[0] < 1:
        delta2[0] = (1 - conditional[0]) / (conditional[0] * n)
        cv = math.sqrt(float(np.sum(delta2)))
    cv_correlated = float(np.sum(np.sqrt(np.maximum(delta2, 0.0))))
    reached = bool(thresholds[-1] == event.threshold)
    stopped = {"flag": not reached}
    x_event = np.empty((0, d))
    if reached:
        try:
            x_event = np.array(algo.getInputSample(steps - 1, ot.SubsetSampling.EVENT1), dtype=float)
        except Exception:  # not kept when OpenTURNS stopped on its minimum probability
            pass
    x_star, u_star, alpha2 = _event_summary(joint, x_event.reshape(-1, d), d)
    low, high = _interval_lognormal(p, cv)
    if reached:
        message = f"{steps} level(s) to the event's threshold"
    else:
        why = (f"max_evaluations ({budget})" if budget // n <= steps
               else f"OpenTURNS' minimum probability {default_min:.3g}")
        message = (f"stopped by {why} after {steps} level(s) at threshold "
                   f"{thresholds[-1]:.6g}: probability is the upper bound P(F_{steps})")
        low = 0.0
    if wrapped.failed:
        message += f"; {wrapped.failed} failed evaluation(s) counted outside the event"
    log10_p = math.log10(p) if p > 0 else -math.inf
    return ReliabilityResult(
        method="subset", event=event, names=names, probability=p, probability_low=low,
        probability_high=high, log10_probability=log10_p,
        reliability_index=float(-special.ndtri(p)) if p > 0 else math.inf,
        evaluations=wrapped.evaluations, failed_evaluations=wrapped.failed,
        design_point_physical=x_star, design_point_standard=u_star, importance_factors=alpha2,
        coefficient_of_variation=cv, converged=bool(reached), message=message,
        level_thresholds=thresholds, level_probabilities=cumulative,
        level_conditional_probabilities=conditional,
        details={"n_per_level": n, "conditional_probability": p0, "chains": chains,
                 "proposal_range": float(proposal_range),
                 "coefficient_of_variation_per_level": np.sqrt(np.cumsum(delta2)),
                 "coefficient_of_variation_correlated_bound": cv_correlated,
                 "gamma_per_level": np.array(algo.getGammaPerStep(), dtype=float)})


def importance_sampling(model: Callable, marginals, event: Event, *, design_point,
                        n: int = 10000, seed: int = 0, on_failure: str = "error"
                        ) -> ReliabilityResult:
    """Importance sampling around a design point (OpenTURNS ``ProbabilitySimulationAlgorithm``
    with an ``ImportanceSamplingExperiment``).

    In standard space, ``n`` points from the instrumental density ``N(u*, I)`` centred on the
    design point, weighted by ``phi(u) / phi(u - u*)``:
    ``P = 1/n sum_i 1{g(u_i) <= 0} w_i``; the 95 % interval is the normal (CLT) interval of
    this mean, clipped at 0. It gives a sampling interval to a FORM probability and corrects
    it for the curvature of the limit state.

    Parameters
    ----------
    model, marginals, event
        As for :func:`form`.
    design_point : array_like (d,) or ReliabilityResult
        The physical design point (``form(...).design_point_physical``) or a FORM/SORM result.
    n : int
        Number of model evaluations (one block).
    seed : int
        Seeds OpenTURNS' global generator.
    on_failure : {"error", "outside"}
        As for :func:`form`.

    Returns
    -------
    ReliabilityResult
        ``design_point_*`` and ``importance_factors`` are those of the design point given
        (``(u*_i / |u*|)^2``).

    Raises
    ------
    ValueError, FailedEvaluationError
        As for :func:`form`; a design point of the wrong size or outside the support.
    """
    n = _check_int("n", n, 2)
    names, joint, wrapped, ot_event = _setup(model, marginals, event, on_failure, seed)
    d = len(names)
    if isinstance(design_point, ReliabilityResult):
        design_point = design_point.design_point_physical
    x_star = np.asarray(design_point, dtype=float)
    if x_star.shape != (d,) or not np.all(np.isfinite(x_star)):
        raise ValueError(f"design_point must be {d} finite input values ({', '.join(names)}), "
                         f"got {design_point!r}")
    u_star = np.array(joint.getIsoProbabilisticTransformation()(x_star.tolist()), dtype=float)
    if not np.all(np.isfinite(u_star)):
        raise ValueError("design_point: a coordinate is at or beyond its distribution's bounds")
    std_event = ot.StandardEvent(ot_event)
    instrumental = ot.Normal(u_star.tolist(), [1.0] * d, ot.CorrelationMatrix(d))
    experiment = ot.ImportanceSamplingExperiment(instrumental)
    algo = ot.ProbabilitySimulationAlgorithm(std_event, experiment)
    algo.setBlockSize(n)
    algo.setMaximumOuterSampling(1)
    algo.setMaximumCoefficientOfVariation(-1.0)
    wrapped.run(algo.run)
    p = float(algo.getResult().getProbabilityEstimate())
    # OpenTURNS' variance estimate is p^2-sized and underflows to 0 below P ~ 1e-160 (a zero
    # interval at P = 1e-212 in the shipped study): the weights are recomputed in logarithms
    # from the block evaluated, log w = -u.u* + |u*|^2 / 2, and the coefficient of variation
    # and log10 P taken from their scaled values (the same estimator, without underflow).
    x, y = wrapped.last
    u = np.array(joint.getIsoProbabilisticTransformation()(ot.Sample(x)), dtype=float)
    log_terms = np.where(event.occurs(y), -u @ u_star + 0.5 * float(u_star @ u_star), -np.inf)
    if np.isfinite(log_terms).any():
        top = float(log_terms.max())
        scaled = np.exp(log_terms - top)
        log10_p = (top + math.log(float(scaled.mean()))) / _LN10
        cv = float(scaled.std(ddof=1) / (scaled.mean() * math.sqrt(n)))
        p = p if p > 0 else 10.0 ** log10_p
    else:
        log10_p, cv = -math.inf, math.nan
    sd = p * cv if math.isfinite(cv) else 0.0
    low, high = max(0.0, p - _Z95 * sd), p + _Z95 * sd
    alpha2 = (u_star / np.linalg.norm(u_star)) ** 2 if np.any(u_star) else _nan(d)
    message = f"{n} samples around the design point"
    if p == 0:
        message += "; no sample in the event (check the design point)"
    if wrapped.failed:
        message += f"; {wrapped.failed} failed evaluation(s) counted outside the event"
    return ReliabilityResult(
        method="importance_sampling", event=event, names=names, probability=p,
        probability_low=low, probability_high=high,
        log10_probability=log10_p,
        reliability_index=_index_from_log10(log10_p) if math.isfinite(log10_p) else math.inf,
        evaluations=wrapped.evaluations, failed_evaluations=wrapped.failed,
        design_point_physical=x_star, design_point_standard=u_star, importance_factors=alpha2,
        coefficient_of_variation=cv, converged=bool(math.isfinite(log10_p)), message=message,
        details={"n": n, "standard_deviation": sd})


# --------------------------------------------------------------------------------------------
# Study methods: [study] method = "form" | "sorm" | "subset" | "importance_sampling"
# --------------------------------------------------------------------------------------------

_Positive = Annotated[Finite, Field(gt=0)]


class FormOptions(MethodOptions):
    """Options of FORM (also of SORM and of the FORM run importance sampling starts from)."""

    solver: Literal["AbdoRackwitz", "Cobyla", "SQP"] = "AbdoRackwitz"
    max_iterations: Annotated[int, Field(ge=1)] = 100
    tolerance: Annotated[Finite, Field(gt=0, lt=1)] = 1e-10
    limit_state_tolerance: _Positive | None = None


class SormOptions(FormOptions):
    """Options of SORM: FORM's and the second-order formula reported."""

    formula: Literal["breitung", "hohenbichler", "tvedt"] = "breitung"


class SubsetOptions(MethodOptions):
    """Options of subset simulation (``samples`` is the number of points per level)."""

    conditional_probability: Annotated[Finite, Field(gt=0, le=0.5)] = 0.1
    max_levels: Annotated[int, Field(ge=1)] = 20
    proposal_range: _Positive = 2.0


class ImportanceSamplingOptions(FormOptions):
    """Options of importance sampling: those of the FORM run that finds its design point
    (``samples`` is the number of points drawn around it)."""


@dataclass(frozen=True)
class StudyMethod:
    """A reliability method as a study method (``workbench.methods.RELIABILITY``).

    Unlike the design methods it has no design up front: OpenTURNS asks for blocks of points
    as it goes (an *adaptive* method); the runner evaluates each block through the model
    protocol and records it (:mod:`workbench.execution.adaptive`).

    Attributes
    ----------
    name : str
        ``"form"``, ``"sorm"``, ``"subset"`` or ``"importance_sampling"``.
    Options : type of MethodOptions
        The ``[study]`` options.
    samples : str
        What ``[study] samples`` means for this method ("" when the method takes none).
    """

    name: str
    Options: type
    samples: str

    ADAPTIVE = True

    @property
    def OPTIONS(self) -> dict:
        """dict: the options' defaults."""
        return self.Options.defaults()

    def n_evaluations(self, num_vars: int, n: int | None = None, **options) -> int:
        """Return an estimate of the model evaluations (an upper bound for subset simulation).

        FORM/SORM: ``max_iterations`` solver iterations of one value and one ``2 d``-point
        gradient each, plus the start and the design point (SORM: and one ``2 d^2 + 1``-point
        Hessian); subset simulation ``max_levels * samples``; importance sampling FORM's
        estimate plus ``samples``.

        Raises
        ------
        ValueError
            Unknown or invalid options, ``samples`` given to FORM/SORM or missing for the
            others, or a subset ``samples`` that is not a whole number of chains.
        """
        options = {k: v for k, v in options.items() if k != "event"}
        o = resolve_options(self.name, self.Options, options)
        d = check_int("num_vars", num_vars, 1, self.name)
        if not self.samples:
            if n is not None:
                raise ValueError(f"{self.name}: N = samples is not used ({self.name} draws no "
                                 "samples): remove samples")
        else:
            n = check_int("N", n, 2 if self.name == "importance_sampling" else 10, self.name)
        if self.name == "subset":
            _chains(n, o["conditional_probability"], "N = samples")
            return o["max_levels"] * n
        form_cost = o["max_iterations"] * (2 * d + 1) + 2
        if self.name == "sorm":
            return form_cost + 2 * d * d + 1
        return form_cost + (n or 0)

    def run(self, model: Callable, problem: Problem, event: Event, *, seed: int,
            on_failure: str, samples: int | None = None, **options) -> ReliabilityResult:
        """Run the method on a block-evaluated model (the runner's adaptive path).

        Parameters
        ----------
        model, event
            As for :func:`form`.
        problem : Problem
            The study's uncertain inputs.
        seed : int
        on_failure : {"error", "outside"}
        samples : int or None
            Subset: points per level; importance sampling: points around the design point.
        **options
            The method's ``Options``.
        """
        o = resolve_options(self.name, self.Options, options)
        if self.name == "form":
            return form(model, problem, event, seed=seed, on_failure=on_failure, **o)
        if self.name == "sorm":
            return sorm(model, problem, event, seed=seed, on_failure=on_failure, **o)
        if self.name == "subset":
            return subset(model, problem, event, n_per_level=samples, seed=seed,
                          conditional_probability=o["conditional_probability"],
                          max_evaluations=o["max_levels"] * samples,
                          proposal_range=o["proposal_range"], on_failure=on_failure)
        start = form(model, problem, event, seed=seed, on_failure=on_failure, **o)
        res = importance_sampling(model, problem, event, design_point=start, n=samples,
                                  seed=seed, on_failure=on_failure)
        res.evaluations += start.evaluations
        res.failed_evaluations += start.failed_evaluations
        res.message += (f"; centred on FORM's design point (beta = "
                        f"{start.reliability_index:.4g}, {start.evaluations} evaluations"
                        + ("" if start.converged else f", FORM: {start.message}") + ")")
        res.details["form_reliability_index"] = start.reliability_index
        res.details["form_evaluations"] = start.evaluations
        return res


def _chains(n: int, p0: float, what: str = "n_per_level") -> int:
    """Markov chains of a subset level (``p0 N``), refused unless a whole divisor of ``N``."""
    chains = p0 * n
    if abs(chains - round(chains)) > 1e-9 or round(chains) < 1 or n % round(chains):
        raise ValueError(f"subset: {what} ({n}) times conditional_probability ({p0:g}) must "
                         f"be a whole number of chains that divides it (e.g. {what.split()[-1]} = "
                         f"{max(10, round(n * p0)) * round(1 / p0)})")
    return int(round(chains))


#: The reliability methods of study files, by name.
STUDY_METHODS: dict[str, StudyMethod] = {
    "form": StudyMethod("form", FormOptions, ""),
    "sorm": StudyMethod("sorm", SormOptions, ""),
    "subset": StudyMethod("subset", SubsetOptions, "points per level"),
    "importance_sampling": StudyMethod("importance_sampling", ImportanceSamplingOptions,
                                       "points around the design point"),
}
