"""Where the training loop is: ``TrainState``, all it needs to continue a run exactly.

``train`` (``revo_lite.ddpg.training``) and the N-vehicle loop keep it in
``agent.train_state``; checkpoints save it with the agent, so that ``train(N)`` equals
``train(N/2); save; load; train(N)`` bitwise, also when the run stopped mid-episode.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch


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
