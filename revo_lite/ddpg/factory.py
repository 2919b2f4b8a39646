"""The one place that picks an agent's class from its config: ``make_agent`` builds an agent,
``load_agent`` reads a checkpoint back (``agent.save``), both through ``agent_class``.

DDPG (``agent.py``) runs the paper's algorithm, with n-step returns and the averaged
evaluation actor as options. A config that switches on the fields of one variant
(``revo_lite.ddpg.extensions``) gets that variant; combinations that no preset, lesson,
sweep or ablation arm uses are refused.
"""

from __future__ import annotations

import os

import gymnasium as gym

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


def agent_class(config: DDPGConfig) -> type[DDPG]:
    """The class that runs ``config``: DDPG, or the one variant whose fields it switches on."""
    td3 = config.twin_critics or config.target_noise > 0 or config.policy_delay > 1
    lagrangian = config.cost_budget is not None
    prioritized = config.replay_alpha > 0
    residual = config.actor_action_l2 > 0 or config.critic_warmup_updates > 0
    annealed = config.noise_decay_updates > 0
    chosen = {
        "TD3 (twin_critics, target_noise, policy_delay)": td3,
        "DDPG-Lagrangian (cost_budget)": lagrangian,
        "prioritised replay (replay_alpha)": prioritized,
        "the residual remedies (actor_action_l2, critic_warmup_updates)": residual,
        "annealed noise (noise_decay_updates)": annealed,
    }
    if sum(chosen.values()) > 1:
        raise ValueError(
            f"DDPGConfig switches on {' and '.join(k for k, on in chosen.items() if on)}: "
            "no agent here combines them; switch on one"
        )
    if td3:
        return TD3
    elif lagrangian:
        return DDPGLagrangian
    elif prioritized:
        return PrioritizedDDPG
    elif residual:
        return ResidualDDPG
    elif annealed:
        return AnnealedNoiseDDPG
    return DDPG


def make_agent(
    config: DDPGConfig,
    env: gym.Env | gym.vector.VectorEnv | None = None,
    *,
    seed: int,
    obs_dim: int | None = None,
    action_low=None,
    action_high=None,
) -> DDPG:
    """A new agent of ``agent_class(config)``, sized for ``env`` (``DDPG.from_env``) or given
    ``obs_dim`` and the action bounds ``action_low`` / ``action_high``."""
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
