"""The one place that picks an agent's class from its config: ``make_agent`` builds an agent,
``load_agent`` reads a checkpoint back (``agent.save``), both through ``agent_class``.

DDPG (``agent.py``) runs the paper's algorithm, with n-step returns and the averaged
evaluation actor as options. A config that switches on the fields of one variant
(``revo_lite.ddpg.extensions``) gets that variant; combinations, which no preset, lesson,
sweep or ablation arm uses, are refused by ``DDPGConfig`` itself.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

from revo_lite.core.files import load_torch
from revo_lite.ddpg import checkpoint
from revo_lite.ddpg.agent import DDPG
from revo_lite.ddpg.config import DDPGConfig
from revo_lite.ddpg.extensions import (
    TD3,
    AnnealedNoiseDDPG,
    DDPGLagrangian,
    PrioritizedDDPG,
    ResidualDDPG,
)

CLASSES = {
    "td3": TD3,
    "lagrangian": DDPGLagrangian,
    "prioritized": PrioritizedDDPG,
    "residual": ResidualDDPG,
    "annealed_noise": AnnealedNoiseDDPG,
}  # DDPGConfig.variants' names


def agent_class(config: DDPGConfig) -> type[DDPG]:
    """The class that runs ``config``: DDPG, or the one variant whose fields it switches on
    (``DDPGConfig.variants``; a config of two is refused at its construction)."""
    variants = config.variants()
    return CLASSES[variants[0]] if variants else DDPG


def make_agent(
    config: DDPGConfig,
    env: gym.Env | gym.vector.VectorEnv | None = None,
    *,
    seed: int | Sequence[int],
    obs_dim: int | None = None,
    action_low=None,
    action_high=None,
) -> DDPG:
    """A new agent of ``agent_class(config)``, sized for ``env`` (``DDPG.from_env``) or given
    ``obs_dim`` and the action bounds ``action_low`` / ``action_high``; of one seed, or of
    the K seeds ``seed=(s0, s1, ...)``, trained together (``train_seeds``)."""
    cls = agent_class(config)
    if env is not None:
        if obs_dim is not None or action_low is not None or action_high is not None:
            raise ValueError("make_agent takes an env or obs_dim and action bounds, not both")
        return cls.from_env(env, config, seed)
    if obs_dim is None or action_low is None or action_high is None:
        raise ValueError("make_agent needs an env, or obs_dim, action_low and action_high")
    return cls(obs_dim, action_low, action_high, config, seed)


def load_agent(
    path: str | os.PathLike,
    expect_config: DDPGConfig | None = None,
    expect_obs_dim: int | None = None,
) -> DDPG:
    """The agent saved at ``path`` by ``agent.save``, bitwise identical, ready to act,
    update or train on, of the class its config asks for.

    A damaged or foreign file raises ``RunFileError`` (a ValueError) naming it. With
    ``expect_config`` / ``expect_obs_dim`` (a run's config.json), a checkpoint made with
    other settings is refused too - before anything is allocated for it."""
    return load_torch(path, use=lambda ckpt: from_checkpoint(ckpt, expect_config,
                                                             expect_obs_dim))  # fmt: skip


def from_checkpoint(ckpt: dict, expect_config=None, expect_obs_dim=None) -> DDPG:
    """The agent of a checkpoint's contents (``checkpoint.config_of`` checks them first)."""
    config, obs_dim = checkpoint.config_of(ckpt, expect_config, expect_obs_dim)
    low, high = ckpt["action_low"].numpy(), ckpt["action_high"].numpy()
    agent = make_agent(config, seed=ckpt["seed"], obs_dim=obs_dim, action_low=low,
                       action_high=high)  # fmt: skip
    agent.load_state_dict(ckpt)
    return agent


def stack_agents(agents: list[DDPG]) -> DDPG:
    """One agent of the seeds of ``agents`` (one-seed agents of one config, at the same update
    count), each seed exactly as it is there: its networks, optimiser moments, generator,
    noise, buffer and training state."""
    first = agents[0]
    for agent in agents[1:]:
        same = (agent.config == first.config and agent.obs_dim == first.obs_dim
                and np.array_equal(agent.action_low, first.action_low)
                and np.array_equal(agent.action_high, first.action_high))  # fmt: skip
        if not same:
            raise ValueError("stack_agents: the agents differ in config, obs_dim or actions")
    seeds = tuple(agent.seed for agent in agents)
    stacked = make_agent(first.config, seed=seeds, obs_dim=first.obs_dim,
                         action_low=first.action_low, action_high=first.action_high)  # fmt: skip
    for k, agent in enumerate(agents):
        stacked.load_member_state_dict(k, agent.state_dict())
    return stacked


def load_seeds(
    paths: Sequence[str | os.PathLike],
    expect_config: DDPGConfig | None = None,
    expect_obs_dim: int | None = None,
) -> DDPG:
    """One agent of the seeds saved at ``paths`` (one-seed checkpoints, e.g. the K files of a
    K-seed agent's ``save(path, member=k)``), to train on together (``train_seeds``)."""
    return stack_agents([load_agent(p, expect_config, expect_obs_dim) for p in paths])
