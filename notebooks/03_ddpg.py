# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Lesson 3 — DDPG from scratch
#
# **Learning goals.** After this lesson you can
# 1. name the parts of DDPG (Lillicrap et al. 2015): replay buffer, actor $\mu(s)$,
#    critic $Q(s,a)$, their target copies, exploration noise;
# 2. carry out one update by hand: the critic target, the two losses, the soft update;
# 3. explain why a time-limit truncation still bootstraps but a failure does not;
# 4. train the agent on Pendulum-v1 and read its learning curve.
#
# All code is in `revo_lite/ddpg/` (four files, read in the order of its `__init__`), with
# no RL framework.
#
# ## Algorithm 1 and where each line is
#
# The paper's Algorithm 1 (Lillicrap et al.'s DDPG). The tags [1]-[15] also stand in the
# code, as comments, so `grep -n "\[12\]" revo_lite/ddpg/*.py` finds line 12.
#
# | tag | Algorithm 1 | file: function |
# |---|---|---|
# | [1] | initialise critic $Q(s,a\mid\theta^Q)$ and actor $\mu(s\mid\theta^\mu)$ | `agent.py`: `DDPG.__init__` (networks in `parts.py`: `Actor`, `Critic`) |
# | [2] | targets $Q', \mu'$ with $\theta^{Q'} \leftarrow \theta^Q$, $\theta^{\mu'} \leftarrow \theta^\mu$ | `agent.py`: `DDPG.__init__` |
# | [3] | initialise the replay buffer $R$ | `agent.py`: `DDPG.__init__` (`parts.py`: `ReplayBuffer`) |
# | [4] | for episode = 1..M | `training.py`: `train` (a new episode in `_start_episode`) |
# | [5] | a random process $\mathcal N$ for exploration | `training.py`: `_start_episode` (`parts.py`: `OUNoise`, `GaussianNoise`) |
# | [6] | receive the initial observation $s_1$ | `training.py`: `_start_episode` |
# | [7] | for t = 1..T | `training.py`: `train`, the `while` loop |
# | [8] | $a_t = \mu(s_t\mid\theta^\mu) + \mathcal N_t$ | `training.py`: `select_action`, `agent.py`: `DDPG.act` |
# | [9] | execute $a_t$, observe $r_t$, $s_{t+1}$ | `training.py`: `train` (`env.step`) |
# | [10] | store $(s_t, a_t, r_t, s_{t+1})$ in $R$ | `training.py`: `train` (`ReplayBuffer.add`) |
# | [11] | sample a minibatch of $N$ transitions | `agent.py`: `DDPG.update` (`ReplayBuffer.sample`) |
# | [12] | $y_i = r_i + \gamma Q'(s_{i+1}, \mu'(s_{i+1}))$ | `agent.py`: `DDPG.update_from_batch` (`parts.py`: `critic_target`) |
# | [13] | critic: minimise $L = \frac1N\sum_i (y_i - Q(s_i,a_i))^2$ | `agent.py`: `DDPG.update_from_batch` |
# | [14] | actor: the sampled policy gradient | `agent.py`: `DDPG.update_from_batch` |
# | [15] | targets: $\theta' \leftarrow \tau\theta + (1-\tau)\theta'$ | `agent.py`: `DDPG.update_from_batch` (`parts.py`: `soft_update`) |

# %%
import copy
import os

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np
import torch

from revo_lite.ddpg import (
    DDPG,
    DDPGConfig,
    OUNoise,
    ReplayBuffer,
    evaluate,
    train,
)

QUICK = os.environ.get("REVO_LITE_QUICK", "0") == "1"

# %% [markdown]
# ## 1. The replay buffer
#
# A preallocated ring buffer of transitions $(s, a, r, s', \text{terminated})$. Minibatches
# are sampled uniformly, which breaks the correlation of consecutive steps.

# %%
buf = ReplayBuffer(obs_dim=3, act_dim=1, capacity=5)
for i in range(7):  # 7 > capacity: the two oldest are overwritten
    buf.add(np.full(3, i), np.array([0.1 * i]), float(i), np.full(3, i + 1), False)
print("stored rewards:", sorted(buf.sample(5, np.random.default_rng(0)).reward.tolist()))

# %% [markdown]
# ## 2. Exploration noise
#
# The paper uses an Ornstein–Uhlenbeck process, $x_{t+1} = x_t - \theta x_t + \sigma
# \epsilon_t$: noise that wanders smoothly rather than jumping every step. (This $\theta$
# is the OU's mean-reversion rate, not the network weights $\theta_\mu, \theta_Q$ of
# Algorithm 1.) Its $\sigma$ is the size of each *step*, not of the noise: the process's
# stationary standard deviation is $\sigma / \sqrt{\theta(2 - \theta)}$ = 0.38 for
# $\sigma = 0.2$, twice the Gaussian's below.

# %%
ou = OUNoise(1, np.random.default_rng(0), theta=0.15, sigma=0.2)
trace = [ou.sample()[0] for _ in range(300)]
gauss = np.random.default_rng(0).normal(0, 0.2, 300)
plt.plot(trace, label=f"Ornstein-Uhlenbeck (theta 0.15, sigma 0.2): std {ou.stationary_std():.2f}")
plt.plot(gauss, alpha=0.5, label="Gaussian: std 0.2")
plt.xlabel("step")
plt.ylabel("noise added to the unit action")
plt.legend()
plt.show()

# %% [markdown]
# ## 3. One update by hand
#
# With a minibatch $(s_i, a_i, r_i, s'_i, d_i)$, $d_i$ = terminated:
#
# $$y_i = r_i + \gamma (1 - d_i)\, Q'(s'_i, \mu'(s'_i)),\qquad
# L_Q = \tfrac1N \textstyle\sum_i (y_i - Q(s_i, a_i))^2,\qquad
# L_\mu = -\tfrac1N \sum_i Q(s_i, \mu(s_i))$$
#
# then the targets follow slowly: $\theta' \leftarrow \tau\theta + (1-\tau)\theta'$.
# A *truncated* episode (the 20 s time limit) did not end the task, so its last
# transition keeps $d_i = 0$ and bootstraps.
#
# Below, lines [12]-[15] are written out with plain torch on a copy of the agent: the
# target, the two losses, one Adam step each with the package's settings (learning rates,
# the critic's weight decay, the fused Adam kernel), the soft updates. The package's
# `DDPG.update_from_batch` then runs on the same minibatch, and the two agents' networks
# are compared **bitwise**: the same operations on the same numbers in the same order give
# the same floats, so any difference - an operation order, a missing `zero_grad`, a
# forgotten $(1 - d_i)$ - would show. (A float tolerance would hide a small slip.)

# %%
env = gym.make("Pendulum-v1")
config = DDPGConfig.quick()
# The by-hand version is plain DDPG: none of the package's optional extras are on.
assert not (config.batch_norm or config.twin_critics or config.target_noise > 0)
assert config.policy_delay == 1 and config.critic_warmup_updates == 0
assert config.actor_action_l2 == 0 and config.policy_average_tau == 0
agent = DDPG.from_env(env, config, seed=0)
obs, _ = env.reset(seed=0)
for _ in range(200):
    action = agent.random_action()
    next_obs, r, term, trunc, _ = env.step(action)
    agent.buffer.add(obs, agent.env_to_unit(action), r, next_obs, term)
    obs = next_obs if not (term or trunc) else env.reset()[0]
batch = agent.buffer.sample(64, agent.rng)  # [11]
mine = copy.deepcopy(agent)  # updated by hand; `agent` by the package
s, a, r, s2, d = (torch.from_numpy(x) for x in batch)

# [12] the critic target, no gradient through it
with torch.no_grad():
    y = r + config.gamma * (1.0 - d) * mine.critic_targ(s2, mine.actor_targ(s2))
# [13] one Adam step on the critic loss
critic_opt = torch.optim.Adam(
    mine.critic.parameters(), lr=config.critic_lr, weight_decay=config.critic_weight_decay,
    fused=True,
)  # fmt: skip
q = mine.critic(s, a)
print("Q shape", tuple(q.shape), "target shape", tuple(y.shape), "(both [B]: no broadcasting)")
critic_loss = ((q - y) ** 2).mean()
critic_opt.zero_grad()
critic_loss.backward()
critic_opt.step()
# [14] one Adam step on the actor loss; the critic only passes the gradient through
actor_opt = torch.optim.Adam(mine.actor.parameters(), lr=config.actor_lr, fused=True)
mine.critic.requires_grad_(False)
actor_loss = -mine.critic(s, mine.actor(s)).mean()
actor_opt.zero_grad()
actor_loss.backward()
actor_opt.step()
mine.critic.requires_grad_(True)
# [15] the targets follow: theta' <- tau theta + (1 - tau) theta'
with torch.no_grad():
    for target, learned in ((mine.critic_targ, mine.critic), (mine.actor_targ, mine.actor)):
        for p_targ, p in zip(target.parameters(), learned.parameters(), strict=True):
            p_targ.mul_(1.0 - config.tau).add_(p, alpha=config.tau)

losses = agent.update_from_batch(batch)  # the package, same minibatch
print(f"critic loss {critic_loss.item():.4f} (package {losses['critic_loss']:.4f})")
print(f"actor loss {actor_loss.item():.4f} (package {losses['actor_loss']:.4f})")
for name in ("critic", "actor", "critic_targ", "actor_targ"):
    ours, theirs = getattr(mine, name).parameters(), getattr(agent, name).parameters()
    same = all(torch.equal(p, q) for p, q in zip(ours, theirs, strict=True))
    print(f"{name:12s} bitwise equal after the update: {same}")
    assert same

# %% [markdown]
# ## 4. Training on Pendulum-v1
#
# RL Zoo's reference DDPG settings (10k random warm-up steps, Gaussian noise 0.1, 400/300
# networks) reach a return of about −150 after 20k steps; a random policy scores about
# −1200. Quick mode trains a smaller agent for 2,000 steps only: that is a smoke run
# (the code runs end to end), and its return stays near a random policy's; run the lesson
# without `REVO_LITE_QUICK=1` to see DDPG learn.

# %%
if QUICK:
    config = DDPGConfig.quick()
    import dataclasses

    config = dataclasses.replace(config, warmup_steps=500)
    updates = 1500
else:
    config = DDPGConfig.rl_zoo_pendulum()
    updates = 10_000
agent = DDPG.from_env(env, config, seed=0)
history = train(env, agent, updates, progress=True)
returns = history["episode_returns"]
plt.plot(np.arange(1, len(returns) + 1) * 200, returns, "o-")
plt.axvline(config.warmup_steps, color="k", ls=":", label="end of warm-up")
plt.xlabel("environment steps")
plt.ylabel("episode return")
plt.legend()
plt.show()
scores = evaluate(gym.make("Pendulum-v1"), agent, n_episodes=5)
print(f"deterministic evaluation: {np.mean(scores):.0f} +- {np.std(scores):.0f}")
