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
# All code is in `revo_lite/ddpg*.py` — about 900 readable lines, no RL framework.

# %%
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
    critic_target,
    evaluate,
    soft_update,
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
# \epsilon_t$: noise that wanders smoothly rather than jumping every step.

# %%
ou = OUNoise(1, np.random.default_rng(0), theta=0.15, sigma=0.2)
trace = [ou.sample()[0] for _ in range(300)]
gauss = np.random.default_rng(0).normal(0, 0.2, 300)
plt.plot(trace, label="Ornstein-Uhlenbeck (theta 0.15, sigma 0.2)")
plt.plot(gauss, alpha=0.5, label="Gaussian, sigma 0.2")
plt.xlabel("step")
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

# %%
env = gym.make("Pendulum-v1")
agent = DDPG.from_env(env, DDPGConfig.quick(), seed=0)
obs, _ = env.reset(seed=0)
for _ in range(200):
    action = agent.random_action()
    next_obs, r, term, trunc, _ = env.step(action)
    agent.buffer.add(obs, agent.env_to_unit(action), r, next_obs, term)
    obs = next_obs if not (term or trunc) else env.reset()[0]
batch = agent.buffer.sample(64, agent.rng)
s, a, r, s2, d = (torch.as_tensor(x, dtype=torch.float32) for x in batch)
with torch.no_grad():
    y = critic_target(r, d, agent.critic_targ(s2, agent.actor_targ(s2)), agent.config.gamma)
q = agent.critic(s, a)
print("Q shape", tuple(q.shape), "target shape", tuple(y.shape), "(both [B]: no broadcasting)")
critic_loss = ((y - q) ** 2).mean()
actor_loss = -agent.critic(s, agent.actor(s)).mean()
print(f"critic loss {critic_loss.item():.3f}, actor loss {actor_loss.item():.3f}")
before = next(agent.critic_targ.parameters()).detach().clone()
soft_update(agent.critic_targ, agent.critic, tau=0.5)
after = next(agent.critic_targ.parameters())
print(
    "target moved half-way:",
    torch.allclose(after, 0.5 * before + 0.5 * next(agent.critic.parameters())),
)

# %% [markdown]
# ## 4. Training on Pendulum-v1
#
# RL Zoo's reference DDPG settings (10k random warm-up steps, Gaussian noise 0.1, 400/300
# networks) reach a return of about −150 after 20k steps; a random policy scores about
# −1200. Quick mode trains a smaller agent for a few thousand steps only.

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
