"""FORM that knows when it is wrong, and importance sampling over every design point (issue
26): the multi-design-point cases of the issue, each against an independent reference (an
exact formula, or crude Monte Carlo written here with numpy)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from workbench.methods.distributions import Problem
from workbench.methods.reliability import (DESIGN_POINT_CHECKED, Event, form,
                                           importance_sampling, sorm)

SQRT2 = math.sqrt(2.0)


def normals(d):
    return Problem.from_dict({f"u{i}": ("normal", {"mean": 0.0, "std": 1.0}) for i in range(d)})


def four_branch(x):
    """Waarts' four-branch series system (otbenchmark's FourBranchSerialSystemReliability)."""
    x1, x2 = x[:, 0], x[:, 1]
    return np.minimum.reduce([3 + 0.1 * (x1 - x2) ** 2 - (x1 + x2) / SQRT2,
                              3 + 0.1 * (x1 - x2) ** 2 + (x1 + x2) / SQRT2,
                              x1 - x2 + 7 / SQRT2, x2 - x1 + 7 / SQRT2])


FOUR_EVENT = Event("g", 0.0, "<=")
#: max of 5 standard normals >= t with P = 1 - Phi(t)^5 = 1e-7 exactly
T5 = float(stats.norm.isf(1.0 - (1.0 - 1e-7) ** 0.2))
MAX5_EVENT = Event("m", T5, ">=")
LN_EVENT = Event("s", 75.0, ">=")  # sum of 10 LogNormal(0, 1)


def crude_mc(g_le_0, d, n, seed, chunk=10**6):
    """Crude Monte Carlo of P(event) over standard normals, in chunks: (p, 95 % half width)."""
    rng = np.random.default_rng(seed)
    hits = sum(int(np.count_nonzero(g_le_0(rng.standard_normal((chunk, d)))))
               for _ in range(n // chunk))
    p = hits / n
    return p, 1.96 * math.sqrt(p * (1 - p) / n)


@pytest.fixture(scope="module")
def four_reference():
    return crude_mc(lambda u: four_branch(u) <= 0, 2, 4 * 10**6, 1)


def test_four_branch_zero_gradient_at_the_median_restarts_and_finds_four_design_points(
        four_reference):
    """Reference: crude MC 4e6 (P = 2.22e-3, otbenchmark 0.00222); the four branches' nearest
    points are analytic (beta 3, 3, 3.5, 3.5). The default solver meets a zero gradient at the
    median (OpenTURNS raised it before); Cobyla from the median alone found one branch."""
    p_ref, half = four_reference
    assert abs(p_ref - 2.22e-3) < half + 3e-5
    for solver in ("AbdoRackwitz", "Cobyla"):
        r = form(four_branch, normals(2), FOUR_EVENT, solver=solver)
        assert r.converged and r.details["design_points"] == 4
        assert np.allclose(np.sort(r.details["design_point_betas"]), [3, 3, 3.5, 3.5], atol=1e-4)
        # first order over the curved branches: +43 %; the Ditlevsen bounds bracket the FORM sum
        assert 1.2 < r.probability / p_ref < 1.6
    single = form(four_branch, normals(2), FOUR_EVENT, solver="Cobyla", starts="median")
    assert single.probability / p_ref < 0.7  # the issue's -39 %: one branch of four
    s = sorm(four_branch, normals(2), FOUR_EVENT)
    assert abs(s.probability / p_ref - 1) < 0.05  # Breitung per design point


def test_max_of_five_normals_exact_with_five_design_points():
    """Reference: P(max U_i >= t) = 1 - Phi(t)^5 = 1e-7 exactly. FORM from the median stops at
    the kink (t, ..., t) (5.95e-35, 27 orders too low); the check rejects it and the axes find
    the five design points t e_i."""
    r = form(lambda x: x.max(axis=1), normals(5), MAX5_EVENT)
    assert r.converged and r.details["design_points"] == 5
    assert abs(r.probability / 1e-7 - 1) < 1e-6
    assert r.details["single_start_probability"] < 1e-30
    assert any("not a minimum" in why for why in r.details["rejected_point_reasons"])
    q = importance_sampling(lambda x: x.max(axis=1), normals(5), MAX5_EVENT, design_point=r,
                            n=4000, seed=3)
    assert q.probability_low <= 1e-7 <= q.probability_high
    assert q.coefficient_of_variation < 0.1 and not q.warning


def test_a_point_that_fails_the_checks_says_so_in_one_line_and_names_subset():
    """Reference: the kink (t, ..., t) of the max of 5 is no minimum of the distance (its
    finite-difference curvature is ~ -1/(2h)); alone (starts = "median") it is refused."""
    r = form(lambda x: x.max(axis=1), normals(5), MAX5_EVENT, starts="median")
    assert not r.converged and r.details[DESIGN_POINT_CHECKED] is False
    assert "subset" in r.warning and "\n" not in r.warning
    ds = r.to_dataset()
    assert int(ds[DESIGN_POINT_CHECKED]) == 0 and "subset" in ds.attrs["reliability_warning"]
    q = importance_sampling(lambda x: x.max(axis=1), normals(5), MAX5_EVENT, design_point=r,
                            n=200, seed=0)
    assert "subset" in q.warning


def test_the_checks_pass_on_a_linear_limit_state_and_keep_its_exact_result():
    """Reference: Phi(-beta) of a linear limit state (one design point, no curvature)."""
    a = np.array([1.0, 2.0, -0.5])
    beta = 3.5
    r = form(lambda x: x @ a, normals(3), Event("y", beta * np.linalg.norm(a), ">="))
    assert r.details["design_points"] == 1 and r.details[DESIGN_POINT_CHECKED] is True
    assert abs(r.probability / stats.norm.sf(beta) - 1) < 1e-8
    assert np.allclose(r.details["design_point_curvatures"][0], 0.0, atol=1e-5)


def test_importance_sampling_mixture_covers_the_four_branch_reference(four_reference):
    """Reference: crude MC 4e6. The mixture over the 4 design points plus a 0.1 defensive
    share; 20 seeds (the benchmark uses 50): >= 16 intervals contain the reference."""
    p_ref, _ = four_reference
    r = form(four_branch, normals(2), FOUR_EVENT)
    res = [importance_sampling(four_branch, normals(2), FOUR_EVENT, design_point=r, n=2000,
                               seed=s) for s in range(20)]
    covered = sum(q.probability_low <= p_ref <= q.probability_high for q in res)
    assert covered >= 16
    assert abs(np.mean([q.probability for q in res]) / p_ref - 1) < 0.03


@pytest.mark.slow
def test_sum_of_ten_lognormals_saddle_detected_and_ten_design_points():
    """Reference: crude MC 1e7 of sum exp(U_i) >= 75 (about 2.1e-4). FORM from the median
    stops at the diagonal saddle (6.6e-12 at a threshold of 85: orders too low); the checks
    reject it and the axes give 10 design points; importance sampling covers."""
    p_ref, half = crude_mc(lambda u: np.exp(u).sum(axis=1) >= 75.0, 10, 10**7, 2)
    model = lambda x: np.exp(x).sum(axis=1)  # noqa: E731
    r = form(model, normals(10), LN_EVENT)
    assert r.details["design_points"] == 10
    assert r.details["single_start_probability"] < 1e-2 * p_ref
    assert 0.2 < r.probability / p_ref < 1.0  # first order on curved branches: low
    q = importance_sampling(model, normals(10), LN_EVENT, design_point=r, n=4000, seed=1)
    assert q.probability_low - half <= p_ref <= q.probability_high + half


def test_otbenchmark_four_branch_reference_when_installed():
    """Reference: otbenchmark's FourBranchSerialSystemReliability probability (0.0022228),
    its own event and distribution taken as they are (skipped without otbenchmark)."""
    import openturns as ot

    if not hasattr(ot, "ComposedDistribution"):  # otbenchmark 0.2.1 predates the rename
        ot.ComposedDistribution = ot.JointDistribution
    otb = pytest.importorskip("otbenchmark")
    prob = otb.FourBranchSerialSystemReliability()
    ev = prob.getEvent()
    g = ev.getFunction()
    dist = ev.getAntecedent().getDistribution()
    marg = [(f"x{i}", dist.getMarginal(i)) for i in range(dist.getDimension())]
    event = Event("g", float(ev.getThreshold()), "<")
    model = lambda x: np.array(g(x), dtype=float).ravel()  # noqa: E731
    ref = float(prob.getProbability())
    s = sorm(model, marg, event)
    assert s.details["design_points"] == 4 and abs(s.probability / ref - 1) < 0.05
    f = form(model, marg, event)
    q = importance_sampling(model, marg, event, design_point=f, n=4000, seed=2)
    assert q.probability_low <= ref <= q.probability_high


class _Declared:
    """A model whose inputs declare physical ranges (what the HAOR registry does)."""

    def __init__(self, specs):
        self.specs = specs

    def inputs(self, settings=None, names=()):
        return self.specs


def _specs():
    from workbench.specs import Input

    return {"u0": Input("u0", "1", 0.0, "x", physical_low=-2.0, physical_high=2.0,
                        physical_source="a stated bound"),
            "u1": Input("u1", "1", 0.0, "y")}


def test_design_point_outside_the_physical_range_is_flagged():
    """Reference: the linear limit state u0 + u1 >= 4 sqrt 2 has its design point at
    u0 = u1 = 2 sqrt 2 = 2.83 (analytic, beta = 4), outside the declared range |u0| <= 2."""
    from workbench.methods.reliability import PHYSICALLY_POSSIBLE, _physical_check

    r = form(lambda x: x[:, 0] + x[:, 1], normals(2), Event("y", 4 * SQRT2, ">="))
    ds = r.to_dataset()
    note = _physical_check(ds, _Declared(_specs()), ["u0", "u1"])
    assert ds[PHYSICALLY_POSSIBLE].values.tolist() == [0, 1]
    assert note.startswith("the design point is physically impossible: u0 = 2.83 "
                           "(physics: <= 2)")
    assert "\n" not in note


def test_an_event_outside_the_physical_box_gets_p_zero_with_its_evidence():
    """Reference: in the box u0 in [-2, 2] (physics), u1 in the prior's extreme quantiles
    (+-6.1 for Problem.transform's epsilon), the largest u0 + 0.1 u1 is 2 + 0.1 u1_max < 3,
    so the event u0 + 0.1 u1 >= 3 is impossible there: P = 0, best point (2, u1_max);
    and u0 + 0.1 u1 >= 2.5 is possible: the tail probability stays."""
    from workbench.methods.reliability import _physical_box, _physical_verdict

    model = lambda x: x[:, 0] + 0.1 * x[:, 1]  # noqa: E731
    box = _physical_box(_Declared(_specs()), normals(2))
    assert box[0][0] == -2.0 and box[1][0] == 2.0 and 5.5 < box[1][1] < 8.5
    for threshold, impossible in ((3.0, True), (2.1, False)):
        event = Event("y", threshold, ">=")
        r = form(model, normals(2), event)
        tail = r.probability
        _physical_verdict(r, model, event, *box)
        best = r.details["physical_box"]["best_point"]
        assert np.allclose(best, [2.0, box[1][1]], atol=1e-6)
        assert math.isclose(r.details["physical_box"]["best_limit_state"],
                            threshold - 2.0 - 0.1 * box[1][1], abs_tol=1e-9)
        if impossible:
            assert r.probability == 0 and r.details["tail_probability"] == tail
            assert r.warning.startswith("P = 0 within physics")
        else:
            assert r.probability == tail and not r.warning
