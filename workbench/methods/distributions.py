"""Input distributions and the problem description shared by every UQ method.

Every method in :mod:`workbench.methods` samples the unit hypercube :math:`[0, 1]^d` and maps
the points to input values through the inverse CDF of each input's marginal distribution
(the isoprobabilistic transform; inputs are independent):

.. math::

    x_{ij} = F_j^{-1}(u_{ij}), \\qquad u_{ij} \\in [\\varepsilon, 1 - \\varepsilon],

so one distribution story holds for Sobol', Morris, FAST, PCE and Monte Carlo alike (the
complaint in SALib issue #274). The marginals are :mod:`chaospy` distributions, which also
give the orthonormal polynomials of the PCE.

Families and parameters (``DISTRIBUTIONS``):

============  ===============================  ==========================================
name          parameters                       meaning
============  ===============================  ==========================================
uniform       ``low, high``                    :math:`U(a, b)`
loguniform    ``low, high``                    :math:`\\ln X \\sim U(\\ln a, \\ln b)`, ``0 < low``
normal        ``mean, std``                    :math:`N(\\mu, \\sigma^2)`
truncnormal   ``mean, std, low, high``         :math:`N(\\mu, \\sigma^2)` truncated to [low, high]
                                               (``mean``/``std`` are those of the parent normal)
lognormal     ``mu, sigma``                    :math:`\\ln X \\sim N(\\mu, \\sigma^2)`
triangular    ``low, mode, high``              triangular on [low, high] with peak at mode
beta          ``alpha, beta, low, high``       :math:`a + (b - a) B`, :math:`B \\sim \\mathrm{Beta}(\\alpha, \\beta)`
============  ===============================  ==========================================
"""

from __future__ import annotations

import difflib
import math
import typing
from dataclasses import dataclass, field
from functools import cached_property
from typing import Annotated, Iterable, Literal, Mapping, Union

import chaospy
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from workbench.messages import fmt, issue

__all__ = [
    "FAMILIES",
    "Family",
    "DistributionType",
    "DISTRIBUTIONS",
    "UNIT_EPS",
    "ParameterSpec",
    "Problem",
    "make_distribution",
    "support",
]

#: A finite number: TOML integer or float, not a boolean or a string.
Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Positive = Annotated[Number, Field(gt=0)]


class Family(BaseModel):
    """Base of the distribution families: the parameters of one ``[parameters.<input>]``
    table, validated, and what they mean (:meth:`chaospy`, :meth:`support`)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    def params(self) -> dict[str, float]:
        """Return the parameters (without ``distribution``) in the family's order."""
        return self.model_dump(exclude={"distribution"})

    def checks(self):
        """Yield ``(key, message)`` for parameter values that define no distribution."""
        low, high = getattr(self, "low", None), getattr(self, "high", None)
        if low is not None and high is not None and not low < high:
            yield "low", f"must be < high (got low = {fmt(low)}, high = {fmt(high)})"

    @model_validator(mode="after")
    def _consistent(self):
        for key, message in self.checks():
            raise issue(message, key)
        return self

    def chaospy(self) -> chaospy.Distribution:
        """Return the :mod:`chaospy` distribution."""
        raise NotImplementedError

    def support(self) -> tuple[float, float]:
        """Return the support ``(lower, upper)``; bounds may be infinite."""
        return (self.low, self.high)


class Uniform(Family):
    """``uniform(low, high)``: U(low, high)."""

    distribution: Literal["uniform"]
    low: Number
    high: Number

    def chaospy(self):
        """Return ``chaospy.Uniform(low, high)``."""
        return chaospy.Uniform(self.low, self.high)


class LogUniform(Family):
    """``loguniform(low, high)``: ln X uniform on [ln low, ln high], ``0 < low``."""

    distribution: Literal["loguniform"]
    low: Positive
    high: Number

    def chaospy(self):
        """Return ``chaospy.LogUniform(ln low, ln high)``."""
        return chaospy.LogUniform(math.log(self.low), math.log(self.high))


class Normal(Family):
    """``normal(mean, std)``: N(mean, std^2), support (-inf, inf)."""

    distribution: Literal["normal"]
    mean: Number
    std: Positive

    def chaospy(self):
        """Return ``chaospy.Normal(mean, std)``."""
        return chaospy.Normal(self.mean, self.std)

    def support(self):
        """Return ``(-inf, inf)``."""
        return (-math.inf, math.inf)


class TruncNormal(Family):
    """``truncnormal(mean, std, low, high)`` (the parent normal's mean and std; the mean may
    lie outside [low, high])."""

    distribution: Literal["truncnormal"]
    mean: Number
    std: Positive
    low: Number
    high: Number

    def chaospy(self):
        """Return ``chaospy.TruncNormal(low, high, mean, std)``."""
        return chaospy.TruncNormal(self.low, self.high, self.mean, self.std)


class LogNormal(Family):
    """``lognormal(mu, sigma)`` of ln X, support (0, inf)."""

    distribution: Literal["lognormal"]
    mu: Number
    sigma: Positive

    def chaospy(self):
        """Return ``chaospy.LogNormal(mu, sigma)``."""
        return chaospy.LogNormal(self.mu, self.sigma)

    def support(self):
        """Return ``(0, inf)``."""
        return (0.0, math.inf)


class Triangular(Family):
    """``triangular(low, mode, high)``."""

    distribution: Literal["triangular"]
    low: Number
    mode: Number
    high: Number

    def checks(self):
        """Also: ``mode`` in [low, high]."""
        yield from super().checks()
        if not self.low <= self.mode <= self.high:
            yield "mode", (f"must lie in [low, high] = [{fmt(self.low)}, {fmt(self.high)}] "
                           f"(got mode = {fmt(self.mode)})")

    def chaospy(self):
        """Return ``chaospy.Triangle(low, mode, high)``."""
        return chaospy.Triangle(self.low, self.mode, self.high)


class Beta(Family):
    """``beta(alpha, beta, low, high)``: ``low + (high - low) B``, B ~ Beta(alpha, beta)."""

    distribution: Literal["beta"]
    alpha: Positive
    beta: Positive
    low: Number
    high: Number

    def chaospy(self):
        """Return ``chaospy.Beta(alpha, beta, low, high)``."""
        return chaospy.Beta(self.alpha, self.beta, self.low, self.high)


#: Family name -> its pydantic model (the one declaration of the families).
FAMILIES: dict[str, type[Family]] = {
    typing.get_args(cls.model_fields["distribution"].annotation)[0]: cls
    for cls in (Uniform, LogUniform, Normal, TruncNormal, LogNormal, Triangular, Beta)
}

#: Distribution name -> required parameter names (in the order used by ``str(spec)``).
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    name: tuple(k for k in cls.model_fields if k != "distribution")
    for name, cls in FAMILIES.items()
}

#: The pydantic type of one ``[parameters.<input>]`` table (discriminated by family).
DistributionType = Annotated[Union[tuple(FAMILIES.values())], Field(discriminator="distribution")]

#: Unit-cube points are clipped into ``[UNIT_EPS, 1 - UNIT_EPS]`` before the inverse CDF, so
#: that unbounded distributions stay finite (``normal``: at most about 6.4 standard
#: deviations from the mean). Bounded distributions move by at most ``UNIT_EPS`` of their
#: range.
UNIT_EPS: float = 1e-10


def unknown_name_message(kind: str, name: object, valid: Iterable[str]) -> str:
    """Return a ``ValueError`` message for an unknown name with the nearest valid one.

    Parameters
    ----------
    kind : str
        What was being named (``"distribution"``, ``"method"``, ...).
    name : object
        The name the user gave.
    valid : iterable of str
        The valid names.

    Returns
    -------
    str
        ``unknown <kind> 'name' (did you mean 'x'?); valid: a, b, c``.
    """
    valid = list(valid)
    close = difflib.get_close_matches(str(name), valid, n=1, cutoff=0.5)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown {kind} {name!r}{hint}; valid {kind}s: {', '.join(valid)}"


@dataclass(frozen=True)
class ParameterSpec:
    """One uncertain input: a name, a distribution family and its parameters.

    Parameters
    ----------
    name : str
        The input's name (the keyword the model is called with).
    distribution : str
        One of the keys of :data:`DISTRIBUTIONS`.
    params : mapping of str to float
        Exactly the parameters :data:`DISTRIBUTIONS` lists for the family.

    Raises
    ------
    ValueError
        Unknown family (with the nearest valid name), missing or unexpected parameters, or
        parameter values that do not define a distribution (``low >= high``, ``std <= 0``,
        ``mode`` outside ``[low, high]``, ``loguniform`` with ``low <= 0``, ...).

    Examples
    --------
    >>> ParameterSpec("x1", "uniform", {"low": -1.0, "high": 1.0})
    ParameterSpec(name='x1', distribution='uniform', params={'low': -1.0, 'high': 1.0})
    """

    name: str
    distribution: str
    params: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"parameter name must be a non-empty string, got {self.name!r}")
        dist = self.distribution
        if dist not in DISTRIBUTIONS:
            raise ValueError(
                f"parameter {self.name!r}: " + unknown_name_message("distribution", dist, DISTRIBUTIONS)
            )
        required = DISTRIBUTIONS[dist]
        given = dict(self.params)
        missing = [p for p in required if p not in given]
        extra = [p for p in given if p not in required]
        if missing or extra:
            parts = []
            if missing:
                parts.append(f"missing {', '.join(missing)}")
            if extra:
                parts.append(f"unexpected {', '.join(map(str, extra))}")
            raise ValueError(
                f"parameter {self.name!r}: {dist} takes ({', '.join(required)}); " + "; ".join(parts)
            )
        values: dict[str, float] = {}
        for key in required:
            try:
                value = float(given[key])
            except (TypeError, ValueError):
                raise ValueError(
                    f"parameter {self.name!r}: {dist} {key} must be a number, got {given[key]!r}"
                ) from None
            if not math.isfinite(value):
                raise ValueError(f"parameter {self.name!r}: {dist} {key} must be finite, got {value}")
            values[key] = value
        try:
            FAMILIES[dist].model_validate({"distribution": dist, **values})
        except ValidationError as exc:
            err = exc.errors()[0]
            key = ((err.get("ctx") or {}).get("key") or err["loc"] or ("",))[0]
            bound = (err.get("ctx") or {}).get("gt")
            message = f"must be > {fmt(bound)}" if bound is not None else err["msg"]
            raise ValueError(f"parameter {self.name!r}: {dist}: {key} ({fmt(values[key])}) "
                             f"{message}") from None
        object.__setattr__(self, "params", values)

    @property
    def family(self) -> Family:
        """Family: the validated pydantic model of the distribution."""
        return FAMILIES[self.distribution](distribution=self.distribution, **self.params)

    def __str__(self) -> str:
        args = ", ".join(f"{k}={self.params[k]:.12g}" for k in DISTRIBUTIONS[self.distribution])
        return f"{self.distribution}({args})"


def make_distribution(spec: ParameterSpec) -> chaospy.Distribution:
    """Return the :mod:`chaospy` marginal distribution of one input (``spec.family``)."""
    return spec.family.chaospy()


def support(spec: ParameterSpec) -> tuple[float, float]:
    """Return the support ``(lower, upper)`` of an input's distribution, possibly infinite
    (``normal``: ``(-inf, inf)``, ``lognormal``: ``(0, inf)``)."""
    return spec.family.support()


_TRANSFORM_BLOCK = 1 << 17  # rows per inverse-CDF call in Problem.transform


@dataclass(frozen=True)
class Problem:
    """The uncertain inputs of a study: independent marginals in a fixed order.

    Parameters
    ----------
    parameters : tuple of ParameterSpec
        The inputs, in the column order of every design (a list is accepted and stored as a
        tuple). Names must be unique.

    Examples
    --------
    >>> import math
    >>> pb = Problem((ParameterSpec("x", "uniform", {"low": 0, "high": 2}),
    ...               ParameterSpec("y", "normal", {"mean": 0, "std": 1})))
    >>> pb.names, pb.num_vars
    (('x', 'y'), 2)
    >>> pb.transform([[0.5, 0.5]]).round(12).tolist()
    [[1.0, 0.0]]
    """

    parameters: tuple[ParameterSpec, ...]

    def __post_init__(self) -> None:
        params = tuple(self.parameters)
        if not params:
            raise ValueError("a problem needs at least one uncertain parameter")
        for p in params:
            if not isinstance(p, ParameterSpec):
                raise TypeError(f"Problem parameters must be ParameterSpec, got {type(p).__name__}")
        names = [p.name for p in params]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"duplicate parameter names: {', '.join(dupes)}")
        object.__setattr__(self, "parameters", params)

    @classmethod
    def from_dict(cls, spec: Mapping[str, tuple[str, Mapping[str, float]]]) -> "Problem":
        """Build a problem from ``{name: (distribution, params)}`` (insertion order kept).

        Parameters
        ----------
        spec : mapping
            ``{"x1": ("uniform", {"low": 0, "high": 1}), ...}``.
        """
        return cls(tuple(ParameterSpec(name, d, params) for name, (d, params) in spec.items()))

    @property
    def names(self) -> tuple[str, ...]:
        """tuple of str: parameter names, in column order."""
        return tuple(p.name for p in self.parameters)

    @property
    def num_vars(self) -> int:
        """int: number of uncertain parameters ``d``."""
        return len(self.parameters)

    @cached_property
    def marginals(self) -> tuple[chaospy.Distribution, ...]:
        """tuple of chaospy.Distribution: one marginal per parameter."""
        return tuple(make_distribution(p) for p in self.parameters)

    @cached_property
    def joint(self) -> chaospy.Distribution:
        """chaospy.J: the joint distribution of the independent marginals."""
        return chaospy.J(*self.marginals)

    def support(self) -> np.ndarray:
        """Return the supports as an array ``(d, 2)`` of ``[lower, upper]`` (may be infinite)."""
        return np.array([support(p) for p in self.parameters], dtype=float)

    def transform(self, unit: np.ndarray) -> np.ndarray:
        """Map unit-cube points to input values by the inverse CDF of each marginal.

        .. math:: x_{ij} = F_j^{-1}(\\min(\\max(u_{ij}, \\varepsilon), 1 - \\varepsilon))

        with :math:`\\varepsilon` = :data:`UNIT_EPS`.

        Parameters
        ----------
        unit : array_like, shape (n, d)
            Points in :math:`[0, 1]^d`.

        Returns
        -------
        numpy.ndarray, shape (n, d)
            Input values, finite for every distribution.

        Raises
        ------
        ValueError
            Wrong shape, non-finite entries, or points outside ``[0, 1]``.
        """
        u = np.asarray(unit, dtype=float)
        if u.ndim != 2 or u.shape[1] != self.num_vars:
            raise ValueError(
                f"unit points must have shape (n, {self.num_vars}) for parameters "
                f"{', '.join(self.names)}; got {u.shape}"
            )
        if not np.all(np.isfinite(u)):
            raise ValueError("unit points must be finite")
        if u.size and (u.min() < -1e-12 or u.max() > 1 + 1e-12):
            raise ValueError(f"unit points must lie in [0, 1]; got range [{u.min():g}, {u.max():g}]")
        x = np.empty_like(u)
        # In blocks of rows, so the temporaries of the inverse CDF stay small at any N.
        for start in range(0, u.shape[0], _TRANSFORM_BLOCK):
            block = np.clip(u[start:start + _TRANSFORM_BLOCK], UNIT_EPS, 1.0 - UNIT_EPS)
            x[start:start + _TRANSFORM_BLOCK] = np.asarray(
                self.joint.inv(block.T), dtype=float).reshape(self.num_vars, -1).T
        return x

    def salib_problem(self) -> dict:
        """Return the SALib problem dictionary over the unit cube.

        SALib only ever samples :math:`[0, 1]^d`; :meth:`transform` maps to input values.

        Returns
        -------
        dict
            ``{"num_vars": d, "names": [...], "bounds": [[0, 1]] * d}``.
        """
        return {
            "num_vars": self.num_vars,
            "names": list(self.names),
            "bounds": [[0.0, 1.0] for _ in range(self.num_vars)],
        }
