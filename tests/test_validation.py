"""Input checks: every setting is validated early, by one shared rule,
with a message naming the field and the allowed range."""

import math
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from revo_lite import EnvConfig, VehicleParams, make_env
from revo_lite.core.checks import POSITIVE, Range
from revo_lite.env.environment import check_action
from revo_lite.sim.paths import Path
from revo_lite.sim.pursuit import PursuitConfig
from revo_lite.sim.random_paths import PathConfig, random_path
from revo_lite.sim.vehicle import Vehicle

BAD_REALS = [True, False, 1 + 0j, "3200", None, math.nan, math.inf, -math.inf, [1.0]]


@pytest.mark.parametrize("value", BAD_REALS)
def test_the_shared_range_check_rejects_non_reals_bools_and_non_finite(value):
    with pytest.raises(ValueError, match=r"X\.y must be a finite real number in \(0, inf\)"):
        POSITIVE.check("X.y", value)


@pytest.mark.parametrize("value", [3, 2.5, np.float32(2.5), np.int64(3), np.float16(1.0)])
def test_the_shared_range_check_accepts_python_and_numpy_numbers_as_plain_floats(value):
    out = POSITIVE.check("X.y", value)
    assert type(out) is float and out == float(value)


def test_the_shared_range_check_honours_open_and_closed_ends_and_integers():
    r = Range(0.0, 2.0, low_open=True)
    assert r.check("a", 2.0) == 2.0 and str(r) == "(0, 2]"
    for bad in (0.0, 2.0000001):
        with pytest.raises(ValueError, match=r"\(0, 2\]"):
            r.check("a", bad)
    n = Range(1, math.inf, integer=True)
    assert n.check("n", np.int32(5)) == 5
    for bad in (1.5, 2.0, True, 0):
        with pytest.raises(ValueError, match="whole number"):
            n.check("n", bad)


def test_vehicle_params_accept_numpy_numbers_and_reject_bools():
    p = VehicleParams(mass_kg=np.float32(3200), wheelbase_m=np.int64(3))
    assert p.mass_kg == 3200.0 and type(p.mass_kg) is float and type(p.wheelbase_m) is float
    with pytest.raises(ValueError, match=r"VehicleParams\.mass_kg must be a finite real"):
        VehicleParams(mass_kg=True, sprung_mass_kg=0.5)
    with pytest.raises(ValueError, match=r"VehicleParams\.mu must be a finite real"):
        VehicleParams(mu=5 + 0j)


def test_roll_damping_ratio_is_bounded_to_road_vehicle_values():
    message = r"roll_damping_ratio must be a finite real number in \(0, 2\]"
    with pytest.raises(ValueError, match=message):
        VehicleParams(roll_damping_ratio=1e6)
    # The largest allowed damping ratio: roll stays finite and small on a hard turn.
    v = Vehicle(VehicleParams(roll_damping_ratio=2.0))
    v.reset(0.0, 0.0, 0.0, 15.0)
    for _ in range(200):
        v.step(np.zeros(1), np.full(1, 0.05))
        assert np.all(np.isfinite(v.roll)) and abs(v.roll[0]) < 0.5


@pytest.mark.parametrize(
    "field, value",
    [
        ("reward_unstable", math.nan),
        ("reward_speed_gain", math.inf),
        ("reward_stopped", "0.2"),
        ("episode_steps", 1.5),
        ("episode_steps", True),
        ("horizon_points", 2.5),
        ("horizon_spacing_m", math.inf),
        ("control_dt_s", math.nan),
        ("initial_speed_mps", math.nan),
        ("stopped_speed_mps", -1.0),
        ("params", "car"),
        ("path", {"length_m": 100}),
        ("pursuit", None),
        ("vod", "vod"),
        ("roll_engine", 3),
    ],
)
def test_env_config_rejects_bad_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=rf"EnvConfig\.{field}"):
        EnvConfig(**{field: value})


def test_env_config_normalises_numpy_numbers():
    cfg = EnvConfig(episode_steps=np.int64(50), control_dt_s=np.float32(0.2))
    assert type(cfg.episode_steps) is int and cfg.episode_steps == 50


@pytest.mark.parametrize(
    "field, value",
    [
        ("length_m", math.inf),
        ("length_m", math.nan),
        ("length_m", 1e12),
        ("spacing_m", 0.0),
        ("spacing_m", True),
        ("segment_min_m", "10"),
        ("max_radius_m", math.inf),
        ("straight_prob", math.nan),
        ("curvature_rate_per_m2", -1.0),
    ],
)
def test_path_config_rejects_bad_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=rf"PathConfig\.{field}"):
        PathConfig(**{field: value})


def test_random_path_rejects_an_infinite_length():
    with pytest.raises(ValueError, match="length"):
        random_path(np.random.default_rng(0), length=math.inf)


def test_pursuit_config_rejects_non_finite_settings():
    for field in ("lookahead_min_m", "lookahead_gain_s"):
        with pytest.raises(ValueError, match=rf"PursuitConfig\.{field}"):
            PursuitConfig(**{field: math.inf})


def test_a_path_far_from_the_origin_is_not_repeated_points():
    s = np.arange(50.0)
    p = Path(np.c_[1e9 + s, np.full_like(s, 1e9)])  # 1 m spacing, coordinates ~1e9 m
    np.testing.assert_allclose(p.curvature, 0.0, atol=1e-12)
    assert p.length_m == pytest.approx(49.0)
    with pytest.raises(ValueError, match="repeated"):  # truly repeated points still are
        Path(np.array([[1e9, 0.0], [1e9, 0.0], [1e9 + 1, 0.0]]))


@pytest.mark.parametrize(
    "action", [np.array([0.5 + 1j]), np.array(["0.5"]), "0.5", np.array([True]), [None]]
)
def test_complex_string_bool_and_object_actions_are_rejected(action):
    with pytest.raises(ValueError, match="action must be"):
        check_action(action)


def test_numeric_actions_of_any_real_dtype_are_accepted():
    for action in (np.array([1], np.int8), np.array([0.5], np.float32), [0.25], 0.25):
        assert check_action(action).dtype == float


@pytest.mark.parametrize("method", ["vod", "revo", "revo+a", "revo+f"])
def test_check_env_passes_on_every_method_stack_with_rendering(method):
    env = make_env(method, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (its render-fps and seeding notes are not the point)
        check_env(env, skip_render_check=False)
    env.close()


@pytest.mark.parametrize(
    "field, value",
    [
        ("speed_factor", math.inf),
        ("v_end_mps", math.nan),
        ("beyond_horizon_m", math.inf),
        ("lateral_margin", math.nan),
        ("speed_factor", "1"),
    ],
)
def test_vod_config_rejects_non_finite_and_non_numeric_settings(field, value):
    from revo_lite.vod import VODConfig

    with pytest.raises(ValueError, match=rf"VODConfig\.{field}"):
        VODConfig(**{field: value})


def test_env_config_refuses_a_control_step_that_is_no_multiple_of_the_internal_step():
    """Checked when the config is made, not at the first reset() that builds the simulator."""
    with pytest.raises(ValueError, match="whole multiple"):
        EnvConfig(control_dt_s=0.2, internal_dt_s=0.03)
    assert EnvConfig(control_dt_s=0.3, internal_dt_s=0.1).control_dt_s == 0.3
