# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Lesson 3 — Reinforcement learning and DDPG from scratch
#
# **Prerequisites.** Lessons 1-2 help (the vehicle task), but this lesson stands alone:
# probability (expectations), the chain rule, gradient descent, and a first look at
# PyTorch (tensors, `backward()`, an optimizer). No reinforcement learning yet.
#
# **Learning goals.** After this lesson you can
# 1. state a task as a Markov decision process: states, actions, rewards, discount;
#    define the return and the action-value function $Q^\pi$;
# 2. write the Bellman equation, solve a small task with it (value iteration) and learn
#    the same values from experience (Q-learning);
# 3. derive the critic's target and loss, and the deterministic policy gradient, i.e. why
#    the actor minimises $-Q(s, \mu(s))$;
# 4. name the parts of DDPG (Lillicrap et al. 2015): replay buffer, actor, critic, their
#    target copies, exploration noise, and carry out one full update by hand;
# 5. show with a measurement why a time-limit truncation still bootstraps but a failure
#    does not;
# 6. train the agent on Pendulum-v1 and read its learning curve.
#
# **Exercises** for this lesson: 5 (the critic target, with terminated and truncated) and
# 6 (the soft target update) in [`exercises/exercises.ipynb`](exercises/exercises.ipynb).
#
# All code is in `revo_lite/ddpg/`, with no RL framework: the paper's DDPG in `agent.py`
# (one `update` in named steps), its parts in `parts.py` and `replay.py`, the loop in
# `training.py`, and `make_agent` (`factory.py`), which builds the agent a config asks for.
# The variants the ablations tried (TD3, DDPG-Lagrangian, prioritised replay, ...) are
# subclasses in `extensions/`, which this course does not need. Set `REVO_LITE_QUICK=1` to
# run the lesson in well under a minute.

# %%
import copy
import os

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np
import torch

from revo_lite.core import palette
from revo_lite.ddpg import (
    DDPGConfig,
    OUNoise,
    ReplayBuffer,
    evaluate_returns,
    make_agent,
    train,
)

QUICK = os.environ.get("REVO_LITE_QUICK", "0") == "1"
palette.use()  # the course's colour-blind-safe colours and line styles

# %% [markdown]
# ## 1. Reinforcement learning in one page
#
# **The task as an MDP.** At every step $t$ the agent sees a state $s_t$, chooses an
# action $a_t$, and the environment answers with a reward $r_t = r(s_t, a_t)$ and the next
# state $s_{t+1} \sim P(\cdot \mid s_t, a_t)$. "Markov" means that $s_t$ holds
# everything about the past that matters for the future. The vehicle task of this package,
# after the paper's "Settings" (which name two failures, a roll above 4° and more than 2 m
# off the path; revo_lite also ends an episode when the tyres slide or a wheel lifts off,
# lesson 1 §6):
#
# | | the vehicle task |
# |---|---|
# | state $s$ | speed $v$ and the next 25 path points, 1 m apart, in the vehicle frame (51 numbers) |
# | action $a$ | throttle/brake $\tau \in [-1, 1]$ (steering is pure pursuit, not learned) |
# | reward $r$ | $0.2\,v / v_{max}$ while stable; $-1$ on a failure (roll > 4°, sliding, lift-off, > 2 m off the path); $-0.2$ standing still |
# | episode | 100 steps of 0.2 s on a new random path; a failure *terminates* it, the 20 s limit *truncates* it |

# %% [markdown]
# **Return and value.** The agent wants a large *return*, the discounted sum of rewards
# $G_t = r_t + \gamma r_{t+1} + \gamma^2 r_{t+2} + \dots$, with the discount
# $\gamma \in [0, 1)$ (0.99 in Lillicrap et al.'s settings, which the paper adopts: rewards
# about $1/(1-\gamma) = 100$ steps ahead still count). A deterministic policy $\mu$ maps states to actions. Its *action value*
#
# $$Q^\mu(s, a) = \mathbb E\,[\,G_t \mid s_t = s,\ a_t = a,\ \text{then } \mu\,]$$
#
# is the return expected from taking $a$ in $s$ and following $\mu$ afterwards.

# %% [markdown]
# **The Bellman equation.** Split off the first reward: the rest of the return is, from
# $s_{t+1}$ on, again a return of $\mu$. So
#
# $$Q^\mu(s, a) = \mathbb E_{s'}\,[\,r(s, a) + \gamma\, Q^\mu(s', \mu(s'))\,],$$
#
# and where $s'$ is terminal (a failure: nothing follows) the second term is 0. The best
# policy takes the best action everywhere, and its values $Q^*$ obey the *Bellman
# optimality equation*
#
# $$Q^*(s, a) = \mathbb E_{s'}\,[\,r(s, a) + \gamma\,(1 - d)\,\max_{a'} Q^*(s', a')\,],$$
#
# with $d = 1$ if $s'$ is terminal, else $d = 0$.
#
# Once $Q^*$ is known, acting is easy: $\mu^*(s) = \arg\max_a Q^*(s, a)$.

# %% [markdown]
# ## 2. A warm-up with a table: braking before a curve
#
# Before any network, a task small enough to solve exactly: a vehicle on a circular road
# of 12 cells, at a speed of 0-3 cells per step. Each step it brakes, holds or accelerates
# by one speed level, then drives. Cells 6-8 are a curve that allows speed 1 at most;
# entering it faster is a failure. The rewards are the vehicle task's: $0.2\,v/v_{max}$
# per step, $-1$ on a failure (which terminates), $-0.2$ standing still. As in lessons
# 1-2, speed is cheap on the straight and the curve must be prepared for: the vehicle can
# lose only one speed level per step.
#
# The 48 states $(x, v)$ times 3 actions fit in a table. Two ways to fill it:
#
# * **Value iteration** knows the model (`step` below) and applies the Bellman optimality
#   equation as an assignment, $Q \leftarrow r + \gamma (1 - d) \max_{a'} Q(s', a')$, to
#   every entry until nothing changes (it is a contraction: each sweep shrinks the error
#   by $\gamma$).
# * **Q-learning** (Watkins 1989) does not know the model: it only sees transitions
#   $(s, a, r, s', d)$, here of random actions in random states, and moves one entry a
#   step $\alpha$ towards its target: $Q(s, a) \leftarrow Q(s, a) + \alpha\,(y - Q(s, a))$
#   with $y = r + \gamma (1 - d) \max_{a'} Q(s', a')$. It learns the values of the best
#   policy from the random one's experience (*off-policy*), which is what lets DDPG learn
#   from a replay buffer of old transitions.

# %%
N_CELLS, V_MAX, CURVE = 12, 3, (6, 7, 8)  # cells 6-8: a curve for speed 1 at most
ACTIONS = (-1, 0, +1)  # brake, hold, accelerate: one speed level per step
gamma_table = 0.9


def step(x, v, a):
    """(reward, next cell, next speed, terminated) of action index `a` in state (x, v)."""
    v_next = min(max(v + ACTIONS[a], 0), V_MAX)
    passed = [(x + k) % N_CELLS for k in range(1, v_next + 1)]  # the cells driven through
    if v_next > 1 and any(cell in CURVE for cell in passed):
        return -1.0, x, v, True  # too fast in the curve: a failure ends the episode
    reward = 0.2 * v_next / V_MAX if v_next > 0 else -0.2
    return reward, (x + v_next) % N_CELLS, v_next, False


model = {(x, v, a): step(x, v, a) for x in range(N_CELLS) for v in range(V_MAX + 1)
         for a in range(3)}  # fmt: skip

# value iteration: Q <- r + gamma (1 - d) max_a' Q(s', a') on every entry, until it settles
Q_vi, sweeps, change = np.zeros((N_CELLS, V_MAX + 1, 3)), 0, np.inf
while change > 1e-10:
    Q_next = np.empty_like(Q_vi)
    for (x, v, a), (r, x2, v2, d) in model.items():
        Q_next[x, v, a] = r + gamma_table * (1 - d) * Q_vi[x2, v2].max()
    change, Q_vi, sweeps = np.abs(Q_next - Q_vi).max(), Q_next, sweeps + 1
print(f"value iteration: {sweeps} sweeps, the last changed Q by {change:.0e}")

# Q-learning: 30,000 transitions of random actions in random states, one entry each
rng_table = np.random.default_rng(0)
Q_ql = np.zeros_like(Q_vi)
pairs = list(model)
for k in rng_table.integers(len(pairs), size=30_000):
    x, v, a = pairs[k]
    r, x2, v2, d = model[x, v, a]  # what the environment answers; Q-learning sees only this
    y = r + gamma_table * (1 - d) * Q_ql[x2, v2].max()
    Q_ql[x, v, a] += 0.5 * (y - Q_ql[x, v, a])
print(f"Q-learning: max |Q_learned - Q_value_iteration| = {np.abs(Q_ql - Q_vi).max():.1e}")
greedy = Q_ql.argmax(axis=-1)  # the learned policy: the best action by the learned values
value_of_greedy = np.take_along_axis(Q_vi, greedy[..., None], axis=-1)[..., 0]
optimal = np.isclose(value_of_greedy, Q_vi.max(axis=-1), atol=1e-6)
print(f"Q-learning's greedy action is optimal in {optimal.sum()} of {optimal.size} states")

print("\nthe optimal policy (- brake, 0 hold, + accelerate; x: too late, every action fails)")
for v in range(V_MAX, -1, -1):
    row = ["x" if Q_vi[x, v].max() == -1.0 else "-0+"[Q_vi[x, v].argmax()] for x in range(N_CELLS)]
    print(f"speed {v}:  " + "  ".join(row))
print("cell:     " + "  ".join(str(x % 10) for x in range(N_CELLS)))
print("          " + "  ".join("c" if x in CURVE else " " for x in range(N_CELLS)) + "  (c: curve)")

# %% [markdown]
# Read the table row by row: at speed 3 the vehicle brakes from cell 1 on, at speed 2
# from cell 4, and enters the curve at speed 1; after the curve it accelerates again (at
# speed 3, "hold" and "accelerate" are the same action).
# Nobody told it where to brake: the $-1$ of a failure travels backwards through the
# $\max$ of the Bellman equation, one step per sweep - lesson 2's backward pass, found from
# rewards. With 48 states a table works. The vehicle's state is 51 real numbers and its
# action a real number: no table, and no $\max_{a'}$ by enumeration. That is what DDPG is
# for.

# %% [markdown]
# ## 3. From Q-learning to DDPG
#
# **The critic.** A network $Q(s, a \mid \theta^Q)$ (weights $\theta^Q$) replaces the table.
# It learns by regression: for stored transitions $(s, a, r, s', d)$ it minimises
# $(Q(s, a \mid \theta^Q) - y)^2$ towards the *target*
#
# $$y = r + \gamma\,(1 - d)\,Q'(s', \mu'(s')),$$
#
# where $Q'$, $\mu'$ are slowly following copies of the networks (the *target networks*:
# a target that moved with every step would chase itself).

# %% [markdown]
# **The actor and the deterministic policy gradient.** With a continuous action the
# $\arg\max_a$ of Q-learning is an optimisation problem at every step. DDPG learns it
# instead: an *actor* network $\mu(s \mid \theta^\mu)$ is trained so that
# $Q(s, \mu(s \mid \theta^\mu))$ is as large as possible, by gradient ascent. By the chain
# rule,
#
# $$\nabla_{\theta^\mu} Q(s, \mu(s \mid \theta^\mu)) = \nabla_a Q(s, a)\big|_{a = \mu(s)}\;
# \nabla_{\theta^\mu} \mu(s \mid \theta^\mu),$$
#
# and averaged over the visited states this is the *deterministic policy gradient*
# (Silver et al. 2014): the critic says in which direction the action should move, the
# actor's Jacobian turns that into a weight change. Minimising the loss
# $L_\mu = -\frac1N \sum_i Q(s_i, \mu(s_i))$ with autograd computes exactly this
# product, which is why the actor's loss is $-Q$.
#
# Because the actor is deterministic, exploration comes from noise added to its action
# while acting, and because the target uses $\mu'(s')$ rather than the action that was
# taken, old transitions from a replay buffer stay usable (off-policy, as Q-learning in
# section 2).

# %% [markdown]
# **Terminated or truncated?** Gymnasium reports two kinds of episode end. *Terminated*:
# the task itself ended (the vehicle rolled over); the value of what follows is 0, so
# $d = 1$. *Truncated*: we stopped watching (the 20 s limit); the vehicle would have
# driven on, and the observation does not even tell the time, so the target must keep
# bootstrapping: $d = 0$. Section 8 measures what goes wrong otherwise.
#
# **Two letters, two meanings each.** In this lesson $\tau$ is DDPG's target-update rate
# ($\theta' \leftarrow \tau\theta + (1 - \tau)\theta'$); the vehicle's throttle/brake, which
# the paper also calls $\tau$, is simply the action $a$ here. And $\theta^Q, \theta^\mu$ are
# network weights, while the Ornstein-Uhlenbeck noise of section 6 has its own rate
# $\theta$.

# %% [markdown]
# ## 4. Algorithm 1 and where each line is
#
# Algorithm 1 of Lillicrap et al. 2015, the DDPG the paper adopts (the paper itself has no
# algorithm listing). The tags [1]-[15] also stand in the
# code, as comments, so `grep -n "\[12\]" revo_lite/ddpg/*.py` finds line 12.
#
# | tag | Algorithm 1 | file: function |
# |---|---|---|
# | [1] | initialise critic $Q(s,a\mid\theta^Q)$ and actor $\mu(s\mid\theta^\mu)$ | `agent.py`: `DDPG.__init__` (networks in `parts.py`: `Actor`, `Critic`) |
# | [2] | targets $Q', \mu'$ with $\theta^{Q'} \leftarrow \theta^Q$, $\theta^{\mu'} \leftarrow \theta^\mu$ | `agent.py`: `DDPG.__init__` |
# | [3] | initialise the replay buffer $R$ | `agent.py`: `DDPG.__init__` (`replay.py`: `ReplayBuffer`) |
# | [4] | for episode = 1..M | `training.py`: `train` (a new episode in `_start_episode`) |
# | [5] | a random process $\mathcal N$ for exploration | `training.py`: `_start_episode` (`parts.py`: `OUNoise`, `GaussianNoise`) |
# | [6] | receive the initial observation $s_1$ | `training.py`: `_start_episode` |
# | [7] | for t = 1..T | `training.py`: `train`, the `while` loop |
# | [8] | $a_t = \mu(s_t\mid\theta^\mu) + \mathcal N_t$ | `training.py`: `select_action`, `agent.py`: `DDPG.act` |
# | [9] | execute $a_t$, observe $r_t$, $s_{t+1}$ | `training.py`: `train` (`env.step`) |
# | [10] | store $(s_t, a_t, r_t, s_{t+1})$ in $R$ | `training.py`: `train` (`ReplayBuffer.add`) |
# | [11] | sample a minibatch of $N$ transitions | `agent.py`: `DDPG.update`, `DDPG.sample` (`replay.py`: `ReplayBuffer.sample`; K seeds at once: `SeedReplay.sample`) |
# | [12] | $y_i = r_i + \gamma Q'(s_{i+1}, \mu'(s_{i+1}))$ | `agent.py`: `DDPG.update` (`DDPG.target_action`, `DDPG.target_q`; `parts.py`: `critic_target`) |
# | [13] | critic: minimise $L = \frac1N\sum_i (y_i - Q(s_i,a_i))^2$ | `agent.py`: `DDPG.update` (`DDPG.compute_loss_q`) |
# | [14] | actor: the sampled policy gradient | `agent.py`: `DDPG.update` (`DDPG.compute_loss_pi`) |
# | [15] | targets: $\theta' \leftarrow \tau\theta + (1-\tau)\theta'$ | `agent.py`: `DDPG.update` (`DDPG.update_targets`; `parts.py`: `polyak_update`) |

# %% [markdown]
# ## 5. The replay buffer
#
# A preallocated ring buffer of transitions $(s, a, r, s', \text{terminated})$. Minibatches
# are sampled uniformly, which breaks the correlation of consecutive steps.

# %%
buf = ReplayBuffer(obs_dim=3, act_dim=1, capacity=5)
for i in range(7):  # 7 > capacity: the two oldest are overwritten
    buf.add(np.full(3, i), np.array([0.1 * i]), float(i), np.full(3, i + 1), False)
print("stored rewards:", sorted(buf.reward[: len(buf)].tolist()))  # 0 and 1 overwritten
# A minibatch draws uniformly *with* replacement: a reward may come twice, another not at all.
print("a minibatch of 5:", sorted(buf.sample(5, np.random.default_rng(0)).reward.tolist()))

# %% [markdown]
# ## 6. Exploration noise
#
# Lillicrap et al. use an Ornstein–Uhlenbeck process (the paper names no noise process; it
# adopts Lillicrap's settings), $x_{t+1} = x_t - \theta x_t + \sigma
# \epsilon_t$: noise that wanders smoothly rather than jumping every step. (This $\theta$
# is the OU's mean-reversion rate, not the network weights $\theta^\mu, \theta^Q$ of
# Algorithm 1.) Its $\sigma$ is the size of each *step*, not of the noise: the process's
# stationary standard deviation is $\sigma / \sqrt{\theta(2 - \theta)}$ = 0.38 for
# $\sigma = 0.2$, twice the Gaussian's below.

# %% mystnb={"image": {"alt": "Two noise traces over 300 steps. The Ornstein-Uhlenbeck noise (solid) wanders slowly, in swings of tens of steps that reach about plus or minus 1.2; the Gaussian noise (dashed) jumps every step and stays mostly within plus or minus 0.4."}}
ou = OUNoise(1, np.random.default_rng(0), theta=0.15, sigma=0.2)
trace = [ou.sample()[0] for _ in range(300)]
gauss = np.random.default_rng(0).normal(0, 0.2, 300)
plt.plot(trace, label=f"Ornstein-Uhlenbeck (theta 0.15, sigma 0.2): std {ou.stationary_std():.2f}")
plt.plot(gauss, alpha=0.5, label="Gaussian: std 0.2")
plt.xlabel("step")
plt.ylabel("noise added to the unit action")
plt.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), frameon=False)  # above the traces
plt.show()

# %% [markdown]
# ## 7. One update by hand
#
# With a minibatch $(s_i, a_i, r_i, s'_i, d_i)$, $d_i$ = terminated:
#
# $$y_i = r_i + \gamma (1 - d_i)\, Q'(s'_i, \mu'(s'_i)),$$
#
# $$L_Q = \tfrac1N \textstyle\sum_i (y_i - Q(s_i, a_i))^2,\qquad
# L_\mu = -\tfrac1N \sum_i Q(s_i, \mu(s_i))$$
#
# then the targets follow slowly: $\theta' \leftarrow \tau\theta + (1-\tau)\theta'$.
# A *truncated* episode (the 20 s time limit) did not end the task, so its last
# transition keeps $d_i = 0$ and bootstraps.
#
# Below, lines [12]-[15] are written out with plain torch on a copy of the agent: the
# target, the two losses, one Adam step each with the package's settings (learning rates,
# the critic's weight decay, the fused Adam kernel), the soft updates. The package's
# `DDPG.update` then runs on the same minibatch, and the two agents' networks
# are compared **bitwise**: the same operations on the same numbers in the same order give
# the same floats, so any slip that changes this one update - an operation order, a wrong
# target, a swapped $\tau$ - shows. (A float tolerance would hide a small slip. Not every
# slip changes one update on Pendulum: homework (a) asks which ones do.)

# %%
env = gym.make("Pendulum-v1")
config = DDPGConfig.quick()
# The by-hand version is plain DDPG: none of the package's optional extras are on.
assert not (config.batch_norm or config.twin_critics or config.target_noise > 0)
assert config.policy_delay == 1 and config.critic_warmup_updates == 0
assert config.actor_action_l2 == 0 and config.policy_average_tau == 0 and config.n_step == 1
agent = make_agent(config, env, seed=0)
obs, _ = env.reset(seed=0)
for _ in range(200):
    action = agent.random_action()
    next_obs, r, term, trunc, _ = env.step(action)
    agent.buffer.add(obs, agent.env_to_unit(action), r, next_obs, term)
    obs = next_obs if not (term or trunc) else env.reset()[0]
batch = agent.buffer.sample(64, agent.rng)  # [11]
mine = copy.deepcopy(agent)  # updated by hand; `agent` by the package
s, a, r, s2, d = (torch.from_numpy(x) for x in batch[:5])  # (s, a, r, s', terminated)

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

losses = agent.update(batch)  # the package, same minibatch
print(f"critic loss {critic_loss.item():.4f} (package {losses['critic_loss']:.4f})")
print(f"actor loss {actor_loss.item():.4f} (package {losses['actor_loss']:.4f})")
for name in ("critic", "actor", "critic_targ", "actor_targ"):
    ours, theirs = getattr(mine, name).parameters(), getattr(agent, name).parameters()
    same = all(torch.equal(p, q) for p, q in zip(ours, theirs, strict=True))
    print(f"{name:12s} bitwise equal after the update: {same}")
    assert same

# %% [markdown]
# ## 8. Truncation is not termination: a measurement
#
# A toy task shows it. The reward is 1 at every step and the observation is always the
# same (like the vehicle's, it cannot tell the time). Episodes last 3 steps, and end in
# one of two ways:
#
# * by a **time limit** (truncated, $d = 0$): the task goes on, so
#   $Q = 1 + \gamma Q$, i.e. $Q = 1 / (1 - \gamma)$ = 5 for $\gamma = 0.8$;
# * by **termination** ($d = 1$ on every third transition): $Q = 1 + \gamma \cdot
#   \tfrac23 Q$ on average, i.e. $Q = 1 / (1 - \tfrac23\gamma)$ = 2.14.
#
# The first case is the vehicle's 20 s limit. Storing it as terminated (a common bug: `done
# = terminated or truncated`) makes the critic learn the second number: it believes the
# world ends at random moments and undervalues everything. We train the package's DDPG on
# both and record the critic's value every 100 updates.

# %% mystnb={"image": {"alt": "The critic's value Q(s, mu(s)) against updates for the two toy tasks. With the time limit stored as a truncation (circles) it climbs from about 3 to the closed form 1 / (1 - gamma) = 5 (dashed line); with the ends stored as terminations (squares) it stays at the closed form 1 / (1 - 2 gamma / 3) = 2.14 (dotted line)."}}
import dataclasses  # noqa: E402

from gymnasium.wrappers import TimeLimit  # noqa: E402


class ConstantTask(gym.Env):
    """Reward 1 per step, a constant observation; terminates after 3 steps if asked to."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self, terminate: bool) -> None:
        self.terminate = terminate

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        return np.zeros(1, np.float32), 1.0, self.terminate and self.t == 3, False, {}


gamma = 0.8
toy = dataclasses.replace(
    DDPGConfig.quick(), hidden_sizes=(32, 32), batch_size=128, warmup_steps=64, gamma=gamma,
    tau=0.05,
)  # fmt: skip


def q_while_training(env_toy, updates):
    """(updates, the critic's Q(s, mu(s)) of the one state) every 100 updates."""
    learner, curve = make_agent(toy, env_toy, seed=0), []

    def record(agent, n_updates):
        with torch.no_grad():
            obs = torch.zeros(1, 1)
            curve.append((n_updates, agent.critic(obs, agent.actor(obs)).item()))

    train(env_toy, learner, updates, callback=record, eval_every=100)
    return np.array(curve)


updates = 800 if QUICK else 1000  # (at gamma 0.8 both curves settle within about 600)
q_curves = {
    "time limit: truncated, bootstraps": q_while_training(
        TimeLimit(ConstantTask(False), max_episode_steps=3), updates
    ),
    "terminated: the value after it is 0": q_while_training(ConstantTask(True), updates),
}
fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
blue, vermillion = palette.COLOURS["blue"], palette.COLOURS["vermillion"]
for (label, curve), colour, marker in zip(q_curves.items(), (blue, vermillion), "os", strict=True):
    ax.plot(curve[:, 0], curve[:, 1], marker=marker, ls="-", ms=4, color=colour,
            label=f"learned: {label}")  # fmt: skip
q_time_limit, q_terminated = 1 / (1 - gamma), 1 / (1 - 2 * gamma / 3)  # the closed forms
ax.axhline(q_time_limit, color=blue, ls="--",
           label=f"closed form 1 / (1 - gamma) = {q_time_limit:.2f}")  # fmt: skip
ax.axhline(q_terminated, color=vermillion, ls=":", lw=2,
           label=f"closed form 1 / (1 - 2 gamma / 3) = {q_terminated:.2f}")  # fmt: skip
ax.set_xlabel("updates")
ax.set_ylabel("critic's value Q(s, mu(s))")
ax.set_ylim(0, 1.2 * q_time_limit)  # room for both closed forms, whatever gamma is
ax.legend(fontsize=9, loc="lower right")
plt.show()
for label, curve in q_curves.items():
    print(f"{label:38s} Q after {int(curve[-1, 0])} updates: {curve[-1, 1]:.2f}")

# %% [markdown]
# ## 9. Training on Pendulum-v1
#
# Swing a pendulum up and hold it there, with a torque in $[-2, 2]$: 3 observations (the
# angle's cosine and sine, the angular velocity), 200 steps per episode, reward
# $-(\theta^2 + 0.1\,\dot\theta^2 + 0.001\,a^2)$ per step. RL Zoo's tuned DDPG
# (`DDPGConfig.rl_zoo_pendulum()`: 10k random warm-up steps, Gaussian noise 0.1, 400/300
# networks) reaches an evaluation return of about -150 after 20k steps, and its training
# log passes -200 (the usual bar for "solved") at about 15k steps. The full run here takes
# those settings with 64/64 networks instead of 400/300 and 4,000 updates after the 10k
# warm-up instead of 10,000 (14k env steps): one update then costs about a quarter of the
# time, and the agent still reaches RL Zoo's level: on seeds 0-4 its deterministic return,
# averaged over 20 evaluation episodes, ends between -138 and -142 (measured with this
# cell's settings; the cell prints seed 0's over 5 episodes, -145). Quick mode trains
# the `quick` preset for 2,000 steps only: a smoke run (the code runs end to end) whose
# return stays near a random policy's; run
# the lesson without `REVO_LITE_QUICK=1` to see DDPG learn.

# %% mystnb={"image": {"alt": "Episode returns of the training episodes against environment steps, with the end of the random warm-up (dotted vertical line) and RL Zoo's return of about -150 (dashed horizontal line). During the warm-up the returns lie between about -1800 and -750. In the full run they climb within about 2,000 steps after it to between about -450 and 0, most of them between -360 and -130; the quick run is too short and stays near a random policy's."}}
if QUICK:
    config = dataclasses.replace(DDPGConfig.quick(), warmup_steps=500)
    updates = 1500
else:
    config = dataclasses.replace(DDPGConfig.rl_zoo_pendulum(), hidden_sizes=(64, 64))
    updates = 4_000
agent = make_agent(config, env, seed=0)
history = train(env, agent, updates, progress=True)
returns = history["episode_returns"]
plt.plot(np.arange(1, len(returns) + 1) * 200, returns, "o-", label="training episodes (noise on)")
plt.axvline(config.warmup_steps, color="k", ls=":", label="end of the random warm-up")
plt.axhline(-150, color=palette.COLOURS["vermillion"], ls="--",
            label="RL Zoo's DDPG after 20k steps (about -150)")  # fmt: skip
plt.title("quick mode: a smoke run, too short to learn" if QUICK else "RL Zoo's settings, 64/64")
plt.xlabel("environment steps")
plt.ylabel("episode return")
plt.legend(fontsize=9, loc="best")  # quick mode: the returns stay low on the right
plt.show()
eval_env = gym.make("Pendulum-v1")
scores = evaluate_returns(eval_env, agent, n_episodes=5)
print(f"deterministic evaluation, 5 episodes: {np.mean(scores):.0f} +- {np.std(scores):.0f}")
random_scores = []
for i in range(5):  # the same 5 start states, uniformly random torques
    eval_env.reset(seed=i)
    eval_env.action_space.seed(i)
    done, total = False, 0.0
    while not done:
        _, r, term, trunc, _ = eval_env.step(eval_env.action_space.sample())
        total, done = total + float(r), term or trunc
    random_scores.append(total)
print(f"a random policy on the same episodes: {np.mean(random_scores):.0f}")

# %% [markdown]
# ## Summary
#
# * An MDP's return is the discounted sum of rewards; $Q^\mu(s, a)$ is its expectation,
#   and the Bellman equation $Q = r + \gamma (1 - d) Q'$ turns learning it into
#   regression on a target.
# * On a table, value iteration (with the model) and Q-learning (from transitions of a
#   random policy) find the same $Q^*$ (section 2); the $-1$ of a failure travels backwards
#   and makes the vehicle brake before the curve.
# * DDPG is Q-learning for continuous actions: an actor replaces the $\arg\max$, trained
#   along $\nabla_a Q \cdot \nabla_{\theta^\mu} \mu$ (the deterministic policy gradient), hence
#   the loss $-Q(s, \mu(s))$.
# * Replay buffer, target networks and exploration noise make this work off-policy; one
#   update is four lines of math, and the package's update equals them bitwise.
# * $d = 1$ only where the task ended; a time limit keeps bootstrapping (section 8:
#   Q = 5, not 2.14).
#
# **Check yourself.**
# 1. With $\gamma = 0.95$ instead of 0.99, about how many steps ahead does a reward still
#    count? What does that mean for a vehicle that must brake 3 s before a curve?
# 2. Why would a critic target built from the online networks ($Q$, $\mu$ instead of
#    $Q'$, $\mu'$) be unstable?
# 3. The actor's loss is $-Q(s, \mu(s))$. Why is the critic frozen while the actor takes
#    its step, and what would go wrong if it were not?
# 4. In the vehicle task, which episode ends are terminations and which truncations?
# 5. In section 2, lower `gamma_table` step by step (0.3, 0.1, 0.05). From which value on
#    does the vehicle at speed 3 brake too late, and why does a short discount make a
#    policy reckless?
#
# **Further reading.** OpenAI Spinning Up, "Part 1: Key Concepts in RL" and "Deep
# Deterministic Policy Gradient" (spinningup.openai.com); R. S. Sutton & A. G. Barto,
# *Reinforcement Learning: An Introduction*, 2nd ed. 2018 (ch. 3: MDPs, ch. 6: TD
# learning; sec. 4.4: value iteration, sec. 6.5: Q-learning); C. J. C. H. Watkins & P. Dayan
# 1992, *Q-learning* (Machine Learning 8); D. Silver et al. 2014, *Deterministic Policy Gradient Algorithms* (ICML);
# T. P. Lillicrap et al. 2015, *Continuous Control with Deep Reinforcement Learning*
# (arXiv:1509.02971); S. Fujimoto et al. 2018, *Addressing Function Approximation Error
# in Actor-Critic Methods* (TD3, arXiv:1802.09477); F. Pardo et al. 2018, *Time Limits in
# Reinforcement Learning* (ICML): truncation vs termination.
#
# **Homework.** (a) *Silent-bug hunt*: copy `revo_lite/ddpg/agent.py`, plant one bug
# (drop the $(1 - d)$, swap $\tau$ and $1 - \tau$ in the soft update, forget
# `zero_grad`, give the critic a [B, 1] output against a [B] target) and run section 7's
# bitwise comparison and section 9's training: which bugs does each catch? (b) Repeat
# section 8 with $\gamma = 0.95$ and predict both numbers first. (c) Train Pendulum with
# OU noise (`replace(config, noise="ou")`) and with Gaussian noise, 3 seeds each: is the
# difference larger than the spread between seeds?
