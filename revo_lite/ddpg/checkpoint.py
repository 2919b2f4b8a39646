"""The checkpoint file of a DDPG agent (``agent.save(path)`` / ``DDPG.load(path)``) and the
limits every agent is checked against.

The file is ``agent.state_dict()`` (see there: config, networks, optimisers, update count,
RNG state, noise state, the filled part of the replay buffer, the training loop's
``TrainState``) with a format tag, written atomically with ``torch.save`` and read back
with ``weights_only=True``: tensors and plain Python values only. A 1e6-transition buffer of
small observations is a few tens of MB on disk.
"""

from __future__ import annotations

import os

import numpy as np
import torch

from revo_lite.core.files import atomic_write, load_torch  # atomic writes, checked reads
from revo_lite.ddpg.config import DDPGConfig
from revo_lite.ddpg.train_state import TrainState

FORMAT = "revo_lite.ddpg/1"
MAX_OBS_DIM = 100_000  # the task's observation has 51-54 numbers
MAX_BUFFER_BYTES = 16 * 2**30  # the paper's 1e6-transition buffer of 53 numbers: 0.4 GiB


def check_arguments(obs_dim, action_low: np.ndarray, action_high: np.ndarray, config) -> None:
    """Refuse what an agent cannot work with - from a caller or a crafted checkpoint -
    before anything is allocated: action bounds must be finite and ordered, and the replay
    buffer (float32 obs and next obs, action, reward and flags per transition) must fit."""
    if not (np.all(np.isfinite(action_low)) and np.all(np.isfinite(action_high))):
        raise ValueError("action bounds must be finite (the tanh actor is rescaled to them)")
    if not np.all(action_high > action_low):
        raise ValueError("action_high must be > action_low in every dimension")
    if isinstance(obs_dim, bool) or not isinstance(obs_dim, int | np.integer):
        raise ValueError(f"obs_dim must be a whole number, got {obs_dim!r}")
    buffer_size = config.buffer_size
    buffer_bytes = 4 * buffer_size * (2 * obs_dim + action_low.size + 3)
    if not 1 <= obs_dim <= MAX_OBS_DIM or buffer_bytes > MAX_BUFFER_BYTES:
        raise ValueError(
            f"a replay buffer of {buffer_size} transitions of {obs_dim} "
            f"observations needs {buffer_bytes / 2**30:.1f} GiB; at most "
            f"{MAX_BUFFER_BYTES / 2**30:.0f} GiB and {MAX_OBS_DIM} observations are allowed"
        )


class Checkpointed:
    """``save`` / ``load`` of ``agent.DDPG``: what its checkpoint holds (``state_dict``) and
    how it is written and read back (a subclass that adds state, e.g. DDPG-Lagrangian's
    multiplier, extends ``state_dict`` and ``load_state_dict``)."""

    def state_dict(self) -> dict:
        """Everything: config, networks, optimisers, RNG, noise, buffer, the loop's state."""
        return {
            "config": self.config.to_dict(),
            "obs_dim": self.obs_dim,
            "action_low": torch.from_numpy(self.action_low.copy()),
            "action_high": torch.from_numpy(self.action_high.copy()),
            "seed": self.seed,
            **{name: getattr(self, name).state_dict() for name in self.saved},
            "last_actor_loss": self.last_actor_loss,
            "n_updates": self.n_updates,
            "rng": self.rng.bit_generator.state,
            "noise": self.noise.state_dict(),
            "buffer": self.buffer.state_dict(),
            "train_state": self.train_state.state_dict(self.act_dim, self.action_low.dtype),
        }

    def load_state_dict(self, state: dict) -> None:
        """The inverse of ``state_dict``, on an agent built with the same config."""
        for name in self.saved:
            getattr(self, name).load_state_dict(state[name])
        self.last_actor_loss, self.n_updates = state["last_actor_loss"], state["n_updates"]
        self.rng.bit_generator.state = state["rng"]  # noise objects share this generator
        self.noise.load_state_dict(state["noise"])
        self.buffer.load_state_dict(state["buffer"])
        self.train_state = TrainState.from_state_dict(state["train_state"])

    def save(self, path: str | os.PathLike) -> None:
        """Write the complete agent + training state to ``path`` atomically."""
        write(self.state_dict(), path)

    @classmethod
    def load(cls, path: str | os.PathLike, expect_config=None, expect_obs_dim=None):
        """The agent saved by ``save``, bitwise identical, ready to act, update or train on
        (``read`` below: what it checks, ``expect_config`` / ``expect_obs_dim``)."""
        return read(cls, path, expect_config, expect_obs_dim)


def write(state: dict, path: str | os.PathLike) -> None:
    """Write an agent's ``state_dict()`` to ``path``. Atomic: a crash mid-save leaves the
    previous checkpoint intact, never half a file."""
    ckpt = {"format": FORMAT, **state}
    atomic_write(path, lambda f: torch.save(ckpt, f))


def read(
    cls,
    path: str | os.PathLike,
    expect_config: DDPGConfig | None = None,
    expect_obs_dim: int | None = None,
):
    """The agent (of class ``cls``, e.g. DDPG: it builds the config's class) saved at ``path``.

    A damaged or foreign file raises ``RunFileError`` (a ValueError) naming it. With
    ``expect_config`` / ``expect_obs_dim`` (a run's config.json), a checkpoint made with
    other settings is refused too - before anything is allocated for it."""
    return load_torch(path, use=lambda ckpt: from_checkpoint(cls, ckpt, expect_config,
                                                             expect_obs_dim))  # fmt: skip


def from_checkpoint(cls, ckpt: dict, expect_config=None, expect_obs_dim=None):
    if ckpt.get("format") != FORMAT:
        raise ValueError(f"not a {FORMAT} checkpoint")
    config = DDPGConfig.from_dict(ckpt["config"])  # validated: widths and buffer are capped
    if expect_config is not None and config != expect_config:
        raise ValueError("its DDPGConfig is not the run's (config.json)")
    obs_dim = ckpt["obs_dim"]
    if expect_obs_dim is not None and obs_dim != expect_obs_dim:
        raise ValueError(f"its obs_dim {obs_dim} is not the environment's {expect_obs_dim}")
    low, high = ckpt["action_low"].numpy(), ckpt["action_high"].numpy()
    agent = cls(obs_dim, low, high, config, ckpt["seed"])
    agent.load_state_dict(ckpt)
    return agent
