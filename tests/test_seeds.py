"""K seeds in one agent (``make_agent(config, env, seed=(s0, s1, ...))``) trained together by
``train_seeds``: seed k gives bitwise what it gives trained alone by ``train``, resumes
bitwise after a kill, and survives pickling.

The env is Pendulum-v1 that fails above 5 rad/s and is truncated after 40 steps, so that
each seed's episodes end at its own times (failures, truncations) and restart on their own,
and n-step returns meet both kinds of episode end.
"""

import dataclasses
import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch
from ddpg_helpers import TINY
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from revo_lite.ddpg import load_agent, load_seeds, make_agent, train, train_seeds

SEEDS = (3, 0, 7)
# The presets' learner options on the tiny networks: 3-step returns, the averaged actor.
PRESET_LIKE = dataclasses.replace(TINY, n_step=3, policy_average_tau=2e-2)


class FailingPendulum(gym.Wrapper):
    """Pendulum-v1 that fails (terminated) above 5 rad/s and is truncated after 40 steps."""

    def __init__(self) -> None:
        super().__init__(gym.make("Pendulum-v1"))
        self.t = 0

    def reset(self, **kwargs):
        self.t = 0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, _, _, info = self.env.step(action)
        self.t += 1
        return obs, reward, bool(abs(obs[2]) > 5.0), self.t >= 40, info


def seed_envs(k: int) -> SyncVectorEnv:
    return SyncVectorEnv([FailingPendulum] * k, autoreset_mode=AutoresetMode.DISABLED)


def assert_same_state(a: dict, b: dict, where: str = "") -> None:
    """Two agents' state dicts (checkpoints) hold the same values, bitwise."""
    assert a.keys() == b.keys(), where
    for key in a:
        x, y = a[key], b[key]
        if isinstance(x, dict):
            assert_same_state(x, y, f"{where}.{key}")
        elif isinstance(x, torch.Tensor):  # NaN (a loss before the first actor step) == NaN
            same = x.shape == y.shape and x.dtype == y.dtype
            if same and x.is_floating_point():
                same = bool(((x == y) | (x.isnan() & y.isnan())).all())
            assert same and (x.is_floating_point() or torch.equal(x, y)), f"{where}.{key}"
        elif isinstance(x, list):
            assert len(x) == len(y), f"{where}.{key}"
            for i, (u, v) in enumerate(zip(x, y, strict=True)):
                if isinstance(u, dict):
                    assert_same_state(u, v, f"{where}.{key}[{i}]")
                else:
                    assert u == v or (u != u and v != v), f"{where}.{key}[{i}]"  # NaN == NaN
        else:
            assert x == y or (x != x and y != y), f"{where}.{key}"


@pytest.mark.parametrize("config", [TINY, PRESET_LIKE], ids=["ddpg", "n_step_and_average"])
def test_seed_k_trained_with_two_others_is_bitwise_seed_k_trained_alone(config):
    """Each seed alone (``train``, one env) and the three together (``train_seeds``, one
    sub-env each, one update for all three): the same histories and checkpoints, bitwise."""
    together = make_agent(config, seed_envs(3), seed=SEEDS)
    histories = train_seeds(seed_envs(3), together, total_updates=400)
    for k, seed in enumerate(SEEDS):
        alone = make_agent(config, FailingPendulum(), seed=seed)
        history = train(FailingPendulum(), alone, total_updates=400)
        for key in history:
            np.testing.assert_array_equal(histories[k][key], history[key], err_msg=key)
        assert len(history["episode_returns"]) > 10  # episodes of their own lengths
        assert_same_state(together.member_state_dict(k), alone.state_dict(), f"seed {seed}")


# Every variant of extensions/ and the normalised networks, on the tiny networks: what each
# adds per seed (TD3's target noise from the seed's generator, DDPG-Lagrangian's multiplier,
# prioritised replay's priorities and weights, batch / layer norm per member) stays its own.
VARIANTS = {
    "td3": TINY.with_td3(),
    "lagrangian": dataclasses.replace(
        TINY, cost_budget=0.0, lagrangian_kp=1.0, lagrangian_window=4
    ),  # fmt: skip
    "prioritized": dataclasses.replace(TINY, replay_alpha=0.6, replay_beta_updates=200),
    "residual": dataclasses.replace(TINY, actor_action_l2=0.1, critic_warmup_updates=50),
    "annealed_noise": dataclasses.replace(TINY, noise_decay_updates=200, noise_sigma_final=0.02),
    "ou_noise": dataclasses.replace(TINY, noise="ou", noise_sigma=0.05),
    "batch_norm": dataclasses.replace(TINY, batch_norm=True),
    "critic_layer_norm": dataclasses.replace(TINY, critic_layer_norm=True),
}


@pytest.mark.parametrize("name", list(VARIANTS))
def test_every_variant_trains_k_seeds_bitwise_as_each_seed_alone(name):
    config = VARIANTS[name]
    together = make_agent(config, seed_envs(2), seed=SEEDS[:2])
    histories = train_seeds(seed_envs(2), together, total_updates=250)
    for k, seed in enumerate(SEEDS[:2]):
        alone = make_agent(config, FailingPendulum(), seed=seed)
        history = train(FailingPendulum(), alone, total_updates=250)
        for key in history:
            np.testing.assert_array_equal(histories[k][key], history[key], err_msg=key)
        assert_same_state(together.member_state_dict(k), alone.state_dict(), f"seed {seed}")


def test_the_seeds_episodes_end_at_their_own_times():
    agent = make_agent(TINY, seed_envs(3), seed=SEEDS)
    histories = train_seeds(seed_envs(3), agent, total_updates=200)
    lengths = [h["episode_lengths"] for h in histories]
    assert len({tuple(x) for x in lengths}) == 3, lengths
    assert any(n < 40 for x in lengths for n in x)  # failures, not only time limits


@pytest.mark.parametrize("half", [130, 151])  # mid-episode, and mid-step (2 updates per step)
def test_a_k_seed_run_resumed_after_a_kill_is_bitwise_the_uninterrupted_one(tmp_path, half):
    """train_seeds(total) against train_seeds(half); every seed's checkpoint saved (what a
    killed run leaves); load_seeds; train_seeds(total) on fresh envs: the same numbers."""
    config = dataclasses.replace(PRESET_LIKE, updates_per_step=2)
    full = make_agent(config, seed_envs(3), seed=SEEDS)
    h_full = train_seeds(seed_envs(3), full, total_updates=300)
    first = make_agent(config, seed_envs(3), seed=SEEDS)
    train_seeds(seed_envs(3), first, total_updates=half)
    for k in range(3):
        first.save(tmp_path / f"seed{k}.pt", member=k)
    resumed = load_seeds([tmp_path / f"seed{k}.pt" for k in range(3)])
    assert resumed.seeds == SEEDS and resumed.n_updates == half
    h_resumed = train_seeds(seed_envs(3), resumed, total_updates=300)
    for k in range(3):
        for key in h_full[k]:
            np.testing.assert_array_equal(h_full[k][key], h_resumed[k][key], err_msg=key)
        assert_same_state(full.member_state_dict(k), resumed.member_state_dict(k))


def test_a_seeds_checkpoint_resumes_alone_as_it_would_have_gone_on_with_the_others(tmp_path):
    """Seed k's file from a K-seed run is a one-seed agent's checkpoint: ``train`` goes on
    from it to the same numbers as the K-seed run."""
    together = make_agent(PRESET_LIKE, seed_envs(3), seed=SEEDS)
    train_seeds(seed_envs(3), together, total_updates=150)
    together.save(tmp_path / "seed1.pt", member=1)
    histories = train_seeds(seed_envs(3), together, total_updates=300)
    alone = load_agent(tmp_path / "seed1.pt")
    assert alone.seed == SEEDS[1]
    history = train(FailingPendulum(), alone, total_updates=300)
    for key in history:
        np.testing.assert_array_equal(histories[1][key], history[key], err_msg=key)


def test_a_pickled_k_seed_agent_trains_on_like_the_original():
    agent = make_agent(PRESET_LIKE, seed_envs(3), seed=SEEDS)
    train_seeds(seed_envs(3), agent, total_updates=120)
    copy = pickle.loads(pickle.dumps(agent))
    a, b = (train_seeds(seed_envs(3), x, total_updates=240) for x in (agent, copy))
    for k in range(3):
        for key in a[k]:
            np.testing.assert_array_equal(a[k][key], b[k][key], err_msg=key)


def test_train_seeds_refuses_envs_that_reset_themselves_or_do_not_fit():
    agent = make_agent(TINY, seed_envs(3), seed=SEEDS)
    with pytest.raises(ValueError, match="autoreset_mode"):
        train_seeds(SyncVectorEnv([FailingPendulum] * 3), agent, total_updates=10)
    with pytest.raises(ValueError, match="3 sub-environments"):
        train_seeds(seed_envs(2), agent, total_updates=10)
    with pytest.raises(ValueError, match="train_seeds"):
        train(FailingPendulum(), agent, total_updates=10)
    with pytest.raises(ValueError, match="differ"):
        make_agent(TINY, seed_envs(2), seed=(1, 1))
