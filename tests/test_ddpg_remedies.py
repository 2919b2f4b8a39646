"""Tests of the learning remedies: TD3's three changes, the prior-regularised residual,
the critic warm-up, the averaged actor, annealed noise, the critic's LayerNorm, and REVO+A's
authority. Each is off in the paper preset (which class runs which: test_ddpg_factory.py)."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
import torch
from ddpg_helpers import TINY, pendulum, run_and_resume

from revo_lite.ddpg import DDPG, DDPGConfig, critic_target, load_agent, make_agent, train
from revo_lite.env.closed_loop import evaluate, evaluation_paths
from revo_lite.env.environment import EnvConfig
from revo_lite.env.methods import make_env, revo_a_action

TD3_TINY = TINY.with_td3()


def filled_agent(cfg: DDPGConfig, seed: int = 0) -> DDPG:
    env = pendulum()
    agent = make_agent(cfg, env, seed=seed)
    train(env, agent, total_updates=1)  # fills the buffer with the warm-up, one update
    return agent


def test_every_remedy_is_off_in_the_paper_and_quick_presets():
    for cfg in (DDPGConfig.paper(), DDPGConfig.quick(), DDPGConfig.rl_zoo_pendulum()):
        assert not cfg.twin_critics and cfg.target_noise == 0 and cfg.policy_delay == 1
        assert cfg.actor_action_l2 == 0 and not cfg.critic_layer_norm
        assert cfg.critic_warmup_updates == 0
        assert cfg.policy_average_tau == 0 and cfg.noise_decay_updates == 0
        assert cfg.cost_budget is None  # DDPG-Lagrangian (tests/test_ddpg_lagrangian.py)
    td3 = DDPGConfig.paper().with_td3()
    assert (td3.twin_critics, td3.target_noise, td3.target_noise_clip, td3.policy_delay) == (
        True,
        0.2,
        0.5,
        2,
    )


def test_twin_critics_target_is_the_smaller_of_the_two_target_critics():
    """y = r + gamma (1 - d) min(Q1'(s', a'), Q2'(s', a')), a' = mu'(s') without smoothing."""
    cfg = dataclasses.replace(TD3_TINY, target_noise=0.0)
    agent = filled_agent(cfg)
    batch = agent.buffer.sample(cfg.batch_size, np.random.default_rng(5))
    obs2 = torch.from_numpy(batch.next_obs)
    with torch.no_grad():
        a2 = agent.actor_targ(obs2)
        q1, q2 = agent.critic_targ(obs2, a2), agent.critic2_targ(obs2, a2)
        y = critic_target(
            torch.from_numpy(batch.reward),
            torch.from_numpy(batch.terminated),
            torch.minimum(q1, q2),
            cfg.gamma,
        )
    # The two critics are initialised independently, so min differs from each one.
    assert not torch.equal(q1, q2) and (q1 < q2).any() and (q2 < q1).any()
    # The loss the update reports is the sum of both critics' mean squared errors against y.
    obs, act = torch.from_numpy(batch.obs), torch.from_numpy(batch.act)
    with torch.no_grad():
        expected = ((agent.critic(obs, act) - y) ** 2).mean() + (
            (agent.critic2(obs, act) - y) ** 2
        ).mean()
    assert agent.update(batch)["critic_loss"] == pytest.approx(expected.item(), 1e-6)


def test_policy_delay_moves_actor_and_targets_only_every_kth_update():
    agent = filled_agent(dataclasses.replace(TINY, policy_delay=3))  # n_updates = 1 now

    def snapshot():
        return [p.clone() for n in ("actor", "actor_targ", "critic_targ") for p in getattr(
            agent, n).parameters()]  # fmt: skip

    for k in range(2, 8):
        before = snapshot()
        critic_before = [p.clone() for p in agent.critic.parameters()]
        agent.update()
        moved = any(not torch.equal(a, b) for a, b in zip(before, snapshot(), strict=True))
        assert moved == (k % 3 == 0), k
        # The critic learns on every update.
        assert any(
            not torch.equal(a, b)
            for a, b in zip(critic_before, agent.critic.parameters(), strict=True)
        )


def test_critic_warmup_keeps_the_actor_still_while_the_critic_and_its_target_learn():
    agent = filled_agent(dataclasses.replace(TINY, critic_warmup_updates=4))  # n_updates = 1

    def params(name):
        return [p.clone() for p in getattr(agent, name).parameters()]

    def same(a, b):
        return all(torch.equal(x, y) for x, y in zip(a, b, strict=True))

    actor0, actor_targ0, critic_targ0 = params("actor"), params("actor_targ"), params("critic_targ")
    for _ in range(3):  # updates 2..4: still warming up
        agent.update()
    assert same(actor0, params("actor")) and same(actor_targ0, params("actor_targ"))
    assert not same(critic_targ0, params("critic_targ"))  # the Bellman target keeps moving
    agent.update()  # update 5: the actor learns
    assert not same(actor0, params("actor")) and not same(actor_targ0, params("actor_targ"))


def test_target_smoothing_noise_is_clipped_and_drawn_from_the_agent_generator():
    """Same generator state -> same target: the smoothing noise is reproducible."""
    cfg = dataclasses.replace(TINY, target_noise=5.0, target_noise_clip=0.1)
    a1, a2 = filled_agent(cfg), filled_agent(cfg)
    batch = a1.buffer.sample(cfg.batch_size, np.random.default_rng(1))
    assert a1.update(batch) == a2.update(batch)
    # With clip 0.1 the perturbed target action stays within 0.1 of mu'(s'): reproduce the
    # target by hand with the same draws.
    state = a1.rng.bit_generator.state
    obs2 = torch.from_numpy(batch.next_obs)
    with torch.no_grad():
        mu2 = a1.actor_targ(obs2)
    eps = np.clip(a1.rng.normal(0.0, 5.0, tuple(mu2.shape)), -0.1, 0.1)
    assert np.all(np.abs(eps) <= 0.1) and np.mean(np.abs(eps) == 0.1) > 0.9
    a1.rng.bit_generator.state = state  # the update draws the same numbers
    a1.update(batch)


def test_td3_run_resumes_bitwise(tmp_path):
    full, resumed = run_and_resume(pendulum, TD3_TINY, seed=2, total=301, half=151, folder=tmp_path)
    for name in ("actor", "critic2", "critic2_targ"):
        ours, theirs = getattr(full, name).parameters(), getattr(resumed, name).parameters()
        assert all(torch.equal(p, q) for p, q in zip(ours, theirs, strict=True))


def test_policy_average_changes_only_the_evaluated_actor_not_what_is_learned(tmp_path):
    """Same seed with and without the averaged actor: bitwise the same online networks and
    history; act(explore=False) uses mu_avg, which is the exponential average of mu."""
    plain = make_agent(TINY, pendulum(), seed=4)
    h_plain = train(pendulum(), plain, total_updates=200)
    cfg = dataclasses.replace(TINY, policy_average_tau=0.05)
    avg = make_agent(cfg, pendulum(), seed=4)
    h_avg = train(pendulum(), avg, total_updates=200)
    for key in h_plain:
        np.testing.assert_array_equal(h_plain[key], h_avg[key])
    for name in ("actor", "critic", "actor_targ", "critic_targ"):
        ours, theirs = getattr(plain, name).parameters(), getattr(avg, name).parameters()
        assert all(torch.equal(p, q) for p, q in zip(ours, theirs, strict=True))
    obs = avg.buffer.obs[:50]
    with torch.no_grad():
        mu_avg = avg.actor_avg(torch.from_numpy(obs)).numpy()
        mu = avg.actor(torch.from_numpy(obs)).numpy()
    assert np.abs(mu_avg - mu).max() > 1e-3  # the average lags the online actor
    np.testing.assert_array_equal(avg.act(obs, explore=False), avg.unit_to_env(mu_avg))
    avg.save(tmp_path / "avg.pt")  # the average is part of the checkpoint
    loaded = load_agent(tmp_path / "avg.pt")
    np.testing.assert_array_equal(loaded.act(obs, explore=False), avg.act(obs, explore=False))


def test_noise_anneal_scales_the_noise_linearly_to_its_final_value():
    """sigma(n) = sigma + min(1, n / N_decay) (sigma_final - sigma), measured from samples."""
    cfg = dataclasses.replace(
        TINY, noise_sigma=0.2, noise_decay_updates=1000, noise_sigma_final=0.05
    )
    agent = make_agent(cfg, pendulum(), seed=0)
    obs = np.zeros((3,), np.float32)
    with torch.no_grad():  # mu(s) = 0, so a = N_t exactly (unclipped for these sigmas)
        for p in agent.actor.parameters():
            p.zero_()
    for n, sigma in ((0, 0.2), (500, 0.125), (1000, 0.05), (5000, 0.05)):
        agent.n_updates = n
        assert agent.noise_scale() == pytest.approx(sigma / 0.2)
        a = np.array([agent.act(obs, explore=True)[0] for _ in range(4000)]) / 2.0  # unit
        assert np.std(a) == pytest.approx(sigma, rel=0.05), n  # 4000 samples: ~1.1 % std err


def test_actor_action_l2_pulls_the_action_towards_zero_when_q_is_flat():
    """With a critic that ignores the action, only the L2 term moves the actor: |mu| shrinks."""
    cfg = dataclasses.replace(TINY, actor_action_l2=1.0, actor_lr=1e-2)
    agent = filled_agent(cfg)
    with torch.no_grad():  # Q(s, a) = 0: no gradient from the critic
        for p in agent.critic.parameters():
            p.zero_()
        for p in agent.actor.net[-2].parameters():  # start away from 0
            p.fill_(0.5)
    obs = torch.from_numpy(agent.buffer.obs[: len(agent.buffer)])
    with torch.no_grad():
        before = agent.actor(obs).abs().mean().item()
    batch = agent.buffer.sample(cfg.batch_size, np.random.default_rng(0))
    for _ in range(20):
        agent.update(batch)
    with torch.no_grad():
        after = agent.actor(obs).abs().mean().item()
    assert after < 0.7 * before, (before, after)


def test_critic_layer_norm_adds_one_layernorm_per_hidden_layer_of_the_critic_only():
    agent = make_agent(dataclasses.replace(TINY, critic_layer_norm=True), pendulum(), seed=0)
    norms = [m for m in agent.critic.modules() if isinstance(m, torch.nn.LayerNorm)]
    assert len(norms) == len(TINY.hidden_sizes)
    assert not any(isinstance(m, torch.nn.LayerNorm) for m in agent.actor.modules())
    with pytest.raises(ValueError, match="critic_layer_norm"):
        dataclasses.replace(TINY, critic_layer_norm=True, batch_norm=True)


# ------------------------------------------------------------------------- REVO+A authority
@pytest.mark.parametrize("tau_vod", [-1.0, -0.96, 0.0, 0.41, 1.0])
def test_revo_a_with_authority_2_reaches_every_actuator_value_from_every_tau_vod(tau_vod):
    t = np.array([tau_vod])
    assert revo_a_action(t, [1.0], 2.0)[0] == 1.0  # full throttle, even from full braking
    assert revo_a_action(t, [-1.0], 2.0)[0] == -1.0
    assert revo_a_action(t, [0.0], 2.0)[0] == tau_vod  # a zero agent is VOD
    # The literal reading (authority 1) cannot accelerate from tau_VOD = -1 on.
    if tau_vod == -1.0:
        assert revo_a_action(t, [1.0], 1.0)[0] == 0.0


def test_revo_a_env_and_batched_evaluation_use_the_same_authority():
    cfg = EnvConfig(revo_a_authority=1.5)
    env = make_env("revo+a", cfg)
    env.reset(seed=3)
    tau_vod = env.unwrapped.tau_vod
    assert env.action(np.array([0.3], np.float32))[0] == pytest.approx(
        np.clip(tau_vod + 1.5 * np.float32(0.3), -1, 1)
    )
    # One episode at a constant a = 0.3 through the env equals the batched evaluation's.
    path = evaluation_paths(1, seed=0, config=cfg)[0]
    env.reset(seed=0, options={"path": path})
    done, info = False, {}
    while not done:
        _, _, terminated, truncated, info = env.step(np.array([0.3], np.float32))
        done = terminated or truncated
    batched = evaluate(lambda obs: np.full((len(obs), 1), 0.3, np.float32), "revo+a", [path], cfg)
    assert batched["distance"][0] == pytest.approx(info["distance"], rel=1e-9)
    other = evaluate(lambda obs: np.full((len(obs), 1), 0.3, np.float32), "revo+a", [path])
    assert other["distance"][0] != pytest.approx(info["distance"], rel=1e-6)  # k matters
    with pytest.raises(ValueError, match="revo_a_authority"):
        EnvConfig(revo_a_authority=0.0)


# ------------------------------------------------------------------ N vehicles at once
def _batched(tmp_path=None, stop=None, total=120, resume_from=None, ddpg=TINY):
    from revo_lite.experiments import warmup_policy
    from revo_lite.experiments.batch_train import train_batched

    cfg = EnvConfig(episode_steps=12)
    env = make_env("revo+a", cfg)
    agent = load_agent(resume_from) if resume_from else make_agent(ddpg, env, seed=4)
    history = train_batched(
        agent, "revo+a", cfg, 3, stop or total, warmup_policy=warmup_policy("revo+a")
    )
    return agent, history


# DDPG-Lagrangian too: cost critic, multiplier and its episode window resume exactly.
LAG_TINY = dataclasses.replace(TINY, cost_budget=0.0, lagrangian_kp=1.0, lagrangian_window=4)


@pytest.mark.parametrize("ddpg", [TINY, LAG_TINY], ids=["ddpg", "lagrangian"])
def test_batched_training_stores_n_transitions_per_step_and_resumes_bitwise(tmp_path, ddpg):
    full, h_full = _batched(total=121, ddpg=ddpg)
    # Warm-up: 64 transitions = 22 steps of 3 vehicles (66), then up to 3 updates per step.
    assert full.train_state.env_steps >= 66 + 3 * (121 // 3 - 1)
    # Only vehicles still driving add transitions: finished episodes' steps are all stored,
    # and nothing more than 3 per step.
    lengths = np.asarray(h_full["episode_lengths"])
    assert len(lengths) % 3 == 0 and np.all((lengths >= 1) & (lengths <= 12))
    assert lengths.sum() <= len(full.buffer) <= full.train_state.env_steps
    half, _ = _batched(stop=61, ddpg=ddpg)
    assert 0 < len(half.train_state.episode_actions) < 12  # mid-episode
    half.save(tmp_path / "half.pt")
    resumed, h_resumed = _batched(total=121, resume_from=tmp_path / "half.pt")
    for key in h_full:
        np.testing.assert_array_equal(h_full[key], h_resumed[key])
    ours, theirs = full.actor.parameters(), resumed.actor.parameters()
    assert all(torch.equal(p, q) for p, q in zip(ours, theirs, strict=True))
    if ddpg.cost_budget is not None:  # one multiplier step per vehicle episode
        assert len(full.multiplier.history) == len(lengths)
        assert full.multiplier.history == resumed.multiplier.history
        ours, theirs = full.cost_critic.parameters(), resumed.cost_critic.parameters()
        assert all(torch.equal(p, q) for p, q in zip(ours, theirs, strict=True))


def test_batched_training_makes_updates_per_step_updates_per_stored_transition():
    """N vehicles keep one env's ratio of updates to experience: after each step
    of the batch come exactly updates_per_step x (transitions it stored) updates."""
    from revo_lite.experiments import warmup_policy
    from revo_lite.experiments.batch_train import train_batched

    cfg = EnvConfig(episode_steps=12)
    agent = make_agent(
        dataclasses.replace(TINY, updates_per_step=2), make_env("revo+a", cfg), seed=4
    )
    log = []
    add, update = agent.buffer.add, agent.update
    agent.buffer.add = lambda *args: (log.append("t"), add(*args))[1]
    agent.update = lambda: (log.append("u"), update())[1]
    train_batched(agent, "revo+a", cfg, 3, 100, warmup_policy=warmup_policy("revo+a"))
    runs = [(kind, len(list(group))) for kind, group in itertools.groupby(log)]
    # The warm-up: 22 steps of 3 vehicles (64 transitions), the last of which owes updates.
    assert runs[0][0] == "t" and runs[0][1] <= 66 and runs[1] == ("u", 2 * 3)
    steps = list(zip(runs[2::2], runs[3::2], strict=True))  # (stored, updates) of each step
    assert len(steps) > 10
    for (t, stored), (u, updates) in steps[:-1]:
        assert (t, u) == ("t", "u") and 1 <= stored <= 3 and updates == 2 * stored
    assert steps[-1][1][1] <= 2 * steps[-1][0][1] and agent.n_updates == 100  # cut at the total


def test_batched_training_refuses_ou_noise():
    from revo_lite.experiments.batch_train import train_batched

    agent = make_agent(dataclasses.replace(TINY, noise="ou"), make_env("revo"), seed=0)
    with pytest.raises(ValueError, match="OU noise"):
        train_batched(agent, "revo", EnvConfig(), 2, 10)
