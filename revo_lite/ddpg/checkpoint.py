"""The checkpoint file of a DDPG agent (``agent.save(path)`` / ``load_agent(path)``) and the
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

from revo_lite.core.files import atomic_write  # atomic writes
from revo_lite.ddpg.config import DDPGConfig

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


def write(state: dict, path: str | os.PathLike) -> None:
    """Write an agent's ``state_dict()`` to ``path``. Atomic: a crash mid-save leaves the
    previous checkpoint intact, never half a file."""
    ckpt = {"format": FORMAT, **state}
    atomic_write(path, lambda f: torch.save(ckpt, f))


def config_of(ckpt: dict, expect_config=None, expect_obs_dim=None) -> tuple[DDPGConfig, int]:
    """The config and obs_dim of a checkpoint's contents, checked: its format tag, its config
    (validated: widths and buffer are capped) and, if given, against ``expect_config`` /
    ``expect_obs_dim`` (a run's config.json), before anything is allocated for it."""
    if ckpt.get("format") != FORMAT:
        raise ValueError(f"not a {FORMAT} checkpoint")
    config = DDPGConfig.from_dict(ckpt["config"])
    if expect_config is not None and config != expect_config:
        raise ValueError("its DDPGConfig is not the run's (config.json)")
    obs_dim = ckpt["obs_dim"]
    if expect_obs_dim is not None and obs_dim != expect_obs_dim:
        raise ValueError(f"its obs_dim {obs_dim} is not the environment's {expect_obs_dim}")
    return config, obs_dim
