"""revo_lite: time-optimal velocity control of a ground vehicle, with and without RL.

Reproduces Hartmann, Shiller & Azaria, "Deep Reinforcement Learning for Time
Optimal Velocity Control using Prior Knowledge". Importing the package
registers the Gymnasium environment ``revo_lite/VelocityControl-v0``.
"""

import gymnasium as _gym

from revo_lite.core.version import __version__
from revo_lite.env import (
    METHODS,
    EnvConfig,
    VelocityControlEnv,
    evaluate,
    evaluation_paths,
    make_env,
)
from revo_lite.sim import VehicleParams


def pretrained(method: str, prior: str = "paper", observation: str | None = None):
    """A trained policy shipped with the package (see `revo_lite.experiments.shipped`):
    ``prior="identified"``: REVO+A or REVO+F over the identified VOD; ``observation="paper"``: the
    paper's state {v, P_s} without the roll state; by default the fastest shipped."""
    from revo_lite.experiments.shipped import pretrained as load

    return load(method, prior, observation)


# No max_episode_steps here: the environment truncates itself after EnvConfig.episode_steps,
# the one owner of the episode length. A TimeLimit wrapper on top would be a second one, and
# gym.make(ID, episode_steps=200) would end after its 100 steps.
# The vector entry point is the native vector env on the batch-first simulator: gym.make_vec
# builds it unless asked for vectorization_mode="sync" or "async" (revo_lite.env.vector).
# No passive env checker (gym.make's default): in Gymnasium 1.4 it breaks for good when its
# first reset raises - a custom path refused - and the first step after a valid reset then
# fails with a TypeError inside the checker. The full `check_env` runs in the tests instead
# (tests/test_env.py), on every method's stack.
if "revo_lite/VelocityControl-v0" not in _gym.registry:
    _gym.register(
        id="revo_lite/VelocityControl-v0",
        entry_point="revo_lite.env.environment:VelocityControlEnv",
        vector_entry_point="revo_lite.env.vector:VelocityControlVectorEnv",
        disable_env_checker=True,
    )

__all__ = [
    "METHODS",
    "EnvConfig",
    "VehicleParams",
    "VelocityControlEnv",
    "__version__",
    "evaluate",
    "evaluation_paths",
    "make_env",
    "pretrained",
]
