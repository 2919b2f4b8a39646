"""The Gymnasium environment and the paper's four method stacks."""

from revo_lite.env.environment import *  # noqa: F403
from revo_lite.env.environment import EnvConfig, VelocityControlEnv  # noqa: F401
