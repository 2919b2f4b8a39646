"""The DDPG training loop (Algorithm 1 of Lillicrap et al. 2015, see ``revo_lite.ddpg``).

``train`` runs env steps and network updates, synchronised: after a warm-up of
``config.warmup_steps`` env steps with random (or prior) actions, every env step is followed
by ``config.updates_per_step`` updates. ``TrainState`` is everything the loop needs to
continue exactly where it stopped; it lives in ``agent.train_state`` and is saved with the
agent. ``evaluate`` runs the deterministic policy.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np
import torch
from tqdm.auto import tqdm

if TYPE_CHECKING:  # only for type hints: ddpg.py imports this module
    from revo_lite.ddpg import DDPG


@dataclass
class TrainState:
    """Where the training loop is: all it needs to continue exactly (saved in checkpoints)."""

    env_steps: int = 0  # env steps taken so far, warm-up included
    pending_updates: int = 0  # updates still owed to the last env step (> 0 only mid-step)
    obs: np.ndarray | None = None  # current observation s_t; None before the first episode
    episode_seed: int = 0  # seed of env.reset() for the current episode
    episode_actions: list = field(default_factory=list)  # env actions of the current episode
    episode_return: float = 0.0  # sum of rewards of the current episode so far
    episode_returns: list = field(default_factory=list)  # returns of finished episodes
    episode_lengths: list = field(default_factory=list)  # lengths of finished episodes
    critic_losses: list = field(default_factory=list)  # critic loss of every update
    actor_losses: list = field(default_factory=list)  # actor loss of every update

    def history(self) -> dict[str, list]:
        """The training curve: copies of the recorded lists."""
        return {
            "episode_returns": list(self.episode_returns),
            "episode_lengths": list(self.episode_lengths),
            "critic_loss": list(self.critic_losses),
            "actor_loss": list(self.actor_losses),
        }

    def state_dict(self, act_dim: int, action_dtype: np.dtype) -> dict:
        """Tensors and plain values only, so that ``torch.load(weights_only=True)`` can read it."""
        actions = np.asarray(self.episode_actions, dtype=action_dtype).reshape(-1, act_dim)
        return {
            "env_steps": self.env_steps,
            "pending_updates": self.pending_updates,
            "obs": None if self.obs is None else torch.from_numpy(np.array(self.obs)),
            "episode_seed": self.episode_seed,
            "episode_actions": torch.from_numpy(actions),
            "episode_return": self.episode_return,
            "episode_returns": list(self.episode_returns),
            "episode_lengths": list(self.episode_lengths),
            "critic_losses": torch.tensor(self.critic_losses, dtype=torch.float64),
            "actor_losses": torch.tensor(self.actor_losses, dtype=torch.float64),
        }

    @classmethod
    def from_state_dict(cls, s: dict) -> TrainState:
        return cls(
            env_steps=s["env_steps"],
            pending_updates=s["pending_updates"],
            obs=None if s["obs"] is None else s["obs"].numpy(),
            episode_seed=s["episode_seed"],
            episode_actions=list(s["episode_actions"].numpy()),
            episode_return=s["episode_return"],
            episode_returns=list(s["episode_returns"]),
            episode_lengths=list(s["episode_lengths"]),
            critic_losses=s["critic_losses"].tolist(),
            actor_losses=s["actor_losses"].tolist(),
        )


@contextmanager
def flush_denormals():
    """Flush denormal floats (|x| < 1.2e-38) to zero inside the block, then restore IEEE.

    Critic weights fed only by dead ReLU units (their one gradient is the L2 weight decay)
    and Adam's first moments decay into that range, where x86 arithmetic is ~100x slower:
    with the paper preset on the vehicle env, 44 % of the critic's weights were denormal
    after 2000 updates and an update had slowed from 4 ms to 49 ms. The setting is
    process-wide, hence switched off again on the way out (other code, e.g. hypothesis,
    needs IEEE subnormals); it changes only values below 1.2e-38.
    """
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(False)


def _start_episode(env: gym.Env, agent: DDPG) -> np.ndarray:
    """[5] fresh noise process, [6] initial observation s_1 (env seeded from the agent's RNG)."""
    st = agent.train_state
    st.episode_seed = int(agent.rng.integers(2**31 - 1))
    st.episode_actions, st.episode_return = [], 0.0
    agent.noise.reset()
    obs, _ = env.reset(seed=st.episode_seed)
    st.obs = obs
    return obs


def _replay_episode(env: gym.Env, st: TrainState) -> np.ndarray:
    """Bring a fresh ``env`` to the saved s_t: reset with the episode seed, replay its actions."""
    obs, _ = env.reset(seed=st.episode_seed)
    for action in st.episode_actions:
        obs, *_ = env.step(action)
    if not np.array_equal(obs, st.obs):
        raise RuntimeError("env did not reproduce the saved observation: is it deterministic?")
    return obs


def train(
    env: gym.Env,
    agent: DDPG,
    total_updates: int,
    *,
    callback: Callable[[DDPG, int], None] | None = None,
    warmup_policy: Callable[[np.ndarray], np.ndarray] | None = None,
    progress: bool = False,
) -> dict[str, list]:
    """Train ``agent`` on ``env`` until ``agent.n_updates == total_updates``; return the history.

    ``total_updates`` is a *total*, not an increment: after ``DDPG.load`` the same call
    continues an interrupted run where it stopped. Env steps = warmup_steps + updates /
    updates_per_step. ``callback(agent, n_updates)`` runs every ``config.eval_every``
    updates (to evaluate or ``agent.save``); it must not step ``env`` - use another env to
    evaluate. ``warmup_policy(obs) -> action`` replaces the uniform random warm-up actions
    (e.g. a prior controller); for exact resumes it must be deterministic.

    Returns ``TrainState.history()``: episode returns and lengths (exploration on, warm-up
    included) and the critic / actor loss of every update.
    """
    cfg, st = agent.config, agent.train_state
    if cfg.torch_threads is not None:
        torch.set_num_threads(cfg.torch_threads)
    with flush_denormals():  # see flush_denormals
        # [4]-[6] put env in the loop's current state: a new episode, or the one we stopped in.
        obs = _start_episode(env, agent) if st.obs is None else _replay_episode(env, st)
        bar = tqdm(total=total_updates, initial=agent.n_updates, disable=not progress, desc="DDPG")

        while agent.n_updates < total_updates:  # [7] env steps (episodes restart inside)
            if st.pending_updates == 0:  # (non-zero only if we stopped between a step's updates)
                # [8] a_t = mu(s_t) + N_t; random or prior actions during warm-up
                if st.env_steps < cfg.warmup_steps:
                    if warmup_policy is None:
                        action = agent.random_action()
                    else:  # a prior controller; its actions, too, must stay inside the box
                        action = np.clip(warmup_policy(obs), agent.action_low, agent.action_high)
                        action = action.astype(agent.action_low.dtype)
                else:
                    action = agent.act(obs, explore=True)
                # [9] execute a_t, observe r_t and s_{t+1}
                next_obs, reward, terminated, truncated, _ = env.step(action)
                # [10] store (s_t, a_t, r_t, s_{t+1}, terminated). Only `terminated` stops the
                # bootstrap in [12]; a time-limit truncation keeps it (see critic_target).
                agent.buffer.add(obs, agent.env_to_unit(action), reward, next_obs, terminated)
                st.env_steps += 1
                st.episode_actions.append(action)
                st.episode_return += float(reward)
                obs = next_obs
                if terminated or truncated:  # episode over: record it and start the next [4]-[6]
                    st.episode_returns.append(st.episode_return)
                    st.episode_lengths.append(len(st.episode_actions))
                    bar.set_postfix(episode_return=f"{st.episode_return:.1f}", refresh=False)
                    obs = _start_episode(env, agent)
                st.obs = obs  # s_t, kept for checkpoints
                if st.env_steps >= cfg.warmup_steps and len(agent.buffer) >= cfg.batch_size:
                    st.pending_updates = cfg.updates_per_step  # synchronised with env steps

            # [11]-[15], updates_per_step times per env step
            while st.pending_updates > 0 and agent.n_updates < total_updates:
                losses = agent.update()
                st.pending_updates -= 1
                st.critic_losses.append(losses["critic_loss"])
                st.actor_losses.append(losses["actor_loss"])
                bar.update(1)
                if callback is not None and agent.n_updates % cfg.eval_every == 0:
                    callback(agent, agent.n_updates)
        bar.close()
    return st.history()


def evaluate(env: gym.Env, agent: DDPG, n_episodes: int = 10, seed: int = 0) -> list[float]:
    """Returns of ``n_episodes`` with the deterministic policy a = mu(s), env seeds seed + i.

    Does not touch the agent's RNG, noise or training state (so it can run in a callback).
    """
    returns = []
    for i in range(n_episodes):
        obs, _ = env.reset(seed=seed + i)
        episode_return, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(agent.act(obs, explore=False))
            episode_return += float(reward)
            done = terminated or truncated
        returns.append(episode_return)
    return returns
