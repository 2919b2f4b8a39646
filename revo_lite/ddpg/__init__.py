"""DDPG from scratch."""

from revo_lite.ddpg.agent import *  # noqa: F403
from revo_lite.ddpg.agent import __all__  # noqa: F401
