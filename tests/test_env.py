"""The Gymnasium environment and the four methods."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import revo_lite
from revo_lite import EnvConfig, evaluate, evaluation_paths, make_env
from revo_lite.env.environment import (
    VelocityControlEnv,
    is_path_end,
    is_terminated,
    is_truncated,
    reward,
)
from revo_lite.sim.random_paths import PathConfig, random_path


class VODPolicy:
    """VOD as a policy of the environment: reads tau_VOD from the unwrapped env's state."""

    def __init__(self, env: gym.Env) -> None:
        self.env = env

    def __call__(self, obs) -> np.ndarray:
        return np.array([self.env.unwrapped.tau_vod])


def rollout(env, policy, seed=0, options=None):
    obs, info = env.reset(seed=seed, options=options)
    traj = [obs]
    rewards, infos = [], [info]
    while True:
        obs, r, terminated, truncated, info = env.step(policy(obs))
        traj.append(obs)
        rewards.append(r)
        infos.append(info)
        if terminated or truncated:
            return np.array(traj), np.array(rewards), infos, terminated, truncated


def test_check_env_passes_with_warnings_as_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("revo_lite/VelocityControl-v0")
        check_env(env.unwrapped)
        env.close()


def test_registered_ids_and_spaces():
    for env_id in ("revo_lite/VelocityControl-v0", "revo_lite:revo_lite/VelocityControl-v0"):
        env = gym.make(env_id)
        assert env.spec.max_episode_steps is None  # EnvConfig.episode_steps owns the length
        assert env.action_space == gym.spaces.Box(-1, 1, (1,), np.float32)
        assert env.observation_space.shape == (51,)
        assert np.all(np.isfinite(env.observation_space.low))
        assert np.all(np.isfinite(env.observation_space.high))
        assert env.metadata["render_fps"] == 5 and "rgb_array" in env.metadata["render_modes"]


@pytest.mark.parametrize("episode_steps", [100, 200])
def test_gym_make_with_episode_steps_runs_that_many_steps(episode_steps):
    """EnvConfig.episode_steps is the one owner of the episode length: no TimeLimit of the
    registration cuts gym.make(ID, episode_steps=200) at 100. A straight 1 km path at
    tau = 0 (from 5 m/s, coasting) neither fails nor reaches its end in 40 s."""
    env = gym.make(
        "revo_lite/VelocityControl-v0", episode_steps=episode_steps, initial_speed_mps=5.0
    )
    straight = np.c_[np.arange(0.0, 1000.0), np.zeros(1000)]
    env.reset(seed=0, options={"path": straight})
    steps, truncated, terminated = 0, False, False
    while not (terminated or truncated):
        *_, terminated, truncated, info = env.step(np.zeros(1, np.float32))
        steps += 1
    assert (steps, terminated, truncated, info["path_end"]) == (episode_steps, False, True, False)


def test_seeded_resets_are_reproducible():
    env = make_env("vod")
    policy = VODPolicy(env)
    a = rollout(env, policy, seed=3)
    b = rollout(env, policy, seed=3)
    c = rollout(env, policy, seed=4)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0][:5], c[0][:5])


def test_the_episode_end_rules_failure_terminates_path_end_or_step_limit_truncates():
    """The named rules every closed loop shares, case by case (elementwise): a failure
    terminates and is never also a truncation, even at the path's end or the last step."""
    cfg = EnvConfig(episode_steps=10)
    failure = np.array(["", "roll", "", "", "slide", ""], dtype=object)
    reached_end = np.array([False, True, True, False, False, True])
    steps = np.array([3, 3, 3, 10, 10, 10])
    terminated = is_terminated(failure)
    np.testing.assert_array_equal(terminated, [False, True, False, False, True, False])
    np.testing.assert_array_equal(
        is_truncated(terminated, reached_end, steps, cfg), [False, False, True, True, False, True]
    )
    np.testing.assert_array_equal(
        is_path_end(terminated, reached_end), [False, False, True, False, False, True]
    )


def test_truncation_only_at_step_100_and_termination_only_on_failure():
    env = make_env("vod")
    obs, rewards, infos, terminated, truncated = rollout(env, VODPolicy(env), seed=0)
    assert truncated and not terminated and len(rewards) == 100
    assert "failure" not in infos[-1] and infos[-1]["avg_speed"] > 0
    # Full throttle everywhere: rolls over before the time limit.
    obs, rewards, infos, terminated, truncated = rollout(env, lambda o: np.ones(1), seed=0)
    assert terminated and not truncated and len(rewards) < 100
    assert infos[-1]["failure"] in ("roll", "deviation", "lift_off", "slide")
    assert rewards[-1] == -1.0 and np.all(rewards[:-1] > -1.0)


def test_reward_values():
    cfg = EnvConfig()
    r = reward(
        np.array([0.0, 0.005, 15.0, 30.0, 15.0]), np.array([False, False, False, False, True]), cfg
    )
    np.testing.assert_allclose(r, [-0.2, -0.2, 0.1, 0.2, -1.0])
    env = VelocityControlEnv()
    env.reset(seed=0)
    _, r0, *_ = env.step(np.array([-1.0]))  # braking at rest: v = 0
    assert r0 == -0.2
    _, r1, _, _, info = env.step(np.array([1.0]))
    assert r1 == pytest.approx(0.2 * info["speed"] / 30.0)


def test_info_keys():
    env = VelocityControlEnv()
    _, info = env.reset(seed=0)
    for key in ("speed", "distance", "roll_deg", "deviation", "tau_vod"):
        assert key in info


def test_revo_a_with_a_zero_agent_drives_exactly_like_vod():
    vod_env, a_env = make_env("vod"), make_env("revo+a")
    vod_traj = rollout(vod_env, VODPolicy(vod_env), seed=5)
    a_traj = rollout(a_env, lambda o: np.zeros(1, np.float32), seed=5)
    assert np.array_equal(vod_traj[0], a_traj[0])
    assert np.array_equal(vod_traj[1], a_traj[1])


def test_revo_f_feature_is_the_vod_action():
    env = make_env("revo+f")
    assert env.observation_space.shape == (52,)
    obs, info = env.reset(seed=1)
    for _ in range(20):
        assert obs[-1] == np.float32(info["tau_vod"])
        assert env.observation_space.contains(obs)
        obs, *_, info = env.step(np.array([0.3], np.float32))


def test_given_path_option():
    s = np.arange(0.0, 700.0)
    straight = np.c_[s, np.zeros_like(s)]
    env = VelocityControlEnv()
    obs, _ = env.reset(seed=0, options={"path": straight})
    np.testing.assert_allclose(env.path.points, straight)
    np.testing.assert_allclose(obs[2::2], 0.0, atol=1e-6)  # all look-ahead y = 0
    with pytest.raises(ValueError, match="at least 3"):
        env.reset(options={"path": straight[:2]})


def test_observations_stay_inside_the_declared_bounds():
    env = VelocityControlEnv()
    rng = np.random.default_rng(0)
    for episode in range(8):
        obs, _ = env.reset(seed=episode)
        done = False
        while not done:
            assert env.observation_space.contains(obs)
            obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
            done = term or trunc
        assert env.observation_space.contains(obs)


def test_bad_actions_raise_clear_errors():
    env = VelocityControlEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2))


def test_configs_and_overrides_do_not_leak_between_envs():
    a = gym.make("revo_lite/VelocityControl-v0", config=EnvConfig(horizon_points=10))
    b = gym.make("revo_lite/VelocityControl-v0", initial_speed_mps=5.0)
    assert a.observation_space.shape == (21,) and b.observation_space.shape == (51,)
    assert b.reset(seed=0)[1]["speed"] == 5.0 and a.reset(seed=0)[1]["speed"] == 0.0
    with pytest.raises(ValueError, match="unknown EnvConfig"):
        VelocityControlEnv(horizon=3)
    with pytest.raises(ValueError, match="valid methods"):
        make_env("ppo")


def test_render_returns_an_rgb_frame():
    env = gym.make("revo_lite/VelocityControl-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.ones(1, np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 10  # something was drawn
    env.close()


def test_make_vec_sync():
    envs = gym.make_vec("revo_lite/VelocityControl-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (2, 51)
    obs, r, term, trunc, _ = envs.step(np.zeros((2, 1), np.float32))
    assert obs.shape == (2, 51) and r.shape == (2,)
    envs.close()


def test_batched_evaluation_equals_single_env_rollouts():
    paths = evaluation_paths(4, seed=9)
    batch = evaluate(None, "vod", paths)
    env = make_env("vod")
    for i, path in enumerate(paths):
        _, rewards, infos, terminated, _ = rollout(env, VODPolicy(env), options={"path": path})
        assert batch["avg_speed"][i] == pytest.approx(infos[-1]["avg_speed"], rel=1e-12)
        assert batch["return"][i] == pytest.approx(rewards.sum(), rel=1e-12)
        assert batch["success"][i] == (not terminated)


def test_evaluation_of_the_methods_on_the_same_paths():
    paths = evaluation_paths(6, seed=1)
    vod = evaluate(None, "vod", paths)
    zero = evaluate(lambda obs: np.zeros((len(obs), 1)), "revo+a", paths)
    np.testing.assert_array_equal(vod["avg_speed"], zero["avg_speed"])
    feat = evaluate(lambda obs: obs[:, -1:], "revo+f", paths)  # copy the feature: = VOD
    np.testing.assert_allclose(feat["avg_speed"], vod["avg_speed"], rtol=1e-5)
    stop = evaluate(lambda obs: -np.ones((len(obs), 1)), "revo", paths)
    assert np.all(stop["avg_speed"] == 0.0) and np.all(stop["success"])
    with pytest.raises(ValueError, match="needs a policy"):
        evaluate(None, "revo", paths)
    assert revo_lite.METHODS == ("vod", "revo", "revo+a", "revo+f")


# ---------------------------------------------------------------------------
# Episode ends
# ---------------------------------------------------------------------------

ENV_ID = "revo_lite/VelocityControl-v0"
MAKERS = {
    "raw": lambda: VelocityControlEnv(),
    "gym.make": lambda: gym.make(ENV_ID),
    "revo+a": lambda: make_env("revo+a"),
}


def full_throttle_until_done(env, options=None, seed=0):
    env.reset(seed=seed, options=options)
    for _ in range(1000):
        _, r, terminated, truncated, info = env.step(np.ones(1, np.float32))
        if terminated or truncated:
            return r, terminated, truncated, info
    raise AssertionError("the episode never ended")


@pytest.mark.parametrize("maker", MAKERS)
def test_stepping_after_a_failure_raises_until_reset(maker):
    env = MAKERS[maker]()
    r, terminated, _, info = full_throttle_until_done(env)  # rolls over (seed 0)
    assert terminated and info["failure"] and r == -1.0
    with pytest.raises(RuntimeError, match=r"episode has ended.*reset\(\)"):
        env.step(np.ones(1, np.float32))
    env.reset(seed=0)  # a reset starts a live episode again
    assert env.step(np.zeros(1, np.float32))[2] is False


@pytest.mark.parametrize("method", [*revo_lite.METHODS, "gym.make"])
def test_a_refused_path_at_the_first_reset_leaves_the_env_usable(method):
    # Gymnasium's passive env checker took the failed first reset for its check and then
    # tripped over the missing data at the first step: a TypeError inside Gymnasium.
    env = gym.make(ENV_ID) if method == "gym.make" else make_env(method)
    with pytest.raises(ValueError, match="repeated consecutive points"):
        env.reset(options={"path": [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0]]})
    env.reset(seed=0)
    obs, r, terminated, truncated, info = env.step(np.zeros(1, np.float32))
    assert obs in env.observation_space and not terminated and not truncated


def test_stepping_after_the_time_limit_raises_until_reset():
    env = VelocityControlEnv(episode_steps=3)
    env.reset(seed=0)
    for _ in range(3):
        *_, truncated, _ = env.step(np.zeros(1))
    assert truncated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1))


def straight(length_m, spacing_m=1.0, offset=(0.0, 0.0), angle=0.0):
    s = np.arange(0.0, length_m + spacing_m / 2, spacing_m)
    pts = np.c_[s * np.cos(angle), s * np.sin(angle)] + np.asarray(offset)
    return pts


@pytest.mark.parametrize("maker", MAKERS)
def test_reaching_the_end_of_a_custom_path_is_a_clean_truncation(maker):
    env = MAKERS[maker]()
    env.reset(seed=0, options={"path": straight(100.0)})
    rewards = []
    while len(rewards) < 100:
        _, r, terminated, truncated, info = env.step(np.ones(1, np.float32))
        rewards.append(r)
        if terminated or truncated:
            break
    assert truncated and not terminated and len(rewards) < 100  # the path ended it, not the clock
    assert info["path_end"] is True and "failure" not in info
    assert min(rewards) > 0  # no -1: the end is not a failure
    assert info["distance"] >= 100.0 - VelocityControlEnv().config.params.cg_to_rear_m
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.ones(1, np.float32))


def test_an_episode_cut_by_the_time_limit_reports_no_path_end():
    env = make_env("vod")
    *_, info, terminated, truncated = rollout(env, VODPolicy(env), seed=0)
    assert truncated and info[-1]["path_end"] is False


def test_batched_evaluation_ends_at_the_path_end_like_the_env():
    paths = [revo_lite.sim.paths.Path(straight(60.0)), *evaluation_paths(2, seed=9)]
    paths.append(revo_lite.sim.paths.Path(straight(140.0, 0.5, (3.0, -2.0), 0.7)))
    batch = evaluate(lambda obs: np.ones((len(obs), 1)), "revo", paths)
    np.testing.assert_array_equal(batch["path_end"], [True, False, False, True])
    assert batch["success"][0] and batch["success"][3]
    env = make_env("revo")
    for i, path in enumerate(paths):
        _, rewards, infos, terminated, _ = rollout(
            env, lambda o: np.ones(1, np.float32), options={"path": path}
        )
        assert batch["steps"][i] == len(rewards)
        assert batch["path_end"][i] == infos[-1]["path_end"]
        assert batch["avg_speed"][i] == pytest.approx(infos[-1]["avg_speed"], rel=1e-12)
        assert batch["return"][i] == pytest.approx(rewards.sum(), rel=1e-12)


def circle(radius_m, spacing_m=1.0, turns=0.9):
    t = np.arange(0.0, 2 * np.pi * radius_m * turns, spacing_m) / radius_m
    return np.c_[radius_m * np.sin(t), radius_m * (1 - np.cos(t))]


@pytest.mark.parametrize("radius_factor", [1.001, 1.02, 1.1, 1.17, 1.5, 3.0, 10.0])
def test_the_car_moves_off_from_rest_on_every_allowed_radius(radius_factor):
    env = VelocityControlEnv()
    radius = radius_factor * env.config.params.min_turn_radius_m
    env.reset(seed=0, options={"path": circle(radius, spacing_m=0.5)})
    for _ in range(2):  # 0.4 s of full throttle: ideally v = 6.56 * 0.4 = 2.6 m/s
        _, _, terminated, _, info = env.step(np.ones(1, np.float32))
        assert not terminated
    assert info["speed"] > 2.0 and info["distance"] > 0.3


@pytest.mark.parametrize("radius", [1.0, 2.0, 4.0, 4.27])
def test_paths_sharper_than_the_minimum_turning_radius_are_refused(radius):
    env = VelocityControlEnv()
    for points in (circle(radius, 0.3), revo_lite.sim.paths.Path(circle(radius, 0.3))):
        with pytest.raises(ValueError, match="minimum turning radius 4.28 m"):
            env.reset(seed=0, options={"path": points})
    with pytest.raises(ValueError, match="minimum turning radius 4.28 m"):
        evaluate(None, "vod", [revo_lite.sim.paths.Path(circle(radius, 0.3))])


@given(
    length=st.floats(1.0, 80.0),
    spacing=st.floats(0.05, 3.0),
    min_radius=st.floats(4.3, 40.0),
    straight=st.floats(0.0, 1.0),
    rate=st.floats(1e-3, 0.1),
    seed=st.integers(0, 2**32 - 1),
    v_target=st.floats(0.5, 4.0),
    angle=st.floats(-np.pi, np.pi),
    offset=st.floats(-1e6, 1e6),
)
@settings(max_examples=40, deadline=None)
def test_gentle_driving_on_any_custom_path_ends_cleanly_without_false_failures(
    length, spacing, min_radius, straight, rate, seed, v_target, angle, offset
):
    """Any generator setting, moved and turned anywhere, driven at a walking pace (a_y at
    most 16 / 4.3 = 3.7 m/s^2, half the roll limit): nothing may fail, and the episode ends
    at the path's end or at the time limit - and nothing but ValueError on the way."""
    try:
        cfg = PathConfig(
            length_m=length,
            spacing_m=spacing,
            min_radius_m=min_radius,
            max_radius_m=4 * min_radius,
            straight_prob=straight,
            curvature_rate_per_m2=rate,
            segment_min_m=5.0,
        )
    except ValueError:
        return
    path = random_path(np.random.default_rng(seed), config=cfg, min_turn_radius_m=4.28)
    c, s_ = np.cos(angle), np.sin(angle)
    points = path.points @ np.array([[c, s_], [-s_, c]]) + offset
    env = VelocityControlEnv(episode_steps=40)
    env.reset(seed=0, options={"path": points})
    speed, steps = 0.0, 0
    while steps < 40:
        tau = np.clip([2.0 * (v_target - speed)], -1.0, 1.0)
        _, r, terminated, truncated, info = env.step(tau)
        speed, steps = info["speed"], steps + 1
        assert not terminated, info.get("failure")
        assert r > -1.0
        if truncated:
            break
    assert truncated
    if info["path_end"]:
        assert info["distance"] >= path.length_m - env.config.params.cg_to_rear_m - 1e-6
    else:
        assert steps == 40


def test_observe_roll_appends_the_roll_state_and_changes_nothing_else():
    plain, rolled = VelocityControlEnv(), VelocityControlEnv(observe_roll=True)
    assert rolled.observation_space.shape == (plain.observation_space.shape[0] + 2,)
    rng = np.random.default_rng(3)
    obs_p, _ = plain.reset(seed=5)
    obs_r, _ = rolled.reset(seed=5)
    limit_deg = np.degrees(rolled.config.params.alpha_max_rad)
    rates = []
    for _ in range(60):
        action = rng.uniform(-0.2, 1.0, 1).astype(np.float32)
        obs_p, r_p, term_p, trunc_p, _ = plain.step(action)
        obs_r, r_r, term_r, trunc_r, info = rolled.step(action)
        # Same dynamics, reward and ending: the option only adds two observed numbers.
        np.testing.assert_array_equal(obs_r[:-2], obs_p)
        assert (r_r, term_r, trunc_r) == (r_p, term_p, trunc_p)
        assert rolled.observation_space.contains(obs_r)
        assert obs_r[-2] == pytest.approx(info["roll_deg"] / limit_deg, rel=1e-5, abs=1e-7)
        rate = rolled.sim.vehicle.roll_rate[0] * 0.2 / rolled.config.params.alpha_max_rad
        assert obs_r[-1] == pytest.approx(rate, rel=1e-5, abs=1e-7)
        rates.append(obs_r[-1])
        if term_r or trunc_r:
            break
    assert np.ptp(rates) > 0.05  # the vehicle really rolled on this path


def test_revo_f_with_observe_roll_keeps_tau_vod_last():
    env = make_env("revo+f", observe_roll=True)
    obs, info = env.reset(seed=2)
    assert obs.shape == (1 + 2 * 25 + 2 + 1,)
    assert obs[-1] == pytest.approx(info["tau_vod"])


def test_batched_evaluation_with_observe_roll_equals_single_env_rollouts():
    # A policy that reacts to the roll features (braking as the roll grows) sees the same
    # observations in the batched evaluation as in the environment.
    config = EnvConfig(observe_roll=True)

    def policy(obs):
        obs = np.atleast_2d(obs)
        return np.clip(0.8 - 2.0 * np.abs(obs[:, -2:-1]) - obs[:, -1:], -1, 1)

    paths = evaluation_paths(3, seed=4, config=config)
    batch = evaluate(policy, "revo", paths, config)
    env = make_env("revo", config=config)
    for i, path in enumerate(paths):
        _, rewards, infos, terminated, _ = rollout(
            env, lambda o: policy(o)[0], options={"path": path}
        )
        assert batch["avg_speed"][i] == pytest.approx(infos[-1]["avg_speed"], rel=1e-12)
        assert batch["return"][i] == pytest.approx(rewards.sum(), rel=1e-12)


# ---------------------------------------------------------------------------
# Reliability issue: undrivable custom paths, and the false slide on a looping path
# ---------------------------------------------------------------------------

DATA = __import__("pathlib").Path(__file__).parent / "data"


@pytest.mark.parametrize(
    "points, angle",
    [
        ([[0, 0], [10, 0], [0, 0]], "180.0"),  # reversal: Menger 0/0 = NaN passed
        (
            [
                [0, 0],
                [10, 0],
                [10 + 10 * np.cos(np.radians(179.9)), 10 * np.sin(np.radians(179.9))],
            ],
            "179.9",
        ),  # hairpin: Menger radius 5 m passed
        ([[0, 0], [50, 0], [50, 50], [0, 50], [0, 0]], "90.0"),  # square: 35 m passed
    ],
)
def test_reset_refuses_cusps_and_corners_with_a_value_error(points, angle):
    env = make_env("vod")
    with pytest.raises(ValueError, match=rf"corner at point 1: it turns by {angle} deg"):
        env.reset(seed=0, options={"path": np.array(points, float)})


def drive_fixture_path(env) -> tuple[dict, list[float]]:
    """The drive of the issue: speed held in 3.67-4.17 m/s by tau = +-0.3 (or 0)."""
    obs, info = env.reset(seed=72, options={"path": np.load(DATA / "slide_at_3mps_path.npy")})
    distances = [info["distance"]]
    for _ in range(100):
        speed = info["speed"]
        tau = 0.3 if speed < 3.67 else (-0.3 if speed > 4.17 else 0.0)
        obs, reward, terminated, truncated, info = env.step(np.array([tau], np.float32))
        distances.append(info["distance"])
        if terminated or truncated:
            break
    return info, distances


def test_the_looping_fixture_path_is_driven_without_a_false_slide():
    """The 2.81 m path loops and crosses itself; at the crossing the 16-point projection
    window reached the later pass 33 m ahead, pure pursuit steered from +27 to -24 deg in
    one internal step and the front tyres saturated at 49 deg of slip ("slide" at 3.7 m/s)."""
    info, distances = drive_fixture_path(make_env("vod"))
    assert "failure" not in info, info
    assert len(distances) == 101  # all 100 steps
    assert max(np.diff(distances)) < 1.0  # progress follows the vehicle (<= 4.2 m/s * 0.2 s)


def test_a_real_slide_on_the_fixture_path_is_still_detected():
    """The same drive on ice (mu = 0.15: mu g = 1.5 m/s^2 < the loop's ~2.2 m/s^2), with the
    roll and deviation limits out of the way: the tyres slide."""
    import dataclasses

    from revo_lite import VehicleParams

    icy = dataclasses.replace(VehicleParams(), mu=0.15, alpha_max_deg=60.0, d_max_m=50.0)
    info, _ = drive_fixture_path(make_env("vod", params=icy))
    assert info.get("failure") == "slide", info
