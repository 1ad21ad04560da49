"""The lock-step lane integrator (workbench.physics.lanes, motion._fly_lanes).

References: numpy's exp / sin / cos for the inline functions (errors in ulps of the numpy
value); the scalar loop (motion.integrate_scalar: libm, one sample at a time) for the lane
engine, which must reproduce its events, extrema, series and final states to the ulps of
exp/sin/cos (1e-10 relative here) and give bit-identical numbers for a sample whatever its
lane, group or chunk.
"""

from __future__ import annotations

import copy
import dataclasses
import tomllib
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from numba import njit

from workbench.haor.evaluate import resolve_inputs
from workbench.physics import lanes, motion
from workbench.physics import trajectory as tr

STUDIES = Path(__file__).resolve().parents[1] / "studies"
PAPER = dict(thrust="paper", energy_density=33.532, air_density=0.01204)
FIELDS = ("y", "t_end", "status", "ext_t", "ext_h", "n_ext", "extremes", "series_h",
          "series_v", "series_a")


# ---- the inline functions ------------------------------------------------------------------
# Not cached: numba's cache would key them on this file alone and, after an edit of
# lanes.py, test the old inline functions (workbench/physics/__init__.py).
@njit
def _exp_all(x, out):
    for j in range(x.shape[0]):
        out[j] = lanes.lane_exp(x[j])


@njit
def _sincos_all(x, s, c):
    for j in range(x.shape[0]):
        s[j], c[j] = lanes.lane_sincos(x[j])


def ulps(got, ref):
    """|got - ref| in units of the spacing of doubles at |ref|."""
    return np.abs(got - ref) / np.spacing(np.abs(ref))


def test_lane_exp_is_within_one_ulp_of_numpy():
    # Reference: numpy.exp. The engine's arguments: ln rho in [-19, 0.3], ln n_O3 in
    # [25, 44] (AFGL 0-120 km, scaled); the whole fast range |x| < 708 too.
    rng = np.random.default_rng(1)
    x = np.concatenate([np.linspace(-25.0, 50.0, 400_001), rng.uniform(-707.9, 707.9, 400_000),
                        rng.uniform(-1e-3, 1e-3, 10_000), [0.0, -0.0, 1.0, -1.0, 707.0]])
    out = np.empty_like(x)
    _exp_all(x, out)
    assert ulps(out, np.exp(x)).max() <= 1.0


@pytest.mark.slow
def test_lane_sincos_is_within_one_ulp_of_numpy():
    # Reference: numpy.sin / numpy.cos. Flight-path angles lie in [-pi, pi]: 1 ulp up to
    # |x| = 100 rad; the fast range goes on to 1e5 rad, where the reduced argument loses a
    # little: 2 ulps. Near a zero of sin or cos the error is counted in ulps of the tiny
    # value, so there the check is absolute (ulps of 1).
    rng = np.random.default_rng(2)
    for x, bound in ((np.concatenate([np.linspace(-np.pi, np.pi, 400_001),
                                      rng.uniform(-100.0, 100.0, 200_000),
                                      rng.uniform(-1e-6, 1e-6, 10_000),
                                      [0.0, -0.0, np.pi / 2, np.pi, -np.pi / 4]]), 1.0),
                     (rng.uniform(-1e5, 1e5, 200_000), 2.0)):
        s = np.empty_like(x)
        c = np.empty_like(x)
        _sincos_all(x, s, c)
        for got, ref in ((s, np.sin(x)), (c, np.cos(x))):
            big = np.abs(ref) > 1e-3
            assert ulps(got[big], ref[big]).max() <= bound
            assert np.abs(got - ref).max() <= 0.5 * np.spacing(1.0)
    # NaN and inf give NaN, like libm
    s1 = np.empty(3)
    c1 = np.empty(3)
    _sincos_all(np.array([np.nan, np.inf, -np.inf]), s1, c1)
    assert np.isnan(s1).all() and np.isnan(c1).all()


# ---- the engine against the scalar loop ----------------------------------------------------
def fly(prep, engine, chunk_size=tr.CHUNK_SIZE, amp_abs=tr.AMPLITUDE_FLOOR, store=True):
    """``trajectory.integrate`` with the motion engine ``engine`` and the amplitude floor
    ``amp_abs``."""
    with mock.patch.object(tr.motion, "integrate", engine), \
            mock.patch.object(tr, "AMPLITUDE_FLOOR", amp_abs):
        return tr.integrate(prep, tr.initial_states(prep), store=store, chunk_size=chunk_size)


def assert_close(a, b, rtol=1e-10):
    """Integers and statuses equal, NaN where the other is NaN, floats to rtol (relative to
    the field's scale, so a value crossing zero is judged against its neighbours)."""
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if x.dtype.kind != "f":
            np.testing.assert_array_equal(x, y, err_msg=name)
            continue
        np.testing.assert_array_equal(np.isnan(x), np.isnan(y), err_msg=name)
        ok = ~np.isnan(y)
        if ok.any():
            scale = np.maximum(np.abs(y[ok]), 1e-3 * np.abs(y[ok]).max())
            err = (np.abs(x[ok] - y[ok]) / scale).max()
            assert err <= rtol, f"{name}: {err:.2e}"


def assert_bits(a, b, sel_a=slice(None), sel_b=slice(None)):
    for name in FIELDS:
        if name.startswith("series") and getattr(a, name).shape[0] != getattr(b, name).shape[0]:
            continue
        np.testing.assert_array_equal(getattr(a, name)[sel_a], getattr(b, name)[sel_b],
                                      err_msg=name)


def study_problem(name, n, seed):
    """The shipped study's model with its parameters drawn at random over their ranges."""
    text = tomllib.loads((STUDIES / name).read_text())
    rng = np.random.default_rng(seed)
    inputs = {k: v for k, v in text["model"].items() if k != "dynamics"}
    for key, p in text["parameters"].items():
        lo, hi = p["low"], p["high"]
        if p["distribution"] == "loguniform":
            inputs[key] = np.exp(rng.uniform(np.log(lo), np.log(hi), n))
        else:
            inputs[key] = rng.uniform(lo, hi, n)
    return tr.PointMassProblem.from_inputs(resolve_inputs(inputs))


@pytest.mark.slow
@pytest.mark.parametrize("study", ["trajectory_paper_fig3.toml", "trajectory_real_ozone.toml"])
def test_lanes_match_the_scalar_loop_on_the_shipped_studies(study):
    # 40 samples: two full groups and a padded one (8 of 16 lanes)
    prep = tr.prepare(study_problem(study, 40, seed=3))
    got = fly(prep, motion.integrate)
    ref = fly(prep, motion.integrate_scalar)
    assert_close(got, ref)
    assert (ref.n_ext > 2).all()  # they oscillate: the extrema are compared
    # and the public path is the lane engine
    public = tr.integrate(prep, tr.initial_states(prep), store=True)
    assert_bits(public, got)


def mixed_problem():
    """16 lanes of one group that end differently: full duration with different steps and
    durations, crashes, an escape, a divergence (an unstable step), and (with a large
    amplitude floor) motions that settle."""
    n = 16
    speed = np.full(n, 950.0)
    gamma = np.full(n, 70.0)
    h0 = np.full(n, 30.0)
    dt = np.full(n, np.nan)  # default step
    dur = np.full(n, 1800.0)
    cl = np.full(n, np.nan)  # trimmed
    dt[1], dt[2], dt[3] = 0.5, 2.0, 1.25
    dur[4], dur[5], dur[6] = 60.0, 1000.0, 777.7
    h0[7], gamma[7] = 5.0, -60.0  # crashes
    h0[8], gamma[8], speed[8] = 3.0, -90.0, 300.0  # crashes within 10 s
    h0[9], gamma[9], speed[9] = 40.0, 85.0, 4000.0  # escapes
    gamma[10], cl[10], dt[10] = 0.0, 5.0, 50.0  # diverges (RK4 unstable)
    gamma[11:] = np.linspace(-10.0, 40.0, 5)
    return tr.PointMassProblem(**PAPER, initial_altitude=h0 * 1e3, initial_speed=speed,
                               initial_flight_path=np.radians(gamma), time_step=dt,
                               duration=dur, lift_coefficient=cl, output_interval=50.0)


@pytest.mark.parametrize("amp_abs", [tr.AMPLITUDE_FLOOR, 3e4])
def test_a_group_of_lanes_that_end_differently(amp_abs):
    prep = tr.prepare(mixed_problem())
    assert len(set(prep.params["time_step"].round(9))) > 3
    got = fly(prep, motion.integrate, amp_abs=amp_abs)
    ref = fly(prep, motion.integrate_scalar, amp_abs=amp_abs)
    assert_close(got, ref)
    status = [motion.STATUS_NAMES[s] for s in got.status]
    assert status[7] == status[8] == "crashed" and status[9] == "escaped"
    assert status[10] == "diverged" and status.count("ok") == 12
    ok = got.status == 0
    np.testing.assert_array_equal(got.t_end[ok], prep.params["duration"][ok])
    assert (got.t_end[~ok] < prep.params["duration"][~ok]).all()
    if amp_abs > 1.0:  # some settle after a few extrema (the floor is 30 km), some do not
        assert (got.n_ext[ok] < 3).any() and (got.n_ext[ok] > tr.N_EXTREMA).any()
    # each lane alone (lane 0 of a padded group) gives the same bits as in the group
    alone = fly(prep, motion.integrate, chunk_size=1, amp_abs=amp_abs)
    assert_bits(alone, got)


def test_bits_do_not_depend_on_lane_group_or_chunk():
    pm = dataclasses.replace(study_problem("trajectory_paper_fig3.toml", 37, seed=4),
                             duration=900.0)
    prep = tr.prepare(pm)
    base = fly(prep, motion.integrate, chunk_size=4096)
    for chunk in (7, 16, 1):  # padded groups of 7 and of 1 lane, full groups of 16
        assert_bits(fly(prep, motion.integrate, chunk_size=chunk), base)
    # sample 13, lane 13 of the first group above, moved to the end: lane 4 of the last,
    # padded group, beside other neighbours
    order = np.r_[np.arange(13), np.arange(14, 37), 13]
    moved = copy.copy(prep)
    moved.params = prep.params[order]
    moved.n_steps, moved.out_every, moved.n_out_i = (
        prep.n_steps[order], prep.out_every[order], prep.n_out_i[order])
    moved.arrays = {k: np.broadcast_to(v, (37,))[order] for k, v in prep.arrays.items()}
    assert_bits(fly(moved, motion.integrate), base, -1, 13)
    assert_bits(fly(moved, motion.integrate), base, slice(0, 13), slice(0, 13))


@pytest.mark.parametrize("thrust", ["energy", "ramjet"])
def test_the_other_thrust_models_match_the_scalar_loop(thrust):
    rng = np.random.default_rng(6)
    n = 20
    pm = tr.PointMassProblem(thrust=thrust, ozone_scale=rng.uniform(50.0, 200.0, n),
                             initial_speed=rng.uniform(1500.0, 2000.0, n),
                             initial_flight_path=np.radians(rng.uniform(-5.0, 15.0, n)),
                             initial_altitude=30e3, duration=600.0)
    prep = tr.prepare(pm)
    assert_close(fly(prep, motion.integrate), fly(prep, motion.integrate_scalar))


def test_a_lane_outside_the_inline_ranges_takes_the_scalar_right_hand_side():
    # Reference: an atmosphere without ozone (ln n_O3 = -inf): every stage of every lane
    # falls back to motion.point_mass_rhs, so the numbers are the scalar loop's bits.
    table = tr.AtmosphereTable.synthetic(0.02, 7000.0, energy_density=0.0)
    pm = tr.PointMassProblem(thrust="paper", atmosphere=table, air_density=0.012,
                             lift_coefficient=0.1, initial_flight_path=np.radians([5.0, 20.0]),
                             duration=300.0)
    prep = tr.prepare(pm)
    got = fly(prep, motion.integrate)
    assert_bits(got, fly(prep, motion.integrate_scalar))
    assert (got.status == 0).all()


def test_us76_and_the_rigid_body_keep_the_scalar_loop():
    prep = tr.prepare(tr.PointMassProblem(**PAPER, atmosphere="us76", duration=300.0,
                                          initial_flight_path=np.radians([10.0, 60.0])))
    assert_bits(fly(prep, motion.integrate), fly(prep, motion.integrate_scalar))


# ---- the compiled caches ---------------------------------------------------------------------
def test_every_cached_kernel_is_stamped_with_the_sources_compiled_into_it():
    """Reference: the source tree. Every module with numba functions cached on disk is in
    ``JIT_SOURCES`` (whose hash guards the caches), but the Sobol' series kernel, which
    calls nothing outside its own file; and so is every workbench module they import."""
    import ast
    import re

    import workbench
    from workbench import physics

    root = Path(workbench.__file__).resolve().parent
    cached = {p.relative_to(root).as_posix() for p in root.rglob("*.py")
              if re.search(r"(njit|jit|vectorize)\([^)]*cache=True", p.read_text())}
    stamped = {Path(p).relative_to(root).as_posix() for p in physics.JIT_SOURCES}
    assert cached - {"methods/sobol.py"} <= stamped
    for rel in stamped:
        for node in ast.walk(ast.parse((root / rel).read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("workbench"):
                base = "/".join(node.module.split(".")[1:])
                submodules = [f"{base}/{n.name}.py" for n in node.names
                              if (root / f"{base}/{n.name}.py").is_file()]
                inner = submodules or [m for m in (f"{base}.py", f"{base}/__init__.py")
                                       if (root / m).is_file()]
                # atmosphere/__init__.py: the names of the profiles, read in Python only
                assert inner and set(inner) <= stamped | {"atmosphere/__init__.py"}, (
                    rel, node.module)


def test_stale_caches_are_dropped_once_and_others_kept(tmp_path):
    """Reference: the files left in a fake ``__pycache__`` (no numba needed)."""
    from workbench.physics import drop_stale_caches

    (tmp_path / "__pycache__").mkdir()
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    stamp = tmp_path / "__pycache__" / "stamp"

    def make():
        for name in ("a.f-3.py311.nbi", "a.f-3.py311.1.nbc", "b.g-7.py311.nbi", "c.h-1.py311.nbi",
                     "a.cpython-311.pyc"):
            (tmp_path / "__pycache__" / name).write_text("cache")

    def left():
        return sorted(p.name for p in (tmp_path / "__pycache__").iterdir() if p != stamp)

    make()
    assert drop_stale_caches([a, b], stamp)  # no stamp yet: dropped
    assert left() == ["a.cpython-311.pyc", "c.h-1.py311.nbi"]  # not numba's, not ours: kept
    make()
    assert not drop_stale_caches([a, b], stamp) and len(left()) == 5  # same sources: kept
    b.write_text("y = 3\n")  # a dependency changed
    assert drop_stale_caches([a, b], stamp)
    assert left() == ["a.cpython-311.pyc", "c.h-1.py311.nbi"]
    assert not drop_stale_caches([a, b], stamp)
