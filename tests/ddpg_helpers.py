"""What the DDPG test modules share: a tiny learner and the Pendulum-v1 task it trains on."""

from __future__ import annotations

import dataclasses

import gymnasium as gym

from revo_lite.ddpg import DDPGConfig

# The small DDPG shrunk further, so that a few hundred updates run in a second.
TINY = dataclasses.replace(
    DDPGConfig.quick(), hidden_sizes=(32, 32), batch_size=32, warmup_steps=64, buffer_size=5000
)


def pendulum() -> gym.Env:
    return gym.make("Pendulum-v1")
