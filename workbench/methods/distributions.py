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
from dataclasses import dataclass, field
from functools import cached_property
from typing import Iterable, Mapping

import chaospy
import numpy as np

__all__ = [
    "DISTRIBUTIONS",
    "UNIT_EPS",
    "ParameterSpec",
    "Problem",
    "make_distribution",
    "support",
]

#: Distribution name -> required parameter names (in the order used by ``str(spec)``).
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "uniform": ("low", "high"),
    "loguniform": ("low", "high"),
    "normal": ("mean", "std"),
    "truncnormal": ("mean", "std", "low", "high"),
    "lognormal": ("mu", "sigma"),
    "triangular": ("low", "mode", "high"),
    "beta": ("alpha", "beta", "low", "high"),
}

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
        _check_values(self.name, dist, values)
        object.__setattr__(self, "params", values)

    def __str__(self) -> str:
        args = ", ".join(f"{k}={self.params[k]:.12g}" for k in DISTRIBUTIONS[self.distribution])
        return f"{self.distribution}({args})"


def _check_values(name: str, dist: str, p: Mapping[str, float]) -> None:
    """Raise ``ValueError`` when the parameter values do not define a distribution."""

    def fail(msg: str) -> None:
        raise ValueError(f"parameter {name!r}: {dist}: {msg}")

    if "low" in p and "high" in p and not p["low"] < p["high"]:
        fail(f"low ({p['low']:g}) must be < high ({p['high']:g})")
    if dist == "loguniform" and p["low"] <= 0:
        fail(f"low ({p['low']:g}) must be > 0")
    if dist in ("normal", "truncnormal") and p["std"] <= 0:
        fail(f"std ({p['std']:g}) must be > 0")
    if dist == "lognormal" and p["sigma"] <= 0:
        fail(f"sigma ({p['sigma']:g}) must be > 0")
    if dist == "triangular" and not p["low"] <= p["mode"] <= p["high"]:
        fail(f"mode ({p['mode']:g}) must lie in [low, high] = [{p['low']:g}, {p['high']:g}]")
    if dist == "beta" and (p["alpha"] <= 0 or p["beta"] <= 0):
        fail(f"alpha ({p['alpha']:g}) and beta ({p['beta']:g}) must be > 0")


def make_distribution(spec: ParameterSpec) -> chaospy.Distribution:
    """Return the :mod:`chaospy` marginal distribution of one input.

    Parameters
    ----------
    spec : ParameterSpec
        The input.

    Returns
    -------
    chaospy.Distribution
        ``Uniform``, ``LogUniform(ln low, ln high)``, ``Normal``, ``TruncNormal``,
        ``LogNormal(mu, sigma)``, ``Triangle`` or ``Beta(alpha, beta, low, high)``.
    """
    p = spec.params
    d = spec.distribution
    if d == "uniform":
        return chaospy.Uniform(p["low"], p["high"])
    if d == "loguniform":
        return chaospy.LogUniform(math.log(p["low"]), math.log(p["high"]))
    if d == "normal":
        return chaospy.Normal(p["mean"], p["std"])
    if d == "truncnormal":
        return chaospy.TruncNormal(p["low"], p["high"], p["mean"], p["std"])
    if d == "lognormal":
        return chaospy.LogNormal(p["mu"], p["sigma"])
    if d == "triangular":
        return chaospy.Triangle(p["low"], p["mode"], p["high"])
    if d == "beta":
        return chaospy.Beta(p["alpha"], p["beta"], p["low"], p["high"])
    raise AssertionError(d)  # pragma: no cover - ParameterSpec validated the name


def support(spec: ParameterSpec) -> tuple[float, float]:
    """Return the support ``(lower, upper)`` of an input's distribution.

    Bounds may be infinite (``normal``: ``(-inf, inf)``, ``lognormal``: ``(0, inf)``), so a
    validator can check the support against the valid range of the input it feeds.

    Parameters
    ----------
    spec : ParameterSpec
        The input.

    Returns
    -------
    tuple of float
        The closed (or infinite) support interval.
    """
    p = spec.params
    d = spec.distribution
    if d == "normal":
        return (-math.inf, math.inf)
    if d == "lognormal":
        return (0.0, math.inf)
    return (p["low"], p["high"])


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

        Returns
        -------
        Problem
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
