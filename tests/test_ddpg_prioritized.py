"""Tests of prioritised experience replay (Schaul et al. 2016, proportional): the draw follows
P(i) = p_i^alpha / sum p^alpha, the weights are (N P(i))^-beta over their maximum, the
critic's loss is weighted by them, the batch's priorities become |delta| + eps, and a run
resumes bitwise. Off in every preset."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from ddpg_helpers import TINY, pendulum, run_and_resume

from revo_lite.ddpg import (
    DDPG,
    Batch,
    DDPGConfig,
    NStepReplayBuffer,
    agent_class,
    critic_target,
    make_agent,
    train,
)
from revo_lite.ddpg.extensions.prioritized import (
    PRIORITY_EPS,
    PrioritizedDDPG,
    PrioritizedReplayBuffer,
)

PER = dataclasses.replace(TINY, replay_alpha=0.6, replay_beta0=0.4, replay_beta_updates=100)


def buffer_with_priorities(priorities, alpha: float = 0.6) -> PrioritizedReplayBuffer:
    buf = PrioritizedReplayBuffer(2, 1, len(priorities), n_step=1, gamma=0.99, alpha=alpha)
    for i in range(len(priorities)):
        buf.add(np.full(2, i), [0.0], 0.0, np.zeros(2), False)
    buf.priority[:] = priorities
    return buf


def test_prioritised_replay_is_off_in_every_preset_and_has_its_class_when_on():
    for cfg in (DDPGConfig.paper(), DDPGConfig.quick(), DDPGConfig.rl_zoo_pendulum()):
        assert cfg.replay_alpha == 0 and agent_class(cfg) is DDPG
    assert agent_class(PER) is PrioritizedDDPG
    agent = make_agent(dataclasses.replace(PER, n_step=3), pendulum(), seed=0)
    assert type(agent) is PrioritizedDDPG and isinstance(agent.buffer, NStepReplayBuffer)
    assert agent.buffer.n_step == 3


def test_prioritised_replay_refuses_what_it_does_not_weigh_and_bad_settings():
    for fields in ({"twin_critics": True}, {"cost_budget": 0.01}):
        with pytest.raises(ValueError, match="prioritised replay .* no agent here combines"):
            make_agent(dataclasses.replace(PER, **fields), pendulum(), seed=0)
    for fields in ({"replay_alpha": -0.1}, {"replay_beta0": 1.5}, {"replay_beta_updates": 0.5}):
        with pytest.raises(ValueError, match="DDPGConfig.replay_"):
            dataclasses.replace(PER, **fields)


def test_draw_frequencies_follow_priority_to_the_alpha():
    """200k stratified draws over 5 transitions: each frequency within 4 binomial standard
    deviations (~0.004) of p_i^alpha / sum_k p_k^alpha."""
    p = np.array([0.1, 1.0, 2.0, 0.5, 4.0])
    buf, rng, alpha = buffer_with_priorities(p), np.random.default_rng(0), 0.6
    idx = np.concatenate([buf.sample(64, rng).index for _ in range(3125)])
    expected = p**alpha / np.sum(p**alpha)
    freq = np.bincount(idx, minlength=5) / idx.size
    assert np.all(np.abs(freq - expected) < 4 * np.sqrt(expected * (1 - expected) / idx.size))


def test_weights_are_n_p_to_the_minus_beta_over_the_largest_in_the_buffer():
    p = np.array([0.1, 1.0, 2.0, 0.5, 4.0])
    alpha, beta = 0.7, 0.4
    buf = buffer_with_priorities(p, alpha)
    idx = buf.sample(256, np.random.default_rng(1)).index
    w = buf.weights(idx, beta)
    prob = p**alpha / np.sum(p**alpha)
    np.testing.assert_allclose(w, (5 * prob[idx]) ** -beta / (5 * prob.min()) ** -beta, 1e-6)
    assert w.max() <= 1.0 and set(idx) == set(range(5))
    # equal priorities: uniform, and weight 1 for every draw whatever beta
    buf = buffer_with_priorities(np.ones(5), alpha)
    w = buf.weights(buf.sample(64, np.random.default_rng(2)).index, beta)
    np.testing.assert_array_equal(w, np.ones(64, np.float32))


def test_a_new_transition_gets_the_largest_priority_so_far():
    buf = buffer_with_priorities(np.ones(4))
    buf.set_priorities(np.array([0, 1]), np.array([-3.0, 0.5]))
    assert buf.max_priority == pytest.approx(3.0 + PRIORITY_EPS)
    buf.add(np.zeros(2), [0.0], 0.0, np.zeros(2), False)  # overwrites row 0 (ring buffer)
    np.testing.assert_allclose(buf.priority, [3.0 + PRIORITY_EPS, 0.5 + PRIORITY_EPS, 1, 1])


def test_update_weights_the_critic_loss_and_sets_the_batch_priorities_to_the_td_error():
    env = pendulum()
    agent = make_agent(PER, env, seed=3)
    train(env, agent, total_updates=20)
    stacked = agent.sample()  # the draw of [11], with its weights: [K = 1, B, ...]
    batch = Batch(*(None if x is None else x[0] for x in stacked))  # the one seed's
    t = [torch.from_numpy(x) for x in (batch.obs, batch.act, batch.reward, batch.next_obs)]
    with torch.no_grad():  # the update's y and Q before its step, computed here on our own
        y = critic_target(t[2], torch.from_numpy(batch.terminated),
                          agent.critic_targ(t[3], agent.actor_targ(t[3])), PER.gamma)  # fmt: skip
        q = agent.critic(t[0], t[1])
        expected_loss = float(torch.mean(torch.from_numpy(batch.weight) * (y - q) ** 2))
    losses = agent.update(batch)
    assert losses["critic_loss"] == pytest.approx(expected_loss, rel=1e-5)
    last = {i: k for k, i in enumerate(batch.index)}  # a row drawn twice keeps its last error
    rows = np.array(sorted(last))
    td = (y - q).numpy()[[last[i] for i in rows]]
    np.testing.assert_allclose(agent.buffer.priority[rows], np.abs(td) + PRIORITY_EPS, 1e-5)
    assert batch.weight.min() < 1.0  # the draw was not uniform: priorities had spread


def test_beta_rises_linearly_to_one_over_replay_beta_updates():
    agent = PrioritizedDDPG(3, -np.ones(1), np.ones(1), PER, seed=0)
    for n, beta in ((0, 0.4), (50, 0.7), (100, 1.0), (500, 1.0)):
        assert agent.beta(n) == pytest.approx(beta)


def test_prioritised_run_with_n_step_returns_resumes_bitwise(tmp_path):
    cfg = dataclasses.replace(PER, n_step=3)
    full, resumed = run_and_resume(pendulum, cfg, seed=5, total=240, half=120, folder=tmp_path)
    assert isinstance(resumed.buffer, PrioritizedReplayBuffer)
    np.testing.assert_array_equal(full.buffer.priority, resumed.buffer.priority)
    pairs = zip(full.actor.parameters(), resumed.actor.parameters(), strict=True)
    assert all(torch.equal(p, q) for p, q in pairs)
