"""The native vector environment (`revo_lite.env.vector`): built by gym.make_vec, equal to
the single environment sub-env by sub-env, Gymnasium's vector API in every autoreset mode,
and usable by a CleanRL-style loop and (through `revo_lite.env.sb3`) by Stable-Baselines3.

Gymnasium 1.4 ships no checker for vector environments (`gymnasium.utils.env_checker`
checks single environments only), so the checks below are its single-env checks carried
over (spaces, seeding, determinism, data not reused) plus the strongest one available:
every return of every step equals that of Gymnasium's own `SyncVectorEnv` over the single
environments (`data_equivalence`: structure, dtypes, info masks, values to 1e-5), across
autoresets; and the explicit comparison with single environments is to 1e-9.
"""

import dataclasses
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.utils.passive_env_checker import check_action_space, check_observation_space
from gymnasium.utils.performance import benchmark_vector_step
from gymnasium.vector import AutoresetMode

from revo_lite import EnvConfig, make_env
from revo_lite.env import REVOActionWrapper, REVOFeatureWrapper, VelocityControlVectorEnv
from revo_lite.env.sb3 import SB3Adapter, split_infos, to_sb3

ID = "revo_lite/VelocityControl-v0"
WRAPPERS = {"vod": (), "revo": (), "revo+a": (REVOActionWrapper,), "revo+f": (REVOFeatureWrapper,)}
# Short episodes from a fast start, so that a few dozen steps hold failures (terminated),
# time limits (truncated) and autoresets of each.
SHORT = {"episode_steps": 6, "initial_speed_mps": 24.0}


def native(n, method="revo", mode=AutoresetMode.NEXT_STEP, **kw):
    return gym.make_vec(
        ID, n, vectorization_mode="vector_entry_point", method=method, autoreset_mode=mode, **kw
    )


def sync(n, method="revo", mode=AutoresetMode.NEXT_STEP, **kw):
    return gym.make_vec(
        ID,
        n,
        vectorization_mode="sync",
        wrappers=WRAPPERS[method],
        vector_kwargs={"autoreset_mode": mode},
        **kw,
    )


def actions(rng, n):
    return rng.uniform(-1.0, 1.0, (n, 1)).astype(np.float32)


# ----------------------------------------------------------------------------- building
@pytest.mark.parametrize("method", ["vod", "revo", "revo+a", "revo+f"])
def test_make_vec_builds_the_native_vector_env_for_every_method(method):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # make_vec warns about a missing autoreset mode
        envs = gym.make_vec(ID, num_envs=64, vectorization_mode="vector_entry_point", method=method)
    single = make_env(method)
    assert isinstance(envs, VelocityControlVectorEnv) and envs.num_envs == 64
    assert envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space == gym.vector.utils.batch_space(single.observation_space, 64)
    assert envs.action_space.shape == (64, 1)
    assert envs.spec.id == ID and envs.spec.kwargs["method"] == method
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (64, single.observation_space.shape[0])
    obs, r, term, trunc, _ = envs.step(np.zeros((64, 1), np.float32))
    assert obs.dtype == np.float32 and r.shape == term.shape == trunc.shape == (64,)


def test_make_vec_prefers_the_native_env_and_passes_config_and_overrides():
    envs = gym.make_vec(ID, 2, config=EnvConfig(horizon_points=10), episode_steps=3)
    assert isinstance(envs, VelocityControlVectorEnv)
    assert envs.single_observation_space.shape == (21,)
    envs.reset(seed=0)
    for _ in range(2):
        _, _, _, trunc, _ = envs.step(np.zeros((2, 1)))
    assert not trunc.any() and envs.step(np.zeros((2, 1)))[3].all()  # 3 steps an episode
    assert type(gym.make_vec(ID, 2, vectorization_mode="sync")) is gym.vector.SyncVectorEnv


# ------------------------------------------------------ sub-env i == the single env, seed s + i
@pytest.mark.parametrize(
    ("method", "observe_roll"),
    [("revo", False), ("revo+a", False), ("revo+f", False), ("revo+f", True)],
)
def test_sub_env_i_steps_exactly_like_a_single_env_seeded_s_plus_i(method, observe_roll):
    """The issue's claim, written out: N single environments, env i reset with seed 7 + i
    and reset again (no seed) the step after an episode ends (NEXT_STEP), give sub-env i's
    observations, rewards, flags and info, episode after episode, to 1e-9."""
    n, steps = 3, 24
    rng = np.random.default_rng(1)
    acts = [actions(rng, n) for _ in range(steps)]
    envs = native(n, method, observe_roll=observe_roll, **SHORT)
    got = [envs.reset(seed=7)]
    got += [envs.step(a) for a in acts]
    ends = 0
    for i in range(n):
        env = make_env(method, observe_roll=observe_roll, **SHORT)
        obs, info = env.reset(seed=7 + i)
        expected = [(obs, 0.0, False, False, info)]
        done = False
        for a in acts:
            if done:  # NEXT_STEP: this step resets the sub-env and ignores its action
                obs, info = env.reset()
                expected.append((obs, 0.0, False, False, info))
                done = False
            else:
                expected.append(env.step(a[i]))
                done = expected[-1][2] or expected[-1][3]
                ends += done
        for t, (obs, r, term, trunc, info) in enumerate(expected):
            g_obs, g_info = got[t][0][i], got[t][-1]
            np.testing.assert_allclose(g_obs, obs, rtol=1e-9, atol=1e-12, err_msg=f"step {t}")
            if t > 0:
                _, g_r, g_term, g_trunc, _ = got[t]
                assert (g_term[i], g_trunc[i]) == (term, trunc), f"step {t}"
                assert g_r[i] == pytest.approx(r, rel=1e-9, abs=1e-12)
            for key, value in info.items():
                assert g_info[f"_{key}"][i], (t, key)
                if isinstance(value, str | bool):
                    assert g_info[key][i] == value
                else:
                    assert g_info[key][i] == pytest.approx(value, rel=1e-9, abs=1e-12), (t, key)
            reported = {k for k in g_info if not k.startswith("_") and g_info[f"_{k}"][i]}
            assert reported == set(info), t
    assert ends >= 2 * n  # several episodes per sub-env were compared


@pytest.mark.parametrize("mode", list(AutoresetMode))
@pytest.mark.parametrize("method", ["revo", "revo+a", "revo+f"])
def test_every_return_equals_gymnasiums_sync_vector_env(method, mode):
    """Obs, rewards, flags and the infos (keys, masks, dtypes; final_obs and final_info in
    SAME_STEP) equal SyncVectorEnv's over the single env, through failures, time limits and
    autoresets; DISABLED with reset(options={"reset_mask": done}), as a user must."""
    n = 3
    a, b = native(n, method, mode, **SHORT), sync(n, method, mode, **SHORT)
    assert a.metadata["autoreset_mode"] is b.metadata["autoreset_mode"] is mode
    assert a.single_observation_space == b.single_observation_space
    assert data_equivalence(a.reset(seed=3), b.reset(seed=3))
    rng = np.random.default_rng(0)
    terminated = truncated = 0
    for t in range(20):
        act = actions(rng, n)
        out_a, out_b = a.step(act), b.step(act)
        assert data_equivalence(out_a, out_b), f"step {t}: {out_a} != {out_b}"
        terminated += out_a[2].sum()
        truncated += out_a[3].sum()
        done = out_a[2] | out_a[3]
        if mode is AutoresetMode.DISABLED and done.any():
            options = {"reset_mask": done}
            assert data_equivalence(a.reset(options=dict(options)), b.reset(options=options))
    assert terminated >= 2 and truncated >= 2  # both kinds of end were compared


def test_a_given_path_drives_every_sub_env_on_it_and_path_ends_match_sync():
    straight = np.c_[np.arange(0.0, 40.0), np.zeros(40)]  # ends within 10 steps at 24 m/s
    a, b = native(2, initial_speed_mps=24.0), sync(2, initial_speed_mps=24.0)
    options = {"path": straight}
    assert data_equivalence(a.reset(seed=0, options=options), b.reset(seed=0, options=options))
    assert np.array_equal(a.unwrapped.batch.sim.paths[1].points, straight)
    ended = np.zeros(2, bool)
    for _ in range(12):
        out_a, out_b = a.step(np.ones((2, 1))), b.step(np.ones((2, 1)))
        assert data_equivalence(out_a, out_b)
        if out_a[3].any():
            assert out_a[-1]["path_end"][out_a[3]].all()
        ended |= out_a[3]
    assert ended.all()


# --------------------------------------------------------------- Gymnasium's vector API
def test_passes_gymnasiums_checks_carried_over_to_a_vector_env():
    envs = native(4, "revo+f")
    check_observation_space(envs.single_observation_space)
    check_action_space(envs.single_action_space)
    assert isinstance(envs.metadata["autoreset_mode"], AutoresetMode)
    # reset: seeded determinism, seeds s + i, and different seeds give different paths
    obs1, info1 = envs.reset(seed=11)
    assert envs.np_random_seed == (11, 12, 13, 14)
    obs2, info2 = envs.reset(seed=11)
    assert data_equivalence(obs1, obs2, exact=True) and data_equivalence(info1, info2, exact=True)
    assert not np.array_equal(obs1[0], obs1[1])
    assert envs.observation_space.contains(obs1)
    # step: types, shapes, contained observations, and nothing returned twice
    out1 = envs.step(envs.action_space.sample())
    out2 = envs.step(envs.action_space.sample())
    obs, r, term, trunc, info = out1
    assert envs.observation_space.contains(obs)
    assert r.dtype == np.float64 and term.dtype == trunc.dtype == np.bool_
    assert all(isinstance(v, np.ndarray) and len(v) == 4 for v in info.values())
    arrays = [(x, y) for x, y in zip(out1[:4], out2[:4], strict=True)] + [(obs, obs1)]
    arrays += [(out1[4][k], out2[4][k]) for k in out1[4]]
    assert not any(np.shares_memory(x, y) for x, y in arrays)  # every return is a new array
    # Gymnasium's own vector wrappers and benchmark run on it
    stats = gym.wrappers.vector.RecordEpisodeStatistics(native(2, **SHORT))
    stats.reset(seed=0)
    for _ in range(8):
        stats.step(np.ones((2, 1)))
    assert len(stats.return_queue) >= 2
    assert benchmark_vector_step(native(2), target_duration=0, seed=0) > 0


def test_next_step_autoreset_starts_the_next_episode_with_zero_reward_ignoring_the_action():
    envs = native(2, episode_steps=2)
    first, _ = envs.reset(seed=5)
    envs.step(np.zeros((2, 1)))
    _, _, term, trunc, _ = envs.step(np.zeros((2, 1)))
    assert trunc.all() and not term.any()
    # the action of a sub-env being reset is ignored: even NaN is no error
    obs, r, term, trunc, info = envs.step(np.full((2, 1), np.nan))
    assert np.array_equal(r, [0.0, 0.0]) and not (term | trunc).any()
    single = make_env("revo", episode_steps=2)
    single.reset(seed=5)
    assert np.array_equal(obs[0], single.reset()[0])  # the next path of sub-env 0's generator
    assert np.all(info["speed"] == 0.0) and "avg_speed" not in info
    with pytest.raises(ValueError, match="finite"):
        envs.step(np.array([[0.0], [np.inf]]))


def test_same_step_autoreset_hands_over_the_last_observation_and_info():
    envs = native(2, mode=AutoresetMode.SAME_STEP, episode_steps=2)
    envs.reset(seed=5)
    obs_mid, *_ = envs.step(np.ones((2, 1)))
    obs, r, term, trunc, info = envs.step(np.ones((2, 1)))
    assert trunc.all() and np.all(r > 0)
    assert info["_final_obs"].all() and info["final_obs"][0].shape == obs_mid[0].shape
    assert info["final_obs"][0][0] > obs_mid[0][0]  # still accelerating: the last state
    assert np.all(obs[:, 0] == 0.0)  # the new episodes start at rest
    final = info["final_info"]
    assert np.all(final["avg_speed"] > 0) and final["_path_end"].all()
    assert "avg_speed" not in info and np.all(info["speed"] == 0.0)


def test_disabled_autoreset_refuses_to_step_an_ended_sub_env_until_it_is_reset():
    envs = native(3, mode=AutoresetMode.DISABLED, episode_steps=1)
    envs.reset(seed=0)
    assert envs.step(np.zeros((3, 1)))[3].all()
    with pytest.raises(RuntimeError, match=r"\[0, 1, 2\] have ended"):
        envs.step(np.zeros((3, 1)))
    envs.reset(options={"reset_mask": np.array([True, True, False])})
    with pytest.raises(RuntimeError, match=r"\[2\] have ended"):
        envs.step(np.zeros((3, 1)))


def test_bad_arguments_raise_clear_errors():
    with pytest.raises(ValueError, match="num_envs"):
        VelocityControlVectorEnv(0)
    with pytest.raises(ValueError, match="unknown method"):
        VelocityControlVectorEnv(2, method="ppo")
    with pytest.raises(ValueError, match="unknown EnvConfig fields"):
        VelocityControlVectorEnv(2, episode_lenght=3)
    envs = VelocityControlVectorEnv(2)
    with pytest.raises(RuntimeError, match="reset"):
        envs.step(np.zeros((2, 1)))
    with pytest.raises(RuntimeError, match="first reset"):
        envs.reset(options={"reset_mask": np.array([True, False])})
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="2 values"):
        envs.step(np.zeros((3, 1)))
    with pytest.raises(TypeError, match="reset_mask"):
        envs.reset(options={"reset_mask": [True, False]})
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": np.zeros(2, bool)})
    with pytest.raises(ValueError, match="2 seeds"):
        envs.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="sharper"):  # a 3 m radius: not drivable
        t = np.linspace(0, 3, 40)
        envs.reset(options={"path": np.c_[3 * np.cos(t), 3 * np.sin(t)]})


def test_render_returns_one_frame_per_sub_env():
    envs = native(2, render_mode="rgb_array")
    envs.reset(seed=0)
    envs.step(np.ones((2, 1)))
    frames = envs.render()
    assert len(frames) == 2 and frames[0].shape == make_frame_shape()
    assert not np.array_equal(frames[0], frames[1])  # two paths
    envs.close()


def make_frame_shape():
    env = make_env("revo", render_mode="rgb_array")
    env.reset(seed=0)
    return env.render().shape


# ----------------------------------------------------------------- training loops on it
def test_a_cleanrl_style_ddpg_loop_runs_on_the_vector_env():
    """A CleanRL-style loop (one file, one loop over vector steps) with revo_lite's DDPG
    parts. With NEXT_STEP autoreset the step after a done is no transition (its obs is the
    new episode's first, its reward 0): store only where the last step was not a done.
    Truncations (time limit, path end) bootstrap; only failures are terminal."""
    from revo_lite.ddpg import DDPGConfig, make_agent

    n = 4
    envs = gym.make_vec(ID, num_envs=n, method="revo+a", episode_steps=10)
    cfg = dataclasses.replace(DDPGConfig.quick(), hidden_sizes=(16, 16), batch_size=16)
    agent = make_agent(cfg, envs, seed=0)
    obs, _ = envs.reset(seed=0)
    was_done = np.zeros(n, dtype=bool)
    stored = skipped = updates = 0
    for _ in range(25):
        act = agent.act(obs, explore=True)  # (n, 1): i.i.d. Gaussian noise per sub-env
        next_obs, rewards, terminations, truncations, _ = envs.step(act)
        for i in np.flatnonzero(~was_done):
            agent.buffer.add(obs[i], agent.env_to_unit(act[i]), rewards[i], next_obs[i],
                             terminations[i], truncations[i])  # fmt: skip
            stored += 1
        skipped += was_done.sum()
        obs, was_done = next_obs, terminations | truncations
        if len(agent.buffer) >= cfg.batch_size:
            for _ in range(n * cfg.updates_per_step):  # updates per transition, as with one env
                agent.update()
                updates += 1
    assert stored == len(agent.buffer) == 25 * n - skipped and skipped >= 2 * n  # 2+ episodes
    assert updates > 0 and agent.n_updates == updates


def test_the_sb3_adapter_turns_same_step_returns_into_sb3s_layout():
    envs = VelocityControlVectorEnv(2, autoreset_mode=AutoresetMode.SAME_STEP, episode_steps=2)
    adapter = SB3Adapter(envs)
    assert adapter.seed(4) == [4, 5]
    obs = adapter.reset()
    assert obs.shape == (2, 51) and adapter.reset_infos[1]["speed"] == 0.0
    adapter.step_async(np.ones((2, 1), np.float32))
    _, r, dones, infos = adapter.step_wait()
    assert r.dtype == np.float32 and not dones.any() and isinstance(infos, list)
    assert set(infos[0]) == {"speed", "distance", "roll_deg", "deviation", "tau_vod"}
    adapter.step_async(np.ones((2, 1), np.float32))
    obs, r, dones, infos = adapter.step_wait()
    assert dones.all() and infos[0]["TimeLimit.truncated"] and infos[0]["avg_speed"] > 0
    assert infos[0]["terminal_observation"][0] > 0 and obs[0][0] == 0.0  # reset already
    assert adapter.reset_infos[0]["speed"] == 0.0
    assert adapter.get_attr("num_envs") == [2, 2] and adapter.env_is_wrapped(object) == [False] * 2
    with pytest.raises(ValueError, match="SAME_STEP"):
        SB3Adapter(VelocityControlVectorEnv(2))
    # the conversion itself: a failure is terminal, not a time limit
    infos = {"speed": np.array([1.0, 2.0]), "_speed": np.array([True, True])}
    infos["final_obs"] = np.array([None, np.zeros(3)], dtype=object)
    infos["final_info"] = {"failure": np.array([None, "roll"], dtype=object)}
    infos["final_info"]["_failure"] = np.array([False, True])
    reset_infos = [{}, {}]
    _, dones, out = to_sb3(
        np.zeros(2), np.array([False, True]), np.zeros(2, bool), infos, reset_infos
    )
    assert out[1] == {"failure": "roll", "terminal_observation": infos["final_obs"][1],
                      "TimeLimit.truncated": False}  # fmt: skip
    assert reset_infos[1] == {"speed": 2.0} and split_infos(infos, 2)[0] == {"speed": 1.0}


def test_stable_baselines3_trains_on_the_vector_env():
    """The README's Stable-Baselines3 example, shortened (SB3 is in the dev extra: this test
    runs in `make test`, it is never skipped)."""
    from stable_baselines3 import DDPG
    from stable_baselines3.common.vec_env import VecEnv, VecMonitor

    from revo_lite.env.sb3 import sb3_vec_env

    venv = sb3_vec_env(num_envs=2, method="revo+a", episode_steps=10)
    assert isinstance(venv, VecEnv)
    model = DDPG("MlpPolicy", VecMonitor(venv), learning_starts=20, batch_size=16, seed=0)
    model.learn(total_timesteps=60)
    assert model.num_timesteps >= 60
