"""The checkpoint file of a DDPG agent: ``agent.save(path)`` / ``DDPG.load(path)``.

The file is ``agent.state_dict()`` (see there: config, networks, optimisers, update count,
RNG state, noise state, the filled part of the replay buffer, the training loop's
``TrainState``) with a format tag, written atomically with ``torch.save`` and read back
with ``weights_only=True``: tensors and plain Python values only. A 1e6-transition buffer of
small observations is a few tens of MB on disk.
"""

from __future__ import annotations

import os

import torch

from revo_lite.core.files import atomic_write, load_torch  # atomic writes, checked reads
from revo_lite.ddpg.config import DDPGConfig

FORMAT = "revo_lite.ddpg/1"
MAX_OBS_DIM = 100_000  # the task's observation has 51-54 numbers
MAX_BUFFER_BYTES = 16 * 2**30  # the paper's 1e6-transition buffer of 53 numbers: 0.4 GiB


def check_size(obs_dim: int, act_dim: int, buffer_size: int) -> None:
    """Refuse an agent whose replay buffer would not fit, before anything is allocated (a
    crafted checkpoint must not end in a MemoryError): float32 obs and next obs, action,
    reward and flags per transition."""
    buffer_bytes = 4 * buffer_size * (2 * obs_dim + act_dim + 3)
    if not 1 <= obs_dim <= MAX_OBS_DIM or buffer_bytes > MAX_BUFFER_BYTES:
        raise ValueError(
            f"a replay buffer of {buffer_size} transitions of {obs_dim} "
            f"observations needs {buffer_bytes / 2**30:.1f} GiB; at most "
            f"{MAX_BUFFER_BYTES / 2**30:.0f} GiB and {MAX_OBS_DIM} observations are allowed"
        )


def save(state: dict, path: str | os.PathLike) -> None:
    """Write an agent's ``state_dict()`` to ``path``. Atomic: a crash mid-save leaves the
    previous checkpoint intact, never half a file."""
    ckpt = {"format": FORMAT, **state}
    atomic_write(path, lambda f: torch.save(ckpt, f))


def load(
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
