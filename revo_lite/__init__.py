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


def pretrained(method: str):
    """A trained policy shipped with the package (see `revo_lite.experiments.shipped`)."""
    from revo_lite.experiments.shipped import pretrained as load

    return load(method)


if "revo_lite/VelocityControl-v0" not in _gym.registry:
    _gym.register(
        id="revo_lite/VelocityControl-v0",
        entry_point="revo_lite.env.environment:VelocityControlEnv",
        max_episode_steps=100,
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
