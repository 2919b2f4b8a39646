"""The identified VOD's two options (`VODConfig.beyond_horizon_m`, `lateral_limit_mps2`),
`VODConfig.identified()`, and the protocol's baseline VOD (`ExperimentConfig.baseline_vod`)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from revo_lite.env import EnvConfig, evaluate, evaluation_paths
from revo_lite.sim.params import G, VehicleParams
from revo_lite.sim.paths import curvature as menger_curvature
from revo_lite.vod import (
    IDENTIFIED_LATERAL_LIMIT,
    VODConfig,
    VODController,
    lateral_speed_limit,
    optimal_velocity_profile_batch,
    velocity_limit_curve,
)


def old_vod_tau(params: VehicleParams, speed: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """VODController.__call__ as it was before the two options (main c34fdc0), written out:
    the flat 30 % margin on the three lateral limits, the plan ending at v_end = 0."""
    kappa = np.abs(menger_curvature(pts))
    with np.errstate(divide="ignore", over="ignore"):
        inv_k = np.where(kappa > 0, 1.0 / kappa, np.inf)
    scale = 0.7
    a_roll = params.alpha_max_rad / params.roll_gradient_rad_per_mps2
    terms = [
        np.sqrt(scale * params.mu * G * inv_k),
        np.sqrt(scale * params.tipover_accel_mps2 * inv_k),
        np.sqrt(G * np.full(kappa.shape, np.inf)),
        np.sqrt(scale * a_roll * inv_k),
        np.full(kappa.shape, params.v_max_mps),
    ]
    v_lim = np.stack(terms).min(axis=0) * 1.0
    ds = np.linalg.norm(np.diff(pts, axis=-2), axis=-1)
    a = params.max_accel_mps2
    v = optimal_velocity_profile_batch(v_lim, ds, speed, 0.0, a, a)
    s = np.concatenate([np.zeros((len(pts), 1)), np.cumsum(ds, axis=1)], 1)
    d = np.clip(speed * 0.2, s[:, 1], s[:, -1])
    rows = np.arange(len(pts))
    j = np.clip(np.sum(s < d[:, None], axis=1) - 1, 0, s.shape[1] - 2)
    w = (d - s[rows, j]) / (s[rows, j + 1] - s[rows, j])
    b_at_d = (1 - w) * v[rows, j] ** 2 + w * v[rows, j + 1] ** 2
    return np.clip((b_at_d - speed**2) / (2.0 * d) / a, -1.0, 1.0)


def random_lookaheads(rng, n: int, k: int = 25) -> np.ndarray:
    """n look-aheads of k points 1 m apart with random, smoothly varying curvature."""
    kappa = np.cumsum(rng.normal(0.0, 0.01, (n, k)), axis=1) * rng.choice([0.0, 1.0], (n, 1))
    heading = np.cumsum(np.clip(kappa, -0.2, 0.2), axis=1)
    steps = np.stack([np.cos(heading), np.sin(heading)], -1)
    return np.concatenate([np.zeros((n, 1, 2)), np.cumsum(steps, axis=1)[:, :-1]], axis=1)


def straight(k: int = 25) -> np.ndarray:
    return np.c_[np.arange(k, dtype=float), np.zeros(k)]


def arc(radius: float, k: int = 25) -> np.ndarray:
    t = np.arange(k) / radius
    return np.c_[radius * np.sin(t), radius * (1 - np.cos(t))]


# --- the defaults are the VOD of before, bit for bit ---------------------------------------


@pytest.mark.parametrize("config", [None, VODConfig(beyond_horizon_m=0.0, lateral_limit_mps2=None)])
def test_default_vod_is_bitwise_the_vod_before_the_options(config):
    rng = np.random.default_rng(5)
    params = VehicleParams()
    pts = random_lookaheads(rng, 400)
    speed = rng.uniform(0.0, 30.0, 400)
    tau = VODController(params, config)(speed, pts)
    assert np.array_equal(tau, old_vod_tau(params, speed, pts))  # equal, not close
    assert VODController(params, config).end_speed() == 0.0


# --- beyond_horizon_m -----------------------------------------------------------------------


@pytest.mark.parametrize("d", [5.0, 20.0, 40.0])
def test_beyond_horizon_plan_ends_at_the_stopping_speed_sqrt_2ad_on_a_straight(d):
    params = VehicleParams()
    a = params.max_accel_mps2
    ctrl = VODController(params, VODConfig(beyond_horizon_m=d))
    closed_form = np.sqrt(2.0 * a * d)
    assert ctrl.end_speed() == pytest.approx(closed_form, rel=1e-12)
    # From the fastest feasible start, sqrt(2 a (d + 24)) (below v_max for these d), the plan
    # brakes all the way: b linear in s, ending at the stopping speed sqrt(2 a d).
    v_start = np.sqrt(2.0 * a * (d + 24.0))
    v = ctrl.profile(np.array([v_start]), straight()[None])[0]
    np.testing.assert_allclose(v, np.sqrt(2.0 * a * (d + 24.0 - np.arange(25.0))), rtol=1e-9)
    assert v[-1] == pytest.approx(closed_form, rel=1e-9)
    # ... and a start any faster is infeasible (it cannot stop within 24 + d metres)
    fast = ctrl.profile(np.array([v_start * 1.01]), straight()[None])[0]
    assert fast[-1] > closed_form


def test_beyond_horizon_end_speed_never_above_the_limit_curve_there():
    params = VehicleParams()
    ctrl = VODController(params, VODConfig(beyond_horizon_m=40.0))  # stops from 22.9 m/s
    v_lim, _ = ctrl.limit_curve(arc(20.0)[None])
    v = ctrl.profile(np.array([5.0]), arc(20.0)[None])[0]
    assert v_lim[0, -1] < ctrl.end_speed()
    assert v[-1] <= v_lim[0, -1] * (1 + 1e-12)
    assert np.all(v <= v_lim[0] * (1 + 1e-12))


def test_beyond_horizon_keeps_a_larger_v_end():
    ctrl = VODController(config=VODConfig(beyond_horizon_m=1.0, v_end_mps=10.0))
    assert ctrl.end_speed() == 10.0  # max(v_end^2, 2 a d): v_end wins


# --- the speed-dependent lateral limit ------------------------------------------------------


def brute_force_limit(kappa: float, knots) -> float:
    """The largest v on a fine grid with v^2 |kappa| <= a_safe(v) (np.interp: constant
    beyond the ends, as documented)."""
    v = np.linspace(0.0, 200.0, 2_000_001)  # 1e-4 m/s apart
    ok = v**2 * abs(kappa) <= np.interp(v, *zip(*knots, strict=True))
    return float(v[np.flatnonzero(ok)[-1]])


def test_speed_dependent_limit_matches_a_brute_force_solve():
    rng = np.random.default_rng(11)
    tables = [IDENTIFIED_LATERAL_LIMIT, ((10.0, 4.0),), ((0.0, 6.0), (30.0, 6.0))]
    for _ in range(4):  # random non-increasing tables
        v = np.sort(rng.choice(np.arange(2.0, 32.0, 2.0), rng.integers(2, 7), replace=False))
        a = np.sort(rng.uniform(2.0, 7.0, len(v)))[::-1]
        tables.append(tuple(zip(v.tolist(), a.tolist(), strict=True)))
    kappas = np.r_[rng.uniform(0.002, 0.1, 15), 0.001, 0.3, -0.05]
    for knots in tables:
        got = lateral_speed_limit(kappas, knots)
        want = [brute_force_limit(k, knots) for k in kappas]
        np.testing.assert_allclose(got, want, atol=2e-4)
        # ... and the limit curve is the speed-dependent limit there (v_max aside)
        vl = velocity_limit_curve(kappas, VehicleParams(), lateral_limit_mps2=knots)
        np.testing.assert_allclose(vl, np.minimum(got, 30.0), rtol=1e-15)
    assert lateral_speed_limit(np.array([0.0]), IDENTIFIED_LATERAL_LIMIT)[0] == np.inf


def test_controller_plans_under_the_speed_dependent_limit():
    table = ((10.0, 5.0), (20.0, 3.0))
    ctrl = VODController(config=VODConfig(lateral_margin=0.0, lateral_limit_mps2=table))
    v = ctrl.profile(np.array([6.0]), arc(40.0, 60)[None])[0]
    # the middle of a 40 m arc runs at the largest v with v^2 / 40 <= a_safe(v):
    # 5 - 0.2 (v - 10) = v^2 / 40  ->  v = 12.38 m/s
    v_star = (-8.0 + np.sqrt(64.0 + 4.0 * 280.0)) / 2.0
    assert v.max() == pytest.approx(v_star, rel=1e-9)
    assert v_star**2 / 40.0 == pytest.approx(5.0 - 0.2 * (v_star - 10.0), rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"lateral_limit_mps2": ((10.0, 3.0), (20.0, 4.0))}, "must not rise"),
        ({"lateral_limit_mps2": ((20.0, 4.0), (10.0, 3.0))}, "speeds must increase"),
        ({"lateral_limit_mps2": ((10.0, -1.0),)}, r"\[0\] a_safe"),
        ({"lateral_limit_mps2": ((-1.0, 4.0),)}, r"\[0\] speed"),
        ({"lateral_limit_mps2": ((10.0, float("nan")),)}, "a_safe"),
        ({"lateral_limit_mps2": ()}, "non-empty"),
        ({"lateral_limit_mps2": ((10.0,),)}, "pair"),
        ({"lateral_limit_mps2": "4.0"}, "non-empty sequence"),
        ({"beyond_horizon_m": -1.0}, "beyond_horizon_m"),
        ({"beyond_horizon_m": float("inf")}, "beyond_horizon_m"),
    ],
)
def test_bad_identified_options_raise(kwargs, message):
    kwargs = {"lateral_margin": 0.0, **kwargs}
    with pytest.raises(ValueError, match=message):
        VODConfig(**kwargs)


def test_lateral_limit_with_a_flat_margin_raises():
    with pytest.raises(ValueError, match="lateral_margin must be 0"):
        VODConfig(lateral_limit_mps2=((10.0, 4.0),))  # the default margin 0.3


def test_lateral_limit_from_json_lists_is_stored_as_tuples():
    cfg = VODConfig(lateral_margin=0.0, lateral_limit_mps2=[[10, 4], [20.0, 3]])
    assert cfg.lateral_limit_mps2 == ((10.0, 4.0), (20.0, 3.0))
    assert cfg == VODConfig(lateral_margin=0.0, lateral_limit_mps2=((10.0, 4.0), (20.0, 3.0)))
    hash(cfg)  # still a usable frozen dataclass


# --- the identified VOD ---------------------------------------------------------------------


def test_identified_vod_is_faster_than_the_paper_vod_on_a_straight_lookahead():
    paper, ident = VODController(), VODController(config=VODConfig.identified())
    pts = straight()[None]
    speed = np.array([17.7])  # the paper VOD's cruise speed on a straight: it brakes there
    v_ident, v_paper = ident.profile(speed, pts)[0], paper.profile(speed, pts)[0]
    assert np.all(v_ident[1:] > v_paper[1:])  # faster at every point after the start
    assert v_paper[-1] == 0.0 and v_ident[-1] == pytest.approx(np.sqrt(2 * 6.5625 * 20.0))
    assert paper(17.7, straight()) < 0.0 < ident(17.7, straight())  # brakes vs accelerates


def test_identified_vod_table_is_the_frozen_constant():
    cfg = VODConfig.identified()
    assert cfg.lateral_limit_mps2 == IDENTIFIED_LATERAL_LIMIT
    assert cfg.beyond_horizon_m == 20.0 and cfg.lateral_margin == 0.0


# --- the protocol's baseline VOD ------------------------------------------------------------


def test_baseline_vod_round_trips_through_config_json():
    from revo_lite.experiments import ExperimentConfig

    for cfg in (ExperimentConfig.identified_prior(), ExperimentConfig.identified_prior_paper_obs()):
        assert cfg.baseline_vod == VODConfig() and cfg.env.vod == VODConfig.identified()
        d = json.loads(json.dumps(cfg.to_dict()))  # what config.json holds
        assert ExperimentConfig.from_dict(d) == cfg
    assert not ExperimentConfig.identified_prior_paper_obs().env.observe_roll
    assert ExperimentConfig.identified_prior().env.observe_roll


def test_config_json_without_baseline_vod_still_loads():
    from revo_lite.experiments import ExperimentConfig

    d = ExperimentConfig.quick().to_dict()
    del d["baseline_vod"]  # written before the option existed
    for key in ("beyond_horizon_m", "lateral_limit_mps2"):
        del d["env"]["vod"][key]
    cfg = ExperimentConfig.from_dict(d)
    assert cfg == ExperimentConfig.quick() and cfg.baseline_vod is None
    assert cfg.baseline_env() is cfg.env


def test_protocol_baseline_is_baseline_vod_not_the_prior(tmp_path):
    from revo_lite.experiments import ExperimentConfig, summarise, vod_baseline
    from revo_lite.experiments.further import single_path_vod, vod_factor_experiment

    short = EnvConfig(episode_steps=40)
    cfg = replace(
        ExperimentConfig.identified_prior(),
        env=replace(short, vod=VODConfig.identified()),
        eval_paths=4,
        vod_factors=(1.0,),
        vod_factor_paths=4,
    )
    paths = evaluation_paths(4, cfg.eval_seed, cfg.env)
    paper = summarise(evaluate(None, "vod", paths, short))
    prior = summarise(evaluate(None, "vod", paths, cfg.env))
    assert prior["avg_speed"] > paper["avg_speed"]  # the two VODs differ on these paths
    assert vod_baseline(tmp_path, cfg, paths)["avg_speed"] == paper["avg_speed"]
    fig7 = vod_factor_experiment(cfg)[0]
    paths7 = evaluation_paths(4, cfg.eval_seed + 1, short)
    assert fig7["avg_speed"] == summarise(evaluate(None, "vod", paths7, short))["avg_speed"]
    path8 = evaluation_paths(1, cfg.single_path_seed, short)
    speed8 = evaluate(None, "vod", path8, short, record=True)["speed_trace"][0]
    np.testing.assert_array_equal(single_path_vod(cfg)["speed"], speed8)


# --- every VODConfig in a physical range, or one ValueError ---------------------------------

HUGE = st.sampled_from([1e10, 1e48, 1e154, 1.5e154, 1e200, 1e302, 1e308])


def _mixed(low: float, high: float):
    """Ordinary values in [low, high], any non-negative float, and astronomically large ones."""
    return st.one_of(st.floats(low, high), st.floats(0.0, allow_infinity=False), HUGE)


@st.composite
def lateral_tables(draw):
    """A table of 1-6 knots, speeds increasing and a_safe not rising (so only their sizes can
    be wrong), from ordinary to astronomically large values."""
    n = draw(st.integers(1, 6))
    speeds = sorted(set(draw(st.lists(_mixed(0.0, 40.0), min_size=n, max_size=n))))
    accels = sorted(draw(st.lists(_mixed(0.5, 8.0), min_size=len(speeds), max_size=len(speeds))))
    return tuple(zip(speeds, accels[::-1], strict=True))


def a_safe(v: np.ndarray, knots) -> np.ndarray:
    """The table's a_safe(v): piecewise linear, constant beyond the first and last knot."""
    speeds, accels = zip(*knots, strict=True)
    return np.interp(v, speeds, accels)


LOOKAHEADS = np.stack([straight(), arc(10.0), arc(40.0), arc(200.0), arc(-25.0)])
KAPPAS = np.array([0.001, 0.01, 0.05, 0.2, 0.3])


@given(
    table=st.one_of(st.none(), lateral_tables()),
    v_end=_mixed(0.0, 40.0),
    factor=st.one_of(st.floats(0.5, 2.0), HUGE),
    beyond=_mixed(0.0, 100.0),
)
@settings(max_examples=300, deadline=None)
def test_any_vod_config_plans_a_finite_throttle_under_its_table_or_is_one_value_error(
    table, v_end, factor, beyond
):
    import warnings

    fields = dict(v_end_mps=v_end, speed_factor=factor, beyond_horizon_m=beyond)
    if table is not None:
        fields |= dict(lateral_limit_mps2=table, lateral_margin=0.0)
    try:
        cfg = VODConfig(**fields)
    except ValueError as exc:
        assert "\n" not in str(exc)
        return
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow on the way fails the test
        ctrl = VODController(VehicleParams(), cfg)
        for speed in (0.0, 5.0, 15.0, 30.0):
            tau = ctrl(np.full(len(LOOKAHEADS), speed), LOOKAHEADS)
            assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= 1.0)
        if table is None:
            return
        # The limit is the largest v with v^2 |kappa| <= a_safe(v): no collapse to 0.
        v = lateral_speed_limit(KAPPAS, cfg.lateral_limit_mps2)
        assert np.all(v**2 * KAPPAS <= a_safe(v, cfg.lateral_limit_mps2) * (1 + 1e-9))
        faster = v * (1 + 1e-6)
        assert np.all(faster**2 * KAPPAS > a_safe(faster, cfg.lateral_limit_mps2))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"lateral_limit_mps2": ((10.0, 1e154),)}, r"\[0\] a_safe"),
        ({"lateral_limit_mps2": ((1e154, 4.0),)}, r"\[0\] speed"),
        ({"v_end_mps": 1e154}, "v_end_mps"),
        ({"speed_factor": 1e154}, "speed_factor"),
    ],
)
def test_speeds_and_limits_beyond_the_physical_range_are_refused_naming_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        VODConfig(**{"lateral_margin": 0.0, **kwargs})
