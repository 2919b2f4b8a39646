"""The paper's experiments."""

from revo_lite.experiments.protocol import *  # noqa: F403
