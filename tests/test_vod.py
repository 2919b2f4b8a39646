"""VOD: limit curve, optimal profile (closed forms, invariants, LP oracle), controller."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from revo_lite import EnvConfig, VehicleParams
from revo_lite.sim.params import G
from revo_lite.sim.paths import Path
from revo_lite.vod import (
    VODConfig,
    VODController,
    limit_terms,
    optimal_velocity_profile,
    optimal_velocity_profile_batch,
    velocity_limit_curve,
)

P = VehicleParams()
A = P.max_accel_mps2


# --- velocity limit curve ---------------------------------------------------


def test_each_constraint_binds_where_it_should():
    kappa = np.array([0.0, 0.01, 0.05])
    v, binding = velocity_limit_curve(kappa, P, return_binding=True)
    a_roll = P.alpha_max_rad / P.roll_gradient_rad_per_mps2
    assert binding[0] == "v_max" and v[0] == P.v_max_mps
    assert binding[2] == "roll_limit" and v[2] == pytest.approx(np.sqrt(a_roll / 0.05))
    # Slippery ground: sliding binds at sqrt(mu g / kappa).
    icy = dataclasses.replace(P, mu=0.3)
    v, binding = velocity_limit_curve(kappa, icy, return_binding=True)
    assert binding[2] == "sliding" and v[2] == pytest.approx(np.sqrt(0.3 * G / 0.05))
    # Without the roll limit, rigid-body rollover g t / (2h) binds.
    stiff = dataclasses.replace(P, alpha_max_deg=30.0)
    v, binding = velocity_limit_curve(kappa, stiff, return_binding=True)
    assert binding[2] == "rollover" and v[2] == pytest.approx(np.sqrt(G * 2.1 / 1.8 / 0.05))
    # A crest (vertical curvature) makes the wheels lose contact at v^2 kappa_v = g.
    v, binding = velocity_limit_curve(kappa, P, vertical_curvature=0.5, return_binding=True)
    assert binding[0] == "contact" and v[0] == pytest.approx(np.sqrt(G / 0.5))


def test_limit_terms_are_symmetric_in_turn_direction_and_margin_scales_them():
    k = np.array([0.02, -0.02])
    assert np.allclose(*velocity_limit_curve(k, P).reshape(2, 1))
    t0, t1 = limit_terms(k, P), limit_terms(k, P, lateral_margin=0.19)
    assert t1["roll_limit"] == pytest.approx(t0["roll_limit"] * 0.9)
    with pytest.raises(ValueError, match="NaN"):
        velocity_limit_curve(np.array([np.nan]), P)


# --- optimal profile: closed forms ---------------------------------------------


def test_straight_line_braking_to_zero():
    v0 = 15.0
    length = v0**2 / (2 * A)
    s = np.linspace(0, length, 51)
    v = optimal_velocity_profile(np.full(51, 100.0), np.diff(s), v0, 0.0)
    np.testing.assert_allclose(v**2, np.maximum(v0**2 - 2 * A * s, 0), rtol=1e-9, atol=1e-9)


def test_constant_radius_arc_runs_at_the_limit_in_the_middle():
    kappa = np.full(301, 1 / 30.0)
    v_lim = velocity_limit_curve(kappa, P)
    v = optimal_velocity_profile(v_lim, 1.0, 0.0)
    mid = slice(60, 240)
    np.testing.assert_allclose(v[mid], v_lim[mid])
    s = np.arange(301.0)
    np.testing.assert_allclose(v[:10], np.sqrt(2 * A * s[:10]))  # accelerating from rest
    np.testing.assert_allclose(v[-10:], np.sqrt(2 * A * (300 - s[-10:])))  # braking to stop


def test_v_max_binds_on_a_long_straight():
    v = optimal_velocity_profile(velocity_limit_curve(np.zeros(500), P), 1.0, 0.0)
    assert np.max(v) == pytest.approx(P.v_max_mps)
    assert np.sum(np.isclose(v, P.v_max_mps)) > 300


def test_infeasible_start_brakes_fully_and_says_so():
    v, ok = optimal_velocity_profile(np.full(25, 5.0), 1.0, 20.0, return_feasible=True)
    assert not ok and np.all(np.isfinite(v))
    np.testing.assert_allclose(v**2, np.maximum(400 - 2 * A * np.arange(25), 0))
    _, ok = optimal_velocity_profile(np.full(25, 5.0), 1.0, 5.0, return_feasible=True)
    assert ok


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(v_limit=[], ds=1.0, v_start=0.0), "at least 2"),
        (dict(v_limit=[1, np.nan, 1], ds=1.0, v_start=0.0), "NaN"),
        (dict(v_limit=[1, -1, 1], ds=1.0, v_start=0.0), ">= 0"),
        (dict(v_limit=[1, 1, 1], ds=[1.0], v_start=0.0), "segment lengths"),
        (dict(v_limit=[1, 1, 1], ds=0.0, v_start=0.0), "positive"),
        (dict(v_limit=[1, 1, 1], ds=1.0, v_start=np.nan), "v_start"),
        (dict(v_limit=[1, 1, 1], ds=1.0, v_start=0.0, a_accel=-1.0), "a_accel"),
    ],
)
def test_bad_profile_input_raises(kwargs, message):
    with pytest.raises(ValueError, match=message):
        optimal_velocity_profile(**kwargs)


# --- optimal profile: invariants and the LP oracle ---------------------------------


@st.composite
def problems(draw):
    n = draw(st.integers(3, 40))
    v_lim = np.array(draw(st.lists(st.floats(0.5, 30.0), min_size=n, max_size=n)))
    ds = np.array(draw(st.lists(st.floats(0.2, 3.0), min_size=n - 1, max_size=n - 1)))
    v_start = draw(st.floats(0.0, 1.0)) * v_lim[0]
    a_acc, a_brk = draw(st.floats(0.5, 8.0)), draw(st.floats(0.5, 8.0))
    return v_lim, ds, v_start, a_acc, a_brk


@given(problems())
@settings(max_examples=200, deadline=None)
def test_profile_invariants(problem):
    v_lim, ds, v0, a_acc, a_brk = problem
    v, ok = optimal_velocity_profile(v_lim, ds, v0, 0.0, a_acc, a_brk, return_feasible=True)
    b = v**2
    db = np.diff(b) / ds
    tol = 1e-9 * (1 + b.max())
    assert v[0] == pytest.approx(v0)
    if ok:
        assert np.all(v[1:] <= v_lim[1:] + 1e-9)
        assert b[-1] <= tol  # v_end = 0 (checked on v^2: sqrt magnifies round-off)
        assert np.all(db <= 2 * a_acc + tol) and np.all(db >= -2 * a_brk - tol)
        # Maximality: raising any point by a little breaks a constraint.
        for i in range(1, len(v) - 1):
            raised = b[i] + 1e-6 * (1 + b[i])
            breaks = (
                raised > v_lim[i] ** 2 + tol
                or (raised - b[i - 1]) / ds[i - 1] > 2 * a_acc + tol
                or (b[i + 1] - raised) / ds[i] < -2 * a_brk - tol
            )
            assert breaks, f"point {i} could be raised"


def lp_profile(v_lim, ds, v0, a_acc, a_brk):
    """The same problem as an LP in b = v^2, solved by HiGHS: max sum b."""
    n = len(v_lim)
    rows, rhs = [], []
    for i in range(n - 1):
        up = np.zeros(n)
        up[i + 1], up[i] = 1, -1
        rows += [up, -up]
        rhs += [2 * a_acc * ds[i], 2 * a_brk * ds[i]]
    bounds = [(v0**2, v0**2)] + [(0, vl**2) for vl in v_lim[1:-1]] + [(0, 0.0)]
    res = linprog(
        -np.ones(n), A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds, method="highs"
    )
    return res


@given(problems())
@settings(max_examples=100, deadline=None)
def test_profile_equals_the_linear_programming_optimum(problem):
    v_lim, ds, v0, a_acc, a_brk = problem
    v, ok = optimal_velocity_profile(v_lim, ds, v0, 0.0, a_acc, a_brk, return_feasible=True)
    res = lp_profile(v_lim, ds, v0, a_acc, a_brk)
    assert res.success == ok
    if ok:
        # HiGHS' primal feasibility tolerance is 1e-7 absolute; compare at 1e-6 relative.
        np.testing.assert_allclose(v**2, res.x, rtol=1e-6, atol=1e-6 * (1 + res.x.max()))


@pytest.mark.parametrize("n_points", [3, 25, 1000])
@pytest.mark.parametrize("per_segment_accel", [False, True])
def test_batch_version_equals_the_readable_version(n_points, per_segment_accel):
    """The loop-free batch variant solves the same passes in another order of additions.

    Compared in b = v^2, the LP's variable: near v = 0 the square root turns a rounding
    difference of 1e-15 in b into 6e-8 in v. Tolerance: 1e-9 of the largest b (the
    cumulative sums over up to 1000 segments carry ~1e-13 relative rounding).
    """
    rng = np.random.default_rng(n_points)
    n = 50
    v_lim = rng.uniform(1, 30, (n, n_points))
    ds = rng.uniform(0.5, 1.5, (n, n_points - 1))
    v0 = rng.uniform(0, 30, n)  # some infeasible starts too
    if per_segment_accel:
        a_acc, a_brk = rng.uniform(1, 8, (n, n_points - 1)), rng.uniform(1, 8, (n, n_points - 1))
    else:
        a_acc, a_brk = np.full((n, n_points - 1), A), np.full((n, n_points - 1), A)
    v_end = 2.0 if per_segment_accel else 0.0
    batch = optimal_velocity_profile_batch(v_lim.copy(), ds, v0, v_end, a_acc, a_brk)
    for i in range(n):
        v = optimal_velocity_profile(v_lim[i], ds[i], v0[i], v_end, a_acc[i], a_brk[i])
        scale = np.max(v**2)
        np.testing.assert_allclose(batch[i] ** 2, v**2, rtol=1e-9, atol=1e-9 * scale)


# --- the controller --------------------------------------------------------


def straight(n=25):
    return np.c_[np.arange(n, dtype=float), np.zeros(n)]


def test_controller_accelerates_brakes_and_batches():
    vod = VODController(P)
    assert vod(0.0, straight()) == pytest.approx(1.0)  # at rest on a straight: full throttle
    # It must stop within 24 m, so it can never exceed sqrt(2 a 24) = 17.7 m/s:
    assert vod(20.0, straight()) == pytest.approx(-1.0)
    # At 17.5 m/s the profile must already brake: over 3.5 m (one control step) b drops
    # from 306.25 to 2 a (24 - 3.5) = 269.1, i.e. a_0 = -5.31 m/s^2.
    assert vod(17.5, straight()) == pytest.approx((2 * A * 20.5 - 17.5**2) / 7.0 / A)
    taus = vod(np.array([0.0, 20.0]), np.stack([straight(), straight()]))
    np.testing.assert_allclose(taus, [1.0, -1.0])


def lookaheads(rng, n):
    """n look-aheads P_s (25 points 1 m apart, vehicle frame) on random curvy lines, some
    straight, some with a jitter of 1 mm, as the controller meets them."""
    for trial in range(n):
        kappa = rng.normal(0, 0.08) + rng.normal(0, 0.05, 25).cumsum() * 0.02
        kappa *= trial % 7 != 0  # every 7th a straight
        heading = np.cumsum(kappa)
        pts = np.c_[np.cos(heading).cumsum(), np.sin(heading).cumsum()] - [1.0, 0.0]
        yield pts + rng.normal(0, 1e-3, pts.shape) * (trial % 3 == 0)


@pytest.mark.parametrize(
    "config",
    [VODConfig(), VODConfig.identified(), VODConfig(speed_factor=1.15, lateral_margin=0.1)],
    ids=["paper", "identified", "factor_and_margin"],
)
def test_one_vehicle_plans_bitwise_as_a_batch_does(config):
    """For one vehicle the controller runs the scalar form (revo_lite.vod.single): the
    same tau to the last bit as the batch form's row, from standstill to speeds that cannot
    brake in time (the profile's braking branch) or not at all within P_s."""
    vod = VODController(P, config)
    rng = np.random.default_rng(7)
    for pts in lookaheads(rng, 1500):
        v = float(rng.choice([rng.uniform(0, 3), rng.uniform(0, 25), rng.uniform(25, 60)]))
        alone = vod(v, pts)  # the scalar form
        batch_form = vod.plan(np.array([v]), pts[None])[0]
        in_batch = vod(np.array([v, 0.0]), np.stack([pts, straight()]))[0]
        assert alone == batch_form == in_batch, (v, alone, batch_form, in_batch)
        assert vod(np.array([v]), pts[None]).tolist() == [alone]  # a batch of one: scalar too


def test_one_vehicle_with_coinciding_points_is_refused_as_a_batch_is():
    pts = straight()
    pts[5] = pts[4]
    vod = VODController(P)
    for speed, points in ((3.0, pts), (np.array([3.0, 3.0]), np.stack([pts, pts]))):
        with pytest.raises(ValueError, match="curvature contains NaN or inf"):
            vod(speed, points)


def test_controller_on_an_arc_respects_the_limit_curve():
    r = 15.0
    s = np.arange(25.0)
    arc = np.c_[r * np.sin(s / r), r * (1 - np.cos(s / r))]
    vod = VODController(P, lateral_margin=0.0)
    v_lim = velocity_limit_curve(np.array([1 / r]), P)[0]  # 9.9 m/s
    assert vod(0.5 * v_lim, arc) == pytest.approx(1.0)  # well below the limit: accelerate
    assert vod(1.2 * v_lim, arc) == pytest.approx(-1.0)  # above it: brake
    # At the limit speed the profile stays flat until it must brake for the horizon end.
    assert vod(v_lim, arc) == pytest.approx(0.0, abs=1e-9)


def test_speed_factor_scales_the_profile():
    pts = straight()
    assert np.allclose(
        VODController(P, speed_factor=1.2).profile(np.array([0.0]), pts[None]),
        VODController(P).profile(np.array([0.0]), pts[None]),
    )  # v_max & stop
    r = 40.0
    s = np.arange(25.0)
    arc = np.c_[r * np.sin(s / r), r * (1 - np.cos(s / r))][None]
    v1, _ = VODController(P).limit_curve(arc)
    v2, _ = VODController(P, speed_factor=1.1).limit_curve(arc)
    np.testing.assert_allclose(v2, 1.1 * v1)


def test_controller_rejects_bad_input():
    vod = VODController(P)
    with pytest.raises(ValueError, match="shape"):
        vod(1.0, np.zeros((25, 3)))
    with pytest.raises(ValueError, match="finite"):
        vod(np.nan, straight())
    with pytest.raises(ValueError, match="speed_factor"):
        VODController(P, speed_factor=0.0)


def test_vod_plans_with_the_environments_control_step():
    """One owner of the control step: VOD reads EnvConfig.control_dt_s (it sets how far
    ahead the initial acceleration is read off the profile)."""
    from revo_lite import VelocityControlEnv
    from revo_lite.env import MethodBatch

    cfg = EnvConfig(control_dt_s=0.3)
    assert VelocityControlEnv(cfg).vod.control_dt_s == 0.3
    assert MethodBatch("vod", [Path(straight(60))], cfg).vod.control_dt_s == 0.3
    # 17.5 m/s before the end of a straight: a longer step reads the profile further ahead.
    a_02, a_03 = (VODController(P, control_dt_s=dt)(17.5, straight()) for dt in (0.2, 0.3))
    assert a_02 == pytest.approx((2 * A * 20.5 - 17.5**2) / 7.0 / A)
    assert a_03 == pytest.approx((2 * A * (24 - 5.25) - 17.5**2) / 10.5 / A)


def test_the_vod_config_has_no_control_step_of_its_own():
    """VOD follows the environment's step (EnvConfig.control_dt_s): VODConfig has no field
    for it, and a config that still names one is refused."""
    from dataclasses import fields

    assert "control_dt_s" not in {f.name for f in fields(VODConfig)}
    with pytest.raises(TypeError, match="control_dt_s"):
        VODConfig(control_dt_s=0.2)


# --- closed loop -------------------------------------------------------------


def test_vod_drives_near_the_real_envelope():
    """200 random paths, the paper's settings (100 steps of 0.2 s, from rest).

    Measured (seed 11): factor 1.00 -> 1.0 % failures (2 of 200), 1.20 -> 97.5 %. The paper saw
    ~0 %, and ~50 % at 1.20: revo_lite's VOD sits closer to the envelope (see
    docs/results.md).
    """
    from revo_lite.env import EnvConfig, evaluate
    from revo_lite.sim.random_paths import random_path
    from revo_lite.vod import VODConfig

    rng = np.random.default_rng(11)
    paths = [random_path(rng) for _ in range(200)]
    base = evaluate(None, "vod", paths, EnvConfig(params=P))
    fail_base = np.mean(base["failure"] != "")
    assert fail_base <= 0.01
    assert np.all(base["avg_speed"] > 5.0)  # it does drive, not crawl
    scaled = evaluate(None, "vod", paths, EnvConfig(params=P, vod=VODConfig(speed_factor=1.2)))
    fail_scaled = np.mean(scaled["failure"] != "")
    assert fail_scaled >= 0.3
    ok = scaled["failure"] == ""
    assert np.mean(scaled["avg_speed"][ok]) > np.mean(base["avg_speed"])
