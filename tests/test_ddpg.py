"""Tests of revo_lite.ddpg: the pieces, the update, checkpoints, determinism, learning."""

from __future__ import annotations

import dataclasses
import math
import os
import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch
from ddpg_helpers import TINY, pendulum
from gymnasium.wrappers import TimeLimit
from hypothesis import given, settings
from hypothesis import strategies as st

from revo_lite.core.files import RunFileError
from revo_lite.ddpg import (
    DDPG,
    DDPGConfig,
    GaussianNoise,
    NStepReplayBuffer,
    OUNoise,
    ReplayBuffer,
    critic_target,
    evaluate_returns,
    load_agent,
    make_agent,
    soft_update,
    train,
)
from revo_lite.ddpg.parts import Critic
from revo_lite.ddpg.replay import SeedReplay


# ------------------------------------------------------------------------------ test envs
class TargetEnv(gym.Env):
    """One-step task: obs x ~ U(-1, 1), reward -(a - target(x))^2, then the episode ends.

    The action box [-2, 1] is deliberately asymmetric, so a wrong action scaling shows.
    """

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Box(-2.0, 1.0, (1,), np.float32)

    @staticmethod
    def target(x):
        return 0.5 * x - 0.5  # in [-1, 0], inside the action box

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._x = self.np_random.uniform(-1, 1, size=1).astype(np.float32)
        return self._x.copy(), {}

    def step(self, action):
        reward = -float((action[0] - self.target(self._x[0])) ** 2)
        return self._x.copy(), reward, True, False, {}


class ConstantEnv(gym.Env):
    """Reward 1 every step, constant observation. Ends after 3 steps, by `terminated` or by
    time limit (`truncated`), depending on `terminate`. The observation cannot tell the
    time, so Q is the same number for every step:
      truncation (bootstrap):  Q = 1 + gamma Q                   -> 1 / (1 - gamma)
      termination (1 in 3 transitions terminal): Q = 1 + gamma (2/3) Q -> 1 / (1 - 2 gamma / 3)
    """

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self, terminate: bool) -> None:
        self.terminate = terminate

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self._t += 1
        terminated = self.terminate and self._t == 3
        return np.zeros(1, np.float32), 1.0, terminated, False, {}


def constant_env(terminate: bool) -> gym.Env:
    env = ConstantEnv(terminate)
    return env if terminate else TimeLimit(env, max_episode_steps=3)


def assert_same_history(h1: dict, h2: dict) -> None:
    for key in h1:
        assert h1[key] == h2[key], key  # exact equality of Python floats: bitwise


# ----------------------------------------------------------------------------------- config
def test_paper_preset_is_lillicrap():
    c = DDPGConfig.paper()
    assert c == DDPGConfig()
    assert (c.hidden_sizes, c.critic_action_layer, c.final_layer_init) == ((400, 300), 2, 3e-3)
    assert (c.actor_lr, c.critic_lr, c.critic_weight_decay) == (1e-4, 1e-3, 1e-2)
    assert (c.gamma, c.tau, c.batch_size, c.buffer_size) == (0.99, 1e-3, 64, 1_000_000)
    assert (c.noise, c.ou_theta, c.noise_sigma) == ("ou", 0.15, 0.2)


def test_rl_zoo_preset():
    c = DDPGConfig.rl_zoo_pendulum()
    assert (c.gamma, c.buffer_size, c.warmup_steps, c.noise, c.noise_sigma) == (
        0.98, 200_000, 10_000, "gaussian", 0.1,
    )  # fmt: skip
    assert (c.actor_lr, c.critic_lr, c.hidden_sizes, c.updates_per_step) == (
        1e-3,
        1e-3,
        (400, 300),
        1,
    )
    assert (c.batch_size, c.tau, c.critic_weight_decay) == (256, 0.005, 0.0)


@pytest.mark.parametrize(
    "field, value",
    [("tau", 0.0), ("gamma", 1.5), ("noise", "pink"), ("batch_size", 0), ("hidden_sizes", [64]),
     ("critic_action_layer", 3), ("buffer_size", 10), ("updates_per_step", 0), ("n_step", 0)],
)  # fmt: skip
def test_config_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(DDPGConfig.paper(), **{field: value})


def test_a_saved_config_with_a_field_that_is_gone_is_refused_by_name(tmp_path):
    """eval_every was a DDPGConfig field once (how often train() calls back; now train()'s
    argument): a config or checkpoint that still holds it is an older revo_lite's."""
    saved = {**TINY.to_dict(), "hidden_sizes": [32, 32]}  # as JSON has it
    assert DDPGConfig.from_dict(saved) == TINY
    with pytest.raises(ValueError, match="DDPGConfig has no field eval_every"):
        DDPGConfig.from_dict({**saved, "eval_every": 1000})
    agent = make_agent(TINY, TargetEnv(), seed=0)
    agent.save(tmp_path / "new.pt")
    ckpt = torch.load(tmp_path / "new.pt", weights_only=True)
    ckpt["config"]["eval_every"] = 25  # a checkpoint written while DDPGConfig had the field
    torch.save(ckpt, tmp_path / "old.pt")
    with pytest.raises(ValueError, match="old.pt"):
        load_agent(tmp_path / "old.pt", expect_config=TINY)


def test_config_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        DDPGConfig.quick().tau = 0.1


# --------------------------------------------------------------------------------- networks
def test_critic_returns_one_value_per_transition():
    for layer in (1, 2):
        critic = Critic(5, 2, (16, 8), layer, False, 3e-3, torch.Generator().manual_seed(0))
        q = critic(torch.zeros(7, 5), torch.zeros(7, 2))
        assert q.shape == (7,)  # [B], not [B, 1]


def test_critic_target_formula_and_shape_check():
    r = torch.tensor([1.0, 2.0, 3.0])
    terminated = torch.tensor([0.0, 1.0, 0.0])
    next_q = torch.tensor([10.0, 10.0, -4.0])
    y = critic_target(r, terminated, next_q, gamma=0.5)
    assert torch.equal(y, torch.tensor([6.0, 2.0, 1.0]))  # terminal: y = r, no bootstrap
    with pytest.raises(ValueError, match="shape"):
        critic_target(r, terminated, next_q[:, None], gamma=0.5)  # [B] + [B, 1] -> [B, B]


def test_paper_initialisation_and_action_at_second_layer():
    agent = DDPG(3, -np.ones(1), np.ones(1), DDPGConfig.paper(), seed=0)
    first_joint = agent.critic.joint_net[0]
    assert first_joint.in_features == 400 + 1  # action joins the 2nd hidden layer
    hidden = agent.actor.net[2]  # Linear(400, 300)
    bound = 1 / math.sqrt(400)
    assert hidden.weight.abs().max() <= bound and hidden.weight.abs().max() > 0.99 * bound
    for out in (agent.actor.net[-2], agent.critic.joint_net[-1]):
        assert out.weight.abs().max() <= 3e-3 and out.bias.abs().max() <= 3e-3


def test_soft_update_arithmetic():
    gen = torch.Generator().manual_seed(0)
    net, target = (torch.nn.Linear(4, 3) for _ in range(2))
    for p in (*net.parameters(), *target.parameters()):
        torch.nn.init.uniform_(p, -1, 1, generator=gen)
    old = [p.clone() for p in target.parameters()]
    soft_update(target, net, tau=0.3)
    for p_new, p_old, p in zip(target.parameters(), old, net.parameters(), strict=True):
        torch.testing.assert_close(p_new, 0.3 * p + 0.7 * p_old, rtol=0, atol=1e-6)
    soft_update(target, net, tau=1.0)  # tau = 1 copies
    for p_t, p in zip(target.parameters(), net.parameters(), strict=True):
        assert torch.equal(p_t, p)


def test_targets_track_the_online_networks_during_updates():
    agent = DDPG(3, -np.ones(1), np.ones(1), TINY, seed=0)
    rng = np.random.default_rng(0)
    for _ in range(100):
        obs, act, next_obs = rng.normal(size=3), rng.uniform(-1, 1, 1), rng.normal(size=3)
        agent.buffer.add(obs, act, rng.normal(), next_obs, False)
    nets = [(agent.critic_targ, agent.critic), (agent.actor_targ, agent.actor)]
    before = [[p.clone() for p in targ.parameters()] for targ, _ in nets]
    agent.update()
    for (targ, net), old in zip(nets, before, strict=True):
        for p_t, p, b in zip(targ.parameters(), net.parameters(), old, strict=True):
            assert not torch.equal(p_t, b)  # the target moved ...
            torch.testing.assert_close(p_t, TINY.tau * p + (1 - TINY.tau) * b, rtol=0, atol=1e-6)


def test_update_tracks_every_target_bitwise_as_soft_update_also_after_load(tmp_path):
    """DDPG.update keeps its (target, online) tensor pairs from construction. They must stay
    the live tensors (also of an agent loaded from a checkpoint) and give bitwise what the
    per-tensor formula theta' <- theta' (1 - tau) + tau theta gives, for the TD3 twin and
    the averaged actor too."""
    cfg = dataclasses.replace(TINY, twin_critics=True, policy_average_tau=0.05)
    agent = make_agent(cfg, seed=0, obs_dim=3, action_low=-np.ones(1), action_high=np.ones(1))
    rng = np.random.default_rng(0)
    for _ in range(100):
        obs, act, next_obs = rng.normal(size=3), rng.uniform(-1, 1, 1), rng.normal(size=3)
        agent.buffer.add(obs, act, rng.normal(), next_obs, False)
    agent.update()
    agent.save(tmp_path / "agent.pt")
    pairs = {
        "critic_targ": ("critic", cfg.tau),
        "critic2_targ": ("critic2", cfg.tau),
        "actor_targ": ("actor", cfg.tau),
        "actor_avg": ("actor", cfg.policy_average_tau),
    }
    for a in (agent, load_agent(tmp_path / "agent.pt")):
        before = {t: [p.clone() for p in getattr(a, t).parameters()] for t in pairs}
        a.update()
        for target, (online, tau) in pairs.items():
            online_params = getattr(a, online).parameters()
            params = zip(getattr(a, target).parameters(), online_params, strict=True)
            for p_t, (p_new, p) in zip(before[target], params, strict=True):
                assert torch.equal(p_new, p_t.mul_(1.0 - tau).add_(p, alpha=tau)), target


# ---------------------------------------------------------------------------- replay buffer
def test_buffer_wraps_around_and_samples_stored_rows():
    buf = ReplayBuffer(obs_dim=2, act_dim=1, capacity=5)
    for i in range(12):
        buf.add([i, -i], [i / 100], float(i), [i + 1, 0], i % 2 == 0)
    assert (len(buf), buf.ptr) == (5, 2)
    assert buf.obs[:, 0].tolist() == [10, 11, 7, 8, 9]  # 10, 11 overwrote the oldest
    b = buf.sample(50_000, np.random.default_rng(0))
    i = b.obs[:, 0]
    assert set(i.tolist()) == {7, 8, 9, 10, 11}
    # rows stay aligned: every field comes from the same transition
    np.testing.assert_array_equal(b.reward, i)
    np.testing.assert_array_equal(b.next_obs[:, 0], i + 1)
    np.testing.assert_array_equal(b.terminated, (i % 2 == 0).astype(np.float32))
    # uniform: each count ~ Binomial(50000, 1/5), std 89; 5 std = 450
    counts = np.bincount(i.astype(int))[7:]
    assert np.all(np.abs(counts - 10_000) < 450), counts


def n_step_reference(transitions, start, n, gamma):
    """The n-step return of transitions[start] by walking the list: (R, s', terminated, g^m)."""
    ret, discount = 0.0, 1.0
    for k in range(n):
        obs, reward, next_obs, terminated, truncated = transitions[start + k]
        ret += discount * reward
        discount *= gamma
        if terminated or truncated or start + k + 1 == len(transitions):
            break
    return ret, next_obs, terminated, discount


@settings(max_examples=60, deadline=None)
@given(
    capacity=st.integers(1, 12),
    ends=st.lists(st.sampled_from(["", "terminated", "truncated"]), min_size=1, max_size=30),
    n_step=st.integers(1, 5),
)
def test_n_step_returns_stop_at_episode_ends_and_at_the_newest_transition(capacity, ends, n_step):
    """Every sampled row equals the return computed by walking the transitions in order."""
    gamma = 0.9
    buf, transitions = NStepReplayBuffer(1, 1, capacity, n_step, gamma), []
    for i, end in enumerate(ends):
        t = (float(i), float(i % 7) - 3.0, float(i) + 0.5, end == "terminated", end == "truncated")
        buf.add([t[0]], [0.0], t[1], [t[2]], t[3], t[4])
        transitions.append(t)
    b = buf.sample(200, np.random.default_rng(0))
    oldest = len(transitions) - len(buf)
    for obs, ret, next_obs, terminated, discount in zip(
        b.obs[:, 0], b.reward, b.next_obs[:, 0], b.terminated, b.discount, strict=True
    ):
        assert obs >= oldest  # only stored transitions are drawn
        want = n_step_reference(transitions, int(obs), n_step, gamma)
        assert ret == pytest.approx(want[0], rel=1e-6, abs=1e-6)
        assert (next_obs, bool(terminated)) == (want[1], want[2])
        assert discount == pytest.approx(want[3], rel=1e-6)


def test_the_paper_buffer_draws_uniform_one_step_rows_as_the_n_step_buffer_does_for_n_1():
    buf, one = ReplayBuffer(1, 1, 10), NStepReplayBuffer(1, 1, 10, n_step=1, gamma=0.9)
    for i in range(10):
        for b in (buf, one):
            b.add([i], [0.0], float(i), [i + 1], i == 4, i == 7)
    b = buf.sample(32, np.random.default_rng(3))
    assert b.discount is None  # the target then uses gamma itself, as plain DDPG
    np.testing.assert_array_equal(b.obs[:, 0], np.random.default_rng(3).integers(0, 10, 32))
    b1 = one.sample(32, np.random.default_rng(3))
    for k in ("obs", "act", "reward", "next_obs", "terminated"):
        np.testing.assert_array_equal(getattr(b, k), getattr(b1, k))
    np.testing.assert_array_equal(b1.discount, np.full(32, 0.9, np.float32))


def test_one_seed_samples_its_own_buffer_and_k_seeds_sample_theirs_in_one_block(monkeypatch):
    """[11] of the single-seed DDPG is the uniform buffer's own `sample` (what lesson 03's
    table points a student to); an agent of K seeds draws from one block (`SeedReplay`)."""
    high = np.ones(1)

    def agent(seeds):
        return make_agent(TINY, seed=seeds, obs_dim=3, action_low=-high, action_high=high)

    one, three = agent(0), agent((0, 1, 2))
    assert one.replay is None and isinstance(three.replay, SeedReplay)
    assert three.replay.buffers == [m.buffer for m in three.members]
    # The K buffers keep their transitions in the block's rows, not in arrays of their own.
    assert all(np.shares_memory(m.buffer.obs, three.replay.obs) for m in three.members)
    for member in (*one.members, *three.members):
        member.buffer.add(np.ones(3), np.zeros(1), 1.0, np.ones(3), False)
    calls = []

    def spy(owner):  # owner.sample, noting that it ran
        real = owner.sample

        def sample(*args):
            calls.append(owner.__name__)
            return real(*args)

        return sample

    for owner in (ReplayBuffer, SeedReplay):  # which sample [11] runs
        monkeypatch.setattr(owner, "sample", spy(owner))
    one.sample()
    assert calls == ["ReplayBuffer"]
    three.sample()
    assert calls == ["ReplayBuffer", "SeedReplay"]  # one gather, no buffer's own sample


@settings(max_examples=40, deadline=None)
@given(
    fills=st.lists(st.integers(1, 40), min_size=1, max_size=4),
    n_step=st.integers(1, 4),
    plain=st.booleans(),
)
def test_k_buffers_in_one_block_draw_bitwise_what_each_draws_alone(fills, n_step, plain):
    """SeedReplay's minibatches of K buffers (filled to different sizes, wrapped around or
    not, episodes ending anywhere) are each buffer's own `sample` with the same generator,
    bitwise; and the buffers it holds keep adding and sampling as before."""

    def buffer():
        if plain:
            return ReplayBuffer(2, 1, 12)
        return NStepReplayBuffer(2, 1, 12, n_step, 0.9)

    def fill(buffers, seed):
        rng = np.random.default_rng(seed)
        for b, n in zip(buffers, fills, strict=True):
            for _ in range(n):
                b.add(rng.normal(size=2), rng.uniform(-1, 1, 1), rng.normal(), rng.normal(size=2),
                      rng.random() < 0.1, rng.random() < 0.1)  # fmt: skip

    alone, held = [buffer() for _ in fills], [buffer() for _ in fills]
    replay = SeedReplay(held)
    fill(alone, 7)
    fill(held, 7)
    together = replay.sample(16, [np.random.default_rng(k) for k in range(len(fills))])
    for k, b in enumerate(alone):
        own = b.sample(16, np.random.default_rng(k))
        for name, got in together._asdict().items():
            want = getattr(own, name)
            assert (got is None) == (want is None), name
            if want is not None:
                assert got[k].dtype == want.dtype and np.array_equal(got[k], want), name
        assert np.array_equal(held[k].sample(5, np.random.default_rng(1)).obs,
                              b.sample(5, np.random.default_rng(1)).obs)  # fmt: skip
    with pytest.raises(ValueError, match="empty"):
        SeedReplay([buffer(), buffer()]).sample(4, [np.random.default_rng(0)] * 2)


def test_k_buffers_in_one_block_stay_one_block_through_pickle():
    """An unpickled SeedReplay samples what its buffers add afterwards (pickle copies the
    buffers' rows, not the block they are views of: it is built again)."""
    buffers = [NStepReplayBuffer(1, 1, 8, 2, 0.9) for _ in range(2)]
    replay = SeedReplay(buffers)
    for b in buffers:
        b.add([1.0], [0.0], 1.0, [2.0], False)
    copy = pickle.loads(pickle.dumps(replay))
    for b in copy.buffers:
        b.add([5.0], [0.0], 5.0, [6.0], False)
    batch = copy.sample(64, [np.random.default_rng(0), np.random.default_rng(1)])
    assert set(batch.obs[..., 0].ravel().tolist()) == {1.0, 5.0}
    assert len(buffers[0]) == 1  # the original is untouched


@settings(max_examples=60, deadline=None)
@given(capacity=st.integers(1, 20), n=st.integers(1, 60))
def test_buffer_keeps_exactly_the_last_capacity_transitions(capacity, n):
    buf = ReplayBuffer(1, 1, capacity)
    for i in range(n):
        buf.add([i], [0.0], float(i), [i], False)
    assert len(buf) == min(n, capacity)
    assert sorted(buf.reward[: len(buf)].tolist()) == list(range(max(0, n - capacity), n))


# ------------------------------------------------------------------------------------ noise
def test_ou_noise_stationary_statistics():
    """Discretised OU, dt = 1: x' = (1 - theta) x + sigma eps, an AR(1) with phi = 1 - theta.

    Stationary std = sigma / sqrt(theta (2 - theta)) = 0.3797 (theta 0.15, sigma 0.2), lag-1
    autocorrelation = phi = 0.85. n = 40000 independent coordinates (one sample each after a
    burn-in of 300 steps, phi^300 ~ 1e-21) give i.i.d. draws: the std estimate has standard
    error std / sqrt(2n) = 0.0013, the correlation (1 - phi^2) / sqrt(n) = 0.0014. We allow 4
    standard errors. The continuous-time std sigma / sqrt(2 theta) = 0.3651 is 11 SE away.
    """
    n, theta, sigma = 40_000, 0.15, 0.2
    noise = OUNoise(n, np.random.default_rng(0), theta=theta, sigma=sigma, dt=1.0)
    assert np.all(noise.x == 0)  # starts at mu
    for _ in range(300):
        x = noise.sample()
    x_next = noise.sample()
    std = sigma / math.sqrt(theta * (2 - theta))
    assert noise.stationary_std() == pytest.approx(std)
    assert abs(x.std() - std) < 4 * std / math.sqrt(2 * n)
    assert abs(x.std() - sigma / math.sqrt(2 * theta)) > 8 * std / math.sqrt(2 * n)
    phi = 1 - theta
    assert abs(np.corrcoef(x, x_next)[0, 1] - phi) < 4 * (1 - phi**2) / math.sqrt(n)


def test_gaussian_noise_statistics():
    n, sigma = 100_000, 0.1
    x = GaussianNoise(n, np.random.default_rng(0), sigma).sample()
    assert abs(x.std() - sigma) < 4 * sigma / math.sqrt(2 * n)
    assert abs(x.mean()) < 4 * sigma / math.sqrt(n)


# ---------------------------------------------------------------------------------- actions
@pytest.mark.parametrize("noise", ["ou", "gaussian"])
def test_actions_always_inside_the_action_box(noise):
    low, high = np.array([-1.0, 0.0, 5.0], np.float32), np.array([3.0, 0.5, 6.0], np.float32)
    cfg = dataclasses.replace(TINY, noise=noise, noise_sigma=5.0)  # noise far beyond the box
    agent = DDPG(4, low, high, cfg, seed=0)
    obs = np.random.default_rng(0).normal(scale=100, size=(500, 4)).astype(np.float32)
    singles = np.stack([agent.act(o, explore=True) for o in obs])
    assert singles.shape == (500, 3) and singles.dtype == np.float32
    assert np.all((singles >= low) & (singles <= high))
    assert np.any(singles == low) and np.any(singles == high)  # the noise does reach the bounds
    batch = agent.act(obs, explore=False)
    assert batch.shape == (500, 3) and np.all((batch >= low) & (batch <= high))
    np.testing.assert_array_equal(batch[0], agent.act(obs[0], explore=False))
    u = np.random.default_rng(1).uniform(-1, 1, (100, 3))
    np.testing.assert_allclose(agent.env_to_unit(agent.unit_to_env(u)), u, atol=1e-6)


def test_warmup_actions_random_or_prior_and_clipped():
    env = TargetEnv()
    agent = make_agent(dataclasses.replace(TINY, warmup_steps=200), env, seed=0)
    train(env, agent, total_updates=0)  # nothing to do: no steps
    assert agent.train_state.env_steps == 0
    train(env, agent, total_updates=1)  # 200 warm-up steps, then one update
    a = agent.unit_to_env(agent.buffer.act[:200])
    assert np.all((a >= -2) & (a <= 1)) and a.std() > 0.5  # uniform over [-2, 1]: std 0.87
    agent2 = make_agent(dataclasses.replace(TINY, warmup_steps=200), env, seed=0)
    train(env, agent2, total_updates=1, warmup_policy=lambda obs: np.array([5.0]))
    np.testing.assert_allclose(agent2.unit_to_env(agent2.buffer.act[:200]), 1.0)  # clipped


# ----------------------------------------------------------------- truncation / termination
def test_buffer_stores_terminated_not_truncated():
    for terminate in (False, True):
        env = constant_env(terminate)
        agent = make_agent(TINY, env, seed=0)
        train(env, agent, total_updates=1)
        done = agent.buffer.terminated[: len(agent.buffer)]
        expected = np.tile([0.0, 0.0, 1.0 if terminate else 0.0], len(done) // 3 + 1)
        np.testing.assert_array_equal(done, expected[: len(done)])


@pytest.mark.parametrize("n_step", [1, 3])
def test_truncation_bootstraps_termination_does_not(n_step):
    """Same rewards, same observations; only the kind of episode end differs (see ConstantEnv).

    Q is measured where the critic has data: the mean over the stored (s, a) pairs. The
    observation cannot tell the time, so with 3-step returns a terminal episode's targets
    are the plain returns (3 + 2 gamma + gamma^2) / 3 = 1.75 on average, not the one-step
    fixed point 2.14; the truncated episode bootstraps to 5.0 either way.
    """
    gamma = 0.8
    cfg = dataclasses.replace(TINY, gamma=gamma, tau=0.05, batch_size=128, n_step=n_step)
    q = {}
    for terminate in (False, True):
        env = constant_env(terminate)
        agent = make_agent(cfg, env, seed=0)
        train(env, agent, total_updates=1500)
        n = len(agent.buffer)
        with torch.no_grad():
            obs, act = (
                torch.from_numpy(agent.buffer.obs[:n]),
                torch.from_numpy(agent.buffer.act[:n]),
            )
            q_data = agent.critic(obs, act)
        q[terminate] = q_data.mean().item()
    assert q[False] == pytest.approx(1 / (1 - gamma), rel=0.05)  # 5.0: bootstraps through
    if n_step == 1:  # 2.14: stops at the end
        assert q[True] == pytest.approx(1 / (1 - 2 * gamma / 3), rel=0.05)
    else:  # 3-step returns reach the end from every step: the Monte Carlo mean, 1.75
        assert q[True] == pytest.approx((3 + 2 * gamma + gamma**2) / 3, rel=0.05)


# ------------------------------------------------------------ checkpoints, resume, determinism
RESUME_CFG = dataclasses.replace(TINY, noise="ou", noise_sigma=0.2, updates_per_step=2)


def test_save_load_round_trip_is_exact(tmp_path):
    env = pendulum()
    agent = make_agent(RESUME_CFG, env, seed=3)
    train(env, agent, total_updates=301)  # odd: stops between the two updates of a step
    path = tmp_path / "agent.pt"
    agent.save(path)
    loaded = load_agent(path)
    assert loaded.config == agent.config and loaded.n_updates == agent.n_updates == 301
    for name in ("actor", "critic", "actor_targ", "critic_targ"):
        sd, sd2 = getattr(agent, name).state_dict(), getattr(loaded, name).state_dict()
        assert all(torch.equal(sd[k], sd2[k]) for k in sd)
    for name in ("actor_opt", "critic_opt"):
        s1 = getattr(agent, name).state_dict()["state"]
        s2 = getattr(loaded, name).state_dict()["state"]
        assert all(torch.equal(s1[i][k], s2[i][k]) for i in s1 for k in s1[i])
    assert loaded.rng.bit_generator.state == agent.rng.bit_generator.state
    np.testing.assert_array_equal(loaded.noise.x, agent.noise.x)
    assert (loaded.buffer.ptr, len(loaded.buffer)) == (agent.buffer.ptr, len(agent.buffer))
    np.testing.assert_array_equal(loaded.buffer.next_obs, agent.buffer.next_obs)
    s1, s2 = agent.train_state, loaded.train_state
    assert (s1.env_steps, s1.pending_updates, s1.episode_seed) == (s2.env_steps, 1, s2.episode_seed)
    np.testing.assert_array_equal(s1.obs, s2.obs)
    np.testing.assert_array_equal(s1.episode_actions, s2.episode_actions)
    assert s1.history() == s2.history()
    assert agent.update() == loaded.update()  # and they continue identically
    obs = np.ones((4, 3), np.float32)
    np.testing.assert_array_equal(agent.act(obs[0], True), loaded.act(obs[0], True))


def test_resume_equals_uninterrupted_run(tmp_path):
    """train(600) == train(301); save; load; train(600) on a fresh env, bitwise.

    301 updates end mid-episode (Pendulum: 200 steps) and between the 2 updates of a step.
    """
    env = pendulum()
    full = make_agent(RESUME_CFG, env, seed=1)
    h_full = train(env, full, total_updates=600)

    first = make_agent(RESUME_CFG, pendulum(), seed=1)
    train(pendulum(), first, total_updates=301)
    assert 0 < len(first.train_state.episode_actions) < 200
    first.save(tmp_path / "half.pt")
    del first
    resumed = load_agent(tmp_path / "half.pt")
    h_resumed = train(pendulum(), resumed, total_updates=600)

    assert len(h_full["critic_loss"]) == 600 and len(h_full["episode_returns"]) >= 1
    assert_same_history(h_full, h_resumed)
    for p, p2 in zip(full.actor_targ.parameters(), resumed.actor_targ.parameters(), strict=True):
        assert torch.equal(p, p2)


def test_same_seed_same_curve_other_seed_other_curve():
    def run(seed):
        env = pendulum()
        agent = make_agent(RESUME_CFG, env, seed=seed)
        return train(env, agent, total_updates=400)

    h0 = run(0)
    assert_same_history(h0, run(0))
    assert h0["critic_loss"] != run(1)["critic_loss"]


def test_save_is_atomic(tmp_path, monkeypatch):
    env = TargetEnv()
    agent = make_agent(TINY, env, seed=0)
    path = tmp_path / "agent.pt"
    agent.save(path)
    before = path.read_bytes()
    train(env, agent, total_updates=10)

    def crash(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", crash)
    with pytest.raises(RunFileError, match="agent.pt.*disk full"):  # names the file
        agent.save(path)
    assert path.read_bytes() == before  # the old checkpoint is untouched
    assert os.listdir(tmp_path) == ["agent.pt"]  # and no temp file is left behind


def test_callback_every_eval_every_updates():
    env = TargetEnv()
    agent = make_agent(TINY, env, seed=0)
    calls = []
    record = lambda a, n: calls.append((a is agent, n, a.n_updates))  # noqa: E731
    train(env, agent, 100, callback=record, eval_every=25)
    assert calls == [(True, n, n) for n in (25, 50, 75, 100)]
    train(env, agent, 103, callback=record)  # by default after every update
    assert calls[4:] == [(True, n, n) for n in (101, 102, 103)]
    with pytest.raises(ValueError, match="eval_every"):
        train(env, agent, 110, callback=record, eval_every=0)


def test_batch_norm_variant_trains_acts_and_round_trips(tmp_path):
    cfg = dataclasses.replace(TINY, batch_norm=True, critic_action_layer=2)
    env = pendulum()
    agent = make_agent(cfg, env, seed=0)
    assert any(isinstance(m, torch.nn.BatchNorm1d) for m in agent.critic.obs_net)
    train(env, agent, total_updates=50)
    assert agent.act(np.zeros(3), explore=False).shape == (1,)
    assert agent.act(np.zeros((5, 3)), explore=False).shape == (5, 1)
    # the targets' running statistics follow the online networks (soft update of buffers)
    bn, bn_t = agent.actor.net[0], agent.actor_targ.net[0]
    assert not torch.equal(bn_t.running_mean, torch.zeros(3))
    assert not torch.equal(bn_t.running_mean, bn.running_mean)
    agent.save(tmp_path / "bn.pt")
    loaded = load_agent(tmp_path / "bn.pt")
    assert torch.equal(loaded.actor_targ.net[0].running_var, bn_t.running_var)
    assert agent.update() == loaded.update()


# --------------------------------------------------------------------------------- learning
def test_learns_a_one_dimensional_target_task():
    """quick() solves a 1-D contextual task within 3000 updates (a random policy: MSE ~1)."""
    env = TargetEnv()
    cfg = dataclasses.replace(DDPGConfig.quick(), warmup_steps=500)
    agent = make_agent(cfg, env, seed=0)
    train(env, agent, total_updates=3000)
    x = np.linspace(-1, 1, 101, dtype=np.float32)[:, None]
    mse = np.mean((agent.act(x, explore=False) - TargetEnv.target(x)) ** 2)
    assert mse < 0.005, mse
    assert np.mean(evaluate_returns(env, agent, n_episodes=50)) > -0.005


@pytest.mark.slow
def test_pendulum_rl_zoo_anchor():
    """RL Zoo's DDPG reaches about -150 on Pendulum-v1 after 20k steps; we need >= -200."""
    cfg = DDPGConfig.rl_zoo_pendulum()
    scores = []
    for seed in range(3):
        env = pendulum()
        agent = make_agent(cfg, env, seed=seed)
        train(env, agent, total_updates=(20_000 - cfg.warmup_steps) * cfg.updates_per_step)
        scores.append(np.mean(evaluate_returns(pendulum(), agent, n_episodes=10, seed=10_000)))
    assert np.median(scores) >= -200, scores


def test_train_flushes_denormals_only_while_it_runs():
    """Denormals are flushed inside train() (they made paper-preset updates 12x slower) and
    IEEE subnormals are back afterwards, since the setting is process-wide."""
    tiny = torch.tensor([1e-40], dtype=torch.float32)  # a float32 subnormal
    seen = []
    cfg = dataclasses.replace(DDPGConfig.quick(), warmup_steps=64)
    env = gym.make("Pendulum-v1")
    agent = make_agent(cfg, env, seed=0)
    record = lambda a, n: seen.append(float((tiny * 1.0)[0]))  # noqa: E731
    train(env, agent, 10, callback=record, eval_every=10)
    assert seen == [0.0]  # flushed inside
    assert float((tiny * 1.0)[0]) > 0.0  # representable again after train()
