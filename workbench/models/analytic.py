"""Analytic test functions (vectorised) with closed-form Sobol' indices, mean and variance.

References
----------
Ishigami, T., Homma, T. (1990). An importance quantification technique in uncertainty
analysis for computer models. Proc. ISUMA '90, 398-403.

Sobol', I. M. (1993). Sensitivity estimates for nonlinear mathematical models. Mathematical
Modelling and Computational Experiments 1, 407-414.

Saltelli, A. et al. (2008). Global Sensitivity Analysis: The Primer, Wiley (sec. 4.9 for
both functions and their indices).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from workbench.methods.distributions import ParameterSpec, Problem

__all__ = ["ishigami", "ishigami_indices", "ishigami_problem", "sobol_g", "sobol_g_indices",
           "sobol_g_problem"]


def ishigami(x1, x2, x3, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    """The Ishigami function.

    .. math:: f(x) = \\sin x_1 + a \\sin^2 x_2 + b\\, x_3^4 \\sin x_1,
              \\qquad x_i \\sim U(-\\pi, \\pi)

    Parameters
    ----------
    x1, x2, x3 : array_like
        Inputs (radians); broadcast against each other to the shape of the result.
    a, b : float
        Coefficients (7 and 0.1 are the published values).
    """
    x1, x2, x3 = (np.asarray(v, dtype=float) for v in (x1, x2, x3))
    return np.sin(x1) + a * np.sin(x2) ** 2 + b * x3**4 * np.sin(x1)


def ishigami_indices(a: float = 7.0, b: float = 0.1) -> dict[str, np.ndarray | float]:
    """Analytic mean, variance and Sobol' indices of :func:`ishigami`.

    .. math::

        \\mathbb E f = a/2, \\quad
        V_1 = \\tfrac12\\left(1 + \\tfrac{b\\pi^4}{5}\\right)^2, \\quad
        V_2 = \\tfrac{a^2}{8}, \\quad V_3 = 0, \\quad
        V_{13} = \\tfrac{8 b^2 \\pi^8}{225}, \\quad
        V = V_1 + V_2 + V_{13}

    so :math:`S_i = V_i / V`, :math:`S_{T1} = (V_1 + V_{13}) / V`, :math:`S_{T2} = S_2`,
    :math:`S_{T3} = V_{13} / V` (for a = 7, b = 0.1: S1 = 0.3139, 0.4424, 0;
    ST = 0.5576, 0.4424, 0.2437).

    Returns a dict: ``S1`` and ``ST`` (arrays of 3), ``S2`` (3x3 symmetric, NaN diagonal),
    ``mean``, ``variance``.
    """
    pi4 = math.pi**4
    v1 = 0.5 * (1.0 + b * pi4 / 5.0) ** 2
    v2 = a * a / 8.0
    v13 = 8.0 * b * b * math.pi**8 / 225.0
    var = v1 + v2 + v13
    s2 = np.zeros((3, 3))
    s2[0, 2] = s2[2, 0] = v13 / var
    np.fill_diagonal(s2, np.nan)
    return {"S1": np.array([v1, v2, 0.0]) / var, "ST": np.array([v1 + v13, v2, v13]) / var,
            "S2": s2, "mean": a / 2.0, "variance": var}


def ishigami_problem() -> Problem:
    """Return the Ishigami problem: ``x1, x2, x3 ~ uniform(-pi, pi)``."""
    return Problem(tuple(ParameterSpec(f"x{i}", "uniform", {"low": -math.pi, "high": math.pi})
                         for i in (1, 2, 3)))


def sobol_g(x, a: Sequence[float]) -> np.ndarray:
    """The Sobol' G function.

    .. math:: g(x) = \\prod_{i=1}^{d} \\frac{|4 x_i - 2| + a_i}{1 + a_i},
              \\qquad x_i \\sim U(0, 1)

    A small :math:`a_i` makes input :math:`i` important; :math:`a_i \\ge 99` makes it
    nearly irrelevant.

    Parameters
    ----------
    x : array_like, shape (..., d)
        Inputs, the last axis over the parameters (a design's ``values``); the result has
        shape ``(...)``.
    a : sequence of float, length d
        Non-negative coefficients.
    """
    x, a = np.asarray(x, dtype=float), np.asarray(a, dtype=float)
    if x.shape[-1:] != a.shape:
        raise ValueError(f"sobol_g: x has {x.shape[-1:]} parameters on its last axis but a has "
                         f"{a.shape}")
    return np.prod((np.abs(4.0 * x - 2.0) + a) / (1.0 + a), axis=-1)


def sobol_g_indices(a: Sequence[float]) -> dict[str, np.ndarray | float]:
    """Analytic mean, variance and Sobol' indices of :func:`sobol_g`.

    .. math::

        V_i = \\frac{1}{3(1 + a_i)^2}, \\quad V = \\prod_i (1 + V_i) - 1, \\quad
        S_i = V_i / V, \\quad S_{Ti} = V_i \\prod_{j \\ne i}(1 + V_j) / V,
        \\quad S_{ij} = V_i V_j / V

    Returns a dict: ``S1``, ``ST`` (arrays of d), ``S2`` (d x d, NaN diagonal), ``mean`` (1)
    and ``variance``.
    """
    a = np.asarray(a, dtype=float)
    vi = 1.0 / (3.0 * (1.0 + a) ** 2)
    var = float(np.prod(1.0 + vi) - 1.0)
    st = np.array([vi[i] * np.prod(np.delete(1.0 + vi, i)) for i in range(a.size)]) / var
    s2 = np.outer(vi, vi) / var
    np.fill_diagonal(s2, np.nan)
    return {"S1": vi / var, "ST": st, "S2": s2, "mean": 1.0, "variance": var}


def sobol_g_problem(d: int) -> Problem:
    """Return the Sobol' G problem: ``x1 .. xd ~ uniform(0, 1)``."""
    return Problem(tuple(ParameterSpec(f"x{i + 1}", "uniform", {"low": 0.0, "high": 1.0})
                         for i in range(d)))
