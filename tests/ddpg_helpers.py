"""What the DDPG test modules share: a tiny learner, the Pendulum-v1 task it trains on, and
the check that an interrupted run resumes bitwise."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np

from revo_lite.ddpg import DDPGConfig, load_agent, make_agent, train

# The small DDPG shrunk further, so that a few hundred updates run in a second.
TINY = dataclasses.replace(
    DDPGConfig.quick(), hidden_sizes=(32, 32), batch_size=32, warmup_steps=64, buffer_size=5000
)


def pendulum() -> gym.Env:
    return gym.make("Pendulum-v1")


def run_and_resume(make_env, cfg: DDPGConfig, seed: int, total: int, half: int, folder):
    """train(total) uninterrupted, and train(half); save; load; train(total) on a fresh env:
    assert the two training histories equal bitwise, return (full, resumed) agents."""
    full = make_agent(cfg, make_env(), seed=seed)
    h_full = train(make_env(), full, total_updates=total)
    first = make_agent(cfg, make_env(), seed=seed)
    train(make_env(), first, total_updates=half)
    first.save(folder / "half.pt")
    resumed = load_agent(folder / "half.pt")
    h_resumed = train(make_env(), resumed, total_updates=total)
    for key in h_full:  # NaN losses (e.g. before a delayed actor update) compare equal
        np.testing.assert_array_equal(h_full[key], h_resumed[key])
    return full, resumed
